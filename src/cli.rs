//! The command line, parameterised by the registry it runs with.
//!
//! Exit codes: 0 success, 2 usage or config error, 1 runtime failure.
//!
//! Output goes through `write_stdout`: a reader that stops early (`alfd
//! plugins | head -1`) ends the command quietly with exit code 0 (what it
//! read is all it wanted; every file was written before the printing), and
//! a standard output that cannot be written (`> /dev/full`) is an error with
//! exit code 1. Messages on standard error are best effort and never fail.

use alfd_framework::config::{CompareMetrics, ExperimentConfig};
use alfd_framework::error::{ConfigError, Error};
use alfd_framework::experiment::{self, InterimOptions, RunOptions};
use alfd_framework::registry::{EntryDoc, Registry};
use alfd_framework::report;
use alfd_framework::suite::{self, Suite};
use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// alfd — active learning from demonstration.
#[derive(Debug, Parser)]
#[command(name = "alfd", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run an experiment (or a suite of them) and write its run folder.
    Run {
        /// The experiment config (TOML); one with `[[suite]]` tables runs each member.
        config: PathBuf,
        /// Run folder (default: `runs/<experiment name>`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override the master seed (a whole number from 0 to 2^64 - 1).
        #[arg(long, allow_negative_numbers = true, value_parser = parse_seed)]
        seed: Option<u64>,
        /// Apply the config's `[scales.NAME]` overrides (e.g. small, paper).
        #[arg(long, value_name = "NAME")]
        scale: Option<String>,
        /// Override a config key (repeatable).
        #[arg(
            long = "set",
            value_name = "KEY=VALUE",
            help = "Override a config key, e.g. --set world.size=128 --set arms[0].rounds=2"
        )]
        set: Vec<String>,
        /// Replace an existing run folder, or discard an interrupted run of it.
        #[arg(long)]
        force: bool,
        /// Continue an interrupted run of this folder (same config) from the
        /// work it finished; the output is the same as an uninterrupted run's.
        #[arg(long)]
        resume: bool,
        /// No progress bars, no summary on stdout.
        #[arg(long, short)]
        quiet: bool,
        /// Run as a sharded run with N worker processes of this program on
        /// this machine (the output is the same); 0 only prepares the shared
        /// folder, for workers started some other way (`alfd worker DIR`).
        #[arg(long, value_name = "N")]
        workers: Option<usize>,
        /// Lease of the workers' claims in seconds (with --workers).
        #[arg(long, value_name = "SECONDS", requires = "workers", value_parser = parse_lease)]
        lease: Option<f64>,
    },
    /// One worker of a sharded run: computes units of DIR that no other
    /// worker computes; the first worker to finish writes the final files.
    Worker {
        /// The run folder (prepared by `alfd run --workers` or `alfd slurm`).
        dir: PathBuf,
        /// Threads (default: the config's `threads`; the output does not depend on it).
        #[arg(long)]
        threads: Option<usize>,
        /// Lease of this worker's claims in seconds (renewed four times per lease).
        #[arg(long, value_name = "SECONDS", value_parser = parse_lease)]
        lease: Option<f64>,
        /// Nothing on stdout or stderr but errors.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Write the final files of a sharded run whose units are all finished
    /// (what the last worker does; Slurm's merge job). Computes nothing.
    Merge {
        /// The run folder.
        dir: PathBuf,
        /// No summary on stdout.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Show a sharded run's units per phase (done, claimed, free), its live workers and the time left.
    Status {
        /// The run folder.
        dir: PathBuf,
    },
    /// Submit a sharded run to Slurm: a job array of workers and a merge job
    /// that runs after it (a suite: that per member, and a suite job after
    /// them all). Resources from the config's `[slurm]` table and these
    /// flags (which win).
    Slurm {
        /// The experiment config (TOML), or a suite (`[[suite]]`, `[sweep]`).
        config: PathBuf,
        /// Run folder (default: `runs/<experiment name>`), on a file system every node sees.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Array tasks, one worker each (`slurm.workers`).
        #[arg(long, value_name = "N")]
        workers: Option<usize>,
        /// CPUs per task (`slurm.cpus_per_task`).
        #[arg(long, value_name = "N")]
        cpus_per_task: Option<usize>,
        /// Time limit per task (`slurm.time`), e.g. 02:00:00.
        #[arg(long)]
        time: Option<String>,
        /// Time limit of the merge job (`slurm.merge_time`).
        #[arg(long)]
        merge_time: Option<String>,
        /// Partition (`slurm.partition`).
        #[arg(long)]
        partition: Option<String>,
        /// Memory per task (`slurm.mem`), e.g. 4G.
        #[arg(long)]
        mem: Option<String>,
        /// A further #SBATCH option for both jobs, e.g. --sbatch=--account=lab (repeatable; adds to `slurm.extra`).
        #[arg(long = "sbatch", value_name = "OPTION", allow_hyphen_values = true)]
        sbatch: Vec<String>,
        /// Lease of the workers' claims in seconds (`slurm.lease_seconds`).
        #[arg(long, value_name = "SECONDS")]
        lease: Option<u64>,
        /// Override the master seed (as for `run`).
        #[arg(long, allow_negative_numbers = true, value_parser = parse_seed)]
        seed: Option<u64>,
        /// Apply the config's `[scales.NAME]` overrides (as for `run`).
        #[arg(long, value_name = "NAME")]
        scale: Option<String>,
        /// Override a config key (as for `run`).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Replace an existing run folder, or discard an interrupted run of it.
        #[arg(long)]
        force: bool,
        /// Continue an interrupted (or sharded) run of this folder: submit workers for its unfinished units.
        #[arg(long)]
        resume: bool,
        /// Print the job scripts; submit nothing, write nothing.
        #[arg(long)]
        dry_run: bool,
    },
    /// Check a config and print it with every default filled in.
    Validate {
        /// The experiment config (TOML).
        config: PathBuf,
        /// Apply the config's `[scales.NAME]` overrides (as for `run`).
        #[arg(long, value_name = "NAME")]
        scale: Option<String>,
        /// Override a config key (as for `run`).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// List every registered plugin with its parameters and defaults.
    Plugins {
        /// Print the config reference as Markdown (docs/guide.md's tables).
        #[arg(long)]
        markdown: bool,
    },
    /// Rebuild summary.md and the plots of a run folder from its metrics.csv.
    Report {
        /// The run folder (a suite's folder rebuilds every member).
        dir: PathBuf,
        /// Report on the unfinished run of DIR instead (interrupted, or still
        /// running): what its finished units show so far, written to `--out`.
        #[arg(long)]
        interim: bool,
        /// Folder of the interim report (default: DIR-interim beside DIR,
        /// replaced each time).
        #[arg(long, requires = "interim")]
        out: Option<PathBuf>,
        /// Replace an existing `--out` folder.
        #[arg(long, requires = "interim")]
        force: bool,
        /// Metrics with paired comparisons between arms in the summary, instead
        /// of the config's `output.compare`: `primary`, `all`, `none`, or
        /// metric names separated by commas. The manifest is not changed.
        #[arg(long, value_name = "METRICS")]
        compare: Option<String>,
    },
    /// Print a shell completion script, e.g. `alfd completions bash > ~/.local/share/bash-completion/completions/alfd`.
    Completions {
        /// The shell: bash, zsh, fish, elvish or powershell.
        shell: clap_complete::Shell,
    },
}

/// Runs the command line in `std::env::args_os()` with `registry`.
pub fn main_with(registry: Registry) -> ExitCode {
    run_args(std::env::args_os(), &registry)
}

/// Runs the command line `args` (first item: the program name) with `registry`.
pub fn run_args<I, T>(args: I, registry: &Registry) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match execute(cli.command, registry) {
        Ok(()) | Err(Failure::ClosedPipe) => ExitCode::SUCCESS,
        Err(Failure::Error(e, note)) => {
            message(&format!("error: {e}"));
            if let Some(note) = note {
                message(&note);
            }
            ExitCode::from(e.exit_code())
        }
    }
}

/// Why a command stopped early.
#[derive(Debug)]
pub(crate) enum Failure {
    /// An error, with a note on what was kept (a failed run's partial folder).
    Error(Error, Option<String>),
    /// The reader of standard output went away (`| head -1`): not an error.
    ClosedPipe,
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Failure::Error(e, None)
    }
}

