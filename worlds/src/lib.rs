//! # alfd-worlds
//!
//! Simulated worlds and teachers, and loaders of real data:
//!
//! * [`nav`] — navigation: `synthetic-terrain` and `raster` worlds, the
//!   `optimal-expert` oracle and the `navigation-metrics` evaluator;
//! * [`skill`] — Baxter's right arm (published URDF chain, FK, DLS IK), the
//!   `baxter-pick-place`, `baxter-pick-place-varying` and `baxter-write`
//!   worlds, the `simulated-teacher` oracle, `recorded` CSV demonstrations
//!   and the `skill-metrics` evaluator;
//!
//! Each plugin is one module with its params, implementation and unit
//! tests; [`register`] adds them all to a registry.

pub mod nav;
pub mod skill;

use alfd_framework::error::RegistryError;
use alfd_framework::registry::Registry;

/// Adds every world, oracle and evaluator of this crate to `registry`.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    nav::register(registry)?;
    skill::register(registry)?;
    Ok(())
}
