//! Parameters of [`super::SyntheticTerrain`].

use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};
use alfd_nav::grid::Shape;

/// Largest side accepted, in cells.
pub const MAX_SIDE: usize = 8192;
/// Largest number of cells accepted (4096²; the feature raster then takes 2 GB).
pub const MAX_CELLS: usize = 4096 * 4096;
/// Estimated bytes a run holds per cell: 30 `f32` feature bands (120), the
/// hidden truth (classes, elevation, slope, true cost: 25), the learned and
/// bagged cost maps and the planners' per-thread buffers (~110). Checked
/// against the machine's memory ([`alfd_framework::bounds::check_memory`]).
pub const BYTES_PER_CELL: u64 = 256;

alfd_framework::params! {
    /// Parameters of the `synthetic-terrain` world.
    #[derive(Debug, Clone, PartialEq)]
    pub struct SyntheticTerrainParams {
        /// side of the square grid in cells, at least 32 (rows and cols override it)
        #[max = MAX_SIDE]
        pub size: usize = 512,
        /// number of rows; 0 = size
        #[max = MAX_SIDE]
        pub rows: usize = 0,
        /// number of columns; 0 = size
        #[max = MAX_SIDE]
        pub cols: usize = 0,
        /// ground size of a cell in metres (> 0); object sizes are set in metres
        pub cell_size_m: f64 = 3.0,
        /// minimum start-goal distance of random queries in cells; 0 = max(rows, cols) / 8
        #[max = 100_000]
        pub min_separation: u32 = 0,
        /// approximate elevation range of the rolling hills in metres, 0..=1000
        pub relief_m: f64 = 40.0,
        /// share of the map that is forest before burns, buildings and water, 0..=0.7
        pub forest_cover: f64 = 0.24,
        /// multiplier of within-class variation and sensor noise, 0..=10 (0 = clean signatures)
        pub noise: f64 = 1.0,
    }
}

impl SyntheticTerrainParams {
    /// The grid shape these params describe.
    pub fn shape(&self) -> Shape {
        let rows = if self.rows == 0 { self.size } else { self.rows };
        let cols = if self.cols == 0 { self.size } else { self.cols };
        Shape::new(rows, cols)
    }

    /// The minimum separation of random queries, with 0 resolved.
    pub fn resolved_min_separation(&self) -> u32 {
        if self.min_separation > 0 {
            self.min_separation
        } else {
            let s = self.shape();
            (s.rows.max(s.cols) / 8).max(1) as u32
        }
    }
}

impl Params for SyntheticTerrainParams {
    fn validate(&self) -> Result<(), ParamError> {
        // the maxima (MAX_SIDE) are declared on the fields
        check::at_least("size", self.size, 32)?;
        if self.rows != 0 {
            check::at_least("rows", self.rows, 32)?;
        }
        if self.cols != 0 {
            check::at_least("cols", self.cols, 32)?;
        }
        let s = self.shape();
        if s.len() > MAX_CELLS {
            return Err(ParamError::new(
                "size",
                format!("{}x{}", s.rows, s.cols),
                format!("at most {MAX_CELLS} cells (rows * cols)"),
            ));
        }
        alfd_framework::bounds::check_memory(
            "size",
            format!("{}x{}", s.rows, s.cols),
            s.len() as u64 * BYTES_PER_CELL,
            &format!("rows x cols x {BYTES_PER_CELL} bytes (features, hidden truth, cost maps, planner buffers)"),
        )?;
        check::positive("cell_size_m", self.cell_size_m)?;
        check::in_range("cell_size_m", self.cell_size_m, 0.05, 1000.0)?;
        check::in_range("relief_m", self.relief_m, 0.0, 1000.0)?;
        check::in_range("forest_cover", self.forest_cover, 0.0, 0.7)?;
        check::in_range("noise", self.noise, 0.0, 10.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        SyntheticTerrainParams::default().validate().unwrap();
        assert_eq!(SyntheticTerrainParams::default().shape(), Shape::new(512, 512));
        assert_eq!(SyntheticTerrainParams::default().resolved_min_separation(), 64);
    }

    #[test]
    fn rows_and_cols_override_size() {
        let p = SyntheticTerrainParams { rows: 100, cols: 200, ..Default::default() };
        assert_eq!(p.shape(), Shape::new(100, 200));
        assert_eq!(p.resolved_min_separation(), 25);
    }

    #[test]
    fn rejects_bad_values() {
        let bad = |p: SyntheticTerrainParams, field: &str| assert_eq!(p.check().unwrap_err().field, field);
        let d = SyntheticTerrainParams::default;
        bad(SyntheticTerrainParams { size: 0, ..d() }, "size");
        bad(SyntheticTerrainParams { size: 16, ..d() }, "size");
        bad(SyntheticTerrainParams { rows: 10, ..d() }, "rows");
        bad(SyntheticTerrainParams { cols: 9000, ..d() }, "cols");
        bad(SyntheticTerrainParams { rows: 8192, cols: 8192, ..d() }, "size");
        bad(SyntheticTerrainParams { cell_size_m: 0.0, ..d() }, "cell_size_m");
        bad(SyntheticTerrainParams { cell_size_m: f64::NAN, ..d() }, "cell_size_m");
        bad(SyntheticTerrainParams { relief_m: -1.0, ..d() }, "relief_m");
        bad(SyntheticTerrainParams { forest_cover: f64::NAN, ..d() }, "forest_cover");
        bad(SyntheticTerrainParams { forest_cover: 0.9, ..d() }, "forest_cover");
        bad(SyntheticTerrainParams { noise: -0.1, ..d() }, "noise");
    }
}
