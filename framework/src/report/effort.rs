//! Learning curves at equal teacher effort (`output.x_axis`): the primary
//! metric against demonstrated length, teacher seconds or query count
//! instead of training-set size, and the paired tests between arms at equal
//! effort.
//!
//! Arms reach different effort values (a long demonstration costs more than
//! a short one), so the curves are put on one grid first. Each
//! repetition's curve — the primary metric against the effort counter of
//! `metrics.csv` at every measured round — is interpolated **linearly
//! between its observed points** onto `output.x_points` evenly spaced effort
//! values from the smallest to the largest effort any curve reached. There
//! is **no extrapolation**: a repetition has no value below its first or
//! above its last observed effort, and the tables say how many repetitions
//! have a value at each grid point (`n/R`) where not all do, rather than
//! inventing one. Rounds that added no effort of this kind (a skill label
//! adds no seconds of motion) are merged: the last round at an effort value
//! stands for it. The paired t-test (raw and Holm-adjusted over every test
//! of the section), and the Wilcoxon signed-rank test then run per grid
//! point over the repetitions both arms have a value for.

use super::compare::{common_pairs, holm, p_text};
use super::{RunMeta, format_values};
use crate::figure::{ChartFigure, Figure, PALETTE, Panel, Series, SeriesStyle};
use crate::metrics::{Measurement, MetricInfo, mean_std};
use crate::stats::{TestResult, paired_t_test, wilcoxon_signed_rank};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// An effort axis of `output.x_axis` (besides `examples`, the training-set
/// size, which the report always shows).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EffortAxis {
    /// Questions asked (`queries`): demonstrations, labels and corrections alike.
    Queries,
    /// Demonstrated path length in cells (navigation, `demo_cells`).
    DemoCells,
    /// Demonstrated path length in metres (navigation, `demo_m`: 8-connected
    /// step lengths times the cell size).
    DemoM,
    /// Seconds of demonstrated motion (skills, `demo_seconds`).
    DemoS,
    /// The teacher's seconds: a person's recorded answer times
    /// (`teacher_seconds`) when the run has them, else the seconds of
    /// demonstrated motion (`demo_seconds`).
    TeacherS,
}

impl EffortAxis {
    /// Every axis, in the order of the allowed words.
    pub const ALL: [EffortAxis; 5] =
        [EffortAxis::Queries, EffortAxis::DemoCells, EffortAxis::DemoM, EffortAxis::DemoS, EffortAxis::TeacherS];

    /// What `output.x_axis` accepts, for messages.
    pub const ALLOWED: &'static str = "\"examples\" (training-set size, always shown), \"queries\", \
                                       \"demo_cells\", \"demo_m\", \"demo_s\", \"teacher_s\", or a list of them";

    /// The config word.
    pub fn word(self) -> &'static str {
        match self {
            EffortAxis::Queries => "queries",
            EffortAxis::DemoCells => "demo_cells",
            EffortAxis::DemoM => "demo_m",
            EffortAxis::DemoS => "demo_s",
            EffortAxis::TeacherS => "teacher_s",
        }
    }

    /// The axis of config word `word`.
    pub fn parse(word: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.word() == word)
    }

    /// The axis label, with its unit.
    pub fn label(self) -> &'static str {
        match self {
            EffortAxis::Queries => "queries asked",
            EffortAxis::DemoCells => "demonstrated path length (cells)",
            EffortAxis::DemoM => "demonstrated path length (m)",
            EffortAxis::DemoS => "demonstrated motion (s)",
            EffortAxis::TeacherS => "teacher time (s)",
        }
    }

    /// The `metrics.csv` counters this axis reads, in order of preference:
    /// the first one the run recorded is used.
    pub fn counters(self) -> &'static [&'static str] {
        match self {
            EffortAxis::Queries => &["queries"],
            EffortAxis::DemoCells => &["demo_cells"],
            EffortAxis::DemoM => &["demo_m"],
            EffortAxis::DemoS => &["demo_seconds"],
            EffortAxis::TeacherS => &["teacher_seconds", "demo_seconds"],
        }
    }
}

