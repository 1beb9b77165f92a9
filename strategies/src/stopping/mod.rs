//! Stopping rules (`arms[i].stop`): when an arm stops asking, from what the
//! learner sees after each round's fit ([`alfd_framework::stop`]). Generic
//! over the domain; the domain-specific parts come from the
//! [`Domain`] hooks `proxy`,
//! `model_signature` and `probe_queries`.
//!
//! * `max-queries`, `max-effort`: a budget of queries, or of any recorded
//!   kind of teacher effort (`demo_cells`, `demo_seconds`, a person's
//!   `teacher_seconds`), checked at round ends (the arm's `max_queries`
//!   instead cuts a round's batch short).
//! * `plateau`: a learner-visible proxy (navigation's training-set cost
//!   ratio under the learned cost, or a learner diagnostic such as LEARCH's
//!   objective) changed by less than `tol` in each of `window` rounds in a
//!   row — the "stabilising training error" criterion of the stopping
//!   literature (e.g. Vlachos 2008, "A stopping criterion for active
//!   learning", Computer Speech & Language 22(3), which watches a
//!   learner-side confidence instead).
//! * `max-score`: the arm's strategy finds nothing worth asking: its largest
//!   score over a fixed probe set (drawn once per arm and repetition from the
//!   stream `arm/<name>/stop-probes`) is below `threshold` — the "max
//!   uncertainty" criterion (Zhu, Wang & Hovy 2008, "Multi-criteria-based
//!   strategy to stop active learning", EMNLP), here for novelty, committee
//!   spread or plan divergence, and for skills the demonstrations'
//!   disagreement over the parts of the task not yet confirmed (the probes
//!   are equal phase windows of the motion, scored by the segment
//!   strategies). With `relative = true` the threshold is a fraction of the
//!   largest score at round 0, so one value serves scores of any scale.
//! * `stable-predictions`: consecutive models agree — the mean relative
//!   change of the model's signature (navigation: the learned costmap;
//!   skills: the learned motion, time-normalised) stays below `tol` for
//!   `window` rounds (Bloodgood & Vijay-Shanker 2009, "A method for stopping
//!   active learning based on stabilizing predictions", CoNLL, compare
//!   consecutive models' labels on a stop set; a costmap's change is our
//!   analogue for a regression output).
//!
//! Deviations: the rules look at round ends only (an arm's batch is never
//! cut short); `plateau` and `stable-predictions` compare consecutive rounds,
//! not a model with one `window` rounds back. `max-score` needs a domain
//! with probe queries (navigation, skills) and a strategy that scores given
//! queries (skills: the segment strategies). Skills have no `plateau`
//! proxy: the label loop confirms a corrected segment only on the next
//! pass, so any count of confirmed segments stays flat while corrections
//! are being made and would stop the arm in the middle of fixing it.
//!
//! ```toml
//! [[arms]]
//! name = "novelty-stop"
//! rounds = 10
//! strategy = { kind = "novelty" }
//! stop = [{ kind = "plateau", proxy = "training_cost_ratio", window = 2, tol = 0.01 },
//!         { kind = "max-score", threshold = 0.2, probes = 64 }]
//! ```

mod params;
mod rules;

pub use params::{MaxEffortParams, MaxQueriesParams, MaxScoreParams, PlateauParams, StablePredictionsParams};
pub use rules::{MaxEffort, MaxQueries, MaxScore, Plateau, StablePredictions};

use alfd_framework::domain::Domain;
use alfd_framework::error::RegistryError;
use alfd_framework::registry::{DomainPlugins, Registry};
use alfd_framework::stop::StopRule;
use alfd_nav::Navigation;
use alfd_skill::Skill;

/// Adds the five rules to one domain's table (a user's domain can call it too).
pub fn add_rules<D: Domain>(plugins: &mut DomainPlugins<D>) -> Result<(), RegistryError> {
    type Rule<D> = Box<dyn StopRule<D>>;
    let t = &mut plugins.stops;
    t.add("max-queries", "stop once the training set holds this many queries (checked at round ends)", |p, _| {
        Ok(Box::new(MaxQueries::new(p)) as Rule<D>)
    })?;
    t.add("max-effort", "stop once the teacher's effort of one recorded kind reaches a budget", |p, _| {
        Ok(Box::new(MaxEffort::new(p)) as Rule<D>)
    })?;
    t.add("plateau", "stop when a learner-visible proxy has been flat for `window` rounds", |p, _| {
        Ok(Box::new(Plateau::new(p)) as Rule<D>)
    })?;
    t.add("max-score", "stop when the strategy's largest score over a probe set falls below a threshold", |p, _| {
        Ok(Box::new(MaxScore::new(p)) as Rule<D>)
    })?;
    t.add(
        "stable-predictions",
        "stop when consecutive models agree (their predictions change less than `tol`)",
        |p, _| Ok(Box::new(StablePredictions::new(p)) as Rule<D>),
    )?;
    Ok(())
}

/// Registers the stopping rules for navigation and skills.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    add_rules(registry.domain_mut::<Navigation>()?)?;
    add_rules(registry.domain_mut::<Skill>()?)
}
