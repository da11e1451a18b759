//! The serial side (Sections 3.4 and 4.3.1): six RS485 lines at 115 200 baud, one per
//! two-channel Lorenz amplifier (three per foot, so the six strain signals of each FTS),
//! streaming SOSM at 1250 Hz; and the Xsens MTi on RS232 at 115 200 baud sending MTData (Euler
//! angles, calibrated acceleration and rate of turn, sample counter) at [`IMU_RATE_HZ`].
//!
//! The devices sample the plant's sensor models once per control period (the plant is read at
//! that rate), so the SOSM packets of one period repeat the period's strain; the sync byte
//! counts on. The host decodes the byte streams with the codecs of `io::lorenz` and
//! `io::xsens` and uses the newest packet of each line.
//!
//! The host commands the devices with their own telegrams, sent on the lines: a Lorenz
//! GotoSpecialMode (SOSM mode #3, 1250 Hz, both channels) starts an amplifier's stream and it
//! answers ACK; a lone 0x02 stops it (PROTOCOLS.md 4.5; the thesis reports that stopping at
//! full rate is unreliable, Section 4.3.1: here it always works). The MTi takes GoToMeasurement
//! and GoToConfig and acknowledges each. A device acts on a telegram when it arrives; its answer
//! goes out with the line's next cycle.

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

/// The MTi's output: orientation as Euler angles, calibrated data without the magnetometer,
/// sample counter.
const IMU_MODE: u16 = output_mode::ORIENTATION | output_mode::CALIBRATED;
const IMU_SETTINGS: u32 =
    output_settings::EULER | output_settings::NO_MAG | output_settings::SAMPLE_COUNTER;

/// Which foot and strain channels line `k` carries: lines 0-2 the right FTS, 3-5 the left.
pub fn line_channels(k: usize) -> (usize, [usize; 2]) {
    (k / 3, [2 * (k % 3), 2 * (k % 3) + 1])
}

/// The amplifiers, the MTi and the host's decoders of their streams.
#[derive(Clone)]
pub struct SerialDevices {
    sync: [u8; FTS_LINES],
    /// SOSM packets still owed at 1250 Hz (fractional when the rates do not divide).
    owed: f64,
    /// MTData frames still owed at [`IMU_RATE_HZ`].
    imu_owed: f64,
    decoders: [LorenzDecoder; FTS_LINES],
    latest: [Option<(i16, i16)>; FTS_LINES],
    imu: MtDecoder,
    imu_counter: u16,
    imu_latest: Option<MtData>,
    /// Bytes sent per line in the last cycle (0-5 FTS, 6 the IMU).
    pub cycle_bytes: [usize; FTS_LINES + 1],
    /// Each amplifier streams (a GotoSpecialMode started it, a lone 0x02 stops it).
    streaming: [bool; FTS_LINES],
    /// The MTi is in measurement mode.
    measuring: bool,
    /// Each amplifier's parser of the host's telegrams.
    amplifier_rx: [LorenzDecoder; FTS_LINES],
    /// The MTi's parser of the host's messages.
    mti_rx: MtDecoder,
    /// Answers owed to the host, sent with the next cycle (0-5 FTS, 6 the IMU).
    answers: [Vec<u8>; FTS_LINES + 1],
    capture: Option<[Vec<u8>; FTS_LINES + 1]>,
}

