//! The MaxEnt IRL kernel (the soft dynamic program) and the learner loop.
//! See the module docs of [`super`] for the model and its deviations.

use super::params::MaxEntParams;
use crate::learch::mean_cost_ratio;
use crate::learch::regress::FeatureStats;
pub use crate::paths::visit_weights;
use crate::paths::{check_path, mean};
use alfd_framework::domain::Domain;
use alfd_framework::error::{ParamError, PluginError};
use alfd_framework::learner::Learner;
use alfd_framework::params::Params;
use alfd_framework::rng::StreamRng;
use alfd_nav::grid::{Cell, CostGrid, CostGridError, Shape};
use alfd_nav::planner::NEIGHBOURS;
use alfd_nav::{Demonstration, NavDataset, NavModel, NavView, Navigation};
use rayon::prelude::*;
use std::sync::Arc;

/// Registry name of the learner.
pub const KIND: &str = "maxent";

/// Largest soft value table one demonstration may need, in `f64` entries
/// ((horizon + 1) × window cells; 2²⁵ entries = 256 MiB).
pub const MAX_TABLE: usize = 1 << 25;

/// Why MaxEnt IRL could not fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MaxEntError {
    /// A demonstration that is not an 8-connected path inside the grid.
    #[error("demonstration {index}: {reason}")]
    BadDemonstration {
        /// Position of the demonstration in the training set.
        index: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// The soft value table of a demonstration would be too large.
    #[error(
        "demonstration {index} needs a soft value table of {entries} entries (horizon {horizon} steps x {cells} \
         window cells), more than {max}; use a smaller world or a smaller `horizon`"
    )]
    TooLarge {
        /// Position of the demonstration in the training set.
        index: usize,
        /// Horizon in steps.
        horizon: usize,
        /// Cells of its window.
        cells: usize,
        /// (horizon + 1) × cells.
        entries: usize,
        /// [`MAX_TABLE`].
        max: usize,
    },
    /// No walk of at most the horizon reaches the goal with a finite cost
    /// (cannot happen for a valid demonstration: the horizon covers it).
    #[error("no walk within the horizon for demonstration {index}")]
    NoWalk {
        /// Position of the demonstration in the training set.
        index: usize,
    },
    /// A cost grid could not be built (cannot happen with validated params).
    #[error(transparent)]
    Cost(#[from] CostGridError),
}

impl From<MaxEntError> for PluginError {
    fn from(e: MaxEntError) -> Self {
        PluginError::failed(KIND, e.to_string())
    }
}

/// The MaxEnt distribution over the walks from a start to a goal: its log
/// partition function and the expected visit weight of every cell.
#[derive(Debug, Clone, PartialEq)]
pub struct SoftVisits {
    /// `ln Z = ln Σ_ξ exp(−cost(ξ))` over the walks ξ of at most the horizon.
    pub log_partition: f64,
    /// `(cell, E[N(cell)])` for the cells with a positive expected visit
    /// weight, by row-major index; `N` are the visit weights of
    /// [`visit_weights`] (each step of length s gives s/2 to both its
    /// cells), so `Σ E[N(x)] c(x)` is the expected path cost.
    pub visits: Vec<(u32, f64)>,
}

/// The rectangle of cells a walk of at most `horizon` steps from `start`
/// to `goal` can visit (first row and column, rows, columns).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Window {
    r0: usize,
    c0: usize,
    rows: usize,
    cols: usize,
}

impl Window {
    /// A cell x is on such a walk only if `cheb(s, x) + cheb(x, g) ≤ K`; along
    /// rows that needs `2·(rows beyond the start–goal span) + |Δrow| ≤ K`, so
    /// the span widened by `⌊(K − |Δrow|)/2⌋` (columns alike) holds them all.
    fn of(shape: Shape, start: Cell, goal: Cell, horizon: usize) -> Option<Self> {
        if !shape.contains(start) || !shape.contains(goal) || start.chebyshev(goal) as usize > horizon {
            return None;
        }
        let axis = |a: u32, b: u32, len: usize| {
            let (lo, hi) = (a.min(b) as usize, a.max(b) as usize);
            let m = (horizon - (hi - lo)) / 2;
            let first = lo.saturating_sub(m);
            (first, (hi + m).min(len - 1) - first + 1)
        };
        let (r0, rows) = axis(start.row, goal.row, shape.rows);
        let (c0, cols) = axis(start.col, goal.col, shape.cols);
        Some(Self { r0, c0, rows, cols })
    }
    fn len(&self) -> usize {
        self.rows * self.cols
    }
    fn local(&self, c: Cell) -> usize {
        (c.row as usize - self.r0) * self.cols + (c.col as usize - self.c0)
    }
    fn global(&self, shape: Shape, i: usize) -> u32 {
        ((self.r0 + i / self.cols) * shape.cols + self.c0 + i % self.cols) as u32
    }
}

