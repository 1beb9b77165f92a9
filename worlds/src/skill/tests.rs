//! Tests across the skill modules: worlds, teacher, metrics, registry.

use super::baxter::dist;
use super::ik::{IkParams, IkStatus, IkTarget, solve};
use super::metrics::{SkillMetrics, SkillMetricsParams, rmse_time_normalised};
use super::teacher::{SimulatedTeacher, Style, TeacherParams};
use super::*;
use alfd_framework::evaluator::Evaluator;
use alfd_framework::oracle::Oracle;
use alfd_framework::rng::stream;
use alfd_skill::{Segment, SkillAnswer, SkillDataset, SkillModel, SkillQuery, Trajectory};
use std::sync::OnceLock;

fn pick_place_scene() -> &'static Scene<Skill> {
    static S: OnceLock<Scene<Skill>> = OnceLock::new();
    S.get_or_init(|| {
        let p = PickPlaceVaryingParams::default();
        let plans = (0..p.instances).map(|i| p.plan(i)).collect();
        BaxterTaskWorld::build("t", "pick-place-varying", BaxterArm::default(), plans, 4, 0, 100.0, &p.arm.ik, None)
            .unwrap()
            .scene()
    })
}

fn write_scene() -> &'static Scene<Skill> {
    static S: OnceLock<Scene<Skill>> = OnceLock::new();
    S.get_or_init(|| write_world(&WriteParams { instances: 2, ..WriteParams::default() }).unwrap().scene())
}

fn kin(scene: &Scene<Skill>) -> &dyn Kinematics {
    scene.view.kinematics.as_deref().unwrap()
}

/// Index of the sample nearest to time `t`.
fn at(tr: &Trajectory, t: f64) -> usize {
    (0..tr.len()).min_by(|&a, &b| (tr.t[a] - t).abs().total_cmp(&(tr.t[b] - t).abs())).unwrap()
}

#[test]
fn ideal_motion_passes_through_every_key_state() {
    for scene in [pick_place_scene(), write_scene()] {
        for (ideal, keys) in scene.truth.ideal.iter().zip(&scene.truth.key_states) {
            assert!(keys.len() >= 5);
            for k in keys {
                let p = kin(scene).forward(ideal.sample(at(ideal, k.t_s)));
                assert!(dist(p, k.position) < 1e-3, "{}: {:?} vs {:?}", k.name, p, k.position);
            }
            // 100 Hz, continuous in joint space (no IK branch flips).
            for w in ideal.t.windows(2) {
                assert!(w[1] - w[0] <= 0.01 + 1e-9);
            }
            for i in 1..ideal.len() {
                let jump =
                    ideal.sample(i).iter().zip(ideal.sample(i - 1)).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                assert!(jump < 0.05, "joint jump {jump} rad at sample {i}");
            }
        }
    }
}

#[test]
fn varying_box_moves_5cm_in_x_per_instance() {
    let truth = &pick_place_scene().truth;
    let grasp = |i: usize| truth.key_states[i].iter().find(|k| k.name == "grasp").unwrap().position;
    for i in 1..4 {
        let (a, b) = (grasp(i - 1), grasp(i));
        assert!((b[0] - a[0] - 0.05).abs() < 1e-12 && a[1] == b[1] && a[2] == b[2]);
    }
    let place = |i: usize| truth.key_states[i].iter().find(|k| k.name == "place").unwrap().position;
    assert_eq!(place(0), place(3));
}

fn teacher(scene: &Scene<Skill>) -> SimulatedTeacher {
    SimulatedTeacher::new(TeacherParams::default(), scene).unwrap()
}

fn demos(t: &SimulatedTeacher, instance: usize, seed: u64) -> Vec<Trajectory> {
    let mut rng = stream(seed, "teacher", 0);
    (0..4).map(|_| t.demonstrate(instance, &mut rng).unwrap()).collect()
}

