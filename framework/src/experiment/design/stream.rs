//! The `stream` design: online query filtering, or safeguarding (Silver,
//! Bagnell & Stentz, §III's closing paragraph and §IV's future work: "only
//! query the expert when the robot is about to cross novel terrain").
//!
//! Each repetition draws `missions` missions one at a time from the design's
//! `mission_strategy` under the learner's prior, mission `m` from the stream
//! `stream/missions` (index `m`), so every arm meets the same missions in
//! the same order (a paired design). A mission is carried out in *steps*,
//! which the arm's strategy forms under the current model
//! ([`QueryStrategy::mission_step`]): navigation has one step, the mission
//! itself (the route the robot plans); skills have one per segment of the
//! executed motion not yet confirmed, in time order (a label query "was
//! this subtask done right?"). The arm scores each step with its strategy's
//! [`QueryStrategy::score_queries`] (navigation: novelty or uncertainty of
//! the terrain the plan crosses, the pool strategies' own scores; skills:
//! how much the demonstrations disagree over the segment) and applies its
//! `ask` rule ([`AskRule`]) to the step:
//!
//! * asked: the teacher answers (navigation: a demonstration; skills: the
//!   label, followed at once by a corrective demonstration of the segment
//!   after a *no*, [`QueryStrategy::mission_follow_up`]), the answers join
//!   the training set and the model is refitted at once (a full refit
//!   through [`crate::learner::Learner::fit`]; no learner has a warm start
//!   yet), so the next step is formed on the new model;
//! * not asked: the robot executes the step on its own, and the evaluator
//!   measures what that cost against the hidden truth
//!   ([`Evaluator::execute`]): navigation, relative true-cost regret and
//!   cells on unsafe terrain; skills, the segment's end-effector error and
//!   the key states it misses, judged as the simulated teacher judges a label;
//! * asked with `arms[i].answer = "permission"`: the teacher is shown the
//!   robot's plan and either lets it go ([`Oracle::permit`]; the plan is
//!   executed and priced as above, nothing is learned) or refuses and
//!   demonstrates the mission, as in the first case. The simulated
//!   `optimal-expert` permits plans whose true-cost regret is at most its
//!   `permit_regret`; a teacher that cannot judge plans stops the arm with
//!   an error naming it. Extra rows: `permitted` (granted steps of a
//!   mission that asked) and the running `permissions_granted`.
//!
//! Rows per mission (round `m + 1`; round 0 is the starting set): `asked`
//! (steps asked: 1 or 0 in navigation), `filter_score` (the largest step
//! score, when the strategy scored), `mission_regret` (mean over the steps
//! executed, when any was) and `mission_unsafe_<unit>` (their unsafe parts
//! summed, [`Evaluator::unsafe_unit`]: `cells`, `key_states`), and the
//! running totals `missions_asked` (missions with a step asked),
//! `cumulative_regret` (of `mission_regret`) and `unsafe_missions`
//! (missions with an unsafe part executed), besides the usual `queries` and
//! teacher effort. The evaluator's metrics (validation set) are measured at
//! round 0, every `evaluate_every` missions and after the last. An ask
//! rule's budget counts steps; `max_queries` stops asking once that many
//! queries were asked.
//!
//! Randomness: the filter draws from `arm/<name>/filter` (mission), the
//! teacher from `arm/<name>/oracle` (mission), fits from `arm/<name>/fit`
//! (steps asked so far); the missions from `stream/missions` (mission).
//! A mission's later steps and questions use `filter/<k>`, `steps/<k>` and
//! `oracle/<k>` (`k` ≥ 1), so single-step missions draw as they always did.
//!
//! [`QueryStrategy::mission_step`]: crate::query::QueryStrategy::mission_step
//! [`QueryStrategy::mission_follow_up`]: crate::query::QueryStrategy::mission_follow_up
//! [`Evaluator::unsafe_unit`]: crate::evaluator::Evaluator::unsafe_unit
//! [`QueryStrategy::score_queries`]: crate::query::QueryStrategy::score_queries
//! [`Evaluator::execute`]: crate::evaluator::Evaluator::execute
//! [`Oracle::permit`]: crate::oracle::Oracle::permit

