//! `aaubot decode` and `aaubot encode`: the device codecs on captures and for building test frames.
//!
//! Decoding prints one JSON object per line per frame or error, then a summary on stderr.

use aaubot_core::io::can::{CanFrame, format_candump, parse_candump};
use aaubot_core::io::canopen::{self, CanMessage, CommandKind, EposMap, Sdo};
use aaubot_core::io::lorenz::{self, LorenzDecoder, LorenzEvent, SosmPacket, Telegram};
use aaubot_core::io::xsens::{self, MtDecoder, MtEvent, MtFrame, Orientation};
use serde_json::{Value, json};
use std::io::{Read, Write};

/// Hex of bytes, no separators.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02X}")).collect()
}

/// Parses `0x..` hex or decimal (with sign) into i64.
pub fn parse_int(s: &str) -> Result<i64, String> {
    let t = s.trim();
    let (neg, t) = t.strip_prefix('-').map_or((false, t), |r| (true, r));
    let v = if let Some(h) = t.strip_prefix("0x").or_else(|| t.strip_prefix("0X")) {
        i64::from_str_radix(h, 16)
    } else {
        t.parse::<i64>()
    }
    .map_err(|_| {
        format!(
            "{} is not a number (decimal or 0x hex)",
            aaubot_core::limits::echo_quoted(s)
        )
    })?;
    Ok(if neg { -v } else { v })
}

/// Parses hex bytes ("0A 1B", "0a1b").
pub fn parse_hex_bytes(s: &str) -> Result<Vec<u8>, String> {
    let clean: String = s.chars().filter(|c| !c.is_whitespace()).collect();
    if clean.len() % 2 != 0 {
        return Err(format!(
            "{}: hex bytes come in pairs",
            aaubot_core::limits::echo_quoted(s)
        ));
    }
    (0..clean.len())
        .step_by(2)
        .map(|i| {
            u8::from_str_radix(&clean[i..i + 2], 16)
                .map_err(|_| format!("{} is not hex", aaubot_core::limits::echo_quoted(s)))
        })
        .collect()
}

/// Counters printed at the end of a decode.
#[derive(Debug, Default, Clone, Copy)]
pub struct Summary {
    /// Frames (or packets) decoded.
    pub frames: u64,
    /// Errors.
    pub errors: u64,
    /// Resynchronisations.
    pub resyncs: u64,
    /// Lost packets (SOSM).
    pub lost_packets: u64,
}

impl Summary {
    /// The stderr summary line.
    pub fn json(&self) -> Value {
        json!({ "summary": { "frames": self.frames, "errors": self.errors, "resyncs": self.resyncs, "lost_packets": self.lost_packets } })
    }
}

