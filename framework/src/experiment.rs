//! The experiment loop and its designs (`sequential`, `subsets`, `augment`).
//!
//! For every repetition: generate the world, build its oracle and evaluator
//! (the validation set is shared by all arms of the repetition), answer the
//! shared seed set; then, per arm (in parallel): fit → evaluate → select →
//! ask the oracle → add the answers → repeat for `rounds`.
//!
//! Randomness: repetition `r` has seed `derive_seed(seed, "repetition", r)`;
//! every draw below comes from a stream of it named after its purpose and,
//! for arm-specific draws, the arm's name (`arm/<name>/select`, round). So a
//! run is bit-identical on any number of threads, and adding an arm does not
//! change the numbers of the others.

use crate::answers::{self, AnswerRecord, Asking};
use crate::config::{
    ArmConfig, CompareMetrics, DesignConfig, ExperimentConfig, MapRounds, OutputConfig, PluginSpec, SeedSetConfig,
    SubsetsDesign,
};
use crate::domain::{Answer, Dataset, Domain, Effort};
use crate::error::{ConfigError, DataError, Error, PluginError};
use crate::evaluator::{Evaluator, Placement};
use crate::figure::Figure;
use crate::learner::Learner;
use crate::metrics::{Measurement, MetricInfo, MetricValue};
use crate::nav::Navigation;
use crate::oracle::{Asked, Oracle, Part};
use crate::output::{DirOptions, PartialRun, RunDir};
use crate::query::{QueryContext, QueryStrategy};
use crate::registry::Registry;
use crate::report::{self, RunMeta};
use crate::rng::{derive_seed, stream};
use crate::skill::Skill;
use crate::world::Scene;
use rand::seq::SliceRandom;
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// How to run (from the command line, not the config).
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The run folder to create.
    pub out: PathBuf,
    /// Replace an existing run folder (or discard an interrupted one).
    pub force: bool,
    /// Continue an interrupted run of the same configuration from the units
    /// it finished (see [`crate::output`]); the output is the same.
    pub resume: bool,
    /// Draw progress bars on stderr.
    pub progress: bool,
}

/// What a finished run produced.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// The run folder.
    pub dir: PathBuf,
    /// The text of `summary.md`.
    pub summary: String,
    /// Every measurement (also in `metrics.csv`).
    pub measurements: Vec<Measurement>,
    /// Finished units reloaded from an interrupted run (0 for a fresh run).
    pub resumed: usize,
}

/// A config with every plugin table resolved (defaults filled in, validated).
#[derive(Debug, Clone, Serialize)]
pub struct ResolvedConfig {
    /// The domain the world belongs to.
    pub domain: String,
    /// The config with every plugin table complete.
    pub config: ExperimentConfig,
}

/// The domain of a config (from its world kind).
pub fn domain_of(config: &ExperimentConfig, registry: &Registry) -> Result<&'static str, ConfigError> {
    let known = registry.all_world_kinds().join(", ");
    let kind = config.world.kind().ok_or_else(|| ConfigError::MissingKind {
        key: "world".into(),
        role: "world".into(),
        known: known.clone(),
    })?;
    registry.domain_of_world(kind).ok_or_else(|| ConfigError::UnknownKind {
        key: "world".into(),
        role: "world".into(),
        kind: kind.into(),
        known,
    })
}

/// Checks a config completely without running it: every plugin is built once.
pub fn validate(config: &ExperimentConfig, registry: &Registry) -> Result<ResolvedConfig, ConfigError> {
    match domain_of(config, registry)? {
        Navigation::NAME => resolve::<Navigation>(config, registry),
        _ => resolve::<Skill>(config, registry),
    }
}

/// Runs an experiment and writes its run folder.
pub fn run(config: &ExperimentConfig, registry: &Registry, options: &RunOptions) -> Result<RunOutcome, Error> {
    let threads = config.threads;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Plugin(PluginError::failed("threads", e.to_string())))?;
    pool.install(|| match domain_of(config, registry)? {
        Navigation::NAME => run_domain::<Navigation>(config, registry, options),
        _ => run_domain::<Skill>(config, registry, options),
    })
}

fn or_default(spec: &Option<PluginSpec>, kind: &str) -> PluginSpec {
    spec.clone().unwrap_or_else(|| PluginSpec::of_kind(kind))
}

fn resolve<D: Domain>(config: &ExperimentConfig, registry: &Registry) -> Result<ResolvedConfig, ConfigError> {
    let p = D::plugins(registry);
    let mut c = config.clone();
    c.world = p.worlds.resolve(&config.world, "world")?;
    p.worlds.build(&c.world, registry, "world")?;
    let oracle = p.oracles.resolve(&or_default(&config.oracle, p.defaults.oracle), "oracle")?;
    p.oracles.build(&oracle, registry, "oracle")?;
    c.oracle = Some(oracle);
    let learner = p.learners.resolve(&or_default(&config.learner, p.defaults.learner), "learner")?;
    p.learners.build(&learner, registry, "learner")?;
    c.learner = Some(learner);
    let eval = p.evaluators.resolve(&or_default(&config.evaluation, p.defaults.evaluator), "evaluation")?;
    p.evaluators.build(&eval, registry, "evaluation")?;
    c.evaluation = Some(eval);
    if D::NAME == Navigation::NAME {
        let planner = registry.planners.resolve(&or_default(&config.planner, "dijkstra"), "planner")?;
        registry.planners.build(&planner, registry, "planner")?;
        c.planner = Some(planner);
    } else if config.planner.is_some() {
        return Err(ConfigError::Schema {
            key: "planner".into(),
            message: format!("the {} domain has no planner", D::NAME),
        });
    }
    D::tools(&c, registry)?;
    let resolve_seed = |s: &SeedSetConfig, key: &str| -> Result<SeedSetConfig, ConfigError> {
        let k = format!("{key}.strategy");
        let strategy = p.strategies.resolve(&s.strategy, &k)?;
        p.strategies.build(&strategy, registry, &k)?;
        Ok(SeedSetConfig { size: s.size, strategy })
    };
    c.seed_set = resolve_seed(&config.seed_set, "seed_set")?;
    let mut shared_seed_size = c.seed_set.size;
    let mut shared_seed_key = "seed_set.size".to_string();
    if let DesignConfig::Augment(d) = &mut c.design {
        d.pool_strategy = p.strategies.resolve(&d.pool_strategy, "design.pool_strategy")?;
        p.strategies.build(&d.pool_strategy, registry, "design.pool_strategy")?;
        if c.seed_set.size > 0 {
            return Err(ConfigError::Schema {
                key: "seed_set".into(),
                message:
                    "the augment design starts every repetition from design.base_size pool examples; remove [seed_set]"
                        .into(),
            });
        }
        shared_seed_size = d.base_size;
        shared_seed_key = "design.base_size".into();
    }
    for (i, arm) in c.arms.iter_mut().enumerate() {
        let key = format!("arms[{i}]");
        arm.strategy = p.strategies.resolve(&arm.strategy, &format!("{key}.strategy"))?;
        let strategy = p.strategies.build(&arm.strategy, registry, &format!("{key}.strategy"))?;
        let need = strategy.min_training_set();
        let (have, seed_key) = match (&arm.seed_set, &arm.seed_from) {
            // a saved or another arm's set: its size is known only when running
            (_, Some(f)) if f.count == 0 => (need, String::new()),
            (_, Some(f)) => (f.count, format!("{key}.seed_from.count")),
            (Some(s), None) => (s.size, format!("{key}.seed_set.size")),
            (None, None) => (shared_seed_size, shared_seed_key.clone()),
        };
        if have < need {
            return Err(ConfigError::InvalidValue {
                key: seed_key,
                value: have.to_string(),
                allowed: format!(
                    "at least {need}: arm \"{}\" uses strategy {}, which needs a training set to start from",
                    arm.name,
                    strategy.name()
                ),
            });
        }
        if let Some(l) = &arm.learner {
            let l = p.learners.resolve(l, &format!("{key}.learner"))?;
            p.learners.build(&l, registry, &format!("{key}.learner"))?;
            arm.learner = Some(l);
        }
        if let Some(s) = &arm.seed_set {
            arm.seed_set = Some(resolve_seed(s, &format!("{key}.seed_set"))?);
        }
    }
    Ok(ResolvedConfig { domain: D::NAME.into(), config: c })
}

