//! Issue 19 item 3: stopping rules (`arms[i].stop`) end arms early on a tiny
//! world; the rows, `stops.csv` and the summary show where; the same seed
//! gives the same files on 1 or 2 threads and on 2 workers; bad rules are
//! config errors.

use crate::util::{alfd, files, outcome, write_config};

/// A 48² world, 2 repetitions, 3 novelty rounds of 1 query from 2 seed
/// demonstrations; arm `full` has no rule, the others one each, set to fire
/// at a known round: max-queries 4 at round 2, plateau and
/// stable-predictions with a huge tolerance at round 1 (the first change),
/// max-score with a huge threshold at round 0, max-effort at round 0 (the
/// seed set's cells already pass 1).
fn config(threads: usize) -> String {
    let arm = |name: &str, stop: &str| {
        format!(
            "[[arms]]\nname = \"{name}\"\nrounds = 3\nbatch = 1\nstop = [{stop}]\n[arms.strategy]\nkind = \
             \"novelty\"\ncandidates = 30\n"
        )
    };
    let arms = [
        arm("full", ""),
        arm("budget", "{ kind = \"max-queries\", queries = 4 }"),
        arm("plateau", "{ kind = \"plateau\", window = 1, tol = 1e9 }"),
        arm("stable", "{ kind = \"stable-predictions\", window = 1, tol = 1e9 }"),
        arm("score", "{ kind = \"max-score\", threshold = 1e300, probes = 8 }"),
        arm("effort", "{ kind = \"max-effort\", effort = \"demo_cells\", max = 1.0 }"),
    ];
    format!(
        "name = \"stops\"\nseed = 3\nrepetitions = 2\nthreads = {threads}\n[world]\nkind = \"synthetic-terrain\"\n\
         size = 48\n[learner]\nkind = \"learch\"\niterations = 3\n[evaluation]\nkind = \"navigation-metrics\"\n\
         validation_pairs = 6\nvalidation_starts = 2\n[seed_set]\nsize = 2\n[output]\nplots = false\nmaps = \
         \"none\"\n{}",
        arms.concat()
    )
}

fn run(cfg: &str, out: &std::path::Path, extra: &[&str]) -> String {
    let mut args = vec!["run", cfg, "--out", out.to_str().unwrap()];
    args.extend(extra);
    let (code, stdout, err) = outcome(&alfd(&args));
    assert_eq!(code, 0, "{err}");
    stdout
}

#[test]
fn stop_rules_end_arms_where_they_should_and_the_report_says_so() {
    let d = tempfile::tempdir().unwrap();
    let cfg = write_config(d.path(), "stops.toml", &config(1));
    let out = d.path().join("one");
    run(&cfg, &out, &[]);
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let last_round = |arm: &str, rep: usize| {
        csv.lines()
            .filter_map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[0] == arm && f[1] == rep.to_string()).then(|| f[2].parse::<usize>().unwrap())
            })
            .max()
            .unwrap()
    };
    for (arm, round) in [("full", 3), ("budget", 2), ("plateau", 1), ("stable", 1), ("score", 0), ("effort", 0)] {
        for rep in 0..2 {
            assert_eq!(last_round(arm, rep), round, "{arm} rep {rep}");
        }
    }
    let stops = std::fs::read_to_string(out.join("stops.csv")).unwrap();
    let lines: Vec<&str> = stops.lines().collect();
    assert_eq!(lines[0], "arm,repetition,round,queries,rule,kind,reason");
    assert_eq!(lines.len(), 1 + 2 * 5, "{stops}");
    assert!(lines[1].starts_with("budget,0,2,4,0,max-queries,4 queries asked"), "{stops}");
    assert!(stops.contains("score,1,0,2,0,max-score,largest score over 8 probes"), "{stops}");
    assert!(csv.contains("budget,0,2,4,stop_0_max-queries,1.0\n"), "the stop row");
    assert!(!csv.contains("full,0,3,5,stop_"), "no stop row for the arm without rules");
    assert!(summary.contains("## Stopping"), "{summary}");
    assert!(
        summary.contains("| budget | max-queries | 2 of 2 | 2 2 | 2.000 ± 0.000 | 4.000 ± 0.000 | max-queries × 2 |"),
        "{summary}"
    );
    assert!(summary.contains("| plateau | plateau | 2 of 2 | 1 1 |"), "{summary}");
    let table = summary.split("## Stopping").nth(1).and_then(|t| t.split("\n## ").next()).unwrap();
    assert!(!table.contains("| full | "), "an arm without rules has no row: {table}");
    // the rebuilt report is the same
    let (code, _, err) = outcome(&alfd(&["report", out.to_str().unwrap()]));
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(out.join("summary.md")).unwrap(), summary);
}

#[test]
fn stops_are_the_same_on_two_threads_and_two_workers() {
    let d = tempfile::tempdir().unwrap();
    let (one, two) = (write_config(d.path(), "one.toml", &config(1)), write_config(d.path(), "two.toml", &config(2)));
    let (a, b, c) = (d.path().join("a"), d.path().join("b"), d.path().join("c"));
    run(&one, &a, &[]);
    run(&two, &b, &[]);
    run(&one, &c, &["--workers", "2"]);
    let outputs =
        |dir: &std::path::Path| files(dir).into_iter().filter(|(name, _)| name != "manifest.json").collect::<Vec<_>>();
    let reference = outputs(&a);
    assert!(reference.iter().any(|(n, _)| n == "stops.csv"));
    assert!(reference == outputs(&b), "1 vs 2 threads");
    assert!(reference == outputs(&c), "1 process vs 2 workers");
}

