//! The experiment loop and its designs (`sequential`, `subsets`, `augment`, `stream`).
//!
//! For every repetition: generate the world, build its oracle and evaluator
//! (the validation set is shared by all arms of the repetition), answer the
//! shared seed set; then, per arm (in parallel): fit → evaluate → select →
//! ask the oracle → add the answers → repeat for `rounds`.
//!
//! The pieces, one file each: `runner` (repetitions and the waves of arms,
//! plugins from a `Parts`: the registry here, plain values in the tests),
//! `arm` (the arm loop), `design` (one trait, one file per design), `store`
//! (checkpoint units behind `get_or_compute`), `observe` (progress bar, maps,
//! training-set files, the query log and `answers.jsonl`, called at fixed moments),
//! `interim` (`report --interim`) and `schedule` (the subsets design's job
//! order). This file holds the entry points and the registry's side.
//!
//! Randomness: repetition `r` has seed `derive_seed(seed, "repetition", r)`;
//! every draw below comes from a stream of it named after its purpose and,
//! for arm-specific draws, the arm's name (`arm/<name>/select`, round). So a
//! run is bit-identical on any number of threads, and adding an arm does not
//! change the numbers of the others.

mod arm;
mod design;
mod interim;
mod observe;
mod runner;
mod schedule;
pub mod shard;
mod store;
#[cfg(test)]
mod tests;

use crate::answers::{self, Asking};
use crate::config::{ArmConfig, AskRule, CompareMetrics, DesignConfig, ExperimentConfig, PluginSpec, SeedSetConfig};
use crate::domain::Domain;
use crate::error::{ConfigError, DataError, Error, PluginError};
use crate::evaluator::Evaluator;
use crate::evaluator::EvaluatorFactory;
use crate::learner::Learner;
use crate::metrics::{Measurement, MetricInfo};
use crate::oracle::OracleFactory;
use crate::oracle::{Asked, Oracle, Part};
use crate::output::{DirOptions, PartialRun, RunDir};
use crate::query::QueryStrategy;
use crate::registry::{AnyDomain, InterimRun, PluginTable, Prepared, Registry};
use crate::report::{self, RunMeta};
use crate::rng::stream;
use crate::stop::StopRule;
use crate::world::World;
use design::design_of;
pub(crate) use interim::interim_domain;
use observe::{AnswerLog, Maps, Observers, Progress, QueryLog, TrainingSets};
use runner::{BuiltWorld, Parts, Runner};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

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
pub fn domain_of<'r>(config: &ExperimentConfig, registry: &'r Registry) -> Result<&'r dyn AnyDomain, ConfigError> {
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
    domain_of(config, registry)?.validate(config, registry)
}

/// Runs an experiment and writes its run folder.
pub fn run(config: &ExperimentConfig, registry: &Registry, options: &RunOptions) -> Result<RunOutcome, Error> {
    let threads = config.threads;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Plugin(PluginError::failed("threads", e.to_string())))?;
    pool.install(|| domain_of(config, registry)?.run(config, registry, options))
}

/// The config's table, else the domain's default kind ("": none, so the
/// table's `kind` is reported missing).
fn or_default(spec: &Option<PluginSpec>, kind: &str) -> PluginSpec {
    spec.clone().unwrap_or_else(|| if kind.is_empty() { PluginSpec::default() } else { PluginSpec::of_kind(kind) })
}

pub(crate) fn resolve<D: Domain>(
    config: &ExperimentConfig,
    registry: &Registry,
) -> Result<ResolvedConfig, ConfigError> {
    Ok(prepare::<D>(config, registry)?.0)
}

/// Every plugin table of a config, resolved once ([`Prepared`]): what the
/// loop builds its plugins from, so that no table is parsed again per arm,
/// repetition or subset fit. Strategies are found by their config key
/// (`arms[0].strategy`, `seed_set.strategy`, `design.pool_strategy`, ...).
pub(crate) struct PreparedPlugins<D: Domain> {
    world: Prepared<dyn World<D>>,
    oracle: Prepared<dyn OracleFactory<D>>,
    evaluation: Prepared<dyn EvaluatorFactory<D>>,
    learner: Prepared<dyn Learner<D>>,
    arm_learners: Vec<Option<Prepared<dyn Learner<D>>>>,
    strategies: BTreeMap<String, Prepared<dyn QueryStrategy<D>>>,
    /// Each arm's stopping rules, in config order.
    stops: Vec<Vec<Prepared<dyn StopRule<D>>>>,
    tools: D::Tools,
}

