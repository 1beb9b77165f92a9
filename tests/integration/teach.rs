//! Teachers from outside the process: `answers.jsonl` recording, `replay`,
//! `file-exchange` (answered by a thread, by the Python example client).

use crate::util::{TINY_NAV, files, outcome, root, write_config};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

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

/// The whole `[oracle]` table replaced by a replay of `file` (a
/// file-exchange table's own keys do not carry over).
fn replay_table(file: &Path) -> [String; 1] {
    [format!("oracle={{kind=\"replay\", file={:?}}}", file.to_str().unwrap())]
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

// ---- file-exchange -------------------------------------------------------

type Answerer = Box<dyn FnMut(&Path, &serde_json::Value) -> Option<(String, String)> + Send>;

/// A file-exchange teacher on its own thread: every query file in `dir`
/// without an answer yet is given to `answer` (its path and JSON → the
/// answer file's name and text, or `None` to leave it for now), and the
/// answer written as tmp + rename. Returns the number of answers written.
fn teacher_thread(dir: PathBuf, stop: Arc<AtomicBool>, mut answer: Answerer) -> std::thread::JoinHandle<usize> {
    std::thread::spawn(move || {
        let mut answered = 0;
        while !stop.load(Ordering::SeqCst) {
            let mut queries: Vec<PathBuf> =
                std::fs::read_dir(&dir).map(|r| r.flatten().map(|e| e.path()).collect()).unwrap_or_default();
            queries.retain(|p| p.to_string_lossy().ends_with(".query.json"));
            queries.sort();
            for q in queries {
                let Ok(text) = std::fs::read_to_string(&q) else { continue };
                let v: serde_json::Value = serde_json::from_str(&text).expect("a query file is always whole JSON");
                let files: Vec<String> =
                    v["answer_files"].as_array().unwrap().iter().map(|f| f.as_str().unwrap().to_string()).collect();
                if files.iter().any(|f| dir.join(f).exists()) {
                    continue;
                }
                let Some((name, body)) = answer(&q, &v) else { continue };
                assert!(files.contains(&name), "{name} not among {files:?}");
                let tmp = dir.join(format!("{name}.tmp"));
                std::fs::write(&tmp, body).unwrap();
                std::fs::rename(&tmp, dir.join(&name)).unwrap();
                answered += 1;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        answered
    })
}

/// Stops the teacher thread (also when the test fails) and returns its count.
struct Teacher {
    stop: Arc<AtomicBool>,
    handle: Option<std::thread::JoinHandle<usize>>,
}

impl Teacher {
    fn start(dir: &Path, answer: Answerer) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        Self { handle: Some(teacher_thread(dir.to_path_buf(), stop.clone(), answer)), stop }
    }
    fn finish(mut self) -> usize {
        self.stop.store(true, Ordering::SeqCst);
        self.handle.take().unwrap().join().unwrap()
    }
}

impl Drop for Teacher {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
    }
}

/// Cells of the straight 8-connected line from the query's start to its goal.
fn straight(v: &serde_json::Value) -> Vec<[u64; 2]> {
    let cell = |k: &str| [v["query"][k]["row"].as_u64().unwrap(), v["query"][k]["col"].as_u64().unwrap()];
    let ([mut r, mut c], [gr, gc]) = (cell("start"), cell("goal"));
    let mut path = vec![[r, c]];
    while [r, c] != [gr, gc] {
        r = if gr > r {
            r + 1
        } else if gr < r {
            r - 1
        } else {
            r
        };
        c = if gc > c {
            c + 1
        } else if gc < c {
            c - 1
        } else {
            c
        };
        path.push([r, c]);
    }
    path
}

/// The straight path as a JSON answer, with the teacher's seconds `1.25 + round`.
fn json_answer(v: &serde_json::Value) -> (String, String) {
    let seconds = 1.25 + v["round"].as_f64().unwrap();
    let body = serde_json::json!({ "path": straight(v), "teacher_seconds": seconds }).to_string();
    (v["answer_files"][0].as_str().unwrap().into(), body)
}

/// The straight path as a CSV answer (no seconds: alfd measures them).
fn csv_answer(v: &serde_json::Value) -> (String, String) {
    let rows: String = straight(v).iter().map(|[r, c]| format!("{r},{c}\n")).collect();
    (v["answer_files"][1].as_str().unwrap().into(), format!("row,col\n{rows}"))
}

/// The tiny navigation config (one repetition) answered through the folder `dir`.
fn exchange_config(d: &Path, dir: &Path, timeout_s: f64) -> String {
    let oracle = format!("[oracle]\nkind = \"file-exchange\"\ndir = {:?}\ntimeout_s = {timeout_s}\npoll_ms = 5\n", dir);
    let text = TINY_NAV
        .replace("repetitions = 2", "repetitions = 1")
        .replace("[evaluation]", &format!("{oracle}[evaluation]"));
    write_config(d, "exchange.toml", &text)
}

fn jsonl(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn file_exchange_answers_from_another_thread_are_recorded_and_replay_byte_for_byte() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("exchange");
    let cfg = exchange_config(d.path(), &dir, 60.0);
    // even indices as JSON with the teacher's seconds, odd ones as CSV; the
    // shared seed set's second answer takes a while, which alfd measures
    let teacher = Teacher::start(
        &dir,
        Box::new(|_, v| {
            if v["index"].as_u64().unwrap() % 2 == 0 {
                return Some(json_answer(v));
            }
            if v["part"] == "seed-set" {
                std::thread::sleep(Duration::from_millis(300));
            }
            Some(csv_answer(v))
        }),
    );
    let a = ok(&cfg, &d.path().join("a"), &[]);
    // 8 validation pairs + 2 seeds + 2 arms x 2 rounds x 2 queries
    assert_eq!(teacher.finish(), 18);
    let query: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("rep0-round-expert-r2-q1.query.json")).unwrap())
            .unwrap();
    assert_eq!(query["alfd_query"], 1);
    assert_eq!(query["domain"], "navigation");
    assert_eq!(
        (query["arm"].as_str(), query["round"].as_u64(), query["index"].as_u64()),
        (Some("expert"), Some(2), Some(1))
    );
    assert_eq!(query["context"]["rows"], 64);
    assert_eq!(
        query["answer_files"],
        serde_json::json!(["rep0-round-expert-r2-q1.answer.json", "rep0-round-expert-r2-q1.answer.csv"])
    );
    assert!(dir.join("rep0-validation-r0-q7.answer.csv").is_file());
    let records = jsonl(&a.join("answers.jsonl"));
    assert_eq!(records.len(), 18);
    let seeds: Vec<f64> =
        records.iter().filter(|r| r["part"] == "seed-set").map(|r| r["teacher_seconds"].as_f64().unwrap()).collect();
    // the JSON answer's own seconds; the CSV one measured from the files' times
    assert_eq!(seeds[0], 1.25);
    assert!((0.25..30.0).contains(&seeds[1]), "measured {seeds:?}");
    let metrics = std::fs::read_to_string(a.join("metrics.csv")).unwrap();
    let row = format!("random,0,0,2,teacher_seconds,{}", seeds[0] + seeds[1]);
    assert!(metrics.lines().any(|l| l == row), "{row} missing:\n{metrics}");
    // the recorded answers replay to the same files, with no teacher
    let replay = replay_table(&a.join("answers.jsonl"));
    let set: Vec<&str> = replay.iter().map(String::as_str).collect();
    let b = ok(&cfg, &d.path().join("b"), &set);
    assert_same(&a, &b);
    // a run started again on the same folder finds every answer already given
    let c = ok(&cfg, &d.path().join("c"), &[]);
    assert_same(&a, &c);
}

