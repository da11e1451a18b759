//! The closed loop and the system-test scenarios of Chapter 9.
//!
//! The plant runs at its physics rate (2 kHz); the estimator and the controllers run at the
//! control rate (250 Hz), seeing only sensor readings: encoder counts and speeds, the FTS strain
//! signals (through the calibration and the start-up zero point) and the currents they command
//! themselves. Never the plant state. Each scenario is one gait cycle (30 s, two steps) from
//! double support with the GCoM over the right foot; its perturbation changes the plant only,
//! the controller and the filter keep the nominal model, as in the thesis.

use crate::control::balance::{BalanceController, BalanceSettings};
use crate::control::independent::{IndependentController, IndependentSettings};
use crate::control::phase::{
    PhaseEstimator, PhaseSettings, WeightMode, ZmpSource, force_weight, zmp_source,
};
use crate::control::posture::{PostureController, PostureSettings};
use crate::dynamics::control_model::{
    ACTUATED, ACTUATED_COUNT as N, Actuated, WAIST_PITCH, WAIST_ROLL, actuated_index, actuated_of,
    to_joints,
};
use crate::estimator::robot::{FilterSettings, RobotFilter};
use crate::fts::wrench_from_strain;
use crate::io::bus::serial::SerialDevices;
use crate::io::bus::{BusSettings, BusStats, Host, RobotBus};
use crate::io::xsens::Orientation;
use crate::kinematics::{
    JointVector, KinematicsData, Root, center_of_mass, cop_from_wrench, forward_kinematics,
};
use crate::math::Pose;
use crate::model::{LINK_TORSO, NUM_JOINTS, RobotModel};
use crate::plant::sensors::{SensorReadings, SensorSettings, Sensors};
use crate::plant::{Plant, PlantOutputs, PlantSettings, PlantState};
use crate::support::double_support_weight;
use crate::trajectory::{GaitParams, GaitPlan, ReferenceSample, SupportPhase};
use alloc::boxed::Box;
use alloc::format;
use alloc::string::{String, ToString};
use alloc::vec::Vec;
use glam::{DMat3, DVec2, DVec3};

/// Where the mass the drawings miss (Section 5.3.1, about 6 kg) is put in the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MassPlacement {
    /// Over thighs, shins and torso by their mass (the nominal model).
    Nominal,
    /// All in the torso: about 4 kg moves from the legs to the torso.
    Torso,
    /// All in the thighs and shins: about 2 kg moves from the torso to the legs.
    Legs,
}

/// Which posture controller closes the loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// Computed torque + LQR (Section 6.3).
    ComputedTorque,
    /// Independent joint LQRs (Appendix E).
    IndependentJoint,
}

/// How a scenario's plant differs from the nominal model.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Perturbation {
    /// Mass distribution (Section 9.1).
    pub mass: MassPlacement,
    /// Gear stiffness K_g factor (Section 8.4: x10, /10).
    pub gear_stiffness_factor: f64,
    /// Coulomb friction factor (Section 9.2.3: +-10 %).
    pub coulomb_factor: f64,
}

impl Default for Perturbation {
    fn default() -> Self {
        Self {
            mass: MassPlacement::Nominal,
            gear_stiffness_factor: 1.0,
            coulomb_factor: 1.0,
        }
    }
}

/// A named system test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScenarioSpec {
    /// Name for `aaubot run --scenario`.
    pub name: &'static str,
    /// One line on what it tests.
    pub what: &'static str,
    /// The plant's perturbation.
    pub perturbation: Perturbation,
    /// The controller.
    pub controller: ControllerKind,
}

const fn spec(
    name: &'static str,
    what: &'static str,
    mass: MassPlacement,
    gear: f64,
    coulomb: f64,
    controller: ControllerKind,
) -> ScenarioSpec {
    ScenarioSpec {
        name,
        what,
        perturbation: Perturbation {
            mass,
            gear_stiffness_factor: gear,
            coulomb_factor: coulomb,
        },
        controller,
    }
}

/// The scenarios of Chapter 9 and the Appendix E controller.
pub const SCENARIOS: [ScenarioSpec; 8] = [
    spec(
        "ideal",
        "nominal plant (Section 9.2.1)",
        MassPlacement::Nominal,
        1.0,
        1.0,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "mass-to-torso",
        "the missing mass all in the torso: ~4 kg from the legs (9.2.2)",
        MassPlacement::Torso,
        1.0,
        1.0,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "mass-to-legs",
        "the missing mass all in the legs: ~2 kg from the torso (9.2.2)",
        MassPlacement::Legs,
        1.0,
        1.0,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "gear-stiff-x10",
        "gear stiffness K_g x 10 (8.4)",
        MassPlacement::Nominal,
        10.0,
        1.0,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "gear-stiff-div10",
        "gear stiffness K_g / 10 (8.4)",
        MassPlacement::Nominal,
        0.1,
        1.0,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "coulomb-plus10",
        "Coulomb friction +10 % (9.2.3)",
        MassPlacement::Nominal,
        1.0,
        1.1,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "coulomb-minus10",
        "Coulomb friction -10 % (9.2.3)",
        MassPlacement::Nominal,
        1.0,
        0.9,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "independent-joint",
        "nominal plant, the independent-joint LQRs of Appendix E",
        MassPlacement::Nominal,
        1.0,
        1.0,
        ControllerKind::IndependentJoint,
    ),
];

/// The scenario called `name`.
pub fn scenario(name: &str) -> Option<&'static ScenarioSpec> {
    SCENARIOS.iter().find(|s| s.name == name)
}

/// Every setting of a closed-loop run.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopSettings {
    /// Control rate [Hz] (250; 400 and 500 on request).
    pub control_rate_hz: f64,
    /// The gait.
    pub gait: GaitParams,
    /// Estimator tuning (its `dt_s` is set from the control rate).
    pub filter: FilterSettings,
    /// Posture controller.
    pub posture: PostureSettings,
    /// Appendix E controller.
    pub independent: IndependentSettings,
    /// Balance controller.
    pub balance: BalanceSettings,
    /// Phase estimator (and the defective left FTS flag).
    pub phase: PhaseSettings,
    /// Plant.
    pub plant: PlantSettings,
    /// Sensor noise.
    pub sensors: SensorSettings,
    /// Route the drives' readings and commands through simulated CAN frames (`None`: read
    /// the sensor models directly).
    pub bus: Option<BusSettings>,
    /// Give the direct path the devices' resolutions: currents in the EPOS's mA, strains in
    /// the Lorenz amplifiers' counts. The frame path always has them; with this set the two
    /// paths give bit-identical runs (tests/tests/buses.rs).
    pub device_units: bool,
}

