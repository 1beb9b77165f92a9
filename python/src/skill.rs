//! Python plugins of the skill domain: a query strategy that rates the
//! candidate label, correction and demonstration queries of a round, and an
//! oracle that answers them.
//!
//! **The strategy's seam.** As in navigation, a Python strategy only rates
//! candidates; the Rust side forms them, applies the selection rule and
//! follows up. The candidates of a round are, for each segment of the
//! motion learned from the demonstrations alone (M_LfD, cut at its change
//! points exactly as `change-point` cuts it: keys `window_s`,
//! `min_segment_s`) whose latest label is not *yes*, a label query ("was
//! this subtask done right?") and a correction query ("show me this part
//! again") on the current motion; then, with `demonstrations = true`, one
//! whole-demonstration query per task instance. `selection` picks the batch
//! from the scores; a candidate scored `-inf` is never asked, and when no
//! candidate is left the arm stops. With `correct_on_no = true` a *no*
//! label is followed, in the same round, by the correction of that segment
//! (Lekha's loop, as `change-point` does).
//!
//! **The oracle's seam.** `factory(world)` is called once per world with
//! what a simulated teacher knows (the ideal motion of each instance, its
//! key states, the recorded demonstrations, forward kinematics); the object
//! answers a query with `True`/`False` (a label) or a trajectory (a whole
//! demonstration, or a correction, whose clock alfd shifts to start at the
//! segment's start as the file exchange does). The answer is checked (its
//! kind fits the query; times finite and strictly increasing; one finite
//! value per dimension and sample) before the loop takes it, and, coming
//! from outside the config, recorded in `answers.jsonl`.
//!
//! **Randomness**, **threads**: as for navigation plugins (see
//! [`crate::plugins`]): each call gets a seed drawn from the stream alfd
//! passes it (the arm's selection stream for `score`, after any refit of
//! M_LfD and before the choice; the answer's own stream for an oracle).

use crate::plugins::{ne_bytes, python_failure};
use alfd_framework::error::{ConfigError, Error, ParamError, PluginError};
use alfd_framework::oracle::{Oracle, OracleFactory};
use alfd_framework::params::{Params, check};
use alfd_framework::query::{QueryContext, QueryStrategy, SelectionRule, choose};
use alfd_framework::registry::DomainPlugins;
use alfd_framework::rng::StreamRng;
use alfd_framework::world::Scene;
use alfd_skill::{
    Kinematics, Segment, Skill, SkillAnswer, SkillDataset, SkillQuery, SkillTruth, SkillView, Trajectory,
};
use alfd_strategies::change_point::{ChangePointParams, ChangePointQueries};
use alfd_strategies::segment_loop::{segments_between, slowest_instant};
use pyo3::IntoPyObjectExt;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyCFunction, PyDict, PyTuple};
use rand::Rng;
use std::sync::Arc;

alfd_framework::params! {
    /// Parameters of a Python skill strategy.
    #[derive(Debug, Clone, PartialEq)]
    pub struct PySkillParams {
        /// window of the change-point detector that cuts M_LfD into the candidate segments (s), > 0
        pub window_s: f64 = 0.5,
        /// segment boundaries closer than this to the previous one or to the motion's end are dropped (s)
        pub min_segment_s: f64 = 0.2,
        /// greedy (the top scores) or proportional (random, in proportion to score)
        pub selection: SelectionRule = SelectionRule::Greedy,
        /// offer one whole-demonstration query per task instance besides the segments' label and correction queries
        pub demonstrations: bool = true,
        /// follow a no label with the correction of the same segment, in the same round
        pub correct_on_no: bool = true,
    }
}

impl Params for PySkillParams {
    fn validate(&self) -> Result<(), ParamError> {
        check::positive("window_s", self.window_s)?;
        check::non_negative("min_segment_s", self.min_segment_s)
    }
}

