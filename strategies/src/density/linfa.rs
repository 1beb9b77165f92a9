//! linfa models as density models.
//!
//! * [`LinfaGmmDensity`] (`linfa-gmm`): linfa-clustering's full-covariance
//!   `GaussianMixtureModel` (EM seeded by its own K-means) in the same PCA
//!   space as `gmm`; novelty = −log-likelihood shifted to be ≥ 0 at the
//!   densest fit vector, as `gmm`. linfa keeps the log-likelihood private, so
//!   it is computed here from the fitted weights, means and precisions; the
//!   tests check the responsibilities that follow from it against linfa's
//!   `predict_proba` and the fitted means against linfa called directly.
//! * [`LinfaDensity`]: any linfa model type whose fitted model predicts one
//!   `f64` per row (larger = more novel) becomes a [`DensityModel`] with one
//!   constructor call; see its docs for a user's own model registered as a
//!   `kind`.
//!
//! linfa's models work on `f64` `ndarray` matrices: the adapters convert the
//! `f32` feature vectors once per fit and per chunk of scored rows.

use super::error::DensityError;
use super::kmeans::SoaPoints;
use super::pca::Pca;
use super::prep::{self, PcaPrepParams, ROWS};
use alfd_framework::prelude::*;
use linfa::DatasetBase;
use linfa::traits::{Fit, PredictInplace};
use linfa_clustering::GaussianMixtureModel;
use ndarray::{Array1, Array2, ArrayView2};
use rayon::prelude::*;
use std::marker::PhantomData;
use std::sync::Arc;

/// Registry name of [`LinfaGmmDensity`].
pub const GMM_KIND: &str = "linfa-gmm";

alfd_framework::params! {
    /// Parameters of [`LinfaGmmDensity`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct LinfaGmmParams {
        #[flatten]
        /// the fit subsample and the PCA (keys `dims`, `whiten`, `fit_sample`)
        pub pca: PcaPrepParams = PcaPrepParams::default(),
        /// mixture components, at least 1 (needs that many distinct fit vectors)
        #[max = 1_000]
        pub components: usize = 16,
        /// maximum EM iterations, at least 1 (linfa reports an error when EM has
        /// not converged by then)
        #[max = 100_000]
        pub max_iter: usize = 200,
        /// EM stops when the mean log-likelihood changes by less than this; > 0
        pub tolerance: f64 = 1e-3,
        /// added to every covariance diagonal, relative to the mean
        /// per-coordinate variance of the reduced fit data; > 0
        pub reg_covar: f64 = 1e-6,
        /// EM runs from different K-means seeds; the best likelihood is kept; at least 1
        #[max = 1_000]
        pub runs: usize = 1,
    }
}

impl Params for LinfaGmmParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("dims", self.pca.dims, 1)?;
        check::at_least("components", self.components, 1)?;
        check::at_least("max_iter", self.max_iter, 1)?;
        check::at_least("runs", self.runs, 1)?;
        check::positive("tolerance", self.tolerance)?;
        check::positive("reg_covar", self.reg_covar)?;
        self.pca.validate_for("components", self.components)
    }
}

/// A fitted full-covariance mixture, kept in the form the log-density needs.
#[derive(Debug, Clone, PartialEq)]
struct FullMixture {
    dims: usize,
    means: Vec<f64>,
    /// Precision matrices `Λ_k`, `components × dims × dims` row-major.
    precisions: Vec<f64>,
    /// `ln π_k − d/2 ln 2π + ½ ln det Λ_k` per component.
    log_norm: Vec<f64>,
}

impl FullMixture {
    fn from_linfa(gmm: &GaussianMixtureModel<f64>) -> Result<Self, DensityError> {
        let (k, d) = gmm.means().dim();
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        let precisions: Vec<f64> = gmm.precisions().iter().copied().collect();
        let mut log_norm = Vec::with_capacity(k);
        for (q, &w) in gmm.weights().iter().enumerate() {
            let half_log_det =
                half_log_det_spd(&precisions[q * d * d..(q + 1) * d * d], d).ok_or_else(|| DensityError::Library {
                    library: "linfa-clustering",
                    message: format!("the precision matrix of component {q} is not positive definite"),
                })?;
            log_norm.push(w.ln() - 0.5 * d as f64 * ln2pi + half_log_det);
        }
        Ok(Self { dims: d, means: gmm.means().iter().copied().collect(), precisions, log_norm })
    }