/// The JSON of one decoded CAN message, with SI values at the joints where they apply.
pub fn can_json(msg: &CanMessage, map: &EposMap) -> Value {
    match msg {
        CanMessage::Nmt { command, node } => {
            json!({ "kind": "nmt", "command": command, "node": node })
        }
        CanMessage::Sync => json!({ "kind": "sync" }),
        CanMessage::Emcy {
            node,
            code,
            register,
            ..
        } => json!({
            "kind": "emcy", "node": node, "error_code": format!("0x{code:04X}"), "error": canopen::emcy_name(*code), "register": register,
        }),
        CanMessage::Heartbeat { node, state } => {
            json!({ "kind": "heartbeat", "node": node, "state": state })
        }
        CanMessage::Controlword(v) => {
            json!({ "kind": "controlword", "value": format!("0x{v:04X}") })
        }
        CanMessage::Sdo { node, request, sdo } => {
            let dir = if *request { "request" } else { "response" };
            match sdo {
                Sdo::Download {
                    index,
                    sub,
                    size,
                    value,
                } => {
                    json!({ "kind": "sdo_write", "direction": dir, "node": node, "index": format!("0x{index:04X}"), "sub": sub, "size": size, "value": value })
                }
                Sdo::DownloadAck { index, sub } => {
                    json!({ "kind": "sdo_write_ack", "direction": dir, "node": node, "index": format!("0x{index:04X}"), "sub": sub })
                }
                Sdo::Upload { index, sub } => {
                    json!({ "kind": "sdo_read", "direction": dir, "node": node, "index": format!("0x{index:04X}"), "sub": sub })
                }
                Sdo::UploadResponse {
                    index,
                    sub,
                    size,
                    value,
                } => {
                    json!({ "kind": "sdo_read_response", "direction": dir, "node": node, "index": format!("0x{index:04X}"), "sub": sub, "size": size, "value": value })
                }
                Sdo::Abort { index, sub, code } => {
                    json!({ "kind": "sdo_abort", "direction": dir, "node": node, "index": format!("0x{index:04X}"), "sub": sub, "abort_code": format!("0x{code:08X}"), "abort": canopen::abort_name(*code) })
                }
            }
        }
        CanMessage::Command(c) => {
            let (kind, unit) = match c.kind {
                CommandKind::Velocity => ("velocity_command", "rpm"),
                CommandKind::Position => ("position_command", "qc"),
                CommandKind::Current => ("current_command", "mA"),
            };
            let values: Vec<Value> = (0..usize::from(c.count))
                .map(|k| {
                    let (node, raw) = (c.nodes[k], c.raw[k]);
                    let si = map.axis(node).map(|a| match c.kind {
                        CommandKind::Velocity => json!({ "joint": a.joint + 1, "rad_s": map.joint_rate_rad_s(a, raw) }),
                        CommandKind::Position => json!({ "joint": a.joint + 1, "rad": map.joint_angle_rad(a, raw) }),
                        CommandKind::Current => json!({ "joint": a.joint + 1, "motor_a": EposMap::motor_current_a(raw), "joint_a": EposMap::motor_current_a(raw) * f64::from(a.motors) }),
                    });
                    json!({ "node": node, unit: raw, "si": si })
                })
                .collect();
            json!({ "kind": kind, "values": values })
        }
        CanMessage::Feedback(f) => {
            let axis = map.axis(f.node);
            let mut v = json!({ "kind": format!("txpdo{}", f.pdo), "node": f.node, "joint": axis.map(|a| a.joint + 1) });
            if let Some(rpm) = f.velocity_rpm {
                v["velocity_rpm"] = json!(rpm);
                v["joint_rate_rad_s"] = json!(axis.map(|a| map.joint_rate_rad_s(a, rpm)));
            }
            if let Some(qc) = f.position_qc {
                v["position_qc"] = json!(qc);
                v["joint_angle_rad"] = json!(axis.map(|a| map.joint_angle_rad(a, qc)));
            }
            if let Some(ma) = f.current_ma {
                v["current_ma"] = json!(ma);
                v["motor_current_a"] = json!(EposMap::motor_current_a(i32::from(ma)));
            }
            if let Some(mv) = f.analog_mv {
                v["analog_mv"] = json!(mv);
            }
            v
        }
    }
}

/// Bytes read from the input at a time: decoding memory is this, one candump line
/// ([`MAX_CANDUMP_LINE`]) and the output buffer, whatever the input's length.
pub const READ_CHUNK: usize = 64 * 1024;

/// Bytes handed to a byte-stream decoder at a time: its events are collected per piece, so a
/// run of garbage is reported with its byte count to within this.
const PIECE: usize = 4096;

/// Longest candump line [bytes] (a line is `(time) ifname ID#DATA`, under 60 bytes); longer ones
/// are one error each, skipped without being held in memory.
pub const MAX_CANDUMP_LINE: usize = 256;

/// Longest CAN interface name (Linux's IFNAMSIZ less the terminator).
const MAX_INTERFACE: usize = 15;

