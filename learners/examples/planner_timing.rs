//! Quick fixed-iteration timing of the planners on one grid (thread CPU
//! time and wall time, min and median), for comparing variants on a noisy
//! machine where criterion's wall-clock means wander.
//!
//! `cargo run --release -p alfd-learners --features examples --example planner_timing -- GRID N RUNS [what...]`
//!
//! `GRID` is a raw little-endian `f64` file of `N × N` costs (the peers'
//! `grid_<n>.f64`), or `learned:SEED[:SPREAD]`: a learned-like LEARCH
//! costmap, `exp` of a log-linear mix of six bands of smooth noise
//! ([`alfd_learners::learch::synth`]) rescaled to span exactly
//! `e^±SPREAD` (default 8).
//!
//! `what` among (default: every one but `costgrid-new`):
//! * `all-bucket`, `all-radix`, `all-binary` — one-to-all Dijkstra from (0, 0);
//! * `pair-corner`, `pair-center` — default pair search (bidirectional,
//!   bucket queue) from (0, 0) to (N−1, N−1) / (N/2, N/2);
//! * `fwd-corner`, `fwd-center` — the forward pair search with early stop;
//! * `astar-corner`, `astar-center` — A* (bucket queue);
//! * `pairs-bidir`, `pairs-fwd`, `pairs-bidir-radix`, `pairs-fwd-radix` —
//!   20 random pairs at least N/3 apart (Chebyshev), as LEARCH's
//!   demonstrations are in its bench, planned one after another;
//! * `val-indep`, `val-starts-K` — a validation set as `navigation-metrics`
//!   plans it: 250 pairs at least N/8 apart through one `plan_many` call,
//!   drawn independently or sharing `K` starts (`validation_starts = K`);
//!   timed as process CPU time (all threads, 10 ms ticks) as well;
//! * `costgrid-new` — a fresh `CostGrid` with its padded layout.
//!
//! The check column is the cost found (summed over the pairs for `pairs-*`
//! and `val-*`), so variants that must agree can be compared at a glance.

use alfd_learners::learch::synth::{log_linear_cost, smooth_raster};
use alfd_learners::planner::{AStarParams, AStarPlanner, DijkstraParams, DijkstraPlanner, PairSearch, QueueKind};
use alfd_nav::PathQuery;
use alfd_nav::grid::{Cell, CostGrid, Shape};
use alfd_nav::planner::Planner;
use rand::{Rng, SeedableRng};
use std::time::Instant;

fn thread_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|x| x.parse().ok()))
        .unwrap_or(0)
}

/// CPU time of the whole process (user + system, all threads) in ms, from
/// `/proc/self/stat` (clock ticks, assumed 100 per second).
fn process_cpu_ms() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
    let rest = s.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<u64> = rest.split_whitespace().skip(11).take(2).filter_map(|x| x.parse().ok()).collect();
    f.iter().sum::<u64>() as f64 * 10.0
}

/// 250 validation queries at least `n / 8` apart: independent, or sharing `k` starts round robin.
fn validation(n: usize, k: usize) -> Vec<PathQuery> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(250 + k as u64);
    let mut cell = || Cell::new(rng.gen_range(0..n as u32), rng.gen_range(0..n as u32));
    let starts: Vec<Cell> = (0..k).map(|_| cell()).collect();
    (0..250)
        .map(|i| {
            loop {
                let (a, b) = (if k == 0 { cell() } else { starts[i % k] }, cell());
                if a.chebyshev(b) >= n as u32 / 8 && a != b {
                    break PathQuery::new(a, b);
                }
            }
        })
        .collect()
}

fn main() {
    if let Err(e) = run() {
        eprintln!("planner_timing: {e}");
        std::process::exit(1);
    }
}

