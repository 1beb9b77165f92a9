//! Exact 8-connected grid planners: `dijkstra` and `a-star`.
//!
//! Both implement [`Planner`](alfd_nav::planner::Planner) on a [`CostGrid`] with scikit-image
//! `MCP_Geometric`'s edge cost `step × (c[u] + c[v]) / 2`, step 1 or √2
//! (Silver, Bagnell & Stentz plan on such 8-connected costmaps; Dijkstra 1959,
//! Hart, Nilsson & Raphael 1968 for A*).
//!
//! * [`DijkstraPlanner`] — single pair by exact bidirectional search (by
//!   default; `pair = "forward"` for a forward search with early stop at the
//!   goal), one-to-all
//!   [`DistanceField`](alfd_nav::planner::DistanceField)s
//!   ([`Planner::distances`](alfd_nav::planner::Planner::distances), or
//!   [`DijkstraPlanner::distances_into`] to fill a caller-owned field).
//! * [`AStarPlanner`] — single pair by A* with the admissible octile
//!   heuristic × [`CostGrid::min_cost`]; one-to-all by Dijkstra.
//!
//! **Bidirectional pairs.** A forward search from the start and a backward
//! one from the goal (the edge costs are symmetric) record the cheapest
//! start–goal path through every edge either scans; they stop once the two
//! queues' lower bounds sum to at least that cost, which is then optimal
//! (proof in `bidir.rs`). The side with fewer pending entries advances. On
//! a pair across open ground this settles two regions of half the radius,
//! about half the cells of a forward search.
//!
//! **Landmark (ALT) pairs.** [`Planner::plan_bounded`](alfd_nav::planner::Planner::plan_bounded) on either
//! planner runs A* with the lower bound `max_l |D_l(goal) − D_l(v)|` from a
//! shared [`Landmarks`] table (Goldberg
//! & Harrelson 2005), whose one-to-all fields `D_l` were computed on a base
//! grid at most the searched grid cell by cell (LEARCH: the base cost under
//! every loss-augmented one). The kernel is label-correcting (a node whose
//! distance improves after expansion is reopened) and stops once the popped
//! key reaches the goal's distance, so it is exact with any admissible
//! bound, even one made a few ulps inconsistent by rounding; the bound is
//! also shrunk by a relative `1e-12` and an absolute
//! [`Landmarks::margin`](alfd_nav::planner::Landmarks::margin)
//! (`1e-12 ×` the largest landmark distance) so rounding in the fields
//! cannot make it overshoot. It runs on the radix heap (binary with
//! `queue = "binary"`). The landmark table is cell-interleaved in the padded
//! layout (one aligned row of 4 or 8 `f64` per cell).
//!
//! **Queues.** Dijkstra's default is a circular bucket queue of width
//! `min_cost` (Dial's algorithm): because every edge costs at least
//! `min_cost`, all entries of the lowest bucket are final, so the distances
//! are exactly Dijkstra's while push and pop are O(1). It needs
//! `√2 · max_cost / min_cost` buckets; beyond 65 536 (learned log-linear
//! costs span e^±8 and more) it nests two rings of about the square root of
//! that many buckets each — fine Dial buckets of the same width for the
//! current coarse bucket, coarse buckets for the rest, each entry moved at
//! most once — still exact. Only a range beyond about 4·10⁹ (or keys beyond
//! the bucket index's exact range) falls back to a radix heap on the `f64`
//! key bits (exact: non-negative `f64` order is their `u64` bit order).
//! A* uses a single ring on keys `g + h`; as those
//! can rise by less than a bucket width (zero reduced edge cost), A* there
//! re-expands a node whose distance improves and stops only once the bucket
//! holding the goal's distance is exhausted, which keeps it exact. The radix
//! and binary heaps are kept for comparison (`queue = "radix" | "binary"`;
//! with them A* closes nodes in exact key order). See `docs/perf/planner.md`
//! for measurements.
//!
//! **Workspaces.** Searches run on the grid's cached padded half-cost layout
//! ([`CostGrid::padded_half`]) with padded distance / predecessor buffers
//! taken from a pool inside the planner (one per concurrent thread), so no
//! query allocates grid-sized buffers beyond the result it returns. An
//! early-stopped query resets only the cells it touched.
//!
//! **Batches.** [`Planner::plan_many`](alfd_nav::planner::Planner::plan_many) groups queries by start: a start with
//! several queries gets one forward Dijkstra search that stops once all of
//! its goals are settled; lone queries run as pair searches (bidirectional
//! for `dijkstra`); groups run in parallel and results come back in query
//! order.
//!
//! **Determinism.** Every search is sequential with fixed tie-breaking
//! (queue insertion order), so the same input gives the same path whatever
//! the threads. Dijkstra (forward or bidirectional) and A* may return
//! *different* paths of equal cost.
//!
//! Deviations: none in the costs; paths between equal-cost alternatives are
//! whichever the queue settles first.

