//! The posture controller of Section 6.3: computed torque (Eq. 6.1) with the two single-support
//! models blended in double support (6.8-6.10), an LQR with integral action and feedforward on
//! the decoupled double integrators (6.2-6.6), friction compensation (6.11), and the conversion
//! of joint torques to motor currents with the saturation of Eq. (6.17).

use super::lqr::{JointGains, JointWeights, LqrError, joint_gains};
use crate::dynamics::DofMatrix;
use crate::dynamics::control_model::{
    ACTUATED, ACTUATED_COUNT as N, Actuated, ControlModel, DoubleSupportLoad,
};
// The drive's current-torque conversions live with the drive data; here for the posture law's
// callers (sampled design, tests).
pub use crate::dynamics::control_model::{current_to_torque, torque_to_current};
use crate::limits::{non_negative, positive};
use crate::model::RobotModel;
use alloc::format;
use alloc::string::String;

/// The friction compensation of Eq. (6.11).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionCompensation {
    /// On or off.
    pub enabled: bool,
    /// Coulomb estimate tau_c of the whole drive, joint side [Nm] (App. C: 10.19, measured on
    /// the hip yaw; each joint compensates this times its drive's `friction_scale`).
    pub coulomb_nm: f64,
    /// Viscous estimate mu [Nm s/rad] (App. C: 5.28).
    pub viscous_nms_per_rad: f64,
    /// epsilon_1: a joint faster than this counts as moving [rad/s].
    pub epsilon_rate_rad_s: f64,
    /// epsilon_2: an error larger than this starts the joint [rad].
    pub epsilon_error_rad: f64,
}

impl Default for FrictionCompensation {
    fn default() -> Self {
        Self {
            enabled: true,
            coulomb_nm: 10.19,
            viscous_nms_per_rad: 5.28,
            epsilon_rate_rad_s: 2e-3,
            epsilon_error_rad: 1e-3,
        }
    }
}

impl FrictionCompensation {
    /// Eq. (6.11) for one joint at rate `qd` with error `e = theta - theta_ref`.
    pub fn torque(&self, qd: f64, e: f64) -> f64 {
        if !self.enabled {
            0.0
        } else if libm::fabs(qd) > self.epsilon_rate_rad_s {
            qd.signum() * self.coulomb_nm + self.viscous_nms_per_rad * qd
        } else if libm::fabs(e) > self.epsilon_error_rad {
            -e.signum() * self.coulomb_nm
        } else {
            0.0
        }
    }
}

/// Tuning of the posture controller (not given in the thesis: docs/control.md).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PostureSettings {
    /// LQR weights of the leg joints (2-13).
    pub legs: JointWeights,
    /// LQR weights of the waist joints (15-17).
    pub waist: JointWeights,
    /// LQR weights of the arm joints (18-19).
    pub arms: JointWeights,
    /// Feedforward gain on the reference acceleration theta_ddot_ref.
    pub feedforward: f64,
    /// Friction compensation (6.11).
    pub friction: FrictionCompensation,
    /// Current limit as a multiple of the nominal current (Eq. 6.17: 2).
    pub current_limit_factor: f64,
    /// Add the reflected motor-shaft inertia G I_m v to the current (the control model has no
    /// motors; at G = 300 it is several kg m^2 per joint).
    pub motor_inertia: bool,
    /// What carries the weight in double support's computed torque (Eq. 6.10 as printed,
    /// Appendix D.2.1's split, or the closed chain; the filter's process model follows the
    /// first two). Not given a value in Chapter 6 for the control model: docs/control.md.
    #[serde(default)]
    pub double_support_load: DoubleSupportLoad,
    /// With `double_support_load = constrained`: how strongly the free foot's ground wrench is
    /// kept near Appendix D.2.1's share (0: the least torque alone; ours, docs/control.md).
    #[serde(default = "default_chain_prior")]
    pub chain_prior: f64,
    /// With `double_support_load = constrained`: the chain counts as closed in the phase
    /// estimator's double support and while each foot's measured ground force (its own weight
    /// added back) exceeds this fraction of the weight (ours: the 15 % of Eq. 6.14 sees a
    /// landing 1.5-3 s late, and much of the ankle rolls' saturation is in that time;
    /// docs/control.md). 1 leaves it to the phase estimator.
    #[serde(default = "default_chain_contact_fraction")]
    pub chain_contact_fraction: f64,
    /// With `double_support_load = constrained`: the free foot's wrench is the least-torque
    /// one its contact can take (the ground pushes, the centre of pressure on the sole, the
    /// forces and the turning moment within friction), a small quadratic programme
    /// (`ControlModel::constrained`). Off by default; with `chain_prior` 0.1 it removes the
    /// 250 Hz flips over the matrix but loses the heavy torso (docs/control.md).
    #[serde(default)]
    pub chain_sole_limits: bool,
    /// While both feet carry more than `chain_contact_fraction` of the weight (measured), the
    /// share of the LQR's feedback acceleration (v minus the feedforward) that the inertia
    /// matrix M of Eq. (6.1) multiplies; the feedforward keeps all of M. 1 is the thesis's
    /// computed torque. Ours: in double support M is the whole robot about the stance ankle
    /// while the closed chain holds that link nearly still, and at 250 Hz the stance ankle
    /// roll's current flips full scale from sample to sample; 0.7 removes nearly all of those
    /// flips over the matrix (seeds 1-5, 3 cycles at 250 Hz) for a tenth of a degree of
    /// tracking, but puts ideal seed 1 over 0.1 s at the limit in single support, so 1 stays
    /// the default (docs/control.md).
    #[serde(default = "default_chain_feedback_scale")]
    pub chain_feedback_scale: f64,
}

