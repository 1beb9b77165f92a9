//! Recorded demonstrations from CSV files: the `recorded` world and oracle.
//!
//! File format: a header `t,<name1>,<name2>,…` (any number of dimensions
//! ≥ 1), then one row per sample: time in seconds (strictly increasing) and
//! one finite value per dimension. Blank lines are skipped; fields are
//! trimmed and may be quoted (records are split by the `csv` crate). All files of one world must have the same header. So 2-D
//! handwriting (`t,x,y`) and 7-D arm data (`t,right_s0,…`) load the same way.
//!
//! Errors are [`DataError`]s naming the file, the 1-based row (the header is
//! row 1) and the column (`"<1-based index> (<name>)"`):
//! ragged row → `BadValue` at the first missing or extra field; NaN,
//! infinite or unparsable value → `BadValue` at that field; non-increasing
//! time → `BadValue` in column `1 (t)`; a magnitude above
//! [`MAX_ABS_VALUE`] (1e100) → `BadValue` at that field; header differing from the first
//! file's → `BadValue` at row 1, first differing column; a bad header (not
//! starting with `t`, fewer than 2 columns, empty or duplicate names) →
//! `BadValue` at row 1; fewer than 2 samples → `Shape`; unreadable file → `Read`.

use alfd_framework::error::{ConfigError, DataError, Error, PluginError};
use alfd_framework::oracle::{Oracle, OracleFactory};
use alfd_framework::params::{Params, check};
use alfd_framework::rng::StreamRng;
use alfd_framework::world::{Scene, World};
use alfd_skill::{Skill, SkillAnswer, SkillQuery, SkillTruth, SkillView, Trajectory};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The largest magnitude a recorded value may have: squares and sums of
/// differences of such values (DBA, DTW, RMSE) stay finite (issue 15: one
/// finite `1e308` cell made the RMSE `inf` without a word).
pub const MAX_ABS_VALUE: f64 = 1e100;

fn col(i: usize, names: &[String]) -> String {
    match names.get(i) {
        Some(n) => format!("{} ({n})", i + 1),
        None => format!("{} (extra)", i + 1),
    }
}

fn bad(file: &Path, row: usize, column: String, message: impl Into<String>) -> DataError {
    DataError::BadValue { file: file.to_path_buf(), row, column, message: message.into() }
}

/// Parses CSV text (see the module docs); `file` names it in errors. The
/// `csv` crate splits the records (quoted fields allowed); rows are the
/// 1-based lines the records start on.
pub fn parse_csv(text: &str, file: &Path) -> Result<Trajectory, DataError> {
    let mut reader =
        csv::ReaderBuilder::new().has_headers(false).flexible(true).trim(csv::Trim::All).from_reader(text.as_bytes());
    let mut records = reader.records().filter_map(|r| match r {
        // a line of blanks is one empty field: skipped, as blank lines are
        Ok(rec) if rec.len() == 1 && rec[0].is_empty() => None,
        other => Some(other),
    });
    let line_of =
        |rec: &csv::StringRecord| rec.position().map_or(0, |p| usize::try_from(p.line()).unwrap_or(usize::MAX));
    let csv_err = |e: csv::Error| {
        let row = e.position().map_or(0, |p| usize::try_from(p.line()).unwrap_or(usize::MAX));
        bad(file, row, "?".into(), e.to_string())
    };
    let Some(header) = records.next() else {
        return Err(DataError::Shape { file: file.into(), message: "empty file: no header `t,<name>,...`".into() });
    };
    let header = header.map_err(csv_err)?;
    let hrow = line_of(&header);
    let header: Vec<String> = header.iter().map(str::to_string).collect();
    if header.len() < 2 {
        return Err(bad(file, hrow, "2".into(), "the header needs `t` and at least one dimension name"));
    }
    if header[0] != "t" {
        return Err(bad(
            file,
            hrow,
            col(0, &header),
            format!("the first column must be `t` (seconds), found `{}`", header[0]),
        ));
    }
    for (i, n) in header.iter().enumerate().skip(1) {
        if n.is_empty() {
            return Err(bad(file, hrow, format!("{}", i + 1), "empty column name"));
        }
        if header[..i].contains(n) {
            return Err(bad(file, hrow, col(i, &header), format!("duplicate column name `{n}`")));
        }
    }
    let width = header.len();
    let mut t: Vec<f64> = Vec::new();
    let mut data = Vec::new();
    for rec in records {
        let rec = rec.map_err(csv_err)?;
        let row = line_of(&rec);
        if rec.len() != width {
            let at = rec.len().min(width);
            return Err(bad(
                file,
                row,
                col(at, &header),
                format!("row has {} fields, the header has {width}", rec.len()),
            ));
        }
        for (j, f) in rec.iter().enumerate() {
            let v: f64 = f.parse().map_err(|_| bad(file, row, col(j, &header), format!("`{f}` is not a number")))?;
            if !v.is_finite() {
                return Err(bad(file, row, col(j, &header), format!("`{f}` is not a finite number")));
            }
            if v.abs() > MAX_ABS_VALUE {
                return Err(bad(
                    file,
                    row,
                    col(j, &header),
                    format!("`{f}` is outside ±{MAX_ABS_VALUE:e}, the range in which squared errors stay finite"),
                ));
            }
            if j == 0 {
                if let Some(&prev) = t.last()
                    && v <= prev
                {
                    return Err(bad(
                        file,
                        row,
                        col(0, &header),
                        format!("time {v} s does not increase (previous row: {prev} s)"),
                    ));
                }
                t.push(v);
            } else {
                data.push(v);
            }
        }
    }
    if t.len() < 2 {
        return Err(DataError::Shape {
            file: file.into(),
            message: format!("{} sample(s); a demonstration needs at least 2", t.len()),
        });
    }
    Ok(Trajectory { names: header[1..].to_vec(), t, data })
}

