//! `qbb` — query by bagging (Silver, Bagnell & Stentz, ICRA 2012, §IV
//! and Fig. 5; after Abe & Mamitsuka 1998): train `bags` learners on
//! bootstrap resamples of the demonstrations; the uncertainty of a cell is
//! the variance of the committee's costs there (cost units, or log-cost with
//! `log_cost = true`); candidate pairs are chosen exactly as `novelty` does,
//! on uncertainty aggregated along their plans.
//!
//! It needs demonstrations to resample: an arm using it must start from a
//! non-empty seed set (checked when the config is validated).

mod params;

pub use params::QbbParams;

use crate::candidates::{self, Scored};
use crate::committee::Committee;
use crate::maps;
use crate::pool::{self, Pool, PoolScore};
use alfd_framework::figure::{ColorMap, Figure};
use alfd_nav::prelude::*;

/// The query-by-bagging scorer ([`PoolScore`]); [`QueryByBagging::strategy`] is the strategy: it over its
/// candidate pool.
pub struct QueryByBagging {
    params: QbbParams,
    /// This round's committee variance per cell (from `prepare` to `chosen`).
    variance: Option<Vec<f64>>,
    /// This round's candidates' plans under the current cost (from `score` to `chosen`).
    plans: Vec<Option<Plan>>,
    last: Option<LastRound>,
}

/// What the last selection saw, for figures.
struct LastRound {
    shape: Shape,
    variance: Vec<f64>,
    chosen_paths: Vec<Vec<Cell>>,
    training: NavDataset,
    imagery: Figure,
}

impl QueryByBagging {
    /// A query-by-bagging scorer.
    pub fn new(params: QbbParams) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self { params, variance: None, plans: Vec::new(), last: None })
    }

    /// The query-by-bagging strategy: the scorer over its candidate pool.
    pub fn strategy(params: QbbParams) -> Result<Pool<Self>, ParamError> {
        Pool::new(params.pool.clone(), Self::new(params)?)
    }

    /// The committee's per-cell variance (the uncertainty map).
    pub fn uncertainty(
        &self,
        ctx: &QueryContext<'_, Navigation>,
        rng: &mut StreamRng,
    ) -> Result<Vec<f64>, PluginError> {
        Ok(Committee::train(ctx, self.params.bags, rng)?.stats(self.params.log_cost).var)
    }
}

impl PoolScore for QueryByBagging {
    fn name(&self) -> &'static str {
        "qbb"
    }

    fn prepare(&mut self, ctx: &QueryContext<'_, Navigation>, rng: &mut StreamRng) -> Result<(), PluginError> {
        self.variance = Some(self.uncertainty(ctx, rng)?);
        Ok(())
    }

    fn score(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        pool: &[PathQuery],
        _rng: &mut StreamRng,
    ) -> Result<Vec<f64>, PluginError> {
        let var = self.variance.as_ref().ok_or_else(|| PluginError::failed("qbb", "scored before prepare"))?;
        let Scored { scores, plans } = candidates::score(ctx.view, ctx.model, pool, var, &self.params.along);
        self.plans = plans;
        Ok(scores)
    }

    fn chosen(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        _pool: &[PathQuery],
        chosen: &[usize],
        _rng: &mut StreamRng,
    ) {
        let Some(variance) = self.variance.take() else { return };
        let paths = pool::chosen_paths(&std::mem::take(&mut self.plans), chosen);
        let imagery = maps::paths_over_imagery(
            "qbb_queries",
            "Queries chosen by query by bagging over the imagery",
            ctx.view,
            ctx.data,
            paths.clone(),
        );
        let training = ctx.data.clone();
        self.last = Some(LastRound { shape: ctx.view.shape(), variance, chosen_paths: paths, training, imagery });
    }

    fn figures(&self) -> Vec<Figure> {
        let Some(l) = &self.last else { return Vec::new() };
        let label = if self.params.log_cost { "var(log cost)" } else { "var(cost)" };
        let map = maps::scalar(
            "uncertainty_map",
            "Committee variance of the cost (uncertainty)",
            l.shape,
            l.variance.clone(),
            ColorMap::Inferno,
            false,
            label,
        );
        vec![maps::training_and_chosen(map, &l.training, &l.chosen_paths), l.imagery.clone()]
    }

    fn min_training_set(&self) -> usize {
        1
    }
}

