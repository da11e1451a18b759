//! `aaubot preset`: the configuration as the page's preset JSON: the defaults (the page's
//! opening: `ideal` on Table 7.3's gait), or with `--preset FILE` and `--set KEY=VALUE` on top.
//! What it prints, `aaubot run --preset` replays and the page's "load preset" reads.

use super::{
    GAIT, PARAMS, PRESET, SCENARIO_IDEAL, SET, config_arg, io, no_positionals, parse_opts,
};
use crate::CliError;
use crate::args::OptSpec;
use crate::files;
use std::io::Write;

/// The options of `aaubot preset`.
pub const OPTS: &[OptSpec] = &[
    SCENARIO_IDEAL,
    GAIT,
    PRESET,
    SET,
    PARAMS,
    OptSpec {
        name: "out",
        short: Some("o"),
        takes_value: true,
        help: "write the preset to FILE instead of standard output",
    },
];

/// Runs `aaubot preset` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, _err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("preset", argv, OPTS)?;
    no_positionals("preset", &a, OPTS)?;
    let config = config_arg(&a, "ideal")?;
    let json = config.preset_json() + "\n";
    match a.value("out") {
        Some(path) => {
            files::check_output(path).map_err(|e| CliError::Usage(format!("--out: {e}")))?;
            files::write_atomic(std::path::Path::new(path), json.as_bytes())
                .map_err(CliError::Failed)
        }
        None => out.write_all(json.as_bytes()).map_err(io),
    }
}
