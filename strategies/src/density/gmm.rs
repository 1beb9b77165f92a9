//! `gmm`: a diagonal-covariance Gaussian mixture in the PCA space, seeded
//! from K-means, fitted by a few EM iterations; novelty = −log-likelihood.

use super::error::DensityError;
use super::kmeans::{self, CHUNK, LloydReport, SoaPoints};
use super::pca::Pca;
use super::prep::{self, PcaPrepParams, ROWS};
use alfd_framework::prelude::*;
use rayon::prelude::*;

/// Registry name of [`GmmDensity`].
pub const KIND: &str = "gmm";

alfd_framework::params! {
    /// Parameters of [`GmmDensity`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct GmmParams {
        #[flatten]
        /// the fit subsample and the PCA (keys `dims`, `whiten`, `fit_sample`)
        pub pca: PcaPrepParams = PcaPrepParams::default(),
        /// mixture components (K-means centres seed their means), at least 1
        /// (needs that many distinct fit vectors)
        #[max = 10_000]
        pub components: usize = 16,
        /// Lloyd iterations of the K-means that seeds the means (0 = the k-means++ seeds as they are)
        #[max = 10_000]
        pub kmeans_iter: usize = 20,
        /// EM iterations after the seeding, at least 1
        #[max = 10_000]
        pub em_iter: usize = 10,
        /// variance floor of every component and coordinate, relative to the mean
        /// per-coordinate variance of the reduced fit data; > 0
        pub reg_covar: f64 = 1e-6,
    }
}

impl Params for GmmParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("dims", self.pca.dims, 1)?;
        check::at_least("components", self.components, 1)?;
        check::at_least("em_iter", self.em_iter, 1)?;
        check::positive("reg_covar", self.reg_covar)?;
        self.pca.validate_for("components", self.components)
    }
}

/// The mixture in the reduced space.
#[derive(Debug, Clone, PartialEq)]
struct Mixture {
    dims: usize,
    /// `ln π_k + Σ_e −½ ln(2π σ²_ke)` per component.
    log_norm: Vec<f64>,
    weights: Vec<f64>,
    means: Vec<f64>,
    variances: Vec<f64>,
    inv_var: Vec<f64>,
}

impl Mixture {
    fn new(dims: usize, weights: Vec<f64>, means: Vec<f64>, variances: Vec<f64>) -> Self {
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        let log_norm = weights
            .iter()
            .zip(variances.chunks_exact(dims))
            .map(|(&w, v)| w.ln() - 0.5 * v.iter().map(|s| ln2pi + s.ln()).sum::<f64>())
            .collect();
        let inv_var = variances.iter().map(|v| 1.0 / v).collect();
        Self { dims, log_norm, weights, means, variances, inv_var }
    }

    /// Per-component log joint density `ln π_k + ln N(y; μ_k, σ²_k)` into `lp`;
    /// returns the log-likelihood `ln Σ_k exp(lp_k)`.
    #[inline]
    fn log_joint(&self, y: &[f64], lp: &mut [f64]) -> f64 {
        let d = self.dims;
        let mut best = f64::NEG_INFINITY;
        for (k, l) in lp.iter_mut().enumerate() {
            let m = &self.means[k * d..(k + 1) * d];
            let iv = &self.inv_var[k * d..(k + 1) * d];
            let mut q = 0.0;
            for ((&a, &b), &w) in y.iter().zip(m).zip(iv) {
                q += (a - b) * (a - b) * w;
            }
            *l = self.log_norm[k] - 0.5 * q;
            best = best.max(*l);
        }
        if best == f64::NEG_INFINITY {
            return best;
        }
        best + lp.iter().map(|&l| (l - best).exp()).sum::<f64>().ln()
    }

    fn log_likelihood(&self, y: &[f64], lp: &mut [f64]) -> f64 {
        self.log_joint(y, lp)
    }
}

/// Per-chunk accumulators of one EM step.
#[derive(Debug, Clone)]
struct Moments {
    n: Vec<f64>,
    s1: Vec<f64>,
    s2: Vec<f64>,
    ll: f64,
}

