//! # alfd-worlds
//!
//! Simulated worlds and teachers, and loaders of real data:
//!
//! Each plugin is one module with its params, implementation and unit
//! tests; [`register`] adds them all to a registry.

use alfd_framework::error::RegistryError;
use alfd_framework::registry::Registry;

/// Adds every world, oracle and evaluator of this crate to `registry`.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    let _ = registry;
    Ok(())
}
