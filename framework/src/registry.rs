//! The plugin registry: TOML `kind = "…"` names → typed, validated plugins.
//!
//! An [`Entry`] is data: a kind, a one-line summary, the documented default
//! parameters and a constructor. [`PluginTable::build`] removes `kind` from a
//! table, deserialises the params with `deny_unknown_fields`, validates them
//! and constructs the plugin. `alfd plugins`, `alfd validate` and the config
//! guide all read this one registry.
//!
//! The core knows no domain: each domain (navigation in `alfd-nav`, skills
//! in `alfd-skill`, or a user's own) adds its [`DomainPlugins`] with
//! [`Registry::add_domain`], and plugins add themselves to a domain's
//! tables (`registry.domain_mut::<Navigation>()?.strategies.add(..)`) or to
//! the core's density table. A user crate adds its own plugins to the
//! built-in registry and runs the same command line:
//!
//! ```
//! use alfd_framework::prelude::*;
//! use alfd_framework::registry::Registry;
//!
//! alfd_framework::params! {
//!     #[derive(Debug, Clone)]
//!     struct FlatParams {
//!         /// the novelty of every vector
//!         level: f64 = 0.0,
//!     }
//! }
//! impl Params for FlatParams {}
//! struct Flat(FlatParams);
//! impl DensityModel for Flat {
//!     fn name(&self) -> &'static str { "flat" }
//!     fn fit(&mut self, _samples: Samples<'_>, _rng: &mut StreamRng) -> Result<(), PluginError> { Ok(()) }
//!     fn score(&self, _x: &[f32]) -> f64 { self.0.level }
//! }
//! let mut registry = Registry::new();
//! registry.densities.add("flat", "the same novelty everywhere", |p: FlatParams, _| Ok(Box::new(Flat(p)))).unwrap();
//! assert!(registry.densities.kinds().contains(&"flat"));
//! ```

use crate::config::{ExperimentConfig, PluginSpec};
use crate::density::DensityModel;
use crate::domain::Domain;
use crate::error::{ConfigError, Error, RegistryError};
use crate::evaluator::EvaluatorFactory;
use crate::experiment::{InterimOptions, InterimOutcome, ResolvedConfig, RunOptions, RunOutcome};
use crate::learner::Learner;
use crate::oracle::OracleFactory;
use crate::output::PartialRun;
use crate::params::Params;
use crate::query::QueryStrategy;
use crate::stop::StopRule;
use crate::world::World;
use std::any::Any;
use std::path::Path;
use std::sync::Arc;

/// What a constructor gets besides its params: the registry (to build
/// nested plugins, e.g. a strategy's density model) and its key path.
pub struct BuildContext<'a> {
    /// The registry being built from.
    pub registry: &'a Registry,
    /// Key path of the plugin's table, e.g. `arms[2].strategy`.
    pub key: &'a str,
}

impl BuildContext<'_> {
    /// The key path of a nested field, e.g. `arms[2].strategy.density`.
    pub fn key_of(&self, field: &str) -> String {
        crate::error::join_key(self.key, field)
    }
}

/// A constructor of one plugin kind with its params bound: what a
/// [`Prepared`] calls for every plugin built from it.
pub type MakeFn<T> = dyn Fn(&BuildContext<'_>) -> Result<Box<T>, ConfigError> + Send + Sync;
type PrepareFn<T> = dyn Fn(&toml::Table, &BuildContext<'_>) -> Result<Prepared<T>, ConfigError> + Send + Sync;
type ResolveFn = dyn Fn(&toml::Table, &str) -> Result<toml::Table, ConfigError> + Send + Sync;

/// A plugin table resolved once: its kind found, its params parsed and
/// validated, every default filled in. [`build`](Self::build) constructs a
/// fresh plugin from the typed params it holds, without reading TOML again,
/// so an experiment parses each table once however many arms, repetitions
/// and subset fits build from it.
pub struct Prepared<T: ?Sized> {
    kind: &'static str,
    key: String,
    spec: PluginSpec,
    make: Arc<MakeFn<T>>,
}

impl<T: ?Sized> Prepared<T> {
    /// A new plugin from the resolved params.
    pub fn build(&self, registry: &Registry) -> Result<Box<T>, ConfigError> {
        (self.make)(&BuildContext { registry, key: &self.key })
    }
    /// The registry name of the kind.
    pub fn kind(&self) -> &'static str {
        self.kind
    }
    /// The config key the table was found at, e.g. `arms[2].strategy`.
    pub fn key(&self) -> &str {
        &self.key
    }
    /// The table with every default filled in (what manifests record).
    pub fn spec(&self) -> &PluginSpec {
        &self.spec
    }
}

impl<T: ?Sized> Clone for Prepared<T> {
    fn clone(&self) -> Self {
        Self { kind: self.kind, key: self.key.clone(), spec: self.spec.clone(), make: Arc::clone(&self.make) }
    }
}

impl<T: ?Sized> std::fmt::Debug for Prepared<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Prepared").field("kind", &self.kind).field("key", &self.key).finish_non_exhaustive()
    }
}