/// Adds a Python strategy (`factory()` makes its object) and a Python
/// oracle (`factory(world)`) to the skill domain's tables.
pub(crate) fn add_strategy(
    skill: &mut DomainPlugins<Skill>,
    kind: &'static str,
    summary: &'static str,
    factory: Arc<Py<PyAny>>,
) -> Result<(), alfd_framework::error::RegistryError> {
    skill.strategies.add(kind, summary, move |params: PySkillParams, ctx| {
        params.check().map_err(|e| ConfigError::from_param(ctx.key, e))?;
        let obj = Python::attach(|py| factory.call0(py)).map_err(|e| ConfigError::Schema {
            key: ctx.key.into(),
            message: format!("the Python factory of strategy kind \"{kind}\" raised {e}"),
        })?;
        Ok(Box::new(PySkillStrategy { kind, obj, params, plan: None }))
    })
}

/// See [`add_strategy`].
pub(crate) fn add_oracle(
    skill: &mut DomainPlugins<Skill>,
    kind: &'static str,
    summary: &'static str,
    factory: Arc<Py<PyAny>>,
) -> Result<(), alfd_framework::error::RegistryError> {
    skill.oracles.add(kind, summary, move |_: alfd_framework::params::NoParams, _| {
        Ok(Box::new(PySkillOracleFactory { kind, factory: Arc::clone(&factory) }))
    })
}

/// A trajectory for Python: `names`, `t` and `data` (float64 bytes, samples
/// row-major).
fn trajectory_dict<'py>(py: Python<'py>, t: &Trajectory) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("names", t.names.clone())?;
    d.set_item("t", PyBytes::new(py, &ne_bytes(&t.t, f64::to_ne_bytes)))?;
    d.set_item("data", PyBytes::new(py, &ne_bytes(&t.data, f64::to_ne_bytes)))?;
    Ok(d)
}

/// A query for Python: `kind` ("label", "correction", "demonstration"),
/// `instance`, and for a segment query `segment` (start, end s), `motion_s`
/// and, with `executed`, the executed motion over the segment.
fn query_dict<'py>(py: Python<'py>, q: &SkillQuery, executed: bool) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (kind, instance, seg) = match q {
        SkillQuery::Demonstration { instance } => ("demonstration", *instance, None),
        SkillQuery::Label { instance, segment, motion_s, executed } => {
            ("label", *instance, Some((segment, *motion_s, executed)))
        }
        SkillQuery::Correction { instance, segment, motion_s, executed } => {
            ("correction", *instance, Some((segment, *motion_s, executed)))
        }
    };
    d.set_item("kind", kind)?;
    d.set_item("instance", instance)?;
    if let Some((segment, motion_s, ex)) = seg {
        d.set_item("segment", (segment.start_s, segment.end_s))?;
        d.set_item("motion_s", motion_s)?;
        if executed {
            d.set_item("executed", trajectory_dict(py, ex)?)?;
        }
    }
    Ok(d)
}

/// `forward(q)`: end-effector positions (m, base frame) of joint vectors
/// `q` (float64 bytes, `dims` values each), a list of `(x, y, z)`.
fn forward_function<'py>(py: Python<'py>, kin: &Arc<dyn Kinematics>) -> PyResult<Bound<'py, PyCFunction>> {
    let kin = Arc::clone(kin);
    PyCFunction::new_closure(py, Some(c"forward"), None, move |args, _kw| -> PyResult<Py<PyAny>> {
        let raw = args.get_item(0)?;
        let raw = raw.cast::<PyBytes>().map_err(PyErr::from)?.as_bytes();
        let dims = kin.joint_names().len();
        if dims == 0 || raw.len() % (8 * dims) != 0 {
            return Err(PyValueError::new_err(format!(
                "q must hold whole joint vectors of {dims} float64 values, got {} bytes",
                raw.len()
            )));
        }
        let values: Vec<f64> =
            raw.chunks_exact(8).map(|b| f64::from_ne_bytes(b.try_into().expect("chunks of 8 bytes"))).collect();
        let out: Vec<[f64; 3]> = values.chunks_exact(dims).map(|q| kin.forward(q)).collect();
        out.into_py_any(args.py())
    })
}

