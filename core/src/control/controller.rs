//! The controller block of Figure 6.1 as one value: encoders -> UKF (Chapter 8) -> phase
//! (Section 6.5) -> model weight (Eq. 6.15) -> balance point (Section 6.2) -> balance (6.4) ->
//! posture (6.3, or Appendix E) -> motor currents. It sees sensor readings only, never the
//! plant, and is built from the nominal model, the control parameters and the gait plan.
//!
//! [`Controller`] is the interface every controller of the workbench offers the closed loop;
//! [`ThesisController`] is Chapter 6's, with the posture law of Section 6.3 or of Appendix E.

use super::ControlParams;
use super::balance::{BalanceController, torso_sensitivity};
use super::independent::{DesignPostures, IndependentController};
use super::ken::{FootReading, KenEstimator, KenPhase, potentiometer_rad};
use super::phase::{PhaseEstimator, WeightMode, ZmpSource, force_weight, zmp_source};
use super::posture::{CurrentDemand, PostureController, Support};
use super::stabilizer::{ANKLES, DcmStabilizer, ankle_sensitivity, com_height};
use super::stepping::StepAdjuster;
use super::zmp::{PlannedFeet, ZmpEstimator};
use crate::dynamics::control_model::{
    ACTUATED, ACTUATED_COUNT as N, Actuated, WAIST_PITCH, WAIST_ROLL, actuated_index, actuated_of,
};
use crate::estimator::robot::RobotFilter;
use crate::estimator::tilt::{TiltObservation, measured_up};
use crate::ik::PostureIk;
use crate::kinematics::{JointVector, Root, Wrench};
use crate::math::Vec6;
use crate::model::{RobotModel, TOE_JOINTS};
use crate::readings::SensorReadings;
use crate::support::double_support_weight;
use crate::trajectory::track::ReferenceTrack;
use crate::trajectory::{GaitPlan, ReferenceSample, SupportPhase};
use alloc::boxed::Box;
use alloc::string::{String, ToString};
use alloc::sync::Arc;
use alloc::vec::Vec;
use glam::{DVec2, DVec3};

/// What one control sample decided, and why: the currents and the quantities behind them
/// (for telemetry; the loop does not read them back).
#[derive(Clone, Debug, PartialEq)]
pub struct ControlStep {
    /// Commanded current per motor [A].
    pub current_a: Actuated,
    /// The unsaturated demand and its parts (Appendix E's law has no model terms: only
    /// `demand_a` is set there).
    pub demand: CurrentDemand,
    /// Reference angles with the balance corrections [rad].
    pub q_ref: Actuated,
    /// Estimated joint angles [rad].
    pub q_est: Actuated,
    /// Estimated joint rates [rad/s].
    pub qd_est: Actuated,
    /// Balance corrections of theta_16, theta_17 [rad].
    pub compensation_rad: [f64; 2],
    /// Planned GCoM (x, y) [m].
    pub gcom_ref: [f64; 2],
    /// The balance point used (x, y) [m].
    pub zmp_est: [f64; 2],
    /// Where it came from.
    pub zmp_source: ZmpSource,
    /// Estimated phase.
    pub phase: SupportPhase,
    /// The Ken method's phase the sensors show (an observer, [`super::ken`]).
    pub ken_phase: KenPhase,
    /// Right model weight w (Eq. 6.15).
    pub weight: f64,
    /// The filter's gear stiffness over the model's (1 unless `control/filter/
    /// imu_stiffness_time_s` adapts it).
    pub stiffness_scale: f64,
    /// Each foot's landing offset from its plan (right, left; x, y) [m]: zero unless
    /// `control/stepping` moves it.
    pub step_offset_m: [[f64; 2]; 2],
    /// The dynamic walk's DCM error (x, y) [m]: the step adjustment's (on the stance foot's
    /// model, low-passed) when it is on, else the stabiliser's; zero without either.
    pub dcm_error_m: [f64; 2],
}

