//! Cost grids and feature rasters (row-major, like [`Grid`]).

use alfd_framework::geotiff::GeoRef;
pub use alfd_framework::grid::{Cell, Grid, Shape};
use std::sync::{Arc, OnceLock};

/// Why a cost grid was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CostGridError {
    /// A cost that is not finite and > 0 (planning needs positive edge costs).
    #[error("cost at row {row}, column {col} is {value}; costs must be finite and > 0")]
    NotPositive {
        /// Cell row.
        row: usize,
        /// Cell column.
        col: usize,
        /// The value.
        value: f64,
    },
    /// Wrong number of values, or an empty grid.
    #[error("cost grid needs rows * cols = {expected} values (rows, cols >= 1), got {got}")]
    Length {
        /// rows * cols.
        expected: usize,
        /// values given.
        got: usize,
    },
    /// A cell index outside the grid (in [`CostGrid::set_costs`]).
    #[error("cell index {index} is outside a grid of {len} cells")]
    Index {
        /// The row-major index given.
        index: usize,
        /// Number of cells of the grid.
        len: usize,
    },
}

/// Per-cell traversal costs: finite and strictly positive.
///
/// The edge cost between 8-neighbours `u`, `v` is `step × (c[u] + c[v]) / 2`
/// with `step` 1 or √2 (scikit-image `MCP_Geometric`'s definition). Planners
/// read a padded half-cost copy ([`CostGrid::padded_half`]) that is built once,
/// on first use, and shared by every later query on this grid.
#[derive(Debug)]
pub struct CostGrid {
    grid: Grid<f64>,
    padded: OnceLock<PaddedHalfCost>,
    min: f64,
    max: f64,
}

impl Clone for CostGrid {
    fn clone(&self) -> Self {
        Self { grid: self.grid.clone(), padded: OnceLock::new(), min: self.min, max: self.max }
    }
}

impl PartialEq for CostGrid {
    fn eq(&self, other: &Self) -> bool {
        self.grid == other.grid
    }
}

/// Half costs on a grid padded by one cell on every side (border = NaN).
///
/// Index of cell `(r, c)` is `(r + 1) * width + (c + 1)`; the 8 neighbours of
/// any interior index are at fixed offsets, with no bounds checks.
#[derive(Debug, Clone)]
pub struct PaddedHalfCost {
    /// Padded width, `cols + 2`.
    pub width: usize,
    /// `cost / 2` per padded cell; NaN on the border.
    pub half: Vec<f64>,
}

impl PaddedHalfCost {
    /// Padded index of `c`.
    #[inline]
    pub fn index(&self, c: Cell) -> usize {
        (c.row as usize + 1) * self.width + c.col as usize + 1
    }
    /// The cell of a padded index (must be interior).
    #[inline]
    pub fn cell(&self, index: usize) -> Cell {
        Cell::new((index / self.width - 1) as u32, (index % self.width - 1) as u32)
    }
}

impl CostGrid {
    /// A cost grid from row-major costs, checking that every one is finite and > 0.
    pub fn new(shape: Shape, costs: Vec<f64>) -> Result<Self, CostGridError> {
        if costs.len() != shape.len() || shape.is_empty() {
            return Err(CostGridError::Length { expected: shape.len(), got: costs.len() });
        }
        let (mut min, mut max) = (f64::INFINITY, 0.0f64);
        for (i, &v) in costs.iter().enumerate() {
            if !(v > 0.0 && v.is_finite()) {
                return Err(CostGridError::NotPositive { row: i / shape.cols, col: i % shape.cols, value: v });
            }
            min = min.min(v);
            max = max.max(v);
        }
        Ok(Self { grid: Grid::from_vec(shape, costs), padded: OnceLock::new(), min, max })
    }

    /// A grid of one constant cost.
    pub fn constant(shape: Shape, cost: f64) -> Result<Self, CostGridError> {
        Self::new(shape, vec![cost; shape.len()])
    }

    /// The grid's shape.
    pub fn shape(&self) -> Shape {
        self.grid.shape()
    }
    /// Cost at `c`.
    pub fn get(&self, c: Cell) -> f64 {
        *self.grid.get(c)
    }
    /// Row-major costs.
    pub fn as_slice(&self) -> &[f64] {
        self.grid.as_slice()
    }
    /// The costs as a plain grid.
    pub fn as_grid(&self) -> &Grid<f64> {
        &self.grid
    }
    /// A lower bound on every cost, for admissible A* heuristics: the
    /// smallest cost of a grid made by [`CostGrid::new`]; after
    /// [`CostGrid::set_costs`] it is lowered by smaller new costs but never
    /// raised, so it may then lie below the smallest cost.
    pub fn min_cost(&self) -> f64 {
        self.min
    }
    /// An upper bound on every cost, bounding the key range a bucket queue
    /// must span: the largest cost of a grid made by [`CostGrid::new`]; after
    /// [`CostGrid::set_costs`] it is raised by larger new costs but never
    /// lowered.
    pub fn max_cost(&self) -> f64 {
        self.max
    }

