//! `aaubot matrix`: the robustness matrix: scenarios x sensor seeds x control rates x cycles,
//! in parallel on all cores, with a table and a JSON summary.

use super::{
    PARAMS, PRESET, RATES, SET, THREADS, config_arg, emit_json, integer, io, no_positionals,
    parse_opts,
};
use crate::CliError;
use crate::args::OptSpec;
use crate::{files, matrix};
use std::io::Write;

/// The options of `aaubot matrix`.
pub const OPTS: &[OptSpec] = &[
    OptSpec {
        name: "scenarios",
        short: None,
        takes_value: true,
        help: "comma-separated closed-loop scenarios (default: the 7 of Chapter 9 and independent-joint); a --set plant/... applies to those on the nominal plant",
    },
    OptSpec {
        name: "seeds",
        short: None,
        takes_value: true,
        help: "sensor seeds: a range A-B or a list (default 1-10)",
    },
    RATES,
    OptSpec {
        name: "cycles",
        short: None,
        takes_value: true,
        help: "gait cycles per run (default 3)",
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

/// `1-10` or `1,4,7` [in `lo..=hi`].
pub(super) fn seeds(text: &str) -> Result<Vec<u64>, CliError> {
    let bad = || {
        CliError::Usage(format!(
            "--seeds {}: give a range A-B or a list of seeds (1..=1000000)",
            aaubot_core::limits::echo_quoted(text)
        ))
    };
    let parse = |s: &str| {
        s.trim()
            .parse::<u64>()
            .ok()
            .filter(|v| (1..=1_000_000).contains(v))
    };
    let list: Vec<u64> = match text.split_once('-') {
        Some((a, b)) => {
            let (a, b) = (parse(a).ok_or_else(bad)?, parse(b).ok_or_else(bad)?);
            if a > b || b - a >= 1000 {
                return Err(bad());
            }
            (a..=b).collect()
        }
        None => text
            .split(',')
            .map(|s| parse(s).ok_or_else(bad))
            .collect::<Result<_, _>>()?,
    };
    if list.is_empty() || list.len() > 1000 {
        return Err(bad());
    }
    Ok(list)
}

/// `250,400,500`: control rates in Hz, each within the loop's limits.
pub(super) fn rates(text: &str) -> Result<Vec<f64>, CliError> {
    text.split(',')
        .map(|r| {
            r.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| {
                    (aaubot_core::limits::MIN_CONTROL_RATE_HZ
                        ..=aaubot_core::limits::MAX_CONTROL_RATE_HZ)
                        .contains(v)
                })
                .ok_or_else(|| {
                    CliError::Usage(format!(
                        "--rates {}: control rates in Hz, each in 100..=2000",
                        aaubot_core::limits::echo_quoted(text)
                    ))
                })
        })
        .collect()
}

/// Runs `aaubot matrix` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("matrix", argv, OPTS)?;
    no_positionals("matrix", &a, OPTS)?;
    let config = config_arg(&a, "ideal")?;
    let mut spec = matrix::MatrixSpec::default();
    if let Some(list) = a.value("scenarios") {
        spec.scenarios = list.split(',').map(|s| s.trim().to_string()).collect();
        for name in &spec.scenarios {
            if aaubot_core::sim::scenario(name).is_none() {
                return Err(CliError::Usage(format!(
                    "--scenarios: {} is not a closed-loop scenario\n{}",
                    aaubot_core::limits::echo_quoted(name),
                    crate::run::list_text()
                )));
            }
        }
    }
    if let Some(text) = a.value("seeds") {
        spec.seeds = seeds(text)?;
    }
    if let Some(text) = a.value("rates") {
        spec.rates_hz = rates(text)?;
    }
    spec.cycles = integer(&a, "cycles", 3, 1, 20)? as u32;
    spec.threads = integer(&a, "threads", spec.threads as u64, 1, 256)? as usize;
    if let Some(p) = a.value("json").filter(|p| *p != "-") {
        files::check_output(p).map_err(|e| CliError::Usage(format!("--json: {e}")))?;
    }
    let points = matrix::run_matrix(&config, &spec, err).map_err(CliError::Failed)?;
    if !emit_json(&a, &points, out)? {
        write!(out, "{}", matrix::table(&points)).map_err(io)?;
    }
    Ok(())
}
