//! The balance controller of Section 6.4: two PI loops on the error between the planned and
//! the estimated balance point (GCoM / ZMP), x acting on the waist pitch theta_16 and y on the
//! waist roll theta_17, as corrections added to their references. Each correction is limited;
//! while it is at its limit the integrator holds (anti-windup).
//!
//! The signs come from the model: at construction the controller measures how the GCoM moves
//! per radian of theta_16 and theta_17 in the gait's first posture (`sensitivity`), so a
//! positive x error always leans the torso the way that moves the GCoM forward.

use crate::dynamics::control_model::{WAIST_PITCH, WAIST_ROLL};
use crate::kinematics::{JointVector, KinematicsData, Root, center_of_mass, forward_kinematics};
use crate::limits::non_negative;
use crate::math::Pose;
use crate::model::RobotModel;
use alloc::format;
use alloc::string::String;

/// Gains and limits (not in the thesis: docs/control.md).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BalanceSettings {
    /// On or off.
    pub enabled: bool,
    /// Proportional gain per axis (x, y) [rad/m].
    pub kp_rad_per_m: [f64; 2],
    /// Integral gain per axis (x, y) [rad/(m s)].
    pub ki_rad_per_m_s: [f64; 2],
    /// Largest correction of theta_16 and theta_17 [rad].
    pub limit_rad: f64,
    /// Time constant of a first-order low-pass on the balance error [s] (0: none).
    /// Section 6.4 filters the controller because the ZMP jumps whenever a joint starts to
    /// move; the measured CoP does the same, and fed back unfiltered through the heavy torso it
    /// makes the loop oscillate.
    pub filter_time_constant_s: f64,
    /// The loops start this long after the run [s]: the robot starts at rest on a gait that is
    /// already moving, and the first second's CoP shows that start-up acceleration, not the
    /// balance (integrating it leaves the correction at its limit).
    pub start_delay_s: f64,
}

impl Default for BalanceSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            kp_rad_per_m: [0.5, 0.5],
            ki_rad_per_m_s: [3.0, 3.0],
            limit_rad: 0.1,
            filter_time_constant_s: 0.3,
            start_delay_s: 1.0,
        }
    }
}

impl BalanceSettings {
    /// Checks every value's domain; the error names the field (relative to the settings).
    pub fn validate(&self) -> Result<(), String> {
        for k in 0..2 {
            non_negative(&format!("kp_rad_per_m/{k}"), self.kp_rad_per_m[k])?;
            non_negative(&format!("ki_rad_per_m_s/{k}"), self.ki_rad_per_m_s[k])?;
        }
        non_negative("limit_rad", self.limit_rad)?;
        non_negative("filter_time_constant_s", self.filter_time_constant_s)?;
        non_negative("start_delay_s", self.start_delay_s)
    }
}

/// The two PI loops.
#[derive(Clone, Debug, PartialEq)]
pub struct BalanceController {
    settings: BalanceSettings,
    /// Sign of d(GCoM x)/d(theta_16) and d(GCoM y)/d(theta_17).
    sign: [f64; 2],
    integral: [f64; 2],
    output: [f64; 2],
    /// Low-passed balance error, once the first sample arrived.
    filtered: Option<[f64; 2]>,
    /// Time since the start [s].
    elapsed_s: f64,
}

impl BalanceController {
    /// A controller whose torso moves the balance point by `sensitivity` = (dx/dtheta_16,
    /// dy/dtheta_17) [m/rad].
    pub fn new(settings: BalanceSettings, sensitivity: [f64; 2]) -> Self {
        Self {
            settings,
            sign: sensitivity.map(|s| if s < 0.0 { -1.0 } else { 1.0 }),
            integral: [0.0; 2],
            output: [0.0; 2],
            filtered: None,
            elapsed_s: 0.0,
        }
    }

    /// The corrections (theta_16, theta_17) [rad] for reference and estimated balance points
    /// (x, y) [m], one sample of `dt`. A non-finite input keeps the last output.
    pub fn step(&mut self, reference: [f64; 2], estimate: [f64; 2], dt: f64) -> [f64; 2] {
        if !self.settings.enabled {
            return [0.0; 2];
        }
        self.elapsed_s += dt;
        // The error is filtered, not the estimate alone: a filtered estimate lags a moving
        // reference (the GCoM moves 7 cm/s in double support) and the lag integrates.
        let tau = self.settings.filter_time_constant_s;
        let raw_error = [reference[0] - estimate[0], reference[1] - estimate[1]];
        let error = match self.filtered {
            Some(mut f) if tau > 0.0 => {
                let a = dt / (tau + dt);
                for k in 0..2 {
                    if raw_error[k].is_finite() {
                        f[k] += a * (raw_error[k] - f[k]);
                    }
                }
                f
            }
            _ => raw_error,
        };
        if error.iter().all(|v| v.is_finite()) {
            self.filtered = Some(error);
        }
        if self.elapsed_s < self.settings.start_delay_s {
            return self.output;
        }
        for k in 0..2 {
            let e = error[k];
            if !e.is_finite() {
                continue;
            }
            let limit = self.settings.limit_rad;
            let candidate = self.integral[k] + e * dt;
            let raw = self.sign[k]
                * (self.settings.kp_rad_per_m[k] * e + self.settings.ki_rad_per_m_s[k] * candidate);
            let limited = raw.clamp(-limit, limit);
            // Anti-windup: integrate only while the output is inside its limits.
            if limited == raw {
                self.integral[k] = candidate;
            }
            self.output[k] = limited;
        }
        self.output
    }

    /// The last corrections.
    pub fn output(&self) -> [f64; 2] {
        self.output
    }
}

/// How the GCoM moves per radian of waist pitch (x) and roll (y) at posture `q` [m/rad]: the
/// `sensitivity` of [`BalanceController::new`], by a forward difference of 1 mrad.
pub fn torso_sensitivity(model: &RobotModel, q: &JointVector) -> [f64; 2] {
    let mut kin = KinematicsData::default();
    let gcom = |q: &JointVector, kin: &mut KinematicsData| {
        forward_kinematics(model, model.tree(Root::RightFoot), &Pose::IDENTITY, q, kin);
        center_of_mass(model, kin)
    };
    let h = 1e-3;
    let base = gcom(q, &mut kin);
    let mut qx = *q;
    qx[WAIST_PITCH] += h;
    let mut qy = *q;
    qy[WAIST_ROLL] += h;
    [
        (gcom(&qx, &mut kin).x - base.x) / h,
        (gcom(&qy, &mut kin).y - base.y) / h,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_error_integrates_to_the_limit_and_holds() {
        let settings = BalanceSettings {
            filter_time_constant_s: 0.0,
            start_delay_s: 0.0,
            ..Default::default()
        };
        let mut b = BalanceController::new(settings, [0.07, -0.07]);
        let mut out = [0.0; 2];
        for _ in 0..2500 {
            out = b.step([0.01, 0.01], [0.0, 0.0], 0.004);
        }
        // x: positive sensitivity -> positive correction; y: negative sensitivity -> negative.
        assert!(
            (out[0] - 0.1).abs() < 1e-12 && (out[1] + 0.1).abs() < 1e-12,
            "{out:?}"
        );
        // Anti-windup: once the error reverses the output leaves the limit at once.
        let back = b.step([-0.01, -0.01], [0.0, 0.0], 0.004);
        assert!(back[0] < 0.1 && back[1] > -0.1, "{back:?}");
        // NaN keeps the last output.
        assert_eq!(b.step([f64::NAN, 0.0], [0.0, f64::NAN], 0.004), back);
    }
}