/// A controller of the closed loop: one call per control period, from t = 0, with the readings
/// of that instant; it returns the currents to command until the next call.
///
/// ```
/// use aaubot_core::control::{ControlParams, Controller, ControllerKind, ThesisController};
/// use aaubot_core::model::RobotModel;
/// use aaubot_core::readings::SensorReadings;
/// use aaubot_core::trajectory::{GaitParams, GaitPlan};
///
/// let model = RobotModel::thesis();
/// let plan = GaitPlan::new(&model, &GaitParams::default()).unwrap();
/// let params = ControlParams::default();
/// params.validate().unwrap();
/// let mut c = ThesisController::new(
///     &model, &params, ControllerKind::ComputedTorque, plan, 250.0, [[0.0; 6]; 2],
/// )
/// .unwrap();
/// // Readings of a robot hanging at the zero pose: the controller asks for currents.
/// let step = c.step(&SensorReadings::default());
/// assert!(step.current_a.iter().all(|i| i.is_finite()));
/// assert_eq!(c.rate_hz(), 250.0);
/// ```
pub trait Controller: core::fmt::Debug + Send {
    /// A short name for reports.
    fn name(&self) -> &'static str;
    /// The control rate it was built for [Hz].
    fn rate_hz(&self) -> f64;
    /// One control sample.
    fn step(&mut self, readings: &SensorReadings) -> ControlStep;
    /// Samples its estimator refused (the estimate was kept).
    fn faults(&self) -> usize;
    /// For inspection and benchmarks: the concrete controller.
    fn as_any(&self) -> &dyn core::any::Any;
    /// A copy behind a new box (the closed loop is `Clone`).
    fn boxed_clone(&self) -> Box<dyn Controller>;
    /// The plant's true joint angles and rates for the next [`Controller::step`], given by a
    /// simulation only, and used only by a controller set to be evaluated without its
    /// estimator in the loop (`control/filter/in_the_loop = false`, Section 8.4). Ignored by
    /// default.
    fn give_truth(&mut self, _q: &JointVector, _qd: &JointVector) {}
}

impl Clone for Box<dyn Controller> {
    fn clone(&self) -> Self {
        self.boxed_clone()
    }
}

/// The posture law in use: Section 6.3's computed torque + LQR, or Appendix E's independent
/// joint LQRs.
#[derive(Clone, Debug)]
pub enum PostureLaw {
    /// Computed torque + LQR (Section 6.3).
    ComputedTorque(Box<PostureController>),
    /// Independent joint LQRs (Appendix E).
    Independent(Box<IndependentController>),
}

impl PostureLaw {
    /// Currents for the references and the estimates, one sample of `dt`, and the demand behind
    /// them.
    fn currents(
        &mut self,
        reference: [&Actuated; 3],
        q_est: &Actuated,
        qd_est: &Actuated,
        (phase, weight, ground_n): (SupportPhase, f64, [f64; 2]),
        dt: f64,
    ) -> (Actuated, CurrentDemand) {
        let [q_ref, qd_ref, qdd_ref] = reference;
        match self {
            PostureLaw::ComputedTorque(c) => {
                let support = Support {
                    weight,
                    ground_n: Some(ground_n),
                    both_feet: phase == SupportPhase::DoubleSupport,
                };
                let out = c.step_on(q_ref, qd_ref, qdd_ref, q_est, qd_est, support, dt);
                (out.current_a, out.demand)
            }
            PostureLaw::Independent(c) => {
                let out = c.step(q_ref, qd_ref, q_est, qd_est, phase, weight, dt);
                // Its feedforward is the joint's gravity hold: the load part.
                let demand = CurrentDemand {
                    demand_a: out.demand_a,
                    load_a: out.feedforward_a,
                    ..CurrentDemand::default()
                };
                (out.current_a, demand)
            }
        }
    }
}

/// The inputs of the last control sample's estimator and controller (for benchmarks and
/// inspection).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LastSample {
    /// Currents the filter was given (applied during the previous period) [A].
    pub filter_current_a: Actuated,
    /// Motor angles from the encoders [rad].
    pub motor_angle_rad: Actuated,
    /// Motor rates from the encoders [rad/s].
    pub motor_rate_rad_s: Actuated,
    /// Right model weight.
    pub weight: f64,
    /// References (with the balance corrections) and their rates and accelerations.
    pub q_ref: Actuated,
    /// Reference rates [rad/s].
    pub qd_ref: Actuated,
    /// Reference accelerations [rad/s^2].
    pub qdd_ref: Actuated,
}

/// Which posture law [`ThesisController::new`] builds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// Computed torque + LQR (Section 6.3).
    ComputedTorque,
    /// Independent joint LQRs (Appendix E).
    IndependentJoint,
}

