//! Small, fully known pieces for tests and doc examples: a two-terrain
//! world, a plain reference Dijkstra, an oracle that demonstrates optimal
//! paths under a given cost and a constant learner.
//!
//! ```
//! use alfd_nav::test_utils::*;
//! use alfd_nav::prelude::*;
//! let scene = two_terrain_scene(Shape::new(12, 12));
//! let oracle = PlanningOracle::new(two_terrain_cost(&scene));
//! let q = PathQuery::new(Cell::new(0, 0), Cell::new(11, 11));
//! let demo = oracle.answer(&q, &mut alfd_framework::rng::stream(0, "t", 0)).unwrap();
//! assert_eq!(demo.path.first(), Some(&q.start));
//! assert_eq!(demo.path.last(), Some(&q.goal));
//! ```

use crate::grid::{Cell, CostGrid, FeatureRaster, Grid, Shape};
use crate::planner::{DistanceField, NEIGHBOURS, NO_PRED, Plan, Planner};
use crate::{ClassMap, Demonstration, NavModel, NavTruth, NavView, Navigation, PathQuery};
use alfd_framework::domain::Domain;
use alfd_framework::error::PluginError;
use alfd_framework::learner::Learner;
use alfd_framework::oracle::Oracle;
use alfd_framework::rng::StreamRng;
use alfd_framework::world::Scene;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::Arc;

/// A plain binary-heap Dijkstra: slow, obviously correct, the reference the
/// fast planners are tested against.
#[derive(Debug, Clone, Copy, Default)]
pub struct SimpleDijkstra;

#[derive(PartialEq)]
struct Key(f64);
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

impl SimpleDijkstra {
    fn search(cost: &CostGrid, start: Cell, goal: Option<Cell>) -> DistanceField {
        let s = cost.shape();
        let mut dist = vec![f64::INFINITY; s.len()];
        let mut pred = vec![NO_PRED; s.len()];
        let mut done = vec![false; s.len()];
        let mut heap = BinaryHeap::new();
        dist[s.index(start)] = 0.0;
        heap.push((Reverse(Key(0.0)), s.index(start)));
        while let Some((Reverse(Key(d)), u)) = heap.pop() {
            if done[u] {
                continue;
            }
            done[u] = true;
            let cu = s.cell(u);
            if Some(cu) == goal {
                break;
            }
            for (k, &(dr, dc)) in NEIGHBOURS.iter().enumerate() {
                let (r, c) = (cu.row as i64 + i64::from(dr), cu.col as i64 + i64::from(dc));
                if r < 0 || c < 0 || r >= s.rows as i64 || c >= s.cols as i64 {
                    continue;
                }
                let cv = Cell::new(r as u32, c as u32);
                let v = s.index(cv);
                let nd = d + cost.edge_cost(cu, cv);
                if nd < dist[v] {
                    dist[v] = nd;
                    pred[v] = k as u8;
                    heap.push((Reverse(Key(nd)), v));
                }
            }
        }
        DistanceField::from_parts(s, start, dist, pred)
    }
}

impl Planner for SimpleDijkstra {
    fn name(&self) -> &'static str {
        "simple-dijkstra"
    }
    fn plan(&self, cost: &CostGrid, start: Cell, goal: Cell) -> Option<Plan> {
        if !cost.shape().contains(start) || !cost.shape().contains(goal) {
            return None;
        }
        let f = Self::search(cost, start, Some(goal));
        let path = f.path_to(goal)?;
        Some(Plan { cost: f.cost_to(goal), path })
    }
    fn distances(&self, cost: &CostGrid, start: Cell) -> DistanceField {
        Self::search(cost, start, None)
    }
}

