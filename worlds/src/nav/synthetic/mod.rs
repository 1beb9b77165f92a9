//! `synthetic-terrain`: a seeded simulated overhead survey (DESIGN §3 "World").
//!
//! Stands in for the paper's site (Silver, Bagnell & Stentz, §IV: 3 m cells
//! over about 9 km², overhead imagery and LiDAR-derived features). An H×W
//! grid holds roads (a connected network with bridges), short and tall
//! grass, bushes, sand, water (a meandering river and ponds), deciduous and
//! conifer forest, building clusters, controlled burns and rolling hills
//! (built in this order, later steps winning: rolling hills; a meandering
//! river, a sine-generated curve carving its valley; ponds in low ground;
//! grassland by a moisture field, dry sand, bush thickets, forest patches
//! with bushy fringes, conifers favouring high ground; controlled burns;
//! lawns around building clusters; water; sandy banks; mown road verges; a
//! road network spanning clusters, junctions and map exits, with a few loops
//! and bridges; buildings clear of roads and water). Terrain classes exist only
//! in the hidden truth ([`NavTruth::classes`], with the bare-earth
//! [`NavTruth::slope_deg`]); the learner sees a 30-band [`FeatureRaster`]
//! ([`features::band_names`]): class signatures with within-class variation
//! and noise, so that classes overlap in feature space as in real imagery.
//!
//! Object sizes are in metres (`cell_size_m` converts), and object counts
//! grow with the map's area, so a 2048² map is a larger site, not a zoomed
//! one. Generation is row-parallel and bit-identical for any thread count.
//!
//! Deviations from the paper: the data is simulated; there is no separate
//! LiDAR point-cloud feature set beyond elevation, slope, roughness and TPI.

pub mod classes;
pub mod features;
mod layout;
pub mod params;

pub use params::SyntheticTerrainParams;

use alfd_framework::error::{Error, PluginError};
use alfd_framework::params::Params;
use alfd_framework::rng::StreamRng;
use alfd_framework::world::{Scene, World};
use alfd_nav::grid::{FeatureRaster, Grid};
use alfd_nav::planner::Planner;
use alfd_nav::{ClassMap, NavTruth, NavView, Navigation};
use rand::Rng;
use rayon::prelude::*;
use std::sync::Arc;

/// A generated terrain: what the learner sees and what is hidden.
#[derive(Debug, Clone)]
pub struct SyntheticTerrainData {
    /// The 30 feature bands.
    pub features: FeatureRaster,
    /// Terrain class per cell, with names and display colours ([`classes::CLASSES`]).
    pub classes: ClassMap,
    /// True slope of the bare earth, degrees.
    pub slope_deg: Grid<f32>,
}

/// Generates the terrain of `params` from `seed` (deterministic; independent
/// of the rayon thread count).
pub fn synthesize(params: &SyntheticTerrainParams, seed: u64) -> Result<SyntheticTerrainData, PluginError> {
    params.validate().map_err(|e| PluginError::failed("synthetic-terrain", e.to_string()))?;
    let shape = params.shape();
    let l = layout::generate(shape, params, seed);
    let (bands, true_slope) = features::synthesize(&l, params, seed);
    let names = features::band_names();
    let data = interleave(shape.cols, &bands);
    drop(bands);
    let features = FeatureRaster::new(shape, names, data)
        .map_err(|e| PluginError::failed("synthetic-terrain", format!("generated features are invalid: {e}")))?;
    let classes = ClassMap {
        classes: Grid::from_vec(shape, l.classes),
        names: classes::CLASSES.iter().map(|c| c.name.to_string()).collect(),
        colors: classes::CLASSES.iter().map(|c| c.color).collect(),
    };
    Ok(SyntheticTerrainData { features, classes, slope_deg: Grid::from_vec(shape, true_slope) })
}

/// Cell-interleaves row-major bands (row-parallel).
pub(crate) fn interleave(cols: usize, bands: &[Vec<f32>]) -> Vec<f32> {
    let nb = bands.len();
    let n = bands.first().map_or(0, Vec::len);
    let mut data = vec![0.0f32; n * nb];
    if n == 0 || nb == 0 {
        return data;
    }
    data.par_chunks_mut(cols * nb).enumerate().for_each(|(r, row)| {
        for (k, band) in bands.iter().enumerate() {
            for (c, &v) in band[r * cols..(r + 1) * cols].iter().enumerate() {
                row[c * nb + k] = v;
            }
        }
    });
    data
}

/// The `synthetic-terrain` world.
#[derive(Debug, Clone)]
pub struct SyntheticTerrain {
    params: SyntheticTerrainParams,
}

impl SyntheticTerrain {
    /// A world with validated `params`.
    pub fn new(params: SyntheticTerrainParams) -> Self {
        Self { params }
    }

    /// The scene of `seed` with `planner` as the view's planner.
    pub fn scene(&self, planner: Arc<dyn Planner>, seed: u64) -> Result<Scene<Navigation>, PluginError> {
        let d = synthesize(&self.params, seed)?;
        let view = NavView {
            features: Arc::new(d.features),
            planner,
            cell_size_m: self.params.cell_size_m,
            min_separation: self.params.resolved_min_separation(),
        };
        let truth =
            NavTruth { classes: Some(Arc::new(d.classes)), slope_deg: Some(Arc::new(d.slope_deg)), true_cost: None };
        Ok(Scene { view: Arc::new(view), truth: Arc::new(truth) })
    }
}

impl World<Navigation> for SyntheticTerrain {
    fn name(&self) -> &'static str {
        "synthetic-terrain"
    }
    fn generate(&self, tools: &Arc<dyn Planner>, rng: &mut StreamRng) -> Result<Scene<Navigation>, Error> {
        let seed: u64 = rng.r#gen();
        Ok(self.scene(Arc::clone(tools), seed)?)
    }
}

#[cfg(test)]
mod tests;
