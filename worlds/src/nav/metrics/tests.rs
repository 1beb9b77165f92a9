//! Tests of `navigation-metrics`.

use super::*;
use crate::nav::expert::{OptimalExpert, OptimalExpertParams};
use crate::nav::synthetic::{SyntheticTerrain, SyntheticTerrainParams};
use alfd_framework::domain::Domain;
use alfd_framework::learner::Learner;
use alfd_nav::grid::Shape;
use alfd_nav::planner::Planner;
use alfd_nav::test_utils::{ConstantLearner, PlanningOracle, SimpleDijkstra, two_terrain_cost, two_terrain_scene};

fn params(pairs: usize) -> NavigationMetricsParams {
    NavigationMetricsParams { validation_pairs: pairs, ..Default::default() }
}

fn model_of(cost: CostGrid) -> NavModel {
    let cost = Arc::new(cost);
    NavModel { initial: Arc::clone(&cost), cost, encountered: Arc::new(Vec::new()), diagnostics: Vec::new() }
}

fn value(v: &[MetricValue], name: &str) -> f64 {
    v.iter().find(|m| m.name == name).unwrap_or_else(|| panic!("no metric {name}")).value
}

fn terrain_scene(size: usize, seed: u64) -> Scene<Navigation> {
    SyntheticTerrain::new(SyntheticTerrainParams { size, ..Default::default() })
        .scene(Arc::new(SimpleDijkstra), seed)
        .unwrap()
}

#[test]
fn true_cost_scores_perfectly_with_a_perfect_expert() {
    let scene = terrain_scene(80, 3);
    let expert = OptimalExpert::new(&scene, &OptimalExpertParams::default()).unwrap();
    let eval = NavigationMetrics::new(&scene, &expert, &params(12), &mut stream(1, "eval", 0)).unwrap();
    let truth = expert.reference().unwrap().clone();
    let v = eval.evaluate(&model_of(truth), &NavDataset::default()).unwrap();
    let names: Vec<&str> = v.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["cost_ratio_mean", "cost_ratio_median", "regret_mean", "path_agreement"]);
    assert!((value(&v, "cost_ratio_mean") - 1.0).abs() < 1e-9);
    assert!((value(&v, "cost_ratio_median") - 1.0).abs() < 1e-9);
    assert!((value(&v, "regret_mean") - 1.0).abs() < 1e-9);
    assert!((value(&v, "path_agreement") - 1.0).abs() < 1e-12);
    let info = eval.metrics();
    assert_eq!(info.iter().map(|m| m.name.as_str()).collect::<Vec<_>>(), names);
    assert_eq!(info.iter().map(|m| m.higher_is_better).collect::<Vec<_>>(), [false, false, false, true]);
}

#[test]
fn constant_cost_is_worse_on_a_two_terrain_world() {
    let scene = two_terrain_scene(Shape::new(32, 32));
    let oracle = PlanningOracle::new(two_terrain_cost(&scene));
    let p = NavigationMetricsParams { min_separation: 14, ..params(20) };
    let eval = NavigationMetrics::new(&scene, &oracle, &p, &mut stream(2, "eval", 0)).unwrap();
    let learner = ConstantLearner(1.0);
    let data = <Navigation as Domain>::Dataset::default();
    let model = learner.fit(&scene.view, &data, &mut stream(0, "fit", 0)).unwrap();
    let v = eval.evaluate(&model, &data).unwrap();
    let ratio = value(&v, "cost_ratio_mean");
    assert!(ratio > 1.01, "cost ratio {ratio}");
    assert!(value(&v, "cost_ratio_median") >= 1.0);
    let regret = value(&v, "regret_mean");
    assert!(regret > 1.01, "regret {regret}");
    let agree = value(&v, "path_agreement");
    assert!((0.0..1.0).contains(&agree), "agreement {agree}");
    // the true cost does better on every metric
    let best = eval.evaluate(&model_of(two_terrain_cost(&scene)), &data).unwrap();
    assert!(value(&best, "cost_ratio_mean") < ratio);
    assert!(value(&best, "regret_mean") < regret);
    assert!(value(&best, "path_agreement") > agree);
    // each pair's ratio is >= 1, so the mean matches a direct computation
    let direct: f64 = eval
        .demonstrations()
        .iter()
        .map(|d| {
            let opt = SimpleDijkstra.plan(&model.cost, d.query.start, d.query.goal).unwrap();
            (model.cost.path_cost(&d.path) / model.cost.path_cost(&opt.path)).max(1.0)
        })
        .sum::<f64>()
        / 20.0;
    assert!((direct - ratio).abs() < 1e-12);
}