    /// Overwrites the costs of some cells in place, given as
    /// `(row-major index, new cost)`; later entries win on repeated indices.
    ///
    /// The cached padded layout, if built, is updated too, so a planner can
    /// search a grid that differs from another in a few cells without an
    /// O(cells) rebuild (LEARCH raises the cells near a demonstration for its
    /// loss-augmented search on a per-worker copy, then restores them).
    /// [`CostGrid::min_cost`] and [`CostGrid::max_cost`] stay a lower and an
    /// upper bound (widened by new values, never narrowed). Every change is
    /// checked first: on error the grid is left unchanged.
    pub fn set_costs(&mut self, changes: &[(usize, f64)]) -> Result<(), CostGridError> {
        let s = self.shape();
        for &(i, v) in changes {
            if i >= s.len() {
                return Err(CostGridError::Index { index: i, len: s.len() });
            }
            if !(v > 0.0 && v.is_finite()) {
                return Err(CostGridError::NotPositive { row: i / s.cols, col: i % s.cols, value: v });
            }
        }
        let data = self.grid.as_mut_slice();
        for &(i, v) in changes {
            data[i] = v;
            self.min = self.min.min(v);
            self.max = self.max.max(v);
        }
        if let Some(p) = self.padded.get_mut() {
            for &(i, v) in changes {
                p.half[(i / s.cols + 1) * p.width + i % s.cols + 1] = 0.5 * v;
            }
        }
        Ok(())
    }

    /// The padded half-cost layout planners search on (built once, then cached).
    pub fn padded_half(&self) -> &PaddedHalfCost {
        self.padded.get_or_init(|| {
            let s = self.shape();
            let width = s.cols + 2;
            let mut half = vec![f64::NAN; width * (s.rows + 2)];
            for (r, row) in self.grid.as_slice().chunks_exact(s.cols).enumerate() {
                let base = (r + 1) * width + 1;
                for (dst, &c) in half[base..base + s.cols].iter_mut().zip(row) {
                    *dst = 0.5 * c;
                }
            }
            PaddedHalfCost { width, half }
        })
    }

    /// Cost of the edge between 8-neighbours `a` and `b`.
    pub fn edge_cost(&self, a: Cell, b: Cell) -> f64 {
        let diag = a.row != b.row && a.col != b.col;
        let step = if diag { std::f64::consts::SQRT_2 } else { 1.0 };
        step * 0.5 * (self.get(a) + self.get(b))
    }

    /// Cost of a path (consecutive cells must be 8-neighbours); 0 for fewer than 2 cells.
    pub fn path_cost(&self, path: &[Cell]) -> f64 {
        path.windows(2).map(|w| self.edge_cost(w[0], w[1])).sum()
    }
}

/// Per-cell feature vectors: `bands` `f32` values per cell, cell-interleaved.
///
/// Cost of a nodata cell, as a multiple of the largest cost of the cells with data.
pub const NODATA_WALL: f64 = 100.0;

/// Sets the costs of the cells flagged in `mask` to [`NODATA_WALL`] × the
/// largest cost of the others (what [`FeatureRaster::mask_costs`] does).
pub fn wall_costs(costs: &mut [f64], mask: &[bool]) {
    let max = costs.iter().zip(mask).filter(|(_, m)| !**m).map(|(c, _)| *c).fold(0.0f64, f64::max);
    let wall = if max > 0.0 { max * NODATA_WALL } else { NODATA_WALL };
    for (c, _) in costs.iter_mut().zip(mask).filter(|(_, m)| **m) {
        *c = wall;
    }
}

/// The learner's whole view of the terrain. Band names say what each is
/// (`ms_red`, `elevation`, `slope`, `texture_nir_5`, ...).
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureRaster {
    shape: Shape,
    bands: usize,
    names: Vec<String>,
    data: Vec<f32>,
    /// Cells without data (a nodata value in some input band), if any.
    nodata: Option<Arc<[bool]>>,
    /// Where the raster lies on the Earth, when its files said so.
    georef: Option<Arc<GeoRef>>,
}

