//! The `aaubot` command-line tool. Each subcommand is a function from arguments to output, so the
//! tests call them in-process exactly as the binary does.
//!
//! Subcommands (public interface, documented in the README): `model`, `inspect`, `export`,
//! `bench`, `help`.

pub mod args;
pub mod bench;
pub mod export;
pub mod params;
pub mod report;

use args::{OptSpec, parse, usage};
use std::io::Write;
use std::time::Duration;

const PARAMS: OptSpec = OptSpec {
    name: "params",
    short: None,
    takes_value: true,
    help: "JSON model (as written by `aaubot model --json`) replacing the built-in thesis model",
};
const JSON: OptSpec = OptSpec {
    name: "json",
    short: None,
    takes_value: false,
    help: "print JSON instead of text",
};

const MODEL_OPTS: &[OptSpec] = &[JSON, PARAMS];
const INSPECT_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "q",
        short: None,
        takes_value: true,
        help: "19 joint angles theta_1..theta_19 in rad, comma-separated (default: zero pose)",
    },
    OptSpec {
        name: "frame",
        short: None,
        takes_value: true,
        help: "ssp-r (default), ssp-l or pelvis",
    },
    JSON,
    PARAMS,
];
const EXPORT_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "out",
        short: Some("o"),
        takes_value: true,
        help: "write to FILE instead of standard output",
    },
    PARAMS,
];
const BENCH_OPTS: &[OptSpec] = &[
    JSON,
    OptSpec {
        name: "seconds",
        short: None,
        takes_value: true,
        help: "time budget per loop in seconds (default 0.5)",
    },
];

/// The top-level help text.
pub fn help_text() -> String {
    "aaubot: simulator and control workbench for the biped AAU-BOT1\n\n\
     usage: aaubot COMMAND [OPTIONS]\n\n\
     commands:\n\
     \x20 model    [--json] [--params FILE]       joint and link tables, total mass, zero-pose CoM\n\
     \x20 inspect  [--q Q1,...,Q19] [--frame ssp-r|ssp-l|pelvis] [--json] [--params FILE]\n\
     \x20                                         CoM, GCoM, joints, link CoMs, feet, support polygon, margin\n\
     \x20 export   urdf|mjcf [-o FILE] [--params FILE]\n\
     \x20                                         the model for Pinocchio / ROS (URDF) or MuJoCo (MJCF)\n\
     \x20 bench    [--json] [--seconds S]         median time per call of the key loops\n\
     \x20 help                                    this text\n\n\
     Units are SI (m, kg, rad). Joint numbers and names follow the thesis (Table 7.2).\n"
        .to_string()
}

/// Runs `aaubot ARGS...`; returns the process exit code (0 ok, 1 failure, 2 usage error).
pub fn run(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let Some(cmd) = argv.first() else {
        let _ = write!(err, "{}", help_text());
        return 2;
    };
    let rest = &argv[1..];
    let result = match cmd.as_str() {
        "model" => cmd_model(rest, out),
        "inspect" => cmd_inspect(rest, out),
        "export" => cmd_export(rest, out, err),
        "bench" => cmd_bench(rest, out, err),
        "help" | "--help" | "-h" => {
            let _ = write!(out, "{}", help_text());
            Ok(())
        }
        other => Err(CliError::Usage(format!(
            "unknown command {other:?}\n\n{}",
            help_text()
        ))),
    };
    match result {
        Ok(()) => 0,
        Err(CliError::Usage(m)) => {
            let _ = writeln!(err, "error: {m}");
            2
        }
        Err(CliError::Failed(m)) => {
            let _ = writeln!(err, "error: {m}");
            1
        }
    }
}

/// How a command failed.
#[derive(Debug)]
pub enum CliError {
    /// Bad arguments (exit code 2).
    Usage(String),
    /// The command could not do its work (exit code 1).
    Failed(String),
}

fn io(e: std::io::Error) -> CliError {
    CliError::Failed(format!("write failed: {e}"))
}

fn no_positionals(cmd: &str, a: &args::Args, specs: &[OptSpec]) -> Result<(), CliError> {
    match a.positional.first() {
        None => Ok(()),
        Some(p) => Err(CliError::Usage(format!(
            "unexpected argument {p:?} for `aaubot {cmd}`\n{}",
            usage(specs)
        ))),
    }
}

