//! Parameters of [`super::LearchCostmap`].

use alfd_framework::config::PluginSpec;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};
use alfd_nav::planner::Landmarks;
use serde::{Deserialize, Serialize};

/// The regressor fitted to the functional gradient each iteration: the
/// built-in `"linear"` or `"tree"` (a string, as before), or a plugin table
/// `{ kind = "...", ... }` of the registry's `regressor` table (linfa models,
/// a user's own; see [`super::LearchRegressor`]). `{ kind = "linear" }` and
/// `{ kind = "tree" }` alone mean the built-ins (their params are the
/// `learch` table's `ridge`, `tree_depth`, `tree_min_leaf`). The built-ins are
/// written back as strings, so configs that use them resolve as before.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Regressor {
    /// Ridge regression on the standardised features (the default until
    /// 2026-12-24; the paper's Fig. 6 claim is not reproduced with it).
    Linear,
    /// A small weighted regression tree (depth `tree_depth`), the default:
    /// with it the paper's Fig. 6 claim is reproduced (docs/results.md).
    #[default]
    Tree,
    /// A plugin table of the registry's `regressor` table.
    Plugin(PluginSpec),
}

impl Serialize for Regressor {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Regressor::Linear => s.serialize_str("linear"),
            Regressor::Tree => s.serialize_str("tree"),
            Regressor::Plugin(spec) => spec.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Regressor {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match toml::Value::deserialize(d)? {
            toml::Value::String(s) if s == "linear" => Ok(Regressor::Linear),
            toml::Value::String(s) if s == "tree" => Ok(Regressor::Tree),
            toml::Value::String(s) => Err(D::Error::custom(format!(
                "unknown regressor `{s}`, expected `linear` or `tree`, or a table `{{ kind = \"...\" }}` naming a registered regressor"
            ))),
            // `{ kind = "linear" }` alone is the built-in, as the string
            toml::Value::Table(t) if t.len() == 1 && t.get("kind").and_then(toml::Value::as_str) == Some("linear") => {
                Ok(Regressor::Linear)
            }
            toml::Value::Table(t) if t.len() == 1 && t.get("kind").and_then(toml::Value::as_str) == Some("tree") => {
                Ok(Regressor::Tree)
            }
            toml::Value::Table(t) => Ok(Regressor::Plugin(PluginSpec::from_table(t))),
            other => Err(D::Error::custom(format!(
                "expected `linear` or `tree`, or a table `{{ kind = \"...\" }}` naming a registered regressor, got {other}"
            ))),
        }
    }
}

/// Largest allowed `loss_radius`, in cells (the loss band is built cell by
/// cell around each demonstration, O(path length × radius²) once per fit).
pub const MAX_LOSS_RADIUS: f64 = 32.0;

/// Largest allowed `loss_scale`: the loss-augmented search raises the cells
/// near a demonstration by up to 1 / (1 − loss_scale), here at most 100×.
pub const MAX_LOSS_SCALE: f64 = 0.99;

/// Largest allowed `max_log_cost`: with `initial_cost` at most 1e6, every
/// cell cost stays below e^64 ≈ 6e27, far from overflow even summed over a grid.
pub const MAX_LOG_COST: f64 = 50.0;

alfd_framework::params! {
    /// Parameters of LEARCH (see the module docs for the algorithm).
    #[derive(Debug, Clone, PartialEq)]
    pub struct LearchParams {
        /// functional gradient iterations (at least 1)
        #[max = 10_000]
        pub iterations: usize = 30,
        /// step size of the first iteration, log-cost per unit of the fitted hypothesis (> 0)
        pub step: f64 = 0.5,
        /// step decay exponent: step_t = step / t^step_decay, in [0, 1]
        pub step_decay: f64 = 0.5,
        /// constant cost of the initial hypothesis, in [1e-6, 1e6]
        pub initial_cost: f64 = 1.0,
        /// fraction of a cell's cost removed at full loss in the loss-augmented search, in [0, 0.99]
        pub loss_scale: f64 = 0.25,
        /// distance from the demonstration (cells) at which the loss is full, in (0, 32]
        pub loss_radius: f64 = 2.0,
        /// regressor fitted to the functional gradient: "tree" (a weighted regression tree),
        /// "linear" (ridge), or a table { kind = ... } of the regressor table (e.g. { kind = "linfa-elasticnet" })
        pub regressor: Regressor = Regressor::Tree,
        /// ridge penalty of the linear regressor, relative to the unit total target weight (> 0)
        pub ridge: f64 = 1e-3,
        /// depth of the tree regressor, at least 1
        #[max = 8]
        pub tree_depth: usize = 3,
        /// smallest share of the total target weight in a tree leaf, in (0, 0.5]
        pub tree_min_leaf: f64 = 0.01,
        /// log-cost kept within ln(initial_cost) +- max_log_cost, in (0, 50]
        pub max_log_cost: f64 = 8.0,
        /// balance the targets: raise and lower weights each sum to 1/2
        pub balance: bool = true,
        /// plan the demonstrations under the final cost to report training_cost_ratio_last
        pub diagnostics: bool = true,
        /// iterations of a warm-started fit (design.warm_start: from the previous subset size's model), at least 1
        #[max = 10_000]
        pub warm_iterations: usize = 10,
        /// landmark fields per iteration for ALT-guided loss-augmented searches (exact), 0 = off
        #[max = Landmarks::MAX]
        pub landmarks: usize = 0,
        /// use landmarks only with at least landmark_threshold x landmarks distinct demonstrations, in [0, 1e6]
        pub landmark_threshold: f64 = 4.0,
        /// early stop (inexact, opt-in): end a fit once the objective's spread over the last stop_window + 1
        /// iterations is at most stop_tol x their largest value, in [0, 1]; 0 = off (always run iterations)
        pub stop_tol: f64 = 0.0,
        /// iterations compared by the early stop (stop_tol), at least 1
        #[max = 10_000]
        pub stop_window: usize = 3,
        /// iterations every fit runs before the early stop (stop_tol) may end it, at least 1
        #[max = 10_000]
        pub min_iterations: usize = 10,
    }
}

