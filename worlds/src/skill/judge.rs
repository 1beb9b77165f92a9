//! Which part of the task a segment of an executed motion is, and whether
//! it was done right: the judgement the simulated teacher answers label
//! queries with ([`super::teacher`]) and the evaluation prices the `stream`
//! design's unasked segments with ([`super::metrics`]), in one place so the
//! two always agree.
//!
//! **The segment's ideal window.** A segment `[a, b]` of an executed motion
//! of duration `T` is first mapped by phase to the ideal times
//! `[a, b] · T_ideal / T`; then, as a person watching would, each end is
//! moved to the ideal instant whose end-effector position is nearest to the
//! executed one at that end, within `±align_window_s` of the phase estimate
//! (ties, e.g. a dwell, go to the instant nearest the estimate; a segment
//! starting at 0 or ending at `T` keeps that end; `align_window_s = 0`: by
//! phase only). The result is `[a', b']`.
//!
//! **The verdict.** Right iff every key state whose ideal time lies in
//! `(a', b']` (`[0, b']` for a segment starting at 0) is reached, in order,
//! by the executed segment within `tolerance_m` ([`super::check::reach_in_order`],
//! holds included; key states of writing use `stroke_tolerance_m`), and, for
//! a writing task, the segment's ink strays at most `stroke_tolerance_m`
//! from the ideal ink.

use super::check::{directed_hausdorff, ink_strokes, reach_in_order};
use alfd_framework::error::PluginError;
use alfd_skill::{KeyState, Kinematics, SkillTruth, Trajectory};
use std::sync::Arc;

/// Tolerances and alignment of a [`Judge`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JudgeParams {
    /// A key state is reached within this distance (m).
    pub tolerance_m: f64,
    /// Writing: key states and ink within this distance (m).
    pub stroke_tolerance_m: f64,
    /// Half-width (s) of the search for a segment end's ideal instant; 0 = phase only.
    pub align_window_s: f64,
}

/// The verdict on one executed segment.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The segment's ideal window `[a', b']` (s of ideal time).
    pub window: (f64, f64),
    /// Key states of the window.
    pub key_states: usize,
    /// Of those, the ones not reached in order (after the first miss, every
    /// later one counts as missed).
    pub missed: usize,
    /// Writing: the segment's ink strays farther than `stroke_tolerance_m`.
    pub stray_ink: bool,
}

impl Verdict {
    /// The segment was done right.
    pub fn right(&self) -> bool {
        self.missed == 0 && !self.stray_ink
    }
}

/// Judges executed segments of one world's task instances.
pub struct Judge {
    params: JudgeParams,
    truth: Arc<SkillTruth>,
    kin: Arc<dyn Kinematics>,
    rate_hz: f64,
    /// Per instance: the end-effector positions of the ideal motion.
    ideal_ee: Vec<Vec<[f64; 3]>>,
    /// Per instance: the ideal ink (writing) in page coordinates, flattened.
    ideal_ink: Vec<Vec<[f64; 2]>>,
}

impl Judge {
    /// The judge of a world's `truth` under `kin`, sampled at `rate_hz`.
    pub fn new(params: JudgeParams, truth: Arc<SkillTruth>, kin: Arc<dyn Kinematics>, rate_hz: f64) -> Self {
        let ideal_ee: Vec<Vec<[f64; 3]>> =
            truth.ideal.iter().map(|tr| (0..tr.len()).map(|i| kin.forward(tr.sample(i))).collect()).collect();
        let ideal_ink = match &truth.surface {
            Some(s) => ideal_ee.iter().map(|ee| ink_strokes(ee, s).concat()).collect(),
            None => vec![Vec::new(); ideal_ee.len()],
        };
        Self { params, truth, kin, rate_hz, ideal_ee, ideal_ink }
    }

    /// The ideal motion of `instance`.
    ///
    /// # Errors
    /// No such instance.
    pub fn ideal(&self, instance: usize) -> Result<&Trajectory, PluginError> {
        self.truth.ideal.get(instance).ok_or_else(|| {
            PluginError::precondition(
                "simulated-teacher",
                format!("instance {instance} does not exist (the world has {})", self.truth.ideal.len()),
            )
        })
    }

    /// The end-effector positions of the ideal motion of `instance` (empty for a missing instance).
    pub fn ideal_ee(&self, instance: usize) -> &[[f64; 3]] {
        self.ideal_ee.get(instance).map_or(&[], Vec::as_slice)
    }

