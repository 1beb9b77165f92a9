//! The manipulation-skill domain (Lekha's thesis, Baxter robot): a motion
//! learned from a few joint-space demonstrations, corrected by label and
//! demonstration queries while it executes.

//!
//! The crate holds the domain's types; its plugins live in `alfd-learners`,
//! `alfd-strategies` and `alfd-worlds`. Plugin code imports [`prelude`]
//! (the framework's prelude plus these types).

use alfd_framework::config::ExperimentConfig;
use alfd_framework::domain::{Answer, Dataset, Domain, Effort};
use alfd_framework::error::ConfigError;
use alfd_framework::registry::{DomainDefaults, DomainPlugins, Registry};
use alfd_framework::rng::StreamRng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The skill domain marker type.
#[derive(Debug, Clone, Copy, Default)]
pub struct Skill;

/// A multivariate time series: `len()` samples of `dims()` values at times `t`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Dimension names (`right_s0`, ..., or `x`, `y`).
    pub names: Vec<String>,
    /// Sample times in seconds, strictly increasing.
    pub t: Vec<f64>,
    /// Samples, row-major: sample `i` is `data[i * dims .. (i + 1) * dims]`.
    pub data: Vec<f64>,
}

impl Trajectory {
    /// Number of dimensions.
    pub fn dims(&self) -> usize {
        self.names.len()
    }
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// True without samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// Sample `i`.
    pub fn sample(&self, i: usize) -> &[f64] {
        let d = self.dims();
        &self.data[i * d..(i + 1) * d]
    }
    /// Duration in seconds (0 for fewer than 2 samples).
    pub fn duration(&self) -> f64 {
        match (self.t.first(), self.t.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }
    /// The values of dimension `j` over time.
    pub fn column(&self, j: usize) -> Vec<f64> {
        let d = self.dims();
        self.data.iter().skip(j).step_by(d.max(1)).copied().collect()
    }
    /// The state at time `t` (s), linearly interpolated between samples and
    /// held constant outside `[t[0], t[last]]`. Empty for an empty trajectory.
    pub fn interpolate(&self, t: f64) -> Vec<f64> {
        let n = self.len();
        if n == 0 {
            return Vec::new();
        }
        if n == 1 || t.is_nan() || t <= self.t[0] {
            return self.sample(0).to_vec();
        }
        if t >= self.t[n - 1] {
            return self.sample(n - 1).to_vec();
        }
        // First sample strictly after t; 1 <= hi <= n - 1 by the checks above.
        let hi = self.t.partition_point(|&x| x <= t).clamp(1, n - 1);
        let (t0, t1) = (self.t[hi - 1], self.t[hi]);
        let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        let (a, b) = (self.sample(hi - 1), self.sample(hi));
        a.iter().zip(b).map(|(x, y)| x + w * (y - x)).collect()
    }
    /// `n` samples spaced uniformly over the trajectory's duration (times
    /// from `t[0]` to `t[last]`), linearly interpolated: the time
    /// normalisation used to compare motions of different lengths.
    pub fn resample(&self, n: usize) -> Trajectory {
        let (t0, dur) = (self.t.first().copied().unwrap_or(0.0), self.duration());
        let mut t = Vec::with_capacity(n);
        let mut data = Vec::with_capacity(n * self.dims());
        for i in 0..n {
            let ti = if n > 1 { t0 + dur * i as f64 / (n - 1) as f64 } else { t0 };
            t.push(ti);
            data.extend(self.interpolate(ti));
        }
        Trajectory { names: self.names.clone(), t, data }
    }
    /// The samples with `start_s <= t <= end_s`, on the same clock.
    pub fn slice(&self, start_s: f64, end_s: f64) -> Trajectory {
        let lo = self.t.partition_point(|&x| x < start_s);
        let hi = self.t.partition_point(|&x| x <= end_s).max(lo);
        let d = self.dims();
        Trajectory { names: self.names.clone(), t: self.t[lo..hi].to_vec(), data: self.data[lo * d..hi * d].to_vec() }
    }
}

/// A time range of a motion, in seconds from its start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// Start time (s).
    pub start_s: f64,
    /// End time (s).
    pub end_s: f64,
}

