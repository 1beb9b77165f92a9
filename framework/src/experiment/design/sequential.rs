//! The `sequential` design: active-learning rounds from a seed set, per arm
//! and repetition, every round measured; a new world every repetition.

use super::Design;
use crate::domain::Domain;

/// Every default of [`Design`].
pub(crate) struct Sequential;

impl<D: Domain> Design<D> for Sequential {
    fn name(&self) -> &'static str {
        "sequential"
    }
}
