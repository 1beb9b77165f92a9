//! `novelty`: ask about terrain unlike anything the learner has seen
//! (Silver, Bagnell & Stentz, "Active Learning from Demonstration for Robust
//! Autonomous Navigation", ICRA 2012, §III and Figs. 2 and 4).
//!
//! 1. A density model (default `pca-kmeans`: PCA 30 → 3, K-means with 40
//!    centres, novelty = squared distance to the nearest centre) is fitted on
//!    every feature vector the learner met in training — the cells of the
//!    demonstrated and planned paths ([`NavModel::encountered`]). With an empty
//!    training set it is fitted on a random subset of the whole map.
//! 2. Every cell of the map gets a novelty score (the novelty map).
//! 3. `candidates` random start/goal pairs are planned under the current cost
//!    and, when `hypotheses` includes `"initial"`, under the initial
//!    constant-cost hypothesis; novelty is aggregated along each plan (`sum`,
//!    `mean` or `max`) and a pair scores the largest aggregate.
//! 4. The batch is drawn at random with probability proportional to the
//!    score (`proportional`, the paper's choice) or the top scores are taken
//!    (`greedy`).
//!
//! Our choices beyond the paper: candidates share start cells (one
//! one-to-all search per start); the fit set is capped at
//! `max_fit_vectors` by a seeded random subsample; and with `standardize`
//! (default) every band is standardised with the map's mean and standard
//! deviation before the density sees it ([`crate::scaling`]): the bands come
//! in unlike units, and a PCA of raw values would be dominated by elevation.

mod params;

pub use params::NoveltyParams;

use crate::candidates::{self, Scored};
use crate::maps;
use crate::pool::{self, Pool, PoolScore};
use crate::scaling::BandScaling;
use alfd_framework::density::{DensityModel, Samples};
use alfd_framework::figure::{ChartFigure, ColorMap, Figure, Panel, Series};
use alfd_nav::prelude::*;
use rand::Rng;
use std::sync::Arc;

/// The novelty scorer ([`PoolScore`]); [`Novelty::strategy`] is the strategy: it over its candidate pool.
pub struct Novelty {
    params: NoveltyParams,
    density: Box<dyn DensityModel>,
    /// The scaling of the raster it was computed for (the view is the same every round).
    scaling: Option<(Arc<FeatureRaster>, Arc<BandScaling>)>,
    /// This round's novelty map and fit vectors (from `prepare` to `chosen`).
    map: Option<(Vec<f64>, Vec<f32>)>,
    /// This round's candidates' plans under the current cost (from `score` to `chosen`).
    plans: Vec<Option<Plan>>,
    last: Option<LastRound>,
    /// Key path of the density's table, for messages.
    density_key: String,
}

/// What the last selection saw, for figures.
struct LastRound {
    shape: Shape,
    novelty: Vec<f64>,
    chosen_paths: Vec<Vec<Cell>>,
    training: NavDataset,
    imagery: Figure,
    scatter: Option<Figure>,
}

