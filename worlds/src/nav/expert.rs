//! `optimal-expert`: the simulated teacher of the navigation domain
//! (Silver, Bagnell & Stentz, §IV: the demonstrations of their experiments
//! were drawn by a human expert; DESIGN §3 "Expert oracle").
//!
//! The expert holds a hidden true cost and demonstrates the optimal
//! 8-connected path between the queried start and goal under it, planned with
//! the world's planner (`scene.view.planner`).
//!
//! **True cost.** With `source = "classes"`, the cost of a cell is
//! `class_costs[class] × (1 + slope_weight × slope_deg)`: a per-class base
//! cost (road cheapest; water and buildings very expensive) made dearer on
//! slopes. `class_costs` entries given in the config replace the built-in
//! defaults ([`DEFAULT_CLASS_COSTS`]) class by class; every name must be a
//! class of the world. With `source = "raster"`, the world's true-cost
//! raster is used as it is. `"auto"` takes the raster when the world has
//! one, else the classes.
//!
//! **Imperfect expert.** With `noise = σ > 0`, each demonstration is planned
//! on the true cost multiplied by `exp(σ · z)`, where `z` is a smooth random
//! field (fractal value noise with correlation length `noise_scale_m`,
//! standardised to mean 0 and standard deviation 1 over the map), drawn
//! afresh for every demonstration from the oracle's random stream. It models
//! an expert whose judgement of terrain is off by a spatially coherent factor
//! (median factor 1; σ = 0.3 means about ±35% at one standard deviation).
//! The path is still a valid 8-connected path from start to goal, and
//! optimal for that demonstration's perceived cost. `noise = 0` (the
//! default) is a perfect expert. [`Oracle::reference`] always returns the
//! noise-free true cost.

use crate::nav::noise::{self, fbm};
use alfd_framework::error::{ConfigError, Error, ParamError, PluginError};
use alfd_framework::evaluator::Execution;
use alfd_framework::oracle::{Oracle, OracleFactory};
use alfd_framework::params::{Params, check};
use alfd_framework::rng::StreamRng;
use alfd_framework::world::Scene;
use alfd_nav::grid::{CostGrid, Shape};
use alfd_nav::planner::Planner;
use alfd_nav::{Demonstration, NavTruth, Navigation, PathQuery};
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;

/// Built-in base costs of the `synthetic-terrain` classes (relative to road = 1).
pub const DEFAULT_CLASS_COSTS: [(&str, f64); 10] = [
    ("road", 1.0),
    ("short_grass", 2.0),
    ("sand", 3.0),
    ("burned", 3.0),
    ("tall_grass", 4.0),
    ("bushes", 8.0),
    ("deciduous_trees", 12.0),
    ("conifer_trees", 16.0),
    ("water", 200.0),
    ("building", 400.0),
];

/// Where the expert's true cost comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CostSource {
    /// The world's true-cost raster when it has one, else the class table.
    #[default]
    Auto,
    /// The class table and the slope.
    Classes,
    /// The world's true-cost raster.
    Raster,
}

alfd_framework::params! {
    /// Parameters of `optimal-expert`.
    #[derive(Debug, Clone, PartialEq)]
    pub struct OptimalExpertParams {
        /// true cost from "classes" (class table + slope), "raster" (the world's true cost) or "auto"
        pub source: CostSource = CostSource::Auto,
        /// table class name -> base cost (> 0); given entries replace the defaults, names must exist
        pub class_costs: BTreeMap<String, f64> = DEFAULT_CLASS_COSTS.iter().map(|&(k, v)| (k.to_string(), v)).collect(),
        /// cost factor per degree of slope: cost = class_cost * (1 + slope_weight * slope_deg), >= 0
        pub slope_weight: f64 = 0.03,
        /// std of the smooth log-normal cost multiplier drawn per demonstration, 0..=5 (0 = perfect)
        pub noise: f64 = 0.0,
        /// correlation length of the cost noise field in metres (> 0)
        pub noise_scale_m: f64 = 150.0,
        /// permission questions (stream design): the expert lets the robot execute its plan when its true-cost regret is at most this, >= 0
        pub permit_regret: f64 = 0.1,
    }
}

impl Params for OptimalExpertParams {
    fn validate(&self) -> Result<(), ParamError> {
        for (k, &v) in &self.class_costs {
            check::positive(&format!("class_costs.{k}"), v)?;
        }
        check::non_negative("slope_weight", self.slope_weight)?;
        check::in_range("noise", self.noise, 0.0, 5.0)?;
        check::positive("noise_scale_m", self.noise_scale_m)?;
        check::non_negative("permit_regret", self.permit_regret)
    }
}

