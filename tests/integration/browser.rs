//! The teaching pages in a real headless Chromium, driven over WebDriver
//! (plain HTTP JSON calls to /usr/bin/chromedriver): clicks on the map,
//! buttons, a file upload, screenshots. Skipped, with the reason printed,
//! where chromedriver is not installed (`apt-get install chromium chromium-driver`).
//!
//! `ALFD_SCREENSHOTS=DIR` saves the pages' screenshots there (docs/img was
//! made so); otherwise they go to a temporary folder and are only checked
//! to be PNGs.

use crate::util::root;
use crate::web::{Taught, detour, http, http_within, pen_stroke, replay_matches, start};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const CHROMEDRIVER: &str = "/usr/bin/chromedriver";
const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

struct Browser {
    driver: Child,
    addr: String,
    session: String,
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = http(&self.addr, "DELETE", &format!("/session/{}", self.session), &[], b"");
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

impl Browser {
    /// A headless Chromium session, or `None` (reason printed) without chromedriver.
    fn open() -> Option<Browser> {
        if !Path::new(CHROMEDRIVER).exists() {
            println!("SKIPPED: {CHROMEDRIVER} is missing (apt-get install -y chromium chromium-driver)");
            return None;
        }
        let port = free_port();
        let driver = Command::new(CHROMEDRIVER)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let addr = format!("127.0.0.1:{port}");
        let t0 = Instant::now();
        while std::net::TcpStream::connect(&addr).is_err() {
            assert!(t0.elapsed() < Duration::from_secs(10), "chromedriver did not listen on {addr}");
            std::thread::sleep(Duration::from_millis(20));
        }
        let mut options = json!({ "args": ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1180,900"] });
        if Path::new("/usr/bin/chromium").exists() {
            options["binary"] = "/usr/bin/chromium".into();
        }
        let caps =
            json!({ "capabilities": { "alwaysMatch": { "browserName": "chrome", "goog:chromeOptions": options } } });
        let mut b = Browser { driver, addr, session: String::new() };
        let v = b.call("POST", "/session", &caps);
        b.session = v["sessionId"].as_str().unwrap_or_else(|| panic!("no session: {v}")).to_string();
        Some(b)
    }

    fn call(&self, method: &str, path: &str, body: &Value) -> Value {
        let path = if self.session.is_empty() { path.to_string() } else { format!("/session/{}{path}", self.session) };
        let bytes = if method == "GET" { Vec::new() } else { body.to_string().into_bytes() };
        // WebDriver calls start Chromium and render pages: generous under a loaded machine
        let headers = [("Content-Type", "application/json")];
        let (code, text) = http_within(&self.addr, (method, &path), &headers, &bytes, Duration::from_secs(180));
        let v: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}: {text}"));
        assert_eq!(code, 200, "{method} {path}: {v}");
        v["value"].clone()
    }

    fn run(&self, script: &str) -> Value {
        self.call("POST", "/execute/sync", &json!({ "script": script, "args": [] }))
    }

    fn find(&self, css: &str) -> String {
        let v = self.call("POST", "/element", &json!({ "using": "css selector", "value": css }));
        v[ELEMENT].as_str().unwrap().to_string()
    }

    fn click(&self, css: &str) {
        let e = self.find(css);
        self.call("POST", &format!("/element/{e}/click"), &json!({}));
    }

    /// A real mouse click at viewport pixel (x, y).
    fn click_at(&self, x: f64, y: f64) {
        let actions = json!({ "actions": [{ "type": "pointer", "id": "mouse", "parameters": { "pointerType": "mouse" }, "actions": [
            { "type": "pointerMove", "duration": 0, "x": x.round() as i64, "y": y.round() as i64, "origin": "viewport" },
            { "type": "pointerDown", "button": 0 },
            { "type": "pointerUp", "button": 0 },
        ] }] });
        self.call("POST", "/actions", &actions);
    }

    /// A real drag: the pointer goes down at the first viewport pixel,
    /// moves through the others (`step_ms` each) and goes up at the last.
    fn drag(&self, points: &[(f64, f64)], step_ms: u64) {
        let at = |&(x, y): &(f64, f64)| (x.round() as i64, y.round() as i64);
        let (x0, y0) = at(&points[0]);
        let mut acts = vec![
            json!({ "type": "pointerMove", "duration": 0, "x": x0, "y": y0, "origin": "viewport" }),
            json!({ "type": "pointerDown", "button": 0 }),
        ];
        for p in &points[1..] {
            let (x, y) = at(p);
            acts.push(json!({ "type": "pointerMove", "duration": step_ms, "x": x, "y": y, "origin": "viewport" }));
        }
        acts.push(json!({ "type": "pointerUp", "button": 0 }));
        let actions = json!({ "actions": [{ "type": "pointer", "id": "pen", "parameters": { "pointerType": "mouse" }, "actions": acts }] });
        self.call("POST", "/actions", &actions);
        self.call("DELETE", "/actions", &json!({}));
    }

    fn upload(&self, css: &str, file: &Path) {
        let e = self.find(css);
        self.call("POST", &format!("/element/{e}/value"), &json!({ "text": file.to_str().unwrap() }));
    }

    /// Waits for `script` to return true.
    fn wait(&self, script: &str, what: &str) {
        let t0 = Instant::now();
        while self.run(script) != Value::Bool(true) {
            assert!(t0.elapsed() < Duration::from_secs(20), "timed out waiting for {what}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn screenshot(&self, file: &Path) {
        let png = base64_decode(self.call("GET", "/screenshot", &json!({})).as_str().unwrap());
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "a PNG");
        std::fs::write(file, png).unwrap();
    }

    /// Waits for question `id` on the page; false when the run ended first.
    fn next(&self, taught: &mut Taught, id: usize) -> bool {
        let t0 = Instant::now();
        let ready = format!(
            "return !!alfd.state.question && alfd.state.question.id === {id} && document.body.dataset.question === '{id}'"
        );
        loop {
            if self.run(&ready) == Value::Bool(true) {
                return true;
            }
            if taught.child.try_wait().unwrap().is_some() {
                return false;
            }
            assert!(t0.elapsed() < Duration::from_secs(20), "question {id} never showed");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=' && !c.is_ascii_whitespace()).map(val).collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for c in bytes.chunks(4) {
        let n = c.iter().enumerate().fold(0u32, |acc, (i, &v)| acc | (u32::from(v) << (18 - 6 * i)));
        out.extend(&n.to_be_bytes()[1..c.len()]);
    }
    out
}

fn shots(tmp: &Path) -> PathBuf {
    std::env::var_os("ALFD_SCREENSHOTS").map(PathBuf::from).unwrap_or_else(|| tmp.to_path_buf())
}

fn page_load(b: &Browser, url: &str) {
    let t0 = Instant::now();
    b.call("POST", "/url", &json!({ "url": url }));
    let nav = t0.elapsed();
    b.wait("return document.body.dataset.question !== undefined", "the first question");
    let load = b.run("const t = performance.timing; return t.loadEventEnd - t.navigationStart;");
    println!(
        "web-teacher page: load event {load} ms after navigation start, WebDriver navigate {:.0} ms, first question drawn {:.0} ms",
        nav.as_secs_f64() * 1000.0,
        t0.elapsed().as_secs_f64() * 1000.0
    );
}

#[test]
fn a_person_in_chromium_draws_paths_by_clicking_and_freehand_and_the_run_replays() {
    let Some(b) = Browser::open() else { return };
    let d = tempfile::tempdir().unwrap();
    let cfg = root().join("configs/teach_navigation.toml").to_string_lossy().into_owned();
    let mut t = start(&cfg, &d.path().join("taught"), &[]);
    page_load(&b, &t.url);
    let mut id = 0;
    while b.next(&mut t, id) {
        let q = b.run("return alfd.state.question");
        let w = b.run("return { rows: alfd.state.world.rows, cols: alfd.state.world.cols }");
        let cell = detour(&q, w["rows"].as_u64().unwrap(), w["cols"].as_u64().unwrap());
        let client = |r: f64, c: f64| {
            let at = b.run(&format!("return alfdNav.cellToClient({r}, {c})"));
            (at[0].as_f64().unwrap(), at[1].as_f64().unwrap())
        };
        if id % 2 == 1 {
            // freehand: draw mode on, drag from S over the detour cell to G
            b.click("#drawmode");
            let (s, g) = (&q["query"]["start"], &q["query"]["goal"]);
            let cellf = |c: &Value, k: &str| c[k].as_f64().unwrap();
            let (s, g) = ((cellf(s, "row"), cellf(s, "col")), (cellf(g, "row"), cellf(g, "col")));
            let (m, steps) = ((cell[0] as f64, cell[1] as f64), 8);
            let mut pts = Vec::new();
            for (a, z) in [(s, m), (m, g)] {
                for k in 0..steps {
                    let u = k as f64 / steps as f64;
                    pts.push(client(a.0 + (z.0 - a.0) * u, a.1 + (z.1 - a.1) * u));
                }
            }
            pts.push(client(g.0, g.1));
            b.drag(&pts, 10);
            b.wait(
                &format!("const p = alfdNav.path(); return alfdNav.trace.length > 3 && !!p && p.some(c => c[0] === {} && c[1] === {}) && alfdNav.waypoints.length === 0", cell[0], cell[1]),
                "the traced path through the detour cell from the server",
            );
            if id == 1 {
                b.screenshot(&shots(d.path()).join("teach_navigation_draw.png"));
            }
        } else {
            let at = client(cell[0] as f64, cell[1] as f64);
            b.click_at(at.0, at.1);
            b.wait(
                &format!("const w = alfdNav.waypoints; return w.length === 1 && w[0][0] === {} && w[0][1] === {} && !!alfdNav.path()", cell[0], cell[1]),
                "the clicked waypoint and the server's path",
            );
            if id == 0 {
                b.screenshot(&shots(d.path()).join("teach_navigation.png"));
            }
        }
        b.click("#submit");
        id += 1;
    }
    let out = t.out.clone();
    let (code, err) = t.finish();
    assert_eq!(code, 0, "{err}");
    assert_eq!(id, 6, "6 questions answered in the browser");
    let answers = std::fs::read_to_string(out.join("answers.jsonl")).unwrap();
    assert_eq!(answers.lines().count(), 6);
    // every answer, clicked or freehand, is recorded as a grid path
    for (i, l) in answers.lines().enumerate() {
        let v: Value = serde_json::from_str(l).unwrap();
        let path = v["answer"]["path"].as_array().unwrap_or_else(|| panic!("line {}: {l}", i + 1));
        assert!(path.len() >= 2, "line {}: {l}", i + 1);
    }
    replay_matches(&cfg, &out, &d.path().join("replayed"));
}

#[test]
fn a_person_in_chromium_uploads_demonstrations_answers_yes_and_no_and_draws_a_correction() {
    let Some(b) = Browser::open() else { return };
    let d = tempfile::tempdir().unwrap();
    let cfg = root().join("configs/teach_skill.toml").to_string_lossy().into_owned();
    let mut t = start(&cfg, &d.path().join("taught"), &[]);
    page_load(&b, &t.url);
    let (mut id, mut demos, mut labels, mut corrections, mut drawn) = (0, 0, 0, 0, 0);
    while b.next(&mut t, id) {
        let q = b.run("return alfd.state.question.query");
        if q.get("Label").is_some() {
            labels += 1;
            // play back to the middle of the segment, as a person would scrub
            b.run("const s = document.getElementById('play'); s.value = Math.floor(s.max / 2); s.dispatchEvent(new Event('input')); return true");
            if labels == 1 {
                b.screenshot(&shots(d.path()).join("teach_skill.png"));
            }
            b.click(if labels == 1 { "#no" } else { "#yes" });
        } else if q.get("Correction").is_some() && corrections == 0 {
            // the first correction drawn with the pen on the pad, over the guide
            corrections += 1;
            drawn += 1;
            let pen = pen_stroke(&q["Correction"]["executed"], 60.0);
            b.run("document.getElementById('pad').scrollIntoView({ block: 'nearest' }); return true");
            let pts: Vec<(f64, f64)> = pen
                .iter()
                .step_by(2)
                .map(|p| {
                    let at = b.run(&format!("return alfdSkill.padToClient({}, {})", p[1], p[2]));
                    (at[0].as_f64().unwrap(), at[1].as_f64().unwrap())
                })
                .collect();
            let t0 = Instant::now();
            b.drag(&pts, 20);
            b.wait("const r = alfdSkill.resampled(); return !!r && r.samples >= 2", "the server's resampled stroke");
            let r = b.run("const r = alfdSkill.resampled(); return { n: r.samples, t0: r.t[0], t1: r.t[r.samples - 1], pen: alfdSkill.stroke.length, dur: alfdSkill.stroke[alfdSkill.stroke.length - 1][0] }");
            println!(
                "web-teacher stroke: {} pointer moves dragged in {:.0} ms; page recorded {} pen samples over {:.3} s, server resampled {} samples at the world's rate, t = {:.3}..{:.3} s",
                pts.len(),
                t0.elapsed().as_secs_f64() * 1000.0,
                r["pen"],
                r["dur"].as_f64().unwrap(),
                r["n"],
                r["t0"].as_f64().unwrap(),
                r["t1"].as_f64().unwrap()
            );
            let start_s = q["Correction"]["segment"]["start_s"].as_f64().unwrap();
            assert!((r["t0"].as_f64().unwrap() - start_s).abs() < 1e-9, "clock moved to the segment start: {r}");
            b.screenshot(&shots(d.path()).join("teach_stroke.png"));
            b.click("#send-stroke");
        } else {
            let file = if q.get("Demonstration").is_some() {
                demos += 1;
                root().join(format!("configs/data/recorded_handwriting/demo{demos}.csv"))
            } else {
                corrections += 1;
                // redo the segment as it was executed
                let ex = &q["Correction"]["executed"];
                let names: Vec<&str> = ex["names"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
                let (ts, data) = (ex["t"].as_array().unwrap(), ex["data"].as_array().unwrap());
                let mut csv = format!("t,{}\n", names.join(","));
                for (i, ti) in ts.iter().enumerate() {
                    let row: Vec<String> = (0..names.len()).map(|j| data[i * names.len() + j].to_string()).collect();
                    csv.push_str(&format!("{},{}\n", ti.as_f64().unwrap(), row.join(",")));
                }
                let f = d.path().join(format!("correction{corrections}.csv"));
                std::fs::write(&f, csv).unwrap();
                if corrections == 1 {
                    b.screenshot(&shots(d.path()).join("teach_skill_correction.png"));
                }
                f
            };
            b.upload("#csvfile", &file);
            b.wait("return document.getElementById('csv').value.startsWith('t,')", "the uploaded CSV in the text box");
            b.click("#send-csv");
        }
        id += 1;
    }
    let out = t.out.clone();
    let (code, err) = t.finish();
    assert_eq!(code, 0, "{err}");
    assert_eq!(demos, 2);
    assert!(labels >= 2 && corrections >= 1 && drawn == 1, "labels {labels}, corrections {corrections}");
    replay_matches(&cfg, &out, &d.path().join("replayed"));
}
