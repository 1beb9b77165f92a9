//! `file-exchange`: a teacher outside the process answers query files.
//!
//! The way a robot stack, a ROS node or a script answers. For every question
//! the oracle writes `DIR/STEM.query.json` (schema:
//! `docs/schemas/query.schema.json`) and waits for an answer file beside it:
//!
//! | query | answer file | content |
//! |---|---|---|
//! | navigation path | `STEM.answer.json` or `STEM.answer.csv` | `{"path": [[row, col], …]}` (optionally `"teacher_seconds"`), or CSV with the header `row,col` and one cell a line |
//! | skill `Label` | `STEM.answer.json` | `{"label": true}` (optionally `"teacher_seconds"`) |
//! | skill `Demonstration` / `Correction` | `STEM.answer.csv` | the recorded-demonstration CSV (`t,<name>,…`) the `recorded` world reads |
//!
//! `STEM` names the place in the run: `rep0-round-novelty-r2-q1` (repetition
//! 0, arm `novelty`, round 2, its query 1), `rep0-validation-r0-q3`,
//! `rep0-seed-set-r0-q0`. The query file lists the answer file names it
//! accepts (`answer_files`, in order of preference) and the name of the
//! error file (`error_file`). Schemas: `docs/schemas/`; a Python client:
//! `docs/file_exchange_client.py`; the protocol: the guide's "Teaching
//! through files".
//!
//! **Atomic files.** Query and error files are written under a temporary
//! name and renamed into place. An answerer must do the same (write
//! `STEM.answer.json.tmp`, then rename it to `STEM.answer.json`): the oracle
//! reads only the final names, so it never sees half a file. As a safety net
//! for answerers that write in place, an answer that does not parse is only
//! rejected when it reads the same one poll later.
//!
//! **Checks.** A navigation path must start at the query's start, end at its
//! goal, stay in the grid and move to one of the 8 neighbours at each step;
//! a label must be `true` or `false`; a demonstration must be a recorded CSV
//! with the world's dimension names. A correction's clock is shifted so that
//! its first sample is at the segment's start.
//!
//! **A malformed answer does not stop the run.** It is renamed aside
//! (`STEM.answer.rejected-1.json`, `-2`, …), `STEM.error.json` says what is
//! wrong (the file, the field, the message; schema
//! `docs/schemas/error.schema.json`), one line goes to stderr, and the oracle
//! waits for a corrected answer. The error file is removed once an answer
//! is accepted. No answer within `timeout_s` of the query stops the run
//! with an error naming the query file (and the last rejection, if any); its
//! finished units are kept, so `--resume` continues it.
//!
//! **Resuming.** Query and answer files are never deleted. A run started
//! again (`--resume` after a kill or a timeout, or a fresh run on the same
//! folder) asks the same questions; a query file that is already there with
//! the same bytes is left as it is, and its answer, if given, is taken at
//! once. A query file left by a *different* question that has an answer is
//! an error (not a silent reuse of a stale answer).
//!
//! **Teacher effort.** The answer's `teacher_seconds` field if it has one,
//! else the wall seconds from the query file's modification time to the
//! answer file's (rounded to the millisecond): how long the teacher took,
//! and the same number when a run is started again on the same folder. It
//! is added to the training set's `teacher_seconds` effort (metrics.csv).
//!
//! Every answer goes to the run's `answers.jsonl` ([`Oracle::external`]), so
//! `[oracle] kind = "replay"` reproduces the run byte for byte.

use alfd_framework::domain::Domain;
use alfd_framework::error::{DataError, Error, ParamError, PluginError};
use alfd_framework::grid::{Cell, Shape};
use alfd_framework::oracle::{Asked, Given, Oracle, OracleFactory, Part};
use alfd_framework::output::write_atomic;
use alfd_framework::params::{Params, check};
use alfd_framework::rng::StreamRng;
use alfd_framework::world::Scene;
use alfd_nav::{Demonstration, Navigation, PathQuery};
use alfd_skill::{Skill, SkillAnswer, SkillQuery, Trajectory};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant, SystemTime};

const NAME: &str = "file-exchange";

