//! # alfd-framework
//!
//! The core of alfd, a framework for *active learning from demonstration*:
//! the learner chooses which demonstrations (or yes/no answers) to ask a
//! teacher for. This crate holds the extension points and everything that
//! is shared by the plugins:
//!
//! * one file per core trait: [`learner::Learner`], [`oracle::Oracle`],
//!   [`query::QueryStrategy`], [`density::DensityModel`] (plus
//!   [`world::World`] and [`evaluator::Evaluator`]), generic over a
//!   [`domain::Domain`] so every domain runs through one [`experiment`] loop;
//! * the TOML [`config`], the plugin [`registry`], [`metrics`], [`report`]s
//!   and [`figure`]s, seeded [`rng`] streams and [`error`] types.
//!
//! It knows no domain: navigation lives in `alfd-nav`, manipulation skills
//! in `alfd-skill` (each with a prelude that extends this one), and a user's
//! crate can add a third. Plugins live in `alfd-learners`,
//! `alfd-strategies` and `alfd-worlds`; the `alfd` crate wires them into the
//! command line.

pub mod answers;
pub mod bounds;
pub mod config;
pub mod density;
pub mod domain;
pub mod error;
pub mod evaluator;
pub mod experiment;
pub mod figure;
pub mod geotiff;
pub mod grid;
pub mod learner;
pub mod metrics;
pub mod npy;
pub mod oracle;
pub mod output;
pub mod params;
pub mod query;
pub mod registry;
pub mod report;
pub mod rng;
pub mod slurm;
pub mod stats;
pub mod stop;
pub mod suite;
pub mod sweep;
pub mod world;

/// The names most plugins need.
pub mod prelude {
    pub use crate::config::PluginSpec;
    pub use crate::density::{DensityModel, Samples};
    pub use crate::domain::{Answer, Dataset, Domain, Effort};
    pub use crate::error::{ConfigError, DataError, Error, ParamError, PluginError};
    pub use crate::evaluator::{Evaluator, EvaluatorFactory};
    pub use crate::figure::Figure;
    pub use crate::grid::{Cell, Grid, Shape};
    pub use crate::learner::Learner;
    pub use crate::metrics::{MetricInfo, MetricValue};
    pub use crate::oracle::{Asked, Given, Oracle, OracleFactory, Part};
    pub use crate::params::{NoParams, ParamDocs, Params, check};
    pub use crate::query::{QueryContext, QueryStrategy, SelectionRule};
    pub use crate::registry::{BuildContext, DomainDefaults, DomainPlugins, Entry, Registry};
    pub use crate::rng::{StreamRng, stream};
    pub use crate::stop::{StopContext, StopDecision, StopRule};
    pub use crate::world::{Scene, World};
}
