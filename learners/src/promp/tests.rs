//! The ProMP against direct references: least squares by QR, conditioning
//! in covariance form, identical demonstrations reproduced.

use super::*;
use alfd_framework::config::PluginSpec;
use alfd_framework::learner::Learner;
use alfd_framework::rng::stream;
use alfd_skill::{Segment, SkillDataset, SkillModel, SkillView, Trajectory};
use rand::Rng;

fn traj(names: &[&str], rate: f64, secs: f64, f: impl Fn(f64, usize) -> f64) -> Trajectory {
    let n = (secs * rate).round() as usize + 1;
    let t: Vec<f64> = (0..n).map(|i| i as f64 / rate).collect();
    let d = names.len();
    let data = t.iter().flat_map(|&s| (0..d).map(|k| f(s / secs, k)).collect::<Vec<_>>()).collect();
    Trajectory { names: names.iter().map(|s| s.to_string()).collect(), t, data }
}

/// Least squares by modified Gram–Schmidt QR of the augmented system
/// `[Φ; √λ I] w = [y; 0]`, an independent route to the ridge solution.
#[expect(clippy::needless_range_loop, reason = "the reference is written in the textbook's index form")]
fn ridge_by_qr(phi: &[Vec<f64>], y: &[f64], lambda: f64) -> Vec<f64> {
    let n = phi[0].len();
    let rows = phi.len() + n;
    let mut a: Vec<Vec<f64>> = (0..n)
        .map(|j| {
            let mut col: Vec<f64> = phi.iter().map(|r| r[j]).collect();
            col.extend((0..n).map(|i| if i == j { lambda.sqrt() } else { 0.0 }));
            col
        })
        .collect();
    let mut b: Vec<f64> = y.to_vec();
    b.extend(std::iter::repeat_n(0.0, n));
    let mut r = vec![vec![0.0; n]; n];
    for j in 0..n {
        for i in 0..j {
            let dot: f64 = (0..rows).map(|k| a[i][k] * a[j][k]).sum();
            r[i][j] = dot;
            for k in 0..rows {
                a[j][k] -= dot * a[i][k];
            }
        }
        let norm = (0..rows).map(|k| a[j][k] * a[j][k]).sum::<f64>().sqrt();
        r[j][j] = norm;
        for k in 0..rows {
            a[j][k] /= norm;
        }
    }
    let qtb: Vec<f64> = (0..n).map(|j| (0..rows).map(|k| a[j][k] * b[k]).sum()).collect();
    let mut w = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|k| r[i][k] * w[k]).sum();
        w[i] = (qtb[i] - s) / r[i][i];
    }
    w
}

/// Solves a small dense system by Gauss–Jordan elimination with partial pivoting.
#[expect(clippy::needless_range_loop, reason = "the reference is written in the textbook's index form")]
fn gauss_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs())).unwrap();
        a.swap(c, p);
        b.swap(c, p);
        for r in 0..n {
            if r != c {
                let f = a[r][c] / a[c][c];
                for k in c..n {
                    a[r][k] -= f * a[c][k];
                }
                b[r] -= f * b[c];
            }
        }
    }
    (0..n).map(|i| b[i] / a[i][i]).collect()
}

#[test]
fn weight_fit_matches_a_direct_least_squares_solve() {
    let params = PrompParams { basis: 12, ridge: 1e-3, ..Default::default() };
    let basis = Basis::of(&params);
    let mut rng = stream(19, "promp-ls", 0);
    let noise: Vec<f64> = (0..2 * 81).map(|_| rng.gen_range(-0.05..0.05)).collect();
    let demo = traj(&["a", "b"], 20.0, 4.0, |u, k| (3.0 * u + k as f64).sin() + u * u);
    let demo = Trajectory { data: demo.data.iter().zip(&noise).map(|(x, e)| x + e).collect(), ..demo };
    let w = fit_weights(&basis, &demo, params.ridge).unwrap();
    let phi: Vec<Vec<f64>> = demo
        .t
        .iter()
        .map(|&t| {
            let mut row = vec![0.0; basis.n];
            basis.eval(t / demo.duration(), &mut row);
            row
        })
        .collect();
    let lambda = params.ridge * demo.len() as f64;
    for k in 0..2 {
        let reference = ridge_by_qr(&phi, &demo.column(k), lambda);
        for (b, (x, r)) in w[k * basis.n..(k + 1) * basis.n].iter().zip(&reference).enumerate() {
            assert!((x - r).abs() < 1e-9, "dim {k} basis {b}: {x} vs {r}");
        }
    }
}

