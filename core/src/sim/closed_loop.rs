//! The closed loop: plant + sensors + link + controller + telemetry (Figure 6.1 as a loop).
//!
//! The plant runs at its physics rate (2 kHz); the controller at the control rate (250 Hz),
//! seeing only sensor readings: encoder counts and speeds, the FTS strain signals and the
//! currents it commands itself. Never the plant state. A step is: read the sensors, pass the
//! readings over the link, let the controller decide, deliver its currents over the link, run
//! the plant for one control period, record.

use super::link::{FrameIo, Link};
use super::report::{BusReport, Report, RunRecord};
use super::scenarios::{PelvisPush, ScenarioSpec, perturbed_model};
use super::settings::LoopSettings;
use super::telemetry::Telemetry;
use crate::control::{ControlStep, Controller, ThesisController};
use crate::dynamics::control_model::{actuated_of, to_joints};
use crate::model::RobotModel;
use crate::plant::sensors::Sensors;
use crate::plant::{Plant, PlantOutputs, PlantState};
use crate::trajectory::dynamic::DynamicPlan;
use crate::trajectory::track::ReferenceTrack;
use crate::trajectory::{GaitPlan, SupportPhase};
use alloc::boxed::Box;
use alloc::format;
use alloc::string::{String, ToString};
use alloc::sync::Arc;
use alloc::vec::Vec;
use core::sync::atomic::{AtomicUsize, Ordering};
use glam::{DVec2, DVec3};

/// How long a dynamic walk's run stands on after the walk's end [s]: the robot comes to
/// rest, or shows that it does not.
pub const SETTLE_S: f64 = 2.0;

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

/// Closed loops built in this process (see [`closed_loops_built`]).
static BUILDS: AtomicUsize = AtomicUsize::new(0);

/// How many closed loops this process has built: the count behind the test that a slider
/// change builds its run once (a loop designs its LQRs and sets up its filter when built).
pub fn closed_loops_built() -> usize {
    BUILDS.load(Ordering::Relaxed)
}

/// The closed loop.
///
/// ```
/// use aaubot_core::model::RobotModel;
/// use aaubot_core::sim::{ClosedLoop, LoopSettings, scenario, state_hash};
///
/// let model = RobotModel::thesis();
/// let mut run = ClosedLoop::new(&model, scenario("ideal").unwrap(), &LoopSettings::default())
///     .unwrap();
/// run.run(1.0, &mut |_| {}); // one simulated second at 250 Hz (2 kHz physics)
/// assert_eq!(run.telemetry.len(), 250);
/// assert!(run.fell().is_none());
/// let report = run.report(0.0);
/// assert!(report.max_tracking_error_deg_all < 2.0);
/// let _hash = state_hash(run.state()); // the same on every platform (libm everywhere)
/// ```
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    spec: ScenarioSpec,
    settings: LoopSettings,
    model: RobotModel,
    plan: GaitPlan,
    /// What the controller follows: the gait's cycle, or the dynamic walk (the controller's,
    /// shared).
    track: Arc<ReferenceTrack>,
    plant: Plant,
    state: PlantState,
    out: PlantOutputs,
    sensors: Sensors,
    link: Link,
    controller: Box<dyn Controller>,
    substeps: usize,
    tick: usize,
    /// Telemetry, one entry per control sample.
    pub telemetry: Vec<Telemetry>,
    fell: Option<String>,
    /// The push on the pelvis: the task's scheduled one, or the last asked for while running
    /// (the page's button).
    push: Option<PelvisPush>,
}

impl ClosedLoop {
    /// Sets up scenario `spec` with `settings` on the nominal `model`, after checking the
    /// control parameters ([`ControlParams::validate`]).
    pub fn new(
        model: &RobotModel,
        spec: &ScenarioSpec,
        settings: &LoopSettings,
    ) -> Result<Self, LoopError> {
        settings.control.validate().map_err(LoopError::Setup)?;
        Self::build(model, spec, settings)
    }

