//! Parameters of [`super::Novelty`].

use crate::candidates::{Aggregate, CandidateSpec, Hypothesis};
use alfd_framework::config::PluginSpec;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};
use alfd_framework::query::SelectionRule;
use serde::{Deserialize, Serialize};

/// Parameters of the novelty strategy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoveltyParams {
    /// The density model (a density plugin table).
    pub density: PluginSpec,
    /// Random candidate pairs per round.
    pub candidates: usize,
    /// Distinct start cells the candidates share.
    pub starts: usize,
    /// Minimum start–goal separation in cells (0: the world's).
    pub min_separation: u32,
    /// Cost hypotheses each candidate is planned under.
    pub hypotheses: Vec<Hypothesis>,
    /// Aggregation of novelty along a plan.
    pub aggregate: Aggregate,
    /// How the batch is drawn from the scored candidates.
    pub selection: SelectionRule,
    /// Random map cells the density is fitted on when the training set is empty.
    pub seed_cells: usize,
    /// At most this many encountered feature vectors are passed to the density (random subsample).
    pub max_fit_vectors: usize,
    /// Standardise every band with the map's mean and standard deviation before the density sees it.
    pub standardize: bool,
}

impl Default for NoveltyParams {
    fn default() -> Self {
        Self {
            density: PluginSpec::of_kind("pca-kmeans"),
            candidates: 500,
            starts: 25,
            min_separation: 0,
            hypotheses: vec![Hypothesis::Current, Hypothesis::Initial],
            aggregate: Aggregate::Sum,
            selection: SelectionRule::Proportional,
            seed_cells: 20_000,
            max_fit_vectors: 200_000,
            standardize: true,
        }
    }
}

impl NoveltyParams {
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

/// Checks shared by the pool-based strategies' candidate fields.
pub(crate) fn check_candidates(candidates: usize, starts: usize, hypotheses: &[Hypothesis]) -> Result<(), ParamError> {
    check::at_least("candidates", candidates, 1)?;
    check::count_in("starts", starts, 1, candidates)?;
    if hypotheses.is_empty() {
        return Err(ParamError::new("hypotheses", "[]", "a non-empty list of \"current\" and/or \"initial\""));
    }
    Ok(())
}

impl Params for NoveltyParams {
    const DOCS: &'static [(&'static str, &'static str)] = &[
        ("density", "density model fitted on the features the learner met in training (a density plugin table)"),
        ("candidates", "random candidate start/goal pairs scored per round"),
        ("starts", "distinct start cells the candidates share (one one-to-all search each)"),
        ("min_separation", "minimum start-goal distance in cells; 0 = the world's min_separation"),
        ("hypotheses", "cost hypotheses candidates are planned under: \"current\" and/or \"initial\""),
        ("aggregate", "novelty along a plan: \"sum\", \"mean\" or \"max\""),
        ("selection", "\"proportional\" (random, probability proportional to score) or \"greedy\" (top scores)"),
        ("seed_cells", "random map cells the density is fitted on when the training set is empty"),
        ("max_fit_vectors", "cap on encountered feature vectors passed to the density (random subsample)"),
        ("standardize", "standardise each band with the map's mean and std before the density (bands in unlike units)"),
    ];

    fn validate(&self) -> Result<(), ParamError> {
        check_candidates(self.candidates, self.starts, &self.hypotheses)?;
        check::at_least("seed_cells", self.seed_cells, 10)?;
        check::at_least("max_fit_vectors", self.max_fit_vectors, 10)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        NoveltyParams::default().validate().unwrap();
    }

    #[test]
    fn rejects_zero_candidates() {
        let p = NoveltyParams { candidates: 0, ..Default::default() };
        assert_eq!(p.validate().unwrap_err().field, "candidates");
    }

    #[test]
    fn rejects_more_starts_than_candidates() {
        let p = NoveltyParams { candidates: 10, starts: 11, ..Default::default() };
        assert_eq!(p.validate().unwrap_err().field, "starts");
    }

    #[test]
    fn rejects_empty_hypotheses() {
        let p = NoveltyParams { hypotheses: vec![], ..Default::default() };
        assert_eq!(p.validate().unwrap_err().field, "hypotheses");
    }

    #[test]
    fn rejects_tiny_fit_sets() {
        assert_eq!(NoveltyParams { seed_cells: 1, ..Default::default() }.validate().unwrap_err().field, "seed_cells");
        let p = NoveltyParams { max_fit_vectors: 1, ..Default::default() };
        assert_eq!(p.validate().unwrap_err().field, "max_fit_vectors");
    }
}
