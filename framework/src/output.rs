//! Run folders, written atomically and resumable after an interruption.
//!
//! Everything goes into a hidden partial folder next to the target
//! (`.NAME.partial`); [`RunDir::commit`] renames it into place. A run that
//! fails with an error before it finished any work leaves nothing behind:
//! the partial folder is removed when the [`RunDir`] is dropped uncommitted.
//!
//! A run that fails later (a full disk, an I/O error, a plugin's error), or
//! is *killed* (Ctrl-C, `kill`, a lost machine), keeps its partial
//! folder, and with it the finished work units the experiment saved there
//! ([`RunDir::save_unit`]: one arm of one repetition, one subset fit). Started
//! again with `resume`, the run reloads those units instead of recomputing
//! them. Every unit is a pure function of the configuration and the seed, so
//! a resumed run writes the same files, byte for byte, as an uninterrupted
//! one; the partial folder records the configuration it was started with
//! (the *fingerprint*) and refuses to resume under a different one.
//!
//! The run-folder safety rule (docs/reliability.md): the target must end in
//! a plain folder name and must not be the working directory, one of its
//! ancestors or `$HOME`; `force` replaces only a folder alfd wrote (it holds
//! alfd's `manifest.json` or `suite.json`, or is a partial folder with its
//! checkpoint), never anything else.

use crate::error::{ConfigError, Error};
use std::path::{Path, PathBuf};

/// Inside the partial folder: the fingerprint, the lock and the saved units.
const CHECKPOINT: &str = ".checkpoint";

/// Environment variable of the interruption test hook: the process exits
/// with [`KILLED_EXIT_CODE`], leaving its partial folder as a kill would,
/// right after saving that many units.
pub const KILL_AFTER_UNITS: &str = "ALFD_TEST_KILL_AFTER_UNITS";
/// Exit code of the interruption test hook.
pub const KILLED_EXIT_CODE: i32 = 137;
/// Environment variable of the failure test hook: after this process has
/// saved that many units, saving the next fails as on a full disk (an
/// ordinary error the run returns, unlike [`KILL_AFTER_UNITS`]).
pub const FAIL_AFTER_UNITS: &str = "ALFD_TEST_FAIL_AFTER_UNITS";

/// How to open a run folder.
#[derive(Debug, Clone, Copy, Default)]
pub struct DirOptions<'a> {
    /// Replace an existing run folder, or discard an interrupted one.
    pub force: bool,
    /// Continue an interrupted run of the same configuration.
    pub resume: bool,
    /// What the run is a function of (its resolved configuration and the
    /// alfd version); a partial folder with another fingerprint is not resumed.
    pub fingerprint: &'a str,
}

/// A run folder being written.
#[derive(Debug)]
pub struct RunDir {
    target: PathBuf,
    staging: PathBuf,
    force: bool,
    committed: bool,
    resumed: usize,
    /// Written by several processes at once (a sharded run): every write is
    /// atomic, and dropping it never removes anything.
    shared: bool,
}

/// Inside a sharded run's checkpoint: its state (see `experiment::shard`).
pub const SHARD: &str = "shard";

/// Held (shared) by every write of a sharded run's folder; an abandoning
/// worker takes it exclusively, so that it exits between writes, never in
/// the middle of one.
static WRITES: std::sync::RwLock<()> = std::sync::RwLock::new(());

/// Held while writing a file of a shared run folder's checkpoint (a claim),
/// for the same reason as every other write of it.
pub fn writing() -> std::sync::RwLockReadGuard<'static, ()> {
    WRITES.read().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Blocks every further write of shared run folders in this process and
