//! The `augment` design (Silver et al. Fig. 7): one world (and validation
//! set) for every repetition, a pool of `pool_size` expert queries chosen
//! once under the learner's prior; repetition `r` starts from its own random
//! base subset of `base_size` pool examples, and the rest of the pool (in
//! random order) is offered to the strategies.

use super::{Design, Start};
use crate::config::{AugmentDesign, ExperimentConfig, SeedSetConfig};
use crate::domain::Domain;
use crate::error::Error;
use crate::experiment::arm::Answered;
use crate::experiment::runner::Rep;
use crate::oracle::{Asked, Part};
use crate::rng::{derive_seed, stream};
use rand::seq::SliceRandom;
use std::sync::Mutex;

/// The design and its pool, answered at the first repetition.
pub(crate) struct Augment<D: Domain> {
    design: AugmentDesign,
    pool: Mutex<Option<Answered<D>>>,
}

impl<D: Domain> Augment<D> {
    pub fn new(design: AugmentDesign) -> Self {
        Self { design, pool: Mutex::new(None) }
    }
}

impl<D: Domain> Design<D> for Augment<D> {
    fn name(&self) -> &'static str {
        "augment"
    }
    fn world_seed(&self, cfg: &ExperimentConfig, _rep: usize) -> u64 {
        derive_seed(cfg.seed, "world", 0)
    }
    fn start(&self, rep: &Rep<'_, D>) -> Result<Start<D>, Error> {
        let d = &self.design;
        let mut pool = self.pool.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let mut answers = Vec::new();
        let all = match &mut *pool {
            Some(all) => all,
            None => {
                let spec = SeedSetConfig { size: d.pool_size, strategy: d.pool_strategy.clone() };
                let world_seed = self.world_seed(rep.run.cfg, rep.index);
                let at = Asked { repetition: rep.index, part: Part::Pool, arm: None, round: 0, index: 0 };
                let (all, records) =
                    rep.answer_seed_set(&spec, "design.pool_strategy", world_seed, "augment/pool", at)?;
                answers = records;
                pool.insert(all)
            }
        };
        let mut order: Vec<usize> = (0..all.queries()).collect();
        order.shuffle(&mut stream(rep.seed, "augment/base", 0));
        let (base, rest) = order.split_at(d.base_size.min(all.queries()));
        let pool = rest.iter().map(|&i| all.pairs[i].0.clone()).collect();
        Ok(Start { shared: all.pick(base.iter().copied()), pool, answers })
    }
}
