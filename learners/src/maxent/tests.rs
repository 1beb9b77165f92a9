//! MaxEnt IRL against direct references: brute-force enumeration of every
//! walk on tiny grids, finite differences of the likelihood, and learning
//! on the two-terrain world.

use super::*;
use alfd_framework::config::PluginSpec;
use alfd_framework::domain::Dataset;
use alfd_framework::learner::Learner;
use alfd_framework::oracle::Oracle;
use alfd_framework::rng::stream;
use alfd_nav::grid::{Cell, Shape};
use alfd_nav::planner::NEIGHBOURS;
use alfd_nav::test_utils::{PlanningOracle, two_terrain_cost, two_terrain_scene};
use alfd_nav::{NavDataset, PathQuery};
use rand::Rng;

/// Every walk of at most `horizon` steps from `start` that ends at `goal`
/// on first arrival, by depth-first enumeration: returns `ln Z` and the
/// expected visit weight of every cell, straight from the definition
/// `P(ξ) = exp(−cost(ξ)) / Z`.
fn brute_force(cost: &[f64], shape: Shape, start: Cell, goal: Cell, horizon: usize) -> (f64, Vec<f64>, usize) {
    let mut walks: Vec<(f64, Vec<f64>)> = Vec::new();
    let mut path = vec![start];
    fn dfs(
        cost: &[f64],
        shape: Shape,
        goal: Cell,
        horizon: usize,
        path: &mut Vec<Cell>,
        walks: &mut Vec<(f64, Vec<f64>)>,
    ) {
        let here = *path.last().unwrap();
        if here == goal {
            let cells: Vec<u32> = path.iter().map(|&c| shape.index(c) as u32).collect();
            let mut n = vec![0.0; shape.len()];
            let mut total = 0.0;
            for (i, w) in visit_weights(shape, &cells) {
                n[i as usize] += w;
                total += w * cost[i as usize];
            }
            walks.push((total, n));
            return;
        }
        if path.len() > horizon {
            return;
        }
        for (dr, dc) in NEIGHBOURS {
            let (r, c) = (here.row as i64 + i64::from(dr), here.col as i64 + i64::from(dc));
            if r < 0 || c < 0 || r as usize >= shape.rows || c as usize >= shape.cols {
                continue;
            }
            path.push(Cell::new(r as u32, c as u32));
            dfs(cost, shape, goal, horizon, path, walks);
            path.pop();
        }
    }
    dfs(cost, shape, goal, horizon, &mut path, &mut walks);
    let z: f64 = walks.iter().map(|(c, _)| (-c).exp()).sum();
    let mut visits = vec![0.0; shape.len()];
    for (c, n) in &walks {
        let p = (-c).exp() / z;
        for (v, x) in visits.iter_mut().zip(n) {
            *v += p * x;
        }
    }
    (z.ln(), visits, walks.len())
}

fn dense(sv: &SoftVisits, n: usize) -> Vec<f64> {
    let mut out = vec![0.0; n];
    for &(i, w) in &sv.visits {
        out[i as usize] = w;
    }
    out
}

#[test]
fn soft_dp_matches_brute_force_enumeration_of_every_walk() {
    let mut rng = stream(19, "maxent-brute", 0);
    let cases = [
        (Shape::new(3, 3), Cell::new(0, 0), Cell::new(2, 2), 6usize),
        (Shape::new(3, 3), Cell::new(1, 0), Cell::new(1, 2), 7),
        (Shape::new(3, 4), Cell::new(2, 0), Cell::new(0, 3), 6),
        (Shape::new(3, 4), Cell::new(0, 1), Cell::new(2, 1), 5),
        (Shape::new(4, 4), Cell::new(0, 0), Cell::new(3, 3), 5),
        // start == goal: only the empty walk
        (Shape::new(3, 3), Cell::new(1, 1), Cell::new(1, 1), 4),
    ];
    for (shape, s, g, k) in cases {
        // costs from cheap to dear, so that long walks matter and short ones dominate
        let cost: Vec<f64> = (0..shape.len()).map(|_| rng.gen_range(0.2..3.0)).collect();
        let (lz, visits, walks) = brute_force(&cost, shape, s, g, k);
        let sv = soft_visits(&cost, shape, s, g, k).unwrap();
        assert!((sv.log_partition - lz).abs() < 1e-9, "{shape:?} ln Z {} vs {lz}", sv.log_partition);
        let d = dense(&sv, shape.len());
        for (i, (a, b)) in d.iter().zip(&visits).enumerate() {
            assert!((a - b).abs() < 1e-9, "{shape:?} K={k} cell {i}: dp {a} vs brute {b} ({walks} walks)");
        }
        // the expected path cost is Σ E[N] c, as for a single path
        assert!(walks >= 1);
    }
}