/// Resolves and checks every plugin table of `config` once: each is
/// prepared (parsed, validated, defaults filled in) and built once to check
/// that it can be. Returns the complete config and the prepared plugins.
pub(crate) fn prepare<D: Domain>(
    config: &ExperimentConfig,
    registry: &Registry,
) -> Result<(ResolvedConfig, PreparedPlugins<D>), ConfigError> {
    let p = D::plugins(registry);
    let mut c = config.clone();
    let world = checked(&p.worlds, &config.world, registry, "world")?;
    c.world = world.spec().clone();
    let oracle = checked(&p.oracles, &or_default(&config.oracle, p.defaults.oracle), registry, "oracle")?;
    c.oracle = Some(oracle.spec().clone());
    let learner = checked(&p.learners, &or_default(&config.learner, p.defaults.learner), registry, "learner")?;
    c.learner = Some(learner.spec().clone());
    let evaluation =
        checked(&p.evaluators, &or_default(&config.evaluation, p.defaults.evaluator), registry, "evaluation")?;
    c.evaluation = Some(evaluation.spec().clone());
    if let Some(key) = config.tools.keys().find(|k| p.tools().iter().all(|t| t.key != k.as_str())) {
        return Err(ConfigError::Schema { key: key.clone(), message: format!("the {} domain has no {key}", D::NAME) });
    }
    for t in p.tools() {
        let spec = t.table.resolve_spec(&or_default(&config.tools.get(t.key).cloned(), t.default_kind), t.key)?;
        c.tools.insert(t.key.into(), spec);
    }
    // the domain builds its tools from the resolved tables: the check that they can be built
    let tools = D::tools(&c, registry)?;
    let mut strategies = BTreeMap::new();
    type Strategies<D> = BTreeMap<String, Prepared<dyn QueryStrategy<D>>>;
    let resolve_seed = |s: &SeedSetConfig, key: &str, strategies: &mut Strategies<D>| {
        let k = format!("{key}.strategy");
        let strategy = checked(&p.strategies, &s.strategy, registry, &k)?;
        let resolved = SeedSetConfig { size: s.size, strategy: strategy.spec().clone() };
        strategies.insert(k, strategy);
        Ok::<_, ConfigError>(resolved)
    };
    c.seed_set = resolve_seed(&config.seed_set, "seed_set", &mut strategies)?;
    let mut shared_seed_size = c.seed_set.size;
    let mut shared_seed_key = "seed_set.size".to_string();
    if let DesignConfig::Augment(d) = &mut c.design {
        let key = "design.pool_strategy";
        let pool = checked(&p.strategies, &d.pool_strategy, registry, key)?;
        d.pool_strategy = pool.spec().clone();
        strategies.insert(key.into(), pool);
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
    if let DesignConfig::Stream(d) = &mut c.design {
        let key = "design.mission_strategy";
        let missions = checked(&p.strategies, &d.mission_strategy, registry, key)?;
        d.mission_strategy = missions.spec().clone();
        strategies.insert(key.into(), missions);
    }
    let stream = matches!(c.design, DesignConfig::Stream(_));
    let mut arm_learners = Vec::with_capacity(c.arms.len());
    let mut stops = Vec::with_capacity(c.arms.len());
    for (i, arm) in c.arms.iter_mut().enumerate() {
        let key = format!("arms[{i}]");
        let strategy_key = format!("{key}.strategy");
        let prepared = p.strategies.prepare(&arm.strategy, registry, &strategy_key)?;
        let strategy = prepared.build(registry)?;
        arm.strategy = prepared.spec().clone();
        strategies.insert(strategy_key, prepared);
        check_seed_size(arm, &key, strategy.as_ref(), (shared_seed_size, &shared_seed_key))?;
        if stream {
            check_filter(arm, &key, strategy.as_ref())?;
        }
        let own = arm.learner.as_ref().map(|l| checked(&p.learners, l, registry, &format!("{key}.learner")));
        let own = own.transpose()?;
        arm.learner = own.as_ref().map(|l| l.spec().clone());
        arm_learners.push(own);
        if let Some(s) = &arm.seed_set {
            arm.seed_set = Some(resolve_seed(s, &format!("{key}.seed_set"), &mut strategies)?);
        }
        stops.push(prepare_stops(&p.stops, arm, &key, strategy.as_ref(), &config.design, registry)?);
    }
    let resolved = ResolvedConfig { domain: D::NAME.into(), config: c };
    Ok((resolved, PreparedPlugins { world, oracle, evaluation, learner, arm_learners, strategies, stops, tools }))
}

/// An arm's stopping rules, prepared (their tables resolved in `arm`):
/// refused outside the `sequential` design (a `subsets` arm's final set is
/// evaluated by size, an `augment` arm is compared with more pool paths at
/// equal sizes, a `stream` arm answers missions one at a time: an arm
/// stopping early would leave those comparisons without their pairs), and a
/// rule that reads scores needs a strategy that scores given queries.
fn prepare_stops<D: Domain>(
    table: &PluginTable<dyn StopRule<D>>,
    arm: &mut ArmConfig,
    key: &str,
    strategy: &dyn QueryStrategy<D>,
    design: &DesignConfig,
    registry: &Registry,
) -> Result<Vec<Prepared<dyn StopRule<D>>>, ConfigError> {
    if arm.stop.is_empty() {
        return Ok(Vec::new());
    }
    if !matches!(design, DesignConfig::Sequential {}) {
        return Err(ConfigError::InvalidValue {
            key: format!("{key}.stop"),
            value: format!("{} rule(s)", arm.stop.len()),
            allowed: "no stopping rules outside the sequential design (subsets, augment and stream compare arms \
                      at sizes or missions an arm that stops early would not reach); remove the arm's `stop` list"
                .into(),
        });
    }
    let mut out = Vec::with_capacity(arm.stop.len());
    for (j, spec) in arm.stop.iter_mut().enumerate() {
        let k = format!("{key}.stop[{j}]");
        let prepared = checked(table, spec, registry, &k)?;
        if prepared.build(registry)?.probes() > 0 && !strategy.scores_queries() {
            return Err(ConfigError::InvalidValue {
                key: format!("{key}.strategy"),
                value: format!("\"{}\"", strategy.name()),
                allowed: format!(
                    "a strategy that scores given queries (novelty, qbb, plan-divergence): {k} ({}) reads the \
                     strategy's scores of a probe set",
                    prepared.kind()
                ),
            });
        }
        *spec = prepared.spec().clone();
        out.push(prepared);
    }
    Ok(out)
}

/// An arm's training set to start from is at least what its strategy needs
/// (`shared`: the size of the set arms share, and its key).
fn check_seed_size<D: Domain>(
    arm: &ArmConfig,
    key: &str,
    strategy: &dyn QueryStrategy<D>,
    shared: (usize, &str),
) -> Result<(), ConfigError> {
    let need = strategy.min_training_set();
    let (have, seed_key) = match (&arm.seed_set, &arm.seed_from) {
        // a saved or another arm's set: its size is known only when running
        (_, Some(f)) if f.count == 0 => (need, String::new()),
        (_, Some(f)) => (f.count, format!("{key}.seed_from.count")),
        (Some(s), None) => (s.size, format!("{key}.seed_set.size")),
        (None, None) => (shared.0, shared.1.to_string()),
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
    Ok(())
}

/// In the `stream` design: an `ask` rule that reads scores needs a strategy
/// that scores a given mission; `{ threshold = inf }` is recorded as `"never"`
/// (JSON, the manifest's format, has no infinity).
fn check_filter<D: Domain>(arm: &mut ArmConfig, key: &str, strategy: &dyn QueryStrategy<D>) -> Result<(), ConfigError> {
    if let Some(AskRule::Threshold(t)) = arm.ask
        && t == f64::INFINITY
    {
        arm.ask = Some(AskRule::Never);
    }
    if arm.ask.is_some_and(|r| r.needs_scores()) && !strategy.scores_queries() {
        return Err(ConfigError::InvalidValue {
            key: format!("{key}.strategy"),
            value: format!("\"{}\"", strategy.name()),
            allowed: format!(
                "a strategy that scores a given mission (novelty, qbb, plan-divergence): arm \"{}\" asks by \
                 threshold or budget; or ask = \"always\" / \"never\", which need no scores",
                arm.name
            ),
        });
    }
    Ok(())
}

/// `spec` prepared, and built once: the check that it can be.
fn checked<T: ?Sized + 'static>(
    table: &PluginTable<T>,
    spec: &PluginSpec,
    registry: &Registry,
    key: &str,
) -> Result<Prepared<T>, ConfigError> {
    let prepared = table.prepare(spec, registry, key)?;
    prepared.build(registry)?;
    Ok(prepared)
}

/// The plugins of a resolved config, built from its prepared tables.
struct Plugins<'a, D: Domain> {
    registry: &'a Registry,
    cfg: &'a ExperimentConfig,
    prepared: PreparedPlugins<D>,
    /// A sharded run: every worker would ask an external teacher again.
    sharded: bool,
}

