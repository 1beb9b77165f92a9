//! The loop run in memory (no TOML, no registry, no folder) on a toy domain:
//! find a threshold on [0, 1) from points labelled above or below it, with
//! scripted strategies, a counting learner and a counting teacher.

use super::design::design_of;
use super::observe::{AnswerLog, Moment, Observer, Observers, QueryLog, Round};
use super::runner::{BuiltWorld, Parts, Ran, Runner};
use super::store::{Reserved, UnitStore};
use crate::config::{ArmConfig, AugmentDesign, DesignConfig, ExperimentConfig, SeedFrom, SeedSetConfig, SubsetsDesign};
use crate::domain::{Answer, Dataset, Domain, Effort};
use crate::error::{ConfigError, Error, PluginError};
use crate::evaluator::Evaluator;
use crate::learner::Learner;
use crate::metrics::{Measurement, MetricInfo, MetricValue};
use crate::oracle::{Asked, Given, Oracle};
use crate::query::{QueryContext, QueryStrategy};
use crate::registry::Registry;
use crate::rng::{StreamRng, stream};
use crate::stop::{StopContext, StopDecision, StopRule};
use crate::world::Scene;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering::SeqCst};
use std::sync::{Arc, Mutex};

/// Queries are points, answers say whether the point is above the hidden threshold.
struct Toy;

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Label {
    x: f64,
    above: bool,
}

impl Answer for Label {
    fn effort(&self) -> Effort {
        Effort(vec![("labels", 1.0)])
    }
}

#[derive(Debug, Clone, Default)]
struct Labels(Vec<Label>);

impl Dataset<Toy> for Labels {
    fn push(&mut self, _query: f64, answer: Label) {
        self.0.push(answer);
    }
    fn len(&self) -> usize {
        self.0.len()
    }
    fn select(&self, indices: &[usize]) -> Self {
        Labels(indices.iter().map(|&i| self.0[i].clone()).collect())
    }
}

impl Domain for Toy {
    const NAME: &'static str = "toy";
    type Tools = ();
    type View = ();
    type Truth = f64;
    type Reference = ();
    type Query = f64;
    type Answer = Label;
    type Dataset = Labels;
    /// The estimated threshold.
    type Model = f64;

    fn tools(_: &ExperimentConfig, _: &Registry) -> Result<(), ConfigError> {
        Ok(())
    }
}

/// The midpoint between the highest point below and the lowest above.
struct Midpoint(Arc<AtomicUsize>, Arc<Mutex<Vec<Fitted>>>);

/// One fit of [`Midpoint`]: its data's points (sorted), the model it
/// started from (a warm start) and the model it gave.
#[derive(Debug, Clone, PartialEq)]
struct Fitted {
    xs: Vec<f64>,
    start: Option<f64>,
    model: f64,
}

impl Midpoint {
    fn midpoint(&self, data: &Labels, start: Option<f64>) -> f64 {
        self.0.fetch_add(1, SeqCst);
        let below = data.0.iter().filter(|l| !l.above).map(|l| l.x).fold(0.0, f64::max);
        let above = data.0.iter().filter(|l| l.above).map(|l| l.x).fold(1.0, f64::min);
        // a warm start moves a thousandth of the way from the start, so
        // that the rows show whether it was used
        let model = match start {
            Some(s) => 0.999 * (below + above) / 2.0 + 0.001 * s,
            None => (below + above) / 2.0,
        };
        let mut xs: Vec<f64> = data.0.iter().map(|l| l.x).collect();
        xs.sort_by(f64::total_cmp);
        self.1.lock().unwrap().push(Fitted { xs, start, model });
        model
    }
}

impl Learner<Toy> for Midpoint {
    fn name(&self) -> &'static str {
        "midpoint"
    }
    fn fit(&self, _: &(), data: &Labels, _: &mut StreamRng) -> Result<f64, PluginError> {
        Ok(self.midpoint(data, None))
    }
    fn fit_from(&self, _: &(), data: &Labels, &start: &f64, _: &mut StreamRng) -> Result<f64, PluginError> {
        Ok(self.midpoint(data, Some(start)))
    }
}

struct Teacher {
    threshold: f64,
    answers: Arc<AtomicUsize>,
}

impl Oracle<Toy> for Teacher {
    fn name(&self) -> &'static str {
        "teacher"
    }
    fn answer(&self, &x: &f64, _: &mut StreamRng) -> Result<Label, PluginError> {
        self.answers.fetch_add(1, SeqCst);
        Ok(Label { x, above: x >= self.threshold })
    }
}

/// A person: an external teacher who takes `x` seconds to label `x`.
struct Person(Teacher);

