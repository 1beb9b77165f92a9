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
    /// `stream` design's unasked missions): what it cost against the hidden
    /// truth. `unsafe_quantile` in (0, 1) sets what "unsafe" means (the
    /// evaluator's own scale, navigation: cells above that quantile of the
    /// world's true costs). `Ok(None)`: this evaluator cannot (no
    /// reference). Default: `Ok(None)`.
    fn execute(
        &self,
        _model: &D::Model,
        _query: &D::Query,
        _unsafe_quantile: f64,
    ) -> Result<Option<Execution>, PluginError> {
        Ok(None)
    }
    /// Where the scalar maps lie on the Earth, and which of their cells
    /// have no data, for `output.rasters = "geotiff"`. Default: not placed.
    fn placement(&self) -> Placement<'_> {
        Placement::default()
    }
}

/// What executing one mission without asking cost ([`Evaluator::execute`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Execution {
    /// Relative true-cost regret, ≥ 0: true cost of the executed plan over
    /// the true optimum's, minus 1 (0: as good as the teacher).
    pub regret: f64,
    /// Cells of the executed plan on unsafe terrain (0: safe).
    pub unsafe_cells: usize,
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
