//! Slurm: the `[slurm]` table and the job scripts `alfd slurm` submits.
//!
//! A sharded run on a Slurm cluster is two jobs: a job array with one task
//! per worker (`alfd worker DIR` each; see [`crate::experiment::shard`])
//! and a merge job that starts when the array has ended, however it ended
//! (`--dependency=afterany`), and writes the final files if no worker has
//! (`alfd merge DIR`). A task that reaches its time limit or is preempted
//! gets SIGTERM: it releases its claims and exits; submitting again with
//! `--resume` continues the run from the finished units.

use crate::error::{ConfigError, Error, PluginError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The `[slurm]` table: resources of the workers' job array. Every key can
/// also be given as a flag of `alfd slurm`, which wins over the table. Not
/// part of what the output is a function of (like `threads`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SlurmConfig {
    /// Array tasks, one worker each.
    pub workers: usize,
    /// CPUs of each task (`--cpus-per-task`); the worker uses as many threads.
    pub cpus_per_task: usize,
    /// Time limit of each task (`--time`, Slurm's syntax: `MM`, `MM:SS`,
    /// `HH:MM:SS`, `D-HH`, `D-HH:MM`, `D-HH:MM:SS`).
    pub time: String,
    /// Time limit of the merge job (same syntax).
    pub merge_time: String,
    /// Partition(s) (`--partition`; "" = the cluster's default).
    pub partition: String,
    /// Memory of each task (`--mem`, e.g. `4G`; "" = the cluster's default).
    pub mem: String,
    /// Further `#SBATCH` options of both jobs, e.g. `["--account=lab", "--qos=normal"]`.
    pub extra: Vec<String>,
    /// Lease of a worker's claims in seconds: a worker lost without SIGTERM
    /// (a node failure) has its unit taken over this long after it stopped.
    pub lease_seconds: u64,
}

impl Default for SlurmConfig {
    fn default() -> Self {
        Self {
            workers: 2,
            cpus_per_task: 1,
            time: "01:00:00".into(),
            merge_time: "00:30:00".into(),
            partition: String::new(),
            mem: String::new(),
            extra: Vec::new(),
            lease_seconds: 60,
        }
    }
}

/// The keys of [`SlurmConfig`] with their meaning, for the generated guide.
pub const DOCS: &[(&str, &str)] = &[
    ("workers", "array tasks, one worker each (`--array=0-(workers-1)`); at most 10000"),
    ("cpus_per_task", "CPUs of each task (`--cpus-per-task`); the worker runs as many threads; at most 4096"),
    ("time", "time limit of each task (`--time`): `MM`, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM` or `D-HH:MM:SS`"),
    ("merge_time", "time limit of the merge job (same syntax)"),
    ("partition", "partition(s) of both jobs (`--partition`); \"\" = the cluster's default"),
    ("mem", "memory of each task (`--mem`): a number with an optional K, M, G or T; \"\" = the cluster's default"),
    ("extra", "further `#SBATCH` options of both jobs, e.g. `[\"--account=lab\"]`"),
    (
        "lease_seconds",
        "lease of a worker's claims: a worker lost without SIGTERM has its unit taken over this long after it stopped; 2 to 86400",
    ),
];

/// Allowed values of `--time`-like keys.
const TIME_ALLOWED: &str = "a Slurm time: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS (digits), or UNLIMITED";

fn invalid(key: &str, value: String, allowed: &str) -> ConfigError {
    ConfigError::InvalidValue { key: key.into(), value, allowed: allowed.into() }
}

fn digits(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}

/// Checks a Slurm time limit (`key` names it in the error).
pub fn check_time(key: &str, value: &str) -> Result<(), ConfigError> {
    let (days, rest) = match value.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, value),
    };
    let parts: Vec<&str> = rest.split(':').collect();
    let ok = value == "UNLIMITED"
        || (days.is_none_or(digits) && parts.iter().all(|p| digits(p)) && (1..=3).contains(&parts.len()));
    if ok { Ok(()) } else { Err(invalid(key, format!("\"{value}\""), TIME_ALLOWED)) }
}

/// Checks a `--mem` value.
pub fn check_mem(key: &str, value: &str) -> Result<(), ConfigError> {
    let number = value.strip_suffix(['K', 'M', 'G', 'T', 'k', 'm', 'g', 't']).unwrap_or(value);
    if value.is_empty() || digits(number) {
        return Ok(());
    }
    Err(invalid(key, format!("\"{value}\""), "\"\" or a number with an optional K, M, G or T (e.g. 4G)"))
}

