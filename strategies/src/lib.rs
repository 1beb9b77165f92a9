//! # alfd-strategies
//!
//! Query strategies and density models:
//!
//! * [`random`] — uniform random waypoint pairs (the passive baseline);
//! * [`density`] — density models for novelty: `pca-kmeans`, `gmm`;
//!
//! Each plugin is one module with its params, implementation and unit
//! tests; [`register`] adds them all to a registry.

use alfd_framework::error::RegistryError;
use alfd_framework::registry::Registry;

pub mod density;
pub mod random;

/// Adds every strategy and density model of this crate to `registry`.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    random::register(registry)?;
    density::register(registry)?;
    Ok(())
}