    fn components(&self) -> usize {
        self.log_norm.len()
    }

    /// `ln π_k + ln N(y; μ_k, Λ_k⁻¹)` per component into `lp`; returns `ln Σ_k exp(lp_k)`.
    fn log_joint(&self, y: &[f64], lp: &mut [f64], diff: &mut [f64]) -> f64 {
        let d = self.dims;
        let mut best = f64::NEG_INFINITY;
        for (q, l) in lp.iter_mut().enumerate() {
            for ((o, a), m) in diff.iter_mut().zip(y).zip(&self.means[q * d..(q + 1) * d]) {
                *o = a - m;
            }
            let p = &self.precisions[q * d * d..(q + 1) * d * d];
            let mut quad = 0.0;
            for (i, row) in p.chunks_exact(d).enumerate() {
                quad += diff[i] * row.iter().zip(diff.iter()).map(|(a, b)| a * b).sum::<f64>();
            }
            *l = self.log_norm[q] - 0.5 * quad;
            best = best.max(*l);
        }
        if best == f64::NEG_INFINITY || best.is_nan() {
            return best;
        }
        best + lp.iter().map(|&l| (l - best).exp()).sum::<f64>().ln()
    }
}

/// `½ ln det A` of a symmetric positive definite `d × d` matrix by Cholesky;
/// `None` when a pivot is not positive.
fn half_log_det_spd(a: &[f64], d: usize) -> Option<f64> {
    let mut l = vec![0.0f64; d * d];
    let mut half = 0.0;
    for j in 0..d {
        let mut s = a[j * d + j];
        for k in 0..j {
            s -= l[j * d + k] * l[j * d + k];
        }
        // written so that NaN fails too
        if s.is_nan() || s <= 0.0 {
            return None;
        }
        let ljj = s.sqrt();
        l[j * d + j] = ljj;
        half += ljj.ln();
        for i in j + 1..d {
            let mut s = a[i * d + j];
            for k in 0..j {
                s -= l[i * d + k] * l[j * d + k];
            }
            l[i * d + j] = s / ljj;
        }
    }
    Some(half)
}

#[derive(Debug, Clone)]
struct GmmFitted {
    pca: Pca,
    gmm: GaussianMixtureModel<f64>,
    mixture: FullMixture,
    baseline: f64,
    fit_rows: usize,
}

/// linfa-clustering's Gaussian mixture as novelty, in PCA space:
/// `novelty(x) = max(0, −ln p(P(x)) − b)` with `p` the mixture density and
/// `b` the smallest `−ln p` over the fit vectors (as `gmm`).
///
/// Differences from `gmm`: full covariances instead of diagonal ones; linfa
/// seeds the means with its own K-means (from the given rng) and runs EM to
/// convergence (`tolerance`, at most `max_iter` iterations; an unconverged
/// fit or an emptied component is an error, not a silent result). linfa's
/// EM is single-threaded; see `docs/perf/libraries.md` for its fit time.
#[derive(Debug, Clone)]
pub struct LinfaGmmDensity {
    params: LinfaGmmParams,
    fitted: Option<GmmFitted>,
}