/// Everything of one repetition that the arms share.
struct RepEnv<'a, D: Domain> {
    rep: usize,
    seed: u64,
    scene: Scene<D>,
    oracle: Arc<dyn Oracle<D>>,
    evaluator: Arc<dyn Evaluator<D>>,
    registry: &'a Registry,
    config: &'a ExperimentConfig,
    dir: &'a RunDir,
    figures: bool,
    /// Record every answer for `answers.jsonl`.
    record: bool,
}

/// A training set, the (query, answer) pairs it was built from, the
/// teacher's seconds of each (when known), and what it cost.
struct Answered<D: Domain> {
    data: D::Dataset,
    pairs: Vec<(D::Query, D::Answer)>,
    seconds: Vec<Option<f64>>,
    effort: Effort,
}

impl<D: Domain> Clone for Answered<D> {
    fn clone(&self) -> Self {
        Self {
            data: self.data.clone(),
            pairs: self.pairs.clone(),
            seconds: self.seconds.clone(),
            effort: self.effort.clone(),
        }
    }
}

impl<D: Domain> Answered<D> {
    fn empty() -> Self {
        Self { data: D::Dataset::default(), pairs: Vec::new(), seconds: Vec::new(), effort: Effort::default() }
    }
    fn from_saved(saved: Vec<SavedExample<D::Query, D::Answer>>) -> Self {
        let mut out = Self::empty();
        for e in saved {
            out.push(e.query, e.answer, e.teacher_seconds);
        }
        out
    }
    /// The examples at `positions`, in that order.
    fn pick(&self, positions: impl IntoIterator<Item = usize>) -> Self {
        let mut out = Self::empty();
        for i in positions {
            let (q, a) = self.pairs[i].clone();
            out.push(q, a, self.seconds[i]);
        }
        out
    }
    fn push(&mut self, q: D::Query, a: D::Answer, teacher_seconds: Option<f64>) {
        self.effort.add(&a.effort());
        if let Some(s) = teacher_seconds {
            self.effort.add(&Effort(vec![("teacher_seconds", s)]));
        }
        self.pairs.push((q.clone(), a.clone()));
        self.seconds.push(teacher_seconds);
        self.data.push(q, a);
    }
    fn saved(&self) -> Vec<SavedExample<&D::Query, &D::Answer>> {
        self.pairs
            .iter()
            .zip(&self.seconds)
            .map(|((q, a), &s)| SavedExample { query: q, answer: a, teacher_seconds: s })
            .collect()
    }
    fn queries(&self) -> usize {
        self.pairs.len()
    }
}

/// One saved example of a training set (`training_sets/<arm>/rep<r>.json`).
#[derive(Serialize, serde::Deserialize)]
struct SavedExample<Q, A> {
    query: Q,
    answer: A,
    /// The teacher's seconds (a person's answers); absent for a simulated teacher.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    teacher_seconds: Option<f64>,
}

/// A world with its oracle and evaluator.
struct BuiltWorld<D: Domain> {
    scene: Scene<D>,
    oracle: Arc<dyn Oracle<D>>,
    evaluator: Arc<dyn Evaluator<D>>,
    /// The validation set's answer records (when recording).
    validation: Vec<AnswerRecord>,
}

impl<D: Domain> Clone for BuiltWorld<D> {
    fn clone(&self) -> Self {
        Self {
            scene: self.scene.clone(),
            oracle: Arc::clone(&self.oracle),
            evaluator: Arc::clone(&self.evaluator),
            validation: self.validation.clone(),
        }
    }
}

/// The world, oracle and evaluator of one world seed, built in repetition `rep`.
fn build_world<D: Domain>(
    cfg: &ExperimentConfig,
    registry: &Registry,
    tools: &D::Tools,
    world_seed: u64,
    rep: usize,
) -> Result<BuiltWorld<D>, Error> {
    let p = D::plugins(registry);
    let world = p.worlds.build(&cfg.world, registry, "world")?;
    let oracle_factory = p.oracles.build(cfg.oracle.as_ref().unwrap_or(&PluginSpec::default()), registry, "oracle")?;
    let eval_factory =
        p.evaluators.build(cfg.evaluation.as_ref().unwrap_or(&PluginSpec::default()), registry, "evaluation")?;
    let scene = world.generate(tools, &mut stream(world_seed, "world", 0))?;
    let oracle: Arc<dyn Oracle<D>> = Arc::from(oracle_factory.make(&scene)?);
    let at = Asked { repetition: rep, part: Part::Validation, arm: None, round: 0, index: 0 };
    let asking = Asking::new(oracle.as_ref(), at, cfg.output.answers || oracle.external());
    let evaluator: Arc<dyn Evaluator<D>> =
        Arc::from(eval_factory.make(&scene, &asking, &mut stream(world_seed, "evaluation", 0))?);
    let validation = asking.into_records();
    Ok(BuiltWorld { scene, oracle, evaluator, validation })
}

