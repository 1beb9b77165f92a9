//! [`DijkstraPlanner`]: exact Dijkstra on the padded grid layout.

use super::bidir::{self, BiPool};
use super::params::{DijkstraParams, PairSearch};
use super::search::{self, QueueKind, WorkspacePool};
use super::{PlannerError, plan_bounded_with, plan_grouped};
use alfd_framework::error::ParamError;
use alfd_framework::params::Params;
use alfd_nav::PathQuery;
use alfd_nav::grid::{Cell, CostGrid};
use alfd_nav::planner::{DistanceField, Landmarks, Plan, Planner};

/// Exact 8-connected Dijkstra: single pair by bidirectional search (or a
/// forward search with early stop at the goal), one-to-all distance fields,
/// and grouped batches.
///
/// Thread-safe: concurrent queries each take a reusable workspace from an
/// internal pool, so no query allocates grid-sized buffers beyond what it
/// returns (and [`DijkstraPlanner::distances_into`] not even that).
///
/// ```
/// use alfd_nav::prelude::*;
/// use alfd_learners::planner::{DijkstraParams, DijkstraPlanner};
/// let cost = CostGrid::new(Shape::new(2, 3), vec![1.0, 9.0, 1.0, 1.0, 1.0, 1.0]).unwrap();
/// let planner = DijkstraPlanner::new(DijkstraParams::default()).unwrap();
/// let plan = planner.plan(&cost, Cell::new(0, 0), Cell::new(0, 2)).unwrap();
/// assert_eq!(plan.path, vec![Cell::new(0, 0), Cell::new(1, 1), Cell::new(0, 2)]);
/// assert!((plan.cost - 2.0 * std::f64::consts::SQRT_2).abs() < 1e-12);
/// ```
#[derive(Debug, Default)]
pub struct DijkstraPlanner {
    queue: QueueKind,
    pair: PairSearch,
    pool: WorkspacePool,
    bi_pool: BiPool,
}

impl DijkstraPlanner {
    /// A planner with validated `params`.
    pub fn new(params: DijkstraParams) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self { queue: params.queue, pair: params.pair, pool: WorkspacePool::default(), bi_pool: BiPool::default() })
    }

    /// The queue this planner asked for (the bucket queue may still fall
    /// back to the radix heap on a grid with a very wide cost range).
    pub fn queue(&self) -> QueueKind {
        self.queue
    }

    /// How single pairs are searched.
    pub fn pair_search(&self) -> PairSearch {
        self.pair
    }

    /// Fills a caller-owned `field` with the optimal costs from `start` to
    /// every cell, reusing its buffers (no allocation when it already has the
    /// grid's size). A start outside the grid gives an all-unreached field.
    pub fn distances_into(&self, cost: &CostGrid, start: Cell, field: &mut DistanceField) -> Result<(), PlannerError> {
        if field.shape() != cost.shape() {
            return Err(PlannerError::FieldShape { field: field.shape(), grid: cost.shape() });
        }
        search::dijkstra_all_into(&self.pool, cost, self.queue, start, field);
        Ok(())
    }
}

impl Planner for DijkstraPlanner {
    fn name(&self) -> &'static str {
        "dijkstra"
    }

    fn plan(&self, cost: &CostGrid, start: Cell, goal: Cell) -> Option<Plan> {
        let shape = cost.shape();
        if !shape.contains(start) || !shape.contains(goal) {
            return None;
        }
        let (path, cost) = match self.pair {
            PairSearch::Bidirectional => bidir::bidirectional_pair(&self.bi_pool, cost, self.queue, start, goal)?,
            PairSearch::Forward => search::dijkstra_pair(&self.pool, cost, self.queue, start, goal),
        };
        Some(Plan { path, cost })
    }

    /// A* with the landmark lower bounds (ALT, label-correcting, exact); a
    /// plain [`Planner::plan`] when `bounds` are for another grid shape.
    fn plan_bounded(&self, cost: &CostGrid, start: Cell, goal: Cell, bounds: &Landmarks) -> Option<Plan> {
        plan_bounded_with(&self.pool, self.queue, cost, start, goal, bounds, || self.plan(cost, start, goal))
    }

    fn distances(&self, cost: &CostGrid, start: Cell) -> DistanceField {
        let mut field = search::unreached_field(cost.shape(), start);
        search::dijkstra_all_into(&self.pool, cost, self.queue, start, &mut field);
        field
    }

    fn plan_many(&self, cost: &CostGrid, queries: &[PathQuery]) -> Vec<Option<Plan>> {
        plan_grouped(&self.pool, self.queue, cost, queries, |s, g| self.plan(cost, s, g))
    }
}