/// Registers `qbb`.
pub fn register(registry: &mut Registry) -> Result<(), alfd_framework::error::RegistryError> {
    registry.domain_mut::<alfd_nav::Navigation>()?.strategies.add(
        "qbb",
        "query by bagging: pairs whose paths cross cells where bootstrap-trained costmaps disagree",
        |p: QbbParams, ctx| Ok(Box::new(QueryByBagging::strategy(p).map_err(|e| ConfigError::from_param(ctx.key, e))?)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_learners::learch::{LearchCostmap, LearchParams};
    use alfd_nav::test_utils::SimpleDijkstra;
    use std::sync::Arc;

    /// A 24 × 24 map of open ground with a block of rough terrain (rows and
    /// columns 8–15); features: one-hot terrain plus a constant band. True
    /// cost: 1 on open ground, 10 on the block.
    fn block_world() -> (Scene<Navigation>, CostGrid) {
        let shape = Shape::new(24, 24);
        let rough = |c: Cell| (8..16).contains(&c.row) && (8..16).contains(&c.col);
        let mut data = Vec::with_capacity(shape.len() * 3);
        for i in 0..shape.len() {
            let r = rough(shape.cell(i));
            data.extend([f32::from(u8::from(!r)), f32::from(u8::from(r)), 1.0]);
        }
        let names = ["open", "rough", "one"].map(String::from).to_vec();
        let features = Arc::new(FeatureRaster::new(shape, names, data).unwrap());
        let view = NavView { features, planner: Arc::new(SimpleDijkstra), cell_size_m: 1.0, min_separation: 2 };
        let cost =
            CostGrid::new(shape, (0..shape.len()).map(|i| if rough(shape.cell(i)) { 10.0 } else { 1.0 }).collect())
                .unwrap();
        (Scene { view: Arc::new(view), truth: Arc::new(NavTruth::default()) }, cost)
    }

    fn demos(cost: &CostGrid, queries: &[PathQuery]) -> NavDataset {
        let mut data = NavDataset::default();
        for q in queries {
            let p = SimpleDijkstra.plan(cost, q.start, q.goal).unwrap();
            data.push(*q, Demonstration { query: *q, path: p.path });
        }
        data
    }

    fn variance(scene: &Scene<Navigation>, data: &NavDataset, bags: usize) -> Vec<f64> {
        let learner = LearchCostmap::new(LearchParams { iterations: 10, ..Default::default() }).unwrap();
        let model = learner.fit(&scene.view, data, &mut stream(0, "f", 0)).unwrap();
        let ctx = QueryContext { view: &*scene.view, data, model: &model, learner: &learner, round: 1, pool: &[] };
        let s = QueryByBagging::new(QbbParams { bags, ..Default::default() }).unwrap();
        s.uncertainty(&ctx, &mut stream(1, "qbb", 0)).unwrap()
    }

    #[test]
    fn variance_is_zero_when_every_bag_gets_the_same_data() {
        // One demonstration, or the same one three times: every bootstrap
        // resample is the same training set, so the LEARCH bags are equal.
        let (scene, cost) = block_world();
        let q = PathQuery::new(Cell::new(12, 0), Cell::new(12, 23));
        for data in [demos(&cost, &[q]), demos(&cost, &[q, q, q])] {
            let var = variance(&scene, &data, 5);
            assert!(var.iter().all(|&v| v == 0.0), "max variance {}", var.iter().fold(0.0f64, |a, &b| a.max(b)));
        }
    }

    #[test]
    fn variance_is_higher_where_bags_disagree() {
        // Three demonstrations on open ground far from the block, and one
        // that detours around it (the only evidence that the block is
        // costly). About a third of the bags lack the detour and keep the
        // block cheap; the others raise it: the committee disagrees on the
        // block and agrees on the open ground.
        let (scene, cost) = block_world();
        let row = |r| PathQuery::new(Cell::new(r, 0), Cell::new(r, 23));
        let data = demos(&cost, &[row(0), row(2), row(22), row(12)]);
        assert!(data.demos[3].path.iter().all(|c| !(8..16).contains(&c.row) || !(8..16).contains(&c.col)));
        let var = variance(&scene, &data, 10);
        let shape = scene.view.shape();
        let mean_where = |rough: bool| {
            let v: Vec<f64> = (0..shape.len())
                .filter(|&i| scene.view.features.at(i)[1] == f32::from(u8::from(rough)))
                .map(|i| var[i])
                .collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        let (open, rough) = (mean_where(false), mean_where(true));
        assert!(rough > 10.0 * open, "variance on the block {rough} vs on open ground {open}");
    }
}
