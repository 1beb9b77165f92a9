//! The registry: every plugin documented, buildable from its defaults, used by a shipped config.

use crate::util::root;
use alfd::framework::config::PluginSpec;
use alfd::framework::registry::{Registry, RoleTable};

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

/// The integer-valued keys of a params table (nested tables as `a.b`; lists
/// of integers too), leaving out nested plugin tables (they hold a `kind`
/// and are checked as plugins of their own).
fn integer_fields(t: &toml::Table, prefix: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (k, v) in t {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Integer(_) => out.push(key),
            toml::Value::Array(a) if a.iter().any(toml::Value::is_integer) => out.push(key),
            toml::Value::Table(inner) if !inner.contains_key("kind") => out.extend(integer_fields(inner, &key)),
            _ => {}
        }
    }
    out
}

/// Far beyond every maximum, yet a valid `u32`.
const HUGE: i64 = 3_000_000_000;

/// Sets the integer (or each integer of the list) at `path` (`a.b`) to [`HUGE`].
fn set_huge(t: &mut toml::Table, path: &str) {
    let (head, rest) = path.split_once('.').map_or((path, None), |(h, r)| (h, Some(r)));
    match (t.get_mut(head), rest) {
        (Some(toml::Value::Table(inner)), Some(rest)) => set_huge(inner, rest),
        (Some(toml::Value::Array(a)), None) => a.iter_mut().for_each(|v| *v = toml::Value::Integer(HUGE)),
        (Some(v), None) => *v = toml::Value::Integer(HUGE),
        _ => panic!("no integer at {path}"),
    }
}

fn check_table(t: &dyn RoleTable, registry: &Registry, configs: &str, problems: &mut Vec<String>) {
    for e in t.entry_docs() {
        let kind = e.kind;
        if e.summary.trim().is_empty() {
            problems.push(format!("{} {kind}: no summary", t.role()));
        }
        for field in e.defaults.keys() {
            if !e.docs.iter().any(|(n, d)| n == field && !d.trim().is_empty()) {
                problems.push(format!("{} {kind}: parameter `{field}` has no DOCS entry", t.role()));
            }
        }
        // issue 15: every count is bounded. Each integer key set far beyond
        // any maximum (3e9 still fits a u32) must be refused under its own key.
        for field in integer_fields(e.defaults, "") {
            let mut table = e.defaults.clone();
            set_huge(&mut table, &field);
            table.insert("kind".into(), toml::Value::String(kind.into()));
            match t.resolve_spec(&PluginSpec::from_table(table), "test") {
                Ok(_) => problems.push(format!("{} {kind}: `{field}` = {HUGE} is accepted (no maximum)", t.role())),
                Err(err) if !err.to_string().starts_with(&format!("test.{field}: ")) => problems
                    .push(format!("{} {kind}: `{field}` = {HUGE} is refused without naming it: {err}", t.role())),
                Err(_) => {}
            }
        }
        let mut table = e.defaults.clone();
        table.insert("kind".into(), toml::Value::String(kind.into()));
        // A plugin whose defaults cannot build (a raster world needs its
        // files) must say which key to set; it is built by a shipped config.
        if let Err(err) = t.check_build(&PluginSpec::from_table(table), registry, "test")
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
    let roles = r.roles();
    // every role of both built-in domains (their stopping rules too), the planner table, the densities and the regressor table
    let keys: Vec<String> = roles.iter().map(|role| format!("{} {}", role.title, role.table.role())).collect();
    assert_eq!(roles.len(), 15, "{keys:?}");
    for role in &roles {
        check_table(role.table, &r, &configs, &mut problems);
    }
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
