//! Lorenz Messtechnik strain-gauge amplifiers of the force-torque sensors (thesis Section 4.3.1,
//! Table 4.1; PROTOCOLS.md section 4, assumptions A-L1..A-L6).
//!
//! Two kinds of traffic share the RS485 line:
//! - *Lorenz-mode telegrams*: `02 CMD RXADR TXADR LEN DATA.. CHECKSUM WCHECKSUM`, every 0x02
//!   after the leading start byte doubled on the wire (checksums are taken before doubling);
//! - *Speed Optimized Streaming Mode* (SOSM, mode #3): 5-byte packets `SYNC A_hi A_lo B_hi B_lo`
//!   (3 bytes with one channel), SYNC counting 0..255, 0x02 doubled there too (A-L5).
//!
//! [`LorenzDecoder`] takes bytes in any chunks and yields telegrams, stream packets and errors.
//! It starts in telegram mode and switches to streaming when it sees the device ACK a
//! GotoSpecialMode request, as the driver would; a lone 0x02 in the stream means the device
//! left streaming. In the stream it locks onto the rolling SYNC (two consecutive increments),
//! counts lost packets from SYNC gaps and re-locks after garbage within a few packets. It never
//! buffers more than one telegram (523 bytes) and three stream packets.

use core::fmt;

/// Start byte, doubled inside frames.
pub const STX: u8 = 0x02;
/// Longest telegram on the wire: STX + doubled (4 header + 255 data + 2 checksum bytes).
pub const MAX_WIRE_LEN: usize = 1 + 2 * (4 + 255 + 2);
/// Host address.
pub const HOST_ADDRESS: u8 = 0xFF;

/// Command codes (PROTOCOLS.md 4.4; A-L2).
pub mod cmd {
    /// Acknowledge (reply).
    pub const ACK: u8 = 0x06;
    /// Negative acknowledge (reply, 1 byte error code).
    pub const NACK: u8 = 0x15;
    /// Hello.
    pub const HELLO: u8 = 0x40;
    /// Read raw values.
    pub const READ_RAW: u8 = 0x41;
    /// Read status.
    pub const READ_STATUS: u8 = 0x42;
    /// Read short status.
    pub const READ_STATUS_SHORT: u8 = 0x43;
    /// Read a configuration block.
    pub const READ_CONFIG: u8 = 0x44;
    /// Write a configuration block.
    pub const WRITE_CONFIG: u8 = 0x46;
    /// Restart the device.
    pub const RESTART: u8 = 0x49;
    /// Go to a special mode (SOSM: mode 3).
    pub const GOTO_SPECIAL_MODE: u8 = 0x5A;
}

/// A Lorenz-mode telegram.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Telegram {
    /// Command code.
    pub cmd: u8,
    /// Receiver address.
    pub rx_addr: u8,
    /// Transmitter address.
    pub tx_addr: u8,
    len: u8,
    data: [u8; 255],
}

impl fmt::Debug for Telegram {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "Telegram {{ cmd: 0x{:02X}, rx: 0x{:02X}, tx: 0x{:02X}, data: {:02X?} }}",
            self.cmd,
            self.rx_addr,
            self.tx_addr,
            self.data()
        )
    }
}

impl Telegram {
    /// A telegram; `None` with more than 255 data bytes.
    pub fn new(cmd: u8, rx_addr: u8, tx_addr: u8, data: &[u8]) -> Option<Self> {
        if data.len() > 255 {
            return None;
        }
        let mut d = [0; 255];
        d[..data.len()].copy_from_slice(data);
        Some(Self {
            cmd,
            rx_addr,
            tx_addr,
            len: data.len() as u8,
            data: d,
        })
    }

    /// The parameter bytes.
    pub fn data(&self) -> &[u8] {
        &self.data[..usize::from(self.len)]
    }

    /// CHECKSUM and WCHECKSUM over CMD, RX, TX, LEN, DATA (PROTOCOLS.md 4.3): an 8-bit sum and a
    /// ones'-complement running sum of the running sums.
    pub fn checksums(&self) -> (u8, u8) {
        let header = [self.cmd, self.rx_addr, self.tx_addr, self.len];
        checksums(header.iter().chain(self.data()).copied())
    }

    /// The GotoSpecialMode request for SOSM mode #3 at `rate_hz` (5000 / f must be an integer
    /// 1..=255), both channels ('C'), endless (count 0, A-L4).
    pub fn start_streaming(rx_addr: u8, rate_hz: u32) -> Option<Self> {
        if rate_hz == 0 || 5000 % rate_hz != 0 || 5000 / rate_hz > 255 {
            return None;
        }
        Self::new(
            cmd::GOTO_SPECIAL_MODE,
            rx_addr,
            HOST_ADDRESS,
            &[0x03, (5000 / rate_hz) as u8, 0, 0, b'C'],
        )
    }

