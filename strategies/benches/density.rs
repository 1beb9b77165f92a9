//! Density-model kernels (docs/perf/density.md has the numbers and the peer
//! commands):
//!
//! * `density/pca_kmeans_fit/1000000x30` — `pca-kmeans` fit on the peers'
//!   `pca_matrix` shape (rank-6 signal + 0.1 noise, 30-D): PCA 30→3, K = 40,
//!   k-means++, exactly 100 Lloyd iterations (tolerance 0), no subsample;
//! * `density/score/1000000x30` — novelty of all 1 M vectors with that model;
//! * `density/lloyd/1000000x3` — Lloyd alone on the peers' `kmeans_points`
//!   (40 overlapping blobs), init = the first 40 points, 100 iterations: the
//!   protocol of scikit-learn's `kmeans_lloyd` line and of `kmeans_ref.c`.
//!   Set `ALFD_KMEANS_PTS` to the `kmeans_pts.f64` written by the peers'
//!   `dump_data.py` to run on their exact points; else the same shape is
//!   generated here;
//! * `density/kmeans_pp/1000000x3` — k-means++ seeding alone (K = 40);
//! * `density/pca/1000000x30` — the PCA fit alone;
//! * `density/gmm_fit/20000x10` and `density/linfa_gmm_fit/20000x10` — our
//!   diagonal `gmm` and linfa-clustering's full-covariance `linfa-gmm`, each
//!   with its defaults (8 components, PCA 10→3) on the same 20 000 vectors
//!   (4 anisotropic blobs); printed once: how far their novelty rankings of
//!   5 000 held-out vectors (with an unseen blob) agree;
//! * with `ALFD_BENCH_LINFA=1`: `density/linfa_kmeans/100000x3` and
//!   `density/lloyd/100000x3` — linfa-clustering 0.8.1's KMeans and ours on
//!   the first 100 000 of those points, same init and iteration count; and
//!   `density/linfa_pca/10000x30` vs `density/pca/10000x30` — linfa-reduction's
//!   PCA (LOBPCG) and ours on 10 000 rows of the `pca_matrix` data (linfa's
//!   panic, if it still does, is caught and printed).

#![expect(missing_docs, reason = "criterion_group! generates an undocumented function")]

use alfd_framework::density::{DensityModel, Samples};
use alfd_framework::rng::stream;
use alfd_strategies::density::kmeans::{self, SoaPoints};
use alfd_strategies::density::{
    GmmDensity, GmmParams, LinfaGmmDensity, LinfaGmmParams, Pca, PcaKMeansDensity, PcaKMeansParams, PcaPrepParams,
};
use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use std::hint::black_box;
use std::sync::OnceLock;
use std::time::Duration;

const N: usize = 1_000_000;
const ROWS_PER_STREAM: usize = 10_000;

/// `n × d` f32: a rank-`rank` signal `z W` (z, W standard normal) plus 0.1
/// isotropic noise — the shape of the peers' `pca_matrix` (own generator).
fn pca_matrix(n: usize, d: usize, rank: usize) -> Vec<f32> {
    let mut wr = stream(0, "bench/pca_matrix/w", 0);
    let w: Vec<f64> = (0..rank * d).map(|_| StandardNormal.sample(&mut wr)).collect();
    let mut out = vec![0.0f32; n * d];
    out.par_chunks_mut(ROWS_PER_STREAM * d).enumerate().for_each(|(c, block)| {
        let mut rng = stream(0, "bench/pca_matrix/rows", c as u64);
        let mut z = vec![0.0f64; rank];
        for row in block.chunks_exact_mut(d) {
            z.iter_mut().for_each(|v| *v = StandardNormal.sample(&mut rng));
            for (j, x) in row.iter_mut().enumerate() {
                let s: f64 = (0..rank).map(|r| z[r] * w[r * d + j]).sum();
                let e: f64 = StandardNormal.sample(&mut rng);
                *x = (s + 0.1 * e) as f32;
            }
        }
    });
    out
}

