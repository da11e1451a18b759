//! The simulated CAN side of AAU-BOT1 (Section 4.3, Appendix B): five buses at 1 Mbit/s with
//! the 23 EPOS of Table B.1, fed by the plant's sensor models.
//!
//! One control cycle, as on the robot: the host sends SYNC on every bus, each drive answers with
//! its TxPDOs (encoder count, speed, current, potentiometer) sampled at the SYNC
//! ([`RobotBus::sync`]); the host computes and sends its controlwords, SDOs and RxPDO set points,
//! and the drives deliver their currents for the period ([`RobotBus::deliver`]). Every frame's
//! exact bit length with worst-case stuffing (PROTOCOLS.md section 5) adds to its bus's load; a
//! cycle whose frames do not fit the period is a deadline miss, counted. Faults are injected
//! from a seeded generator (lost frames, corrupted frames the receiver's CRC rejects, a drive
//! fault at a given time), so every run is reproducible.
//!
//! The on-board computer's side, which encodes current commands into the RxPDOs of Table 4.5
//! and decodes the TxPDOs into the encoder readings the estimator uses, is
//! [`crate::host::Host`]; the frames are [`crate::io`]'s codecs.

pub mod epos;
pub mod serial;

pub use epos::{DriveSettings, EposDevice, emcy};

use crate::io::busload::{BIT_RATE, worst_case_bits};
use crate::io::can::CanFrame;
use crate::io::canopen::{self, CanMessage, CommandKind, EposMap, OperationMode, Sdo, nmt, object};
use crate::model::{NUM_JOINTS, RobotModel};
use crate::readings::SensorReadings;
use alloc::string::String;
use alloc::vec::Vec;

/// Number of CAN buses.
pub const BUSES: usize = 5;

/// `v` rounded to the nearest int16, saturated (0 for NaN): how the devices put a value in
/// their 16-bit fields.
pub fn saturating_i16(v: f64) -> i16 {
    let r = libm::round(v);
    if r.is_nan() {
        0
    } else {
        r.clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
    }
}

/// A current [A] as the EPOS's int16 mA.
pub fn milliamperes(current_a: f64) -> i16 {
    saturating_i16(current_a * 1000.0)
}

/// Seeded fault injection.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSettings {
    /// Seed of the generator.
    pub seed: u64,
    /// Probability that a frame is lost (never arrives).
    pub frame_loss: f64,
    /// Probability that a frame is corrupted on the wire: the receiver's CRC rejects it and
    /// its error counter rises.
    pub corruption: f64,
    /// A drive fault (over current) of node `0` at time `1` [s].
    pub drive_fault: Option<(u8, f64)>,
}

impl Default for FaultSettings {
    fn default() -> Self {
        Self {
            seed: 1,
            frame_loss: 0.0,
            corruption: 0.0,
            drive_fault: None,
        }
    }
}

/// Settings of the simulated buses.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusSettings {
    /// TxPDOs each drive answers a SYNC with (1: position + speed; 2 adds current +
    /// potentiometer; 3 adds position + current).
    pub txpdos: u8,
    /// The drives' controllers, limits and time-out.
    pub drive: DriveSettings,
    /// Fault injection.
    pub faults: FaultSettings,
    /// The host starts the drives before the first cycle (a scenario run); `false` leaves
    /// them switched off for the operator's commands (Section 4.4).
    #[serde(default = "yes")]
    pub auto_start: bool,
}

fn yes() -> bool {
    true
}

impl Default for BusSettings {
    fn default() -> Self {
        Self {
            txpdos: 1,
            drive: DriveSettings::default(),
            faults: FaultSettings::default(),
            auto_start: true,
        }
    }
}

/// One bus's counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BusStats {
    /// Bus number 1-5.
    pub bus: u8,
    /// Frames put on the bus.
    pub frames: u64,
    /// Bits of the last cycle (worst-case stuffing).
    pub cycle_bits: u32,
    /// Largest load of any cycle (bits per cycle / bits per period).
    pub max_load: f64,
    /// Cycles whose frames did not fit the period.
    pub deadline_misses: u64,
    /// Frames lost.
    pub lost_frames: u64,
    /// Frames rejected by the receiver's CRC (corrupted).
    pub crc_errors: u64,
    /// Time from the SYNC to the end of the last TxPDO in the last cycle [s].
    pub last_txpdo_latency_s: f64,
}

