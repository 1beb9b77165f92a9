//! DTW and DBA kernels on the peers' workloads (`shared/bench/peers/`):
//!
//! * `dtw/7d/1000x4000` — DTW cost of two 7-D sequences (peers: dtaidistance
//!   `dtw_ndim.distance_fast`, tslearn `dtw`, `c_ref.strip8`);
//! * `dtw_path/7d/1000x4000` — cost and warping path (peers: `warping_path_fast`,
//!   `tslearn dtw_path`, `c_ref.full_strip8`);
//! * `dtw/7d/1000x4000/{baseline,avx2,avx512}` — the same kernel forced to
//!   one instruction set (the gain of the run-time dispatch);
//! * `dba/4x2000x7/10it` and `dba/20x500x7/10it` — 10 DBA iterations from the
//!   longest / first sequence (as the peers start), on both cores and, with
//!   `/threads=1`, inside a one-thread rayon pool.
//!
//! Inputs are generated outside the timed closures with the shape of
//! `peerlib.joint_traj` (3 harmonics per joint, a smooth monotone time warp,
//! white noise). With `ALFD_PEERS_DATA=DIR` the exact peer inputs are read
//! instead: `DIR/dtw_a.f64`, `DIR/dtw_b.f64` (written by `dump_data.py`; the
//! bench then asserts the peers' check value) and, if present,
//! `DIR/dba4_{0..3}.f64`, `DIR/dba20_{0..19}.f64` (see `docs/perf/dtw.md`).

#![expect(missing_docs, reason = "criterion_group! generates an undocumented public function")]

use alfd_learners::dba::{DbaInit, DbaOptions, dba};
use alfd_learners::dtw::{Band, DtwWorkspace, Isa, dtw_cost};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

const D: usize = 7;

