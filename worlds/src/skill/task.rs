//! The tasks: task-space waypoints → minimum-jerk path → key states → the
//! ideal joint motion M_Std (IK of every sample, each seeded with the
//! previous solution so the motion is continuous in joint space).
//!
//! * `pick-place` (Lekha §4, the Baxter pick-and-place experiment): start →
//!   approach (above the box) → grasp (down to it) → close the gripper (a
//!   dwell) → retract (lift to carry height) → carry (above the place) →
//!   approach (down to approach height) → place → release (a dwell) →
//!   retract. The box start of instance `i` is `box_start_m + i·box_step_m`
//!   (`pick-place-varying`: +5 cm in x per demonstration instance).
//! * `write`: a digit string on a plane; strokes are polylines of our own
//!   glyphs, split at sharp corners (the pen stops there), joined by pen-up
//!   moves `pen_lift_m` above the page.
//!
//! Every move is a minimum-jerk segment whose duration is its length over a
//! nominal speed, at least a minimum duration; the end effector keeps one
//! orientation (pointing down, yaw `tool_yaw_rad`) unless `orientation = "free"`.

use super::baxter::{BaxterArm, NEUTRAL, dist, rpy_matrix};
use super::ik::{IkParams, IkStatus, IkTarget, solve};
use super::minjerk::{Path, Piece};
use alfd_skill::{KeyState, Trajectory, WritingSurface};
use serde::{Deserialize, Serialize};

/// How the end effector is oriented along the task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Orientation {
    /// Tool `z` axis pointing straight down, fixed yaw (a gripper over a table, a pen).
    #[default]
    Down,
    /// Position-only IK.
    Free,
}

/// A planned task instance: its path, key states and end-effector orientation.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskPlan {
    /// The task-space path.
    pub path: Path,
    /// The named goals, in time order (times on the path's clock).
    pub key_states: Vec<KeyState>,
    /// Target orientation, `None` for position-only IK.
    pub rotation: Option<[[f64; 3]; 3]>,
}

/// The orientation "tool pointing down, tool x axis at `yaw` from base x".
pub fn down_rotation(yaw: f64) -> [[f64; 3]; 3] {
    rpy_matrix([std::f64::consts::PI, 0.0, yaw])
}

/// Builds a path piece by piece, recording key states.
struct Builder {
    path: Path,
    keys: Vec<KeyState>,
    at: [f64; 3],
    min_s: f64,
}

impl Builder {
    fn new(start: [f64; 3], min_s: f64) -> Self {
        let keys = vec![KeyState { name: "start".into(), t_s: 0.0, position: start, hold_s: 0.0 }];
        Self { path: Path { start, pieces: Vec::new() }, keys, at: start, min_s }
    }
    fn now(&self) -> f64 {
        self.path.duration_s()
    }
    fn move_to(&mut self, to: [f64; 3], speed: f64) {
        let d = (dist(self.at, to) / speed).max(self.min_s);
        self.path.pieces.push(Piece::Move { to, duration_s: d });
        self.at = to;
    }
    fn polyline(&mut self, points: Vec<[f64; 3]>, speed: f64) {
        let mut len = 0.0;
        let mut prev = self.at;
        for &p in &points {
            len += dist(prev, p);
            prev = p;
        }
        let d = (len / speed).max(self.min_s);
        self.path.pieces.push(Piece::Polyline { points, duration_s: d });
        self.at = prev;
    }
    fn hold(&mut self, s: f64) {
        if s > 0.0 {
            self.path.pieces.push(Piece::Hold { duration_s: s });
        }
    }
    fn key(&mut self, name: impl Into<String>, hold_s: f64) {
        let t_s = self.now();
        self.keys.push(KeyState { name: name.into(), t_s, position: self.at, hold_s });
    }
    fn finish(self, rotation: Option<[[f64; 3]; 3]>) -> TaskPlan {
        TaskPlan { path: self.path, key_states: self.keys, rotation }
    }
}