/// Checks a `--partition` value.
pub fn check_partition(key: &str, value: &str) -> Result<(), ConfigError> {
    if value.bytes().all(|b| b.is_ascii_alphanumeric() || b"_-.,".contains(&b)) {
        return Ok(());
    }
    Err(invalid(
        key,
        format!("\"{value}\""),
        "\"\" or partition names of letters, digits, '_', '-', '.' separated by ','",
    ))
}

/// Checks one extra `#SBATCH` option.
pub fn check_extra(key: &str, value: &str) -> Result<(), ConfigError> {
    let set_by_alfd = ["--array", "--dependency", "--output", "--error", "--chdir", "--job-name"];
    let name = value.split(['=', ' ']).next().unwrap_or_default();
    if value.starts_with("--") && name.len() > 2 && !value.contains(['\n', '\r']) && !set_by_alfd.contains(&name) {
        return Ok(());
    }
    Err(invalid(
        key,
        format!("\"{}\"", value.escape_debug()),
        "one sbatch option on one line starting with `--`, e.g. \"--account=lab\" (not --array, --dependency, \
         --output, --error, --chdir or --job-name, which alfd sets)",
    ))
}

/// Checks a count between `low` and `high`.
pub fn check_count(key: &str, value: u64, low: u64, high: u64) -> Result<(), ConfigError> {
    if (low..=high).contains(&value) {
        return Ok(());
    }
    Err(invalid(key, value.to_string(), &format!("from {low} to {high}")))
}

impl SlurmConfig {
    /// Checks every value; `prefix` names the keys (`"slurm."` for the table).
    pub fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}{k}");
        check_count(&key("workers"), self.workers as u64, 1, 10_000)?;
        check_count(&key("cpus_per_task"), self.cpus_per_task as u64, 1, 4096)?;
        check_time(&key("time"), &self.time)?;
        check_time(&key("merge_time"), &self.merge_time)?;
        check_partition(&key("partition"), &self.partition)?;
        check_mem(&key("mem"), &self.mem)?;
        for (i, e) in self.extra.iter().enumerate() {
            check_extra(&format!("{}[{i}]", key("extra")), e)?;
        }
        check_count(&key("lease_seconds"), self.lease_seconds, 2, 86_400)
    }
}

/// What the job scripts run, and where.
#[derive(Debug, Clone)]
pub struct JobPlan<'a> {
    /// The resources.
    pub slurm: &'a SlurmConfig,
    /// Job name (the experiment's).
    pub name: &'a str,
    /// The alfd binary (absolute).
    pub exe: &'a Path,
    /// The run folder (absolute).
    pub target: &'a Path,
    /// The working directory of the jobs (absolute: relative paths in the config are read from it).
    pub workdir: &'a Path,
    /// Where the scripts and the jobs' output go (absolute).
    pub logs: &'a Path,
}

/// `text` quoted for a POSIX shell.
fn quote(text: &str) -> String {
    format!("'{}'", text.replace('\'', r"'\''"))
}

fn header(plan: &JobPlan<'_>, what: &str, time: &str, out: &str) -> String {
    let s = plan.slurm;
    let mut h = format!(
        "#!/bin/bash\n# {what} of the sharded alfd run {} (written by `alfd slurm`)\n#SBATCH --job-name={}\n\
         #SBATCH --time={time}\n#SBATCH --chdir={}\n#SBATCH --output={}\n",
        plan.target.display(),
        plan.name,
        plan.workdir.display(),
        plan.logs.join(out).display()
    );
    if !s.partition.is_empty() {
        h.push_str(&format!("#SBATCH --partition={}\n", s.partition));
    }
    for e in &s.extra {
        h.push_str(&format!("#SBATCH {e}\n"));
    }
    h
}