#[test]
fn demonstrations_differ_but_stay_close_and_do_the_task() {
    let scene = pick_place_scene();
    let t = teacher(scene);
    let ideal = &scene.truth.ideal[1];
    let ds = demos(&t, 1, 3);
    for (i, d) in ds.iter().enumerate() {
        let to_ideal = rmse_time_normalised(d, ideal).unwrap();
        assert!(to_ideal > 0.01 && to_ideal < 0.25, "demo {i}: {to_ideal} rad from M_Std");
        assert!((d.duration() / ideal.duration() - 1.0).abs() < 0.2);
        for e in ds.iter().skip(i + 1) {
            assert!(rmse_time_normalised(d, e).unwrap() > 0.01);
        }
        // Every demonstration reaches the key states of its own instance.
        let o = metrics::task_outcome(kin(scene), d, &scene.truth.key_states[1], 0.015, None);
        assert!(o.success, "demo {i} reached {}/{} key states", o.reached, o.total);
    }
}

#[test]
fn pick_place_demonstrations_of_every_instance_do_the_task() {
    let scene = pick_place_scene();
    let t = teacher(scene);
    let (mut ok, mut all) = (0, 0);
    for seed in 0..3 {
        for inst in 0..4 {
            let mut rng = stream(seed, "teacher", inst as u64);
            let d = t.demonstrate(inst, &mut rng).unwrap();
            let o = metrics::task_outcome(kin(scene), &d, &scene.truth.key_states[inst], 0.015, None);
            ok += usize::from(o.success);
            all += 1;
        }
    }
    assert!(ok == all, "{ok}/{all} demonstrations do the task");
}

#[test]
fn writing_demonstrations_write_the_digits() {
    let scene = write_scene();
    let t = teacher(scene);
    let m = SkillMetrics::new(SkillMetricsParams::default(), scene);
    for seed in 0..3 {
        for (i, d) in demos(&t, 0, seed).iter().enumerate() {
            let o = m.outcome(d).unwrap();
            assert!(o.success, "seed {seed} demo {i}: {o:?}");
        }
    }
}

#[test]
fn same_seed_same_demonstrations() {
    let t = teacher(pick_place_scene());
    assert_eq!(demos(&t, 0, 5), demos(&t, 0, 5));
    assert_ne!(demos(&t, 0, 5), demos(&t, 0, 6));
    let k =
        SimulatedTeacher::new(TeacherParams { style: Style::Keyboard, ..TeacherParams::default() }, pick_place_scene())
            .unwrap();
    let d = demos(&k, 0, 5);
    assert!(d[0].duration() > 1.1 * pick_place_scene().truth.ideal[0].duration());
}

/// The segments of M_Std between consecutive key states.
fn segments(scene: &Scene<Skill>, instance: usize) -> Vec<(f64, f64)> {
    let keys = &scene.truth.key_states[instance];
    let mut cuts: Vec<f64> = keys.iter().map(|k| k.t_s).collect();
    cuts.push(scene.truth.ideal[instance].duration());
    cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    cuts.windows(2).map(|w| (w[0], w[1])).collect()
}

#[test]
fn label_says_yes_on_ideal_segments() {
    for scene in [pick_place_scene(), write_scene()] {
        let t = teacher(scene);
        let ideal = &scene.truth.ideal[0];
        let segs = segments(scene, 0);
        assert!(segs.len() >= 5);
        for (a, b) in segs {
            assert!(t.label(0, a, b, ideal.duration(), &ideal.slice(a, b)).unwrap(), "segment [{a}, {b}]");
        }
    }
}

/// `tr` with every sample's end effector moved by `offset` (IK from each sample).
fn displaced(tr: &Trajectory, offset: [f64; 3]) -> Trajectory {
    let arm = BaxterArm::default();
    let mut out = tr.clone();
    for i in 0..tr.len() {
        let q: [f64; 7] = tr.sample(i).try_into().unwrap();
        let pose = arm.fk(&q);
        let target = IkTarget::Pose { position: std::array::from_fn(|k| pose.pos[k] + offset[k]), rotation: pose.rot };
        let s = solve(&arm, &target, &q, &IkParams::default());
        assert_eq!(s.status, IkStatus::Converged);
        out.data[i * 7..(i + 1) * 7].copy_from_slice(&s.q);
    }
    out
}

