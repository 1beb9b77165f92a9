//! One LEARCH iteration over 20 demonstrations on a 1024×1024 map with 30
//! feature bands (`learch_iteration/1024x1024/20demos`).
//!
//! Inputs are built outside the timing: a raster of smooth random bands, a
//! hidden log-linear cost over six of them, 20 demonstrations optimal under
//! it, and a LEARCH state after `start` (feature statistics, loss bands) and
//! three iterations, so that the cost is a learned one rather than the
//! constant initial hypothesis (whose searches are cheaper). Each sample
//! times `step()` on a fresh copy of that state, i.e. iteration 4:
//! loss-augmented planning of every demonstration, gradient and ridge
//! regression, and the new cost map. Before the timed runs the bench prints
//! the per-phase breakdown of the first three iterations.
//!
//! The planner is the registry's `LEARCH_BENCH_PLANNER` kind (default
//! `dijkstra`), or the framework's reference `SimpleDijkstra` when that
//! kind is not registered. `LEARCH_BENCH_SIZE` overrides the map side
//! (default 1024; 256 under `cargo test --benches`).
//!
//! Landmarks: every measurement runs twice, side by side, with LEARCH's
//! `landmarks = 0` (plain pair searches; `.../20demos`) and with
//! `landmarks = LEARCH_BENCH_LANDMARKS` (default 4; ALT-guided searches with
//! one landmark table per iteration; `.../20demos-landmarks`).

#![allow(missing_docs, reason = "criterion_group! generates an undocumented function")]

use alfd_framework::config::PluginSpec;
use alfd_framework::registry::Registry;
use alfd_learners::learch::synth::{log_linear_cost, optimal_demos, smooth_raster};
use alfd_learners::learch::{LearchCostmap, LearchParams};
use alfd_nav::NavView;
use alfd_nav::planner::{Landmarks, Planner};
use alfd_nav::prelude::Shape;
use alfd_nav::test_utils::SimpleDijkstra;
use criterion::{BatchSize, BenchmarkId, Criterion, criterion_group, criterion_main};
use std::sync::Arc;
use std::time::Duration;

fn planner() -> (String, Arc<dyn Planner>) {
    let kind = std::env::var("LEARCH_BENCH_PLANNER").unwrap_or_else(|_| "dijkstra".into());
    let mut registry = Registry::new();
    registry.add_domain(alfd_nav::Navigation::domain_plugins(Default::default(), "dijkstra")).expect("two domains");
    registry.add_domain(alfd_skill::Skill::domain_plugins(Default::default())).expect("two domains");
    alfd_learners::register(&mut registry).expect("built-in plugins register once");
    match alfd_nav::planners(&registry).expect("navigation domain").build(
        &PluginSpec::of_kind(&kind),
        &registry,
        "planner",
    ) {
        Ok(p) => (kind, Arc::from(p)),
        Err(_) => ("simple-dijkstra (reference)".into(), Arc::new(SimpleDijkstra)),
    }
}