/// A warped noisy copy of one fixed smooth 7-joint motion, `n × 7` row-major.
fn joint_traj(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    let mut fixed = ChaCha8Rng::seed_from_u64(12345);
    let amp: Vec<f64> = (0..D * 3).map(|_| normal(&mut fixed)).collect();
    let phase: Vec<f64> = (0..D * 3).map(|_| fixed.gen_range(0.0..2.0 * PI)).collect();
    let k: Vec<f64> = (0..3).map(|_| rng.gen_range(-0.3..0.3)).collect();
    let tw: Vec<f64> = (0..n)
        .map(|s| {
            let u = if n > 1 { s as f64 / (n - 1) as f64 } else { 0.0 };
            u + (0..3).map(|i| k[i] * (PI * (i + 1) as f64 * u).sin() / (PI * (i + 1) as f64)).sum::<f64>()
        })
        .collect();
    let (lo, hi) = tw.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    let mut x = Vec::with_capacity(n * D);
    for &w in &tw {
        let w = (w - lo) / (hi - lo);
        for j in 0..D {
            let v: f64 =
                (0..3).map(|i| amp[j * 3 + i] * (2.0 * PI * (i + 1) as f64 * w + phase[j * 3 + i]).sin()).sum();
            x.push(v + 0.02 * normal(rng));
        }
    }
    x
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen_range(f64::EPSILON..1.0);
    let u2: f64 = rng.r#gen();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

fn read_f64(path: &PathBuf) -> Option<Vec<f64>> {
    let bytes = std::fs::read(path).ok()?;
    Some(bytes.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8-byte chunk"))).collect())
}

fn peers_dir() -> Option<PathBuf> {
    std::env::var_os("ALFD_PEERS_DATA").map(PathBuf::from)
}

/// The DTW pair and, when it is the peers' own data, their check value.
fn dtw_pair() -> (Vec<f64>, Vec<f64>, Option<f64>) {
    if let Some(dir) = peers_dir()
        && let (Some(a), Some(b)) = (read_f64(&dir.join("dtw_a.f64")), read_f64(&dir.join("dtw_b.f64")))
    {
        assert_eq!((a.len(), b.len()), (1000 * D, 4000 * D), "peer DTW files have the wrong size");
        return (a, b, Some(4.288545697));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    (joint_traj(&mut rng, 1000), joint_traj(&mut rng, 4000), None)
}

fn dba_set(prefix: &str, lens: &[usize], seed: u64) -> Vec<Vec<f64>> {
    if let Some(dir) = peers_dir() {
        let files: Option<Vec<Vec<f64>>> =
            (0..lens.len()).map(|i| read_f64(&dir.join(format!("{prefix}_{i}.f64")))).collect();
        if let Some(f) = files {
            assert!(f.iter().zip(lens).all(|(x, &n)| x.len() == n * D), "peer DBA files have the wrong size");
            return f;
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    lens.iter().map(|&n| joint_traj(&mut rng, n)).collect()
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
}

fn bench_dtw(c: &mut Criterion) {
    let (a, b, check) = dtw_pair();
    let mut ws = DtwWorkspace::new();
    let cost = ws.cost(&a, &b, D, Band::Full).expect("valid inputs");
    if let Some(want) = check {
        assert!((cost.sqrt() - want).abs() < 1e-8, "DTW distance {} != peers' {want}", cost.sqrt());
    }
    c.bench_function("dtw/7d/1000x4000", |bench| {
        bench.iter(|| ws.cost(black_box(&a), black_box(&b), D, Band::Full).expect("valid inputs"))
    });
    let mut path = Vec::new();
    let pc = ws.align(&a, &b, D, Band::Full, &mut path).expect("valid inputs");
    assert_eq!(pc, cost);
    c.bench_function("dtw_path/7d/1000x4000", |bench| {
        bench.iter(|| ws.align(black_box(&a), black_box(&b), D, Band::Full, &mut path).expect("valid inputs"))
    });
    for (name, isa) in [("baseline", Isa::Baseline), ("avx2", Isa::Avx2), ("avx512", Isa::Avx512)] {
        if !isa.supported() {
            continue;
        }
        let mut ws = DtwWorkspace::with_isa(isa);
        assert_eq!(ws.cost(&a, &b, D, Band::Full).expect("valid inputs"), cost);
        c.bench_function(&format!("dtw/7d/1000x4000/{name}"), |bench| {
            bench.iter(|| ws.cost(black_box(&a), black_box(&b), D, Band::Full).expect("valid inputs"))
        });
    }
}

fn bench_dba(c: &mut Criterion) {
    let opts = |init| DbaOptions { band: Band::Full, init, max_iter: 10, tolerance: 0.0 };
    let sets = [
        ("dba/4x2000x7/10it", dba_set("dba4", &[1500, 1800, 2200, 2500], 1), DbaInit::Longest),
        ("dba/20x500x7/10it", dba_set("dba20", &[500; 20], 2), DbaInit::First),
    ];
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a one-thread pool");
    for (id, set, init) in &sets {
        let views: Vec<&[f64]> = set.iter().map(Vec::as_slice).collect();
        let o = opts(*init);
        let r = dba(&views, D, &o).expect("valid inputs");
        assert_eq!(r.iterations, 10);
        assert!(r.costs.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-12)), "DBA cost rose: {:?}", r.costs);
        // Quality as the peers report it ("check"): sum of squared DTW
        // distances of the final average to the sequences.
        let quality: f64 = views.iter().map(|x| dtw_cost(&r.average, x, D, Band::Full).expect("valid inputs")).sum();
        eprintln!("{id}: sum of squared DTW of the final average = {quality:.6}");
        let r1 = one.install(|| dba(&views, D, &o)).expect("valid inputs");
        assert_eq!(r1.average, r.average, "thread count changed the result");
        c.bench_function(id, |bench| bench.iter(|| dba(black_box(&views), D, &o).expect("valid inputs")));
        c.bench_function(&format!("{id}/threads=1"), |bench| {
            bench.iter(|| one.install(|| dba(black_box(&views), D, &o)).expect("valid inputs"))
        });
    }
}

criterion_group! { name = benches; config = config(); targets = bench_dtw, bench_dba }
criterion_main!(benches);
