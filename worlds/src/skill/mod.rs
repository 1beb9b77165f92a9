//! The skill domain's simulated worlds, teacher, recorded data and metrics
//! (Lekha's thesis: Baxter learns pick-and-place and writing from a few
//! kinesthetic demonstrations).
//!
//! * [`baxter`] — the right arm's published kinematic chain (Rethink
//!   Robotics `baxter_description` URDF), forward kinematics, Jacobian;
//! * [`ik`] — damped-least-squares inverse kinematics (faer);
//! * [`minjerk`] — minimum-jerk task-space paths;
//! * [`task`] — the tasks' waypoints, key states and ideal motions M_Std;
//! * [`teacher`] — the `simulated-teacher` oracle;
//! * [`recorded`] — demonstrations from CSV files (`recorded` world and oracle);
//! * [`metrics`] — the `skill-metrics` evaluator and the figures;
//! * [`check`] — key-state and ink checks shared by teacher and metrics.
//!
//! # World kinds
//! One kind per task (`baxter-pick-place`, `baxter-pick-place-varying`,
//! `baxter-write`) rather than one kind with a `task` switch: each task has
//! its own parameters, so `deny_unknown_fields` rejects a writing key in a
//! pick-and-place table, and each kind documents its own defaults (the
//! varying kind's box step is +5 cm in x). The worlds are deterministic: the
//! ideal motions are computed once when the world is built, so an
//! unreachable waypoint is a config error that `alfd validate` reports.

pub mod baxter;
pub mod check;
pub mod ik;
pub mod metrics;
pub mod minjerk;
pub mod recorded;
pub mod task;
pub mod teacher;

pub use baxter::{BaxterArm, EndEffector, JOINT_NAMES};
pub use ik::{IkParams, IkSolution, IkStatus, IkTarget};
pub use metrics::{SkillMetrics, SkillMetricsParams};
pub use recorded::{RecordedParams, RecordedWorld};
pub use task::{Orientation, TaskPlan};
pub use teacher::{SimulatedTeacher, Style, TeacherParams};

use alfd_framework::error::{ConfigError, Error, ParamError, RegistryError};
use alfd_framework::params::{Params, check as pcheck};
use alfd_framework::registry::{BuildContext, Registry};
use alfd_framework::rng::StreamRng;
use alfd_framework::skill::{Kinematics, Skill, SkillTruth, SkillView, WritingSurface};
use alfd_framework::world::{Scene, World};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

const ARM_DOCS: [(&str, &str); 5] = [
    ("rate_hz", "sampling rate of motions (Hz), > 0"),
    ("end_effector", "end-effector frame: gripper (right_gripper, URDF endpoint) or hand (right_hand flange)"),
    ("orientation", "down (tool z axis pointing down, fixed yaw) or free (position-only IK)"),
    ("tool_yaw_rad", "yaw of the downward tool about the vertical (rad)"),
    (
        "ik",
        "inverse kinematics table: damping, max_iter, tol_m, tol_rad, rot_weight_m, max_step_rad, limit_gain, limit_margin_rad",
    ),
];

fn finite3(field: &str, v: [f64; 3]) -> Result<(), ParamError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ParamError::new(field, format!("{v:?}"), "three finite numbers (m)"))
    }
}

fn check_arm(rate_hz: f64, yaw: f64, ik: &IkParams) -> Result<(), ParamError> {
    pcheck::in_range("rate_hz", rate_hz, 1.0, 10_000.0)?;
    if !yaw.is_finite() {
        return Err(ParamError::new("tool_yaw_rad", yaw, "a finite angle (rad)"));
    }
    ik.validate("ik")
}