/// One registered plugin kind.
pub struct Entry<T: ?Sized> {
    kind: &'static str,
    summary: &'static str,
    docs: &'static [(&'static str, &'static str)],
    maxima: &'static [(&'static str, u64)],
    defaults: toml::Table,
    resolve: Box<ResolveFn>,
    prepare: Box<PrepareFn<T>>,
}

impl<T: ?Sized + 'static> Entry<T> {
    /// An entry whose params are `P`, built by `make` from validated params.
    ///
    /// # Panics
    /// If `P::default()` does not serialise to a TOML table (a params struct
    /// must be a struct of TOML-representable fields).
    pub fn new<P: Params>(
        kind: &'static str,
        summary: &'static str,
        make: impl Fn(P, &BuildContext<'_>) -> Result<Box<T>, ConfigError> + Send + Sync + 'static,
    ) -> Self {
        let make = Arc::new(make);
        Self::staged(kind, summary, move |p: P, _ctx| {
            let make = Arc::clone(&make);
            Ok(Box::new(move |ctx: &BuildContext<'_>| make(p.clone(), ctx)) as Box<MakeFn<T>>)
        })
    }

    /// An entry built in two stages: `stage` runs once, when a config's
    /// table is prepared, with the validated params (it prepares nested
    /// plugin tables, e.g. a strategy's density model, and checks what can
    /// be checked); the constructor it returns runs for every plugin built
    /// from the table (each arm, repetition, subset fit).
    ///
    /// # Panics
    /// As [`new`](Self::new).
    pub fn staged<P: Params>(
        kind: &'static str,
        summary: &'static str,
        stage: impl Fn(P, &BuildContext<'_>) -> Result<Box<MakeFn<T>>, ConfigError> + Send + Sync + 'static,
    ) -> Self {
        let defaults = toml::Table::try_from(P::default()).expect("params Default must serialise to a TOML table");
        let complete = move |p: &P, key: &str| -> Result<toml::Table, ConfigError> {
            let mut t = toml::Table::new();
            t.insert("kind".into(), toml::Value::String(kind.into()));
            let body = toml::Table::try_from(p)
                .map_err(|e| ConfigError::Schema { key: key.into(), message: e.to_string() })?;
            t.extend(body);
            Ok(t)
        };
        let resolve = move |table: &toml::Table, key: &str| complete(&parse::<P>(table, key)?, key);
        let prepare = move |table: &toml::Table, ctx: &BuildContext<'_>| -> Result<Prepared<T>, ConfigError> {
            let p = parse::<P>(table, ctx.key)?;
            let spec = PluginSpec::from_table(complete(&p, ctx.key)?);
            let make = stage(p, ctx)?;
            Ok(Prepared { kind, key: ctx.key.into(), spec, make: Arc::from(make) })
        };
        Self {
            kind,
            summary,
            docs: P::DOCS,
            maxima: P::MAXIMA,
            defaults,
            resolve: Box::new(resolve),
            prepare: Box::new(prepare),
        }
    }

    /// The registry name.
    pub fn kind(&self) -> &'static str {
        self.kind
    }
    /// One-line summary.
    pub fn summary(&self) -> &'static str {
        self.summary
    }
    /// Documentation of each parameter.
    pub fn docs(&self) -> &'static [(&'static str, &'static str)] {
        self.docs
    }
    /// The default parameters (without `kind`).
    pub fn defaults(&self) -> &toml::Table {
        &self.defaults
    }
    /// The declared maximum of each bounded parameter ([`ParamDocs::MAXIMA`](crate::params::ParamDocs::MAXIMA)).
    pub fn maxima(&self) -> &'static [(&'static str, u64)] {
        self.maxima
    }
}