#[test]
fn a_malformed_answer_is_renamed_aside_explained_and_the_run_waits_for_the_correction() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("exchange");
    let cfg = exchange_config(d.path(), &dir, 60.0);
    let errors = Arc::new(std::sync::Mutex::new(Vec::<serde_json::Value>::new()));
    let seen = errors.clone();
    let mut tries = std::collections::HashMap::<String, usize>::new();
    let teacher = Teacher::start(
        &dir,
        Box::new(move |q, v| {
            let stem = q.file_name().unwrap().to_str().unwrap().trim_end_matches(".query.json").to_string();
            let n = tries.entry(stem.clone()).or_default();
            let name = v["answer_files"][0].as_str().unwrap().to_string();
            let bad = match stem.as_str() {
                // a path one cell short of the goal, then a step that jumps, then half a JSON file
                "rep0-validation-r0-q0" => {
                    let mut path = straight(v);
                    path.pop();
                    Some(serde_json::json!({ "path": path }).to_string())
                }
                "rep0-validation-r0-q1" => {
                    let mut path = straight(v);
                    path.remove(1);
                    Some(serde_json::json!({ "path": path }).to_string())
                }
                "rep0-seed-set-r0-q0" => Some("{\"path\": [[1, 2],".to_string()),
                _ => None,
            };
            match (bad, *n) {
                (Some(body), 0) => {
                    *n += 1;
                    Some((name, body))
                }
                (Some(_), _) => {
                    // the correction comes once alfd has explained what was wrong
                    let error = q.with_file_name(format!("{stem}.error.json"));
                    let text = std::fs::read_to_string(error).ok()?;
                    seen.lock().unwrap().push(serde_json::from_str(&text).unwrap());
                    Some(json_answer(v))
                }
                (None, _) => Some(json_answer(v)),
            }
        }),
    );
    let (code, err) = run(&cfg, &d.path().join("a"), &[], None);
    assert_eq!(teacher.finish(), 21);
    assert_eq!(code, 0, "{err}");
    let errors = errors.lock().unwrap().clone();
    assert_eq!(errors.len(), 3, "{errors:?}");
    let (short, jump, half) = (&errors[0], &errors[1], &errors[2]);
    assert_eq!(short["answer_file"], "rep0-validation-r0-q0.answer.json");
    assert_eq!(short["rejected_as"], "rep0-validation-r0-q0.answer.rejected-1.json");
    assert_eq!(short["field"], "path");
    assert!(short["message"].as_str().unwrap().contains("is not the query's goal"), "{short}");
    assert!(jump["message"].as_str().unwrap().starts_with("step 1 from cell 0 ("), "{jump}");
    assert!(jump["message"].as_str().unwrap().ends_with("is not a move to one of the 8 neighbours"), "{jump}");
    assert_eq!(half["field"], "file");
    assert!(half["message"].as_str().unwrap().starts_with("not JSON (line 1, column "), "{half}");
    // the messages on stderr name the file and the field
    let file = dir.join("rep0-validation-r0-q0.answer.json");
    assert!(err.contains(&format!("rejected {}: field `path`: the last cell", file.display())), "{err}");
    // the rejected files are kept aside, the error files gone once answered
    for stem in ["rep0-validation-r0-q0", "rep0-validation-r0-q1", "rep0-seed-set-r0-q0"] {
        assert!(dir.join(format!("{stem}.answer.rejected-1.json")).is_file(), "{stem}");
        assert!(!dir.join(format!("{stem}.error.json")).exists(), "{stem}");
    }
    // the corrected answers are the recorded ones
    let records = jsonl(&d.path().join("a/answers.jsonl"));
    assert_eq!(records.len(), 18);
    assert_eq!(records[0]["teacher_seconds"], 1.25);
}

