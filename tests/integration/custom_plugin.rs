//! Plugins from a user's own crate: the custom-strategy example end to end.

#[path = "../../examples/custom_strategy.rs"]
#[allow(dead_code, reason = "the example's main() is not called when it is included as a module")]
mod example;

use crate::util::{outcome, root};
use std::process::ExitCode;

#[test]
fn user_strategy_runs_from_toml_through_the_cli() {
    let registry = example::registry().expect("example registry builds");
    assert!(registry.domain::<alfd::nav::Navigation>().unwrap().strategies.kinds().contains(&"longest-plan"));
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("custom");
    let cfg = root().join("examples/custom_strategy.toml");
    let code = alfd::cli::run_args(
        ["alfd", "run", cfg.to_str().unwrap(), "-q", "--out", out.to_str().unwrap(), "--set", "world.size=64"],
        &registry,
    );
    assert_eq!(code, ExitCode::SUCCESS);
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert!(csv.lines().any(|l| l.starts_with("longest-plan,")), "the custom arm ran");
    // the built-in binary does not know the kind: a config error, exit 2
    let (code, _, err) = outcome(&crate::util::alfd(&["validate", cfg.to_str().unwrap()]));
    assert_eq!(code, 2);
    assert!(err.contains("longest-plan"), "{err}");
}