impl Default for LoopSettings {
    fn default() -> Self {
        Self {
            control_rate_hz: 250.0,
            gait: GaitParams::default(),
            filter: FilterSettings::default(),
            posture: PostureSettings::default(),
            independent: IndependentSettings::default(),
            balance: BalanceSettings::default(),
            phase: PhaseSettings::default(),
            plant: PlantSettings::default(),
            sensors: SensorSettings::default(),
            bus: None,
            device_units: false,
        }
    }
}

/// The tunable part of [`LoopSettings`] as one serialisable value: what the viewer's control
/// panel and presets edit.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlParams {
    /// Posture controller (Section 6.3).
    pub posture: PostureSettings,
    /// Balance controller (Section 6.4).
    pub balance: BalanceSettings,
    /// Estimator (Section 8.3; `dt_s` follows the control rate).
    pub filter: FilterSettings,
    /// Phase estimator and the defective left FTS flag.
    pub phase: PhaseSettings,
    /// Appendix E controller.
    pub independent: IndependentSettings,
}

impl ControlParams {
    /// Checks every value's domain; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let nonneg = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(format!("{name} = {v}: must be finite and >= 0"))
            }
        };
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} = {v}: must be finite and > 0"))
            }
        };
        let p = &self.posture;
        for (group, w) in [("legs", p.legs), ("waist", p.waist), ("arms", p.arms)] {
            nonneg(&format!("posture.{group}.angle"), w.angle)?;
            nonneg(&format!("posture.{group}.rate"), w.rate)?;
            nonneg(&format!("posture.{group}.integral"), w.integral)?;
            positive(&format!("posture.{group}.effort"), w.effort)?;
        }
        nonneg("posture.feedforward", p.feedforward)?;
        nonneg("posture.friction.coulomb_nm", p.friction.coulomb_nm)?;
        nonneg(
            "posture.friction.viscous_nms_per_rad",
            p.friction.viscous_nms_per_rad,
        )?;
        nonneg(
            "posture.friction.epsilon_rate_rad_s",
            p.friction.epsilon_rate_rad_s,
        )?;
        nonneg(
            "posture.friction.epsilon_error_rad",
            p.friction.epsilon_error_rad,
        )?;
        if !(p.current_limit_factor > 0.0 && p.current_limit_factor <= 4.0) {
            return Err(format!(
                "posture.current_limit_factor = {}: must be in (0, 4] (Eq. 6.16)",
                p.current_limit_factor
            ));
        }
        let b = &self.balance;
        for k in 0..2 {
            nonneg(&format!("balance.kp_rad_per_m/{k}"), b.kp_rad_per_m[k])?;
            nonneg(&format!("balance.ki_rad_per_m_s/{k}"), b.ki_rad_per_m_s[k])?;
        }
        nonneg("balance.limit_rad", b.limit_rad)?;
        nonneg("balance.filter_time_constant_s", b.filter_time_constant_s)?;
        nonneg("balance.start_delay_s", b.start_delay_s)?;
        let f = &self.filter;
        for (k, q) in f.process_noise.iter().enumerate() {
            positive(&format!("filter.process_noise/{k}"), *q)?;
        }
        for (k, r) in f.observation_noise.iter().enumerate() {
            positive(&format!("filter.observation_noise/{k}"), *r)?;
        }
        positive("filter.initial_covariance", f.initial_covariance)?;
        nonneg("filter.dead_zone_rad_s", f.dead_zone_rad_s)?;
        crate::estimator::Weights::new(68, &f.ukf).map_err(|_| {
            "filter.ukf: alpha and kappa must give alpha^2 (n + kappa) > 0".to_string()
        })?;
        let ph = &self.phase;
        if !(ph.off_fraction >= 0.0 && ph.off_fraction < ph.on_fraction && ph.on_fraction <= 1.0) {
            return Err(format!(
                "phase: need 0 <= off_fraction ({}) < on_fraction ({}) <= 1",
                ph.off_fraction, ph.on_fraction
            ));
        }
        let i = &self.independent;
        nonneg("independent.angle", i.angle)?;
        nonneg("independent.rate", i.rate)?;
        nonneg("independent.integral", i.integral)?;
        positive("independent.effort", i.effort)?;
        nonneg("independent.feedforward", i.feedforward)?;
        if !(i.current_limit_factor > 0.0 && i.current_limit_factor <= 4.0) {
            return Err("independent.current_limit_factor: must be in (0, 4]".into());
        }
        Ok(())
    }

    /// Loop settings with these parameters and everything else at its default.
    pub fn loop_settings(&self, gait: &GaitParams) -> LoopSettings {
        LoopSettings {
            gait: gait.clone(),
            filter: self.filter,
            posture: self.posture,
            independent: self.independent,
            balance: self.balance,
            phase: self.phase,
            ..Default::default()
        }
    }
}

/// One control sample of telemetry.
#[derive(Clone, Debug, PartialEq)]
pub struct Telemetry {
    /// Time [s].
    pub time_s: f64,
    /// Reference angles with the balance corrections [rad].
    pub q_ref: Actuated,
    /// True joint angles (plant) [rad].
    pub q: Actuated,
    /// Estimated joint angles [rad].
    pub q_est: Actuated,
    /// True joint rates (plant) [rad/s].
    pub qd: Actuated,
    /// Estimated joint rates [rad/s].
    pub qd_est: Actuated,
    /// Commanded current per motor [A].
    pub current_a: Actuated,
    /// Balance corrections of theta_16, theta_17 [rad].
    pub compensation_rad: [f64; 2],
    /// Planned GCoM (x, y) [m].
    pub gcom_ref: [f64; 2],
    /// True GCoM of the plant (x, y) [m].
    pub gcom: [f64; 2],
    /// The balance point the controller used (x, y) [m] and where it came from.
    pub zmp_est: [f64; 2],
    /// Its source.
    pub zmp_source: ZmpSource,
    /// Estimated phase.
    pub phase: SupportPhase,
    /// Planned phase.
    pub phase_plan: SupportPhase,
    /// Right model weight w.
    pub weight: f64,
    /// Vertical foot forces of the plant (right, left) [N].
    pub foot_force_n: [f64; 2],
    /// Signed distance of the true GCoM to the true support polygon [m].
    pub margin_m: f64,
    /// Pelvis position in the world [m].
    pub pelvis_m: [f64; 3],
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

/// Why a run stopped early.
#[derive(Clone, Debug, PartialEq)]
pub enum LoopError {
    /// The gait, the model or a setting was refused.
    Setup(String),
}

impl core::fmt::Display for LoopError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LoopError::Setup(s) => write!(f, "{s}"),
        }
    }
}

