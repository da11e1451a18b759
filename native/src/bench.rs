//! `aaubot bench`: the project's key timing loops, the same workloads the criterion benches run
//! (`cargo bench -p aaubot-native`), so anyone can see the speed on their machine.

use aaubot_core::DVec3;
use aaubot_core::ik::PostureIk;
use aaubot_core::kinematics::{
    JointVector, KinematicsData, Root, center_of_mass, forward_kinematics,
};
use aaubot_core::math::Pose;
use aaubot_core::model::{LINK_LEFT_FOOT, LINK_PELVIS, LINK_RIGHT_FOOT, NUM_JOINTS, RobotModel};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Deterministic postures inside the limits, knees flexed (the inputs of the workloads).
pub fn sample_postures(model: &RobotModel, n: usize) -> Vec<JointVector> {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let mut q = [0.0; NUM_JOINTS];
            for (j, v) in q.iter_mut().enumerate() {
                let (lo, hi) = (model.lower_rad[j].max(-1.0), model.upper_rad[j].min(1.0));
                *v = lo + (hi - lo) * next();
            }
            q[0] = 0.0;
            q[13] = 0.0;
            q[3] = -0.2 - 0.8 * next();
            q[10] = 0.2 + 0.8 * next();
            q
        })
        .collect()
}

/// FK of all 20 links and the CoM (SSP-R tree).
pub struct FkCom {
    model: RobotModel,
    postures: Vec<JointVector>,
    data: KinematicsData,
}

impl FkCom {
    /// Sets up the workload on the thesis model.
    pub fn new() -> Self {
        let model = RobotModel::thesis();
        let postures = sample_postures(&model, 64);
        Self {
            model,
            postures,
            data: KinematicsData::default(),
        }
    }

    /// One FK + CoM for posture `i mod 64`.
    #[inline]
    pub fn run(&mut self, i: usize) -> DVec3 {
        let q = &self.postures[i & 63];
        forward_kinematics(
            &self.model,
            self.model.tree(Root::RightFoot),
            &Pose::IDENTITY,
            black_box(q),
            &mut self.data,
        );
        center_of_mass(&self.model, &self.data)
    }
}

impl Default for FkCom {
    fn default() -> Self {
        Self::new()
    }
}

/// IK of both legs (foot and pelvis poses from FK of sample postures).
pub struct IkLegs {
    ik: PostureIk,
    targets: Vec<(Pose, Pose, Pose)>,
    q: JointVector,
}

impl IkLegs {
    /// Sets up the workload on the thesis model.
    pub fn new() -> Self {
        let model = RobotModel::thesis();
        let ik = PostureIk::new(&model).expect("thesis geometry suits the closed form");
        let mut d = KinematicsData::default();
        let targets = sample_postures(&model, 64)
            .iter()
            .map(|q| {
                forward_kinematics(
                    &model,
                    model.tree(Root::RightFoot),
                    &Pose::IDENTITY,
                    q,
                    &mut d,
                );
                (
                    Pose::new(d.link_rotation[LINK_RIGHT_FOOT], d.joint_origin[0]),
                    Pose::new(d.link_rotation[LINK_LEFT_FOOT], d.joint_origin[13]),
                    d.link_pose(LINK_PELVIS),
                )
            })
            .collect();
        Self {
            ik,
            targets,
            q: [0.0; NUM_JOINTS],
        }
    }

    /// One solve of both legs for target `i mod 64`.
    #[inline]
    pub fn run(&mut self, i: usize) -> f64 {
        let (r, l, p) = black_box(&self.targets[i & 63]);
        self.ik
            .solve_legs(r, l, p, &mut self.q)
            .expect("sample postures are reachable");
        self.q[3]
    }
}

impl Default for IkLegs {
    fn default() -> Self {
        Self::new()
    }
}

/// Search A (6237 variants, 100 Hz) with every variant sampled over the whole cycle on all
/// cores: the search's worst case (stopping at the first failure, most variants end within 2 s
/// of the cycle). One run, wall seconds.
pub fn search_a_full_s() -> f64 {
    let settings = crate::search::SearchSettings {
        full_cycle: true,
        ..Default::default()
    };
    let (_, seconds) = crate::search::timed(
        &RobotModel::thesis(),
        &aaubot_core::trajectory::search::SearchGrid::a(),
        &aaubot_core::trajectory::GaitParams::thesis_best(),
        &settings,
        &mut |_, _, _| {},
    );
    seconds
}

