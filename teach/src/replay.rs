//! `replay`: answers a run from the `answers.jsonl` of an earlier one.
//!
//! Every answer an external teacher gave (a person at the teaching page, a
//! robot through the file exchange) is recorded in the run folder's
//! `answers.jsonl` ([`alfd_framework::answers`]). With `[oracle] kind =
//! "replay"` and `file` naming that file, the loop's questions are answered
//! from it: the answer recorded for the same place in the run (repetition,
//! part, arm, round, index), provided the query asked there is the recorded
//! one. Same config and seed → the same files, byte for byte (metrics,
//! maps, training sets, and `answers.jsonl` itself, which a replay records
//! again). With another learner or strategy the run replays as long as it
//! asks the same questions, and stops with an error naming the file, the
//! line, the recorded query and the asked one where it does not.
//!
//! `reference` optionally names a simulated oracle (e.g. `{ kind =
//! "optimal-expert" }`) whose hidden truth the evaluation may use, as it
//! would have in the recorded run; its answers are never asked for. Without
//! it a replay, like a person, has no reference, and metrics that need one
//! (true-cost regret) are omitted.

use alfd_framework::answers::{self, AnswerRecord};
use alfd_framework::config::PluginSpec;
use alfd_framework::domain::Domain;
use alfd_framework::error::{ConfigError, Error, ParamError, PluginError};
use alfd_framework::oracle::{Asked, Given, Oracle, OracleFactory, Part};
use alfd_framework::params::{ParamDocs, Params};
use alfd_framework::registry::BuildContext;
use alfd_framework::rng::StreamRng;
use alfd_framework::world::Scene;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

const NAME: &str = "replay";

/// Parameters of `replay`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReplayParams {
    /// The `answers.jsonl` to answer from (relative to the working directory).
    pub file: String,
    /// A simulated oracle whose reference (hidden truth) the evaluation uses.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<PluginSpec>,
}

// Written out by hand: `params!` takes no serde field attributes, and
// `reference` must stay out of the recorded config while unset.
impl ParamDocs for ReplayParams {
    const DOCS: &'static [(&'static str, &'static str)] = &[
        ("file", "the answers.jsonl of an earlier run (every answer it recorded) to answer from"),
        (
            "reference",
            "optional simulated oracle table (e.g. { kind = \"optimal-expert\" }) whose truth the metrics use",
        ),
    ];
}

impl Params for ReplayParams {
    fn validate(&self) -> Result<(), ParamError> {
        if self.file.trim().is_empty() {
            return Err(ParamError::new("file", "\"\"", "the path of a run's answers.jsonl"));
        }
        Ok(())
    }
}

/// Builds a [`Replay`] per world.
pub struct ReplayFactory<D: Domain> {
    file: PathBuf,
    reference: Option<Box<dyn OracleFactory<D>>>,
    /// The file's records, read once for every repetition.
    records: std::sync::OnceLock<Result<Arc<Records>, String>>,
}

impl<D: Domain> ReplayFactory<D> {
    /// The factory of `params`, building the reference oracle with `ctx`.
    pub fn build(params: ReplayParams, ctx: &BuildContext<'_>) -> Result<Self, ConfigError> {
        let reference = match &params.reference {
            Some(spec) => Some(D::plugins(ctx.registry).oracles.build(spec, ctx.registry, &ctx.key_of("reference"))?),
            None => None,
        };
        Ok(Self { file: PathBuf::from(params.file), reference, records: std::sync::OnceLock::new() })
    }
}

/// The records of one file, by where they were asked.
struct Records {
    file: PathBuf,
    by_place: HashMap<Asked, (usize, AnswerRecord)>,
}