impl<D: Domain> Parts<D> for Plugins<'_, D> {
    fn world(&self, world_seed: u64, rep: usize) -> Result<BuiltWorld<D>, Error> {
        let (p, registry) = (&self.prepared, self.registry);
        let world = p.world.build(registry)?;
        let oracle_factory = p.oracle.build(registry)?;
        let eval_factory = p.evaluation.build(registry)?;
        let scene = world.generate(&p.tools, &mut stream(world_seed, "world", 0))?;
        let oracle: Arc<dyn Oracle<D>> = Arc::from(oracle_factory.make(&scene)?);
        if self.sharded && oracle.external() {
            return Err(Error::Config(ConfigError::Usage(format!(
                "the oracle ({}) answers from outside the process (a person, files): every worker of a \
                 sharded run would ask it again; run this config in one process (`alfd run` without --workers)",
                oracle.name()
            ))));
        }
        let at = Asked { repetition: rep, part: Part::Validation, arm: None, round: 0, index: 0 };
        let asking = Asking::new(oracle.as_ref(), at, self.cfg.output.answers || oracle.external());
        let evaluator: Arc<dyn Evaluator<D>> =
            Arc::from(eval_factory.make(&scene, &asking, &mut stream(world_seed, "evaluation", 0))?);
        let validation = asking.into_records();
        Ok(BuiltWorld { scene, oracle, evaluator, validation })
    }
    fn learner(&self, arm: Option<usize>) -> Result<Box<dyn Learner<D>>, Error> {
        let p = &self.prepared;
        let prepared = arm.and_then(|i| p.arm_learners.get(i)).and_then(Option::as_ref).unwrap_or(&p.learner);
        Ok(prepared.build(self.registry)?)
    }
    fn strategy(&self, key: &str) -> Result<Box<dyn QueryStrategy<D>>, Error> {
        let prepared = self.prepared.strategies.get(key).ok_or_else(|| {
            PluginError::failed("experiment", format!("no strategy was prepared at {key} (a bug in the design)"))
        })?;
        Ok(prepared.build(self.registry)?)
    }
    fn stops(&self, arm: usize) -> Result<Vec<Box<dyn StopRule<D>>>, Error> {
        let rules = self.prepared.stops.get(arm).map(Vec::as_slice).unwrap_or_default();
        Ok(rules.iter().map(|p| p.build(self.registry)).collect::<Result<_, _>>()?)
    }
}

