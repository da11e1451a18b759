//! Xsens MTi, MT low-level communication protocol (thesis Section 4.3.2, Table 4.2;
//! PROTOCOLS.md section 3, assumptions A-X1..A-X3).
//!
//! Frame: `FA BID MID LEN [EXT_HI EXT_LO] DATA CS`; LEN = 0xFF announces a 16-bit big-endian
//! extended length (up to 2048). All bytes after the preamble, the checksum included, sum to 0
//! mod 256. There is no byte stuffing: [`MtDecoder`] hunts for `FA FF`, checks the checksum and,
//! when a candidate fails, searches the bytes it had taken for the next candidate, so a good
//! frame inside a bad one is not lost. Payloads are big-endian.

use core::fmt;

/// Preamble.
pub const PREAMBLE: u8 = 0xFA;
/// Bus id of the master device (MTi, MTx).
pub const MASTER_BID: u8 = 0xFF;
/// Longest payload (extended length).
pub const MAX_DATA: usize = 2048;
/// Longest frame: 7 header/trailer bytes + data.
pub const MAX_FRAME: usize = MAX_DATA + 7;

/// Message ids (PROTOCOLS.md 3.2); acknowledgements are MID + 1.
pub mod mid {
    /// Device id request.
    pub const REQ_DID: u8 = 0x00;
    /// Device id (4 bytes).
    pub const DEVICE_ID: u8 = 0x01;
    /// Request / set the sampling period (u16, 1/115200 s).
    pub const SET_PERIOD: u8 = 0x04;
    /// Go to measurement state.
    pub const GOTO_MEASUREMENT: u8 = 0x10;
    /// Go to config state.
    pub const GOTO_CONFIG: u8 = 0x30;
    /// Legacy measurement data.
    pub const MT_DATA: u8 = 0x32;
    /// Request one MTData.
    pub const REQ_DATA: u8 = 0x34;
    /// Wake up (device at power-up).
    pub const WAKE_UP: u8 = 0x3E;
    /// Wake up acknowledge.
    pub const WAKE_UP_ACK: u8 = 0x3F;
    /// Reset.
    pub const RESET: u8 = 0x40;
    /// Error (1 byte code).
    pub const ERROR: u8 = 0x42;
    /// Request / set the output mode (u16).
    pub const SET_OUTPUT_MODE: u8 = 0xD0;
    /// Request / set the output settings (u32).
    pub const SET_OUTPUT_SETTINGS: u8 = 0xD2;
}

/// OutputMode bits (PROTOCOLS.md 3.3).
pub mod output_mode {
    /// Temperature.
    pub const TEMPERATURE: u16 = 0x0001;
    /// Calibrated acceleration, rate of turn, magnetic field.
    pub const CALIBRATED: u16 = 0x0002;
    /// Orientation.
    pub const ORIENTATION: u16 = 0x0004;
    /// Auxiliary (analog in).
    pub const AUXILIARY: u16 = 0x0008;
    /// Position (MTi-G).
    pub const POSITION: u16 = 0x0010;
    /// Velocity (MTi-G).
    pub const VELOCITY: u16 = 0x0020;
    /// Status byte.
    pub const STATUS: u16 = 0x0800;
    /// Raw GPS (MTi-G).
    pub const RAW_GPS: u16 = 0x1000;
    /// Uncalibrated raw data.
    pub const RAW: u16 = 0x4000;
}

/// OutputSettings bits (PROTOCOLS.md 3.4).
pub mod output_settings {
    /// Sample counter on.
    pub const SAMPLE_COUNTER: u32 = 0x0000_0001;
    /// Euler angles (else quaternion; 0x08 matrix).
    pub const EULER: u32 = 0x0000_0004;
    /// Rotation matrix.
    pub const MATRIX: u32 = 0x0000_0008;
    /// Acceleration left out of the calibrated data.
    pub const NO_ACC: u32 = 0x0000_0010;
    /// Rate of turn left out.
    pub const NO_GYR: u32 = 0x0000_0020;
    /// Magnetic field left out.
    pub const NO_MAG: u32 = 0x0000_0040;
    /// Fixed point 12.20 instead of float32.
    pub const FIXED_12_20: u32 = 0x0000_0100;
    /// Analog in 1 left out.
    pub const NO_AIN1: u32 = 0x0000_0400;
    /// Analog in 2 left out.
    pub const NO_AIN2: u32 = 0x0000_0800;
}

/// An MT frame.
#[derive(Clone, PartialEq, Eq)]
pub struct MtFrame {
    /// Bus id.
    pub bid: u8,
    /// Message id.
    pub mid: u8,
    len: u16,
    data: [u8; MAX_DATA],
}

