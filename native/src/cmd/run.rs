//! `aaubot run`: the closed-loop scenarios of Chapter 9 (--list names them).

use super::{
    FRAME_OPTS, GAIT, PARAMS, PRESET, SEED, SET, bus_settings, closed_loop_spec, config_arg,
    control_rate, integer, io, no_positionals, number, parse_opts,
};
use crate::CliError;
use crate::args::OptSpec;
use crate::{buses, files, run};
use std::io::Write;

/// The options of `aaubot run`.
pub const OPTS: &[OptSpec] = &[
    OptSpec {
        name: "scenario",
        short: None,
        takes_value: true,
        help: "scenario name (see --list; default ideal)",
    },
    OptSpec {
        name: "list",
        short: None,
        takes_value: false,
        help: "name the scenarios",
    },
    OptSpec {
        name: "seconds",
        short: None,
        takes_value: true,
        help: "simulated time (default: one gait cycle, 30 s; the dynamic walk: all of it and 2 s standing)",
    },
    OptSpec {
        name: "speed",
        short: None,
        takes_value: true,
        help: "walking speed of the dynamic scenario in m/s (as --set dynamic.speed_mps=V; default 0.2)",
    },
    OptSpec {
        name: "rate",
        short: None,
        takes_value: true,
        help: "control rate in Hz (default 250; 400 and 500 as Appendix B)",
    },
    OptSpec {
        name: "json",
        short: None,
        takes_value: true,
        help: "write the report as JSON to FILE (- for standard output)",
    },
    OptSpec {
        name: "csv",
        short: None,
        takes_value: true,
        help: "write the telemetry (every control sample) to FILE",
    },
    OptSpec {
        name: "plots",
        short: None,
        takes_value: true,
        help: "write Figures 9.1-9.4 and 8.5-8.7 of the run into DIR",
    },
    OptSpec {
        name: "hash",
        short: None,
        takes_value: false,
        help: "print the plant state hash at the end (compares native and wasm runs)",
    },
    SEED,
    GAIT,
    PRESET,
    SET,
    PARAMS,
    FRAME_OPTS[0],
    FRAME_OPTS[1],
    FRAME_OPTS[2],
    FRAME_OPTS[3],
    FRAME_OPTS[4],
    FRAME_OPTS[5],
];

/// Runs `aaubot run` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("run", argv, OPTS)?;
    no_positionals("run", &a, OPTS)?;
    if a.has("list") {
        return write!(out, "{}", run::list_text()).map_err(io);
    }
    let mut config = config_arg(&a, "ideal")?;
    if let Some(v) = a.value("speed") {
        if config.scenario != "dynamic" {
            return Err(CliError::Usage(format!(
                "--speed sets the dynamic walk's speed: it needs --scenario dynamic, not {}",
                config.scenario
            )));
        }
        config = config
            .set("dynamic.speed_mps", v)
            .map_err(|e| CliError::Usage(format!("--speed: {e}")))?;
    }
    let spec = closed_loop_spec(&config, "run")?;
    // Without --seconds: one gait cycle, or the whole dynamic walk (`walk_seconds`).
    let seconds = match a.value("seconds") {
        Some(_) => Some(number(&a, "seconds", 30.0, 0.0, 3600.0)?),
        None => None,
    };
    let rate = control_rate(&a, err)?;
    let mut settings = config.loop_settings();
    settings.control_rate_hz = rate;
    settings.sensors.seed = integer(&a, "seed", 1, 1, 1_000_000_000_000_000)?;
    let frame_options = [
        "txpdos",
        "frame-loss",
        "corruption",
        "fault-seed",
        "drive-fault",
    ];
    if a.has("frames") {
        settings.bus = Some(bus_settings(&a)?);
    } else if let Some(o) = frame_options.iter().find(|o| a.value(o).is_some()) {
        return Err(CliError::Usage(format!("--{o} needs --frames")));
    }
    // Every output path is checked before the run, and the outputs are staged: a command that
    // fails writes none of them.
    for name in ["csv", "json"] {
        if let Some(p) = a.value(name).filter(|p| *p != "-" || name == "csv") {
            files::check_output(p).map_err(|e| CliError::Usage(format!("--{name}: {e}")))?;
        }
    }
    let mut staged = files::Staged::new();
    let plots_tmp = match a.value("plots") {
        Some(dir) => Some(
            staged
                .folder(std::path::Path::new(dir))
                .map_err(|e| CliError::Failed(format!("--plots: {e}")))?,
        ),
        None => None,
    };
    let (run, report) = run::run_scenario(&config.model, &spec, &settings, seconds, err)
        .map_err(CliError::Failed)?;
    if let Some(path) = a.value("csv") {
        staged
            .write(std::path::Path::new(path), run::csv(&run).as_bytes())
            .map_err(CliError::Failed)?;
    }
    if let (Some(dir), Some(tmp)) = (a.value("plots"), plots_tmp.as_ref()) {
        let files = run::figures(&run, tmp).map_err(|e| CliError::Failed(format!("{dir}: {e}")))?;
        // The figures are drawn in the staging folder and moved into `dir` at the end: name
        // them where they will be.
        let names: Vec<String> = files
            .iter()
            .filter_map(|f| std::path::Path::new(f).file_name())
            .map(|name| std::path::Path::new(dir).join(name).display().to_string())
            .collect();
        let _ = writeln!(err, "figures: {}", names.join(", "));
    }
    let json =
        serde_json::to_string_pretty(&report).map_err(|e| CliError::Failed(e.to_string()))?;
    match a.value("json") {
        Some("-") => {}
        Some(path) => staged
            .write(std::path::Path::new(path), (json.clone() + "\n").as_bytes())
            .map_err(CliError::Failed)?,
        None => {}
    }
    staged.commit().map_err(CliError::Failed)?;
    if a.value("json") == Some("-") {
        writeln!(out, "{json}").map_err(io)?;
    }
    if a.value("json") != Some("-") {
        write!(out, "{}", run::summary(&report)).map_err(io)?;
        if let Some((step, at)) = spec.task.standing() {
            for (axis, name) in [(0, "x"), (1, "y")] {
                if step[axis] != 0.0 {
                    let r = aaubot_core::sim::step_response(&run.telemetry, axis, at, step[axis]);
                    let when = |s: Option<f64>| {
                        s.map_or("never".to_string(), |s| format!("after {s:.1} s"))
                    };
                    writeln!(
                        out,
                        "  balance step {name} ({:.1} mm at {at:.1} s): 2/3 {}, 90 % {}, {:.0} % over the last 2 s (thesis: 2/3 in about 3 s, all in about 10 s)",
                        step[axis] * 1e3,
                        when(r.two_thirds_s),
                        when(r.ninety_percent_s),
                        100.0 * r.final_fraction
                    )
                    .map_err(io)?;
                }
            }
        }
        if let Some(b) = &report.bus {
            write!(out, "{}", buses::bus_summary(b)).map_err(io)?;
        }
    }
    if a.has("hash") {
        writeln!(
            out,
            "state hash {:016x}",
            aaubot_core::sim::state_hash(run.state())
        )
        .map_err(io)?;
    }
    Ok(())
}
