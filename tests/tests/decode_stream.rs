//! `aaubot decode` on inputs far larger than its memory: the decoders read 64 KiB at a time,
//! so memory stays under 8 MiB (a 64 KiB read buffer, one 4 KiB piece's events, one candump
//! line, the decoder state and the output's buffer) whatever the input's length; a run of garbage is one error line with its
//! byte count; a closed output ends the decode at once. One test in this file, so that the
//! process's peak memory is this decode's.

use aaubot_core::io::canopen::EposMap;
use aaubot_core::model::RobotModel;
use aaubot_native::codecs::{READ_CHUNK, decode_can, decode_fts, decode_imu};
use std::io::{Read, Write};

/// `len` bytes of a repeating pattern, generated as read (one 64 KiB block held in memory).
struct Generated {
    block: Vec<u8>,
    period: usize,
    left: u64,
    at: usize,
    read: u64,
}

impl Generated {
    fn new(pattern: &[u8], len: u64) -> Self {
        let block: Vec<u8> = pattern
            .iter()
            .copied()
            .cycle()
            .take(READ_CHUNK + pattern.len())
            .collect();
        Self {
            block,
            period: pattern.len(),
            left: len,
            at: 0,
            read: 0,
        }
    }
}

impl Read for Generated {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = (buf.len().min(READ_CHUNK) as u64).min(self.left) as usize;
        buf[..n].copy_from_slice(&self.block[self.at..self.at + n]);
        self.at = (self.at + n) % self.period;
        self.left -= n as u64;
        self.read += n as u64;
        Ok(n)
    }
}

/// Keeps the lines written (the output is small when errors are coalesced).
#[derive(Default)]
struct Lines(Vec<u8>);

impl Write for Lines {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// A stdout closed after `limit` bytes (`aaubot decode ... | head -c N`).
struct Closed {
    limit: usize,
    written: usize,
}

impl Write for Closed {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        if self.written + b.len() > self.limit {
            return Err(std::io::Error::from(std::io::ErrorKind::BrokenPipe));
        }
        self.written += b.len();
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn peak_rss_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

#[test]
fn decoders_stream_in_bounded_memory_and_report_garbage_once() {
    const BOUND_KIB: u64 = 8 * 1024;
    let len = 100 * BOUND_KIB * 1024; // 840 MB: 100 times the stated bound
    let before = peak_rss_kib();

    // 840 MB of Xsens preamble bytes (0xFA): one error line, with the bytes skipped.
    let mut input = Generated::new(&[0xFA], len);
    let mut out = Lines::default();
    let s = decode_imu(&mut input, 0x0004, 5, &mut out).unwrap();
    let text = String::from_utf8(out.0).unwrap();
    assert!(
        text.lines().count() <= 1,
        "{}",
        &text[..text.len().min(400)]
    );
    assert_eq!(input.read, len);
    if let Some(line) = text.lines().next() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        assert!(v["skipped_bytes"].as_u64().unwrap() > len / 2, "{v}");
    }
    assert_eq!(s.frames, 0);

    // The same for the Lorenz decoder (random bytes: a few lines at most).
    let random: Vec<u8> = (0..65_537u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    let mut input = Generated::new(&random, len / 8);
    let mut out = Lines::default();
    decode_fts(&mut input, false, &mut out).unwrap();
    assert!(out.0.len() < 1 << 20, "{} bytes of output", out.0.len());

    // A candump "line" of 200 MB (a huge interface name) is one error, echoed not at all.
    let model = RobotModel::thesis();
    let map = EposMap::new(&model);
    let mut huge = Generated::new(b"x", 200 << 20);
    let mut tail = std::io::Cursor::new(b"\n(1.0) can0 080#\n".to_vec());
    let mut chained = (&mut huge).chain(&mut tail);
    let mut out = Lines::default();
    let s = decode_can(&mut chained, &map, &mut out).unwrap();
    let text = String::from_utf8(out.0).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2, "{text}");
    assert!(
        lines[0].contains("longer than") && lines[0].len() < 200,
        "{}",
        lines[0]
    );
    assert!(lines[1].contains("sync"), "{}", lines[1]);
    assert_eq!((s.frames, s.errors), (1, 1));

    let grew = peak_rss_kib().saturating_sub(before);
    assert!(grew < BOUND_KIB, "peak memory grew by {grew} KiB");

    // A closed output ends the decode within a read of the failure.
    let sync = [0xFA, 0xFF, 0x30, 0x00, 0xD1];
    let mut input = Generated::new(&sync, 1 << 30);
    let mut closed = Closed {
        limit: 10_000,
        written: 0,
    };
    let e = decode_imu(&mut input, 0x0004, 5, &mut closed).unwrap_err();
    assert_eq!(e.kind(), std::io::ErrorKind::BrokenPipe);
    assert!(
        input.read <= 2 * READ_CHUNK as u64,
        "read {} bytes",
        input.read
    );
}