/// The controller of Chapter 6.
#[derive(Clone, Debug)]
pub struct ThesisController {
    model: RobotModel,
    params: ControlParams,
    rate_hz: f64,
    /// The references, planned ZMP and feet of every control sample (shared with the loop
    /// that runs it: megabytes at the control rate).
    track: Arc<ReferenceTrack>,
    filter: RobotFilter,
    /// The IMU tilt observation, when the filter uses it (`control/filter/imu_tilt`).
    tilt: Option<TiltObservation>,
    posture: PostureLaw,
    balance: BalanceController,
    phase: PhaseEstimator,
    ken: KenEstimator,
    zmp: ZmpEstimator,
    tick: usize,
    /// Currents commanded at the last sample (the filter's input at the next one).
    current: Actuated,
    faults: usize,
    last: LastSample,
    /// Standing instead of walking: the step on the balance reference (x, y) [m] and when.
    standing: Option<([f64; 2], f64)>,
    /// The DCM stabiliser of a dynamic walk, and the GCoM's sensitivity to the ankles.
    stabilizer: Option<(DcmStabilizer, [[f64; 2]; 2])>,
    /// The dynamic walk's step adjustment and the IK that solves its legs again.
    stepping: Option<(StepAdjuster, Box<PostureIk>)>,
    /// The true angles and rates for the next sample when the filter is out of the loop.
    truth: Option<(Actuated, Actuated)>,
}

impl ThesisController {
    /// The controller for the static gait `plan` on the nominal `model`, at `rate_hz`, with
    /// the FTS zero points `fts_zero` taken at start-up; `params` must have been validated
    /// ([`ControlParams::validate`]).
    pub fn new(
        model: &RobotModel,
        params: &ControlParams,
        kind: ControllerKind,
        plan: GaitPlan,
        rate_hz: f64,
        fts_zero: [Vec6; 2],
    ) -> Result<Self, String> {
        let track = ReferenceTrack::of_gait(&plan, rate_hz)
            .map_err(|e| alloc::format!("gait reference at t = {:.2} s: {}", e.time_s, e.reason))?;
        Self::following(model, params, kind, Arc::new(track), fts_zero)
    }

    /// The controller following `track` (a static gait's or a dynamic walk's) at the track's
    /// rate; otherwise as [`ThesisController::new`].
    pub fn following(
        model: &RobotModel,
        params: &ControlParams,
        kind: ControllerKind,
        track: Arc<ReferenceTrack>,
        fts_zero: [Vec6; 2],
    ) -> Result<Self, String> {
        let rate_hz = track.rate_hz();
        let q0 = track.first().reference.sample.q;
        let mut filter_settings = params.filter;
        filter_settings.dt_s = 1.0 / rate_hz;
        let mut filter = RobotFilter::new(model, &filter_settings, &actuated_of(&q0), 1.0)
            .map_err(|e| e.to_string())?;
        filter.set_double_support_load(params.posture.double_support_load);
        let posture = match kind {
            ControllerKind::ComputedTorque => PostureLaw::ComputedTorque(Box::new(
                PostureController::new(model, params.posture).map_err(|e| e.to_string())?,
            )),
            ControllerKind::IndependentJoint => {
                // Designed in the middles of the phases (Appendix E: of the SSP-R only).
                let ticks = track.design_ticks();
                let posture = |k: usize| actuated_of(&track.at(k).reference.sample.q);
                let postures = DesignPostures {
                    right: posture(ticks.right),
                    double: posture(ticks.double),
                    left: posture(ticks.left),
                };
                PostureLaw::Independent(Box::new(
                    IndependentController::new(model, params.independent, &postures)
                        .map_err(|e| e.to_string())?,
                ))
            }
        };
        let balance = BalanceController::new(params.balance, torso_sensitivity(model, &q0));
        let weight_n = model.total_mass_kg * model.gravity();
        let zmp = ZmpEstimator::new(model, fts_zero, params.phase.left_fts_defective)
            .with_foot_weight(params.phase.foot_weight_compensation);
        let phase = PhaseEstimator::new(params.phase, weight_n, SupportPhase::DoubleSupport)
            .with_foot_weight(zmp.weight_below_sensors_n());
        let stabilizer = (params.stabilizer.enabled && !track.repeats()).then(|| {
            (
                DcmStabilizer::new(params.stabilizer, com_height(model, &q0), model.gravity()),
                ankle_sensitivity(model, &q0),
            )
        });
        let stepping = match &stabilizer {
            Some((s, _)) if params.stepping.enabled => Some((
                StepAdjuster::new(params.stepping, s.omega()),
                Box::new(PostureIk::new(model).map_err(|e| e.0)?),
            )),
            _ => None,
        };
        Ok(Self {
            model: model.clone(),
            params: params.clone(),
            rate_hz,
            track,
            filter,
            tilt: (params.filter.imu_stiffness_time_s > 0.0).then(|| TiltObservation::new(model)),
            posture,
            balance,
            ken: KenEstimator::new(model, params.phase.ken),
            phase,
            zmp,
            tick: 0,
            current: [0.0; N],
            faults: 0,
            last: LastSample::default(),
            standing: None,
            stabilizer,
            stepping,
            truth: None,
        })
    }

