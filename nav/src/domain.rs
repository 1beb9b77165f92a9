//! The navigation domain (Silver, Bagnell & Stentz): costmaps learned from
//! demonstrated paths over overhead terrain data.

use crate::grid::{Cell, CostGrid, FeatureRaster, Grid, Shape};
use crate::planner::Planner;
use alfd_framework::config::ExperimentConfig;
use alfd_framework::domain::{Answer, Dataset, Domain, Effort};
use alfd_framework::error::{ConfigError, RegistryError};
use alfd_framework::figure::Rgb;
use alfd_framework::registry::{DomainDefaults, DomainPlugins, PluginTable, Registry};
use alfd_framework::rng::StreamRng;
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

/// Rejection draws a random query makes before it draws exactly over the
/// qualifying cells: random draws never loop without end (issue 15).
pub const DRAW_TRIES: usize = 1_000;

/// A uniformly random cell of `shape` with data (`nodata`: one flag per
/// cell, true = no data) at Chebyshev distance at least `sep` from `start`,
/// drawn over the cells that qualify (one pass over the grid: the bounded
/// fallback of rejection draws); `None` when no cell does.
pub fn exact_goal(shape: Shape, nodata: Option<&[bool]>, start: Cell, sep: u32, rng: &mut StreamRng) -> Option<Cell> {
    let ok: Vec<usize> =
        (0..shape.len()).filter(|&i| nodata.is_none_or(|m| !m[i]) && start.chebyshev(shape.cell(i)) >= sep).collect();
    (!ok.is_empty()).then(|| shape.cell(ok[rng.gen_range(0..ok.len())]))
}

