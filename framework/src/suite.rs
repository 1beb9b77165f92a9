//! Suites: several experiments from one config file.
//!
//! A config with `[[suite]]` tables is a suite. Everything outside them is a
//! shared base experiment; each `[[suite]]` entry names one member and
//! overrides base keys in `--set` syntax (like a `[scales.NAME]` table):
//!
//! ```toml
//! name = "skill_tables"
//! seed = 2019
//! repetitions = 5
//! [world]
//! kind = "baxter-pick-place-varying"
//! # ... learner, evaluation, [[arms]] shared by every member ...
//!
//! [[suite]]
//! name = "pick_place_fixed"
//! description = "fixed box positions"
//! "world.kind" = "baxter-pick-place"
//!
//! [[suite]]
//! name = "write_412"
//! world = { kind = "baxter-write", text = "412" }
//! ```
//!
//! A member's config is the base with its entries applied, then the
//! command line's `--set` and `--scale` exactly as for a single experiment
//! (so `--scale small` shrinks every member). `alfd run` validates every
//! member before running any, runs them in order into `OUT/<member>/` (each
//! a complete run folder) and writes `OUT/summary.md` (the members'
//! summaries one after the other, under a list of the members) and
//! `OUT/suite.json`. Like a run folder, `OUT` appears only when every member
//! has finished. `alfd report OUT` rebuilds every member and the summary.
//!
//! A config with a `[sweep]` table instead is a suite of the base config
//! expanded over the sweep's values ([`crate::sweep`]); its summary also
//! compares the members (a table of each member's final primary metric and
//! paired tests between members that share the seed). `--resume` keeps
//! finished members, and `alfd run --workers N` runs the members one after
//! another, each sharded over the workers.

use crate::config::{ExperimentConfig, NAME_ALLOWED, apply_entries, is_folder_name, read_config_text};
use crate::error::{ConfigError, DataError, Error};
use crate::experiment::{self, RunOptions, RunOutcome};
use crate::output::{DirOptions, RunDir, write_atomic};
use crate::registry::Registry;
use crate::sweep::{Sweep, SweepMember};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A parsed suite: its name, description and fully merged member configs.
#[derive(Debug, Clone, PartialEq)]
pub struct Suite {
    /// The suite's name (default: the file stem); names the run folder.
    pub name: String,
    /// Free text for the summary.
    pub description: String,
    /// The members, in file order; each config's `name` is the member's.
    pub members: Vec<ExperimentConfig>,
    /// A sweep's expansion (`None`: `[[suite]]` tables).
    pub sweep: Option<SweepPlan>,
}

/// A `[sweep]` suite's expansion: the sweep, its members' values, and the
/// base config the keys are checked against.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPlan {
    /// The parsed `[sweep]` table.
    pub sweep: Sweep,
    /// Each member's name and values, in member order.
    pub members: Vec<SweepMember>,
    /// The base config (without `[sweep]`, `--set` applied).
    pub base: ExperimentConfig,
}

/// What `suite.json` records: enough to rebuild the summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct SuiteManifest {
    alfd_version: String,
    name: String,
    description: String,
    members: Vec<SuiteMember>,
    /// A sweep's members and values (absent for `[[suite]]` tables).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    sweep: Option<Vec<SweepMember>>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct SuiteMember {
    name: String,
    description: String,
}

/// What a finished suite produced.
#[derive(Debug, Clone)]
pub struct SuiteOutcome {
    /// The suite's folder.
    pub dir: std::path::PathBuf,
    /// The text of its `summary.md`.
    pub summary: String,
    /// Each member's outcome (its `dir` inside the suite's folder).
    pub members: Vec<RunOutcome>,
}

impl Suite {
    /// Reads `path`; `Ok(None)` if it has no `[[suite]]` tables (a single
    /// experiment: use [`ExperimentConfig::load`]).
    pub fn load(path: &Path, overrides: &[String]) -> Result<Option<Self>, ConfigError> {
        let file = path.display().to_string();
        let text = read_config_text(path)?;
        let stem = path.file_stem().map_or_else(|| "suite".into(), |s| s.to_string_lossy().into_owned());
        Self::parse(&text, &file, &stem, overrides)
    }

