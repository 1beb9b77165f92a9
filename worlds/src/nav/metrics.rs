//! `navigation-metrics`: how good a learned costmap is (DESIGN §3 "Metrics").
//!
//! At construction the evaluator draws `validation_pairs` random start/goal
//! pairs (`NavView::random_query` with `min_separation`) and asks the oracle
//! to demonstrate them; these validation demonstrations are not teacher
//! effort, and every arm of a repetition is measured on the same set.
//! With `validation_starts = K > 0` the pairs share `K` uniformly random
//! start cells instead (pair `i` starts at start `i mod K`; each goal is
//! uniform among the cells at least `min_separation` from its start), so
//! that `plan_many` answers all pairs of a start with one search that stops
//! once all their goals are settled: about `K` searches per model instead
//! of one per pair. Every pair is still scored with its exact optimal path;
//! what changes is the validation set's distribution (pairs cluster at `K`
//! starts, so they are less independent), which is why it is opt-in. Then,
//! for a learned cost `C` and each validation pair with expert path `E`:
//!
//! * `cost_ratio` (Silver, Bagnell & Stentz, §IV, Fig. 1/4–7) =
//!   `C(E) / C(P)` where `P` is the optimal path under `C`: ≥ 1, and 1 when
//!   the learned cost makes every demonstration optimal. Reported as the mean
//!   (`cost_ratio_mean`, the primary metric) and the median;
//! * `regret_mean` = mean of `T(P) / T(P*)`, with `T` the oracle's
//!   noise-free true cost ([`Oracle::reference`]) and `P*` the optimal path
//!   under `T`: what a robot following the learned cost pays. Left out when
//!   the oracle has no reference (a real teacher);
//! * `path_agreement` = mean over pairs of the share of cells of `P` within
//!   `agreement_radius` cells (Chebyshev) of some cell of `E`; in [0, 1].
//!
//! Ratios are clamped at 1 from below: a ratio under 1 can only be rounding
//! between two equally cheap paths. All pairs are planned with one
//! `planner.plan_many` call per model.
//!
//! For the `stream` design, [`Evaluator::execute`] plans one mission under
//! the learned cost and prices it with the reference: relative regret
//! `T(P) / T(P*) − 1` and the plan's cells above a quantile of the true cost.
//!
//! Figures: the true cost (log colour), the imagery composite and the
//! terrain classes with a legend for each scene; the learned cost (log) with
//! the training paths (and, with `draw_validation`, the validation paths)
//! for each model.

use alfd_framework::error::{Error, ParamError, PluginError};
use alfd_framework::evaluator::{Evaluator, EvaluatorFactory, Execution, Placement};
use alfd_framework::figure::{ColorMap, Figure, MapFigure, MapLayer, PALETTE, PathOverlay, Rgb};
use alfd_framework::metrics::{MetricInfo, MetricValue};
use alfd_framework::oracle::Oracle;
use alfd_framework::params::{Params, check};
use alfd_framework::rng::{StreamRng, stream};
use alfd_framework::world::Scene;
use alfd_nav::grid::{Cell, CostGrid, Grid};
use alfd_nav::{Demonstration, NavDataset, NavModel, NavTruth, NavView, Navigation, PathQuery};
use rand::Rng;
use rayon::prelude::*;
use std::collections::HashSet;
use std::sync::Arc;

alfd_framework::params! {
    /// Parameters of `navigation-metrics`.
    #[derive(Debug, Clone, PartialEq)]
    pub struct NavigationMetricsParams {
        /// number of validation start/goal pairs, at least 1 (paper: 250)
        #[max = 100_000]
        pub validation_pairs: usize = 50,
        /// minimum start-goal distance of validation pairs in cells; 0 = the world's
        #[max = 100_000]
        pub min_separation: u32 = 0,
        /// planned cells within this many cells (Chebyshev) of the expert path agree
        #[max = 100]
        pub agreement_radius: u32 = 2,
        /// also draw the validation expert paths on learned-cost maps
        pub draw_validation: bool = false,
        /// validation pairs share this many random start cells (round robin), so each model needs one early-stopped
        /// search per start instead of one per pair (exact scores; the pairs cluster at the starts); 0 = every pair
        /// independent; at most validation_pairs
        #[max = 100_000]
        pub validation_starts: usize = 0,
    }
}

impl Params for NavigationMetricsParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("validation_pairs", self.validation_pairs, 1)?;
        check::count_in("validation_starts", self.validation_starts, 0, self.validation_pairs)
    }
}

/// Builds a [`NavigationMetrics`] per repetition.
#[derive(Debug, Clone)]
pub struct NavigationMetricsFactory {
    params: NavigationMetricsParams,
}

