//! Sharded runs: several processes (on one machine or many, sharing a file
//! system) compute the units of one run folder at once.
//!
//! [`prepare_sharded`] creates the run's partial folder (`.NAME.partial`,
//! as for any run) and records the resolved configuration in it
//! (`.checkpoint/shard/config.json`). Every worker ([`work`]) then runs
//! the same loop as a single process, through a unit store that claims a
//! unit before computing it (claim files, `claim.rs`, with a lease a
//! heartbeat thread renews; a stale claim is taken over) and saves it in the
//! shared checkpoint. Within a phase a worker first computes every unit no
//! one else has claimed and only then waits for the units others compute;
//! a phase that needs another's results (the subset fits need the arms'
//! final training sets, an arm seeded from another arm needs that arm) waits
//! for them the same way. So the sequential arms of the `subsets` design
//! are spread over the workers, then the subset fits are; a worker that
//! would wait for an arm another computes does the finished arms' subset
//! fits meanwhile (the design's `while_arms_run`).
//!
//! The first worker to finish the loop merges: it claims `merge`, waits
//! until no other worker is still inside the loop, then writes the final
//! files and moves the folder into place, exactly as a single process does
//! at the end of its loop. Every unit is a pure function of the
//! configuration and the seed and every file is written atomically, so the
//! merged folder is byte for byte the one a single-process run writes,
//! whatever the number of workers and the order units finish in. All
//! process-specific state (claims, the workers' logs) lives in
//! `.checkpoint/`, which the merge removes.
//!
//! A worker that is told to stop (SIGTERM from a scheduler's time limit or
//! preemption: [`WorkerOptions::terminate`]) waits for the write in
//! progress, releases its claims and exits with [`ABANDONED_EXIT_CODE`]; its
//! unfinished units are computed by the others or by a later worker.

mod claim;
mod status;

pub use status::{PhaseStatus, ShardStatus, status};

use super::observe::{AnswerLog, Maps, Observers, QueryLog, TrainingSets};
use super::runner::Runner;
use super::store::{Reserved, UnitStore};
use super::{Plugins, RunOptions, RunOutcome, design_of, domain_of, fingerprint, finish, prepare};
use crate::config::ExperimentConfig;
use crate::domain::Domain;
use crate::error::{ConfigError, DataError, Error, PluginError};
use crate::output::{DirOptions, RunDir, SHARD, partial_folder};
use crate::registry::Registry;
use claim::{Claimed, Claims, now_ms};
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Exit code of a worker that abandoned its units on request (SIGTERM): 128 + 15.
pub const ABANDONED_EXIT_CODE: i32 = 143;

/// The lease of a claim unless renewed, by default. A dead worker's units
/// are taken over by others at most this long after it stopped (at once,
/// by a worker on the same machine).
pub const DEFAULT_LEASE: Duration = Duration::from_secs(60);

/// Below `.checkpoint/shard/`: the resolved configuration.
const CONFIG: &str = "config.json";
/// Below `.checkpoint/shard/`: how the run was started ([`Started`]).
const STARTED: &str = "started.json";

/// How the sharded run was started.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Started {
    /// The merge may replace an old run folder at the target (`--force`).
    force: bool,
    /// When (ms since the epoch).
    at_ms: u64,
}

/// Creates the shared folder of a sharded run of `config` at `options.out`
/// (`options.force` and `options.resume` as for a single-process run; with
/// `resume`, an interrupted single-process run becomes a sharded one and
/// keeps its units, and a sharded one is continued). Returns the shared
/// (partial) folder; start workers on `options.out` with [`work`].
pub fn prepare_sharded(config: &ExperimentConfig, registry: &Registry, options: &RunOptions) -> Result<PathBuf, Error> {
    let resolved = domain_of(config, registry)?.validate(config, registry)?;
    let fp = fingerprint(&resolved)?;
    let staging = partial_folder(&options.out);
    let checkpoint = staging.join(".checkpoint");
    if options.resume && checkpoint.join(SHARD).is_dir() {
        let old = std::fs::read_to_string(checkpoint.join("fingerprint")).unwrap_or_default();
        if let Some(diff) = crate::output::first_difference(&old, &fp) {
            return Err(Error::Config(ConfigError::Usage(format!(
                "cannot resume {}: it was started with another configuration or alfd version ({diff}); run with \
                 its original config, or pass --force without --resume to start over",
                staging.display()
            ))));
        }
        return Ok(staging);
    }
    let dir =
        RunDir::create(&options.out, &DirOptions { force: options.force, resume: options.resume, fingerprint: &fp })?;
    let started = Started { force: options.force, at_ms: now_ms() };
    dir.share(&[(CONFIG, to_json(&resolved.config)?.as_bytes()), (STARTED, to_json(&started)?.as_bytes())])
}

