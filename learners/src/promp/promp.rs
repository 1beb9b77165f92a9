//! The ProMP: basis, per-demonstration ridge fits, the weight
//! distribution, conditioning on corrections, and the `promp` learner.

use super::params::PrompParams;
use crate::dba::{TrajectoryError, check_trajectory};
use alfd_framework::error::{ParamError, PluginError};
use alfd_framework::learner::Learner;
use alfd_framework::params::Params;
use alfd_framework::rng::StreamRng;
use alfd_skill::{Segment, Skill, SkillDataset, SkillModel, SkillView, Trajectory};

/// Registry name of the learner.
pub const KIND: &str = "promp";

/// Why the `promp` learner could not fit (each becomes a
/// [`PluginError::Precondition`] naming the learner).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PrompError {
    /// The dataset has no whole demonstrations.
    #[error("no demonstrations to fit a movement primitive to")]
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
        /// What is wrong.
        source: TrajectoryError,
    },
    /// A correction is unusable: wrong dimensions, too few samples, or a
    /// segment that is not a finite non-empty range.
    #[error("correction {index}: {reason}")]
    Correction {
        /// 0-based correction.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// A linear system was not positive definite (cannot happen with
    /// positive `ridge` and `prior_std` and finite data).
    #[error("a ProMP linear system is not positive definite (pivot {pivot})")]
    NotPositiveDefinite {
        /// The failing pivot.
        pivot: usize,
    },
}

impl From<PrompError> for PluginError {
    fn from(e: PrompError) -> Self {
        PluginError::precondition(KIND, e.to_string())
    }
}

/// The normalised Gaussian basis over the phase [0, 1]: `basis` centres
/// `c_b = b / (basis − 1)`, width `h = width / (basis − 1)`,
/// `φ_b(z) = exp(−(z − c_b)² / 2h²) / Σ_b' exp(−(z − c_b')² / 2h²)`
/// (Paraschos et al. 2013, §2.1: normalised Gaussians for stroke-based
/// movements).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Basis {
    /// Number of basis functions.
    pub n: usize,
    /// Width in phase units.
    pub h: f64,
}

impl Basis {
    /// The basis of `params`.
    pub fn of(params: &PrompParams) -> Self {
        let spacing = 1.0 / (params.basis - 1) as f64;
        Self { n: params.basis, h: params.width * spacing }
    }

    /// `φ(z)` into `out` (length `n`); `z` is clamped to [0, 1].
    pub fn eval(&self, z: f64, out: &mut [f64]) {
        let z = z.clamp(0.0, 1.0);
        let spacing = 1.0 / (self.n - 1) as f64;
        // subtract the largest exponent (the nearest centre) so that the
        // normalising sum is at least 1 even for very narrow widths
        let nearest = (z / spacing).round() * spacing;
        let top = -(z - nearest).powi(2) / (2.0 * self.h * self.h);
        let mut sum = 0.0;
        for (b, o) in out.iter_mut().enumerate() {
            let c = b as f64 * spacing;
            *o = (-(z - c).powi(2) / (2.0 * self.h * self.h) - top).exp();
            sum += *o;
        }
        for o in out.iter_mut() {
            *o /= sum;
        }
    }
}

/// A ProMP: the Gaussian over weight vectors `w ~ N(μ, Σ)` with
/// `y_d(z) = φ(z)ᵀ w_d` for every dimension d (weights dimension-major:
/// `w[d · n + b]`), and the mean duration of the demonstrations.
#[derive(Debug, Clone, PartialEq)]
pub struct Promp {
    /// The basis.
    pub basis: Basis,
    /// Dimension names.
    pub names: Vec<String>,
    /// Mean weights, `dims × n`.
    pub mean: Vec<f64>,
    /// Weight covariance, `(dims · n)²` row-major: the demonstrations'
    /// (population) covariance plus `prior_std² · I`.
    pub cov: Vec<f64>,
    /// Mean demonstration duration, s.
    pub duration_s: f64,
}

/// Ridge least squares of one demonstration onto the basis:
/// `w_d = (ΦᵀΦ + λ I)⁻¹ Φᵀ y_d` with `Φ[i, b] = φ_b(z_i)`, phase
/// `z_i = (t_i − t_0) / (t_last − t_0)` and `λ = ridge × samples`.
/// Returns the weights dimension-major (`dims × n`).
pub fn fit_weights(basis: &Basis, demo: &Trajectory, ridge: f64) -> Result<Vec<f64>, PrompError> {
    let (n, d, len) = (basis.n, demo.dims(), demo.len());
    let (t0, dur) = (demo.t[0], demo.duration());
    let mut gram = vec![0.0f64; n * n];
    let mut rhs = vec![0.0f64; n * d];
    let mut phi = vec![0.0f64; n];
    for i in 0..len {
        basis.eval(if dur > 0.0 { (demo.t[i] - t0) / dur } else { 0.0 }, &mut phi);
        for a in 0..n {
            for b in 0..n {
                gram[a * n + b] += phi[a] * phi[b];
            }
            for k in 0..d {
                rhs[a * d + k] += phi[a] * demo.sample(i)[k];
            }
        }
    }
    let lambda = ridge * len as f64;
    for a in 0..n {
        gram[a * n + a] += lambda;
    }
    cholesky(&mut gram, n)?;
    let mut out = vec![0.0f64; n * d];
    let mut col = vec![0.0f64; n];
    for k in 0..d {
        for a in 0..n {
            col[a] = rhs[a * d + k];
        }
        solve_cholesky(&gram, n, &mut col);
        out[k * n..(k + 1) * n].copy_from_slice(&col);
    }
    Ok(out)
}

