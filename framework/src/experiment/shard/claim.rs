//! Claim files: which process computes which unit of a sharded run.
//!
//! A claim is a small JSON file (owner id, host, PID, the process's start
//! time, the lease's end) created atomically: written to a temporary file,
//! then hard-linked to its name, which fails if the name exists (the
//! `O_EXCL` of a link, also atomic on NFS). A heartbeat thread renews the
//! lease of every claim the process holds. A claim whose lease has ended,
//! or whose process is gone (same host, PID not alive with that start
//! time), is taken over: renamed to a tombstone (one rename wins), checked
//! to still be the stale claim, and replaced.
//!
//! Claims only keep workers from doing the same work twice. The output never
//! depends on them: every unit is a pure function of the configuration and
//! the seed, and every file is written atomically, so a unit computed twice
//! (two workers that both judged a claim stale) is saved twice with the
//! same bytes. Leases compare wall clocks of different machines: keep them
//! synchronised (NTP) to well within a lease.

use crate::error::Error;
use crate::output::{host_name, start_time};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// Milliseconds since the Unix epoch (0 for a clock before it).
pub(crate) fn now_ms() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_millis() as u64)
}

/// Who holds a claim, and until when.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct ClaimFile {
    /// The owner's id (`host-pid-start`), unique among live processes.
    pub owner: String,
    pub host: String,
    pub pid: u32,
    /// The process's start time in clock ticks since boot (0: unknown).
    pub started: u64,
    /// When the claim was first made (ms since the epoch).
    pub since_ms: u64,
    /// Until when the claim holds unless renewed (ms since the epoch).
    pub until_ms: u64,
}

impl ClaimFile {
    /// Whether the claim no longer holds at `now`: its lease ended, or its
    /// process on this host is gone.
    pub fn stale(&self, now: u64, host: &str) -> bool {
        if now > self.until_ms {
            return true;
        }
        if self.host != host || !Path::new("/proc/self").exists() {
            return false; // another machine's process: only its lease says
        }
        match start_time(self.pid) {
            Some(t) => self.started != 0 && t != self.started,
            None => true,
        }
    }
}

/// Reads the claim at `path` (`None`: no claim there, or not one alfd wrote).
pub(crate) fn read_claim(path: &Path) -> Option<ClaimFile> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}

/// How a claim attempt ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Claimed {
    /// The claim is ours (`Some`: taken over from that stale claim).
    Ours(Option<ClaimFile>),
    /// Another live process holds it.
    Busy(ClaimFile),
}

/// The claims of one process below one folder.
#[derive(Debug)]
pub(crate) struct Claims {
    dir: PathBuf,
    tmp: PathBuf,
    /// Our id, host, PID and start time.
    me: ClaimFile,
    lease: Duration,
    held: Mutex<BTreeSet<String>>,
    counter: AtomicU64,
    /// Nanoseconds spent claiming, renewing and releasing (the overhead).
    pub spent_ns: AtomicU64,
}

impl Claims {
    /// The claims below `dir` (temporary files in `tmp`, same file system),
    /// with leases of `lease`.
    pub fn new(dir: PathBuf, tmp: PathBuf, lease: Duration) -> Self {
        let (host, pid) = (host_name(), std::process::id());
        let started = start_time(pid).unwrap_or(0);
        let me = ClaimFile { owner: format!("{host}-{pid}-{started}"), host, pid, started, since_ms: 0, until_ms: 0 };
        let counter = AtomicU64::new(0);
        Self { dir, tmp, me, lease, held: Mutex::new(BTreeSet::new()), counter, spent_ns: AtomicU64::new(0) }
    }

    /// Our owner id.
    pub fn owner(&self) -> &str {
        &self.me.owner
    }

