//! `aaubot bench`: median time per call of the key loops.

use super::{JSON, io, no_positionals, parse_opts};
use crate::CliError;
use crate::args::OptSpec;
use crate::bench;
use std::io::Write;
use std::time::Duration;

/// The options of `aaubot bench`.
pub const OPTS: &[OptSpec] = &[
    JSON,
    OptSpec {
        name: "seconds",
        short: None,
        takes_value: true,
        help: "time budget per loop in seconds (default 0.5)",
    },
];

/// Runs `aaubot bench` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("bench", argv, OPTS)?;
    no_positionals("bench", &a, OPTS)?;
    let seconds = match a.value("seconds") {
        None => 0.5,
        Some(s) => s
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v > 0.0 && *v <= 60.0)
            .ok_or_else(|| {
                CliError::Usage(format!(
                    "--seconds {}: give a number in (0, 60]",
                    aaubot_core::limits::echo_quoted(s)
                ))
            })?,
    };
    if cfg!(debug_assertions) {
        let _ = writeln!(
            err,
            "note: this is a debug build; build with --release for meaningful timings"
        );
    }
    let results = bench::run_all(Duration::from_secs_f64(seconds), err);
    if a.has("json") {
        let map: serde_json::Map<String, serde_json::Value> = results
            .iter()
            .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
            .collect();
        writeln!(out, "{}", serde_json::Value::Object(map)).map_err(io)
    } else {
        for (k, v) in &results {
            writeln!(out, "{k:<24} {v:>10.4}").map_err(io)?;
        }
        Ok(())
    }
}
