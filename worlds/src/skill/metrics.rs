//! `skill-metrics`: how well the model motion does the task on the target
//! instance, against its ideal motion M_Std.
//!
//! * `success` (1 = yes, higher is better): executed on the target instance,
//!   the model motion reaches every key state **in order** within
//!   `tolerance_m` (holds included; see [`super::check`]); for a writing task
//!   the key states use `stroke_tolerance_m`, and in addition no ink strays
//!   farther than `stroke_tolerance_m` from the ideal ink and no ideal ink is
//!   farther than that from the written ink.
//! * `key_states_reached` (fraction, higher is better): key states reached
//!   before the first one that is not.
//! * `rmse_joint_rad`, `rmse_ee_m` (lower is better): root-mean-square
//!   difference to M_Std after **time normalisation**: both motions are
//!   resampled (linear interpolation) to the same number of samples
//!   `max(len)`, spread uniformly over each motion's own duration. Joint
//!   RMSE is over all samples and joints, `sqrt(Σᵢⱼ (aᵢⱼ − bᵢⱼ)² / (N·7))`
//!   (rad); end-effector RMSE is the RMS of the Euclidean distance between
//!   the FK positions, `sqrt(Σᵢ ‖pᵢ − p̂ᵢ‖² / N)` (m).
//! * `rmse_joint_dtw_rad`, `rmse_ee_dtw_m` (lower is better): the same
//!   errors after **DTW alignment** (`alfd_learners::dtw`, squared Euclidean
//!   local cost, no band): the optimal warping path between the model motion
//!   and M_Std pairs their samples; joint RMSE is
//!   `sqrt(Σ_(i,j)∈path ‖aᵢ − bⱼ‖² / (|path|·7))` (rad), aligned in joint
//!   space; end-effector RMSE is `sqrt(Σ_(i,j)∈path ‖pᵢ − p̂ⱼ‖² / |path|)`
//!   (m), aligned separately on the FK positions. DTW does not charge for
//!   timing differences, only for shape.
//! * Worlds without kinematics (recorded data) have no joints and no end
//!   effector: their errors are `rmse_data` (time-normalised, the primary
//!   metric) and `rmse_data_dtw` (DTW-aligned), over all dimensions as the
//!   joint RMSE above, in the data's own units — the world's `units`
//!   ([`SkillView::units`](alfd_skill::SkillView::units)), named in the
//!   metric descriptions and table headers, "data units" when not given.
//! * `duration_s`: the model motion's duration (no preferred direction, reported as lower is better).
//!
//! Only the metrics a world can produce are listed (without M_Std no RMSE,
//! without key states no `success`), so the first one listed, the
//! learning curves' primary metric, always exists.
//!
//! Figures: the demonstrations per joint (one panel per joint) with M_Std
//! and the model motion (`joints`); the raw DBA average against the model
//! motion, i.e. the smoothed average with any corrections (`average`); the
//! end-effector paths as x–y and x–z panels with equal aspect (`ee_path`);
//! for writing, the ink on the page seen along the page normal (`page`).

use super::check::{directed_hausdorff, ink_strokes, reach_in_order};
use super::judge::{Judge, JudgeParams};
use alfd_framework::error::{Error, ParamError, PluginError};
use alfd_framework::evaluator::{Evaluator, EvaluatorFactory, Execution};
use alfd_framework::figure::{ChartFigure, Figure, PALETTE, Panel, Series, SeriesStyle, project};
use alfd_framework::metrics::{MetricInfo, MetricValue};
use alfd_framework::oracle::Oracle;
use alfd_framework::params::{Params, check};
use alfd_framework::report::table::{ColumnFormat, ResultTable, TableColumn};
use alfd_framework::rng::StreamRng;
use alfd_framework::world::Scene;
use alfd_skill::{
    KeyState, Kinematics, Skill, SkillDataset, SkillModel, SkillQuery, SkillTruth, Trajectory, WritingSurface,
};
use std::sync::Arc;

