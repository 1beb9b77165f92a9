//! Issue 19 item 1: the `stream` design (online query filtering) end to end.

use crate::util::{alfd, files, outcome, write_config};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The world, teacher, learner and evaluation every test here shares (48²;
/// the regressor is named so that a changed default does not move the numbers).
const WORLD: &str = r#"
seed = 11
[world]
kind = "synthetic-terrain"
size = 48
[evaluation]
kind = "navigation-metrics"
validation_pairs = 12
[learner]
kind = "learch"
iterations = 6
regressor = "tree"
[seed_set]
size = 2
"#;

/// Runs `body` (after [`WORLD`]) with `--set` overrides into `dir/name`; the run folder.
fn run(dir: &Path, name: &str, body: &str, sets: &[&str]) -> PathBuf {
    let cfg = write_config(dir, &format!("{name}.toml"), &format!("name = \"{name}\"\n{WORLD}{body}"));
    let out = dir.join(name);
    let mut args = vec!["run", cfg.as_str(), "--out", out.to_str().unwrap(), "--force"];
    for s in sets {
        args.extend(["--set", s]);
    }
    let (code, _, err) = outcome(&alfd(&args));
    assert_eq!(code, 0, "{err}");
    out
}

/// `(arm, repetition) → value` of `metric` at each arm's last round of the repetition.
fn last(out: &Path, metric: &str) -> BTreeMap<(String, usize), f64> {
    let text = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let mut at: BTreeMap<(String, usize), (usize, f64)> = BTreeMap::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f[4] != metric {
            continue;
        }
        let (round, value) = (f[2].parse::<usize>().unwrap(), f[5].parse::<f64>().unwrap());
        let e = at.entry((f[0].to_string(), f[1].parse().unwrap())).or_insert((round, value));
        if round >= e.0 {
            *e = (round, value);
        }
    }
    at.into_iter().map(|(k, (_, v))| (k, v)).collect()
}

fn mean(m: &BTreeMap<(String, usize), f64>, arm: &str) -> f64 {
    let v: Vec<f64> = m.iter().filter(|((a, _), _)| a == arm).map(|(_, &v)| v).collect();
    assert!(!v.is_empty(), "no values for {arm}");
    v.iter().sum::<f64>() / v.len() as f64
}

const STREAM_ARM: &str = r#"
[design]
kind = "stream"
missions = 40
[[arms]]
name = "stream-novelty"
ask = { budget = 0.2 }
[arms.strategy]
kind = "novelty"
"#;

#[test]
fn the_stream_design_asks_fewer_questions_than_the_pool_design_for_no_worse_regret() {
    let d = tempfile::tempdir().unwrap();
    // the pool design: novelty picks 2 of 500 candidate pairs per round, 8 rounds
    let pool_arm = "[[arms]]\nname = \"pool-novelty\"\nrounds = 8\nbatch = 2\n[arms.strategy]\nkind = \"novelty\"\n\
                    selection = \"greedy\"\n";
    let pool = run(d.path(), "pool", pool_arm, &["repetitions=4"]);
    let stream = run(d.path(), "stream", STREAM_ARM, &["repetitions=4"]);
    let (pq, sq) = (mean(&last(&pool, "queries"), "pool-novelty"), mean(&last(&stream, "queries"), "stream-novelty"));
    let (pr, sr) =
        (mean(&last(&pool, "regret_mean"), "pool-novelty"), mean(&last(&stream, "regret_mean"), "stream-novelty"));
    assert!(sq < pq, "the stream asked {sq} queries, the pool design {pq}");
    assert!(sr <= pr, "final regret: stream {sr} vs pool {pr} (with {sq} vs {pq} queries)");
}

