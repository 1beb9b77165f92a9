//! A small reader and writer of NumPy `.npy` files (format versions 1–3).
//!
//! Reads little-endian (`<`, or `|` for one-byte types) C-order arrays of
//! `f4`, `f8`, `u1`, `i1`, `u2`, `i2`, `u4`, `i4`, `u8`, `i8` and converts them
//! to `f32` or `f64`. Big-endian data and Fortran order are rejected with a
//! message saying how to re-save the array. Every error is a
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
pub fn parse<T: NpyTarget>(bytes: &[u8], file: &Path) -> Result<NpyArray<T>, DataError> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(read_err(file, "not a NumPy .npy file (the magic string \\x93NUMPY is missing)"));
    }
    let major = bytes[6];
    let (hlen, start): (usize, usize) = match major {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err(read_err(file, "truncated .npy header"));
            }
            (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12)
        }
        v => return Err(read_err(file, format!("unsupported .npy format version {v}; versions 1 to 3 are read"))),
    };
    let end = start.checked_add(hlen).filter(|&e| e <= bytes.len()).ok_or_else(|| {
        read_err(file, format!("truncated .npy header: it declares {hlen} bytes, the file has {}", bytes.len()))
    })?;
    let header =
        std::str::from_utf8(&bytes[start..end]).map_err(|_| read_err(file, "the .npy header is not valid text"))?;
    let (kind, shape) = parse_header(header).map_err(|m| read_err(file, format!("bad .npy header ({m}): {header}")))?;
    let count = shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
    let need = count.and_then(|c| c.checked_mul(kind.size()));
    let (Some(count), Some(need)) = (count, need) else {
        return Err(read_err(file, format!("the shape {shape:?} is too large")));
    };
    let body = &bytes[end..];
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
    let data = decode::<T>(body, kind, count);
    Ok(NpyArray { shape, data })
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

/// The value after `'key':` in a header dict.
fn field<'a>(header: &'a str, key: &str) -> Result<&'a str, String> {
    let at = header
        .find(&format!("'{key}'"))
        .or_else(|| header.find(&format!("\"{key}\"")))
        .ok_or_else(|| format!("no '{key}' entry"))?;
    let rest = &header[at + key.len() + 2..];
    let colon = rest.find(':').ok_or_else(|| format!("no ':' after '{key}'"))?;
    Ok(rest[colon + 1..].trim_start())
}

fn parse_header(header: &str) -> Result<(Kind, Vec<usize>), String> {
    let descr = field(header, "descr")?;
    let quote = descr.chars().next().filter(|c| *c == '\'' || *c == '"').ok_or("descr is not a string")?;
    let close = descr[1..].find(quote).ok_or("unterminated descr")?;
    let descr = &descr[1..1 + close];
    let (order, code) = descr.split_at(descr.len().min(1));
    let kind = match code {
        "f4" => Kind::F4,
        "f8" => Kind::F8,
        "u1" => Kind::U1,
        "i1" => Kind::I1,
        "u2" => Kind::U2,
        "i2" => Kind::I2,
        "u4" => Kind::U4,
        "i4" => Kind::I4,
        "u8" => Kind::U8,
        "i8" => Kind::I8,
        _ => return Err(format!("unsupported dtype '{descr}'; use float32, float64 or an integer type")),
    };
    let little = order == "<" || (order == "|" && kind.size() == 1) || (order == "=" && cfg!(target_endian = "little"));
    if !little {
        return Err(format!("dtype '{descr}' is not little-endian; save with arr.astype('<f4')"));
    }
    let fortran = field(header, "fortran_order")?;
    if fortran.starts_with("True") {
        return Err("fortran_order is True; save np.ascontiguousarray(arr) instead".into());
    }
    if !fortran.starts_with("False") {
        return Err("fortran_order is neither True nor False".into());
    }
    let shape = field(header, "shape")?;
    let shape = shape.strip_prefix('(').ok_or("shape is not a tuple")?;
    let close = shape.find(')').ok_or("unterminated shape tuple")?;
    let dims = shape[..close]
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.trim_end_matches('L').parse::<usize>().map_err(|_| format!("bad dimension '{s}'")))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((kind, dims))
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
            "{'descr': '>f4', 'fortran_order': False, 'shape': (1,), }\n",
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
    fn writer_rejects_wrong_length() {
        let dir = tempfile::tempdir().unwrap();
        let e = write_f32(&dir.path().join("w.npy"), &[2, 2], &[1.0]).unwrap_err();
        assert!(matches!(e, DataError::Shape { .. }));
    }
}