impl Novelty {
    /// A novelty scorer with its (unfitted) density model.
    pub fn new(params: NoveltyParams, density: Box<dyn DensityModel>) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self {
            params,
            density,
            scaling: None,
            map: None,
            plans: Vec::new(),
            last: None,
            density_key: "density".into(),
        })
    }

    /// The novelty strategy: a novelty scorer over its candidate pool.
    pub fn strategy(params: NoveltyParams, density: Box<dyn DensityModel>) -> Result<Pool<Self>, ParamError> {
        Pool::new(params.pool.clone(), Self::new(params, density)?)
    }

    /// Names the density's table `key` (e.g. `arms[1].strategy.density`) in
    /// the errors of its fit; the registry sets it.
    pub fn with_density_key(mut self, key: impl Into<String>) -> Self {
        self.density_key = key.into();
        self
    }

    /// The band scaling applied before the density: the map's own statistics
    /// with `standardize`, else the identity. Computed once per raster.
    pub fn scaling(&mut self, view: &NavView) -> Arc<BandScaling> {
        if let Some((f, s)) = &self.scaling
            && Arc::ptr_eq(f, &view.features)
        {
            return Arc::clone(s);
        }
        let s = Arc::new(if self.params.standardize {
            BandScaling::of_map(&view.features)
        } else {
            BandScaling::identity(view.features.bands())
        });
        self.scaling = Some((Arc::clone(&view.features), Arc::clone(&s)));
        s
    }

    /// Fits the density on what the learner met (or a random map subset) and
    /// returns the row-major novelty of every cell, and the (scaled) fit
    /// vectors used.
    pub fn novelty_map(
        &mut self,
        view: &NavView,
        model: &NavModel,
        rng: &mut StreamRng,
    ) -> Result<(Vec<f64>, Vec<f32>), PluginError> {
        let scaling = self.scaling(view);
        let f = &view.features;
        let s = f.shape();
        let met = model.encountered.len();
        let (cells, data): (Vec<usize>, String) = if model.encountered.is_empty() {
            let n = self.params.seed_cells.min(s.len());
            let cells = (0..n).map(|_| rng.gen_range(0..s.len())).collect();
            (cells, format!("{n} random map cells (seed_cells; the training set crosses no cell)"))
        } else if met > self.params.max_fit_vectors {
            let n = self.params.max_fit_vectors;
            let cells = (0..n).map(|_| model.encountered[rng.gen_range(0..model.encountered.len())] as usize).collect();
            (cells, format!("{n} draws from the {met} cells the training paths crossed (max_fit_vectors)"))
        } else {
            let cells = model.encountered.iter().map(|&i| i as usize).collect();
            (cells, format!("the {met} cells the training paths crossed"))
        };
        let fit = scaling.gather(f, cells);
        self.density
            .fit(Samples::new(&fit, f.bands()), rng)
            .map_err(|e| crate::density::in_context(e, &self.density_key, &data))?;
        let mut novelty = vec![0.0; s.len()];
        scaling.score_map(self.density.as_ref(), f, &mut novelty);
        Ok((novelty, fit))
    }

    fn scatter(
        &self,
        view: &NavView,
        scaling: &BandScaling,
        fit: &[f32],
        chosen: &[Vec<Cell>],
        rng: &mut StreamRng,
    ) -> Option<Figure> {
        let f = &view.features;
        let bands = f.bands();
        let n_fit = fit.len() / bands;
        let take = 2000.min(n_fit);
        let mut old = Vec::with_capacity(take);
        for _ in 0..take {
            let i = rng.gen_range(0..n_fit);
            old.push(self.density.project(&fit[i * bands..(i + 1) * bands])?);
        }
        let new: Vec<Vec<f64>> = chosen
            .iter()
            .flatten()
            .step_by(2)
            .filter_map(|&c| self.density.project(&scaling.cell(f, f.shape().index(c))))
            .collect();
        let centres = self.density.centres();
        let dims = old.first().map_or(0, Vec::len);
        if dims < 2 {
            return None;
        }
        let axes: Vec<(usize, usize)> = if dims >= 3 { vec![(0, 1), (0, 2)] } else { vec![(0, 1)] };
        let col = |v: &[Vec<f64>], k: usize| v.iter().map(|p| p[k]).collect::<Vec<f64>>();
        let panels = axes
            .into_iter()
            .map(|(a, b)| Panel {
                title: format!("PC{} vs PC{}", a + 1, b + 1),
                x_label: format!("PC{}", a + 1),
                y_label: format!("PC{}", b + 1),
                series: vec![
                    Series::points("seen in training", col(&old, a), col(&old, b)).with_color([31, 119, 180]),
                    Series::points("on the chosen queries' paths", col(&new, a), col(&new, b))
                        .with_color([214, 39, 40]),
                    Series::markers("cluster centres", col(&centres, a), col(&centres, b)).with_color([20, 20, 20]),
                ],
                ..Panel::default()
            })
            .collect();
        Some(Figure::Chart(ChartFigure {
            name: "novelty_feature_space".into(),
            title:
                "Feature space (PCA of the training data): training vectors, the chosen queries' cells, K-means centres"
                    .into(),
            panels,
            columns: 2,
        }))
    }
}

