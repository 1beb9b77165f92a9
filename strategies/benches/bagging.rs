//! Training a committee of bagged LEARCH costmaps (query by bagging and plan
//! divergence): `bagging/1024x1024/10bags_20demos_<n>it` — 10 bootstrap
//! resamples of 20 expert demonstrations on a synthetic-terrain world,
//! each fitted by LEARCH with `n` iterations, in parallel (`Committee::train`).
//! Target from the issue: ≤ 5 s on 2 cores with the arm's learner.
//!
//! The default LEARCH runs 30 iterations, so one committee takes minutes
//! here; criterion would need 10 of them. So the timed bench runs
//! `NAVFIG_BAG_ITERATIONS` iterations (default 3), and with
//! `NAVFIG_BAG_FULL=1` the bench first times one committee with the default
//! LEARCH params (wall clock, printed). `NAVFIG_BENCH_SIZE` overrides the
//! map side (1024; 128 under `cargo test --benches`).

#![expect(missing_docs, reason = "criterion_group! generates an undocumented function")]

mod common;

use alfd_learners::learch::{LearchCostmap, LearchParams};
use alfd_nav::prelude::*;
use alfd_strategies::committee::Committee;
use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main};
use std::time::{Duration, Instant};

fn train(scene: &Scene<Navigation>, data: &NavDataset, learner: &LearchCostmap, model: &NavModel) -> Committee {
    let ctx = QueryContext { view: &*scene.view, data, model, learner, round: 1, pool: &[] };
    let c = Committee::train(&ctx, 10, &mut stream(7, "bench/bags", 0)).expect("bags train");
    assert_eq!(c.costs.len(), 10);
    let var = c.stats(false).var;
    assert!(var.iter().all(|v| v.is_finite() && *v >= 0.0) && var.iter().any(|&v| v > 0.0));
    c
}

fn bench(c: &mut Criterion) {
    let side = common::side();
    let (scene, data) = common::world(side, 20);
    let prior = LearchCostmap::new(LearchParams { iterations: 1, ..Default::default() }).expect("valid params");
    let model = prior.fit(&scene.view, &data, &mut stream(7, "bench/fit", 0)).expect("demonstrations are valid");

    if std::env::var("NAVFIG_BAG_FULL").is_ok() {
        let full = LearchCostmap::new(LearchParams::default()).expect("default params");
        let t = Instant::now();
        train(&scene, &data, &full, &model);
        eprintln!(
            "  one committee, 10 bags x default LEARCH ({} iterations): {:.1} s wall clock on {} threads",
            full.params().iterations,
            t.elapsed().as_secs_f64(),
            rayon::current_num_threads()
        );
    }

    let iterations = std::env::var("NAVFIG_BAG_ITERATIONS").ok().and_then(|s| s.parse().ok()).unwrap_or(3);
    let learner = LearchCostmap::new(LearchParams { iterations, ..Default::default() }).expect("valid params");
    let mut group = c.benchmark_group("bagging");
    group.sampling_mode(SamplingMode::Flat).sample_size(10).measurement_time(Duration::from_secs(60));
    group.bench_function(BenchmarkId::new(format!("{side}x{side}"), format!("10bags_20demos_{iterations}it")), |b| {
        b.iter(|| train(&scene, &data, &learner, &model))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
