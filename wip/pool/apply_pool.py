import re,shutil
def edit(p, pairs):
    s=open(p).read()
    for a,b in pairs:
        if a not in s: raise SystemExit(f"{p}: missing {a[:90]!r}")
        s=s.replace(a,b,1)
    open(p,'w').write(s)
R='/work/wt/pool/'
shutil.copy('/tmp/pool/new/pool.rs', R+'strategies/src/pool.rs')
edit(R+'strategies/src/lib.rs',[
("pub mod plan_divergence;\n","pub mod plan_divergence;\npub mod pool;\n"),
("//! * [`candidates`], [`committee`], [`maps`], [`scaling`] — what the pool-based strategies share.",
 "//! * [`pool`], [`candidates`], [`committee`], [`maps`], [`scaling`] — what the pool-based strategies share\n//!   (a pool strategy writes only its `score`: [`pool::PoolScore`])."),
])
# candidates::score takes a slice, returns scores and plans
edit(R+'strategies/src/candidates.rs',[
("""/// Scored candidates.
#[derive(Debug, Clone)]
pub struct Scored {
    /// The candidate pairs.
    pub queries: Vec<PathQuery>,
    /// One score""","""/// Scored candidates.
#[derive(Debug, Clone)]
pub struct Scored {
    /// One score"""),
("""    queries: Vec<PathQuery>,
    cell_scores: &[f64],
    spec: &AlongPlans,
) -> Scored {""","""    queries: &[PathQuery],
    cell_scores: &[f64],
    spec: &AlongPlans,
) -> Scored {"""),
("""    let current = plan_all(view, &model.cost, &queries);""","""    let current = plan_all(view, &model.cost, queries);"""),
("""                owned = plan_all(view, &model.initial, &queries);""","""                owned = plan_all(view, &model.initial, queries);"""),
("""    Scored { queries, scores, plans: current }""","""    Scored { scores, plans: current }"""),
("""        let s = score(&scene.view, &model, q.clone(), &cells, &sp);""","""        let s = score(&scene.view, &model, &q, &cells, &sp);"""),
("""        let s = score(&scene.view, &model, q, &cells, &sp);""","""        let s = score(&scene.view, &model, &q, &cells, &sp);"""),
])
edit(R+'strategies/benches/novelty_scoring.rs',[("candidates::score(&scene.view, &model, pool.clone(), &cell_scores, &along)","candidates::score(&scene.view, &model, &pool, &cell_scores, &along)")])

# novelty
p=R+'strategies/src/novelty/mod.rs'
edit(p,[
("""use crate::candidates::{self, Scored};
use crate::maps;
""","""use crate::candidates::{self, Scored};
use crate::maps;
use crate::pool::{Pool, PoolScore};
"""),
("""/// The novelty strategy.
pub struct Novelty {
    params: NoveltyParams,
    density: Box<dyn DensityModel>,
    /// The scaling of the raster it was computed for (the view is the same every round).
    scaling: Option<(Arc<FeatureRaster>, Arc<BandScaling>)>,
    last: Option<LastRound>,
}""","""/// The novelty scorer; [`Novelty::strategy`] is the strategy (it over its candidate pool).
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
}"""),
("""        params.validate()?;
        Ok(Self { params, density, scaling: None, last: None })
    }
""","""        params.validate()?;
        Ok(Self { params, density, scaling: None, map: None, plans: Vec::new(), last: None })
    }

    /// The novelty strategy: a novelty scorer over its candidate pool.
    pub fn strategy(params: NoveltyParams, density: Box<dyn DensityModel>) -> Result<Pool<Self>, ParamError> {
        let candidates = params.pool.clone();
        Pool::new(candidates, Self::new(params, density)?)
    }
"""),
])
s=open(p).read()
a=s.index('impl QueryStrategy<Navigation> for Novelty {')
b=s.index('    fn figures(&self) -> Vec<Figure> {',a)
s=s[:a]+'''impl PoolScore for Novelty {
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

    fn chosen(&mut self, ctx: &QueryContext<'_, Navigation>, _pool: &[PathQuery], chosen: &[usize], rng: &mut StreamRng) {
        let Some((novelty, fit)) = self.map.take() else { return };
        let plans = std::mem::take(&mut self.plans);
        let chosen_paths: Vec<Vec<Cell>> =
            chosen.iter().filter_map(|&i| plans[i].as_ref().map(|p| p.path.clone())).collect();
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

'''+s[b:]
s=s.replace("""            Ok(Box::new(Novelty::new(p, density).map_err(|e| ConfigError::from_param(ctx.key, e))?))""","""            Ok(Box::new(Novelty::strategy(p, density).map_err(|e| ConfigError::from_param(ctx.key, e))?))""")
s=s.replace("""        let mut s = Novelty::new(params, Box::new(NearestValue(Vec::new()))).unwrap();
        let chosen = s.select(&ctx, 3, &mut stream(2, "s", 0)).unwrap();
        let (nov, _) = s.novelty_map(&scene.view, &model, &mut stream(3, "s", 0)).unwrap();""","""        let mut s = Novelty::strategy(params, Box::new(NearestValue(Vec::new()))).unwrap();
        let chosen = s.select(&ctx, 3, &mut stream(2, "s", 0)).unwrap();
        let (nov, _) = s.scorer_mut().novelty_map(&scene.view, &model, &mut stream(3, "s", 0)).unwrap();""")
