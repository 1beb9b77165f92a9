//! # alfd-learners
//!
//! Learners and the planners they plan with:
//!
//! * [`planner`] — exact 8-connected grid planners (`dijkstra`, `a-star`);
//! * [`learch`] — LEARCH costmap learning (`learch`);
//!
//! Each plugin is one module with its params, implementation and unit
//! tests; [`register`] adds them all to a registry.

pub mod learch;
pub mod planner;

use alfd_framework::error::RegistryError;
use alfd_framework::registry::Registry;

/// Adds every learner and planner of this crate to `registry`.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    planner::register(registry)?;
    learch::register(registry)?;
    Ok(())
}
