//! Inputs shared by the navigation strategy benches: a `synthetic-terrain`
//! world, 20 demonstrations of the optimal expert between random pairs, and
//! the registry's `dijkstra` planner. Built outside the timings.

use alfd_framework::config::PluginSpec;
use alfd_framework::oracle::Oracle;
use alfd_framework::registry::Registry;
use alfd_nav::prelude::*;
use alfd_worlds::nav::expert::{OptimalExpert, OptimalExpertParams};
use alfd_worlds::nav::synthetic::{SyntheticTerrain, SyntheticTerrainParams};
use std::sync::Arc;
use std::time::Instant;

/// Map side: `NAVFIG_BENCH_SIZE`, else 1024 under `cargo bench` (which passes
/// `--bench`) and 128 under `cargo test --benches` (CI only needs it to run).
pub fn side() -> usize {
    let default = if std::env::args().any(|a| a == "--bench") { 1024 } else { 128 };
    std::env::var("NAVFIG_BENCH_SIZE").ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// A world of `side`² cells (seed 7) and `demos` expert demonstrations.
pub fn world(side: usize, demos: usize) -> (Scene<Navigation>, NavDataset) {
    let t = Instant::now();
    let mut registry = Registry::new();
    registry.add_domain(alfd_nav::Navigation::domain_plugins(Default::default(), "dijkstra")).expect("two domains");
    registry.add_domain(alfd_skill::Skill::domain_plugins(Default::default())).expect("two domains");
    alfd_learners::register(&mut registry).expect("built-in plugins register once");
    let planner: Arc<dyn Planner> = Arc::from(
        alfd_nav::planners(&registry)
            .expect("navigation domain")
            .build(&PluginSpec::of_kind("dijkstra"), &registry, "planner")
            .expect("dijkstra is built in"),
    );
    let world = SyntheticTerrain::new(SyntheticTerrainParams { size: side, ..Default::default() });
    let scene = world.scene(planner, 7).expect("default terrain params are valid");
    let expert = OptimalExpert::new(&scene, &OptimalExpertParams::default()).expect("the terrain has classes");
    let mut rng = stream(7, "bench/queries", 0);
    let mut data = NavDataset::default();
    for _ in 0..demos {
        let q = scene.view.random_query(0, &mut rng);
        let a = expert.answer(&q, &mut rng).expect("every cell is reachable");
        data.push(q, a);
    }
    let cells: usize = data.demos.iter().map(|d| d.path.len()).sum();
    eprintln!(
        "  setup: synthetic-terrain {side}x{side} (30 bands), {demos} demonstrations ({cells} cells), {:.1} s",
        t.elapsed().as_secs_f64()
    );
    (scene, data)
}
