//! The `gdal` feature's reader (`alfd_worlds::nav::gdal_raster`) against the
//! pure-Rust GeoTIFF reader on the bundled real DEM, and on a format only GDAL
//! reads. Built only with `--features gdal` (it needs the system GDAL).

use alfd_framework::error::DataError;
use alfd_framework::grid::Shape;
use alfd_worlds::nav::gdal_raster::read;
use std::path::PathBuf;

fn dem() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs/data/dem/jacksboro_dem.tif")
}

#[test]
fn reads_the_bundled_dem_exactly_as_the_geotiff_reader() {
    let (a, b) = (read(&dem()).unwrap(), alfd_framework::geotiff::read(&dem()).unwrap());
    assert_eq!(a.shape, b.shape);
    assert_eq!(a.bands.len(), 1);
    assert_eq!(a.bands, b.bands, "identical samples");
    assert_eq!(a.nodata, b.nodata);
    assert_eq!(a.nodata, Some(-32768.0));
    let (ga, gb) = (a.georef.unwrap(), b.georef.unwrap());
    assert_eq!(ga.pixel_scale, gb.pixel_scale);
    assert_eq!(ga.tiepoint[3..5], gb.tiepoint[3..5]);
    // geographic NAD83 (EPSG:4269), as the file's own GeoKeys say
    assert_eq!(ga.key(1024), Some(2));
    assert_eq!(ga.key(2048), gb.key(2048));
    let (ca, cb) = (ga.cell_size_m(a.shape).unwrap(), gb.cell_size_m(b.shape).unwrap());
    assert_eq!(ca, cb);
    assert!(ca[0] > ca[1], "3 arc-second cells at 36.6° N are taller than wide: {ca:?}");
}

#[test]
fn unreadable_files_are_data_errors_naming_the_file() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("not_a_raster.asc");
    std::fs::write(&p, "this is no raster\n").unwrap();
    let e = read(&p).unwrap_err();
    assert!(matches!(&e, DataError::Read { file, .. } if file == &p), "{e}");
    assert!(e.to_string().contains("GDAL cannot open it"), "{e}");
}

#[test]
fn an_ascii_grid_is_read_with_its_cell_size_and_nodata() {
    // ESRI ASCII grid: a format only GDAL reads here; no CRS, so the cell size's unit is unknown
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("tiny.asc");
    let text = "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 5\nNODATA_value -9999\n1 2 3\n4 -9999 6\n";
    std::fs::write(&p, text).unwrap();
    let g = read(&p).unwrap();
    assert_eq!(g.shape, Shape::new(2, 3));
    assert_eq!(g.bands, vec![vec![1.0, 2.0, 3.0, 4.0, -9999.0, 6.0]]);
    assert_eq!(g.nodata, Some(-9999.0));
    let r = g.georef.unwrap();
    assert_eq!(r.pixel_scale, [5.0, 5.0, 0.0]);
    assert!(r.cell_size_m(g.shape).unwrap_err().contains("unit is unknown"));
}