/// waits for those in progress (a worker that abandons its work on SIGTERM
/// exits while holding it).
pub fn block_writes() -> std::sync::RwLockWriteGuard<'static, ()> {
    WRITES.write().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl RunDir {
    /// Starts a run folder at `target`. An existing folder is an error unless
    /// `force`; so is an interrupted run's partial folder, unless `resume`
    /// (continue it: same fingerprint required) or `force` (discard it).
    pub fn create(target: &Path, options: &DirOptions<'_>) -> Result<Self, Error> {
        let usage = |m: String| Error::Config(ConfigError::Usage(m));
        check_target(target)?;
        if target.exists() {
            if !options.force {
                return Err(usage(format!(
                    "run folder {} already exists; choose another --out or pass --force to replace it",
                    target.display()
                )));
            }
            refuse_foreign(target)?;
        }
        let staging = partial_folder(target);
        if let Some(parent) = staging.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
        let checkpoint = staging.join(CHECKPOINT);
        let mut resumed = 0;
        if checkpoint.join(SHARD).is_dir() && !options.force {
            return Err(usage(format!(
                "{} is a sharded run (several workers share it): continue it with `alfd worker {}` or \
                 `alfd run CONFIG --out {1} --workers N --resume`, see its state with `alfd status {1}`, or pass \
                 --force to discard it",
                staging.display(),
                target.display()
            )));
        }
        if staging.exists() {
            if let Some(pid) = live_writer(&checkpoint.join("lock")) {
                return Err(usage(format!(
                    "{} is being written by process {pid} (another alfd run of {}); wait for it or stop it \
                     (if no such run is active, delete {})",
                    staging.display(),
                    target.display(),
                    checkpoint.join("lock").display()
                )));
            }
            let units = count_files(&checkpoint.join("units"));
            if options.resume {
                let path = checkpoint.join("fingerprint");
                let old = std::fs::read_to_string(&path).unwrap_or_default();
                if let Some(diff) = first_difference(&old, options.fingerprint) {
                    return Err(usage(format!(
                        "cannot resume {}: it was started with another configuration or alfd version \
                         ({diff}); run with its original config, or pass --force without --resume to start over",
                        staging.display()
                    )));
                }
                resumed = units;
            } else if options.force {
                if !checkpoint.is_dir() {
                    return Err(usage(format!(
                        "{} is not a partial folder alfd wrote (it holds no .checkpoint), so --force does not \
                         delete it; move it away or choose another --out",
                        staging.display()
                    )));
                }
                std::fs::remove_dir_all(&staging).map_err(|e| Error::io(&staging, e))?;
            } else {
                return Err(usage(format!(
                    "an interrupted run of {} is in {} ({units} finished units kept); pass --resume to \
                     continue it, or --force to discard it and start over",
                    target.display(),
                    staging.display()
                )));
            }
        }
        std::fs::create_dir_all(&checkpoint).map_err(|e| Error::io(&checkpoint, e))?;
        write_atomic(&checkpoint.join("fingerprint"), options.fingerprint.as_bytes())?;
        write_atomic(&checkpoint.join("lock"), lock_contents().as_bytes())?;
        Ok(Self {
            target: target.to_path_buf(),
            staging,
            force: options.force,
            committed: false,
            resumed,
            shared: false,
        })
    }

    /// Turns a new run folder into a sharded run's shared folder: its lock
    /// goes (workers claim units instead) and `state` (relative path →
    /// bytes) is written below `.checkpoint/shard/`. The folder stays when the
    /// value is dropped; [`RunDir::open_shared`] opens it in every worker.
    pub fn share(mut self, state: &[(&str, &[u8])]) -> Result<PathBuf, Error> {
        let shard = self.staging.join(CHECKPOINT).join(SHARD);
        for dir in [shard.join("claims"), self.staging.join(CHECKPOINT).join("tmp")] {
            std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        }
        for (name, bytes) in state {
            write_atomic(&shard.join(name), bytes)?;
        }
        let lock = self.staging.join(CHECKPOINT).join("lock");
        std::fs::remove_file(&lock).map_err(|e| Error::io(&lock, e))?;
        self.shared = true;
        Ok(self.staging.clone())
    }

    /// Leaves this (uncommitted) run folder in place for a later `--resume`,
    /// whatever it holds, without its lock: a suite prepared for a cluster
    /// (`alfd slurm`), whose members' jobs fill it and whose last job
    /// resumes it to write the suite's files. Returns the partial folder.
    pub fn keep_for_resume(mut self) -> Result<PathBuf, Error> {
        let lock = self.staging.join(CHECKPOINT).join("lock");
        std::fs::remove_file(&lock).map_err(|e| Error::io(&lock, e))?;
        self.shared = true;
        Ok(self.staging.clone())
    }

    /// The shared folder of the sharded run of `target`, as one of its
    /// workers writes it (atomic writes; nothing removed on drop). `force`:
    /// the commit may replace an old run folder at `target`.
    pub fn open_shared(target: &Path, force: bool) -> Result<Self, Error> {
        let staging = partial_folder(target);
        if !staging.join(CHECKPOINT).join(SHARD).is_dir() {
            return Err(Error::Config(ConfigError::Usage(format!(
                "{} holds no sharded run of {} (start one with `alfd run CONFIG --out {1} --workers N` or \
                 `alfd slurm CONFIG --out {1}`)",
                staging.display(),
                target.display()
            ))));
        }
        let resumed = count_files(&staging.join(CHECKPOINT).join("units"));
        Ok(Self { target: target.to_path_buf(), staging, force, committed: false, resumed, shared: true })
    }

    /// Where the folder is being written (the hidden partial folder) until
    /// [`RunDir::commit`] moves it into place.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The run folder this one becomes when committed.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// How many saved units an interrupted run left for this one.
    pub fn resumed(&self) -> usize {
        self.resumed
    }

    /// Writes `bytes` to `relative` inside the run folder (parents created).
    pub fn write(&self, relative: &str, bytes: &[u8]) -> Result<(), Error> {
        let path = self.staging.join(relative);
        if self.shared {
            return self.write_shared(&path, bytes);
        }
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
        std::fs::write(&path, bytes).map_err(|e| Error::io(self.target.join(relative), e))
    }

    /// A write to the shared folder: atomic, through a temporary file in
    /// the checkpoint (removed with it), so that two workers writing the
    /// same file and a worker killed mid-write leave only whole files; and
    /// refused once the run is merged (the folder then no longer exists).
    fn write_shared(&self, path: &Path, bytes: &[u8]) -> Result<(), Error> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let _writing = WRITES.read().unwrap_or_else(std::sync::PoisonError::into_inner);
        let tmp_dir = self.staging.join(CHECKPOINT).join("tmp");
        if !self.staging.join(CHECKPOINT).is_dir() {
            return Err(Error::Config(ConfigError::Usage(format!(
                "{}: the sharded run was merged (or discarded) by another process meanwhile",
                self.staging.display()
            ))));
        }
        for dir in [Some(tmp_dir.as_path()), path.parent()].into_iter().flatten() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = tmp_dir.join(format!("{}-{}-{n}", host_name(), std::process::id()));
        std::fs::write(&tmp, bytes).map_err(|e| Error::io(&tmp, e))?;
        std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            Error::io(path, e)
        })
    }

    /// The saved unit `key` (a relative path such as `rep0/arm/novelty`), if
    /// an interrupted run of the same configuration finished it.
    pub fn unit(&self, key: &str) -> Option<Vec<u8>> {
        std::fs::read(self.unit_path(key)).ok()
    }

    /// Saves a finished unit atomically: a kill mid-write leaves no half unit.
    pub fn save_unit(&self, key: &str, bytes: &[u8]) -> Result<(), Error> {
        let path = self.unit_path(key);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
        if let Some(limit) = std::env::var(FAIL_AFTER_UNITS).ok().and_then(|v| v.parse::<usize>().ok()) {
            // Test hook (tests/integration/safety.rs): the disk fills up
            // after `limit` units.
            static SAVED: std::sync::Mutex<usize> = std::sync::Mutex::new(0);
            let mut saved = SAVED.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            if *saved >= limit {
                let full = std::io::Error::new(
                    std::io::ErrorKind::StorageFull,
                    format!("No space left on device (simulated by {FAIL_AFTER_UNITS})"),
                );
                return Err(Error::io(&path, full));
            }
            *saved += 1;
        }
        match std::env::var(KILL_AFTER_UNITS).ok().and_then(|v| v.parse::<usize>().ok()) {
            None if self.shared => self.write_shared(&path, bytes),
            None => write_atomic(&path, bytes),
            Some(limit) => {
                // Test hook (tests/integration/resume.rs): die like a killed
                // process, without unwinding, once this process has saved
                // `limit` units; the lock keeps other threads from saving more.
                static SAVED: std::sync::Mutex<usize> = std::sync::Mutex::new(0);
                let mut saved = SAVED.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                if *saved < limit {
                    write_atomic(&path, bytes)?;
                    *saved += 1;
                }
                if *saved >= limit {
                    std::process::exit(KILLED_EXIT_CODE);
                }
                Ok(())
            }
        }
    }

    fn unit_path(&self, key: &str) -> PathBuf {
        unit_file(&self.staging, key)
    }

    /// Drops the saved units and moves the finished folder into place
    /// (replacing an old one if forced).
    pub fn commit(mut self) -> Result<PathBuf, Error> {
        if self.target.exists() {
            if !self.force {
                return Err(Error::Config(ConfigError::Usage(format!(
                    "run folder {} appeared while running; pass --force to replace it",
                    self.target.display()
                ))));
            }
            refuse_foreign(&self.target)?;
            std::fs::remove_dir_all(&self.target).map_err(|e| Error::io(&self.target, e))?;
        }
        let checkpoint = self.staging.join(CHECKPOINT);
        std::fs::remove_dir_all(&checkpoint).map_err(|e| Error::io(&checkpoint, e))?;
        std::fs::rename(&self.staging, &self.target).map_err(|e| Error::io(&self.target, e))?;
        self.committed = true;
        Ok(self.target.clone())
    }
}

