//! Paired comparisons between arms, one section per compared metric: a
//! table per pair of arms (one row per training-set size both reached, and a
//! `final` row when their last models differ in size), the paired t-test,
//! its Holm-adjusted p-value, the Wilcoxon signed-rank test and the
//! Pitman–Morgan test of equal variances; then one sentence per pair.
//!
//! A section tests many sizes × pairs, so some raw p-values fall below 5 %
//! by chance alone. Holm's step-down correction (Holm 1979) over every
//! t-test of the section controls the family-wise error rate at the stated
//! level without assuming the tests independent; the sentences say which
//! differences survive it.

use super::{RunMeta, format_values};
use crate::metrics::{Measurement, MetricInfo, mean_std};
use crate::stats::{TestResult, paired_t_test, pitman_morgan, wilcoxon_signed_rank};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Holm's step-down adjusted p-values, in the order given. NaN entries (no
/// test) are left out of the family and stay NaN. With `m` tests sorted
/// ascending, the `i`-th smallest (from 1) becomes
/// `max over j ≤ i of min(1, (m − j + 1) · p_(j))`.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..p.len()).filter(|&i| !p[i].is_nan()).collect();
    order.sort_by(|&i, &j| p[i].total_cmp(&p[j]).then(i.cmp(&j)));
    let m = order.len();
    let mut out = vec![f64::NAN; p.len()];
    let mut running = 0.0_f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i]).min(1.0));
        out[i] = running;
    }
    out
}

/// Values of `metric` for `arm` at `examples` training examples, by
/// repetition (the last round wins if an arm stayed at that size).
fn by_rep(rows: &[Measurement], arm: &str, examples: usize, metric: &str) -> BTreeMap<usize, f64> {
    rows.iter()
        .filter(|r| r.arm == arm && r.examples == examples && r.metric == metric)
        .map(|r| (r.repetition, r.value))
        .collect()
}

/// Each repetition's last measurement of `metric` for `arm`: repetition →
/// (examples, value) at its highest round.
fn final_by_rep(rows: &[Measurement], arm: &str, metric: &str) -> BTreeMap<usize, (usize, f64)> {
    let mut last: BTreeMap<usize, (usize, usize, f64)> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.arm == arm && r.metric == metric) {
        let e = last.entry(r.repetition).or_insert((r.round, r.examples, r.value));
        if r.round > e.0 {
            *e = (r.round, r.examples, r.value);
        }
    }
    last.into_iter().map(|(rep, (_, ex, v))| (rep, (ex, v))).collect()
}

/// One row of a pair's table: the paired samples and their tests.
struct Row {
    /// The size, or `None` for the `final` row.
    examples: Option<usize>,
    xa: Vec<f64>,
    xb: Vec<f64>,
    t: TestResult,
    /// The t-test's Holm-adjusted p-value (set once the section is complete).
    holm: f64,
    w: TestResult,
    v: TestResult,
    a_wins: bool,
    a_less_var: bool,
}

impl Row {
    /// The tests of the repetitions both arms have; `None` when they share none.
    fn paired(
        examples: Option<usize>,
        va: &BTreeMap<usize, f64>,
        vb: &BTreeMap<usize, f64>,
        higher_is_better: bool,
    ) -> Option<Row> {
        let common: Vec<usize> = va.keys().filter(|k| vb.contains_key(k)).copied().collect();
        if common.is_empty() {
            return None;
        }
        let xa: Vec<f64> = common.iter().map(|k| va[k]).collect();
        let xb: Vec<f64> = common.iter().map(|k| vb[k]).collect();
        let (ma, sa) = mean_std(&xa);
        let (mb, sb) = mean_std(&xb);
        Some(Row {
            examples,
            t: paired_t_test(&xa, &xb),
            holm: f64::NAN,
            w: wilcoxon_signed_rank(&xa, &xb),
            v: pitman_morgan(&xa, &xb),
            a_wins: if higher_is_better { ma > mb } else { ma < mb },
            a_less_var: sa < sb,
            xa,
            xb,
        })
    }

    fn markdown(&self) -> String {
        let label = self.examples.map_or_else(|| "final".to_string(), |e| e.to_string());
        format!(
            "| {label} | {} | {} | {} | {} | {} | {} | {} |",
            format_values(&self.xa),
            format_values(&self.xb),
            self.xa.len(),
            p_text(self.t.p_value),
            p_text(self.holm),
            p_text(self.w.p_value),
            p_text(self.v.p_value)
        )
    }
}