/// One gait variant (Table 7.3, valid) evaluated over a full cycle at 100 Hz: the unit of
/// work of the trajectory search and of the viewer's live regeneration.
pub struct TrajectoryEval {
    model: RobotModel,
    gait: aaubot_core::trajectory::GaitParams,
}

impl TrajectoryEval {
    /// Sets up the workload.
    pub fn new() -> Self {
        Self {
            model: RobotModel::thesis(),
            gait: aaubot_core::trajectory::GaitParams::thesis_best(),
        }
    }

    /// Plans and evaluates the gait once; returns its minimum margin.
    pub fn run(&mut self) -> f64 {
        let plan = aaubot_core::trajectory::GaitPlan::new(&self.model, black_box(&self.gait))
            .expect("valid gait");
        plan.evaluate(100.0, 2f64.to_radians(), false).min_margin_m
    }
}

impl Default for TrajectoryEval {
    fn default() -> Self {
        Self::new()
    }
}

/// A long SOSM stream (two channels at 1250 Hz, 0x02 doubled where it occurs), decoded whole.
pub struct SosmDecode {
    /// The stream bytes.
    pub bytes: Vec<u8>,
}

impl SosmDecode {
    /// About 1 MB of stream.
    pub fn new() -> Self {
        let mut bytes = Vec::with_capacity(1 << 20);
        let mut k: u32 = 0;
        while bytes.len() < 1 << 20 {
            let p = aaubot_core::io::lorenz::SosmPacket {
                sync: k as u8,
                a: (k.wrapping_mul(2654435761) >> 16) as i16,
                b: Some((k.wrapping_mul(40503) >> 3) as i16),
            };
            let mut buf = [0u8; 10];
            let n = p.encode(&mut buf);
            bytes.extend_from_slice(&buf[..n]);
            k += 1;
        }
        Self { bytes }
    }

    /// Decodes the stream; returns the packet count.
    pub fn run(&self) -> u64 {
        let mut d = aaubot_core::io::lorenz::LorenzDecoder::streaming(2);
        let mut n = 0u64;
        d.feed(black_box(&self.bytes), |e| {
            if let aaubot_core::io::lorenz::LorenzEvent::Sosm(p) = e {
                n += u64::from(p.sync & 1) + 1;
            }
        });
        n
    }
}

impl Default for SosmDecode {
    fn default() -> Self {
        Self::new()
    }
}

/// A long Xsens capture of MTData (Euler + sample counter, 19-byte frames), decoded and parsed.
pub struct XsensDecode {
    /// The capture.
    pub bytes: Vec<u8>,
}

impl XsensDecode {
    /// About 1 MB of frames.
    pub fn new() -> Self {
        use aaubot_core::io::xsens::{
            MAX_DATA, MAX_FRAME, MtData, MtFrame, Orientation, encode_mtdata, mid,
        };
        let mut bytes = Vec::with_capacity(1 << 20);
        let mut k: u32 = 0;
        while bytes.len() < 1 << 20 {
            let d = MtData {
                orientation: Some(Orientation::Euler {
                    roll_deg: k as f32 * 0.01,
                    pitch_deg: -(k as f32) * 0.02,
                    yaw_deg: 90.0,
                }),
                sample_counter: Some(k as u16),
                ..Default::default()
            };
            let mut payload = [0u8; MAX_DATA];
            let n = encode_mtdata(&d, 0x0004, 5, &mut payload).expect("Euler + counter encodes");
            let mut buf = [0u8; MAX_FRAME];
            let m = MtFrame::new(mid::MT_DATA, &payload[..n])
                .expect("short frame")
                .encode(&mut buf);
            bytes.extend_from_slice(&buf[..m]);
            k += 1;
        }
        Self { bytes }
    }

    /// Decodes and parses every frame; returns a checksum of the sample counters.
    pub fn run(&self) -> u64 {
        let mut d = aaubot_core::io::xsens::MtDecoder::new();
        let mut sum = 0u64;
        d.feed(black_box(&self.bytes), |e| {
            if let aaubot_core::io::xsens::MtEvent::Frame(f) = e
                && let Ok(m) = aaubot_core::io::xsens::parse_mtdata(f.data, 0x0004, 5)
            {
                sum += u64::from(m.sample_counter.unwrap_or(0));
            }
        });
        sum
    }
}

impl Default for XsensDecode {
    fn default() -> Self {
        Self::new()
    }
}

/// A cycle's worth of AAU-BOT1 CAN frames (TxPDOs, RxPDOs, SYNC) decoded one after another.
pub struct CanDecode {
    /// The frames.
    pub frames: Vec<aaubot_core::io::can::CanFrame>,
}