fn run_domain<D: Domain>(
    config: &ExperimentConfig,
    registry: &Registry,
    options: &RunOptions,
) -> Result<RunOutcome, Error> {
    let resolved = resolve::<D>(config, registry)?;
    let cfg = &resolved.config;
    let fingerprint = fingerprint(&resolved)?;
    let dir = RunDir::create(
        &options.out,
        &DirOptions { force: options.force, resume: options.resume, fingerprint: &fingerprint },
    )?;
    let tools = D::tools(cfg, registry)?;

    let per_rep: u64 = match &cfg.design {
        DesignConfig::Subsets(d) => cfg.arms.len() as u64 * d.sizes.len() as u64,
        _ => cfg.arms.iter().map(|a| a.rounds as u64 + 1).sum::<u64>(),
    };
    let bar = progress_bar(options.progress, per_rep * cfg.repetitions as u64, &cfg.name);
    let mut rows: Vec<Measurement> = Vec::new();
    let mut query_log: Vec<QueryRecord> = Vec::new();
    let mut answer_log: Vec<AnswerRecord> = Vec::new();
    let mut recording = cfg.output.answers;
    let mut metric_infos: Vec<MetricInfo> = Vec::new();
    let mut tables = Vec::new();
    // The augment design keeps one world (and its expert pool) for every repetition.
    let mut fixed_world: Option<BuiltWorld<D>> = None;
    let mut fixed_pool: Option<Answered<D>> = None;

    for rep in 0..cfg.repetitions {
        let seed = derive_seed(cfg.seed, "repetition", rep as u64);
        let fixed = matches!(cfg.design, DesignConfig::Augment(_));
        bar.set_message(format!("repetition {}/{}: world", rep + 1, cfg.repetitions));
        let BuiltWorld { scene, oracle, evaluator, validation } = match (&fixed_world, fixed) {
            (Some(w), true) => BuiltWorld { validation: Vec::new(), ..w.clone() },
            _ => {
                let world_seed = if fixed { derive_seed(cfg.seed, "world", 0) } else { seed };
                let built = build_world::<D>(cfg, registry, &tools, world_seed, rep)?;
                if fixed {
                    fixed_world = Some(built.clone());
                }
                built
            }
        };
        let record = cfg.output.answers || oracle.external();
        recording |= record;
        answer_log.extend(validation);
        if metric_infos.is_empty() {
            metric_infos = evaluator.metrics();
            tables = evaluator.result_tables();
            // before any fitting: a misspelt `output.compare` fails now, not after hours
            compared_metrics(cfg, &metric_infos)?;
        }
        let env = RepEnv {
            rep,
            seed,
            scene,
            oracle,
            evaluator,
            registry,
            config: cfg,
            dir: &dir,
            figures: rep < cfg.output.map_repetitions && !cfg.output.maps.is_none(),
            record,
        };
        if env.figures && !(fixed && rep > 0) {
            for f in env.evaluator.scene_figures() {
                write_figure(&dir, &cfg.output, env.evaluator.placement(), &format!("maps/rep{rep}"), &f)?;
            }
        }
        bar.set_message(format!("repetition {}/{}: seed set", rep + 1, cfg.repetitions));
        let (shared_seed, pool) = match &cfg.design {
            DesignConfig::Augment(d) => {
                if fixed_pool.is_none() {
                    let spec = SeedSetConfig { size: d.pool_size, strategy: d.pool_strategy.clone() };
                    let world_seed = derive_seed(cfg.seed, "world", 0);
                    let at = Asked { repetition: rep, part: Part::Pool, arm: None, round: 0, index: 0 };
                    let (pool, records) =
                        answer_seed_set(&env, &spec, "design.pool_strategy", world_seed, "augment/pool", at)?;
                    answer_log.extend(records);
                    fixed_pool = Some(pool);
                }
                let Some(all) = fixed_pool.as_ref() else { unreachable!("the pool was answered above") };
                let mut order: Vec<usize> = (0..all.queries()).collect();
                order.shuffle(&mut stream(seed, "augment/base", 0));
                let base = all.pick(order[..d.base_size.min(all.queries())].iter().copied());
                let rest: Vec<D::Query> =
                    order[d.base_size.min(all.queries())..].iter().map(|&i| all.pairs[i].0.clone()).collect();
                (base, rest)
            }
            _ => {
                let at = Asked { repetition: rep, part: Part::SeedSet, arm: None, round: 0, index: 0 };
                let (seeds, records) = answer_seed_set(&env, &cfg.seed_set, "seed_set.strategy", seed, "seed-set", at)?;
                answer_log.extend(records);
                (seeds, Vec::new())
            }
        };
        bar.set_message(format!("repetition {}/{}: arms", rep + 1, cfg.repetitions));
        let evaluate_rounds = !matches!(cfg.design, DesignConfig::Subsets(_));
        let mut finished: Vec<Option<ArmResult<D>>> = (0..cfg.arms.len()).map(|_| None).collect();
        // Arms run in waves: an arm seeded from another arm waits for it.
        while finished.iter().any(Option::is_none) {
            let ready: Vec<usize> = (0..cfg.arms.len())
                .filter(|&i| finished[i].is_none())
                .filter(|&i| match cfg.arms[i].seed_from.as_ref().and_then(|f| f.arm.as_ref()) {
                    Some(other) => {
                        cfg.arms.iter().position(|a| &a.name == other).is_some_and(|j| finished[j].is_some())
                    }
                    None => true,
                })
                .collect();
            if ready.is_empty() {
                return Err(ConfigError::Usage("arms[].seed_from forms a cycle".into()).into());
            }
            let results: Vec<Result<ArmResult<D>, Error>> = ready
                .par_iter()
                .map(|&i| {
                    let arm = &cfg.arms[i];
                    let key = arm_key(rep, &arm.name);
                    if let Some(saved) = load_unit::<SavedArm<D::Query, D::Answer>>(&dir, &key) {
                        if evaluate_rounds {
                            bar.inc(arm.rounds as u64 + 1);
                        }
                        return Ok(saved.into_result());
                    }
                    let (start, seed_answers) = arm_start(&env, arm, &shared_seed, &finished)?;
                    let mut result = run_arm(&env, arm, start, &pool, evaluate_rounds, &bar)?;
                    result.answers.splice(0..0, seed_answers);
                    save_unit(&dir, &key, &SavedArm::of(&result))?;
                    Ok(result)
                })
                .collect();
            for (&i, r) in ready.iter().zip(results) {
                finished[i] = Some(r?);
            }
        }
        let finished: Vec<ArmResult<D>> = finished.into_iter().flatten().collect();
        if let DesignConfig::Subsets(d) = &cfg.design {
            bar.set_message(format!("repetition {}/{}: subsets", rep + 1, cfg.repetitions));
            rows.extend(evaluate_subsets(&env, d, &finished, &bar)?);
        }
        for (arm, r) in cfg.arms.iter().zip(finished) {
            let json = serde_json::to_string(&r.training.saved())
                .map_err(|e| Error::Render { name: "training set".into(), message: e.to_string() })?;
            dir.write(&format!("training_sets/{}/rep{rep}.json", arm.name), json.as_bytes())?;
            rows.extend(r.rows);
            query_log.extend(r.queries);
            answer_log.extend(r.answers);
        }
    }
    bar.finish_and_clear();

    let mut meta = run_meta::<D>(cfg, cfg.description.clone(), metric_infos, tables)?;
    meta.counters = Some(report::check::counter_names(&meta, &rows));
    write_manifest::<D>(&dir, cfg, registry, &meta)?;
    dir.write("metrics.csv", &crate::metrics::write_csv(&rows)?)?;
    let queries_json = serde_json::to_string(&query_log)
        .map_err(|e| Error::Render { name: "queries.json".into(), message: e.to_string() })?;
    dir.write("queries.json", queries_json.as_bytes())?;
    if recording {
        dir.write(answers::FILE, &answers::to_jsonl(&answer_log))?;
    }
    let summary = report::write_report(&dir, &meta, &rows, cfg.output.plots)?;
    let resumed = dir.resumed();
    let out = dir.commit()?;
    Ok(RunOutcome { dir: out, summary, measurements: rows, resumed })
}

