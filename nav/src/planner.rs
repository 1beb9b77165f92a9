//! The [`Planner`] extension point: optimal paths on a cost grid.
//!
//! Paths are 8-connected; the edge cost between neighbours `u`, `v` is
//! `step × (c[u] + c[v]) / 2` with `step` 1 or √2 (see [`CostGrid`]).

use crate::PathQuery;
use crate::grid::{Cell, CostGrid, Shape};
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
/// are required; `plan_many` has a parallel default and `plan_bounded`
/// (landmark-guided pairs) a default that ignores the bounds.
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
    /// Like [`Planner::plan`], with [`Landmarks`] whose distance fields were
    /// computed on a cost grid that is at most `cost` cell by cell (so they
    /// give lower bounds on every path cost under `cost`). A planner may use
    /// them to search less (ALT A*); the result must still be a minimum-cost
    /// path under `cost`. Default: ignores the bounds and calls `plan`.
    fn plan_bounded(&self, cost: &CostGrid, start: Cell, goal: Cell, bounds: &Landmarks) -> Option<Plan> {
        let _ = bounds;
        self.plan(cost, start, goal)
    }
}

/// Why [`Landmarks`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LandmarkError {
    /// No landmark, or more than [`Landmarks::MAX`].
    #[error("landmark count must be in 1..={max}, got {got}")]
    Count {
        /// The number asked for.
        got: usize,
        /// The largest supported count.
        max: usize,
    },
    /// A landmark cell outside the grid.
    #[error("landmark ({}, {}) is outside the {}x{} grid", cell.row, cell.col, shape.rows, shape.cols)]
    Outside {
        /// The landmark.
        cell: Cell,
        /// The grid's shape.
        shape: Shape,
    },
    /// A distance field with another shape, start, or a non-finite or negative cost.
    #[error("distance field of landmark {index} is not a finite one-to-all field of this grid from that landmark")]
    BadField {
        /// Index of the landmark.
        index: usize,
    },
}

/// Per-cell landmark distances for up to 4 landmarks: one 32-byte aligned
/// row, so a cell's bounds never straddle a cache line.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(32))]
pub struct Lanes4(pub [f64; 4]);

/// Per-cell landmark distances for 5 to 8 landmarks: one 64-byte aligned
/// row (one cache line).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(64))]
pub struct Lanes8(pub [f64; 8]);

impl Lanes4 {
    /// `max_l |self_l − other_l|`: the landmark (ALT) lower bound between two cells.
    #[inline]
    pub fn gap(&self, other: &Self) -> f64 {
        let (a, b) = (&self.0, &other.0);
        let m01 = (a[0] - b[0]).abs().max((a[1] - b[1]).abs());
        let m23 = (a[2] - b[2]).abs().max((a[3] - b[3]).abs());
        m01.max(m23)
    }
}

impl Lanes8 {
    /// `max_l |self_l − other_l|`: the landmark (ALT) lower bound between two cells.
    #[inline]
    pub fn gap(&self, other: &Self) -> f64 {
        let mut m = [0.0f64; 4];
        for (k, slot) in m.iter_mut().enumerate() {
            *slot = (self.0[k] - other.0[k]).abs().max((self.0[k + 4] - other.0[k + 4]).abs());
        }
        m[0].max(m[1]).max(m[2].max(m[3]))
    }
}

/// The landmark distances of every cell, in the padded layout of
/// [`CostGrid::padded_half`] (cell `(r, c)` at `(r + 1)·(cols + 2) + c + 1`;
/// border entries are zero). Unused lanes repeat landmark 0, which leaves
/// the maximum unchanged.
#[derive(Debug, Clone, PartialEq)]
pub enum LandmarkTable {
    /// 1 to 4 landmarks.
    Four(Vec<Lanes4>),
    /// 5 to 8 landmarks.
    Eight(Vec<Lanes8>),
}

/// Landmark lower bounds for ALT search (Goldberg & Harrelson 2005): the
/// optimal costs `D_l` from a few landmark cells `l` to every cell, under a
/// *base* cost grid. On any grid whose costs are at least the base costs
/// cell by cell (every edge costs at least its base cost, and edges are
/// symmetric), the triangle inequality gives the lower bound
/// `dist(v, g) ≥ max_l |D_l(g) − D_l(v)|`, which is admissible and
/// consistent. Build once per base grid and share it between queries.
#[derive(Debug, Clone, PartialEq)]
pub struct Landmarks {
    shape: Shape,
    cells: Vec<Cell>,
    table: LandmarkTable,
    max_dist: f64,
}

impl Landmarks {
    /// The largest supported number of landmarks.
    pub const MAX: usize = 8;

