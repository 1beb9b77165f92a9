//! Issue 15: a user's files are never lost, bad input never panics or hangs.
//! Every deleting case runs the binary inside a temporary sandbox folder
//! (its working directory and `$HOME`), never anywhere else.

use crate::util::{TINY_NAV, files, outcome, write_config};
use alfd_framework::output::FAIL_AFTER_UNITS;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs `alfd ARGS` with working directory and `$HOME` both `sandbox`.
fn alfd_in(sandbox: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_alfd"))
        .args(args)
        .current_dir(sandbox)
        .env("HOME", sandbox)
        .env_remove(FAIL_AFTER_UNITS)
        .output()
        .expect("the alfd binary runs")
}

/// A sandbox holding a user's files: `thesis.tex` and `notes/draft.md`.
fn user_files(dir: &Path) {
    std::fs::write(dir.join("thesis.tex"), "chapter 1").unwrap();
    std::fs::create_dir_all(dir.join("notes")).unwrap();
    std::fs::write(dir.join("notes/draft.md"), "draft").unwrap();
}

fn assert_user_files(dir: &Path) {
    assert_eq!(std::fs::read_to_string(dir.join("thesis.tex")).unwrap(), "chapter 1");
    assert_eq!(std::fs::read_to_string(dir.join("notes/draft.md")).unwrap(), "draft");
}

#[test]
fn issue_15_force_dot_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let work = d.path().join("work");
    std::fs::create_dir(&work).unwrap();
    user_files(&work);
    let cfg = write_config(&work, "c.toml", TINY_NAV);
    for out in [".", "./", "notes/..", "notes/."] {
        let (code, _, err) = outcome(&alfd_in(&work, &["run", &cfg, "-q", "--out", out, "--force"]));
        assert_eq!(code, 2, "--out {out}: {err}");
        assert!(err.contains("--out") && err.contains(out.trim_end_matches('/')), "--out {out}: {err}");
        assert_user_files(&work);
    }
}

#[test]
fn issue_15_force_dotdot_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let work = d.path().join("work");
    std::fs::create_dir(&work).unwrap();
    user_files(d.path());
    user_files(&work);
    let cfg = write_config(&work, "c.toml", TINY_NAV);
    for out in ["..", "../", "notes/../..", "/"] {
        let (code, _, err) = outcome(&alfd_in(&work, &["run", &cfg, "-q", "--out", out, "--force"]));
        assert_eq!(code, 2, "--out {out}: {err}");
        assert!(err.contains("not a folder name"), "--out {out}: {err}");
    }
    assert_user_files(d.path());
    assert_user_files(&work);
}

#[test]
fn issue_15_force_refuses_the_working_directory_its_ancestors_and_home() {
    let d = tempfile::tempdir().unwrap();
    let work = d.path().join("home/work");
    std::fs::create_dir_all(&work).unwrap();
    user_files(&work);
    let cfg = write_config(&work, "c.toml", TINY_NAV);
    // the same folders by absolute paths, which end in a plain name
    let sandbox = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_alfd"))
            .args(args)
            .current_dir(&work)
            .env("HOME", d.path().join("home"))
            .output()
            .unwrap();
        outcome(&o)
    };
    for (out, why) in
        [(work.clone(), "working directory"), (d.path().join("home"), "working directory or one of its ancestors")]
    {
        let (code, _, err) = sandbox(&["run", &cfg, "-q", "--out", out.to_str().unwrap(), "--force"]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(why), "{err}");
    }
    // $HOME itself, from elsewhere
    let elsewhere = d.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    let home = d.path().join("home");
    let o = Command::new(env!("CARGO_BIN_EXE_alfd"))
        .args(["run", &cfg, "-q", "--out", home.to_str().unwrap(), "--force"])
        .current_dir(&elsewhere)
        .env("HOME", &home)
        .output()
        .unwrap();
    let (code, _, err) = outcome(&o);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("home folder"), "{err}");
    assert_user_files(&work);
}

