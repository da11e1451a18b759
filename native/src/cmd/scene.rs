//! `aaubot scene`: what the renderer draws at time t, and a wireframe sketch.

use super::{JSON, PARAMS, load, load_gait, no_positionals, number, parse_opts};
use crate::CliError;
use crate::args::{OptSpec, usage};
use crate::files::SavePng;
use crate::{render, sketch};
use std::io::Write;

/// The options of `aaubot scene`.
pub const OPTS: &[OptSpec] = &[
    OptSpec {
        name: "source",
        short: None,
        takes_value: true,
        help: "trajectory (the planned gait replayed kinematically, default) or stand (the simulated robot holding its joints)",
    },
    OptSpec {
        name: "t",
        short: None,
        takes_value: true,
        help: "time in seconds (default 0)",
    },
    OptSpec {
        name: "gait",
        short: None,
        takes_value: true,
        help: "JSON gait parameters for --source trajectory",
    },
    OptSpec {
        name: "png",
        short: None,
        takes_value: true,
        help: "write a wireframe sketch (side, front, top) to FILE",
    },
    JSON,
    PARAMS,
];

/// Runs `aaubot scene` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, _err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("scene", argv, OPTS)?;
    no_positionals("scene", &a, OPTS)?;
    let model = load(&a)?;
    let t = number(&a, "t", 0.0, 0.0, 3600.0)?;
    // `trajectory` is the render scenario `walk` (the planned gait replayed kinematically).
    let scenario = match a.value("source").unwrap_or("trajectory") {
        "trajectory" => "walk",
        "stand" => "stand",
        other => {
            return Err(CliError::Usage(format!(
                "--source must be trajectory or stand, got {other:?}\n{}",
                usage(OPTS)
            )));
        }
    };
    let gait = load_gait(a.value("gait"))?;
    let mut run = render::SceneSource::new(scenario, &model, &gait).map_err(CliError::Failed)?;
    let scene = run.scene_at(t).map_err(CliError::Failed)?;
    let what = run.describe();
    if let Some(path) = a.value("png") {
        let caption = format!("t = {:.2} s, {what}", scene.time_s);
        sketch::sketch(&scene, 400, &caption)
            .save(std::path::Path::new(path))
            .map_err(|e| CliError::Failed(format!("{path}: cannot write: {e}")))?;
    }
    if a.has("json") {
        let mut v = sketch::scene_json(&scene);
        v["source"] = serde_json::Value::from(what);
        let _ = writeln!(out, "{v}");
    } else {
        let com = scene
            .marker(aaubot_core::scene::MarkerKind::Com)
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "scene at t = {:.2} s ({what}): {} link boxes, {} support polygon points, CoM ({:.3}, {:.3}, {:.3}) m, {} contact forces",
            scene.time_s,
            scene.links.len(),
            scene.support_polygon_m.len(),
            com.x,
            com.y,
            com.z,
            scene.contact_forces.len()
        );
    }
    Ok(())
}