/// The report's view of a run of `cfg`.
fn run_meta<D: Domain>(
    cfg: &ExperimentConfig,
    description: String,
    metrics: Vec<MetricInfo>,
    tables: Vec<report::table::ResultTable>,
) -> Result<RunMeta, ConfigError> {
    let compare = Some(compared_metrics(cfg, &metrics)?);
    Ok(RunMeta {
        name: cfg.name.clone(),
        description,
        domain: D::NAME.into(),
        arms: cfg.arms.iter().map(|a| a.name.clone()).collect(),
        metrics,
        repetitions: match &cfg.design {
            DesignConfig::Subsets(d) => cfg.repetitions * d.subsets,
            _ => cfg.repetitions,
        },
        tables,
        compare,
        design: match &cfg.design {
            DesignConfig::Sequential {} => "sequential",
            DesignConfig::Subsets(_) => "subsets",
            DesignConfig::Augment(_) => "augment",
        }
        .into(),
        counters: None,
    })
}

/// `output.compare` resolved against the evaluator's `metrics`.
fn compared_metrics(cfg: &ExperimentConfig, metrics: &[MetricInfo]) -> Result<Vec<String>, ConfigError> {
    let names: Vec<String> = metrics.iter().map(|m| m.name.clone()).collect();
    cfg.output.compare.resolve(&names).map_err(|message| ConfigError::Schema { key: "output.compare".into(), message })
}

fn write_manifest<D: Domain>(
    dir: &RunDir,
    cfg: &ExperimentConfig,
    registry: &Registry,
    meta: &RunMeta,
) -> Result<(), Error> {
    let manifest = Manifest {
        alfd_version: env!("CARGO_PKG_VERSION").into(),
        domain: D::NAME.into(),
        seed: cfg.seed,
        config: cfg,
        plugins: PluginList::of(registry),
        report: meta,
    };
    let json = serde_json::to_string_pretty(&manifest)
        .map_err(|e| Error::Render { name: "manifest.json".into(), message: e.to_string() })?;
    dir.write("manifest.json", json.as_bytes())
}

/// Where and how to write an interim report (from the command line).
#[derive(Debug, Clone)]
pub struct InterimOptions {
    /// The folder to write it to.
    pub out: PathBuf,
    /// Replace an existing `out`.
    pub force: bool,
    /// Metrics to test instead of the recorded config's `output.compare`.
    pub compare: Option<CompareMetrics>,
}

/// What an interim report found.
#[derive(Debug, Clone)]
pub struct InterimOutcome {
    /// The folder the interim report was written to.
    pub dir: PathBuf,
    /// The text of its `summary.md`.
    pub summary: String,
    /// Units the unfinished run has finished.
    pub finished: usize,
    /// The process still writing the run, if one is.
    pub writer: Option<u32>,
}

/// An interim report of the unfinished run of `target` (interrupted, or still
/// running in another process): `metrics.csv`, `summary.md`, the plots and a
/// manifest, written to `options.out` from the units the run
/// has finished so far. Its config is the one recorded in the partial folder.
/// Nothing of the run itself is touched, and the numbers are the ones the
/// finished run will report for the same units.
///
/// Included: every finished arm (its rounds, in the `sequential` and
/// `augment` designs) and, in the `subsets` design, every size whose draws
/// are finished for every arm of the repetition (so that the paired tests
/// compare the same draws). The summary's first lines say what is missing.
pub fn interim_report(target: &Path, options: &InterimOptions, registry: &Registry) -> Result<InterimOutcome, Error> {
    let partial = PartialRun::open(target)?;
    let fingerprint = partial.fingerprint()?;
    let bad =
        |m: String| Error::Data(DataError::Read { file: partial.path().join(".checkpoint/fingerprint"), message: m });
    if fingerprint.lines().filter(|l| l.starts_with("alfd ")).count() > 1 {
        // a suite records every member's configuration
        return Err(Error::Config(ConfigError::Usage(format!(
            "{} is a suite; report on its unfinished member with `alfd report {}/MEMBER --interim` \
             (finished members are complete run folders in {0})",
            target.display(),
            partial.path().display()
        ))));
    }
    let (version, json) = fingerprint.split_once('\n').ok_or_else(|| bad("no version line".into()))?;
    let ours = format!("alfd {}", env!("CARGO_PKG_VERSION"));
    if version != ours {
        return Err(bad(format!("the run was started by {version}; this is {ours}")));
    }
    let config: ExperimentConfig = serde_json::from_str(json).map_err(|e| bad(e.to_string()))?;
    match domain_of(&config, registry)? {
        Navigation::NAME => interim_domain::<Navigation>(&config, registry, &partial, &fingerprint, target, options),
        _ => interim_domain::<Skill>(&config, registry, &partial, &fingerprint, target, options),
    }
}

