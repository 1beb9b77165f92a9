//! # alfd-teach
//!
//! Teachers from outside the process, for both domains (issue 16):
//!
//! * [`replay`]: answers a run from the `answers.jsonl` an earlier run
//!   recorded, so that a run taught by a person is as reproducible as a
//!   simulated one.
//!
//! Every answer of an external oracle is recorded to the run folder's
//! `answers.jsonl` by the experiment loop ([`alfd_framework::answers`]).
//! [`register`] adds these oracles to a registry.

pub mod replay;

use alfd_framework::domain::Domain;
use alfd_framework::error::RegistryError;
use alfd_framework::oracle::OracleFactory;
use alfd_framework::registry::Registry;
use alfd_nav::Navigation;
use alfd_skill::Skill;

/// Registers `replay` for navigation and skills.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    add::<Navigation>(registry)?;
    add::<Skill>(registry)?;
    Ok(())
}

fn add<D: Domain>(registry: &mut Registry) -> Result<(), RegistryError> {
    registry.domain_mut::<D>()?.oracles.add(
        "replay",
        "answers from an earlier run's answers.jsonl (same questions required); reproduces a taught run",
        |p: replay::ReplayParams, ctx| {
            Ok(Box::new(replay::ReplayFactory::<D>::build(p, ctx)?) as Box<dyn OracleFactory<D>>)
        },
    )?;
    Ok(())
}