    /// Stands at the gait's first posture instead of walking (Section 6.4's standstill): the
    /// references hold still, the feet stay where they start, and from `at_s` the balance
    /// reference (planned GCoM and ZMP) is `step_m` (x, y) further on (Figures 6.9/6.10).
    pub fn stand(mut self, step_m: [f64; 2], at_s: f64) -> Self {
        self.standing = Some((step_m, at_s));
        self
    }

    /// The balance reference's offset at tick `k` when standing (zero walking).
    fn stand_offset(&self, k: usize) -> Option<DVec2> {
        let (step, at) = self.standing?;
        let t = k as f64 / self.rate_hz;
        Some(if t >= at {
            DVec2::new(step[0], step[1])
        } else {
            DVec2::ZERO
        })
    }

    /// The dynamic walk's step adjustment, when it is on (`control/stepping/enabled`).
    pub fn step_adjuster(&self) -> Option<&StepAdjuster> {
        self.stepping.as_ref().map(|(s, _)| s)
    }

    /// The estimator.
    pub fn filter(&self) -> &RobotFilter {
        &self.filter
    }

    /// The computed-torque posture controller, when it is the one in use.
    pub fn posture_controller(&self) -> Option<&PostureController> {
        match &self.posture {
            PostureLaw::ComputedTorque(c) => Some(c),
            PostureLaw::Independent(_) => None,
        }
    }

    /// The inputs of the last sample's estimator and controller.
    pub fn last_sample(&self) -> &LastSample {
        &self.last
    }

    /// The reference it follows.
    pub fn track(&self) -> &ReferenceTrack {
        &self.track
    }

    /// The parameters it was built with.
    pub fn params(&self) -> &ControlParams {
        &self.params
    }

    /// The reference sample of tick `k`, its planned ZMP and feet: the track's, or its first
    /// at rest when standing (the ZMP then the GCoM), with the step on the balance reference.
    fn reference(&self, k: usize) -> (ReferenceSample, DVec2, [glam::DVec3; 2]) {
        if let Some(offset) = self.stand_offset(k) {
            let first = self.track.first();
            let mut r = first.reference.clone();
            r.qd = [0.0; crate::model::NUM_JOINTS];
            r.qdd = [0.0; crate::model::NUM_JOINTS];
            r.sample.gcom += offset;
            let zmp = r.sample.gcom;
            return (r, zmp, first.feet);
        }
        let s = self.track.at(k);
        (s.reference, s.zmp, s.feet)
    }

    /// The step adjustment at this tick, for the GCoM estimated on each foot's model `gcom`
    /// (right, left) and the planned `gcom_ref`: each landing moved by the DCM error
    /// (`control::stepping`), and the change of the references (angles, rates,
    /// accelerations) that it asks of the legs; none when it is off, standing, or on a track
    /// without poses (the static gait).
    fn step_adjustment(&mut self, gcom: [DVec2; 2], gcom_ref: DVec2) -> Option<[JointVector; 3]> {
        let (stepper, ik) = self.stepping.as_mut()?;
        if self.standing.is_some() {
            return None;
        }
        let k = self.tick;
        let around = [k.saturating_sub(1), k, k + 1].map(|t| {
            let s = self.track.at(t);
            s.poses.map(|p| (p, s.reference.sample.q, t))
        });
        let [Some(before), Some(now), Some(after)] = around else {
            return None;
        };
        stepper.update(&now.0, k, self.rate_hz, gcom, gcom_ref);
        Some(stepper.reference_change(ik, [before, now, after], self.rate_hz))
    }

