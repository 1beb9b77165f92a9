//! A fixed workload of LEARCH pair searches for instruction counts
//! (`valgrind --tool=callgrind`) and side-by-side CPU-time ratios of two
//! builds: no criterion, no warm-up loop, the same work every run.
//!
//! ```text
//! cargo bench -p alfd-learners --features bench --bench pair_kernel --no-run
//! PAIR_KERNEL_SIZE=1024 PAIR_KERNEL_SEARCHES=20 PAIR_KERNEL_STEPS=1 target/release/deps/pair_kernel-*
//! ```
//!
//! The inputs are those of the `learch` bench (30 smooth bands, the hidden
//! log-linear cost, 20 optimal demonstrations at least side/3 apart, default
//! `LearchParams`, the `dijkstra` planner: bidirectional bucket-queue
//! pairs), built on one thread. After three LEARCH iterations (the learned
//! cost) it times, on this thread's CPU clock:
//! * `PAIR_KERNEL_SEARCHES` pair searches (default 20: each demonstration's
//!   endpoints once) on the learned cost;
//! * `PAIR_KERNEL_STEPS` LEARCH iterations (default 1; iteration 4 on a
//!   fresh copy of the state each time: loss-augmented planning of all 20
//!   demonstrations, regression, cost map).
//!
//! It prints one line per part with the CPU milliseconds and a checksum of
//! the results (sum of path costs and lengths, bit pattern of the objective),
//! so two builds can be checked to compute the same thing.

#![allow(missing_docs, reason = "a benchmark binary")]
#![allow(clippy::print_stdout, reason = "a benchmark binary prints its measurements")]

use alfd_learners::learch::synth::{log_linear_cost, optimal_demos, smooth_raster};
use alfd_learners::learch::{LearchCostmap, LearchParams};
use alfd_learners::planner::{DijkstraParams, DijkstraPlanner};
use alfd_nav::NavView;
use alfd_nav::planner::Planner;
use alfd_nav::prelude::Shape;
use std::sync::Arc;

/// CPU time of the calling thread in nanoseconds (Linux schedstat; 0 elsewhere).
fn cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

fn env(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

fn main() {
    let side = env("PAIR_KERNEL_SIZE", 1024);
    let searches = env("PAIR_KERNEL_SEARCHES", 20);
    let steps = env("PAIR_KERNEL_STEPS", 1);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a 1-thread pool");
    pool.install(|| {
        let shape = Shape::new(side, side);
        let planner: Arc<dyn Planner> =
            Arc::new(DijkstraPlanner::new(DijkstraParams::default()).expect("default params are valid"));
        let features = Arc::new(smooth_raster(shape, 30, 7));
        let truth = log_linear_cost(&features, 0.0, &[0.8, -0.6, 0.5, 0.4, -0.3, 0.3]);
        let data = optimal_demos(&*planner, &truth, 20, (side / 3) as u32, 11);
        let view = NavView { features, planner: planner.clone(), cell_size_m: 1.0, min_separation: 2 };
        let learner = LearchCostmap::new(LearchParams::default()).expect("default params are valid");
        let mut warm = learner.start(&view, &data).expect("synthetic demonstrations are valid");
        for _ in 0..3 {
            warm.step().expect("iteration");
        }
        let grid = warm.cost().clone();
        let (mut cost_sum, mut len_sum) = (0.0f64, 0usize);
        let t = cpu_ns();
        for i in 0..searches {
            let d = &data.demos[i % data.demos.len()];
            let plan = planner.plan(&grid, d.path[0], d.path[d.path.len() - 1]).expect("reachable");
            cost_sum += plan.cost;
            len_sum += plan.path.len();
        }
        let ms = (cpu_ns() - t) as f64 / 1e6;
        println!(
            "pairs {searches}: {ms:.1} ms cpu, {:.2} ms per search; checksum cost {:016x} cells {len_sum}",
            ms / searches.max(1) as f64,
            cost_sum.to_bits()
        );
        for _ in 0..steps {
            let mut s = warm.clone();
            let t = cpu_ns();
            let r = s.step().expect("iteration");
            let ms = (cpu_ns() - t) as f64 / 1e6;
            println!(
                "step {}: {ms:.1} ms cpu (planning {:.1} ms wall); objective {:016x}; cost[0] {:016x}",
                r.iteration,
                r.planning.as_secs_f64() * 1e3,
                r.objective.to_bits(),
                s.cost().as_slice()[0].to_bits()
            );
        }
    });
}
