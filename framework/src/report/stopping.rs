//! The "Stopping" section of `summary.md` and the stop markers of the
//! learning curve: where each arm's stopping rules ended it. It reads the
//! `stop_<index>_<kind>` rows (value one) that the loop writes at an arm's
//! stop round, and that round's `queries` row, so a rebuilt report needs
//! nothing but `metrics.csv` and the manifest (which arms have rules, and
//! which). The rules' reasons, with their numbers, are in `stops.csv`.

use crate::figure::{PALETTE, Series};
use crate::metrics::{Measurement, mean_std};
use std::collections::BTreeMap;
use std::fmt::Write;

/// The prefix of a stop row's metric name.
pub const PREFIX: &str = "stop_";

/// True for a stop row's metric (kept out of the final-round table).
pub fn is_stop(metric: &str) -> bool {
    metric.starts_with(PREFIX)
        && metric[PREFIX.len()..].split_once('_').is_some_and(|(i, k)| i.parse::<usize>().is_ok() && !k.is_empty())
}

/// One arm's stops: repetition → (round, examples, queries, rule kind).
fn stops_of<'a>(rows: &'a [Measurement], arm: &str) -> BTreeMap<usize, (usize, usize, f64, &'a str)> {
    let mut out = BTreeMap::new();
    for r in rows.iter().filter(|r| r.arm == arm && is_stop(&r.metric)) {
        let kind = r.metric[PREFIX.len()..].split_once('_').map_or("", |(_, k)| k);
        let queries = rows
            .iter()
            .find(|q| q.arm == arm && q.repetition == r.repetition && q.round == r.round && q.metric == "queries")
            .map_or(f64::NAN, |q| q.value);
        out.insert(r.repetition, (r.round, r.examples, queries, kind));
    }
    out
}

/// The last round each repetition of `arm` reached.
fn last_rounds(rows: &[Measurement], arm: &str) -> BTreeMap<usize, usize> {
    let mut last = BTreeMap::new();
    for r in rows.iter().filter(|r| r.arm == arm) {
        let e = last.entry(r.repetition).or_insert(r.round);
        *e = (*e).max(r.round);
    }
    last
}

/// The section, or "" when no arm has stopping rules (`rules`: arm → its
/// rules' kinds, in config order).
pub fn section(arms: &[String], rules: &BTreeMap<String, Vec<String>>, rows: &[Measurement]) -> String {
    if rules.is_empty() {
        return String::new();
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n## Stopping\n\nWhere each arm's stopping rules ended it: the round whose model is its last and the queries \
         asked up to it, per repetition (`–`: no rule fired; the arm ran to its last round); means over the \
         repetitions that stopped. The rules' reasons, with their numbers, are in `stops.csv`.\n"
    );
    let _ = writeln!(
        s,
        "| arm | rules | stopped | stop round per repetition | mean stop round | mean queries at stop | fired |\n\
         |---|---|---|---|---|---|---|"
    );
    for arm in arms {
        let Some(kinds) = rules.get(arm) else { continue };
        let stops = stops_of(rows, arm);
        let reps = last_rounds(rows, arm);
        let per: Vec<String> =
            reps.keys().map(|rep| stops.get(rep).map_or("–".to_string(), |st| st.0.to_string())).collect();
        let rounds: Vec<f64> = stops.values().map(|st| st.0 as f64).collect();
        let queries: Vec<f64> = stops.values().map(|st| st.2).collect();
        let mut fired: BTreeMap<&str, usize> = BTreeMap::new();
        for st in stops.values() {
            *fired.entry(st.3).or_default() += 1;
        }
        let fired = fired.iter().map(|(k, n)| format!("{k} × {n}")).collect::<Vec<_>>().join(", ");
        let _ = writeln!(
            s,
            "| {arm} | {} | {} of {} | {} | {} | {} | {} |",
            kinds.join(", "),
            stops.len(),
            reps.len(),
            per.join(" "),
            super::format_values(&rounds),
            super::format_values(&queries),
            if fired.is_empty() { "–".into() } else { fired },
        );
    }
    s
}