impl NavigationMetricsFactory {
    /// A factory with validated `params`.
    pub fn new(params: NavigationMetricsParams) -> Self {
        Self { params }
    }
}

impl EvaluatorFactory<Navigation> for NavigationMetricsFactory {
    fn make(
        &self,
        scene: &Scene<Navigation>,
        oracle: &dyn Oracle<Navigation>,
        rng: &mut StreamRng,
    ) -> Result<Box<dyn Evaluator<Navigation>>, Error> {
        Ok(Box::new(NavigationMetrics::new(scene, oracle, &self.params, rng)?))
    }
}

/// The metrics of one world, with its validation set.
pub struct NavigationMetrics {
    view: Arc<NavView>,
    truth: Arc<NavTruth>,
    params: NavigationMetricsParams,
    queries: Vec<PathQuery>,
    demos: Vec<Demonstration>,
    reference: Option<Arc<CostGrid>>,
    /// True cost of the true optimal path of each pair (with a reference).
    best_true: Vec<f64>,
    /// True-cost quantiles computed so far (`unsafe_cost`), by the quantile's bits.
    quantiles: std::sync::Mutex<Vec<(u64, f64)>>,
}

const NAME: &str = "navigation-metrics";

impl NavigationMetrics {
    /// Draws the validation pairs from `rng` and asks `oracle` for them.
    pub fn new(
        scene: &Scene<Navigation>,
        oracle: &dyn Oracle<Navigation>,
        params: &NavigationMetricsParams,
        rng: &mut StreamRng,
    ) -> Result<Self, Error> {
        let view = Arc::clone(&scene.view);
        let queries = validation_queries(&view, params, rng);
        // Each answer gets its own stream, so answering in parallel is deterministic.
        let base: u64 = rng.r#gen();
        let mut rngs: Vec<StreamRng> = (0..queries.len()).map(|i| stream(base, "validation", i as u64)).collect();
        let demos = oracle.answer_many(&queries, &mut rngs)?;
        let shape = view.shape();
        for (q, d) in queries.iter().zip(&demos) {
            let valid = d.path.first() == Some(&q.start)
                && d.path.last() == Some(&q.goal)
                && d.path.iter().all(|&c| shape.contains(c))
                && d.path.windows(2).all(|w| w[0].chebyshev(w[1]) == 1);
            if !valid {
                return Err(PluginError::failed(
                    NAME,
                    format!("oracle {} answered {q:?} with an invalid path", oracle.name()),
                )
                .into());
            }
        }
        let reference = match oracle.reference() {
            Some(r) if r.shape() == shape => Some(Arc::new(r.clone())),
            Some(_) => {
                return Err(PluginError::failed(NAME, "the oracle's reference cost does not match the world").into());
            }
            None => None,
        };
        let best_true = match &reference {
            Some(t) => view
                .planner
                .plan_many(t, &queries)
                .into_iter()
                .zip(&queries)
                .map(|(p, q)| {
                    p.map(|p| t.path_cost(&p.path))
                        .ok_or_else(|| PluginError::failed(NAME, format!("no path for validation pair {q:?}")))
                })
                .collect::<Result<Vec<_>, _>>()?,
            None => Vec::new(),
        };
        Ok(Self {
            view,
            truth: Arc::clone(&scene.truth),
            params: params.clone(),
            queries,
            demos,
            reference,
            best_true,
            quantiles: std::sync::Mutex::new(Vec::new()),
        })
    }

    /// The `q`-quantile of the reference's true cell costs (nodata cells
    /// left out; the lower value at rank ⌈q·n⌉); infinite without a reference.
    /// Computed once per quantile and kept.
    pub fn unsafe_cost(&self, q: f64) -> f64 {
        let Some(truth) = &self.reference else { return f64::INFINITY };
        let mut cache = self.quantiles.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(&(_, v)) = cache.iter().find(|(k, _)| *k == q.to_bits()) {
            return v;
        }
        let mut costs: Vec<f64> = truth
            .as_slice()
            .iter()
            .enumerate()
            .filter(|&(i, _)| !self.view.features.is_nodata(i))
            .map(|(_, &c)| c)
            .collect();
        if costs.is_empty() {
            return f64::INFINITY;
        }
        let rank = ((q * costs.len() as f64).ceil() as usize).clamp(1, costs.len()) - 1;
        let (_, v, _) = costs.select_nth_unstable_by(rank, f64::total_cmp);
        let v = *v;
        cache.push((q.to_bits(), v));
        v
    }

