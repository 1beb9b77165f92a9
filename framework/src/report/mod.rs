//! Reports: `summary.md` and the learning-curve plots, built from the
//! measurement table alone, so `alfd report DIR` can rebuild them from
//! `metrics.csv` and the manifest.

pub mod check;
pub mod choices;
pub mod compare;
pub mod effort;
pub mod render;
pub mod stopping;
pub mod table;

pub use compare::comparisons;

use crate::config::CompareMetrics;
use crate::error::{ConfigError, DataError, Error};
use crate::figure::{ChartFigure, Figure, Panel, Series};
use crate::metrics::{Measurement, MetricInfo, mean_std};
use crate::output::{RunDir, write_atomic};
use crate::stats::{paired_t_test, wilcoxon_signed_rank};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// What the report needs besides the measurements (stored in the manifest).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMeta {
    /// Experiment name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// Domain name.
    pub domain: String,
    /// Arm names in config order.
    pub arms: Vec<String>,
    /// The evaluator's metrics (first = primary).
    pub metrics: Vec<MetricInfo>,
    /// Number of repetitions.
    pub repetitions: usize,
    /// Result tables the evaluator asked for ([`crate::evaluator::Evaluator::result_tables`]).
    #[serde(default)]
    pub tables: Vec<table::ResultTable>,
    /// Metrics with paired comparisons between arms, in order (`output.compare`
    /// resolved against `metrics`); `None` (manifests written before the key
    /// existed): the primary metric only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare: Option<Vec<String>>,
    /// The design's kind (`sequential`, `subsets`, `augment`); empty in
    /// manifests written before it was recorded ([`rebuild`] then reads it
    /// from the recorded config).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub design: String,
    /// The counters measured beside the evaluator's metrics (`queries`, the
    /// teacher's effort: `demonstrations`, …), as [`check::counter_names`]
    /// finds them in the rows; `None` in manifests written before they were
    /// recorded. `alfd report` refuses rows of any other metric.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub counters: Option<Vec<String>>,
    /// The equal-effort sections and curves (`output.x_axis` besides
    /// `examples`); `None`: none (and in manifests written before the key).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effort: Option<effort::EffortSpec>,
    /// The arms with stopping rules (`arms[i].stop`): arm → its rules'
    /// kinds, in config order, for the "Stopping" section; empty: none.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub stopping: BTreeMap<String, Vec<String>>,
}

impl RunMeta {
    /// True for the `subsets` design (its repetitions are subset draws).
    pub fn is_subsets(&self) -> bool {
        self.design == "subsets"
    }

    /// What the summary's means are taken over: `("repetition", "repetitions")`,
    /// or in the `subsets` design `("subset draw", "subset draws")` (every
    /// repetition's draws of a size).
    pub fn replicate_noun(&self) -> (&'static str, &'static str) {
        if self.is_subsets() { ("subset draw", "subset draws") } else { ("repetition", "repetitions") }
    }

    /// The metrics whose paired comparisons the summary shows.
    pub fn compared(&self) -> Vec<&MetricInfo> {
        match &self.compare {
            None => self.metrics.iter().take(1).collect(),
            Some(names) => names.iter().filter_map(|n| self.metrics.iter().find(|m| &m.name == n)).collect(),
        }
    }

    /// Selects the compared metrics by `spec` (`alfd report --compare`); the
    /// error names the unknown metric and lists the known ones.
    pub fn set_compare(&mut self, spec: &CompareMetrics) -> Result<(), Error> {
        let names: Vec<String> = self.metrics.iter().map(|m| m.name.clone()).collect();
        let names = spec
            .resolve(&names)
            .map_err(|message| Error::Config(ConfigError::Schema { key: "--compare".into(), message }))?;
        self.compare = Some(names);
        Ok(())
    }
}

/// Per (arm, round): the values of one metric over repetitions, and the examples.
#[derive(Debug, Clone, Default)]
pub struct CurvePoint {
    /// Training examples per repetition.
    pub examples: Vec<f64>,
    /// Metric values per repetition.
    pub values: Vec<f64>,
}

/// `arm → round → point` for `metric`.
pub fn curve(rows: &[Measurement], metric: &str) -> BTreeMap<String, BTreeMap<usize, CurvePoint>> {
    let mut out: BTreeMap<String, BTreeMap<usize, CurvePoint>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.metric == metric) {
        let p = out.entry(r.arm.clone()).or_default().entry(r.round).or_default();
        p.examples.push(r.examples as f64);
        p.values.push(r.value);
    }
    out
}

