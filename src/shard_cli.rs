//! The sharded-run commands: `alfd run --workers N` (workers on this
//! machine), `alfd worker`, `alfd merge` and `alfd slurm` (see
//! `alfd_framework::experiment::shard`).

use crate::cli::{Failure, message, print_out};
use alfd_framework::config::ExperimentConfig;
use alfd_framework::error::{ConfigError, Error, PluginError};
use alfd_framework::experiment::shard::{self, WorkEnd, WorkOutcome, WorkerOptions};
use alfd_framework::experiment::{RunOptions, RunOutcome};
use alfd_framework::output::write_atomic;
use alfd_framework::registry::Registry;
use alfd_framework::slurm::{self, JobPlan, SlurmConfig};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

fn usage(message: String) -> Failure {
    Failure::from(ConfigError::Usage(message))
}

fn lease_of(seconds: Option<f64>) -> Duration {
    seconds.map_or(shard::DEFAULT_LEASE, Duration::from_secs_f64)
}

/// Loads a single experiment's config (a suite is refused: its members run one by one).
fn load(config: &Path, set: &[String]) -> Result<ExperimentConfig, Failure> {
    if alfd_framework::suite::Suite::load(config, set)?.is_some() {
        return Err(usage(format!(
            "{} is a suite; sharded runs take one experiment: shard each member's config",
            config.display()
        )));
    }
    Ok(ExperimentConfig::load(config, set)?)
}

/// `alfd run CONFIG --workers N`: prepares the shared folder, starts `n`
/// workers of this program on it and waits for them; the first to finish
/// merges. A suite (`[[suite]]` or `[sweep]`) runs its members one after
/// another, each sharded over the `n` workers, inside the suite's folder.
pub(crate) fn run_local(
    registry: &Registry,
    config: &Path,
    out: Option<PathBuf>,
    set: &[String],
    (force, resume, quiet): (bool, bool, bool),
    n: usize,
    lease: Option<f64>,
) -> Result<(), Failure> {
    let started = std::time::Instant::now();
    if let Some(suite) = alfd_framework::suite::Suite::load(config, set)? {
        if n == 0 {
            return Err(usage(format!(
                "{} is a suite: --workers 0 (prepare only) takes one experiment; give --workers N of at least 1",
                config.display()
            )));
        }
        let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&suite.name));
        let options = RunOptions { out: out.clone(), force, resume, progress: false };
        let run_member = |m: &ExperimentConfig, o: &RunOptions| -> Result<RunOutcome, Error> {
            shard::prepare_sharded(m, registry, o)?;
            let how = Sharded { config, resume_out: &out, n, lease, quiet };
            run_workers(m, &o.out, &how).map_err(|f| match f {
                Failure::Error(e, _) => e,
                Failure::ClosedPipe => {
                    Error::Plugin(PluginError::failed("workers", "standard output closed".to_string()))
                }
            })?;
            alfd_framework::suite::finished_member(&o.out)
        };
        let outcome = suite.run_with(registry, &options, &run_member);
        let outcome = outcome.map_err(|e| {
            let note = alfd_framework::output::kept_work(&out).map(|(partial, _)| {
                format!(
                    "note: the finished members and units of this suite are kept in {}; run the same command with \
                     --resume to continue from them",
                    partial.display()
                )
            });
            Failure::Error(e, note)
        })?;
        if !quiet {
            print_out(&format!("{}\n", outcome.summary))?;
            message(&format!(
                "wrote {} in {:.1} s with {n} workers per member",
                outcome.dir.display(),
                started.elapsed().as_secs_f64()
            ));
        }
        return Ok(());
    }
    let cfg = load(config, set)?;
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&cfg.name));
    let staging =
        shard::prepare_sharded(&cfg, registry, &RunOptions { out: out.clone(), force, resume, progress: false })?;
    if n == 0 {
        message(&format!(
            "prepared the sharded run {} in {}; start workers with `alfd worker {0}`",
            out.display(),
            staging.display()
        ));
        return Ok(());
    }
    run_workers(&cfg, &out, &Sharded { config, resume_out: &out, n, lease, quiet })?;
    if !quiet {
        let summary =
            std::fs::read_to_string(out.join("summary.md")).map_err(|e| Error::io(out.join("summary.md"), e))?;
        print_out(&format!("{summary}\n"))?;
        message(&format!("wrote {} in {:.1} s with {n} workers", out.display(), started.elapsed().as_secs_f64()));
    }
    Ok(())
}

/// How the workers of a local sharded run are started.
struct Sharded<'a> {
    /// The config file (for the resume hint).
    config: &'a Path,
    /// The folder the resume hint names (a suite's, for a member).
    resume_out: &'a Path,
    n: usize,
    lease: Option<f64>,
    quiet: bool,
}

