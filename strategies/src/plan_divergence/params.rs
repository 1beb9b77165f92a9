//! Parameters of [`super::PlanDivergence`].

use crate::candidates::{Aggregate, CandidateSpec, Hypothesis};
use crate::novelty::check_candidates;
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

/// Parameters of plan divergence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlanDivergenceParams {
    /// Bootstrap learners in the committee (B).
    pub bags: usize,
    /// How the bounds are formed.
    pub bounds: Bounds,
    /// k of mean ± k·std.
    pub k: f64,
    /// How disagreement is scored.
    pub score: DivergenceScore,
    /// Cells a plan may stray from the other before it counts as different.
    pub tolerance: u32,
    /// Random candidate pairs per round.
    pub candidates: usize,
    /// Distinct start cells the candidates share.
    pub starts: usize,
    /// Minimum start–goal separation in cells (0: the world's).
    pub min_separation: u32,
    /// How the batch is drawn.
    pub selection: SelectionRule,
}

impl Default for PlanDivergenceParams {
    fn default() -> Self {
        Self {
            bags: 10,
            bounds: Bounds::Std,
            k: 1.0,
            score: DivergenceScore::Path,
            tolerance: 2,
            candidates: 500,
            starts: 25,
            min_separation: 0,
            selection: SelectionRule::Greedy,
        }
    }
}

impl PlanDivergenceParams {
    /// The candidate part (aggregation is unused: plans are compared whole).
    pub fn candidate_spec(&self) -> CandidateSpec {
        CandidateSpec {
            candidates: self.candidates,
            starts: self.starts,
            min_separation: self.min_separation,
            hypotheses: vec![Hypothesis::Current],
            aggregate: Aggregate::Sum,
        }
    }
}

impl Params for PlanDivergenceParams {
    const DOCS: &'static [(&'static str, &'static str)] = &[
        ("bags", "bootstrap learners in the committee (>= 2)"),
        ("bounds", "\"std\": exp(mean +- k std) of the committee's log-costs; \"min-max\": observed extremes"),
        ("k", "k of the mean +- k std bounds (> 0)"),
        (
            "score",
            "\"path\": share of cells farther than `tolerance` from the other plan; \"cost\": relative extra cost",
        ),
        ("tolerance", "cells a plan may stray from the other before it counts as different"),
        ("candidates", "random candidate start/goal pairs scored per round"),
        ("starts", "distinct start cells the candidates share (one one-to-all search each)"),
        ("min_separation", "minimum start-goal distance in cells; 0 = the world's min_separation"),
        ("selection", "\"greedy\" (top divergence) or \"proportional\""),
    ];

    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("bags", self.bags, 2)?;
        check::positive("k", self.k)?;
        check_candidates(self.candidates, self.starts, &[Hypothesis::Current])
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
