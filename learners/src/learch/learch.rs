//! The LEARCH loop: loss-augmented planning, functional gradient, regression
//! and the exponentiated (log-linear) update. See the module docs of
//! [`super`] for the algorithm and its deviations from the paper.

use super::params::{LearchParams, Regressor};
use super::regress::{FeatureStats, Fitted, Points, RegressError};
use super::regressors::{LearchRegressor, LinearRegressor, TreeRegressor};
use crate::paths::{check_path, mean, visit_weights};
use alfd_framework::domain::Domain;
use alfd_framework::error::{ParamError, PluginError};
use alfd_framework::learner::Learner;
use alfd_framework::params::Params;
use alfd_framework::rng::StreamRng;
use alfd_nav::grid::{Cell, CostGrid, CostGridError, Shape};
use alfd_nav::planner::{LandmarkError, Landmarks, Planner};
use alfd_nav::{Demonstration, NavDataset, NavModel, NavView, Navigation, PathQuery};
use rayon::prelude::*;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// Registry name of the learner.
pub const KIND: &str = "learch";

/// Why LEARCH could not fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LearchError {
    /// A demonstration that is not an 8-connected path inside the grid.
    #[error("demonstration {index}: {reason}")]
    BadDemonstration {
        /// Position of the demonstration in the training set.
        index: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// The grid has more cells than a `u32` index can name.
    #[error("grid of {cells} cells is too large (at most {} cells)", u32::MAX)]
    GridTooLarge {
        /// Number of cells.
        cells: usize,
    },
    /// The planner found no path between a demonstration's endpoints.
    #[error("the planner found no path for demonstration {index}")]
    NoPath {
        /// Position of the demonstration in the training set.
        index: usize,
    },
    /// A cost grid could not be built (cannot happen with validated params).
    #[error(transparent)]
    Cost(#[from] CostGridError),
    /// The regression failed.
    #[error(transparent)]
    Regress(#[from] RegressError),
    /// The landmark fields could not be built (the planner returned a field
    /// that is not a finite one-to-all field of the grid).
    #[error(transparent)]
    Landmarks(#[from] LandmarkError),
    /// The model a warm start was asked to start from does not fit.
    #[error("cannot start from the given model: {reason}")]
    WarmStart {
        /// What does not fit.
        reason: String,
    },
    /// The per-iteration trace (`ALFD_LEARCH_TRACE`) could not be written.
    #[error("cannot write the LEARCH trace to {file} (ALFD_LEARCH_TRACE): {reason}")]
    Trace {
        /// The file named by `ALFD_LEARCH_TRACE`.
        file: String,
        /// The I/O error.
        reason: String,
    },
}

impl From<LearchError> for PluginError {
    fn from(e: LearchError) -> Self {
        PluginError::failed(KIND, e.to_string())
    }
}

/// LEARCH (Ratliff, Silver & Bagnell 2009): a log-linear costmap
/// `cost = exp(f(features))` learned from demonstrated paths by functional
/// gradient descent on the loss-augmented margin objective.
#[derive(Clone)]
pub struct LearchCostmap {
    params: LearchParams,
    regressor: Arc<dyn LearchRegressor>,
}

impl std::fmt::Debug for LearchCostmap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LearchCostmap")
            .field("params", &self.params)
            .field("regressor", &self.regressor.name())
            .finish()
    }
}

/// What one iteration did, with wall-clock timings of its three phases.
#[derive(Debug, Clone, PartialEq)]
pub struct IterationReport {
    /// Iteration number, from 1.
    pub iteration: usize,
    /// The LEARCH objective before this iteration's step,
    /// `Σ_e [cost(P_e) − cost_aug(P*_e)]`, divided by `Σ_e cost(P_e)` so
    /// that it does not depend on the cost scale; in [0, 1], 0 when every
    /// demonstration beats every other path by the loss margin.
    pub objective: f64,
    /// The same, not normalised (in cost units).
    pub objective_raw: f64,
    /// The step size η_t used.
    pub step: f64,
    /// Number of regression points (distinct cells with a non-zero gradient).
    pub points: usize,
    /// Loss-augmented planning of every demonstration.
    pub planning: Duration,
    /// Gradient assembly and the regression fit.
    pub regression: Duration,
    /// Evaluating the new hypothesis over the map and building the cost grid.
    pub cost_map: Duration,
}

/// One distinct demonstration, prepared once per fit.
#[derive(Debug, Clone)]
struct Demo {
    /// Index of its first occurrence in the training set.
    first: usize,
    /// How many times it occurs (bootstrap resamples repeat demonstrations).
    count: f64,
    start: Cell,
    goal: Cell,
    /// Row-major indices of the path cells.
    cells: Vec<u32>,
    /// Visit weights of the path: `(cell, w)` with `Σ w · cost = path cost`.
    visits: Vec<(u32, f64)>,
    /// Cells nearer than `loss_radius` with their loss fraction
    /// `m = d / loss_radius` in [0, 1), sorted by cell; m = 1 elsewhere.
    band: Vec<(u32, f64)>,
}

impl Demo {
    /// Loss fraction m(x) in [0, 1] of cell `idx`.
    fn loss_of(&self, idx: u32) -> f64 {
        match self.band.binary_search_by_key(&idx, |&(i, _)| i) {
            Ok(k) => self.band[k].1,
            Err(_) => 1.0,
        }
    }
}

/// The state of a LEARCH fit between iterations: [`LearchCostmap::start`]
/// makes it, [`LearchState::step`] runs one iteration, [`LearchState::finish`]
/// turns it into a model. `fit` is `start`, `iterations` steps and `finish`;
/// the pieces are public so benchmarks can time one iteration.
#[derive(Clone)]
pub struct LearchState<'a> {
    params: &'a LearchParams,
    regressor: Arc<dyn LearchRegressor>,
    view: &'a NavView,
    stats: FeatureStats,
    /// Distinct demonstrations.
    demos: Vec<Demo>,
    /// For each training demonstration, its index in `demos`.
    of_demo: Vec<usize>,
    /// Indices into `demos`, longest start–goal distance first (the planning
    /// order that balances the parallel searches best).
    by_work: Vec<usize>,
    /// Current log-cost per cell.
    f: Vec<f64>,
    /// `exp(f)`, what is planned on.
    cost: Arc<CostGrid>,
    initial: Arc<CostGrid>,
    iteration: usize,
    encountered: Vec<u32>,
    objective_first: Option<f64>,
    objective_last: Option<f64>,
    cost_ratio_first: f64,
    /// Reused buffers: gradient contributions, the per-cell gradient, the
    /// regression points.
    entries: Vec<(u32, f64)>,
    grad: Vec<(u32, f64)>,
    points: Points,
}

/// The gradient contributions of one demonstration's iteration.
struct Planned {
    /// The loss-augmented optimal path P*, as row-major indices.
    path: Vec<u32>,
    /// cost(P_e) under the current cost.
    demo_cost: f64,
    /// The loss-augmented cost of P*.
    aug_cost: f64,
}

impl LearchCostmap {
    /// A learner with validated `params` and the built-in regressor they
    /// name. A plugin table (`regressor = { kind = ... }`) is built from the
    /// registry (the `learch` entry does that) and given to
    /// [`with_regressor`](Self::with_regressor); here it is an error.
    pub fn new(params: LearchParams) -> Result<Self, ParamError> {
        params.check()?;
        let regressor: Arc<dyn LearchRegressor> = match &params.regressor {
            Regressor::Linear => Arc::new(LinearRegressor),
            Regressor::Tree => Arc::new(TreeRegressor),
            Regressor::Plugin(spec) => {
                return Err(ParamError::new(
                    "regressor",
                    toml::Value::Table(spec.table().clone()),
                    "`linear` or `tree` here; a regressor table is built from the registry (LearchCostmap::with_regressor)",
                ));
            }
        };
        Ok(Self { params, regressor })
    }

