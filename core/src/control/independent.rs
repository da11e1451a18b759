//! The independent-joint controller of Appendix E, kept so a user can see why the thesis
//! rejected it: one LQR per joint on a (inverted) pendulum model, Eq. (E.1)-(E.4),
//! I theta_ddot = eta G n k_t i + m g l theta - mu theta_dot, designed with the other joints
//! locked, with integral action and a feedforward from the reference, acting on the motor
//! current directly (no decoupling, no model in the loop).
//!
//! I and m g l come from the nominal control model at a design posture: I is M's diagonal (the
//! inertia the joint sees with the others locked) plus the reflected rotor inertia
//! eta G^2 I_m, and m g l = -dG_j/dtheta_j (the gravity stiffness, by a central difference).
//! For the swing leg's joints the same formula gives the pendulum (E.4).
//!
//! Appendix E designs once, in single support; Section 6.3 (thesis line ~1868) says such
//! controllers need "switching between different controllers" per phase. [`GainSchedule`]
//! offers the thesis's one design and two schedules over three designs (SSP-R, double support,
//! SSP-L): switched on the estimated phase with bumpless transfer, or interpolated by the
//! right model weight w of Eq. (6.15).
//!
//! The feedforward (Figure E.4: "a feed forward gain ... from the reference signal") is read
//! as the static current that holds the locked pendulum at the reference angle,
//! i_ff = (G_j(theta_d) - m g l (theta_ref - theta_d)) / (eta G n k_t), the gravity load at the
//! design posture plus its linear change (E.1 linearised at the design posture rather than at
//! theta = 0, where the stance joints' load is not zero). `feedforward` scales it: 0 is none,
//! 1 is the model's static value, which cannot overshoot on its own (the thesis tuned the gain
//! "as high as possible without generating an overshoot"). The default, 1/4, is the walking
//! matrix's choice, not the largest that does not overshoot: more feedforward drives the
//! stance joints into the current limit while the weight shifts (docs/control.md).

use super::lqr::{LqrError, lqr};
use super::sampled::JointPlant;
use crate::dynamics::DofMatrix;
use crate::dynamics::control_model::{ACTUATED, ACTUATED_COUNT as N, Actuated, ControlModel};
use crate::limits::{non_negative, positive};
use crate::model::RobotModel;
use crate::trajectory::SupportPhase;
use alloc::format;
use alloc::string::String;
use nalgebra::DMatrix;

/// How the joint gains follow the support phase.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GainSchedule {
    /// One design, in the middle of the right single support, for every phase (Appendix E as
    /// printed).
    Single,
    /// The design of the estimated phase (SSP-R, double support, SSP-L); at a switch the
    /// integrators are reset so that the feedback current does not jump (bumpless transfer;
    /// the feedforward changes with the phase's load).
    Switched,
    /// The designs interpolated by the right model weight w (Eq. 6.15): SSP-L at w = 0, the
    /// double support at w = 1/2, SSP-R at w = 1, linear in between (gains and feedforward).
    #[default]
    Blended,
}

impl GainSchedule {
    /// Every schedule with its name in presets.
    pub const ALL: [(GainSchedule, &'static str); 3] = [
        (GainSchedule::Single, "single"),
        (GainSchedule::Switched, "switched"),
        (GainSchedule::Blended, "blended"),
    ];
}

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
    /// Share of the static feedforward from the reference angle (Figure E.4; 0 = none, 1 =
    /// the locked pendulum's holding current, see the module doc).
    pub feedforward: f64,
    /// Current limit as a multiple of nominal (Eq. 6.17).
    pub current_limit_factor: f64,
    /// How the gains follow the phase.
    #[serde(default)]
    pub schedule: GainSchedule,
}

