//! Maxon EPOS 70/10 over CANopen, as AAU-BOT1 uses it (thesis Section 4.3.3, Tables 4.3-4.7;
//! facts and reference vectors in `shared/docs/PROTOCOLS.md` section 2, assumptions A-E7..A-E14).
//!
//! - [`decode`] turns any frame into a typed [`CanMessage`]; [`encode`] builds the frame back.
//! - [`EposMap`] converts between SI at the joint (rad, rad/s, A) and device units at the motor
//!   (quadcounts, rpm, mA) through the gear ratio and the encoder resolution.
//! - CiA 402 controlword commands, statusword states and the EPOS operation modes.
//!
//! All payloads are little-endian (CANopen). Nothing here allocates or panics on input.

use super::can::CanFrame;
use crate::model::{NUM_JOINTS, RobotModel};
use core::fmt;

/// NMT command specifiers (COB-ID 0x000, byte 0).
pub mod nmt {
    /// Start remote node (to Operational).
    pub const START: u8 = 0x01;
    /// Stop remote node.
    pub const STOP: u8 = 0x02;
    /// Enter pre-operational.
    pub const PRE_OPERATIONAL: u8 = 0x80;
    /// Reset node.
    pub const RESET_NODE: u8 = 0x81;
    /// Reset communication.
    pub const RESET_COMMUNICATION: u8 = 0x82;
}

/// CiA 402 controlword commands (object 0x6040), PROTOCOLS.md 2.6.
pub mod controlword {
    /// Shutdown: to Ready to switch on.
    pub const SHUTDOWN: u16 = 0x0006;
    /// Switch on.
    pub const SWITCH_ON: u16 = 0x0007;
    /// Enable operation (also switch on + enable).
    pub const ENABLE_OPERATION: u16 = 0x000F;
    /// Disable operation.
    pub const DISABLE_OPERATION: u16 = 0x0007;
    /// Disable voltage.
    pub const DISABLE_VOLTAGE: u16 = 0x0000;
    /// Quick stop (bit 2 low).
    pub const QUICK_STOP: u16 = 0x0002;
    /// Fault reset (rising edge of bit 7).
    pub const FAULT_RESET: u16 = 0x0080;
}

/// CiA 402 states, read from the statusword (object 0x6041).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Cia402State {
    /// Not ready to switch on.
    NotReadyToSwitchOn,
    /// Switch on disabled.
    SwitchOnDisabled,
    /// Ready to switch on.
    ReadyToSwitchOn,
    /// Switched on.
    SwitchedOn,
    /// Operation enabled.
    OperationEnabled,
    /// Quick stop active.
    QuickStopActive,
    /// Fault reaction active.
    FaultReactionActive,
    /// Fault.
    Fault,
}

impl Cia402State {
    /// The state a statusword shows (`(sw & mask) == value`, canopen's masks), if any.
    pub fn from_statusword(sw: u16) -> Option<Self> {
        use Cia402State::*;
        let table = [
            (0x4F, 0x00, NotReadyToSwitchOn),
            (0x4F, 0x40, SwitchOnDisabled),
            (0x6F, 0x21, ReadyToSwitchOn),
            (0x6F, 0x23, SwitchedOn),
            (0x6F, 0x27, OperationEnabled),
            (0x6F, 0x07, QuickStopActive),
            (0x4F, 0x0F, FaultReactionActive),
            (0x4F, 0x08, Fault),
        ];
        table.iter().find(|(m, v, _)| sw & m == *v).map(|t| t.2)
    }

    /// A statusword that shows this state (the state bits only).
    pub fn statusword(self) -> u16 {
        use Cia402State::*;
        match self {
            NotReadyToSwitchOn => 0x00,
            SwitchOnDisabled => 0x40,
            ReadyToSwitchOn => 0x21,
            SwitchedOn => 0x23,
            OperationEnabled => 0x27,
            QuickStopActive => 0x07,
            FaultReactionActive => 0x0F,
            Fault => 0x08,
        }
    }
}

