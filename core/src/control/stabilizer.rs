//! The dynamic walk's stabiliser (issue 21; ours, beyond the thesis, whose static gait needs
//! none): feedback of the divergent component of motion (DCM, the capture point,
//! xi = c + c_dot / omega with omega = sqrt(g / z_c); Englsberger et al. 2011) onto the stance
//! ankles ("ankle strategy").
//!
//! A walk on the cart-table model is unstable: a CoM error grows e-fold every 1 / omega,
//! about 0.28 s at the robot's 0.78 m CoM height, so joint tracking alone does not keep a
//! planned dynamic walk upright. The stabiliser estimates the GCoM from the estimated joint
//! angles on the planned stance feet (the weight of Eq. 6.15 blends the two feet's models),
//! its rate by a filtered difference, and compares the DCM with the planned one. The error
//! turns the stance ankles' pitch and roll references by `gain` times the angle that moves
//! the GCoM back by the error (the sensitivity of the GCoM to each ankle joint, measured on
//! the model at the first posture, sets the signs), limited to `limit_rad`.

use crate::kinematics::{JointVector, KinematicsData, Root, center_of_mass, forward_kinematics};
use crate::limits::non_negative;
use crate::math::Pose;
use crate::model::RobotModel;
use alloc::format;
use alloc::string::String;
use glam::{DVec2, DVec3};

/// Gains and limits (ours: docs/dynamic.md).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StabilizerSettings {
    /// On or off (it acts only on a dynamic walk).
    pub enabled: bool,
    /// The share of the DCM error the ankles take back (x, y) [-].
    pub gain: [f64; 2],
    /// Largest ankle correction [rad].
    pub limit_rad: f64,
    /// Time constant of the low-pass on the GCoM rate [s].
    pub rate_filter_s: f64,
    /// Time constant of the low-pass on the ankle corrections [s]: the weight moves between
    /// the feet within a sample when a foot lands, and so does the estimate's foot model; a
    /// step of the correction would be a step of the ankle's current.
    pub output_filter_s: f64,
}

impl Default for StabilizerSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            gain: [1.0, 1.0],
            limit_rad: 0.1,
            rate_filter_s: 0.02,
            output_filter_s: 0.05,
        }
    }
}

impl StabilizerSettings {
    /// Checks every value's domain; the error names the field (relative to the settings).
    pub fn validate(&self) -> Result<(), String> {
        for k in 0..2 {
            non_negative(&format!("gain/{k}"), self.gain[k])?;
        }
        non_negative("limit_rad", self.limit_rad)?;
        non_negative("rate_filter_s", self.rate_filter_s)?;
        non_negative("output_filter_s", self.output_filter_s)
    }
}

/// The DCM error of an estimated GCoM against a planned one, the rates by filtered
/// differences: xi - xi_ref = (c - c_ref) + (c_dot - c_dot_ref) / omega.
#[derive(Clone, Debug, PartialEq)]
pub struct DcmError {
    omega: f64,
    rate_filter_s: f64,
    last: Option<(DVec2, DVec2)>,
    rate: DVec2,
    rate_ref: DVec2,
}

impl DcmError {
    /// For a DCM of natural frequency `omega` [1/s], the rates low-passed by `rate_filter_s`.
    pub fn new(omega: f64, rate_filter_s: f64) -> Self {
        Self {
            omega,
            rate_filter_s,
            last: None,
            rate: DVec2::ZERO,
            rate_ref: DVec2::ZERO,
        }
    }

    /// The error (x, y) [m] for the estimated GCoM `gcom` and the planned `gcom_ref`, one
    /// sample `dt` [s] after the last.
    pub fn update(&mut self, gcom: DVec2, gcom_ref: DVec2, dt: f64) -> DVec2 {
        if let Some((g0, r0)) = self.last {
            let a = dt / (dt + self.rate_filter_s);
            self.rate += ((gcom - g0) / dt - self.rate) * a;
            self.rate_ref += ((gcom_ref - r0) / dt - self.rate_ref) * a;
        }
        self.last = Some((gcom, gcom_ref));
        (gcom - gcom_ref) + (self.rate - self.rate_ref) / self.omega
    }

    /// The DCM's natural frequency omega [1/s].
    pub fn omega(&self) -> f64 {
        self.omega
    }
}

/// The DCM feedback's state.
#[derive(Clone, Debug, PartialEq)]
pub struct DcmStabilizer {
    settings: StabilizerSettings,
    dcm: DcmError,
    /// The filtered ankle corrections (pitch, roll per side) [rad].
    turn: [[f64; 2]; 2],
    /// The last DCM error (x, y) [m].
    error: DVec2,
}

