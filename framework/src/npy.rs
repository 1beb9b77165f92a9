//! A reader and writer of NumPy `.npy` files (format versions 1–3).
//!
//! Reads C-order arrays of `f4`, `f8`, `u1`, `i1`, `u2`, `i2`, `u4`, `i4`,
//! `u8`, `i8` (either byte order) and converts them to `f32` or `f64`; the
//! header is parsed by the `npyz` crate. Fortran order is rejected with a
//! message saying how to re-save the array. The writer is our own: `npyz`
//! writes the shape as `(2, 3, )`, so every `.npy` a run writes would change
//! bytes for nothing. Every error is a
//! [`DataError`] naming the file; a short or long data section is an error,
//! never a panic.
//!
//! ```
//! # use alfd_framework::npy;
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("a.npy");
//! npy::write_f32(&path, &[2, 3], &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
//! let a = npy::read::<f64>(&path).unwrap();
//! assert_eq!(a.shape, vec![2, 3]);
//! assert_eq!(a.data[4], 4.0);
//! ```

use crate::error::DataError;
use rayon::prelude::*;
use std::path::Path;

/// A decoded array: its shape and its values in C (row-major) order.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray<T> {
    /// Dimensions, outermost first (`(rows, cols, bands)` for a raster).
    pub shape: Vec<usize>,
    /// `shape.iter().product()` values, last index fastest.
    pub data: Vec<T>,
}

/// A type arrays are converted to.
pub trait NpyTarget: Copy + Send + Sync + 'static {
    /// From a stored `f64` (integer types are converted exactly up to 2^53).
    fn from_f64(v: f64) -> Self;
    /// From a stored `f32`.
    fn from_f32(v: f32) -> Self;
}

impl NpyTarget for f32 {
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    fn from_f32(v: f32) -> Self {
        v
    }
}

impl NpyTarget for f64 {
    fn from_f64(v: f64) -> Self {
        v
    }
    fn from_f32(v: f32) -> Self {
        f64::from(v)
    }
}

/// Stored element types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    F4,
    F8,
    U1,
    I1,
    U2,
    I2,
    U4,
    I4,
    U8,
    I8,
}

impl Kind {
    fn size(self) -> usize {
        match self {
            Kind::U1 | Kind::I1 => 1,
            Kind::U2 | Kind::I2 => 2,
            Kind::F4 | Kind::U4 | Kind::I4 => 4,
            Kind::F8 | Kind::U8 | Kind::I8 => 8,
        }
    }
}

fn read_err(file: &Path, message: impl Into<String>) -> DataError {
    DataError::Read { file: file.to_path_buf(), message: message.into() }
}

/// Reads an `.npy` file.
pub fn read<T: NpyTarget>(path: &Path) -> Result<NpyArray<T>, DataError> {
    let meta = std::fs::metadata(path).map_err(|e| read_err(path, e.to_string()))?;
    if !meta.is_file() {
        return Err(read_err(path, "not a regular file (a folder, FIFO or device): give an .npy file"));
    }
    let bytes = std::fs::read(path).map_err(|e| read_err(path, e.to_string()))?;
    parse(&bytes, path)
}

/// Decodes the bytes of an `.npy` file; `file` names it in errors.
///
/// The header (a Python literal) is parsed by `npyz`; the data of a
/// little-endian array is decoded here, in parallel chunks (measured 9× faster
/// than `npyz`'s element iterator on a 512×512×30 `f4` raster, see
/// `docs/perf/libraries.md`), and a big-endian one by `npyz`.
pub fn parse<T: NpyTarget>(bytes: &[u8], file: &Path) -> Result<NpyArray<T>, DataError> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(read_err(file, "not a NumPy .npy file (the magic string \\x93NUMPY is missing)"));
    }
    let major = bytes[6];
    if !(1..=3).contains(&major) {
        return Err(read_err(file, format!("unsupported .npy format version {major}; versions 1 to 3 are read")));
    }
    let mut rest = bytes;
    let header =
        npyz::NpyHeader::from_reader(&mut rest).map_err(|e| read_err(file, format!("bad .npy header: {e}")))?;
    let (kind, big) = kind_of(&header.dtype()).map_err(|m| read_err(file, format!("bad .npy header ({m})")))?;
    if header.order() == npyz::Order::Fortran {
        return Err(read_err(file, "bad .npy header (fortran_order is True; save np.ascontiguousarray(arr) instead)"));
    }
    let shape: Vec<usize> = header
        .shape()
        .iter()
        .map(|&d| usize::try_from(d))
        .collect::<Result<_, _>>()
        .map_err(|_| read_err(file, format!("the shape {:?} is too large", header.shape())))?;
    let count = shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
    let need = count.and_then(|c| c.checked_mul(kind.size()));
    let (Some(count), Some(need)) = (count, need) else {
        return Err(read_err(file, format!("the shape {shape:?} is too large")));
    };
    let body = rest;
    if body.len() != need {
        let what = if body.len() < need { "truncated" } else { "has trailing bytes" };
        return Err(read_err(
            file,
            format!(
                "data section {what}: shape {} of {}-byte values needs {need} bytes, found {}",
                fmt_shape(&shape),
                kind.size(),
                body.len()
            ),
        ));
    }
    let data = if big {
        decode_npyz::<T>(header, body, kind).map_err(|e| read_err(file, format!("bad .npy data: {e}")))?
    } else {
        decode::<T>(body, kind, count)
    };
    Ok(NpyArray { shape, data })
}