/// Refuses a target that is not a plain folder name (`.`, `..`, `/`, a path
/// ending in `..`), or that is the working directory, one of its ancestors
/// or the home folder: nothing alfd would ever replace or rename into.
fn check_target(target: &Path) -> Result<(), Error> {
    let refuse = |why: &str| {
        Err(Error::Config(ConfigError::Usage(format!(
            "--out {}: {why}; a run folder must be a new or alfd-written folder such as runs/NAME",
            target.display()
        ))))
    };
    if !matches!(target.components().next_back(), Some(std::path::Component::Normal(_))) {
        return refuse("not a folder name (it ends in `.`, `..` or `/`)");
    }
    let Ok(full) = std::fs::canonicalize(target) else { return Ok(()) }; // does not exist yet
    if std::env::current_dir().and_then(std::fs::canonicalize).is_ok_and(|cwd| cwd.starts_with(&full)) {
        return refuse("it is the working directory or one of its ancestors");
    }
    let home = std::env::var_os("HOME").map(PathBuf::from).and_then(|h| std::fs::canonicalize(h).ok());
    if home.is_some_and(|h| h.starts_with(&full)) {
        return refuse("it is the home folder or one of its ancestors");
    }
    Ok(())
}

/// Whether `dir` is a folder alfd wrote: a run folder (its `manifest.json`
/// records the alfd version), a suite folder (`suite.json` likewise), or
/// a partial folder with its checkpoint.
pub fn is_run_folder(dir: &Path) -> bool {
    let written_by_alfd = |file: &str| {
        let path = dir.join(file);
        // a manifest is a few kilobytes; anything huge is not one
        let small = std::fs::metadata(&path).is_ok_and(|m| m.is_file() && m.len() < 64 << 20);
        small
            && std::fs::read(&path)
                .ok()
                .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
                .is_some_and(|v| v.get("alfd_version").is_some_and(serde_json::Value::is_string))
    };
    let is_dir = std::fs::symlink_metadata(dir).is_ok_and(|m| m.is_dir());
    is_dir
        && (written_by_alfd("manifest.json")
            || written_by_alfd("suite.json")
            || dir.join(CHECKPOINT).join("fingerprint").is_file())
}

