//! The navigation domain (Silver, Bagnell & Stentz): costmaps learned from
//! demonstrated paths over overhead terrain data.

use crate::config::ExperimentConfig;
use crate::domain::{Answer, Dataset, Domain, Effort};
use crate::error::ConfigError;
use crate::figure::Rgb;
use crate::grid::{Cell, CostGrid, FeatureRaster, Grid, Shape};
use crate::planner::Planner;
use crate::registry::{DomainPlugins, Registry};
use crate::rng::StreamRng;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The navigation domain marker type.
#[derive(Debug, Clone, Copy, Default)]
pub struct Navigation;

/// "Show me how you would drive from `start` to `goal`."
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct PathQuery {
    /// Start cell.
    pub start: Cell,
    /// Goal cell.
    pub goal: Cell,
}

impl PathQuery {
    /// A query from `start` to `goal`.
    pub const fn new(start: Cell, goal: Cell) -> Self {
        Self { start, goal }
    }
}

/// A demonstrated path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Demonstration {
    /// The query it answers.
    pub query: PathQuery,
    /// The path, from start to goal, 8-connected.
    pub path: Vec<Cell>,
}

impl Answer for Demonstration {
    fn effort(&self) -> Effort {
        Effort(vec![("demonstrations", 1.0), ("demo_cells", self.path.len() as f64)])
    }
}

/// The training set: demonstrations in the order they were given.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NavDataset {
    /// The demonstrations.
    pub demos: Vec<Demonstration>,
}

impl Dataset<Navigation> for NavDataset {
    fn push(&mut self, _query: PathQuery, answer: Demonstration) {
        self.demos.push(answer);
    }
    fn len(&self) -> usize {
        self.demos.len()
    }
    fn select(&self, indices: &[usize]) -> Self {
        Self { demos: indices.iter().map(|&i| self.demos[i].clone()).collect() }
    }
}

/// What the learner sees: the feature raster and the planner.
pub struct NavView {
    /// Per-cell features (imagery, elevation, derived bands).
    pub features: Arc<FeatureRaster>,
    /// The planner every navigation component uses.
    pub planner: Arc<dyn Planner>,
    /// Size of a cell on the ground, in metres.
    pub cell_size_m: f64,
    /// Minimum start–goal separation of random queries, in cells.
    pub min_separation: u32,
}

impl NavView {
    /// The grid shape.
    pub fn shape(&self) -> Shape {
        self.features.shape()
    }

    /// A uniformly random query whose start and goal are at least
    /// `min_separation` cells apart (Chebyshev), or `self.min_separation`
    /// when `min_separation` is 0. The separation is capped at what the grid allows.
    pub fn random_query(&self, min_separation: u32, rng: &mut StreamRng) -> PathQuery {
        let s = self.shape();
        loop {
            let a = Cell::new(rng.gen_range(0..s.rows as u32), rng.gen_range(0..s.cols as u32));
            if self.features.is_nodata(s.index(a)) {
                continue;
            }
            if let Some(q) = self.random_goal_once(a, min_separation, rng) {
                return q;
            }
        }
    }

    /// A query from `start` to a uniformly random goal at least
    /// `min_separation` cells away (Chebyshev; 0 = the world's
    /// `min_separation`, capped at half the grid's longer side so that every
    /// start has such goals).
    pub fn random_goal(&self, start: Cell, min_separation: u32, rng: &mut StreamRng) -> PathQuery {
        loop {
            if let Some(q) = self.random_goal_once(start, min_separation, rng) {
                return q;
            }
        }
    }

    /// One draw of a goal for `start`; `None` when it is too close.
    fn random_goal_once(&self, start: Cell, min_separation: u32, rng: &mut StreamRng) -> Option<PathQuery> {
        let s = self.shape();
        let want = if min_separation == 0 { self.min_separation } else { min_separation };
        let cap = (s.rows.max(s.cols) as u32).saturating_sub(1) / 2;
        let sep = want.min(cap).max(1);
        let b = Cell::new(rng.gen_range(0..s.rows as u32), rng.gen_range(0..s.cols as u32));
        // nodata cells are never goals (no mask: the same draws as before)
        (start.chebyshev(b) >= sep && !self.features.is_nodata(s.index(b))).then(|| PathQuery::new(start, b))
    }

