//! Baxter's right arm: the published kinematic chain, forward kinematics and
//! the geometric Jacobian.
//!
//! # Source
//! Rethink Robotics, `baxter_common` repository, package `baxter_description`
//! (BSD): `urdf/baxter.urdf` (generated from `baxter.urdf.xacro`) and
//! `urdf/baxter_base/baxter_base.xacro`; both give the same joint origins,
//! axes and position limits for the right arm (they differ only in effort
//! and velocity limits, which we do not use). Values are copied as numbers,
//! with the URDF's own rounding (`1.57079632679`, `-0.7854`). The chain's
//! joints are bundled verbatim in `worlds/testdata/baxter/baxter_right_arm.urdf`
//! (from commit `e380eea`), and a test parses that file and checks this
//! module's forward kinematics against it (1e-9 m).
//!
//! # Frame chain
//! `base` →(`torso_t0`, fixed, identity) `torso`
//! →(`right_torso_arm_mount`, fixed) `right_arm_mount`
//! →(`right_s0`) `right_upper_shoulder` →(`right_s1`) `right_lower_shoulder`
//! →(`right_e0`) `right_upper_elbow` →(`right_e1`) `right_lower_elbow`
//! →(`right_w0`) `right_upper_forearm` →(`right_w1`) `right_lower_forearm`
//! →(`right_w2`) `right_wrist` →(`right_hand`, fixed) `right_hand`
//! →(`right_gripper_base`, fixed, identity) `right_gripper_base`
//! →(`right_endpoint`, fixed, `baxter.urdf` only) `right_gripper`.
//!
//! Every joint's transform is `T(origin xyz) · R(origin rpy) · Rz(q)`: the
//! URDF's `rpy` is the fixed-axis roll–pitch–yaw `Rz(yaw)·Ry(pitch)·Rx(roll)`,
//! and every revolute joint of the arm turns about its own `z` axis
//! (`<axis xyz="0 0 1"/>`).
//!
//! | joint | origin xyz (m) | origin rpy (rad) | lower | upper |
//! |---|---|---|---|---|
//! | right_torso_arm_mount | 0.024645 −0.219645 0.118588 | 0 0 −0.7854 | fixed | |
//! | right_s0 | 0.055695 0 0.011038 | 0 0 0 | −1.70167993878 | 1.70167993878 |
//! | right_s1 | 0.069 0 0.27035 | −π/2 0 0 | −2.147 | 1.047 |
//! | right_e0 | 0.102 0 0 | π/2 0 π/2 | −3.05417993878 | 3.05417993878 |
//! | right_e1 | 0.069 0 0.26242 | −π/2 −π/2 0 | −0.05 | 2.618 |
//! | right_w0 | 0.10359 0 0 | π/2 0 π/2 | −3.059 | 3.059 |
//! | right_w1 | 0.01 0 0.2707 | −π/2 −π/2 0 | −1.57079632679 | 2.094 |
//! | right_w2 | 0.115975 0 0 | π/2 0 π/2 | −3.059 | 3.059 |
//! | right_hand | 0 0 0.11355 | 0 0 0 | fixed | |
//! | right_gripper_base | 0 0 0 | 0 0 0 | fixed | |
//! | right_endpoint (→ right_gripper) | 0 0 0.025 | 0 0 0 | fixed | |
//!
//! The end effector is the `right_gripper` frame by default (the URDF's
//! endpoint, 2.5 cm beyond the hand flange along its `z` axis);
//! [`EndEffector::Hand`] selects the `right_hand` flange instead. All
//! positions are in the `base` frame, in metres. (Until issue 18 alfd put
//! `right_gripper` 5 cm beyond the hand, the number of an older generated
//! `baxter.urdf` that had no `right_gripper_base`; the released URDF says
//! 2.5 cm. A fitted gripper's finger tips, described by
//! `rethink_ee_description`, are further frames alfd does not model.)

use alfd_skill::Kinematics;
use serde::{Deserialize, Serialize};

/// The URDF's rounding of π/2.
#[expect(clippy::approx_constant, reason = "the URDF's own rounding of pi/2, copied as published")]
const HALF_PI: f64 = 1.570_796_326_79;

/// Joint names of Baxter's right arm, in chain order.
pub const JOINT_NAMES: [&str; 7] = ["right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2"];