impl fmt::Debug for MtFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "MtFrame {{ mid: 0x{:02X}, data: {:02X?} }}",
            self.mid,
            self.data()
        )
    }
}

impl MtFrame {
    /// A frame from the master device; `None` with more than 2048 data bytes.
    pub fn new(mid: u8, data: &[u8]) -> Option<Self> {
        if data.len() > MAX_DATA {
            return None;
        }
        let mut d = [0; MAX_DATA];
        d[..data.len()].copy_from_slice(data);
        Some(Self {
            bid: MASTER_BID,
            mid,
            len: data.len() as u16,
            data: d,
        })
    }

    /// The payload.
    pub fn data(&self) -> &[u8] {
        &self.data[..usize::from(self.len)]
    }

    /// Writes the frame on the wire into `out`; returns its length.
    pub fn encode(&self, out: &mut [u8; MAX_FRAME]) -> usize {
        let n = usize::from(self.len);
        let mut k = 0;
        let mut put = |b: u8, k: &mut usize| {
            out[*k] = b;
            *k += 1;
        };
        put(PREAMBLE, &mut k);
        put(self.bid, &mut k);
        put(self.mid, &mut k);
        if n < 255 {
            put(n as u8, &mut k);
        } else {
            put(0xFF, &mut k);
            put((n >> 8) as u8, &mut k);
            put(n as u8, &mut k);
        }
        for &b in self.data() {
            put(b, &mut k);
        }
        let sum = out[1..k].iter().fold(0u8, |s, b| s.wrapping_add(*b));
        out[k] = sum.wrapping_neg();
        k + 1
    }
}

/// A decoding problem; the decoder goes on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MtError {
    /// Bytes before a preamble were skipped.
    Garbage {
        /// How many.
        skipped: usize,
    },
    /// The frame's bytes do not sum to zero.
    Checksum {
        /// Message id of the rejected frame.
        mid: u8,
    },
    /// An extended length beyond 2048 (or below 255).
    Length(u16),
}

impl fmt::Display for MtError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MtError::Garbage { skipped } => write!(f, "skipped {skipped} bytes before a preamble"),
            MtError::Checksum { mid } => write!(f, "frame 0x{mid:02X}: bad checksum"),
            MtError::Length(n) => write!(f, "extended length {n} outside 255-2048"),
        }
    }
}

/// Counters of a decoder's run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MtStats {
    /// Frames decoded.
    pub frames: u64,
    /// Errors.
    pub errors: u64,
    /// Times the decoder searched again after a bad candidate.
    pub resyncs: u64,
    /// Bytes skipped.
    pub skipped_bytes: u64,
}

/// Incremental MT frame decoder: push bytes in any chunks, frames and errors come out.
#[derive(Clone)]
///
/// ```
/// use aaubot_core::io::xsens::{mid, MtDecoder, MtEvent, MtFrame, MAX_FRAME};
///
/// let frame = MtFrame::new(mid::GOTO_CONFIG, &[]).unwrap();
/// let mut wire = [0u8; MAX_FRAME];
/// let n = frame.encode(&mut wire);
/// let mut noisy = vec![0x00, 0x13]; // line noise before the preamble
/// noisy.extend_from_slice(&wire[..n]);
/// let mut mids = Vec::new();
/// MtDecoder::new().feed(&noisy, |e| if let MtEvent::Frame(f) = e { mids.push(f.mid) });
/// assert_eq!(mids, [mid::GOTO_CONFIG]);
/// ```
pub struct MtDecoder {
    buf: [u8; MAX_FRAME],
    len: usize,
    garbage: usize,
    stats: MtStats,
}

impl Default for MtDecoder {
    fn default() -> Self {
        Self::new()
    }
}

/// A received frame, borrowed from the decoder's buffer (no copy on the decode path).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MtView<'a> {
    /// Bus id.
    pub bid: u8,
    /// Message id.
    pub mid: u8,
    /// Payload.
    pub data: &'a [u8],
}

impl MtView<'_> {
    /// An owned copy.
    pub fn to_frame(&self) -> MtFrame {
        let mut f = MtFrame::new(self.mid, self.data)
            .unwrap_or_else(|| MtFrame::new(self.mid, &[]).expect("empty frame"));
        f.bid = self.bid;
        f
    }
}

/// What [`MtDecoder`] yields.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MtEvent<'a> {
    /// A frame with a valid checksum.
    Frame(MtView<'a>),
    /// A problem.
    Error(MtError),
}