/// `value` as pretty JSON (the state files).
fn to_json<T: Serialize>(value: &T) -> Result<String, Error> {
    serde_json::to_string_pretty(value)
        .map_err(|e| Error::Render { name: "sharded-run state".into(), message: e.to_string() })
}

/// How to run one worker.
#[derive(Debug, Clone)]
pub struct WorkerOptions {
    /// The run folder (its shared partial folder must exist: [`prepare_sharded`]).
    pub target: PathBuf,
    /// Threads of this worker (default: the config's `threads`). The output
    /// does not depend on it.
    pub threads: Option<usize>,
    /// Lease of this worker's claims; the heartbeat renews them four times per lease.
    pub lease: Duration,
    /// Compute units (a worker); `false`: only merge, an error if a unit is
    /// not finished (`alfd merge`).
    pub compute: bool,
    /// Set (by a signal handler) to make the worker abandon its units and exit.
    pub terminate: Option<Arc<AtomicBool>>,
}

impl WorkerOptions {
    /// A worker on `target` with the default lease.
    pub fn new(target: impl Into<PathBuf>) -> Self {
        Self { target: target.into(), threads: None, lease: DEFAULT_LEASE, compute: true, terminate: None }
    }
}

/// How a worker's part ended.
#[derive(Debug)]
pub enum WorkEnd {
    /// Every unit is finished and this worker merged the run.
    Merged(RunOutcome),
    /// Every unit is finished; another worker merges the run.
    LeftToOthers,
    /// The run was already merged before this worker started.
    AlreadyMerged,
}

/// What one worker did, for its last message and the overhead measurements.
#[derive(Debug, Clone, Default)]
pub struct WorkerStats {
    /// The worker's id (`host-pid-start`).
    pub owner: String,
    /// Units this worker computed.
    pub computed: usize,
    /// Seconds spent computing them.
    pub compute_seconds: f64,
    /// Seconds spent waiting for units other workers computed.
    pub wait_seconds: f64,
    /// Seconds spent claiming, renewing and releasing claims.
    pub claim_seconds: f64,
    /// Seconds spent writing the final files (0 unless this worker merged).
    pub merge_seconds: f64,
    /// Seconds from start to end.
    pub total_seconds: f64,
    /// Units taken over from a stale claim: `(unit, previous owner)`.
    pub taken_over: Vec<(String, String)>,
}

/// What a worker did and how its part ended.
#[derive(Debug)]
pub struct WorkOutcome {
    /// How it ended.
    pub end: WorkEnd,
    /// What it did.
    pub stats: WorkerStats,
}

/// The recorded configuration of the sharded run of `target`.
fn recorded_config(staging: &Path) -> Result<ExperimentConfig, Error> {
    let path = staging.join(".checkpoint").join(SHARD).join(CONFIG);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    serde_json::from_str(&text).map_err(|e| {
        Error::Data(DataError::BadValue {
            file: path.clone(),
            row: e.line(),
            column: e.column().to_string(),
            message: format!("not a sharded run's configuration: {e}"),
        })
    })
}

/// Runs one worker of the sharded run of `options.target`: computes the
/// units no other worker computes, waits for the others' and, if it is the
/// first to finish, merges the run.
pub fn work(registry: &Registry, options: &WorkerOptions) -> Result<WorkOutcome, Error> {
    let staging = partial_folder(&options.target);
    if !staging.join(".checkpoint").join(SHARD).is_dir() && crate::output::is_run_folder(&options.target) {
        return Ok(WorkOutcome { end: WorkEnd::AlreadyMerged, stats: WorkerStats::default() });
    }
    if !staging.join(".checkpoint").join(SHARD).is_dir() {
        RunDir::open_shared(&options.target, false)?; // its error names the way to start one
    }
    let config = recorded_config(&staging)?;
    let threads = options.threads.unwrap_or(config.threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Plugin(PluginError::failed("threads", e.to_string())))?;
    pool.install(|| domain_of(&config, registry)?.work(&config, registry, options))
}