/// Why a feature raster was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FeatureRasterError {
    /// Wrong number of values or names.
    #[error(
        "feature raster of {rows}x{cols}x{bands} needs {expected} values and {bands} names, got {got} values and {names} names"
    )]
    Length {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
        /// Bands.
        bands: usize,
        /// Expected value count.
        expected: usize,
        /// Given value count.
        got: usize,
        /// Given name count.
        names: usize,
    },
    /// A non-finite value.
    #[error("feature at row {row}, column {col}, band {band} ({name}) is {value}; features must be finite")]
    NotFinite {
        /// Row.
        row: usize,
        /// Column.
        col: usize,
        /// Band index.
        band: usize,
        /// Band name.
        name: String,
        /// The value.
        value: f32,
    },
}

impl FeatureRaster {
    /// A raster from cell-interleaved values (`data[(cell * bands) + band]`).
    pub fn new(shape: Shape, names: Vec<String>, data: Vec<f32>) -> Result<Self, FeatureRasterError> {
        let bands = names.len();
        if data.len() != shape.len() * bands || bands == 0 || shape.is_empty() {
            return Err(FeatureRasterError::Length {
                rows: shape.rows,
                cols: shape.cols,
                bands,
                expected: shape.len() * bands,
                got: data.len(),
                names: names.len(),
            });
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            let cell = i / bands;
            let band = i % bands;
            return Err(FeatureRasterError::NotFinite {
                row: cell / shape.cols,
                col: cell % shape.cols,
                band,
                name: names[band].clone(),
                value: data[i],
            });
        }
        Ok(Self { shape, bands, names, data, nodata: None, georef: None })
    }

    /// The raster with cells marked as having no data (`mask[i]` for cell
    /// `i`). Their feature values are placeholders: queries never start or
    /// end there, and costs there are [`FeatureRaster::mask_costs`]'s wall, so
    /// nothing is learned from them. A mask without a masked cell is dropped.
    ///
    /// # Panics
    /// If `mask.len()` is not the number of cells.
    pub fn with_nodata(mut self, mask: Vec<bool>) -> Self {
        assert_eq!(mask.len(), self.shape.len(), "one nodata flag per cell");
        self.nodata = mask.iter().any(|&m| m).then(|| mask.into());
        self
    }

    /// The raster with the georeferencing of the files it came from.
    pub fn with_georef(mut self, georef: GeoRef) -> Self {
        self.georef = Some(Arc::new(georef));
        self
    }

    /// The nodata mask (one flag per cell, true = no data), if any cell has none.
    pub fn nodata(&self) -> Option<&[bool]> {
        self.nodata.as_deref()
    }

    /// True when cell index `cell` has no data.
    #[inline]
    pub fn is_nodata(&self, cell: usize) -> bool {
        self.nodata.as_ref().is_some_and(|m| m[cell])
    }

    /// The georeferencing, if the raster came from georeferenced files.
    pub fn georef(&self) -> Option<&GeoRef> {
        self.georef.as_deref()
    }

    /// Prices the nodata cells of a row-major cost array as walls:
    /// [`NODATA_WALL`] × the largest cost elsewhere, so a path crosses
    /// them only where there is no way around. No-op without a mask.
    pub fn mask_costs(&self, costs: &mut [f64]) {
        if let Some(mask) = &self.nodata {
            wall_costs(costs, mask);
        }
    }

    /// A raster from separate band grids of one shape.
    pub fn from_bands(shape: Shape, bands: Vec<(String, Vec<f32>)>) -> Result<Self, FeatureRasterError> {
        let n = bands.len();
        let mut data = vec![0.0f32; shape.len() * n];
        let mut names = Vec::with_capacity(n);
        for (b, (name, values)) in bands.into_iter().enumerate() {
            if values.len() != shape.len() {
                return Err(FeatureRasterError::Length {
                    rows: shape.rows,
                    cols: shape.cols,
                    bands: n,
                    expected: shape.len() * n,
                    got: values.len() * n,
                    names: n,
                });
            }
            for (i, v) in values.into_iter().enumerate() {
                data[i * n + b] = v;
            }
            names.push(name);
        }
        Self::new(shape, names, data)
    }

