use super::*;
use crate::test_rng::Lcg;
use alloc::vec::Vec;

fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

fn wire(t: &Telegram) -> Vec<u8> {
    let mut buf = [0u8; MAX_WIRE_LEN];
    let n = t.encode(&mut buf);
    buf[..n].to_vec()
}

fn decode_all(d: &mut LorenzDecoder, bytes: &[u8]) -> Vec<LorenzEvent> {
    let mut out = Vec::new();
    d.feed(bytes, |e| out.push(e));
    out
}

#[test]
fn reference_vectors_of_protocols_md_4_3() {
    let t = |c, rx, tx, data: &[u8]| Telegram::new(c, rx, tx, data).unwrap();
    let cases = [
        (t(0x40, 0x01, 0xFF, &[]), "02 40 01 FF 00 40 02 02"),
        (t(0x41, 0x01, 0xFF, &[]), "02 41 01 FF 00 41 06"),
        (t(0x43, 0x01, 0xFF, &[]), "02 43 01 FF 00 43 0E"),
        (t(0x44, 0x01, 0xFF, &[0x00]), "02 44 01 FF 01 00 45 58"),
        (t(0x44, 0x01, 0xFF, &[0x02]), "02 44 01 FF 01 02 02 47 5A"),
        (t(0x40, 0x02, 0xFF, &[]), "02 40 02 02 FF 00 41 05"),
        (
            Telegram::start_streaming(0x01, 1250).unwrap(),
            "02 5A 01 FF 05 03 04 00 00 43 A9 AE",
        ),
        (
            Telegram::start_streaming(0x01, 2500).unwrap(),
            "02 5A 01 FF 05 03 02 02 00 00 43 A7 A6",
        ),
        (t(0x06, 0xFF, 0x01, &[]), "02 06 FF 01 00 06 17"),
    ];
    for (tel, bytes) in cases {
        assert_eq!(wire(&tel), hex(bytes), "{tel:?}");
        let mut d = LorenzDecoder::new();
        assert_eq!(
            decode_all(&mut d, &hex(bytes)),
            [LorenzEvent::Telegram(tel)]
        );
    }
    assert!(
        Telegram::start_streaming(1, 3000).is_none(),
        "5000 / 3000 is not an integer"
    );
    // Hello's checksums by hand: running cs 40 41 40 40, wcs 40 81 C1 -> 0x101 -> 02.
    assert_eq!(
        Telegram::new(0x40, 1, 0xFF, &[]).unwrap().checksums(),
        (0x40, 0x02)
    );
}

/// A capture: host Hello, device reply, host GotoSpecialMode, device ACK, `n` stream packets.
fn capture(n: usize, first_sync: u8) -> (Vec<u8>, Vec<SosmPacket>) {
    let mut bytes = wire(&Telegram::new(cmd::HELLO, 1, 0xFF, &[]).unwrap());
    bytes.extend(wire(&Telegram::new(cmd::HELLO, 0xFF, 1, &[7]).unwrap()));
    bytes.extend(wire(&Telegram::start_streaming(1, 1250).unwrap()));
    bytes.extend(wire(&Telegram::new(cmd::ACK, 0xFF, 1, &[]).unwrap()));
    let mut rng = Lcg(first_sync as u64 + 1);
    let mut packets = Vec::new();
    for k in 0..n {
        // Values with 0x02 bytes now and then, to exercise the doubling.
        let a = if k % 7 == 0 {
            0x0202
        } else {
            (rng.next_f64() * 65536.0) as i32 as i16
        };
        let b = if k % 5 == 0 {
            0x0102
        } else {
            (rng.next_f64() * 65536.0) as i32 as i16
        };
        let p = SosmPacket {
            sync: first_sync.wrapping_add(k as u8),
            a,
            b: Some(b),
        };
        let mut buf = [0u8; 10];
        let len = p.encode(&mut buf);
        bytes.extend_from_slice(&buf[..len]);
        packets.push(p);
    }
    (bytes, packets)
}

