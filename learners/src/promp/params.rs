//! Parameters of the `promp` learner.

use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};

alfd_framework::params! {
    /// Parameters of [`super::PrompSkill`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct PrompParams {
        /// Gaussian basis functions per dimension, spread evenly over the phase [0, 1], at least 2
        #[max = 500]
        pub basis: usize = 30,
        /// width (standard deviation) of each basis function, in units of the spacing between centres, in (0, 10]
        pub width: f64 = 1.0,
        /// ridge penalty of each demonstration's weight fit, per sample (lambda = ridge x samples), > 0
        pub ridge: f64 = 1e-6,
        /// prior standard deviation added to every weight's variance (ridge on the covariance), rad, > 0
        pub prior_std: f64 = 0.05,
        /// observation noise of a correction's samples when the ProMP is conditioned on them, rad, > 0
        pub obs_std: f64 = 0.005,
    }
}

impl Params for PrompParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("basis", self.basis, 2)?;
        check::in_half_open("width", self.width, 0.0, 10.0)?;
        check::positive("ridge", self.ridge)?;
        check::positive("prior_std", self.prior_std)?;
        check::positive("obs_std", self.obs_std)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::params::ParamDocs;

    fn field_of(p: PrompParams) -> String {
        p.check().expect_err("must be rejected").field
    }

    #[test]
    fn defaults_are_valid_and_documented() {
        PrompParams::default().validate().unwrap();
        let t = toml::Table::try_from(PrompParams::default()).unwrap();
        for k in t.keys() {
            assert!(PrompParams::DOCS.iter().any(|(f, _)| f == k), "{k} undocumented");
        }
        assert_eq!(t.len(), PrompParams::DOCS.len());
    }

    #[test]
    fn each_rule_rejects() {
        let d = PrompParams::default;
        assert_eq!(field_of(PrompParams { basis: 1, ..d() }), "basis");
        assert_eq!(field_of(PrompParams { basis: 501, ..d() }), "basis");
        assert_eq!(field_of(PrompParams { width: 0.0, ..d() }), "width");
        assert_eq!(field_of(PrompParams { width: 11.0, ..d() }), "width");
        assert_eq!(field_of(PrompParams { width: f64::NAN, ..d() }), "width");
        assert_eq!(field_of(PrompParams { ridge: 0.0, ..d() }), "ridge");
        assert_eq!(field_of(PrompParams { ridge: f64::NAN, ..d() }), "ridge");
        assert_eq!(field_of(PrompParams { prior_std: -1.0, ..d() }), "prior_std");
        assert_eq!(field_of(PrompParams { obs_std: 0.0, ..d() }), "obs_std");
        assert_eq!(field_of(PrompParams { obs_std: f64::INFINITY, ..d() }), "obs_std");
    }

    #[test]
    fn rejects_unknown_keys() {
        assert!(toml::from_str::<PrompParams>("bases = 3").is_err());
        assert_eq!(toml::from_str::<PrompParams>("basis = 12").unwrap().basis, 12);
    }
}
