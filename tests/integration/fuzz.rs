//! Fuzzing (issue 15): the shipped configs and data, mutated, through every
//! reader of user input — the TOML config path (parse, `--set`, `--scale`,
//! suites, validate), the `.npy` loader, the recorded-demonstration CSV
//! loader and `alfd report`'s `metrics.csv` check. Each case must return (no
//! panic), within [`CASE_TIME`] (no hang), and an error must name its source
//! (the file, or the config key).
//!
//! The cases come from a fixed seed, so a run is repeatable; proptest shrinks
//! a failing one to a small input. `ALFD_FUZZ_CASES=N` runs N cases per
//! target instead of the CI default, `ALFD_FUZZ_SEED=S` another sequence.
//! Each target prints how many cases it ran and how many of them were accepted.

use alfd::framework::config::ExperimentConfig;
use alfd::framework::error::ConfigError;
use alfd::framework::experiment::{self, RunOptions};
use alfd::framework::npy;
use alfd::framework::registry::Registry;
use alfd::framework::report::{self, RunMeta, check};
use alfd::framework::suite::Suite;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

/// The most one case may take; any longer is a hang.
const CASE_TIME: Duration = Duration::from_secs(10);

fn registry() -> Arc<Registry> {
    static R: OnceLock<Arc<Registry>> = OnceLock::new();
    R.get_or_init(|| Arc::new(alfd::builtin_registry().unwrap())).clone()
}

/// Runs `f` on another thread; a panic or a run past [`CASE_TIME`] fails the case.
fn guarded<T: Send + 'static>(what: &str, f: impl FnOnce() -> T + Send + 'static) -> Result<T, TestCaseError> {
    guarded_for(CASE_TIME, what, f)
}

fn guarded_for<T: Send + 'static>(
    limit: Duration,
    what: &str,
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T, TestCaseError> {
    let (tx, rx) = std::sync::mpsc::channel();
    let handle = std::thread::Builder::new()
        .stack_size(16 << 20)
        .spawn(move || {
            let _ = tx.send(f());
        })
        .unwrap();
    match rx.recv_timeout(limit) {
        Ok(v) => {
            let _ = handle.join();
            Ok(v)
        }
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
            Err(TestCaseError::fail(format!("hang: {what} ran for more than {limit:?}")))
        }
        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
            Err(TestCaseError::fail(format!("panic in {what} (its message is printed above)")))
        }
    }
}

/// One edit of an input.
#[derive(Debug, Clone)]
enum Edit {
    /// Flip one bit of the byte at (position mod length).
    Flip(usize, u8),
    /// Insert a dictionary token at a position.
    Insert(usize, usize),
    /// Delete up to `n` bytes at a position.
    Delete(usize, usize),
    /// Replace the k-th number in the text by a dictionary token.
    Number(usize, usize),
    /// Duplicate, delete or move a line.
    DuplicateLine(usize),
    /// Delete a line.
    DeleteLine(usize),
    /// Swap two lines.
    SwapLines(usize, usize),
    /// Cut the input at a position.
    Truncate(usize),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(p, b)| Edit::Flip(p, b)),
        (any::<usize>(), any::<usize>()).prop_map(|(p, t)| Edit::Insert(p, t)),
        (any::<usize>(), 1usize..64).prop_map(|(p, n)| Edit::Delete(p, n)),
        (any::<usize>(), any::<usize>()).prop_map(|(k, t)| Edit::Number(k, t)),
        (any::<usize>(), any::<usize>()).prop_map(|(k, t)| Edit::Number(k, t)),
        any::<usize>().prop_map(Edit::DuplicateLine),
        any::<usize>().prop_map(Edit::DeleteLine),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        any::<usize>().prop_map(Edit::Truncate),
    ];
    proptest::collection::vec(edit, 1..6)
}

/// Tokens worth trying anywhere: numbers at the edges of every type,
/// TOML and CSV syntax, `.npy` header words.
const TOKENS: &[&str] = &[
    "0",
    "-1",
    "1",
    "2",
    "-0",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e9",
    "1e12",
    "1000000000000",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "0.5",
    "\"\"",
    "\"x\"",
    "\".\"",
    "\"..\"",
    "\"../x\"",
    "\"/\"",
    "\"none\"",
    "\"all\"",
    "true",
    "[]",
    "[1, 2]",
    "{}",
    "=",
    "[",
    "]",
    "[[arms]]",
    "[[suite]]",
    "[world]",
    "kind",
    "\n",
    ",",
    "\"",
    "'",
    "#",
    ".",
    "\u{0}",
    "é",
    "'<f4'",
    "'<f8'",
    "'>f8'",
    "'|u1'",
    "'<i8'",
    "'<u2'",
    "'|b1'",
    "'<c16'",
    "True",
    "False",
    "(0,)",
    "()",
    "(1, 1)",
    "(1000000000, 1000000000, 1000000000)",
    "(18446744073709551615, 2)",
    "(-1,)",
    "'fortran_order'",
    "'shape'",
    "'descr'",
];