/// The equal-effort sections a run's report shows (the manifest's
/// `report.effort`; absent: none).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EffortSpec {
    /// The axes' config words (`demo_cells`, …), in order.
    pub axes: Vec<String>,
    /// Grid points per axis.
    pub points: usize,
}

/// Linear interpolation of the curve `points` (effort, value), sorted by
/// effort with distinct efforts, at `x`; `None` outside its range (no
/// extrapolation) or for an empty curve.
pub fn interpolate(points: &[(f64, f64)], x: f64) -> Option<f64> {
    let (first, last) = (points.first()?, points.last()?);
    if !(x >= first.0 && x <= last.0) {
        return None;
    }
    let i = points.partition_point(|p| p.0 < x);
    let hi = points[i];
    if hi.0 == x || i == 0 {
        return Some(hi.1);
    }
    let lo = points[i - 1];
    Some(lo.1 + (hi.1 - lo.1) * (x - lo.0) / (hi.0 - lo.0))
}

/// `n` evenly spaced values from `lo` to `hi` inclusive (`lo` alone when they are equal).
pub fn grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if hi <= lo || n < 2 {
        return vec![lo];
    }
    (0..n).map(|i| if i + 1 == n { hi } else { lo + (hi - lo) * i as f64 / (n - 1) as f64 }).collect()
}

/// One repetition's curve: (effort, value) sorted by effort, rounds that
/// added no effort merged into the last of them.
fn merge_ties(mut by_round: Vec<(usize, f64, f64)>) -> Vec<(f64, f64)> {
    by_round.sort_by_key(|&(round, ..)| round);
    let mut pts: Vec<(usize, f64, f64)> = by_round;
    // effort is cumulative, so sorted by round it is sorted by effort; the
    // subsets design draws each size anew, so sort by effort, then round
    pts.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(pts.len());
    for (_, x, y) in pts {
        match out.last_mut() {
            Some(last) if last.0 == x => last.1 = y,
            _ => out.push((x, y)),
        }
    }
    out
}

/// Learning curves by effort: arm → repetition → (effort, value) points,
/// sorted by effort.
pub type Curves = BTreeMap<String, BTreeMap<usize, Vec<(f64, f64)>>>;

/// The curves of `metric` against counter `counter`: arm → repetition →
/// points. A round without a row of the counter (it had none of that effort
/// yet) counts 0.
pub fn effort_curves(rows: &[Measurement], metric: &str, counter: &str) -> Curves {
    let mut effort: BTreeMap<(&str, usize, usize), f64> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.metric == counter) {
        effort.insert((r.arm.as_str(), r.repetition, r.round), r.value);
    }
    // arm → repetition → (round, effort, value)
    type Raw = BTreeMap<String, BTreeMap<usize, Vec<(usize, f64, f64)>>>;
    let mut raw: Raw = BTreeMap::new();
    for r in rows.iter().filter(|r| r.metric == metric && r.value.is_finite()) {
        let x = effort.get(&(r.arm.as_str(), r.repetition, r.round)).copied().unwrap_or(0.0);
        raw.entry(r.arm.clone()).or_default().entry(r.repetition).or_default().push((r.round, x, r.value));
    }
    raw.into_iter().map(|(arm, reps)| (arm, reps.into_iter().map(|(k, v)| (k, merge_ties(v))).collect())).collect()
}

/// The counter `axis` reads in `rows` (the first of its candidates present).
pub fn counter_of(axis: EffortAxis, rows: &[Measurement]) -> Option<&'static str> {
    axis.counters().iter().copied().find(|c| rows.iter().any(|r| r.metric == *c))
}

/// Curves on a common grid: the grid, and arm → grid index → repetition → value.
pub struct OnGrid {
    /// The effort values.
    pub grid: Vec<f64>,
    /// arm → per grid point, repetition → interpolated value (only the
    /// repetitions whose observed range covers the point).
    pub values: BTreeMap<String, Vec<BTreeMap<usize, f64>>>,
}

