//! Sweeps: one config expanded over a grid of `--set`-style keys into a
//! suite ([`crate::suite`]).
//!
//! ```toml
//! [sweep.grid]                          # the Cartesian product of these lists
//! "learner.iterations" = [10, 40]
//! "arms[0].batch" = [1, 5]
//! [sweep.zip]                           # these lists vary together (equal lengths)
//! "learner.step_size" = [0.5, 0.1]
//! "learner.l2" = [0.0, 0.01]
//! ```
//!
//! A plain list is a grid of one key. Members are expanded in a stable
//! order: the grid's keys in the order the TOML table keeps them
//! (alphabetical), the first varying slowest, then the zipped lists as one
//! more axis, varying fastest. Each member is named after its values,
//! `<key>-<value>` joined by `_` (`batch-1_iterations-10`): the key's last
//! part (the whole key, its parts joined by `-`, where two keys share a last
//! part), values made folder-safe (`0.05` → `0p05`, other characters
//! outside letters, digits and `-` → `-`, a table by its `kind`). Two members
//! with the same name are refused. Each member is the base config with its
//! values applied and `name` set to the member's name, then `--set` and
//! `--scale` as for a single experiment; a scale may not set a swept key
//! (it would override the values).
//!
//! Before anything runs, every swept key is looked up in the base config
//! resolved against the registry (every default filled in): an unknown key,
//! or a value of another type than the key's (an integer where a float is
//! expected is fine), is refused with the sweep key, the value and what is
//! allowed.

use crate::config::{ExperimentConfig, is_folder_name};
use crate::error::ConfigError;
use crate::metrics::{Measurement, mean_std};
use crate::report::compare::{common_pairs, holm, p_text};
use crate::report::{format_values, last_values};
use crate::stats::{paired_t_test, wilcoxon_signed_rank};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// One member of a sweep: its name and its values, key by key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepMember {
    /// The member's name (its folder).
    pub name: String,
    /// `(key, value)` in the sweep's key order, values as TOML text.
    pub values: Vec<(String, String)>,
}

/// One member's `(key, value)` entries, in the sweep's key order.
pub type Entries = Vec<(String, toml::Value)>;

/// A parsed `[sweep]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The swept keys in order (grid keys, then zipped keys), each with its values.
    pub keys: Vec<(String, Vec<toml::Value>)>,
    /// How many grid keys lead `keys` (the rest are zipped).
    grid_keys: usize,
}

/// What `[sweep]` accepts, for messages.
const SWEEP_ALLOWED: &str = "a [sweep] table with `grid` and/or `zip` tables of \"key\" = [values] (--set key syntax)";

fn invalid(key: String, value: String, allowed: &str) -> ConfigError {
    ConfigError::InvalidValue { key, value, allowed: allowed.into() }
}

impl Sweep {
    /// Parses the `[sweep]` value of a config.
    pub fn parse(value: &toml::Value) -> Result<Self, ConfigError> {
        let toml::Value::Table(t) = value else {
            return Err(invalid("sweep".into(), value.to_string(), SWEEP_ALLOWED));
        };
        if let Some(k) = t.keys().find(|k| *k != "grid" && *k != "zip") {
            return Err(invalid(
                format!("sweep.{k}"),
                t[k].to_string(),
                "`grid` or `zip` (tables of \"key\" = [values])",
            ));
        }
        let lists = |part: &str| -> Result<Vec<(String, Vec<toml::Value>)>, ConfigError> {
            let Some(v) = t.get(part) else { return Ok(Vec::new()) };
            let toml::Value::Table(entries) = v else {
                return Err(invalid(format!("sweep.{part}"), v.to_string(), "a table of \"key\" = [values]"));
            };
            entries
                .iter()
                .map(|(k, v)| match v {
                    toml::Value::Array(a) if !a.is_empty() => Ok((k.clone(), a.clone())),
                    other => Err(invalid(
                        format!("sweep.{part}.\"{k}\""),
                        other.to_string(),
                        "a non-empty list of the values the key takes",
                    )),
                })
                .collect()
        };
        let grid = lists("grid")?;
        let zip = lists("zip")?;
        if let Some((first, v)) = zip.first()
            && let Some((k, w)) = zip.iter().find(|(_, w)| w.len() != v.len())
        {
            return Err(invalid(
                format!("sweep.zip.\"{k}\""),
                format!("{} values", w.len()),
                &format!("as many values as sweep.zip.\"{first}\" ({}): zipped lists vary together", v.len()),
            ));
        }
        if grid.is_empty() && zip.is_empty() {
            return Err(invalid("sweep".into(), value.to_string(), SWEEP_ALLOWED));
        }
        let grid_keys = grid.len();
        let mut keys = grid;
        keys.extend(zip);
        let mut seen = std::collections::BTreeSet::new();
        for (k, _) in &keys {
            if !seen.insert(parts(k)) {
                return Err(invalid(format!("sweep.\"{k}\""), k.clone(), "each key swept once (in grid or zip)"));
            }
        }
        Ok(Self { keys, grid_keys })
    }