    /// Writes the telegram as it goes on the wire into `out`; returns the length.
    pub fn encode(&self, out: &mut [u8; MAX_WIRE_LEN]) -> usize {
        let (cs, wcs) = self.checksums();
        let mut n = 0;
        out[n] = STX;
        n += 1;
        let header = [self.cmd, self.rx_addr, self.tx_addr, self.len];
        for b in header.iter().chain(self.data()).chain([cs, wcs].iter()) {
            out[n] = *b;
            n += 1;
            if *b == STX {
                out[n] = STX;
                n += 1;
            }
        }
        n
    }
}

fn checksums(bytes: impl Iterator<Item = u8>) -> (u8, u8) {
    let (mut cs, mut wcs) = (0u8, 0u16);
    for b in bytes {
        cs = cs.wrapping_add(b);
        wcs += u16::from(cs);
        if wcs > 0xFF {
            wcs -= 0xFF;
        }
    }
    (cs, wcs as u8)
}

/// One SOSM stream packet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SosmPacket {
    /// Rolling sync byte.
    pub sync: u8,
    /// Channel A, raw counts (int16 BE, A-L6).
    pub a: i16,
    /// Channel B (absent with one channel).
    pub b: Option<i16>,
}

impl SosmPacket {
    /// The packet on the wire (0x02 doubled), into `out`; returns the length (at most 10).
    pub fn encode(&self, out: &mut [u8; 10]) -> usize {
        let a = self.a.to_be_bytes();
        let mut raw = [self.sync, a[0], a[1], 0, 0];
        let len = if let Some(b) = self.b {
            let b = b.to_be_bytes();
            raw[3] = b[0];
            raw[4] = b[1];
            5
        } else {
            3
        };
        let mut n = 0;
        for x in &raw[..len] {
            out[n] = *x;
            n += 1;
            if *x == STX {
                out[n] = STX;
                n += 1;
            }
        }
        n
    }
}

/// What the decoder found wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LorenzError {
    /// Bytes outside any telegram were skipped.
    Garbage {
        /// How many.
        skipped: usize,
    },
    /// A telegram's checksums do not match.
    Checksum {
        /// Command byte of the telegram.
        cmd: u8,
        /// Received (CHECKSUM, WCHECKSUM).
        got: (u8, u8),
        /// Computed.
        expected: (u8, u8),
    },
    /// A new start byte (a lone 0x02) cut a telegram or stream packet short.
    Truncated {
        /// Bytes received of it (unstuffed).
        received: usize,
    },
    /// The stream lost its SYNC alignment; the decoder searches again.
    LostSync,
}

impl fmt::Display for LorenzError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LorenzError::Garbage { skipped } => {
                write!(f, "skipped {skipped} bytes outside any telegram")
            }
            LorenzError::Checksum { cmd, got, expected } => write!(
                f,
                "telegram 0x{cmd:02X}: checksums {:02X} {:02X}, expected {:02X} {:02X}",
                got.0, got.1, expected.0, expected.1
            ),
            LorenzError::Truncated { received } => write!(
                f,
                "frame cut short after {received} bytes by a new start byte"
            ),
            LorenzError::LostSync => f.write_str("stream lost its sync alignment"),
        }
    }
}

/// What [`LorenzDecoder`] yields. (A telegram is carried by value: telegrams are rare next to
/// stream packets, and the core allocates nothing.)
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::large_enum_variant)]
pub enum LorenzEvent {
    /// A telegram with valid checksums.
    Telegram(Telegram),
    /// A stream packet.
    Sosm(SosmPacket),
    /// An error; decoding goes on.
    Error(LorenzError),
}

/// Counters of a decoder's run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LorenzStats {
    /// Telegrams decoded.
    pub telegrams: u64,
    /// Stream packets decoded.
    pub packets: u64,
    /// Errors reported.
    pub errors: u64,
    /// Times the stream re-locked onto the SYNC.
    pub resyncs: u64,
    /// Packets missing from SYNC gaps.
    pub lost_packets: u64,
    /// Bytes skipped.
    pub skipped_bytes: u64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Telegram,
    Stream,
}

