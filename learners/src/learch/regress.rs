//! The regression step of LEARCH: standardised features, weighted ridge
//! regression (normal equations solved by a faer Cholesky factorisation) and
//! small weighted regression trees, plus evaluation of a fitted hypothesis
//! over a whole feature raster.
//!
//! Hypotheses are fitted on standardised features z = (x − μ) / σ but stored
//! in raw feature space (weights divided by σ, tree thresholds mapped back),
//! so evaluating one over the map needs no standardised copy of the raster.

use alfd_nav::grid::FeatureRaster;
use rayon::prelude::*;
use std::sync::Arc;

/// Cells per chunk of the parallel passes over the map. Fixed, so that the
/// grouping of every floating-point sum is the same whatever the thread count.
pub(crate) const MAP_CHUNK: usize = 1 << 14;

/// Points per chunk of the parallel Gram matrix accumulation (fixed, for the
/// same reason).
const GRAM_CHUNK: usize = 1 << 11;

/// Bins per feature of the histogram tree learner.
const TREE_BINS: usize = 64;

/// Points sampled (evenly, in point order) to place the tree's bin edges.
const TREE_EDGE_SAMPLE: usize = 4096;

/// Why a regression failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RegressError {
    /// The normal equations were not positive definite (cannot happen with a
    /// positive ridge and finite data; reported rather than panicking).
    #[error("ridge normal equations are not positive definite (pivot {pivot}); features may be non-finite")]
    NotPositiveDefinite {
        /// The failing pivot.
        pivot: usize,
    },
    /// A plugin regressor (a linfa model) failed to fit.
    #[error("regressor {regressor}: {message}")]
    Plugin {
        /// Its registry kind.
        regressor: String,
        /// What it reported.
        message: String,
    },
}

/// Mean and standard deviation of every band over the whole map.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureStats {
    /// Per-band mean.
    pub mean: Vec<f64>,
    /// Per-band standard deviation (population); 0 for a constant band.
    pub std: Vec<f64>,
}

impl FeatureStats {
    /// Statistics of `features` (two passes, chunked in parallel, reduced in
    /// chunk order: bit-identical whatever the thread count).
    pub fn of(features: &FeatureRaster) -> Self {
        let b = features.bands();
        let n = features.shape().len() as f64;
        let data = features.as_slice();
        let sums = |f: &(dyn Fn(usize, f32) -> f64 + Sync)| -> Vec<f64> {
            let parts: Vec<Vec<f64>> = data
                .par_chunks(MAP_CHUNK * b)
                .map(|chunk| {
                    let mut acc = vec![0.0f64; b];
                    for cell in chunk.chunks_exact(b) {
                        for (k, (a, &x)) in acc.iter_mut().zip(cell).enumerate() {
                            *a += f(k, x);
                        }
                    }
                    acc
                })
                .collect();
            let mut total = vec![0.0f64; b];
            for p in &parts {
                for (t, v) in total.iter_mut().zip(p) {
                    *t += v;
                }
            }
            total
        };
        let mean: Vec<f64> = sums(&|_, x| f64::from(x)).into_iter().map(|s| s / n).collect();
        let var = sums(&|k, x| {
            let d = f64::from(x) - mean[k];
            d * d
        });
        let std = var
            .into_iter()
            .zip(&mean)
            .map(|(v, m)| {
                let s = (v / n).sqrt();
                // a band whose spread is rounding noise carries no information
                if s > 1e-9 * m.abs().max(1.0) { s } else { 0.0 }
            })
            .collect();
        Self { mean, std }
    }

    /// Number of bands.
    pub fn bands(&self) -> usize {
        self.mean.len()
    }

    /// Standardised features of one cell into `out` (0 for constant bands).
    #[inline]
    pub fn standardise(&self, x: &[f32], out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate() {
            let s = self.std[k];
            *o = if s > 0.0 { (f64::from(x[k]) - self.mean[k]) / s } else { 0.0 };
        }
    }
}

