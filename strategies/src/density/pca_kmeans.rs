//! `pca-kmeans`: PCA to a few dimensions, K-means there, novelty = squared
//! distance to the nearest centre (Silver, Bagnell & Stentz, §III).

use super::error::DensityError;
use super::kmeans::{self, CHUNK, LloydReport, PAD, SoaPoints};
use super::pca::Pca;
use super::prep::{self, PcaPrepParams, ROWS};
use alfd_framework::prelude::*;
use rayon::prelude::*;

/// Registry name of [`PcaKMeansDensity`].
pub const KIND: &str = "pca-kmeans";

alfd_framework::params! {
    /// Parameters of [`PcaKMeansDensity`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct PcaKMeansParams {
        #[flatten]
        /// the fit subsample and the PCA (keys `dims`, `whiten`, `fit_sample`)
        pub pca: PcaPrepParams = PcaPrepParams::default(),
        /// number of K-means centres (the paper: 30–50), at least 1 (needs that many distinct fit vectors)
        #[max = 10_000]
        pub clusters: usize = 40,
        /// maximum Lloyd iterations, at least 1
        #[max = 10_000]
        pub max_iter: usize = 100,
        /// stop when the summed squared centre shift is at most `tolerance` times
        /// the mean per-coordinate variance of the reduced fit data; >= 0 (0 = run
        /// all `max_iter` iterations unless a fixed point is reached)
        pub tolerance: f64 = 1e-4,
    }
}

impl Params for PcaKMeansParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("dims", self.pca.dims, 1)?;
        check::at_least("clusters", self.clusters, 1)?;
        check::at_least("max_iter", self.max_iter, 1)?;
        check::non_negative("tolerance", self.tolerance)?;
        self.pca.validate_for("clusters", self.clusters)
    }
}

/// What a fit did.
#[derive(Debug, Clone, PartialEq)]
pub struct PcaKMeansReport {
    /// Vectors given to `fit`.
    pub samples: usize,
    /// Vectors the PCA and K-means were fitted on (after subsampling).
    pub fit_rows: usize,
    /// The Lloyd run (iterations, inertia per iteration, cluster sizes).
    pub lloyd: LloydReport,
}

#[derive(Debug, Clone, PartialEq)]
struct Fitted {
    pca: Pca,
    centres: Vec<f64>,
    report: PcaKMeansReport,
}

/// PCA + K-means novelty: `novelty(x) = min_k ‖P(x) − c_k‖²`, where `P` is the
/// PCA projection (optionally whitened) and `c_k` the K-means centres.
///
/// Fit: PCA by covariance + eigen-decomposition (faer), k-means++ seeding
/// from the given rng, Lloyd iterations; see the [module docs](super).
#[derive(Debug, Clone)]
pub struct PcaKMeansDensity {
    params: PcaKMeansParams,
    fitted: Option<Fitted>,
}

