//! The `subsets` design (Silver et al. Figs. 1b, 6b/c): each arm's final
//! training set (from its rounds, a saved file or another arm) is fitted
//! and measured on `subsets` random subsets of each size. Draw `r` of size
//! `n` picks the same example positions for every arm whose set has the
//! same size (a paired design); each draw is one checkpoint unit.

use super::{Design, Tally};
use crate::config::{ExperimentConfig, SubsetsDesign};
use crate::domain::Domain;
use crate::error::Error;
use crate::experiment::arm::{Answered, ArmResult, push_rows};
use crate::experiment::observe::{Moment, Subset};
use crate::experiment::runner::Rep;
use crate::experiment::schedule::{execution_order, run_in_order};
use crate::experiment::store::{Rows, UnitStore, subset_key};
use crate::metrics::Measurement;
use crate::rng::stream;
use rand::seq::SliceRandom;
use std::collections::BTreeSet;
use std::sync::Mutex;

pub(crate) struct Subsets(pub SubsetsDesign);

impl Subsets {
    /// Subset draws of size `n` from a training set of `len` examples. Every
    /// subset of the full size is the full set: it is trained once (repeating it
    /// would fake replication in the paired tests); larger sizes have none.
    fn draws(&self, n: usize, len: usize) -> usize {
        match n.cmp(&len) {
            std::cmp::Ordering::Less => self.0.subsets,
            std::cmp::Ordering::Equal => 1,
            std::cmp::Ordering::Greater => 0,
        }
    }

    /// Draw `r` of size `n` (the `k`-th size) of arm `a`'s final set, fitted and measured.
    fn fit<D: Domain>(
        &self,
        rep: &Rep<'_, D>,
        a: usize,
        training: &Answered<D>,
        (k, n, r): (usize, usize, usize),
    ) -> Result<Vec<Measurement>, Error> {
        let arm = &rep.run.cfg.arms[a];
        let mut idx: Vec<usize> = (0..training.queries()).collect();
        idx.shuffle(&mut stream(rep.seed, &format!("subsets/n{n}"), r as u64));
        idx.truncate(n);
        idx.sort_unstable();
        let subset = training.pick(idx);
        let learner = rep.run.parts.learner(Some(a))?;
        let model = learner.fit(
            &rep.world.scene.view,
            &subset.data,
            &mut stream(rep.seed, &format!("subsets/n{n}/fit"), r as u64),
        )?;
        let values = rep.world.evaluator.evaluate(&model, &subset.data)?;
        let at = Subset { rep: rep.index, arm, full: n == training.queries(), data: &subset.data, world: &rep.world };
        rep.run.observer.observe(&Moment::Subset(&at, &model))?;
        let mut out = Vec::new();
        push_rows(&mut out, (&arm.name, rep.index * self.0.subsets + r, k, n), &values, &subset.effort, n);
        Ok(out)
    }
}

impl<D: Domain> Design<D> for Subsets {
    fn name(&self) -> &'static str {
        "subsets"
    }
    fn steps(&self, cfg: &ExperimentConfig) -> u64 {
        cfg.arms.len() as u64 * self.0.sizes.len() as u64
    }
    fn reported_repetitions(&self, cfg: &ExperimentConfig) -> usize {
        cfg.repetitions * self.0.subsets
    }
    fn evaluates_rounds(&self) -> bool {
        false
    }
    fn after_arms(&self, rep: &Rep<'_, D>, arms: &[ArmResult<D>]) -> Result<Vec<Measurement>, Error> {
        rep.run.observer.observe(&Moment::Phase(rep.index, "subsets"))?;
        let mut jobs = Vec::new();
        for (a, result) in arms.iter().enumerate() {
            for (k, &n) in self.0.sizes.iter().enumerate() {
                jobs.extend((0..self.draws(n, result.training.queries())).map(|r| (a, k, n, r)));
            }
        }
        let done = Mutex::new(BTreeSet::new());
        // `wait`: for a unit another process computes (a sharded run); else
        // such a unit is left for the second pass, after every free one
        let job = |j: usize, wait: bool| -> Result<Option<Vec<Measurement>>, Error> {
            let (a, k, n, r) = jobs[j];
            let training = &arms[a].training;
            let key = subset_key(rep.index, &rep.run.cfg.arms[a].name, n, r);
            let compute = || -> Result<Rows, Error> { Ok(Rows(self.fit(rep, a, training, (k, n, r))?)) };
            let store = rep.run.store;
            let out = if wait {
                store.get_or_compute(&key, compute)?
            } else {
                let Some(out) = store.try_get_or_compute(&key, &mut Some(compute))? else { return Ok(None) };
                out
            };
            let mut d = done.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            d.insert((a, k, r));
            if (0..self.draws(n, training.queries())).all(|rr| d.contains(&(a, k, rr))) {
                rep.run.observer.observe(&Moment::Steps(1))?;
            }
            Ok(Some(out.0))
        };
        let order = execution_order(&jobs);
        let mut rows = run_in_order(&order, |j| job(j, false))?;
        let busy: Vec<usize> = order.into_iter().filter(|&j| rows[j].is_none()).collect();
        let order: Vec<usize> = (0..busy.len()).collect();
        for (x, later) in run_in_order(&order, |x| job(busy[x], true))?.into_iter().enumerate() {
            rows[busy[x]] = later;
        }
        Ok(rows.into_iter().flatten().flatten().collect())
    }
    /// Every size whose draws are finished for every arm of the repetition
    /// (so that the paired tests compare the same draws).
    fn interim(
        &self,
        cfg: &ExperimentConfig,
        rep: usize,
        store: &dyn UnitStore,
        arms: Vec<Option<ArmResult<D>>>,
        tally: &mut Tally,
    ) -> Vec<Measurement> {
        let sizes = &self.0.sizes;
        // per arm and size: the finished draws' rows, or None if any is missing
        let mut groups: Vec<Vec<Option<Vec<Measurement>>>> = Vec::new();
        for (arm, saved) in cfg.arms.iter().zip(&arms) {
            let Some(saved) = saved else {
                // its size sets its draws: the run's units are not known yet
                tally.total = None;
                groups.push(vec![None; sizes.len()]);
                continue;
            };
            let mut per_size = Vec::new();
            for &n in sizes {
                let draws = self.draws(n, saved.training.queries());
                tally.total = tally.total.map(|t| t + draws);
                let got: Vec<Rows> = (0..draws).filter_map(|r| store.get(&subset_key(rep, &arm.name, n, r))).collect();
                tally.finished += got.len();
                per_size.push((got.len() == draws).then(|| got.into_iter().flat_map(|r| r.0).collect()));
            }
            groups.push(per_size);
        }
        let complete: Vec<usize> = (0..sizes.len()).filter(|&k| groups.iter().all(|g| g[k].is_some())).collect();
        let mut rows = Vec::new();
        for g in &mut groups {
            for &k in &complete {
                rows.extend(g[k].take().unwrap_or_default());
            }
        }
        let done: Vec<String> = complete.iter().map(|&k| sizes[k].to_string()).collect();
        tally.notes.push(format!(
            "repetition {rep}: sizes finished for every arm: {}",
            if done.is_empty() { "none yet".to_string() } else { done.join(", ") }
        ));
        rows
    }
}