/// The model of the plant for a perturbation of the nominal `model`.
pub fn perturbed_model(model: &RobotModel, p: &Perturbation) -> Result<RobotModel, String> {
    let mut params = model.params().clone();
    match p.mass {
        MassPlacement::Nominal => {}
        MassPlacement::Torso | MassPlacement::Legs => {
            let torso = p.mass == MassPlacement::Torso;
            for (k, l) in params.links.iter_mut().enumerate() {
                if l.mass_corrected {
                    l.mass_corrected = (k == LINK_TORSO) == torso;
                }
            }
        }
    }
    if !(p.gear_stiffness_factor > 0.0 && p.gear_stiffness_factor.is_finite()) {
        return Err(format!(
            "gear stiffness factor {} must be > 0",
            p.gear_stiffness_factor
        ));
    }
    if !(p.coulomb_factor >= 0.0 && p.coulomb_factor.is_finite()) {
        return Err(format!("Coulomb factor {} must be >= 0", p.coulomb_factor));
    }
    params.gear.stiffness_nm_per_rad *= p.gear_stiffness_factor;
    params.friction.coulomb_nm *= p.coulomb_factor;
    RobotModel::new(params).map_err(|e| e.to_string())
}

/// The posture controller in use.
#[derive(Clone, Debug)]
enum Posture {
    ComputedTorque(Box<PostureController>),
    Independent(Box<IndependentController>),
}

/// The closed loop.
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    spec: ScenarioSpec,
    settings: LoopSettings,
    model: RobotModel,
    plan: GaitPlan,
    refs: Vec<ReferenceSample>,
    /// Planned ZMP (x, y) of each reference sample: what a measured CoP is compared with.
    planned_zmp: Vec<DVec2>,
    plant: Plant,
    state: PlantState,
    out: PlantOutputs,
    sensors: Sensors,
    fts_zero: [[f64; 6]; 2],
    filter: RobotFilter,
    posture: Posture,
    balance: BalanceController,
    phase: PhaseEstimator,
    substeps: usize,
    tick: usize,
    /// Currents applied since the last sample (the filter's input).
    current: Actuated,
    kin: KinematicsData,
    /// Telemetry, one entry per control sample.
    pub telemetry: Vec<Telemetry>,
    fell: Option<String>,
    filter_faults: usize,
    last: LastSample,
    /// The buses and the host's side of them, when the loop runs through frames.
    io: Option<Box<FrameIo>>,
}

/// The loop's frame path: the simulated buses, the host, and what they reported.
#[derive(Clone, Debug)]
pub struct FrameIo {
    /// The buses with their drives.
    pub bus: RobotBus,
    host: Host,
    /// SDO answers from the last cycle, reaching the host with the next SYNC.
    pending: Vec<crate::io::can::CanFrame>,
    /// Host frames queued by operator commands for the next cycle.
    pub queued: Vec<crate::io::can::CanFrame>,
    /// EMCYs received: time, node, code.
    pub emcy: Vec<(f64, u8, u16)>,
    /// TxPDOs that did not arrive (the last value was used).
    pub missing_txpdos: u64,
    /// The Lorenz amplifiers and the MTi.
    pub serial: SerialDevices,
    /// The readings the controller used, per cycle, when recording (`aaubot capture`).
    inputs: Option<Vec<SensorReadings>>,
}

impl FrameIo {
    fn new(model: &RobotModel, rate_hz: f64, settings: BusSettings) -> Result<Self, String> {
        let mut bus = RobotBus::new(model, rate_hz, settings)?;
        let mut host = Host::new(model);
        // Power-up: the operator program's start-up before the first control cycle.
        if settings.auto_start {
            host.power_up(&mut bus, &SensorReadings::default(), &[0.0; NUM_JOINTS]);
        }
        Ok(Self {
            bus,
            host,
            pending: Vec::new(),
            queued: Vec::new(),
            emcy: Vec::new(),
            missing_txpdos: 0,
            serial: SerialDevices::new(),
            inputs: None,
        })
    }

    /// SYNC and TxPDOs, SOSM and MTData: the readings as the host decodes them.
    fn read(&mut self, t: f64, period_s: f64, reading: &SensorReadings) -> SensorReadings {
        let mut frames = self.bus.sync(t, reading);
        frames.append(&mut self.pending);
        let got = self.host.read(&frames);
        self.missing_txpdos += got.missing as u64;
        self.emcy.extend(got.emcy.iter().map(|(n, c)| (t, *n, *c)));
        let mut seen = reading.clone();
        seen.encoder_qc = got.encoder_qc;
        seen.motor_rpm = got.motor_rpm;
        if let Some(h) = self.serial.cycle(period_s, reading) {
            seen.fts_strain = h.fts_strain;
            if let Some(imu) = h.imu {
                if let Some(Orientation::Euler {
                    roll_deg,
                    pitch_deg,
                    yaw_deg,
                }) = imu.orientation
                {
                    seen.imu_euler_deg = [roll_deg, pitch_deg, yaw_deg].map(f64::from);
                }
                if let Some(g) = imu.gyr {
                    seen.imu_rate = DVec3::from_array(g.map(f64::from));
                }
                if let Some(a) = imu.acc {
                    seen.imu_specific_force = DVec3::from_array(a.map(f64::from));
                }
            }
        }
        if let Some(rows) = &mut self.inputs {
            let mut row = seen.clone();
            row.time_s = t;
            rows.push(row);
        }
        seen
    }

    /// The SDO answers of the last cycle (they reach the host with the next SYNC).
    pub fn pending_sdo(&self) -> Vec<(u8, crate::io::canopen::Sdo)> {
        use crate::io::canopen::{CanMessage, decode};
        self.pending
            .iter()
            .filter_map(|f| match decode(f) {
                Ok(CanMessage::Sdo {
                    node,
                    request: false,
                    sdo,
                }) => Some((node, sdo)),
                _ => None,
            })
            .collect()
    }

    /// Starts (or stops) recording the readings the controller uses.
    pub fn record_inputs(&mut self, on: bool) {
        self.inputs = on.then(Vec::new);
    }

    /// The readings recorded, one per control cycle (time = the cycle's SYNC).
    pub fn recorded_inputs(&self) -> &[SensorReadings] {
        self.inputs.as_deref().unwrap_or(&[])
    }

    /// The host's last decoded drive readings.
    pub fn bus_host_latest(&self) -> &crate::io::bus::HostReadings {
        self.host.latest()
    }

    /// RxPDOs (and queued operator frames) out; the currents the drives deliver back.
    fn deliver(
        &mut self,
        current: &JointVector,
        reading: &SensorReadings,
        q: &JointVector,
    ) -> JointVector {
        let mut frames = core::mem::take(&mut self.queued);
        frames.extend(self.host.current_commands(current));
        let (applied, answers) = self.bus.deliver(&frames, reading, q);
        self.pending = answers;
        applied
    }
}