/// The values of the keys (repetitions) two arms share, in key order: the
/// pairs of a paired test.
pub(crate) fn common_pairs(
    a: &std::collections::BTreeMap<usize, f64>,
    b: &std::collections::BTreeMap<usize, f64>,
) -> (Vec<f64>, Vec<f64>) {
    a.iter().filter_map(|(k, &x)| b.get(k).map(|&y| (x, y))).unzip()
}

/// "0.012*", "< 0.001**", "–" for no test.
pub(crate) fn p_text(p: f64) -> String {
    let stars = TestResult { statistic: f64::NAN, p_value: p, n: 0 }.stars();
    if p.is_nan() {
        "–".to_string()
    } else if p < 0.001 {
        format!("< 0.001{stars}")
    } else {
        format!("{p:.3}{stars}")
    }
}

/// One pair of arms: its size rows and its optional `final` row.
struct PairTable<'a> {
    a: &'a str,
    b: &'a str,
    rows: Vec<Row>,
    last: Option<Row>,
}

impl PairTable<'_> {
    fn all_rows_mut(&mut self) -> impl Iterator<Item = &mut Row> {
        self.rows.iter_mut().chain(self.last.as_mut())
    }
}

/// Joins numbers into "5, 10, 20".
fn list(v: &[usize]) -> String {
    if v.is_empty() { "none".into() } else { v.iter().map(usize::to_string).collect::<Vec<_>>().join(", ") }
}

/// Paired comparisons of every pair of arms on `metric`, at each
/// training-set size (examples), over repetitions present for both arms: paired
/// t-test (raw and Holm-adjusted over the section) and Wilcoxon signed-rank
/// p-values, and the Pitman–Morgan test of equal paired variances; then one
/// sentence per comparison.
pub fn comparisons(meta: &RunMeta, rows: &[Measurement], metric: &MetricInfo) -> String {
    let mut s = String::new();
    if meta.arms.len() < 2 {
        return s;
    }
    let mut sizes: Vec<usize> = rows.iter().filter(|r| r.metric == metric.name).map(|r| r.examples).collect();
    sizes.sort_unstable();
    sizes.dedup();
    let _ = writeln!(s, "\n## Paired comparisons of {}\n", metric.name);
    if sizes.is_empty() {
        // the evaluator left it out everywhere (e.g. regret without a reference)
        let _ = writeln!(s, "No measurements of {} in this run.", metric.name);
        return s;
    }
    let mut tables = pair_tables(meta, rows, metric, &sizes);
    let family: Vec<f64> = tables.iter_mut().flat_map(|t| t.all_rows_mut().map(|r| r.t.p_value)).collect();
    let tests = family.iter().filter(|p| !p.is_nan()).count();
    let adjusted = holm(&family);
    for (row, p) in tables.iter_mut().flat_map(PairTable::all_rows_mut).zip(adjusted) {
        row.holm = p;
    }
    let _ = writeln!(
        s,
        "Pairs are {} (same world, validation set and subset draw). p-values: paired t-test / the same \
         Holm-adjusted over the {tests} t-tests of this section / Wilcoxon signed-rank / Pitman–Morgan \
         (equal variances); `*` p < 0.05, `**` p < 0.01. {} is better when {}.\n",
        meta.replicate_noun().1,
        metric.name,
        if metric.higher_is_better { "higher" } else { "lower" }
    );
    let mut sentences = Vec::new();
    for t in &tables {
        let (a, b) = (t.a, t.b);
        let _ = writeln!(s, "### {a} vs {b}\n");
        let _ = writeln!(s, "| examples | {a} | {b} | pairs | t-test p | Holm p | Wilcoxon p | variance p |");
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
        for row in t.rows.iter().chain(&t.last) {
            let _ = writeln!(s, "{}", row.markdown());
        }
        let _ = writeln!(s);
        let mut sentence = pair_sentence(&metric.name, t);
        if let Some(last) = &t.last {
            sentence.push_str(&final_sentence(a, b, last));
        }
        sentence.push_str(&holm_sentence(t, tests));
        sentences.push(sentence);
    }
    let _ = writeln!(s, "### In words\n");
    for line in sentences {
        let _ = writeln!(s, "{line}");
    }
    s
}