/// What every skill plugin reads about the task: `task`, `names`,
/// `rate_hz`, `instances`, `target_instance`, `units`, `forward` (None
/// without kinematics).
fn task_dict<'py>(py: Python<'py>, view: &SkillView) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("task", &view.task)?;
    d.set_item("names", view.names.clone())?;
    d.set_item("rate_hz", view.rate_hz)?;
    d.set_item("instances", view.instances)?;
    d.set_item("target_instance", view.target_instance)?;
    d.set_item("units", view.units.clone())?;
    match &view.kinematics {
        Some(k) => d.set_item("forward", forward_function(py, k)?)?,
        None => d.set_item("forward", py.None())?,
    }
    Ok(d)
}

/// The segmentation of one M_LfD (as `change-point`'s, see [`alfd_strategies::segment_loop`]).
struct Plan {
    /// `(demonstrations, motion samples)` it was made for.
    key: (usize, usize),
    initial: Trajectory,
    segments: Vec<Segment>,
}

/// A Python skill strategy object and the segmentation it is offered.
struct PySkillStrategy {
    kind: &'static str,
    obj: Py<PyAny>,
    params: PySkillParams,
    plan: Option<Plan>,
}

fn same(a: &Segment, b: &Segment) -> bool {
    (a.start_s - b.start_s).abs() < 1e-9 && (a.end_s - b.end_s).abs() < 1e-9
}

/// Per segment: its latest label in `data` is yes.
fn confirmed(segments: &[Segment], data: &SkillDataset) -> Vec<bool> {
    segments.iter().map(|s| data.labels.iter().rev().find(|(l, _)| same(l, s)).is_some_and(|(_, y)| *y)).collect()
}

/// The current motion over `s`, and its duration.
fn executed(ctx: &QueryContext<'_, Skill>, s: &Segment) -> (Trajectory, f64) {
    let m = &ctx.model.motion;
    let t0 = m.t.first().copied().unwrap_or(0.0);
    (m.slice(t0 + s.start_s, t0 + s.end_s), m.duration())
}

impl PySkillStrategy {
    /// Makes the segmentation when the demonstrations changed (M_LfD is
    /// refitted from them alone when corrections were spliced in, e.g. after
    /// a resume).
    fn plan(&mut self, ctx: &QueryContext<'_, Skill>, rng: &mut StreamRng) -> Result<&Plan, PluginError> {
        let key = (ctx.data.demos.len(), ctx.model.motion.len());
        if self.plan.as_ref().is_none_or(|p| p.key != key) {
            let initial = if ctx.data.corrections.is_empty() {
                ctx.model.motion.clone()
            } else {
                let demos = SkillDataset { demos: ctx.data.demos.clone(), ..SkillDataset::default() };
                ctx.learner.fit(ctx.view, &demos, rng)?.motion
            };
            let detector = ChangePointParams {
                window_s: self.params.window_s,
                min_segment_s: self.params.min_segment_s,
                ..ChangePointParams::default()
            };
            let detector = ChangePointQueries::new(detector)
                .map_err(|e| PluginError::failed(self.kind, format!("{}: {}", e.field, e.allowed)))?;
            let windows = detector.query_points(&initial).windows;
            let boundaries: Vec<f64> = windows.iter().map(|&w| slowest_instant(&initial, w)).collect();
            let segments = segments_between(&boundaries, initial.duration(), self.params.min_segment_s);
            self.plan = Some(Plan { key, initial, segments });
        }
        Ok(self.plan.as_ref().expect("set just above"))
    }

