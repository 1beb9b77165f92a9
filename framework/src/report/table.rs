//! Result tables an evaluator asks for in `summary.md` (the skill domain's
//! "M_LfD versus M_AL" tables in the shape of Lekha's Tables 1–2).
//!
//! A [`ResultTable`] names metric columns; the report fills one row with the
//! model every arm starts from (round 0) and one row per arm at the round it
//! ended at — per repetition, since an active arm that succeeds stops early.
//! Arms whose round-0 values are identical in every repetition (a shared seed
//! set) share one round-0 row. The table is stored in the manifest, so
//! `alfd report DIR` rebuilds it from `metrics.csv` alone.

use crate::metrics::{Measurement, mean_std};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// How a column's values (one per repetition) are shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ColumnFormat {
    /// Mean, and `± std` over several repetitions.
    Value,
    /// `k/n`: repetitions where the value is 1 (success) out of all.
    Successes,
    /// A count: the mean, without decimals when whole, `± std` over several repetitions.
    Count,
}

/// One column: a metric of `metrics.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableColumn {
    /// The metric key.
    pub metric: String,
    /// The column header.
    pub header: String,
    /// How values are shown.
    pub format: ColumnFormat,
}

impl TableColumn {
    /// A column of `metric` under `header`.
    pub fn new(metric: &str, header: &str, format: ColumnFormat) -> Self {
        Self { metric: metric.into(), header: header.into(), format }
    }
}

/// A table of the starting model and every arm's final model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResultTable {
    /// Section title.
    pub title: String,
    /// Name of the round-0 model (`M_LfD`).
    pub initial: String,
    /// Name of an arm's final model (`M_AL`); the arm's name is shown next to it.
    pub finals: String,
    /// The columns.
    pub columns: Vec<TableColumn>,
    /// Lines printed under the table (how values are measured).
    pub notes: Vec<String>,
}

/// `metric → value` of one (arm, repetition, round).
type Values = BTreeMap<String, f64>;

/// Per arm and repetition: values at round 0 and at the last round reached.
fn collect(rows: &[Measurement]) -> BTreeMap<(String, usize), (Values, usize, Values)> {
    let mut last: BTreeMap<(String, usize), usize> = BTreeMap::new();
    for r in rows {
        let e = last.entry((r.arm.clone(), r.repetition)).or_insert(r.round);
        *e = (*e).max(r.round);
    }
    let mut out: BTreeMap<(String, usize), (Values, usize, Values)> =
        last.iter().map(|(k, &l)| (k.clone(), (Values::new(), l, Values::new()))).collect();
    for r in rows {
        if let Some((first, l, fin)) = out.get_mut(&(r.arm.clone(), r.repetition)) {
            if r.round == 0 {
                first.insert(r.metric.clone(), r.value);
            }
            if r.round == *l {
                fin.insert(r.metric.clone(), r.value);
            }
        }
    }
    out
}

fn cell(format: ColumnFormat, values: &[f64]) -> String {
    if values.is_empty() {
        return "–".into();
    }
    let (m, sd) = mean_std(values);
    let several = values.len() > 1;
    match format {
        ColumnFormat::Successes => {
            format!("{}/{}", values.iter().filter(|&&v| (v - 1.0).abs() < 1e-9).count(), values.len())
        }
        ColumnFormat::Count => {
            let whole = |v: f64| (v - v.round()).abs() < 1e-9;
            let c = if whole(m) { format!("{}", m.round()) } else { format!("{m:.1}") };
            if several && sd > 0.0 { format!("{c} ± {sd:.1}") } else { c }
        }
        ColumnFormat::Value => {
            let s = super::format_mean_std(m, sd);
            if several { s } else { s.split(" ± ").next().unwrap_or("–").to_string() }
        }
    }
}