#[test]
fn no_answer_within_the_timeout_stops_the_run_naming_the_query_file() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("silent");
    let cfg = exchange_config(d.path(), &dir, 0.3);
    let started = std::time::Instant::now();
    let (code, err) = run(&cfg, &d.path().join("a"), &[], None);
    assert_eq!(code, 1, "{err}");
    assert!(started.elapsed() < Duration::from_secs(15));
    let query = dir.join("rep0-validation-r0-q0.query.json");
    assert!(err.contains(&format!("no answer to {} within 0.3 s", query.display())), "{err}");
    assert!(err.contains("rep0-validation-r0-q0.answer.json or rep0-validation-r0-q0.answer.csv"), "{err}");
    // an answer that was there but wrong: the timeout says why it did not count
    std::fs::write(dir.join("rep0-validation-r0-q0.answer.csv"), "row,col\n1,x\n").unwrap();
    let (code, err) = run(&cfg, &d.path().join("b"), &[], None);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("the last answer was rejected:") && err.contains("field `row 2, column 2 (col)`"), "{err}");
    // a query file left by another question, with an answer: not silently reused
    let other = dir.join("rep0-validation-r0-q1.query.json");
    std::fs::write(&other, "{}").unwrap();
    std::fs::write(dir.join("rep0-validation-r0-q1.answer.json"), "{}").unwrap();
    let (code, err) = run(&cfg, &d.path().join("c"), &[], None);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains(&format!("{} was written by another run", other.display())), "{err}");
}

