//! The experiment config: one TOML file describes a whole experiment.
//!
//! ```toml
//! name = "quickstart"
//! seed = 7
//! repetitions = 3
//! [world]                 # a plugin table: `kind` plus that plugin's params
//! kind = "synthetic-terrain"
//! size = 512
//! [seed_set]
//! size = 2
//! [[arms]]
//! name = "random"
//! rounds = 4
//! batch = 3
//! [arms.strategy]
//! kind = "random"
//! ```
//!
//! Unknown keys are rejected everywhere; plugin tables are checked by the
//! registry (see [`crate::registry`]). `--set key=value` overrides any key
//! before parsing (`world.size=128`, `arms[0].rounds=2`).

use crate::error::ConfigError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// A plugin table: `kind` plus the plugin's own params.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(transparent)]
pub struct PluginSpec(toml::Table);

impl PluginSpec {
    /// A table holding only `kind`.
    pub fn of_kind(kind: &str) -> Self {
        let mut t = toml::Table::new();
        t.insert("kind".into(), toml::Value::String(kind.into()));
        Self(t)
    }
    /// A spec from a table.
    pub fn from_table(t: toml::Table) -> Self {
        Self(t)
    }
    /// The table.
    pub fn table(&self) -> &toml::Table {
        &self.0
    }
    /// The `kind`, if it is a string.
    pub fn kind(&self) -> Option<&str> {
        self.0.get("kind").and_then(|v| v.as_str())
    }
}

/// Which rounds get map figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MapRounds {
    /// `"none"`, `"final"` (the round each arm ends at: its last round, or
    /// earlier when its query budget runs out or its strategy stops) or `"all"`.
    Named(String),
    /// Explicit round numbers (0 = after the seed set).
    List(Vec<usize>),
}

impl MapRounds {
    /// True when round `round` of an arm with `rounds` rounds gets maps.
    pub fn includes(&self, round: usize, rounds: usize) -> bool {
        match self {
            MapRounds::Named(s) if s == "all" => true,
            MapRounds::Named(s) if s == "final" => round == rounds,
            MapRounds::Named(_) => false,
            MapRounds::List(v) => v.contains(&round),
        }
    }

    /// True for `"none"`: no maps at all, the world's scene maps included.
    pub fn is_none(&self) -> bool {
        matches!(self, MapRounds::Named(s) if s == "none")
    }
}

/// Which metrics get paired comparisons (tests between arms) in `summary.md`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum CompareMetrics {
    /// `"primary"` (the evaluator's first metric), `"all"` or `"none"`.
    Named(String),
    /// Metric names, in the order their sections appear.
    List(Vec<String>),
}

impl Default for CompareMetrics {
    fn default() -> Self {
        CompareMetrics::Named("primary".into())
    }
}

impl CompareMetrics {
    /// The words accepted besides metric names.
    pub const WORDS: [&'static str; 3] = ["primary", "all", "none"];

    /// What `alfd report --compare` and the config accept, for messages.
    pub const ALLOWED: &'static str = "\"primary\", \"all\", \"none\" or a list of the evaluator's metric names";

    /// Parses the command-line form: `primary`, `all`, `none`, or names
    /// separated by commas.
    pub fn parse(text: &str) -> Self {
        match text.trim() {
            t if Self::WORDS.contains(&t) => CompareMetrics::Named(t.into()),
            t => CompareMetrics::List(t.split(',').map(|n| n.trim().to_string()).filter(|n| !n.is_empty()).collect()),
        }
    }

    /// The metric names this selects among `metrics` (the evaluator's, primary
    /// first); `Err` says which name is unknown (or which word is not
    /// allowed) and lists the metrics there are.
    pub fn resolve(&self, metrics: &[String]) -> Result<Vec<String>, String> {
        let known = || {
            if metrics.is_empty() { "none".to_string() } else { metrics.join(", ") }
        };
        match self {
            CompareMetrics::Named(s) if s == "primary" => Ok(metrics.iter().take(1).cloned().collect()),
            CompareMetrics::Named(s) if s == "all" => Ok(metrics.to_vec()),
            CompareMetrics::Named(s) if s == "none" => Ok(Vec::new()),
            CompareMetrics::Named(s) => Err(format!("must be {}, got \"{s}\"", Self::ALLOWED)),
            CompareMetrics::List(names) => {
                let mut out: Vec<String> = Vec::new();
                for n in names {
                    if !metrics.contains(n) {
                        return Err(format!("unknown metric \"{n}\"; the evaluator's metrics are: {}", known()));
                    }
                    if !out.contains(n) {
                        out.push(n.clone());
                    }
                }
                Ok(out)
            }
        }
    }

    fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// What is written besides `metrics.csv`, `summary.md` and the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputConfig {
    /// Rounds whose maps (learned cost, strategy maps) are drawn: `"none"`,
    /// `"final"`, `"all"`, or a list of rounds.
    pub maps: MapRounds,
    /// How many repetitions (from the first) get maps.
    pub map_repetitions: usize,
    /// Draw learning curves.
    pub plots: bool,
    /// Metrics whose paired comparisons between arms `summary.md` shows:
    /// `"primary"` (default), `"all"`, `"none"`, or a list of metric names.
    /// Left out of the recorded config while it is the default, so runs
    /// started before this key existed still resume.
    #[serde(skip_serializing_if = "CompareMetrics::is_default")]
    pub compare: CompareMetrics,
    /// Also save every scalar map (learned cost, true cost, novelty,
    /// uncertainty, cost bounds) beside its PNG, for analysis outside alfd:
    /// `true` or `"npy"` as a float64 `.npy` array, `"geotiff"` as a float64
    /// GeoTIFF with the input's georeferencing (nodata cells NaN), `"both"`.
    /// Left out of the recorded config while false, so runs started before
    /// this key existed still resume.
    #[serde(skip_serializing_if = "Rasters::is_off")]
    pub rasters: Rasters,
    /// Also write `answers.jsonl` (every answer, replayable with the
    /// `replay` oracle) for a simulated oracle; an external one (a person,
    /// a file exchange) always records. Left out of the recorded config
    /// while false, so runs started before this key existed still resume.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub answers: bool,
    /// The x axes of the learning curves and paired tests: `"examples"`
    /// (training-set size, the default, always shown) and any of the
    /// teacher-effort axes `"queries"`, `"demo_cells"`, `"demo_m"`,
    /// `"demo_s"`, `"teacher_s"`, alone or as a list; each effort axis adds
    /// a section comparing the arms at equal effort (curves interpolated
    /// onto a common grid, see [`crate::report::effort`]) and a plot
    /// `learning_curve_<axis>`. Left out of the recorded config while it is
    /// the default, so runs started before this key existed still resume.
    #[serde(skip_serializing_if = "XAxes::is_default")]
    pub x_axis: XAxes,
    /// Grid points of each effort axis (evenly spaced, at least 2). Left out
    /// of the recorded config while it is the default.
    #[serde(skip_serializing_if = "is_default_x_points")]
    pub x_points: usize,
}

/// The default of `output.x_points`.
const DEFAULT_X_POINTS: usize = 8;

fn is_default_x_points(n: &usize) -> bool {
    *n == DEFAULT_X_POINTS
}

/// `output.x_axis`: one axis word or a list of them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum XAxes {
    /// One word.
    One(String),
    /// Several words, in the order their sections appear.
    List(Vec<String>),
}

