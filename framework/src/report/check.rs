//! `alfd report` checks `metrics.csv` against the run's manifest before it
//! rebuilds anything: a row that does not belong to the run (an unknown arm,
//! metric or round, a repetition past the run's, a second row for the same
//! measurement) or a file without measurements is refused with the file and
//! line, and `summary.md` is left as it was.

use super::RunMeta;
use crate::error::DataError;
use crate::metrics::{CSV_COLUMNS, Measurement};
use std::collections::BTreeMap;
use std::path::Path;

/// What a run's manifest allows in its `metrics.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Expected {
    /// Arm names, with the last round of each (`None`: not recorded).
    pub arms: Vec<(String, Option<usize>)>,
    /// Repetitions (in the `subsets` design: subset draws of all repetitions).
    pub repetitions: usize,
    /// In the `subsets` design the number of sizes (rounds are size indices).
    pub sizes: Option<usize>,
    /// Metric names: the evaluator's and the counters recorded beside them;
    /// `None` in manifests written before the counters were recorded (then
    /// only the rows' other checks apply).
    pub metrics: Option<Vec<String>>,
    /// An interim report (it may have no measurements yet).
    pub interim: bool,
}

impl Expected {
    /// From the manifest (`manifest`: the whole `manifest.json`; `meta`: its
    /// `report` entry).
    pub fn of(manifest: &serde_json::Value, meta: &RunMeta) -> Self {
        // in the stream design an arm's rounds are its missions
        let design = |key: &str| manifest.pointer(&format!("/config/design/{key}"));
        let missions = (design("kind").and_then(serde_json::Value::as_str) == Some("stream"))
            .then(|| design("missions").and_then(serde_json::Value::as_u64).and_then(|m| usize::try_from(m).ok()))
            .flatten();
        let arm_rounds = |name: &str| {
            if missions.is_some() {
                return missions;
            }
            manifest.pointer("/config/arms").and_then(serde_json::Value::as_array).and_then(|arms| {
                arms.iter()
                    .find(|a| a.get("name").and_then(serde_json::Value::as_str) == Some(name))
                    .and_then(|a| a.get("rounds"))
                    .and_then(serde_json::Value::as_u64)
                    .and_then(|r| usize::try_from(r).ok())
            })
        };
        let sizes = if meta.is_subsets() {
            manifest.pointer("/config/design/sizes").and_then(serde_json::Value::as_array).map(Vec::len)
        } else {
            None
        };
        let metrics = meta
            .counters
            .as_ref()
            .map(|counters| meta.metrics.iter().map(|m| m.name.clone()).chain(counters.iter().cloned()).collect());
        Self {
            arms: meta.arms.iter().map(|a| (a.clone(), arm_rounds(a))).collect(),
            repetitions: meta.repetitions,
            sizes,
            metrics,
            interim: meta.name.ends_with(" (interim)"),
        }
    }
}

/// Checks the bytes of `metrics.csv` (`file` names it) against `expected`
/// and returns its measurements. The header must be the one alfd writes.
pub fn check_csv(bytes: &[u8], file: &Path, expected: &Expected) -> Result<Vec<Measurement>, DataError> {
    let shape = |message: String| DataError::Shape { file: file.into(), message };
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(shape(
            "empty: no header and no measurements (the run wrote them; restore the file from the run, or rerun it)"
                .into(),
        ));
    }
    let header = bytes.split(|&b| b == b'\n').next().unwrap_or_default();
    let header = String::from_utf8_lossy(header);
    if header.trim_end_matches('\r') != CSV_COLUMNS.join(",") {
        return Err(DataError::BadValue {
            file: file.into(),
            row: 1,
            column: "header".into(),
            message: format!("expected the header `{}`, found `{}`", CSV_COLUMNS.join(","), header.trim_end()),
        });
    }
    let rows = crate::metrics::parse_csv(bytes, file)?;
    if rows.is_empty() && !expected.interim {
        return Err(shape("no measurements, only the header (a finished run always has some)".into()));
    }
    let mut seen: BTreeMap<(&str, usize, usize, &str), usize> = BTreeMap::new();
    for (line, m) in &rows {
        let bad = |column: &str, message: String| DataError::BadValue {
            file: file.into(),
            row: *line,
            column: column.into(),
            message,
        };
        let Some((_, rounds)) = expected.arms.iter().find(|(a, _)| a == &m.arm) else {
            let arms: Vec<&str> = expected.arms.iter().map(|(a, _)| a.as_str()).collect();
            return Err(bad(
                "arm",
                format!("arm \"{}\" is not an arm of this run (manifest.json: {})", m.arm, arms.join(", ")),
            ));
        };
        if m.repetition >= expected.repetitions {
            return Err(bad(
                "repetition",
                format!(
                    "repetition {} is out of range: the run has {} (0 to {})",
                    m.repetition,
                    expected.repetitions,
                    expected.repetitions.saturating_sub(1)
                ),
            ));
        }
        match (expected.sizes, rounds) {
            (Some(sizes), _) if m.round >= sizes => {
                return Err(bad(
                    "round",
                    format!("round {} is not a size of this subsets run (it has {sizes}: 0 to {})", m.round, sizes - 1),
                ));
            }
            (None, Some(last)) if m.round > *last => {
                return Err(bad(
                    "round",
                    format!("round {} is not a round of arm \"{}\" (it has rounds 0 to {last})", m.round, m.arm),
                ));
            }
            _ => {}
        }
        if let Some(metrics) = &expected.metrics
            && !metrics.contains(&m.metric)
        {
            return Err(bad(
                "metric",
                format!("metric \"{}\" is not one this run measures (manifest.json: {})", m.metric, metrics.join(", ")),
            ));
        }
        if let Some(first) = seen.insert((&m.arm, m.repetition, m.round, &m.metric), *line) {
            return Err(bad(
                "metric",
                format!(
                    "a second row for arm \"{}\", repetition {}, round {}, metric \"{}\" (the first is on row {first})",
                    m.arm, m.repetition, m.round, m.metric
                ),
            ));
        }
    }
    Ok(rows.into_iter().map(|(_, m)| m).collect())
}

