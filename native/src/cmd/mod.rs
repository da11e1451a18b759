//! The subcommands, one file each (its options table and `exec`), and what they share: the
//! option parsing with `--help`, numbers and ranges, the model, gait and configuration
//! arguments. `aaubot help` and `aaubot COMMAND --help` are generated from the tables.

pub mod analyze;
pub mod bench;
pub mod busload;
pub mod capture;
pub mod decode;
pub mod dynamic;
pub mod encode;
pub mod estimate_friction;
pub mod export;
pub mod fts_calibration;
pub mod gait_report;
pub mod inspect;
pub mod matrix;
pub mod model;
pub mod operator;
pub mod patterns;
pub mod preset;
pub mod push;
pub mod render;
pub mod run;
pub mod scene;
pub mod search;
pub mod sim;
pub mod trajectory;
pub mod view;

use crate::CliError;
use crate::args::{OptSpec, parse, usage};
use crate::{args, files, params};
use aaubot_core::config::Config;
use std::io::Write;

/// A subcommand's body: arguments after its name, standard output, standard error.
pub type Exec = fn(&[String], &mut dyn Write, &mut dyn Write) -> Result<(), CliError>;

/// A subcommand.
pub struct Command {
    /// Its name (`aaubot NAME`).
    pub name: &'static str,
    /// One line for `aaubot help`.
    pub summary: &'static str,
    /// Its options (`aaubot NAME --help`).
    pub opts: &'static [OptSpec],
    /// Its body: arguments after the name, standard output, standard error.
    pub exec: Exec,
}

/// Every subcommand: its name, one line on what it does, its options and its body.
pub const COMMANDS: &[Command] = &[
    Command {
        name: "model",
        summary: "joint and link tables, total mass, zero-pose CoM",
        opts: model::OPTS,
        exec: model::exec,
    },
    Command {
        name: "inspect",
        summary: "CoM, GCoM, joints, link CoMs, feet, support polygon, margin; mass matrix, Coriolis and gravity terms",
        opts: inspect::OPTS,
        exec: inspect::exec,
    },
    Command {
        name: "export",
        summary: "the model for Pinocchio / ROS (URDF) or MuJoCo (MJCF); a walk as C3D for gait-lab tools",
        opts: export::OPTS,
        exec: export::exec,
    },
    Command {
        name: "analyze",
        summary: "each joint's sampled posture loop (drive, UKF, LQR): eigenvalues at 250/400/500 Hz",
        opts: analyze::OPTS,
        exec: analyze::exec,
    },
    Command {
        name: "patterns",
        summary: "dysfunctional gait patterns (stiff knee, drop foot, ...) in the closed loop: which walk, where each stops",
        opts: patterns::OPTS,
        exec: patterns::exec,
    },
    Command {
        name: "dynamic",
        summary: "plans a dynamic walk (heel strike, toe off) at a speed and checks its multibody ZMP and joint limits; --search for the fastest",
        opts: dynamic::OPTS,
        exec: dynamic::exec,
    },
    Command {
        name: "gait-report",
        summary: "a clinical gait report of a walk against the healthy band: events, temporal-spatial parameters, kinematics, GRF, CoP, gait profile score (JSON, PNG, HTML)",
        opts: gait_report::OPTS,
        exec: gait_report::exec,
    },
    Command {
        name: "push",
        summary: "push recovery: the largest pelvis impulse survived per direction and phase (bisection)",
        opts: push::OPTS,
        exec: push::exec,
    },
    Command {
        name: "sim",
        summary: "stand on both feet with the joints held; fall, forces, drift",
        opts: sim::OPTS,
        exec: sim::exec,
    },
    Command {
        name: "search",
        summary: "the gait searches of Section 7.4 (A, B) and ours (C)",
        opts: search::OPTS,
        exec: search::exec,
    },
    Command {
        name: "trajectory",
        summary: "the static gait: verdict, margin, references, figures",
        opts: trajectory::OPTS,
        exec: trajectory::exec,
    },
    Command {
        name: "scene",
        summary: "what the renderer draws at time t, and a wireframe sketch",
        opts: scene::OPTS,
        exec: scene::exec,
    },
    Command {
        name: "view",
        summary: "the app in a desktop window (needs a display)",
        opts: view::OPTS,
        exec: view::exec,
    },
    Command {
        name: "render",
        summary: "PNG frames drawn offscreen (no window, no GPU needed) + contact sheet",
        opts: render::OPTS,
        exec: render::exec,
    },
    Command {
        name: "decode",
        summary: "device frames to JSON (EPOS/CANopen, Lorenz, Xsens)",
        opts: decode::OPTS,
        exec: decode::exec,
    },
    Command {
        name: "encode",
        summary: "device frames from JSON",
        opts: encode::OPTS,
        exec: encode::exec,
    },
    Command {
        name: "fts-calibration",
        summary: "the calibration of Appendix A on simulated loads",
        opts: fts_calibration::OPTS,
        exec: fts_calibration::exec,
    },
    Command {
        name: "preset",
        summary: "the configuration as the page's preset JSON (defaults, or --preset / --set applied)",
        opts: preset::OPTS,
        exec: preset::exec,
    },
    Command {
        name: "run",
        summary: "the closed-loop scenarios of Chapter 9 (--list names them)",
        opts: run::OPTS,
        exec: run::exec,
    },
    Command {
        name: "matrix",
        summary: "the robustness matrix: scenarios x seeds x rates x cycles in parallel, table + JSON",
        opts: matrix::OPTS,
        exec: matrix::exec,
    },
    Command {
        name: "busload",
        summary: "worst-case CAN load per bus beside Table B.1",
        opts: busload::OPTS,
        exec: busload::exec,
    },
    Command {
        name: "capture",
        summary: "a frame-routed run's bus traffic (candump, raw serial)",
        opts: capture::OPTS,
        exec: capture::exec,
    },
    Command {
        name: "operator",
        summary: "the operator program of Section 4.4",
        opts: operator::OPTS,
        exec: operator::exec,
    },
    Command {
        name: "estimate-friction",
        summary: "Appendix C's friction estimation",
        opts: estimate_friction::OPTS,
        exec: estimate_friction::exec,
    },
    Command {
        name: "bench",
        summary: "median time per call of the key loops",
        opts: bench::OPTS,
        exec: bench::exec,
    },
];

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

