//! Tests of DBA and of the `dba` learner.

use super::*;
use crate::dtw::{Band, aligned_rmse, dtw_cost};
use alfd_framework::error::PluginError;
use alfd_framework::learner::Learner;
use alfd_framework::rng::stream;
use alfd_skill::{Segment, SkillDataset, SkillView, Trajectory};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// The clean shape, dimension `k` at normalised time `u`.
fn clean(u: f64, k: usize) -> f64 {
    (2.0 * PI * u + k as f64).sin() + 0.5 * (4.0 * PI * u + 2.0 * k as f64).cos()
}

/// A time-warped noisy copy of the clean shape: `n × d` row-major.
fn warped(n: usize, d: usize, noise: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let k: f64 = rng.gen_range(-0.6..0.6);
    let mut x = Vec::with_capacity(n * d);
    for i in 0..n {
        let u = i as f64 / (n - 1) as f64;
        let w = u + k * (PI * u).sin() / PI; // monotone: 1 + k cos(pi u) > 0
        for c in 0..d {
            x.push(clean(w, c) + noise * rng.gen_range(-1.0..1.0));
        }
    }
    x
}

fn set(lens: &[usize], d: usize, noise: f64, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    lens.iter().map(|&n| warped(n, d, noise, &mut rng)).collect()
}

fn views(s: &[Vec<f64>]) -> Vec<&[f64]> {
    s.iter().map(Vec::as_slice).collect()
}

fn opts(init: DbaInit, max_iter: usize) -> DbaOptions {
    DbaOptions { band: Band::Full, init, max_iter, tolerance: 0.0 }
}

#[test]
fn never_increases_summed_squared_dtw() {
    for seed in 0..6 {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        let d = rng.gen_range(1..6);
        let lens: Vec<usize> = (0..rng.gen_range(2..7)).map(|_| rng.gen_range(15..70)).collect();
        let s = set(&lens, d, 0.2, seed);
        let band = if seed % 2 == 0 { Band::Full } else { Band::Samples(8) };
        let r = dba(&views(&s), d, &DbaOptions { band, ..opts(DbaInit::Medoid, 12) }).unwrap();
        assert_eq!(r.iterations, 12);
        for w in r.costs.windows(2) {
            assert!(w[1] <= w[0] * (1.0 + 1e-12), "seed {seed}: {:?}", r.costs);
        }
        assert!(r.costs[r.costs.len() - 1] < r.costs[0], "seed {seed}: no progress {:?}", r.costs);
    }
}

#[test]
fn reported_costs_are_the_true_dtw_sums() {
    let s = set(&[40, 55, 47], 3, 0.1, 7);
    for k in 1..5 {
        let before = dba(&views(&s), 3, &opts(DbaInit::First, k)).unwrap();
        let after = dba(&views(&s), 3, &opts(DbaInit::First, k + 1)).unwrap();
        let truth: f64 = s.iter().map(|x| dtw_cost(&before.average, x, 3, Band::Full).unwrap()).sum();
        let got = after.costs[k];
        assert!((got - truth).abs() <= 1e-12 * truth, "iteration {k}: {got} vs {truth}");
    }
}

#[test]
fn recovers_the_common_shape() {
    let (n, d) = (120, 2);
    let s = set(&[120, 100, 140, 110, 130, 125], d, 0.25, 11);
    let r = dba(&views(&s), d, &opts(DbaInit::Medoid, 15)).unwrap();
    let traj = |data: Vec<f64>| Trajectory {
        names: vec!["x".into(), "y".into()],
        t: (0..data.len() / d).map(|i| i as f64).collect(),
        data,
    };
    let truth = traj((0..n).flat_map(|i| (0..d).map(move |c| clean(i as f64 / (n - 1) as f64, c))).collect());
    let avg_err = aligned_rmse(&traj(r.average.clone()), &truth, Band::Full).unwrap();
    let mut demo_err: Vec<f64> =
        s.iter().map(|x| aligned_rmse(&traj(x.clone()), &truth, Band::Full).unwrap()).collect();
    demo_err.sort_by(f64::total_cmp);
    let median = demo_err[demo_err.len() / 2];
    assert!(avg_err < 0.7 * median, "average {avg_err} vs median demo {median} ({demo_err:?})");
}

