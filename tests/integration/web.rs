//! `web-teacher` over real HTTP on loopback: security, malformed answers,
//! whole runs answered by a test thread, and their replay byte for byte.

use crate::util::{files, root};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// A running `alfd run` with a web-teacher oracle.
pub struct Taught {
    pub child: Child,
    /// `127.0.0.1:PORT`.
    pub addr: String,
    pub token: String,
    pub url: String,
    pub out: PathBuf,
    /// stderr before the URL line.
    before: String,
    stderr: mpsc::Receiver<String>,
}

/// Starts `alfd run cfg --out out -q --set …` and waits for the printed URL.
pub fn start(cfg: &str, out: &Path, set: &[&str]) -> Taught {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_alfd"));
    cmd.args(["run", cfg, "-q", "--out"]).arg(out).current_dir(root());
    for s in set {
        cmd.args(["--set", s]);
    }
    let mut child = cmd.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let (tx, rx) = mpsc::channel();
    let err = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let t0 = Instant::now();
    let mut seen = String::new();
    loop {
        let Ok(line) = rx.recv_timeout(Duration::from_secs(60).saturating_sub(t0.elapsed())) else {
            let _ = child.kill();
            let status = child.wait();
            panic!("no URL printed within 60 s ({status:?}); stderr so far:\n{seen}");
        };
        if let Some(url) = line.split("alfd web-teacher: open ").nth(1) {
            let url = url.trim().to_string();
            let rest = url.strip_prefix("http://").unwrap();
            let (addr, query) = rest.split_once("/?token=").unwrap();
            return Taught {
                child,
                addr: addr.to_string(),
                token: query.to_string(),
                url,
                out: out.to_path_buf(),
                before: seen,
                stderr: rx,
            };
        }
        seen.push_str(&line);
        seen.push('\n');
    }
}

