//! Interrupted runs: `--resume` continues from the finished units and writes
//! exactly what an uninterrupted run writes. The kill is simulated by the
//! run folder's test hook (`ALFD_TEST_KILL_AFTER_UNITS`): the process exits
//! without unwinding right after saving that many units, as `kill -9` would
//! leave it.

use crate::util::{TINY_NAV, files, outcome, root, tiny_subsets, write_config};
use alfd_framework::output::{KILL_AFTER_UNITS, KILLED_EXIT_CODE};
use std::path::Path;
use std::process::Command;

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

/// `alfd report OUT --interim --out INTERIM --force`, then checks the
/// interim metrics.csv holds exactly the reference rows of the sizes whose
/// subset units are all on disk for every arm (the reference's own order),
/// and that the summary says it is an interim report. Returns those sizes.
fn check_interim(out: &Path, partial: &Path, interim: &Path, reference: &Path) -> Vec<usize> {
    let o = Command::new(env!("CARGO_BIN_EXE_alfd"))
        .args(["report", &out.to_string_lossy(), "--interim", "--force", "--out", &interim.to_string_lossy()])
        .output()
        .expect("the alfd binary runs");
    let (code, stdout, err) = outcome(&o);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.starts_with("# tiny_subsets (interim)\n"), "{stdout}");
    assert!(stdout.contains("**Interim report**") && stdout.contains("interrupted"), "{stdout}");
    // 3 arms and 15 subset fits in all
    let units = format!("{} of 18 units finished", saved_units(partial));
    assert!(stdout.contains(&units), "{units}: {stdout}");
    // tiny_subsets: expert and novelty have 4 examples, qbb 4 (2 seeded + 2)
    let units = partial.join(".checkpoint/units/rep0/subsets");
    let complete: Vec<usize> = [2usize, 3, 4]
        .into_iter()
        .filter(|&n| {
            let draws = if n == 4 { 1 } else { 2 };
            ["expert", "novelty", "qbb"]
                .iter()
                .all(|arm| (0..draws).all(|r| units.join(format!("{arm}/n{n}-r{r}.json")).exists()))
        })
        .collect();
    let listed = if complete.is_empty() {
        "none yet".to_string()
    } else {
        complete.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")
    };
    assert!(stdout.contains(&format!("sizes finished for every arm: {listed}")), "{stdout}");
    let csv = |dir: &Path| std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    let (reference_csv, interim_csv) = (csv(reference), csv(interim));
    let header = reference_csv.lines().next().unwrap();
    let examples = header.split(',').position(|c| c == "examples").expect("an examples column");
    let expected: Vec<&str> = std::iter::once(header)
        .chain(reference_csv.lines().skip(1).filter(|l| {
            let n: usize = l.split(',').nth(examples).unwrap().parse().unwrap();
            complete.contains(&n)
        }))
        .collect();
    assert_eq!(interim_csv.lines().collect::<Vec<_>>(), expected);
    complete
}

/// Files under the partial folder's saved units.
fn saved_units(partial: &Path) -> usize {
    let units = partial.join(".checkpoint/units");
    if units.exists() { files(&units).len() } else { 0 }
}