/// Incremental decoder for one RS485 line.
///
/// ```
/// use aaubot_core::io::lorenz::{LorenzDecoder, LorenzEvent, SosmPacket};
///
/// let mut wire = [0u8; 10];
/// let mut bytes = Vec::new();
/// for sync in 0..4u8 {
///     let n = SosmPacket { sync, a: 513, b: Some(-2) }.encode(&mut wire); // 513 = 0x0201
///     bytes.extend_from_slice(&wire[..n]);
/// }
/// let mut d = LorenzDecoder::streaming(2);
/// let mut got = Vec::new();
/// d.feed(&bytes, |e| if let LorenzEvent::Sosm(p) = e { got.push((p.a, p.b)) });
/// assert!(!got.is_empty() && got.iter().all(|p| *p == (513, Some(-2)))); // 0x02 undoubled
/// ```
#[derive(Clone)]
pub struct LorenzDecoder {
    mode: Mode,
    /// A 0x02 was read and the next byte decides what it was.
    pending_stx: bool,
    // Telegram assembly (unstuffed body bytes after the start).
    in_frame: bool,
    body: [u8; 4 + 255 + 2],
    body_len: usize,
    garbage: usize,
    /// The last telegram was a GotoSpecialMode request: an ACK now starts the stream.
    awaiting_ack: Option<usize>,
    // Stream assembly.
    packet_len: usize,
    window: [u8; 15],
    window_len: usize,
    locked: bool,
    next_sync: u8,
    stats: LorenzStats,
}

impl Default for LorenzDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl LorenzDecoder {
    /// A decoder in telegram mode.
    pub fn new() -> Self {
        Self {
            mode: Mode::Telegram,
            pending_stx: false,
            in_frame: false,
            body: [0; 261],
            body_len: 0,
            garbage: 0,
            awaiting_ack: None,
            packet_len: 5,
            window: [0; 15],
            window_len: 0,
            locked: false,
            next_sync: 0,
            stats: LorenzStats::default(),
        }
    }

    /// A decoder already in streaming mode (`aaubot decode fts --sosm`), with `channels` 1 or 2.
    pub fn streaming(channels: u8) -> Self {
        let mut d = Self::new();
        d.mode = Mode::Stream;
        d.packet_len = if channels == 1 { 3 } else { 5 };
        d
    }

    /// Counters so far.
    pub fn stats(&self) -> LorenzStats {
        self.stats
    }

    /// Whether the decoder is in streaming mode.
    pub fn is_streaming(&self) -> bool {
        self.mode == Mode::Stream
    }

    /// Decodes `bytes`, calling `sink` for every event, in order.
    pub fn feed(&mut self, bytes: &[u8], mut sink: impl FnMut(LorenzEvent)) {
        for &b in bytes {
            self.push(b, &mut sink);
        }
    }

    fn emit(&mut self, e: LorenzEvent, sink: &mut impl FnMut(LorenzEvent)) {
        match e {
            LorenzEvent::Telegram(_) => self.stats.telegrams += 1,
            LorenzEvent::Sosm(_) => self.stats.packets += 1,
            LorenzEvent::Error(_) => self.stats.errors += 1,
        }
        sink(e);
    }

    fn push(&mut self, b: u8, sink: &mut impl FnMut(LorenzEvent)) {
        if self.pending_stx {
            self.pending_stx = false;
            if b == STX {
                // A doubled 0x02. Between telegrams it is a (doubled) start byte, right after a
                // start a second start byte (A-L3); inside a frame or packet one literal 0x02.
                if self.mode == Mode::Telegram && !self.in_frame {
                    self.start_telegram(sink);
                    return;
                }
                if self.mode == Mode::Telegram && self.body_len == 0 {
                    return;
                }
                self.literal(STX, sink);
                return;
            }
            // A lone 0x02: a new telegram starts here, and `b` is its first body byte.
            self.start_telegram(sink);
            self.literal(b, sink);
            return;
        }
        if b == STX {
            self.pending_stx = true;
            return;
        }
        self.literal(b, sink);
    }

    /// A lone start byte: whatever was being assembled ends, a telegram begins.
    fn start_telegram(&mut self, sink: &mut impl FnMut(LorenzEvent)) {
        match self.mode {
            Mode::Telegram => {
                if self.in_frame && self.body_len > 0 {
                    let received = self.body_len;
                    self.emit(
                        LorenzEvent::Error(LorenzError::Truncated { received }),
                        sink,
                    );
                }
                if self.garbage > 0 {
                    let skipped = self.garbage;
                    self.stats.skipped_bytes += skipped as u64;
                    self.garbage = 0;
                    self.emit(LorenzEvent::Error(LorenzError::Garbage { skipped }), sink);
                }
            }
            Mode::Stream => {
                // The device left streaming (A-L5).
                if self.locked && self.window_len > 0 {
                    let received = self.window_len;
                    self.emit(
                        LorenzEvent::Error(LorenzError::Truncated { received }),
                        sink,
                    );
                }
                self.mode = Mode::Telegram;
                self.window_len = 0;
                self.locked = false;
            }
        }
        self.in_frame = true;
        self.body_len = 0;
    }