fn default_chain_feedback_scale() -> f64 {
    1.0
}

fn default_chain_contact_fraction() -> f64 {
    0.03
}

fn default_chain_prior() -> f64 {
    crate::dynamics::control_model::DEFAULT_CHAIN_PRIOR
}

impl Default for PostureSettings {
    fn default() -> Self {
        let w = JointWeights {
            angle: 10000.0,
            rate: 200.0,
            integral: 50000.0,
            effort: 1.0,
        };
        Self {
            legs: w,
            waist: w,
            arms: w,
            feedforward: 1.0,
            friction: FrictionCompensation::default(),
            current_limit_factor: 2.0,
            motor_inertia: true,
            double_support_load: DoubleSupportLoad::default(),
            chain_prior: default_chain_prior(),
            chain_contact_fraction: default_chain_contact_fraction(),
            chain_sole_limits: false,
            chain_feedback_scale: default_chain_feedback_scale(),
        }
    }
}

impl PostureSettings {
    /// Checks every value's domain; the error names the field (relative to the settings).
    pub fn validate(&self) -> Result<(), String> {
        for (group, w) in [
            ("legs", self.legs),
            ("waist", self.waist),
            ("arms", self.arms),
        ] {
            non_negative(&format!("{group}.angle"), w.angle)?;
            non_negative(&format!("{group}.rate"), w.rate)?;
            non_negative(&format!("{group}.integral"), w.integral)?;
            positive(&format!("{group}.effort"), w.effort)?;
        }
        non_negative("feedforward", self.feedforward)?;
        non_negative("chain_prior", self.chain_prior)?;
        if !(0.0..=1.0).contains(&self.chain_contact_fraction) {
            return Err(format!(
                "chain_contact_fraction = {}: must be in [0, 1] (a share of the weight)",
                self.chain_contact_fraction
            ));
        }
        if !(0.0..=1.0).contains(&self.chain_feedback_scale) {
            return Err(format!(
                "chain_feedback_scale = {}: must be in [0, 1] (a share of the feedback)",
                self.chain_feedback_scale
            ));
        }
        if self.chain_prior > 1e6 {
            return Err(format!(
                "chain_prior = {}: must be at most 1e6 (above, the distributed load alone)",
                self.chain_prior
            ));
        }
        let f = &self.friction;
        non_negative("friction.coulomb_nm", f.coulomb_nm)?;
        non_negative("friction.viscous_nms_per_rad", f.viscous_nms_per_rad)?;
        non_negative("friction.epsilon_rate_rad_s", f.epsilon_rate_rad_s)?;
        non_negative("friction.epsilon_error_rad", f.epsilon_error_rad)?;
        if !(self.current_limit_factor > 0.0 && self.current_limit_factor <= 4.0) {
            return Err(format!(
                "current_limit_factor = {}: must be in (0, 4] (Eq. 6.16)",
                self.current_limit_factor
            ));
        }
        Ok(())
    }
}

