//! `expert-choice`: the way a person picks what to demonstrate — the
//! baseline of Silver, Bagnell & Stentz (§II and Fig. 1): an expert asked
//! for training paths draws routes between a few familiar landmarks, and
//! repeats similar routes with small variations. The redundancy is what makes
//! returns diminish as more such paths are added (their Fig. 1b).
//!
//! Model of the expert (it sees only what the imagery shows, like a person):
//! 1. *Familiar terrain*: a density model (default `pca-kmeans` with few
//!    centres) is fitted on the features of a random subset of the map; the
//!    `familiar_fraction` of candidate cells with the lowest novelty are
//!    familiar (the common terrain of the site; rare terrain such as burned
//!    areas is unfamiliar and avoided as an endpoint).
//! 2. *Landmarks*: `landmarks` familiar cells spread over the map by
//!    farthest-point sampling.
//! 3. *Routes*: every landmark pair is a route; routes are taken in a fixed
//!    random order, `repeats` variations each before moving on, and the whole
//!    list is cycled again. A variation moves both endpoints by up to
//!    `jitter` cells to a familiar cell nearby.
//!
//! Deviation from the paper: the paper's expert was a person; this one is a
//! reproducible model of the behaviour the paper describes.

mod params;

pub use params::ExpertChoiceParams;

use alfd_framework::density::{DensityModel, Samples};
use alfd_framework::prelude::*;
use rand::Rng;
use rand::seq::SliceRandom;

/// The expert-choice strategy.
pub struct ExpertChoice {
    params: ExpertChoiceParams,
    density: Box<dyn DensityModel>,
    plan: Option<RoutePlan>,
    asked: usize,
}

/// The landmarks and routes of one expert, chosen on the first call.
#[derive(Debug, Clone)]
struct RoutePlan {
    landmarks: Vec<Cell>,
    routes: Vec<(usize, usize)>,
    /// Row-major novelty threshold: cells at or below it are familiar.
    threshold: f64,
}

impl ExpertChoice {
    /// An expert with the given params and familiarity density model.
    pub fn new(params: ExpertChoiceParams, density: Box<dyn DensityModel>) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self { params, density, plan: None, asked: 0 })
    }

    /// The landmarks chosen so far (empty before the first selection).
    pub fn landmarks(&self) -> &[Cell] {
        self.plan.as_ref().map_or(&[], |p| &p.landmarks)
    }

    fn make_plan(&mut self, view: &NavView, rng: &mut StreamRng) -> Result<RoutePlan, PluginError> {
        let f = &view.features;
        let s = f.shape();
        let p = &self.params;
        // Familiarity: fit on a random subset of the whole map.
        let fit_n = p.fit_cells.min(s.len());
        let mut fit = Vec::with_capacity(fit_n * f.bands());
        for _ in 0..fit_n {
            fit.extend_from_slice(f.at(rng.gen_range(0..s.len())));
        }
        self.density.fit(Samples::new(&fit, f.bands()), rng)?;
        let cand_n = p.candidates.min(s.len()).max(p.landmarks);
        let cand: Vec<usize> = (0..cand_n).map(|_| rng.gen_range(0..s.len())).collect();
        let scores: Vec<f64> = cand.iter().map(|&i| self.density.score(f.at(i))).collect();
        let mut sorted = scores.clone();
        sorted.sort_by(f64::total_cmp);
        let k = ((sorted.len() as f64 * p.familiar_fraction).ceil() as usize).clamp(1, sorted.len());
        let threshold = sorted[k - 1];
        let familiar: Vec<Cell> =
            cand.iter().zip(&scores).filter(|(_, sc)| **sc <= threshold).map(|(&i, _)| s.cell(i)).collect();
        // Farthest-point sampling: well spread landmarks.
        let mut landmarks = vec![familiar[rng.gen_range(0..familiar.len())]];
        while landmarks.len() < p.landmarks.min(familiar.len()) {
            let next = familiar
                .iter()
                .copied()
                .max_by(|a, b| {
                    let da = landmarks.iter().map(|l| l.euclidean(*a)).fold(f64::INFINITY, f64::min);
                    let db = landmarks.iter().map(|l| l.euclidean(*b)).fold(f64::INFINITY, f64::min);
                    da.total_cmp(&db)
                })
                .expect("familiar is non-empty (k >= 1)");
            if landmarks.contains(&next) {
                break;
            }
            landmarks.push(next);
        }
        if landmarks.len() < 2 {
            return Err(PluginError::precondition(
                "expert-choice",
                "fewer than 2 distinct familiar landmarks were found",
            ));
        }
        let mut routes = Vec::new();
        for a in 0..landmarks.len() {
            for b in a + 1..landmarks.len() {
                routes.push(if rng.r#gen::<bool>() { (a, b) } else { (b, a) });
            }
        }
        routes.shuffle(rng);
        Ok(RoutePlan { landmarks, routes, threshold })
    }

    /// A familiar cell within `jitter` cells of `c` (or `c` itself).
    fn vary(&self, view: &NavView, plan: &RoutePlan, c: Cell, rng: &mut StreamRng) -> Cell {
        let s = view.shape();
        let j = self.params.jitter as i64;
        if j == 0 {
            return c;
        }
        for _ in 0..32 {
            let r = (i64::from(c.row) + rng.gen_range(-j..=j)).clamp(0, s.rows as i64 - 1) as u32;
            let col = (i64::from(c.col) + rng.gen_range(-j..=j)).clamp(0, s.cols as i64 - 1) as u32;
            let cand = Cell::new(r, col);
            if self.density.score(view.features.at(s.index(cand))) <= plan.threshold {
                return cand;
            }
        }
        c
    }
}