    /// Eq. (6.15): the right model's weight, 1 in SSP-R, 0 in SSP-L, and in double support
    /// from the model GCoM between the soles (or from the foot forces, or 1/2, by setting).
    /// The filter's gear stiffness adapted to the torso IMU's tilt
    /// (`control/filter/imu_stiffness_time_s`; not in the thesis), standing on the foot the
    /// right model's weight `w` says carries the robot (the right one if w >= 0.5, as the
    /// balance point's model GCoM), while that foot's sensor says it carries at least
    /// `imu_stiffness_min_load` of the weight. Nothing when it is off.
    fn adapt_stiffness(&mut self, readings: &SensorReadings, w: f64, fz: [f64; 2]) {
        let Some(tilt) = self.tilt.as_mut() else {
            return;
        };
        let [right, left] = self.phase.ground_forces_n(fz[0], fz[1]);
        let (stance, stance_n) = if w >= 0.5 {
            (Root::RightFoot, right)
        } else {
            (Root::LeftFoot, left)
        };
        let f = &self.params.filter;
        let weight_n = self.model.total_mass_kg * self.model.gravity();
        if !(stance_n >= f.imu_stiffness_min_load * weight_n) {
            return;
        }
        let [roll, pitch, _] = readings.imu_euler_deg;
        let measured = measured_up(roll.to_radians(), pitch.to_radians());
        let gain = (1.0 / (self.rate_hz * f.imu_stiffness_time_s)).min(1.0);
        let (deadband, limits) = (f.imu_stiffness_deadband_rad, f.imu_stiffness_limits);
        self.filter
            .adapt_stiffness(tilt, measured, stance, gain, deadband, limits);
    }

    /// The Ken method's phase from the loads, the toe potentiometers and the CoPs along the
    /// soles (the previous estimate's angles only place the feet's weight, when compensated).
    fn ken_phase(
        &mut self,
        readings: &SensorReadings,
        wrenches: &[Wrench; 2],
        feet: &PlannedFeet<'_>,
    ) -> KenPhase {
        let q_prev = self.filter.angles();
        let cops = self.zmp.sole_cop_x(&q_prev, wrenches, feet);
        let s = &self.model.params().sensors;
        let loaded = self.phase.loaded();
        let reading = |f: usize, toe_joint: usize| FootReading {
            loaded: loaded[f],
            toe_rad: potentiometer_rad(
                readings.potentiometer[toe_joint],
                u32::from(s.potentiometer_bits),
                s.potentiometer_span_rad,
            ),
            cop_x_m: cops[f],
        };
        let feet = [0, 1].map(|f| reading(f, TOE_JOINTS[f]));
        self.ken.update(&feet, 1.0 / self.rate_hz)
    }

    fn weight(&mut self, phase: SupportPhase, feet: &PlannedFeet<'_>, fz: [f64; 2]) -> f64 {
        match phase {
            SupportPhase::RightSupport => 1.0,
            SupportPhase::LeftSupport => 0.0,
            SupportPhase::DoubleSupport => match self.params.phase.weight_mode {
                WeightMode::Gcom => {
                    // The model GCoM from the previous estimate decides the weight.
                    let q_prev = self.filter.angles();
                    let g = self.zmp.model_gcom(&q_prev, feet, 0.5);
                    double_support_weight(
                        g,
                        &self.track.foot_outline(feet.right_toe),
                        &self.track.foot_outline(feet.left_toe),
                    )
                }
                WeightMode::Forces => {
                    let [right, left] = self.phase.ground_forces_n(fz[0], fz[1]);
                    force_weight(right, left)
                }
                WeightMode::Half => 0.5,
            },
        }
    }

