//! One arm of one repetition: fit → evaluate → select → ask → record, for
//! `rounds` rounds or until the query budget is spent or the strategy has
//! nothing left to ask. Everything else (progress, maps, files) is an
//! [`Observer`] called at fixed moments.

use super::observe::{Moment, Observer, Round};
use super::runner::Rep;
use crate::answers::{self, AnswerRecord};
use crate::config::OutputConfig;
use crate::domain::{Answer, Dataset, Domain, Effort};
use crate::error::Error;
use crate::metrics::{Measurement, MetricValue};
use crate::oracle::{Asked, Part};
use crate::query::QueryContext;
use crate::rng::stream;
use crate::stop::{StopContext, StopDecision};
use serde::{Deserialize, Serialize};

/// A training set, the (query, answer) pairs it was built from, the
/// teacher's seconds of each (when known), and what it cost.
pub(crate) struct Answered<D: Domain> {
    pub data: D::Dataset,
    pub pairs: Vec<(D::Query, D::Answer)>,
    pub seconds: Vec<Option<f64>>,
    pub effort: Effort,
}

impl<D: Domain> Clone for Answered<D> {
    fn clone(&self) -> Self {
        Self {
            data: self.data.clone(),
            pairs: self.pairs.clone(),
            seconds: self.seconds.clone(),
            effort: self.effort.clone(),
        }
    }
}

impl<D: Domain> Answered<D> {
    pub fn empty() -> Self {
        Self { data: D::Dataset::default(), pairs: Vec::new(), seconds: Vec::new(), effort: Effort::default() }
    }
    pub fn from_saved(saved: Vec<SavedExample<D::Query, D::Answer>>) -> Self {
        let mut out = Self::empty();
        for e in saved {
            out.push(e.query, e.answer, e.teacher_seconds);
        }
        out
    }
    /// The examples at `positions`, in that order.
    pub fn pick(&self, positions: impl IntoIterator<Item = usize>) -> Self {
        let mut out = Self::empty();
        for i in positions {
            let (q, a) = self.pairs[i].clone();
            out.push(q, a, self.seconds[i]);
        }
        out
    }
    pub fn push(&mut self, q: D::Query, a: D::Answer, teacher_seconds: Option<f64>) {
        self.effort.add(&a.effort());
        if let Some(s) = teacher_seconds {
            self.effort.add(&Effort(vec![("teacher_seconds", s)]));
        }
        self.pairs.push((q.clone(), a.clone()));
        self.seconds.push(teacher_seconds);
        self.data.push(q, a);
    }
    /// The examples as saved (training-set files and checkpoint units).
    pub fn saved(&self) -> Vec<SavedExample<&D::Query, &D::Answer>> {
        self.pairs
            .iter()
            .zip(&self.seconds)
            .map(|((query, answer), &teacher_seconds)| SavedExample { query, answer, teacher_seconds })
            .collect()
    }
    pub fn queries(&self) -> usize {
        self.pairs.len()
    }
}

/// One saved example of a training set (`training_sets/<arm>/rep<r>.json`).
#[derive(Serialize, Deserialize)]
pub(crate) struct SavedExample<Q, A> {
    pub query: Q,
    pub answer: A,
    /// The teacher's seconds (a person's answers); absent for a simulated teacher.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub teacher_seconds: Option<f64>,
}

/// One asked query, for `queries.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct QueryRecord {
    pub arm: String,
    pub repetition: usize,
    pub round: usize,
    pub query: serde_json::Value,
}

/// Where and why an arm stopped early (a line of `stops.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct StopRecord {
    pub arm: String,
    pub repetition: usize,
    /// The round whose model is the arm's last.
    pub round: usize,
    /// Queries asked up to it.
    pub queries: usize,
    /// The rule's position in the arm's `stop` list.
    pub rule: usize,
    /// The rule's kind.
    pub kind: String,
    /// The rule's reason.
    pub reason: String,
}

/// The metric of the row that marks an arm's stop round: `stop_<index>_<kind>` (value 1).
pub(crate) fn stop_metric(rule: usize, kind: &str) -> String {
    format!("{}{rule}_{kind}", crate::report::stopping::PREFIX)
}