/// EPOS (1st generation) modes of operation, object 0x6060 (INTEGER8), PROTOCOLS.md 2.7.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OperationMode {
    /// Homing mode (6).
    Homing,
    /// Profile velocity mode (3).
    ProfileVelocity,
    /// Profile position mode (1).
    ProfilePosition,
    /// Position mode (-1): setting value 0x2062 [qc].
    Position,
    /// Velocity mode (-2): setting value 0x206B [rpm].
    Velocity,
    /// Current mode (-3): setting value 0x2030 [mA].
    Current,
    /// Diagnostic mode (-4).
    Diagnostic,
    /// Master encoder mode (-5).
    MasterEncoder,
    /// Step/direction mode (-6).
    StepDirection,
}

impl OperationMode {
    /// The object value.
    pub fn code(self) -> i8 {
        use OperationMode::*;
        match self {
            Homing => 6,
            ProfileVelocity => 3,
            ProfilePosition => 1,
            Position => -1,
            Velocity => -2,
            Current => -3,
            Diagnostic => -4,
            MasterEncoder => -5,
            StepDirection => -6,
        }
    }

    /// The mode of an object value.
    pub fn from_code(c: i8) -> Option<Self> {
        use OperationMode::*;
        [
            Homing,
            ProfileVelocity,
            ProfilePosition,
            Position,
            Velocity,
            Current,
            Diagnostic,
            MasterEncoder,
            StepDirection,
        ]
        .into_iter()
        .find(|m| m.code() == c)
    }
}

/// Object dictionary indices used by AAU-BOT1 (PROTOCOLS.md 2.8).
pub mod object {
    /// Controlword.
    pub const CONTROLWORD: u16 = 0x6040;
    /// Statusword.
    pub const STATUSWORD: u16 = 0x6041;
    /// Modes of operation.
    pub const MODES_OF_OPERATION: u16 = 0x6060;
    /// Modes of operation display.
    pub const MODES_DISPLAY: u16 = 0x6061;
    /// Position actual value [qc].
    pub const POSITION_ACTUAL: u16 = 0x6064;
    /// Velocity actual value [rpm].
    pub const VELOCITY_ACTUAL: u16 = 0x606C;
    /// Current actual value [mA].
    pub const CURRENT_ACTUAL: u16 = 0x6078;
    /// Position mode setting value [qc].
    pub const POSITION_SETTING: u16 = 0x2062;
    /// Velocity mode setting value [rpm].
    pub const VELOCITY_SETTING: u16 = 0x206B;
    /// Current mode setting value [mA].
    pub const CURRENT_SETTING: u16 = 0x2030;
    /// Error register.
    pub const ERROR_REGISTER: u16 = 0x1001;
    /// Error history (sub 0: count).
    pub const ERROR_HISTORY: u16 = 0x1003;
}

/// An expedited SDO transfer (at most 4 data bytes), PROTOCOLS.md 2.4.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sdo {
    /// Client write of `size` bytes (0: size not indicated, 4 bytes sent).
    Download {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Data size 1-4, 0 when not indicated.
        size: u8,
        /// Value, little-endian, zero-extended.
        value: u32,
    },
    /// Server confirms a download.
    DownloadAck {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// Client read request.
    Upload {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// Server answer to a read.
    UploadResponse {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Data size 1-4, 0 when not indicated.
        size: u8,
        /// Value.
        value: u32,
    },
    /// Transfer aborted with a code (0x0602_0000: object does not exist, ...).
    Abort {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Abort code.
        code: u32,
    },
}

/// What an AAU-BOT1 RxPDO commands (Tables 4.3-4.5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CommandKind {
    /// Velocity mode setting values [rpm], int32 each (COB-ID 0x2xx).
    Velocity,
    /// Position mode setting values [qc], int32 each (0x3xx).
    Position,
    /// Current mode setting values [mA], int16 each (0x4xx).
    Current,
}

