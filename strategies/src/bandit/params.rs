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
        validate_choice(&self.strategies, self.gamma, self.exploration)?;
        check::positive("reward_scale", self.reward_scale)
    }
}

alfd_framework::params! {
    /// Parameters of the skill domain's bandit: the segment strategies it
    /// chooses between and the rule (the reward is fixed: the share of the
    /// task confirmed per label asked, [`super::ConfirmedGain`]).
    #[derive(Debug, Clone, PartialEq)]
    pub struct SkillBanditParams {
        /// the label-query strategies to choose from (`change-point`, `variance-points`, `random-points`, each with its own params), at least 2; a yes about a segment confirms the segments of the others inside it
        pub strategies: Vec<PluginSpec> = vec![PluginSpec::of_kind("change-point"), PluginSpec::of_kind("variance-points")],
        /// `exp3` (random draws, importance-weighted rewards) or `ucb1` (deterministic upper confidence bounds)
        pub rule: BanditRule = BanditRule::Exp3,
        /// EXP3's γ: the share of uniform exploration mixed into the draw, in (0, 1]
        pub gamma: f64 = 0.3,
        /// UCB1's exploration constant c in mean + c·√(ln t / n), ≥ 0 (√2 is Auer et al.'s UCB1)
        pub exploration: f64 = std::f64::consts::SQRT_2,
    }
}

impl Params for SkillBanditParams {
    fn validate(&self) -> Result<(), ParamError> {
        validate_choice(&self.strategies, self.gamma, self.exploration)
    }
}

/// What every bandit's parameters hold: the sub-strategies and the rule.
pub trait ChoiceParams: Params + Clone + Send + Sync + 'static {
    /// The sub-strategy tables.
    fn strategies(&self) -> &[PluginSpec];
    /// The rule, EXP3's γ and UCB1's exploration constant.
    fn rule(&self) -> (BanditRule, f64, f64);
}

impl ChoiceParams for BanditParams {
    fn strategies(&self) -> &[PluginSpec] {
        &self.strategies
    }
    fn rule(&self) -> (BanditRule, f64, f64) {
        (self.rule, self.gamma, self.exploration)
    }
}

impl ChoiceParams for SkillBanditParams {
    fn strategies(&self) -> &[PluginSpec] {
        &self.strategies
    }
    fn rule(&self) -> (BanditRule, f64, f64) {
        (self.rule, self.gamma, self.exploration)
    }
}

/// At least 2 sub-strategies, γ in (0, 1], exploration ≥ 0.
fn validate_choice(strategies: &[PluginSpec], gamma: f64, exploration: f64) -> Result<(), ParamError> {
    if strategies.len() < 2 {
        return Err(ParamError::new(
            "strategies",
            format!("{} strategy tables", strategies.len()),
            "a list of at least 2 strategy tables",
        ));
    }
    check::in_half_open("gamma", gamma, 0.0, 1.0)?;
    check::non_negative("exploration", exploration)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        BanditParams::default().validate().unwrap();
        SkillBanditParams::default().validate().unwrap();
        let one = SkillBanditParams { strategies: vec![PluginSpec::of_kind("change-point")], ..Default::default() };
        assert_eq!(one.validate().unwrap_err().field, "strategies");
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
