//! The [`Oracle`] extension point: the teacher.

use crate::domain::Domain;
use crate::error::{Error, PluginError};
use crate::rng::StreamRng;
use crate::world::Scene;

/// Answers queries: a demonstration for a start/goal pair, a yes/no label for
/// an executed segment, a corrective demonstration for a segment.
///
/// Only [`Oracle::answer`] is required. Oracles take `&self` so that the arms
/// of one repetition can share one teacher in parallel; an oracle with state
/// (a human at the terminal) keeps it behind a lock. Only the experiment loop
/// talks to the oracle: strategies return queries, the loop asks them, counts
/// them and logs them.
pub trait Oracle<D: Domain>: Send + Sync {
    /// Registry name, identical to the TOML `kind`.
    fn name(&self) -> &'static str;
    /// The answer to `query`; `rng` models the teacher's variability.
    fn answer(&self, query: &D::Query, rng: &mut StreamRng) -> Result<D::Answer, PluginError>;
    /// Answers `queries[i]` with `rngs[i]`, for a batch such as a validation
    /// set. The default answers them one by one in parallel; an oracle may
    /// override it to share work (the noise-free `optimal-expert` plans pairs
    /// with a common start with one one-to-all search), as long as every
    /// answer is one [`Oracle::answer`] could give.
    fn answer_many(&self, queries: &[D::Query], rngs: &mut [StreamRng]) -> Result<Vec<D::Answer>, PluginError>
    where
        D::Query: Sync,
        D::Answer: Send,
    {
        use rayon::prelude::*;
        queries.par_iter().zip(rngs.par_iter_mut()).map(|(q, rng)| self.answer(q, rng)).collect()
    }
    /// What a simulated teacher knows that the evaluation may use (the true
    /// cost). `None` for a real teacher; metrics that need it are then omitted.
    fn reference(&self) -> Option<&D::Reference> {
        None
    }
}

/// Builds the oracle of one world; the registry entry of an oracle kind
/// returns one of these, so `alfd validate` checks params without a world.
pub trait OracleFactory<D: Domain>: Send + Sync {
    /// The oracle for `scene` (the only place besides evaluation that
    /// receives the world's truth).
    fn make(&self, scene: &Scene<D>) -> Result<Box<dyn Oracle<D>>, Error>;
}