/// The unsaturated current demand per motor and its parts [A] (each part converted through
/// the same i = (tau / (eta G) + extra) / (n k_t) as the whole, so the parts sum to the demand).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CurrentDemand {
    /// The whole demand before the limit of Eq. (6.17).
    pub demand_a: Actuated,
    /// M(theta) v: the LQR's and the feedforward's acceleration through the blended inertia.
    pub inertial_a: Actuated,
    /// V + G: Coriolis, centrifugal and gravity load of the blended model (6.10).
    pub load_a: Actuated,
    /// The friction compensation of Eq. (6.11).
    pub friction_a: Actuated,
    /// The rotor term G I_m v (our addition: the control model has no motors).
    pub rotor_a: Actuated,
}

/// What the controller wants of each joint in one sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PostureOutput {
    /// The exogenous acceleration v [rad/s^2].
    pub acceleration: Actuated,
    /// Joint torque of Eq. (6.1)/(6.10) with friction compensation [Nm].
    pub torque_nm: Actuated,
    /// Motor current per motor, saturated [A].
    pub current_a: Actuated,
    /// The current was limited.
    pub saturated: [bool; N],
    /// The unsaturated demand and its parts.
    pub demand: CurrentDemand,
}

/// What carries the robot in one sample, as the posture law needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Support {
    /// The right model's weight (Eq. 6.15).
    pub weight: f64,
    /// The ground's vertical force on each foot (right, left) [N], as measured with the feet's
    /// own weight added back, when known: [`DoubleSupportLoad::Constrained`] closes the chain
    /// while both exceed `chain_contact_fraction` of the weight.
    pub ground_n: Option<[f64; 2]>,
    /// The phase estimator says double support.
    pub both_feet: bool,
}

/// The computed-torque posture controller.
#[derive(Clone, Debug)]
pub struct PostureController {
    cm: ControlModel,
    settings: PostureSettings,
    gains: [JointGains; N],
    integral: Actuated,
    m: DofMatrix,
}

impl PostureController {
    /// The controller of the nominal `model`; the gains come from the LQR weights.
    pub fn new(model: &RobotModel, settings: PostureSettings) -> Result<Self, LqrError> {
        let (legs, waist, arms) = (
            joint_gains(&settings.legs)?,
            joint_gains(&settings.waist)?,
            joint_gains(&settings.arms)?,
        );
        let gains = core::array::from_fn(|a| match ACTUATED[a] {
            14..=16 => waist,
            17 | 18 => arms,
            _ => legs,
        });
        Ok(Self {
            cm: ControlModel::new(model)
                .with_double_support_load(settings.double_support_load)
                .with_chain_prior(settings.chain_prior)
                .with_chain_sole_limits(settings.chain_sole_limits),
            settings,
            gains,
            integral: [0.0; N],
            m: DofMatrix::zeros(N),
        })
    }

    /// The gains in use, per actuated joint.
    pub fn gains(&self) -> &[JointGains; N] {
        &self.gains
    }

    /// The settings.
    pub fn settings(&self) -> &PostureSettings {
        &self.settings
    }

    /// Each drive's current limit (`current_limit_factor` x i_N) [A], in [`ACTUATED`] order.
    pub fn current_limits(&self) -> Actuated {
        self.cm.current_limits(self.settings.current_limit_factor)
    }

    /// Forgets the integral action.
    pub fn reset(&mut self) {
        self.integral = [0.0; N];
    }

    /// One sample of period `dt`: references (angle, rate, acceleration), the estimated angles
    /// and rates, and the right model's weight `w` (one foot on the ground, or Eq. 6.10's
    /// double support).
    pub fn step(
        &mut self,
        q_ref: &Actuated,
        qd_ref: &Actuated,
        qdd_ref: &Actuated,
        q: &Actuated,
        qd: &Actuated,
        w: f64,
        dt: f64,
    ) -> PostureOutput {
        let support = Support {
            weight: w,
            ground_n: None,
            both_feet: false,
        };
        self.step_on(q_ref, qd_ref, qdd_ref, q, qd, support, dt)
    }

