//! The registry: every plugin documented, buildable from its defaults, used by a shipped config.

use crate::util::root;
use alfd::framework::config::PluginSpec;
use alfd::framework::registry::{PluginTable, Registry};

fn config_text() -> String {
    let mut text = String::new();
    let mut stack = vec![root().join("configs")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                text.push_str(&std::fs::read_to_string(p).unwrap());
            }
        }
    }
    text
}

fn check_table<T: ?Sized + 'static>(
    t: &PluginTable<T>,
    registry: &Registry,
    configs: &str,
    problems: &mut Vec<String>,
) {
    for e in t.entries() {
        let kind = e.kind();
        if e.summary().trim().is_empty() {
            problems.push(format!("{} {kind}: no summary", t.role()));
        }
        for field in e.defaults().keys() {
            if !e.docs().iter().any(|(n, d)| n == field && !d.trim().is_empty()) {
                problems.push(format!("{} {kind}: parameter `{field}` has no DOCS entry", t.role()));
            }
        }
        let mut table = e.defaults().clone();
        table.insert("kind".into(), toml::Value::String(kind.into()));
        // A plugin whose defaults cannot build (a raster world needs its
        // files) must say which key to set; it is built by a shipped config.
        if let Err(err) = t.build(&PluginSpec::from_table(table), registry, "test")
            && !err.to_string().starts_with("test.")
        {
            problems.push(format!("{} {kind}: build(defaults) fails without naming a key: {err}", t.role()));
        }
        let used = configs.contains(&format!("kind = \"{kind}\"")) || configs.contains(&format!("kind = '{kind}'"));
        if !used {
            problems.push(format!("{} {kind}: no config under configs/ uses it", t.role()));
        }
    }
}

#[test]
fn every_registered_plugin_is_documented_buildable_and_used() {
    let r = alfd::builtin_registry().expect("built-in registry has no duplicates");
    let configs = config_text();
    let mut problems = Vec::new();
    check_table(&r.navigation.worlds, &r, &configs, &mut problems);
    check_table(&r.navigation.oracles, &r, &configs, &mut problems);
    check_table(&r.navigation.learners, &r, &configs, &mut problems);
    check_table(&r.navigation.strategies, &r, &configs, &mut problems);
    check_table(&r.navigation.evaluators, &r, &configs, &mut problems);
    check_table(&r.skill.worlds, &r, &configs, &mut problems);
    check_table(&r.skill.oracles, &r, &configs, &mut problems);
    check_table(&r.skill.learners, &r, &configs, &mut problems);
    check_table(&r.skill.strategies, &r, &configs, &mut problems);
    check_table(&r.skill.evaluators, &r, &configs, &mut problems);
    check_table(&r.planners, &r, &configs, &mut problems);
    check_table(&r.densities, &r, &configs, &mut problems);
    assert!(problems.is_empty(), "registry problems:\n{}", problems.join("\n"));
}

#[test]
fn config_guide_matches_the_registry() {
    let r = alfd::builtin_registry().unwrap();
    let generated = alfd::cli::plugins_markdown(&r);
    let guide = std::fs::read_to_string(root().join("docs/guide.md")).unwrap();
    assert!(
        guide.contains(&generated),
        "docs/guide.md is out of date: regenerate its reference section with `cargo run -- plugins --markdown`"
    );
}