    /// An RGB composite of the imagery for figures: bands named
    /// `ms_red`/`ms_green`/`ms_blue` if present, else the first three bands,
    /// each stretched between its 2nd and 98th percentile.
    pub fn rgb_composite(&self) -> Grid<Rgb> {
        let f = &self.features;
        let pick = |name: &str, fallback: usize| f.band_index(name).unwrap_or(fallback.min(f.bands() - 1));
        let bands = [pick("ms_red", 0), pick("ms_green", 1), pick("ms_blue", 2)];
        let stretch: Vec<(f32, f32)> = bands
            .iter()
            .map(|&b| {
                let mut v: Vec<f32> = f.as_slice().iter().skip(b).step_by(f.bands()).copied().collect();
                v.sort_by(f32::total_cmp);
                let lo = v[v.len() / 50];
                let hi = v[v.len() - 1 - v.len() / 50];
                (lo, if hi > lo { hi } else { lo + 1.0 })
            })
            .collect();
        Grid::from_fn(f.shape(), |c| {
            let x = f.at(f.shape().index(c));
            let mut px = [0u8; 3];
            for k in 0..3 {
                let (lo, hi) = stretch[k];
                px[k] = (((x[bands[k]] - lo) / (hi - lo)).clamp(0.0, 1.0) * 255.0) as u8;
            }
            px
        })
    }
}

/// Terrain classes of a simulated world (hidden from the learner).
#[derive(Debug, Clone, PartialEq)]
pub struct ClassMap {
    /// Class index per cell.
    pub classes: Grid<u8>,
    /// Name of each class index (`road`, `short_grass`, ...).
    pub names: Vec<String>,
    /// Display colour of each class.
    pub colors: Vec<Rgb>,
}

/// The hidden truth of a navigation world. Each part is optional: a real
/// raster may come with a true cost and nothing else.
#[derive(Debug, Clone, Default)]
pub struct NavTruth {
    /// Terrain classes (simulated worlds).
    pub classes: Option<Arc<ClassMap>>,
    /// Slope in degrees per cell (for the expert's slope term).
    pub slope_deg: Option<Arc<Grid<f32>>>,
    /// A given true cost raster (raster worlds).
    pub true_cost: Option<Arc<CostGrid>>,
}

/// A fitted navigation model.
#[derive(Debug, Clone)]
pub struct NavModel {
    /// The learned cost of every cell.
    pub cost: Arc<CostGrid>,
    /// The learner's prior (LEARCH: the constant initial hypothesis).
    pub initial: Arc<CostGrid>,
    /// Row-major indices of every cell whose features the learner met in
    /// training (cells of example and planned paths, with repeats): the data
    /// the novelty density is fitted on.
    pub encountered: Arc<Vec<u32>>,
    /// Training diagnostics, e.g. `("training_cost_ratio", 1.04)`.
    pub diagnostics: Vec<(String, f64)>,
}

impl Domain for Navigation {
    const NAME: &'static str = "navigation";
    type Tools = Arc<dyn Planner>;
    type View = NavView;
    type Truth = NavTruth;
    type Reference = CostGrid;
    type Query = PathQuery;
    type Answer = Demonstration;
    type Dataset = NavDataset;
    type Model = NavModel;

    fn plugins(registry: &Registry) -> &DomainPlugins<Self> {
        &registry.navigation
    }
    fn plugins_mut(registry: &mut Registry) -> &mut DomainPlugins<Self> {
        &mut registry.navigation
    }
    fn tools(config: &ExperimentConfig, registry: &Registry) -> Result<Self::Tools, ConfigError> {
        let spec = config.planner.clone().unwrap_or_else(|| crate::config::PluginSpec::of_kind("dijkstra"));
        let planner = registry.planners.build(&spec, registry, "planner")?;
        Ok(Arc::from(planner))
    }
}