/// Weighted regression data: `n` points of `p` standardised features each,
/// a target and a positive weight per point.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Points {
    /// Features per point (standardised), row-major `n × p`.
    pub z: Vec<f64>,
    /// Number of features per point.
    pub p: usize,
    /// Targets (LEARCH: +1 raise the cost, −1 lower it).
    pub y: Vec<f64>,
    /// Weights (> 0).
    pub w: Vec<f64>,
}

impl Points {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.y.len()
    }
    /// True when there is no point.
    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }
    /// Features of point `i`.
    #[inline]
    pub fn row(&self, i: usize) -> &[f64] {
        &self.z[i * self.p..(i + 1) * self.p]
    }
    /// Empties the set, keeping the allocations.
    pub fn clear(&mut self, p: usize) {
        self.z.clear();
        self.y.clear();
        self.w.clear();
        self.p = p;
    }
}

/// A fitted hypothesis of a plugin regressor ([`super::LearchRegressor`]),
/// a function of standardised features. Only `predict` is required: LEARCH
/// evaluates it over the map in fixed chunks of cells, so one call sees up to
/// 16 384 points (a library model's batch prediction pays off).
pub trait Hypothesis: Send + Sync {
    /// The prediction at each of the `out.len()` points `z` (row-major,
    /// `out.len() × p` standardised features) into `out`.
    fn predict(&self, z: &[f64], p: usize, out: &mut [f64]);
}

/// A hypothesis in standardised feature space: `bias + Σ θ_k z_k`, a tree,
/// or a plugin regressor's model.
#[derive(Clone)]
pub enum Fitted {
    /// Linear: the bias, then one weight per feature.
    Linear {
        /// Constant term.
        bias: f64,
        /// Weight per standardised feature.
        theta: Vec<f64>,
    },
    /// A regression tree.
    Tree(Tree),
    /// A plugin regressor's model.
    Model(Arc<dyn Hypothesis>),
}

impl std::fmt::Debug for Fitted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fitted::Linear { bias, theta } => {
                f.debug_struct("Linear").field("bias", bias).field("theta", theta).finish()
            }
            Fitted::Tree(t) => f.debug_tuple("Tree").field(t).finish(),
            Fitted::Model(_) => f.write_str("Model(..)"),
        }
    }
}

/// Plugin models compare equal only to themselves (the same allocation).
impl PartialEq for Fitted {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Fitted::Linear { bias: a, theta: t }, Fitted::Linear { bias: b, theta: u }) => a == b && t == u,
            (Fitted::Tree(a), Fitted::Tree(b)) => a == b,
            (Fitted::Model(a), Fitted::Model(b)) => Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

impl Fitted {
    /// The prediction at standardised features `z`.
    pub fn predict(&self, z: &[f64]) -> f64 {
        match self {
            Fitted::Linear { bias, theta } => bias + theta.iter().zip(z).map(|(t, v)| t * v).sum::<f64>(),
            Fitted::Tree(t) => t.predict(z),
            Fitted::Model(m) => {
                let mut out = [0.0];
                m.predict(z, z.len(), &mut out);
                out[0]
            }
        }
    }

    /// The same function of raw (unstandardised) features.
    pub fn to_raw(&self, stats: &FeatureStats) -> RawHypothesis {
        match self {
            Fitted::Linear { bias, theta } => {
                let mut b = *bias;
                let w = theta
                    .iter()
                    .enumerate()
                    .map(|(k, t)| {
                        let s = stats.std[k];
                        if s > 0.0 {
                            b -= t * stats.mean[k] / s;
                            t / s
                        } else {
                            0.0
                        }
                    })
                    .collect();
                RawHypothesis::Linear { bias: b, w }
            }
            Fitted::Tree(t) => {
                let nodes = t
                    .nodes
                    .iter()
                    .map(|n| match *n {
                        Node::Leaf(v) => Node::Leaf(v),
                        Node::Split { feature, threshold, left, right } => Node::Split {
                            feature,
                            threshold: stats.mean[feature] + stats.std[feature] * threshold,
                            left,
                            right,
                        },
                    })
                    .collect();
                RawHypothesis::Tree(Tree { nodes })
            }
            Fitted::Model(m) => RawHypothesis::Model { model: Arc::clone(m), stats: stats.clone() },
        }
    }
}

