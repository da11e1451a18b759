//! The independent-joint controller of Appendix E, kept so a user can see why the thesis
//! rejected it: one LQR per joint on a (inverted) pendulum model, Eq. (E.1)-(E.4),
//! I theta_ddot = eta G n k_t i + m g l theta - mu theta_dot, designed with the other joints
//! locked in the single-support posture, with integral action and feedforward, acting on the
//! motor current directly (no model, no decoupling, no gravity compensation).
//!
//! I and m g l come from the nominal control model standing on the right foot at the design
//! posture: I is M's diagonal (the inertia the joint sees with the others locked) plus the
//! reflected rotor inertia eta G^2 I_m, and m g l = -dG_j/dtheta_j (the gravity stiffness, by a
//! central difference). For the swing leg's joints the same formula gives the pendulum (E.4).

use super::lqr::{LqrError, lqr};
use crate::dynamics::DofMatrix;
use crate::dynamics::control_model::{ACTUATED, ACTUATED_COUNT as N, Actuated, ControlModel};
use crate::limits::{non_negative, positive};
use crate::model::RobotModel;
use alloc::format;
use alloc::string::String;
use nalgebra::DMatrix;

/// Tuning of the joint LQRs (weights on angle, rate, integral and current).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IndependentSettings {
    /// Q on the angle error [1/rad^2].
    pub angle: f64,
    /// Q on the rate error.
    pub rate: f64,
    /// Q on the integrated error.
    pub integral: f64,
    /// R on the current [1/A^2].
    pub effort: f64,
    /// Feedforward gain from the reference angle (E.4's block diagram).
    pub feedforward: f64,
    /// Current limit as a multiple of nominal (Eq. 6.17).
    pub current_limit_factor: f64,
}

impl Default for IndependentSettings {
    fn default() -> Self {
        Self {
            angle: 1e4,
            rate: 1.0,
            integral: 1e5,
            effort: 1.0,
            feedforward: 0.0,
            current_limit_factor: 2.0,
        }
    }
}

impl IndependentSettings {
    /// Checks every value's domain; the error names the field (relative to the settings).
    pub fn validate(&self) -> Result<(), String> {
        non_negative("angle", self.angle)?;
        non_negative("rate", self.rate)?;
        non_negative("integral", self.integral)?;
        positive("effort", self.effort)?;
        non_negative("feedforward", self.feedforward)?;
        if !(self.current_limit_factor > 0.0 && self.current_limit_factor <= 4.0) {
            return Err(format!(
                "current_limit_factor = {}: must be in (0, 4]",
                self.current_limit_factor
            ));
        }
        Ok(())
    }
}

/// One joint's design model and gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointDesign {
    /// I [kg m^2] (link side, with the rotor reflected).
    pub inertia: f64,
    /// m g l [Nm/rad] (positive: inverted pendulum).
    pub gravity_stiffness: f64,
    /// Viscous friction mu [Nm s/rad].
    pub viscous: f64,
    /// eta G n k_t [Nm/A].
    pub torque_per_amp: f64,
    /// Gains on angle error, rate error and integral [A/rad, A s/rad, A/(rad s)].
    pub k: [f64; 3],
}

/// The Appendix E controller.
#[derive(Clone, Debug)]
pub struct IndependentController {
    settings: IndependentSettings,
    design: [JointDesign; N],
    limits: Actuated,
    integral: Actuated,
}