s=s.replace("""            Novelty::new(p, Box::new(NearestValue(Vec::new())))
                .unwrap()""","""            Novelty::strategy(p, Box::new(NearestValue(Vec::new())))
                .unwrap()""")
s=s.replace("use alfd_framework::figure::{ChartFigure, ColorMap, Figure, Panel, Series};","use alfd_framework::figure::{ChartFigure, ColorMap, Figure, Panel, Series};\nuse alfd_framework::planner::Plan;")
open(p,'w').write(s)

# qbb
p=R+'strategies/src/qbb/mod.rs'
s=open(p).read()
s=s.replace("""use crate::maps;
use alfd_framework::figure::{ColorMap, Figure};
use alfd_framework::prelude::*;""","""use crate::maps;
use crate::pool::{Pool, PoolScore};
use alfd_framework::figure::{ColorMap, Figure};
use alfd_framework::planner::Plan;
use alfd_framework::prelude::*;""",1)
s=s.replace("""/// The query-by-bagging strategy.
pub struct QueryByBagging {
    params: QbbParams,
    last: Option<LastRound>,
}""","""/// The query-by-bagging scorer; [`QueryByBagging::strategy`] is the strategy.
pub struct QueryByBagging {
    params: QbbParams,
    /// This round's committee variance per cell (from `prepare` to `chosen`).
    variance: Option<Vec<f64>>,
    /// This round's candidates' plans under the current cost (from `score` to `chosen`).
    plans: Vec<Option<Plan>>,
    last: Option<LastRound>,
}""",1)
s=s.replace("""        params.validate()?;
        Ok(Self { params, last: None })
    }
""","""        params.validate()?;
        Ok(Self { params, variance: None, plans: Vec::new(), last: None })
    }

    /// The query-by-bagging strategy: the scorer over its candidate pool.
    pub fn strategy(params: QbbParams) -> Result<Pool<Self>, ParamError> {
        let candidates = params.pool.clone();
        Pool::new(candidates, Self::new(params)?)
    }
""",1)
a=s.index('impl QueryStrategy<Navigation> for QueryByBagging {')
b=s.index('    fn figures(&self) -> Vec<Figure> {',a)
s=s[:a]+'''impl PoolScore for QueryByBagging {
    fn name(&self) -> &'static str {
        "qbb"
    }

    fn prepare(&mut self, ctx: &QueryContext<'_, Navigation>, rng: &mut StreamRng) -> Result<(), PluginError> {
        self.variance = Some(self.uncertainty(ctx, rng)?);
        Ok(())
    }

    fn score(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        pool: &[PathQuery],
        _rng: &mut StreamRng,
    ) -> Result<Vec<f64>, PluginError> {
        let var = self.variance.as_ref().ok_or_else(|| PluginError::failed("qbb", "scored before prepare"))?;
        let Scored { scores, plans } = candidates::score(ctx.view, ctx.model, pool, var, &self.params.along);
        self.plans = plans;
        Ok(scores)
    }

    fn chosen(&mut self, ctx: &QueryContext<'_, Navigation>, _pool: &[PathQuery], chosen: &[usize], _rng: &mut StreamRng) {
        let Some(variance) = self.variance.take() else { return };
        let plans = std::mem::take(&mut self.plans);
        let paths: Vec<Vec<Cell>> = chosen.iter().filter_map(|&i| plans[i].as_ref().map(|p| p.path.clone())).collect();
        let imagery = maps::paths_over_imagery(
            "qbb_queries",
            "Queries chosen by query by bagging over the imagery",
            ctx.view,
            ctx.data,
            paths.clone(),
        );
        let training = ctx.data.clone();
        self.last = Some(LastRound { shape: ctx.view.shape(), variance, chosen_paths: paths, training, imagery });
    }

'''+s[b:]
s=s.replace("""        |p: QbbParams, ctx| Ok(Box::new(QueryByBagging::new(p).map_err(|e| ConfigError::from_param(ctx.key, e))?)),""","""        |p: QbbParams, ctx| {
            Ok(Box::new(QueryByBagging::strategy(p).map_err(|e| ConfigError::from_param(ctx.key, e))?))
        },""")