use super::Design;
use crate::answers::{self, AnswerRecord};
use crate::config::{ArmConfig, AskRule, MissionAnswer, StreamDesign};
use crate::domain::{Dataset, Domain};
use crate::error::{ConfigError, Error, PluginError};
use crate::evaluator::Execution;
use crate::experiment::arm::{Answered, ArmResult, QueryRecord, push_rows};
use crate::experiment::observe::{Moment, Round};
use crate::experiment::runner::Rep;
use crate::metrics::{Measurement, MetricValue};
use crate::oracle::{Asked, Part};
use crate::query::QueryContext;
use crate::rng::stream;

/// The design and its parameters.
pub(crate) struct Stream(pub StreamDesign);

/// Whether mission `i` (0-based) is asked under a budget of share `q`:
/// `asked` missions were asked before it, and `scores` holds the scores seen
/// so far (the current mission's last). Asked when fewer than ⌈q·(i+1)⌉ were
/// asked before (so at most ⌈q·n⌉ of `n` missions, at every prefix) and the
/// score is at least the running (1−q)-quantile: the ⌈(1−q)·k⌉-th smallest
/// of the `k` scores (the smallest when that rank is 0). A tiny tolerance
/// keeps products such as 0.7 × 10 from rounding up past the integer.
pub(crate) fn budget_asks(q: f64, scores: &[f64], asked: usize, i: usize) -> bool {
    const TOLERANCE: f64 = 1e-9;
    let cap = (q * (i + 1) as f64 - TOLERANCE).ceil().max(0.0) as usize;
    let Some(&score) = scores.last() else { return false };
    if asked >= cap || score.is_nan() {
        return false;
    }
    let mut sorted: Vec<f64> = scores.iter().copied().filter(|s| !s.is_nan()).collect();
    sorted.sort_by(f64::total_cmp);
    let k = sorted.len();
    let rank = (((1.0 - q) * k as f64) - TOLERANCE).ceil().max(1.0) as usize;
    score >= sorted[rank.min(k) - 1]
}

/// What an arm's rule decides for a mission of score `score` (mission `i`, `asked` before it).
fn decide(rule: AskRule, score: f64, scores: &[f64], asked: usize, i: usize) -> bool {
    match rule {
        AskRule::Always => true,
        AskRule::Never => false,
        // NaN and below fail
        AskRule::Threshold(t) => score >= t,
        AskRule::Budget(q) => budget_asks(q, scores, asked, i),
    }
}

/// Where an arm is, for the observers: mission `round` (`last`: it ends there).
fn round_at<'a, D: Domain>(
    rep: &'a Rep<'_, D>,
    arm: &'a ArmConfig,
    (round, last): (usize, bool),
    data: &'a D::Dataset,
) -> Round<'a, D> {
    Round { rep: rep.index, arm, round, last, evaluated: true, data, world: &rep.world }
}

/// Running totals of one arm.
#[derive(Default)]
struct Totals {
    /// Steps asked (granted permission questions included).
    asked: usize,
    /// Missions with at least one step asked.
    missions_asked: usize,
    regret: f64,
    unsafe_missions: usize,
    /// Permission questions the teacher granted (permission arms only).
    permitted: usize,
}

/// What happened on one mission's steps.
#[derive(Default)]
struct Tally {
    /// Steps asked about.
    asked: usize,
    /// The largest step score (NaN: none scored).
    max_score: Option<f64>,
    /// Questions put to the teacher during the current step (the step and its follow-up).
    questions: usize,
    /// Permission questions granted.
    permitted: usize,
    /// Steps executed unasked (or with permission), their summed regret and unsafe parts.
    executed: usize,
    regret: f64,
    unsafe_parts: usize,
}