impl From<ConfigError> for Failure {
    fn from(e: ConfigError) -> Self {
        Failure::Error(e.into(), None)
    }
}

/// `--lease`'s value: seconds, at least 0.1.
fn parse_lease(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(s) if (0.1..=86_400.0).contains(&s) => Ok(s),
        _ => Err(format!("must be a number of seconds from 0.1 to 86400, got {text}")),
    }
}

/// `--seed`'s value: a clear message for anything but a `u64`.
fn parse_seed(text: &str) -> Result<u64, String> {
    text.trim().parse().map_err(|_| format!("must be a whole number from 0 to {}, got {text}", u64::MAX))
}

/// Writes `text` to standard output: a closed pipe is [`Failure::ClosedPipe`],
/// any other failure (a full device) an error naming standard output.
fn write_stdout(text: &str) -> Result<(), std::io::Error> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()
}

pub(crate) fn print_out(text: &str) -> Result<(), Failure> {
    write_stdout(text).map_err(|e| match e.kind() {
        std::io::ErrorKind::BrokenPipe => Failure::ClosedPipe,
        _ => Failure::Error(Error::io("standard output", e), None),
    })
}

/// A line on standard error, best effort (a closed or full standard error
/// must not turn a finished command into a failure).
pub(crate) fn message(text: &str) {
    let _ = writeln!(std::io::stderr().lock(), "{text}");
}

