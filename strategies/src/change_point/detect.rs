//! The change-point detector of Lekha's thesis §3.7.2 (see the [module docs](super)).

use alfd_skill::Trajectory;
use serde::{Deserialize, Serialize};

/// How the per-joint window statistics are combined into change points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Combine {
    /// One score per window: the root of the summed per-joint variances of
    /// the second derivative, `sqrt(Σ_j std_j²)` (the std of the joint-space
    /// acceleration vector); a window is a change point when its score is
    /// above the mean score of all windows.
    #[default]
    Norm,
    /// Per joint: a window is a change point of joint `j` when `std_j` is
    /// above the mean of joint `j`'s stds; a window is a change point when it
    /// is one for any joint. Joints whose mean std is below `1e-6` of the
    /// largest joint's are left out: their "changes" are rounding noise.
    Any,
}

/// One window of the detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// Start (s from the trajectory's first sample).
    pub start_s: f64,
    /// End (s; the next window's start, or the trajectory's end).
    pub end_s: f64,
    /// Standard deviation of the second derivative in this window, per the
    /// [`Combine`] rule's score (for [`Combine::Any`]: the largest
    /// `std_j / mean_j` ratio over joints, so the threshold is 1).
    pub score: f64,
    /// Above the threshold.
    pub change: bool,
}

/// Everything the detector computed: windows, threshold and merged change points.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Detection {
    /// The windows, in time order.
    pub windows: Vec<Window>,
    /// The threshold on [`Window::score`] (the mean score; 1 for [`Combine::Any`]).
    pub threshold: f64,
    /// Change points: maximal runs of adjacent windows above the threshold,
    /// as `(start_s, end_s)`.
    pub change_points: Vec<(f64, f64)>,
}

/// Second derivative (per dimension) at interior samples `1 .. n − 1`, by
/// the three-point formula for possibly uneven spacing. Row-major,
/// `(n − 2) × dims` values.
pub fn second_derivative(traj: &Trajectory) -> Vec<f64> {
    let (n, d) = (traj.len(), traj.dims());
    if n < 3 || d == 0 {
        return Vec::new();
    }
    let mut out = Vec::with_capacity((n - 2) * d);
    for i in 1..n - 1 {
        let (t0, t1, t2) = (traj.t[i - 1], traj.t[i], traj.t[i + 1]);
        let (a, b, c) = (traj.sample(i - 1), traj.sample(i), traj.sample(i + 1));
        for j in 0..d {
            let v1 = (c[j] - b[j]) / (t2 - t1);
            let v0 = (b[j] - a[j]) / (t1 - t0);
            out.push(2.0 * (v1 - v0) / (t2 - t0));
        }
    }
    out
}