#[test]
fn label_says_no_when_the_segment_end_is_displaced_beyond_tolerance() {
    let scene = pick_place_scene();
    let t = teacher(scene);
    let ideal = &scene.truth.ideal[0];
    let keys = &scene.truth.key_states[0];
    let grasp = keys.iter().position(|k| k.name == "grasp").unwrap();
    let (a, b) = (keys[grasp - 1].t_s, keys[grasp].t_s);
    let seg = ideal.slice(a, b);
    assert!(t.label(0, a, b, ideal.duration(), &seg).unwrap());
    assert!(!t.label(0, a, b, ideal.duration(), &displaced(&seg, [0.02, 0.0, 0.0])).unwrap());
    // Within tolerance is still a yes.
    assert!(t.label(0, a, b, ideal.duration(), &displaced(&seg, [0.01, 0.0, 0.0])).unwrap());
    // Writing: a stroke moved 1.5 cm on the page strays from the ink.
    let w = write_scene();
    let tw = teacher(w);
    let wi = &w.truth.ideal[0];
    let wk = &w.truth.key_states[0];
    let (a, b) = (wk[1].t_s, wk[2].t_s);
    assert!(!tw.label(0, a, b, wi.duration(), &displaced(&wi.slice(a, b), [0.015, 0.0, 0.0])).unwrap());
}

/// M_Std played with everything after its first 40 % slowed down by 1.5x
/// (a learned motion's timing is not proportional to the ideal one), and the
/// warp `ideal time → executed time`.
fn slow_end(ideal: &Trajectory) -> (Trajectory, impl Fn(f64) -> f64) {
    let knee = 0.4 * ideal.duration();
    let warp = move |t: f64| if t < knee { t } else { knee + 1.5 * (t - knee) };
    let n = (warp(ideal.duration()) * 100.0).round() as usize + 1;
    let t: Vec<f64> = (0..n).map(|i| i as f64 / 100.0).collect();
    let unwarp = |te: f64| if te < knee { te } else { knee + (te - knee) / 1.5 };
    let data = t.iter().flat_map(|&te| ideal.interpolate(unwarp(te))).collect();
    (Trajectory { names: ideal.names.clone(), t, data }, warp)
}

#[test]
fn segments_are_located_by_task_state_not_by_phase_alone() {
    let scene = pick_place_scene();
    let ideal = &scene.truth.ideal[0];
    let (motion, warp) = slow_end(ideal);
    let keys = &scene.truth.key_states[0];
    let g = keys.iter().position(|k| k.name == "grasp").unwrap();
    // The executed approach-to-grasp subtask; by phase it maps well before the grasp.
    let (a, b) = (warp(keys[g - 1].t_s), warp(keys[g].t_s));
    assert!(b * ideal.duration() / motion.duration() < keys[g].t_s - 0.3);
    let seg = motion.slice(a, b);
    let q = SkillQuery::Correction {
        instance: 0,
        segment: Segment { start_s: a, end_s: b },
        motion_s: motion.duration(),
        executed: seg.clone(),
    };
    let end_of = |t: &SimulatedTeacher| {
        let SkillAnswer::Correction(c) = t.answer(&q, &mut stream(3, "c", 0)).unwrap() else { panic!() };
        dist(kin(scene).forward(c.sample(c.len() - 1)), keys[g].position)
    };
    let phase_only =
        SimulatedTeacher::new(TeacherParams { align_window_s: 0.0, ..TeacherParams::default() }, scene).unwrap();
    assert!(end_of(&phase_only) > 0.02, "by phase the correction stops short of the grasp");
    // Located by the arm's state, the segment is the approach-to-grasp subtask: redone to the grasp, judged right.
    let t = teacher(scene);
    assert!(end_of(&t) < 0.015);
    assert!(t.label(0, a, b, motion.duration(), &seg).unwrap());
    assert!(!t.label(0, a, b, motion.duration(), &displaced(&seg, [0.02, 0.0, 0.0])).unwrap());
}