impl Default for XAxes {
    fn default() -> Self {
        XAxes::One("examples".into())
    }
}

impl XAxes {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The words, in order.
    pub fn words(&self) -> Vec<&str> {
        match self {
            XAxes::One(w) => vec![w.as_str()],
            XAxes::List(v) => v.iter().map(String::as_str).collect(),
        }
    }

    /// The effort axes among the words (every word but `examples`), each once.
    pub fn effort_axes(&self) -> Vec<crate::report::effort::EffortAxis> {
        let mut out = Vec::new();
        for a in self.words().into_iter().filter_map(crate::report::effort::EffortAxis::parse) {
            if !out.contains(&a) {
                out.push(a);
            }
        }
        out
    }

    /// The first word that names no axis.
    fn unknown(&self) -> Option<&str> {
        self.words().into_iter().find(|w| *w != "examples" && crate::report::effort::EffortAxis::parse(w).is_none())
    }
}

impl OutputConfig {
    /// What the report needs of `x_axis` and `x_points` (`None` without effort axes).
    pub fn effort_spec(&self) -> Option<crate::report::effort::EffortSpec> {
        let axes = self.x_axis.effort_axes();
        (!axes.is_empty()).then(|| crate::report::effort::EffortSpec {
            axes: axes.iter().map(|a| a.word().to_string()).collect(),
            points: self.x_points,
        })
    }

    /// The counters the loop records only when an axis asks for them
    /// (navigation's `demo_m`).
    pub fn wants_counter(&self, name: &str) -> bool {
        self.x_axis.effort_axes().iter().any(|a| a.counters().contains(&name))
    }
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self {
            maps: MapRounds::Named("final".into()),
            map_repetitions: 1,
            plots: true,
            compare: CompareMetrics::default(),
            rasters: Rasters::Flag(false),
            answers: false,
            x_axis: XAxes::default(),
            x_points: DEFAULT_X_POINTS,
        }
    }
}

/// `output.rasters`: which files scalar maps are saved as besides their PNG.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Rasters {
    /// `false`: none; `true`: `.npy`.
    Flag(bool),
    /// `"npy"`, `"geotiff"` or `"both"`.
    Format(String),
}

impl Rasters {
    /// The words a string value may be.
    pub const WORDS: [&'static str; 3] = ["npy", "geotiff", "both"];
    /// True when no raster files are written.
    pub fn is_off(&self) -> bool {
        matches!(self, Rasters::Flag(false))
    }
    /// True when `.npy` files are written.
    pub fn npy(&self) -> bool {
        matches!(self, Rasters::Flag(true)) || matches!(self, Rasters::Format(f) if f == "npy" || f == "both")
    }
    /// True when GeoTIFF files are written.
    pub fn geotiff(&self) -> bool {
        matches!(self, Rasters::Format(f) if f == "geotiff" || f == "both")
    }
}

/// The initial training set each arm starts from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SeedSetConfig {
    /// Number of queries answered before round 1 (0: start empty).
    pub size: usize,
    /// The strategy choosing them (chosen under the learner's prior model).
    pub strategy: PluginSpec,
}

impl Default for SeedSetConfig {
    fn default() -> Self {
        Self { size: 0, strategy: PluginSpec::of_kind("random") }
    }
}