impl CanDecode {
    /// 4096 frames: TxPDO 1/2/3 of every EPOS, velocity and current commands, SYNC.
    pub fn new() -> Self {
        use aaubot_core::io::can::CanFrame;
        let mut frames = Vec::new();
        let mut k: u32 = 0;
        while frames.len() < 4096 {
            let node = [
                2u16, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 15, 16, 17, 18, 19, 23, 24, 25, 30, 31,
                32,
            ][(k % 23) as usize];
            let v = k.wrapping_mul(2654435761).to_le_bytes();
            let d = [v[0], v[1], v[2], v[3], v[3], v[2], v[1], v[0]];
            frames.push(CanFrame::data_frame(0x180 + node, &d).expect("valid"));
            frames.push(CanFrame::data_frame(0x280 + node, &d).expect("valid"));
            frames.push(
                CanFrame::data_frame(if k % 2 == 0 { 0x202 } else { 0x405 }, &d).expect("valid"),
            );
            frames.push(CanFrame::data_frame(0x080, &[]).expect("valid"));
            k += 1;
        }
        Self { frames }
    }

    /// Decodes every frame; returns how many decoded.
    pub fn run(&self) -> usize {
        black_box(&self.frames)
            .iter()
            .filter(|f| aaubot_core::io::canopen::decode(f).is_ok())
            .count()
    }
}

impl Default for CanDecode {
    fn default() -> Self {
        Self::new()
    }
}

/// CRBA + RNEA of a dynamic model at sample postures and velocities.
pub struct Dynamics {
    dm: aaubot_core::dynamics::DynModel,
    postures: Vec<JointVector>,
    data: aaubot_core::dynamics::DynData,
    m: aaubot_core::dynamics::DofMatrix,
    tau: [f64; aaubot_core::dynamics::MAX_DOF],
}

impl Dynamics {
    /// The 17-joint SSP-R control model, or the 25-coordinate floating model.
    pub fn new(kind: aaubot_core::dynamics::DynKind) -> Self {
        let model = RobotModel::thesis();
        let dm = aaubot_core::dynamics::DynModel::new(&model, kind);
        let n = dm.dof();
        Self {
            dm,
            postures: sample_postures(&model, 64),
            data: Default::default(),
            m: aaubot_core::dynamics::DofMatrix::zeros(n),
            tau: [0.0; 25],
        }
    }

    /// M by CRBA and the bias V + G by RNEA (zero acceleration) for posture `i mod 64`.
    pub fn run(&mut self, i: usize) -> f64 {
        let q = black_box(&self.postures[i & 63]);
        let n = self.dm.dof();
        let qd: [f64; 25] = core::array::from_fn(|k| 0.1 * (k as f64 - 12.0) / 12.0);
        self.dm.mass_and_bias(
            &aaubot_core::DMat3::IDENTITY,
            q,
            &qd[..n],
            &mut self.data,
            &mut self.m,
            &mut self.tau[..n],
        );
        self.m.a[0][0] + self.tau[0]
    }
}

/// One plant step of the standing robot with the joints held (dynamics, contact, gears,
/// friction).
pub struct PlantStep {
    plant: aaubot_core::plant::Plant,
    state: aaubot_core::plant::PlantState,
    reference: JointVector,
}

impl PlantStep {
    /// The thesis robot standing at the zero pose, settled for 0.2 s.
    pub fn new() -> Self {
        let model = RobotModel::thesis();
        let mut plant =
            aaubot_core::plant::Plant::new(&model, aaubot_core::plant::PlantSettings::default())
                .expect("default settings are valid");
        let mut state = plant.standing(&[0.0; NUM_JOINTS]);
        let reference = state.q;
        for _ in 0..400 {
            let i = plant.hold(&state, &reference);
            plant.step(&mut state, &i);
        }
        Self {
            plant,
            state,
            reference,
        }
    }

    /// One step.
    pub fn run(&mut self) -> f64 {
        let i = self.plant.hold(&self.state, &self.reference);
        self.plant.step(&mut self.state, black_box(&i)).com.z
    }
}

impl Default for PlantStep {
    fn default() -> Self {
        Self::new()
    }
}

/// One estimator step and one controller step of the ideal scenario, from the state it has
/// 8 s into the gait (single support on the left foot: every joint of the right leg moving).
pub struct ControlStep {
    filter: aaubot_core::estimator::robot::RobotFilter,
    controller: aaubot_core::control::posture::PostureController,
    last: aaubot_core::sim::LastSample,
}

