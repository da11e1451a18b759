//! `aaubot render`: PNG frames of a scenario drawn offscreen by the wgpu renderer (no window,
//! no display; Mesa's CPU driver where there is no GPU), plus a contact sheet.

use aaubot_core::kinematics::KinematicsData;
use aaubot_core::model::{NUM_JOINTS, RobotModel};
use aaubot_core::plant::{Plant, PlantOutputs, PlantSettings, PlantState};
use aaubot_core::scene::{Scene, Trails};
use aaubot_core::trajectory::{GaitParams, GaitPlan, InvalidReason};
use std::path::Path;

/// The scenarios `aaubot render` and `aaubot view` know.
pub const SCENARIOS: &[(&str, &str)] = &[
    (
        "walk",
        "the planned static gait, replayed kinematically (no dynamics until the Control issue lands)",
    ),
    (
        "stand",
        "the simulated robot standing with every joint held",
    ),
];

/// Produces the scene of a scenario at increasing times.
pub enum ScenarioRun {
    /// Kinematic replay of the gait plan.
    Walk {
        /// The plan.
        plan: Box<GaitPlan>,
        /// Sole height (the ground).
        ground_z_m: f64,
    },
    /// The plant holding its joints.
    Stand {
        /// The plant.
        plant: Box<Plant>,
        /// Its state.
        state: Box<PlantState>,
        /// Outputs of the last step.
        last: Box<PlantOutputs>,
    },
}

impl ScenarioRun {
    /// Starts scenario `name` (see [`SCENARIOS`]).
    pub fn new(name: &str, model: &RobotModel, gait: &GaitParams) -> Result<Self, String> {
        match name {
            "walk" => {
                let plan = GaitPlan::new(model, gait).map_err(|e| e.to_string())?;
                Ok(ScenarioRun::Walk {
                    plan: Box::new(plan),
                    ground_z_m: model.params().foot.sole_z_m,
                })
            }
            "stand" => {
                let plant =
                    Plant::new(model, PlantSettings::default()).map_err(|e| e.to_string())?;
                let state = plant.standing(&[0.0; NUM_JOINTS]);
                Ok(ScenarioRun::Stand {
                    plant: Box::new(plant),
                    state: Box::new(state),
                    last: Box::default(),
                })
            }
            other => {
                let names: Vec<&str> = SCENARIOS.iter().map(|s| s.0).collect();
                Err(format!(
                    "unknown scenario {other:?}; known: {}",
                    names.join(", ")
                ))
            }
        }
    }

    /// How the scenario is computed, for the output.
    pub fn describe(&self) -> &'static str {
        match self {
            ScenarioRun::Walk { .. } => SCENARIOS[0].1,
            ScenarioRun::Stand { .. } => SCENARIOS[1].1,
        }
    }

    /// Natural length [s]: one gait cycle, or 2 s of standing.
    pub fn default_seconds(&self) -> f64 {
        match self {
            ScenarioRun::Walk { plan, .. } => plan.cycle_s(),
            ScenarioRun::Stand { .. } => 2.0,
        }
    }

    /// The scene at time `t` (not before the previous call's time).
    pub fn scene_at(&mut self, t: f64) -> Result<Scene, String> {
        match self {
            ScenarioRun::Walk { plan, ground_z_m } => {
                let mut kin = KinematicsData::default();
                if let Err(i) = plan.sample(t, -1e9, &mut kin) {
                    if !matches!(i.reason, InvalidReason::Margin(_)) {
                        return Err(format!("no posture at t = {t:.2} s: {}", i.reason));
                    }
                }
                Scene::from_kinematics(plan.model(), &kin, t, *ground_z_m)
                    .map_err(|e| e.to_string())
            }
            ScenarioRun::Stand { plant, state, last } => {
                let reference = [0.0; NUM_JOINTS];
                while state.time_s < t - 0.5 * plant.settings().dt_s {
                    let i = plant.hold_currents(state, &reference, 2.0, 0.01);
                    **last = plant.step(state, &i);
                    if let Some(f) = plant.fall(state) {
                        return Err(format!(
                            "the robot fell at t = {:.2} s: {f:?}",
                            state.time_s
                        ));
                    }
                }
                Scene::from_plant(plant, state, last).map_err(|e| e.to_string())
            }
        }
    }
}

/// Encodes RGBA rows as PNG bytes.
pub fn rgba_png(width: u32, height: u32, rgba: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().expect("PNG header to memory");
        w.write_image_data(rgba).expect("PNG data to memory");
    }
    out
}