    /// As [`ClosedLoop::new`] for control parameters validated already (by
    /// [`crate::config::Config`], which validates each change once at its type).
    pub fn build(
        model: &RobotModel,
        spec: &ScenarioSpec,
        settings: &LoopSettings,
    ) -> Result<Self, LoopError> {
        BUILDS.fetch_add(1, Ordering::Relaxed);
        let setup = LoopError::Setup;
        let rate = settings.control_rate_hz;
        use crate::limits::{MAX_CONTROL_RATE_HZ, MIN_CONTROL_RATE_HZ};
        if !(MIN_CONTROL_RATE_HZ..=MAX_CONTROL_RATE_HZ).contains(&rate) {
            return Err(setup(format!(
                "control_rate_hz = {rate}: must be in {MIN_CONTROL_RATE_HZ}..={MAX_CONTROL_RATE_HZ} Hz (below 100 Hz the loop falls within a second; docs/limits.md)"
            )));
        }
        let plan = GaitPlan::new(model, &settings.gait).map_err(|e| setup(format!("gait: {e}")))?;
        let plant_model = perturbed_model(model, &spec.perturbation).map_err(setup)?;
        let mut plant_settings = settings.plant;
        let substeps = libm::round(1.0 / (rate * plant_settings.dt_s)).max(1.0) as usize;
        plant_settings.dt_s = 1.0 / (rate * substeps as f64);
        let plant = Plant::new(&plant_model, plant_settings).map_err(|e| setup(e.to_string()))?;
        let sensors = Sensors::new(&plant, settings.sensors);
        let track = Arc::new(Self::track_of(model, spec, settings, &plan)?);
        let controller = ThesisController::following(
            model,
            &settings.control,
            spec.controller,
            track.clone(),
            sensors.fts_zero(),
        )
        .map_err(setup)?;
        let controller = match spec.task.standing() {
            Some((step, at)) => controller.stand(step, at),
            None => controller,
        };
        let q0 = track.first().reference.sample.q;
        let state = plant.standing(&q0);
        let link =
            Link::new(&plant_model, rate, settings.bus, settings.device_units).map_err(setup)?;
        let push = spec
            .task
            .scheduled_push(&settings.gait, &track.phase_runs());
        Ok(Self {
            spec: *spec,
            settings: settings.clone(),
            model: model.clone(),
            plan,
            track,
            plant,
            state,
            out: PlantOutputs::default(),
            sensors,
            link,
            controller: Box::new(controller),
            substeps,
            tick: 0,
            telemetry: Vec::new(),
            fell: None,
            push,
        })
    }

    /// The reference of `spec`'s task at the control rate: the dynamic walk planned at that
    /// rate, or the static gait's cycle.
    fn track_of(
        model: &RobotModel,
        spec: &ScenarioSpec,
        settings: &LoopSettings,
        plan: &GaitPlan,
    ) -> Result<ReferenceTrack, LoopError> {
        let rate = settings.control_rate_hz;
        if spec.task.walks_dynamic() {
            let params = crate::trajectory::dynamic::DynamicParams {
                rate_hz: rate,
                ..settings.dynamic.clone()
            };
            let walk = DynamicPlan::new(model, &params)
                .map_err(|e| LoopError::Setup(format!("dynamic walk: {e}")))?;
            return Ok(ReferenceTrack::of_dynamic(&walk));
        }
        ReferenceTrack::of_gait(plan, rate).map_err(|e| {
            LoopError::Setup(format!(
                "gait reference at t = {:.2} s: {}",
                e.time_s, e.reason
            ))
        })
    }

    /// One control sample: read the sensors, let the controller decide, and run the plant for
    /// one control period. Returns `false` once the robot has fallen (nothing more happens).
    pub fn step(&mut self) -> bool {
        if self.fell.is_some() {
            return false;
        }
        let dt = 1.0 / self.settings.control_rate_hz;
        let t = self.time_s();
        let reading = self.sensors.read(&self.plant, &self.state, &self.out);
        if !self.settings.control.filter.in_the_loop {
            self.controller.give_truth(&self.state.q, &self.state.qd);
        }
        let decided = {
            let seen = self.link.read(t, dt, &reading);
            self.controller.step(&seen)
        };
        let full = self
            .link
            .deliver(to_joints(&decided.current_a), &reading, &self.state.q);
        let push = self.push.map_or([0.0, 0.0], |p| p.force_at(t));
        self.plant.set_push(DVec3::new(push[0], push[1], 0.0));
        for _ in 0..self.substeps {
            self.out = self.plant.step(&mut self.state, &full);
        }
        self.tick += 1;
        self.record(t, decided);
        if let Some(f) = self.plant.fall(&self.state) {
            self.fell = Some(format!("{f} at t = {:.2} s", self.time_s()));
            return false;
        }
        true
    }