/// Neighbour `d` of window cell `i` (`None` outside the window).
#[inline]
fn neighbour(w: &Window, i: usize, d: usize) -> Option<usize> {
    let (r, c) = ((i / w.cols) as i64, (i % w.cols) as i64);
    let (dr, dc) = NEIGHBOURS[d];
    let (nr, nc) = (r + i64::from(dr), c + i64::from(dc));
    (nr >= 0 && nc >= 0 && (nr as usize) < w.rows && (nc as usize) < w.cols).then(|| nr as usize * w.cols + nc as usize)
}

/// Soft value iteration toward `goal` and the forward pass from `start`:
/// the exact MaxEnt distribution over the 8-connected walks of at most
/// `horizon` steps that end at the goal on first arrival, with
/// `P(ξ) ∝ exp(−cost(ξ))` and the planner's edge cost
/// `step × (c[u] + c[v]) / 2` (`cost` row-major over `shape`, all > 0).
///
/// Backward: `V_0(g) = 0`, `V_0(x) = ∞` elsewhere, and for k = 1..K
/// `V_k(g) = 0`, `V_k(x) = −ln Σ_y exp(−e(x, y) − V_{k−1}(y))` (log-sum-exp
/// about the smallest term), so `V_k(x) = −ln Z_k(x)` over walks of at most k
/// steps. Forward: `α_t` sums the weights of the t-step prefixes from the
/// start that have not reached the goal, and the step x → y taken as step
/// t has probability `α_{t−1}(x) e^{−e(x,y)} Z_{K−t}(y) / Z_K(s)`. Both run
/// in log space over the window of cells such walks can visit; O(K ·
/// window) time and memory. `None` when start or goal are outside the grid or
/// no walk within the horizon reaches the goal.
///
/// ```
/// use alfd_nav::grid::{Cell, Shape};
/// use alfd_learners::maxent::soft_visits;
/// // 1x3 corridor, unit costs, walks of at most 2 steps: only the straight one
/// let v = soft_visits(&[1.0; 3], Shape::new(1, 3), Cell::new(0, 0), Cell::new(0, 2), 2).unwrap();
/// assert!((v.log_partition + 2.0).abs() < 1e-12); // Z = e^{-2}
/// assert_eq!(v.visits, vec![(0, 0.5), (1, 1.0), (2, 0.5)]);
/// ```
pub fn soft_visits(cost: &[f64], shape: Shape, start: Cell, goal: Cell, horizon: usize) -> Option<SoftVisits> {
    let w = Window::of(shape, start, goal, horizon)?;
    let n = w.len();
    let (s, g) = (w.local(start), w.local(goal));
    // edge costs and half steps per (cell, direction); NaN marks no neighbour
    let mut edge = vec![f64::NAN; n * 8];
    let mut half = [0.0f64; 8];
    for (d, h) in half.iter_mut().enumerate() {
        let (dr, dc) = NEIGHBOURS[d];
        *h = if dr != 0 && dc != 0 { 0.5 * std::f64::consts::SQRT_2 } else { 0.5 };
    }
    let c = |i: usize| cost[w.global(shape, i) as usize];
    for i in 0..n {
        for d in 0..8 {
            if let Some(j) = neighbour(&w, i, d) {
                edge[i * 8 + d] = half[d] * (c(i) + c(j));
            }
        }
    }
    let nbr: Vec<[u32; 8]> =
        (0..n).map(|i| std::array::from_fn(|d| neighbour(&w, i, d).map_or(u32::MAX, |j| j as u32))).collect();

    // backward: V_k for k = 0..=K, row k at [k n, (k + 1) n)
    let mut v = vec![f64::INFINITY; (horizon + 1) * n];
    v[g] = 0.0;
    for k in 1..=horizon {
        let (done, rest) = v.split_at_mut(k * n);
        let (prev, cur) = (&done[(k - 1) * n..], &mut rest[..n]);
        for i in 0..n {
            if i == g {
                cur[i] = 0.0;
                continue;
            }
            let mut terms = [f64::INFINITY; 8];
            let mut m = f64::INFINITY;
            for d in 0..8 {
                let j = nbr[i][d];
                if j != u32::MAX {
                    let t = edge[i * 8 + d] + prev[j as usize];
                    terms[d] = t;
                    m = m.min(t);
                }
            }
            cur[i] = if m.is_finite() {
                let sum: f64 = terms.iter().filter(|t| t.is_finite()).map(|t| (m - t).exp()).sum();
                m - sum.ln()
            } else {
                f64::INFINITY
            };
        }
    }
    let vs = v[horizon * n + s];
    if !vs.is_finite() {
        return None;
    }

    // forward: log α_t, expected visit weights D
    let mut la = vec![f64::NEG_INFINITY; n];
    let mut next = vec![f64::NEG_INFINITY; n];
    la[s] = 0.0;
    let mut visits = vec![0.0f64; n];
    for t in 1..=horizon {
        let vt = &v[(horizon - t) * n..(horizon - t + 1) * n];
        next.fill(f64::NEG_INFINITY);
        let mut any = false;
        for j in 0..n {
            // a prefix ending where the goal is out of reach contributes nothing later
            if !vt[j].is_finite() {
                continue;
            }
            let mut a = [f64::NEG_INFINITY; 8];
            let mut m = f64::NEG_INFINITY;
            for d in 0..8 {
                let i = nbr[j][d];
                // the goal absorbs: no walk continues from it
                if i != u32::MAX && i as usize != g && la[i as usize] > f64::NEG_INFINITY {
                    // e(i, j) = e(j, i): edges are symmetric
                    let x = la[i as usize] - edge[j * 8 + d];
                    a[d] = x;
                    m = m.max(x);
                }
            }
            if m == f64::NEG_INFINITY {
                continue;
            }
            let mut ea = [0.0f64; 8];
            let mut sum = 0.0;
            for d in 0..8 {
                if a[d] > f64::NEG_INFINITY {
                    ea[d] = (a[d] - m).exp();
                    sum += ea[d];
                }
            }
            next[j] = m + sum.ln();
            any = true;
            // P(step i -> j at t) = exp(a − V_{K−t}(j) + V_K(s)), factored about m
            let scale = (m - vt[j] + vs).exp();
            for d in 0..8 {
                if ea[d] > 0.0 {
                    let p = ea[d] * scale * half[d];
                    visits[nbr[j][d] as usize] += p;
                    visits[j] += p;
                }
            }
        }
        std::mem::swap(&mut la, &mut next);
        if !any {
            break;
        }
    }
    let visits = (0..n).filter(|&i| visits[i] > 0.0).map(|i| (w.global(shape, i), visits[i])).collect();
    Some(SoftVisits { log_partition: -vs, visits })
}

