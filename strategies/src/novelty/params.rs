//! Parameters of [`super::Novelty`].

use crate::candidates::{AlongPlans, Candidates};
use alfd_framework::config::PluginSpec;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};

alfd_framework::params! {
    /// Parameters of the novelty strategy.
    #[derive(Debug, Clone, PartialEq)]
    pub struct NoveltyParams {
        #[flatten]
        /// the candidate pairs and how the batch is drawn from them
        pub pool: Candidates = Candidates::default(),
        #[flatten]
        /// how novelty is planned and aggregated along each candidate
        pub along: AlongPlans = AlongPlans::default(),
        /// density model fitted on the features the learner met in training (a density plugin table)
        pub density: PluginSpec = PluginSpec::of_kind("pca-kmeans"),
        /// random map cells the density is fitted on when the training set is empty, at least 10
        #[max = 10_000_000]
        pub seed_cells: usize = 20_000,
        /// cap on the encountered feature vectors passed to the density (random subsample), at least 10
        #[max = 10_000_000]
        pub max_fit_vectors: usize = 200_000,
        /// standardise each band with the map's mean and std before the density (the bands come in unlike units)
        pub standardize: bool = true,
    }
}

impl Params for NoveltyParams {
    fn validate(&self) -> Result<(), ParamError> {
        self.pool.validate()?;
        self.along.validate()?;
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
        let p = NoveltyParams { pool: Candidates { candidates: 0, ..Default::default() }, ..Default::default() };
        assert_eq!(p.validate().unwrap_err().field, "candidates");
    }

    #[test]
    fn rejects_more_starts_than_candidates() {
        let p = NoveltyParams {
            pool: Candidates { candidates: 10, starts: 11, ..Default::default() },
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().field, "starts");
    }

    #[test]
    fn rejects_empty_hypotheses() {
        let p = NoveltyParams { along: AlongPlans { hypotheses: vec![], ..Default::default() }, ..Default::default() };
        assert_eq!(p.validate().unwrap_err().field, "hypotheses");
    }

    #[test]
    fn rejects_tiny_fit_sets() {
        assert_eq!(NoveltyParams { seed_cells: 1, ..Default::default() }.validate().unwrap_err().field, "seed_cells");
        let p = NoveltyParams { max_fit_vectors: 1, ..Default::default() };
        assert_eq!(p.validate().unwrap_err().field, "max_fit_vectors");
    }
}