impl MtDecoder {
    /// An empty decoder.
    pub fn new() -> Self {
        Self {
            buf: [0; MAX_FRAME],
            len: 0,
            garbage: 0,
            stats: MtStats::default(),
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> MtStats {
        self.stats
    }

    /// Decodes `bytes`, calling `sink` for each event.
    pub fn feed(&mut self, bytes: &[u8], mut sink: impl FnMut(MtEvent<'_>)) {
        for &b in bytes {
            self.push(b, &mut sink);
        }
    }

    fn error(&mut self, e: MtError, sink: &mut impl FnMut(MtEvent<'_>)) {
        self.stats.errors += 1;
        sink(MtEvent::Error(e));
    }

    /// Total frame length once the header is known.
    fn expected_len(&self) -> Option<Result<usize, u16>> {
        if self.len < 4 {
            return None;
        }
        if self.buf[3] != 0xFF {
            return Some(Ok(5 + usize::from(self.buf[3])));
        }
        if self.len < 6 {
            return None;
        }
        let n = u16::from_be_bytes([self.buf[4], self.buf[5]]);
        if !(255..=MAX_DATA as u16).contains(&n) {
            return Some(Err(n));
        }
        Some(Ok(7 + usize::from(n)))
    }

    fn push(&mut self, b: u8, sink: &mut impl FnMut(MtEvent<'_>)) {
        // Hunting: a frame starts with FA FF.
        if self.len == 0 {
            if b == PREAMBLE {
                self.buf[0] = b;
                self.len = 1;
            } else {
                self.garbage += 1;
            }
            return;
        }
        if self.len == 1 {
            if b != MASTER_BID {
                self.garbage += 1;
                self.len = 0;
                // The byte may itself be a preamble.
                self.push(b, sink);
                return;
            }
            if self.garbage > 0 {
                let skipped = self.garbage;
                self.garbage = 0;
                self.stats.skipped_bytes += skipped as u64;
                self.error(MtError::Garbage { skipped }, sink);
            }
        }
        self.buf[self.len] = b;
        self.len += 1;
        match self.expected_len() {
            None => {}
            Some(Err(n)) => {
                self.error(MtError::Length(n), sink);
                self.rescan(sink);
            }
            Some(Ok(total)) if self.len == total => {
                let sum = self.buf[1..total]
                    .iter()
                    .fold(0u8, |s, x| s.wrapping_add(*x));
                if sum == 0 {
                    let data_at = if self.buf[3] == 0xFF { 6 } else { 4 };
                    self.stats.frames += 1;
                    self.len = 0;
                    let view = MtView {
                        bid: self.buf[1],
                        mid: self.buf[2],
                        data: &self.buf[data_at..total - 1],
                    };
                    sink(MtEvent::Frame(view));
                } else {
                    let mid = self.buf[2];
                    self.error(MtError::Checksum { mid }, sink);
                    self.rescan(sink);
                }
            }
            Some(Ok(_)) => {}
        }
    }

    /// The candidate in the buffer failed: feed its bytes after the first again, so that a frame
    /// that started inside it is found.
    fn rescan(&mut self, sink: &mut impl FnMut(MtEvent<'_>)) {
        self.stats.resyncs += 1;
        let n = self.len;
        let mut copy = [0u8; MAX_FRAME];
        copy[..n].copy_from_slice(&self.buf[..n]);
        self.len = 0;
        // The rejected preamble counts as skipped; each pass starts one byte later, so this ends.
        self.garbage += 1;
        for &b in &copy[1..n] {
            self.push(b, sink);
        }
    }
}

/// Orientation as configured by the output settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Orientation {
    /// Quaternion q0..q3.
    Quaternion([f32; 4]),
    /// Euler angles in degrees: roll, pitch, yaw.
    Euler {
        /// Roll [deg].
        roll_deg: f32,
        /// Pitch [deg].
        pitch_deg: f32,
        /// Yaw [deg].
        yaw_deg: f32,
    },
    /// Rotation matrix, 9 values.
    Matrix([f32; 9]),
}

/// One MTData message (MID 0x32), fields present as configured.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MtData {
    /// Temperature [deg C].
    pub temperature: Option<f32>,
    /// Acceleration [m/s^2].
    pub acc: Option<[f32; 3]>,
    /// Rate of turn [rad/s].
    pub gyr: Option<[f32; 3]>,
    /// Magnetic field [a.u.].
    pub mag: Option<[f32; 3]>,
    /// Orientation.
    pub orientation: Option<Orientation>,
    /// Analog inputs 1 and 2.
    pub aux: [Option<u16>; 2],
    /// Status byte.
    pub status: Option<u8>,
    /// Sample counter.
    pub sample_counter: Option<u16>,
}

/// An MTData payload that does not fit the configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MtDataError {
    /// The payload length differs from what mode and settings imply.
    Length {
        /// Expected.
        expected: usize,
        /// Received.
        got: usize,
    },
    /// A configuration this decoder does not read (raw data, MTi-G fields, 16.32 or double).
    Unsupported,
}

impl fmt::Display for MtDataError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MtDataError::Length { expected, got } => write!(
                f,
                "MTData of {got} bytes, the configuration implies {expected}"
            ),
            MtDataError::Unsupported => {
                f.write_str("output configuration not supported (raw, MTi-G or 16.32/double data)")
            }
        }
    }
}

