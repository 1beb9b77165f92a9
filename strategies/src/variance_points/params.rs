//! Parameters of the `variance-points` strategy.

use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};

alfd_framework::params! {
    /// Parameters of [`super::VariancePoints`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct VariancePointsParams {
        /// windows the across-demonstration variance is averaged over (s), > 0
        pub window_s: f64 = 0.5,
        /// windows to pick (highest variance); 0 = as many as change-point finds with window_s
        #[max = 10_000]
        pub n_points: usize = 0,
        /// Sakoe-Chiba band of the DTW alignments: 0 = none; in (0, 1) a fraction; >= 1 a radius in samples
        pub band: f64 = 0.0,
        /// boundaries closer than this to the previous one or to the motion's end are dropped (s)
        pub min_segment_s: f64 = 0.2,
        /// stream design: a segment's label query scores its demonstrations' aligned variance (spread) or a
        /// uniform random draw (random); a confirmed segment scores 0
        pub stream_score: crate::segment_loop::SegmentScore = Default::default(),
    }
}

impl Params for VariancePointsParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::positive("window_s", self.window_s)?;
        check::non_negative("band", self.band)?;
        check::non_negative("min_segment_s", self.min_segment_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::params::ParamDocs;

    #[test]
    fn defaults_are_valid_and_documented() {
        VariancePointsParams::default().validate().unwrap();
        let table = toml::Table::try_from(VariancePointsParams::default()).unwrap();
        assert_eq!(table.len(), VariancePointsParams::DOCS.len());
    }

    #[test]
    fn each_rule_rejects() {
        let d = VariancePointsParams::default;
        let field = |p: VariancePointsParams| p.check().unwrap_err().field;
        assert_eq!(field(VariancePointsParams { window_s: 0.0, ..d() }), "window_s");
        assert_eq!(field(VariancePointsParams { window_s: f64::NAN, ..d() }), "window_s");
        assert_eq!(field(VariancePointsParams { n_points: 20_000, ..d() }), "n_points");
        assert_eq!(field(VariancePointsParams { band: -1.0, ..d() }), "band");
        assert_eq!(field(VariancePointsParams { band: f64::NAN, ..d() }), "band");
        assert_eq!(field(VariancePointsParams { min_segment_s: f64::NAN, ..d() }), "min_segment_s");
    }
}