/// Geometry and timing of a pick-and-place instance (m, s, base frame).
#[derive(Debug, Clone, PartialEq)]
pub struct PickPlaceGeometry {
    /// Start of the motion.
    pub start: [f64; 3],
    /// Grasp point of the box.
    pub pick: [f64; 3],
    /// Place point of the box.
    pub place: [f64; 3],
    /// Approach height above pick and place.
    pub approach_h: f64,
    /// Carry height above pick and place.
    pub carry_h: f64,
    /// Dwell while the gripper closes.
    pub grasp_dwell_s: f64,
    /// Dwell while it opens.
    pub release_dwell_s: f64,
    /// Nominal speed of free moves (m/s).
    pub speed: f64,
    /// Nominal speed of the short moves down to and up from the box (m/s).
    pub fine_speed: f64,
    /// Minimum duration of a move.
    pub min_move_s: f64,
    /// Tool orientation.
    pub rotation: Option<[[f64; 3]; 3]>,
}

/// Fraction of a dwell the end effector must stay within tolerance for the
/// dwell's key state to count as reached (the gripper needs time to close).
pub const HOLD_FRACTION: f64 = 0.3;

/// The pick-and-place plan (key states: `start`, `approach-pick`, `grasp`,
/// `close-gripper`, `retract-pick`, `carry`, `approach-place`, `place`,
/// `release`, `retract-place`).
pub fn pick_place_plan(g: &PickPlaceGeometry) -> TaskPlan {
    let up = |p: [f64; 3], h: f64| [p[0], p[1], p[2] + h];
    let mut b = Builder::new(g.start, g.min_move_s);
    b.move_to(up(g.pick, g.approach_h), g.speed);
    b.key("approach-pick", 0.0);
    b.move_to(g.pick, g.fine_speed);
    b.key("grasp", 0.0);
    b.hold(g.grasp_dwell_s);
    b.key("close-gripper", HOLD_FRACTION * g.grasp_dwell_s);
    b.move_to(up(g.pick, g.carry_h), g.fine_speed);
    b.key("retract-pick", 0.0);
    b.move_to(up(g.place, g.carry_h), g.speed);
    b.key("carry", 0.0);
    b.move_to(up(g.place, g.approach_h), g.fine_speed);
    b.key("approach-place", 0.0);
    b.move_to(g.place, g.fine_speed);
    b.key("place", 0.0);
    b.hold(g.release_dwell_s);
    b.key("release", HOLD_FRACTION * g.release_dwell_s);
    b.move_to(up(g.place, g.carry_h), g.fine_speed);
    b.key("retract-place", 0.0);
    b.finish(g.rotation)
}

/// Strokes of a digit in glyph units: x ∈ [0, 0.6] (right), y ∈ [0, 1] (up).
/// Our own simple single-line glyphs.
pub fn glyph(c: char) -> Option<Vec<Vec<[f64; 2]>>> {
    let arc = |cx: f64, cy: f64, rx: f64, ry: f64, a0: f64, a1: f64| -> Vec<[f64; 2]> {
        let n = (((a1 - a0).abs() / 15.0).ceil() as usize).max(2);
        (0..=n)
            .map(|i| {
                let a = (a0 + (a1 - a0) * i as f64 / n as f64).to_radians();
                [cx + rx * a.cos(), cy + ry * a.sin()]
            })
            .collect()
    };
    let cat = |mut a: Vec<[f64; 2]>, b: Vec<[f64; 2]>| {
        a.extend(b);
        a
    };
    Some(match c {
        '0' => vec![arc(0.3, 0.5, 0.28, 0.48, 90.0, 450.0)],
        '1' => vec![vec![[0.12, 0.78], [0.34, 1.0], [0.34, 0.0]]],
        '2' => vec![cat(arc(0.3, 0.72, 0.27, 0.27, 160.0, -20.0), vec![[0.0, 0.0], [0.6, 0.0]])],
        '3' => vec![cat(arc(0.3, 0.76, 0.24, 0.24, 150.0, -90.0), arc(0.3, 0.27, 0.27, 0.25, 90.0, -150.0))],
        '4' => vec![vec![[0.06, 1.0], [0.0, 0.38], [0.6, 0.38]], vec![[0.45, 0.8], [0.45, 0.0]]],
        '5' => vec![cat(vec![[0.55, 1.0], [0.08, 1.0], [0.05, 0.56]], arc(0.3, 0.3, 0.29, 0.3, 125.0, -145.0))],
        '6' => vec![cat(arc(0.55, 0.45, 0.53, 0.55, 100.0, 180.0), arc(0.3, 0.28, 0.28, 0.28, 180.0, 540.0))],
        '7' => vec![vec![[0.0, 1.0], [0.6, 1.0], [0.2, 0.0]]],
        '8' => vec![arc(0.3, 0.76, 0.22, 0.24, 270.0, 630.0), arc(0.3, 0.27, 0.28, 0.27, 90.0, 450.0)],
        '9' => vec![cat(arc(0.3, 0.7, 0.27, 0.28, 0.0, 360.0), vec![[0.52, 0.0]])],
        _ => return None,
    })
}