    /// Parses TOML text (`file` names it in messages; `stem` is the default
    /// name); `Ok(None)` if it is not a suite.
    pub fn parse(text: &str, file: &str, stem: &str, overrides: &[String]) -> Result<Option<Self>, ConfigError> {
        let mut base: toml::Table =
            toml::from_str(text).map_err(|e| ConfigError::Syntax { file: file.into(), message: e.to_string() })?;
        let invalid = |key: String, value: String, allowed: &str| ConfigError::InvalidValue {
            key,
            value,
            allowed: allowed.into(),
        };
        if let Some(sweep) = base.remove("sweep") {
            if base.contains_key("suite") {
                return Err(invalid(
                    "sweep".into(),
                    "a [sweep] table beside [[suite]] tables".into(),
                    "one of the two in a config: a sweep expands one base config",
                ));
            }
            return Self::expand(base, &Sweep::parse(&sweep)?, file, stem, overrides).map(Some);
        }
        let Some(entries) = base.remove("suite") else { return Ok(None) };
        let entries = match entries {
            toml::Value::Array(a) if !a.is_empty() => a,
            other => {
                return Err(invalid("suite".into(), other.to_string(), "one or more [[suite]] tables"));
            }
        };
        let name = match base.get("name") {
            Some(toml::Value::String(s)) if !s.is_empty() => s.clone(),
            _ => stem.to_string(),
        };
        if !is_folder_name(&name) {
            return Err(invalid("name".into(), format!("\"{name}\""), NAME_ALLOWED));
        }
        let description = base.get("description").and_then(toml::Value::as_str).unwrap_or_default().to_string();
        let mut members = Vec::with_capacity(entries.len());
        let mut seen = std::collections::BTreeSet::new();
        for (index, entry) in entries.into_iter().enumerate() {
            let toml::Value::Table(mut entry) = entry else {
                return Err(invalid(format!("suite[{index}]"), entry.to_string(), "a [[suite]] table"));
            };
            let member = match entry.remove("name") {
                Some(toml::Value::String(s)) if is_folder_name(&s) => s,
                other => {
                    return Err(invalid(
                        format!("suite[{index}].name"),
                        other.map_or_else(|| "nothing".into(), |v| v.to_string()),
                        "a non-empty name of letters, digits, '-' and '_' (it names the member's folder)",
                    ));
                }
            };
            if !seen.insert(member.clone()) {
                return Err(invalid(
                    format!("suite[{index}].name"),
                    format!("\"{member}\""),
                    "a name no other member has",
                ));
            }
            let mut table = base.clone();
            table.insert("name".into(), toml::Value::String(member.clone()));
            apply_entries(&mut table, &entry, &format!("suite[{index}]"), &["suite", "scale", "scales"])?;
            let cfg = ExperimentConfig::from_table(table, file, overrides).map_err(|e| ConfigError::InMember {
                index,
                member: member.clone(),
                source: Box::new(e),
            })?;
            members.push(cfg);
        }
        Ok(Some(Self { name, description, members, sweep: None }))
    }

    /// The suite of `base` (a config table without `[sweep]`) expanded over `sweep`.
    fn expand(
        base: toml::Table,
        sweep: &Sweep,
        file: &str,
        stem: &str,
        overrides: &[String],
    ) -> Result<Self, ConfigError> {
        let name = match base.get("name") {
            Some(toml::Value::String(s)) if !s.is_empty() => s.clone(),
            _ => stem.to_string(),
        };
        if !is_folder_name(&name) {
            return Err(ConfigError::InvalidValue {
                key: "name".into(),
                value: format!("\"{name}\""),
                allowed: NAME_ALLOWED.into(),
            });
        }
        let description = base.get("description").and_then(toml::Value::as_str).unwrap_or_default().to_string();
        let mut scaled = base.clone();
        for o in overrides {
            crate::config::apply_override(&mut scaled, o)?;
        }
        sweep.check_scale(&scaled)?;
        let mut base_cfg = ExperimentConfig::from_table(base.clone(), file, overrides)?;
        base_cfg.name = name.clone();
        let expanded = sweep.members()?;
        let mut members = Vec::with_capacity(expanded.len());
        let mut plan = Vec::with_capacity(expanded.len());
        for (index, (member, entries)) in expanded.into_iter().enumerate() {
            let mut table = base.clone();
            table.insert("name".into(), toml::Value::String(member.name.clone()));
            let entries: toml::Table = entries.into_iter().collect();
            apply_entries(&mut table, &entries, "sweep", &["suite", "scale", "scales", "sweep", "name"])?;
            let cfg = ExperimentConfig::from_table(table, file, overrides).map_err(|e| ConfigError::InMember {
                index,
                member: member.name.clone(),
                source: Box::new(e),
            })?;
            members.push(cfg);
            plan.push(member);
        }
        Ok(Self {
            name,
            description,
            members,
            sweep: Some(SweepPlan { sweep: sweep.clone(), members: plan, base: base_cfg }),
        })
    }