/// An oracle without a reference (like a real teacher).
struct NoReference(PlanningOracle);

impl Oracle<Navigation> for NoReference {
    fn name(&self) -> &'static str {
        "no-reference"
    }
    fn answer(&self, q: &PathQuery, rng: &mut StreamRng) -> Result<Demonstration, PluginError> {
        self.0.answer(q, rng)
    }
}

#[test]
fn regret_is_left_out_without_a_reference() {
    let scene = two_terrain_scene(Shape::new(24, 24));
    let oracle = NoReference(PlanningOracle::new(two_terrain_cost(&scene)));
    let eval = NavigationMetrics::new(&scene, &oracle, &params(5), &mut stream(2, "eval", 0)).unwrap();
    let model = model_of(CostGrid::constant(scene.view.shape(), 2.0).unwrap());
    let v = eval.evaluate(&model, &NavDataset::default()).unwrap();
    let names: Vec<&str> = v.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["cost_ratio_mean", "cost_ratio_median", "path_agreement"]);
    assert_eq!(eval.metrics().len(), 3);
    assert!(eval.scene_figures().iter().all(|f| f.name() != "true_cost"));
}

#[test]
fn validation_set_is_seeded_valid_and_sized() {
    let scene = terrain_scene(64, 1);
    let expert = OptimalExpert::new(&scene, &OptimalExpertParams { noise: 0.5, ..Default::default() }).unwrap();
    let p = NavigationMetricsParams { min_separation: 20, ..params(9) };
    let a = NavigationMetrics::new(&scene, &expert, &p, &mut stream(4, "eval", 0)).unwrap();
    let b = NavigationMetrics::new(&scene, &expert, &p, &mut stream(4, "eval", 0)).unwrap();
    let c = NavigationMetrics::new(&scene, &expert, &p, &mut stream(5, "eval", 0)).unwrap();
    assert_eq!(a.queries().len(), 9);
    assert_eq!(a.queries(), b.queries());
    assert_eq!(a.demonstrations(), b.demonstrations());
    assert_ne!(a.queries(), c.queries());
    for (q, d) in a.queries().iter().zip(a.demonstrations()) {
        assert!(q.start.chebyshev(q.goal) >= 20);
        assert_eq!(d.query, *q);
    }
    // a noisy expert's validation paths are not all optimal under the true cost
    let truth = expert.reference().unwrap().clone();
    let v = a.evaluate(&model_of(truth), &NavDataset::default()).unwrap();
    assert!(value(&v, "cost_ratio_mean") > 1.0 + 1e-9);
    assert!((value(&v, "regret_mean") - 1.0).abs() < 1e-9, "planning on the true cost has no regret");
}

#[test]
fn agreement_counts_planned_cells_near_the_expert_path() {
    let line = |r: u32| (0..10).map(|c| Cell::new(r, c)).collect::<Vec<_>>();
    assert_eq!(agreement(&line(5), &line(5), 0), 1.0);
    assert_eq!(agreement(&line(5), &line(7), 1), 0.0);
    assert_eq!(agreement(&line(5), &line(7), 2), 1.0);
    let half: Vec<Cell> = (0..5).map(|c| Cell::new(0, c)).chain((5..10).map(|c| Cell::new(9, c))).collect();
    assert_eq!(agreement(&half, &line(0), 2), 0.5);
    assert_eq!(agreement(&[], &line(0), 2), 0.0);
}

#[test]
fn figures_show_costs_imagery_classes_and_paths() {
    let scene = terrain_scene(64, 2);
    let expert = OptimalExpert::new(&scene, &OptimalExpertParams::default()).unwrap();
    let p = NavigationMetricsParams { draw_validation: true, ..params(3) };
    let eval = NavigationMetrics::new(&scene, &expert, &p, &mut stream(1, "eval", 0)).unwrap();
    let figs = eval.scene_figures();
    let names: Vec<&str> = figs.iter().map(|f| f.name()).collect();
    assert_eq!(names, ["true_cost", "imagery", "terrain_classes"]);
    match &figs[2] {
        Figure::Map(m) => {
            assert!(m.legend.len() >= 8, "legend {:?}", m.legend);
            assert!(m.legend.iter().any(|(_, t)| t == "road"));
        }
        Figure::Chart(_) => panic!("class map is a map"),
    }
    let mut data = NavDataset::default();
    for d in eval.demonstrations().iter().take(2) {
        data.demos.push(d.clone());
    }
    let model = model_of(CostGrid::constant(scene.view.shape(), 1.0).unwrap());
    let mf = eval.model_figures(&model, &data);
    assert_eq!(mf.len(), 1);
    match &mf[0] {
        Figure::Map(m) => {
            assert_eq!(m.name, "learned_cost");
            assert_eq!(m.paths.len(), 3 + 2); // validation + training
            assert!(matches!(m.layer, MapLayer::Scalar { log: true, .. }));
        }
        Figure::Chart(_) => panic!("learned cost is a map"),
    }
    for f in figs.iter().chain(&mf) {
        let png = alfd_framework::report::render::render(f).unwrap();
        assert!(png[0].1.starts_with(b"\x89PNG"));
    }
}