    /// The value index of every key, member by member, in expansion order.
    fn combinations(&self) -> Vec<Vec<usize>> {
        let mut axes: Vec<usize> = self.keys[..self.grid_keys].iter().map(|(_, v)| v.len()).collect();
        let zipped = self.keys.len() > self.grid_keys;
        if zipped {
            axes.push(self.keys[self.grid_keys].1.len());
        }
        let mut out = vec![Vec::new()];
        for n in axes {
            out = out.into_iter().flat_map(|prefix| (0..n).map(move |i| [prefix.clone(), vec![i]].concat())).collect();
        }
        out.into_iter()
            .map(|c| {
                let mut idx = c[..self.grid_keys].to_vec();
                if zipped {
                    idx.extend(std::iter::repeat_n(c[self.grid_keys], self.keys.len() - self.grid_keys));
                }
                idx
            })
            .collect()
    }

    /// The members in order: names and values; two members with one name are refused.
    pub fn members(&self) -> Result<Vec<(SweepMember, Entries)>, ConfigError> {
        let labels = self.labels();
        let mut out: Vec<(SweepMember, Entries)> = Vec::new();
        for combo in self.combinations() {
            let mut name_parts = Vec::new();
            let mut entries = Vec::new();
            for (k, &i) in combo.iter().enumerate() {
                let (key, values) = &self.keys[k];
                let v = &values[i];
                let text = value_name(v).ok_or_else(|| {
                    invalid(
                        format!("sweep.\"{key}\""),
                        v.to_string(),
                        "numbers, strings, booleans, lists of them, or tables with a `kind` (a value names its member)",
                    )
                })?;
                name_parts.push(format!("{}-{text}", labels[k]));
                entries.push((key.clone(), v.clone()));
            }
            let name = name_parts.join("_");
            let values: Vec<(String, String)> = entries.iter().map(|(k, v)| (k.clone(), v.to_string())).collect();
            if let Some((other, _)) = out.iter().find(|(m, _)| m.name == name) {
                return Err(invalid(
                    "sweep".into(),
                    format!("members {} and {} both named \"{name}\"", describe(&other.values), describe(&values)),
                    "values that name every member apart (folder-safe names drop the difference: change a value)",
                ));
            }
            if !is_folder_name(&name) {
                return Err(invalid("sweep".into(), format!("\"{name}\""), "values that give a folder name"));
            }
            out.push((SweepMember { name, values }, entries));
        }
        Ok(out)
    }

    /// Each key's label in member names: its last part, or where two keys
    /// share one, all its parts joined by `-`.
    fn labels(&self) -> Vec<String> {
        let last: Vec<String> = self.keys.iter().map(|(k, _)| parts(k).last().cloned().unwrap_or_default()).collect();
        self.keys
            .iter()
            .zip(&last)
            .map(|((k, _), l)| if last.iter().filter(|o| *o == l).count() > 1 { parts(k).join("-") } else { l.clone() })
            .map(|l| safe(&l))
            .collect()
    }

