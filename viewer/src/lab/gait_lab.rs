//! The simulated robot as a gait lab records a person: virtual markers of the Plug-in Gait
//! lower-body set on the robot's links, the two feet's contact forces as two force platforms,
//! and the gait events, written as C3D (`aaubot export c3d`).
//!
//! Lab frame: the gait's world frame (x forward, y left, z up), millimetres. Each foot walks on
//! its own long platform (the right foot on platform 1, the left on 2): the plates' axes
//! follow the C3D convention of a plate's z pointing down into it (x forward, y to the right),
//! and the channels carry the force the foot exerts on the plate and its moment about the
//! plate's surface centre, so a reader's CoP = (-My/Fz, Mx/Fz) lands under the foot.

use crate::lab::c3d::{C3d, Event, ForcePlatform};
use aaubot_core::config::Config;
use aaubot_core::kinematics::KinematicsData;
use aaubot_core::plant::CORNERS;
use aaubot_core::sim::ClosedLoop;
use aaubot_core::sim::gait_events::{EventSettings, GaitEvent, detect};
use glam::{DMat3, DVec3};

/// A marker: its Plug-in Gait name, description, and where it sits.
struct Marker {
    name: &'static str,
    description: &'static str,
    place: fn(&Placed) -> DVec3,
}

/// What one sample of the plant gives the markers.
struct Placed<'a> {
    kin: &'a KinematicsData,
    pelvis: (DMat3, DVec3),
    corners: &'a [DVec3; CORNERS],
}

// Joint indices (0-based) and links (Table 5.3, 5.4).
pub(crate) const J_ANKLE: [usize; 2] = [2, 11];
pub(crate) const J_KNEE: [usize; 2] = [3, 10];
pub(crate) const J_HIP: [usize; 2] = [4, 9];
pub(crate) const L_SHIN: [usize; 2] = [3, 11];
pub(crate) const L_THIGH: [usize; 2] = [4, 10];
pub(crate) const L_FOOT: [usize; 2] = [1, 13];
/// Contact points per foot, and the heel-back and ball points among them
/// (`PlantState::anchors`' order).
pub(crate) const PER_FOOT: usize = CORNERS / 2;
pub(crate) const HEEL_BACK: usize = 7;
const BALL: [usize; 2] = [4, 5];

/// Lateral offset of the skin markers from the joint axis [m] (outward: -y right, +y left).
const LATERAL_M: f64 = 0.06;

/// Outward along y for a side: -1 right, +1 left.
pub(crate) fn out(side: usize) -> f64 {
    if side == 0 { -1.0 } else { 1.0 }
}

fn lateral(kin: &KinematicsData, link: usize, at: DVec3, side: usize, m: f64) -> DVec3 {
    at + kin.link_rotation[link] * DVec3::new(0.0, out(side) * m, 0.0)
}

fn knee(p: &Placed, s: usize) -> DVec3 {
    lateral(
        p.kin,
        L_SHIN[s],
        p.kin.joint_origin[J_KNEE[s]],
        s,
        LATERAL_M,
    )
}
fn ankle(p: &Placed, s: usize) -> DVec3 {
    lateral(
        p.kin,
        L_SHIN[s],
        p.kin.joint_origin[J_ANKLE[s]],
        s,
        LATERAL_M,
    )
}
fn thigh(p: &Placed, s: usize) -> DVec3 {
    let mid = 0.5 * (p.kin.joint_origin[J_HIP[s]] + p.kin.joint_origin[J_KNEE[s]]);
    lateral(p.kin, L_THIGH[s], mid, s, LATERAL_M + 0.01)
}
fn tibia(p: &Placed, s: usize) -> DVec3 {
    let mid = 0.5 * (p.kin.joint_origin[J_KNEE[s]] + p.kin.joint_origin[J_ANKLE[s]]);
    lateral(p.kin, L_SHIN[s], mid, s, LATERAL_M)
}
/// The heel marker: 3 cm above the heel's back contact point.
fn heel(p: &Placed, s: usize) -> DVec3 {
    p.corners[s * PER_FOOT + HEEL_BACK]
        + p.kin.link_rotation[L_FOOT[s]] * DVec3::new(0.0, 0.0, 0.03)
}
/// The toe marker: over the second metatarsal head, 2 cm above the ball contact points.
fn toe(p: &Placed, s: usize) -> DVec3 {
    let ball = 0.5 * (p.corners[s * PER_FOOT + BALL[0]] + p.corners[s * PER_FOOT + BALL[1]]);
    ball + p.kin.link_rotation[L_FOOT[s]] * DVec3::new(0.0, 0.0, 0.02)
}
/// Anterior / posterior superior iliac spines on the pelvis (from its centre: 8 cm forward,
/// 12 cm to the side for the ASIS; 8 cm back, 5 cm to the side for the PSIS; 4 cm up).
fn iliac(p: &Placed, s: usize, front: bool) -> DVec3 {
    let (x, y) = if front { (0.08, 0.12) } else { (-0.08, 0.05) };
    p.pelvis.1 + p.pelvis.0 * DVec3::new(x, out(s) * y, 0.04)
}