/// Reads one CSV file.
pub fn read_csv(path: &Path) -> Result<Trajectory, DataError> {
    let read = |message: String| DataError::Read { file: path.into(), message };
    let meta = std::fs::metadata(path).map_err(|e| read(e.to_string()))?;
    if !meta.is_file() {
        return Err(read("not a regular file (a folder, FIFO or device): give a CSV file".into()));
    }
    let text = std::fs::read_to_string(path).map_err(|e| read(e.to_string()))?;
    parse_csv(&text, path)
}

/// Writes a trajectory in the same format (shortest round-trip number formatting).
pub fn write_csv(tr: &Trajectory) -> String {
    let mut s = String::from("t");
    for n in &tr.names {
        s.push(',');
        s.push_str(n);
    }
    s.push('\n');
    for i in 0..tr.len() {
        s.push_str(&format!("{}", tr.t[i]));
        for v in tr.sample(i) {
            s.push_str(&format!(",{v}"));
        }
        s.push('\n');
    }
    s
}

/// Reads several files that must share one header (error: the first
/// differing column of the offending file, row 1).
pub fn read_all(paths: &[PathBuf]) -> Result<Vec<Trajectory>, DataError> {
    let mut out: Vec<Trajectory> = Vec::with_capacity(paths.len());
    for p in paths {
        let tr = read_csv(p)?;
        if let Some(first) = out.first()
            && first.names != tr.names
        {
            let k = (0..first.names.len().max(tr.names.len()))
                .find(|&k| first.names.get(k) != tr.names.get(k))
                .unwrap_or(0);
            let mut header = vec!["t".to_string()];
            header.extend(tr.names.iter().cloned());
            return Err(bad(
                p,
                1,
                col(k + 1, &header),
                format!(
                    "header t,{} differs from {}'s t,{}",
                    tr.names.join(","),
                    paths[0].display(),
                    first.names.join(",")
                ),
            ));
        }
        out.push(tr);
    }
    Ok(out)
}

