//! Evaluation: the metrics of a fitted model against the hidden truth.

use crate::domain::Domain;
use crate::error::{Error, PluginError};
use crate::figure::Figure;
pub use crate::geotiff::Placement;
use crate::metrics::{MetricInfo, MetricValue};
use crate::oracle::Oracle;
use crate::report::table::ResultTable;
use crate::rng::StreamRng;
use crate::world::Scene;

/// Measures a model. Only `metrics` and `evaluate` are required.
///
/// An evaluator is built once per repetition (its validation set is then
/// shared by every arm, so the arms are compared on the same questions).
pub trait Evaluator<D: Domain>: Send + Sync {
    /// The metrics `evaluate` returns, in that order; the first is the
    /// primary one (learning curves, summaries).
    fn metrics(&self) -> Vec<MetricInfo>;
    /// One value per metric of [`Evaluator::metrics`] (a metric that cannot be
    /// computed, e.g. regret without a reference, is left out).
    fn evaluate(&self, model: &D::Model, data: &D::Dataset) -> Result<Vec<MetricValue>, PluginError>;
    /// Pictures of a model (learned costmap with the training paths, ...).
    fn model_figures(&self, _model: &D::Model, _data: &D::Dataset) -> Vec<Figure> {
        Vec::new()
    }
    /// Pictures of the world itself (true cost, imagery), once per repetition.
    fn scene_figures(&self) -> Vec<Figure> {
        Vec::new()
    }
    /// Tables of `summary.md` comparing the model every arm starts from with
    /// each arm's final model on chosen metrics (skills: Lekha's Tables 1–2).
    /// Default: none.
    fn result_tables(&self) -> Vec<ResultTable> {
        Vec::new()
    }
    /// Executes `query` under `model` as the robot would on its own (the
    /// `stream` design's unasked mission steps): what it cost against the
    /// hidden truth. `unsafe_quantile` in (0, 1) sets what "unsafe" means
    /// where the evaluator has a scale for it (navigation: cells above that
    /// quantile of the world's true costs; skills judge by the task's key
    /// states and ignore it). `Ok(None)`: this evaluator cannot (no
    /// reference). Default: `Ok(None)`.
    fn execute(
        &self,
        _model: &D::Model,
        _query: &D::Query,
        _unsafe_quantile: f64,
    ) -> Result<Option<Execution>, PluginError> {
        Ok(None)
    }
    /// What [`Execution::unsafe_parts`] counts, as the suffix of the stream
    /// design's `mission_unsafe_<unit>` rows. Default: `cells`.
    fn unsafe_unit(&self) -> &'static str {
        "cells"
    }
    /// Where the scalar maps lie on the Earth, and which of their cells
    /// have no data, for `output.rasters = "geotiff"`. Default: not placed.
    fn placement(&self) -> Placement<'_> {
        Placement::default()
    }
}

/// What executing one mission step without asking cost ([`Evaluator::execute`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Execution {
    /// Regret, ≥ 0, 0 = as good as the teacher, in the evaluator's terms
    /// (navigation: relative true-cost regret, the true cost of the executed
    /// plan over the true optimum's, minus 1; skills: the end-effector RMSE
    /// of the executed segment against the ideal motion's, m).
    pub regret: f64,
    /// Unsafe parts of the execution, 0 = safe, counted in
    /// [`Evaluator::unsafe_unit`]s (navigation: cells of the plan on unsafe
    /// terrain; skills: key states of the segment missed).
    pub unsafe_parts: usize,
}

/// Builds the evaluator of one world.
pub trait EvaluatorFactory<D: Domain>: Send + Sync {
    /// The evaluator for `scene`. It may ask `oracle` for validation answers
    /// (not counted as teacher effort) and use `oracle.reference()`.
    fn make(
        &self,
        scene: &Scene<D>,
        oracle: &dyn Oracle<D>,
        rng: &mut StreamRng,
    ) -> Result<Box<dyn Evaluator<D>>, Error>;
}