impl Oracle<Toy> for Person {
    fn name(&self) -> &'static str {
        "person"
    }
    fn answer(&self, x: &f64, rng: &mut StreamRng) -> Result<Label, PluginError> {
        self.0.answer(x, rng)
    }
    fn answer_at(&self, _: &Asked, x: &f64, rng: &mut StreamRng) -> Result<Given<Label>, PluginError> {
        Ok(Given { answer: self.answer(x, rng)?, teacher_seconds: Some(*x) })
    }
    fn external(&self) -> bool {
        true
    }
}

/// The distance of the estimate to the threshold.
struct Distance(f64);

impl Evaluator<Toy> for Distance {
    fn metrics(&self) -> Vec<MetricInfo> {
        vec![MetricInfo::new("error", "distance to the threshold", false)]
    }
    fn evaluate(&self, model: &f64, _: &Labels) -> Result<Vec<MetricValue>, PluginError> {
        Ok(vec![MetricValue::new("error", (model - self.0).abs())])
    }
}

/// Hands out its batches in turn, then nothing; a query listed in
/// `follow` is followed by the query it maps to.
#[derive(Clone, Default)]
struct Scripted {
    batches: Vec<Vec<f64>>,
    follow: Vec<(f64, f64)>,
    /// The pool each selection was offered, shared with the test.
    pools: Arc<Mutex<Vec<Vec<f64>>>>,
    /// Note the first query of the last batch as `first_query` (when set).
    noting: bool,
    last_first: Option<f64>,
}

impl QueryStrategy<Toy> for Scripted {
    fn name(&self) -> &'static str {
        "scripted"
    }
    fn select(
        &mut self,
        ctx: &QueryContext<'_, Toy>,
        budget: usize,
        _: &mut StreamRng,
    ) -> Result<Vec<f64>, PluginError> {
        self.pools.lock().unwrap().push(ctx.pool.to_vec());
        if self.batches.is_empty() {
            self.last_first = None;
            return Ok(Vec::new());
        }
        let batch: Vec<f64> = self.batches.remove(0).into_iter().take(budget).collect();
        self.last_first = batch.first().copied();
        Ok(batch)
    }
    fn notes(&self) -> Vec<MetricValue> {
        if !self.noting {
            return Vec::new();
        }
        self.last_first.map(|x| MetricValue::new("first_query", x)).into_iter().collect()
    }
    fn follow_up(&mut self, _: &QueryContext<'_, Toy>, &q: &f64, _: &Label) -> Option<f64> {
        self.follow.iter().find(|(from, _)| *from == q).map(|&(_, to)| to)
    }
}

/// Plugins by config key, and counters of their work.
#[derive(Default)]
struct ToyParts {
    strategies: BTreeMap<String, Scripted>,
    fits: Arc<AtomicUsize>,
    fitted: Arc<Mutex<Vec<Fitted>>>,
    answers: Arc<AtomicUsize>,
    worlds: AtomicUsize,
    /// Ask a [`Person`] instead of a simulated teacher.
    person: bool,
    /// Arm 0 stops at the first round with at least this many labels.
    stop_at_labels: Option<f64>,
}

/// Stops at the first round whose effort has `labels` ≥ the limit.
struct LabelLimit(f64);

impl StopRule<Toy> for LabelLimit {
    fn name(&self) -> &'static str {
        "label-limit"
    }
    fn check(&mut self, ctx: &StopContext<'_, Toy>) -> Result<StopDecision, PluginError> {
        let labels = ctx.effort.0.iter().find(|(k, _)| *k == "labels").map_or(0.0, |e| e.1);
        Ok(if labels >= self.0 { StopDecision::Stop(format!("{labels} labels")) } else { StopDecision::Continue })
    }
}

impl ToyParts {
    fn with(mut self, key: &str, strategy: Scripted) -> Self {
        self.strategies.insert(key.into(), strategy);
        self
    }
}

impl Parts<Toy> for ToyParts {
    fn world(&self, seed: u64, _rep: usize) -> Result<BuiltWorld<Toy>, Error> {
        self.worlds.fetch_add(1, SeqCst);
        let threshold = stream(seed, "world", 0).gen_range(0.2..0.8);
        Ok(BuiltWorld {
            scene: Scene { view: Arc::new(()), truth: Arc::new(threshold) },
            oracle: {
                let teacher = Teacher { threshold, answers: Arc::clone(&self.answers) };
                if self.person { Arc::new(Person(teacher)) } else { Arc::new(teacher) }
            },
            evaluator: Arc::new(Distance(threshold)),
            validation: Vec::new(),
        })
    }
    fn learner(&self, _arm: Option<usize>) -> Result<Box<dyn Learner<Toy>>, Error> {
        Ok(Box::new(Midpoint(Arc::clone(&self.fits), Arc::clone(&self.fitted))))
    }
    fn strategy(&self, key: &str) -> Result<Box<dyn QueryStrategy<Toy>>, Error> {
        let s = self.strategies.get(key).ok_or_else(|| PluginError::failed("toy", format!("no strategy at {key}")))?;
        Ok(Box::new(s.clone()))
    }
    fn stops(&self, arm: usize) -> Result<Vec<Box<dyn StopRule<Toy>>>, Error> {
        Ok(self
            .stop_at_labels
            .filter(|_| arm == 0)
            .map(|n| Box::new(LabelLimit(n)) as Box<dyn StopRule<Toy>>)
            .into_iter()
            .collect())
    }
}