/// `table` (without its `kind`) as validated params `P`; errors name the
/// key path of the offending field.
fn parse<P: Params>(table: &toml::Table, key: &str) -> Result<P, ConfigError> {
    let mut t = table.clone();
    t.remove("kind");
    let p: P = t.clone().try_into().map_err(|e: toml::de::Error| {
        // the params! serde impls start a bad value's message with its key;
        // the key goes into the key path instead
        let field = culprit::<P>(&t);
        let message = e.message().trim();
        let message = message.strip_prefix(&format!("{field}: ")).unwrap_or(message).to_string();
        ConfigError::Schema { key: crate::error::join_key(key, &field), message }
    })?;
    p.check().map_err(|e| ConfigError::from_param(key, e))?;
    Ok(p)
}

/// The key of `table` that `P` does not accept: the first (in key order)
/// whose table of its own fails to deserialise (the params have defaults, so
/// a table of one valid key does). Empty when no single key fails.
fn culprit<P: Params>(table: &toml::Table) -> String {
    for (k, v) in table {
        let mut one = toml::Table::new();
        one.insert(k.clone(), v.clone());
        if one.try_into::<P>().is_err() {
            return k.clone();
        }
    }
    String::new()
}

/// All registered kinds of one role (strategies, learners, ...).
pub struct PluginTable<T: ?Sized> {
    role: &'static str,
    entries: Vec<Entry<T>>,
}

impl<T: ?Sized + 'static> PluginTable<T> {
    /// An empty table for `role` (used in messages: "unknown strategy kind").
    pub fn new(role: &'static str) -> Self {
        Self { role, entries: Vec::new() }
    }

    /// The role name.
    pub fn role(&self) -> &'static str {
        self.role
    }

    /// Adds an entry; a kind may be registered once per table.
    pub fn register(&mut self, entry: Entry<T>) -> Result<(), RegistryError> {
        let k = entry.kind;
        let kebab = !k.is_empty()
            && !k.starts_with('-')
            && !k.ends_with('-')
            && k.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
        if !kebab {
            return Err(RegistryError::BadName { role: self.role.into(), kind: k.into() });
        }
        if self.get(k).is_some() {
            return Err(RegistryError::Duplicate { role: self.role.into(), kind: k.into() });
        }
        self.entries.push(entry);
        Ok(())
    }

    /// Registers a plugin whose params are `P`: shorthand for
    /// `register(Entry::new(kind, summary, make))` that lets the compiler
    /// see the trait object type the constructor must return.
    pub fn add<P: Params>(
        &mut self,
        kind: &'static str,
        summary: &'static str,
        make: impl Fn(P, &BuildContext<'_>) -> Result<Box<T>, ConfigError> + Send + Sync + 'static,
    ) -> Result<(), RegistryError> {
        self.register(Entry::new(kind, summary, make))
    }

    /// Registers a two-stage plugin ([`Entry::staged`]): `stage` runs once
    /// per config table and returns the constructor of each plugin.
    pub fn add_staged<P: Params>(
        &mut self,
        kind: &'static str,
        summary: &'static str,
        stage: impl Fn(P, &BuildContext<'_>) -> Result<Box<MakeFn<T>>, ConfigError> + Send + Sync + 'static,
    ) -> Result<(), RegistryError> {
        self.register(Entry::staged(kind, summary, stage))
    }

    /// The entry of `kind`.
    pub fn get(&self, kind: &str) -> Option<&Entry<T>> {
        self.entries.iter().find(|e| e.kind == kind)
    }

    /// Registered kinds, in registration order.
    pub fn kinds(&self) -> Vec<&'static str> {
        self.entries.iter().map(|e| e.kind).collect()
    }

    /// All entries.
    pub fn entries(&self) -> &[Entry<T>] {
        &self.entries
    }

    fn lookup(&self, spec: &PluginSpec, key: &str) -> Result<&Entry<T>, ConfigError> {
        let known = self.kinds().join(", ");
        let kind = match spec.table().get("kind") {
            None => return Err(ConfigError::MissingKind { key: key.into(), role: self.role.into(), known }),
            Some(toml::Value::String(s)) => s.as_str(),
            Some(other) => {
                return Err(ConfigError::InvalidValue {
                    key: crate::error::join_key(key, "kind"),
                    value: other.to_string(),
                    allowed: format!("a string naming a registered {} kind ({known})", self.role),
                });
            }
        };
        self.get(kind).ok_or_else(|| ConfigError::UnknownKind {
            key: key.into(),
            role: self.role.into(),
            kind: kind.into(),
            known,
        })
    }

    /// Resolves a table once: finds its kind, parses and validates its
    /// params, and runs its first stage (which prepares nested tables); the
    /// [`Prepared`] builds plugins without parsing again.
    pub fn prepare(&self, spec: &PluginSpec, registry: &Registry, key: &str) -> Result<Prepared<T>, ConfigError> {
        let entry = self.lookup(spec, key)?;
        (entry.prepare)(spec.table(), &BuildContext { registry, key })
    }

    /// Builds the plugin a table describes (parsing it): for one-off
    /// plugins; an experiment prepares its tables once instead.
    pub fn build(&self, spec: &PluginSpec, registry: &Registry, key: &str) -> Result<Box<T>, ConfigError> {
        self.prepare(spec, registry, key)?.build(registry)
    }

    /// The table with every default filled in (validated), for manifests.
    pub fn resolve(&self, spec: &PluginSpec, key: &str) -> Result<PluginSpec, ConfigError> {
        let entry = self.lookup(spec, key)?;
        Ok(PluginSpec::from_table((entry.resolve)(spec.table(), key)?))
    }
}