    /// Computes the fields with `planner.distances` on `base` (in parallel
    /// over landmarks; each field is one sequential search, so the result
    /// does not depend on the thread count) and interleaves them.
    pub fn build(planner: &dyn Planner, base: &CostGrid, cells: &[Cell]) -> Result<Self, LandmarkError> {
        Self::check_cells(base.shape(), cells)?;
        let fields: Vec<DistanceField> = cells.par_iter().map(|&l| planner.distances(base, l)).collect();
        Self::from_fields(base.shape(), cells, &fields)
    }

    fn check_cells(shape: Shape, cells: &[Cell]) -> Result<(), LandmarkError> {
        if cells.is_empty() || cells.len() > Self::MAX {
            return Err(LandmarkError::Count { got: cells.len(), max: Self::MAX });
        }
        if let Some(&cell) = cells.iter().find(|c| !shape.contains(**c)) {
            return Err(LandmarkError::Outside { cell, shape });
        }
        Ok(())
    }

    /// Interleaves precomputed one-to-all `fields` (field `l` from `cells[l]`).
    pub fn from_fields(shape: Shape, cells: &[Cell], fields: &[DistanceField]) -> Result<Self, LandmarkError> {
        Self::check_cells(shape, cells)?;
        if fields.len() != cells.len() {
            // a missing (or extra) field: name the first landmark without its own
            return Err(LandmarkError::BadField { index: fields.len().min(cells.len()) });
        }
        let mut max_dist = 0.0f64;
        for (index, (f, &l)) in fields.iter().zip(cells).enumerate() {
            let finite = f.costs().iter().all(|&d| d.is_finite() && d >= 0.0);
            if f.shape() != shape || f.start() != l || !finite {
                return Err(LandmarkError::BadField { index });
            }
            max_dist = f.costs().iter().fold(max_dist, |m, &d| m.max(d));
        }
        let width = shape.cols + 2;
        let n = width * (shape.rows + 2);
        let lane = |k: usize| if k < fields.len() { &fields[k] } else { &fields[0] };
        let fill = |row: &mut [f64], i: usize| {
            for (k, slot) in row.iter_mut().enumerate() {
                *slot = lane(k).costs()[i];
            }
        };
        let table = if cells.len() <= 4 {
            let mut t = vec![Lanes4::default(); n];
            for i in 0..shape.len() {
                fill(&mut t[Self::padded(width, shape.cell(i))].0, i);
            }
            LandmarkTable::Four(t)
        } else {
            let mut t = vec![Lanes8::default(); n];
            for i in 0..shape.len() {
                fill(&mut t[Self::padded(width, shape.cell(i))].0, i);
            }
            LandmarkTable::Eight(t)
        };
        Ok(Self { shape, cells: cells.to_vec(), table, max_dist })
    }

    #[inline]
    fn padded(width: usize, c: Cell) -> usize {
        (c.row as usize + 1) * width + c.col as usize + 1
    }

    /// `count` (1 to [`Landmarks::MAX`]) cells spread on the border of
    /// `shape`: the four corners first, then the four edge midpoints
    /// (duplicates on tiny grids are dropped, so fewer may come back).
    pub fn border_cells(shape: Shape, count: usize) -> Vec<Cell> {
        if shape.is_empty() {
            return Vec::new();
        }
        let (r, c) = ((shape.rows - 1) as u32, (shape.cols - 1) as u32);
        let (hr, hc) = (r / 2, c / 2);
        let order = [(0, 0), (r, c), (0, c), (r, 0), (0, hc), (r, hc), (hr, 0), (hr, c)];
        let mut out: Vec<Cell> = Vec::with_capacity(count);
        for &(row, col) in order.iter().take(count.min(Self::MAX)) {
            let cell = Cell::new(row, col);
            if !out.contains(&cell) {
                out.push(cell);
            }
        }
        out
    }