/// The unit store of one worker: the shared checkpoint, behind claims.
struct ShardStore<'a> {
    dir: &'a RunDir,
    claims: &'a Claims,
    compute: bool,
    poll: Duration,
    log: PathBuf,
    /// Start of each unit being computed, by key.
    started: Mutex<Vec<(String, Instant)>>,
    stats: Mutex<WorkerStats>,
    waited_ns: AtomicU64,
}

impl ShardStore<'_> {
    fn stats(&self) -> std::sync::MutexGuard<'_, WorkerStats> {
        self.stats.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// The claim name of unit `key`.
fn unit_claim(key: &str) -> String {
    format!("units/{key}")
}

impl UnitStore for ShardStore<'_> {
    fn load(&self, key: &str) -> Option<Vec<u8>> {
        self.dir.unit(key)
    }
    fn save(&self, key: &str, bytes: &[u8]) -> Result<(), Error> {
        self.dir.save_unit(key, bytes)?;
        let start = {
            let mut s = self.started.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            let at = s.iter().position(|(k, _)| k == key);
            at.map(|i| s.swap_remove(i).1)
        };
        let seconds = start.map_or(0.0, |t| t.elapsed().as_secs_f64());
        {
            let mut st = self.stats();
            st.computed += 1;
            st.compute_seconds += seconds;
        }
        // the worker's log (for `alfd status`'s estimate), best effort: it is not part of the output
        let line = serde_json::json!({ "unit": key, "seconds": seconds, "end_ms": now_ms() });
        if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(&self.log) {
            let _ = writeln!(f, "{line}");
        }
        Ok(())
    }
    fn reserve(&self, key: &str) -> Result<Reserved, Error> {
        if !self.compute {
            let done = crate::output::PartialRun::open(self.dir.target())?.units();
            return Err(Error::Config(ConfigError::Usage(format!(
                "cannot merge {}: unit {key} is not finished ({done} units are); start workers on it \
                 (`alfd worker {0}`, or resubmit the Slurm array) and see `alfd status {0}`",
                self.dir.target().display()
            ))));
        }
        match self.claims.claim(&unit_claim(key))? {
            Claimed::Busy(_) => Ok(Reserved::Busy),
            Claimed::Ours(previous) => {
                if let Some(p) = previous {
                    self.stats().taken_over.push((key.to_string(), p.owner));
                }
                let mut s = self.started.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                s.push((key.to_string(), Instant::now()));
                Ok(Reserved::Ours)
            }
        }
    }
    fn release(&self, key: &str) {
        self.claims.release(&unit_claim(key));
    }
    fn pause(&self) {
        std::thread::sleep(self.poll);
        self.waited_ns.fetch_add(self.poll.as_nanos() as u64, Ordering::Relaxed);
    }
}

/// The heartbeat: renews this worker's claims until stopped; abandons them
/// and exits the process when `terminate` is set.
fn heartbeat(claims: Arc<Claims>, lease: Duration, stop: Arc<AtomicBool>, terminate: Option<Arc<AtomicBool>>) {
    let every = (lease / 4).max(Duration::from_millis(20));
    let tick = Duration::from_millis(20).min(every);
    let mut last = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        if terminate.as_ref().is_some_and(|t| t.load(Ordering::Relaxed)) {
            // no write is in progress from here on: nothing is left half-written
            let _writes = crate::output::block_writes();
            claims.release_all();
            let _ = writeln!(
                std::io::stderr(),
                "alfd worker {}: stopped (SIGTERM or SIGINT); its unfinished units are released for other workers",
                claims.owner()
            );
            std::process::exit(ABANDONED_EXIT_CODE);
        }
        if last.elapsed() >= every {
            claims.renew();
            last = Instant::now();
        }
        std::thread::sleep(tick);
    }
}

/// Stops the heartbeat thread when dropped (also on an early error return).
struct Beating {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Drop for Beating {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join(); // the heartbeat does not panic; a panic there only ends renewals
        }
    }
}

