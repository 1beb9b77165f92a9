//! Parameters of the `dba` learner.

use super::average::DbaInit;
use super::smooth::Edge;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};
use serde::{Deserialize, Serialize};

/// Parameters of [`super::DbaSkill`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DbaParams {
    /// Sakoe–Chiba band: 0 = none; in (0, 1) a fraction of the longer
    /// sequence; ≥ 1 a radius in samples.
    pub band: f64,
    /// Initial average: `medoid`, `first` or `longest`.
    pub init: DbaInit,
    /// Maximum DBA iterations (≥ 1).
    pub max_iter: usize,
    /// Stop when the summed squared DTW falls by at most this fraction in
    /// one iteration; 0 = always run `max_iter`.
    pub tolerance: f64,
    /// Gaussian smoothing σ of the average (s); 0 = off.
    pub smoothing_s: f64,
    /// What fills the smoothing window at the ends: `point-reflect` or `renormalise`.
    pub smoothing_edge: Edge,
    /// Blend time at each seam of a spliced correction (s): fade-in inside
    /// the segment at its start, fade-out of the end gap after it.
    pub blend_s: f64,
}

impl Default for DbaParams {
    fn default() -> Self {
        Self {
            band: 0.0,
            init: DbaInit::Medoid,
            max_iter: 20,
            tolerance: 1e-4,
            smoothing_s: 0.1,
            smoothing_edge: Edge::PointReflect,
            blend_s: 0.2,
        }
    }
}

impl Params for DbaParams {
    const DOCS: &'static [(&'static str, &'static str)] = &[
        ("band", "Sakoe-Chiba band: 0 = none; in (0, 1) a fraction of the longer sequence; >= 1 a radius in samples"),
        ("init", "initial average: medoid (least summed squared DTW to the others), first, or longest"),
        ("max_iter", "maximum DBA iterations (align all, then move each average sample to its barycentre), >= 1"),
        ("tolerance", "stop when the summed squared DTW falls by at most this fraction in an iteration; 0 = never"),
        ("smoothing_s", "Gaussian smoothing sigma of the average, in seconds; 0 = off"),
        ("smoothing_edge", "window fill at the ends: point-reflect (keeps endpoints and slopes) or renormalise"),
        (
            "blend_s",
            "cosine blend time at each seam of a spliced correction (in at the start, gap fading out after the end), s",
        ),
    ];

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

    fn field_of(p: DbaParams) -> String {
        p.validate().unwrap_err().field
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
        let p: DbaParams = toml::from_str("init = 'longest'\nsmoothing_edge = 'renormalise'\nband = 0.1").unwrap();
        assert_eq!((p.init, p.smoothing_edge, p.band), (DbaInit::Longest, Edge::Renormalise, 0.1));
        assert!(toml::from_str::<DbaParams>("init = 'mean'").is_err());
        assert!(toml::from_str::<DbaParams>("bands = 3").is_err());
    }
}
