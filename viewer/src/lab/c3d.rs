//! A C3D writer (the biomechanics file format gait labs exchange: C3D User Guide, c3d.org):
//! 3D points, analog channels, force platforms and events, Intel byte order, floating-point
//! data. Written here rather than through a crate: the one pure-Rust C3D crate (c3dio) reads
//! well but its writer's handling of FORCE_PLATFORM and EVENT parameters could not be checked
//! offline; this writer is ~300 lines and the tests read its files back with ezc3d, the
//! reference C++ reader (`python/tests/test_c3d.py`).

/// One force platform (type 2: Fx, Fy, Fz, Mx, My, Mz about the plate's origin, in plate axes).
#[derive(Clone, Debug, PartialEq)]
pub struct ForcePlatform {
    /// The four corners in the lab [point units], in the C3D order: the plate's +x+y, -x+y,
    /// -x-y, +x-y quadrants, so that tools build its axes from them.
    pub corners: [[f32; 3]; 4],
    /// From the plate's centre to its measuring origin, in plate axes [point units].
    pub origin: [f32; 3],
    /// The six analog channels (1-based) that carry Fx, Fy, Fz, Mx, My, Mz.
    pub channels: [u16; 6],
}

/// An event (the EVENT group).
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// `Left`, `Right` or `General`.
    pub context: String,
    /// `Foot Strike`, `Foot Off`, ...
    pub label: String,
    /// Time from the first frame [s].
    pub time_s: f64,
}

/// What a C3D file holds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct C3d {
    /// Point (marker) frame rate [Hz].
    pub point_rate_hz: f32,
    /// Point units (`mm`).
    pub point_units: String,
    /// Point labels and their descriptions.
    pub point_labels: Vec<(String, String)>,
    /// Per frame, per point: x, y, z [point units].
    pub points: Vec<Vec<[f32; 3]>>,
    /// Analog channel labels, descriptions and units.
    pub analog_labels: Vec<(String, String, String)>,
    /// Per frame, per channel (one analog sample per point frame).
    pub analog: Vec<Vec<f32>>,
    /// Force platforms.
    pub platforms: Vec<ForcePlatform>,
    /// Events.
    pub events: Vec<Event>,
    /// MANUFACTURER:SOFTWARE.
    pub software: String,
    /// PROCESSING:Bodymass [kg], where gait tools (Vicon's Plug-in Gait) read the subject's
    /// mass to normalise forces and moments.
    pub body_mass_kg: f32,
}

/// The most frames a file holds here (POINT:FRAMES is a 16-bit integer).
pub const MAX_FRAMES: usize = 32_767;

const BLOCK: usize = 512;

/// A parameter's value.
enum Value {
    Int(Vec<i16>, Vec<u8>),
    Float(Vec<f32>, Vec<u8>),
    Text(Vec<String>),
}

/// Parameters of one group, in order.
struct Group {
    name: &'static str,
    params: Vec<(&'static str, Value)>,
}

fn text_param(strings: &[String]) -> Value {
    Value::Text(strings.to_vec())
}

impl Value {
    /// Type byte, dimensions and data bytes.
    fn encode(&self) -> (i8, Vec<u8>, Vec<u8>) {
        match self {
            Value::Int(v, dims) => (
                2,
                dims.clone(),
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ),
            Value::Float(v, dims) => (
                4,
                dims.clone(),
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ),
            Value::Text(strings) => {
                let width = strings.iter().map(String::len).max().unwrap_or(0).max(1);
                let mut data = Vec::new();
                for s in strings {
                    let mut b = s.as_bytes().to_vec();
                    b.resize(width, b' ');
                    data.extend(b);
                }
                let dims = if strings.len() == 1 {
                    vec![width as u8]
                } else {
                    vec![width as u8, strings.len() as u8]
                };
                (-1, dims, data)
            }
        }
    }
}

fn scalar_int(v: i16) -> Value {
    Value::Int(vec![v], vec![])
}
fn scalar_float(v: f32) -> Value {
    Value::Float(vec![v], vec![])
}

impl C3d {
    /// Checks that the parts agree (frame and channel counts, labels that fit the format).
    fn check(&self) -> Result<(), String> {
        let frames = self.points.len();
        if frames == 0 || frames > MAX_FRAMES {
            return Err(format!("c3d: {frames} frames; 1..={MAX_FRAMES}"));
        }
        if !(self.point_rate_hz.is_finite() && self.point_rate_hz > 0.0) {
            return Err(format!("c3d: point rate {}", self.point_rate_hz));
        }
        if self
            .points
            .iter()
            .any(|f| f.len() != self.point_labels.len())
        {
            return Err("c3d: a frame's point count differs from the labels".into());
        }
        if self.analog.len() != frames && !self.analog_labels.is_empty() {
            return Err("c3d: analog frames differ from point frames".into());
        }
        if self
            .analog
            .iter()
            .any(|f| f.len() != self.analog_labels.len())
        {
            return Err("c3d: a frame's channel count differs from the labels".into());
        }
        let n = self
            .point_labels
            .len()
            .max(self.analog_labels.len())
            .max(self.events.len());
        if n > 255 {
            return Err(format!("c3d: {n} labels; at most 255 per parameter"));
        }
        let long = self
            .point_labels
            .iter()
            .flat_map(|(a, b)| [a, b])
            .chain(self.analog_labels.iter().flat_map(|(a, b, c)| [a, b, c]))
            .chain(self.events.iter().flat_map(|e| [&e.context, &e.label]))
            .any(|s| s.len() > 255 || !s.is_ascii());
        if long {
            return Err("c3d: a label is not ASCII or longer than 255".into());
        }
        for p in &self.platforms {
            if p.channels
                .iter()
                .any(|&c| c == 0 || usize::from(c) > self.analog_labels.len())
            {
                return Err("c3d: a platform channel is not an analog channel".into());
            }
        }
        Ok(())
    }

