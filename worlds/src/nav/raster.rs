//! `raster`: a navigation world loaded from files (DESIGN §3 "World").
//!
//! Feature bands come from one H×W×C `.npy` or multi-band GeoTIFF
//! (`features`; an H×W array is one band) and/or a list of band files
//! (`bands`: H×W `.npy`, 8/16-bit greyscale PNG whose grey levels are used as
//! they are, or GeoTIFF, one band or several). All bands must share one H×W.
//!
//! With the cargo feature `gdal`, any other raster format GDAL reads
//! (`.asc`, `.img`, `.vrt`, `.nc`, `.jp2`, ...) is accepted in `features`
//! and `bands` too, with its georeferencing and nodata
//! (module `gdal_raster`; needs the system GDAL library).
//!
//! GeoTIFFs are read by [`alfd_framework::geotiff`]: integer or float
//! samples, interleaved or planar, with their georeferencing. With
//! `cell_size_m = "auto"` (the default) the cell size comes from the first
//! georeferenced file — `[dy, dx]` metres, not square for latitude/longitude
//! rasters away from the equator — or is 3 m when no file is georeferenced;
//! a number sets square cells, `[dy, dx]` rectangular ones. Files
//! georeferenced differently from the first are refused.
//!
//! **Nodata.** A cell is masked when any band holds its file's GDAL nodata
//! value (tag 42113; `nan` masks NaN) or the config's `nodata` value. Masked
//! cells are not learned: their band values are placeholders (the nearest
//! unmasked cell's, so no sentinel leaks into filters or densities), no query
//! starts or ends there, and both the true cost and every learned cost price
//! them as walls ([`FeatureRaster::mask_costs`]). Otherwise a NaN or infinity
//! is an error naming its row, column and band.
//!
//! **DEM features.** With `elevation_band` set, the raster world derives at
//! each scale `s` of `dem_scales` (a window of `s` cells; the elevation is
//! first box-smoothed over `s × s` when `s > 1`): `slope` (degrees, Horn's
//! method on the `[dy, dx]` cells), `roughness` (metres: standard deviation
//! over `max(s, 3)²` of the departure from the local mean) and `curvature`
//! (1/m, `−∇²z` at a step of `max(1, s / 2)` cells; ridges positive). Scale 1
//! bands are called `slope`, `roughness`, `curvature`; others get `_{s}`
//! (`slope_15`). The scale-1 slope is also put in the hidden truth.
//!
//! **True cost** (for a simulated expert, `optimal-expert` with
//! `source = "raster"` or `"auto"`): a `true_cost` `.npy` (H×W, finite and
//! positive outside masked cells), or `slope_cost = { threshold_deg, below,
//! above }`: `below` where the scale-1 slope is under the threshold, `above`
//! where it is not (a cost that jumps).
//!
//! Planning treats cells as equal steps (1 and √2 per cell, scaled by the
//! costs); only the derived features and the expert's noise scale use the
//! metric cell size.
//!
//! Relative paths are resolved against the working directory of the run.
//! Files are read on the first repetition and shared by later ones. Every
//! data problem is a [`DataError`] naming the file: a NaN or infinity names
//! its row, column and band (1-based, with the NumPy index), a wrong shape
//! says what was expected and found, an unreadable file or bad header says so.

use super::npy::{self, fmt_shape};
use super::ops::{box_mean, curvature, fill_masked, gradient_xy, roughness, roughness_at, slope_from};
use super::synthetic::interleave;
use alfd_framework::error::{ConfigError, DataError, Error, ParamError};
use alfd_framework::geotiff::{self, GeoRef};
use alfd_framework::params::{Params, check};
use alfd_framework::rng::StreamRng;
use alfd_framework::world::{Scene, World};
use alfd_nav::grid::{CostGrid, FeatureRaster, Grid, Shape, wall_costs};
use alfd_nav::planner::Planner;
use alfd_nav::{NavTruth, NavView, Navigation};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Ground size of a cell: square, `[dy, dx]`, or from the files' georeferencing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum CellSize {
    /// Square cells this many metres on a side.
    Square(f64),
    /// Cells `[dy, dx]` metres: height (between rows), width (between columns).
    Rect([f64; 2]),
    /// `"auto"`: from the first georeferenced file, else 3 m.
    Named(String),
}