/// A hypothesis over raw feature vectors, evaluated on the whole map.
#[derive(Clone)]
pub enum RawHypothesis {
    /// `bias + Σ w_k x_k`.
    Linear {
        /// Constant term.
        bias: f64,
        /// Weight per raw band.
        w: Vec<f64>,
    },
    /// A tree with thresholds on raw band values.
    Tree(Tree),
    /// A plugin model of standardised features, with the statistics that
    /// standardise raw ones.
    Model {
        /// The model.
        model: Arc<dyn Hypothesis>,
        /// The feature statistics it was fitted under.
        stats: FeatureStats,
    },
}

impl std::fmt::Debug for RawHypothesis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RawHypothesis::Linear { bias, w } => f.debug_struct("Linear").field("bias", bias).field("w", w).finish(),
            RawHypothesis::Tree(t) => f.debug_tuple("Tree").field(t).finish(),
            RawHypothesis::Model { stats, .. } => f.debug_struct("Model").field("stats", stats).finish_non_exhaustive(),
        }
    }
}

impl RawHypothesis {
    /// The value at raw features `x`.
    #[inline]
    pub fn eval(&self, x: &[f32]) -> f64 {
        match self {
            RawHypothesis::Linear { bias, w } => bias + dot(w, x),
            RawHypothesis::Tree(t) => t.predict_raw(x),
            RawHypothesis::Model { model, stats } => {
                let mut z = vec![0.0; x.len()];
                stats.standardise(x, &mut z);
                let mut out = [0.0];
                model.predict(&z, x.len(), &mut out);
                out[0]
            }
        }
    }

    /// `f[i] = clamp(f[i] + eta · h(x_i), lo, hi)` and `cost[i] = exp(f[i])`
    /// for every cell, in parallel over fixed chunks (each cell is computed
    /// independently, so the result does not depend on the thread count).
    pub fn step_map(&self, features: &FeatureRaster, eta: f64, (lo, hi): (f64, f64), f: &mut [f64], cost: &mut [f64]) {
        let b = features.bands();
        let chunks = features
            .as_slice()
            .par_chunks(MAP_CHUNK * b)
            .zip(f.par_chunks_mut(MAP_CHUNK))
            .zip(cost.par_chunks_mut(MAP_CHUNK));
        if let RawHypothesis::Model { model, stats } = self {
            // one batch prediction per chunk of cells
            chunks.for_each(|((x, f), c)| {
                let mut z = vec![0.0f64; x.len()];
                for (x, z) in x.chunks_exact(b).zip(z.chunks_exact_mut(b)) {
                    stats.standardise(x, z);
                }
                let mut h = vec![0.0f64; f.len()];
                model.predict(&z, b, &mut h);
                for ((f, c), h) in f.iter_mut().zip(c.iter_mut()).zip(&h) {
                    *f = (*f + eta * h).clamp(lo, hi);
                    *c = f.exp();
                }
            });
            return;
        }
        chunks.for_each(|((x, f), c)| {
            for ((x, f), c) in x.chunks_exact(b).zip(f.iter_mut()).zip(c.iter_mut()) {
                *f = (*f + eta * self.eval(x)).clamp(lo, hi);
                *c = f.exp();
            }
        });
    }
}