    /// Section 6.2: the balance point and what it is compared with. Like with like: a measured
    /// CoP against the planned ZMP, the model GCoM against the planned GCoM (they differ while
    /// the robot accelerates).
    fn balance_point(
        &mut self,
        q_est: &Actuated,
        wrenches: &[crate::kinematics::Wrench; 2],
        phase: SupportPhase,
        feet: &PlannedFeet<'_>,
        weight: f64,
        gcom_ref: DVec2,
        zmp_ref: DVec2,
    ) -> (DVec2, DVec2, ZmpSource) {
        let settings = &self.params.phase;
        let mut source = zmp_source(
            phase,
            settings.left_fts_defective,
            settings.double_support_y,
        );
        let gcom_est = self.zmp.model_gcom(q_est, feet, weight);
        let (zmp, reference) = match source {
            ZmpSource::ModelGcom => (gcom_est, gcom_ref),
            _ => match self.zmp.measured_cop(q_est, wrenches, phase, feet) {
                None => {
                    source = ZmpSource::ModelGcom;
                    (gcom_est, gcom_ref)
                }
                Some(p) if source == ZmpSource::SplitForces => (
                    DVec2::new(gcom_est.x, p.y),
                    DVec2::new(gcom_ref.x, zmp_ref.y),
                ),
                Some(p) => (p, zmp_ref),
            },
        };
        (zmp, reference, source)
    }
}