#[test]
fn correction_starts_at_the_executed_state_and_ends_at_the_subtask_goal() {
    let scene = pick_place_scene();
    let t = teacher(scene);
    let ideal = &scene.truth.ideal[0];
    let keys = &scene.truth.key_states[0];
    let g = keys.iter().position(|k| k.name == "grasp").unwrap();
    let (a, b) = (keys[g - 1].t_s, keys[g].t_s);
    let executed = displaced(&ideal.slice(a, b), [0.05, 0.0, 0.0]);
    let mut rng = stream(1, "c", 0);
    let q = SkillQuery::Correction {
        instance: 0,
        segment: Segment { start_s: a, end_s: b },
        motion_s: ideal.duration(),
        executed: executed.clone(),
    };
    let SkillAnswer::Correction(c) = t.answer(&q, &mut rng).unwrap() else { panic!() };
    assert!((c.t[0] - a).abs() < 1e-12);
    for (x, y) in c.sample(0).iter().zip(executed.sample(0)) {
        assert!((x - y).abs() < 1e-12);
    }
    let end = kin(scene).forward(c.sample(c.len() - 1));
    assert!(dist(end, keys[g].position) < 0.015, "{end:?}");
    // A correction from the ideal state, spliced in, is judged right.
    let q = SkillQuery::Correction {
        instance: 0,
        segment: Segment { start_s: a, end_s: b },
        motion_s: ideal.duration(),
        executed: ideal.slice(a, b),
    };
    let SkillAnswer::Correction(c) = t.answer(&q, &mut rng).unwrap() else { panic!() };
    assert!(t.label(0, a, a + c.duration(), ideal.duration() + c.duration() - (b - a), &c).unwrap());
}

#[test]
fn metrics_are_zero_and_successful_on_m_std_and_fail_when_displaced() {
    for scene in [pick_place_scene(), write_scene()] {
        let m = SkillMetrics::new(SkillMetricsParams::default(), scene);
        let ideal = scene.truth.ideal[0].clone();
        let get = |v: &[alfd_framework::metrics::MetricValue], n: &str| v.iter().find(|x| x.name == n).unwrap().value;
        let model = SkillModel { motion: ideal.clone(), raw_average: None };
        let v = m.evaluate(&model, &SkillDataset::default()).unwrap();
        assert_eq!(get(&v, "rmse_joint_rad"), 0.0);
        assert_eq!(get(&v, "rmse_ee_m"), 0.0);
        assert_eq!(get(&v, "rmse_joint_dtw_rad"), 0.0);
        assert_eq!(get(&v, "rmse_ee_dtw_m"), 0.0);
        assert_eq!(get(&v, "success"), 1.0);
        assert_eq!(get(&v, "key_states_reached"), 1.0);
        let bad = SkillModel { motion: displaced(&ideal, [0.0, 0.02, 0.0]), raw_average: None };
        let v = m.evaluate(&bad, &SkillDataset::default()).unwrap();
        assert!(get(&v, "rmse_joint_rad") > 0.0);
        assert!((get(&v, "rmse_ee_m") - 0.02).abs() < 1e-3, "{}", get(&v, "rmse_ee_m"));
        // A constant 2 cm shift: DTW cannot align it away (it can only get
        // below 2 cm by pairing samples along the direction of motion).
        assert!(get(&v, "rmse_ee_dtw_m") > 0.01 && get(&v, "rmse_ee_dtw_m") <= 0.02 + 1e-6);
        assert!(get(&v, "rmse_joint_dtw_rad") > 0.0);
        assert_eq!(get(&v, "success"), 0.0);
        // Within tolerance: RMSE > 0 but still a success (pick-place; 5 mm).
        if scene.truth.surface.is_none() {
            let ok = SkillModel { motion: displaced(&ideal, [0.0, 0.005, 0.0]), raw_average: None };
            let v = m.evaluate(&ok, &SkillDataset::default()).unwrap();
            assert!(get(&v, "rmse_ee_m") > 0.004);
            assert_eq!(get(&v, "success"), 1.0);
        }
    }
}

#[test]
fn dtw_rmse_forgives_timing_that_time_normalisation_charges() {
    // M_Std replayed with a pause: the same path, different timing.
    let ideal = &pick_place_scene().truth.ideal[0];
    let n = ideal.len();
    let mut slow = ideal.clone();
    let hold: Vec<f64> = ideal.sample(n / 3).to_vec();
    let mut data = ideal.data[..(n / 3) * 7].to_vec();
    for _ in 0..200 {
        data.extend_from_slice(&hold);
    }
    data.extend_from_slice(&ideal.data[(n / 3) * 7..]);
    slow.t = (0..data.len() / 7).map(|i| i as f64 * 0.01).collect();
    slow.data = data;
    let tn = rmse_time_normalised(&slow, ideal).unwrap();
    let dtw = metrics::rmse_dtw(&slow, ideal).unwrap();
    assert!(tn > 0.01, "{tn}");
    assert!(dtw < 1e-12, "{dtw}");
    assert!(metrics::rmse_ee_dtw(kin(pick_place_scene()), &slow, ideal).unwrap() < 1e-9);
}