/// Options that route a closed loop through the simulated buses (`run`, `capture`,
/// `operator`).
const FRAME_OPTS: [OptSpec; 6] = [
    OptSpec {
        name: "frames",
        short: None,
        takes_value: false,
        help: "route sensors and commands through simulated CAN and serial frames",
    },
    OptSpec {
        name: "txpdos",
        short: None,
        takes_value: true,
        help: "TxPDOs per EPOS and SYNC (1-3, default 1)",
    },
    OptSpec {
        name: "frame-loss",
        short: None,
        takes_value: true,
        help: "probability that a CAN frame is lost (default 0)",
    },
    OptSpec {
        name: "corruption",
        short: None,
        takes_value: true,
        help: "probability that a CAN frame is corrupted (CRC error; default 0)",
    },
    OptSpec {
        name: "fault-seed",
        short: None,
        takes_value: true,
        help: "seed of the frame faults (default 1)",
    },
    OptSpec {
        name: "drive-fault",
        short: None,
        takes_value: true,
        help: "NODE:T, an over-current fault of EPOS NODE at T seconds",
    },
];

/// The bus settings of the [`FRAME_OPTS`].
fn bus_settings(a: &args::Args) -> Result<aaubot_core::rig::BusSettings, CliError> {
    let mut b = aaubot_core::rig::BusSettings {
        txpdos: integer(a, "txpdos", 1, 1, 3)? as u8,
        ..Default::default()
    };
    b.faults.frame_loss = number(a, "frame-loss", 0.0, 0.0, 1.0)?;
    b.faults.corruption = number(a, "corruption", 0.0, 0.0, 1.0)?;
    b.faults.seed = integer(a, "fault-seed", 1, 0, 1_000_000_000_000_000)?;
    if let Some(f) = a.value("drive-fault") {
        let parsed = f
            .split_once(':')
            .and_then(|(n, t)| Some((n.parse::<u8>().ok()?, t.parse::<f64>().ok()?)))
            .filter(|(_, t)| t.is_finite() && *t >= 0.0);
        b.faults.drive_fault = Some(parsed.ok_or_else(|| {
            CliError::Usage(format!(
                "--drive-fault {f:?}: give NODE:SECONDS, e.g. 9:1.5"
            ))
        })?);
    }
    Ok(b)
}

fn io(e: std::io::Error) -> CliError {
    CliError::Failed(format!("write failed: {e}"))
}

/// Parses a command's options; `--help` or `-h` anywhere prints its options instead (exit 0).
fn parse_opts(cmd: &str, argv: &[String], specs: &[OptSpec]) -> Result<args::Args, CliError> {
    let help = |a: &String| a == "--help" || a == "-h";
    if argv.iter().any(help) && !specs.iter().any(|s| s.name == "help") {
        return Err(CliError::Help(format!(
            "usage: aaubot {cmd} [OPTIONS]\n{}",
            usage(specs)
        )));
    }
    parse(cmd, argv, specs).map_err(CliError::Usage)
}