impl PoolScore for Novelty {
    fn name(&self) -> &'static str {
        "novelty"
    }

    fn prepare(&mut self, ctx: &QueryContext<'_, Navigation>, rng: &mut StreamRng) -> Result<(), PluginError> {
        self.map = Some(self.novelty_map(ctx.view, ctx.model, rng)?);
        Ok(())
    }

    fn score(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        pool: &[PathQuery],
        _rng: &mut StreamRng,
    ) -> Result<Vec<f64>, PluginError> {
        let (novelty, _) = self.map.as_ref().ok_or_else(|| PluginError::failed("novelty", "scored before prepare"))?;
        let Scored { scores, plans } = candidates::score(ctx.view, ctx.model, pool, novelty, &self.params.along);
        self.plans = plans;
        Ok(scores)
    }

    fn chosen(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        _pool: &[PathQuery],
        chosen: &[usize],
        rng: &mut StreamRng,
    ) {
        let Some((novelty, fit)) = self.map.take() else { return };
        let chosen_paths = pool::chosen_paths(&std::mem::take(&mut self.plans), chosen);
        let scaling = self.scaling(ctx.view);
        let scatter = self.scatter(ctx.view, &scaling, &fit, &chosen_paths, rng);
        let imagery = maps::paths_over_imagery(
            "novelty_queries",
            "Queries chosen by novelty over the imagery",
            ctx.view,
            ctx.data,
            chosen_paths.clone(),
        );
        let training = ctx.data.clone();
        self.last = Some(LastRound { shape: ctx.view.shape(), novelty, chosen_paths, training, imagery, scatter });
    }

    fn figures(&self) -> Vec<Figure> {
        let Some(l) = &self.last else { return Vec::new() };
        let map = maps::scalar(
            "novelty_map",
            "Novelty of every cell (density of the training features)",
            l.shape,
            l.novelty.clone(),
            ColorMap::Viridis,
            false,
            "novelty",
        );
        let mut figs = vec![maps::training_and_chosen(map, &l.training, &l.chosen_paths), l.imagery.clone()];
        figs.extend(l.scatter.clone());
        figs
    }
}