/// Starts `how.n` workers on the prepared run folder `out` of `cfg` and
/// waits until they have merged it.
fn run_workers(cfg: &ExperimentConfig, out: &Path, how: &Sharded<'_>) -> Result<(), Failure> {
    let n = how.n;
    let staging = alfd_framework::output::partial_folder(out);
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let total = if cfg.threads == 0 { cores } else { cfg.threads };
    let threads = (total / n).max(1);
    let exe = std::env::current_exe().map_err(|e| Error::io("the alfd program", e))?;
    let mut children = Vec::new();
    for _ in 0..n {
        let mut cmd = std::process::Command::new(&exe);
        cmd.arg("worker").arg(out).args(["--threads", &threads.to_string()]);
        if let Some(l) = how.lease {
            cmd.args(["--lease", &l.to_string()]);
        }
        if how.quiet {
            cmd.arg("--quiet");
        }
        children.push(cmd.spawn().map_err(|e| Error::io(&exe, e))?);
    }
    let mut failed = Vec::new();
    for (i, mut c) in children.into_iter().enumerate() {
        let status = c.wait().map_err(|e| Error::io(&exe, e))?;
        if !status.success() {
            failed.push(format!("worker {i}: {status}"));
        }
    }
    let merged = !staging.exists() && alfd_framework::output::is_run_folder(out);
    if !merged {
        return Err(Failure::from(Error::Plugin(PluginError::failed(
            "workers",
            format!(
                "the workers ended before the run was merged ({}); its finished units are kept: continue with \
                 `alfd run {} --out {} --workers {n} --resume` (see `alfd status {}`)",
                if failed.is_empty() { "no failure reported".into() } else { failed.join(", ") },
                how.config.display(),
                how.resume_out.display(),
                out.display()
            ),
        ))));
    }
    Ok(())
}

/// SIGTERM and SIGINT set the returned flag: the worker then abandons its units and exits.
fn stop_flag() -> Result<Arc<AtomicBool>, Failure> {
    let flag = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(signal, Arc::clone(&flag)).map_err(|e| Error::io("signal handler", e))?;
    }
    Ok(flag)
}

/// The worker's last lines on stderr: what it did (the overhead measurements).
fn report(outcome: &WorkOutcome, dir: &Path) {
    let s = &outcome.stats;
    for (unit, from) in &s.taken_over {
        message(&format!("alfd worker {}: took over unit {unit} from {from} (its claim had lapsed)", s.owner));
    }
    let end = match &outcome.end {
        WorkEnd::Merged(o) => format!("merged {}", o.dir.display()),
        WorkEnd::LeftToOthers => "finished; another worker merges".into(),
        WorkEnd::AlreadyMerged => {
            message(&format!("{} is already merged; nothing to do", dir.display()));
            return;
        }
    };
    message(&format!(
        "alfd worker {}: {end}: computed {} units in {:.2} s, waited {:.2} s for others, claims {:.3} s, \
         merge {:.2} s, total {:.2} s",
        s.owner, s.computed, s.compute_seconds, s.wait_seconds, s.claim_seconds, s.merge_seconds, s.total_seconds
    ));
}

/// `alfd worker DIR`.
pub(crate) fn worker(
    registry: &Registry,
    dir: PathBuf,
    threads: Option<usize>,
    lease: Option<f64>,
    quiet: bool,
) -> Result<(), Failure> {
    let options =
        WorkerOptions { threads, lease: lease_of(lease), terminate: Some(stop_flag()?), ..WorkerOptions::new(&dir) };
    let outcome = shard::work(registry, &options)?;
    if !quiet {
        report(&outcome, &dir);
    }
    Ok(())
}

/// `alfd merge DIR`.
pub(crate) fn merge(registry: &Registry, dir: PathBuf, quiet: bool) -> Result<(), Failure> {
    let options = WorkerOptions { compute: false, terminate: Some(stop_flag()?), ..WorkerOptions::new(&dir) };
    let outcome = shard::work(registry, &options)?;
    if !quiet {
        if let WorkEnd::Merged(o) = &outcome.end {
            print_out(&format!("{}\n", o.summary))?;
        }
        report(&outcome, &dir);
    }
    Ok(())
}

/// `alfd slurm`'s resource flags (each wins over its `[slurm]` key).
#[derive(Clone)]
pub(crate) struct SlurmFlags {
    pub workers: Option<usize>,
    pub cpus_per_task: Option<usize>,
    pub time: Option<String>,
    pub merge_time: Option<String>,
    pub partition: Option<String>,
    pub mem: Option<String>,
    pub sbatch: Vec<String>,
    pub lease: Option<u64>,
}