/// `1.234 ± 0.012`: 4 significant digits for the mean, the std to the same decimals.
pub fn format_mean_std(mean: f64, std: f64) -> String {
    if !mean.is_finite() {
        return "–".into();
    }
    let a = mean.abs();
    let decimals = if a == 0.0 { 3 } else { (3 - a.log10().floor() as i32).clamp(0, 6) as usize };
    format!("{mean:.decimals$} ± {std:.decimals$}")
}

/// Metric names in a stable order: the evaluator's, then effort and counts as they appear.
fn metric_order(meta: &RunMeta, rows: &[Measurement]) -> Vec<String> {
    let mut names: Vec<String> = meta.metrics.iter().map(|m| m.name.clone()).collect();
    for r in rows {
        if !names.contains(&r.metric) && !choices::is_choice(&r.metric) && !stopping::is_stop(&r.metric) {
            names.push(r.metric.clone());
        }
    }
    names
}

/// The text of `summary.md`.
pub fn summary_markdown(meta: &RunMeta, rows: &[Measurement]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {}\n", meta.name);
    if !meta.description.is_empty() {
        let _ = writeln!(s, "{}\n", meta.description.trim());
    }
    let (one, many) = meta.replicate_noun();
    let _ = writeln!(
        s,
        "Domain: {}; {} {}{}. Values are mean ± sample std over {many} (a value without ± is a single \
         measurement).\n",
        meta.domain,
        meta.repetitions,
        if meta.repetitions == 1 { one } else { many },
        if meta.is_subsets() { " per size, the whole training set fitted once" } else { "" },
    );
    for t in &meta.tables {
        s.push_str(&table::render_table(t, &meta.arms, rows));
    }
    let names = metric_order(meta, rows);
    let arrow = |n: &str| match meta.metrics.iter().find(|m| m.name == n) {
        Some(m) if m.higher_is_better => " ↑",
        Some(_) => " ↓",
        None => "",
    };
    // Final round of each arm (per repetition: the last round it reached).
    // In the subsets design a repetition is a subset draw and only draw 0
    // has the whole training set: the largest size every draw has is final.
    let subsets = meta.is_subsets();
    let _ = writeln!(s, "## Final round\n");
    if subsets {
        let _ = writeln!(
            s,
            "Each arm's largest subset size, over all its draws; its whole training set (fitted once) is the last row \
             of the tables by size.\n"
        );
    }
    let _ = write!(s, "| arm | round | examples |");
    for n in &names {
        let _ = write!(s, " {n}{} |", arrow(n));
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "|{}", "---|".repeat(names.len() + 3));
    for arm in &meta.arms {
        let arm_rows: Vec<&Measurement> = rows.iter().filter(|r| &r.arm == arm).collect();
        let Some(last) = arm_rows.iter().map(|r| r.round).max() else { continue };
        // An arm can stop early in some repetitions (its strategy had nothing left to ask).
        let mut last_of: BTreeMap<usize, usize> = BTreeMap::new();
        for r in &arm_rows {
            let e = last_of.entry(r.repetition).or_insert(r.round);
            *e = (*e).max(r.round);
        }
        let common_last = last_of.values().copied().min();
        let at_last: Vec<&&Measurement> = arm_rows
            .iter()
            .filter(
                |r| if subsets { Some(r.round) == common_last } else { last_of.get(&r.repetition) == Some(&r.round) },
            )
            .collect();
        let last = if subsets { common_last.unwrap_or(last) } else { last };
        let ex: Vec<f64> = dedup_reps(&at_last, |r| r.examples as f64);
        let (em, _) = mean_std(&ex);
        let _ = write!(s, "| {arm} | {last} | {} |", fmt_count(em));
        for n in &names {
            let v: Vec<f64> = at_last.iter().filter(|r| &r.metric == n).map(|r| r.value).collect();
            let _ = write!(s, " {} |", format_values(&v));
        }
        let _ = writeln!(s);
    }
    // Learning curve of the primary metric.
    if let Some(primary) = meta.metrics.first() {
        let c = curve(rows, &primary.name);
        let rounds: Vec<usize> = {
            let mut r: Vec<usize> = c.values().flat_map(|m| m.keys().copied()).collect();
            r.sort_unstable();
            r.dedup();
            r
        };
        let _ = writeln!(s, "\n## {}{} by round\n", primary.name, arrow(&primary.name));
        let _ = writeln!(s, "{}\n", primary.description);
        let _ = write!(s, "| round |");
        for arm in &meta.arms {
            let _ = write!(s, " {arm} (examples) |");
        }
        let _ = writeln!(s);
        let _ = writeln!(s, "|{}", "---|".repeat(meta.arms.len() + 1));
        for r in rounds {
            let _ = write!(s, "| {r} |");
            for arm in &meta.arms {
                match c.get(arm).and_then(|m| m.get(&r)) {
                    Some(p) => {
                        let (e, _) = mean_std(&p.examples);
                        let _ = write!(s, " {} ({}) |", format_values(&p.values), fmt_count(e));
                    }
                    None => {
                        let _ = write!(s, " – |");
                    }
                }
            }
            let _ = writeln!(s);
        }
    }
    s.push_str(&choices::section(&meta.arms, rows));
    s.push_str(&stopping::section(&meta.arms, &meta.stopping, rows));
    if meta.design == "stream" {
        s.push_str(&stream_section(meta, rows));
    }
    let compared = meta.compared();
    for metric in &compared {
        s.push_str(&comparisons(meta, rows, metric));
    }
    if let (Some(spec), Some(primary)) = (&meta.effort, meta.metrics.first()) {
        for axis in effort::axes(spec) {
            s.push_str(&effort::section(meta, rows, primary, axis, spec.points));
        }
    }
    if compared.len() > 1 && meta.arms.len() > 1 {
        let _ = writeln!(
            s,
            "\nHolm's correction above runs within each metric's section (its sizes and pairs), not across the {} \
             metrics compared: a difference seen on one metric of several needs its Holm p below 5 % divided by \
             the number of metrics (Bonferroni) to hold for all of them together.",
            compared.len()
        );
    }
    let _ = writeln!(s, "\n## Metrics\n");
    for m in &meta.metrics {
        let _ = writeln!(
            s,
            "- `{}` ({} is better): {}",
            m.name,
            if m.higher_is_better { "higher" } else { "lower" },
            m.description
        );
    }
    s
}

