//! Damped-least-squares inverse kinematics for [`BaxterArm`].
//!
//! Each iteration solves `(J Jᵀ + λ² I) y = e`, `Δq = Jᵀ y` with faer's
//! Cholesky factorisation (Wampler 1986; Buss 2004, "Introduction to inverse
//! kinematics with Jacobian transpose, pseudoinverse and damped least
//! squares methods", §5), where `e` stacks the position error (m) and,
//! for a pose target, the orientation error (rad, scaled by
//! `rot_weight_m` so both are in metres). Joint limits are respected by
//! clamping every step, freezing joints that sit at a limit and are pushed
//! further (their Jacobian column is zeroed for the next step), and a
//! null-space term that pushes joints out of a `limit_margin_rad` band near
//! their limits without disturbing the task. A target the arm cannot reach
//! returns [`IkStatus::Unreachable`] with the closest pose found.

use super::baxter::{BaxterArm, Pose, cross};
use alfd_framework::error::ParamError;
use alfd_framework::params::check;
use faer::Mat;
use faer::prelude::Solve;
use serde::{Deserialize, Serialize};

/// Inverse-kinematics settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IkParams {
    /// Damping λ (m): larger is more robust near singularities, slower to converge.
    pub damping: f64,
    /// Maximum iterations per solve.
    pub max_iter: usize,
    /// Position tolerance (m).
    pub tol_m: f64,
    /// Orientation tolerance (rad), for pose targets.
    pub tol_rad: f64,
    /// Metres per radian of orientation error (weight of orientation against position).
    pub rot_weight_m: f64,
    /// Largest joint change per iteration (rad).
    pub max_step_rad: f64,
    /// Gain of the null-space push away from joint limits (0 = off).
    pub limit_gain: f64,
    /// Width of the band near each limit where that push acts (rad).
    pub limit_margin_rad: f64,
}

impl Default for IkParams {
    fn default() -> Self {
        Self {
            damping: 0.01,
            max_iter: 300,
            tol_m: 1e-4,
            tol_rad: 1e-3,
            rot_weight_m: 0.2,
            max_step_rad: 0.2,
            limit_gain: 0.5,
            limit_margin_rad: 0.1,
        }
    }
}

impl IkParams {
    /// Field docs, for the params of the worlds that embed these.
    pub const DOCS: &'static [(&'static str, &'static str)] = &[
        ("damping", "DLS damping lambda (m), > 0"),
        ("max_iter", "maximum iterations per IK solve, 1 to 100000"),
        ("tol_m", "IK position tolerance (m), > 0"),
        ("tol_rad", "IK orientation tolerance (rad), > 0"),
        ("rot_weight_m", "metres per radian of orientation error, > 0"),
        ("max_step_rad", "largest joint change per IK iteration (rad), > 0"),
        ("limit_gain", "gain of the null-space push away from joint limits, >= 0 (0 = off)"),
        ("limit_margin_rad", "band near each joint limit where that push acts (rad), >= 0"),
    ];

    /// Checks every field; `prefix` names the enclosing table (`ik`).
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let f = |n: &str| format!("{prefix}.{n}");
        check::positive(&f("damping"), self.damping)?;
        check::count_in(&f("max_iter"), self.max_iter, 1, 100_000)?;
        check::positive(&f("tol_m"), self.tol_m)?;
        check::positive(&f("tol_rad"), self.tol_rad)?;
        check::positive(&f("rot_weight_m"), self.rot_weight_m)?;
        check::positive(&f("max_step_rad"), self.max_step_rad)?;
        check::non_negative(&f("limit_gain"), self.limit_gain)?;
        check::non_negative(&f("limit_margin_rad"), self.limit_margin_rad)
    }
}

/// What the end effector should reach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkTarget {
    /// A position (m, base frame); orientation free.
    Position([f64; 3]),
    /// A position and an orientation (rotation matrix whose columns are the
    /// end effector's axes in the base frame).
    Pose {
        /// Position (m).
        position: [f64; 3],
        /// Orientation.
        rotation: [[f64; 3]; 3],
    },
}

