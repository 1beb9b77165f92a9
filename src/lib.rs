//! # alfd
//!
//! The `alfd` command line and the registry of built-in plugins.
//!
//! A researcher's own crate can add plugins without editing alfd: build the
//! built-in registry, register more kinds into it, and hand it to
//! [`cli::main_with`], which is the very command line `alfd` runs:
//!
//! ```no_run
//! fn main() -> std::process::ExitCode {
//!     let mut registry = match alfd::builtin_registry() {
//!         Ok(r) => r,
//!         Err(e) => { eprintln!("{e}"); return std::process::ExitCode::from(1); }
//!     };
//!     // registry.domain_mut::<alfd::nav::Navigation>()?.strategies.add("my-strategy", "...", |p: MyParams, _| Ok(Box::new(My::new(p))))?;
//!     alfd::cli::main_with(registry)
//! }
//! ```
//!
//! `examples/custom_strategy.rs` is a complete example, and `docs/plugins.md`
//! the guide.

pub mod cli;
mod shard_cli;

use alfd_framework::error::RegistryError;
use alfd_framework::registry::{DomainDefaults, Registry};
use alfd_nav::Navigation;
use alfd_skill::Skill;

pub use alfd_framework as framework;
pub use alfd_nav as nav;
pub use alfd_skill as skill;
pub use alfd_strategies as strategies;

/// Every built-in plugin: the navigation and skill domains with their
/// default kinds, then learners and planners, strategies and density
/// models, worlds, simulated and external oracles, and evaluators.
pub fn builtin_registry() -> Result<Registry, RegistryError> {
    let mut registry = Registry::new();
    registry.add_domain(Navigation::domain_plugins(
        DomainDefaults { oracle: "optimal-expert", learner: "learch", evaluator: "navigation-metrics" },
        "dijkstra",
    ))?;
    registry.add_domain(Skill::domain_plugins(DomainDefaults {
        oracle: "simulated-teacher",
        learner: "dba",
        evaluator: "skill-metrics",
    }))?;
    alfd_learners::register(&mut registry)?;
    alfd_strategies::register(&mut registry)?;
    alfd_worlds::register(&mut registry)?;
    alfd_teach::register(&mut registry)?;
    Ok(registry)
}

/// The plugin guide (`docs/plugins.md`), compiled as a doctest so its code
/// cannot drift from the API.
#[doc = include_str!("../docs/plugins.md")]
#[cfg(doctest)]
pub struct PluginGuide;