#[test]
fn threshold_zero_asks_every_mission_infinity_none_and_a_budget_its_share() {
    let d = tempfile::tempdir().unwrap();
    let body = r#"
[design]
kind = "stream"
missions = 10
[[arms]]
name = "zero"
ask = { threshold = 0.0 }
[arms.strategy]
kind = "novelty"
[[arms]]
name = "infinite"
ask = { threshold = inf }
[arms.strategy]
kind = "novelty"
[[arms]]
name = "budget"
ask = { budget = 0.35 }
[arms.strategy]
kind = "qbb"
bags = 3
"#;
    let out = run(d.path(), "thresholds", body, &["repetitions=2"]);
    let asked = last(&out, "missions_asked");
    for rep in 0..2 {
        assert_eq!(asked[&("zero".to_string(), rep)], 10.0);
        assert_eq!(asked[&("infinite".to_string(), rep)], 0.0);
        // ⌈0.35 · 10⌉ = 4
        let b = asked[&("budget".to_string(), rep)];
        assert!((1.0..=4.0).contains(&b), "budget asked {b}");
    }
    // asked missions have no execution regret; the infinite threshold executed all ten
    assert_eq!(mean(&last(&out, "cumulative_regret"), "zero"), 0.0);
    let text = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let executed = text.lines().filter(|l| l.starts_with("infinite,") && l.contains(",mission_regret,")).count();
    assert_eq!(executed, 20);
    // JSON has no infinity: the manifest records the rule as "never"
    let manifest = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(manifest.contains("\"ask\": \"never\""), "{manifest}");
    assert!(out.join("plots/stream_missions.png").is_file());
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("## Missions (stream design)"), "{summary}");
}

#[test]
fn same_seed_same_files_on_any_thread_count() {
    let d = tempfile::tempdir().unwrap();
    let body = STREAM_ARM.replace("missions = 40", "missions = 8");
    let a = run(d.path(), "same", &body, &["threads=1", "repetitions=2"]);
    let b_dir = d.path().join("other");
    std::fs::create_dir(&b_dir).unwrap();
    let b = run(&b_dir, "same", &body, &["threads=2", "repetitions=2"]);
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.iter().map(|f| &f.0).collect::<Vec<_>>(), fb.iter().map(|f| &f.0).collect::<Vec<_>>());
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        if name == "manifest.json" {
            // it records the thread count asked for; everything else must agree
            let strip = |b: &[u8]| {
                String::from_utf8_lossy(b).lines().filter(|l| !l.contains("\"threads\"")).collect::<String>()
            };
            assert_eq!(strip(x), strip(y));
        } else {
            assert!(x == y, "{name} differs between thread counts");
        }
    }
}

#[test]
fn stream_config_errors_name_key_value_and_what_is_allowed() {
    let d = tempfile::tempdir().unwrap();
    let design = "[design]\nkind = \"stream\"\nmissions = 5\n";
    let arm =
        |ask: &str, strategy: &str| format!("[[arms]]\nname = \"a\"\n{ask}\n[arms.strategy]\nkind = \"{strategy}\"\n");
    let cases: Vec<(String, &[&str])> = vec![
        (format!("{design}{}", arm("", "novelty")), &["arms[0].ask", "(missing)", "\"always\""]),
        (arm("ask = \"always\"", "novelty"), &["arms[0].ask", "only the stream design"]),
        (format!("{design}{}", arm("ask = { budget = 1.5 }", "novelty")), &["arms[0].ask.budget", "1.5", "[0, 1]"]),
        (format!("{design}{}", arm("ask = { threshold = -1.0 }", "novelty")), &["arms[0].ask.threshold", "-1", ">= 0"]),
        (
            format!("{design}{}", arm("ask = { threshold = 2.0 }", "expert-choice")),
            &["arms[0].strategy", "expert-choice", "scores a given mission"],
        ),
        (
            format!("[design]\nkind = \"stream\"\nmissions = 0\n{}", arm("ask = \"never\"", "random")),
            &["design.missions", "0"],
        ),
        (
            format!("{design}unsafe_quantile = 1.0\n{}", arm("ask = \"never\"", "random")),
            &["design.unsafe_quantile", "1", "between 0 and 1"],
        ),
        (format!("{design}{}", arm("ask = \"sometimes\"", "random")), &["ask", "sometimes"]),
        (arm("answer = \"permission\"", "random"), &["arms[0].answer", "only the stream design"]),
        (format!("{design}{}", arm("ask = \"always\"\nanswer = \"leave\"", "random")), &["answer", "leave"]),
    ];
    for (i, (body, wants)) in cases.iter().enumerate() {
        let cfg = write_config(d.path(), &format!("bad{i}.toml"), &format!("name = \"bad\"\n{WORLD}{body}"));
        let (code, _, err) = outcome(&alfd(&["validate", &cfg]));
        assert_eq!(code, 2, "case {i}: {err}");
        for w in *wants {
            assert!(err.contains(w), "case {i}: {w:?} not in {err}");
        }
    }
}