impl Drop for Taught {
    /// A failed test leaves no run waiting for ever.
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

impl Taught {
    /// The run's exit code and the rest of its stderr.
    pub fn finish(mut self) -> (i32, String) {
        let t0 = Instant::now();
        let code = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s.code().unwrap_or(-1);
            }
            if t0.elapsed() > Duration::from_secs(60) {
                let _ = self.child.kill();
                panic!("the run did not end within 60 s of its last answer");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let err: Vec<String> = self.stderr.iter().collect();
        (code, format!("{}{}", self.before, err.join("\n")))
    }
    /// GET `path` with the token in the header.
    pub fn get(&self, path: &str) -> (u16, String) {
        http(&self.addr, "GET", path, &[("X-Alfd-Token", &self.token)], b"")
    }
    /// POST `body` (JSON) to `path` with the token.
    pub fn post(&self, path: &str, body: &serde_json::Value) -> (u16, serde_json::Value) {
        let (code, text) =
            http(&self.addr, "POST", path, &[("X-Alfd-Token", &self.token)], body.to_string().as_bytes());
        (code, serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: not JSON ({e}): {text}")))
    }
    /// The next waiting question (polls until there is one), or `None` once the run ended.
    pub fn next_question(&mut self) -> Option<serde_json::Value> {
        loop {
            if self.child.try_wait().unwrap().is_some() {
                return None;
            }
            let (code, text) = try_http(&self.addr, "GET", "/api/query", &[("X-Alfd-Token", &self.token)], b"")?;
            assert_eq!(code, 200, "{text}");
            let q: serde_json::Value = serde_json::from_str(&text).unwrap();
            if q["state"] == "question" {
                return Some(q);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

/// One HTTP/1.1 request on a fresh connection: status and body.
pub fn http(addr: &str, method: &str, path: &str, headers: &[(&str, &str)], body: &[u8]) -> (u16, String) {
    http_within(addr, (method, path), headers, body, Duration::from_secs(20))
}

/// [`http`] waiting up to `timeout` for the answer (a WebDriver call that
/// starts Chromium can take longer than 20 s while the whole suite runs on 2 cores).
pub fn http_within(
    addr: &str,
    (method, path): (&str, &str),
    headers: &[(&str, &str)],
    body: &[u8],
    timeout: Duration,
) -> (u16, String) {
    try_http_within(addr, (method, path), headers, body, timeout)
        .unwrap_or_else(|| panic!("{method} {path}: no response within {} s", timeout.as_secs()))
}

fn try_http(addr: &str, method: &str, path: &str, headers: &[(&str, &str)], body: &[u8]) -> Option<(u16, String)> {
    try_http_within(addr, (method, path), headers, body, Duration::from_secs(20))
}

fn try_http_within(
    addr: &str,
    (method, path): (&str, &str),
    headers: &[(&str, &str)],
    body: &[u8],
    timeout: Duration,
) -> Option<(u16, String)> {
    let mut s = TcpStream::connect(addr).ok()?;
    s.set_read_timeout(Some(timeout)).ok()?;
    let mut req =
        format!("{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\nContent-Length: {}\r\n", body.len());
    for (k, v) in headers {
        req.push_str(&format!("{k}: {v}\r\n"));
    }
    req.push_str("\r\n");
    s.write_all(req.as_bytes()).ok()?;
    // a server refusing a large body may close before reading it all
    let _ = s.write_all(body);
    // read the head, then Content-Length bytes (a server may keep the connection open)
    let mut raw = Vec::new();
    let mut buf = [0u8; 16384];
    let head_end = loop {
        if let Some(i) = raw.windows(4).position(|w| w == b"\r\n\r\n") {
            break i + 4;
        }
        match s.read(&mut buf) {
            Ok(0) | Err(_) => return None,
            Ok(n) => raw.extend_from_slice(&buf[..n]),
        }
    };
    let head = String::from_utf8_lossy(&raw[..head_end]).into_owned();
    let length = head.lines().find_map(|l| {
        let (k, v) = l.split_once(':')?;
        k.trim().eq_ignore_ascii_case("content-length").then(|| v.trim().parse::<usize>().ok())?
    });
    match length {
        Some(n) => {
            while raw.len() < head_end + n {
                match s.read(&mut buf) {
                    Ok(0) | Err(_) => break,
                    Ok(k) => raw.extend_from_slice(&buf[..k]),
                }
            }
        }
        None => {
            let _ = s.read_to_end(&mut raw);
        }
    }
    let code = head.split_whitespace().nth(1)?.parse().ok()?;
    Some((code, String::from_utf8_lossy(&raw[head_end..]).into_owned()))
}

/// The files a replay must reproduce: metrics, queries, answers, maps, training sets.
pub fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    files(dir)
        .into_iter()
        .filter(|(name, _)| {
            ["metrics.csv", "queries.json", "answers.jsonl", "summary.md"].contains(&name.as_str())
                || name.starts_with("maps/")
                || name.starts_with("training_sets/")
        })
        .collect()
}

/// Replays `taught`'s answers with `cfg` and checks the outputs are the same bytes.
pub fn replay_matches(cfg: &str, taught: &Path, out: &Path) {
    let file = taught.join("answers.jsonl");
    let o = Command::new(env!("CARGO_BIN_EXE_alfd"))
        .args(["run", cfg, "-q", "--out"])
        .arg(out)
        .args(["--set", "oracle.kind=\"replay\"", "--set"])
        .arg(format!("oracle.file={:?}", file.to_str().unwrap()))
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (a, b) = (outputs(taught), outputs(out));
    assert!(a.len() >= 4, "{:?}", a.iter().map(|f| &f.0).collect::<Vec<_>>());
    assert_eq!(a.iter().map(|f| &f.0).collect::<Vec<_>>(), b.iter().map(|f| &f.0).collect::<Vec<_>>());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs between the taught run and its replay");
    }
}

/// The cell `[row, col]` a third of the way from start to goal, shifted sideways.
pub fn detour(q: &serde_json::Value, rows: u64, cols: u64) -> [u64; 2] {
    let (s, g) = (&q["query"]["start"], &q["query"]["goal"]);
    let at = |k: &str| (s[k].as_u64().unwrap() * 2 + g[k].as_u64().unwrap()) / 3;
    [(at("row") + 2).min(rows - 1), at("col").min(cols - 1)]
}

fn cfg(name: &str) -> String {
    root().join("configs").join(name).to_string_lossy().into_owned()
}

#[test]
fn the_page_refuses_strangers_big_bodies_and_paths_outside_its_assets() {
    let d = tempfile::tempdir().unwrap();
    let mut t = start(&cfg("teach_navigation.toml"), &d.path().join("run"), &["oracle.max_body_kb=64"]);
    assert!(t.addr.starts_with("127.0.0.1:"), "binds loopback by default: {}", t.url);
    assert_eq!(t.token.len(), 32);
    let q = t.next_question().unwrap();
    // no token, a wrong one, one of the wrong length: 403, also on the API
    for (path, headers) in [
        ("/", vec![]),
        ("/api/query", vec![]),
        ("/?token=0123456789abcdef0123456789abcdef", vec![]),
        ("/?token=", vec![]),
        ("/api/world", vec![("X-Alfd-Token", "nope")]),
    ] {
        let (code, body) = http(&t.addr, "GET", path, &headers, b"");
        assert_eq!(code, 403, "{path}: {body}");
        assert!(body.contains("token"), "{body}");
    }
    let (code, body) = http(&t.addr, "GET", &format!("/?token={}", t.token), &[], b"");
    assert_eq!(code, 200);
    assert!(body.contains("alfd teaching page") && body.contains("alfdNav"), "the page with its script inline");
    // only the page and its API exist: traversal and any file name are 404
    for path in [
        "/../Cargo.toml",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/..%2fCargo.toml",
        "/api/../Cargo.toml",
        "/assets/page.html",
        "/teach/src/web/assets/nav.js",
        "/favicon.ico",
        "//etc/passwd",
    ] {
        let (code, body) = t.get(path);
        assert_eq!(code, 404, "{path}: {body}");
    }
    // over max_body_kb = 64: 413, whatever the route
    let big = vec![b'x'; 65 * 1024];
    let (code, body) = http(&t.addr, "POST", "/api/answer", &[("X-Alfd-Token", &t.token)], &big);
    assert_eq!(code, 413, "{body}");
    // malformed answers: 400 with a message, and the question keeps waiting
    let id = q["id"].clone();
    for (answer, needle) in [
        (serde_json::json!({"waypoints": [[999, 0]]}), "outside the 48x48 grid"),
        (serde_json::json!({"waypoints": [[1, "a"]]}), "item 1"),
        (serde_json::json!({"path": []}), "field `waypoints`"),
    ] {
        let (code, v) = t.post("/api/answer", &serde_json::json!({ "id": id, "answer": answer }));
        assert_eq!(code, 400, "{v}");
        assert!(v["error"].as_str().unwrap().contains(needle), "{v}");
    }
    let (code, v) = t.post("/api/answer", &serde_json::json!({ "id": 77, "answer": {"waypoints": []} }));
    assert_eq!(code, 409, "{v}");
    let (code, text) = http(&t.addr, "POST", "/api/answer", &[("X-Alfd-Token", &t.token)], b"{not json");
    assert_eq!(code, 400, "{text}");
    assert!(text.contains("not JSON"), "{text}");
    let again = t.next_question().unwrap();
    assert_eq!(again["id"], id, "the run still waits for the same question");
    assert!(t.child.try_wait().unwrap().is_none(), "the run is still running");
}

#[test]
fn a_navigation_run_taught_over_http_replays_byte_for_byte() {
    let d = tempfile::tempdir().unwrap();
    let config = cfg("teach_navigation.toml");
    let mut t = start(&config, &d.path().join("taught"), &[]);
    // the world is served with the first question (409 before it: the run may
    // still be building the world when the URL is printed)
    t.next_question().expect("a first question");
    let (code, world) = t.get("/api/world");
    assert_eq!(code, 200, "{world}");
    let world: serde_json::Value = serde_json::from_str(&world).unwrap();
    let (rows, cols) = (world["rows"].as_u64().unwrap(), world["cols"].as_u64().unwrap());
    assert_eq!(world["rgb"].as_str().unwrap().len() as u64, (rows * cols * 3).div_ceil(3) * 4);
    assert!(world.get("true_cost").is_none() && !world.to_string().contains("cost\""), "no hidden cost on the page");
    let (mut answered, mut latencies) = (0, Vec::new());
    while let Some(q) = t.next_question() {
        let answer = serde_json::json!({ "waypoints": [detour(&q, rows, cols)] });
        let body = serde_json::json!({ "id": q["id"], "answer": answer });
        let (code, preview) = t.post("/api/preview", &body);
        assert_eq!(code, 200, "{preview}");
        let path = preview["path"].as_array().unwrap();
        let cell = |i: usize| (path[i][0].as_i64().unwrap(), path[i][1].as_i64().unwrap());
        let (s, g) = (&q["query"]["start"], &q["query"]["goal"]);
        assert_eq!(cell(0), (s["row"].as_i64().unwrap(), s["col"].as_i64().unwrap()));
        assert_eq!(cell(path.len() - 1), (g["row"].as_i64().unwrap(), g["col"].as_i64().unwrap()));
        assert!((1..path.len()).all(|i| {
            let (a, b) = (cell(i - 1), cell(i));
            (a.0 - b.0).abs().max((a.1 - b.1).abs()) == 1
        }));
        let t0 = Instant::now();
        let (code, v) = t.post("/api/answer", &body);
        latencies.push(t0.elapsed().as_secs_f64() * 1000.0);
        assert_eq!(code, 200, "{v}");
        assert!(v["teacher_seconds"].as_f64().unwrap() >= 0.0);
        answered += 1;
    }
    latencies.sort_by(f64::total_cmp);
    println!(
        "web-teacher: {answered} answers over HTTP, server latency per answer: median {:.2} ms, max {:.2} ms",
        latencies[latencies.len() / 2],
        latencies[latencies.len() - 1]
    );
    let out = t.out.clone();
    let (code, err) = t.finish();
    assert_eq!(code, 0, "{err}");
    // 2 validation + 1 seed + 3 rounds of 1
    assert_eq!(answered, 6);
    let answers = std::fs::read_to_string(out.join("answers.jsonl")).unwrap();
    assert_eq!(answers.lines().count(), 6);
    assert!(answers.lines().all(|l| l.contains("\"teacher_seconds\":") && !l.contains("\"teacher_seconds\":null")));
    let metrics = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert!(
        metrics.contains("teacher_seconds") && metrics.contains("regret"),
        "{}",
        &metrics[..metrics.len().min(400)]
    );
    replay_matches(&config, &out, &d.path().join("replayed"));
}

#[test]
fn a_skill_run_taught_over_http_with_a_no_and_a_correction_replays_byte_for_byte() {
    let d = tempfile::tempdir().unwrap();
    let config = cfg("teach_skill.toml");
    let mut t = start(&config, &d.path().join("taught"), &[]);
    let demo = |i: usize| {
        std::fs::read_to_string(root().join(format!("configs/data/recorded_handwriting/demo{i}.csv"))).unwrap()
    };
    let (mut demos, mut labels, mut corrections) = (0, 0, 0);
    while let Some(q) = t.next_question() {
        let query = &q["query"];
        let answer = if query.get("Demonstration").is_some() {
            demos += 1;
            serde_json::json!({ "csv": demo(demos) })
        } else if query.get("Label").is_some() {
            // a malformed label first: refused, the question stays
            let (code, v) = t.post("/api/answer", &serde_json::json!({ "id": q["id"], "answer": {"label": "maybe"} }));
            assert_eq!(code, 400, "{v}");
            labels += 1;
            serde_json::json!({ "label": labels != 1 })
        } else {
            corrections += 1;
            // redo the segment as executed, from the query's own samples
            let ex = &query["Correction"]["executed"];
            let names: Vec<&str> = ex["names"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
            let (t_s, data) = (ex["t"].as_array().unwrap(), ex["data"].as_array().unwrap());
            let mut csv = format!("t,{}\n", names.join(","));
            for (i, ti) in t_s.iter().enumerate() {
                let row: Vec<String> = (0..names.len()).map(|j| data[i * names.len() + j].to_string()).collect();
                csv.push_str(&format!("{},{}\n", ti.as_f64().unwrap() - t_s[0].as_f64().unwrap(), row.join(",")));
            }
            serde_json::json!({ "csv": csv })
        };
        let (code, v) = t.post("/api/answer", &serde_json::json!({ "id": q["id"], "answer": answer }));
        assert_eq!(code, 200, "{v}");
    }
    let out = t.out.clone();
    let (code, err) = t.finish();
    assert_eq!(code, 0, "{err}");
    assert_eq!(demos, 2);
    assert!(labels >= 2 && corrections >= 1, "labels {labels}, corrections {corrections}");
    replay_matches(&config, &out, &d.path().join("replayed"));
}

#[test]
fn a_remote_bind_needs_allow_remote_warns_and_an_unanswered_question_times_out() {
    let config = cfg("teach_navigation.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_alfd"))
        .args(["validate", &config, "--set", "oracle.bind=\"0.0.0.0\""])
        .current_dir(root())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("bind") && err.contains("allow_remote"), "{err}");
    let d = tempfile::tempdir().unwrap();
    let set = ["oracle.bind=\"0.0.0.0\"", "oracle.allow_remote=true", "oracle.timeout_s=1"];
    let t = start(&config, &d.path().join("run"), &set);
    let t0 = Instant::now();
    let (code, err) = t.finish();
    assert_ne!(code, 0);
    assert!(t0.elapsed() < Duration::from_secs(20));
    assert!(err.contains("no answer within timeout_s = 1 s"), "{err}");
    assert!(err.contains("validation set"), "names the question's place: {err}");
    assert!(err.contains("WARNING: serving on 0.0.0.0"), "{err}");
}

/// A pen stroke `[[t, x, y], …]` redoing `executed` (a Correction's) at `pen_hz`.
pub fn pen_stroke(executed: &serde_json::Value, pen_hz: f64) -> Vec<[f64; 3]> {
    let data = executed["data"].as_array().unwrap();
    data.chunks(2)
        .enumerate()
        .map(|(k, p)| [k as f64 / pen_hz, p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect()
}

#[test]
fn a_stroke_drawn_for_a_correction_is_resampled_at_the_skill_rate_and_replays() {
    let d = tempfile::tempdir().unwrap();
    let config = cfg("teach_skill.toml");
    let mut t = start(&config, &d.path().join("taught"), &[]);
    t.next_question().unwrap();
    let (code, world) = t.get("/api/world");
    assert_eq!(code, 200, "{world}");
    let rate = serde_json::from_str::<serde_json::Value>(&world).unwrap()["rate_hz"].as_f64().unwrap();
    let (mut demos, mut labels, mut strokes) = (0, 0, Vec::new());
    while let Some(q) = t.next_question() {
        let query = &q["query"];
        let answer = if query.get("Demonstration").is_some() {
            demos += 1;
            let csv =
                std::fs::read_to_string(root().join(format!("configs/data/recorded_handwriting/demo{demos}.csv")));
            serde_json::json!({ "csv": csv.unwrap() })
        } else if query.get("Label").is_some() {
            labels += 1;
            serde_json::json!({ "label": labels % 2 == 0 })
        } else {
            let c = &query["Correction"];
            let start_s = c["segment"]["start_s"].as_f64().unwrap();
            // malformed strokes: 400 with the reason, and the question keeps waiting
            let x = c["executed"]["data"][0].as_f64().unwrap();
            for (stroke, needle) in [
                (serde_json::json!([[0.0, x, 0.0]]), "1 sample(s)"),
                (serde_json::json!([[0.0, x, 0.0], [0.5, 1e6, 0.0]]), "far outside the motion"),
                (serde_json::json!([[0.0, x, 0.0], [0.5, "nan", 0.0]]), "sample 2"),
                (serde_json::json!([[0.0, x, 0.0], [0.004, x, 0.0]]), "less than one sample"),
            ] {
                let body = serde_json::json!({ "id": q["id"], "answer": { "stroke": stroke } });
                let (code, v) = t.post("/api/answer", &body);
                assert_eq!(code, 400, "{v}");
                assert!(v["error"].as_str().unwrap().contains(needle), "{needle}: {v}");
            }
            assert_eq!(t.next_question().unwrap()["id"], q["id"], "still waiting for the correction");
            // the pen at 60 Hz, retracing the executed segment
            let pen = pen_stroke(&c["executed"], 60.0);
            let expect = ((pen[pen.len() - 1][0] * rate) + 1e-9).floor() as usize + 1;
            let answer = serde_json::json!({ "stroke": pen });
            let (code, p) = t.post("/api/preview", &serde_json::json!({ "id": q["id"], "answer": answer }));
            assert_eq!(code, 200, "{p}");
            assert_eq!(p["samples"].as_u64().unwrap() as usize, expect, "resampled at {rate} Hz");
            let ts: Vec<f64> = p["t"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
            assert_eq!(ts.len(), expect);
            assert!((ts[0] - start_s).abs() < 1e-9, "the clock starts at the segment's start {start_s}: {}", ts[0]);
            assert!(ts.windows(2).all(|w| (w[1] - w[0] - 1.0 / rate).abs() < 1e-9), "one sample each 1/{rate} s");
            // the ends are the pen's ends
            let data = p["data"].as_array().unwrap();
            assert!((data[0].as_f64().unwrap() - pen[0][1]).abs() < 1e-12);
            strokes.push(expect);
            answer
        };
        let (code, v) = t.post("/api/answer", &serde_json::json!({ "id": q["id"], "answer": answer }));
        assert_eq!(code, 200, "{v}");
    }
    let out = t.out.clone();
    let (code, err) = t.finish();
    assert_eq!(code, 0, "{err}");
    assert!(!strokes.is_empty(), "at least one correction was drawn ({labels} labels)");
    let answers = std::fs::read_to_string(out.join("answers.jsonl")).unwrap();
    let drawn: Vec<usize> = answers
        .lines()
        .filter_map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            let c = v["answer"].get("Correction")?.clone();
            Some(c["t"].as_array().unwrap().len())
        })
        .collect();
    assert_eq!(
        drawn,
        strokes,
        "the recorded corrections are the resampled strokes: {}",
        &answers[..answers.len().min(300)]
    );
    replay_matches(&config, &out, &d.path().join("replayed"));
}

#[test]
fn a_freehand_trace_becomes_a_valid_path_and_a_stray_one_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let mut t = start(&cfg("teach_navigation.toml"), &d.path().join("run"), &[]);
    let q = t.next_question().unwrap();
    let (s, g) = (&q["query"]["start"], &q["query"]["goal"]);
    let at = |c: &serde_json::Value| (c["row"].as_i64().unwrap(), c["col"].as_i64().unwrap());
    let ((sr, sc), (gr, gc)) = (at(s), at(g));
    // a wobbly hand: one cell off S, every third cell, a step back, one cell off G
    let mut trace = vec![[(sr + 1).min(47), sc]];
    for k in 1..12 {
        let (r, c) = (sr + (gr - sr) * k / 12, sc + (gc - sc) * k / 12);
        trace.push([r, c]);
        if k == 6 {
            trace.push([sr + (gr - sr) * 5 / 12, sc + (gc - sc) * 5 / 12]);
            trace.push([r, c]);
        }
    }
    trace.push([gr, (gc + 1).min(47)]);
    let body = serde_json::json!({ "id": q["id"], "answer": { "trace": trace } });
    let (code, p) = t.post("/api/preview", &body);
    assert_eq!(code, 200, "{p}");
    let path: Vec<(i64, i64)> =
        p["path"].as_array().unwrap().iter().map(|c| (c[0].as_i64().unwrap(), c[1].as_i64().unwrap())).collect();
    assert_eq!((path[0], path[path.len() - 1]), ((sr, sc), (gr, gc)), "snapped to S and G");
    assert!(path.windows(2).all(|w| (w[0].0 - w[1].0).abs().max((w[0].1 - w[1].1).abs()) == 1), "{path:?}");
    let mut unique = path.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), path.len(), "the step back is cut: {path:?}");
    let far = serde_json::json!([[(sr + 10) % 48, (sc + 10) % 48], [gr, gc]]);
    let (code, v) = t.post("/api/answer", &serde_json::json!({ "id": q["id"], "answer": { "trace": far } }));
    assert_eq!(code, 400, "{v}");
    assert!(v["error"].as_str().unwrap().contains("cells from S"), "{v}");
    assert_eq!(t.next_question().unwrap()["id"], q["id"]);
    let (code, v) = t.post("/api/answer", &body);
    assert_eq!(code, 200, "{v}");
    let answers_so_far = t.next_question().unwrap();
    assert_eq!(answers_so_far["id"], 1, "the next question after the freehand path");
}