    /// Validates (resolves) every member; the first error names its member.
    pub fn validate(&self, registry: &Registry) -> Result<Vec<experiment::ResolvedConfig>, ConfigError> {
        if let Some(plan) = &self.sweep {
            let base = experiment::validate(&plan.base, registry)?;
            plan.sweep.check_keys(&base.config)?;
        }
        self.members
            .iter()
            .enumerate()
            .map(|(index, m)| {
                experiment::validate(m, registry).map_err(|e| ConfigError::InMember {
                    index,
                    member: m.name.clone(),
                    source: Box::new(e),
                })
            })
            .collect()
    }

    /// Runs every member (after validating them all) and writes the suite
    /// folder `options.out` atomically.
    pub fn run(&self, registry: &Registry, options: &RunOptions) -> Result<SuiteOutcome, Error> {
        self.run_with(registry, options, &|m, o| experiment::run(m, registry, o))
    }

    /// The suite's (partial) folder: new, or with `options.resume` the
    /// interrupted one of the same members.
    fn create_dir(&self, registry: &Registry, options: &RunOptions) -> Result<RunDir, Error> {
        let resolved = self.validate(registry)?;
        let mut fingerprint = String::new();
        for r in &resolved {
            fingerprint.push_str(&experiment::fingerprint(r)?);
        }
        RunDir::create(
            &options.out,
            &DirOptions { force: options.force, resume: options.resume, fingerprint: &fingerprint },
        )
    }

    /// Prepares the suite for members sharded by other processes (`alfd
    /// slurm`): its partial folder, and inside it each unfinished member's
    /// shared folder ([`crate::experiment::shard::prepare_sharded`]); with
    /// `options.resume`, members already there are left as they are. The
    /// member jobs fill the folder; `alfd run SUITE --out OUT --resume`
    /// then finds every member finished and writes the suite's own files,
    /// as [`Suite::run_with`] does at its end. Returns the partial folder
    /// and, per member in order, its run folder and whether it is finished.
    pub fn prepare_sharded(
        &self,
        registry: &Registry,
        options: &RunOptions,
    ) -> Result<(PathBuf, Vec<(PathBuf, bool)>), Error> {
        let dir = self.create_dir(registry, options)?;
        let mut members = Vec::with_capacity(self.members.len());
        for m in &self.members {
            let out = dir.path().join(&m.name);
            let finished = options.resume && out.is_dir();
            if !finished {
                let member = RunOptions { out: out.clone(), force: false, resume: options.resume, progress: false };
                experiment::shard::prepare_sharded(m, registry, &member)?;
            }
            members.push((out, finished));
        }
        Ok((dir.keep_for_resume()?, members))
    }

    /// [`Suite::run`], each unfinished member run by `run_member` (its
    /// config and options; `alfd run --workers N` shards it) into its
    /// folder inside the suite's partial folder.
    pub fn run_with(
        &self,
        registry: &Registry,
        options: &RunOptions,
        run_member: &dyn Fn(&ExperimentConfig, &RunOptions) -> Result<RunOutcome, Error>,
    ) -> Result<SuiteOutcome, Error> {
        let dir = self.create_dir(registry, options)?;
        let mut outcomes = Vec::with_capacity(self.members.len());
        for m in &self.members {
            let out = dir.path().join(&m.name);
            // Resuming: a member folder inside the partial suite folder is a
            // finished member (it appears only when committed).
            let outcome = if options.resume && out.is_dir() {
                finished_member(&out)?
            } else {
                let member = RunOptions { out, force: false, resume: options.resume, progress: options.progress };
                run_member(m, &member)?
            };
            outcomes.push(outcome);
        }
        let manifest = SuiteManifest {
            alfd_version: env!("CARGO_PKG_VERSION").into(),
            name: self.name.clone(),
            description: self.description.clone(),
            members: self
                .members
                .iter()
                .zip(0..)
                .map(|(m, i)| SuiteMember {
                    name: m.name.clone(),
                    description: self
                        .sweep
                        .as_ref()
                        .map_or_else(|| m.description.clone(), |p| crate::sweep::describe(&p.members[i].values)),
                })
                .collect(),
            sweep: self.sweep.as_ref().map(|p| p.members.clone()),
        };
        let json = serde_json::to_string_pretty(&manifest)
            .map_err(|e| Error::Render { name: "suite.json".into(), message: e.to_string() })?;
        dir.write("suite.json", json.as_bytes())?;
        let texts: Vec<&str> = outcomes.iter().map(|o| o.summary.as_str()).collect();
        let summary = summary_markdown(&manifest, &texts, &sweep_section(&manifest, dir.path())?);
        dir.write("summary.md", summary.as_bytes())?;
        let out = dir.commit()?;
        for (o, m) in outcomes.iter_mut().zip(&self.members) {
            o.dir = out.join(&m.name);
        }
        Ok(SuiteOutcome { dir: out, summary, members: outcomes })
    }
}