impl Default for IndependentSettings {
    fn default() -> Self {
        Self {
            angle: 1e4,
            rate: 1.0,
            // 3e5 rather than the 1e5 of before the per-phase designs, and a quarter of the
            // holding current: the matrix's choice (docs/control.md, "Appendix E per phase").
            integral: 3e5,
            effort: 1.0,
            feedforward: 0.25,
            current_limit_factor: 2.0,
            schedule: GainSchedule::default(),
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
        if !(self.feedforward >= 0.0 && self.feedforward <= 2.0) {
            return Err(format!(
                "feedforward = {}: must be in [0, 2] (a share of the static holding current)",
                self.feedforward
            ));
        }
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
    /// The joint's angle at the design posture [rad].
    pub design_angle: f64,
    /// The gravity (and, at rest, whole) load G_j at the design posture [Nm].
    pub design_load: f64,
}

impl JointDesign {
    /// The locked pendulum's static holding current at `q_ref` [A] (module doc).
    fn holding_current(&self, q_ref: f64) -> f64 {
        let load = self.design_load - self.gravity_stiffness * (q_ref - self.design_angle);
        load / self.torque_per_amp
    }
}

/// One sample's currents per motor [A].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointCurrents {
    /// Saturated at the limit of Eq. (6.17).
    pub current_a: Actuated,
    /// The current was limited.
    pub saturated: [bool; N],
    /// The demand before the limit.
    pub demand_a: Actuated,
    /// Its feedforward part (the holding current, scaled).
    pub feedforward_a: Actuated,
}

/// The three phase designs, in the order SSP-R, double support, SSP-L.
type Designs = [[JointDesign; N]; 3];

/// The design postures of the three phases.
#[derive(Clone, Copy, Debug)]
pub struct DesignPostures {
    /// The middle of a right single support.
    pub right: Actuated,
    /// The middle of a double support between steps.
    pub double: Actuated,
    /// The middle of a left single support.
    pub left: Actuated,
}

/// The Appendix E controller.
#[derive(Clone, Debug)]
pub struct IndependentController {
    settings: IndependentSettings,
    designs: Designs,
    limits: Actuated,
    integral: Actuated,
    /// The design in use under [`GainSchedule::Switched`] (index into `designs`).
    active: usize,
    /// The feedback part of the last currents (for the bumpless transfer) [A].
    last_feedback: Actuated,
}

/// Index into [`Designs`] of a phase.
fn design_index(phase: SupportPhase) -> usize {
    match phase {
        SupportPhase::RightSupport => 0,
        SupportPhase::DoubleSupport => 1,
        SupportPhase::LeftSupport => 2,
    }
}

/// Each joint's LQR at posture `q`, with the model weighted `w` on the right (1: standing on
/// the right foot, 0: on the left, 1/2: the double support's blend of Eq. 6.10).
fn design_at(
    model: &RobotModel,
    cm: &mut ControlModel,
    settings: &IndependentSettings,
    q: &Actuated,
    w: f64,
) -> Result<[JointDesign; N], LqrError> {
    // The locked joint's inertia and gravity stiffness, as the sampled-loop analysis has them.
    let plants = JointPlant::at_posture(cm, q, w);
    let mut m = DofMatrix::zeros(N);
    let mut load = [0.0; N];
    cm.blended(q, &[0.0; N], w, &mut m, &mut load);
    let mut out = [None; N];
    for a in 0..N {
        let p = &plants[a];
        let d = p.drive;
        let inertia = p.link_inertia + p.efficiency * d.gear_ratio * d.gear_ratio * d.motor_inertia;
        let gravity_stiffness = p.gravity_stiffness;
        // E.1's mu: the whole drive's viscous friction (the plant's joint-side share is less).
        let viscous = model.drive_friction(ACTUATED[a]).viscous_nms_per_rad;
        let torque_per_amp = p.efficiency * d.gear_ratio * d.motors * d.torque_constant;
        out[a] = Some(JointDesign {
            inertia,
            gravity_stiffness,
            viscous,
            torque_per_amp,
            k: joint_lqr(
                settings,
                inertia,
                gravity_stiffness,
                viscous,
                torque_per_amp,
            )?,
            design_angle: q[a],
            design_load: load[a],
        });
    }
    Ok(out.map(|d| d.expect("every joint designed")))
}

/// The LQR of one joint, x = [theta, theta_dot, integral of theta - theta_ref], Eq. (E.3)
/// with the integral state of Eq. (6.2).
fn joint_lqr(
    settings: &IndependentSettings,
    inertia: f64,
    gravity_stiffness: f64,
    viscous: f64,
    torque_per_amp: f64,
) -> Result<[f64; 3], LqrError> {
    #[rustfmt::skip]
    let am = DMatrix::from_row_slice(3, 3, &[
        0.0, 1.0, 0.0,
        gravity_stiffness / inertia, -viscous / inertia, 0.0,
        1.0, 0.0, 0.0,
    ]);
    let bm = DMatrix::from_row_slice(3, 1, &[0.0, torque_per_amp / inertia, 0.0]);
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(alloc::vec![
        settings.angle,
        settings.rate,
        settings.integral
    ]));
    let r = DMatrix::from_element(1, 1, settings.effort);
    let k = lqr(&am, &bm, &q, &r)?;
    Ok([k[(0, 0)], k[(0, 1)], k[(0, 2)]])
}

