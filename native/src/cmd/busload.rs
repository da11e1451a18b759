//! `aaubot busload`: worst-case CAN load per bus beside Table B.1.

use super::{RATE, integer, io, no_positionals, number, parse_opts};
use crate::CliError;
use crate::args::OptSpec;
use crate::busload;
use std::io::Write;

/// The options of `aaubot busload`.
pub const OPTS: &[OptSpec] = &[
    RATE,
    OptSpec {
        name: "txpdos",
        short: None,
        takes_value: true,
        help: "TxPDOs per EPOS and cycle (default 1; the thesis's throughput test used 2)",
    },
    OptSpec {
        name: "mode",
        short: None,
        takes_value: true,
        help: "velocity, position, current or velocity+current (default velocity)",
    },
    OptSpec {
        name: "json",
        short: None,
        takes_value: false,
        help: "JSON instead of the table",
    },
];

/// Runs `aaubot busload` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, _err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("busload", argv, OPTS)?;
    no_positionals("busload", &a, OPTS)?;
    let rate = number(&a, "rate", 250.0, 1.0, 10000.0)?;
    let txpdos = integer(&a, "txpdos", 1, 0, 3)? as f64;
    if txpdos.fract() != 0.0 {
        return Err(CliError::Usage(format!(
            "--txpdos {txpdos}: a whole number 0-3"
        )));
    }
    let mode_name = a.value("mode").unwrap_or("velocity");
    let mode = busload::parse_mode(mode_name).ok_or_else(|| {
        CliError::Usage(format!(
            "--mode {mode_name:?}: velocity, position, current or velocity+current"
        ))
    })?;
    let loads = busload::loads(mode, txpdos as usize, rate);
    if a.has("json") {
        let v = busload::table_json(&loads, mode_name, txpdos as usize, rate);
        writeln!(out, "{v}").map_err(io)
    } else {
        write!(
            out,
            "{}",
            busload::table_text(&loads, mode_name, txpdos as usize, rate)
        )
        .map_err(io)
    }
}