#[test]
fn issue_15_force_refuses_a_folder_alfd_did_not_write() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    let thesis = d.path().join("thesis");
    std::fs::create_dir(&thesis).unwrap();
    user_files(&thesis);
    // a stray manifest.json that is not alfd's does not make it a run folder
    std::fs::write(thesis.join("manifest.json"), "{\"name\": \"mine\"}").unwrap();
    let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--out", "thesis", "--force"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is not a run folder alfd wrote"), "{err}");
    assert_user_files(&thesis);
    // a regular file is not one either
    std::fs::write(d.path().join("paper.pdf"), "pdf").unwrap();
    let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--out", "paper.pdf", "--force"]));
    assert_eq!(code, 2, "{err}");
    assert_eq!(std::fs::read_to_string(d.path().join("paper.pdf")).unwrap(), "pdf");
    // nothing was left behind by the refused runs
    assert!(!d.path().join(".thesis.partial").exists() && !d.path().join(".paper.pdf.partial").exists());
    // a run folder alfd wrote is replaced
    let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--out", "run"]));
    assert_eq!(code, 0, "{err}");
    std::fs::write(d.path().join("run/old.txt"), "old").unwrap();
    let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--out", "run", "--force"]));
    assert_eq!(code, 0, "{err}");
    assert!(d.path().join("run/metrics.csv").is_file() && !d.path().join("run/old.txt").exists());
}

#[test]
fn issue_15_experiment_name_must_be_one_folder() {
    let d = tempfile::tempdir().unwrap();
    let runs = d.path().join("runs");
    std::fs::create_dir(&runs).unwrap();
    user_files(&runs);
    user_files(d.path());
    for name in [".", "..", "../x", "/tmp/x", "a/b", "", " "] {
        let text = TINY_NAV.replace("name = \"tiny\"", &format!("name = {name:?}"));
        let cfg = write_config(d.path(), "c.toml", &text);
        let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--force"]));
        if name.is_empty() {
            // no name: the file's stem, "c"
            assert_eq!(code, 0, "{err}");
            assert!(runs.join("c/metrics.csv").is_file());
            continue;
        }
        assert_eq!(code, 2, "name {name:?}: {err}");
        assert!(err.starts_with("error: name: must be a non-empty name of letters"), "{err}");
        assert!(err.contains(&format!("got {name:?}")), "{err}");
        // --set and suites are checked the same way
        let cfg = write_config(d.path(), "c.toml", TINY_NAV);
        let set = format!("name={name:?}");
        let (code, _, err) = outcome(&alfd_in(d.path(), &["validate", &cfg, "--set", &set]));
        assert_eq!(code, 2, "--set {set}: {err}");
        let suite =
            format!("{}\n[[suite]]\nname = \"m\"\n", TINY_NAV.replace("name = \"tiny\"", &format!("name = {name:?}")));
        let cfg = write_config(d.path(), "s.toml", &suite);
        let (code, _, err) = outcome(&alfd_in(d.path(), &["validate", &cfg]));
        assert_eq!(code, 2, "suite name {name:?}: {err}");
        assert!(err.contains("name: must be"), "{err}");
    }
    // a file stem that is no folder name needs an explicit name
    let cfg = write_config(d.path(), "..toml", &TINY_NAV.replace("name = \"tiny\"\n", ""));
    let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--force"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("name: must be given when the file name is not a folder name"), "{err}");
    assert_user_files(&runs);
    assert_user_files(d.path());
}