/// A question to the skill teacher.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SkillQuery {
    /// "Show me the whole task" for task instance `instance`.
    Demonstration {
        /// Task instance (e.g. the box position of demonstration `i`).
        instance: usize,
    },
    /// "Was this subtask done right?" about a segment of the executed motion.
    ///
    /// The teacher maps the segment to the task's subtasks by *phase*: a
    /// time `t` (s from the executed motion's start) corresponds to the
    /// fraction `t / motion_s` of the task, i.e. to time
    /// `t · T_ideal / motion_s` of the ideal motion.
    Label {
        /// Task instance the motion was executed on (usually `SkillView::target_instance`).
        instance: usize,
        /// The segment, in seconds from the start of the executed motion.
        segment: Segment,
        /// Duration of the whole executed motion (s), for the phase mapping.
        motion_s: f64,
        /// The executed joint motion over the segment (its samples with
        /// `segment.start_s <= t <= segment.end_s`, same clock).
        executed: Trajectory,
    },
    /// "Show me this part again." The answer is a demonstration of the
    /// subtask(s) the segment covers, starting where `executed` starts.
    Correction {
        /// Task instance the motion was executed on.
        instance: usize,
        /// The segment to redo, in seconds from the start of the executed motion.
        segment: Segment,
        /// Duration of the whole executed motion (s), for the phase mapping.
        motion_s: f64,
        /// The executed joint motion over the segment (at least its first sample).
        executed: Trajectory,
    },
}

/// The skill teacher's answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SkillAnswer {
    /// A whole demonstration.
    Demonstration(Trajectory),
    /// Yes / no.
    Label(bool),
    /// A demonstration of just the requested segment. Its clock starts at
    /// the segment's `start_s` (so it can replace the segment in place); its
    /// duration is the teacher's and generally differs from the segment's.
    Correction(Trajectory),
}

impl Answer for SkillAnswer {
    fn effort(&self) -> Effort {
        match self {
            SkillAnswer::Demonstration(t) => Effort(vec![
                ("demonstrations", 1.0),
                ("demo_queries", 0.0),
                ("label_queries", 0.0),
                ("demo_seconds", t.duration()),
            ]),
            SkillAnswer::Label(_) => Effort(vec![("label_queries", 1.0)]),
            SkillAnswer::Correction(t) => Effort(vec![("demo_queries", 1.0), ("demo_seconds", t.duration())]),
        }
    }
}

/// Skill training set: whole demonstrations, labels and corrections, in order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SkillDataset {
    /// Whole demonstrations.
    pub demos: Vec<Trajectory>,
    /// Answered label queries: segment and answer.
    pub labels: Vec<(Segment, bool)>,
    /// Corrections: segment redone and the teacher's demonstration of it.
    pub corrections: Vec<(Segment, Trajectory)>,
}

impl Dataset<Skill> for SkillDataset {
    fn push(&mut self, query: SkillQuery, answer: SkillAnswer) {
        match (query, answer) {
            (_, SkillAnswer::Demonstration(t)) => self.demos.push(t),
            (SkillQuery::Label { segment, .. }, SkillAnswer::Label(y)) => self.labels.push((segment, y)),
            (SkillQuery::Correction { segment, .. }, SkillAnswer::Correction(t)) => self.corrections.push((segment, t)),
            // A label answer to a non-label query is an oracle bug; keep the
            // label with an empty segment rather than losing it.
            (_, SkillAnswer::Label(y)) => self.labels.push((Segment { start_s: 0.0, end_s: 0.0 }, y)),
            (_, SkillAnswer::Correction(t)) => {
                self.corrections.push((Segment { start_s: 0.0, end_s: t.duration() }, t))
            }
        }
    }
    fn len(&self) -> usize {
        self.demos.len() + self.corrections.len()
    }
    fn select(&self, indices: &[usize]) -> Self {
        // Resampling works on whole demonstrations; corrections and labels
        // belong to the executed motion and are kept as they are.
        Self {
            demos: indices.iter().filter(|&&i| i < self.demos.len()).map(|&i| self.demos[i].clone()).collect(),
            labels: self.labels.clone(),
            corrections: self.corrections.clone(),
        }
    }
}

/// Forward kinematics: joint vector → end-effector position (m, in the
/// robot's base frame).
pub trait Kinematics: Send + Sync {
    /// Joint (or input dimension) names, in order.
    fn joint_names(&self) -> &[String];
    /// End-effector position for joint vector `q`.
    fn forward(&self, q: &[f64]) -> [f64; 3];
    /// Position limits `(lower, upper)` of each joint (rad), if known.
    /// Default: none.
    fn joint_limits(&self) -> Option<Vec<(f64, f64)>> {
        None
    }
}

