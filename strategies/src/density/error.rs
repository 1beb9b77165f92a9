//! Errors of the density models.

use alfd_framework::error::PluginError;

/// Why a density model could not be fitted or used.
///
/// [`DensityModel::fit`](alfd_framework::density::DensityModel::fit) returns
/// these as a [`PluginError`] (see [`DensityError::into_plugin`]); the models'
/// own `try_fit` methods return them typed, so callers and tests can match
/// the variant and read the numbers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DensityError {
    /// A fit or score vector holds NaN or an infinity.
    #[error("sample row {row} (0-based), column {column} (0-based): {value} is not a finite number")]
    NonFinite {
        /// 0-based index of the vector in the samples given.
        row: usize,
        /// 0-based index of the value inside the vector.
        column: usize,
        /// The value found.
        value: f32,
    },
    /// The PCA target dimension exceeds the dimension of the input vectors.
    #[error("dims = {dims} exceeds the dimension of the input vectors ({input_dim})")]
    TooManyDims {
        /// The requested `dims`.
        dims: usize,
        /// Length of each input vector.
        input_dim: usize,
    },
    /// More clusters (or mixture components) than distinct fit vectors.
    #[error("{field} = {clusters} needs at least {clusters} distinct fit vectors, got {distinct}")]
    TooManyClusters {
        /// The parameter: `clusters` or `components`.
        field: &'static str,
        /// Its value.
        clusters: usize,
        /// Distinct vectors among the fit vectors (counted up to `clusters`).
        distinct: usize,
    },
    /// Scoring before a successful fit.
    #[error("the model is not fitted")]
    NotFitted,
    /// A vector whose length differs from the fitted dimension.
    #[error("expected vectors of dimension {expected}, got {got}")]
    WrongDimension {
        /// The fitted input dimension.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// The symmetric eigen-solver did not converge on the covariance matrix.
    #[error("the eigen-decomposition of the {dim}x{dim} covariance matrix did not converge")]
    Eigen {
        /// Size of the covariance matrix.
        dim: usize,
    },
    /// A library model (linfa) failed to fit or returned an unusable model.
    #[error("{library}: {message}")]
    Library {
        /// The crate that failed.
        library: &'static str,
        /// Its message.
        message: String,
    },
}

impl DensityError {
    /// The framework error for model `kind`: data-dependent requirements
    /// (dims, clusters, distinct vectors) become [`PluginError::Precondition`],
    /// everything else [`PluginError::Failed`].
    pub fn into_plugin(self, kind: &str) -> PluginError {
        match self {
            DensityError::TooManyDims { .. } | DensityError::TooManyClusters { .. } => {
                PluginError::precondition(kind, self.to_string())
            }
            _ => PluginError::failed(kind, self.to_string()),
        }
    }
}

/// A density model's fit error with the key path of the model's table
/// (`arms[1].strategy.density`) and a word on the data it was fitted on
/// (issue 15: the message named neither). Other errors pass unchanged.
pub fn in_context(e: PluginError, key: &str, data: &str) -> PluginError {
    match e {
        PluginError::Precondition { plugin, message } => PluginError::Precondition {
            plugin: key.to_string(),
            message: format!("{plugin}: {message}; fitted on {data}"),
        },
        PluginError::Failed { plugin, message } => {
            PluginError::Failed { plugin: key.to_string(), message: format!("{plugin}: {message}; fitted on {data}") }
        }
        other => other,
    }
}