impl SlurmFlags {
    /// `table` with the flags applied, each flag checked under its own name.
    fn apply(self, mut s: SlurmConfig) -> Result<SlurmConfig, ConfigError> {
        if let Some(n) = self.workers {
            slurm::check_count("--workers", n as u64, 1, 10_000)?;
            s.workers = n;
        }
        if let Some(n) = self.cpus_per_task {
            slurm::check_count("--cpus-per-task", n as u64, 1, 4096)?;
            s.cpus_per_task = n;
        }
        if let Some(t) = self.time {
            slurm::check_time("--time", &t)?;
            s.time = t;
        }
        if let Some(t) = self.merge_time {
            slurm::check_time("--merge-time", &t)?;
            s.merge_time = t;
        }
        if let Some(p) = self.partition {
            slurm::check_partition("--partition", &p)?;
            s.partition = p;
        }
        if let Some(m) = self.mem {
            slurm::check_mem("--mem", &m)?;
            s.mem = m;
        }
        for e in self.sbatch {
            slurm::check_extra("--sbatch", &e)?;
            s.extra.push(e);
        }
        if let Some(l) = self.lease {
            slurm::check_count("--lease", l, 2, 86_400)?;
            s.lease_seconds = l;
        }
        s.validate("slurm.")?;
        Ok(s)
    }
}

/// `sbatch` on `PATH`, or the error that says it is not there.
fn sbatch() -> Result<PathBuf, Failure> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path).map(|d| d.join("sbatch")).find(|p| p.is_file()).ok_or_else(|| {
        Failure::from(Error::Plugin(PluginError::failed(
            "slurm",
            "sbatch was not found on PATH (is Slurm installed here, and is this a login node?); `alfd slurm ... \
             --dry-run` prints the job scripts, and `alfd run CONFIG --workers N` runs the same workers on this \
             machine",
        )))
    })
}

/// `alfd slurm CONFIG`.
pub(crate) fn slurm(
    registry: &Registry,
    config: &Path,
    out: Option<PathBuf>,
    set: &[String],
    flags: SlurmFlags,
    (force, resume, dry_run): (bool, bool, bool),
) -> Result<(), Failure> {
    if let Some(suite) = alfd_framework::suite::Suite::load(config, set)? {
        return slurm_suite(registry, config, &suite, out, set, &flags, (force, resume, dry_run));
    }
    let cfg = load(config, set)?;
    let settings = flags.apply(cfg.slurm.clone().unwrap_or_default())?;
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&cfg.name));
    let absolute = |p: &Path| std::path::absolute(p).map_err(|e| Error::io(p, e));
    let target = absolute(&out)?;
    let workdir = absolute(Path::new("."))?;
    let exe = std::env::current_exe().map_err(|e| Error::io("the alfd program", e))?;
    let logs = slurm::jobs_folder(&target);
    let plan =
        JobPlan { slurm: &settings, name: &cfg.name, exe: &exe, target: &target, workdir: &workdir, logs: &logs };
    let (array, merge) = (slurm::array_script(&plan), slurm::merge_script(&plan));
    if dry_run {
        // every check a submission makes, without writing anything
        alfd_framework::experiment::validate(&cfg, registry)?;
        return print_out(&format!(
            "# ---- {}/worker.sbatch: submitted with `sbatch --parsable`\n{array}\n\
             # ---- {0}/merge.sbatch: submitted with `sbatch --parsable --dependency=afterany:ARRAY_JOB_ID`\n{merge}",
            logs.display()
        ));
    }
    // before anything is written: the clear error when there is no Slurm here
    let sbatch = sbatch()?;
    shard::prepare_sharded(&cfg, registry, &RunOptions { out: target.clone(), force, resume, progress: false })?;
    std::fs::create_dir_all(&logs).map_err(|e| Error::io(&logs, e))?;
    let (array_path, merge_path) = (logs.join("worker.sbatch"), logs.join("merge.sbatch"));
    write_atomic(&array_path, array.as_bytes())?;
    write_atomic(&merge_path, merge.as_bytes())?;
    let ids = slurm::submit(&sbatch, &array_path, &merge_path)?;
    print_out(&format!("{}\n{}\n", ids.array, ids.merge))?;
    message(&format!(
        "submitted job array {} ({} workers) and merge job {} (after the array); scripts and logs in {}; \
         follow it with `alfd status {}`",
        ids.array,
        settings.workers,
        ids.merge,
        logs.display(),
        out.display()
    ));
    Ok(())
}

