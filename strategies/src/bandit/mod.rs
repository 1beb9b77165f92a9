//! `bandit`: a meta-strategy that picks, each round, which of several
//! configured strategies proposes the queries — Active Learning By Learning
//! (Hsu & Lin 2015, AAAI, "Active Learning by Learning", §3, Algorithm 1):
//! each strategy is an arm of a multi-armed bandit, and the arm's reward is
//! measured from what the learner can see after its queries are answered.
//!
//! * Rules ([`rules`]): `exp3` (EXP3, Auer et al. 2002, as in ALBL: γ-mixed
//!   draws and the importance-weighted reward x/p of the drawn arm) or
//!   `ucb1` (UCB1, Auer, Cesa-Bianchi & Fischer 2002).
//! * Reward ([`TrainingFit`], navigation): the mean fall of the new
//!   demonstrations' cost ratio under the learned cost, from the costmap
//!   before they were asked for to the one fitted with them, over
//!   `reward_scale`, clamped to [0, 1]. Why this proxy: it is what the
//!   chosen queries taught the learner, on the learner's own costmaps and
//!   the teacher's answers, so the hidden true cost stays out (the
//!   [`QueryContext`](alfd_framework::query::QueryContext) cannot reach
//!   it); it costs two plans per new demonstration. Measured on *all* demonstrations so far instead (ALBL's
//!   importance-weighted training accuracy), the new hard examples a good
//!   strategy finds would raise the mean and count against it.
//! * Randomness: EXP3's draw comes from the round's `arm/<name>/select`
//!   stream re-keyed as `bandit/choose` (see `choice_stream`), without
//!   drawing from it: the chosen sub-strategy then draws exactly the
//!   numbers it would draw as the arm's only strategy. UCB1 draws nothing.
//! * Records: every round's rows in `metrics.csv` get `chose_<i>_<kind>` =
//!   1 for the sub-strategy that chose that round's queries, 0 for the
//!   others ([`QueryStrategy::notes`]); `summary.md`'s "Strategy choices"
//!   counts them.
//!
//! Deviations from ALBL: ALBL mixes each strategy's query distribution with
//! uniform sampling and weights every labelled example by 1/q (its
//! probability of having been queried), so that its reward estimates test
//! accuracy; our strategies return batches, not distributions, and the
//! reward is measured on the chosen strategy's own new demonstrations (its
//! importance weight is EXP3's 1/p). A batch is one bandit round. A
//! sub-strategy that has nothing left to ask hands the round to the next
//! in the list. Only the chosen sub-strategy is called in a round (the
//! others keep their state from the last round they chose).
//!
//! **Skills** (`SkillBanditParams`): the sub-strategies are segment
//! strategies (`change-point`, `variance-points`, `random-points`), each with
//! its own segmentation of M_LfD; a round is one chain of label queries of
//! the chosen one, ended by a *no* and its correction (the thesis loop,
//! [`crate::segment_loop`]). They share what is confirmed: a *yes* about a
//! segment confirms every segment of any strategy that lies inside it (until
//! a *no* about a part of it), so one strategy's answers spare another
//! questions; *yes* answers about parts do not add up to the whole. The reward ([`ConfirmedGain`]) is the share of the motion the
//! round's answers confirmed, per label asked: a strategy whose segments are
//! the task's subtasks confirms much per question, one that cuts the motion
//! finely little. Only answers and the motion's clock are read.
//!
//! ```toml
//! [arms.strategy]
//! kind = "bandit"
//! rule = "exp3"
//! gamma = 0.3
//! strategies = [{ kind = "random" }, { kind = "novelty" }, { kind = "qbb", bags = 4 }]
//! ```

#[expect(clippy::module_inception, reason = "the plugin's implementation file is named after the plugin")]
mod bandit;
mod params;
pub mod rules;

pub use bandit::{Bandit, ConfirmedGain, RewardProxy, TrainingFit, confirmed_share};
pub use params::{BanditParams, BanditRule, ChoiceParams, SkillBanditParams};

use alfd_framework::config::PluginSpec;
use alfd_framework::domain::Domain;
use alfd_framework::error::{ConfigError, RegistryError};
use alfd_framework::query::QueryStrategy;
use alfd_framework::registry::Registry;
use alfd_nav::Navigation;
use alfd_skill::Skill;

/// Registers `bandit` for navigation (reward: [`TrainingFit`]) and skills
/// (reward: [`ConfirmedGain`], over the segment strategies).
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    add::<Navigation, BanditParams>(
        registry,
        "picks each round which of several strategies proposes the queries (ALBL: EXP3 or UCB1 on a learner-visible reward)",
        |p| Box::new(TrainingFit::new(p.reward_scale)),
    )?;
    add::<Skill, SkillBanditParams>(
        registry,
        "picks each round which segment strategy asks (ALBL: EXP3 or UCB1, rewarded by the share of the task confirmed per label)",
        |_| Box::new(ConfirmedGain::default()),
    )
}

/// Adds `bandit` to domain `D`'s strategies, with parameters `P` and the
/// reward `proxy` builds.
fn add<D: Domain, P: ChoiceParams>(
    registry: &mut Registry,
    describe: &'static str,
    proxy: fn(&P) -> Box<dyn RewardProxy<D>>,
) -> Result<(), RegistryError> {
    registry.domain_mut::<D>()?.strategies.add_staged("bandit", describe, move |p: P, ctx| {
        // every sub-strategy table is prepared once, with the bandit's
        let table = &ctx
            .registry
            .domain::<D>()
            .ok_or_else(|| ConfigError::Usage(format!("the {} domain is not registered", D::NAME)))?
            .strategies;
        let subs = p
            .strategies()
            .iter()
            .enumerate()
            .map(|(i, s): (usize, &PluginSpec)| {
                table.prepare(s, ctx.registry, &ctx.key_of(&format!("strategies[{i}]")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Box::new(move |ctx| {
            let built = subs.iter().map(|s| s.build(ctx.registry)).collect::<Result<Vec<_>, _>>()?;
            Ok(Box::new(Bandit::new(&p, built, proxy(&p))) as Box<dyn QueryStrategy<D>>)
        }))
    })
}
