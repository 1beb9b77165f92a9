//! Parameters of [`super::MaxEntCostmap`].

use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};

/// Largest allowed `max_log_cost` (as LEARCH's): every cell cost stays far
/// from overflow even summed over a grid.
pub const MAX_LOG_COST: f64 = 50.0;

alfd_framework::params! {
    /// Parameters of maximum-entropy IRL (see the module docs for the algorithm).
    #[derive(Debug, Clone, PartialEq)]
    pub struct MaxEntParams {
        /// gradient (Adam) steps on the weights, at least 1
        #[max = 10_000]
        pub iterations: usize = 40,
        /// Adam step size, in log-cost per unit of a standardised feature (> 0)
        pub step: f64 = 0.1,
        /// constant cost of the initial hypothesis (the bias starts at its log), in [1e-6, 1e6]
        pub initial_cost: f64 = 1.0,
        /// walks at most ceil(horizon x Chebyshev start-goal distance) steps (and at least the demonstration's), in [1, 8]
        pub horizon: f64 = 1.5,
        /// L2 penalty on the feature weights (not the bias), per demonstration (>= 0)
        pub l2: f64 = 1e-3,
        /// log-cost kept within ln(initial_cost) +- max_log_cost, in (0, 50]
        pub max_log_cost: f64 = 8.0,
        /// plan the demonstrations under the final cost to report training_cost_ratio_last
        pub diagnostics: bool = true,
    }
}

impl Params for MaxEntParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("iterations", self.iterations, 1)?;
        check::positive("step", self.step)?;
        check::in_range("initial_cost", self.initial_cost, 1e-6, 1e6)?;
        check::in_range("horizon", self.horizon, 1.0, 8.0)?;
        check::non_negative("l2", self.l2)?;
        check::in_half_open("max_log_cost", self.max_log_cost, 0.0, MAX_LOG_COST)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::params::ParamDocs;

    fn field_of(p: MaxEntParams) -> String {
        p.check().expect_err("must be rejected").field
    }

    #[test]
    fn defaults_are_valid_and_documented() {
        MaxEntParams::default().validate().unwrap();
        let t = toml::Table::try_from(MaxEntParams::default()).unwrap();
        for k in t.keys() {
            assert!(MaxEntParams::DOCS.iter().any(|(f, _)| f == k), "{k} undocumented");
        }
        assert_eq!(t.len(), MaxEntParams::DOCS.len());
    }

    #[test]
    fn each_rule_rejects() {
        let d = MaxEntParams::default;
        assert_eq!(field_of(MaxEntParams { iterations: 0, ..d() }), "iterations");
        assert_eq!(field_of(MaxEntParams { iterations: 10_001, ..d() }), "iterations");
        assert_eq!(field_of(MaxEntParams { step: 0.0, ..d() }), "step");
        assert_eq!(field_of(MaxEntParams { step: f64::NAN, ..d() }), "step");
        assert_eq!(field_of(MaxEntParams { initial_cost: 0.0, ..d() }), "initial_cost");
        assert_eq!(field_of(MaxEntParams { initial_cost: 1e7, ..d() }), "initial_cost");
        assert_eq!(field_of(MaxEntParams { horizon: 0.5, ..d() }), "horizon");
        assert_eq!(field_of(MaxEntParams { horizon: 9.0, ..d() }), "horizon");
        assert_eq!(field_of(MaxEntParams { horizon: f64::NAN, ..d() }), "horizon");
        assert_eq!(field_of(MaxEntParams { l2: -1.0, ..d() }), "l2");
        assert_eq!(field_of(MaxEntParams { l2: f64::NAN, ..d() }), "l2");
        assert_eq!(field_of(MaxEntParams { max_log_cost: 0.0, ..d() }), "max_log_cost");
        assert_eq!(field_of(MaxEntParams { max_log_cost: 51.0, ..d() }), "max_log_cost");
    }

    #[test]
    fn rejects_unknown_keys() {
        assert!(toml::from_str::<MaxEntParams>("horizons = 2.0").is_err());
        let p: MaxEntParams = toml::from_str("horizon = 2.0").unwrap();
        assert_eq!(p.horizon, 2.0);
    }
}
