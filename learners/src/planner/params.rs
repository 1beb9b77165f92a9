//! Parameters of the grid planners.

use super::search::QueueKind;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};
use serde::{Deserialize, Serialize};

/// Parameters of [`DijkstraPlanner`](super::DijkstraPlanner).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DijkstraParams {
    /// Priority queue: `bucket` (default; falls back to `radix` when the cost
    /// range is too wide), `radix` or `binary`.
    pub queue: QueueKind,
}

impl Default for DijkstraParams {
    fn default() -> Self {
        Self { queue: QueueKind::Bucket }
    }
}

impl Params for DijkstraParams {
    const DOCS: &'static [(&'static str, &'static str)] = &[(
        "queue",
        "priority queue, all exact: \"bucket\" (Dial buckets of width min_cost; radix when sqrt(2) max_cost / \
         min_cost > 65533), \"radix\" (radix heap on the f64 key bits) or \"binary\" (binary heap, for comparison)",
    )];

    fn validate(&self) -> Result<(), ParamError> {
        check::one_of("queue", self.queue.as_str(), &["bucket", "radix", "binary"])
    }
}

/// Parameters of [`AStarPlanner`](super::AStarPlanner).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AStarParams {
    /// Priority queue of the pair search: `radix` (default) or `binary`.
    /// Searches that share a start in `plan_many` and `distances` run
    /// Dijkstra with the bucket queue.
    pub queue: QueueKind,
}

impl Default for AStarParams {
    fn default() -> Self {
        Self { queue: QueueKind::Radix }
    }
}

impl Params for AStarParams {
    const DOCS: &'static [(&'static str, &'static str)] = &[(
        "queue",
        "priority queue of the A* pair search: \"radix\" (radix heap on the f64 key bits) or \"binary\" \
         (binary heap, for comparison); the bucket queue is not exact for A* keys",
    )];

    fn validate(&self) -> Result<(), ParamError> {
        check::one_of("queue", self.queue.as_str(), &["radix", "binary"])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert!(DijkstraParams::default().validate().is_ok());
        assert!(AStarParams::default().validate().is_ok());
    }

    #[test]
    fn astar_rejects_bucket_queue() {
        let e = AStarParams { queue: QueueKind::Bucket }.validate().unwrap_err();
        assert_eq!(e.field, "queue");
        assert!(AStarParams { queue: QueueKind::Binary }.validate().is_ok());
    }

    #[test]
    fn queue_parses_from_toml_and_rejects_unknown() {
        let p: DijkstraParams = toml::from_str("queue = \"radix\"").unwrap();
        assert_eq!(p.queue, QueueKind::Radix);
        assert!(toml::from_str::<DijkstraParams>("queue = \"fibonacci\"").is_err());
        assert!(toml::from_str::<DijkstraParams>("heap = \"radix\"").is_err());
        assert_eq!(toml::from_str::<DijkstraParams>("").unwrap(), DijkstraParams::default());
    }
}
