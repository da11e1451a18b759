//! The operator program of Section 4.4 as one typed command API: the CLI (`aaubot operator`),
//! the tests and the viewer's operator panel all go through [`Operator::command`].
//!
//! The session follows the thesis's start-up: reset the EPOS, set up a mode, start the motors
//! (optionally move the joints to zero first), start the FTS streams and the IMU, then wait
//! until the operator gives the order to go; only then does the walking controller run. Before
//! the order the robot hangs in its harness: the plant is held at the start posture while the
//! buses and drives run, answer SYNCs, time out and fault as they would (docs/buses.md). A
//! command in the wrong stage is refused with a typed [`Refusal`] saying what it needs; nothing
//! changes then.

use crate::host::Host;
use crate::io::can::CanFrame;
use crate::io::canopen::{self, CanMessage, Cia402State, CommandKind, OperationMode, Sdo, nmt};
use crate::model::{NUM_JOINTS, RobotModel};
use crate::rig::{BusStats, emcy};
use crate::sim::{ClosedLoop, LoopSettings, ScenarioSpec};
use alloc::string::{String, ToString};
use alloc::vec::Vec;

/// Where the start-up stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stage {
    /// Drives powered, switched off.
    PowerOn,
    /// A mode is set up, the motors are off.
    ModeSet,
    /// The motors are on; waiting for the order to go (the wait mode).
    Waiting,
    /// Walking.
    Running,
    /// Quick stop: the drives brake; reset them to start again.
    Stopped,
}

/// The operator's commands (Section 4.4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// Start the SOSM streams of the six amplifiers.
    StartFtsStreaming,
    /// Stop them.
    StopFtsStreaming,
    /// Streaming or not, packets and errors per line.
    FtsStatus,
    /// Bytes each line carried in the last cycle and its load.
    FtsQueueStatus,
    /// Put the MTi into measurement mode.
    ImuSetup,
    /// Stop its measurements.
    ImuStop,
    /// Its frame and error counters.
    ImuCounters,
    /// NMT reset of every node and a fault reset: all drives switch on disabled.
    ResetAllEpos,
    /// Operation mode of every drive (current, velocity or position) by SDO.
    SetupMode(OperationMode),
    /// NMT start and the controlwords that enable operation.
    StartMotors,
    /// The joint angles from the drives' encoders [rad].
    RequestMeasurements,
    /// Every drive's error history (object 0x1003) by SDO.
    ErrorHistory,
    /// Position mode: every joint to 0 rad.
    MoveJointsToZero,
    /// Position mode: joint (1-19) by this many radians.
    NudgeJoint {
        /// Joint number as in the thesis.
        joint: u8,
        /// Change [rad].
        delta_rad: f64,
    },
    /// Quick stop of every drive.
    QuickStopAll,
    /// The host stops transmitting on the CAN buses (the drives then time out).
    DisableCanTransmissions,
    /// ... and starts again.
    EnableCanTransmissions,
    /// Reset every bus's counters.
    ResetCanErrorCounts,
    /// Read them.
    ReadCanErrorCounts,
    /// Require the joints at zero before the order to go.
    EnableInitialZeroPositioning,
    /// Do not.
    DisableInitialZeroPositioning,
    /// Leave the wait mode: the walking controller starts.
    GiveOrderToGo,
}

impl Command {
    /// Parses a command as the CLI writes it (`start-motors`, `setup-mode velocity`,
    /// `nudge-joint 11 0.05`, ...).
    pub fn parse(words: &[&str]) -> Result<Self, String> {
        use Command::*;
        let arg = |k: usize, what: &str| {
            words
                .get(k)
                .copied()
                .ok_or_else(|| alloc::format!("{} needs {what}", words[0]))
        };
        let Some(first) = words.first() else {
            return Err("no command".into());
        };
        Ok(match *first {
            "start-fts-streaming" => StartFtsStreaming,
            "stop-fts-streaming" => StopFtsStreaming,
            "fts-status" => FtsStatus,
            "fts-queue-status" => FtsQueueStatus,
            "imu-setup" => ImuSetup,
            "imu-stop" => ImuStop,
            "imu-counters" => ImuCounters,
            "reset-all-epos" => ResetAllEpos,
            "setup-mode" => SetupMode(match arg(1, "current, velocity or position")? {
                "current" => OperationMode::Current,
                "velocity" => OperationMode::Velocity,
                "position" => OperationMode::Position,
                other => {
                    return Err(alloc::format!(
                        "unknown mode {other:?}: current, velocity or position"
                    ));
                }
            }),
            "start-motors" => StartMotors,
            "request-measurements" => RequestMeasurements,
            "error-history" => ErrorHistory,
            "move-joints-to-zero" => MoveJointsToZero,
            "nudge-joint" => {
                let joint = arg(1, "a joint number")?
                    .parse()
                    .map_err(|_| "nudge-joint: the joint is a number 1-19".to_string())?;
                let delta_rad: f64 = arg(2, "a change in rad")?
                    .parse()
                    .map_err(|_| "nudge-joint: the change is a number [rad]".to_string())?;
                NudgeJoint { joint, delta_rad }
            }
            "quick-stop-all" => QuickStopAll,
            "disable-can" => DisableCanTransmissions,
            "enable-can" => EnableCanTransmissions,
            "reset-can-errors" => ResetCanErrorCounts,
            "read-can-errors" => ReadCanErrorCounts,
            "enable-zero-positioning" => EnableInitialZeroPositioning,
            "disable-zero-positioning" => DisableInitialZeroPositioning,
            "go" | "give-order-to-go" => GiveOrderToGo,
            other => return Err(alloc::format!("unknown operator command {other:?}")),
        })
    }

