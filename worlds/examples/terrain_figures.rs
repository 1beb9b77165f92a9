//! Generates a `synthetic-terrain` world, times it, and writes its scene
//! figures (true cost, imagery composite, terrain classes) as PNG files.
//!
//! `cargo run --release -p alfd-worlds --features examples --example terrain_figures -- [SIZE] [SEED] [OUT_DIR] [--time-only]`
//! (defaults: 512, 1, /tmp/alfd-terrain). `--time-only` generates three
//! times, prints the wall times and writes nothing.

use alfd_framework::error::Error;
use alfd_framework::evaluator::EvaluatorFactory;
use alfd_framework::oracle::OracleFactory;
use alfd_framework::report::render::render;
use alfd_framework::rng::stream;
use alfd_nav::test_utils::SimpleDijkstra;
use alfd_worlds::nav::expert::{OptimalExpertFactory, OptimalExpertParams};
use alfd_worlds::nav::metrics::{NavigationMetricsFactory, NavigationMetricsParams};
use alfd_worlds::nav::synthetic::{SyntheticTerrain, SyntheticTerrainParams};
use std::sync::Arc;
use std::time::Instant;

fn run() -> Result<(), Error> {
    let args: Vec<String> = std::env::args().collect();
    let size: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(512);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let out = std::path::PathBuf::from(args.get(3).cloned().unwrap_or_else(|| "/tmp/alfd-terrain".into()));
    std::fs::create_dir_all(&out).map_err(|e| Error::io(&out, e))?;
    let world = SyntheticTerrain::new(SyntheticTerrainParams { size, ..Default::default() });
    if args.iter().any(|a| a == "--time-only") {
        for k in 0..3 {
            let t = Instant::now();
            let scene = world.scene(Arc::new(SimpleDijkstra), seed + k)?;
            eprintln!("synthetic-terrain {size}x{size}: {:.3} s", t.elapsed().as_secs_f64());
            drop(scene);
        }
        return Ok(());
    }
    let t = Instant::now();
    let scene = world.scene(Arc::new(SimpleDijkstra), seed)?;
    eprintln!("synthetic-terrain {size}x{size}: generated in {:.3} s", t.elapsed().as_secs_f64());
    let cm = scene.truth.classes.as_ref().map(Arc::clone);
    if let Some(cm) = cm {
        let mut counts = vec![0usize; cm.names.len()];
        for &k in cm.classes.as_slice() {
            counts[k as usize] += 1;
        }
        for (n, c) in cm.names.iter().zip(&counts) {
            eprintln!("  {n:>16}: {:5.1} %", 100.0 * *c as f64 / cm.classes.as_slice().len() as f64);
        }
    }
    let oracle = OptimalExpertFactory::new(OptimalExpertParams::default()).make(&scene)?;
    let params = NavigationMetricsParams { validation_pairs: 1, ..Default::default() };
    let eval = NavigationMetricsFactory::new(params).make(&scene, oracle.as_ref(), &mut stream(seed, "e", 0))?;
    for fig in eval.scene_figures() {
        for (ext, bytes) in render(&fig)? {
            let p = out.join(format!("{}_{size}.{ext}", fig.name()));
            std::fs::write(&p, bytes).map_err(|e| Error::io(&p, e))?;
            eprintln!("  wrote {}", p.display());
        }
    }
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