/// Missions asked as permission questions: every arm asks every mission.
const PERMISSION: &str = r#"
[design]
kind = "stream"
missions = 10
[oracle]
kind = "optimal-expert"
[[arms]]
name = "demonstrate"
ask = "always"
[arms.strategy]
kind = "novelty"
[[arms]]
name = "permission"
ask = "always"
answer = "permission"
[arms.strategy]
kind = "novelty"
"#;

/// `(arm, repetition, round) → value` of `metric`.
fn rows(out: &Path, metric: &str) -> BTreeMap<(String, usize, usize), f64> {
    let text = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let mut at = BTreeMap::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f[4] == metric {
            at.insert((f[0].to_string(), f[1].parse().unwrap(), f[2].parse().unwrap()), f[5].parse().unwrap());
        }
    }
    at
}

#[test]
fn a_granted_permission_executes_the_plan_and_a_refused_one_is_demonstrated() {
    let d = tempfile::tempdir().unwrap();
    // a lenient teacher grants every plan: nothing is learned, every mission is executed
    let lenient = run(d.path(), "lenient", PERMISSION, &["repetitions=2", "oracle.permit_regret=1e9"]);
    let queries = last(&lenient, "queries");
    for rep in 0..2 {
        assert_eq!(queries[&("demonstrate".to_string(), rep)], 12.0, "2 seed paths + 10 demonstrations");
        assert_eq!(queries[&("permission".to_string(), rep)], 2.0, "only the seed paths");
        assert_eq!(last(&lenient, "permissions_granted")[&("permission".to_string(), rep)], 10.0);
        assert_eq!(last(&lenient, "missions_asked")[&("permission".to_string(), rep)], 10.0);
    }
    assert!(mean(&last(&lenient, "cumulative_regret"), "permission") > 0.0, "granted plans are priced");
    assert_eq!(mean(&last(&lenient, "cumulative_regret"), "demonstrate"), 0.0);
    assert!(
        rows(&lenient, "permitted").keys().all(|(arm, _, _)| arm == "permission"),
        "demonstration arm rows unchanged"
    );
    let summary = std::fs::read_to_string(lenient.join("summary.md")).unwrap();
    assert!(summary.contains("| queries | permissions_granted |"), "{summary}");
    // `alfd report` reads a stream run's folder back (its rounds are missions) and writes the same summary
    let (code, _, err) = outcome(&alfd(&["report", lenient.to_str().unwrap()]));
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(lenient.join("summary.md")).unwrap(), summary);
    // a strict teacher grants only plans within 5 % of its own true cost and demonstrates the rest
    let strict = run(d.path(), "strict", PERMISSION, &["repetitions=2", "oracle.permit_regret=0.05"]);
    let permitted = rows(&strict, "permitted");
    let regret = rows(&strict, "mission_regret");
    assert_eq!(permitted.len(), 20, "one permission row per mission");
    let mut granted = 0;
    for (key, &p) in &permitted {
        if p == 1.0 {
            granted += 1;
            assert!(regret[key] <= 0.05, "{key:?}: a strict teacher granted a plan with regret {}", regret[key]);
        } else {
            assert!(!regret.contains_key(key), "{key:?}: a refused mission is demonstrated, not executed");
        }
    }
    let learned: f64 = (0..2).map(|rep| last(&strict, "queries")[&("permission".to_string(), rep)] - 2.0).sum();
    assert_eq!(learned + f64::from(granted), 20.0, "every mission is either granted or demonstrated");
    assert!(learned > 0.0 && granted > 0, "the strict teacher refused no plan or granted none ({granted} granted)");
}

/// The skill stream: the varying box, on which M_LfD fails; change-point
/// segments; 2 repetitions of 4 missions.
const SKILL_STREAM: &str = r#"
seed = 19
repetitions = 2
[design]
kind = "stream"
missions = 4
mission_strategy = { kind = "demonstrations", instances = "target" }
[world]
kind = "baxter-pick-place-varying"
[oracle]
kind = "simulated-teacher"
[learner]
kind = "dba"
[evaluation]
kind = "skill-metrics"
[seed_set]
size = 4
strategy = { kind = "demonstrations" }
[[arms]]
name = "always"
ask = "always"
strategy = { kind = "change-point" }
[[arms]]
name = "never"
ask = "never"
strategy = { kind = "change-point" }
[[arms]]
name = "spread"
ask = { threshold = 0.02 }
strategy = { kind = "change-point" }
"#;