/// Maximum-entropy IRL (Ziebart, Maas, Bagnell & Dey 2008): a log-linear
/// costmap `cost = exp(θ · [z, 1])` whose weights maximise the likelihood
/// of the demonstrations under the MaxEnt distribution over walks.
#[derive(Debug, Clone)]
pub struct MaxEntCostmap {
    params: MaxEntParams,
}

/// One distinct demonstration, prepared once per fit.
#[derive(Debug, Clone)]
struct Demo {
    first: usize,
    count: f64,
    start: Cell,
    goal: Cell,
    horizon: usize,
    cells: Vec<u32>,
    visits: Vec<(u32, f64)>,
}

/// What one iteration did.
#[derive(Debug, Clone, PartialEq)]
pub struct MaxEntReport {
    /// Iteration number, from 1.
    pub iteration: usize,
    /// Mean negative log-likelihood per training demonstration before the step
    /// (`cost(ξ_e) + ln Z_e`, ≥ 0; nats).
    pub nll: f64,
    /// Euclidean norm of the gradient of the penalised mean NLL.
    pub gradient_norm: f64,
}

/// The state of a MaxEnt fit between iterations: [`MaxEntCostmap::start`]
/// makes it, [`MaxEntState::step`] runs one Adam step, [`MaxEntState::finish`]
/// turns it into a model.
#[derive(Clone)]
pub struct MaxEntState<'a> {
    params: &'a MaxEntParams,
    view: &'a NavView,
    stats: FeatureStats,
    demos: Vec<Demo>,
    of_demo: Vec<usize>,
    /// Weights on the standardised features, then the bias.
    theta: Vec<f64>,
    adam_m: Vec<f64>,
    adam_v: Vec<f64>,
    /// Current log-cost per cell (clamped).
    f: Vec<f64>,
    cost: Arc<CostGrid>,
    initial: Arc<CostGrid>,
    iteration: usize,
    encountered: Vec<u32>,
    nll_first: Option<f64>,
    nll_last: Option<f64>,
    cost_ratio_first: f64,
}