impl Moments {
    fn zeros(k: usize, d: usize) -> Self {
        Self { n: vec![0.0; k], s1: vec![0.0; k * d], s2: vec![0.0; k * d], ll: 0.0 }
    }
    fn add(&mut self, o: &Moments) {
        self.n.iter_mut().zip(&o.n).for_each(|(a, b)| *a += b);
        self.s1.iter_mut().zip(&o.s1).for_each(|(a, b)| *a += b);
        self.s2.iter_mut().zip(&o.s2).for_each(|(a, b)| *a += b);
        self.ll += o.ll;
    }
    /// M-step: weights, means, and variances floored at `floor` (the
    /// constrained maximiser, so EM's log-likelihood still never decreases).
    /// A component without responsibility keeps its mean and variance, weight 0.
    fn mixture(&self, prev: Option<&Mixture>, d: usize, n_points: usize, floor: f64) -> Mixture {
        let k = self.n.len();
        let mut weights = vec![0.0; k];
        let mut means = vec![0.0; k * d];
        let mut vars = vec![floor; k * d];
        for q in 0..k {
            let nq = self.n[q];
            if nq > 1e-12 * n_points as f64 || prev.is_none() {
                let nq = nq.max(f64::MIN_POSITIVE);
                weights[q] = self.n[q] / n_points as f64;
                for e in 0..d {
                    let m = self.s1[q * d + e] / nq;
                    means[q * d + e] = m;
                    vars[q * d + e] = (self.s2[q * d + e] / nq - m * m).max(floor);
                }
            } else if let Some(p) = prev {
                means[q * d..(q + 1) * d].copy_from_slice(&p.means[q * d..(q + 1) * d]);
                vars[q * d..(q + 1) * d].copy_from_slice(&p.variances[q * d..(q + 1) * d]);
            }
        }
        Mixture::new(d, weights, means, vars)
    }
}

