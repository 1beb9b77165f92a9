//! A third domain, written entirely in a user's crate: active regression on a line.
//!
//! The world is a hidden wave `f` on `[0, 1]` (a sum of a few random
//! sines); a query asks for a reading at a point `x`; the answer is
//! `f(x)` plus Gaussian noise. The learner is a Nadaraya–Watson kernel
//! smoother; the metric is the RMSE against `f` on an evenly spaced grid.
//! Two strategies compete: `random` (uniform points) and `farthest-point`
//! (the candidate farthest from every point read so far, a distance-based
//! stand-in for uncertainty).
//!
//! Nothing in alfd is edited: the domain type, its six plugins and the
//! registration live here, and `alfd::cli::main_with` runs the usual
//! command line with them (`run`, `validate`, `plugins`, `report`):
//!
//! ```sh
//! cargo run --release --features examples --example line_domain -- run examples/line_domain.toml
//! ```

use alfd::framework::config::ExperimentConfig;
use alfd::framework::error::RegistryError;
use alfd::framework::prelude::*;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::process::ExitCode;
use std::sync::Arc;

/// The domain marker type.
#[derive(Debug, Clone, Copy, Default)]
pub struct Line;

/// "What do you read at `x`?"
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Probe {
    /// The point, in `[0, 1]`.
    pub x: f64,
}

/// A noisy reading of the hidden function.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Reading {
    /// Where.
    pub x: f64,
    /// What was read.
    pub y: f64,
}

impl Answer for Reading {
    fn effort(&self) -> Effort {
        Effort(vec![("readings", 1.0)])
    }
}

/// The training set: readings in the order they were taken.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Readings(pub Vec<Reading>);

impl Dataset<Line> for Readings {
    fn push(&mut self, _query: Probe, answer: Reading) {
        self.0.push(answer);
    }
    fn len(&self) -> usize {
        self.0.len()
    }
    fn select(&self, indices: &[usize]) -> Self {
        Self(indices.iter().map(|&i| self.0[i]).collect())
    }
}

/// What the learner sees: only the interval (`[0, 1]`).
#[derive(Debug, Clone, Copy)]
pub struct Interval;

/// The hidden truth: `f(x) = Σ a·sin(2π·ν·x + φ)`, and the reading noise.
#[derive(Debug, Clone)]
pub struct Wave {
    /// `(amplitude, frequency, phase)` of each term.
    pub terms: Vec<(f64, f64, f64)>,
    /// Standard deviation of a reading.
    pub noise: f64,
}

impl Wave {
    /// `f(x)`.
    pub fn at(&self, x: f64) -> f64 {
        self.terms.iter().map(|&(a, nu, phi)| a * (std::f64::consts::TAU * nu * x + phi).sin()).sum()
    }
}

/// A fitted model: a kernel smoother over the readings.
#[derive(Debug, Clone)]
pub struct Curve {
    /// The readings.
    pub points: Vec<Reading>,
    /// Gaussian kernel width.
    pub bandwidth: f64,
}

impl Curve {
    /// The prediction at `x` (0 without readings).
    pub fn at(&self, x: f64) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for p in &self.points {
            let w = (-0.5 * ((x - p.x) / self.bandwidth).powi(2)).exp();
            num += w * p.y;
            den += w;
        }
        if den > 1e-300 { num / den } else { 0.0 }
    }
}

impl Domain for Line {
    const NAME: &'static str = "line";
    type Tools = ();
    type View = Interval;
    type Truth = Wave;
    type Reference = ();
    type Query = Probe;
    type Answer = Reading;
    type Dataset = Readings;
    type Model = Curve;

    fn tools(_config: &ExperimentConfig, _registry: &Registry) -> Result<(), ConfigError> {
        Ok(())
    }
}

