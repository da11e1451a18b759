//! Inverse kinematics, Section 5.5: Pieper's closed form for the legs (Eq. 5.40-5.58), and the
//! torso and arm angles.
//!
//! Each leg is solved from its foot up to the pelvis. For the stance leg this is Eq. (5.40)-(5.55)
//! (foot fixed, hip pose wanted); for the swing leg it is Eq. (5.56)-(5.58) (the thesis turns the
//! chain around and solves from the foot): one solver serves both, given the pose of the foot and
//! of the pelvis in one frame. Three steps, as in the thesis:
//!
//! 1. the knee from the ankle-hip distance, Eq. (5.44)-(5.46);
//! 2. ankle pitch from the hip's x in the foot frame (5.48), then ankle roll from y, z (5.49);
//! 3. the hip's y-x-z angles from the remaining rotation, Eq. (5.50)-(5.55).
//!
//! The thesis drops the 3 mm x-offset of a_7 (and a_9) so that the three hip axes meet. We keep
//! it: the hip pitch point then depends slightly on the hip yaw angle, and a fixed-point
//! iteration on that one angle converges by a factor of about 0.003/0.7 per pass, so the
//! solution inverts the forward kinematics to 1e-12 instead of being 3 mm off. Inside the
//! iteration only square roots are used; the angles are taken once at the end.

use crate::kinematics::{JointCosSin, JointVector};
use crate::math::{Axis, Pose};
use crate::model::{JOINT_WAIST_YAW, NUM_JOINTS, RobotModel};
use core::fmt;
use glam::{DMat3, DVec3};

/// Which leg.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Leg {
    /// Right leg, joints 2-7.
    Right,
    /// Left leg, joints 8-13.
    Left,
}

/// Why a posture has no joint angles. The trajectory search reports these as its validity
/// conditions: reach (V_l) and joint limits (V_a).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IkError {
    /// The hip is too far from (or too close to) the ankle for the knee.
    Unreachable {
        /// The leg.
        leg: Leg,
        /// Ankle-hip distance asked for [m].
        distance_m: f64,
        /// Shortest reachable distance [m].
        min_m: f64,
        /// Longest reachable distance (straight knee) [m].
        max_m: f64,
    },
    /// The ankle pitch cannot bring the hip over the foot at the asked x offset.
    AnkleOutOfReach {
        /// The leg.
        leg: Leg,
    },
    /// Hip roll at +-90 deg: yaw and pitch are not separable.
    Singular {
        /// The leg.
        leg: Leg,
    },
    /// The hip-yaw iteration did not settle (a non-finite input).
    NoConvergence {
        /// The leg.
        leg: Leg,
    },
    /// A solved angle lies outside its (tightened) limit.
    JointLimit {
        /// Thesis joint number, 1-19.
        joint: usize,
        /// The solved angle [rad].
        angle_rad: f64,
        /// Lower limit used [rad].
        lower_rad: f64,
        /// Upper limit used [rad].
        upper_rad: f64,
    },
    /// An input pose holds NaN or infinity.
    NonFinite,
}