#[test]
fn a_run_killed_while_waiting_resumes_and_takes_the_answer_already_in_the_folder() {
    let d = tempfile::tempdir().unwrap();
    // the uninterrupted run
    let whole = d.path().join("whole");
    let cfg = exchange_config(d.path(), &whole, 20.0);
    let teacher = Teacher::start(&whole, Box::new(|_, v| Some(json_answer(v))));
    let a = ok(&cfg, &d.path().join("a"), &["threads=1"]);
    teacher.finish();
    // the same run, killed while it waits for the last arm's last round
    let dir = d.path().join("exchange");
    let cfg = exchange_config(d.path(), &dir, 20.0);
    let last = "rep0-round-expert-r2-q0";
    let teacher = Teacher::start(
        &dir,
        Box::new(move |q, v| (!q.ends_with(format!("{last}.query.json"))).then(|| json_answer(v))),
    );
    let out = d.path().join("b");
    let mut child = Command::new(env!("CARGO_BIN_EXE_alfd"))
        .args(["run", &cfg, "-q", "--set", "threads=1", "--out"])
        .arg(&out)
        .current_dir(root())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let query = dir.join(format!("{last}.query.json"));
    let started = std::time::Instant::now();
    while !query.exists() {
        assert!(started.elapsed() < Duration::from_secs(15), "the run never asked {}", query.display());
        assert!(child.try_wait().unwrap().is_none(), "the run ended before asking {}", query.display());
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(100));
    assert!(child.try_wait().unwrap().is_none(), "the run must be waiting");
    child.kill().unwrap();
    child.wait().unwrap();
    // the answer arrives while no run is waiting; the resumed run takes it
    // (the teacher thread never answers it, only the round's next query)
    let (name, body) = json_answer(&serde_json::from_str(&std::fs::read_to_string(&query).unwrap()).unwrap());
    std::fs::write(dir.join(&name), body).unwrap();
    let (code, err) = run(&cfg, &out, &["threads=1", "--resume"], None);
    assert_eq!(teacher.finish(), 17, "everything but the withheld query answered by the thread");
    assert_eq!(code, 0, "{err}");
    assert_same(&a, &out);
}