/// Markers at each arm's mean stop point (mean examples and mean `metric`
/// at the stop round, over the repetitions that stopped), in the colour of
/// the arm's curve: `curve_arms` are the arms with a curve, in series order.
pub fn markers(curve_arms: &[String], rows: &[Measurement], metric: &str) -> Vec<Series> {
    let mut out = Vec::new();
    for (k, arm) in curve_arms.iter().enumerate() {
        let stops = stops_of(rows, arm);
        if stops.is_empty() {
            continue;
        }
        let at = |rep: usize, round: usize| {
            rows.iter()
                .find(|r| r.arm == *arm && r.repetition == rep && r.round == round && r.metric == metric)
                .map(|r| r.value)
        };
        let x: Vec<f64> = stops.values().map(|st| st.1 as f64).collect();
        let y: Vec<f64> = stops.iter().filter_map(|(&rep, st)| at(rep, st.0)).collect();
        if y.len() != x.len() {
            continue;
        }
        let ((xm, _), (ym, _)) = (mean_std(&x), mean_std(&y));
        let series = Series::markers(format!("{arm}: mean stop ({} of them)", stops.len()), vec![xm], vec![ym]);
        out.push(series.with_color(PALETTE[k % PALETTE.len()]));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(arm: &str, rep: usize, round: usize, metric: &str, value: f64) -> Measurement {
        Measurement { arm: arm.into(), repetition: rep, round, examples: 2 + 3 * round, metric: metric.into(), value }
    }

    fn rows() -> Vec<Measurement> {
        let mut rows = Vec::new();
        for rep in 0..3 {
            for round in 0..=4 {
                // arm "s" stops at round 2 in repetition 0, at 3 in repetition 2, never in 1
                let stop = [Some(2), None, Some(3)][rep];
                if stop.is_some_and(|s| round > s) {
                    continue;
                }
                rows.push(row("s", rep, round, "cost", 10.0 - round as f64));
                rows.push(row("s", rep, round, "queries", (3 * round) as f64));
                if stop == Some(round) {
                    let kind = if rep == 0 { "plateau" } else { "max-score" };
                    rows.push(row("s", rep, round, &format!("stop_{}_{kind}", usize::from(rep != 0)), 1.0));
                }
                rows.push(row("full", rep, round, "cost", 10.0 - round as f64));
            }
        }
        rows
    }

    #[test]
    fn stop_rows_are_recognised() {
        assert!(is_stop("stop_0_plateau") && is_stop("stop_12_max-score"));
        assert!(!is_stop("stop_rate") && !is_stop("stops") && !is_stop("stop_1_") && !is_stop("cost"));
    }

    #[test]
    fn table_lists_each_repetitions_stop_and_the_means() {
        let mut rules = BTreeMap::new();
        rules.insert("s".to_string(), vec!["plateau".to_string(), "max-score".to_string()]);
        let s = section(&["full".into(), "s".into()], &rules, &rows());
        let line =
            "| s | plateau, max-score | 2 of 3 | 2 – 3 | 2.500 ± 0.707 | 7.500 ± 2.121 | max-score × 1, plateau × 1 |";
        assert!(s.contains(line), "{s}");
        assert!(!s.contains("| full |"), "an arm without rules has no row: {s}");
        assert_eq!(section(&["full".into()], &BTreeMap::new(), &rows()), "");
    }

    #[test]
    fn marker_sits_at_the_mean_stop_point_in_the_arms_colour() {
        let m = markers(&["full".into(), "s".into()], &rows(), "cost");
        assert_eq!(m.len(), 1);
        // stops at rounds 2 and 3: examples 8 and 11, cost 8 and 7
        assert_eq!((m[0].x.clone(), m[0].y.clone()), (vec![9.5], vec![7.5]));
        assert_eq!(m[0].color, Some(PALETTE[1]));
    }
}