/// Payload length of MTData for `mode` and `settings`.
pub fn mtdata_len(mode: u16, settings: u32) -> Result<usize, MtDataError> {
    use output_mode as m;
    use output_settings as s;
    if mode & (m::RAW | m::POSITION | m::VELOCITY | m::RAW_GPS) != 0 || settings & 0x200 != 0 {
        return Err(MtDataError::Unsupported);
    }
    let mut n = 0;
    if mode & m::TEMPERATURE != 0 {
        n += 4;
    }
    if mode & m::CALIBRATED != 0 {
        n += 12
            * [s::NO_ACC, s::NO_GYR, s::NO_MAG]
                .iter()
                .filter(|b| settings & **b == 0)
                .count();
    }
    if mode & m::ORIENTATION != 0 {
        n += match settings & 0x0C {
            0x00 => 16,
            0x04 => 12,
            _ => 36,
        };
    }
    if mode & m::AUXILIARY != 0 {
        n += 2 * [s::NO_AIN1, s::NO_AIN2]
            .iter()
            .filter(|b| settings & **b == 0)
            .count();
    }
    if mode & m::STATUS != 0 {
        n += 1;
    }
    if settings & 0x03 == 0x01 {
        n += 2;
    }
    Ok(n)
}

/// Parses an MTData payload configured with `mode` (SetOutputMode) and `settings`.
pub fn parse_mtdata(data: &[u8], mode: u16, settings: u32) -> Result<MtData, MtDataError> {
    use output_mode as m;
    use output_settings as s;
    let expected = mtdata_len(mode, settings)?;
    if data.len() != expected {
        return Err(MtDataError::Length {
            expected,
            got: data.len(),
        });
    }
    let fixed = settings & s::FIXED_12_20 != 0;
    let mut at = 0;
    let mut real = || {
        let b = [data[at], data[at + 1], data[at + 2], data[at + 3]];
        at += 4;
        if fixed {
            i32::from_be_bytes(b) as f32 / 1_048_576.0
        } else {
            f32::from_be_bytes(b)
        }
    };
    let mut out = MtData::default();
    if mode & m::TEMPERATURE != 0 {
        out.temperature = Some(real());
    }
    if mode & m::CALIBRATED != 0 {
        if settings & s::NO_ACC == 0 {
            out.acc = Some([real(), real(), real()]);
        }
        if settings & s::NO_GYR == 0 {
            out.gyr = Some([real(), real(), real()]);
        }
        if settings & s::NO_MAG == 0 {
            out.mag = Some([real(), real(), real()]);
        }
    }
    if mode & m::ORIENTATION != 0 {
        out.orientation = Some(match settings & 0x0C {
            0x00 => Orientation::Quaternion([real(), real(), real(), real()]),
            0x04 => Orientation::Euler {
                roll_deg: real(),
                pitch_deg: real(),
                yaw_deg: real(),
            },
            _ => Orientation::Matrix(core::array::from_fn(|_| real())),
        });
    }
    let u16_at = |at: &mut usize| {
        let v = u16::from_be_bytes([data[*at], data[*at + 1]]);
        *at += 2;
        v
    };
    let mut at =
        expected - usize::from(mode & m::STATUS != 0) - if settings & 0x03 == 0x01 { 2 } else { 0 };
    if mode & m::AUXILIARY != 0 {
        let n_aux = [s::NO_AIN1, s::NO_AIN2]
            .iter()
            .filter(|b| settings & **b == 0)
            .count();
        at -= 2 * n_aux;
        if settings & s::NO_AIN1 == 0 {
            out.aux[0] = Some(u16_at(&mut at));
        }
        if settings & s::NO_AIN2 == 0 {
            out.aux[1] = Some(u16_at(&mut at));
        }
    }
    if mode & m::STATUS != 0 {
        out.status = Some(data[at]);
        at += 1;
    }
    if settings & 0x03 == 0x01 {
        out.sample_counter = Some(u16_at(&mut at));
    }
    Ok(out)
}

