//! `alfd status DIR`: the units of a sharded run per phase (done, claimed by
//! a live worker, free), its live workers and an estimate of the time left,
//! read from the shared folder alone (no plugin is built, nothing written).

use super::claim::{list_claims, now_ms};
use super::{CONFIG, recorded_config};
use crate::config::DesignConfig;
use crate::error::{ConfigError, Error};
use crate::output::{SHARD, host_name, is_run_folder, partial_folder};
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

/// One phase of a sharded run (`arms`, `subsets`).
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseStatus {
    /// The phase.
    pub name: String,
    /// Finished units.
    pub done: usize,
    /// Units a live worker is computing.
    pub claimed: usize,
    /// Units of the phase, as far as known now.
    pub total: usize,
    /// Arms whose units of this phase are not known yet (the subset draws
    /// of an arm whose final training set is not there yet).
    pub unknown_arms: usize,
    /// Arms whose units of this phase are known (subsets: finished arms).
    pub known_arms: usize,
    /// Mean seconds per finished unit, from the workers' logs.
    pub mean_seconds: Option<f64>,
}

impl PhaseStatus {
    /// Units neither finished nor claimed (of the known total).
    pub fn free(&self) -> usize {
        self.total.saturating_sub(self.done + self.claimed)
    }
}

/// The state of a sharded run.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardStatus {
    /// The phases, in the order they run.
    pub phases: Vec<PhaseStatus>,
    /// Ids of the live workers.
    pub workers: Vec<String>,
    /// Estimated seconds until every unit is finished (`None`: nothing to
    /// estimate from yet).
    pub eta_seconds: Option<f64>,
    /// Seconds since the run was started.
    pub elapsed_seconds: f64,
}

/// The state of the sharded run of `target`.
pub fn status(target: &Path) -> Result<ShardStatus, Error> {
    let staging = partial_folder(target);
    let shard = staging.join(".checkpoint").join(SHARD);
    if !shard.join(CONFIG).is_file() {
        let what = if is_run_folder(target) { "is a finished run folder" } else { "has no sharded run" };
        return Err(Error::Config(ConfigError::Usage(format!(
            "{} {what} ({} holds no sharded-run state)",
            target.display(),
            staging.display()
        ))));
    }
    let cfg = recorded_config(&staging)?;
    let units = staging.join(".checkpoint").join("units");
    let (now, host) = (now_ms(), host_name());
    let claimed: Vec<String> = list_claims(&shard.join("claims"), "units")
        .into_iter()
        .filter(|(_, c)| !c.stale(now, &host))
        .map(|(n, _)| n.trim_start_matches("units/").to_string())
        .collect();
    let workers: Vec<String> = list_claims(&shard.join("claims"), "workers")
        .into_iter()
        .filter(|(_, c)| !c.stale(now, &host))
        .map(|(_, c)| c.owner)
        .collect();
    let means = mean_seconds(&shard.join("log"));
    let is_claimed = |key: &str| claimed.iter().any(|c| c == key);
    let mut arms = PhaseStatus {
        name: "arms".into(),
        done: 0,
        claimed: 0,
        total: 0,
        unknown_arms: 0,
        known_arms: 0,
        mean_seconds: means.get("arms").copied(),
    };
    let mut subsets =
        PhaseStatus { name: "subsets".into(), mean_seconds: means.get("subsets").copied(), ..arms.clone() };
    for rep in 0..cfg.repetitions {
        for arm in &cfg.arms {
            let key = super::super::store::arm_key(rep, &arm.name);
            arms.total += 1;
            let saved = std::fs::read(units.join(format!("{key}.json"))).ok();
            match (&saved, is_claimed(&key)) {
                (Some(_), _) => arms.done += 1,
                (None, true) => arms.claimed += 1,
                (None, false) => {}
            }
            let DesignConfig::Subsets(d) = &cfg.design else { continue };
            let Some(len) = saved.as_deref().and_then(training_len) else {
                subsets.unknown_arms += 1;
                continue;
            };
            subsets.known_arms += 1;
            for key in crate::experiment::design::subset_unit_keys(d, rep, &arm.name, len) {
                subsets.total += 1;
                if units.join(format!("{key}.json")).is_file() {
                    subsets.done += 1;
                } else if is_claimed(&key) {
                    subsets.claimed += 1;
                }
            }
        }
    }
    let mut phases = vec![arms];
    if matches!(cfg.design, DesignConfig::Subsets(_)) {
        phases.push(subsets);
    }
    let started = std::fs::read(shard.join(super::STARTED))
        .ok()
        .and_then(|b| serde_json::from_slice::<super::Started>(&b).ok())
        .map_or(now, |s| s.at_ms);
    let eta_seconds = eta(&phases, workers.len());
    Ok(ShardStatus { phases, workers, eta_seconds, elapsed_seconds: now.saturating_sub(started) as f64 / 1000.0 })
}