/// An AAU-BOT1 RxPDO: set points for up to four EPOS, in table order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Command {
    /// What is commanded.
    pub kind: CommandKind,
    /// COB-ID of the frame.
    pub cob_id: u16,
    /// Number of values.
    pub count: u8,
    /// EPOS node of each value.
    pub nodes: [u8; 4],
    /// Device-unit values (rpm, qc or mA).
    pub raw: [i32; 4],
}

/// A TxPDO of EPOS `node` (Table 4.7; objects per A-E8).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Feedback {
    /// EPOS node id.
    pub node: u8,
    /// TxPDO number 1-3 (COB-ID 0x180 / 0x280 / 0x380 + node).
    pub pdo: u8,
    /// Velocity actual value [rpm] (TxPDO 1, 2).
    pub velocity_rpm: Option<i32>,
    /// Position actual value [qc] (TxPDO 1, 3).
    pub position_qc: Option<i32>,
    /// Current actual value [mA] (TxPDO 2, 3).
    pub current_ma: Option<i16>,
    /// Analog input 1 (potentiometer) [mV] (TxPDO 2, 3).
    pub analog_mv: Option<i16>,
}

/// A decoded CANopen frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CanMessage {
    /// NMT command (0x000) to `node` (0: all).
    Nmt {
        /// Command specifier ([`nmt`]).
        command: u8,
        /// Target node, 0 for all.
        node: u8,
    },
    /// SYNC (0x080, no data).
    Sync,
    /// Emergency from `node` (0x080 + node).
    Emcy {
        /// Node id.
        node: u8,
        /// Error code (0x2310 over current, ...).
        code: u16,
        /// Error register (object 0x1001).
        register: u8,
        /// Manufacturer-specific bytes.
        vendor: [u8; 5],
    },
    /// SDO request (0x600 + node) or response (0x580 + node).
    Sdo {
        /// Node id.
        node: u8,
        /// True for client-to-server (0x600 + node).
        request: bool,
        /// The transfer.
        sdo: Sdo,
    },
    /// NMT error control: boot-up or heartbeat (0x700 + node), state byte.
    Heartbeat {
        /// Node id.
        node: u8,
        /// State (0 boot-up, 4 stopped, 5 operational, 0x7F pre-operational).
        state: u8,
    },
    /// Controlword broadcast to every EPOS (0x501, Table 4.6).
    Controlword(u16),
    /// Set points (Tables 4.3-4.5).
    Command(Command),
    /// Measurements from one EPOS (Table 4.7).
    Feedback(Feedback),
}

/// A frame that does not decode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CanError {
    /// A known COB-ID with the wrong data length.
    Length {
        /// COB-ID.
        cob_id: u16,
        /// Length expected.
        expected: u8,
        /// Length received.
        got: u8,
    },
    /// An SDO command byte that is not an expedited transfer or abort.
    SdoCommand(u8),
    /// A remote (RTR) frame where data was expected.
    Remote(u16),
    /// A COB-ID AAU-BOT1 does not use.
    UnknownId(u16),
    /// A value that does not fit the frame's field (encoding).
    Range,
}

impl fmt::Display for CanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CanError::Length {
                cob_id,
                expected,
                got,
            } => write!(
                f,
                "COB-ID 0x{cob_id:03X}: {got} data bytes, expected {expected}"
            ),
            CanError::SdoCommand(c) => {
                write!(f, "SDO command byte 0x{c:02X} is not an expedited transfer")
            }
            CanError::Remote(id) => write!(f, "remote frame on COB-ID 0x{id:03X}"),
            CanError::UnknownId(id) => write!(f, "COB-ID 0x{id:03X} is not used by AAU-BOT1"),
            CanError::Range => f.write_str("value out of range for the frame"),
        }
    }
}

/// Nodes of the velocity/position RxPDOs (Tables 4.3/4.4), keyed by the low byte of the COB-ID.
const AXIS_PDOS: [(u8, &[u8]); 10] = [
    (0x02, &[2, 3]),
    (0x04, &[4]),
    (0x05, &[5, 6]),
    (0x07, &[7, 18]),
    (0x08, &[8, 9]),
    (0x0A, &[10, 19]),
    (0x0B, &[11, 12]),
    (0x0D, &[13]),
    (0x0F, &[15, 16]),
    (0x11, &[17]),
];