alfd_framework::params! {
    /// Parameters of the `recorded` world.
    #[derive(Debug, Clone, PartialEq)]
    pub struct RecordedParams {
        /// demonstration CSV files (header `t,<name>,...`), in instance order
        pub files: Vec<String> = Vec::new(),
        /// folder whose *.csv files (sorted by name) are added after files; empty = none
        pub dir: String = String::new(),
        /// optional reference motion CSV (M_Std) for the metrics; empty = none
        pub reference: String = String::new(),
        /// instance the learned motion is executed on
        #[max = 100_000]
        pub target_instance: usize = 0,
        /// sampling rate (Hz), >= 0; 0 = from the median time step of the first file
        pub rate_hz: f64 = 0.0,
        /// unit of the recorded values (e.g. m, rad, px) for metric descriptions, table headers and figure axes;
        /// empty = none given ("data units")
        pub units: String = String::new(),
    }
}

/// The longest `units` text accepted.
pub const MAX_UNITS_CHARS: usize = 16;

impl Params for RecordedParams {
    fn validate(&self) -> Result<(), alfd_framework::error::ParamError> {
        check::non_negative("rate_hz", self.rate_hz)?;
        // It lands in Markdown table headers and metric descriptions.
        if self.units.chars().count() > MAX_UNITS_CHARS
            || self.units.chars().any(|c| c.is_control() || matches!(c, '|' | '`' | '(' | ')'))
            || self.units.trim() != self.units
        {
            return Err(alfd_framework::error::ParamError::new(
                "units",
                format!("{:?}", self.units),
                format!(
                    "at most {MAX_UNITS_CHARS} characters, no leading or trailing space, none of them a control \
                     character, |, `, ( or )"
                ),
            ));
        }
        if self.files.is_empty() && self.dir.is_empty() {
            return Err(alfd_framework::error::ParamError::new("files", "[]", "at least one file, or a dir"));
        }
        Ok(())
    }
}

/// The `recorded` world: loads its files each repetition.
pub struct RecordedWorld {
    params: RecordedParams,
}

impl RecordedWorld {
    /// A world over `params`' files.
    pub fn new(params: RecordedParams) -> Self {
        Self { params }
    }

    /// A world over `params`' files whose `target_instance` names one of
    /// them: a config error under `key` otherwise (issue 15: a target past
    /// the files used to drop the RMSE metrics silently). A file list that
    /// cannot be read is left to [`RecordedWorld::load`], which names the file.
    pub fn checked(params: RecordedParams, key: &str) -> Result<Self, ConfigError> {
        let world = Self::new(params);
        if let Ok(paths) = world.paths()
            && world.params.target_instance >= paths.len()
        {
            return Err(ConfigError::InvalidValue {
                key: alfd_framework::error::join_key(key, "target_instance"),
                value: world.params.target_instance.to_string(),
                allowed: format!(
                    "less than the number of demonstration files, {} (instances 0..={})",
                    paths.len(),
                    paths.len() - 1
                ),
            });
        }
        Ok(world)
    }

    /// The file list: `files`, then the folder's `*.csv` sorted by name.
    pub fn paths(&self) -> Result<Vec<PathBuf>, DataError> {
        let mut out: Vec<PathBuf> = self.params.files.iter().map(PathBuf::from).collect();
        if !self.params.dir.is_empty() {
            let dir = PathBuf::from(&self.params.dir);
            let rd =
                std::fs::read_dir(&dir).map_err(|e| DataError::Read { file: dir.clone(), message: e.to_string() })?;
            let mut found: Vec<PathBuf> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("csv")))
                .collect();
            found.sort();
            if found.is_empty() {
                return Err(DataError::Shape { file: dir, message: "no *.csv files in the folder".into() });
            }
            out.extend(found);
        }
        Ok(out)
    }

    /// Loads the scene.
    pub fn load(&self) -> Result<Scene<Skill>, DataError> {
        let paths = self.paths()?;
        let demos = read_all(&paths)?;
        let first = &demos[0];
        let rate_hz = if self.params.rate_hz > 0.0 {
            self.params.rate_hz
        } else {
            let mut dts: Vec<f64> = first.t.windows(2).map(|w| w[1] - w[0]).collect();
            dts.sort_by(f64::total_cmp);
            1.0 / dts[dts.len() / 2]
        };
        let mut ideal = Vec::new();
        if !self.params.reference.is_empty() {
            let p = PathBuf::from(&self.params.reference);
            let r = read_csv(&p)?;
            if r.names != first.names {
                return Err(bad(
                    &p,
                    1,
                    "2".into(),
                    format!(
                        "reference header t,{} differs from the demonstrations' t,{}",
                        r.names.join(","),
                        first.names.join(",")
                    ),
                ));
            }
            ideal = vec![r; demos.len().max(self.params.target_instance + 1)];
        }
        let view = SkillView {
            task: "recorded".into(),
            names: first.names.clone(),
            rate_hz,
            instances: demos.len(),
            target_instance: self.params.target_instance,
            kinematics: None,
            units: (!self.params.units.is_empty()).then(|| self.params.units.clone()),
        };
        let key_states = vec![Vec::new(); ideal.len()];
        let truth = SkillTruth { ideal, key_states, surface: None, recorded: demos };
        Ok(Scene { view: Arc::new(view), truth: Arc::new(truth) })
    }
}

