//! `aaubot patterns`: the dysfunctional gait patterns in the closed loop: which walk, and where
//! each stops working.

use super::{
    PARAMS, PRESET, SET, THREADS, config_arg, emit_json, integer, io, no_positionals, parse_opts,
};
use crate::CliError;
use crate::args::OptSpec;
use crate::{files, patterns};
use aaubot_core::trajectory::pattern::{Dysfunction, Side};
use std::io::Write;

/// The options of `aaubot patterns`.
pub const OPTS: &[OptSpec] = &[
    OptSpec {
        name: "patterns",
        short: None,
        takes_value: true,
        help: "comma-separated: stiff-knee, drop-foot, trendelenburg, antalgic, leg-length, crouch (default all)",
    },
    OptSpec {
        name: "sides",
        short: None,
        takes_value: true,
        help: "right, left or right,left (default both)",
    },
    OptSpec {
        name: "severities",
        short: None,
        takes_value: true,
        help: "comma-separated, each within 0..1 (default 0.25,0.5,0.75,1)",
    },
    OptSpec {
        name: "cycles",
        short: None,
        takes_value: true,
        help: "gait cycles per run (default 1)",
    },
    OptSpec {
        name: "seeds",
        short: None,
        takes_value: true,
        help: "sensor seeds: a range A-B or a list (default 1-3); a cell walks when every seed and rate does",
    },
    OptSpec {
        name: "rates",
        short: None,
        takes_value: true,
        help: "control rates in Hz (default 250)",
    },
    THREADS,
    OptSpec {
        name: "json",
        short: None,
        takes_value: true,
        help: "write every point as JSON to FILE (- for standard output)",
    },
    PRESET,
    SET,
    PARAMS,
];

fn list<T>(
    a: &crate::args::Args,
    name: &str,
    parse: impl Fn(&str) -> Option<T>,
) -> Result<Option<Vec<T>>, CliError> {
    let Some(text) = a.value(name) else {
        return Ok(None);
    };
    let v: Option<Vec<T>> = text.split(',').map(|s| parse(s.trim())).collect();
    match v {
        Some(v) if !v.is_empty() && v.len() <= 64 => Ok(Some(v)),
        _ => Err(CliError::Usage(format!(
            "--{name} {}: see aaubot patterns --help",
            aaubot_core::limits::echo_quoted(text)
        ))),
    }
}

/// Runs `aaubot patterns` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("patterns", argv, OPTS)?;
    no_positionals("patterns", &a, OPTS)?;
    let config = config_arg(&a, "ideal")?;
    let mut spec = patterns::PatternSpec::default();
    if let Some(v) = list(&a, "patterns", Dysfunction::from_name)? {
        spec.patterns = v;
    }
    if let Some(v) = list(&a, "sides", Side::from_name)? {
        spec.sides = v;
    }
    if let Some(v) = list(&a, "severities", |s| {
        s.parse::<f64>().ok().filter(|x| (0.0..=1.0).contains(x))
    })? {
        spec.severities = v;
    }
    spec.cycles = integer(&a, "cycles", 1, 1, 20)? as u32;
    if let Some(text) = a.value("seeds") {
        spec.seeds = super::matrix::seeds(text)?;
    }
    if let Some(text) = a.value("rates") {
        spec.rates_hz = super::matrix::rates(text)?;
    }
    spec.threads = integer(&a, "threads", spec.threads as u64, 1, 256)? as usize;
    if let Some(p) = a.value("json").filter(|p| *p != "-") {
        files::check_output(p).map_err(|e| CliError::Usage(format!("--json: {e}")))?;
    }
    let points = patterns::run_patterns(&config, &spec, err).map_err(CliError::Failed)?;
    if !emit_json(&a, &points, out)? {
        write!(out, "{}", patterns::table(&points, &spec.severities)).map_err(io)?;
    }
    Ok(())
}