fn interim_domain<D: Domain>(
    config: &ExperimentConfig,
    registry: &Registry,
    partial: &PartialRun,
    fingerprint_text: &str,
    target: &Path,
    options: &InterimOptions,
) -> Result<InterimOutcome, Error> {
    let resolved = resolve::<D>(config, registry)?;
    let cfg = &resolved.config;
    let fp = fingerprint(&resolved)?;
    if fp != fingerprint_text {
        let diff = crate::output::first_difference(fingerprint_text, &fp).unwrap_or_default();
        return Err(Error::Data(DataError::Read {
            file: partial.path().join(".checkpoint/fingerprint"),
            message: format!("the recorded configuration does not resolve to itself ({diff})"),
        }));
    }
    // the metrics and tables the evaluator reports (the world of repetition 0)
    let tools = D::tools(cfg, registry)?;
    let world_seed = match cfg.design {
        DesignConfig::Augment(_) => derive_seed(cfg.seed, "world", 0),
        _ => derive_seed(cfg.seed, "repetition", 0),
    };
    let world = build_world::<D>(cfg, registry, &tools, world_seed, 0)?;

    let mut rows = Vec::new();
    let mut finished = 0;
    // every unit of the run; unknown while an arm of the subsets design has
    // not chosen its training set (its size sets its draws)
    let mut total = Some(0);
    let mut notes = Vec::new();
    for rep in 0..cfg.repetitions {
        let arms: Vec<Option<SavedArm<D::Query, D::Answer>>> =
            cfg.arms.iter().map(|a| decode_unit(partial.unit(&arm_key(rep, &a.name)))).collect();
        finished += arms.iter().flatten().count();
        total = total.map(|t| t + arms.len());
        let missing: Vec<&str> =
            cfg.arms.iter().zip(&arms).filter(|(_, a)| a.is_none()).map(|(c, _)| c.name.as_str()).collect();
        if !missing.is_empty() {
            notes.push(format!("repetition {rep}: arms not finished: {}", missing.join(", ")));
        }
        let DesignConfig::Subsets(design) = &cfg.design else {
            rows.extend(arms.into_iter().flatten().flat_map(|a| loaded_rows(a.rows)));
            continue;
        };
        // per arm and size: the finished draws' rows, or None if any is missing
        let mut groups: Vec<Vec<Option<Vec<Measurement>>>> = Vec::new();
        for (arm, saved) in cfg.arms.iter().zip(&arms) {
            let mut per_size = Vec::new();
            for &n in &design.sizes {
                let Some(saved) = saved else {
                    per_size.push(None);
                    total = None;
                    continue;
                };
                let mut got = Vec::new();
                let mut all = true;
                let draws = subset_draws(design, n, saved.training.len());
                total = total.map(|t| t + draws);
                for r in 0..draws {
                    match decode_unit::<Vec<SavedRow>>(partial.unit(&subset_key(rep, &arm.name, n, r))) {
                        Some(saved_rows) => {
                            finished += 1;
                            got.extend(loaded_rows(saved_rows));
                        }
                        None => all = false,
                    }
                }
                per_size.push(all.then_some(got));
            }
            groups.push(per_size);
        }
        let complete: Vec<usize> = (0..design.sizes.len()).filter(|&k| groups.iter().all(|g| g[k].is_some())).collect();
        for g in &mut groups {
            for &k in &complete {
                rows.extend(g[k].take().unwrap_or_default());
            }
        }
        let sizes: Vec<String> = complete.iter().map(|&k| design.sizes[k].to_string()).collect();
        notes.push(format!(
            "repetition {rep}: sizes finished for every arm: {}",
            if sizes.is_empty() { "none yet".to_string() } else { sizes.join(", ") }
        ));
    }
    let writer = partial.writer();
    let state = match writer {
        Some(pid) => format!("still running as process {pid}"),
        None => "interrupted".to_string(),
    };
    let description = format!(
        "**Interim report** of the unfinished run {} ({state}; {finished}{} units finished): {}. {}",
        target.display(),
        total.map(|t| format!(" of {t}")).unwrap_or_default(),
        notes.join("; "),
        cfg.description
    );
    let mut meta = run_meta::<D>(cfg, description, world.evaluator.metrics(), world.evaluator.result_tables())?;
    if let Some(spec) = &options.compare {
        meta.set_compare(spec)?;
    }
    meta.name = format!("{} (interim)", cfg.name); // in the summary's and every plot's title
    meta.counters = Some(report::check::counter_names(&meta, &rows));
    let dir = RunDir::create(&options.out, &DirOptions { force: options.force, resume: false, fingerprint: &fp })?;
    write_manifest::<D>(&dir, cfg, registry, &meta)?;
    dir.write("metrics.csv", &crate::metrics::write_csv(&rows)?)?;
    let summary = report::write_report(&dir, &meta, &rows, cfg.output.plots)?;
    let dir = dir.commit()?;
    Ok(InterimOutcome { dir, summary, finished, writer })
}

/// What a run's output is a function of: the alfd version and the resolved
/// configuration, less the thread count (the output does not depend on it).
pub fn fingerprint(resolved: &ResolvedConfig) -> Result<String, Error> {
    let mut config = resolved.config.clone();
    config.threads = 0;
    let json = serde_json::to_string_pretty(&config)
        .map_err(|e| Error::Render { name: "config fingerprint".into(), message: e.to_string() })?;
    Ok(format!("alfd {}\n{json}\n", env!("CARGO_PKG_VERSION")))
}

/// A measurement as saved in a checkpoint unit, its value as bits so that
/// every value (NaN and infinities included) comes back exactly.
#[derive(Serialize, Deserialize)]
struct SavedRow {
    arm: String,
    repetition: usize,
    round: usize,
    examples: usize,
    metric: String,
    bits: u64,
}

fn saved_rows(rows: &[Measurement]) -> Vec<SavedRow> {
    rows.iter()
        .map(|m| SavedRow {
            arm: m.arm.clone(),
            repetition: m.repetition,
            round: m.round,
            examples: m.examples,
            metric: m.metric.clone(),
            bits: m.value.to_bits(),
        })
        .collect()
}

fn loaded_rows(rows: Vec<SavedRow>) -> Vec<Measurement> {
    rows.into_iter()
        .map(|r| Measurement {
            arm: r.arm,
            repetition: r.repetition,
            round: r.round,
            examples: r.examples,
            metric: r.metric,
            value: f64::from_bits(r.bits),
        })
        .collect()
}

/// One finished arm of one repetition, as a checkpoint unit.
#[derive(Serialize, Deserialize)]
struct SavedArm<Q, A> {
    rows: Vec<SavedRow>,
    queries: Vec<QueryRecord>,
    training: Vec<SavedExample<Q, A>>,
    /// The arm's answer records (empty unless recording); a unit saved
    /// before this field existed does not decode and is computed again.
    answers: Vec<AnswerRecord>,
}

impl<Q: Clone, A: Clone> SavedArm<Q, A> {
    fn of<D: Domain<Query = Q, Answer = A>>(r: &ArmResult<D>) -> Self {
        Self {
            rows: saved_rows(&r.rows),
            queries: r.queries.clone(),
            training: r
                .training
                .saved()
                .into_iter()
                .map(|e| SavedExample {
                    query: e.query.clone(),
                    answer: e.answer.clone(),
                    teacher_seconds: e.teacher_seconds,
                })
                .collect(),
            answers: r.answers.clone(),
        }
    }
    fn into_result<D: Domain<Query = Q, Answer = A>>(self) -> ArmResult<D> {
        ArmResult {
            rows: loaded_rows(self.rows),
            queries: self.queries,
            training: Answered::from_saved(self.training),
            answers: self.answers,
        }
    }
}

fn save_unit<T: Serialize>(dir: &RunDir, key: &str, value: &T) -> Result<(), Error> {
    let json = serde_json::to_vec(value)
        .map_err(|e| Error::Render { name: format!("checkpoint unit {key}"), message: e.to_string() })?;
    dir.save_unit(key, &json)
}

/// A unit an interrupted run finished; one that does not decode (never
/// written by this version) is simply computed again.
fn load_unit<T: DeserializeOwned>(dir: &RunDir, key: &str) -> Option<T> {
    decode_unit(dir.unit(key))
}

fn decode_unit<T: DeserializeOwned>(bytes: Option<Vec<u8>>) -> Option<T> {
    serde_json::from_slice(&bytes?).ok()
}

/// Checkpoint key of one arm of repetition `rep`.
fn arm_key(rep: usize, arm: &str) -> String {
    format!("rep{rep}/arm/{arm}")
}

/// Checkpoint key of subset draw `r` of size `n` of an arm's set.
fn subset_key(rep: usize, arm: &str, n: usize, r: usize) -> String {
    format!("rep{rep}/subsets/{arm}/n{n}-r{r}")
}

/// Subset draws of size `n` from a training set of `len` examples. Every
/// subset of the full size is the full set: it is trained once (repeating it
/// would fake replication in the paired tests); larger sizes have none.
fn subset_draws(design: &SubsetsDesign, n: usize, len: usize) -> usize {
    match n.cmp(&len) {
        std::cmp::Ordering::Less => design.subsets,
        std::cmp::Ordering::Equal => 1,
        std::cmp::Ordering::Greater => 0,
    }
}