/// One compared arm: a strategy, its budget, optionally its own learner or seed set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArmConfig {
    /// Name in tables and plots; letters, digits, `-` and `_`.
    pub name: String,
    /// The query strategy.
    pub strategy: PluginSpec,
    /// Active-learning rounds after the seed set.
    pub rounds: usize,
    /// Queries per round.
    pub batch: usize,
    /// Stop asking once this many queries (follow-ups included) were asked; 0 = no limit.
    pub max_queries: usize,
    /// A learner for this arm only (default: the experiment's).
    pub learner: Option<PluginSpec>,
    /// A seed set for this arm only (default: the experiment's, shared by all arms).
    pub seed_set: Option<SeedSetConfig>,
    /// Start from another arm's or a saved training set instead of a seed set.
    pub seed_from: Option<SeedFrom>,
    /// When to ask the teacher about a mission (the `stream` design only, where it is required).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ask: Option<AskRule>,
    /// Stopping rules ([`crate::stop`]), checked in order after every
    /// round's fit; the first that fires ends the arm. Empty: the arm runs
    /// its `rounds` (and `max_queries`). The `sequential` design only.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub stop: Vec<PluginSpec>,
    /// What an asked mission's question is (the `stream` design only):
    /// `"demonstration"` (the default) or `"permission"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub answer: Option<MissionAnswer>,
}

/// `arms[i].answer` in the `stream` design: what the teacher is asked for
/// when a mission is asked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MissionAnswer {
    /// A demonstration of the mission, learned at once.
    #[default]
    Demonstration,
    /// Permission to execute the robot's own plan ([`crate::oracle::Oracle::permit`]);
    /// refused, the teacher demonstrates the mission instead.
    Permission,
}

/// `arms[i].ask` in the `stream` design: when a mission goes to the teacher.
/// The score is the arm's strategy's score of the mission
/// ([`crate::query::QueryStrategy::score_queries`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum AskRule {
    /// `"always"`: every mission (the strategy need not score).
    Always,
    /// `"never"`: no mission; the robot executes every plan.
    Never,
    /// `{ threshold = t }`: when the mission's score is at least `t` (≥ 0;
    /// `t = 0` asks every mission, `t = inf` none).
    Threshold(f64),
    /// `{ budget = q }`: at most a share `q` in [0, 1] of the missions, online:
    /// mission `i` (0-based) is asked when fewer than ⌈q·(i+1)⌉ were asked
    /// before it and its score is at least the ⌈(1−q)·(i+1)⌉-th smallest of
    /// the `i+1` scores seen so far (the running (1−q)-quantile).
    Budget(f64),
}

impl AskRule {
    /// True when the rule reads the strategy's scores.
    pub fn needs_scores(&self) -> bool {
        matches!(self, AskRule::Threshold(_) | AskRule::Budget(_))
    }
}

impl Default for ArmConfig {
    fn default() -> Self {
        Self {
            name: String::new(),
            strategy: PluginSpec::of_kind("random"),
            rounds: 3,
            batch: 5,
            max_queries: 0,
            learner: None,
            seed_set: None,
            seed_from: None,
            ask: None,
            stop: Vec::new(),
            answer: None,
        }
    }
}

/// The experimental design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum DesignConfig {
    /// Active-learning rounds from a seed set, per arm and repetition.
    Sequential {},
    /// Each arm's training set (from its rounds, a saved file or another arm)
    /// is evaluated on random subsets of each size (Silver et al. Fig. 1b, 6b/c).
    Subsets(SubsetsDesign),
    /// From random base subsets of a fixed pool of expert paths, active rounds
    /// per strategy versus more paths from the pool (Silver et al. Fig. 7).
    Augment(AugmentDesign),
    /// Missions one at a time: plan each under the current model, ask the
    /// teacher only when the arm's `ask` rule says so, else execute the plan
    /// and measure its true-cost regret (online query filtering).
    Stream(StreamDesign),
}

impl Default for DesignConfig {
    fn default() -> Self {
        DesignConfig::Sequential {}
    }
}

/// Parameters of the `subsets` design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SubsetsDesign {
    /// Subset sizes, increasing (sizes above an arm's set size are skipped for it).
    pub sizes: Vec<usize>,
    /// Random subsets drawn per size (R); the draws are shared by all arms.
    pub subsets: usize,
    /// How draw `r` of each size is made: `"independent"` (a fresh random
    /// subset per size) or `"nested"` (one random permutation per draw, size
    /// n being its first n examples, as Silver et al.'s curves).
    pub draws: SubsetDraws,
    /// With `draws = "nested"`: draw `r` of each size starts the learner from
    /// draw `r`'s model of the size before (`Learner::fit_from`); the sizes
    /// of one draw are then one checkpoint unit.
    pub warm_start: bool,
}

impl Default for SubsetsDesign {
    fn default() -> Self {
        Self {
            sizes: (1..=12).map(|k| 5 * k).collect(),
            subsets: 20,
            draws: SubsetDraws::Independent,
            warm_start: false,
        }
    }
}

/// How the `subsets` design draws its subsets (`design.draws`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SubsetDraws {
    /// An independent random subset for every size and draw.
    Independent,
    /// Draw `r` is one random permutation; size n is its first n examples,
    /// so each draw's subsets are nested prefixes.
    Nested,
}

/// Parameters of the `augment` design. The world (and validation set) is the
/// same for every repetition; repetition `r` starts from base subset `r`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AugmentDesign {
    /// Size of the pool of expert queries, chosen once per world.
    pub pool_size: usize,
    /// The strategy choosing the pool (under the learner's prior).
    pub pool_strategy: PluginSpec,
    /// Size of each repetition's random base subset of the pool.
    pub base_size: usize,
}