impl IkTarget {
    /// The target position.
    pub fn position(&self) -> [f64; 3] {
        match *self {
            IkTarget::Position(p) | IkTarget::Pose { position: p, .. } => p,
        }
    }
}

/// Whether a solve met its tolerances.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IkStatus {
    /// Within `tol_m` (and `tol_rad`).
    Converged,
    /// Not within tolerance after `max_iter` iterations: the target is out
    /// of reach (or blocked by joint limits); `q` is the closest pose found.
    Unreachable,
}

/// The result of a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// Joint angles (rad), always within the joint limits.
    pub q: [f64; 7],
    /// Converged or not.
    pub status: IkStatus,
    /// Remaining position error (m).
    pub position_error_m: f64,
    /// Remaining orientation error (rad; 0 for position targets).
    pub rotation_error_rad: f64,
    /// Iterations used.
    pub iterations: usize,
}

/// Orientation error `½ Σⱼ aⱼ × dⱼ` between the axes `aⱼ` of `current` and
/// `dⱼ` of `desired` (Luh, Walker & Paul 1980): ≈ the rotation vector for
/// small errors, and zero only at `current = desired` for errors below π.
pub fn rotation_error(current: &[[f64; 3]; 3], desired: &[[f64; 3]; 3]) -> [f64; 3] {
    let mut e = [0.0; 3];
    for j in 0..3 {
        let a = [current[0][j], current[1][j], current[2][j]];
        let d = [desired[0][j], desired[1][j], desired[2][j]];
        let c = cross(a, d);
        for k in 0..3 {
            e[k] += 0.5 * c[k];
        }
    }
    e
}

