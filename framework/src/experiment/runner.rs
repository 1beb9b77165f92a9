//! The runner: for every repetition, the world (built anew only when the
//! design asks for another world seed), the design's starting set, then the
//! arms in parallel waves (an arm seeded from another arm waits for it),
//! each behind the unit store, then whatever the design measures after
//! them. Where plugins come from is a [`Parts`]: the registry for a real
//! run, plain values in tests.

use super::arm::{Answered, ArmResult, SavedExample};
use super::design::Design;
use super::observe::{Moment, Observer};
use super::store::{UnitStore, arm_key};
use crate::answers::{self, AnswerRecord};
use crate::config::{ExperimentConfig, SeedSetConfig};
use crate::domain::Domain;
use crate::error::{ConfigError, DataError, Error};
use crate::evaluator::Evaluator;
use crate::learner::Learner;
use crate::metrics::{Measurement, MetricInfo};
use crate::oracle::{Asked, Oracle, Part};
use crate::query::{QueryContext, QueryStrategy};
use crate::report::table::ResultTable;
use crate::rng::{derive_seed, stream};
use crate::world::Scene;
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

/// A world with its oracle and evaluator.
pub(crate) struct BuiltWorld<D: Domain> {
    pub scene: Scene<D>,
    pub oracle: Arc<dyn Oracle<D>>,
    pub evaluator: Arc<dyn Evaluator<D>>,
    /// The answer records of the evaluator's validation set (when recording).
    pub validation: Vec<AnswerRecord>,
}

impl<D: Domain> Clone for BuiltWorld<D> {
    fn clone(&self) -> Self {
        Self {
            scene: self.scene.clone(),
            oracle: Arc::clone(&self.oracle),
            evaluator: Arc::clone(&self.evaluator),
            validation: self.validation.clone(),
        }
    }
}

/// Where the loop's plugins come from.
pub(crate) trait Parts<D: Domain>: Sync {
    /// The world, oracle and evaluator of one world seed, built in repetition `rep`.
    fn world(&self, seed: u64, rep: usize) -> Result<BuiltWorld<D>, Error>;
    /// The learner of arm `arm` (its own, or the experiment's), or the experiment's.
    fn learner(&self, arm: Option<usize>) -> Result<Box<dyn Learner<D>>, Error>;
    /// A new strategy of the table at config key `key` (`arms[0].strategy`,
    /// `seed_set.strategy`, `design.pool_strategy`, ...).
    fn strategy(&self, key: &str) -> Result<Box<dyn QueryStrategy<D>>, Error>;
    /// New stopping rules of arm `arm`, in config order. Default: none.
    fn stops(&self, _arm: usize) -> Result<Vec<Box<dyn crate::stop::StopRule<D>>>, Error> {
        Ok(Vec::new())
    }
}

/// One run of the loop.
pub(crate) struct Runner<'a, D: Domain> {
    pub cfg: &'a ExperimentConfig,
    pub design: &'a dyn Design<D>,
    pub parts: &'a dyn Parts<D>,
    pub store: &'a dyn UnitStore,
    pub observer: &'a dyn Observer<D>,
}

/// Everything of one repetition that its arms share.
pub(crate) struct Rep<'a, D: Domain> {
    pub index: usize,
    pub seed: u64,
    pub world: BuiltWorld<D>,
    /// Record every answer (for `answers.jsonl`): `output.answers`, or an external oracle.
    pub record: bool,
    pub run: &'a Runner<'a, D>,
}

/// What a run measured.
pub(crate) struct Ran {
    pub rows: Vec<Measurement>,
    /// The evaluator's metrics and result tables.
    pub metrics: Vec<MetricInfo>,
    pub tables: Vec<ResultTable>,
}

