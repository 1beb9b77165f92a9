//! Error types of the framework.
//!
//! Three families, matching the exit codes the binary maps them to
//! (see `alfd::cli`): [`ConfigError`] (a bad config or command line, exit 2),
//! [`DataError`] (bad input data: names the file, row and column, exit 1) and
//! the runtime failures of plugins ([`PluginError`], exit 1). [`Error`] wraps
//! them all for the experiment loop.

use std::path::PathBuf;

/// A parameter that failed validation: which field, what it was, what is allowed.
///
/// Plugins return it from their params' `validate()`; the registry prefixes
/// the table's key path (`arms[1].strategy`) when it becomes a [`ConfigError`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} must be {allowed}, got {value}")]
pub struct ParamError {
    /// Field name inside the plugin table, e.g. `n_models`.
    pub field: String,
    /// The offending value, printed.
    pub value: String,
    /// What is allowed, e.g. `at least 2`.
    pub allowed: String,
}

impl ParamError {
    /// A new error for `field`.
    pub fn new(field: impl Into<String>, value: impl std::fmt::Display, allowed: impl Into<String>) -> Self {
        Self { field: field.into(), value: value.to_string(), allowed: allowed.into() }
    }
}

/// A bad configuration or command line (exit code 2).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The TOML text does not parse, or does not fit the schema.
    #[error("{file}: {message}")]
    Syntax {
        /// The config file.
        file: String,
        /// The parser's message (it names the line, column and key).
        message: String,
    },
    /// A plugin table names a `kind` nobody registered.
    #[error("{key}: unknown {role} kind \"{kind}\"; registered {role} kinds: {known}")]
    UnknownKind {
        /// Key path of the table, e.g. `arms[0].strategy`.
        key: String,
        /// Plugin role: `strategy`, `learner`, ...
        role: String,
        /// The unknown kind.
        kind: String,
        /// Comma-separated registered kinds.
        known: String,
    },
    /// A plugin table without `kind`.
    #[error("{key}: missing `kind`; registered {role} kinds: {known}")]
    MissingKind {
        /// Key path of the table.
        key: String,
        /// Plugin role.
        role: String,
        /// Comma-separated registered kinds.
        known: String,
    },
    /// A value of the right type but outside what is allowed.
    #[error("{key}: must be {allowed}, got {value}")]
    InvalidValue {
        /// Full key path, e.g. `world.size`.
        key: String,
        /// The offending value.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A key the schema does not know, or a value of the wrong type.
    #[error("{key}: {message}")]
    Schema {
        /// Key path of the enclosing table.
        key: String,
        /// What serde said (names the field and the allowed ones).
        message: String,
    },
    /// A command-line problem (bad `--set`, run folder exists, ...).
    #[error("{0}")]
    Usage(String),
    /// An error in one experiment of a suite (`[[suite]]` entry `index`).
    #[error("suite[{index}] ({member}): {source}")]
    InMember {
        /// Position of the entry in `[[suite]]`.
        index: usize,
        /// The member's name.
        member: String,
        /// The error in the member's merged config.
        source: Box<ConfigError>,
    },
}

impl ConfigError {
    /// Turns a plugin's [`ParamError`] into a config error under `key`.
    pub fn from_param(key: &str, e: ParamError) -> Self {
        ConfigError::InvalidValue { key: join_key(key, &e.field), value: e.value, allowed: e.allowed }
    }
}

/// `a.b` from `a` and `b`, or `b` when `a` is empty.
pub fn join_key(prefix: &str, field: &str) -> String {
    if prefix.is_empty() { field.to_string() } else { format!("{prefix}.{field}") }
}

/// Bad input data: names the file and, where it applies, the row and column.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DataError {
    /// A value that is not a finite number (NaN, inf, unparsable).
    #[error("{}: row {row}, column {column}: {message}", file.display())]
    BadValue {
        /// The file.
        file: PathBuf,
        /// 1-based row (for rasters: the cell row).
        row: usize,
        /// 1-based column (for rasters: the cell column, or `band`).
        column: String,
        /// What is wrong.
        message: String,
    },
    /// The data has the wrong shape (dims, width, band count).
    #[error("{}: {message}", file.display())]
    Shape {
        /// The file.
        file: PathBuf,
        /// What was expected and found.
        message: String,
    },
    /// The file cannot be read or decoded.
    #[error("{}: {message}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// The underlying error.
        message: String,
    },
}

/// A plugin failed at run time (not a config problem).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PluginError {
    /// The plugin cannot work with what it was given; the message says why.
    #[error("{plugin}: {message}")]
    Failed {
        /// Plugin kind.
        plugin: String,
        /// What went wrong.
        message: String,
    },
    /// A precondition that depends on the data (e.g. `qbb` needs a non-empty
    /// training set, or `k` exceeds the number of samples).
    #[error("{plugin}: {message}")]
    Precondition {
        /// Plugin kind.
        plugin: String,
        /// The unmet requirement and the actual values.
        message: String,
    },
}

impl PluginError {
    /// Shorthand for [`PluginError::Failed`].
    pub fn failed(plugin: &str, message: impl Into<String>) -> Self {
        PluginError::Failed { plugin: plugin.to_string(), message: message.into() }
    }
    /// Shorthand for [`PluginError::Precondition`].
    pub fn precondition(plugin: &str, message: impl Into<String>) -> Self {
        PluginError::Precondition { plugin: plugin.to_string(), message: message.into() }
    }
}

/// Registry mistakes (programming errors of a plugin author).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RegistryError {
    /// The same `kind` registered twice in one role.
    #[error("{role} kind \"{kind}\" is registered twice")]
    Duplicate {
        /// Plugin role.
        role: String,
        /// The kind.
        kind: String,
    },
    /// A kind that is not kebab-case.
    #[error("{role} kind \"{kind}\" must be kebab-case (a-z, 0-9 and '-')")]
    BadName {
        /// Plugin role.
        role: String,
        /// The kind.
        kind: String,
    },
    /// The same domain added twice.
    #[error("domain \"{domain}\" is added twice")]
    DuplicateDomain {
        /// The domain's name.
        domain: String,
    },
    /// Plugins registered for a domain the registry does not have.
    #[error("domain \"{domain}\" is not in the registry; add it with `Registry::add_domain` before its plugins")]
    NoDomain {
        /// The domain's name.
        domain: String,
    },
    /// A domain's tool table that is missing or holds other plugins.
    #[error("the {domain} domain has no tool table \"{key}\" of this plugin type")]
    NoTool {
        /// The domain's name.
        domain: String,
        /// The tool table's config key.
        key: String,
    },
    /// A registry table ([`Registry::add_table`](crate::registry::Registry::add_table)) that is missing or holds other plugins.
    #[error(
        "the registry has no table \"{key}\" of this plugin type; add it with `Registry::add_table` before its plugins"
    )]
    NoTable {
        /// The table's key.
        key: String,
    },
}

/// Any error of an experiment run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// See [`ConfigError`].
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// See [`DataError`].
    #[error(transparent)]
    Data(#[from] DataError),
    /// See [`PluginError`].
    #[error(transparent)]
    Plugin(#[from] PluginError),
    /// File system problem while writing outputs.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path being written or read.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Figure rendering failed.
    #[error("rendering {name}: {message}")]
    Render {
        /// The figure.
        name: String,
        /// What the backend said.
        message: String,
    },
}

impl Error {
    /// The process exit code for this error: 2 for config/usage, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Config(_) => 2,
            _ => 1,
        }
    }

    /// Wraps an I/O error with its path.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
}

/// Result alias of the framework.
pub type Result<T, E = Error> = std::result::Result<T, E>;