/// The largest answer file read (bytes); a larger one is rejected.
pub const MAX_ANSWER_BYTES: u64 = 256 << 20;

/// The version of the query file format (`alfd_query`).
pub const FORMAT: u32 = 1;

alfd_framework::params! {
    /// Parameters of `file-exchange`.
    #[derive(Debug, Clone, PartialEq)]
    pub struct FileExchangeParams {
        /// the exchange folder, created if missing (relative to the folder alfd is run from): each query is written to it as STEM.query.json, its answer read from STEM.answer.json or .csv
        pub dir: String = String::new(),
        /// seconds to wait for the answer to one query before the run stops with an error naming the query file (0.001 to 1e9)
        pub timeout_s: f64 = 3600.0,
        /// how often to look for answer files, in milliseconds (at least 1)
        #[max = 60_000]
        pub poll_ms: usize = 50,
    }
}

impl Params for FileExchangeParams {
    fn validate(&self) -> Result<(), ParamError> {
        if self.dir.trim().is_empty() {
            return Err(ParamError::new("dir", "\"\"", "the path of the exchange folder"));
        }
        check::in_range("timeout_s", self.timeout_s, 0.001, 1e9)?;
        check::count_in("poll_ms", self.poll_ms, 1, 60_000)
    }
}

/// Why an answer file was rejected: the field (or place in a CSV) and what
/// is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    /// The field (`path`, `label`, `teacher_seconds`), a CSV place (`row
    /// 3, column 2 (col)`), or `file` for the file as a whole.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl Rejection {
    /// A rejection of `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self { field: field.into(), message: message.into() }
    }
}

/// What a domain adds to the file exchange: what the answerer needs to know
/// besides the query, the answer files it reads and how it parses them.
pub trait Exchange: Domain {
    /// What the answerer needs besides the query (navigation: the grid).
    fn context(scene: &Scene<Self>) -> serde_json::Value;
    /// The answer file extensions accepted for `query`, in order of preference.
    fn extensions(query: &Self::Query) -> &'static [&'static str];
    /// The answer in `text`, read from a file with extension `extension`,
    /// checked against `query`.
    fn parse(
        query: &Self::Query,
        context: &serde_json::Value,
        extension: &str,
        text: &str,
    ) -> Result<Given<Self::Answer>, Rejection>;
}

/// Builds a [`FileExchange`] per world.
pub struct FileExchangeFactory {
    params: FileExchangeParams,
}

impl FileExchangeFactory {
    /// A factory of validated `params`.
    pub fn new(params: FileExchangeParams) -> Self {
        Self { params }
    }
}

impl<D: Exchange> OracleFactory<D> for FileExchangeFactory {
    fn make(&self, scene: &Scene<D>) -> Result<Box<dyn Oracle<D>>, Error> {
        let dir = PathBuf::from(&self.params.dir);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        if !dir.is_dir() {
            return Err(PluginError::failed(NAME, format!("{} is not a folder", dir.display())).into());
        }
        Ok(Box::new(FileExchange::<D> {
            dir,
            timeout: Duration::from_secs_f64(self.params.timeout_s),
            poll: Duration::from_millis(self.params.poll_ms as u64),
            context: D::context(scene),
            direct: AtomicUsize::new(0),
            _domain: std::marker::PhantomData,
        }))
    }
}

/// Writes query files and waits for the answers.
pub struct FileExchange<D: Exchange> {
    dir: PathBuf,
    timeout: Duration,
    poll: Duration,
    context: serde_json::Value,
    /// Numbers questions asked outside the loop (no place in the run).
    direct: AtomicUsize,
    _domain: std::marker::PhantomData<fn() -> D>,
}

/// The file stem of a place in the run: `rep0-round-novelty-r2-q1`.
pub fn stem(at: &Asked) -> String {
    let part = match at.part {
        Part::Validation => "validation",
        Part::SeedSet => "seed-set",
        Part::Pool => "pool",
        Part::Round => "round",
    };
    let arm = at.arm.as_deref().map(|a| format!("-{a}")).unwrap_or_default();
    format!("rep{}-{part}{arm}-r{}-q{}", at.repetition, at.round, at.index)
}