#[test]
fn figures_have_a_panel_per_joint_and_equal_aspect_paths() {
    let scene = pick_place_scene();
    let m = SkillMetrics::new(SkillMetricsParams::default(), scene);
    let t = teacher(scene);
    let data = SkillDataset { demos: demos(&t, 0, 1), ..SkillDataset::default() };
    let model = SkillModel { motion: scene.truth.ideal[0].clone(), raw_average: None };
    let figs = m.model_figures(&model, &data);
    let names: Vec<&str> = figs.iter().map(|f| f.name()).collect();
    assert_eq!(names, ["joints", "ee_path"]);
    let alfd_framework::figure::Figure::Chart(j) = &figs[0] else { panic!() };
    assert_eq!(j.panels.len(), 7);
    assert_eq!(j.panels[0].series.len(), 4 + 2);
    let alfd_framework::figure::Figure::Chart(e) = &figs[1] else { panic!() };
    assert!(e.panels.iter().all(|p| p.equal_aspect));
    // With a raw average: the average figure, raw and smoothed per joint.
    let model = SkillModel { raw_average: Some(scene.truth.ideal[0].clone()), ..model };
    let figs = m.model_figures(&model, &data);
    let names: Vec<&str> = figs.iter().map(|f| f.name()).collect();
    assert_eq!(names, ["joints", "average", "ee_path"]);
    let alfd_framework::figure::Figure::Chart(a) = &figs[1] else { panic!() };
    assert_eq!((a.panels.len(), a.panels[3].series.len()), (7, 2));
    let w = write_scene();
    let wf = SkillMetrics::new(SkillMetricsParams::default(), w).scene_figures();
    assert_eq!(wf.last().map(|f| f.name()), Some("page"));
}

#[test]
fn registry_builds_every_kind_from_defaults() {
    let mut reg = Registry::new();
    reg.add_domain(alfd_nav::Navigation::domain_plugins(Default::default(), "dijkstra")).unwrap();
    reg.add_domain(alfd_skill::Skill::domain_plugins(Default::default())).unwrap();
    register(&mut reg).unwrap();
    let s = reg.domain::<alfd_skill::Skill>().unwrap();
    for kind in ["baxter-pick-place", "baxter-pick-place-varying", "baxter-write"] {
        let e = s.worlds.get(kind).unwrap();
        let mut t = e.defaults().clone();
        t.insert("kind".into(), toml::Value::String(kind.into()));
        let spec = alfd_framework::config::PluginSpec::from_table(t);
        let w = s.worlds.build(&spec, &reg, "world").unwrap();
        let scene = w.generate(&(), &mut stream(0, "w", 0)).unwrap();
        assert_eq!(scene.view.instances, 4);
        let doc_fields: Vec<&str> = e.docs().iter().map(|d| d.0).collect();
        for k in e.defaults().keys() {
            assert!(doc_fields.contains(&k.as_str()), "{kind}: {k} undocumented");
        }
    }
    assert!(s.oracles.get("simulated-teacher").is_some() && s.oracles.get("recorded").is_some());
    assert!(s.evaluators.get("skill-metrics").is_some());
}

