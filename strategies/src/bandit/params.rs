//! Parameters of [`super::Bandit`].

use alfd_framework::config::PluginSpec;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};
use serde::{Deserialize, Serialize};

/// How the bandit picks a sub-strategy each round.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum BanditRule {
    /// EXP3 (Auer et al. 2002, Fig. 1): random draws, weights grown by
    /// importance-weighted rewards; what ALBL (Hsu & Lin 2015) uses.
    #[default]
    Exp3,
    /// UCB1 (Auer, Cesa-Bianchi & Fischer 2002, Fig. 1): deterministic,
    /// each sub-strategy once, then the highest upper confidence bound.
    Ucb1,
}

alfd_framework::params! {
    /// Parameters of the bandit meta-strategy.
    #[derive(Debug, Clone, PartialEq)]
    pub struct BanditParams {
        /// the sub-strategies to choose from: a list of strategy tables (any registered kind, each with its own params), at least 2
        pub strategies: Vec<PluginSpec> = vec![PluginSpec::of_kind("random"), PluginSpec::of_kind("novelty")],
        /// `exp3` (random draws, importance-weighted rewards) or `ucb1` (deterministic upper confidence bounds)
        pub rule: BanditRule = BanditRule::Exp3,
        /// EXP3's γ: the share of uniform exploration mixed into the draw, in (0, 1]
        pub gamma: f64 = 0.3,
        /// UCB1's exploration constant c in mean + c·√(ln t / n), ≥ 0 (√2 is Auer et al.'s UCB1)
        pub exploration: f64 = std::f64::consts::SQRT_2,
        /// the fall in the new demonstrations' cost ratio under the learned cost (before → after learning them) that counts as reward 1; smaller falls scale linearly, rises give 0 (> 0)
        pub reward_scale: f64 = 0.5,
    }
}

impl Params for BanditParams {
    fn validate(&self) -> Result<(), ParamError> {
        if self.strategies.len() < 2 {
            return Err(ParamError::new(
                "strategies",
                format!("{} strategy tables", self.strategies.len()),
                "a list of at least 2 strategy tables",
            ));
        }
        check::in_half_open("gamma", self.gamma, 0.0, 1.0)?;
        check::non_negative("exploration", self.exploration)?;
        check::positive("reward_scale", self.reward_scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        BanditParams::default().validate().unwrap();
    }

    #[test]
    fn rejects_one_strategy() {
        let p = BanditParams { strategies: vec![PluginSpec::of_kind("random")], ..Default::default() };
        let e = p.validate().unwrap_err();
        assert_eq!((e.field.as_str(), e.value.as_str()), ("strategies", "1 strategy tables"));
    }

    #[test]
    fn rejects_gamma_outside_the_unit_interval() {
        for g in [0.0, -0.1, 1.5, f64::NAN] {
            let e = BanditParams { gamma: g, ..Default::default() }.validate().unwrap_err();
            assert_eq!((e.field.as_str(), e.allowed.as_str()), ("gamma", "in (0, 1]"), "{g}");
        }
        BanditParams { gamma: 1.0, ..Default::default() }.validate().unwrap();
    }

    #[test]
    fn rejects_negative_exploration_and_zero_scale() {
        assert_eq!(
            BanditParams { exploration: -1.0, ..Default::default() }.validate().unwrap_err().field,
            "exploration"
        );
        assert_eq!(
            BanditParams { reward_scale: 0.0, ..Default::default() }.validate().unwrap_err().field,
            "reward_scale"
        );
    }

    #[test]
    fn unknown_rule_names_value_and_allowed() {
        let e = toml::from_str::<BanditParams>("rule = \"exp4\"").unwrap_err();
        let m = e.message();
        assert!(m.contains("exp4") && m.contains("exp3") && m.contains("ucb1"), "{m}");
    }
}