/// Units in memory.
#[derive(Debug, Default)]
struct MemoryStore(Mutex<BTreeMap<String, Vec<u8>>>);

impl UnitStore for MemoryStore {
    fn load(&self, key: &str) -> Option<Vec<u8>> {
        self.0.lock().unwrap().get(key).cloned()
    }
    fn save(&self, key: &str, bytes: &[u8]) -> Result<(), Error> {
        self.0.lock().unwrap().insert(key.into(), bytes.to_vec());
        Ok(())
    }
}

fn scripted(batches: &[&[f64]]) -> Scripted {
    Scripted { batches: batches.iter().map(|b| b.to_vec()).collect(), ..Scripted::default() }
}

fn arm(name: &str, rounds: usize, batch: usize) -> ArmConfig {
    ArmConfig { name: name.into(), rounds, batch, ..ArmConfig::default() }
}

fn config(arms: Vec<ArmConfig>, seed_set: usize) -> ExperimentConfig {
    let seed_set = SeedSetConfig { size: seed_set, ..SeedSetConfig::default() };
    ExperimentConfig { seed: 7, repetitions: 2, seed_set, arms, ..ExperimentConfig::default() }
}

fn run(cfg: &ExperimentConfig, parts: &ToyParts, store: &dyn UnitStore, observer: &dyn Observer<Toy>) -> Ran {
    let design = design_of::<Toy>(&cfg.design);
    Runner { cfg, design: design.as_ref(), parts, store, observer }.run().unwrap()
}

/// `metric`'s values of arm `arm`, repetition `rep`, by round.
fn values(rows: &[Measurement], arm: &str, rep: usize, metric: &str) -> Vec<f64> {
    rows.iter().filter(|m| m.arm == arm && m.repetition == rep && m.metric == metric).map(|m| m.value).collect()
}

/// `(round, query)` of every logged query of `arm` in repetition `rep`.
fn logged(log: QueryLog, arm: &str, rep: usize) -> Vec<(u64, f64)> {
    let all: Vec<serde_json::Value> = serde_json::from_str(&log.json().unwrap().0).unwrap();
    all.iter()
        .filter(|q| q["arm"] == arm && q["repetition"] == rep)
        .map(|q| (q["round"].as_u64().unwrap(), q["query"].as_f64().unwrap()))
        .collect()
}

#[test]
fn seed_set_and_rounds_give_the_expected_queries_and_rows() {
    let parts = ToyParts::default()
        .with("seed_set.strategy", scripted(&[&[0.05, 0.95, 0.5]]))
        .with("arms[0].strategy", scripted(&[&[0.1, 0.9], &[0.3, 0.7], &[0.4, 0.6]]));
    let cfg = config(vec![arm("a", 3, 2)], 2);
    let log = QueryLog::default();
    let ran = run(&cfg, &parts, &MemoryStore::default(), &log);
    // per round: the metric, the labels and the queries so far
    assert_eq!(ran.rows.len(), 2 * 4 * 3);
    for rep in 0..2 {
        assert_eq!(values(&ran.rows, "a", rep, "queries"), [2.0, 4.0, 6.0, 8.0]);
        assert_eq!(values(&ran.rows, "a", rep, "labels"), [2.0, 4.0, 6.0, 8.0]);
        let examples: Vec<usize> =
            ran.rows.iter().filter(|m| m.repetition == rep && m.metric == "error").map(|m| m.examples).collect();
        assert_eq!(examples, [2, 4, 6, 8]);
    }
    // seed-set queries are not logged; the rounds' are, by round
    let want = [(1, 0.1), (1, 0.9), (2, 0.3), (2, 0.7), (3, 0.4), (3, 0.6)];
    assert_eq!(logged(log, "a", 1), want);
    // per repetition: the prior for the seed set, then one fit per round
    assert_eq!(parts.fits.load(SeqCst), 2 * (1 + 4));
    assert_eq!(parts.answers.load(SeqCst), 2 * 8);
    assert_eq!(ran.metrics[0].name, "error");
}

