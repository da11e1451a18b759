//! The CAN 2.0A frame (11-bit identifier, 0-8 data bytes) and the candump log format.
//!
//! [`CanFrame`] implements `embedded_can::Frame`, so every codec here plugs into a real CAN stack.

use core::fmt;
use embedded_can::{Id, StandardId};

/// A classical CAN data or remote frame with a standard (11-bit) identifier.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct CanFrame {
    id: u16,
    dlc: u8,
    remote: bool,
    data: [u8; 8],
}

impl fmt::Debug for CanFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:03X}#", self.id)?;
        if self.remote {
            return write!(f, "R{}", self.dlc);
        }
        for b in embedded_can::Frame::data(self) {
            write!(f, "{b:02X}")?;
        }
        Ok(())
    }
}

impl CanFrame {
    /// A data frame; `None` when the id exceeds 11 bits or `data` exceeds 8 bytes.
    pub fn data_frame(id: u16, data: &[u8]) -> Option<Self> {
        if id > 0x7FF || data.len() > 8 {
            return None;
        }
        let mut d = [0; 8];
        d[..data.len()].copy_from_slice(data);
        Some(Self {
            id,
            dlc: data.len() as u8,
            remote: false,
            data: d,
        })
    }

    /// The 11-bit identifier (COB-ID).
    pub fn cob_id(&self) -> u16 {
        self.id
    }

    /// Whether this is a remote (RTR) frame.
    pub fn remote(&self) -> bool {
        self.remote
    }
}

impl embedded_can::Frame for CanFrame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        match id.into() {
            Id::Standard(s) => Self::data_frame(s.as_raw(), data),
            Id::Extended(_) => None,
        }
    }

    fn new_remote(id: impl Into<Id>, dlc: usize) -> Option<Self> {
        match id.into() {
            Id::Standard(s) if dlc <= 8 => Some(Self {
                id: s.as_raw(),
                dlc: dlc as u8,
                remote: true,
                data: [0; 8],
            }),
            _ => None,
        }
    }

    fn is_extended(&self) -> bool {
        false
    }

    fn is_remote_frame(&self) -> bool {
        self.remote
    }

    fn id(&self) -> Id {
        // Constructors keep the id within 11 bits.
        Id::Standard(StandardId::new(self.id).unwrap_or(StandardId::ZERO))
    }

    fn dlc(&self) -> usize {
        usize::from(self.dlc)
    }

    fn data(&self) -> &[u8] {
        if self.remote {
            &[]
        } else {
            &self.data[..usize::from(self.dlc)]
        }
    }
}

/// Why a candump line could not be read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CandumpError {
    /// The line lacks the `(time) interface id#data` fields.
    Format,
    /// The timestamp is not a number.
    Timestamp,
    /// The identifier is not 1-3 hex digits up to 0x7FF (extended ids are not used here).
    Id,
    /// The data is not an even number of hex digits, at most 8 bytes.
    Data,
}

impl fmt::Display for CandumpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            CandumpError::Format => "not a candump line: expected `(seconds) interface ID#DATA`",
            CandumpError::Timestamp => "bad timestamp",
            CandumpError::Id => "bad CAN id (11-bit hex expected)",
            CandumpError::Data => "bad data (0-8 bytes as hex pairs)",
        })
    }
}

fn hex_digit(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

/// One line of a candump log (`candump -L` as can-utils writes it):
/// `(1.000000) can0 181#0011223344556677`, or `123#R` for a remote frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CandumpLine<'a> {
    /// Timestamp [s].
    pub time_s: f64,
    /// Interface name (`can0`).
    pub interface: &'a str,
    /// The frame.
    pub frame: CanFrame,
}

