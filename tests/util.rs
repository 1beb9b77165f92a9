//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the `alfd` binary with `args` from the repository root.
pub fn alfd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_alfd")).args(args).current_dir(root()).output().expect("the alfd binary runs")
}

/// Exit code, stdout, stderr.
pub fn outcome(o: &Output) -> (i32, String, String) {
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

/// Writes `text` as a config file in `dir` and returns its path as a string.
pub fn write_config(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("temp dir is writable");
    p.to_string_lossy().into_owned()
}

/// Every file under `dir` (relative path → bytes), sorted.
pub fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<(String, Vec<u8>)>) {
        let mut entries: Vec<_> =
            std::fs::read_dir(d).expect("readable dir").map(|e| e.expect("entry").path()).collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                let rel = p.strip_prefix(base).expect("under base").to_string_lossy().into_owned();
                out.push((rel, std::fs::read(&p).expect("readable file")));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out
}

/// A tiny navigation config (64² world, 2 arms, 2 rounds) for CLI tests.
pub const TINY_NAV: &str = r#"
name = "tiny"
seed = 5
repetitions = 2
[world]
kind = "synthetic-terrain"
size = 64
[evaluation]
kind = "navigation-metrics"
validation_pairs = 8
[learner]
kind = "learch"
iterations = 6
[seed_set]
size = 2
[[arms]]
name = "random"
rounds = 2
batch = 2
[arms.strategy]
kind = "random"
[[arms]]
name = "expert"
rounds = 2
batch = 2
[arms.strategy]
kind = "expert-choice"
"#;

/// A tiny subsets-design navigation config (expert-choice, novelty, and qbb
/// seeded from novelty; sizes 2-4) with the given name, seed, repetitions and
/// threads: the resume and sharded-run tests share it.
pub fn tiny_subsets(name: &str, seed: u64, repetitions: usize, threads: usize) -> String {
    format!("name = \"{name}\"\nseed = {seed}\nrepetitions = {repetitions}\nthreads = {threads}\n{}", TINY_SUBSETS_BODY)
}

const TINY_SUBSETS_BODY: &str = include_str!("data/tiny_subsets_body.toml");