impl Params for LearchParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("iterations", self.iterations, 1)?;
        check::at_least("warm_iterations", self.warm_iterations, 1)?;
        check::positive("step", self.step)?;
        check::in_range("step_decay", self.step_decay, 0.0, 1.0)?;
        check::in_range("initial_cost", self.initial_cost, 1e-6, 1e6)?;
        // below 1, or far-away cells would cost nothing
        check::in_range("loss_scale", self.loss_scale, 0.0, MAX_LOSS_SCALE)?;
        check::in_half_open("loss_radius", self.loss_radius, 0.0, MAX_LOSS_RADIUS)?;
        check::positive("ridge", self.ridge)?;
        check::at_least("tree_depth", self.tree_depth, 1)?;
        check::in_half_open("tree_min_leaf", self.tree_min_leaf, 0.0, 0.5)?;
        check::in_half_open("max_log_cost", self.max_log_cost, 0.0, MAX_LOG_COST)?;
        check::in_range("landmark_threshold", self.landmark_threshold, 0.0, 1e6)?;
        check::in_range("stop_tol", self.stop_tol, 0.0, 1.0)?;
        check::at_least("stop_window", self.stop_window, 1)?;
        check::at_least("min_iterations", self.min_iterations, 1)?;
        // the largest cost must stay finite
        let top = self.initial_cost.ln() + self.max_log_cost;
        if top >= 700.0 {
            return Err(ParamError::new(
                "initial_cost",
                self.initial_cost,
                "small enough that exp(ln(initial_cost) + max_log_cost) is finite",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::params::ParamDocs;

    fn field_of(p: LearchParams) -> String {
        p.check().expect_err("must be rejected").field
    }

    #[test]
    fn defaults_are_valid() {
        LearchParams::default().validate().unwrap();
    }

    #[test]
    fn rejects_bad_early_stop() {
        assert_eq!(field_of(LearchParams { stop_tol: -0.1, ..Default::default() }), "stop_tol");
        assert_eq!(field_of(LearchParams { stop_tol: 1.5, ..Default::default() }), "stop_tol");
        assert_eq!(field_of(LearchParams { stop_tol: f64::NAN, ..Default::default() }), "stop_tol");
        assert_eq!(field_of(LearchParams { stop_window: 0, ..Default::default() }), "stop_window");
        assert_eq!(field_of(LearchParams { min_iterations: 0, ..Default::default() }), "min_iterations");
        LearchParams { stop_tol: 0.01, stop_window: 1, min_iterations: 1, ..Default::default() }.validate().unwrap();
    }

    #[test]
    fn rejects_zero_iterations() {
        assert_eq!(field_of(LearchParams { iterations: 0, ..Default::default() }), "iterations");
    }

    #[test]
    fn rejects_bad_step() {
        assert_eq!(field_of(LearchParams { step: 0.0, ..Default::default() }), "step");
        assert_eq!(field_of(LearchParams { step: f64::NAN, ..Default::default() }), "step");
    }

    #[test]
    fn rejects_bad_step_decay() {
        assert_eq!(field_of(LearchParams { step_decay: -0.1, ..Default::default() }), "step_decay");
        assert_eq!(field_of(LearchParams { step_decay: 1.5, ..Default::default() }), "step_decay");
        assert_eq!(field_of(LearchParams { step_decay: f64::NAN, ..Default::default() }), "step_decay");
    }

    #[test]
    fn rejects_bad_initial_cost() {
        assert_eq!(field_of(LearchParams { initial_cost: 0.0, ..Default::default() }), "initial_cost");
        assert_eq!(field_of(LearchParams { initial_cost: f64::INFINITY, ..Default::default() }), "initial_cost");
        assert_eq!(field_of(LearchParams { initial_cost: 1e7, ..Default::default() }), "initial_cost");
        assert_eq!(field_of(LearchParams { initial_cost: f64::NAN, ..Default::default() }), "initial_cost");
    }

    #[test]
    fn rejects_bad_loss_scale() {
        assert_eq!(field_of(LearchParams { loss_scale: 1.0, ..Default::default() }), "loss_scale");
        assert_eq!(field_of(LearchParams { loss_scale: 0.995, ..Default::default() }), "loss_scale");
        assert_eq!(field_of(LearchParams { loss_scale: -0.1, ..Default::default() }), "loss_scale");
        assert_eq!(field_of(LearchParams { loss_scale: f64::NAN, ..Default::default() }), "loss_scale");
        LearchParams { loss_scale: 0.0, ..Default::default() }.validate().unwrap();
    }

    #[test]
    fn rejects_bad_loss_radius() {
        assert_eq!(field_of(LearchParams { loss_radius: 0.0, ..Default::default() }), "loss_radius");
        assert_eq!(field_of(LearchParams { loss_radius: 33.0, ..Default::default() }), "loss_radius");
        assert_eq!(field_of(LearchParams { loss_radius: f64::NAN, ..Default::default() }), "loss_radius");
    }

    #[test]
    fn rejects_unknown_regressor_naming_key_value_and_choices() {
        let e = toml::from_str::<LearchParams>("regressor = \"forest\"").unwrap_err();
        assert!(e.message().starts_with("regressor: unknown regressor `forest`, expected `linear` or `tree`"), "{e}");
        let e = toml::from_str::<LearchParams>("regressor = 3").unwrap_err();
        assert!(e.message().contains("got 3"), "{e}");
        let p: LearchParams = toml::from_str("regressor = \"tree\"").unwrap();
        assert_eq!(p.regressor, Regressor::Tree);
        p.validate().unwrap();
        let p: LearchParams = toml::from_str("regressor = { kind = \"tree\" }").unwrap();
        assert_eq!(p.regressor, Regressor::Tree);
        let p: LearchParams = toml::from_str("regressor = { kind = \"linfa-elasticnet\", l1_ratio = 0.0 }").unwrap();
        assert_eq!(
            p.regressor,
            Regressor::Plugin(PluginSpec::from_table(
                toml::from_str("kind = \"linfa-elasticnet\"\nl1_ratio = 0.0").unwrap()
            ))
        );
    }

    #[test]
    fn the_string_form_is_written_back_as_a_string() {
        for (text, want) in [("regressor = \"linear\"", "\"linear\""), ("regressor = \"tree\"", "\"tree\"")] {
            let p: LearchParams = toml::from_str(text).unwrap();
            let t = toml::Table::try_from(&p).unwrap();
            assert_eq!(t["regressor"].to_string(), want);
        }
    }

    #[test]
    fn rejects_bad_ridge() {
        assert_eq!(field_of(LearchParams { ridge: 0.0, ..Default::default() }), "ridge");
        assert_eq!(field_of(LearchParams { ridge: f64::NAN, ..Default::default() }), "ridge");
    }

    #[test]
    fn rejects_bad_tree_depth() {
        assert_eq!(field_of(LearchParams { tree_depth: 0, ..Default::default() }), "tree_depth");
        assert_eq!(field_of(LearchParams { tree_depth: 9, ..Default::default() }), "tree_depth");
    }

    #[test]
    fn rejects_bad_tree_min_leaf() {
        assert_eq!(field_of(LearchParams { tree_min_leaf: 0.0, ..Default::default() }), "tree_min_leaf");
        assert_eq!(field_of(LearchParams { tree_min_leaf: 0.6, ..Default::default() }), "tree_min_leaf");
        assert_eq!(field_of(LearchParams { tree_min_leaf: f64::NAN, ..Default::default() }), "tree_min_leaf");
    }

    #[test]
    fn rejects_bad_max_log_cost() {
        assert_eq!(field_of(LearchParams { max_log_cost: 0.0, ..Default::default() }), "max_log_cost");
        assert_eq!(field_of(LearchParams { max_log_cost: 51.0, ..Default::default() }), "max_log_cost");
        assert_eq!(field_of(LearchParams { max_log_cost: f64::NAN, ..Default::default() }), "max_log_cost");
    }

    #[test]
    fn rejects_bad_landmarks() {
        assert_eq!(field_of(LearchParams { landmarks: 9, ..Default::default() }), "landmarks");
        LearchParams { landmarks: 0, ..Default::default() }.validate().unwrap();
        LearchParams { landmarks: 8, ..Default::default() }.validate().unwrap();
        assert_eq!(field_of(LearchParams { landmark_threshold: -1.0, ..Default::default() }), "landmark_threshold");
        assert_eq!(field_of(LearchParams { landmark_threshold: f64::NAN, ..Default::default() }), "landmark_threshold");
    }

    #[test]
    fn every_field_is_documented() {
        let t = toml::Table::try_from(LearchParams::default()).unwrap();
        for k in t.keys() {
            assert!(LearchParams::DOCS.iter().any(|(f, _)| f == k), "{k} undocumented");
        }
        assert_eq!(t.len(), LearchParams::DOCS.len());
    }
}