impl DcmStabilizer {
    /// The stabiliser for a CoM height `com_height_m` under `gravity`.
    pub fn new(settings: StabilizerSettings, com_height_m: f64, gravity: f64) -> Self {
        Self {
            settings,
            dcm: DcmError::new(libm::sqrt(gravity / com_height_m), settings.rate_filter_s),
            turn: [[0.0; 2]; 2],
            error: DVec2::ZERO,
        }
    }

    /// The DCM's natural frequency omega = sqrt(g / z_c) [1/s].
    pub fn omega(&self) -> f64 {
        self.dcm.omega()
    }

    /// The DCM error (estimated less planned, x and y) [m] of the last [`Self::shift`].
    pub fn dcm_error(&self) -> DVec2 {
        self.error
    }

    /// The settings.
    pub fn settings(&self) -> &StabilizerSettings {
        &self.settings
    }

    /// The stance ankles' corrections (pitch, roll per side) [rad] for the estimated GCoM
    /// `gcom`, the planned `gcom_ref`, the right foot's share of the weight `weight` and the
    /// ankles' `sensitivity` ([`ankle_sensitivity`]), one sample `dt` [s] after the last:
    /// [`DcmStabilizer::shift`] through [`ankle_corrections`], low-passed.
    pub fn corrections(
        &mut self,
        gcom: DVec2,
        gcom_ref: DVec2,
        weight: f64,
        sensitivity: &[[f64; 2]; 2],
        dt: f64,
    ) -> [[f64; 2]; 2] {
        let shift = self.shift(gcom, gcom_ref, dt);
        let target = ankle_corrections(shift, sensitivity, weight, self.settings.limit_rad);
        let a = dt / (dt + self.settings.output_filter_s);
        for side in 0..2 {
            for k in 0..2 {
                self.turn[side][k] += (target[side][k] - self.turn[side][k]) * a;
            }
        }
        self.turn
    }

    /// The GCoM shift (x, y) [m] that takes back `gain` of the DCM error, for the estimated
    /// GCoM `gcom` and the planned `gcom_ref`, one sample `dt` [s] after the last.
    pub fn shift(&mut self, gcom: DVec2, gcom_ref: DVec2, dt: f64) -> DVec2 {
        let error = self.dcm.update(gcom, gcom_ref, dt);
        self.error = error;
        -DVec2::new(
            self.settings.gain[0] * error.x,
            self.settings.gain[1] * error.y,
        )
    }
}

/// Ankle pitch and roll joints (right, left): indices into the joint vector.
pub const ANKLES: [[usize; 2]; 2] = [[2, 1], [11, 12]];

/// How the GCoM moves per radian of each stance ankle's pitch (x) and roll (y) with that foot
/// on the ground, in posture `q` [m/rad] (right, left).
pub fn ankle_sensitivity(model: &RobotModel, q: &JointVector) -> [[f64; 2]; 2] {
    let mut kin = KinematicsData::default();
    let roots = [Root::RightFoot, Root::LeftFoot];
    let h = 1e-3;
    core::array::from_fn(|side| {
        let mut gcom = |q: &JointVector| com_on_foot(model, roots[side], q, &mut kin);
        let base = gcom(q);
        let [pitch, roll] = ANKLES[side];
        let mut qx = *q;
        qx[pitch] += h;
        let mut qy = *q;
        qy[roll] += h;
        [(gcom(&qx).x - base.x) / h, (gcom(&qy).y - base.y) / h]
    })
}

/// The CoM of posture `q` standing on the foot `root` (its toe joint at the origin) [m].
fn com_on_foot(model: &RobotModel, root: Root, q: &JointVector, kin: &mut KinematicsData) -> DVec3 {
    forward_kinematics(model, model.tree(root), &Pose::IDENTITY, q, kin);
    center_of_mass(model, kin)
}

/// The GCoM's height over the feet in posture `q`, standing on the right foot [m]: the
/// cart-table model's z_c.
pub fn com_height(model: &RobotModel, q: &JointVector) -> f64 {
    com_on_foot(model, Root::RightFoot, q, &mut KinematicsData::default()).z
}

/// The DCM xi = c + c_dot / omega along a sampled GCoM path `c` (x, y) [m] at times `t` [s]:
/// the quantity the stabiliser feeds back, for plots of a run. c_dot by central differences
/// (one-sided at the ends; zero where two samples share a time), so it is second-order
/// accurate inside the path. `omega` = sqrt(g / z_c) [1/s]. The two slices are read to the
/// shorter one's length.
pub fn dcm_path(t: &[f64], c: &[[f64; 2]], omega: f64) -> alloc::vec::Vec<[f64; 2]> {
    let n = t.len().min(c.len());
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let dt = t[b] - t[a];
            core::array::from_fn(|k| {
                let rate = if dt > 0.0 {
                    (c[b][k] - c[a][k]) / dt
                } else {
                    0.0
                };
                c[i][k] + rate / omega
            })
        })
        .collect()
}

