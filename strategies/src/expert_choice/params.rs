//! Parameters of [`super::ExpertChoice`].

use alfd_framework::config::PluginSpec;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};
use serde::{Deserialize, Serialize};

alfd_framework::params! {
    /// Parameters of the expert-choice baseline.
    #[derive(Debug, Clone, PartialEq)]
    pub struct ExpertChoiceParams {
        /// number of familiar landmarks routes run between (>= 2)
        #[max = 1_000]
        pub landmarks: usize = 4,
        /// consecutive variations of one route before the next (>= 1)
        #[max = 1_000]
        pub repeats: usize = 1,
        /// maximum endpoint variation in cells (Chebyshev)
        #[max = 100_000]
        pub jitter: u32 = 6,
        /// share of candidate cells counted as familiar, in (0, 1]
        pub familiar_fraction: f64 = 0.5,
        /// random cells the familiarity density is fitted on
        #[max = 10_000_000]
        pub fit_cells: usize = 20_000,
        /// random candidate cells landmarks are chosen from (>= landmarks)
        #[max = 10_000_000]
        pub candidates: usize = 4_000,
        /// density model judging familiarity (a density plugin table)
        pub familiarity: PluginSpec = {
            let mut familiarity = PluginSpec::of_kind("pca-kmeans").table().clone();
            familiarity.insert("clusters".into(), toml::Value::Integer(8));
            PluginSpec::from_table(familiarity)
        },
        /// terrain the expert avoids, as seen in the imagery: list of { band = "name", below = x, above = y }
        /// rules; a cell is avoided when it meets all of them ([] = none)
        pub avoid: Vec<BandRule> = Vec::new(),
        /// half-width in cells of the corridor around each route's straight line that must be free of avoided
        /// cells (used when `avoid` is not empty)
        #[max = 10_000]
        pub clearance: u32 = 8,
    }
}

/// One condition on a feature band: `above < value < below` (either bound may be left out).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BandRule {
    /// Band name, as in the world's feature raster (`smooth_ms_nir_15`, ...).
    pub band: String,
    /// The value must be below this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub below: Option<f64>,
    /// The value must be above this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub above: Option<f64>,
}

impl BandRule {
    /// True when `v` meets the rule.
    pub fn holds(&self, v: f32) -> bool {
        let v = f64::from(v);
        self.below.is_none_or(|b| v < b) && self.above.is_none_or(|a| v > a)
    }
}

impl Params for ExpertChoiceParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("landmarks", self.landmarks, 2)?;
        check::at_least("repeats", self.repeats, 1)?;
        check::in_half_open("familiar_fraction", self.familiar_fraction, 0.0, 1.0)?;
        check::at_least("fit_cells", self.fit_cells, 10)?;
        check::at_least("candidates", self.candidates, self.landmarks)?;
        for (i, r) in self.avoid.iter().enumerate() {
            let field = format!("avoid[{i}]");
            if r.band.is_empty() {
                return Err(ParamError::new(format!("{field}.band"), "\"\"", "the name of a feature band"));
            }
            for (name, v) in [("below", r.below), ("above", r.above)] {
                if let Some(v) = v
                    && !v.is_finite()
                {
                    return Err(ParamError::new(format!("{field}.{name}"), v, "a finite number"));
                }
            }
            match (r.above, r.below) {
                (None, None) => {
                    return Err(ParamError::new(
                        &field,
                        format!("{{ band = \"{}\" }}", r.band),
                        "a rule with `below` or `above`",
                    ));
                }
                (Some(a), Some(b)) if a >= b => {
                    return Err(ParamError::new(format!("{field}.above"), a, format!("less than below = {b}")));
                }
                _ => {}
            }
        }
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
    fn rejects_bad_avoid_rules() {
        let with = |r: BandRule| ExpertChoiceParams { avoid: vec![r], ..Default::default() }.validate();
        let rule = |below, above| BandRule { band: "ndvi".into(), below, above };
        assert!(with(rule(Some(0.2), None)).is_ok());
        assert!(with(rule(Some(0.2), Some(0.1))).is_ok());
        assert_eq!(with(rule(None, None)).unwrap_err().field, "avoid[0]");
        assert_eq!(with(rule(Some(f64::NAN), None)).unwrap_err().field, "avoid[0].below");
        assert_eq!(with(rule(None, Some(f64::INFINITY))).unwrap_err().field, "avoid[0].above");
        assert_eq!(with(rule(Some(0.1), Some(0.2))).unwrap_err().field, "avoid[0].above");
        let e = with(BandRule { band: String::new(), below: Some(1.0), above: None }).unwrap_err();
        assert_eq!(e.field, "avoid[0].band");
    }

    #[test]
    fn band_rules_are_strict_bounds() {
        let r = BandRule { band: "b".into(), below: Some(0.5), above: Some(0.25) };
        assert!(r.holds(0.3) && !r.holds(0.5) && !r.holds(0.25) && !r.holds(f32::NAN));
    }

    #[test]
    fn avoid_rules_parse_from_toml() {
        let p: ExpertChoiceParams =
            toml::from_str("avoid = [{ band = \"smooth_ms_nir_15\", below = 0.22 }]\nclearance = 4").unwrap();
        assert_eq!(p.avoid, vec![BandRule { band: "smooth_ms_nir_15".into(), below: Some(0.22), above: None }]);
        assert_eq!(p.clearance, 4);
        assert!(toml::from_str::<ExpertChoiceParams>("avoid = [{ band = \"x\", bellow = 1.0 }]").is_err());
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
