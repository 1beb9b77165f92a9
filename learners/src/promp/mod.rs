//! `promp`: a probabilistic movement primitive (Paraschos, Daniel, Peters &
//! Neumann, "Probabilistic Movement Primitives", NIPS 2013, §2.1 the
//! trajectory distribution, §2.2 conditioning on via-points), learned from
//! the same joint-space demonstrations as [`crate::dba`]: a second skill
//! learner behind the same [`Learner`](alfd_framework::learner::Learner)
//! seam, usable with the same label and demonstration (correction) queries.
//!
//! 1. **Phase.** Every demonstration is phase-normalised on its own clock:
//!    sample i gets `z_i = (t_i − t_0) / duration` in [0, 1], so
//!    demonstrations of different speeds are compared phase by phase (the
//!    ProMP's phase variable, here linear in time).
//! 2. **Basis.** `basis` normalised Gaussians over the phase
//!    ([`Basis`]), centres evenly spaced, width `width × spacing`.
//! 3. **Weights.** Per demonstration and joint, ridge least squares
//!    `w_d = (ΦᵀΦ + λI)⁻¹ Φᵀ y_d`, λ = `ridge` × samples ([`fit_weights`];
//!    the paper's eq. for the weight fit of one demonstration).
//! 4. **Distribution.** `w ~ N(μ_w, Σ_w)`: the mean of the demonstrations'
//!    weights and their (population) covariance over all joints together,
//!    regularised by `prior_std² · I` so it is positive definite with few
//!    demonstrations (the maximum-likelihood estimate with a ridge).
//! 5. **Motion.** The mean trajectory `Φ(t / T̄) μ_w` sampled at the view's
//!    `rate_hz` over the mean demonstration duration T̄.
//! 6. **Corrections** (the thesis's corrective demonstrations of a
//!    segment, asked by the label strategies on a "no"): each correction is
//!    time-scaled onto its segment (as `dba`'s splice) and its samples become
//!    observations `y(z_j) = Φ(z_j) w + ε`, ε ~ N(0, obs_std²); the motion is
//!    the mean of the conditioned distribution (§2.2, information form,
//!    [`Promp::condition`]). All corrections condition at once: the
//!    posterior does not depend on their order. Unlike a splice, the learned
//!    joint covariance carries a correction into the correlated rest of the
//!    motion, and the motion stays a smooth combination of the basis.
//!
//! Labels are not used by the fit (as with `dba`): they steer the label
//! strategies, which ask for corrections. `raw_average` is the unconditioned
//! mean. The prior (no demonstrations) is "no motion yet", an empty
//! trajectory, as `dba`'s; corrections without demonstrations are an error
//! ([`PrompError::NoDemonstrations`]).
//!
//! Our choices beyond the paper: a linear phase per demonstration (no phase
//! estimation), the mean duration as the executed duration, and a joint
//! covariance regularised by a constant prior variance.
//!
//! ```
//! use alfd_skill::{SkillDataset, Trajectory};
//! use alfd_learners::promp::{PrompParams, PrompSkill};
//! let t: Vec<f64> = (0..101).map(|i| i as f64 / 50.0).collect();
//! let demo = Trajectory { names: vec!["x".into()], data: t.iter().map(|&s| (s * 1.5).sin()).collect(), t };
//! let fit = |demos: Vec<Trajectory>| {
//!     let data = SkillDataset { demos, ..Default::default() };
//!     PrompSkill::new(PrompParams::default()).unwrap().fit_dataset(50.0, &data).unwrap()
//! };
//! // two identical demonstrations: the mean motion is that of one alone
//! let (one, two) = (fit(vec![demo.clone()]), fit(vec![demo.clone(), demo.clone()]));
//! assert_eq!(two.motion.len(), demo.len());
//! for i in 0..demo.len() {
//!     assert!((two.motion.sample(i)[0] - one.motion.sample(i)[0]).abs() < 1e-9);
//! }
//! ```

mod params;
#[expect(clippy::module_inception, reason = "the plugin's implementation file is named after the plugin")]
mod promp;

pub use params::PrompParams;
pub use promp::{Basis, KIND, Promp, PrompError, PrompSkill, correction_observations, fit_weights};

use alfd_framework::error::{ConfigError, RegistryError};
use alfd_framework::registry::Registry;

/// Registers the `promp` skill learner.
///
/// # Errors
/// [`RegistryError::Duplicate`] if `promp` is already registered.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    registry.domain_mut::<alfd_skill::Skill>()?.learners.add(
        KIND,
        "Probabilistic movement primitive: Gaussian basis, ridge weight mean/covariance, corrections by conditioning",
        |p: PrompParams, ctx| Ok(Box::new(PrompSkill::new(p).map_err(|e| ConfigError::from_param(ctx.key, e))?)),
    )
}

#[cfg(test)]
mod tests;