/// Consecutive decoding errors, reported as one line when the run ends.
#[derive(Default)]
struct ErrorRun {
    first: Option<String>,
    count: u64,
    skipped_at_start: u64,
    first_line: u64,
}

impl ErrorRun {
    fn add(&mut self, message: String, skipped_now: u64, line: u64) {
        if self.first.is_none() {
            self.first = Some(message);
            self.skipped_at_start = skipped_now;
            self.first_line = line;
        }
        self.count += 1;
    }

    /// Writes the run (if any) as one line: the first error, how many, the bytes skipped.
    fn flush(
        &mut self,
        skipped_now: u64,
        last_line: u64,
        out: &mut dyn Write,
    ) -> std::io::Result<()> {
        let Some(first) = self.first.take() else {
            return Ok(());
        };
        let mut v = json!({ "error": first, "errors": self.count, "skipped_bytes": skipped_now - self.skipped_at_start });
        if self.first_line > 0 {
            v["lines"] = json!([self.first_line, last_line]);
        }
        self.count = 0;
        writeln!(out, "{v}")
    }
}

/// One decoder event reduced to what is written: a JSON line, or an error message.
enum Decoded {
    Line(Value),
    Error(String),
}

/// Reads what `input` has into `buf` (0 at its end), retrying reads a signal interrupted.
fn read_some(input: &mut dyn Read, buf: &mut [u8]) -> std::io::Result<usize> {
    loop {
        match input.read(buf) {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            other => return other,
        }
    }
}

/// Hands a piece of bytes to a decoder, collecting its events.
type Feed<'a, D> = dyn FnMut(&mut D, &[u8], &mut Vec<Decoded>) + 'a;

/// Feeds `input` to a byte-stream decoder in pieces and writes its events, errors coalesced
/// into runs; `skipped` reads the decoder's count of skipped bytes between pieces.
fn stream_bytes<D>(
    input: &mut dyn Read,
    decoder: &mut D,
    feed: &mut Feed<'_, D>,
    skipped: &dyn Fn(&D) -> u64,
    out: &mut dyn Write,
) -> std::io::Result<()> {
    let mut buf = vec![0u8; READ_CHUNK];
    let mut events = Vec::new();
    let mut run = ErrorRun::default();
    loop {
        let n = read_some(input, &mut buf)?;
        if n == 0 {
            break;
        }
        for piece in buf[..n].chunks(PIECE) {
            let before = skipped(decoder);
            feed(decoder, piece, &mut events);
            let after = skipped(decoder);
            for e in events.drain(..) {
                match e {
                    Decoded::Error(m) => run.add(m, before, 0),
                    Decoded::Line(v) => {
                        run.flush(after, 0, out)?;
                        writeln!(out, "{v}")?;
                    }
                }
            }
        }
    }
    run.flush(skipped(decoder), 0, out)
}

/// The state of a candump decode between lines.
struct Candump<'a> {
    map: &'a EposMap,
    summary: Summary,
    run: ErrorRun,
    /// Bytes of bad lines so far (the error runs' byte counts).
    skipped: u64,
    number: u64,
}

