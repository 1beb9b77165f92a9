//! # alfd-worlds
//!
//! Simulated worlds and teachers, and loaders of real data:
//!
//! * [`nav`] — navigation: `synthetic-terrain` and `raster` worlds, the
//!   `optimal-expert` oracle and the `navigation-metrics` evaluator;
//!
//! Each plugin is one module with its params, implementation and unit
//! tests; [`register`] adds them all to a registry.

use alfd_framework::error::RegistryError;
use alfd_framework::registry::Registry;

pub mod nav;

/// Adds every world, oracle and evaluator of this crate to `registry`.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    nav::register(registry)?;
    Ok(())
}