    /// The round's candidates, in order: label then correction of each
    /// unconfirmed segment, then (optionally) a demonstration per instance.
    fn candidates(&self, ctx: &QueryContext<'_, Skill>) -> (Vec<SkillQuery>, Vec<bool>) {
        let segments = self.plan.as_ref().map_or(&[][..], |p| &p.segments);
        let ok = confirmed(segments, ctx.data);
        let instance = ctx.view.target_instance;
        let mut out = Vec::new();
        for (s, _) in segments.iter().zip(&ok).filter(|(_, c)| !**c) {
            let (ex, motion_s) = executed(ctx, s);
            out.push(SkillQuery::Label { instance, segment: *s, motion_s, executed: ex.clone() });
            out.push(SkillQuery::Correction { instance, segment: *s, motion_s, executed: ex });
        }
        if self.params.demonstrations {
            out.extend((0..ctx.view.instances).map(|instance| SkillQuery::Demonstration { instance }));
        }
        (out, ok)
    }

    /// The view dict: the task, `round`, `seed`, `motion`, `initial_motion`,
    /// `segments`, `confirmed`, `demonstrations`, `labels`, `corrections`.
    fn view_dict<'py>(
        &self,
        py: Python<'py>,
        ctx: &QueryContext<'_, Skill>,
        confirmed: &[bool],
        seed: u64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = task_dict(py, ctx.view)?;
        d.set_item("round", ctx.round)?;
        d.set_item("seed", seed)?;
        d.set_item("motion", trajectory_dict(py, &ctx.model.motion)?)?;
        let plan = self.plan.as_ref().expect("planned before the view is made");
        d.set_item("initial_motion", trajectory_dict(py, &plan.initial)?)?;
        d.set_item("segments", plan.segments.iter().map(|s| (s.start_s, s.end_s)).collect::<Vec<_>>())?;
        d.set_item("confirmed", confirmed.to_vec())?;
        let demos = ctx.data.demos.iter().map(|t| trajectory_dict(py, t)).collect::<PyResult<Vec<_>>>()?;
        d.set_item("demonstrations", demos)?;
        d.set_item("labels", ctx.data.labels.iter().map(|(s, y)| ((s.start_s, s.end_s), *y)).collect::<Vec<_>>())?;
        let corrections = ctx
            .data
            .corrections
            .iter()
            .map(|(s, t)| Ok(((s.start_s, s.end_s), trajectory_dict(py, t)?)))
            .collect::<PyResult<Vec<_>>>()?;
        d.set_item("corrections", corrections)?;
        Ok(d)
    }
}

impl QueryStrategy<Skill> for PySkillStrategy {
    fn name(&self) -> &'static str {
        self.kind
    }

    fn select(
        &mut self,
        ctx: &QueryContext<'_, Skill>,
        budget: usize,
        rng: &mut StreamRng,
    ) -> Result<Vec<SkillQuery>, PluginError> {
        if ctx.model.motion.len() < 2 {
            return Err(PluginError::precondition(
                self.kind,
                format!("the model motion has {} samples; at least 2 are needed", ctx.model.motion.len()),
            ));
        }
        self.plan(ctx, rng)?;
        let (candidates, ok) = self.candidates(ctx);
        if budget == 0 || candidates.is_empty() {
            return Ok(Vec::new());
        }
        let seed: u64 = rng.r#gen();
        let scores: Vec<f64> = Python::attach(|py| -> PyResult<Vec<f64>> {
            let list = candidates.iter().map(|q| query_dict(py, q, false)).collect::<PyResult<Vec<_>>>()?;
            let view = self.view_dict(py, ctx, &ok, seed)?;
            self.obj.bind(py).call_method1("_alfd_score_skill", (list, view))?.extract()
        })
        .map_err(|e| python_failure(self.kind, "score", e))?;
        if scores.len() != candidates.len() {
            return Err(PluginError::failed(
                self.kind,
                format!("score returned {} scores for {} candidates", scores.len(), candidates.len()),
            ));
        }
        if let Some(i) = scores.iter().position(|s| s.is_nan() || *s == f64::INFINITY) {
            return Err(PluginError::failed(
                self.kind,
                format!("score returned {} for candidate {i}; scores must be finite, or -inf for never", scores[i]),
            ));
        }
        // -inf: never asked; the rest go to the selection rule
        let open: Vec<usize> = (0..scores.len()).filter(|&i| scores[i] > f64::NEG_INFINITY).collect();
        let open_scores: Vec<f64> = open.iter().map(|&i| scores[i]).collect();
        let chosen = choose(self.params.selection, &open_scores, budget, rng);
        Ok(chosen.into_iter().map(|j| candidates[open[j]].clone()).collect())
    }

    fn follow_up(
        &mut self,
        ctx: &QueryContext<'_, Skill>,
        query: &SkillQuery,
        answer: &SkillAnswer,
    ) -> Option<SkillQuery> {
        match (query, answer) {
            (SkillQuery::Label { instance, segment, .. }, SkillAnswer::Label(false)) if self.params.correct_on_no => {
                let (executed, motion_s) = executed(ctx, segment);
                Some(SkillQuery::Correction { instance: *instance, segment: *segment, motion_s, executed })
            }
            _ => None,
        }
    }

    fn min_training_set(&self) -> usize {
        1
    }
}

