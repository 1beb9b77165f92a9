//! Quick fixed-iteration timing of the planners on one grid (thread CPU
//! time and wall time, min and median), for comparing variants on a noisy
//! machine where criterion's wall-clock means wander.
//!
//! `cargo run --release -p alfd-learners --example planner_timing -- GRID.f64 N RUNS [what...]`
//! with `what` among `all-bucket`, `all-radix`, `all-binary`, `pair-corner`,
//! `pair-center`, `astar-corner`, `astar-center`, `costgrid-new` (a fresh
//! `CostGrid` with its padded layout) (default: all but `costgrid-new`).

use alfd_framework::grid::{Cell, CostGrid, Shape};
use alfd_framework::planner::Planner;
use alfd_learners::planner::{AStarParams, AStarPlanner, DijkstraParams, DijkstraPlanner, QueueKind};
use std::time::Instant;

fn thread_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|x| x.parse().ok()))
        .unwrap_or(0)
}

fn main() {
    if let Err(e) = run() {
        eprintln!("planner_timing: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [path, n, runs, rest @ ..] = &args[..] else {
        return Err("usage: planner_timing GRID.f64 N RUNS [what...]".into());
    };
    let n: usize = n.parse().map_err(|e| format!("N: {e}"))?;
    let runs: usize = runs.parse().map_err(|e| format!("RUNS: {e}"))?;
    let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    let costs = bytes.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().unwrap_or([0; 8]))).collect();
    let grid = CostGrid::new(Shape::new(n, n), costs).map_err(|e| e.to_string())?;
    grid.padded_half();
    let all = ["all-bucket", "all-radix", "all-binary", "pair-corner", "pair-center", "astar-corner", "astar-center"];
    let what: Vec<&str> = if rest.is_empty() { all.to_vec() } else { rest.iter().map(String::as_str).collect() };
    let d = |q| DijkstraPlanner::new(DijkstraParams { queue: q }).expect("valid");
    let (bucket, radix, binary) = (d(QueueKind::Bucket), d(QueueKind::Radix), d(QueueKind::Binary));
    let astar = AStarPlanner::new(AStarParams::default()).expect("valid");
    let (start, corner, center) =
        (Cell::new(0, 0), Cell::new(n as u32 - 1, n as u32 - 1), Cell::new(n as u32 / 2, n as u32 / 2));
    let mut times: Vec<Vec<(f64, f64)>> = vec![Vec::new(); what.len()];
    let mut check = vec![0.0; what.len()];
    // Interleave the variants run by run so that load changes hit all alike.
    for _ in 0..runs {
        for (i, w) in what.iter().enumerate() {
            let (c0, t0) = (thread_cpu_ns(), Instant::now());
            let c = match *w {
                "all-bucket" => bucket.distances(&grid, start).cost_to(corner),
                "all-radix" => radix.distances(&grid, start).cost_to(corner),
                "all-binary" => binary.distances(&grid, start).cost_to(corner),
                "pair-corner" => bucket.plan(&grid, start, corner).map_or(f64::NAN, |p| p.cost),
                "pair-center" => bucket.plan(&grid, start, center).map_or(f64::NAN, |p| p.cost),
                "astar-corner" => astar.plan(&grid, start, corner).map_or(f64::NAN, |p| p.cost),
                "astar-center" => astar.plan(&grid, start, center).map_or(f64::NAN, |p| p.cost),
                "costgrid-new" => {
                    // What a learner pays per fresh cost grid: validation + padded layout.
                    let g = CostGrid::new(grid.shape(), grid.as_slice().to_vec()).map_err(|e| e.to_string())?;
                    g.padded_half().half.len() as f64
                }
                other => return Err(format!("unknown variant {other}")),
            };
            times[i].push(((thread_cpu_ns() - c0) as f64 * 1e-6, t0.elapsed().as_secs_f64() * 1e3));
            check[i] = c;
        }
    }
    for (i, w) in what.iter().enumerate() {
        let mut cpu: Vec<f64> = times[i].iter().map(|t| t.0).collect();
        let mut wall: Vec<f64> = times[i].iter().map(|t| t.1).collect();
        cpu.sort_by(f64::total_cmp);
        wall.sort_by(f64::total_cmp);
        eprintln!(
            "{w:>13}: cpu min {:8.2} med {:8.2} ms | wall min {:8.2} med {:8.2} ms | cost {:.6}",
            cpu[0],
            cpu[cpu.len() / 2],
            wall[0],
            wall[wall.len() / 2],
            check[i]
        );
    }
    Ok(())
}