/// The peers' `kmeans_points` shape: 40 blobs (sd 0.25) in [-1, 1]³, row-major f64.
fn kmeans_points(n: usize, k: usize) -> Vec<f64> {
    if let Ok(path) = std::env::var("ALFD_KMEANS_PTS") {
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("ALFD_KMEANS_PTS={path}: {e}"));
        assert!(bytes.len() >= n * 3 * 8, "{path}: need {n} x 3 little-endian f64");
        return bytes.chunks_exact(8).take(n * 3).map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))).collect();
    }
    let mut rng = stream(0, "bench/kmeans_points", 0);
    let centres: Vec<f64> = (0..k * 3).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let mut out = Vec::with_capacity(n * 3);
    for _ in 0..n {
        let q = rng.gen_range(0..k);
        for e in 0..3 {
            let z: f64 = StandardNormal.sample(&mut rng);
            out.push(centres[q * 3 + e] + 0.25 * z);
        }
    }
    out
}

fn fit_params() -> PcaKMeansParams {
    PcaKMeansParams {
        pca: PcaPrepParams { dims: 3, fit_sample: 0, whiten: false },
        clusters: 40,
        max_iter: 100,
        tolerance: 0.0,
    }
}

/// The 30-D data, loaded or generated once when a bench that needs it runs:
/// `ALFD_PCA_MATRIX` may name the peers' exact matrix as raw little-endian
/// f64 (`density_sklearn.py --dump PATH` writes it).
fn matrix() -> &'static [f32] {
    static X: OnceLock<Vec<f32>> = OnceLock::new();
    X.get_or_init(|| match std::env::var("ALFD_PCA_MATRIX") {
        Ok(path) => {
            let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("ALFD_PCA_MATRIX={path}: {e}"));
            assert!(bytes.len() == N * 30 * 8, "{path}: need {N} x 30 little-endian f64");
            bytes.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")) as f32).collect()
        }
        Err(_) => pca_matrix(N, 30, 6),
    })
}

/// Process CPU time (user + system, all threads) in seconds, from
/// `/proc/self/stat` (clock ticks of 1/100 s); `None` where unavailable.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // fields 14 and 15 of the file (utime, stime) are 12 and 13 after the name
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Times `routine` by wall clock, or by process CPU time when
/// `ALFD_BENCH_CPU=1` (for measuring on a machine shared with other jobs:
/// CPU seconds are far less sensitive to the other jobs than wall seconds).
fn timed<R>(b: &mut criterion::Bencher<'_>, mut routine: impl FnMut() -> R) {
    if std::env::var("ALFD_BENCH_CPU").is_ok_and(|v| v == "1") {
        b.iter_custom(|iters| {
            let t0 = cpu_seconds().expect("/proc/self/stat");
            for _ in 0..iters {
                black_box(routine());
            }
            Duration::from_secs_f64(cpu_seconds().expect("/proc/self/stat") - t0)
        })
    } else {
        b.iter(routine)
    }
}

/// The 3-D points, loaded or generated once.
fn points() -> &'static (Vec<f64>, SoaPoints) {
    static P: OnceLock<(Vec<f64>, SoaPoints)> = OnceLock::new();
    P.get_or_init(|| {
        let pts = kmeans_points(N, 40);
        let soa = SoaPoints::from_rows_f64(&pts, 3);
        (pts, soa)
    })
}

/// The first 40 points: the init of the peers' Lloyd protocol.
fn first_40(soa: &SoaPoints) -> Vec<f64> {
    (0..40).flat_map(|i| soa.point(i)).map(f64::from).collect()
}

/// The benchmark's fitted model (fitted once), with its checks.
fn fitted_model() -> &'static PcaKMeansDensity {
    static M: OnceLock<PcaKMeansDensity> = OnceLock::new();
    M.get_or_init(|| {
        let samples = Samples::new(matrix(), 30);
        let mut model = PcaKMeansDensity::new(fit_params()).expect("valid params");
        model.fit(samples, &mut stream(0, "bench/fit", 0)).expect("fit");
        let r = model.report().expect("fitted").clone();
        eprintln!(
            "pca_kmeans_fit: {} Lloyd iterations, check (final inertia) {:.3}, explained variance {:?}",
            r.lloyd.iterations,
            r.lloyd.final_inertia,
            model.pca().expect("fitted").explained_variance()
        );
        let mut out = vec![0.0f64; N];
        model.score_many(samples, &mut out);
        // Mean novelty of the fit data = mean squared distance to the nearest centre.
        let total: f64 = out.iter().sum();
        let rel = (total - r.lloyd.final_inertia).abs() / r.lloyd.final_inertia;
        assert!(rel < 1e-3, "score/fit inertia mismatch {rel}");
        eprintln!("score/1000000x30: check (mean novelty) {:.6}", total / N as f64);
        model
    })
}