#[test]
fn an_interrupted_subsets_run_resumes_to_the_same_files() {
    let d = tempfile::tempdir().unwrap();
    // A tiny subsets design with an arm seeded from another: 3 arm units, then
    // 2 + 2 + 1 subset units per arm of 4 examples (the full size is fitted
    // once); two threads, so that at most two subset fits are in flight at a kill.
    let cfg = write_config(d.path(), "tiny_subsets.toml", &tiny_subsets("tiny_subsets", 9, 1, 2));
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
    // subset fits start size by size (each draw for every arm): with two
    // threads the first two finished are among the first three started,
    // all of the smallest size
    let subsets = partial.join(".checkpoint/units/rep0/subsets");
    let first: Vec<String> = files(&subsets).into_iter().map(|(name, _)| name).collect();
    assert_eq!(first.len(), 2, "{first:?}");
    assert!(first.iter().all(|f| f.ends_with("n2-r0.json")), "{first:?}");

    // a plain rerun is told what to do, and touches nothing
    let (code, _, err) = run(&cfg, &out, &["-q"], None);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--resume") && err.contains("5 finished units"), "{err}");
    // another configuration is not resumed, and the units are kept
    let (code, _, err) = run(&cfg, &out, &["-q", "--resume", "--set", "learner.iterations=6"], None);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cannot resume") && err.contains("\"iterations\""), "{err}");
    assert_eq!(saved_units(&partial), 5);

    // interim reports show the finished sizes with the reference's numbers
    let interim = d.path().join("interim");
    check_interim(&out, &partial, &interim, &reference);
    let (code, _, err) = run(&cfg, &out, &["--resume", "-q"], Some(9));
    assert_eq!(code, KILLED_EXIT_CODE, "{err}");
    assert_eq!(saved_units(&partial), 14);
    check_interim(&out, &partial, &interim, &reference);

    // resumed (and killed once more on the way): the reference, byte for byte
    let (code, _, err) = run(&cfg, &out, &["--resume", "-q"], Some(3));
    assert_eq!(code, KILLED_EXIT_CODE, "{err}");
    assert_eq!(saved_units(&partial), 17);
    let complete = check_interim(&out, &partial, &interim, &reference);
    assert!(complete.len() >= 2, "one unit missing leaves two sizes finished for every arm: {complete:?}");
    // the interim summary can test every metric, like `report` on a finished run
    let o = Command::new(env!("CARGO_BIN_EXE_alfd"))
        .args(["report", &out.to_string_lossy(), "--interim", "--force", "--out", &interim.to_string_lossy()])
        .args(["--compare", "all"])
        .output()
        .expect("the alfd binary runs");
    let (code, stdout, err) = outcome(&o);
    assert_eq!(code, 0, "{err}");
    assert_eq!(stdout.matches("## Paired comparisons of ").count(), 4, "{stdout}");
    assert_eq!(saved_units(&partial), 17, "an interim report writes nothing into the partial folder");
    // what an archive of the partial folder may leave out, to be moved to
    // another machine: the lock, and the scene maps every start rewrites
    std::fs::remove_file(partial.join(".checkpoint/lock")).unwrap();
    let scene: Vec<_> = std::fs::read_dir(partial.join("maps/rep0"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    assert!(!scene.is_empty());
    scene.iter().for_each(|p| std::fs::remove_file(p).unwrap());
    let (code, stdout, err) = run(&cfg, &out, &["--resume"], None);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("resumed: 17 finished units"), "{err}");
    assert!(stdout.contains("## "), "the summary is printed: {stdout}");
    assert!(!partial.exists() && !out.join(".checkpoint").exists());
    // nothing unfinished is left to report on
    let o = Command::new(env!("CARGO_BIN_EXE_alfd"))
        .args(["report", &out.to_string_lossy(), "--interim"])
        .output()
        .expect("the alfd binary runs");
    let (code, _, err) = outcome(&o);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no unfinished run of"), "{err}");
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

    // interim reports are per member: the suite names the way, its member reports
    let report = |dir: &Path| {
        let o = Command::new(env!("CARGO_BIN_EXE_alfd"))
            .args(["report", &dir.to_string_lossy(), "--interim", "--out"])
            .arg(d.path().join("interim"))
            .arg("--force")
            .output()
            .expect("the alfd binary runs");
        outcome(&o)
    };
    let (code, _, err) = report(&out);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is a suite") && err.contains("MEMBER --interim"), "{err}");
    let (code, stdout, err) = report(&partial.join("second"));
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("1 of 4 units finished"), "{stdout}");

    let (code, _, err) = run(&cfg, &out, &["--resume", "-q"], None);
    assert_eq!(code, 0, "{err}");
    assert!(!partial.exists());
    assert!(files(&out) == files(&reference), "the resumed suite folder differs from the uninterrupted one");
}
