//! Parameters of [`super::QueryByBagging`].

use crate::candidates::{Aggregate, CandidateSpec, Hypothesis};
use crate::novelty::check_candidates;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};
use alfd_framework::query::SelectionRule;
use serde::{Deserialize, Serialize};

/// Parameters of query by bagging.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QbbParams {
    /// Bootstrap models in the committee (B).
    pub bags: usize,
    /// Measure disagreement on log-costs instead of costs.
    pub log_cost: bool,
    /// Random candidate pairs per round.
    pub candidates: usize,
    /// Distinct start cells the candidates share.
    pub starts: usize,
    /// Minimum start–goal separation in cells (0: the world's).
    pub min_separation: u32,
    /// Cost hypotheses each candidate is planned under.
    pub hypotheses: Vec<Hypothesis>,
    /// Aggregation of uncertainty along a plan.
    pub aggregate: Aggregate,
    /// How the batch is drawn.
    pub selection: SelectionRule,
}

impl Default for QbbParams {
    fn default() -> Self {
        Self {
            bags: 10,
            log_cost: false,
            candidates: 500,
            starts: 25,
            min_separation: 0,
            hypotheses: vec![Hypothesis::Current, Hypothesis::Initial],
            aggregate: Aggregate::Sum,
            selection: SelectionRule::Proportional,
        }
    }
}

impl QbbParams {
    /// The candidate part.
    pub fn candidate_spec(&self) -> CandidateSpec {
        CandidateSpec {
            candidates: self.candidates,
            starts: self.starts,
            min_separation: self.min_separation,
            hypotheses: self.hypotheses.clone(),
            aggregate: self.aggregate,
        }
    }
}

impl Params for QbbParams {
    const DOCS: &'static [(&'static str, &'static str)] = &[
        ("bags", "bootstrap learners in the committee (>= 2)"),
        ("log_cost", "measure the committee's variance on log-costs instead of costs"),
        ("candidates", "random candidate start/goal pairs scored per round"),
        ("starts", "distinct start cells the candidates share (one one-to-all search each)"),
        ("min_separation", "minimum start-goal distance in cells; 0 = the world's min_separation"),
        ("hypotheses", "cost hypotheses candidates are planned under: \"current\" and/or \"initial\""),
        ("aggregate", "uncertainty along a plan: \"sum\", \"mean\" or \"max\""),
        ("selection", "\"proportional\" (random, probability proportional to score) or \"greedy\" (top scores)"),
    ];

    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("bags", self.bags, 2)?;
        check_candidates(self.candidates, self.starts, &self.hypotheses)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        QbbParams::default().validate().unwrap();
    }

    #[test]
    fn rejects_one_bag() {
        assert_eq!(QbbParams { bags: 1, ..Default::default() }.validate().unwrap_err().field, "bags");
    }

    #[test]
    fn rejects_bad_candidates() {
        assert_eq!(QbbParams { candidates: 0, ..Default::default() }.validate().unwrap_err().field, "candidates");
    }
}