impl ClosedLoop {
    /// Sets up scenario `spec` with `settings` on the nominal `model`.
    pub fn new(
        model: &RobotModel,
        spec: &ScenarioSpec,
        settings: &LoopSettings,
    ) -> Result<Self, LoopError> {
        let setup = |e: String| LoopError::Setup(e);
        ControlParams {
            posture: settings.posture,
            balance: settings.balance,
            filter: settings.filter,
            phase: settings.phase,
            independent: settings.independent,
        }
        .validate()
        .map_err(setup)?;
        let rate = settings.control_rate_hz;
        use crate::limits::{MAX_CONTROL_RATE_HZ, MIN_CONTROL_RATE_HZ};
        if !(MIN_CONTROL_RATE_HZ..=MAX_CONTROL_RATE_HZ).contains(&rate) {
            return Err(setup(format!(
                "control_rate_hz = {rate}: must be in {MIN_CONTROL_RATE_HZ}..={MAX_CONTROL_RATE_HZ} Hz (below 100 Hz the loop falls within a second; docs/limits.md)"
            )));
        }
        let plan = GaitPlan::new(model, &settings.gait).map_err(|e| setup(format!("gait: {e}")))?;
        let refs = plan.reference(rate).map_err(|e| {
            setup(format!(
                "gait reference at t = {:.2} s: {}",
                e.time_s, e.reason
            ))
        })?;
        let plant_model = perturbed_model(model, &spec.perturbation).map_err(setup)?;
        let mut plant_settings = settings.plant;
        let substeps = libm::round(1.0 / (rate * plant_settings.dt_s)).max(1.0) as usize;
        plant_settings.dt_s = 1.0 / (rate * substeps as f64);
        let plant = Plant::new(&plant_model, plant_settings).map_err(|e| setup(e.to_string()))?;
        let q0 = refs[0].sample.q;
        let state = plant.standing(&q0);
        let sensors = Sensors::new(&plant, settings.sensors);
        let fts_zero = sensors.fts_zero();
        let mut filter_settings = settings.filter;
        filter_settings.dt_s = 1.0 / rate;
        let w0 = 1.0;
        let filter = RobotFilter::new(model, &filter_settings, &actuated_of(&q0), w0)
            .map_err(|e| setup(e.to_string()))?;
        let posture = match spec.controller {
            ControllerKind::ComputedTorque => Posture::ComputedTorque(Box::new(
                PostureController::new(model, settings.posture)
                    .map_err(|e| setup(e.to_string()))?,
            )),
            ControllerKind::IndependentJoint => {
                // Designed in the single-support posture of the middle of the SSP-R.
                let t =
                    0.5 * (settings.gait.step_s() + settings.gait.dsp_s()) + settings.gait.step_s();
                let k = ((t * rate) as usize).min(refs.len() - 1);
                Posture::Independent(Box::new(
                    IndependentController::new(
                        model,
                        settings.independent,
                        &actuated_of(&refs[k].sample.q),
                    )
                    .map_err(|e| setup(e.to_string()))?,
                ))
            }
        };
        let balance = BalanceController::new(settings.balance, torso_sensitivity(model, &q0));
        let planned_zmp = planned_zmp(model, &plan, &refs, rate);
        let weight_n = model.total_mass_kg * model.gravity();
        let phase = PhaseEstimator::new(settings.phase, weight_n, SupportPhase::DoubleSupport);
        let io = match settings.bus {
            None => None,
            Some(b) => Some(Box::new(
                FrameIo::new(&plant_model, rate, b).map_err(setup)?,
            )),
        };
        Ok(Self {
            spec: *spec,
            settings: settings.clone(),
            model: model.clone(),
            plan,
            refs,
            planned_zmp,
            plant,
            state,
            out: PlantOutputs::default(),
            sensors,
            fts_zero,
            filter,
            posture,
            balance,
            phase,
            substeps,
            tick: 0,
            current: [0.0; N],
            kin: KinematicsData::default(),
            telemetry: Vec::new(),
            fell: None,
            filter_faults: 0,
            last: LastSample::default(),
            io,
        })
    }

    /// The scenario.
    pub fn spec(&self) -> &ScenarioSpec {
        &self.spec
    }

    /// The settings.
    pub fn settings(&self) -> &LoopSettings {
        &self.settings
    }