pub(crate) fn work_domain<D: Domain>(
    config: &ExperimentConfig,
    registry: &Registry,
    options: &WorkerOptions,
) -> Result<WorkOutcome, Error> {
    let begun = Instant::now();
    let (resolved, prepared) = prepare::<D>(config, registry)?;
    let cfg = &resolved.config;
    let staging = partial_folder(&options.target);
    let checkpoint = staging.join(".checkpoint");
    let recorded = std::fs::read_to_string(checkpoint.join("fingerprint")).unwrap_or_default();
    if let Some(diff) = crate::output::first_difference(&recorded, &fingerprint(&resolved)?) {
        return Err(Error::Config(ConfigError::Usage(format!(
            "{} was started by another alfd version or configuration ({diff}); run the same alfd binary on \
             every machine",
            staging.display()
        ))));
    }
    let started: Started = std::fs::read(checkpoint.join(SHARD).join(STARTED))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or(Started { force: false, at_ms: 0 });
    let dir = RunDir::open_shared(&options.target, started.force)?;
    let claims = Arc::new(Claims::new(checkpoint.join(SHARD).join("claims"), checkpoint.join("tmp"), options.lease));
    let me = format!("workers/{}", claims.owner());
    let mut stats = WorkerStats { owner: claims.owner().to_string(), ..WorkerStats::default() };
    claims.claim(&me)?;
    let stop = Arc::new(AtomicBool::new(false));
    let beat = {
        let (c, s, t, lease) = (Arc::clone(&claims), Arc::clone(&stop), options.terminate.clone(), options.lease);
        Beating { stop, thread: Some(std::thread::spawn(move || heartbeat(c, lease, s, t))) }
    };
    if claims.holder("merge").is_some() {
        // another worker is merging: nothing is left to do, and nothing may be written
        claims.release_all();
        drop(beat);
        stats.total_seconds = begun.elapsed().as_secs_f64();
        return Ok(WorkOutcome { end: WorkEnd::LeftToOthers, stats });
    }
    let log_dir = checkpoint.join(SHARD).join("log");
    std::fs::create_dir_all(&log_dir).map_err(|e| Error::io(&log_dir, e))?;
    // stat calls: cheap next to a unit, and a short wait when units are short
    let poll = (options.lease / 50).clamp(Duration::from_millis(10), Duration::from_millis(100));
    let store = ShardStore {
        dir: &dir,
        claims: &claims,
        compute: options.compute,
        poll,
        log: log_dir.join(format!("{}.jsonl", claims.owner())),
        started: Mutex::new(Vec::new()),
        stats: Mutex::new(WorkerStats::default()),
        waited_ns: AtomicU64::new(0),
    };
    let parts = Plugins::<D> { registry, cfg, prepared, sharded: true };
    let design = design_of::<D>(&cfg.design);
    let (log, answer_log) = (QueryLog::default(), AnswerLog::new(cfg));
    let (maps, training_sets) = (Maps { dir: &dir, cfg }, TrainingSets { dir: &dir, cfg });
    let observer = Observers(vec![&maps, &training_sets, &log, &answer_log]);
    let runner = Runner { cfg, design: design.as_ref(), parts: &parts, store: &store, observer: &observer };
    let ran = runner.run();
    {
        let s = store.stats();
        stats.computed = s.computed;
        stats.compute_seconds = s.compute_seconds;
        stats.taken_over = s.taken_over.clone();
    }
    stats.wait_seconds = store.waited_ns.load(Ordering::Relaxed) as f64 * 1e-9;
    let ran = match ran {
        Ok(ran) => ran,
        Err(e) => {
            claims.release_all();
            return Err(e);
        }
    };
    // Out of the loop: nothing more of ours is written unless we merge. The
    // merge is claimed before we deregister, so that a merger waiting for us
    // cannot have removed the folder in between.
    let merge = claims.claim("merge");
    claims.release(&me);
    let end = match merge? {
        Claimed::Busy(_) => WorkEnd::LeftToOthers,
        Claimed::Ours(_) => {
            let waiting = Instant::now();
            while !claims.live("workers").is_empty() {
                std::thread::sleep(poll);
            }
            stats.wait_seconds += waiting.elapsed().as_secs_f64();
            let merging = Instant::now();
            // the heartbeat stops before the checkpoint is removed: no renewal may touch it then
            let outcome = finish::<D>(dir, cfg, registry, ran, (log, answer_log), move || drop(beat))?;
            stats.merge_seconds = merging.elapsed().as_secs_f64();
            stats.claim_seconds = claims.spent_ns.load(Ordering::Relaxed) as f64 * 1e-9;
            stats.total_seconds = begun.elapsed().as_secs_f64();
            return Ok(WorkOutcome { end: WorkEnd::Merged(outcome), stats });
        }
    };
    claims.release_all();
    drop(beat);
    stats.claim_seconds = claims.spent_ns.load(Ordering::Relaxed) as f64 * 1e-9;
    stats.total_seconds = begun.elapsed().as_secs_f64();
    Ok(WorkOutcome { end, stats })
}
