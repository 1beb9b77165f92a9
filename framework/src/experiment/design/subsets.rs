//! The `subsets` design (Silver et al. Figs. 1b, 6b/c): each arm's final
//! training set (from its rounds, a saved file or another arm) is fitted
//! and measured on `subsets` random subsets of each size. Draw `r` of size
//! `n` picks the same example positions for every arm whose set has the
//! same size (a paired design); each draw is one checkpoint unit. With
//! `draws = "nested"` draw `r` is one permutation whose prefixes are the
//! sizes' subsets; with `warm_start` as well, each draw's sizes are fitted in
//! turn, each from the model of the one before, as one unit (the chain).

use super::{Design, Tally};
use crate::config::{ExperimentConfig, SubsetDraws, SubsetsDesign};
use crate::domain::Domain;
use crate::error::Error;
use crate::experiment::arm::{Answered, ArmResult, effort_of, push_rows};
use crate::experiment::observe::{Moment, Subset};
use crate::experiment::runner::Rep;
use crate::experiment::schedule::{execution_order, free_then_busy};
use crate::experiment::store::{Rows, UnitStore, subset_key};
use crate::metrics::Measurement;
use crate::rng::stream;
use rand::seq::SliceRandom;
use std::collections::BTreeSet;
use std::sync::Mutex;

pub(crate) struct Subsets(pub SubsetsDesign);

/// The checkpoint units of one arm's subset fits, given its set's size
/// `len`: one per draw of each size, or with `warm_start` one per draw (its
/// sizes fitted in turn). `alfd status` counts these.
pub(crate) fn unit_keys(d: &SubsetsDesign, rep: usize, arm: &str, len: usize) -> Vec<String> {
    let s = Subsets(d.clone());
    if d.warm_start {
        (0..s.chains(len)).map(|r| chain_key(rep, arm, r)).collect()
    } else {
        d.sizes.iter().flat_map(|&n| (0..s.draws(n, len)).map(move |r| subset_key(rep, arm, n, r))).collect()
    }
}