    /// A learner with validated `params` fitting `regressor` each iteration
    /// (whatever `params.regressor` says; the registry passes the regressor
    /// its table describes).
    pub fn with_regressor(params: LearchParams, regressor: Arc<dyn LearchRegressor>) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self { params, regressor })
    }

    /// The registry kind of the regressor fitted each iteration.
    pub fn regressor(&self) -> &'static str {
        self.regressor.name()
    }

    /// The parameters.
    pub fn params(&self) -> &LearchParams {
        &self.params
    }

    /// Prepares a fit: checks the demonstrations, standardises the features,
    /// builds each demonstration's loss band and the constant initial
    /// hypothesis. O(cells · bands) for the feature statistics.
    pub fn start<'a>(&'a self, view: &'a NavView, data: &NavDataset) -> Result<LearchState<'a>, LearchError> {
        let shape = view.shape();
        if u32::try_from(shape.len()).is_err() {
            return Err(LearchError::GridTooLarge { cells: shape.len() });
        }
        for (i, d) in data.demos.iter().enumerate() {
            check_path(shape, &d.path).map_err(|reason| LearchError::BadDemonstration { index: i, reason })?;
        }
        // distinct demonstrations with their multiplicities (bootstrap
        // resamples repeat them; each is planned once per iteration)
        let mut firsts: Vec<usize> = Vec::new();
        let mut counts: Vec<f64> = Vec::new();
        let mut of_demo = Vec::with_capacity(data.demos.len());
        for (i, d) in data.demos.iter().enumerate() {
            match firsts.iter().position(|&j| data.demos[j].path == d.path) {
                Some(u) => {
                    counts[u] += 1.0;
                    of_demo.push(u);
                }
                None => {
                    of_demo.push(firsts.len());
                    firsts.push(i);
                    counts.push(1.0);
                }
            }
        }
        let radius = self.params.loss_radius;
        let demos: Vec<Demo> = firsts
            .par_iter()
            .zip(&counts)
            .map(|(&i, &count)| {
                let path = &data.demos[i].path;
                let cells: Vec<u32> = path.iter().map(|&c| shape.index(c) as u32).collect();
                Demo {
                    first: i,
                    count,
                    start: path[0],
                    goal: path[path.len() - 1],
                    visits: visit_weights(shape, &cells),
                    band: loss_band(shape, path, radius),
                    cells,
                }
            })
            .collect();
        let mut by_work: Vec<usize> = (0..demos.len()).collect();
        by_work.sort_by(|&a, &b| demos[b].start.octile(demos[b].goal).total_cmp(&demos[a].start.octile(demos[a].goal)));
        let f0 = self.params.initial_cost.ln();
        let mut initial = vec![self.params.initial_cost; shape.len()];
        view.features.mask_costs(&mut initial);
        let initial = Arc::new(CostGrid::new(shape, initial)?);
        // under a constant cost the optimal path is as long as the octile distance
        let ratios: Vec<f64> = data
            .demos
            .iter()
            .map(|d| {
                let (s, g) = (d.path[0], d.path[d.path.len() - 1]);
                ratio(initial.path_cost(&d.path), self.params.initial_cost * s.octile(g))
            })
            .collect();
        let cost_ratio_first = mean(&ratios);
        Ok(LearchState {
            params: &self.params,
            regressor: Arc::clone(&self.regressor),
            view,
            stats: FeatureStats::of(&view.features),
            demos,
            of_demo,
            by_work,
            f: vec![f0; shape.len()],
            cost: Arc::clone(&initial),
            initial,
            iteration: 0,
            encountered: Vec::new(),
            objective_first: None,
            objective_last: None,
            cost_ratio_first,
            entries: Vec::new(),
            grad: Vec::new(),
            points: Points::default(),
        })
    }

    /// [`Learner::fit`] with the LEARCH error type.
    pub fn fit_model(&self, view: &NavView, data: &NavDataset) -> Result<NavModel, LearchError> {
        let state = self.start(view, data)?;
        run(state, self.params.iterations)
    }

    /// A fit of `data` that starts from `start`'s learned cost instead of the
    /// constant initial hypothesis (a warm start: `start` is usually the model
    /// this learner fitted to a subset of `data`) and runs `warm_iterations`
    /// iterations. The step size continues `start`'s schedule: the first
    /// iteration is number `k + 1`, `k` being `start`'s `iterations`
    /// diagnostic (0 if it has none), so `η = step / (k + 1)^step_decay`.
    pub fn fit_model_from(&self, view: &NavView, data: &NavDataset, start: &NavModel) -> Result<NavModel, LearchError> {
        let mut state = self.start(view, data)?;
        if start.cost.shape() != view.shape() {
            return Err(LearchError::WarmStart {
                reason: format!(
                    "its cost grid is {}x{}, the map {}x{}",
                    start.cost.shape().rows,
                    start.cost.shape().cols,
                    view.shape().rows,
                    view.shape().cols
                ),
            });
        }
        let done = start.diagnostics.iter().find(|(k, _)| k == "iterations").map_or(0.0, |(_, v)| *v);
        // a finite non-negative count, or the model is not one of LEARCH's
        if !(done >= 0.0 && done.fract() == 0.0 && done < 1e9) {
            return Err(LearchError::WarmStart { reason: format!("its `iterations` diagnostic is {done}") });
        }
        let f0 = self.params.initial_cost.ln();
        let (lo, hi) = (f0 - self.params.max_log_cost, f0 + self.params.max_log_cost);
        // exp was taken of a clamped f, so ln gives it back (to rounding);
        // masked cells' wall costs clamp to the top and are masked again
        state.f = start.cost.as_slice().iter().map(|&c| c.ln().clamp(lo, hi)).collect();
        state.cost = Arc::clone(&start.cost);
        state.iteration = done as usize;
        run(state, self.params.warm_iterations)
    }
}

/// `iterations` steps of `state` (none for an empty training set), then the
/// model. With the environment variable `ALFD_LEARCH_TRACE` set to a file
/// name, every iteration also plans the training demonstrations under the
/// new cost and appends one line to that file (see [`Trace`]); results are
/// the same with and without it.
fn run(state: LearchState<'_>, iterations: usize) -> Result<NavModel, LearchError> {
    let file = std::env::var("ALFD_LEARCH_TRACE").ok().filter(|f| !f.is_empty());
    run_traced(state, iterations, file)
}

/// [`run`], tracing to `file` if given.
fn run_traced(mut state: LearchState<'_>, iterations: usize, file: Option<String>) -> Result<NavModel, LearchError> {
    if state.of_demo.is_empty() {
        return state.finish();
    }
    let mut trace = file.map(|f| Trace::new(&state, f));
    let mut stop = EarlyStop::new(state.params);
    for _ in 0..iterations {
        let report = state.step()?;
        if let Some(t) = &mut trace {
            t.record(&state, &report)?;
        }
        if stop.after(report.objective) {
            break;
        }
    }
    state.finish()
}

/// The opt-in early stop (`stop_tol > 0`; inexact, off by default): after
/// at least `min_iterations` iterations of this run, the fit ends once the
/// last `stop_window + 1` objectives (each taken before its iteration's
/// step) spread by at most `stop_tol` times the largest of them. The spread
/// of a window rather than the change between two iterations, because late
/// objectives oscillate in the third decimal (docs/performance.md).
struct EarlyStop {
    tol: f64,
    window: usize,
    min_iterations: usize,
    objectives: Vec<f64>,
}

