//! Writes a `synthetic-terrain` world as the files a `raster` world reads:
//! `features.npy` (rows x cols x 30, float32), `true_cost.npy` (rows x cols,
//! float64: the `optimal-expert` default class table + slope term) and
//! `band_names.txt`. Useful to try the raster loader, or to hand the
//! simulated survey to another tool.
//!
//! `cargo run --release -p alfd-worlds --features examples --example export_raster -- SIZE SEED OUT_DIR`
//!
//! `configs/data/raster_demo/` was made with `-- 64 3 configs/data/raster_demo`.

use alfd_framework::error::{ConfigError, Error};
use alfd_nav::test_utils::SimpleDijkstra;
use alfd_worlds::nav::expert::{OptimalExpertParams, true_cost};
use alfd_worlds::nav::npy;
use alfd_worlds::nav::synthetic::{SyntheticTerrain, SyntheticTerrainParams};
use std::path::PathBuf;
use std::sync::Arc;

fn run() -> Result<(), Error> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(size), Some(seed), Some(out)) = (
        args.get(1).and_then(|s| s.parse::<usize>().ok()),
        args.get(2).and_then(|s| s.parse::<u64>().ok()),
        args.get(3).map(PathBuf::from),
    ) else {
        return Err(ConfigError::Usage("usage: export_raster SIZE SEED OUT_DIR".into()).into());
    };
    std::fs::create_dir_all(&out).map_err(|e| Error::io(&out, e))?;
    let world = SyntheticTerrain::new(SyntheticTerrainParams { size, ..Default::default() });
    let scene = world.scene(Arc::new(SimpleDijkstra), seed)?;
    let f = &scene.view.features;
    let shape = f.shape();
    npy::write_f32(&out.join("features.npy"), &[shape.rows, shape.cols, f.bands()], f.as_slice())?;
    let cost = true_cost(&scene.truth, shape, &OptimalExpertParams::default())?;
    npy::write_f64(&out.join("true_cost.npy"), &[shape.rows, shape.cols], cost.as_slice())?;
    let names = out.join("band_names.txt");
    std::fs::write(&names, f.names().join("\n") + "\n").map_err(|e| Error::io(&names, e))?;
    eprintln!("wrote {}: {} x {} x {} bands", out.display(), shape.rows, shape.cols, f.bands());
    Ok(())
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