#[test]
fn follow_up_queries_are_asked_and_counted() {
    let mut s = scripted(&[&[0.1], &[0.2]]);
    s.follow = vec![(0.1, 0.15), (0.15, 0.12)];
    let parts = ToyParts::default().with("arms[0].strategy", s);
    let log = QueryLog::default();
    let ran = run(&config(vec![arm("a", 2, 1)], 0), &parts, &MemoryStore::default(), &log);
    assert_eq!(values(&ran.rows, "a", 0, "queries"), [0.0, 3.0, 4.0]);
    assert_eq!(logged(log, "a", 0), [(1, 0.1), (1, 0.15), (1, 0.12), (2, 0.2)]);
}

#[test]
fn strategy_notes_go_to_the_round_their_queries_are_answered_in() {
    let mut s = scripted(&[&[0.1, 0.2], &[0.3]]);
    s.noting = true;
    let parts = ToyParts::default().with("arms[0].strategy", s).with("arms[1].strategy", scripted(&[&[0.4]]));
    let ran =
        run(&config(vec![arm("a", 4, 2), arm("b", 2, 1)], 0), &parts, &MemoryStore::default(), &Observers(Vec::new()));
    for rep in 0..2 {
        // round 0 has no selection before it; round 3 is never reached (nothing left to ask)
        let noted: Vec<(usize, usize, f64)> = ran
            .rows
            .iter()
            .filter(|m| m.arm == "a" && m.repetition == rep && m.metric == "first_query")
            .map(|m| (m.round, m.examples, m.value))
            .collect();
        assert_eq!(noted, [(1, 2, 0.1), (2, 3, 0.3)]);
        assert_eq!(values(&ran.rows, "a", rep, "queries"), [0.0, 2.0, 3.0]);
    }
    assert!(ran.rows.iter().all(|m| m.arm == "a" || m.metric != "first_query"), "a strategy without notes adds none");
}

#[test]
fn a_strategy_with_nothing_to_ask_stops_its_arm() {
    let parts = ToyParts::default().with("arms[0].strategy", scripted(&[&[0.5]]));
    let ran = run(&config(vec![arm("a", 5, 1)], 0), &parts, &MemoryStore::default(), &Observers(Vec::new()));
    assert_eq!(values(&ran.rows, "a", 0, "queries"), [0.0, 1.0], "rounds 0 and 1, then nothing to ask");
    assert_eq!(parts.fits.load(SeqCst), 2 * 2);
}

#[test]
fn a_stop_rule_ends_the_arm_at_its_round_and_is_recorded_and_reloaded() {
    let parts = || {
        let p = ToyParts { stop_at_labels: Some(3.0), ..ToyParts::default() };
        p.with("arms[0].strategy", scripted(&[&[0.1, 0.9], &[0.3, 0.7], &[0.4, 0.6]]))
            .with("arms[1].strategy", scripted(&[&[0.1, 0.9], &[0.3, 0.7], &[0.4, 0.6]]))
    };
    let cfg = config(vec![arm("a", 3, 2), arm("b", 3, 2)], 0);
    let store = MemoryStore::default();
    let (first, log) = (parts(), QueryLog::default());
    let ran = run(&cfg, &first, &store, &log);
    // labels 0, 2, 4: the rule fires at round 2; arm b (no rule) runs its 3 rounds
    assert_eq!(values(&ran.rows, "a", 0, "queries"), [0.0, 2.0, 4.0]);
    assert_eq!(values(&ran.rows, "b", 0, "queries"), [0.0, 2.0, 4.0, 6.0]);
    assert_eq!(values(&ran.rows, "a", 1, "stop_0_label-limit"), [1.0]);
    let marked: Vec<usize> = ran.rows.iter().filter(|r| r.metric.starts_with("stop_")).map(|r| r.round).collect();
    assert_eq!(marked, [2, 2], "one row per repetition, at the stop round, arm a only");
    let (_, stops) = log.json().unwrap();
    assert_eq!(stops.len(), 2);
    assert_eq!((stops[0].arm.as_str(), stops[0].round, stops[0].queries), ("a", 2, 4));
    assert_eq!((stops[1].kind.as_str(), stops[1].reason.as_str()), ("label-limit", "4 labels"));
    // a resumed run reads the units, the stops included, without fitting again
    let (again, log) = (parts(), QueryLog::default());
    let reran = run(&cfg, &again, &store, &log);
    assert_eq!(again.fits.load(SeqCst), 0);
    assert_eq!(reran.rows, ran.rows);
    assert_eq!(log.json().unwrap().1, stops);
}