fn apply(mut data: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    let token = |t: usize| TOKENS[t % TOKENS.len()].as_bytes();
    for e in edits {
        let len = data.len();
        let at = |p: usize| if len == 0 { 0 } else { p % (len + 1) };
        match *e {
            Edit::Flip(p, b) if len > 0 => data[p % len] ^= 1 << b,
            Edit::Flip(..) => {}
            Edit::Insert(p, t) => {
                let p = at(p);
                data.splice(p..p, token(t).iter().copied());
            }
            Edit::Delete(p, n) => {
                let p = at(p);
                data.drain(p..(p + n).min(len));
            }
            Edit::Number(k, t) => {
                let numbers = number_spans(&data);
                if !numbers.is_empty() {
                    let (a, b) = numbers[k % numbers.len()];
                    data.splice(a..b, token(t).iter().copied());
                }
            }
            Edit::DuplicateLine(k) | Edit::DeleteLine(k) | Edit::SwapLines(k, _) => {
                let mut lines: Vec<Vec<u8>> = data.split(|&c| c == b'\n').map(<[u8]>::to_vec).collect();
                let n = lines.len();
                match *e {
                    Edit::DuplicateLine(_) => {
                        let l = lines[k % n].clone();
                        lines.insert(k % n, l);
                    }
                    Edit::DeleteLine(_) if n > 1 => {
                        lines.remove(k % n);
                    }
                    Edit::SwapLines(_, j) => lines.swap(k % n, j % n),
                    _ => {}
                }
                data = lines.join(&b'\n');
            }
            Edit::Truncate(p) => data.truncate(at(p)),
        }
    }
    data
}