    /// The plant state now.
    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// The plant's outputs of its last step (contact forces, CoM).
    pub fn outputs(&self) -> &PlantOutputs {
        &self.out
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The gait plan.
    pub fn plan(&self) -> &GaitPlan {
        &self.plan
    }

    /// Simulated time [s].
    pub fn time_s(&self) -> f64 {
        self.tick as f64 / self.settings.control_rate_hz
    }

    /// The estimator.
    pub fn filter(&self) -> &RobotFilter {
        &self.filter
    }

    /// The computed-torque controller, when it is the one in use.
    pub fn posture_controller(&self) -> Option<&PostureController> {
        match &self.posture {
            Posture::ComputedTorque(c) => Some(c),
            Posture::Independent(_) => None,
        }
    }

    /// The inputs of the last sample's estimator and controller.
    pub fn last_sample(&self) -> &LastSample {
        &self.last
    }

    /// Why the robot fell, if it did.
    pub fn fell(&self) -> Option<&str> {
        self.fell.as_deref()
    }

    /// Samples the filter refused (its estimate was kept).
    pub fn filter_faults(&self) -> usize {
        self.filter_faults
    }

    /// The reference sample of tick `k` (the gait repeats every cycle).
    fn reference(&self, k: usize) -> ReferenceSample {
        let n = self.refs.len();
        let cycles = k / n;
        let mut r = self.refs[k % n].clone();
        r.sample.gcom.x += cycles as f64 * self.settings.gait.step_length_m;
        r
    }

    /// The planned ZMP at tick `k` (the gait repeats every cycle, a stride further on).
    fn planned_zmp_at(&self, k: usize) -> DVec2 {
        let n = self.planned_zmp.len();
        let mut p = self.planned_zmp[k % n];
        p.x += (k / n) as f64 * self.settings.gait.step_length_m;
        p
    }

    /// One control sample: read the sensors, estimate, control, and run the plant for one
    /// control period. Returns `false` once the robot has fallen (nothing more happens).
    pub fn step(&mut self) -> bool {
        if self.fell.is_some() {
            return false;
        }
        let rate = self.settings.control_rate_hz;
        let dt = 1.0 / rate;
        let t = self.time_s();
        let reading = self.sensors.read(&self.plant, &self.state, &self.out);
        // Through frames the encoders are what the TxPDOs carried, the strains what the
        // SOSM streams did.
        // (Borrowed on the direct path: no copy of the readings per control sample.)
        let seen: alloc::borrow::Cow<'_, SensorReadings> = match &mut self.io {
            Some(io) => alloc::borrow::Cow::Owned(io.read(t, dt, &reading)),
            None if self.settings.device_units => {
                alloc::borrow::Cow::Owned(in_device_units(&reading))
            }
            None => alloc::borrow::Cow::Borrowed(&reading),
        };
        let (motor_angle, motor_rate) = encoders(&self.model, &seen);
        // Phase from the foot forces the FTS measure.
        let wrenches = self.wrenches(&seen);
        // Before the first plant step there are no contact forces to read: keep the initial
        // phase (double support).
        let phase = if self.tick == 0 {
            self.phase.phase()
        } else {
            self.phase
                .update(wrenches[0].force_n.z, wrenches[1].force_n.z)
        };
        let reference = self.reference(self.tick);
        let (right_toe, left_toe) = self.plan.feet(t);
        // The model GCoM from the previous estimate decides the weight (Eq. 6.15).
        let q_prev = self.filter.angles();
        let weight = match phase {
            SupportPhase::RightSupport => 1.0,
            SupportPhase::LeftSupport => 0.0,
            SupportPhase::DoubleSupport => match self.settings.phase.weight_mode {
                WeightMode::Gcom => {
                    let g = self.model_gcom(&q_prev, right_toe, left_toe, 0.5);
                    double_support_weight(
                        g,
                        &self.plan.foot_outline(right_toe),
                        &self.plan.foot_outline(left_toe),
                    )
                }
                WeightMode::Forces => {
                    let (fr, fl) = (wrenches[0].force_n.z, wrenches[1].force_n.z);
                    force_weight(fr, self.phase.left_force_n(fr, fl))
                }
                WeightMode::Half => 0.5,
            },
        };
        // Estimation.
        self.last.filter_current_a = self.current;
        self.last.motor_angle_rad = motor_angle;
        self.last.motor_rate_rad_s = motor_rate;
        self.last.weight = weight;
        if self.tick > 0 {
            match self
                .filter
                .step(&self.current, &motor_angle, &motor_rate, weight)
            {
                Ok(_) => {}
                Err(_) => self.filter_faults += 1,
            }
        }
        let q_est = self.filter.angles();
        let qd_est = self.filter.rates();
        // ZMP estimate and balance.
        let left_defective = self.settings.phase.left_fts_defective;
        let mut source = zmp_source(phase, left_defective);
        let gcom_est = self.model_gcom(&q_est, right_toe, left_toe, weight);
        let gcom_ref = reference.sample.gcom;
        let zmp_ref = self.planned_zmp_at(self.tick);
        // Like with like: a measured CoP against the planned ZMP, the model GCoM against the
        // planned GCoM (they differ while the robot accelerates).
        let (zmp, balance_ref) = match source {
            ZmpSource::ModelGcom => (gcom_est, gcom_ref),
            _ => match self.measured_cop(&q_est, &wrenches, phase, right_toe, left_toe) {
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
        let comp = self
            .balance
            .step([balance_ref.x, balance_ref.y], [zmp.x, zmp.y], dt);
        // Posture control.
        let mut q_ref = actuated_of(&reference.sample.q);
        let qd_ref = actuated_of(&reference.qd);
        let qdd_ref = actuated_of(&reference.qdd);
        q_ref[PITCH_SLOT] += comp[0];
        q_ref[ROLL_SLOT] += comp[1];
        self.last.q_ref = q_ref;
        self.last.qd_ref = qd_ref;
        self.last.qdd_ref = qdd_ref;
        let current = match &mut self.posture {
            Posture::ComputedTorque(c) => {
                c.step(&q_ref, &qd_ref, &qdd_ref, &q_est, &qd_est, weight, dt)
                    .current_a
            }
            Posture::Independent(c) => c.step(&q_ref, &qd_ref, &q_est, &qd_est, dt).0,
        };
        self.current = current;
        // The plant for one control period, with the currents the drives deliver.
        let commanded: JointVector = to_joints(&current);
        let full = match &mut self.io {
            Some(io) => io.deliver(&commanded, &reading, &self.state.q),
            None if self.settings.device_units => milliamperes(commanded),
            None => commanded,
        };
        for _ in 0..self.substeps {
            self.out = self.plant.step(&mut self.state, &full);
        }
        self.tick += 1;
        // Telemetry of the sample (with the plant state at its end).
        let true_q = actuated_of(&self.state.q);
        let gcom = self.out.com.truncate();
        let margin = self.true_margin();
        let pelvis = self.state.base.translation;
        self.telemetry.push(Telemetry {
            time_s: t,
            q_ref,
            q: true_q,
            q_est,
            qd: actuated_of(&self.state.qd),
            qd_est,
            current_a: current,
            compensation_rad: comp,
            gcom_ref: [gcom_ref.x, gcom_ref.y],
            gcom: [gcom.x, gcom.y],
            zmp_est: [zmp.x, zmp.y],
            zmp_source: source,
            phase,
            phase_plan: self.plan.phase(t),
            weight,
            foot_force_n: self.out.foot_normal_n,
            margin_m: margin,
            pelvis_m: pelvis.to_array(),
        });
        if let Some(f) = self.plant.fall(&self.state) {
            self.fell = Some(format!("{f} at t = {:.2} s", self.time_s()));
            return false;
        }
        true
    }

    /// Runs until `seconds` of simulated time (or a fall), calling `progress` with the time
    /// reached every simulated second.
    pub fn run(&mut self, seconds: f64, progress: &mut dyn FnMut(f64)) {
        let ticks = libm::round(seconds * self.settings.control_rate_hz) as usize;
        let per_second = self.settings.control_rate_hz as usize;
        while self.tick < ticks {
            if !self.step() {
                break;
            }
            if self.tick % per_second.max(1) == 0 {
                progress(self.time_s());
            }
        }
    }

    /// Wrenches of both FTS from their strain signals, with the start-up zero point.
    fn wrenches(&self, r: &SensorReadings) -> [crate::kinematics::Wrench; 2] {
        let p = self.model.params();
        [
            wrench_from_strain(
                &p.fts.calibration_right,
                &r.fts_strain[0],
                &self.fts_zero[0],
            ),
            wrench_from_strain(&p.fts.calibration_left, &r.fts_strain[1], &self.fts_zero[1]),
        ]
    }

    /// The model's GCoM for estimated angles, the stance foot (right if `w` >= 0.5) at its
    /// planned place.
    fn model_gcom(&mut self, q: &Actuated, right_toe: DVec3, left_toe: DVec3, w: f64) -> DVec2 {
        self.place(q, right_toe, left_toe, w);
        center_of_mass(&self.model, &self.kin).truncate()
    }

    fn place(&mut self, q: &Actuated, right_toe: DVec3, left_toe: DVec3, w: f64) {
        let full = to_joints(q);
        let (root, toe) = if w >= 0.5 {
            (Root::RightFoot, right_toe)
        } else {
            (Root::LeftFoot, left_toe)
        };
        forward_kinematics(
            &self.model,
            self.model.tree(root),
            &Pose::new(DMat3::IDENTITY, toe),
            &full,
            &mut self.kin,
        );
    }

    /// The CoP the sensors can see, in the world: both feet with both sensors, the right foot
    /// alone in SSP-R. `None` when the loaded sensors read no vertical force.
    fn measured_cop(
        &mut self,
        q: &Actuated,
        w: &[crate::kinematics::Wrench; 2],
        phase: SupportPhase,
        right_toe: DVec3,
        left_toe: DVec3,
    ) -> Option<DVec2> {
        let weight = if phase == SupportPhase::LeftSupport {
            0.0
        } else {
            1.0
        };
        self.place(q, right_toe, left_toe, weight);
        let p = self.model.params();
        let min = 0.02 * self.model.total_mass_kg * self.model.gravity();
        let mut sum = DVec2::ZERO;
        let mut fz = 0.0;
        let feet: &[(usize, usize, usize)] = if self.settings.phase.left_fts_defective {
            &[(0, 1, crate::model::LINK_RIGHT_FOOT)]
        } else {
            &[
                (0, 1, crate::model::LINK_RIGHT_FOOT),
                (1, 12, crate::model::LINK_LEFT_FOOT),
            ]
        };
        for &(f, ankle, link) in feet {
            let rot = self.kin.link_rotation[link];
            let centre = self.kin.joint_origin[ankle]
                - rot * DVec3::new(0.0, 0.0, p.fts.centre_below_ankle_m);
            // The gait world's ground is z = 0 (toe joints on the ground, Appendix D).
            if let Some((x, y)) = cop_from_wrench(&w[f], centre.z, min) {
                let at = centre + rot * DVec3::new(x, y, 0.0);
                sum += at.truncate() * w[f].force_n.z;
                fz += w[f].force_n.z;
            }
        }
        // Double support with the left sensor defective: the left foot carries what the right
        // one does not (static gait: the feet carry the weight), taken at its sole's centre.
        // The force split is the measurement that matters: it places the balance point
        // between the feet, and the unknown left CoP only errs in proportion to its share.
        if self.settings.phase.left_fts_defective && phase == SupportPhase::DoubleSupport {
            let weight_n = self.model.total_mass_kg * self.model.gravity();
            let left_n = (weight_n - fz).max(0.0);
            let outline = self.plan.foot_outline(left_toe);
            let centre = outline.iter().copied().sum::<DVec2>() / outline.len().max(1) as f64;
            sum += centre * left_n;
            fz += left_n;
        }
        (fz > min).then(|| sum / fz)
    }

    /// Signed distance of the plant's GCoM to its support polygon [m].
    fn true_margin(&self) -> f64 {
        let kin = self.plant.kinematics(&self.state);
        let points = self.plant.contact_points(&kin);
        let touching: Vec<DVec2> = points
            .iter()
            .zip(self.out.corner_force_n.iter())
            .filter(|(_, f)| f.z > 1.0)
            .map(|(p, _)| p.truncate())
            .collect();
        if touching.len() < 3 {
            return -1.0;
        }
        let hull = crate::support::convex_hull(&touching);
        crate::support::signed_distance(&hull, self.out.com.truncate())
    }

    /// Telemetry as CSV: time, then per joint reference, actual, estimate [rad] and current [A],
    /// then balance, GCoM, ZMP estimate, phase, weight and foot forces.
    pub fn telemetry_csv(&self) -> String {
        let run = self;
        let model = run.plant().model();
        let names: Vec<String> = ACTUATED.iter().map(|&j| model.joint_label(j)).collect();
        let mut s = String::from("t_s");
        for n in &names {
            s.push_str(&format!(",{n}_ref_rad,{n}_rad,{n}_est_rad,{n}_current_a"));
        }
        s.push_str(",comp16_rad,comp17_rad,gcom_ref_x_m,gcom_ref_y_m,gcom_x_m,gcom_y_m,zmp_est_x_m,zmp_est_y_m,phase,weight,force_right_n,force_left_n,margin_m\n");
        for t in &run.telemetry {
            s.push_str(&format!("{:.4}", t.time_s));
            for a in 0..N {
                s.push_str(&format!(
                    ",{:.6e},{:.6e},{:.6e},{:.5}",
                    t.q_ref[a], t.q[a], t.q_est[a], t.current_a[a]
                ));
            }
            s.push_str(&format!(
                ",{:.6e},{:.6e},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{},{:.4},{:.2},{:.2},{:.5}\n",
                t.compensation_rad[0],
                t.compensation_rad[1],
                t.gcom_ref[0],
                t.gcom_ref[1],
                t.gcom[0],
                t.gcom[1],
                t.zmp_est[0],
                t.zmp_est[1],
                phase_name(t.phase),
                t.weight,
                t.foot_force_n[0],
                t.foot_force_n[1],
                t.margin_m
            ));
        }
        s
    }

    /// One cycle of the buses while the robot hangs in its harness before the order to go
    /// (Section 4.4's wait mode): the drives answer the SYNC with the held plant's readings and
    /// act on `frames`; the plant does not move and the loop's time does not advance. Returns
    /// the SDO answers and EMCYs of the cycle; `None` without a frame path.
    pub fn harness_cycle(
        &mut self,
        time_s: f64,
        frames: &[crate::io::can::CanFrame],
    ) -> Option<crate::io::bus::HostReadings> {
        let io = self.io.as_deref_mut()?;
        let reading = self.sensors.read(&self.plant, &self.state, &self.out);
        let period = 1.0 / self.settings.control_rate_hz;
        let before = io.emcy.len();
        let _ = io.read(time_s, period, &reading);
        let mut all = core::mem::take(&mut io.queued);
        all.extend_from_slice(frames);
        let (_, answers) = io.bus.deliver(&all, &reading, &self.state.q);
        let mut got = io.host.read(&answers).clone();
        got.emcy = io.emcy[before..].iter().map(|(_, n, c)| (*n, *c)).collect();
        Some(got)
    }

    /// The frame path, when the loop runs through frames.
    pub fn frame_io(&self) -> Option<&FrameIo> {
        self.io.as_deref()
    }

    /// The frame path, to queue operator frames.
    pub fn frame_io_mut(&mut self) -> Option<&mut FrameIo> {
        self.io.as_deref_mut()
    }

    /// The report of the run so far; `wall_seconds` is the caller's clock.
    pub fn report(&self, wall_seconds: f64) -> Report {
        Report::of(self, wall_seconds)
    }
}

/// The planned ZMP of each reference sample by the cart-table model, ZMP = GCoM - (z_c / g)
/// a_c (Eq. 2.9 without the rate of angular momentum): the CoM from the posture on its planned
/// stance foot, its acceleration by central differences over the periodic cycle.
fn planned_zmp(
    model: &RobotModel,
    plan: &GaitPlan,
    refs: &[ReferenceSample],
    rate: f64,
) -> Vec<DVec2> {
    let mut kin = KinematicsData::default();
    let com: Vec<DVec3> = refs
        .iter()
        .map(|r| {
            let t = r.sample.time_s;
            let (right, left) = plan.feet(t);
            let (root, toe) = match plan.phase(t) {
                SupportPhase::LeftSupport => (Root::LeftFoot, left),
                _ => (Root::RightFoot, right),
            };
            forward_kinematics(
                model,
                model.tree(root),
                &Pose::new(DMat3::IDENTITY, toe),
                &r.sample.q,
                &mut kin,
            );
            center_of_mass(model, &kin)
        })
        .collect();
    let n = com.len();
    let stride = plan.params().step_length_m;
    // Neighbours across the cycle's ends are a stride apart in x.
    let at = |i: isize| {
        let k = i.rem_euclid(n as isize) as usize;
        let shift = i.div_euclid(n as isize) as f64 * stride;
        com[k] + DVec3::new(shift, 0.0, 0.0)
    };
    let g = model.gravity();
    (0..n as isize)
        .map(|i| {
            let c = at(i);
            let a = (at(i + 1) - 2.0 * c + at(i - 1)) * rate * rate;
            DVec2::new(c.x - c.z / g * a.x, c.y - c.z / g * a.y)
        })
        .collect()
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

/// How the GCoM moves per radian of waist pitch (x) and roll (y) at posture `q` [m/rad].
fn torso_sensitivity(model: &RobotModel, q: &JointVector) -> [f64; 2] {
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

/// The figures of a run (the JSON report of `aaubot run`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Report {
    /// Scenario name.
    pub scenario: String,
    /// Simulated time [s].
    pub seconds: f64,
    /// No fall and the contact pattern as planned.
    pub completed: bool,
    /// Whether the robot fell.
    pub fell: bool,
    /// Why and when it fell.
    pub fall_reason: Option<String>,
    /// Whether the feet touched the ground as planned in the middle of every phase.
    pub contact_as_planned: bool,
    /// Names of the actuated joints, in report order.
    pub joints: Vec<String>,
    /// Largest |reference - actual| per actuated joint [deg].
    pub max_tracking_error_deg: Vec<f64>,
    /// The largest of them [deg].
    pub max_tracking_error_deg_all: f64,
    /// RMS of the UKF's angle error per joint [rad].
    pub ukf_rms_angle_error_rad: Vec<f64>,
    /// The largest of them [rad].
    pub ukf_rms_angle_error_rad_all: f64,
    /// Smallest signed distance of the actual GCoM to the actual support polygon [m].
    pub min_stability_margin_m: f64,
    /// Peak |current| / i_N per joint.
    pub peak_current_over_nominal: Vec<f64>,
    /// Time each joint's current spent above its nominal current i_N [s], in the order of
    /// `joints` (Figure 6.14: "below the nominal value or only shortly exceed").
    pub seconds_over_nominal: Vec<f64>,
    /// Time each joint's current spent at the controller's limit (Eq. 6.17) [s].
    pub seconds_at_limit: Vec<f64>,
    /// Full-scale reversals of each joint's current: from at least 90 % of the limit one way to
    /// at least 90 % the other way between consecutive control samples (the 250 Hz limit cycle).
    pub current_reversals: Vec<usize>,
    /// Time spent in each estimated phase [s].
    pub phase_seconds: PhaseSeconds,
    /// Largest balance corrections of theta_16 and theta_17 [deg].
    pub max_compensation_deg: [f64; 2],
    /// How far the pelvis moved forward [m].
    pub pelvis_advance_m: f64,
    /// Samples the filter refused.
    pub filter_faults: usize,
    /// Control rate [Hz].
    pub control_rate_hz: f64,
    /// Bus figures when the loop ran through frames.
    #[serde(default)]
    pub bus: Option<BusReport>,
    /// Wall-clock time of the run [s].
    pub wall_seconds: f64,
}

/// Seconds per estimated phase.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PhaseSeconds {
    /// Double support.
    pub double_support: f64,
    /// On the left foot.
    pub left_support: f64,
    /// On the right foot.
    pub right_support: f64,
}

impl Report {
    fn of(run: &ClosedLoop, wall_seconds: f64) -> Self {
        let tel = &run.telemetry;
        let dt = 1.0 / run.settings.control_rate_hz;
        let mut max_err = [0.0f64; N];
        let mut ukf2 = [0.0f64; N];
        let mut peak = [0.0f64; N];
        let mut phases = PhaseSeconds::default();
        let mut margin = f64::INFINITY;
        let mut comp = [0.0f64; 2];
        let cm = crate::dynamics::control_model::ControlModel::new(&run.model);
        let nominal: [f64; N] = core::array::from_fn(|a| cm.drives[a].nominal_current_a);
        let limit_factor = run.settings.posture.current_limit_factor;
        let duty = CurrentDuty::of(tel.iter().map(|s| &s.current_a), &nominal, limit_factor, dt);
        for s in tel {
            for a in 0..N {
                max_err[a] = max_err[a].max(libm::fabs(s.q_ref[a] - s.q[a]));
                ukf2[a] += (s.q_est[a] - s.q[a]) * (s.q_est[a] - s.q[a]);
                peak[a] = peak[a].max(libm::fabs(s.current_a[a]) / cm.drives[a].nominal_current_a);
            }
            match s.phase {
                SupportPhase::DoubleSupport => phases.double_support += dt,
                SupportPhase::LeftSupport => phases.left_support += dt,
                SupportPhase::RightSupport => phases.right_support += dt,
            }
            margin = margin.min(s.margin_m);
            for k in 0..2 {
                comp[k] = comp[k].max(libm::fabs(s.compensation_rad[k]).to_degrees());
            }
        }
        let n = tel.len().max(1) as f64;
        let max_tracking_error_deg: Vec<f64> = max_err.iter().map(|e| e.to_degrees()).collect();
        let ukf: Vec<f64> = ukf2.iter().map(|s| libm::sqrt(s / n)).collect();
        let contact = contact_as_planned(run);
        let fell = run.fell.is_some();
        let advance = match (tel.first(), tel.last()) {
            (Some(a), Some(b)) => b.pelvis_m[0] - a.pelvis_m[0],
            _ => 0.0,
        };
        Self {
            scenario: run.spec.name.to_string(),
            seconds: run.time_s(),
            completed: !fell && contact,
            fell,
            fall_reason: run.fell.clone(),
            contact_as_planned: contact,
            joints: ACTUATED.iter().map(|&j| run.model.joint_label(j)).collect(),
            max_tracking_error_deg_all: max_tracking_error_deg.iter().copied().fold(0.0, f64::max),
            max_tracking_error_deg,
            ukf_rms_angle_error_rad_all: ukf.iter().copied().fold(0.0, f64::max),
            ukf_rms_angle_error_rad: ukf,
            min_stability_margin_m: if margin.is_finite() { margin } else { 0.0 },
            peak_current_over_nominal: peak.to_vec(),
            seconds_over_nominal: duty.seconds_over_nominal.to_vec(),
            seconds_at_limit: duty.seconds_at_limit.to_vec(),
            current_reversals: duty.reversals.to_vec(),
            phase_seconds: phases,
            max_compensation_deg: comp,
            pelvis_advance_m: advance,
            filter_faults: run.filter_faults,
            control_rate_hz: run.settings.control_rate_hz,
            bus: run.io.as_deref().map(|io| BusReport {
                buses: io.bus.stats().to_vec(),
                emcy: io.emcy.clone(),
                missing_txpdos: io.missing_txpdos,
            }),
            wall_seconds,
        }
    }
}

/// How each drive's current used its rating over a run: time over nominal, time at the limit and
/// full-scale reversals between consecutive samples.
#[derive(Clone, Debug, PartialEq)]
pub struct CurrentDuty {
    /// Time with |i| above i_N [s].
    pub seconds_over_nominal: [f64; N],
    /// Time with |i| at the limit (limit factor x i_N, to 1e-6) [s].
    pub seconds_at_limit: [f64; N],
    /// Sign changes between consecutive samples with both magnitudes at least 90 % of the limit.
    pub reversals: [usize; N],
}

impl CurrentDuty {
    /// The duty of the currents `samples` (one per control period `dt`) against the nominal
    /// currents `nominal` and the limit `limit_factor` x nominal.
    pub fn of<'a>(
        samples: impl Iterator<Item = &'a Actuated>,
        nominal: &[f64; N],
        limit_factor: f64,
        dt: f64,
    ) -> Self {
        let mut d = Self {
            seconds_over_nominal: [0.0; N],
            seconds_at_limit: [0.0; N],
            reversals: [0; N],
        };
        let mut previous: Option<&Actuated> = None;
        for i in samples {
            for a in 0..N {
                let (m, lim) = (libm::fabs(i[a]), limit_factor * nominal[a]);
                if m > nominal[a] {
                    d.seconds_over_nominal[a] += dt;
                }
                if m >= lim * (1.0 - 1e-6) {
                    d.seconds_at_limit[a] += dt;
                }
                if let Some(p) = previous {
                    let full = 0.9 * lim;
                    if libm::fabs(p[a]) >= full && m >= full && p[a] * i[a] < 0.0 {
                        d.reversals[a] += 1;
                    }
                }
            }
            previous = Some(i);
        }
        d
    }
}

/// The readings as the devices' frames carry them: strains in amplifier counts (encoders and
/// speeds are integers already).
fn in_device_units(r: &SensorReadings) -> SensorReadings {
    use crate::io::bus::serial::{UM_M_PER_COUNT, strain_count};
    let mut seen = r.clone();
    for v in seen.fts_strain.iter_mut().flatten() {
        *v = f64::from(strain_count(*v)) * UM_M_PER_COUNT;
    }
    seen
}

/// `current` rounded to mA, as the EPOS takes it.
fn milliamperes(mut current: JointVector) -> JointVector {
    for i in &mut current {
        *i = f64::from(crate::io::bus::milliamperes(*i)) / 1000.0;
    }
    current
}

/// What the buses did in a frame-routed run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BusReport {
    /// Every bus's counters (load, deadline misses, lost and corrupted frames).
    pub buses: Vec<BusStats>,
    /// EMCYs received: time [s], node, code.
    pub emcy: Vec<(f64, u8, u16)>,
    /// TxPDOs that did not arrive.
    pub missing_txpdos: u64,
}

