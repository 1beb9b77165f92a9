//! Checks, interpolation and resampling of [`Trajectory`] values.

use alfd_skill::Trajectory;

/// What is wrong with a trajectory.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// Fewer than 2 samples.
    #[error("has {len} samples, at least 2 are needed")]
    TooFewSamples {
        /// Number of samples.
        len: usize,
    },
    /// No dimension names.
    #[error("has no dimensions")]
    NoDimensions,
    /// Not the dimension of the others.
    #[error("has {got} dimensions, expected {expected}")]
    DimsMismatch {
        /// Dimension of the reference trajectory.
        expected: usize,
        /// Dimension of this one.
        got: usize,
    },
    /// Same dimension, other names (or order).
    #[error("has dimensions [{}], expected [{}]", got.join(", "), expected.join(", "))]
    NamesMismatch {
        /// Names of the reference trajectory.
        expected: Vec<String>,
        /// Names of this one.
        got: Vec<String>,
    },
    /// `data.len() ≠ t.len() × names.len()`.
    #[error("has {values} values for {samples} samples of {dims} dimensions")]
    Shape {
        /// Number of values.
        values: usize,
        /// Number of times.
        samples: usize,
        /// Number of names.
        dims: usize,
    },
    /// Times not finite and strictly increasing.
    #[error("time of sample {sample} is not finite or not after the previous one")]
    BadTimes {
        /// 0-based sample.
        sample: usize,
    },
    /// A NaN or infinite value.
    #[error("non-finite value at sample {sample}, dimension {dim}")]
    NonFinite {
        /// 0-based sample.
        sample: usize,
        /// 0-based dimension.
        dim: usize,
    },
}

/// Checks that `traj` has ≥ 2 samples, ≥ 1 dimension, consistent lengths,
/// finite strictly increasing times, finite values and, if given, exactly
/// the dimension names `names`.
///
/// # Errors
/// The first [`TrajectoryError`] found, in the order listed above.
pub fn check_trajectory(traj: &Trajectory, names: Option<&[String]>) -> Result<(), TrajectoryError> {
    let (n, d) = (traj.len(), traj.dims());
    if let Some(expected) = names {
        if d != expected.len() {
            return Err(TrajectoryError::DimsMismatch { expected: expected.len(), got: d });
        }
        if traj.names != expected {
            return Err(TrajectoryError::NamesMismatch { expected: expected.to_vec(), got: traj.names.clone() });
        }
    }
    if d == 0 {
        return Err(TrajectoryError::NoDimensions);
    }
    if traj.data.len() != n * d {
        return Err(TrajectoryError::Shape { values: traj.data.len(), samples: n, dims: d });
    }
    if n < 2 {
        return Err(TrajectoryError::TooFewSamples { len: n });
    }
    if let Some(sample) = super::smooth::bad_time(&traj.t) {
        return Err(TrajectoryError::BadTimes { sample });
    }
    if let Some(p) = traj.data.iter().position(|v| !v.is_finite()) {
        return Err(TrajectoryError::NonFinite { sample: p / d, dim: p % d });
    }
    Ok(())
}

/// True if consecutive samples are `1 / rate_hz` apart within 0.1 %.
pub fn is_sampled_at(traj: &Trajectory, rate_hz: f64) -> bool {
    let dt = 1.0 / rate_hz;
    traj.t.windows(2).all(|w| ((w[1] - w[0]) - dt).abs() <= 1e-3 * dt)
}

/// Linear interpolation of a checked trajectory at `time` (clamped to its
/// range) into `out`; `hint` is a sample index to start searching from
/// (returned updated, so increasing times cost O(1) each).
pub(crate) fn interpolate_at(traj: &Trajectory, time: f64, hint: usize, out: &mut [f64]) -> usize {
    let (t, d) = (&traj.t, traj.dims());
    let n = t.len();
    let mut p = hint.min(n - 2);
    while p > 0 && t[p] > time {
        p -= 1;
    }
    while p + 2 < n && t[p + 1] <= time {
        p += 1;
    }
    let f = ((time - t[p]) / (t[p + 1] - t[p])).clamp(0.0, 1.0);
    let (a, b) = (&traj.data[p * d..(p + 1) * d], &traj.data[(p + 1) * d..(p + 2) * d]);
    for ((o, x), y) in out.iter_mut().zip(a).zip(b) {
        *o = x + f * (y - x);
    }
    p
}

/// A checked trajectory linearly resampled at `rate_hz` from its first
/// time: `floor(duration · rate) + 1` samples at `t₀ + i / rate_hz`.
pub fn resample(traj: &Trajectory, rate_hz: f64) -> Trajectory {
    let d = traj.dims();
    let t0 = traj.t[0];
    let n = (traj.duration() * rate_hz + 1e-6).floor() as usize + 1;
    let mut t = Vec::with_capacity(n);
    let mut data = vec![0.0; n * d];
    let mut hint = 0;
    for (i, row) in data.chunks_exact_mut(d).enumerate() {
        let ti = t0 + i as f64 / rate_hz;
        t.push(ti);
        hint = interpolate_at(traj, ti, hint, row);
    }
    Trajectory { names: traj.names.clone(), t, data }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tr(t: Vec<f64>, data: Vec<f64>, d: usize) -> Trajectory {
        Trajectory { names: (0..d).map(|k| format!("q{k}")).collect(), t, data }
    }

    #[test]
    fn check_reports_each_problem() {
        let good = tr(vec![0.0, 0.1, 0.2], vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 2);
        assert_eq!(check_trajectory(&good, None), Ok(()));
        assert_eq!(check_trajectory(&good, Some(&good.names)), Ok(()));
        let names3: Vec<String> = vec!["a".into(), "b".into(), "c".into()];
        assert!(matches!(
            check_trajectory(&good, Some(&names3)),
            Err(TrajectoryError::DimsMismatch { expected: 3, got: 2 })
        ));
        let other: Vec<String> = vec!["q1".into(), "q0".into()];
        assert!(matches!(check_trajectory(&good, Some(&other)), Err(TrajectoryError::NamesMismatch { .. })));
        let one = tr(vec![0.0], vec![1.0, 2.0], 2);
        assert_eq!(check_trajectory(&one, None), Err(TrajectoryError::TooFewSamples { len: 1 }));
        let mut bad = good.clone();
        bad.t[2] = 0.05;
        assert_eq!(check_trajectory(&bad, None), Err(TrajectoryError::BadTimes { sample: 2 }));
        let mut bad = good.clone();
        bad.data[3] = f64::NAN;
        assert_eq!(check_trajectory(&bad, None), Err(TrajectoryError::NonFinite { sample: 1, dim: 1 }));
        let mut bad = good.clone();
        bad.data.push(0.0);
        assert!(matches!(check_trajectory(&bad, None), Err(TrajectoryError::Shape { .. })));
        let none = Trajectory { names: vec![], t: vec![0.0, 1.0], data: vec![] };
        assert_eq!(check_trajectory(&none, None), Err(TrajectoryError::NoDimensions));
    }

    #[test]
    fn resampling_interpolates_linearly() {
        let t = tr(vec![0.0, 0.5, 1.0], vec![0.0, 10.0, 1.0, 20.0, 3.0, 0.0], 2);
        let r = resample(&t, 4.0);
        assert_eq!(r.len(), 5);
        let want = [0.0, 10.0, 0.5, 15.0, 1.0, 20.0, 2.0, 10.0, 3.0, 0.0];
        for (a, b) in r.data.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        assert!(is_sampled_at(&r, 4.0));
        assert!(!is_sampled_at(&t, 4.0));
    }
}