impl EarlyStop {
    fn new(p: &LearchParams) -> Self {
        Self { tol: p.stop_tol, window: p.stop_window, min_iterations: p.min_iterations, objectives: Vec::new() }
    }

    /// Records one iteration's objective; true when the fit should end here.
    fn after(&mut self, objective: f64) -> bool {
        if self.tol <= 0.0 {
            return false;
        }
        self.objectives.push(objective);
        let n = self.objectives.len();
        if n < self.min_iterations || n <= self.window {
            return false;
        }
        let last = &self.objectives[n - self.window - 1..];
        let (lo, hi) = last.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        hi - lo <= self.tol * hi
    }
}

/// The opt-in per-iteration trace (`ALFD_LEARCH_TRACE=FILE`): after each
/// iteration, the training demonstrations are planned under the new cost
/// (plain searches, as the evaluation plans) and one line is appended to
/// FILE:
///
/// ```text
/// fit=17 demos=20 iteration=3 objective=0.0412 step=0.2887 cost_ratio=1.0731 changed=6 seconds=1.92
/// ```
///
/// `fit` numbers the fits of the process, `objective` is the iteration's
/// normalised objective (before its step), `cost_ratio` the mean training
/// cost ratio under the cost after the step, `changed` how many distinct
/// demonstrations' optimal paths differ from the previous iteration's (the
/// first iteration compares with the initial cost's plans) and `seconds`
/// the iteration's wall time without the trace's own planning.
struct Trace {
    file: String,
    fit: u64,
    queries: Vec<PathQuery>,
    previous: Vec<Vec<Cell>>,
}

impl Trace {
    fn new(state: &LearchState<'_>, file: String) -> Self {
        use std::sync::atomic::{AtomicU64, Ordering};
        static FITS: AtomicU64 = AtomicU64::new(0);
        let queries: Vec<PathQuery> = state.demos.iter().map(|d| PathQuery::new(d.start, d.goal)).collect();
        let plans = state.view.planner.plan_many(&state.cost, &queries);
        let previous = plans.into_iter().map(|p| p.map(|p| p.path).unwrap_or_default()).collect();
        Self { file, fit: FITS.fetch_add(1, Ordering::Relaxed), queries, previous }
    }

    fn record(&mut self, state: &LearchState<'_>, report: &IterationReport) -> Result<(), LearchError> {
        use std::io::Write;
        static FILE: Mutex<()> = Mutex::new(());
        let plans = state.view.planner.plan_many(&state.cost, &self.queries);
        let costs = state.cost.as_slice();
        let (mut changed, mut ratios) = (0usize, Vec::with_capacity(state.of_demo.len()));
        let mut per_distinct = Vec::with_capacity(plans.len());
        for ((d, plan), prev) in state.demos.iter().zip(plans).zip(&mut self.previous) {
            let plan = plan.ok_or(LearchError::NoPath { index: d.first })?;
            let demo_cost: f64 = d.visits.iter().map(|&(i, w)| w * costs[i as usize]).sum();
            per_distinct.push(ratio(demo_cost, plan.cost));
            changed += usize::from(plan.path != *prev);
            *prev = plan.path;
        }
        ratios.extend(state.of_demo.iter().map(|&u| per_distinct[u]));
        let seconds = (report.planning + report.regression + report.cost_map).as_secs_f64();
        let line = format!(
            "fit={} demos={} iteration={} objective={:.6} step={:.4} cost_ratio={:.6} changed={} seconds={:.3}\n",
            self.fit,
            state.of_demo.len(),
            report.iteration,
            report.objective,
            report.step,
            mean(&ratios),
            changed,
            seconds
        );
        let _guard = FILE.lock().unwrap_or_else(PoisonError::into_inner);
        let written = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.file)
            .and_then(|mut f| f.write_all(line.as_bytes()));
        written.map_err(|e| LearchError::Trace { file: self.file.clone(), reason: e.to_string() })
    }
}

impl Learner<Navigation> for LearchCostmap {
    fn name(&self) -> &'static str {
        KIND
    }
    /// Deterministic: LEARCH draws no random numbers, so `rng` is unused.
    fn fit(
        &self,
        view: &NavView,
        data: &<Navigation as Domain>::Dataset,
        _rng: &mut StreamRng,
    ) -> Result<NavModel, PluginError> {
        Ok(self.fit_model(view, data)?)
    }
    /// [`LearchCostmap::fit_model_from`]: `warm_iterations` iterations from
    /// `start`'s cost.
    fn fit_from(
        &self,
        view: &NavView,
        data: &<Navigation as Domain>::Dataset,
        start: &NavModel,
        _rng: &mut StreamRng,
    ) -> Result<NavModel, PluginError> {
        Ok(self.fit_model_from(view, data, start)?)
    }
}

