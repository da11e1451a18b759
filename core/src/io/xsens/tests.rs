use super::*;
use crate::test_rng::Lcg;
use alloc::vec::Vec;

fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

fn wire(mid: u8, data: &[u8]) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = MtFrame::new(mid, data).unwrap().encode(&mut buf);
    buf[..n].to_vec()
}

/// Owned events, for comparisons (tests only: boxing is not worth it here).
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
enum Ev {
    Frame(MtFrame),
    Error(MtError),
}

fn owned(e: MtEvent<'_>) -> Ev {
    match e {
        MtEvent::Frame(v) => Ev::Frame(v.to_frame()),
        MtEvent::Error(x) => Ev::Error(x),
    }
}

fn decode_all(bytes: &[u8]) -> (Vec<Ev>, MtStats) {
    let mut d = MtDecoder::new();
    let mut ev = Vec::new();
    d.feed(bytes, |e| ev.push(owned(e)));
    (ev, d.stats())
}

#[test]
fn reference_vectors_of_protocols_md_3_7() {
    let cases: [(u8, &[u8], &str); 13] = [
        (mid::GOTO_CONFIG, &[], "FA FF 30 00 D1"),
        (0x31, &[], "FA FF 31 00 D0"),
        (mid::GOTO_MEASUREMENT, &[], "FA FF 10 00 F1"),
        (mid::REQ_DID, &[], "FA FF 00 00 01"),
        (mid::SET_OUTPUT_MODE, &[], "FA FF D0 00 31"),
        (mid::WAKE_UP_ACK, &[], "FA FF 3F 00 C2"),
        (mid::REQ_DATA, &[], "FA FF 34 00 CD"),
        (mid::SET_OUTPUT_MODE, &[0x00, 0x04], "FA FF D0 02 00 04 2B"),
        (mid::SET_OUTPUT_MODE, &[0x00, 0x06], "FA FF D0 02 00 06 29"),
        (
            mid::SET_OUTPUT_SETTINGS,
            &[0, 0, 0, 5],
            "FA FF D2 04 00 00 00 05 26",
        ),
        (
            mid::SET_OUTPUT_SETTINGS,
            &[0, 0, 0, 4],
            "FA FF D2 04 00 00 00 04 27",
        ),
        (mid::SET_PERIOD, &[0x04, 0x80], "FA FF 04 02 04 80 77"),
        (mid::SET_PERIOD, &[0x01, 0xCC], "FA FF 04 02 01 CC 2E"),
    ];
    for (m, data, bytes) in cases {
        assert_eq!(wire(m, data), hex(bytes));
        let (ev, _) = decode_all(&hex(bytes));
        assert_eq!(ev, [Ev::Frame(MtFrame::new(m, data).unwrap())]);
    }
    assert_eq!(
        wire(mid::SET_PERIOD, &225u16.to_be_bytes()),
        hex("FA FF 04 02 00 E1 1A")
    );
    assert_eq!(period_for_rate(100.0), Some(1152));
    assert_eq!(period_for_rate(512.0), Some(225));
    assert_eq!(
        period_for_rate(250.0),
        Some(461),
        "250 Hz has no integer period; 460.8 rounds to 461"
    );
    assert_eq!(period_for_rate(1000.0), None);
}

#[test]
fn mtdata_euler_and_counter() {
    let bytes = hex("FA FF 32 0E 3F C0 00 00 C0 10 00 00 42 B4 00 00 12 34 B6");
    let (ev, _) = decode_all(&bytes);
    let Ev::Frame(f) = &ev[0] else {
        panic!("{ev:?}")
    };
    let d = parse_mtdata(f.data(), 0x0004, 0x0000_0005).unwrap();
    assert_eq!(
        d.orientation,
        Some(Orientation::Euler {
            roll_deg: 1.5,
            pitch_deg: -2.25,
            yaw_deg: 90.0
        })
    );
    assert_eq!(d.sample_counter, Some(0x1234));
    let mut buf = [0u8; MAX_DATA];
    let n = encode_mtdata(&d, 0x0004, 5, &mut buf).unwrap();
    assert_eq!(wire(mid::MT_DATA, &buf[..n]), bytes);
    assert_eq!(
        parse_mtdata(f.data(), 0x0004, 0x0000_0004),
        Err(MtDataError::Length {
            expected: 12,
            got: 14
        })
    );
    assert_eq!(
        mtdata_len(0x0006, 0x05),
        Ok(50),
        "calibrated + Euler + counter"
    );
    assert_eq!(mtdata_len(0x4000, 0), Err(MtDataError::Unsupported));
}

