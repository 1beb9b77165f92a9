//! Interrupted runs: `--resume` continues from the finished units and writes
//! exactly what an uninterrupted run writes. The kill is simulated by the
//! run folder's test hook (`ALFD_TEST_KILL_AFTER_UNITS`): the process exits
//! without unwinding right after saving that many units, as `kill -9` would
//! leave it.

use crate::util::{TINY_NAV, files, outcome, root, write_config};
use alfd_framework::output::{KILL_AFTER_UNITS, KILLED_EXIT_CODE};
use std::path::Path;
use std::process::Command;

/// A tiny subsets design with an arm seeded from another: 3 arm units, then
/// 2 + 2 + 1 subset units per arm of 4 examples (the full size is fitted once).
const TINY_SUBSETS: &str = r#"
name = "tiny_subsets"
seed = 9
repetitions = 1
[design]
kind = "subsets"
sizes = [2, 3, 4]
subsets = 2
[world]
kind = "synthetic-terrain"
size = 64
[evaluation]
kind = "navigation-metrics"
validation_pairs = 8
[learner]
kind = "learch"
iterations = 5
[seed_set]
size = 0
[[arms]]
name = "expert"
rounds = 2
batch = 2
[arms.strategy]
kind = "expert-choice"
[[arms]]
name = "novelty"
rounds = 2
batch = 2
[arms.strategy]
kind = "novelty"
candidates = 40
[[arms]]
name = "qbb"
rounds = 1
batch = 2
seed_from = { arm = "novelty", count = 2 }
[arms.strategy]
kind = "qbb"
bags = 3
candidates = 40
"#;

/// Runs `alfd run CONFIG --out OUT -q EXTRA…`, killed after `kill_after` units if given.
fn run(config: &str, out: &Path, extra: &[&str], kill_after: Option<usize>) -> (i32, String, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_alfd"));
    cmd.args(["run", config, "--out"]).arg(out).args(extra).current_dir(root());
    match kill_after {
        Some(n) => cmd.env(KILL_AFTER_UNITS, n.to_string()),
        None => cmd.env_remove(KILL_AFTER_UNITS),
    };
    outcome(&cmd.output().expect("the alfd binary runs"))
}

/// Files under the partial folder's saved units.
fn saved_units(partial: &Path) -> usize {
    let units = partial.join(".checkpoint/units");
    if units.exists() { files(&units).len() } else { 0 }
}

#[test]
fn an_interrupted_subsets_run_resumes_to_the_same_files() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "tiny_subsets.toml", TINY_SUBSETS);
    let reference = d.path().join("reference");
    let (code, _, err) = run(&cfg, &reference, &["-q"], None);
    assert_eq!(code, 0, "{err}");

    // killed after the three arms and two subset fits
    let out = d.path().join("run");
    let partial = d.path().join(".run.partial");
    let (code, _, err) = run(&cfg, &out, &["-q"], Some(5));
    assert_eq!(code, KILLED_EXIT_CODE, "{err}");
    assert!(!out.exists(), "no run folder before the run is complete");
    assert_eq!(saved_units(&partial), 5);

    // a plain rerun is told what to do, and touches nothing
    let (code, _, err) = run(&cfg, &out, &["-q"], None);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--resume") && err.contains("5 finished units"), "{err}");
    // another configuration is not resumed, and the units are kept
    let (code, _, err) = run(&cfg, &out, &["-q", "--resume", "--set", "learner.iterations=6"], None);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cannot resume") && err.contains("\"iterations\""), "{err}");
    assert_eq!(saved_units(&partial), 5);

    // resumed (and killed once more on the way): the reference, byte for byte
    let (code, _, err) = run(&cfg, &out, &["--resume", "-q"], Some(3));
    assert_eq!(code, KILLED_EXIT_CODE, "{err}");
    assert_eq!(saved_units(&partial), 8);
    let (code, stdout, err) = run(&cfg, &out, &["--resume"], None);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("resumed: 8 finished units"), "{err}");
    assert!(stdout.contains("## "), "the summary is printed: {stdout}");
    assert!(!partial.exists() && !out.join(".checkpoint").exists());
    assert!(files(&out) == files(&reference), "the resumed run folder differs from the uninterrupted one");
}

#[test]
fn an_interrupted_suite_keeps_its_finished_members() {
    let d = tempfile::tempdir().unwrap();
    let suite =
        format!("{TINY_NAV}\n[[suite]]\nname = \"first\"\n\"world.size\" = 48\n\n[[suite]]\nname = \"second\"\n");
    let cfg = write_config(d.path(), "suite.toml", &suite);
    let reference = d.path().join("reference");
    let (code, _, err) = run(&cfg, &reference, &["-q"], None);
    assert_eq!(code, 0, "{err}");

    // each member has 2 repetitions x 2 arms = 4 units: killed inside the second
    let out = d.path().join("suite");
    let (code, _, err) = run(&cfg, &out, &["-q"], Some(5));
    assert_eq!(code, KILLED_EXIT_CODE, "{err}");
    let partial = d.path().join(".suite.partial");
    assert!(partial.join("first/metrics.csv").exists(), "the first member is finished");
    assert_eq!(saved_units(&partial.join(".second.partial")), 1);
    assert!(!out.exists());

    let (code, _, err) = run(&cfg, &out, &["--resume", "-q"], None);
    assert_eq!(code, 0, "{err}");
    assert!(!partial.exists());
    assert!(files(&out) == files(&reference), "the resumed suite folder differs from the uninterrupted one");
}
