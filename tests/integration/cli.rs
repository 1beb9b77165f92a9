//! The command line: exit codes and messages.

use crate::util::{TINY_NAV, alfd, outcome, write_config};

#[test]
fn unknown_kind_lists_registered_kinds() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", &TINY_NAV.replace("kind = \"random\"", "kind = \"randon\""));
    let (code, _, err) = outcome(&alfd(&["validate", &cfg]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("arms[0].strategy"), "{err}");
    assert!(err.contains("randon"), "{err}");
    assert!(err.contains("random") && err.contains("expert-choice"), "must list registered kinds: {err}");
}

#[test]
fn unknown_key_is_named() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", &TINY_NAV.replace("size = 64", "size = 64\nsizee = 3"));
    let (code, _, err) = outcome(&alfd(&["validate", &cfg]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("world") && err.contains("sizee"), "{err}");
    let cfg = write_config(d.path(), "d.toml", &format!("repetitons = 2\n{TINY_NAV}"));
    let (code, _, err) = outcome(&alfd(&["validate", &cfg]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("repetitons"), "{err}");
}

#[test]
fn out_of_range_value_names_the_key() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    let (code, _, err) = outcome(&alfd(&["validate", &cfg, "--set", "world.size=0"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("world.size"), "{err}");
    let (code, _, err) = outcome(&alfd(&["validate", &cfg, "--set", "repetitions=0"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("repetitions"), "{err}");
}

#[test]
fn validate_prints_resolved_defaults() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    let (code, out, err) = outcome(&alfd(&["validate", &cfg]));
    assert_eq!(code, 0, "{err}");
    // defaults the config did not give are filled in
    assert!(out.contains("[oracle]") && out.contains("optimal-expert"), "{out}");
    assert!(out.contains("[planner]"), "{out}");
}

#[test]
fn usage_errors_exit_2() {
    let (code, _, _) = outcome(&alfd(&["run"]));
    assert_eq!(code, 2);
    let (code, _, err) = outcome(&alfd(&["run", "does/not/exist.toml"]));
    assert_eq!(code, 2, "{err}");
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    let (code, _, err) = outcome(&alfd(&["run", &cfg, "--set", "no_equals_sign"]));
    assert_eq!(code, 2, "{err}");
}

#[test]
fn existing_run_folder_needs_force() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    let out = d.path().join("run");
    std::fs::create_dir_all(&out).unwrap();
    let (code, _, err) = outcome(&alfd(&["run", &cfg, "-q", "--out", out.to_str().unwrap(), "--set", "repetitions=1"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--force"), "{err}");
}

#[test]
fn data_error_names_file_and_position() {
    // A raster world whose feature file holds a NaN at row 2, column 3, band 1.
    let d = tempfile::tempdir().unwrap();
    let (rows, cols, bands) = (8usize, 9usize, 2usize);
    let mut values = vec![0.5f32; rows * cols * bands];
    values[(2 * cols + 3) * bands + 1] = f32::NAN;
    let header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({rows}, {cols}, {bands}), }}");
    let mut h = header.into_bytes();
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(b' ');
    }
    h.push(b'\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(h.len() as u16).to_le_bytes());
    bytes.extend_from_slice(&h);
    for v in &values {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    let npy = d.path().join("features.npy");
    std::fs::write(&npy, bytes).unwrap();
    let cfg = TINY_NAV.replace(
        "kind = \"synthetic-terrain\"\nsize = 64",
        &format!("kind = \"raster\"\nfeatures = {:?}", npy.to_str().unwrap()),
    );
    let cfg = write_config(d.path(), "c.toml", &cfg);
    let out = d.path().join("run");
    let (code, _, err) = outcome(&alfd(&["run", &cfg, "-q", "--out", out.to_str().unwrap()]));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("features.npy"), "{err}");
    assert!(err.contains("row 3") || err.contains("row 2"), "names the row: {err}");
    assert!(!out.exists(), "no half-written run folder");
}

#[test]
fn compare_selects_the_tested_metrics_and_names_unknown_ones() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    let sections = |s: &str| s.matches("## Paired comparisons of ").count();

    // a word that is not allowed: named with what is
    let (code, _, err) = outcome(&alfd(&["validate", &cfg, "--set", "output.compare=sometimes"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("output.compare") && err.contains("sometimes") && err.contains("\"all\""), "{err}");

    // an unknown metric: refused once the world is built, before any fit, nothing left behind
    let bad = d.path().join("bad");
    let (code, _, err) = outcome(&alfd(&[
        "run",
        &cfg,
        "-q",
        "--out",
        bad.to_str().unwrap(),
        "--set",
        r#"output.compare=["regret_mean", "regrets"]"#,
    ]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("output.compare") && err.contains("\"regrets\""), "{err}");
    assert!(err.contains("cost_ratio_mean") && err.contains("path_agreement"), "lists the metrics: {err}");
    assert!(!bad.exists(), "no half-written run folder");
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1, "only the config is left");

    // default: the primary metric only
    let run = d.path().join("run");
    let (code, _, err) = outcome(&alfd(&["run", &cfg, "-q", "--out", run.to_str().unwrap()]));
    assert_eq!(code, 0, "{err}");
    let summary = std::fs::read_to_string(run.join("summary.md")).unwrap();
    assert_eq!(sections(&summary), 1, "{summary}");
    assert!(summary.contains("## Paired comparisons of cost_ratio_mean"), "{summary}");
    assert!(!summary.contains("not across the"), "{summary}");

    // `report --compare all` tests every metric; the manifest keeps the run's choice
    let (code, all, err) = outcome(&alfd(&["report", run.to_str().unwrap(), "--compare", "all"]));
    assert_eq!(code, 0, "{err}");
    assert_eq!(sections(&all), 4, "{all}");
    assert!(all.contains("## Paired comparisons of regret_mean"), "{all}");
    assert!(all.contains("not across the 4 metrics compared"), "{all}");
    assert!(all.contains("| t-test p | Holm p |"), "{all}");
    assert_eq!(std::fs::read_to_string(run.join("summary.md")).unwrap().trim_end(), all.trim_end());
    let (code, again, err) = outcome(&alfd(&["report", run.to_str().unwrap()]));
    assert_eq!(code, 0, "{err}");
    assert_eq!(again.trim_end(), summary.trim_end(), "a plain report is the run's own summary again");

    // a list, in its order; a misspelt name is refused and nothing is rewritten
    let (code, two, err) =
        outcome(&alfd(&["report", run.to_str().unwrap(), "--compare", "path_agreement,cost_ratio_mean"]));
    assert_eq!(code, 0, "{err}");
    assert_eq!(sections(&two), 2, "{two}");
    assert!(two.find("of path_agreement").unwrap() < two.find("of cost_ratio_mean\n").unwrap(), "{two}");
    let (code, _, err) = outcome(&alfd(&["report", run.to_str().unwrap(), "--compare", "regret"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--compare") && err.contains("\"regret\"") && err.contains("regret_mean"), "{err}");
    assert_eq!(std::fs::read_to_string(run.join("summary.md")).unwrap().trim_end(), two.trim_end());

    // `output.compare = "all"` in the config gives the same summary as the report
    let run_all = d.path().join("run-all");
    let (code, _, err) =
        outcome(&alfd(&["run", &cfg, "-q", "--out", run_all.to_str().unwrap(), "--set", "output.compare=\"all\""]));
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(run_all.join("summary.md")).unwrap().trim_end(), all.trim_end());
}

#[test]
fn completions_cover_every_subcommand() {
    let (code, bash, err) = outcome(&alfd(&["completions", "bash"]));
    assert_eq!(code, 0, "{err}");
    assert!(bash.contains("complete") && bash.contains("alfd"), "{bash}");
    for sub in ["run", "validate", "plugins", "report", "completions"] {
        assert!(bash.contains(sub), "bash completions lack `{sub}`");
    }
    // flags of the subcommands are completed too
    assert!(bash.contains("--resume") && bash.contains("--interim"), "{bash}");
    for shell in ["zsh", "fish"] {
        let (code, script, err) = outcome(&alfd(&["completions", shell]));
        assert_eq!(code, 0, "{shell}: {err}");
        assert!(
            script.contains("validate") && script.contains("scale") && script.contains("resume"),
            "{shell}: {script}"
        );
    }
    let (code, _, err) = outcome(&alfd(&["completions", "tcsh"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("tcsh") && err.contains("bash"), "{err}");
}
