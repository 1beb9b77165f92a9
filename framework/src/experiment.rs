//! The experiment loop (`sequential` design).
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

use crate::config::{ArmConfig, ExperimentConfig, PluginSpec, SeedSetConfig};
use crate::domain::{Answer, Dataset, Domain, Effort};
use crate::error::{ConfigError, Error, PluginError};
use crate::evaluator::Evaluator;
use crate::figure::Figure;
use crate::learner::Learner;
use crate::metrics::{Measurement, MetricInfo};
use crate::nav::Navigation;
use crate::oracle::Oracle;
use crate::output::RunDir;
use crate::query::{QueryContext, QueryStrategy};
use crate::registry::Registry;
use crate::report::{self, RunMeta};
use crate::rng::{derive_seed, stream};
use crate::skill::Skill;
use crate::world::Scene;
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::Mutex;

/// How to run (from the command line, not the config).
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The run folder to create.
    pub out: PathBuf,
    /// Replace an existing run folder.
    pub force: bool,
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
    let shared_seed_size = c.seed_set.size;
    for (i, arm) in c.arms.iter_mut().enumerate() {
        let key = format!("arms[{i}]");
        arm.strategy = p.strategies.resolve(&arm.strategy, &format!("{key}.strategy"))?;
        let strategy = p.strategies.build(&arm.strategy, registry, &format!("{key}.strategy"))?;
        let need = strategy.min_training_set();
        let (have, seed_key) = match &arm.seed_set {
            Some(s) => (s.size, format!("{key}.seed_set.size")),
            None => (shared_seed_size, "seed_set.size".to_string()),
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
    oracle: Box<dyn Oracle<D>>,
    evaluator: Box<dyn Evaluator<D>>,
    registry: &'a Registry,
    config: &'a ExperimentConfig,
    dir: &'a RunDir,
    figures: bool,
}

/// A training set and what it cost.
struct Answered<D: Domain> {
    data: D::Dataset,
    effort: Effort,
    queries: usize,
}

impl<D: Domain> Clone for Answered<D> {
    fn clone(&self) -> Self {
        Self { data: self.data.clone(), effort: self.effort.clone(), queries: self.queries }
    }
}

fn run_domain<D: Domain>(
    config: &ExperimentConfig,
    registry: &Registry,
    options: &RunOptions,
) -> Result<RunOutcome, Error> {
    let resolved = resolve::<D>(config, registry)?;
    let cfg = &resolved.config;
    let dir = RunDir::create(&options.out, options.force)?;
    let p = D::plugins(registry);
    let tools = D::tools(cfg, registry)?;
    let world = p.worlds.build(&cfg.world, registry, "world")?;
    let oracle_factory = p.oracles.build(cfg.oracle.as_ref().unwrap_or(&PluginSpec::default()), registry, "oracle")?;
    let eval_factory =
        p.evaluators.build(cfg.evaluation.as_ref().unwrap_or(&PluginSpec::default()), registry, "evaluation")?;

    let steps: u64 = cfg.arms.iter().map(|a| a.rounds as u64 + 1).sum::<u64>() * cfg.repetitions as u64;
    let bar = progress_bar(options.progress, steps, &cfg.name);
    let mut rows: Vec<Measurement> = Vec::new();
    let mut query_log: Vec<QueryRecord> = Vec::new();
    let mut metric_infos: Vec<MetricInfo> = Vec::new();

    for rep in 0..cfg.repetitions {
        let seed = derive_seed(cfg.seed, "repetition", rep as u64);
        bar.set_message(format!("repetition {}/{}: world", rep + 1, cfg.repetitions));
        let scene = world.generate(&tools, &mut stream(seed, "world", 0))?;
        let oracle = oracle_factory.make(&scene)?;
        let evaluator = eval_factory.make(&scene, oracle.as_ref(), &mut stream(seed, "evaluation", 0))?;
        if metric_infos.is_empty() {
            metric_infos = evaluator.metrics();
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
            figures: rep < cfg.output.map_repetitions,
        };
        if env.figures {
            for f in env.evaluator.scene_figures() {
                write_figure(&dir, &format!("maps/rep{rep}"), &f)?;
            }
        }
        bar.set_message(format!("repetition {}/{}: seed set", rep + 1, cfg.repetitions));
        let shared_seed = answer_seed_set(&env, &cfg.seed_set, "seed-set")?;
        bar.set_message(format!("repetition {}/{}: arms", rep + 1, cfg.repetitions));
        let results: Vec<Result<ArmResult, Error>> = cfg
            .arms
            .par_iter()
            .map(|arm| {
                let seed_set = match &arm.seed_set {
                    Some(s) => answer_seed_set(&env, s, &format!("arm/{}/seed-set", arm.name))?,
                    None => shared_seed.clone(),
                };
                run_arm(&env, arm, seed_set, &bar)
            })
            .collect();
        for r in results {
            let r = r?;
            rows.extend(r.rows);
            query_log.extend(r.queries);
        }
    }
    bar.finish_and_clear();

    let meta = RunMeta {
        name: cfg.name.clone(),
        description: cfg.description.clone(),
        domain: D::NAME.into(),
        arms: cfg.arms.iter().map(|a| a.name.clone()).collect(),
        metrics: metric_infos,
        repetitions: cfg.repetitions,
    };
    let manifest = Manifest {
        alfd_version: env!("CARGO_PKG_VERSION").into(),
        domain: D::NAME.into(),
        seed: cfg.seed,
        config: &resolved.config,
        plugins: PluginList::of(registry),
        report: &meta,
    };
    let manifest_json = serde_json::to_string_pretty(&manifest)
        .map_err(|e| Error::Render { name: "manifest.json".into(), message: e.to_string() })?;
    dir.write("manifest.json", manifest_json.as_bytes())?;
    dir.write("metrics.csv", &crate::metrics::write_csv(&rows)?)?;
    let queries_json = serde_json::to_string(&query_log)
        .map_err(|e| Error::Render { name: "queries.json".into(), message: e.to_string() })?;
    dir.write("queries.json", queries_json.as_bytes())?;
    let summary = report::write_report(&dir, &meta, &rows, cfg.output.plots)?;
    let out = dir.commit()?;
    Ok(RunOutcome { dir: out, summary, measurements: rows })
}

fn progress_bar(show: bool, steps: u64, name: &str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(steps);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} rounds  {msg}")
    {
        bar.set_style(style);
    }
    bar.set_prefix(name.to_string());
    bar
}

