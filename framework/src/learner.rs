//! The [`Learner`] extension point: fit a model from demonstrations.

use crate::domain::Domain;
use crate::error::PluginError;
use crate::rng::StreamRng;

/// Fits a model (a costmap, a skill trajectory) from the training set.
///
/// Only [`Learner::fit`] is required ([`Learner::fit_from`], a warm start, is optional). `fit` takes `&self` and the learner is
/// `Sync`, so a strategy can train a committee on bootstrap resamples in
/// parallel (query by bagging) without knowing anything of the learner's
/// internals: it resamples the dataset ([`crate::domain::bootstrap`]) and
/// calls `fit` once per bag with that bag's own random stream. The same data
/// and stream must give the same model, whatever the number of threads.
pub trait Learner<D: Domain>: Send + Sync {
    /// Registry name, identical to the TOML `kind`.
    fn name(&self) -> &'static str;
    /// A model fitted to `data`. An empty training set must work too: it
    /// gives the learner's prior (navigation: the constant-cost hypothesis).
    fn fit(&self, view: &D::View, data: &D::Dataset, rng: &mut StreamRng) -> Result<D::Model, PluginError>;
    /// A model fitted to `data` starting from `start`, a model this learner
    /// fitted before (usually to a subset of `data`): a warm start, asked for
    /// by the subsets design's `warm_start`. Default: an error saying this
    /// learner cannot warm-start (LEARCH can).
    fn fit_from(
        &self,
        _view: &D::View,
        _data: &D::Dataset,
        _start: &D::Model,
        _rng: &mut StreamRng,
    ) -> Result<D::Model, PluginError> {
        Err(PluginError::precondition(
            self.name(),
            "this learner cannot start from an earlier model (design.warm_start = true needs one that can, e.g. `learch`)",
        ))
    }
}
