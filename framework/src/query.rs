//! The [`QueryStrategy`] extension point, and selection rules strategies share.

use crate::domain::Domain;
use crate::error::PluginError;
use crate::figure::Figure;
use crate::learner::Learner;
use crate::rng::StreamRng;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Everything a strategy may look at: what a real learner could see.
///
/// There is deliberately no oracle and no truth here: the hidden true cost
/// or ideal trajectory cannot reach a strategy through this type.
pub struct QueryContext<'a, D: Domain> {
    /// The learner's view of the world (features, task description, tools).
    pub view: &'a D::View,
    /// The training set so far.
    pub data: &'a D::Dataset,
    /// The model fitted to `data` this round.
    pub model: &'a D::Model,
    /// The learner, for strategies that fit committees (query by bagging).
    pub learner: &'a dyn Learner<D>,
    /// Round number, 0 for the seed set.
    pub round: usize,
    /// Queries a design offers to pick from (the `augment` design's unused
    /// expert pool, in random order); empty otherwise.
    pub pool: &'a [D::Query],
}

/// Chooses the next queries. Only [`QueryStrategy::select`] is required.
///
/// Unlike a pure "score a fixed pool" interface, `select` returns queries:
/// the strategies differ in where candidates come from (random waypoint
/// pairs, an expert's landmarks, change points of an executed motion), so
/// each forms its own candidates. Pool-based strategies score them and pick
/// with [`choose`]. Strategies return decisions only; the experiment loop
/// asks the oracle, counts, logs and checkpoints.
pub trait QueryStrategy<D: Domain>: Send {
    /// Registry name, identical to the TOML `kind`.
    fn name(&self) -> &'static str;
    /// Up to `budget` queries to ask now, most wanted first. An empty result
    /// means the strategy has nothing left to ask (the arm stops early).
    fn select(
        &mut self,
        ctx: &QueryContext<'_, D>,
        budget: usize,
        rng: &mut StreamRng,
    ) -> Result<Vec<D::Query>, PluginError>;
    /// A query that follows from an answer (skills: "show me this part again"
    /// after a "no" label). Default: none.
    fn follow_up(&mut self, _ctx: &QueryContext<'_, D>, _query: &D::Query, _answer: &D::Answer) -> Option<D::Query> {
        None
    }
    /// Pictures of the last selection (novelty map, uncertainty map, ...).
    /// Default: none.
    fn figures(&self) -> Vec<Figure> {
        Vec::new()
    }
    /// One score per query of `queries` (larger: more worth asking about),
    /// for the `stream` design's filter: it asks the teacher about a mission
    /// only when its score passes the arm's rule. `None`: this strategy
    /// cannot score a given query (see [`QueryStrategy::scores_queries`]).
    /// A strategy may keep what it fitted for scoring (a density model, a
    /// committee) while `ctx.round` and the training set's size stay the
    /// same: the stream design raises `ctx.round` with every answer.
    /// Default: `None`.
    fn score_queries(
        &mut self,
        _ctx: &QueryContext<'_, D>,
        _queries: &[D::Query],
        _rng: &mut StreamRng,
    ) -> Option<Result<Vec<f64>, PluginError>> {
        None
    }
    /// True when [`QueryStrategy::score_queries`] gives scores (checked
    /// when a config is resolved, so a filter that cannot score is a config
    /// error). Default: false.
    fn scores_queries(&self) -> bool {
        false
    }
    /// The `stream` design's step `step` (0-based) of `mission`: the next
    /// question the robot may ask while it carries the mission out under
    /// `ctx.model`, or `None` when the mission is over. The design calls it
    /// with `step` = 0, 1, … and, between calls, scores the step
    /// ([`QueryStrategy::score_queries`]), then asks the teacher (and refits,
    /// so `ctx.model` may change between steps) or executes it.
    ///
    /// Default: the mission itself is the one step (navigation: "show me
    /// this route", or the route is driven). Skills' label-query strategies
    /// return a label query for each segment of the executed motion not yet
    /// confirmed, in time order.
    ///
    /// # Errors
    /// Whatever keeps the strategy from forming the step.
    fn mission_step(
        &mut self,
        _ctx: &QueryContext<'_, D>,
        mission: &D::Query,
        step: usize,
        _rng: &mut StreamRng,
    ) -> Result<Option<D::Query>, PluginError> {
        Ok((step == 0).then(|| mission.clone()))
    }
    /// In the `stream` design, the question that completes the answer to an
    /// asked step (skills: "show me this part again" after a *no* label),
    /// asked at once and learned from with it. Unlike
    /// [`QueryStrategy::follow_up`] it is never the next step: the design
    /// decides each step itself. Default: none.
    fn mission_follow_up(
        &mut self,
        _ctx: &QueryContext<'_, D>,
        _step: &D::Query,
        _answer: &D::Answer,
    ) -> Option<D::Query> {
        None
    }
    /// The smallest training set this strategy can work from (query by
    /// bagging needs demonstrations to resample). The loop checks it against
    /// the seed set before running, so the mistake is a config error.
    /// Default: 0.
    fn min_training_set(&self) -> usize {
        0
    }
    /// Numbers about the last selection that the loop records in
    /// `metrics.csv`, in the rows of the round the selected queries are
    /// answered in (the `bandit` strategy: which sub-strategy chose them,
    /// as `chose_<i>_<kind>` = 1 or 0). Default: none, so a strategy
    /// without notes adds no rows.
    fn notes(&self) -> Vec<crate::metrics::MetricValue> {
        Vec::new()
    }
}