impl Promp {
    /// Fits the weight distribution to `demos` (checked, at least one):
    /// per-demonstration ridge fits ([`fit_weights`]), their mean, and their
    /// population covariance plus `prior_std² · I`.
    pub fn fit(params: &PrompParams, demos: &[Trajectory]) -> Result<Self, PrompError> {
        let first = demos.first().ok_or(PrompError::NoDemonstrations)?;
        for (index, demo) in demos.iter().enumerate() {
            check_trajectory(demo, Some(&first.names)).map_err(|source| PrompError::Demo { index, source })?;
        }
        let basis = Basis::of(params);
        let weights: Vec<Vec<f64>> =
            demos.iter().map(|d| fit_weights(&basis, d, params.ridge)).collect::<Result<_, _>>()?;
        let m = weights[0].len();
        let count = weights.len() as f64;
        let mut mean = vec![0.0f64; m];
        for w in &weights {
            for (a, x) in mean.iter_mut().zip(w) {
                *a += x;
            }
        }
        mean.iter_mut().for_each(|a| *a /= count);
        let mut cov = vec![0.0f64; m * m];
        for w in &weights {
            for a in 0..m {
                let da = w[a] - mean[a];
                for b in 0..m {
                    cov[a * m + b] += da * (w[b] - mean[b]);
                }
            }
        }
        let prior = params.prior_std * params.prior_std;
        for a in 0..m {
            for b in 0..m {
                cov[a * m + b] /= count;
            }
            cov[a * m + a] += prior;
        }
        let duration_s = demos.iter().map(Trajectory::duration).sum::<f64>() / count;
        Ok(Self { basis, names: first.names.clone(), mean, cov, duration_s })
    }

    /// The trajectory of weights `w` (dimension-major) sampled at `rate_hz`
    /// over the mean duration, times `i / rate_hz` from 0.
    pub fn trajectory(&self, w: &[f64], rate_hz: f64) -> Trajectory {
        let (n, d) = (self.basis.n, self.names.len());
        let samples = (self.duration_s * rate_hz + 1e-6).floor() as usize + 1;
        let mut phi = vec![0.0f64; n];
        let mut t = Vec::with_capacity(samples);
        let mut data = Vec::with_capacity(samples * d);
        for i in 0..samples {
            let ti = i as f64 / rate_hz;
            t.push(ti);
            self.basis.eval(if self.duration_s > 0.0 { ti / self.duration_s } else { 0.0 }, &mut phi);
            for k in 0..d {
                data.push(phi.iter().zip(&w[k * n..(k + 1) * n]).map(|(p, x)| p * x).sum());
            }
        }
        Trajectory { names: self.names.clone(), t, data }
    }

    /// The posterior mean weights given observations `(phase, values)` with
    /// independent noise `obs_std` per value (Paraschos et al. 2013, §2.2
    /// eq. 5, in information form): `μ' = (Σ⁻¹ + G)⁻¹ (Σ⁻¹ μ + b)` with
    /// `G = Σ_j H_jᵀ H_j / σ²` and `b = Σ_j H_jᵀ y_j / σ²`, `H_j` the
    /// block-diagonal basis row of phase `z_j`. The mean alone without
    /// observations.
    pub fn condition(&self, observations: &[(f64, Vec<f64>)], obs_std: f64) -> Result<Vec<f64>, PrompError> {
        if observations.is_empty() {
            return Ok(self.mean.clone());
        }
        let (n, d) = (self.basis.n, self.names.len());
        let m = n * d;
        let mut chol = self.cov.clone();
        cholesky(&mut chol, m)?;
        // P = Σ⁻¹ column by column, r = Σ⁻¹ μ
        let mut precision = vec![0.0f64; m * m];
        let mut col = vec![0.0f64; m];
        for j in 0..m {
            col.fill(0.0);
            col[j] = 1.0;
            solve_cholesky(&chol, m, &mut col);
            for i in 0..m {
                precision[i * m + j] = col[i];
            }
        }
        let mut r = self.mean.clone();
        solve_cholesky(&chol, m, &mut r);
        let inv = 1.0 / (obs_std * obs_std);
        let mut phi = vec![0.0f64; n];
        for (z, y) in observations {
            self.basis.eval(*z, &mut phi);
            for (k, yk) in y.iter().enumerate().take(d) {
                let off = k * n;
                for a in 0..n {
                    for b in 0..n {
                        precision[(off + a) * m + off + b] += inv * phi[a] * phi[b];
                    }
                    r[off + a] += inv * phi[a] * yk;
                }
            }
        }
        cholesky(&mut precision, m)?;
        solve_cholesky(&precision, m, &mut r);
        Ok(r)
    }
}