/// The counters among `rows`' metrics: those that are not the evaluator's
/// (`queries`, the answers' effort), in the order they first appear.
pub fn counter_names(meta: &RunMeta, rows: &[Measurement]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in rows {
        if !meta.metrics.iter().any(|m| m.name == r.metric) && !out.contains(&r.metric) {
            out.push(r.metric.clone());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "arm,repetition,round,examples,metric,value\n";

    fn expected() -> Expected {
        Expected {
            arms: vec![("a".into(), Some(2)), ("b".into(), Some(1))],
            repetitions: 2,
            sizes: None,
            metrics: Some(vec!["cost".into(), "queries".into()]),
            interim: false,
        }
    }

    fn check(body: &str) -> Result<Vec<Measurement>, String> {
        check_csv(format!("{HEADER}{body}").as_bytes(), Path::new("run/metrics.csv"), &expected())
            .map_err(|e| e.to_string())
    }

    const VALID: &str = "a,0,0,0,cost,1.5\na,0,2,4,cost,1.0\na,1,2,4,queries,4\nb,1,1,2,cost,2.0\n";

    #[test]
    fn a_valid_file_is_read_as_written() {
        let rows = check(VALID).unwrap();
        assert_eq!(rows.len(), 4);
        assert_eq!((rows[3].arm.as_str(), rows[3].repetition, rows[3].round, rows[3].value), ("b", 1, 1, 2.0));
    }

    #[test]
    fn issue_15_report_refuses_duplicated_rows() {
        let e = check(&format!("{VALID}a,0,2,4,cost,1.0\n")).unwrap_err();
        assert!(e.starts_with("run/metrics.csv: row 6, column metric: a second row for arm \"a\""), "{e}");
        assert!(e.contains("the first is on row 3"), "{e}");
    }

    #[test]
    fn issue_15_report_refuses_out_of_range_repetitions() {
        let e = check(&format!("{VALID}a,999999999999,0,0,cost,1.0\n")).unwrap_err();
        assert!(e.starts_with("run/metrics.csv: row 6, column repetition: repetition 999999999999"), "{e}");
        assert!(e.contains("the run has 2 (0 to 1)"), "{e}");
    }

    #[test]
    fn issue_15_report_refuses_unknown_rounds_metrics_and_arms() {
        let e = check("b,0,2,4,cost,1.0\n").unwrap_err();
        assert!(e.starts_with("run/metrics.csv: row 2, column round: round 2 is not a round of arm \"b\""), "{e}");
        let e = check(&format!("{VALID}a,0,1,2,sneaky,1.0\n")).unwrap_err();
        assert!(e.starts_with("run/metrics.csv: row 6, column metric: metric \"sneaky\""), "{e}");
        assert!(e.contains("cost, queries"), "{e}");
        let e = check(&format!("{VALID}c,0,1,2,cost,1.0\n")).unwrap_err();
        assert!(e.starts_with("run/metrics.csv: row 6, column arm: arm \"c\" is not an arm of this run"), "{e}");
        // subsets: rounds are size indices
        let subsets = Expected { sizes: Some(2), ..expected() };
        let e = check_csv(format!("{HEADER}a,0,2,4,cost,1\n").as_bytes(), Path::new("m.csv"), &subsets).unwrap_err();
        assert!(e.to_string().contains("round 2 is not a size of this subsets run (it has 2: 0 to 1)"), "{e}");
    }

    #[test]
    fn issue_15_report_refuses_an_empty_metrics_csv() {
        let e = check_csv(b"", Path::new("run/metrics.csv"), &expected()).unwrap_err().to_string();
        assert!(e.starts_with("run/metrics.csv: empty"), "{e}");
        let e = check("").unwrap_err();
        assert!(e.starts_with("run/metrics.csv: no measurements"), "{e}");
        // an interim report may have none yet
        let interim = Expected { interim: true, ..expected() };
        assert_eq!(check_csv(HEADER.as_bytes(), Path::new("m.csv"), &interim).unwrap(), vec![]);
        let e = check_csv(b"arm,round\n", Path::new("m.csv"), &expected()).unwrap_err().to_string();
        assert!(e.starts_with("m.csv: row 1, column header: expected the header"), "{e}");
    }

    #[test]
    fn old_manifests_without_counters_check_everything_else() {
        let old = Expected { metrics: None, ..expected() };
        let rows = check_csv(format!("{HEADER}a,0,0,0,demo_cells,3\n").as_bytes(), Path::new("m.csv"), &old).unwrap();
        assert_eq!(rows.len(), 1);
    }
}
