//! The shape the pool strategies share (`novelty`, `qbb`, `plan-divergence`
//! and a user's own, as in `examples/custom_strategy.rs`): draw candidate
//! start/goal pairs ([`Candidates`]), score each one, choose the batch with
//! the selection rule (`selection`: proportional to score, or the top
//! scores; with `diversity`, one at a time discounted by path overlap with
//! the batch so far, see [`crate::diversity`]), and return the chosen pairs.
//!
//! A strategy implements [`PoolScore`], whose only required methods are its
//! `name` and `score`; [`Pool`] does the drawing, choosing and collecting and
//! is the [`QueryStrategy`] the registry builds. The random stream is used in
//! one fixed order: [`PoolScore::prepare`] (fit a density model, train a
//! committee), the candidates, [`PoolScore::score`], the choice, then
//! [`PoolScore::chosen`] (what figures need).
//!
//! ```
//! use alfd_nav::prelude::*;
//! use alfd_nav::test_utils::{ConstantLearner, two_terrain_scene};
//! use alfd_strategies::candidates::Candidates;
//! use alfd_strategies::pool::{Pool, PoolScore};
//!
//! /// Prefers pairs far apart.
//! struct Farthest;
//! impl PoolScore for Farthest {
//!     fn name(&self) -> &'static str { "farthest" }
//!     fn score(&mut self, _ctx: &QueryContext<'_, Navigation>, pool: &[PathQuery], _rng: &mut StreamRng)
//!         -> Result<Vec<f64>, PluginError> {
//!         Ok(pool.iter().map(|q| q.start.euclidean(q.goal)).collect())
//!     }
//! }
//! # let scene = two_terrain_scene(Shape::new(20, 20));
//! # let data = NavDataset::default();
//! # let model = ConstantLearner(1.0).fit(&scene.view, &data, &mut stream(0, "fit", 0)).unwrap();
//! # let ctx = QueryContext { view: &*scene.view, data: &data, model: &model, learner: &ConstantLearner(1.0), round: 1, pool: &[] };
//! let candidates = Candidates { candidates: 40, starts: 4, selection: SelectionRule::Greedy, ..Default::default() };
//! let mut s = Pool::new(candidates, Farthest).unwrap();
//! let chosen = s.select(&ctx, 3, &mut stream(1, "select", 0)).unwrap();
//! assert_eq!(chosen.len(), 3);
//! assert!(chosen[0].start.euclidean(chosen[0].goal) >= chosen[2].start.euclidean(chosen[2].goal));
//! ```

use crate::candidates::{self, Candidates};
use crate::diversity;
use alfd_framework::query::choose;
use alfd_nav::prelude::*;

/// How a pool strategy rates candidate pairs. Only `name` and `score` are
/// required: everything a pool strategy does besides rating (drawing the
/// candidates, applying the selection rule, returning the chosen pairs) is
/// the same for all of them and lives in [`Pool`].
pub trait PoolScore: Send {
    /// Registry name, identical to the TOML `kind`.
    fn name(&self) -> &'static str;
    /// Fits what the scores need (a density model, a committee) before the
    /// candidates are drawn from the same `rng`. Default: nothing.
    fn prepare(&mut self, _ctx: &QueryContext<'_, Navigation>, _rng: &mut StreamRng) -> Result<(), PluginError> {
        Ok(())
    }
    /// One score per pair of `pool`; larger means more worth asking about.
    /// Scores should be ≥ 0 for the `proportional` rule (others count as 0).
    fn score(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        pool: &[PathQuery],
        rng: &mut StreamRng,
    ) -> Result<Vec<f64>, PluginError>;
    /// The pairs of `pool` that were chosen (indices, best first), to keep
    /// for figures. Default: nothing.
    fn chosen(
        &mut self,
        _ctx: &QueryContext<'_, Navigation>,
        _pool: &[PathQuery],
        _chosen: &[usize],
        _rng: &mut StreamRng,
    ) {
    }
    /// Pictures of the last selection. Default: none.
    fn figures(&self) -> Vec<Figure> {
        Vec::new()
    }
    /// The smallest training set the scores can work from. Default: 0.
    fn min_training_set(&self) -> usize {
        0
    }
}