    /// Checks every swept key and value against `resolved`, the base config
    /// with every default filled in.
    pub fn check_keys(&self, resolved: &ExperimentConfig) -> Result<(), ConfigError> {
        let table = toml::Value::try_from(resolved)
            .map_err(|e| ConfigError::Usage(format!("sweep: cannot read the resolved base config: {e}")))?;
        for (key, values) in &self.keys {
            let at = format!("sweep.\"{key}\"");
            let mut here = &table;
            let mut path = String::new();
            for p in parts(key) {
                let next = match here {
                    toml::Value::Table(t) => t.get(&p).ok_or_else(|| {
                        let known: Vec<&str> = t.keys().map(String::as_str).collect();
                        invalid(
                            at.clone(),
                            format!("key {key}"),
                            &format!(
                                "a key of the config: {} has {}",
                                if path.is_empty() { "the top level".to_string() } else { path.clone() },
                                known.join(", ")
                            ),
                        )
                    })?,
                    toml::Value::Array(a) => p.parse::<usize>().ok().and_then(|i| a.get(i)).ok_or_else(|| {
                        invalid(at.clone(), format!("key {key}"), &format!("an index below {} into {path}", a.len()))
                    })?,
                    _ => {
                        return Err(invalid(
                            at.clone(),
                            format!("key {key}"),
                            &format!("{path} is a value, not a table"),
                        ));
                    }
                };
                path = if path.is_empty() { p.clone() } else { format!("{path}.{p}") };
                here = next;
            }
            for v in values {
                if !same_type(here, v) {
                    return Err(invalid(
                        at.clone(),
                        v.to_string(),
                        &format!("{} (as {key} is: {})", type_name(here), here),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Refuses a sweep whose chosen scale sets a swept key (the scale is
    /// applied after the member's values and would override them).
    pub fn check_scale(&self, base: &toml::Table) -> Result<(), ConfigError> {
        let Some(scale) = base.get("scale").and_then(toml::Value::as_str).filter(|s| !s.is_empty()) else {
            return Ok(());
        };
        let entries = base.get("scales").and_then(|s| s.get(scale)).and_then(toml::Value::as_table);
        for (key, _) in &self.keys {
            if entries.is_some_and(|e| e.keys().any(|k| parts(k) == parts(key))) {
                return Err(invalid(
                    format!("sweep.\"{key}\""),
                    format!("scale \"{scale}\""),
                    &format!("a key the chosen scale does not set (scales.{scale} sets {key} too, and would win)"),
                ));
            }
        }
        Ok(())
    }
}

/// `"learner.iterations = 10, arms[0].batch = 1"`
pub fn describe(values: &[(String, String)]) -> String {
    values.iter().map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", ")
}

/// "arms[1].rounds" -> ["arms", "1", "rounds"] (as `--set` reads keys).
fn parts(key: &str) -> Vec<String> {
    key.trim().replace('[', ".").replace(']', "").split('.').filter(|s| !s.is_empty()).map(String::from).collect()
}

/// Folder-safe text: letters, digits and `-`; `.` becomes `p`, anything else `-`.
fn safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else if c == '.' {
                'p'
            } else {
                '-'
            }
        })
        .collect()
}

/// A value's part of a member name; `None` for a table without a `kind`.
fn value_name(v: &toml::Value) -> Option<String> {
    Some(match v {
        toml::Value::String(s) => safe(s),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(f) => safe(&f.to_string()),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::Datetime(d) => safe(&d.to_string()),
        toml::Value::Array(a) => a.iter().map(value_name).collect::<Option<Vec<_>>>()?.join("-"),
        toml::Value::Table(t) => safe(t.get("kind")?.as_str()?),
    })
}

fn type_name(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a number",
        toml::Value::Boolean(_) => "true or false",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "a list",
        toml::Value::Table(_) => "a table",
    }
}

/// Whether `v` may replace `default`: the same TOML type, an integer for a
/// number, or any table for a table (its keys are checked when resolved).
fn same_type(default: &toml::Value, v: &toml::Value) -> bool {
    use toml::Value as V;
    matches!(
        (default, v),
        (V::String(_), V::String(_))
            | (V::Integer(_), V::Integer(_))
            | (V::Float(_), V::Float(_) | V::Integer(_))
            | (V::Boolean(_), V::Boolean(_))
            | (V::Datetime(_), V::Datetime(_))
            | (V::Array(_), V::Array(_))
            | (V::Table(_), V::Table(_))
    )
}

/// What the sweep summary reads of one finished member.
pub struct MemberResult<'a> {
    /// The member.
    pub member: &'a SweepMember,
    /// Its master seed.
    pub seed: u64,
    /// Its primary metric and whether higher is better.
    pub primary: (String, bool),
    /// Its arms in config order.
    pub arms: Vec<String>,
    /// Its measurements.
    pub rows: Vec<Measurement>,
}

/// The section of the suite summary comparing the members: a table of each
/// member's final primary metric per arm, and paired tests between members
/// that share the seed (their repetitions draw the same worlds, seed sets
/// and validation sets unless a swept key changes them).
pub fn comparison(members: &[MemberResult<'_>]) -> String {
    let mut s = String::new();
    let Some(first) = members.first() else { return s };
    let (metric, higher) = &first.primary;
    let keys: Vec<&str> = first.member.values.iter().map(|(k, _)| k.as_str()).collect();
    let mut arms: Vec<&str> = Vec::new();
    for m in members {
        for a in &m.arms {
            if !arms.contains(&a.as_str()) {
                arms.push(a);
            }
        }
    }
    let _ = writeln!(s, "\n## Sweep: the members compared\n");
    let _ = writeln!(
        s,
        "{metric} ({} is better) of each arm's final models (each repetition's last round), mean ± sample std over \
         repetitions.\n",
        if *higher { "higher" } else { "lower" }
    );
    let _ = write!(s, "| member |");
    for k in &keys {
        let _ = write!(s, " {k} |");
    }
    for a in &arms {
        let _ = write!(s, " {a} |");
    }
    let _ = writeln!(s, "\n|{}", "---|".repeat(1 + keys.len() + arms.len()));
    for m in members {
        let _ = write!(s, "| {} |", m.member.name);
        for (_, v) in &m.member.values {
            let _ = write!(s, " {} |", v.replace('|', "\\|"));
        }
        for a in &arms {
            let v: Vec<f64> = last_values(&m.rows, a, metric).into_values().collect();
            let _ = write!(s, " {} |", format_values(&v));
        }
        let _ = writeln!(s);
    }
    // paired tests: members of one seed and one primary metric, per arm
    struct T {
        arm: usize,
        a: usize,
        b: usize,
        xa: Vec<f64>,
        xb: Vec<f64>,
        t: f64,
        w: f64,
        a_wins: bool,
    }
    let mut tests = Vec::new();
    for (ai, arm) in arms.iter().enumerate() {
        for i in 0..members.len() {
            for j in i + 1..members.len() {
                let (mi, mj) = (&members[i], &members[j]);
                if mi.seed != mj.seed || mi.primary.0 != mj.primary.0 {
                    continue;
                }
                let (va, vb) = (last_values(&mi.rows, arm, metric), last_values(&mj.rows, arm, metric));
                let (xa, xb) = common_pairs(&va, &vb);
                if xa.is_empty() {
                    continue;
                }
                let (ma, mb) = (mean_std(&xa).0, mean_std(&xb).0);
                tests.push(T {
                    arm: ai,
                    a: i,
                    b: j,
                    t: paired_t_test(&xa, &xb).p_value,
                    w: wilcoxon_signed_rank(&xa, &xb).p_value,
                    a_wins: if *higher { ma > mb } else { ma < mb },
                    xa,
                    xb,
                });
            }
        }
    }
    if members.len() < 2 {
        return s;
    }
    let unpaired = members.iter().any(|m| m.seed != first.seed);
    let _ = writeln!(s, "\n### Paired tests between members\n");
    if tests.is_empty() {
        let _ = writeln!(s, "No two members share a seed and repetitions: the members are not paired, so no tests.");
        return s;
    }
    let adjusted = holm(&tests.iter().map(|t| t.t).collect::<Vec<_>>());
    let family = tests.iter().filter(|t| !t.t.is_nan()).count();
    let _ = writeln!(
        s,
        "Members with the same seed share their repetitions' worlds, seed sets and validation sets (unless a swept key \
         changes them), so each arm's final values pair by repetition{}. p-values: paired t-test / the same \
         Holm-adjusted over the {family} t-tests of this section / Wilcoxon signed-rank; `*` p < 0.05, `**` p < \
         0.01.\n",
        if unpaired { "; members with different seeds are not paired" } else { "" }
    );
    let _ =
        writeln!(s, "| arm | first | second | first values | second values | pairs | t-test p | Holm p | Wilcoxon p |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for (t, h) in tests.iter().zip(&adjusted) {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            arms[t.arm],
            members[t.a].member.name,
            members[t.b].member.name,
            format_values(&t.xa),
            format_values(&t.xb),
            t.xa.len(),
            p_text(t.t),
            p_text(*h),
            p_text(t.w)
        );
    }
    let survivors: Vec<String> = tests
        .iter()
        .zip(&adjusted)
        .filter(|(_, h)| **h < 0.05)
        .map(|(t, _)| {
            let (win, lose) = if t.a_wins { (t.a, t.b) } else { (t.b, t.a) };
            format!("{}: {} beats {}", arms[t.arm], members[win].member.name, members[lose].member.name)
        })
        .collect();
    let _ = writeln!(
        s,
        "\n{}",
        if survivors.is_empty() {
            format!("No difference between members survives Holm's correction over the {family} t-tests.")
        } else {
            format!("After Holm's correction over the {family} t-tests: {}.", survivors.join("; "))
        }
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(text: &str) -> Result<Sweep, ConfigError> {
        let t: toml::Table = toml::from_str(text).unwrap();
        Sweep::parse(&t["sweep"])
    }

    #[test]
    fn expansion_order_and_names_are_stable() {
        let s = sweep(
            r#"
[sweep.grid]
"learner.iterations" = [10, 40]
"arms[0].batch" = [1, 5]
[sweep.zip]
"learner.step" = [0.5, 0.05]
"world.kind" = ["a b", "c"]
"#,
        )
        .unwrap();
        let names: Vec<String> = s.members().unwrap().into_iter().map(|(m, _)| m.name).collect();
        // grid keys alphabetical ("arms[0].batch" < "learner.iterations"), first slowest; zip fastest
        assert_eq!(
            names,
            [
                "batch-1_iterations-10_step-0p5_kind-a-b",
                "batch-1_iterations-10_step-0p05_kind-c",
                "batch-1_iterations-40_step-0p5_kind-a-b",
                "batch-1_iterations-40_step-0p05_kind-c",
                "batch-5_iterations-10_step-0p5_kind-a-b",
                "batch-5_iterations-10_step-0p05_kind-c",
                "batch-5_iterations-40_step-0p5_kind-a-b",
                "batch-5_iterations-40_step-0p05_kind-c",
            ]
        );
        let (m, entries) = &s.members().unwrap()[1];
        assert_eq!(m.values[2], ("learner.step".to_string(), "0.05".to_string()));
        assert_eq!(entries[3].1, toml::Value::String("c".into()));
        // a plain list is a grid of one key; shared last parts use the whole key
        let s = sweep("[sweep.grid]\n\"arms[0].rounds\" = [2, 3]\n\"arms[1].rounds\" = [4]\n").unwrap();
        let names: Vec<String> = s.members().unwrap().into_iter().map(|(m, _)| m.name).collect();
        assert_eq!(names, ["arms-0-rounds-2_arms-1-rounds-4", "arms-0-rounds-3_arms-1-rounds-4"]);
    }

    #[test]
    fn members_with_one_name_are_refused() {
        // "a b" and "a-b" are both "a-b" in a folder name
        let err = sweep("[sweep.grid]\n\"world.kind\" = [\"a b\", \"a-b\"]\n").unwrap().members().unwrap_err();
        match err {
            ConfigError::InvalidValue { key, value, .. } => {
                assert_eq!(key, "sweep");
                assert!(value.contains("both named \"kind-a-b\""), "{value}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn bad_sweep_tables_name_the_key() {
        let key_of = |text: &str| match sweep(text).unwrap_err() {
            ConfigError::InvalidValue { key, .. } => key,
            other => panic!("{other:?}"),
        };
        assert_eq!(key_of("[sweep]\nlist = 3\n"), "sweep.list");
        assert_eq!(key_of("[sweep.grid]\n\"seed\" = 3\n"), "sweep.grid.\"seed\"");
        assert_eq!(key_of("[sweep.grid]\n\"seed\" = []\n"), "sweep.grid.\"seed\"");
        assert_eq!(key_of("[sweep.zip]\n\"a\" = [1, 2]\n\"b\" = [1]\n"), "sweep.zip.\"b\"");
        assert_eq!(key_of("[sweep.grid]\n\"seed\" = [1]\n[sweep.zip]\n\"seed\" = [2]\n"), "sweep.\"seed\"");
        assert_eq!(key_of("[sweep]\n"), "sweep");
        let err = sweep("[sweep.grid]\n\"world\" = [{ size = 3 }]\n").unwrap().members().unwrap_err();
        assert!(matches!(err, ConfigError::InvalidValue { ref key, .. } if key == "sweep.\"world\""), "{err:?}");
    }

    #[test]
    fn keys_are_checked_against_the_resolved_config() {
        let base: ExperimentConfig = toml::from_str(
            "seed = 1\n[world]\nkind = \"w\"\nsize = 16\n[[arms]]\nname = \"a\"\n[arms.strategy]\nkind = \"random\"\n",
        )
        .unwrap();
        let s = sweep("[sweep.grid]\n\"world.size\" = [16, 32]\n\"arms[0].rounds\" = [1]\n").unwrap();
        s.check_keys(&base).unwrap();
        let err = sweep("[sweep.grid]\n\"world.sise\" = [16]\n").unwrap().check_keys(&base).unwrap_err();
        match err {
            ConfigError::InvalidValue { key, value, allowed } => {
                assert_eq!(key, "sweep.\"world.sise\"");
                assert_eq!(value, "key world.sise");
                assert!(allowed.contains("world has kind, size"), "{allowed}");
            }
            other => panic!("{other:?}"),
        }
        let err = sweep("[sweep.grid]\n\"world.size\" = [16, \"big\"]\n").unwrap().check_keys(&base).unwrap_err();
        match err {
            ConfigError::InvalidValue { key, value, allowed } => {
                assert_eq!((key.as_str(), value.as_str()), ("sweep.\"world.size\"", "\"big\""));
                assert!(allowed.starts_with("an integer (as world.size is: 16)"), "{allowed}");
            }
            other => panic!("{other:?}"),
        }
        let err = sweep("[sweep.grid]\n\"arms[3].rounds\" = [1]\n").unwrap().check_keys(&base).unwrap_err();
        assert!(err.to_string().contains("an index below 1 into arms"), "{err}");
        // a scale that sets a swept key
        let t: toml::Table = toml::from_str("scale = \"small\"\n[scales.small]\n\"world.size\" = 8\n").unwrap();
        let err = sweep("[sweep.grid]\n\"world.size\" = [16]\n").unwrap().check_scale(&t).unwrap_err();
        assert!(err.to_string().contains("scales.small sets world.size"), "{err}");
    }

    fn rows(arm: &str, values: &[f64]) -> Vec<Measurement> {
        values
            .iter()
            .enumerate()
            .flat_map(|(rep, &v)| {
                (0..2).map(move |round| Measurement {
                    arm: arm.into(),
                    repetition: rep,
                    round,
                    examples: round,
                    metric: "m".into(),
                    // round 0 is worse; the final round is `v`
                    value: if round == 1 { v } else { v + 10.0 },
                })
            })
            .collect()
    }

    #[test]
    fn comparison_tables_finals_and_pairs_members_of_one_seed() {
        let ms: Vec<SweepMember> = ["x-1", "x-2", "x-3"]
            .iter()
            .map(|n| SweepMember { name: (*n).into(), values: vec![("x".into(), n[2..].into())] })
            .collect();
        let result = |i: usize, seed: u64, v: &[f64]| MemberResult {
            member: &ms[i],
            seed,
            primary: ("m".into(), false),
            arms: vec!["a".into()],
            rows: rows("a", v),
        };
        let members =
            vec![result(0, 1, &[1.0, 1.1, 1.2, 1.3]), result(1, 1, &[2.0, 2.3, 2.1, 2.4]), result(2, 2, &[0.0; 4])];
        let s = comparison(&members);
        assert!(s.contains("| x-1 | 1 | 1.150 ± 0.129 |"), "{s}");
        assert!(s.contains("| a | x-1 | x-2 |"), "{s}");
        assert!(!s.contains("| a | x-1 | x-3 |") && !s.contains("| a | x-2 | x-3 |"), "other seed: not paired: {s}");
        assert!(s.contains("members with different seeds are not paired"), "{s}");
        assert!(s.contains("After Holm's correction over the 1 t-tests: a: x-1 beats x-2."), "{s}");
    }
}
