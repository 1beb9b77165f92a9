//! The paper's worked examples for the navigation strategies, run as whole
//! experiments at small size, with checks that look at the hidden truth
//! (which only a test, never a strategy, may do).

use crate::util::root;
use alfd::nav::prelude::*;
use alfd_framework::config::ExperimentConfig;
use alfd_framework::experiment::{self, RunOptions, RunOutcome};
use alfd_framework::rng::derive_seed;
use alfd_strategies::novelty::{Novelty, NoveltyParams};
use alfd_worlds::nav::synthetic::classes::BURNED;

/// Runs `config` (a path under the repository root) with `overrides` in a temporary folder.
fn run(config: &str, overrides: &[&str]) -> (ExperimentConfig, RunOutcome, tempfile::TempDir) {
    let over: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let cfg = ExperimentConfig::load(&root().join(config), &over).unwrap();
    let registry = alfd::builtin_registry().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let options = RunOptions { out: dir.path().join("run"), force: true, resume: false, progress: false };
    let outcome = experiment::run(&cfg, &registry, &options).unwrap();
    (cfg, outcome, dir)
}

/// The value of `metric` for `arm` at `round` of repetition `rep`.
fn metric(outcome: &RunOutcome, arm: &str, rep: usize, round: usize, metric: &str) -> f64 {
    outcome
        .measurements
        .iter()
        .find(|m| m.arm == arm && m.repetition == rep && m.round == round && m.metric == metric)
        .unwrap_or_else(|| panic!("no {metric} for {arm} rep {rep} round {round}"))
        .value
}

/// The training set an arm ended with (`training_sets/<arm>/rep<r>.json`).
fn training_set(outcome: &RunOutcome, arm: &str, rep: usize) -> Vec<Demonstration> {
    let text = std::fs::read_to_string(outcome.dir.join(format!("training_sets/{arm}/rep{rep}.json"))).unwrap();
    let saved: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    saved.into_iter().map(|s| serde_json::from_value(s["answer"].clone()).unwrap()).collect()
}

/// The scene of repetition `rep`, regenerated exactly as the experiment loop does.
fn scene(cfg: &ExperimentConfig, rep: usize) -> Scene<Navigation> {
    let registry = alfd::builtin_registry().unwrap();
    let tools = Navigation::tools(cfg, &registry).unwrap();
    let world =
        registry.domain::<alfd::nav::Navigation>().unwrap().worlds.build(&cfg.world, &registry, "world").unwrap();
    world.generate(&tools, &mut stream(derive_seed(cfg.seed, "repetition", rep as u64), "world", 0)).unwrap()
}

/// Mean novelty of the burned cells over the mean novelty of all cells, for
/// the novelty strategy `params` fitted on what `learner` met training on `demos`.
fn burned_novelty(
    scene: &Scene<Navigation>,
    cfg: &ExperimentConfig,
    params: &NoveltyParams,
    demos: &[Demonstration],
) -> f64 {
    let registry = alfd::builtin_registry().unwrap();
    let learner = registry
        .domain::<alfd::nav::Navigation>()
        .unwrap()
        .learners
        .build(cfg.learner.as_ref().unwrap(), &registry, "learner")
        .unwrap();
    let data = NavDataset { demos: demos.to_vec() };
    let model = learner.fit(&scene.view, &data, &mut stream(1, "test/fit", 0)).unwrap();
    let density = registry.densities.build(&params.density, &registry, "density").unwrap();
    let mut novelty = Novelty::new(params.clone(), density).unwrap();
    let (map, _) = novelty.novelty_map(&scene.view, &model, &mut stream(2, "test/novelty", 0)).unwrap();
    let classes = scene.truth.classes.as_ref().unwrap().classes.as_slice();
    let burned: Vec<f64> = classes.iter().zip(&map).filter(|(k, _)| **k == BURNED).map(|(_, v)| *v).collect();
    assert!(burned.len() > 100, "the test world needs a burn ({} burned cells)", burned.len());
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    mean(&burned) / mean(&map)
}