/// The paths of the `chosen` plans (indices into `plans`; unplannable ones left out).
pub fn chosen_paths(plans: &[Option<Plan>], chosen: &[usize]) -> Vec<Vec<Cell>> {
    chosen.iter().filter_map(|&i| plans[i].as_ref().map(|p| p.path.clone())).collect()
}

/// A pool strategy: [`Candidates`] and the [`PoolScore`] that rates them.
pub struct Pool<S> {
    candidates: Candidates,
    scorer: S,
    /// `(round, training-set size)` the scorer was last prepared at by
    /// [`QueryStrategy::score_queries`] (the stream design scores one mission
    /// at a time and raises the round with every answer).
    prepared_at: Option<(usize, usize)>,
}

impl<S: PoolScore> Pool<S> {
    /// A pool strategy; the candidate params are checked first.
    pub fn new(candidates: Candidates, scorer: S) -> Result<Self, ParamError> {
        candidates.check()?;
        Ok(Self { candidates, scorer, prepared_at: None })
    }

    /// The candidate params.
    pub fn candidates(&self) -> &Candidates {
        &self.candidates
    }

    /// The scorer.
    pub fn scorer(&self) -> &S {
        &self.scorer
    }

    /// The scorer, mutably (to call its own methods between selections).
    pub fn scorer_mut(&mut self) -> &mut S {
        &mut self.scorer
    }
}

