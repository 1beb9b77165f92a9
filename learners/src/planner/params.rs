//! Parameters of the grid planners.

use super::search::QueueKind;
use alfd_framework::error::ParamError;
use alfd_framework::params::{Params, check};
use serde::{Deserialize, Serialize};

/// How [`DijkstraPlanner`](super::DijkstraPlanner) answers a single pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PairSearch {
    /// Forward search from the start and backward search from the goal,
    /// stopped once the two queue minima sum to at least the best meeting
    /// cost (exact; settles about two half-radius regions instead of one
    /// full-radius region).
    #[default]
    Bidirectional,
    /// One forward search from the start, stopped when the goal is settled.
    Forward,
}

impl PairSearch {
    /// The TOML spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Bidirectional => "bidirectional",
            Self::Forward => "forward",
        }
    }
}

alfd_framework::params! {
    /// Parameters of [`DijkstraPlanner`](super::DijkstraPlanner).
    #[derive(Debug, Clone, PartialEq)]
    pub struct DijkstraParams {
        /// priority queue, all exact: "bucket" (Dial buckets of width min_cost; when sqrt(2) max_cost / min_cost >
        /// 65533, two nested rings of them), "radix" (radix heap on the f64 key bits) or "binary" (binary heap, for
        /// comparison)
        pub queue: QueueKind = QueueKind::Bucket,
        /// single-pair search, both exact: "bidirectional" (from both ends, stopped when the queue minima sum to
        /// the best meeting cost) or "forward" (from the start until the goal is settled)
        pub pair: PairSearch = PairSearch::Bidirectional,
    }
}

impl Params for DijkstraParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::one_of("queue", self.queue.as_str(), &["bucket", "radix", "binary"])?;
        check::one_of("pair", self.pair.as_str(), &["bidirectional", "forward"])
    }
}

alfd_framework::params! {
    /// Parameters of [`AStarPlanner`](super::AStarPlanner).
    #[derive(Debug, Clone, PartialEq)]
    pub struct AStarParams {
        /// priority queue of the A* pair search, all exact: "bucket" (buckets of width min_cost on g + h,
        /// re-expanding improved cells; radix when sqrt(2) (max_cost + min_cost) / min_cost > 65533), "radix"
        /// (radix heap on the f64 key bits) or "binary" (binary heap, for comparison)
        pub queue: QueueKind = QueueKind::Bucket,
    }
}

impl Params for AStarParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::one_of("queue", self.queue.as_str(), &["bucket", "radix", "binary"])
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
    fn every_queue_is_valid_for_both() {
        for queue in [QueueKind::Bucket, QueueKind::Radix, QueueKind::Binary] {
            assert!(AStarParams { queue }.validate().is_ok());
            for pair in [PairSearch::Bidirectional, PairSearch::Forward] {
                assert!(DijkstraParams { queue, pair }.validate().is_ok());
            }
        }
    }

    #[test]
    fn queue_parses_from_toml_and_rejects_unknown() {
        let p: DijkstraParams = toml::from_str("queue = \"radix\"").unwrap();
        assert_eq!(p.queue, QueueKind::Radix);
        assert!(toml::from_str::<DijkstraParams>("queue = \"fibonacci\"").is_err());
        assert!(toml::from_str::<DijkstraParams>("heap = \"radix\"").is_err());
        assert_eq!(toml::from_str::<DijkstraParams>("").unwrap(), DijkstraParams::default());
        let p: DijkstraParams = toml::from_str("pair = \"forward\"").unwrap();
        assert_eq!((p.queue, p.pair), (QueueKind::Bucket, PairSearch::Forward));
        assert!(toml::from_str::<DijkstraParams>("pair = \"both\"").is_err());
    }
}
