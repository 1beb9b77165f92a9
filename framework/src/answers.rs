//! `answers.jsonl`: every answer of a run, one JSON object a line.
//!
//! The loop records the answers of an [`Oracle::external`] oracle (a person,
//! a robot, a file) always, and those of a simulated one with
//! `output.answers = true`. Each line is an [`AnswerRecord`]: where the query
//! was asked ([`Asked`]: repetition, part, arm, round, index), the query, the
//! answer and the teacher's seconds. The file is ordered by repetition, then
//! the validation set, the shared seed set (or the `augment` pool), then the
//! arms in config order (each arm's own seed set, then its rounds), then the
//! index, however the arms were scheduled and whether the run was resumed;
//! so the same answers give the same file, byte for byte.
//!
//! The `replay` oracle (crate `alfd-teach`) answers a run from such a file.

use crate::domain::Domain;
use crate::error::{DataError, PluginError};
use crate::oracle::{Asked, Given, Oracle};
use crate::rng::StreamRng;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The file name in the run folder.
pub const FILE: &str = "answers.jsonl";

/// One line of `answers.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnswerRecord {
    /// The arm that asked (`null` for the validation set, the shared seed set and the pool).
    pub arm: Option<String>,
    /// The repetition.
    pub repetition: usize,
    /// What the answer is for: `validation`, `seed-set`, `pool` or `round`.
    pub part: crate::oracle::Part,
    /// The round (0 for seed sets, validation and pool).
    pub round: usize,
    /// Position among the queries of the same part, arm and round.
    pub index: usize,
    /// The query, as the domain serialises it.
    pub query: serde_json::Value,
    /// The answer, as the domain serialises it.
    pub answer: serde_json::Value,
    /// Seconds the teacher took, when known.
    pub teacher_seconds: Option<f64>,
}

impl AnswerRecord {
    /// The record of `given` for `query` asked at `at`.
    pub fn of<D: Domain>(at: &Asked, query: &D::Query, given: &Given<D::Answer>) -> Self {
        Self {
            arm: at.arm.clone(),
            repetition: at.repetition,
            part: at.part,
            round: at.round,
            index: at.index,
            query: serde_json::to_value(query).unwrap_or(serde_json::Value::Null),
            answer: serde_json::to_value(&given.answer).unwrap_or(serde_json::Value::Null),
            teacher_seconds: given.teacher_seconds,
        }
    }
    /// Where the query was asked.
    pub fn asked(&self) -> Asked {
        Asked {
            repetition: self.repetition,
            part: self.part,
            arm: self.arm.clone(),
            round: self.round,
            index: self.index,
        }
    }
}

/// The text of `answers.jsonl` (one record a line, in the given order).
pub fn to_jsonl(records: &[AnswerRecord]) -> Vec<u8> {
    let mut out = Vec::new();
    for r in records {
        // a record of JSON values and numbers always serialises
        if let Ok(line) = serde_json::to_vec(r) {
            out.extend(line);
            out.push(b'\n');
        }
    }
    out
}

/// The records of an `answers.jsonl` file with their 1-based line numbers
/// (blank lines skipped); a line that is not a record is an error naming
/// the file, the line and the column.
pub fn read_jsonl(path: &Path) -> Result<Vec<(usize, AnswerRecord)>, DataError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| DataError::Read { file: path.to_path_buf(), message: e.to_string() })?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let record: AnswerRecord = serde_json::from_str(line).map_err(|e| DataError::BadValue {
            file: path.to_path_buf(),
            row: i + 1,
            column: e.column().to_string(),
            message: format!("not an answer record: {e}"),
        })?;
        out.push((i + 1, record));
    }
    Ok(out)
}

/// Asks `oracle` at `at`, adding the answer's record to `log` when `record`.
pub fn ask<D: Domain>(
    oracle: &dyn Oracle<D>,
    at: &Asked,
    query: &D::Query,
    rng: &mut StreamRng,
    record: bool,
    log: &mut Vec<AnswerRecord>,
) -> Result<Given<D::Answer>, PluginError> {
    let given = oracle.answer_at(at, query, rng)?;
    if record {
        log.push(AnswerRecord::of::<D>(at, query, &given));
    }
    Ok(given)
}