const MARKERS: [Marker; 16] = [
    Marker {
        name: "LASI",
        description: "left anterior superior iliac spine",
        place: |p| iliac(p, 1, true),
    },
    Marker {
        name: "RASI",
        description: "right anterior superior iliac spine",
        place: |p| iliac(p, 0, true),
    },
    Marker {
        name: "LPSI",
        description: "left posterior superior iliac spine",
        place: |p| iliac(p, 1, false),
    },
    Marker {
        name: "RPSI",
        description: "right posterior superior iliac spine",
        place: |p| iliac(p, 0, false),
    },
    Marker {
        name: "LTHI",
        description: "left thigh, lateral",
        place: |p| thigh(p, 1),
    },
    Marker {
        name: "LKNE",
        description: "left knee, lateral epicondyle (knee axis)",
        place: |p| knee(p, 1),
    },
    Marker {
        name: "LTIB",
        description: "left shank, lateral",
        place: |p| tibia(p, 1),
    },
    Marker {
        name: "LANK",
        description: "left lateral malleolus (ankle axis)",
        place: |p| ankle(p, 1),
    },
    Marker {
        name: "LHEE",
        description: "left heel",
        place: |p| heel(p, 1),
    },
    Marker {
        name: "LTOE",
        description: "left second metatarsal head",
        place: |p| toe(p, 1),
    },
    Marker {
        name: "RTHI",
        description: "right thigh, lateral",
        place: |p| thigh(p, 0),
    },
    Marker {
        name: "RKNE",
        description: "right knee, lateral epicondyle (knee axis)",
        place: |p| knee(p, 0),
    },
    Marker {
        name: "RTIB",
        description: "right shank, lateral",
        place: |p| tibia(p, 0),
    },
    Marker {
        name: "RANK",
        description: "right lateral malleolus (ankle axis)",
        place: |p| ankle(p, 0),
    },
    Marker {
        name: "RHEE",
        description: "right heel",
        place: |p| heel(p, 0),
    },
    Marker {
        name: "RTOE",
        description: "right second metatarsal head",
        place: |p| toe(p, 0),
    },
];

/// The platforms: one per foot, 0.24 m wide and as long as the walk, centred on the foot's
/// line (y = 0 right, y = the feet distance left) [m].
fn platform_geometry(feet_distance_m: f64, length_m: f64) -> [(DVec3, [f64; 2]); 2] {
    let half = [0.5 * length_m, 0.12];
    let centre_x = 0.5 * length_m - 0.3;
    [
        (DVec3::new(centre_x, 0.0, 0.0), half),
        (DVec3::new(centre_x, feet_distance_m, 0.0), half),
    ]
}

/// Plate axes in the lab: x forward, y to the right, z down (columns).
fn plate_axes() -> DMat3 {
    DMat3::from_cols(DVec3::X, -DVec3::Y, -DVec3::Z)
}

/// A recording: the C3D contents and the events found.
pub struct Recording {
    /// The file's contents.
    pub c3d: C3d,
    /// Gait events from the feet's forces.
    pub events: Vec<GaitEvent>,
    /// The robot's weight [N].
    pub weight_n: f64,
    /// Why the run stopped early, if it fell.
    pub fell: Option<String>,
    /// Per frame, per foot (right, left): the ground's force on the foot [N] and its CoP [m]
    /// (zero when the foot carries under 1 % of the weight), lab frame: what OpenSim's
    /// external loads take.
    pub grf: Vec<[(DVec3, DVec3); 2]>,
}

/// Records the C3D contents of a closed loop sample by sample ([`C3dRecorder::observe`] after
/// each control step), so a front can step the walk a budget at a time (the page) or in one
/// loop ([`record`]).
pub struct C3dRecorder {
    c3d: C3d,
    geometry: [(DVec3, [f64; 2]); 2],
    every: usize,
    rate_hz: f64,
    weight_n: f64,
    observed: usize,
    forces: Vec<(f64, [f64; 2])>,
    grf: Vec<[(DVec3, DVec3); 2]>,
}