/// Key of the warm-started chain of draw `r` (every size of the draw).
fn chain_key(rep: usize, arm: &str, r: usize) -> String {
    format!("rep{rep}/subsets/{arm}/chain-r{r}")
}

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

    /// The warm-started chains of a set of `len` examples: one per draw of
    /// the size with the most draws.
    fn chains(&self, len: usize) -> usize {
        self.0.sizes.iter().map(|&n| self.draws(n, len)).max().unwrap_or(0)
    }

    /// Example positions (sorted) of draw `r` of size `n` from a set of `len`.
    fn pick(&self, seed: u64, len: usize, n: usize, r: usize) -> Vec<usize> {
        let mut idx: Vec<usize> = (0..len).collect();
        let name = match self.0.draws {
            SubsetDraws::Independent => format!("subsets/n{n}"),
            SubsetDraws::Nested => "subsets/nested".to_string(),
        };
        idx.shuffle(&mut stream(seed, &name, r as u64));
        idx.truncate(n);
        idx.sort_unstable();
        idx
    }

    /// Draw `r` of size `n` (the `k`-th size) of arm `a`'s final set, fitted
    /// (from `warm`, the same draw's model of the size before, if given) and
    /// measured.
    fn fit<D: Domain>(
        &self,
        rep: &Rep<'_, D>,
        a: usize,
        training: &Answered<D>,
        (k, n, r): (usize, usize, usize),
        warm: Option<&D::Model>,
    ) -> Result<(Vec<Measurement>, D::Model), Error> {
        let arm = &rep.run.cfg.arms[a];
        let subset = training.pick(self.pick(rep.seed, training.queries(), n, r));
        let learner = rep.run.parts.learner(Some(a))?;
        let mut rng = stream(rep.seed, &format!("subsets/n{n}/fit"), r as u64);
        let model = match warm {
            Some(start) => learner.fit_from(&rep.world.scene.view, &subset.data, start, &mut rng)?,
            None => learner.fit(&rep.world.scene.view, &subset.data, &mut rng)?,
        };
        let values = rep.world.evaluator.evaluate(&model, &subset.data)?;
        let at = Subset { rep: rep.index, arm, full: n == training.queries(), data: &subset.data, world: &rep.world };
        rep.run.observer.observe(&Moment::Subset(&at, &model))?;
        let mut out = Vec::new();
        let effort = effort_of(&rep.run.cfg.output, rep.world.scene.view.as_ref(), &subset);
        push_rows(&mut out, (&arm.name, rep.index * self.0.subsets + r, k, n), &values, &effort, n);
        Ok((out, model))
    }

    /// The warm-started chain of draw `r` of arm `a`: every size with a draw
    /// `r`, smallest first, each started from the one before (the first
    /// from the learner's prior).
    fn chain<D: Domain>(
        &self,
        rep: &Rep<'_, D>,
        a: usize,
        training: &Answered<D>,
        r: usize,
    ) -> Result<Vec<Measurement>, Error> {
        let mut rows = Vec::new();
        let mut model: Option<D::Model> = None;
        for (k, &n) in self.0.sizes.iter().enumerate() {
            if r >= self.draws(n, training.queries()) {
                continue;
            }
            let (out, m) = self.fit(rep, a, training, (k, n, r), model.as_ref())?;
            rows.extend(out);
            model = Some(m);
        }
        Ok(rows)
    }

    /// The subset fits of the arms in `arms` (`None`: not finished, left
    /// out), one unit per draw of each size. `all`: every unit, waiting for
    /// those other processes compute, with progress steps, the rows in
    /// order (arm, size, draw); else only the units no one has claimed, in
    /// the execution order, saved in the store and not returned (the work a
    /// sharded worker does while it waits for an arm).
    fn subset_fits<D: Domain>(
        &self,
        rep: &Rep<'_, D>,
        arms: &[Option<&ArmResult<D>>],
        all: bool,
    ) -> Result<Vec<Measurement>, Error> {
        let mut jobs = Vec::new();
        for (a, result) in arms.iter().enumerate() {
            let Some(result) = result else { continue };
            for (k, &n) in self.0.sizes.iter().enumerate() {
                jobs.extend((0..self.draws(n, result.training.queries())).map(|r| (a, k, n, r)));
            }
        }
        let done = Mutex::new(BTreeSet::new());
        // `wait`: for a unit another process computes (a sharded run); else
        // such a unit is left for the second pass, after every free one
        let job = |j: usize, wait: bool| -> Result<Option<Vec<Measurement>>, Error> {
            let (a, k, n, r) = jobs[j];
            let Some(arm) = arms[a] else { return Ok(None) };
            let training = &arm.training;
            let key = subset_key(rep.index, &rep.run.cfg.arms[a].name, n, r);
            let compute = || -> Result<Rows, Error> { Ok(Rows(self.fit(rep, a, training, (k, n, r), None)?.0)) };
            let store = rep.run.store;
            let Some(out) = store.fetch(&key, wait, compute)? else { return Ok(None) };
            if all {
                let mut d = done.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                d.insert((a, k, r));
                if (0..self.draws(n, training.queries())).all(|rr| d.contains(&(a, k, rr))) {
                    rep.run.observer.observe(&Moment::Steps(1))?;
                }
            }
            Ok(Some(out.0))
        };
        let rows = free_then_busy(execution_order(&jobs), all, job)?;
        if !all {
            return Ok(Vec::new());
        }
        Ok(rows.into_iter().flatten().flatten().collect())
    }

    /// The warm-started design's subset fits: one job per arm and draw, of
    /// the arms in `arms` (`None`: left out), as [`Subsets::subset_fits`]
    /// does the single fits (`all`: every chain, waiting, with progress
    /// steps, rows in the same order as the other mode's: arm, size, draw;
    /// else only free ones, saved).
    fn chained_fits<D: Domain>(
        &self,
        rep: &Rep<'_, D>,
        arms: &[Option<&ArmResult<D>>],
        all: bool,
    ) -> Result<Vec<Measurement>, Error> {
        let mut jobs = Vec::new();
        for (a, result) in arms.iter().enumerate() {
            let Some(result) = result else { continue };
            jobs.extend((0..self.chains(result.training.queries())).map(|r| (a, 0, 0, r)));
        }
        let job = |j: usize, wait: bool| -> Result<Option<Vec<Measurement>>, Error> {
            let (a, _, _, r) = jobs[j];
            let Some(arm) = arms[a] else { return Ok(None) };
            let training = &arm.training;
            let key = chain_key(rep.index, &rep.run.cfg.arms[a].name, r);
            let compute = || -> Result<Rows, Error> { Ok(Rows(self.chain(rep, a, training, r)?)) };
            let store = rep.run.store;
            let Some(out) = store.fetch(&key, wait, compute)? else { return Ok(None) };
            if all && r < self.0.subsets {
                rep.run.observer.observe(&Moment::Steps(1))?;
            }
            Ok(Some(out.0))
        };
        let rows = free_then_busy(execution_order(&jobs), all, job)?;
        if !all {
            return Ok(Vec::new());
        }
        let chains: Vec<Vec<Measurement>> = rows.into_iter().flatten().collect();
        // an arm with fewer chains than draws (its set is no larger than any size)
        let short = (arms.len() * self.0.subsets).saturating_sub(jobs.len());
        if short > 0 {
            rep.run.observer.observe(&Moment::Steps(short as u64))?;
        }
        Ok(by_size(&jobs, chains, self.0.sizes.len()))
    }
}

/// The rows of chains `(arm, _, _, draw)` (`jobs`, arm by arm) in the order
/// of the independent mode: arm, then size, then draw.
fn by_size(jobs: &[(usize, usize, usize, usize)], chains: Vec<Vec<Measurement>>, sizes: usize) -> Vec<Measurement> {
    let mut out = Vec::new();
    let mut j = 0;
    while j < jobs.len() {
        let arm = jobs[j].0;
        let end = j + jobs[j..].iter().take_while(|job| job.0 == arm).count();
        for k in 0..sizes {
            for chain in &chains[j..end] {
                out.extend(chain.iter().filter(|m| m.round == k).cloned());
            }
        }
        j = end;
    }
    out
}