/// The job array's script: one worker per task, its threads from Slurm's CPUs.
pub fn array_script(plan: &JobPlan<'_>) -> String {
    let s = plan.slurm;
    let mut text = header(plan, "Workers", &s.time, "worker-%A_%a.out");
    text.push_str(&format!("#SBATCH --array=0-{}\n#SBATCH --cpus-per-task={}\n", s.workers - 1, s.cpus_per_task));
    if !s.mem.is_empty() {
        text.push_str(&format!("#SBATCH --mem={}\n", s.mem));
    }
    text.push_str(&format!(
        "# exec: the worker itself receives Slurm's SIGTERM (time limit, preemption) and releases its claims\n\
         exec {} worker {} --threads \"${{SLURM_CPUS_PER_TASK:-1}}\" --lease {}\n",
        quote(&plan.exe.to_string_lossy()),
        quote(&plan.target.to_string_lossy()),
        s.lease_seconds
    ));
    text
}

/// The merge job's script (submitted with `--dependency=afterany:ARRAY`).
pub fn merge_script(plan: &JobPlan<'_>) -> String {
    let mut text = header(plan, "Merge", &plan.slurm.merge_time, "merge-%j.out");
    text.push_str("#SBATCH --cpus-per-task=1\n");
    text.push_str(&format!(
        "exec {} merge {}\n",
        quote(&plan.exe.to_string_lossy()),
        quote(&plan.target.to_string_lossy())
    ));
    text
}

/// The job ids of a submitted run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Submitted {
    /// The workers' array job.
    pub array: String,
    /// The merge job.
    pub merge: String,
}