/// A frame on a bus at a time, for captures (`aaubot capture`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Captured {
    /// When it was sent [s].
    pub time_s: f64,
    /// Bus 1-5.
    pub bus: u8,
    /// The frame.
    pub frame: CanFrame,
}

/// The five buses and their drives.
#[derive(Clone, Debug)]
pub struct RobotBus {
    settings: BusSettings,
    rate_hz: f64,
    map: EposMap,
    drives: Vec<EposDevice>,
    limits: [(f64, f64); NUM_JOINTS],
    qc_per_rad: f64,
    stats: [BusStats; BUSES],
    rng: u64,
    transmissions: bool,
    nmt_operational: bool,
    /// Bits of the cycle in progress, per bus, and of its SYNC + TxPDOs.
    cycle_bits: [u32; BUSES],
    txpdo_bits: [u32; BUSES],
    capture: Option<Vec<Captured>>,
    time_s: f64,
    injected: bool,
}

/// Frames one way in one cycle.
pub type Frames = Vec<CanFrame>;

impl RobotBus {
    /// The buses of `model` (Table B.1's nodes from its joint table) at `rate_hz`.
    pub fn new(model: &RobotModel, rate_hz: f64, settings: BusSettings) -> Result<Self, String> {
        if !(1..=3).contains(&settings.txpdos) {
            return Err(alloc::format!("txpdos {} must be 1-3", settings.txpdos));
        }
        let f = &settings.faults;
        let p_ok = |p: f64| p.is_finite() && (0.0..=1.0).contains(&p);
        if !(p_ok(f.frame_loss) && p_ok(f.corruption) && f.frame_loss + f.corruption <= 1.0) {
            return Err("fault probabilities must be in 0..1 and sum to at most 1".into());
        }
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(alloc::format!("control rate {rate_hz} Hz must be > 0"));
        }
        let map = EposMap::new(model);
        let drives: Vec<EposDevice> = map.axes().map(|a| EposDevice::new(*a)).collect();
        let limits = core::array::from_fn(|j| {
            let p = &model.params().joints[j];
            (p.lower_rad, p.upper_rad)
        });
        let qc = f64::from(model.params().sensors.encoder_quadcounts_per_rev);
        Ok(Self {
            settings,
            rate_hz,
            map,
            drives,
            limits,
            qc_per_rad: qc / core::f64::consts::TAU,
            stats: core::array::from_fn(|b| BusStats {
                bus: b as u8 + 1,
                ..Default::default()
            }),
            // xorshift64 must not start at 0.
            rng: settings.faults.seed | 1,
            transmissions: true,
            nmt_operational: false,
            cycle_bits: [0; BUSES],
            txpdo_bits: [0; BUSES],
            capture: None,
            time_s: 0.0,
            injected: false,
        })
    }

    /// The drives, by node id.
    pub fn drives(&self) -> &[EposDevice] {
        &self.drives
    }

    /// The drive of `node`.
    pub fn drive(&self, node: u8) -> Option<&EposDevice> {
        self.drives.iter().find(|d| d.axis.node == node)
    }

    /// Every bus's counters.
    pub fn stats(&self) -> &[BusStats; BUSES] {
        &self.stats
    }

    /// The settings.
    pub fn settings(&self) -> &BusSettings {
        &self.settings
    }

    /// Starts (or stops) recording every frame on every bus.
    pub fn set_capture(&mut self, on: bool) {
        self.capture = on.then(Vec::new);
    }

    /// The frames recorded since capture started.
    pub fn captured(&self) -> &[Captured] {
        self.capture.as_deref().unwrap_or(&[])
    }

    /// Whether the host's frames reach the buses (the operator's "disable CAN transmissions"
    /// turns it off: the drives then time out by their life guard).
    pub fn set_transmissions(&mut self, on: bool) {
        self.transmissions = on;
    }

    /// Whether the host transmits.
    pub fn transmissions(&self) -> bool {
        self.transmissions
    }

    /// Resets every bus's counters (the operator's "reset CAN error counts").
    pub fn reset_stats(&mut self) {
        for s in &mut self.stats {
            *s = BusStats {
                bus: s.bus,
                ..Default::default()
            };
        }
    }

    fn random(&mut self) -> f64 {
        // xorshift64*: plenty for fault injection, and the same on every target.
        let mut x = self.rng;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.rng = x;
        (x.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Puts `frame` on bus `bus` (1-5): counts its bits, records it, and decides whether it
    /// arrives (fault injection).
    fn transmit(&mut self, bus: usize, frame: &CanFrame) -> bool {
        // Worst-case stuffing for the deadline (the exact length depends on the data).
        let bits = worst_case_bits(embedded_can::Frame::data(frame).len());
        self.cycle_bits[bus] += bits;
        let s = &mut self.stats[bus];
        s.frames += 1;
        if let Some(c) = &mut self.capture {
            c.push(Captured {
                time_s: self.time_s,
                bus: bus as u8 + 1,
                frame: *frame,
            });
        }
        let (loss, corrupt) = (
            self.settings.faults.frame_loss,
            self.settings.faults.corruption,
        );
        if loss + corrupt <= 0.0 {
            return true;
        }
        let r = self.random();
        let s = &mut self.stats[bus];
        if r < loss {
            s.lost_frames += 1;
            false
        } else if r < loss + corrupt {
            s.crc_errors += 1;
            false
        } else {
            true
        }
    }

    /// The buses a host frame goes on: broadcasts (NMT, SYNC, controlword 0x501) on all,
    /// node frames on their node's bus, an RxPDO on its nodes' bus.
    fn buses_of(&self, frame: &CanFrame) -> Vec<usize> {
        let all = || (0..BUSES).collect();
        let node_bus = |node: u8| {
            self.map
                .axis(node)
                .map(|a| usize::from(a.bus.clamp(1, 5)) - 1)
        };
        match canopen::decode(frame) {
            Ok(CanMessage::Nmt { .. } | CanMessage::Sync | CanMessage::Controlword(_)) => all(),
            Ok(CanMessage::Sdo { node, .. }) => node_bus(node).into_iter().collect(),
            Ok(CanMessage::Command(c)) => node_bus(c.nodes[0]).into_iter().collect(),
            _ => all(),
        }
    }

    /// Starts the cycle at `time_s`: SYNC on every bus, the drives' TxPDOs (sampled from
    /// `readings`), any EMCY raised since the last cycle. Returns what reaches the host.
    pub fn sync(&mut self, time_s: f64, readings: &SensorReadings) -> Frames {
        self.time_s = time_s;
        self.cycle_bits = [0; BUSES];
        let sync = canopen::encode(&CanMessage::Sync).expect("SYNC encodes");
        for b in 0..BUSES {
            self.transmit(b, &sync);
        }
        let mut to_host = Vec::new();
        if let Some((node, t)) = self.settings.faults.drive_fault
            && !self.injected
            && time_s >= t
        {
            self.injected = true;
            if let Some(d) = self.drives.iter_mut().find(|d| d.axis.node == node) {
                d.fault(emcy::OVER_CURRENT);
            }
        }
        for k in 0..self.drives.len() {
            let (axis, codes) = (self.drives[k].axis, self.drives[k].take_emcy());
            let bus = usize::from(axis.bus.clamp(1, 5)) - 1;
            for code in codes {
                let f = canopen::encode(&CanMessage::Emcy {
                    node: axis.node,
                    code,
                    register: 0x01,
                    vendor: [0; 5],
                })
                .expect("EMCY encodes");
                if self.transmit(bus, &f) {
                    to_host.push(f);
                }
            }
            if !self.nmt_operational {
                // PDOs go out only in NMT operational.
                continue;
            }
            let j = axis.joint;
            // Potentiometer: 10 bits over 0-5 V (Section 4.2).
            let mv = (f64::from(readings.potentiometer[j]) * 5000.0 / 1023.0) as i16;
            for pdo in 1..=self.settings.txpdos {
                let fb =
                    self.drives[k].txpdo(pdo, readings.encoder_qc[j], readings.motor_rpm[j], mv);
                let f = canopen::encode(&CanMessage::Feedback(fb)).expect("TxPDO encodes");
                if self.transmit(bus, &f) {
                    to_host.push(f);
                }
            }
        }
        self.txpdo_bits = self.cycle_bits;
        to_host
    }

    /// Ends the cycle: the host's `frames` go on their buses (unless transmissions are off),
    /// the drives act on what arrives and deliver their currents for the period from the
    /// sensor `readings` and the joint angles `q`. Returns the current per motor of every
    /// joint [A] (a dual joint's two drives averaged) and the SDO answers for the host.
    pub fn deliver(
        &mut self,
        frames: &[CanFrame],
        readings: &SensorReadings,
        q: &[f64; NUM_JOINTS],
    ) -> ([f64; NUM_JOINTS], Frames) {
        let mut answers = Vec::new();
        if self.transmissions {
            for f in frames {
                for b in self.buses_of(f) {
                    if self.transmit(b, f) {
                        self.receive(f, &mut answers);
                    }
                }
            }
        }
        // The drives' SDO answers use the same buses (they reach the host next cycle).
        for answer in &answers {
            let node = answer.cob_id().saturating_sub(0x580) as u8;
            let bus = self
                .map
                .axis(node)
                .map_or(0, |a| usize::from(a.bus.clamp(1, 5)) - 1);
            self.transmit(bus, answer);
        }
        self.zero_current_partners();
        let dt = 1.0 / self.rate_hz;
        let mut sum = [0.0; NUM_JOINTS];
        let mut count = [0u8; NUM_JOINTS];
        for d in &mut self.drives {
            let j = d.axis.joint;
            let angle = (f64::from(readings.encoder_qc[j]) + 0.5) / self.qc_per_rad;
            let rate = f64::from(readings.motor_rpm[j]) * core::f64::consts::TAU / 60.0;
            sum[j] += d.cycle(
                &self.settings.drive,
                dt,
                q[j],
                self.limits[j],
                angle,
                rate,
                self.qc_per_rad,
            );
            count[j] += 1;
        }
        self.finish_cycle();
        let currents = core::array::from_fn(|j| {
            if count[j] > 0 {
                sum[j] / f64::from(count[j])
            } else {
                0.0
            }
        });
        (currents, answers)
    }

    /// Load, deadline and latency figures of the cycle just ended.
    fn finish_cycle(&mut self) {
        let period_bits = BIT_RATE / self.rate_hz;
        for b in 0..BUSES {
            let s = &mut self.stats[b];
            s.cycle_bits = self.cycle_bits[b];
            let load = f64::from(self.cycle_bits[b]) / period_bits;
            s.max_load = s.max_load.max(load);
            if load > 1.0 {
                s.deadline_misses += 1;
            }
            s.last_txpdo_latency_s = f64::from(self.txpdo_bits[b]) / BIT_RATE;
        }
    }

    /// A dual joint's second drive runs at zero current while the first is in velocity or
    /// position mode (Section 4.2).
    fn zero_current_partners(&mut self) {
        for k in 0..self.drives.len() {
            if !self.drives[k].axis.second_motor {
                continue;
            }
            let joint = self.drives[k].axis.joint;
            let first_mode = self
                .drives
                .iter()
                .find(|d| d.axis.joint == joint && !d.axis.second_motor)
                .map(|d| d.mode());
            let zero = matches!(
                first_mode,
                Some(OperationMode::Velocity | OperationMode::Position)
            );
            self.drives[k].set_zero_current(zero);
        }
    }

    /// A frame arriving at the drives.
    fn receive(&mut self, frame: &CanFrame, answers: &mut Frames) {
        let Ok(msg) = canopen::decode(frame) else {
            return;
        };
        match msg {
            // Only broadcasts: the host never addresses one node.
            CanMessage::Nmt { command, node: 0 } => match command {
                nmt::START => self.nmt_operational = true,
                nmt::STOP | nmt::PRE_OPERATIONAL => self.nmt_operational = false,
                nmt::RESET_NODE | nmt::RESET_COMMUNICATION => {
                    self.nmt_operational = false;
                    for d in &mut self.drives {
                        let history = d.error_history().to_vec();
                        *d = EposDevice::new(d.axis);
                        // The error history is kept in the drive's EEPROM.
                        for code in history.iter().rev() {
                            d.restore_history(*code);
                        }
                    }
                }
                _ => {}
            },
            CanMessage::Controlword(cw) => {
                for d in &mut self.drives {
                    d.controlword(cw);
                }
            }
            CanMessage::Command(c) => {
                let mode = match c.kind {
                    CommandKind::Current => OperationMode::Current,
                    CommandKind::Velocity => OperationMode::Velocity,
                    CommandKind::Position => OperationMode::Position,
                };
                for k in 0..usize::from(c.count.min(4)) {
                    let Some(joint) = self.map.axis(c.nodes[k]).map(|a| a.joint) else {
                        continue;
                    };
                    // A dual joint's second drive has no slot of its own in Tables 4.3-4.5:
                    // it maps its partner's (our assumption, docs/buses.md), so both motors
                    // get the same current; in velocity and position mode it is held at zero
                    // current anyway.
                    for d in self.drives.iter_mut().filter(|d| {
                        d.axis.node == c.nodes[k] || (d.axis.second_motor && d.axis.joint == joint)
                    }) {
                        d.setpoint(mode, c.raw[k]);
                    }
                }
            }
            CanMessage::Sdo {
                node,
                request: true,
                sdo,
            } => {
                if let Some(answer) = self.sdo(node, sdo) {
                    answers.push(answer);
                }
            }
            _ => {}
        }
    }

    /// A drive's answer to an SDO request (the objects the operator program uses).
    fn sdo(&mut self, node: u8, sdo: Sdo) -> Option<CanFrame> {
        let d = self.drives.iter_mut().find(|d| d.axis.node == node)?;
        let answer = match sdo {
            Sdo::Download {
                index, sub, value, ..
            } => match (index, sub) {
                (object::MODES_OF_OPERATION, 0) => {
                    match OperationMode::from_code(value as u8 as i8) {
                        Some(m) if d.set_mode(m) => Sdo::DownloadAck { index, sub },
                        _ => Sdo::Abort {
                            index,
                            sub,
                            code: 0x0609_0030,
                        },
                    }
                }
                (object::CONTROLWORD, 0) => {
                    d.controlword(value as u16);
                    Sdo::DownloadAck { index, sub }
                }
                (object::ERROR_HISTORY, 0) if value == 0 => {
                    d.clear_history();
                    Sdo::DownloadAck { index, sub }
                }
                _ => Sdo::Abort {
                    index,
                    sub,
                    code: 0x0602_0000,
                },
            },
            Sdo::Upload { index, sub } => {
                let value = match (index, sub) {
                    (object::STATUSWORD, 0) => Some(u32::from(d.statusword())),
                    (object::MODES_DISPLAY, 0) => Some(u32::from(d.mode().code() as u8)),
                    (object::ERROR_HISTORY, 0) => Some(d.error_history().len() as u32),
                    (object::ERROR_HISTORY, k) => d
                        .error_history()
                        .get(usize::from(k) - 1)
                        .map(|c| u32::from(*c)),
                    _ => None,
                };
                match value {
                    Some(value) => Sdo::UploadResponse {
                        index,
                        sub,
                        size: 4,
                        value,
                    },
                    None => Sdo::Abort {
                        index,
                        sub,
                        code: 0x0602_0000,
                    },
                }
            }
            _ => return None,
        };
        canopen::encode(&CanMessage::Sdo {
            node,
            request: false,
            sdo: answer,
        })
        .ok()
    }
}

#[cfg(test)]
mod tests;
