//! `plan-divergence`: ask where the learner's plausible costmaps disagree
//! about the *route*, not just about costs (Silver, Bagnell & Stentz, ICRA
//! 2012, §IV). From a committee of bagged learners, a lower and an upper
//! bound costmap are formed (exp(mean ± k·std) of the log-costs, or the
//! observed min/max); each candidate pair is planned under both bounds, and
//! pairs whose two plans differ most are chosen.
//!
//! Divergence (`score = "path"`): the share of cells of one plan farther than
//! `tolerance` cells (Chebyshev) from the other plan, the larger of the two
//! directions; `score = "cost"`: the relative extra cost of each bound's plan
//! under the other bound, the larger of the two. Both are 0 when the bounds
//! coincide.

mod params;

pub use params::{Bounds, DivergenceScore, PlanDivergenceParams};

use crate::committee::Committee;
use crate::maps;
use crate::pool::{self, Pool, PoolScore};
use alfd_framework::figure::{ColorMap, Figure};
use alfd_nav::prelude::*;
use std::collections::HashMap;
use std::sync::Arc;

/// The plan-divergence scorer ([`PoolScore`]); [`PlanDivergence::strategy`] is the strategy: it over its
/// candidate pool.
pub struct PlanDivergence {
    params: PlanDivergenceParams,
    /// This round's lower and upper bound costmaps (from `prepare` to `chosen`).
    round_bounds: Option<(CostGrid, CostGrid)>,
    /// This round's candidates' plans under the lower and upper bound (from `score` to `chosen`).
    plans: (Vec<Option<Plan>>, Vec<Option<Plan>>),
    last: Option<LastRound>,
}

struct LastRound {
    lower: Arc<CostGrid>,
    upper: Arc<CostGrid>,
    lower_paths: Vec<Vec<Cell>>,
    upper_paths: Vec<Vec<Cell>>,
}

/// Share of the cells of `a` farther than `tol` cells (Chebyshev) from every cell of `b`.
pub fn share_far(a: &[Cell], b: &[Cell], tol: u32) -> f64 {
    if a.is_empty() {
        return 0.0;
    }
    if b.is_empty() {
        return 1.0;
    }
    let size = tol + 1;
    let mut buckets: HashMap<(u32, u32), Vec<Cell>> = HashMap::new();
    for &c in b {
        buckets.entry((c.row / size, c.col / size)).or_default().push(c);
    }
    let far = a
        .iter()
        .filter(|c| {
            let (br, bc) = (c.row / size, c.col / size);
            let near = (br.saturating_sub(1)..=br + 1).any(|r| {
                (bc.saturating_sub(1)..=bc + 1)
                    .any(|k| buckets.get(&(r, k)).is_some_and(|v| v.iter().any(|d| d.chebyshev(**c) <= tol)))
            });
            !near
        })
        .count();
    far as f64 / a.len() as f64
}

/// Divergence of two plans under `score`.
pub fn divergence(
    score: DivergenceScore,
    lower: &[Cell],
    upper: &[Cell],
    lo: &CostGrid,
    hi: &CostGrid,
    tol: u32,
) -> f64 {
    match score {
        DivergenceScore::Path => share_far(lower, upper, tol).max(share_far(upper, lower, tol)),
        DivergenceScore::Cost => {
            let rel = |g: &CostGrid, worse: &[Cell], best: &[Cell]| {
                let b = g.path_cost(best);
                if b > 0.0 { ((g.path_cost(worse) - b) / b).max(0.0) } else { 0.0 }
            };
            rel(hi, lower, upper).max(rel(lo, upper, lower))
        }
    }
}

impl PlanDivergence {
    /// A plan-divergence scorer.
    pub fn new(params: PlanDivergenceParams) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self { params, round_bounds: None, plans: (Vec::new(), Vec::new()), last: None })
    }

    /// The plan-divergence strategy: the scorer over its candidate pool.
    pub fn strategy(params: PlanDivergenceParams) -> Result<Pool<Self>, ParamError> {
        Pool::new(params.pool.clone(), Self::new(params)?)
    }

    /// Lower and upper bound costmaps of a committee.
    pub fn bounds(&self, committee: &Committee) -> Result<(CostGrid, CostGrid), PluginError> {
        let shape = committee
            .costs
            .first()
            .map(|c| c.shape())
            .ok_or_else(|| PluginError::precondition("plan-divergence", "empty committee"))?;
        let (lo, hi) = match self.params.bounds {
            Bounds::Std => {
                let s = committee.stats(true);
                let k = self.params.k;
                let lo = s.mean.iter().zip(&s.var).map(|(m, v)| (m - k * v.sqrt()).exp()).collect();
                let hi = s.mean.iter().zip(&s.var).map(|(m, v)| (m + k * v.sqrt()).exp()).collect();
                (lo, hi)
            }
            Bounds::MinMax => {
                let s = committee.stats(false);
                (s.min, s.max)
            }
        };
        let grid = |v: Vec<f64>| {
            CostGrid::new(shape, v).map_err(|e| PluginError::failed("plan-divergence", format!("bound costmap: {e}")))
        };
        Ok((grid(lo)?, grid(hi)?))
    }
}

