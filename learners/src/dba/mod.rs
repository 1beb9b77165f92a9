//! `dba`: the skill learner of Lekha's thesis — DTW Barycenter Averaging of
//! the demonstrations, Gaussian smoothing, corrections spliced in.
//!
//! **DBA** (Petitjean, Ketterlin & Gançarski 2011, "A global averaging
//! method for dynamic time warping, with applications to clustering",
//! Pattern Recognition 44(3), §4, Algorithm 5 "DBA"): starting from an
//! initial average, repeat — align every demonstration to the average with
//! DTW ([`crate::dtw`], squared Euclidean cost over all joints), then move
//! each average sample to the barycentre (mean) of the demonstration samples
//! aligned to it. Each iteration can only lower the summed squared DTW
//! distance (the new average is optimal for the old alignments, and the new
//! alignments are optimal for it); we stop when an iteration lowers it by at
//! most `tolerance` (relative) or after `max_iter`.
//!
//! Our choices beyond the paper:
//! * initialisation: `medoid` (the demonstration with the least summed
//!   squared DTW to the others; the paper starts from a random one), or
//!   `first`, or `longest`; the average keeps the initial length;
//! * an optional Sakoe–Chiba band ([`crate::dtw::Band`]);
//! * demonstrations not sampled at the view's `rate_hz` are linearly
//!   resampled to it first (DTW pairs samples, so a common rate keeps the
//!   average's timing meaningful);
//! * the average's time axis (`timing`, [`DbaTiming`]): by default each
//!   average sample is timed at the mean time of the demonstration samples
//!   aligned to it, then the average is resampled on a uniform clock, so its
//!   timing is the demonstrations' average timing as its shape is their
//!   average shape (issue 18: on recorded handwriting the medoid's clock
//!   lost to a naive time-normalised mean on time-normalised RMSE in 5 of 6
//!   shapes); `initial` keeps the paper's and alfd's earlier behaviour, the
//!   initial sequence's clock `i / rate_hz`;
//! * alignments run in parallel over demonstrations (rayon, longest first),
//!   barycentres are summed in demonstration order: bit-identical results
//!   whatever the thread count.
//!
//! **Smoothing** ([`gaussian_smooth`], thesis §3.6): Gaussian with σ =
//! `smoothing_s` seconds, edge-aware (point reflection by default, which
//! keeps the start and end poses exactly; see [`Edge`]).
//!
//! **Corrections** ([`splice`], thesis §3.7.3): each corrective
//! demonstration in `data.corrections` is smoothed like the average,
//! time-scaled onto its segment and blended in over `blend_s`: faded in
//! inside the segment at its start, and at its end the rest of the motion is
//! shifted to meet the correction's final state, fading out over `blend_s`
//! (so a corrected subtask goal at the segment's end is kept); see
//! [`splice`] for why time-scaling.
//!
//! Works on any dimension: 2-D handwriting and 7-D arm data fit the same way.
//! The prior (the [`Learner`](alfd_framework::learner::Learner) fitted on an
//! empty dataset) is "no motion yet": an empty trajectory. A motion cannot be
//! averaged from nothing, so [`DbaSkill::fit_dataset`] without demonstrations,
//! or corrections without demonstrations, is an error
//! ([`DbaSkillError::NoDemonstrations`]).

mod average;
mod learner;
mod params;
pub mod smooth;
mod splice;
mod timing;
mod trajectory;

pub use average::{DbaError, DbaInit, DbaOptions, DbaResult, dba, medoid};
pub use learner::{DbaSkill, DbaSkillError};
pub use params::DbaParams;
pub use smooth::{Edge, SmoothError, gaussian_smooth};
pub use splice::{SpliceError, splice};
pub use timing::DbaTiming;
pub use trajectory::{TrajectoryError, check_trajectory, is_sampled_at, resample};

use alfd_framework::error::{ConfigError, RegistryError};
use alfd_framework::registry::Registry;

/// Registers the `dba` skill learner.
///
/// # Errors
/// [`RegistryError::Duplicate`] if `dba` is already registered.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    registry.domain_mut::<alfd_skill::Skill>()?.learners.add(
        "dba",
        "DTW Barycenter Averaging of the demonstrations, Gaussian smoothing, corrections spliced in",
        |p: DbaParams, ctx| Ok(Box::new(DbaSkill::new(p).map_err(|e| ConfigError::from_param(ctx.key, e))?)),
    )
}

#[cfg(test)]
mod tests;