#[test]
fn horizon_too_short_or_cells_outside_give_none() {
    let cost = vec![1.0; 9];
    let shape = Shape::new(3, 3);
    assert!(soft_visits(&cost, shape, Cell::new(0, 0), Cell::new(2, 2), 1).is_none());
    assert!(soft_visits(&cost, shape, Cell::new(0, 0), Cell::new(3, 0), 5).is_none());
    // exactly the Chebyshev distance: only the shortest walks
    let sv = soft_visits(&cost, shape, Cell::new(0, 0), Cell::new(2, 2), 2).unwrap();
    assert!((sv.log_partition + 2.0 * std::f64::consts::SQRT_2).abs() < 1e-12);
}

#[test]
fn window_is_exact_on_a_large_grid() {
    // a goal far from the grid's edge: the windowed DP against brute force
    // on the same cells embedded in a larger grid
    let mut rng = stream(19, "maxent-window", 0);
    let shape = Shape::new(9, 9);
    let cost: Vec<f64> = (0..shape.len()).map(|_| rng.gen_range(0.3..2.0)).collect();
    let (s, g) = (Cell::new(4, 3), Cell::new(4, 5));
    let (lz, visits, _) = brute_force(&cost, shape, s, g, 5);
    let sv = soft_visits(&cost, shape, s, g, 5).unwrap();
    assert!((sv.log_partition - lz).abs() < 1e-9);
    for (a, b) in dense(&sv, shape.len()).iter().zip(&visits) {
        assert!((a - b).abs() < 1e-9);
    }
}

#[test]
fn log_space_survives_costs_that_underflow_a_linear_partition_function() {
    // 1x40 corridor of cost 30 per cell: Z = e^{-1170}, below f64's range
    let shape = Shape::new(1, 40);
    let cost = vec![30.0; 40];
    let sv = soft_visits(&cost, shape, Cell::new(0, 0), Cell::new(0, 39), 45).unwrap();
    assert!(sv.log_partition.is_finite() && sv.log_partition < -1000.0);
    let total: f64 = sv.visits.iter().map(|&(_, w)| w).sum();
    assert!((total - 39.0).abs() < 1e-6, "{total}");
}

fn scene_and_data(n: usize, size: usize) -> (alfd_framework::world::Scene<alfd_nav::Navigation>, NavDataset) {
    let scene = two_terrain_scene(Shape::new(size, size));
    let oracle = PlanningOracle::new(two_terrain_cost(&scene));
    let mut rng = stream(3, "queries", 0);
    let mut data = NavDataset::default();
    for _ in 0..n {
        let q = scene.view.random_query((size / 2) as u32, &mut rng);
        let a = oracle.answer(&q, &mut rng).unwrap();
        data.push(q, a);
    }
    (scene, data)
}

#[test]
fn gradient_matches_finite_differences_of_the_likelihood() {
    let (scene, data) = scene_and_data(3, 8);
    let learner = MaxEntCostmap::new(MaxEntParams { l2: 0.01, ..Default::default() }).unwrap();
    let mut state = learner.start(&scene.view, &data).unwrap();
    let theta0 = vec![0.3, -0.4, 0.0, 0.2];
    state.set_theta(&theta0).unwrap();
    let (_, grad, _) = state.objective().unwrap();
    let h = 1e-6;
    for k in 0..theta0.len() {
        let mut t = theta0.clone();
        t[k] += h;
        state.set_theta(&t).unwrap();
        let up = state.objective().unwrap().0;
        t[k] -= 2.0 * h;
        state.set_theta(&t).unwrap();
        let down = state.objective().unwrap().0;
        let fd = (up - down) / (2.0 * h);
        assert!(
            (fd - grad[k]).abs() < 1e-5 * (1.0 + fd.abs()),
            "theta[{k}]: finite difference {fd}, gradient {}",
            grad[k]
        );
    }
}