#[test]
fn the_query_budget_holds_with_follow_ups() {
    let mut s = scripted(&[&[0.1, 0.2], &[0.3, 0.4], &[0.5, 0.6]]);
    s.follow = vec![(0.1, 0.11)];
    let parts = ToyParts::default().with("arms[0].strategy", s);
    let log = QueryLog::default();
    let cfg = config(vec![ArmConfig { max_queries: 2, ..arm("a", 10, 2) }], 0);
    let ran = run(&cfg, &parts, &MemoryStore::default(), &log);
    // the follow-up takes the budget's second query: 0.2 is never asked, and
    // the arm ends at round 1, measured with its 2 queries
    assert_eq!(values(&ran.rows, "a", 0, "queries"), [0.0, 2.0]);
    assert_eq!(logged(log, "a", 0), [(1, 0.1), (1, 0.11)]);
}

#[test]
fn a_filled_unit_store_is_read_instead_of_fitting_again() {
    let subsets = DesignConfig::Subsets(SubsetsDesign { sizes: vec![1, 2], subsets: 3, ..Default::default() });
    for design in [DesignConfig::Sequential {}, subsets] {
        let parts = || {
            ToyParts::default()
                .with("arms[0].strategy", scripted(&[&[0.1], &[0.9]]))
                .with("arms[1].strategy", scripted(&[&[0.4, 0.6]]))
        };
        let cfg = ExperimentConfig { design, ..config(vec![arm("a", 2, 1), arm("b", 2, 2)], 0) };
        let store = MemoryStore::default();
        let (first, second) = (parts(), parts());
        let a = run(&cfg, &first, &store, &Observers(Vec::new()));
        assert!(first.fits.load(SeqCst) > 0);
        let b = run(&cfg, &second, &store, &Observers(Vec::new()));
        assert_eq!((second.fits.load(SeqCst), second.answers.load(SeqCst)), (0, 0), "{:?}", cfg.design);
        assert_eq!(a.rows, b.rows);
        assert!(!a.rows.is_empty());
    }
}

/// Every moment of the loop, as text.
#[derive(Default)]
struct Recorder(Mutex<Vec<String>>);

impl Recorder {
    fn push(&self, event: String) {
        self.0.lock().unwrap().push(event);
    }
    fn count(&self, prefix: &str) -> usize {
        self.0.lock().unwrap().iter().filter(|e| e.starts_with(prefix)).count()
    }
}

impl Observer<Toy> for Recorder {
    fn observe(&self, moment: &Moment<'_, Toy>) -> Result<(), Error> {
        let at = |what: &str, r: &Round<'_, Toy>| format!("{what} {} {} {}", r.rep, r.arm.name, r.round);
        match *moment {
            Moment::World(rep, _) => self.push(format!("world {rep}")),
            Moment::Fitted(r, _) => self.push(at("fitted", r)),
            Moment::Selected(r, _) => self.push(at("selected", r)),
            Moment::Ended(r, _, _) => self.push(format!("{} {}", at("ended", r), r.last)),
            Moment::Repetition(rep, arms) => self.push(format!("repetition {rep} {}", arms.len())),
            _ => {}
        }
        Ok(())
    }
}

#[test]
fn observers_see_every_round() {
    let parts = ToyParts::default()
        .with("arms[0].strategy", scripted(&[&[0.1], &[0.2], &[0.3]]))
        .with("arms[1].strategy", scripted(&[&[0.5]]));
    let recorder = Recorder::default();
    let ran = run(&config(vec![arm("full", 3, 1), arm("stops", 3, 1)], 0), &parts, &MemoryStore::default(), &recorder);
    for rep in 0..2 {
        for (name, rounds) in [("full", 4), ("stops", 2)] {
            for round in 0..rounds {
                assert_eq!(recorder.count(&format!("fitted {rep} {name} {round}")), 1);
            }
            assert_eq!(recorder.count(&format!("fitted {rep} {name} ")), rounds);
            assert_eq!(values(&ran.rows, name, rep, "error").len(), rounds);
        }
        assert_eq!(recorder.count(&format!("selected {rep} full ")), 3, "none at the last round");
        assert_eq!(recorder.count(&format!("ended {rep} full 3 true")), 1);
        assert_eq!(recorder.count(&format!("selected {rep} stops ")), 2);
        assert_eq!(recorder.count(&format!("ended {rep} stops 1 false")), 1, "stopped by its strategy");
        assert_eq!(recorder.count(&format!("repetition {rep} 2")), 1);
    }
    assert_eq!((recorder.count("ended"), recorder.count("world")), (4, 2), "a new world every repetition");
}