/// Builds an [`OptimalExpert`] for each world.
#[derive(Debug, Clone)]
pub struct OptimalExpertFactory {
    params: OptimalExpertParams,
}

impl OptimalExpertFactory {
    /// A factory with validated `params`.
    pub fn new(params: OptimalExpertParams) -> Self {
        Self { params }
    }
}

impl OracleFactory<Navigation> for OptimalExpertFactory {
    fn make(&self, scene: &Scene<Navigation>) -> Result<Box<dyn Oracle<Navigation>>, Error> {
        Ok(Box::new(OptimalExpert::new(scene, &self.params)?))
    }
}

/// The hidden true cost of `truth` under `params` (see the module docs).
pub fn true_cost(truth: &NavTruth, shape: Shape, params: &OptimalExpertParams) -> Result<CostGrid, Error> {
    let from_raster = match params.source {
        CostSource::Raster => true,
        CostSource::Classes => false,
        CostSource::Auto => truth.true_cost.is_some(),
    };
    if from_raster {
        let t = truth.true_cost.as_ref().ok_or_else(|| {
            PluginError::precondition("optimal-expert", "source = \"raster\" needs a world with a true-cost raster")
        })?;
        if t.shape() != shape {
            return Err(
                PluginError::failed("optimal-expert", "the true-cost raster does not match the features").into()
            );
        }
        return Ok(CostGrid::clone(t));
    }
    let classes = truth.classes.as_ref().ok_or_else(|| {
        PluginError::precondition(
            "optimal-expert",
            "source = \"classes\" needs a world with terrain classes (or a true-cost raster with source = \"raster\")",
        )
    })?;
    if classes.classes.shape() != shape {
        return Err(PluginError::failed("optimal-expert", "the class map does not match the features").into());
    }
    for k in params.class_costs.keys() {
        if !classes.names.iter().any(|n| n == k) {
            return Err(ConfigError::InvalidValue {
                key: format!("oracle.class_costs.{k}"),
                value: format!("\"{k}\""),
                allowed: format!("a class of the world: {}", classes.names.join(", ")),
            }
            .into());
        }
    }
    let mut table = Vec::with_capacity(classes.names.len());
    for name in &classes.names {
        let c = params
            .class_costs
            .get(name)
            .copied()
            .or_else(|| DEFAULT_CLASS_COSTS.iter().find(|(n, _)| n == name).map(|&(_, v)| v))
            .ok_or_else(|| ConfigError::InvalidValue {
                key: format!("oracle.class_costs.{name}"),
                value: "missing".into(),
                allowed: format!("a cost (> 0) for every class of the world: {}", classes.names.join(", ")),
            })?;
        table.push(c);
    }
    let slope = truth.slope_deg.as_ref().filter(|s| s.shape() == shape);
    let w = params.slope_weight;
    let ks = classes.classes.as_slice();
    let costs: Vec<f64> = match slope {
        Some(s) => ks
            .par_iter()
            .zip(s.as_slice().par_iter())
            .map(|(&k, &sl)| table.get(k as usize).copied().unwrap_or(f64::NAN) * (1.0 + w * f64::from(sl.max(0.0))))
            .collect(),
        None => ks.par_iter().map(|&k| table.get(k as usize).copied().unwrap_or(f64::NAN)).collect(),
    };
    CostGrid::new(shape, costs)
        .map_err(|e| PluginError::failed("optimal-expert", format!("class codes outside the class list: {e}")).into())
}

/// The simulated expert of one world.
pub struct OptimalExpert {
    cost: CostGrid,
    planner: Arc<dyn Planner>,
    noise: f64,
    noise_scale_cells: f64,
    permit_regret: f64,
}

impl OptimalExpert {
    /// The expert of `scene` (computes the true cost).
    pub fn new(scene: &Scene<Navigation>, params: &OptimalExpertParams) -> Result<Self, Error> {
        let shape = scene.view.shape();
        let cost = true_cost(&scene.truth, shape, params)?;
        Ok(Self {
            cost,
            planner: Arc::clone(&scene.view.planner),
            noise: params.noise,
            noise_scale_cells: (params.noise_scale_m / scene.view.cell_size_m).max(2.0),
            permit_regret: params.permit_regret,
        })
    }

