//! `aaubot render`: PNG frames drawn offscreen (no window, no GPU needed) + contact sheet.

use super::{
    CAMERA, JSON, PARAMS, PRESET, SET, camera_arg, config_arg, no_positionals, number, parse_opts,
};
use crate::CliError;
use crate::args::{OptSpec, usage};
use crate::render;
use std::io::Write;

/// The options of `aaubot render`.
pub const OPTS: &[OptSpec] = &[
    OptSpec {
        name: "scenario",
        short: None,
        takes_value: true,
        help: "walk (default: the planned gait, replayed kinematically), stand, dynamic-walk (the planned dynamic walk, replayed), or a closed-loop scenario of `aaubot run --list` (the simulated robot walking)",
    },
    OptSpec {
        name: "seconds",
        short: None,
        takes_value: true,
        help: "scenario time to render (default: one gait cycle; 2 s for stand)",
    },
    OptSpec {
        name: "fps",
        short: None,
        takes_value: true,
        help: "frames per second of scenario time (default 5)",
    },
    OptSpec {
        name: "size",
        short: None,
        takes_value: true,
        help: "frame size WxH in pixels (default 1280x720)",
    },
    CAMERA,
    OptSpec {
        name: "out",
        short: None,
        takes_value: true,
        help: "folder for frame_00000.png ... and contact_sheet.png",
    },
    OptSpec {
        name: "gait",
        short: None,
        takes_value: true,
        help: "JSON gait parameters for the walk scenario",
    },
    OptSpec {
        name: "overlay",
        short: None,
        takes_value: false,
        help: "draw the app's panels (playback, gait parameters, plots) into the frames",
    },
    OptSpec {
        name: "show",
        short: None,
        takes_value: true,
        help: "what the view draws, comma-separated: robot, inertia (Table 5.4's boxes with the link vectors), frames (link axes), shadow (default robot,shadow)",
    },
    PRESET,
    JSON,
    SET,
    PARAMS,
];

/// The `--show` list as layers; an unknown word is a usage error naming it.
fn layers_arg(a: &crate::args::Args) -> Result<aaubot_viewer::Layers, CliError> {
    match a.value("show") {
        None => Ok(aaubot_viewer::Layers::default()),
        Some(list) => {
            aaubot_viewer::Layers::parse(list).map_err(|e| CliError::Usage(format!("--show: {e}")))
        }
    }
}

/// Runs `aaubot render` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("render", argv, OPTS)?;
    no_positionals("render", &a, OPTS)?;
    let Some(out_dir) = a.value("out") else {
        return Err(CliError::Usage(format!(
            "`aaubot render` needs --out DIR\n{}",
            usage(OPTS)
        )));
    };
    let camera = camera_arg(&a)?;
    let size = a.value("size").unwrap_or("1280x720");
    let (width, height) = size
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
        .filter(|(w, h)| (16..=8192).contains(w) && (16..=8192).contains(h))
        .ok_or_else(|| {
            CliError::Usage(format!(
                "--size {size:?}: give WxH, each 16..8192 pixels (e.g. 1280x720)"
            ))
        })?;
    let fps = number(&a, "fps", 5.0, 0.1, 240.0)?;
    let seconds = match a.value("seconds") {
        Some(_) => Some(number(&a, "seconds", 1.0, 0.0, 3600.0)?),
        None => None,
    };
    // An unknown scenario has always failed the render (exit 1), as a scenario that falls does.
    let config = config_arg(&a, "walk").map_err(|e| match e {
        CliError::Usage(m) if m.starts_with("--scenario") => CliError::Failed(m),
        e => e,
    })?;
    let job = render::RenderJob {
        seconds,
        fps,
        width,
        height,
        camera,
        out_dir: std::path::Path::new(out_dir),
        overlay: a.has("overlay"),
        layers: layers_arg(&a)?,
    };
    let report = render::render_frames(&config, &job, err).map_err(CliError::Failed)?;
    let fps_rendered = report.frames as f64 / report.render_s.max(1e-9);
    if a.has("json") {
        let v = serde_json::json!({
            "frames": report.frames,
            "seconds": report.seconds,
            "source": report.source,
            "adapter": report.adapter,
            "render_fps": fps_rendered,
            "out": out_dir,
        });
        let _ = writeln!(out, "{v}");
    } else {
        let _ = writeln!(
            out,
            "{} frames ({:.1} s of {}) in {out_dir}/ with contact_sheet.png; {:.1} frames/s on {}",
            report.frames, report.seconds, report.source, fps_rendered, report.adapter
        );
    }
    Ok(())
}