impl CellSize {
    /// Cell size when `"auto"` finds no georeferenced file.
    pub const FALLBACK_M: f64 = 3.0;
}

/// A true cost that jumps where the slope passes a threshold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlopeCost {
    /// Slope (degrees, scale 1) from which `above` applies.
    pub threshold_deg: f64,
    /// Cost of a cell flatter than the threshold (> 0).
    pub below: f64,
    /// Cost of a cell at least as steep as the threshold (> 0).
    pub above: f64,
}

/// Most window sizes in `dem_scales` (each adds three feature bands).
pub const MAX_DEM_SCALES: usize = 16;

alfd_framework::params! {
    /// Parameters of the `raster` world.
    #[derive(Debug, Clone, PartialEq)]
    pub struct RasterParams {
        /// path of an HxWxC (or HxW) float .npy, or a (multi-band) GeoTIFF (with the gdal feature: any GDAL raster), of feature bands; "" = none
        pub features: String = String::new(),
        /// paths of band files (HxW .npy, 8/16-bit greyscale .png, GeoTIFF of one or more bands; with the gdal feature any GDAL raster), appended after `features`
        pub bands: Vec<String> = Vec::new(),
        /// names of all bands in order; empty = band_0.. for `features` and file stems (stem_1.. for multi-band files) for `bands`
        pub band_names: Vec<String> = Vec::new(),
        /// band (metres) to derive `slope` (degrees), `roughness` (m) and `curvature` (1/m) from at each of `dem_scales`; "" = none
        pub elevation_band: String = String::new(),
        /// window sizes in cells (>= 1; at most 16 sizes) of the DEM features; scale s > 1 names them slope_s, roughness_s, curvature_s
        #[max = 1_000]
        pub dem_scales: Vec<usize> = vec![1, 5, 15],
        /// ground size of a cell in metres: a number (square), [dy, dx], or "auto" (from GeoTIFF georeferencing, else 3)
        pub cell_size_m: CellSize = CellSize::Named("auto".into()),
        /// value marking cells without data in any band (GeoTIFF nodata tags are used too); unset = none
        pub nodata: Option<f64> = None,
        /// path of an HxW .npy of true costs (finite, > 0) for a simulated expert; "" = none
        pub true_cost: String = String::new(),
        /// true cost from the slope instead: { threshold_deg, below, above } (cost `below` under the threshold, `above` from it)
        pub slope_cost: Option<SlopeCost> = None,
        /// minimum start-goal distance of random queries in cells; 0 = max(rows, cols) / 8
        #[max = 100_000]
        pub min_separation: u32 = 0,
    }
}

