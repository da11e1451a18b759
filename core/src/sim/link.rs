//! The path between the plant's sensors and drives and the controller, chosen once per run:
//! the sensor models read directly, read in the devices' units (mA, amplifier counts), or
//! carried by the simulated CAN frames and serial telegrams (Chapters 3-4) and decoded by the
//! host as the robot's on-board computer does.

use crate::host::serial::SerialHost;
use crate::host::{Host, HostReadings};
use crate::io::can::CanFrame;
use crate::io::xsens::Orientation;
use crate::kinematics::JointVector;
use crate::model::{NUM_JOINTS, RobotModel};
use crate::readings::SensorReadings;
use crate::rig::serial::SerialDevices;
use crate::rig::{BusSettings, RobotBus};
use alloc::borrow::Cow;
use alloc::boxed::Box;
use alloc::string::String;
use alloc::vec::Vec;
use glam::DVec3;

/// How readings reach the controller and currents the drives.
#[derive(Clone, Debug)]
pub enum Link {
    /// The sensor models' values as they are.
    Direct,
    /// The devices' resolutions without the frames: currents in the EPOS's mA, strains in the
    /// Lorenz amplifiers' counts (bit-identical to [`Link::Frames`], tests/tests/buses.rs).
    DeviceUnits,
    /// Through the simulated buses and the host's decoders.
    Frames(Box<FrameIo>),
}

impl Link {
    /// The link for `bus` (frames) or `device_units`, on the plant's `model` at `rate_hz`.
    pub fn new(
        model: &RobotModel,
        rate_hz: f64,
        bus: Option<BusSettings>,
        device_units: bool,
    ) -> Result<Self, String> {
        Ok(match bus {
            Some(b) => Link::Frames(Box::new(FrameIo::new(model, rate_hz, b)?)),
            None if device_units => Link::DeviceUnits,
            None => Link::Direct,
        })
    }

    /// What the controller sees of `reading` at `t` (borrowed on the direct path: no copy per
    /// control sample).
    pub fn read<'a>(
        &mut self,
        t: f64,
        period_s: f64,
        reading: &'a SensorReadings,
    ) -> Cow<'a, SensorReadings> {
        match self {
            Link::Frames(io) => Cow::Owned(io.read(t, period_s, reading)),
            Link::DeviceUnits => Cow::Owned(in_device_units(reading)),
            Link::Direct => Cow::Borrowed(reading),
        }
    }

    /// The currents the drives deliver for the `commanded` ones (with the plant's `reading`
    /// and joint angles `q` for the drives' own feedback).
    pub fn deliver(
        &mut self,
        commanded: JointVector,
        reading: &SensorReadings,
        q: &JointVector,
    ) -> JointVector {
        match self {
            Link::Frames(io) => io.deliver(&commanded, reading, q),
            Link::DeviceUnits => milliamperes(commanded),
            Link::Direct => commanded,
        }
    }

    /// The frame path, when there is one.
    pub fn frames(&self) -> Option<&FrameIo> {
        match self {
            Link::Frames(io) => Some(io),
            _ => None,
        }
    }

    /// The frame path, to queue operator frames.
    pub fn frames_mut(&mut self) -> Option<&mut FrameIo> {
        match self {
            Link::Frames(io) => Some(io),
            _ => None,
        }
    }
}

/// The loop's frame path: the simulated buses, the host, and what they reported.
#[derive(Clone, Debug)]
pub struct FrameIo {
    /// The buses with their drives.
    pub bus: RobotBus,
    host: Host,
    /// SDO answers from the last cycle, reaching the host with the next SYNC.
    pending: Vec<CanFrame>,
    /// Host frames queued by operator commands for the next cycle.
    pub queued: Vec<CanFrame>,
    /// EMCYs received: time, node, code.
    pub emcy: Vec<(f64, u8, u16)>,
    /// TxPDOs that did not arrive (the last value was used).
    pub missing_txpdos: u64,
    /// The Lorenz amplifiers and the MTi.
    pub serial: SerialDevices,
    /// The host's decoders of their lines.
    pub serial_host: SerialHost,
    /// The readings the controller used, per cycle, when recording (`aaubot capture`).
    inputs: Option<Vec<SensorReadings>>,
}

impl FrameIo {
    /// The buses for the plant's `model` at `rate_hz`, powered up when `settings` say so.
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
            serial_host: SerialHost::streaming(),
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
        if let Some(h) = self
            .serial_host
            .receive(&self.serial.transmit(period_s, reading))
        {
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

    /// The serial devices as they power up (idle: no stream, the MTi in config), with the
    /// host's decoders waiting for telegrams: the start of an operator session.
    pub fn serial_power_up_idle(&mut self) {
        self.serial = SerialDevices::idle();
        self.serial_host = SerialHost::idle();
    }

    /// The operator's "start FTS streaming" (`true`) or "stop FTS streaming": the host's
    /// telegram on every line.
    pub fn set_fts_streaming(&mut self, on: bool) {
        let bytes = if on {
            self.serial_host.start_fts_streaming()
        } else {
            self.serial_host.stop_fts_streaming()
        };
        for k in 0..crate::rig::serial::FTS_LINES {
            self.serial.host_sends_fts(k, &bytes);
        }
    }

    /// The operator's "IMU setup" (`true`: GoToMeasurement) or "IMU stop" (GoToConfig).
    pub fn set_imu_measuring(&mut self, on: bool) {
        let bytes = self.serial_host.imu_command(on);
        self.serial.host_sends_imu(&bytes);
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
    pub fn bus_host_latest(&self) -> &HostReadings {
        self.host.latest()
    }

    /// One harness cycle ([`super::ClosedLoop::harness_cycle`]): SYNC and TxPDOs with the held
    /// plant's `reading`, then the queued operator frames and `frames`; the SDO answers and
    /// the EMCYs of the cycle.
    pub fn harness_cycle(
        &mut self,
        time_s: f64,
        period_s: f64,
        frames: &[CanFrame],
        reading: &SensorReadings,
        q: &JointVector,
    ) -> HostReadings {
        let before = self.emcy.len();
        let _ = self.read(time_s, period_s, reading);
        let mut all = core::mem::take(&mut self.queued);
        all.extend_from_slice(frames);
        let (_, answers) = self.bus.deliver(&all, reading, q);
        let mut got = self.host.read(&answers).clone();
        got.emcy = self.emcy[before..]
            .iter()
            .map(|(_, n, c)| (*n, *c))
            .collect();
        got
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

/// The readings as the devices' frames carry them: strains in amplifier counts (encoders and
/// speeds are integers already).
fn in_device_units(r: &SensorReadings) -> SensorReadings {
    use crate::rig::serial::{UM_M_PER_COUNT, strain_count};
    let mut seen = r.clone();
    for v in seen.fts_strain.iter_mut().flatten() {
        *v = f64::from(strain_count(*v)) * UM_M_PER_COUNT;
    }
    seen
}

/// `current` rounded to mA, as the EPOS takes it.
fn milliamperes(mut current: JointVector) -> JointVector {
    for i in &mut current {
        *i = f64::from(crate::rig::milliamperes(*i)) / 1000.0;
    }
    current
}