impl World<Skill> for RecordedWorld {
    fn name(&self) -> &'static str {
        "recorded"
    }
    fn generate(&self, _tools: &(), _rng: &mut StreamRng) -> Result<Scene<Skill>, Error> {
        Ok(self.load()?)
    }
}

/// The `recorded` oracle: demonstration `i` is the `i`-th recorded file.
pub struct RecordedOracle {
    truth: Arc<SkillTruth>,
}

impl Oracle<Skill> for RecordedOracle {
    fn name(&self) -> &'static str {
        "recorded"
    }
    fn answer(&self, query: &SkillQuery, _rng: &mut StreamRng) -> Result<SkillAnswer, PluginError> {
        match query {
            SkillQuery::Demonstration { instance } => {
                self.truth.recorded.get(*instance).map(|t| SkillAnswer::Demonstration(t.clone())).ok_or_else(|| {
                    PluginError::precondition(
                        "recorded",
                        format!("demonstration {instance} asked for; {} were recorded", self.truth.recorded.len()),
                    )
                })
            }
            _ => Err(PluginError::precondition("recorded", "recorded data answers demonstration queries only")),
        }
    }
    fn reference(&self) -> Option<&SkillTruth> {
        Some(&self.truth)
    }
}

/// Builds a [`RecordedOracle`].
pub struct RecordedOracleFactory;