alfd_framework::params! {
    /// Parameters of [`SkillMetrics`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct SkillMetricsParams {
        /// success: every key state reached in order within this distance (m), > 0
        pub tolerance_m: f64 = 0.015,
        /// success of writing: key states and ink within this distance (m), > 0
        pub stroke_tolerance_m: f64 = 0.01,
        /// stream design: an unasked segment's ends map to ideal time by phase, then to the nearest ideal
        /// end-effector state within +- this (s), as the simulated teacher's align_window_s; 0 = phase only
        pub align_window_s: f64 = 1.5,
    }
}

impl Params for SkillMetricsParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::positive("tolerance_m", self.tolerance_m)?;
        check::positive("stroke_tolerance_m", self.stroke_tolerance_m)?;
        check::non_negative("align_window_s", self.align_window_s)
    }
}

/// The outcome of a success check.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskOutcome {
    /// All key states reached in order (and, writing, the ink within tolerance).
    pub success: bool,
    /// Key states reached before the first miss.
    pub reached: usize,
    /// Key states in all.
    pub total: usize,
    /// Writing: largest distance of written ink from the ideal ink (m).
    pub stray_ink_m: Option<f64>,
    /// Writing: largest distance of ideal ink from the written ink (m).
    pub missing_ink_m: Option<f64>,
}

/// End-effector positions of a joint trajectory.
pub fn ee_path(kin: &dyn Kinematics, tr: &Trajectory) -> Vec<[f64; 3]> {
    (0..tr.len()).map(|i| kin.forward(tr.sample(i))).collect()
}

/// Task success of `motion` against key states (and a writing surface with its ideal ink path).
pub fn task_outcome(
    kin: &dyn Kinematics,
    motion: &Trajectory,
    keys: &[KeyState],
    tol: f64,
    writing: Option<(&WritingSurface, &[[f64; 3]], f64)>,
) -> TaskOutcome {
    let ee = ee_path(kin, motion);
    let tol = writing.map_or(tol, |w| w.2);
    let m = reach_in_order(&ee, &motion.t, keys, tol);
    let reached = m.iter().take_while(|x| x.is_some()).count();
    let mut success = reached == keys.len();
    let (mut stray, mut missing) = (None, None);
    if let Some((surface, ideal_ee, stol)) = writing {
        let ink = ink_strokes(&ee, surface).concat();
        let ideal_ink = ink_strokes(ideal_ee, surface).concat();
        let s = if ink.is_empty() { 0.0 } else { directed_hausdorff(&ink, &ideal_ink) };
        let mi = if ink.is_empty() { f64::INFINITY } else { directed_hausdorff(&ideal_ink, &ink) };
        success &= s <= stol && mi <= stol;
        stray = Some(s);
        missing = Some(mi);
    }
    TaskOutcome { success, reached, total: keys.len(), stray_ink_m: stray, missing_ink_m: missing }
}

/// Time-normalised RMSE of two trajectories of the same dimension:
/// `sqrt(mean over samples and dims of the squared difference)` after
/// resampling both to `max(len)` samples over their own durations.
pub fn rmse_time_normalised(a: &Trajectory, b: &Trajectory) -> Option<f64> {
    if a.dims() != b.dims() || a.is_empty() || b.is_empty() || a.dims() == 0 {
        return None;
    }
    let n = a.len().max(b.len());
    let (ra, rb) = (a.resample(n), b.resample(n));
    let sum: f64 = ra.data.iter().zip(&rb.data).map(|(x, y)| (x - y) * (x - y)).sum();
    Some((sum / (n * a.dims()) as f64).sqrt())
}

/// Time-normalised end-effector RMSE (m): RMS Euclidean distance of the
/// FK positions after resampling both joint motions to `max(len)` samples.
pub fn rmse_ee_time_normalised(kin: &dyn Kinematics, a: &Trajectory, b: &Trajectory) -> Option<f64> {
    if a.dims() != b.dims() || a.is_empty() || b.is_empty() {
        return None;
    }
    let n = a.len().max(b.len());
    let (pa, pb) = (ee_path(kin, &a.resample(n)), ee_path(kin, &b.resample(n)));
    let sum: f64 = pa.iter().zip(&pb).map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>()).sum();
    Some((sum / n as f64).sqrt())
}