/// Parses a whole-number option within `[lo, hi]`: `1.5` or `1e3` are refused, not cut.
fn integer(a: &args::Args, name: &str, default: u64, lo: u64, hi: u64) -> Result<u64, CliError> {
    match a.value(name) {
        None => Ok(default),
        Some(s) => s
            .parse::<u64>()
            .ok()
            .filter(|v| (lo..=hi).contains(v))
            .ok_or_else(|| {
                CliError::Usage(format!(
                    "--{name} {}: give a whole number in [{lo}, {hi}]",
                    aaubot_core::limits::echo_quoted(s)
                ))
            }),
    }
}

/// The control rate option: refused outside the loop's limits, warned below the rate that
/// holds the ideal cycle (docs/limits.md).
fn control_rate(a: &args::Args, err: &mut dyn Write) -> Result<f64, CliError> {
    use aaubot_core::limits::{HOLDING_CONTROL_RATE_HZ, MAX_CONTROL_RATE_HZ, MIN_CONTROL_RATE_HZ};
    let rate = number(a, "rate", 250.0, MIN_CONTROL_RATE_HZ, MAX_CONTROL_RATE_HZ)?;
    if rate < HOLDING_CONTROL_RATE_HZ {
        let _ = writeln!(
            err,
            "warning: --rate {rate}: below {HOLDING_CONTROL_RATE_HZ} Hz the loop does not hold the ideal cycle (150 Hz falls at 6.3 s, 100 Hz at 1.3 s; docs/limits.md)"
        );
    }
    Ok(rate)
}

fn no_positionals(cmd: &str, a: &args::Args, specs: &[OptSpec]) -> Result<(), CliError> {
    match a.positional.first() {
        None => Ok(()),
        Some(p) => Err(CliError::Usage(format!(
            "unexpected argument {} for `aaubot {cmd}`\n{}",
            aaubot_core::limits::echo_quoted(p),
            usage(specs)
        ))),
    }
}

fn load(a: &args::Args) -> Result<aaubot_core::model::RobotModel, CliError> {
    params::load_model(a.value("params")).map_err(CliError::Failed)
}

/// Parses a number option within `[lo, hi]`.
fn number(a: &args::Args, name: &str, default: f64, lo: f64, hi: f64) -> Result<f64, CliError> {
    match a.value(name) {
        None => Ok(default),
        Some(s) => s
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= lo && *v <= hi)
            .ok_or_else(|| {
                CliError::Usage(format!(
                    "--{name} {}: give a number in [{lo}, {hi}]",
                    aaubot_core::limits::echo_quoted(s)
                ))
            }),
    }
}

/// Gait parameters from `--gait FILE` (JSON, any subset of the fields; the rest as Table 7.3)
/// or Table 7.3 ([`aaubot_core::trajectory::GaitParams::thesis_best`]).
pub fn load_gait(path: Option<&str>) -> Result<aaubot_core::trajectory::GaitParams, CliError> {
    let Some(p) = path else {
        return Ok(aaubot_core::trajectory::GaitParams::default());
    };
    let text = files::read_config(p).map_err(CliError::Failed)?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| CliError::Failed(format!("{p}: not valid JSON: {e}")))?;
    let gait: aaubot_core::trajectory::GaitParams = serde_path_to_error::deserialize(value)
        .map_err(|e| {
            let (path, inner) = (e.path().to_string(), e.inner().to_string());
            let echo = aaubot_core::limits::echo;
            CliError::Failed(format!("{p}: field `{}`: {}", echo(&path), echo(&inner)))
        })?;
    gait.validate()
        .map_err(|e| CliError::Failed(format!("{p}: {e}")))?;
    Ok(gait)
}

/// `--camera front|side|top|follow` (default follow).
fn camera_arg(a: &args::Args) -> Result<aaubot_viewer::CameraPreset, CliError> {
    let name = a.value("camera").unwrap_or("follow");
    aaubot_viewer::CameraPreset::parse(name).ok_or_else(|| {
        CliError::Usage(format!(
            "--camera must be front, side, top or follow, got {name:?}"
        ))
    })
}

/// Writes `value` as JSON where `--json` says: standard output for `-` (then the text report is
/// left out: true), a file written whole for a path, nowhere without the option. Checking the
/// path before the work is [`files::check_output`]'s.
fn emit_json(
    a: &args::Args,
    value: &impl serde::Serialize,
    out: &mut dyn Write,
) -> Result<bool, CliError> {
    let Some(target) = a.value("json") else {
        return Ok(false);
    };
    let json = serde_json::to_string_pretty(value).map_err(|e| CliError::Failed(e.to_string()))?;
    if target == "-" {
        writeln!(out, "{json}").map_err(io)?;
        return Ok(true);
    }
    files::write_atomic(std::path::Path::new(target), json + "\n").map_err(CliError::Failed)?;
    Ok(false)
}

