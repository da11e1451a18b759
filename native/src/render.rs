//! `aaubot render`: PNG frames of a scenario drawn offscreen by the wgpu renderer (no window,
//! no display; Mesa's CPU driver where there is no GPU), plus a contact sheet.

use aaubot_core::model::RobotModel;
use aaubot_core::scene::Trails;
use aaubot_core::trajectory::GaitParams;
pub use aaubot_viewer::scenario::{SCENARIOS, ScenarioRun, scenarios};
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
    /// Draw the app's panels over the 3-D view.
    pub overlay: bool,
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
    let source = run.describe();
    let n = ((seconds * job.fps).floor() as usize + 1).max(1);
    std::fs::create_dir_all(job.out_dir)
        .map_err(|e| format!("{}: cannot create: {e}", job.out_dir.display()))?;
    let mut off =
        aaubot_viewer::Offscreen::new(job.width, job.height).map_err(|e| e.to_string())?;
    // With --overlay the app drives the scenario, so the panels and the picture agree.
    let mut app = job.overlay.then(|| {
        let mut app = aaubot_viewer::app::App::new(model.clone(), gait.clone());
        app.set_scenario(job.scenario);
        app.set_camera(job.camera);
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
        source,
    })
}
