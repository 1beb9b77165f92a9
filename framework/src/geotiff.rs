//! GeoTIFF rasters in and out, through the pure-Rust `tiff` crate.
//!
//! [`read`] decodes a (Geo)TIFF into row-major `f32` bands: one or more
//! samples per pixel (greyscale, RGB(A) or GDAL's multi-band layout), either
//! interleaved or planar, stored as unsigned or signed integers of 8–64 bits
//! or as 16/32/64-bit floats, uncompressed, LZW or Deflate. It returns the
//! georeferencing it finds ([`GeoRef`]: `ModelPixelScaleTag`,
//! `ModelTiepointTag` and the GeoKey directory) and the GDAL nodata value
//! (tag 42113), so callers can mask those cells. [`write_f64`] writes one
//! band back with the georeferencing of the input, which QGIS or GDAL then
//! place exactly over it.
//!
//! Integer samples above 2²⁴ lose precision in `f32`. Rotated or sheared
//! rasters (`ModelTransformationTag` without a pixel scale), palette and
//! YCbCr images, and JPEG compression are refused with a [`DataError`] that
//! names the file and the tag.

use crate::error::DataError;
use crate::grid::{Grid, Shape};
use std::io::BufReader;
use std::path::Path;
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::encoder::{TiffEncoder, colortype};
use tiff::tags::Tag;
use tiff::{ColorType, TiffError};

/// TIFF tag of GDAL's nodata value (an ASCII number, e.g. `-32768` or `nan`).
pub const TAG_GDAL_NODATA: u16 = 42113;

/// GeoKey `GTModelTypeGeoKey`: 1 projected, 2 geographic (latitude/longitude), 3 geocentric.
pub const KEY_MODEL_TYPE: u16 = 1024;
/// GeoKey `GeogAngularUnitsGeoKey` (9102 = degree).
pub const KEY_ANGULAR_UNITS: u16 = 2054;
/// GeoKey `ProjLinearUnitsGeoKey` (9001 metre, 9002 foot, 9003 US survey foot).
pub const KEY_LINEAR_UNITS: u16 = 3076;

/// Where a raster lies on the Earth: the GeoTIFF tags that place it, kept
/// as they were read so that outputs can be written with the same ones.
#[derive(Debug, Clone, PartialEq)]
pub struct GeoRef {
    /// `ModelPixelScaleTag`: pixel size `(x, y, z)` in the model's units
    /// (metres, feet or degrees); `y` is positive when rows run southwards.
    pub pixel_scale: [f64; 3],
    /// `ModelTiepointTag`: raster point `(i, j, k)` (column, row, 0) and the
    /// model point `(x, y, z)` it is tied to.
    pub tiepoint: [f64; 6],
    /// `GeoKeyDirectoryTag`, as stored (header of four shorts, then four per key).
    pub geo_keys: Vec<u16>,
    /// `GeoDoubleParamsTag` (empty when absent).
    pub geo_doubles: Vec<f64>,
    /// `GeoAsciiParamsTag` ("" when absent).
    pub geo_ascii: String,
}

impl GeoRef {
    /// Georeferencing of a raster whose top-left corner is at model point
    /// `(x, y)` with pixels `dx` wide and `dy` high, in a projected CRS in metres
    /// (`EPSG` code `epsg`, e.g. 32616 for UTM zone 16N).
    pub fn projected_m(x: f64, y: f64, dx: f64, dy: f64, epsg: u16) -> Self {
        Self {
            pixel_scale: [dx, dy, 0.0],
            tiepoint: [0.0, 0.0, 0.0, x, y, 0.0],
            // version 1.1.0, 3 keys: model type projected, raster pixel-is-area,
            // projected CRS code, linear unit metre
            geo_keys: vec![1, 1, 0, 4, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, epsg, 3076, 0, 1, 9001],
            geo_doubles: Vec::new(),
            geo_ascii: String::new(),
        }
    }

    /// Georeferencing of a raster in WGS 84 latitude/longitude (EPSG:4326)
    /// whose top-left corner is at (`lon`, `lat`) degrees, with pixels
    /// `dlon` × `dlat` degrees.
    pub fn geographic_deg(lon: f64, lat: f64, dlon: f64, dlat: f64) -> Self {
        Self {
            pixel_scale: [dlon, dlat, 0.0],
            tiepoint: [0.0, 0.0, 0.0, lon, lat, 0.0],
            geo_keys: vec![1, 1, 0, 4, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326, 2054, 0, 1, 9102],
            geo_doubles: Vec::new(),
            geo_ascii: String::new(),
        }
    }

