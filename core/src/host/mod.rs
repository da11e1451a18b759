//! The on-board computer's side of the buses (Section 4.4): on CAN it encodes the current
//! commands into the RxPDOs of Table 4.5, powers the drives up, and decodes each cycle's
//! TxPDOs, EMCYs and SDO answers ([`Host`]); on the serial lines it decodes the FTS and IMU
//! streams and commands their devices ([`serial::SerialHost`]). The devices it talks to are
//! simulated in [`crate::rig`]; the frames are [`crate::io`]'s codecs.

pub mod serial;

use crate::io::can::CanFrame;
use crate::io::canopen::{
    self, CanMessage, Cia402State, CommandKind, EposMap, Feedback, Sdo, nmt, object,
};
use crate::model::{NUM_JOINTS, RobotModel};
use crate::readings::SensorReadings;
use crate::rig::{Frames, RobotBus, milliamperes};
use alloc::vec::Vec;

/// What the host reads from one cycle's frames.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HostReadings {
    /// Encoder count [qc] and motor speed [rpm] of each joint, from its first drive's TxPDO 1
    /// (the last value received when this cycle's was lost).
    pub encoder_qc: [i32; NUM_JOINTS],
    /// Motor speed [rpm].
    pub motor_rpm: [i32; NUM_JOINTS],
    /// TxPDOs expected this cycle and not received.
    pub missing: usize,
    /// EMCYs received: node and code.
    pub emcy: Vec<(u8, u16)>,
    /// SDO answers received.
    pub sdo: Vec<(u8, Sdo)>,
}

/// The on-board computer's side of the buses.
#[derive(Clone, Debug)]
pub struct Host {
    map: EposMap,
    last: HostReadings,
    started: bool,
}

impl Host {
    /// For `model`'s drives.
    pub fn new(model: &RobotModel) -> Self {
        Self {
            map: EposMap::new(model),
            last: HostReadings::default(),
            started: false,
        }
    }

    /// The start-up of Section 4.4 ("set up a mode", "start motors"): NMT start of every
    /// node and the controlwords that enable operation, in current mode. Sent once.
    pub fn startup(&mut self) -> Frames {
        if self.started {
            return Vec::new();
        }
        self.started = true;
        Self::start_motors()
    }

    /// NMT start of every node and the controlwords shutdown, switch on, enable operation:
    /// the drives' way to operation enabled (Section 4.4's "start motors").
    pub fn start_motors() -> Frames {
        let mut f = Vec::new();
        f.push(canopen::encode(&CanMessage::Nmt {
            command: nmt::START,
            node: 0,
        }));
        for cw in [
            canopen::controlword::SHUTDOWN,
            canopen::controlword::SWITCH_ON,
            canopen::controlword::ENABLE_OPERATION,
        ] {
            f.push(canopen::encode(&CanMessage::Controlword(cw)));
        }
        f.into_iter().flatten().collect()
    }

    /// Powers the drives up on `bus` in one cycle at t = 0: a SYNC (with `readings`), then
    /// [`Host::startup`]'s frames (the joints at `q`; only the SYNC when already started).
    pub fn power_up(
        &mut self,
        bus: &mut RobotBus,
        readings: &SensorReadings,
        q: &[f64; NUM_JOINTS],
    ) {
        bus.sync(0.0, readings);
        let start = self.startup();
        bus.deliver(&start, readings, q);
    }

    /// The current RxPDOs (Table 4.5) for `current_a` per motor of each joint [A], rounded to
    /// the EPOS's mA.
    pub fn current_commands(&self, current_a: &[f64; NUM_JOINTS]) -> Frames {
        Self::commands(CommandKind::Current, |node| {
            let i = self.map.axis(node).map_or(0.0, |a| current_a[a.joint]);
            i32::from(milliamperes(i))
        })
    }

    /// The RxPDOs of `kind` (Tables 4.3-4.5) with the device-unit set point `raw(node)` of
    /// every node.
    pub fn commands(kind: CommandKind, raw: impl Fn(u8) -> i32) -> Frames {
        canopen::command_pdos(kind)
            .filter_map(|(cob_id, nodes)| {
                let mut values = [0; 4];
                let mut ids = [0; 4];
                for (k, node) in nodes.iter().enumerate() {
                    values[k] = raw(*node);
                    ids[k] = *node;
                }
                canopen::encode(&CanMessage::Command(canopen::Command {
                    kind,
                    cob_id,
                    count: nodes.len() as u8,
                    nodes: ids,
                    raw: values,
                }))
                .ok()
            })
            .collect()
    }

    /// The last readings decoded.
    pub fn latest(&self) -> &HostReadings {
        &self.last
    }

    /// Decodes one cycle's frames; a joint whose TxPDO 1 did not arrive keeps its last value.
    pub fn read(&mut self, frames: &[CanFrame]) -> &HostReadings {
        let mut seen = [false; NUM_JOINTS];
        self.last.emcy.clear();
        self.last.sdo.clear();
        for f in frames {
            match canopen::decode(f) {
                Ok(CanMessage::Feedback(Feedback {
                    node,
                    pdo: 1,
                    velocity_rpm: Some(rpm),
                    position_qc: Some(qc),
                    ..
                })) => {
                    if let Some(a) = self.map.axis(node).filter(|a| !a.second_motor) {
                        self.last.encoder_qc[a.joint] = qc;
                        self.last.motor_rpm[a.joint] = rpm;
                        seen[a.joint] = true;
                    }
                }
                Ok(CanMessage::Emcy { node, code, .. }) => self.last.emcy.push((node, code)),
                Ok(CanMessage::Sdo {
                    node,
                    request: false,
                    sdo,
                }) => self.last.sdo.push((node, sdo)),
                _ => {}
            }
        }
        self.last.missing = self
            .map
            .axes()
            .filter(|a| !a.second_motor && !seen[a.joint])
            .count();
        &self.last
    }

    /// The drives' states are not in the PDOs: a statusword per node needs an SDO upload.
    pub fn statusword_request(node: u8) -> Option<CanFrame> {
        canopen::encode(&CanMessage::Sdo {
            node,
            request: true,
            sdo: Sdo::Upload {
                index: object::STATUSWORD,
                sub: 0,
            },
        })
        .ok()
    }

    /// Whether a statusword is the state `s`.
    pub fn is_state(statusword: u16, s: Cia402State) -> bool {
        Cia402State::from_statusword(statusword) == Some(s)
    }
}
