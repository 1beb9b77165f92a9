//! How much do landmark (ALT) lower bounds save LEARCH? Two measurements on
//! the bench world (smooth random bands, a hidden log-linear cost, optimal
//! demonstrations):
//!
//! 1. the share of the map an exact search must settle between the
//!    demonstrations' endpoints on a learned cost (3 LEARCH iterations):
//!    forward Dijkstra (cells nearer the start than the goal), bidirectional
//!    (cells nearer either end than half the distance) and A* with landmark
//!    bounds (cells with `d(s, v) + h(v) < d(s, g)`), for 4 and 8 landmarks
//!    placed on the border (`Landmarks::border_cells`) or by farthest-point
//!    selection;
//! 2. the wall time of whole LEARCH fits with `landmarks = 0` and
//!    `landmarks = LANDMARKS` (default 8; default params otherwise), run
//!    back to back;
//! 3. with `REUSE=1`, whether an earlier iteration's distance field, scaled
//!    by `α = min c_k / c_r`, bounds this iteration's searches tightly
//!    enough to pay (see `docs/perf/learch.md`).
//!
//! ```text
//! cargo run --release -p alfd-learners --features examples --example learch_landmarks
//! SIDE=1024 DEMOS=60 ITERS=30 cargo run --release -p alfd-learners --features examples --example learch_landmarks
//! ```
//! `SIDE` (map side, default 1024), `DEMOS` (default 60), `ITERS` (LEARCH
//! iterations per fit, default 30), `SKIP_SHARE=1` skips part 1, `SKIP_FIT=1` part 2, `REUSE=1` adds part 3.

#![allow(clippy::print_stdout, reason = "an example reports on stdout")]

use alfd_framework::learner::Learner;
use alfd_framework::rng::stream;
use alfd_learners::learch::synth::{log_linear_cost, optimal_demos, smooth_raster};
use alfd_learners::learch::{LearchCostmap, LearchParams};
use alfd_learners::planner::{DijkstraParams, DijkstraPlanner, QueueKind};
use alfd_nav::grid::{Cell, CostGrid};
use alfd_nav::planner::{DistanceField, Landmarks, Planner};
use alfd_nav::prelude::Shape;
use alfd_nav::{NavDataset, NavView};
use std::sync::Arc;
use std::time::Instant;

/// CPU time of the calling thread in seconds (Linux schedstat; wall time elsewhere).
fn cpu_secs(wall: Instant) -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|x| x.parse::<f64>().ok()))
        .map_or_else(|| wall.elapsed().as_secs_f64(), |ns| ns / 1e9)
}