/// Every pair of arms in config order, with its rows.
fn pair_tables<'a>(
    meta: &'a RunMeta,
    rows: &[Measurement],
    metric: &MetricInfo,
    sizes: &[usize],
) -> Vec<PairTable<'a>> {
    let mut tables = Vec::new();
    for (i, a) in meta.arms.iter().enumerate() {
        for b in &meta.arms[i + 1..] {
            let size_rows = sizes
                .iter()
                .filter_map(|&e| {
                    let (va, vb) = (by_rep(rows, a, e, &metric.name), by_rep(rows, b, e, &metric.name));
                    Row::paired(Some(e), &va, &vb, metric.higher_is_better)
                })
                .collect();
            // The arms' last models, paired by repetition, when they end at
            // different training-set sizes (a skill arm that stops once every
            // segment is right; arms with different round budgets). Not in the
            // subsets design: there the last models are whole training sets of
            // different sizes, one fit each.
            let (fa, fb) = (final_by_rep(rows, a, &metric.name), final_by_rep(rows, b, &metric.name));
            let differ =
                !meta.is_subsets() && fa.iter().any(|(rep, (ea, _))| fb.get(rep).is_some_and(|(eb, _)| eb != ea));
            let last = differ.then(|| {
                let va = fa.iter().map(|(&k, &(_, v))| (k, v)).collect();
                let vb = fb.iter().map(|(&k, &(_, v))| (k, v)).collect();
                Row::paired(None, &va, &vb, metric.higher_is_better)
            });
            tables.push(PairTable { a, b, rows: size_rows, last: last.flatten() });
        }
    }
    tables
}

/// " Final models (each repetition's last round): a is better (p = 0.012)." and the like.
fn final_sentence(a: &str, b: &str, o: &Row) -> String {
    let p = o.t.p_value;
    let verdict = if p < 0.05 {
        format!("{} is better (p = {p:.3})", if o.a_wins { a } else { b })
    } else if p.is_nan() {
        "no test (too few pairs, or no differences)".to_string()
    } else {
        format!("no significant difference (p = {p:.3})")
    };
    format!(" Final models (each repetition's last round): {verdict}.")
}

/// "a is better at 10, 20 examples (p < 0.01 at 20); no significant
/// difference at 2, 5 (paired t-test). Lower variance at the 5 % level
/// (Pitman–Morgan): a at 20." — from the raw p-values of the size rows.
fn pair_sentence(metric: &str, t: &PairTable<'_>) -> String {
    let sizes = |keep: &dyn Fn(&Row) -> bool| -> Vec<usize> {
        t.rows.iter().filter(|r| keep(r)).filter_map(|r| r.examples).collect()
    };
    let mut parts = Vec::new();
    for (name, wins) in [(t.a, true), (t.b, false)] {
        let better = sizes(&|r| r.t.p_value < 0.05 && r.a_wins == wins);
        if !better.is_empty() {
            let strong = sizes(&|r| r.t.p_value < 0.01 && r.a_wins == wins);
            let strong = if strong.is_empty() { String::new() } else { format!(" (p < 0.01 at {})", list(&strong)) };
            parts.push(format!("{name} is better at {} examples{strong}", list(&better)));
        }
    }
    let same = sizes(&|r| r.t.p_value.is_nan() || r.t.p_value >= 0.05);
    if parts.is_empty() {
        parts.push(format!("no significant difference at any size ({} examples)", list(&same)));
    } else if !same.is_empty() {
        parts.push(format!("no significant difference at {}", list(&same)));
    }
    let var: Vec<String> = [(t.a, true), (t.b, false)]
        .iter()
        .filter_map(|&(name, a_side)| {
            let less = sizes(&|r| r.v.p_value < 0.05 && r.a_less_var == a_side);
            (!less.is_empty()).then(|| format!("{name} at {}", list(&less)))
        })
        .collect();
    let var = if var.is_empty() {
        "Variances do not differ at the 5 % level (Pitman–Morgan).".to_string()
    } else {
        format!("Lower variance at the 5 % level (Pitman–Morgan): {}.", var.join("; "))
    };
    format!("- **{} vs {}** on {metric} (paired t-test at the 5 % level): {}. {var}", t.a, t.b, parts.join("; "))
}

/// " After Holm's correction over the 36 t-tests: a is better at 20." or
/// " None survives Holm's correction over the 36 t-tests."
fn holm_sentence(t: &PairTable<'_>, tests: usize) -> String {
    let mut parts = Vec::new();
    for (name, wins) in [(t.a, true), (t.b, false)] {
        let at: Vec<String> = t
            .rows
            .iter()
            .chain(&t.last)
            .filter(|r| r.holm < 0.05 && r.a_wins == wins)
            .map(|r| r.examples.map_or_else(|| "the final models".to_string(), |e| e.to_string()))
            .collect();
        if !at.is_empty() {
            parts.push(format!("{name} is better at {}", at.join(", ")));
        }
    }
    let was_significant = t.rows.iter().chain(&t.last).any(|r| r.t.p_value < 0.05);
    if parts.is_empty() {
        if was_significant {
            format!(" No difference survives Holm's correction over the {tests} t-tests of this section.")
        } else {
            String::new()
        }
    } else {
        format!(" After Holm's correction over the {tests} t-tests of this section: {}.", parts.join("; "))
    }
}

