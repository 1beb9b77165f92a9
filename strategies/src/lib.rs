//! # alfd-strategies
//!
//! Query strategies and density models:
//!
//! * [`random`] — uniform random waypoint pairs (the passive baseline);
//! * [`expert_choice`] — a person's choice: routes between familiar landmarks, repeated;
//!
//! Each plugin is one module with its params, implementation and unit
//! tests; [`register`] adds them all to a registry.

use alfd_framework::error::RegistryError;
use alfd_framework::registry::Registry;

pub mod expert_choice;
pub mod random;

/// Adds every strategy and density model of this crate to `registry`.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    expert_choice::register(registry)?;
    random::register(registry)?;
    Ok(())
}