/// A plugin table seen without its trait object type: what listings
/// (`alfd plugins`, the guide, the manifest), registry tests and the
/// generic config checks need. Every [`PluginTable`] is one.
pub trait RoleTable: Any + Send + Sync {
    /// The role name (`strategy`, `planner`, ...).
    fn role(&self) -> &'static str;
    /// Every entry's kind, summary, parameter docs, defaults and maxima, in registration order.
    fn entry_docs(&self) -> Vec<EntryDoc<'_>>;
    /// The table with every default filled in (validated), for manifests.
    fn resolve_spec(&self, spec: &PluginSpec, key: &str) -> Result<PluginSpec, ConfigError>;
    /// Builds the plugin a table describes and drops it: the check that it can be built.
    fn check_build(&self, spec: &PluginSpec, registry: &Registry, key: &str) -> Result<(), ConfigError>;
    /// For downcasting to the typed table.
    fn as_any(&self) -> &dyn Any;
    /// For downcasting to the typed table, mutable.
    fn as_any_mut(&mut self) -> &mut dyn Any;
}

/// One entry of a [`RoleTable`], for listings.
#[derive(Debug, Clone, Copy)]
pub struct EntryDoc<'a> {
    /// The registry name.
    pub kind: &'static str,
    /// One-line summary.
    pub summary: &'static str,
    /// Documentation of each parameter.
    pub docs: &'static [(&'static str, &'static str)],
    /// The default parameters (without `kind`).
    pub defaults: &'a toml::Table,
    /// The declared maximum of each bounded integer parameter.
    pub maxima: &'static [(&'static str, u64)],
}

impl<T: ?Sized + 'static> RoleTable for PluginTable<T> {
    fn role(&self) -> &'static str {
        self.role
    }
    fn entry_docs(&self) -> Vec<EntryDoc<'_>> {
        self.entries
            .iter()
            .map(|e| EntryDoc {
                kind: e.kind,
                summary: e.summary,
                docs: e.docs,
                defaults: &e.defaults,
                maxima: e.maxima,
            })
            .collect()
    }
    fn resolve_spec(&self, spec: &PluginSpec, key: &str) -> Result<PluginSpec, ConfigError> {
        self.resolve(spec, key)
    }
    fn check_build(&self, spec: &PluginSpec, registry: &Registry, key: &str) -> Result<(), ConfigError> {
        self.build(spec, registry, key).map(drop)
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// A role as listed: its title, where it goes in a config, its table.
pub struct RoleInfo<'a> {
    /// Heading, e.g. `Navigation strategies`.
    pub title: String,
    /// Where a config names it, e.g. `[arms.strategy]`.
    pub key: String,
    /// The table.
    pub table: &'a dyn RoleTable,
}

/// The default kinds of a domain's roles, used when a config leaves a table
/// out (`""`: no default, the config must name a kind).
#[derive(Debug, Clone, Copy, Default)]
pub struct DomainDefaults {
    /// Default oracle kind.
    pub oracle: &'static str,
    /// Default learner kind.
    pub learner: &'static str,
    /// Default evaluator kind.
    pub evaluator: &'static str,
}

/// A domain's shared-tool table: a top-level config table (`[planner]`)
/// whose plugin every component of a run shares.
pub struct ToolTable {
    /// The config key and role name (`planner`).
    pub key: &'static str,
    /// Heading in listings (`Planners`).
    pub title: &'static str,
    /// The kind used when the config leaves the table out.
    pub default_kind: &'static str,
    /// The table.
    pub table: Box<dyn RoleTable>,
}