/// DTW-aligned RMSE of two trajectories of the same dimension: the RMS
/// per-dimension difference over the optimal warping path (see the module docs).
pub fn rmse_dtw(a: &Trajectory, b: &Trajectory) -> Option<f64> {
    alfd_learners::dtw::aligned_rmse(a, b, alfd_learners::dtw::Band::Full).ok()
}

/// DTW-aligned end-effector RMSE (m): the FK paths aligned by DTW on the
/// positions, RMS Euclidean distance over the path.
pub fn rmse_ee_dtw(kin: &dyn Kinematics, a: &Trajectory, b: &Trajectory) -> Option<f64> {
    let to_xyz = |tr: &Trajectory| Trajectory {
        names: vec!["x".into(), "y".into(), "z".into()],
        t: tr.t.clone(),
        data: ee_path(kin, tr).concat(),
    };
    // aligned_rmse divides by 3 dimensions; the Euclidean RMS is √3 times that.
    rmse_dtw(&to_xyz(a), &to_xyz(b)).map(|r| r * 3f64.sqrt())
}

/// The evaluator of one world.
pub struct SkillMetrics {
    params: SkillMetricsParams,
    truth: Arc<SkillTruth>,
    kin: Option<Arc<dyn Kinematics>>,
    target: usize,
    names: Vec<String>,
    task: String,
    units: Option<String>,
    /// Judges the stream design's unasked segments (worlds with kinematics and ideal motions).
    judge: Option<Judge>,
}

impl SkillMetrics {
    /// The evaluator of `scene`.
    pub fn new(params: SkillMetricsParams, scene: &Scene<Skill>) -> Self {
        let truth = Arc::clone(&scene.truth);
        let judge = scene.view.kinematics.as_ref().filter(|_| !truth.ideal.is_empty()).map(|kin| {
            let judged = JudgeParams {
                tolerance_m: params.tolerance_m,
                stroke_tolerance_m: params.stroke_tolerance_m,
                align_window_s: params.align_window_s,
            };
            Judge::new(judged, Arc::clone(&truth), Arc::clone(kin), scene.view.rate_hz)
        });
        Self {
            params,
            truth,
            kin: scene.view.kinematics.clone(),
            target: scene.view.target_instance,
            names: scene.view.names.clone(),
            task: scene.view.task.clone(),
            units: scene.view.units.clone(),
            judge,
        }
    }

    /// The data's unit for descriptions: the world's `units`, or "data units".
    fn unit_text(&self) -> &str {
        self.units.as_deref().unwrap_or("data units")
    }

    fn has_key_states(&self) -> bool {
        self.kin.is_some() && self.truth.key_states.get(self.target).is_some_and(|k| !k.is_empty())
    }

    fn ideal(&self) -> Option<&Trajectory> {
        self.truth.ideal.get(self.target)
    }

    /// The success check of `motion` on the target instance (`None` without kinematics or key states).
    pub fn outcome(&self, motion: &Trajectory) -> Option<TaskOutcome> {
        let kin = self.kin.as_deref()?;
        let keys = self.truth.key_states.get(self.target).filter(|k| !k.is_empty())?;
        let ideal_ee = self.ideal().map(|i| ee_path(kin, i)).unwrap_or_default();
        let writing = self.truth.surface.as_ref().map(|s| (s, ideal_ee.as_slice(), self.params.stroke_tolerance_m));
        Some(task_outcome(kin, motion, keys, self.params.tolerance_m, writing))
    }
}