/// What a fit did.
#[derive(Debug, Clone, PartialEq)]
pub struct GmmReport {
    /// Vectors given to `fit`.
    pub samples: usize,
    /// Vectors the model was fitted on (after subsampling).
    pub fit_rows: usize,
    /// The seeding K-means run.
    pub kmeans: LloydReport,
    /// Mean log-likelihood of the fit vectors before each EM iteration's
    /// M-step and, last, under the final mixture (never decreases).
    pub log_likelihood: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
struct Fitted {
    pca: Pca,
    mixture: Mixture,
    baseline: f64,
    report: GmmReport,
}

/// Gaussian-mixture novelty in PCA space:
/// `novelty(x) = max(0, −ln p(P(x)) − b)`, where `p` is the mixture density and
/// `b` the smallest `−ln p` over the fit vectors, so scores are ≥ 0 (as the
/// proportional query selection needs) and 0 at the densest fit vector.
#[derive(Debug, Clone)]
pub struct GmmDensity {
    params: GmmParams,
    fitted: Option<Fitted>,
}

impl GmmDensity {
    /// An unfitted model; the params are validated first.
    pub fn new(params: GmmParams) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self { params, fitted: None })
    }

    /// The parameters.
    pub fn params(&self) -> &GmmParams {
        &self.params
    }

    /// Fits on `samples`: the checks and PCA of `pca-kmeans`, k-means++ and
    /// `kmeans_iter` Lloyd iterations, a hard-assignment M-step, then `em_iter`
    /// EM iterations (per-chunk `f64` moments added in chunk order).
    pub fn try_fit(&mut self, samples: Samples<'_>, rng: &mut StreamRng) -> Result<(), DensityError> {
        let p = &self.params;
        self.fitted = None;
        let reduced = prep::reduce(samples, &p.pca, "components", p.components, rng)?;
        let points = &reduced.points;
        let (k, d, n) = (p.components, p.pca.dims, points.len());
        let scale = points.mean_variance();
        let floor = (p.reg_covar * scale).max(f64::MIN_POSITIVE);
        let mut centres = kmeans::kmeans_plus_plus(points, k, rng);
        let km = kmeans::lloyd(points, &mut centres, p.kmeans_iter, 1e-4 * scale);
        let labels = kmeans::assign(points, &centres);
        let mut mixture = hard_moments(points, &labels, k).mixture(None, d, n, floor);
        let mut ll = Vec::with_capacity(p.em_iter + 1);
        for _ in 0..p.em_iter {
            let m = em_moments(points, &mixture);
            ll.push(m.ll / n as f64);
            mixture = m.mixture(Some(&mixture), d, n, floor);
        }
        let (total, best) = fit_log_likelihood(points, &mixture);
        ll.push(total / n as f64);
        let report = GmmReport { samples: samples.len(), fit_rows: n, kmeans: km, log_likelihood: ll };
        self.fitted = Some(Fitted { pca: reduced.pca, mixture, baseline: -best, report });
        Ok(())
    }

    /// True after a successful fit.
    pub fn is_fitted(&self) -> bool {
        self.fitted.is_some()
    }
    /// The fitted PCA.
    pub fn pca(&self) -> Option<&Pca> {
        self.fitted.as_ref().map(|f| &f.pca)
    }
    /// Mixture weights (sum 1; empty before fitting).
    pub fn weights(&self) -> &[f64] {
        self.fitted.as_ref().map_or(&[], |f| &f.mixture.weights)
    }
    /// Component means in the reduced space, `components × dims` row-major.
    pub fn means(&self) -> &[f64] {
        self.fitted.as_ref().map_or(&[], |f| &f.mixture.means)
    }
    /// Diagonal variances, `components × dims` row-major.
    pub fn variances(&self) -> &[f64] {
        self.fitted.as_ref().map_or(&[], |f| &f.mixture.variances)
    }
    /// The offset `b` subtracted from `−ln p` (see the type docs).
    pub fn baseline(&self) -> Option<f64> {
        self.fitted.as_ref().map(|f| f.baseline)
    }
    /// What the last fit did.
    pub fn report(&self) -> Option<&GmmReport> {
        self.fitted.as_ref().map(|f| &f.report)
    }
    /// Log density `ln p(P(x))` of the mixture at the projection of `x`.
    pub fn log_density(&self, x: &[f32]) -> Option<f64> {
        let f = self.fitted.as_ref()?;
        if x.len() != f.pca.dim() {
            return None;
        }
        let y: Vec<f64> = f.pca.project(x).iter().map(|&v| f64::from(v)).collect();
        let mut lp = vec![0.0; self.params.components];
        Some(f.mixture.log_likelihood(&y, &mut lp))
    }

    /// Like [`DensityModel::score_many`], but checks the input: fitted, same
    /// dimension, `out` as long as `samples`, every value finite.
    pub fn try_score_many(&self, samples: Samples<'_>, out: &mut [f64]) -> Result<(), DensityError> {
        prep::check_score_input(self.pca(), samples, out)?;
        self.score_many(samples, out);
        Ok(())
    }
}

/// One-hot moments of a hard assignment.
fn hard_moments(points: &SoaPoints, labels: &[u32], k: usize) -> Moments {
    let d = points.dims();
    let parts: Vec<Moments> = labels
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, lab)| {
            let mut m = Moments::zeros(k, d);
            for (i, &q) in lab.iter().enumerate() {
                let q = q as usize;
                m.n[q] += 1.0;
                for e in 0..d {
                    let v = f64::from(points.get(c * CHUNK + i, e));
                    m.s1[q * d + e] += v;
                    m.s2[q * d + e] += v * v;
                }
            }
            m
        })
        .collect();
    let mut total = Moments::zeros(k, d);
    parts.iter().for_each(|m| total.add(m));
    total
}

