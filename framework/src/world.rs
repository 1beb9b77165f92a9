//! Worlds: seeded generators (or loaders) of what is learned about.

use crate::domain::Domain;
use crate::error::Error;
use crate::rng::StreamRng;
use std::sync::Arc;

/// One world instance: the learner's view and the hidden truth.
pub struct Scene<D: Domain> {
    /// What learners and strategies see.
    pub view: Arc<D::View>,
    /// What only the oracle and the evaluation see.
    pub truth: Arc<D::Truth>,
}

impl<D: Domain> Clone for Scene<D> {
    fn clone(&self) -> Self {
        Self { view: Arc::clone(&self.view), truth: Arc::clone(&self.truth) }
    }
}

/// Generates (simulated) or loads (real data) a world. Only `generate` is required.
pub trait World<D: Domain>: Send + Sync {
    /// Registry name, identical to the TOML `kind`.
    fn name(&self) -> &'static str;
    /// The world of one repetition. A simulated world draws everything from
    /// `rng`; a loaded one may ignore it.
    fn generate(&self, tools: &D::Tools, rng: &mut StreamRng) -> Result<Scene<D>, Error>;
}
