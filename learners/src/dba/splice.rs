//! Splicing a corrective demonstration into a motion.
//!
//! A correction answers "show me this part again" for a segment
//! `[start_s, end_s]` of the motion (seconds from its first sample). It is
//! **time-scaled** onto the segment: its own first-to-last time span is
//! mapped linearly onto `[start_s, end_s]` and it is sampled at the
//! motion's sample times there. The motion therefore keeps its clock and its
//! length, so the change points, the other segments and any later
//! correction (all expressed on that clock) stay valid; keeping the
//! teacher's own duration instead would shift everything after the segment.
//! The price is that the correction is played slightly faster or slower than
//! demonstrated, which for a segment between two change points is the
//! smaller distortion.
//!
//! Both seams blend over `blend_s` seconds with the smooth weight
//! `w(x) = (1 − cos(π·x / blend_s)) / 2`:
//! * **start seam**, inside the segment: the motion is cross-faded into the
//!   correction, `m + w(x)·(c − m)` with `x` the time since `start_s` (the
//!   motion is unchanged at the seam; from `blend_s` on it is the correction);
//! * **end seam**, after the segment: the correction is kept up to `end_s`
//!   (the segment's goal, where the arm stops, is the teacher's), and the
//!   rest of the motion is shifted by the gap `Δ = c(end_s) − m(end_s)`,
//!   fading out, `m + (1 − w(x))·Δ` with `x` the time since `end_s`. Blending
//!   inside the segment instead would pull the motion back to its old state
//!   at `end_s` — exactly where a subtask's corrected goal is.
//!
//! So the motion is continuous at both seams, nothing before the segment and
//! nothing from `end_s + blend_s` on moves. The start blend is capped at half
//! the segment. A segment reaching past the end of the motion has no end
//! seam (the motion ends in the correction); one starting at 0 no start seam.

use super::trajectory::{TrajectoryError, check_trajectory, interpolate_at};
use alfd_skill::{Segment, Trajectory};

/// Why a splice was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SpliceError {
    /// The segment is empty, reversed, not finite, or outside the motion.
    #[error("segment [{start_s}, {end_s}] s is empty or outside the motion (0 to {duration_s} s)")]
    BadSegment {
        /// Segment start (s).
        start_s: f64,
        /// Segment end (s).
        end_s: f64,
        /// Duration of the motion (s).
        duration_s: f64,
    },
    /// A blend time that is negative or not finite.
    #[error("blend must be a finite number >= 0 s, got {value}")]
    BadBlend {
        /// The value.
        value: f64,
    },
    /// The motion is not a valid trajectory.
    #[error("motion {0}")]
    Motion(TrajectoryError),
    /// The correction is not a valid trajectory with the motion's dimensions.
    #[error("correction {0}")]
    Correction(TrajectoryError),
}

/// Cross-fade weight at distance `x ≥ 0` from the nearer seam.
fn weight(x: f64, blend: f64) -> f64 {
    if blend <= 0.0 || x >= blend { 1.0 } else { 0.5 - 0.5 * (std::f64::consts::PI * x / blend).cos() }
}