/// An oracle as a plugin outside the loop (an evaluator building its
/// validation set) asks it: every query is asked at `at` with the next
/// index, and recorded when `record`. Calls to [`Oracle::answer`] are
/// numbered in the order they arrive, so they must come one at a time to be
/// reproducible; [`Oracle::answer_many`] numbers its batch by position.
pub struct Asking<'a, D: Domain> {
    inner: &'a dyn Oracle<D>,
    at: Asked,
    record: bool,
    next: AtomicUsize,
    log: Mutex<Vec<AnswerRecord>>,
}

impl<'a, D: Domain> Asking<'a, D> {
    /// Asks `inner` at `at` (its index is where numbering starts).
    pub fn new(inner: &'a dyn Oracle<D>, at: Asked, record: bool) -> Self {
        let next = AtomicUsize::new(at.index);
        Self { inner, at, record, next, log: Mutex::new(Vec::new()) }
    }
    /// The records, by index.
    pub fn into_records(self) -> Vec<AnswerRecord> {
        let mut log = self.log.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
        log.sort_by_key(|r| r.index);
        log
    }
    fn at(&self, index: usize) -> Asked {
        Asked { index, ..self.at.clone() }
    }
    fn keep(&self, records: impl IntoIterator<Item = AnswerRecord>) {
        if self.record {
            self.log.lock().unwrap_or_else(std::sync::PoisonError::into_inner).extend(records);
        }
    }
}

impl<D: Domain> Oracle<D> for Asking<'_, D> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn answer(&self, query: &D::Query, rng: &mut StreamRng) -> Result<D::Answer, PluginError> {
        let at = self.at(self.next.fetch_add(1, Ordering::SeqCst));
        let given = self.inner.answer_at(&at, query, rng)?;
        self.keep([AnswerRecord::of::<D>(&at, query, &given)]);
        Ok(given.answer)
    }
    fn answer_many(&self, queries: &[D::Query], rngs: &mut [StreamRng]) -> Result<Vec<D::Answer>, PluginError>
    where
        D::Query: Sync,
        D::Answer: Send,
    {
        let first = self.next.fetch_add(queries.len(), Ordering::SeqCst);
        let given = self.inner.answer_many_at(&self.at(first), queries, rngs)?;
        self.keep(
            queries.iter().zip(&given).enumerate().map(|(i, (q, g))| AnswerRecord::of::<D>(&self.at(first + i), q, g)),
        );
        Ok(given.into_iter().map(|g| g.answer).collect())
    }
    fn reference(&self) -> Option<&D::Reference> {
        self.inner.reference()
    }
    fn external(&self) -> bool {
        self.inner.external()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::oracle::Part;

    fn record(index: usize) -> AnswerRecord {
        AnswerRecord {
            arm: Some("a-1".into()),
            repetition: 2,
            part: Part::Round,
            round: 3,
            index,
            query: serde_json::json!({"start": {"row": 1, "col": 2}}),
            answer: serde_json::json!([0.1, 1e-300, 2.5]),
            teacher_seconds: Some(0.1 + 0.2),
        }
    }

    #[test]
    fn records_round_trip_exactly_and_bad_lines_name_file_and_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(FILE);
        let records = vec![record(0), record(1)];
        std::fs::write(&path, to_jsonl(&records)).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with(r#"{"arm":"a-1","repetition":2,"part":"round","round":3,"index":0,"#), "{text}");
        let back: Vec<AnswerRecord> = read_jsonl(&path).unwrap().into_iter().map(|(_, r)| r).collect();
        assert_eq!(back, records);
        assert_eq!(back[0].teacher_seconds.map(f64::to_bits), Some((0.1f64 + 0.2).to_bits()));
        std::fs::write(&path, format!("{}\n\n{{\"arm\": 3}}\n", text.lines().next().unwrap())).unwrap();
        let err = read_jsonl(&path).unwrap_err().to_string();
        assert!(err.contains(FILE) && err.contains("row 3"), "{err}");
    }
}
