//! `aaubot render`: PNG frames of a scenario drawn offscreen by the wgpu renderer (no window,
//! no display; Mesa's CPU driver where there is no GPU), plus a contact sheet.

use crate::files::SavePng;
use aaubot_core::config::Config;
pub use aaubot_core::config::source::{SCENARIOS, SceneSource, scenarios};
use aaubot_core::model::RobotModel;
use aaubot_core::scene::Trails;
use aaubot_core::trajectory::GaitParams;
use std::path::Path;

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
    /// Draw the app's panels over the 3-D view.
    pub overlay: bool,
    /// What the 3-D view draws (visual robot, inertia boxes, frames, shadow).
    pub layers: aaubot_viewer::Layers,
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
    pub source: String,
}

/// Removes the frames and contact sheet of an earlier render from `dir` (files named
/// `frame_NNNNN.png` and `contact_sheet.png` only; anything else stays), so that a shorter render
/// into the same folder does not leave old frames behind.
pub fn clear_old_frames(dir: &Path) -> Result<(), String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let frame = name
            .strip_prefix("frame_")
            .and_then(|r| r.strip_suffix(".png"))
            .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()));
        if frame || name == "contact_sheet.png" {
            std::fs::remove_file(e.path()).map_err(|err| {
                format!("{}: cannot remove an old frame: {err}", e.path().display())
            })?;
        }
    }
    Ok(())
}