/// E-step responsibilities accumulated into moments, plus the total log-likelihood.
fn em_moments(points: &SoaPoints, mix: &Mixture) -> Moments {
    let d = points.dims();
    let k = mix.weights.len();
    let n = points.len();
    let parts: Vec<Moments> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut m = Moments::zeros(k, d);
            let mut lp = vec![0.0; k];
            let mut y = vec![0.0; d];
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                for (e, v) in y.iter_mut().enumerate() {
                    *v = f64::from(points.get(i, e));
                }
                let ll = mix.log_joint(&y, &mut lp);
                m.ll += ll;
                for (q, &l) in lp.iter().enumerate() {
                    let r = (l - ll).exp();
                    m.n[q] += r;
                    for (e, &v) in y.iter().enumerate() {
                        m.s1[q * d + e] += r * v;
                        m.s2[q * d + e] += r * v * v;
                    }
                }
            }
            m
        })
        .collect();
    let mut total = Moments::zeros(k, d);
    parts.iter().for_each(|m| total.add(m));
    total
}

/// Total and largest log-likelihood of the fit points.
fn fit_log_likelihood(points: &SoaPoints, mix: &Mixture) -> (f64, f64) {
    let d = points.dims();
    let n = points.len();
    let parts: Vec<(f64, f64)> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut lp = vec![0.0; mix.weights.len()];
            let mut y = vec![0.0; d];
            let (mut s, mut best) = (0.0, f64::NEG_INFINITY);
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                for (e, v) in y.iter_mut().enumerate() {
                    *v = f64::from(points.get(i, e));
                }
                let ll = mix.log_likelihood(&y, &mut lp);
                s += ll;
                best = best.max(ll);
            }
            (s, best)
        })
        .collect();
    parts.iter().fold((0.0, f64::NEG_INFINITY), |(s, b), &(a, c)| (s + a, b.max(c)))
}

