//! Issue 17: sharded runs. Several `alfd worker` processes on one shared run
//! folder write exactly the files of a single-process run, whatever the
//! number of workers, a worker killed mid-unit (SIGKILL), stopped (SIGTERM)
//! or a claim left by a lost machine; and `alfd slurm`'s checks and scripts.

use crate::util::{files, outcome, root, tiny_subsets, write_config};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A subsets design with an arm seeded from another: 3 arm units (qbb waits
/// for novelty), then 2 + 2 + 1 subset units per arm of 4 examples. One
/// thread per process, so that several workers really share the work.
/// The sharded tests' config: three subsets-design arms, one seeded from another.
fn sharded() -> String {
    tiny_subsets("sharded", 17, 2, 1)
}

fn alfd() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_alfd"));
    c.current_dir(root());
    c
}

fn run_out(args: &[&str]) -> (i32, String, String) {
    outcome(&alfd().args(args).output().expect("the alfd binary runs"))
}

/// The single-process reference run of `cfg` in `dir/single`.
fn single(cfg: &str, dir: &Path) -> PathBuf {
    let out = dir.join("single");
    let (code, _, err) = run_out(&["run", cfg, "--out", &out.to_string_lossy(), "-q"]);
    assert_eq!(code, 0, "{err}");
    out
}

fn same_files(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    let names = |f: &[(String, Vec<u8>)]| f.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(&fa), names(&fb), "the same files in {} and {}", a.display(), b.display());
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        assert!(x == y, "{name} differs between {} and {}", a.display(), b.display());
    }
}

/// `alfd run CFG --out OUT --workers 0`: the shared folder, no worker.
fn prepare(cfg: &str, out: &Path) {
    let (code, _, err) = run_out(&["run", cfg, "--out", &out.to_string_lossy(), "--workers", "0"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("alfd worker"), "{err}");
}

fn spawn_worker(out: &Path, lease: &str) -> Child {
    alfd()
        .args(["worker", &out.to_string_lossy(), "--lease", lease])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the alfd binary runs")
}

fn partial(out: &Path) -> PathBuf {
    out.with_file_name(format!(".{}.partial", out.file_name().unwrap().to_string_lossy()))
}

/// Unit claims (unit key, claim JSON) in the shared folder of `out`.
fn unit_claims(out: &Path) -> Vec<(String, serde_json::Value)> {
    let base = partial(out).join(".checkpoint/shard/claims/units");
    if !base.exists() {
        return Vec::new();
    }
    files(&base)
        .into_iter()
        .filter_map(|(name, bytes)| {
            let key = name.strip_suffix(".claim")?.to_string();
            Some((key, serde_json::from_slice(&bytes).ok()?))
        })
        .collect()
}

/// Waits (bounded) until `pid` holds a claim of a unit, and returns them all.
fn wait_for_claim(out: &Path, pid: u32) -> Vec<String> {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(120) {
        let mine: Vec<String> = unit_claims(out).into_iter().filter(|(_, c)| c["pid"] == pid).map(|(k, _)| k).collect();
        if !mine.is_empty() {
            return mine;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("worker {pid} claimed no unit within 120 s");
}

fn unit_saved(out: &Path, key: &str) -> bool {
    partial(out).join(format!(".checkpoint/units/{key}.json")).exists()
}

#[test]
fn sharded_runs_match_a_single_process_for_1_2_and_4_workers() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "sharded.toml", &sharded());
    let reference = single(&cfg, d.path());
    for n in ["1", "2", "4"] {
        let out = d.path().join(format!("workers{n}"));
        let (code, stdout, err) = run_out(&["run", &cfg, "--out", &out.to_string_lossy(), "--workers", n]);
        assert_eq!(code, 0, "{n} workers: {err}");
        assert!(stdout.starts_with("# sharded"), "the summary: {stdout}");
        // every worker reports what it did; exactly one merged
        assert_eq!(err.matches("alfd worker ").count(), n.parse::<usize>().unwrap(), "{err}");
        assert_eq!(err.matches(": merged ").count(), 1, "{err}");
        assert!(!partial(&out).exists(), "the shared folder is gone");
        same_files(&reference, &out);
    }
}

#[test]
fn a_killed_worker_s_unit_is_redone_by_another() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "sharded.toml", &sharded());
    let reference = single(&cfg, d.path());
    let out = d.path().join("killed");
    prepare(&cfg, &out);
    // a long lease: the unit is taken over because its process is gone, not because the lease ended
    let mut a = spawn_worker(&out, "600");
    let held = wait_for_claim(&out, a.id());
    a.kill().unwrap(); // SIGKILL: no cleanup at all
    a.wait().unwrap();
    let mid_unit: Vec<String> = held.into_iter().filter(|k| !unit_saved(&out, k)).collect();
    assert!(!mid_unit.is_empty(), "the worker was killed in the middle of a unit");
    let b = spawn_worker(&out, "600").wait_with_output().unwrap();
    let (code, _, err) = outcome(&b);
    assert_eq!(code, 0, "{err}");
    for key in &mid_unit {
        assert!(err.contains(&format!("took over unit {key} from ")), "{key} redone by the second worker: {err}");
    }
    assert!(err.contains(": merged "), "{err}");
    same_files(&reference, &out);
}

