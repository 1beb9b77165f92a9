//! # alfd-teach
//!
//! Teachers from outside the process, for both domains (issue 16):
//!
//! * [`replay`]: answers a run from the `answers.jsonl` an earlier run
//!   recorded, so that a run taught by a person is as reproducible as a
//!   simulated one.
//! * [`file_exchange`]: writes each query as a JSON file into a folder and
//!   waits for the answer file (a robot stack, a ROS node, a script).
//! * [`web`]: `web-teacher`, a person answers at a page in their browser.
//!
//! Every answer of an external oracle is recorded to the run folder's
//! `answers.jsonl` by the experiment loop ([`alfd_framework::answers`]).
//! [`register`] adds these oracles to a registry.

pub mod file_exchange;
pub mod replay;
pub mod web;

use alfd_framework::error::RegistryError;
use alfd_framework::oracle::OracleFactory;
use alfd_framework::registry::Registry;
use alfd_nav::Navigation;
use alfd_skill::Skill;

/// Registers `replay`, `file-exchange` and `web-teacher` for navigation and skills.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    add::<Navigation>(registry)?;
    add::<Skill>(registry)?;
    web_add::<Navigation>(registry)?;
    web_add::<Skill>(registry)?;
    Ok(())
}

fn add<D: file_exchange::Exchange>(registry: &mut Registry) -> Result<(), RegistryError> {
    registry.domain_mut::<D>()?.oracles.add(
        "replay",
        "answers from an earlier run's answers.jsonl (same questions required); reproduces a taught run",
        |p: replay::ReplayParams, ctx| {
            Ok(Box::new(replay::ReplayFactory::<D>::build(p, ctx)?) as Box<dyn OracleFactory<D>>)
        },
    )?;
    registry.domain_mut::<D>()?.oracles.add(
        "file-exchange",
        "a teacher outside the process: each query a JSON file in a folder, answered by a file (robot, ROS node, script)",
        |p: file_exchange::FileExchangeParams, _| {
            Ok(Box::new(file_exchange::FileExchangeFactory::new(p)) as Box<dyn OracleFactory<D>>)
        },
    )?;
    Ok(())
}

fn web_add<D: web::WebDomain>(registry: &mut Registry) -> Result<(), RegistryError> {
    registry.domain_mut::<D>()?.oracles.add(
        "web-teacher",
        "a person answers at a local web page (URL with token printed); answers recorded for replay",
        |p: web::WebTeacherParams, ctx| {
            Ok(Box::new(web::WebTeacherFactory::<D>::build(p, ctx)?) as Box<dyn OracleFactory<D>>)
        },
    )?;
    Ok(())
}