/// `--gait FILE`.
const GAIT: OptSpec = OptSpec {
    name: "gait",
    short: None,
    takes_value: true,
    help: "JSON gait parameters",
};
/// `--camera` of the drawing commands.
const CAMERA: OptSpec = OptSpec {
    name: "camera",
    short: None,
    takes_value: true,
    help: "front, side, top or follow (default follow)",
};
/// `--threads N` of the parallel commands.
const THREADS: OptSpec = OptSpec {
    name: "threads",
    short: None,
    takes_value: true,
    help: "worker threads (default: all cores)",
};
/// `--scenario NAME` of the commands whose default is `ideal`.
const SCENARIO_IDEAL: OptSpec = OptSpec {
    name: "scenario",
    short: None,
    takes_value: true,
    help: "scenario name (default ideal)",
};
/// `--rate HZ` of the frame-routed commands.
const RATE: OptSpec = OptSpec {
    name: "rate",
    short: None,
    takes_value: true,
    help: "control rate in Hz (default 250)",
};
/// `--rates 250,400,500` of the commands that sweep control rates.
const RATES: OptSpec = OptSpec {
    name: "rates",
    short: None,
    takes_value: true,
    help: "control rates in Hz, comma-separated (default 250,400,500)",
};
/// `--seed N` of the closed-loop commands.
const SEED: OptSpec = OptSpec {
    name: "seed",
    short: None,
    takes_value: true,
    help: "seed of the sensor noise (default 1)",
};
/// `--preset FILE` and `--set KEY=VALUE` (repeatable): the options of every front that reads
/// the configuration ([`aaubot_core::config::Config`]).
const PRESET: OptSpec = OptSpec {
    name: "preset",
    short: None,
    takes_value: true,
    help: "a preset JSON file (the page's \"save preset\"; any subset of its sections)",
};
const SET: OptSpec = OptSpec {
    name: "set",
    short: None,
    takes_value: true,
    help: "KEY=VALUE on top of the preset, repeatable, in any order: gait.<field>, control/<pointer>, plant/<field>, model/<pointer>, scenario, frames",
};

/// The configuration of the arguments: the defaults with scenario `default_scenario`, then
/// `--params FILE`, `--gait FILE`, `--preset FILE`, `--scenario NAME` and every `--set
/// KEY=VALUE` in the order given. A bad preset file fails (exit 1, the file and the field
/// named); a bad `--scenario` or `--set` is a usage error (exit 2, the key named).
fn config_arg(a: &args::Args, default_scenario: &str) -> Result<Config, CliError> {
    let mut config = Config::new(default_scenario, load(a)?, load_gait(a.value("gait"))?);
    if let Some(path) = a.value("preset") {
        let text = files::read_config(path).map_err(CliError::Failed)?;
        config = config
            .merge_preset(&text)
            .map_err(|e| CliError::Failed(format!("{path}: {e}")))?;
    }
    if let Some(name) = a.value("scenario") {
        config = config
            .set("scenario", name)
            .map_err(|e| CliError::Usage(format!("--scenario: {e}")))?;
    }
    let mut assignments = Vec::new();
    for assignment in a.values("set") {
        let (key, value) = assignment.split_once('=').ok_or_else(|| {
            CliError::Usage(format!(
                "--set {}: give KEY=VALUE (e.g. control/balance/kp_rad_per_m/1=3.1)",
                aaubot_core::limits::echo_quoted(assignment)
            ))
        })?;
        assignments.push((key.trim(), value));
    }
    // Together, in an order that keeps each valid: `--set` options may come in any order.
    config
        .set_all(&assignments)
        .map_err(|e| CliError::Usage(format!("--set {}: {e}", e.key)))
}

/// The closed-loop scenario of `config` with the configuration's plant (its own unless a preset
/// or `--set plant/...` changed it); the replays `walk` and `stand` are refused with the list.
fn closed_loop_spec(
    config: &Config,
    cmd: &str,
) -> Result<aaubot_core::sim::ScenarioSpec, CliError> {
    let spec = aaubot_core::sim::scenario(&config.scenario).ok_or_else(|| {
        CliError::Usage(format!(
            "`aaubot {cmd}` runs the closed-loop scenarios; {} is a replay\n{}",
            config.scenario,
            crate::run::list_text()
        ))
    })?;
    Ok(aaubot_core::sim::ScenarioSpec {
        perturbation: config.plant,
        ..*spec
    })
}

fn scenario_arg(a: &args::Args) -> Result<&'static aaubot_core::sim::ScenarioSpec, CliError> {
    let name = a.value("scenario").unwrap_or("ideal");
    aaubot_core::sim::scenario(name).ok_or_else(|| {
        CliError::Usage(format!(
            "unknown scenario {name:?}\n{}",
            crate::run::list_text()
        ))
    })
}