#[test]
fn extended_length_frames() {
    let data = alloc::vec![0u8; 300];
    let w = wire(mid::MT_DATA, &data);
    assert_eq!(w.len(), 307);
    assert_eq!(&w[..6], &hex("FA FF 32 FF 01 2C")[..]);
    assert_eq!(*w.last().unwrap(), 0xA3);
    let (ev, _) = decode_all(&w);
    assert!(matches!(&ev[..], [Ev::Frame(f)] if f.data().len() == 300));
    // An extended length out of range is an error, then the decoder goes on.
    let mut bad = hex("FA FF 32 FF 09 00");
    bad.extend(wire(mid::GOTO_CONFIG, &[]));
    let (ev, _) = decode_all(&bad);
    assert_eq!(ev[0], Ev::Error(MtError::Length(0x0900)));
    assert!(matches!(ev.last().unwrap(), Ev::Frame(f) if f.mid == mid::GOTO_CONFIG));
}

#[test]
fn garbage_checksums_and_frames_inside_bad_candidates() {
    let good = wire(mid::GOTO_MEASUREMENT, &[]);
    let mut bytes = hex("00 11 FA 22");
    bytes.extend(&good);
    let (ev, _) = decode_all(&bytes);
    assert_eq!(ev[0], Ev::Error(MtError::Garbage { skipped: 4 }));
    assert!(matches!(&ev[1], Ev::Frame(f) if f.mid == mid::GOTO_MEASUREMENT));
    // A corrupted frame whose LEN swallows a good frame: the good one is still found.
    let mut bytes = hex("FA FF 32 0A 01 02");
    bytes.extend(&good);
    bytes.extend(hex("00 00 00 00 00"));
    let (ev, stats) = decode_all(&bytes);
    assert!(
        ev.iter()
            .any(|e| matches!(e, Ev::Error(MtError::Checksum { mid: 0x32 })))
    );
    assert!(
        ev.iter()
            .any(|e| matches!(e, Ev::Frame(f) if f.mid == mid::GOTO_MEASUREMENT)),
        "{ev:?}"
    );
    assert!(stats.resyncs >= 1);
}

#[test]
fn chunking_and_random_round_trips() {
    let mut rng = Lcg(8);
    let mut stream = Vec::new();
    let mut sent = Vec::new();
    for k in 0..500u32 {
        let d = MtData {
            orientation: Some(Orientation::Euler {
                roll_deg: (rng.next_f64() * 360.0 - 180.0) as f32,
                pitch_deg: (rng.next_f64() * 180.0 - 90.0) as f32,
                yaw_deg: (rng.next_f64() * 360.0 - 180.0) as f32,
            }),
            sample_counter: Some(k as u16),
            ..Default::default()
        };
        let mut buf = [0u8; MAX_DATA];
        let n = encode_mtdata(&d, 0x0004, 5, &mut buf).unwrap();
        stream.extend(wire(mid::MT_DATA, &buf[..n]));
        sent.push(d);
    }
    let (whole, _) = decode_all(&stream);
    let parsed: Vec<MtData> = whole
        .iter()
        .map(|e| match e {
            Ev::Frame(f) => parse_mtdata(f.data(), 0x0004, 5).unwrap(),
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(parsed, sent);
    for _ in 0..10 {
        let mut d = MtDecoder::new();
        let mut ev = Vec::new();
        let mut i = 0;
        while i < stream.len() {
            let n = 1 + (rng.next_f64() * 64.0) as usize;
            let end = (i + n).min(stream.len());
            d.feed(&stream[i..end], |e| ev.push(owned(e)));
            i = end;
        }
        assert_eq!(ev, whole);
    }
    // Full calibrated + quaternion + aux + status + counter, fixed 12.20.
    let d = MtData {
        temperature: Some(21.5),
        acc: Some([0.5, -9.75, 0.125]),
        gyr: Some([0.0, 0.25, -0.5]),
        mag: Some([1.0, 0.0, -1.0]),
        orientation: Some(Orientation::Quaternion([1.0, 0.0, 0.0, 0.0])),
        aux: [Some(100), Some(65535)],
        status: Some(3),
        sample_counter: Some(9),
    };
    let mut buf = [0u8; MAX_DATA];
    for settings in [0x01, 0x101] {
        let n = encode_mtdata(&d, 0x080F, settings, &mut buf).unwrap();
        assert_eq!(parse_mtdata(&buf[..n], 0x080F, settings).unwrap(), d);
    }
}

#[test]
fn random_bytes_never_panic() {
    let mut rng = Lcg(4321);
    let mut buf = alloc::vec![0u8; 8192];
    for _ in 0..50 {
        for b in buf.iter_mut() {
            *b = match (rng.next_f64() * 10.0) as u8 {
                0 => PREAMBLE,
                1 => MASTER_BID,
                _ => (rng.next_f64() * 256.0) as u8,
            };
        }
        let mut d = MtDecoder::new();
        let mut n = 0;
        d.feed(&buf, |e| {
            if let MtEvent::Frame(f) = e {
                let _ = parse_mtdata(f.data, 0x0004, 5);
            }
            n += 1;
        });
        assert!(n <= buf.len());
    }
}