#[test]
fn basis_is_normalised_and_sums_to_one() {
    let basis = Basis::of(&PrompParams { basis: 7, width: 0.3, ..Default::default() });
    let mut phi = vec![0.0; 7];
    for i in 0..=20 {
        basis.eval(i as f64 / 20.0, &mut phi);
        assert!((phi.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(phi.iter().all(|&p| p >= 0.0));
    }
}

#[test]
fn identical_demonstrations_are_reproduced_with_the_prior_covariance() {
    let params = PrompParams { basis: 10, ridge: 1e-12, ..Default::default() };
    let basis = Basis::of(&params);
    // a demonstration inside the basis' span: y(z) = φ(z)·w*
    let star: Vec<f64> = (0..10).map(|b| (b as f64 * 0.7).cos()).collect();
    let demo = traj(&["q"], 50.0, 2.0, |u, _| {
        let mut phi = vec![0.0; 10];
        basis.eval(u, &mut phi);
        phi.iter().zip(&star).map(|(p, w)| p * w).sum()
    });
    let demos = vec![demo.clone(), demo.clone(), demo.clone()];
    let promp = Promp::fit(&params, &demos).unwrap();
    for (a, b) in promp.mean.iter().zip(&star) {
        assert!((a - b).abs() < 1e-4, "{a} vs {b}");
    }
    let m = promp.mean.len();
    for i in 0..m {
        for j in 0..m {
            let want = if i == j { params.prior_std * params.prior_std } else { 0.0 };
            assert!((promp.cov[i * m + j] - want).abs() < 1e-15);
        }
    }
    let data = SkillDataset { demos, ..Default::default() };
    let model = PrompSkill::new(params).unwrap().fit_dataset(50.0, &data).unwrap();
    assert_eq!(model.motion.t, demo.t);
    for (a, b) in model.motion.data.iter().zip(&demo.data) {
        assert!((a - b).abs() < 1e-4, "{a} vs {b}");
    }
}

#[test]
fn demonstrations_of_different_speeds_average_by_phase() {
    // the same shape at 2 s and 3 s: the mean lasts 2.5 s and has that shape
    let shape = |u: f64, _: usize| (std::f64::consts::PI * u).sin();
    let demos = vec![traj(&["q"], 40.0, 2.0, shape), traj(&["q"], 40.0, 3.0, shape)];
    let data = SkillDataset { demos, ..Default::default() };
    let model = PrompSkill::new(PrompParams::default()).unwrap().fit_dataset(40.0, &data).unwrap();
    assert!((model.motion.duration() - 2.5).abs() < 1e-9);
    for i in 0..model.motion.len() {
        let u = model.motion.t[i] / 2.5;
        assert!((model.motion.sample(i)[0] - shape(u, 0)).abs() < 5e-3, "at phase {u}");
    }
}

#[test]
fn conditioning_matches_the_covariance_form_and_passes_through_via_points() {
    let params = PrompParams { basis: 6, prior_std: 0.3, obs_std: 0.05, ..Default::default() };
    let mut rng = stream(19, "promp-cond", 0);
    let demos: Vec<Trajectory> = (0..4)
        .map(|_| {
            let (a, b): (f64, f64) = (rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
            traj(&["x", "y"], 25.0, 2.0, move |u, k| a * u + b * (k as f64 + 1.0) * (2.0 * u).sin())
        })
        .collect();
    let promp = Promp::fit(&params, &demos).unwrap();
    let obs = vec![(0.3, vec![0.5, -0.2]), (0.8, vec![-0.1, 0.4])];
    let post = promp.condition(&obs, params.obs_std).unwrap();
    // covariance form: μ + Σ Hᵀ (H Σ Hᵀ + σ² I)⁻¹ (y − H μ), H rows per (observation, dim)
    let (n, m) = (promp.basis.n, promp.mean.len());
    let mut h: Vec<Vec<f64>> = Vec::new();
    let mut y = Vec::new();
    for (z, v) in &obs {
        let mut phi = vec![0.0; n];
        promp.basis.eval(*z, &mut phi);
        for (k, vk) in v.iter().enumerate() {
            let mut row = vec![0.0; m];
            row[k * n..(k + 1) * n].copy_from_slice(&phi);
            h.push(row);
            y.push(*vk);
        }
    }
    let sig = |i: usize, j: usize| promp.cov[i * m + j];
    let sh: Vec<Vec<f64>> =
        (0..m).map(|i| h.iter().map(|r| (0..m).map(|j| sig(i, j) * r[j]).sum()).collect()).collect();
    let q = h.len();
    let s: Vec<Vec<f64>> = (0..q)
        .map(|a| {
            (0..q)
                .map(|b| {
                    let v: f64 = (0..m).map(|i| h[a][i] * sh[i][b]).sum();
                    v + if a == b { params.obs_std * params.obs_std } else { 0.0 }
                })
                .collect()
        })
        .collect();
    let resid: Vec<f64> = (0..q).map(|a| y[a] - (0..m).map(|i| h[a][i] * promp.mean[i]).sum::<f64>()).collect();
    let k = gauss_solve(s, resid);
    for i in 0..m {
        let want = promp.mean[i] + (0..q).map(|a| sh[i][a] * k[a]).sum::<f64>();
        assert!((post[i] - want).abs() < 1e-9, "weight {i}: {} vs {want}", post[i]);
    }
    // nearly noiseless observations: the conditioned mean passes through them
    let tight = promp.condition(&obs, 1e-4).unwrap();
    for (z, v) in &obs {
        let mut phi = vec![0.0; n];
        promp.basis.eval(*z, &mut phi);
        for (kk, vk) in v.iter().enumerate() {
            let at: f64 = phi.iter().zip(&tight[kk * n..(kk + 1) * n]).map(|(p, w)| p * w).sum();
            assert!((at - vk).abs() < 1e-5, "{at} vs {vk}");
        }
    }
}

#[test]
fn a_correction_pulls_the_motion_toward_it_inside_its_segment() {
    let demo = traj(&["q"], 50.0, 4.0, |u, _| u);
    let mut data = SkillDataset { demos: vec![demo.clone(), demo], ..Default::default() };
    let learner = PrompSkill::new(PrompParams::default()).unwrap();
    let before = learner.fit_dataset(50.0, &data).unwrap();
    // redo seconds 1..2 at +0.3 rad above the demonstrated ramp
    let mut corr = traj(&["q"], 50.0, 1.0, |u, _| 0.25 + 0.25 * u + 0.3);
    corr.t.iter_mut().for_each(|t| *t += 1.0);
    data.corrections.push((Segment { start_s: 1.0, end_s: 2.0 }, corr));
    let after = learner.fit_dataset(50.0, &data).unwrap();
    let at = |m: &SkillModel, s: f64| m.motion.interpolate(s)[0];
    assert!((at(&before, 1.5) - 0.375).abs() < 5e-3);
    assert!((at(&after, 1.5) - 0.675).abs() < 0.03, "{}", at(&after, 1.5));
    // far from the segment the motion stays near the demonstrations
    assert!((at(&after, 3.8) - at(&before, 3.8)).abs() < 0.03);
    assert_eq!(after.raw_average, before.raw_average);
}

#[test]
fn prior_errors_and_determinism() {
    let learner = PrompSkill::new(PrompParams::default()).unwrap();
    let view = SkillView {
        task: "t".into(),
        names: vec!["q".into()],
        rate_hz: 50.0,
        instances: 1,
        target_instance: 0,
        kinematics: None,
        units: None,
    };
    let prior = learner.fit(&view, &SkillDataset::default(), &mut stream(0, "fit", 0)).unwrap();
    assert!(prior.motion.is_empty() && prior.raw_average.is_none());
    let corr = traj(&["q"], 50.0, 1.0, |u, _| u);
    let only_corr =
        SkillDataset { corrections: vec![(Segment { start_s: 0.0, end_s: 1.0 }, corr)], ..Default::default() };
    assert!(matches!(learner.fit_dataset(50.0, &only_corr), Err(PrompError::NoDemonstrations)));
    let demo = traj(&["q"], 50.0, 2.0, |u, _| u * u);
    let data = SkillDataset { demos: vec![demo.clone()], ..Default::default() };
    assert!(matches!(learner.fit_dataset(0.0, &data), Err(PrompError::BadRate { .. })));
    let other = traj(&["p"], 50.0, 2.0, |u, _| u);
    let mixed = SkillDataset { demos: vec![demo.clone(), other], ..Default::default() };
    assert!(matches!(learner.fit_dataset(50.0, &mixed), Err(PrompError::Demo { index: 1, .. })));
    let bad_seg = SkillDataset {
        demos: vec![demo.clone()],
        corrections: vec![(Segment { start_s: 1.0, end_s: 1.0 }, traj(&["q"], 50.0, 1.0, |u, _| u))],
        ..Default::default()
    };
    assert!(matches!(learner.fit_dataset(50.0, &bad_seg), Err(PrompError::Correction { index: 0, .. })));
    let a = learner.fit(&view, &data, &mut stream(0, "fit", 0)).unwrap();
    let b = learner.fit(&view, &data, &mut stream(5, "x", 2)).unwrap();
    assert_eq!(a.motion, b.motion);
}

#[test]
fn registers_and_builds_from_defaults() {
    let mut reg = Registry::new();
    reg.add_domain(alfd_skill::Skill::domain_plugins(Default::default())).unwrap();
    register(&mut reg).unwrap();
    assert!(matches!(register(&mut reg), Err(RegistryError::Duplicate { .. })));
    let table = &reg.domain::<alfd_skill::Skill>().unwrap().learners;
    assert_eq!(table.get("promp").unwrap().defaults().get("basis").and_then(|v| v.as_integer()), Some(30));
    let spec = PluginSpec::from_table(toml::from_str("kind = 'promp'\nbasis = 8").unwrap());
    assert_eq!(table.build(&spec, &reg, "learner").unwrap().name(), "promp");
    let bad = PluginSpec::from_table(toml::from_str("kind = 'promp'\nbasis = 1").unwrap());
    assert!(matches!(table.build(&bad, &reg, "learner"), Err(ConfigError::InvalidValue { .. })));
}

#[test]
fn learner_is_send_sync() {
    fn check<T: Send + Sync>() {}
    check::<PrompSkill>();
    check::<PrompParams>();
}