impl LearchState<'_> {
    /// The cost the next iteration plans on.
    pub fn cost(&self) -> &Arc<CostGrid> {
        &self.cost
    }

    /// Iterations run so far.
    pub fn iterations(&self) -> usize {
        self.iteration
    }

    /// Runs one LEARCH iteration: plans every demonstration under the
    /// loss-augmented cost, fits the regressor to the balanced functional
    /// gradient and takes the step `f ← clamp(f + η_t h_t)`.
    pub fn step(&mut self) -> Result<IterationReport, LearchError> {
        let t = self.iteration + 1;
        let p = self.params;

        let t0 = Instant::now();
        let planned = self.plan_all()?;
        let planning = t0.elapsed();

        let t1 = Instant::now();
        let (objective, demo_total) = self.assemble_gradient(&planned);
        let bands = self.stats.bands();
        self.points.clear(bands);
        let mut z = vec![0.0f64; bands];
        for &(cell, g) in &self.grad {
            self.stats.standardise(self.view.features.at(cell as usize), &mut z);
            self.points.z.extend_from_slice(&z);
            // descent: raise the cost where the gradient is negative
            self.points.y.push(if g < 0.0 { 1.0 } else { -1.0 });
            self.points.w.push(g.abs());
        }
        let fitted = self.fit_step()?;
        let regression = t1.elapsed();

        let t2 = Instant::now();
        let eta = p.step / (t as f64).powf(p.step_decay);
        if let Some(h) = &fitted {
            let raw = h.to_raw(&self.stats);
            let f0 = p.initial_cost.ln();
            let mut cost = vec![0.0f64; self.f.len()];
            raw.step_map(&self.view.features, eta, (f0 - p.max_log_cost, f0 + p.max_log_cost), &mut self.f, &mut cost);
            self.view.features.mask_costs(&mut cost);
            self.cost = Arc::new(CostGrid::new(self.view.shape(), cost)?);
        }
        let cost_map = t2.elapsed();

        for &u in &self.of_demo {
            self.encountered.extend_from_slice(&self.demos[u].cells);
            self.encountered.extend_from_slice(&planned[u].path);
        }
        let normalised = if demo_total > 0.0 { objective / demo_total } else { 0.0 };
        self.objective_first.get_or_insert(normalised);
        self.objective_last = Some(normalised);
        self.iteration = t;
        Ok(IterationReport {
            iteration: t,
            objective: normalised,
            objective_raw: objective,
            step: eta,
            points: self.points.len(),
            planning,
            regression,
            cost_map,
        })
    }

    /// The functional gradient `∂R/∂cost(x) = Σ_e count_e · [N_e(x) − (1 − λ m_e(x)) N*_e(x)]`
    /// into `self.grad` (distinct cells in index order, non-zero entries
    /// only); returns the objective `R` and `Σ_e count_e · cost(P_e)`.
    fn assemble_gradient(&mut self, planned: &[Planned]) -> (f64, f64) {
        let lambda = self.params.loss_scale;
        self.entries.clear();
        let (mut demo_total, mut objective) = (0.0f64, 0.0f64);
        for (d, pl) in self.demos.iter().zip(planned) {
            demo_total += d.count * pl.demo_cost;
            objective += d.count * (pl.demo_cost - pl.aug_cost);
            self.entries.extend(d.visits.iter().map(|&(i, w)| (i, d.count * w)));
            let star = visit_weights(self.view.shape(), &pl.path);
            self.entries.extend(star.iter().map(|&(i, w)| (i, -d.count * w * (1.0 - lambda * d.loss_of(i)))));
        }
        // stable sort: within a cell, contributions keep demonstration order,
        // so the per-cell sums are the same whatever the thread count
        self.entries.sort_by_key(|&(i, _)| i);
        self.grad.clear();
        let mut k = 0;
        while k < self.entries.len() {
            let cell = self.entries[k].0;
            let mut g = 0.0;
            while k < self.entries.len() && self.entries[k].0 == cell {
                g += self.entries[k].1;
                k += 1;
            }
            if g != 0.0 {
                self.grad.push((cell, g));
            }
        }
        (objective, demo_total)
    }

    /// The regression of this iteration's points, or `None` when there is
    /// nothing to learn (no gradient, or balancing impossible because every
    /// point asks for the same direction: a uniform shift changes no plan).
    fn fit_step(&mut self) -> Result<Option<Fitted>, LearchError> {
        let pts = &mut self.points;
        if pts.is_empty() {
            return Ok(None);
        }
        let (mut up, mut down) = (0.0f64, 0.0f64);
        for (y, w) in pts.y.iter().zip(&pts.w) {
            if *y > 0.0 { up += w } else { down += w }
        }
        if self.params.balance {
            if up <= 0.0 || down <= 0.0 {
                return Ok(None);
            }
            for (y, w) in pts.y.iter().zip(pts.w.iter_mut()) {
                *w *= if *y > 0.0 { 0.5 / up } else { 0.5 / down };
            }
        } else {
            let total = up + down;
            pts.w.iter_mut().for_each(|w| *w /= total);
        }
        Ok(Some(self.regressor.fit(pts, self.params)?))
    }

    /// Plans P* for every distinct demonstration under the loss-augmented
    /// cost, in parallel, one task per demonstration, longest first.
    ///
    /// A task takes a copy of the cost grid from a small pool (cloning the
    /// base only when the pool is empty, so at most one copy per concurrent
    /// task), raises the cells of its loss band in place, plans, restores
    /// those cells exactly and returns the copy. Every plan therefore sees
    /// the same grid whatever the scheduling, and results are kept by
    /// demonstration index.
    fn plan_all(&self) -> Result<Vec<Planned>, LearchError> {
        let lambda = self.params.loss_scale;
        let planner: &dyn Planner = &*self.view.planner;
        let base = &*self.cost;
        let costs = base.as_slice();
        let pool: Mutex<Vec<CostGrid>> = Mutex::new(Vec::new());
        // a poisoned pool only means another task panicked; its grids are
        // still consistent (set_costs checks before it writes)
        let take = || {
            let spare = pool.lock().unwrap_or_else(PoisonError::into_inner).pop();
            spare.unwrap_or_else(|| base.clone()) // cloned outside the lock
        };
        let give = |g: CostGrid| pool.lock().unwrap_or_else(PoisonError::into_inner).push(g);
        // Landmark fields on the base cost lower-bound every augmented search
        // (augmented costs are never below it), so one table serves all. A
        // constant base cost (the initial hypothesis) is planned without
        // them: its countless equal-cost paths would be broken differently
        // from the plain search, and the chosen path enters the gradient.
        let p = &self.params;
        let enough = self.demos.len() as f64 >= p.landmark_threshold * p.landmarks as f64;
        let landmarks = if p.landmarks > 0 && enough && base.min_cost() < base.max_cost() {
            Some(Landmarks::build(planner, base, &Landmarks::border_cells(base.shape(), p.landmarks))?)
        } else {
            None
        };
        let search = |g: &CostGrid, d: &Demo| match &landmarks {
            Some(lm) => planner.plan_bounded(g, d.start, d.goal, lm),
            None => planner.plan(g, d.start, d.goal),
        };
        let plan_one = |d: &Demo| -> Result<Planned, LearchError> {
            let plan = if lambda > 0.0 && !d.band.is_empty() {
                let mut g = take();
                // (1 − λ m)/(1 − λ) ≥ 1: the augmented cost c·(1 − λ m) divided
                // by (1 − λ), which changes no optimal path and leaves the
                // cells beyond the band alone
                let raised: Vec<(usize, f64)> = d
                    .band
                    .iter()
                    .map(|&(i, m)| (i as usize, costs[i as usize] * ((1.0 - lambda * m) / (1.0 - lambda))))
                    .collect();
                g.set_costs(&raised)?;
                let plan = search(&g, d);
                let restore: Vec<(usize, f64)> = d.band.iter().map(|&(i, _)| (i as usize, costs[i as usize])).collect();
                g.set_costs(&restore)?;
                give(g);
                plan
            } else {
                // no loss: the base grid is planned on unchanged
                search(base, d)
            };
            let plan = plan.ok_or(LearchError::NoPath { index: d.first })?;
            let path: Vec<u32> = plan.path.iter().map(|&c| base.shape().index(c) as u32).collect();
            let demo_cost = d.visits.iter().map(|&(i, w)| w * costs[i as usize]).sum();
            let aug_cost = visit_weights(base.shape(), &path)
                .iter()
                .map(|&(i, w)| w * costs[i as usize] * (1.0 - lambda * d.loss_of(i)))
                .sum();
            Ok(Planned { path, demo_cost, aug_cost })
        };
        let results: Vec<(usize, Result<Planned, LearchError>)> =
            self.by_work.par_iter().with_max_len(1).map(|&u| (u, plan_one(&self.demos[u]))).collect();
        let mut out: Vec<Option<Planned>> = (0..self.demos.len()).map(|_| None).collect();
        for (u, r) in results {
            out[u] = Some(r?);
        }
        Ok(out.into_iter().flatten().collect())
    }

    /// The fitted model, with diagnostics: `training_cost_ratio_first`
    /// (under the initial constant cost), `training_cost_ratio_last` (under
    /// the learned cost; with `diagnostics`), `training_objective_first` /
    /// `_last` (the normalised objective of the first and last iteration) and
    /// `iterations`.
    pub fn finish(self) -> Result<NavModel, LearchError> {
        let mut diagnostics = Vec::new();
        if !self.of_demo.is_empty() {
            diagnostics.push(("training_cost_ratio_first".to_string(), self.cost_ratio_first));
            if self.params.diagnostics {
                let queries: Vec<PathQuery> = self.demos.iter().map(|d| PathQuery::new(d.start, d.goal)).collect();
                let plans = self.view.planner.plan_many(&self.cost, &queries);
                let costs = self.cost.as_slice();
                let mut per_distinct = Vec::with_capacity(self.demos.len());
                for (d, plan) in self.demos.iter().zip(plans) {
                    let plan = plan.ok_or(LearchError::NoPath { index: d.first })?;
                    let demo_cost: f64 = d.visits.iter().map(|&(i, w)| w * costs[i as usize]).sum();
                    per_distinct.push(ratio(demo_cost, plan.cost));
                }
                let ratios: Vec<f64> = self.of_demo.iter().map(|&u| per_distinct[u]).collect();
                diagnostics.push(("training_cost_ratio_last".to_string(), mean(&ratios)));
            }
            if let (Some(a), Some(b)) = (self.objective_first, self.objective_last) {
                diagnostics.push(("training_objective_first".to_string(), a));
                diagnostics.push(("training_objective_last".to_string(), b));
            }
        }
        diagnostics.push(("iterations".to_string(), self.iteration as f64));
        Ok(NavModel { cost: self.cost, initial: self.initial, encountered: Arc::new(self.encountered), diagnostics })
    }
}