/// Seconds left: every unit not finished, at its phase's mean time, spread
/// over the live workers (at least one). An arm whose subset draws are not
/// known yet counts as many draws as the finished arms have on average.
fn eta(phases: &[PhaseStatus], workers: usize) -> Option<f64> {
    let mut seconds = 0.0;
    for p in phases {
        let per_arm = match (p.unknown_arms, p.known_arms) {
            (0, _) => 0.0,
            (_, 0) => return None, // no arm's draws known yet
            (_, known) => p.total as f64 / known as f64,
        };
        let left = p.total.saturating_sub(p.done) as f64 + per_arm * p.unknown_arms as f64;
        if left > 0.0 {
            seconds += left * p.mean_seconds?;
        }
    }
    Some(seconds / workers.max(1) as f64)
}

/// The number of examples in a saved arm unit's final training set.
fn training_len(bytes: &[u8]) -> Option<usize> {
    let v: serde_json::Value = serde_json::from_slice(bytes).ok()?;
    v.get("training")?.as_array().map(Vec::len)
}

/// Mean seconds per computed unit of each phase, from every worker's log.
fn mean_seconds(log: &Path) -> BTreeMap<&'static str, f64> {
    let mut sums: BTreeMap<&'static str, (f64, usize)> = BTreeMap::new();
    let Ok(entries) = std::fs::read_dir(log) else { return BTreeMap::new() };
    for e in entries.flatten() {
        let text = std::fs::read_to_string(e.path()).unwrap_or_default();
        for line in text.lines() {
            let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else { continue }; // a line being written
            let (Some(unit), Some(s)) =
                (v.get("unit").and_then(|u| u.as_str()), v.get("seconds").and_then(|s| s.as_f64()))
            else {
                continue;
            };
            let phase = if unit.contains("/subsets/") { "subsets" } else { "arms" };
            let entry = sums.entry(phase).or_default();
            entry.0 += s;
            entry.1 += 1;
        }
    }
    sums.into_iter().map(|(k, (s, n))| (k, s / n as f64)).collect()
}

/// `90 s`, `12 min 5 s`, `3 h 4 min`.
fn duration_text(seconds: f64) -> String {
    let s = seconds.round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, (s % 3600) / 60),
    }
}

impl fmt::Display for ShardStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{:<8} {:>6} {:>8} {:>6} {:>6}  mean unit", "phase", "done", "claimed", "free", "total")?;
        for p in &self.phases {
            let unknown = if p.unknown_arms > 0 {
                format!(" (+ the draws of {} unfinished arm(s))", p.unknown_arms)
            } else {
                String::new()
            };
            let mean = p.mean_seconds.map_or_else(|| "-".to_string(), |m| format!("{m:.1} s"));
            writeln!(
                f,
                "{:<8} {:>6} {:>8} {:>6} {:>6}  {mean}{unknown}",
                p.name,
                p.done,
                p.claimed,
                p.free(),
                p.total
            )?;
        }
        writeln!(f, "live workers: {}{}", self.workers.len(), if self.workers.is_empty() { "" } else { ":" })?;
        for w in &self.workers {
            writeln!(f, "  {w}")?;
        }
        let eta = match self.eta_seconds {
            Some(s) if s <= 0.0 => "every unit is finished (the merge is next)".to_string(),
            Some(s) => format!(
                "about {} left (mean unit times over {} worker(s))",
                duration_text(s),
                self.workers.len().max(1)
            ),
            None => "unknown until a unit of every phase has finished".to_string(),
        };
        write!(f, "started {} ago; {eta}", duration_text(self.elapsed_seconds))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_spreads_the_units_left_over_the_workers() {
        let arms = PhaseStatus {
            name: "arms".into(),
            done: 1,
            claimed: 1,
            total: 2,
            unknown_arms: 0,
            known_arms: 0,
            mean_seconds: Some(10.0),
        };
        let subsets = PhaseStatus {
            name: "subsets".into(),
            done: 0,
            claimed: 0,
            total: 4,
            unknown_arms: 1,
            known_arms: 1,
            mean_seconds: Some(2.0),
        };
        // 1 arm (10 s) + 4 draws and 4 more for the unknown arm (2 s each), over 2 workers
        assert_eq!(eta(&[arms.clone(), subsets.clone()], 2), Some((10.0 + 8.0 * 2.0) / 2.0));
        assert_eq!(eta(&[arms, PhaseStatus { mean_seconds: None, ..subsets }], 2), None);
        assert_eq!(duration_text(3725.0), "1 h 2 min");
    }
}