/// Splits a polyline at vertices whose turning angle exceeds `max_turn_deg`
/// (the pen stops at sharp corners).
fn split_at_corners(points: &[[f64; 3]], max_turn_deg: f64) -> Vec<Vec<[f64; 3]>> {
    let mut runs = vec![vec![points[0]]];
    for i in 1..points.len() {
        let cur = runs.last_mut().expect("runs starts non-empty");
        cur.push(points[i]);
        if i + 1 < points.len() {
            let (a, b, c) = (points[i - 1], points[i], points[i + 1]);
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let v = [c[0] - b[0], c[1] - b[1], c[2] - b[2]];
            let dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
            let nu = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
            let nv = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let turn = if nu > 0.0 && nv > 0.0 { (dot / (nu * nv)).clamp(-1.0, 1.0).acos().to_degrees() } else { 0.0 };
            if turn > max_turn_deg {
                runs.push(vec![points[i]]);
            }
        }
    }
    runs
}

/// Geometry and timing of a writing instance.
#[derive(Debug, Clone, PartialEq)]
pub struct WriteGeometry {
    /// The digits to write.
    pub text: String,
    /// The page.
    pub surface: WritingSurface,
    /// Start of the motion (m, base frame).
    pub start: [f64; 3],
    /// Digit height (m); glyphs are 0.6 of it wide.
    pub digit_height: f64,
    /// Gap between digits (m).
    pub spacing: f64,
    /// Pen-up height above the page (m).
    pub pen_lift: f64,
    /// Pen speed while writing (m/s).
    pub pen_speed: f64,
    /// Speed of pen-up moves (m/s).
    pub travel_speed: f64,
    /// Minimum duration of a move (s).
    pub min_move_s: f64,
    /// Tool orientation.
    pub rotation: Option<[[f64; 3]; 3]>,
}

/// The writing plan. Key states: `start`, then per stroke `dD-sS-start`
/// (pen down), `dD-sS-cK` (corners), `dD-sS-end` (before the pen lifts),
/// and `end` (pen up above the last stroke). Unknown characters are an error.
pub fn write_plan(g: &WriteGeometry) -> Result<TaskPlan, char> {
    let s = &g.surface;
    let h = g.digit_height;
    let mut b = Builder::new(g.start, g.min_move_s);
    let mut x0 = 0.0;
    for (d, c) in g.text.chars().enumerate() {
        let strokes = glyph(c).ok_or(c)?;
        for (k, stroke) in strokes.iter().enumerate() {
            let pts: Vec<[f64; 3]> = stroke.iter().map(|p| s.to_base(x0 + p[0] * h, p[1] * h, 0.0)).collect();
            let first = pts[0];
            let above = s.to_base(x0 + stroke[0][0] * h, stroke[0][1] * h, g.pen_lift);
            b.move_to(above, g.travel_speed);
            b.move_to(first, g.travel_speed.min(g.pen_speed * 2.0));
            b.key(format!("d{d}-s{k}-start"), 0.0);
            let runs = split_at_corners(&pts, 50.0);
            let n_runs = runs.len();
            for (r, run) in runs.into_iter().enumerate() {
                b.polyline(run[1..].to_vec(), g.pen_speed);
                if r + 1 < n_runs {
                    b.key(format!("d{d}-s{k}-c{}", r + 1), 0.0);
                }
            }
            b.key(format!("d{d}-s{k}-end"), 0.0);
            let last = *stroke.last().expect("glyph strokes are non-empty");
            b.move_to(s.to_base(x0 + last[0] * h, last[1] * h, g.pen_lift), g.travel_speed.min(g.pen_speed * 2.0));
        }
        x0 += 0.6 * h + g.spacing;
    }
    b.key("end", 0.0);
    Ok(b.finish(g.rotation))
}