#[test]
fn rejects_bad_params_and_mismatched_models() {
    let bad = |p: NavigationMetricsParams| p.check().unwrap_err().field;
    assert_eq!(bad(params(0)), "validation_pairs");
    assert_eq!(bad(NavigationMetricsParams { agreement_radius: 101, ..params(5) }), "agreement_radius");
    assert_eq!(bad(NavigationMetricsParams { validation_starts: 6, ..params(5) }), "validation_starts");
    assert!(NavigationMetricsParams { validation_starts: 5, ..params(5) }.validate().is_ok());
    let scene = two_terrain_scene(Shape::new(16, 16));
    let oracle = PlanningOracle::new(two_terrain_cost(&scene));
    let eval = NavigationMetrics::new(&scene, &oracle, &params(3), &mut stream(0, "e", 0)).unwrap();
    let wrong = model_of(CostGrid::constant(Shape::new(8, 8), 1.0).unwrap());
    assert!(eval.evaluate(&wrong, &NavDataset::default()).is_err());
}

#[test]
fn shared_validation_starts_keep_every_score_exact() {
    // The real planner, whose plan_many runs one multi-goal search per shared start.
    let scene = SyntheticTerrain::new(SyntheticTerrainParams { size: 72, ..Default::default() })
        .scene(Arc::new(alfd_learners::planner::DijkstraPlanner::default()), 4)
        .unwrap();
    let expert = OptimalExpert::new(&scene, &OptimalExpertParams::default()).unwrap();
    let p = NavigationMetricsParams { validation_starts: 3, min_separation: 15, ..params(14) };
    let eval = NavigationMetrics::new(&scene, &expert, &p, &mut stream(6, "eval", 0)).unwrap();
    let again = NavigationMetrics::new(&scene, &expert, &p, &mut stream(6, "eval", 0)).unwrap();
    assert_eq!(eval.queries(), again.queries());
    let q = eval.queries();
    assert_eq!(q.len(), 14);
    let starts: HashSet<Cell> = q.iter().map(|q| q.start).collect();
    assert_eq!(starts.len(), 3);
    for (i, x) in q.iter().enumerate() {
        assert_eq!(x.start, q[i % 3].start, "round robin");
        assert!(x.start.chebyshev(x.goal) >= 15);
    }
    assert!(q.iter().map(|x| x.goal).collect::<HashSet<_>>().len() > 10, "goals are drawn, not shared");
    // A learned-like cost (a monotone transform of the truth, so optimal paths
    // differ from the expert's); every score must match per-pair planning.
    let truth = expert.reference().unwrap().clone();
    let learned = CostGrid::new(truth.shape(), truth.as_slice().iter().map(|c| c.sqrt() + 0.1).collect()).unwrap();
    let model = model_of(learned.clone());
    let v = eval.evaluate(&model, &NavDataset::default()).unwrap();
    let (mut ratios, mut regrets) = (Vec::new(), Vec::new());
    for d in eval.demonstrations() {
        let plan = SimpleDijkstra.plan(&learned, d.query.start, d.query.goal).unwrap();
        ratios.push((learned.path_cost(&d.path) / plan.cost).max(1.0));
        let best = SimpleDijkstra.plan(&truth, d.query.start, d.query.goal).unwrap();
        regrets.push((truth.path_cost(&plan.path) / truth.path_cost(&best.path)).max(1.0));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!((value(&v, "cost_ratio_mean") - mean(&ratios)).abs() < 1e-9);
    assert!(value(&v, "cost_ratio_mean") > 1.0 + 1e-6, "the transformed cost is not the truth");
    assert!((value(&v, "regret_mean") - mean(&regrets)).abs() < 1e-9);
}