impl Default for AugmentDesign {
    fn default() -> Self {
        Self { pool_size: 60, pool_strategy: PluginSpec::of_kind("expert-choice"), base_size: 30 }
    }
}

/// Parameters of the `stream` design. Each repetition draws `missions`
/// missions (one at a time, from the stream `stream/missions`, shared by
/// every arm); each arm plans every mission under its current model, asks
/// the teacher when its `ask` rule passes (and learns from the answer at
/// once), else executes its plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StreamDesign {
    /// Missions per repetition, at least 1.
    pub missions: usize,
    /// The strategy drawing each mission (one query per mission, under the
    /// learner's prior; navigation: `random` start/goal pairs).
    pub mission_strategy: PluginSpec,
    /// An executed mission is unsafe when its path crosses a cell whose true
    /// cost is above this quantile of the world's true cell costs, in (0, 1).
    pub unsafe_quantile: f64,
    /// Measure the model on the validation set every this many missions
    /// (and always before the first and after the last); 0 = only those two.
    pub evaluate_every: usize,
}

impl Default for StreamDesign {
    fn default() -> Self {
        Self { missions: 40, mission_strategy: PluginSpec::of_kind("random"), unsafe_quantile: 0.95, evaluate_every: 0 }
    }
}

/// Where an arm's initial training set comes from instead of a seed set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct SeedFrom {
    /// Another arm of this experiment: its training set (same repetition).
    pub arm: Option<String>,
    /// A saved training set (`training_sets/<arm>/rep<r>.json` of a run);
    /// `{rep}` in the path is replaced by the repetition number.
    pub file: Option<String>,
    /// Use the first `count` examples (0 = all).
    pub count: usize,
}

/// A whole experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ExperimentConfig {
    /// Experiment name (default: the config file's stem); names the run folder.
    pub name: String,
    /// Free text for the summary.
    pub description: String,
    /// Master seed: every random draw derives from it.
    pub seed: u64,
    /// Independent repetitions (new world, seed set and validation set each).
    pub repetitions: usize,
    /// Worker threads (0 = one per core). Results do not depend on it.
    pub threads: usize,
    /// The design.
    pub design: DesignConfig,
    /// The world.
    pub world: PluginSpec,
    /// The teacher (default: the domain's simulated teacher).
    pub oracle: Option<PluginSpec>,
    /// The learner (default: the domain's).
    pub learner: Option<PluginSpec>,
    /// The metric set (default: the domain's).
    pub evaluation: Option<PluginSpec>,
    /// The shared seed set.
    pub seed_set: SeedSetConfig,
    /// The compared arms.
    pub arms: Vec<ArmConfig>,
    /// Figures and maps.
    pub output: OutputConfig,
    /// Named sets of overrides (`[scales.small]` with `"world.size" = 128`,
    /// `"arms[0].rounds" = 2`, … in `--set` key syntax), e.g. a CI-sized and
    /// a paper-sized version of one experiment in one file.
    pub scales: BTreeMap<String, toml::Table>,
    /// The scale applied (a key of `scales`; "" = none). `--scale NAME` on the
    /// command line sets it; explicit `--set` overrides still win.
    pub scale: String,
    /// Resources of a sharded run on Slurm (`alfd slurm`; see
    /// [`crate::slurm::SlurmConfig`]). Left out of the recorded config
    /// while absent, and never part of what the output is a function of.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slurm: Option<crate::slurm::SlurmConfig>,
    /// The domain's shared-tool tables, by top-level key (navigation's
    /// `[planner]`): every other top-level table. Which keys a domain
    /// accepts is checked when the config is resolved against the registry
    /// (see `DomainPlugins::with_tool`).
    #[serde(flatten, deserialize_with = "tool_tables")]
    pub tools: BTreeMap<String, PluginSpec>,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        Self {
            name: String::new(),
            description: String::new(),
            seed: 0,
            repetitions: 1,
            threads: 0,
            design: DesignConfig::default(),
            world: PluginSpec::of_kind("synthetic-terrain"),
            oracle: None,
            learner: None,
            evaluation: None,
            seed_set: SeedSetConfig::default(),
            arms: Vec::new(),
            output: OutputConfig::default(),
            scales: BTreeMap::new(),
            scale: String::new(),
            slurm: None,
            tools: BTreeMap::new(),
        }
    }
}