/// Refuses to replace `target` unless alfd wrote it ([`is_run_folder`]).
fn refuse_foreign(target: &Path) -> Result<(), Error> {
    if is_run_folder(target) {
        return Ok(());
    }
    Err(Error::Config(ConfigError::Usage(format!(
        "{} is not a run folder alfd wrote (it has no alfd manifest.json or suite.json), so --force does not \
         replace it; choose another --out, or move it away yourself",
        target.display()
    ))))
}

/// The partial folder of an unfinished run of `target` and how many finished
/// units it keeps, if it keeps any (a suite's: its finished members and its
/// members' units).
pub fn kept_work(target: &Path) -> Option<(PathBuf, usize)> {
    let staging = partial_folder(target);
    let units = finished_work(&staging);
    (units > 0).then_some((staging, units))
}

/// Finished work in partial folder `staging`: its saved units, and in a
/// suite's, each finished member and the units of an unfinished one.
fn finished_work(staging: &Path) -> usize {
    let mut n = count_files(&staging.join(CHECKPOINT).join("units"));
    let Ok(entries) = std::fs::read_dir(staging) else { return n };
    for e in entries.flatten() {
        if !e.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.ends_with(".partial") {
            n += finished_work(&e.path());
        } else if e.path().join("manifest.json").is_file() {
            n += 1;
        }
    }
    n
}