/// The plugins of one domain: its role tables, its default kinds and
/// its shared-tool tables. A domain adds itself to a [`Registry`] with
/// [`Registry::add_domain`], the way a plugin adds itself to a table.
pub struct DomainPlugins<D: Domain> {
    /// World generators and loaders.
    pub worlds: PluginTable<dyn World<D>>,
    /// Teachers.
    pub oracles: PluginTable<dyn OracleFactory<D>>,
    /// Learners.
    pub learners: PluginTable<dyn Learner<D>>,
    /// Query strategies.
    pub strategies: PluginTable<dyn QueryStrategy<D>>,
    /// Metric sets.
    pub evaluators: PluginTable<dyn EvaluatorFactory<D>>,
    /// Stopping rules (`arms[i].stop`).
    pub stops: PluginTable<dyn StopRule<D>>,
    /// Kinds used when the config omits a table.
    pub defaults: DomainDefaults,
    tools: Vec<ToolTable>,
}

impl<D: Domain> DomainPlugins<D> {
    /// Empty tables with the given default kinds.
    pub fn new(defaults: DomainDefaults) -> Self {
        Self {
            worlds: PluginTable::new("world"),
            oracles: PluginTable::new("oracle"),
            learners: PluginTable::new("learner"),
            strategies: PluginTable::new("strategy"),
            evaluators: PluginTable::new("evaluator"),
            stops: PluginTable::new("stop"),
            defaults,
            tools: Vec::new(),
        }
    }

    /// Adds a shared-tool table of plugins `T`: the config's top-level table
    /// `[key]` (default kind `default_kind`), listed under `title`. Its
    /// resolved spec reaches [`Domain::tools`] as `config.tools[key]`.
    pub fn with_tool<T: ?Sized + 'static>(
        mut self,
        key: &'static str,
        title: &'static str,
        default_kind: &'static str,
    ) -> Self {
        self.tools.push(ToolTable { key, title, default_kind, table: Box::new(PluginTable::<T>::new(key)) });
        self
    }

    /// The shared-tool tables.
    pub fn tools(&self) -> &[ToolTable] {
        &self.tools
    }

    /// The tool table `key`, if it holds plugins `T`.
    pub fn tool<T: ?Sized + 'static>(&self, key: &str) -> Option<&PluginTable<T>> {
        self.tools.iter().find(|t| t.key == key)?.table.as_any().downcast_ref()
    }

    /// The tool table `key`, mutable (to register tools), if it holds plugins `T`.
    pub fn tool_mut<T: ?Sized + 'static>(&mut self, key: &str) -> Option<&mut PluginTable<T>> {
        self.tools.iter_mut().find(|t| t.key == key)?.table.as_any_mut().downcast_mut()
    }

    /// Every role of the domain, in listing order: world, oracle, learner,
    /// strategy, evaluator, the stopping rules (when any is registered),
    /// then the tool tables. The one list `alfd
    /// plugins`, the guide, the manifest and the registry tests read.
    pub fn roles(&self) -> Vec<RoleInfo<'_>> {
        let domain = capitalised(D::NAME);
        let mut v = vec![
            RoleInfo { title: format!("{domain} worlds"), key: "[world]".into(), table: &self.worlds },
            RoleInfo { title: format!("{domain} oracles"), key: "[oracle]".into(), table: &self.oracles },
            RoleInfo { title: format!("{domain} learners"), key: "[learner]".into(), table: &self.learners },
            RoleInfo { title: format!("{domain} strategies"), key: "[arms.strategy]".into(), table: &self.strategies },
            RoleInfo { title: format!("{domain} evaluators"), key: "[evaluation]".into(), table: &self.evaluators },
        ];
        if !self.stops.entries().is_empty() {
            let key = "arms.stop = [{ kind = ... }]".into();
            v.push(RoleInfo { title: format!("{domain} stopping rules"), key, table: &self.stops });
        }
        for t in &self.tools {
            v.push(RoleInfo { title: t.title.into(), key: format!("[{}]", t.key), table: t.table.as_ref() });
        }
        v
    }
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    c.next().map(|f| f.to_uppercase().chain(c).collect()).unwrap_or_default()
}