impl ExperimentConfig {
    /// Reads `path`, applies `--set` overrides, parses and checks the
    /// top-level fields (plugin tables are checked when resolved).
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        let text = read_config_text(path)?;
        let mut cfg = Self::parse(&text, &file, overrides)?;
        if cfg.name.is_empty() {
            let stem = path.file_stem().map_or_else(|| "experiment".into(), |s| s.to_string_lossy().into_owned());
            if !is_folder_name(&stem) {
                return Err(ConfigError::InvalidValue {
                    key: "name".into(),
                    value: format!("nothing (the file name {file} gives \"{stem}\")"),
                    allowed: format!("given when the file name is not a folder name: {NAME_ALLOWED}"),
                });
            }
            cfg.name = stem;
        }
        Ok(cfg)
    }

    /// Parses TOML text (`file` names it in messages) with overrides: the
    /// `--set` assignments, then the chosen `scale`'s entries, then the
    /// assignments again (so that they win over the scale).
    pub fn parse(text: &str, file: &str, overrides: &[String]) -> Result<Self, ConfigError> {
        let syntax = |message: String| ConfigError::Syntax { file: file.into(), message };
        let table: toml::Table = toml::from_str(text).map_err(|e| syntax(e.to_string()))?;
        if overrides.is_empty() && !has_scale(&table) {
            // Parsing the text itself keeps line and column in messages.
            let cfg: Self = toml::from_str(text).map_err(|e| syntax(e.to_string()))?;
            cfg.check()?;
            return Ok(cfg);
        }
        Self::from_table(table, file, overrides)
    }

    /// Builds a config from an already parsed TOML table, with overrides
    /// applied as in [`ExperimentConfig::parse`] (`file` names it in messages).
    pub fn from_table(mut table: toml::Table, file: &str, overrides: &[String]) -> Result<Self, ConfigError> {
        let syntax = |message: String| ConfigError::Syntax { file: file.into(), message };
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        if has_scale(&table) {
            apply_scale(&mut table)?;
            for o in overrides {
                apply_override(&mut table, o)?;
            }
        }
        let cfg: Self = table
            .try_into()
            .map_err(|e: toml::de::Error| syntax(format!("after overrides: {}", e.message().trim())))?;
        cfg.check()?;
        Ok(cfg)
    }

    /// Checks the top-level values.
    pub fn check(&self) -> Result<(), ConfigError> {
        let invalid = |key: String, value: String, allowed: &str| ConfigError::InvalidValue {
            key,
            value,
            allowed: allowed.into(),
        };
        if !self.name.is_empty() && !is_folder_name(&self.name) {
            return Err(invalid("name".into(), format!("\"{}\"", self.name), NAME_ALLOWED));
        }
        if self.repetitions == 0 {
            return Err(invalid("repetitions".into(), "0".into(), "at least 1"));
        }
        if self.arms.is_empty() {
            return Err(invalid("arms".into(), "[]".into(), "at least one [[arms]] table"));
        }
        let mut seen = std::collections::BTreeSet::new();
        for (i, a) in self.arms.iter().enumerate() {
            if !is_folder_name(&a.name) {
                return Err(invalid(
                    format!("arms[{i}].name"),
                    format!("\"{}\"", a.name),
                    "a non-empty name of letters, digits, '-' and '_'",
                ));
            }
            if !seen.insert(a.name.as_str()) {
                return Err(invalid(format!("arms[{i}].name"), format!("\"{}\"", a.name), "a name no other arm has"));
            }
            if a.rounds > 0 && a.batch == 0 {
                return Err(invalid(format!("arms[{i}].batch"), "0".into(), "at least 1 when rounds > 0"));
            }
        }
        for (i, a) in self.arms.iter().enumerate() {
            if let Some(f) = &a.seed_from {
                let key = format!("arms[{i}].seed_from");
                match (&f.arm, &f.file) {
                    (Some(_), Some(_)) | (None, None) => {
                        return Err(invalid(key, "{..}".into(), "a table with exactly one of `arm` or `file`"));
                    }
                    (Some(other), None) => {
                        let Some(j) = self.arms.iter().position(|b| &b.name == other) else {
                            return Err(invalid(
                                format!("{key}.arm"),
                                format!("\"{other}\""),
                                "the name of another arm",
                            ));
                        };
                        if j == i {
                            return Err(invalid(
                                format!("{key}.arm"),
                                format!("\"{other}\""),
                                "another arm than itself",
                            ));
                        }
                    }
                    (None, Some(_)) => {}
                }
                if a.seed_set.is_some() {
                    return Err(invalid(
                        format!("arms[{i}].seed_set"),
                        "{..}".into(),
                        "absent when seed_from is given",
                    ));
                }
            }
        }
        // seed_from chains must not loop
        for (i, a) in self.arms.iter().enumerate() {
            let mut cur = a;
            for _ in 0..=self.arms.len() {
                match cur.seed_from.as_ref().and_then(|f| f.arm.as_ref()) {
                    Some(n) => cur = self.arms.iter().find(|b| &b.name == n).unwrap_or(cur),
                    None => break,
                }
                if std::ptr::eq(cur, a) {
                    return Err(invalid(
                        format!("arms[{i}].seed_from.arm"),
                        format!("\"{}\"", a.name),
                        "a chain of arms without a cycle",
                    ));
                }
            }
        }
        match &self.design {
            DesignConfig::Subsets(d) => {
                if d.sizes.is_empty() || d.sizes.contains(&0) || d.sizes.windows(2).any(|w| w[0] >= w[1]) {
                    return Err(invalid(
                        "design.sizes".into(),
                        format!("{:?}", d.sizes),
                        "a non-empty increasing list of sizes >= 1",
                    ));
                }
                if d.subsets == 0 {
                    return Err(invalid("design.subsets".into(), "0".into(), "at least 1"));
                }
                if d.warm_start && d.draws != SubsetDraws::Nested {
                    return Err(invalid(
                        "design.warm_start".into(),
                        "true".into(),
                        "false unless design.draws = \"nested\" (a warm start needs the smaller size's subset inside the larger one)",
                    ));
                }
            }
            DesignConfig::Augment(d) => {
                if d.base_size == 0 || d.base_size > d.pool_size {
                    return Err(invalid(
                        "design.base_size".into(),
                        d.base_size.to_string(),
                        &format!("between 1 and pool_size = {}", d.pool_size),
                    ));
                }
            }
            DesignConfig::Stream(d) => {
                if d.missions == 0 {
                    return Err(invalid("design.missions".into(), "0".into(), "at least 1"));
                }
                if !(d.unsafe_quantile > 0.0 && d.unsafe_quantile < 1.0) {
                    return Err(invalid(
                        "design.unsafe_quantile".into(),
                        d.unsafe_quantile.to_string(),
                        "a number strictly between 0 and 1",
                    ));
                }
            }
            DesignConfig::Sequential {} => {}
        }
        let stream = matches!(self.design, DesignConfig::Stream(_));
        for (i, a) in self.arms.iter().enumerate() {
            let key = format!("arms[{i}].ask");
            match a.ask {
                None if stream => {
                    return Err(invalid(
                        key,
                        "(missing)".into(),
                        "\"always\", \"never\", { threshold = t } with t >= 0, or { budget = q } with q in [0, 1] \
                         (the stream design asks per mission)",
                    ));
                }
                Some(_) if !stream => {
                    return Err(invalid(key, "{..}".into(), "absent: only the stream design asks per mission"));
                }
                Some(AskRule::Threshold(t)) if t.is_nan() || t < 0.0 => {
                    return Err(invalid(format!("{key}.threshold"), t.to_string(), "a number >= 0 (inf: never ask)"));
                }
                Some(AskRule::Budget(q)) if !(0.0..=1.0).contains(&q) => {
                    return Err(invalid(format!("{key}.budget"), q.to_string(), "a share of missions in [0, 1]"));
                }
                _ => {}
            }
            if a.answer.is_some() && !stream {
                return Err(invalid(
                    format!("arms[{i}].answer"),
                    "{..}".into(),
                    "absent: only the stream design asks per mission",
                ));
            }
        }
        if let MapRounds::Named(s) = &self.output.maps
            && !["none", "final", "all"].contains(&s.as_str())
        {
            return Err(invalid(
                "output.maps".into(),
                format!("\"{s}\""),
                "\"none\", \"final\", \"all\" or a list of rounds",
            ));
        }
        if let Rasters::Format(f) = &self.output.rasters
            && !Rasters::WORDS.contains(&f.as_str())
        {
            return Err(invalid(
                "output.rasters".into(),
                format!("\"{f}\""),
                "true, false, \"npy\", \"geotiff\" or \"both\"",
            ));
        }
        // Metric names are checked against the evaluator's once its world is
        // built, before any fitting; the words and an empty list here.
        match &self.output.compare {
            CompareMetrics::Named(s) if !CompareMetrics::WORDS.contains(&s.as_str()) => {
                return Err(invalid("output.compare".into(), format!("\"{s}\""), CompareMetrics::ALLOWED));
            }
            CompareMetrics::List(v) if v.is_empty() => {
                return Err(invalid("output.compare".into(), "[]".into(), CompareMetrics::ALLOWED));
            }
            _ => {}
        }
        if let Some(w) = self.output.x_axis.unknown() {
            return Err(invalid(
                "output.x_axis".into(),
                format!("\"{w}\""),
                crate::report::effort::EffortAxis::ALLOWED,
            ));
        }
        if self.output.x_axis == XAxes::List(Vec::new()) {
            return Err(invalid("output.x_axis".into(), "[]".into(), crate::report::effort::EffortAxis::ALLOWED));
        }
        if !(2..=1000).contains(&self.output.x_points) {
            return Err(invalid(
                "output.x_points".into(),
                self.output.x_points.to_string(),
                "an integer from 2 to 1000 (grid points of each effort axis)",
            ));
        }
        if let Some(slurm) = &self.slurm {
            slurm.validate("slurm.")?;
        }
        crate::bounds::check_experiment(self)
    }
}

