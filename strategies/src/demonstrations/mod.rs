//! `demonstrations`: ask the teacher for whole demonstrations — the passive
//! learning-from-demonstration baseline of the skill domain (Lekha's thesis:
//! M_LfD is learned from four kinesthetic demonstrations, §4).
//!
//! It fills the seed set (the demonstrations M_LfD is averaged from) and,
//! as an arm, models "give the passive learner more full demonstrations"
//! when it is compared with active learning at equal teacher effort.
//!
//! Which task instance each demonstration shows:
//! * `cycle` (default): instances `0, 1, …, instances − 1, 0, …` in turn,
//!   continuing after the demonstrations already in the training set (so a
//!   seed set of 4 on the varying pick-and-place task shows the box at
//!   +0, +5, +10, +15 cm, and a 5th demonstration repeats +0 cm);
//! * `target`: always the instance the learned motion is executed on
//!   (`SkillView::target_instance`), the most useful extra demonstration a
//!   passive teacher can give.
//!
//! Deterministic: the random stream is not used.

use alfd_skill::prelude::*;
use serde::{Deserialize, Serialize};

/// Which task instance a demonstration is asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InstanceChoice {
    /// Instances 0, 1, … in turn, after the demonstrations already held.
    #[default]
    Cycle,
    /// Always the target instance.
    Target,
}

alfd_framework::params! {
    /// Parameters of [`WholeDemonstrations`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct DemonstrationsParams {
        /// cycle (instances 0, 1, ... in turn, after the demonstrations held) or target (the executed instance)
        pub instances: InstanceChoice = Default::default(),
    }
}

impl Params for DemonstrationsParams {}

/// Whole demonstrations of chosen task instances.
#[derive(Debug, Clone, Default)]
pub struct WholeDemonstrations {
    params: DemonstrationsParams,
}

impl WholeDemonstrations {
    /// The strategy.
    pub fn new(params: DemonstrationsParams) -> Self {
        Self { params }
    }
}

impl QueryStrategy<Skill> for WholeDemonstrations {
    fn name(&self) -> &'static str {
        "demonstrations"
    }
    fn select(
        &mut self,
        ctx: &QueryContext<'_, Skill>,
        budget: usize,
        _rng: &mut StreamRng,
    ) -> Result<Vec<SkillQuery>, PluginError> {
        let n = ctx.view.instances;
        if n == 0 {
            return Err(PluginError::precondition("demonstrations", "the world offers no task instances"));
        }
        let held = ctx.data.demos.len();
        Ok((0..budget)
            .map(|k| SkillQuery::Demonstration {
                instance: match self.params.instances {
                    InstanceChoice::Cycle => (held + k) % n,
                    InstanceChoice::Target => ctx.view.target_instance,
                },
            })
            .collect())
    }
}

/// Registers `demonstrations`.
pub fn register(registry: &mut Registry) -> Result<(), alfd_framework::error::RegistryError> {
    registry.domain_mut::<alfd_skill::Skill>()?.strategies.add(
        "demonstrations",
        "whole demonstrations of task instances in turn, or of the target (passive LfD baseline, seed sets)",
        |p: DemonstrationsParams, _| Ok(Box::new(WholeDemonstrations::new(p))),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skill_test_utils::{FixedMotion, view};

    fn instances(choice: InstanceChoice, held: usize, budget: usize) -> Vec<usize> {
        let v = view(4, 2, 1.0);
        let learner = FixedMotion::ramp(1.0);
        let mut data = SkillDataset::default();
        for _ in 0..held {
            data.demos.push(FixedMotion::ramp(1.0).0);
        }
        let model = learner.fit(&v, &data, &mut stream(0, "f", 0)).unwrap();
        let ctx = QueryContext { view: &v, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        WholeDemonstrations::new(DemonstrationsParams { instances: choice })
            .select(&ctx, budget, &mut stream(0, "s", 0))
            .unwrap()
            .into_iter()
            .map(|q| match q {
                SkillQuery::Demonstration { instance } => instance,
                other => panic!("not a demonstration query: {other:?}"),
            })
            .collect()
    }

    #[test]
    fn cycles_through_instances_after_those_held() {
        assert_eq!(instances(InstanceChoice::Cycle, 0, 6), vec![0, 1, 2, 3, 0, 1]);
        assert_eq!(instances(InstanceChoice::Cycle, 3, 2), vec![3, 0]);
    }

    #[test]
    fn target_asks_the_executed_instance() {
        assert_eq!(instances(InstanceChoice::Target, 4, 3), vec![2, 2, 2]);
    }

    #[test]
    fn parses_choices_and_rejects_unknowns() {
        let p: DemonstrationsParams = toml::from_str("instances = 'target'").unwrap();
        assert_eq!(p.instances, InstanceChoice::Target);
        assert!(toml::from_str::<DemonstrationsParams>("instances = 'all'").is_err());
        assert!(toml::from_str::<DemonstrationsParams>("instance = 'cycle'").is_err());
    }
}