impl Controller for ThesisController {
    fn name(&self) -> &'static str {
        match self.posture {
            PostureLaw::ComputedTorque(_) => "computed-torque",
            PostureLaw::Independent(_) => "independent-joint",
        }
    }

    fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    fn step(&mut self, readings: &SensorReadings) -> ControlStep {
        let dt = 1.0 / self.rate_hz;
        let (motor_angle, motor_rate) = encoders(&self.model, readings);
        // Phase from the foot forces the FTS measure. Before the first plant step there are no
        // contact forces to read: keep the initial phase (double support).
        let wrenches = self.zmp.wrenches(readings);
        let fz = [wrenches[0].force_n.z, wrenches[1].force_n.z];
        let phase = if self.tick == 0 {
            self.phase.phase()
        } else {
            self.phase.update(fz[0], fz[1])
        };
        let (reference, zmp_ref, [mut right_toe, mut left_toe]) = self.reference(self.tick);
        // The feet stand where the step adjustment put them.
        if let Some((stepper, _)) = &self.stepping {
            let [r, l] = stepper.offsets();
            right_toe += DVec3::new(r.x, r.y, 0.0);
            left_toe += DVec3::new(l.x, l.y, 0.0);
        }
        let defective_dsp =
            self.params.phase.left_fts_defective && phase == SupportPhase::DoubleSupport;
        let left_outline = if defective_dsp {
            self.track.foot_outline(left_toe)
        } else {
            Vec::new()
        };
        let feet = PlannedFeet {
            right_toe,
            left_toe,
            left_outline: &left_outline,
        };
        let weight = self.weight(phase, &feet, fz);
        let ken_phase = self.ken_phase(readings, &wrenches, &feet);
        // Estimation (Chapter 8), with the currents applied during the last period.
        self.last.filter_current_a = self.current;
        self.last.motor_angle_rad = motor_angle;
        self.last.motor_rate_rad_s = motor_rate;
        self.last.weight = weight;
        if self.tick > 0
            && self
                .filter
                .step(&self.current, &motor_angle, &motor_rate, weight)
                .is_err()
        {
            self.faults += 1;
        }
        if self.tick > 0 {
            self.adapt_stiffness(readings, weight, fz);
        }
        let q_est = self.filter.angles();
        let qd_est = self.filter.rates();
        // What the controller acts on: the estimate, or in Section 8.4's evaluation the truth.
        let (q_act, qd_act) = match self.truth.take() {
            Some(truth) if !self.params.filter.in_the_loop => truth,
            _ => (q_est, qd_est),
        };
        // Balance (Section 6.4) on the balance point of Section 6.2.
        // A dynamic walk moved onto an adjusted landing: its GCoM and ZMP go with it.
        let shift = self
            .stepping
            .as_ref()
            .map_or(DVec2::ZERO, |(s, _)| s.shift_at(self.tick));
        let gcom_ref = reference.sample.gcom + shift;
        let zmp_ref = zmp_ref + shift;
        let (zmp, balance_ref, source) =
            self.balance_point(&q_act, &wrenches, phase, &feet, weight, gcom_ref, zmp_ref);
        // A dynamic walk's DCM stabiliser takes the waist loop's place: that loop's slow PI on
        // the GCoM is for a quasi-static gait (docs/dynamic.md).
        let comp = if self.stabilizer.is_some() {
            [0.0, 0.0]
        } else {
            self.balance
                .step([balance_ref.x, balance_ref.y], [zmp.x, zmp.y], dt)
        };
        // Posture (Section 6.3 / Appendix E), the corrections on the waist references.
        let mut q_ref = actuated_of(&reference.sample.q);
        let mut qd_ref = actuated_of(&reference.qd);
        let mut qdd_ref = actuated_of(&reference.qdd);
        q_ref[PITCH_SLOT] += comp[0];
        q_ref[ROLL_SLOT] += comp[1];
        let mut on_each_foot = [DVec2::ZERO; 2];
        if let Some((stabilizer, sensitivity)) = &mut self.stabilizer {
            let right = self.zmp.model_gcom(&q_act, &feet, 1.0);
            let left = self.zmp.model_gcom(&q_act, &feet, 0.0);
            on_each_foot = [right, left];
            let gcom = right * weight + left * (1.0 - weight);
            let turn = stabilizer.corrections(gcom, gcom_ref, weight, sensitivity, dt);
            for side in 0..2 {
                for k in 0..2 {
                    if let Some(a) = actuated_index(ANKLES[side][k]) {
                        q_ref[a] += turn[side][k];
                    }
                }
            }
        }
        if let Some(change) = self.step_adjustment(on_each_foot, gcom_ref) {
            for (r, c) in [&mut q_ref, &mut qd_ref, &mut qdd_ref]
                .into_iter()
                .zip(change)
            {
                for (a, d) in r.iter_mut().zip(actuated_of(&c)) {
                    *a += d;
                }
            }
        }
        self.last.q_ref = q_ref;
        self.last.qd_ref = qd_ref;
        self.last.qdd_ref = qdd_ref;
        let (current, demand) = self.posture.currents(
            [&q_ref, &qd_ref, &qdd_ref],
            &q_act,
            &qd_act,
            (
                phase,
                weight,
                self.phase.ground_forces_with_feet_n(fz[0], fz[1]),
            ),
            dt,
        );
        self.current = current;
        self.tick += 1;
        ControlStep {
            current_a: current,
            demand,
            q_ref,
            q_est,
            qd_est,
            compensation_rad: comp,
            gcom_ref: [gcom_ref.x, gcom_ref.y],
            zmp_est: [zmp.x, zmp.y],
            zmp_source: source,
            phase,
            ken_phase,
            weight,
            stiffness_scale: self.filter.stiffness_scale(),
            step_offset_m: self
                .stepping
                .as_ref()
                .map_or([[0.0; 2]; 2], |(s, _)| s.offsets().map(|o| o.to_array())),
            dcm_error_m: match (&self.stepping, &self.stabilizer) {
                (Some((s, _)), _) => s.dcm_error().to_array(),
                (None, Some((s, _))) => s.dcm_error().to_array(),
                (None, None) => [0.0; 2],
            },
        }
    }

    fn faults(&self) -> usize {
        self.faults
    }

    fn as_any(&self) -> &dyn core::any::Any {
        self
    }

    fn boxed_clone(&self) -> Box<dyn Controller> {
        Box::new(self.clone())
    }

    fn give_truth(&mut self, q: &JointVector, qd: &JointVector) {
        self.truth = Some((actuated_of(q), actuated_of(qd)));
    }
}

/// Where the balance corrections go in the actuated-joint vectors.
const PITCH_SLOT: usize = match actuated_index(WAIST_PITCH) {
    Some(a) => a,
    None => panic!("the waist pitch is actuated"),
};
const ROLL_SLOT: usize = match actuated_index(WAIST_ROLL) {
    Some(a) => a,
    None => panic!("the waist roll is actuated"),
};

/// Motor angle [rad] (middle of the count) and rate [rad/s] from the encoder readings.
pub fn encoders(model: &RobotModel, r: &SensorReadings) -> (Actuated, Actuated) {
    let qc = f64::from(model.params().sensors.encoder_quadcounts_per_rev);
    let angle = core::array::from_fn(|a| {
        (f64::from(r.encoder_qc[ACTUATED[a]]) + 0.5) * core::f64::consts::TAU / qc
    });
    let rate = core::array::from_fn(|a| {
        f64::from(r.motor_rpm[ACTUATED[a]]) * core::f64::consts::TAU / 60.0
    });
    (angle, rate)
}
