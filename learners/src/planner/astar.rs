//! [`AStarPlanner`]: exact A* with the octile heuristic.

use super::params::AStarParams;
use super::search::{self, QueueKind, WorkspacePool};
use super::{PlannerError, plan_bounded_with, plan_grouped};
use alfd_framework::error::ParamError;
use alfd_framework::params::Params;
use alfd_nav::PathQuery;
use alfd_nav::grid::{Cell, CostGrid};
use alfd_nav::planner::{DistanceField, Landmarks, Plan, Planner};

/// Exact 8-connected A*: the heuristic is the octile distance to the goal
/// times the grid's smallest cost ([`CostGrid::min_cost`]), admissible and
/// consistent because every step of length `s` (1 or √2) costs at least
/// `s · min_cost`. One-to-all fields and pair batches sharing a start are
/// computed by Dijkstra (a heuristic needs one goal).
///
/// ```
/// use alfd_nav::prelude::*;
/// use alfd_learners::planner::{AStarParams, AStarPlanner};
/// let cost = CostGrid::new(Shape::new(2, 3), vec![1.0, 9.0, 1.0, 1.0, 1.0, 1.0]).unwrap();
/// let planner = AStarPlanner::new(AStarParams::default()).unwrap();
/// let plan = planner.plan(&cost, Cell::new(0, 0), Cell::new(0, 2)).unwrap();
/// assert!((plan.cost - 2.0 * std::f64::consts::SQRT_2).abs() < 1e-12);
/// assert_eq!(plan.cost, cost.path_cost(&plan.path));
/// ```
#[derive(Debug)]
pub struct AStarPlanner {
    queue: QueueKind,
    pool: WorkspacePool,
}

impl Default for AStarPlanner {
    fn default() -> Self {
        Self { queue: AStarParams::default().queue, pool: WorkspacePool::default() }
    }
}

impl AStarPlanner {
    /// A planner with validated `params`.
    pub fn new(params: AStarParams) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self { queue: params.queue, pool: WorkspacePool::default() })
    }

    /// Fills a caller-owned `field` with the optimal costs from `start` to
    /// every cell (by Dijkstra), reusing its buffers.
    pub fn distances_into(&self, cost: &CostGrid, start: Cell, field: &mut DistanceField) -> Result<(), PlannerError> {
        if field.shape() != cost.shape() {
            return Err(PlannerError::FieldShape { field: field.shape(), grid: cost.shape() });
        }
        search::dijkstra_all_into(&self.pool, cost, QueueKind::Bucket, start, field);
        Ok(())
    }
}

impl Planner for AStarPlanner {
    fn name(&self) -> &'static str {
        "a-star"
    }

    fn plan(&self, cost: &CostGrid, start: Cell, goal: Cell) -> Option<Plan> {
        let shape = cost.shape();
        if !shape.contains(start) || !shape.contains(goal) {
            return None;
        }
        let (path, cost) = search::astar_pair(&self.pool, cost, self.queue, start, goal);
        Some(Plan { path, cost })
    }

    /// A* with the landmark lower bounds (ALT, label-correcting, exact); a
    /// plain [`Planner::plan`] when `bounds` are for another grid shape.
    fn plan_bounded(&self, cost: &CostGrid, start: Cell, goal: Cell, bounds: &Landmarks) -> Option<Plan> {
        plan_bounded_with(&self.pool, self.queue, cost, start, goal, bounds, || self.plan(cost, start, goal))
    }

    fn distances(&self, cost: &CostGrid, start: Cell) -> DistanceField {
        let mut field = search::unreached_field(cost.shape(), start);
        search::dijkstra_all_into(&self.pool, cost, QueueKind::Bucket, start, &mut field);
        field
    }

    fn plan_many(&self, cost: &CostGrid, queries: &[PathQuery]) -> Vec<Option<Plan>> {
        plan_grouped(&self.pool, QueueKind::Bucket, cost, queries, |s, g| self.plan(cost, s, g))
    }
}