impl Params for RasterParams {
    fn validate(&self) -> Result<(), ParamError> {
        if self.features.is_empty() && self.bands.is_empty() {
            return Err(ParamError::new("features", "\"\"", "a .npy or GeoTIFF path, or a non-empty `bands` list"));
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
        if self.dem_scales.is_empty() || self.dem_scales.contains(&0) {
            return Err(ParamError::new(
                "dem_scales",
                format!("{:?}", self.dem_scales),
                "a non-empty list of window sizes >= 1",
            ));
        }
        if self.dem_scales.len() > MAX_DEM_SCALES {
            return Err(ParamError::new(
                "dem_scales",
                format!("{} window sizes", self.dem_scales.len()),
                format!("at most {MAX_DEM_SCALES} (each adds three bands)"),
            ));
        }
        if let Some((i, s)) = self.dem_scales.iter().enumerate().find(|(i, s)| self.dem_scales[..*i].contains(s)) {
            return Err(ParamError::new("dem_scales", format!("{s} twice (entry {})", i + 1), "distinct window sizes"));
        }
        match &self.cell_size_m {
            CellSize::Square(c) => check::positive("cell_size_m", *c)?,
            CellSize::Rect([dy, dx]) => {
                if !(*dy > 0.0 && dy.is_finite() && *dx > 0.0 && dx.is_finite()) {
                    return Err(ParamError::new(
                        "cell_size_m",
                        format!("[{dy}, {dx}]"),
                        "[dy, dx], both finite and > 0",
                    ));
                }
            }
            CellSize::Named(n) if n == "auto" => {}
            CellSize::Named(n) => {
                return Err(ParamError::new("cell_size_m", format!("\"{n}\""), "a number > 0, [dy, dx], or \"auto\""));
            }
        }
        if let Some(sc) = &self.slope_cost {
            if !(sc.threshold_deg > 0.0 && sc.threshold_deg < 90.0) {
                return Err(ParamError::new("slope_cost.threshold_deg", sc.threshold_deg, "degrees in (0, 90)"));
            }
            check::positive("slope_cost.below", sc.below)?;
            check::positive("slope_cost.above", sc.above)?;
            if !self.true_cost.is_empty() {
                return Err(ParamError::new("slope_cost", "a table", "either `true_cost` or `slope_cost`, not both"));
            }
        }
        Ok(())
    }
}

/// What the files hold, loaded once.
struct Loaded {
    features: Arc<FeatureRaster>,
    truth: Arc<NavTruth>,
    /// Cell size `[dy, dx]` in metres.
    cell: [f64; 2],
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
        let [dy, dx] = loaded.cell;
        // one length for the view: the side of a square of the same area
        let cell_size_m = if dy == dx { dy } else { (dy * dx).sqrt() };
        let view = NavView { features: Arc::clone(&loaded.features), planner, cell_size_m, min_separation };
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
    /// The file's own nodata value (GeoTIFF tag 42113).
    nodata: Option<f32>,
    georef: Option<GeoRef>,
}

impl Stack {
    fn plain(file: &Path, shape: Shape, bands: Vec<Vec<f32>>) -> Self {
        Self { file: file.to_path_buf(), shape, bands, nodata: None, georef: None }
    }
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
    Ok(Stack::plain(file, Shape::new(rows, cols), bands))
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
    Ok(Stack::plain(file, Shape::new(h, w), vec![data]))
}

fn read_tif(file: &Path) -> Result<Stack, DataError> {
    let t = geotiff::read(file)?;
    if t.shape.is_empty() {
        return Err(shape_err(file, "expected a non-empty raster".into()));
    }
    Ok(Stack { file: file.to_path_buf(), shape: t.shape, bands: t.bands, nodata: t.nodata, georef: t.georef })
}

fn is_tif(file: &Path) -> bool {
    let ext = file.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    matches!(ext.as_deref(), Some("tif" | "tiff"))
}

fn is_npy(file: &Path) -> bool {
    file.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("npy"))
}

fn read_band_file(file: &Path) -> Result<Stack, DataError> {
    let ext = file.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => read_png(file),
        Some("npy") => split_bands(file, npy::read::<f32>(file)?, 2),
        Some("tif" | "tiff") => read_tif(file),
        #[cfg(feature = "gdal")]
        _ => read_gdal(file),
        #[cfg(not(feature = "gdal"))]
        _ => Err(DataError::Read {
            file: file.to_path_buf(),
            message: "unknown band file type; use .npy, .png, .tif or .tiff (or build alfd with `--features gdal` \
                      for every raster format GDAL reads)"
                .into(),
        }),
    }
}

/// Any other raster, through GDAL (feature `gdal`, [`super::gdal_raster`]).
#[cfg(feature = "gdal")]
fn read_gdal(file: &Path) -> Result<Stack, DataError> {
    let t = super::gdal_raster::read(file)?;
    Ok(Stack { file: file.to_path_buf(), shape: t.shape, bands: t.bands, nodata: t.nodata, georef: t.georef })
}

/// The first non-finite value of a band outside `mask`, as a [`DataError::BadValue`].
fn check_finite(
    file: &Path,
    shape: Shape,
    band: &[f32],
    mask: &[bool],
    (index, of): (usize, usize),
    name: &str,
) -> Result<(), DataError> {
    if let Some(i) = band.iter().zip(mask).position(|(v, m)| !v.is_finite() && !m) {
        let (r, c) = (i / shape.cols, i % shape.cols);
        let np = if of > 1 { format!("[{r}, {c}, {index}]") } else { format!("[{r}, {c}]") };
        return Err(DataError::BadValue {
            file: file.to_path_buf(),
            row: r + 1,
            column: format!("{}, band {} ({name})", c + 1, index + 1),
            message: format!(
                "value is {}; features must be finite (numpy index {np}); set `nodata` or the file's nodata tag to mask such cells",
                band[i]
            ),
        });
    }
    Ok(())
}