/// Nodes of the current RxPDOs (Table 4.5; 0x40B carries three currents, A-E12).
const CURRENT_PDOS: [(u8, &[u8]); 5] = [
    (0x02, &[2, 3, 4]),
    (0x05, &[5, 6, 7, 18]),
    (0x08, &[8, 9, 10, 19]),
    (0x0B, &[11, 12, 13]),
    (0x0F, &[15, 16, 17]),
];

/// The RxPDO COB-ID that commands `node` in `kind`, and the node's slot in it.
pub fn command_slot(kind: CommandKind, node: u8) -> Option<(u16, usize)> {
    let (table, base): (&[(u8, &[u8])], u16) = match kind {
        CommandKind::Velocity => (&AXIS_PDOS, 0x200),
        CommandKind::Position => (&AXIS_PDOS, 0x300),
        CommandKind::Current => (&CURRENT_PDOS, 0x400),
    };
    table.iter().find_map(|(low, nodes)| {
        nodes
            .iter()
            .position(|n| *n == node)
            .map(|k| (base + u16::from(*low), k))
    })
}

/// Every RxPDO COB-ID of `kind` with its nodes.
pub fn command_pdos(kind: CommandKind) -> impl Iterator<Item = (u16, &'static [u8])> {
    let (table, base): (&'static [(u8, &'static [u8])], u16) = match kind {
        CommandKind::Velocity => (&AXIS_PDOS, 0x200),
        CommandKind::Position => (&AXIS_PDOS, 0x300),
        CommandKind::Current => (&CURRENT_PDOS, 0x400),
    };
    table
        .iter()
        .map(move |(low, nodes)| (base + u16::from(*low), *nodes))
}

fn le_i32(d: &[u8], at: usize) -> i32 {
    i32::from_le_bytes([d[at], d[at + 1], d[at + 2], d[at + 3]])
}

fn le_i16(d: &[u8], at: usize) -> i16 {
    i16::from_le_bytes([d[at], d[at + 1]])
}

fn expect_len(frame: &CanFrame, expected: u8) -> Result<&[u8], CanError> {
    let d = embedded_can::Frame::data(frame);
    if frame.remote() {
        return Err(CanError::Remote(frame.cob_id()));
    }
    if d.len() != usize::from(expected) {
        return Err(CanError::Length {
            cob_id: frame.cob_id(),
            expected,
            got: d.len() as u8,
        });
    }
    Ok(d)
}

fn decode_sdo(d: &[u8], request: bool) -> Result<Sdo, CanError> {
    let cmd = d[0];
    let index = u16::from_le_bytes([d[1], d[2]]);
    let sub = d[3];
    let value = u32::from_le_bytes([d[4], d[5], d[6], d[7]]);
    // Size from the command byte: bit 1 expedited, bit 0 size indicated, bits 2-3 = 4 - n.
    let size = |c: u8| {
        if c & 0x01 != 0 {
            4 - ((c >> 2) & 0x03)
        } else {
            0
        }
    };
    let masked = |v: u32, n: u8| {
        if n == 0 || n == 4 {
            v
        } else {
            v & ((1u32 << (8 * u32::from(n))) - 1)
        }
    };
    match (cmd, request) {
        (0x80, _) => Ok(Sdo::Abort {
            index,
            sub,
            code: value,
        }),
        (0x40, true) => Ok(Sdo::Upload { index, sub }),
        (0x60, false) => Ok(Sdo::DownloadAck { index, sub }),
        (c, true) if c & 0xF2 == 0x22 => Ok(Sdo::Download {
            index,
            sub,
            size: size(c),
            value: masked(value, size(c)),
        }),
        (c, false) if c & 0xF2 == 0x42 => Ok(Sdo::UploadResponse {
            index,
            sub,
            size: size(c),
            value: masked(value, size(c)),
        }),
        (c, _) => Err(CanError::SdoCommand(c)),
    }
}