macro_rules! pick_place_params {
    ($(#[$doc:meta])* $name:ident, $step:expr) => {
$(#[$doc])*
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct $name {
    /// Where the motion starts (m).
    pub start_m: [f64; 3],
    /// Grasp point of the box in instance 0 (m).
    pub box_start_m: [f64; 3],
    /// Where the box is placed (m).
    pub box_end_m: [f64; 3],
    /// Box start moves by this much per instance (m).
    pub box_step_m: [f64; 3],
    /// Task instances demonstrations can be asked for.
    pub instances: usize,
    /// Instance the learned motion is executed on (may be beyond `instances`: an unseen box position).
    pub target_instance: usize,
    /// Approach height above the box (m).
    pub approach_height_m: f64,
    /// Carry height above the box (m).
    pub carry_height_m: f64,
    /// Dwell while the gripper closes (s).
    pub grasp_dwell_s: f64,
    /// Dwell while the gripper opens (s).
    pub release_dwell_s: f64,
    /// Nominal speed of free moves (m/s).
    pub speed_m_s: f64,
    /// Nominal speed near the box (m/s).
    pub fine_speed_m_s: f64,
    /// Minimum duration of a move (s).
    pub min_move_s: f64,
    /// Sampling rate (Hz).
    pub rate_hz: f64,
    /// End-effector frame.
    pub end_effector: EndEffector,
    /// Tool orientation along the task.
    pub orientation: Orientation,
    /// Yaw of the downward tool about the vertical (rad).
    pub tool_yaw_rad: f64,
    /// Inverse kinematics.
    pub ik: IkParams,
}

impl Default for $name {
    fn default() -> Self {
        Self {
            start_m: [0.55, -0.55, 0.10],
            box_start_m: [0.55, -0.30, -0.10],
            box_end_m: [0.60, -0.70, -0.10],
            box_step_m: $step,
            instances: 4,
            target_instance: 0,
            approach_height_m: 0.10,
            carry_height_m: 0.15,
            grasp_dwell_s: 1.0,
            release_dwell_s: 1.0,
            speed_m_s: 0.15,
            fine_speed_m_s: 0.08,
            min_move_s: 1.0,
            rate_hz: 100.0,
            end_effector: EndEffector::Gripper,
            orientation: Orientation::Down,
            tool_yaw_rad: 0.0,
            ik: IkParams::default(),
        }
    }
}

impl Params for $name {
    const DOCS: &'static [(&'static str, &'static str)] = &[
        ("start_m", "where the motion starts (m, base frame)"),
        ("box_start_m", "grasp point of the box in instance 0 (m, base frame)"),
        ("box_end_m", "where the box is placed (m, base frame)"),
        ("box_step_m", "box start moves by this much per instance (m; baxter-pick-place: 0, -varying: +0.05 in x)"),
        ("instances", "task instances demonstrations can be asked for, >= 1"),
        ("target_instance", "instance the learned motion is executed on (may exceed instances - 1: an unseen box)"),
        ("approach_height_m", "approach height above pick and place (m), > 0"),
        ("carry_height_m", "carry height above pick and place (m), >= approach_height_m"),
        ("grasp_dwell_s", "dwell while the gripper closes (s), >= 0"),
        ("release_dwell_s", "dwell while the gripper opens (s), >= 0"),
        ("speed_m_s", "nominal speed of free moves (m/s), > 0"),
        ("fine_speed_m_s", "nominal speed near the box (m/s), > 0"),
        ("min_move_s", "minimum duration of a move (s), > 0"),
        ARM_DOCS[0],
        ARM_DOCS[1],
        ARM_DOCS[2],
        ARM_DOCS[3],
        ARM_DOCS[4],
    ];

    fn validate(&self) -> Result<(), ParamError> {
        finite3("start_m", self.start_m)?;
        finite3("box_start_m", self.box_start_m)?;
        finite3("box_end_m", self.box_end_m)?;
        finite3("box_step_m", self.box_step_m)?;
        pcheck::at_least("instances", self.instances, 1)?;
        pcheck::count_in("target_instance", self.target_instance, 0, 1000)?;
        pcheck::positive("approach_height_m", self.approach_height_m)?;
        pcheck::in_range("carry_height_m", self.carry_height_m, self.approach_height_m, 1.0)?;
        pcheck::non_negative("grasp_dwell_s", self.grasp_dwell_s)?;
        pcheck::non_negative("release_dwell_s", self.release_dwell_s)?;
        pcheck::positive("speed_m_s", self.speed_m_s)?;
        pcheck::positive("fine_speed_m_s", self.fine_speed_m_s)?;
        pcheck::positive("min_move_s", self.min_move_s)?;
        check_arm(self.rate_hz, self.tool_yaw_rad, &self.ik)
    }
}

impl $name {
    /// The plan of `instance`.
    pub fn plan(&self, instance: usize) -> TaskPlan {
        let i = instance as f64;
        let pick = std::array::from_fn(|k| self.box_start_m[k] + i * self.box_step_m[k]);
        task::pick_place_plan(&task::PickPlaceGeometry {
            start: self.start_m,
            pick,
            place: self.box_end_m,
            approach_h: self.approach_height_m,
            carry_h: self.carry_height_m,
            grasp_dwell_s: self.grasp_dwell_s,
            release_dwell_s: self.release_dwell_s,
            speed: self.speed_m_s,
            fine_speed: self.fine_speed_m_s,
            min_move_s: self.min_move_s,
            rotation: rotation(self.orientation, self.tool_yaw_rad),
        })
    }
}
    };
}

pick_place_params!(
    /// Parameters of `baxter-pick-place` (fixed box positions; the box step
    /// defaults to 0). Positions in metres in the base frame.
    PickPlaceParams,
    [0.0, 0.0, 0.0]
);
pick_place_params!(
    /// Parameters of `baxter-pick-place-varying`: the same fields as
    /// [`PickPlaceParams`], with the box start moving +5 cm in x per
    /// instance by default.
    PickPlaceVaryingParams,
    [0.05, 0.0, 0.0]
);

fn rotation(o: Orientation, yaw: f64) -> Option<[[f64; 3]; 3]> {
    match o {
        Orientation::Down => Some(task::down_rotation(yaw)),
        Orientation::Free => None,
    }
}

/// Parameters of `baxter-write`. Positions in metres in the base frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WriteParams {
    /// The digits to write (0–9).
    pub text: String,
    /// Page origin: lower-left corner of the first digit (m).
    pub page_origin_m: [f64; 3],
    /// The page's "right" direction (normalised).
    pub page_right: [f64; 3],
    /// The page's "up" direction (normalised; must be orthogonal to `page_right`).
    pub page_up: [f64; 3],
    /// Where the motion starts (m).
    pub start_m: [f64; 3],
    /// Digit height (m); digits are 0.6 of it wide.
    pub digit_height_m: f64,
    /// Gap between digits (m).
    pub spacing_m: f64,
    /// Pen-up height above the page (m).
    pub pen_lift_m: f64,
    /// Pen speed while writing (m/s).
    pub pen_speed_m_s: f64,
    /// Speed of pen-up moves (m/s).
    pub travel_speed_m_s: f64,
    /// The pen inks when at most this far above the page (m).
    pub contact_m: f64,
    /// Minimum duration of a move (s).
    pub min_move_s: f64,
    /// Task instances (all write the same text).
    pub instances: usize,
    /// Instance the learned motion is executed on.
    pub target_instance: usize,
    /// Sampling rate (Hz).
    pub rate_hz: f64,
    /// End-effector frame (the pen tip).
    pub end_effector: EndEffector,
    /// Tool orientation.
    pub orientation: Orientation,
    /// Yaw of the downward tool (rad).
    pub tool_yaw_rad: f64,
    /// Inverse kinematics.
    pub ik: IkParams,
}