impl<D: Domain> OracleFactory<D> for ReplayFactory<D> {
    fn make(&self, scene: &Scene<D>) -> Result<Box<dyn Oracle<D>>, Error> {
        let records = self
            .records
            .get_or_init(|| {
                let lines = answers::read_jsonl(&self.file).map_err(|e| e.to_string())?;
                let mut by_place = HashMap::new();
                for (line, r) in lines {
                    if let Some((first, _)) = by_place.insert(r.asked(), (line, r)) {
                        return Err(format!(
                            "{}: lines {first} and {line} record the same place in the run",
                            self.file.display()
                        ));
                    }
                }
                Ok(Arc::new(Records { file: self.file.clone(), by_place }))
            })
            .clone()
            .map_err(|m| PluginError::failed(NAME, m))?;
        let reference = self.reference.as_ref().map(|f| f.make(scene)).transpose()?;
        Ok(Box::new(Replay { records, reference }))
    }
}

/// Answers from a recorded run's `answers.jsonl`.
pub struct Replay<D: Domain> {
    records: Arc<Records>,
    reference: Option<Box<dyn Oracle<D>>>,
}

/// Where `at` is, in words: `repetition 0, arm novelty, round 2, query 1`.
fn place(at: &Asked) -> String {
    let arm = at.arm.as_deref().map(|a| format!("arm {a}"));
    let what = match (at.part, arm) {
        (Part::Validation, _) => "validation set".to_string(),
        (Part::Pool, _) => "augment pool".to_string(),
        (Part::SeedSet, None) => "shared seed set".to_string(),
        (Part::SeedSet, Some(arm)) => format!("{arm}, its seed set"),
        (Part::Round, arm) => format!("{}, round {}", arm.unwrap_or_default(), at.round),
    };
    format!("repetition {}, {what}, query {}", at.repetition, at.index)
}

impl<D: Domain> Replay<D> {
    fn lookup(&self, at: &Asked, query: &D::Query) -> Result<Given<D::Answer>, PluginError> {
        let file = self.records.file.display();
        let asked = serde_json::to_value(query).map_err(|e| PluginError::failed(NAME, e.to_string()))?;
        let Some((line, record)) = self.records.by_place.get(at) else {
            return Err(PluginError::failed(
                NAME,
                format!(
                    "{file}: no recorded answer for {} (the run asked {asked}); the file was recorded by a run \
                     that did not ask this question",
                    place(at)
                ),
            ));
        };
        if record.query != asked {
            return Err(PluginError::failed(
                NAME,
                format!(
                    "{file}, line {line}: the recorded query at {} is {} but the run asked {asked}; \
                     replay needs the recorded run's questions",
                    place(at),
                    record.query
                ),
            ));
        }
        let answer = serde_json::from_value(record.answer.clone()).map_err(|e| {
            PluginError::failed(NAME, format!("{file}, line {line}: field `answer` is not a {} answer: {e}", D::NAME))
        })?;
        Ok(Given { answer, teacher_seconds: record.teacher_seconds })
    }
}

impl<D: Domain> Oracle<D> for Replay<D> {
    fn name(&self) -> &'static str {
        NAME
    }
    fn answer(&self, _query: &D::Query, _rng: &mut StreamRng) -> Result<D::Answer, PluginError> {
        Err(PluginError::failed(NAME, "replay answers only the questions of an experiment run (it needs their place)"))
    }
    fn answer_at(&self, at: &Asked, query: &D::Query, _rng: &mut StreamRng) -> Result<Given<D::Answer>, PluginError> {
        self.lookup(at, query)
    }
    fn answer_many_at(
        &self,
        at: &Asked,
        queries: &[D::Query],
        _rngs: &mut [StreamRng],
    ) -> Result<Vec<Given<D::Answer>>, PluginError>
    where
        D::Query: Sync,
        D::Answer: Send,
    {
        queries.iter().enumerate().map(|(i, q)| self.lookup(&Asked { index: at.index + i, ..at.clone() }, q)).collect()
    }
    fn reference(&self) -> Option<&D::Reference> {
        self.reference.as_ref().and_then(|o| o.reference())
    }
    fn external(&self) -> bool {
        true
    }
}