/// The content of a query file. Nothing in it depends on the time or the
/// process, so the same question writes the same bytes.
#[derive(Serialize)]
struct QueryFile<'a, Q> {
    alfd_query: u32,
    domain: &'static str,
    #[serde(flatten)]
    at: &'a Asked,
    query: &'a Q,
    context: &'a serde_json::Value,
    answer_files: Vec<String>,
    error_file: String,
}

/// The content of an error file.
#[derive(Serialize)]
struct ErrorFile<'a> {
    alfd_error: u32,
    query_file: String,
    answer_file: String,
    rejected_as: String,
    field: &'a str,
    message: &'a str,
    error: &'a str,
}

/// A question whose query file is written and whose answer is awaited.
struct Pending<'q, Q> {
    query: &'q Q,
    stem: String,
    query_path: PathBuf,
    answers: Vec<PathBuf>,
    error_path: PathBuf,
    /// The query file's modification time (when the question was put).
    written: Option<SystemTime>,
    deadline: Instant,
    /// An answer that did not parse, with its bytes: rejected if it reads
    /// the same at the next poll (a file written in place may be unfinished).
    suspect: Option<(PathBuf, Vec<u8>)>,
    /// The last rejection's message, for the timeout error.
    last_rejection: Option<String>,
}

fn io_fail(path: &Path, e: impl std::fmt::Display) -> PluginError {
    PluginError::failed(NAME, format!("{}: {e}", path.display()))
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

impl<D: Exchange> FileExchange<D> {
    /// Writes the query file of `query` at `at` (unless the same one is
    /// there already).
    fn post<'q>(&self, stem: String, at: &Asked, query: &'q D::Query) -> Result<Pending<'q, D::Query>, PluginError> {
        let extensions = D::extensions(query);
        let names: Vec<String> = extensions.iter().map(|e| format!("{stem}.answer.{e}")).collect();
        let answers: Vec<PathBuf> = names.iter().map(|n| self.dir.join(n)).collect();
        let error_name = format!("{stem}.error.json");
        let file = QueryFile {
            alfd_query: FORMAT,
            domain: D::NAME,
            at,
            query,
            context: &self.context,
            answer_files: names,
            error_file: error_name.clone(),
        };
        let mut bytes = serde_json::to_vec_pretty(&file).map_err(|e| PluginError::failed(NAME, e.to_string()))?;
        bytes.push(b'\n');
        let query_path = self.dir.join(format!("{stem}.query.json"));
        match std::fs::read(&query_path) {
            // an earlier run's question, the same one: its answer (if any) counts
            Ok(old) if old == bytes => {}
            Ok(_) if answers.iter().any(|a| a.exists()) => {
                return Err(PluginError::failed(
                    NAME,
                    format!(
                        "{} was written by another run (it asks another question) and has an answer; move the \
                         exchange folder's old files away or use another `dir`",
                        query_path.display()
                    ),
                ));
            }
            old => {
                write_atomic(&query_path, &bytes).map_err(|e| PluginError::failed(NAME, e.to_string()))?;
                // another question's explanation no longer applies
                if old.is_ok() {
                    let _ = std::fs::remove_file(self.dir.join(&error_name));
                }
            }
        }
        Ok(Pending {
            query,
            stem,
            written: modified(&query_path),
            query_path,
            answers,
            error_path: self.dir.join(error_name),
            deadline: Instant::now() + self.timeout,
            suspect: None,
            last_rejection: None,
        })
    }

    /// Looks once for `p`'s answer: `Some` when one is accepted.
    fn check(&self, p: &mut Pending<'_, D::Query>) -> Result<Option<Given<D::Answer>>, PluginError> {
        for path in p.answers.clone() {
            let path = &path;
            let meta = match std::fs::metadata(path) {
                Ok(m) => m,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(io_fail(path, e)),
            };
            let extension = path.extension().map_or_else(String::new, |e| e.to_string_lossy().into_owned());
            let (bytes, outcome) = if !meta.is_file() {
                (Vec::new(), Err(Rejection::new("file", "not a regular file (a folder, FIFO or device)")))
            } else if meta.len() > MAX_ANSWER_BYTES {
                let m = format!("{} bytes, more than the {MAX_ANSWER_BYTES} an answer may have", meta.len());
                (Vec::new(), Err(Rejection::new("file", m)))
            } else {
                let bytes = match std::fs::read(path) {
                    Ok(b) => b,
                    // renamed away between the look and the read: look again next time
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                    Err(e) => return Err(io_fail(path, e)),
                };
                let outcome = match std::str::from_utf8(&bytes) {
                    Ok(text) => D::parse(p.query, &self.context, &extension, text),
                    Err(e) => Err(Rejection::new("file", format!("not UTF-8 text: {e}"))),
                };
                (bytes, outcome)
            };
            match outcome {
                Ok(mut given) => {
                    if given.teacher_seconds.is_none() {
                        given.teacher_seconds = Some(seconds_between(p.written, meta.modified().ok()));
                    }
                    if p.error_path.exists() {
                        let _ = std::fs::remove_file(&p.error_path);
                    }
                    return Ok(Some(given));
                }
                Err(rejection) => {
                    let again = p.suspect.as_ref().is_some_and(|(q, b)| q == path && *b == bytes);
                    if !again && meta.is_file() {
                        p.suspect = Some((path.clone(), bytes));
                        return Ok(None);
                    }
                    p.suspect = None;
                    self.reject(p, path, &extension, &rejection)?;
                    return Ok(None);
                }
            }
        }
        Ok(None)
    }

    /// Renames the answer `path` aside and writes the error file.
    fn reject(
        &self,
        p: &mut Pending<'_, D::Query>,
        path: &Path,
        extension: &str,
        rejection: &Rejection,
    ) -> Result<(), PluginError> {
        let aside = (1..)
            .map(|n| self.dir.join(format!("{}.answer.rejected-{n}.{extension}", p.stem)))
            .find(|a| !a.exists())
            .unwrap_or_else(|| path.with_extension("rejected"));
        std::fs::rename(path, &aside).map_err(|e| io_fail(path, format!("cannot rename it aside: {e}")))?;
        let error = format!(
            "{}: field `{}`: {} (renamed to {}; waiting for a corrected answer)",
            path.display(),
            rejection.field,
            rejection.message,
            file_name(&aside)
        );
        let record = ErrorFile {
            alfd_error: FORMAT,
            query_file: file_name(&p.query_path),
            answer_file: file_name(path),
            rejected_as: file_name(&aside),
            field: &rejection.field,
            message: &rejection.message,
            error: &error,
        };
        let mut bytes = serde_json::to_vec_pretty(&record).map_err(|e| PluginError::failed(NAME, e.to_string()))?;
        bytes.push(b'\n');
        write_atomic(&p.error_path, &bytes).map_err(|e| PluginError::failed(NAME, e.to_string()))?;
        eprintln!("alfd: {NAME}: rejected {error}");
        p.last_rejection = Some(error);
        Ok(())
    }

    fn timed_out(&self, p: &Pending<'_, D::Query>) -> PluginError {
        let names: Vec<String> = p.answers.iter().map(|a| file_name(a)).collect();
        let last =
            p.last_rejection.as_ref().map(|m| format!("; the last answer was rejected: {m}")).unwrap_or_default();
        PluginError::failed(
            NAME,
            format!(
                "no answer to {} within {} s (looked for {} in {}){last}; answer it and run again with --resume: \
                 answers already given are read back",
                p.query_path.display(),
                self.timeout.as_secs_f64(),
                names.join(" or "),
                self.dir.display()
            ),
        )
    }

    /// Puts every question of a batch, then waits for all the answers.
    fn exchange(
        &self,
        asked: Vec<(String, Asked)>,
        queries: &[D::Query],
    ) -> Result<Vec<Given<D::Answer>>, PluginError> {
        let mut pending = Vec::with_capacity(queries.len());
        for ((stem, at), q) in asked.into_iter().zip(queries) {
            pending.push(self.post(stem, &at, q)?);
        }
        let mut given: Vec<Option<Given<D::Answer>>> = vec![None; pending.len()];
        loop {
            for (p, slot) in pending.iter_mut().zip(given.iter_mut()) {
                if slot.is_none() {
                    *slot = self.check(p)?;
                }
            }
            if given.iter().all(Option::is_some) {
                return Ok(given.into_iter().flatten().collect());
            }
            let now = Instant::now();
            if let Some(p) = pending.iter().zip(&given).find(|(p, g)| g.is_none() && now >= p.deadline) {
                return Err(self.timed_out(p.0));
            }
            std::thread::sleep(self.poll);
        }
    }
}

