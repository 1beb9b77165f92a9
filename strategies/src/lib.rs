//! # alfd-strategies
//!
//! Query strategies and density models:
//!
//! * [`random`] — uniform random waypoint pairs (the passive baseline);
//! * [`novelty`] — pairs whose paths cross terrain unlike the training data;
//! * [`qbb`] — query by bagging: where bootstrap-trained costmaps disagree;
//! * [`plan_divergence`] — where plans under lower and upper cost bounds differ;
//! * [`from_pool`] — the next queries of a design's pool (augment: more expert paths);
//! * [`bandit`] — picks each round which of several strategies proposes the queries (ALBL);
//! * [`expert_choice`] — a person's choice: routes between familiar landmarks, repeated;
//! * [`density`] — density models for novelty: `pca-kmeans`, `gmm`;
//! * [`pool`], [`candidates`], [`diversity`], [`committee`], [`maps`], [`scaling`] — what the pool-based strategies share
//!   (a pool strategy writes only its `score`: [`pool::PoolScore`]).
//!
//! Skill domain (Lekha's thesis, §3.7):
//!
//! * [`demonstrations`] — whole demonstrations (the passive LfD baseline, seed sets);
//! * [`change_point`] — label queries at change points of the learned motion, corrections on "no";
//! * [`variance_points`] — the same loop where the DTW-aligned demonstrations vary most;
//! * [`random_points`] — the same loop at random instants (baseline);
//! * [`segment_loop`] — the label-and-correction loop the skill label strategies share;
//!
//! Both domains: [`stopping`] — the stopping rules of `arms[i].stop`
//! (`max-queries`, `max-effort`, `plateau`, `max-score`, `stable-predictions`).
//!
//! Each plugin is one module with its params, implementation and unit
//! tests; [`register`] adds them all to a registry.
//!
//! # What a strategy can see
//!
//! Strategies must only use what a real learner would have: the features,
//! the demonstrations, the models it fits. The types enforce it. A strategy
//! is handed nothing but a [`QueryContext`](alfd_framework::query::QueryContext)
//! (and its own rng): the learner's [`NavView`](alfd_nav::NavView)
//! (feature raster, planner, cell size, minimum separation), the training
//! set, the fitted [`NavModel`](alfd_nav::NavModel) (learned and
//! initial cost, encountered cells, diagnostics), the learner (to fit
//! committees from that same view and data), the round and a pool of
//! queries. None of them holds the world's
//! [`NavTruth`](alfd_nav::NavTruth) (terrain classes, true slope,
//! true cost) or the oracle: the experiment loop keeps the
//! [`Scene`](alfd_framework::world::Scene)'s truth and the oracle to itself
//! and builds the context from `scene.view` only. So code that tries to read
//! the truth from a context does not compile:
//!
//! ```compile_fail,E0609
//! use alfd_nav::prelude::*;
//! fn burned_cells(ctx: &QueryContext<'_, Navigation>) -> usize {
//!     // error[E0609]: no field `truth` on type `&NavView`
//!     let classes = &ctx.view.truth.classes;
//!     classes.as_ref().map_or(0, |c| c.classes.as_slice().iter().filter(|&&k| k == 9).count())
//! }
//! ```
//!
//! ```compile_fail,E0609
//! use alfd_nav::prelude::*;
//! fn true_cost(ctx: &QueryContext<'_, Navigation>) -> f64 {
//!     // error[E0609]: no field `truth` (nor `oracle`) on `QueryContext`
//!     ctx.truth.true_cost.as_ref().map_or(0.0, |c| c.as_slice()[0])
//! }
//! ```
//!
//! while the same function over what the context does hold compiles:
//!
//! ```
//! use alfd_nav::prelude::*;
//! fn darkest_cell(ctx: &QueryContext<'_, Navigation>) -> Option<usize> {
//!     let f = &ctx.view.features;
//!     let nir = f.band_index("ms_nir")?;
//!     (0..f.shape().len()).min_by(|&a, &b| f.at(a)[nir].total_cmp(&f.at(b)[nir]))
//! }
//! ```

use alfd_framework::error::RegistryError;
use alfd_framework::registry::Registry;

pub mod bandit;
pub mod candidates;
pub mod change_point;
pub mod committee;
pub mod demonstrations;
pub mod density;
pub mod diversity;
pub mod expert_choice;
pub mod from_pool;
pub mod maps;
pub mod novelty;
pub mod plan_divergence;
pub mod pool;
pub mod qbb;
pub mod random;
pub mod random_points;
pub mod scaling;
pub mod segment_loop;
#[cfg(test)]
mod skill_test_utils;
pub mod stopping;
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
    bandit::register(registry)?;
    stopping::register(registry)?;
    Ok(())
}