/// Splices `correction` into `motion` over `segment`, in place (see the
/// module docs for time-scaling and blending).
///
/// ```
/// use alfd_skill::{Segment, Trajectory};
/// use alfd_learners::dba::splice;
/// let line = |n: usize, v: f64| Trajectory {
///     names: vec!["x".into()],
///     t: (0..n).map(|i| i as f64 * 0.01).collect(),
///     data: vec![v; n],
/// };
/// let mut motion = line(301, 0.0); // 3 s at 100 Hz
/// let correction = line(150, 1.0); // 1.49 s of "1.0", scaled onto 1 s
/// splice(&mut motion, Segment { start_s: 1.0, end_s: 2.0 }, &correction, 0.2).unwrap();
/// assert_eq!(motion.data[50], 0.0); // before the segment
/// assert_eq!(motion.data[150], 1.0); // its middle
/// assert!(motion.data[105] > 0.0 && motion.data[105] < 1.0); // blending in
/// assert_eq!(motion.data[200], 1.0); // its end: the correction's goal
/// assert!(motion.data[210] > 0.0 && motion.data[210] < 1.0); // fading out after it
/// assert_eq!(motion.data[230], 0.0); // untouched from end + blend on
/// ```
///
/// # Errors
/// [`SpliceError`] for an invalid motion or correction (fewer than 2
/// samples, other dimension names, bad times or values), a bad segment or a
/// bad blend time. The motion is unchanged on error.
pub fn splice(
    motion: &mut Trajectory,
    segment: Segment,
    correction: &Trajectory,
    blend_s: f64,
) -> Result<(), SpliceError> {
    check_trajectory(motion, None).map_err(SpliceError::Motion)?;
    check_trajectory(correction, Some(&motion.names)).map_err(SpliceError::Correction)?;
    if !(blend_s >= 0.0 && blend_s.is_finite()) {
        return Err(SpliceError::BadBlend { value: blend_s });
    }
    let Segment { start_s, end_s } = segment;
    let duration_s = motion.duration();
    let bad = SpliceError::BadSegment { start_s, end_s, duration_s };
    if !(start_s.is_finite() && end_s.is_finite() && end_s > start_s) || start_s >= duration_s || end_s <= 0.0 {
        return Err(bad);
    }
    let seg = end_s - start_s;
    let blend = blend_s.min(seg / 2.0);
    let d = motion.dims();
    let t0 = motion.t[0];
    let (c0, cdur) = (correction.t[0], correction.duration());
    // The end-seam gap, from the motion before it is changed.
    let gap: Option<Vec<f64>> = (end_s < duration_s).then(|| {
        let mut at_end = vec![0.0; d];
        interpolate_at(motion, t0 + end_s, 0, &mut at_end);
        let last = correction.sample(correction.len() - 1);
        last.iter().zip(&at_end).map(|(c, m)| c - m).collect()
    });
    let mut value = vec![0.0; d];
    let mut hint = 0;
    for (ti, row) in motion.t.iter().zip(motion.data.chunks_exact_mut(d)) {
        let tau = ti - t0;
        if tau < start_s {
            continue;
        }
        if tau > end_s {
            let x = tau - end_s;
            match &gap {
                Some(g) if blend_s > 0.0 && x < blend_s => {
                    let keep = 1.0 - weight(x, blend_s);
                    for (m, dg) in row.iter_mut().zip(g) {
                        *m += keep * dg;
                    }
                }
                _ => {}
            }
            if x >= blend_s {
                break;
            }
            continue;
        }
        let u = (tau - start_s) / seg;
        hint = interpolate_at(correction, c0 + u * cdur, hint, &mut value);
        let w = if start_s <= 0.0 { 1.0 } else { weight(tau - start_s, blend) };
        for (m, c) in row.iter_mut().zip(&value) {
            *m += w * (c - *m);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.01;

    fn traj(n: usize, f: impl Fn(f64) -> [f64; 2]) -> Trajectory {
        let t: Vec<f64> = (0..n).map(|i| i as f64 * DT).collect();
        let data = t.iter().flat_map(|&t| f(t)).collect();
        Trajectory { names: vec!["a".into(), "b".into()], t, data }
    }

    fn max_jump(x: &Trajectory) -> f64 {
        x.data
            .chunks_exact(2)
            .zip(x.data.chunks_exact(2).skip(1))
            .flat_map(|(p, q)| [(p[0] - q[0]).abs(), (p[1] - q[1]).abs()])
            .fold(0.0, f64::max)
    }

    #[test]
    fn continuous_at_seams_correction_inside_untouched_outside() {
        let motion = traj(401, |t| [t.sin(), (2.0 * t).cos()]);
        // The teacher redoes [1.5, 2.5] s more slowly (1.6 s) and 0.3 rad off.
        let corr = Trajectory {
            names: motion.names.clone(),
            t: (0..161).map(|i| 7.0 + i as f64 * DT).collect(),
            data: (0..161)
                .flat_map(|i| {
                    let t = 1.5 + i as f64 * DT / 1.6;
                    [t.sin() + 0.3, (2.0 * t).cos() - 0.3]
                })
                .collect(),
        };
        let mut m = motion.clone();
        splice(&mut m, Segment { start_s: 1.5, end_s: 2.5 }, &corr, 0.2).unwrap();
        assert_eq!(m.len(), motion.len());
        assert_eq!(m.t, motion.t);
        // Continuity: the natural step is <= 0.02; the offset 0.3 faded over
        // 20 samples adds at most 0.3 * pi / 40 ~ 0.024 per sample.
        let natural = max_jump(&motion);
        let jump = max_jump(&m);
        assert!(jump < natural + 0.03, "jump {jump} vs natural {natural}");
        // Untouched before the segment and from its end + blend on (bit for bit).
        for i in (0..150).chain(271..401) {
            assert_eq!(m.sample(i), motion.sample(i), "sample {i}");
        }
        // The correction (time-scaled) from the start blend to the segment's end.
        for i in 175..=250 {
            let t = i as f64 * DT;
            let want = [t.sin() + 0.3, (2.0 * t).cos() - 0.3];
            for c in 0..2 {
                assert!((m.sample(i)[c] - want[c]).abs() < 1e-4, "sample {i}: {:?} vs {want:?}", m.sample(i));
            }
        }
        // Partly blended near the seams: inside the start one, after the end one.
        assert!((m.sample(160)[0] - motion.sample(160)[0]).abs() > 0.01);
        assert!((m.sample(160)[0] - (1.6f64.sin() + 0.3)).abs() > 0.01);
        let (after, old) = (m.sample(260)[0], motion.sample(260)[0]);
        assert!(after - old > 0.05 && after - old < 0.25, "{after} vs {old}: the 0.3 offset half faded");
    }

    #[test]
    fn segment_at_the_end_has_no_end_seam() {
        let motion = traj(101, |_| [0.0, 0.0]);
        let corr = traj(11, |_| [1.0, 1.0]);
        let mut m = motion.clone();
        splice(&mut m, Segment { start_s: 0.5, end_s: 5.0 }, &corr, 0.1).unwrap();
        assert_eq!(m.sample(100), &[1.0, 1.0]);
        assert_eq!(m.sample(50), &[0.0, 0.0]);
        assert!(max_jump(&m) < 0.2);
        // From the start: no start seam; the end seam fades the gap out after 0.5 s.
        let mut m = motion.clone();
        splice(&mut m, Segment { start_s: 0.0, end_s: 0.5 }, &corr, 0.1).unwrap();
        assert_eq!(m.sample(0), &[1.0, 1.0]);
        assert_eq!(m.sample(50), &[1.0, 1.0]);
        assert!(m.sample(55)[0] > 0.0 && m.sample(55)[0] < 1.0);
        assert_eq!(m.sample(60), &[0.0, 0.0]);
        assert!(max_jump(&m) < 0.2);
    }

    #[test]
    fn rejects_bad_segments_blends_and_corrections() {
        let motion = traj(101, |t| [t, t]);
        let corr = traj(11, |t| [t, t]);
        for (s, e) in [(0.5, 0.5), (0.6, 0.5), (f64::NAN, 0.5), (2.0, 3.0), (-2.0, -1.0)] {
            let mut m = motion.clone();
            assert!(
                matches!(
                    splice(&mut m, Segment { start_s: s, end_s: e }, &corr, 0.1),
                    Err(SpliceError::BadSegment { .. })
                ),
                "[{s}, {e}]"
            );
            assert_eq!(m, motion);
        }
        let seg = Segment { start_s: 0.2, end_s: 0.6 };
        let mut m = motion.clone();
        assert!(matches!(splice(&mut m, seg, &corr, -0.1), Err(SpliceError::BadBlend { .. })));
        let mut short = corr.clone();
        short.t.truncate(1);
        short.data.truncate(2);
        assert!(matches!(
            splice(&mut m, seg, &short, 0.1),
            Err(SpliceError::Correction(TrajectoryError::TooFewSamples { len: 1 }))
        ));
        let mut renamed = corr.clone();
        renamed.names[1] = "z".into();
        assert!(matches!(
            splice(&mut m, seg, &renamed, 0.1),
            Err(SpliceError::Correction(TrajectoryError::NamesMismatch { .. }))
        ));
        let one_dim = Trajectory { names: vec!["a".into()], t: vec![0.0, 0.1], data: vec![0.0, 1.0] };
        assert!(matches!(
            splice(&mut m, seg, &one_dim, 0.1),
            Err(SpliceError::Correction(TrajectoryError::DimsMismatch { expected: 2, got: 1 }))
        ));
    }
}