/// Seconds from `from` to `to`, rounded to the millisecond, 0 if unknown or negative.
fn seconds_between(from: Option<SystemTime>, to: Option<SystemTime>) -> f64 {
    match (from, to) {
        (Some(a), Some(b)) => b.duration_since(a).map_or(0.0, |d| (d.as_secs_f64() * 1000.0).round() / 1000.0),
        _ => 0.0,
    }
}

impl<D: Exchange> Oracle<D> for FileExchange<D> {
    fn name(&self) -> &'static str {
        NAME
    }
    fn answer(&self, query: &D::Query, _rng: &mut StreamRng) -> Result<D::Answer, PluginError> {
        let n = self.direct.fetch_add(1, Ordering::SeqCst);
        let at = Asked { repetition: 0, part: Part::Round, arm: None, round: 0, index: n };
        let mut given = self.exchange(vec![(format!("direct-q{n}"), at)], std::slice::from_ref(query))?;
        given.pop().map(|g| g.answer).ok_or_else(|| PluginError::failed(NAME, "no answer"))
    }
    fn answer_at(&self, at: &Asked, query: &D::Query, _rng: &mut StreamRng) -> Result<Given<D::Answer>, PluginError> {
        let mut given = self.exchange(vec![(stem(at), at.clone())], std::slice::from_ref(query))?;
        given.pop().ok_or_else(|| PluginError::failed(NAME, "no answer"))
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
        // every query file of the batch (a validation set) at once: a script may answer them in any order
        let asked = (0..queries.len())
            .map(|i| {
                let at = Asked { index: at.index + i, ..at.clone() };
                (stem(&at), at)
            })
            .collect();
        self.exchange(asked, queries)
    }
    fn external(&self) -> bool {
        true
    }
}