    /// Pushes the pelvis from now on with impulse `impulse_ns` (x, y) [N s] spread over
    /// `duration_s` (the page's "push" button; the `push-*` scenarios schedule theirs), in place
    /// of any push before. A non-finite impulse or a duration not > 0 is refused.
    pub fn push(&mut self, impulse_ns: [f64; 2], duration_s: f64) -> Result<(), String> {
        let push = PelvisPush::new(impulse_ns, self.time_s(), duration_s).ok_or_else(|| {
            format!("push of {impulse_ns:?} N s over {duration_s} s: the impulse must be finite and the duration > 0")
        })?;
        self.push = Some(push);
        Ok(())
    }

    /// The push on the pelvis, scheduled by the task or asked for last, if any.
    pub fn pelvis_push(&self) -> Option<PelvisPush> {
        self.push
    }

    /// Telemetry of the sample at `t` (with the plant state at its end).
    fn record(&mut self, t: f64, c: ControlStep) {
        let gcom = self.out.com.truncate();
        let (margin, zmp_margin) = self.true_margins();
        self.telemetry.push(Telemetry {
            time_s: t,
            q_ref: c.q_ref,
            q: actuated_of(&self.state.q),
            q_est: c.q_est,
            qd: actuated_of(&self.state.qd),
            qd_est: c.qd_est,
            current_a: c.current_a,
            demand: c.demand,
            compensation_rad: c.compensation_rad,
            gcom_ref: c.gcom_ref,
            gcom: [gcom.x, gcom.y],
            zmp_est: c.zmp_est,
            zmp_source: c.zmp_source,
            phase: c.phase,
            phase_plan: if self.spec.task.standing().is_some() {
                SupportPhase::DoubleSupport
            } else {
                self.track.phase(t)
            },
            ken_phase: c.ken_phase,
            weight: c.weight,
            stiffness_scale: c.stiffness_scale,
            step_offset_m: c.step_offset_m,
            dcm_error_m: c.dcm_error_m,
            foot_force_n: self.out.foot_normal_n,
            heel_force_n: self.out.heel_normal_n(),
            margin_m: margin,
            zmp_margin_m: zmp_margin,
            pelvis_m: self.state.base.translation.to_array(),
        });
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

    /// Signed distances to the plant's support polygon [m], the corners and toe points carrying
    /// more than 1 N: of its GCoM (Figure 7.1's stability margin), and of its ZMP, the centre
    /// of pressure of those points' normal forces (Eq. 2.9's ZMP, which the ground's force
    /// passes through). One or two loaded points (a foot rolling on its heel or toe edge, the
    /// other in the air) make a point or a segment, whose margin is minus the distance to it:
    /// the ZMP then lies on it, at 0, the foot turning about that edge. -1 m each stands for no
    /// loaded point at all.
    fn true_margins(&self) -> (f64, f64) {
        let kin = self.plant.kinematics(&self.state);
        let points = self.plant.contact_points(&kin);
        let mut touching = Vec::new();
        let (mut moment, mut load) = (DVec2::ZERO, 0.0);
        for (p, f) in points.iter().zip(self.out.corner_force_n.iter()) {
            if f.z > 1.0 {
                touching.push(p.truncate());
                moment += f.z * p.truncate();
                load += f.z;
            }
        }
        if touching.is_empty() {
            return (-1.0, -1.0);
        }
        let hull = crate::support::convex_hull(&touching);
        let distance = |p| crate::support::signed_distance(&hull, p);
        (distance(self.out.com.truncate()), distance(moment / load))
    }

    /// One cycle of the buses while the robot hangs in its harness before the order to go
    /// (Section 4.4's wait mode): the drives answer the SYNC with the held plant's readings and
    /// act on `frames`; the plant does not move and the loop's time does not advance. Returns
    /// the SDO answers and EMCYs of the cycle; `None` without a frame path.
    pub fn harness_cycle(
        &mut self,
        time_s: f64,
        frames: &[crate::io::can::CanFrame],
    ) -> Option<crate::host::HostReadings> {
        let reading = self.sensors.read(&self.plant, &self.state, &self.out);
        let period = 1.0 / self.settings.control_rate_hz;
        let q = self.state.q;
        let io = self.link.frames_mut()?;
        Some(io.harness_cycle(time_s, period, frames, &reading, &q))
    }

    /// The scenario.
    pub fn spec(&self) -> &ScenarioSpec {
        &self.spec
    }

    /// The settings.
    pub fn settings(&self) -> &LoopSettings {
        &self.settings
    }

    /// The nominal model (the controller's).
    pub fn model(&self) -> &RobotModel {
        &self.model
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

    /// The static gait plan of the settings (what every task but the dynamic walk follows).
    pub fn plan(&self) -> &GaitPlan {
        &self.plan
    }

    /// How long a run of `cycles` gait cycles lasts [s]: that many of the static gait's
    /// cycles, or the whole dynamic walk and [`SETTLE_S`] standing after it (a walk that ends
    /// standing has one "cycle").
    pub fn walk_seconds(&self, cycles: u32) -> f64 {
        if self.track.repeats() {
            f64::from(cycles) * self.cycle_s()
        } else {
            self.cycle_s() + SETTLE_S
        }
    }

    /// What the controller follows, sample by sample.
    pub fn track(&self) -> &ReferenceTrack {
        &self.track
    }

    /// The length of one cycle of what it walks [s]: the static gait's cycle, or the whole
    /// dynamic walk (which ends standing).
    pub fn cycle_s(&self) -> f64 {
        if self.track.repeats() {
            self.plan.cycle_s()
        } else {
            self.track.span_s()
        }
    }

    /// Simulated time [s].
    pub fn time_s(&self) -> f64 {
        self.tick as f64 / self.settings.control_rate_hz
    }

    /// The controller.
    pub fn controller(&self) -> &dyn Controller {
        self.controller.as_ref()
    }

    /// The controller as Chapter 6's, when it is (for inspection and benchmarks).
    pub fn thesis_controller(&self) -> Option<&ThesisController> {
        self.controller.as_any().downcast_ref()
    }

    /// Why the robot fell, if it did.
    pub fn fell(&self) -> Option<&str> {
        self.fell.as_deref()
    }

    /// Samples the controller's filter refused (its estimate was kept).
    pub fn filter_faults(&self) -> usize {
        self.controller.faults()
    }

    /// Telemetry as CSV (see [`super::report::telemetry_csv`]).
    pub fn telemetry_csv(&self) -> String {
        super::report::telemetry_csv(self.plant.model(), &self.telemetry)
    }

    /// The frame path, when the loop runs through frames.
    pub fn frame_io(&self) -> Option<&FrameIo> {
        self.link.frames()
    }

    /// The frame path, to queue operator frames.
    pub fn frame_io_mut(&mut self) -> Option<&mut FrameIo> {
        self.link.frames_mut()
    }

    /// The report of the run so far; `wall_seconds` is the caller's clock.
    pub fn report(&self, wall_seconds: f64) -> Report {
        let bus = self.frame_io().map(|io| BusReport {
            buses: io.bus.stats().to_vec(),
            emcy: io.emcy.clone(),
            missing_txpdos: io.missing_txpdos,
        });
        let record = RunRecord {
            periodic: self.track.repeats(),
            name: self.spec.name,
            seconds: self.time_s(),
            settings: &self.settings,
            model: &self.model,
            telemetry: &self.telemetry,
            fell: self.fell.as_deref(),
            filter_faults: self.filter_faults(),
            bus,
        };
        Report::of(record, wall_seconds)
    }
}
