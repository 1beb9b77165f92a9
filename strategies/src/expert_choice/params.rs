//! Parameters of [`super::ExpertChoice`].

use alfd_framework::config::PluginSpec;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};
use serde::{Deserialize, Serialize};

/// Parameters of the expert-choice baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExpertChoiceParams {
    /// Number of familiar landmarks the routes run between (≥ 2).
    pub landmarks: usize,
    /// Consecutive variations of one route before moving to the next (≥ 1).
    pub repeats: usize,
    /// Maximum endpoint variation, in cells (Chebyshev).
    pub jitter: u32,
    /// Share of candidate cells considered familiar, in (0, 1].
    pub familiar_fraction: f64,
    /// Random cells the familiarity density is fitted on.
    pub fit_cells: usize,
    /// Random candidate cells landmarks are chosen from.
    pub candidates: usize,
    /// The density model judging familiarity.
    pub familiarity: PluginSpec,
}

impl Default for ExpertChoiceParams {
    fn default() -> Self {
        let mut familiarity = PluginSpec::of_kind("pca-kmeans").table().clone();
        familiarity.insert("clusters".into(), toml::Value::Integer(8));
        Self {
            landmarks: 4,
            repeats: 1,
            jitter: 6,
            familiar_fraction: 0.5,
            fit_cells: 20_000,
            candidates: 4_000,
            familiarity: PluginSpec::from_table(familiarity),
        }
    }
}

impl Params for ExpertChoiceParams {
    const DOCS: &'static [(&'static str, &'static str)] = &[
        ("landmarks", "number of familiar landmarks routes run between (>= 2)"),
        ("repeats", "consecutive variations of one route before the next (>= 1)"),
        ("jitter", "maximum endpoint variation in cells"),
        ("familiar_fraction", "share of candidate cells counted as familiar, in (0, 1]"),
        ("fit_cells", "random cells the familiarity density is fitted on"),
        ("candidates", "random candidate cells landmarks are chosen from"),
        ("familiarity", "density model judging familiarity (a density plugin table)"),
    ];

    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("landmarks", self.landmarks, 2)?;
        check::at_least("repeats", self.repeats, 1)?;
        check::in_half_open("familiar_fraction", self.familiar_fraction, 0.0, 1.0)?;
        check::at_least("fit_cells", self.fit_cells, 10)?;
        check::at_least("candidates", self.candidates, self.landmarks)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        ExpertChoiceParams::default().validate().unwrap();
    }

    #[test]
    fn rejects_one_landmark() {
        let e = ExpertChoiceParams { landmarks: 1, ..Default::default() }.validate().unwrap_err();
        assert_eq!(e.field, "landmarks");
    }

    #[test]
    fn rejects_zero_repeats() {
        let e = ExpertChoiceParams { repeats: 0, ..Default::default() }.validate().unwrap_err();
        assert_eq!(e.field, "repeats");
    }

    #[test]
    fn rejects_bad_fraction() {
        for f in [0.0, 1.5, f64::NAN] {
            let e = ExpertChoiceParams { familiar_fraction: f, ..Default::default() }.validate().unwrap_err();
            assert_eq!(e.field, "familiar_fraction");
        }
    }

    #[test]
    fn rejects_tiny_fit_and_candidates() {
        assert_eq!(
            ExpertChoiceParams { fit_cells: 1, ..Default::default() }.validate().unwrap_err().field,
            "fit_cells"
        );
        assert_eq!(
            ExpertChoiceParams { candidates: 1, ..Default::default() }.validate().unwrap_err().field,
            "candidates"
        );
    }
}
