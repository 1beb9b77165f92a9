//! The [`Planner`] extension point: optimal paths on a cost grid.
//!
//! Paths are 8-connected; the edge cost between neighbours `u`, `v` is
//! `step × (c[u] + c[v]) / 2` with `step` 1 or √2 (see [`CostGrid`]).

use crate::grid::{Cell, CostGrid, Shape};
use crate::nav::PathQuery;
use rayon::prelude::*;

/// An optimal path and its cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Cells from start to goal, both included.
    pub path: Vec<Cell>,
    /// Cost of the path under the grid it was planned on.
    pub cost: f64,
}

/// Costs of optimal paths from one start to every cell, with the
/// predecessor of each cell on its optimal path.
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceField {
    shape: Shape,
    start: Cell,
    dist: Vec<f64>,
    pred: Vec<u8>,
}

/// Neighbour offsets `(d_row, d_col)` in the order predecessor codes use.
pub const NEIGHBOURS: [(i32, i32); 8] = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)];

/// The predecessor code meaning "no predecessor" (the start, or unreached).
pub const NO_PRED: u8 = u8::MAX;

impl DistanceField {
    /// A field from its parts: `dist[i]` is the optimal cost to cell `i`
    /// (`inf` when unreached) and `pred[i]` the index into [`NEIGHBOURS`] of
    /// the step *from the predecessor to* cell `i` ([`NO_PRED`] for none).
    ///
    /// # Panics
    /// If the lengths do not match the shape.
    pub fn from_parts(shape: Shape, start: Cell, dist: Vec<f64>, pred: Vec<u8>) -> Self {
        assert!(dist.len() == shape.len() && pred.len() == shape.len(), "distance field sizes must match the grid");
        Self { shape, start, dist, pred }
    }
    /// The grid shape.
    pub fn shape(&self) -> Shape {
        self.shape
    }
    /// The start cell.
    pub fn start(&self) -> Cell {
        self.start
    }
    /// Optimal cost from the start to `c` (`inf` if unreachable).
    pub fn cost_to(&self, c: Cell) -> f64 {
        self.dist[self.shape.index(c)]
    }
    /// All costs, row-major.
    pub fn costs(&self) -> &[f64] {
        &self.dist
    }
    /// Predecessor codes, row-major.
    pub fn predecessors(&self) -> &[u8] {
        &self.pred
    }
    /// Mutable parts, for planners that fill a field in place.
    pub fn parts_mut(&mut self) -> (&mut Vec<f64>, &mut Vec<u8>, &mut Cell) {
        (&mut self.dist, &mut self.pred, &mut self.start)
    }
    /// The optimal path from the start to `goal`, or `None` if unreachable.
    pub fn path_to(&self, goal: Cell) -> Option<Vec<Cell>> {
        if !self.shape.contains(goal) || !self.cost_to(goal).is_finite() {
            return None;
        }
        let mut path = vec![goal];
        let mut c = goal;
        while c != self.start {
            let k = self.pred[self.shape.index(c)];
            let (dr, dc) = *NEIGHBOURS.get(k as usize)?;
            c = Cell::new((c.row as i32 - dr) as u32, (c.col as i32 - dc) as u32);
            path.push(c);
            if path.len() > self.shape.len() {
                return None; // a cycle would mean a corrupt field
            }
        }
        path.reverse();
        Some(path)
    }
}

/// Exact shortest paths on an 8-connected cost grid. `plan` and `distances`
/// are required; `plan_many` has a parallel default.
///
/// Implementations must be exact (return a minimum-cost path) and must not
/// allocate grid-sized buffers per query beyond what they return: keep
/// reusable workspaces inside the planner.
pub trait Planner: Send + Sync {
    /// Registry name, identical to the TOML `kind`.
    fn name(&self) -> &'static str;
    /// A minimum-cost path from `start` to `goal`, searching no further than needed.
    /// `None` only when the goal is unreachable or outside the grid.
    fn plan(&self, cost: &CostGrid, start: Cell, goal: Cell) -> Option<Plan>;
    /// Optimal costs from `start` to every cell.
    fn distances(&self, cost: &CostGrid, start: Cell) -> DistanceField;
    /// Plans every query (in parallel by default); result `i` answers `queries[i]`.
    fn plan_many(&self, cost: &CostGrid, queries: &[PathQuery]) -> Vec<Option<Plan>> {
        queries.par_iter().map(|q| self.plan(cost, q.start, q.goal)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_to_follows_predecessors() {
        let shape = Shape::new(1, 3);
        // start (0,0) -> (0,1) -> (0,2), each step "right" = NEIGHBOURS[4]
        let f = DistanceField::from_parts(shape, Cell::new(0, 0), vec![0.0, 1.0, 2.0], vec![NO_PRED, 4, 4]);
        assert_eq!(f.path_to(Cell::new(0, 2)).unwrap(), vec![Cell::new(0, 0), Cell::new(0, 1), Cell::new(0, 2)]);
        assert_eq!(f.path_to(Cell::new(0, 0)).unwrap(), vec![Cell::new(0, 0)]);
        assert!(f.path_to(Cell::new(1, 0)).is_none());
    }
}