/// The training set an arm starts from: another arm's, a saved file, its own
/// seed set, or the shared one; with the answer records of its own seed set.
fn arm_start<D: Domain>(
    env: &RepEnv<'_, D>,
    arm: &ArmConfig,
    shared: &Answered<D>,
    finished: &[Option<ArmResult<D>>],
) -> Result<(Answered<D>, Vec<AnswerRecord>), Error> {
    let index = env.config.arms.iter().position(|a| a.name == arm.name).unwrap_or(0);
    let take = |set: &Answered<D>, count: usize| {
        let n = if count == 0 { set.queries() } else { count.min(set.queries()) };
        (set.pick(0..n), Vec::new())
    };
    if let Some(from) = &arm.seed_from {
        if let Some(other) = &from.arm {
            let j = env.config.arms.iter().position(|a| &a.name == other);
            let done = j.and_then(|j| finished[j].as_ref()).ok_or_else(|| {
                Error::Config(ConfigError::Usage(format!("arms[{index}].seed_from.arm: {other} has not run")))
            })?;
            return Ok(take(&done.training, from.count));
        }
        if let Some(file) = &from.file {
            let path = PathBuf::from(file.replace("{rep}", &env.rep.to_string()));
            let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
            let saved: Vec<SavedExample<D::Query, D::Answer>> = serde_json::from_str(&text).map_err(|e| {
                Error::Data(DataError::BadValue {
                    file: path.clone(),
                    row: e.line(),
                    column: e.column().to_string(),
                    message: format!("not a saved training set: {e}"),
                })
            })?;
            return Ok(take(&Answered::from_saved(saved), from.count));
        }
    }
    match &arm.seed_set {
        Some(s) => answer_seed_set(
            env,
            s,
            &format!("arms[{index}].seed_set.strategy"),
            env.seed,
            &format!("arm/{}/seed-set", arm.name),
            Asked { repetition: env.rep, part: Part::SeedSet, arm: Some(arm.name.clone()), round: 0, index: 0 },
        ),
        None => Ok((shared.clone(), Vec::new())),
    }
}

fn progress_bar(show: bool, steps: u64, name: &str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(steps);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} steps  {msg}")
    {
        bar.set_style(style);
    }
    bar.set_prefix(name.to_string());
    bar
}

/// Asks `s.size` queries chosen by `s.strategy` under the learner's prior model,
/// drawing from streams of `seed` named `stream_name/...`, at `at` (the
/// first query's index; the others follow); with their answer records.
fn answer_seed_set<D: Domain>(
    env: &RepEnv<'_, D>,
    s: &SeedSetConfig,
    key: &str,
    seed: u64,
    stream_name: &str,
    mut at: Asked,
) -> Result<(Answered<D>, Vec<AnswerRecord>), Error> {
    let mut out = Answered::empty();
    let mut records = Vec::new();
    if s.size == 0 {
        return Ok((out, records));
    }
    let p = D::plugins(env.registry);
    let learner = build_learner(env, None)?;
    let mut strategy = p.strategies.build(&s.strategy, env.registry, key)?;
    let model = learner.fit(&env.scene.view, &out.data, &mut stream(seed, &format!("{stream_name}/fit"), 0))?;
    let ctx = QueryContext {
        view: &*env.scene.view,
        data: &out.data,
        model: &model,
        learner: learner.as_ref(),
        round: 0,
        pool: &[],
    };
    let queries = strategy.select(&ctx, s.size, &mut stream(seed, &format!("{stream_name}/select"), 0))?;
    let mut rng = stream(seed, &format!("{stream_name}/oracle"), 0);
    let mut answered = Vec::with_capacity(queries.len());
    for q in queries {
        let given = answers::ask(env.oracle.as_ref(), &at, &q, &mut rng, env.record, &mut records)?;
        at.index += 1;
        answered.push((q, given));
    }
    for (q, g) in answered {
        out.push(q, g.answer, g.teacher_seconds);
    }
    Ok((out, records))
}

fn build_learner<D: Domain>(
    env: &RepEnv<'_, D>,
    arm: Option<(usize, &ArmConfig)>,
) -> Result<Box<dyn Learner<D>>, Error> {
    let p = D::plugins(env.registry);
    let (spec, key) = match arm {
        Some((i, a)) if a.learner.is_some() => (a.learner.clone().unwrap_or_default(), format!("arms[{i}].learner")),
        _ => (env.config.learner.clone().unwrap_or_default(), "learner".to_string()),
    };
    Ok(p.learners.build(&spec, env.registry, &key)?)
}

/// One asked query, for `queries.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct QueryRecord {
    arm: String,
    repetition: usize,
    round: usize,
    query: serde_json::Value,
}

struct ArmResult<D: Domain> {
    rows: Vec<Measurement>,
    queries: Vec<QueryRecord>,
    training: Answered<D>,
    /// Answer records of the arm's own seed set and rounds (when recording).
    answers: Vec<AnswerRecord>,
}

fn push_rows(
    rows: &mut Vec<Measurement>,
    key: (&str, usize, usize, usize),
    values: &[MetricValue],
    effort: &Effort,
    asked: usize,
) {
    let (arm, repetition, round, examples) = key;
    let mut push = |metric: &str, value: f64| {
        rows.push(Measurement { arm: arm.into(), repetition, round, examples, metric: metric.into(), value });
    };
    for v in values {
        push(&v.name, v.value);
    }
    for &(k, v) in &effort.0 {
        push(k, v);
    }
    push("queries", asked as f64);
}