    /// The claim file of `name` (a relative path such as `units/rep0/arm/a`).
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(format!("{name}.claim"))
    }

    fn held(&self) -> std::sync::MutexGuard<'_, BTreeSet<String>> {
        self.held.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// A new temporary file holding `claim`.
    fn staged(&self, claim: &ClaimFile) -> Result<PathBuf, Error> {
        let n = self.counter.fetch_add(1, Ordering::Relaxed);
        let tmp = self.tmp.join(format!("claim-{}-{n}", self.me.owner));
        let json =
            serde_json::to_vec(claim).map_err(|e| Error::Render { name: "claim".into(), message: e.to_string() })?;
        std::fs::write(&tmp, json).map_err(|e| Error::io(&tmp, e))?;
        Ok(tmp)
    }

    fn fresh(&self, since_ms: u64) -> ClaimFile {
        let until_ms = now_ms() + self.lease.as_millis() as u64;
        ClaimFile { since_ms, until_ms, ..self.me.clone() }
    }

    /// Tries to claim `name`; takes over a stale claim.
    pub fn claim(&self, name: &str) -> Result<Claimed, Error> {
        let started = std::time::Instant::now();
        let out = self.claim_inner(name);
        self.spent_ns.fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
        out
    }

    fn claim_inner(&self, name: &str) -> Result<Claimed, Error> {
        let path = self.path(name);
        if let Some(parent) = path.parent() {
            create_below(&self.dir, parent)?;
        }
        let mut taken_over = None;
        // a few rounds: a claim can vanish (released) or go stale between looks
        for _ in 0..4 {
            let _writing = crate::output::writing();
            let tmp = self.staged(&self.fresh(now_ms()))?;
            let linked = std::fs::hard_link(&tmp, &path);
            let _ = std::fs::remove_file(&tmp); // only our temporary file
            match linked {
                Ok(()) => {
                    self.held().insert(name.to_string());
                    return Ok(Claimed::Ours(taken_over));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(Error::io(&path, e)),
            }
            let Some(other) = read_claim(&path) else { continue }; // released meanwhile
            if other.owner == self.me.owner {
                self.held().insert(name.to_string());
                return Ok(Claimed::Ours(None));
            }
            if !other.stale(now_ms(), &self.me.host) {
                return Ok(Claimed::Busy(other));
            }
            // take over: the one rename that moves the stale claim wins
            let tomb = path.with_file_name(format!(
                "{}.stale-{}",
                path.file_name().map_or_else(|| "claim".into(), |n| n.to_string_lossy().into_owned()),
                self.me.owner
            ));
            if std::fs::rename(&path, &tomb).is_err() {
                continue; // someone else moved it first
            }
            let moved = read_claim(&tomb);
            if moved.as_ref() != Some(&other) {
                // we moved a fresh claim made meanwhile: put it back unless another exists
                let _ = std::fs::hard_link(&tomb, &path);
                let _ = std::fs::remove_file(&tomb);
                return Ok(match moved {
                    Some(c) => Claimed::Busy(c),
                    None => Claimed::Busy(other),
                });
            }
            let _ = std::fs::remove_file(&tomb);
            taken_over = Some(other);
        }
        Ok(Claimed::Busy(read_claim(&path).unwrap_or_else(|| self.me.clone())))
    }

    /// Gives up claim `name` if we still hold it.
    pub fn release(&self, name: &str) {
        let started = std::time::Instant::now();
        if self.held().remove(name) {
            let path = self.path(name);
            if read_claim(&path).is_some_and(|c| c.owner == self.me.owner) {
                // best effort: a claim left behind only delays others until its lease ends
                let _ = std::fs::remove_file(&path);
            }
        }
        self.spent_ns.fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
    }

    /// Gives up every claim we hold.
    pub fn release_all(&self) {
        let names: Vec<String> = self.held().iter().cloned().collect();
        for n in names {
            self.release(&n);
        }
    }

    /// Extends the lease of every claim we still hold (the heartbeat). A
    /// claim another process has taken over meanwhile is dropped from ours.
    pub fn renew(&self) {
        let started = std::time::Instant::now();
        let names: Vec<String> = self.held().iter().cloned().collect();
        for n in names {
            let path = self.path(&n);
            match read_claim(&path) {
                Some(c) if c.owner == self.me.owner => {
                    let _writing = crate::output::writing();
                    let Ok(tmp) = self.staged(&self.fresh(c.since_ms)) else { continue };
                    if std::fs::rename(&tmp, &path).is_err() {
                        let _ = std::fs::remove_file(&tmp);
                    }
                }
                _ => {
                    self.held().remove(&n);
                }
            }
        }
        self.spent_ns.fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
    }

    /// The live holder of claim `name` if it is another process.
    pub fn holder(&self, name: &str) -> Option<ClaimFile> {
        read_claim(&self.path(name)).filter(|c| c.owner != self.me.owner && !c.stale(now_ms(), &self.me.host))
    }

    /// The live claims below `sub` (e.g. `units`), by name, other than ours.
    pub fn live(&self, sub: &str) -> Vec<(String, ClaimFile)> {
        let mut out = Vec::new();
        let now = now_ms();
        for (name, c) in list_claims(&self.dir, sub) {
            if c.owner != self.me.owner && !c.stale(now, &self.me.host) {
                out.push((name, c));
            }
        }
        out
    }
}

/// Creates `dir` and its parents up to `base`, which must exist: a folder
/// removed meanwhile (the run was merged) is not created again.
fn create_below(base: &Path, dir: &Path) -> Result<(), Error> {
    if dir == base || !dir.starts_with(base) {
        return if base.is_dir() { Ok(()) } else { Err(Error::io(base, std::io::ErrorKind::NotFound.into())) };
    }
    if let Some(parent) = dir.parent() {
        create_below(base, parent)?;
    }
    match std::fs::create_dir(dir) {
        Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => Err(Error::io(dir, e)),
        _ => Ok(()),
    }
}