/// A registered domain seen without its type: what the command line and the
/// experiment entry points dispatch through (found from the world kind).
pub trait AnyDomain: Any + Send + Sync {
    /// The domain's name ([`Domain::NAME`]).
    fn name(&self) -> &'static str;
    /// Every role of the domain (see [`DomainPlugins::roles`]).
    fn roles(&self) -> Vec<RoleInfo<'_>>;
    /// The world kinds of the domain.
    fn world_kinds(&self) -> Vec<&'static str>;
    /// The config keys of the domain's tool tables.
    fn tool_keys(&self) -> Vec<&'static str>;
    /// Checks a config completely (see [`crate::experiment::validate`]).
    fn validate(&self, config: &ExperimentConfig, registry: &Registry) -> Result<ResolvedConfig, ConfigError>;
    /// Runs a config (see [`crate::experiment::run`]).
    fn run(&self, config: &ExperimentConfig, registry: &Registry, options: &RunOptions) -> Result<RunOutcome, Error>;
    /// The interim report of an interrupted run (see [`crate::experiment::interim_report`]).
    fn interim(&self, run: InterimRun<'_>, registry: &Registry) -> Result<InterimOutcome, Error>;
    /// One worker of a sharded run of a config (see [`crate::experiment::shard::work`]).
    fn work(
        &self,
        config: &ExperimentConfig,
        registry: &Registry,
        options: &crate::experiment::shard::WorkerOptions,
    ) -> Result<crate::experiment::shard::WorkOutcome, Error>;
    /// For downcasting to the typed [`DomainPlugins`].
    fn as_any(&self) -> &dyn Any;
    /// For downcasting to the typed [`DomainPlugins`], mutable.
    fn as_any_mut(&mut self) -> &mut dyn Any;
}

impl<D: Domain> AnyDomain for DomainPlugins<D> {
    fn name(&self) -> &'static str {
        D::NAME
    }
    fn roles(&self) -> Vec<RoleInfo<'_>> {
        DomainPlugins::roles(self)
    }
    fn world_kinds(&self) -> Vec<&'static str> {
        self.worlds.kinds()
    }
    fn tool_keys(&self) -> Vec<&'static str> {
        self.tools.iter().map(|t| t.key).collect()
    }
    fn validate(&self, config: &ExperimentConfig, registry: &Registry) -> Result<ResolvedConfig, ConfigError> {
        crate::experiment::resolve::<D>(config, registry)
    }
    fn run(&self, config: &ExperimentConfig, registry: &Registry, options: &RunOptions) -> Result<RunOutcome, Error> {
        crate::experiment::run_domain::<D>(config, registry, options)
    }
    fn interim(&self, run: InterimRun<'_>, registry: &Registry) -> Result<InterimOutcome, Error> {
        crate::experiment::interim_domain::<D>(
            run.config,
            registry,
            run.partial,
            run.fingerprint,
            run.target,
            run.options,
        )
    }
    fn work(
        &self,
        config: &ExperimentConfig,
        registry: &Registry,
        options: &crate::experiment::shard::WorkerOptions,
    ) -> Result<crate::experiment::shard::WorkOutcome, Error> {
        crate::experiment::shard::work_domain::<D>(config, registry, options)
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// What [`AnyDomain::interim`] reports on: an interrupted run's folder and its recorded configuration.
#[derive(Clone, Copy)]
pub struct InterimRun<'a> {
    /// The recorded configuration.
    pub config: &'a ExperimentConfig,
    /// The interrupted run.
    pub partial: &'a PartialRun,
    /// The recorded fingerprint text.
    pub fingerprint: &'a str,
    /// The folder named on the command line.
    pub target: &'a Path,
    /// The report options.
    pub options: &'a InterimOptions,
}

/// Every plugin the run can use: the registered domains (each with its own
/// tables) and the core's density models.
pub struct Registry {
    domains: Vec<Box<dyn AnyDomain>>,
    /// Density models (novelty).
    pub densities: PluginTable<dyn DensityModel>,
    tables: Vec<ToolTable>,
}

impl Default for Registry {
    fn default() -> Self {
        Self::new()
    }
}

impl Registry {
    /// An empty registry without domains (`alfd::builtin_registry()` adds the
    /// built-in domains and then every crate's plugins).
    pub fn new() -> Self {
        Self { domains: Vec::new(), densities: PluginTable::new("density"), tables: Vec::new() }
    }