/// Mean over `demos` of cost(demo) ÷ cost(optimal path) under `cost`
/// (Silver et al.'s cost ratio; ≥ 1 for an exact planner, 1 when every
/// demonstration is optimal). Plans in parallel; `None` if `demos` is empty
/// or a demonstration leaves the grid or has no path.
///
/// ```
/// use alfd_nav::prelude::*;
/// use alfd_nav::test_utils::{SimpleDijkstra, two_terrain_cost, two_terrain_scene};
/// use alfd_learners::learch::mean_cost_ratio;
/// let scene = two_terrain_scene(Shape::new(8, 8));
/// let cost = two_terrain_cost(&scene);
/// let plan = SimpleDijkstra.plan(&cost, Cell::new(7, 0), Cell::new(0, 7)).unwrap();
/// let demo = Demonstration { query: PathQuery::new(Cell::new(7, 0), Cell::new(0, 7)), path: plan.path };
/// assert!((mean_cost_ratio(&SimpleDijkstra, &cost, &[demo]).unwrap() - 1.0).abs() < 1e-12);
/// ```
pub fn mean_cost_ratio(planner: &dyn Planner, cost: &CostGrid, demos: &[Demonstration]) -> Option<f64> {
    if demos.is_empty() || demos.iter().any(|d| check_path(cost.shape(), &d.path).is_err()) {
        return None;
    }
    let queries: Vec<PathQuery> = demos.iter().map(|d| PathQuery::new(d.path[0], d.path[d.path.len() - 1])).collect();
    let plans = planner.plan_many(cost, &queries);
    let mut ratios = Vec::with_capacity(demos.len());
    for (d, plan) in demos.iter().zip(plans) {
        ratios.push(ratio(cost.path_cost(&d.path), plan?.cost));
    }
    Some(mean(&ratios))
}

/// `a / b`, with 0 / 0 = 1 (a one-cell path is trivially optimal).
fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 { a / b } else { 1.0 }
}