/// The top-level keys of [`ExperimentConfig`] besides the tool tables.
const TOP_LEVEL_KEYS: &str = "name, description, seed, repetitions, threads, design, world, oracle, learner, \
                              evaluation, seed_set, arms, output, scales, scale, slurm";

/// The tool tables: every other top-level key, which must hold a table (a
/// misspelt top-level value is named here; a misspelt table when the
/// config is resolved against its domain).
fn tool_tables<'de, De: serde::Deserializer<'de>>(de: De) -> Result<BTreeMap<String, PluginSpec>, De::Error> {
    let raw = BTreeMap::<String, toml::Value>::deserialize(de)?;
    raw.into_iter()
        .map(|(k, v)| match v {
            toml::Value::Table(t) => Ok((k, PluginSpec::from_table(t))),
            _ => Err(serde::de::Error::custom(format!(
                "unknown field `{k}`, expected one of {TOP_LEVEL_KEYS}, or a table of the domain's tools"
            ))),
        })
        .collect()
}

fn has_scale(t: &toml::Table) -> bool {
    t.get("scale").and_then(toml::Value::as_str).is_some_and(|s| !s.is_empty())
}

/// Applies the entries of `scales.<scale>` to `table` (see
/// [`ExperimentConfig::scales`]).
fn apply_scale(table: &mut toml::Table) -> Result<(), ConfigError> {
    let name = table.get("scale").and_then(toml::Value::as_str).unwrap_or_default().to_string();
    let scales = table.get("scales").and_then(toml::Value::as_table).cloned().unwrap_or_default();
    let Some(entries) = scales.get(&name).and_then(toml::Value::as_table) else {
        let defined: Vec<&str> = scales.keys().map(String::as_str).collect();
        return Err(ConfigError::InvalidValue {
            key: "scale".into(),
            value: format!("\"{name}\""),
            allowed: if defined.is_empty() {
                "a scale defined in a [scales.<name>] table (this config defines none)".into()
            } else {
                format!("one of the scales this config defines: {}", defined.join(", "))
            },
        });
    };
    apply_entries(table, entries, &format!("scales.{name}"), &["scale", "scales"])
}

