//! Teachers from outside the process: `answers.jsonl` recording, `replay`.

use crate::util::{TINY_NAV, files, outcome, root, write_config};
use std::path::{Path, PathBuf};
use std::process::Command;

/// `alfd run CONFIG -q --out DIR --set …` from the repository root (`set`
/// entries starting with `--` are passed as flags); exit code and stderr.
fn run(cfg: &str, out: &Path, set: &[&str], env: Option<(&str, &str)>) -> (i32, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_alfd"));
    cmd.args(["run", cfg, "-q", "--out"]).arg(out).current_dir(root());
    for s in set {
        // a flag as it is, anything else a config override
        if s.starts_with("--") {
            cmd.arg(s)
        } else {
            cmd.args(["--set", s])
        };
    }
    if let Some((k, v)) = env {
        cmd.env(k, v);
    }
    let (code, _, err) = outcome(&cmd.output().unwrap());
    (code, err)
}

fn ok(cfg: &str, out: &Path, set: &[&str]) -> PathBuf {
    let (code, err) = run(cfg, out, set, None);
    assert_eq!(code, 0, "{err}");
    out.to_path_buf()
}

/// The files a replay must reproduce: metrics, queries, answers, maps, training sets.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    files(dir)
        .into_iter()
        .filter(|(name, _)| {
            ["metrics.csv", "queries.json", "answers.jsonl", "summary.md"].contains(&name.as_str())
                || name.starts_with("maps/")
                || name.starts_with("training_sets/")
        })
        .collect()
}

fn assert_same(a: &Path, b: &Path) {
    let (fa, fb) = (outputs(a), outputs(b));
    assert_eq!(fa.iter().map(|f| &f.0).collect::<Vec<_>>(), fb.iter().map(|f| &f.0).collect::<Vec<_>>());
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        assert!(x == y, "{name} differs between {} and {}", a.display(), b.display());
    }
}

fn replay_of(file: &Path) -> [String; 2] {
    ["oracle.kind=\"replay\"".into(), format!("oracle.file={:?}", file.to_str().unwrap())]
}

#[test]
fn a_simulated_run_records_its_answers_and_replay_reproduces_it_byte_for_byte() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "tiny.toml", TINY_NAV);
    let plain = ok(&cfg, &d.path().join("plain"), &[]);
    assert!(!plain.join("answers.jsonl").exists(), "a simulated oracle records only with output.answers");
    let a = ok(&cfg, &d.path().join("a"), &["output.answers=true"]);
    // recording changes nothing else
    for (name, bytes) in outputs(&plain) {
        assert!(std::fs::read(a.join(&name)).unwrap() == bytes, "{name} changed by output.answers");
    }
    let text = std::fs::read_to_string(a.join("answers.jsonl")).unwrap();
    // 2 repetitions x (8 validation + 2 seed-set + 2 arms x 2 rounds x 2 queries)
    assert_eq!(text.lines().count(), 36);
    let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(first["part"], "validation");
    assert_eq!(first["repetition"], 0);
    let places: Vec<(u64, String, String, u64, u64)> = text
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (
                v["repetition"].as_u64().unwrap(),
                v["part"].as_str().unwrap().to_string(),
                v["arm"].as_str().unwrap_or("").to_string(),
                v["round"].as_u64().unwrap(),
                v["index"].as_u64().unwrap(),
            )
        })
        .collect();
    // ordered: repetition, shared parts, arms in config order ("random" before "expert"), round, index
    let rank = |p: &(u64, String, String, u64, u64)| {
        let part = ["validation", "seed-set", "round"].iter().position(|x| *x == p.1).unwrap();
        let arm = ["", "random", "expert"].iter().position(|x| *x == p.2).unwrap();
        (p.0, arm, part, p.3, p.4)
    };
    assert!(places.windows(2).all(|w| rank(&w[0]) < rank(&w[1])), "answers.jsonl out of order");

    // the answers and the simulated expert's truth for the regret metrics: identical
    let mut set = replay_of(&a.join("answers.jsonl")).to_vec();
    set.push("oracle.reference={kind=\"optimal-expert\"}".into());
    let set: Vec<&str> = set.iter().map(String::as_str).collect();
    let b = ok(&cfg, &d.path().join("b"), &set);
    assert_same(&a, &b);
    // without a reference: the same training sets and maps, but no regret
    let set = replay_of(&a.join("answers.jsonl"));
    let set: Vec<&str> = set.iter().map(String::as_str).collect();
    let c = ok(&cfg, &d.path().join("c"), &set);
    for name in ["training_sets/random/rep0.json", "training_sets/expert/rep1.json", "answers.jsonl"] {
        assert!(std::fs::read(a.join(name)).unwrap() == std::fs::read(c.join(name)).unwrap(), "{name}");
    }
    let metrics = std::fs::read_to_string(c.join("metrics.csv")).unwrap();
    assert!(!metrics.contains("regret") && metrics.contains("cost_ratio"), "{metrics}");
}