pub(crate) fn run_domain<D: Domain>(
    config: &ExperimentConfig,
    registry: &Registry,
    options: &RunOptions,
) -> Result<RunOutcome, Error> {
    let (resolved, prepared) = prepare::<D>(config, registry)?;
    let cfg = &resolved.config;
    let fingerprint = fingerprint(&resolved)?;
    let dir = RunDir::create(
        &options.out,
        &DirOptions { force: options.force, resume: options.resume, fingerprint: &fingerprint },
    )?;
    let parts = Plugins::<D> { registry, cfg, prepared, sharded: false };
    let design = design_of::<D>(&cfg.design);
    let progress = Progress::new(options.progress, design.steps(cfg) * cfg.repetitions as u64, cfg);
    let (log, answer_log) = (QueryLog::default(), AnswerLog::new(cfg));
    let (maps, training_sets) = (Maps { dir: &dir, cfg }, TrainingSets { dir: &dir, cfg });
    let observer = Observers(vec![&progress, &maps, &training_sets, &log, &answer_log]);
    let runner = Runner { cfg, design: design.as_ref(), parts: &parts, store: &dir, observer: &observer };
    let ran = runner.run()?;
    progress.finish();
    finish::<D>(dir, cfg, registry, ran, (log, answer_log), || ())
}