fn run_arm<D: Domain>(
    env: &RepEnv<'_, D>,
    arm: &ArmConfig,
    start: Answered<D>,
    pool: &[D::Query],
    evaluate: bool,
    bar: &indicatif::ProgressBar,
) -> Result<ArmResult<D>, Error> {
    let index = env.config.arms.iter().position(|a| a.name == arm.name).unwrap_or(0);
    let p = D::plugins(env.registry);
    let learner = build_learner(env, Some((index, arm)))?;
    let mut strategy: Box<dyn QueryStrategy<D>> =
        p.strategies.build(&arm.strategy, env.registry, &format!("arms[{index}].strategy"))?;
    let name = &arm.name;
    let mut training = start;
    let mut rows = Vec::new();
    let mut log = Vec::new();
    let mut records = Vec::new();
    let view: &D::View = &env.scene.view;
    let limit = if arm.max_queries == 0 { usize::MAX } else { arm.max_queries };
    let figure_dir = format!("maps/rep{}/{}", env.rep, name);
    let mut figures = Vec::<(String, Figure)>::new();
    // `maps = "final"` means the round an arm ends at: its last round, the
    // round its query budget ran out, or the round its strategy had nothing
    // left to ask (an active learner that has succeeded stops early).
    let final_only = matches!(&env.config.output.maps, MapRounds::Named(s) if s == "final");
    let figures_on = evaluate && env.figures;

    for round in 0..=arm.rounds {
        let last = round == arm.rounds || training.queries() >= limit;
        let draw = figures_on && (env.config.output.maps.includes(round, arm.rounds) || (final_only && last));
        // Without per-round evaluation (the subsets design) only the final
        // set matters: skip fitting unless the strategy needs the model.
        if !evaluate && last {
            break;
        }
        let model =
            learner.fit(view, &training.data, &mut stream(env.seed, &format!("arm/{name}/fit"), round as u64))?;
        if evaluate {
            let values = env.evaluator.evaluate(&model, &training.data)?;
            push_rows(
                &mut rows,
                (name, env.rep, round, training.data.len()),
                &values,
                &training.effort,
                training.queries(),
            );
            bar.inc(1);
        }
        if draw {
            for fig in env.evaluator.model_figures(&model, &training.data) {
                figures.push((format!("round{round}_{}", fig.name()), fig));
            }
        }
        if last {
            if final_only && figures_on && round > 0 {
                // The strategy's pictures of its last selection (the round before).
                for fig in strategy.figures() {
                    figures.push((format!("round{}_{}", round - 1, fig.name()), fig));
                }
            }
            break;
        }
        let ctx = QueryContext {
            view,
            data: &training.data,
            model: &model,
            learner: learner.as_ref(),
            round: round + 1,
            pool,
        };
        let budget = arm.batch.min(limit - training.queries());
        let queries =
            strategy.select(&ctx, budget, &mut stream(env.seed, &format!("arm/{name}/select"), round as u64))?;
        if draw {
            for fig in strategy.figures() {
                figures.push((format!("round{round}_{}", fig.name()), fig));
            }
        }
        if queries.is_empty() {
            if final_only && figures_on && !draw {
                for fig in env.evaluator.model_figures(&model, &training.data) {
                    figures.push((format!("round{round}_{}", fig.name()), fig));
                }
                for fig in strategy.figures() {
                    figures.push((format!("round{round}_{}", fig.name()), fig));
                }
            }
            if evaluate {
                bar.inc((arm.rounds - round) as u64);
            }
            break;
        }
        let mut rng = stream(env.seed, &format!("arm/{name}/oracle"), round as u64);
        let mut answered = Vec::new();
        let mut asked = training.queries();
        let mut at =
            Asked { repetition: env.rep, part: Part::Round, arm: Some(name.clone()), round: round + 1, index: 0 };
        for q in queries {
            let mut next = Some(q);
            while let Some(q) = next.take() {
                if asked >= limit {
                    break;
                }
                let given = answers::ask(env.oracle.as_ref(), &at, &q, &mut rng, env.record, &mut records)?;
                at.index += 1;
                asked += 1;
                log.push(QueryRecord {
                    arm: name.clone(),
                    repetition: env.rep,
                    round: round + 1,
                    query: serde_json::to_value(&q).unwrap_or(serde_json::Value::Null),
                });
                next = strategy.follow_up(&ctx, &q, &given.answer);
                answered.push((q, given));
            }
        }
        for (q, g) in answered {
            training.push(q, g.answer, g.teacher_seconds);
        }
    }
    for (stem, fig) in figures {
        write_figure(env.dir, &env.config.output, env.evaluator.placement(), &figure_dir, &fig.renamed(stem))?;
    }
    Ok(ArmResult { rows, queries: log, training, answers: records })
}

/// The `subsets` design: every arm's final training set, evaluated on `subsets`
/// random subsets of each size. Draw `r` of size `n` picks the same example
/// positions for every arm whose set has the same size (a paired design).
fn evaluate_subsets<D: Domain>(
    env: &RepEnv<'_, D>,
    design: &SubsetsDesign,
    arms: &[ArmResult<D>],
    bar: &indicatif::ProgressBar,
) -> Result<Vec<Measurement>, Error> {
    let mut jobs = Vec::new();
    for (a, result) in arms.iter().enumerate() {
        for (k, &n) in design.sizes.iter().enumerate() {
            for r in 0..subset_draws(design, n, result.training.queries()) {
                jobs.push((a, k, n, r));
            }
        }
    }
    let done = Mutex::new(std::collections::BTreeSet::new());
    let rows = run_in_order(&execution_order(&jobs), |j| {
        let (a, k, n, r) = jobs[j];
        let arm = &env.config.arms[a];
        let training = &arms[a].training;
        let key = subset_key(env.rep, &arm.name, n, r);
        let out = match load_unit::<Vec<SavedRow>>(env.dir, &key) {
            Some(saved) => loaded_rows(saved),
            None => {
                let out = fit_subset(env, design, (a, arm), training, (k, n, r))?;
                save_unit(env.dir, &key, &saved_rows(&out))?;
                out
            }
        };
        let mut d = done.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        d.insert((a, k, r));
        if (0..subset_draws(design, n, training.queries())).all(|rr| d.contains(&(a, k, rr))) {
            bar.inc(1);
        }
        Ok(out)
    })?;
    Ok(rows.into_iter().flatten().collect())
}

/// The order subset jobs `(arm, size index, size, draw)` are started in:
/// size by size, each size's draws in turn, each draw for every arm. So at
/// any moment the finished fits are whole sizes for every arm but for the
/// few in flight, and an interrupted run's `report --interim` (or a resumed
/// one) has paired comparisons from the smallest sizes up.
fn execution_order(jobs: &[(usize, usize, usize, usize)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by_key(|&j| {
        let (a, k, _, r) = jobs[j];
        (k, r, a)
    });
    order
}

/// `f(j)` for every job `j` of `order` (a permutation of `0..order.len()`),
/// started in `order`'s order with one job per thread of the current pool at
/// a time (each job may use the pool itself); the results come back by job
/// index. After a job fails no other starts, and the error of the failed job
/// with the smallest index is returned.
fn run_in_order<T: Send>(order: &[usize], f: impl Fn(usize) -> Result<T, Error> + Sync) -> Result<Vec<T>, Error> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering::Relaxed};
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let workers = rayon::current_num_threads().clamp(1, order.len().max(1));
    let finished: Vec<Vec<(usize, Result<T, Error>)>> = (0..workers)
        .into_par_iter()
        .with_max_len(1)
        .map(|_| {
            let mut mine = Vec::new();
            while !failed.load(Relaxed) {
                let Some(&j) = order.get(next.fetch_add(1, Relaxed)) else { break };
                let result = f(j);
                failed.fetch_or(result.is_err(), Relaxed);
                mine.push((j, result));
            }
            mine
        })
        .collect();
    let mut slots: Vec<Option<Result<T, Error>>> = (0..order.len()).map(|_| None).collect();
    for (j, result) in finished.into_iter().flatten() {
        slots[j] = Some(result);
    }
    let mut out = Vec::with_capacity(order.len());
    for slot in slots.into_iter().flatten() {
        out.push(slot?);
    }
    Ok(out)
}

