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
//! 4. *Avoided terrain* (optional, `avoid`): terrain the expert steers clear
//!    of, described by what it looks like in the imagery — a box of band
//!    values, e.g. "dark in the near infrared but not water" for the burns of
//!    the paper's Fig. 4, whose initial paths avoided them. Avoided cells are
//!    never landmarks or endpoints, and a route is kept only when the
//!    corridor of `clearance + jitter` cells around its straight line holds
//!    no avoided cell (then every variation's `clearance` corridor is clear
//!    too). The expert's drawn path may still leave that corridor; a wide
//!    clearance makes that rare. If no route is clear, the routes with the
//!    fewest avoided cells are used.
//!
//! Deviation from the paper: the paper's expert was a person; this one is a
//! reproducible model of the behaviour the paper describes.

mod params;

pub use params::{BandRule, ExpertChoiceParams};

use alfd_framework::density::{DensityModel, Samples};
use alfd_nav::prelude::*;
use rand::Rng;
use rand::seq::SliceRandom;

/// The expert-choice strategy.
pub struct ExpertChoice {
    params: ExpertChoiceParams,
    density: Box<dyn DensityModel>,
    plan: Option<RoutePlan>,
    asked: usize,
    /// Key path of the familiarity density's table, for messages.
    density_key: String,
}

/// The landmarks and routes of one expert, chosen on the first call.
#[derive(Debug, Clone)]
struct RoutePlan {
    landmarks: Vec<Cell>,
    routes: Vec<(usize, usize)>,
    /// Row-major novelty threshold: cells at or below it are familiar.
    threshold: f64,
    /// Row-major mask of avoided cells (`avoid` rules); empty when there are none.
    avoided: Vec<bool>,
}