/// What one arm of one repetition produced (a checkpoint unit).
pub(crate) struct ArmResult<D: Domain> {
    pub rows: Vec<Measurement>,
    pub queries: Vec<QueryRecord>,
    pub training: Answered<D>,
    /// Answer records of the arm's own seed set and rounds (when recording).
    pub answers: Vec<AnswerRecord>,
    /// Where a stopping rule ended the arm, if one did.
    pub stop: Option<StopRecord>,
}

/// The effort recorded for `training`: the answers' own, and the amounts of
/// [`Domain::view_effort`] an `output.x_axis` axis reads.
pub(crate) fn effort_of<D: Domain>(output: &OutputConfig, view: &D::View, training: &Answered<D>) -> Effort {
    let mut effort = training.effort.clone();
    if output.effort_spec().is_some() {
        let extra = D::view_effort(view, &training.data);
        effort.add(&Effort(extra.0.into_iter().filter(|(k, _)| output.wants_counter(k)).collect()));
    }
    effort
}

/// The rows of one evaluation: every metric, every kind of effort so far, and the queries asked.
pub(crate) fn push_rows(
    rows: &mut Vec<Measurement>,
    key: (&str, usize, usize, usize),
    values: &[MetricValue],
    effort: &Effort,
    asked: usize,
) {
    let (arm, repetition, round, examples) = key;
    let mut push = |metric: &str, value: f64| {
        rows.push(Measurement { arm: arm.into(), repetition, round, examples, metric: metric.into(), value });
    };
    for v in values {
        push(&v.name, v.value);
    }
    for &(k, v) in &effort.0 {
        push(k, v);
    }
    push("queries", asked as f64);
}