/// True when `v` is `nodata` (a NaN nodata matches NaN).
fn matches_nodata(v: f32, nodata: f32) -> bool {
    if nodata.is_nan() { v.is_nan() } else { v == nodata }
}

/// The DEM features of `elev` at every scale of `scales`, named as the module docs say.
pub fn dem_features(elev: &[f32], shape: Shape, cell: [f64; 2], scales: &[usize]) -> Vec<(String, Vec<f32>)> {
    let mut out = Vec::with_capacity(3 * scales.len());
    for &s in scales {
        let suffix = if s == 1 { String::new() } else { format!("_{s}") };
        let smooth = if s > 1 { box_mean(elev, shape, s) } else { elev.to_vec() };
        let (gx, gy) = gradient_xy(&smooth, shape, cell);
        out.push((format!("slope{suffix}"), slope_from(&gx, &gy)));
        let rough = if s <= 3 { roughness(elev, shape) } else { roughness_at(elev, shape, s) };
        out.push((format!("roughness{suffix}"), rough));
        out.push((format!("curvature{suffix}"), curvature(&smooth, shape, cell, (s / 2).max(1))));
    }
    out
}

fn load(p: &RasterParams) -> Result<Loaded, Error> {
    let mut stacks: Vec<Stack> = Vec::new();
    if !p.features.is_empty() {
        let f = Path::new(&p.features);
        stacks.push(if is_tif(f) {
            read_tif(f)?
        } else if cfg!(feature = "gdal") && !is_npy(f) {
            read_band_file(f)?
        } else {
            split_bands(f, npy::read::<f32>(f)?, 3)?
        });
    }
    for b in &p.bands {
        stacks.push(read_band_file(Path::new(b))?);
    }
    let first = &stacks[0];
    let shape = first.shape;
    if shape.len() < 2 {
        // issue 15: random queries need a start and a goal at distance >= 1
        return Err(shape_err(
            &first.file,
            format!(
                "a {}x{} raster holds no start/goal pair; a navigation world needs at least 2 cells",
                shape.rows, shape.cols
            ),
        )
        .into());
    }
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
    // one georeferencing for all files: the first file's that has one
    let georef = stacks.iter().find_map(|s| s.georef.as_ref().map(|g| (g, &s.file)));
    if let Some((g, gf)) = georef {
        for s in &stacks {
            if let Some(o) = &s.georef
                && (o.pixel_scale != g.pixel_scale || o.tiepoint != g.tiepoint)
            {
                return Err(shape_err(
                    &s.file,
                    format!(
                        "georeferenced differently from {} (pixel scale {:?} vs {:?}, tie point {:?} vs {:?}); \
                         resample the files onto one grid first",
                        gf.display(),
                        o.pixel_scale,
                        g.pixel_scale,
                        o.tiepoint,
                        g.tiepoint
                    ),
                )
                .into());
            }
        }
    }
    let georef: Option<(GeoRef, PathBuf)> = georef.map(|(g, f)| (g.clone(), f.clone()));
    let total: usize = stacks.iter().map(|s| s.bands.len()).sum();
    let names: Vec<String> = if p.band_names.is_empty() {
        let mut v = Vec::new();
        for (k, s) in stacks.iter().enumerate() {
            if k == 0 && !p.features.is_empty() {
                v.extend((0..s.bands.len()).map(|b| format!("band_{b}")));
            } else {
                let stem = s.file.file_stem().and_then(|x| x.to_str()).unwrap_or("band").to_string();
                if s.bands.len() == 1 {
                    v.push(stem);
                } else {
                    v.extend((1..=s.bands.len()).map(|b| format!("{stem}_{b}")));
                }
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
    // nodata: a cell is masked when any band holds its file's or the config's nodata value
    let config_nodata = p.nodata.map(|v| v as f32);
    let mut mask = vec![false; shape.len()];
    for s in &stacks {
        for n in [s.nodata, config_nodata].into_iter().flatten() {
            for band in &s.bands {
                for (m, &v) in mask.iter_mut().zip(band) {
                    *m |= matches_nodata(v, n);
                }
            }
        }
    }
    let masked = mask.iter().any(|&m| m);
    if masked && mask.iter().all(|&m| m) {
        return Err(shape_err(&first.file, "every cell is nodata in some band; nothing to learn from".into()).into());
    }
    if mask.iter().filter(|&&m| !m).count() < 2 {
        // issue 15: random queries need a start and a goal at distance >= 1
        return Err(shape_err(
            &first.file,
            "a single cell has data; a navigation world needs at least 2 cells with data for a start/goal pair".into(),
        )
        .into());
    }
    let mut bands: Vec<(String, Vec<f32>)> = Vec::with_capacity(total + 3 * p.dem_scales.len());
    let mut k = 0;
    for s in stacks {
        let of = s.bands.len();
        for (b, mut data) in s.bands.into_iter().enumerate() {
            check_finite(&s.file, shape, &data, &mask, (b, of), &names[k])?;
            if masked {
                fill_masked(&mut data, &mask, shape);
            }
            bands.push((names[k].clone(), data));
            k += 1;
        }
    }

    let cell = match &p.cell_size_m {
        CellSize::Square(c) => [*c, *c],
        CellSize::Rect(r) => *r,
        CellSize::Named(_) => match &georef {
            Some((g, f)) => g.cell_size_m(shape).map_err(|m| DataError::Read {
                file: f.clone(),
                message: format!("cannot derive the cell size from the georeferencing: {m}; set `cell_size_m`"),
            })?,
            None => [CellSize::FALLBACK_M; 2],
        },
    };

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
        let derived = dem_features(&bands[e].1, shape, cell, &p.dem_scales);
        if let Some((n, _)) = derived.iter().find(|(n, _)| names.contains(n)) {
            return Err(ConfigError::InvalidValue {
                key: "world.band_names".into(),
                value: format!("\"{n}\""),
                allowed:
                    "names other than the DEM features `elevation_band` derives (slope, roughness, curvature, ...)"
                        .into(),
            }
            .into());
        }
        slope_truth = Some(Arc::new(Grid::from_vec(shape, derived[0].1.clone())));
        bands.extend(derived);
    }

    let true_cost = if let Some(sc) = &p.slope_cost {
        let Some(slope) = &slope_truth else {
            return Err(ConfigError::InvalidValue {
                key: "world.slope_cost".into(),
                value: "a table".into(),
                allowed: "a slope cost only with `elevation_band` set (the slope is derived from it)".into(),
            }
            .into());
        };
        let mut c: Vec<f64> = slope
            .as_slice()
            .iter()
            .map(|&s| if f64::from(s) < sc.threshold_deg { sc.below } else { sc.above })
            .collect();
        if masked {
            wall_costs(&mut c, &mask);
        }
        Some(Arc::new(CostGrid::new(shape, c).map_err(|e| shape_err(&first_file(p), e.to_string()))?))
    } else if p.true_cost.is_empty() {
        None
    } else {
        let f = Path::new(&p.true_cost);
        let mut a = npy::read::<f64>(f)?;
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
        if let Some(i) = a.data.iter().zip(&mask).position(|(v, m)| !(*m || v.is_finite() && *v > 0.0)) {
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
        if masked {
            wall_costs(&mut a.data, &mask);
        }
        let grid = CostGrid::new(shape, a.data).map_err(|e| shape_err(f, e.to_string()))?;
        Some(Arc::new(grid))
    };

    let (names, data): (Vec<String>, Vec<Vec<f32>>) = bands.into_iter().unzip();
    let interleaved = interleave(shape.cols, &data);
    drop(data);
    let mut features = FeatureRaster::new(shape, names, interleaved)
        .map_err(|e| DataError::Shape { file: first_file(p), message: e.to_string() })?;
    if masked {
        features = features.with_nodata(mask);
    }
    if let Some((g, _)) = georef {
        features = features.with_georef(g);
    }
    let truth = NavTruth { classes: None, slope_deg: slope_truth, true_cost };
    Ok(Loaded { features: Arc::new(features), truth: Arc::new(truth), cell })
}

fn first_file(p: &RasterParams) -> PathBuf {
    PathBuf::from(if p.features.is_empty() { &p.bands[0] } else { &p.features })
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_nav::test_utils::SimpleDijkstra;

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
    fn issue_15_one_cell_raster_is_a_data_error() {
        let dir = tempfile::tempdir().unwrap();
        npy::write_f32(Path::new(&path(&dir, "f.npy")), &[1, 1, 3], &[0.5, 1.0, 2.0]).unwrap();
        match fail(RasterParams { features: path(&dir, "f.npy"), ..Default::default() }) {
            Error::Data(DataError::Shape { file, message }) => {
                assert_eq!(file, Path::new(&path(&dir, "f.npy")));
                assert!(message.contains("1x1") && message.contains("at least 2 cells"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        // two cells hold a pair
        npy::write_f32(Path::new(&path(&dir, "g.npy")), &[1, 2, 1], &[0.5, 1.0]).unwrap();
        assert!(world(RasterParams { features: path(&dir, "g.npy"), ..Default::default() }).is_ok());
        // a single cell with data holds no pair either
        npy::write_f32(Path::new(&path(&dir, "h.npy")), &[1, 3, 1], &[0.5, -1.0, -1.0]).unwrap();
        let masked = |file: &str| RasterParams { features: path(&dir, file), nodata: Some(-1.0), ..Default::default() };
        match fail(masked("h.npy")) {
            Error::Data(DataError::Shape { message, .. }) => assert!(message.contains("at least 2 cells"), "{message}"),
            other => panic!("{other:?}"),
        }
        npy::write_f32(Path::new(&path(&dir, "k.npy")), &[1, 3, 1], &[0.5, -1.0, 2.0]).unwrap();
        assert!(world(masked("k.npy")).is_ok());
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
            cell_size_m: CellSize::Square(2.0),
            true_cost: path(&dir, "cost.npy"),
            ..Default::default()
        })
        .unwrap();
        let f = &scene.view.features;
        assert_eq!(f.shape(), Shape::new(h, w));
        let derived = ["slope", "roughness", "curvature", "slope_5", "roughness_5", "curvature_5"];
        let derived = derived.iter().chain(&["slope_15", "roughness_15", "curvature_15"]);
        let want: Vec<&str> = ["band_0", "band_1", "band_2", "dem"].iter().chain(derived).copied().collect();
        assert_eq!(f.names(), want.as_slice());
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
        assert_eq!(
            RasterParams { cell_size_m: CellSize::Square(f64::NAN), ..base() }.validate().unwrap_err().field,
            "cell_size_m"
        );
    }

    fn tif<C>(
        dir: &tempfile::TempDir,
        name: &str,
        shape: Shape,
        data: &[C::Inner],
        g: Option<&GeoRef>,
        nodata: Option<f64>,
    ) -> String
    where
        C: tiff::encoder::colortype::ColorType,
        [C::Inner]: tiff::encoder::TiffValue,
    {
        let p = path(dir, name);
        let mut f = std::fs::File::create(&p).unwrap();
        geotiff::encode::<C, _>(&mut f, shape, data, g, nodata).unwrap();
        p
    }

    #[test]
    fn geotiff_dem_with_nodata_on_non_square_cells() {
        use tiff::encoder::colortype::{Gray32Float, GrayI16};
        let dir = tempfile::tempdir().unwrap();
        let s = Shape::new(12, 10);
        let (dy, dx) = (20.0, 10.0);
        // z = 0.5 m per metre eastwards + 0.1 m per metre southwards, in whole metres
        let mut z: Vec<i16> =
            (0..s.len()).map(|i| ((i % 10) as f64 * dx * 0.5 + (i / 10) as f64 * dy * 0.1) as i16).collect();
        let hole = 5 * 10 + 6;
        z[hole] = -32768;
        let g = GeoRef::projected_m(400_000.0, 4_000_000.0, dx, dy, 32616);
        let dem = tif::<GrayI16>(&dir, "dem.tif", s, &z, Some(&g), Some(-32768.0));
        let other: Vec<f32> = (0..s.len()).map(|i| i as f32).collect();
        let b = tif::<Gray32Float>(&dir, "other.tif", s, &other, Some(&g), None);
        let p = RasterParams {
            bands: vec![dem, b],
            elevation_band: "dem".into(),
            dem_scales: vec![1],
            slope_cost: Some(SlopeCost { threshold_deg: 20.0, below: 1.0, above: 5.0 }),
            ..Default::default()
        };
        let scene = world(p).unwrap();
        let f = &scene.view.features;
        assert_eq!(f.names(), &["dem", "other", "slope", "roughness", "curvature"]);
        assert_eq!(f.georef(), Some(&g));
        assert!((scene.view.cell_size_m - (dy * dx).sqrt()).abs() < 1e-12);
        // the hole is masked and filled from a neighbour, never the sentinel
        assert!(f.is_nodata(hole) && f.nodata().unwrap().iter().filter(|&&m| m).count() == 1);
        assert!(f.at(hole)[0] > 0.0, "{}", f.at(hole)[0]);
        // every band of a masked cell is a placeholder: the same neighbour's values
        let from = [hole - 10, hole - 1, hole + 1, hole + 10];
        assert!(from.iter().any(|&n| f.at(hole)[..2] == f.at(n)[..2]), "{:?}", f.at(hole));
        assert_eq!(f.at(hole + 1)[1], (hole + 1) as f32, "cells with data keep their values");
        // slope on the rectangular cells: atan(hypot(0.5, 0.1)) away from the hole and the edges
        let want = 0.5f32.hypot(0.1).atan().to_degrees();
        let cell = 2 * 10 + 3;
        assert!((f.at(cell)[2] - want).abs() < 0.05, "slope {} vs {want}", f.at(cell)[2]);
        // with square 10 m cells the same DEM would be steeper across rows: the cell size matters
        let sq = world(RasterParams {
            bands: vec![path(&dir, "dem.tif")],
            elevation_band: "dem".into(),
            dem_scales: vec![1],
            cell_size_m: CellSize::Square(10.0),
            ..Default::default()
        })
        .unwrap();
        assert!(sq.view.features.at(cell)[1] > want + 1.0);
        // the slope cost jumps at 20 degrees (the corner's clamped slope is ~14); the hole is a wall
        let t = scene.truth.true_cost.as_ref().unwrap();
        assert_eq!((t.as_slice()[cell], t.as_slice()[0]), (5.0, 1.0));
        assert_eq!(t.as_slice()[hole], 5.0 * alfd_nav::grid::NODATA_WALL);
        // no query starts or ends in the hole
        let mut rng = alfd_framework::rng::stream(3, "test", 0);
        for _ in 0..2000 {
            let q = scene.view.random_query(1, &mut rng);
            assert!(s.index(q.start) != hole && s.index(q.goal) != hole);
        }
    }

    #[test]
    fn multi_band_geotiff_features_and_georeferencing_checks() {
        use tiff::encoder::colortype::{Gray32Float, RGB32Float};
        let dir = tempfile::tempdir().unwrap();
        let s = Shape::new(4, 6);
        let v: Vec<f32> = (0..s.len() * 3).map(|i| i as f32 * 0.5).collect();
        let g = GeoRef::geographic_deg(-84.4, 36.7, 1.0 / 1200.0, 1.0 / 1200.0);
        let stack = tif::<RGB32Float>(&dir, "stack.tif", s, &v, Some(&g), None);
        let scene = world(RasterParams { features: stack.clone(), ..Default::default() }).unwrap();
        let f = &scene.view.features;
        assert_eq!(f.names(), &["band_0", "band_1", "band_2"]);
        assert_eq!(f.at(5), &v[15..18]);
        assert!(f.nodata().is_none());
        // geographic pixels of 3 arc-seconds at 36.7 N: about 92.5 m x 74.5 m
        assert!((scene.view.cell_size_m - (92.48f64 * 74.47).sqrt()).abs() < 0.1, "{}", scene.view.cell_size_m);
        let in_bands = world(RasterParams { bands: vec![stack.clone()], ..Default::default() }).unwrap();
        assert_eq!(in_bands.view.features.names(), &["stack_1", "stack_2", "stack_3"]);
        // a band placed elsewhere is refused, naming it
        let moved = GeoRef::geographic_deg(-84.3, 36.7, 1.0 / 1200.0, 1.0 / 1200.0);
        let other = tif::<Gray32Float>(&dir, "moved.tif", s, &v[..s.len()], Some(&moved), None);
        match fail(RasterParams { features: stack.clone(), bands: vec![other.clone()], ..Default::default() }) {
            Error::Data(DataError::Shape { file, message }) => {
                assert_eq!(file, PathBuf::from(&other));
                assert!(message.contains("georeferenced differently"), "{message}");
            }
            e => panic!("{e:?}"),
        }
        // an unsupported unit is a data error naming the file and the key; an explicit size works
        let mut feet = GeoRef::projected_m(0.0, 0.0, 1.0, 1.0, 2000);
        feet.geo_keys[19] = 9036;
        let f = tif::<Gray32Float>(&dir, "km.tif", s, &v[..s.len()], Some(&feet), None);
        let e = fail(RasterParams { bands: vec![f.clone()], ..Default::default() });
        assert!(
            matches!(&e, Error::Data(DataError::Read { file, message }) if file.as_path() == Path::new(&f) && message.contains("3076")),
            "{e}"
        );
        assert!(
            world(RasterParams { bands: vec![f], cell_size_m: CellSize::Rect([2.0, 1.0]), ..Default::default() })
                .is_ok()
        );
        // NaN without a nodata value is an error; with `nodata = nan` it is masked
        let mut nan = v[..s.len()].to_vec();
        nan[7] = f32::NAN;
        let f = tif::<Gray32Float>(&dir, "nan.tif", s, &nan, None, None);
        let e = fail(RasterParams { bands: vec![f.clone()], ..Default::default() });
        assert!(matches!(e, Error::Data(DataError::BadValue { row: 2, .. })), "{e}");
        let ok = world(RasterParams { bands: vec![f], nodata: Some(f64::NAN), ..Default::default() }).unwrap();
        assert!(ok.view.features.is_nodata(7) && ok.view.features.at(7)[0].is_finite());
    }

    #[test]
    fn cell_size_and_scale_mistakes_name_the_key() {
        let base = || RasterParams { features: "a.npy".into(), ..Default::default() };
        let bad = |p: RasterParams| p.validate().unwrap_err().field;
        assert_eq!(bad(RasterParams { cell_size_m: CellSize::Named("metres".into()), ..base() }), "cell_size_m");
        assert_eq!(bad(RasterParams { cell_size_m: CellSize::Rect([0.0, 3.0]), ..base() }), "cell_size_m");
        assert_eq!(bad(RasterParams { dem_scales: vec![], ..base() }), "dem_scales");
        assert_eq!(bad(RasterParams { dem_scales: vec![1, 0], ..base() }), "dem_scales");
        assert_eq!(bad(RasterParams { dem_scales: vec![3, 3], ..base() }), "dem_scales");
        let sc = |t: f64| Some(SlopeCost { threshold_deg: t, below: 1.0, above: 2.0 });
        assert_eq!(bad(RasterParams { slope_cost: sc(95.0), ..base() }), "slope_cost.threshold_deg");
        assert_eq!(bad(RasterParams { slope_cost: sc(10.0), true_cost: "t.npy".into(), ..base() }), "slope_cost");
        // TOML spellings of the cell size
        for (text, want) in [
            ("cell_size_m = 2.5", CellSize::Square(2.5)),
            ("cell_size_m = [92.5, 74.5]", CellSize::Rect([92.5, 74.5])),
            ("cell_size_m = \"auto\"", CellSize::Named("auto".into())),
        ] {
            let p: RasterParams = toml::from_str(&format!("features = \"a.npy\"\n{text}")).unwrap();
            assert_eq!(p.cell_size_m, want, "{text}");
            p.validate().unwrap();
        }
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
