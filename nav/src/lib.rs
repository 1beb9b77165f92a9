//! # alfd-nav
//!
//! The navigation domain of alfd (Silver, Bagnell & Stentz): costmaps
//! learned from demonstrated paths over overhead terrain. This crate holds
//! the domain's types: [`Navigation`] and its queries, answers, views and
//! models; [`grid`] (cost grids, feature rasters); the [`planner::Planner`]
//! extension point with the ALT [`planner::Landmarks`] tables (they stay
//! with the `Planner` trait, whose `plan_bounded` takes them; only LEARCH
//! builds them, and they are off by default); and [`test_utils`] with small
//! fully known worlds. Its plugins live in `alfd-learners`,
//! `alfd-strategies` and `alfd-worlds`.
//!
//! Plugin code imports [`prelude`]: the framework's prelude plus these types.

mod domain;
pub mod grid;
pub mod planner;
pub mod test_utils;

pub use domain::*;

/// The names navigation plugins need: the framework's prelude and this crate's types.
pub mod prelude {
    pub use crate::grid::{CostGrid, FeatureRaster};
    pub use crate::planner::{DistanceField, Plan, Planner};
    pub use crate::{Demonstration, NavDataset, NavModel, NavTruth, NavView, Navigation, PathQuery};
    pub use alfd_framework::prelude::*;
}