/// How a batch is drawn from scored candidates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SelectionRule {
    /// Random draws without replacement, with probability proportional to score.
    #[default]
    Proportional,
    /// The highest scores.
    Greedy,
}

/// Indices of the `k` largest scores, best first (ties: lower index first;
/// NaN scores last).
///
/// ```
/// use alfd_framework::query::top_k;
/// assert_eq!(top_k(&[0.1, 3.0, 2.0, 3.0], 3), vec![1, 3, 2]);
/// ```
pub fn top_k(scores: &[f64], k: usize) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..scores.len()).collect();
    idx.sort_by(|&a, &b| {
        let (x, y) = (scores[a], scores[b]);
        match (x.is_nan(), y.is_nan()) {
            (true, true) => a.cmp(&b),
            (true, false) => std::cmp::Ordering::Greater,
            (false, true) => std::cmp::Ordering::Less,
            (false, false) => y.total_cmp(&x).then(a.cmp(&b)),
        }
    });
    idx.truncate(k);
    idx
}

/// `k` distinct indices drawn one after another with probability
/// proportional to their (non-negative) score among those left. When every
/// remaining score is zero, the rest are drawn uniformly.
pub fn proportional(scores: &[f64], k: usize, rng: &mut StreamRng) -> Vec<usize> {
    let mut w: Vec<f64> = scores.iter().map(|&s| if s.is_finite() && s > 0.0 { s } else { 0.0 }).collect();
    let mut left: Vec<usize> = (0..scores.len()).collect();
    let mut out = Vec::with_capacity(k.min(scores.len()));
    while out.len() < k && !left.is_empty() {
        let total: f64 = left.iter().map(|&i| w[i]).sum();
        let pos = if total > 0.0 {
            let mut u = rng.r#gen::<f64>() * total;
            let mut chosen = left.len() - 1;
            for (p, &i) in left.iter().enumerate() {
                if w[i] > 0.0 && u < w[i] {
                    chosen = p;
                    break;
                }
                u -= w[i];
            }
            // Rounding can leave `u` just above the last weight: fall back
            // to the last candidate with positive weight.
            if w[left[chosen]] == 0.0 {
                chosen = left.iter().rposition(|&i| w[i] > 0.0).unwrap_or(chosen);
            }
            chosen
        } else {
            rng.gen_range(0..left.len())
        };
        let i = left.swap_remove(pos);
        w[i] = 0.0;
        out.push(i);
    }
    out
}

/// Applies `rule` to `scores`.
pub fn choose(rule: SelectionRule, scores: &[f64], k: usize, rng: &mut StreamRng) -> Vec<usize> {
    match rule {
        SelectionRule::Greedy => top_k(scores, k),
        SelectionRule::Proportional => proportional(scores, k, rng),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;

    #[test]
    fn greedy_takes_the_top() {
        let s = [1.0, 9.0, f64::NAN, 5.0, 9.0];
        assert_eq!(choose(SelectionRule::Greedy, &s, 3, &mut stream(0, "t", 0)), vec![1, 4, 3]);
    }

    #[test]
    fn proportional_draws_high_scores_more_often() {
        // Candidate i has score i+1; draw one of 10, many times. The counts
        // must rise with the score: a chi-square style check of the ratio
        // between the top and bottom candidates with a fixed seed.
        let s: Vec<f64> = (1..=10).map(f64::from).collect();
        let mut rng = stream(42, "t", 0);
        let mut counts = [0usize; 10];
        let n = 20_000;
        for _ in 0..n {
            counts[proportional(&s, 1, &mut rng)[0]] += 1;
        }
        // expected share of i: (i+1)/55
        for (i, &c) in counts.iter().enumerate() {
            let expect = n as f64 * (i + 1) as f64 / 55.0;
            assert!((c as f64 - expect).abs() < 5.0 * expect.sqrt() + 5.0, "candidate {i}: {c} vs {expect}");
        }
        assert!(counts[9] > 5 * counts[0]);
    }

    #[test]
    fn proportional_returns_distinct_indices_even_with_zeros() {
        let s = [0.0, 0.0, 3.0, 0.0];
        let got = proportional(&s, 4, &mut stream(1, "t", 0));
        assert_eq!(got[0], 2, "the only positive score goes first");
        let mut sorted = got.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, vec![0, 1, 2, 3]);
    }

    #[test]
    fn same_seed_same_draws() {
        let s: Vec<f64> = (0..50).map(|i| f64::from(i % 7)).collect();
        let a = proportional(&s, 10, &mut stream(3, "t", 0));
        let b = proportional(&s, 10, &mut stream(3, "t", 0));
        assert_eq!(a, b);
    }
}