/// In the middle of every planned phase reached, the plant's feet carry load as planned: both
/// in double support, only the stance foot in single support (5 % of the weight as threshold).
fn contact_as_planned(run: &ClosedLoop) -> bool {
    let tel = &run.telemetry;
    if tel.is_empty() {
        return false;
    }
    let g = &run.settings.gait;
    let (step, dsp) = (g.step_s(), g.dsp_s());
    let threshold = 0.05 * run.model.total_mass_kg * run.model.gravity();
    let checks = [
        (0.5 * dsp, [true, true]),
        (dsp + 0.5 * (step - dsp), [false, true]),
        (step + 0.5 * dsp, [true, true]),
        (step + dsp + 0.5 * (step - dsp), [true, false]),
    ];
    let end = run.time_s();
    let rate = run.settings.control_rate_hz;
    let cycle = g.cycle_s();
    let mut k = 0;
    loop {
        for (t, expect) in checks {
            let t = t + k as f64 * cycle;
            if t >= end {
                return true;
            }
            let i = ((t * rate) as usize).min(tel.len() - 1);
            let f = tel[i].foot_force_n;
            let loaded = [f[0] > threshold, f[1] > threshold];
            if loaded != expect {
                return false;
            }
        }
        k += 1;
    }
}

/// A state hash of the plant (FNV-1a over the bits of time, base pose and joint angles), the
/// same on every platform that runs the core (libm everywhere).
pub fn state_hash(s: &PlantState) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    eat(s.time_s);
    for v in s.base.translation.to_array() {
        eat(v);
    }
    for c in [
        s.base.rotation.x_axis,
        s.base.rotation.y_axis,
        s.base.rotation.z_axis,
    ] {
        for v in c.to_array() {
            eat(v);
        }
    }
    for j in 0..NUM_JOINTS {
        eat(s.q[j]);
        eat(s.qd[j]);
    }
    h
}

fn phase_name(p: SupportPhase) -> &'static str {
    match p {
        SupportPhase::DoubleSupport => "DSP",
        SupportPhase::LeftSupport => "SSP-L",
        SupportPhase::RightSupport => "SSP-R",
    }
}