impl LinfaGmmDensity {
    /// An unfitted model; the params are validated first.
    pub fn new(params: LinfaGmmParams) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self { params, fitted: None })
    }

    /// The parameters.
    pub fn params(&self) -> &LinfaGmmParams {
        &self.params
    }

    /// The linfa hyper-parameters this model fits with, for reduced data of
    /// mean per-coordinate variance `scale` and the given rng (what the tests
    /// call linfa with directly).
    pub fn linfa_params(&self, scale: f64, rng: StreamRng) -> linfa_clustering::GmmParams<f64, StreamRng> {
        let p = &self.params;
        GaussianMixtureModel::params_with_rng(p.components, rng)
            .max_n_iterations(p.max_iter as u64)
            .n_runs(p.runs as u64)
            .tolerance(p.tolerance)
            .reg_covariance((p.reg_covar * scale).max(f64::MIN_POSITIVE))
    }

    /// Fits on `samples`: the checks, subsample and PCA of `gmm`, then linfa's
    /// EM on the reduced fit vectors.
    pub fn try_fit(&mut self, samples: Samples<'_>, rng: &mut StreamRng) -> Result<(), DensityError> {
        self.fitted = None;
        let p = &self.params;
        let reduced = prep::reduce(samples, &p.pca, "components", p.components, rng)?;
        let points = &reduced.points;
        let records = soa_to_array(points);
        let scale = points.mean_variance();
        // linfa clones the rng it holds; the caller's stream moves on by one
        // draw so that a second fit from the same stream differs
        let seed_rng = rand::SeedableRng::from_rng(&mut *rng)
            .map_err(|e| DensityError::Library { library: "rand", message: e.to_string() })?;
        let gmm = self
            .linfa_params(scale, seed_rng)
            .fit(&DatasetBase::from(records.clone()))
            .map_err(|e| DensityError::Library { library: "linfa-clustering", message: e.to_string() })?;
        let mixture = FullMixture::from_linfa(&gmm)?;
        let best = log_densities(&mixture, records.view()).into_iter().fold(f64::NEG_INFINITY, f64::max);
        self.fitted = Some(GmmFitted { pca: reduced.pca, gmm, mixture, baseline: -best, fit_rows: points.len() });
        Ok(())
    }

    /// The fitted PCA.
    pub fn pca(&self) -> Option<&Pca> {
        self.fitted.as_ref().map(|f| &f.pca)
    }
    /// The fitted linfa model (in the reduced space).
    pub fn linfa_model(&self) -> Option<&GaussianMixtureModel<f64>> {
        self.fitted.as_ref().map(|f| &f.gmm)
    }
    /// Vectors the last fit used (after subsampling).
    pub fn fit_rows(&self) -> Option<usize> {
        self.fitted.as_ref().map(|f| f.fit_rows)
    }
    /// The offset `b` subtracted from `−ln p`.
    pub fn baseline(&self) -> Option<f64> {
        self.fitted.as_ref().map(|f| f.baseline)
    }

    /// `ln p(y)` of the mixture at points `y` of the reduced space (one per row).
    pub fn log_density_reduced(&self, y: ArrayView2<'_, f64>) -> Option<Vec<f64>> {
        let f = self.fitted.as_ref().filter(|f| f.mixture.dims == y.ncols())?;
        Some(log_densities(&f.mixture, y))
    }

    /// Per-component responsibilities at points `y` of the reduced space,
    /// `rows × components` row-major (what linfa's `predict_proba` returns).
    pub fn responsibilities_reduced(&self, y: ArrayView2<'_, f64>) -> Option<Vec<f64>> {
        let f = self.fitted.as_ref().filter(|f| f.mixture.dims == y.ncols())?;
        let k = f.mixture.components();
        let mut lp = vec![0.0; k];
        let mut diff = vec![0.0; f.mixture.dims];
        let mut out = Vec::with_capacity(y.nrows() * k);
        for row in y.rows() {
            let row: Vec<f64> = row.to_vec();
            let ll = f.mixture.log_joint(&row, &mut lp, &mut diff);
            out.extend(lp.iter().map(|l| (l - ll).exp()));
        }
        Some(out)
    }
}

/// The reduced points as an `n × dims` `f64` matrix.
fn soa_to_array(points: &SoaPoints) -> Array2<f64> {
    Array2::from_shape_fn((points.len(), points.dims()), |(i, e)| f64::from(points.get(i, e)))
}