/// An IK failure while building an ideal motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Unreachable {
    /// Time on the path (s).
    pub t_s: f64,
    /// The target position (m).
    pub target: [f64; 3],
    /// Remaining position error (m).
    pub error_m: f64,
}

/// M_Std: IK of every path sample at `rate_hz`, each seeded with the
/// previous solution (the first with [`NEUTRAL`]). Returns the joint
/// trajectory and the end-effector positions FK gives for it.
pub fn ideal_motion(
    arm: &BaxterArm,
    plan: &TaskPlan,
    ik: &IkParams,
    rate_hz: f64,
) -> Result<(Trajectory, Vec<[f64; 3]>), Unreachable> {
    let (t, points) = plan.path.sample(rate_hz);
    let mut q = NEUTRAL;
    let mut data = Vec::with_capacity(points.len() * 7);
    let mut ee = Vec::with_capacity(points.len());
    for (&ti, &p) in t.iter().zip(&points) {
        let target = match plan.rotation {
            Some(rotation) => IkTarget::Pose { position: p, rotation },
            None => IkTarget::Position(p),
        };
        let s = solve(arm, &target, &q, ik);
        if s.status != IkStatus::Converged {
            return Err(Unreachable { t_s: ti, target: p, error_m: s.position_error_m });
        }
        q = s.q;
        data.extend_from_slice(&q);
        ee.push(arm.fk(&q).pos);
    }
    let names = super::baxter::JOINT_NAMES.iter().map(|s| s.to_string()).collect();
    Ok((Trajectory { names, t, data }, ee))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry() -> PickPlaceGeometry {
        PickPlaceGeometry {
            start: [0.5, -0.55, 0.1],
            pick: [0.55, -0.3, -0.1],
            place: [0.6, -0.7, -0.1],
            approach_h: 0.1,
            carry_h: 0.15,
            grasp_dwell_s: 0.6,
            release_dwell_s: 0.6,
            speed: 0.15,
            fine_speed: 0.1,
            min_move_s: 1.0,
            rotation: Some(down_rotation(0.0)),
        }
    }

    #[test]
    fn pick_place_key_states_are_on_the_path_in_order() {
        let plan = pick_place_plan(&geometry());
        let names: Vec<&str> = plan.key_states.iter().map(|k| k.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "start",
                "approach-pick",
                "grasp",
                "close-gripper",
                "retract-pick",
                "carry",
                "approach-place",
                "place",
                "release",
                "retract-place"
            ]
        );
        for w in plan.key_states.windows(2) {
            assert!(w[0].t_s <= w[1].t_s);
        }
        for k in &plan.key_states {
            assert!(dist(plan.path.at(k.t_s), k.position) < 1e-12, "{}", k.name);
        }
        assert_eq!(plan.key_states[2].position, [0.55, -0.3, -0.1]);
    }

    #[test]
    fn glyphs_exist_for_every_digit_and_stay_in_the_box() {
        for c in '0'..='9' {
            let g = glyph(c).unwrap();
            for p in g.iter().flatten() {
                assert!((-0.01..=0.61).contains(&p[0]) && (-0.02..=1.02).contains(&p[1]), "{c}: {p:?}");
            }
        }
        assert!(glyph('x').is_none());
    }

    #[test]
    fn corners_split_strokes() {
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.1, 2.0, 0.0]];
        let runs = split_at_corners(&pts, 50.0);
        assert_eq!(runs.len(), 2);
        assert_eq!(runs[0], vec![pts[0], pts[1]]);
        assert_eq!(runs[1], vec![pts[1], pts[2], pts[3]]);
    }
}