    /// The acceleration M multiplies in Eq. (6.1): v, with its feedback part (v minus the
    /// feedforward) scaled by `PostureSettings::chain_feedback_scale` while both feet carry.
    fn acceleration_on_m(&self, qdd_ref: &Actuated, v: &Actuated, both_carry: bool) -> Actuated {
        let share = self.settings.chain_feedback_scale;
        // At 1 the printed law bit for bit (ff + (v - ff) may round differently).
        if !both_carry || share == 1.0 {
            return *v;
        }
        core::array::from_fn(|b| {
            let feedforward = self.settings.feedforward * qdd_ref[b];
            feedforward + share * (v[b] - feedforward)
        })
    }

    /// [`Self::step`] told what the feet carry, for [`DoubleSupportLoad::Constrained`].
    pub fn step_on(
        &mut self,
        q_ref: &Actuated,
        qd_ref: &Actuated,
        qdd_ref: &Actuated,
        q: &Actuated,
        qd: &Actuated,
        support: Support,
        dt: f64,
    ) -> PostureOutput {
        let w = support.weight;
        let mut out = PostureOutput::default();
        // The LQR on the decoupled double integrators, Eq. (6.4), with feedforward.
        for a in 0..N {
            let g = &self.gains[a];
            let e = q[a] - q_ref[a];
            out.acceleration[a] = self.settings.feedforward * qdd_ref[a]
                - g.kp * e
                - g.kd * (qd[a] - qd_ref[a])
                - g.ki * self.integral[a];
        }
        // Computed torque, Eq. (6.1) and (6.10).
        let mut load = [0.0; N];
        let eta = self.cm.gear_efficiency;
        let weight_n = self.cm.model().total_mass_kg * self.cm.model().gravity();
        let least = self.settings.chain_contact_fraction * weight_n;
        let both_carry = support
            .ground_n
            .is_some_and(|g| g[0] > least && g[1] > least);
        if self.settings.double_support_load == DoubleSupportLoad::Constrained
            && (support.both_feet || both_carry)
        {
            let scale = self
                .cm
                .inverse_torque_limits(self.settings.current_limit_factor);
            let v = out.acceleration;
            // The prior is Appendix D.2.1's share by the weight factor: the measured forces
            // would feed the law's own torques back (ideal, 250 Hz: it fell within 7 s).
            let prior = [w * weight_n, (1.0 - w) * weight_n];
            self.cm
                .constrained(q, qd, w, &v, &scale, prior, &mut self.m, &mut load);
        } else {
            self.cm.blended(q, qd, w, &mut self.m, &mut load);
        }
        let on_m = self.acceleration_on_m(qdd_ref, &out.acceleration, both_carry);
        for a in 0..N {
            let d = &self.cm.drives[a];
            let inertial: f64 = (0..N).map(|b| self.m.a[a][b] * on_m[b]).sum();
            // The estimate is the reference drive's (App. C); each drive has its share of it.
            let friction = d.friction_scale * self.settings.friction.torque(qd[a], q[a] - q_ref[a]);
            out.torque_nm[a] = inertial + load[a] + friction;
            let parts = &mut out.demand;
            parts.inertial_a[a] = torque_to_current(d, eta, inertial, 0.0);
            parts.load_a[a] = torque_to_current(d, eta, load[a], 0.0);
            parts.friction_a[a] = torque_to_current(d, eta, friction, 0.0);
        }
        for a in 0..N {
            let d = &self.cm.drives[a];
            let inertia = if self.settings.motor_inertia {
                d.motor_inertia * d.gear_ratio * out.acceleration[a]
            } else {
                0.0
            };
            let raw = torque_to_current(d, eta, out.torque_nm[a], inertia);
            out.demand.rotor_a[a] = torque_to_current(d, eta, 0.0, inertia);
            out.demand.demand_a[a] = raw;
            let limit = self.settings.current_limit_factor * d.nominal_current_a;
            let i = if raw.is_finite() {
                raw.clamp(-limit, limit)
            } else {
                0.0
            };
            out.saturated[a] = i != raw;
            out.current_a[a] = i;
            // Anti-windup: no integration while the current is limited.
            if !out.saturated[a] {
                self.integral[a] += (q[a] - q_ref[a]) * dt;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::control_model::DriveConsts;

    #[test]
    fn torque_current_torque_round_trips_and_dual_motors_halve_the_current() {
        let model = RobotModel::thesis();
        let cm = ControlModel::new(&model);
        for d in &cm.drives {
            for tau in [-120.0, -3.0, 0.0, 0.5, 80.0] {
                let i = torque_to_current(d, cm.gear_efficiency, tau, 0.0);
                let back = current_to_torque(d, cm.gear_efficiency, i);
                assert!(
                    (back - tau).abs() < 1e-12 * (1.0 + tau.abs()),
                    "{tau} -> {i} -> {back}"
                );
            }
        }
        // Knee (joint 4, dual motors) vs the same drive with one motor.
        let knee = cm.drives[ACTUATED.iter().position(|&j| j == 3).unwrap()];
        assert_eq!(knee.motors, 2.0);
        let single = DriveConsts {
            motors: 1.0,
            ..knee
        };
        let i2 = torque_to_current(&knee, 0.82, 50.0, 0.0);
        let i1 = torque_to_current(&single, 0.82, 50.0, 0.0);
        assert!((i1 - 2.0 * i2).abs() < 1e-12);
    }

    #[test]
    fn friction_compensation_follows_eq_6_11() {
        let f = FrictionCompensation::default();
        assert_eq!(f.torque(0.1, 0.0), 10.19 + 0.528);
        assert_eq!(f.torque(-0.1, 0.0), -10.19 - 0.528);
        // At rest it pushes towards the reference: theta below theta_ref -> positive.
        assert_eq!(f.torque(0.0, -0.01), 10.19);
        assert_eq!(f.torque(0.0, 0.01), -10.19);
        assert_eq!(f.torque(1e-4, 1e-4), 0.0);
        let off = FrictionCompensation {
            enabled: false,
            ..f
        };
        assert_eq!(off.torque(1.0, 1.0), 0.0);
    }

    #[test]
    fn the_current_saturates_at_twice_nominal_and_stops_the_integrator() {
        let model = RobotModel::thesis();
        let mut c = PostureController::new(&model, PostureSettings::default()).unwrap();
        let q = [0.0; N];
        let mut far = [0.0; N];
        far[2] = 1.0; // a 57 deg step on the right knee: the current must limit
        for _ in 0..10 {
            let out = c.step(&far, &q, &q, &q, &q, 1.0, 0.004);
            for a in 0..N {
                let limit = 2.0 * c.cm.drives[a].nominal_current_a;
                assert!(out.current_a[a].abs() <= limit + 1e-12);
            }
            assert!(out.saturated[2]);
        }
        assert_eq!(c.integral[2], 0.0, "anti-windup");
        // NaN estimates give zero current, never NaN.
        let nan = [f64::NAN; N];
        let out = c.step(&q, &q, &q, &nan, &q, 1.0, 0.004);
        assert!(out.current_a.iter().all(|i| i.is_finite()));
    }

    #[test]
    fn computed_torque_at_rest_is_the_gravity_load() {
        // With zero error and zero acceleration the torque is G(theta) (+ no friction at rest).
        let model = RobotModel::thesis();
        let mut c = PostureController::new(&model, PostureSettings::default()).unwrap();
        let mut q = [0.0; N];
        q[3] = 0.3; // right hip pitch
        let zero = [0.0; N];
        let out = c.step(&q, &zero, &zero, &q, &zero, 1.0, 0.004);
        let mut m = DofMatrix::zeros(N);
        let mut load = [0.0; N];
        ControlModel::new(&model).blended(&q, &zero, 1.0, &mut m, &mut load);
        for a in 0..N {
            assert!((out.torque_nm[a] - load[a]).abs() < 1e-9, "{a}");
        }
        assert!(load.iter().any(|t| t.abs() > 1.0), "the legs carry weight");
    }

    #[test]
    fn the_closed_chain_acts_only_with_both_feet_down() {
        // Constrained changes the torques only while both feet carry; with one foot it is the
        // printed law bit for bit, and with both it asks the drives less.
        let model = RobotModel::thesis();
        let constrained = PostureSettings {
            double_support_load: DoubleSupportLoad::Constrained,
            ..Default::default()
        };
        let mut q = [0.0; N];
        q[1] = 0.05; // right ankle pitch: something to correct
        let q_ref = [0.0; N];
        let zero = [0.0; N];
        let weight_n = model.total_mass_kg * model.gravity();
        let run = |settings: PostureSettings, left_share: f64| {
            let mut c = PostureController::new(&model, settings).unwrap();
            let support = Support {
                weight: 1.0,
                ground_n: Some([(1.0 - left_share) * weight_n, left_share * weight_n]),
                both_feet: false,
            };
            c.step_on(&q_ref, &zero, &zero, &q, &zero, support, 0.004)
        };
        let printed = run(PostureSettings::default(), 0.3);
        // The left foot below 3 % of the weight: the chain is open, the law as printed.
        assert_eq!(
            run(constrained, 0.02),
            run(PostureSettings::default(), 0.02)
        );
        let closed = run(constrained, 0.3);
        let scale = ControlModel::new(&model).inverse_torque_limits(2.0);
        let relative = |out: &PostureOutput| -> f64 {
            (0..N).map(|a| (out.torque_nm[a] * scale[a]).powi(2)).sum()
        };
        assert!(
            relative(&closed) < 0.9 * relative(&printed),
            "{} vs {}",
            relative(&closed),
            relative(&printed)
        );
    }

    #[test]
    fn the_chain_feedback_scale_shrinks_only_the_feedback_and_only_with_both_feet_down() {
        // M (ff + s (v - ff)): with one foot carrying, or at s = 1, the printed law bit for bit;
        // with both carrying the inertial part is the feedforward's plus s times the feedback's.
        let model = RobotModel::thesis();
        let scaled = |s: f64| PostureSettings {
            chain_feedback_scale: s,
            friction: FrictionCompensation {
                enabled: false,
                ..Default::default()
            },
            ..Default::default()
        };
        let mut q = [0.0; N];
        q[1] = 0.05; // right ankle pitch off its reference: feedback
        let q_ref = [0.0; N];
        let zero = [0.0; N];
        let mut qdd_ref = [0.0; N];
        qdd_ref[3] = 0.4; // right hip pitch accelerating: feedforward
        let weight_n = model.total_mass_kg * model.gravity();
        let run = |settings: PostureSettings, left_share: f64, reference: &Actuated| {
            let mut c = PostureController::new(&model, settings).unwrap();
            let support = Support {
                weight: 1.0,
                ground_n: Some([(1.0 - left_share) * weight_n, left_share * weight_n]),
                both_feet: false,
            };
            c.step_on(reference, &zero, &qdd_ref, &q, &zero, support, 0.004)
        };
        assert_eq!(
            run(scaled(0.3), 0.02, &q_ref),
            run(scaled(1.0), 0.02, &q_ref)
        );
        let inertial = |out: &PostureOutput| out.demand.inertial_a;
        let full = inertial(&run(scaled(1.0), 0.3, &q_ref));
        let none = inertial(&run(scaled(0.0), 0.3, &q_ref));
        let part = inertial(&run(scaled(0.3), 0.3, &q_ref));
        // On its reference: no feedback, the same M(q).
        let feedforward_only = inertial(&run(scaled(1.0), 0.3, &q));
        let mut moved = 0;
        for a in 0..N {
            let tol = 1e-9 * (1.0 + full[a].abs());
            assert!((none[a] - feedforward_only[a]).abs() < tol, "{a}: s = 0");
            let expected = none[a] + 0.3 * (full[a] - none[a]);
            assert!(
                (part[a] - expected).abs() < tol,
                "{a}: {} vs {expected}",
                part[a]
            );
            moved += usize::from((full[a] - none[a]).abs() > 1e-3);
        }
        assert!(moved > 0, "the feedback moves some currents");
        let bad = scaled(1.5);
        assert!(bad.validate().unwrap_err().contains("chain_feedback_scale"));
    }
}