impl Tally {
    /// A step scored `score` and `ask`ed or not.
    fn scored(&mut self, score: f64, ask: bool) {
        self.asked += usize::from(ask);
        self.questions = 0;
        if !score.is_nan() {
            self.max_score = Some(self.max_score.map_or(score, |s| s.max(score)));
        }
    }
    /// A step executed.
    fn executed(&mut self, done: &Execution) {
        self.executed += 1;
        self.regret += done.regret;
        self.unsafe_parts += done.unsafe_parts;
    }
    /// The mission's rows (`asked`, `filter_score`, `permitted`,
    /// `mission_regret`: mean over executed steps, `mission_unsafe_<unit>`:
    /// summed), added to the arm's `totals`.
    fn rows(&self, permission: bool, unit: &str, totals: &mut Totals) -> Vec<MetricValue> {
        totals.missions_asked += usize::from(self.asked > 0);
        let mut mission = vec![MetricValue::new("asked", self.asked as f64)];
        if let Some(s) = self.max_score {
            mission.push(MetricValue::new("filter_score", s));
        }
        if permission && self.asked > 0 {
            mission.push(MetricValue::new("permitted", self.permitted as f64));
        }
        if self.executed > 0 {
            let regret = self.regret / self.executed as f64;
            totals.regret += regret;
            totals.unsafe_missions += usize::from(self.unsafe_parts > 0);
            mission.push(MetricValue::new("mission_regret", regret));
            mission.push(MetricValue::new(format!("mission_unsafe_{unit}"), self.unsafe_parts as f64));
        }
        mission
    }
}

/// `what` for a mission's first step or question, `what/k` for the `k`-th
/// after it: the first keeps the stream name of single-step missions.
fn numbered(what: &str, k: usize) -> String {
    if k == 0 { what.to_owned() } else { format!("{what}/{k}") }
}