#[test]
fn issue_15_a_run_failing_midway_keeps_its_finished_units_for_resume() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    let reference = d.path().join("reference");
    let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--out", "reference"]));
    assert_eq!(code, 0, "{err}");
    // the disk "fills up" after 2 of the 4 arm units (2 repetitions x 2 arms)
    let o = Command::new(env!("CARGO_BIN_EXE_alfd"))
        .args(["run", &cfg, "-q", "--out", "run", "--set", "threads=1"])
        .current_dir(d.path())
        .env("HOME", d.path())
        .env(FAIL_AFTER_UNITS, "2")
        .output()
        .unwrap();
    let (code, _, err) = outcome(&o);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    let partial = d.path().join(".run.partial");
    assert!(err.contains("2 finished units") && err.contains("--resume"), "{err}");
    assert!(err.contains(&partial.file_name().unwrap().to_string_lossy().into_owned()), "{err}");
    assert_eq!(files(&partial.join(".checkpoint/units")).len(), 2, "the finished units stay");
    assert!(!partial.join(".checkpoint/lock").exists(), "no lock of a finished process");
    // started again without --resume: told both ways out, nothing touched
    let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--out", "run"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--resume") && err.contains("2 finished units kept"), "{err}");
    // --resume continues and writes what the uninterrupted run wrote
    let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--out", "run", "--resume"]));
    assert_eq!(code, 0, "{err}");
    assert!(!partial.exists());
    let (a, b) = (files(&reference), files(&d.path().join("run")));
    let names = |f: &[(String, Vec<u8>)]| f.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(&a), names(&b));
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        if name != "manifest.json" {
            assert!(x == y, "{name} differs after the resumed run");
        }
    }
}

#[test]
fn issue_15_a_suite_failing_midway_keeps_its_finished_members_for_resume() {
    let d = tempfile::tempdir().unwrap();
    let bad = d.path().join("bad.npy");
    std::fs::write(&bad, b"not a numpy file").unwrap();
    let suite = format!(
        "{TINY_NAV}\n[[suite]]\nname = \"ok\"\n\n[[suite]]\nname = \"broken\"\n\
         world = {{ kind = \"raster\", features = \"{0}\", true_cost = \"{0}\" }}\n\
         oracle = {{ kind = \"optimal-expert\", source = \"raster\" }}\n",
        bad.display()
    );
    let cfg = write_config(d.path(), "suite.toml", &suite);
    let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--out", "suite"]));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("bad.npy"), "the error names the file: {err}");
    assert!(err.contains("--resume"), "{err}");
    assert!(!d.path().join("suite").exists(), "no suite folder before every member finished");
    assert!(d.path().join(".suite.partial/ok/metrics.csv").is_file(), "the finished member stays");
}

#[test]
fn issue_15_closed_pipe_exits_quietly() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    let run = write_config(d.path(), "r.toml", TINY_NAV);
    let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &run, "-q", "--out", "r"]));
    assert_eq!(code, 0, "{err}");
    for args in [vec!["plugins"], vec!["plugins", "--markdown"], vec!["validate", &cfg], vec!["report", "r"]] {
        // the reader is gone before alfd writes anything
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let o = Command::new(env!("CARGO_BIN_EXE_alfd"))
            .args(&args)
            .current_dir(d.path())
            .stdout(Stdio::from(writer))
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: {err}");
    }
}