/// Runs `sbatch --parsable ARGS…` and returns the job id it prints.
fn sbatch_parsable(sbatch: &Path, args: &[String]) -> Result<String, Error> {
    let out = std::process::Command::new(sbatch).arg("--parsable").args(args).output().map_err(|e| {
        let message = if e.kind() == std::io::ErrorKind::NotFound {
            format!(
                "{} was not found (is Slurm installed here, and is this a login node?); `alfd slurm ... --dry-run` \
                 prints the job scripts, and `alfd run CONFIG --workers N` runs the same workers on this machine",
                sbatch.display()
            )
        } else {
            format!("cannot run {}: {e}", sbatch.display())
        };
        Error::Plugin(PluginError::failed("slurm", message))
    })?;
    if !out.status.success() {
        return Err(Error::Plugin(PluginError::failed(
            "slurm",
            format!(
                "{} --parsable {} failed ({}): {}",
                sbatch.display(),
                args.join(" "),
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        )));
    }
    // `--parsable` prints `ID` or `ID;CLUSTER`
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or_default().to_string();
    if !digits(&id) {
        return Err(Error::Plugin(PluginError::failed(
            "slurm",
            format!("{} printed no job id: {:?}", sbatch.display(), text.trim()),
        )));
    }
    Ok(id)
}

/// Submits `array` then `merge` (dependent on it) with `sbatch` (`sbatch`:
/// the program, normally `"sbatch"` found on `PATH`).
pub fn submit(sbatch: &Path, array: &Path, merge: &Path) -> Result<Submitted, Error> {
    let array_id = sbatch_parsable(sbatch, &[array.to_string_lossy().into_owned()])?;
    let merge_id =
        sbatch_parsable(sbatch, &[format!("--dependency=afterany:{array_id}"), merge.to_string_lossy().into_owned()])?;
    Ok(Submitted { array: array_id, merge: merge_id })
}

/// Submits `script` to start once every job of `after` has ended
/// successfully (`--dependency=afterok:…`; at once when `after` is empty).
pub fn submit_after(sbatch: &Path, script: &Path, after: &[String]) -> Result<String, Error> {
    let mut args = Vec::new();
    if !after.is_empty() {
        args.push(format!("--dependency=afterok:{}", after.join(":")));
    }
    args.push(script.to_string_lossy().into_owned());
    sbatch_parsable(sbatch, &args)
}

/// The suite job's script: once every member's merge job has ended well,
/// `alfd run CONFIG --out SUITE --resume` (with the submission's `--set`
/// overrides) finds the members finished and writes the suite's
/// `suite.json` and `summary.md` (`plan.target`: the suite's folder).
pub fn suite_script(plan: &JobPlan<'_>, config: &Path, set: &[String]) -> String {
    let mut text = header(plan, "Suite summary", &plan.slurm.merge_time, "suite-%j.out");
    text.push_str(
        "#SBATCH --cpus-per-task=1
",
    );
    let sets: String = set.iter().map(|s| format!(" --set {}", quote(s))).collect();
    text.push_str(&format!(
        "exec {} run {}{sets} --out {} --resume --quiet\n",
        quote(&plan.exe.to_string_lossy()),
        quote(&config.to_string_lossy()),
        quote(&plan.target.to_string_lossy())
    ));
    text
}

/// The folder of the job scripts and logs of the run folder `target`:
/// `NAME.slurm` beside it.
pub fn jobs_folder(target: &Path) -> PathBuf {
    let name = target.file_name().map_or_else(|| "run".into(), |n| n.to_string_lossy().into_owned());
    target.with_file_name(format!("{name}.slurm"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key_of(e: ConfigError) -> String {
        match e {
            ConfigError::InvalidValue { key, .. } => key,
            other => panic!("expected an invalid value, got {other:?}"),
        }
    }

    #[test]
    fn the_defaults_are_valid() {
        SlurmConfig::default().validate("slurm.").unwrap();
    }

    #[test]
    fn rejects_bad_values_naming_the_key() {
        let bad = |f: fn(&mut SlurmConfig)| {
            let mut c = SlurmConfig::default();
            f(&mut c);
            key_of(c.validate("slurm.").unwrap_err())
        };
        assert_eq!(bad(|c| c.workers = 0), "slurm.workers");
        assert_eq!(bad(|c| c.cpus_per_task = 0), "slurm.cpus_per_task");
        assert_eq!(bad(|c| c.time = "1h".into()), "slurm.time");
        assert_eq!(bad(|c| c.merge_time = "1:2:3:4".into()), "slurm.merge_time");
        assert_eq!(bad(|c| c.partition = "gpu;rm".into()), "slurm.partition");
        assert_eq!(bad(|c| c.mem = "4GB".into()), "slurm.mem");
        assert_eq!(bad(|c| c.extra = vec!["--account=a".into(), "account=b".into()]), "slurm.extra[1]");
        assert_eq!(bad(|c| c.extra = vec!["--array=0-3".into()]), "slurm.extra[0]");
        assert_eq!(bad(|c| c.extra = vec!["--qos=a\n#SBATCH --x".into()]), "slurm.extra[0]");
        assert_eq!(bad(|c| c.lease_seconds = 1), "slurm.lease_seconds");
    }

    #[test]
    fn accepts_every_slurm_time_form() {
        for t in ["30", "30:00", "01:00:00", "2-0", "2-12:30", "2-12:30:00", "UNLIMITED"] {
            check_time("t", t).unwrap();
        }
        for t in ["", ":", "1:", "a", "1-", "-1", "1-2-3", "1:2:3:4"] {
            assert!(check_time("t", t).is_err(), "{t}");
        }
    }

    #[test]
    fn scripts_hold_the_resources_and_the_commands() {
        let slurm = SlurmConfig {
            workers: 3,
            partition: "short".into(),
            mem: "2G".into(),
            extra: vec!["--account=lab".into()],
            ..SlurmConfig::default()
        };
        let plan = JobPlan {
            slurm: &slurm,
            name: "fig6",
            exe: Path::new("/opt/alfd"),
            target: Path::new("/scratch/it's/fig6"),
            workdir: Path::new("/home/me"),
            logs: Path::new("/scratch/fig6.slurm"),
        };
        let array = array_script(&plan);
        for line in [
            "#SBATCH --array=0-2",
            "#SBATCH --cpus-per-task=1",
            "#SBATCH --time=01:00:00",
            "#SBATCH --partition=short",
            "#SBATCH --mem=2G",
            "#SBATCH --account=lab",
            "#SBATCH --output=/scratch/fig6.slurm/worker-%A_%a.out",
            r"exec '/opt/alfd' worker '/scratch/it'\''s/fig6' --threads",
        ] {
            assert!(array.contains(line), "{line} missing from\n{array}");
        }
        let merge = merge_script(&plan);
        assert!(
            merge.contains("#SBATCH --time=00:30:00") && merge.contains("merge '/scratch/it'\\''s/fig6'"),
            "{merge}"
        );
        assert!(!merge.contains("--array") && !merge.contains("--mem"), "{merge}");
    }

    #[test]
    fn a_missing_sbatch_is_named() {
        let d = tempfile::tempdir().unwrap();
        let e = submit(&d.path().join("no-sbatch"), Path::new("a.sh"), Path::new("m.sh")).unwrap_err();
        assert!(e.to_string().contains("was not found") && e.to_string().contains("--dry-run"), "{e}");
    }
}
