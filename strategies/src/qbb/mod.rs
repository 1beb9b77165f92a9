//! `qbb` — query by bagging (Silver, Bagnell & Stentz, ICRA 2012, §III-B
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
use alfd_framework::figure::{ColorMap, Figure};
use alfd_framework::prelude::*;

/// The query-by-bagging strategy.
pub struct QueryByBagging {
    params: QbbParams,
    last: Option<LastRound>,
}

/// What the last selection saw, for figures.
struct LastRound {
    shape: Shape,
    variance: Vec<f64>,
    chosen_paths: Vec<Vec<Cell>>,
    imagery: Figure,
}

impl QueryByBagging {
    /// A query-by-bagging strategy.
    pub fn new(params: QbbParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self { params, last: None })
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

impl QueryStrategy<Navigation> for QueryByBagging {
    fn name(&self) -> &'static str {
        "qbb"
    }

    fn select(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        budget: usize,
        rng: &mut StreamRng,
    ) -> Result<Vec<PathQuery>, PluginError> {
        let var = self.uncertainty(ctx, rng)?;
        let spec = self.params.candidate_spec();
        let pool = candidates::draw(ctx.view, &spec, rng);
        let Scored { queries, scores, plans } = candidates::score(ctx.view, ctx.model, pool, &var, &spec);
        let chosen = alfd_framework::query::choose(self.params.selection, &scores, budget, rng);
        let paths: Vec<Vec<Cell>> = chosen.iter().filter_map(|&i| plans[i].as_ref().map(|p| p.path.clone())).collect();
        let imagery = maps::paths_over_imagery(
            "qbb_queries",
            "Queries chosen by query by bagging (predicted paths)",
            ctx.view,
            paths.clone(),
            "predicted path",
        );
        self.last = Some(LastRound { shape: ctx.view.shape(), variance: var, chosen_paths: paths, imagery });
        Ok(chosen.into_iter().map(|i| queries[i]).collect())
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
        vec![maps::with_paths(map, &l.chosen_paths, [80, 200, 255]), l.imagery.clone()]
    }

    fn min_training_set(&self) -> usize {
        1
    }
}

/// Registers `qbb`.
pub fn register(registry: &mut Registry) -> Result<(), alfd_framework::error::RegistryError> {
    registry.navigation.strategies.add(
        "qbb",
        "query by bagging: pairs whose paths cross cells where bootstrap-trained costmaps disagree",
        |p: QbbParams, ctx| Ok(Box::new(QueryByBagging::new(p).map_err(|e| ConfigError::from_param(ctx.key, e))?)),
    )
}