/// Renders a scenario to numbered PNG frames and `contact_sheet.png`; `progress` gets a line
/// per tenth.
pub fn render_frames(
    config: &Config,
    job: &RenderJob,
    progress: &mut dyn std::io::Write,
) -> Result<RenderReport, String> {
    let mut run = SceneSource::of_config(config)?;
    let seconds = job.seconds.unwrap_or_else(|| run.default_seconds());
    let source = run.describe();
    let frames = (seconds * job.fps).floor() + 1.0;
    let max = aaubot_core::limits::MAX_RENDER_FRAMES;
    if !(frames.is_finite() && frames <= max as f64) {
        return Err(format!(
            "{seconds} s at {} fps is {frames} frames, more than {max} (limits::MAX_RENDER_FRAMES): shorten --seconds or lower --fps",
            job.fps
        ));
    }
    let n = (frames as usize).max(1);
    if job.out_dir.as_os_str().is_empty() {
        return Err("--out: an empty folder name".into());
    }
    std::fs::create_dir_all(job.out_dir)
        .map_err(|e| format!("{}: cannot create: {e}", job.out_dir.display()))?;
    clear_old_frames(job.out_dir)?;
    let mut off =
        aaubot_viewer::Offscreen::new(job.width, job.height).map_err(|e| e.to_string())?;
    off.set_layers(job.layers);
    // With --overlay the app drives the scenario, so the panels and the picture agree.
    let mut app = job.overlay.then(|| {
        let mut app = aaubot_viewer::app::App::with_config(config.clone());
        app.set_camera(job.camera);
        app.set_layers(job.layers);
        app
    });
    let ctx = egui::Context::default();
    let mut trails = Trails::new(400);
    let every = n.div_ceil(16).max(1);
    let mut thumbs = Vec::new();
    let mut render_s = 0.0;
    for k in 0..n {
        let t = k as f64 / job.fps;
        let mut scene = match app.as_mut() {
            Some(app) => app.seek(t).cloned().ok_or_else(|| {
                app.message
                    .clone()
                    .unwrap_or_else(|| format!("the scenario stopped before t = {t:.2} s"))
            })?,
            None => run.scene_at(t)?,
        };
        trails.push(&scene);
        trails.fill(&mut scene);
        let cam = aaubot_viewer::OrbitCamera::preset(job.camera, &scene).view();
        let started = std::time::Instant::now();
        let rgba = match app.as_mut() {
            Some(app) => off.render_app(app, &ctx),
            None => off.render(&scene, &cam),
        }
        .map_err(|e| e.to_string())?;
        render_s += started.elapsed().as_secs_f64();
        let path = job.out_dir.join(format!("frame_{k:05}.png"));
        crate::files::write_atomic(&path, rgba_png(job.width, job.height, &rgba))?;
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
    crate::files::write_atomic(&path, rgba_png(sw, sh, &sheet))?;
    Ok(RenderReport {
        frames: n,
        seconds,
        render_s,
        adapter: off.adapter_name(),
        source,
    })
}

/// Joints whose paths Figure 7.9 draws, per side (0-based indices of the thesis's joints):
/// ankle pitch (3 / 12), knee (4 / 11), hip pitch (5 / 10), arm (18 / 19).
const STEP_PATH_JOINTS: [(usize, usize, &str); 4] = [
    (2, 11, "ankle"),
    (3, 10, "knee"),
    (4, 9, "hip"),
    (17, 18, "shoulder"),
];

/// Figure 7.9: the planned gait's first step (0 s to the next touch-down), the robot drawn once
/// per second by the offscreen renderer from four fixed views (front, side, top, three-quarter),
/// the frames laid over each other (per pixel the darkest, so every pose shows), with the paths
/// of four joints per side (right green, left blue, as the thesis colours the legs) and the GCoM
/// (magenta, as the thesis draws it) over them. Writes one PNG of `2 * width` x `2 * height` pixels.
pub fn step_views(
    model: &RobotModel,
    gait: &GaitParams,
    width: u32,
    height: u32,
    path: &Path,
) -> Result<(), String> {
    use aaubot_core::kinematics::{KinematicsData, Root, center_of_mass, forward_kinematics};
    use aaubot_viewer::{CameraPreset, OrbitCamera};
    let plan = aaubot_core::trajectory::GaitPlan::new(model, gait).map_err(|e| e.to_string())?;
    let step = plan.params().step_s();
    let seconds = (step.floor() as usize).max(1);
    let mut run = SceneSource::new("walk", model, gait)?;
    let scenes = (0..=seconds)
        .map(|k| run.scene_at(k as f64))
        .collect::<Result<Vec<_>, _>>()?;
    // Joint and GCoM paths, 10 samples a second.
    let mut data = KinematicsData::default();
    let samples = seconds * 10;
    let mut right = vec![Vec::new(); STEP_PATH_JOINTS.len()];
    let mut left = vec![Vec::new(); STEP_PATH_JOINTS.len()];
    let mut gcom = Vec::new();
    for k in 0..=samples {
        let t = step * k as f64 / samples as f64;
        let q = plan
            .sample_checked(t, 0.0, &mut data)
            .map_err(|i| format!("the legs cannot reach at t = {t:.2} s: {}", i.reason))?
            .0
            .q;
        let foot = plan.target(t).right_foot;
        forward_kinematics(model, model.tree(Root::RightFoot), &foot, &q, &mut data);
        for (n, &(r, l, _)) in STEP_PATH_JOINTS.iter().enumerate() {
            right[n].push(data.joint_origin[r]);
            left[n].push(data.joint_origin[l]);
        }
        let c = center_of_mass(model, &data);
        gcom.push(aaubot_core::DVec3::new(c.x, c.y, scenes[0].ground_z_m));
    }
    let mut off = aaubot_viewer::Offscreen::new(width, height).map_err(|e| e.to_string())?;
    let views = [
        (CameraPreset::Front, "front"),
        (CameraPreset::Side, "side"),
        (CameraPreset::Top, "top"),
        (CameraPreset::Follow, "three-quarter"),
    ];
    let (w2, h2) = (2 * width as usize, 2 * height as usize);
    let mut sheet = crate::plot::Canvas::new(w2, h2);
    // Frame the whole step: the camera looks at the middle scene with the feet of both ends.
    let mut framing = scenes[seconds / 2].clone();
    for s in [&scenes[0], &scenes[seconds]] {
        framing.links.extend(s.links.iter().cloned());
    }
    for (v, (preset, name)) in views.iter().enumerate() {
        let cam = OrbitCamera::preset(*preset, &framing).view();
        let mut composite: Option<Vec<u8>> = None;
        for scene in &scenes {
            let rgba = off.render(scene, &cam).map_err(|e| e.to_string())?;
            match composite.as_mut() {
                None => composite = Some(rgba),
                Some(c) => c.iter_mut().zip(&rgba).for_each(|(a, b)| *a = (*a).min(*b)),
            }
        }
        let composite = composite.expect("at least one frame");
        let mut canvas =
            crate::plot::Canvas::from_rgba(width as usize, height as usize, &composite);
        let vp = cam.view_projection(width as f32 / height as f32);
        let project = |p: aaubot_core::DVec3| {
            let c = vp * glam::Vec4::new(p.x as f32, p.y as f32, p.z as f32, 1.0);
            let (x, y) = (c.x / c.w, c.y / c.w);
            (
                f64::from((x + 1.0) * 0.5) * f64::from(width),
                f64::from((1.0 - y) * 0.5) * f64::from(height),
            )
        };
        let mut draw = |pts: &[aaubot_core::DVec3], color| {
            let px: Vec<(f64, f64)> = pts.iter().map(|p| project(*p)).collect();
            canvas.polyline(&px, color, 2.0);
        };
        for n in 0..STEP_PATH_JOINTS.len() {
            draw(&right[n], crate::plot::colors::GREEN);
            draw(&left[n], crate::plot::colors::BLUE);
        }
        draw(&gcom, crate::plot::colors::MAGENTA);
        canvas.text(8.0, 8.0, name, crate::plot::colors::BLACK, 2);
        if v == 0 {
            let joints: Vec<&str> = STEP_PATH_JOINTS.iter().map(|j| j.2).collect();
            canvas.text(
                8.0,
                height as f64 - 14.0,
                &format!(
                    "0-{seconds} s, once a second; {} (R green, L blue), GCoM magenta",
                    joints.join(", ")
                ),
                crate::plot::colors::BLACK,
                1,
            );
        }
        let (ox, oy) = ((v % 2) * width as usize, (v / 2) * height as usize);
        let rgba = canvas.to_rgba();
        sheet.blit_rgba(ox, oy, width as usize, height as usize, &rgba);
    }
    sheet
        .save(path)
        .map_err(|e| format!("{}: {e}", path.display()))
}