impl DensityModel for GmmDensity {
    fn name(&self) -> &'static str {
        KIND
    }

    fn fit(&mut self, samples: Samples<'_>, rng: &mut StreamRng) -> Result<(), PluginError> {
        self.try_fit(samples, rng).map_err(|e| e.into_plugin(KIND))
    }

    /// The PCA scores of `x` (whitened when `whiten` is set): the space the
    /// component means live in. `None` if unfitted or `x` has the wrong length.
    fn project(&self, x: &[f32]) -> Option<Vec<f64>> {
        let pca = self.pca().filter(|p| p.dim() == x.len())?;
        Some(pca.project(x).into_iter().map(f64::from).collect())
    }

    /// The component means in the reduced space (empty before fitting).
    fn centres(&self) -> Vec<Vec<f64>> {
        self.means().chunks_exact(self.params.pca.dims).map(<[f64]>::to_vec).collect()
    }

    /// Novelty of `x`; NaN if unfitted, wrong length or non-finite input.
    fn score(&self, x: &[f32]) -> f64 {
        match (self.log_density(x), self.baseline()) {
            (Some(l), Some(b)) if x.iter().all(|v| v.is_finite()) => (-l - b).max(0.0),
            _ => f64::NAN,
        }
    }

    /// Novelty of every vector, in parallel over fixed chunks of rows (output
    /// in input order). Unfitted model or wrong dimension: every output is NaN.
    fn score_many(&self, samples: Samples<'_>, out: &mut [f64]) {
        let Some(f) = self.fitted.as_ref() else {
            out.fill(f64::NAN);
            return;
        };
        let d = f.pca.dim();
        if samples.dim != d {
            out.fill(f64::NAN);
            return;
        }
        let n = out.len().min(samples.len());
        out[n..].fill(f64::NAN);
        let (dims, k) = (f.pca.dims(), self.params.components);
        out[..n].par_chunks_mut(ROWS).zip(samples.data[..n * d].par_chunks(ROWS * d)).for_each_init(
            || (vec![0.0f32; dims], vec![0.0f64; dims], vec![0.0f64; k]),
            |(y32, y, lp), (o, rows)| {
                for (o, x) in o.iter_mut().zip(rows.chunks_exact(d)) {
                    f.pca.project_into(x, y32);
                    y.iter_mut().zip(y32.iter()).for_each(|(a, &b)| *a = f64::from(b));
                    let l = f.mixture.log_likelihood(y, lp);
                    *o = if l.is_nan() { f64::NAN } else { (-l - f.baseline).max(0.0) };
                }
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::tests_common::{blob_samples, shifted};

    fn model(p: GmmParams) -> GmmDensity {
        GmmDensity::new(p).unwrap()
    }

    #[test]
    fn unseen_blob_is_much_more_novel() {
        let d = 10;
        let fit = blob_samples(&[shifted(d, 0, -5.0), shifted(d, 0, 5.0)], 2000, 1.0, 1);
        let unseen = blob_samples(&[shifted(d, 0, 25.0)], 500, 1.0, 2);
        let seen = blob_samples(&[shifted(d, 0, -5.0), shifted(d, 0, 5.0)], 250, 1.0, 3);
        let mut m = model(GmmParams { components: 6, ..Default::default() });
        m.fit(Samples::new(&fit, d), &mut stream(1, "fit", 0)).unwrap();
        let mean = |x: &[f32]| {
            let mut out = vec![0.0; x.len() / d];
            m.score_many(Samples::new(x, d), &mut out);
            assert!(out.iter().all(|&v| v >= 0.0));
            out.iter().sum::<f64>() / out.len() as f64
        };
        let (s, u) = (mean(&seen), mean(&unseen));
        assert!(u > 20.0 * s, "unseen {u} vs seen {s}");
    }

    #[test]
    fn trait_projection_and_centres_are_the_pca_scores_and_means() {
        let d = 5;
        let x = blob_samples(&[shifted(d, 0, -3.0), shifted(d, 1, 3.0)], 400, 1.0, 7);
        let mut m = model(GmmParams { components: 4, ..Default::default() });
        assert!(DensityModel::project(&m, &x[..d]).is_none());
        assert!(DensityModel::centres(&m).is_empty());
        m.fit(Samples::new(&x, d), &mut stream(2, "fit", 0)).unwrap();
        let c = DensityModel::centres(&m);
        assert_eq!(c.len(), 4);
        assert_eq!(c.concat(), m.means());
        let y = DensityModel::project(&m, &x[..d]).unwrap();
        let direct: Vec<f64> = m.pca().unwrap().project(&x[..d]).into_iter().map(f64::from).collect();
        assert_eq!(y, direct);
        assert!(DensityModel::project(&m, &x[..d - 1]).is_none());
    }

    #[test]
    fn em_never_decreases_the_log_likelihood() {
        let d = 4;
        let x = blob_samples(&[shifted(d, 0, 0.0), shifted(d, 1, 2.0), shifted(d, 2, -2.0)], 2000, 0.8, 4);
        let mut m = model(GmmParams { components: 8, kmeans_iter: 2, em_iter: 15, ..Default::default() });
        m.fit(Samples::new(&x, d), &mut stream(1, "fit", 0)).unwrap();
        let ll = &m.report().unwrap().log_likelihood;
        assert_eq!(ll.len(), 16);
        for w in ll.windows(2) {
            assert!(w[1] >= w[0] - 1e-9 * w[0].abs(), "{ll:?}");
        }
        assert!(ll[ll.len() - 1] > ll[0], "{ll:?}");
        let wsum: f64 = m.weights().iter().sum();
        assert!((wsum - 1.0).abs() < 1e-9);
    }

    #[test]
    fn matches_a_direct_density_on_one_gaussian() {
        // One component on a Gaussian blob: mean and variances are the sample moments.
        let d = 3;
        let x = blob_samples(&[vec![1.0, -2.0, 0.5]], 20_000, 0.5, 5);
        let mut m = model(GmmParams { components: 1, ..Default::default() });
        m.fit(Samples::new(&x, d), &mut stream(1, "fit", 0)).unwrap();
        let pca = m.pca().unwrap();
        for (e, &v) in m.variances().iter().enumerate() {
            assert!((v - pca.explained_variance()[e]).abs() < 1e-3 * v, "{v}");
        }
        let row = &x[..d];
        let y = pca.project(row);
        let direct: f64 = (0..d)
            .map(|e| {
                let v = m.variances()[e];
                -0.5 * ((2.0 * std::f64::consts::PI * v).ln() + (f64::from(y[e]) - m.means()[e]).powi(2) / v)
            })
            .sum();
        assert!((m.log_density(row).unwrap() - direct).abs() < 1e-9);
    }

    #[test]
    fn score_many_matches_score_and_is_thread_independent() {
        let d = 6;
        let x = blob_samples(&[shifted(d, 0, 0.0), shifted(d, 3, 4.0)], 3000, 1.0, 6);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
                let mut m = model(GmmParams {
                    pca: PcaPrepParams { whiten: true, ..Default::default() },
                    components: 5,
                    ..Default::default()
                });
                m.fit(Samples::new(&x, d), &mut stream(3, "fit", 0)).unwrap();
                let mut out = vec![0.0; x.len() / d];
                m.try_score_many(Samples::new(&x, d), &mut out).unwrap();
                (m, out)
            })
        };
        let (m1, a) = run(1);
        let (m2, b) = run(2);
        assert_eq!(a, b);
        assert_eq!(m1.means(), m2.means());
        for (i, row) in x.chunks_exact(d).enumerate().step_by(97) {
            assert_eq!(m1.score(row), a[i]);
        }
    }

    #[test]
    fn precondition_errors_are_variants() {
        let d = 4;
        let x = blob_samples(&[shifted(d, 0, 0.0)], 10, 1.0, 6);
        let mut m = model(GmmParams { components: 16, ..Default::default() });
        assert_eq!(
            m.try_fit(Samples::new(&x, d), &mut stream(1, "f", 0)),
            Err(DensityError::TooManyClusters { field: "components", clusters: 16, distinct: 10 })
        );
        assert!(matches!(m.fit(Samples::new(&x, d), &mut stream(1, "f", 0)), Err(PluginError::Precondition { .. })));
        let mut m = model(GmmParams {
            pca: PcaPrepParams { dims: 7, ..Default::default() },
            components: 2,
            ..Default::default()
        });
        assert_eq!(
            m.try_fit(Samples::new(&x, d), &mut stream(1, "f", 0)),
            Err(DensityError::TooManyDims { dims: 7, input_dim: 4 })
        );
        let mut bad = x.clone();
        bad[2 * d] = f32::INFINITY;
        let mut m = model(GmmParams { components: 2, ..Default::default() });
        assert!(matches!(
            m.try_fit(Samples::new(&bad, d), &mut stream(1, "f", 0)),
            Err(DensityError::NonFinite { row: 2, column: 0, .. })
        ));
    }

    #[test]
    fn rejects_zero_dims() {
        assert_eq!(
            GmmDensity::new(GmmParams { pca: PcaPrepParams { dims: 0, ..Default::default() }, ..Default::default() })
                .unwrap_err()
                .field,
            "dims"
        );
    }

    #[test]
    fn rejects_zero_components() {
        assert_eq!(GmmDensity::new(GmmParams { components: 0, ..Default::default() }).unwrap_err().field, "components");
    }

    #[test]
    fn rejects_zero_em_iter() {
        assert_eq!(GmmDensity::new(GmmParams { em_iter: 0, ..Default::default() }).unwrap_err().field, "em_iter");
    }

    #[test]
    fn rejects_non_positive_or_nan_reg_covar() {
        for r in [0.0, -1.0, f64::NAN] {
            assert_eq!(
                GmmDensity::new(GmmParams { reg_covar: r, ..Default::default() }).unwrap_err().field,
                "reg_covar"
            );
        }
    }

    #[test]
    fn rejects_fit_sample_below_components() {
        let e = GmmDensity::new(GmmParams {
            pca: PcaPrepParams { fit_sample: 15, ..Default::default() },
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.field, "fit_sample");
    }

    #[test]
    fn model_is_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<GmmDensity>();
    }
}