/// `Σ w_k x_k` with four independent accumulators (breaks the add latency
/// chain; the grouping is fixed, so results are reproducible).
#[inline]
fn dot(w: &[f64], x: &[f32]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (wc, wr) = w.split_at(w.len() - w.len() % 4);
    let (xc, xr) = x.split_at(wc.len());
    for (w4, x4) in wc.chunks_exact(4).zip(xc.chunks_exact(4)) {
        for j in 0..4 {
            acc[j] += w4[j] * f64::from(x4[j]);
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (wv, xv) in wr.iter().zip(xr) {
        s += wv * f64::from(*xv);
    }
    s
}

/// Weighted ridge regression with an unpenalised bias: minimises
/// `Σ_i w_i (bias + θ·z_i − y_i)² + ridge · |θ|²` through the normal
/// equations `(Φᵀ W Φ + ridge·I') β = Φᵀ W y`, Φ = [z, 1], I' the identity
/// without the bias entry, solved by a sequential faer LLT factorisation.
///
/// The Gram matrix is accumulated in fixed chunks of points in parallel and
/// the chunks are summed in order, so the result is bit-identical whatever
/// the thread count. With `ridge > 0` and a positive total weight the system
/// is positive definite.
pub fn fit_ridge(points: &Points, ridge: f64) -> Result<Fitted, RegressError> {
    let p = points.p;
    let d = p + 1; // features, then the bias
    let (gram, rhs) = normal_equations(points);
    let mut a = faer::Mat::<f64>::from_fn(d, d, |i, j| gram[i * d + j] + if i == j && i < p { ridge } else { 0.0 });
    let mut b = faer::Mat::<f64>::from_fn(d, 1, |i, _| rhs[i]);
    solve_spd(&mut a, &mut b)?;
    Ok(Fitted::Linear { bias: b[(p, 0)], theta: (0..p).map(|k| b[(k, 0)]).collect() })
}

/// `(Φᵀ W Φ, Φᵀ W y)` with Φ = [z, 1], row-major `(p+1) × (p+1)` and `p+1`.
pub(crate) fn normal_equations(points: &Points) -> (Vec<f64>, Vec<f64>) {
    let p = points.p;
    let d = p + 1;
    let n = points.len();
    let parts: Vec<(Vec<f64>, Vec<f64>)> = (0..n.div_ceil(GRAM_CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut g = vec![0.0f64; d * d];
            let mut r = vec![0.0f64; d];
            let mut phi = vec![1.0f64; d];
            for i in c * GRAM_CHUNK..((c + 1) * GRAM_CHUNK).min(n) {
                phi[..p].copy_from_slice(points.row(i));
                let (w, wy) = (points.w[i], points.w[i] * points.y[i]);
                for j in 0..d {
                    let wj = w * phi[j];
                    r[j] += wy * phi[j];
                    // upper triangle only; mirrored below
                    for (gjk, pk) in g[j * d + j..(j + 1) * d].iter_mut().zip(&phi[j..]) {
                        *gjk += wj * pk;
                    }
                }
            }
            (g, r)
        })
        .collect();
    let mut gram = vec![0.0f64; d * d];
    let mut rhs = vec![0.0f64; d];
    for (g, r) in &parts {
        for (a, b) in gram.iter_mut().zip(g) {
            *a += b;
        }
        for (a, b) in rhs.iter_mut().zip(r) {
            *a += b;
        }
    }
    for j in 0..d {
        for k in 0..j {
            gram[j * d + k] = gram[k * d + j];
        }
    }
    (gram, rhs)
}

/// Solves `a x = b` in place (`b` becomes `x`) for a symmetric positive
/// definite `a`, with faer's Cholesky factorisation run sequentially (the
/// system is ~31×31; a fixed sequential order keeps results reproducible).
fn solve_spd(a: &mut faer::Mat<f64>, b: &mut faer::Mat<f64>) -> Result<(), RegressError> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::llt;
    let n = a.nrows();
    let par = faer::Par::Seq;
    let scratch = llt::factor::cholesky_in_place_scratch::<f64>(n, par, Default::default())
        .or(llt::solve::solve_in_place_scratch::<f64>(n, 1, par));
    let mut mem = MemBuffer::new(scratch);
    let stack = MemStack::new(&mut mem);
    llt::factor::cholesky_in_place(a.as_mut(), Default::default(), par, stack, Default::default()).map_err(
        |llt::factor::LltError::NonPositivePivot { index }| RegressError::NotPositiveDefinite { pivot: index },
    )?;
    llt::solve::solve_in_place(a.as_ref(), b.as_mut(), par, stack);
    Ok(())
}

/// One node of a regression tree.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Node {
    /// Go to `left` when `x[feature] <= threshold`, else to `right`.
    Split {
        /// Feature index.
        feature: usize,
        /// Threshold (standardised or raw, depending on the owner).
        threshold: f64,
        /// Index of the left child.
        left: usize,
        /// Index of the right child.
        right: usize,
    },
    /// A prediction.
    Leaf(f64),
}