impl PcaKMeansDensity {
    /// An unfitted model; the params are validated first.
    pub fn new(params: PcaKMeansParams) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self { params, fitted: None })
    }

    /// The parameters.
    pub fn params(&self) -> &PcaKMeansParams {
        &self.params
    }

    /// Fits on `samples` (row-major vectors), drawing the subsample and the
    /// k-means++ seeds from `rng`. Checks first, before any expensive work:
    /// `dims` ≤ the vector length, no NaN or infinity (the error names the
    /// row and column), at least `clusters` distinct fit vectors.
    pub fn try_fit(&mut self, samples: Samples<'_>, rng: &mut StreamRng) -> Result<(), DensityError> {
        let p = &self.params;
        self.fitted = None;
        let reduced = prep::reduce(samples, &p.pca, "clusters", p.clusters, rng)?;
        let points = &reduced.points;
        let mut centres = kmeans::kmeans_plus_plus(points, p.clusters, rng);
        let tol_abs = p.tolerance * points.mean_variance();
        let lloyd = kmeans::lloyd(points, &mut centres, p.max_iter, tol_abs);
        let report = PcaKMeansReport { samples: samples.len(), fit_rows: points.len(), lloyd };
        self.fitted = Some(Fitted { pca: reduced.pca, centres, report });
        Ok(())
    }

    /// True after a successful fit.
    pub fn is_fitted(&self) -> bool {
        self.fitted.is_some()
    }
    /// The fitted PCA (projection, components, explained variance).
    pub fn pca(&self) -> Option<&Pca> {
        self.fitted.as_ref().map(|f| &f.pca)
    }
    /// The K-means centres in the reduced space, `clusters × dims` row-major
    /// (empty before fitting).
    pub fn centres(&self) -> &[f64] {
        self.fitted.as_ref().map_or(&[], |f| &f.centres)
    }
    /// Centre `k` (a vector of `dims` values).
    ///
    /// # Panics
    /// If the model is not fitted or `k >= clusters`.
    pub fn centre(&self, k: usize) -> &[f64] {
        let d = self.params.pca.dims;
        &self.centres()[k * d..(k + 1) * d]
    }
    /// What the last fit did.
    pub fn report(&self) -> Option<&PcaKMeansReport> {
        self.fitted.as_ref().map(|f| &f.report)
    }
    /// Projection of `x` into the reduced space, `None` if unfitted or `x`
    /// has the wrong length.
    pub fn project(&self, x: &[f32]) -> Option<Vec<f32>> {
        self.pca().filter(|p| p.dim() == x.len()).map(|p| p.project(x))
    }
    /// The nearest centre of `x` and the squared distance to it (the novelty).
    pub fn nearest(&self, x: &[f32]) -> Option<(usize, f64)> {
        let f = self.fitted.as_ref()?;
        let y = self.project(x)?;
        let mut best = (0, f64::INFINITY);
        for (k, c) in f.centres.chunks_exact(self.params.pca.dims).enumerate() {
            let d: f64 = y.iter().zip(c).map(|(&a, &b)| (f64::from(a) - b).powi(2)).sum();
            if d < best.1 {
                best = (k, d);
            }
        }
        Some(best)
    }

    /// Like [`DensityModel::score_many`], but checks the input: fitted, same
    /// dimension, `out` as long as `samples`, every value finite.
    pub fn try_score_many(&self, samples: Samples<'_>, out: &mut [f64]) -> Result<(), DensityError> {
        prep::check_score_input(self.pca(), samples, out)?;
        self.score_many(samples, out);
        Ok(())
    }
}