/// Silver, Bagnell & Stentz, Fig. 4: five expert paths that stay off the
/// burned areas leave them novel; the novelty round asks about them, after
/// which they are less novel and the costmap validates better.
///
/// The scenario needs a world where the expert's routes can avoid the burns
/// and the burns are the novel terrain; seed 6 gives one at 160². Those
/// preconditions are asserted first, so a change in the world generator
/// fails here instead of passing vacuously. Novelty's batch is a random
/// draw (proportional to score), so whether its 5 paths happen to cross a
/// burn varies from world to world (docs/perf/navfig.md has the counts).
#[test]
fn fig4_novelty_round_makes_the_burns_familiar_and_improves_the_cost_ratio() {
    let (cfg, outcome, _dir) = run(
        "configs/novelty_fig4.toml",
        &[
            "world.size=160",
            "repetitions=1",
            "evaluation.validation_pairs=40",
            "seed_set.strategy.clearance=6",
            "output.maps=\"none\"",
            "output.plots=false",
            "seed=6",
        ],
    );
    let scene = scene(&cfg, 0);
    let classes = &scene.truth.classes.as_ref().unwrap().classes;
    let demos = training_set(&outcome, "novelty", 0);
    assert_eq!(demos.len(), 10);
    let burned_on = |d: &Demonstration| d.path.iter().filter(|&&c| *classes.get(c) == BURNED).count();
    // the scenario: the expert's five paths avoid the burns ...
    assert!(demos[..5].iter().all(|d| burned_on(d) == 0), "seed paths cross burns");

    let arm = cfg.arms.iter().find(|a| a.name == "novelty").unwrap();
    let mut table = arm.strategy.table().clone();
    table.remove("kind");
    let params: NoveltyParams = table.try_into().unwrap();
    let before = burned_novelty(&scene, &cfg, &params, &demos[..5]);
    let after = burned_novelty(&scene, &cfg, &params, &demos);
    // ... which are then much more novel than the average cell;
    assert!(before > 1.5, "burns must start out novel: {before}");
    // what novelty does: it asks about paths across the burns, after which
    // they are about as familiar as the average cell
    assert!(demos[5..].iter().map(burned_on).sum::<usize>() > 0, "no novelty path crosses a burn");
    assert!(after < 0.75 * before && after < 1.2, "relative novelty of the burned cells {before} -> {after}");

    let (r0, r1) =
        (metric(&outcome, "novelty", 0, 0, "cost_ratio_mean"), metric(&outcome, "novelty", 0, 1, "cost_ratio_mean"));
    assert!(r1 < r0, "validation cost ratio {r0} -> {r1}");

    // And it is the strategy, not luck: from the same five paths, the
    // expert's answers to novelty's batches cross more novel terrain than
    // the answers to random pairs (total novelty per answer, over 6 draws of
    // 5 queries), whether the batch is drawn in proportion to the scores
    // (the config's choice) or the top scores are taken (greedy).
    let registry = alfd::builtin_registry().unwrap();
    let oracle = registry
        .domain::<alfd::nav::Navigation>()
        .unwrap()
        .oracles
        .build(cfg.oracle.as_ref().unwrap(), &registry, "oracle")
        .unwrap();
    let oracle = oracle.make(&scene).unwrap();
    let learner = registry
        .domain::<alfd::nav::Navigation>()
        .unwrap()
        .learners
        .build(cfg.learner.as_ref().unwrap(), &registry, "learner")
        .unwrap();
    let data = NavDataset { demos: demos[..5].to_vec() };
    let model = learner.fit(&scene.view, &data, &mut stream(1, "test/fit", 0)).unwrap();
    let density = registry.densities.build(&params.density, &registry, "density").unwrap();
    let (map, _) = Novelty::new(params.clone(), density)
        .unwrap()
        .novelty_map(&scene.view, &model, &mut stream(2, "test/novelty", 0))
        .unwrap();
    let ctx = QueryContext { view: &*scene.view, data: &data, model: &model, learner: &*learner, round: 1, pool: &[] };
    let novelty_per_answer = |spec: &PluginSpec| {
        let mut strategy =
            registry.domain::<alfd::nav::Navigation>().unwrap().strategies.build(spec, &registry, "s").unwrap();
        let (mut sum, mut answers) = (0.0, 0);
        for draw in 0..6 {
            for q in strategy.select(&ctx, 5, &mut stream(3, "test/draw", draw)).unwrap() {
                let a = oracle.answer(&q, &mut stream(4, "test/oracle", draw)).unwrap();
                sum += a.path.iter().map(|&c| map[scene.view.shape().index(c)]).sum::<f64>();
                answers += 1;
            }
        }
        sum / f64::from(answers)
    };
    let mut greedy = arm.strategy.table().clone();
    greedy.insert("selection".into(), toml::Value::String("greedy".into()));
    let proportional = novelty_per_answer(&arm.strategy);
    let greedy = novelty_per_answer(&PluginSpec::from_table(greedy));
    let random = novelty_per_answer(&PluginSpec::of_kind("random"));
    assert!(
        proportional > 1.1 * random && greedy > 1.1 * random,
        "novelty per answer: proportional {proportional}, greedy {greedy}, random {random}"
    );
}

