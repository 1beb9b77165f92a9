//! `raster`: a navigation world loaded from files (DESIGN §3 "World").
//!
//! Feature bands come from one H×W×C `.npy` (`features`; an H×W array is one
//! band) and/or a list of single-band files (`bands`: H×W `.npy`, or 8/16-bit
//! greyscale PNG whose grey levels are used as they are). All bands must
//! share one H×W. With `elevation_band` set, `slope` (degrees, Horn's method
//! with `cell_size_m`) and `roughness` (metres: 3×3 standard deviation of
//! the elevation's departure from its local mean) are derived and appended, and the slope is also put in
//! the hidden truth. An optional `true_cost` `.npy` (H×W, finite and > 0) is
//! the hidden true cost a simulated expert (`optimal-expert` with
//! `source = "raster"` or `"auto"`) plans on.
//!
//! Relative paths are resolved against the working directory of the run.
//! Files are read on the first repetition and shared by later ones. Every
//! data problem is a [`DataError`] naming the file: a NaN or infinity names
//! its row, column and band (1-based, with the NumPy index), a wrong shape
//! says what was expected and found, an unreadable file or bad header says so.

use super::npy::{self, fmt_shape};
use super::ops::{roughness, slope_deg};
use super::synthetic::interleave;
use alfd_framework::error::{ConfigError, DataError, Error, ParamError};
use alfd_framework::grid::{CostGrid, FeatureRaster, Grid, Shape};
use alfd_framework::nav::{NavTruth, NavView, Navigation};
use alfd_framework::params::{Params, check};
use alfd_framework::planner::Planner;
use alfd_framework::rng::StreamRng;
use alfd_framework::world::{Scene, World};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

alfd_framework::params! {
    /// Parameters of the `raster` world.
    #[derive(Debug, Clone, PartialEq)]
    pub struct RasterParams {
        /// path of an HxWxC (or HxW) float .npy of feature bands; "" = none
        pub features: String = String::new(),
        /// paths of single-band files (HxW .npy or 8/16-bit greyscale .png), appended after `features`
        pub bands: Vec<String> = Vec::new(),
        /// names of all bands in order; empty = band_0.. for `features` and file stems for `bands`
        pub band_names: Vec<String> = Vec::new(),
        /// band (metres) to derive `slope` (degrees) and `roughness` (3x3 std of detrended elevation) from; "" =
        /// none
        pub elevation_band: String = String::new(),
        /// ground size of a cell in metres (> 0), used for the slope
        pub cell_size_m: f64 = 3.0,
        /// path of an HxW .npy of true costs (finite, > 0) for a simulated expert; "" = none
        pub true_cost: String = String::new(),
        /// minimum start-goal distance of random queries in cells; 0 = max(rows, cols) / 8
        pub min_separation: u32 = 0,
    }
}

impl Params for RasterParams {
    fn validate(&self) -> Result<(), ParamError> {
        if self.features.is_empty() && self.bands.is_empty() {
            return Err(ParamError::new("features", "\"\"", "a .npy path, or a non-empty `bands` list"));
        }
        if let Some(b) = self.bands.iter().find(|b| b.is_empty()) {
            return Err(ParamError::new("bands", format!("\"{b}\""), "a list of non-empty paths"));
        }
        for (i, n) in self.band_names.iter().enumerate() {
            if n.is_empty() {
                return Err(ParamError::new("band_names", "\"\"", "non-empty names"));
            }
            if self.band_names[..i].contains(n) {
                return Err(ParamError::new("band_names", format!("\"{n}\" twice"), "unique names"));
            }
        }
        check::positive("cell_size_m", self.cell_size_m)
    }
}

/// What the files hold, loaded once.
struct Loaded {
    features: Arc<FeatureRaster>,
    truth: Arc<NavTruth>,
}

/// The `raster` world.
pub struct RasterWorld {
    params: RasterParams,
    cache: Mutex<Option<Arc<Loaded>>>,
}