mod astar;
mod bidir;
mod dijkstra;
mod params;
mod queue;
mod search;

#[cfg(test)]
mod proptests;

pub use astar::AStarPlanner;
pub use dijkstra::DijkstraPlanner;
pub use params::{AStarParams, DijkstraParams, PairSearch};
pub use search::{QueueKind, unreached_field};

use alfd_framework::error::{ConfigError, RegistryError};
use alfd_framework::registry::Registry;
use alfd_nav::PathQuery;
use alfd_nav::grid::{Cell, CostGrid, Shape};
#[cfg(test)]
use alfd_nav::planner::Planner;
use alfd_nav::planner::{Landmarks, Plan};
use rayon::prelude::*;
use search::WorkspacePool;
use std::collections::BTreeMap;

/// Why a planner call was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlannerError {
    /// A caller-owned distance field of another shape than the grid.
    #[error("distance field is {}x{} but the cost grid is {}x{}", field.rows, field.cols, grid.rows, grid.cols)]
    FieldShape {
        /// The field's shape.
        field: Shape,
        /// The grid's shape.
        grid: Shape,
    },
}

/// Registers `dijkstra` and `a-star` as planners.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    alfd_nav::planners_mut(registry)?.add(
        "dijkstra",
        "exact 8-connected Dijkstra (bucket queue): bidirectional or early-stopped pairs, one-to-all fields",
        |p: DijkstraParams, ctx| {
            let planner = DijkstraPlanner::new(p).map_err(|e| ConfigError::from_param(ctx.key, e))?;
            Ok(Box::new(planner))
        },
    )?;
    alfd_nav::planners_mut(registry)?.add(
        "a-star",
        "exact 8-connected A* (octile heuristic x min cost); one-to-all by Dijkstra",
        |p: AStarParams, ctx| {
            let planner = AStarPlanner::new(p).map_err(|e| ConfigError::from_param(ctx.key, e))?;
            Ok(Box::new(planner))
        },
    )
}

/// `plan_bounded` for both planners: the ALT search with queue `queue`, or
/// `fallback` (the planner's plain `plan`) when `bounds` are for another shape.
fn plan_bounded_with(
    pool: &search::WorkspacePool,
    queue: search::QueueKind,
    cost: &CostGrid,
    start: Cell,
    goal: Cell,
    bounds: &Landmarks,
    fallback: impl FnOnce() -> Option<Plan>,
) -> Option<Plan> {
    let shape = cost.shape();
    if !shape.contains(start) || !shape.contains(goal) {
        return None;
    }
    if bounds.shape() != shape {
        return fallback();
    }
    let (path, cost) = search::alt_pair(pool, cost, queue, bounds, start, goal);
    Some(Plan { path, cost })
}

/// `plan_many` for both planners: queries sharing a start share one
/// multi-goal Dijkstra search (queue `queue`); lone queries use `pair`.
fn plan_grouped(
    pool: &WorkspacePool,
    queue: QueueKind,
    cost: &CostGrid,
    queries: &[PathQuery],
    pair: impl Fn(Cell, Cell) -> Option<Plan> + Sync,
) -> Vec<Option<Plan>> {
    let shape = cost.shape();
    let mut groups: BTreeMap<Cell, Vec<usize>> = BTreeMap::new();
    for (i, q) in queries.iter().enumerate() {
        if shape.contains(q.start) && shape.contains(q.goal) {
            groups.entry(q.start).or_default().push(i);
        }
    }
    let groups: Vec<(Cell, Vec<usize>)> = groups.into_iter().collect();
    let answered: Vec<Vec<(usize, Plan)>> = groups
        .par_iter()
        .map(|(start, idx)| {
            if let [i] = idx[..] {
                pair(*start, queries[i].goal).map(|p| (i, p)).into_iter().collect()
            } else {
                let goals: Vec<Cell> = idx.iter().map(|&i| queries[i].goal).collect();
                search::dijkstra_multi(pool, cost, queue, *start, &goals)
                    .into_iter()
                    .zip(idx)
                    .map(|((path, cost), &i)| (i, Plan { path, cost }))
                    .collect()
            }
        })
        .collect();
    let mut out = vec![None; queries.len()];
    for (i, plan) in answered.into_iter().flatten() {
        out[i] = Some(plan);
    }
    out
}