fn packets_of(events: &[LorenzEvent]) -> Vec<SosmPacket> {
    events
        .iter()
        .filter_map(|e| {
            if let LorenzEvent::Sosm(p) = e {
                Some(*p)
            } else {
                None
            }
        })
        .collect()
}

#[test]
fn telegrams_then_the_stream_after_the_ack() {
    let (bytes, sent) = capture(600, 250);
    let mut d = LorenzDecoder::new();
    let ev = decode_all(&mut d, &bytes);
    let telegrams = ev
        .iter()
        .filter(|e| matches!(e, LorenzEvent::Telegram(_)))
        .count();
    assert_eq!(telegrams, 4);
    assert!(d.is_streaming());
    assert_eq!(
        packets_of(&ev),
        sent,
        "every packet, 0x02 doubling undone, SYNC wrapping 255 -> 0"
    );
    assert_eq!(d.stats().errors, 0);
    // A lone 0x02 ends the stream: the device answers a telegram again.
    let mut more = Vec::new();
    d.feed(
        &wire(&Telegram::new(cmd::ACK, 0xFF, 1, &[]).unwrap()),
        |e| more.push(e),
    );
    assert!(!d.is_streaming());
    assert_eq!(more.len(), 1);
    assert!(matches!(more[0], LorenzEvent::Telegram(t) if t.cmd == cmd::ACK));
}

#[test]
fn any_chunking_gives_the_same_events() {
    let (bytes, _) = capture(200, 3);
    let whole = decode_all(&mut LorenzDecoder::new(), &bytes);
    let mut d = LorenzDecoder::new();
    let mut one = Vec::new();
    for b in &bytes {
        d.feed(core::slice::from_ref(b), |e| one.push(e));
    }
    assert_eq!(one, whole);
    let mut rng = Lcg(5);
    for _ in 0..20 {
        let mut d = LorenzDecoder::new();
        let mut ev = Vec::new();
        let mut i = 0;
        while i < bytes.len() {
            let n = 1 + (rng.next_f64() * 40.0) as usize;
            let end = (i + n).min(bytes.len());
            d.feed(&bytes[i..end], |e| ev.push(e));
            i = end;
        }
        assert_eq!(ev, whole);
    }
}

#[test]
fn garbage_bad_checksums_and_truncation_are_reported_and_survived() {
    let hello = wire(&Telegram::new(cmd::HELLO, 1, 0xFF, &[]).unwrap());
    let raw = wire(&Telegram::new(cmd::READ_RAW, 1, 0xFF, &[]).unwrap());
    // Garbage first.
    let mut bytes = hex("55 AA 13");
    bytes.extend(&hello);
    let ev = decode_all(&mut LorenzDecoder::new(), &bytes);
    assert_eq!(
        ev[0],
        LorenzEvent::Error(LorenzError::Garbage { skipped: 3 })
    );
    assert!(matches!(ev[1], LorenzEvent::Telegram(t) if t.cmd == cmd::HELLO));
    // A corrupted checksum, then a good telegram.
    let mut bad = raw.clone();
    *bad.last_mut().unwrap() ^= 0x10;
    bad.extend(&hello);
    let ev = decode_all(&mut LorenzDecoder::new(), &bad);
    assert!(matches!(
        ev[0],
        LorenzEvent::Error(LorenzError::Checksum { cmd: 0x41, .. })
    ));
    assert!(matches!(ev[1], LorenzEvent::Telegram(t) if t.cmd == cmd::HELLO));
    // A telegram cut off by a new start byte.
    let mut cut = raw[..4].to_vec();
    cut.extend(&hello);
    let ev = decode_all(&mut LorenzDecoder::new(), &cut);
    assert_eq!(
        ev[0],
        LorenzEvent::Error(LorenzError::Truncated { received: 3 })
    );
    assert!(matches!(ev[1], LorenzEvent::Telegram(t) if t.cmd == cmd::HELLO));
    // A doubled start (02 02 CMD ...) is one start byte (A-L3).
    let mut doubled = alloc::vec![STX];
    doubled.extend(&hello);
    assert!(matches!(
        decode_all(&mut LorenzDecoder::new(), &doubled)[..],
        [LorenzEvent::Telegram(_)]
    ));
}