/// Byte ranges of the digit runs (with a leading `-` or `.`) in `data`.
fn number_spans(data: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < data.len() {
        if data[i].is_ascii_digit() {
            let start = if i > 0 && matches!(data[i - 1], b'-' | b'.') { i - 1 } else { i };
            let mut j = i;
            while j < data.len() && (data[j].is_ascii_digit() || matches!(data[j], b'.' | b'e' | b'E' | b'_')) {
                j += 1;
            }
            out.push((start, j));
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

/// The files of `dir` (recursively) whose names end in `ext`, sorted.
fn corpus(dir: &Path, ext: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.to_string_lossy().ends_with(ext) {
                let bytes = std::fs::read(&p).unwrap();
                out.push((p, bytes));
            }
        }
    }
    out.sort();
    assert!(!out.is_empty(), "no *{ext} under {}", dir.display());
    out
}

fn cases(default: u32) -> u32 {
    std::env::var("ALFD_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn runner(cases: u32) -> TestRunner {
    let seed: u64 = std::env::var("ALFD_FUZZ_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(15);
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let config = Config { cases, failure_persistence: None, max_shrink_iters: 256, ..Config::default() };
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &bytes))
}

/// Runs `cases` cases of `test` over (corpus index, edits, extra index) and
/// prints the tally; returns (cases, accepted).
fn fuzz(
    target: &str,
    cases: u32,
    corpus_len: usize,
    test: impl Fn(usize, &[Edit], usize) -> Result<bool, TestCaseError>,
) -> (usize, usize) {
    let tally = std::sync::Mutex::new((0usize, 0usize));
    let started = std::time::Instant::now();
    let strategy = (0..corpus_len, edits(), any::<usize>());
    let result = runner(cases).run(&strategy, |(i, edits, extra)| {
        let ok = test(i, &edits, extra)?;
        let mut t = tally.lock().unwrap();
        t.0 += 1;
        t.1 += usize::from(ok);
        Ok(())
    });
    let (n, ok) = *tally.lock().unwrap();
    eprintln!(
        "fuzz {target}: {n} cases ({ok} accepted, {} refused) in {:.1} s; panics 0, hangs 0, aborts 0",
        n - ok,
        started.elapsed().as_secs_f64()
    );
    if let Err(e) = result {
        panic!("fuzz {target}: {e}");
    }
    (n, ok)
}

/// Whether config error `e` names where it comes from: the file, or a key.
fn names_source(e: &ConfigError, file: &str) -> bool {
    match e {
        ConfigError::Syntax { file: f, message } => f == file && !message.is_empty(),
        ConfigError::UnknownKind { key, .. }
        | ConfigError::MissingKind { key, .. }
        | ConfigError::InvalidValue { key, .. }
        | ConfigError::Schema { key, .. } => !key.trim().is_empty(),
        // `--set KEY=VALUE: …`, `FILE: …` or `KEY.PATH: …`
        ConfigError::Usage(m) => {
            m.contains(file)
                || m.starts_with("--set ")
                || m.split_once(": ").is_some_and(|(k, _)| !k.is_empty() && !k.contains(char::is_whitespace))
        }
        ConfigError::InMember { source, .. } => names_source(source, file),
        _ => false,
    }
}

/// `--set` overrides worth trying: counts, paths, names, types.
const OVERRIDES: &[&str] = &[
    "seed=1",
    "repetitions=0",
    "repetitions=1000000000000",
    "threads=0",
    "threads=100000",
    "name=\"..\"",
    "name=\"a/b\"",
    "world.size=1",
    "world.size=0",
    "world.size=-1",
    "world.size=1e9",
    "world.size=\"x\"",
    "arms[0].rounds=1000000000",
    "arms[0].batch=0",
    "arms[0].batch=1000000000000",
    "arms[9].rounds=1",
    "arms[0].strategy.kind=\"nope\"",
    "arms[0].strategy.candidates=1000000000000",
    "arms[0].strategy.bags=100000000",
    "seed_set.size=1000000000",
    "learner.iterations=1000000000",
    "learner=[1, 2]",
    "learner.kind=3",
    "output.maps=\"none\"",
    "output.maps=[0, 1]",
    "output.compare=\"nothing\"",
    "design.kind=\"subsets\"",
    "design.sizes=[]",
    "scale=\"small\"",
    "scale=\"huge\"",
    "evaluation.validation_pairs=0",
    "world.features=\"/dev/null\"",
    "=3",
    "a..b=1",
    "arms[=1",
    "no_equals_sign",
];

fn config_case(text: Vec<u8>, file: String, overrides: Vec<String>) -> Result<bool, String> {
    let text = String::from_utf8_lossy(&text).into_owned();
    let registry = registry();
    let check = |e: &ConfigError| {
        if names_source(e, &file) { Ok(false) } else { Err(format!("error names no file or key: {e:?}")) }
    };
    match Suite::parse(&text, &file, "fuzzed", &overrides) {
        Err(e) => check(&e),
        Ok(Some(suite)) => match suite.validate(&registry) {
            Ok(_) => Ok(true),
            Err(e) => check(&e),
        },
        Ok(None) => match ExperimentConfig::parse(&text, &file, &overrides) {
            Err(e) => check(&e),
            Ok(cfg) => match experiment::validate(&cfg, &registry) {
                Ok(_) => Ok(true),
                Err(e) => check(&e),
            },
        },
    }
}

#[test]
fn fuzz_config_parse_set_and_validate() {
    let corpus = Arc::new(corpus(&crate::util::root().join("configs"), ".toml"));
    let n = corpus.len();
    let (ran, _) = fuzz("config (TOML + --set + validate)", cases(15000), n, |i, edits, extra| {
        let (path, bytes) = &corpus[i];
        let text = apply(bytes.clone(), edits);
        let file = path.display().to_string();
        // 0 to 2 overrides from the dictionary
        let overrides: Vec<String> =
            (0..extra % 3).map(|k| OVERRIDES[(extra / 3 + k * 7) % OVERRIDES.len()].to_string()).collect();
        let what = format!("{file} with edits {edits:?} and --set {overrides:?}");
        let outcome = guarded(&what, move || config_case(text, file, overrides))?;
        outcome.map_err(|m| TestCaseError::fail(format!("{what}: {m}")))
    });
    assert!(ran > 0);
}

#[test]
fn fuzz_npy_loader() {
    let mut corpus = corpus(&crate::util::root().join("configs/data"), ".npy");
    // small arrays too, so that edits reach the data and not only the header
    corpus.push((PathBuf::from("small_f64.npy"), npy::encode(&[2, 3], &[1.0f64, 2.0, 3.0, 4.0, 5.0, 6.0])));
    corpus.push((PathBuf::from("small_f32.npy"), npy::encode(&[3], &[1.0f32, -2.0, 0.5])));
    let corpus = Arc::new(corpus);
    let n = corpus.len();
    fuzz(".npy loader", cases(8000), n, |i, edits, extra| {
        let (path, bytes) = &corpus[i];
        let data = apply(bytes.clone(), edits);
        let file = path.clone();
        let what = format!("{} with edits {edits:?}", file.display());
        let outcome = guarded(&what, move || {
            let r = if extra % 2 == 0 {
                npy::parse::<f32>(&data, &file).map(|a| a.data.len())
            } else {
                npy::parse::<f64>(&data, &file).map(|a| a.data.len())
            };
            match r {
                Ok(_) => Ok(true),
                Err(e) if e.to_string().contains(&*file.to_string_lossy()) => Ok(false),
                Err(e) => Err(format!("error does not name the file: {e}")),
            }
        })?;
        outcome.map_err(|m| TestCaseError::fail(format!("{what}: {m}")))
    });
}

#[test]
fn fuzz_recorded_demonstration_csv() {
    let corpus = Arc::new(corpus(&crate::util::root().join("configs/data"), ".csv"));
    let n = corpus.len();
    fuzz("demonstration CSV loader", cases(12000), n, |i, edits, _| {
        let (path, bytes) = &corpus[i];
        let data = apply(bytes.clone(), edits);
        let file = path.clone();
        let what = format!("{} with edits {edits:?}", file.display());
        let outcome = guarded(&what, move || {
            let text = String::from_utf8_lossy(&data);
            match alfd_worlds::skill::recorded::parse_csv(&text, &file) {
                Ok(_) => Ok(true),
                Err(e) if e.to_string().contains(&*file.to_string_lossy()) => Ok(false),
                Err(e) => Err(format!("error does not name the file: {e}")),
            }
        })?;
        outcome.map_err(|m| TestCaseError::fail(format!("{what}: {m}")))
    });
}

/// A real run folder (tiny navigation and skill runs), made once.
fn run_folders() -> &'static Vec<PathBuf> {
    static RUNS: OnceLock<(tempfile::TempDir, Vec<PathBuf>)> = OnceLock::new();
    &RUNS
        .get_or_init(|| {
            let d = tempfile::tempdir().unwrap();
            let mut out = Vec::new();
            let subsets =
                format!("{}\n[design]\nkind = \"subsets\"\nsizes = [2, 4]\nsubsets = 2\n", crate::util::TINY_NAV);
            for (name, text) in [("nav", crate::util::TINY_NAV.to_string()), ("subsets", subsets)] {
                let cfg = ExperimentConfig::parse(&text, name, &[]).unwrap();
                let dir = d.path().join(name);
                let options = RunOptions { out: dir.clone(), force: false, resume: false, progress: false };
                experiment::run(&cfg, &registry(), &options).unwrap();
                out.push(dir);
            }
            (d, out)
        })
        .1
}