impl Evaluator<Skill> for SkillMetrics {
    fn metrics(&self) -> Vec<MetricInfo> {
        let mut v = Vec::new();
        if self.ideal().is_some() {
            if self.kin.is_some() {
                v.extend([
                    MetricInfo::new("rmse_ee_m", "end-effector RMSE to M_Std, time-normalised (m)", false),
                    MetricInfo::new("rmse_joint_rad", "joint-space RMSE to M_Std, time-normalised (rad)", false),
                    MetricInfo::new("rmse_ee_dtw_m", "end-effector RMSE to M_Std, DTW-aligned (m)", false),
                    MetricInfo::new("rmse_joint_dtw_rad", "joint-space RMSE to M_Std, DTW-aligned (rad)", false),
                ]);
            } else {
                let u = self.unit_text();
                v.extend([
                    MetricInfo::new("rmse_data", &format!("RMSE to the reference, time-normalised ({u})"), false),
                    MetricInfo::new("rmse_data_dtw", &format!("RMSE to the reference, DTW-aligned ({u})"), false),
                ]);
            }
        }
        if self.has_key_states() {
            v.extend([
                MetricInfo::new("success", "1 if every key state is reached in order within tolerance", true),
                MetricInfo::new("key_states_reached", "fraction of key states reached before the first miss", true),
            ]);
        }
        v.push(MetricInfo::new("duration_s", "duration of the model motion (s)", false));
        v
    }

    fn evaluate(&self, model: &SkillModel, _data: &SkillDataset) -> Result<Vec<MetricValue>, PluginError> {
        let m = &model.motion;
        if m.dims() != self.names.len() {
            return Err(PluginError::precondition(
                "skill-metrics",
                format!("the model motion has {} dimensions, the world {}", m.dims(), self.names.len()),
            ));
        }
        let mut out = Vec::new();
        if let Some(ideal) = self.ideal() {
            let (data, data_dtw) = if self.kin.is_some() {
                ("rmse_joint_rad", "rmse_joint_dtw_rad")
            } else {
                ("rmse_data", "rmse_data_dtw")
            };
            if let Some(kin) = self.kin.as_deref()
                && let Some(v) = rmse_ee_time_normalised(kin, m, ideal)
            {
                out.push(MetricValue::new("rmse_ee_m", v));
            }
            if let Some(v) = rmse_time_normalised(m, ideal) {
                out.push(MetricValue::new(data, v));
            }
            if let Some(kin) = self.kin.as_deref()
                && let Some(v) = rmse_ee_dtw(kin, m, ideal)
            {
                out.push(MetricValue::new("rmse_ee_dtw_m", v));
            }
            if let Some(v) = rmse_dtw(m, ideal) {
                out.push(MetricValue::new(data_dtw, v));
            }
        }
        if let Some(o) = self.outcome(m) {
            out.push(MetricValue::new("success", if o.success { 1.0 } else { 0.0 }));
            out.push(MetricValue::new("key_states_reached", o.reached as f64 / o.total.max(1) as f64));
        }
        out.push(MetricValue::new("duration_s", m.duration()));
        Ok(out)
    }

    fn model_figures(&self, model: &SkillModel, data: &SkillDataset) -> Vec<Figure> {
        figures(
            self.kin.as_deref(),
            self.units.as_deref(),
            &self.truth,
            self.target,
            &data.demos,
            Some(&model.motion),
            model.raw_average.as_ref(),
        )
    }

    fn scene_figures(&self) -> Vec<Figure> {
        figures(self.kin.as_deref(), self.units.as_deref(), &self.truth, self.target, &[], None, None)
    }