/// Applies a table of overrides in `--set` key syntax (`"world.size" = 128`)
/// to `table`; `at` names the entries' table in messages, and keys starting
/// with one of `reserved` are refused.
pub(crate) fn apply_entries(
    table: &mut toml::Table,
    entries: &toml::Table,
    at: &str,
    reserved: &[&str],
) -> Result<(), ConfigError> {
    for (key, value) in entries {
        let parts = key_parts(key);
        if parts.is_empty() || reserved.contains(&parts[0].as_str()) {
            return Err(ConfigError::InvalidValue {
                key: format!("{at}.\"{key}\""),
                value: value.to_string(),
                allowed: format!("a config key other than {}", reserved.join(" / ")),
            });
        }
        apply_rest(table, &parts, value.clone()).map_err(|m| ConfigError::Usage(format!("{at}: {key}: {m}")))?;
    }
    Ok(())
}

/// What an experiment's or suite's `name` may be, for messages.
pub(crate) const NAME_ALLOWED: &str =
    "a non-empty name of letters, digits, '-' and '_' (one folder: it names the run folder runs/<name>)";

/// The text of config file `path`. Only a regular file is read: a FIFO or a
/// device could block forever or never end.
pub(crate) fn read_config_text(path: &Path) -> Result<String, ConfigError> {
    let file = path.display();
    let meta = std::fs::metadata(path).map_err(|e| ConfigError::Usage(format!("{file}: cannot read: {e}")))?;
    if !meta.is_file() {
        let what = if meta.is_dir() { "a folder" } else { "not a regular file (a FIFO, socket or device)" };
        return Err(ConfigError::Usage(format!("{file}: cannot read: it is {what}; give a TOML config file")));
    }
    std::fs::read_to_string(path).map_err(|e| ConfigError::Usage(format!("{file}: cannot read: {e}")))
}

/// A name that can name a folder: non-empty, letters, digits, '-' and '_'.
pub(crate) fn is_folder_name(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// "arms[1].rounds" -> ["arms", "1", "rounds"]
fn key_parts(key: &str) -> Vec<String> {
    key.trim().replace('[', ".").replace(']', "").split('.').filter(|s| !s.is_empty()).map(String::from).collect()
}

/// Applies one `key=value` override to a parsed TOML table. Keys are dotted
/// paths; array elements are written `arms[1]` (or `arms.1`). The value is
/// parsed as TOML (`3`, `0.5`, `"x"`, `[1, 2]`), else taken as a string.
pub fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<(), ConfigError> {
    let usage = |m: String| ConfigError::Usage(format!("--set {assignment}: {m}"));
    let (key, raw) = assignment.split_once('=').ok_or_else(|| usage("expected key=value".into()))?;
    let key = key.trim();
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {}", raw.trim())) {
        Ok(mut t) => t.remove("v").unwrap_or_else(|| toml::Value::String(raw.trim().into())),
        Err(_) => toml::Value::String(raw.trim().into()),
    };
    let parts = key_parts(key);
    if parts.is_empty() {
        return Err(usage("empty key".into()));
    }
    apply_rest(table, &parts, value).map_err(usage)
}