/// Linear interpolation of two joints' gains and holding currents.
fn lerp(a: &JointDesign, b: &JointDesign, s: f64, q_ref: f64) -> ([f64; 3], f64) {
    let k = core::array::from_fn(|i| a.k[i] + s * (b.k[i] - a.k[i]));
    let (fa, fb) = (a.holding_current(q_ref), b.holding_current(q_ref));
    (k, fa + s * (fb - fa))
}

impl IndependentController {
    /// Designs each joint's LQR at the three phases' postures (the schedule
    /// [`GainSchedule::Single`] uses the right single support's only).
    pub fn new(
        model: &RobotModel,
        settings: IndependentSettings,
        postures: &DesignPostures,
    ) -> Result<Self, LqrError> {
        let mut cm = ControlModel::new(model);
        let right = design_at(model, &mut cm, &settings, &postures.right, 1.0)?;
        let designs = match settings.schedule {
            GainSchedule::Single => [right; 3],
            _ => [
                right,
                design_at(model, &mut cm, &settings, &postures.double, 0.5)?,
                design_at(model, &mut cm, &settings, &postures.left, 0.0)?,
            ],
        };
        Ok(Self {
            settings,
            limits: cm.current_limits(settings.current_limit_factor),
            designs,
            integral: [0.0; N],
            // A closed loop starts in double support.
            active: 1,
            last_feedback: [0.0; N],
        })
    }

    /// The design of each joint in `phase`.
    pub fn design(&self, phase: SupportPhase) -> &[JointDesign; N] {
        &self.designs[design_index(phase)]
    }

    /// Joint `a`'s gains and feedforward current now.
    fn gains(&self, a: usize, w: f64, q_ref: f64) -> ([f64; 3], f64) {
        let [right, double, left] = &self.designs;
        match self.settings.schedule {
            GainSchedule::Single | GainSchedule::Switched => {
                let d = &self.designs[self.active][a];
                (d.k, d.holding_current(q_ref))
            }
            GainSchedule::Blended => {
                let w = if w.is_finite() {
                    w.clamp(0.0, 1.0)
                } else {
                    0.5
                };
                if w < 0.5 {
                    lerp(&left[a], &double[a], 2.0 * w, q_ref)
                } else {
                    lerp(&double[a], &right[a], 2.0 * w - 1.0, q_ref)
                }
            }
        }
    }

    /// Under [`GainSchedule::Switched`], moves to `phase`'s design; each integrator is set so
    /// that the feedback part of the current stays what it was (bumpless transfer).
    fn switch_to(
        &mut self,
        phase: SupportPhase,
        q_ref: &Actuated,
        q: &Actuated,
        qd_err: &Actuated,
    ) {
        let next = design_index(phase);
        if self.settings.schedule != GainSchedule::Switched || next == self.active {
            return;
        }
        self.active = next;
        for a in 0..N {
            let k = self.designs[next][a].k;
            if k[2] > 0.0 {
                let e = q[a] - q_ref[a];
                let z = (-self.last_feedback[a] - k[0] * e - k[1] * qd_err[a]) / k[2];
                if z.is_finite() {
                    self.integral[a] = z;
                }
            }
        }
    }