/// Registers `novelty`.
pub fn register(registry: &mut Registry) -> Result<(), alfd_framework::error::RegistryError> {
    registry.domain_mut::<alfd_nav::Navigation>()?.strategies.add_staged(
        "novelty",
        "pairs whose paths cross terrain unlike the training data (PCA + K-means density)",
        |p: NoveltyParams, ctx| {
            // the density table is prepared once, with the strategy's
            let key = ctx.key_of("density");
            let density = ctx.registry.densities.prepare(&p.density, ctx.registry, &key)?;
            Ok(Box::new(move |ctx| {
                let scorer = Novelty::new(p.clone(), density.build(ctx.registry)?)
                    .map_err(|e| ConfigError::from_param(ctx.key, e))?
                    .with_density_key(density.key().to_string());
                let pool = Pool::new(p.pool.clone(), scorer).map_err(|e| ConfigError::from_param(ctx.key, e))?;
                Ok(Box::new(pool) as Box<dyn QueryStrategy<alfd_nav::Navigation>>)
            }))
        },
    )
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::candidates::{AlongPlans, Candidates, Hypothesis};
    use alfd_nav::test_utils::{ConstantLearner, PlanningOracle, two_terrain_cost, two_terrain_scene};

    /// Novelty = squared distance to the nearest fitted vector's first two
    /// features, on distinct fitted values: a tiny exact density for tests.
    pub(crate) struct NearestValue(pub Vec<(f32, f32)>);
    impl DensityModel for NearestValue {
        fn name(&self) -> &'static str {
            "nearest-value"
        }
        fn fit(&mut self, s: Samples<'_>, _rng: &mut StreamRng) -> Result<(), PluginError> {
            self.0 = (0..s.len()).map(|i| (s.row(i)[0], s.row(i)[1])).collect();
            self.0.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
            self.0.dedup();
            Ok(())
        }
        fn score(&self, x: &[f32]) -> f64 {
            self.0
                .iter()
                .map(|&(a, b)| f64::from((x[0] - a).powi(2) + (x[1] - b).powi(2)))
                .fold(f64::INFINITY, f64::min)
        }
    }

    #[test]
    fn novelty_is_high_on_unseen_terrain_and_queries_go_there() {
        // Train only on the road rows: grass is novel.
        let scene = two_terrain_scene(Shape::new(24, 24));
        let oracle = PlanningOracle::new(two_terrain_cost(&scene));
        let mut data = NavDataset::default();
        let q = PathQuery::new(Cell::new(0, 0), Cell::new(0, 23));
        data.push(q, oracle.answer(&q, &mut stream(0, "o", 0)).unwrap());
        let learner = ConstantLearner(1.0);
        let model = learner.fit(&scene.view, &data, &mut stream(0, "f", 0)).unwrap();
        let ctx =
            QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let params = NoveltyParams {
            pool: Candidates { candidates: 60, starts: 6, selection: SelectionRule::Greedy, ..Default::default() },
            along: AlongPlans { hypotheses: vec![Hypothesis::Current], ..Default::default() },
            ..Default::default()
        };
        let mut s = Novelty::strategy(params, Box::new(NearestValue(Vec::new()))).unwrap();
        let chosen = s.select(&ctx, 3, &mut stream(2, "s", 0)).unwrap();
        let (nov, _) = s.scorer_mut().novelty_map(&scene.view, &model, &mut stream(3, "s", 0)).unwrap();
        let classes = &scene.truth.classes.as_ref().unwrap().classes;
        let mean_of = |k: u8| {
            let v: Vec<f64> = classes.as_slice().iter().zip(&nov).filter(|(c, _)| **c == k).map(|(_, n)| *n).collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        assert!(mean_of(1) > mean_of(0) + 0.5, "grass {} vs road {}", mean_of(1), mean_of(0));
        assert_eq!(chosen.len(), 3);
        assert_eq!(s.figures().len(), 2, "novelty map and chosen paths (the test density has no projection)");
    }

    #[test]
    fn issue_15_density_error_names_the_key_and_the_data() {
        // the two-terrain world has 2 distinct feature vectors: 4 clusters cannot fit
        let mut registry = Registry::new();
        registry.add_domain(Navigation::domain_plugins(Default::default(), "dijkstra")).unwrap();
        registry.add_domain(alfd_skill::Skill::domain_plugins(Default::default())).unwrap();
        crate::register(&mut registry).unwrap();
        let spec = alfd_framework::config::PluginSpec::from_table(
            toml::from_str("kind = 'novelty'\ncandidates = 20\nstarts = 4\ndensity = { kind = 'pca-kmeans', dims = 2, clusters = 4 }")
                .unwrap(),
        );
        let mut s =
            registry.domain::<Navigation>().unwrap().strategies.build(&spec, &registry, "arms[1].strategy").unwrap();
        let scene = two_terrain_scene(Shape::new(16, 16));
        let data = NavDataset::default();
        let learner = ConstantLearner(1.0);
        let model = learner.fit(&scene.view, &data, &mut stream(0, "f", 0)).unwrap();
        let ctx =
            QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let e = s.select(&ctx, 2, &mut stream(1, "s", 0)).unwrap_err().to_string();
        assert!(e.starts_with("arms[1].strategy.density: pca-kmeans: clusters = 4"), "{e}");
        assert!(e.contains("fitted on 256 random map cells (seed_cells"), "{e}");
    }

    /// Times the `counted` density's params were parsed and validated.
    static DENSITY_PARSES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

    alfd_framework::params! {
        #[derive(Debug, Clone, PartialEq)]
        struct CountedParams {
            /// unused
            level: f64 = 0.0,
        }
    }
    impl alfd_framework::params::Params for CountedParams {
        fn validate(&self) -> Result<(), ParamError> {
            DENSITY_PARSES.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            Ok(())
        }
    }

    #[test]
    fn issue_14_the_nested_density_table_is_parsed_once_per_prepared_strategy() {
        use std::sync::atomic::Ordering::SeqCst;
        let mut registry = Registry::new();
        registry.add_domain(Navigation::domain_plugins(Default::default(), "dijkstra")).unwrap();
        registry.add_domain(alfd_skill::Skill::domain_plugins(Default::default())).unwrap();
        crate::register(&mut registry).unwrap();
        registry
            .densities
            .add("counted", "counts its parses", |_: CountedParams, _| Ok(Box::new(NearestValue(vec![(0.0, 0.0)]))))
            .unwrap();
        let spec = alfd_framework::config::PluginSpec::from_table(
            toml::from_str("kind = 'novelty'\ndensity = { kind = 'counted' }").unwrap(),
        );
        let strategies = &registry.domain::<Navigation>().unwrap().strategies;
        let before = DENSITY_PARSES.load(SeqCst);
        let prepared = strategies.prepare(&spec, &registry, "arms[0].strategy").unwrap();
        for _ in 0..4 {
            prepared.build(&registry).unwrap();
        }
        assert_eq!(DENSITY_PARSES.load(SeqCst) - before, 1, "one parse for one prepared table and four strategies");
        strategies.build(&spec, &registry, "arms[0].strategy").unwrap();
        assert_eq!(DENSITY_PARSES.load(SeqCst) - before, 2, "a one-off build parses again");
    }

    #[test]
    fn same_seed_same_queries() {
        let scene = two_terrain_scene(Shape::new(16, 16));
        let data = NavDataset::default();
        let learner = ConstantLearner(1.0);
        let model = learner.fit(&scene.view, &data, &mut stream(0, "f", 0)).unwrap();
        let ctx =
            QueryContext { view: &*scene.view, data: &data, model: &model, learner: &learner, round: 1, pool: &[] };
        let run = |seed| {
            let pool = Candidates { candidates: 20, starts: 4, ..Default::default() };
            let p = NoveltyParams { pool, seed_cells: 50, ..Default::default() };
            Novelty::strategy(p, Box::new(NearestValue(Vec::new())))
                .unwrap()
                .select(&ctx, 4, &mut stream(seed, "s", 0))
                .unwrap()
        };
        assert_eq!(run(1), run(1));
    }
}