/// A sweep's comparison of its members (empty for `[[suite]]` tables), read
/// from the member folders below `dir`.
fn sweep_section(manifest: &SuiteManifest, dir: &Path) -> Result<String, Error> {
    let Some(members) = &manifest.sweep else { return Ok(String::new()) };
    let mut results = Vec::with_capacity(members.len());
    for m in members {
        let path = dir.join(&m.name).join("manifest.json");
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        let bad = |message: String| Error::Data(DataError::Read { file: path.clone(), message });
        let json: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
        let meta: crate::report::RunMeta =
            serde_json::from_value(json.get("report").cloned().ok_or_else(|| bad("no `report` entry".into()))?)
                .map_err(|e| bad(format!("`report` entry: {e}")))?;
        let seed = json
            .pointer("/config/seed")
            .and_then(serde_json::Value::as_u64)
            .ok_or_else(|| bad("no config.seed".into()))?;
        let primary = meta.metrics.first().map(|p| (p.name.clone(), p.higher_is_better)).unwrap_or_default();
        let rows = crate::metrics::read_csv(&dir.join(&m.name).join("metrics.csv"))?;
        results.push(crate::sweep::MemberResult { member: m, seed, primary, arms: meta.arms, rows });
    }
    Ok(crate::sweep::comparison(&results))
}

/// A member an interrupted suite run finished, read back from its folder.
pub fn finished_member(dir: &Path) -> Result<RunOutcome, Error> {
    let path = dir.join("summary.md");
    let summary = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let measurements = crate::metrics::read_csv(&dir.join("metrics.csv"))?;
    Ok(RunOutcome { dir: dir.to_path_buf(), summary, measurements, resumed: 1 })
}

/// Whether `dir` is a suite folder (it has `suite.json`).
pub fn is_suite_dir(dir: &Path) -> bool {
    dir.join("suite.json").is_file()
}

/// Rebuilds every member of suite folder `dir` (see
/// [`report::rebuild_with`](crate::report::rebuild_with), `compare` applying
/// to each) and its `summary.md`; returns the summary text.
pub fn rebuild(dir: &Path, compare: Option<&crate::config::CompareMetrics>) -> Result<String, Error> {
    let path = dir.join("suite.json");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let manifest: SuiteManifest = serde_json::from_str(&text)
        .map_err(|e| Error::Data(DataError::Read { file: path.clone(), message: e.to_string() }))?;
    let mut texts = Vec::with_capacity(manifest.members.len());
    for m in &manifest.members {
        texts.push(crate::report::rebuild_with(&dir.join(&m.name), compare)?);
    }
    let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
    let summary = summary_markdown(&manifest, &refs, &sweep_section(&manifest, dir)?);
    write_atomic(&dir.join("summary.md"), summary.as_bytes())?;
    Ok(summary)
}