impl<D: Domain> Runner<'_, D> {
    /// Every repetition of the experiment.
    pub fn run(&self) -> Result<Ran, Error> {
        let (cfg, obs) = (self.cfg, self.observer);
        let mut out = Ran { rows: Vec::new(), metrics: Vec::new(), tables: Vec::new() };
        let mut world: Option<(u64, BuiltWorld<D>)> = None;
        for index in 0..cfg.repetitions {
            obs.observe(&Moment::Phase(index, "world"))?;
            let world_seed = self.design.world_seed(cfg, index);
            let current = match world.take() {
                Some((seed, w)) if seed == world_seed => world.insert((seed, w)),
                _ => {
                    let built = self.parts.world(world_seed, index)?;
                    if out.metrics.is_empty() {
                        out.metrics = built.evaluator.metrics();
                        out.tables = built.evaluator.result_tables();
                        // before any fitting: a misspelt `output.compare` fails now, not after hours
                        super::compared_metrics(cfg, &out.metrics)?;
                    }
                    obs.observe(&Moment::World(index, &built))?;
                    world.insert((world_seed, built))
                }
            };
            let seed = derive_seed(cfg.seed, "repetition", index as u64);
            let record = cfg.output.answers || current.1.oracle.external();
            let rep = Rep { index, seed, world: current.1.clone(), record, run: self };
            obs.observe(&Moment::Phase(index, "seed set"))?;
            let start = self.design.start(&rep)?;
            obs.observe(&Moment::Asked(&start.answers))?;
            obs.observe(&Moment::Phase(index, "arms"))?;
            let arms = self.arms(&rep, &start.shared, &start.pool)?;
            out.rows.extend(self.design.after_arms(&rep, &arms)?);
            obs.observe(&Moment::Repetition(index, &arms))?;
            out.rows.extend(arms.into_iter().flat_map(|a| a.rows));
        }
        Ok(out)
    }

    /// Every arm of `rep`, in config order; arms run in waves: an arm seeded
    /// from another arm waits for it.
    fn arms(&self, rep: &Rep<'_, D>, shared: &Answered<D>, pool: &[D::Query]) -> Result<Vec<ArmResult<D>>, Error> {
        let arms = &self.cfg.arms;
        let evaluate = self.design.evaluates_rounds();
        let mut finished: Vec<Option<ArmResult<D>>> = (0..arms.len()).map(|_| None).collect();
        while finished.iter().any(Option::is_none) {
            let waits_for = |i: usize| arms[i].seed_from.as_ref().and_then(|f| f.arm.as_ref());
            let ready: Vec<usize> = (0..arms.len())
                .filter(|&i| finished[i].is_none())
                .filter(|&i| {
                    waits_for(i)
                        .is_none_or(|o| arms.iter().position(|a| &a.name == o).is_some_and(|j| finished[j].is_some()))
                })
                .collect();
            if ready.is_empty() {
                return Err(ConfigError::Usage("arms[].seed_from forms a cycle".into()).into());
            }
            // `wait`: for a unit another process computes (a sharded run);
            // else such a unit is left for the second pass
            let unit = |i: usize, wait: bool| -> Result<Option<ArmResult<D>>, Error> {
                let mut computed = false;
                let key = arm_key(rep.index, &arms[i].name);
                let compute = || {
                    computed = true;
                    self.design.run_arm(rep, i, self.arm_start(rep, i, shared, &finished)?, pool)
                };
                let result = self.store.fetch(&key, wait, compute)?;
                if result.is_some() && !computed && evaluate {
                    self.observer.observe(&Moment::Steps(self.design.arm_steps(&arms[i])))?;
                }
                Ok(result)
            };
            let first: Vec<Result<Option<ArmResult<D>>, Error>> = ready.par_iter().map(|&i| unit(i, false)).collect();
            let mut busy = Vec::new();
            let mut done = Vec::new();
            for (&i, r) in ready.iter().zip(first) {
                match r? {
                    Some(result) => done.push((i, result)),
                    None => busy.push(i),
                }
            }
            if !busy.is_empty() {
                // another process computes the busy arms: meanwhile, the design's work on the finished ones
                let known: Vec<Option<&ArmResult<D>>> = (0..arms.len())
                    .map(|i| finished[i].as_ref().or_else(|| done.iter().find(|(j, _)| *j == i).map(|(_, r)| r)))
                    .collect();
                self.design.while_arms_run(rep, &known)?;
            }
            let later: Vec<Result<Option<ArmResult<D>>, Error>> = busy.par_iter().map(|&i| unit(i, true)).collect();
            for (&i, r) in busy.iter().zip(later) {
                done.extend(r?.map(|result| (i, result)));
            }
            for (i, result) in done {
                finished[i] = Some(result);
            }
        }
        Ok(finished.into_iter().flatten().collect())
    }

    /// The training set arm `index` starts from: another arm's, a saved
    /// file, its own seed set, or the shared one; with the answer records of
    /// its own seed set.
    fn arm_start(
        &self,
        rep: &Rep<'_, D>,
        index: usize,
        shared: &Answered<D>,
        finished: &[Option<ArmResult<D>>],
    ) -> Result<(Answered<D>, Vec<AnswerRecord>), Error> {
        let arm = &self.cfg.arms[index];
        let take = |set: &Answered<D>, count: usize| {
            let n = if count == 0 { set.queries() } else { count.min(set.queries()) };
            (set.pick(0..n), Vec::new())
        };
        if let Some(from) = &arm.seed_from {
            if let Some(other) = &from.arm {
                let j = self.cfg.arms.iter().position(|a| &a.name == other);
                let done = j.and_then(|j| finished[j].as_ref()).ok_or_else(|| {
                    Error::Config(ConfigError::Usage(format!("arms[{index}].seed_from.arm: {other} has not run")))
                })?;
                return Ok(take(&done.training, from.count));
            }
            if let Some(file) = &from.file {
                let path = PathBuf::from(file.replace("{rep}", &rep.index.to_string()));
                let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
                let saved: Vec<SavedExample<D::Query, D::Answer>> = serde_json::from_str(&text).map_err(|e| {
                    Error::Data(DataError::BadValue {
                        file: path.clone(),
                        row: e.line(),
                        column: e.column().to_string(),
                        message: format!("not a saved training set: {e}"),
                    })
                })?;
                return Ok(take(&Answered::from_saved(saved), from.count));
            }
        }
        match &arm.seed_set {
            Some(s) => {
                let key = format!("arms[{index}].seed_set.strategy");
                let at = Asked {
                    repetition: rep.index,
                    part: Part::SeedSet,
                    arm: Some(arm.name.clone()),
                    round: 0,
                    index: 0,
                };
                rep.answer_seed_set(s, &key, rep.seed, &format!("arm/{}/seed-set", arm.name), at)
            }
            None => Ok((shared.clone(), Vec::new())),
        }
    }
}