impl Default for WriteParams {
    fn default() -> Self {
        Self {
            text: "412".into(),
            page_origin_m: [0.55, -0.35, -0.10],
            page_right: [0.0, -1.0, 0.0],
            page_up: [1.0, 0.0, 0.0],
            start_m: [0.50, -0.40, 0.05],
            digit_height_m: 0.08,
            spacing_m: 0.025,
            pen_lift_m: 0.03,
            pen_speed_m_s: 0.05,
            travel_speed_m_s: 0.10,
            contact_m: 0.005,
            min_move_s: 0.5,
            instances: 4,
            target_instance: 0,
            rate_hz: 100.0,
            end_effector: EndEffector::Gripper,
            orientation: Orientation::Down,
            tool_yaw_rad: 0.0,
            ik: IkParams::default(),
        }
    }
}

fn normalised(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|x| x / n)
}

impl Params for WriteParams {
    const DOCS: &'static [(&'static str, &'static str)] = &[
        ("text", "the digits to write (characters 0-9, at least one)"),
        ("page_origin_m", "page origin: lower-left corner of the first digit (m, base frame)"),
        ("page_right", "the page's right direction (base frame; normalised)"),
        (
            "page_up",
            "the page's up direction (base frame; normalised; orthogonal to page_right); the pen lifts along right x up",
        ),
        ("start_m", "where the motion starts (m, base frame)"),
        ("digit_height_m", "digit height (m), > 0; digits are 0.6 of it wide"),
        ("spacing_m", "gap between digits (m), >= 0"),
        ("pen_lift_m", "pen-up height above the page (m), > contact_m"),
        ("pen_speed_m_s", "pen speed while writing (m/s), > 0"),
        ("travel_speed_m_s", "speed of pen-up moves (m/s), > 0"),
        ("contact_m", "the pen inks when at most this far above the page (m), >= 0"),
        ("min_move_s", "minimum duration of a move (s), > 0"),
        ("instances", "task instances (all write the same text), >= 1"),
        ("target_instance", "instance the learned motion is executed on"),
        ARM_DOCS[0],
        ARM_DOCS[1],
        ARM_DOCS[2],
        ARM_DOCS[3],
        ARM_DOCS[4],
    ];

    fn validate(&self) -> Result<(), ParamError> {
        if self.text.is_empty() || !self.text.chars().all(|c| c.is_ascii_digit()) {
            return Err(ParamError::new("text", format!("\"{}\"", self.text), "one or more digits 0-9"));
        }
        finite3("page_origin_m", self.page_origin_m)?;
        finite3("start_m", self.start_m)?;
        for (f, v) in [("page_right", self.page_right), ("page_up", self.page_up)] {
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if !(n > 1e-9 && n.is_finite()) {
                return Err(ParamError::new(f, format!("{v:?}"), "a non-zero finite direction"));
            }
        }
        let (u, v) = (normalised(self.page_right), normalised(self.page_up));
        let dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
        if dot.abs() > 1e-6 {
            return Err(ParamError::new(
                "page_up",
                format!("{:?}", self.page_up),
                "a direction orthogonal to page_right",
            ));
        }
        pcheck::positive("digit_height_m", self.digit_height_m)?;
        pcheck::non_negative("spacing_m", self.spacing_m)?;
        pcheck::non_negative("contact_m", self.contact_m)?;
        if !(self.pen_lift_m > self.contact_m && self.pen_lift_m.is_finite()) {
            return Err(ParamError::new(
                "pen_lift_m",
                self.pen_lift_m,
                format!("a height > contact_m = {}", self.contact_m),
            ));
        }
        pcheck::positive("pen_speed_m_s", self.pen_speed_m_s)?;
        pcheck::positive("travel_speed_m_s", self.travel_speed_m_s)?;
        pcheck::positive("min_move_s", self.min_move_s)?;
        pcheck::at_least("instances", self.instances, 1)?;
        pcheck::count_in("target_instance", self.target_instance, 0, 1000)?;
        check_arm(self.rate_hz, self.tool_yaw_rad, &self.ik)
    }
}