/// A standard normal draw (Box–Muller).
fn gauss(rng: &mut StreamRng) -> f64 {
    let u: f64 = 1.0 - rng.r#gen::<f64>();
    let v: f64 = rng.r#gen();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

alfd::framework::params! {
    /// Parameters of the `hidden-wave` world.
    #[derive(Debug, Clone, PartialEq)]
    pub struct HiddenWaveParams {
        /// number of sine terms of the hidden function
        pub terms: usize = 3,
        /// largest frequency of a term, in periods over [0, 1]
        pub max_frequency: f64 = 3.0,
        /// standard deviation of a reading
        pub noise: f64 = 0.05,
    }
}

impl Params for HiddenWaveParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("terms", self.terms, 1)?;
        check::positive("max_frequency", self.max_frequency)?;
        check::non_negative("noise", self.noise)
    }
}

struct HiddenWave(HiddenWaveParams);

impl World<Line> for HiddenWave {
    fn name(&self) -> &'static str {
        "hidden-wave"
    }
    fn generate(&self, _tools: &(), rng: &mut StreamRng) -> Result<Scene<Line>, Error> {
        let p = &self.0;
        let terms = (0..p.terms)
            .map(|_| {
                let a = rng.gen_range(0.5..1.0);
                let nu = rng.gen_range(0.5..=p.max_frequency.max(0.5));
                let phi = rng.gen_range(0.0..std::f64::consts::TAU);
                (a, nu, phi)
            })
            .collect();
        Ok(Scene { view: Arc::new(Interval), truth: Arc::new(Wave { terms, noise: p.noise }) })
    }
}

/// The `noisy-reading` teacher: `f(x)` plus noise.
struct NoisyReading(Arc<Wave>);

impl Oracle<Line> for NoisyReading {
    fn name(&self) -> &'static str {
        "noisy-reading"
    }
    fn answer(&self, q: &Probe, rng: &mut StreamRng) -> Result<Reading, PluginError> {
        Ok(Reading { x: q.x, y: self.0.at(q.x) + self.0.noise * gauss(rng) })
    }
}

struct NoisyReadingFactory;

impl OracleFactory<Line> for NoisyReadingFactory {
    fn make(&self, scene: &Scene<Line>) -> Result<Box<dyn Oracle<Line>>, Error> {
        Ok(Box::new(NoisyReading(Arc::clone(&scene.truth))))
    }
}

alfd::framework::params! {
    /// Parameters of the `kernel-smoother` learner.
    #[derive(Debug, Clone, PartialEq)]
    pub struct KernelSmootherParams {
        /// width of the Gaussian kernel
        pub bandwidth: f64 = 0.04,
    }
}

impl Params for KernelSmootherParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::positive("bandwidth", self.bandwidth)
    }
}

struct KernelSmoother(KernelSmootherParams);

impl Learner<Line> for KernelSmoother {
    fn name(&self) -> &'static str {
        "kernel-smoother"
    }
    fn fit(&self, _view: &Interval, data: &Readings, _rng: &mut StreamRng) -> Result<Curve, PluginError> {
        Ok(Curve { points: data.0.clone(), bandwidth: self.0.bandwidth })
    }
}

/// `random`: uniform points.
struct RandomProbes;

impl QueryStrategy<Line> for RandomProbes {
    fn name(&self) -> &'static str {
        "random"
    }
    fn select(
        &mut self,
        _ctx: &QueryContext<'_, Line>,
        budget: usize,
        rng: &mut StreamRng,
    ) -> Result<Vec<Probe>, PluginError> {
        Ok((0..budget).map(|_| Probe { x: rng.r#gen() }).collect())
    }
}

alfd::framework::params! {
    /// Parameters of the `farthest-point` strategy.
    #[derive(Debug, Clone, PartialEq)]
    pub struct FarthestPointParams {
        /// evenly spaced candidate points
        pub candidates: usize = 201,
    }
}

impl Params for FarthestPointParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("candidates", self.candidates, 2)
    }
}

/// `farthest-point`: the candidate farthest from every reading (and from
/// the points already chosen in this batch).
struct FarthestPoint(FarthestPointParams);