/// Builds a Python skill oracle per world.
struct PySkillOracleFactory {
    kind: &'static str,
    factory: Arc<Py<PyAny>>,
}

/// A key state for Python: name, time in the ideal motion (s), position (m), hold (s).
type KeyStateTuple = (String, f64, [f64; 3], f64);

/// What a Python skill oracle knows of its world: the task, `ideal` (M_Std
/// per instance), `key_states` (per instance: name, t_s, position, hold_s),
/// `recorded` (a recorded world's demonstrations).
fn world_dict<'py>(py: Python<'py>, view: &SkillView, truth: &SkillTruth) -> PyResult<Bound<'py, PyDict>> {
    let d = task_dict(py, view)?;
    let ideal = truth.ideal.iter().map(|t| trajectory_dict(py, t)).collect::<PyResult<Vec<_>>>()?;
    d.set_item("ideal", ideal)?;
    let keys: Vec<Vec<KeyStateTuple>> = truth
        .key_states
        .iter()
        .map(|ks| ks.iter().map(|k| (k.name.clone(), k.t_s, k.position, k.hold_s)).collect())
        .collect();
    d.set_item("key_states", keys)?;
    let recorded = truth.recorded.iter().map(|t| trajectory_dict(py, t)).collect::<PyResult<Vec<_>>>()?;
    d.set_item("recorded", recorded)?;
    Ok(d)
}

impl OracleFactory<Skill> for PySkillOracleFactory {
    fn make(&self, scene: &Scene<Skill>) -> Result<Box<dyn Oracle<Skill>>, Error> {
        let obj = Python::attach(|py| self.factory.call1(py, (world_dict(py, &scene.view, &scene.truth)?,)))
            .map_err(|e| python_failure(self.kind, "oracle factory", e))?;
        Ok(Box::new(PySkillOracle { kind: self.kind, obj, names: scene.view.names.clone() }))
    }
}

/// A Python skill oracle object of one world.
struct PySkillOracle {
    kind: &'static str,
    obj: Py<PyAny>,
    /// The world's dimensions: every trajectory answer has these.
    names: Vec<String>,
}

/// What the wrapper's `_alfd_answer_skill` returns: a label, or a
/// trajectory's times and row-major samples.
enum Raw {
    Label(bool),
    Trajectory(Vec<f64>, Vec<f64>),
}

