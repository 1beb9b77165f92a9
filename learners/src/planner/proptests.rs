//! Property tests: optimality against a brute-force Bellman–Ford on small
//! random grids, agreement between all planners and with their own
//! distance fields, and validity of the returned paths.

use super::{DijkstraParams, DijkstraPlanner, PairSearch, QueueKind, planners};
use alfd_nav::grid::{Cell, CostGrid, Shape};
use alfd_nav::planner::NEIGHBOURS;
use alfd_nav::planner::Planner;
use proptest::prelude::*;

/// Bellman–Ford over every directed 8-neighbour edge until nothing improves.
fn bellman_ford(g: &CostGrid, start: Cell) -> Vec<f64> {
    let s = g.shape();
    let mut d = vec![f64::INFINITY; s.len()];
    d[s.index(start)] = 0.0;
    loop {
        let mut changed = false;
        for u in 0..s.len() {
            let cu = s.cell(u);
            for (dr, dc) in NEIGHBOURS {
                let (r, c) = (i64::from(cu.row) + i64::from(dr), i64::from(cu.col) + i64::from(dc));
                if r < 0 || c < 0 || r >= s.rows as i64 || c >= s.cols as i64 {
                    continue;
                }
                let cv = Cell::new(r as u32, c as u32);
                let nd = d[u] + g.edge_cost(cu, cv);
                if nd < d[s.index(cv)] {
                    d[s.index(cv)] = nd;
                    changed = true;
                }
            }
        }
        if !changed {
            return d;
        }
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300)
}

fn valid_path(path: &[Cell], start: Cell, goal: Cell, s: Shape) -> bool {
    path.first() == Some(&start)
        && path.last() == Some(&goal)
        && path.iter().all(|&c| s.contains(c))
        && path.windows(2).all(|w| w[0].chebyshev(w[1]) == 1)
}

/// A random grid of 1..=8 × 1..=8 cells with costs in [0.1, 100], plus a start.
fn grid_and_start() -> impl Strategy<Value = (CostGrid, Cell)> {
    (1usize..=8, 1usize..=8)
        .prop_flat_map(|(r, c)| (Just(r), Just(c), prop::collection::vec(0.1f64..=100.0, r * c), 0..r, 0..c))
        .prop_map(|(r, c, costs, sr, sc)| {
            (CostGrid::new(Shape::new(r, c), costs).expect("costs in [0.1, 100]"), Cell::new(sr as u32, sc as u32))
        })
}

/// A random grid of 1..=16 × 1..=16 cells with log-uniform costs spanning
/// `e^±8` (as learned log-linear costmaps do, too wide for Dial buckets),
/// a start and a goal.
fn wide_grid_and_pair() -> impl Strategy<Value = (CostGrid, Cell, Cell)> {
    (1usize..=16, 1usize..=16)
        .prop_flat_map(|(r, c)| (Just(r), Just(c), prop::collection::vec(-8.0f64..=8.0, r * c), 0..r, 0..c, 0..r, 0..c))
        .prop_map(|(r, c, logs, sr, sc, gr, gc)| {
            let costs = logs.into_iter().map(f64::exp).collect();
            let g = CostGrid::new(Shape::new(r, c), costs).expect("costs in [e^-8, e^8]");
            (g, Cell::new(sr as u32, sc as u32), Cell::new(gr as u32, gc as u32))
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn pair_searches_match_bellman_ford_on_wide_cost_ranges((g, start, goal) in wide_grid_and_pair()) {
        let s = g.shape();
        let want = bellman_ford(&g, start)[s.index(goal)];
        for queue in [QueueKind::Bucket, QueueKind::Radix, QueueKind::Binary] {
            for pair in [PairSearch::Bidirectional, PairSearch::Forward] {
                let p = DijkstraPlanner::new(DijkstraParams { queue, pair }).expect("valid params");
                let plan = p.plan(&g, start, goal).expect("inside the grid");
                prop_assert!(close(plan.cost, want), "{queue:?}/{pair:?} {start:?}->{goal:?}: {} vs {want}", plan.cost);
                prop_assert!(valid_path(&plan.path, start, goal, s), "{queue:?}/{pair:?}: invalid path {:?}", plan.path);
                prop_assert_eq!(g.path_cost(&plan.path), plan.cost);
            }
        }
    }

    #[test]
    fn planners_match_bellman_ford((g, start) in grid_and_start()) {
        let s = g.shape();
        let truth = bellman_ford(&g, start);
        for (kind, p) in planners() {
            let field = p.distances(&g, start);
            for (i, &want) in truth.iter().enumerate() {
                let goal = s.cell(i);
                prop_assert!(close(field.cost_to(goal), want), "{kind} field at {goal:?}: {} vs {want}", field.cost_to(goal));
                let fp = field.path_to(goal).expect("every cell is reachable");
                prop_assert!(valid_path(&fp, start, goal, s));
                prop_assert!(close(g.path_cost(&fp), want));
                let plan = p.plan(&g, start, goal).expect("inside the grid");
                prop_assert!(close(plan.cost, want), "{kind} pair to {goal:?}: {} vs {want}", plan.cost);
                prop_assert!(valid_path(&plan.path, start, goal, s), "{kind}: invalid path {:?}", plan.path);
                prop_assert!(close(g.path_cost(&plan.path), plan.cost));
            }
        }
    }

    #[test]
    fn plan_many_matches_pair_plans((g, start) in grid_and_start(), goals in prop::collection::vec((0u32..8, 0u32..8), 1..6)) {
        let s = g.shape();
        let queries: Vec<_> = goals
            .iter()
            .map(|&(r, c)| alfd_nav::PathQuery::new(start, Cell::new(r % s.rows as u32, c % s.cols as u32)))
            .collect();
        for (kind, p) in planners() {
            let many = p.plan_many(&g, &queries);
            for (q, m) in queries.iter().zip(&many) {
                let m = m.as_ref().expect("inside the grid");
                let single = p.plan(&g, q.start, q.goal).expect("inside the grid");
                prop_assert!(close(m.cost, single.cost), "{kind}");
                prop_assert!(valid_path(&m.path, q.start, q.goal, s));
                prop_assert!(close(g.path_cost(&m.path), m.cost));
            }
        }
    }
}
