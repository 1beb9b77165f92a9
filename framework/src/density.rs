//! The [`DensityModel`] extension point: novelty of feature vectors.

use crate::error::PluginError;
use crate::rng::StreamRng;

/// Row-major samples: `data.len() / dim` vectors of `dim` values.
#[derive(Debug, Clone, Copy)]
pub struct Samples<'a> {
    /// The values, one vector after another.
    pub data: &'a [f32],
    /// Length of each vector.
    pub dim: usize,
}

impl<'a> Samples<'a> {
    /// Samples over `data`.
    ///
    /// # Panics
    /// If `dim == 0` or `data.len()` is not a multiple of `dim`.
    pub fn new(data: &'a [f32], dim: usize) -> Self {
        assert!(dim > 0 && data.len().is_multiple_of(dim), "samples: data length must be a multiple of dim > 0");
        Self { data, dim }
    }
    /// Number of vectors.
    pub fn len(&self) -> usize {
        self.data.len() / self.dim
    }
    /// True when there is no vector.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
    /// Vector `i`.
    pub fn row(&self, i: usize) -> &'a [f32] {
        &self.data[i * self.dim..(i + 1) * self.dim]
    }
}

/// Fit on feature vectors, then score any vector's novelty. `fit` and `score`
/// are required; `score_many` has a default.
///
/// Larger scores mean *less like the data seen in fitting*; scores are
/// comparable only within one fitted model.
pub trait DensityModel: Send + Sync {
    /// Registry name, identical to the TOML `kind`.
    fn name(&self) -> &'static str;
    /// Fits the model to `samples` (all of the same dimension).
    fn fit(&mut self, samples: Samples<'_>, rng: &mut StreamRng) -> Result<(), PluginError>;
    /// Novelty of one vector (must have the fitted dimension).
    fn score(&self, x: &[f32]) -> f64;
    /// The fitted model's low-dimensional embedding of `x` (PCA scores for
    /// `pca-kmeans`), for feature-space plots. Default: none.
    fn project(&self, _x: &[f32]) -> Option<Vec<f64>> {
        None
    }
    /// Cluster centres / components in the embedding space, for plots. Default: none.
    fn centres(&self) -> Vec<Vec<f64>> {
        Vec::new()
    }
    /// Novelty of every vector of `samples`, written into `out`.
    fn score_many(&self, samples: Samples<'_>, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.score(samples.row(i));
        }
    }
}