    /// The value of a short-valued GeoKey stored in the directory itself.
    pub fn key(&self, id: u16) -> Option<u16> {
        let n = usize::from(*self.geo_keys.get(3)?);
        self.geo_keys.get(4..4 + 4 * n)?.chunks_exact(4).find(|k| k[0] == id && k[1] == 0).map(|k| k[3])
    }

    /// Ground size of a cell `(dy, dx)` in metres for a raster of `shape`.
    ///
    /// Projected rasters convert the pixel scale by the linear unit
    /// (`ProjLinearUnitsGeoKey`; metres when the key is absent). Geographic
    /// (latitude/longitude) rasters measure a degree of latitude and of
    /// longitude on the WGS 84 ellipsoid at the raster's centre latitude, so
    /// cells are not square away from the equator (3″ SRTM at 36.6° N:
    /// 92.5 m × 74.6 m). The error says what is unsupported.
    pub fn cell_size_m(&self, shape: Shape) -> Result<[f64; 2], String> {
        let [sx, sy, _] = self.pixel_scale;
        if !(sx.is_finite() && sy.is_finite() && sx > 0.0 && sy != 0.0) {
            return Err(format!("ModelPixelScaleTag is ({sx}, {sy}); pixel sizes must be finite and > 0"));
        }
        let sy = sy.abs();
        match self.key(KEY_MODEL_TYPE) {
            Some(1) => {
                let unit = match self.key(KEY_LINEAR_UNITS) {
                    None | Some(9001) => 1.0,
                    Some(9002) => 0.3048,
                    Some(9003) => 1200.0 / 3937.0,
                    Some(u) => {
                        return Err(format!(
                            "ProjLinearUnitsGeoKey (3076) is {u}; supported: 9001 metre, 9002 foot, 9003 US survey foot"
                        ));
                    }
                };
                Ok([sy * unit, sx * unit])
            }
            Some(2) => {
                if let Some(u) = self.key(KEY_ANGULAR_UNITS).filter(|&u| u != 9102) {
                    return Err(format!("GeogAngularUnitsGeoKey (2054) is {u}; supported: 9102 degree"));
                }
                let lat = self.tiepoint[4] - (shape.rows as f64 / 2.0 - self.tiepoint[1]) * sy;
                if !(-90.0..=90.0).contains(&lat) {
                    return Err(format!("the raster's centre latitude is {lat}°, outside [-90, 90]"));
                }
                // WGS 84: meridional (M) and prime-vertical (N) radii of curvature
                let (a, e2) = (6_378_137.0f64, 6.694_379_990_14e-3f64);
                let (s, c) = lat.to_radians().sin_cos();
                let w = 1.0 - e2 * s * s;
                let m = a * (1.0 - e2) / w.powf(1.5);
                let n = a / w.sqrt();
                let deg = std::f64::consts::PI / 180.0;
                Ok([m * sy * deg, n * c * sx * deg])
            }
            Some(t) => Err(format!(
                "GTModelTypeGeoKey (1024) is {t}; supported: 1 projected, 2 geographic (latitude/longitude)"
            )),
            None => {
                Err("the GeoKey directory has no GTModelTypeGeoKey (1024), so the pixel size's unit is unknown".into())
            }
        }
    }
}

/// Where an output raster lies ([`GeoRef`]) and which of its cells have no
/// data (written as NaN, with a `nan` nodata tag).
#[derive(Debug, Clone, Copy, Default)]
pub struct Placement<'a> {
    /// The georeferencing, if the inputs had one.
    pub georef: Option<&'a GeoRef>,
    /// One flag per cell, true = no data.
    pub nodata: Option<&'a [bool]>,
}

impl Placement<'_> {
    /// `values` as a GeoTIFF placed here: masked cells NaN, a `nan` nodata tag when some are.
    pub fn encode(&self, values: &Grid<f64>) -> Result<Vec<u8>, TiffError> {
        match self.nodata.filter(|m| m.len() == values.shape().len()) {
            Some(mask) => {
                let mut v = values.clone();
                for (x, _) in v.as_mut_slice().iter_mut().zip(mask).filter(|(_, m)| **m) {
                    *x = f64::NAN;
                }
                encode_f64(&v, self.georef, Some(f64::NAN))
            }
            None => encode_f64(values, self.georef, None),
        }
    }
}