/// Runs the detector (thesis §3.7.2): second derivative of each joint;
/// its standard deviation over consecutive windows of `window_s` seconds
/// (population std of the interior samples whose time falls in the window);
/// the mean of those stds as threshold; windows above it are change points,
/// adjacent ones merged.
///
/// Returns no windows for fewer than 3 samples, no dimensions, or a
/// `window_s` that is not a finite number > 0.
pub fn detect(traj: &Trajectory, window_s: f64, combine: Combine) -> Detection {
    let acc = second_derivative(traj);
    let d = traj.dims();
    if acc.is_empty() || !(window_s > 0.0 && window_s.is_finite()) {
        return Detection::default();
    }
    let t0 = traj.t[0];
    let duration = traj.duration();
    let count = ((duration / window_s - 1e-9).ceil().max(1.0)) as usize;
    // Per window and joint: sum, sum of squares, count of samples.
    let mut sum = vec![0.0; count * d];
    let mut sq = vec![0.0; count * d];
    let mut num = vec![0usize; count];
    for (i, row) in acc.chunks_exact(d).enumerate() {
        let tau = traj.t[i + 1] - t0;
        let k = ((tau / window_s + 1e-9).floor() as usize).min(count - 1);
        num[k] += 1;
        for (j, &v) in row.iter().enumerate() {
            sum[k * d + j] += v;
            sq[k * d + j] += v * v;
        }
    }
    // Per-window, per-joint std (two-pass would be more exact; accelerations
    // are O(1–100) and windows short, so the one-pass form loses nothing here).
    let mut std = vec![0.0; count * d];
    for k in 0..count {
        if num[k] < 2 {
            continue;
        }
        let m = num[k] as f64;
        for j in 0..d {
            let mean = sum[k * d + j] / m;
            std[k * d + j] = (sq[k * d + j] / m - mean * mean).max(0.0).sqrt();
        }
    }
    let (scores, threshold): (Vec<f64>, f64) = match combine {
        Combine::Norm => {
            let s: Vec<f64> =
                (0..count).map(|k| std[k * d..(k + 1) * d].iter().map(|x| x * x).sum::<f64>().sqrt()).collect();
            let mean = s.iter().sum::<f64>() / count as f64;
            (s, mean)
        }
        Combine::Any => {
            let means: Vec<f64> =
                (0..d).map(|j| (0..count).map(|k| std[k * d + j]).sum::<f64>() / count as f64).collect();
            let floor = 1e-6 * means.iter().copied().fold(0.0, f64::max);
            let s = (0..count)
                .map(|k| (0..d).filter(|&j| means[j] > floor).map(|j| std[k * d + j] / means[j]).fold(0.0, f64::max))
                .collect();
            (s, 1.0)
        }
    };
    let windows: Vec<Window> = scores
        .iter()
        .enumerate()
        .map(|(k, &score)| Window {
            start_s: k as f64 * window_s,
            end_s: ((k + 1) as f64 * window_s).min(duration),
            score,
            change: score > threshold,
        })
        .collect();
    let mut change_points: Vec<(f64, f64)> = Vec::new();
    let mut prev_change = false;
    for w in &windows {
        if w.change {
            match change_points.last_mut() {
                Some(last) if prev_change => last.1 = w.end_s,
                _ => change_points.push((w.start_s, w.end_s)),
            }
        }
        prev_change = w.change;
    }
    Detection { windows, threshold, change_points }
}

