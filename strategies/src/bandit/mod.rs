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
//! others keep their state from the last round they chose). Navigation
//! only: the skill domain has no reward proxy yet.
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

pub use bandit::{Bandit, RewardProxy, TrainingFit};
pub use params::{BanditParams, BanditRule};

use alfd_framework::config::PluginSpec;
use alfd_framework::error::ConfigError;
use alfd_framework::query::QueryStrategy;
use alfd_framework::registry::Registry;
use alfd_nav::Navigation;

/// Registers `bandit` (navigation).
pub fn register(registry: &mut Registry) -> Result<(), alfd_framework::error::RegistryError> {
    registry.domain_mut::<Navigation>()?.strategies.add_staged(
        "bandit",
        "picks each round which of several strategies proposes the queries (ALBL: EXP3 or UCB1 on a learner-visible reward)",
        |p: BanditParams, ctx| {
            // every sub-strategy table is prepared once, with the bandit's
            let table = &ctx
                .registry
                .domain::<Navigation>()
                .ok_or_else(|| ConfigError::Usage("the navigation domain is not registered".into()))?
                .strategies;
            let subs = p
                .strategies
                .iter()
                .enumerate()
                .map(|(i, s): (usize, &PluginSpec)| table.prepare(s, ctx.registry, &ctx.key_of(&format!("strategies[{i}]"))))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(Box::new(move |ctx| {
                let built = subs.iter().map(|s| s.build(ctx.registry)).collect::<Result<Vec<_>, _>>()?;
                Ok(Box::new(Bandit::new(&p, built, Box::new(TrainingFit::new(p.reward_scale))))
                    as Box<dyn QueryStrategy<Navigation>>)
            }))
        },
    )
}