impl ControlStep {
    /// Runs the ideal scenario for 8 s to get there (about a second of set-up).
    pub fn new() -> Self {
        let model = RobotModel::thesis();
        let spec = aaubot_core::sim::scenario("ideal").expect("the ideal scenario exists");
        let mut run = aaubot_core::sim::ClosedLoop::new(&model, spec, &Default::default())
            .expect("the ideal scenario sets up");
        run.run(8.0, &mut |_| {});
        let c = run
            .thesis_controller()
            .expect("ideal runs Chapter 6's controller");
        Self {
            filter: c.filter().clone(),
            controller: c
                .posture_controller()
                .expect("ideal uses computed torque")
                .clone(),
            last: c.last_sample().clone(),
        }
    }

    /// One UKF step (68 states; the covariance mapped, F P F^T, the default) from the filter's
    /// state at 8 s of the ideal run, on a fresh copy each time (the copy, about 90 kB: P, Q,
    /// R and the model's matrices, is in the time). Stepping one
    /// filter again and again on the same sample would drive it away from any state the loop
    /// reaches, into covariances that need regularising (extra factorisations).
    pub fn ukf(&mut self) -> f64 {
        let l = &self.last;
        let mut filter = self.filter.clone();
        let _ = filter.step(
            black_box(&l.filter_current_a),
            &l.motor_angle_rad,
            &l.motor_rate_rad_s,
            l.weight,
        );
        filter.angles()[0]
    }

    /// One posture controller step (blended M and load, LQR, friction compensation, currents).
    pub fn controller(&mut self) -> f64 {
        let l = &self.last;
        let q = self.filter.angles();
        let qd = self.filter.rates();
        self.controller
            .step(
                &l.q_ref,
                &l.qd_ref,
                &l.qdd_ref,
                black_box(&q),
                &qd,
                l.weight,
                0.004,
            )
            .current_a[0]
    }
}

impl Default for ControlStep {
    fn default() -> Self {
        Self::new()
    }
}

/// Wall time of the ideal scenario's whole gait cycle (30 s) [s].
pub fn scenario_ideal_s() -> f64 {
    scenario_wall_s(&Default::default())
}

/// Wall time of the ideal scenario's 30 s cycle with its sensors and commands routed through
/// the simulated buses [s].
pub fn scenario_frames_s() -> f64 {
    scenario_wall_s(&aaubot_core::sim::LoopSettings {
        bus: Some(Default::default()),
        ..Default::default()
    })
}

fn scenario_wall_s(settings: &aaubot_core::sim::LoopSettings) -> f64 {
    let model = RobotModel::thesis();
    let spec = aaubot_core::sim::scenario("ideal").expect("the ideal scenario exists");
    let started = Instant::now();
    let mut run = aaubot_core::sim::ClosedLoop::new(&model, spec, settings)
        .expect("the ideal scenario sets up");
    run.run(30.0, &mut |_| {});
    black_box(run.time_s());
    started.elapsed().as_secs_f64()
}

/// One 250 Hz cycle of the bus layer: SYNC and 23 TxPDOs, the host decoding them, six SOSM
/// lines and the IMU, the current RxPDOs encoded and delivered to the drives.
pub struct BusCycle {
    bus: aaubot_core::rig::RobotBus,
    host: aaubot_core::host::Host,
    serial: aaubot_core::rig::serial::SerialDevices,
    serial_host: aaubot_core::host::serial::SerialHost,
    reading: aaubot_core::plant::sensors::SensorReadings,
    q: [f64; aaubot_core::model::NUM_JOINTS],
    current: [f64; aaubot_core::model::NUM_JOINTS],
    t: f64,
}

impl Default for BusCycle {
    fn default() -> Self {
        Self::new()
    }
}

impl BusCycle {
    /// Started drives and the readings of the robot standing.
    pub fn new() -> Self {
        use aaubot_core::host::Host;
        use aaubot_core::model::NUM_JOINTS;
        use aaubot_core::plant::{Plant, PlantSettings, sensors::Sensors};
        use aaubot_core::rig::{RobotBus, serial::SerialDevices};
        let model = RobotModel::thesis();
        let plant = Plant::new(&model, PlantSettings::default()).expect("the plant");
        let state = plant.standing(&[0.0; NUM_JOINTS]);
        let mut sensors = Sensors::new(&plant, Default::default());
        let reading = sensors.read(&plant, &state, &Default::default());
        let mut bus = RobotBus::new(&model, 250.0, Default::default()).expect("the buses");
        let mut host = Host::new(&model);
        host.power_up(&mut bus, &reading, &state.q);
        Self {
            bus,
            host,
            serial: SerialDevices::new(),
            serial_host: Default::default(),
            reading,
            q: state.q,
            current: core::array::from_fn(|j| 0.1 * j as f64 - 0.9),
            t: 0.0,
        }
    }