impl PoolScore for PlanDivergence {
    fn name(&self) -> &'static str {
        "plan-divergence"
    }

    fn prepare(&mut self, ctx: &QueryContext<'_, Navigation>, rng: &mut StreamRng) -> Result<(), PluginError> {
        let committee = Committee::train(ctx, self.params.bags, rng)?;
        self.round_bounds = Some(self.bounds(&committee)?);
        Ok(())
    }

    fn score(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        pool: &[PathQuery],
        _rng: &mut StreamRng,
    ) -> Result<Vec<f64>, PluginError> {
        let (lo, hi) = self
            .round_bounds
            .as_ref()
            .ok_or_else(|| PluginError::failed("plan-divergence", "scored before prepare"))?;
        let plans_lo = ctx.view.planner.plan_many(lo, pool);
        let plans_hi = ctx.view.planner.plan_many(hi, pool);
        let scores: Vec<f64> = plans_lo
            .iter()
            .zip(&plans_hi)
            .map(|(a, b)| match (a, b) {
                (Some(a), Some(b)) => divergence(self.params.score, &a.path, &b.path, lo, hi, self.params.tolerance),
                _ => 0.0,
            })
            .collect();
        self.plans = (plans_lo, plans_hi);
        Ok(scores)
    }

    fn chosen(
        &mut self,
        _ctx: &QueryContext<'_, Navigation>,
        _pool: &[PathQuery],
        chosen: &[usize],
        _rng: &mut StreamRng,
    ) {
        let Some((lo, hi)) = self.round_bounds.take() else { return };
        let (plans_lo, plans_hi) = std::mem::take(&mut self.plans);
        self.last = Some(LastRound {
            lower_paths: pool::chosen_paths(&plans_lo, chosen),
            upper_paths: pool::chosen_paths(&plans_hi, chosen),
            lower: Arc::new(lo),
            upper: Arc::new(hi),
        });
    }

    fn figures(&self) -> Vec<Figure> {
        let Some(l) = &self.last else { return Vec::new() };
        let shape = l.lower.shape();
        let lo = maps::scalar(
            "lower_bound",
            "Lower-bound costmap (paths: its plans)",
            shape,
            l.lower.as_slice().to_vec(),
            ColorMap::Viridis,
            true,
            "cost",
        );
        let hi = maps::scalar(
            "upper_bound",
            "Upper-bound costmap (paths: its plans)",
            shape,
            l.upper.as_slice().to_vec(),
            ColorMap::Viridis,
            true,
            "cost",
        );
        vec![maps::with_paths(lo, &l.lower_paths, [0, 220, 255]), maps::with_paths(hi, &l.upper_paths, [255, 60, 200])]
    }

    fn min_training_set(&self) -> usize {
        1
    }
}

/// Registers `plan-divergence`.
pub fn register(registry: &mut Registry) -> Result<(), alfd_framework::error::RegistryError> {
    registry.domain_mut::<alfd_nav::Navigation>()?.strategies.add(
        "plan-divergence",
        "pairs whose plans under lower and upper bound costmaps (from bagged learners) differ most",
        |p: PlanDivergenceParams, ctx| {
            Ok(Box::new(PlanDivergence::strategy(p).map_err(|e| ConfigError::from_param(ctx.key, e))?))
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::candidates;
    use alfd_nav::test_utils::{ConstantLearner, PlanningOracle, two_terrain_cost, two_terrain_scene};

    #[test]
    fn share_far_counts_cells_beyond_tolerance() {
        let a: Vec<Cell> = (0..10).map(|c| Cell::new(0, c)).collect();
        let b: Vec<Cell> = (0..10).map(|c| Cell::new(if c < 5 { 0 } else { 4 }, c)).collect();
        assert_eq!(share_far(&a, &a, 0), 0.0);
        // a's cells at columns 5 and 6 are within 2 of b's (0, 4); 7, 8, 9 are not
        assert_eq!(share_far(&a, &b, 2), 0.3);
        assert_eq!(share_far(&a, &b, 4), 0.0);
        assert_eq!(share_far(&a, &[], 1), 1.0);
    }

    #[test]
    fn divergence_is_zero_when_bounds_are_equal() {
        // A constant learner's committee is unanimous: lower = upper.
        let scene = two_terrain_scene(Shape::new(16, 16));
        let oracle = PlanningOracle::new(two_terrain_cost(&scene));
        let mut data = NavDataset::default();
        for q in
            [PathQuery::new(Cell::new(0, 0), Cell::new(15, 15)), PathQuery::new(Cell::new(15, 0), Cell::new(0, 15))]
        {
            data.push(q, oracle.answer(&q, &mut stream(0, "o", 0)).unwrap());
        }
        let learner = ConstantLearner(3.0);
        let model = learner.fit(&scene.view, &data, &mut stream(0, "f", 0)).unwrap();
        let ctx =
            QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        for score in [DivergenceScore::Path, DivergenceScore::Cost] {
            let pool = crate::candidates::Candidates { candidates: 12, starts: 3, ..Default::default() };
            let p = PlanDivergenceParams { bags: 3, pool, score, ..Default::default() };
            let mut s = PlanDivergence::strategy(p).unwrap();
            let committee = Committee::train(&ctx, 3, &mut stream(1, "c", 0)).unwrap();
            let (lo, hi) = s.scorer().bounds(&committee).unwrap();
            assert_eq!(lo, hi);
            let pool = candidates::draw(ctx.view, s.candidates(), &mut stream(2, "d", 0));
            for q in &pool {
                let a = ctx.view.planner.plan(&lo, q.start, q.goal).unwrap();
                let b = ctx.view.planner.plan(&hi, q.start, q.goal).unwrap();
                assert_eq!(divergence(score, &a.path, &b.path, &lo, &hi, 0), 0.0);
            }
            assert_eq!(s.select(&ctx, 2, &mut stream(3, "s", 0)).unwrap().len(), 2);
            assert_eq!(s.figures().len(), 2);
        }
    }
}
