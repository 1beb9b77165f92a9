//! The [`Oracle`] extension point: the teacher.

use crate::domain::Domain;
use crate::error::{Error, PluginError};
use crate::rng::StreamRng;
use crate::world::Scene;
use serde::{Deserialize, Serialize};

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
    /// The answer to `query`, asked at `at` in the run, with the teacher's
    /// time if the oracle knows it. The loop asks through this method.
    /// Default: [`Oracle::answer`], no time. An oracle that answers from a
    /// record (`replay`) or tells its teacher where a question comes from
    /// overrides it.
    fn answer_at(&self, at: &Asked, query: &D::Query, rng: &mut StreamRng) -> Result<Given<D::Answer>, PluginError> {
        let _ = at;
        Ok(Given { answer: self.answer(query, rng)?, teacher_seconds: None })
    }
    /// [`Oracle::answer_many`] asked at `at`: `queries[i]` has index
    /// `at.index + i`. Default: [`Oracle::answer_many`], no times.
    fn answer_many_at(
        &self,
        at: &Asked,
        queries: &[D::Query],
        rngs: &mut [StreamRng],
    ) -> Result<Vec<Given<D::Answer>>, PluginError>
    where
        D::Query: Sync,
        D::Answer: Send,
    {
        let _ = at;
        Ok(self.answer_many(queries, rngs)?.into_iter().map(|answer| Given { answer, teacher_seconds: None }).collect())
    }
    /// True when the answers come from outside the process (a person, a
    /// robot, a file, a record of them): the loop then writes every answer
    /// to the run's `answers.jsonl`. Default: false (a simulated teacher,
    /// whose answers are a function of the config and the seed).
    fn external(&self) -> bool {
        false
    }
    /// A permission question (the `stream` design with `arms[i].answer =
    /// "permission"`): may the robot execute its own plan for `query`?
    /// `execution` is what executing that plan would cost, priced by the
    /// evaluator against the truth the teacher knows. `None`: this teacher
    /// cannot answer permission questions (the default; a person, a file
    /// exchange), and such an arm stops with an error naming the oracle.
    fn permit(&self, query: &D::Query, execution: &crate::evaluator::Execution) -> Option<bool> {
        let _ = (query, execution);
        None
    }
}

/// Where in a run the loop asks a query. Together with the order of asking
/// it names every answer of a run, which is what `answers.jsonl` records and
/// a replay looks up.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Asked {
    /// The repetition.
    pub repetition: usize,
    /// What the answer is for.
    pub part: Part,
    /// The arm asking (`None` for what the arms share: the validation set,
    /// the shared seed set, the augment pool).
    pub arm: Option<String>,
    /// The round (0 for seed sets, the validation set and the pool).
    pub round: usize,
    /// The query's position among those asked at the same part, arm and round.
    pub index: usize,
}

/// What an answer is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Part {
    /// The evaluator's validation set.
    Validation,
    /// A seed set (shared, or an arm's own).
    SeedSet,
    /// The pool of the `augment` design.
    Pool,
    /// An active-learning round of an arm.
    Round,
}

/// An answer and what the teacher took to give it.
#[derive(Debug, Clone, PartialEq)]
pub struct Given<A> {
    /// The answer.
    pub answer: A,
    /// Seconds the teacher took (a person at a page); `None` when unknown
    /// or meaningless (a simulated teacher). Added to the training set's
    /// effort as `teacher_seconds`.
    pub teacher_seconds: Option<f64>,
}

/// Builds the oracle of one world; the registry entry of an oracle kind
/// returns one of these, so `alfd validate` checks params without a world.
pub trait OracleFactory<D: Domain>: Send + Sync {
    /// The oracle for `scene` (the only place besides evaluation that
    /// receives the world's truth).
    fn make(&self, scene: &Scene<D>) -> Result<Box<dyn Oracle<D>>, Error>;
}