/// Subset draw `r` of size `n` of arm `a`'s training set, fitted and evaluated.
fn fit_subset<D: Domain>(
    env: &RepEnv<'_, D>,
    design: &SubsetsDesign,
    (a, arm): (usize, &ArmConfig),
    training: &Answered<D>,
    (k, n, r): (usize, usize, usize),
) -> Result<Vec<Measurement>, Error> {
    let mut idx: Vec<usize> = (0..training.queries()).collect();
    idx.shuffle(&mut stream(env.seed, &format!("subsets/n{n}"), r as u64));
    idx.truncate(n);
    idx.sort_unstable();
    let subset = training.pick(idx.iter().copied());
    let learner = build_learner(env, Some((a, arm)))?;
    let model =
        learner.fit(&env.scene.view, &subset.data, &mut stream(env.seed, &format!("subsets/n{n}/fit"), r as u64))?;
    let values = env.evaluator.evaluate(&model, &subset.data)?;
    // The whole set (like the paper's Figs. 1a and 6a): its learned cost
    // with its demonstrations, when the arm's final round gets maps.
    if n == training.queries() && env.figures && env.config.output.maps.includes(arm.rounds, arm.rounds) {
        for fig in env.evaluator.model_figures(&model, &subset.data) {
            let name = format!("full_set_{}", fig.name());
            write_figure(
                env.dir,
                &env.config.output,
                env.evaluator.placement(),
                &format!("maps/rep{}/{}", env.rep, arm.name),
                &fig.renamed(name),
            )?;
        }
    }
    let mut out = Vec::new();
    let repetition = env.rep * design.subsets + r;
    push_rows(&mut out, (&arm.name, repetition, k, n), &values, &subset.effort, n);
    Ok(out)
}

/// Draws `fig` into `sub/` and, with `output.rasters`, saves a scalar map's
/// values as `sub/NAME.npy` (float64, rows × cols, C order) and/or
/// `sub/NAME.tif` (float64 GeoTIFF placed by `place`).
fn write_figure(
    dir: &RunDir,
    output: &OutputConfig,
    place: Placement<'_>,
    sub: &str,
    fig: &Figure,
) -> Result<(), Error> {
    for (ext, bytes) in crate::report::render::render(fig)? {
        dir.write(&format!("{sub}/{}.{ext}", fig.name()), &bytes)?;
    }
    if let Some(values) = fig.raster() {
        let shape = values.shape();
        if output.rasters.npy() {
            dir.write(
                &format!("{sub}/{}.npy", fig.name()),
                &crate::npy::encode(&[shape.rows, shape.cols], values.as_slice()),
            )?;
        }
        if output.rasters.geotiff() {
            let name = format!("{sub}/{}.tif", fig.name());
            let bytes = place.encode(values).map_err(|e| crate::error::DataError::Read {
                file: name.clone().into(),
                message: format!("cannot encode the GeoTIFF: {e}"),
            })?;
            dir.write(&name, &bytes)?;
        }
    }
    Ok(())
}

/// Names of every registered plugin, by role, for the manifest.
#[derive(Debug, Clone, Serialize)]
pub struct PluginList {
    /// `role → kinds`, navigation roles prefixed `navigation.`, skill ones `skill.`.
    pub roles: Vec<(String, Vec<String>)>,
}

impl PluginList {
    /// The list of `registry`.
    pub fn of(registry: &Registry) -> Self {
        fn kinds<T: ?Sized + 'static>(t: &crate::registry::PluginTable<T>) -> Vec<String> {
            t.kinds().into_iter().map(String::from).collect()
        }
        let n = &registry.navigation;
        let s = &registry.skill;
        Self {
            roles: vec![
                ("navigation.world".into(), kinds(&n.worlds)),
                ("navigation.oracle".into(), kinds(&n.oracles)),
                ("navigation.learner".into(), kinds(&n.learners)),
                ("navigation.strategy".into(), kinds(&n.strategies)),
                ("navigation.evaluator".into(), kinds(&n.evaluators)),
                ("skill.world".into(), kinds(&s.worlds)),
                ("skill.oracle".into(), kinds(&s.oracles)),
                ("skill.learner".into(), kinds(&s.learners)),
                ("skill.strategy".into(), kinds(&s.strategies)),
                ("skill.evaluator".into(), kinds(&s.evaluators)),
                ("planner".into(), kinds(&registry.planners)),
                ("density".into(), kinds(&registry.densities)),
            ],
        }
    }
}

#[derive(Serialize)]
struct Manifest<'a> {
    alfd_version: String,
    domain: String,
    seed: u64,
    config: &'a ExperimentConfig,
    plugins: PluginList,
    report: &'a RunMeta,
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Two arms, sizes 5 and 10 with two draws each, listed arm by arm.
    const JOBS: [(usize, usize, usize, usize); 8] = [
        (0, 0, 5, 0),
        (0, 0, 5, 1),
        (0, 1, 10, 0),
        (0, 1, 10, 1),
        (1, 0, 5, 0),
        (1, 0, 5, 1),
        (1, 1, 10, 0),
        (1, 1, 10, 1),
    ];

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
    }

    #[test]
    fn subset_jobs_start_size_by_size_then_draw_then_arm() {
        let order: Vec<_> = execution_order(&JOBS).into_iter().map(|j| JOBS[j]).collect();
        assert_eq!(
            order,
            [
                (0, 0, 5, 0),
                (1, 0, 5, 0),
                (0, 0, 5, 1),
                (1, 0, 5, 1),
                (0, 1, 10, 0),
                (1, 1, 10, 0),
                (0, 1, 10, 1),
                (1, 1, 10, 1)
            ]
        );
    }

    #[test]
    fn jobs_run_in_the_given_order_and_come_back_by_index() {
        let order = execution_order(&JOBS);
        // one thread: started exactly in order
        let started = Mutex::new(Vec::new());
        let out = pool(1)
            .install(|| {
                run_in_order(&order, |j| {
                    started.lock().unwrap().push(j);
                    Ok(j * 10)
                })
            })
            .unwrap();
        assert_eq!(out, (0..8).map(|j| j * 10).collect::<Vec<_>>(), "results by job index");
        assert_eq!(started.into_inner().unwrap(), order);
        // three threads, each job using the pool as well: the same results,
        // never more jobs at a time than threads
        let in_flight = AtomicUsize::new(0);
        let peak = AtomicUsize::new(0);
        let out = pool(3)
            .install(|| {
                run_in_order(&order, |j| {
                    let now = in_flight.fetch_add(1, Ordering::SeqCst) + 1;
                    peak.fetch_max(now, Ordering::SeqCst);
                    let s: usize = (0..20_000usize).into_par_iter().map(|x| x % 7).sum();
                    assert_eq!(s, 59_997);
                    in_flight.fetch_sub(1, Ordering::SeqCst);
                    Ok(j * 10)
                })
            })
            .unwrap();
        assert_eq!(out, (0..8).map(|j| j * 10).collect::<Vec<_>>());
        assert!((1..=3).contains(&peak.load(Ordering::SeqCst)));
    }

    #[test]
    fn no_job_starts_after_a_failure_and_the_error_is_returned() {
        let order: Vec<usize> = (0..50).collect();
        let ran = AtomicUsize::new(0);
        let err = pool(2)
            .install(|| {
                run_in_order(&order, |j| {
                    ran.fetch_add(1, Ordering::SeqCst);
                    if j == 3 { Err(Error::Config(ConfigError::Usage(format!("job {j} failed")))) } else { Ok(j) }
                })
            })
            .unwrap_err();
        assert!(err.to_string().contains("job 3 failed"), "{err}");
        // jobs 0-3, and at most one more started by the other thread meanwhile
        assert!((4..=5).contains(&ran.load(Ordering::SeqCst)), "{} jobs ran", ran.load(Ordering::SeqCst));
        assert_eq!(pool(2).install(|| run_in_order::<usize>(&[], |_| unreachable!())).unwrap(), Vec::<usize>::new());
    }
}