fn load(a: &args::Args) -> Result<aaubot_core::model::RobotModel, CliError> {
    params::load_model(a.value("params")).map_err(CliError::Failed)
}

fn cmd_model(argv: &[String], out: &mut dyn Write) -> Result<(), CliError> {
    let a = parse("model", argv, MODEL_OPTS).map_err(CliError::Usage)?;
    no_positionals("model", &a, MODEL_OPTS)?;
    let model = load(&a)?;
    if a.has("json") {
        let text = serde_json::to_string_pretty(&report::model_json(&model))
            .map_err(|e| CliError::Failed(e.to_string()))?;
        writeln!(out, "{text}").map_err(io)
    } else {
        write!(out, "{}", report::model_text(&model)).map_err(io)
    }
}

fn cmd_inspect(argv: &[String], out: &mut dyn Write) -> Result<(), CliError> {
    let a = parse("inspect", argv, INSPECT_OPTS).map_err(CliError::Usage)?;
    no_positionals("inspect", &a, INSPECT_OPTS)?;
    let model = load(&a)?;
    let q = match a.value("q") {
        Some(s) => report::parse_q(s).map_err(CliError::Usage)?,
        None => [0.0; aaubot_core::model::NUM_JOINTS],
    };
    let frame =
        report::Frame::parse(a.value("frame").unwrap_or("ssp-r")).map_err(CliError::Usage)?;
    let v = report::inspect_json(&model, &q, frame);
    if a.has("json") {
        let text = serde_json::to_string_pretty(&v).map_err(|e| CliError::Failed(e.to_string()))?;
        writeln!(out, "{text}").map_err(io)
    } else {
        let p3 = |k: &str| {
            let a = &v[k];
            format!(
                "[{:.4}, {:.4}, {:.4}]",
                a[0].as_f64().unwrap_or(f64::NAN),
                a[1].as_f64().unwrap_or(f64::NAN),
                a[2].as_f64().unwrap_or(f64::NAN)
            )
        };
        writeln!(
            out,
            "frame {}\nCoM  {} m\nGCoM {} m",
            frame.name(),
            p3("com"),
            p3("gcom")
        )
        .map_err(io)?;
        match v["stability_margin_m"].as_f64() {
            Some(m) => writeln!(
                out,
                "stability margin {m:.4} m ({})",
                if m >= 0.0 {
                    "GCoM inside the support area"
                } else {
                    "GCoM outside: unstable"
                }
            ),
            None => writeln!(out, "no foot on the ground: no support area"),
        }
        .map_err(io)?;
        if let Some(s) = v["limit_violation"].as_str() {
            writeln!(out, "limits: {s}").map_err(io)?;
        }
        writeln!(
            out,
            "(use --json for joint origins, link CoMs, foot corners and the support polygon)"
        )
        .map_err(io)
    }
}

fn cmd_export(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse("export", argv, EXPORT_OPTS).map_err(CliError::Usage)?;
    let model = load(&a)?;
    let text = match a.positional.as_slice() {
        [k] if k == "urdf" => export::urdf(&model),
        [k] if k == "mjcf" => export::mjcf(&model),
        _ => {
            return Err(CliError::Usage(format!(
                "`aaubot export` needs one format, urdf or mjcf\n{}",
                usage(EXPORT_OPTS)
            )));
        }
    };
    match a.value("out") {
        Some(path) => {
            std::fs::write(path, text).map_err(|e| CliError::Failed(format!("{path}: {e}")))?;
            let _ = writeln!(err, "wrote {path}");
            Ok(())
        }
        None => write!(out, "{text}").map_err(io),
    }
}

fn cmd_bench(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse("bench", argv, BENCH_OPTS).map_err(CliError::Usage)?;
    no_positionals("bench", &a, BENCH_OPTS)?;
    let seconds = match a.value("seconds") {
        None => 0.5,
        Some(s) => s
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v > 0.0 && *v <= 60.0)
            .ok_or_else(|| CliError::Usage(format!("--seconds {s:?}: give a number in (0, 60]")))?,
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
