//! The serial side (Sections 3.4 and 4.3.1): six RS485 lines at 115 200 baud, one per
//! two-channel Lorenz amplifier (three per foot, so the six strain signals of each FTS),
//! streaming SOSM at 1250 Hz; and the Xsens MTi on RS232 at 115 200 baud sending MTData (Euler
//! angles, calibrated acceleration and rate of turn, sample counter) at [`IMU_RATE_HZ`].
//!
//! The devices sample the plant's sensor models once per control period (the plant is read at
//! that rate), so the SOSM packets of one period repeat the period's strain; the sync byte
//! counts on. What they send each period is [`SerialBytes`]; the host's side, which decodes it,
//! is [`crate::host::serial::SerialHost`].
//!
//! The devices obey their own telegrams, sent by the host on the lines: a Lorenz
//! GotoSpecialMode (SOSM mode #3) starts an amplifier's stream and it answers ACK; a lone 0x02
//! stops it (PROTOCOLS.md 4.5; the thesis reports that stopping at full rate is unreliable,
//! Section 4.3.1: here it always works). The MTi takes GoToMeasurement and GoToConfig and
//! acknowledges each. A device acts on a telegram when it arrives; its answer goes out with the
//! line's next period.

use crate::io::lorenz::{self, LorenzDecoder, LorenzEvent, SosmPacket, Telegram};
use crate::io::xsens::{
    self, MtData, MtDecoder, MtEvent, MtFrame, Orientation, output_mode, output_settings,
};
use crate::readings::SensorReadings;
use alloc::vec::Vec;

/// RS485 lines to the Lorenz amplifiers.
pub const FTS_LINES: usize = 6;

/// The Lorenz address of each line's amplifier (one amplifier a line; not in the thesis).
pub const AMPLIFIER_ADDRESS: u8 = 1;

/// SOSM sample rate [Hz] (Section 4.3.1: the most two channels allow at 115 200 baud).
pub const SOSM_RATE_HZ: f64 = 1250.0;

/// Serial line speed [bit/s] (8N1: 10 bits a byte).
pub const BAUD: f64 = 115_200.0;

/// MTData rate [Hz]. The thesis gives none; one 43-byte frame per 4 ms control period would
/// take 93 % of the 115 200 baud link, so the MTi runs at 100 Hz (37 % of it).
pub const IMU_RATE_HZ: f64 = 100.0;

/// Strain per amplifier count [um/m]. Not in the thesis (its calibration maps raw counts
/// straight to wrenches, Appendix A): our choice puts the largest strain of a walk (about
/// 50 000 um/m with the thesis's calibration matrices) at 3/4 of the int16 range and the 2 um/m
/// noise at one count.
pub const UM_M_PER_COUNT: f64 = 2.0;

/// A strain [um/m] as an amplifier count.
pub fn strain_count(um_m: f64) -> i16 {
    super::saturating_i16(um_m / UM_M_PER_COUNT)
}

/// The MTi's output mode: orientation and calibrated data (the host parses MTData with it).
pub const IMU_MODE: u16 = output_mode::ORIENTATION | output_mode::CALIBRATED;
/// The MTi's output settings: Euler angles, no magnetometer, sample counter.
pub const IMU_SETTINGS: u32 =
    output_settings::EULER | output_settings::NO_MAG | output_settings::SAMPLE_COUNTER;

/// Which foot and strain channels line `k` carries: lines 0-2 the right FTS, 3-5 the left.
pub fn line_channels(k: usize) -> (usize, [usize; 2]) {
    (k / 3, [2 * (k % 3), 2 * (k % 3) + 1])
}

/// What went on the lines in one period: lines 0-5 the amplifiers, line 6 the MTi.
pub type SerialBytes = [Vec<u8>; FTS_LINES + 1];