/// Parses one candump line (no allocation).
pub fn parse_candump(line: &str) -> Result<CandumpLine<'_>, CandumpError> {
    let mut parts = line.split_ascii_whitespace();
    let (t, iface, body) = match (parts.next(), parts.next(), parts.next()) {
        (Some(t), Some(i), Some(b)) => (t, i, b),
        _ => return Err(CandumpError::Format),
    };
    let t = t
        .strip_prefix('(')
        .and_then(|t| t.strip_suffix(')'))
        .ok_or(CandumpError::Format)?;
    let time_s: f64 = t.parse().map_err(|_| CandumpError::Timestamp)?;
    if !time_s.is_finite() {
        return Err(CandumpError::Timestamp);
    }
    let (id_s, data_s) = body.split_once('#').ok_or(CandumpError::Format)?;
    if id_s.is_empty() || id_s.len() > 3 {
        return Err(CandumpError::Id);
    }
    let mut id: u16 = 0;
    for c in id_s.bytes() {
        id = id * 16 + u16::from(hex_digit(c).ok_or(CandumpError::Id)?);
    }
    if id > 0x7FF {
        return Err(CandumpError::Id);
    }
    if let Some(r) = data_s.strip_prefix('R') {
        let dlc = if r.is_empty() {
            0
        } else {
            r.parse::<usize>().map_err(|_| CandumpError::Data)?
        };
        let frame = <CanFrame as embedded_can::Frame>::new_remote(
            StandardId::new(id).ok_or(CandumpError::Id)?,
            dlc,
        )
        .ok_or(CandumpError::Data)?;
        return Ok(CandumpLine {
            time_s,
            interface: iface,
            frame,
        });
    }
    let bytes = data_s.as_bytes();
    if bytes.len() % 2 != 0 || bytes.len() > 16 {
        return Err(CandumpError::Data);
    }
    let mut data = [0u8; 8];
    for (k, pair) in bytes.chunks(2).enumerate() {
        let hi = hex_digit(pair[0]).ok_or(CandumpError::Data)?;
        let lo = hex_digit(pair[1]).ok_or(CandumpError::Data)?;
        data[k] = hi << 4 | lo;
    }
    let frame = CanFrame::data_frame(id, &data[..bytes.len() / 2]).ok_or(CandumpError::Data)?;
    Ok(CandumpLine {
        time_s,
        interface: iface,
        frame,
    })
}

/// Formats a frame as a candump line.
pub fn format_candump(time_s: f64, interface: &str, frame: &CanFrame) -> alloc::string::String {
    use core::fmt::Write;
    let mut s = alloc::string::String::new();
    let _ = write!(s, "({time_s:.6}) {interface} {frame:?}");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use embedded_can::Frame;

    #[test]
    fn frame_trait_and_limits() {
        let f = CanFrame::new(StandardId::new(0x181).unwrap(), &[1, 2, 3]).unwrap();
        assert_eq!(f.dlc(), 3);
        assert_eq!(f.data(), &[1, 2, 3]);
        assert!(f.is_standard() && f.is_data_frame());
        assert_eq!(f.id(), Id::Standard(StandardId::new(0x181).unwrap()));
        assert!(CanFrame::data_frame(0x800, &[]).is_none());
        assert!(CanFrame::data_frame(0x100, &[0; 9]).is_none());
        assert!(CanFrame::new(embedded_can::ExtendedId::new(0x1234).unwrap(), &[]).is_none());
        let r = CanFrame::new_remote(StandardId::new(0x701).unwrap(), 1).unwrap();
        assert!(r.is_remote_frame() && r.data().is_empty() && r.dlc() == 1);
    }

    #[test]
    fn candump_round_trip_and_errors() {
        let l = parse_candump("(1.000000) can0 181#0011223344556677").unwrap();
        assert_eq!(l.time_s, 1.0);
        assert_eq!(l.interface, "can0");
        assert_eq!(l.frame.cob_id(), 0x181);
        assert_eq!(
            l.frame.data(),
            &[0x00, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77]
        );
        assert_eq!(
            format_candump(1.0, "can0", &l.frame),
            "(1.000000) can0 181#0011223344556677"
        );
        let sync = parse_candump("(0.004000) can3 080#").unwrap();
        assert_eq!(sync.frame.dlc(), 0);
        assert!(parse_candump("(0.1) can0 701#R").unwrap().frame.remote());
        assert_eq!(parse_candump("garbage"), Err(CandumpError::Format));
        assert_eq!(
            parse_candump("(x) can0 181#00"),
            Err(CandumpError::Timestamp)
        );
        assert_eq!(parse_candump("(1) can0 900#00"), Err(CandumpError::Id));
        assert_eq!(parse_candump("(1) can0 181#0"), Err(CandumpError::Data));
        assert_eq!(
            parse_candump("(1) can0 181#001122334455667788"),
            Err(CandumpError::Data)
        );
        assert_eq!(parse_candump("(1) can0 181#zz"), Err(CandumpError::Data));
    }
}