/// The shipped bandit config at tiny size: every round of a bandit arm
/// records which sub-strategy chose its queries (exactly one), the summary
/// counts them, and the same seed gives the same files.
#[test]
fn bandit_records_its_choices_and_repeats_itself() {
    let tiny = [
        "world.size=48",
        "repetitions=1",
        "arms[0].rounds=1",
        "arms[1].rounds=1",
        "arms[2].rounds=1",
        "arms[3].rounds=1",
        "arms[4].rounds=3",
        "arms[5].rounds=3",
        "learner.iterations=3",
        "evaluation.validation_pairs=6",
        "evaluation.validation_starts=2",
        "output.plots=false",
        "output.maps=\"none\"",
    ];
    let (cfg, a, _da) = run("configs/bandit_strategies.toml", &tiny);
    let (_, b, _db) = run("configs/bandit_strategies.toml", &tiny);
    for arm in cfg.arms.iter().filter(|arm| arm.strategy.kind() == Some("bandit")) {
        let subs = arm.strategy.table()["strategies"].as_array().unwrap().len();
        assert!(subs >= 2);
        for round in 1..=arm.rounds {
            let chosen: Vec<(&str, f64)> = a
                .measurements
                .iter()
                .filter(|m| m.arm == arm.name && m.round == round && m.metric.starts_with("chose_"))
                .map(|m| (m.metric.as_str(), m.value))
                .collect();
            assert_eq!(chosen.len(), subs, "{} round {round}: {chosen:?}", arm.name);
            assert_eq!(chosen.iter().map(|c| c.1).sum::<f64>(), 1.0, "{} round {round}", arm.name);
        }
        assert!(a.summary.contains(&format!("| {} | 0_random |", arm.name)), "{}", a.summary);
    }
    assert!(a.measurements.iter().all(|m| !m.metric.starts_with("chose_") || m.arm.starts_with("bandit")));
    assert!(a.summary.contains("## Strategy choices"));
    assert_eq!(a.measurements, b.measurements);
    assert_eq!(a.summary, b.summary);
}

/// The shipped skill bandit config, one repetition: every round of a bandit
/// arm records one chooser among its two segment strategies, the summary
/// counts them, UCB1 tries each once first, the same seed repeats itself; a
/// skill bandit over one strategy is a config error naming its key.
#[test]
fn skill_bandit_shares_confirmations_and_records_its_choices() {
    // the strategies alone are not needed here (rounds 0: M_LfD only); 3 bandit rounds
    let tiny = [
        "repetitions=1",
        "output.plots=false",
        "arms[0].rounds=0",
        "arms[1].rounds=0",
        "arms[2].rounds=3",
        "arms[3].rounds=3",
        "arms[4].rounds=3",
    ];
    let (cfg, a, _da) = run("configs/bandit_skill.toml", &tiny);
    let (_, b, _db) = run("configs/bandit_skill.toml", &tiny);
    assert_eq!(a.measurements, b.measurements);
    let last = |arm: &str, rep: usize| {
        a.measurements.iter().filter(|m| m.arm == arm && m.repetition == rep).map(|m| m.round).max().unwrap()
    };
    for arm in cfg.arms.iter().filter(|arm| arm.strategy.kind() == Some("bandit")) {
        for rep in 0..1 {
            for round in 1..=last(&arm.name, rep) {
                let chosen: Vec<f64> = a
                    .measurements
                    .iter()
                    .filter(|m| m.arm == arm.name && m.repetition == rep && m.round == round)
                    .filter(|m| m.metric.starts_with("chose_"))
                    .map(|m| m.value)
                    .collect();
                assert_eq!(chosen.len(), 2, "{} rep {rep} round {round}", arm.name);
                assert_eq!(chosen.iter().sum::<f64>(), 1.0, "{} rep {rep} round {round}", arm.name);
            }
        }
        assert!(a.summary.contains(&format!("| {} | 0_change-point |", arm.name)), "{}", a.summary);
    }
    // UCB1 tries each sub-strategy once first, in order
    for rep in 0..1 {
        assert!(last("bandit-ucb1", rep) >= 2);
        assert_eq!(metric(&a, "bandit-ucb1", rep, 1, "chose_0_change-point"), 1.0);
        assert_eq!(metric(&a, "bandit-ucb1", rep, 2, "chose_1_random-points"), 1.0);
    }
    // one sub-strategy: refused, naming the key
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("configs/bandit_skill.toml")).unwrap();
    let one = text.replacen(
        "rule = \"exp3\"\ngamma = 0.3\nstrategies = [{ kind = \"change-point\" }, { kind = \"random-points\", n_points = 12 }]",
        "rule = \"exp3\"\ngamma = 0.3\nstrategies = [{ kind = \"change-point\" }]",
        1,
    );
    assert_ne!(one, text);
    let path = d.path().join("one.toml");
    std::fs::write(&path, one).unwrap();
    let err = ExperimentConfig::load(&path, &[])
        .map_err(|e| e.to_string())
        .and_then(|c| experiment::validate(&c, &alfd::builtin_registry().unwrap()).map_err(|e| e.to_string()))
        .unwrap_err();
    assert!(err.contains("arms[2].strategy.strategies") && err.contains("at least 2"), "{err}");
}