#[test]
fn learns_two_terrain_road_cheaper_and_likelihood_rises() {
    let (scene, data) = scene_and_data(6, 24);
    let learner = MaxEntCostmap::new(MaxEntParams { iterations: 40, ..Default::default() }).unwrap();
    let model = learner.fit(&scene.view, &data, &mut stream(0, "fit", 0)).unwrap();
    let diag = |k: &str| model.diagnostics.iter().find(|(n, _)| n == k).map(|(_, v)| *v).unwrap();
    assert!(diag("training_nll_last") < diag("training_nll_first"), "{:?}", model.diagnostics);
    assert!(diag("training_cost_ratio_last") < diag("training_cost_ratio_first"), "{:?}", model.diagnostics);
    let classes = scene.truth.classes.as_ref().unwrap().classes.as_slice();
    let mean = |k: u8| {
        let v: Vec<f64> =
            classes.iter().zip(model.cost.as_slice()).filter(|(c, _)| **c == k).map(|(_, x)| *x).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    assert!(mean(0) * 2.0 < mean(1), "road {} grass {}", mean(0), mean(1));
    assert_eq!(diag("iterations"), 40.0);
    assert!(!model.encountered.is_empty());
}

#[test]
fn same_data_same_model_and_prior_on_empty_data() {
    let (scene, data) = scene_and_data(4, 16);
    let learner = MaxEntCostmap::new(MaxEntParams { iterations: 5, ..Default::default() }).unwrap();
    let a = learner.fit(&scene.view, &data, &mut stream(0, "fit", 0)).unwrap();
    let b = learner.fit(&scene.view, &data, &mut stream(9, "other", 3)).unwrap();
    assert_eq!(a.cost.as_slice(), b.cost.as_slice());
    assert_eq!(a.encountered, b.encountered);
    assert_eq!(a.diagnostics, b.diagnostics);
    let prior = learner.fit(&scene.view, &NavDataset::default(), &mut stream(0, "fit", 0)).unwrap();
    assert!(prior.cost.as_slice().iter().all(|&c| c == 1.0));
    assert_eq!(prior.diagnostics, vec![("iterations".to_string(), 0.0)]);
}

#[test]
fn rejects_bad_demonstrations_and_oversized_tables() {
    let scene = two_terrain_scene(Shape::new(8, 8));
    let learner = MaxEntCostmap::new(MaxEntParams::default()).unwrap();
    let mut data = NavDataset::default();
    let q = PathQuery::new(Cell::new(0, 0), Cell::new(0, 3));
    data.push(q, alfd_nav::Demonstration { query: q, path: vec![Cell::new(0, 0), Cell::new(0, 3)] });
    assert!(matches!(learner.fit_model(&scene.view, &data), Err(MaxEntError::BadDemonstration { index: 0, .. })));
    let big = two_terrain_scene(Shape::new(1200, 1200));
    let q = PathQuery::new(Cell::new(0, 0), Cell::new(1199, 1199));
    let path: Vec<Cell> = (0..1200).map(|i| Cell::new(i, i)).collect();
    let mut data = NavDataset::default();
    data.push(q, alfd_nav::Demonstration { query: q, path });
    assert!(matches!(learner.fit_model(&big.view, &data), Err(MaxEntError::TooLarge { index: 0, .. })));
}

#[test]
fn registers_maxent_with_defaults() {
    let mut r = Registry::new();
    r.add_domain(alfd_nav::Navigation::domain_plugins(Default::default(), "dijkstra")).unwrap();
    register(&mut r).unwrap();
    let table = &r.domain::<alfd_nav::Navigation>().unwrap().learners;
    assert_eq!(table.get("maxent").unwrap().defaults().get("iterations").and_then(|v| v.as_integer()), Some(40));
    let spec = PluginSpec::from_table(toml::from_str("kind = 'maxent'\nhorizon = 2.0").unwrap());
    assert_eq!(table.build(&spec, &r, "learner").unwrap().name(), "maxent");
    let bad = PluginSpec::from_table(toml::from_str("kind = 'maxent'\nhorizon = 0.5").unwrap());
    assert!(matches!(table.build(&bad, &r, "learner"), Err(ConfigError::InvalidValue { .. })));
    assert!(matches!(register(&mut r), Err(RegistryError::Duplicate { .. })));
}

#[test]
fn learner_is_send_sync() {
    fn check<T: Send + Sync>() {}
    check::<MaxEntCostmap>();
    check::<MaxEntParams>();
}
