//! Any raster GDAL reads (feature `gdal`: the `gdal` crate over the system
//! library, e.g. Debian's `libgdal-dev`), decoded into the same
//! [`GeoTiff`] value as the pure-Rust GeoTIFF reader, so the raster world
//! treats it the same way: bands, nodata mask, cell size, georeferenced
//! outputs.
//!
//! * **Bands**: every band of the dataset, read as `f32` in row-major
//!   order (GDAL converts the sample type; integers above 2²⁴ round, as
//!   with the pure-Rust reader).
//! * **Nodata**: the bands' nodata value (GDAL's `GetNoDataValue`, NaN
//!   included); bands with different nodata values are refused, since one
//!   value masks the whole stack.
//! * **Georeferencing**: the geotransform `(x0, dx, rx, y0, ry, dy)`
//!   becomes a [`GeoRef`] with pixel scale `(dx, −dy)` tied at the top-left
//!   corner, in the CRS's EPSG code: a geographic CRS in degrees, or a
//!   projected one in metres or (US survey) feet. So `cell_size_m = "auto"`
//!   measures the cells exactly as for a GeoTIFF (not square for
//!   latitude/longitude away from the equator), and the learned maps are
//!   written back as GeoTIFFs placed over the input. Rotated or sheared
//!   rasters (`rx`, `ry` ≠ 0) are refused, as are CRSs without an EPSG code
//!   or with other units. A dataset without a geotransform has no
//!   georeferencing (cells 3 m unless `cell_size_m` says otherwise); one
//!   with a geotransform but no CRS is placed in unknown units, so
//!   `cell_size_m = "auto"` refuses it and a given cell size is needed.
//!
//! The raster world uses it for band files whose extension the pure-Rust
//! readers do not know (`.asc`, `.img`, `.vrt`, `.nc`, `.jp2`, …). Its tests
//! are `worlds/tests/gdal.rs` (built only with the feature).

use alfd_framework::error::DataError;
use alfd_framework::geotiff::{GeoRef, GeoTiff};
use alfd_nav::grid::Shape;
use gdal::Dataset;
use gdal::spatial_ref::SpatialRef;
use std::path::Path;

fn err(file: &Path, message: impl Into<String>) -> DataError {
    DataError::Read { file: file.to_path_buf(), message: message.into() }
}

/// Reads every band of the raster at `file` through GDAL.
///
/// # Errors
/// A [`DataError`] naming the file: GDAL cannot open or read it, it has no
/// bands, its bands disagree on nodata, or its georeferencing is rotated or
/// in a CRS without an EPSG code or with unsupported units.
pub fn read(file: &Path) -> Result<GeoTiff, DataError> {
    let ds = Dataset::open(file).map_err(|e| err(file, format!("GDAL cannot open it: {e}")))?;
    let (cols, rows) = ds.raster_size();
    let count = ds.raster_count();
    if count == 0 || rows == 0 || cols == 0 {
        return Err(err(file, format!("expected a non-empty raster, found {rows} x {cols} with {count} bands")));
    }
    let mut bands = Vec::with_capacity(count);
    let mut nodata: Option<Option<f64>> = None;
    for i in 1..=count {
        let band = ds.rasterband(i).map_err(|e| err(file, format!("band {i}: {e}")))?;
        let nd = band.no_data_value();
        match nodata {
            None => nodata = Some(nd),
            Some(first) if same_nodata(first, nd) => {}
            Some(first) => {
                return Err(err(
                    file,
                    format!(
                        "band {i} has nodata {} but band 1 has {}; one nodata value must hold for every band",
                        show(nd),
                        show(first)
                    ),
                ));
            }
        }
        let buf = band
            .read_as::<f32>((0, 0), (cols, rows), (cols, rows), None)
            .map_err(|e| err(file, format!("band {i}: cannot read the samples: {e}")))?;
        bands.push(buf.data().to_vec());
    }
    let georef = georef(file, &ds)?;
    Ok(GeoTiff { shape: Shape::new(rows, cols), bands, nodata: nodata.flatten().map(|v| v as f32), georef })
}

fn same_nodata(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (Some(x), Some(y)) => x == y || (x.is_nan() && y.is_nan()),
        (None, None) => true,
        _ => false,
    }
}

fn show(v: Option<f64>) -> String {
    v.map_or_else(|| "none".to_string(), |x| x.to_string())
}

/// The [`GeoRef`] of `ds`, or `None` without a geotransform.
fn georef(file: &Path, ds: &Dataset) -> Result<Option<GeoRef>, DataError> {
    let Ok(gt) = ds.geo_transform() else { return Ok(None) };
    let [x0, dx, rx, y0, ry, dy] = gt;
    if rx != 0.0 || ry != 0.0 {
        return Err(err(
            file,
            format!(
                "the geotransform ({x0}, {dx}, {rx}, {y0}, {ry}, {dy}) is rotated or sheared; \
                 warp the raster to north-up first (e.g. gdalwarp)"
            ),
        ));
    }
    let Ok(srs) = ds.spatial_ref() else {
        // placed, in unknown units: `cell_size_m = "auto"` then says so, a
        // given cell size works
        return Ok(Some(GeoRef {
            pixel_scale: [dx, -dy, 0.0],
            tiepoint: [0.0, 0.0, 0.0, x0, y0, 0.0],
            geo_keys: Vec::new(),
            geo_doubles: Vec::new(),
            geo_ascii: String::new(),
        }));
    };
    let epsg = epsg_of(file, &srs)?;
    let r = if srs.is_geographic() {
        let unit = srs.angular_units();
        if (unit - std::f64::consts::PI / 180.0).abs() > 1e-12 {
            return Err(err(file, format!("the geographic CRS's angular unit is {unit} rad; supported: degree")));
        }
        let mut g = GeoRef::geographic_deg(x0, y0, dx, -dy);
        set_key(&mut g, 2048, epsg);
        g
    } else if srs.is_projected() {
        let unit = srs.linear_units();
        let code = if (unit - 1.0).abs() < 1e-12 {
            9001
        } else if (unit - 0.3048).abs() < 1e-12 {
            9002
        } else if (unit - 1200.0 / 3937.0).abs() < 1e-12 {
            9003
        } else {
            return Err(err(
                file,
                format!("the projected CRS's linear unit is {unit} m; supported: metre, foot, US survey foot"),
            ));
        };
        let mut g = GeoRef::projected_m(x0, y0, dx, -dy, epsg);
        set_key(&mut g, 3076, code);
        g
    } else {
        return Err(err(file, "its CRS is neither geographic nor projected (e.g. geocentric): not supported"));
    };
    Ok(Some(r))
}

/// The CRS's EPSG code, as a GeoKey value.
fn epsg_of(file: &Path, srs: &SpatialRef) -> Result<u16, DataError> {
    let code = srs.auth_code().map_err(|e| err(file, format!("its CRS has no EPSG code ({e}); reproject it first")))?;
    u16::try_from(code)
        .map_err(|_| err(file, format!("its CRS's EPSG code {code} does not fit a GeoKey (at most 65535)")))
}

/// Sets the short GeoKey `id` of `g`'s directory to `value` (the keys the
/// constructors write).
fn set_key(g: &mut GeoRef, id: u16, value: u16) {
    if let Some(k) = g.geo_keys.chunks_exact_mut(4).skip(1).find(|k| k[0] == id) {
        k[3] = value;
    }
}