impl fmt::Display for IkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IkError::Unreachable {
                leg,
                distance_m,
                min_m,
                max_m,
            } => write!(
                f,
                "{leg:?} leg cannot reach: ankle-hip distance {distance_m:.4} m outside [{min_m:.4}, {max_m:.4}] m"
            ),
            IkError::AnkleOutOfReach { leg } => {
                write!(f, "{leg:?} ankle pitch cannot place the hip")
            }
            IkError::Singular { leg } => write!(f, "{leg:?} hip roll at +-90 deg (singular)"),
            IkError::NoConvergence { leg } => {
                write!(f, "{leg:?} leg: hip yaw iteration did not converge")
            }
            IkError::JointLimit {
                joint,
                angle_rad,
                lower_rad,
                upper_rad,
            } => write!(
                f,
                "joint {joint} at {:.2} deg outside [{:.2}, {:.2}] deg",
                angle_rad.to_degrees(),
                lower_rad.to_degrees(),
                upper_rad.to_degrees()
            ),
            IkError::NonFinite => write!(f, "target pose is not finite"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for IkError {}

/// A leg's six angles (foot to hip) and their (cos, sin).
type LegSolution = ([f64; 6], [(f64, f64); 6]);

/// The geometry of one leg, walked from the foot up (the right leg's SSP-R direction).
#[derive(Clone, Copy, Debug)]
struct LegChain {
    leg: Leg,
    /// Joint indices, foot to hip: ankle roll, ankle pitch, knee, hip pitch, hip roll, hip yaw.
    joints: [usize; 6],
    /// +1: angles as in the thesis (right leg); -1: the chain is walked backwards (left leg).
    sign: f64,
    toe_to_ankle: DVec3,
    ankle_to_knee: DVec3,
    knee_to_hip: DVec3,
    hip_to_yaw: DVec3,
    yaw_to_pelvis_centre: DVec3,
    /// Middle of each joint's range in the walking direction, as (cos, sin): picks the branch.
    knee_mid: (f64, f64),
    ankle_pitch_mid: (f64, f64),
}

/// Leg, torso and arm inverse kinematics for one model.
#[derive(Clone, Debug)]
pub struct PostureIk {
    legs: [LegChain; 2],
    lower: [f64; NUM_JOINTS],
    upper: [f64; NUM_JOINTS],
}

/// What the posture should be: foot and pelvis poses in one world frame, torso orientation, arms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PostureTarget {
    /// Right foot: origin at the right toe joint, orientation of the foot (link 2).
    pub right_foot: Pose,
    /// Left foot: origin at the left toe joint, orientation of the foot (link 14).
    pub left_foot: Pose,
    /// Pelvis: origin at the pelvis centre (waist yaw joint), orientation of the pelvis.
    pub pelvis: Pose,
    /// Orientation of the torso (link 18) in the world.
    pub torso_rotation: DMat3,
    /// Arm pitch angles theta_18, theta_19 relative to the torso [rad] (Table 7.1 gives them as
    /// joint angles).
    pub arm_pitch_rad: [f64; 2],
}

/// A geometry the closed form does not cover.
#[derive(Clone, Debug, PartialEq)]
pub struct UnsupportedGeometry(pub &'static str);

impl fmt::Display for UnsupportedGeometry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "closed-form IK needs {}", self.0)
    }
}

fn mid_cs(lo: f64, hi: f64, sign: f64) -> (f64, f64) {
    let (s, c) = libm::sincos(sign * 0.5 * (lo + hi));
    (c, s)
}

impl LegChain {
    fn new(model: &RobotModel, leg: Leg) -> Result<Self, UnsupportedGeometry> {
        let (joints, toe, sign) = match leg {
            Leg::Right => ([1, 2, 3, 4, 5, 6], 0, 1.0),
            Leg::Left => ([12, 11, 10, 9, 8, 7], 13, -1.0),
        };
        let axes = joints.map(|j| model.joint_axis[j]);
        if axes != [Axis::X, Axis::Y, Axis::Y, Axis::Y, Axis::X, Axis::Z] {
            return Err(UnsupportedGeometry(
                "leg axes x, y, y, y, x, z from ankle to hip",
            ));
        }
        let z = |j: usize| model.joint_zero_m[j];
        let near = |a: DVec3, b: DVec3| a.distance(b) < 1e-12;
        if !near(z(joints[0]), z(joints[1])) || !near(z(joints[3]), z(joints[4])) {
            return Err(UnsupportedGeometry(
                "coincident ankle roll/pitch and hip pitch/roll axes",
            ));
        }
        let (kl, ku) = (model.lower_rad[joints[2]], model.upper_rad[joints[2]]);
        let (al, au) = (model.lower_rad[joints[1]], model.upper_rad[joints[1]]);
        Ok(Self {
            leg,
            joints,
            sign,
            toe_to_ankle: z(joints[0]) - z(toe),
            ankle_to_knee: z(joints[2]) - z(joints[1]),
            knee_to_hip: z(joints[3]) - z(joints[2]),
            hip_to_yaw: z(joints[5]) - z(joints[4]),
            yaw_to_pelvis_centre: z(JOINT_WAIST_YAW) - z(joints[5]),
            knee_mid: mid_cs(kl, ku, sign),
            ankle_pitch_mid: mid_cs(al, au, sign),
        })
    }