impl<D: Domain> Rep<'_, D> {
    /// Asks `s.size` queries chosen by `s.strategy` (config key `key`) under
    /// the learner's prior model, drawing from streams of `seed` named
    /// `stream_name/...`, at `at` (the first query's index; the others
    /// follow); with their answer records.
    pub fn answer_seed_set(
        &self,
        s: &SeedSetConfig,
        key: &str,
        seed: u64,
        stream_name: &str,
        mut at: Asked,
    ) -> Result<(Answered<D>, Vec<AnswerRecord>), Error> {
        let mut out = Answered::empty();
        let mut records = Vec::new();
        if s.size == 0 {
            return Ok((out, records));
        }
        let learner = self.run.parts.learner(None)?;
        let mut strategy = self.run.parts.strategy(key)?;
        let view = &*self.world.scene.view;
        let model = learner.fit(view, &out.data, &mut stream(seed, &format!("{stream_name}/fit"), 0))?;
        let ctx = QueryContext { view, data: &out.data, model: &model, learner: learner.as_ref(), round: 0, pool: &[] };
        let queries = strategy.select(&ctx, s.size, &mut stream(seed, &format!("{stream_name}/select"), 0))?;
        let mut rng = stream(seed, &format!("{stream_name}/oracle"), 0);
        for q in queries {
            let given = answers::ask(self.world.oracle.as_ref(), &at, &q, &mut rng, self.record, &mut records)?;
            at.index += 1;
            out.push(q, given.answer, given.teacher_seconds);
        }
        Ok((out, records))
    }
}
