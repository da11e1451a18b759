//! `aaubot capture`: a frame-routed run's bus traffic (candump, raw serial).

use super::{
    FRAME_OPTS, PRESET, RATE, SCENARIO_IDEAL, SET, bus_settings, closed_loop_spec, config_arg,
    control_rate, io, no_positionals, number, parse_opts,
};
use crate::CliError;
use crate::args::{OptSpec, usage};
use crate::buses;
use std::io::Write;

/// The options of `aaubot capture`.
pub const OPTS: &[OptSpec] = &[
    SCENARIO_IDEAL,
    OptSpec {
        name: "seconds",
        short: None,
        takes_value: true,
        help: "simulated time (default 2)",
    },
    RATE,
    OptSpec {
        name: "out",
        short: Some("o"),
        takes_value: true,
        help: "folder for the capture",
    },
    PRESET,
    SET,
    FRAME_OPTS[1],
    FRAME_OPTS[2],
    FRAME_OPTS[3],
    FRAME_OPTS[4],
    FRAME_OPTS[5],
];

/// Runs `aaubot capture` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("capture", argv, OPTS)?;
    no_positionals("capture", &a, OPTS)?;
    let config = config_arg(&a, "ideal")?;
    let spec = closed_loop_spec(&config, "capture")?;
    let dir = a.value("out").ok_or_else(|| {
        CliError::Usage(format!("`aaubot capture` needs --out DIR\n{}", usage(OPTS)))
    })?;
    let seconds = number(&a, "seconds", 2.0, 0.0, 600.0)?;
    let mut settings = config.loop_settings();
    settings.control_rate_hz = control_rate(&a, err)?;
    settings.bus = Some(bus_settings(&a)?);
    let model = &config.model;
    let _ = writeln!(err, "capture {}: {seconds} s through frames ...", spec.name);
    let (run, files) = buses::capture(model, &spec, &settings, seconds, std::path::Path::new(dir))
        .map_err(CliError::Failed)?;
    let report = run.report(0.0);
    writeln!(
        out,
        "capture of {} ({:.2} s) in {dir}: {}",
        spec.name,
        run.time_s(),
        files.join(", ")
    )
    .map_err(io)?;
    if let Some(b) = &report.bus {
        write!(out, "{}", buses::bus_summary(b)).map_err(io)?;
    }
    writeln!(
        out,
        "decode with `aaubot decode can {dir}/can1.log`, `aaubot decode fts --sosm {dir}/fts1.sosm`, `aaubot decode imu {dir}/imu.mt`"
    )
    .map_err(io)
}