impl Candump<'_> {
    /// Decodes line `self.number` (`len` bytes with its newline; `too_long`: not kept whole).
    fn line(
        &mut self,
        line: &[u8],
        too_long: bool,
        len: u64,
        out: &mut dyn Write,
    ) -> std::io::Result<()> {
        let text = String::from_utf8_lossy(line);
        if !too_long && text.trim().is_empty() {
            return Ok(());
        }
        let decoded = if too_long {
            Err(format!("line longer than {MAX_CANDUMP_LINE} bytes"))
        } else {
            self.decode(&text)
        };
        match decoded {
            Err(m) => {
                self.summary.errors += 1;
                self.run.add(m, self.skipped, self.number);
                self.skipped += len;
                Ok(())
            }
            Ok(v) => {
                self.run.flush(self.skipped, self.number - 1, out)?;
                writeln!(out, "{v}")
            }
        }
    }

    /// One line's JSON; an error for a line that is not a candump line at all.
    fn decode(&mut self, text: &str) -> Result<Value, String> {
        let l = parse_candump(text).map_err(|e| e.to_string())?;
        if l.interface.len() > MAX_INTERFACE {
            return Err(format!("interface name longer than {MAX_INTERFACE} bytes"));
        }
        let data = embedded_can::Frame::data(&l.frame);
        let base = json!({ "time_s": l.time_s, "interface": l.interface, "id": format!("0x{:03X}", l.frame.cob_id()), "data": hex(data) });
        Ok(match canopen::decode(&l.frame) {
            Ok(msg) => {
                self.summary.frames += 1;
                let mut v = can_json(&msg, self.map);
                for (k, x) in base.as_object().into_iter().flatten() {
                    v[k] = x.clone();
                }
                v
            }
            Err(e) => {
                // A well-formed line whose frame is not CANopen: reported on its own line.
                self.summary.errors += 1;
                let mut v = base;
                v["error"] = json!(e.to_string());
                v["line"] = json!(self.number);
                v
            }
        })
    }
}

/// Decodes a candump log line by line as it is read; lines longer than [`MAX_CANDUMP_LINE`]
/// are errors and skipped without being buffered; consecutive bad lines are one error line.
pub fn decode_can(
    input: &mut dyn Read,
    map: &EposMap,
    out: &mut dyn Write,
) -> std::io::Result<Summary> {
    let mut c = Candump {
        map,
        summary: Summary::default(),
        run: ErrorRun::default(),
        skipped: 0,
        number: 0,
    };
    let mut buf = vec![0u8; READ_CHUNK];
    let mut line: Vec<u8> = Vec::with_capacity(MAX_CANDUMP_LINE);
    let (mut line_bytes, mut too_long) = (0u64, false);
    loop {
        let n = read_some(input, &mut buf)?;
        if n == 0 {
            break;
        }
        let mut rest = &buf[..n];
        while !rest.is_empty() {
            let (part, newline) = match rest.iter().position(|&b| b == b'\n') {
                Some(i) => (&rest[..i], true),
                None => (rest, false),
            };
            line_bytes += part.len() as u64 + u64::from(newline);
            if line.len() + part.len() > MAX_CANDUMP_LINE {
                too_long = true;
            } else {
                line.extend_from_slice(part);
            }
            rest = &rest[part.len() + usize::from(newline)..];
            if newline {
                c.number += 1;
                c.line(&line, too_long, line_bytes, out)?;
                line.clear();
                (line_bytes, too_long) = (0, false);
            }
        }
    }
    if line_bytes > 0 {
        c.number += 1;
        c.line(&line, too_long, line_bytes, out)?;
    }
    c.run.flush(c.skipped, c.number, out)?;
    Ok(c.summary)
}

/// Decodes a raw RS485 capture of a Lorenz amplifier as it is read.
pub fn decode_fts(
    input: &mut dyn Read,
    sosm: bool,
    out: &mut dyn Write,
) -> std::io::Result<Summary> {
    let mut d = if sosm {
        LorenzDecoder::streaming(2)
    } else {
        LorenzDecoder::new()
    };
    let mut feed = |d: &mut LorenzDecoder, bytes: &[u8], events: &mut Vec<Decoded>| {
        d.feed(bytes, |e| {
            events.push(match e {
                LorenzEvent::Telegram(t) => Decoded::Line(json!({ "kind": "telegram", "cmd": format!("0x{:02X}", t.cmd), "rx_addr": t.rx_addr, "tx_addr": t.tx_addr, "data": hex(t.data()) })),
                LorenzEvent::Sosm(p) => Decoded::Line(json!({ "kind": "sosm", "sync": p.sync, "a": p.a, "b": p.b })),
                LorenzEvent::Error(e) => Decoded::Error(e.to_string()),
            })
        });
    };
    stream_bytes(input, &mut d, &mut feed, &|d| d.stats().skipped_bytes, out)?;
    let st = d.stats();
    Ok(Summary {
        frames: st.telegrams + st.packets,
        errors: st.errors,
        resyncs: st.resyncs,
        lost_packets: st.lost_packets,
    })
}