/// `result`, with a note on the work an unfinished run of `out` keeps.
fn note_kept<T>(result: Result<T, Error>, out: &Path) -> Result<T, Failure> {
    result.map_err(|e| {
        let note = alfd_framework::output::kept_work(out).map(|(partial, units)| {
            format!(
                "note: the {units} finished units of this run are kept in {}; run the same command with --resume \
                 to continue from them (or --force to start over)",
                partial.display()
            )
        });
        Failure::Error(e, note)
    })
}

fn execute(command: Command, registry: &Registry) -> Result<(), Failure> {
    match command {
        Command::Run { config, out, seed, scale, mut set, force, resume, quiet, workers, lease } => {
            if let Some(s) = seed {
                set.push(format!("seed={s}"));
            }
            if let Some(s) = scale {
                set.insert(0, format!("scale=\"{s}\""));
            }
            if let Some(n) = workers {
                return crate::shard_cli::run_local(registry, &config, out, &set, (force, resume, quiet), n, lease);
            }
            let progress = !quiet && std::io::stderr().is_terminal();
            let started = std::time::Instant::now();
            let (dir, summary, resumed) = if let Some(suite) = Suite::load(&config, &set)? {
                let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&suite.name));
                let result = suite.run(registry, &RunOptions { out: out.clone(), force, resume, progress });
                let outcome = note_kept(result, &out)?;
                let resumed = outcome.members.iter().map(|m| m.resumed).sum();
                (outcome.dir, outcome.summary, resumed)
            } else {
                let cfg = ExperimentConfig::load(&config, &set)?;
                let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&cfg.name));
                let result = experiment::run(&cfg, registry, &RunOptions { out: out.clone(), force, resume, progress });
                let outcome = note_kept(result, &out)?;
                (outcome.dir, outcome.summary, outcome.resumed)
            };
            if !quiet {
                print_out(&format!("{summary}\n"))?;
                let reused = if resumed > 0 {
                    format!(" (resumed: {resumed} finished units of the interrupted run reused)")
                } else {
                    String::new()
                };
                message(&format!("wrote {} in {:.1} s{reused}", dir.display(), started.elapsed().as_secs_f64()));
            }
            Ok(())
        }
        Command::Validate { config, scale, mut set } => {
            if let Some(s) = scale {
                set.insert(0, format!("scale=\"{s}\""));
            }
            let print = |resolved: &experiment::ResolvedConfig, what: &str| -> Result<(), Failure> {
                let text = toml::to_string(&resolved.config)
                    .map_err(|e| ConfigError::Usage(format!("cannot print config: {e}")))?;
                print_out(&format!("# {what}: valid ({} domain); every default filled in\n{text}\n", resolved.domain))
            };
            if let Some(suite) = Suite::load(&config, &set)? {
                for (m, resolved) in suite.members.iter().zip(suite.validate(registry)?) {
                    print(&resolved, &format!("{} suite member {}", config.display(), m.name))?;
                }
                return Ok(());
            }
            let cfg = ExperimentConfig::load(&config, &set)?;
            print(&experiment::validate(&cfg, registry)?, &config.display().to_string())
        }
        Command::Plugins { markdown } => {
            print_out(&if markdown { plugins_markdown(registry) } else { plugins_text(registry) })
        }
        Command::Report { dir, interim: true, out, force, compare } => {
            let compare = compare_option(compare.as_deref())?;
            let (out, force) = match out {
                Some(out) => (out, force),
                None => {
                    let name = dir.file_name().map_or_else(|| "run".into(), |n| n.to_string_lossy().into_owned());
                    (dir.with_file_name(format!("{name}-interim")), true)
                }
            };
            let outcome = experiment::interim_report(&dir, &InterimOptions { out, force, compare }, registry)?;
            print_out(&format!("{}\n", outcome.summary))?;
            message(&format!("wrote {} ({} finished units)", outcome.dir.display(), outcome.finished));
            Ok(())
        }
        Command::Worker { dir, threads, lease, quiet } => {
            crate::shard_cli::worker(registry, dir, threads, lease, quiet)
        }
        Command::Merge { dir, quiet } => crate::shard_cli::merge(registry, dir, quiet),
        Command::Status { dir } => print_out(&format!("{}\n", experiment::shard::status(&dir)?)),
        Command::Slurm {
            config,
            out,
            workers,
            cpus_per_task,
            time,
            merge_time,
            partition,
            mem,
            sbatch,
            lease,
            seed,
            scale,
            mut set,
            force,
            resume,
            dry_run,
        } => {
            if let Some(s) = seed {
                set.push(format!("seed={s}"));
            }
            if let Some(s) = scale {
                set.insert(0, format!("scale=\"{s}\""));
            }
            let flags = crate::shard_cli::SlurmFlags {
                workers,
                cpus_per_task,
                time,
                merge_time,
                partition,
                mem,
                sbatch,
                lease,
            };
            crate::shard_cli::slurm(registry, &config, out, &set, flags, (force, resume, dry_run))
        }
        Command::Completions { shell } => {
            print!("{}", completions(shell));
            Ok(())
        }
        Command::Report { dir, compare, .. } => {
            let compare = compare_option(compare.as_deref())?;
            let summary = if suite::is_suite_dir(&dir) {
                suite::rebuild(&dir, compare.as_ref())?
            } else {
                report::rebuild_with(&dir, compare.as_ref())?
            };
            print_out(&format!("{summary}\n"))
        }
    }
}