#[test]
fn a_claim_whose_lease_ended_is_taken_over() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "sharded.toml", &sharded());
    let reference = single(&cfg, d.path());
    let out = d.path().join("lapsed");
    prepare(&cfg, &out);
    // a worker on another machine claimed an arm, then the machine was lost:
    // its claim holds for 3 more seconds
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_millis() as u64;
    let claim = serde_json::json!({
        "owner": "lost-node-4242-1", "host": "lost-node", "pid": 4242, "started": 1,
        "since_ms": now, "until_ms": now + 3000
    });
    let path = partial(&out).join(".checkpoint/shard/claims/units/rep0/arm/expert.claim");
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(&path, claim.to_string()).unwrap();
    let started = Instant::now();
    let o = spawn_worker(&out, "1").wait_with_output().unwrap();
    let (code, _, err) = outcome(&o);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("took over unit rep0/arm/expert from lost-node-4242-1"), "{err}");
    // nobody computed it while the claim held: the worker waited for the lease
    assert!(started.elapsed() >= Duration::from_millis(2900), "{:?}", started.elapsed());
    same_files(&reference, &out);
}

#[test]
fn sigterm_releases_the_claims_and_a_later_worker_continues() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "sharded.toml", &sharded());
    let reference = single(&cfg, d.path());
    let out = d.path().join("stopped");
    prepare(&cfg, &out);
    let a = spawn_worker(&out, "600");
    let pid = a.id();
    wait_for_claim(&out, pid);
    let killed = Command::new("kill").args(["-TERM", &pid.to_string()]).status().unwrap();
    assert!(killed.success());
    let (code, _, err) = outcome(&a.wait_with_output().unwrap());
    assert_eq!(code, 143, "{err}");
    assert!(err.contains("stopped (SIGTERM"), "{err}");
    // its claims are released, and nothing is half-written
    assert!(unit_claims(&out).iter().all(|(_, c)| c["pid"] != pid), "{:?}", unit_claims(&out));
    let tmp = partial(&out).join(".checkpoint/tmp");
    assert_eq!(files(&tmp).len(), 0, "no temporary file left");
    // a resubmitted worker continues from the finished units
    let units = partial(&out).join(".checkpoint/units");
    let units_before = if units.exists() { files(&units).len() } else { 0 };
    let o = spawn_worker(&out, "600").wait_with_output().unwrap();
    let (code, _, err) = outcome(&o);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("took over"), "nothing to take over after SIGTERM: {err}");
    let computed: usize = err.split("computed ").nth(1).and_then(|t| t.split(' ').next()).unwrap().parse().unwrap();
    assert_eq!(units_before + computed, 36, "6 arms and 30 subset fits, each computed once: {err}");
    same_files(&reference, &out);
}