/// Decodes a frame. Frames of ids AAU-BOT1 does not use give [`CanError::UnknownId`].
///
/// ```
/// use aaubot_core::io::canopen::{decode, encode, CanMessage};
///
/// // An EMCY of node 3: over-current 0x2310, error register 0x02 (PROTOCOLS.md 2.6).
/// let frame = aaubot_core::io::can::CanFrame::data_frame(0x083, &[0x10, 0x23, 0x02, 0, 0, 0, 0, 0])
///     .unwrap();
/// let msg = decode(&frame).unwrap();
/// assert!(matches!(msg, CanMessage::Emcy { node: 3, code: 0x2310, .. }));
/// assert_eq!(encode(&msg).unwrap(), frame);
/// ```
pub fn decode(frame: &CanFrame) -> Result<CanMessage, CanError> {
    let id = frame.cob_id();
    let node = (id & 0x7F) as u8;
    match id {
        0x000 => {
            let d = expect_len(frame, 2)?;
            Ok(CanMessage::Nmt {
                command: d[0],
                node: d[1],
            })
        }
        0x080 => {
            expect_len(frame, 0)?;
            Ok(CanMessage::Sync)
        }
        0x081..=0x0FF => {
            let d = expect_len(frame, 8)?;
            Ok(CanMessage::Emcy {
                node,
                code: u16::from_le_bytes([d[0], d[1]]),
                register: d[2],
                vendor: [d[3], d[4], d[5], d[6], d[7]],
            })
        }
        0x501 => {
            let d = expect_len(frame, 2)?;
            Ok(CanMessage::Controlword(u16::from_le_bytes([d[0], d[1]])))
        }
        0x581..=0x5FF | 0x601..=0x67F => {
            let request = id >= 0x600;
            let d = expect_len(frame, 8)?;
            Ok(CanMessage::Sdo {
                node,
                request,
                sdo: decode_sdo(d, request)?,
            })
        }
        0x701..=0x77F => {
            let d = expect_len(frame, 1)?;
            Ok(CanMessage::Heartbeat { node, state: d[0] })
        }
        0x181..=0x1FF | 0x281..=0x2FF | 0x381..=0x3FF => decode_feedback(frame, node),
        0x200..=0x27F | 0x300..=0x37F | 0x400..=0x47F => decode_command(frame),
        _ => Err(CanError::UnknownId(id)),
    }
}

fn decode_feedback(frame: &CanFrame, node: u8) -> Result<CanMessage, CanError> {
    let d = expect_len(frame, 8)?;
    let pdo = (frame.cob_id() >> 8) as u8; // 0x1.. -> 1, 0x2.. -> 2, 0x3.. -> 3
    let mut f = Feedback {
        node,
        pdo,
        velocity_rpm: None,
        position_qc: None,
        current_ma: None,
        analog_mv: None,
    };
    match pdo {
        1 => {
            f.velocity_rpm = Some(le_i32(d, 0));
            f.position_qc = Some(le_i32(d, 4));
        }
        2 => {
            f.velocity_rpm = Some(le_i32(d, 0));
            f.current_ma = Some(le_i16(d, 4));
            f.analog_mv = Some(le_i16(d, 6));
        }
        _ => {
            f.position_qc = Some(le_i32(d, 0));
            f.current_ma = Some(le_i16(d, 4));
            f.analog_mv = Some(le_i16(d, 6));
        }
    }
    Ok(CanMessage::Feedback(f))
}

fn decode_command(frame: &CanFrame) -> Result<CanMessage, CanError> {
    let id = frame.cob_id();
    let kind = match id >> 8 {
        2 => CommandKind::Velocity,
        3 => CommandKind::Position,
        _ => CommandKind::Current,
    };
    let nodes = command_pdos(kind)
        .find(|(c, _)| *c == id)
        .map(|(_, n)| n)
        .ok_or(CanError::UnknownId(id))?;
    let width = if kind == CommandKind::Current { 2 } else { 4 };
    let d = expect_len(frame, (nodes.len() * width) as u8)?;
    let mut c = Command {
        kind,
        cob_id: id,
        count: nodes.len() as u8,
        nodes: [0; 4],
        raw: [0; 4],
    };
    for (k, n) in nodes.iter().enumerate() {
        c.nodes[k] = *n;
        c.raw[k] = if width == 2 {
            i32::from(le_i16(d, 2 * k))
        } else {
            le_i32(d, 4 * k)
        };
    }
    Ok(CanMessage::Command(c))
}