/// The completion script of `alfd` for `shell`.
pub fn completions(shell: clap_complete::Shell) -> String {
    use clap::CommandFactory;
    let mut out = Vec::new();
    clap_complete::generate(shell, &mut Cli::command(), "alfd", &mut out);
    String::from_utf8_lossy(&out).into_owned()
}

/// `--compare`'s value; an empty list is refused (`none` says that).
fn compare_option(text: Option<&str>) -> Result<Option<CompareMetrics>, ConfigError> {
    let Some(text) = text else { return Ok(None) };
    match CompareMetrics::parse(text) {
        CompareMetrics::List(v) if v.is_empty() => Err(ConfigError::InvalidValue {
            key: "--compare".into(),
            value: format!("\"{text}\""),
            allowed: CompareMetrics::ALLOWED.into(),
        }),
        spec => Ok(Some(spec)),
    }
}

/// A parameter's doc line with its declared maximum, if it has one.
fn doc_with_max(docs: &[(&str, &str)], maxima: &[(&str, u64)], key: &str) -> String {
    let doc = docs.iter().find(|(n, _)| *n == key).map_or("", |(_, d)| d);
    match maxima.iter().find(|(n, _)| *n == key) {
        Some((_, m)) => format!("{doc}; at most {m}"),
        None => doc.to_string(),
    }
}
fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Table(t) => {
            let inner: Vec<String> = t.iter().map(|(k, v)| format!("{k} = {}", value_text(v))).collect();
            format!("{{ {} }}", inner.join(", "))
        }
        other => other.to_string(),
    }
}