/// The cells with data and, for each, the largest Chebyshev distance to
/// another cell with data (from their bounding box: its extreme rows and
/// columns are held by cells with data).
fn reaches(shape: Shape, nodata: Option<&[bool]>) -> Vec<(Cell, u32)> {
    let cells: Vec<Cell> = (0..shape.len()).filter(|&i| nodata.is_none_or(|m| !m[i])).map(|i| shape.cell(i)).collect();
    let (r0, r1) = (cells.iter().map(|c| c.row).min(), cells.iter().map(|c| c.row).max());
    let (c0, c1) = (cells.iter().map(|c| c.col).min(), cells.iter().map(|c| c.col).max());
    let (Some(r0), Some(r1), Some(c0), Some(c1)) = (r0, r1, c0, c1) else { return Vec::new() };
    cells.into_iter().map(|c| (c, (c.row - r0).max(r1 - c.row).max(c.col - c0).max(c1 - c.col))).collect()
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
    /// when `min_separation` is 0, both on cells with data. The separation is
    /// capped at what the grid allows.
    ///
    /// Bounded: after [`DRAW_TRIES`] rejected draws the start is drawn over
    /// the cells with data that have a goal far enough, and the goal over
    /// those goals ([`exact_goal`]); when no cell has one (data only in a
    /// small part of the grid), the separation is the largest the cells with
    /// data allow. A world with fewer than 2 cells with data has no pair
    /// (worlds refuse to load one); there the query is a cell to itself.
    pub fn random_query(&self, min_separation: u32, rng: &mut StreamRng) -> PathQuery {
        let s = self.shape();
        for _ in 0..DRAW_TRIES {
            let a = Cell::new(rng.gen_range(0..s.rows as u32), rng.gen_range(0..s.cols as u32));
            if self.features.is_nodata(s.index(a)) {
                continue;
            }
            if let Some(q) = self.random_goal_once(a, min_separation, rng) {
                return q;
            }
        }
        let cells = reaches(s, self.features.nodata());
        let sep = self.separation(min_separation);
        let mut starts: Vec<(Cell, u32)> = cells.iter().copied().filter(|&(_, r)| r >= sep).collect();
        if starts.is_empty() {
            // no pair this far apart: the farthest pairs the data allows
            let most = cells.iter().map(|&(_, r)| r).max().unwrap_or(0);
            starts = cells.into_iter().filter(|&(_, r)| r == most).collect();
        }
        let Some(&(a, reach)) = (!starts.is_empty()).then(|| &starts[rng.gen_range(0..starts.len())]) else {
            return PathQuery::new(Cell::new(0, 0), Cell::new(0, 0));
        };
        let goal = exact_goal(s, self.features.nodata(), a, sep.min(reach), rng).unwrap_or(a);
        PathQuery::new(a, goal)
    }

    /// A query from `start` to a uniformly random goal with data at least
    /// `min_separation` cells away (Chebyshev; 0 = the world's
    /// `min_separation`, capped at half the grid's longer side so that every
    /// start has such goals when every cell has data).
    /// Bounded like [`NavView::random_query`]: when no cell with data is that
    /// far, the goal is among the farthest.
    pub fn random_goal(&self, start: Cell, min_separation: u32, rng: &mut StreamRng) -> PathQuery {
        for _ in 0..DRAW_TRIES {
            if let Some(q) = self.random_goal_once(start, min_separation, rng) {
                return q;
            }
        }
        let (s, nodata) = (self.shape(), self.features.nodata());
        let sep = self.separation(min_separation);
        let goal = exact_goal(s, nodata, start, sep, rng).or_else(|| {
            let most = (0..s.len())
                .filter(|&i| nodata.is_none_or(|m| !m[i]))
                .map(|i| start.chebyshev(s.cell(i)))
                .max()
                .unwrap_or(0);
            exact_goal(s, nodata, start, most.max(1), rng)
        });
        PathQuery::new(start, goal.unwrap_or(start))
    }

    /// The separation random queries use: `min_separation` (0 = the
    /// world's), capped at half the grid's longer side, at least 1.
    fn separation(&self, min_separation: u32) -> u32 {
        let s = self.shape();
        let want = if min_separation == 0 { self.min_separation } else { min_separation };
        let cap = (s.rows.max(s.cols) as u32).saturating_sub(1) / 2;
        want.min(cap).max(1)
    }

    /// One draw of a goal for `start`; `None` when it is too close or has no data.
    fn random_goal_once(&self, start: Cell, min_separation: u32, rng: &mut StreamRng) -> Option<PathQuery> {
        let s = self.shape();
        let sep = self.separation(min_separation);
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

    fn tools(config: &ExperimentConfig, registry: &Registry) -> Result<Self::Tools, ConfigError> {
        let table = planners(registry).map_err(|e| ConfigError::Usage(e.to_string()))?;
        let default = registry
            .domain::<Navigation>()
            .and_then(|d| d.tools().iter().find(|t| t.key == PLANNER))
            .map(|t| t.default_kind);
        let spec = config
            .tools
            .get(PLANNER)
            .cloned()
            .unwrap_or_else(|| alfd_framework::config::PluginSpec::of_kind(default.unwrap_or_default()));
        let planner = table.build(&spec, registry, PLANNER)?;
        Ok(Arc::from(planner))
    }

    /// `demo_m`: the demonstrated paths' length on the ground, each step
    /// between 8-connected cells 1 (straight) or √2 (diagonal) cells long,
    /// times the cell size.
    fn view_effort(view: &NavView, data: &NavDataset) -> Effort {
        let cells: f64 = data.demos.iter().map(|d| path_length_cells(&d.path)).sum();
        Effort(vec![("demo_m", cells * view.cell_size_m)])
    }

    /// `training_cost_ratio`: the mean over the demonstrations of their
    /// cost ratio under the learned cost, C(demonstrated path) ÷ C(planned
    /// path) (≥ 1; 1 = the learner would plan every demonstration itself;
    /// demonstrations without a plan, or whose plan costs nothing, are left
    /// out; 1 with none left). Any other name: the learner's diagnostic of
    /// that name (LEARCH: `training_objective_last`, ...).
    fn proxy(view: &NavView, data: &NavDataset, model: &NavModel, name: &str) -> Result<f64, String> {
        if name == TRAINING_COST_RATIO {
            let queries: Vec<PathQuery> = data.demos.iter().map(|d| d.query).collect();
            let plans = view.planner.plan_many(&model.cost, &queries);
            let ratios: Vec<f64> = data
                .demos
                .iter()
                .zip(plans)
                .filter_map(|(d, p)| {
                    let p = p?;
                    (p.cost > 0.0).then(|| model.cost.path_cost(&d.path) / p.cost)
                })
                .collect();
            return Ok(if ratios.is_empty() { 1.0 } else { ratios.iter().sum::<f64>() / ratios.len() as f64 });
        }
        match model.diagnostics.iter().find(|(n, _)| n == name) {
            Some(&(_, v)) => Ok(v),
            None => {
                let mut known = vec![TRAINING_COST_RATIO.to_string()];
                known.extend(model.diagnostics.iter().map(|(n, _)| n.clone()));
                Err(format!("no proxy {name} in this round's model; known: {}", known.join(", ")))
            }
        }
    }

    /// The learned cost of every cell.
    fn model_signature(_view: &NavView, model: &NavModel) -> Option<Vec<f64>> {
        Some(model.cost.as_slice().to_vec())
    }

    /// Random start–goal pairs at the world's `min_separation`.
    fn probe_queries(view: &NavView, n: usize, rng: &mut StreamRng) -> Vec<PathQuery> {
        (0..n).map(|_| view.random_query(view.min_separation, rng)).collect()
    }
}

/// The navigation proxy computed from the model and the demonstrations
/// ([`Domain::proxy`]).
pub const TRAINING_COST_RATIO: &str = "training_cost_ratio";

/// The length of `path` in cell widths: 1 per straight step, √2 per diagonal
/// one (a longer jump, which a demonstration does not make, counts its
/// Euclidean length).
pub fn path_length_cells(path: &[Cell]) -> f64 {
    path.windows(2)
        .map(|w| {
            let dr = f64::from(w[0].row.abs_diff(w[1].row));
            let dc = f64::from(w[0].col.abs_diff(w[1].col));
            dr.hypot(dc)
        })
        .sum()
}

/// The config key (and role) of navigation's shared tool: `[planner]`.
pub const PLANNER: &str = "planner";

impl Navigation {
    /// The navigation domain's part of a registry: its five empty role
    /// tables and its planner table (`[planner]`, `default_planner` when a
    /// config leaves it out), with the default kinds of the other roles.
    pub fn domain_plugins(defaults: DomainDefaults, default_planner: &'static str) -> DomainPlugins<Navigation> {
        DomainPlugins::new(defaults).with_tool::<dyn Planner>(PLANNER, "Planners", default_planner)
    }
}

/// The planner table of a registry's navigation domain.
pub fn planners(registry: &Registry) -> Result<&PluginTable<dyn Planner>, RegistryError> {
    registry
        .domain::<Navigation>()
        .ok_or_else(|| RegistryError::NoDomain { domain: Navigation::NAME.into() })?
        .tool(PLANNER)
        .ok_or_else(|| RegistryError::NoTool { domain: Navigation::NAME.into(), key: PLANNER.into() })
}

/// The planner table of a registry's navigation domain, mutable (to register planners).
pub fn planners_mut(registry: &mut Registry) -> Result<&mut PluginTable<dyn Planner>, RegistryError> {
    registry
        .domain_mut::<Navigation>()?
        .tool_mut(PLANNER)
        .ok_or_else(|| RegistryError::NoTool { domain: Navigation::NAME.into(), key: PLANNER.into() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_utils::two_terrain_scene;
    use alfd_framework::rng::stream;

    #[test]
    fn demo_m_counts_diagonal_steps_as_root_two_cells() {
        let path = vec![Cell::new(0, 0), Cell::new(0, 1), Cell::new(1, 2), Cell::new(2, 2)];
        assert!((path_length_cells(&path) - (2.0 + 2f64.sqrt())).abs() < 1e-12);
        let scene = two_terrain_scene(Shape::new(4, 4));
        let base = &scene.view;
        let view = NavView {
            features: Arc::clone(&base.features),
            planner: Arc::clone(&base.planner),
            cell_size_m: 3.0,
            min_separation: base.min_separation,
        };
        let query = PathQuery::new(Cell::new(0, 0), Cell::new(2, 2));
        let data = NavDataset { demos: vec![Demonstration { query, path: path.clone() }; 2] };
        let Effort(e) = Navigation::view_effort(&view, &data);
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].0, "demo_m");
        assert!((e[0].1 - 2.0 * 3.0 * (2.0 + 2f64.sqrt())).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn issue_15_random_draws_end_on_worlds_too_small_for_a_pair() {
        // a 1x1 world used to spin forever; 1x2 and 2x1 hold exactly one pair
        let one = two_terrain_scene(Shape::new(1, 1));
        let mut rng = stream(1, "t", 0);
        let q = one.view.random_query(0, &mut rng);
        assert_eq!((q.start, q.goal), (Cell::new(0, 0), Cell::new(0, 0)));
        assert_eq!(one.view.random_goal(Cell::new(0, 0), 5, &mut rng).goal, Cell::new(0, 0));
        for shape in [Shape::new(1, 2), Shape::new(2, 1), Shape::new(5, 3)] {
            let scene = two_terrain_scene(shape);
            for i in 0..50 {
                let q = scene.view.random_query(1000, &mut stream(2, "t", i));
                assert!(q.start.chebyshev(q.goal) >= 1, "{shape:?}: {q:?}");
            }
        }
    }

    #[test]
    fn exact_goal_draws_every_qualifying_cell_and_no_other() {
        let shape = Shape::new(4, 5);
        let start = Cell::new(1, 1);
        let mut rng = stream(3, "t", 0);
        let mut seen = std::collections::BTreeSet::new();
        for _ in 0..2000 {
            let g = exact_goal(shape, None, start, 2, &mut rng).unwrap();
            assert!(start.chebyshev(g) >= 2, "{g:?}");
            seen.insert(shape.index(g));
        }
        let qualifying = (0..shape.len()).filter(|&i| start.chebyshev(shape.cell(i)) >= 2).count();
        assert_eq!(seen.len(), qualifying);
        assert_eq!(exact_goal(shape, None, start, 9, &mut rng), None);
        // cells without data are never drawn
        let mut mask = vec![false; shape.len()];
        mask[shape.index(Cell::new(3, 4))] = true;
        for _ in 0..200 {
            assert_ne!(exact_goal(shape, Some(&mask), start, 3, &mut rng), Some(Cell::new(3, 4)));
        }
    }

    #[test]
    fn issue_15_random_draws_end_when_the_data_is_too_small_for_the_separation() {
        // 20x20 grid, data only in two adjacent cells: rejection draws almost
        // never hit them and they are 1 apart, not the 9 asked for
        let shape = Shape::new(20, 20);
        let scene = two_terrain_scene(shape);
        let mut mask = vec![true; shape.len()];
        let (a, b) = (Cell::new(7, 3), Cell::new(8, 4));
        mask[shape.index(a)] = false;
        mask[shape.index(b)] = false;
        let view = NavView {
            features: Arc::new((*scene.view.features).clone().with_nodata(mask)),
            planner: Arc::clone(&scene.view.planner),
            cell_size_m: 1.0,
            min_separation: 2,
        };
        for i in 0..20 {
            let q = view.random_query(9, &mut stream(4, "t", i));
            assert!((q.start, q.goal) == (a, b) || (q.start, q.goal) == (b, a), "{q:?}");
            assert_eq!(view.random_goal(a, 9, &mut stream(5, "t", i)).goal, b);
        }
    }
}
