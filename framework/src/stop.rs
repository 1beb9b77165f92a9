//! The [`StopRule`] extension point: when an arm stops asking.
//!
//! An arm lists its rules in `arms[i].stop = [{ kind = "plateau", ... }, ...]`
//! (empty by default: the arm runs its `rounds`). After every round's fit
//! (and measurement) the loop shows each rule, in order, a [`StopContext`]:
//! the round, the queries and effort so far, the fitted model, the training
//! set and, for rules that ask for it ([`StopRule::probes`]), the arm's
//! strategy's scores of a fixed probe set. The first rule that answers
//! [`StopDecision::Stop`] ends the arm at that round: its model is the
//! arm's last, and the loop records the round and the rule's reason
//! (`stop_<index>_<kind>` = 1 in `metrics.csv`, a line of `stops.csv`).
//!
//! Like a [`crate::query::QueryContext`], the context carries only what a
//! real learner could see: there is no oracle, truth or evaluation in it,
//! so a rule cannot stop on the hidden metric.
//!
//! What a rule needs of a domain goes through three optional
//! [`Domain`] hooks, so the centre names no domain:
//! [`Domain::proxy`] (a learner-visible number such as the training-set
//! cost ratio), [`Domain::model_signature`] (a vector whose change between
//! consecutive models measures how much the predictions moved) and
//! [`Domain::probe_queries`] (queries to score).
//!
//! ```compile_fail
//! # use alfd_framework::stop::StopContext;
//! # use alfd_framework::domain::Domain;
//! // a rule cannot reach the hidden truth: the context has no such field
//! fn peek<D: Domain>(ctx: &StopContext<'_, D>) -> &D::Truth { ctx.truth }
//! ```

use crate::domain::{Domain, Effort};
use crate::error::PluginError;

/// Everything a stopping rule may look at after a round's fit.
pub struct StopContext<'a, D: Domain> {
    /// The learner's view of the world.
    pub view: &'a D::View,
    /// The training set the model was fitted to.
    pub data: &'a D::Dataset,
    /// The model fitted this round.
    pub model: &'a D::Model,
    /// The round (0: the seed set's model).
    pub round: usize,
    /// Queries asked so far (follow-ups included; the seed set's too).
    pub queries: usize,
    /// The teacher's effort so far, by kind (`demo_cells`, `teacher_seconds`, ...).
    pub effort: &'a Effort,
    /// The arm's strategy's scores of the probe set (larger: more worth
    /// asking about), when a rule asks for probes; else `None`.
    pub scores: Option<&'a [f64]>,
}

/// A rule's answer after a round.
#[derive(Debug, Clone, PartialEq)]
pub enum StopDecision {
    /// Keep asking.
    Continue,
    /// Stop here, for this reason (recorded in `stops.csv`, e.g.
    /// `"training_cost_ratio changed 0.4 % over 2 rounds (< 1 %)"`).
    Stop(String),
}

/// Decides after each round whether an arm stops asking. Only
/// [`StopRule::check`] is required.
///
/// `check` takes `&mut self`: a rule keeps what it needs of earlier rounds
/// (a proxy's history, the last model's signature). It is called once per
/// round, in round order, on a rule built fresh for every arm and
/// repetition, so a run computes the same stop again when it resumes or
/// runs on several workers.
pub trait StopRule<D: Domain>: Send {
    /// Registry name, identical to the TOML `kind`.
    fn name(&self) -> &'static str;
    /// Whether the arm stops after this round's fit.
    fn check(&mut self, ctx: &StopContext<'_, D>) -> Result<StopDecision, PluginError>;
    /// The size of the probe set whose scores this rule reads in
    /// [`StopContext::scores`] (0: none). The loop draws the probe set once
    /// per arm and repetition ([`Domain::probe_queries`], stream
    /// `arm/<name>/stop-probes`) and scores it with the arm's strategy's
    /// [`crate::query::QueryStrategy::score_queries`] every round; a config
    /// whose strategy cannot score is refused. Default: 0.
    fn probes(&self) -> usize {
        0
    }
}

/// The mean relative change from `before` to `after`: Σ|after − before| ÷
/// Σ|before| (0 when both are zero; infinite when only `before` is, or
/// when the lengths differ).
///
/// ```
/// use alfd_framework::stop::relative_change;
/// assert_eq!(relative_change(&[1.0, 3.0], &[1.0, 4.0]), 0.25);
/// assert_eq!(relative_change(&[0.0], &[0.0]), 0.0);
/// ```
pub fn relative_change(before: &[f64], after: &[f64]) -> f64 {
    if before.len() != after.len() {
        return f64::INFINITY;
    }
    let moved: f64 = before.iter().zip(after).map(|(a, b)| (b - a).abs()).sum();
    let size: f64 = before.iter().map(|a| a.abs()).sum();
    if moved == 0.0 {
        0.0
    } else if size == 0.0 {
        f64::INFINITY
    } else {
        moved / size
    }
}
