//! Parameters of [`super::PlanDivergence`].

use crate::candidates::Candidates;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};
use alfd_framework::query::SelectionRule;
use serde::{Deserialize, Serialize};

/// How the lower and upper cost bounds are formed from the committee.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Bounds {
    /// exp(mean ± k·std) of the committee's log-costs (always positive).
    #[default]
    Std,
    /// The observed minimum and maximum cost of the committee per cell.
    MinMax,
}

/// How the disagreement of the two plans is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DivergenceScore {
    /// Share of the cells of one plan farther than `tolerance` cells from the
    /// other plan (the larger of the two directions), in [0, 1].
    #[default]
    Path,
    /// Relative extra cost of each bound's plan under the other bound (the
    /// larger of the two), ≥ 0.
    Cost,
}

alfd_framework::params! {
    /// Parameters of plan divergence.
    #[derive(Debug, Clone, PartialEq)]
    pub struct PlanDivergenceParams {
        #[flatten]
        /// the candidate pairs and how the batch is drawn from them (default: greedy, the top divergence)
        pub pool: Candidates = Candidates { selection: SelectionRule::Greedy, ..Candidates::default() },
        /// bootstrap learners in the committee (B), at least 2
        #[max = 1_000]
        pub bags: usize = 10,
        /// "std": exp(mean +- k std) of the committee's log-costs; "min-max": observed extremes
        pub bounds: Bounds = Bounds::Std,
        /// k of the mean +- k std bounds (> 0)
        pub k: f64 = 1.0,
        /// "path": share of cells farther than `tolerance` from the other plan; "cost": relative extra cost
        pub score: DivergenceScore = DivergenceScore::Path,
        /// cells a plan may stray from the other before it counts as different
        #[max = 100_000]
        pub tolerance: u32 = 2,
    }
}

impl Params for PlanDivergenceParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("bags", self.bags, 2)?;
        check::positive("k", self.k)?;
        self.pool.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        PlanDivergenceParams::default().validate().unwrap();
    }

    #[test]
    fn rejects_one_bag() {
        assert_eq!(PlanDivergenceParams { bags: 1, ..Default::default() }.validate().unwrap_err().field, "bags");
    }

    #[test]
    fn rejects_non_positive_k() {
        for k in [0.0, -1.0, f64::NAN] {
            assert_eq!(PlanDivergenceParams { k, ..Default::default() }.validate().unwrap_err().field, "k");
        }
    }
}