    /// The raster's grid shape.
    pub fn shape(&self) -> Shape {
        self.shape
    }
    /// Number of bands per cell.
    pub fn bands(&self) -> usize {
        self.bands
    }
    /// Band names.
    pub fn names(&self) -> &[String] {
        &self.names
    }
    /// Index of the band called `name`.
    pub fn band_index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
    /// Feature vector of the cell with row-major index `cell`.
    #[inline]
    pub fn at(&self, cell: usize) -> &[f32] {
        &self.data[cell * self.bands..(cell + 1) * self.bands]
    }
    /// All values, cell-interleaved.
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }
    /// One band as a grid.
    pub fn band(&self, band: usize) -> Grid<f32> {
        Grid::from_vec(self.shape, self.data.iter().skip(band).step_by(self.bands).copied().collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cost_grid_rejects_bad_costs() {
        let s = Shape::new(2, 2);
        assert!(matches!(
            CostGrid::new(s, vec![1.0, 0.0, 1.0, 1.0]),
            Err(CostGridError::NotPositive { row: 0, col: 1, .. })
        ));
        assert!(matches!(
            CostGrid::new(s, vec![1.0, 1.0, f64::NAN, 1.0]),
            Err(CostGridError::NotPositive { row: 1, col: 0, .. })
        ));
        assert!(matches!(CostGrid::new(s, vec![1.0]), Err(CostGridError::Length { .. })));
    }

    #[test]
    fn path_cost_uses_mean_of_cells_and_step_length() {
        let g = CostGrid::new(Shape::new(2, 2), vec![1.0, 3.0, 5.0, 7.0]).unwrap();
        let p = [Cell::new(0, 0), Cell::new(0, 1), Cell::new(1, 0)];
        let want = 2.0 + std::f64::consts::SQRT_2 * 4.0;
        assert!((g.path_cost(&p) - want).abs() < 1e-12);
        assert_eq!(g.min_cost(), 1.0);
        assert_eq!(g.max_cost(), 7.0);
    }

    #[test]
    fn padded_layout_round_trips_cells() {
        let g = CostGrid::new(Shape::new(3, 4), (1..=12).map(f64::from).collect()).unwrap();
        let p = g.padded_half();
        for i in 0..12 {
            let c = g.shape().cell(i);
            assert_eq!(p.cell(p.index(c)), c);
            assert_eq!(p.half[p.index(c)], 0.5 * g.get(c));
        }
        assert!(p.half[0].is_nan());
    }

    #[test]
    fn set_costs_updates_values_and_padded_layout() {
        let mut g = CostGrid::new(Shape::new(2, 3), vec![2.0, 3.0, 4.0, 5.0, 6.0, 7.0]).unwrap();
        let _ = g.padded_half(); // built before the change: must be kept in step
        g.set_costs(&[(1, 9.0), (5, 1.5)]).unwrap();
        assert_eq!(g.as_slice(), &[2.0, 9.0, 4.0, 5.0, 6.0, 1.5]);
        assert_eq!(g.min_cost(), 1.5);
        let fresh = CostGrid::new(g.shape(), g.as_slice().to_vec()).unwrap();
        let (a, b) = (g.padded_half(), fresh.padded_half());
        assert!(a.half.iter().zip(&b.half).all(|(x, y)| x == y || (x.is_nan() && y.is_nan())));
        assert_eq!(g.max_cost(), 9.0);
        // raising the minimum keeps the old one as a lower bound; lowering
        // the maximum keeps the old one as an upper bound
        g.set_costs(&[(5, 8.0), (1, 3.0)]).unwrap();
        assert_eq!(g.min_cost(), 1.5);
        assert_eq!(g.max_cost(), 9.0);
        // a bad entry changes nothing
        assert!(matches!(g.set_costs(&[(0, 1.0), (6, 1.0)]), Err(CostGridError::Index { index: 6, len: 6 })));
        assert!(matches!(
            g.set_costs(&[(0, 1.0), (2, f64::NAN)]),
            Err(CostGridError::NotPositive { row: 0, col: 2, .. })
        ));
        assert_eq!(g.get(Cell::new(0, 0)), 2.0);
    }

    #[test]
    fn feature_raster_names_bad_cell() {
        let s = Shape::new(1, 2);
        let e = FeatureRaster::new(s, vec!["a".into(), "b".into()], vec![0.0, 1.0, f32::NAN, 2.0]).unwrap_err();
        assert!(matches!(e, FeatureRasterError::NotFinite { row: 0, col: 1, band: 0, .. }));
        let r = FeatureRaster::from_bands(s, vec![("a".into(), vec![1.0, 2.0]), ("b".into(), vec![3.0, 4.0])]).unwrap();
        assert_eq!(r.at(1), &[2.0, 4.0]);
        assert_eq!(r.band(1).as_slice(), &[3.0, 4.0]);
    }
}
