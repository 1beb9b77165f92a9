//! The "Strategy choices" section of `summary.md`: how often a meta-strategy
//! (`bandit`) let each of its sub-strategies choose the queries. It reads
//! the `chose_<i>_<kind>` rows the strategy notes per round (1 for the
//! sub-strategy that chose that round's queries, 0 for the others), so a
//! rebuilt report needs nothing but `metrics.csv`.

use crate::metrics::Measurement;
use std::collections::BTreeMap;
use std::fmt::Write;

/// The prefix of a choice row's metric name.
pub const PREFIX: &str = "chose_";

/// True for a choice row's metric (kept out of the final-round table: a
/// share per round, not a measurement of the model).
pub fn is_choice(metric: &str) -> bool {
    metric.starts_with(PREFIX)
}

/// The section, or "" when no arm noted choices. Per arm and sub-strategy:
/// the rounds it chose, over all repetitions, and their share.
pub fn section(arms: &[String], rows: &[Measurement]) -> String {
    let mut counts: BTreeMap<&str, BTreeMap<&str, (f64, f64)>> = BTreeMap::new();
    for r in rows.iter().filter(|r| is_choice(&r.metric)) {
        let e = counts.entry(r.arm.as_str()).or_default().entry(&r.metric[PREFIX.len()..]).or_insert((0.0, 0.0));
        e.0 += r.value;
        e.1 += 1.0;
    }
    if counts.is_empty() {
        return String::new();
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n## Strategy choices\n\nRounds in which each sub-strategy chose the queries, over all repetitions \
         (`chose_<index>_<kind>` rows of metrics.csv).\n"
    );
    let _ = writeln!(s, "| arm | sub-strategy | rounds chosen | share |\n|---|---|---|---|");
    for arm in arms {
        let Some(by) = counts.get(arm.as_str()) else { continue };
        // sub-strategies in their configured order (the index before the kind)
        let mut subs: Vec<(&&str, &(f64, f64))> = by.iter().collect();
        let index = |n: &str| n.split('_').next().and_then(|i| i.parse::<usize>().ok()).unwrap_or(usize::MAX);
        subs.sort_by_key(|(n, _)| (index(n), n.to_string()));
        for (sub, &(chosen, rounds)) in subs {
            let share = if rounds > 0.0 { chosen / rounds } else { f64::NAN };
            let _ = writeln!(s, "| {arm} | {sub} | {chosen} of {rounds} | {:.0} % |", 100.0 * share);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(arm: &str, rep: usize, round: usize, metric: &str, value: f64) -> Measurement {
        Measurement { arm: arm.into(), repetition: rep, round, examples: 0, metric: metric.into(), value }
    }

    #[test]
    fn counts_each_sub_strategy_in_config_order() {
        let mut rows = vec![row("b", 0, 0, "cost", 1.0), row("plain", 0, 1, "cost", 1.0)];
        for (rep, round, first) in [(0, 1, 1.0), (0, 2, 0.0), (1, 1, 1.0), (1, 2, 1.0)] {
            rows.push(row("b", rep, round, "chose_10_qbb", 1.0 - first));
            rows.push(row("b", rep, round, "chose_2_random", first));
        }
        let s = section(&["plain".into(), "b".into()], &rows);
        let random = s.find("| b | 2_random | 3 of 4 | 75 % |").expect(&s);
        let qbb = s.find("| b | 10_qbb | 1 of 4 | 25 % |").expect(&s);
        assert!(random < qbb, "index 2 before index 10:\n{s}");
        assert!(!s.contains("plain"));
        assert_eq!(section(&["plain".into()], &rows[1..2]), "");
    }
}