/// The JSON of one MTi frame; SetOutputMode / SetOutputSettings update the configuration that
/// later MTData frames are read with.
fn mt_json(f: &xsens::MtView<'_>, mode: &mut u16, settings: &mut u32) -> Value {
    let mut v = json!({ "mid": format!("0x{:02X}", f.mid), "name": xsens::mid_name(f.mid), "data": hex(f.data) });
    match (f.mid, f.data.len()) {
        (xsens::mid::SET_OUTPUT_MODE, 2) => *mode = u16::from_be_bytes([f.data[0], f.data[1]]),
        (xsens::mid::SET_OUTPUT_SETTINGS, 4) => {
            *settings = u32::from_be_bytes([f.data[0], f.data[1], f.data[2], f.data[3]])
        }
        (xsens::mid::ERROR, 1) => v["error_code"] = json!(f.data[0]),
        _ => {}
    }
    if f.mid == xsens::mid::ERROR && f.data.len() == 1 {
        v["error_name"] = json!(xsens::error_name(f.data[0]));
    }
    if f.mid == xsens::mid::MT_DATA {
        match xsens::parse_mtdata(f.data, *mode, *settings) {
            Ok(m) => {
                match m.orientation {
                    Some(Orientation::Euler {
                        roll_deg,
                        pitch_deg,
                        yaw_deg,
                    }) => {
                        v["roll_deg"] = json!(roll_deg);
                        v["pitch_deg"] = json!(pitch_deg);
                        v["yaw_deg"] = json!(yaw_deg);
                    }
                    Some(Orientation::Quaternion(q)) => v["quaternion"] = json!(q),
                    Some(Orientation::Matrix(mx)) => v["matrix"] = json!(mx),
                    None => {}
                }
                if let Some(c) = m.sample_counter {
                    v["sample_counter"] = json!(c);
                }
                for (k, x) in [("acc", m.acc), ("gyr", m.gyr), ("mag", m.mag)] {
                    if let Some(x) = x {
                        v[k] = json!(x);
                    }
                }
                if let Some(t) = m.temperature {
                    v["temperature"] = json!(t);
                }
            }
            Err(e) => v["mtdata_error"] = json!(e.to_string()),
        }
    }
    v
}

/// Decodes a raw RS232 capture of the Xsens MTi as it is read. `mode` and `settings` are the
/// configuration MTData is read with; SetOutputMode / SetOutputSettings frames in the capture
/// update them.
pub fn decode_imu(
    input: &mut dyn Read,
    mut mode: u16,
    mut settings: u32,
    out: &mut dyn Write,
) -> std::io::Result<Summary> {
    let mut d = MtDecoder::new();
    let mut feed = |d: &mut MtDecoder, bytes: &[u8], events: &mut Vec<Decoded>| {
        d.feed(bytes, |e| {
            events.push(match e {
                MtEvent::Frame(f) => Decoded::Line(mt_json(&f, &mut mode, &mut settings)),
                MtEvent::Error(e) => Decoded::Error(e.to_string()),
            })
        });
    };
    stream_bytes(input, &mut d, &mut feed, &|d| d.stats().skipped_bytes, out)?;
    let st = d.stats();
    Ok(Summary {
        frames: st.frames,
        errors: st.errors,
        resyncs: st.resyncs,
        lost_packets: 0,
    })
}