/// The element kind of a dtype and whether it is big-endian.
fn kind_of(dtype: &npyz::DType) -> Result<(Kind, bool), String> {
    use npyz::{Endianness, TypeChar};
    let npyz::DType::Plain(ts) = dtype else {
        return Err(format!("unsupported dtype {}; use float32, float64 or an integer type", dtype.descr()));
    };
    let kind = match (ts.type_char(), ts.size_field()) {
        (TypeChar::Float, 4) => Kind::F4,
        (TypeChar::Float, 8) => Kind::F8,
        (TypeChar::Uint, 1) => Kind::U1,
        (TypeChar::Int, 1) => Kind::I1,
        (TypeChar::Uint, 2) => Kind::U2,
        (TypeChar::Int, 2) => Kind::I2,
        (TypeChar::Uint, 4) => Kind::U4,
        (TypeChar::Int, 4) => Kind::I4,
        (TypeChar::Uint, 8) => Kind::U8,
        (TypeChar::Int, 8) => Kind::I8,
        _ => return Err(format!("unsupported dtype '{ts}'; use float32, float64 or an integer type")),
    };
    Ok((kind, ts.endianness() == Endianness::Big && kind.size() > 1))
}

/// Big-endian data through `npyz` (rare: numpy writes the machine's order).
fn decode_npyz<T: NpyTarget>(header: npyz::NpyHeader, body: &[u8], kind: Kind) -> std::io::Result<Vec<T>> {
    let npy = npyz::NpyFile::with_header(header, body);
    Ok(match kind {
        Kind::F4 => npy.into_vec::<f32>()?.into_iter().map(T::from_f32).collect(),
        Kind::F8 => npy.into_vec::<f64>()?.into_iter().map(T::from_f64).collect(),
        Kind::U1 => npy.into_vec::<u8>()?.into_iter().map(|v| T::from_f64(f64::from(v))).collect(),
        Kind::I1 => npy.into_vec::<i8>()?.into_iter().map(|v| T::from_f64(f64::from(v))).collect(),
        Kind::U2 => npy.into_vec::<u16>()?.into_iter().map(|v| T::from_f64(f64::from(v))).collect(),
        Kind::I2 => npy.into_vec::<i16>()?.into_iter().map(|v| T::from_f64(f64::from(v))).collect(),
        Kind::U4 => npy.into_vec::<u32>()?.into_iter().map(|v| T::from_f64(f64::from(v))).collect(),
        Kind::I4 => npy.into_vec::<i32>()?.into_iter().map(|v| T::from_f64(f64::from(v))).collect(),
        Kind::U8 => npy.into_vec::<u64>()?.into_iter().map(|v| T::from_f64(v as f64)).collect(),
        Kind::I8 => npy.into_vec::<i64>()?.into_iter().map(|v| T::from_f64(v as f64)).collect(),
    })
}