impl QueryStrategy<Navigation> for ExpertChoice {
    fn name(&self) -> &'static str {
        "expert-choice"
    }

    fn select(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        budget: usize,
        rng: &mut StreamRng,
    ) -> Result<Vec<PathQuery>, PluginError> {
        if self.plan.is_none() {
            self.plan = Some(self.make_plan(ctx.view, rng)?);
        }
        let plan = self.plan.clone().expect("plan was just set");
        let mut out = Vec::with_capacity(budget);
        for _ in 0..budget {
            let route = (self.asked / self.params.repeats) % plan.routes.len();
            let (a, b) = plan.routes[route];
            let start = self.vary(ctx.view, &plan, plan.landmarks[a], rng);
            let mut goal = self.vary(ctx.view, &plan, plan.landmarks[b], rng);
            if goal == start {
                goal = plan.landmarks[b];
            }
            out.push(PathQuery::new(start, goal));
            self.asked += 1;
        }
        Ok(out)
    }
}

/// Registers `expert-choice`.
pub fn register(registry: &mut Registry) -> Result<(), alfd_framework::error::RegistryError> {
    registry.navigation.strategies.add(
        "expert-choice",
        "a person's choice: routes between a few familiar landmarks, repeated with small variations",
        |p: ExpertChoiceParams, ctx| {
            let key = ctx.key_of("familiarity");
            let density = ctx.registry.densities.build(&p.familiarity, ctx.registry, &key)?;
            let s = ExpertChoice::new(p, density).map_err(|e| ConfigError::from_param(ctx.key, e))?;
            Ok(Box::new(s))
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_framework::test_utils::{ConstantLearner, two_terrain_scene};

    /// Novelty = distance of the first feature from the fit mean: enough to
    /// tell the two terrains apart in tests without the real density models.
    struct MeanDistance(f64);
    impl DensityModel for MeanDistance {
        fn name(&self) -> &'static str {
            "mean-distance"
        }
        fn fit(&mut self, s: Samples<'_>, _rng: &mut StreamRng) -> Result<(), PluginError> {
            self.0 = (0..s.len()).map(|i| f64::from(s.row(i)[0])).sum::<f64>() / s.len() as f64;
            Ok(())
        }
        fn score(&self, x: &[f32]) -> f64 {
            (f64::from(x[0]) - self.0).abs()
        }
    }

    fn run(params: ExpertChoiceParams, n: usize, seed: u64) -> (Vec<PathQuery>, Vec<Cell>) {
        let scene = two_terrain_scene(Shape::new(40, 40));
        let data = NavDataset::default();
        let learner = ConstantLearner(1.0);
        let model = learner.fit(&scene.view, &data, &mut stream(0, "f", 0)).unwrap();
        let ctx =
            QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let mut s = ExpertChoice::new(params, Box::new(MeanDistance(0.0))).unwrap();
        let mut rng = stream(seed, "s", 0);
        let mut q = s.select(&ctx, n / 2, &mut rng).unwrap();
        q.extend(s.select(&ctx, n - n / 2, &mut rng).unwrap());
        (q, s.landmarks().to_vec())
    }

    #[test]
    fn routes_repeat_between_few_landmarks() {
        let p = ExpertChoiceParams { landmarks: 3, jitter: 2, repeats: 2, ..ExpertChoiceParams::default() };
        let (q, lm) = run(p, 18, 1);
        assert_eq!(q.len(), 18);
        assert_eq!(lm.len(), 3);
        // every endpoint is within the jitter of a landmark
        for x in &q {
            for c in [x.start, x.goal] {
                assert!(lm.iter().any(|l| l.chebyshev(c) <= 2), "{c:?} far from {lm:?}");
            }
        }
        // 3 landmarks -> 3 routes; 18 queries revisit each route several times
        let near = |a: Cell, b: Cell| a.chebyshev(b) <= 4;
        let same_route = q.iter().filter(|x| near(x.start, q[0].start) && near(x.goal, q[0].goal)).count();
        assert!(same_route >= 4, "route 0 asked {same_route} times");
    }

    #[test]
    fn landmarks_are_on_familiar_terrain() {
        // two-terrain world: grass is the common terrain (familiar), road rare.
        let scene = two_terrain_scene(Shape::new(40, 40));
        let (_, lm) = run(ExpertChoiceParams { familiar_fraction: 0.5, jitter: 0, ..Default::default() }, 4, 2);
        let classes = &scene.truth.classes.as_ref().unwrap().classes;
        assert!(lm.iter().all(|&c| *classes.get(c) == 1), "landmarks {lm:?} should all be on grass");
    }

    #[test]
    fn same_seed_same_queries() {
        let p = ExpertChoiceParams::default();
        assert_eq!(run(p.clone(), 10, 5).0, run(p.clone(), 10, 5).0);
        assert_ne!(run(p.clone(), 10, 5).0, run(p, 10, 6).0);
    }
}