/// The amplifiers and the MTi.
#[derive(Clone)]
pub struct SerialDevices {
    sync: [u8; FTS_LINES],
    /// SOSM packets still owed at 1250 Hz (fractional when the rates do not divide).
    owed: f64,
    /// MTData frames still owed at [`IMU_RATE_HZ`].
    imu_owed: f64,
    imu_counter: u16,
    /// Bytes sent per line in the last period (0-5 FTS, 6 the IMU).
    pub cycle_bytes: [usize; FTS_LINES + 1],
    /// Each amplifier streams (a GotoSpecialMode started it, a lone 0x02 stops it).
    streaming: [bool; FTS_LINES],
    /// The MTi is in measurement mode.
    measuring: bool,
    /// Each amplifier's parser of the host's telegrams.
    amplifier_rx: [LorenzDecoder; FTS_LINES],
    /// The MTi's parser of the host's messages.
    mti_rx: MtDecoder,
    /// Answers owed to the host, sent with the next period (0-5 FTS, 6 the IMU).
    answers: SerialBytes,
    capture: Option<SerialBytes>,
}

impl core::fmt::Debug for SerialDevices {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SerialDevices")
            .field("streaming", &self.streaming)
            .field("measuring", &self.measuring)
            .field("cycle_bytes", &self.cycle_bytes)
            .finish_non_exhaustive()
    }
}

impl Default for SerialDevices {
    fn default() -> Self {
        Self::new()
    }
}

impl SerialDevices {
    /// Amplifiers already streaming (the operator's "start FTS streaming" done) and the MTi
    /// in measurement mode.
    pub fn new() -> Self {
        Self {
            sync: [0; FTS_LINES],
            owed: 0.0,
            imu_owed: 0.0,
            imu_counter: 0,
            cycle_bytes: [0; FTS_LINES + 1],
            streaming: [true; FTS_LINES],
            measuring: true,
            amplifier_rx: core::array::from_fn(|_| LorenzDecoder::new()),
            mti_rx: MtDecoder::new(),
            answers: core::array::from_fn(|_| Vec::new()),
            capture: None,
        }
    }

    /// The devices as they power up: the amplifiers in Lorenz (telegram) mode, the MTi in its
    /// config state.
    pub fn idle() -> Self {
        Self {
            streaming: [false; FTS_LINES],
            measuring: false,
            ..Self::new()
        }
    }

    /// Every amplifier streams.
    pub fn fts_streaming(&self) -> bool {
        self.streaming.iter().all(|s| *s)
    }

    /// The MTi is in measurement mode.
    pub fn imu_measuring(&self) -> bool {
        self.measuring
    }

    /// Starts (or stops) recording every line's bytes.
    pub fn set_capture(&mut self, on: bool) {
        self.capture = on.then(|| core::array::from_fn(|_| Vec::new()));
    }

    /// The bytes recorded per line (0-5 FTS, 6 IMU).
    pub fn captured(&self) -> Option<&SerialBytes> {
        self.capture.as_ref()
    }

    /// The host's `bytes` arrive at the amplifier of line `k`. A streaming amplifier listens
    /// for the start byte alone and stops (A-L5); otherwise a GotoSpecialMode for SOSM mode #3
    /// starts its stream, answered by an ACK.
    pub fn host_sends_fts(&mut self, k: usize, bytes: &[u8]) {
        if k >= FTS_LINES {
            return;
        }
        if self.streaming[k] {
            if bytes.contains(&lorenz::STX) {
                self.streaming[k] = false;
            }
            return;
        }
        let mut start = false;
        self.amplifier_rx[k].feed(bytes, |e| {
            if let LorenzEvent::Telegram(t) = e
                && t.cmd == lorenz::cmd::GOTO_SPECIAL_MODE
                && t.data().first() == Some(&0x03)
            {
                start = true;
            }
        });
        if start {
            // The amplifier's parser starts afresh for the next telegram after the stream.
            self.amplifier_rx[k] = LorenzDecoder::new();
            if let Some(ack) = Telegram::new(
                lorenz::cmd::ACK,
                lorenz::HOST_ADDRESS,
                AMPLIFIER_ADDRESS,
                &[],
            ) {
                let mut wire = [0; lorenz::MAX_WIRE_LEN];
                let n = ack.encode(&mut wire);
                self.answers[k].extend_from_slice(&wire[..n]);
            }
            self.streaming[k] = true;
        }
    }