#[test]
fn unreachable_waypoint_is_a_config_error_naming_the_world() {
    let mut reg = Registry::new();
    reg.add_domain(alfd_nav::Navigation::domain_plugins(Default::default(), "dijkstra")).unwrap();
    reg.add_domain(alfd_skill::Skill::domain_plugins(Default::default())).unwrap();
    register(&mut reg).unwrap();
    let spec = alfd_framework::config::PluginSpec::from_table(
        toml::from_str("kind = 'baxter-pick-place'\nbox_end_m = [2.5, -0.7, -0.1]").unwrap(),
    );
    match reg.domain::<alfd_skill::Skill>().unwrap().worlds.build(&spec, &reg, "world") {
        Err(alfd_framework::error::ConfigError::InvalidValue { key, .. }) => assert_eq!(key, "world"),
        other => panic!("{:?}", other.err()),
    }
    let spec =
        alfd_framework::config::PluginSpec::from_table(toml::from_str("kind = 'baxter-write'\ntext = '4a'").unwrap());
    assert!(matches!(
        reg.domain::<alfd_skill::Skill>().unwrap().worlds.build(&spec, &reg, "world"),
        Err(alfd_framework::error::ConfigError::InvalidValue { .. })
    ));
}

#[test]
fn params_reject_bad_values() {
    let bad_pp = PickPlaceParams { carry_height_m: 0.05, ..PickPlaceParams::default() };
    assert_eq!(bad_pp.validate().unwrap_err().field, "carry_height_m");
    let nan = PickPlaceVaryingParams { speed_m_s: f64::NAN, ..PickPlaceVaryingParams::default() };
    assert!(nan.validate().is_err());
    let skew = WriteParams { page_up: [1.0, -0.5, 0.0], ..WriteParams::default() };
    assert_eq!(skew.validate().unwrap_err().field, "page_up");
    let t = TeacherParams { precision: Some(0.0), ..TeacherParams::default() };
    assert_eq!(t.validate().unwrap_err().field, "precision");
    let t = TeacherParams { noise_rad: Some(f64::NAN), ..TeacherParams::default() };
    assert!(t.validate().is_err());
    assert!(SkillMetricsParams { tolerance_m: 0.0, ..SkillMetricsParams::default() }.validate().is_err());
}

/// Test-only learner: the time-normalised mean of the demonstrations.
struct MeanDemo;
impl alfd_framework::learner::Learner<Skill> for MeanDemo {
    fn name(&self) -> &'static str {
        "mean-demo"
    }
    fn fit(
        &self,
        view: &SkillView,
        data: &SkillDataset,
        _rng: &mut StreamRng,
    ) -> Result<SkillModel, alfd_framework::error::PluginError> {
        let n = data.demos.iter().map(Trajectory::len).max().unwrap_or(2);
        let mut motion = Trajectory {
            names: view.names.clone(),
            t: (0..n).map(|i| i as f64 / view.rate_hz).collect(),
            data: vec![0.0; n * view.names.len()],
        };
        for d in &data.demos {
            let r = d.resample(n);
            for (a, b) in motion.data.iter_mut().zip(&r.data) {
                *a += b / data.demos.len() as f64;
            }
        }
        Ok(SkillModel { motion, raw_average: None })
    }
}

/// Test-only strategy: demonstrations of instances 0, 1, … in turn.
struct EachInstance(usize);
impl alfd_framework::query::QueryStrategy<Skill> for EachInstance {
    fn name(&self) -> &'static str {
        "each-instance"
    }
    fn select(
        &mut self,
        ctx: &alfd_framework::query::QueryContext<'_, Skill>,
        budget: usize,
        _rng: &mut StreamRng,
    ) -> Result<Vec<SkillQuery>, alfd_framework::error::PluginError> {
        let n = ctx.view.instances;
        let out = (0..budget).map(|k| SkillQuery::Demonstration { instance: (self.0 + k) % n }).collect();
        self.0 += budget;
        Ok(out)
    }
}