/// The MTData payload of `d` under `mode` and `settings` (float32), into `out`; returns its length.
pub fn encode_mtdata(
    d: &MtData,
    mode: u16,
    settings: u32,
    out: &mut [u8; MAX_DATA],
) -> Result<usize, MtDataError> {
    use output_mode as m;
    use output_settings as s;
    let n = mtdata_len(mode, settings)?;
    let fixed = settings & s::FIXED_12_20 != 0;
    let mut at = 0;
    let mut real = |v: f32, out: &mut [u8; MAX_DATA]| {
        let b = if fixed {
            ((v * 1_048_576.0) as i32).to_be_bytes()
        } else {
            v.to_be_bytes()
        };
        out[at..at + 4].copy_from_slice(&b);
        at += 4;
    };
    if mode & m::TEMPERATURE != 0 {
        real(d.temperature.unwrap_or(0.0), out);
    }
    if mode & m::CALIBRATED != 0 {
        for (bit, v) in [(s::NO_ACC, d.acc), (s::NO_GYR, d.gyr), (s::NO_MAG, d.mag)] {
            if settings & bit == 0 {
                for x in v.unwrap_or([0.0; 3]) {
                    real(x, out);
                }
            }
        }
    }
    if mode & m::ORIENTATION != 0 {
        match (settings & 0x0C, d.orientation) {
            (
                0x04,
                Some(Orientation::Euler {
                    roll_deg,
                    pitch_deg,
                    yaw_deg,
                }),
            ) => {
                for x in [roll_deg, pitch_deg, yaw_deg] {
                    real(x, out);
                }
            }
            (0x00, Some(Orientation::Quaternion(q))) => q.iter().for_each(|x| real(*x, out)),
            (0x08 | 0x0C, Some(Orientation::Matrix(mx))) => mx.iter().for_each(|x| real(*x, out)),
            (cfg, _) => {
                let zeros = match cfg {
                    0x00 => 4,
                    0x04 => 3,
                    _ => 9,
                };
                for _ in 0..zeros {
                    real(0.0, out);
                }
            }
        }
    }
    let mut at =
        n - usize::from(mode & m::STATUS != 0) - if settings & 0x03 == 0x01 { 2 } else { 0 };
    if mode & m::AUXILIARY != 0 {
        let n_aux = [s::NO_AIN1, s::NO_AIN2]
            .iter()
            .filter(|b| settings & **b == 0)
            .count();
        at -= 2 * n_aux;
        for (k, bit) in [s::NO_AIN1, s::NO_AIN2].iter().enumerate() {
            if settings & bit == 0 {
                out[at..at + 2].copy_from_slice(&d.aux[k].unwrap_or(0).to_be_bytes());
                at += 2;
            }
        }
    }
    if mode & m::STATUS != 0 {
        out[at] = d.status.unwrap_or(0);
        at += 1;
    }
    if settings & 0x03 == 0x01 {
        out[at..at + 2].copy_from_slice(&d.sample_counter.unwrap_or(0).to_be_bytes());
    }
    Ok(n)
}

/// Name of a message id, for reports.
pub fn mid_name(m: u8) -> &'static str {
    match m {
        0x00 => "ReqDID",
        0x01 => "DeviceID",
        0x04 => "SetPeriod",
        0x05 => "SetPeriodAck",
        0x10 => "GoToMeasurement",
        0x11 => "GoToMeasurementAck",
        0x30 => "GoToConfig",
        0x31 => "GoToConfigAck",
        0x32 => "MTData",
        0x34 => "ReqData",
        0x3E => "WakeUp",
        0x3F => "WakeUpAck",
        0x40 => "Reset",
        0x41 => "ResetAck",
        0x42 => "Error",
        0xD0 => "SetOutputMode",
        0xD1 => "SetOutputModeAck",
        0xD2 => "SetOutputSettings",
        0xD3 => "SetOutputSettingsAck",
        _ => "unknown",
    }
}

/// Name of an Error message's code.
pub fn error_name(code: u8) -> &'static str {
    match code {
        0x03 => "period sent is invalid",
        0x04 => "message invalid or not implemented",
        0x20 => "baud rate out of range",
        0x21 => "invalid parameter",
        0x29 => "device generates more data than the bus can carry",
        _ => "unknown error",
    }
}

/// SetPeriod value for `rate_hz` (period in 1/115200 s, 225..=1152 i.e. 100-512 Hz), rounded.
pub fn period_for_rate(rate_hz: f64) -> Option<u16> {
    let p = libm::round(115_200.0 / rate_hz);
    (225.0..=1152.0).contains(&p).then_some(p as u16)
}

#[cfg(test)]
mod tests;