/// One revolute joint of the published chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSpec {
    /// Joint name.
    pub name: &'static str,
    /// Origin translation in the parent link's frame (m).
    pub xyz: [f64; 3],
    /// Origin rotation, URDF roll–pitch–yaw (rad).
    pub rpy: [f64; 3],
    /// Lower position limit (rad).
    pub lower: f64,
    /// Upper position limit (rad).
    pub upper: f64,
}

/// The fixed `torso → right_arm_mount` origin: `(xyz, rpy)`.
#[expect(clippy::approx_constant, reason = "the URDF's own rounding of -pi/4, copied as published")]
pub const ARM_MOUNT: ([f64; 3], [f64; 3]) = ([0.024645, -0.219645, 0.118588], [0.0, 0.0, -0.7854]);
/// The fixed `right_wrist → right_hand` offset along `z` (m).
pub const HAND_Z: f64 = 0.11355;
/// The fixed `right_hand → right_gripper` offset along `z` (m): the URDF's
/// `right_gripper_base` (identity) then `right_endpoint` (`xyz="0.0 0 0.025"`).
pub const GRIPPER_Z: f64 = 0.025;

/// The seven revolute joints of the right arm (see the module table).
pub const RIGHT_ARM: [JointSpec; 7] = [
    JointSpec {
        name: "right_s0",
        xyz: [0.055695, 0.0, 0.011038],
        rpy: [0.0, 0.0, 0.0],
        lower: -1.701_679_938_78,
        upper: 1.701_679_938_78,
    },
    JointSpec { name: "right_s1", xyz: [0.069, 0.0, 0.27035], rpy: [-HALF_PI, 0.0, 0.0], lower: -2.147, upper: 1.047 },
    JointSpec {
        name: "right_e0",
        xyz: [0.102, 0.0, 0.0],
        rpy: [HALF_PI, 0.0, HALF_PI],
        lower: -3.054_179_938_78,
        upper: 3.054_179_938_78,
    },
    JointSpec {
        name: "right_e1",
        xyz: [0.069, 0.0, 0.26242],
        rpy: [-HALF_PI, -HALF_PI, 0.0],
        lower: -0.05,
        upper: 2.618,
    },
    JointSpec { name: "right_w0", xyz: [0.10359, 0.0, 0.0], rpy: [HALF_PI, 0.0, HALF_PI], lower: -3.059, upper: 3.059 },
    JointSpec {
        name: "right_w1",
        xyz: [0.01, 0.0, 0.2707],
        rpy: [-HALF_PI, -HALF_PI, 0.0],
        lower: -HALF_PI,
        upper: 2.094,
    },
    JointSpec {
        name: "right_w2",
        xyz: [0.115975, 0.0, 0.0],
        rpy: [HALF_PI, 0.0, HALF_PI],
        lower: -3.059,
        upper: 3.059,
    },
];

/// Baxter's "neutral" arm pose (rad): a comfortable start and IK seed.
pub const NEUTRAL: [f64; 7] = [0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0];

/// Which frame is the end effector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndEffector {
    /// `right_gripper`: 2.5 cm beyond the hand flange (the URDF's endpoint).
    #[default]
    Gripper,
    /// `right_hand`: the wrist flange.
    Hand,
}

/// A rigid transform: rotation (row-major 3×3) and translation (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation matrix; its columns are the frame's axes in the parent frame.
    pub rot: [[f64; 3]; 3],
    /// Origin (m).
    pub pos: [f64; 3],
}

impl Pose {
    /// The identity.
    pub const IDENTITY: Pose = Pose { rot: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], pos: [0.0; 3] };

    /// The URDF origin `xyz`, `rpy`.
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
        Pose { rot: rpy_matrix(rpy), pos: xyz }
    }

    /// `self · other`.
    pub fn compose(&self, other: &Pose) -> Pose {
        let a = &self.rot;
        let b = &other.rot;
        let rot =
            std::array::from_fn(|i| std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j]));
        let p = other.pos;
        let pos = std::array::from_fn(|i| a[i][0] * p[0] + a[i][1] * p[1] + a[i][2] * p[2] + self.pos[i]);
        Pose { rot, pos }
    }

    /// Column `j` of the rotation: the frame's `x`, `y` or `z` axis.
    pub fn axis(&self, j: usize) -> [f64; 3] {
        [self.rot[0][j], self.rot[1][j], self.rot[2][j]]
    }

    /// `self · Rz(q)`: turning a revolute joint about its `z` axis.
    fn rotate_z(&self, q: f64) -> Pose {
        let (s, c) = q.sin_cos();
        let r = &self.rot;
        let rot = std::array::from_fn(|i| [c * r[i][0] + s * r[i][1], -s * r[i][0] + c * r[i][1], r[i][2]]);
        Pose { rot, pos: self.pos }
    }

    /// `self · T(0, 0, dz)`.
    fn translate_z(&self, dz: f64) -> Pose {
        let z = self.axis(2);
        Pose { rot: self.rot, pos: std::array::from_fn(|i| self.pos[i] + dz * z[i]) }
    }
}