impl WriteParams {
    /// The page.
    pub fn surface(&self) -> WritingSurface {
        WritingSurface {
            origin: self.page_origin_m,
            u: normalised(self.page_right),
            v: normalised(self.page_up),
            contact_m: self.contact_m,
        }
    }
    /// The plan (the same for every instance).
    pub fn plan(&self) -> Result<TaskPlan, char> {
        task::write_plan(&task::WriteGeometry {
            text: self.text.clone(),
            surface: self.surface(),
            start: self.start_m,
            digit_height: self.digit_height_m,
            spacing: self.spacing_m,
            pen_lift: self.pen_lift_m,
            pen_speed: self.pen_speed_m_s,
            travel_speed: self.travel_speed_m_s,
            min_move_s: self.min_move_s,
            rotation: rotation(self.orientation, self.tool_yaw_rad),
        })
    }
}

/// A Baxter task world: the ideal motions of every instance, computed once.
pub struct BaxterTaskWorld {
    kind: &'static str,
    view: Arc<SkillView>,
    truth: Arc<SkillTruth>,
}

impl BaxterTaskWorld {
    /// Plans every instance and solves its ideal motion. `plans[i]` is
    /// instance `i`; the first `instances` are offered to demonstrations.
    #[expect(clippy::too_many_arguments, reason = "a plain constructor over the world's parts")]
    pub fn build(
        kind: &'static str,
        task: &str,
        arm: BaxterArm,
        plans: Vec<TaskPlan>,
        instances: usize,
        target_instance: usize,
        rate_hz: f64,
        ik: &IkParams,
        surface: Option<WritingSurface>,
    ) -> Result<Self, task::Unreachable> {
        let mut ideal = Vec::with_capacity(plans.len());
        let mut key_states = Vec::with_capacity(plans.len());
        for plan in &plans {
            let (traj, _) = task::ideal_motion(&arm, plan, ik, rate_hz)?;
            ideal.push(traj);
            key_states.push(plan.key_states.clone());
        }
        let kin: Arc<dyn Kinematics> = Arc::new(arm);
        let view = SkillView {
            task: task.into(),
            names: JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
            rate_hz,
            instances,
            target_instance,
            kinematics: Some(kin),
        };
        let truth = SkillTruth { ideal, key_states, surface, recorded: Vec::new() };
        Ok(Self { kind, view: Arc::new(view), truth: Arc::new(truth) })
    }