/// A grid of `frames` (RGBA, `width` x `height` each) shrunk by `shrink` (box filter),
/// `columns` per row.
pub fn contact_sheet(
    frames: &[Vec<u8>],
    width: u32,
    height: u32,
    shrink: u32,
    columns: u32,
) -> (u32, u32, Vec<u8>) {
    let (tw, th) = ((width / shrink).max(1), (height / shrink).max(1));
    let rows = (frames.len() as u32).div_ceil(columns).max(1);
    let (sw, sh) = (tw * columns, th * rows);
    let mut sheet = vec![255u8; (4 * sw * sh) as usize];
    for (n, f) in frames.iter().enumerate() {
        let (ox, oy) = ((n as u32 % columns) * tw, (n as u32 / columns) * th);
        for y in 0..th {
            for x in 0..tw {
                let mut acc = [0u32; 4];
                for dy in 0..shrink {
                    for dx in 0..shrink {
                        let (sx, sy) = (
                            (x * shrink + dx).min(width - 1),
                            (y * shrink + dy).min(height - 1),
                        );
                        let i = (4 * (sy * width + sx)) as usize;
                        for c in 0..4 {
                            acc[c] += u32::from(f[i + c]);
                        }
                    }
                }
                let o = (4 * ((oy + y) * sw + ox + x)) as usize;
                for c in 0..4 {
                    sheet[o + c] = (acc[c] / (shrink * shrink)) as u8;
                }
            }
        }
    }
    (sw, sh, sheet)
}

/// Frame settings of `aaubot render`.
pub struct RenderJob<'a> {
    /// Scenario name.
    pub scenario: &'a str,
    /// Length [s].
    pub seconds: Option<f64>,
    /// Frames per second.
    pub fps: f64,
    /// Frame size [px].
    pub width: u32,
    /// Frame size [px].
    pub height: u32,
    /// Camera preset.
    pub camera: aaubot_viewer::CameraPreset,
    /// Output folder.
    pub out_dir: &'a Path,
}

/// What a render produced.
pub struct RenderReport {
    /// Frames written.
    pub frames: usize,
    /// Seconds of scenario time.
    pub seconds: f64,
    /// Wall time spent rendering (GPU + readback) [s].
    pub render_s: f64,
    /// Adapter name.
    pub adapter: String,
    /// How the scenario was computed.
    pub source: &'static str,
}

/// Renders a scenario to numbered PNG frames and `contact_sheet.png`; `progress` gets a line
/// per tenth.
pub fn render_frames(
    model: &RobotModel,
    gait: &GaitParams,
    job: &RenderJob,
    progress: &mut dyn std::io::Write,
) -> Result<RenderReport, String> {
    let mut run = ScenarioRun::new(job.scenario, model, gait)?;
    let seconds = job.seconds.unwrap_or_else(|| run.default_seconds());
    let n = ((seconds * job.fps).floor() as usize + 1).max(1);
    std::fs::create_dir_all(job.out_dir)
        .map_err(|e| format!("{}: cannot create: {e}", job.out_dir.display()))?;
    let mut off =
        aaubot_viewer::Offscreen::new(job.width, job.height).map_err(|e| e.to_string())?;
    let mut trails = Trails::new(400);
    let every = n.div_ceil(16).max(1);
    let mut thumbs = Vec::new();
    let mut render_s = 0.0;
    for k in 0..n {
        let t = k as f64 / job.fps;
        let mut scene = run.scene_at(t)?;
        trails.push(&scene);
        trails.fill(&mut scene);
        let cam = aaubot_viewer::OrbitCamera::preset(job.camera, &scene).view();
        let started = std::time::Instant::now();
        let rgba = off.render(&scene, &cam).map_err(|e| e.to_string())?;
        render_s += started.elapsed().as_secs_f64();
        let path = job.out_dir.join(format!("frame_{k:05}.png"));
        std::fs::write(&path, rgba_png(job.width, job.height, &rgba))
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
        if k % every == 0 {
            thumbs.push(rgba);
        }
        if n >= 10 && k % (n / 10) == 0 {
            let _ = write!(progress, "\rrender: frame {} / {n}", k + 1);
        }
    }
    let _ = writeln!(progress);
    let shrink = (job.width / 320).max(1);
    let (sw, sh, sheet) = contact_sheet(&thumbs, job.width, job.height, shrink, 4);
    let path = job.out_dir.join("contact_sheet.png");
    std::fs::write(&path, rgba_png(sw, sh, &sheet))
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    Ok(RenderReport {
        frames: n,
        seconds,
        render_s,
        adapter: off.adapter_name(),
        source: run.describe(),
    })
}