/// The URDF roll–pitch–yaw rotation `Rz(y)·Ry(p)·Rx(r)`.
pub fn rpy_matrix([r, p, y]: [f64; 3]) -> [[f64; 3]; 3] {
    let (sr, cr) = r.sin_cos();
    let (sp, cp) = p.sin_cos();
    let (sy, cy) = y.sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

/// Baxter's right arm with a chosen end-effector frame.
#[derive(Debug, Clone)]
pub struct BaxterArm {
    names: Vec<String>,
    mount: Pose,
    origins: [Pose; 7],
    lower: [f64; 7],
    upper: [f64; 7],
    tool_z: f64,
}

impl Default for BaxterArm {
    fn default() -> Self {
        Self::right(EndEffector::Gripper)
    }
}

impl BaxterArm {
    /// The right arm with end effector `ee`.
    pub fn right(ee: EndEffector) -> Self {
        Self {
            names: JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
            mount: Pose::from_xyz_rpy(ARM_MOUNT.0, ARM_MOUNT.1),
            origins: RIGHT_ARM.map(|j| Pose::from_xyz_rpy(j.xyz, j.rpy)),
            lower: RIGHT_ARM.map(|j| j.lower),
            upper: RIGHT_ARM.map(|j| j.upper),
            tool_z: match ee {
                EndEffector::Gripper => HAND_Z + GRIPPER_Z,
                EndEffector::Hand => HAND_Z,
            },
        }
    }

    /// Lower joint limits (rad).
    pub fn lower(&self) -> &[f64; 7] {
        &self.lower
    }
    /// Upper joint limits (rad).
    pub fn upper(&self) -> &[f64; 7] {
        &self.upper
    }
    /// `q` clamped into the joint limits.
    pub fn clamp(&self, q: &[f64; 7]) -> [f64; 7] {
        std::array::from_fn(|i| q[i].clamp(self.lower[i], self.upper[i]))
    }
    /// True when every joint is within its limits.
    pub fn within_limits(&self, q: &[f64; 7]) -> bool {
        (0..7).all(|i| q[i] >= self.lower[i] && q[i] <= self.upper[i])
    }

    /// The frames of the seven joints after their rotation (`right_upper_shoulder`
    /// … `right_wrist`) and, last, the end effector, all in the base frame.
    pub fn frames(&self, q: &[f64; 7]) -> [Pose; 8] {
        let mut out = [Pose::IDENTITY; 8];
        let mut t = self.mount; // base → torso is the identity (torso_t0)
        for i in 0..7 {
            t = t.compose(&self.origins[i]).rotate_z(q[i]);
            out[i] = t;
        }
        out[7] = t.translate_z(self.tool_z);
        out
    }

    /// End-effector pose in the base frame.
    pub fn fk(&self, q: &[f64; 7]) -> Pose {
        self.frames(q)[7]
    }

    /// End-effector pose and the 6×7 geometric Jacobian (rows: linear
    /// velocity x, y, z in m/rad, then angular velocity x, y, z in rad/rad;
    /// all in the base frame). Column `i` is `[zᵢ × (p − oᵢ); zᵢ]` for joint
    /// `i`'s axis `zᵢ` through its origin `oᵢ`.
    pub fn jacobian(&self, q: &[f64; 7]) -> (Pose, [[f64; 7]; 6]) {
        let f = self.frames(q);
        let p = f[7].pos;
        let mut j = [[0.0; 7]; 6];
        for (i, frame) in f.iter().take(7).enumerate() {
            let z = frame.axis(2);
            let r = [p[0] - frame.pos[0], p[1] - frame.pos[1], p[2] - frame.pos[2]];
            let v = cross(z, r);
            for k in 0..3 {
                j[k][i] = v[k];
                j[k + 3][i] = z[k];
            }
        }
        (f[7], j)
    }
}

/// `a × b`.
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Euclidean distance of two points (m).
pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

impl Kinematics for BaxterArm {
    fn joint_names(&self) -> &[String] {
        &self.names
    }
    /// The end-effector position for `q`; a `q` with other than 7 values is
    /// read as far as it goes, missing joints at 0.
    fn forward(&self, q: &[f64]) -> [f64; 3] {
        let q: [f64; 7] = std::array::from_fn(|i| q.get(i).copied().unwrap_or(0.0));
        self.fk(&q).pos
    }
    fn joint_limits(&self) -> Option<Vec<(f64, f64)>> {
        Some((0..7).map(|i| (self.lower[i], self.upper[i])).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4×4 homogeneous matrix, built and multiplied without `Pose`.
    type H = [[f64; 4]; 4];

    fn mul(a: &H, b: &H) -> H {
        let mut c = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                for k in 0..4 {
                    c[i][j] += a[i][k] * b[k][j];
                }
            }
        }
        c
    }
    fn trans(x: f64, y: f64, z: f64) -> H {
        [[1.0, 0.0, 0.0, x], [0.0, 1.0, 0.0, y], [0.0, 0.0, 1.0, z], [0.0, 0.0, 0.0, 1.0]]
    }
    fn rx(a: f64) -> H {
        let (s, c) = a.sin_cos();
        [[1.0, 0.0, 0.0, 0.0], [0.0, c, -s, 0.0], [0.0, s, c, 0.0], [0.0, 0.0, 0.0, 1.0]]
    }
    fn ry(a: f64) -> H {
        let (s, c) = a.sin_cos();
        [[c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]]
    }
    fn rz(a: f64) -> H {
        let (s, c) = a.sin_cos();
        [[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    }
    /// URDF origin: translate, then yaw · pitch · roll about fixed axes.
    fn origin(x: f64, y: f64, z: f64, r: f64, p: f64, yw: f64) -> H {
        mul(&mul(&mul(&trans(x, y, z), &rz(yw)), &ry(p)), &rx(r))
    }

    /// The chain typed in again from the URDF text, independently of
    /// `RIGHT_ARM`, composed as plain 4×4 products.
    #[expect(clippy::approx_constant, reason = "the URDF's own rounding of pi/2 and pi/4")]
    fn reference_fk(q: &[f64; 7], tool: f64) -> [f64; 3] {
        let h = 1.57079632679;
        let joints = [
            origin(0.055695, 0.0, 0.011038, 0.0, 0.0, 0.0),
            origin(0.069, 0.0, 0.27035, -h, 0.0, 0.0),
            origin(0.102, 0.0, 0.0, h, 0.0, h),
            origin(0.069, 0.0, 0.26242, -h, -h, 0.0),
            origin(0.10359, 0.0, 0.0, h, 0.0, h),
            origin(0.01, 0.0, 0.2707, -h, -h, 0.0),
            origin(0.115975, 0.0, 0.0, h, 0.0, h),
        ];
        let mut t = origin(0.024645, -0.219645, 0.118588, 0.0, 0.0, -0.7854);
        for (o, &qi) in joints.iter().zip(q) {
            t = mul(&mul(&t, o), &rz(qi));
        }
        t = mul(&t, &trans(0.0, 0.0, tool));
        [t[0][3], t[1][3], t[2][3]]
    }

    fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
        dist(a, b) < tol
    }

    #[test]
    fn zero_pose_matches_hand_computed_value() {
        // Worked by hand from the URDF at q = 0: the arm points straight out
        // at −45° yaw, at shoulder height; the chain's x offsets add up along
        // (cos 45°, −sin 45°, 0) and the e1/w1 offsets drop it 0.069 + 0.01 m.
        // right_hand = (0.7975, −0.9925, 0.3210), right_gripper 2.5 cm further.
        let arm = BaxterArm::right(EndEffector::Hand);
        assert!(close(arm.fk(&[0.0; 7]).pos, [0.797466, -0.992466, 0.320976], 2e-4), "{:?}", arm.fk(&[0.0; 7]).pos);
        let g = BaxterArm::right(EndEffector::Gripper).fk(&[0.0; 7]).pos;
        assert!(close(g, [0.815144, -1.010144, 0.320976], 2e-4), "{g:?}");
    }

    #[test]
    fn fk_matches_independent_homogeneous_product() {
        let arm = BaxterArm::right(EndEffector::Gripper);
        let poses = [
            [0.0; 7],
            NEUTRAL,
            [0.3, -0.8, 0.5, 1.2, -0.7, 0.9, 1.5],
            [-1.2, 0.6, -2.0, 0.1, 2.5, -1.0, -2.9],
            [1.7, -2.1, 3.0, 2.6, -3.0, 2.0, 3.0],
        ];
        for q in &poses {
            let a = arm.fk(q).pos;
            // right_hand 0.11355 + right_endpoint 0.025, typed from the URDF.
            let b = reference_fk(q, 0.11355 + 0.025);
            assert!(close(a, b, 1e-12), "{q:?}: {a:?} vs {b:?}");
        }
    }

    /// One `<joint>` of a URDF file, as far as forward kinematics needs it.
    struct UrdfJoint {
        name: String,
        kind: String,
        parent: String,
        child: String,
        xyz: [f64; 3],
        rpy: [f64; 3],
        axis: [f64; 3],
        limits: Option<(f64, f64)>,
    }

    /// The value of attribute `key` in the tag text `tag` (`key="value"`).
    fn attr<'a>(tag: &'a str, key: &str) -> Option<&'a str> {
        let pat = format!(" {key}=\"");
        let at = tag.find(&pat)? + pat.len();
        Some(&tag[at..at + tag[at..].find('"')?])
    }

    /// The first `<elem .../>` tag inside `block`.
    fn element<'a>(block: &'a str, elem: &str) -> Option<&'a str> {
        let at = block.find(&format!("<{elem} "))?;
        Some(&block[at..at + block[at..].find('>')?])
    }

    fn three(s: &str) -> [f64; 3] {
        let v: Vec<f64> = s.split_whitespace().map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), 3, "{s}");
        [v[0], v[1], v[2]]
    }

    /// A small URDF reader: every `<joint>` (comments skipped), with the
    /// URDF defaults (origin 0, axis `1 0 0`) where an element is missing.
    fn parse_urdf(text: &str) -> Vec<UrdfJoint> {
        let mut clean = String::new();
        let mut rest = text;
        while let Some(a) = rest.find("<!--") {
            clean.push_str(&rest[..a]);
            rest = &rest[a + rest[a..].find("-->").unwrap() + 3..];
        }
        clean.push_str(rest);
        let mut out = Vec::new();
        let mut rest = clean.as_str();
        while let Some(a) = rest.find("<joint ") {
            let end = a + rest[a..].find("</joint>").unwrap();
            let block = &rest[a..end];
            let head = &block[..block.find('>').unwrap()];
            let origin = element(block, "origin");
            let limit = element(block, "limit");
            out.push(UrdfJoint {
                name: attr(head, "name").unwrap().to_string(),
                kind: attr(head, "type").unwrap().to_string(),
                parent: attr(element(block, "parent").unwrap(), "link").unwrap().to_string(),
                child: attr(element(block, "child").unwrap(), "link").unwrap().to_string(),
                xyz: origin.and_then(|o| attr(o, "xyz")).map_or([0.0; 3], three),
                rpy: origin.and_then(|o| attr(o, "rpy")).map_or([0.0; 3], three),
                axis: element(block, "axis").and_then(|x| attr(x, "xyz")).map_or([1.0, 0.0, 0.0], three),
                limits: limit
                    .map(|l| (attr(l, "lower").unwrap().parse().unwrap(), attr(l, "upper").unwrap().parse().unwrap())),
            });
            rest = &rest[end..];
        }
        out
    }

    /// Rotation by `angle` about the unit `axis` (Rodrigues), as a 4×4.
    fn rot_axis(axis: [f64; 3], angle: f64) -> H {
        let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
        let [x, y, z] = axis.map(|a| a / n);
        let (s, c) = angle.sin_cos();
        let t = 1.0 - c;
        [
            [t * x * x + c, t * x * y - s * z, t * x * z + s * y, 0.0],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x, 0.0],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]
    }

    /// Forward kinematics of `link` from the URDF joints alone: the chain
    /// found by walking child → parent up to `base`, each joint
    /// `T(xyz) · Rz(yaw) Ry(pitch) Rx(roll) · R(axis, q)`, q by joint name.
    fn urdf_fk(joints: &[UrdfJoint], link: &str, q: &[f64; 7]) -> H {
        let mut chain = Vec::new();
        let mut at = link.to_string();
        while at != "base" {
            let j = joints.iter().find(|j| j.child == at).unwrap_or_else(|| panic!("no joint into {at}"));
            chain.push(j);
            at = j.parent.clone();
        }
        let mut t = trans(0.0, 0.0, 0.0);
        for j in chain.iter().rev() {
            let [r, p, y] = j.rpy;
            t = mul(&t, &origin(j.xyz[0], j.xyz[1], j.xyz[2], r, p, y));
            if j.kind == "revolute" {
                let i = JOINT_NAMES.iter().position(|n| *n == j.name).unwrap();
                t = mul(&t, &rot_axis(j.axis, q[i]));
            } else {
                assert_eq!(j.kind, "fixed", "{}", j.name);
            }
        }
        t
    }

    #[test]
    fn fk_matches_the_urdf_file() {
        let text = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/testdata/baxter/baxter_right_arm.urdf"));
        let joints = parse_urdf(text);
        assert_eq!(joints.len(), 12, "torso, mount, 7 revolute, hand, gripper base, endpoint");
        // The limits alfd uses are the file's.
        let arm = BaxterArm::default();
        for (i, name) in JOINT_NAMES.iter().enumerate() {
            let j = joints.iter().find(|j| j.name == *name).unwrap();
            assert_eq!(j.limits, Some((arm.lower()[i], arm.upper()[i])), "{name}");
        }
        let poses = [
            [0.0; 7],
            NEUTRAL,
            [0.3, -0.8, 0.5, 1.2, -0.7, 0.9, 1.5],
            [-1.2, 0.6, -2.0, 0.1, 2.5, -1.0, -2.9],
            [1.7, -2.1, 3.0, 2.6, -3.0, 2.0, 3.0],
            [-0.4, 0.2, 1.1, 0.05, -1.6, 1.9, 0.7],
        ];
        for (link, ee) in [("right_gripper", EndEffector::Gripper), ("right_hand", EndEffector::Hand)] {
            let arm = BaxterArm::right(ee);
            for q in &poses {
                let want = urdf_fk(&joints, link, q);
                let got = arm.fk(q);
                for r in 0..3 {
                    assert!((got.pos[r] - want[r][3]).abs() < 1e-9, "{link} {q:?} pos {r}: {:?} vs {want:?}", got.pos);
                    for (c, (g, w)) in got.rot[r].iter().zip(&want[r]).enumerate() {
                        assert!((g - w).abs() < 1e-9, "{link} {q:?} rot {r}{c}");
                    }
                }
            }
        }
        // right_gripper is the file's 0.025 m past right_hand, along the hand's z axis.
        let (h, g) = (urdf_fk(&joints, "right_hand", &NEUTRAL), urdf_fk(&joints, "right_gripper", &NEUTRAL));
        for (hr, gr) in h.iter().zip(&g).take(3) {
            assert!((gr[3] - hr[3] - 0.025 * hr[2]).abs() < 1e-12);
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let arm = BaxterArm::default();
        let q = [0.3, -0.8, 0.5, 1.2, -0.7, 0.9, 1.5];
        let (_, j) = arm.jacobian(&q);
        let h = 1e-6;
        for i in 0..7 {
            let mut qp = q;
            qp[i] += h;
            let mut qm = q;
            qm[i] -= h;
            let (pp, pm) = (arm.fk(&qp).pos, arm.fk(&qm).pos);
            for k in 0..3 {
                let fd = (pp[k] - pm[k]) / (2.0 * h);
                assert!((fd - j[k][i]).abs() < 1e-6, "joint {i} row {k}: {fd} vs {}", j[k][i]);
            }
        }
    }

    #[test]
    fn limits_are_the_published_ones() {
        let arm = BaxterArm::default();
        assert_eq!(arm.lower()[3], -0.05);
        assert_eq!(arm.upper()[1], 1.047);
        assert_eq!(arm.clamp(&[9.0; 7])[5], 2.094);
        assert!(arm.within_limits(&NEUTRAL));
        assert!(!arm.within_limits(&[0.0, 0.0, 0.0, -0.1, 0.0, 0.0, 0.0]));
        assert_eq!(arm.joint_names()[6], "right_w2");
    }
}