    /// The validation queries.
    pub fn queries(&self) -> &[PathQuery] {
        &self.queries
    }

    /// The expert's validation demonstrations.
    pub fn demonstrations(&self) -> &[Demonstration] {
        &self.demos
    }
}

/// The validation pairs: independent random queries, or with
/// `validation_starts = K > 0`, `K` random starts shared round robin, each
/// goal uniform among the cells far enough from its start.
fn validation_queries(view: &NavView, params: &NavigationMetricsParams, rng: &mut StreamRng) -> Vec<PathQuery> {
    let n = params.validation_pairs;
    let k = params.validation_starts.min(n);
    if k == 0 {
        return (0..n).map(|_| view.random_query(params.min_separation, rng)).collect();
    }
    let s = view.shape();
    // nodata cells are never starts (no mask: the same draws as before)
    let starts: Vec<Cell> = (0..k)
        .map(|_| {
            loop {
                let c = Cell::new(rng.gen_range(0..s.rows as u32), rng.gen_range(0..s.cols as u32));
                if !view.features.is_nodata(s.index(c)) {
                    break c;
                }
            }
        })
        .collect();
    // `random_goal` applies `random_query`'s separation rule, which any start can meet.
    (0..n).map(|i| view.random_goal(starts[i % k], params.min_separation, rng)).collect()
}