/// The observations of one correction for [`Promp::condition`]: its
/// samples time-scaled onto the segment (as the `dba` learner's splice),
/// each at phase `(start + (t − t₀)/duration · (end − start)) / motion_s`.
pub fn correction_observations(segment: Segment, correction: &Trajectory, motion_s: f64) -> Vec<(f64, Vec<f64>)> {
    let (t0, dur) = (correction.t[0], correction.duration());
    let span = segment.end_s - segment.start_s;
    (0..correction.len())
        .map(|j| {
            let frac = if dur > 0.0 { (correction.t[j] - t0) / dur } else { 0.0 };
            let z = if motion_s > 0.0 { (segment.start_s + frac * span) / motion_s } else { 0.0 };
            (z, correction.sample(j).to_vec())
        })
        .collect()
}

/// In-place Cholesky factorisation `a = L Lᵀ` of a symmetric positive
/// definite `n × n` row-major matrix (the lower triangle becomes L).
/// Sequential, so results are reproducible.
fn cholesky(a: &mut [f64], n: usize) -> Result<(), PrompError> {
    for j in 0..n {
        let mut s = a[j * n + j];
        for k in 0..j {
            s -= a[j * n + k] * a[j * n + k];
        }
        if s.is_nan() || s <= 0.0 {
            return Err(PrompError::NotPositiveDefinite { pivot: j });
        }
        let l = s.sqrt();
        a[j * n + j] = l;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / l;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ x = b` in place with the factor of [`cholesky`].
fn solve_cholesky(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

/// The `promp` learner (see the [module docs](super)).
#[derive(Debug, Clone)]
pub struct PrompSkill {
    params: PrompParams,
}

impl PrompSkill {
    /// A learner with validated `params`.
    ///
    /// # Errors
    /// The first parameter that fails [`PrompParams::validate`].
    pub fn new(params: PrompParams) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self { params })
    }

    /// The parameters.
    pub fn params(&self) -> &PrompParams {
        &self.params
    }

    /// Fits the ProMP to the demonstrations, conditions it on every
    /// correction at once, and samples the posterior mean at `rate_hz`
    /// (the motion) and the prior mean (the raw average).
    ///
    /// # Errors
    /// [`PrompError`] naming the offending demonstration or correction.
    pub fn fit_dataset(&self, rate_hz: f64, data: &SkillDataset) -> Result<SkillModel, PrompError> {
        if !(rate_hz > 0.0 && rate_hz.is_finite()) {
            return Err(PrompError::BadRate { rate_hz });
        }
        let promp = Promp::fit(&self.params, &data.demos)?;
        let motion_s = promp.duration_s;
        let mut observations = Vec::new();
        for (index, (segment, correction)) in data.corrections.iter().enumerate() {
            let err = |reason: String| PrompError::Correction { index, reason };
            check_trajectory(correction, Some(&promp.names)).map_err(|e| err(e.to_string()))?;
            if !(segment.start_s.is_finite() && segment.end_s.is_finite() && segment.end_s > segment.start_s) {
                return Err(err(format!(
                    "segment {}..{} s is not a finite non-empty range",
                    segment.start_s, segment.end_s
                )));
            }
            observations.extend(correction_observations(*segment, correction, motion_s));
        }
        let posterior = promp.condition(&observations, self.params.obs_std)?;
        let motion = promp.trajectory(&posterior, rate_hz);
        let raw = promp.trajectory(&promp.mean, rate_hz);
        Ok(SkillModel { motion, raw_average: Some(raw) })
    }
}

impl Learner<Skill> for PrompSkill {
    fn name(&self) -> &'static str {
        KIND
    }

    /// Deterministic: the random stream is not used. Without demonstrations
    /// or corrections the model is the prior "no motion yet" (as `dba`'s).
    fn fit(&self, view: &SkillView, data: &SkillDataset, _rng: &mut StreamRng) -> Result<SkillModel, PluginError> {
        if data.demos.is_empty() && data.corrections.is_empty() {
            let motion = Trajectory { names: view.names.clone(), t: Vec::new(), data: Vec::new() };
            return Ok(SkillModel { motion, raw_average: None });
        }
        Ok(self.fit_dataset(view.rate_hz, data)?)
    }
}