/// The row-major mask of cells meeting every rule of `rules` (empty for no rules).
pub fn avoided_cells(features: &FeatureRaster, rules: &[BandRule]) -> Result<Vec<bool>, PluginError> {
    if rules.is_empty() {
        return Ok(Vec::new());
    }
    let bands = rules
        .iter()
        .map(|r| {
            features.band_index(&r.band).ok_or_else(|| {
                PluginError::precondition(
                    "expert-choice",
                    format!(
                        "avoid: the world has no feature band \"{}\" (bands: {})",
                        r.band,
                        features.names().join(", ")
                    ),
                )
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((0..features.shape().len())
        .map(|i| {
            let x = features.at(i);
            rules.iter().zip(&bands).all(|(r, &b)| r.holds(x[b]))
        })
        .collect())
}

/// Number of cells of `mask` within `radius` cells (Chebyshev) of the
/// straight line from `a` to `b` ([`crate::candidates::straight_line`]).
pub fn corridor_hits(mask: &[bool], shape: Shape, a: Cell, b: Cell, radius: u32) -> usize {
    if mask.is_empty() {
        return 0;
    }
    let r = i64::from(radius);
    let (rows, cols) = (shape.rows as i64, shape.cols as i64);
    let mut seen = std::collections::HashSet::new();
    for c in crate::candidates::straight_line(a, b) {
        let (cr, cc) = (i64::from(c.row), i64::from(c.col));
        for rr in (cr - r).max(0)..=(cr + r).min(rows - 1) {
            for k in (cc - r).max(0)..=(cc + r).min(cols - 1) {
                let i = (rr * cols + k) as usize;
                if mask[i] {
                    seen.insert(i);
                }
            }
        }
    }
    seen.len()
}

impl ExpertChoice {
    /// An expert with the given params and familiarity density model.
    pub fn new(params: ExpertChoiceParams, density: Box<dyn DensityModel>) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self { params, density, plan: None, asked: 0, density_key: "familiarity".into() })
    }

    /// Names the familiarity density's table `key` (e.g.
    /// `arms[1].strategy.familiarity`) in the errors of its fit; the registry sets it.
    pub fn with_density_key(mut self, key: impl Into<String>) -> Self {
        self.density_key = key.into();
        self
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
        let data = format!("{fit_n} random map cells (fit_cells)");
        self.density
            .fit(Samples::new(&fit, f.bands()), rng)
            .map_err(|e| crate::density::in_context(e, &self.density_key, &data))?;
        let cand_n = p.candidates.min(s.len()).max(p.landmarks);
        let cand: Vec<usize> = (0..cand_n).map(|_| rng.gen_range(0..s.len())).collect();
        let avoided = avoided_cells(f, &p.avoid)?;
        // nodata cells are never landmarks (no mask: nothing filtered)
        let is_avoided = |i: usize| avoided.get(i).copied().unwrap_or(false) || f.is_nodata(i);
        let cand: Vec<usize> = cand.into_iter().filter(|&i| !is_avoided(i)).collect();
        if cand.is_empty() {
            return Err(PluginError::precondition(
                "expert-choice",
                "every candidate cell is avoided by the avoid rules",
            ));
        }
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
        if !avoided.is_empty() {
            let radius = p.clearance.saturating_add(p.jitter);
            let hits: Vec<usize> =
                routes.iter().map(|&(a, b)| corridor_hits(&avoided, s, landmarks[a], landmarks[b], radius)).collect();
            let fewest = hits.iter().copied().min().unwrap_or(0);
            routes = routes.into_iter().zip(&hits).filter(|(_, h)| **h == fewest).map(|(r, _)| r).collect();
        }
        Ok(RoutePlan { landmarks, routes, threshold, avoided })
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
            let i = s.index(cand);
            if !plan.avoided.get(i).copied().unwrap_or(false)
                && self.density.score(view.features.at(i)) <= plan.threshold
            {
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
    registry.domain_mut::<alfd_nav::Navigation>()?.strategies.add_staged(
        "expert-choice",
        "a person's choice: routes between a few familiar landmarks, repeated with small variations",
        |p: ExpertChoiceParams, ctx| {
            // the familiarity table is prepared once, with the strategy's
            let key = ctx.key_of("familiarity");
            let density = ctx.registry.densities.prepare(&p.familiarity, ctx.registry, &key)?;
            Ok(Box::new(move |ctx| {
                let s = ExpertChoice::new(p.clone(), density.build(ctx.registry)?)
                    .map_err(|e| ConfigError::from_param(ctx.key, e))?
                    .with_density_key(density.key().to_string());
                Ok(Box::new(s) as Box<dyn QueryStrategy<alfd_nav::Navigation>>)
            }))
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use alfd_nav::test_utils::{ConstantLearner, two_terrain_scene};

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
    fn corridor_counts_cells_near_the_line() {
        let s = Shape::new(20, 20);
        let all = vec![true; s.len()];
        // a horizontal line with radius 2: a 5 x 14 rectangle
        assert_eq!(corridor_hits(&all, s, Cell::new(5, 5), Cell::new(5, 14), 2), 70);
        assert_eq!(corridor_hits(&all, s, Cell::new(0, 0), Cell::new(9, 9), 0), 10);
        // clipped at the border
        assert_eq!(corridor_hits(&all, s, Cell::new(0, 0), Cell::new(0, 4), 1), 2 * 6);
        let mut one = vec![false; s.len()];
        one[s.index(Cell::new(10, 10))] = true;
        assert_eq!(corridor_hits(&one, s, Cell::new(0, 0), Cell::new(19, 19), 0), 1);
        assert_eq!(corridor_hits(&one, s, Cell::new(0, 5), Cell::new(19, 5), 4), 0);
        assert_eq!(corridor_hits(&one, s, Cell::new(0, 5), Cell::new(19, 5), 5), 1);
        assert_eq!(corridor_hits(&[], s, Cell::new(0, 5), Cell::new(19, 5), 5), 0);
    }

    #[test]
    fn avoided_terrain_is_kept_off_routes() {
        // Avoid the road: every route's straight line stays on grass, on one
        // side of the road column, and no endpoint is on road.
        let scene = two_terrain_scene(Shape::new(40, 40));
        let rule = BandRule { band: "road".into(), below: None, above: Some(0.5) };
        let p = ExpertChoiceParams { avoid: vec![rule.clone()], clearance: 0, jitter: 0, ..Default::default() };
        let (q, lm) = run(p, 12, 3);
        let mask = avoided_cells(&scene.view.features, &[rule]).unwrap();
        assert_eq!(mask.iter().filter(|&&m| m).count(), 40 * 5 + 2 * 35);
        for x in &q {
            assert!(!mask[40 * x.start.row as usize + x.start.col as usize]);
            assert_eq!(corridor_hits(&mask, Shape::new(40, 40), x.start, x.goal, 0), 0, "{x:?} crosses the road");
        }
        assert!(lm.len() >= 2);
        // without the rule, the same expert crosses the road
        let (q, _) = run(ExpertChoiceParams { jitter: 0, ..Default::default() }, 12, 3);
        assert!(q.iter().any(|x| corridor_hits(&mask, Shape::new(40, 40), x.start, x.goal, 0) > 0));
    }

    #[test]
    fn unknown_avoid_band_is_a_precondition_error() {
        let scene = two_terrain_scene(Shape::new(20, 20));
        let rule = BandRule { band: "ms_nir".into(), below: Some(0.1), above: None };
        assert!(matches!(avoided_cells(&scene.view.features, &[rule]), Err(PluginError::Precondition { .. })));
    }

    #[test]
    fn same_seed_same_queries() {
        let p = ExpertChoiceParams::default();
        assert_eq!(run(p.clone(), 10, 5).0, run(p.clone(), 10, 5).0);
        assert_ne!(run(p.clone(), 10, 5).0, run(p, 10, 6).0);
    }
}