/// A learned-like costmap: `exp` of a smooth log-cost rescaled to `[-spread, spread]`.
fn learned(n: usize, seed: u64, spread: f64) -> Result<CostGrid, String> {
    let shape = Shape::new(n, n);
    let features = smooth_raster(shape, 6, seed);
    let raw = log_linear_cost(&features, 0.0, &[0.8, -0.6, 0.5, 0.4, -0.3, 0.3]);
    let logs: Vec<f64> = raw.as_slice().iter().map(|c| c.ln()).collect();
    let (lo, hi) = logs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let costs = logs.iter().map(|l| (spread * (2.0 * (l - lo) / (hi - lo) - 1.0)).exp()).collect();
    CostGrid::new(shape, costs).map_err(|e| e.to_string())
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [path, n, runs, rest @ ..] = &args[..] else {
        return Err("usage: planner_timing GRID N RUNS [what...]".into());
    };
    let n: usize = n.parse().map_err(|e| format!("N: {e}"))?;
    let runs: usize = runs.parse().map_err(|e| format!("RUNS: {e}"))?;
    let grid = if let Some(spec) = path.strip_prefix("learned:") {
        let (seed, spread) = spec.split_once(':').unwrap_or((spec, "8"));
        learned(
            n,
            seed.parse().map_err(|e| format!("seed: {e}"))?,
            spread.parse().map_err(|e| format!("spread: {e}"))?,
        )?
    } else {
        let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
        let costs = bytes.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().unwrap_or([0; 8]))).collect();
        CostGrid::new(Shape::new(n, n), costs).map_err(|e| e.to_string())?
    };
    grid.padded_half();
    eprintln!("grid {n}x{n}: costs in [{:.3e}, {:.3e}]", grid.min_cost(), grid.max_cost());
    let all = [
        "all-bucket",
        "all-radix",
        "all-binary",
        "pair-corner",
        "pair-center",
        "fwd-corner",
        "fwd-center",
        "astar-corner",
        "astar-center",
        "pairs-bidir",
        "pairs-fwd",
        "pairs-bidir-radix",
        "pairs-fwd-radix",
    ];
    let what: Vec<&str> = if rest.is_empty() { all.to_vec() } else { rest.iter().map(String::as_str).collect() };
    let d = |queue, pair| DijkstraPlanner::new(DijkstraParams { queue, pair }).expect("valid");
    let (bucket, radix, binary) = (
        d(QueueKind::Bucket, PairSearch::Bidirectional),
        d(QueueKind::Radix, PairSearch::Bidirectional),
        d(QueueKind::Binary, PairSearch::Bidirectional),
    );
    let (fwd, fwd_radix) = (d(QueueKind::Bucket, PairSearch::Forward), d(QueueKind::Radix, PairSearch::Forward));
    let astar = AStarPlanner::new(AStarParams::default()).expect("valid");
    let (start, corner, center) =
        (Cell::new(0, 0), Cell::new(n as u32 - 1, n as u32 - 1), Cell::new(n as u32 / 2, n as u32 / 2));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut pairs = Vec::new();
    while pairs.len() < 20 {
        let a = Cell::new(rng.gen_range(0..n as u32), rng.gen_range(0..n as u32));
        let b = Cell::new(rng.gen_range(0..n as u32), rng.gen_range(0..n as u32));
        if a.chebyshev(b) >= n as u32 / 3 {
            pairs.push((a, b));
        }
    }
    let sum = |p: &DijkstraPlanner| pairs.iter().map(|&(a, b)| p.plan(&grid, a, b).map_or(f64::NAN, |x| x.cost)).sum();
    let sets: Vec<Vec<PathQuery>> = what
        .iter()
        .map(|w| match *w {
            "val-indep" => validation(n, 0),
            w => w.strip_prefix("val-starts-").and_then(|k| k.parse().ok()).map_or(Vec::new(), |k| validation(n, k)),
        })
        .collect();
    let mut proc_ms: Vec<Vec<f64>> = vec![Vec::new(); what.len()];
    let mut times: Vec<Vec<(f64, f64)>> = vec![Vec::new(); what.len()];
    let mut check = vec![0.0; what.len()];
    // Interleave the variants run by run so that load changes hit all alike.
    for _ in 0..runs {
        for (i, w) in what.iter().enumerate() {
            let (c0, t0, p0) = (thread_cpu_ns(), Instant::now(), process_cpu_ms());
            let c = match *w {
                w if w.starts_with("val-") => {
                    bucket.plan_many(&grid, &sets[i]).iter().map(|p| p.as_ref().map_or(f64::NAN, |p| p.cost)).sum()
                }
                "all-bucket" => bucket.distances(&grid, start).cost_to(corner),
                "all-radix" => radix.distances(&grid, start).cost_to(corner),
                "all-binary" => binary.distances(&grid, start).cost_to(corner),
                "pair-corner" => bucket.plan(&grid, start, corner).map_or(f64::NAN, |p| p.cost),
                "pair-center" => bucket.plan(&grid, start, center).map_or(f64::NAN, |p| p.cost),
                "fwd-corner" => fwd.plan(&grid, start, corner).map_or(f64::NAN, |p| p.cost),
                "fwd-center" => fwd.plan(&grid, start, center).map_or(f64::NAN, |p| p.cost),
                "astar-corner" => astar.plan(&grid, start, corner).map_or(f64::NAN, |p| p.cost),
                "astar-center" => astar.plan(&grid, start, center).map_or(f64::NAN, |p| p.cost),
                "pairs-bidir" => sum(&bucket),
                "pairs-fwd" => sum(&fwd),
                "pairs-bidir-radix" => sum(&radix),
                "pairs-fwd-radix" => sum(&fwd_radix),
                "costgrid-new" => {
                    // What a learner pays per fresh cost grid: validation + padded layout.
                    let g = CostGrid::new(grid.shape(), grid.as_slice().to_vec()).map_err(|e| e.to_string())?;
                    g.padded_half().half.len() as f64
                }
                other => return Err(format!("unknown variant {other}")),
            };
            times[i].push(((thread_cpu_ns() - c0) as f64 * 1e-6, t0.elapsed().as_secs_f64() * 1e3));
            proc_ms[i].push(process_cpu_ms() - p0);
            check[i] = c;
        }
    }
    for (i, w) in what.iter().enumerate() {
        let mut cpu: Vec<f64> = times[i].iter().map(|t| t.0).collect();
        let mut wall: Vec<f64> = times[i].iter().map(|t| t.1).collect();
        cpu.sort_by(f64::total_cmp);
        wall.sort_by(f64::total_cmp);
        let mut all = proc_ms[i].clone();
        all.sort_by(f64::total_cmp);
        eprintln!(
            "{w:>17}: cpu min {:8.2} med {:8.2} ms | wall min {:8.2} med {:8.2} ms | process cpu med {:8.0} ms | cost {:.6}",
            cpu[0],
            cpu[cpu.len() / 2],
            wall[0],
            wall[wall.len() / 2],
            all[all.len() / 2],
            check[i]
        );
    }
    Ok(())
}
