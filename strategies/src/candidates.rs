//! Candidate waypoint pairs and path-aggregated scores, shared by the
//! pool-based navigation strategies (`novelty`, `qbb`, `plan-divergence`).
//!
//! Silver, Bagnell & Stentz (§III-A) score a candidate start/goal pair by the
//! novelty (or uncertainty) the learner would meet on the way: the pair is
//! planned under the current cost function and, optionally, under the
//! initial constant-cost hypothesis, and the per-cell scores are aggregated
//! along each plan. A pair's score is the largest aggregate over the
//! hypotheses (the expert will draw their own path, which may follow either).
//!
//! Candidates are drawn in groups that share a start cell, so that the
//! planner's `plan_many` can answer each group with one one-to-all search.

use alfd_framework::planner::Plan;
use alfd_framework::prelude::*;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Which cost hypothesis a candidate is planned under.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Hypothesis {
    /// The current learned cost.
    Current,
    /// The learner's prior (LEARCH: the constant initial cost).
    Initial,
}

/// How per-cell scores are combined along a path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Aggregate {
    /// Sum over the path's cells (long novel paths score most).
    #[default]
    Sum,
    /// Mean over the path's cells.
    Mean,
    /// Largest cell score on the path.
    Max,
}

impl Aggregate {
    /// The aggregate of `scores` at the cells of `path` (row-major lookup).
    pub fn over(self, path: &[Cell], shape: Shape, scores: &[f64]) -> f64 {
        let vals = path.iter().map(|&c| scores[shape.index(c)]);
        match self {
            Aggregate::Sum => vals.sum(),
            Aggregate::Mean => {
                if path.is_empty() {
                    0.0
                } else {
                    vals.sum::<f64>() / path.len() as f64
                }
            }
            Aggregate::Max => vals.fold(0.0, f64::max),
        }
    }
}

/// How candidates are drawn and scored.
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateSpec {
    /// Number of candidate pairs.
    pub candidates: usize,
    /// Distinct start cells they share (each group: one one-to-all search).
    pub starts: usize,
    /// Minimum start–goal separation in cells (0: the world's).
    pub min_separation: u32,
    /// Cost hypotheses to plan under.
    pub hypotheses: Vec<Hypothesis>,
    /// Aggregation along a plan.
    pub aggregate: Aggregate,
}

/// Scored candidates.
#[derive(Debug, Clone)]
pub struct Scored {
    /// The candidate pairs.
    pub queries: Vec<PathQuery>,
    /// One score per pair (largest aggregate over the hypotheses).
    pub scores: Vec<f64>,
    /// The plan of each pair under the current cost (the learner's prediction).
    pub plans: Vec<Option<Plan>>,
}

/// Draws `spec.candidates` pairs in `spec.starts` groups sharing a start.
pub fn draw(view: &NavView, spec: &CandidateSpec, rng: &mut StreamRng) -> Vec<PathQuery> {
    let s = view.shape();
    let groups = spec.starts.clamp(1, spec.candidates.max(1));
    let mut out = Vec::with_capacity(spec.candidates);
    for g in 0..groups {
        // spread the remainder over the first groups
        let n = spec.candidates / groups + usize::from(g < spec.candidates % groups);
        let first = view.random_query(spec.min_separation, rng);
        out.push(first);
        for _ in 1..n {
            // same start, new goal at the required separation
            let q = loop {
                let goal = Cell::new(rng.gen_range(0..s.rows as u32), rng.gen_range(0..s.cols as u32));
                let want = if spec.min_separation == 0 { view.min_separation } else { spec.min_separation };
                let cap = (s.rows.max(s.cols) as u32).saturating_sub(1) / 2;
                if goal != first.start && goal.chebyshev(first.start) >= want.min(cap) {
                    break PathQuery::new(first.start, goal);
                }
            };
            out.push(q);
        }
    }
    out
}

/// Plans `queries` under each hypothesis of `spec` and aggregates `cell_scores`
/// (row-major, one per cell) along each plan.
pub fn score(
    view: &NavView,
    model: &NavModel,
    queries: Vec<PathQuery>,
    cell_scores: &[f64],
    spec: &CandidateSpec,
) -> Scored {
    let shape = view.shape();
    let current = view.planner.plan_many(&model.cost, &queries);
    let mut scores: Vec<f64> = vec![f64::NEG_INFINITY; queries.len()];
    for h in &spec.hypotheses {
        let owned;
        let plans = match h {
            Hypothesis::Current => &current,
            Hypothesis::Initial => {
                owned = view.planner.plan_many(&model.initial, &queries);
                &owned
            }
        };
        for (s, p) in scores.iter_mut().zip(plans) {
            let v = p.as_ref().map_or(0.0, |p| spec.aggregate.over(&p.path, shape, cell_scores));
            *s = s.max(v);
        }
    }
    for s in &mut scores {
        if !s.is_finite() {
            *s = 0.0;
        }
    }
    Scored { queries, scores, plans: current }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::test_utils::{ConstantLearner, two_terrain_scene};

    fn spec() -> CandidateSpec {
        CandidateSpec {
            candidates: 23,
            starts: 4,
            min_separation: 5,
            hypotheses: vec![Hypothesis::Current],
            aggregate: Aggregate::Sum,
        }
    }

    #[test]
    fn draws_groups_sharing_starts() {
        let scene = two_terrain_scene(Shape::new(30, 30));
        let q = draw(&scene.view, &spec(), &mut stream(1, "c", 0));
        assert_eq!(q.len(), 23);
        let mut starts: Vec<Cell> = q.iter().map(|x| x.start).collect();
        starts.sort();
        starts.dedup();
        assert!(starts.len() <= 4, "{starts:?}");
        assert!(q.iter().all(|x| x.start.chebyshev(x.goal) >= 5));
    }

    #[test]
    fn aggregates_along_plans() {
        let scene = two_terrain_scene(Shape::new(12, 12));
        let model = ConstantLearner(1.0).fit(&scene.view, &NavDataset::default(), &mut stream(0, "f", 0)).unwrap();
        let shape = scene.view.shape();
        // score 1 on the last column only
        let cells: Vec<f64> = (0..shape.len()).map(|i| f64::from(u8::from(i % 12 == 11))).collect();
        let q =
            vec![PathQuery::new(Cell::new(0, 0), Cell::new(0, 11)), PathQuery::new(Cell::new(0, 0), Cell::new(11, 0))];
        let mut sp = spec();
        let s = score(&scene.view, &model, q.clone(), &cells, &sp);
        assert_eq!(s.scores, vec![1.0, 0.0]);
        sp.aggregate = Aggregate::Mean;
        let s = score(&scene.view, &model, q, &cells, &sp);
        assert!((s.scores[0] - 1.0 / 12.0).abs() < 1e-12);
    }
}
