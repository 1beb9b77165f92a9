//! Parameters of the `dba` learner.

use super::average::DbaInit;
use super::smooth::Edge;
use super::timing::DbaTiming;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};

alfd_framework::params! {
    /// Parameters of [`super::DbaSkill`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct DbaParams {
        /// Sakoe-Chiba band: 0 = none; in (0, 1) a fraction of the longer sequence; >= 1 a radius in samples
        pub band: f64 = 0.0,
        /// initial average: medoid (least summed squared DTW to the others), first, or longest
        pub init: DbaInit = DbaInit::Medoid,
        /// maximum DBA iterations (align all, then move each average sample to its barycentre), >= 1
        #[max = 10_000]
        pub max_iter: usize = 20,
        /// stop when the summed squared DTW falls by at most this fraction in an iteration; 0 = never
        pub tolerance: f64 = 1e-4,
        /// time axis of the average: aligned (mean time of the demonstration samples aligned to each average
        /// sample, resampled at rate_hz) or initial (the initial sequence's clock)
        pub timing: DbaTiming = DbaTiming::Aligned,
        /// Gaussian smoothing sigma of the average, in seconds; 0 = off
        pub smoothing_s: f64 = 0.1,
        /// window fill at the ends: point-reflect (keeps endpoints and slopes) or renormalise
        pub smoothing_edge: Edge = Edge::PointReflect,
        /// cosine blend time at each seam of a spliced correction (in at the start, gap fading out after the end),
        /// s
        pub blend_s: f64 = 0.2,
    }
}

impl Params for DbaParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::non_negative("band", self.band)?;
        check::at_least("max_iter", self.max_iter, 1)?;
        check::in_range("tolerance", self.tolerance, 0.0, 1.0)?;
        check::non_negative("smoothing_s", self.smoothing_s)?;
        check::non_negative("blend_s", self.blend_s)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::params::ParamDocs;

    fn field_of(p: DbaParams) -> String {
        p.check().unwrap_err().field
    }

    #[test]
    fn defaults_are_valid_and_documented() {
        DbaParams::default().validate().unwrap();
        let table = toml::Table::try_from(DbaParams::default()).unwrap();
        for key in table.keys() {
            assert!(DbaParams::DOCS.iter().any(|(k, _)| k == key), "{key} undocumented");
        }
        assert_eq!(table.len(), DbaParams::DOCS.len());
    }

    #[test]
    fn each_rule_rejects() {
        let d = DbaParams::default;
        assert_eq!(field_of(DbaParams { band: -1.0, ..d() }), "band");
        assert_eq!(field_of(DbaParams { band: f64::NAN, ..d() }), "band");
        assert_eq!(field_of(DbaParams { max_iter: 0, ..d() }), "max_iter");
        assert_eq!(field_of(DbaParams { tolerance: -1e-3, ..d() }), "tolerance");
        assert_eq!(field_of(DbaParams { tolerance: f64::NAN, ..d() }), "tolerance");
        assert_eq!(field_of(DbaParams { smoothing_s: -0.1, ..d() }), "smoothing_s");
        assert_eq!(field_of(DbaParams { smoothing_s: f64::INFINITY, ..d() }), "smoothing_s");
        assert_eq!(field_of(DbaParams { blend_s: f64::NAN, ..d() }), "blend_s");
    }

    #[test]
    fn parses_names_and_rejects_unknowns() {
        let p: DbaParams =
            toml::from_str("init = 'longest'\nsmoothing_edge = 'renormalise'\nband = 0.1\ntiming = 'initial'").unwrap();
        assert_eq!(
            (p.init, p.smoothing_edge, p.band, p.timing),
            (DbaInit::Longest, Edge::Renormalise, 0.1, DbaTiming::Initial)
        );
        assert!(toml::from_str::<DbaParams>("timing = 'medoid'").is_err());
        assert!(toml::from_str::<DbaParams>("init = 'mean'").is_err());
        assert!(toml::from_str::<DbaParams>("bands = 3").is_err());
    }
}
