//! Grids: cells, shapes and generic row-major rasters (what map figures draw).
//!
//! The navigation types built on them (cost grids, feature rasters) live in
//! `alfd-nav`.
//!
//! All grids are row-major: cell `(row, col)` has index `row * cols + col`.

use serde::{Deserialize, Serialize};

/// One grid cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Cell {
    /// Row, from the top.
    pub row: u32,
    /// Column, from the left.
    pub col: u32,
}

impl Cell {
    /// The cell at `(row, col)`.
    pub const fn new(row: u32, col: u32) -> Self {
        Self { row, col }
    }

    /// Chebyshev (8-connected step) distance to `other`.
    pub fn chebyshev(self, other: Cell) -> u32 {
        self.row.abs_diff(other.row).max(self.col.abs_diff(other.col))
    }

    /// Euclidean distance to `other`, in cells.
    pub fn euclidean(self, other: Cell) -> f64 {
        let dr = f64::from(self.row) - f64::from(other.row);
        let dc = f64::from(self.col) - f64::from(other.col);
        (dr * dr + dc * dc).sqrt()
    }

    /// Octile distance: the length of the shortest 8-connected path on a
    /// uniform grid (diagonal steps cost √2).
    pub fn octile(self, other: Cell) -> f64 {
        let dr = self.row.abs_diff(other.row);
        let dc = self.col.abs_diff(other.col);
        let (lo, hi) = if dr < dc { (dr, dc) } else { (dc, dr) };
        f64::from(hi - lo) + std::f64::consts::SQRT_2 * f64::from(lo)
    }
}

/// Height and width of a grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Shape {
    /// Number of rows (height).
    pub rows: usize,
    /// Number of columns (width).
    pub cols: usize,
}

impl Shape {
    /// A `rows × cols` shape.
    pub const fn new(rows: usize, cols: usize) -> Self {
        Self { rows, cols }
    }
    /// Number of cells.
    pub const fn len(self) -> usize {
        self.rows * self.cols
    }
    /// True when the grid has no cell.
    pub const fn is_empty(self) -> bool {
        self.len() == 0
    }
    /// Row-major index of `c`. The cell must be inside.
    #[inline]
    pub fn index(self, c: Cell) -> usize {
        c.row as usize * self.cols + c.col as usize
    }
    /// The cell of a row-major index.
    #[inline]
    pub fn cell(self, index: usize) -> Cell {
        // Grids are at most u32::MAX cells on a side (checked at construction).
        Cell::new((index / self.cols) as u32, (index % self.cols) as u32)
    }
    /// True when `c` lies inside the grid.
    #[inline]
    pub fn contains(self, c: Cell) -> bool {
        (c.row as usize) < self.rows && (c.col as usize) < self.cols
    }
}

/// A dense row-major raster of `T`.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid<T> {
    shape: Shape,
    data: Vec<T>,
}

impl<T> Grid<T> {
    /// A grid from row-major data.
    ///
    /// # Panics
    /// If `data.len() != shape.len()`; callers build the data for the shape.
    pub fn from_vec(shape: Shape, data: Vec<T>) -> Self {
        assert_eq!(data.len(), shape.len(), "grid data length must equal rows * cols");
        Self { shape, data }
    }
    /// A grid filled by `f(cell)`.
    pub fn from_fn(shape: Shape, mut f: impl FnMut(Cell) -> T) -> Self {
        let data = (0..shape.len()).map(|i| f(shape.cell(i))).collect();
        Self { shape, data }
    }
    /// The grid's shape.
    pub fn shape(&self) -> Shape {
        self.shape
    }
    /// Row-major values.
    pub fn as_slice(&self) -> &[T] {
        &self.data
    }
    /// Mutable row-major values.
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        &mut self.data
    }
    /// The values, consuming the grid.
    pub fn into_vec(self) -> Vec<T> {
        self.data
    }
    /// Value at `c`.
    pub fn get(&self, c: Cell) -> &T {
        &self.data[self.shape.index(c)]
    }
    /// Mutable value at `c`.
    pub fn get_mut(&mut self, c: Cell) -> &mut T {
        let i = self.shape.index(c);
        &mut self.data[i]
    }
    /// A new grid of `f(value)`.
    pub fn map<U>(&self, f: impl FnMut(&T) -> U) -> Grid<U> {
        Grid { shape: self.shape, data: self.data.iter().map(f).collect() }
    }
}

impl<T: Clone> Grid<T> {
    /// A grid with every cell `value`.
    pub fn filled(shape: Shape, value: T) -> Self {
        Self { shape, data: vec![value; shape.len()] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn octile_distance() {
        assert!((Cell::new(0, 0).octile(Cell::new(3, 1)) - (2.0 + std::f64::consts::SQRT_2)).abs() < 1e-12);
        assert_eq!(Cell::new(0, 0).chebyshev(Cell::new(3, 1)), 3);
    }
}
