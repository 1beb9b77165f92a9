//! Gaussian smoothing of a trajectory, σ in seconds, per dimension.
//!
//! Output sample `i` is the weighted mean of the samples within `4σ` of
//! `t_i` with weights `exp(−(t_k − t_i)² / 2σ²)` computed from the sample
//! times, so uniform and non-uniform sampling are both handled, and on a
//! uniform grid the interior equals a direct convolution with the
//! normalised Gaussian kernel truncated at `4σ`.
//!
//! Near the ends the window runs out of samples; [`Edge`] decides what fills it:
//!
//! * [`Edge::PointReflect`] (default) — the odd extension: the signal is
//!   continued by point reflection through each endpoint (`2·x₀ − x_k` at
//!   time `2·t₀ − t_k`). Constants *and* straight lines pass unchanged, and
//!   each endpoint is kept exactly (its reflected pairs average back to it),
//!   so a smoothed motion still starts and ends at the demonstrated poses
//!   and a motion that is still moving at its ends is not bent toward its
//!   interior. Windows longer than the whole trajectory are renormalised
//!   over what the single reflection provides.
//! * [`Edge::Renormalise`] — the truncated kernel is renormalised over the
//!   samples that exist: constants pass unchanged and nothing is pulled
//!   toward zero, but near a sloped end the output is pulled toward the
//!   interior (by about `0.8σ` times the slope at the endpoint).

use alfd_skill::Trajectory;
use serde::{Deserialize, Serialize};

/// What fills the smoothing window beyond the ends of the trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Edge {
    /// Odd (point) reflection through each endpoint: keeps endpoints and
    /// straight lines exactly.
    #[default]
    PointReflect,
    /// Renormalised truncated kernel: the window is cut at the ends.
    Renormalise,
}

/// Why smoothing was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SmoothError {
    /// σ negative or not finite.
    #[error("smoothing sigma must be a finite number >= 0 s, got {value}")]
    BadSigma {
        /// The value.
        value: f64,
    },
    /// Data of the wrong length for the times and names.
    #[error("trajectory has {values} values for {samples} samples of {dims} dimensions")]
    Shape {
        /// Number of values.
        values: usize,
        /// Number of times.
        samples: usize,
        /// Number of names.
        dims: usize,
    },
    /// Times not finite and strictly increasing.
    #[error("trajectory times must be finite and strictly increasing (sample {sample})")]
    BadTimes {
        /// 0-based sample where it fails.
        sample: usize,
    },
}

/// Truncation radius of the kernel, in σ.
pub const TRUNCATE_SIGMAS: f64 = 4.0;

/// `traj` smoothed with a Gaussian of standard deviation `sigma_s` seconds;
/// `sigma_s = 0` (or fewer than 3 samples) returns it unchanged.
///
/// ```
/// use alfd_skill::Trajectory;
/// use alfd_learners::dba::{gaussian_smooth, Edge};
/// let line = Trajectory {
///     names: vec!["x".into()],
///     t: (0..50).map(|i| i as f64 * 0.01).collect(),
///     data: (0..50).map(|i| 1.0 + 0.5 * i as f64).collect(),
/// };
/// let s = gaussian_smooth(&line, 0.05, Edge::PointReflect).unwrap();
/// assert!(s.data.iter().zip(&line.data).all(|(a, b)| (a - b).abs() < 1e-9));
/// ```
///
/// # Errors
/// [`SmoothError`] for a bad σ, a data length that is not `len × dims`, or
/// times that are not finite and strictly increasing.
pub fn gaussian_smooth(traj: &Trajectory, sigma_s: f64, edge: Edge) -> Result<Trajectory, SmoothError> {
    if !(sigma_s >= 0.0 && sigma_s.is_finite()) {
        return Err(SmoothError::BadSigma { value: sigma_s });
    }
    let (n, d) = (traj.len(), traj.dims());
    if traj.data.len() != n * d {
        return Err(SmoothError::Shape { values: traj.data.len(), samples: n, dims: d });
    }
    if let Some(sample) = bad_time(&traj.t) {
        return Err(SmoothError::BadTimes { sample });
    }
    let mut out = traj.clone();
    if sigma_s > 0.0 && n >= 3 && d > 0 {
        out.data = smooth_values(&traj.t, &traj.data, d, sigma_s, edge);
    }
    Ok(out)
}