impl OracleFactory<Skill> for RecordedOracleFactory {
    fn make(&self, scene: &Scene<Skill>) -> Result<Box<dyn Oracle<Skill>>, Error> {
        if scene.truth.recorded.is_empty() {
            return Err(PluginError::precondition(
                "recorded",
                "the world has no recorded demonstrations; use world kind `recorded`",
            )
            .into());
        }
        Ok(Box::new(RecordedOracle { truth: Arc::clone(&scene.truth) }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> PathBuf {
        PathBuf::from("demo.csv")
    }

    fn bad_at(text: &str) -> (usize, String) {
        match parse_csv(text, &p()) {
            Err(DataError::BadValue { file, row, column, .. }) => {
                assert_eq!(file, p());
                (row, column)
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn handwriting_2d_round_trips() {
        let tr = Trajectory {
            names: vec!["x".into(), "y".into()],
            t: vec![0.0, 0.01, 0.02, 0.035],
            data: vec![0.1, 0.2, 0.11, 0.19, 0.123_456_789_012_345_6, -0.2, 1e-9, 3.0],
        };
        let back = parse_csv(&write_csv(&tr), &p()).unwrap();
        assert_eq!(back, tr);
    }

    #[test]
    fn ragged_row_names_row_and_column() {
        assert_eq!(bad_at("t,x,y\n0,1,2\n0.1,1\n"), (3, "3 (y)".into()));
        assert_eq!(bad_at("t,x,y\n0,1,2\n0.1,1,2,3\n"), (3, "4 (extra)".into()));
    }

    #[test]
    fn nan_and_unparsable_values_name_row_and_column() {
        assert_eq!(bad_at("t,x,y\n0,1,2\n0.1,NaN,2\n"), (3, "2 (x)".into()));
        assert_eq!(bad_at("t,x,y\n\n0,1,2\n0.1,1,abc\n"), (4, "3 (y)".into()));
        assert_eq!(bad_at("t,x\n0,inf\n0.1,1\n"), (2, "2 (x)".into()));
    }

    #[test]
    fn non_increasing_time_names_row_and_t() {
        assert_eq!(bad_at("t,x\n0,1\n0.1,1\n0.1,2\n"), (4, "1 (t)".into()));
        assert_eq!(bad_at("t,x\n0,1\n-0.1,1\n"), (3, "1 (t)".into()));
    }

    #[test]
    fn quoted_fields_and_blank_lines_are_read() {
        let tr = parse_csv("\"t\",\"x\"\n\n   \n0,\"1.5\"\n0.1, 2\n", &p()).unwrap();
        assert_eq!((tr.t.clone(), tr.data.clone()), (vec![0.0, 0.1], vec![1.5, 2.0]));
        assert_eq!(tr.names, vec!["x".to_string()]);
        // rows count blank lines; a quoted comma stays in its field
        assert_eq!(bad_at("t,x\n\n\n0,1\n0.1,\"a,b\"\n"), (5, "2 (x)".into()));
    }

    #[test]
    fn fewer_than_two_samples_is_a_shape_error() {
        assert!(matches!(parse_csv("t,x\n0,1\n", &p()), Err(DataError::Shape { .. })));
        assert!(matches!(parse_csv("", &p()), Err(DataError::Shape { .. })));
    }

    #[test]
    fn bad_headers_name_row_one() {
        assert_eq!(bad_at("time,x\n0,1\n1,2\n"), (1, "1 (time)".into()));
        assert_eq!(bad_at("t\n0\n1\n"), (1, "2".into()));
        assert_eq!(bad_at("t,x,x\n0,1,1\n1,2,2\n"), (1, "3 (x)".into()));
    }

    #[test]
    fn header_mismatch_between_files_names_file_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.csv");
        let b = dir.path().join("b.csv");
        std::fs::write(&a, "t,x,y\n0,1,2\n0.1,1,2\n").unwrap();
        std::fs::write(&b, "t,x,z\n0,1,2\n0.1,1,2\n").unwrap();
        match read_all(&[a.clone(), b.clone()]) {
            Err(DataError::BadValue { file, row, column, .. }) => {
                assert_eq!(file, b);
                assert_eq!(row, 1);
                assert_eq!(column, "3 (z)");
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(read_csv(&dir.path().join("missing.csv")), Err(DataError::Read { .. })));
    }

    #[test]
    fn recorded_world_and_oracle_serve_the_files() {
        let dir = tempfile::tempdir().unwrap();
        for (i, name) in ["b.csv", "a.csv"].iter().enumerate() {
            std::fs::write(dir.path().join(name), format!("t,x,y\n0,{i},0\n0.02,{i},1\n0.04,{i},2\n")).unwrap();
        }
        let w =
            RecordedWorld::new(RecordedParams { dir: dir.path().display().to_string(), ..RecordedParams::default() });
        let scene = w.load().unwrap();
        assert_eq!(scene.view.instances, 2);
        assert_eq!(scene.view.names, vec!["x", "y"]);
        assert!((scene.view.rate_hz - 50.0).abs() < 1e-9);
        let oracle = RecordedOracleFactory.make(&scene).unwrap();
        let mut rng = alfd_framework::rng::stream(0, "t", 0);
        // Sorted by name: a.csv (written with i = 1) is instance 0.
        match oracle.answer(&SkillQuery::Demonstration { instance: 0 }, &mut rng).unwrap() {
            SkillAnswer::Demonstration(t) => assert_eq!(t.sample(0), &[1.0, 0.0]),
            other => panic!("{other:?}"),
        }
        assert!(oracle.answer(&SkillQuery::Demonstration { instance: 5 }, &mut rng).is_err());
    }

    #[test]
    fn issue_15_target_instance_past_the_files_is_a_config_error() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["a.csv", "b.csv"] {
            std::fs::write(dir.path().join(name), "t,x\n0,0\n0.1,1\n").unwrap();
        }
        let params =
            |t| RecordedParams { dir: dir.path().display().to_string(), target_instance: t, ..Default::default() };
        match RecordedWorld::checked(params(2), "world") {
            Err(ConfigError::InvalidValue { key, value, allowed }) => {
                assert_eq!((key.as_str(), value.as_str()), ("world.target_instance", "2"));
                assert!(allowed.contains("number of demonstration files, 2"), "{allowed}");
            }
            other => panic!("{:?}", other.map(|_| ())),
        }
        assert!(RecordedWorld::checked(params(1), "world").is_ok());
    }

    /// A recorded world over three 2-D files, the last the reference.
    fn recorded_scene(units: &str) -> (tempfile::TempDir, Scene<Skill>) {
        let dir = tempfile::tempdir().unwrap();
        let mut files = Vec::new();
        for i in 0..3 {
            let path = dir.path().join(format!("s{i}.csv"));
            std::fs::write(&path, format!("t,x,y\n0,0,0\n0.1,{},1\n0.2,2,{}\n", 1 + i, 2 + i)).unwrap();
            files.push(path.display().to_string());
        }
        let reference = files.pop().unwrap();
        let params = RecordedParams { files, reference, units: units.into(), ..RecordedParams::default() };
        params.validate().unwrap();
        let scene = RecordedWorld::new(params).load().unwrap();
        (dir, scene)
    }

    #[test]
    fn issue_18_recorded_metrics_are_named_without_units_and_described_with_them() {
        use super::super::metrics::{SkillMetrics, SkillMetricsParams};
        use alfd_framework::evaluator::Evaluator;
        use alfd_skill::{SkillDataset, SkillModel};
        for (units, shown) in [("px", "px"), ("", "data units")] {
            let (_dir, scene) = recorded_scene(units);
            assert_eq!(scene.view.units.as_deref(), (!units.is_empty()).then_some(units));
            let ev = SkillMetrics::new(SkillMetricsParams::default(), &scene);
            let infos = ev.metrics();
            let names: Vec<&str> = infos.iter().map(|m| m.name.as_str()).collect();
            // The primary (first) metric is one the world produces; no joint, EE or success metrics.
            assert_eq!(names, ["rmse_data", "rmse_data_dtw", "duration_s"]);
            assert!(infos[0].description.ends_with(&format!("({shown})")), "{}", infos[0].description);
            let model = SkillModel { motion: scene.truth.recorded[0].clone(), raw_average: None };
            let values = ev.evaluate(&model, &SkillDataset::default()).unwrap();
            let got: Vec<&str> = values.iter().map(|v| v.name.as_str()).collect();
            assert_eq!(got, names, "every listed metric is produced");
            // s0 vs the reference s2: x differs by 2 at t = 0.1, y by 2 at 0.2.
            assert!((values[0].value - (8.0f64 / 6.0).sqrt()).abs() < 1e-12, "{}", values[0].value);
            let table = &ev.result_tables()[0];
            let headers: Vec<&str> = table.columns.iter().map(|c| c.header.as_str()).collect();
            assert!(headers.contains(&format!("RMSE ({shown}), time-norm.").as_str()), "{headers:?}");
            let text = format!("{headers:?} {:?}", table.notes);
            assert!(!text.contains("(rad)") && !text.contains(" m.") && !text.contains("within"), "{text}");
        }
    }

    #[test]
    fn issue_18_units_key_is_checked() {
        let p = |u: &str| RecordedParams { files: vec!["a.csv".into()], units: u.into(), ..RecordedParams::default() };
        for ok in ["", "m", "px", "rad", "mm/s"] {
            assert!(p(ok).validate().is_ok(), "{ok}");
        }
        for bad in ["a|b", "m\n", " m", "seventeen-chars-x", "(m)"] {
            assert_eq!(p(bad).validate().unwrap_err().field, "units", "{bad:?}");
        }
    }

    #[test]
    fn issue_15_huge_finite_value_names_row_and_column() {
        assert_eq!(bad_at("t,x,y\n0,1,2\n0.1,1e308,2\n"), (3, "2 (x)".into()));
        assert_eq!(bad_at("t,x,y\n0,1,2\n0.1,1,-1e101\n"), (3, "3 (y)".into()));
        assert!(parse_csv("t,x\n0,1e100\n0.1,-1e100\n", &p()).is_ok(), "the bound itself is accepted");
    }
}