#[test]
fn issue_15_full_stdout_is_a_clear_error() {
    if !Path::new("/dev/full").exists() {
        return; // Linux only
    }
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--out", "r"]));
    assert_eq!(code, 0, "{err}");
    for args in [vec!["plugins"], vec!["validate", &cfg], vec!["report", "r"]] {
        let o = Command::new(env!("CARGO_BIN_EXE_alfd"))
            .args(&args)
            .current_dir(d.path())
            .stdout(std::fs::File::options().write(true).open("/dev/full").unwrap())
            .output()
            .unwrap();
        let (code, _, err) = outcome(&o);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.starts_with("error: standard output: ") && err.contains("No space left"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn issue_15_a_fifo_config_is_refused_at_once() {
    let d = tempfile::tempdir().unwrap();
    let fifo = d.path().join("c.toml");
    match Command::new("mkfifo").arg(&fifo).status() {
        Ok(s) if s.success() => {}
        _ => return, // no mkfifo on this system
    }
    for args in [vec!["validate", "c.toml"], vec!["run", "c.toml", "-q"]] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_alfd"))
            .args(&args)
            .current_dir(d.path())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let started = Instant::now();
        while child.try_wait().unwrap().is_none() {
            if started.elapsed() > Duration::from_secs(20) {
                child.kill().unwrap();
                panic!("{args:?} blocks on a FIFO");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let o = child.wait_with_output().unwrap();
        let (code, _, err) = outcome(&o);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("c.toml") && err.contains("not a regular file"), "{err}");
    }
    // a folder is refused too
    let (code, _, err) = outcome(&alfd_in(d.path(), &["validate", "."]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("it is a folder"), "{err}");
}

#[test]
fn issue_15_negative_seed_names_seed() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    for seed in ["-1", "1.5", "x", "18446744073709551616"] {
        let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--seed", seed]));
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("--seed") && err.contains(seed), "{err}");
        assert!(err.contains("must be a whole number from 0 to 18446744073709551615"), "{err}");
    }
    assert!(!d.path().join("runs").exists());
}

#[test]
fn issue_15_maps_none_writes_no_maps() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    let (code, _, err) =
        outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--out", "r", "--set", "output.maps=\"none\""]));
    assert_eq!(code, 0, "{err}");
    let out = d.path().join("r");
    assert!(out.join("metrics.csv").is_file());
    assert!(!out.join("maps").exists(), "maps = \"none\" wrote {:?}", files(&out.join("maps")));
    // the default still draws them
    let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--out", "f"]));
    assert_eq!(code, 0, "{err}");
    assert!(!files(&d.path().join("f/maps")).is_empty());
}

#[test]
fn issue_15_report_refuses_a_metrics_csv_that_does_not_match_the_manifest() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    let (code, _, err) = outcome(&alfd_in(d.path(), &["run", &cfg, "-q", "--out", "r"]));
    assert_eq!(code, 0, "{err}");
    let csv = d.path().join("r/metrics.csv");
    let original = std::fs::read_to_string(&csv).unwrap();
    let summary = std::fs::read(d.path().join("r/summary.md")).unwrap();
    let lines: Vec<&str> = original.lines().collect();
    let first = lines[1];
    let n = lines.len(); // the 1-based line number of the last row
    let with = |extra: &str| format!("{original}{extra}\n");
    let replace_field = |k: usize, v: &str| {
        let mut f: Vec<&str> = first.split(',').collect();
        f[k] = v;
        f.join(",")
    };
    let cases = [
        (with(first), format!("row {}, column metric: a second row", n + 1)),
        (with(&replace_field(1, "999999999999")), format!("row {}, column repetition", n + 1)),
        (with(&replace_field(2, "7")), format!("row {}, column round: round 7 is not a round of arm", n + 1)),
        (with(&replace_field(4, "made_up")), format!("row {}, column metric: metric \"made_up\"", n + 1)),
        (with(&replace_field(0, "ghost")), format!("row {}, column arm: arm \"ghost\"", n + 1)),
        (String::new(), "metrics.csv: empty".to_string()),
        (format!("{}\n", lines[0]), "metrics.csv: no measurements".to_string()),
    ];
    for (text, message) in cases {
        std::fs::write(&csv, &text).unwrap();
        let (code, _, err) = outcome(&alfd_in(d.path(), &["report", "r"]));
        assert_eq!(code, 1, "{message}: {err}");
        assert!(err.contains("metrics.csv") && err.contains(&message), "{message}: {err}");
        assert_eq!(std::fs::read(d.path().join("r/summary.md")).unwrap(), summary, "{message}: summary.md changed");
    }
    // restored, it reports byte for byte as the run wrote it
    std::fs::write(&csv, &original).unwrap();
    let (code, _, err) = outcome(&alfd_in(d.path(), &["report", "r"]));
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read(d.path().join("r/summary.md")).unwrap(), summary);
}
