//! Scoring candidate pairs for the pool-based strategies
//! (`candidate_scoring/1024x1024/500pairs_2hyp`): 500 random start/goal pairs
//! in 25 groups sharing a start (the `novelty`/`qbb` defaults), each planned
//! under the current learned cost *and* the constant initial hypothesis with
//! `plan_many` (one one-to-all search per start and hypothesis: 50 on the
//! map), and a per-cell score summed along every plan. The learned cost is
//! LEARCH (5 iterations) over 20 expert demonstrations on a synthetic-terrain
//! world; the per-cell scores are that world's novelty map (pca-kmeans,
//! standardised bands). Target: ≤ 2 s on 2 cores.
//!
//! Also `novelty_select/...`: the whole novelty round (density fit on the
//! encountered cells, novelty of every cell, candidates, selection).
//!
//! `NAVFIG_BENCH_SIZE` overrides the map side (1024; 128 under
//! `cargo test --benches`). docs/perf/navfig.md has the numbers.

#![expect(missing_docs, reason = "criterion_group! generates an undocumented function")]

mod common;

use alfd_framework::prelude::*;
use alfd_learners::learch::{LearchCostmap, LearchParams};
use alfd_strategies::candidates::{self, Aggregate, AlongPlans, Candidates, Hypothesis};
use alfd_strategies::density::{PcaKMeansDensity, PcaKMeansParams};
use alfd_strategies::novelty::{Novelty, NoveltyParams};
use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let side = common::side();
    let (scene, data) = common::world(side, 20);
    let learner = LearchCostmap::new(LearchParams { iterations: 5, ..Default::default() }).expect("valid params");
    let model = learner.fit(&scene.view, &data, &mut stream(7, "bench/fit", 0)).expect("demonstrations are valid");
    let density = Box::new(PcaKMeansDensity::new(PcaKMeansParams::default()).expect("default params"));
    let mut novelty = Novelty::strategy(NoveltyParams::default(), density).expect("default params");
    let (cell_scores, _) = novelty
        .scorer_mut()
        .novelty_map(&scene.view, &model, &mut stream(7, "bench/novelty", 0))
        .expect("density fits");
    let spec = Candidates { candidates: 500, starts: 25, min_separation: 0, ..Candidates::default() };
    let along = AlongPlans { hypotheses: vec![Hypothesis::Current, Hypothesis::Initial], aggregate: Aggregate::Sum };
    let pool = candidates::draw(&scene.view, &spec, &mut stream(7, "bench/pool", 0));

    let mut group = c.benchmark_group("candidate_scoring");
    group.sampling_mode(SamplingMode::Flat).sample_size(10).measurement_time(Duration::from_secs(30));
    group.bench_function(BenchmarkId::new(format!("{side}x{side}"), "500pairs_2hyp"), |b| {
        b.iter(|| {
            let s = candidates::score(&scene.view, &model, &pool, &cell_scores, &along);
            assert_eq!(s.scores.len(), 500);
            assert!(s.plans.iter().all(Option::is_some) && s.scores.iter().all(|v| v.is_finite() && *v > 0.0));
            s
        })
    });
    group.finish();

    let ctx = QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
    let mut group = c.benchmark_group("novelty_select");
    group.sampling_mode(SamplingMode::Flat).sample_size(10).measurement_time(Duration::from_secs(40));
    group.bench_function(BenchmarkId::new(format!("{side}x{side}"), "500pairs_batch5"), |b| {
        let mut round = 0;
        b.iter(|| {
            round += 1;
            let q = novelty.select(&ctx, 5, &mut stream(7, "bench/select", round)).expect("select");
            assert_eq!(q.len(), 5);
            q
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
