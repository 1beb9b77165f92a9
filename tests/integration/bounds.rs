//! Issue 15, resource bounds: counts that used to abort, hang or never finish
//! are config errors naming the key before anything runs; messages name the
//! key inside plugin tables; recorded data is checked; shipped configs pass.

use crate::util::{TINY_NAV, alfd, outcome, root, write_config};
use std::time::{Duration, Instant};

/// `alfd validate` with `sets` on `cfg`: exit code and stderr.
fn validate(cfg: &str, sets: &[&str]) -> (i32, String) {
    let mut args = vec!["validate", cfg];
    for s in sets {
        args.extend(["--set", s]);
    }
    let (code, _, err) = outcome(&alfd(&args));
    (code, err)
}

fn refused(cfg: &str, set: &str, key: &str) {
    let start = Instant::now();
    let (code, err) = validate(cfg, &[set]);
    assert_eq!(code, 2, "--set {set}: {err}");
    assert!(err.contains(&format!("{key}: ")), "--set {set} must name {key}: {err}");
    assert!(start.elapsed() < Duration::from_secs(30), "--set {set} took {:?}", start.elapsed());
}

#[test]
fn issue_15_huge_batch_is_a_config_error() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    refused(&cfg, "arms[0].batch=1000000000000", "arms[0].batch");
    refused(&cfg, "seed_set.size=1000000000", "seed_set.size");
    // `run` refuses before it creates anything
    let out = d.path().join("run");
    let (code, _, err) =
        outcome(&alfd(&["run", &cfg, "--out", &out.to_string_lossy(), "-q", "--set", "arms[1].batch=1000000000000"]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("arms[1].batch"), "{err}");
    assert!(!out.exists(), "nothing is written for a refused config");
}

#[test]
fn issue_15_huge_plugin_counts_are_config_errors() {
    let cfg = root().join("configs/quickstart.toml").to_string_lossy().into_owned();
    refused(&cfg, "arms[2].strategy.candidates=1000000000000", "arms[2].strategy.candidates");
    refused(&cfg, "arms[3].strategy.bags=100000000", "arms[3].strategy.bags");
    refused(&cfg, "learner.iterations=1000000000", "learner.iterations");
    refused(&cfg, "arms[2].strategy.density.dims=1000000000", "arms[2].strategy.density.dims");
    refused(&cfg, "evaluation.validation_pairs=1000000000", "evaluation.validation_pairs");
}

#[test]
fn issue_15_unbounded_counts_are_config_errors() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    refused(&cfg, "repetitions=1000000000000", "repetitions");
    refused(&cfg, "arms[0].rounds=1000000000", "arms[0].rounds");
    refused(&cfg, "threads=100000", "threads");
    // each count within bounds, the run's work not
    let (code, err) = validate(&cfg, &["repetitions=10000", "arms[0].rounds=10000", "arms[0].batch=100"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("an estimated 10000080000 answered queries"), "{err}");
}

#[test]
fn issue_15_type_error_in_a_plugin_table_names_the_key() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "c.toml", TINY_NAV);
    let (code, err) = validate(&cfg, &["learner.iterations=[1, 2]"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("learner.iterations: invalid type"), "{err}");
    let (code, err) = validate(&cfg, &["arms[1].strategy.landmarks=\"many\""]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("arms[1].strategy.landmarks: invalid type"), "{err}");
}

#[test]
fn issue_15_density_error_names_the_key() {
    // 512 clusters on 10 random map cells cannot fit: the run fails naming the table
    let d = tempfile::tempdir().unwrap();
    let text = TINY_NAV.replace(
        "[arms.strategy]\nkind = \"random\"",
        "[arms.strategy]\nkind = \"novelty\"\ncandidates = 10\nstarts = 2\nseed_cells = 10\nmax_fit_vectors = 10\n\
         density = { kind = \"pca-kmeans\", clusters = 512, fit_sample = 0 }",
    );
    let cfg = write_config(d.path(), "c.toml", &text);
    let out = d.path().join("run");
    let (code, _, err) = outcome(&alfd(&[
        "run",
        &cfg,
        "--out",
        &out.to_string_lossy(),
        "-q",
        "--set",
        "repetitions=1",
        "--set",
        "seed_set.size=0",
    ]));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("arms[0].strategy.density: pca-kmeans: clusters = 512"), "{err}");
    assert!(err.contains("fitted on"), "{err}");
}