impl C3dRecorder {
    /// A recorder for `steps` control samples of `run` (of `config`), a frame every `every`;
    /// refused when the frames would not fit a C3D file.
    pub fn new(
        config: &Config,
        run: &ClosedLoop,
        steps: usize,
        every: usize,
    ) -> Result<Self, String> {
        let every = every.max(1);
        let rate = run.settings().control_rate_hz;
        let frames = steps / every;
        if frames > crate::lab::c3d::MAX_FRAMES {
            return Err(format!(
                "{frames} frames at {} Hz: a C3D file holds at most {}; fewer cycles or a lower frame rate (--every)",
                rate / every as f64,
                crate::lab::c3d::MAX_FRAMES
            ));
        }
        let model = run.plant().model();
        let weight_n = model.total_mass_kg * model.params().gravity_mps2;
        let walked_m = steps as f64 / rate / run.plan().cycle_s() * 2.0 * config.gait.step_length_m;
        let geometry = platform_geometry(config.gait.feet_distance_m, walked_m + 0.8);
        let mut c3d = C3d {
            point_rate_hz: (rate / every as f64) as f32,
            point_units: "mm".into(),
            point_labels: MARKERS
                .iter()
                .map(|m| (m.name.to_string(), m.description.to_string()))
                .collect(),
            body_mass_kg: model.total_mass_kg as f32,
            software: format!(
                "aaubot {} (scenario {})",
                env!("CARGO_PKG_VERSION"),
                config.scenario
            ),
            ..C3d::default()
        };
        add_platforms(&mut c3d, &geometry);
        Ok(Self {
            c3d,
            geometry,
            every,
            rate_hz: rate,
            weight_n,
            observed: 0,
            forces: Vec::with_capacity(steps),
            grf: Vec::with_capacity(frames),
        })
    }

    /// Records the sample `run` has just stepped.
    pub fn observe(&mut self, run: &ClosedLoop) {
        let (state, outputs) = (run.state(), run.outputs());
        self.forces.push((run.time_s(), outputs.foot_normal_n));
        self.observed += 1;
        if !self.observed.is_multiple_of(self.every) {
            return;
        }
        let kin = run.plant().kinematics(state);
        let corners = run.plant().contact_points(&kin);
        let placed = Placed {
            kin: &kin,
            pelvis: (state.base.rotation, state.base.translation),
            corners: &corners,
        };
        self.c3d.points.push(
            MARKERS
                .iter()
                .map(|m| ((m.place)(&placed) * 1000.0).as_vec3().to_array())
                .collect(),
        );
        let axes = plate_axes();
        let mut analog = Vec::with_capacity(12);
        for (p, (centre, _)) in self.geometry.iter().enumerate() {
            // The force on the plate is minus the ground's force on the foot.
            let (mut f, mut m) = (DVec3::ZERO, DVec3::ZERO);
            for c in p * PER_FOOT..(p + 1) * PER_FOOT {
                let on_plate = -outputs.corner_force_n[c];
                f += on_plate;
                m += ((corners[c] - *centre) * 1000.0).cross(on_plate);
            }
            let (f, m) = (axes.transpose() * f, axes.transpose() * m);
            analog.extend([f.x, f.y, f.z, m.x, m.y, m.z].map(|v| v as f32));
        }
        self.c3d.analog.push(analog);
        let weight_n = self.weight_n;
        self.grf.push(core::array::from_fn(|p| {
            let range = p * PER_FOOT..(p + 1) * PER_FOOT;
            let f: DVec3 = range.clone().map(|c| outputs.corner_force_n[c]).sum();
            if f.z < 0.01 * weight_n {
                return (f, DVec3::ZERO);
            }
            let cop: DVec3 = range
                .map(|c| corners[c] * outputs.corner_force_n[c].z)
                .sum::<DVec3>()
                / f.z;
            (f, DVec3::new(cop.x, cop.y, 0.0))
        }));
    }

    /// The recording of what was observed; `fell` says why the walk stopped early, if it did.
    pub fn finish(mut self, fell: Option<String>) -> Recording {
        let events = detect(&self.forces, self.weight_n, &EventSettings::default());
        // Event times from the first frame (which is at the first recorded sample).
        let t0 = self.forces.first().map_or(0.0, |f| f.0) + (self.every - 1) as f64 / self.rate_hz;
        self.c3d.events = events
            .iter()
            .map(|e| Event {
                context: e.context().to_string(),
                label: e.kind.c3d_label().to_string(),
                time_s: e.time_s - t0,
            })
            .collect();
        Recording {
            c3d: self.c3d,
            events,
            weight_n: self.weight_n,
            fell,
            grf: self.grf,
        }
    }
}

