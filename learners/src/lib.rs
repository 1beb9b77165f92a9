//! # alfd-learners
//!
//! Learners and the planners they plan with:
//!
//! * [`planner`] — exact 8-connected grid planners (`dijkstra`, `a-star`);
//! * [`learch`] — LEARCH costmap learning (`learch`);
//! * [`maxent`] — maximum-entropy IRL costmap learning (`maxent`);
//! * [`dba`] — the `dba` skill learner: DTW Barycenter Averaging, Gaussian
//!   smoothing and splicing of corrections;
//! * [`promp`] — the `promp` skill learner: a probabilistic movement primitive,
//!   corrections by conditioning;
//! * [`dtw`] — multivariate dynamic time warping (cost, alignment path, band);
//!
//! Each plugin is one module with its params, implementation and unit
//! tests; [`register`] adds them all to a registry.

use alfd_framework::error::RegistryError;
use alfd_framework::registry::Registry;

pub mod dba;
pub mod dtw;
pub mod learch;
pub mod maxent;
mod paths;
pub mod planner;
pub mod promp;

/// Adds every learner and planner of this crate to `registry`.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    planner::register(registry)?;
    learch::register(registry)?;
    maxent::register(registry)?;
    dba::register(registry)?;
    promp::register(registry)?;
    Ok(())
}