/// Builds CAN frames for `aaubot encode can WHAT [options]`; returns candump lines.
pub fn encode_can(
    what: &str,
    opt: &dyn Fn(&str) -> Option<String>,
    map: &EposMap,
) -> Result<Vec<String>, String> {
    let num = |name: &str| -> Result<Option<i64>, String> {
        opt(name).map(|s| parse_int(&s)).transpose()
    };
    let need = |name: &str| -> Result<i64, String> {
        num(name)?.ok_or_else(|| format!("`encode can {what}` needs --{name}"))
    };
    let node = |v: i64| {
        u8::try_from(v)
            .ok()
            .filter(|n| (1..=127).contains(n))
            .ok_or_else(|| format!("node {v} outside 1-127"))
    };
    let bus_of = |n: u8| map.axis(n).map_or(0, |a| a.bus);
    let line = |bus: u8, f: &CanFrame| format_candump(0.0, &format!("can{bus}"), f);
    let enc = |m: &CanMessage| canopen::encode(m).map_err(|e| e.to_string());
    match what {
        "sync" => Ok((1..=5)
            .map(|b| line(b, &enc(&CanMessage::Sync).expect("sync encodes")))
            .collect()),
        "nmt-start" | "nmt-stop" | "nmt-reset" | "nmt-preop" => {
            let command = match what {
                "nmt-start" => canopen::nmt::START,
                "nmt-stop" => canopen::nmt::STOP,
                "nmt-reset" => canopen::nmt::RESET_NODE,
                _ => canopen::nmt::PRE_OPERATIONAL,
            };
            let n = num("node")?.unwrap_or(0);
            let target = u8::try_from(n).map_err(|_| format!("node {n} outside 0-127"))?;
            let f = enc(&CanMessage::Nmt {
                command,
                node: target,
            })?;
            Ok((1..=5).map(|b| line(b, &f)).collect())
        }
        "controlword" => {
            let v =
                u16::try_from(need("value")?).map_err(|_| "controlword is 16 bits".to_string())?;
            let f = enc(&CanMessage::Controlword(v))?;
            Ok((1..=5).map(|b| line(b, &f)).collect())
        }
        "velocity" | "position" | "current" => {
            let kind = match what {
                "velocity" => CommandKind::Velocity,
                "position" => CommandKind::Position,
                _ => CommandKind::Current,
            };
            let spec = opt("joints")
                .ok_or("needs --joints J=VALUE,... (joint number = rad/s, rad or A)")?;
            let mut lines = Vec::new();
            let mut frames: Vec<(u16, canopen::Command)> = Vec::new();
            for part in spec.split(',') {
                let (j, v) = part.split_once('=').ok_or_else(|| {
                    format!(
                        "{}: expected JOINT=VALUE",
                        aaubot_core::limits::echo_quoted(part)
                    )
                })?;
                let j: usize = j.trim().parse().map_err(|_| {
                    format!(
                        "{} is not a joint number",
                        aaubot_core::limits::echo_quoted(j)
                    )
                })?;
                let v: f64 = v
                    .trim()
                    .parse()
                    .ok()
                    .filter(|x: &f64| x.is_finite())
                    .ok_or_else(|| {
                        format!(
                            "{} is not a finite number",
                            aaubot_core::limits::echo_quoted(v)
                        )
                    })?;
                let axis = map
                    .axes()
                    .find(|a| a.joint + 1 == j && !a.second_motor)
                    .ok_or_else(|| format!("joint {j} has no drive"))?;
                let (cob, slot) = canopen::command_slot(kind, axis.node)
                    .ok_or_else(|| format!("no RxPDO for EPOS {}", axis.node))?;
                let raw = match kind {
                    CommandKind::Velocity => map.velocity_rpm(axis, v),
                    CommandKind::Position => map.position_qc(axis, v),
                    CommandKind::Current => i32::from(map.current_ma(axis, v)),
                };
                let entry = match frames.iter_mut().find(|(c, _)| *c == cob) {
                    Some(e) => e,
                    None => {
                        let nodes = canopen::command_pdos(kind)
                            .find(|(c, _)| *c == cob)
                            .map(|(_, n)| n)
                            .unwrap_or(&[]);
                        let mut c = canopen::Command {
                            kind,
                            cob_id: cob,
                            count: nodes.len() as u8,
                            nodes: [0; 4],
                            raw: [0; 4],
                        };
                        c.nodes[..nodes.len()].copy_from_slice(nodes);
                        frames.push((cob, c));
                        frames.last_mut().expect("just pushed")
                    }
                };
                entry.1.raw[slot] = raw;
            }
            for (_, c) in &frames {
                let f = enc(&CanMessage::Command(*c))?;
                lines.push(line(bus_of(c.nodes[0]), &f));
            }
            Ok(lines)
        }
        "sdo-read" | "sdo-write" => {
            let n = node(need("node")?)?;
            let index =
                u16::try_from(need("index")?).map_err(|_| "index is 16 bits".to_string())?;
            let sub = u8::try_from(num("sub")?.unwrap_or(0))
                .map_err(|_| "sub-index is 8 bits".to_string())?;
            let sdo = if what == "sdo-read" {
                Sdo::Upload { index, sub }
            } else {
                let size = u8::try_from(num("size")?.unwrap_or(4))
                    .ok()
                    .filter(|s| (1..=4).contains(s))
                    .ok_or("--size is 1-4")?;
                let v = need("value")?;
                // The value must fit the size: 0x1FFFF in 2 bytes is refused, not cut; a
                // negative value is its two's complement in `size` bytes.
                let bits = 8 * u32::from(size);
                let (lo, hi) = (-(1i64 << (bits - 1)), (1i64 << bits) - 1);
                if !(lo..=hi).contains(&v) {
                    return Err(format!(
                        "--value {v} does not fit --size {size} bytes ({lo}..={hi})"
                    ));
                }
                Sdo::Download {
                    index,
                    sub,
                    size,
                    value: (v as u64 & ((1u64 << bits) - 1)) as u32,
                }
            };
            Ok(vec![line(
                bus_of(n),
                &enc(&CanMessage::Sdo {
                    node: n,
                    request: true,
                    sdo,
                })?,
            )])
        }
        other => Err(format!(
            "unknown CAN frame {other:?}: sync, nmt-start, nmt-stop, nmt-reset, nmt-preop, controlword, velocity, position, current, sdo-read, sdo-write"
        )),
    }
}

