//! Path helpers shared by the navigation learners (LEARCH and MaxEnt IRL):
//! the demonstration check, the visit weights of a path and the sequential mean.

use alfd_nav::grid::{Cell, Shape};

/// Sequential mean (fixed order).
pub(crate) fn mean(v: &[f64]) -> f64 {
    if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
}

/// Checks that `path` is a non-empty 8-connected path inside `shape`.
pub(crate) fn check_path(shape: Shape, path: &[Cell]) -> Result<(), String> {
    if path.is_empty() {
        return Err("the path is empty".into());
    }
    for (k, &c) in path.iter().enumerate() {
        if !shape.contains(c) {
            return Err(format!(
                "cell {k} (row {}, column {}) is outside the {}x{} grid",
                c.row, c.col, shape.rows, shape.cols
            ));
        }
        if k > 0 && path[k - 1].chebyshev(c) != 1 {
            let a = path[k - 1];
            return Err(format!(
                "cells {} (row {}, column {}) and {k} (row {}, column {}) are not 8-neighbours",
                k - 1,
                a.row,
                a.col,
                c.row,
                c.col
            ));
        }
    }
    Ok(())
}

/// Visit weights of a path given as row-major indices: each edge of step
/// length s (1 or √2) gives s/2 to both its cells, so that
/// `Σ w · cost = path cost` under the mean-of-two-cells edge cost, and
/// `w` is exactly the derivative of the path cost by each cell's cost.
/// Entries are in path order (a cell visited twice appears twice).
pub fn visit_weights(shape: Shape, cells: &[u32]) -> Vec<(u32, f64)> {
    let mut out = Vec::with_capacity(cells.len());
    if cells.len() < 2 {
        return out;
    }
    let cols = shape.cols as u32;
    let half_step = |a: u32, b: u32| {
        let diag = a / cols != b / cols && a % cols != b % cols;
        if diag { 0.5 * std::f64::consts::SQRT_2 } else { 0.5 }
    };
    for k in 0..cells.len() {
        let mut w = 0.0;
        if k > 0 {
            w += half_step(cells[k - 1], cells[k]);
        }
        if k + 1 < cells.len() {
            w += half_step(cells[k], cells[k + 1]);
        }
        out.push((cells[k], w));
    }
    out
}