fn log_densities(mix: &FullMixture, y: ArrayView2<'_, f64>) -> Vec<f64> {
    let rows: Vec<Vec<f64>> = y.rows().into_iter().map(|r| r.to_vec()).collect();
    rows.par_chunks(ROWS)
        .flat_map_iter(|chunk| {
            let mut lp = vec![0.0; mix.components()];
            let mut diff = vec![0.0; mix.dims];
            chunk.iter().map(move |r| mix.log_joint(r, &mut lp, &mut diff)).collect::<Vec<_>>()
        })
        .collect()
}

impl DensityModel for LinfaGmmDensity {
    fn name(&self) -> &'static str {
        GMM_KIND
    }

    fn fit(&mut self, samples: Samples<'_>, rng: &mut StreamRng) -> Result<(), PluginError> {
        self.try_fit(samples, rng).map_err(|e| e.into_plugin(GMM_KIND))
    }

    /// The PCA scores of `x`: the space the component means live in.
    fn project(&self, x: &[f32]) -> Option<Vec<f64>> {
        let pca = self.pca().filter(|p| p.dim() == x.len())?;
        Some(pca.project(x).into_iter().map(f64::from).collect())
    }

    /// The component means in the reduced space (empty before fitting).
    fn centres(&self) -> Vec<Vec<f64>> {
        self.fitted.as_ref().map_or_else(Vec::new, |f| f.gmm.means().rows().into_iter().map(|r| r.to_vec()).collect())
    }

    /// Novelty of `x`; NaN if unfitted, wrong length or non-finite input.
    fn score(&self, x: &[f32]) -> f64 {
        let mut out = [f64::NAN];
        self.score_many(Samples { data: x, dim: x.len().max(1) }, &mut out);
        out[0]
    }

    /// Novelty of every vector, in parallel over fixed chunks of rows.
    /// Unfitted model or wrong dimension: every output is NaN.
    fn score_many(&self, samples: Samples<'_>, out: &mut [f64]) {
        let Some(f) = self.fitted.as_ref() else {
            out.fill(f64::NAN);
            return;
        };
        let d = f.pca.dim();
        if samples.dim != d || !samples.data.len().is_multiple_of(d) {
            out.fill(f64::NAN);
            return;
        }
        let n = out.len().min(samples.data.len() / d);
        out[n..].fill(f64::NAN);
        let dims = f.pca.dims();
        out[..n].par_chunks_mut(ROWS).zip(samples.data[..n * d].par_chunks(ROWS * d)).for_each_init(
            || (vec![0.0f32; dims], vec![0.0f64; dims], vec![0.0f64; f.mixture.components()], vec![0.0f64; dims]),
            |(y32, y, lp, diff), (o, rows)| {
                for (o, x) in o.iter_mut().zip(rows.chunks_exact(d)) {
                    if x.iter().any(|v| !v.is_finite()) {
                        *o = f64::NAN;
                        continue;
                    }
                    f.pca.project_into(x, y32);
                    y.iter_mut().zip(y32.iter()).for_each(|(a, &b)| *a = f64::from(b));
                    let l = f.mixture.log_joint(y, lp, diff);
                    *o = if l.is_nan() { f64::NAN } else { (-l - f.baseline).max(0.0) };
                }
            },
        );
    }
}

/// Builds the linfa hyper-parameters of a [`LinfaDensity`] for one fit, from
/// the fit's random stream (models without randomness ignore it).
pub type MakeParams<P> = dyn Fn(&mut StreamRng) -> P + Send + Sync;

