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
pub mod judge;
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
use alfd_framework::world::{Scene, World};
use alfd_skill::{Kinematics, Skill, SkillTruth, SkillView, WritingSurface};
use std::sync::Arc;

alfd_framework::params! {
    /// The arm keys every Baxter task world shares (flattened into its table).
    #[derive(Debug, Clone, PartialEq)]
    pub struct ArmParams {
        /// sampling rate of motions (Hz), 1 to 10000
        pub rate_hz: f64 = 100.0,
        /// end-effector frame: gripper (right_gripper, the URDF's endpoint 0.025 m past the hand flange; the pen tip
        /// when writing) or hand (right_hand flange)
        pub end_effector: EndEffector = EndEffector::Gripper,
        /// down (tool z axis pointing down, fixed yaw) or free (position-only IK)
        pub orientation: Orientation = Orientation::Down,
        /// yaw of the downward tool about the vertical (rad)
        pub tool_yaw_rad: f64 = 0.0,
        /// inverse kinematics table: damping, max_iter, tol_m, tol_rad, rot_weight_m, max_step_rad, limit_gain, limit_margin_rad
        pub ik: IkParams = IkParams::default(),
    }
}

impl Params for ArmParams {
    fn validate(&self) -> Result<(), ParamError> {
        pcheck::in_range("rate_hz", self.rate_hz, 1.0, 10_000.0)?;
        if !self.tool_yaw_rad.is_finite() {
            return Err(ParamError::new("tool_yaw_rad", self.tool_yaw_rad, "a finite angle (rad)"));
        }
        self.ik.validate("ik")
    }
}

fn finite3(field: &str, v: [f64; 3]) -> Result<(), ParamError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ParamError::new(field, format!("{v:?}"), "three finite numbers (m)"))
    }
}

