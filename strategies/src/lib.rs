//! # alfd-strategies
//!
//! Query strategies and density models:
//!
//! * [`random`] — uniform random waypoint pairs (the passive baseline);
//! * [`novelty`] — pairs whose paths cross terrain unlike the training data;
//! * [`qbb`] — query by bagging: where bootstrap-trained costmaps disagree;
//! * [`plan_divergence`] — where plans under lower and upper cost bounds differ;
//! * [`from_pool`] — the next queries of a design's pool (augment: more expert paths);
//! * [`expert_choice`] — a person's choice: routes between familiar landmarks, repeated;
//! * [`density`] — density models for novelty: `pca-kmeans`, `gmm`;
//!
//! Skill domain (Lekha's thesis, §3.7):
//!
//! * [`demonstrations`] — whole demonstrations (the passive LfD baseline, seed sets);
//! * [`change_point`] — label queries at change points of the learned motion, corrections on "no";
//! * [`variance_points`] — the same loop where the DTW-aligned demonstrations vary most;
//! * [`random_points`] — the same loop at random instants (baseline);
//! * [`segment_loop`] — the label-and-correction loop the skill label strategies share;
//!
//! Each plugin is one module with its params, implementation and unit
//! tests; [`register`] adds them all to a registry.

use alfd_framework::error::RegistryError;
use alfd_framework::registry::Registry;

pub mod candidates;
pub mod change_point;
pub mod committee;
pub mod demonstrations;
pub mod density;
pub mod expert_choice;
pub mod from_pool;
pub mod maps;
pub mod novelty;
pub mod plan_divergence;
pub mod qbb;
pub mod random;
pub mod random_points;
pub mod segment_loop;
#[cfg(test)]
mod skill_test_utils;
pub mod variance_points;

/// Adds every strategy and density model of this crate to `registry`.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    expert_choice::register(registry)?;
    novelty::register(registry)?;
    qbb::register(registry)?;
    plan_divergence::register(registry)?;
    random::register(registry)?;
    from_pool::register(registry)?;
    density::register(registry)?;
    demonstrations::register(registry)?;
    change_point::register(registry)?;
    variance_points::register(registry)?;
    random_points::register(registry)?;
    Ok(())
}