/// Every claim below `dir/sub`, by name relative to `dir` (without `.claim`).
pub(crate) fn list_claims(dir: &Path, sub: &str) -> Vec<(String, ClaimFile)> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<(String, ClaimFile)>) {
        let Ok(entries) = std::fs::read_dir(d) else { return };
        for e in entries.flatten() {
            let p = e.path();
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                walk(base, &p, out);
            } else if let Some(rel) = p.strip_prefix(base).ok().and_then(|r| r.to_str())
                && let Some(name) = rel.strip_suffix(".claim")
                && let Some(c) = read_claim(&p)
            {
                out.push((name.to_string(), c));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, &dir.join(sub), &mut out);
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn claims(d: &Path, lease_ms: u64) -> Claims {
        std::fs::create_dir_all(d.join("claims")).unwrap();
        std::fs::create_dir_all(d.join("tmp")).unwrap();
        Claims::new(d.join("claims"), d.join("tmp"), Duration::from_millis(lease_ms))
    }

    /// A claim of another machine's process, its lease ending at `until_ms`.
    fn foreign(until_ms: u64) -> ClaimFile {
        ClaimFile {
            owner: "elsewhere-42-7".into(),
            host: "elsewhere".into(),
            pid: 42,
            started: 7,
            since_ms: 1,
            until_ms,
        }
    }

    fn plant(c: &Claims, name: &str, claim: &ClaimFile) {
        let p = c.path(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, serde_json::to_vec(claim).unwrap()).unwrap();
    }

    #[test]
    fn a_unit_is_claimed_once_and_released() {
        let d = tempfile::tempdir().unwrap();
        let c = claims(d.path(), 60_000);
        assert_eq!(c.claim("units/rep0/arm/a").unwrap(), Claimed::Ours(None));
        let on_disk = read_claim(&c.path("units/rep0/arm/a")).unwrap();
        assert_eq!((on_disk.owner.as_str(), on_disk.pid), (c.owner(), std::process::id()));
        c.release("units/rep0/arm/a");
        assert!(!c.path("units/rep0/arm/a").exists());
        // no temporary file is left behind
        assert_eq!(std::fs::read_dir(d.path().join("tmp")).unwrap().count(), 0);
    }

    #[test]
    fn a_live_claim_of_another_machine_is_busy_until_its_lease_ends() {
        let d = tempfile::tempdir().unwrap();
        let c = claims(d.path(), 60_000);
        let live = foreign(now_ms() + 60_000);
        plant(&c, "units/u", &live);
        assert_eq!(c.claim("units/u").unwrap(), Claimed::Busy(live.clone()));
        assert_eq!(c.live("units").len(), 1);
        // the lease ends: taken over, and the claim is ours
        let expired = foreign(now_ms().saturating_sub(1));
        plant(&c, "units/u", &expired);
        assert_eq!(c.claim("units/u").unwrap(), Claimed::Ours(Some(expired)));
        assert_eq!(read_claim(&c.path("units/u")).unwrap().owner, c.owner());
        assert!(c.live("units").is_empty());
        let leftovers: Vec<_> = std::fs::read_dir(d.path().join("claims/units")).unwrap().flatten().collect();
        assert_eq!(leftovers.len(), 1, "only the claim, no tombstone");
    }

    #[test]
    fn a_dead_local_process_is_taken_over_before_its_lease_ends() {
        if start_time(std::process::id()).is_none() {
            return; // liveness is only known through /proc
        }
        let d = tempfile::tempdir().unwrap();
        let c = claims(d.path(), 60_000);
        // this host, our PID but another start time: a process that is gone
        let gone = ClaimFile { owner: "x".into(), started: 1, until_ms: now_ms() + 60_000, ..c.me.clone() };
        plant(&c, "units/u", &gone);
        assert_eq!(c.claim("units/u").unwrap(), Claimed::Ours(Some(gone)));
    }

    #[test]
    fn the_heartbeat_extends_the_lease() {
        let d = tempfile::tempdir().unwrap();
        let c = claims(d.path(), 200);
        assert_eq!(c.claim("merge").unwrap(), Claimed::Ours(None));
        let first = read_claim(&c.path("merge")).unwrap();
        std::thread::sleep(Duration::from_millis(20));
        c.renew();
        let renewed = read_claim(&c.path("merge")).unwrap();
        assert!(renewed.until_ms > first.until_ms && renewed.since_ms == first.since_ms);
        // another process took it over meanwhile: renewing drops it, never overwrites
        let other = foreign(now_ms() + 60_000);
        plant(&c, "merge", &other);
        c.renew();
        assert_eq!(read_claim(&c.path("merge")).unwrap(), other);
        c.release("merge");
        assert!(c.path("merge").exists(), "not ours to remove");
    }
}