    /// One cycle.
    pub fn run(&mut self) -> f64 {
        self.t += 0.004;
        let frames = self.bus.sync(self.t, &self.reading);
        let got = self.host.read(&frames).encoder_qc[4];
        let serial = self
            .serial_host
            .receive(&self.serial.transmit(0.004, &self.reading));
        let commands = self.host.current_commands(&self.current);
        let (applied, _) = self.bus.deliver(&commands, &self.reading, &self.q);
        applied[4] + f64::from(got) + serial.map_or(0.0, |s| s.fts_strain[0][0])
    }
}

/// Median time per call of `f` in microseconds: batches of calls for about `budget` in all.
pub fn median_us(budget: Duration, mut f: impl FnMut(usize)) -> f64 {
    // Calibrate a batch to about 2 ms.
    let mut batch = 1usize;
    loop {
        let t = Instant::now();
        for i in 0..batch {
            f(i);
        }
        if t.elapsed() > Duration::from_micros(2000) || batch > 1 << 26 {
            break;
        }
        batch *= 2;
    }
    let mut samples = Vec::new();
    let start = Instant::now();
    while start.elapsed() < budget || samples.len() < 5 {
        let t = Instant::now();
        for i in 0..batch {
            f(i);
        }
        samples.push(t.elapsed().as_secs_f64() * 1e6 / batch as f64);
    }
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// Runs every workload and returns `(key, median)` pairs, printing progress to `progress`.
pub fn run_all(budget: Duration, progress: &mut dyn std::io::Write) -> Vec<(&'static str, f64)> {
    let mut out = Vec::new();
    let _ = writeln!(progress, "bench: fk_com_us ...");
    let mut fk = FkCom::new();
    out.push((
        "fk_com_us",
        median_us(budget, |i| {
            black_box(fk.run(i));
        }),
    ));
    let _ = writeln!(progress, "bench: ik_legs_us ...");
    let mut ik = IkLegs::new();
    out.push((
        "ik_legs_us",
        median_us(budget, |i| {
            black_box(ik.run(i));
        }),
    ));
    let _ = writeln!(progress, "bench: trajectory_eval_ms ...");
    let mut tr = TrajectoryEval::new();
    let us = median_us(budget, |_| {
        black_box(tr.run());
    });
    out.push(("trajectory_eval_ms", us / 1000.0));
    let _ = writeln!(progress, "bench: search_a_full_s ...");
    out.push(("search_a_full_s", search_a_full_s()));
    let _ = writeln!(progress, "bench: crba_rnea_ssp_us ...");
    let mut d = Dynamics::new(aaubot_core::dynamics::DynKind::RightFoot);
    out.push((
        "crba_rnea_ssp_us",
        median_us(budget, |i| {
            black_box(d.run(i));
        }),
    ));
    let _ = writeln!(progress, "bench: floating_m_bias_us ...");
    let mut d = Dynamics::new(aaubot_core::dynamics::DynKind::Floating);
    out.push((
        "floating_m_bias_us",
        median_us(budget, |i| {
            black_box(d.run(i));
        }),
    ));
    let _ = writeln!(progress, "bench: plant_step_us ...");
    let mut ps = PlantStep::new();
    out.push((
        "plant_step_us",
        median_us(budget, |_| {
            black_box(ps.run());
        }),
    ));
    let _ = writeln!(progress, "bench: ukf_step_us, controller_step_us ...");
    let mut cs = ControlStep::new();
    out.push((
        "ukf_step_us",
        median_us(budget, |_| {
            black_box(cs.ukf());
        }),
    ));
    out.push((
        "controller_step_us",
        median_us(budget, |_| {
            black_box(cs.controller());
        }),
    ));
    let _ = writeln!(progress, "bench: scenario_ideal_s ...");
    out.push(("scenario_ideal_s", scenario_ideal_s()));
    let _ = writeln!(progress, "bench: bus_cycle_us, scenario_frames_s ...");
    let mut bc = BusCycle::new();
    out.push((
        "bus_cycle_us",
        median_us(budget, |_| {
            black_box(bc.run());
        }),
    ));
    out.push(("scenario_frames_s", scenario_frames_s()));
    let _ = writeln!(progress, "bench: sosm_decode_mb_s ...");
    let sosm = SosmDecode::new();
    let us = median_us(budget, |_| {
        black_box(sosm.run());
    });
    out.push(("sosm_decode_mb_s", sosm.bytes.len() as f64 / us));
    let _ = writeln!(progress, "bench: xsens_decode_mb_s ...");
    let xs = XsensDecode::new();
    let us = median_us(budget, |_| {
        black_box(xs.run());
    });
    out.push(("xsens_decode_mb_s", xs.bytes.len() as f64 / us));
    let _ = writeln!(progress, "bench: can_decode_mframes_s ...");
    let can = CanDecode::new();
    let us = median_us(budget, |_| {
        black_box(can.run());
    });
    out.push(("can_decode_mframes_s", can.frames.len() as f64 / us));
    let _ = writeln!(progress, "bench: slider_release_ms ...");
    out.push(("slider_release_ms", slider_release_ms(budget)));
    let _ = writeln!(progress, "bench: headless_fps_720p ...");
    match headless_frames(budget, aaubot_viewer::Layers::default()) {
        Ok((fps, cpu_ms)) => {
            out.push(("headless_fps_720p", fps));
            out.push(("renderer_cpu_ms", cpu_ms));
        }
        Err(e) => {
            let _ = writeln!(progress, "bench: headless_fps_720p skipped: {e}");
        }
    }
    // The same frames with the inertia boxes alone (the drawing before the visual geometry):
    // what the visual shapes and the shadow cost, measured in the same run.
    let boxes = aaubot_viewer::Layers::parse("inertia").unwrap_or_default();
    if let Ok((fps, _)) = headless_frames(budget, boxes) {
        out.push(("headless_fps_720p_boxes", fps));
    }
    out
}

/// From a slider's release to the first scene of the new run, in the app (native): the balance
/// gain of the closed-loop ideal scenario set to alternating values, each change validated,
/// built (LQR design, UKF set-up, the gait's reference) and its first scene computed. Median
/// [ms]; the frame's drawing is `renderer_cpu_ms`.
pub fn slider_release_ms(budget: Duration) -> f64 {
    let mut app = aaubot_viewer::app::App::with_config(aaubot_core::config::Config::default());
    let key = "control/balance/kp_rad_per_m/1";
    let mut samples = Vec::new();
    let start = Instant::now();
    while start.elapsed() < budget || samples.len() < 5 {
        let value = if samples.len() % 2 == 0 { "2.9" } else { "3.1" };
        let t = Instant::now();
        let changed = app.set_param(key, value);
        let shown = app.scene().is_some();
        samples.push(t.elapsed().as_secs_f64() * 1e3);
        assert!(
            changed.is_ok() && shown,
            "the slider change is applied and shown"
        );
    }
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// Offscreen 1280x720 frames of the walking scene with `layers` drawn (render + readback):
/// median frames per second and the renderer's median CPU time per frame [ms].
pub fn headless_frames(
    budget: Duration,
    layers: aaubot_viewer::Layers,
) -> Result<(f64, f64), String> {
    let model = RobotModel::thesis();
    let mut run = crate::render::SceneSource::new(
        "walk",
        &model,
        &aaubot_core::trajectory::GaitParams::default(),
    )?;
    let scenes: Vec<_> = (0..16)
        .map(|k| run.scene_at(k as f64 * 1.5))
        .collect::<Result<_, _>>()?;
    let mut off = aaubot_viewer::Offscreen::new(1280, 720).map_err(|e| e.to_string())?;
    off.set_layers(layers);
    let (mut frame_s, mut cpu_s) = (Vec::new(), Vec::new());
    let start = Instant::now();
    let mut k = 0;
    while start.elapsed() < budget || frame_s.len() < 8 {
        let scene = &scenes[k % scenes.len()];
        let cam =
            aaubot_viewer::OrbitCamera::preset(aaubot_viewer::CameraPreset::Follow, scene).view();
        let t = Instant::now();
        black_box(off.render(scene, &cam).map_err(|e| e.to_string())?);
        // The first frames compile pipelines; leave them out.
        if k >= 2 {
            frame_s.push(t.elapsed().as_secs_f64());
            cpu_s.push(off.last_cpu_s());
        }
        k += 1;
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    Ok((1.0 / median(&mut frame_s), 1e3 * median(&mut cpu_s)))
}