#[test]
fn a_whole_experiment_runs_through_the_loop_and_writes_figures() {
    let mut reg = Registry::new();
    reg.add_domain(alfd_nav::Navigation::domain_plugins(Default::default(), "dijkstra")).unwrap();
    reg.add_domain(alfd_skill::Skill::domain_plugins(alfd_framework::registry::DomainDefaults {
        oracle: "simulated-teacher",
        learner: "dba",
        evaluator: "skill-metrics",
    }))
    .unwrap();
    register(&mut reg).unwrap();
    reg.domain_mut::<Skill>()
        .unwrap()
        .learners
        .add("mean-demo", "test", |_: alfd_framework::params::NoParams, _| {
            Ok(Box::new(MeanDemo) as Box<dyn alfd_framework::learner::Learner<Skill>>)
        })
        .unwrap();
    reg.domain_mut::<Skill>()
        .unwrap()
        .strategies
        .add("each-instance", "test", |_: alfd_framework::params::NoParams, _| {
            Ok(Box::new(EachInstance(0)) as Box<dyn alfd_framework::query::QueryStrategy<Skill>>)
        })
        .unwrap();
    let text = r#"
name = "skill-smoke"
seed = 4
[world]
kind = "baxter-pick-place-varying"
[learner]
kind = "mean-demo"
[seed_set]
size = 4
strategy = { kind = "each-instance" }
[[arms]]
name = "passive"
rounds = 1
batch = 1
strategy = { kind = "each-instance" }
"#;
    let cfg = alfd_framework::config::ExperimentConfig::parse(text, "smoke.toml", &[]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let opts =
        alfd_framework::experiment::RunOptions { out: out.clone(), force: false, resume: false, progress: false };
    let r = alfd_framework::experiment::run(&cfg, &reg, &opts).unwrap();
    let metric = |name: &str, round: usize| {
        r.measurements.iter().find(|m| m.metric == name && m.round == round).map(|m| m.value).unwrap()
    };
    // The plain average of four demonstrations over a box moving 15 cm misses instance 0's box.
    assert!(metric("rmse_ee_m", 0) > 0.01);
    assert_eq!(metric("success", 0), 0.0);
    assert_eq!(metric("demonstrations", 1), 5.0);
    assert!(metric("demo_seconds", 0) > 40.0);
    for f in ["joints", "ee_path"] {
        assert!(out.join(format!("maps/rep0/passive/round1_{f}.png")).exists(), "{f}");
    }
}

#[test]
fn an_unasked_segment_is_unsafe_exactly_when_the_teacher_would_say_no() {
    // The stream design prices an unasked segment with the evaluator; it must
    // judge as the simulated teacher answers a label about the same segment.
    let scene = pick_place_scene();
    let t = teacher(scene);
    let eval = SkillMetrics::new(SkillMetricsParams::default(), scene);
    let (mut right, mut wrong) = (0, 0);
    for instance in 0..4 {
        // demonstrations of every box position, executed on the target's (instance 0)
        for demo in demos(&t, instance, 7 + instance as u64) {
            let dur = demo.duration();
            let t0 = demo.t[0];
            let cuts = [0.0, 0.21 * dur, 0.4 * dur, 0.55 * dur, 0.8 * dur, dur];
            for w in cuts.windows(2) {
                let segment = Segment { start_s: w[0], end_s: w[1] };
                let executed = demo.slice(t0 + w[0], t0 + w[1]);
                let label = t.label(0, w[0], w[1], dur, &executed).unwrap();
                let q = SkillQuery::Label { instance: 0, segment, motion_s: dur, executed };
                let model = SkillModel { motion: demo.clone(), raw_average: None };
                let done = eval.execute(&model, &q, 0.95).unwrap().expect("a world with kinematics executes");
                assert_eq!(done.unsafe_parts == 0, label, "instance {instance}, segment {w:?}: {done:?}");
                assert!(done.regret.is_finite() && done.regret >= 0.0);
                if label { right += 1 } else { wrong += 1 }
            }
        }
    }
    // both verdicts occur, so the agreement is not vacuous
    assert!(right >= 10 && wrong >= 5, "{right} right, {wrong} wrong");
    // a whole demonstration query executes the model motion on that instance
    let demo = demos(&t, 0, 3).remove(0);
    let model = SkillModel { motion: demo, raw_average: None };
    let whole = eval.execute(&model, &SkillQuery::Demonstration { instance: 0 }, 0.95).unwrap().unwrap();
    assert_eq!(whole.unsafe_parts, 0, "a demonstration of the target does the task: {whole:?}");
    let moved = demos(&t, 3, 3).remove(0);
    let off = SkillModel { motion: moved, raw_average: None };
    let miss = eval.execute(&off, &SkillQuery::Demonstration { instance: 0 }, 0.95).unwrap().unwrap();
    assert!(miss.unsafe_parts > 0 && miss.regret > whole.regret, "the box 15 cm away is missed: {miss:?}");
}