    /// The ideal time of the executed end-effector position `p` near ideal
    /// time `tp`: the ideal sample within `±align_window_s` of `tp` nearest to
    /// `p`, ties (a dwell) going to the one nearest `tp` in time.
    fn locate(&self, instance: usize, tp: f64, p: [f64; 3]) -> f64 {
        let w = self.params.align_window_s;
        let (ideal, ee) = (&self.truth.ideal[instance], &self.ideal_ee[instance]);
        let t0 = ideal.t.first().copied().unwrap_or(0.0);
        let lo = ideal.t.partition_point(|&t| t - t0 < tp - w);
        let hi = ideal.t.partition_point(|&t| t - t0 <= tp + w);
        // 1 mm per 10 s of time difference: breaks ties only.
        let score = |i: usize| super::baxter::dist(ee[i], p) + 1e-4 * (ideal.t[i] - t0 - tp).abs();
        (lo..hi).min_by(|&i, &j| score(i).total_cmp(&score(j))).map_or(tp, |i| ideal.t[i] - t0)
    }

    /// The ideal-time window `[a', b']` of a segment (see the module docs),
    /// clamped to the ideal motion.
    ///
    /// # Errors
    /// No such instance, or not a valid time range.
    pub fn window(
        &self,
        instance: usize,
        start_s: f64,
        end_s: f64,
        motion_s: f64,
        executed: &Trajectory,
    ) -> Result<(f64, f64), PluginError> {
        let ti = self.ideal(instance)?.duration();
        if !(motion_s > 0.0 && start_s.is_finite() && end_s >= start_s) {
            return Err(PluginError::precondition(
                "simulated-teacher",
                format!("segment [{start_s}, {end_s}] of a motion of {motion_s} s is not a valid time range"),
            ));
        }
        let scale = ti / motion_s;
        let (pa, pb) = ((start_s * scale).clamp(0.0, ti), (end_s * scale).clamp(0.0, ti));
        if self.params.align_window_s <= 0.0 || executed.is_empty() {
            return Ok((pa, pb));
        }
        let a = if start_s <= 0.0 { 0.0 } else { self.locate(instance, pa, self.kin.forward(executed.sample(0))) };
        // The end is located only if `executed` reaches it (a correction query may hold just the first state).
        let reaches_end = executed.duration() >= end_s - start_s - 1.5 / self.rate_hz;
        let b = if end_s >= motion_s - 1e-9 {
            ti
        } else if reaches_end {
            self.locate(instance, pb, self.kin.forward(executed.sample(executed.len() - 1)))
        } else {
            pb
        };
        Ok(if b > a { (a, b) } else { (pa, pb) })
    }

    /// The key states of the ideal window `[a, b]`, with the tolerance that applies.
    fn judged(&self, instance: usize, a: f64, b: f64) -> (Vec<KeyState>, f64) {
        let tol = if self.truth.surface.is_some() { self.params.stroke_tolerance_m } else { self.params.tolerance_m };
        let keys = self
            .truth
            .key_states
            .get(instance)
            .map(|ks| ks.iter().filter(|k| (k.t_s > a || (a <= 0.0 && k.t_s >= 0.0)) && k.t_s <= b).cloned().collect())
            .unwrap_or_default();
        (keys, tol)
    }

    /// The verdict on `executed`, the segment `[start_s, end_s]` of a motion
    /// of `motion_s` executed on `instance` (see the module docs).
    ///
    /// # Errors
    /// As [`Judge::window`].
    pub fn verdict(
        &self,
        instance: usize,
        (start_s, end_s): (f64, f64),
        motion_s: f64,
        executed: &Trajectory,
    ) -> Result<Verdict, PluginError> {
        let window = self.window(instance, start_s, end_s, motion_s, executed)?;
        let (keys, tol) = self.judged(instance, window.0, window.1);
        let ee: Vec<[f64; 3]> = (0..executed.len()).map(|i| self.kin.forward(executed.sample(i))).collect();
        let reached = reach_in_order(&ee, &executed.t, &keys, tol);
        let first_miss = reached.iter().position(Option::is_none).unwrap_or(keys.len());
        let mut stray_ink = false;
        if let Some(s) = &self.truth.surface {
            let ink = ink_strokes(&ee, s).concat();
            stray_ink =
                !ink.is_empty() && directed_hausdorff(&ink, &self.ideal_ink[instance]) > self.params.stroke_tolerance_m;
        }
        Ok(Verdict { window, key_states: keys.len(), missed: keys.len() - first_miss, stray_ink })
    }
}