fn seconds_field(m: &serde_json::Map<String, serde_json::Value>) -> Result<Option<f64>, Rejection> {
    match m.get("teacher_seconds") {
        None | Some(serde_json::Value::Null) => Ok(None),
        Some(s) => match s.as_f64() {
            Some(x) if x >= 0.0 && x.is_finite() => Ok(Some(x)),
            _ => Err(Rejection::new("teacher_seconds", format!("must be a number >= 0, got {s}"))),
        },
    }
}

fn json_object(text: &str) -> Result<serde_json::Map<String, serde_json::Value>, Rejection> {
    match serde_json::from_str::<serde_json::Value>(text) {
        Ok(serde_json::Value::Object(m)) => Ok(m),
        Ok(other) => Err(Rejection::new("file", format!("the answer must be a JSON object, found {other}"))),
        Err(e) => Err(Rejection::new("file", format!("not JSON (line {}, column {}): {e}", e.line(), e.column()))),
    }
}

/// Checks that `path` answers `query` in a grid of `shape`; the error names
/// the first wrong step by its position in the path and its cells.
pub fn check_path(query: &PathQuery, shape: Shape, path: &[Cell]) -> Result<(), String> {
    let cell = |c: Cell| format!("({}, {})", c.row, c.col);
    let (Some(&first), Some(&last)) = (path.first(), path.last()) else {
        return Err("is empty: a path lists at least the start and the goal".into());
    };
    let limit = 4 * shape.len().max(1);
    if path.len() > limit {
        return Err(format!("has {} cells, more than {limit} (4 x the grid's cells)", path.len()));
    }
    for (i, &c) in path.iter().enumerate() {
        if !shape.contains(c) {
            return Err(format!("cell {i} {} is outside the {} x {} grid", cell(c), shape.rows, shape.cols));
        }
    }
    if first != query.start {
        return Err(format!("cell 0 {} is not the query's start {}", cell(first), cell(query.start)));
    }
    for (i, w) in path.windows(2).enumerate() {
        if w[0].chebyshev(w[1]) != 1 {
            return Err(format!(
                "step {} from cell {i} {} to cell {} {} is not a move to one of the 8 neighbours",
                i + 1,
                cell(w[0]),
                i + 1,
                cell(w[1])
            ));
        }
    }
    if last != query.goal {
        return Err(format!(
            "the last cell {} {} is not the query's goal {}",
            path.len() - 1,
            cell(last),
            cell(query.goal)
        ));
    }
    Ok(())
}