/// The ankle angles [rad] (pitch, roll per side) that move the GCoM by `shift` with the feet
/// bearing `weight` (right) and `1 - weight` (left), each limited to `limit_rad`.
pub fn ankle_corrections(
    shift: DVec2,
    sensitivity: &[[f64; 2]; 2],
    weight: f64,
    limit_rad: f64,
) -> [[f64; 2]; 2] {
    let share = [weight, 1.0 - weight];
    let s = [shift.x, shift.y];
    core::array::from_fn(|side| {
        core::array::from_fn(|k| {
            let d = sensitivity[side][k];
            if d.abs() < 1e-9 {
                0.0
            } else {
                (share[side] * s[k] / d).clamp(-limit_rad, limit_rad)
            }
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::{GaitParams, GaitPlan};
    use alloc::vec;
    use alloc::vec::Vec;

    #[test]
    fn the_ankle_corrections_move_the_gcom_by_the_shift_asked() {
        let model = RobotModel::thesis();
        let plan = GaitPlan::new(&model, &GaitParams::default()).unwrap();
        let q0 = plan.initial_posture().unwrap();
        let s = ankle_sensitivity(&model, &q0);
        let mut kin = KinematicsData::default();
        for (side, root) in [Root::RightFoot, Root::LeftFoot].into_iter().enumerate() {
            let mut gcom = |q: &JointVector| {
                forward_kinematics(&model, model.tree(root), &Pose::IDENTITY, q, &mut kin);
                center_of_mass(&model, &kin).truncate()
            };
            let base = gcom(&q0);
            let shift = DVec2::new(-0.004, 0.003);
            let weight = if side == 0 { 1.0 } else { 0.0 };
            let turn = ankle_corrections(shift, &s, weight, 0.1);
            // The unloaded foot's ankle is not turned.
            assert_eq!(turn[1 - side], [0.0, 0.0]);
            let mut q = q0;
            for k in 0..2 {
                q[ANKLES[side][k]] += turn[side][k];
            }
            let moved = gcom(&q) - base;
            assert!(
                (moved - shift).length() < 2e-4,
                "side {side}: {moved} for {shift}"
            );
        }
        // Limited.
        let big = ankle_corrections(DVec2::new(1.0, -1.0), &s, 0.5, 0.05);
        assert!(big.iter().flatten().all(|a| a.abs() <= 0.05 + 1e-15));
    }

    #[test]
    fn the_dcm_of_the_pendulums_two_modes() {
        // On the linear inverted pendulum, c = e^(omega t) diverges with xi = 2 c, and
        // c = e^(-omega t) converges with xi = 0: the DCM is the diverging part alone.
        let omega = libm::sqrt(9.81 / 0.78);
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.004).collect();
        let up: Vec<[f64; 2]> = t.iter().map(|t| [libm::exp(omega * t), 0.0]).collect();
        let down: Vec<[f64; 2]> = t
            .iter()
            .map(|t| [0.0, 0.02 * libm::exp(-omega * t)])
            .collect();
        let (xi_up, xi_down) = (dcm_path(&t, &up, omega), dcm_path(&t, &down, omega));
        for i in 1..t.len() - 1 {
            assert!((xi_up[i][0] / up[i][0] - 2.0).abs() < 1e-4, "{i}");
            assert!(xi_down[i][1].abs() < 1e-4 * 0.02, "{i}");
            assert_eq!(xi_up[i][1], 0.0);
        }
        // A still GCoM is its own DCM, and repeated times do not divide by zero.
        let still = dcm_path(&[0.0, 0.0, 0.0], &[[0.1, 0.2]; 3], omega);
        assert_eq!(still, vec![[0.1, 0.2]; 3]);
        assert!(dcm_path(&[], &[], omega).is_empty());
    }

    #[test]
    fn the_shift_opposes_the_dcm_error_and_is_zero_on_the_plan() {
        let mut st = DcmStabilizer::new(StabilizerSettings::default(), 0.78, 9.81);
        let dt = 0.004;
        for k in 0..100 {
            let p = DVec2::new(0.001 * k as f64, 0.0);
            assert_eq!(st.shift(p, p, dt), DVec2::ZERO);
        }
        // Ahead of the plan and moving away from it: a shift back, larger than the offset.
        let mut st = DcmStabilizer::new(StabilizerSettings::default(), 0.78, 9.81);
        let mut out = DVec2::ZERO;
        for k in 0..50 {
            let g = DVec2::new(0.01 + 0.0001 * k as f64, 0.0);
            out = st.shift(g, DVec2::ZERO, dt);
        }
        assert!(out.x < -0.0149 && out.y == 0.0, "{out}");
        assert!(
            StabilizerSettings {
                gain: [-1.0, 0.0],
                ..Default::default()
            }
            .validate()
            .unwrap_err()
            .contains("gain/0")
        );
    }
}