/// Interpolates every curve onto `points` evenly spaced efforts spanning all of them.
pub fn on_grid(curves: &Curves, points: usize) -> Option<OnGrid> {
    let all = curves.values().flat_map(BTreeMap::values).flatten();
    let lo = all.clone().map(|p| p.0).reduce(f64::min)?;
    let hi = all.map(|p| p.0).reduce(f64::max)?;
    let grid = grid(lo, hi, points);
    let values = curves
        .iter()
        .map(|(arm, reps)| {
            let at = grid
                .iter()
                .map(|&x| reps.iter().filter_map(|(&rep, pts)| interpolate(pts, x).map(|v| (rep, v))).collect())
                .collect();
            (arm.clone(), at)
        })
        .collect();
    Some(OnGrid { grid, values })
}

/// A grid value as printed: up to 4 significant digits.
fn fmt_x(x: f64) -> String {
    let a = x.abs();
    let decimals = if a == 0.0 { 0 } else { (3 - a.log10().floor() as i32).clamp(0, 4) as usize };
    let s = format!("{x:.decimals$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// One paired test at one grid point.
struct Test {
    at: usize,
    a: usize,
    b: usize,
    xa: Vec<f64>,
    xb: Vec<f64>,
    t: TestResult,
    w: TestResult,
    holm: f64,
    a_wins: bool,
}

/// The summary section of `axis` for the primary metric `metric`.
pub fn section(meta: &RunMeta, rows: &[Measurement], metric: &MetricInfo, axis: EffortAxis, points: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## {} at equal {}: {}\n", metric.name, axis.word(), axis.label());
    let Some(counter) = counter_of(axis, rows) else {
        let _ = writeln!(
            s,
            "This run recorded none of the effort this axis reads ({}: `{}` in metrics.csv), so there is no curve \
             by {}.",
            axis.label(),
            axis.counters().join("` or `"),
            axis.word()
        );
        return s;
    };
    let curves = effort_curves(rows, &metric.name, counter);
    let Some(g) = on_grid(&curves, points) else {
        let _ = writeln!(s, "No measurements of {} in this run.", metric.name);
        return s;
    };
    let reps = meta.repetitions;
    let many = meta.replicate_noun().1;
    let _ = writeln!(
        s,
        "x: the counter `{counter}` of metrics.csv at each round. Each {one}'s curve is interpolated linearly between \
         its observed points onto {} evenly spaced values from {} to {}; no extrapolation: a {one} has no value \
         outside the effort range it reached, and `(n/{reps})` marks grid points only n of the {reps} {many} reach. \
         Rounds that added no `{counter}` are merged (the last stands for the value). Values are mean ± sample std \
         over the {many} with a value.\n",
        g.grid.len(),
        fmt_x(g.grid[0]),
        fmt_x(*g.grid.last().unwrap_or(&g.grid[0])),
        one = meta.replicate_noun().0,
    );
    let arms: Vec<&String> = meta.arms.iter().filter(|a| g.values.contains_key(*a)).collect();
    let _ = write!(s, "| {} |", axis.word());
    for a in &arms {
        let _ = write!(s, " {a} |");
    }
    let _ = writeln!(s, "\n|{}", "---|".repeat(arms.len() + 1));
    for (i, x) in g.grid.iter().enumerate() {
        let _ = write!(s, "| {} |", fmt_x(*x));
        for a in &arms {
            let v: Vec<f64> = g.values[*a][i].values().copied().collect();
            let cover = if v.len() < reps && !v.is_empty() { format!(" ({}/{reps})", v.len()) } else { String::new() };
            let _ = write!(s, " {}{cover} |", format_values(&v));
        }
        let _ = writeln!(s);
    }
    if arms.len() < 2 {
        return s;
    }
    let mut tests = Vec::new();
    for i in 0..arms.len() {
        for j in i + 1..arms.len() {
            for at in 0..g.grid.len() {
                let (va, vb) = (&g.values[arms[i]][at], &g.values[arms[j]][at]);
                let (xa, xb) = common_pairs(va, vb);
                if xa.is_empty() {
                    continue;
                }
                let (ma, mb) = (mean_std(&xa).0, mean_std(&xb).0);
                tests.push(Test {
                    at,
                    a: i,
                    b: j,
                    t: paired_t_test(&xa, &xb),
                    w: wilcoxon_signed_rank(&xa, &xb),
                    holm: f64::NAN,
                    a_wins: if metric.higher_is_better { ma > mb } else { ma < mb },
                    xa,
                    xb,
                });
            }
        }
    }
    let adjusted = holm(&tests.iter().map(|t| t.t.p_value).collect::<Vec<_>>());
    for (t, p) in tests.iter_mut().zip(adjusted) {
        t.holm = p;
    }
    let family = tests.iter().filter(|t| !t.t.p_value.is_nan()).count();
    let _ = writeln!(
        s,
        "\n### Paired tests at equal {}\n\nPairs are {many} with a value for both arms at the grid point. p-values: \
         paired t-test / the same Holm-adjusted over the {family} t-tests of this section / Wilcoxon signed-rank; \
         `*` p < 0.05, `**` p < 0.01. {} is better when {}.\n",
        axis.word(),
        metric.name,
        if metric.higher_is_better { "higher" } else { "lower" }
    );
    let _ = writeln!(s, "| {} | pair | first | second | pairs | t-test p | Holm p | Wilcoxon p |", axis.word());
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for t in &tests {
        let _ = writeln!(
            s,
            "| {} | {} vs {} | {} | {} | {} | {} | {} | {} |",
            fmt_x(g.grid[t.at]),
            arms[t.a],
            arms[t.b],
            format_values(&t.xa),
            format_values(&t.xb),
            t.xa.len(),
            p_text(t.t.p_value),
            p_text(t.holm),
            p_text(t.w.p_value)
        );
    }
    let _ = writeln!(s);
    for i in 0..arms.len() {
        for j in i + 1..arms.len() {
            let pair: Vec<&Test> = tests.iter().filter(|t| t.a == i && t.b == j).collect();
            let at = |keep: &dyn Fn(&Test) -> bool| -> String {
                let v: Vec<String> = pair.iter().filter(|t| keep(t)).map(|t| fmt_x(g.grid[t.at])).collect();
                v.join(", ")
            };
            let mut parts = Vec::new();
            for (name, wins) in [(arms[i], true), (arms[j], false)] {
                let raw = at(&|t| t.t.p_value < 0.05 && t.a_wins == wins);
                if !raw.is_empty() {
                    let adj = at(&|t| t.holm < 0.05 && t.a_wins == wins);
                    let adj = if adj.is_empty() { "none after Holm".into() } else { format!("after Holm at {adj}") };
                    parts.push(format!("{name} is better at {raw} {} ({adj})", axis.word()));
                }
            }
            if parts.is_empty() {
                parts.push(format!("no significant difference at any grid point of {}", axis.word()));
            }
            let _ = writeln!(
                s,
                "- **{} vs {}** on {} at equal {} (paired t-test at the 5 % level): {}.",
                arms[i],
                arms[j],
                metric.name,
                axis.word(),
                parts.join("; ")
            );
        }
    }
    s
}

/// The learning curve of `metric` by `axis`: each arm's mean over the
/// repetitions with a value at each grid point, a solid line (± std) where
/// every repetition of the arm has one, dashed in the arm's colour where
/// only some (at least half) have one; grid points fewer reach are left out.
pub fn figure(
    meta: &RunMeta,
    rows: &[Measurement],
    metric: &MetricInfo,
    axis: EffortAxis,
    points: usize,
) -> Option<Figure> {
    let counter = counter_of(axis, rows)?;
    let g = on_grid(&effort_curves(rows, &metric.name, counter), points)?;
    let mut series = Vec::new();
    for (k, arm) in meta.arms.iter().enumerate() {
        let Some(at) = g.values.get(arm) else { continue };
        let color = PALETTE[k % PALETTE.len()];
        let reps = at.iter().map(BTreeMap::len).max().unwrap_or(0);
        let (mut full, mut some) = ((Vec::new(), Vec::new(), Vec::new()), (Vec::new(), Vec::new()));
        for (i, v) in at.iter().enumerate() {
            if v.is_empty() || 2 * v.len() < reps {
                continue;
            }
            let (m, sd) = mean_std(&v.values().copied().collect::<Vec<_>>());
            some.0.push(g.grid[i]);
            some.1.push(m);
            if v.len() == reps {
                full.0.push(g.grid[i]);
                full.1.push(m);
                full.2.push(sd);
            }
        }
        let (solid, n_full) = (!full.0.is_empty(), full.0.len());
        if solid {
            series.push(Series::line(arm.clone(), full.0, full.1).with_err(full.2).with_color(color));
        }
        if some.0.len() > n_full {
            let label = if solid { String::new() } else { arm.clone() };
            series.push(Series::line(label, some.0, some.1).with_color(color).with_style(SeriesStyle::Dashed));
        }
    }
    if series.is_empty() {
        return None;
    }
    Some(Figure::Chart(ChartFigure {
        name: format!("learning_curve_{}", axis.word()),
        title: format!(
            "{}: {} by {} (interpolated; mean ± std over {} {}; dashed: only some reach it)",
            meta.name,
            metric.name,
            axis.word(),
            meta.repetitions,
            meta.replicate_noun().1
        ),
        panels: vec![Panel {
            title: format!("{} ({} is better)", metric.name, if metric.higher_is_better { "higher" } else { "lower" }),
            x_label: axis.label().into(),
            y_label: metric.name.clone(),
            series,
            ..Panel::default()
        }],
        columns: 1,
    }))
}

/// The axes of `spec`, skipping words that name none (checked when the config is read).
pub fn axes(spec: &EffortSpec) -> Vec<EffortAxis> {
    spec.axes.iter().filter_map(|w| EffortAxis::parse(w)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(arm: &str, rep: usize, round: usize, metric: &str, value: f64) -> Measurement {
        Measurement { arm: arm.into(), repetition: rep, round, examples: round + 1, metric: metric.into(), value }
    }

    #[test]
    fn interpolation_matches_hand_computed_values() {
        let c = [(10.0, 4.0), (30.0, 2.0), (40.0, 1.5)];
        assert_eq!(interpolate(&c, 10.0), Some(4.0));
        // a quarter of the way from 10 to 30: 4 + (2 − 4) · 5/20 = 3.5
        assert_eq!(interpolate(&c, 15.0), Some(3.5));
        assert_eq!(interpolate(&c, 30.0), Some(2.0));
        // 2 + (1.5 − 2) · 6/10 = 1.7
        assert!((interpolate(&c, 36.0).unwrap() - 1.7).abs() < 1e-12);
        assert_eq!(interpolate(&c, 40.0), Some(1.5));
        assert_eq!(interpolate(&c, 9.999), None, "no extrapolation below");
        assert_eq!(interpolate(&c, 40.001), None, "no extrapolation above");
        assert_eq!(interpolate(&c, f64::NAN), None);
        assert_eq!(interpolate(&[], 1.0), None);
        assert_eq!(interpolate(&[(5.0, 2.0)], 5.0), Some(2.0));
        assert_eq!(grid(0.0, 30.0, 4), vec![0.0, 10.0, 20.0, 30.0]);
        assert_eq!(grid(7.0, 7.0, 4), vec![7.0]);
    }

    #[test]
    fn rounds_without_new_effort_are_merged_into_the_last() {
        // round 1 added labels but no seconds: the round-2 value stands at 5 s
        let c = merge_ties(vec![(2, 5.0, 0.5), (0, 2.0, 1.0), (1, 5.0, 0.8), (3, 9.0, 0.1)]);
        assert_eq!(c, vec![(2.0, 1.0), (5.0, 0.5), (9.0, 0.1)]);
    }

    fn meta() -> RunMeta {
        RunMeta {
            name: "t".into(),
            description: String::new(),
            domain: "navigation".into(),
            arms: vec!["short".into(), "long".into()],
            metrics: vec![MetricInfo::new("cost_ratio_mean", "mean cost ratio", false)],
            repetitions: 3,
            tables: Vec::new(),
            compare: None,
            design: String::new(),
            counters: None,
            effort: None,
            stopping: BTreeMap::new(),
        }
    }

    /// "long" asks for long demonstrations (40 cells each) and improves more
    /// per demonstration; "short" asks for 10-cell ones. By count, long is
    /// better everywhere; at equal demonstrated cells short is.
    fn constructed() -> Vec<Measurement> {
        let mut v = Vec::new();
        for rep in 0..3 {
            let noise = [0.0, 0.013, -0.007][rep];
            let own = [0.004, -0.006, 0.002][rep];
            for round in 0..=4 {
                let r = round as f64;
                for (arm, cells, slope, own) in [("short", 10.0, 0.1, 0.0), ("long", 40.0, 0.2, own)] {
                    v.push(m(arm, rep, round, "cost_ratio_mean", 2.0 - slope * r + noise * (1.0 + r) + own * r));
                    v.push(m(arm, rep, round, "demo_cells", 20.0 + cells * r));
                    v.push(m(arm, rep, round, "queries", 1.0 + r));
                }
            }
        }
        v
    }

    #[test]
    fn longer_demonstrations_rank_differently_by_effort_than_by_count() {
        let rows = constructed();
        let meta = meta();
        let primary = meta.metrics[0].clone();
        let by_count = section(&meta, &rows, &primary, EffortAxis::Queries, 5);
        assert!(by_count.contains("**short vs long**"), "{by_count}");
        assert!(by_count.contains("long is better at 2, 3, 4, 5 queries (after Holm at"), "{by_count}");
        assert!(!by_count.contains("short is better"), "{by_count}");
        let by_cells = section(&meta, &rows, &primary, EffortAxis::DemoCells, 5);
        // grid 20, 60, 100, 140, 180; short reaches 60 cells only: its curve ends there
        assert!(by_cells.contains("from 20 to 180"), "{by_cells}");
        let grid = on_grid(&effort_curves(&rows, "cost_ratio_mean", "demo_cells"), 5).unwrap();
        assert_eq!(grid.grid, vec![20.0, 60.0, 100.0, 140.0, 180.0]);
        // at 60 cells short is at its round 4 (2 − 0.4 = 1.6), long at one
        // demonstration (2 − 0.2 + 0.004 = 1.804) in repetition 0
        let short = &grid.values["short"][1];
        assert!((short[&0] - 1.6).abs() < 1e-12 && short.len() == 3);
        assert!((grid.values["long"][1][&0] - 1.804).abs() < 1e-12);
        assert!(grid.values["short"][2].is_empty(), "no extrapolation past 60 cells");
        assert!(by_cells.contains("short is better at 60 demo_cells"), "{by_cells}");
        assert!(!by_cells.contains("long is better"), "{by_cells}");
        // and the table says where only one arm has data: no test there
        assert!(by_cells.contains("| 100 | – |"), "{by_cells}");
    }

    #[test]
    fn partial_coverage_is_marked_not_invented() {
        let mut rows = constructed();
        // repetition 2 of long stops after round 2 (100 cells)
        rows.retain(|r| !(r.arm == "long" && r.repetition == 2 && r.round > 2));
        let meta = meta();
        let s = section(&meta, &rows, &meta.metrics[0].clone(), EffortAxis::DemoCells, 5);
        assert!(s.contains("(2/3) |"), "{s}");
        let fig = figure(&meta, &rows, &meta.metrics[0].clone(), EffortAxis::DemoCells, 5).unwrap();
        let Figure::Chart(c) = fig else { panic!() };
        assert_eq!(c.panels[0].x_label, "demonstrated path length (cells)");
        let long = c.panels[0].series.iter().find(|s| s.label == "long").unwrap();
        assert_eq!(long.x, vec![20.0, 60.0, 100.0], "solid: grid points every repetition reaches");
        assert_eq!(long.style, SeriesStyle::Line);
        // dashed, in long's colour: where 2 of its 3 repetitions reach
        let dashed = &c.panels[0].series[c.panels[0].series.iter().position(|s| s.label == "long").unwrap() + 1];
        assert_eq!((dashed.label.as_str(), dashed.style, dashed.color), ("", SeriesStyle::Dashed, long.color));
        assert_eq!(dashed.x, vec![20.0, 60.0, 100.0, 140.0, 180.0]);
    }

    #[test]
    fn missing_counter_says_so() {
        let meta = meta();
        let s = section(&meta, &constructed(), &meta.metrics[0].clone(), EffortAxis::TeacherS, 5);
        assert!(s.contains("recorded none of the effort") && s.contains("`teacher_seconds` or `demo_seconds`"), "{s}");
        assert!(figure(&meta, &constructed(), &meta.metrics[0].clone(), EffortAxis::TeacherS, 5).is_none());
    }
}