/// 20 000 fit vectors (4 anisotropic blobs, 10-D) and 5 000 held-out ones:
/// 4 000 from the same blobs, then 1 000 from an unseen fifth blob.
fn gmm_data() -> (&'static [f32], &'static [f32]) {
    static DATA: OnceLock<(Vec<f32>, Vec<f32>)> = OnceLock::new();
    let (a, b) = DATA.get_or_init(|| {
        let d = 10;
        let centre = |k: usize, j: usize| {
            if j == k {
                6.0
            } else if j == (k + 1) % d {
                -3.0
            } else {
                0.0
            }
        };
        let draw = |n: usize, blobs: &[usize], name: &str| {
            let mut rng = stream(0, name, 0);
            let mut out = Vec::with_capacity(n * d);
            for i in 0..n {
                let k = blobs[i % blobs.len()];
                for j in 0..d {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    // per-blob, per-axis spread: anisotropic clusters
                    let sd = 0.3 + 0.25 * ((k + j) % 4) as f64;
                    out.push((centre(k, j) + sd * z) as f32);
                }
            }
            out
        };
        let fit = draw(20_000, &[0, 1, 2, 3], "bench/gmm/fit");
        let mut held = draw(4000, &[0, 1, 2, 3], "bench/gmm/held");
        held.extend(draw(1000, &[6], "bench/gmm/unseen"));
        (fit, held)
    });
    (a, b)
}

/// Spearman rank correlation (average ranks for ties).
fn spearman(a: &[f64], b: &[f64]) -> f64 {
    let ranks = |v: &[f64]| {
        let mut idx: Vec<usize> = (0..v.len()).collect();
        idx.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
        let mut r = vec![0.0; v.len()];
        let mut i = 0;
        while i < idx.len() {
            let mut j = i;
            while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
                j += 1;
            }
            for &k in &idx[i..=j] {
                r[k] = (i + j) as f64 / 2.0;
            }
            i = j + 1;
        }
        r
    };
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len() as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = ra.iter().map(|x| (x - ma) * (x - ma)).sum();
    let vb: f64 = rb.iter().map(|y| (y - mb) * (y - mb)).sum();
    cov / (va * vb).sqrt()
}