impl QueryStrategy<Line> for FarthestPoint {
    fn name(&self) -> &'static str {
        "farthest-point"
    }
    fn select(
        &mut self,
        ctx: &QueryContext<'_, Line>,
        budget: usize,
        _rng: &mut StreamRng,
    ) -> Result<Vec<Probe>, PluginError> {
        let n = self.0.candidates;
        let mut taken: Vec<f64> = ctx.data.0.iter().map(|r| r.x).collect();
        let mut out = Vec::with_capacity(budget);
        for _ in 0..budget {
            let gap = |x: f64| taken.iter().map(|t| (x - t).abs()).fold(f64::INFINITY, f64::min);
            let scores: Vec<f64> = (0..n).map(|i| gap(i as f64 / (n - 1) as f64)).collect();
            let Some(best) = alfd::framework::query::top_k(&scores, 1).first().copied() else { break };
            let x = best as f64 / (n - 1) as f64;
            taken.push(x);
            out.push(Probe { x });
        }
        Ok(out)
    }
}

alfd::framework::params! {
    /// Parameters of the `grid-rmse` evaluator.
    #[derive(Debug, Clone, PartialEq)]
    pub struct GridRmseParams {
        /// evenly spaced points the error is measured at
        pub points: usize = 101,
    }
}

impl Params for GridRmseParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::at_least("points", self.points, 2)
    }
}

struct GridRmse {
    points: usize,
    truth: Arc<Wave>,
}

impl Evaluator<Line> for GridRmse {
    fn metrics(&self) -> Vec<MetricInfo> {
        vec![
            MetricInfo::new("rmse", "root mean square error against the hidden function on the grid", false),
            MetricInfo::new("max_error", "largest absolute error on the grid", false),
        ]
    }
    fn evaluate(&self, model: &Curve, _data: &Readings) -> Result<Vec<MetricValue>, PluginError> {
        let n = self.points;
        let errors: Vec<f64> = (0..n)
            .map(|i| {
                let x = i as f64 / (n - 1) as f64;
                model.at(x) - self.truth.at(x)
            })
            .collect();
        let rmse = (errors.iter().map(|e| e * e).sum::<f64>() / n as f64).sqrt();
        let max = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        Ok(vec![MetricValue::new("rmse", rmse), MetricValue::new("max_error", max)])
    }
}

struct GridRmseFactory(GridRmseParams);

impl EvaluatorFactory<Line> for GridRmseFactory {
    fn make(
        &self,
        scene: &Scene<Line>,
        _oracle: &dyn Oracle<Line>,
        _rng: &mut StreamRng,
    ) -> Result<Box<dyn Evaluator<Line>>, Error> {
        Ok(Box::new(GridRmse { points: self.0.points, truth: Arc::clone(&scene.truth) }))
    }
}

/// The line domain with its plugins and default kinds.
pub fn line_plugins() -> Result<DomainPlugins<Line>, RegistryError> {
    let mut line = DomainPlugins::<Line>::new(DomainDefaults {
        oracle: "noisy-reading",
        learner: "kernel-smoother",
        evaluator: "grid-rmse",
    });
    line.worlds
        .add("hidden-wave", "a hidden sum of sines on [0, 1]", |p: HiddenWaveParams, _| Ok(Box::new(HiddenWave(p))))?;
    line.oracles.add("noisy-reading", "the hidden function plus Gaussian noise", |_: NoParams, _| {
        Ok(Box::new(NoisyReadingFactory))
    })?;
    line.learners.add(
        "kernel-smoother",
        "Nadaraya-Watson smoother with a Gaussian kernel",
        |p: KernelSmootherParams, _| Ok(Box::new(KernelSmoother(p))),
    )?;
    line.strategies.add("random", "uniform random points", |_: NoParams, _| Ok(Box::new(RandomProbes)))?;
    line.strategies.add(
        "farthest-point",
        "the candidate farthest from every reading",
        |p: FarthestPointParams, _| Ok(Box::new(FarthestPoint(p))),
    )?;
    line.evaluators.add(
        "grid-rmse",
        "RMSE and largest error against the hidden function",
        |p: GridRmseParams, _| Ok(Box::new(GridRmseFactory(p))),
    )?;
    Ok(line)
}

/// The built-in registry plus the line domain.
pub fn registry() -> Result<Registry, RegistryError> {
    let mut registry = alfd::builtin_registry()?;
    registry.add_domain(line_plugins()?)?;
    Ok(registry)
}

fn main() -> ExitCode {
    match registry() {
        Ok(r) => alfd::cli::main_with(r),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