/// "mean ± std" of several values; a single value alone (it has no spread:
/// e.g. the one subset of a training set's full size); "–" for none.
pub fn format_values(v: &[f64]) -> String {
    let (m, sd) = mean_std(v);
    match v.len() {
        0 => "–".into(),
        1 => format_mean_std(m, sd).split(" ± ").next().unwrap_or_default().to_string(),
        _ => format_mean_std(m, sd),
    }
}

fn dedup_reps(rows: &[&&Measurement], f: impl Fn(&Measurement) -> f64) -> Vec<f64> {
    let mut per: BTreeMap<usize, f64> = BTreeMap::new();
    for r in rows {
        per.entry(r.repetition).or_insert_with(|| f(r));
    }
    per.into_values().collect()
}

fn fmt_count(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 { format!("{}", v.round()) } else { format!("{v:.1}") }
}

/// Learning-curve figures: the primary metric alone, and every evaluator metric in panels.
pub fn learning_curves(meta: &RunMeta, rows: &[Measurement]) -> Vec<Figure> {
    let panel_from = |m: &MetricInfo, min_examples: f64| {
        let c = curve(rows, &m.name);
        let series = meta
            .arms
            .iter()
            .filter_map(|arm| {
                let pts = c.get(arm)?;
                let mut x = Vec::new();
                let mut y = Vec::new();
                let mut err = Vec::new();
                for p in pts.values() {
                    let (ym, ys) = mean_std(&p.values);
                    let (xm, _) = mean_std(&p.examples);
                    if xm >= min_examples {
                        x.push(xm);
                        y.push(ym);
                        err.push(ys);
                    }
                }
                (!x.is_empty()).then(|| Series::line(arm.clone(), x, y).with_err(err))
            })
            .collect();
        Panel {
            title: format!("{} ({} is better)", m.name, if m.higher_is_better { "higher" } else { "lower" }),
            x_label: "training examples".into(),
            y_label: m.name.clone(),
            series,
            ..Panel::default()
        }
    };
    let panel = |m: &MetricInfo| panel_from(m, f64::NEG_INFINITY);
    let mut figs = Vec::new();
    if let Some(primary) = meta.metrics.first() {
        figs.push(Figure::Chart(ChartFigure {
            name: "learning_curve".into(),
            title: format!(
                "{}: {} (mean ± std over {} {})",
                meta.name,
                primary.name,
                meta.repetitions,
                meta.replicate_noun().1
            ),
            panels: vec![{
                let mut p = panel(primary);
                let with_curve: Vec<String> = p.series.iter().map(|s| s.label.clone()).collect();
                p.series.extend(stopping::markers(&with_curve, rows, &primary.name));
                p
            }],
            columns: 1,
        }));
    }
    // The large sizes on their own scale (Silver et al. Fig. 6c): the upper
    // half of the training-set sizes, when there are enough of them.
    let mut sizes: Vec<usize> = rows.iter().map(|r| r.examples).collect();
    sizes.sort_unstable();
    sizes.dedup();
    if let (Some(primary), true) = (meta.metrics.first(), sizes.len() >= 6) {
        let from = sizes[sizes.len() / 2];
        figs.push(Figure::Chart(ChartFigure {
            name: "learning_curve_zoom".into(),
            title: format!("{}: {} from {from} examples on (mean ± std)", meta.name, primary.name),
            panels: vec![panel_from(primary, from as f64)],
            columns: 1,
        }));
    }
    if meta.design == "stream" {
        figs.push(stream_missions(meta, rows));
    }
    if let (Some(spec), Some(primary)) = (&meta.effort, meta.metrics.first()) {
        figs.extend(
            effort::axes(spec).into_iter().filter_map(|axis| effort::figure(meta, rows, primary, axis, spec.points)),
        );
    }
    if meta.metrics.len() > 1 {
        figs.push(Figure::Chart(ChartFigure {
            name: "all_metrics".into(),
            title: format!("{}: every metric (mean ± std)", meta.name),
            panels: meta.metrics.iter().map(panel).collect(),
            columns: 2,
        }));
    }
    figs
}