    /// Solves (cos, sin) of `a c + b s = rhs`; of the two roots, the one nearer `mid`. The
    /// returned excess `|rhs| / hypot(a, b) - 1` is positive when there is no root (the root of
    /// the clamped equation is returned then, so the hip-yaw iteration can still settle).
    fn solve_cs(a: f64, b: f64, rhs: f64, mid: (f64, f64)) -> ((f64, f64), f64) {
        let r = libm::sqrt(a * a + b * b);
        let u = rhs / r;
        let excess = u.abs() - 1.0;
        let u = u.clamp(-1.0, 1.0);
        let w = libm::sqrt(1.0 - u * u);
        let (cp, sp) = (a / r, b / r);
        let cand = |w: f64| (cp * u - sp * w, sp * u + cp * w);
        let (c1, c2) = (cand(w), cand(-w));
        let score = |c: (f64, f64)| c.0 * mid.0 + c.1 * mid.1;
        (if score(c1) >= score(c2) { c1 } else { c2 }, excess)
    }

    fn unreachable(&self, distance_m: f64) -> IkError {
        let (a4, a5) = (self.ankle_to_knee, self.knee_to_hip);
        IkError::Unreachable {
            leg: self.leg,
            distance_m,
            min_m: (a4.length() - a5.length()).abs(),
            max_m: (a4 + a5).length(),
        }
    }

    /// Angles phi_2..phi_7 of the chain (thesis angles times `sign`) with their (cos, sin).
    fn solve(&self, foot: &Pose, pelvis: &Pose) -> Result<LegSolution, IkError> {
        let rf_t = foot.rotation.transpose();
        let ankle = foot.translation + foot.rotation * self.toe_to_ankle;
        let yaw_point = pelvis.translation - pelvis.rotation * self.yaw_to_pelvis_centre;

        // Pelvis orientation seen from the foot: Rx(phi2) Ry(phi3+phi4) Ry(phi5) Rx(phi6) Rz(phi7).
        let m = rf_t * pelvis.rotation;
        let (a4, a5, a7) = (self.ankle_to_knee, self.knee_to_hip, self.hip_to_yaw);
        let knee_a = a4.x * a5.x + a4.z * a5.z;
        let knee_b = a4.x * a5.z - a4.z * a5.x;
        let fixed = a4.length_squared() + a5.length_squared();
        // Ankle to hip yaw point in the foot frame; the hip pitch point is a_7 (turned by the
        // current hip yaw) short of it.
        let yaw_from_ankle = rf_t * (yaw_point - ankle);
        let (mut c7, mut s7) = (1.0, 0.0);
        // Last step of the fixed point (sine of the angle moved), for Aitken's extrapolation.
        let mut last_step = 0.0;
        for _ in 0..40 {
            let a7_in_pelvis = DVec3::new(c7 * a7.x + s7 * a7.y, -s7 * a7.x + c7 * a7.y, a7.z);
            let p = yaw_from_ankle - m * a7_in_pelvis;
            // Knee, Eq. (5.44)-(5.46): |a4 + Ry(phi4) a5|^2 = |p|^2.
            let rhs = 0.5 * (p.length_squared() - fixed) - a4.y * a5.y;
            let ((c4, s4), knee_excess) = Self::solve_cs(knee_a, knee_b, rhs, self.knee_mid);
            if !(knee_excess <= 0.1) {
                return Err(self.unreachable(p.length()));
            }
            let f = a4 + DVec3::new(c4 * a5.x + s4 * a5.z, a5.y, -s4 * a5.x + c4 * a5.z);
            // Ankle pitch, Eq. (5.48): p_x = c3 f_x + s3 f_z.
            let ((c3, s3), ankle_excess) = Self::solve_cs(f.x, f.z, p.x, self.ankle_pitch_mid);
            if !(ankle_excess <= 0.1) {
                return Err(IkError::AnkleOutOfReach { leg: self.leg });
            }
            // Ankle roll, Eq. (5.49): (p_y, p_z) is (g_y, g_z) turned by phi2 about x.
            let (gy, gz) = (f.y, -s3 * f.x + c3 * f.z);
            let (c2u, s2u) = (p.y * gy + p.z * gz, p.z * gy - p.y * gz);
            let n2 = libm::sqrt(c2u * c2u + s2u * s2u);
            if !(n2 > 0.0) {
                return Err(IkError::NonFinite);
            }
            let (c2, s2) = (c2u / n2, s2u / n2);
            // Hip, Eq. (5.51): Ry(phi5) Rx(phi6) Rz(phi7) = (Rx(phi2) Ry(phi3+phi4))^T M =: r.
            // Row 2 of r is column 2 of Rx(phi2) Ry(..), i.e. [0, c2, s2], times M: all the
            // iteration needs (Eq. 5.53-5.54).
            let row2 = |col: DVec3| c2 * col.y + s2 * col.z;
            let (r21, r22, r23) = (row2(m.x_axis), row2(m.y_axis), row2(m.z_axis));
            let c6 = libm::sqrt(r21 * r21 + r22 * r22);
            if c6 < 1e-9 {
                return Err(IkError::Singular { leg: self.leg });
            }
            let (c7n, s7n) = (r22 / c6, r21 / c6);
            let step = s7n * c7 - c7n * s7;
            c7 = c7n;
            s7 = s7n;
            // The error left is about 0.004 times the last step: 1e-11 leaves ~1e-13 rad.
            if step.abs() < 1e-11 || (a7.x == 0.0 && a7.y == 0.0) {
                // Settled: now the reach conditions hold exactly or not at all.
                if knee_excess > 1e-12 {
                    return Err(self.unreachable(p.length()));
                }
                if ankle_excess > 1e-12 {
                    return Err(IkError::AnkleOutOfReach { leg: self.leg });
                }
                // Eq. (5.55): r13 = s5 c6, r33 = c5 c6, with r = Ry(phi34)^T Rx(phi2)^T M.
                let (c34, s34) = (c3 * c4 - s3 * s4, s3 * c4 + c3 * s4);
                let leg_rot = crate::math::post_rotate(
                    &crate::math::rotation_cs(Axis::X, c2, s2),
                    Axis::Y,
                    c34,
                    s34,
                );
                let (lx, lz) = (leg_rot.x_axis, leg_rot.z_axis);
                let (r13, r33) = (lx.dot(m.z_axis), lz.dot(m.z_axis));
                let angles = [
                    libm::atan2(s2, c2),
                    libm::atan2(s3, c3),
                    libm::atan2(s4, c4),
                    libm::atan2(r13, r33),
                    libm::atan2(-r23, c6),
                    libm::atan2(s7, c7),
                ];
                let cs = [
                    (c2, s2),
                    (c3, s3),
                    (c4, s4),
                    (r33 / c6, r13 / c6),
                    (c6, -r23),
                    (c7, s7),
                ];
                return Ok((angles, cs));
            }
            // The steps shrink by a nearly constant ratio: jump to the limit of the geometric
            // series (Aitken), then let the next plain step check it.
            let ratio = step / last_step;
            if last_step != 0.0 && ratio.abs() < 0.5 {
                let delta = step * ratio / (1.0 - ratio);
                let (sd, cd) = libm::sincos(delta);
                (c7, s7) = (c7 * cd - s7 * sd, s7 * cd + c7 * sd);
                last_step = 0.0;
            } else {
                last_step = step;
            }
        }
        Err(IkError::NoConvergence { leg: self.leg })
    }
}