fn decode<T: NpyTarget>(body: &[u8], kind: Kind, count: usize) -> Vec<T> {
    let size = kind.size();
    let mut out: Vec<T> = vec![T::from_f64(0.0); count];
    const CHUNK: usize = 1 << 16;
    out.par_chunks_mut(CHUNK).zip(body.par_chunks(CHUNK * size)).for_each(|(dst, src)| {
        for (d, b) in dst.iter_mut().zip(src.chunks_exact(size)) {
            *d = match kind {
                Kind::F4 => T::from_f32(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                Kind::F8 => T::from_f64(f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]])),
                Kind::U1 => T::from_f64(f64::from(b[0])),
                Kind::I1 => T::from_f64(f64::from(b[0] as i8)),
                Kind::U2 => T::from_f64(f64::from(u16::from_le_bytes([b[0], b[1]]))),
                Kind::I2 => T::from_f64(f64::from(i16::from_le_bytes([b[0], b[1]]))),
                Kind::U4 => T::from_f64(f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))),
                Kind::I4 => T::from_f64(f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]]))),
                Kind::U8 => T::from_f64(u64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f64),
                Kind::I8 => T::from_f64(i64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f64),
            };
        }
    });
    out
}

/// `(3, 4)`-style text of a shape.
pub fn fmt_shape(shape: &[usize]) -> String {
    match shape {
        [d] => format!("({d},)"),
        _ => format!("({})", shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// An element type the writer can store.
pub trait NpyStore: Copy {
    /// The dtype string (`<f4`, `<f8`).
    const DESCR: &'static str;
    /// Appends the little-endian bytes.
    fn put(self, out: &mut Vec<u8>);
}

impl NpyStore for f32 {
    const DESCR: &'static str = "<f4";
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

impl NpyStore for f64 {
    const DESCR: &'static str = "<f8";
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

/// The bytes of a version-1.0 `.npy` file holding `data` with `shape`.
///
/// # Panics
/// If `data.len()` is not the product of `shape`.
pub fn encode<T: NpyStore>(shape: &[usize], data: &[T]) -> Vec<u8> {
    assert_eq!(shape.iter().product::<usize>(), data.len(), "npy data length must match the shape");
    let mut header = format!("{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}", T::DESCR, fmt_shape(shape));
    // magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + std::mem::size_of_val(data));
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for &v in data {
        v.put(&mut out);
    }
    out
}

/// Writes `data` (C order) with `shape` as a float32 `.npy` file.
pub fn write_f32(path: &Path, shape: &[usize], data: &[f32]) -> Result<(), DataError> {
    write(path, shape, data)
}

/// Writes `data` (C order) with `shape` as a float64 `.npy` file.
pub fn write_f64(path: &Path, shape: &[usize], data: &[f64]) -> Result<(), DataError> {
    write(path, shape, data)
}

fn write<T: NpyStore>(path: &Path, shape: &[usize], data: &[T]) -> Result<(), DataError> {
    if shape.iter().product::<usize>() != data.len() {
        return Err(DataError::Shape {
            file: path.to_path_buf(),
            message: format!(
                "shape {} needs {} values, got {}",
                fmt_shape(shape),
                shape.iter().product::<usize>(),
                data.len()
            ),
        });
    }
    std::fs::write(path, encode(shape, data)).map_err(|e| read_err(path, e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("x.npy")
    }

    #[test]
    fn round_trips_f32_and_f64() {
        let v: Vec<f32> = (0..24).map(|i| i as f32 * 0.5 - 3.0).collect();
        let a = parse::<f32>(&encode(&[2, 3, 4], &v), p()).unwrap();
        assert_eq!(a.shape, vec![2, 3, 4]);
        assert_eq!(a.data, v);
        let w: Vec<f64> = (0..5).map(|i| f64::from(i) / 3.0).collect();
        let b = parse::<f64>(&encode(&[5], &w), p()).unwrap();
        assert_eq!(b, NpyArray { shape: vec![5], data: w.clone() });
        // f64 read as f32 converts
        assert_eq!(parse::<f32>(&encode(&[5], &w), p()).unwrap().data[1], (1.0f64 / 3.0) as f32);
        assert_eq!(encode(&[5], &w)[8..10], [118, 0]); // header padded to 128 bytes total prefix
    }

    fn with_header(h: &str, body: &[u8]) -> Vec<u8> {
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&(h.len() as u16).to_le_bytes());
        out.extend_from_slice(h.as_bytes());
        out.extend_from_slice(body);
        out
    }

    #[test]
    fn reads_integer_types_and_numpy_headers() {
        // the exact header numpy writes for np.arange(3, dtype='<i2')
        let h = "{'descr': '<i2', 'fortran_order': False, 'shape': (3,), }          \n";
        let a = parse::<f64>(&with_header(h, &[1, 0, 255, 255, 7, 0]), p()).unwrap();
        assert_eq!(a.data, vec![1.0, -1.0, 7.0]);
        let h = "{'descr': '|u1', 'fortran_order': False, 'shape': (2, 1), }\n";
        assert_eq!(parse::<f32>(&with_header(h, &[200, 3]), p()).unwrap().data, vec![200.0, 3.0]);
    }

    #[test]
    fn truncated_and_padded_data_are_errors() {
        let v = [1.0f32, 2.0, 3.0, 4.0];
        let bytes = encode(&[2, 2], &v);
        for cut in [0, 5, 9, 40, bytes.len() - 1] {
            assert!(matches!(parse::<f32>(&bytes[..cut], p()), Err(DataError::Read { .. })), "cut {cut}");
        }
        let mut long = bytes.clone();
        long.push(0);
        assert!(matches!(parse::<f32>(&long, p()), Err(DataError::Read { .. })));
    }

    #[test]
    fn bad_headers_name_the_file() {
        let cases = [
            "{'descr': '<f4', 'fortran_order': True, 'shape': (1,), }\n",
            "{'descr': '<c8', 'fortran_order': False, 'shape': (1,), }\n",
            "{'descr': '<f4', 'fortran_order': False, 'shape': (a,), }\n",
            "{'fortran_order': False, 'shape': (1,), }\n",
        ];
        for h in cases {
            match parse::<f32>(&with_header(h, &[0; 8]), Path::new("dir/bad.npy")) {
                Err(DataError::Read { file, message }) => {
                    assert_eq!(file, Path::new("dir/bad.npy"));
                    assert!(message.contains("header"), "{message}");
                }
                other => panic!("{h}: {other:?}"),
            }
        }
        assert!(matches!(parse::<f32>(b"PK\x03\x04 not numpy", p()), Err(DataError::Read { .. })));
    }

    #[test]
    fn reads_big_endian_data_through_npyz() {
        let h = "{'descr': '>f4', 'fortran_order': False, 'shape': (2,), }\n";
        let mut body = 1.5f32.to_be_bytes().to_vec();
        body.extend_from_slice(&(-2.0f32).to_be_bytes());
        assert_eq!(parse::<f64>(&with_header(h, &body), p()).unwrap().data, vec![1.5, -2.0]);
        let h = "{'descr': '>i2', 'fortran_order': False, 'shape': (1, 1), }\n";
        assert_eq!(parse::<f32>(&with_header(h, &(-300i16).to_be_bytes()), p()).unwrap().data, vec![-300.0]);
    }

    /// The measurement behind keeping our decoder (docs/perf/libraries.md).
    #[test]
    #[ignore = "measurement: prints decode times of ours and npyz's"]
    fn decode_vs_npyz() {
        let v: Vec<f32> = (0..512 * 512 * 30).map(|i| (i % 977) as f32 * 0.25).collect();
        let bytes = encode(&[512, 512, 30], &v);
        let best = |f: &dyn Fn() -> Vec<f32>| {
            (0..5)
                .map(|_| {
                    let t = std::time::Instant::now();
                    assert_eq!(f().len(), v.len());
                    t.elapsed().as_secs_f64()
                })
                .fold(f64::INFINITY, f64::min)
        };
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let ours_1 = one.install(|| best(&|| parse::<f32>(&bytes, p()).unwrap().data));
        let ours = best(&|| parse::<f32>(&bytes, p()).unwrap().data);
        let theirs = best(&|| npyz::NpyFile::new(&bytes[..]).unwrap().into_vec::<f32>().unwrap());
        assert_eq!(
            parse::<f32>(&bytes, p()).unwrap().data,
            npyz::NpyFile::new(&bytes[..]).unwrap().into_vec::<f32>().unwrap()
        );
        println!(
            "512x512x30 f4 ({} MB): ours {:.1} ms (1 thread {:.1} ms), npyz into_vec {:.1} ms",
            bytes.len() / 1_000_000,
            ours * 1e3,
            ours_1 * 1e3,
            theirs * 1e3
        );
    }

    #[test]
    fn writer_rejects_wrong_length() {
        let dir = tempfile::tempdir().unwrap();
        let e = write_f32(&dir.path().join("w.npy"), &[2, 2], &[1.0]).unwrap_err();
        assert!(matches!(e, DataError::Shape { .. }));
    }
}