open(p,'w').write(s)

# plan divergence
p=R+'strategies/src/plan_divergence/mod.rs'
s=open(p).read()
s=s.replace("""use crate::maps;
use alfd_framework::figure::{ColorMap, Figure};
use alfd_framework::prelude::*;""","""use crate::maps;
use crate::pool::{Pool, PoolScore};
use alfd_framework::figure::{ColorMap, Figure};
use alfd_framework::planner::Plan;
use alfd_framework::prelude::*;""",1)
s=s.replace("""/// The plan-divergence strategy.
pub struct PlanDivergence {
    params: PlanDivergenceParams,
    last: Option<LastRound>,
}""","""/// The plan-divergence scorer; [`PlanDivergence::strategy`] is the strategy.
pub struct PlanDivergence {
    params: PlanDivergenceParams,
    /// This round's lower and upper bound costmaps (from `prepare` to `chosen`).
    round_bounds: Option<(CostGrid, CostGrid)>,
    /// This round's candidates' plans under the lower and upper bound (from `score` to `chosen`).
    plans: (Vec<Option<Plan>>, Vec<Option<Plan>>),
    last: Option<LastRound>,
}""",1)
s=s.replace("""        params.validate()?;
        Ok(Self { params, last: None })
    }
""","""        params.validate()?;
        Ok(Self { params, round_bounds: None, plans: (Vec::new(), Vec::new()), last: None })
    }

    /// The plan-divergence strategy: the scorer over its candidate pool.
    pub fn strategy(params: PlanDivergenceParams) -> Result<Pool<Self>, ParamError> {
        let candidates = params.pool.clone();
        Pool::new(candidates, Self::new(params)?)
    }
""",1)
a=s.index('impl QueryStrategy<Navigation> for PlanDivergence {')
b=s.index('    fn figures(&self) -> Vec<Figure> {',a)
s=s[:a]+'''impl PoolScore for PlanDivergence {
    fn name(&self) -> &'static str {
        "plan-divergence"
    }

    fn prepare(&mut self, ctx: &QueryContext<'_, Navigation>, rng: &mut StreamRng) -> Result<(), PluginError> {
        let committee = Committee::train(ctx, self.params.bags, rng)?;
        self.round_bounds = Some(self.bounds(&committee)?);
        Ok(())
    }

    fn score(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        pool: &[PathQuery],
        _rng: &mut StreamRng,
    ) -> Result<Vec<f64>, PluginError> {
        let (lo, hi) =
            self.round_bounds.as_ref().ok_or_else(|| PluginError::failed("plan-divergence", "scored before prepare"))?;
        let plans_lo = ctx.view.planner.plan_many(lo, pool);
        let plans_hi = ctx.view.planner.plan_many(hi, pool);
        let scores: Vec<f64> = plans_lo
            .iter()
            .zip(&plans_hi)
            .map(|(a, b)| match (a, b) {
                (Some(a), Some(b)) => divergence(self.params.score, &a.path, &b.path, lo, hi, self.params.tolerance),
                _ => 0.0,
            })
            .collect();
        self.plans = (plans_lo, plans_hi);
        Ok(scores)
    }

    fn chosen(&mut self, _ctx: &QueryContext<'_, Navigation>, _pool: &[PathQuery], chosen: &[usize], _rng: &mut StreamRng) {
        let Some((lo, hi)) = self.round_bounds.take() else { return };
        let (plans_lo, plans_hi) = std::mem::take(&mut self.plans);
        let pick = |plans: &[Option<Plan>]| -> Vec<Vec<Cell>> {
            chosen.iter().filter_map(|&i| plans[i].as_ref().map(|p| p.path.clone())).collect()
        };
        self.last = Some(LastRound {
            lower_paths: pick(&plans_lo),
            upper_paths: pick(&plans_hi),
            lower: Arc::new(lo),
            upper: Arc::new(hi),
        });
    }

'''+s[b:]
s=s.replace("""            Ok(Box::new(PlanDivergence::new(p).map_err(|e| ConfigError::from_param(ctx.key, e))?))""","""            Ok(Box::new(PlanDivergence::strategy(p).map_err(|e| ConfigError::from_param(ctx.key, e))?))""")
s=s.replace("""            let mut s = PlanDivergence::new(p).unwrap();
            let committee = Committee::train(&ctx, 3, &mut stream(1, "c", 0)).unwrap();
            let (lo, hi) = s.bounds(&committee).unwrap();
            assert_eq!(lo, hi);
            let pool = candidates::draw(ctx.view, &s.params.pool, &mut stream(2, "d", 0));""","""            let mut s = PlanDivergence::strategy(p).unwrap();
            let committee = Committee::train(&ctx, 3, &mut stream(1, "c", 0)).unwrap();
            let (lo, hi) = s.scorer().bounds(&committee).unwrap();
            assert_eq!(lo, hi);
            let pool = candidates::draw(ctx.view, s.candidates(), &mut stream(2, "d", 0));""")