#[test]
fn bad_stop_rules_are_config_errors() {
    let d = tempfile::tempdir().unwrap();
    let base = config(1);
    let cases = [
        (
            "{ kind = \"max-queries\", queries = 4 }",
            "{ kind = \"nope\" }",
            "arms[1].stop[0]: unknown stop kind \"nope\"",
        ),
        ("queries = 4 }", "queries = 0 }", "arms[1].stop[0].queries: must be at least 1, got 0"),
        ("{ kind = \"plateau\", window = 1,", "{ kind = \"plateau\", windows = 1,", "arms[2].stop[0].windows"),
        ("\"plateau\", window = 1, tol = 1e9", "\"plateau\", window = 1, tol = -1.0", "arms[2].stop[0].tol"),
    ];
    for (from, to, expect) in cases {
        assert!(base.contains(from), "{from}");
        let cfg = write_config(d.path(), "bad.toml", &base.replacen(from, to, 1));
        let (code, _, err) = outcome(&alfd(&["validate", &cfg]));
        assert_eq!(code, 2, "{to}: {err}");
        assert!(err.contains(expect), "{to}: {err}");
    }
    // max-score reads scores: a strategy that cannot score is refused, naming the arm's strategy key
    let no_scores = base.replacen(
        "probes = 8 }]\n[arms.strategy]\nkind = \"novelty\"",
        "probes = 8 }]\n[arms.strategy]\nkind = \"expert-choice\"",
        1,
    );
    assert_ne!(no_scores, base);
    let cfg = write_config(d.path(), "bad.toml", &no_scores);
    let (code, _, err) = outcome(&alfd(&["validate", &cfg]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("arms[4].strategy") && err.contains("max-score"), "{err}");
    // outside the sequential design: refused
    let subsets = format!("{base}\n[design]\nkind = \"subsets\"\nsizes = [2, 3]\nsubsets = 2\n");
    let cfg = write_config(d.path(), "bad.toml", &subsets);
    let (code, _, err) = outcome(&alfd(&["validate", &cfg]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("arms[1].stop") && err.contains("sequential design"), "{err}");
}

/// Skills: `max-score` over phase-window probes of the change-point loop.
/// With the stream filter's threshold it fires once nothing unconfirmed is
/// left worth asking about (here: when every segment is confirmed, score 0),
/// with the task fixed; relative to round 0's largest score (× 1.0) it fires
/// at the first round whose largest window score has dropped, before the
/// loop ends; a relative threshold outside (0, 1] is a config error.
#[test]
fn skill_max_score_reads_phase_window_probes() {
    let d = tempfile::tempdir().unwrap();
    let arm = |name: &str, stop: &str| {
        format!(
            "[[arms]]\nname = \"{name}\"\nrounds = 30\nbatch = 1\nmax_queries = 60\nstop = [{stop}]\nstrategy = {{ \
             kind = \"change-point\" }}\n"
        )
    };
    let cfg = format!(
        "name = \"skill_stops\"\nseed = 21\nrepetitions = 1\n[world]\nkind = \"baxter-pick-place-varying\"\n\
         [oracle]\nkind = \"simulated-teacher\"\n[learner]\nkind = \"dba\"\n[evaluation]\nkind = \"skill-metrics\"\n\
         [seed_set]\nsize = 4\nstrategy = {{ kind = \"demonstrations\" }}\n[output]\nplots = false\nmaps = \"none\"\n{}{}",
        arm("score", "{ kind = \"max-score\", threshold = 0.02, probes = 16 }"),
        arm("relative", "{ kind = \"max-score\", threshold = 1.0, relative = true, probes = 16 }"),
    );
    let path = write_config(d.path(), "skill.toml", &cfg);
    let out = d.path().join("out");
    run(&path, &out, &[]);
    let stops = std::fs::read_to_string(out.join("stops.csv")).unwrap();
    let line =
        |arm: &str| stops.lines().find(|l| l.starts_with(&format!("{arm},0,"))).unwrap_or_else(|| panic!("{stops}"));
    let round = |arm: &str| line(arm).split(',').nth(2).unwrap().parse::<usize>().unwrap();
    assert!(line("score").contains("largest score over 16 probes 0.000000 < threshold 0.02"), "{stops}");
    assert!(line("relative").contains("× the first check's"), "{stops}");
    assert!(round("relative") >= 1 && round("relative") < round("score"), "{stops}");
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let success = |arm: &str, r: usize| {
        csv.lines().any(|l| l.starts_with(&format!("{arm},0,{r},")) && l.contains(",success,1.0"))
    };
    assert!(success("score", round("score")), "the task is fixed when score stops: {csv}");
    let bad = cfg.replace("threshold = 1.0, relative = true", "threshold = 2.0, relative = true");
    let bad = write_config(d.path(), "bad.toml", &bad);
    let (code, _, err) = outcome(&alfd(&["validate", &bad]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("arms[1].stop[0].threshold") && err.contains("fraction"), "{err}");
}
