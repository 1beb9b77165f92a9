//! The manipulation-skill domain (Lekha's thesis, Baxter robot): a motion
//! learned from a few joint-space demonstrations, corrected by label and
//! demonstration queries while it executes.

use crate::config::ExperimentConfig;
use crate::domain::{Answer, Dataset, Domain, Effort};
use crate::error::ConfigError;
use crate::registry::{DomainPlugins, Registry};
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
    Label {
        /// The segment, on the executed motion's clock.
        segment: Segment,
        /// The executed joint motion over the segment.
        executed: Trajectory,
    },
    /// "Show me this part again."
    Correction {
        /// The segment to redo, on the executed motion's clock.
        segment: Segment,
        /// The executed joint motion over the segment.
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
    /// A demonstration of just the requested segment.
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

/// Forward kinematics: joint vector → end-effector position (m).
pub trait Kinematics: Send + Sync {
    /// Joint (or input dimension) names, in order.
    fn joint_names(&self) -> &[String];
    /// End-effector position for joint vector `q`.
    fn forward(&self, q: &[f64]) -> [f64; 3];
}

/// What the skill learner sees.
pub struct SkillView {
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
}

/// The hidden truth of a skill world: the ideal motions and the task goals.
pub struct SkillTruth {
    /// M_Std of every task instance, in joint space.
    pub ideal: Vec<Trajectory>,
    /// Task-space key states of each instance: `(name, time in the ideal motion (s), position (m))`.
    pub key_states: Vec<Vec<(String, f64, [f64; 3])>>,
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

    fn plugins(registry: &Registry) -> &DomainPlugins<Self> {
        &registry.skill
    }
    fn plugins_mut(registry: &mut Registry) -> &mut DomainPlugins<Self> {
        &mut registry.skill
    }
    fn tools(_config: &ExperimentConfig, _registry: &Registry) -> Result<(), ConfigError> {
        Ok(())
    }
}