    /// The scene (the same every repetition).
    pub fn scene(&self) -> Scene<Skill> {
        Scene { view: Arc::clone(&self.view), truth: Arc::clone(&self.truth) }
    }
}

impl World<Skill> for BaxterTaskWorld {
    fn name(&self) -> &'static str {
        self.kind
    }
    fn generate(&self, _tools: &(), _rng: &mut StreamRng) -> Result<Scene<Skill>, Error> {
        Ok(self.scene())
    }
}

fn unreachable(ctx: &BuildContext<'_>, task: &str, e: &task::Unreachable) -> ConfigError {
    ConfigError::InvalidValue {
        key: ctx.key.to_string(),
        value: format!("{task} waypoints"),
        allowed: format!(
            "waypoints the arm can reach (IK misses [{:.3}, {:.3}, {:.3}] m at t = {:.2} s of the ideal motion by {:.3} m)",
            e.target[0], e.target[1], e.target[2], e.t_s, e.error_m
        ),
    }
}

trait PlanInstances {
    fn plan_of(&self, instance: usize) -> TaskPlan;
    fn counts(&self) -> (usize, usize, f64, EndEffector);
    fn ik(&self) -> &IkParams;
}

macro_rules! plan_instances {
    ($name:ident) => {
        impl PlanInstances for $name {
            fn plan_of(&self, instance: usize) -> TaskPlan {
                self.plan(instance)
            }
            fn counts(&self) -> (usize, usize, f64, EndEffector) {
                (self.instances, self.target_instance, self.rate_hz, self.end_effector)
            }
            fn ik(&self) -> &IkParams {
                &self.ik
            }
        }
    };
}
plan_instances!(PickPlaceParams);
plan_instances!(PickPlaceVaryingParams);