#[test]
fn thread_count_and_arm_order_of_waves_do_not_change_the_rows() {
    let parts = || {
        ToyParts::default()
            .with("seed_set.strategy", scripted(&[&[0.5]]))
            .with("arms[0].strategy", scripted(&[&[0.25], &[0.75]]))
            .with("arms[1].strategy", scripted(&[&[0.1, 0.9], &[0.3]]))
            .with("arms[2].strategy", scripted(&[&[0.6]]))
    };
    // arm "after" starts from arm "first"'s final set, so it runs in a second wave
    let from = SeedFrom { arm: Some("first".into()), ..SeedFrom::default() };
    let arms = vec![arm("first", 2, 1), arm("second", 2, 2), ArmConfig { seed_from: Some(from), ..arm("after", 1, 1) }];
    let cfg = config(arms, 1);
    let on = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| run(&cfg, &parts(), &MemoryStore::default(), &Observers(Vec::new())).rows)
    };
    let one = on(1);
    assert_eq!(one, on(4));
    assert_eq!(values(&one, "after", 0, "queries"), [3.0, 4.0], "first's 3 queries, then its own");
}

#[test]
fn augment_offers_each_repetition_the_rest_of_one_pool() {
    let pool = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
    let strategy = scripted(&[&[]]);
    let parts =
        ToyParts::default().with("design.pool_strategy", scripted(&[&pool])).with("arms[0].strategy", strategy.clone());
    let design = DesignConfig::Augment(AugmentDesign { pool_size: 6, base_size: 2, ..AugmentDesign::default() });
    let cfg = ExperimentConfig { design, repetitions: 3, ..config(vec![arm("a", 1, 1)], 0) };
    let ran = run(&cfg, &parts, &MemoryStore::default(), &Observers(Vec::new()));
    assert_eq!(parts.worlds.load(SeqCst), 1, "one world for every repetition");
    assert_eq!(parts.answers.load(SeqCst), 6, "the pool is answered once");
    let offered = strategy.pools.lock().unwrap().clone();
    assert_eq!(offered.len(), 3);
    for (rep, rest) in offered.iter().enumerate() {
        assert_eq!(rest.len(), 4, "the pool less the base");
        assert_eq!(values(&ran.rows, "a", rep, "queries"), [2.0], "the base; then nothing to ask");
    }
    assert!(offered.iter().any(|p| p != &offered[0]), "each repetition draws its own base: {offered:?}");
}

#[test]
fn subsets_measure_paired_draws_of_every_size() {
    let parts = ToyParts::default()
        .with("seed_set.strategy", scripted(&[&[0.5]]))
        .with("arms[0].strategy", scripted(&[&[0.25], &[0.75]]))
        .with("arms[1].strategy", scripted(&[&[0.25], &[0.75]]));
    let design = DesignConfig::Subsets(SubsetsDesign { sizes: vec![1, 3, 4], subsets: 2, ..Default::default() });
    let cfg = ExperimentConfig { design, ..config(vec![arm("a", 2, 1), arm("b", 2, 1)], 1) };
    let ran = run(&cfg, &parts, &MemoryStore::default(), &Observers(Vec::new()));
    for name in ["a", "b"] {
        let draws =
            |n: usize| ran.rows.iter().filter(|m| m.arm == name && m.examples == n && m.metric == "error").count();
        // per repetition: 2 draws of size 1, the whole set of 3 once, none of 4
        assert_eq!((draws(1), draws(3), draws(4)), (2 * 2, 2, 0));
    }
    let of = |name: &str| -> Vec<(usize, usize, f64)> {
        ran.rows.iter().filter(|m| m.arm == name).map(|m| (m.repetition, m.round, m.value)).collect()
    };
    assert_eq!(of("a"), of("b"), "equal sets, the same draws");
    let reps: std::collections::BTreeSet<usize> = ran.rows.iter().map(|m| m.repetition).collect();
    assert_eq!(reps.into_iter().collect::<Vec<_>>(), [0, 1, 2, 3], "repetition r, draw d is reported as 2r + d");
}

