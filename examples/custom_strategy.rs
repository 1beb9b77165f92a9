//! A researcher's own query strategy, added to alfd without editing alfd.
//!
//! `longest-plan` samples random start/goal pairs and asks for the ones whose
//! optimal path under the *current* learned costmap is longest: long routes
//! cross more terrain, so each demonstration covers more of the map. It is
//! registered into the built-in registry, and the very `alfd` command line
//! runs with it, so a TOML config selects it with `kind = "longest-plan"`:
//!
//! ```text
//! cargo run --release --example custom_strategy -- run examples/custom_strategy.toml
//! ```

use alfd::framework::error::RegistryError;
use alfd::nav::prelude::*;
use std::process::ExitCode;

alfd::framework::params! {
    /// Parameters of [`LongestPlan`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct LongestPlanParams {
        /// random candidate pairs scored per round
        #[max = 100_000]
        pub candidates: usize = 64,
    }
}

impl Params for LongestPlanParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("candidates", self.candidates, 1)
    }
}

/// Asks for the candidate pairs with the longest planned path.
pub struct LongestPlan {
    params: LongestPlanParams,
}

impl QueryStrategy<Navigation> for LongestPlan {
    fn name(&self) -> &'static str {
        "longest-plan"
    }

    fn select(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        budget: usize,
        rng: &mut StreamRng,
    ) -> Result<Vec<PathQuery>, PluginError> {
        let pool: Vec<PathQuery> = (0..self.params.candidates).map(|_| ctx.view.random_query(0, rng)).collect();
        let plans = ctx.view.planner.plan_many(&ctx.model.cost, &pool);
        let scores: Vec<f64> = plans.iter().map(|p| p.as_ref().map_or(0.0, |p| p.path.len() as f64)).collect();
        Ok(alfd::framework::query::top_k(&scores, budget).into_iter().map(|i| pool[i]).collect())
    }
}

/// The built-in registry plus `longest-plan`.
pub fn registry() -> Result<Registry, RegistryError> {
    let mut registry = alfd::builtin_registry()?;
    registry.domain_mut::<alfd::nav::Navigation>()?.strategies.add(
        "longest-plan",
        "random pairs whose path under the current costmap is longest",
        |p: LongestPlanParams, _| Ok(Box::new(LongestPlan { params: p })),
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