/// A binary regression tree; node 0 is the root.
#[derive(Debug, Clone, PartialEq)]
pub struct Tree {
    /// The nodes; children come after their parent.
    pub nodes: Vec<Node>,
}

impl Tree {
    /// The prediction at standardised features `z`.
    pub fn predict(&self, z: &[f64]) -> f64 {
        let mut i = 0;
        loop {
            match self.nodes[i] {
                Node::Leaf(v) => return v,
                Node::Split { feature, threshold, left, right } => {
                    i = if z[feature] <= threshold { left } else { right };
                }
            }
        }
    }

    /// The prediction at raw features `x` (thresholds in raw units).
    #[inline]
    pub fn predict_raw(&self, x: &[f32]) -> f64 {
        let mut i = 0;
        loop {
            match self.nodes[i] {
                Node::Leaf(v) => return v,
                Node::Split { feature, threshold, left, right } => {
                    i = if f64::from(x[feature]) <= threshold { left } else { right };
                }
            }
        }
    }
}

/// Fits a weighted least-squares regression tree of at most `depth` levels
/// with histogram splits: each feature is cut into up to 64 bins at
/// quantiles of (an even sample of) the points; a node takes the split of
/// largest weighted squared-error reduction whose two sides each hold at
/// least `min_leaf` of the total weight; leaves predict the weighted mean
/// target. Ties go to the lower feature, then the lower bin, so the tree is
/// deterministic.
pub fn fit_tree(points: &Points, depth: usize, min_leaf: f64) -> Tree {
    let (n, p) = (points.len(), points.p);
    let total_w: f64 = points.w.iter().sum();
    let min_w = min_leaf * total_w;
    // bin edges per feature from an even sample of the points
    let step = n.div_ceil(TREE_EDGE_SAMPLE).max(1);
    let edges: Vec<Vec<f64>> = (0..p)
        .into_par_iter()
        .map(|k| {
            let mut v: Vec<f64> = (0..n).step_by(step).map(|i| points.row(i)[k]).collect();
            v.sort_by(f64::total_cmp);
            // edges midway between distinct neighbouring sample values at the
            // quantiles, so no sampled value sits exactly on an edge (where
            // the raw-space threshold could round to the other side)
            let mut e: Vec<f64> = (1..TREE_BINS)
                .filter_map(|q| {
                    // the first change of value at or after the quantile
                    let a = v[(q * v.len() / TREE_BINS).max(1) - 1];
                    let k = v.partition_point(|&x| x <= a);
                    (k < v.len()).then(|| 0.5 * (a + v[k]))
                })
                .collect();
            e.dedup();
            e
        })
        .collect();
    // bin code of every point and feature: number of edges below the value
    let codes: Vec<u8> = (0..n)
        .into_par_iter()
        .flat_map_iter(|i| {
            let z = points.row(i);
            let edges = &edges;
            (0..p).map(move |k| edges[k].partition_point(|&e| e < z[k]) as u8)
        })
        .collect();

    let mut nodes = Vec::new();
    let idx: Vec<u32> = (0..n as u32).collect();
    grow(points, &codes, &edges, idx, depth, min_w, &mut nodes);
    Tree { nodes }
}

