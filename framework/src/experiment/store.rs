//! Checkpoints: every unit of work (one arm of a repetition, one subset
//! draw) sits behind a [`UnitStore`]. The loop asks `get_or_compute(key, ..)`
//! and never knows whether the unit came from an interrupted run's folder,
//! from memory (tests) or was computed now; a unit that does not decode
//! (never written by this version) is simply computed again.
//!
//! In a sharded run several processes share one store: a unit is
//! [reserved](UnitStore::reserve) before it is computed, and a unit another
//! process is computing is waited for ([`get_or_compute`]) or left for
//! later ([`try_get_or_compute`]).
//!
//! [`get_or_compute`]: UnitStore::get_or_compute
//! [`try_get_or_compute`]: UnitStore::try_get_or_compute

use super::arm::{Answered, ArmResult, QueryRecord, SavedExample, StopRecord};
use crate::answers::AnswerRecord;
use crate::domain::Domain;
use crate::error::{ConfigError, Error};
use crate::metrics::Measurement;
use crate::output::{PartialRun, RunDir};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Where finished units are kept, by key (`rep0/arm/novelty`).
pub(crate) trait UnitStore: Sync {
    /// The bytes of unit `key`, if it is finished.
    fn load(&self, key: &str) -> Option<Vec<u8>>;
    /// Keeps the finished unit `key`.
    fn save(&self, key: &str, bytes: &[u8]) -> Result<(), Error>;
    /// Reserves unit `key` for this process before it computes it.
    /// Default: always ours (one process writes the store).
    fn reserve(&self, _key: &str) -> Result<Reserved, Error> {
        Ok(Reserved::Ours)
    }
    /// Ends the reservation of `key` (after saving it, or after a failure).
    fn release(&self, _key: &str) {}
    /// Waits a moment before looking at a busy unit again.
    fn pause(&self) {}
}

/// Whether this process may compute a unit now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Reserved {
    /// Reserved for us.
    Ours,
    /// Another process is computing it.
    Busy,
}

impl dyn UnitStore + '_ {
    /// The finished unit `key`, if there is one that decodes.
    pub(crate) fn get<T: DeserializeOwned>(&self, key: &str) -> Option<T> {
        serde_json::from_slice(&self.load(key)?).ok()
    }

    /// The finished unit `key`, or `compute()` saved under `key`; while
    /// another process computes it, waits for it (or for its claim to lapse).
    pub(crate) fn get_or_compute<T: Serialize + DeserializeOwned>(
        &self,
        key: &str,
        compute: impl FnOnce() -> Result<T, Error>,
    ) -> Result<T, Error> {
        let mut compute = Some(compute);
        loop {
            if let Some(done) = self.try_get_or_compute(key, &mut compute)? {
                return Ok(done);
            }
            self.pause();
        }
    }

    /// The finished unit `key`, or `compute()` saved under `key`; while
    /// another process computes it, waits for it if `wait`
    /// ([`get_or_compute`](Self::get_or_compute)), else gives `None` and
    /// leaves it for a later pass ([`try_get_or_compute`](Self::try_get_or_compute)).
    pub(crate) fn fetch<T: Serialize + DeserializeOwned>(
        &self,
        key: &str,
        wait: bool,
        compute: impl FnOnce() -> Result<T, Error>,
    ) -> Result<Option<T>, Error> {
        if wait {
            self.get_or_compute(key, compute).map(Some)
        } else {
            self.try_get_or_compute(key, &mut Some(compute))
        }
    }

    /// The finished unit `key`, or `compute()` saved under `key`; `None`
    /// (and `compute` not called) while another process computes it.
    pub(crate) fn try_get_or_compute<T: Serialize + DeserializeOwned, F: FnOnce() -> Result<T, Error>>(
        &self,
        key: &str,
        compute: &mut Option<F>,
    ) -> Result<Option<T>, Error> {
        if let Some(done) = self.get(key) {
            return Ok(Some(done));
        }
        if self.reserve(key)? == Reserved::Busy {
            return Ok(None);
        }
        // finished by another process between the look and the reservation
        if let Some(done) = self.get(key) {
            self.release(key);
            return Ok(Some(done));
        }
        let result = match compute.take() {
            Some(f) => f().and_then(|value| {
                let json = serde_json::to_vec(&value)
                    .map_err(|e| Error::Render { name: format!("checkpoint unit {key}"), message: e.to_string() })?;
                self.save(key, &json)?;
                Ok(value)
            }),
            None => Err(Error::Plugin(crate::error::PluginError::failed(
                "experiment",
                format!("unit {key} was computed twice in one process (a bug in the store)"),
            ))),
        };
        self.release(key);
        result.map(Some)
    }
}