/// A cell of a JSON path: `[row, col]` or `{"row": r, "col": c}`.
fn json_cell(i: usize, v: &serde_json::Value) -> Result<Cell, Rejection> {
    let index =
        |v: Option<&serde_json::Value>| v.and_then(serde_json::Value::as_u64).and_then(|x| u32::try_from(x).ok());
    let (r, c) = match v {
        serde_json::Value::Array(a) if a.len() == 2 => (index(a.first()), index(a.get(1))),
        serde_json::Value::Object(m) => (index(m.get("row")), index(m.get("col"))),
        _ => (None, None),
    };
    match (r, c) {
        (Some(r), Some(c)) => Ok(Cell::new(r, c)),
        _ => Err(Rejection::new(
            "path",
            format!("cell {i} is {v}, not [row, col] or {{\"row\": r, \"col\": c}} of indices >= 0"),
        )),
    }
}

fn csv_path(text: &str) -> Result<Vec<Cell>, Rejection> {
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((h, header)) = lines.next() else {
        return Err(Rejection::new("file", "empty: the first line must be the header `row,col`"));
    };
    let header: Vec<&str> = header.split(',').map(|f| f.trim().trim_matches('"')).collect();
    if header != ["row", "col"] {
        return Err(Rejection::new(
            format!("row {}", h + 1),
            format!("the header must be `row,col`, found `{}`", header.join(",")),
        ));
    }
    let mut cells = Vec::new();
    for (i, line) in lines {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != 2 {
            return Err(Rejection::new(
                format!("row {}", i + 1),
                format!("{} fields, the header has 2 (row,col)", f.len()),
            ));
        }
        let mut rc = [0u32; 2];
        for (k, name) in ["row", "col"].iter().enumerate() {
            rc[k] = f[k].parse().map_err(|_| {
                Rejection::new(
                    format!("row {}, column {} ({name})", i + 1, k + 1),
                    format!("`{}` is not a cell index", f[k]),
                )
            })?;
        }
        cells.push(Cell::new(rc[0], rc[1]));
    }
    Ok(cells)
}

impl Exchange for Navigation {
    fn context(scene: &Scene<Self>) -> serde_json::Value {
        let s = scene.view.shape();
        serde_json::json!({ "rows": s.rows, "cols": s.cols, "cell_size_m": scene.view.cell_size_m })
    }
    fn extensions(_query: &PathQuery) -> &'static [&'static str] {
        &["json", "csv"]
    }
    fn parse(
        query: &PathQuery,
        context: &serde_json::Value,
        extension: &str,
        text: &str,
    ) -> Result<Given<Demonstration>, Rejection> {
        let (cells, teacher_seconds) = if extension == "csv" {
            (csv_path(text)?, None)
        } else {
            let m = json_object(text)?;
            let cells = match m.get("path") {
                Some(serde_json::Value::Array(a)) => {
                    a.iter().enumerate().map(|(i, v)| json_cell(i, v)).collect::<Result<Vec<_>, _>>()?
                }
                Some(other) => {
                    return Err(Rejection::new("path", format!("must be a list of [row, col] cells, found {other}")));
                }
                None => return Err(Rejection::new("path", "is missing")),
            };
            (cells, seconds_field(&m)?)
        };
        let dim = |k: &str| context[k].as_u64().map_or(0, |x| x as usize);
        check_path(query, Shape::new(dim("rows"), dim("cols")), &cells).map_err(|m| Rejection::new("path", m))?;
        Ok(Given { answer: Demonstration { query: *query, path: cells }, teacher_seconds })
    }
}