fn env(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// Farthest-point landmarks: start at the cell farthest from the centre,
/// then repeatedly add the cell farthest from all chosen ones.
fn farthest_cells(planner: &dyn Planner, cost: &CostGrid, count: usize) -> Vec<Cell> {
    let shape = cost.shape();
    let argmax = |v: &[f64]| (0..v.len()).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap_or(0);
    let centre = planner.distances(cost, Cell::new((shape.rows / 2) as u32, (shape.cols / 2) as u32));
    let mut cells = vec![shape.cell(argmax(centre.costs()))];
    let mut nearest: Vec<f64> = planner.distances(cost, cells[0]).costs().to_vec();
    while cells.len() < count {
        let next = shape.cell(argmax(&nearest));
        let f = planner.distances(cost, next);
        for (m, &d) in nearest.iter_mut().zip(f.costs()) {
            *m = m.min(d);
        }
        cells.push(next);
    }
    cells
}

fn settled_shares(planner: &dyn Planner, cost: &CostGrid, data: &NavDataset) -> Result<(), String> {
    let shape = cost.shape();
    let total = shape.len() as f64;
    let sample: Vec<(Cell, Cell)> = data.demos.iter().take(10).map(|d| (d.path[0], d.path[d.path.len() - 1])).collect();
    let fields: Vec<(DistanceField, DistanceField)> =
        sample.iter().map(|&(s, g)| (planner.distances(cost, s), planner.distances(cost, g))).collect();
    let (mut forward, mut bidir) = (0.0, 0.0);
    for (&(_, g), (ds, dg)) in sample.iter().zip(&fields) {
        let mu = ds.cost_to(g);
        forward += ds.costs().iter().filter(|&&x| x < mu).count() as f64 / total;
        let both = ds.costs().iter().zip(dg.costs()).filter(|&(&x, &y)| x < mu / 2.0 || y < mu / 2.0).count();
        bidir += both as f64 / total;
    }
    let n = sample.len() as f64;
    println!(
        "settled share (mean of {} demos): forward {:.3}, bidirectional {:.3}",
        sample.len(),
        forward / n,
        bidir / n
    );
    for count in [4, 8] {
        for (placement, cells) in
            [("border", Landmarks::border_cells(shape, count)), ("farthest", farthest_cells(planner, cost, count))]
        {
            let lm = Landmarks::build(planner, cost, &cells).map_err(|e| e.to_string())?;
            let mut alt = 0.0;
            for (&(_, g), (ds, _)) in sample.iter().zip(&fields) {
                let mu = ds.cost_to(g);
                let inside = (0..shape.len())
                    .filter(|&i| ds.costs()[i] + lm.lower_bound(shape.cell(i), g).unwrap_or(0.0) < mu)
                    .count();
                alt += inside as f64 / total;
            }
            println!("  ALT L={count} {placement:8}: {:.3}", alt / n);
        }
    }
    Ok(())
}

/// `cost` with LEARCH's default loss band around `path` raised: cells within
/// `radius` of the path (Euclidean to the nearest path cell, `d`) by
/// `(1 − λ min(1, d / radius)) / (1 − λ)` with λ = 0.25, radius 2.
fn augmented(cost: &CostGrid, path: &[Cell]) -> Result<CostGrid, String> {
    let (lambda, radius) = (0.25f64, 2.0f64);
    let shape = cost.shape();
    let mut nearest = std::collections::BTreeMap::<usize, f64>::new();
    for c in path {
        for dr in -2i64..=2 {
            for dc in -2i64..=2 {
                let (r, k) = (c.row as i64 + dr, c.col as i64 + dc);
                if r < 0 || k < 0 || r >= shape.rows as i64 || k >= shape.cols as i64 {
                    continue;
                }
                let d = ((dr * dr + dc * dc) as f64).sqrt();
                let i = shape.index(Cell::new(r as u32, k as u32));
                let e = nearest.entry(i).or_insert(f64::INFINITY);
                *e = e.min(d);
            }
        }
    }
    let raised: Vec<(usize, f64)> = nearest
        .into_iter()
        .filter(|&(_, d)| d < radius)
        .map(|(i, d)| (i, cost.as_slice()[i] * ((1.0 - lambda * (d / radius).min(1.0)) / (1.0 - lambda))))
        .collect();
    let mut g = cost.clone();
    g.set_costs(&raised).map_err(|e| e.to_string())?;
    Ok(g)
}

/// Settled share and CPU-ish wall time of plain and ALT pair searches on
/// the loss-augmented costs of the first demonstrations (landmarks on the base).
fn augmented_shares(planner: &dyn Planner, cost: &CostGrid, data: &NavDataset) -> Result<(), String> {
    let shape = cost.shape();
    let total = shape.len() as f64;
    for count in [4, 8] {
        let lm = Landmarks::build(planner, cost, &Landmarks::border_cells(shape, count)).map_err(|e| e.to_string())?;
        let (mut share, mut share_base, mut t_plain, mut t_alt, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut t_radix = 0.0;
        let radix = DijkstraPlanner::new(DijkstraParams { queue: QueueKind::Radix, ..DijkstraParams::default() })
            .map_err(|e| e.to_string())?;
        for d in data.demos.iter().take(10) {
            let (s, g) = (d.path[0], d.path[d.path.len() - 1]);
            let aug = augmented(cost, &d.path)?;
            let _ = aug.padded_half(); // built once per grid: keep it out of the timings
            let ds = planner.distances(&aug, s);
            let mu = ds.cost_to(g);
            let inside = (0..shape.len())
                .filter(|&i| ds.costs()[i] + lm.lower_bound(shape.cell(i), g).unwrap_or(0.0) < mu)
                .count();
            share += inside as f64 / total;
            let db = planner.distances(cost, s);
            let mub = db.cost_to(g);
            let inside_base = (0..shape.len())
                .filter(|&i| db.costs()[i] + lm.lower_bound(shape.cell(i), g).unwrap_or(0.0) < mub)
                .count();
            share_base += inside_base as f64 / total;
            let w = Instant::now();
            let t = cpu_secs(w);
            let a = planner.plan(&aug, s, g).ok_or("no path")?;
            t_plain += cpu_secs(w) - t;
            let t = cpu_secs(w);
            let b = planner.plan_bounded(&aug, s, g, &lm).ok_or("no path")?;
            t_alt += cpu_secs(w) - t;
            let t = cpu_secs(w);
            let c = radix.plan_bounded(&aug, s, g, &lm).ok_or("no path")?;
            t_radix += cpu_secs(w) - t;
            assert!((a.cost - b.cost).abs() <= 1e-9 * a.cost, "ALT must be exact");
            assert!((a.cost - c.cost).abs() <= 1e-9 * a.cost, "ALT must be exact");
            n += 1.0;
        }
        println!(
            "  augmented, L={count} border: ALT must settle {:.3} (base cost {:.3}); CPU per search: plain {:.1} ms, \
             ALT {:.1} ms (Dial ring where one fits), ALT {:.1} ms (radix heap)",
            share / n,
            share_base / n,
            t_plain / n * 1e3,
            t_alt / n * 1e3,
            t_radix / n * 1e3
        );
    }
    Ok(())
}

/// Part 3 (`REUSE=1`): can the previous iteration's search bound this one?
/// Each iteration multiplies every cell's cost by `exp(η h)`, so with
/// `α = min_v c_k(v) / c_r(v)` the field `α · D_r(·, g)` of an earlier
/// iteration `r` (on its augmented cost; the loss factor is the same every
/// iteration) is a consistent lower bound for iteration `k`. Prints `α` and
/// the share of the map A* with that bound must settle, against the
/// bidirectional share, for `r = k − 1` and for `r` fixed at iteration 2.
fn reuse_shares(
    planner: &dyn Planner,
    state: &mut alfd_learners::learch::LearchState<'_>,
    data: &NavDataset,
    iters: usize,
) -> Result<(), String> {
    let sample: Vec<&alfd_nav::Demonstration> = data.demos.iter().take(5).collect();
    let ends = |d: &alfd_nav::Demonstration| (d.path[0], d.path[d.path.len() - 1]);
    let to_goal = |cost: &CostGrid| -> Result<Vec<DistanceField>, String> {
        sample.iter().map(|d| Ok(planner.distances(&augmented(cost, &d.path)?, ends(d).1))).collect()
    };
    state.step().map_err(|e| e.to_string())?;
    let mut prev_cost = state.cost().clone();
    let mut prev = to_goal(&prev_cost)?;
    let (fixed_cost, fixed) = (prev_cost.clone(), to_goal(&prev_cost)?);
    for k in 2..=iters {
        state.step().map_err(|e| e.to_string())?;
        let cost = state.cost().clone();
        let ratio_min = |old: &CostGrid| {
            cost.as_slice().iter().zip(old.as_slice()).map(|(a, b)| a / b).fold(f64::INFINITY, f64::min)
        };
        let (alpha, alpha_fixed) = (ratio_min(&prev_cost), ratio_min(&fixed_cost));
        let total = cost.shape().len() as f64;
        let (mut bi, mut reuse, mut reuse_fixed) = (0.0, 0.0, 0.0);
        let now = to_goal(&cost)?;
        for (j, d) in sample.iter().enumerate() {
            let (s, g) = ends(d);
            let ds = planner.distances(&augmented(&cost, &d.path)?, s);
            let mu = ds.cost_to(g);
            let dg = &now[j];
            bi += ds.costs().iter().zip(dg.costs()).filter(|&(&x, &y)| x < mu / 2.0 || y < mu / 2.0).count() as f64;
            reuse += ds.costs().iter().zip(prev[j].costs()).filter(|&(&x, &y)| x + alpha * y < mu).count() as f64;
            reuse_fixed +=
                ds.costs().iter().zip(fixed[j].costs()).filter(|&(&x, &y)| x + alpha_fixed * y < mu).count() as f64;
        }
        let n = sample.len() as f64 * total;
        println!(
            "iteration {k:2}: alpha(k-1) {alpha:.4} alpha(2) {alpha_fixed:.4} | settled: bidirectional {:.3}, bound from k-1 {:.3}, bound from 2 {:.3}",
            bi / n,
            reuse / n,
            reuse_fixed / n
        );
        prev = now;
        prev_cost = cost;
    }
    Ok(())
}

fn main() -> Result<(), String> {
    let side = env("SIDE", 1024);
    let demos = env("DEMOS", 60);
    let iterations = env("ITERS", 30);
    let shape = Shape::new(side, side);
    let planner: Arc<dyn Planner> = Arc::new(DijkstraPlanner::default());
    let features = Arc::new(smooth_raster(shape, 30, 7));
    let truth = log_linear_cost(&features, 0.0, &[0.8, -0.6, 0.5, 0.4, -0.3, 0.3]);
    let data = optimal_demos(&*planner, &truth, demos, (side / 3) as u32, 11);
    let view = NavView { features, planner: planner.clone(), cell_size_m: 1.0, min_separation: 2 };
    println!("{side}x{side}, 30 bands, {demos} demonstrations, planner dijkstra");

    if std::env::var("SKIP_SHARE").is_err() {
        let learner = LearchCostmap::new(LearchParams::default()).map_err(|e| e.to_string())?;
        let mut state = learner.start(&view, &data).map_err(|e| e.to_string())?;
        for _ in 0..3 {
            state.step().map_err(|e| e.to_string())?;
        }
        println!("learned cost after 3 iterations:");
        settled_shares(&*planner, state.cost(), &data)?;
        augmented_shares(&*planner, state.cost(), &data)?;
    }

    if std::env::var("REUSE").is_ok() {
        let learner = LearchCostmap::new(LearchParams::default()).map_err(|e| e.to_string())?;
        let mut state = learner.start(&view, &data).map_err(|e| e.to_string())?;
        reuse_shares(&*planner, &mut state, &data, iterations)?;
    }

    if std::env::var("SKIP_FIT").is_err() {
        for landmarks in [0, env("LANDMARKS", 8)] {
            let params = LearchParams { iterations, landmarks, ..LearchParams::default() };
            let learner = LearchCostmap::new(params).map_err(|e| e.to_string())?;
            let t = Instant::now();
            let model = learner.fit(&view, &data, &mut stream(0, "fit", 0)).map_err(|e| e.to_string())?;
            let secs = t.elapsed().as_secs_f64();
            let get = |k: &str| model.diagnostics.iter().find(|(n, _)| n == k).map_or(f64::NAN, |(_, v)| *v);
            println!(
                "fit, {iterations} iterations, landmarks {landmarks}: {secs:.1} s wall; objective last {:.9}, training cost ratio last {:.9}",
                get("training_objective_last"),
                get("training_cost_ratio_last")
            );
        }
    }
    Ok(())
}