/// Any linfa model as a [`DensityModel`]: `P` is the model's hyper-parameter
/// type (anything that implements linfa's [`Fit`] on an `f64` matrix without
/// targets), and the fitted model predicts one `f64` per row through linfa's
/// [`PredictInplace`]: the novelty, larger = less like the fit data.
///
/// The adapter checks the data (non-empty, finite, with the row and column of
/// the first bad value), converts the `f32` vectors to an `n × dim` `f64`
/// matrix, calls `fit`, and scores in parallel over fixed chunks of rows
/// (deterministic whatever the thread count). A linfa error becomes a
/// [`PluginError`] naming the kind.
///
/// A user's own linfa model as `kind = "mean-distance"`, in a few lines:
///
/// ```
/// use alfd_framework::prelude::*;
/// use alfd_framework::registry::Registry;
/// use alfd_strategies::density::LinfaDensity;
/// use linfa::prelude::*;
/// use linfa::traits::{Fit, PredictInplace};
/// use ndarray::{Array1, Array2, Axis};
///
/// // The user's linfa model: squared distance to the mean of the fit data.
/// struct MeanDistanceParams;
/// struct MeanDistance(Array1<f64>);
/// impl Fit<Array2<f64>, (), linfa::Error> for MeanDistanceParams {
///     type Object = MeanDistance;
///     fn fit(&self, data: &DatasetBase<Array2<f64>, ()>) -> Result<MeanDistance, linfa::Error> {
///         data.records().mean_axis(Axis(0)).map(MeanDistance).ok_or(linfa::Error::NotEnoughSamples)
///     }
/// }
/// impl PredictInplace<Array2<f64>, Array1<f64>> for MeanDistance {
///     fn predict_inplace(&self, x: &Array2<f64>, y: &mut Array1<f64>) {
///         for (o, row) in y.iter_mut().zip(x.rows()) {
///             *o = row.iter().zip(&self.0).map(|(a, m)| (a - m) * (a - m)).sum();
///         }
///     }
///     fn default_target(&self, x: &Array2<f64>) -> Array1<f64> {
///         Array1::zeros(x.nrows())
///     }
/// }
///
/// // The adapter, registered as a kind beside the built-in ones.
/// alfd_framework::params! {
///     #[derive(Debug, Clone)]
///     struct NoParams {}
/// }
/// impl Params for NoParams {}
/// let mut registry = Registry::new();
/// registry.densities.add("mean-distance", "squared distance to the fit mean (a linfa model)", |_: NoParams, _| {
///     Ok(Box::new(LinfaDensity::new("mean-distance", |_rng: &mut StreamRng| MeanDistanceParams)))
/// }).unwrap();
///
/// // Used as any density model.
/// let mut m = LinfaDensity::new("mean-distance", |_rng: &mut StreamRng| MeanDistanceParams);
/// m.fit(Samples::new(&[0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 2.0, 2.0], 2), &mut stream(1, "density", 0)).unwrap();
/// assert_eq!(m.score(&[1.0, 1.0]), 0.0);
/// assert_eq!(m.score(&[4.0, 1.0]), 9.0);
/// ```
pub struct LinfaDensity<P, E = linfa::Error>
where
    P: Fit<Array2<f64>, (), E>,
    E: std::error::Error + From<linfa::Error>,
{
    name: &'static str,
    make: Arc<MakeParams<P>>,
    model: Option<(usize, P::Object)>,
    _error: PhantomData<fn() -> E>,
}

impl<P, E> LinfaDensity<P, E>
where
    P: Fit<Array2<f64>, (), E>,
    E: std::error::Error + From<linfa::Error>,
{
    /// An unfitted adapter named `name` (its registry kind) whose every fit
    /// uses the hyper-parameters `make` builds from the fit's rng.
    pub fn new(name: &'static str, make: impl Fn(&mut StreamRng) -> P + Send + Sync + 'static) -> Self {
        Self { name, make: Arc::new(make), model: None, _error: PhantomData }
    }

    /// The fitted linfa model, if any.
    pub fn model(&self) -> Option<&P::Object> {
        self.model.as_ref().map(|(_, m)| m)
    }
}