    /// Currents per motor for references and estimates in `phase` with right model weight
    /// `w`, one sample of `dt` (saturated, with anti-windup).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        q_ref: &Actuated,
        qd_ref: &Actuated,
        q: &Actuated,
        qd: &Actuated,
        phase: SupportPhase,
        w: f64,
        dt: f64,
    ) -> JointCurrents {
        let qd_err: Actuated = core::array::from_fn(|a| qd[a] - qd_ref[a]);
        self.switch_to(phase, q_ref, q, &qd_err);
        let mut out = JointCurrents::default();
        for a in 0..N {
            let (k, holding) = self.gains(a, w, q_ref[a]);
            let e = q[a] - q_ref[a];
            let feedback = -k[0] * e - k[1] * qd_err[a] - k[2] * self.integral[a];
            let feedforward = self.settings.feedforward * holding;
            let raw = feedforward + feedback;
            let i = if raw.is_finite() {
                raw.clamp(-self.limits[a], self.limits[a])
            } else {
                0.0
            };
            out.saturated[a] = i != raw;
            if !out.saturated[a] {
                self.integral[a] += e * dt;
            }
            self.last_feedback[a] = if feedback.is_finite() { feedback } else { 0.0 };
            out.current_a[a] = i;
            out.demand_a[a] = raw;
            out.feedforward_a[a] = feedforward;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn standing(settings: IndependentSettings) -> IndependentController {
        let zero = [0.0; N];
        let postures = DesignPostures {
            right: zero,
            double: zero,
            left: zero,
        };
        IndependentController::new(&RobotModel::thesis(), settings, &postures).unwrap()
    }

    fn index_of(joint: usize) -> usize {
        ACTUATED.iter().position(|&j| j == joint).unwrap()
    }

    #[test]
    fn the_stance_ankle_is_an_inverted_pendulum_and_the_loops_are_stable() {
        let c = standing(IndependentSettings::default());
        let right = c.design(SupportPhase::RightSupport);
        let d = right[index_of(2)];
        // The whole robot above the right ankle: m g l ~ 64 kg x 9.81 x ~0.9 m.
        assert!(
            d.gravity_stiffness > 300.0 && d.gravity_stiffness < 800.0,
            "{d:?}"
        );
        assert!(d.inertia > 30.0, "{d:?}");
        // Left ankle pitch (joint 13) hangs in the swing leg: a pendulum.
        assert!(right[index_of(12)].gravity_stiffness < 0.0);
        // Mirrored on the left foot, and in double support each ankle carries about half.
        let left = c.design(SupportPhase::LeftSupport);
        assert!(left[index_of(12)].gravity_stiffness > 300.0);
        assert!(left[index_of(2)].gravity_stiffness < 0.0);
        let double = c.design(SupportPhase::DoubleSupport)[index_of(2)];
        assert!(
            double.gravity_stiffness > 0.3 * d.gravity_stiffness
                && double.gravity_stiffness < 0.7 * d.gravity_stiffness,
            "{double:?} against {d:?}"
        );
        for phase in [
            SupportPhase::RightSupport,
            SupportPhase::DoubleSupport,
            SupportPhase::LeftSupport,
        ] {
            for d in c.design(phase) {
                // Closed loop s^3 + a2 s^2 + a1 s + a0 (Routh-Hurwitz).
                let b = d.torque_per_amp / d.inertia;
                let a2 = d.viscous / d.inertia + b * d.k[1];
                let a1 = b * d.k[0] - d.gravity_stiffness / d.inertia;
                let a0 = b * d.k[2];
                assert!(a2 > 0.0 && a1 > 0.0 && a0 > 0.0 && a2 * a1 > a0, "{d:?}");
            }
        }
    }

    #[test]
    fn the_feedforward_holds_the_locked_pendulum_at_its_reference() {
        // At the reference and at rest the feedback is zero, so the current is the holding
        // current: it balances the load, G_j(q_ref) ~ G_j(q_d) - m g l (q_ref - q_d).
        let mut c = standing(IndependentSettings {
            schedule: GainSchedule::Single,
            feedforward: 1.0,
            ..IndependentSettings::default()
        });
        let a = index_of(2);
        let d = c.design(SupportPhase::RightSupport)[a];
        let mut q = [0.0; N];
        q[a] = 0.01;
        // One sample standing still on the right foot at the reference q.
        let at_rest = |c: &mut IndependentController| {
            let zero = [0.0; N];
            c.step(&q, &zero, &q, &zero, SupportPhase::RightSupport, 1.0, 0.004)
        };
        let torque = at_rest(&mut c).current_a[a] * d.torque_per_amp;
        let expected = d.design_load - d.gravity_stiffness * 0.01;
        assert!(
            (torque - expected).abs() < 1e-9,
            "{torque} against {expected}"
        );
        // Leaning by 0.01 rad the whole robot's weight adds more than 3 Nm to hold.
        assert!(d.gravity_stiffness * 0.01 > 3.0, "{d:?}");
        // Without feedforward the same sample asks for nothing.
        let mut c0 = standing(IndependentSettings {
            feedforward: 0.0,
            ..IndependentSettings::default()
        });
        assert_eq!(at_rest(&mut c0).current_a[a], 0.0);
    }

    #[test]
    fn a_switch_of_phase_keeps_the_feedback_current() {
        let mut c = standing(IndependentSettings {
            schedule: GainSchedule::Switched,
            feedforward: 0.0,
            ..IndependentSettings::default()
        });
        let q_ref = [0.0; N];
        let q = [0.02; N];
        let qd = [0.1; N];
        let dt = 0.004;
        let mut last = [0.0; N];
        for _ in 0..50 {
            last = c
                .step(
                    &q_ref,
                    &[0.0; N],
                    &q,
                    &qd,
                    SupportPhase::DoubleSupport,
                    0.5,
                    dt,
                )
                .demand_a;
        }
        // Into the right single support: other gains, the same current demand at the switch.
        let at_switch = c
            .step(
                &q_ref,
                &[0.0; N],
                &q,
                &qd,
                SupportPhase::RightSupport,
                1.0,
                dt,
            )
            .demand_a;
        let gains_changed = (0..N).any(|a| {
            c.design(SupportPhase::RightSupport)[a].k != c.design(SupportPhase::DoubleSupport)[a].k
        });
        assert!(gains_changed);
        for a in 0..N {
            assert!(
                (at_switch[a] - last[a]).abs() <= 1e-9 * last[a].abs().max(1.0),
                "joint {a}: {} then {}",
                last[a],
                at_switch[a]
            );
        }
    }

    #[test]
    fn the_blended_gains_run_from_one_single_support_design_to_the_other() {
        let c = standing(IndependentSettings::default());
        let a = index_of(2);
        let designs = [
            c.design(SupportPhase::LeftSupport)[a],
            c.design(SupportPhase::DoubleSupport)[a],
            c.design(SupportPhase::RightSupport)[a],
        ];
        for (w, d) in [0.0, 0.5, 1.0].into_iter().zip(&designs) {
            let (k, holding) = c.gains(a, w, 0.0);
            assert_eq!(k, d.k);
            assert!((holding - d.holding_current(0.0)).abs() < 1e-12);
        }
        let (k, _) = c.gains(a, 0.75, 0.0);
        let middle = 0.5 * (designs[1].k[0] + designs[2].k[0]);
        assert!((k[0] - middle).abs() < 1e-9 * middle.abs());
        // A weight that is not a number takes the double support's gains.
        assert_eq!(c.gains(a, f64::NAN, 0.0).0, designs[1].k);
    }
}