#[cfg(test)]
mod tests {
    use super::{PairTable, Row, holm, holm_sentence, pair_sentence};
    use crate::stats::TestResult;

    fn test(p: f64) -> TestResult {
        TestResult { statistic: 0.0, p_value: p, n: 4 }
    }

    /// A size row with the given raw t-test p, Holm p and variance-test p.
    fn row(examples: usize, p: f64, holm: f64, var_p: f64, a_wins: bool, a_less_var: bool) -> Row {
        let (t, w, v) = (test(p), test(p), test(var_p));
        Row { examples: Some(examples), xa: vec![], xb: vec![], t, holm, w, v, a_wins, a_less_var }
    }

    #[test]
    fn sentences_list_only_what_happened() {
        let t = PairTable {
            a: "a",
            b: "b",
            rows: vec![
                row(2, 0.5, 1.0, 0.5, true, true),
                row(5, 0.2, 1.0, 0.5, false, true),
                row(10, 0.03, 0.09, 0.01, true, false),
            ],
            last: None,
        };
        assert_eq!(
            pair_sentence("m", &t),
            "- **a vs b** on m (paired t-test at the 5 % level): a is better at 10 examples; no significant difference at 2, 5. \
             Lower variance at the 5 % level (Pitman–Morgan): b at 10."
        );
        assert_eq!(
            holm_sentence(&t, 3),
            " No difference survives Holm's correction over the 3 t-tests of this section."
        );
        let none = PairTable {
            a: "a",
            b: "b",
            rows: vec![row(2, 0.5, 1.0, 0.5, true, true), row(5, 0.2, 1.0, 0.5, true, true)],
            last: None,
        };
        let s = pair_sentence("m", &none);
        assert!(s.contains("no significant difference at any size (2, 5 examples)"), "{s}");
        assert!(s.contains("Variances do not differ at the 5 % level"), "{s}");
        assert_eq!(holm_sentence(&none, 2), "", "nothing to correct");
        let strong = PairTable { a: "a", b: "b", rows: vec![row(5, 0.001, 0.004, 0.5, false, true)], last: None };
        assert_eq!(
            holm_sentence(&strong, 4),
            " After Holm's correction over the 4 t-tests of this section: b is better at 5."
        );
    }

    /// Holm by its definition: for each test, the largest over the tests at
    /// or below its rank of min(1, (m − rank) · p), computed naively.
    fn holm_direct(p: &[f64]) -> Vec<f64> {
        let m = p.len();
        let mut sorted: Vec<(f64, usize)> = p.iter().copied().zip(0..).collect();
        sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut out = vec![0.0; m];
        for (k, &(_, i)) in sorted.iter().enumerate() {
            out[i] = (0..=k).map(|j| ((m - j) as f64 * sorted[j].0).min(1.0)).fold(0.0, f64::max);
        }
        out
    }

    #[test]
    fn holm_matches_its_definition_and_statsmodels() {
        // statsmodels.stats.multitest.multipletests([0.01, 0.04, 0.03, 0.005], method="holm")[1]
        let got = holm(&[0.01, 0.04, 0.03, 0.005]);
        let want = [0.03, 0.06, 0.06, 0.02];
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{got:?}");
        }
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        for n in 1..40 {
            let p: Vec<f64> = (0..n)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    (x % 10_000) as f64 / 10_000.0 * if n % 3 == 0 { 0.1 } else { 1.0 }
                })
                .collect();
            assert_eq!(holm(&p), holm_direct(&p), "{p:?}");
        }
    }

    #[test]
    fn holm_leaves_missing_tests_out_of_the_family() {
        let got = holm(&[0.02, f64::NAN, 0.01]);
        assert!(got[1].is_nan());
        assert_eq!([got[0], got[2]], [0.02, 0.02], "m = 2, not 3");
        assert!(holm(&[]).is_empty());
        assert_eq!(holm(&[0.6, 0.9]), vec![1.0, 1.0], "capped at 1");
    }
}