    fn literal(&mut self, b: u8, sink: &mut impl FnMut(LorenzEvent)) {
        match self.mode {
            Mode::Telegram => self.telegram_byte(b, sink),
            Mode::Stream => self.stream_byte(b, sink),
        }
    }

    fn telegram_byte(&mut self, b: u8, sink: &mut impl FnMut(LorenzEvent)) {
        if !self.in_frame {
            self.garbage += 1;
            return;
        }
        self.body[self.body_len] = b;
        self.body_len += 1;
        if self.body_len < 4 {
            return;
        }
        let total = 4 + usize::from(self.body[3]) + 2;
        if self.body_len < total {
            return;
        }
        self.in_frame = false;
        self.body_len = 0;
        let (h, data_end) = (&self.body[..4], 4 + usize::from(self.body[3]));
        let got = (self.body[data_end], self.body[data_end + 1]);
        let expected = checksums(self.body[..data_end].iter().copied());
        let (cmd_byte, rx, tx) = (h[0], h[1], h[2]);
        if got != expected {
            self.awaiting_ack = None;
            self.emit(
                LorenzEvent::Error(LorenzError::Checksum {
                    cmd: cmd_byte,
                    got,
                    expected,
                }),
                sink,
            );
            return;
        }
        let Some(t) = Telegram::new(cmd_byte, rx, tx, &self.body[4..data_end]) else {
            return;
        };
        // GotoSpecialMode mode 3 (SOSM), then the device's ACK: the stream follows.
        let ack_starts_stream = t.cmd == cmd::ACK && self.awaiting_ack.is_some();
        let channels = self.awaiting_ack.take();
        if t.cmd == cmd::GOTO_SPECIAL_MODE && t.data().first() == Some(&0x03) {
            let channel = t.data().get(4).copied().unwrap_or(b'C');
            self.awaiting_ack = Some(if channel == b'C' { 5 } else { 3 });
        }
        self.emit(LorenzEvent::Telegram(t), sink);
        if ack_starts_stream {
            self.mode = Mode::Stream;
            self.packet_len = channels.unwrap_or(5);
            self.window_len = 0;
            self.locked = false;
        }
    }

    fn packet_at(&self, at: usize) -> SosmPacket {
        let w = &self.window[at..at + self.packet_len];
        let a = i16::from_be_bytes([w[1], w[2]]);
        let b = (self.packet_len == 5).then(|| i16::from_be_bytes([w[3], w[4]]));
        SosmPacket { sync: w[0], a, b }
    }

    fn stream_byte(&mut self, b: u8, sink: &mut impl FnMut(LorenzEvent)) {
        let p = self.packet_len;
        self.window[self.window_len] = b;
        self.window_len += 1;
        if self.locked {
            if self.window_len < p {
                return;
            }
            let pkt = self.packet_at(0);
            if pkt.sync == self.next_sync {
                self.next_sync = pkt.sync.wrapping_add(1);
                self.window_len = 0;
                self.emit(LorenzEvent::Sosm(pkt), sink);
                return;
            }
            // Out of step: packets or bytes were lost. Keep the packet's bytes and let the
            // search decide with the next two packets.
            self.locked = false;
            self.emit(LorenzEvent::Error(LorenzError::LostSync), sink);
            return;
        }
        // Searching: three packets' worth of bytes, then look for an offset whose SYNC bytes
        // count up twice; without one, drop a byte and wait for the next.
        if self.window_len < 3 * p {
            return;
        }
        let w = &self.window;
        let aligned = w[p] == w[0].wrapping_add(1) && w[2 * p] == w[p].wrapping_add(1);
        if aligned {
            self.locked = true;
            self.stats.resyncs += 1;
            let first = self.packet_at(0);
            if self.stats.packets > 0 {
                // Packets lost between the last good one and this: the SYNC gap.
                let gap = first.sync.wrapping_sub(self.next_sync);
                self.stats.lost_packets += u64::from(gap);
            }
            for k in 0..3 {
                let pkt = self.packet_at(k * p);
                self.next_sync = pkt.sync.wrapping_add(1);
                self.emit(LorenzEvent::Sosm(pkt), sink);
            }
            self.window_len = 0;
        } else {
            self.stats.skipped_bytes += 1;
            self.window.copy_within(1..3 * p, 0);
            self.window_len -= 1;
        }
    }
}

#[cfg(test)]
mod tests;