impl IndependentController {
    /// Designs each joint's LQR at posture `q_design` (single support on the right foot).
    pub fn new(
        model: &RobotModel,
        settings: IndependentSettings,
        q_design: &Actuated,
    ) -> Result<Self, LqrError> {
        let mut cm = ControlModel::new(model);
        let zero = [0.0; N];
        let mut m = DofMatrix::zeros(N);
        let mut load = [0.0; N];
        cm.blended(q_design, &zero, 1.0, &mut m, &mut load);
        let mut design = [JointDesign {
            inertia: 0.0,
            gravity_stiffness: 0.0,
            viscous: 0.0,
            torque_per_amp: 0.0,
            k: [0.0; 3],
        }; N];
        let h = 1e-4;
        for a in 0..N {
            let d = cm.drives[a];
            let eta = cm.gear_efficiency;
            let (mut qp, mut qm) = (*q_design, *q_design);
            qp[a] += h;
            qm[a] -= h;
            let (mut lp, mut lm) = ([0.0; N], [0.0; N]);
            let mut scratch = DofMatrix::zeros(N);
            cm.blended(&qp, &zero, 1.0, &mut scratch, &mut lp);
            cm.blended(&qm, &zero, 1.0, &mut scratch, &mut lm);
            let inertia = m.a[a][a] + eta * d.gear_ratio * d.gear_ratio * d.motor_inertia;
            let gravity_stiffness = -(lp[a] - lm[a]) / (2.0 * h);
            let viscous = model.drive_friction(ACTUATED[a]).viscous_nms_per_rad;
            let torque_per_amp = eta * d.gear_ratio * d.motors * d.torque_constant;
            // x = [theta, theta_dot, integral of theta - theta_ref], Eq. (E.3) with Eq. (6.2).
            let am = DMatrix::from_row_slice(
                3,
                3,
                &[
                    0.0,
                    1.0,
                    0.0,
                    gravity_stiffness / inertia,
                    -viscous / inertia,
                    0.0,
                    1.0,
                    0.0,
                    0.0,
                ],
            );
            let bm = DMatrix::from_row_slice(3, 1, &[0.0, torque_per_amp / inertia, 0.0]);
            let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(alloc::vec![
                settings.angle,
                settings.rate,
                settings.integral
            ]));
            let r = DMatrix::from_element(1, 1, settings.effort);
            let k = lqr(&am, &bm, &q, &r)?;
            design[a] = JointDesign {
                inertia,
                gravity_stiffness,
                viscous,
                torque_per_amp,
                k: [k[(0, 0)], k[(0, 1)], k[(0, 2)]],
            };
        }
        Ok(Self {
            settings,
            limits: core::array::from_fn(|a| {
                settings.current_limit_factor * cm.drives[a].nominal_current_a
            }),
            design,
            integral: [0.0; N],
        })
    }

    /// The design of each joint.
    pub fn design(&self) -> &[JointDesign; N] {
        &self.design
    }

    /// Currents per motor for references and estimates, one sample of `dt` (saturated, with
    /// anti-windup), which were limited, and the unsaturated demand.
    pub fn step(
        &mut self,
        q_ref: &Actuated,
        qd_ref: &Actuated,
        q: &Actuated,
        qd: &Actuated,
        dt: f64,
    ) -> (Actuated, [bool; N], Actuated) {
        let mut current = [0.0; N];
        let mut saturated = [false; N];
        let mut demand = [0.0; N];
        for a in 0..N {
            let d = &self.design[a];
            let e = q[a] - q_ref[a];
            let raw = self.settings.feedforward * q_ref[a]
                - d.k[0] * e
                - d.k[1] * (qd[a] - qd_ref[a])
                - d.k[2] * self.integral[a];
            let i = if raw.is_finite() {
                raw.clamp(-self.limits[a], self.limits[a])
            } else {
                0.0
            };
            saturated[a] = i != raw;
            if !saturated[a] {
                self.integral[a] += e * dt;
            }
            current[a] = i;
            demand[a] = raw;
        }
        (current, saturated, demand)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stance_ankle_is_an_inverted_pendulum_and_the_loops_are_stable() {
        let model = RobotModel::thesis();
        let c =
            IndependentController::new(&model, IndependentSettings::default(), &[0.0; N]).unwrap();
        let ankle_pitch = ACTUATED.iter().position(|&j| j == 2).unwrap();
        let d = c.design()[ankle_pitch];
        // The whole robot above the right ankle: m g l ~ 64 kg x 9.81 x ~0.9 m.
        assert!(
            d.gravity_stiffness > 300.0 && d.gravity_stiffness < 800.0,
            "{d:?}"
        );
        assert!(d.inertia > 30.0, "{d:?}");
        // Left ankle pitch (joint 13) hangs in the swing leg: a pendulum.
        let left_ankle = ACTUATED.iter().position(|&j| j == 12).unwrap();
        assert!(c.design()[left_ankle].gravity_stiffness < 0.0);
        for d in c.design() {
            // Closed loop s^3 + a2 s^2 + a1 s + a0 (Routh-Hurwitz).
            let b = d.torque_per_amp / d.inertia;
            let a2 = d.viscous / d.inertia + b * d.k[1];
            let a1 = b * d.k[0] - d.gravity_stiffness / d.inertia;
            let a0 = b * d.k[2];
            assert!(a2 > 0.0 && a1 > 0.0 && a0 > 0.0 && a2 * a1 > a0, "{d:?}");
        }
    }
}