    fn groups(&self, data_start_block: u16) -> Vec<Group> {
        let frames = self.points.len();
        let labels: Vec<String> = self.point_labels.iter().map(|l| l.0.clone()).collect();
        let descs: Vec<String> = self.point_labels.iter().map(|l| l.1.clone()).collect();
        let channels = self.analog_labels.len();
        let a_labels: Vec<String> = self.analog_labels.iter().map(|l| l.0.clone()).collect();
        let a_descs: Vec<String> = self.analog_labels.iter().map(|l| l.1.clone()).collect();
        let a_units: Vec<String> = self.analog_labels.iter().map(|l| l.2.clone()).collect();
        let np = self.platforms.len();
        let mut corners = Vec::new();
        let mut origins = Vec::new();
        let mut chans = Vec::new();
        for p in &self.platforms {
            corners.extend(p.corners.iter().flatten());
            origins.extend(p.origin);
            chans.extend(p.channels.iter().map(|&c| c as i16));
        }
        let ne = self.events.len();
        let mut times = Vec::new();
        for e in &self.events {
            // (minutes, seconds), as Vicon writes them.
            times.extend([0.0, e.time_s as f32]);
        }
        let events = |f: fn(&Event) -> String| self.events.iter().map(f).collect::<Vec<_>>();
        let mut groups = vec![
            Group {
                name: "POINT",
                params: vec![
                    ("USED", scalar_int(self.point_labels.len() as i16)),
                    ("SCALE", scalar_float(-0.1)),
                    ("RATE", scalar_float(self.point_rate_hz)),
                    ("DATA_START", scalar_int(data_start_block as i16)),
                    ("FRAMES", scalar_int(frames as i16)),
                    ("LABELS", text_param(&labels)),
                    ("DESCRIPTIONS", text_param(&descs)),
                    ("UNITS", text_param(std::slice::from_ref(&self.point_units))),
                ],
            },
            Group {
                name: "ANALOG",
                params: vec![
                    ("USED", scalar_int(channels as i16)),
                    ("RATE", scalar_float(self.point_rate_hz)),
                    ("GEN_SCALE", scalar_float(1.0)),
                    (
                        "SCALE",
                        Value::Float(vec![1.0; channels], vec![channels as u8]),
                    ),
                    (
                        "OFFSET",
                        Value::Int(vec![0; channels], vec![channels as u8]),
                    ),
                    ("LABELS", text_param(&a_labels)),
                    ("DESCRIPTIONS", text_param(&a_descs)),
                    ("UNITS", text_param(&a_units)),
                ],
            },
            Group {
                name: "FORCE_PLATFORM",
                params: vec![
                    ("USED", scalar_int(np as i16)),
                    ("TYPE", Value::Int(vec![2; np], vec![np as u8])),
                    ("ZERO", Value::Int(vec![1, 0], vec![2])),
                    ("CORNERS", Value::Float(corners, vec![3, 4, np as u8])),
                    ("ORIGIN", Value::Float(origins, vec![3, np as u8])),
                    ("CHANNEL", Value::Int(chans, vec![6, np as u8])),
                ],
            },
            Group {
                name: "EVENT",
                params: vec![
                    ("USED", scalar_int(ne as i16)),
                    ("CONTEXTS", text_param(&events(|e| e.context.clone()))),
                    ("LABELS", text_param(&events(|e| e.label.clone()))),
                    ("TIMES", Value::Float(times, vec![2, ne as u8])),
                ],
            },
            Group {
                name: "MANUFACTURER",
                params: vec![
                    ("COMPANY", text_param(&["AAU-BOT1 simulator".to_string()])),
                    ("SOFTWARE", text_param(std::slice::from_ref(&self.software))),
                ],
            },
            Group {
                name: "PROCESSING",
                params: vec![("Bodymass", scalar_float(self.body_mass_kg))],
            },
        ];
        // No events, no EVENT group: a zero dimension is not portable.
        if ne == 0 {
            groups.retain(|g| g.name != "EVENT");
        }
        groups
    }