open(p,'w').write(s)

# qbb tests
p=R+'strategies/src/qbb/mod.rs'
s=open(p).read()
open(p,'w').write(s)

# example
p=R+'examples/custom_strategy.rs'
s=open(p).read()
a=s.index('alfd::framework::params! {')
b=s.index('/// The built-in registry plus `longest-plan`.')
s=s[:a]+'''/// Asks for the candidate pairs with the longest planned path: only the
/// score is written here; drawing the candidates (the `candidates`, `starts`,
/// `min_separation` and `selection` keys) and choosing the batch come with
/// [`Pool`].
pub struct LongestPlan;

impl PoolScore for LongestPlan {
    fn name(&self) -> &'static str {
        "longest-plan"
    }

    fn score(
        &mut self,
        ctx: &QueryContext<'_, Navigation>,
        pool: &[PathQuery],
        _rng: &mut StreamRng,
    ) -> Result<Vec<f64>, PluginError> {
        let plans = ctx.view.planner.plan_many(&ctx.model.cost, pool);
        Ok(plans.iter().map(|p| p.as_ref().map_or(0.0, |p| p.path.len() as f64)).collect())
    }
}

'''+s[b:]
s=s.replace("""        |p: LongestPlanParams, _| Ok(Box::new(LongestPlan { params: p })),""","""        |p: Candidates, ctx| Ok(Box::new(Pool::new(p, LongestPlan).map_err(|e| ConfigError::from_param(ctx.key, e))?)),""")
s=s.replace("""use alfd::framework::prelude::*;
""","""use alfd::framework::prelude::*;
use alfd::strategies::candidates::Candidates;
use alfd::strategies::pool::{Pool, PoolScore};
""")
open(p,'w').write(s)
edit(R+'src/lib.rs',[("pub use alfd_framework as framework;\n","pub use alfd_framework as framework;\npub use alfd_strategies as strategies;\n")])
edit(R+'examples/custom_strategy.toml',[("kind = \"longest-plan\"\ncandidates = 32\n","kind = \"longest-plan\"\ncandidates = 32\nstarts = 8\nselection = \"greedy\"\n")])
print("applied")