/// Adds the subtree of the points `idx` to `nodes`; returns its root index.
fn grow(
    points: &Points,
    codes: &[u8],
    edges: &[Vec<f64>],
    idx: Vec<u32>,
    depth: usize,
    min_w: f64,
    nodes: &mut Vec<Node>,
) -> usize {
    let p = points.p;
    let (mut sw, mut swy) = (0.0f64, 0.0f64);
    for &i in &idx {
        sw += points.w[i as usize];
        swy += points.w[i as usize] * points.y[i as usize];
    }
    let here = nodes.len();
    nodes.push(Node::Leaf(if sw > 0.0 { swy / sw } else { 0.0 }));
    if depth == 0 || idx.len() < 2 || sw < 2.0 * min_w {
        return here;
    }
    let base = if sw > 0.0 { swy * swy / sw } else { 0.0 };
    // best split per feature: (gain, bin); features are independent
    let best: Vec<Option<(f64, usize)>> = (0..p)
        .into_par_iter()
        .map(|k| {
            let nb = edges[k].len() + 1;
            if nb < 2 {
                return None;
            }
            let mut hw = [0.0f64; TREE_BINS];
            let mut hwy = [0.0f64; TREE_BINS];
            for &i in &idx {
                let c = codes[i as usize * p + k] as usize;
                hw[c] += points.w[i as usize];
                hwy[c] += points.w[i as usize] * points.y[i as usize];
            }
            let (mut lw, mut lwy) = (0.0, 0.0);
            let mut best: Option<(f64, usize)> = None;
            for b in 0..nb - 1 {
                lw += hw[b];
                lwy += hwy[b];
                let (rw, rwy) = (sw - lw, swy - lwy);
                if lw < min_w || rw < min_w || lw <= 0.0 || rw <= 0.0 {
                    continue;
                }
                let gain = lwy * lwy / lw + rwy * rwy / rw - base;
                if gain > 1e-12 * sw && best.is_none_or(|(g, _)| gain > g) {
                    best = Some((gain, b));
                }
            }
            best
        })
        .collect();
    let mut choice: Option<(f64, usize, usize)> = None;
    for (k, b) in best.iter().enumerate() {
        if let Some((g, bin)) = *b
            && choice.is_none_or(|(cg, _, _)| g > cg)
        {
            choice = Some((g, k, bin));
        }
    }
    let Some((_, feature, bin)) = choice else {
        return here;
    };
    let (li, ri): (Vec<u32>, Vec<u32>) =
        idx.into_iter().partition(|&i| codes[i as usize * p + feature] as usize <= bin);
    let left = grow(points, codes, edges, li, depth - 1, min_w, nodes);
    let right = grow(points, codes, edges, ri, depth - 1, min_w, nodes);
    nodes[here] = Node::Split { feature, threshold: edges[feature][bin], left, right };
    here
}