/// Each repetition's value of `metric` at `arm`'s last round.
pub(crate) fn last_values(rows: &[Measurement], arm: &str, metric: &str) -> BTreeMap<usize, f64> {
    let mut last: BTreeMap<usize, (usize, f64)> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.arm == arm && r.metric == metric) {
        let e = last.entry(r.repetition).or_insert((r.round, r.value));
        if r.round >= e.0 {
            *e = (r.round, r.value);
        }
    }
    last.into_iter().map(|(rep, (_, v))| (rep, v)).collect()
}

/// The `stream` design's section of `summary.md`: per arm, the missions
/// asked, the mean regret of the executed ones, the running totals at the
/// last mission, and paired tests of the totals against the first arm
/// (pairs: repetitions, which share the world and the missions).
fn stream_section(meta: &RunMeta, rows: &[Measurement]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## Missions (stream design)\n");
    let unit = stream_unsafe_unit(rows);
    // the teacher's effort: demonstrated cells (navigation), else the label and demonstration queries
    let effort: Vec<&str> = if unit == "cells" {
        vec!["demo_cells"]
    } else {
        ["label_queries", "demo_queries"].into_iter().filter(|m| rows.iter().any(|r| r.metric == *m)).collect()
    };
    if unit == "cells" {
        let _ = writeln!(
            s,
            "Per arm over repetitions: missions it asked the teacher about, the mean true-cost regret of the missions \
             it executed on its own (T(plan) / T(optimal) − 1), and at the last mission the summed regret, the \
             executed missions that crossed unsafe terrain and the demonstrated cells (seed set included).\n"
        );
    } else {
        let _ = writeln!(
            s,
            "Per arm over repetitions: missions on which it asked the teacher at least once, the mean regret of the \
             mission steps it executed on its own (`mission_regret`, the evaluator's measure; skills: end-effector \
             RMSE of the executed segment against the ideal motion, m), and at the last mission the summed regret, \
             the missions that executed a step missing {} unasked, and the teacher's queries ({}).\n",
            unit.replace('_', " "),
            effort.join(", ")
        );
    }
    // permission arms: how many demonstrations were learned and how many plans the teacher let go
    let permission = rows.iter().any(|r| r.metric == "permissions_granted");
    let (extra_head, extra_rule) = if permission { (" queries | permissions_granted |", "---|---|") } else { ("", "") };
    let _ = writeln!(
        s,
        "| arm | missions | asked | mean regret (executed) | cumulative_regret ↓ | unsafe_missions ↓ | {} \
         |{extra_head}",
        effort.join(" | ")
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|{}{extra_rule}", "---|".repeat(effort.len()));
    let totals = ["missions_asked", "cumulative_regret", "unsafe_missions"];
    for arm in &meta.arms {
        let missions: Vec<f64> = {
            let mut per: BTreeMap<usize, usize> = BTreeMap::new();
            for r in rows.iter().filter(|r| &r.arm == arm && r.metric == "asked") {
                *per.entry(r.repetition).or_default() += 1;
            }
            per.into_values().map(|n| n as f64).collect()
        };
        let executed: Vec<f64> = {
            let mut per: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
            for r in rows.iter().filter(|r| &r.arm == arm && r.metric == "mission_regret") {
                per.entry(r.repetition).or_default().push(r.value);
            }
            per.into_values().map(|v| mean_std(&v).0).collect()
        };
        let last = |m: &str| format_values(&last_values(rows, arm, m).into_values().collect::<Vec<_>>());
        let _ = write!(s, "| {arm} | {} |", format_values(&missions));
        let v: Vec<String> = totals.iter().map(|m| last(m)).collect();
        let _ = write!(s, " {} | {} | {} | {} |", v[0], format_values(&executed), v[1], v[2]);
        for m in &effort {
            let _ = write!(s, " {} |", last(m));
        }
        if permission {
            for m in ["queries", "permissions_granted"] {
                let _ = write!(s, " {} |", last(m));
            }
        }
        let _ = writeln!(s);
    }
    if meta.arms.len() > 1 {
        let _ = writeln!(
            s,
            "\nPaired against {} (t-test p / Wilcoxon p over repetitions; not corrected for the several tests):\n",
            meta.arms[0]
        );
        let paired: Vec<&str> = totals
            .iter()
            .copied()
            .chain(effort.iter().copied().filter(|_| unit != "cells"))
            .chain(permission.then_some("queries"))
            .collect();
        let _ = writeln!(s, "| arm | {} |", paired.join(" | "));
        let _ = writeln!(s, "|---|{}", "---|".repeat(paired.len()));
        for arm in &meta.arms[1..] {
            let _ = write!(s, "| {arm} |");
            for m in &paired {
                let (a, b) = (last_values(rows, &meta.arms[0], m), last_values(rows, arm, m));
                let reps: Vec<usize> = a.keys().filter(|k| b.contains_key(k)).copied().collect();
                let x: Vec<f64> = reps.iter().map(|k| a[k]).collect();
                let y: Vec<f64> = reps.iter().map(|k| b[k]).collect();
                let (t, w) = (paired_t_test(&x, &y), wilcoxon_signed_rank(&x, &y));
                let p = |v: f64| if v.is_nan() { "–".to_string() } else { format!("{v:.3}") };
                let _ = write!(s, " {} / {} |", p(t.p_value), p(w.p_value));
            }
            let _ = writeln!(s);
        }
    }
    s
}

/// What a stream run's unsafe parts are (`mission_unsafe_<unit>` rows):
/// `cells` (navigation) unless the rows say otherwise.
fn stream_unsafe_unit(rows: &[Measurement]) -> &str {
    rows.iter().find_map(|r| r.metric.strip_prefix("mission_unsafe_")).unwrap_or("cells")
}

/// The `stream` design's running totals against the mission number, one
/// panel each (mean ± std over repetitions): the teacher's queries, the
/// true-cost regret of the executed missions and the unsafe ones; with
/// permission arms also the demonstrations learned.
fn stream_missions(meta: &RunMeta, rows: &[Measurement]) -> Figure {
    let panel = |metric: &str, title: &str| {
        let c = curve(rows, metric);
        let series = meta
            .arms
            .iter()
            .filter_map(|arm| {
                let pts = c.get(arm)?;
                let (mut x, mut y, mut err) = (Vec::new(), Vec::new(), Vec::new());
                for (&round, p) in pts {
                    let (ym, ys) = mean_std(&p.values);
                    x.push(round as f64);
                    y.push(ym);
                    err.push(ys);
                }
                Some(Series::line(arm.clone(), x, y).with_err(err))
            })
            .collect();
        Panel { title: title.into(), x_label: "mission".into(), y_label: metric.into(), series, ..Panel::default() }
    };
    let mut panels = vec![
        panel("missions_asked", "missions asked (teacher queries)"),
        panel("cumulative_regret", "cumulative regret of executed missions (lower is better)"),
        if stream_unsafe_unit(rows) == "cells" {
            panel("unsafe_missions", "executed missions over unsafe terrain (lower is better)")
        } else {
            panel("unsafe_missions", "missions that executed an unsafe step (lower is better)")
        },
    ];
    let mut columns = 3;
    if stream_unsafe_unit(rows) != "cells" && rows.iter().any(|r| r.metric == "label_queries") {
        // a mission asks several questions (skills): the labels asked, seed set aside
        panels.insert(1, panel("label_queries", "label queries asked"));
        columns = 2;
    }
    if rows.iter().any(|r| r.metric == "permissions_granted") {
        // permission arms ask as often but learn less: the demonstrations learned, seed set included
        panels.insert(1, panel("queries", "demonstrations learned (seed set included)"));
        columns = 2;
    }
    Figure::Chart(ChartFigure {
        name: "stream_missions".into(),
        title: format!("{}: running totals per mission (mean ± std over {} repetitions)", meta.name, meta.repetitions),
        panels,
        columns,
    })
}

/// Writes `summary.md` and (if `plots`) `plots/*.{png,svg}`; returns the summary text.
pub fn write_report(dir: &RunDir, meta: &RunMeta, rows: &[Measurement], plots: bool) -> Result<String, Error> {
    let summary = summary_markdown(meta, rows);
    dir.write("summary.md", summary.as_bytes())?;
    if plots {
        for fig in learning_curves(meta, rows) {
            for (ext, bytes) in render::render(&fig)? {
                dir.write(&format!("plots/{}.{ext}", fig.name()), &bytes)?;
            }
        }
    }
    Ok(summary)
}

/// Rebuilds `summary.md` and the plots of run folder `dir` from its
/// `metrics.csv` and `manifest.json`; returns the summary text. Each file is
/// replaced atomically.
pub fn rebuild(dir: &std::path::Path) -> Result<String, Error> {
    rebuild_with(dir, None)
}

/// [`rebuild`], with the paired comparisons of the metrics `compare` selects
/// instead of those recorded in the manifest (`alfd report DIR --compare`).
/// The manifest is left as it is.
pub fn rebuild_with(dir: &std::path::Path, compare: Option<&CompareMetrics>) -> Result<String, Error> {
    let manifest_path = dir.join("manifest.json");
    let text = String::from_utf8_lossy(&read_regular(&manifest_path)?).into_owned();
    let bad = |m: String| Error::Data(DataError::Read { file: manifest_path.clone(), message: m });
    let manifest: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let mut meta: RunMeta =
        serde_json::from_value(manifest.get("report").cloned().ok_or_else(|| bad("no `report` entry".into()))?)
            .map_err(|e| bad(format!("`report` entry: {e}")))?;
    if meta.design.is_empty() {
        let kind = manifest.pointer("/config/design/kind").and_then(serde_json::Value::as_str);
        meta.design = kind.unwrap_or_default().to_string();
    }
    if let Some(spec) = compare {
        meta.set_compare(spec)?;
    }
    let plots = manifest.pointer("/config/output/plots").and_then(serde_json::Value::as_bool).unwrap_or(true);
    let csv_path = dir.join("metrics.csv");
    let bytes = read_regular(&csv_path)?;
    let rows = check::check_csv(&bytes, &csv_path, &check::Expected::of(&manifest, &meta))?;
    let summary = summary_markdown(&meta, &rows);
    write_atomic(&dir.join("summary.md"), summary.as_bytes())?;
    if plots {
        let plot_dir = dir.join("plots");
        std::fs::create_dir_all(&plot_dir).map_err(|e| Error::io(&plot_dir, e))?;
        for fig in learning_curves(&meta, &rows) {
            for (ext, bytes) in render::render(&fig)? {
                write_atomic(&plot_dir.join(format!("{}.{ext}", fig.name())), &bytes)?;
            }
        }
    }
    Ok(summary)
}

/// The bytes of `path`, which must be a regular file (a FIFO would block).
fn read_regular(path: &std::path::Path) -> Result<Vec<u8>, Error> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if !meta.is_file() {
        return Err(Error::Data(DataError::Read { file: path.into(), message: "not a regular file".into() }));
    }
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows() -> Vec<Measurement> {
        let mut v = Vec::new();
        for rep in 0..2 {
            for round in 0..3 {
                for (arm, base) in [("a", 2.0), ("b", 3.0)] {
                    v.push(Measurement {
                        arm: arm.into(),
                        repetition: rep,
                        round,
                        examples: round * 5,
                        metric: "cost_ratio_mean".into(),
                        value: base - round as f64 * 0.25 + rep as f64 * 0.1,
                    });
                }
            }
        }
        v
    }

    fn meta() -> RunMeta {
        RunMeta {
            name: "t".into(),
            description: String::new(),
            domain: "navigation".into(),
            arms: vec!["a".into(), "b".into()],
            metrics: vec![MetricInfo::new("cost_ratio_mean", "mean cost ratio", false)],
            repetitions: 2,
            tables: Vec::new(),
            compare: None,
            design: String::new(),
            counters: None,
            effort: None,
            stopping: BTreeMap::new(),
        }
    }

    #[test]
    fn compared_metrics_get_sections_in_order_and_a_multiple_testing_note() {
        let mut m = meta();
        m.metrics.push(MetricInfo::new("regret", "regret", false));
        m.metrics.push(MetricInfo::new("unmeasured", "never reported", false));
        let mut rows = rows();
        rows.extend(rows.clone().into_iter().map(|r| Measurement { metric: "regret".into(), ..r }));
        let s = summary_markdown(&m, &rows);
        assert_eq!(s.matches("## Paired comparisons of ").count(), 1, "default: the primary only");
        assert!(!s.contains("not across the"), "{s}");
        m.set_compare(&CompareMetrics::parse("unmeasured,regret,cost_ratio_mean")).unwrap();
        let s = summary_markdown(&m, &rows);
        let at = |h: &str| s.find(h).unwrap_or_else(|| panic!("{h}: {s}"));
        assert!(at("of unmeasured\n") < at("of regret\n") && at("of regret\n") < at("of cost_ratio_mean\n"));
        assert!(s.contains("No measurements of unmeasured in this run."), "{s}");
        assert!(s.contains("not across the 3 metrics compared"), "{s}");
        m.set_compare(&CompareMetrics::parse("none")).unwrap();
        assert!(!summary_markdown(&m, &rows).contains("## Paired comparisons"));
        let e = m.set_compare(&CompareMetrics::parse("regrets")).unwrap_err().to_string();
        assert!(e.starts_with("--compare: unknown metric \"regrets\"") && e.contains("cost_ratio_mean, regret"), "{e}");
    }

    #[test]
    fn subsets_final_round_is_the_largest_size_of_every_draw() {
        // draws 0..3 of sizes 5 and 10; draw 0 also fits each whole set (a: 20, b: 15)
        let mut rows = Vec::new();
        for (arm, whole, base) in [("a", 20, 1.0), ("b", 15, 2.0)] {
            for rep in 0..3 {
                for (round, examples) in [(0, 5), (1, 10), (2, whole)] {
                    if round == 2 && rep > 0 {
                        continue;
                    }
                    let value = base - 0.1 * round as f64 + 0.01 * rep as f64;
                    rows.push(Measurement {
                        arm: arm.into(),
                        repetition: rep,
                        round,
                        examples,
                        metric: "cost_ratio_mean".into(),
                        value,
                    });
                }
            }
        }
        let mut m = meta();
        m.repetitions = 3;
        // read as a sequential run: each draw's last round, mixed sizes, and a "final" comparison
        let s = summary_markdown(&m, &rows);
        assert!(s.contains("| a | 2 | 13.3 |"), "{s}");
        assert!(s.contains("| final |"), "{s}");
        assert!(s.contains("; 3 repetitions. Values are mean ± sample std over repetitions"), "{s}");
        assert!(s.contains("Pairs are repetitions (same world"), "{s}");
        m.design = "subsets".into();
        let s = summary_markdown(&m, &rows);
        // what the means are over: the draws, not repetitions of the run
        assert!(
            s.contains(
                "; 3 subset draws per size, the whole training set fitted once. Values are mean ± sample std over \
                 subset draws"
            ),
            "{s}"
        );
        assert!(s.contains("Pairs are subset draws (same world") && !s.contains("repetition"), "{s}");
        assert!(s.contains("| a | 1 | 10 | 0.9100 ± 0.0100 |"), "{s}");
        assert!(s.contains("| b | 1 | 10 | 1.910 ± 0.010 |"), "{s}");
        assert!(s.contains("whole training set (fitted once) is the last row"), "{s}");
        assert!(!s.contains("| final |") && !s.contains("Final models"), "no comparison of unequal whole sets: {s}");
    }

    #[test]
    fn summary_has_final_means() {
        let s = summary_markdown(&meta(), &rows());
        // arm a, final round 2: values 1.5 and 1.6 -> mean 1.55, std 0.0707
        assert!(s.contains("| a | 2 | 10 | 1.550 ± 0.071 |"), "{s}");
        assert!(s.contains("cost_ratio_mean ↓"));
    }

    #[test]
    fn curves_have_error_bars_per_arm() {
        let f = learning_curves(&meta(), &rows());
        let Figure::Chart(c) = &f[0] else { panic!() };
        assert_eq!(c.panels[0].series.len(), 2);
        let s = &c.panels[0].series[0];
        assert_eq!(s.x, vec![0.0, 5.0, 10.0]);
        assert!((s.err.as_ref().unwrap()[0] - 0.070_710_678).abs() < 1e-6);
    }

    #[test]
    fn comparisons_name_the_better_arm() {
        let s = summary_markdown(&meta(), &rows());
        // a is lower than b by exactly 1 in every repetition: significant everywhere
        assert!(
            s.contains(
                "**a vs b** on cost_ratio_mean (paired t-test at the 5 % level): a is better at 0, 5, 10 examples (p < 0.01 at 0, 5, 10)."
            ),
            "{s}"
        );
        assert!(s.contains("| 5 | 1.800 ± 0.071 | 2.800 ± 0.071 | 2 |"), "{s}");
        assert!(s.contains("| pairs | t-test p | Holm p | Wilcoxon p |"), "{s}");
        assert!(
            s.contains("After Holm's correction over the 3 t-tests of this section: a is better at 0, 5, 10."),
            "{s}"
        );
    }

    #[test]
    fn comparisons_pair_equal_training_set_sizes_not_rounds() {
        // b starts from 5 examples (seeded from another arm): its round r has 5 (r + 1) examples
        let mut v = rows();
        for m in v.iter_mut().filter(|m| m.arm == "b") {
            m.examples += 5;
        }
        let s = summary_markdown(&meta(), &v);
        // only sizes 5 and 10 are shared; at 5, a is its round 1 (1.80) and b its round 0 (3.05)
        assert!(s.contains("| 5 | 1.800 ± 0.071 | 3.050 ± 0.071 | 2 |"), "{s}");
        let table = &s[s.find("### a vs b").expect("comparison table")..];
        assert!(!table.contains("| 0 |"), "{s}");
        assert!(!table.contains("| 15 |"), "{s}");
    }

    #[test]
    fn arms_ending_at_different_sizes_get_a_final_comparison() {
        // skill-like: "b" is the passive baseline (round 0 only), "a" stops
        // at a repetition-dependent round with fewer errors
        let mut v = Vec::new();
        let a_last = [2usize, 1, 3, 2];
        for (rep, &last) in a_last.iter().enumerate() {
            let noise = [0.01, -0.02, 0.015, 0.0][rep];
            v.push(Measurement {
                arm: "b".into(),
                repetition: rep,
                round: 0,
                examples: 4,
                metric: "cost_ratio_mean".into(),
                value: 0.10 + noise,
            });
            for round in 0..=last {
                v.push(Measurement {
                    arm: "a".into(),
                    repetition: rep,
                    round,
                    examples: 4 + round,
                    metric: "cost_ratio_mean".into(),
                    value: 0.10 + noise - 0.02 * round as f64 + 0.003 * rep as f64,
                });
            }
        }
        let s = summary_markdown(&meta(), &v);
        let table = &s[s.find("### a vs b").expect("comparison table")..];
        assert!(table.contains("| final |"), "{s}");
        assert!(s.contains("Final models (each repetition's last round): a is better (p = "), "{s}");
        // equal final sizes: no extra row
        let s = summary_markdown(&meta(), &rows());
        assert!(!s.contains("| final |"), "{s}");
    }

    #[test]
    fn zoom_plot_keeps_the_upper_half_of_the_sizes() {
        let mut v = Vec::new();
        for n in [5, 10, 15, 20, 25, 30] {
            for arm in ["a", "b"] {
                v.push(Measurement {
                    arm: arm.into(),
                    repetition: 0,
                    round: n / 5,
                    examples: n,
                    metric: "cost_ratio_mean".into(),
                    value: 1.0 + 1.0 / n as f64,
                });
            }
        }
        let figs = learning_curves(&meta(), &v);
        let zoom = figs.iter().find(|f| f.name() == "learning_curve_zoom").expect("a zoom plot");
        let Figure::Chart(c) = zoom else { panic!() };
        assert_eq!(c.panels[0].series[0].x, vec![20.0, 25.0, 30.0]);
        // three sizes: no zoom
        v.retain(|m| m.examples <= 15);
        assert!(learning_curves(&meta(), &v).iter().all(|f| f.name() != "learning_curve_zoom"));
    }

    #[test]
    fn final_round_is_per_repetition_and_tables_are_included() {
        // Arm b stops after round 1 in repetition 0: its final values are rounds 1 and 2.
        let rows: Vec<Measurement> =
            rows().into_iter().filter(|r| !(r.arm == "b" && r.repetition == 0 && r.round == 2)).collect();
        let mut m = meta();
        m.tables.push(table::ResultTable {
            title: "Results".into(),
            initial: "M0".into(),
            finals: "M1".into(),
            columns: vec![table::TableColumn::new("cost_ratio_mean", "ratio", table::ColumnFormat::Value)],
            notes: Vec::new(),
        });
        let s = summary_markdown(&m, &rows);
        // b: 3 - 0.25 = 2.75 (rep 0, round 1) and 3 - 0.5 + 0.1 = 2.6 (rep 1, round 2)
        assert!(s.contains("| b | 2 | 7.5 | 2.675 ± 0.106 |"), "{s}");
        assert!(s.contains("## Results") && s.contains("| M1 | b | 1.5 | 2.675 ± 0.106 |"), "{s}");
    }

    #[test]
    fn mean_std_format() {
        assert_eq!(format_mean_std(1.23456, 0.01234), "1.235 ± 0.012");
        assert_eq!(format_mean_std(1234.4, 10.0), "1234 ± 10");
    }
}