fn pose_is_finite(p: &Pose) -> bool {
    p.translation.is_finite() && p.rotation.is_finite()
}

impl PostureIk {
    /// Prepares the solver for `model`'s geometry.
    pub fn new(model: &RobotModel) -> Result<Self, UnsupportedGeometry> {
        Ok(Self {
            legs: [
                LegChain::new(model, Leg::Right)?,
                LegChain::new(model, Leg::Left)?,
            ],
            lower: model.lower_rad,
            upper: model.upper_rad,
        })
    }

    /// Angles of one leg's six actuated joints, written into `q` (thesis order); the toe stays.
    pub fn solve_leg(
        &self,
        leg: Leg,
        foot: &Pose,
        pelvis: &Pose,
        q: &mut JointVector,
    ) -> Result<(), IkError> {
        let mut cs = [(1.0, 0.0); NUM_JOINTS];
        self.solve_leg_cs(leg, foot, pelvis, q, &mut cs)
    }

    /// [`PostureIk::solve_leg`], also writing (cos, sin) of each angle into `cs`.
    pub fn solve_leg_cs(
        &self,
        leg: Leg,
        foot: &Pose,
        pelvis: &Pose,
        q: &mut JointVector,
        cs: &mut JointCosSin,
    ) -> Result<(), IkError> {
        if !pose_is_finite(foot) || !pose_is_finite(pelvis) {
            return Err(IkError::NonFinite);
        }
        let chain = &self.legs[leg as usize];
        let (phi, phi_cs) = chain.solve(foot, pelvis)?;
        for (k, j) in chain.joints.iter().enumerate() {
            q[*j] = chain.sign * phi[k];
            cs[*j] = (phi_cs[k].0, chain.sign * phi_cs[k].1);
        }
        Ok(())
    }