fn frame(id: u16, data: &[u8]) -> CanFrame {
    // Every id and length built here is within the CAN limits.
    CanFrame::data_frame(id, data)
        .unwrap_or_else(|| CanFrame::data_frame(0, &[]).expect("empty frame"))
}

fn sdo_bytes(cmd: u8, index: u16, sub: u8, value: u32) -> [u8; 8] {
    let i = index.to_le_bytes();
    let v = value.to_le_bytes();
    [cmd, i[0], i[1], sub, v[0], v[1], v[2], v[3]]
}

/// Builds the frame of a message. Fails only for values outside a field (a command with more
/// values than its table row, a node id above 127, an SDO size above 4).
pub fn encode(msg: &CanMessage) -> Result<CanFrame, CanError> {
    let node_ok = |n: u8| {
        if (1..=0x7F).contains(&n) {
            Ok(u16::from(n))
        } else {
            Err(CanError::Range)
        }
    };
    Ok(match *msg {
        CanMessage::Nmt { command, node } => frame(0x000, &[command, node]),
        CanMessage::Sync => frame(0x080, &[]),
        CanMessage::Emcy {
            node,
            code,
            register,
            vendor,
        } => {
            let c = code.to_le_bytes();
            frame(
                0x080 + node_ok(node)?,
                &[
                    c[0], c[1], register, vendor[0], vendor[1], vendor[2], vendor[3], vendor[4],
                ],
            )
        }
        CanMessage::Controlword(v) => frame(0x501, &v.to_le_bytes()),
        CanMessage::Heartbeat { node, state } => frame(0x700 + node_ok(node)?, &[state]),
        CanMessage::Sdo { node, request, sdo } => {
            let base = if request { 0x600 } else { 0x580 };
            let size_cmd = |base_cmd: u8, size: u8| -> Result<u8, CanError> {
                match size {
                    0 => Ok(base_cmd | 0x02),
                    1..=4 => Ok(base_cmd | 0x03 | ((4 - size) << 2)),
                    _ => Err(CanError::Range),
                }
            };
            let bytes = match sdo {
                Sdo::Download {
                    index,
                    sub,
                    size,
                    value,
                } => sdo_bytes(size_cmd(0x20, size)?, index, sub, value),
                Sdo::DownloadAck { index, sub } => sdo_bytes(0x60, index, sub, 0),
                Sdo::Upload { index, sub } => sdo_bytes(0x40, index, sub, 0),
                Sdo::UploadResponse {
                    index,
                    sub,
                    size,
                    value,
                } => sdo_bytes(size_cmd(0x40, size)?, index, sub, value),
                Sdo::Abort { index, sub, code } => sdo_bytes(0x80, index, sub, code),
            };
            frame(base + node_ok(node)?, &bytes)
        }
        CanMessage::Command(c) => {
            let nodes = command_pdos(c.kind)
                .find(|(id, _)| *id == c.cob_id)
                .map(|(_, n)| n)
                .ok_or(CanError::UnknownId(c.cob_id))?;
            if usize::from(c.count) != nodes.len() {
                return Err(CanError::Range);
            }
            let mut d = [0u8; 8];
            let mut len = 0;
            for k in 0..nodes.len() {
                if c.kind == CommandKind::Current {
                    let v = i16::try_from(c.raw[k]).map_err(|_| CanError::Range)?;
                    d[len..len + 2].copy_from_slice(&v.to_le_bytes());
                    len += 2;
                } else {
                    d[len..len + 4].copy_from_slice(&c.raw[k].to_le_bytes());
                    len += 4;
                }
            }
            frame(c.cob_id, &d[..len])
        }
        CanMessage::Feedback(f) => {
            let mut d = [0u8; 8];
            let base = match f.pdo {
                1 => {
                    d[0..4].copy_from_slice(&f.velocity_rpm.unwrap_or(0).to_le_bytes());
                    d[4..8].copy_from_slice(&f.position_qc.unwrap_or(0).to_le_bytes());
                    0x180
                }
                2 | 3 => {
                    let first = if f.pdo == 2 {
                        f.velocity_rpm
                    } else {
                        f.position_qc
                    };
                    d[0..4].copy_from_slice(&first.unwrap_or(0).to_le_bytes());
                    d[4..6].copy_from_slice(&f.current_ma.unwrap_or(0).to_le_bytes());
                    d[6..8].copy_from_slice(&f.analog_mv.unwrap_or(0).to_le_bytes());
                    0x180 + 0x100 * u16::from(f.pdo - 1)
                }
                _ => return Err(CanError::Range),
            };
            frame(base + node_ok(f.node)?, &d)
        }
    })
}