    /// The cost one demonstration is planned on: the true cost times a
    /// smooth log-normal field drawn from `rng` (the true cost when noise is 0).
    pub fn perceived_cost(&self, rng: &mut StreamRng) -> Result<Option<CostGrid>, PluginError> {
        if self.noise <= 0.0 {
            return Ok(None);
        }
        let seed: u64 = rng.r#gen();
        let shape = self.cost.shape();
        let z = fbm(shape, noise::key(seed, "expert/noise"), self.noise_scale_cells, 4, 0.5);
        // Standardise with a fixed-order reduction (row sums in order).
        let n = z.len() as f64;
        let sums: Vec<(f64, f64)> = z
            .par_chunks(shape.cols)
            .map(|row| row.iter().fold((0.0, 0.0), |(a, b), &v| (a + f64::from(v), b + f64::from(v) * f64::from(v))))
            .collect();
        let (s1, s2) = sums.iter().fold((0.0, 0.0), |(a, b), &(x, y)| (a + x, b + y));
        let mean = s1 / n;
        let sd = (s2 / n - mean * mean).max(1e-12).sqrt();
        let sigma = self.noise;
        let costs: Vec<f64> = self
            .cost
            .as_slice()
            .par_iter()
            .zip(z.par_iter())
            .map(|(&c, &v)| c * (sigma * (f64::from(v) - mean) / sd).exp())
            .collect();
        CostGrid::new(shape, costs).map(Some).map_err(|e| PluginError::failed("optimal-expert", e.to_string()))
    }
}

