//! The `dba` skill learner: demonstrations → DBA average → smoothing → corrections.

use super::average::{DbaError, DbaOptions, dba};
use super::params::DbaParams;
use super::smooth::{SmoothError, gaussian_smooth};
use super::splice::{SpliceError, splice};
use super::timing::timed_average;
use super::trajectory::{TrajectoryError, check_trajectory, is_sampled_at, resample};
use crate::dtw::Band;
use alfd_framework::error::{ParamError, PluginError};
use alfd_framework::learner::Learner;
use alfd_framework::params::Params;
use alfd_framework::rng::StreamRng;
use alfd_skill::{Skill, SkillDataset, SkillModel, SkillView, Trajectory};
use std::borrow::Cow;

/// Why the `dba` learner could not fit (each becomes a
/// [`PluginError::Precondition`] naming the learner).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DbaSkillError {
    /// The dataset has no whole demonstrations.
    #[error("no demonstrations to average")]
    NoDemonstrations,
    /// The view's sampling rate is not a finite number > 0.
    #[error("sampling rate must be a finite number > 0 Hz, got {rate_hz}")]
    BadRate {
        /// The rate.
        rate_hz: f64,
    },
    /// A demonstration is unusable or does not match the first one.
    #[error("demonstration {index} {source}")]
    Demo {
        /// 0-based demonstration.
        index: usize,
        /// What is wrong (dimension or names differ from demonstration 0,
        /// fewer than 2 samples, bad times or values).
        source: TrajectoryError,
    },
    /// A correction cannot be spliced in.
    #[error("correction {index}: {source}")]
    Correction {
        /// 0-based correction.
        index: usize,
        /// Why.
        source: SpliceError,
    },
    /// DBA itself failed (cannot happen on checked demonstrations).
    #[error(transparent)]
    Dba(#[from] DbaError),
    /// Smoothing failed (cannot happen on checked trajectories).
    #[error(transparent)]
    Smooth(#[from] SmoothError),
}

impl From<DbaSkillError> for PluginError {
    fn from(e: DbaSkillError) -> Self {
        PluginError::precondition("dba", e.to_string())
    }
}

/// The `dba` learner (see the [module docs](super)).
#[derive(Debug, Clone)]
pub struct DbaSkill {
    params: DbaParams,
    band: Band,
}

impl DbaSkill {
    /// A learner with validated `params`.
    ///
    /// # Errors
    /// The first parameter that fails [`DbaParams::validate`].
    pub fn new(params: DbaParams) -> Result<Self, ParamError> {
        params.check()?;
        let band =
            Band::from_param(params.band).map_err(|_| ParamError::new("band", params.band, "a finite number >= 0"))?;
        Ok(Self { params, band })
    }

    /// The parameters.
    pub fn params(&self) -> &DbaParams {
        &self.params
    }

    /// Fits the model for demonstrations sampled at (or resampled to) `rate_hz`.
    ///
    /// 1. Checks the demonstrations: at least one; every one with the first
    ///    one's dimension names, ≥ 2 samples, strictly increasing times and
    ///    finite values.
    /// 2. Resamples (linearly) every demonstration not already sampled at
    ///    `rate_hz`, so all share one rate.
    /// 3. DBA → the raw average, on the time axis `timing` chooses
    ///    ([`DbaTiming`](super::DbaTiming): by default the mean time of the
    ///    aligned demonstration samples, resampled at `rate_hz`).
    /// 4. Gaussian smoothing (σ = `smoothing_s`) → the motion.
    /// 5. Splices every correction in dataset order (each smoothed with the
    ///    same σ first: a correction is a single demonstration, as noisy as
    ///    any other).
    ///
    /// # Errors
    /// [`DbaSkillError`] naming the offending demonstration or correction.
    pub fn fit_dataset(&self, rate_hz: f64, data: &SkillDataset) -> Result<SkillModel, DbaSkillError> {
        if !(rate_hz > 0.0 && rate_hz.is_finite()) {
            return Err(DbaSkillError::BadRate { rate_hz });
        }
        let first = data.demos.first().ok_or(DbaSkillError::NoDemonstrations)?;
        for (index, demo) in data.demos.iter().enumerate() {
            check_trajectory(demo, Some(&first.names)).map_err(|source| DbaSkillError::Demo { index, source })?;
        }
        let demos: Vec<Cow<'_, Trajectory>> = data
            .demos
            .iter()
            .map(|d| if is_sampled_at(d, rate_hz) { Cow::Borrowed(d) } else { Cow::Owned(resample(d, rate_hz)) })
            .collect();
        let dims = first.dims();
        let seqs: Vec<&[f64]> = demos.iter().map(|d| d.data.as_slice()).collect();
        let p = &self.params;
        let opts = DbaOptions { band: self.band, init: p.init, max_iter: p.max_iter, tolerance: p.tolerance };
        let r = dba(&seqs, dims, &opts)?;
        let lens: Vec<usize> = demos.iter().map(|d| d.len()).collect();
        let raw = timed_average(r, &lens, &first.names, rate_hz, p.timing);
        let mut motion = gaussian_smooth(&raw, p.smoothing_s, p.smoothing_edge)?;
        for (index, (segment, correction)) in data.corrections.iter().enumerate() {
            let err = |source| DbaSkillError::Correction { index, source };
            check_trajectory(correction, Some(&motion.names)).map_err(|e| err(SpliceError::Correction(e)))?;
            let smoothed = gaussian_smooth(correction, p.smoothing_s, p.smoothing_edge)?;
            splice(&mut motion, *segment, &smoothed, p.blend_s).map_err(err)?;
        }
        Ok(SkillModel { motion, raw_average: Some(raw) })
    }
}

impl Learner<Skill> for DbaSkill {
    fn name(&self) -> &'static str {
        "dba"
    }

    /// Deterministic: the random stream is not used. Without any
    /// demonstration or correction the model is the prior "no motion yet":
    /// an empty trajectory with the view's dimension names (the learner
    /// contract asks for a prior; the experiment loop fits one before a seed
    /// set of demonstrations is chosen). Corrections without demonstrations
    /// stay an error ([`DbaSkillError::NoDemonstrations`]).
    fn fit(&self, view: &SkillView, data: &SkillDataset, _rng: &mut StreamRng) -> Result<SkillModel, PluginError> {
        if data.demos.is_empty() && data.corrections.is_empty() {
            let motion = Trajectory { names: view.names.clone(), t: Vec::new(), data: Vec::new() };
            return Ok(SkillModel { motion, raw_average: None });
        }
        Ok(self.fit_dataset(view.rate_hz, data)?)
    }
}
