//! `aaubot export`: the model for Pinocchio / ROS (URDF) or MuJoCo (MJCF), or a closed-loop
//! walk for the gait lab (C3D: markers, force platforms, events).

use super::{PARAMS, PRESET, SET, config_arg, integer, io, load, parse_opts};
use crate::CliError;
use crate::args::{OptSpec, usage};
use crate::{export, files};
use std::io::Write;

/// The options of `aaubot export`.
pub const OPTS: &[OptSpec] = &[
    OptSpec {
        name: "out",
        short: Some("o"),
        takes_value: true,
        help: "write to FILE instead of standard output (c3d: required)",
    },
    OptSpec {
        name: "scenario",
        short: None,
        takes_value: true,
        help: "c3d, trc, mot: the closed-loop scenario walked (default ideal; pattern:NAME:SIDE:SEVERITY for a limp)",
    },
    OptSpec {
        name: "cycles",
        short: None,
        takes_value: true,
        help: "c3d: gait cycles recorded (default 1)",
    },
    OptSpec {
        name: "every",
        short: None,
        takes_value: true,
        help: "c3d: a frame every N control samples (default 1: 250 Hz at the default rate)",
    },
    PRESET,
    SET,
    PARAMS,
];

/// `aaubot export c3d|trc|mot`: walks the scenario and writes the recording as C3D, or its
/// markers (`.trc`) or ground reaction forces (`.mot`) for OpenSim.
fn c3d(a: &crate::args::Args, format: &str, err: &mut dyn Write) -> Result<(), CliError> {
    let path = a
        .value("out")
        .ok_or_else(|| CliError::Usage(format!("`aaubot export {format}` needs -o FILE")))?;
    files::check_output(path).map_err(|e| CliError::Usage(format!("-o: {e}")))?;
    let config = config_arg(a, "ideal")?;
    let cycles = integer(a, "cycles", 1, 1, 4)? as u32;
    let every = integer(a, "every", 1, 1, 100)? as usize;
    let started = std::time::Instant::now();
    let rec = crate::gait_lab::record(&config, cycles, every, err).map_err(CliError::Failed)?;
    let name = std::path::Path::new(path)
        .file_name()
        .map_or(String::new(), |n| n.to_string_lossy().into_owned());
    let bytes = match format {
        "trc" => crate::gait_lab::trc(&rec, &name).into_bytes(),
        "mot" => crate::gait_lab::mot(&rec, &name).into_bytes(),
        _ => rec.c3d.to_bytes().map_err(CliError::Failed)?,
    };
    files::write_atomic(path, &bytes).map_err(CliError::Failed)?;
    let _ = writeln!(
        err,
        "wrote {path} ({format}) from a walk of {} frames at {} Hz: {} markers, 2 force platforms, {} events; {} kB in {:.1} s{}",
        rec.c3d.points.len(),
        rec.c3d.point_rate_hz,
        rec.c3d.point_labels.len(),
        rec.events.len(),
        bytes.len() / 1000,
        started.elapsed().as_secs_f64(),
        rec.fell
            .map_or(String::new(), |f| format!("; the robot fell: {f}"))
    );
    Ok(())
}

/// Runs `aaubot export` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("export", argv, OPTS)?;
    if let [k] = a.positional.as_slice()
        && ["c3d", "trc", "mot"].contains(&k.as_str())
    {
        return c3d(&a, k, err);
    }
    let model = load(&a)?;
    let text = match a.positional.as_slice() {
        [k] if k == "urdf" => export::urdf(&model),
        [k] if k == "mjcf" => export::mjcf(&model),
        _ => {
            return Err(CliError::Usage(format!(
                "`aaubot export` needs one format, urdf, mjcf, c3d, trc or mot\n{}",
                usage(OPTS)
            )));
        }
    };
    match a.value("out") {
        Some(path) => {
            files::write_atomic(path, text).map_err(CliError::Failed)?;
            let _ = writeln!(err, "wrote {path}");
            Ok(())
        }
        None => write!(out, "{text}").map_err(io),
    }
}