fn bench(c: &mut Criterion) {
    // `cargo bench` passes --bench; `cargo test --benches` (CI) does not and
    // only needs the bench to run, so it gets a small map
    let default_side = if std::env::args().any(|a| a == "--bench") { 1024 } else { 256 };
    let side: usize = std::env::var("LEARCH_BENCH_SIZE").ok().and_then(|s| s.parse().ok()).unwrap_or(default_side);
    let shape = Shape::new(side, side);
    let (planner_name, planner) = planner();
    let features = Arc::new(smooth_raster(shape, 30, 7));
    let truth = log_linear_cost(&features, 0.0, &[0.8, -0.6, 0.5, 0.4, -0.3, 0.3]);
    let data = optimal_demos(&*planner, &truth, 20, (side / 3) as u32, 11);
    let view = NavView { features, planner, cell_size_m: 1.0, min_separation: 2 };
    let landmarks: usize = std::env::var("LEARCH_BENCH_LANDMARKS").ok().and_then(|s| s.parse().ok()).unwrap_or(4);
    let learner_with = |landmarks: usize| {
        LearchCostmap::new(LearchParams { landmarks, landmark_threshold: 0.0, ..LearchParams::default() })
            .expect("default params are valid")
    };
    let (learner_off, learner_on) = (learner_with(0), learner_with(landmarks));
    let cells: usize = data.demos.iter().map(|d| d.path.len()).sum();
    eprintln!("learch bench: {side}x{side}, 30 bands, 20 demos ({cells} cells), planner {planner_name}");
    let mut warmed = Vec::new();
    for (label, learner) in [("landmarks off", &learner_off), ("landmarks on", &learner_on)] {
        let state = learner.start(&view, &data).expect("synthetic demonstrations are valid");
        let mut warm = state.clone();
        eprintln!(" {label}:");
        for _ in 0..3 {
            let r = warm.step().expect("iteration");
            eprintln!(
                "  iteration {}: planning {:.1} ms, regression {:.1} ms ({} points), cost map {:.1} ms, objective {:.6}",
                r.iteration,
                r.planning.as_secs_f64() * 1e3,
                r.regression.as_secs_f64() * 1e3,
                r.points,
                r.cost_map.as_secs_f64() * 1e3,
                r.objective
            );
        }
        warmed.push((state, warm));
    }

    if std::env::var("LEARCH_BENCH_CPU").is_ok() {
        cpu_breakdown(&warmed[0].0, &warmed[0].1, &warmed[1].1, &data, &truth, landmarks);
    }

    let mut group = c.benchmark_group("learch_iteration");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    for ((_, warm), name) in warmed.iter().zip(["20demos", "20demos-landmarks"]) {
        group.bench_function(BenchmarkId::new(format!("{side}x{side}"), name), |b| {
            b.iter_batched_ref(
                || warm.clone(),
                |s| {
                    let r = s.step().expect("iteration");
                    assert!(r.objective > 0.0 && r.objective <= 1.0, "objective {}", r.objective);
                    assert!(r.points > 0);
                    r
                },
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

/// CPU time of the calling thread in nanoseconds (Linux schedstat), or
/// `None` where unavailable. On a loaded machine wall-clock phases mostly
/// measure waiting for a core; CPU time of a 1-thread run does not.
fn cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat").ok()?.split_whitespace().next()?.parse().ok()
}

/// `LEARCH_BENCH_CPU=1`: CPU time per pair search of both planners on the
/// initial, a learned (3 iterations) and the hidden cost, plain and guided
/// by `landmarks` border landmarks (with the CPU time to build them and the
/// share of the map each search must settle), and the CPU time of
/// iterations 1 and 4 on one thread with landmarks off and on, with the
/// wall-clock phase shares scaled to it.
fn cpu_breakdown(
    state: &alfd_learners::learch::LearchState<'_>,
    warm: &alfd_learners::learch::LearchState<'_>,
    warm_on: &alfd_learners::learch::LearchState<'_>,
    data: &alfd_nav::NavDataset,
    truth: &alfd_nav::grid::CostGrid,
    landmarks: usize,
) {
    if cpu_ns().is_none() {
        eprintln!("  (no /proc/thread-self/schedstat: CPU breakdown skipped)");
        return;
    }
    let cpu = || cpu_ns().unwrap_or(0);
    let mut registry = Registry::new();
    registry.add_domain(alfd_nav::Navigation::domain_plugins(Default::default(), "dijkstra")).expect("two domains");
    registry.add_domain(alfd_skill::Skill::domain_plugins(Default::default())).expect("two domains");
    alfd_learners::register(&mut registry).expect("built-in plugins register once");
    let truth = Arc::new(truth.clone());
    for kind in ["dijkstra", "a-star"] {
        let Ok(planner) = alfd_nav::planners(&registry).expect("navigation domain").build(
            &PluginSpec::of_kind(kind),
            &registry,
            "planner",
        ) else {
            continue;
        };
        for (name, grid) in [("initial", state.cost()), ("learned", warm.cost()), ("hidden", &truth)] {
            let t = cpu();
            for d in &data.demos {
                let plan = planner.plan(grid, d.path[0], d.path[d.path.len() - 1]).expect("reachable");
                assert!(plan.cost > 0.0);
            }
            let per = (cpu() - t) as f64 / data.demos.len() as f64 / 1e6;
            // share of the map an exact early-stopped search must settle:
            // every cell nearer the start than the goal is
            let settled: f64 = data.demos[..4]
                .iter()
                .map(|d| {
                    let field = planner.distances(grid, d.path[0]);
                    let goal = field.cost_to(d.path[d.path.len() - 1]);
                    field.costs().iter().filter(|&&c| c < goal).count() as f64 / field.costs().len() as f64
                })
                .sum::<f64>()
                / 4.0;
            eprintln!(
                "  cpu: {kind} pair search on the {name} cost: {per:.1} ms (nearer than the goal: {:.0}% of the map)",
                settled * 100.0
            );
            if landmarks == 0 {
                continue;
            }
            // ALT: build the table once (one thread), then guided pair searches
            let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a 1-thread pool");
            let cells = Landmarks::border_cells(grid.shape(), landmarks);
            let (lm, build) = one.install(|| {
                let t = cpu(); // on the pool's thread, which does the work
                let lm = Landmarks::build(&*planner, grid, &cells).expect("landmark fields");
                (lm, (cpu() - t) as f64 / 1e6)
            });
            let t = cpu();
            for d in &data.demos {
                let (s, g) = (d.path[0], d.path[d.path.len() - 1]);
                let plan = planner.plan_bounded(grid, s, g, &lm).expect("reachable");
                assert!(plan.cost > 0.0);
            }
            let per_alt = (cpu() - t) as f64 / data.demos.len() as f64 / 1e6;
            // share an exact A* must settle: cells with d(s, v) + h(v) < d(s, g)
            let settled_alt: f64 = data.demos[..4]
                .iter()
                .map(|d| {
                    let (s, g) = (d.path[0], d.path[d.path.len() - 1]);
                    let field = planner.distances(grid, s);
                    let goal = field.cost_to(g);
                    let shape = grid.shape();
                    let n = (0..shape.len())
                        .filter(|&i| field.costs()[i] + lm.lower_bound(shape.cell(i), g).unwrap_or(0.0) < goal)
                        .count();
                    n as f64 / shape.len() as f64
                })
                .sum::<f64>()
                / 4.0;
            eprintln!(
                "  cpu: {kind} ALT pair search (L={landmarks}) on the {name} cost: {per_alt:.1} ms \
                 (must settle {:.1}% of the map); landmark table {build:.1} ms = {:.1} plain searches",
                settled_alt * 100.0,
                build / per
            );
        }
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a 1-thread pool");
    pool.install(|| {
        for (from, label) in [(state, "off"), (warm, "off"), (warm_on, "on")] {
            let mut one = from.clone();
            let (t, wall) = (cpu(), std::time::Instant::now());
            let r = one.step().expect("iteration");
            let total = (cpu() - t) as f64 / 1e6;
            let k = total / (wall.elapsed().as_secs_f64() * 1e3);
            eprintln!(
                "  cpu, 1 thread, landmarks {label}, iteration {}: {total:.1} ms = planning {:.1} + regression {:.1} + cost map {:.1} (objective {:.6})",
                r.iteration,
                r.planning.as_secs_f64() * 1e3 * k,
                r.regression.as_secs_f64() * 1e3 * k,
                r.cost_map.as_secs_f64() * 1e3 * k,
                r.objective
            );
        }
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