impl<S: PoolScore> QueryStrategy<Navigation> for Pool<S> {
    fn name(&self) -> &'static str {
        self.scorer.name()
    }

    fn select(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        budget: usize,
        rng: &mut StreamRng,
    ) -> Result<Vec<PathQuery>, PluginError> {
        self.prepared_at = None;
        self.scorer.prepare(ctx, rng)?;
        let pool = candidates::draw(ctx.view, &self.candidates, rng);
        let scores = self.scorer.score(ctx, &pool, rng)?;
        if scores.len() != pool.len() {
            let message = format!("{} scores for {} candidates", scores.len(), pool.len());
            return Err(PluginError::failed(self.scorer.name(), message));
        }
        let chosen = match self.candidates.diversity {
            None => choose(self.candidates.selection, &scores, budget, rng),
            Some(d) => {
                // the learner's prediction of each candidate's path
                let plans = ctx.view.planner.plan_many(&ctx.model.cost, &pool);
                let paths = diversity::plan_cells(ctx.view.shape(), &plans);
                let cells = ctx.view.shape().len();
                diversity::choose_diverse(self.candidates.selection, &scores, &paths, cells, d.weight, budget, rng)
            }
        };
        self.scorer.chosen(ctx, &pool, &chosen, rng);
        Ok(chosen.into_iter().map(|i| pool[i]).collect())
    }

    /// The scorer's scores of `queries`; it is prepared (density fitted,
    /// committee trained) only when the round or the training set changed
    /// since it was last prepared here.
    fn score_queries(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        queries: &[PathQuery],
        rng: &mut StreamRng,
    ) -> Option<Result<Vec<f64>, PluginError>> {
        let at = (ctx.round, ctx.data.len());
        if self.prepared_at != Some(at) {
            if let Err(e) = self.scorer.prepare(ctx, rng) {
                return Some(Err(e));
            }
            self.prepared_at = Some(at);
        }
        Some(self.scorer.score(ctx, queries, rng).and_then(|scores| {
            if scores.len() == queries.len() {
                Ok(scores)
            } else {
                let message = format!("{} scores for {} queries", scores.len(), queries.len());
                Err(PluginError::failed(self.scorer.name(), message))
            }
        }))
    }

    fn scores_queries(&self) -> bool {
        true
    }

    fn figures(&self) -> Vec<Figure> {
        self.scorer.figures()
    }

    fn min_training_set(&self) -> usize {
        self.scorer.min_training_set()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_nav::test_utils::{ConstantLearner, two_terrain_scene};
    use rand::Rng;

    /// Scores each pair by its start row and records what it saw.
    #[derive(Default)]
    struct Rows {
        seen: Vec<PathQuery>,
        chosen: Vec<usize>,
        prepared: Option<u64>,
        wrong_length: bool,
    }
    impl PoolScore for Rows {
        fn name(&self) -> &'static str {
            "rows"
        }
        fn prepare(&mut self, _ctx: &QueryContext<'_, Navigation>, rng: &mut StreamRng) -> Result<(), PluginError> {
            self.prepared = Some(rng.r#gen());
            Ok(())
        }
        fn score(
            &mut self,
            _ctx: &QueryContext<'_, Navigation>,
            pool: &[PathQuery],
            _rng: &mut StreamRng,
        ) -> Result<Vec<f64>, PluginError> {
            self.seen = pool.to_vec();
            let n = if self.wrong_length { pool.len() - 1 } else { pool.len() };
            Ok(pool[..n].iter().map(|q| f64::from(q.start.row)).collect())
        }
        fn chosen(&mut self, _: &QueryContext<'_, Navigation>, _: &[PathQuery], chosen: &[usize], _: &mut StreamRng) {
            self.chosen = chosen.to_vec();
        }
    }

    fn select(selection: SelectionRule, scorer: Rows, seed: u64) -> (Vec<PathQuery>, Rows) {
        let scene = two_terrain_scene(Shape::new(24, 24));
        let data = NavDataset::default();
        let learner = ConstantLearner(1.0);
        let model = learner.fit(&scene.view, &data, &mut stream(0, "fit", 0)).unwrap();
        let ctx =
            QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let candidates = Candidates { candidates: 30, starts: 5, selection, ..Default::default() };
        let mut s = Pool::new(candidates, scorer).unwrap();
        let q = s.select(&ctx, 4, &mut stream(seed, "s", 0)).unwrap();
        (q, s.scorer)
    }

    #[test]
    fn greedy_returns_the_top_scored_candidates_in_order() {
        let (q, r) = select(SelectionRule::Greedy, Rows::default(), 1);
        let scores: Vec<f64> = r.seen.iter().map(|q| f64::from(q.start.row)).collect();
        assert_eq!(r.chosen, alfd_framework::query::top_k(&scores, 4));
        assert_eq!(q, r.chosen.iter().map(|&i| r.seen[i]).collect::<Vec<_>>());
    }

    #[test]
    fn draws_in_the_fixed_order_prepare_candidates_choice() {
        // The same draws by hand from the same stream.
        let (q, r) = select(SelectionRule::Proportional, Rows::default(), 7);
        let scene = two_terrain_scene(Shape::new(24, 24));
        let mut rng = stream(7, "s", 0);
        let prepared: u64 = rng.r#gen();
        let spec = Candidates { candidates: 30, starts: 5, ..Default::default() };
        let pool = candidates::draw(&scene.view, &spec, &mut rng);
        let scores: Vec<f64> = pool.iter().map(|q| f64::from(q.start.row)).collect();
        let chosen = alfd_framework::query::proportional(&scores, 4, &mut rng);
        assert_eq!(r.prepared, Some(prepared));
        assert_eq!(r.seen, pool);
        assert_eq!(q, chosen.iter().map(|&i| pool[i]).collect::<Vec<_>>());
    }

    #[test]
    fn a_score_per_candidate_is_required() {
        let scene = two_terrain_scene(Shape::new(24, 24));
        let data = NavDataset::default();
        let learner = ConstantLearner(1.0);
        let model = learner.fit(&scene.view, &data, &mut stream(0, "fit", 0)).unwrap();
        let ctx =
            QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let mut s = Pool::new(Candidates::default(), Rows { wrong_length: true, ..Default::default() }).unwrap();
        assert!(matches!(s.select(&ctx, 2, &mut stream(1, "s", 0)), Err(PluginError::Failed { .. })));
    }

    /// Scores each pair by closeness of its goal to one cell: the best pairs
    /// of a start group all head to the same place along the same line.
    struct Toward(Cell);
    impl PoolScore for Toward {
        fn name(&self) -> &'static str {
            "toward"
        }
        fn score(
            &mut self,
            _ctx: &QueryContext<'_, Navigation>,
            pool: &[PathQuery],
            _rng: &mut StreamRng,
        ) -> Result<Vec<f64>, PluginError> {
            Ok(pool.iter().map(|q| 100.0 - q.goal.euclidean(self.0)).collect())
        }
    }

    /// Mean over pairs of the batch of the share of the smaller path's cells on the other.
    fn mean_overlap(view: &NavView, model: &NavModel, batch: &[PathQuery]) -> f64 {
        let plans = view.planner.plan_many(&model.cost, batch);
        let cells = diversity::plan_cells(view.shape(), &plans);
        let mut total = (0.0, 0);
        for a in 0..cells.len() {
            for b in a + 1..cells.len() {
                let (x, y) =
                    if cells[a].len() <= cells[b].len() { (&cells[a], &cells[b]) } else { (&cells[b], &cells[a]) };
                total.0 += x.iter().filter(|c| y.contains(c)).count() as f64 / x.len() as f64;
                total.1 += 1;
            }
        }
        total.0 / f64::from(total.1)
    }

    #[test]
    fn diversity_spreads_a_batch_whose_top_shares_a_path_and_off_changes_nothing() {
        let scene = two_terrain_scene(Shape::new(32, 32));
        let data = NavDataset::default();
        let learner = ConstantLearner(1.0);
        let model = learner.fit(&scene.view, &data, &mut stream(0, "fit", 0)).unwrap();
        let ctx =
            QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let base = Candidates { candidates: 200, starts: 1, selection: SelectionRule::Greedy, ..Default::default() };
        let run =
            |c: Candidates| Pool::new(c, Toward(Cell::new(30, 30))).unwrap().select(&ctx, 5, &mut stream(4, "s", 0));
        let plain = run(base.clone()).unwrap();
        let spread = run(Candidates {
            diversity: Some(diversity::Diversity { kind: diversity::DiversityKind::PathOverlap, weight: 1.0 }),
            ..base.clone()
        })
        .unwrap();
        let (a, b) = (mean_overlap(&scene.view, &model, &plain), mean_overlap(&scene.view, &model, &spread));
        assert!(a > 0.5, "the top five should share most of a path: {a}");
        assert!(b < a / 2.0, "diversity did not spread the batch: {b} vs {a}");
        assert_eq!(plain[0], spread[0]);
        // off: exactly the selection rule on the scores, the same stream
        let mut rng = stream(4, "s", 0);
        let pool = candidates::draw(&scene.view, &base, &mut rng);
        let scores: Vec<f64> = pool.iter().map(|q| 100.0 - q.goal.euclidean(Cell::new(30, 30))).collect();
        let want: Vec<PathQuery> =
            choose(SelectionRule::Greedy, &scores, 5, &mut rng).into_iter().map(|i| pool[i]).collect();
        assert_eq!(plain, want);
        // an invalid weight is refused by name
        let bad = Candidates {
            diversity: Some(diversity::Diversity { kind: diversity::DiversityKind::PathOverlap, weight: 0.0 }),
            ..base
        };
        assert_eq!(
            Pool::new(bad, Toward(Cell::new(0, 0))).err().map(|e| e.field),
            Some("diversity.weight".to_string())
        );
    }

    #[test]
    fn rejects_invalid_candidates() {
        let c = Candidates { candidates: 5, starts: 6, ..Default::default() };
        assert_eq!(Pool::new(c, Rows::default()).err().map(|e| e.field), Some("starts".to_string()));
    }
}