    /// The host's `bytes` arrive at the MTi, which acts on GoToMeasurement and GoToConfig and
    /// acknowledges them (MID + 1).
    pub fn host_sends_imu(&mut self, bytes: &[u8]) {
        let mut acks = Vec::new();
        let mut measuring = self.measuring;
        self.mti_rx.feed(bytes, |e| {
            if let MtEvent::Frame(v) = e {
                match v.mid {
                    xsens::mid::GOTO_MEASUREMENT => measuring = true,
                    xsens::mid::GOTO_CONFIG => measuring = false,
                    _ => return,
                }
                acks.push(v.mid + 1);
            }
        });
        self.measuring = measuring;
        for mid in acks {
            if let Some(frame) = MtFrame::new(mid, &[]) {
                let mut wire = [0; xsens::MAX_FRAME];
                let n = frame.encode(&mut wire);
                self.answers[FTS_LINES].extend_from_slice(&wire[..n]);
            }
        }
    }

    /// One control period of `period_s`: every streaming amplifier sends its packets, the MTi
    /// its MTData when measuring, after any answers owed. Returns the bytes of every line.
    pub fn transmit(&mut self, period_s: f64, r: &SensorReadings) -> SerialBytes {
        self.owed += period_s * SOSM_RATE_HZ;
        let packets = libm::floor(self.owed + 1e-9) as usize;
        self.owed -= packets as f64;
        let mut out: SerialBytes = core::array::from_fn(|_| Vec::new());
        for k in 0..FTS_LINES {
            let (foot, ch) = line_channels(k);
            let count = |c: usize| strain_count(r.fts_strain[foot][c]);
            let packets = if self.streaming[k] { packets } else { 0 };
            let mut bytes = core::mem::take(&mut self.answers[k]);
            bytes.reserve(10 * packets);
            for _ in 0..packets {
                let p = SosmPacket {
                    sync: self.sync[k],
                    a: count(ch[0]),
                    b: Some(count(ch[1])),
                };
                self.sync[k] = self.sync[k].wrapping_add(1);
                let mut wire = [0; 10];
                let n = p.encode(&mut wire);
                bytes.extend_from_slice(&wire[..n]);
            }
            out[k] = bytes;
        }
        self.imu_owed += period_s * IMU_RATE_HZ;
        let mut imu = core::mem::take(&mut self.answers[FTS_LINES]);
        while self.imu_owed >= 1.0 - 1e-9 {
            self.imu_owed -= 1.0;
            if self.measuring {
                imu.extend(self.imu_frame(r));
            }
        }
        out[FTS_LINES] = imu;
        for (k, bytes) in out.iter().enumerate() {
            self.cycle_bytes[k] = bytes.len();
            if let Some(c) = &mut self.capture {
                c[k].extend_from_slice(bytes);
            }
        }
        out
    }

    fn imu_frame(&mut self, r: &SensorReadings) -> Vec<u8> {
        let f32s = |v: [f64; 3]| v.map(|x| x as f32);
        let d = MtData {
            acc: Some(f32s(r.imu_specific_force.to_array())),
            gyr: Some(f32s(r.imu_rate.to_array())),
            orientation: Some(Orientation::Euler {
                roll_deg: r.imu_euler_deg[0] as f32,
                pitch_deg: r.imu_euler_deg[1] as f32,
                yaw_deg: r.imu_euler_deg[2] as f32,
            }),
            sample_counter: Some(self.imu_counter),
            ..Default::default()
        };
        self.imu_counter = self.imu_counter.wrapping_add(1);
        let mut payload = [0; xsens::MAX_DATA];
        let Ok(n) = xsens::encode_mtdata(&d, IMU_MODE, IMU_SETTINGS, &mut payload) else {
            return Vec::new();
        };
        let Some(frame) = MtFrame::new(xsens::mid::MT_DATA, &payload[..n]) else {
            return Vec::new();
        };
        let mut wire = [0; xsens::MAX_FRAME];
        let len = frame.encode(&mut wire);
        wire[..len].to_vec()
    }

    /// The share of each line's capacity used in the last period of `period_s`.
    pub fn line_load(&self, period_s: f64) -> [f64; FTS_LINES + 1] {
        let capacity = BAUD / 10.0 * period_s;
        self.cycle_bytes.map(|b| b as f64 / capacity)
    }
}