/// Builds Lorenz bytes for `aaubot encode fts WHAT [options]`.
pub fn encode_fts(what: &str, opt: &dyn Fn(&str) -> Option<String>) -> Result<Vec<u8>, String> {
    let num = |name: &str, default: i64| -> Result<i64, String> {
        opt(name).map_or(Ok(default), |s| parse_int(&s))
    };
    let byte = |name: &str, default: i64| -> Result<u8, String> {
        u8::try_from(num(name, default)?).map_err(|_| format!("--{name} is one byte"))
    };
    let rx = byte("rx", 1)?;
    let tx = byte("tx", i64::from(lorenz::HOST_ADDRESS))?;
    let tel = match what {
        "hello" => Telegram::new(lorenz::cmd::HELLO, rx, tx, &[]),
        "read-raw" => Telegram::new(lorenz::cmd::READ_RAW, rx, tx, &[]),
        "ack" => Telegram::new(lorenz::cmd::ACK, rx, tx, &[]),
        "start-sosm" => {
            let rate = num("rate", 1250)?;
            let hz = u32::try_from(rate).map_err(|_| "rate must be positive".to_string())?;
            Some(
                Telegram::start_streaming(rx, hz)
                    .ok_or_else(|| format!("{rate} Hz: 5000 / rate must be an integer 1-255"))?,
            )
        }
        "telegram" => {
            let cmd = byte("cmd", -1)
                .map_err(|_| "`encode fts telegram` needs --cmd BYTE".to_string())?;
            let data = opt("data")
                .map(|s| parse_hex_bytes(&s))
                .transpose()?
                .unwrap_or_default();
            Telegram::new(cmd, rx, tx, &data)
        }
        "sosm" => {
            let word = |name: &str| -> Result<i16, String> {
                i16::try_from(num(name, 0)?).map_err(|_| format!("--{name} is int16"))
            };
            let p = SosmPacket {
                sync: byte("sync", 0)?,
                a: word("a")?,
                b: Some(word("b")?),
            };
            let mut buf = [0u8; 10];
            let n = p.encode(&mut buf);
            return Ok(buf[..n].to_vec());
        }
        other => {
            return Err(format!(
                "unknown FTS frame {other:?}: hello, read-raw, ack, start-sosm, telegram, sosm"
            ));
        }
    }
    .ok_or("more than 255 data bytes")?;
    let mut buf = [0u8; lorenz::MAX_WIRE_LEN];
    let n = tel.encode(&mut buf);
    Ok(buf[..n].to_vec())
}