fn bench(c: &mut Criterion) {
    let d = 30;
    let mut g = c.benchmark_group("density");
    g.sample_size(10).sampling_mode(SamplingMode::Flat).warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(15));

    // Setup sits inside each bench closure (untimed, before `iter`), so a
    // filtered run builds only the data it needs.
    g.bench_function("pca_kmeans_fit/1000000x30", |b| {
        let samples = Samples::new(matrix(), d);
        timed(b, || {
            let mut m = PcaKMeansDensity::new(fit_params()).expect("valid params");
            m.fit(samples, &mut stream(0, "bench/fit", 0)).expect("fit");
            let r = m.report().expect("fitted");
            assert!(r.lloyd.iterations == 100 || r.lloyd.converged);
            assert_eq!(r.fit_rows, N);
            black_box(m)
        })
    });

    g.bench_function("score/1000000x30", |b| {
        let samples = Samples::new(matrix(), d);
        let model = fitted_model();
        let mut out = vec![0.0f64; N];
        timed(b, || {
            model.score_many(samples, &mut out);
            black_box(&out);
        })
    });

    g.bench_function("pca/1000000x30", |b| {
        let samples = Samples::new(matrix(), d);
        timed(b, || black_box(Pca::fit(samples, 3, false).expect("pca")));
    });

    g.bench_function("lloyd/1000000x3", |b| {
        let (_, soa) = points();
        let first = first_40(soa);
        static CHECK: std::sync::Once = std::sync::Once::new();
        CHECK.call_once(|| {
            let r = kmeans::lloyd(soa, &mut first.clone(), 100, 0.0);
            eprintln!("lloyd/1000000x3: check (final inertia) {:.3}", r.final_inertia);
        });
        timed(b, || {
            let mut c = first.clone();
            let r = kmeans::lloyd(soa, &mut c, 100, 0.0);
            assert_eq!(r.iterations, 100);
            r
        })
    });

    g.bench_function("kmeans_pp/1000000x3", |b| {
        let (_, soa) = points();
        timed(b, || black_box(kmeans::kmeans_plus_plus(soa, 40, &mut stream(0, "bench/pp", 0))))
    });

    {
        let (fit, held) = gmm_data();
        let fit_s = Samples::new(fit, 10);
        let fit_ours = || {
            let mut m = GmmDensity::new(GmmParams { components: 8, ..Default::default() }).expect("valid");
            m.fit(fit_s, &mut stream(0, "bench/gmm", 0)).expect("gmm fit");
            m
        };
        let fit_linfa = || {
            let mut m = LinfaGmmDensity::new(LinfaGmmParams { components: 8, ..Default::default() }).expect("valid");
            m.fit(fit_s, &mut stream(0, "bench/gmm", 0)).expect("linfa-gmm fit");
            m
        };
        static AGREE: std::sync::Once = std::sync::Once::new();
        AGREE.call_once(|| {
            let score = |m: &dyn DensityModel| {
                let mut out = vec![0.0; held.len() / 10];
                m.score_many(Samples::new(held, 10), &mut out);
                out
            };
            let (a, b) = (score(&fit_ours()), score(&fit_linfa()));
            let rho = spearman(&a, &b);
            // the unseen blob is the last 1000 held-out vectors: both must rank it most novel
            let top = |v: &[f64]| {
                let mut idx: Vec<usize> = (0..v.len()).collect();
                idx.sort_by(|&i, &j| v[j].total_cmp(&v[i]));
                idx[..1000].iter().filter(|&&i| i >= v.len() - 1000).count()
            };
            let (ta, tb) = (top(&a), top(&b));
            assert!(rho > 0.5 && ta > 900 && tb > 900, "gmm vs linfa-gmm: spearman {rho}, unseen in top 1000: {ta} / {tb}");
            eprintln!("gmm vs linfa-gmm on 5000 held-out vectors: spearman {rho:.3}; unseen blob in the top 1000: gmm {ta}, linfa-gmm {tb}");
        });
        g.bench_function("gmm_fit/20000x10", |b| timed(b, || black_box(fit_ours())));
        g.bench_function("linfa_gmm_fit/20000x10", |b| timed(b, || black_box(fit_linfa())));
    }

    if std::env::var("ALFD_BENCH_LINFA").is_ok_and(|v| v == "1") {
        use linfa::prelude::*;
        use linfa_clustering::{KMeans, KMeansInit};
        let m = 100_000;
        g.bench_function("linfa_kmeans/100000x3", |b| {
            let (pts, _) = points();
            let arr = ndarray::Array2::from_shape_vec((m, 3), pts[..m * 3].to_vec()).expect("shape");
            let data = DatasetBase::from(arr.clone());
            let init = arr.slice(ndarray::s![0..40, ..]).to_owned();
            timed(b, || {
                let model = KMeans::params_with_rng(40, stream(0, "bench/linfa", 0))
                    .init_method(KMeansInit::Precomputed(init.clone()))
                    .n_runs(1)
                    .max_n_iterations(100)
                    .tolerance(1e-300)
                    .fit(&data)
                    .expect("linfa kmeans");
                black_box(model)
            })
        });
        g.bench_function("lloyd/100000x3", |b| {
            let (pts, soa) = points();
            let small = SoaPoints::from_rows_f64(&pts[..m * 3], 3);
            let first = first_40(soa);
            timed(b, || {
                let mut c = first.clone();
                black_box(kmeans::lloyd(&small, &mut c, 100, 0.0))
            })
        });
        let rows = 10_000;
        let sub = &matrix()[..rows * d];
        let outcome = std::panic::catch_unwind(|| {
            let arr = ndarray::Array2::from_shape_fn((rows, d), |(i, j)| f64::from(sub[i * d + j]));
            linfa_reduction::Pca::params(3).fit(&DatasetBase::from(arr)).map(|_| ())
        });
        match outcome {
            Ok(Ok(())) => {
                g.bench_function("linfa_pca/10000x30", |b| {
                    let arr = ndarray::Array2::from_shape_fn((rows, d), |(i, j)| f64::from(sub[i * d + j]));
                    let data = DatasetBase::from(arr);
                    timed(b, || black_box(linfa_reduction::Pca::params(3).fit(&data).expect("linfa pca")))
                });
            }
            Ok(Err(e)) => eprintln!("linfa_pca/10000x30: linfa-reduction returned an error: {e}"),
            Err(p) => eprintln!(
                "linfa_pca/10000x30: linfa-reduction panicked: {}",
                p.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default()
            ),
        }
        g.bench_function("pca/10000x30", |b| {
            let samples = Samples::new(sub, d);
            timed(b, || black_box(Pca::fit(samples, 3, false).expect("pca")));
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
