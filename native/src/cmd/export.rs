//! `aaubot export`: the model for Pinocchio / ROS (URDF) or MuJoCo (MJCF).

use super::{PARAMS, io, load, parse_opts};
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
        help: "write to FILE instead of standard output",
    },
    PARAMS,
];

/// Runs `aaubot export` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("export", argv, OPTS)?;
    let model = load(&a)?;
    let text = match a.positional.as_slice() {
        [k] if k == "urdf" => export::urdf(&model),
        [k] if k == "mjcf" => export::mjcf(&model),
        _ => {
            return Err(CliError::Usage(format!(
                "`aaubot export` needs one format, urdf or mjcf\n{}",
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
