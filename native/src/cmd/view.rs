//! `aaubot view`: the app in a desktop window (needs a display).

use super::{
    CAMERA, GAIT, PARAMS, PRESET, SET, camera_arg, config_arg, integer, no_positionals, parse_opts,
};
use crate::CliError;
use crate::args::OptSpec;
use crate::view;
use std::io::Write;

/// The options of `aaubot view`.
pub const OPTS: &[OptSpec] = &[
    OptSpec {
        name: "scenario",
        short: None,
        takes_value: true,
        help: "walk (default), stand, or a closed-loop scenario of `aaubot run --list`",
    },
    CAMERA,
    OptSpec {
        name: "frames",
        short: None,
        takes_value: true,
        help: "close after N frames (smoke tests)",
    },
    GAIT,
    PRESET,
    SET,
    PARAMS,
];

/// Runs `aaubot view` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, _err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("view", argv, OPTS)?;
    no_positionals("view", &a, OPTS)?;
    let camera = camera_arg(&a)?;
    let frames = match a.value("frames") {
        Some(_) => Some(integer(&a, "frames", 1, 1, 1_000_000_000)?),
        None => None,
    };
    let config = config_arg(&a, "walk")?;
    let app = aaubot_viewer::app::App::with_config(config);
    let drawn = view::run_window(app, camera, frames).map_err(CliError::Failed)?;
    let _ = writeln!(out, "view: {drawn} frames drawn");
    Ok(())
}