impl DensityModel for PcaKMeansDensity {
    fn name(&self) -> &'static str {
        KIND
    }

    fn fit(&mut self, samples: Samples<'_>, rng: &mut StreamRng) -> Result<(), PluginError> {
        self.try_fit(samples, rng).map_err(|e| e.into_plugin(KIND))
    }

    /// The PCA scores of `x` (whitened when `whiten` is set): the space the
    /// centres live in. `None` if unfitted or `x` has the wrong length.
    fn project(&self, x: &[f32]) -> Option<Vec<f64>> {
        PcaKMeansDensity::project(self, x).map(|y| y.into_iter().map(f64::from).collect())
    }

    /// The K-means centres in the reduced space (empty before fitting).
    fn centres(&self) -> Vec<Vec<f64>> {
        PcaKMeansDensity::centres(self).chunks_exact(self.params.pca.dims).map(<[f64]>::to_vec).collect()
    }

    /// Novelty of `x`; NaN if the model is unfitted, `x` has the wrong
    /// length, or `x` holds NaN.
    fn score(&self, x: &[f32]) -> f64 {
        self.nearest(x).map_or(f64::NAN, |(_, d)| if x.iter().all(|v| v.is_finite()) { d } else { f64::NAN })
    }

    /// Novelty of every vector, in parallel over fixed chunks of rows (output
    /// in input order, independent of the thread count). Each row is projected,
    /// its nearest centre found with the SIMD kernel, and the squared distance
    /// to that centre computed exactly in `f64`. Unfitted model or wrong
    /// dimension: every output is NaN; rows with NaN give NaN.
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
        let dims = f.pca.dims();
        let n = out.len().min(samples.len());
        out[n..].fill(f64::NAN);
        let tables = kmeans::CentreTables::new(&f.centres, dims);
        const { assert!(ROWS.is_multiple_of(PAD) && ROWS <= CHUNK) };
        out[..n].par_chunks_mut(ROWS).zip(samples.data[..n * d].par_chunks(ROWS * d)).for_each_init(
            || (SoaPoints::zeros(ROWS, dims), vec![0u32; ROWS], vec![0.0f32; dims]),
            |(pts, labels, y), (o, rows)| {
                for (i, x) in rows.chunks_exact(d).enumerate() {
                    f.pca.project_into(x, y);
                    for (e, &v) in y.iter().enumerate() {
                        pts.padded_mut(e)[i] = v;
                    }
                }
                let len = o.len().div_ceil(PAD) * PAD;
                kmeans::nearest_chunk(pts, 0, &tables, &mut labels[..len]);
                for (i, (o, &q)) in o.iter_mut().zip(labels.iter()).enumerate() {
                    let c = &f.centres[q as usize * dims..(q as usize + 1) * dims];
                    *o = c.iter().enumerate().map(|(e, &cv)| (f64::from(pts.get(i, e)) - cv).powi(2)).sum();
                }
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::tests_common::{blob_samples, shifted};

    fn model(p: PcaKMeansParams) -> PcaKMeansDensity {
        PcaKMeansDensity::new(p).unwrap()
    }

    #[test]
    fn unseen_blob_is_much_more_novel() {
        let d = 10;
        let fit = blob_samples(&[shifted(d, 0, -5.0), shifted(d, 0, 5.0)], 2000, 1.0, 1);
        let unseen = blob_samples(&[shifted(d, 0, 25.0)], 500, 1.0, 2);
        let seen = blob_samples(&[shifted(d, 0, -5.0), shifted(d, 0, 5.0)], 250, 1.0, 3);
        let mut m = model(PcaKMeansParams { clusters: 10, ..Default::default() });
        m.fit(Samples::new(&fit, d), &mut stream(1, "fit", 0)).unwrap();
        let mean = |x: &[f32]| {
            let mut out = vec![0.0; x.len() / d];
            m.score_many(Samples::new(x, d), &mut out);
            out.iter().sum::<f64>() / out.len() as f64
        };
        let (s, u) = (mean(&seen), mean(&unseen));
        assert!(u > 20.0 * s, "unseen {u} vs seen {s}");
    }

    #[test]
    fn score_many_matches_score_and_nearest() {
        let d = 6;
        let x = blob_samples(&[shifted(d, 1, 0.0), shifted(d, 2, 3.0), shifted(d, 3, -3.0)], 700, 1.0, 4);
        let mut m = model(PcaKMeansParams {
            pca: PcaPrepParams { whiten: true, ..Default::default() },
            clusters: 12,
            ..Default::default()
        });
        m.fit(Samples::new(&x, d), &mut stream(2, "fit", 0)).unwrap();
        let mut out = vec![0.0; x.len() / d];
        m.try_score_many(Samples::new(&x, d), &mut out).unwrap();
        for (i, row) in x.chunks_exact(d).enumerate() {
            let s = m.score(row);
            assert!((s - out[i]).abs() <= 1e-5 * s.max(1e-3), "row {i}: {s} vs {}", out[i]);
            let y = m.project(row).unwrap();
            let (k, dist) = m.nearest(row).unwrap();
            let direct: f64 = y.iter().zip(m.centre(k)).map(|(&a, &b)| (f64::from(a) - b).powi(2)).sum();
            assert_eq!(direct, dist);
        }
    }

    #[test]
    fn trait_projection_and_centres_give_the_novelty() {
        // Through the trait object (as the novelty scatter sees it): the
        // squared distance from the projection to the nearest centre is the score.
        let d = 6;
        let x = blob_samples(&[shifted(d, 1, 0.0), shifted(d, 2, 4.0)], 500, 1.0, 9);
        for whiten in [false, true] {
            let mut m: Box<dyn DensityModel> = Box::new(model(PcaKMeansParams {
                pca: PcaPrepParams { whiten, ..Default::default() },
                clusters: 7,
                ..Default::default()
            }));
            assert!(m.project(&x[..d]).is_none() && m.centres().is_empty());
            m.fit(Samples::new(&x, d), &mut stream(3, "fit", 0)).unwrap();
            let centres = m.centres();
            assert_eq!(centres.len(), 7);
            for row in x.chunks_exact(d).take(50) {
                let y = m.project(row).unwrap();
                assert_eq!(y.len(), 3);
                let best = centres
                    .iter()
                    .map(|c| c.iter().zip(&y).map(|(a, b)| (a - b).powi(2)).sum::<f64>())
                    .fold(f64::INFINITY, f64::min);
                assert!((best - m.score(row)).abs() <= 1e-9 * best.max(1.0), "{best} vs {}", m.score(row));
            }
            assert!(m.project(&x[..d - 1]).is_none());
        }
    }

    #[test]
    fn same_rng_same_model_and_thread_independent() {
        let d = 8;
        let x = blob_samples(&[shifted(d, 0, 0.0), shifted(d, 4, 2.0)], 6000, 1.0, 5);
        let run = |threads: usize, seed: u64| {
            rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
                let mut m = model(PcaKMeansParams {
                    pca: PcaPrepParams { fit_sample: 5000, ..Default::default() },
                    clusters: 15,
                    ..Default::default()
                });
                m.fit(Samples::new(&x, d), &mut stream(seed, "fit", 0)).unwrap();
                let mut out = vec![0.0; x.len() / d];
                m.score_many(Samples::new(&x, d), &mut out);
                (m.centres().to_vec(), out, m.report().unwrap().clone())
            })
        };
        let a = run(1, 7);
        assert_eq!(a, run(2, 7));
        assert_eq!(a, run(2, 7));
        assert_ne!(a.0, run(1, 8).0);
        assert_eq!(a.2.fit_rows, 5000);
        assert_eq!(a.2.samples, 12_000);
    }

    #[test]
    fn precondition_errors_are_variants() {
        let d = 4;
        let x = blob_samples(&[shifted(d, 0, 0.0)], 30, 1.0, 6);
        let mut m = model(PcaKMeansParams { clusters: 40, ..Default::default() });
        // 30 vectors, 40 clusters
        assert_eq!(
            m.try_fit(Samples::new(&x, d), &mut stream(1, "f", 0)),
            Err(DensityError::TooManyClusters { field: "clusters", clusters: 40, distinct: 30 })
        );
        assert!(matches!(m.fit(Samples::new(&x, d), &mut stream(1, "f", 0)), Err(PluginError::Precondition { .. })));
        // 100 vectors but only 3 distinct ones
        let rep: Vec<f32> = (0..100).flat_map(|i| [(i % 3) as f32, 1.0, 2.0, 3.0]).collect();
        assert_eq!(
            m.try_fit(Samples::new(&rep, d), &mut stream(1, "f", 0)),
            Err(DensityError::TooManyClusters { field: "clusters", clusters: 40, distinct: 3 })
        );
        // dims > input dimension
        let mut m = model(PcaKMeansParams {
            pca: PcaPrepParams { dims: 5, ..Default::default() },
            clusters: 2,
            ..Default::default()
        });
        assert_eq!(
            m.try_fit(Samples::new(&x, d), &mut stream(1, "f", 0)),
            Err(DensityError::TooManyDims { dims: 5, input_dim: 4 })
        );
        assert!(matches!(m.fit(Samples::new(&x, d), &mut stream(1, "f", 0)), Err(PluginError::Precondition { .. })));
        // empty input
        let mut m = model(PcaKMeansParams { clusters: 2, ..Default::default() });
        assert!(matches!(
            m.try_fit(Samples::new(&[], d), &mut stream(1, "f", 0)),
            Err(DensityError::TooManyClusters { distinct: 0, .. })
        ));
    }

    #[test]
    fn nan_input_names_the_row() {
        let d = 4;
        let mut x = blob_samples(&[shifted(d, 0, 0.0)], 100, 1.0, 6);
        x[17 * d + 3] = f32::NAN;
        let mut m = model(PcaKMeansParams { clusters: 3, ..Default::default() });
        match m.try_fit(Samples::new(&x, d), &mut stream(1, "f", 0)) {
            Err(DensityError::NonFinite { row: 17, column: 3, .. }) => {}
            other => panic!("{other:?}"),
        }
        match m.fit(Samples::new(&x, d), &mut stream(1, "f", 0)) {
            Err(PluginError::Failed { message, .. }) => assert!(message.contains("row 17"), "{message}"),
            other => panic!("{other:?}"),
        }
        assert!(!m.is_fitted());
        assert!(m.score(&x[..d]).is_nan());
    }

    #[test]
    fn scoring_input_is_checked() {
        let d = 3;
        let x = blob_samples(&[shifted(d, 0, 0.0)], 100, 1.0, 6);
        let mut m = model(PcaKMeansParams {
            pca: PcaPrepParams { dims: 2, ..Default::default() },
            clusters: 3,
            ..Default::default()
        });
        let mut out = vec![0.0; 100];
        assert_eq!(m.try_score_many(Samples::new(&x, d), &mut out), Err(DensityError::NotFitted));
        m.fit(Samples::new(&x, d), &mut stream(1, "f", 0)).unwrap();
        assert_eq!(
            m.try_score_many(Samples::new(&x[..100], 1), &mut out),
            Err(DensityError::WrongDimension { expected: 3, got: 1 })
        );
        assert!(m.score(&[1.0, 2.0]).is_nan());
        let mut bad = x.clone();
        bad[5] = f32::NAN;
        assert!(matches!(
            m.try_score_many(Samples::new(&bad, d), &mut out),
            Err(DensityError::NonFinite { row: 1, column: 2, .. })
        ));
        m.score_many(Samples::new(&bad, d), &mut out);
        assert!(out[1].is_nan() && out[0].is_finite());
    }

    #[test]
    fn lloyd_stops_at_tolerance_or_runs_all_iterations() {
        let d = 5;
        let x = blob_samples(&[shifted(d, 0, 0.0), shifted(d, 1, 1.0)], 3000, 1.0, 8);
        let mut m = model(PcaKMeansParams { clusters: 20, tolerance: 0.1, ..Default::default() });
        m.fit(Samples::new(&x, d), &mut stream(1, "f", 0)).unwrap();
        let r = &m.report().unwrap().lloyd;
        assert!(r.converged && r.iterations < 100, "{} iterations", r.iterations);
        let mut m = model(PcaKMeansParams { clusters: 20, tolerance: 0.0, max_iter: 7, ..Default::default() });
        m.fit(Samples::new(&x, d), &mut stream(1, "f", 0)).unwrap();
        assert_eq!(m.report().unwrap().lloyd.iterations, 7);
    }

    #[test]
    fn rejects_zero_dims() {
        let e = PcaKMeansDensity::new(PcaKMeansParams {
            pca: PcaPrepParams { dims: 0, ..Default::default() },
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.field, "dims");
    }

    #[test]
    fn rejects_zero_clusters() {
        let e = PcaKMeansDensity::new(PcaKMeansParams { clusters: 0, ..Default::default() }).unwrap_err();
        assert_eq!(e.field, "clusters");
    }

    #[test]
    fn rejects_zero_max_iter() {
        let e = PcaKMeansDensity::new(PcaKMeansParams { max_iter: 0, ..Default::default() }).unwrap_err();
        assert_eq!(e.field, "max_iter");
    }

    #[test]
    fn rejects_negative_or_nan_tolerance() {
        for t in [-1e-3, f64::NAN, f64::INFINITY] {
            let e = PcaKMeansDensity::new(PcaKMeansParams { tolerance: t, ..Default::default() }).unwrap_err();
            assert_eq!(e.field, "tolerance");
        }
        assert!(PcaKMeansDensity::new(PcaKMeansParams { tolerance: 0.0, ..Default::default() }).is_ok());
    }

    #[test]
    fn rejects_fit_sample_below_clusters() {
        let e = PcaKMeansDensity::new(PcaKMeansParams {
            pca: PcaPrepParams { fit_sample: 39, ..Default::default() },
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.field, "fit_sample");
        assert!(
            PcaKMeansDensity::new(PcaKMeansParams {
                pca: PcaPrepParams { fit_sample: 0, ..Default::default() },
                ..Default::default()
            })
            .is_ok()
        );
        assert!(
            PcaKMeansDensity::new(PcaKMeansParams {
                pca: PcaPrepParams { fit_sample: 40, ..Default::default() },
                ..Default::default()
            })
            .is_ok()
        );
    }

    #[test]
    fn model_is_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<PcaKMeansDensity>();
    }
}