#[test]
fn a_persons_answers_are_recorded_in_order_and_come_back_with_resumed_arms() {
    let parts = || ToyParts {
        person: true,
        ..ToyParts::default()
            .with("seed_set.strategy", scripted(&[&[0.5]]))
            .with("arms[0].strategy", scripted(&[&[0.25, 0.75], &[0.3]]))
            .with("arms[1].seed_set.strategy", scripted(&[&[0.125]]))
            .with("arms[1].strategy", scripted(&[&[0.625]]))
    };
    let own = SeedSetConfig { size: 1, ..SeedSetConfig::default() };
    let cfg = config(vec![arm("a", 2, 2), ArmConfig { seed_set: Some(own), ..arm("b", 1, 1) }], 1);
    let store = MemoryStore::default();
    let recorded = |parts: &ToyParts| {
        let log = AnswerLog::new(&cfg);
        let ran = run(&cfg, parts, &store, &log);
        (ran.rows, String::from_utf8(log.jsonl().expect("a person's answers are always written")).unwrap())
    };
    let (first, fresh) = (parts(), parts());
    let (rows, jsonl) = recorded(&first);
    let (again, resumed) = recorded(&fresh);
    assert_eq!(fresh.answers.load(SeqCst), 2, "only the shared seed sets are asked again");
    assert_eq!(resumed, jsonl, "resumed arms bring their answers back");
    assert!(again == rows, "the same rows");
    let lines: Vec<serde_json::Value> = jsonl.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let at = |l: &serde_json::Value| {
        let arm = l["arm"].as_str().unwrap_or("-").to_string();
        (l["repetition"].as_u64().unwrap(), arm, l["part"].as_str().unwrap().to_string(), l["round"].as_u64().unwrap())
    };
    let rep0: Vec<_> =
        lines.iter().filter(|l| l["repetition"] == 0).map(|l| (at(l), l["index"].as_u64().unwrap())).collect();
    let want = |arm: &str, part: &str, round, index| ((0, arm.to_string(), part.to_string(), round), index);
    assert_eq!(
        rep0,
        [
            want("-", "seed-set", 0, 0),
            want("a", "round", 1, 0),
            want("a", "round", 1, 1),
            want("a", "round", 2, 0),
            want("b", "seed-set", 0, 0),
            want("b", "round", 1, 0),
        ]
    );
    assert_eq!(lines.len(), 2 * 6);
    // the teacher's seconds are effort: a's seed 0.5, then 0.25 + 0.75, then 0.3
    assert_eq!(values(&rows, "a", 1, "teacher_seconds"), [0.5, 1.5, 1.8]);
    assert_eq!(values(&rows, "b", 1, "teacher_seconds"), [0.125, 0.75]);
}

/// A subsets config of two arms of 5 and 4 examples, sizes 1, 2, 4 and 5.
fn nested_config(draws: crate::config::SubsetDraws, warm_start: bool) -> (ExperimentConfig, ToyParts) {
    let parts = ToyParts::default()
        .with("seed_set.strategy", scripted(&[&[0.5]]))
        .with("arms[0].strategy", scripted(&[&[0.25, 0.75], &[0.125, 0.875]]))
        .with("arms[1].strategy", scripted(&[&[0.3, 0.6, 0.9]]));
    let design = SubsetsDesign { sizes: vec![1, 2, 4, 5], subsets: 3, draws, warm_start };
    let cfg =
        ExperimentConfig { design: DesignConfig::Subsets(design), ..config(vec![arm("a", 2, 2), arm("b", 1, 3)], 1) };
    (cfg, parts)
}

#[test]
fn nested_draws_are_prefixes_and_warm_starts_continue_the_size_before() {
    use crate::config::SubsetDraws::{Independent, Nested};
    let (cfg, parts) = nested_config(Nested, true);
    let store = MemoryStore::default();
    let ran = run(&cfg, &parts, &store, &Observers(Vec::new()));
    let fitted = parts.fitted.lock().unwrap().clone();
    // per repetition: arm a (5 examples) 3 draws of 1, 2, 4 and the whole set
    // once; arm b (4) 3 draws of 1, 2 and the whole set once
    let subset_fits: Vec<&Fitted> = fitted.iter().filter(|f| f.start.is_some() || f.xs.len() < 4).collect();
    assert_eq!(ran.rows.iter().filter(|m| m.metric == "error").count(), 2 * (3 * 3 + 1 + 3 * 2 + 1));
    for f in &fitted {
        let Some(start) = f.start else { continue };
        // the start is the model of a fit whose points are a proper subset
        // of this one's, of the size before
        let from: Vec<&Fitted> = fitted
            .iter()
            .filter(|g| g.model == start && g.xs.len() < f.xs.len() && g.xs.iter().all(|x| f.xs.contains(x)))
            .collect();
        assert!(!from.is_empty(), "{f:?} starts from no smaller nested fit");
    }
    let warm = fitted.iter().filter(|f| f.start.is_some()).count();
    // each chain's first size is fitted cold: a 3 chains with 4 sizes (the
    // whole set only in chain 0), b 3 chains with 3
    assert_eq!(warm, 2 * ((3 + 2 + 2) + (2 + 1 + 1)), "{subset_fits:?}");
    // the warm start shows in the rows: the same draws fitted cold differ
    let (cold_cfg, cold_parts) = nested_config(Nested, false);
    let cold = run(&cold_cfg, &cold_parts, &MemoryStore::default(), &Observers(Vec::new()));
    let key = |m: &Measurement| (m.arm.clone(), m.repetition, m.round, m.examples, m.metric.clone());
    assert_eq!(ran.rows.iter().map(key).collect::<Vec<_>>(), cold.rows.iter().map(key).collect::<Vec<_>>());
    assert!(ran.rows != cold.rows, "warm starts change the models");
    // deterministic, and resumed from the store without fitting again
    let (again_cfg, again_parts) = nested_config(Nested, true);
    assert_eq!(run(&again_cfg, &again_parts, &MemoryStore::default(), &Observers(Vec::new())).rows, ran.rows);
    let (_, resumed) = nested_config(Nested, true);
    let b = run(&cfg, &resumed, &store, &Observers(Vec::new()));
    assert_eq!(b.rows, ran.rows);
    // (the seed set's strategy still fits the prior once per repetition)
    let refitted: Vec<Fitted> = resumed.fitted.lock().unwrap().iter().filter(|f| !f.xs.is_empty()).cloned().collect();
    assert_eq!(refitted, [], "every chain came from the store");
    // nested and independent draws share the whole sets, not the subsets
    let (ind_cfg, ind_parts) = nested_config(Independent, false);
    let ind = run(&ind_cfg, &ind_parts, &MemoryStore::default(), &Observers(Vec::new()));
    assert_eq!(ind.rows.iter().map(key).collect::<Vec<_>>(), cold.rows.iter().map(key).collect::<Vec<_>>());
    let full = |rows: &[Measurement]| -> Vec<Measurement> {
        rows.iter()
            .filter(|m| (m.arm == "a" && m.examples == 5) || (m.arm == "b" && m.examples == 4))
            .cloned()
            .collect()
    };
    assert_eq!(full(&ind.rows), full(&cold.rows));
    assert!(ind.rows != cold.rows);
}