fn build_pick_place(
    p: impl PlanInstances,
    kind: &'static str,
    task: &str,
    ctx: &BuildContext<'_>,
) -> Result<Box<dyn World<Skill>>, ConfigError> {
    let (instances, target, rate_hz, ee) = p.counts();
    let n = instances.max(target + 1);
    let plans = (0..n).map(|i| p.plan_of(i)).collect();
    let w = BaxterTaskWorld::build(kind, task, BaxterArm::right(ee), plans, instances, target, rate_hz, p.ik(), None)
        .map_err(|e| unreachable(ctx, task, &e))?;
    Ok(Box::new(w))
}

/// Why a world could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum WorldBuildError {
    /// IK failed on the ideal motion.
    Unreachable(task::Unreachable),
    /// A character without a glyph.
    Glyph(char),
}

/// The world of `baxter-write` params.
pub fn write_world(p: &WriteParams) -> Result<BaxterTaskWorld, WorldBuildError> {
    let plan = p.plan().map_err(WorldBuildError::Glyph)?;
    let n = p.instances.max(p.target_instance + 1);
    BaxterTaskWorld::build(
        "baxter-write",
        "write",
        BaxterArm::right(p.end_effector),
        vec![plan; n],
        p.instances,
        p.target_instance,
        p.rate_hz,
        &p.ik,
        Some(p.surface()),
    )
    .map_err(WorldBuildError::Unreachable)
}

/// Adds the skill worlds, oracles and evaluator.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    let s = &mut registry.skill;
    s.worlds.add(
        "baxter-pick-place",
        "Baxter right arm picks a box and places it; fixed box positions",
        |p: PickPlaceParams, ctx| build_pick_place(p, "baxter-pick-place", "pick-place", ctx),
    )?;
    s.worlds.add(
        "baxter-pick-place-varying",
        "Baxter pick-and-place with the box start moving per instance (default +5 cm in x)",
        |p: PickPlaceVaryingParams, ctx| build_pick_place(p, "baxter-pick-place-varying", "pick-place-varying", ctx),
    )?;
    s.worlds.add("baxter-write", "Baxter writes a digit string on a plane (pen up/down)", |p: WriteParams, ctx| {
        let w = write_world(&p).map_err(|e| match e {
            WorldBuildError::Unreachable(e) => unreachable(ctx, "write", &e),
            WorldBuildError::Glyph(c) => ConfigError::InvalidValue {
                key: ctx.key_of("text"),
                value: format!("{:?}", p.text),
                allowed: format!("digits 0-9 (no glyph for {c:?})"),
            },
        })?;
        Ok(Box::new(w) as Box<dyn World<Skill>>)
    })?;
    s.worlds.add(
        "recorded",
        "demonstrations loaded from CSV files (header t,<name>,...)",
        |p: RecordedParams, _| Ok(Box::new(RecordedWorld::new(p)) as Box<dyn World<Skill>>),
    )?;
    s.oracles.add(
        "simulated-teacher",
        "ideal motion + time warp, joint noise and offsets; label and correction answers",
        |p: TeacherParams, _| {
            Ok(Box::new(teacher::TeacherFactory(p)) as Box<dyn alfd_framework::oracle::OracleFactory<Skill>>)
        },
    )?;
    s.oracles.add(
        "recorded",
        "serves the recorded world's demonstrations (no labels or corrections)",
        |_: alfd_framework::params::NoParams, _| {
            Ok(Box::new(recorded::RecordedOracleFactory) as Box<dyn alfd_framework::oracle::OracleFactory<Skill>>)
        },
    )?;
    s.evaluators.add(
        "skill-metrics",
        "task success and joint / end-effector RMSE against M_Std; trajectory figures",
        |p: SkillMetricsParams, _| {
            Ok(Box::new(metrics::SkillMetricsFactory(p)) as Box<dyn alfd_framework::evaluator::EvaluatorFactory<Skill>>)
        },
    )?;
    Ok(())
}

#[cfg(test)]
mod tests;