#[test]
fn each_init_starts_where_it_says() {
    let s = set(&[30, 50, 41, 50], 2, 0.3, 3);
    let v = views(&s);
    assert_eq!(dba(&v, 2, &opts(DbaInit::First, 1)).unwrap().init_index, 0);
    let longest = dba(&v, 2, &opts(DbaInit::Longest, 1)).unwrap();
    assert_eq!((longest.init_index, longest.len), (1, 50));
    // Medoid: brute force over the pairwise costs.
    let sums: Vec<f64> = (0..4)
        .map(|i| (0..4).filter(|&j| j != i).map(|j| dtw_cost(v[i], v[j], 2, Band::Full).unwrap()).sum())
        .collect();
    let want = (0..4).min_by(|&a, &b| sums[a].total_cmp(&sums[b])).unwrap();
    let r = dba(&v, 2, &opts(DbaInit::Medoid, 3)).unwrap();
    assert_eq!(r.init_index, want);
    assert_eq!(medoid(&v, 2, Band::Full).unwrap(), want);
    assert_eq!(r.len, s[want].len() / 2);
    // Zero iterations return the initial sequence itself.
    let r0 = dba(&v, 2, &opts(DbaInit::Medoid, 0)).unwrap();
    assert_eq!(r0.average, s[want]);
    assert!(r0.costs.is_empty());
}

#[test]
fn same_result_with_one_or_two_threads() {
    let s = set(&[60, 90, 75, 80, 66], 4, 0.2, 5);
    let v = views(&s);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| dba(&v, 4, &opts(DbaInit::Medoid, 6)).unwrap())
    };
    let (one, two, three) = (run(1), run(2), run(3));
    assert_eq!(one, two);
    assert_eq!(one, three);
}

#[test]
fn tolerance_stops_early() {
    let s = set(&[50, 60, 55], 2, 0.05, 9);
    let r = dba(&views(&s), 2, &DbaOptions { tolerance: 1e-3, ..opts(DbaInit::Medoid, 100) }).unwrap();
    assert!(r.converged && r.iterations < 100, "{} iterations", r.iterations);
    let n = r.costs.len();
    assert!(r.costs[n - 2] - r.costs[n - 1] <= 1e-3 * r.costs[n - 2]);
}

#[test]
fn dba_rejects_bad_inputs() {
    let a = [0.0, 1.0, 2.0, 3.0];
    assert_eq!(dba(&[], 2, &DbaOptions::default()), Err(DbaError::NoSequences));
    assert!(matches!(
        dba(&[&a, &a[..3]], 2, &DbaOptions::default()),
        Err(DbaError::Sequence { index: 1, source: crate::dtw::DtwError::Ragged { .. } })
    ));
    assert!(matches!(dba(&[&a], 0, &DbaOptions::default()), Err(DbaError::Sequence { index: 0, .. })));
    assert!(matches!(
        dba(&[&a], 2, &DbaOptions { tolerance: f64::NAN, ..DbaOptions::default() }),
        Err(DbaError::BadTolerance { .. })
    ));
}

// ---------------------------------------------------------------- learner

const RATE: f64 = 100.0;

fn names(d: usize) -> Vec<String> {
    (0..d).map(|k| format!("right_j{k}")).collect()
}

fn demo(data: Vec<f64>, d: usize, rate: f64) -> Trajectory {
    let n = data.len() / d;
    Trajectory { names: names(d), t: (0..n).map(|i| i as f64 / rate).collect(), data }
}

fn view(d: usize) -> SkillView {
    SkillView {
        task: "test".into(),
        names: names(d),
        rate_hz: RATE,
        instances: 4,
        target_instance: 0,
        kinematics: None,
        units: None,
    }
}

fn dataset(d: usize, seed: u64) -> SkillDataset {
    let s = set(&[200, 230, 180, 210], d, 0.05, seed);
    SkillDataset { demos: s.into_iter().map(|x| demo(x, d, RATE)).collect(), ..SkillDataset::default() }
}

fn fit(params: DbaParams, d: usize, data: &SkillDataset) -> Result<SkillModel, PluginError> {
    DbaSkill::new(params).unwrap().fit(&view(d), data, &mut stream(0, "fit", 0))
}