/// A world of two terrains: cheap "road" in a band of columns across the
/// map and on the top rows, expensive "grass" elsewhere. Features: a
/// road indicator, a grass indicator and a constant band.
pub fn two_terrain_scene(shape: Shape) -> Scene<Navigation> {
    let road = |c: Cell| {
        let band = shape.cols / 3;
        (c.col as usize >= band && (c.col as usize) < band + 2.max(shape.cols / 8)) || c.row < 2
    };
    let classes = Grid::from_fn(shape, |c| u8::from(!road(c)));
    let mut data = Vec::with_capacity(shape.len() * 3);
    for &k in classes.as_slice() {
        data.extend_from_slice(&[f32::from(1 - k), f32::from(k), 1.0]);
    }
    let names = vec!["road".to_string(), "grass".to_string(), "one".to_string()];
    let features = FeatureRaster::new(shape, names, data).expect("two-terrain features are finite and sized");
    let view = NavView {
        features: Arc::new(features),
        planner: Arc::new(SimpleDijkstra),
        cell_size_m: 1.0,
        min_separation: 2,
    };
    let truth = NavTruth {
        classes: Some(Arc::new(ClassMap {
            classes,
            names: vec!["road".into(), "grass".into()],
            colors: vec![[120, 120, 120], [60, 160, 60]],
        })),
        slope_deg: None,
        true_cost: None,
    };
    Scene { view: Arc::new(view), truth: Arc::new(truth) }
}

/// The true cost of [`two_terrain_scene`]: 1 on road, 8 on grass.
pub fn two_terrain_cost(scene: &Scene<Navigation>) -> CostGrid {
    let classes = &scene.truth.classes.as_ref().expect("two-terrain scene has classes").classes;
    let costs = classes.as_slice().iter().map(|&k| if k == 0 { 1.0 } else { 8.0 }).collect();
    CostGrid::new(classes.shape(), costs).expect("costs are positive")
}

/// Demonstrates optimal paths under a fixed cost.
pub struct PlanningOracle {
    cost: CostGrid,
}

impl PlanningOracle {
    /// An oracle for `cost`.
    pub fn new(cost: CostGrid) -> Self {
        Self { cost }
    }
}

impl Oracle<Navigation> for PlanningOracle {
    fn name(&self) -> &'static str {
        "planning-oracle"
    }
    fn answer(&self, q: &PathQuery, _rng: &mut StreamRng) -> Result<Demonstration, PluginError> {
        let plan = SimpleDijkstra
            .plan(&self.cost, q.start, q.goal)
            .ok_or_else(|| PluginError::failed("planning-oracle", "query outside the grid"))?;
        Ok(Demonstration { query: *q, path: plan.path })
    }
    fn reference(&self) -> Option<&CostGrid> {
        Some(&self.cost)
    }
}

/// Always the same constant cost.
#[derive(Debug, Clone, Copy)]
pub struct ConstantLearner(pub f64);

impl Learner<Navigation> for ConstantLearner {
    fn name(&self) -> &'static str {
        "constant"
    }
    fn fit(
        &self,
        view: &NavView,
        data: &<Navigation as Domain>::Dataset,
        _rng: &mut StreamRng,
    ) -> Result<NavModel, PluginError> {
        let cost = Arc::new(
            CostGrid::constant(view.shape(), self.0).map_err(|e| PluginError::failed("constant", e.to_string()))?,
        );
        let encountered =
            data.demos.iter().flat_map(|d| d.path.iter().map(|&c| view.shape().index(c) as u32)).collect();
        Ok(NavModel { initial: Arc::clone(&cost), cost, encountered: Arc::new(encountered), diagnostics: Vec::new() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simple_dijkstra_prefers_road() {
        let scene = two_terrain_scene(Shape::new(16, 16));
        let cost = two_terrain_cost(&scene);
        let p = SimpleDijkstra.plan(&cost, Cell::new(15, 6), Cell::new(0, 15)).unwrap();
        assert!((cost.path_cost(&p.path) - p.cost).abs() < 1e-9);
        // the straight line crosses only grass; the optimum is cheaper
        assert!(p.cost < 8.0 * Cell::new(15, 6).octile(Cell::new(0, 15)));
        let f = SimpleDijkstra.distances(&cost, Cell::new(15, 6));
        assert!((f.cost_to(Cell::new(0, 15)) - p.cost).abs() < 1e-9);
    }
}
