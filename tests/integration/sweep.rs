//! Issue 19 items 4 and 5: teacher effort on the x axis (`output.x_axis`)
//! and `[sweep]` suites (expansion, names, resume, workers, errors).

use crate::util::{files, outcome, root, write_config};
use alfd_framework::output::KILL_AFTER_UNITS;
use std::path::Path;
use std::process::Command;

/// A tiny navigation experiment (32² world, 2 arms, 2 repetitions; 4 units).
const BASE: &str = r#"
name = "sw"
seed = 11
repetitions = 2
threads = 1
[world]
kind = "synthetic-terrain"
size = 32
[evaluation]
kind = "navigation-metrics"
validation_pairs = 6
validation_starts = 3
[learner]
kind = "learch"
iterations = 3
regressor = "linear"
[seed_set]
size = 2
[[arms]]
name = "random"
rounds = 2
batch = 1
[arms.strategy]
kind = "random"
[[arms]]
name = "expert"
rounds = 2
batch = 1
[arms.strategy]
kind = "expert-choice"
[output]
maps = "none"
plots = false
"#;

const SWEEP: &str = "\n[sweep.grid]\n\"learner.iterations\" = [3, 5]\n\"arms[1].batch\" = [1, 2]\n";

/// `alfd run ARGS…` from the repository root, killed after `kill_after` units if given.
fn run(args: &[&str], kill_after: Option<usize>) -> (i32, String, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_alfd"));
    cmd.args(args).current_dir(root());
    match kill_after {
        Some(n) => cmd.env(KILL_AFTER_UNITS, n.to_string()),
        None => cmd.env_remove(KILL_AFTER_UNITS),
    };
    outcome(&cmd.output().expect("the alfd binary runs"))
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

#[test]
fn a_sweep_expands_in_order_and_each_member_matches_its_config_run_alone() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "sweep.toml", &format!("{BASE}{SWEEP}"));
    let out = d.path().join("suite");
    let (code, _, err) = run(&["run", &cfg, "--out", &s(&out), "-q"], None);
    assert_eq!(code, 0, "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("suite.json")).unwrap()).unwrap();
    let names: Vec<&str> = json["members"].as_array().unwrap().iter().map(|m| m["name"].as_str().unwrap()).collect();
    // keys in table order ("arms[1].batch" < "learner.iterations"), the first varying slowest
    assert_eq!(names, ["batch-1_iterations-3", "batch-1_iterations-5", "batch-2_iterations-3", "batch-2_iterations-5"]);
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        summary.contains(
            "- [`batch-2_iterations-3/`](batch-2_iterations-3/summary.md): arms[1].batch = 2, learner.iterations = 3"
        ),
        "{summary}"
    );
    assert!(summary.contains("| member | arms[1].batch | learner.iterations | random | expert |"), "{summary}");
    assert!(
        summary.contains("### Paired tests between members") && summary.contains("Holm-adjusted over the"),
        "{summary}"
    );
    // members that differ only in the expert arm's batch are identical for the random arm: no test (no differences)
    assert!(summary.contains("| random | batch-1_iterations-3 | batch-2_iterations-3 |"), "{summary}");
    // a member is its config run alone, byte for byte
    let base = write_config(d.path(), "base.toml", BASE);
    let alone = d.path().join("alone");
    let (code, _, err) = run(
        &[
            "run",
            &base,
            "--out",
            &s(&alone),
            "-q",
            "--set",
            "name=\"batch-2_iterations-3\"",
            "--set",
            "arms[1].batch=2",
        ],
        None,
    );
    assert_eq!(code, 0, "{err}");
    assert!(files(&alone) == files(&out.join("batch-2_iterations-3")), "the member differs from its config run alone");
    // batch 2 asks for twice as many expert demonstrations: the members differ
    assert!(files(&out.join("batch-1_iterations-3")) != files(&out.join("batch-2_iterations-3")));
    // the summary is rebuilt from the files
    let before = std::fs::read(out.join("summary.md")).unwrap();
    std::fs::remove_file(out.join("summary.md")).unwrap();
    let (code, _, err) = run(&["report", &s(&out)], None);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read(out.join("summary.md")).unwrap(), before);
}

#[test]
fn a_resumed_sweep_skips_finished_members_and_workers_write_the_same_folder() {
    let d = tempfile::tempdir().unwrap();
    let sweep = "\n[sweep.grid]\n\"learner.iterations\" = [3, 5]\n";
    let cfg = write_config(d.path(), "sweep.toml", &format!("{BASE}{sweep}"));
    let reference = d.path().join("reference");
    let (code, _, err) = run(&["run", &cfg, "--out", &s(&reference), "-q"], None);
    assert_eq!(code, 0, "{err}");

    // 4 units per member: killed inside the second member
    let out = d.path().join("suite");
    let (code, _, _) = run(&["run", &cfg, "--out", &s(&out), "-q"], Some(5));
    assert_ne!(code, 0);
    let partial = d.path().join(".suite.partial");
    let first = partial.join("iterations-3/metrics.csv");
    let written = std::fs::metadata(&first).expect("the first member is finished").modified().unwrap();
    std::thread::sleep(std::time::Duration::from_millis(20));
    let (code, _, err) = run(&["run", &cfg, "--out", &s(&out), "-q", "--resume"], None);
    assert_eq!(code, 0, "{err}");
    let after = std::fs::metadata(out.join("iterations-3/metrics.csv")).unwrap().modified().unwrap();
    assert_eq!(written, after, "the finished member was not run again");
    assert!(files(&out) == files(&reference), "the resumed sweep differs from the uninterrupted one");

    // sharded: every member over two workers, the same folder
    let sharded = d.path().join("sharded");
    let (code, _, err) = run(&["run", &cfg, "--out", &s(&sharded), "-q", "--workers", "2"], None);
    assert_eq!(code, 0, "{err}");
    assert!(files(&sharded) == files(&reference), "the sharded sweep differs from the single-process one");
}