/// The markdown of `table` over `arms` (config order) and `rows`.
pub fn render_table(table: &ResultTable, arms: &[String], rows: &[Measurement]) -> String {
    let data = collect(rows);
    let reps_of = |arm: &str| -> Vec<&(Values, usize, Values)> {
        data.iter().filter(|((a, _), _)| a == arm).map(|(_, v)| v).collect()
    };
    let column_cells = |vals: &[&Values]| -> Vec<String> {
        table
            .columns
            .iter()
            .map(|c| {
                let v: Vec<f64> = vals.iter().filter_map(|m| m.get(&c.metric).copied()).collect();
                cell(c.format, &v)
            })
            .collect()
    };
    let mut s = String::new();
    let _ = writeln!(s, "## {}\n", table.title);
    let _ = write!(s, "| model | arm | round |");
    for c in &table.columns {
        let _ = write!(s, " {} |", c.header);
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "|{}", "---|".repeat(table.columns.len() + 3));
    // Round-0 rows: arms with identical round-0 values in every repetition share one.
    let mut groups: Vec<(Vec<&String>, Vec<&Values>)> = Vec::new();
    for arm in arms {
        let firsts: Vec<&Values> = reps_of(arm).iter().map(|v| &v.0).collect();
        if firsts.is_empty() {
            continue;
        }
        match groups.iter_mut().find(|(_, f)| *f == firsts) {
            Some(g) => g.0.push(arm),
            None => groups.push((vec![arm], firsts)),
        }
    }
    for (names, firsts) in &groups {
        let who = if names.len() == arms.len() && arms.len() > 1 {
            "all arms".to_string()
        } else {
            names.iter().map(|n| n.as_str()).collect::<Vec<_>>().join(", ")
        };
        let _ = write!(s, "| {} | {who} | 0 |", table.initial);
        for c in column_cells(firsts) {
            let _ = write!(s, " {c} |");
        }
        let _ = writeln!(s);
    }
    for arm in arms {
        let reps = reps_of(arm);
        let finals: Vec<&Values> = reps.iter().filter(|v| v.1 > 0).map(|v| &v.2).collect();
        if finals.is_empty() {
            continue;
        }
        // The mean last round (no spread: it is context, not a result).
        let (rounds, _) = mean_std(&reps.iter().map(|v| v.1 as f64).collect::<Vec<_>>());
        let _ = write!(s, "| {} | {arm} | {} |", table.finals, cell(ColumnFormat::Count, &[rounds]));
        for c in column_cells(&finals) {
            let _ = write!(s, " {c} |");
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s);
    for n in &table.notes {
        let _ = writeln!(s, "- {n}");
    }
    if !table.notes.is_empty() {
        let _ = writeln!(s);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(arm: &str, repetition: usize, round: usize, metric: &str, value: f64) -> Measurement {
        Measurement { arm: arm.into(), repetition, round, examples: 4 + round, metric: metric.into(), value }
    }

    fn table() -> ResultTable {
        ResultTable {
            title: "Task".into(),
            initial: "M_LfD".into(),
            finals: "M_AL".into(),
            columns: vec![
                TableColumn::new("success", "success", ColumnFormat::Successes),
                TableColumn::new("rmse", "RMSE (m)", ColumnFormat::Value),
                TableColumn::new("labels", "labels", ColumnFormat::Count),
            ],
            notes: vec!["a note".into()],
        }
    }

    #[test]
    fn shared_start_is_one_row_and_finals_use_each_repetitions_last_round() {
        let mut rows = Vec::new();
        for rep in 0..2 {
            for arm in ["lfd", "al"] {
                rows.push(row(arm, rep, 0, "success", 0.0));
                rows.push(row(arm, rep, 0, "rmse", 0.1));
                rows.push(row(arm, rep, 0, "labels", 0.0));
            }
        }
        // "al" stops after round 2 in repetition 0 and after round 3 in repetition 1.
        for (rep, last, labels) in [(0, 2, 5.0), (1, 3, 7.0)] {
            for round in 1..=last {
                let done = round == last;
                rows.push(row("al", rep, round, "success", if done { 1.0 } else { 0.0 }));
                rows.push(row("al", rep, round, "rmse", if done { 0.02 + 0.02 * rep as f64 } else { 0.08 }));
                rows.push(row("al", rep, round, "labels", if done { labels } else { 1.0 }));
            }
        }
        let s = render_table(&table(), &["lfd".into(), "al".into()], &rows);
        assert!(s.contains("| model | arm | round | success | RMSE (m) | labels |"), "{s}");
        assert!(s.contains("| M_LfD | all arms | 0 | 0/2 | 0.1000 ± 0.0000 | 0 |"), "{s}");
        assert!(s.contains("| M_AL | al | 2.5 | 2/2 | 0.03000 ± 0.01414 | 6 ± 1.4 |"), "{s}");
        assert!(!s.contains("| M_AL | lfd |"), "an arm without rounds has no final row:\n{s}");
        assert!(s.contains("- a note"));
    }

    #[test]
    fn different_starts_get_their_own_rows_and_single_repetitions_show_plain_values() {
        let rows = vec![
            row("a", 0, 0, "rmse", 0.1),
            row("b", 0, 0, "rmse", 0.2),
            row("b", 0, 1, "rmse", 0.05),
            row("b", 0, 1, "success", 1.0),
        ];
        let s = render_table(&table(), &["a".into(), "b".into()], &rows);
        assert!(s.contains("| M_LfD | a | 0 | – | 0.1000 | – |"), "{s}");
        assert!(s.contains("| M_LfD | b | 0 | – | 0.2000 | – |"), "{s}");
        assert!(s.contains("| M_AL | b | 1 | 1/1 | 0.05000 | – |"), "{s}");
    }
}