/// The two platforms' analog channels and FORCE_PLATFORM corners.
fn add_platforms(c3d: &mut C3d, geometry: &[(DVec3, [f64; 2]); 2]) {
    let axes = plate_axes();
    for (p, name) in ["1", "2"].iter().enumerate() {
        for (c, unit) in [
            ("Fx", "N"),
            ("Fy", "N"),
            ("Fz", "N"),
            ("Mx", "Nmm"),
            ("My", "Nmm"),
            ("Mz", "Nmm"),
        ] {
            let foot = if p == 0 { "right" } else { "left" };
            c3d.analog_labels.push((
                format!("{c}{name}"),
                format!("{foot} foot on plate {name}"),
                unit.to_string(),
            ));
        }
        let (centre, half) = geometry[p];
        let corner = |sx: f64, sy: f64| {
            let lab = centre + axes * DVec3::new(sx * half[0], sy * half[1], 0.0);
            (lab * 1000.0).as_vec3().to_array()
        };
        c3d.platforms.push(ForcePlatform {
            corners: [
                corner(1.0, 1.0),
                corner(-1.0, 1.0),
                corner(-1.0, -1.0),
                corner(1.0, -1.0),
            ],
            origin: [0.0; 3],
            channels: core::array::from_fn(|i| (6 * p + i + 1) as u16),
        });
    }
}

/// Records `cycles` gait cycles of `config`'s scenario at its control rate, a frame every
/// `every` control samples (`aaubot export c3d`); progress to `progress` every tenth.
pub fn record(
    config: &Config,
    cycles: u32,
    every: usize,
    progress: &mut dyn std::io::Write,
) -> Result<Recording, String> {
    let run: ClosedLoop = config.closed_loop().map_err(|e| e.to_string())?;
    let steps = (f64::from(cycles) * run.plan().cycle_s() * run.settings().control_rate_hz).round()
        as usize;
    let mut walk = crate::lab::walk::LabWalk::with_run(run, steps, false, Some((config, every)))?;
    walk.run_to_end(&mut |done, total| {
        let _ = writeln!(progress, "export c3d: {done:.0} of {total:.0} s");
    });
    let (_, recording) = walk.finish();
    recording.ok_or_else(|| "no C3D recorder".to_string())
}

/// Lab (x forward, y left, z up) to OpenSim's ground frame (X forward, Y up, Z right).
fn opensim(v: DVec3) -> DVec3 {
    DVec3::new(v.x, v.z, -v.y)
}

/// The markers as an OpenSim `.trc` (tab-separated, mm, OpenSim's axes: Y up, Z to the right).
pub fn trc(rec: &Recording, file_name: &str) -> String {
    let c = &rec.c3d;
    let n = c.points.len();
    let mut s = format!(
        "PathFileType\t4\t(X/Y/Z)\t{file_name}\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n{r}\t{r}\t{n}\t{m}\tmm\t{r}\t1\t{n}\nFrame#\tTime",
        r = c.point_rate_hz,
        m = c.point_labels.len()
    );
    for (name, _) in &c.point_labels {
        s.push_str(&format!("\t{name}\t\t"));
    }
    s.push_str("\n\t");
    for i in 1..=c.point_labels.len() {
        s.push_str(&format!("\tX{i}\tY{i}\tZ{i}"));
    }
    s.push_str("\n\n");
    for (f, frame) in c.points.iter().enumerate() {
        s.push_str(&format!(
            "{}\t{:.6}",
            f + 1,
            f as f64 / f64::from(c.point_rate_hz)
        ));
        for p in frame {
            let v = opensim(DVec3::new(p[0].into(), p[1].into(), p[2].into()));
            s.push_str(&format!("\t{:.4}\t{:.4}\t{:.4}", v.x, v.y, v.z));
        }
        s.push('\n');
    }
    s
}

/// The ground reaction forces as an OpenSim `.mot` for ExternalLoads: per foot (`r`, `l`) the
/// force on the foot [N], its point of application (the CoP) [m] and a zero torque, OpenSim's
/// axes.
pub fn mot(rec: &Recording, file_name: &str) -> String {
    let rate = f64::from(rec.c3d.point_rate_hz);
    let mut columns = vec!["time".to_string()];
    for side in ["r", "l"] {
        for q in ["v", "p"] {
            for a in ["x", "y", "z"] {
                columns.push(format!("ground_force_{side}_{q}{a}"));
            }
        }
    }
    for side in ["r", "l"] {
        for a in ["x", "y", "z"] {
            columns.push(format!("ground_torque_{side}_{a}"));
        }
    }
    let mut s = format!(
        "{file_name}\nversion=1\nnRows={}\nnColumns={}\ninDegrees=yes\nendheader\n{}\n",
        rec.grf.len(),
        columns.len(),
        columns.join("\t")
    );
    for (f, feet) in rec.grf.iter().enumerate() {
        s.push_str(&format!("{:.6}", f as f64 / rate));
        for (force, cop) in feet {
            for v in [opensim(*force), opensim(*cop)] {
                s.push_str(&format!("\t{:.6}\t{:.6}\t{:.6}", v.x, v.y, v.z));
            }
        }
        s.push_str(&"\t0".repeat(6));
        s.push('\n');
    }
    s
}