impl MaxEntCostmap {
    /// A learner with validated `params`.
    pub fn new(params: MaxEntParams) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self { params })
    }

    /// The parameters.
    pub fn params(&self) -> &MaxEntParams {
        &self.params
    }

    /// Prepares a fit: checks the demonstrations and their table sizes,
    /// standardises the features, sets the constant initial hypothesis.
    pub fn start<'a>(&'a self, view: &'a NavView, data: &NavDataset) -> Result<MaxEntState<'a>, MaxEntError> {
        let shape = view.shape();
        for (i, d) in data.demos.iter().enumerate() {
            check_path(shape, &d.path).map_err(|reason| MaxEntError::BadDemonstration { index: i, reason })?;
        }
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
        let mut demos = Vec::with_capacity(firsts.len());
        for (&i, &count) in firsts.iter().zip(&counts) {
            let path = &data.demos[i].path;
            let (start, goal) = (path[0], path[path.len() - 1]);
            let horizon =
                (path.len() - 1).max((self.params.horizon * f64::from(start.chebyshev(goal))).ceil() as usize);
            let cells_in = Window::of(shape, start, goal, horizon).map_or(0, |w| w.len());
            let entries = (horizon + 1).saturating_mul(cells_in);
            if entries > MAX_TABLE {
                return Err(MaxEntError::TooLarge { index: i, horizon, cells: cells_in, entries, max: MAX_TABLE });
            }
            let cells: Vec<u32> = path.iter().map(|&c| shape.index(c) as u32).collect();
            let visits = visit_weights(shape, &cells);
            demos.push(Demo { first: i, count, start, goal, horizon, cells, visits });
        }
        let mut initial = vec![self.params.initial_cost; shape.len()];
        view.features.mask_costs(&mut initial);
        let initial = Arc::new(CostGrid::new(shape, initial)?);
        let ratios: Vec<f64> = data
            .demos
            .iter()
            .map(|d| {
                let (s, g) = (d.path[0], d.path[d.path.len() - 1]);
                let best = self.params.initial_cost * s.octile(g);
                if best > 0.0 { initial.path_cost(&d.path) / best } else { 1.0 }
            })
            .collect();
        let stats = FeatureStats::of(&view.features);
        let p = stats.bands();
        let mut theta = vec![0.0; p + 1];
        theta[p] = self.params.initial_cost.ln();
        let mut state = MaxEntState {
            params: &self.params,
            view,
            stats,
            demos,
            of_demo,
            adam_m: vec![0.0; p + 1],
            adam_v: vec![0.0; p + 1],
            theta,
            f: Vec::new(),
            cost: Arc::clone(&initial),
            initial,
            iteration: 0,
            encountered: Vec::new(),
            nll_first: None,
            nll_last: None,
            cost_ratio_first: mean(&ratios),
        };
        state.update_cost()?;
        Ok(state)
    }

    /// [`Learner::fit`] with the MaxEnt error type.
    pub fn fit_model(&self, view: &NavView, data: &NavDataset) -> Result<NavModel, MaxEntError> {
        let mut state = self.start(view, data)?;
        if data.demos.is_empty() {
            return state.finish();
        }
        for _ in 0..self.params.iterations {
            state.step()?;
        }
        state.finish()
    }
}

