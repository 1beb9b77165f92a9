//! A third domain from a user's own crate: the line-domain example, run from
//! its TOML file through the same command line, with the normal outputs.

#[path = "../../examples/line_domain.rs"]
#[allow(dead_code, reason = "the example's main() is not called when it is included as a module")]
mod example;

use crate::util::{files, outcome, root, write_config};
use std::path::Path;
use std::process::ExitCode;

fn run(registry: &alfd::framework::registry::Registry, cfg: &Path, out: &Path, extra: &[&str]) -> ExitCode {
    let mut args = vec!["alfd", "run", cfg.to_str().unwrap(), "-q", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    alfd::cli::run_args(args, registry)
}

/// Mean of `metric` over the repetitions at `arm`'s last round.
fn final_mean(csv: &str, arm: &str, metric: &str) -> f64 {
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    let last = rows.iter().filter(|r| r[0] == arm).map(|r| r[2].parse::<usize>().unwrap()).max().unwrap();
    let v: Vec<f64> = rows
        .iter()
        .filter(|r| r[0] == arm && r[2].parse::<usize>().unwrap() == last && r[4] == metric)
        .map(|r| r[5].parse().unwrap())
        .collect();
    assert!(!v.is_empty(), "{arm} has no {metric} at round {last}");
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn user_domain_runs_from_toml_with_the_normal_outputs() {
    let registry = example::registry().expect("example registry builds");
    assert!(registry.domains().any(|d| d.name() == "line"));
    let d = tempfile::tempdir().unwrap();
    let cfg = root().join("examples/line_domain.toml");
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    assert_eq!(run(&registry, &cfg, &a, &[]), ExitCode::SUCCESS);
    for f in
        ["metrics.csv", "summary.md", "manifest.json", "plots/learning_curve.png", "training_sets/random/rep0.json"]
    {
        assert!(a.join(f).is_file(), "{f} is missing");
    }
    let csv = std::fs::read_to_string(a.join("metrics.csv")).unwrap();
    // 6 repetitions x 2 arms x 7 rounds x (2 metrics + readings + queries)
    assert_eq!(csv.lines().count(), 1 + 6 * 2 * 7 * 4, "{csv}");
    let summary = std::fs::read_to_string(a.join("summary.md")).unwrap();
    assert!(summary.contains("farthest-point") && summary.contains("rmse"), "{summary}");
    let manifest = std::fs::read_to_string(a.join("manifest.json")).unwrap();
    assert!(manifest.contains("\"line\"") && manifest.contains("line.strategy"), "{manifest}");
    // points spread over the line beat uniform random ones at the same budget
    let (spread, random) = (final_mean(&csv, "farthest-point", "rmse"), final_mean(&csv, "random", "rmse"));
    assert!(spread < random, "farthest-point rmse {spread} should beat random {random}");
    // same config and seed, another thread count: the same files
    assert_eq!(run(&registry, &cfg, &b, &["--set", "threads=1"]), ExitCode::SUCCESS);
    let strip = |v: Vec<(String, Vec<u8>)>| v.into_iter().filter(|(n, _)| n != "manifest.json").collect::<Vec<_>>();
    assert_eq!(strip(files(&a)), strip(files(&b)), "outputs depend on the thread count");
}

#[test]
fn user_domain_refuses_other_domains_tools_and_is_unknown_to_the_plain_binary() {
    let registry = example::registry().unwrap();
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("examples/line_domain.toml")).unwrap();
    let cfg = write_config(d.path(), "planned.toml", &format!("{text}\n[planner]\nkind = \"dijkstra\"\n"));
    let err = alfd::framework::experiment::validate(
        &alfd::framework::config::ExperimentConfig::load(Path::new(&cfg), &[]).unwrap(),
        &registry,
    )
    .unwrap_err();
    assert_eq!(err.to_string(), "planner: the line domain has no planner", "{err}");
    // the built-in binary does not know the world kind: a config error naming it
    let plain = root().join("examples/line_domain.toml");
    let (code, _, err) = outcome(&crate::util::alfd(&["validate", plain.to_str().unwrap()]));
    assert_eq!(code, 2);
    assert!(err.contains("hidden-wave"), "{err}");
}

/// Times the `counted` strategy's params were parsed and validated, and
/// times a `counted` strategy was built.
static PARSED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
static BUILT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

alfd::framework::params! {
    #[derive(Debug, Clone, PartialEq)]
    struct CountedParams {
        /// unused
        level: f64 = 0.0,
    }
}
impl alfd::framework::params::Params for CountedParams {
    fn validate(&self) -> Result<(), alfd::framework::error::ParamError> {
        PARSED.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        Ok(())
    }
}

/// Issue 14 part 3: a plugin table is parsed once per run, however many
/// repetitions, arms and rounds build a strategy from it.
#[test]
fn plugin_tables_are_parsed_once_per_run_not_per_arm_or_repetition() {
    use alfd::framework::prelude::*;
    use std::sync::atomic::Ordering::SeqCst;
    struct Counted;
    impl QueryStrategy<example::Line> for Counted {
        fn name(&self) -> &'static str {
            "counted"
        }
        fn select(
            &mut self,
            _ctx: &QueryContext<'_, example::Line>,
            budget: usize,
            _rng: &mut StreamRng,
        ) -> Result<Vec<example::Probe>, PluginError> {
            Ok((0..budget).map(|i| example::Probe { x: (i as f64 + 0.5) / budget as f64 }).collect())
        }
    }
    let mut registry = example::registry().unwrap();
    let line = registry.domain_mut::<example::Line>().unwrap();
    line.strategies
        .add("counted", "fixed probes; counts its parses", |_: CountedParams, _| {
            BUILT.fetch_add(1, SeqCst);
            Ok(Box::new(Counted) as Box<dyn QueryStrategy<example::Line>>)
        })
        .unwrap();
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("examples/line_domain.toml")).unwrap();
    let cfg = write_config(d.path(), "counted.toml", &text.replace("kind = \"farthest-point\"", "kind = \"counted\""));
    let mut counts = Vec::new();
    for reps in [1, 5] {
        let (parsed, built) = (PARSED.load(SeqCst), BUILT.load(SeqCst));
        let out = d.path().join(format!("reps{reps}"));
        assert_eq!(
            run(&registry, Path::new(&cfg), &out, &["--set", &format!("repetitions={reps}")]),
            ExitCode::SUCCESS
        );
        counts.push((PARSED.load(SeqCst) - parsed, BUILT.load(SeqCst) - built));
    }
    let [(parsed1, built1), (parsed5, built5)] = counts[..] else { unreachable!() };
    assert_eq!(parsed1, parsed5, "parses grow with the repetitions: {counts:?}");
    assert!(parsed1 <= 2, "the table is parsed {parsed1} times in one run (resolve, then at most the CLI's check)");
    assert!(built5 > built1, "each repetition's arm builds its own strategy: {counts:?}");
}