impl core::fmt::Debug for SerialDevices {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SerialDevices")
            .field("latest", &self.latest)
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
            decoders: core::array::from_fn(|_| LorenzDecoder::streaming(2)),
            latest: [None; FTS_LINES],
            imu: MtDecoder::new(),
            imu_counter: 0,
            imu_latest: None,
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
    /// config state, the host's decoders waiting for telegrams.
    pub fn idle() -> Self {
        Self {
            decoders: core::array::from_fn(|_| LorenzDecoder::new()),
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

    /// The operator's "start FTS streaming": a GotoSpecialMode for SOSM mode #3 at 1250 Hz,
    /// both channels, on every line.
    pub fn start_fts_streaming(&mut self) {
        let request = Telegram::start_streaming(AMPLIFIER_ADDRESS, SOSM_RATE_HZ as u32)
            .expect("1250 Hz is an SOSM rate (5000 / 1250 = 4)");
        let mut wire = [0; lorenz::MAX_WIRE_LEN];
        let n = request.encode(&mut wire);
        for k in 0..FTS_LINES {
            self.host_sends_fts(k, &wire[..n]);
        }
    }

    /// The operator's "stop FTS streaming": a lone 0x02 on every line.
    pub fn stop_fts_streaming(&mut self) {
        for k in 0..FTS_LINES {
            self.host_sends_fts(k, &[lorenz::STX]);
        }
    }

    /// The host sends `bytes` on FTS line `k`. The host's decoder notes its own request (it
    /// then takes the amplifier's ACK as the start of the stream) and starts afresh when it
    /// stops the stream; the amplifier acts on the telegram at once.
    pub fn host_sends_fts(&mut self, k: usize, bytes: &[u8]) {
        if k >= FTS_LINES {
            return;
        }
        if self.streaming[k] {
            // A streaming amplifier listens for the start byte alone (A-L5).
            if bytes.contains(&lorenz::STX) {
                self.streaming[k] = false;
                self.decoders[k] = LorenzDecoder::new();
            }
            return;
        }
        self.decoders[k].feed(bytes, |_| {});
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
            // The amplifier's own parser must not take the ACK it sends for its stream.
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

    /// The operator's "IMU setup" (GoToMeasurement) or "IMU stop" (GoToConfig).
    pub fn set_imu_measuring(&mut self, on: bool) {
        let mid = if on {
            xsens::mid::GOTO_MEASUREMENT
        } else {
            xsens::mid::GOTO_CONFIG
        };
        if let Some(frame) = MtFrame::new(mid, &[]) {
            let mut wire = [0; xsens::MAX_FRAME];
            let n = frame.encode(&mut wire);
            self.host_sends_imu(&wire[..n]);
        }
    }

    /// The host sends `bytes` to the MTi, which acts on GoToMeasurement and GoToConfig and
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

    /// Starts (or stops) recording every line's bytes.
    pub fn set_capture(&mut self, on: bool) {
        self.capture = on.then(|| core::array::from_fn(|_| Vec::new()));
    }

    /// The bytes recorded per line (0-5 FTS, 6 IMU).
    pub fn captured(&self) -> Option<&[Vec<u8>; FTS_LINES + 1]> {
        self.capture.as_ref()
    }

    /// The host's MTData decoder counters.
    pub fn imu_stats(&self) -> crate::io::xsens::MtStats {
        self.imu.stats()
    }

    /// The host's decoder counters of FTS line `k`.
    pub fn fts_stats(&self, k: usize) -> Option<crate::io::lorenz::LorenzStats> {
        self.decoders.get(k).map(LorenzDecoder::stats)
    }

    /// One control period of `period_s`: every amplifier streams its packets, the MTi one
    /// MTData; the host decodes them. Returns the strains and IMU values the host now has
    /// (`None` before the first packet of every line).
    pub fn cycle(&mut self, period_s: f64, r: &SensorReadings) -> Option<HostSerial> {
        self.owed += period_s * SOSM_RATE_HZ;
        let packets = libm::floor(self.owed + 1e-9) as usize;
        self.owed -= packets as f64;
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
            self.receive_fts(k, &bytes);
        }
        self.imu_owed += period_s * IMU_RATE_HZ;
        let mut imu = core::mem::take(&mut self.answers[FTS_LINES]);
        while self.imu_owed >= 1.0 - 1e-9 {
            self.imu_owed -= 1.0;
            if self.measuring {
                imu.extend(self.imu_frame(r));
            }
        }
        self.receive_imu(&imu);
        let strain = self.host_strain()?;
        Some(HostSerial {
            fts_strain: strain,
            imu: self.imu_latest,
        })
    }

    fn receive_fts(&mut self, k: usize, bytes: &[u8]) {
        self.cycle_bytes[k] = bytes.len();
        if let Some(c) = &mut self.capture {
            c[k].extend_from_slice(bytes);
        }
        let latest = &mut self.latest[k];
        self.decoders[k].feed(bytes, |e| {
            if let LorenzEvent::Sosm(p) = e {
                *latest = Some((p.a, p.b.unwrap_or(0)));
            }
        });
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

    fn receive_imu(&mut self, bytes: &[u8]) {
        self.cycle_bytes[FTS_LINES] = bytes.len();
        if let Some(c) = &mut self.capture {
            c[FTS_LINES].extend_from_slice(bytes);
        }
        let latest = &mut self.imu_latest;
        self.imu.feed(bytes, |e| {
            if let MtEvent::Frame(v) = e
                && v.mid == xsens::mid::MT_DATA
                && let Ok(d) = xsens::parse_mtdata(v.data, IMU_MODE, IMU_SETTINGS)
            {
                *latest = Some(d);
            }
        });
    }

    /// The strains the host decoded [um/m], once every line has delivered.
    fn host_strain(&self) -> Option<[[f64; 6]; 2]> {
        let mut s = [[0.0; 6]; 2];
        for k in 0..FTS_LINES {
            let (a, b) = self.latest[k]?;
            let (foot, ch) = line_channels(k);
            s[foot][ch[0]] = f64::from(a) * UM_M_PER_COUNT;
            s[foot][ch[1]] = f64::from(b) * UM_M_PER_COUNT;
        }
        Some(s)
    }

    /// The share of each line's capacity used in the last cycle of `period_s`.
    pub fn line_load(&self, period_s: f64) -> [f64; FTS_LINES + 1] {
        let capacity = BAUD / 10.0 * period_s;
        self.cycle_bytes.map(|b| b as f64 / capacity)
    }
}

/// What the host has from the serial lines after a cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HostSerial {
    /// Strain signals of the right and left FTS [um/m], as decoded.
    pub fts_strain: [[f64; 6]; 2],
    /// The newest MTData.
    pub imu: Option<MtData>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_strains_come_back_through_sosm_to_the_count() {
        let mut s = SerialDevices::new();
        let mut r = SensorReadings::default();
        r.fts_strain[0] = [100.0, -3.0, 49_000.0, 0.9, -70_000.0, 1.1];
        r.fts_strain[1] = [2.0, 4.0, 6.0, 8.0, 10.0, 1023.0];
        r.imu_euler_deg = [1.5, -2.0, 30.0];
        let got = s.cycle(0.004, &r).expect("every line delivered");
        assert!(got.imu.is_none(), "100 Hz: no MTData in the first 4 ms");
        let got = (0..2).fold(got, |_, _| s.cycle(0.004, &r).unwrap());
        assert_eq!(
            s.cycle_bytes[FTS_LINES], 43,
            "an MTData frame in the third period"
        );
        // 1250 Hz at 250 Hz: five packets of 5 bytes a line (more where 0x02 doubles).
        assert!(
            s.cycle_bytes[..FTS_LINES].iter().all(|b| *b >= 25),
            "{:?}",
            s.cycle_bytes
        );
        assert_eq!(got.fts_strain[0][0], 100.0);
        assert_eq!(got.fts_strain[0][1], -4.0, "rounded to the 2 um/m count");
        assert_eq!(got.fts_strain[0][2], 49_000.0);
        assert_eq!(
            got.fts_strain[0][4],
            f64::from(i16::MIN) * UM_M_PER_COUNT,
            "saturates"
        );
        assert_eq!(got.fts_strain[1], [2.0, 4.0, 6.0, 8.0, 10.0, 1024.0]);
        let imu = got.imu.expect("MTData decoded");
        assert_eq!(
            imu.orientation,
            Some(Orientation::Euler {
                roll_deg: 1.5,
                pitch_deg: -2.0,
                yaw_deg: 30.0
            })
        );
        for k in 0..FTS_LINES {
            let st = s.fts_stats(k).unwrap();
            assert_eq!((st.packets, st.errors), (15, 0), "line {k}");
        }
        // At 115 200 baud five packets use at most 70 % of a 4 ms period (doubled 0x02 bytes
        // included), an MTData frame 93 %.
        let load = s.line_load(0.004);
        assert!(load[..FTS_LINES].iter().all(|l| *l < 0.7), "{load:?}");
    }

    #[test]
    fn the_devices_start_and_stop_on_their_telegrams() {
        let mut s = SerialDevices::idle();
        let mut r = SensorReadings::default();
        r.fts_strain[0][0] = 100.0;
        assert!(s.cycle(0.004, &r).is_none(), "idle lines deliver nothing");
        assert_eq!(s.cycle_bytes, [0; FTS_LINES + 1]);
        s.start_fts_streaming();
        s.set_imu_measuring(true);
        assert!(s.fts_streaming() && s.imu_measuring());
        let got = (0..3)
            .fold(None, |_, _| s.cycle(0.004, &r))
            .expect("streams decoded");
        assert_eq!(got.fts_strain[0][0], 100.0);
        assert!(got.imu.is_some(), "MTData after GoToMeasurement");
        for k in 0..FTS_LINES {
            let st = s.fts_stats(k).unwrap();
            // The host's own request and the amplifier's ACK, then the packets.
            assert_eq!(st.telegrams, 2, "line {k}");
            assert_eq!((st.packets, st.errors), (15, 0), "line {k}");
        }
        s.stop_fts_streaming();
        s.set_imu_measuring(false);
        assert!(!s.fts_streaming() && !s.imu_measuring());
        s.cycle(0.004, &r);
        assert!(
            s.cycle_bytes[..FTS_LINES].iter().all(|b| *b == 0),
            "{:?}",
            s.cycle_bytes
        );
        assert!(s.cycle_bytes[FTS_LINES] > 0, "the GoToConfig acknowledge");
        s.cycle(0.004, &r);
        assert_eq!(s.cycle_bytes, [0; FTS_LINES + 1]);
        // And again: a stream restarts on a new request.
        s.start_fts_streaming();
        s.cycle(0.004, &r);
        assert!(s.fts_streaming() && s.cycle_bytes[0] >= 25);
    }

    #[test]
    fn rates_that_do_not_divide_stream_the_right_number_of_packets() {
        let mut s = SerialDevices::new();
        let r = SensorReadings::default();
        for _ in 0..400 {
            s.cycle(1.0 / 400.0, &r);
        }
        // One second at 400 Hz: 1250 packets a line.
        assert_eq!(s.fts_stats(0).unwrap().packets, 1250);
    }
}