    /// The grid shape the fields are for.
    pub fn shape(&self) -> Shape {
        self.shape
    }
    /// The landmark cells.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }
    /// The interleaved padded table.
    pub fn table(&self) -> &LandmarkTable {
        &self.table
    }
    /// The largest landmark distance: rounding errors in the fields are a
    /// tiny multiple of it (see [`Landmarks::margin`]).
    pub fn max_dist(&self) -> f64 {
        self.max_dist
    }
    /// An absolute safety margin to subtract from bounds, `1e-12 × max_dist`:
    /// the computed fields can break the triangle inequality by rounding
    /// (about one ulp of a distance per edge), far below this.
    pub fn margin(&self) -> f64 {
        1e-12 * self.max_dist
    }
    /// The lower bound `max_l |D_l(a) − D_l(b)|` on the cost between two
    /// cells of the grid (before any margin); `None` outside the grid.
    pub fn lower_bound(&self, a: Cell, b: Cell) -> Option<f64> {
        if !self.shape.contains(a) || !self.shape.contains(b) {
            return None;
        }
        let w = self.shape.cols + 2;
        let (i, j) = (Self::padded(w, a), Self::padded(w, b));
        Some(match &self.table {
            LandmarkTable::Four(t) => t[i].gap(&t[j]),
            LandmarkTable::Eight(t) => t[i].gap(&t[j]),
        })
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

    /// Brute-force reference: `max_l |D_l(a) - D_l(b)|` straight from the fields.
    fn brute_bound(fields: &[DistanceField], a: Cell, b: Cell) -> f64 {
        fields.iter().map(|f| (f.cost_to(a) - f.cost_to(b)).abs()).fold(0.0, f64::max)
    }

    #[test]
    fn landmark_bounds_match_the_fields_and_are_admissible() {
        use crate::test_utils::SimpleDijkstra;
        let shape = Shape::new(9, 13);
        let costs: Vec<f64> = (0..shape.len()).map(|i| 1.0 + ((i * 7919) % 23) as f64 * 0.37).collect();
        let base = CostGrid::new(shape, costs).expect("positive costs");
        for count in [1, 3, 4, 5, 8] {
            let cells = Landmarks::border_cells(shape, count);
            assert_eq!(cells.len(), count);
            let lm = Landmarks::build(&SimpleDijkstra, &base, &cells).expect("valid landmarks");
            assert_eq!(matches!(lm.table(), LandmarkTable::Four(_)), count <= 4);
            let fields: Vec<DistanceField> = cells.iter().map(|&l| SimpleDijkstra.distances(&base, l)).collect();
            for i in (0..shape.len()).step_by(5) {
                let a = shape.cell(i);
                let truth = SimpleDijkstra.distances(&base, a);
                for j in 0..shape.len() {
                    let b = shape.cell(j);
                    let h = lm.lower_bound(a, b).expect("inside");
                    assert_eq!(h, brute_bound(&fields, a, b));
                    assert!(h - lm.margin() <= truth.cost_to(b), "bound {h} above the distance {}", truth.cost_to(b));
                }
            }
        }
    }

    #[test]
    fn landmark_errors() {
        use crate::test_utils::SimpleDijkstra;
        let shape = Shape::new(4, 5);
        let base = CostGrid::constant(shape, 1.0).expect("positive cost");
        assert!(matches!(Landmarks::build(&SimpleDijkstra, &base, &[]), Err(LandmarkError::Count { got: 0, .. })));
        let nine = vec![Cell::new(0, 0); 9];
        assert!(matches!(Landmarks::build(&SimpleDijkstra, &base, &nine), Err(LandmarkError::Count { got: 9, .. })));
        assert!(matches!(
            Landmarks::build(&SimpleDijkstra, &base, &[Cell::new(4, 0)]),
            Err(LandmarkError::Outside { .. })
        ));
        let f = SimpleDijkstra.distances(&base, Cell::new(1, 1));
        assert!(matches!(
            Landmarks::from_fields(shape, &[Cell::new(0, 0)], &[f]),
            Err(LandmarkError::BadField { index: 0 })
        ));
        assert!(matches!(
            Landmarks::from_fields(
                shape,
                &[Cell::new(0, 0), Cell::new(3, 4)],
                &[SimpleDijkstra.distances(&base, Cell::new(0, 0))]
            ),
            Err(LandmarkError::BadField { index: 1 })
        ));
        assert_eq!(Landmarks::border_cells(Shape::new(1, 1), 8), vec![Cell::new(0, 0)]);
        let lm = Landmarks::build(&SimpleDijkstra, &base, &[Cell::new(0, 0)]).expect("valid");
        assert_eq!(lm.lower_bound(Cell::new(0, 0), Cell::new(9, 9)), None);
    }

    #[test]
    fn default_plan_bounded_calls_plan() {
        use crate::test_utils::SimpleDijkstra;
        let shape = Shape::new(6, 7);
        let base = CostGrid::constant(shape, 2.0).expect("positive cost");
        let lm = Landmarks::build(&SimpleDijkstra, &base, &Landmarks::border_cells(shape, 4)).expect("valid");
        let (s, g) = (Cell::new(0, 1), Cell::new(5, 6));
        assert_eq!(SimpleDijkstra.plan_bounded(&base, s, g, &lm), SimpleDijkstra.plan(&base, s, g));
    }
}