impl Learner<Navigation> for MaxEntCostmap {
    fn name(&self) -> &'static str {
        KIND
    }
    /// Deterministic: MaxEnt IRL draws no random numbers, so `rng` is unused.
    fn fit(
        &self,
        view: &NavView,
        data: &<Navigation as Domain>::Dataset,
        _rng: &mut StreamRng,
    ) -> Result<NavModel, PluginError> {
        Ok(self.fit_model(view, data)?)
    }
}

impl MaxEntState<'_> {
    /// The current cost.
    pub fn cost(&self) -> &Arc<CostGrid> {
        &self.cost
    }

    /// The weights: one per standardised feature band, then the bias.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// Sets the weights (for gradient checks) and recomputes the cost.
    pub fn set_theta(&mut self, theta: &[f64]) -> Result<(), MaxEntError> {
        self.theta.copy_from_slice(theta);
        self.update_cost()
    }

    /// `f = clamp(θ · [z, 1])` and `cost = exp(f)` over the map (nodata
    /// cells walled as everywhere).
    fn update_cost(&mut self) -> Result<(), MaxEntError> {
        let p = self.stats.bands();
        let f0 = self.params.initial_cost.ln();
        let (lo, hi) = (f0 - self.params.max_log_cost, f0 + self.params.max_log_cost);
        // in raw feature space: θ·z + b = Σ (θ_k/σ_k) x_k + (b − Σ θ_k μ_k/σ_k)
        let mut bias = self.theta[p];
        let w: Vec<f64> = (0..p)
            .map(|k| {
                let s = self.stats.std[k];
                if s > 0.0 {
                    bias -= self.theta[k] * self.stats.mean[k] / s;
                    self.theta[k] / s
                } else {
                    0.0
                }
            })
            .collect();
        let feats = &self.view.features;
        let n = self.view.shape().len();
        self.f = (0..n)
            .into_par_iter()
            .with_min_len(1 << 12)
            .map(|i| {
                let x = feats.at(i);
                let mut v = bias;
                for (wk, xk) in w.iter().zip(x) {
                    v += wk * f64::from(*xk);
                }
                v.clamp(lo, hi)
            })
            .collect();
        let mut cost: Vec<f64> = self.f.iter().map(|v| v.exp()).collect();
        feats.mask_costs(&mut cost);
        self.cost = Arc::new(CostGrid::new(self.view.shape(), cost)?);
        Ok(())
    }

    /// The penalised mean negative log-likelihood of the training set and its
    /// gradient by θ, with each distinct demonstration's expected visits
    /// (the soft DP, demonstrations in parallel, summed in order).
    pub fn objective(&self) -> Result<(f64, Vec<f64>, Vec<SoftVisits>), MaxEntError> {
        let shape = self.view.shape();
        let costs = self.cost.as_slice();
        let soft: Vec<Result<SoftVisits, MaxEntError>> = self
            .demos
            .par_iter()
            .with_max_len(1)
            .map(|d| {
                soft_visits(costs, shape, d.start, d.goal, d.horizon).ok_or(MaxEntError::NoWalk { index: d.first })
            })
            .collect();
        let soft: Vec<SoftVisits> = soft.into_iter().collect::<Result<_, _>>()?;
        let total: f64 = self.demos.iter().map(|d| d.count).sum();
        let p = self.stats.bands();
        // net(x) = Σ_e count_e (N_e(x) − E[N_e(x)]), cell contributions in demonstration order
        let mut entries: Vec<(u32, f64)> = Vec::new();
        let mut nll = 0.0;
        for (d, sv) in self.demos.iter().zip(&soft) {
            let demo_cost: f64 = d.visits.iter().map(|&(i, w)| w * costs[i as usize]).sum();
            nll += d.count * (demo_cost + sv.log_partition);
            entries.extend(d.visits.iter().map(|&(i, w)| (i, d.count * w)));
            entries.extend(sv.visits.iter().map(|&(i, w)| (i, -d.count * w)));
        }
        entries.sort_by_key(|&(i, _)| i); // stable: per-cell sums in a fixed order
        let (lo, hi) = {
            let f0 = self.params.initial_cost.ln();
            (f0 - self.params.max_log_cost, f0 + self.params.max_log_cost)
        };
        let mut grad = vec![0.0f64; p + 1];
        let mut z = vec![0.0f64; p];
        let mut k = 0;
        while k < entries.len() {
            let cell = entries[k].0 as usize;
            let mut net = 0.0;
            while k < entries.len() && entries[k].0 as usize == cell {
                net += entries[k].1;
                k += 1;
            }
            let f = self.f[cell];
            // walls and clamped cells do not move with θ
            if net == 0.0 || self.view.features.is_nodata(cell) || f <= lo || f >= hi {
                continue;
            }
            let dc = net * costs[cell];
            self.stats.standardise(self.view.features.at(cell), &mut z);
            for (g, zk) in grad.iter_mut().zip(&z) {
                *g += dc * zk;
            }
            grad[p] += dc;
        }
        let l2 = self.params.l2;
        for g in grad.iter_mut() {
            *g /= total;
        }
        let mut penalty = 0.0;
        for (g, th) in grad.iter_mut().zip(&self.theta).take(p) {
            *g += l2 * th;
            penalty += 0.5 * l2 * th * th;
        }
        Ok((nll / total + penalty, grad, soft))
    }

    /// One Adam step (β = 0.9, 0.999) on the penalised mean NLL.
    pub fn step(&mut self) -> Result<MaxEntReport, MaxEntError> {
        let t = self.iteration + 1;
        let (nll, grad, soft) = self.objective()?;
        for &u in &self.of_demo {
            self.encountered.extend_from_slice(&self.demos[u].cells);
            // cells at least half the distribution visits
            self.encountered.extend(soft[u].visits.iter().filter(|&&(_, w)| w >= 0.5).map(|&(i, _)| i));
        }
        let (b1, b2, eps) = (0.9f64, 0.999f64, 1e-8);
        let moments = self.adam_m.iter_mut().zip(self.adam_v.iter_mut());
        for ((th, (m, v)), g) in self.theta.iter_mut().zip(moments).zip(&grad) {
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            let mh = *m / (1.0 - b1.powi(t as i32));
            let vh = *v / (1.0 - b2.powi(t as i32));
            *th -= self.params.step * mh / (vh.sqrt() + eps);
        }
        self.update_cost()?;
        self.nll_first.get_or_insert(nll);
        self.nll_last = Some(nll);
        self.iteration = t;
        let gradient_norm = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
        Ok(MaxEntReport { iteration: t, nll, gradient_norm })
    }

    /// The fitted model, with diagnostics `training_cost_ratio_first` /
    /// `_last` (as LEARCH's), `training_nll_first` / `_last` (the penalised
    /// mean NLL before the first and the last step) and `iterations`.
    pub fn finish(self) -> Result<NavModel, MaxEntError> {
        let mut diagnostics = Vec::new();
        if !self.of_demo.is_empty() {
            diagnostics.push(("training_cost_ratio_first".to_string(), self.cost_ratio_first));
            if self.params.diagnostics {
                let demos: Vec<Demonstration> = self
                    .of_demo
                    .iter()
                    .map(|&u| {
                        let d = &self.demos[u];
                        let path = d.cells.iter().map(|&i| self.view.shape().cell(i as usize)).collect();
                        Demonstration { query: alfd_nav::PathQuery::new(d.start, d.goal), path }
                    })
                    .collect();
                if let Some(r) = mean_cost_ratio(&*self.view.planner, &self.cost, &demos) {
                    diagnostics.push(("training_cost_ratio_last".to_string(), r));
                }
            }
            if let (Some(a), Some(b)) = (self.nll_first, self.nll_last) {
                diagnostics.push(("training_nll_first".to_string(), a));
                diagnostics.push(("training_nll_last".to_string(), b));
            }
        }
        diagnostics.push(("iterations".to_string(), self.iteration as f64));
        Ok(NavModel { cost: self.cost, initial: self.initial, encountered: Arc::new(self.encountered), diagnostics })
    }
}
