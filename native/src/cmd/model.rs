//! `aaubot model`: joint and link tables, total mass, zero-pose CoM.

use super::{JSON, PARAMS, io, load, no_positionals, parse_opts};
use crate::CliError;
use crate::args::OptSpec;
use crate::report;
use std::io::Write;

/// The options of `aaubot model`.
pub const OPTS: &[OptSpec] = &[JSON, PARAMS];

/// Runs `aaubot model` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, _err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("model", argv, OPTS)?;
    no_positionals("model", &a, OPTS)?;
    let model = load(&a)?;
    if a.has("json") {
        let text = serde_json::to_string_pretty(&report::model_json(&model))
            .map_err(|e| CliError::Failed(e.to_string()))?;
        writeln!(out, "{text}").map_err(io)
    } else {
        write!(out, "{}", report::model_text(&model)).map_err(io)
    }
}