/// The change points of `traj` (thesis §3.7.2) as `(start_s, end_s)`
/// windows, seconds from its first sample: [`detect`] with
/// [`Combine::Norm`].
///
/// ```
/// use alfd_skill::Trajectory;
/// use alfd_strategies::change_point::change_points;
/// // x = t² / 2 until 1.2 s, then constant velocity: one switch of acceleration.
/// let t: Vec<f64> = (0..=300).map(|i| i as f64 / 100.0).collect();
/// let data = t.iter().map(|&t| if t < 1.2 { 0.5 * t * t } else { 1.2 * t - 0.72 }).collect();
/// let tr = Trajectory { names: vec!["x".into()], t, data };
/// assert_eq!(change_points(&tr, 0.5), vec![(1.0, 1.5)]);
/// ```
pub fn change_points(traj: &Trajectory, window_s: f64) -> Vec<(f64, f64)> {
    detect(traj, window_s, Combine::Norm).change_points
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skill_test_utils::sampled;

    /// A piecewise-quadratic signal whose acceleration switches between
    /// `accels[k]` at the `switches` times (s): the second derivative is
    /// constant between switches, so only the windows holding a switch have
    /// a non-zero std.
    fn piecewise(duration_s: f64, switches: &[f64], accels: &[f64]) -> Trajectory {
        assert_eq!(accels.len(), switches.len() + 1);
        let rate = 100.0;
        let n = (duration_s * rate).round() as usize + 1;
        let (mut x, mut v) = (0.0, 0.0);
        let dt = 1.0 / rate;
        let mut data = Vec::with_capacity(n);
        for i in 0..n {
            data.push(x);
            let t = i as f64 * dt;
            let a = accels[switches.iter().filter(|&&s| s <= t + 1e-12).count()];
            // exact integration of constant acceleration over the step
            x += v * dt + 0.5 * a * dt * dt;
            v += a * dt;
        }
        Trajectory { names: vec!["x".into()], t: (0..n).map(|i| i as f64 * dt).collect(), data }
    }

    #[test]
    fn finds_the_switching_windows_of_a_piecewise_signal() {
        // Switches at 1.3, 2.62 and 4.1 s: windows [1.0, 1.5], [2.5, 3.0], [4.0, 4.5].
        let tr = piecewise(6.0, &[1.3, 2.62, 4.1], &[2.0, -3.0, 1.0, -1.5]);
        let cps = change_points(&tr, 0.5);
        assert_eq!(cps, vec![(1.0, 1.5), (2.5, 3.0), (4.0, 4.5)]);
    }

    #[test]
    fn adjacent_windows_are_merged_and_window_length_is_honoured() {
        // Switches at 3.4 and 3.6 s fall into neighbouring 0.5 s windows.
        let tr = piecewise(6.0, &[1.1, 3.4, 3.6], &[1.0, -1.0, 2.0, 0.0]);
        assert_eq!(change_points(&tr, 0.5), vec![(1.0, 1.5), (3.0, 4.0)]);
        // With 1 s windows: [1, 2] and [3, 4].
        assert_eq!(change_points(&tr, 1.0), vec![(1.0, 2.0), (3.0, 4.0)]);
    }

    #[test]
    fn a_switch_in_one_joint_of_several_is_found() {
        // Joint 0 accelerates steadily; joint 1 switches at 2.2 s; joint 2 is a smooth sine
        // whose (small) acceleration varies everywhere.
        let tr = sampled(3, 4.0, 100.0, |t, j| match j {
            0 => 0.3 * t * t,
            1 => {
                if t < 2.2 {
                    t * t
                } else {
                    4.84 + 4.4 * (t - 2.2) - 2.0 * (t - 2.2) * (t - 2.2)
                }
            }
            _ => 0.01 * (3.0 * t).sin(),
        });
        for combine in [Combine::Norm, Combine::Any] {
            let det = detect(&tr, 0.5, combine);
            assert_eq!(det.windows.len(), 8);
            if combine == Combine::Norm {
                assert_eq!(det.change_points, vec![(2.0, 2.5)], "{combine:?}");
            } else {
                // Any: joint 2's sine has above-mean windows of its own too.
                assert!(det.change_points.iter().any(|&(a, b)| a <= 2.0 && b >= 2.5), "{:?}", det.change_points);
                assert!(det.change_points.len() >= 2, "{:?}", det.change_points);
            }
        }
    }

    #[test]
    fn window_stds_match_a_direct_computation() {
        let tr = sampled(2, 2.0, 100.0, |t, j| (t * (j + 1) as f64).sin() + t * t * t);
        let det = detect(&tr, 0.5, Combine::Norm);
        let acc = second_derivative(&tr);
        for (k, w) in det.windows.iter().enumerate() {
            let mut var_sum = 0.0;
            for j in 0..2 {
                let vals: Vec<f64> = (1..tr.len() - 1)
                    .filter(|&i| ((tr.t[i] / 0.5 + 1e-9).floor() as usize).min(3) == k)
                    .map(|i| acc[(i - 1) * 2 + j])
                    .collect();
                let m = vals.iter().sum::<f64>() / vals.len() as f64;
                var_sum += vals.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / vals.len() as f64;
            }
            assert!((w.score - var_sum.sqrt()).abs() < 1e-6 * (1.0 + w.score), "window {k}");
        }
        let mean = det.windows.iter().map(|w| w.score).sum::<f64>() / 4.0;
        assert!((det.threshold - mean).abs() < 1e-12);
        assert_eq!(det.windows.last().map(|w| w.end_s), Some(2.0));
    }

    #[test]
    fn second_derivative_of_a_parabola_is_constant_even_on_uneven_times() {
        let t = vec![0.0, 0.1, 0.25, 0.3, 0.5];
        let data = t.iter().map(|&t| 3.0 * t * t - t).collect();
        let tr = Trajectory { names: vec!["x".into()], t, data };
        for v in second_derivative(&tr) {
            assert!((v - 6.0).abs() < 1e-9, "{v}");
        }
    }

    #[test]
    fn degenerate_inputs_give_no_change_points() {
        let tr = sampled(1, 0.01, 100.0, |t, _| t);
        assert!(change_points(&tr, 0.5).is_empty());
        let tr = sampled(1, 3.0, 100.0, |t, _| t * t);
        assert!(change_points(&tr, 0.0).is_empty());
        assert!(change_points(&tr, f64::NAN).is_empty());
        // A resting arm: every std is 0, none above the mean.
        let rest = sampled(2, 3.0, 100.0, |_, j| 0.3 * j as f64);
        assert!(change_points(&rest, 0.5).is_empty());
        assert_eq!(detect(&rest, 0.5, Combine::Any).change_points, vec![]);
    }
}