/// The checkpoint units of a run folder (`.checkpoint/units/`).
impl UnitStore for RunDir {
    fn load(&self, key: &str) -> Option<Vec<u8>> {
        self.unit(key)
    }
    fn save(&self, key: &str, bytes: &[u8]) -> Result<(), Error> {
        self.save_unit(key, bytes)
    }
}

/// The units an unfinished run has finished, read-only (interim reports).
impl UnitStore for PartialRun {
    fn load(&self, key: &str) -> Option<Vec<u8>> {
        self.unit(key)
    }
    fn save(&self, key: &str, _bytes: &[u8]) -> Result<(), Error> {
        Err(Error::Config(ConfigError::Usage(format!(
            "{}: an interim report writes no unit ({key})",
            self.path().display()
        ))))
    }
}

/// Checkpoint key of one arm of repetition `rep`.
pub(crate) fn arm_key(rep: usize, arm: &str) -> String {
    format!("rep{rep}/arm/{arm}")
}

/// Checkpoint key of subset draw `r` of size `n` of an arm's set.
pub(crate) fn subset_key(rep: usize, arm: &str, n: usize, r: usize) -> String {
    format!("rep{rep}/subsets/{arm}/n{n}-r{r}")
}

/// A measurement as saved in a checkpoint unit, its value as bits so that
/// every value (NaN and infinities included) comes back exactly.
#[derive(Serialize, Deserialize)]
struct SavedRow {
    arm: String,
    repetition: usize,
    round: usize,
    examples: usize,
    metric: String,
    bits: u64,
}

fn saved_rows(rows: &[Measurement]) -> Vec<SavedRow> {
    rows.iter()
        .map(|m| SavedRow {
            arm: m.arm.clone(),
            repetition: m.repetition,
            round: m.round,
            examples: m.examples,
            metric: m.metric.clone(),
            bits: m.value.to_bits(),
        })
        .collect()
}

fn loaded_rows(rows: Vec<SavedRow>) -> Vec<Measurement> {
    rows.into_iter()
        .map(|r| Measurement {
            arm: r.arm,
            repetition: r.repetition,
            round: r.round,
            examples: r.examples,
            metric: r.metric,
            value: f64::from_bits(r.bits),
        })
        .collect()
}

/// Measurements as one unit (a subset draw's rows).
pub(crate) struct Rows(pub Vec<Measurement>);

impl Serialize for Rows {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        saved_rows(&self.0).serialize(s)
    }
}

impl<'de> Deserialize<'de> for Rows {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        Ok(Rows(loaded_rows(Vec::deserialize(d)?)))
    }
}

/// One finished arm as a unit: its rows, its queries, its training set and
/// its answer records (empty unless recording; a unit saved before that
/// field existed does not decode and is computed again).
#[derive(Serialize, Deserialize)]
struct SavedArm<L, E, R> {
    rows: Vec<SavedRow>,
    queries: L,
    training: Vec<E>,
    answers: R,
    /// Absent when no stopping rule fired (and in units saved before stopping rules existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    stop: Option<StopRecord>,
}

impl<D: Domain> Serialize for ArmResult<D> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let (rows, queries, answers) = (saved_rows(&self.rows), &self.queries, &self.answers);
        let stop = self.stop.clone();
        SavedArm { rows, queries, training: self.training.saved(), answers, stop }.serialize(s)
    }
}

impl<'de, D: Domain> Deserialize<'de> for ArmResult<D> {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        let saved = SavedArm::<Vec<QueryRecord>, SavedExample<D::Query, D::Answer>, Vec<AnswerRecord>>::deserialize(d)?;
        Ok(ArmResult {
            rows: loaded_rows(saved.rows),
            queries: saved.queries,
            training: Answered::from_saved(saved.training),
            answers: saved.answers,
            stop: saved.stop,
        })
    }
}
