//! `from-pool`: the next unused queries of a pool the design offers — in the
//! `augment` design (Silver et al. Fig. 7) the expert pool's paths not in the
//! repetition's base subset, in random order. It models "ask the expert for
//! more of the same kind of paths" as the baseline active arms are compared
//! against. With no pool (other designs) it asks nothing and the arm stops.

use alfd_nav::prelude::*;

/// Takes queries from `QueryContext::pool` in order.
#[derive(Debug, Clone, Default)]
pub struct FromPool {
    next: usize,
}

impl QueryStrategy<Navigation> for FromPool {
    fn name(&self) -> &'static str {
        "from-pool"
    }
    fn select(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        budget: usize,
        _rng: &mut StreamRng,
    ) -> Result<Vec<PathQuery>, PluginError> {
        let end = (self.next + budget).min(ctx.pool.len());
        let out = ctx.pool[self.next.min(end)..end].to_vec();
        self.next = end;
        Ok(out)
    }
}

/// Registers `from-pool`.
pub fn register(registry: &mut Registry) -> Result<(), alfd_framework::error::RegistryError> {
    registry.domain_mut::<alfd_nav::Navigation>()?.strategies.add(
        "from-pool",
        "the next unused queries of the design's pool (augment: more expert paths)",
        |_: NoParams, _| Ok(Box::new(FromPool::default())),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_nav::test_utils::{ConstantLearner, two_terrain_scene};

    #[test]
    fn takes_the_pool_in_order_then_stops() {
        let scene = two_terrain_scene(Shape::new(8, 8));
        let data = NavDataset::default();
        let learner = ConstantLearner(1.0);
        let model = learner.fit(&scene.view, &data, &mut stream(0, "f", 0)).unwrap();
        let pool: Vec<PathQuery> = (0..5).map(|i| PathQuery::new(Cell::new(0, i), Cell::new(7, 7))).collect();
        let ctx =
            QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &pool };
        let mut s = FromPool::default();
        let mut rng = stream(0, "s", 0);
        assert_eq!(s.select(&ctx, 3, &mut rng).unwrap(), pool[..3].to_vec());
        assert_eq!(s.select(&ctx, 3, &mut rng).unwrap(), pool[3..].to_vec());
        assert!(s.select(&ctx, 3, &mut rng).unwrap().is_empty());
    }
}