/// `alfd slurm SUITE`: every unfinished member as its own job array and
/// merge job (all submitted at once: members are independent), inside the
/// suite's partial folder, then a suite job that starts when every merge
/// has ended well and writes the suite's files (`alfd run SUITE --resume`,
/// which finds the members finished). Each member's resources are its own
/// `[slurm]` table (the suite's, unless the member sets one) with the flags
/// applied. Scripts and logs: `SUITE.slurm/<member>/` and `SUITE.slurm/`.
fn slurm_suite(
    registry: &Registry,
    config: &Path,
    suite: &alfd_framework::suite::Suite,
    out: Option<PathBuf>,
    set: &[String],
    flags: &SlurmFlags,
    (force, resume, dry_run): (bool, bool, bool),
) -> Result<(), Failure> {
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&suite.name));
    let absolute = |p: &Path| std::path::absolute(p).map_err(|e| Error::io(p, e));
    let (target, workdir, config) = (absolute(&out)?, absolute(Path::new("."))?, absolute(config)?);
    let exe = std::env::current_exe().map_err(|e| Error::io("the alfd program", e))?;
    let logs = slurm::jobs_folder(&target);
    let settings: Vec<_> = suite
        .members
        .iter()
        .map(|m| flags.clone().apply(m.slurm.clone().unwrap_or_default()))
        .collect::<Result<_, _>>()?;
    let staging = alfd_framework::output::partial_folder(&target);
    let plan_of = |i: usize, member_logs: &'_ Path, member_target: &'_ Path| -> (String, String) {
        let plan = JobPlan {
            slurm: &settings[i],
            name: &suite.members[i].name,
            exe: &exe,
            target: member_target,
            workdir: &workdir,
            logs: member_logs,
        };
        (slurm::array_script(&plan), slurm::merge_script(&plan))
    };
    let first = settings.first().cloned().unwrap_or_default();
    let suite_plan =
        JobPlan { slurm: &first, name: &suite.name, exe: &exe, target: &target, workdir: &workdir, logs: &logs };
    let last = slurm::suite_script(&suite_plan, &config, set);
    if dry_run {
        suite.validate(registry).map_err(Error::Config)?;
        let mut text = String::new();
        for (i, m) in suite.members.iter().enumerate() {
            let member_logs = logs.join(&m.name);
            let (array, merge) = plan_of(i, &member_logs, &staging.join(&m.name));
            text.push_str(&format!(
                "# ---- {}/worker.sbatch: submitted with `sbatch --parsable`\n{array}\n\
                 # ---- {0}/merge.sbatch: submitted with `sbatch --parsable --dependency=afterany:ARRAY_JOB_ID`\n{merge}\n",
                member_logs.display()
            ));
        }
        text.push_str(&format!(
            "# ---- {}/suite.sbatch: submitted with `sbatch --parsable --dependency=afterok:MERGE_JOB_IDS`\n{last}",
            logs.display()
        ));
        return print_out(&text);
    }
    let sbatch = sbatch()?;
    let options = RunOptions { out: target.clone(), force, resume, progress: false };
    let (_, members) = suite.prepare_sharded(registry, &options)?;
    let mut merges = Vec::new();
    let mut lines = String::new();
    for (i, (m, (member_target, finished))) in suite.members.iter().zip(&members).enumerate() {
        if *finished {
            message(&format!("member {} is finished; not submitted again", m.name));
            continue;
        }
        let member_logs = logs.join(&m.name);
        std::fs::create_dir_all(&member_logs).map_err(|e| Error::io(&member_logs, e))?;
        let (array, merge) = plan_of(i, &member_logs, member_target);
        let (array_path, merge_path) = (member_logs.join("worker.sbatch"), member_logs.join("merge.sbatch"));
        write_atomic(&array_path, array.as_bytes())?;
        write_atomic(&merge_path, merge.as_bytes())?;
        let ids = slurm::submit(&sbatch, &array_path, &merge_path)?;
        lines.push_str(&format!("{} {} {}\n", m.name, ids.array, ids.merge));
        merges.push(ids.merge);
    }
    let suite_path = logs.join("suite.sbatch");
    std::fs::create_dir_all(&logs).map_err(|e| Error::io(&logs, e))?;
    write_atomic(&suite_path, last.as_bytes())?;
    let suite_id = slurm::submit_after(&sbatch, &suite_path, &merges)?;
    lines.push_str(&format!("{} {suite_id}\n", suite.name));
    print_out(&lines)?;
    message(&format!(
        "submitted {} member(s) (a job array and a merge job each) and the suite job {suite_id} after them; \
         scripts and logs in {}; follow a member with `alfd status {}`",
        merges.len(),
        logs.display(),
        staging.join("MEMBER").display()
    ));
    Ok(())
}
