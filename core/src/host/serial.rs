//! The on-board computer's side of the serial lines (Section 4.3.1): it decodes the six SOSM
//! streams and the MTi's MTData with the codecs of [`crate::io::lorenz`] and
//! [`crate::io::xsens`], keeps the newest packet of each line, and encodes the operator's
//! commands to the devices (GotoSpecialMode and the stop byte, GoToMeasurement and
//! GoToConfig). The devices are [`crate::rig::serial::SerialDevices`].

use crate::io::lorenz::{self, LorenzDecoder, LorenzEvent, LorenzStats, Telegram};
use crate::io::xsens::{self, MtData, MtDecoder, MtEvent, MtFrame, MtStats};
use crate::rig::serial::{
    AMPLIFIER_ADDRESS, FTS_LINES, IMU_MODE, IMU_SETTINGS, SOSM_RATE_HZ, SerialBytes,
    UM_M_PER_COUNT, line_channels,
};
use alloc::vec::Vec;

/// What the host has from the serial lines after a period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SerialReadings {
    /// Strain signals of the right and left FTS [um/m], as decoded.
    pub fts_strain: [[f64; 6]; 2],
    /// The newest MTData.
    pub imu: Option<MtData>,
}

/// The host's decoders of the serial lines.
#[derive(Clone)]
pub struct SerialHost {
    decoders: [LorenzDecoder; FTS_LINES],
    latest: [Option<(i16, i16)>; FTS_LINES],
    imu: MtDecoder,
    imu_latest: Option<MtData>,
}

impl core::fmt::Debug for SerialHost {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SerialHost")
            .field("latest", &self.latest)
            .finish_non_exhaustive()
    }
}

impl Default for SerialHost {
    fn default() -> Self {
        Self::streaming()
    }
}

impl SerialHost {
    /// Decoders of streams already running (the devices' [`SerialDevices::new`]).
    ///
    /// [`SerialDevices::new`]: crate::rig::serial::SerialDevices::new
    pub fn streaming() -> Self {
        Self {
            decoders: core::array::from_fn(|_| LorenzDecoder::streaming(2)),
            ..Self::idle()
        }
    }

    /// Decoders waiting for telegrams (devices powered up idle).
    pub fn idle() -> Self {
        Self {
            decoders: core::array::from_fn(|_| LorenzDecoder::new()),
            latest: [None; FTS_LINES],
            imu: MtDecoder::new(),
            imu_latest: None,
        }
    }

    /// The operator's "start FTS streaming": the GotoSpecialMode for SOSM mode #3 at 1250 Hz,
    /// both channels, to send on every line. Each line's decoder notes the request, so that the
    /// amplifier's ACK starts its stream.
    pub fn start_fts_streaming(&mut self) -> Vec<u8> {
        let request = Telegram::start_streaming(AMPLIFIER_ADDRESS, SOSM_RATE_HZ as u32)
            .expect("1250 Hz is an SOSM rate (5000 / 1250 = 4)");
        let mut wire = [0; lorenz::MAX_WIRE_LEN];
        let n = request.encode(&mut wire);
        for d in &mut self.decoders {
            d.feed(&wire[..n], |_| {});
        }
        wire[..n].to_vec()
    }

    /// The operator's "stop FTS streaming": the lone 0x02 to send on every line; the decoders
    /// start afresh in telegram mode.
    pub fn stop_fts_streaming(&mut self) -> Vec<u8> {
        self.decoders = core::array::from_fn(|_| LorenzDecoder::new());
        alloc::vec![lorenz::STX]
    }

    /// The operator's "IMU setup" (GoToMeasurement) or "IMU stop" (GoToConfig), to send.
    pub fn imu_command(&self, measure: bool) -> Vec<u8> {
        let mid = if measure {
            xsens::mid::GOTO_MEASUREMENT
        } else {
            xsens::mid::GOTO_CONFIG
        };
        let Some(frame) = MtFrame::new(mid, &[]) else {
            return Vec::new();
        };
        let mut wire = [0; xsens::MAX_FRAME];
        let n = frame.encode(&mut wire);
        wire[..n].to_vec()
    }

    /// Decodes one period's bytes; the strains and IMU values the host now has (`None`
    /// before the first packet of every line).
    pub fn receive(&mut self, bytes: &SerialBytes) -> Option<SerialReadings> {
        for k in 0..FTS_LINES {
            let latest = &mut self.latest[k];
            self.decoders[k].feed(&bytes[k], |e| {
                if let LorenzEvent::Sosm(p) = e {
                    *latest = Some((p.a, p.b.unwrap_or(0)));
                }
            });
        }
        let latest = &mut self.imu_latest;
        self.imu.feed(&bytes[FTS_LINES], |e| {
            if let MtEvent::Frame(v) = e
                && v.mid == xsens::mid::MT_DATA
                && let Ok(d) = xsens::parse_mtdata(v.data, IMU_MODE, IMU_SETTINGS)
            {
                *latest = Some(d);
            }
        });
        Some(SerialReadings {
            fts_strain: self.strain()?,
            imu: self.imu_latest,
        })
    }

    /// The strains decoded [um/m], once every line has delivered.
    fn strain(&self) -> Option<[[f64; 6]; 2]> {
        let mut s = [[0.0; 6]; 2];
        for k in 0..FTS_LINES {
            let (a, b) = self.latest[k]?;
            let (foot, ch) = line_channels(k);
            s[foot][ch[0]] = f64::from(a) * UM_M_PER_COUNT;
            s[foot][ch[1]] = f64::from(b) * UM_M_PER_COUNT;
        }
        Some(s)
    }

