//! Parameters of the `change-point` strategy.

use super::detect::Combine;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};

alfd_framework::params! {
    /// Parameters of [`super::ChangePointQueries`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct ChangePointParams {
        /// window of the second-derivative standard deviation (s), > 0; the thesis uses 0.5
        pub window_s: f64 = 0.5,
        /// norm (window score = sqrt of the summed per-joint variances, above its mean) or any (per joint, union)
        pub combine: Combine = Combine::Norm,
        /// boundaries closer than this to the previous one or to the motion's end are dropped (s)
        pub min_segment_s: f64 = 0.2,
        /// stream design: a segment's label query scores its demonstrations' aligned variance (spread) or a
        /// uniform random draw (random); a confirmed segment scores 0
        pub stream_score: crate::segment_loop::SegmentScore = Default::default(),
    }
}

impl Params for ChangePointParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::positive("window_s", self.window_s)?;
        check::non_negative("min_segment_s", self.min_segment_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::params::ParamDocs;

    #[test]
    fn defaults_are_valid_and_documented() {
        ChangePointParams::default().validate().unwrap();
        let table = toml::Table::try_from(ChangePointParams::default()).unwrap();
        assert_eq!(table.len(), ChangePointParams::DOCS.len());
        for key in table.keys() {
            assert!(ChangePointParams::DOCS.iter().any(|(k, _)| k == key), "{key}");
        }
    }

    #[test]
    fn each_rule_rejects() {
        let d = ChangePointParams::default;
        for w in [0.0, -0.5, f64::NAN, f64::INFINITY] {
            assert_eq!(ChangePointParams { window_s: w, ..d() }.validate().unwrap_err().field, "window_s");
        }
        for m in [-0.1, f64::NAN] {
            assert_eq!(ChangePointParams { min_segment_s: m, ..d() }.validate().unwrap_err().field, "min_segment_s");
        }
        let p: ChangePointParams = toml::from_str("combine = 'any'").unwrap();
        assert_eq!(p.combine, Combine::Any);
        assert!(toml::from_str::<ChangePointParams>("window = 0.5").is_err());
    }
}
