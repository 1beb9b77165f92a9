//! Candidate waypoint pairs and path-aggregated scores, shared by the
//! pool-based navigation strategies (`novelty`, `qbb`, `plan-divergence`).
//!
//! Silver, Bagnell & Stentz (§III) score a candidate start/goal pair by the
//! novelty (or uncertainty) the learner would meet on the way: the pair is
//! planned under the current cost function and, optionally, under the
//! initial constant-cost hypothesis, and the per-cell scores are aggregated
//! along each plan. A pair's score is the largest aggregate over the
//! hypotheses (the expert will draw their own path, which may follow either).
//!
//! Candidates are drawn in groups that share a start cell, so that the
//! planner's `plan_many` can answer each group with one one-to-all search.
//! Under a constant cost (LEARCH's initial hypothesis) no search is needed:
//! the straight 8-connected line between the ends is an optimal path
//! ([`straight_line`]), which halves the cost of scoring with both
//! hypotheses.

use crate::diversity::Diversity;
use alfd_nav::planner::Plan;
use alfd_nav::prelude::*;
use serde::{Deserialize, Serialize};

alfd_framework::params! {
    /// The candidate pool of a pool strategy and how its batch is chosen:
    /// the keys every pool strategy shares (flattened into its table).
    #[derive(Debug, Clone, PartialEq)]
    pub struct Candidates {
        /// random candidate start/goal pairs scored per round, at least 1
        #[max = 100_000]
        pub candidates: usize = 500,
        /// distinct start cells the candidates share (one one-to-all search each, a speed option),
        /// 1 to `candidates`; 0 = independent random pairs, each with its own start (the paper's design)
        #[max = 100_000]
        pub starts: usize = 25,
        /// minimum start-goal distance in cells (Chebyshev); 0 = the world's `min_separation`
        #[max = 100_000]
        pub min_separation: u32 = 0,
        /// how the batch is drawn from the scored candidates: "proportional" (random,
        /// probability proportional to score) or "greedy" (top scores)
        pub selection: SelectionRule = SelectionRule::Proportional,
        /// spread the batch: `{ kind = "path-overlap", weight = w }` discounts each candidate's score by
        /// w x the share of its planned path on the batch's earlier choices, w in (0, 1]; none = off
        pub diversity: Option<Diversity> = None,
    }
}

impl Params for Candidates {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("candidates", self.candidates, 1)?;
        check::count_in("starts", self.starts, 0, self.candidates)?;
        self.diversity.as_ref().map_or(Ok(()), Diversity::validate)
    }
}

alfd_framework::params! {
    /// How per-cell scores (novelty, uncertainty) become a candidate's score:
    /// planned under which cost hypotheses, combined how along each plan.
    #[derive(Debug, Clone, PartialEq)]
    pub struct AlongPlans {
        /// cost hypotheses each candidate is planned under: "current" and/or "initial" (not empty)
        pub hypotheses: Vec<Hypothesis> = vec![Hypothesis::Current, Hypothesis::Initial],
        /// how the per-cell scores are combined along a plan: "sum", "mean" or "max"
        pub aggregate: Aggregate = Aggregate::Sum,
    }
}

impl Params for AlongPlans {
    fn validate(&self) -> Result<(), ParamError> {
        if self.hypotheses.is_empty() {
            return Err(ParamError::new("hypotheses", "[]", "a non-empty list of \"current\" and/or \"initial\""));
        }
        Ok(())
    }
}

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

/// Scored candidates.
#[derive(Debug, Clone)]
pub struct Scored {
    /// One score per pair (largest aggregate over the hypotheses).
    pub scores: Vec<f64>,
    /// The plan of each pair under the current cost (the learner's prediction).
    pub plans: Vec<Option<Plan>>,
}

/// Draws `spec.candidates` pairs in `spec.starts` groups sharing a start
/// (`starts = 0`: independent pairs, the same draws as `starts = candidates`).
pub fn draw(view: &NavView, spec: &Candidates, rng: &mut StreamRng) -> Vec<PathQuery> {
    let groups = if spec.starts == 0 { spec.candidates.max(1) } else { spec.starts.clamp(1, spec.candidates.max(1)) };
    let mut out = Vec::with_capacity(spec.candidates);
    for g in 0..groups {
        // spread the remainder over the first groups
        let n = spec.candidates / groups + usize::from(g < spec.candidates % groups);
        let first = view.random_query(spec.min_separation, rng);
        out.push(first);
        for _ in 1..n {
            // same start, new goal at the required separation (the same
            // draws as the rejection loop this replaced: nodata goals are
            // rejected too; but bounded)
            out.push(view.random_goal(first.start, spec.min_separation, rng));
        }
    }
    out
}

/// The 8-connected cells of the straight line from `a` to `b`: `n = `
/// Chebyshev distance steps, cell `t` at the rounded `a + t (b − a) / n`.
/// Every step moves one cell along the major axis and at most one along the
/// other, so the line has the fewest steps and diagonals an 8-connected path
/// can have: it is optimal under any constant cost.
pub fn straight_line(a: Cell, b: Cell) -> Vec<Cell> {
    let n = i64::from(a.chebyshev(b));
    if n == 0 {
        return vec![a];
    }
    // rounded linear interpolation, exact at both ends
    let lerp = |p: u32, q: u32, t: i64| {
        let v = i64::from(p) + (2 * t * (i64::from(q) - i64::from(p)) + n).div_euclid(2 * n);
        u32::try_from(v).expect("between the two ends, so within u32")
    };
    (0..=n).map(|t| Cell::new(lerp(a.row, b.row, t), lerp(a.col, b.col, t))).collect()
}

