//! The experimental designs (`sequential`, `subsets`, `augment`, `stream`), one file each behind [`Design`]: what a
//! repetition starts from, whether rounds are measured, what is measured
//! after the arms, and how an interim report reads the units. A new design
//! is one new file, a [`DesignConfig`] variant and one line of [`design_of`].

mod augment;
mod sequential;
mod stream;
mod subsets;

pub(crate) use subsets::unit_keys as subset_unit_keys;

use super::arm::{Answered, ArmResult, run_arm};
use super::runner::Rep;
use super::store::UnitStore;
use crate::answers::AnswerRecord;
use crate::config::{ArmConfig, DesignConfig, ExperimentConfig};
use crate::domain::Domain;
use crate::error::Error;
use crate::metrics::Measurement;
use crate::oracle::{Asked, Part};
use crate::rng::derive_seed;

/// One experimental design.
pub(crate) trait Design<D: Domain>: Sync {
    /// The design's `kind` (in the manifest and the report).
    fn name(&self) -> &'static str;
    /// Progress steps of one repetition.
    fn steps(&self, cfg: &ExperimentConfig) -> u64 {
        cfg.arms.iter().map(|a| self.arm_steps(a)).sum()
    }
    /// Progress steps of one arm of one repetition (when the design measures rounds).
    fn arm_steps(&self, arm: &ArmConfig) -> u64 {
        arm.rounds as u64 + 1
    }
    /// Repetitions as the report counts them.
    fn reported_repetitions(&self, cfg: &ExperimentConfig) -> usize {
        cfg.repetitions
    }
    /// The seed of repetition `rep`'s world; repetitions with equal seeds share one world.
    fn world_seed(&self, cfg: &ExperimentConfig, rep: usize) -> u64 {
        derive_seed(cfg.seed, "repetition", rep as u64)
    }
    /// Whether every round of an arm is measured.
    fn evaluates_rounds(&self) -> bool {
        true
    }
    /// What the arms of `rep` start from. Default: the shared seed set.
    fn start(&self, rep: &Rep<'_, D>) -> Result<Start<D>, Error> {
        let at = Asked { repetition: rep.index, part: Part::SeedSet, arm: None, round: 0, index: 0 };
        let seed_set = &rep.run.cfg.seed_set;
        let (shared, answers) = rep.answer_seed_set(seed_set, "seed_set.strategy", rep.seed, "seed-set", at)?;
        Ok(Start { shared, pool: Vec::new(), answers })
    }
    /// Runs arm `index` of `rep` from `start` (its training set and the
    /// answer records of its own seed set). Default: the round loop
    /// ([`run_arm`]), offering the strategy `pool`.
    fn run_arm(
        &self,
        rep: &Rep<'_, D>,
        index: usize,
        start: (Answered<D>, Vec<AnswerRecord>),
        pool: &[D::Query],
    ) -> Result<ArmResult<D>, Error> {
        run_arm(rep, index, start, pool, self.evaluates_rounds())
    }
    /// Rows measured once every arm of `rep` has finished.
    fn after_arms(&self, _rep: &Rep<'_, D>, _arms: &[ArmResult<D>]) -> Result<Vec<Measurement>, Error> {
        Ok(Vec::new())
    }
    /// Work of [`Design::after_arms`] that needs only the arms finished so
    /// far (`finished[i]`: arm `i`, if done), done by a process that would
    /// otherwise wait for an arm another process computes (a sharded run):
    /// free units only, each saved in the unit store, where `after_arms`
    /// later finds them, so the output is the same. The subsets design fits
    /// the finished arms' subsets. Default: nothing.
    fn while_arms_run(&self, _rep: &Rep<'_, D>, _finished: &[Option<&ArmResult<D>>]) -> Result<(), Error> {
        Ok(())
    }
    /// An interim report's rows of repetition `rep` from its finished `arms`
    /// (`None`: not finished) and the other units in `store`.
    fn interim(
        &self,
        _cfg: &ExperimentConfig,
        _rep: usize,
        _store: &dyn UnitStore,
        arms: Vec<Option<ArmResult<D>>>,
        _tally: &mut Tally,
    ) -> Vec<Measurement> {
        arms.into_iter().flatten().flat_map(|a| a.rows).collect()
    }
}

/// What the arms of a repetition start from.
pub(crate) struct Start<D: Domain> {
    /// The training set of every arm that does not name its own.
    pub shared: Answered<D>,
    /// The queries offered to the strategies.
    pub pool: Vec<D::Query>,
    /// The answer records of what was asked for it (when recording).
    pub answers: Vec<AnswerRecord>,
}

/// What an interim report has found so far.
#[derive(Debug, Default)]
pub(crate) struct Tally {
    /// Finished units.
    pub finished: usize,
    /// Every unit of the run; `None` while it is not known yet.
    pub total: Option<usize>,
    /// What is missing, one note per repetition.
    pub notes: Vec<String>,
}

/// The design of `config`.
pub(crate) fn design_of<D: Domain>(config: &DesignConfig) -> Box<dyn Design<D>> {
    match config {
        DesignConfig::Sequential {} => Box::new(sequential::Sequential),
        DesignConfig::Subsets(d) => Box::new(subsets::Subsets(d.clone())),
        DesignConfig::Augment(d) => Box::new(augment::Augment::new(d.clone())),
        DesignConfig::Stream(d) => Box::new(stream::Stream(d.clone())),
    }
}
