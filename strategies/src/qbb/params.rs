//! Parameters of [`super::QueryByBagging`].

use crate::candidates::{AlongPlans, Candidates};
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};

alfd_framework::params! {
    /// Parameters of query by bagging.
    #[derive(Debug, Clone, PartialEq)]
    pub struct QbbParams {
        #[flatten]
        /// the candidate pairs and how the batch is drawn from them
        pub pool: Candidates = Candidates::default(),
        #[flatten]
        /// how uncertainty is planned and aggregated along each candidate
        pub along: AlongPlans = AlongPlans::default(),
        /// bootstrap learners in the committee (B), at least 2
        #[max = 1_000]
        pub bags: usize = 10,
        /// measure the committee's variance on log-costs instead of costs
        pub log_cost: bool = false,
    }
}

impl Params for QbbParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("bags", self.bags, 2)?;
        self.pool.validate()?;
        self.along.validate()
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
        assert_eq!(
            QbbParams { pool: Candidates { candidates: 0, ..Default::default() }, ..Default::default() }
                .validate()
                .unwrap_err()
                .field,
            "candidates"
        );
    }
}