    /// The parameter section's items (without its 4-byte header): per group and parameter its
    /// name part (name length, id, name), the 16-bit offset to the next item (0 after the
    /// last, which ends the section), and the rest (type, dimensions, data, description).
    fn parameter_items(&self, data_start_block: u16) -> Vec<u8> {
        let mut items: Vec<(Vec<u8>, Vec<u8>)> = Vec::new();
        for (g, group) in self.groups(data_start_block).iter().enumerate() {
            let id = (g + 1) as i8;
            let mut head = vec![group.name.len() as u8, (-id) as u8];
            head.extend(group.name.as_bytes());
            items.push((head, vec![0]));
            for (name, value) in &group.params {
                let (kind, dims, data) = value.encode();
                let mut head = vec![name.len() as u8, id as u8];
                head.extend(name.as_bytes());
                let mut rest = vec![kind as u8, dims.len() as u8];
                rest.extend(&dims);
                rest.extend(&data);
                rest.push(0);
                items.push((head, rest));
            }
        }
        let count = items.len();
        let mut out = Vec::new();
        for (i, (head, rest)) in items.into_iter().enumerate() {
            let offset = if i + 1 == count {
                0
            } else {
                (2 + rest.len()) as i16
            };
            out.extend(head);
            out.extend(offset.to_le_bytes());
            out.extend(rest);
        }
        out
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, String> {
        self.check()?;
        // The parameter section's length decides where the data start: measure it first
        // with a placeholder (its length does not depend on the block number).
        let items = self.parameter_items(0);
        let param_blocks = (4 + items.len()).div_ceil(BLOCK);
        if param_blocks > 255 {
            return Err("c3d: the parameters need more than 255 blocks".into());
        }
        let data_start = 2 + param_blocks as u16;
        let items = self.parameter_items(data_start);
        let frames = self.points.len();
        let channels = self.analog_labels.len();

        let mut out = vec![0u8; BLOCK];
        out[0] = 2;
        out[1] = 0x50;
        let mut word = |w: usize, v: i16| out[2 * w..2 * w + 2].copy_from_slice(&v.to_le_bytes());
        word(1, self.point_labels.len() as i16);
        word(2, channels as i16);
        word(3, 1);
        word(4, frames as i16);
        word(5, 0);
        word(8, data_start as i16);
        word(9, 1);
        word(147, 0);
        word(149, 12345);
        out[12..16].copy_from_slice(&(-0.1f32).to_le_bytes());
        out[20..24].copy_from_slice(&self.point_rate_hz.to_le_bytes());

        let mut params = vec![1u8, 0x50, param_blocks as u8, 84];
        params.extend(items);
        params.resize(param_blocks * BLOCK, 0);
        out.extend(params);

        for f in 0..frames {
            for p in &self.points[f] {
                for v in p {
                    out.extend(v.to_le_bytes());
                }
                out.extend(0f32.to_le_bytes()); // residual 0: a valid point
            }
            if channels > 0 {
                for v in &self.analog[f] {
                    out.extend(v.to_le_bytes());
                }
            }
        }
        let len = out.len().div_ceil(BLOCK) * BLOCK;
        out.resize(len, 0);
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> C3d {
        C3d {
            point_rate_hz: 100.0,
            point_units: "mm".into(),
            point_labels: vec![("RHEE".into(), "right heel".into())],
            points: vec![vec![[1.0, 2.0, 3.0]]; 3],
            analog_labels: (1..=6)
                .map(|i| (format!("F{i}"), String::new(), "N".into()))
                .collect(),
            analog: vec![vec![0.0; 6]; 3],
            platforms: vec![ForcePlatform {
                corners: [
                    [1.0, 1.0, 0.0],
                    [-1.0, 1.0, 0.0],
                    [-1.0, -1.0, 0.0],
                    [1.0, -1.0, 0.0],
                ],
                origin: [0.0; 3],
                channels: [1, 2, 3, 4, 5, 6],
            }],
            events: vec![Event {
                context: "Right".into(),
                label: "Foot Strike".into(),
                time_s: 0.01,
            }],
            software: "test".into(),
            body_mass_kg: 64.2,
        }
    }

    #[test]
    fn the_header_points_at_the_parameters_and_the_data() {
        let b = small().to_bytes().unwrap();
        assert_eq!(b.len() % BLOCK, 0);
        assert_eq!((b[0], b[1]), (2, 0x50));
        assert_eq!(b[BLOCK + 3], 84, "Intel");
        let data_start = i16::from_le_bytes([b[16], b[17]]) as usize;
        // The first frame's first coordinate sits at the data start.
        let x = f32::from_le_bytes(b[(data_start - 1) * BLOCK..][..4].try_into().unwrap());
        assert_eq!(x, 1.0);
    }

    #[test]
    fn inconsistent_parts_are_refused_by_name() {
        let mut c = small();
        c.points[1].clear();
        assert!(c.to_bytes().unwrap_err().contains("point count"));
        let mut c = small();
        c.platforms[0].channels[0] = 9;
        assert!(c.to_bytes().unwrap_err().contains("platform channel"));
        let mut c = small();
        c.points.clear();
        assert!(c.to_bytes().unwrap_err().contains("frames"));
    }
}