/// A decoded raster: bands, and what the file says about them.
#[derive(Debug, Clone, PartialEq)]
pub struct GeoTiff {
    /// Rows × columns.
    pub shape: Shape,
    /// One row-major band per sample of a pixel, in file order.
    pub bands: Vec<Vec<f32>>,
    /// The GDAL nodata value (tag 42113), as `f32` like the bands; NaN when the tag says `nan`.
    pub nodata: Option<f32>,
    /// The georeferencing, when the file has a pixel scale and a tie point.
    pub georef: Option<GeoRef>,
}

impl GeoTiff {
    /// True when `v` is the nodata value (NaN matches a `nan` nodata).
    pub fn is_nodata(&self, v: f32) -> bool {
        match self.nodata {
            Some(n) if n.is_nan() => v.is_nan(),
            Some(n) => v == n,
            None => false,
        }
    }
}

fn read_err(file: &Path, message: impl Into<String>) -> DataError {
    DataError::Read { file: file.to_path_buf(), message: message.into() }
}

fn tiff_err(file: &Path, what: &str, e: &TiffError) -> DataError {
    read_err(file, format!("{what}: {e}"))
}

fn to_f32(r: DecodingResult) -> Vec<f32> {
    // f32 holds every 8/16-bit value exactly; wider integers round (documented)
    match r {
        DecodingResult::U8(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::U32(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::U64(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::I8(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::I32(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::I64(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::F16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::F32(v) => v,
        DecodingResult::F64(v) => v.into_iter().map(|x| x as f32).collect(),
    }
}

/// Reads the first image of a (Geo)TIFF file; see the module docs for what is supported.
pub fn read(file: &Path) -> Result<GeoTiff, DataError> {
    let f = std::fs::File::open(file).map_err(|e| read_err(file, e.to_string()))?;
    let mut d = Decoder::new(BufReader::new(f))
        .map_err(|e| tiff_err(file, "not a readable TIFF file", &e))?
        .with_limits(Limits::unlimited());
    let (w, h) = d.dimensions().map_err(|e| tiff_err(file, "ImageWidth/ImageLength", &e))?;
    let samples = match d.colortype().map_err(|e| tiff_err(file, "unsupported pixel layout", &e))? {
        ColorType::Gray(_) => 1,
        ColorType::GrayA(_) => 2,
        ColorType::RGB(_) => 3,
        ColorType::RGBA(_) => 4,
        ColorType::Multiband { num_samples, .. } => usize::from(num_samples),
        other => {
            return Err(read_err(
                file,
                format!(
                    "PhotometricInterpretation gives colour type {other:?}; supported: greyscale, RGB(A) and multi-band rasters"
                ),
            ));
        }
    };
    let nodata = match d.find_tag(Tag::GdalNodata) {
        Ok(None) => None,
        Ok(Some(v)) => {
            let text = v.into_string().map_err(|e| tiff_err(file, "GDAL_NODATA tag (42113)", &e))?;
            let t = text.trim().trim_end_matches('\0');
            let parsed = t.parse::<f64>().ok().or_else(|| t.eq_ignore_ascii_case("nan").then_some(f64::NAN));
            let Some(n) = parsed else {
                return Err(read_err(file, format!("GDAL_NODATA tag (42113) is \"{t}\", not a number")));
            };
            Some(n as f32)
        }
        Err(e) => return Err(tiff_err(file, "GDAL_NODATA tag (42113)", &e)),
    };
    let georef = read_georef(file, &mut d)?;
    let mut buf = DecodingResult::F32(Vec::new());
    let layout = d.read_image_to_buffer(&mut buf).map_err(|e| tiff_err(file, "cannot decode the image data", &e))?;
    let planar = layout.planes > 1;
    if buf.as_buffer(0).as_bytes().len() < layout.complete_len {
        return Err(read_err(file, "the image's planes do not fit in memory together"));
    }
    let (rows, cols) = (h as usize, w as usize);
    let n = rows * cols;
    let data = to_f32(buf);
    if data.len() < n * samples {
        return Err(read_err(file, format!("expected {} samples, decoded {}", n * samples, data.len())));
    }
    let bands: Vec<Vec<f32>> = if samples == 1 {
        let mut v = data;
        v.truncate(n);
        vec![v]
    } else if planar {
        data.chunks_exact(n).take(samples).map(<[f32]>::to_vec).collect()
    } else {
        (0..samples).map(|b| data.iter().skip(b).step_by(samples).take(n).copied().collect()).collect()
    };
    Ok(GeoTiff { shape: Shape::new(rows, cols), bands, nodata, georef })
}

fn read_georef<R: std::io::Read + std::io::Seek>(file: &Path, d: &mut Decoder<R>) -> Result<Option<GeoRef>, DataError> {
    let tag = |d: &mut Decoder<R>, t: Tag, name: &str| -> Result<Option<Vec<f64>>, DataError> {
        match d.find_tag(t) {
            Ok(None) => Ok(None),
            Ok(Some(v)) => v.into_f64_vec().map(Some).map_err(|e| tiff_err(file, name, &e)),
            Err(e) => Err(tiff_err(file, name, &e)),
        }
    };
    let scale = tag(d, Tag::ModelPixelScaleTag, "ModelPixelScaleTag (33550)")?;
    let tie = tag(d, Tag::ModelTiepointTag, "ModelTiepointTag (33922)")?;
    let transform = tag(d, Tag::ModelTransformationTag, "ModelTransformationTag (34264)")?;
    let (scale, tie) = match (scale, tie) {
        (Some(s), Some(t)) => (s, t),
        (None, None) if transform.is_some() => {
            return Err(read_err(
                file,
                "ModelTransformationTag (34264): rotated or sheared rasters are not supported; \
                 warp the raster to north-up first (e.g. gdalwarp)",
            ));
        }
        (None, None) => return Ok(None),
        (Some(_), None) => return Err(read_err(file, "ModelPixelScaleTag (33550) without a ModelTiepointTag (33922)")),
        (None, Some(_)) => {
            return Err(read_err(file, "ModelTiepointTag (33922) without a ModelPixelScaleTag (33550): not supported"));
        }
    };
    if scale.len() < 2 || tie.len() < 6 {
        return Err(read_err(
            file,
            format!(
                "ModelPixelScaleTag has {} values and ModelTiepointTag {}; expected 3 and 6",
                scale.len(),
                tie.len()
            ),
        ));
    }
    let geo_keys = match d.find_tag(Tag::GeoKeyDirectoryTag) {
        Ok(Some(v)) => v.into_u16_vec().map_err(|e| tiff_err(file, "GeoKeyDirectoryTag (34735)", &e))?,
        Ok(None) => Vec::new(),
        Err(e) => return Err(tiff_err(file, "GeoKeyDirectoryTag (34735)", &e)),
    };
    let geo_doubles = tag(d, Tag::GeoDoubleParamsTag, "GeoDoubleParamsTag (34736)")?.unwrap_or_default();
    let geo_ascii = match d.find_tag(Tag::GeoAsciiParamsTag) {
        Ok(Some(v)) => v.into_string().map_err(|e| tiff_err(file, "GeoAsciiParamsTag (34737)", &e))?,
        Ok(None) => String::new(),
        Err(e) => return Err(tiff_err(file, "GeoAsciiParamsTag (34737)", &e)),
    };
    Ok(Some(GeoRef {
        pixel_scale: [scale[0], scale[1], scale.get(2).copied().unwrap_or(0.0)],
        tiepoint: [tie[0], tie[1], tie[2], tie[3], tie[4], tie[5]],
        geo_keys,
        geo_doubles,
        geo_ascii,
    }))
}

fn write_err(file: &Path, e: impl std::fmt::Display) -> DataError {
    DataError::Read { file: file.to_path_buf(), message: format!("cannot write the GeoTIFF: {e}") }
}

/// Encodes one float64 band as a GeoTIFF in memory, with `georef`'s tags
/// and, when given, a GDAL nodata value (NaN is written as `nan`).
pub fn encode_f64(values: &Grid<f64>, georef: Option<&GeoRef>, nodata: Option<f64>) -> Result<Vec<u8>, TiffError> {
    let mut out = std::io::Cursor::new(Vec::new());
    let s = values.shape();
    encode::<colortype::Gray64Float, _>(&mut out, s, values.as_slice(), georef, nodata)?;
    Ok(out.into_inner())
}

/// Writes `values` as a single-band float64 GeoTIFF (see [`encode_f64`]).
pub fn write_f64(
    file: &Path,
    values: &Grid<f64>,
    georef: Option<&GeoRef>,
    nodata: Option<f64>,
) -> Result<(), DataError> {
    let bytes = encode_f64(values, georef, nodata).map_err(|e| write_err(file, e))?;
    std::fs::write(file, bytes).map_err(|e| write_err(file, e))
}

/// Encodes `data` (pixel-interleaved samples of colour type `C`) with
/// georeferencing and nodata tags. The building block of [`encode_f64`];
/// tests use it to write files of every sample type.
pub fn encode<C, W>(
    out: &mut W,
    shape: Shape,
    data: &[C::Inner],
    georef: Option<&GeoRef>,
    nodata: Option<f64>,
) -> Result<(), TiffError>
where
    C: colortype::ColorType,
    [C::Inner]: tiff::encoder::TiffValue,
    W: std::io::Write + std::io::Seek,
{
    let too_big = |_| TiffError::LimitsExceeded;
    let (w, h) = (u32::try_from(shape.cols).map_err(too_big)?, u32::try_from(shape.rows).map_err(too_big)?);
    let mut enc = TiffEncoder::new(out)?;
    let mut img = enc.new_image::<C>(w, h)?;
    if let Some(g) = georef {
        let e = img.encoder();
        e.write_tag(Tag::ModelPixelScaleTag, &g.pixel_scale[..])?;
        e.write_tag(Tag::ModelTiepointTag, &g.tiepoint[..])?;
        if !g.geo_keys.is_empty() {
            e.write_tag(Tag::GeoKeyDirectoryTag, &g.geo_keys[..])?;
        }
        if !g.geo_doubles.is_empty() {
            e.write_tag(Tag::GeoDoubleParamsTag, &g.geo_doubles[..])?;
        }
        if !g.geo_ascii.is_empty() {
            e.write_tag(Tag::GeoAsciiParamsTag, g.geo_ascii.as_str())?;
        }
    }
    if let Some(n) = nodata {
        let text = if n.is_nan() { "nan".to_string() } else { n.to_string() };
        img.encoder().write_tag(Tag::GdalNodata, text.as_str())?;
    }
    img.write_data(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three float32 samples per pixel (GDAL's multi-band layout, interleaved).
    struct Bands3F32;
    impl colortype::ColorType for Bands3F32 {
        type Inner = f32;
        const TIFF_VALUE: tiff::tags::PhotometricInterpretation = tiff::tags::PhotometricInterpretation::BlackIsZero;
        const BITS_PER_SAMPLE: &'static [u16] = &[32, 32, 32];
        const SAMPLE_FORMAT: &'static [tiff::tags::SampleFormat] = &[tiff::tags::SampleFormat::IEEEFP; 3];
        fn horizontal_predict(_: &[f32], _: &mut Vec<f32>) {
            unreachable!("floats are written without a predictor")
        }
    }

    use std::path::PathBuf;

    fn write_file<C>(
        dir: &tempfile::TempDir,
        name: &str,
        shape: Shape,
        data: &[C::Inner],
        g: Option<&GeoRef>,
        nodata: Option<f64>,
    ) -> PathBuf
    where
        C: colortype::ColorType,
        [C::Inner]: tiff::encoder::TiffValue,
    {
        let p = dir.path().join(name);
        let mut f = std::fs::File::create(&p).unwrap();
        encode::<C, _>(&mut f, shape, data, g, nodata).unwrap();
        p
    }

    #[test]
    fn float32_band_with_projected_non_square_pixels() {
        let dir = tempfile::tempdir().unwrap();
        let s = Shape::new(3, 4);
        let v: Vec<f32> = (0..12).map(|i| i as f32 * 0.5 - 1.25).collect();
        let g = GeoRef::projected_m(500_000.0, 4_100_000.0, 30.0, 20.0, 32616);
        let p = write_file::<colortype::Gray32Float>(&dir, "a.tif", s, &v, Some(&g), None);
        let t = read(&p).unwrap();
        assert_eq!(t.shape, s);
        assert_eq!(t.bands, vec![v]);
        assert_eq!(t.nodata, None);
        assert_eq!(t.georef.as_ref(), Some(&g));
        assert_eq!(g.key(3072), Some(32616));
        assert_eq!(t.georef.unwrap().cell_size_m(s).unwrap(), [20.0, 30.0]);
    }

    #[test]
    fn int16_with_nodata_and_geographic_cells() {
        let dir = tempfile::tempdir().unwrap();
        let s = Shape::new(4, 5);
        let mut v: Vec<i16> = (0..20).map(|i| 300 + i * 7).collect();
        v[7] = -32768;
        let g = GeoRef::geographic_deg(-84.41, 36.73, 1.0 / 1200.0, 1.0 / 1200.0);
        let p = write_file::<colortype::GrayI16>(&dir, "dem.tif", s, &v, Some(&g), Some(-32768.0));
        let t = read(&p).unwrap();
        assert_eq!(t.nodata, Some(-32768.0));
        assert!(t.is_nodata(t.bands[0][7]) && !t.is_nodata(t.bands[0][6]));
        assert_eq!(t.bands[0][6], 342.0);
        let [dy, dx] = t.georef.unwrap().cell_size_m(s).unwrap();
        // 3 arc-seconds at 36.73 N on WGS 84 (direct formula: a(1-e2)/W^1.5 and a cos(lat)/W^0.5)
        assert!((dy - 92.48).abs() < 0.05, "dy {dy}");
        assert!((dx - 74.45).abs() < 0.05, "dx {dx}");
    }

    #[test]
    fn multi_band_and_nan_nodata() {
        let dir = tempfile::tempdir().unwrap();
        let s = Shape::new(2, 3);
        let mut v: Vec<f32> = (0..18).map(|i| i as f32).collect();
        v[4] = f32::NAN; // pixel 1, band 1
        let p = write_file::<Bands3F32>(&dir, "m.tif", s, &v, None, Some(f64::NAN));
        let t = read(&p).unwrap();
        assert_eq!(t.bands.len(), 3);
        assert_eq!(t.bands[0], vec![0.0, 3.0, 6.0, 9.0, 12.0, 15.0]);
        assert_eq!(t.bands[2], vec![2.0, 5.0, 8.0, 11.0, 14.0, 17.0]);
        assert!(t.bands[1][1].is_nan() && t.is_nodata(t.bands[1][1]));
        assert!(t.georef.is_none());
        let rgb: Vec<u8> = (0..18).collect();
        let p = write_file::<colortype::RGB8>(&dir, "rgb.tif", s, &rgb, None, None);
        assert_eq!(read(&p).unwrap().bands[1], vec![1.0, 4.0, 7.0, 10.0, 13.0, 16.0]);
    }

    #[test]
    fn f64_round_trip_keeps_values_and_georeferencing() {
        let s = Shape::new(5, 2);
        let grid = Grid::from_vec(s, (0..10).map(|i| 1.0 + f64::from(i) / 3.0).collect());
        let g = GeoRef::geographic_deg(10.0, 50.0, 0.001, 0.002);
        let bytes = encode_f64(&grid, Some(&g), Some(f64::NAN)).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.tif");
        std::fs::write(&p, bytes).unwrap();
        let t = read(&p).unwrap();
        assert_eq!(t.georef, Some(g));
        assert!(t.nodata.unwrap().is_nan());
        let want: Vec<f32> = grid.as_slice().iter().map(|&x| x as f32).collect();
        assert_eq!(t.bands[0], want);
    }

    #[test]
    fn errors_name_the_file_and_tag() {
        let dir = tempfile::tempdir().unwrap();
        let junk = dir.path().join("junk.tif");
        std::fs::write(&junk, b"not a tiff").unwrap();
        let e = read(&junk).unwrap_err();
        assert!(matches!(&e, DataError::Read { file, .. } if *file == junk), "{e}");
        let e = read(&dir.path().join("missing.tif")).unwrap_err();
        assert!(matches!(e, DataError::Read { .. }), "{e}");
        let s = Shape::new(2, 2);
        let p = write_file::<colortype::Gray8>(&dir, "n.tif", s, &[1, 2, 3, 4], None, None);
        // a nodata tag that is not a number
        let mut bytes = Vec::new();
        {
            let mut c = std::io::Cursor::new(&mut bytes);
            let mut enc = TiffEncoder::new(&mut c).unwrap();
            let mut img = enc.new_image::<colortype::Gray8>(2, 2).unwrap();
            img.encoder().write_tag(Tag::GdalNodata, "none").unwrap();
            img.write_data(&[1, 2, 3, 4]).unwrap();
        }
        std::fs::write(&p, bytes).unwrap();
        let e = read(&p).unwrap_err().to_string();
        assert!(e.contains("n.tif") && e.contains("42113") && e.contains("none"), "{e}");
        // units the cell size cannot be derived from
        let mut g = GeoRef::projected_m(0.0, 0.0, 1.0, 1.0, 32616);
        g.geo_keys[19] = 9036; // kilometre
        assert!(g.cell_size_m(s).unwrap_err().contains("3076"));
        g.geo_keys = Vec::new();
        assert!(g.cell_size_m(s).unwrap_err().contains("1024"));
    }
}
