//! The torso IMU's tilt as an observation of the link-side joint angles (not in the thesis).
//!
//! The thesis's filter (Section 8.3) observes only the motor side: encoder angle and rate,
//! theta_m = G theta + theta_delta. A static gear torsion theta_delta is then invisible, and a
//! gear ten times softer than the model (Section 8.4's K_g / 10) lets the stance leg sag by
//! degrees the filter cannot see (docs/control.md, "Why gear-stiff-div10 falls"). The Xsens on
//! the torso sees the sag: with the stance sole flat on the ground, the direction of gravity in
//! the torso frame is a function of the stance leg's and the waist's link angles alone,
//!
//!   u(theta) = R_torso(theta)^T e_z,
//!
//! where R_torso is the torso's orientation in the kinematic tree rooted at the stance toe
//! (Tables 5.2-5.3) with the sole level. The IMU's roll phi and pitch psi (Z-Y-X, as the Xsens
//! reports them) give the same vector, u = (-sin psi, sin phi cos psi, cos phi cos psi),
//! whatever the yaw, so the yaw (which the foot's heading would need) is not used. Its x and y
//! components are the two observations; [`TiltObservation::linearise`] gives their value and
//! their derivatives with respect to the filter's angle states at the estimate, for
//! [`super::Ukf::update_linearised`].

use crate::dynamics::control_model::{ACTUATED_COUNT as N, Actuated, to_joints};
use crate::kinematics::{KinematicsData, Root, forward_kinematics};
use crate::math::Pose;
use crate::model::{LINK_TORSO, RobotModel};
use alloc::vec::Vec;
use glam::DVec3;

/// Step of the finite differences of the Jacobian [rad].
const DIFFERENCE_STEP_RAD: f64 = 1e-6;

/// Derivatives below this are left out of the rows (the swing leg's and the arms' joints).
const NEGLIGIBLE: f64 = 1e-9;

/// The gravity direction in the torso frame as the IMU measures it, from its Z-Y-X roll and
/// pitch [rad]: (x, y) of R^T e_z.
pub fn measured_up(roll_rad: f64, pitch_rad: f64) -> [f64; 2] {
    [
        -libm::sin(pitch_rad),
        libm::sin(roll_rad) * libm::cos(pitch_rad),
    ]
}

/// What the tilt observation needs besides the angles: the model and a kinematics buffer.
#[derive(Clone, Debug)]
pub struct TiltObservation {
    model: RobotModel,
    kin: KinematicsData,
}

/// The observation linearised at one estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct Linearised {
    /// u_x, u_y predicted from the angles.
    pub predicted: [f64; 2],
    /// d u_x / d theta_a and d u_y / d theta_a, as (actuated joint, coefficient) lists.
    pub rows: [Vec<(usize, f64)>; 2],
}

impl TiltObservation {
    /// For `model`.
    pub fn new(model: &RobotModel) -> Self {
        Self {
            model: model.clone(),
            kin: KinematicsData::default(),
        }
    }

    /// u(theta), (x, y), standing on `stance` (its sole level; the toes at zero).
    pub fn predict(&mut self, q: &Actuated, stance: Root) -> [f64; 2] {
        let full = to_joints(q);
        forward_kinematics(
            &self.model,
            self.model.tree(stance),
            &Pose::IDENTITY,
            &full,
            &mut self.kin,
        );
        let up = self.kin.link_rotation[LINK_TORSO].transpose() * DVec3::Z;
        [up.x, up.y]
    }

    /// u at `q` and its Jacobian by forward differences.
    pub fn linearise(&mut self, q: &Actuated, stance: Root) -> Linearised {
        let predicted = self.predict(q, stance);
        let mut rows = [Vec::new(), Vec::new()];
        for a in 0..N {
            let mut qa = *q;
            qa[a] += DIFFERENCE_STEP_RAD;
            let moved = self.predict(&qa, stance);
            for (row, (m, p)) in rows.iter_mut().zip(moved.iter().zip(predicted)) {
                let d = (m - p) / DIFFERENCE_STEP_RAD;
                if d.abs() > NEGLIGIBLE {
                    row.push((a, d));
                }
            }
        }
        Linearised { predicted, rows }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> RobotModel {
        RobotModel::thesis()
    }

    #[test]
    fn zero_pose_is_upright_and_the_imu_formula_matches_a_rotation() {
        let mut t = TiltObservation::new(&model());
        for root in [Root::RightFoot, Root::LeftFoot] {
            let u = t.predict(&[0.0; N], root);
            assert!(u[0].abs() < 1e-12 && u[1].abs() < 1e-12, "{u:?}");
        }
        // R = Rz(yaw) Ry(pitch) Rx(roll): its third row is what measured_up gives, for any yaw.
        let (roll, pitch) = (0.2, -0.3);
        for yaw in [0.0, 1.0, -2.5] {
            let r = glam::DMat3::from_rotation_z(yaw)
                * glam::DMat3::from_rotation_y(pitch)
                * glam::DMat3::from_rotation_x(roll);
            let up = r.transpose() * DVec3::Z;
            let m = measured_up(roll, pitch);
            assert!((up.x - m[0]).abs() < 1e-12 && (up.y - m[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn only_the_stance_chain_moves_the_tilt_and_the_jacobian_agrees_with_a_central_difference() {
        let m = model();
        let mut t = TiltObservation::new(&m);
        let q: Actuated = core::array::from_fn(|a| 0.05 * ((a as f64) * 0.7).sin());
        for root in [Root::RightFoot, Root::LeftFoot] {
            let lin = t.linearise(&q, root);
            let used: Vec<usize> = lin.rows.iter().flatten().map(|(a, _)| *a).collect();
            // The stance leg's six joints and at most the waist: never the other leg's or an arm.
            assert!(used.len() >= 6, "{used:?}");
            for (row, k) in lin.rows.iter().zip(0..2) {
                for &(a, d) in row {
                    let h = 1e-5;
                    let (mut qp, mut qm) = (q, q);
                    qp[a] += h;
                    qm[a] -= h;
                    let c = (t.predict(&qp, root)[k] - t.predict(&qm, root)[k]) / (2.0 * h);
                    assert!((c - d).abs() < 1e-5, "joint {a}, row {k}: {d} against {c}");
                }
            }
            // A joint left out really does not move the torso.
            for a in (0..N).filter(|a| !used.contains(a)) {
                let mut qa = q;
                qa[a] += 0.1;
                let u0 = t.predict(&q, root);
                let u1 = t.predict(&qa, root);
                assert!((u0[0] - u1[0]).abs() < 1e-9 && (u0[1] - u1[1]).abs() < 1e-9);
            }
        }
    }
}
