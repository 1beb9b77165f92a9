//! Metrics and the tidy measurement table (`metrics.csv`).

use crate::error::{DataError, Error};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What a metric means.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricInfo {
    /// snake_case key with its unit where it has one (`cost_ratio_mean`, `rmse_joint_rad`).
    pub name: String,
    /// One-line meaning.
    pub description: String,
    /// True when larger values are better.
    pub higher_is_better: bool,
}

impl MetricInfo {
    /// A metric description.
    pub fn new(name: &str, description: &str, higher_is_better: bool) -> Self {
        Self { name: name.into(), description: description.into(), higher_is_better }
    }
}

/// One metric value.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricValue {
    /// The metric key.
    pub name: String,
    /// Its value.
    pub value: f64,
}

impl MetricValue {
    /// A value of metric `name`.
    pub fn new(name: impl Into<String>, value: f64) -> Self {
        Self { name: name.into(), value }
    }
}

/// One row of `metrics.csv`: one measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Arm name.
    pub arm: String,
    /// Repetition, from 0.
    pub repetition: usize,
    /// Round, 0 = the seed set.
    pub round: usize,
    /// Training examples at this point.
    pub examples: usize,
    /// Metric key.
    pub metric: String,
    /// Value.
    pub value: f64,
}

/// Writes measurements as CSV (columns `arm,repetition,round,examples,metric,value`).
///
/// Values are printed with Rust's shortest round-trip formatting, so equal
/// numbers always give equal bytes.
pub fn write_csv(rows: &[Measurement]) -> Result<Vec<u8>, Error> {
    let fail = |e: csv::Error| Error::Render { name: "metrics.csv".into(), message: e.to_string() };
    // no rows (an interim report with nothing finished yet): the header alone
    let mut w = csv::WriterBuilder::new().has_headers(!rows.is_empty()).from_writer(Vec::new());
    if rows.is_empty() {
        w.write_record(["arm", "repetition", "round", "examples", "metric", "value"]).map_err(fail)?;
    }
    for r in rows {
        w.serialize(r).map_err(fail)?;
    }
    w.into_inner().map_err(|e| Error::Render { name: "metrics.csv".into(), message: e.to_string() })
}

/// The columns of `metrics.csv`, in order.
pub const CSV_COLUMNS: [&str; 6] = ["arm", "repetition", "round", "examples", "metric", "value"];

/// Reads a `metrics.csv` written by [`write_csv`]; errors name the row.
pub fn read_csv(path: &Path) -> Result<Vec<Measurement>, DataError> {
    let read = |message: String| DataError::Read { file: path.into(), message };
    let meta = std::fs::metadata(path).map_err(|e| read(e.to_string()))?;
    if !meta.is_file() {
        return Err(read("not a regular file".into()));
    }
    let bytes = std::fs::read(path).map_err(|e| read(e.to_string()))?;
    Ok(parse_csv(&bytes, path)?.into_iter().map(|(_, m)| m).collect())
}

/// Parses `metrics.csv` text (`file` names it in messages): each
/// measurement with the 1-based line it starts on.
pub fn parse_csv(bytes: &[u8], file: &Path) -> Result<Vec<(usize, Measurement)>, DataError> {
    let mut r = csv::Reader::from_reader(bytes);
    let headers = r.headers().map_err(|e| DataError::Read { file: file.into(), message: e.to_string() })?.clone();
    let mut out = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let bad = |e: csv::Error| DataError::BadValue {
            file: file.into(),
            row: i + 2, // 1-based, after the header
            column: e.position().map_or_else(|| "?".into(), |p| format!("record {}", p.record())),
            message: e.to_string(),
        };
        let rec = rec.map_err(bad)?;
        let line = rec.position().map_or(i + 2, |p| usize::try_from(p.line()).unwrap_or(usize::MAX));
        let m: Measurement = rec.deserialize(Some(&headers)).map_err(bad)?;
        out.push((line, m));
    }
    Ok(out)
}

/// Mean and sample standard deviation (n − 1; 0 for a single value).
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64;
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trip() {
        let rows = vec![
            Measurement { arm: "a".into(), repetition: 0, round: 1, examples: 5, metric: "m".into(), value: 0.1 + 0.2 },
            Measurement { arm: "b,c".into(), repetition: 1, round: 0, examples: 0, metric: "m".into(), value: 1e-300 },
        ];
        let bytes = write_csv(&rows).unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(text.starts_with("arm,repetition,round,examples,metric,value\n"));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.csv");
        std::fs::write(&p, bytes).unwrap();
        assert_eq!(read_csv(&p).unwrap(), rows);
        // no rows: the same header alone, read back as no rows
        let empty = write_csv(&[]).unwrap();
        assert_eq!(String::from_utf8(empty.clone()).unwrap(), text.lines().next().unwrap().to_string() + "\n");
        std::fs::write(&p, empty).unwrap();
        assert_eq!(read_csv(&p).unwrap(), vec![]);
    }

    #[test]
    fn bad_row_names_the_row() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.csv");
        std::fs::write(&p, "arm,repetition,round,examples,metric,value\na,0,0,1,m,1.0\na,x,0,1,m,1.0\n").unwrap();
        match read_csv(&p) {
            Err(DataError::BadValue { row, .. }) => assert_eq!(row, 3),
            other => panic!("expected a row error, got {other:?}"),
        }
    }

    #[test]
    fn mean_std_sample() {
        let (m, s) = mean_std(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(m, 5.0);
        assert!((s - 2.138_089_935_299_395).abs() < 1e-12);
    }
}