impl Exchange for Skill {
    fn context(scene: &Scene<Self>) -> serde_json::Value {
        let v = &scene.view;
        serde_json::json!({ "task": v.task, "dimensions": v.names, "rate_hz": v.rate_hz, "instances": v.instances })
    }
    fn extensions(query: &SkillQuery) -> &'static [&'static str] {
        match query {
            SkillQuery::Label { .. } => &["json"],
            _ => &["csv"],
        }
    }
    fn parse(
        query: &SkillQuery,
        context: &serde_json::Value,
        _extension: &str,
        text: &str,
    ) -> Result<Given<SkillAnswer>, Rejection> {
        if let SkillQuery::Label { .. } = query {
            let m = json_object(text)?;
            let label = match m.get("label") {
                Some(serde_json::Value::Bool(b)) => *b,
                Some(other) => return Err(Rejection::new("label", format!("must be true or false, found {other}"))),
                None => return Err(Rejection::new("label", "is missing")),
            };
            return Ok(Given { answer: SkillAnswer::Label(label), teacher_seconds: seconds_field(&m)? });
        }
        let mut t: Trajectory = alfd_worlds::skill::recorded::parse_csv(text, Path::new("")).map_err(|e| match e {
            DataError::BadValue { row, column, message, .. } => {
                Rejection::new(format!("row {row}, column {column}"), message)
            }
            DataError::Shape { message, .. } | DataError::Read { message, .. } => Rejection::new("file", message),
            other => Rejection::new("file", other.to_string()),
        })?;
        let want: Vec<&str> = context["dimensions"]
            .as_array()
            .map(|a| a.iter().filter_map(serde_json::Value::as_str).collect())
            .unwrap_or_default();
        if t.names != want {
            return Err(Rejection::new(
                "row 1",
                format!(
                    "the header must be t,{} (the world's dimensions), found t,{}",
                    want.join(","),
                    t.names.join(",")
                ),
            ));
        }
        let answer = match query {
            SkillQuery::Correction { segment, .. } => {
                let shift = segment.start_s - t.t[0];
                t.t.iter_mut().for_each(|x| *x += shift);
                SkillAnswer::Correction(t)
            }
            _ => SkillAnswer::Demonstration(t),
        };
        Ok(Given { answer, teacher_seconds: None })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q() -> PathQuery {
        PathQuery::new(Cell::new(1, 1), Cell::new(3, 4))
    }

    #[test]
    fn a_path_must_start_step_to_neighbours_stay_inside_and_end_at_the_goal() {
        let s = Shape::new(5, 5);
        let cells = |v: &[(u32, u32)]| v.iter().map(|&(r, c)| Cell::new(r, c)).collect::<Vec<_>>();
        assert_eq!(check_path(&q(), s, &cells(&[(1, 1), (2, 2), (3, 3), (3, 4)])), Ok(()));
        let err = check_path(&q(), s, &cells(&[(1, 1), (2, 2), (3, 4)])).unwrap_err();
        assert_eq!(err, "step 2 from cell 1 (2, 2) to cell 2 (3, 4) is not a move to one of the 8 neighbours");
        let err = check_path(&q(), s, &cells(&[(1, 1), (1, 1), (2, 2), (3, 3), (3, 4)])).unwrap_err();
        assert!(err.starts_with("step 1 from cell 0 (1, 1)"), "{err}");
        let err = check_path(&q(), s, &cells(&[(0, 0), (1, 1), (2, 2), (3, 3), (3, 4)])).unwrap_err();
        assert_eq!(err, "cell 0 (0, 0) is not the query's start (1, 1)");
        let err = check_path(&q(), s, &cells(&[(1, 1), (2, 2), (3, 3)])).unwrap_err();
        assert_eq!(err, "the last cell 2 (3, 3) is not the query's goal (3, 4)");
        let err = check_path(&q(), Shape::new(5, 4), &cells(&[(1, 1), (2, 2), (3, 3), (3, 4)])).unwrap_err();
        assert_eq!(err, "cell 3 (3, 4) is outside the 5 x 4 grid");
        assert!(check_path(&q(), s, &[]).unwrap_err().starts_with("is empty"));
    }

    #[test]
    fn navigation_answers_parse_from_json_and_csv_and_name_the_field() {
        let ctx = serde_json::json!({ "rows": 5, "cols": 5 });
        let g = Navigation::parse(
            &q(),
            &ctx,
            "json",
            r#"{"path": [[1,1],{"row":2,"col":2},[3,3],[3,4]], "teacher_seconds": 2.5}"#,
        )
        .unwrap();
        assert_eq!(g.answer.path.len(), 4);
        assert_eq!(g.teacher_seconds, Some(2.5));
        let g = Navigation::parse(&q(), &ctx, "csv", "row,col\n1,1\n2,2\n\n3,3\n3,4\n").unwrap();
        assert_eq!((g.answer.path[3], g.teacher_seconds), (Cell::new(3, 4), None));
        let bad = |ext: &str, text: &str| Navigation::parse(&q(), &ctx, ext, text).unwrap_err();
        assert_eq!(bad("json", "{\"path\": [[1,1],").field, "file");
        assert_eq!(bad("json", "{\"paths\": []}"), Rejection::new("path", "is missing"));
        assert_eq!(bad("json", "{\"path\": [[1,1],[2,-2]]}").field, "path");
        assert_eq!(
            bad("json", "{\"path\": [[1,1],[2,2],[3,3],[3,4]], \"teacher_seconds\": -1}").field,
            "teacher_seconds"
        );
        assert_eq!(bad("csv", "r,c\n1,1\n").field, "row 1");
        assert_eq!(bad("csv", "row,col\n1,1\n2,x\n").field, "row 3, column 2 (col)");
        assert_eq!(bad("csv", "row,col\n1,1\n2,2,2\n").field, "row 3");
    }

    #[test]
    fn skill_answers_parse_labels_and_recorded_csvs_and_shift_corrections() {
        let ctx = serde_json::json!({ "dimensions": ["x", "y"] });
        let executed = Trajectory { names: vec!["x".into(), "y".into()], t: vec![2.0, 2.5], data: vec![0.0; 4] };
        let segment = alfd_skill::Segment { start_s: 2.0, end_s: 3.0 };
        let label = SkillQuery::Label { instance: 0, segment, motion_s: 5.0, executed: executed.clone() };
        let g = Skill::parse(&label, &ctx, "json", r#"{"label": false}"#).unwrap();
        assert_eq!(g.answer, SkillAnswer::Label(false));
        assert_eq!(Skill::parse(&label, &ctx, "json", r#"{"label": "no"}"#).unwrap_err().field, "label");
        let fix = SkillQuery::Correction { instance: 0, segment, motion_s: 5.0, executed };
        let g = Skill::parse(&fix, &ctx, "csv", "t,x,y\n0,1,2\n0.5,1,3\n").unwrap();
        let SkillAnswer::Correction(t) = g.answer else { panic!("not a correction") };
        assert_eq!(t.t, [2.0, 2.5]);
        let err = Skill::parse(&fix, &ctx, "csv", "t,x,z\n0,1,2\n0.5,1,3\n").unwrap_err();
        assert_eq!(err.field, "row 1");
        let err = Skill::parse(&fix, &ctx, "csv", "t,x,y\n0,1,2\n0.5,1,nan\n").unwrap_err();
        assert_eq!(err.field, "row 3, column 3 (y)");
        let demo = SkillQuery::Demonstration { instance: 1 };
        assert!(matches!(
            Skill::parse(&demo, &ctx, "csv", "t,x,y\n0,1,2\n0.5,1,3\n").unwrap().answer,
            SkillAnswer::Demonstration(_)
        ));
    }

    #[test]
    fn stems_name_the_place_in_the_run() {
        let at = Asked { repetition: 1, part: Part::Round, arm: Some("novelty".into()), round: 2, index: 3 };
        assert_eq!(stem(&at), "rep1-round-novelty-r2-q3");
        let at = Asked { repetition: 0, part: Part::Validation, arm: None, round: 0, index: 7 };
        assert_eq!(stem(&at), "rep0-validation-r0-q7");
    }
}