#[test]
fn issue_15_one_cell_raster_is_a_data_error_not_a_hang() {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("one.npy");
    alfd::framework::npy::write_f32(&f, &[1, 1, 3], &[0.1, 0.2, 0.3]).unwrap();
    let c = d.path().join("cost.npy");
    alfd::framework::npy::write_f64(&c, &[1, 1], &[1.0]).unwrap();
    let text = format!(
        "name = \"one\"\nseed = 1\n[world]\nkind = \"raster\"\nfeatures = {:?}\ntrue_cost = {:?}\n\
         [evaluation]\nkind = \"navigation-metrics\"\nvalidation_pairs = 2\n[learner]\nkind = \"learch\"\n\
         iterations = 2\n[seed_set]\nsize = 1\n[[arms]]\nname = \"random\"\nrounds = 1\nbatch = 1\n",
        f.to_string_lossy(),
        c.to_string_lossy()
    );
    let cfg = write_config(d.path(), "c.toml", &text);
    let out = d.path().join("run");
    let start = Instant::now();
    let (code, _, err) = outcome(&alfd(&["run", &cfg, "--out", &out.to_string_lossy(), "-q"]));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("one.npy") && err.contains("at least 2 cells"), "{err}");
    assert!(start.elapsed() < Duration::from_secs(30));
}

/// The recorded handwriting config, its files copied to `dir` (one value
/// replaced by `cell` when given).
fn recorded_copy(dir: &std::path::Path, cell: Option<&str>) -> String {
    let data = root().join("configs/data/recorded_handwriting");
    let mut text = std::fs::read_to_string(root().join("configs/skill_recorded_handwriting.toml")).unwrap();
    for name in ["demo1.csv", "demo2.csv", "demo3.csv", "demo4.csv", "reference.csv"] {
        let mut csv = std::fs::read_to_string(data.join(name)).unwrap();
        if let (Some(cell), "demo2.csv") = (cell, name) {
            // row 3 (the second sample), column 2 (x)
            let mut lines: Vec<String> = csv.lines().map(String::from).collect();
            let mut fields: Vec<String> = lines[2].split(',').map(String::from).collect();
            fields[1] = cell.into();
            lines[2] = fields.join(",");
            csv = lines.join("\n") + "\n";
        }
        std::fs::write(dir.join(name), csv).unwrap();
        text = text.replace(&format!("configs/data/recorded_handwriting/{name}"), &dir.join(name).to_string_lossy());
    }
    write_config(dir, "rec.toml", &text)
}

#[test]
fn issue_15_recorded_target_instance_past_the_files_is_a_config_error() {
    let d = tempfile::tempdir().unwrap();
    let cfg = recorded_copy(d.path(), None);
    let (code, err) = validate(&cfg, &["world.target_instance=9"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("world.target_instance: ") && err.contains("demonstration files, 4"), "{err}");
    assert_eq!(validate(&cfg, &["world.target_instance=3"]).0, 0);
}

#[test]
fn issue_15_recorded_zero_demonstrations_is_a_config_error() {
    let d = tempfile::tempdir().unwrap();
    let cfg = recorded_copy(d.path(), None);
    let (code, err) = validate(&cfg, &["seed_set.size=0"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("seed_set.size: ") && err.contains("ask nothing"), "{err}");
}

#[test]
fn issue_15_recorded_huge_value_is_a_data_error() {
    let d = tempfile::tempdir().unwrap();
    let cfg = recorded_copy(d.path(), Some("1e308"));
    let out = d.path().join("run");
    let (code, _, err) = outcome(&alfd(&["run", &cfg, "--out", &out.to_string_lossy(), "-q"]));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("demo2.csv: row 3, column 2 (x)") && err.contains("1e308"), "{err}");
}

#[test]
fn issue_15_bounds_accept_every_shipped_config_at_every_scale() {
    let mut stack = vec![root().join("configs")];
    let mut checked = 0;
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().is_none_or(|x| x != "toml") {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            let file = p.to_string_lossy().into_owned();
            let mut scales = vec![None];
            scales.extend(
                text.lines()
                    .filter_map(|l| l.trim().strip_prefix("[scales.").and_then(|r| r.strip_suffix(']')))
                    .map(|s| Some(s.to_string())),
            );
            for scale in scales {
                let mut args = vec!["validate", file.as_str()];
                if let Some(s) = &scale {
                    args.extend(["--scale", s.as_str()]);
                }
                let (code, _, err) = outcome(&alfd(&args));
                assert_eq!(code, 0, "{file} at scale {scale:?}: {err}");
                checked += 1;
            }
        }
    }
    assert!(checked >= 14, "{checked}");
}