/// Share of the cells of `planned` within Chebyshev distance `radius` of a cell of `expert`.
pub fn agreement(planned: &[Cell], expert: &[Cell], radius: u32) -> f64 {
    if planned.is_empty() {
        return 0.0;
    }
    let set: HashSet<Cell> = expert.iter().copied().collect();
    let r = i64::from(radius);
    let near = |c: Cell| {
        (-r..=r).any(|dr| {
            (-r..=r).any(|dc| {
                let (rr, cc) = (i64::from(c.row) + dr, i64::from(c.col) + dc);
                rr >= 0 && cc >= 0 && set.contains(&Cell::new(rr as u32, cc as u32))
            })
        })
    };
    planned.iter().filter(|&&c| near(c)).count() as f64 / planned.len() as f64
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn cost_map(name: &str, title: &str, cost: &CostGrid, paths: Vec<PathOverlay>) -> Figure {
    Figure::Map(MapFigure {
        name: name.into(),
        title: title.into(),
        layer: MapLayer::Scalar {
            values: cost.as_grid().clone(),
            colormap: ColorMap::Viridis,
            log: true,
            label: "cost".into(),
        },
        paths,
        legend: Vec::new(),
    })
}

impl Evaluator<Navigation> for NavigationMetrics {
    fn placement(&self) -> Placement<'_> {
        Placement { georef: self.view.features.georef(), nodata: self.view.features.nodata() }
    }

    fn metrics(&self) -> Vec<MetricInfo> {
        let mut v = vec![
            MetricInfo::new(
                "cost_ratio_mean",
                "mean over validation pairs of learned cost of the expert path / learned cost of the planned path (>= 1)",
                false,
            ),
            MetricInfo::new("cost_ratio_median", "median over validation pairs of the cost ratio", false),
        ];
        if self.reference.is_some() {
            v.push(MetricInfo::new(
                "regret_mean",
                "mean true cost of the path planned under the learned cost / true cost of the true optimal path (>= 1)",
                false,
            ));
        }
        v.push(MetricInfo::new(
            "path_agreement",
            "mean share of planned cells within agreement_radius cells of the expert path (0..1)",
            true,
        ));
        v
    }

    fn evaluate(&self, model: &NavModel, _data: &NavDataset) -> Result<Vec<MetricValue>, PluginError> {
        let cost = &*model.cost;
        if cost.shape() != self.view.shape() {
            return Err(PluginError::failed(NAME, "the model's cost grid does not match the world"));
        }
        let plans = self.view.planner.plan_many(cost, &self.queries);
        struct PairScore {
            ratio: f64,
            regret: f64,
            agree: f64,
        }
        let scores = plans
            .par_iter()
            .zip(self.demos.par_iter())
            .enumerate()
            .map(|(i, (plan, demo))| {
                let plan = plan.as_ref().ok_or_else(|| {
                    PluginError::failed(NAME, format!("no path under the learned cost for {:?}", self.queries[i]))
                })?;
                let planned = cost.path_cost(&plan.path);
                let ratio = (cost.path_cost(&demo.path) / planned).max(1.0);
                let regret = match &self.reference {
                    Some(t) => (t.path_cost(&plan.path) / self.best_true[i]).max(1.0),
                    None => f64::NAN,
                };
                let agree = agreement(&plan.path, &demo.path, self.params.agreement_radius);
                Ok(PairScore { ratio, regret, agree })
            })
            .collect::<Result<Vec<_>, PluginError>>()?;
        let ratios: Vec<f64> = scores.iter().map(|s| s.ratio).collect();
        let mut out = vec![
            MetricValue::new("cost_ratio_mean", mean(&ratios)),
            MetricValue::new("cost_ratio_median", median(&ratios)),
        ];
        if self.reference.is_some() {
            let regrets: Vec<f64> = scores.iter().map(|s| s.regret).collect();
            out.push(MetricValue::new("regret_mean", mean(&regrets)));
        }
        let agree: Vec<f64> = scores.iter().map(|s| s.agree).collect();
        out.push(MetricValue::new("path_agreement", mean(&agree)));
        Ok(out)
    }

    /// Plans `query` under the learned cost and prices the plan with the
    /// reference (true) cost: regret = T(P) / T(P*) − 1 (clamped at 0, as
    /// `regret_mean` is at 1); unsafe cells are the plan's cells whose true
    /// cost is above the `unsafe_quantile` quantile of the world's true
    /// cell costs (nodata cells left out).
    fn execute(
        &self,
        model: &NavModel,
        query: &PathQuery,
        unsafe_quantile: f64,
    ) -> Result<Option<Execution>, PluginError> {
        let Some(truth) = &self.reference else { return Ok(None) };
        let cost = &*model.cost;
        if cost.shape() != self.view.shape() {
            return Err(PluginError::failed(NAME, "the model's cost grid does not match the world"));
        }
        let no_path = || PluginError::failed(NAME, format!("no path for mission {query:?}"));
        let plan = self.view.planner.plan(cost, query.start, query.goal).ok_or_else(no_path)?;
        let best = self.view.planner.plan(truth, query.start, query.goal).ok_or_else(no_path)?;
        let regret = (truth.path_cost(&plan.path) / truth.path_cost(&best.path) - 1.0).max(0.0);
        let above = self.unsafe_cost(unsafe_quantile);
        let unsafe_cells = plan.path.iter().filter(|&&c| truth.get(c) > above).count();
        Ok(Some(Execution { regret, unsafe_parts: unsafe_cells }))
    }

    fn model_figures(&self, model: &NavModel, data: &NavDataset) -> Vec<Figure> {
        let mut paths = Vec::new();
        if self.params.draw_validation {
            paths.extend(self.demos.iter().map(|d| PathOverlay {
                cells: d.path.clone(),
                color: [255, 255, 255],
                endpoints: false,
            }));
        }
        paths.extend(data.demos.iter().enumerate().map(|(i, d)| PathOverlay {
            cells: d.path.clone(),
            color: TRAIN_COLORS[i % TRAIN_COLORS.len()],
            endpoints: true,
        }));
        let title = format!("Learned cost, {} training paths", data.demos.len());
        vec![cost_map("learned_cost", &title, &model.cost, paths)]
    }

    fn scene_figures(&self) -> Vec<Figure> {
        let mut v = Vec::new();
        if let Some(t) = &self.reference {
            v.push(cost_map("true_cost", "True cost (hidden from the learner)", t, Vec::new()));
        }
        v.push(Figure::Map(MapFigure {
            name: "imagery".into(),
            title: "Imagery (RGB composite)".into(),
            layer: MapLayer::Rgb(self.view.rgb_composite()),
            paths: Vec::new(),
            legend: Vec::new(),
        }));
        if let Some(cm) = &self.truth.classes {
            let colors = &cm.colors;
            let grid: Grid<Rgb> = cm.classes.map(|&k| colors.get(k as usize).copied().unwrap_or([0, 0, 0]));
            let mut present = vec![false; cm.names.len()];
            for &k in cm.classes.as_slice() {
                if let Some(p) = present.get_mut(k as usize) {
                    *p = true;
                }
            }
            let legend = cm
                .names
                .iter()
                .zip(colors)
                .zip(&present)
                .filter(|(_, p)| **p)
                .map(|((n, &c), _)| (c, n.replace('_', " ")))
                .collect();
            v.push(Figure::Map(MapFigure {
                name: "terrain_classes".into(),
                title: "Terrain classes (hidden from the learner)".into(),
                layer: MapLayer::Rgb(grid),
                paths: Vec::new(),
                legend,
            }));
        }
        v
    }
}

/// Path colours that stand out on viridis: warm palette entries first.
const TRAIN_COLORS: [Rgb; 6] = [PALETTE[3], PALETTE[1], PALETTE[6], PALETTE[0], PALETTE[4], PALETTE[9]];

#[cfg(test)]
mod tests;