/// One EPOS as the model sees it: the joint it drives and the conversion factors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EposAxis {
    /// EPOS node id.
    pub node: u8,
    /// Joint index (0-based) driven.
    pub joint: usize,
    /// CAN bus 1-5.
    pub bus: u8,
    /// Total gear ratio G of the joint.
    pub gear_ratio: f64,
    /// Motors on the joint (2: the current command is halved, Section 4.2).
    pub motors: u8,
    /// Whether this is the second motor of a dual joint.
    pub second_motor: bool,
}

/// Node ids, buses and unit conversions of the 23 EPOS, from the model's joint table.
#[derive(Clone, Debug)]
pub struct EposMap {
    axes: [Option<EposAxis>; 128],
    qc_per_rev: f64,
}

impl EposMap {
    /// From the model (joint table: EPOS ids and bus, drive: gear ratio and motors).
    pub fn new(model: &RobotModel) -> Self {
        let mut axes = [None; 128];
        for j in 0..NUM_JOINTS {
            let jp = &model.params().joints[j];
            let motors = model.drive(j).map_or(1, |d| d.motors_per_joint);
            for (k, id) in jp.epos_ids.iter().enumerate() {
                if usize::from(*id) < 128 {
                    axes[usize::from(*id)] = Some(EposAxis {
                        node: *id,
                        joint: j,
                        bus: jp.can_bus.unwrap_or(0),
                        gear_ratio: model.gear_ratio[j],
                        motors,
                        second_motor: k > 0,
                    });
                }
            }
        }
        Self {
            axes,
            qc_per_rev: f64::from(model.params().sensors.encoder_quadcounts_per_rev),
        }
    }

    /// The axis of a node id.
    pub fn axis(&self, node: u8) -> Option<&EposAxis> {
        self.axes.get(usize::from(node)).and_then(Option::as_ref)
    }

    /// All axes, by node id.
    pub fn axes(&self) -> impl Iterator<Item = &EposAxis> {
        self.axes.iter().flatten()
    }

    /// Joint angle [rad] from a motor position [qc]: theta = qc 2 pi / (G 2048).
    pub fn joint_angle_rad(&self, axis: &EposAxis, qc: i32) -> f64 {
        f64::from(qc) * core::f64::consts::TAU / (axis.gear_ratio * self.qc_per_rev)
    }

    /// Motor position [qc] for a joint angle, rounded, saturated to int32.
    pub fn position_qc(&self, axis: &EposAxis, theta_rad: f64) -> i32 {
        saturate_i32(theta_rad * axis.gear_ratio * self.qc_per_rev / core::f64::consts::TAU)
    }

    /// Joint rate [rad/s] from a motor speed [rpm]: theta_dot = rpm 2 pi / (60 G).
    pub fn joint_rate_rad_s(&self, axis: &EposAxis, rpm: i32) -> f64 {
        f64::from(rpm) * core::f64::consts::TAU / (60.0 * axis.gear_ratio)
    }