/// The rotation angle between two orientations (rad, in [0, π]).
pub fn rotation_angle(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> f64 {
    // trace(aᵀ b) = 1 + 2 cos θ
    let tr: f64 = (0..3).map(|i| (0..3).map(|k| a[k][i] * b[k][i]).sum::<f64>()).sum();
    ((tr - 1.0) / 2.0).clamp(-1.0, 1.0).acos()
}

fn errors(pose: &Pose, target: &IkTarget) -> ([f64; 3], Option<[f64; 3]>) {
    let p = target.position();
    let ep = [p[0] - pose.pos[0], p[1] - pose.pos[1], p[2] - pose.pos[2]];
    match target {
        IkTarget::Position(_) => (ep, None),
        IkTarget::Pose { rotation, .. } => (ep, Some(rotation_error(&pose.rot, rotation))),
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Solves for `target` from `seed` (clamped into the limits first).
///
/// Deterministic; never panics. Seeding with the previous sample's solution
/// keeps a sampled path continuous in joint space.
///
/// ```
/// use alfd_worlds::skill::baxter::{BaxterArm, NEUTRAL, dist};
/// use alfd_worlds::skill::ik::{IkParams, IkStatus, IkTarget, solve};
/// let arm = BaxterArm::default();
/// let target = [0.65, -0.45, 0.05];
/// let s = solve(&arm, &IkTarget::Position(target), &NEUTRAL, &IkParams::default());
/// assert_eq!(s.status, IkStatus::Converged);
/// assert!(dist(arm.fk(&s.q).pos, target) < 1e-3);
/// let far = solve(&arm, &IkTarget::Position([3.0, 0.0, 0.0]), &NEUTRAL, &IkParams::default());
/// assert_eq!(far.status, IkStatus::Unreachable);
/// ```
pub fn solve(arm: &BaxterArm, target: &IkTarget, seed: &[f64; 7], params: &IkParams) -> IkSolution {
    let mut q = arm.clamp(seed);
    let (lo, hi) = (*arm.lower(), *arm.upper());
    let mut frozen = [false; 7];
    let mut best: Option<IkSolution> = None;
    let w = params.rot_weight_m;
    let lambda2 = params.damping * params.damping;

    for it in 0..=params.max_iter {
        let (pose, jac) = arm.jacobian(&q);
        let (ep, er) = errors(&pose, target);
        let (pe, re) = (norm(&ep), er.map_or(0.0, |e| norm(&e)));
        let score = pe + w * re;
        let sol = IkSolution {
            q,
            status: IkStatus::Unreachable,
            position_error_m: pe,
            rotation_error_rad: re,
            iterations: it,
        };
        if best.as_ref().is_none_or(|b| score < b.position_error_m + w * b.rotation_error_rad) {
            best = Some(sol);
        }
        if pe <= params.tol_m && re <= params.tol_rad {
            return IkSolution { status: IkStatus::Converged, ..sol };
        }
        if it == params.max_iter {
            break;
        }
        // Task rows: 3 for a position, 6 for a pose (orientation rows weighted).
        let m = if er.is_some() { 6 } else { 3 };
        let e: Vec<f64> = match er {
            Some(r) => vec![ep[0], ep[1], ep[2], w * r[0], w * r[1], w * r[2]],
            None => ep.to_vec(),
        };
        let row_w = |r: usize| if r >= 3 { w } else { 1.0 };
        let jm = Mat::<f64>::from_fn(m, 7, |r, c| if frozen[c] { 0.0 } else { row_w(r) * jac[r][c] });
        let jjt = Mat::<f64>::from_fn(m, m, |a, b| {
            (0..7).map(|c| jm[(a, c)] * jm[(b, c)]).sum::<f64>() + if a == b { lambda2 } else { 0.0 }
        });
        // J Jᵀ + λ² I is symmetric positive definite for λ > 0.
        let Ok(llt) = jjt.llt(faer::Side::Lower) else { break };
        let rhs = Mat::<f64>::from_fn(m, 1, |r, _| e[r]);
        let y = llt.solve(&rhs);
        let mut dq: [f64; 7] = std::array::from_fn(|c| (0..m).map(|r| jm[(r, c)] * y[(r, 0)]).sum());

        // Null-space push out of the limit bands: z, projected by I − J⁺J
        // with the damped pseudo-inverse J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹.
        if params.limit_gain > 0.0 && params.limit_margin_rad > 0.0 {
            let mg = params.limit_margin_rad;
            let z: [f64; 7] = std::array::from_fn(|c| {
                if frozen[c] {
                    0.0
                } else if q[c] < lo[c] + mg {
                    params.limit_gain * (lo[c] + mg - q[c])
                } else if q[c] > hi[c] - mg {
                    -params.limit_gain * (q[c] - (hi[c] - mg))
                } else {
                    0.0
                }
            });
            if z.iter().any(|&v| v != 0.0) {
                let jz = Mat::<f64>::from_fn(m, 1, |r, _| (0..7).map(|c| jm[(r, c)] * z[c]).sum());
                let u = llt.solve(&jz);
                for c in 0..7 {
                    dq[c] += z[c] - (0..m).map(|r| jm[(r, c)] * u[(r, 0)]).sum::<f64>();
                }
            }
        }

        let step = dq.iter().fold(0.0_f64, |a, &b| a.max(b.abs()));
        if !step.is_finite() {
            break;
        }
        if step > params.max_step_rad {
            let s = params.max_step_rad / step;
            dq.iter_mut().for_each(|v| *v *= s);
        }
        let mut any_frozen = false;
        for c in 0..7 {
            let next = q[c] + dq[c];
            // A joint pushed past a limit stops there and sits out the next step.
            frozen[c] = (next < lo[c] && q[c] <= lo[c] + 1e-12) || (next > hi[c] && q[c] >= hi[c] - 1e-12);
            any_frozen |= frozen[c];
            q[c] = next.clamp(lo[c], hi[c]);
        }
        if any_frozen && frozen.iter().all(|&f| f) {
            frozen = [false; 7];
        }
    }
    best.expect("the loop records at least iteration 0")
}

#[cfg(test)]
mod tests {
    use super::super::baxter::{EndEffector, NEUTRAL, dist, rpy_matrix};
    use super::*;
    use rand::{Rng, SeedableRng};

    fn down() -> [[f64; 3]; 3] {
        rpy_matrix([std::f64::consts::PI, 0.0, 0.0])
    }

    #[test]
    fn round_trip_position_targets_from_random_reachable_poses() {
        let arm = BaxterArm::default();
        let p = IkParams::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut converged = 0;
        for _ in 0..40 {
            // A reachable target: FK of random joints in the inner 60 % of the ranges.
            let q: [f64; 7] = std::array::from_fn(|i| {
                let (l, h) = (arm.lower()[i], arm.upper()[i]);
                let mid = 0.5 * (l + h);
                mid + 0.3 * (h - l) * rng.gen_range(-1.0..1.0)
            });
            let target = arm.fk(&q).pos;
            // Seed near the answer, as a trajectory's previous sample would be.
            let seed: [f64; 7] = std::array::from_fn(|i| q[i] + rng.gen_range(-0.2..0.2));
            let s = solve(&arm, &IkTarget::Position(target), &seed, &p);
            assert!(arm.within_limits(&s.q));
            if s.status == IkStatus::Converged {
                converged += 1;
                assert!(dist(arm.fk(&s.q).pos, target) < 1e-3);
            }
        }
        assert!(converged >= 38, "{converged}/40 converged");
    }

    #[test]
    fn round_trip_pose_targets_in_the_workspace() {
        let arm = BaxterArm::default();
        let p = IkParams::default();
        let mut seed = NEUTRAL;
        for target in [[0.65, -0.45, 0.05], [0.75, -0.30, -0.10], [0.60, -0.60, -0.15], [0.80, -0.55, 0.10]] {
            let t = IkTarget::Pose { position: target, rotation: down() };
            let s = solve(&arm, &t, &seed, &p);
            assert_eq!(s.status, IkStatus::Converged, "{target:?}: {s:?}");
            let pose = arm.fk(&s.q);
            assert!(dist(pose.pos, target) < 1e-3);
            assert!(rotation_angle(&pose.rot, &down()) < 2e-3);
            seed = s.q;
        }
    }

    #[test]
    fn solutions_respect_joint_limits_even_when_pulled_outside() {
        let arm = BaxterArm::right(EndEffector::Hand);
        let p = IkParams::default();
        // Seed far outside the limits, target behind the robot.
        let s = solve(&arm, &IkTarget::Position([-0.4, -0.6, 0.2]), &[5.0, -5.0, 5.0, -5.0, 5.0, -5.0, 5.0], &p);
        assert!(arm.within_limits(&s.q), "{:?}", s.q);
    }

    #[test]
    fn unreachable_target_returns_status_not_panic() {
        let arm = BaxterArm::default();
        let p = IkParams { max_iter: 100, ..IkParams::default() };
        let s = solve(&arm, &IkTarget::Position([3.0, -1.0, 0.5]), &NEUTRAL, &p);
        assert_eq!(s.status, IkStatus::Unreachable);
        assert!(s.position_error_m > 1.0);
        assert!(arm.within_limits(&s.q));
        let nan = solve(&arm, &IkTarget::Position([f64::NAN, 0.0, 0.0]), &NEUTRAL, &p);
        assert_eq!(nan.status, IkStatus::Unreachable);
    }

    #[test]
    fn rejects_bad_params() {
        assert!(IkParams { damping: 0.0, ..IkParams::default() }.validate("ik").is_err());
        assert!(IkParams { tol_m: f64::NAN, ..IkParams::default() }.validate("ik").is_err());
        let e = IkParams { max_iter: 0, ..IkParams::default() }.validate("ik").unwrap_err();
        assert_eq!(e.field, "ik.max_iter");
    }
}