#[test]
fn fuzz_report_metrics_csv_check() {
    let runs = run_folders();
    let mut corpus = Vec::new();
    for dir in runs {
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
        let meta: RunMeta = serde_json::from_value(manifest["report"].clone()).unwrap();
        let expected = check::Expected::of(&manifest, &meta);
        let path = dir.join("metrics.csv");
        let bytes = std::fs::read(&path).unwrap();
        // the unedited file passes
        assert!(check::check_csv(&bytes, &path, &expected).is_ok());
        corpus.push((path, bytes, expected, meta));
    }
    let corpus = Arc::new(corpus);
    let n = corpus.len();
    fuzz("report's metrics.csv check", cases(15000), n, |i, edits, _| {
        let (path, bytes, expected, meta) = corpus[i].clone();
        let data = apply(bytes, edits);
        let what = format!("{} with edits {edits:?}", path.display());
        let outcome = guarded(&what, move || match check::check_csv(&data, &path, &expected) {
            Ok(rows) => {
                // accepted rows belong to the run: its summary is built from them
                let summary = report::summary_markdown(&meta, &rows);
                if summary.is_empty() { Err("an empty summary".into()) } else { Ok(true) }
            }
            Err(e) if e.to_string().contains(&*path.to_string_lossy()) => Ok(false),
            Err(e) => Err(format!("error does not name the file: {e}")),
        })?;
        outcome.map_err(|m| TestCaseError::fail(format!("{what}: {m}")))
    });
}

#[test]
fn the_harness_catches_panics_and_hangs() {
    assert_eq!(guarded_for(Duration::from_secs(5), "sum", || 2 + 2).unwrap(), 4);
    let e = guarded_for::<()>(Duration::from_secs(5), "boom", || panic!("deliberate")).unwrap_err();
    assert!(e.to_string().contains("panic in boom"), "{e}");
    let e = guarded_for(Duration::from_millis(50), "spin", || std::thread::sleep(Duration::from_secs(1))).unwrap_err();
    assert!(e.to_string().contains("hang: spin"), "{e}");
    // the edits reach numbers, lines and bytes
    let text = b"a = 12\nb = 3.5\n".to_vec();
    assert_eq!(apply(text.clone(), &[Edit::Number(1, 1)]), b"a = 12\nb = -1\n");
    assert_eq!(apply(text.clone(), &[Edit::DeleteLine(0)]), b"b = 3.5\n");
    assert_eq!(apply(text, &[Edit::Truncate(3)]), b"a =");
}