    /// Both legs (toes flat: theta_1 = theta_14 = 0).
    pub fn solve_legs(
        &self,
        right_foot: &Pose,
        left_foot: &Pose,
        pelvis: &Pose,
        q: &mut JointVector,
    ) -> Result<(), IkError> {
        q[0] = 0.0;
        q[13] = 0.0;
        self.solve_leg(Leg::Right, right_foot, pelvis, q)?;
        self.solve_leg(Leg::Left, left_foot, pelvis, q)
    }

    /// Waist yaw, pitch, roll (theta_15..17) for a torso orientation: the torso is the pelvis
    /// turned by Rz(theta_15) Ry(theta_16) Rx(theta_17).
    pub fn solve_torso(pelvis_rotation: &DMat3, torso_rotation: &DMat3) -> [f64; 3] {
        let [(yc, ys), (pc, ps), (rc, rs)] = Self::torso_cs(pelvis_rotation, torso_rotation);
        [
            libm::atan2(ys, yc),
            libm::atan2(ps, pc),
            libm::atan2(rs, rc),
        ]
    }

    /// (cos, sin) of waist yaw, pitch, roll, unnormalised (atan2 takes them as they are).
    fn torso_cs(pelvis_rotation: &DMat3, torso_rotation: &DMat3) -> [(f64, f64); 3] {
        let r = pelvis_rotation.transpose() * *torso_rotation;
        let (r11, r21, r31) = (r.x_axis.x, r.x_axis.y, r.x_axis.z);
        let (r32, r33) = (r.y_axis.z, r.z_axis.z);
        [
            (r11, r21),
            (libm::sqrt(r32 * r32 + r33 * r33), -r31),
            (r33, r32),
        ]
    }

    /// The whole posture: legs, torso, arms; toes flat.
    pub fn solve(&self, target: &PostureTarget) -> Result<JointVector, IkError> {
        self.solve_cs(target).map(|(q, _)| q)
    }

    /// [`PostureIk::solve`] with (cos, sin) of every angle, for [`crate::kinematics::forward_kinematics_cs`].
    pub fn solve_cs(&self, target: &PostureTarget) -> Result<(JointVector, JointCosSin), IkError> {
        if !target.torso_rotation.is_finite() || !target.arm_pitch_rad.iter().all(|a| a.is_finite())
        {
            return Err(IkError::NonFinite);
        }
        let mut q = [0.0; NUM_JOINTS];
        let mut cs = [(1.0, 0.0); NUM_JOINTS];
        self.solve_leg_cs(
            Leg::Right,
            &target.right_foot,
            &target.pelvis,
            &mut q,
            &mut cs,
        )?;
        self.solve_leg_cs(
            Leg::Left,
            &target.left_foot,
            &target.pelvis,
            &mut q,
            &mut cs,
        )?;
        let torso = Self::torso_cs(&target.pelvis.rotation, &target.torso_rotation);
        for (k, (c, s)) in torso.into_iter().enumerate() {
            q[14 + k] = libm::atan2(s, c);
            let n = libm::sqrt(c * c + s * s);
            cs[14 + k] = (c / n, s / n);
        }
        for (k, a) in target.arm_pitch_rad.into_iter().enumerate() {
            q[17 + k] = a;
            let (s, c) = crate::math::sin_cos(a);
            cs[17 + k] = (c, s);
        }
        Ok((q, cs))
    }

    /// Checks every angle against its limit tightened by `margin_rad` (Section 7.4: 2 deg);
    /// the first violation, in joint order, is the error.
    pub fn check_limits(&self, q: &JointVector, margin_rad: f64) -> Result<(), IkError> {
        for j in 0..NUM_JOINTS {
            let (lo, hi) = (self.lower[j] + margin_rad, self.upper[j] - margin_rad);
            if !(q[j] >= lo && q[j] <= hi) {
                return Err(IkError::JointLimit {
                    joint: j + 1,
                    angle_rad: q[j],
                    lower_rad: lo,
                    upper_rad: hi,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