/// Plans `queries` under `cost`: straight lines when the cost is constant
/// (see [`straight_line`]), else the view's planner.
pub fn plan_all(view: &NavView, cost: &CostGrid, queries: &[PathQuery]) -> Vec<Option<Plan>> {
    if cost.min_cost() != cost.max_cost() {
        return view.planner.plan_many(cost, queries);
    }
    let shape = cost.shape();
    queries
        .iter()
        .map(|q| {
            (shape.contains(q.start) && shape.contains(q.goal)).then(|| {
                let path = straight_line(q.start, q.goal);
                Plan { cost: cost.path_cost(&path), path }
            })
        })
        .collect()
}

/// Plans `queries` under each hypothesis of `spec` and aggregates `cell_scores`
/// (row-major, one per cell) along each plan.
pub fn score(
    view: &NavView,
    model: &NavModel,
    queries: &[PathQuery],
    cell_scores: &[f64],
    spec: &AlongPlans,
) -> Scored {
    let shape = view.shape();
    let current = plan_all(view, &model.cost, queries);
    let mut scores: Vec<f64> = vec![f64::NEG_INFINITY; queries.len()];
    for h in &spec.hypotheses {
        let owned;
        let plans = match h {
            Hypothesis::Current => &current,
            Hypothesis::Initial if std::sync::Arc::ptr_eq(&model.initial, &model.cost) => &current,
            Hypothesis::Initial => {
                owned = plan_all(view, &model.initial, queries);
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
    Scored { scores, plans: current }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_nav::test_utils::{ConstantLearner, two_terrain_scene};
    use rand::Rng;

    fn spec() -> Candidates {
        Candidates { candidates: 23, starts: 4, min_separation: 5, ..Default::default() }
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
    fn zero_starts_draws_independent_pairs() {
        // starts = 0 is one start per candidate: the same draws as starts = candidates
        let scene = two_terrain_scene(Shape::new(30, 30));
        let zero = Candidates { starts: 0, ..spec() };
        let q = draw(&scene.view, &zero, &mut stream(1, "c", 0));
        assert_eq!(q, draw(&scene.view, &Candidates { starts: 23, ..spec() }, &mut stream(1, "c", 0)));
        let mut starts: Vec<Cell> = q.iter().map(|x| x.start).collect();
        starts.sort();
        starts.dedup();
        assert!(starts.len() > 15, "{starts:?}");
        assert!(zero.validate().is_ok());
        assert!(Candidates { starts: 24, ..spec() }.validate().is_err());
    }

    #[test]
    fn straight_lines_are_optimal_under_a_constant_cost() {
        use alfd_nav::test_utils::SimpleDijkstra;
        let shape = Shape::new(30, 40);
        let flat = CostGrid::constant(shape, 2.5).unwrap();
        let mut rng = stream(4, "lines", 0);
        for _ in 0..200 {
            let a = Cell::new(rng.gen_range(0..30), rng.gen_range(0..40));
            let b = Cell::new(rng.gen_range(0..30), rng.gen_range(0..40));
            let line = straight_line(a, b);
            assert_eq!((line[0], line[line.len() - 1]), (a, b));
            assert!(line.windows(2).all(|w| w[0].chebyshev(w[1]) == 1), "{a:?} -> {b:?}: {line:?}");
            let best = SimpleDijkstra.plan(&flat, a, b).unwrap().cost;
            assert!((flat.path_cost(&line) - best).abs() < 1e-9 * best.max(1.0), "{a:?} -> {b:?}");
        }
        assert_eq!(straight_line(Cell::new(3, 3), Cell::new(3, 3)), vec![Cell::new(3, 3)]);
    }

    #[test]
    fn constant_costs_are_planned_without_search() {
        // plan_all gives optimal plans under a constant cost, the planner's
        // under any other, and None outside the grid
        let scene = two_terrain_scene(Shape::new(16, 16));
        let q = vec![
            PathQuery::new(Cell::new(0, 0), Cell::new(15, 9)),
            PathQuery::new(Cell::new(2, 14), Cell::new(15, 0)),
            PathQuery::new(Cell::new(2, 14), Cell::new(16, 0)),
        ];
        let flat = CostGrid::constant(Shape::new(16, 16), 1.0).unwrap();
        let plans = plan_all(&scene.view, &flat, &q);
        assert!(plans[2].is_none());
        for (p, q) in plans.iter().zip(&q).take(2) {
            let p = p.as_ref().unwrap();
            assert_eq!(p.path, straight_line(q.start, q.goal));
            assert!((p.cost - q.start.octile(q.goal)).abs() < 1e-9);
        }
        let cost = alfd_nav::test_utils::two_terrain_cost(&scene);
        assert_eq!(plan_all(&scene.view, &cost, &q), scene.view.planner.plan_many(&cost, &q));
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
        let mut sp = AlongPlans { hypotheses: vec![Hypothesis::Current], aggregate: Aggregate::Sum };
        let s = score(&scene.view, &model, &q, &cells, &sp);
        assert_eq!(s.scores, vec![1.0, 0.0]);
        sp.aggregate = Aggregate::Mean;
        let s = score(&scene.view, &model, &q, &cells, &sp);
        assert!((s.scores[0] - 1.0 / 12.0).abs() < 1e-12);
    }
}
