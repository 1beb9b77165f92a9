//! A researcher's own query strategy, added to alfd without editing alfd.
//!
//! `longest-plan` samples random start/goal pairs and asks for the ones whose
//! optimal path under the *current* learned costmap is longest: long routes
//! cross more terrain, so each demonstration covers more of the map. It is
//! registered into the built-in registry, and the very `alfd` command line
//! runs with it, so a TOML config selects it with `kind = "longest-plan"`:
//!
//! ```text
//! cargo run --release --features examples --example custom_strategy -- run examples/custom_strategy.toml
//! ```

use alfd::framework::error::RegistryError;
use alfd::nav::prelude::*;
use alfd::strategies::candidates::Candidates;
use alfd::strategies::pool::{Pool, PoolScore};
use std::process::ExitCode;

/// Asks for the candidate pairs whose planned path is longest. Only the score
/// is written here: drawing the candidates (keys `candidates`, `starts`,
/// `min_separation`, `selection`) and choosing the batch come with [`Pool`].
pub struct LongestPlan;

impl PoolScore for LongestPlan {
    fn name(&self) -> &'static str {
        "longest-plan"
    }

    fn score(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        pool: &[PathQuery],
        _rng: &mut StreamRng,
    ) -> Result<Vec<f64>, PluginError> {
        let plans = ctx.view.planner.plan_many(&ctx.model.cost, pool);
        Ok(plans.iter().map(|p| p.as_ref().map_or(0.0, |p| p.path.len() as f64)).collect())
    }
}

/// The built-in registry plus `longest-plan`.
pub fn registry() -> Result<Registry, RegistryError> {
    let mut registry = alfd::builtin_registry()?;
    registry.domain_mut::<alfd::nav::Navigation>()?.strategies.add(
        "longest-plan",
        "random pairs whose path under the current costmap is longest",
        |p: Candidates, ctx| Ok(Box::new(Pool::new(p, LongestPlan).map_err(|e| ConfigError::from_param(ctx.key, e))?)),
    )?;
    Ok(registry)
}

fn main() -> ExitCode {
    match registry() {
        Ok(r) => alfd::cli::main_with(r),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