/// The cells nearer than `radius` to a path cell (Euclidean, between cell
/// centres) with their loss fraction `m = d / radius`, sorted by index; the
/// path's own cells have m = 0. O(path length × radius²).
fn loss_band(shape: Shape, path: &[Cell], radius: f64) -> Vec<(u32, f64)> {
    let r = radius.ceil() as i64;
    let r2 = radius * radius;
    let offsets: Vec<(i64, i64, u64)> = (-r..=r)
        .flat_map(|dr| (-r..=r).map(move |dc| (dr, dc)))
        .filter(|&(dr, dc)| ((dr * dr + dc * dc) as f64) < r2)
        .map(|(dr, dc)| (dr, dc, (dr * dr + dc * dc) as u64))
        .collect();
    // key = index << 32 | squared distance: sorting puts the nearest first
    let mut keys: Vec<u64> = Vec::with_capacity(path.len() * offsets.len());
    for &c in path {
        for &(dr, dc, d2) in &offsets {
            let (row, col) = (i64::from(c.row) + dr, i64::from(c.col) + dc);
            if row >= 0 && col >= 0 && (row as usize) < shape.rows && (col as usize) < shape.cols {
                keys.push(((row as u64 * shape.cols as u64 + col as u64) << 32) | d2);
            }
        }
    }
    keys.sort_unstable();
    keys.dedup_by_key(|k| *k >> 32);
    keys.into_iter().map(|k| ((k >> 32) as u32, ((k & 0xffff_ffff) as f64).sqrt() / radius)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::domain::Dataset;
    use alfd_framework::oracle::Oracle;
    use alfd_framework::rng::stream;
    use alfd_framework::world::Scene;
    use alfd_nav::test_utils::{PlanningOracle, SimpleDijkstra, two_terrain_cost, two_terrain_scene};

    fn demos(scene: &Scene<Navigation>, oracle: &PlanningOracle, n: usize, seed: u64) -> NavDataset {
        let mut rng = stream(seed, "queries", 0);
        let mut data = NavDataset::default();
        for _ in 0..n {
            let q = scene.view.random_query(12, &mut rng);
            let a = oracle.answer(&q, &mut rng).unwrap();
            data.push(q, a);
        }
        data
    }

    fn two_terrain(n: usize) -> (Scene<Navigation>, PlanningOracle, NavDataset) {
        let scene = two_terrain_scene(Shape::new(32, 32));
        let oracle = PlanningOracle::new(two_terrain_cost(&scene));
        let data = demos(&scene, &oracle, n, 1);
        (scene, oracle, data)
    }

    fn fit(params: LearchParams, view: &NavView, data: &NavDataset) -> NavModel {
        LearchCostmap::new(params).unwrap().fit(view, data, &mut stream(0, "fit", 0)).unwrap()
    }

    fn diag(m: &NavModel, key: &str) -> f64 {
        m.diagnostics.iter().find(|(k, _)| k == key).map(|(_, v)| *v).unwrap()
    }

    fn road_and_grass(scene: &Scene<Navigation>, cost: &CostGrid) -> (f64, f64) {
        let classes = scene.truth.classes.as_ref().unwrap().classes.as_slice();
        let avg = |k: u8| {
            let v: Vec<f64> = classes.iter().zip(cost.as_slice()).filter(|(c, _)| **c == k).map(|(_, x)| *x).collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        (avg(0), avg(1))
    }

    #[test]
    fn learns_two_terrain_training_ratio_and_road_cheaper() {
        for regressor in [Regressor::Linear, Regressor::Tree] {
            let name = format!("{regressor:?}");
            let (scene, _, data) = two_terrain(6);
            let params = LearchParams { regressor, ..Default::default() };
            let model = fit(params, &scene.view, &data);
            let before = mean_cost_ratio(&SimpleDijkstra, &model.initial, &data.demos).unwrap();
            let after = mean_cost_ratio(&SimpleDijkstra, &model.cost, &data.demos).unwrap();
            assert!(before > 1.05, "{name}: the demonstrations must be non-trivial, ratio {before}");
            assert!(after < before, "{name}: training cost ratio {after} not below {before}");
            assert!(after < 1.0 + 0.25 * (before - 1.0), "{name}: training cost ratio {after} vs {before}");
            assert!((diag(&model, "training_cost_ratio_first") - before).abs() < 1e-9);
            assert!((diag(&model, "training_cost_ratio_last") - after).abs() < 1e-9);
            let (road, grass) = road_and_grass(&scene, &model.cost);
            assert!(road < 0.5 * grass, "{name}: road {road} vs grass {grass}");
        }
    }

    #[test]
    fn a_warm_start_continues_the_given_model() {
        let (scene, _, data) = two_terrain(6);
        let learner =
            LearchCostmap::new(LearchParams { iterations: 8, warm_iterations: 3, ..Default::default() }).unwrap();
        let head = NavDataset { demos: data.demos[..3].to_vec() };
        let start = learner.fit_model(&scene.view, &head).unwrap();
        let warm = learner.fit_model_from(&scene.view, &data, &start).unwrap();
        assert_eq!(diag(&warm, "iterations"), 8.0 + 3.0, "the start's iterations, then warm_iterations more");
        // three iterations from the start's cost are not three from the prior
        let cold = LearchCostmap::new(LearchParams { iterations: 3, ..Default::default() }).unwrap();
        let cold = cold.fit_model(&scene.view, &data).unwrap();
        assert!(warm.cost.as_slice() != cold.cost.as_slice());
        let before = mean_cost_ratio(&SimpleDijkstra, &start.cost, &data.demos).unwrap();
        let after = mean_cost_ratio(&SimpleDijkstra, &warm.cost, &data.demos).unwrap();
        assert!(after <= before + 1e-9, "warm-started fit worsened the training ratio: {before} -> {after}");
        // a model of another map size is refused
        let small = two_terrain_scene(Shape::new(16, 16));
        let other = learner.fit_model(&small.view, &NavDataset::default()).unwrap();
        let err = learner.fit_model_from(&scene.view, &data, &other).unwrap_err();
        assert!(err.to_string().contains("16x16"), "{err}");
    }

    #[test]
    fn the_trace_records_every_iteration_and_changes_nothing() {
        let (scene, _, data) = two_terrain(5);
        let learner = LearchCostmap::new(LearchParams { iterations: 4, ..Default::default() }).unwrap();
        let file = std::env::temp_dir().join(format!("alfd-learch-trace-{}.txt", std::process::id()));
        let _ = std::fs::remove_file(&file);
        let traced =
            run_traced(learner.start(&scene.view, &data).unwrap(), 4, Some(file.display().to_string())).unwrap();
        let plain = learner.fit_model(&scene.view, &data).unwrap();
        assert!(traced.cost.as_slice() == plain.cost.as_slice() && traced.diagnostics == plain.diagnostics);
        let text = std::fs::read_to_string(&file).unwrap();
        std::fs::remove_file(&file).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4, "{text}");
        assert!(lines[0].contains("demos=5 iteration=1 objective="), "{text}");
        // the last iteration's ratio is the model's
        let last = lines[3].split(' ').find_map(|w| w.strip_prefix("cost_ratio=")).unwrap();
        assert!((last.parse::<f64>().unwrap() - diag(&plain, "training_cost_ratio_last")).abs() < 1e-5, "{text}");
    }

    #[test]
    fn the_early_stop_fires_on_a_flat_window_only() {
        let p = |tol, window, min| LearchParams {
            stop_tol: tol,
            stop_window: window,
            min_iterations: min,
            ..Default::default()
        };
        let fires = |params: &LearchParams, objectives: &[f64]| {
            let mut stop = EarlyStop::new(params);
            objectives.iter().position(|&o| stop.after(o)).map(|i| i + 1)
        };
        let falling = [0.4, 0.3, 0.27, 0.26, 0.2551, 0.2549, 0.2552, 0.2550, 0.2550];
        // off: never, even on a constant objective
        assert_eq!(fires(&p(0.0, 1, 1), &[0.3; 20]), None);
        // spread of the last 3 objectives <= 0.5 % of their largest: first at iteration 7
        assert_eq!(fires(&p(0.005, 2, 1), &falling), Some(7));
        // min_iterations holds it back; a longer window needs more flat objectives
        assert_eq!(fires(&p(0.005, 2, 8), &falling), Some(8));
        assert_eq!(fires(&p(0.005, 4, 1), &falling), Some(9));
        // an oscillation wider than the tolerance never stops
        assert_eq!(fires(&p(0.005, 2, 1), &[0.3, 0.29, 0.3, 0.29, 0.3, 0.29, 0.3]), None);
    }

    #[test]
    fn an_early_stopped_fit_is_a_shorter_fit() {
        let (scene, _, data) = two_terrain(5);
        let stopping =
            LearchParams { iterations: 30, stop_tol: 0.5, stop_window: 1, min_iterations: 3, ..Default::default() };
        let stopped = LearchCostmap::new(stopping).unwrap().fit_model(&scene.view, &data).unwrap();
        let n = diag(&stopped, "iterations") as usize;
        assert!((3..30).contains(&n), "a 50 % tolerance stops early, after min_iterations: {n}");
        // the same as a fit with that many iterations and no early stop
        let short = LearchCostmap::new(LearchParams { iterations: n, ..Default::default() }).unwrap();
        let plain = short.fit_model(&scene.view, &data).unwrap();
        assert!(stopped.cost.as_slice() == plain.cost.as_slice() && stopped.diagnostics == plain.diagnostics);
    }

    #[test]
    fn validation_cost_ratio_improves() {
        let (scene, oracle, data) = two_terrain(6);
        let held_out = demos(&scene, &oracle, 20, 99);
        let model = fit(LearchParams::default(), &scene.view, &data);
        let before = mean_cost_ratio(&SimpleDijkstra, &model.initial, &held_out.demos).unwrap();
        let after = mean_cost_ratio(&SimpleDijkstra, &model.cost, &held_out.demos).unwrap();
        assert!(after < before, "validation cost ratio {after} not below {before}");
        assert!(after < 1.0 + 0.5 * (before - 1.0), "validation cost ratio {after} vs {before}");
    }

    #[test]
    fn linfa_regressors_lower_the_validation_cost_ratio() {
        use crate::learch::regressors::{ElasticNetParams, ElasticNetRegressor, LinfaRegressor};
        let (scene, oracle, data) = two_terrain(6);
        let held_out = demos(&scene, &oracle, 20, 99);
        let regressors: Vec<Arc<dyn LearchRegressor>> = vec![
            Arc::new(ElasticNetRegressor::new(ElasticNetParams::default()).unwrap()),
            // linfa's elastic net through the generic adapter (unweighted: it ignores weights)
            Arc::new(LinfaRegressor::<_, linfa_elasticnet::ElasticNetError>::new(
                "en",
                linfa_elasticnet::ElasticNet::<f64>::params().penalty(1e-3),
            )),
        ];
        for r in regressors {
            let name = r.name();
            let learner = LearchCostmap::with_regressor(LearchParams::default(), r).unwrap();
            let model = learner.fit(&scene.view, &data, &mut stream(0, "fit", 0)).unwrap();
            // 0 iterations: the constant initial cost
            let before = mean_cost_ratio(&SimpleDijkstra, &model.initial, &held_out.demos).unwrap();
            let after = mean_cost_ratio(&SimpleDijkstra, &model.cost, &held_out.demos).unwrap();
            assert!(before > 1.05, "{name}: non-trivial validation demonstrations, ratio {before}");
            assert!(after < 1.0 + 0.5 * (before - 1.0), "{name}: validation cost ratio {after} vs {before}");
        }
    }

    #[test]
    fn a_regressor_table_needs_the_registry() {
        let spec = alfd_framework::config::PluginSpec::of_kind("linfa-elasticnet");
        let e =
            LearchCostmap::new(LearchParams { regressor: Regressor::Plugin(spec), ..Default::default() }).unwrap_err();
        assert_eq!(e.field, "regressor");
    }

    #[test]
    fn empty_dataset_gives_initial_hypothesis() {
        let scene = two_terrain_scene(Shape::new(8, 8));
        let params = LearchParams { initial_cost: 2.5, ..Default::default() };
        let model = fit(params, &scene.view, &NavDataset::default());
        assert!(model.cost.as_slice().iter().all(|&c| c == 2.5));
        assert_eq!(*model.cost, *model.initial);
        assert!(model.encountered.is_empty());
    }

    #[test]
    fn same_data_same_cost_whatever_the_thread_count() {
        for regressor in [Regressor::Linear, Regressor::Tree] {
            let name = format!("{regressor:?}");
            let (scene, _, data) = two_terrain(5);
            let params = LearchParams { regressor, iterations: 8, ..Default::default() };
            let run = |threads: usize| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| fit(params.clone(), &scene.view, &data))
            };
            let (a, b, c) = (run(1), run(2), run(2));
            assert_eq!(a.cost.as_slice(), b.cost.as_slice(), "{name}");
            assert_eq!(b.cost.as_slice(), c.cost.as_slice(), "{name}");
            assert_eq!(a.encountered, b.encountered);
            assert_eq!(a.diagnostics, b.diagnostics);
        }
    }

    /// A smooth-feature world planned by the crate's Dijkstra (which implements
    /// `plan_bounded`, so landmarks are really used), and its demonstrations.
    fn smooth_world(side: usize, n: usize) -> (NavView, NavDataset) {
        use super::super::synth::{log_linear_cost, optimal_demos, smooth_raster};
        let shape = Shape::new(side, side);
        let planner: Arc<dyn Planner> = Arc::new(crate::planner::DijkstraPlanner::default());
        let features = Arc::new(smooth_raster(shape, 6, 3));
        let truth = log_linear_cost(&features, 0.0, &[0.8, -0.6, 0.5, 0.4, -0.3, 0.3]);
        let data = optimal_demos(&*planner, &truth, n, (side / 3) as u32, 4);
        (NavView { features, planner, cell_size_m: 1.0, min_separation: 2 }, data)
    }

    #[test]
    fn landmarks_on_and_off_learn_the_same_cost() {
        let (view, data) = smooth_world(40, 12);
        // the linear regressor keeps the costs continuous (no ties between
        // paths, so both searches find the very same path); the tree's
        // piecewise-constant costs tie, and tied optima may differ
        let base = LearchParams { iterations: 6, regressor: Regressor::Linear, ..Default::default() };
        let off = fit(LearchParams { landmarks: 0, ..base.clone() }, &view, &data);
        for landmarks in [1, 4, 8] {
            let on = fit(LearchParams { landmarks, landmark_threshold: 0.0, ..base.clone() }, &view, &data);
            for key in ["training_objective_first", "training_objective_last", "training_cost_ratio_last"] {
                let (a, b) = (diag(&off, key), diag(&on, key));
                assert!((a - b).abs() <= 1e-9 * a.abs().max(1.0), "L={landmarks} {key}: {a} vs {b}");
            }
            let worst = off
                .cost
                .as_slice()
                .iter()
                .zip(on.cost.as_slice())
                .map(|(a, b)| (a / b - 1.0).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-9, "L={landmarks}: learned costs differ by {worst}");
            // continuous costs: no ties, so the very same paths were planned
            assert_eq!(off.encountered, on.encountered, "L={landmarks}");
        }
        // the same with the threshold keeping landmarks off (12 < 4 x 4)
        let gated = fit(LearchParams { landmarks: 4, landmark_threshold: 4.0, ..base.clone() }, &view, &data);
        assert_eq!(gated.cost.as_slice(), off.cost.as_slice());
    }

    #[test]
    fn landmarks_with_a_planner_without_plan_bounded_still_work() {
        // SimpleDijkstra keeps the trait's default plan_bounded (plain plan).
        let (scene, _, data) = two_terrain(5);
        let params = LearchParams { iterations: 4, ..Default::default() };
        let off = fit(LearchParams { landmarks: 0, ..params.clone() }, &scene.view, &data);
        let on = fit(LearchParams { landmarks: 4, landmark_threshold: 0.0, ..params }, &scene.view, &data);
        assert_eq!(off.cost.as_slice(), on.cost.as_slice());
        assert_eq!(off.encountered, on.encountered);
    }

    #[test]
    fn landmarks_are_thread_count_independent() {
        let (view, data) = smooth_world(32, 10);
        let params = LearchParams { iterations: 4, landmarks: 8, landmark_threshold: 0.0, ..Default::default() };
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| fit(params.clone(), &view, &data))
        };
        let (a, b) = (run(1), run(3));
        assert_eq!(a.cost.as_slice(), b.cost.as_slice());
        assert_eq!(a.encountered, b.encountered);
        assert_eq!(a.diagnostics, b.diagnostics);
    }

    #[test]
    fn bootstrap_resamples_with_repeats_work() {
        let (scene, _, data) = two_terrain(6);
        let bag = alfd_framework::domain::bootstrap::<Navigation>(&data, &mut stream(3, "bag", 0));
        assert!(bag.demos.len() == 6);
        let model = fit(LearchParams::default(), &scene.view, &bag);
        assert!(diag(&model, "training_cost_ratio_last") < diag(&model, "training_cost_ratio_first"));
        // a demonstration given twice weighs twice: not the same as given once
        let twice = data.select(&[0, 0, 1, 2, 3, 4, 5]);
        let a = fit(LearchParams::default(), &scene.view, &twice);
        let b = fit(LearchParams::default(), &scene.view, &data);
        assert_ne!(a.cost.as_slice(), b.cost.as_slice());
        // encountered cells follow the training set, repeats included
        let per_iter = |m: &NavModel| m.encountered.len() / diag(m, "iterations") as usize;
        assert!(per_iter(&a) > per_iter(&b));
    }

    #[test]
    fn encountered_holds_demo_and_planned_cells() {
        let (scene, _, data) = two_terrain(3);
        let params = LearchParams { iterations: 4, ..Default::default() };
        let model = fit(params, &scene.view, &data);
        let shape = scene.view.shape();
        let demo_cells: usize = data.demos.iter().map(|d| d.path.len()).sum();
        assert!(model.encountered.len() > 4 * demo_cells);
        for d in &data.demos {
            for c in &d.path {
                assert!(model.encountered.contains(&(shape.index(*c) as u32)));
            }
        }
        assert!(model.encountered.iter().all(|&i| (i as usize) < shape.len()));
    }

    #[test]
    fn rejects_bad_demonstrations() {
        let scene = two_terrain_scene(Shape::new(8, 8));
        let learner = LearchCostmap::new(LearchParams::default()).unwrap();
        let q = PathQuery::new(Cell::new(0, 0), Cell::new(0, 3));
        let bad = [vec![], vec![Cell::new(0, 0), Cell::new(0, 2)], vec![Cell::new(0, 0), Cell::new(0, 8)]];
        for path in bad {
            let data = NavDataset { demos: vec![Demonstration { query: q, path }] };
            assert!(matches!(
                learner.fit_model(&scene.view, &data),
                Err(LearchError::BadDemonstration { index: 0, .. })
            ));
            assert!(learner.fit(&scene.view, &data, &mut stream(0, "f", 0)).is_err());
        }
    }

    #[test]
    fn one_cell_demonstration_is_harmless() {
        let (scene, _, mut data) = two_terrain(3);
        let c = Cell::new(4, 4);
        data.push(PathQuery::new(c, c), Demonstration { query: PathQuery::new(c, c), path: vec![c] });
        let model = fit(LearchParams { iterations: 5, ..Default::default() }, &scene.view, &data);
        assert!(model.cost.as_slice().iter().all(|v| v.is_finite() && *v > 0.0));
    }

    /// The objective computed independently of the learner's shortcuts: an
    /// explicit augmented grid cost · (1 − λ min(1, d / r)) with brute-force
    /// distances, planned with the reference Dijkstra. Returns R and the P*.
    fn reference_objective(cost: &CostGrid, paths: &[Vec<Cell>], lambda: f64, radius: f64) -> (f64, Vec<Vec<Cell>>) {
        let shape = cost.shape();
        let mut r = 0.0;
        let mut stars = Vec::new();
        for path in paths {
            let aug: Vec<f64> = (0..shape.len())
                .map(|i| {
                    let c = shape.cell(i);
                    let d = path.iter().map(|p| p.euclidean(c)).fold(f64::INFINITY, f64::min);
                    cost.as_slice()[i] * (1.0 - lambda * (d / radius).min(1.0))
                })
                .collect();
            let aug = CostGrid::new(shape, aug).unwrap();
            let star = SimpleDijkstra.plan(&aug, path[0], *path.last().unwrap()).unwrap();
            r += cost.path_cost(path) - aug.path_cost(&star.path);
            stars.push(star.path);
        }
        (r, stars)
    }

    fn random_grid(shape: Shape, rng: &mut StreamRng) -> CostGrid {
        use rand::Rng;
        CostGrid::new(shape, (0..shape.len()).map(|_| rng.gen_range(1.0..3.0)).collect()).unwrap()
    }

    fn random_view(shape: Shape, rng: &mut StreamRng) -> NavView {
        use rand::Rng;
        let bands = (0..3)
            .map(|b| (format!("b{b}"), (0..shape.len()).map(|_| rng.gen_range(-1.0f32..1.0)).collect()))
            .collect();
        NavView {
            features: Arc::new(alfd_nav::grid::FeatureRaster::from_bands(shape, bands).unwrap()),
            planner: Arc::new(SimpleDijkstra),
            cell_size_m: 1.0,
            min_separation: 2,
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 48, ..Default::default() })]
        /// The gradient LEARCH regresses on is the derivative of the
        /// loss-augmented objective (central finite differences on random
        /// grids, away from ties), and its objective equals the reference.
        #[test]
        fn gradient_matches_finite_differences(rows in 4usize..8, cols in 4usize..8, seed in 0u64..1_000_000) {
            use rand::Rng;
            let shape = Shape::new(rows, cols);
            let mut rng = stream(seed, "fd", 0);
            let view = random_view(shape, &mut rng);
            let other = random_grid(shape, &mut rng);
            let mut data = NavDataset::default();
            for _ in 0..2 {
                let q = view.random_query(2, &mut rng);
                let path = SimpleDijkstra.plan(&other, q.start, q.goal).unwrap().path;
                data.push(q, Demonstration { query: q, path });
            }
            let (lambda, radius) = (0.4, 1.7);
            let params = LearchParams { loss_scale: lambda, loss_radius: radius, ..Default::default() };
            let learner = LearchCostmap::new(params).unwrap();
            let mut st = learner.start(&view, &data).unwrap();
            let cost = random_grid(shape, &mut rng);
            st.cost = Arc::new(cost.clone());
            let planned = st.plan_all().unwrap();
            let (objective, _) = st.assemble_gradient(&planned);
            let paths: Vec<Vec<Cell>> = data.demos.iter().map(|d| d.path.clone()).collect();
            let (want, stars) = reference_objective(&cost, &paths, lambda, radius);
            proptest::prop_assert!((objective - want).abs() < 1e-9 * (1.0 + want.abs()), "{} vs {}", objective, want);

            let delta: Vec<f64> = (0..shape.len()).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let eps = 1e-6;
            let moved = |sign: f64| {
                let c: Vec<f64> = cost.as_slice().iter().zip(&delta).map(|(c, d)| c + sign * eps * d).collect();
                reference_objective(&CostGrid::new(shape, c).unwrap(), &paths, lambda, radius)
            };
            let ((up, s_up), (down, s_down)) = (moved(1.0), moved(-1.0));
            proptest::prop_assume!(s_up == stars && s_down == stars, "a tie: the optimal path changes");
            let fd = (up - down) / (2.0 * eps);
            let analytic: f64 = st.grad.iter().map(|&(i, g)| g * delta[i as usize]).sum();
            proptest::prop_assert!((fd - analytic).abs() < 1e-5 * (1.0 + analytic.abs()), "fd {} vs analytic {}", fd, analytic);
        }
    }

    #[test]
    fn first_step_is_a_descent_direction() {
        for regressor in [Regressor::Linear, Regressor::Tree] {
            let name = format!("{regressor:?}");
            let (scene, _, data) = two_terrain(6);
            let params = LearchParams { regressor, step: 0.01, ..Default::default() };
            let learner = LearchCostmap::new(params.clone()).unwrap();
            let mut st = learner.start(&scene.view, &data).unwrap();
            let mut before = st.clone();
            let planned = before.plan_all().unwrap();
            let _ = before.assemble_gradient(&planned);
            st.step().unwrap();
            // h = (f_new − f_old) / η; directional derivative Σ ∂R/∂c · c · h
            let eta = params.step;
            let d: f64 = before
                .grad
                .iter()
                .map(|&(i, g)| {
                    let i = i as usize;
                    g * before.cost.as_slice()[i] * (st.f[i] - before.f[i]) / eta
                })
                .sum();
            assert!(d < 0.0, "{name}: directional derivative {d}");
            let paths: Vec<Vec<Cell>> = data.demos.iter().map(|d| d.path.clone()).collect();
            let r0 = reference_objective(&before.cost, &paths, params.loss_scale, params.loss_radius).0;
            let r1 = reference_objective(&st.cost, &paths, params.loss_scale, params.loss_radius).0;
            assert!(r1 < r0, "{name}: objective {r1} not below {r0}");
        }
    }

    #[test]
    fn objective_does_not_increase_with_a_small_step() {
        for regressor in [Regressor::Linear, Regressor::Tree] {
            let name = format!("{regressor:?}");
            let (scene, _, data) = two_terrain(6);
            let params = LearchParams { regressor, step: 0.05, step_decay: 0.0, ..Default::default() };
            let learner = LearchCostmap::new(params).unwrap();
            let mut st = learner.start(&scene.view, &data).unwrap();
            let trace: Vec<f64> = (0..15).map(|_| st.step().unwrap().objective_raw).collect();
            for w in trace.windows(2) {
                assert!(w[1] <= w[0] * (1.0 + 1e-9), "{name}: objective rose: {trace:?}");
            }
            assert!(trace[14] < 0.9 * trace[0], "{name}: {trace:?}");
        }
    }

    #[test]
    fn visit_weights_reproduce_path_cost() {
        let shape = Shape::new(4, 5);
        let cost = CostGrid::new(shape, (1..=20).map(|v| f64::from(v) * 0.7).collect()).unwrap();
        let path = [Cell::new(0, 0), Cell::new(1, 1), Cell::new(1, 2), Cell::new(2, 3), Cell::new(3, 3)];
        let cells: Vec<u32> = path.iter().map(|&c| shape.index(c) as u32).collect();
        let w = visit_weights(shape, &cells);
        let s: f64 = w.iter().map(|&(i, w)| w * cost.as_slice()[i as usize]).sum();
        assert!((s - cost.path_cost(&path)).abs() < 1e-12);
    }

    #[test]
    fn loss_band_is_exact_distance_to_the_path() {
        let shape = Shape::new(12, 14);
        let path = [Cell::new(2, 2), Cell::new(3, 3), Cell::new(4, 4), Cell::new(4, 5), Cell::new(4, 6)];
        let radius = 3.5;
        let band = loss_band(shape, &path, radius);
        for i in 0..shape.len() {
            let c = shape.cell(i);
            let d = path.iter().map(|p| p.euclidean(c)).fold(f64::INFINITY, f64::min);
            let want = (d < radius).then_some(d / radius);
            let got = band.iter().find(|(j, _)| *j as usize == i).map(|(_, m)| *m);
            match (want, got) {
                (None, None) => {}
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-12, "cell {c:?}: {a} vs {b}"),
                other => panic!("cell {c:?}: {other:?}"),
            }
        }
        assert!(band.windows(2).all(|w| w[0].0 < w[1].0));
    }
}
