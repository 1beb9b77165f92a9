//! The plugin registry: TOML `kind = "…"` names → typed, validated plugins.
//!
//! An [`Entry`] is data: a kind, a one-line summary, the documented default
//! parameters and a constructor. [`PluginTable::build`] removes `kind` from a
//! table, deserialises the params with `deny_unknown_fields`, validates them
//! and constructs the plugin. `alfd plugins`, `alfd validate` and the config
//! guide all read this one registry.
//!
//! A user crate adds its own plugins to the built-in registry and runs the
//! same command line:
//!
//! ```
//! use alfd_framework::prelude::*;
//! use alfd_framework::registry::Registry;
//!
//! alfd_framework::params! {
//!     #[derive(Debug, Clone)]
//!     struct FirstParams {
//!         /// Cells to shift the goal by.
//!         shift: u32 = 0,
//!     }
//! }
//! impl Params for FirstParams {}
//! struct First(FirstParams);
//! impl QueryStrategy<Navigation> for First {
//!     fn name(&self) -> &'static str { "first" }
//!     fn select(&mut self, ctx: &QueryContext<'_, Navigation>, budget: usize, _rng: &mut StreamRng)
//!         -> Result<Vec<PathQuery>, PluginError> {
//!         let s = ctx.view.shape();
//!         let goal = Cell::new(s.rows as u32 - 1, (s.cols as u32 - 1).saturating_sub(self.0.shift));
//!         Ok(vec![PathQuery::new(Cell::new(0, 0), goal); budget])
//!     }
//! }
//! let mut registry = Registry::new();
//! registry.navigation.strategies
//!     .add("first", "always the same corner pair", |p: FirstParams, _| Ok(Box::new(First(p))))
//!     .unwrap();
//! assert!(registry.navigation.strategies.kinds().contains(&"first"));
//! ```

use crate::config::PluginSpec;
use crate::density::DensityModel;
use crate::domain::Domain;
use crate::error::{ConfigError, RegistryError};
use crate::evaluator::EvaluatorFactory;
use crate::learner::Learner;
use crate::nav::Navigation;
use crate::oracle::OracleFactory;
use crate::params::Params;
use crate::planner::Planner;
use crate::query::QueryStrategy;
use crate::skill::Skill;
use crate::world::World;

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

type BuildFn<T> = dyn Fn(&toml::Table, &BuildContext<'_>) -> Result<Box<T>, ConfigError> + Send + Sync;
type ResolveFn = dyn Fn(&toml::Table, &str) -> Result<toml::Table, ConfigError> + Send + Sync;

/// One registered plugin kind.
pub struct Entry<T: ?Sized> {
    kind: &'static str,
    summary: &'static str,
    docs: &'static [(&'static str, &'static str)],
    maxima: &'static [(&'static str, u64)],
    defaults: toml::Table,
    resolve: Box<ResolveFn>,
    build: Box<BuildFn<T>>,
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
        let defaults = toml::Table::try_from(P::default()).expect("params Default must serialise to a TOML table");
        let parse = |table: &toml::Table, key: &str| -> Result<P, ConfigError> {
            let mut t = table.clone();
            t.remove("kind");
            let p: P = t.clone().try_into().map_err(|e: toml::de::Error| {
                // the params! serde impls start a bad value's message with its
                // key; the key goes into the key path instead
                let field = culprit::<P>(&t);
                let message = e.message().trim();
                let message = message.strip_prefix(&format!("{field}: ")).unwrap_or(message).to_string();
                ConfigError::Schema { key: crate::error::join_key(key, &field), message }
            })?;
            p.check().map_err(|e| ConfigError::from_param(key, e))?;
            Ok(p)
        };
        Self {
            kind,
            summary,
            docs: P::DOCS,
            maxima: P::MAXIMA,
            defaults,
            resolve: Box::new(move |table, key| {
                let p = parse(table, key)?;
                let mut t = toml::Table::new();
                t.insert("kind".into(), toml::Value::String(kind.into()));
                let body = toml::Table::try_from(&p)
                    .map_err(|e| ConfigError::Schema { key: key.into(), message: e.to_string() })?;
                t.extend(body);
                Ok(t)
            }),
            build: Box::new(move |table, ctx| make(parse(table, ctx.key)?, ctx)),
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

    /// Builds the plugin a table describes.
    pub fn build(&self, spec: &PluginSpec, registry: &Registry, key: &str) -> Result<Box<T>, ConfigError> {
        let entry = self.lookup(spec, key)?;
        (entry.build)(spec.table(), &BuildContext { registry, key })
    }

    /// The table with every default filled in (validated), for manifests.
    pub fn resolve(&self, spec: &PluginSpec, key: &str) -> Result<PluginSpec, ConfigError> {
        let entry = self.lookup(spec, key)?;
        Ok(PluginSpec::from_table((entry.resolve)(spec.table(), key)?))
    }
}

/// The default kinds of a domain's roles, used when a config leaves a table out.
#[derive(Debug, Clone, Copy)]
pub struct DomainDefaults {
    /// Default oracle kind.
    pub oracle: &'static str,
    /// Default learner kind.
    pub learner: &'static str,
    /// Default evaluator kind.
    pub evaluator: &'static str,
}

/// The plugins of one domain.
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
    /// Kinds used when the config omits a table.
    pub defaults: DomainDefaults,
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
            defaults,
        }
    }
}

/// Every plugin the run can use.
pub struct Registry {
    /// Navigation plugins.
    pub navigation: DomainPlugins<Navigation>,
    /// Skill plugins.
    pub skill: DomainPlugins<Skill>,
    /// Grid planners (navigation's shared tool).
    pub planners: PluginTable<dyn Planner>,
    /// Density models (novelty).
    pub densities: PluginTable<dyn DensityModel>,
}

impl Default for Registry {
    fn default() -> Self {
        Self::new()
    }
}

impl Registry {
    /// An empty registry (the built-in plugins are added by each crate's
    /// `register` function; `alfd::builtin_registry()` calls them all).
    pub fn new() -> Self {
        Self {
            navigation: DomainPlugins::new(DomainDefaults {
                oracle: "optimal-expert",
                learner: "learch",
                evaluator: "navigation-metrics",
            }),
            skill: DomainPlugins::new(DomainDefaults {
                oracle: "simulated-teacher",
                learner: "dba",
                evaluator: "skill-metrics",
            }),
            planners: PluginTable::new("planner"),
            densities: PluginTable::new("density"),
        }
    }

    /// Which domain a world kind belongs to, if any.
    pub fn domain_of_world(&self, kind: &str) -> Option<&'static str> {
        if self.navigation.worlds.get(kind).is_some() {
            Some(Navigation::NAME)
        } else if self.skill.worlds.get(kind).is_some() {
            Some(Skill::NAME)
        } else {
            None
        }
    }

    /// Every world kind of every domain (for "unknown world kind" messages).
    pub fn all_world_kinds(&self) -> Vec<&'static str> {
        let mut v = self.navigation.worlds.kinds();
        v.extend(self.skill.worlds.kinds());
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