impl<P, E> DensityModel for LinfaDensity<P, E>
where
    P: Fit<Array2<f64>, (), E> + Send + Sync,
    P::Object: PredictInplace<Array2<f64>, Array1<f64>> + Send + Sync,
    E: std::error::Error + From<linfa::Error>,
{
    fn name(&self) -> &'static str {
        self.name
    }

    fn fit(&mut self, samples: Samples<'_>, rng: &mut StreamRng) -> Result<(), PluginError> {
        self.model = None;
        if samples.is_empty() {
            return Err(PluginError::precondition(self.name, "no vectors to fit on"));
        }
        prep::check_finite(samples).map_err(|e| e.into_plugin(self.name))?;
        let records =
            Array2::from_shape_fn((samples.len(), samples.dim), |(i, e)| f64::from(samples.data[i * samples.dim + e]));
        let params = (self.make)(rng);
        let model =
            params.fit(&DatasetBase::new(records, ())).map_err(|e| PluginError::failed(self.name, e.to_string()))?;
        self.model = Some((samples.dim, model));
        Ok(())
    }

    /// The model's prediction for `x`; NaN if unfitted, wrong length or non-finite input.
    fn score(&self, x: &[f32]) -> f64 {
        let mut out = [f64::NAN];
        if !x.is_empty() {
            self.score_many(Samples { data: x, dim: x.len() }, &mut out);
        }
        out[0]
    }

    /// Predictions for every vector, chunk by chunk in parallel; rows with a
    /// non-finite value, an unfitted model or a wrong dimension give NaN.
    fn score_many(&self, samples: Samples<'_>, out: &mut [f64]) {
        let Some((dim, model)) = self.model.as_ref() else {
            out.fill(f64::NAN);
            return;
        };
        let d = *dim;
        if samples.dim != d || !samples.data.len().is_multiple_of(d) {
            out.fill(f64::NAN);
            return;
        }
        let n = out.len().min(samples.data.len() / d);
        out[n..].fill(f64::NAN);
        out[..n].par_chunks_mut(ROWS).zip(samples.data[..n * d].par_chunks(ROWS * d)).for_each(|(o, rows)| {
            let x = Array2::from_shape_fn((o.len(), d), |(i, e)| f64::from(rows[i * d + e]));
            let mut y = Array1::zeros(o.len());
            model.predict_inplace(&x, &mut y);
            for ((o, v), row) in o.iter_mut().zip(y.iter()).zip(rows.chunks_exact(d)) {
                *o = if row.iter().all(|v| v.is_finite()) { *v } else { f64::NAN };
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::tests_common::{blob_samples, shifted};
    use linfa::traits::Predict;
    use ndarray::Axis;

    fn model(p: LinfaGmmParams) -> LinfaGmmDensity {
        LinfaGmmDensity::new(p).unwrap()
    }

    #[test]
    fn unseen_blob_is_much_more_novel() {
        let d = 8;
        let fit = blob_samples(&[shifted(d, 0, -5.0), shifted(d, 0, 5.0)], 1000, 1.0, 1);
        let unseen = blob_samples(&[shifted(d, 0, 25.0)], 300, 1.0, 2);
        let seen = blob_samples(&[shifted(d, 0, -5.0), shifted(d, 0, 5.0)], 150, 1.0, 3);
        let mut m = model(LinfaGmmParams { components: 4, ..Default::default() });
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
    fn agrees_with_linfa_called_directly() {
        let d = 5;
        let x = blob_samples(&[shifted(d, 0, -4.0), shifted(d, 1, 4.0), shifted(d, 2, 6.0)], 500, 1.0, 4);
        let mut m = model(LinfaGmmParams { components: 3, ..Default::default() });
        let mut rng = stream(5, "fit", 0);
        let mut rng_direct = rng.clone();
        m.try_fit(Samples::new(&x, d), &mut rng).unwrap();
        // the same reduced data and seed given to linfa directly
        let reduced = prep::reduce(Samples::new(&x, d), &m.params().pca, "components", 3, &mut rng_direct).unwrap();
        let records = soa_to_array(&reduced.points);
        let seed: StreamRng = rand::SeedableRng::from_rng(&mut rng_direct).unwrap();
        let direct =
            m.linfa_params(reduced.points.mean_variance(), seed).fit(&DatasetBase::from(records.clone())).unwrap();
        let ours = m.linfa_model().unwrap();
        assert_eq!(ours.means(), direct.means());
        assert_eq!(ours.weights(), direct.weights());
        // our log-density gives linfa's responsibilities and labels
        let resp = m.responsibilities_reduced(records.view()).unwrap();
        let proba = direct.predict_proba(&records);
        let worst = resp.iter().zip(proba.iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "responsibilities differ by {worst}");
        let labels = direct.predict(&records);
        for (row, &label) in proba.axis_iter(Axis(0)).zip(labels.iter()) {
            let best =
                row.iter().enumerate().fold((0, f64::NEG_INFINITY), |b, (i, &v)| if v > b.1 { (i, v) } else { b }).0;
            assert_eq!(best, label);
        }
        // and integrates like a density: with one component, ln p is the Gaussian's
        let mut one = model(LinfaGmmParams { components: 1, ..Default::default() });
        one.try_fit(Samples::new(&x, d), &mut stream(6, "fit", 0)).unwrap();
        let g = one.linfa_model().unwrap();
        let (mu, cov) = (g.means().row(0).to_owned(), g.covariances().index_axis(Axis(0), 0).to_owned());
        let y = ndarray::arr2(&[[0.3, -0.2, 0.1]]);
        let lp = one.log_density_reduced(y.view()).unwrap()[0];
        // direct: −½ (d ln 2π + ln det Σ + (y−μ)ᵀ Σ⁻¹ (y−μ)) with Σ 3×3 by cofactors
        let c = |i: usize, j: usize| cov[(i, j)];
        let det = c(0, 0) * (c(1, 1) * c(2, 2) - c(1, 2) * c(2, 1)) - c(0, 1) * (c(1, 0) * c(2, 2) - c(1, 2) * c(2, 0))
            + c(0, 2) * (c(1, 0) * c(2, 1) - c(1, 1) * c(2, 0));
        let prec = g.precisions().index_axis(Axis(0), 0).to_owned();
        let diff = &y.row(0) - &mu;
        let quad = diff.dot(&prec.dot(&diff));
        let want = -0.5 * (3.0 * (2.0 * std::f64::consts::PI).ln() + det.ln() + quad);
        assert!((lp - want).abs() < 1e-9 * want.abs().max(1.0), "{lp} vs {want}");
    }

    #[test]
    fn same_seed_same_scores_and_thread_independent() {
        let d = 4;
        let x = blob_samples(&[shifted(d, 0, 0.0), shifted(d, 3, 4.0)], 3000, 1.0, 6);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
                let mut m = model(LinfaGmmParams { components: 3, ..Default::default() });
                m.fit(Samples::new(&x, d), &mut stream(3, "fit", 0)).unwrap();
                let mut out = vec![0.0; x.len() / d];
                m.score_many(Samples::new(&x, d), &mut out);
                (m, out)
            })
        };
        let (m1, a) = run(1);
        let (_, b) = run(2);
        assert_eq!(a, b);
        for (i, row) in x.chunks_exact(d).enumerate().step_by(101) {
            assert_eq!(m1.score(row), a[i]);
        }
        assert!(m1.score(&[1.0, f32::NAN, 0.0, 0.0]).is_nan());
        assert!(m1.score(&[1.0, 0.0]).is_nan());
    }

    #[test]
    fn precondition_errors_are_variants() {
        let d = 4;
        let x = blob_samples(&[shifted(d, 0, 0.0)], 10, 1.0, 6);
        let mut m = model(LinfaGmmParams { components: 16, ..Default::default() });
        assert_eq!(
            m.try_fit(Samples::new(&x, d), &mut stream(1, "f", 0)),
            Err(DensityError::TooManyClusters { field: "components", clusters: 16, distinct: 10 })
        );
        let mut bad = x.clone();
        bad[3 * d + 1] = f32::NAN;
        let mut m = model(LinfaGmmParams { components: 2, ..Default::default() });
        assert!(matches!(
            m.try_fit(Samples::new(&bad, d), &mut stream(1, "f", 0)),
            Err(DensityError::NonFinite { row: 3, column: 1, .. })
        ));
    }

    #[test]
    fn linfa_failure_is_an_error_not_a_panic() {
        // one EM iteration cannot meet a tiny tolerance: linfa reports "not converged"
        let d = 3;
        let x = blob_samples(&[shifted(d, 0, 0.0), shifted(d, 1, 3.0)], 300, 1.0, 7);
        let mut m = model(LinfaGmmParams { components: 4, max_iter: 1, tolerance: 1e-300, ..Default::default() });
        assert!(matches!(
            m.try_fit(Samples::new(&x, d), &mut stream(1, "f", 0)),
            Err(DensityError::Library { library: "linfa-clustering", .. })
        ));
        assert!(matches!(m.fit(Samples::new(&x, d), &mut stream(1, "f", 0)), Err(PluginError::Failed { .. })));
    }

    #[test]
    fn rejects_zero_components() {
        assert_eq!(
            LinfaGmmDensity::new(LinfaGmmParams { components: 0, ..Default::default() }).unwrap_err().field,
            "components"
        );
    }

    #[test]
    fn rejects_zero_max_iter() {
        assert_eq!(
            LinfaGmmDensity::new(LinfaGmmParams { max_iter: 0, ..Default::default() }).unwrap_err().field,
            "max_iter"
        );
    }

    #[test]
    fn rejects_zero_runs() {
        assert_eq!(LinfaGmmDensity::new(LinfaGmmParams { runs: 0, ..Default::default() }).unwrap_err().field, "runs");
    }

    #[test]
    fn rejects_non_positive_or_nan_tolerance_and_reg_covar() {
        for v in [0.0, -1.0, f64::NAN] {
            assert_eq!(
                LinfaGmmDensity::new(LinfaGmmParams { tolerance: v, ..Default::default() }).unwrap_err().field,
                "tolerance"
            );
            assert_eq!(
                LinfaGmmDensity::new(LinfaGmmParams { reg_covar: v, ..Default::default() }).unwrap_err().field,
                "reg_covar"
            );
        }
    }

    /// A linfa model written as a user would: Mahalanobis-free squared distance to the fit mean.
    struct MeanParams;
    struct Mean(Array1<f64>);
    impl Fit<Array2<f64>, (), linfa::Error> for MeanParams {
        type Object = Mean;
        fn fit(&self, data: &DatasetBase<Array2<f64>, ()>) -> Result<Mean, linfa::Error> {
            data.records.mean_axis(Axis(0)).map(Mean).ok_or(linfa::Error::NotEnoughSamples)
        }
    }
    impl PredictInplace<Array2<f64>, Array1<f64>> for Mean {
        fn predict_inplace(&self, x: &Array2<f64>, y: &mut Array1<f64>) {
            for (o, r) in y.iter_mut().zip(x.rows()) {
                *o = r.iter().zip(&self.0).map(|(a, m)| (a - m) * (a - m)).sum();
            }
        }
        fn default_target(&self, x: &Array2<f64>) -> Array1<f64> {
            Array1::zeros(x.nrows())
        }
    }

    #[test]
    fn generic_adapter_scores_are_the_linfa_predictions() {
        let d = 3;
        let x = blob_samples(&[shifted(d, 0, 2.0)], 5000, 1.0, 8);
        let mut m = LinfaDensity::new("mean", |_: &mut StreamRng| MeanParams);
        assert!(m.score(&x[..d]).is_nan());
        m.fit(Samples::new(&x, d), &mut stream(1, "f", 0)).unwrap();
        let mut out = vec![0.0; x.len() / d];
        m.score_many(Samples::new(&x, d), &mut out);
        // linfa called directly on the same matrix
        let records = Array2::from_shape_fn((x.len() / d, d), |(i, e)| f64::from(x[i * d + e]));
        let direct = MeanParams.fit(&DatasetBase::new(records.clone(), ())).unwrap();
        let mut want = Array1::zeros(records.nrows());
        direct.predict_inplace(&records, &mut want);
        assert_eq!(out, want.to_vec());
        assert_eq!(m.score(&x[d..2 * d]), out[1]);
        assert!(m.score(&x[..d - 1]).is_nan());
        let mut bad = x.clone();
        bad[4] = f32::INFINITY;
        assert!(matches!(m.fit(Samples::new(&bad, d), &mut stream(1, "f", 0)), Err(PluginError::Failed { .. })));
    }

    #[test]
    fn models_are_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<LinfaGmmDensity>();
        check::<LinfaDensity<MeanParams>>();
    }
}