    /// Every command's CLI name.
    pub const NAMES: [&'static str; 22] = [
        "start-fts-streaming",
        "stop-fts-streaming",
        "fts-status",
        "fts-queue-status",
        "imu-setup",
        "imu-stop",
        "imu-counters",
        "reset-all-epos",
        "setup-mode",
        "start-motors",
        "request-measurements",
        "error-history",
        "move-joints-to-zero",
        "nudge-joint",
        "quick-stop-all",
        "disable-can",
        "enable-can",
        "reset-can-errors",
        "read-can-errors",
        "enable-zero-positioning",
        "disable-zero-positioning",
        "go",
    ];
}

/// What a command answers.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Reply {
    /// Done.
    Done,
    /// FTS lines: streaming, and packets / errors decoded per line.
    FtsStatus {
        /// Streaming.
        streaming: bool,
        /// Packets per line.
        packets: Vec<u64>,
        /// Errors per line.
        errors: Vec<u64>,
    },
    /// Bytes per line in the last cycle and the line's load.
    FtsQueue {
        /// Bytes.
        bytes: Vec<usize>,
        /// Share of the line's capacity.
        load: Vec<f64>,
    },
    /// MTi counters.
    ImuCounters {
        /// Measuring.
        measuring: bool,
        /// Frames decoded.
        frames: u64,
        /// Errors.
        errors: u64,
    },
    /// Joint angles [rad] (thesis order; 0 for joints without a drive).
    Measurements(Vec<f64>),
    /// Error history per node, newest first.
    ErrorHistory(Vec<(u8, Vec<u16>)>),
    /// Every bus's counters.
    CanErrors(Vec<BusStats>),
}

/// Why a command was refused.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Refusal {
    /// The command.
    pub command: &'static str,
    /// The stage it was given in.
    pub stage: Stage,
    /// What it needs.
    pub needs: String,
}

impl core::fmt::Display for Refusal {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} refused in stage {:?}: {}",
            self.command, self.stage, self.needs
        )
    }
}

/// One operator session on a scenario's robot.
#[derive(Clone, Debug)]
pub struct Operator {
    run: ClosedLoop,
    model: RobotModel,
    stage: Stage,
    mode: Option<OperationMode>,
    zero_positioning: bool,
    at_zero: bool,
    /// Position set points [qc] per node while waiting in position mode.
    targets: Vec<(u8, i32)>,
    /// Harness time [s] before the order to go.
    harness_s: f64,
    log: Vec<String>,
}

impl Operator {
    /// A session on scenario `spec` with `settings` (its bus is made switched-off: the
    /// operator starts it).
    pub fn new(
        model: &RobotModel,
        spec: &ScenarioSpec,
        settings: &LoopSettings,
    ) -> Result<Self, String> {
        let mut settings = settings.clone();
        let mut bus = settings.bus.unwrap_or_default();
        bus.auto_start = false;
        settings.bus = Some(bus);
        let mut run = ClosedLoop::new(model, spec, &settings).map_err(|e| e.to_string())?;
        if let Some(io) = run.frame_io_mut() {
            io.serial_power_up_idle();
        }
        Ok(Self {
            run,
            model: model.clone(),
            stage: Stage::PowerOn,
            mode: None,
            zero_positioning: false,
            at_zero: false,
            targets: Vec::new(),
            harness_s: 0.0,
            log: Vec::new(),
        })
    }

    /// The stage.
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// The closed loop (its buses, drives and, once going, the walk).
    pub fn run(&self) -> &ClosedLoop {
        &self.run
    }