    /// An unasked step of the `stream` design, executed: a label or
    /// correction query's segment of the executed motion, or (a whole
    /// demonstration query) the model motion on that instance. Judged as
    /// the simulated teacher judges a label ([`super::judge`]): unsafe parts
    /// are the key states of the segment's ideal window missed (plus one
    /// for stray ink); regret is the end-effector RMSE (m, time-normalised)
    /// of the executed segment against the ideal motion over that window.
    /// `unsafe_quantile` has no meaning here and is ignored. `None` for a
    /// world without kinematics or ideal motions (recorded data).
    fn execute(
        &self,
        model: &SkillModel,
        query: &SkillQuery,
        _unsafe_quantile: f64,
    ) -> Result<Option<Execution>, PluginError> {
        let (Some(judge), Some(kin)) = (&self.judge, self.kin.as_deref()) else { return Ok(None) };
        let whole;
        let (instance, segment, motion_s, executed) = match query {
            SkillQuery::Label { instance, segment, motion_s, executed }
            | SkillQuery::Correction { instance, segment, motion_s, executed } => {
                (*instance, (segment.start_s, segment.end_s), *motion_s, executed)
            }
            SkillQuery::Demonstration { instance } => {
                whole = model.motion.clone();
                let d = whole.duration();
                (*instance, (0.0, d), d, &whole)
            }
        };
        if executed.len() < 2 {
            return Err(PluginError::precondition(
                "skill-metrics",
                format!("an executed segment needs at least 2 samples, got {}", executed.len()),
            ));
        }
        let verdict = judge.verdict(instance, segment, motion_s, executed)?;
        let ideal = judge.ideal(instance)?;
        let t0 = ideal.t.first().copied().unwrap_or(0.0);
        let part = ideal.slice(t0 + verdict.window.0, t0 + verdict.window.1);
        let regret = if part.len() >= 2 { rmse_ee_time_normalised(kin, executed, &part).unwrap_or(0.0) } else { 0.0 };
        Ok(Some(Execution { regret, unsafe_parts: verdict.missed + usize::from(verdict.stray_ink) }))
    }

    fn unsafe_unit(&self) -> &'static str {
        "key_states"
    }

    fn result_tables(&self) -> Vec<ResultTable> {
        let key_states = self.has_key_states();
        let mut notes = vec![
            "M_LfD: the motion learned from the seed demonstrations alone (round 0); final: each arm's \
             motion at the round it ended at (an active arm stops once every segment is labelled right)."
                .into(),
        ];
        if key_states {
            notes.push(format!(
                "success: executed on the target instance, every key state is reached in order within {} m{}.",
                self.params.tolerance_m,
                if self.truth.surface.is_some() {
                    format!(" (writing: {} m, and the ink within it)", self.params.stroke_tolerance_m)
                } else {
                    String::new()
                }
            ));
        }
        notes.push(if self.kin.is_some() {
            "RMSE against the ideal motion M_Std. time-norm.: both motions resampled to the same number of \
             samples over their own durations (charges timing and shape); DTW: over the optimal DTW warping \
             path (charges shape only). Joint RMSE over all joints and samples; EE: Euclidean end-effector \
             distance."
                .into()
        } else {
            format!(
                "RMSE against the reference motion, over all dimensions and samples, in {}. time-norm.: both \
                 motions resampled to the same number of samples over their own durations (charges timing and \
                 shape); DTW: over the optimal DTW warping path (charges shape only).",
                self.unit_text()
            )
        });
        notes.push(
            "label queries: yes/no questions about executed segments; demonstration queries: corrections of \
             a segment; teacher demonstration: seconds demonstrated in all (whole demonstrations and \
             corrections)."
                .into(),
        );
        vec![ResultTable {
            title: format!("Task {}: M_LfD and the final models (Lekha's Tables 1-2)", self.task),
            initial: "M_LfD".into(),
            finals: "final".into(),
            columns: columns(self.kin.is_some(), key_states, self.unit_text()),
            notes,
        }]
    }
}

/// The result-table columns; without kinematics (recorded data) the RMSE
/// is `rmse_data` in the data's own `units` and there is no end-effector
/// error, without key states no success.
fn columns(kinematics: bool, key_states: bool, units: &str) -> Vec<TableColumn> {
    let c = TableColumn::new;
    let mut v = Vec::new();
    if key_states {
        v.push(c("success", "success", ColumnFormat::Successes));
    }
    if kinematics {
        v.push(c("rmse_joint_rad", "joint RMSE (rad), time-norm.", ColumnFormat::Value));
        v.push(c("rmse_joint_dtw_rad", "joint RMSE (rad), DTW", ColumnFormat::Value));
        v.push(c("rmse_ee_m", "EE RMSE (m), time-norm.", ColumnFormat::Value));
        v.push(c("rmse_ee_dtw_m", "EE RMSE (m), DTW", ColumnFormat::Value));
    } else {
        v.push(c("rmse_data", &format!("RMSE ({units}), time-norm."), ColumnFormat::Value));
        v.push(c("rmse_data_dtw", &format!("RMSE ({units}), DTW"), ColumnFormat::Value));
    }
    v.push(c("label_queries", "label queries", ColumnFormat::Count));
    v.push(c("demo_queries", "demonstration queries", ColumnFormat::Count));
    v.push(c("demonstrations", "whole demonstrations", ColumnFormat::Count));
    v.push(c("demo_seconds", "teacher demonstration (s)", ColumnFormat::Value));
    v
}