/// Weighted squared error `Σ w (h(z) − y)²` of a hypothesis on the points.
pub fn weighted_sse(points: &Points, h: &Fitted) -> f64 {
    (0..points.len()).map(|i| points.w[i] * (h.predict(points.row(i)) - points.y[i]).powi(2)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_nav::grid::Shape;
    use rand::{Rng, SeedableRng};

    fn random_points(n: usize, p: usize, seed: u64) -> Points {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut pts = Points { p, ..Default::default() };
        for _ in 0..n {
            let z: Vec<f64> = (0..p).map(|_| rng.gen_range(-2.0..2.0)).collect();
            // a signal in the first two features, plus noise
            let y = if z[0] + 0.5 * z[1] + rng.gen_range(-0.5..0.5) > 0.0 { 1.0 } else { -1.0 };
            pts.z.extend_from_slice(&z);
            pts.y.push(y);
            pts.w.push(rng.gen_range(0.1..2.0));
        }
        pts
    }

    /// Naive Gaussian elimination with partial pivoting: the reference.
    #[expect(clippy::needless_range_loop, reason = "textbook index form of the reference solver")]
    fn gauss_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
        let n = b.len();
        for c in 0..n {
            let piv = (c..n).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs())).unwrap();
            a.swap(c, piv);
            b.swap(c, piv);
            for r in c + 1..n {
                let f = a[r][c] / a[c][c];
                for k in c..n {
                    a[r][k] -= f * a[c][k];
                }
                b[r] -= f * b[c];
            }
        }
        let mut x = vec![0.0; n];
        for r in (0..n).rev() {
            let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
            x[r] = (b[r] - s) / a[r][r];
        }
        x
    }

    #[test]
    fn ridge_matches_hand_solved_system() {
        // one feature z = (-1, 0, 1), y = (0, 1, 3), unit weights, ridge 1:
        // normal equations [[2 + 1, 0], [0, 3]] [θ, b] = [3, 4] → θ = 1, b = 4/3
        let pts = Points { z: vec![-1.0, 0.0, 1.0], p: 1, y: vec![0.0, 1.0, 3.0], w: vec![1.0; 3] };
        match fit_ridge(&pts, 1.0).unwrap() {
            Fitted::Linear { bias, theta } => {
                assert!((theta[0] - 1.0).abs() < 1e-12, "{theta:?}");
                assert!((bias - 4.0 / 3.0).abs() < 1e-12, "{bias}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn ridge_matches_gaussian_elimination() {
        let (p, ridge) = (6, 0.3);
        let pts = random_points(500, p, 1);
        // build the normal equations directly, point by point
        let d = p + 1;
        let mut a = vec![vec![0.0; d]; d];
        let mut b = vec![0.0; d];
        for i in 0..pts.len() {
            let mut phi = pts.row(i).to_vec();
            phi.push(1.0);
            for j in 0..d {
                b[j] += pts.w[i] * pts.y[i] * phi[j];
                for k in 0..d {
                    a[j][k] += pts.w[i] * phi[j] * phi[k];
                }
            }
        }
        for (j, row) in a.iter_mut().enumerate().take(p) {
            row[j] += ridge;
        }
        let want = gauss_solve(a, b);
        let Fitted::Linear { bias, theta } = fit_ridge(&pts, ridge).unwrap() else { panic!() };
        for k in 0..p {
            assert!((theta[k] - want[k]).abs() < 1e-10, "θ{k}: {} vs {}", theta[k], want[k]);
        }
        assert!((bias - want[p]).abs() < 1e-10);
        // and the fit minimises the objective: nudging any coefficient raises it
        let obj = |bias: f64, th: &[f64]| {
            weighted_sse(&pts, &Fitted::Linear { bias, theta: th.to_vec() })
                + ridge * th.iter().map(|t| t * t).sum::<f64>()
        };
        let best = obj(bias, &theta);
        for k in 0..p {
            let mut t = theta.clone();
            t[k] += 1e-3;
            assert!(obj(bias, &t) > best);
        }
        assert!(obj(bias + 1e-3, &theta) > best);
    }

    #[test]
    fn ridge_is_thread_count_independent() {
        let pts = random_points(9000, 5, 2);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| fit_ridge(&pts, 1e-3));
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(|| fit_ridge(&pts, 1e-3));
        assert_eq!(one.unwrap(), two.unwrap());
    }

    #[test]
    fn tree_reduces_weighted_error_vs_constant() {
        let pts = random_points(3000, 4, 3);
        let sw: f64 = pts.w.iter().sum();
        let mean = pts.w.iter().zip(&pts.y).map(|(w, y)| w * y).sum::<f64>() / sw;
        let constant = weighted_sse(&pts, &Fitted::Linear { bias: mean, theta: vec![0.0; 4] });
        let tree = Fitted::Tree(fit_tree(&pts, 3, 0.01));
        let err = weighted_sse(&pts, &tree);
        assert!(err < 0.6 * constant, "tree {err} vs constant {constant}");
        // deeper trees never fit worse on the training points
        let shallow = weighted_sse(&pts, &Fitted::Tree(fit_tree(&pts, 1, 0.01)));
        assert!(err <= shallow + 1e-9);
        assert!(shallow < constant);
    }

    #[test]
    fn tree_splits_features_with_few_distinct_values() {
        // one binary feature (90% zeros) that decides the target
        let mut pts = Points { p: 2, ..Default::default() };
        for i in 0..1000 {
            let on = i % 10 == 0;
            pts.z.extend_from_slice(&[if on { 3.0 } else { -0.3 }, (i % 7) as f64]);
            pts.y.push(if on { 1.0 } else { -1.0 });
            pts.w.push(1.0);
        }
        let t = Fitted::Tree(fit_tree(&pts, 2, 0.01));
        assert!(weighted_sse(&pts, &t) < 1e-9);
    }

    #[test]
    fn tree_depth_and_leaf_weight_are_respected() {
        let pts = random_points(2000, 3, 4);
        let t = fit_tree(&pts, 2, 0.2);
        fn depth(t: &Tree, i: usize) -> usize {
            match t.nodes[i] {
                Node::Leaf(_) => 0,
                Node::Split { left, right, .. } => 1 + depth(t, left).max(depth(t, right)),
            }
        }
        assert!(depth(&t, 0) <= 2);
        assert!(t.nodes.len() > 1);
        // every leaf holds at least 20% of the weight
        let sw: f64 = pts.w.iter().sum();
        let mut leaf_w = std::collections::BTreeMap::new();
        for i in 0..pts.len() {
            let mut n = 0;
            while let Node::Split { feature, threshold, left, right } = t.nodes[n] {
                n = if pts.row(i)[feature] <= threshold { left } else { right };
            }
            *leaf_w.entry(n).or_insert(0.0) += pts.w[i];
        }
        assert!(leaf_w.values().all(|&w| w >= 0.2 * sw - 1e-9), "{leaf_w:?}");
    }

    #[test]
    fn raw_hypothesis_equals_standardised() {
        let shape = Shape::new(5, 7);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let bands = vec![
            ("a".to_string(), (0..35).map(|_| rng.gen_range(100.0f32..200.0)).collect::<Vec<_>>()),
            ("b".to_string(), (0..35).map(|_| rng.gen_range(-1.0f32..1.0)).collect()),
            ("c".to_string(), vec![3.0f32; 35]),
        ];
        let f = FeatureRaster::from_bands(shape, bands).unwrap();
        let stats = FeatureStats::of(&f);
        assert_eq!(stats.std[2], 0.0);
        let lin = Fitted::Linear { bias: 0.3, theta: vec![0.7, -1.2, 5.0] };
        let mut pts = Points { p: 3, ..Default::default() };
        let mut z = [0.0; 3];
        for i in 0..35 {
            stats.standardise(f.at(i), &mut z);
            pts.z.extend_from_slice(&z);
            pts.y.push(if f.at(i)[1] > 0.0 { 1.0 } else { -1.0 });
            pts.w.push(1.0);
        }
        let tree = Fitted::Tree(fit_tree(&pts, 2, 0.05));
        for h in [lin, tree] {
            let raw = h.to_raw(&stats);
            for i in 0..35 {
                let a = h.predict(pts.row(i));
                let b = raw.eval(f.at(i));
                assert!((a - b).abs() < 1e-9, "{a} vs {b}");
            }
        }
    }

    #[test]
    fn feature_stats_are_mean_and_std() {
        let f = FeatureRaster::from_bands(Shape::new(1, 4), vec![("a".into(), vec![1.0, 2.0, 3.0, 6.0])]).unwrap();
        let s = FeatureStats::of(&f);
        assert!((s.mean[0] - 3.0).abs() < 1e-12);
        assert!((s.std[0] - (14.0f64 / 4.0).sqrt()).abs() < 1e-12);
    }
}