use alfd_skill::SkillModel;

#[test]
fn fits_any_dimension() {
    for d in [1, 2, 7] {
        let data = dataset(d, 21);
        // sigma = 3 samples: the shape's 1-s harmonic keeps 98 % of its amplitude
        let m = fit(DbaParams { smoothing_s: 0.03, ..DbaParams::default() }, d, &data).unwrap();
        let raw = m.raw_average.as_ref().unwrap();
        assert_eq!(m.motion.names, names(d));
        assert_eq!(m.motion.len(), raw.len());
        assert!((m.motion.t[1] - 0.01).abs() < 1e-12 && m.motion.t[0] == 0.0);
        assert!(m.motion.data.iter().all(|v| v.is_finite()));
        // Smoothing changed the raw average but kept the endpoints (point reflection).
        assert_ne!(m.motion.data, raw.data);
        for c in 0..d {
            assert!((m.motion.data[c] - raw.data[c]).abs() < 1e-12);
        }
        // The motion has the common shape.
        let n = m.motion.len();
        let truth =
            demo((0..n).flat_map(|i| (0..d).map(move |c| clean(i as f64 / (n - 1) as f64, c))).collect(), d, RATE);
        assert!(aligned_rmse(&m.motion, &truth, Band::Full).unwrap() < 0.05);
    }
}

#[test]
fn demos_at_another_rate_are_resampled() {
    let d = 2;
    let s = set(&[101, 121, 111], d, 0.02, 4);
    let data = SkillDataset { demos: s.into_iter().map(|x| demo(x, d, 50.0)).collect(), ..SkillDataset::default() };
    let initial = DbaParams { init: DbaInit::Longest, timing: DbaTiming::Initial, ..DbaParams::default() };
    let m = fit(initial, d, &data).unwrap();
    // The longest demo lasts 2.4 s: 241 samples at 100 Hz.
    assert_eq!(m.motion.len(), 241);
    assert!(is_sampled_at(&m.motion, RATE));
    // Aligned timing: the mean duration, (2.0 + 2.4 + 2.2) / 3 = 2.2 s.
    let m = fit(DbaParams { init: DbaInit::Longest, ..DbaParams::default() }, d, &data).unwrap();
    assert_eq!(m.motion.len(), 221);
    assert!(is_sampled_at(&m.motion, RATE));
}

/// The motion every time-warp test copies, at phase `s` in [0, 1].
fn phase_motion(s: f64) -> [f64; 2] {
    [(PI * s).sin(), s * s]
}

/// Time at phase `s` of a copy lasting `dur_s` with warp amplitude `a`
/// (|a| < 1 keeps it monotone).
fn warp_time(s: f64, dur_s: f64, a: f64) -> f64 {
    dur_s * (s + a * (2.0 * PI * s).sin() / (2.0 * PI))
}