fn run_skill(dir: &Path, name: &str, body: &str, sets: &[&str]) -> PathBuf {
    let cfg = write_config(dir, &format!("{name}.toml"), &format!("name = \"{name}\"\n{body}"));
    let out = dir.join(name);
    let mut args = vec!["run", cfg.as_str(), "--out", out.to_str().unwrap(), "--force", "-q"];
    for s in sets {
        args.extend(["--set", s]);
    }
    let (code, _, err) = outcome(&alfd(&args));
    assert_eq!(code, 0, "{err}");
    out
}

#[test]
fn a_skill_stream_asks_labels_only_where_the_demonstrations_disagree() {
    let d = tempfile::tempdir().unwrap();
    let out = run_skill(d.path(), "skill", SKILL_STREAM, &[]);
    let (labels, unsafe_m, success) =
        (last(&out, "label_queries"), last(&out, "unsafe_missions"), last(&out, "success"));
    for rep in 0..2 {
        let at = |m: &BTreeMap<(String, usize), f64>, arm: &str| m[&(arm.to_string(), rep)];
        // never asking executes the failing M_LfD every mission: each one misses key states
        assert_eq!(at(&labels, "never"), 0.0);
        assert_eq!(at(&unsafe_m, "never"), 4.0, "rep {rep}");
        assert_eq!(at(&success, "never"), 0.0, "rep {rep}");
        // asking about every unconfirmed segment fixes the task and never executes a wrong one
        assert_eq!(at(&unsafe_m, "always"), 0.0, "rep {rep}");
        assert_eq!(at(&success, "always"), 1.0, "rep {rep}");
        // the filter skips the segments the demonstrations agree on: fewer labels, the same outcome
        assert!(at(&labels, "spread") < at(&labels, "always"), "rep {rep}: {labels:?}");
        assert_eq!(at(&unsafe_m, "spread"), 0.0, "rep {rep}");
        assert_eq!(at(&success, "spread"), 1.0, "rep {rep}");
    }
    // the questions of a mission: labels about change-point segments in time order, each
    // "no" followed at once by a correction of the same segment
    let log: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("queries.json")).unwrap()).unwrap();
    let asked: Vec<&serde_json::Value> =
        log.as_array().unwrap().iter().filter(|r| r["arm"] == "always" && r["repetition"] == 0).collect();
    let mut by_round: BTreeMap<u64, Vec<&serde_json::Value>> = BTreeMap::new();
    for r in &asked {
        by_round.entry(r["round"].as_u64().unwrap()).or_default().push(&r["query"]);
    }
    let first = &by_round[&1];
    assert!(first[0].get("Label").is_some(), "{first:?}");
    let mut last_start = -1.0;
    let mut corrections = 0;
    for (i, q) in first.iter().enumerate() {
        if let Some(c) = q.get("Correction") {
            corrections += 1;
            let before = first[i - 1].get("Label").expect("a correction follows a label");
            assert_eq!(c["segment"], before["segment"]);
        } else {
            let s = q["Label"]["segment"]["start_s"].as_f64().unwrap();
            assert!(s > last_start, "labels in time order: {first:?}");
            last_start = s;
        }
    }
    assert!(corrections >= 1, "M_LfD fails, so some label is answered no: {first:?}");
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("| label_queries | demo_queries |"), "{summary}");
    assert!(summary.contains("missing key states unasked"), "{summary}");
}

#[test]
fn a_skill_stream_gives_the_same_files_on_any_thread_count() {
    let d = tempfile::tempdir().unwrap();
    // two arms (they run in parallel with 2 threads), one repetition of 2 missions
    let always = "[[arms]]\nname = \"always\"\nask = \"always\"\nstrategy = { kind = \"change-point\" }\n";
    assert!(SKILL_STREAM.contains(always));
    let body = SKILL_STREAM.replace(always, "");
    let sets = ["repetitions=1", "design.missions=2"];
    let a = run_skill(d.path(), "same", &body, &[&sets[..], &["threads=1"]].concat());
    let other = d.path().join("other");
    std::fs::create_dir(&other).unwrap();
    let b = run_skill(&other, "same", &body, &[&sets[..], &["threads=2"]].concat());
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.iter().map(|f| &f.0).collect::<Vec<_>>(), fb.iter().map(|f| &f.0).collect::<Vec<_>>());
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        if name != "manifest.json" {
            assert!(x == y, "{name} differs between thread counts");
        }
    }
}