/// Builds Xsens bytes for `aaubot encode imu WHAT [options]`.
pub fn encode_imu(what: &str, opt: &dyn Fn(&str) -> Option<String>) -> Result<Vec<u8>, String> {
    let num = |name: &str| -> Result<Option<i64>, String> {
        opt(name).map(|s| parse_int(&s)).transpose()
    };
    let real = |name: &str| -> Result<f32, String> {
        opt(name).map_or(Ok(0.0), |s| {
            s.parse::<f32>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or(format!("--{name} {s:?} is not a finite number"))
        })
    };
    let frame = match what {
        "goto-config" => MtFrame::new(xsens::mid::GOTO_CONFIG, &[]),
        "goto-measurement" => MtFrame::new(xsens::mid::GOTO_MEASUREMENT, &[]),
        "req-data" => MtFrame::new(xsens::mid::REQ_DATA, &[]),
        "set-period" => {
            let rate: f64 = opt("rate").ok_or("`encode imu set-period` needs --rate HZ (100-512)")?.parse().map_err(|_| "--rate is a number")?;
            let p = xsens::period_for_rate(rate).ok_or_else(|| format!("{rate} Hz is outside 100-512 Hz"))?;
            MtFrame::new(xsens::mid::SET_PERIOD, &p.to_be_bytes())
        }
        "set-output-mode" => {
            let v = u16::try_from(num("value")?.ok_or("needs --value")?).map_err(|_| "output mode is 16 bits")?;
            MtFrame::new(xsens::mid::SET_OUTPUT_MODE, &v.to_be_bytes())
        }
        "set-output-settings" => {
            let v = u32::try_from(num("value")?.ok_or("needs --value")?).map_err(|_| "output settings are 32 bits")?;
            MtFrame::new(xsens::mid::SET_OUTPUT_SETTINGS, &v.to_be_bytes())
        }
        "mtdata" => {
            let counter = num("counter")?.map(|c| u16::try_from(c).map_err(|_| "--counter is 16 bits")).transpose()?;
            let d = xsens::MtData {
                orientation: Some(Orientation::Euler { roll_deg: real("roll")?, pitch_deg: real("pitch")?, yaw_deg: real("yaw")? }),
                sample_counter: counter,
                ..Default::default()
            };
            let settings = if counter.is_some() { 0x05 } else { 0x04 };
            let mut buf = [0u8; xsens::MAX_DATA];
            let n = xsens::encode_mtdata(&d, 0x0004, settings, &mut buf).map_err(|e| e.to_string())?;
            MtFrame::new(xsens::mid::MT_DATA, &buf[..n])
        }
        other => return Err(format!("unknown IMU frame {}: goto-config, goto-measurement, req-data, set-period, set-output-mode, set-output-settings, mtdata", aaubot_core::limits::echo_quoted(other))),
    }
    .ok_or("payload too long")?;
    let mut buf = [0u8; xsens::MAX_FRAME];
    let n = frame.encode(&mut buf);
    Ok(buf[..n].to_vec())
}