#[test]
fn bad_sweeps_name_the_key_the_value_and_what_is_allowed() {
    let d = tempfile::tempdir().unwrap();
    let check = |name: &str, sweep: &str, want: &[&str]| {
        let cfg = write_config(d.path(), name, &format!("{BASE}{sweep}"));
        let (code, _, err) = run(&["validate", &cfg], None);
        assert_eq!(code, 2, "{sweep}: {err}");
        for w in want {
            assert!(err.contains(w), "{sweep}: wanted {w:?} in {err}");
        }
        assert!(!d.path().join("runs").exists());
    };
    check(
        "unknown.toml",
        "[sweep.grid]\n\"learner.iteratons\" = [3]\n",
        &["sweep.\"learner.iteratons\"", "learner has", "iterations"],
    );
    check(
        "type.toml",
        "[sweep.grid]\n\"learner.iterations\" = [3, \"many\"]\n",
        &["sweep.\"learner.iterations\"", "\"many\"", "an integer (as learner.iterations is: 3)"],
    );
    check(
        "same.toml",
        "[sweep.grid]\n\"arms[0].strategy.kind\" = [\"expert choice\", \"expert-choice\"]\n",
        &["both named \"kind-expert-choice\""],
    );
    check(
        "zip.toml",
        "[sweep.zip]\n\"seed\" = [1, 2]\n\"repetitions\" = [1]\n",
        &["sweep.zip.\"seed\"", "as many values"],
    );
    check(
        "member.toml",
        "[sweep.grid]\n\"repetitions\" = [1, 0]\n",
        &["(repetitions-0): repetitions: must be at least 1"],
    );
    let both = format!("{BASE}[sweep.grid]\n\"seed\" = [1]\n[[suite]]\nname = \"x\"\n");
    let cfg = write_config(d.path(), "both.toml", &both);
    let (code, _, err) = run(&["validate", &cfg], None);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("beside [[suite]]"), "{err}");
}

#[test]
fn effort_axes_are_recorded_plotted_and_rebuilt_from_the_files() {
    let d = tempfile::tempdir().unwrap();
    let text = BASE
        .replace("plots = false", "plots = true\nx_axis = [\"demo_cells\", \"demo_m\", \"teacher_s\"]\nx_points = 4");
    let cfg = write_config(d.path(), "effort.toml", &text);
    let out = d.path().join("effort");
    let (code, _, err) = run(&["run", &cfg, "--out", &s(&out), "-q"], None);
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    // demo_m rows beside demo_cells: the synthetic world's cells are 3 m wide,
    // and a path of n cells is at least n − 1 cells long
    let value = |metric: &str, arm: &str, round: &str| -> f64 {
        csv.lines()
            .find(|l| l.starts_with(&format!("{arm},0,{round},")) && l.contains(&format!(",{metric},")))
            .and_then(|l| l.rsplit(',').next())
            .unwrap_or_else(|| panic!("no {metric} row: {csv}"))
            .parse()
            .unwrap()
    };
    let (cells, metres) = (value("demo_cells", "random", "2"), value("demo_m", "random", "2"));
    assert!(metres >= 3.0 * (cells - 4.0) && metres <= 3.0 * 2f64.sqrt() * cells, "{cells} cells, {metres} m");
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("## cost_ratio_mean at equal demo_cells: demonstrated path length (cells)"), "{summary}");
    assert!(summary.contains("### Paired tests at equal demo_m"), "{summary}");
    assert!(summary.contains("recorded none of the effort"), "no teacher seconds in a simulated navigation run");
    for plot in ["learning_curve_demo_cells.png", "learning_curve_demo_m.svg"] {
        assert!(out.join("plots").join(plot).is_file(), "{plot}");
    }
    let svg = std::fs::read_to_string(out.join("plots/learning_curve_demo_m.svg")).unwrap();
    assert!(svg.contains("demonstrated path length (m)"), "the axis is labelled in its unit");
    let before = files(&out);
    std::fs::remove_file(out.join("summary.md")).unwrap();
    std::fs::remove_file(out.join("plots/learning_curve_demo_cells.png")).unwrap();
    let (code, _, err) = run(&["report", &s(&out)], None);
    assert_eq!(code, 0, "{err}");
    assert!(files(&out) == before, "the report is rebuilt from metrics.csv and the manifest");
    // without an effort axis the run writes no demo_m rows
    let plain = d.path().join("plain");
    let (code, _, err) = run(&["run", &write_config(d.path(), "plain.toml", BASE), "--out", &s(&plain), "-q"], None);
    assert_eq!(code, 0, "{err}");
    assert!(!std::fs::read_to_string(plain.join("metrics.csv")).unwrap().contains("demo_m"));
}