/// Asks the seed-set queries under the learner's prior model.
fn answer_seed_set<D: Domain>(env: &RepEnv<'_, D>, s: &SeedSetConfig, stream_name: &str) -> Result<Answered<D>, Error> {
    let mut out = Answered { data: D::Dataset::default(), effort: Effort::default(), queries: 0 };
    if s.size == 0 {
        return Ok(out);
    }
    let p = D::plugins(env.registry);
    let learner = build_learner(env, None)?;
    let mut strategy = p.strategies.build(&s.strategy, env.registry, "seed_set.strategy")?;
    let model = learner.fit(&env.scene.view, &out.data, &mut stream(env.seed, &format!("{stream_name}/fit"), 0))?;
    let ctx =
        QueryContext { view: &*env.scene.view, data: &out.data, model: &model, learner: learner.as_ref(), round: 0 };
    let queries = strategy.select(&ctx, s.size, &mut stream(env.seed, &format!("{stream_name}/select"), 0))?;
    let mut rng = stream(env.seed, &format!("{stream_name}/oracle"), 0);
    let mut answered = Vec::with_capacity(queries.len());
    for q in queries {
        let a = env.oracle.answer(&q, &mut rng)?;
        out.effort.add(&a.effort());
        out.queries += 1;
        answered.push((q, a));
    }
    for (q, a) in answered {
        out.data.push(q, a);
    }
    Ok(out)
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
#[derive(Debug, Clone, Serialize)]
struct QueryRecord {
    arm: String,
    repetition: usize,
    round: usize,
    query: serde_json::Value,
}

struct ArmResult {
    rows: Vec<Measurement>,
    queries: Vec<QueryRecord>,
}

fn run_arm<D: Domain>(
    env: &RepEnv<'_, D>,
    arm: &ArmConfig,
    seed_set: Answered<D>,
    bar: &indicatif::ProgressBar,
) -> Result<ArmResult, Error> {
    let index = env.config.arms.iter().position(|a| a.name == arm.name).unwrap_or(0);
    let p = D::plugins(env.registry);
    let learner = build_learner(env, Some((index, arm)))?;
    let mut strategy: Box<dyn QueryStrategy<D>> =
        p.strategies.build(&arm.strategy, env.registry, &format!("arms[{index}].strategy"))?;
    let name = &arm.name;
    let Answered { mut data, mut effort, queries: mut asked } = seed_set;
    let mut rows = Vec::new();
    let mut log = Vec::new();
    let view: &D::View = &env.scene.view;
    let limit = if arm.max_queries == 0 { usize::MAX } else { arm.max_queries };
    let figure_dir = format!("maps/rep{}/{}", env.rep, name);
    let figures = Mutex::new(Vec::<(String, Figure)>::new());

    for round in 0..=arm.rounds {
        let model = learner.fit(view, &data, &mut stream(env.seed, &format!("arm/{name}/fit"), round as u64))?;
        let values = env.evaluator.evaluate(&model, &data)?;
        let examples = data.len();
        let mut push = |metric: &str, value: f64| {
            rows.push(Measurement {
                arm: name.clone(),
                repetition: env.rep,
                round,
                examples,
                metric: metric.into(),
                value,
            });
        };
        for v in &values {
            push(&v.name, v.value);
        }
        for &(k, v) in &effort.0 {
            push(k, v);
        }
        push("queries", asked as f64);
        let draw = env.figures && env.config.output.maps.includes(round, arm.rounds);
        if draw {
            let mut f = figures.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            for fig in env.evaluator.model_figures(&model, &data) {
                f.push((format!("round{round}_{}", fig.name()), fig));
            }
        }
        bar.inc(1);
        if round == arm.rounds || asked >= limit {
            break;
        }
        let ctx = QueryContext { view, data: &data, model: &model, learner: learner.as_ref(), round: round + 1 };
        let budget = arm.batch.min(limit - asked);
        let queries =
            strategy.select(&ctx, budget, &mut stream(env.seed, &format!("arm/{name}/select"), round as u64))?;
        if draw {
            let mut f = figures.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            for fig in strategy.figures() {
                f.push((format!("round{round}_{}", fig.name()), fig));
            }
        }
        if queries.is_empty() {
            bar.inc((arm.rounds - round) as u64);
            break;
        }
        let mut rng = stream(env.seed, &format!("arm/{name}/oracle"), round as u64);
        let mut answered = Vec::new();
        for q in queries {
            if asked >= limit {
                break;
            }
            let mut next = Some(q);
            while let Some(q) = next.take() {
                if asked >= limit {
                    break;
                }
                let a = env.oracle.answer(&q, &mut rng)?;
                effort.add(&a.effort());
                asked += 1;
                log.push(QueryRecord {
                    arm: name.clone(),
                    repetition: env.rep,
                    round: round + 1,
                    query: serde_json::to_value(&q).unwrap_or(serde_json::Value::Null),
                });
                next = strategy.follow_up(&ctx, &q, &a);
                answered.push((q, a));
            }
        }
        for (q, a) in answered {
            data.push(q, a);
        }
    }
    for (stem, fig) in figures.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner) {
        write_figure(env.dir, &figure_dir, &fig.renamed(stem))?;
    }
    Ok(ArmResult { rows, queries: log })
}

fn write_figure(dir: &RunDir, sub: &str, fig: &Figure) -> Result<(), Error> {
    for (ext, bytes) in crate::report::render::render(fig)? {
        dir.write(&format!("{sub}/{}.{ext}", fig.name()), &bytes)?;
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