/// Runs arm `index` of `rep` from `start` (a training set and the answer
/// records of its own seed set), offering its strategy `pool`.
/// With `evaluate` off (the subsets design) rounds are not measured and
/// the arm stops before fitting its final set: only that set matters.
pub(crate) fn run_arm<D: Domain>(
    rep: &Rep<'_, D>,
    index: usize,
    (start, mut records): (Answered<D>, Vec<AnswerRecord>),
    pool: &[D::Query],
    evaluate: bool,
) -> Result<ArmResult<D>, Error> {
    let run = rep.run;
    let obs: &dyn Observer<D> = run.observer;
    let arm = &run.cfg.arms[index];
    let name = &arm.name;
    let learner = run.parts.learner(Some(index))?;
    let mut strategy = run.parts.strategy(&format!("arms[{index}].strategy"))?;
    let stream_of = |what: &str, round: usize| stream(rep.seed, &format!("arm/{name}/{what}"), round as u64);
    let view: &D::View = &rep.world.scene.view;
    let limit = if arm.max_queries == 0 { usize::MAX } else { arm.max_queries };
    let mut training = start;
    let mut rows = Vec::new();
    let mut log = Vec::new();
    // the strategy's notes on a selection go with the rows of the round its queries are answered in
    let mut notes: Vec<MetricValue> = Vec::new();
    let mut rules = run.parts.stops(index)?;
    let probe_count = rules.iter().map(|r| r.probes()).max().unwrap_or(0);
    // drawn once per arm and repetition: every round scores the same probes
    let probes: Vec<D::Query> = if probe_count > 0 {
        D::probe_queries(view, probe_count, &mut stream_of("stop-probes", 0))
    } else {
        Vec::new()
    };
    if probe_count > 0 && probes.is_empty() {
        let message = format!("the {} domain draws no probe queries for the strategy to score", D::NAME);
        return Err(Error::Plugin(crate::error::PluginError::precondition("stop", message)));
    }
    let mut stop = None;

    for round in 0..=arm.rounds {
        let last = round == arm.rounds || training.queries() >= limit;
        let at =
            Round { rep: rep.index, arm, round, last, evaluated: evaluate, data: &training.data, world: &rep.world };
        if !evaluate && last {
            obs.observe(&Moment::Ended(&at, None, strategy.as_ref()))?;
            break;
        }
        let model = learner.fit(view, &training.data, &mut stream_of("fit", round))?;
        if evaluate {
            let values = rep.world.evaluator.evaluate(&model, &training.data)?;
            let key = (name.as_str(), rep.index, round, training.data.len());
            let effort = effort_of(&run.cfg.output, view, &training);
            push_rows(&mut rows, key, &values, &effort, training.queries());
            for n in std::mem::take(&mut notes) {
                rows.push(Measurement {
                    arm: name.clone(),
                    repetition: rep.index,
                    round,
                    examples: training.data.len(),
                    metric: n.name,
                    value: n.value,
                });
            }
            obs.observe(&Moment::Steps(1))?;
        }
        obs.observe(&Moment::Fitted(&at, &model))?;
        if last {
            obs.observe(&Moment::Ended(&at, Some(&model), strategy.as_ref()))?;
            break;
        }
        let ctx = QueryContext {
            view,
            data: &training.data,
            model: &model,
            learner: learner.as_ref(),
            round: round + 1,
            pool,
        };
        if !rules.is_empty() {
            let scores = match probes.is_empty() {
                true => None,
                false => {
                    let scored = strategy.score_queries(&ctx, &probes, &mut stream_of("stop-score", round));
                    let none = || {
                        crate::error::PluginError::precondition(strategy.name(), "this strategy cannot score queries")
                    };
                    Some(scored.ok_or_else(none)??)
                }
            };
            let mut effort = training.effort.clone();
            effort.add(&D::view_effort(view, &training.data));
            let sc = StopContext {
                view,
                data: &training.data,
                model: &model,
                round,
                queries: training.queries(),
                effort: &effort,
                scores: scores.as_deref(),
            };
            let fired = rules
                .iter_mut()
                .enumerate()
                .map(|(j, r)| Ok((j, r.name(), r.check(&sc)?)))
                .find(|d: &Result<_, Error>| !matches!(d, Ok((_, _, StopDecision::Continue))))
                .transpose()?;
            if let Some((j, kind, StopDecision::Stop(reason))) = fired {
                rows.push(Measurement {
                    arm: name.clone(),
                    repetition: rep.index,
                    round,
                    examples: training.data.len(),
                    metric: stop_metric(j, kind),
                    value: 1.0,
                });
                let (repetition, queries) = (rep.index, training.queries());
                stop = Some(StopRecord {
                    arm: name.clone(),
                    repetition,
                    round,
                    queries,
                    rule: j,
                    kind: kind.into(),
                    reason,
                });
                obs.observe(&Moment::Ended(&at, Some(&model), strategy.as_ref()))?;
                if evaluate {
                    obs.observe(&Moment::Steps((arm.rounds - round) as u64))?;
                }
                break;
            }
        }
        let budget = arm.batch.min(limit - training.queries());
        let queries = strategy.select(&ctx, budget, &mut stream_of("select", round))?;
        notes = strategy.notes();
        obs.observe(&Moment::Selected(&at, strategy.as_ref()))?;
        if queries.is_empty() {
            obs.observe(&Moment::Ended(&at, Some(&model), strategy.as_ref()))?;
            if evaluate {
                obs.observe(&Moment::Steps((arm.rounds - round) as u64))?;
            }
            break;
        }
        let mut rng = stream_of("oracle", round);
        let mut answered = Vec::new();
        let mut asked =
            Asked { repetition: rep.index, part: Part::Round, arm: Some(name.clone()), round: round + 1, index: 0 };
        for q in queries {
            let mut next = Some(q);
            while let Some(q) = next.take() {
                if training.queries() + answered.len() >= limit {
                    break;
                }
                let given = answers::ask(rep.world.oracle.as_ref(), &asked, &q, &mut rng, rep.record, &mut records)?;
                asked.index += 1;
                let query = serde_json::to_value(&q).unwrap_or(serde_json::Value::Null);
                log.push(QueryRecord { arm: name.clone(), repetition: rep.index, round: round + 1, query });
                next = strategy.follow_up(&ctx, &q, &given.answer);
                answered.push((q, given));
            }
        }
        for (q, g) in answered {
            training.push(q, g.answer, g.teacher_seconds);
        }
    }
    Ok(ArmResult { rows, queries: log, training, answers: records, stop })
}