/// What the skill learner sees.
pub struct SkillView {
    /// Task name (`pick-place`, `pick-place-varying`, `write`, `recorded`).
    pub task: String,
    /// Dimension names of demonstrations.
    pub names: Vec<String>,
    /// Sampling rate (Hz).
    pub rate_hz: f64,
    /// Number of task instances demonstrations can be asked for.
    pub instances: usize,
    /// The instance the learned motion is executed on.
    pub target_instance: usize,
    /// The robot's kinematics (the learner may execute motions).
    pub kinematics: Option<Arc<dyn Kinematics>>,
    /// Unit of the dimensions' values: `rad` for the arm's joints, a recorded
    /// world's `units` key (`m`, `px`, …); `None` when not given (unitless or
    /// unknown). Metric descriptions, table headers and figure axes use it.
    pub units: Option<String>,
}

/// A named task-space goal of a task instance: where the end effector must
/// be, when the ideal motion gets there, and how long it stays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeyState {
    /// Name (`grasp`, `digit0-stroke1-start`, ...).
    pub name: String,
    /// Time in the ideal motion M_Std (s from its start).
    pub t_s: f64,
    /// End-effector position (m, base frame).
    pub position: [f64; 3],
    /// Seconds the end effector must stay within tolerance (a dwell such as
    /// closing the gripper); 0 = passing through is enough.
    pub hold_s: f64,
}

/// A writing plane: the page the `write` task draws on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WritingSurface {
    /// Page origin (m, base frame): the lower-left corner of the first digit.
    pub origin: [f64; 3],
    /// Unit vector of the page's "right" direction (base frame).
    pub u: [f64; 3],
    /// Unit vector of the page's "up" direction, orthogonal to `u`.
    pub v: [f64; 3],
    /// The pen leaves ink when the end effector is at most this far above
    /// the plane (m, along the normal `u × v`).
    pub contact_m: f64,
}

impl WritingSurface {
    /// The plane's unit normal `u × v` (pointing away from the page, where the pen lifts to).
    pub fn normal(&self) -> [f64; 3] {
        let (u, v) = (self.u, self.v);
        [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    }
    /// Page coordinates `(u, v, height)` of a base-frame point (m).
    pub fn to_page(&self, p: [f64; 3]) -> [f64; 3] {
        let d = [p[0] - self.origin[0], p[1] - self.origin[1], p[2] - self.origin[2]];
        let dot = |a: [f64; 3]| a[0] * d[0] + a[1] * d[1] + a[2] * d[2];
        [dot(self.u), dot(self.v), dot(self.normal())]
    }
    /// The base-frame point at page coordinates `(u, v)` and `height` above the page.
    pub fn to_base(&self, u: f64, v: f64, height: f64) -> [f64; 3] {
        let n = self.normal();
        std::array::from_fn(|i| self.origin[i] + u * self.u[i] + v * self.v[i] + height * n[i])
    }
    /// True when a point at page height `height` (m) leaves ink.
    pub fn inks(&self, height: f64) -> bool {
        height <= self.contact_m
    }
}

/// The hidden truth of a skill world: the ideal motions and the task goals.
/// Simulated worlds fill `ideal` and `key_states`; a recorded world may
/// have neither (metrics that need them are then left out) and holds its
/// recorded demonstrations in `recorded`.
#[derive(Debug, Clone, Default)]
pub struct SkillTruth {
    /// M_Std of every task instance, in joint space (index = instance).
    pub ideal: Vec<Trajectory>,
    /// Task-space key states of each instance, in time order.
    pub key_states: Vec<Vec<KeyState>>,
    /// The page of a writing task.
    pub surface: Option<WritingSurface>,
    /// Recorded demonstrations, one per instance (recorded worlds only).
    pub recorded: Vec<Trajectory>,
}

/// A fitted skill model.
#[derive(Debug, Clone)]
pub struct SkillModel {
    /// The motion to execute (smoothed average with corrections spliced in).
    pub motion: Trajectory,
    /// The raw (unsmoothed) average, for figures.
    pub raw_average: Option<Trajectory>,
}

impl Domain for Skill {
    const NAME: &'static str = "skill";
    type Tools = ();
    type View = SkillView;
    type Truth = SkillTruth;
    type Reference = SkillTruth;
    type Query = SkillQuery;
    type Answer = SkillAnswer;
    type Dataset = SkillDataset;
    type Model = SkillModel;