impl RasterWorld {
    /// A world reading the files of validated `params`.
    pub fn new(params: RasterParams) -> Self {
        Self { params, cache: Mutex::new(None) }
    }

    /// The scene, reading the files on first use.
    pub fn scene(&self, planner: Arc<dyn Planner>) -> Result<Scene<Navigation>, Error> {
        let loaded = {
            let mut guard = self.cache.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            match &*guard {
                Some(l) => Arc::clone(l),
                None => {
                    let l = Arc::new(load(&self.params)?);
                    *guard = Some(Arc::clone(&l));
                    l
                }
            }
        };
        let s = loaded.features.shape();
        let min_separation = if self.params.min_separation > 0 {
            self.params.min_separation
        } else {
            (s.rows.max(s.cols) / 8).max(1) as u32
        };
        let view = NavView {
            features: Arc::clone(&loaded.features),
            planner,
            cell_size_m: self.params.cell_size_m,
            min_separation,
        };
        Ok(Scene { view: Arc::new(view), truth: Arc::clone(&loaded.truth) })
    }
}

impl World<Navigation> for RasterWorld {
    fn name(&self) -> &'static str {
        "raster"
    }
    fn generate(&self, tools: &Arc<dyn Planner>, _rng: &mut StreamRng) -> Result<Scene<Navigation>, Error> {
        self.scene(Arc::clone(tools))
    }
}

fn shape_err(file: &Path, message: String) -> DataError {
    DataError::Shape { file: file.to_path_buf(), message }
}

/// One band (or a stack of bands) read from a file.
struct Stack {
    file: PathBuf,
    shape: Shape,
    bands: Vec<Vec<f32>>,
}

/// Splits an H×W×C (or H×W) array into C row-major bands.
fn split_bands(file: &Path, a: npy::NpyArray<f32>, max_dims: usize) -> Result<Stack, DataError> {
    let (rows, cols, nb) = match (a.shape.as_slice(), max_dims) {
        ([r, c], _) => (*r, *c, 1),
        ([r, c, b], 3) => (*r, *c, *b),
        ([r, c, 1], 2) => (*r, *c, 1),
        (_, 3) => {
            return Err(shape_err(
                file,
                format!("expected a (rows, cols, bands) or (rows, cols) array, found shape {}", fmt_shape(&a.shape)),
            ));
        }
        _ => {
            return Err(shape_err(
                file,
                format!("expected a single-band (rows, cols) array, found shape {}", fmt_shape(&a.shape)),
            ));
        }
    };
    if rows == 0 || cols == 0 || nb == 0 {
        return Err(shape_err(file, format!("expected a non-empty raster, found shape {}", fmt_shape(&a.shape))));
    }
    if rows > u32::MAX as usize || cols > u32::MAX as usize {
        return Err(shape_err(file, format!("raster of shape {} is too large", fmt_shape(&a.shape))));
    }
    let bands = if nb == 1 {
        vec![a.data]
    } else {
        (0..nb).map(|b| a.data.iter().skip(b).step_by(nb).copied().collect()).collect()
    };
    Ok(Stack { file: file.to_path_buf(), shape: Shape::new(rows, cols), bands })
}

fn read_png(file: &Path) -> Result<Stack, DataError> {
    let err = |m: String| DataError::Read { file: file.to_path_buf(), message: m };
    let img = image::io::Reader::open(file)
        .map_err(|e| err(e.to_string()))?
        .with_guessed_format()
        .map_err(|e| err(e.to_string()))?
        .decode()
        .map_err(|e| err(format!("cannot decode the image: {e}")))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let data: Vec<f32> = match img {
        image::DynamicImage::ImageLuma8(g) => g.into_raw().into_iter().map(f32::from).collect(),
        image::DynamicImage::ImageLuma16(g) => g.into_raw().into_iter().map(f32::from).collect(),
        other => {
            return Err(shape_err(
                file,
                format!("expected an 8- or 16-bit greyscale image, found colour type {:?}", other.color()),
            ));
        }
    };
    if w == 0 || h == 0 {
        return Err(shape_err(file, "expected a non-empty image".into()));
    }
    Ok(Stack { file: file.to_path_buf(), shape: Shape::new(h, w), bands: vec![data] })
}