    /// Adds a table of plugins `T` that other plugins nest in their own
    /// tables, as strategies nest `density` (LEARCH's `regressor` is one):
    /// a crate adds the table it needs and its plugins, the way a domain adds
    /// itself, and the core names none of them. `key` is the field name that
    /// holds such a table and the role in messages; `title` heads listings.
    pub fn add_table<T: ?Sized + 'static>(
        &mut self,
        key: &'static str,
        title: &'static str,
    ) -> Result<(), RegistryError> {
        if key == "density" || self.tables.iter().any(|t| t.key == key) {
            return Err(RegistryError::Duplicate { role: "table".into(), kind: key.into() });
        }
        self.tables.push(ToolTable { key, title, default_kind: "", table: Box::new(PluginTable::<T>::new(key)) });
        Ok(())
    }

    /// The added tables, in the order they were added.
    pub fn tables(&self) -> impl Iterator<Item = &ToolTable> {
        self.tables.iter()
    }

    /// The added table `key`, if it holds plugins `T`.
    pub fn table<T: ?Sized + 'static>(&self, key: &str) -> Option<&PluginTable<T>> {
        self.tables.iter().find(|t| t.key == key)?.table.as_any().downcast_ref()
    }

    /// The added table `key`, mutable (to register plugins), if it holds plugins `T`.
    pub fn table_mut<T: ?Sized + 'static>(&mut self, key: &str) -> Result<&mut PluginTable<T>, RegistryError> {
        self.tables
            .iter_mut()
            .find(|t| t.key == key)
            .and_then(|t| t.table.as_any_mut().downcast_mut())
            .ok_or_else(|| RegistryError::NoTable { key: key.into() })
    }

    /// Adds a domain (its tables may already hold plugins); a domain name
    /// may be registered once.
    pub fn add_domain<D: Domain>(&mut self, plugins: DomainPlugins<D>) -> Result<(), RegistryError> {
        if self.domains.iter().any(|d| d.name() == D::NAME) {
            return Err(RegistryError::DuplicateDomain { domain: D::NAME.into() });
        }
        self.domains.push(Box::new(plugins));
        Ok(())
    }

    /// The plugins of domain `D`, if it is registered.
    pub fn domain<D: Domain>(&self) -> Option<&DomainPlugins<D>> {
        self.domains.iter().find_map(|d| d.as_any().downcast_ref())
    }

    /// The plugins of domain `D`, mutable (for registering plugins).
    pub fn domain_mut<D: Domain>(&mut self) -> Result<&mut DomainPlugins<D>, RegistryError> {
        self.domains
            .iter_mut()
            .find_map(|d| d.as_any_mut().downcast_mut())
            .ok_or_else(|| RegistryError::NoDomain { domain: D::NAME.into() })
    }

    /// The registered domains, in registration order.
    pub fn domains(&self) -> impl Iterator<Item = &dyn AnyDomain> {
        self.domains.iter().map(AsRef::as_ref)
    }

    /// The domain a world kind belongs to, if any.
    pub fn domain_of_world(&self, kind: &str) -> Option<&dyn AnyDomain> {
        self.domains().find(|d| d.world_kinds().contains(&kind))
    }

    /// Every world kind of every domain (for "unknown world kind" messages).
    pub fn all_world_kinds(&self) -> Vec<&'static str> {
        self.domains().flat_map(|d| d.world_kinds()).collect()
    }

    /// Every role of every domain, then the core's (density models), then
    /// the added tables ([`add_table`](Self::add_table)): the
    /// one list `alfd plugins`, the guide, the manifest and the registry
    /// tests read.
    pub fn roles(&self) -> Vec<RoleInfo<'_>> {
        let mut v: Vec<RoleInfo<'_>> = self.domains().flat_map(|d| d.roles()).collect();
        v.push(RoleInfo {
            title: "Density models".into(),
            key: "density = { kind = ... }".into(),
            table: &self.densities,
        });
        for t in &self.tables {
            v.push(RoleInfo {
                title: t.title.into(),
                key: format!("{} = {{ kind = ... }}", t.key),
                table: t.table.as_ref(),
            });
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::ParamError;
    use crate::params::check;

    crate::params! {
        #[derive(Debug, Clone, PartialEq)]
        struct P {
            /// Count.
            #[max = 1000]
            n: usize = 8,
            /// Fraction.
            f: f64 = 1.0,
        }
    }
    impl Params for P {
        fn validate(&self) -> Result<(), ParamError> {
            check::at_least("n", self.n, 2)
        }
    }

    fn table() -> PluginTable<P> {
        let mut t = PluginTable::<P>::new("thing");
        t.register(Entry::new("a-thing", "s", |p: P, _| Ok(Box::new(p)))).unwrap();
        t
    }

    fn spec(s: &str) -> PluginSpec {
        PluginSpec::from_table(toml::from_str(s).unwrap())
    }

    #[test]
    fn builds_with_defaults_filled() {
        let reg = Registry::new();
        let p = table().build(&spec("kind = 'a-thing'\nn = 3"), &reg, "x").unwrap();
        assert_eq!(*p, P { n: 3, f: 1.0 });
        let r = table().resolve(&spec("kind = 'a-thing'"), "x").unwrap();
        assert_eq!(r.table().get("n").and_then(|v| v.as_integer()), Some(8));
    }

    #[test]
    fn prepared_builds_without_parsing_again() {
        let reg = Registry::new();
        let t = table();
        let prepared = t.prepare(&spec("kind = 'a-thing'\nn = 5"), &reg, "arms[1].strategy").unwrap();
        assert_eq!((prepared.kind(), prepared.key()), ("a-thing", "arms[1].strategy"));
        assert_eq!(prepared.spec().table().get("f").and_then(|v| v.as_float()), Some(1.0), "defaults filled in");
        let copy = prepared.clone();
        for p in [&prepared, &copy] {
            assert_eq!(*p.build(&reg).unwrap(), P { n: 5, f: 1.0 });
        }
        // a table is checked when prepared, not when built
        assert!(t.prepare(&spec("kind = 'a-thing'\nn = 1"), &reg, "k").is_err());
    }

    #[test]
    fn unknown_kind_lists_registered() {
        let reg = Registry::new();
        match table().build(&spec("kind = 'nope'"), &reg, "arms[0].strategy") {
            Err(ConfigError::UnknownKind { key, known, .. }) => {
                assert_eq!(key, "arms[0].strategy");
                assert_eq!(known, "a-thing");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn unknown_key_and_bad_value_are_named() {
        let reg = Registry::new();
        match table().build(&spec("kind = 'a-thing'\nm = 3"), &reg, "k") {
            Err(ConfigError::Schema { key, message }) => {
                assert_eq!(key, "k.m");
                assert!(message.contains('m'), "{message}");
            }
            other => panic!("{other:?}"),
        }
        match table().build(&spec("kind = 'a-thing'\nn = 1"), &reg, "k") {
            Err(ConfigError::InvalidValue { key, value, .. }) => {
                assert_eq!(key, "k.n");
                assert_eq!(value, "1");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn issue_15_type_error_inside_a_plugin_table_names_the_key() {
        let reg = Registry::new();
        for (text, field) in [("n = [1, 2]", "n"), ("f = 'x'\nn = 3", "f"), ("n = -1", "n")] {
            match table().build(&spec(&format!("kind = 'a-thing'\n{text}")), &reg, "learner") {
                Err(ConfigError::Schema { key, message }) => {
                    assert_eq!(key, format!("learner.{field}"), "{text}: {message}");
                    assert!(
                        ConfigError::Schema { key, message }.to_string().starts_with(&format!("learner.{field}: "))
                    );
                }
                other => panic!("{text}: {other:?}"),
            }
        }
    }

    #[test]
    fn issue_15_plugin_count_above_its_maximum_is_a_config_error() {
        let reg = Registry::new();
        match table().build(&spec("kind = 'a-thing'\nn = 1000000000"), &reg, "arms[0].strategy") {
            Err(ConfigError::InvalidValue { key, value, allowed }) => {
                assert_eq!(
                    (key.as_str(), value.as_str(), allowed.as_str()),
                    ("arms[0].strategy.n", "1000000000", "at most 1000")
                );
            }
            other => panic!("{other:?}"),
        }
        assert!(table().build(&spec("kind = 'a-thing'\nn = 1000"), &reg, "k").is_ok());
        assert!(table().resolve(&spec("kind = 'a-thing'\nn = 1001"), "k").is_err(), "validate resolves too");
    }

    #[test]
    fn duplicate_and_bad_names_rejected() {
        let mut t = table();
        assert!(matches!(
            t.register(Entry::new("a-thing", "s", |p: P, _| Ok(Box::new(p)))),
            Err(RegistryError::Duplicate { .. })
        ));
        assert!(matches!(
            t.register(Entry::new("Bad_Name", "s", |p: P, _| Ok(Box::new(p)))),
            Err(RegistryError::BadName { .. })
        ));
    }
}
