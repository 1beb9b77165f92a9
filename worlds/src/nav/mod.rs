//! The navigation domain's worlds, expert and metrics (DESIGN §3):
//!
//! * [`synthetic`] — `synthetic-terrain`, the seeded simulated site;
//! * [`raster`] — `raster`, real feature bands from `.npy`/PNG/GeoTIFF files, with an
//!   optional true-cost raster ([`npy`], re-exported from the framework, is
//!   the NPY reader/writer);
//! * [`expert`] — `optimal-expert`, the simulated teacher: optimal paths
//!   under a hidden true cost, optionally perturbed;
//! * [`metrics`] — `navigation-metrics`: cost ratio, true-cost regret and
//!   path agreement on a validation set, and the map figures.
//!
//! [`ops`] and [`noise`] are the raster operations and counter-based noise
//! they share.

pub mod expert;
#[cfg(feature = "gdal")]
pub mod gdal_raster;
pub mod metrics;
pub mod noise;
pub mod ops;
pub mod raster;
pub mod synthetic;

pub use alfd_framework::npy;

use alfd_framework::error::RegistryError;
use alfd_framework::registry::Registry;

/// Registers `synthetic-terrain`, `raster`, `optimal-expert` and `navigation-metrics`.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    let nav = registry.domain_mut::<alfd_nav::Navigation>()?;
    nav.worlds.add(
        "synthetic-terrain",
        "seeded simulated overhead survey: roads, river, forests, burns, buildings, hills; 30 feature bands",
        |p: synthetic::SyntheticTerrainParams, _| Ok(Box::new(synthetic::SyntheticTerrain::new(p))),
    )?;
    nav.worlds.add(
        "raster",
        "real data: feature bands from .npy, PNG or GeoTIFF files (georeferenced, nodata masked), derived DEM features, optional true cost",
        |p: raster::RasterParams, _| Ok(Box::new(raster::RasterWorld::new(p))),
    )?;
    nav.oracles.add(
        "optimal-expert",
        "simulated expert: optimal 8-connected paths under the hidden true cost, optional smooth cost noise",
        |p: expert::OptimalExpertParams, _| Ok(Box::new(expert::OptimalExpertFactory::new(p))),
    )?;
    nav.evaluators.add(
        "navigation-metrics",
        "cost ratio, true-cost regret and path agreement on a validation set; cost, imagery and class maps",
        |p: metrics::NavigationMetricsParams, _| Ok(Box::new(metrics::NavigationMetricsFactory::new(p))),
    )?;
    Ok(())
}