/// A short name of `q` for error messages.
fn describe(q: &SkillQuery) -> String {
    match q {
        SkillQuery::Demonstration { instance } => format!("the demonstration query of instance {instance}"),
        SkillQuery::Label { segment, .. } => {
            format!("the label query of segment {:.3}-{:.3} s", segment.start_s, segment.end_s)
        }
        SkillQuery::Correction { segment, .. } => {
            format!("the correction query of segment {:.3}-{:.3} s", segment.start_s, segment.end_s)
        }
    }
}

/// `t` and `data` as a trajectory of `names`, or what is wrong with them.
fn checked_trajectory(names: &[String], t: Vec<f64>, data: Vec<f64>) -> Result<Trajectory, String> {
    if t.len() < 2 {
        return Err(format!("a trajectory needs at least 2 samples, got {}", t.len()));
    }
    if data.len() != t.len() * names.len() {
        return Err(format!(
            "{} samples of the world's {} dimensions ({}) need {} values, got {}",
            t.len(),
            names.len(),
            names.join(", "),
            t.len() * names.len(),
            data.len()
        ));
    }
    if let Some(i) = t.iter().position(|x| !x.is_finite()) {
        return Err(format!("time {i} is {}, not a finite number", t[i]));
    }
    if let Some(i) = t.windows(2).position(|w| w[1] <= w[0]) {
        return Err(format!("times must increase strictly: sample {} (t = {}) follows t = {}", i + 1, t[i + 1], t[i]));
    }
    if let Some(k) = data.iter().position(|x| !x.is_finite()) {
        let d = names.len();
        return Err(format!("sample {} of {} is {}, not a finite number", k / d, names[k % d], data[k]));
    }
    Ok(Trajectory { names: names.to_vec(), t, data })
}

impl Oracle<Skill> for PySkillOracle {
    fn name(&self) -> &'static str {
        self.kind
    }

    fn answer(&self, query: &SkillQuery, rng: &mut StreamRng) -> Result<SkillAnswer, PluginError> {
        let seed: u64 = rng.r#gen();
        let raw = Python::attach(|py| -> PyResult<Raw> {
            let r = self.obj.bind(py).call_method1("_alfd_answer_skill", (query_dict(py, query, true)?, seed))?;
            let r = r.cast::<PyTuple>().map_err(PyErr::from)?;
            if r.get_item(0)?.extract::<String>()? == "label" {
                Ok(Raw::Label(r.get_item(1)?.extract()?))
            } else {
                Ok(Raw::Trajectory(r.get_item(1)?.extract()?, r.get_item(2)?.extract()?))
            }
        })
        .map_err(|e| python_failure(self.kind, "answer", e))?;
        let wrong = |m: String| PluginError::failed(self.kind, format!("the answer to {}: {m}", describe(query)));
        match (query, raw) {
            (SkillQuery::Label { .. }, Raw::Label(y)) => Ok(SkillAnswer::Label(y)),
            (SkillQuery::Label { .. }, Raw::Trajectory(..)) => {
                Err(wrong("a label query is answered with True or False, got a trajectory".into()))
            }
            (_, Raw::Label(y)) => Err(wrong(format!("this query is answered with a trajectory, got {y}"))),
            (SkillQuery::Demonstration { .. }, Raw::Trajectory(t, data)) => {
                Ok(SkillAnswer::Demonstration(checked_trajectory(&self.names, t, data).map_err(wrong)?))
            }
            (SkillQuery::Correction { segment, .. }, Raw::Trajectory(t, data)) => {
                let mut c = checked_trajectory(&self.names, t, data).map_err(wrong)?;
                // the correction's clock starts at the segment's start (as a file-exchange answer's)
                let shift = segment.start_s - c.t[0];
                c.t.iter_mut().for_each(|x| *x += shift);
                Ok(SkillAnswer::Correction(c))
            }
        }
    }

    /// Answers come from Python code, outside the config and the seed's
    /// reach: the loop records them in `answers.jsonl`, so `replay`
    /// reproduces the run without Python.
    fn external(&self) -> bool {
        true
    }
}