#[test]
fn the_python_example_client_answers_a_real_run() {
    let python = Command::new("python3").arg("--version").output();
    if !python.as_ref().is_ok_and(|o| o.status.success()) {
        eprintln!("skipped: python3 is not available ({python:?}); docs/file_exchange_client.py was not run");
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("exchange");
    let mut client =
        Command::new("python3").arg(root().join("docs/file_exchange_client.py")).arg(&dir).spawn().unwrap();
    let set = [format!("oracle.dir={:?}", dir.to_str().unwrap()), "oracle.timeout_s=30".into()];
    let set: Vec<&str> = set.iter().map(String::as_str).collect();
    let (code, err) = run("configs/teach_file_exchange.toml", &d.path().join("a"), &set, None);
    let _ = client.kill();
    client.wait().unwrap();
    assert_eq!(code, 0, "{err}");
    let records = jsonl(&d.path().join("a/answers.jsonl"));
    // 6 validation pairs + 2 seeds + 2 arms x 2 rounds x 2 queries
    assert_eq!(records.len(), 16);
    let slowest = records.iter().map(|r| r["teacher_seconds"].as_f64().unwrap()).fold(0.0, f64::max);
    assert!(slowest < 10.0, "{slowest}");
    // the replay the config's comment shows
    let file = d.path().join("a/answers.jsonl");
    let set = format!("oracle={{kind=\"replay\", file={:?}}}", file.to_str().unwrap());
    let b = ok("configs/teach_file_exchange.toml", &d.path().join("b"), &[&set]);
    assert_same(&d.path().join("a"), &b);
}

/// The recorded handwriting world taught through files: whole demonstrations
/// (the recorded CSVs), yes/no labels and corrections.
const SKILL_EXCHANGE: &str = r#"
name = "skill_exchange"
seed = 1
[world]
kind = "recorded"
files = [
    "configs/data/recorded_handwriting/demo1.csv",
    "configs/data/recorded_handwriting/demo2.csv",
    "configs/data/recorded_handwriting/demo3.csv",
    "configs/data/recorded_handwriting/demo4.csv",
]
reference = "configs/data/recorded_handwriting/reference.csv"
[oracle]
kind = "file-exchange"
dir = "DIR"
timeout_s = 20
poll_ms = 5
[learner]
kind = "dba"
[evaluation]
kind = "skill-metrics"
[seed_set]
size = 4
strategy = { kind = "demonstrations" }
[[arms]]
name = "al"
rounds = 3
batch = 1
strategy = { kind = "random-points" }
"#;

#[test]
fn a_skill_run_is_taught_through_files_and_replays_byte_for_byte() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("exchange");
    let cfg = write_config(d.path(), "skill.toml", &SKILL_EXCHANGE.replace("DIR", dir.to_str().unwrap()));
    let demos: Vec<String> = (1..=4)
        .map(|i| {
            std::fs::read_to_string(root().join(format!("configs/data/recorded_handwriting/demo{i}.csv"))).unwrap()
        })
        .collect();
    let mut labels = 0;
    let teacher = Teacher::start(
        &dir,
        Box::new(move |_, v| {
            let name = v["answer_files"][0].as_str().unwrap().to_string();
            let q = &v["query"];
            assert_eq!(v["context"]["dimensions"], serde_json::json!(["x", "y"]));
            if let Some(i) = q["Demonstration"]["instance"].as_u64() {
                return Some((name, demos[i as usize].clone()));
            }
            if q.get("Label").is_some() {
                labels += 1;
                return Some((name, serde_json::json!({ "label": labels % 2 == 0 }).to_string()));
            }
            // a correction: the first demonstration's samples over the segment
            let s = &q["Correction"]["segment"];
            let (from, to) = (s["start_s"].as_f64().unwrap(), s["end_s"].as_f64().unwrap());
            let mut lines = demos[0].lines();
            let header = lines.next().unwrap();
            let mut rows: Vec<&str> =
                lines.filter(|l| (from..=to).contains(&l.split(',').next().unwrap().parse::<f64>().unwrap())).collect();
            if rows.len() < 2 {
                rows = demos[0].lines().skip(1).take(2).collect();
            }
            Some((name, format!("{header}\n{}\n", rows.join("\n"))))
        }),
    );
    let a = ok(&cfg, &d.path().join("a"), &[]);
    assert!(teacher.finish() >= 4 + 3 * 2);
    let text = std::fs::read_to_string(a.join("answers.jsonl")).unwrap();
    assert!(
        text.contains("\"Demonstration\"") && text.contains("\"Label\"") && text.contains("\"Correction\""),
        "{text}"
    );
    let metrics = std::fs::read_to_string(a.join("metrics.csv")).unwrap();
    assert!(
        metrics.contains(",teacher_seconds,") && metrics.contains(",rmse_data,") && !metrics.contains("rmse_joint"),
        "{metrics}"
    );
    let replay = replay_table(&a.join("answers.jsonl"));
    let set: Vec<&str> = replay.iter().map(String::as_str).collect();
    let b = ok(&cfg, &d.path().join("b"), &set);
    assert_same(&a, &b);
}