    /// What happened, one line per command.
    pub fn log(&self) -> &[String] {
        &self.log
    }

    fn refuse(&self, command: &'static str, needs: &str) -> Refusal {
        Refusal {
            command,
            stage: self.stage,
            needs: needs.into(),
        }
    }

    /// One control period: a harness cycle before the order to go (set points kept alive so
    /// the drives do not time out), a step of the walk after it.
    pub fn tick(&mut self) {
        if self.stage == Stage::Running || self.run.time_s() > 0.0 {
            self.run.step();
            return;
        }
        let frames = self.keep_alive();
        self.exchange(&frames);
    }

    /// The set points the host sends every cycle while waiting: the position targets in
    /// position mode, zero speed or zero current otherwise.
    fn keep_alive(&self) -> Vec<CanFrame> {
        if !matches!(self.stage, Stage::Waiting) {
            return Vec::new();
        }
        match self.mode {
            Some(OperationMode::Position) => Host::commands(CommandKind::Position, |node| {
                self.targets
                    .iter()
                    .find(|(n, _)| *n == node)
                    .map_or(0, |t| t.1)
            }),
            Some(OperationMode::Velocity) => Host::commands(CommandKind::Velocity, |_| 0),
            _ => Host::commands(CommandKind::Current, |_| 0),
        }
    }

    /// Frames out now (one harness cycle), answers back.
    fn exchange(&mut self, frames: &[CanFrame]) -> crate::host::HostReadings {
        let t = self.harness_s;
        self.harness_s += 1.0 / self.run.settings().control_rate_hz;
        if self.stage == Stage::Running {
            if let Some(io) = self.run.frame_io_mut() {
                io.queued.extend_from_slice(frames);
            }
            self.run.step();
            let sdo = self
                .run
                .frame_io()
                .map(|io| io.pending_sdo())
                .unwrap_or_default();
            return crate::host::HostReadings {
                sdo,
                ..Default::default()
            };
        }
        self.run.harness_cycle(t, frames).unwrap_or_default()
    }

    fn broadcast_sdo(&self, sdo: Sdo) -> Vec<CanFrame> {
        self.nodes()
            .into_iter()
            .filter_map(|node| {
                canopen::encode(&CanMessage::Sdo {
                    node,
                    request: true,
                    sdo,
                })
                .ok()
            })
            .collect()
    }

    fn nodes(&self) -> Vec<u8> {
        self.run
            .frame_io()
            .map(|io| io.bus.drives().iter().map(|d| d.axis.node).collect())
            .unwrap_or_default()
    }

    /// Runs one command.
    pub fn command(&mut self, c: Command) -> Result<Reply, Refusal> {
        let reply = self.dispatch(c);
        let line = match &reply {
            Ok(_) => alloc::format!("{c:?}: ok"),
            Err(r) => alloc::format!("{c:?}: {r}"),
        };
        self.log.push(line);
        reply
    }

