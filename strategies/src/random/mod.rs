//! `random`: uniformly random waypoint pairs — the passive baseline
//! (Silver, Bagnell & Stentz, §IV: "randomly chosen" training paths).
//!
//! Start and goal are drawn uniformly over the map, rejecting pairs closer
//! than `min_separation` cells (Chebyshev distance), so that every
//! demonstration is a real route rather than a few cells. As a `stream`
//! design filter it scores each mission uniformly at random (a random share
//! of the missions under a budget).

use alfd_nav::prelude::*;
use rand::Rng;

alfd_framework::params! {
    /// Parameters of [`RandomPairs`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct RandomParams {
        /// minimum start-goal distance in cells (Chebyshev); 0 = the world's min_separation
        #[max = 100_000]
        pub min_separation: u32 = 0,
    }
}

impl Params for RandomParams {}

/// Uniform random start/goal pairs.
#[derive(Debug, Clone)]
pub struct RandomPairs {
    params: RandomParams,
}

impl RandomPairs {
    /// A random strategy.
    pub fn new(params: RandomParams) -> Self {
        Self { params }
    }
}

impl QueryStrategy<Navigation> for RandomPairs {
    fn name(&self) -> &'static str {
        "random"
    }
    fn select(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        budget: usize,
        rng: &mut StreamRng,
    ) -> Result<Vec<PathQuery>, PluginError> {
        Ok((0..budget).map(|_| ctx.view.random_query(self.params.min_separation, rng)).collect())
    }
    /// Uniform scores in [0, 1), blind to the queries: as a `stream`
    /// filter, a budget then asks a random share of the missions (the
    /// baseline a novelty or uncertainty filter has to beat).
    fn score_queries(
        &mut self,
        _ctx: &QueryContext<'_, Navigation>,
        queries: &[PathQuery],
        rng: &mut StreamRng,
    ) -> Option<Result<Vec<f64>, PluginError>> {
        Some(Ok(queries.iter().map(|_| rng.r#gen::<f64>()).collect()))
    }
    fn scores_queries(&self) -> bool {
        true
    }
}

/// Registers `random`.
pub fn register(registry: &mut Registry) -> Result<(), alfd_framework::error::RegistryError> {
    registry.domain_mut::<alfd_nav::Navigation>()?.strategies.add(
        "random",
        "uniformly random start/goal pairs (passive baseline)",
        |p: RandomParams, _| Ok(Box::new(RandomPairs::new(p))),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_nav::test_utils::{ConstantLearner, two_terrain_scene};

    fn select(min_sep: u32, seed: u64) -> Vec<PathQuery> {
        let scene = two_terrain_scene(Shape::new(20, 30));
        let data = NavDataset::default();
        let learner = ConstantLearner(1.0);
        let model = learner.fit(&scene.view, &data, &mut stream(0, "fit", 0)).unwrap();
        let ctx =
            QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        RandomPairs::new(RandomParams { min_separation: min_sep }).select(&ctx, 50, &mut stream(seed, "s", 0)).unwrap()
    }

    #[test]
    fn pairs_respect_separation_and_bounds() {
        for q in select(8, 1) {
            assert!(q.start.chebyshev(q.goal) >= 8);
            assert!(q.start.row < 20 && q.goal.col < 30);
        }
    }

    #[test]
    fn same_seed_same_queries() {
        assert_eq!(select(5, 3), select(5, 3));
        assert_ne!(select(5, 3), select(5, 4));
    }

    #[test]
    fn impossible_separation_is_capped() {
        // 20x30 grid: no pair is 100 cells apart; the cap keeps sampling finite.
        assert_eq!(select(100, 2).len(), 50);
    }
}
