//! The `stream` design: online query filtering, or safeguarding (Silver,
//! Bagnell & Stentz, §III's closing paragraph and §IV's future work: "only
//! query the expert when the robot is about to cross novel terrain").
//!
//! Each repetition draws `missions` missions one at a time from the design's
//! `mission_strategy` under the learner's prior, mission `m` from the stream
//! `stream/missions` (index `m`), so every arm meets the same missions in
//! the same order (a paired design). For each mission an arm scores it with
//! its strategy's [`QueryStrategy::score_queries`] (novelty or uncertainty
//! of the terrain its plan crosses, the pool strategies' own scores) under
//! the current model, and applies its `ask` rule ([`AskRule`]):
//!
//! * asked: the teacher answers (a demonstration), the answer joins the
//!   training set and the model is refitted at once (a full refit through
//!   [`crate::learner::Learner::fit`]; no learner has a warm start yet);
//! * not asked: the robot executes its own plan, and the evaluator measures
//!   what that cost against the hidden truth ([`Evaluator::execute`]):
//!   relative true-cost regret, and whether it crossed unsafe terrain;
//! * asked with `arms[i].answer = "permission"`: the teacher is shown the
//!   robot's plan and either lets it go ([`Oracle::permit`]; the plan is
//!   executed and priced as above, nothing is learned) or refuses and
//!   demonstrates the mission, as in the first case. The simulated
//!   `optimal-expert` permits plans whose true-cost regret is at most its
//!   `permit_regret`; a teacher that cannot judge plans stops the arm with
//!   an error naming it. Extra rows: `permitted` (asked missions) and the
//!   running `permissions_granted`.
//!
//! Rows per mission (round `m + 1`; round 0 is the starting set): `asked`
//! (1 or 0), `filter_score` (when the strategy scored it), `mission_regret`
//! (executed missions only), and the running totals `missions_asked`,
//! `cumulative_regret` and `unsafe_missions`, besides the usual `queries`
//! and teacher effort. The evaluator's metrics (validation set) are measured
//! at round 0, every `evaluate_every` missions and after the last.
//! `max_queries` stops asking once that many queries were asked.
//!
//! Randomness: the filter draws from `arm/<name>/filter` (mission), the
//! teacher from `arm/<name>/oracle` (mission), fits from `arm/<name>/fit`
//! (answers so far); the missions from `stream/missions` (mission).
//!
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
    asked: usize,
    regret: f64,
    unsafe_missions: usize,
    /// Permission questions the teacher granted (permission arms only).
    permitted: usize,
}

impl Totals {
    /// Adds an executed mission.
    fn executed(&mut self, done: &Execution, mission: &mut Vec<MetricValue>) {
        self.regret += done.regret;
        self.unsafe_missions += usize::from(done.unsafe_cells > 0);
        mission.push(MetricValue::new("mission_regret", done.regret));
        mission.push(MetricValue::new("mission_unsafe_cells", done.unsafe_cells as f64));
    }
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
            values.push(MetricValue::new("missions_asked", totals.asked as f64));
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
        let mut last_mission = Vec::new();
        for m in 0..d.missions {
            let drawn = mission_strategy.select(&prior_ctx, 1, &mut stream(rep.seed, "stream/missions", m as u64))?;
            let Some(q) = drawn.into_iter().next() else { break };
            reached = m + 1;
            let ctx = QueryContext {
                view,
                data: &training.data,
                model: &model,
                learner: learner.as_ref(),
                round: totals.asked + 1,
                pool: &[],
            };
            let score = match filter.score_queries(&ctx, std::slice::from_ref(&q), &mut stream_of("filter", m)) {
                Some(s) => {
                    let s = s?;
                    *s.first().ok_or_else(|| {
                        PluginError::failed(filter.name(), "no score for the mission (one query was given)")
                    })?
                }
                None => f64::NAN,
            };
            scores.push(score);
            let ask = decide(rule, score, &scores, totals.asked, m) && training.queries() < limit;
            let mut mission = vec![MetricValue::new("asked", if ask { 1.0 } else { 0.0 })];
            if !score.is_nan() {
                mission.push(MetricValue::new("filter_score", score));
            }
            // a permission question: the teacher sees the plan and lets the robot go, or demonstrates
            let permitted = if ask && permission {
                let done = execute(&model, &q)?;
                let oracle = rep.world.oracle.as_ref();
                let granted = oracle.permit(&q, &done).ok_or_else(|| {
                    PluginError::failed(
                        oracle.name(),
                        format!(
                            "this teacher cannot answer permission questions (arms[{index}].answer = \
                             \"permission\"); a simulated teacher that judges plans can (optimal-expert), or use \
                             answer = \"demonstration\""
                        ),
                    )
                })?;
                mission.push(MetricValue::new("permitted", if granted { 1.0 } else { 0.0 }));
                if granted {
                    totals.asked += 1;
                    totals.permitted += 1;
                    totals.executed(&done, &mut mission);
                }
                granted
            } else {
                false
            };
            if ask && !permitted {
                let asked =
                    Asked { repetition: rep.index, part: Part::Round, arm: Some(name.clone()), round: m + 1, index: 0 };
                let mut rng = stream_of("oracle", m);
                let given = answers::ask(rep.world.oracle.as_ref(), &asked, &q, &mut rng, rep.record, &mut records)?;
                let query = serde_json::to_value(&q).unwrap_or(serde_json::Value::Null);
                log.push(QueryRecord { arm: name.clone(), repetition: rep.index, round: m + 1, query });
                training.push(q, given.answer, given.teacher_seconds);
                totals.asked += 1;
                model = learner.fit(view, &training.data, &mut stream_of("fit", totals.asked))?;
            } else if !ask {
                totals.executed(&execute(&model, &q)?, &mut mission);
            }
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