/// The hidden partial folder a run of `target` is written in: `.NAME.partial`
/// beside it.
pub fn partial_folder(target: &Path) -> PathBuf {
    let name = target.file_name().map_or_else(|| "run".into(), |n| n.to_string_lossy().into_owned());
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    parent.join(format!(".{name}.partial"))
}

fn unit_file(staging: &Path, key: &str) -> PathBuf {
    staging.join(CHECKPOINT).join("units").join(format!("{key}.json"))
}

/// A read-only look at the partial folder of an unfinished run (interrupted,
/// or still being written by another process), for interim reports. It
/// takes no lock and writes nothing.
#[derive(Debug)]
pub struct PartialRun {
    staging: PathBuf,
}

impl PartialRun {
    /// The partial folder of the run of `target`; an error if there is none.
    pub fn open(target: &Path) -> Result<Self, Error> {
        let staging = partial_folder(target);
        if !staging.join(CHECKPOINT).join("fingerprint").is_file() {
            return Err(Error::Config(ConfigError::Usage(format!(
                "no unfinished run of {} to report on ({} does not exist or holds no checkpoint)",
                target.display(),
                staging.display()
            ))));
        }
        Ok(Self { staging })
    }

    /// The partial folder.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// What the run was started with (see [`DirOptions::fingerprint`]).
    pub fn fingerprint(&self) -> Result<String, Error> {
        let path = self.staging.join(CHECKPOINT).join("fingerprint");
        std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))
    }

    /// The saved unit `key`, if the run has finished it.
    pub fn unit(&self, key: &str) -> Option<Vec<u8>> {
        std::fs::read(unit_file(&self.staging, key)).ok()
    }

    /// How many units the run has finished.
    pub fn units(&self) -> usize {
        count_files(&self.staging.join(CHECKPOINT).join("units"))
    }

    /// The process still writing the folder, if one is.
    pub fn writer(&self) -> Option<u32> {
        live_writer(&self.staging.join(CHECKPOINT).join("lock"))
    }
}

impl Drop for RunDir {
    fn drop(&mut self) {
        if self.committed || self.shared {
            return;
        }
        if finished_work(&self.staging) > 0 {
            // A failed run keeps its finished work for `--resume`; the lock
            // goes, so that nobody waits for this process.
            let _ = std::fs::remove_file(self.staging.join(CHECKPOINT).join("lock"));
        } else {
            // Best effort: a partial folder we cannot remove is only litter,
            // and the run already reports its own error.
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// This machine's name (`/proc/sys/kernel/hostname`, else `$HOSTNAME`, else
/// "localhost"): with the PID it names a process among several machines.
pub fn host_name() -> String {
    let name = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|s| s.trim().to_string())
        .unwrap_or_default();
    if name.is_empty() { "localhost".into() } else { name }
}

/// This process's lock: its PID and, where `/proc` tells it, its start time,
/// so that a later process that happens to get the same PID (after a reboot,
/// or PIDs wrapping around during a long interruption) is not taken for the
/// writer.
fn lock_contents() -> String {
    let pid = std::process::id();
    match start_time(pid) {
        Some(t) => format!("{pid} {t}"),
        None => pid.to_string(),
    }
}

/// Start time of process `pid` in clock ticks since boot (`/proc/PID/stat`
/// field 22), if known.
pub fn start_time(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // after the parenthesised command name come fields 3 (state) onwards
    let rest = stat.rsplit_once(')')?.1;
    rest.split_whitespace().nth(22 - 3)?.parse().ok()
}

/// The process named in `lock`, if it is another process that is still alive:
/// the same PID with the same start time (a lock without a start time: the
/// PID alone). Known on Linux through `/proc`; elsewhere a lock is never
/// considered live.
fn live_writer(lock: &Path) -> Option<u32> {
    let text = std::fs::read_to_string(lock).ok()?;
    let mut fields = text.split_whitespace();
    let pid: u32 = fields.next()?.parse().ok()?;
    if pid == std::process::id() {
        return None;
    }
    let alive = match fields.next().and_then(|t| t.parse::<u64>().ok()) {
        Some(started) => start_time(pid) == Some(started),
        None => Path::new("/proc").join(pid.to_string()).exists(),
    };
    alive.then_some(pid)
}

/// Files below `dir`, recursively (0 if it does not exist).
fn count_files(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else { return 0 };
    entries
        .flatten()
        .map(|e| match e.file_type() {
            Ok(t) if t.is_dir() => count_files(&e.path()),
            Ok(t) if t.is_file() => usize::from(!e.file_name().to_string_lossy().starts_with('.')),
            _ => 0,
        })
        .sum()
}

/// The first line where `old` and `new` differ, both quoted; `None` if equal.
pub(crate) fn first_difference(old: &str, new: &str) -> Option<String> {
    if old == new {
        return None;
    }
    let (mut a, mut b) = (old.lines(), new.lines());
    for line in 1.. {
        match (a.next(), b.next()) {
            (Some(x), Some(y)) if x == y => {}
            (x, y) => {
                let show = |l: Option<&str>| l.map_or_else(|| "nothing".to_string(), |l| format!("`{}`", l.trim()));
                return Some(format!("line {line}: {} then, {} now", show(x), show(y)));
            }
        }
    }
    None
}

/// Writes `bytes` to `path` atomically (temporary file + rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let name = path.file_name().map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fresh(force: bool) -> DirOptions<'static> {
        DirOptions { force, resume: false, fingerprint: "config v1" }
    }