/// First sample whose time is not finite or not after the previous one.
pub(crate) fn bad_time(t: &[f64]) -> Option<usize> {
    if let Some(i) = t.iter().position(|x| !x.is_finite()) {
        return Some(i);
    }
    t.windows(2).position(|w| w[1] <= w[0]).map(|i| i + 1)
}

/// The smoothing itself; `t` strictly increasing, `data.len() = t.len() × d`, `n ≥ 1`.
fn smooth_values(t: &[f64], data: &[f64], d: usize, sigma: f64, edge: Edge) -> Vec<f64> {
    let n = t.len();
    // A hair beyond 4σ, so that on a uniform grid where 4σ is a whole number
    // of samples both boundary samples are in (float times would otherwise
    // decide each side differently and make the window asymmetric).
    let r = TRUNCATE_SIGMAS * sigma * (1.0 + 1e-9);
    let inv = 1.0 / (2.0 * sigma * sigma);
    let (t0, tn) = (t[0], t[n - 1]);
    let (x0, xn) = (&data[..d], &data[(n - 1) * d..]);
    let mut out = vec![0.0; n * d];
    let mut acc = vec![0.0; d];
    let mut lo = 0;
    let mut hi = 0;
    for i in 0..n {
        let ti = t[i];
        while t[lo] < ti - r {
            lo += 1;
        }
        while hi < n && t[hi] <= ti + r {
            hi += 1;
        }
        acc.fill(0.0);
        let mut wsum = 0.0;
        for k in lo..hi {
            let dt = t[k] - ti;
            let w = (-dt * dt * inv).exp();
            wsum += w;
            for (a, x) in acc.iter_mut().zip(&data[k * d..(k + 1) * d]) {
                *a += w * x;
            }
        }
        if edge == Edge::PointReflect {
            // Left mirror images 2·t0 − t_k (k ≥ 1), nearest first.
            for k in 1..n {
                let dt = (2.0 * t0 - t[k]) - ti;
                if dt < -r {
                    break;
                }
                let w = (-dt * dt * inv).exp();
                wsum += w;
                for ((a, x), e) in acc.iter_mut().zip(&data[k * d..(k + 1) * d]).zip(x0) {
                    *a += w * (2.0 * e - x);
                }
            }
            // Right mirror images 2·tn − t_k (k ≤ n − 2), nearest first.
            for k in (0..n - 1).rev() {
                let dt = (2.0 * tn - t[k]) - ti;
                if dt > r {
                    break;
                }
                let w = (-dt * dt * inv).exp();
                wsum += w;
                for ((a, x), e) in acc.iter_mut().zip(&data[k * d..(k + 1) * d]).zip(xn) {
                    *a += w * (2.0 * e - x);
                }
            }
        }
        for (o, a) in out[i * d..(i + 1) * d].iter_mut().zip(&acc) {
            *o = a / wsum;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traj(data: Vec<f64>, d: usize, dt: f64) -> Trajectory {
        let n = data.len() / d;
        Trajectory {
            names: (0..d).map(|k| format!("q{k}")).collect(),
            t: (0..n).map(|i| i as f64 * dt).collect(),
            data,
        }
    }

    fn wiggle(n: usize, d: usize) -> Vec<f64> {
        (0..n * d)
            .map(|v| ((v / d) as f64 * 0.37 + (v % d) as f64).sin() + 0.3 * ((v * 7919) % 13) as f64 / 13.0)
            .collect()
    }

    /// Direct convolution with the normalised truncated kernel, on sample indices.
    fn direct(x: &[f64], d: usize, sigma_samples: f64, i: usize) -> Vec<f64> {
        let r = (TRUNCATE_SIGMAS * sigma_samples).floor() as isize;
        let g: Vec<f64> = (-r..=r).map(|k| (-(k * k) as f64 / (2.0 * sigma_samples * sigma_samples)).exp()).collect();
        let norm: f64 = g.iter().sum();
        (0..d)
            .map(|c| (-r..=r).zip(&g).map(|(k, w)| w * x[(i as isize + k) as usize * d + c]).sum::<f64>() / norm)
            .collect()
    }

    #[test]
    fn interior_equals_direct_convolution() {
        let (n, d, dt) = (200, 3, 0.01);
        let sigma_samples = 2.3; // 4σ = 9.2 samples: no cell on the truncation edge
        let x = wiggle(n, d);
        for edge in [Edge::PointReflect, Edge::Renormalise] {
            let s = gaussian_smooth(&traj(x.clone(), d, dt), sigma_samples * dt, edge).unwrap();
            for i in 10..n - 10 {
                let want = direct(&x, d, sigma_samples, i);
                for (got, want) in s.data[i * d..(i + 1) * d].iter().zip(&want) {
                    assert!((got - want).abs() < 1e-12, "{edge:?} i={i}: {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn constant_stays_constant_including_edges() {
        for edge in [Edge::PointReflect, Edge::Renormalise] {
            let x: Vec<f64> = (0..60).flat_map(|_| [2.5, -1.0]).collect();
            let s = gaussian_smooth(&traj(x.clone(), 2, 0.01), 0.07, edge).unwrap();
            for (a, b) in s.data.iter().zip(&x) {
                assert!((a - b).abs() < 1e-12, "{edge:?}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn point_reflection_keeps_lines_and_endpoints() {
        let x: Vec<f64> = (0..80).map(|i| 3.0 - 0.2 * i as f64).collect();
        let s = gaussian_smooth(&traj(x.clone(), 1, 0.01), 0.05, Edge::PointReflect).unwrap();
        for (a, b) in s.data.iter().zip(&x) {
            assert!((a - b).abs() < 1e-10, "{a} vs {b}");
        }
        let w = wiggle(100, 2);
        let s = gaussian_smooth(&traj(w.clone(), 2, 0.01), 0.05, Edge::PointReflect).unwrap();
        for c in 0..2 {
            assert!((s.data[c] - w[c]).abs() < 1e-12);
            assert!((s.data[198 + c] - w[198 + c]).abs() < 1e-12);
        }
        // Renormalising bends a sloped end toward the interior instead.
        let r = gaussian_smooth(&traj(x.clone(), 1, 0.01), 0.05, Edge::Renormalise).unwrap();
        assert!((r.data[0] - x[0]).abs() > 0.1);
    }

    #[test]
    fn zero_sigma_is_identity() {
        let t = traj(wiggle(30, 4), 4, 0.02);
        assert_eq!(gaussian_smooth(&t, 0.0, Edge::PointReflect).unwrap(), t);
        assert_eq!(gaussian_smooth(&t, 0.0, Edge::Renormalise).unwrap(), t);
    }

    #[test]
    fn smoothing_lowers_noise() {
        let n = 400;
        let clean: Vec<f64> = (0..n).map(|i| (i as f64 * 0.02).sin()).collect();
        let noisy: Vec<f64> =
            clean.iter().enumerate().map(|(i, c)| c + 0.1 * (((i * 7919 + 13) % 101) as f64 / 50.0 - 1.0)).collect();
        let s = gaussian_smooth(&traj(noisy.clone(), 1, 0.01), 0.05, Edge::PointReflect).unwrap();
        let err = |x: &[f64]| x.iter().zip(&clean).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
        assert!(err(&s.data) < 0.2 * err(&noisy));
    }

    #[test]
    fn non_uniform_times_use_time_weights() {
        // A line sampled irregularly is still kept by point reflection... in
        // the interior (symmetric windows are not guaranteed near the ends).
        let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.01 + if i % 3 == 0 { 0.003 } else { 0.0 }).collect();
        let x: Vec<f64> = t.iter().map(|t| 2.0 * t).collect();
        let tr = Trajectory { names: vec!["x".into()], t, data: x.clone() };
        let s = gaussian_smooth(&tr, 0.03, Edge::Renormalise).unwrap();
        for (got, want) in s.data[20..80].iter().zip(&x[20..80]) {
            assert!((got - want).abs() < 0.01, "{got} vs {want}");
        }
    }

    #[test]
    fn rejects_bad_inputs() {
        let t = traj(wiggle(10, 1), 1, 0.1);
        assert!(matches!(gaussian_smooth(&t, -1.0, Edge::PointReflect), Err(SmoothError::BadSigma { .. })));
        assert!(matches!(gaussian_smooth(&t, f64::NAN, Edge::PointReflect), Err(SmoothError::BadSigma { .. })));
        let mut bad = t.clone();
        bad.t[4] = bad.t[3];
        assert!(matches!(gaussian_smooth(&bad, 0.1, Edge::PointReflect), Err(SmoothError::BadTimes { sample: 4 })));
        let mut bad = t.clone();
        bad.data.pop();
        assert!(matches!(gaussian_smooth(&bad, 0.1, Edge::PointReflect), Err(SmoothError::Shape { .. })));
    }
}