const RAW: [u8; 3] = PALETTE[0];
/// Demonstration colours: the palette without its red (the model's colour).
const DEMO: [[u8; 3]; 9] =
    [PALETTE[0], PALETTE[1], PALETTE[2], PALETTE[4], PALETTE[5], PALETTE[6], PALETTE[7], PALETTE[8], PALETTE[9]];
const BLACK: [u8; 3] = [0, 0, 0];
const RED: [u8; 3] = [214, 39, 40];

fn traj_series(label: &str, tr: &Trajectory, j: usize, color: [u8; 3], style: SeriesStyle) -> Series {
    let x: Vec<f64> = tr.t.iter().map(|t| t - tr.t.first().copied().unwrap_or(0.0)).collect();
    Series::line(label, x, tr.column(j)).with_color(color).with_style(style)
}

/// The figures of a skill world (see the module docs): `joints`,
/// `ee_path` and, for writing, `page`. Without a model motion they show
/// the ideal motion and the key states only. `units` labels the value axes
/// (joint angles: `rad`); `None` = "value".
pub fn figures(
    kin: Option<&dyn Kinematics>,
    units: Option<&str>,
    truth: &SkillTruth,
    target: usize,
    demos: &[Trajectory],
    motion: Option<&Trajectory>,
    raw: Option<&Trajectory>,
) -> Vec<Figure> {
    let ideal = truth.ideal.get(target);
    let names: Vec<String> = motion.or(ideal).or(demos.first()).map(|t| t.names.clone()).unwrap_or_default();
    let mut figs = Vec::new();
    // Joint angles for the arm; recorded data keeps its own units.
    let unit = units.unwrap_or("value");
    // Demonstrations per joint.
    let mut panels = Vec::new();
    for (j, name) in names.iter().enumerate() {
        let mut p = Panel { title: name.clone(), x_label: "time (s)".into(), y_label: unit.into(), ..Panel::default() };
        for (i, d) in demos.iter().enumerate() {
            let label = if j == 0 { format!("demo {}", i + 1) } else { String::new() };
            p.series.push(traj_series(&label, d, j, DEMO[i % DEMO.len()], SeriesStyle::Line));
        }
        if let Some(i) = ideal {
            p.series.push(traj_series(if j == 0 { "M_Std" } else { "" }, i, j, BLACK, SeriesStyle::Dashed));
        }
        if let Some(m) = motion {
            p.series.push(traj_series(if j == 0 { "model" } else { "" }, m, j, RED, SeriesStyle::Line));
        }
        panels.push(p);
    }
    if !panels.is_empty() {
        figs.push(Figure::Chart(ChartFigure {
            name: "joints".into(),
            title: "Demonstrations per joint".into(),
            panels,
            columns: 4,
        }));
    }
    // The DBA average, raw and smoothed (the model motion: at round 0 the
    // smoothed average itself, later with the corrections spliced in).
    if let (Some(r), Some(m)) = (raw, motion) {
        let panels = names
            .iter()
            .enumerate()
            .map(|(j, name)| Panel {
                title: name.clone(),
                x_label: "time (s)".into(),
                y_label: unit.into(),
                series: vec![
                    traj_series(if j == 0 { "DBA average (raw)" } else { "" }, r, j, RAW, SeriesStyle::Line),
                    traj_series(if j == 0 { "model (smoothed)" } else { "" }, m, j, RED, SeriesStyle::Line),
                ],
                ..Panel::default()
            })
            .collect();
        figs.push(Figure::Chart(ChartFigure {
            name: "average".into(),
            title: "DBA average of the demonstrations: raw, and the model motion (Gaussian-smoothed, corrections spliced in)"
                .into(),
            panels,
            columns: 4,
        }));
    }
    let Some(kin) = kin else { return figs };
    // End-effector paths: x–y (top view) and x–z (side view).
    let paths = |tr: &Trajectory| ee_path(kin, tr);

    let mut ee_panels = Vec::new();
    for (a, b, title) in [(0, 1, "top view (x-y)"), (0, 2, "side view (x-z)")] {
        let mut p = Panel::projection(title, a, b);
        for (i, d) in demos.iter().enumerate() {
            let (x, y) = project(&paths(d), a, b);
            let label = if a == 0 && b == 1 { format!("demo {}", i + 1) } else { String::new() };
            p.series.push(Series::line(label, x, y).with_color(DEMO[i % DEMO.len()]));
        }
        if let Some(i) = ideal {
            let (x, y) = project(&paths(i), a, b);
            p.series.push(
                Series::line(if b == 1 { "M_Std" } else { "" }, x, y).with_color(BLACK).with_style(SeriesStyle::Dashed),
            );
        }
        if let Some(m) = motion {
            let (x, y) = project(&paths(m), a, b);
            p.series.push(Series::line(if b == 1 { "model" } else { "" }, x, y).with_color(RED));
        }
        if let Some(keys) = truth.key_states.get(target) {
            let pts: Vec<[f64; 3]> = keys.iter().map(|k| k.position).collect();
            let (x, y) = project(&pts, a, b);
            p.series.push(Series::points(if b == 1 { "key states" } else { "" }, x, y).with_color(BLACK));
        }
        ee_panels.push(p);
    }
    figs.push(Figure::Chart(ChartFigure {
        name: "ee_path".into(),
        title: "End-effector path".into(),
        panels: ee_panels,
        columns: 2,
    }));
    // The page, seen along its normal.
    if let Some(s) = &truth.surface {
        let mut p = Panel {
            title: "written digits (page view)".into(),
            x_label: "page right (m)".into(),
            y_label: "page up (m)".into(),
            equal_aspect: true,
            ..Panel::default()
        };
        let mut add = |tr: &Trajectory, label: &str, color: [u8; 3], style: SeriesStyle| {
            for (k, stroke) in ink_strokes(&paths(tr), s).into_iter().enumerate() {
                let (x, y) = (stroke.iter().map(|q| q[0]).collect(), stroke.iter().map(|q| q[1]).collect());
                p.series.push(Series::line(if k == 0 { label } else { "" }, x, y).with_color(color).with_style(style));
            }
        };
        for (i, d) in demos.iter().enumerate() {
            add(d, &format!("demo {}", i + 1), DEMO[i % DEMO.len()], SeriesStyle::Line);
        }
        if let Some(i) = ideal {
            add(i, "M_Std", BLACK, SeriesStyle::Dashed);
        }
        if let Some(m) = motion {
            add(m, "model", RED, SeriesStyle::Line);
        }
        // Head room above the digits for the legend.
        let ys = p.series.iter().flat_map(|s| s.y.iter().copied()).filter(|y| y.is_finite());
        let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
        if lo < hi {
            let h = hi - lo;
            p.y_range = Some((lo - 0.08 * h, hi + 0.55 * h));
        }
        figs.push(Figure::Chart(ChartFigure {
            name: "page".into(),
            title: "Writing".into(),
            panels: vec![p],
            columns: 1,
        }));
    }
    figs
}

/// Builds a [`SkillMetrics`] per scene.
pub struct SkillMetricsFactory(pub SkillMetricsParams);

impl EvaluatorFactory<Skill> for SkillMetricsFactory {
    fn make(
        &self,
        scene: &Scene<Skill>,
        _oracle: &dyn Oracle<Skill>,
        _rng: &mut StreamRng,
    ) -> Result<Box<dyn Evaluator<Skill>>, Error> {
        Ok(Box::new(SkillMetrics::new(self.0.clone(), scene)))
    }
}