#[test]
fn status_shows_units_per_phase_and_a_single_process_refuses_a_sharded_folder() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "sharded.toml", &sharded());
    let out = d.path().join("watched");
    prepare(&cfg, &out);
    let (code, stdout, err) = run_out(&["status", &out.to_string_lossy()]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("arms          0        0      6      6"), "{stdout}");
    assert!(stdout.contains("subsets       0        0      0      0  -"), "{stdout}");
    assert!(stdout.contains("(+ the draws of 6 unfinished arm(s))") && stdout.contains("live workers: 0"), "{stdout}");
    let (code, _, err) = run_out(&["run", &cfg, "--out", &out.to_string_lossy(), "--resume", "-q"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is a sharded run") && err.contains("alfd worker"), "{err}");
    // a merge before the units are finished computes nothing and says what is missing
    let (code, _, err) = run_out(&["merge", &out.to_string_lossy()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is not finished (0 units are)") && err.contains("alfd status"), "{err}");
    let (code, _, err) = run_out(&["worker", &out.to_string_lossy(), "-q"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run_out(&["status", &out.to_string_lossy()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is a finished run folder"), "{err}");
    let (code, _, err) = run_out(&["worker", &out.to_string_lossy()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("is already merged; nothing to do"), "{err}");
}

#[test]
fn slurm_checks_its_values_and_needs_sbatch() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "sharded.toml", &sharded());
    let out = d.path().join("cluster");
    let o = &out.to_string_lossy();
    // a bad flag names itself, its value and what is allowed
    let (code, _, err) = run_out(&["slurm", &cfg, "--out", o, "--time", "1h", "--dry-run"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--time") && err.contains("\"1h\"") && err.contains("HH:MM:SS"), "{err}");
    let (code, _, err) = run_out(&["slurm", &cfg, "--out", o, "--sbatch=--array=0-9", "--dry-run"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--sbatch") && err.contains("which alfd sets"), "{err}");
    // a bad [slurm] key: the same for `alfd validate`
    let bad = write_config(d.path(), "bad.toml", &format!("{}\n[slurm]\nmem = \"4 GB\"\n", sharded()));
    let (code, _, err) = run_out(&["validate", &bad]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("slurm.mem") && err.contains("\"4 GB\"") && err.contains("4G"), "{err}");
    let unknown = write_config(d.path(), "unknown.toml", &format!("{}\n[slurm]\nnodes = 3\n", sharded()));
    let (code, _, err) = run_out(&["validate", &unknown]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nodes") && err.contains("cpus_per_task"), "{err}");
    // --dry-run: the scripts, from the table and the flags; nothing written
    let table =
        write_config(d.path(), "table.toml", &format!("{}\n[slurm]\nworkers = 3\npartition = \"short\"\n", sharded()));
    let (code, stdout, err) = run_out(&["slurm", &table, "--out", o, "--cpus-per-task", "2", "--dry-run"]);
    assert_eq!(code, 0, "{err}");
    for line in [
        "#SBATCH --array=0-2",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --partition=short",
        "--dependency=afterany:ARRAY_JOB_ID",
        " worker ",
        " merge ",
    ] {
        assert!(stdout.contains(line), "{line}: {stdout}");
    }
    assert!(!out.exists() && !partial(&out).exists() && !d.path().join("cluster.slurm").exists());
    // no sbatch: a clear error, and nothing written
    let (code, _, err) = outcome(&alfd().args(["slurm", &cfg, "--out", o]).env("PATH", d.path()).output().unwrap());
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("sbatch was not found on PATH") && err.contains("--dry-run"), "{err}");
    assert!(!out.exists() && !partial(&out).exists() && !d.path().join("cluster.slurm").exists());
}

/// Nested, warm-started subsets (`design.draws = "nested"`, `warm_start`):
/// each draw's sizes are one unit, fitted in turn; 2 workers and a single
/// process killed after 7 units and resumed give the single process's files.
#[test]
fn warm_started_nested_subsets_shard_and_resume_to_the_same_files() {
    let d = tempfile::tempdir().unwrap();
    let cfg = sharded().replace("subsets = 2\n", "subsets = 2\ndraws = \"nested\"\nwarm_start = true\n");
    assert!(cfg.contains("warm_start = true"));
    let cfg = write_config(d.path(), "nested.toml", &cfg);
    let reference = single(&cfg, d.path());
    let out = d.path().join("workers2");
    let (code, _, err) = run_out(&["run", &cfg, "--out", &out.to_string_lossy(), "--workers", "2"]);
    assert_eq!(code, 0, "{err}");
    same_files(&reference, &out);
    // killed after 7 units (the 6 arms of the 2 repetitions and a chain)
    let out = d.path().join("resumed");
    let o = alfd()
        .args(["run", &cfg, "--out", &out.to_string_lossy(), "-q"])
        .env("ALFD_TEST_KILL_AFTER_UNITS", "7")
        .output()
        .unwrap();
    assert_ne!(outcome(&o).0, 0, "killed");
    let saved = files(&partial(&out).join(".checkpoint/units"));
    assert_eq!(saved.len(), 7, "{:?}", saved.iter().map(|(n, _)| n).collect::<Vec<_>>());
    let (code, _, err) = run_out(&["run", &cfg, "--out", &out.to_string_lossy(), "--resume", "-q"]);
    assert_eq!(code, 0, "{err}");
    same_files(&reference, &out);
}

/// A stand-in for `sbatch` on `PATH` (the real Slurm is `scripts/slurm_test.sh`'s): it records
/// its arguments, runs the job script at once in the script's `--chdir` (as the array's one task;
/// `run` false: a queue that never starts anything) and prints a job id.
fn fake_sbatch(dir: &Path, run: bool) {
    let script = format!(
        "#!/bin/bash\nd={0}\nn=$(cat \"$d/ids\" 2>/dev/null || echo 100); n=$((n + 1)); echo $n > \"$d/ids\"\n\
         echo \"$*\" >> \"$d/submitted\"\njob=\"${{@: -1}}\"\ncd \"$(sed -n 's/^#SBATCH --chdir=//p' \"$job\")\"\n\
         {1}SLURM_CPUS_PER_TASK=1 bash \"$job\" >> \"$d/jobs.log\" 2>&1\necho $n\n",
        dir.display(),
        if run { "" } else { "true || " }
    );
    let path = dir.join("sbatch");
    std::fs::write(&path, script).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
}

#[test]
fn a_suite_goes_to_slurm_as_one_job_array_per_member_and_a_suite_job_after_them() {
    let d = tempfile::tempdir().unwrap();
    let suite = format!(
        "{}\n[[suite]]\nname = \"first\"\n\n[[suite]]\nname = \"second\"\nseed = 18\n[suite.slurm]\nworkers = 3\n",
        sharded().replace("name = \"sharded\"\n", "name = \"duo\"\n")
    );
    let cfg = write_config(d.path(), "duo.toml", &suite);
    let reference = single(&cfg, d.path());
    // the dry run: both members' scripts and the suite job, nothing written
    let out = d.path().join("cluster");
    let o = out.to_string_lossy().into_owned();
    let (code, stdout, err) = run_out(&["slurm", &cfg, "--out", &o, "--dry-run"]);
    assert_eq!(code, 0, "{err}");
    for line in ["cluster.slurm/first/worker.sbatch", "cluster.slurm/second/merge.sbatch", "#SBATCH --array=0-2"] {
        assert!(stdout.contains(line), "{line}: {stdout}");
    }
    assert!(stdout.contains("--dependency=afterok:MERGE_JOB_IDS") && stdout.contains(" --resume --quiet"), "{stdout}");
    assert!(!out.exists() && !d.path().join(".cluster.partial").exists() && !d.path().join("cluster.slurm").exists());
    // submitted: a job array and a merge job per member, then the suite job after both merges
    fake_sbatch(d.path(), true);
    let path = format!("{}:{}", d.path().display(), std::env::var("PATH").unwrap_or_default());
    let submit = |extra: &[&str]| {
        let mut args = vec!["slurm", cfg.as_str(), "--out", o.as_str()];
        args.extend(extra);
        outcome(&alfd().args(&args).env("PATH", &path).output().unwrap())
    };
    let (code, stdout, err) = submit(&[]);
    assert_eq!(code, 0, "{err}");
    let jobs = std::fs::read_to_string(d.path().join("jobs.log")).unwrap_or_default();
    assert_eq!(stdout, "first 101 102\nsecond 103 104\nduo 105\n", "{err}\n{jobs}");
    let submitted = std::fs::read_to_string(d.path().join("submitted")).unwrap();
    let lines: Vec<&str> = submitted.lines().collect();
    assert_eq!(lines.len(), 5, "{submitted}");
    assert!(lines[1].contains("--dependency=afterany:101") && lines[3].contains("--dependency=afterany:103"));
    assert!(lines[4].contains("--dependency=afterok:102:104") && lines[4].ends_with("cluster.slurm/suite.sbatch"));
    same_files(&reference, &out);
    // submitting it again refuses to overwrite the finished suite
    let (code, _, err) = submit(&[]);
    assert_ne!(code, 0);
    assert!(err.contains("already exists"), "{err}");
    // jobs that never ran (a queue that starts nothing): the prepared suite waits; with --resume
    // its members are submitted again and finish it, the same folder
    let o2 = d.path().join("later").to_string_lossy().into_owned();
    fake_sbatch(d.path(), false);
    let submit2 = |extra: &[&str]| {
        let mut args = vec!["slurm", cfg.as_str(), "--out", o2.as_str()];
        args.extend(extra);
        outcome(&alfd().args(&args).env("PATH", &path).output().unwrap())
    };
    let (code, _, err) = submit2(&[]);
    assert_eq!(code, 0, "{err}");
    assert!(d.path().join(".later.partial/.first.partial").is_dir() && !d.path().join("later").exists());
    fake_sbatch(d.path(), true);
    let (code, stdout, err) = submit2(&["--resume"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(stdout.lines().count(), 3, "{stdout}");
    same_files(&reference, &d.path().join("later"));
}