#[test]
fn answers_are_ordered_the_same_on_any_thread_count_and_after_a_resume() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "tiny.toml", TINY_NAV);
    let one = ok(&cfg, &d.path().join("one"), &["output.answers=true", "threads=1"]);
    let two = ok(&cfg, &d.path().join("two"), &["output.answers=true", "threads=2"]);
    let answers = std::fs::read(one.join("answers.jsonl")).unwrap();
    assert!(answers == std::fs::read(two.join("answers.jsonl")).unwrap());
    // killed after 3 of its 4 arm units, then resumed: the same file
    let out = d.path().join("resumed");
    let (code, err) =
        run(&cfg, &out, &["output.answers=true", "threads=2"], Some((alfd::framework::output::KILL_AFTER_UNITS, "3")));
    assert_eq!(code, alfd::framework::output::KILLED_EXIT_CODE, "{err}");
    let (code, err) = run(&cfg, &out, &["output.answers=true", "threads=2", "--resume"], None);
    assert_eq!(code, 0, "{err}");
    assert!(answers == std::fs::read(out.join("answers.jsonl")).unwrap(), "a resumed run recorded other answers");
}

#[test]
fn a_skill_run_replays_byte_for_byte() {
    let d = tempfile::tempdir().unwrap();
    let cfg = root().join("configs/skill_pick_place_varying.toml");
    let cfg = cfg.to_str().unwrap();
    let small = ["repetitions=1", "arms[1].rounds=3", "arms[2].rounds=3", "arms[3].rounds=3"];
    let mut set = small.to_vec();
    set.push("output.answers=true");
    let a = ok(cfg, &d.path().join("a"), &set);
    let text = std::fs::read_to_string(a.join("answers.jsonl")).unwrap();
    assert!(text.contains("\"Label\"") && text.contains("\"Correction\""), "labels and corrections recorded");
    let replay = replay_of(&a.join("answers.jsonl"));
    let mut set = small.to_vec();
    set.extend(replay.iter().map(String::as_str));
    let b = ok(cfg, &d.path().join("b"), &set);
    assert_same(&a, &b);
}

#[test]
fn replay_names_the_file_line_and_both_queries_when_the_run_asks_something_else() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "tiny.toml", TINY_NAV);
    let a = ok(&cfg, &d.path().join("a"), &["output.answers=true"]);
    let file = a.join("answers.jsonl");
    let replay = replay_of(&file);
    let mut set: Vec<&str> = replay.iter().map(String::as_str).collect();
    // the second arm picks its queries at random instead: its first round differs
    set.push("arms[1].strategy.kind=\"random\"");
    let (code, err) = run(&cfg, &d.path().join("b"), &set, None);
    assert_eq!(code, 1, "{err}");
    let line = std::fs::read_to_string(&file)
        .unwrap()
        .lines()
        .position(|l| l.contains(r#""arm":"expert","repetition":0,"part":"round","round":1,"index":0"#))
        .unwrap()
        + 1;
    assert!(
        err.contains(&format!(
            "{}, line {line}: the recorded query at repetition 0, arm expert, round 1, query 0 is {{",
            file.display()
        )) && err.contains("but the run asked {"),
        "{err}"
    );
    assert!(!d.path().join("b").exists(), "a failed replay leaves no run folder");
    // a run asking more than was recorded: the place it has no answer for
    let mut set: Vec<&str> = replay.iter().map(String::as_str).collect();
    set.push("arms[0].rounds=3");
    let (code, err) = run(&cfg, &d.path().join("c"), &set, None);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no recorded answer for repetition 0, arm random, round 3, query 0"), "{err}");
    // a damaged file: its line
    std::fs::write(&file, "{\"arm\": 1}\n").unwrap();
    let (code, err) = run(&cfg, &d.path().join("e"), &set, None);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("answers.jsonl: row 1") && err.contains("not an answer record"), "{err}");
}