/// The suite's summary: a list of the members, then each member's summary
/// with its headings one level down.
fn summary_markdown(manifest: &SuiteManifest, member_summaries: &[&str], comparison: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {}\n", manifest.name);
    if !manifest.description.trim().is_empty() {
        let _ = writeln!(s, "{}\n", manifest.description.trim());
    }
    let _ = writeln!(
        s,
        "A suite of {} experiments; each has its own run folder (metrics.csv, plots, maps, summary.md):\n",
        manifest.members.len()
    );
    for m in &manifest.members {
        let _ = writeln!(s, "- [`{0}/`]({0}/summary.md): {1}", m.name, m.description.trim());
    }
    s.push_str(comparison);
    for text in member_summaries {
        s.push('\n');
        for line in text.lines() {
            if line.starts_with('#') {
                s.push('#');
            }
            s.push_str(line);
            s.push('\n');
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
name = "both"
description = "two sizes"
seed = 3
[world]
kind = "synthetic-terrain"
size = 64
[[arms]]
name = "a"
[arms.strategy]
kind = "random"
[scales.small]
"world.size" = 16
"#;

    fn parse(extra: &str, overrides: &[String]) -> Result<Option<Suite>, ConfigError> {
        Suite::parse(&format!("{BASE}{extra}"), "t.toml", "t", overrides)
    }

    #[test]
    fn a_config_without_suite_tables_is_not_a_suite() {
        assert_eq!(parse("", &[]).unwrap(), None);
    }

    #[test]
    fn members_override_the_base_and_the_command_line_overrides_members() {
        let extra = r#"
[[suite]]
name = "big"
"world.size" = 128
description = "the big one"
[[suite]]
name = "plain"
"#;
        let s = parse(extra, &[]).unwrap().unwrap();
        assert_eq!((s.name.as_str(), s.description.as_str()), ("both", "two sizes"));
        let names: Vec<&str> = s.members.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["big", "plain"]);
        assert_eq!(s.members[0].world.table().get("size").and_then(toml::Value::as_integer), Some(128));
        assert_eq!(s.members[0].description, "the big one");
        assert_eq!(s.members[1].world.table().get("size").and_then(toml::Value::as_integer), Some(64));
        assert_eq!(s.members[1].description, "two sizes");
        // --set and --scale apply to every member, after its own entries
        let s = parse(extra, &["seed=9".into()]).unwrap().unwrap();
        assert!(s.members.iter().all(|m| m.seed == 9));
        let s = parse(extra, &["scale=small".into()]).unwrap().unwrap();
        assert!(s.members.iter().all(|m| m.world.table().get("size").and_then(toml::Value::as_integer) == Some(16)));
    }

    #[test]
    fn bad_members_name_their_entry() {
        let err = parse("[[suite]]\nname = \"x y\"\n", &[]).unwrap_err().to_string();
        assert!(err.contains("suite[0].name") && err.contains("\"x y\""), "{err}");
        let err = parse("[[suite]]\nname = \"a\"\n[[suite]]\nname = \"a\"\n", &[]).unwrap_err().to_string();
        assert!(err.contains("suite[1].name") && err.contains("no other member"), "{err}");
        let err = parse("[[suite]]\n", &[]).unwrap_err().to_string();
        assert!(err.contains("suite[0].name") && err.contains("nothing"), "{err}");
        let err = parse("[[suite]]\nname = \"a\"\nscale = \"small\"\n", &[]).unwrap_err().to_string();
        assert!(err.contains("suite[0].\"scale\""), "{err}");
        let err =
            parse("[[suite]]\nname = \"a\"\n[[suite]]\nname = \"b\"\nrepetitions = 0\n", &[]).unwrap_err().to_string();
        assert!(err.starts_with("suite[1] (b): repetitions: must be at least 1"), "{err}");
        let err = Suite::parse(&format!("suite = 3\n{BASE}"), "t.toml", "t", &[]).unwrap_err().to_string();
        assert!(err.contains("suite: must be one or more [[suite]] tables"), "{err}");
    }

    #[test]
    fn summary_lists_members_and_demotes_their_headings() {
        let manifest = SuiteManifest {
            alfd_version: "0".into(),
            name: "s".into(),
            description: "d".into(),
            members: vec![
                SuiteMember { name: "m1".into(), description: "one".into() },
                SuiteMember { name: "m2".into(), description: "two".into() },
            ],
            sweep: None,
        };
        let s = summary_markdown(&manifest, &["# m1\n\ntext\n## Final round\n", "# m2\n"], "");
        assert!(s.starts_with("# s\n\nd\n\nA suite of 2 experiments"), "{s}");
        assert!(s.contains("- [`m1/`](m1/summary.md): one\n- [`m2/`](m2/summary.md): two\n"), "{s}");
        assert!(s.contains("\n## m1\n\ntext\n### Final round\n\n## m2\n"), "{s}");
    }
}