/// Units in memory, with the arm unit of `busy_arm` reported busy (another
/// process computing it) the first `busy_for` times it is asked for; the
/// order units are saved in.
#[derive(Debug, Default)]
struct SharedStore {
    units: MemoryStore,
    busy_arm: String,
    busy_for: Mutex<usize>,
    saved: Mutex<Vec<String>>,
}

impl UnitStore for SharedStore {
    fn load(&self, key: &str) -> Option<Vec<u8>> {
        self.units.load(key)
    }
    fn save(&self, key: &str, bytes: &[u8]) -> Result<(), Error> {
        self.saved.lock().unwrap().push(key.to_string());
        self.units.save(key, bytes)
    }
    fn reserve(&self, key: &str) -> Result<Reserved, Error> {
        let mut left = self.busy_for.lock().unwrap();
        if key == super::store::arm_key(0, &self.busy_arm) && *left > 0 {
            *left -= 1;
            return Ok(Reserved::Busy);
        }
        Ok(Reserved::Ours)
    }
}

#[test]
fn a_worker_fits_the_finished_arms_subsets_while_another_computes_an_arm() {
    use crate::config::SubsetDraws::{Independent, Nested};
    for (draws, warm) in [(Independent, false), (Nested, false), (Nested, true)] {
        let (cfg, parts) = nested_config(draws, warm);
        let plain = MemoryStore::default();
        let expected = run(&cfg, &parts, &plain, &Observers(Vec::new()));
        // arm b is "being computed elsewhere" while this process finishes arm a
        let store = SharedStore { busy_arm: "b".into(), busy_for: Mutex::new(1), ..SharedStore::default() };
        let (cfg, parts) = nested_config(draws, warm);
        let ran = run(&cfg, &parts, &store, &Observers(Vec::new()));
        assert_eq!(ran.rows, expected.rows, "{draws:?}, warm {warm}: the same rows");
        let saved = store.saved.lock().unwrap().clone();
        let at = |k: &str| saved.iter().position(|s| s == k).unwrap_or_else(|| panic!("{k} not saved: {saved:?}"));
        let b_arm = at("rep0/arm/b");
        let a_subsets: Vec<usize> =
            saved.iter().enumerate().filter(|(_, k)| k.starts_with("rep0/subsets/a/")).map(|(i, _)| i).collect();
        assert!(!a_subsets.is_empty());
        assert!(a_subsets.iter().all(|&i| i < b_arm), "{draws:?}, warm {warm}: a's subsets first: {saved:?}");
        assert!(saved.iter().skip(b_arm).any(|k| k.starts_with("rep0/subsets/b/")), "then b's: {saved:?}");
        // every unit computed once
        let unique: std::collections::BTreeSet<&String> = saved.iter().collect();
        assert_eq!(unique.len(), saved.len(), "{saved:?}");
        // without a busy arm nothing is done early: a plain run saves b's arm before any subset
        let store = SharedStore { busy_arm: "b".into(), ..SharedStore::default() };
        let (cfg, parts) = nested_config(draws, warm);
        run(&cfg, &parts, &store, &Observers(Vec::new()));
        let saved = store.saved.lock().unwrap().clone();
        let first_subset = saved.iter().position(|k| k.contains("/subsets/")).unwrap();
        assert!(saved.iter().position(|k| k == "rep0/arm/b").unwrap() < first_subset, "{saved:?}");
    }
}