impl Oracle<Navigation> for OptimalExpert {
    fn name(&self) -> &'static str {
        "optimal-expert"
    }

    fn answer(&self, q: &PathQuery, rng: &mut StreamRng) -> Result<Demonstration, PluginError> {
        let shape = self.cost.shape();
        if !shape.contains(q.start) || !shape.contains(q.goal) {
            return Err(PluginError::failed(
                "optimal-expert",
                format!("query {q:?} lies outside the {}x{} grid", shape.rows, shape.cols),
            ));
        }
        let perceived = self.perceived_cost(rng)?;
        let cost = perceived.as_ref().unwrap_or(&self.cost);
        let plan = self.planner.plan(cost, q.start, q.goal).ok_or_else(|| {
            PluginError::failed("optimal-expert", format!("planner {} found no path for {q:?}", self.planner.name()))
        })?;
        Ok(Demonstration { query: *q, path: plan.path })
    }

    /// Permits the plan when its true-cost regret is at most `permit_regret`
    /// (judged on the noise-free true cost: the expert's noise models how
    /// it draws paths, not how it reads a drawn one).
    fn permit(&self, _query: &PathQuery, execution: &Execution) -> Option<bool> {
        Some(execution.regret <= self.permit_regret)
    }

    fn answer_many(&self, queries: &[PathQuery], rngs: &mut [StreamRng]) -> Result<Vec<Demonstration>, PluginError> {
        if self.noise > 0.0 {
            return queries.par_iter().zip(rngs.par_iter_mut()).map(|(q, rng)| self.answer(q, rng)).collect();
        }
        // Noise-free: every answer is an optimal path under the true cost,
        // and the planner shares one search between pairs with one start.
        let shape = self.cost.shape();
        if let Some(q) = queries.iter().find(|q| !shape.contains(q.start) || !shape.contains(q.goal)) {
            return Err(PluginError::failed(
                "optimal-expert",
                format!("query {q:?} lies outside the {}x{} grid", shape.rows, shape.cols),
            ));
        }
        self.planner
            .plan_many(&self.cost, queries)
            .into_iter()
            .zip(queries)
            .map(|(plan, q)| {
                let plan = plan.ok_or_else(|| {
                    PluginError::failed(
                        "optimal-expert",
                        format!("planner {} found no path for {q:?}", self.planner.name()),
                    )
                })?;
                Ok(Demonstration { query: *q, path: plan.path })
            })
            .collect()
    }

    fn reference(&self) -> Option<&CostGrid> {
        Some(&self.cost)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::synthetic::{SyntheticTerrain, SyntheticTerrainParams};
    use alfd_framework::rng::stream;
    use alfd_nav::grid::Cell;
    use alfd_nav::test_utils::{SimpleDijkstra, two_terrain_scene};

    fn terrain(size: usize, seed: u64) -> Scene<Navigation> {
        SyntheticTerrain::new(SyntheticTerrainParams { size, ..Default::default() })
            .scene(Arc::new(SimpleDijkstra), seed)
            .unwrap()
    }

    fn is_valid_path(p: &[Cell], q: &PathQuery, s: Shape) -> bool {
        p.first() == Some(&q.start)
            && p.last() == Some(&q.goal)
            && p.iter().all(|&c| s.contains(c))
            && p.windows(2).all(|w| w[0].chebyshev(w[1]) == 1)
    }

    #[test]
    fn true_cost_follows_the_class_table_and_slope() {
        let scene = terrain(64, 1);
        let p = OptimalExpertParams::default();
        let cost = true_cost(&scene.truth, scene.view.shape(), &p).unwrap();
        let cm = scene.truth.classes.as_ref().unwrap();
        let slope = scene.truth.slope_deg.as_ref().unwrap();
        for i in (0..cost.as_slice().len()).step_by(97) {
            let name = &cm.names[cm.classes.as_slice()[i] as usize];
            let base = DEFAULT_CLASS_COSTS.iter().find(|(n, _)| n == name).unwrap().1;
            let want = base * (1.0 + 0.03 * f64::from(slope.as_slice()[i]));
            assert!((cost.as_slice()[i] - want).abs() < 1e-9 * want);
        }
        // a partial table overrides one class and keeps the rest
        let mut p2 = p.clone();
        p2.class_costs = [("road".to_string(), 5.0)].into_iter().collect();
        p2.slope_weight = 0.0;
        let c2 = true_cost(&scene.truth, scene.view.shape(), &p2).unwrap();
        for (k, &c) in cm.classes.as_slice().iter().zip(c2.as_slice()) {
            let name = cm.names[*k as usize].as_str();
            let want =
                if name == "road" { 5.0 } else { DEFAULT_CLASS_COSTS.iter().find(|(n, _)| *n == name).unwrap().1 };
            assert_eq!(c, want);
        }
    }

    #[test]
    fn unknown_class_and_missing_sources_are_errors() {
        let scene = terrain(64, 1);
        let mut p = OptimalExpertParams::default();
        p.class_costs.insert("gras".into(), 2.0);
        let e = true_cost(&scene.truth, scene.view.shape(), &p).unwrap_err();
        assert!(
            matches!(e, Error::Config(ConfigError::InvalidValue { ref key, .. }) if key == "oracle.class_costs.gras")
        );
        let p = OptimalExpertParams { source: CostSource::Raster, ..Default::default() };
        let e = true_cost(&scene.truth, scene.view.shape(), &p).unwrap_err();
        assert!(matches!(e, Error::Plugin(PluginError::Precondition { .. })));
        let bare = NavTruth::default();
        assert!(true_cost(&bare, scene.view.shape(), &OptimalExpertParams::default()).is_err());
    }

    #[test]
    fn raster_source_uses_the_given_cost() {
        let two = two_terrain_scene(Shape::new(10, 12));
        let given = CostGrid::new(two.view.shape(), (0..120).map(|i| 1.0 + f64::from(i)).collect()).unwrap();
        let truth = NavTruth { true_cost: Some(Arc::new(given.clone())), ..NavTruth::clone(&two.truth) };
        let c = true_cost(&truth, two.view.shape(), &OptimalExpertParams::default()).unwrap();
        assert_eq!(c, given);
        let classes =
            OptimalExpertParams { source: CostSource::Classes, class_costs: BTreeMap::new(), ..Default::default() };
        // the two-terrain classes (road, grass) have no default for "grass"
        assert!(true_cost(&truth, two.view.shape(), &classes).is_err());
    }

    #[test]
    fn perfect_expert_is_optimal_and_reference_is_the_true_cost() {
        let scene = terrain(96, 4);
        let p = OptimalExpertParams::default();
        let expert = OptimalExpert::new(&scene, &p).unwrap();
        let truth = true_cost(&scene.truth, scene.view.shape(), &p).unwrap();
        assert_eq!(expert.reference(), Some(&truth));
        let mut rng = stream(3, "q", 0);
        for _ in 0..6 {
            let q = scene.view.random_query(30, &mut rng);
            let demo = expert.answer(&q, &mut rng).unwrap();
            assert!(is_valid_path(&demo.path, &q, scene.view.shape()));
            let best = SimpleDijkstra.plan(&truth, q.start, q.goal).unwrap();
            let got = truth.path_cost(&demo.path);
            assert!((got - best.cost).abs() <= 1e-9 * best.cost, "{got} vs {}", best.cost);
        }
    }

    #[test]
    fn noisy_expert_gives_valid_suboptimal_varied_paths() {
        let scene = terrain(96, 4);
        let p = OptimalExpertParams { noise: 0.8, noise_scale_m: 60.0, ..Default::default() };
        let expert = OptimalExpert::new(&scene, &p).unwrap();
        let truth = expert.reference().unwrap().clone();
        let mut rng = stream(5, "q", 0);
        let mut worse = 0;
        let n = 8;
        for _ in 0..n {
            let q = scene.view.random_query(40, &mut rng);
            let demo = expert.answer(&q, &mut rng).unwrap();
            assert!(is_valid_path(&demo.path, &q, scene.view.shape()));
            let best = SimpleDijkstra.plan(&truth, q.start, q.goal).unwrap().cost;
            let got = truth.path_cost(&demo.path);
            assert!(got >= best * (1.0 - 1e-12));
            if got > best * (1.0 + 1e-6) {
                worse += 1;
            }
        }
        assert!(worse >= n / 2, "only {worse} of {n} noisy demonstrations differ from the optimum");
        // two demonstrations of one query differ (fresh noise each time); same stream → same path
        let q = PathQuery::new(Cell::new(5, 5), Cell::new(90, 88));
        let a = expert.answer(&q, &mut stream(1, "a", 0)).unwrap();
        let b = expert.answer(&q, &mut stream(1, "a", 1)).unwrap();
        let a2 = expert.answer(&q, &mut stream(1, "a", 0)).unwrap();
        assert_ne!(a.path, b.path);
        assert_eq!(a.path, a2.path);
    }

    #[test]
    fn rejects_queries_outside_and_bad_params() {
        let scene = terrain(64, 2);
        let expert = OptimalExpert::new(&scene, &OptimalExpertParams::default()).unwrap();
        let q = PathQuery::new(Cell::new(0, 0), Cell::new(64, 3));
        assert!(expert.answer(&q, &mut stream(0, "x", 0)).is_err());
        let d = OptimalExpertParams::default;
        let bad = |p: OptimalExpertParams| p.validate().unwrap_err().field;
        let e = toml::from_str::<OptimalExpertParams>("source = \"file\"").unwrap_err();
        assert_eq!(e.message(), "source: unknown variant `file`, expected one of `auto`, `classes`, `raster`");
        assert_eq!(bad(OptimalExpertParams { noise: f64::NAN, ..d() }), "noise");
        assert_eq!(bad(OptimalExpertParams { slope_weight: -1.0, ..d() }), "slope_weight");
        assert_eq!(bad(OptimalExpertParams { noise_scale_m: 0.0, ..d() }), "noise_scale_m");
        let mut p = d();
        p.class_costs.insert("road".into(), 0.0);
        assert_eq!(bad(p), "class_costs.road");
    }

    #[test]
    fn answer_many_gives_answers_answer_could_give() {
        let scene = terrain(64, 4);
        let view = &scene.view;
        let mut rng = stream(9, "q", 0);
        let start = view.random_query(20, &mut rng).start;
        let mut queries: Vec<PathQuery> = (0..6).map(|_| view.random_goal(start, 20, &mut rng)).collect();
        queries.push(view.random_query(20, &mut rng));
        for noise in [0.0, 0.4] {
            let expert = OptimalExpert::new(&scene, &OptimalExpertParams { noise, ..Default::default() }).unwrap();
            let mut rngs: Vec<StreamRng> = (0..queries.len()).map(|i| stream(3, "v", i as u64)).collect();
            let many = expert.answer_many(&queries, &mut rngs).unwrap();
            for (i, (q, d)) in queries.iter().zip(&many).enumerate() {
                let one = expert.answer(q, &mut stream(3, "v", i as u64)).unwrap();
                assert!(is_valid_path(&d.path, q, view.shape()));
                if noise == 0.0 {
                    // both optimal under the true cost (ties may pick different paths)
                    let (a, b) = (expert.cost.path_cost(&d.path), expert.cost.path_cost(&one.path));
                    assert!((a - b).abs() <= 1e-9 * b, "{a} vs {b}");
                } else {
                    assert_eq!(d, &one, "a noisy expert answers each pair on its own");
                }
            }
        }
        let outside = [PathQuery::new(Cell::new(0, 0), Cell::new(64, 0))];
        let expert = OptimalExpert::new(&scene, &OptimalExpertParams::default()).unwrap();
        assert!(expert.answer_many(&outside, &mut [stream(1, "v", 0)]).is_err());
    }
}