    /// Motor speed [rpm] for a joint rate, rounded, saturated.
    pub fn velocity_rpm(&self, axis: &EposAxis, theta_dot: f64) -> i32 {
        saturate_i32(theta_dot * 60.0 * axis.gear_ratio / core::f64::consts::TAU)
    }

    /// One motor's current command [mA] for a joint's total current [A]: dual-motor joints get
    /// half each (Section 4.2). Saturated to int16.
    pub fn current_ma(&self, axis: &EposAxis, joint_current_a: f64) -> i16 {
        let per_motor = joint_current_a / f64::from(axis.motors.max(1));
        let v = libm::round(per_motor * 1000.0);
        if v.is_nan() {
            0
        } else {
            v.clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
        }
    }

    /// A motor's current [A] from [mA].
    pub fn motor_current_a(ma: i32) -> f64 {
        f64::from(ma) / 1000.0
    }
}

fn saturate_i32(v: f64) -> i32 {
    let r = libm::round(v);
    if r.is_nan() {
        0
    } else {
        r.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }
}

/// Name of an EMCY error code (PROTOCOLS.md 2.5), for reports.
pub fn emcy_name(code: u16) -> &'static str {
    match code {
        0x0000 => "no error",
        0x1000 => "generic error",
        0x2310 => "over current",
        0x3210 => "over voltage",
        0x3220 => "under voltage",
        0x4210 => "over temperature",
        0x5113 => "supply voltage (+5 V) too low",
        0x6100 => "internal software error",
        0x6320 => "software parameter error",
        0x7320 => "sensor position error",
        0x8110 => "CAN overrun (objects lost)",
        0x8111 => "CAN overrun",
        0x8120 => "CAN passive mode",
        0x8130 => "CAN life guard error",
        0x8150 => "CAN transmit COB-ID collision",
        0x81FD => "CAN bus off",
        0x81FE => "CAN Rx queue overrun",
        0x81FF => "CAN Tx queue overrun",
        0x8210 => "CAN PDO length error",
        0x8611 => "following error",
        0xFF01 => "hall sensor error",
        0xFF02 => "index processing error",
        0xFF03 => "encoder resolution error",
        0xFF04 => "hall sensor not found",
        0xFF06 => "negative limit error",
        0xFF07 => "positive limit error",
        0xFF08 => "hall angle detection error",
        0xFF09 => "software position limit error",
        0xFF0A => "position sensor breach",
        0xFF0B => "system overloaded",
        _ => "unknown error code",
    }
}

/// Name of an SDO abort code.
pub fn abort_name(code: u32) -> &'static str {
    match code {
        0x0503_0000 => "toggle bit not alternated",
        0x0504_0000 => "SDO protocol timed out",
        0x0504_0001 => "command specifier not valid",
        0x0504_0005 => "out of memory",
        0x0601_0000 => "unsupported access to an object",
        0x0601_0001 => "attempt to read a write-only object",
        0x0601_0002 => "attempt to write a read-only object",
        0x0602_0000 => "object does not exist",
        0x0604_0041 => "object cannot be mapped to the PDO",
        0x0604_0042 => "mapped objects exceed the PDO length",
        0x0604_0043 => "general parameter incompatibility",
        0x0604_0047 => "general internal incompatibility",
        0x0606_0000 => "access failed due to a hardware error",
        0x0607_0010 => "data type does not match",
        0x0607_0012 => "data type length too high",
        0x0607_0013 => "data type length too low",
        0x0609_0011 => "sub-index does not exist",
        0x0609_0030 => "value range exceeded",
        0x0609_0031 => "value too high",
        0x0609_0032 => "value too low",
        0x0609_0036 => "maximum below minimum",
        0x0800_0000 => "general error",
        0x0800_0020 => "data cannot be transferred or stored",
        0x0800_0021 => "... because of local control",
        0x0800_0022 => "... because of the device state",
        0x0F00_FFC0 => "device in wrong NMT state",
        0x0F00_FFB9 => "wrong CAN id",
        _ => "unknown abort code",
    }
}

#[cfg(test)]
mod tests;
