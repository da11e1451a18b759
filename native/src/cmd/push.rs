//! `aaubot push`: the largest impulse on the pelvis the walking robot survives, per direction
//! and phase, by bisection (`crate::push`).

use super::{
    PARAMS, PRESET, RATE, SEED, SET, THREADS, config_arg, emit_json, integer, io, no_positionals,
    parse_opts,
};
use crate::CliError;
use crate::args::OptSpec;
use crate::{files, push};
use std::io::Write;

/// The options of `aaubot push`.
pub const OPTS: &[OptSpec] = &[
    OptSpec {
        name: "scenarios",
        short: None,
        takes_value: true,
        help: "comma-separated push scenarios (default: all eight push-*)",
    },
    SEED,
    RATE,
    OptSpec {
        name: "max",
        short: None,
        takes_value: true,
        help: "the bisection's upper end in N s (default 80)",
    },
    OptSpec {
        name: "steps",
        short: None,
        takes_value: true,
        help: "bisection steps (default 7: to 80 / 128 N s)",
    },
    THREADS,
    OptSpec {
        name: "walk",
        short: None,
        takes_value: true,
        help: "static (the gait's cycle, default) or dynamic (the dynamic walk, pushed in its fifth step)",
    },
    OptSpec {
        name: "json",
        short: None,
        takes_value: true,
        help: "write the thresholds as JSON to FILE (- for standard output)",
    },
    PRESET,
    SET,
    PARAMS,
];

/// Runs `aaubot push` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("push", argv, OPTS)?;
    no_positionals("push", &a, OPTS)?;
    let config = config_arg(&a, "ideal")?;
    let mut spec = push::PushSpec::default();
    if let Some(list) = a.value("scenarios") {
        spec.scenarios = list.split(',').map(|s| s.trim().to_string()).collect();
        for name in &spec.scenarios {
            if !push::push_scenarios().any(|s| s.name == name) {
                let known: Vec<&str> = push::push_scenarios().map(|s| s.name).collect();
                return Err(CliError::Usage(format!(
                    "--scenarios: {} is not a push scenario; known: {}",
                    aaubot_core::limits::echo_quoted(name),
                    known.join(", ")
                )));
            }
        }
    }
    spec.seed = integer(&a, "seed", 1, 1, 1_000_000)?;
    if let Some(text) = a.value("rate") {
        spec.rate_hz = super::matrix::rates(text)?
            .first()
            .copied()
            .unwrap_or(250.0);
    }
    spec.max_impulse_ns = integer(&a, "max", 80, 1, 10_000)? as f64;
    spec.steps = integer(&a, "steps", 7, 1, 20)? as u32;
    spec.threads = integer(&a, "threads", spec.threads as u64, 1, 256)? as usize;
    spec.dynamic = match a.value("walk") {
        None | Some("static") => false,
        Some("dynamic") => true,
        Some(other) => {
            return Err(CliError::Usage(format!(
                "--walk: {} is neither static nor dynamic",
                aaubot_core::limits::echo_quoted(other)
            )));
        }
    };
    if let Some(p) = a.value("json").filter(|p| *p != "-") {
        files::check_output(p).map_err(|e| CliError::Usage(format!("--json: {e}")))?;
    }
    let points = push::run_push(&config, &spec, err).map_err(CliError::Failed)?;
    if emit_json(&a, &points, out)? {
        return Ok(());
    }
    write!(out, "{}", push::table(&points, &spec)).map_err(io)
}