/// Writes the final files of a run whose loop has finished (`ran`), calls
/// `before_commit`, and moves its folder into place.
fn finish<D: Domain>(
    dir: RunDir,
    cfg: &ExperimentConfig,
    registry: &Registry,
    ran: runner::Ran,
    (log, answer_log): (QueryLog, AnswerLog),
    before_commit: impl FnOnce(),
) -> Result<RunOutcome, Error> {
    let mut meta = run_meta::<D>(cfg, cfg.description.clone(), ran.metrics, ran.tables)?;
    meta.counters = Some(report::check::counter_names(&meta, &ran.rows));
    write_manifest::<D>(&dir, cfg, registry, &meta)?;
    dir.write("metrics.csv", &crate::metrics::write_csv(&ran.rows)?)?;
    let (queries, stops) = log.json()?;
    dir.write("queries.json", queries.as_bytes())?;
    if cfg.arms.iter().any(|a| !a.stop.is_empty()) {
        dir.write("stops.csv", &observe::stops_csv(&stops)?)?;
    }
    if let Some(jsonl) = answer_log.jsonl() {
        dir.write(answers::FILE, &jsonl)?;
    }
    let summary = report::write_report(&dir, &meta, &ran.rows, cfg.output.plots)?;
    let resumed = dir.resumed();
    before_commit();
    let out = dir.commit()?;
    Ok(RunOutcome { dir: out, summary, measurements: ran.rows, resumed })
}

/// The report's view of a run of `cfg`.
fn run_meta<D: Domain>(
    cfg: &ExperimentConfig,
    description: String,
    metrics: Vec<MetricInfo>,
    tables: Vec<report::table::ResultTable>,
) -> Result<RunMeta, ConfigError> {
    let compare = Some(compared_metrics(cfg, &metrics)?);
    let design = design_of::<D>(&cfg.design);
    Ok(RunMeta {
        name: cfg.name.clone(),
        description,
        domain: D::NAME.into(),
        arms: cfg.arms.iter().map(|a| a.name.clone()).collect(),
        metrics,
        repetitions: design.reported_repetitions(cfg),
        tables,
        compare,
        design: design.name().into(),
        counters: None,
        effort: cfg.output.effort_spec(),
        stopping: cfg
            .arms
            .iter()
            .filter(|a| !a.stop.is_empty())
            .map(|a| (a.name.clone(), a.stop.iter().map(|s| s.kind().unwrap_or_default().to_string()).collect()))
            .collect(),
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
    let run = InterimRun { config: &config, partial: &partial, fingerprint: &fingerprint, target, options };
    domain_of(&config, registry)?.interim(run, registry)
}

/// What a run's output is a function of: the alfd version and the resolved
/// configuration, less the thread count (the output does not depend on it).
pub fn fingerprint(resolved: &ResolvedConfig) -> Result<String, Error> {
    let mut config = resolved.config.clone();
    config.threads = 0;
    config.slurm = None;
    let json = serde_json::to_string_pretty(&config)
        .map_err(|e| Error::Render { name: "config fingerprint".into(), message: e.to_string() })?;
    Ok(format!("alfd {}\n{json}\n", env!("CARGO_PKG_VERSION")))
}

/// Names of every registered plugin, by role, for the manifest.
#[derive(Debug, Clone, Serialize)]
pub struct PluginList {
    /// `role → kinds`, a domain's roles prefixed with its name (`navigation.planner`).
    pub roles: Vec<(String, Vec<String>)>,
}

impl PluginList {
    /// The list of `registry`.
    pub fn of(registry: &Registry) -> Self {
        let mut roles = Vec::new();
        for d in registry.domains() {
            for r in d.roles() {
                roles.push((
                    format!("{}.{}", d.name(), r.table.role()),
                    r.table.entry_docs().iter().map(|e| e.kind.into()).collect(),
                ));
            }
        }
        roles.push(("density".into(), registry.densities.kinds().into_iter().map(String::from).collect()));
        for t in registry.tables() {
            roles.push((t.key.into(), t.table.entry_docs().iter().map(|e| e.kind.into()).collect()));
        }
        Self { roles }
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