    fn dispatch(&mut self, c: Command) -> Result<Reply, Refusal> {
        use Command::*;
        match c {
            StartFtsStreaming | StopFtsStreaming => {
                let on = c == StartFtsStreaming;
                let io = self.run.frame_io_mut().expect("the session has buses");
                if io.serial.fts_streaming() == on {
                    let name = if on {
                        "start-fts-streaming"
                    } else {
                        "stop-fts-streaming"
                    };
                    return Err(self.refuse(
                        name,
                        if on {
                            "the streams are already on"
                        } else {
                            "the streams are off"
                        },
                    ));
                }
                io.set_fts_streaming(on);
                Ok(Reply::Done)
            }
            FtsStatus => {
                let io = self.run.frame_io().expect("the session has buses");
                let stats: Vec<_> = (0..crate::rig::serial::FTS_LINES)
                    .filter_map(|k| io.serial_host.fts_stats(k))
                    .collect();
                Ok(Reply::FtsStatus {
                    streaming: io.serial.fts_streaming(),
                    packets: stats.iter().map(|s| s.packets).collect(),
                    errors: stats.iter().map(|s| s.errors).collect(),
                })
            }
            FtsQueueStatus => {
                let period = 1.0 / self.run.settings().control_rate_hz;
                let io = self.run.frame_io().expect("the session has buses");
                Ok(Reply::FtsQueue {
                    bytes: io.serial.cycle_bytes.to_vec(),
                    load: io.serial.line_load(period).to_vec(),
                })
            }
            ImuSetup | ImuStop => {
                let on = c == ImuSetup;
                let io = self.run.frame_io_mut().expect("the session has buses");
                io.set_imu_measuring(on);
                Ok(Reply::Done)
            }
            ImuCounters => {
                let io = self.run.frame_io().expect("the session has buses");
                let s = io.serial_host.imu_stats();
                Ok(Reply::ImuCounters {
                    measuring: io.serial.imu_measuring(),
                    frames: s.frames,
                    errors: s.errors,
                })
            }
            ResetAllEpos => {
                if self.stage == Stage::Running {
                    return Err(
                        self.refuse("reset-all-epos", "quick stop first: the robot is walking")
                    );
                }
                let mut f = Vec::new();
                f.extend(canopen::encode(&CanMessage::Nmt {
                    command: nmt::RESET_NODE,
                    node: 0,
                }));
                f.extend(canopen::encode(&CanMessage::Controlword(
                    canopen::controlword::FAULT_RESET,
                )));
                f.extend(canopen::encode(&CanMessage::Controlword(
                    canopen::controlword::DISABLE_VOLTAGE,
                )));
                self.exchange(&f);
                self.stage = Stage::PowerOn;
                self.mode = None;
                self.targets.clear();
                self.at_zero = false;
                Ok(Reply::Done)
            }
            SetupMode(mode) => {
                if !matches!(self.stage, Stage::PowerOn | Stage::ModeSet) {
                    return Err(self.refuse("setup-mode", "the motors off (reset all EPOS first)"));
                }
                let sdo = Sdo::Download {
                    index: canopen::object::MODES_OF_OPERATION,
                    sub: 0,
                    size: 1,
                    value: u32::from(mode.code() as u8),
                };
                let frames = self.broadcast_sdo(sdo);
                let got = self.exchange(&frames);
                let acks = got
                    .sdo
                    .iter()
                    .filter(|(_, s)| matches!(s, Sdo::DownloadAck { .. }))
                    .count();
                if acks != frames.len() {
                    return Err(self.refuse(
                        "setup-mode",
                        "every drive to acknowledge the mode (some did not answer)",
                    ));
                }
                self.mode = Some(mode);
                self.stage = Stage::ModeSet;
                Ok(Reply::Done)
            }
            StartMotors => {
                if self.stage != Stage::ModeSet {
                    return Err(self.refuse("start-motors", "a mode set up first (setup-mode)"));
                }
                let f = Host::start_motors();
                // Position mode holds where the joints are.
                self.targets = self.current_positions();
                self.stage = Stage::Waiting;
                let mut frames = f;
                frames.extend(self.keep_alive());
                self.exchange(&frames);
                let io = self.run.frame_io().expect("the session has buses");
                if io
                    .bus
                    .drives()
                    .iter()
                    .any(|d| d.state() != Cia402State::OperationEnabled)
                {
                    self.stage = Stage::ModeSet;
                    return Err(self.refuse(
                        "start-motors",
                        "every drive enabled (read the error history)",
                    ));
                }
                Ok(Reply::Done)
            }
            RequestMeasurements => {
                let io = self.run.frame_io().expect("the session has buses");
                let map = canopen::EposMap::new(&self.model);
                let latest = io.bus_host_latest();
                let mut q = alloc::vec![0.0; NUM_JOINTS];
                for a in map.axes().filter(|a| !a.second_motor) {
                    q[a.joint] = map.joint_angle_rad(a, latest.encoder_qc[a.joint]);
                }
                Ok(Reply::Measurements(q))
            }
            ErrorHistory => {
                let count = self.broadcast_sdo(Sdo::Upload {
                    index: canopen::object::ERROR_HISTORY,
                    sub: 0,
                });
                let got = self.exchange(&count);
                let mut history = Vec::new();
                for (node, sdo) in got.sdo.clone() {
                    let Sdo::UploadResponse { value: n, .. } = sdo else {
                        continue;
                    };
                    let asks: Vec<CanFrame> = (1..=n.min(5) as u8)
                        .filter_map(|sub| {
                            canopen::encode(&CanMessage::Sdo {
                                node,
                                request: true,
                                sdo: Sdo::Upload {
                                    index: canopen::object::ERROR_HISTORY,
                                    sub,
                                },
                            })
                            .ok()
                        })
                        .collect();
                    let answers = self.exchange(&asks);
                    let codes = answers
                        .sdo
                        .iter()
                        .filter_map(|(_, s)| match s {
                            Sdo::UploadResponse { value, .. } => Some(*value as u16),
                            _ => None,
                        })
                        .collect();
                    history.push((node, codes));
                }
                history.sort();
                Ok(Reply::ErrorHistory(history))
            }
            MoveJointsToZero | NudgeJoint { .. } => {
                let name = if c == MoveJointsToZero {
                    "move-joints-to-zero"
                } else {
                    "nudge-joint"
                };
                if self.stage != Stage::Waiting || self.mode != Some(OperationMode::Position) {
                    return Err(self.refuse(
                        name,
                        "the motors on in position mode, before the order to go",
                    ));
                }
                let map = canopen::EposMap::new(&self.model);
                match c {
                    NudgeJoint { joint, delta_rad } => {
                        if !(1..=NUM_JOINTS as u8).contains(&joint) || !delta_rad.is_finite() {
                            return Err(self.refuse(name, "a joint 1-19 and a finite change"));
                        }
                        let j = usize::from(joint) - 1;
                        let axes: Vec<_> = map.axes().filter(|a| a.joint == j).copied().collect();
                        if axes.is_empty() {
                            return Err(
                                self.refuse(name, "a joint with a drive (not a passive toe)")
                            );
                        }
                        for a in axes {
                            let step = map.position_qc(&a, delta_rad);
                            if let Some(t) = self.targets.iter_mut().find(|t| t.0 == a.node) {
                                t.1 = t.1.saturating_add(step);
                            }
                        }
                    }
                    _ => {
                        for t in &mut self.targets {
                            t.1 = 0;
                        }
                        self.at_zero = true;
                    }
                }
                let frames = self.keep_alive();
                self.exchange(&frames);
                Ok(Reply::Done)
            }
            QuickStopAll => {
                if !matches!(self.stage, Stage::Waiting | Stage::Running) {
                    return Err(self.refuse("quick-stop-all", "the motors on"));
                }
                let f: Vec<CanFrame> =
                    canopen::encode(&CanMessage::Controlword(canopen::controlword::QUICK_STOP))
                        .into_iter()
                        .collect();
                self.exchange(&f);
                self.stage = Stage::Stopped;
                Ok(Reply::Done)
            }
            DisableCanTransmissions | EnableCanTransmissions => {
                let on = c == EnableCanTransmissions;
                if let Some(io) = self.run.frame_io_mut() {
                    io.bus.set_transmissions(on);
                }
                Ok(Reply::Done)
            }
            ResetCanErrorCounts => {
                if let Some(io) = self.run.frame_io_mut() {
                    io.bus.reset_stats();
                }
                Ok(Reply::Done)
            }
            ReadCanErrorCounts => {
                let io = self.run.frame_io().expect("the session has buses");
                Ok(Reply::CanErrors(io.bus.stats().to_vec()))
            }
            EnableInitialZeroPositioning | DisableInitialZeroPositioning => {
                if self.stage == Stage::Running {
                    return Err(self.refuse("zero-positioning", "the robot not walking yet"));
                }
                self.zero_positioning = c == EnableInitialZeroPositioning;
                Ok(Reply::Done)
            }
            GiveOrderToGo => {
                if self.stage != Stage::Waiting {
                    return Err(self.refuse("go", "the motors on and waiting (start-motors)"));
                }
                if self.mode != Some(OperationMode::Current) {
                    return Err(self.refuse(
                        "go",
                        "current mode: the walking controller commands currents (Section 6.3)",
                    ));
                }
                let io = self.run.frame_io().expect("the session has buses");
                if !io.serial.fts_streaming() {
                    return Err(self.refuse("go", "the FTS streaming (start-fts-streaming): the phase estimator needs the foot forces"));
                }
                if self.zero_positioning && !self.at_zero {
                    return Err(self.refuse(
                        "go",
                        "the joints at zero first (initial zero positioning is on)",
                    ));
                }
                if io
                    .bus
                    .drives()
                    .iter()
                    .any(|d| d.state() != Cia402State::OperationEnabled)
                {
                    return Err(self.refuse(
                        "go",
                        "every drive enabled (a drive is faulted: read the error history)",
                    ));
                }
                self.stage = Stage::Running;
                Ok(Reply::Done)
            }
        }
    }

    /// Each node's encoder count now, as position targets that hold the joints where they are.
    fn current_positions(&self) -> Vec<(u8, i32)> {
        let Some(io) = self.run.frame_io() else {
            return Vec::new();
        };
        let latest = io.bus_host_latest();
        io.bus
            .drives()
            .iter()
            .map(|d| (d.axis.node, latest.encoder_qc[d.axis.joint]))
            .collect()
    }
}

/// EMCY code names for the operator's error history.
pub fn fault_name(code: u16) -> &'static str {
    match code {
        emcy::LIFE_GUARD => "CAN life guard (no set point in time)",
        _ => canopen::emcy_name(code),
    }
}