macro_rules! pick_place_params {
    ($(#[$doc:meta])* $name:ident, $step:expr) => {
alfd_framework::params! {
    $(#[$doc])*
    #[derive(Debug, Clone, PartialEq)]
    pub struct $name {
        #[flatten]
        /// Sampling rate, end effector, orientation and IK.
        pub arm: ArmParams = ArmParams::default(),
        /// where the motion starts (m, base frame)
        pub start_m: [f64; 3] = [0.55, -0.55, 0.10],
        /// grasp point of the box in instance 0 (m, base frame)
        pub box_start_m: [f64; 3] = [0.55, -0.30, -0.10],
        /// where the box is placed (m, base frame)
        pub box_end_m: [f64; 3] = [0.60, -0.70, -0.10],
        /// box start moves by this much per instance (m; baxter-pick-place: 0, -varying: +0.05 in x)
        pub box_step_m: [f64; 3] = $step,
        /// task instances demonstrations can be asked for, >= 1
        #[max = 10_000]
        pub instances: usize = 4,
        /// instance the learned motion is executed on (may exceed instances - 1: an unseen box)
        #[max = 1_000]
        pub target_instance: usize = 0,
        /// approach height above pick and place (m), > 0
        pub approach_height_m: f64 = 0.10,
        /// carry height above pick and place (m), >= approach_height_m
        pub carry_height_m: f64 = 0.15,
        /// dwell while the gripper closes (s), >= 0
        pub grasp_dwell_s: f64 = 1.0,
        /// dwell while the gripper opens (s), >= 0
        pub release_dwell_s: f64 = 1.0,
        /// nominal speed of free moves (m/s), > 0
        pub speed_m_s: f64 = 0.15,
        /// nominal speed near the box (m/s), > 0
        pub fine_speed_m_s: f64 = 0.08,
        /// minimum duration of a move (s), > 0
        pub min_move_s: f64 = 1.0,
    }
}

impl Params for $name {
    fn validate(&self) -> Result<(), ParamError> {
        finite3("start_m", self.start_m)?;
        finite3("box_start_m", self.box_start_m)?;
        finite3("box_end_m", self.box_end_m)?;
        finite3("box_step_m", self.box_step_m)?;
        pcheck::at_least("instances", self.instances, 1)?;
        pcheck::positive("approach_height_m", self.approach_height_m)?;
        pcheck::in_range("carry_height_m", self.carry_height_m, self.approach_height_m, 1.0)?;
        pcheck::non_negative("grasp_dwell_s", self.grasp_dwell_s)?;
        pcheck::non_negative("release_dwell_s", self.release_dwell_s)?;
        pcheck::positive("speed_m_s", self.speed_m_s)?;
        pcheck::positive("fine_speed_m_s", self.fine_speed_m_s)?;
        pcheck::positive("min_move_s", self.min_move_s)?;
        self.arm.validate()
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
            rotation: rotation(self.arm.orientation, self.arm.tool_yaw_rad),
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

alfd_framework::params! {
    /// Parameters of `baxter-write`. Positions in metres in the base frame.
    #[derive(Debug, Clone, PartialEq)]
    pub struct WriteParams {
        #[flatten]
        /// Sampling rate, end effector (gripper: the pen tip), orientation and IK.
        pub arm: ArmParams = ArmParams::default(),
        /// the digits to write (characters 0-9, at least one)
        pub text: String = "412".into(),
        /// page origin: lower-left corner of the first digit (m, base frame)
        pub page_origin_m: [f64; 3] = [0.55, -0.35, -0.10],
        /// the page's right direction (base frame; normalised)
        pub page_right: [f64; 3] = [0.0, -1.0, 0.0],
        /// the page's up direction (base frame; normalised; orthogonal to page_right); the pen lifts along right x
        /// up
        pub page_up: [f64; 3] = [1.0, 0.0, 0.0],
        /// where the motion starts (m, base frame)
        pub start_m: [f64; 3] = [0.50, -0.40, 0.05],
        /// digit height (m), > 0; digits are 0.6 of it wide
        pub digit_height_m: f64 = 0.08,
        /// gap between digits (m), >= 0
        pub spacing_m: f64 = 0.025,
        /// pen-up height above the page (m), > contact_m
        pub pen_lift_m: f64 = 0.03,
        /// pen speed while writing (m/s), > 0
        pub pen_speed_m_s: f64 = 0.05,
        /// speed of pen-up moves (m/s), > 0
        pub travel_speed_m_s: f64 = 0.10,
        /// the pen inks when at most this far above the page (m), >= 0
        pub contact_m: f64 = 0.005,
        /// minimum duration of a move (s), > 0
        pub min_move_s: f64 = 0.5,
        /// task instances (all write the same text), >= 1
        #[max = 10_000]
        pub instances: usize = 4,
        /// instance the learned motion is executed on
        #[max = 1_000]
        pub target_instance: usize = 0,
        /// Sampling rate (Hz).
        pub rate_hz: f64 = 100.0,
        /// End-effector frame (the pen tip).
        pub end_effector: EndEffector = EndEffector::Gripper,
        /// Tool orientation.
        pub orientation: Orientation = Orientation::Down,
        /// Yaw of the downward tool (rad).
        pub tool_yaw_rad: f64 = 0.0,
        /// Inverse kinematics.
        pub ik: IkParams = IkParams::default(),
    }
}

fn normalised(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|x| x / n)
}

impl Params for WriteParams {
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
        self.arm.validate()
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
            rotation: rotation(self.arm.orientation, self.arm.tool_yaw_rad),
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
            units: Some("rad".into()),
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
                (self.instances, self.target_instance, self.arm.rate_hz, self.arm.end_effector)
            }
            fn ik(&self) -> &IkParams {
                &self.arm.ik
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
        BaxterArm::right(p.arm.end_effector),
        vec![plan; n],
        p.instances,
        p.target_instance,
        p.arm.rate_hz,
        &p.arm.ik,
        Some(p.surface()),
    )
    .map_err(WorldBuildError::Unreachable)
}

/// Adds the skill worlds, oracles and evaluator.
pub fn register(registry: &mut Registry) -> Result<(), RegistryError> {
    let s = registry.domain_mut::<alfd_skill::Skill>()?;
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
        |p: RecordedParams, ctx| Ok(Box::new(RecordedWorld::checked(p, ctx.key)?) as Box<dyn World<Skill>>),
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