/// The phase at which a monotone `time(phase)` reaches `t` (bisection).
fn phase_at(t: f64, time: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if time(mid) < t { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

/// A copy of [`phase_motion`] lasting `dur_s` with warp `a`, sampled at `RATE`.
fn warped_copy(dur_s: f64, a: f64) -> Trajectory {
    let n = (dur_s * RATE + 1e-9).floor() as usize + 1;
    let data = (0..n).flat_map(|i| phase_motion(phase_at(i as f64 / RATE, |s| warp_time(s, dur_s, a)))).collect();
    demo(data, 2, RATE)
}

/// Largest distance between `tr` and the motion timed by `time(phase)`,
/// computed directly (at each sample time, the phase that time reaches).
fn timing_error(tr: &Trajectory, time: impl Fn(f64) -> f64 + Copy) -> f64 {
    (0..tr.len())
        .map(|i| {
            let want = phase_motion(phase_at(tr.t[i], time));
            let got = tr.sample(i);
            ((got[0] - want[0]).powi(2) + (got[1] - want[1]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max)
}

#[test]
fn time_warped_copies_average_to_their_mean_timing() {
    // (durations, warp amplitudes) of two copies; the average's time at
    // phase s should be the mean of the copies' times at s.
    let cases: [([f64; 2], [f64; 2]); 3] =
        [([3.0, 1.5], [0.0, 0.0]), ([1.5, 3.0], [0.0, 0.0]), ([2.0, 2.8], [0.5, -0.5])];
    for (durs, warps) in cases {
        let data = SkillDataset {
            demos: vec![warped_copy(durs[0], warps[0]), warped_copy(durs[1], warps[1])],
            ..SkillDataset::default()
        };
        let mean_time = |s: f64| 0.5 * (warp_time(s, durs[0], warps[0]) + warp_time(s, durs[1], warps[1]));
        let fit_with = |timing| {
            let p = DbaParams { smoothing_s: 0.0, timing, ..DbaParams::default() };
            DbaSkill::new(p).unwrap().fit_dataset(RATE, &data).unwrap().motion
        };
        let aligned = fit_with(DbaTiming::Aligned);
        let mid = 0.5 * (durs[0] + durs[1]);
        assert!((aligned.duration() - mid).abs() <= 1.0 / RATE, "{durs:?}: lasts {} s, want {mid}", aligned.duration());
        let err = timing_error(&aligned, mean_time);
        assert!(err < 0.02, "{durs:?} {warps:?}: aligned timing off by {err}");
        // The medoid's clock (the first copy's, with two) keeps its timing instead.
        let initial = fit_with(DbaTiming::Initial);
        assert!((initial.duration() - durs[0]).abs() <= 1.0 / RATE);
        let err0 = timing_error(&initial, mean_time);
        assert!(err0 > 0.1, "{durs:?} {warps:?}: the initial clock is off by only {err0}");
    }
}

#[test]
fn corrections_are_spliced_in() {
    let d = 3;
    let mut data = dataset(d, 8);
    let params = DbaParams { smoothing_s: 0.0, ..DbaParams::default() };
    let base = fit(params.clone(), d, &data).unwrap().motion;
    // Redo [0.5, 1.3] s with an offset of +0.4 on every joint.
    let seg = Segment { start_s: 0.5, end_s: 1.3 };
    let corr =
        demo((0..81).flat_map(|i| base.sample(50 + i).iter().map(|v| v + 0.4).collect::<Vec<_>>()).collect(), d, RATE);
    data.corrections.push((seg, corr));
    let m = fit(params, d, &data).unwrap().motion;
    assert_eq!(m.len(), base.len());
    // Untouched before the segment and from its end + blend (0.2 s) on; the
    // offset is kept to the segment's end and fades out after it.
    for i in (0..50).chain(151..base.len()) {
        assert_eq!(m.sample(i), base.sample(i), "sample {i} moved");
    }
    for i in 75..=130 {
        for c in 0..d {
            assert!((m.sample(i)[c] - base.sample(i)[c] - 0.4).abs() < 1e-9, "sample {i}");
        }
    }
    let jump = |x: &Trajectory| {
        (1..x.len())
            .flat_map(|i| (0..d).map(move |c| (i, c)))
            .map(|(i, c)| (x.sample(i)[c] - x.sample(i - 1)[c]).abs())
            .fold(0.0, f64::max)
    };
    assert!(jump(&m) < jump(&base) + 0.4 * PI / 40.0 + 1e-9, "{} vs {}", jump(&m), jump(&base));
}

#[test]
fn same_data_same_model() {
    let data = dataset(7, 2);
    let a = fit(DbaParams::default(), 7, &data).unwrap();
    let b = fit(DbaParams::default(), 7, &data).unwrap();
    assert_eq!(a.motion, b.motion);
}

fn skill_err(data: &SkillDataset) -> DbaSkillError {
    DbaSkill::new(DbaParams::default()).unwrap().fit_dataset(RATE, data).unwrap_err()
}

#[test]
fn error_variants() {
    use TrajectoryError as T;
    assert_eq!(skill_err(&SkillDataset::default()), DbaSkillError::NoDemonstrations);
    // The prior of an empty training set is no motion; corrections without demonstrations are an error.
    let prior = fit(DbaParams::default(), 2, &SkillDataset::default()).unwrap();
    assert!(prior.motion.is_empty() && prior.raw_average.is_none());
    assert_eq!(prior.motion.dims(), 2);
    let mut only_corrections = SkillDataset::default();
    only_corrections.corrections.push((Segment { start_s: 0.0, end_s: 0.2 }, demo(vec![0.0; 20], 2, RATE)));
    assert!(matches!(fit(DbaParams::default(), 2, &only_corrections), Err(PluginError::Precondition { .. })));

    let mut data = dataset(2, 1);
    data.demos[2] = dataset(3, 1).demos[0].clone();
    assert!(matches!(
        skill_err(&data),
        DbaSkillError::Demo { index: 2, source: T::DimsMismatch { expected: 2, got: 3 } }
    ));

    let mut data = dataset(2, 1);
    data.demos[1].names[0] = "left_s0".into();
    assert!(matches!(skill_err(&data), DbaSkillError::Demo { index: 1, source: T::NamesMismatch { .. } }));

    let mut data = dataset(2, 1);
    data.demos[3] = demo(vec![0.0, 1.0], 2, RATE);
    assert!(matches!(skill_err(&data), DbaSkillError::Demo { index: 3, source: T::TooFewSamples { len: 1 } }));

    let mut data = dataset(2, 1);
    data.demos[0].data[5] = f64::INFINITY;
    assert!(matches!(skill_err(&data), DbaSkillError::Demo { index: 0, source: T::NonFinite { sample: 2, dim: 1 } }));

    let mut data = dataset(2, 1);
    data.corrections.push((Segment { start_s: 0.5, end_s: 0.2 }, demo(vec![0.0; 20], 2, RATE)));
    assert!(matches!(skill_err(&data), DbaSkillError::Correction { index: 0, source: SpliceError::BadSegment { .. } }));

    let mut data = dataset(2, 1);
    data.corrections.push((Segment { start_s: 0.2, end_s: 0.5 }, demo(vec![0.0; 30], 3, RATE)));
    assert!(matches!(
        skill_err(&data),
        DbaSkillError::Correction { index: 0, source: SpliceError::Correction(T::DimsMismatch { .. }) }
    ));

    let learner = DbaSkill::new(DbaParams::default()).unwrap();
    assert!(matches!(learner.fit_dataset(0.0, &dataset(2, 1)), Err(DbaSkillError::BadRate { .. })));
    assert!(matches!(learner.fit_dataset(f64::NAN, &dataset(2, 1)), Err(DbaSkillError::BadRate { .. })));
    assert_eq!(DbaSkill::new(DbaParams { max_iter: 0, ..DbaParams::default() }).unwrap_err().field, "max_iter");
}

#[test]
fn registers_and_builds_from_defaults() {
    use alfd_framework::config::PluginSpec;
    use alfd_framework::registry::Registry;
    let mut reg = Registry::new();
    reg.add_domain(alfd_nav::Navigation::domain_plugins(Default::default(), "dijkstra")).unwrap();
    reg.add_domain(alfd_skill::Skill::domain_plugins(Default::default())).unwrap();
    register(&mut reg).unwrap();
    assert!(matches!(register(&mut reg), Err(RegistryError::Duplicate { .. })));
    let entry = reg.domain::<alfd_skill::Skill>().unwrap().learners.get("dba").unwrap();
    let mut table = entry.defaults().clone();
    table.insert("kind".into(), toml::Value::String("dba".into()));
    let learner = reg
        .domain::<alfd_skill::Skill>()
        .unwrap()
        .learners
        .build(&PluginSpec::from_table(table.clone()), &reg, "learner")
        .unwrap();
    assert_eq!(learner.name(), "dba");
    table.insert("init".into(), toml::Value::String("mean".into()));
    assert!(
        reg.domain::<alfd_skill::Skill>()
            .unwrap()
            .learners
            .build(&PluginSpec::from_table(table.clone()), &reg, "learner")
            .is_err()
    );
    table.insert("init".into(), toml::Value::String("first".into()));
    table.insert("band".into(), toml::Value::Float(-2.0));
    assert!(matches!(
        reg.domain::<alfd_skill::Skill>().unwrap().learners.build(&PluginSpec::from_table(table), &reg, "learner"),
        Err(ConfigError::InvalidValue { .. })
    ));
}

#[test]
fn learner_is_send_sync() {
    fn check<T: Send + Sync>() {}
    check::<DbaSkill>();
}