    #[test]
    fn uncommitted_run_leaves_nothing() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("run");
        {
            let r = RunDir::create(&target, &fresh(false)).unwrap();
            r.write("a/b.txt", b"x").unwrap();
        }
        assert!(!target.exists());
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0);
    }

    #[test]
    fn existing_folder_needs_force() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("run");
        let r = RunDir::create(&target, &fresh(false)).unwrap();
        r.write("x.txt", b"1").unwrap();
        r.write("manifest.json", br#"{"alfd_version": "0.1.0"}"#).unwrap();
        r.commit().unwrap();
        assert!(matches!(RunDir::create(&target, &fresh(false)), Err(Error::Config(ConfigError::Usage(_)))));
        let r = RunDir::create(&target, &fresh(true)).unwrap();
        r.write("y.txt", b"2").unwrap();
        r.commit().unwrap();
        assert!(target.join("y.txt").exists());
        assert!(!target.join("x.txt").exists());
    }

    #[test]
    fn issue_15_force_replaces_only_alfd_folders() {
        let d = tempfile::tempdir().unwrap();
        let mine = d.path().join("mine");
        std::fs::create_dir(&mine).unwrap();
        std::fs::write(mine.join("draft.tex"), "x").unwrap();
        let m = usage_message(RunDir::create(&mine, &fresh(true)));
        assert!(m.contains("is not a run folder alfd wrote"), "{m}");
        assert!(mine.join("draft.tex").exists() && !d.path().join(".mine.partial").exists());
        // a folder named like a partial folder but without a checkpoint is not alfd's either
        let stray = d.path().join(".run.partial");
        std::fs::create_dir(&stray).unwrap();
        std::fs::write(stray.join("keep.txt"), "x").unwrap();
        let m = usage_message(RunDir::create(&d.path().join("run"), &fresh(true)));
        assert!(m.contains("not a partial folder alfd wrote"), "{m}");
        assert!(stray.join("keep.txt").exists());
        for bad in [".", "..", "/", "a/.."] {
            let m = usage_message(RunDir::create(Path::new(bad), &fresh(true)));
            assert!(m.contains("not a folder name"), "{bad}: {m}");
        }
    }

    #[test]
    fn issue_15_a_failed_run_keeps_its_finished_units() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("run");
        {
            let r = RunDir::create(&target, &fresh(false)).unwrap();
            r.save_unit("rep0/arm/a", b"a").unwrap();
            // dropped uncommitted: the run returned an error
        }
        let partial = d.path().join(".run.partial");
        assert_eq!(kept_work(&target), Some((partial.clone(), 1)));
        assert!(!partial.join(CHECKPOINT).join("lock").exists());
        let r = RunDir::create(&target, &DirOptions { resume: true, ..fresh(false) }).unwrap();
        assert_eq!(r.unit("rep0/arm/a").as_deref(), Some(&b"a"[..]));
        // a suite's: the unfinished member's units count
        let suite = d.path().join("suite");
        {
            let s = RunDir::create(&suite, &fresh(false)).unwrap();
            let m = RunDir::create(&s.path().join("member"), &fresh(false)).unwrap();
            m.save_unit("rep0/arm/a", b"a").unwrap();
        }
        assert_eq!(kept_work(&suite).map(|k| k.1), Some(1));
    }

    /// A killed run: the value is never dropped, as when the process dies.
    fn interrupted(target: &Path, fingerprint: &str, units: &[&str]) {
        let r = RunDir::create(target, &DirOptions { fingerprint, ..fresh(false) }).unwrap();
        r.write("maps/a.txt", b"half").unwrap();
        for u in units {
            r.save_unit(u, u.as_bytes()).unwrap();
        }
        std::mem::forget(r);
    }

    fn usage_message(r: Result<RunDir, Error>) -> String {
        match r {
            Err(Error::Config(ConfigError::Usage(m))) => m,
            other => panic!("expected a usage error, got {other:?}"),
        }
    }

    #[test]
    fn interrupted_run_resumes_with_its_units_and_commits_clean() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("run");
        interrupted(&target, "config v1", &["rep0/arm/a", "rep0/subsets/a/n2-r0"]);
        let partial = d.path().join(".run.partial");
        assert!(partial.join("maps/a.txt").exists() && !target.exists());
        // neither resume nor force: told both ways out, nothing touched
        let m = usage_message(RunDir::create(&target, &fresh(false)));
        assert!(m.contains("--resume") && m.contains("--force") && m.contains("2 finished units"), "{m}");
        let r = RunDir::create(&target, &DirOptions { resume: true, ..fresh(false) }).unwrap();
        assert_eq!(r.resumed(), 2);
        assert_eq!(r.unit("rep0/arm/a").as_deref(), Some(&b"rep0/arm/a"[..]));
        assert_eq!(r.unit("rep0/arm/b"), None);
        r.write("summary.md", b"done").unwrap();
        let out = r.commit().unwrap();
        assert!(out.join("maps/a.txt").exists() && out.join("summary.md").exists());
        assert!(!out.join(CHECKPOINT).exists() && !partial.exists());
    }

    #[test]
    fn resume_refuses_another_fingerprint_and_keeps_the_units() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("run");
        interrupted(&target, "seed = 1\nsize = 64\n", &["rep0/arm/a"]);
        let other = DirOptions { resume: true, fingerprint: "seed = 1\nsize = 128\n", ..fresh(false) };
        let m = usage_message(RunDir::create(&target, &other));
        assert!(m.contains("line 2: `size = 64` then, `size = 128` now"), "{m}");
        assert_eq!(count_files(&d.path().join(".run.partial/.checkpoint/units")), 1, "kept");
        // --force without --resume discards it
        let r = RunDir::create(&target, &DirOptions { fingerprint: "seed = 1\nsize = 128\n", ..fresh(true) }).unwrap();
        assert_eq!((r.resumed(), r.unit("rep0/arm/a")), (0, None));
    }

    #[test]
    fn a_live_writer_is_never_disturbed() {
        if !Path::new("/proc/1").exists() {
            return; // liveness is only known through /proc
        }
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("run");
        interrupted(&target, "config v1", &[]);
        std::fs::write(d.path().join(".run.partial/.checkpoint/lock"), "1").unwrap();
        for options in [fresh(true), DirOptions { resume: true, ..fresh(false) }] {
            let m = usage_message(RunDir::create(&target, &options));
            assert!(m.contains("being written by process 1"), "{m}");
        }
        assert!(d.path().join(".run.partial/maps/a.txt").exists());
    }

    #[test]
    fn a_reused_pid_is_not_a_live_writer() {
        let Some(started) = start_time(1) else {
            return; // start times are only known through /proc
        };
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("run");
        let lock = d.path().join(".run.partial/.checkpoint/lock");
        interrupted(&target, "config v1", &[]);
        // process 1 is alive, but it is not the process that wrote the lock
        std::fs::write(&lock, format!("1 {}", started + 1)).unwrap();
        let options = DirOptions { resume: true, ..fresh(false) };
        let dir = RunDir::create(&target, &options).unwrap();
        // the lock now names this process, with its start time
        let text = std::fs::read_to_string(&lock).unwrap();
        let own = format!("{} {}", std::process::id(), start_time(std::process::id()).unwrap());
        assert_eq!(text, own);
        std::mem::forget(dir); // killed: the partial folder stays
        // the same PID with its real start time is live
        std::fs::write(&lock, format!("1 {started}")).unwrap();
        let m = usage_message(RunDir::create(&target, &options));
        assert!(m.contains("being written by process 1"), "{m}");
    }
}