/// Documented keys without a default value (optional ones, `None` by default).
fn unset<'a>(
    docs: &'a [(&'static str, &'static str)],
    defaults: &'a toml::Table,
) -> impl Iterator<Item = (&'static str, &'static str)> + 'a {
    docs.iter().filter(|(k, _)| !defaults.contains_key(*k)).copied()
}

/// The text `alfd plugins` prints.
pub fn plugins_text(registry: &Registry) -> String {
    let mut s = String::new();
    for role in registry.roles() {
        let entries = role.table.entry_docs();
        if entries.is_empty() {
            continue;
        }
        s.push_str(&format!("{} ({})\n", role.title, role.key));
        for EntryDoc { kind, summary, docs, defaults, maxima } in entries {
            s.push_str(&format!("  {kind}: {summary}\n"));
            for (k, v) in defaults {
                let doc = doc_with_max(docs, maxima, k);
                s.push_str(&format!("      {k} = {}    # {doc}\n", value_text(v)));
            }
            for (k, doc) in unset(docs, defaults) {
                s.push_str(&format!("      {k} (unset)    # {doc}\n"));
            }
        }
        s.push('\n');
    }
    s
}

/// The table of the experiment table's maxima ([`alfd_framework::bounds`]).
fn bounds_markdown() -> String {
    let mut s = String::from(
        "\n### Resource bounds\n\n`alfd validate` refuses a count above its maximum, naming the key, before \
         anything runs; every integer plugin parameter below has its own maximum (\"at most\"), and the \
         `synthetic-terrain` world's memory estimate is checked against the machine's memory.\n\n\
         | key | maximum | what |\n|---|---|---|\n",
    );
    for (key, max, what) in alfd_framework::bounds::TOP_LEVEL {
        s.push_str(&format!("| `{key}` | {max} | {what} |\n"));
    }
    s
}

/// The table of the `[slurm]` keys ([`alfd_framework::slurm::DOCS`]) with their defaults.
fn slurm_markdown() -> String {
    let mut s = String::from(
        "\n### Cluster resources (`[slurm]`)\n\nRead by `alfd slurm` (see \"Running on a cluster\"); each key \
         is also a flag of `alfd slurm` (`cpus_per_task` is `--cpus-per-task`, `extra` is `--sbatch`, \
         `lease_seconds` is `--lease`), which wins over the table. Not part of what the output is a function \
         of.\n\n| key | default | meaning |\n|---|---|---|\n",
    );
    let defaults = toml::Table::try_from(alfd_framework::slurm::SlurmConfig::default()).unwrap_or_default();
    for (key, doc) in alfd_framework::slurm::DOCS {
        let value = defaults.get(*key).map_or_else(|| "unset".to_string(), |v| format!("`{}`", value_text(v)));
        s.push_str(&format!("| `{key}` | {value} | {} |\n", doc.replace('|', "\\|")));
    }
    s
}

/// The Markdown config reference (`alfd plugins --markdown`), kept in docs/guide.md.
pub fn plugins_markdown(registry: &Registry) -> String {
    let mut s =
        String::from("<!-- generated by `alfd plugins --markdown`; a test checks it matches the registry -->\n");
    s.push_str(&bounds_markdown());
    s.push_str(&slurm_markdown());
    for role in registry.roles() {
        let entries = role.table.entry_docs();
        if entries.is_empty() {
            continue;
        }
        s.push_str(&format!("\n### {} (`{}`)\n", role.title, role.key));
        for EntryDoc { kind, summary, docs, defaults, maxima } in entries {
            s.push_str(&format!("\n#### `kind = \"{kind}\"`\n\n{summary}\n\n"));
            if defaults.is_empty() {
                s.push_str("No parameters.\n");
                continue;
            }
            s.push_str("| key | default | meaning |\n|---|---|---|\n");
            for (k, v) in defaults {
                let doc = doc_with_max(docs, maxima, k);
                s.push_str(&format!(
                    "| `{k}` | `{}` | {} |\n",
                    value_text(v).replace('|', "\\|"),
                    doc.replace('|', "\\|")
                ));
            }
            for (k, doc) in unset(docs, defaults) {
                s.push_str(&format!("| `{k}` | unset | {} |\n", doc.replace('|', "\\|")));
            }
        }
    }
    s
}