#[test]
fn lost_packets_and_lost_bytes_in_the_stream() {
    let (bytes, sent) = capture(100, 0);
    let start = bytes.len()
        - sent
            .iter()
            .map(|p| {
                let mut b = [0; 10];
                p.encode(&mut b)
            })
            .sum::<usize>();
    // Drop packets 40 and 41 (whole packets lost on the line).
    let mut offsets = Vec::new();
    let mut at = start;
    for p in &sent {
        offsets.push(at);
        let mut b = [0; 10];
        at += p.encode(&mut b);
    }
    let mut lossy = bytes[..offsets[40]].to_vec();
    lossy.extend(&bytes[offsets[42]..]);
    let mut d = LorenzDecoder::new();
    let got = packets_of(&decode_all(&mut d, &lossy));
    assert_eq!(d.stats().lost_packets, 2);
    assert_eq!(got.len(), 98);
    assert_eq!(got[40], sent[42]);
    // Drop one byte inside packet 60: the decoder re-locks within a few packets.
    let mut cut = bytes[..offsets[60] + 2].to_vec();
    cut.extend(&bytes[offsets[60] + 3..]);
    let mut d = LorenzDecoder::new();
    let got = packets_of(&decode_all(&mut d, &cut));
    assert!(got.len() >= 96, "{}", got.len());
    assert_eq!(got.last(), sent.last());
    assert!(d.stats().resyncs >= 2 && d.stats().lost_packets >= 1);
    // Starting mid-stream (`--sosm`): the decoder finds the packet boundary by itself.
    let mid = &bytes[offsets[10] + 3..];
    let mut d = LorenzDecoder::streaming(2);
    let got = packets_of(&decode_all(&mut d, mid));
    assert_eq!(got.last(), sent.last());
    assert!(got.len() >= 85);
}

#[test]
fn random_bytes_never_panic_or_grow_buffers() {
    let mut rng = Lcg(1234);
    let mut buf = alloc::vec![0u8; 4096];
    for round in 0..100 {
        for b in buf.iter_mut() {
            // Bias towards the special byte so that framing paths are exercised.
            *b = if rng.next_f64() < 0.2 {
                STX
            } else {
                (rng.next_f64() * 256.0) as u8
            };
        }
        let mut d = if round % 2 == 0 {
            LorenzDecoder::new()
        } else {
            LorenzDecoder::streaming(2)
        };
        let mut n = 0;
        d.feed(&buf, |_| n += 1);
        assert!(n <= buf.len() + 1);
    }
}

#[test]
fn random_telegrams_and_packets_round_trip() {
    let mut rng = Lcg(31);
    let mut byte = |bias: bool| {
        if bias && rng.next_f64() < 0.3 {
            STX
        } else {
            (rng.next_f64() * 256.0) as u8
        }
    };
    let mut stream = Vec::new();
    let mut sent = Vec::new();
    for _ in 0..2000 {
        let len = (byte(false) as usize) % 40;
        let data: Vec<u8> = (0..len).map(|_| byte(true)).collect();
        // CMD is never 0x02 (A-L3); the addresses may be.
        let mut c = byte(false);
        if c == STX {
            c = 0x41;
        }
        let t = Telegram::new(c, byte(true), byte(true), &data).unwrap();
        stream.extend(wire(&t));
        sent.push(t);
    }
    let mut d = LorenzDecoder::new();
    let got: Vec<Telegram> = decode_all(&mut d, &stream)
        .into_iter()
        .filter_map(|e| match e {
            LorenzEvent::Telegram(t) => Some(t),
            // (A GotoSpecialMode-mode-3 request followed by an ACK would switch to streaming;
            // this seed draws no such pair, which the equality below confirms.)
            _ => None,
        })
        .collect();
    assert_eq!(d.stats().errors, 0);
    assert_eq!(got.len(), sent.len());
    assert_eq!(got, sent);
}