fn apply_rest(table: &mut toml::Table, parts: &[String], value: toml::Value) -> Result<(), String> {
    let (first, rest) = parts.split_first().ok_or("empty key")?;
    if rest.is_empty() {
        table.insert(first.clone(), value);
        return Ok(());
    }
    let entry = table.entry(first.clone()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    match (entry, rest[0].parse::<usize>().ok()) {
        (toml::Value::Array(arr), Some(i)) => {
            let len = arr.len();
            let elem = arr.get_mut(i).ok_or(format!("{first} has {len} elements, no index {i}"))?;
            if rest.len() == 1 {
                *elem = value;
                return Ok(());
            }
            match elem {
                toml::Value::Table(t) => apply_rest(t, &rest[1..], value),
                _ => Err(format!("{first}[{i}] is not a table")),
            }
        }
        (toml::Value::Table(t), _) => apply_rest(t, rest, value),
        _ => Err(format!("{first} is not a table")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
seed = 3
[world]
kind = "synthetic-terrain"
size = 64
[[arms]]
name = "a"
[arms.strategy]
kind = "random"
[[arms]]
name = "b"
rounds = 2
"#;

    const SCALED: &str = r#"
[scales.small]
"world.size" = 32
"arms[1].rounds" = 1
[scales.tiny]
repetitions = 1
"#;

    #[test]
    fn scale_applies_its_overrides_and_set_still_wins() {
        let text = format!("scale = \"small\"\n{BASE}{SCALED}");
        let c = ExperimentConfig::parse(&text, "t.toml", &[]).unwrap();
        assert_eq!(c.world.table()["size"].as_integer(), Some(32));
        assert_eq!(c.arms[1].rounds, 1);
        assert_eq!(c.scale, "small");
        let c = ExperimentConfig::parse(&text, "t.toml", &["arms[1].rounds=5".into()]).unwrap();
        assert_eq!(c.arms[1].rounds, 5);
        // chosen on the command line instead
        let text = format!("{BASE}{SCALED}");
        let c = ExperimentConfig::parse(&text, "t.toml", &["scale=small".into()]).unwrap();
        assert_eq!(c.world.table()["size"].as_integer(), Some(32));
        let c = ExperimentConfig::parse(&text, "t.toml", &[]).unwrap();
        assert_eq!(c.world.table()["size"].as_integer(), Some(64));
    }

    #[test]
    fn unknown_scale_lists_the_defined_ones() {
        let text = format!("{BASE}{SCALED}");
        match ExperimentConfig::parse(&text, "t.toml", &["scale=paper".into()]) {
            Err(ConfigError::InvalidValue { key, value, allowed }) => {
                assert_eq!(key, "scale");
                assert_eq!(value, "\"paper\"");
                assert!(allowed.contains("small, tiny"), "{allowed}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn parses_with_defaults() {
        let c = ExperimentConfig::parse(BASE, "t.toml", &[]).unwrap();
        assert_eq!(c.seed, 3);
        assert_eq!(c.repetitions, 1);
        assert_eq!(c.arms[0].rounds, 3);
        assert_eq!(c.arms[1].rounds, 2);
        assert_eq!(c.world.kind(), Some("synthetic-terrain"));
    }

    #[test]
    fn overrides_reach_nested_and_array_keys() {
        let o = vec![
            "world.size=32".to_string(),
            "arms[1].rounds=5".into(),
            "arms.0.strategy.kind=\"novelty\"".into(),
            "seed=9".into(),
        ];
        let c = ExperimentConfig::parse(BASE, "t.toml", &o).unwrap();
        assert_eq!(c.world.table().get("size").and_then(|v| v.as_integer()), Some(32));
        assert_eq!(c.arms[1].rounds, 5);
        assert_eq!(c.arms[0].strategy.kind(), Some("novelty"));
        assert_eq!(c.seed, 9);
        assert!(matches!(
            ExperimentConfig::parse(BASE, "t.toml", &["arms[7].rounds=1".into()]),
            Err(ConfigError::Usage(_))
        ));
    }

    #[test]
    fn unknown_top_level_key_is_named() {
        let e = ExperimentConfig::parse(&format!("{BASE}\nrepetitons = 3\n"), "t.toml", &[]).unwrap_err();
        assert!(e.to_string().contains("repetitons"), "{e}");
    }

    #[test]
    fn bad_values_are_named() {
        let e =
            ExperimentConfig::parse(&BASE.replace("seed = 3", "seed = 3\nrepetitions = 0"), "t.toml", &[]).unwrap_err();
        assert!(matches!(e, ConfigError::InvalidValue { ref key, .. } if key == "repetitions"));
        let e = ExperimentConfig::parse(&BASE.replace("name = \"b\"", "name = \"a\""), "t.toml", &[]).unwrap_err();
        assert!(matches!(e, ConfigError::InvalidValue { ref key, .. } if key == "arms[1].name"));
    }

    #[test]
    fn map_rounds() {
        assert!(MapRounds::Named("final".into()).includes(3, 3));
        assert!(!MapRounds::Named("final".into()).includes(2, 3));
        assert!(MapRounds::List(vec![0, 2]).includes(2, 3));
    }

    #[test]
    fn compare_resolves_words_and_names_against_the_metrics() {
        let m: Vec<String> = ["cost", "regret", "agreement"].iter().map(|s| s.to_string()).collect();
        let r = |c: CompareMetrics| c.resolve(&m);
        assert_eq!(r(CompareMetrics::default()).unwrap(), ["cost"]);
        assert_eq!(r(CompareMetrics::parse("all")).unwrap(), m);
        assert!(r(CompareMetrics::parse("none")).unwrap().is_empty());
        // the given order, repeats dropped, spaces around commas ignored
        assert_eq!(r(CompareMetrics::parse("agreement, cost,agreement")).unwrap(), ["agreement", "cost"]);
        let e = r(CompareMetrics::parse("cost,regrets")).unwrap_err();
        assert!(e.contains("\"regrets\"") && e.contains("cost, regret, agreement"), "{e}");
        let e = r(CompareMetrics::Named("some".into())).unwrap_err();
        assert!(e.contains("\"some\"") && e.contains("\"primary\""), "{e}");
        assert!(CompareMetrics::default().resolve(&[]).unwrap().is_empty(), "no metrics, nothing to compare");
    }

    #[test]
    fn compare_is_checked_and_left_out_of_the_recorded_config_by_default() {
        for (set, value) in [("output.compare=\"some\"", "\"some\""), ("output.compare=[]", "[]")] {
            match ExperimentConfig::parse(BASE, "t.toml", &[set.into()]) {
                Err(ConfigError::InvalidValue { key, value: v, allowed }) => {
                    assert_eq!((key.as_str(), v.as_str()), ("output.compare", value));
                    assert!(allowed.contains("\"all\""), "{allowed}");
                }
                other => panic!("{set}: {other:?}"),
            }
        }
        let c = ExperimentConfig::parse(BASE, "t.toml", &["output.compare=[\"a\", \"b\"]".into()]).unwrap();
        assert_eq!(c.output.compare, CompareMetrics::List(vec!["a".into(), "b".into()]));
        // runs started before the key existed have the same recorded config
        let json = serde_json::to_string(&ExperimentConfig::parse(BASE, "t.toml", &[]).unwrap()).unwrap();
        assert!(!json.contains("compare"), "{json}");
        assert!(serde_json::to_string(&c).unwrap().contains("\"compare\":[\"a\",\"b\"]"));
    }
}
