//! A committee of bagged learners (query by bagging, Abe & Mamitsuka 1998;
//! Silver, Bagnell & Stentz §IV): the learner is trained on bootstrap
//! resamples of the demonstrations, and the spread of the committee's costs
//! measures where the model is uncertain.
//!
//! Bags are trained in parallel; bag `b` resamples and fits from its own
//! streams (`bag/resample`, `bag/fit`, index `b`) of a seed drawn once from
//! the strategy's stream, so the committee is identical on any number of
//! threads.

use alfd_framework::domain::bootstrap;
use alfd_framework::rng::stream;
use alfd_nav::prelude::*;
use rand::Rng;
use rayon::prelude::*;
use std::sync::Arc;

/// The committee's cost grids.
#[derive(Debug, Clone)]
pub struct Committee {
    /// One learned cost grid per bag.
    pub costs: Vec<Arc<CostGrid>>,
}

/// Per-cell statistics of the committee.
#[derive(Debug, Clone)]
pub struct CellStats {
    /// Mean over bags.
    pub mean: Vec<f64>,
    /// Variance over bags (population variance, divisor B).
    pub var: Vec<f64>,
    /// Minimum over bags.
    pub min: Vec<f64>,
    /// Maximum over bags.
    pub max: Vec<f64>,
}

impl Committee {
    /// Trains `bags` learners on bootstrap resamples of `ctx.data`.
    pub fn train(ctx: &QueryContext<'_, Navigation>, bags: usize, rng: &mut StreamRng) -> Result<Self, PluginError> {
        if ctx.data.is_empty() {
            return Err(PluginError::precondition("committee", "bagging needs at least one demonstration"));
        }
        let seed: u64 = rng.r#gen();
        let costs = (0..bags)
            .into_par_iter()
            .map(|b| {
                let data = bootstrap::<Navigation>(ctx.data, &mut stream(seed, "bag/resample", b as u64));
                let model = ctx.learner.fit(ctx.view, &data, &mut stream(seed, "bag/fit", b as u64))?;
                Ok(model.cost)
            })
            .collect::<Result<Vec<_>, PluginError>>()?;
        Ok(Self { costs })
    }

    /// Per-cell mean, variance, min and max, of the costs or (`log`) of their
    /// logarithms. A cell where every bag has the same value gets exactly
    /// that mean and a variance of exactly 0.
    pub fn stats(&self, log: bool) -> CellStats {
        let n = self.costs.first().map_or(0, |c| c.shape().len());
        let b = self.costs.len() as f64;
        let per_cell: Vec<(f64, f64, f64, f64)> = (0..n)
            .into_par_iter()
            .map(|i| {
                let v = |c: &Arc<CostGrid>| if log { c.as_slice()[i].ln() } else { c.as_slice()[i] };
                // Shifted by the first bag's value, so that a unanimous
                // committee has exactly its value as mean and exactly 0 variance.
                let first = self.costs.first().map_or(0.0, v);
                let mean = first + self.costs.iter().map(|c| v(c) - first).sum::<f64>() / b;
                let var = self.costs.iter().map(|c| (v(c) - mean).powi(2)).sum::<f64>() / b;
                let (lo, hi) =
                    self.costs.iter().map(v).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x), h.max(x)));
                (mean, var, lo, hi)
            })
            .collect();
        CellStats {
            mean: per_cell.iter().map(|t| t.0).collect(),
            var: per_cell.iter().map(|t| t.1).collect(),
            min: per_cell.iter().map(|t| t.2).collect(),
            max: per_cell.iter().map(|t| t.3).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_nav::test_utils::{ConstantLearner, PlanningOracle, two_terrain_cost, two_terrain_scene};

    #[test]
    fn identical_bags_have_zero_variance() {
        // A constant learner gives every bag the same cost: variance is 0.
        let scene = two_terrain_scene(Shape::new(10, 10));
        let oracle = PlanningOracle::new(two_terrain_cost(&scene));
        let mut data = NavDataset::default();
        let q = PathQuery::new(Cell::new(0, 0), Cell::new(9, 9));
        data.push(q, oracle.answer(&q, &mut stream(0, "o", 0)).unwrap());
        let learner = ConstantLearner(2.0);
        let model = learner.fit(&scene.view, &data, &mut stream(0, "f", 0)).unwrap();
        let ctx =
            QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let c = Committee::train(&ctx, 4, &mut stream(1, "q", 0)).unwrap();
        let s = c.stats(false);
        assert!(s.var.iter().all(|&v| v == 0.0));
        assert!(s.mean.iter().all(|&m| m == 2.0));
    }

    #[test]
    fn empty_training_set_is_a_precondition_error() {
        let scene = two_terrain_scene(Shape::new(6, 6));
        let data = NavDataset::default();
        let learner = ConstantLearner(1.0);
        let model = learner.fit(&scene.view, &data, &mut stream(0, "f", 0)).unwrap();
        let ctx =
            QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        assert!(matches!(Committee::train(&ctx, 3, &mut stream(1, "q", 0)), Err(PluginError::Precondition { .. })));
    }
}