    fn tools(_config: &ExperimentConfig, _registry: &Registry) -> Result<(), ConfigError> {
        Ok(())
    }

    /// The learned motion resampled to [`SIGNATURE_SAMPLES`] samples over its
    /// duration (time-normalised, so motions of different lengths compare).
    fn model_signature(_view: &SkillView, model: &SkillModel) -> Option<Vec<f64>> {
        Some(model.motion.resample(SIGNATURE_SAMPLES).data)
    }

    /// `n` label queries over equal *phase windows* of the task, window `i`
    /// covering the fraction `[i/n, (i+1)/n]` of whatever motion is
    /// executed: `segment` in fractions of the motion, `motion_s = 1`,
    /// `executed` empty (a probe is scored, never asked). The segment
    /// strategies score a probe by the demonstrations' disagreement over the
    /// part of the window not yet confirmed. Needs no draw.
    fn probe_queries(view: &SkillView, n: usize, _rng: &mut StreamRng) -> Vec<SkillQuery> {
        let executed = Trajectory { names: view.names.clone(), t: Vec::new(), data: Vec::new() };
        (0..n)
            .map(|i| SkillQuery::Label {
                instance: view.target_instance,
                segment: Segment { start_s: i as f64 / n as f64, end_s: (i + 1) as f64 / n as f64 },
                motion_s: 1.0,
                executed: executed.clone(),
            })
            .collect()
    }
}

/// Samples of a skill model's signature ([`Domain::model_signature`]).
pub const SIGNATURE_SAMPLES: usize = 64;

impl Skill {
    /// The skill domain's part of a registry: its five empty role tables
    /// (no tool tables; a `[planner]` in a skill config is refused), with
    /// the default kinds used when a config leaves a table out.
    pub fn domain_plugins(defaults: DomainDefaults) -> DomainPlugins<Skill> {
        DomainPlugins::new(defaults)
    }
}

/// The names skill plugins need: the framework's prelude and this crate's types.
pub mod prelude {
    pub use crate::{
        KeyState, Kinematics, Segment, Skill, SkillAnswer, SkillDataset, SkillModel, SkillQuery, SkillTruth, SkillView,
        Trajectory, WritingSurface,
    };
    pub use alfd_framework::prelude::*;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line() -> Trajectory {
        // x = t, y = 2t at t = 0, 0.5, 1, 1.5, 2.
        let t: Vec<f64> = (0..5).map(|i| i as f64 * 0.5).collect();
        let data = t.iter().flat_map(|&x| [x, 2.0 * x]).collect();
        Trajectory { names: vec!["x".into(), "y".into()], t, data }
    }

    #[test]
    fn interpolate_is_linear_and_held_outside() {
        let tr = line();
        assert_eq!(tr.interpolate(0.75), vec![0.75, 1.5]);
        assert_eq!(tr.interpolate(-1.0), vec![0.0, 0.0]);
        assert_eq!(tr.interpolate(9.0), vec![2.0, 4.0]);
        assert_eq!(tr.column(1), vec![0.0, 1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn resample_keeps_ends_and_slice_keeps_clock() {
        let r = line().resample(9);
        assert_eq!(r.len(), 9);
        assert_eq!(r.t[0], 0.0);
        assert_eq!(r.t[8], 2.0);
        assert!((r.sample(3)[1] - 1.5).abs() < 1e-12);
        let s = line().slice(0.5, 1.5);
        assert_eq!(s.t, vec![0.5, 1.0, 1.5]);
        assert_eq!(s.sample(0), &[0.5, 1.0]);
        assert!(line().slice(3.0, 4.0).is_empty());
    }

    #[test]
    fn surface_round_trips_page_coordinates() {
        let s = WritingSurface { origin: [0.7, -0.3, -0.1], u: [0.0, 1.0, 0.0], v: [-1.0, 0.0, 0.0], contact_m: 0.002 };
        assert_eq!(s.normal(), [0.0, 0.0, 1.0]);
        let p = s.to_base(0.03, 0.05, 0.01);
        let back = s.to_page(p);
        for (a, b) in back.iter().zip([0.03, 0.05, 0.01]) {
            assert!((a - b).abs() < 1e-12);
        }
        assert!(s.inks(0.001) && !s.inks(0.01));
    }
}
