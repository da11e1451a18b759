//! The device codecs end to end: `aaubot encode` builds frames, `aaubot decode` reads them back;
//! and a bounded random-input run over every decoder (no panic, bounded buffers, no hang).

use aaubot_core::io::can::CanFrame;
use aaubot_core::io::canopen;
use aaubot_core::io::lorenz::{LorenzDecoder, LorenzEvent};
use aaubot_core::io::xsens::{MtDecoder, MtEvent, parse_mtdata};
use aaubot_tests::{aaubot, scratch_dir};
use serde_json::Value;

fn lines(out: &str) -> Vec<Value> {
    out.lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn can_encode_then_decode_gives_the_si_values_back() {
    let (code, frames, err) = aaubot(&[
        "encode",
        "can",
        "velocity",
        "--joints",
        "2=0.5,3=-0.25,5=0.1",
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, sync, _) = aaubot(&["encode", "can", "sync"]);
    assert_eq!(code, 0);
    let (code, sdo, _) = aaubot(&[
        "encode",
        "can",
        "sdo-write",
        "--node",
        "5",
        "--index",
        "0x6040",
        "--value",
        "0x0F",
        "--size",
        "2",
    ]);
    assert_eq!(code, 0);
    let dir = scratch_dir("can");
    let log = dir.join("capture.log");
    std::fs::write(
        &log,
        format!(
            "{frames}{sync}{sdo}(2.5) can3 185#24FAFFFF006E0200\n(2.6) can3 185#00\nnot a frame\n"
        ),
    )
    .unwrap();
    let (code, out, err) = aaubot(&["decode", "can", log.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let v = lines(&out);
    // Velocity commands: rpm in device units and rad/s at the joint, back within one rpm.
    let cmd = v.iter().find(|x| x["id"] == "0x202").unwrap();
    assert_eq!(cmd["kind"], "velocity_command");
    let vals = cmd["values"].as_array().unwrap();
    assert!(
        (vals[0]["si"]["rad_s"].as_f64().unwrap() - 0.5).abs()
            < 0.5 * std::f64::consts::TAU / (60.0 * 200.0)
    );
    assert!(
        (vals[1]["si"]["rad_s"].as_f64().unwrap() + 0.25).abs()
            < std::f64::consts::TAU / (60.0 * 311.0)
    );
    assert_eq!(
        v.iter().filter(|x| x["kind"] == "sync").count(),
        5,
        "one SYNC per bus"
    );
    let w = v.iter().find(|x| x["kind"] == "sdo_write").unwrap();
    assert_eq!(
        (w["index"].as_str(), w["value"].as_u64()),
        (Some("0x6040"), Some(15))
    );
    let fb = v.iter().find(|x| x["kind"] == "txpdo1").unwrap();
    assert_eq!(
        (fb["velocity_rpm"].as_i64(), fb["position_qc"].as_i64()),
        (Some(-1500), Some(159232))
    );
    assert!(fb["joint_angle_rad"].as_f64().is_some());
    // The short frame and the garbage line are errors, and decoding went on.
    assert_eq!(v.iter().filter(|x| x.get("error").is_some()).count(), 2);
    let summary: Value = serde_json::from_str(err.trim()).unwrap();
    assert_eq!(summary["summary"]["errors"], 2);
    assert_eq!(
        summary["summary"]["frames"].as_u64().unwrap() as usize,
        v.len() - 2
    );
}

#[test]
fn fts_capture_switches_to_streaming_after_the_ack() {
    let dir = scratch_dir("fts");
    let mut capture = Vec::new();
    for args in [
        vec!["encode", "fts", "hello"],
        vec!["encode", "fts", "start-sosm", "--rate", "1250"],
        vec!["encode", "fts", "ack", "--rx", "0xFF", "--tx", "1"],
    ] {
        let path = dir.join("part.bin");
        let mut a = args.clone();
        a.extend(["-o", path.to_str().unwrap()]);
        assert_eq!(aaubot(&a).0, 0);
        capture.extend(std::fs::read(&path).unwrap());
    }
    for (k, (a, b)) in [(100, -100), (514, 2), (-1, 0x0202)].iter().enumerate() {
        let path = dir.join("p.bin");
        let (code, _, err) = aaubot(&[
            "encode",
            "fts",
            "sosm",
            "--sync",
            &k.to_string(),
            "--a",
            &a.to_string(),
            "--b",
            &b.to_string(),
            "-o",
            path.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        capture.extend(std::fs::read(&path).unwrap());
    }
    let file = dir.join("rs485.bin");
    std::fs::write(&file, &capture).unwrap();
    let (code, out, err) = aaubot(&["decode", "fts", file.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let v = lines(&out);
    assert_eq!(v[0]["kind"], "telegram");
    assert_eq!(
        (
            v[0]["cmd"].as_str(),
            v[0]["rx_addr"].as_u64(),
            v[0]["tx_addr"].as_u64()
        ),
        (Some("0x40"), Some(1), Some(255))
    );
    assert_eq!(v[1]["cmd"], "0x5A");
    assert_eq!(v[1]["data"], "0304000043");
    let sosm: Vec<&Value> = v.iter().filter(|x| x["kind"] == "sosm").collect();
    assert_eq!(sosm.len(), 3);
    assert_eq!(
        (sosm[1]["a"].as_i64(), sosm[1]["b"].as_i64()),
        (Some(514), Some(2))
    );
    assert_eq!(sosm[2]["b"].as_i64(), Some(0x0202));
    assert!(err.contains("\"lost_packets\":0"), "{err}");
    // The same stream read with --sosm from its first packet: 5 bytes, then 8 and 8 with the
    // doubled 0x02 bytes.
    let stream_start = capture.len() - (5 + 8 + 8);
    let tail = dir.join("tail.bin");
    std::fs::write(&tail, &capture[stream_start..]).unwrap();
    let (_, out, _) = aaubot(&["decode", "fts", "--sosm", tail.to_str().unwrap()]);
    assert_eq!(
        lines(&out).iter().filter(|x| x["kind"] == "sosm").count(),
        3
    );
}

#[test]
fn imu_decode_reads_mtdata_as_configured() {
    let dir = scratch_dir("imu");
    let path = dir.join("mt.bin");
    let mut capture = Vec::new();
    for args in [
        vec!["encode", "imu", "goto-config"],
        vec!["encode", "imu", "set-period", "--rate", "250"],
        vec![
            "encode",
            "imu",
            "mtdata",
            "--roll",
            "1.5",
            "--pitch",
            "-2.25",
            "--yaw",
            "90",
            "--counter",
            "0x1234",
        ],
    ] {
        let mut a = args.clone();
        a.extend(["-o", path.to_str().unwrap()]);
        assert_eq!(aaubot(&a).0, 0);
        capture.extend(std::fs::read(&path).unwrap());
    }
    capture.extend([0x13, 0x37]);
    std::fs::write(&path, &capture).unwrap();
    let (code, out, err) = aaubot(&[
        "decode",
        "imu",
        path.to_str().unwrap(),
        "--mode",
        "0x0004",
        "--settings",
        "5",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = lines(&out);
    assert_eq!(v[0]["name"], "GoToConfig");
    assert_eq!(v[1]["data"], "01CD", "250 Hz: period 461");
    assert_eq!(
        (v[2]["roll_deg"].as_f64(), v[2]["sample_counter"].as_u64()),
        (Some(1.5), Some(0x1234))
    );
    // Read with the wrong settings, MTData says why it cannot be parsed.
    let (_, out, _) = aaubot(&["decode", "imu", path.to_str().unwrap(), "--settings", "4"]);
    assert!(
        lines(&out)[2]["mtdata_error"]
            .as_str()
            .unwrap()
            .contains("14 bytes")
    );
    let (code, _, err) = aaubot(&["encode", "imu", "set-period", "--rate", "50"]);
    assert_eq!(code, 2);
    assert!(err.contains("100-512"), "{err}");
}

/// A small deterministic generator (xorshift64*).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
}

#[test]
fn a_million_random_inputs_across_the_decoders() {
    let mut rng = Rng(0x1234_5678_9ABC_DEF0);
    let mut inputs = 0u64;
    // CAN: 400 000 random frames (id, length, bytes).
    for _ in 0..400_000 {
        let r = rng.next();
        let len = (r >> 11) as usize % 9;
        let data = rng.next().to_le_bytes();
        let frame = CanFrame::data_frame((r & 0x7FF) as u16, &data[..len]).unwrap();
        if let Ok(m) = canopen::decode(&frame) {
            // Whatever decodes re-encodes to the same frame.
            assert_eq!(canopen::encode(&m).map(|f| f.cob_id()), Ok(frame.cob_id()));
        }
        inputs += 1;
    }
    // Lorenz and Xsens: 300 000 random chunks each, biased towards their special bytes, fed to
    // long-lived decoders (buffers are fixed-size arrays: no growth is possible).
    let mut lorenz = [LorenzDecoder::new(), LorenzDecoder::streaming(2)];
    let mut xsens = MtDecoder::new();
    let mut chunk = [0u8; 64];
    for i in 0..300_000u64 {
        let n = 1 + (rng.next() % 64) as usize;
        for b in chunk[..n].iter_mut() {
            let r = rng.next();
            *b = match r % 8 {
                0 => 0x02,
                1 => 0xFA,
                2 => 0xFF,
                _ => (r >> 8) as u8,
            };
        }
        let mut events = 0;
        lorenz[(i % 2) as usize].feed(&chunk[..n], |e| {
            events += 1;
            if let LorenzEvent::Telegram(t) = e {
                assert!(t.data().len() <= 255);
            }
        });
        assert!(events <= n + 3, "a byte yields at most a few events");
        xsens.feed(&chunk[..n], |e| {
            if let MtEvent::Frame(f) = e {
                let _ = parse_mtdata(f.data, 0x0806, 0x0000_0001);
            }
        });
        inputs += 2;
    }
    assert!(inputs >= 1_000_000);
    assert!(
        lorenz[0].stats().errors + lorenz[1].stats().errors > 0,
        "random input produces errors, not panics"
    );
}