impl<D: Domain> Design<D> for Stream {
    fn name(&self) -> &'static str {
        "stream"
    }
    fn arm_steps(&self, _arm: &ArmConfig) -> u64 {
        self.0.missions as u64 + 1
    }
    fn run_arm(
        &self,
        rep: &Rep<'_, D>,
        index: usize,
        (start, mut records): (Answered<D>, Vec<AnswerRecord>),
        _pool: &[D::Query],
    ) -> Result<ArmResult<D>, Error> {
        let d = &self.0;
        let run = rep.run;
        let obs = run.observer;
        let arm = &run.cfg.arms[index];
        let name = &arm.name;
        let rule = arm.ask.ok_or_else(|| {
            ConfigError::Usage(format!("arms[{index}].ask is missing (the stream design asks per mission)"))
        })?;
        let learner = run.parts.learner(Some(index))?;
        let mut filter = run.parts.strategy(&format!("arms[{index}].strategy"))?;
        let mut mission_strategy = run.parts.strategy("design.mission_strategy")?;
        let stream_of = |what: &str, i: usize| stream(rep.seed, &format!("arm/{name}/{what}"), i as u64);
        let view: &D::View = &rep.world.scene.view;
        let evaluator = rep.world.evaluator.as_ref();
        let limit = if arm.max_queries == 0 { usize::MAX } else { arm.max_queries };
        let permission = arm.answer == Some(MissionAnswer::Permission);
        let execute = |model: &D::Model, q: &D::Query| -> Result<Execution, Error> {
            evaluator.execute(model, q, d.unsafe_quantile)?.ok_or_else(|| {
                PluginError::failed(
                    "design.kind = \"stream\"",
                    "the evaluator cannot execute a mission against the truth (no reference cost, or a domain \
                     without execution)",
                )
                .into()
            })
        };
        // the missions are drawn under the experiment learner's prior, the same for every arm
        let prior_learner = run.parts.learner(None)?;
        let empty = D::Dataset::default();
        let prior = prior_learner.fit(view, &empty, &mut stream(rep.seed, "stream/prior", 0))?;
        let prior_ctx =
            QueryContext { view, data: &empty, model: &prior, learner: prior_learner.as_ref(), round: 0, pool: &[] };

        let mut training = start;
        let mut model = learner.fit(view, &training.data, &mut stream_of("fit", 0))?;
        let mut rows = Vec::new();
        let mut log = Vec::new();
        let mut totals = Totals::default();
        let mut scores = Vec::new();
        let every = d.evaluate_every;
        // `evaluated`: with the evaluator's metrics (validation set)
        let measure = |rows: &mut Vec<Measurement>,
                       (m, evaluated): (usize, bool),
                       training: &Answered<D>,
                       model: &D::Model,
                       totals: &Totals,
                       mission: &[MetricValue]|
         -> Result<(), Error> {
            let mut values = if evaluated { evaluator.evaluate(model, &training.data)? } else { Vec::new() };
            values.extend(mission.iter().cloned());
            values.push(MetricValue::new("missions_asked", totals.missions_asked as f64));
            values.push(MetricValue::new("cumulative_regret", totals.regret));
            values.push(MetricValue::new("unsafe_missions", totals.unsafe_missions as f64));
            if permission {
                values.push(MetricValue::new("permissions_granted", totals.permitted as f64));
            }
            let key = (name.as_str(), rep.index, m, training.data.len());
            push_rows(rows, key, &values, &training.effort, training.queries());
            Ok(())
        };
        measure(&mut rows, (0, true), &training, &model, &totals, &[])?;
        obs.observe(&Moment::Steps(1))?;
        obs.observe(&Moment::Fitted(&round_at(rep, arm, (0, false), &training.data), &model))?;
        let mut reached = 0;
        let mut last_mission: Vec<MetricValue> = Vec::new();
        for m in 0..d.missions {
            let drawn = mission_strategy.select(&prior_ctx, 1, &mut stream(rep.seed, "stream/missions", m as u64))?;
            let Some(q) = drawn.into_iter().next() else { break };
            reached = m + 1;
            let mut tally = Tally::default();
            // the mission's steps (navigation: the mission itself; skills: its unconfirmed segments)
            for step in 0.. {
                let ctx = QueryContext {
                    view,
                    data: &training.data,
                    model: &model,
                    learner: learner.as_ref(),
                    round: totals.asked + 1,
                    pool: &[],
                };
                let Some(s) = filter.mission_step(&ctx, &q, step, &mut stream_of(&numbered("steps", step), m))? else {
                    break;
                };
                let score = match filter.score_queries(
                    &ctx,
                    std::slice::from_ref(&s),
                    &mut stream_of(&numbered("filter", step), m),
                ) {
                    Some(s) => {
                        let s = s?;
                        *s.first().ok_or_else(|| {
                            PluginError::failed(filter.name(), "no score for the mission step (one query was given)")
                        })?
                    }
                    None => f64::NAN,
                };
                scores.push(score);
                let ask = decide(rule, score, &scores, totals.asked, scores.len() - 1) && training.queries() < limit;
                tally.scored(score, ask);
                // a permission question: the teacher sees the plan and lets the robot go, or demonstrates
                let permitted = if ask && permission {
                    let done = execute(&model, &s)?;
                    let oracle = rep.world.oracle.as_ref();
                    let granted = oracle.permit(&s, &done).ok_or_else(|| {
                        PluginError::failed(
                            oracle.name(),
                            format!(
                                "this teacher cannot answer permission questions (arms[{index}].answer = \
                                 \"permission\"); a simulated teacher that judges plans can (optimal-expert), or \
                                 use answer = \"demonstration\""
                            ),
                        )
                    })?;
                    tally.permitted += usize::from(granted);
                    if granted {
                        totals.asked += 1;
                        totals.permitted += 1;
                        tally.executed(&done);
                    }
                    granted
                } else {
                    false
                };
                if ask && !permitted {
                    // the step, then what completes its answer (skills: a correction after a "no")
                    let mut next = Some(s);
                    while let Some(question) = next.take() {
                        let j = tally.questions;
                        let asked = Asked {
                            repetition: rep.index,
                            part: Part::Round,
                            arm: Some(name.clone()),
                            round: m + 1,
                            index: j,
                        };
                        let mut rng = stream_of(&numbered("oracle", j), m);
                        let given = answers::ask(
                            rep.world.oracle.as_ref(),
                            &asked,
                            &question,
                            &mut rng,
                            rep.record,
                            &mut records,
                        )?;
                        let logged = serde_json::to_value(&question).unwrap_or(serde_json::Value::Null);
                        log.push(QueryRecord { arm: name.clone(), repetition: rep.index, round: m + 1, query: logged });
                        let answer = given.answer.clone();
                        training.push(question.clone(), given.answer, given.teacher_seconds);
                        tally.questions += 1;
                        if j == 0 {
                            let ctx = QueryContext {
                                view,
                                data: &training.data,
                                model: &model,
                                learner: learner.as_ref(),
                                round: totals.asked + 1,
                                pool: &[],
                            };
                            next = filter.mission_follow_up(&ctx, &question, &answer);
                        }
                    }
                    totals.asked += 1;
                    model = learner.fit(view, &training.data, &mut stream_of("fit", totals.asked))?;
                } else if !ask {
                    tally.executed(&execute(&model, &s)?);
                }
            }
            let mission = tally.rows(permission, evaluator.unsafe_unit(), &mut totals);
            let evaluated = m + 1 == d.missions || (every > 0 && (m + 1) % every == 0);
            measure(&mut rows, (m + 1, evaluated), &training, &model, &totals, &mission)?;
            obs.observe(&Moment::Steps(1))?;
            last_mission = mission;
        }
        if reached < d.missions {
            // the mission strategy had nothing left to draw: the last mission's row is the final one
            obs.observe(&Moment::Steps((d.missions - reached) as u64))?;
            let evaluated = reached == 0 || (every > 0 && reached % every == 0);
            if !evaluated {
                rows.retain(|r| r.round != reached);
                measure(&mut rows, (reached, true), &training, &model, &totals, &last_mission)?;
            }
        }
        let end = round_at(rep, arm, (reached, true), &training.data);
        obs.observe(&Moment::Fitted(&end, &model))?;
        obs.observe(&Moment::Ended(&end, Some(&model), filter.as_ref()))?;
        Ok(ArmResult { rows, queries: log, training, answers: records, stop: None })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Asks per mission of `scores` under budget `q`; returns the decisions.
    fn run_budget(q: f64, scores: &[f64]) -> Vec<bool> {
        let mut asked = 0;
        let mut out = Vec::new();
        for i in 0..scores.len() {
            let a = budget_asks(q, &scores[..=i], asked, i);
            asked += usize::from(a);
            out.push(a);
        }
        out
    }

    #[test]
    fn a_budget_asks_at_most_its_share_at_every_prefix() {
        let scores: Vec<f64> = (0..40).map(|i| f64::from((i * 37 % 23) as u32)).collect();
        for q in [0.0, 0.1, 0.25, 0.3, 0.5, 0.7, 1.0] {
            let d = run_budget(q, &scores);
            for n in 1..=scores.len() {
                let asked = d[..n].iter().filter(|&&a| a).count();
                let cap = (q * n as f64 - 1e-9).ceil().max(0.0) as usize;
                assert!(asked <= cap, "q = {q}: {asked} asked of {n} (cap {cap})");
            }
        }
        assert!(run_budget(1.0, &scores).iter().all(|&a| a));
        assert!(run_budget(0.0, &scores).iter().all(|&a| !a));
    }

    #[test]
    fn a_budget_prefers_high_scores() {
        // rising scores: every new one is the running maximum, so the budget is spent as fast as it allows
        let rising: Vec<f64> = (0..20).map(f64::from).collect();
        assert_eq!(run_budget(0.25, &rising).iter().filter(|&&a| a).count(), 5);
        // falling scores: after the first, none reaches the running upper quantile
        let falling: Vec<f64> = (0..20).rev().map(f64::from).collect();
        assert_eq!(run_budget(0.25, &falling).iter().filter(|&&a| a).count(), 1);
        // NaN (no score) is never asked
        assert!(!budget_asks(0.5, &[f64::NAN], 0, 0));
    }

    #[test]
    fn thresholds_zero_and_infinite() {
        assert!(decide(AskRule::Threshold(0.0), 0.0, &[0.0], 0, 0));
        assert!(!decide(AskRule::Threshold(f64::INFINITY), 1e300, &[1e300], 0, 0));
        assert!(!decide(AskRule::Threshold(0.0), f64::NAN, &[f64::NAN], 0, 0));
        assert!(decide(AskRule::Always, f64::NAN, &[], 0, 0));
        assert!(!decide(AskRule::Never, 1.0, &[1.0], 0, 0));
    }
}