/// Every planner variant, for tests: (kind, planner).
#[cfg(test)]
fn planners() -> Vec<(&'static str, Box<dyn Planner>)> {
    let mut v: Vec<(&'static str, Box<dyn Planner>)> = Vec::new();
    for q in [QueueKind::Bucket, QueueKind::Radix, QueueKind::Binary] {
        for pair in [PairSearch::Bidirectional, PairSearch::Forward] {
            v.push(("dijkstra", Box::new(DijkstraPlanner::new(DijkstraParams { queue: q, pair }).unwrap())));
        }
    }
    for q in [QueueKind::Bucket, QueueKind::Radix, QueueKind::Binary] {
        v.push(("a-star", Box::new(AStarPlanner::new(AStarParams { queue: q }).unwrap())));
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::config::PluginSpec;
    use alfd_nav::planner::NO_PRED;
    use alfd_nav::test_utils::SimpleDijkstra;
    use rand::{Rng, SeedableRng};

    fn random_grid(rows: usize, cols: usize, seed: u64, lo: f64, hi: f64) -> CostGrid {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        CostGrid::new(Shape::new(rows, cols), (0..rows * cols).map(|_| rng.gen_range(lo..hi)).collect()).unwrap()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
    }

    #[test]
    fn planners_are_send_sync() {
        fn check<T: Send + Sync>() {}
        check::<DijkstraPlanner>();
        check::<AStarPlanner>();
    }

    #[test]
    fn registers_both_kinds_and_builds_defaults() {
        let mut r = Registry::new();
        r.add_domain(alfd_nav::Navigation::domain_plugins(Default::default(), "dijkstra")).unwrap();
        r.add_domain(alfd_skill::Skill::domain_plugins(Default::default())).unwrap();
        register(&mut r).unwrap();
        assert_eq!(alfd_nav::planners(&r).unwrap().kinds(), vec!["dijkstra", "a-star"]);
        for kind in ["dijkstra", "a-star"] {
            let p = alfd_nav::planners(&r).unwrap().build(&PluginSpec::of_kind(kind), &r, "planner").unwrap();
            assert_eq!(p.name(), kind);
            let docs: Vec<&str> =
                alfd_nav::planners(&r).unwrap().get(kind).unwrap().docs().iter().map(|d| d.0).collect();
            let fields: Vec<&String> = alfd_nav::planners(&r).unwrap().get(kind).unwrap().defaults().keys().collect();
            assert_eq!(fields.len(), docs.len());
        }
        assert!(matches!(register(&mut r), Err(RegistryError::Duplicate { .. })));
    }

    #[test]
    fn registry_rejects_bad_queue() {
        let mut r = Registry::new();
        r.add_domain(alfd_nav::Navigation::domain_plugins(Default::default(), "dijkstra")).unwrap();
        r.add_domain(alfd_skill::Skill::domain_plugins(Default::default())).unwrap();
        register(&mut r).unwrap();
        let mut t = toml::Table::new();
        t.insert("kind".into(), "a-star".into());
        t.insert("queue".into(), "fibonacci".into());
        let e = alfd_nav::planners(&r).unwrap().build(&PluginSpec::from_table(t), &r, "planner").err().unwrap();
        assert!(matches!(e, ConfigError::Schema { ref key, .. } if key == "planner.queue"), "{e:?}");
    }

    #[test]
    fn outside_grid_gives_none() {
        let g = random_grid(5, 7, 1, 1.0, 5.0);
        for (_, p) in planners() {
            assert!(p.plan(&g, Cell::new(5, 0), Cell::new(0, 0)).is_none());
            assert!(p.plan(&g, Cell::new(0, 0), Cell::new(0, 7)).is_none());
            assert!(p.plan(&g, Cell::new(0, 0), Cell::new(u32::MAX, u32::MAX)).is_none());
            let f = p.distances(&g, Cell::new(9, 9));
            assert!(f.costs().iter().all(|c| c.is_infinite()));
            assert!(f.predecessors().iter().all(|&k| k == NO_PRED));
            let qs =
                [PathQuery::new(Cell::new(0, 0), Cell::new(7, 0)), PathQuery::new(Cell::new(0, 0), Cell::new(1, 1))];
            let many = p.plan_many(&g, &qs);
            assert!(many[0].is_none() && many[1].is_some());
        }
    }

    #[test]
    fn start_equals_goal_is_one_cell_of_cost_zero() {
        let g = random_grid(6, 6, 2, 1.0, 5.0);
        for (_, p) in planners() {
            let plan = p.plan(&g, Cell::new(3, 2), Cell::new(3, 2)).unwrap();
            assert_eq!(plan.path, vec![Cell::new(3, 2)]);
            assert_eq!(plan.cost, 0.0);
        }
        // also on a 1x1 grid
        let one = CostGrid::constant(Shape::new(1, 1), 2.0).unwrap();
        for (_, p) in planners() {
            assert_eq!(p.plan(&one, Cell::new(0, 0), Cell::new(0, 0)).unwrap().path.len(), 1);
            assert_eq!(p.distances(&one, Cell::new(0, 0)).costs(), &[0.0]);
        }
    }

    #[test]
    fn agrees_with_simple_dijkstra_on_64x64() {
        for seed in 0..3 {
            let g = random_grid(64, 64, 10 + seed, 0.1, 100.0);
            let reference = SimpleDijkstra.distances(&g, Cell::new(5, 7));
            for (kind, p) in planners() {
                let f = p.distances(&g, Cell::new(5, 7));
                for (a, b) in f.costs().iter().zip(reference.costs()) {
                    assert!(close(*a, *b), "{kind}: {a} vs {b}");
                }
                for goal in [Cell::new(63, 63), Cell::new(0, 0), Cell::new(40, 2), Cell::new(5, 7)] {
                    let plan = p.plan(&g, Cell::new(5, 7), goal).unwrap();
                    assert!(close(plan.cost, reference.cost_to(goal)), "{kind} to {goal:?}");
                    assert!(close(g.path_cost(&plan.path), plan.cost));
                    let fp = f.path_to(goal).unwrap();
                    assert!(close(g.path_cost(&fp), reference.cost_to(goal)));
                }
            }
        }
    }

    #[test]
    fn wide_cost_range_falls_back_and_stays_exact() {
        // sqrt(2) * 1e6 / 1e-1 buckets is far beyond the ring limit: radix fallback.
        let mut g = random_grid(40, 50, 3, 0.1, 1.0).as_slice().to_vec();
        g[77] = 1e6;
        g[1000] = 1e5;
        let g = CostGrid::new(Shape::new(40, 50), g).unwrap();
        let reference = SimpleDijkstra.distances(&g, Cell::new(0, 0));
        let p = DijkstraPlanner::default();
        let f = p.distances(&g, Cell::new(0, 0));
        assert!(f.costs().iter().zip(reference.costs()).all(|(a, b)| close(*a, *b)));
    }

    #[test]
    fn distances_into_reuses_field_and_checks_shape() {
        let g = random_grid(30, 20, 4, 1.0, 10.0);
        let p = DijkstraPlanner::default();
        let mut field = unreached_field(g.shape(), Cell::new(0, 0));
        p.distances_into(&g, Cell::new(10, 10), &mut field).unwrap();
        assert_eq!(field, p.distances(&g, Cell::new(10, 10)));
        assert_eq!(field.start(), Cell::new(10, 10));
        let ptr = field.costs().as_ptr();
        p.distances_into(&g, Cell::new(3, 4), &mut field).unwrap();
        assert_eq!(field.costs().as_ptr(), ptr, "filled in place");
        let reference = SimpleDijkstra.distances(&g, Cell::new(3, 4));
        assert!(field.costs().iter().zip(reference.costs()).all(|(a, b)| close(*a, *b)));
        assert!(close(g.path_cost(&field.path_to(Cell::new(29, 0)).unwrap()), reference.cost_to(Cell::new(29, 0))));
        let mut wrong = unreached_field(Shape::new(2, 2), Cell::new(0, 0));
        assert!(matches!(p.distances_into(&g, Cell::new(0, 0), &mut wrong), Err(PlannerError::FieldShape { .. })));
        let a = AStarPlanner::default();
        a.distances_into(&g, Cell::new(3, 4), &mut field).unwrap();
        assert_eq!(field, p.distances(&g, Cell::new(3, 4)));
    }

    #[test]
    fn same_input_same_path_and_workspace_reuse_is_clean() {
        let g = random_grid(50, 50, 5, 1.0, 3.0);
        let h = random_grid(20, 30, 6, 1.0, 3.0);
        for (kind, p) in planners() {
            let first = p.plan(&g, Cell::new(0, 0), Cell::new(49, 30)).unwrap();
            // interleave other queries (other shape, one-to-all, short pairs) to dirty the workspaces
            p.distances(&g, Cell::new(25, 25));
            p.plan(&h, Cell::new(1, 1), Cell::new(19, 29));
            p.plan(&g, Cell::new(10, 10), Cell::new(11, 12));
            let again = p.plan(&g, Cell::new(0, 0), Cell::new(49, 30)).unwrap();
            assert_eq!(first, again, "{kind}");
        }
    }

    #[test]
    fn concurrent_use_gives_the_same_results() {
        let g = random_grid(80, 80, 7, 0.5, 20.0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let queries: Vec<PathQuery> = (0..64)
            .map(|_| {
                PathQuery::new(
                    Cell::new(rng.gen_range(0..80), rng.gen_range(0..80)),
                    Cell::new(rng.gen_range(0..80), rng.gen_range(0..80)),
                )
            })
            .collect();
        for (kind, p) in planners() {
            let serial: Vec<Plan> = queries.iter().map(|q| p.plan(&g, q.start, q.goal).unwrap()).collect();
            let parallel: Vec<Plan> = std::thread::scope(|s| {
                let handles: Vec<_> = queries
                    .chunks(8)
                    .map(|chunk| {
                        s.spawn(|| chunk.iter().map(|q| p.plan(&g, q.start, q.goal).unwrap()).collect::<Vec<_>>())
                    })
                    .collect();
                handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
            });
            assert_eq!(serial, parallel, "{kind}");
            let pool = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap();
            let many = pool.install(|| p.plan_many(&g, &queries));
            for (m, s) in many.iter().zip(&serial) {
                assert_eq!(m.as_ref().unwrap(), s, "{kind}: lone queries use the pair search");
            }
        }
    }

    /// Every planner's `plan_bounded` (ALT A*) against the reference on
    /// `cost`, with landmarks computed on `base` (cell by cell at most `cost`).
    fn check_alt(base: &CostGrid, cost: &CostGrid, count: usize, seed: u64) {
        use alfd_nav::planner::Landmarks;
        let shape = cost.shape();
        let lm = Landmarks::build(&DijkstraPlanner::default(), base, &Landmarks::border_cells(shape, count)).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        for _ in 0..6 {
            let s = Cell::new(rng.gen_range(0..shape.rows as u32), rng.gen_range(0..shape.cols as u32));
            let reference = SimpleDijkstra.distances(cost, s);
            for (kind, p) in planners() {
                for _ in 0..4 {
                    let g = Cell::new(rng.gen_range(0..shape.rows as u32), rng.gen_range(0..shape.cols as u32));
                    let plan = p.plan_bounded(cost, s, g, &lm).unwrap();
                    assert!(
                        close(plan.cost, reference.cost_to(g)),
                        "{kind} L={count}: {} vs {}",
                        plan.cost,
                        reference.cost_to(g)
                    );
                    assert_eq!(plan.path.first(), Some(&s));
                    assert_eq!(plan.path.last(), Some(&g));
                    assert!(close(cost.path_cost(&plan.path), plan.cost), "{kind}: the path has the reported cost");
                }
            }
        }
    }

    #[test]
    fn alt_matches_dijkstra_on_random_grids() {
        for (seed, lo, hi) in [(21, 1.0, 1.5), (22, 0.1, 100.0), (23, 1e-3, 1e4)] {
            let g = random_grid(37, 45, seed, lo, hi);
            for count in [1, 4, 8] {
                check_alt(&g, &g, count, seed + count as u64);
            }
        }
        // many ties: few distinct costs, mostly the minimum
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(24);
        let tied: Vec<f64> = (0..40 * 40).map(|_| [1.0, 1.0, 1.0, 2.0][rng.gen_range(0..4)]).collect();
        let tied = CostGrid::new(Shape::new(40, 40), tied).unwrap();
        check_alt(&tied, &tied, 4, 25);
        check_alt(
            &CostGrid::constant(Shape::new(30, 20), 3.0).unwrap(),
            &CostGrid::constant(Shape::new(30, 20), 3.0).unwrap(),
            8,
            26,
        );
    }

    #[test]
    fn alt_is_exact_on_raised_costs_above_the_landmark_base() {
        // LEARCH's loss augmentation: a band of cells raised by a factor >= 1
        // (and, harder, large random raises) over the grid the landmarks saw.
        for (seed, lo, hi) in [(31, 1.0, 2.0), (32, 0.05, 50.0)] {
            let base = random_grid(41, 39, seed, lo, hi);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let band: Vec<(usize, f64)> = (0..base.shape().len())
                .filter(|i| (i % 39).abs_diff(i / 39) < 4)
                .map(|i| (i, base.as_slice()[i] * (1.0 + 4.0 * rng.gen_range(0.0..1.0))))
                .collect();
            let mut banded = base.clone();
            banded.set_costs(&band).unwrap();
            let wild: Vec<f64> = base.as_slice().iter().map(|&c| c * rng.gen_range(1.0..30.0)).collect();
            let wild = CostGrid::new(base.shape(), wild).unwrap();
            for count in [4, 8] {
                check_alt(&base, &banded, count, seed);
                check_alt(&base, &wild, count, seed + 1);
            }
        }
    }

    #[test]
    fn alt_with_other_shape_bounds_falls_back_to_plan() {
        use alfd_nav::planner::Landmarks;
        let g = random_grid(20, 20, 41, 1.0, 9.0);
        let other = random_grid(10, 12, 42, 1.0, 9.0);
        let lm =
            Landmarks::build(&DijkstraPlanner::default(), &other, &Landmarks::border_cells(other.shape(), 4)).unwrap();
        for (kind, p) in planners() {
            let (s, t) = (Cell::new(1, 2), Cell::new(19, 15));
            assert_eq!(p.plan_bounded(&g, s, t, &lm), p.plan(&g, s, t), "{kind}");
            assert!(p.plan_bounded(&g, s, Cell::new(20, 0), &lm).is_none());
        }
    }

    #[test]
    fn alt_is_deterministic_across_threads() {
        use alfd_nav::planner::Landmarks;
        let g = random_grid(60, 60, 43, 0.5, 20.0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(44);
        let queries: Vec<(Cell, Cell)> = (0..32)
            .map(|_| {
                (
                    Cell::new(rng.gen_range(0..60), rng.gen_range(0..60)),
                    Cell::new(rng.gen_range(0..60), rng.gen_range(0..60)),
                )
            })
            .collect();
        let p = DijkstraPlanner::default();
        let build = || Landmarks::build(&p, &g, &Landmarks::border_cells(g.shape(), 8)).unwrap();
        let lm = build();
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        assert_eq!(one.install(build), lm, "landmark fields must not depend on the thread count");
        let serial: Vec<Plan> = queries.iter().map(|&(s, t)| p.plan_bounded(&g, s, t, &lm).unwrap()).collect();
        let four = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap();
        let parallel: Vec<Plan> =
            four.install(|| queries.par_iter().map(|&(s, t)| p.plan_bounded(&g, s, t, &lm).unwrap()).collect());
        assert_eq!(serial, parallel);
    }

    #[test]
    fn plan_many_shares_starts_and_keeps_order() {
        let g = random_grid(40, 40, 9, 0.1, 100.0);
        let s = Cell::new(3, 3);
        let mut queries: Vec<PathQuery> = [(39, 39), (0, 0), (20, 5), (39, 39), (3, 3), (10, 30)]
            .iter()
            .map(|&(r, c)| PathQuery::new(s, Cell::new(r, c)))
            .collect();
        queries.insert(2, PathQuery::new(Cell::new(30, 30), Cell::new(1, 1)));
        queries.push(PathQuery::new(Cell::new(0, 40), Cell::new(1, 1)));
        let reference = SimpleDijkstra.distances(&g, s);
        for (kind, p) in planners() {
            let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
            let many = p.plan_many(&g, &queries);
            assert_eq!(many, one.install(|| p.plan_many(&g, &queries)), "{kind}: thread count must not matter");
            assert_eq!(many.len(), queries.len());
            for (q, m) in queries.iter().zip(&many) {
                let Some(m) = m else {
                    assert!(!g.shape().contains(q.start));
                    continue;
                };
                assert_eq!(m.path.first(), Some(&q.start));
                assert_eq!(m.path.last(), Some(&q.goal));
                assert!(close(g.path_cost(&m.path), m.cost));
                if q.start == s {
                    assert!(close(m.cost, reference.cost_to(q.goal)), "{kind}");
                } else {
                    assert!(close(m.cost, SimpleDijkstra.plan(&g, q.start, q.goal).unwrap().cost));
                }
            }
            assert!(many.last().unwrap().is_none());
        }
    }
}