impl<D: Domain> Design<D> for Subsets {
    fn name(&self) -> &'static str {
        "subsets"
    }
    fn steps(&self, cfg: &ExperimentConfig) -> u64 {
        // warm-started: a step per chain (one per draw)
        let per_arm = if self.0.warm_start { self.0.subsets } else { self.0.sizes.len() };
        cfg.arms.len() as u64 * per_arm as u64
    }
    fn reported_repetitions(&self, cfg: &ExperimentConfig) -> usize {
        cfg.repetitions * self.0.subsets
    }
    fn evaluates_rounds(&self) -> bool {
        false
    }
    fn after_arms(&self, rep: &Rep<'_, D>, arms: &[ArmResult<D>]) -> Result<Vec<Measurement>, Error> {
        rep.run.observer.observe(&Moment::Phase(rep.index, "subsets"))?;
        let known: Vec<Option<&ArmResult<D>>> = arms.iter().map(Some).collect();
        if self.0.warm_start { self.chained_fits(rep, &known, true) } else { self.subset_fits(rep, &known, true) }
    }
    fn while_arms_run(&self, rep: &Rep<'_, D>, finished: &[Option<&ArmResult<D>>]) -> Result<(), Error> {
        if self.0.warm_start {
            self.chained_fits(rep, finished, false)?;
        } else {
            self.subset_fits(rep, finished, false)?;
        }
        Ok(())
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
            if self.0.warm_start {
                let len = saved.training.queries();
                let chains = self.chains(len);
                tally.total = tally.total.map(|t| t + chains);
                let got: Vec<Option<Rows>> = (0..chains).map(|r| store.get(&chain_key(rep, &arm.name, r))).collect();
                tally.finished += got.iter().flatten().count();
                for (k, &n) in sizes.iter().enumerate() {
                    let draws = &got[..self.draws(n, len)];
                    per_size.push(draws.iter().all(Option::is_some).then(|| {
                        draws.iter().flatten().flat_map(|c| c.0.iter().filter(|m| m.round == k).cloned()).collect()
                    }));
                }
                groups.push(per_size);
                continue;
            }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn design(draws: SubsetDraws) -> Subsets {
        Subsets(SubsetsDesign { sizes: vec![2, 5, 9, 20], subsets: 4, draws, warm_start: false })
    }

    #[test]
    fn nested_draws_are_prefixes_of_one_permutation() {
        let d = design(SubsetDraws::Nested);
        for r in 0..4 {
            let sets: Vec<Vec<usize>> = [2, 5, 9, 20].iter().map(|&n| d.pick(11, 20, n, r)).collect();
            for (w, n) in sets.windows(2).zip([2, 5, 9]) {
                assert_eq!(w[0].len(), n);
                assert!(w[0].iter().all(|i| w[1].contains(i)), "draw {r}: {:?} not inside {:?}", w[0], w[1]);
            }
            assert_eq!(sets[3], (0..20).collect::<Vec<_>>());
        }
        assert_ne!(d.pick(11, 20, 9, 0), d.pick(11, 20, 9, 1), "each draw has its own permutation");
    }

    #[test]
    fn independent_draws_are_as_before() {
        // the draws of the release before `draws` existed
        let before = |seed: u64, len: usize, n: usize, r: usize| {
            let mut idx: Vec<usize> = (0..len).collect();
            idx.shuffle(&mut stream(seed, &format!("subsets/n{n}"), r as u64));
            idx.truncate(n);
            idx.sort_unstable();
            idx
        };
        let d = design(SubsetDraws::Independent);
        for (n, r) in [(2, 0), (5, 3), (9, 1)] {
            assert_eq!(d.pick(11, 20, n, r), before(11, 20, n, r));
        }
        // and not nested: some smaller draw leaves the larger one
        let nested = (0..4).all(|r| d.pick(11, 20, 5, r).iter().all(|i| d.pick(11, 20, 9, r).contains(i)));
        assert!(!nested);
    }

    #[test]
    fn warm_started_units_are_one_per_draw() {
        let mut d = SubsetsDesign { sizes: vec![2, 5, 9], subsets: 3, draws: SubsetDraws::Nested, warm_start: true };
        assert_eq!(
            unit_keys(&d, 0, "a", 9),
            ["rep0/subsets/a/chain-r0", "rep0/subsets/a/chain-r1", "rep0/subsets/a/chain-r2"]
        );
        assert_eq!(unit_keys(&d, 1, "a", 2), ["rep1/subsets/a/chain-r0"], "the whole set alone: one chain");
        d.warm_start = false;
        assert_eq!(unit_keys(&d, 0, "a", 5).len(), 3 + 1);
    }
}