    /// The MTData decoder's counters.
    pub fn imu_stats(&self) -> MtStats {
        self.imu.stats()
    }

    /// The decoder counters of FTS line `k`.
    pub fn fts_stats(&self, k: usize) -> Option<LorenzStats> {
        self.decoders.get(k).map(LorenzDecoder::stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::xsens::Orientation;
    use crate::readings::SensorReadings;
    use crate::rig::serial::SerialDevices;

    /// One period through the lines: the devices transmit, the host decodes.
    fn period(
        dev: &mut SerialDevices,
        host: &mut SerialHost,
        r: &SensorReadings,
    ) -> Option<SerialReadings> {
        host.receive(&dev.transmit(0.004, r))
    }

    #[test]
    fn the_strains_come_back_through_sosm_to_the_count() {
        let (mut dev, mut host) = (SerialDevices::new(), SerialHost::streaming());
        let mut r = SensorReadings::default();
        r.fts_strain[0] = [100.0, -3.0, 49_000.0, 0.9, -70_000.0, 1.1];
        r.fts_strain[1] = [2.0, 4.0, 6.0, 8.0, 10.0, 1023.0];
        r.imu_euler_deg = [1.5, -2.0, 30.0];
        let got = period(&mut dev, &mut host, &r).expect("every line delivered");
        assert!(got.imu.is_none(), "100 Hz: no MTData in the first 4 ms");
        let got = (0..2).fold(got, |_, _| period(&mut dev, &mut host, &r).unwrap());
        assert_eq!(
            dev.cycle_bytes[FTS_LINES], 43,
            "an MTData frame in the third period"
        );
        // 1250 Hz at 250 Hz: five packets of 5 bytes a line (more where 0x02 doubles).
        assert!(
            dev.cycle_bytes[..FTS_LINES].iter().all(|b| *b >= 25),
            "{:?}",
            dev.cycle_bytes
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
            let st = host.fts_stats(k).unwrap();
            assert_eq!((st.packets, st.errors), (15, 0), "line {k}");
        }
        // At 115 200 baud five packets use at most 70 % of a 4 ms period (doubled 0x02 bytes
        // included), an MTData frame 93 %.
        let load = dev.line_load(0.004);
        assert!(load[..FTS_LINES].iter().all(|l| *l < 0.7), "{load:?}");
    }

    #[test]
    fn rates_that_do_not_divide_stream_the_right_number_of_packets() {
        let (mut dev, mut host) = (SerialDevices::new(), SerialHost::streaming());
        let r = SensorReadings::default();
        for _ in 0..400 {
            host.receive(&dev.transmit(1.0 / 400.0, &r));
        }
        // One second at 400 Hz: 1250 packets a line.
        assert_eq!(host.fts_stats(0).unwrap().packets, 1250);
    }

    #[test]
    fn the_devices_start_and_stop_on_the_hosts_telegrams() {
        let (mut dev, mut host) = (SerialDevices::idle(), SerialHost::idle());
        let mut r = SensorReadings::default();
        r.fts_strain[0][0] = 100.0;
        assert!(
            period(&mut dev, &mut host, &r).is_none(),
            "idle lines deliver nothing"
        );
        assert_eq!(dev.cycle_bytes, [0; FTS_LINES + 1]);
        let request = host.start_fts_streaming();
        for k in 0..FTS_LINES {
            dev.host_sends_fts(k, &request);
        }
        dev.host_sends_imu(&host.imu_command(true));
        assert!(dev.fts_streaming() && dev.imu_measuring());
        let got = (0..3)
            .fold(None, |_, _| period(&mut dev, &mut host, &r))
            .expect("streams decoded");
        assert_eq!(got.fts_strain[0][0], 100.0);
        assert!(got.imu.is_some(), "MTData after GoToMeasurement");
        for k in 0..FTS_LINES {
            let st = host.fts_stats(k).unwrap();
            // The host's own request and the amplifier's ACK, then the packets.
            assert_eq!(st.telegrams, 2, "line {k}");
            assert_eq!((st.packets, st.errors), (15, 0), "line {k}");
        }
        let stop = host.stop_fts_streaming();
        for k in 0..FTS_LINES {
            dev.host_sends_fts(k, &stop);
        }
        dev.host_sends_imu(&host.imu_command(false));
        assert!(!dev.fts_streaming() && !dev.imu_measuring());
        period(&mut dev, &mut host, &r);
        assert!(
            dev.cycle_bytes[..FTS_LINES].iter().all(|b| *b == 0),
            "{:?}",
            dev.cycle_bytes
        );
        assert!(dev.cycle_bytes[FTS_LINES] > 0, "the GoToConfig acknowledge");
        period(&mut dev, &mut host, &r);
        assert_eq!(dev.cycle_bytes, [0; FTS_LINES + 1]);
        // And again: a stream restarts on a new request.
        let request = host.start_fts_streaming();
        for k in 0..FTS_LINES {
            dev.host_sends_fts(k, &request);
        }
        period(&mut dev, &mut host, &r);
        assert!(dev.fts_streaming() && dev.cycle_bytes[0] >= 25);
    }
}