fn read_band_file(file: &Path) -> Result<Stack, DataError> {
    let ext = file.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => read_png(file),
        Some("npy") => split_bands(file, npy::read::<f32>(file)?, 2),
        _ => Err(DataError::Read {
            file: file.to_path_buf(),
            message: "unknown band file type; use .npy or .png".into(),
        }),
    }
}

/// The first non-finite value of a band, as a [`DataError::BadValue`].
fn check_finite(file: &Path, shape: Shape, band: &[f32], index: usize, of: usize, name: &str) -> Result<(), DataError> {
    if let Some(i) = band.iter().position(|v| !v.is_finite()) {
        let (r, c) = (i / shape.cols, i % shape.cols);
        let np = if of > 1 { format!("[{r}, {c}, {index}]") } else { format!("[{r}, {c}]") };
        return Err(DataError::BadValue {
            file: file.to_path_buf(),
            row: r + 1,
            column: format!("{}, band {} ({name})", c + 1, index + 1),
            message: format!("value is {}; features must be finite (numpy index {np})", band[i]),
        });
    }
    Ok(())
}

fn load(p: &RasterParams) -> Result<Loaded, Error> {
    let mut stacks: Vec<Stack> = Vec::new();
    if !p.features.is_empty() {
        let f = Path::new(&p.features);
        stacks.push(split_bands(f, npy::read::<f32>(f)?, 3)?);
    }
    for b in &p.bands {
        stacks.push(read_band_file(Path::new(b))?);
    }
    let first = &stacks[0];
    let shape = first.shape;
    for s in &stacks[1..] {
        if s.shape != shape {
            return Err(shape_err(
                &s.file,
                format!(
                    "expected {}x{} (rows x cols, the shape of {}), found {}x{}",
                    shape.rows,
                    shape.cols,
                    first.file.display(),
                    s.shape.rows,
                    s.shape.cols
                ),
            )
            .into());
        }
    }
    let total: usize = stacks.iter().map(|s| s.bands.len()).sum();
    let names: Vec<String> = if p.band_names.is_empty() {
        let mut v = Vec::new();
        for (k, s) in stacks.iter().enumerate() {
            if k == 0 && !p.features.is_empty() {
                v.extend((0..s.bands.len()).map(|b| format!("band_{b}")));
            } else {
                let stem = s.file.file_stem().and_then(|x| x.to_str()).unwrap_or("band").to_string();
                v.push(stem);
            }
        }
        v
    } else {
        if p.band_names.len() != total {
            return Err(ConfigError::InvalidValue {
                key: "world.band_names".into(),
                value: format!("{} names", p.band_names.len()),
                allowed: format!("one name per band: the files hold {total} bands"),
            }
            .into());
        }
        p.band_names.clone()
    };
    if let Some((i, n)) = names.iter().enumerate().find(|(i, n)| names[..*i].contains(n)) {
        return Err(ConfigError::InvalidValue {
            key: "world.band_names".into(),
            value: format!("\"{n}\" (band {}) twice", i + 1),
            allowed: "unique band names (set band_names when file stems repeat)".into(),
        }
        .into());
    }
    let mut bands: Vec<(String, Vec<f32>)> = Vec::with_capacity(total + 2);
    let mut k = 0;
    for s in stacks {
        let of = s.bands.len();
        for (b, data) in s.bands.into_iter().enumerate() {
            check_finite(&s.file, shape, &data, b, of, &names[k])?;
            bands.push((names[k].clone(), data));
            k += 1;
        }
    }

    let mut slope_truth = None;
    if !p.elevation_band.is_empty() {
        let Some(e) = bands.iter().position(|(n, _)| *n == p.elevation_band) else {
            return Err(ConfigError::InvalidValue {
                key: "world.elevation_band".into(),
                value: format!("\"{}\"", p.elevation_band),
                allowed: format!("one of the band names: {}", names.join(", ")),
            }
            .into());
        };
        for derived in ["slope", "roughness"] {
            if names.iter().any(|n| n == derived) {
                return Err(ConfigError::InvalidValue {
                    key: "world.band_names".into(),
                    value: format!("\"{derived}\""),
                    allowed: "names other than `slope` and `roughness` when `elevation_band` derives them".into(),
                }
                .into());
            }
        }
        let slope = slope_deg(&bands[e].1, shape, p.cell_size_m);
        let rough = roughness(&bands[e].1, shape);
        slope_truth = Some(Arc::new(Grid::from_vec(shape, slope.clone())));
        bands.push(("slope".into(), slope));
        bands.push(("roughness".into(), rough));
    }

    let true_cost = if p.true_cost.is_empty() {
        None
    } else {
        let f = Path::new(&p.true_cost);
        let a = npy::read::<f64>(f)?;
        let ok = matches!(a.shape.as_slice(), [r, c] | [r, c, 1] if *r == shape.rows && *c == shape.cols);
        if !ok {
            return Err(shape_err(
                f,
                format!(
                    "expected a true-cost array of shape ({}, {}) like the features, found {}",
                    shape.rows,
                    shape.cols,
                    fmt_shape(&a.shape)
                ),
            )
            .into());
        }
        if let Some(i) = a.data.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(DataError::BadValue {
                file: f.to_path_buf(),
                row: i / shape.cols + 1,
                column: (i % shape.cols + 1).to_string(),
                message: format!(
                    "true cost is {}; costs must be finite and > 0 (numpy index [{}, {}])",
                    a.data[i],
                    i / shape.cols,
                    i % shape.cols
                ),
            }
            .into());
        }
        let grid = CostGrid::new(shape, a.data).map_err(|e| shape_err(f, e.to_string()))?;
        Some(Arc::new(grid))
    };

    let (names, data): (Vec<String>, Vec<Vec<f32>>) = bands.into_iter().unzip();
    let interleaved = interleave(shape.cols, &data);
    drop(data);
    let features = FeatureRaster::new(shape, names, interleaved).map_err(|e| DataError::Shape {
        file: PathBuf::from(if p.features.is_empty() { &p.bands[0] } else { &p.features }),
        message: e.to_string(),
    })?;
    let truth = NavTruth { classes: None, slope_deg: slope_truth, true_cost };
    Ok(Loaded { features: Arc::new(features), truth: Arc::new(truth) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::test_utils::SimpleDijkstra;

    fn world(p: RasterParams) -> Result<Scene<Navigation>, Error> {
        p.validate().map_err(|e| ConfigError::from_param("world", e))?;
        RasterWorld::new(p).scene(Arc::new(SimpleDijkstra))
    }

    fn fail(p: RasterParams) -> Error {
        match world(p) {
            Ok(_) => panic!("the files loaded"),
            Err(e) => e,
        }
    }

    fn path(dir: &tempfile::TempDir, name: &str) -> String {
        dir.path().join(name).to_string_lossy().into_owned()
    }

    fn ramp(n: usize, k: f32) -> Vec<f32> {
        (0..n).map(|i| i as f32 * k).collect()
    }

    #[test]
    fn loads_a_stack_with_names_derived_bands_and_true_cost() {
        let dir = tempfile::tempdir().unwrap();
        let (h, w, c) = (6, 5, 3);
        let stack = ramp(h * w * c, 0.25);
        npy::write_f32(Path::new(&path(&dir, "f.npy")), &[h, w, c], &stack).unwrap();
        let elev: Vec<f64> = (0..h * w).map(|i| (i % w) as f64 * 2.0).collect(); // 2 m per cell eastwards
        npy::write_f64(Path::new(&path(&dir, "dem.npy")), &[h, w], &elev).unwrap();
        let cost: Vec<f64> = (0..h * w).map(|i| 1.0 + i as f64).collect();
        npy::write_f64(Path::new(&path(&dir, "cost.npy")), &[h, w], &cost).unwrap();
        let scene = world(RasterParams {
            features: path(&dir, "f.npy"),
            bands: vec![path(&dir, "dem.npy")],
            elevation_band: "dem".into(),
            cell_size_m: 2.0,
            true_cost: path(&dir, "cost.npy"),
            ..Default::default()
        })
        .unwrap();
        let f = &scene.view.features;
        assert_eq!(f.shape(), Shape::new(h, w));
        assert_eq!(f.names(), &["band_0", "band_1", "band_2", "dem", "slope", "roughness"]);
        // cell (1, 2), band 1 of the stack = stack[(1 * w + 2) * c + 1]
        let cell = w + 2; // (1, 2)
        assert_eq!(f.at(cell)[1], stack[cell * c + 1]);
        assert_eq!(f.at(cell)[3], 4.0);
        assert!((f.at(cell)[4] - 45.0).abs() < 1e-4, "slope {}", f.at(cell)[4]);
        let t = scene.truth.true_cost.as_ref().unwrap();
        assert_eq!(t.as_slice(), cost.as_slice());
        assert!(scene.truth.slope_deg.is_some() && scene.truth.classes.is_none());
        assert_eq!(scene.view.min_separation, 1);
    }

    #[test]
    fn loads_png_bands_8_and_16_bit() {
        let dir = tempfile::tempdir().unwrap();
        let g8 = image::GrayImage::from_raw(4, 3, (0..12u8).map(|v| v * 20).collect()).unwrap();
        g8.save(path(&dir, "a.png")).unwrap();
        let g16: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
            image::ImageBuffer::from_raw(4, 3, (0..12u16).map(|v| v * 5000).collect()).unwrap();
        g16.save(path(&dir, "b.png")).unwrap();
        let scene = world(RasterParams {
            bands: vec![path(&dir, "a.png"), path(&dir, "b.png")],
            band_names: vec!["grey8".into(), "grey16".into()],
            ..Default::default()
        })
        .unwrap();
        let f = &scene.view.features;
        assert_eq!(f.shape(), Shape::new(3, 4));
        assert_eq!(f.at(5), &[100.0, 25_000.0]);
        let rgb = image::RgbImage::new(4, 3);
        rgb.save(path(&dir, "c.png")).unwrap();
        let e = fail(RasterParams { bands: vec![path(&dir, "c.png")], ..Default::default() });
        assert!(matches!(e, Error::Data(DataError::Shape { .. })), "{e}");
    }

    #[test]
    fn nan_names_row_column_and_band() {
        let dir = tempfile::tempdir().unwrap();
        let (h, w, c) = (4, 5, 3);
        let mut v = ramp(h * w * c, 1.0);
        v[(2 * w + 3) * c + 1] = f32::NAN; // row 2, col 3, band 1 (0-based)
        let f = path(&dir, "nan.npy");
        npy::write_f32(Path::new(&f), &[h, w, c], &v).unwrap();
        let e = fail(RasterParams { features: f.clone(), ..Default::default() });
        match e {
            Error::Data(DataError::BadValue { file, row, column, message }) => {
                assert_eq!(file, PathBuf::from(&f));
                assert_eq!(row, 3);
                assert!(column.starts_with("4, band 2"), "{column}");
                assert!(message.contains("[2, 3, 1]"), "{message}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn wrong_shapes_are_shape_errors() {
        let dir = tempfile::tempdir().unwrap();
        npy::write_f32(Path::new(&path(&dir, "a.npy")), &[4, 5], &ramp(20, 1.0)).unwrap();
        npy::write_f32(Path::new(&path(&dir, "b.npy")), &[4, 6], &ramp(24, 1.0)).unwrap();
        npy::write_f32(Path::new(&path(&dir, "c.npy")), &[2, 2, 2, 2], &ramp(16, 1.0)).unwrap();
        let shape_err_of = |p: RasterParams| match world(p) {
            Err(Error::Data(DataError::Shape { file, message })) => (file, message),
            other => panic!("{:?}", other.map(|_| ())),
        };
        let (file, message) =
            shape_err_of(RasterParams { bands: vec![path(&dir, "a.npy"), path(&dir, "b.npy")], ..Default::default() });
        assert_eq!(file, PathBuf::from(path(&dir, "b.npy")));
        assert!(message.contains("4x5") && message.contains("4x6"), "{message}");
        let (file, _) = shape_err_of(RasterParams { features: path(&dir, "c.npy"), ..Default::default() });
        assert_eq!(file, PathBuf::from(path(&dir, "c.npy")));
        let (file, message) = shape_err_of(RasterParams {
            features: path(&dir, "a.npy"),
            true_cost: path(&dir, "b.npy"),
            ..Default::default()
        });
        assert_eq!(file, PathBuf::from(path(&dir, "b.npy")));
        assert!(message.contains("(4, 5)") && message.contains("(4, 6)"), "{message}");
    }

    #[test]
    fn truncated_missing_and_bad_cost_files_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let bytes = npy::encode(&[4, 5], &ramp(20, 1.0));
        std::fs::write(path(&dir, "t.npy"), &bytes[..bytes.len() - 7]).unwrap();
        let e = fail(RasterParams { features: path(&dir, "t.npy"), ..Default::default() });
        assert!(matches!(e, Error::Data(DataError::Read { .. })), "{e}");
        let e = fail(RasterParams { features: path(&dir, "missing.npy"), ..Default::default() });
        assert!(matches!(e, Error::Data(DataError::Read { .. })), "{e}");
        npy::write_f32(Path::new(&path(&dir, "ok.npy")), &[4, 5], &ramp(20, 1.0)).unwrap();
        let mut cost = vec![1.0f64; 20];
        cost[7] = 0.0;
        npy::write_f64(Path::new(&path(&dir, "zero.npy")), &[4, 5], &cost).unwrap();
        let e = fail(RasterParams {
            features: path(&dir, "ok.npy"),
            true_cost: path(&dir, "zero.npy"),
            ..Default::default()
        });
        assert!(matches!(e, Error::Data(DataError::BadValue { row: 2, .. })), "{e}");
    }

    #[test]
    fn config_mistakes_are_config_errors() {
        let dir = tempfile::tempdir().unwrap();
        npy::write_f32(Path::new(&path(&dir, "a.npy")), &[4, 5, 2], &ramp(40, 1.0)).unwrap();
        let base = || RasterParams { features: path(&dir, "a.npy"), ..Default::default() };
        let e = fail(RasterParams { elevation_band: "dem".into(), ..base() });
        assert!(matches!(e, Error::Config(ConfigError::InvalidValue { ref key, .. }) if key == "world.elevation_band"));
        let e = fail(RasterParams { band_names: vec!["x".into()], ..base() });
        assert!(matches!(e, Error::Config(ConfigError::InvalidValue { ref key, .. }) if key == "world.band_names"));
        assert_eq!(RasterParams::default().validate().unwrap_err().field, "features");
        let dup = RasterParams { band_names: vec!["a".into(), "a".into()], ..base() };
        assert_eq!(dup.validate().unwrap_err().field, "band_names");
        assert_eq!(RasterParams { cell_size_m: f64::NAN, ..base() }.validate().unwrap_err().field, "cell_size_m");
    }

    #[test]
    fn files_are_read_once_and_shared() {
        let dir = tempfile::tempdir().unwrap();
        let f = path(&dir, "a.npy");
        npy::write_f32(Path::new(&f), &[4, 5], &ramp(20, 1.0)).unwrap();
        let w = RasterWorld::new(RasterParams { features: f.clone(), ..Default::default() });
        let a = w.scene(Arc::new(SimpleDijkstra)).unwrap();
        std::fs::remove_file(&f).unwrap();
        let b = w.scene(Arc::new(SimpleDijkstra)).unwrap();
        assert!(Arc::ptr_eq(&a.view.features, &b.view.features));
    }
}
