//! The `aaubot` command-line tool. Each subcommand is a function from arguments to output, so the
//! tests call them in-process exactly as the binary does.
//!
//! Subcommands (public interface, documented in the README): `model`, `inspect`, `export`,
//! `bench`, `help`.

pub mod args;
pub mod bench;
pub mod buses;
pub mod busload;
pub mod codecs;
pub mod export;
pub mod figures;
pub mod files;
pub mod params;
pub mod plot;
pub mod render;
pub mod report;
pub mod run;
pub mod search;
pub mod sketch;
pub mod view;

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
        help: "ssp-r (default), ssp-l, pelvis or floating",
    },
    OptSpec {
        name: "qd",
        short: None,
        takes_value: true,
        help: "joint rates for the Coriolis term: 19 (rad/s, thesis order) or the model's coordinates",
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
const SEARCH_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "grid",
        short: None,
        takes_value: true,
        help: "a (6237 variants) or b (693) of Table 7.1, or c (3150, our extension around Table 7.3)",
    },
    OptSpec {
        name: "json",
        short: None,
        takes_value: true,
        help: "write every variant and the summary as JSON to FILE",
    },
    OptSpec {
        name: "plot",
        short: None,
        takes_value: true,
        help: "write the valid variants against their parameters, the best circled (Figures 7.4/7.5), as search_<grid>.png into DIR",
    },
    OptSpec {
        name: "full",
        short: None,
        takes_value: false,
        help: "sample every variant over the whole cycle (default: stop at the first failure, as the thesis's assertion blocks)",
    },
    OptSpec {
        name: "threads",
        short: None,
        takes_value: true,
        help: "worker threads (default: all cores)",
    },
    OptSpec {
        name: "rate",
        short: None,
        takes_value: true,
        help: "samples per second over the cycle (default 100)",
    },
    OptSpec {
        name: "gait",
        short: None,
        takes_value: true,
        help: "JSON gait parameters for the fixed values (default: Table 7.1)",
    },
    PARAMS,
];
const TRAJECTORY_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "gait",
        short: None,
        takes_value: true,
        help: "JSON gait parameters, any subset (default: Table 7.3)",
    },
    OptSpec {
        name: "csv",
        short: None,
        takes_value: true,
        help: "write the reference (time, phase, theta_1..19, rates, GCoM, margin) to FILE",
    },
    OptSpec {
        name: "plot",
        short: None,
        takes_value: true,
        help: "write PNG plots (Figures 7.6-7.9 and the keyframes) into DIR",
    },
    OptSpec {
        name: "rate",
        short: None,
        takes_value: true,
        help: "samples per second (default 100)",
    },
    JSON,
    PARAMS,
];
const DECODE_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "sosm",
        short: None,
        takes_value: false,
        help: "fts: start in streaming mode (SOSM) instead of telegram mode",
    },
    OptSpec {
        name: "mode",
        short: None,
        takes_value: true,
        help: "imu: output mode MTData was configured with (default 0x0004, orientation)",
    },
    OptSpec {
        name: "settings",
        short: None,
        takes_value: true,
        help: "imu: output settings (default 0x00000005, Euler + sample counter)",
    },
    PARAMS,
];
const ENCODE_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "out",
        short: Some("o"),
        takes_value: true,
        help: "fts/imu: write the raw bytes to FILE (default: hex on stdout)",
    },
    OptSpec {
        name: "node",
        short: None,
        takes_value: true,
        help: "can: EPOS node id",
    },
    OptSpec {
        name: "joints",
        short: None,
        takes_value: true,
        help: "can velocity|position|current: JOINT=VALUE,... in rad/s, rad or A (joint total)",
    },
    OptSpec {
        name: "value",
        short: None,
        takes_value: true,
        help: "controlword, sdo-write, set-output-mode, set-output-settings: the value",
    },
    OptSpec {
        name: "index",
        short: None,
        takes_value: true,
        help: "can sdo-*: object index",
    },
    OptSpec {
        name: "sub",
        short: None,
        takes_value: true,
        help: "can sdo-*: sub-index (default 0)",
    },
    OptSpec {
        name: "size",
        short: None,
        takes_value: true,
        help: "can sdo-write: bytes 1-4 (default 4)",
    },
    OptSpec {
        name: "rx",
        short: None,
        takes_value: true,
        help: "fts: receiver address (default 1)",
    },
    OptSpec {
        name: "tx",
        short: None,
        takes_value: true,
        help: "fts: transmitter address (default 0xFF, the host)",
    },
    OptSpec {
        name: "cmd",
        short: None,
        takes_value: true,
        help: "fts telegram: command byte",
    },
    OptSpec {
        name: "data",
        short: None,
        takes_value: true,
        help: "fts telegram: data bytes as hex",
    },
    OptSpec {
        name: "rate",
        short: None,
        takes_value: true,
        help: "fts start-sosm: Hz (default 1250); imu set-period: Hz (100-512)",
    },
    OptSpec {
        name: "sync",
        short: None,
        takes_value: true,
        help: "fts sosm: sync byte",
    },
    OptSpec {
        name: "a",
        short: None,
        takes_value: true,
        help: "fts sosm: channel A",
    },
    OptSpec {
        name: "b",
        short: None,
        takes_value: true,
        help: "fts sosm: channel B",
    },
    OptSpec {
        name: "roll",
        short: None,
        takes_value: true,
        help: "imu mtdata: roll [deg]",
    },
    OptSpec {
        name: "pitch",
        short: None,
        takes_value: true,
        help: "imu mtdata: pitch [deg]",
    },
    OptSpec {
        name: "yaw",
        short: None,
        takes_value: true,
        help: "imu mtdata: yaw [deg]",
    },
    OptSpec {
        name: "counter",
        short: None,
        takes_value: true,
        help: "imu mtdata: sample counter",
    },
    PARAMS,
];
const CALIBRATION_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "foot",
        short: None,
        takes_value: true,
        help: "right (Eq. A.5, default) or left (Eq. A.6)",
    },
    OptSpec {
        name: "noise",
        short: None,
        takes_value: true,
        help: "strain noise in percent of each signal (default 0.5)",
    },
    OptSpec {
        name: "floor",
        short: None,
        takes_value: true,
        help: "strain noise floor in um/m (default 0.5)",
    },
    OptSpec {
        name: "roll",
        short: None,
        takes_value: true,
        help: "extra rig tilt about x for the second set of situations, deg (default 10; 0: Table A.1 only)",
    },
    OptSpec {
        name: "seed",
        short: None,
        takes_value: true,
        help: "noise seed (default 1)",
    },
    JSON,
    PARAMS,
];
const SIM_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "hold",
        short: None,
        takes_value: true,
        help: "stand with every joint held by the drives' position mode for SECONDS",
    },
    OptSpec {
        name: "push",
        short: None,
        takes_value: true,
        help: "initial sideways pelvis speed in m/s (a shove; default 0)",
    },
    JSON,
    PARAMS,
];
const SCENE_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "source",
        short: None,
        takes_value: true,
        help: "trajectory (the planned gait replayed kinematically, default) or stand (the simulated robot holding its joints)",
    },
    OptSpec {
        name: "t",
        short: None,
        takes_value: true,
        help: "time in seconds (default 0)",
    },
    OptSpec {
        name: "gait",
        short: None,
        takes_value: true,
        help: "JSON gait parameters for --source trajectory",
    },
    OptSpec {
        name: "png",
        short: None,
        takes_value: true,
        help: "write a wireframe sketch (side, front, top) to FILE",
    },
    JSON,
    PARAMS,
];
const RENDER_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "scenario",
        short: None,
        takes_value: true,
        help: "walk (default: the planned gait, replayed kinematically), stand, or a closed-loop scenario of `aaubot run --list` (the simulated robot walking)",
    },
    OptSpec {
        name: "seconds",
        short: None,
        takes_value: true,
        help: "scenario time to render (default: one gait cycle; 2 s for stand)",
    },
    OptSpec {
        name: "fps",
        short: None,
        takes_value: true,
        help: "frames per second of scenario time (default 5)",
    },
    OptSpec {
        name: "size",
        short: None,
        takes_value: true,
        help: "frame size WxH in pixels (default 1280x720)",
    },
    OptSpec {
        name: "camera",
        short: None,
        takes_value: true,
        help: "front, side, top or follow (default follow)",
    },
    OptSpec {
        name: "out",
        short: None,
        takes_value: true,
        help: "folder for frame_00000.png ... and contact_sheet.png",
    },
    OptSpec {
        name: "gait",
        short: None,
        takes_value: true,
        help: "JSON gait parameters for the walk scenario",
    },
    OptSpec {
        name: "overlay",
        short: None,
        takes_value: false,
        help: "draw the app's panels (playback, gait parameters, plots) into the frames",
    },
    OptSpec {
        name: "preset",
        short: None,
        takes_value: true,
        help: "JSON preset: {\"scenario\", \"gait\", \"model\"}, any subset (the app's format)",
    },
    JSON,
    PARAMS,
];
const VIEW_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "scenario",
        short: None,
        takes_value: true,
        help: "walk (default), stand, or a closed-loop scenario of `aaubot run --list`",
    },
    OptSpec {
        name: "camera",
        short: None,
        takes_value: true,
        help: "front, side, top or follow (default follow)",
    },
    OptSpec {
        name: "frames",
        short: None,
        takes_value: true,
        help: "close after N frames (smoke tests)",
    },
    OptSpec {
        name: "gait",
        short: None,
        takes_value: true,
        help: "JSON gait parameters",
    },
    OptSpec {
        name: "preset",
        short: None,
        takes_value: true,
        help: "JSON preset: {\"scenario\", \"gait\", \"model\"}, any subset (the app's format)",
    },
    PARAMS,
];
const RUN_OPTS: &[OptSpec] = &[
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
        help: "simulated time (default 30: one gait cycle)",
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
    OptSpec {
        name: "seed",
        short: None,
        takes_value: true,
        help: "seed of the sensor noise (default 1)",
    },
    OptSpec {
        name: "gait",
        short: None,
        takes_value: true,
        help: "JSON gait parameters",
    },
    PARAMS,
    FRAME_OPTS[0],
    FRAME_OPTS[1],
    FRAME_OPTS[2],
    FRAME_OPTS[3],
    FRAME_OPTS[4],
    FRAME_OPTS[5],
];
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
fn bus_settings(a: &args::Args) -> Result<aaubot_core::io::bus::BusSettings, CliError> {
    let mut b = aaubot_core::io::bus::BusSettings {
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

const CAPTURE_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "scenario",
        short: None,
        takes_value: true,
        help: "scenario name (default ideal)",
    },
    OptSpec {
        name: "seconds",
        short: None,
        takes_value: true,
        help: "simulated time (default 2)",
    },
    OptSpec {
        name: "rate",
        short: None,
        takes_value: true,
        help: "control rate in Hz (default 250)",
    },
    OptSpec {
        name: "out",
        short: Some("o"),
        takes_value: true,
        help: "folder for the capture",
    },
    FRAME_OPTS[1],
    FRAME_OPTS[2],
    FRAME_OPTS[3],
    FRAME_OPTS[4],
    FRAME_OPTS[5],
];

const OPERATOR_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "scenario",
        short: None,
        takes_value: true,
        help: "scenario name (default ideal)",
    },
    OptSpec {
        name: "rate",
        short: None,
        takes_value: true,
        help: "control rate in Hz (default 250)",
    },
    FRAME_OPTS[1],
    FRAME_OPTS[2],
    FRAME_OPTS[3],
    FRAME_OPTS[4],
    FRAME_OPTS[5],
];

const BUSLOAD_OPTS: &[OptSpec] = &[
    OptSpec {
        name: "rate",
        short: None,
        takes_value: true,
        help: "control rate in Hz (default 250)",
    },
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
const ESTIMATE_FRICTION_OPTS: &[OptSpec] = &[JSON, PARAMS];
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
     \x20 inspect  [--q Q1,...,Q19] [--qd ...] [--frame ssp-r|ssp-l|pelvis|floating] [--json] [--params FILE]\n\
     \x20                                         CoM, GCoM, joints, link CoMs, feet, support polygon, margin;\n\
     \x20                                         coordinates, mass matrix, Coriolis and gravity terms\n\
     \x20 export   urdf|mjcf [-o FILE] [--params FILE]\n\
     \x20                                         the model for Pinocchio / ROS (URDF) or MuJoCo (MJCF)\n\
     \x20 sim      --hold SECONDS [--push M_S] [--json]\n\
     \x20                                         stand on both feet with the joints held; fall, forces, drift\n\
     \x20 search   --grid a|b|c [--gait FILE] [--json]\n\
     \x20                                         the gait searches of Section 7.4 (A, B) and ours (C)\n\
     \x20 trajectory [--gait FILE] [--csv FILE] [--plot DIR] [--rate HZ] [--json]\n\
     \x20                                         the static gait: verdict, margin, references, figures\n\
     \x20 scene    [--source trajectory|stand] [--t S] [--png FILE] [--json]\n\
     \x20                                         what the renderer draws at time t, and a wireframe sketch\n\
     \x20 view     [--scenario walk|stand] [--camera ...]  the app in a desktop window (needs a display)\n\
     \x20 render   [--scenario walk|stand] [--seconds S] [--fps F] [--size WxH] [--camera front|side|top|follow] [--overlay] --out DIR\n\
     \x20                                         PNG frames drawn offscreen (no window, no GPU needed) + contact sheet\n\
     \x20 decode   can|fts|imu [FILE]              device frames to JSON (EPOS/CANopen, Lorenz, Xsens)\n\
     \x20 encode   can|fts|imu ...                 device frames from JSON\n\
     \x20 fts-calibration [--json]               the calibration of Appendix A on simulated loads\n\
     \x20 run      [--scenario NAME] [--seconds S] [--rate HZ] [--frames] [--json FILE|-] [--csv FILE] [--plots DIR] [--hash]\n\
     \x20                                         the closed-loop scenarios of Chapter 9 (--list names them)\n\
     \x20 busload  [--rate HZ] [--txpdos N] [--mode M] [--json]  worst-case CAN load per bus beside Table B.1\n\
     \x20 capture  --scenario NAME --seconds S --out DIR  a frame-routed run's bus traffic (candump, raw serial)\n\
     \x20 operator [--scenario NAME] COMMAND [ARGS] [, COMMAND ...]  the operator program of Section 4.4\n\
     \x20 estimate-friction [--json]             Appendix C's friction estimation\n\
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
        "search" => cmd_search(rest, out, err),
        "trajectory" => cmd_trajectory(rest, out, err),
        "decode" => cmd_decode(rest, out, err),
        "sim" => cmd_sim(rest, out, err),
        "run" => cmd_run(rest, out, err),
        "busload" => cmd_busload(rest, out),
        "capture" => cmd_capture(rest, out, err),
        "operator" => cmd_operator(rest, out, err),
        "estimate-friction" => cmd_estimate_friction(rest, out),
        "scene" => cmd_scene(rest, out),
        "render" => cmd_render(rest, out, err),
        "view" => cmd_view(rest, out),
        "fts-calibration" => cmd_fts_calibration(rest, out),
        "encode" => cmd_encode(rest, out, err),
        "help" | "--help" | "-h" => {
            let _ = write!(out, "{}", help_text());
            Ok(())
        }
        other => Err(CliError::Usage(format!(
            "unknown command {}\n\n{}",
            aaubot_core::limits::echo_quoted(other),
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
        Err(CliError::Help(text)) => {
            let _ = write!(out, "{text}");
            0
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
    /// `--help`: the command's options, printed to standard output (exit code 0).
    Help(String),
}

/// A decode's I/O error: a closed standard output (`| head`) ends it quietly, at once.
fn decode_io(e: std::io::Error) -> CliError {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        CliError::Failed("standard output closed".into())
    } else {
        CliError::Failed(format!("decode: {e}"))
    }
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

fn cmd_model(argv: &[String], out: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("model", argv, MODEL_OPTS)?;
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
    let a = parse_opts("inspect", argv, INSPECT_OPTS)?;
    no_positionals("inspect", &a, INSPECT_OPTS)?;
    let model = load(&a)?;
    let q = match a.value("q") {
        Some(s) => report::parse_q(s).map_err(CliError::Usage)?,
        None => [0.0; aaubot_core::model::NUM_JOINTS],
    };
    let frame =
        report::Frame::parse(a.value("frame").unwrap_or("ssp-r")).map_err(CliError::Usage)?;
    let mut v = report::inspect_json(&model, &q, frame);
    let qd: Vec<f64> = match a.value("qd") {
        None => vec![0.0; aaubot_core::model::NUM_JOINTS],
        Some(s) => s
            .split(',')
            .map(|x| {
                x.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        CliError::Usage(format!(
                            "--qd: {} is not a finite number",
                            aaubot_core::limits::echo_quoted(x)
                        ))
                    })
            })
            .collect::<Result<_, _>>()?,
    };
    if let Some(d) = report::dynamics_json(&model, frame, &q, &qd).map_err(CliError::Usage)? {
        for (k, x) in d.as_object().into_iter().flatten() {
            v[k] = x.clone();
        }
    }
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
    let a = parse_opts("export", argv, EXPORT_OPTS)?;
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
            files::write_atomic(path, text).map_err(CliError::Failed)?;
            let _ = writeln!(err, "wrote {path}");
            Ok(())
        }
        None => write!(out, "{text}").map_err(io),
    }
}

fn cmd_bench(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("bench", argv, BENCH_OPTS)?;
    no_positionals("bench", &a, BENCH_OPTS)?;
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

fn cmd_search(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    use aaubot_core::trajectory::search::{SearchGrid, best};
    let a = parse_opts("search", argv, SEARCH_OPTS)?;
    no_positionals("search", &a, SEARCH_OPTS)?;
    let (name, grid) = match a.value("grid") {
        Some("a") => ("A", SearchGrid::a()),
        Some("b") => ("B", SearchGrid::b()),
        Some("c") => ("C", SearchGrid::c()),
        other => {
            return Err(CliError::Usage(format!(
                "--grid must be a, b or c, got {other:?}\n{}",
                usage(SEARCH_OPTS)
            )));
        }
    };
    let model = load(&a)?;
    let base = load_gait(a.value("gait"))?;
    let mut settings = search::SearchSettings::default();
    settings.threads = integer(&a, "threads", settings.threads as u64, 1, 256)? as usize;
    settings.rate_hz = number(&a, "rate", 100.0, 1.0, 2000.0)?;
    settings.full_cycle = a.has("full");
    let _ = writeln!(
        err,
        "search {name}{}: {} variants, {} threads, {} Hz{}",
        if name == "C" { " (ours)" } else { "" },
        grid.len(),
        settings.threads,
        settings.rate_hz,
        if settings.full_cycle {
            ", every variant over the whole cycle"
        } else {
            ""
        }
    );
    let mut last = String::new();
    let (results, seconds) = search::timed(&model, &grid, &base, &settings, &mut |d, n, el| {
        let line = search::progress_line(d, n, el);
        if line != last {
            let _ = write!(err, "\r{line}");
            last = line;
        }
    });
    let _ = writeln!(err);
    let (reach, angle, margin) = search::invalid_counts(&results);
    let valid = results.iter().filter(|r| r.invalid.is_none()).count();
    let by_height = search::valid_by_height(&grid, &results);
    let failures = search::failure_reasons(&results);
    let best = best(&results);
    let table = aaubot_core::trajectory::GaitParams::thesis_best().varied();
    let names = [
        "min pelvis height [m]",
        "pelvis height rise [m]",
        "pelvis x-movement [m]",
        "pelvis y-movement factor",
        "max torso roll [rad]",
    ];
    writeln!(
        out,
        "search {name}: {} variants in {seconds:.1} s ({} threads)",
        results.len(),
        settings.threads
    )
    .map_err(io)?;
    writeln!(out, "valid {valid}; invalid: reach (V_l) {reach}, angle limit (V_a) {angle}, margin (V_sm) {margin}").map_err(io)?;
    let heights: Vec<String> = by_height
        .iter()
        .map(|(h, v, n)| format!("{h} m {v}/{n}"))
        .collect();
    writeln!(out, "valid by min pelvis height: {}", heights.join(", ")).map_err(io)?;
    let top: Vec<String> = failures
        .iter()
        .take(6)
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    if !top.is_empty() {
        writeln!(out, "first failures: {}", top.join(", ")).map_err(io)?;
    }
    match best {
        Some(b) => {
            writeln!(
                out,
                "{:<26} {:>10} {:>10}",
                "best variant", "found", "Table 7.3"
            )
            .map_err(io)?;
            for (k, v) in b.params.varied().iter().enumerate() {
                writeln!(out, "{:<26} {:>10.4} {:>10.4}", names[k], v, table[k]).map_err(io)?;
            }
            writeln!(
                out,
                "{:<26} {:>10.4} (at {:.2} s)",
                "min stability margin [m]", b.min_margin_m, b.min_margin_time_s
            )
            .map_err(io)?;
        }
        None => writeln!(out, "no valid variant").map_err(io)?,
    }
    let mut staged = files::Staged::new();
    if let Some(out) = a.value("plot") {
        let dir = staged
            .folder(std::path::Path::new(out))
            .map_err(|e| CliError::Failed(format!("--plot: {e}")))?;
        let file = format!("search_{}.png", name.to_lowercase());
        figures::search_variants(name, &grid, &results, &dir.join(&file))
            .map_err(|e| CliError::Failed(format!("{out}: {file}: {e}")))?;
        let _ = writeln!(err, "wrote {file} in {out}");
    }
    if let Some(path) = a.value("json") {
        let variant = |r: &aaubot_core::trajectory::search::VariantResult| {
            let v = r.params.varied();
            serde_json::json!({
                "index": r.index,
                "pelvis_height_min_m": v[0], "pelvis_height_rise_m": v[1], "pelvis_x_movement_m": v[2],
                "pelvis_y_factor": v[3], "torso_roll_max_rad": v[4],
                "min_margin_m": if r.min_margin_m.is_finite() { serde_json::json!(r.min_margin_m) } else { serde_json::Value::Null },
                "min_margin_time_s": r.min_margin_time_s,
                "valid": r.invalid.is_none(),
                "invalid_condition": r.invalid.map(|i| i.reason.condition()),
                "invalid_reason": r.invalid.map(|i| i.reason.to_string()),
                "invalid_time_s": r.invalid.map(|i| i.time_s),
            })
        };
        let doc = serde_json::json!({
            "grid": name,
            "thesis": name != "C",
            "total": results.len(),
            "valid": valid,
            "invalid": { "reach": reach, "angle": angle, "margin": margin },
            "valid_by_height": by_height.iter().map(|(h, v, n)| serde_json::json!({
                "pelvis_height_min_m": h, "valid": v, "total": n,
            })).collect::<Vec<_>>(),
            "failures": failures.iter().map(|(k, n)| serde_json::json!({ "reason": k, "count": n })).collect::<Vec<_>>(),
            "best": best.map(variant),
            "thesis_best": { "pelvis_height_min_m": table[0], "pelvis_height_rise_m": table[1], "pelvis_x_movement_m": table[2], "pelvis_y_factor": table[3], "torso_roll_max_rad": table[4] },
            "seconds": seconds,
            "threads": settings.threads,
            "rate_hz": settings.rate_hz,
            "full_cycle": settings.full_cycle,
            "variants": results.iter().map(variant).collect::<Vec<_>>(),
        });
        staged
            .write(
                std::path::Path::new(path),
                serde_json::to_string_pretty(&doc)
                    .map_err(|e| CliError::Failed(e.to_string()))?
                    .as_bytes(),
            )
            .map_err(CliError::Failed)?;
        let _ = writeln!(err, "wrote {path}");
    }
    staged.commit().map_err(CliError::Failed)?;
    Ok(())
}

fn cmd_trajectory(
    argv: &[String],
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), CliError> {
    use aaubot_core::trajectory::GaitPlan;
    let a = parse_opts("trajectory", argv, TRAJECTORY_OPTS)?;
    no_positionals("trajectory", &a, TRAJECTORY_OPTS)?;
    let model = load(&a)?;
    let gait = load_gait(a.value("gait"))?;
    let rate = number(&a, "rate", 100.0, 1.0, 2000.0)?;
    let plan = GaitPlan::new(&model, &gait).map_err(|e| CliError::Failed(e.to_string()))?;
    let ev = plan.evaluate(rate, 2f64.to_radians(), false);
    let reference = plan.reference(rate).map_err(|i| {
        CliError::Failed(format!(
            "no reference at t = {:.2} s: {}",
            i.time_s, i.reason
        ))
    })?;
    let verdict = match ev.first_invalid {
        None => "valid".to_string(),
        Some(i) => format!("invalid: {} at t = {:.2} s", i.reason, i.time_s),
    };
    if a.has("json") {
        let v = serde_json::json!({
            "valid": ev.valid(),
            "verdict": verdict,
            "min_margin_m": ev.min_margin_m,
            "min_margin_time_s": ev.min_margin_time_s,
            "samples": reference.len(),
            "gait": gait,
        });
        writeln!(out, "{v}").map_err(io)?;
    } else {
        writeln!(out, "gait: {verdict}; minimum stability margin {:.4} m at {:.2} s ({} samples at {rate} Hz)", ev.min_margin_m, ev.min_margin_time_s, reference.len()).map_err(io)?;
    }
    // The outputs are staged: a command that fails writes none of them.
    let mut staged = files::Staged::new();
    if let Some(path) = a.value("csv") {
        staged
            .write(
                std::path::Path::new(path),
                trajectory_csv(&reference).as_bytes(),
            )
            .map_err(CliError::Failed)?;
    }
    if let Some(out) = a.value("plot") {
        let dir = staged
            .folder(std::path::Path::new(out))
            .map_err(|e| CliError::Failed(format!("--plot: {e}")))?;
        let fail = |e: std::io::Error| CliError::Failed(format!("{out}: {e}"));
        figures::joint_angles(&plan, &reference, &dir.join("joint_angles.png")).map_err(fail)?;
        figures::stability_margin(&plan, &reference, &dir.join("stability_margin.png"))
            .map_err(fail)?;
        figures::gcom_path(&plan, &reference, &dir.join("gcom_path.png")).map_err(fail)?;
        figures::keyframes(&plan, &dir.join("keyframes.png")).map_err(fail)?;
        // Figure 7.9 needs a renderer (a GPU or Mesa's CPU driver): without one the other
        // figures stand and the reason is said.
        let views = match render::step_views(&model, &gait, 640, 480, &dir.join("step_views.png")) {
            Ok(()) => ", step_views.png",
            Err(e) => {
                let _ = writeln!(err, "warning: step_views.png (Figure 7.9) not drawn: {e}");
                ""
            }
        };
        let _ = writeln!(
            err,
            "wrote joint_angles.png, stability_margin.png, gcom_path.png, keyframes.png{views} in {out}"
        );
    }
    staged.commit().map_err(CliError::Failed)?;
    if let Some(path) = a.value("csv") {
        let _ = writeln!(err, "wrote {path}");
    }
    Ok(())
}

/// The reference as CSV: time, phase, theta_1..19, theta_dot_1..19, GCoM x, y, margin.
pub fn trajectory_csv(reference: &[aaubot_core::trajectory::ReferenceSample]) -> String {
    use std::fmt::Write as _;
    let mut s = String::from("time_s,phase");
    for j in 1..=19 {
        let _ = write!(s, ",theta{j}_rad");
    }
    for j in 1..=19 {
        let _ = write!(s, ",theta_dot{j}_rad_s");
    }
    s.push_str(",gcom_x_m,gcom_y_m,margin_m\n");
    for r in reference {
        let phase = match r.sample.phase {
            aaubot_core::trajectory::SupportPhase::DoubleSupport => "dsp",
            aaubot_core::trajectory::SupportPhase::LeftSupport => "ssp-l",
            aaubot_core::trajectory::SupportPhase::RightSupport => "ssp-r",
        };
        let _ = write!(s, "{:.4},{phase}", r.sample.time_s);
        for v in r.sample.q.iter().chain(r.qd.iter()) {
            let _ = write!(s, ",{v:.9}");
        }
        let _ = writeln!(
            s,
            ",{:.6},{:.6},{:.6}",
            r.sample.gcom.x, r.sample.gcom.y, r.sample.margin_m
        );
    }
    s
}

/// The input of `decode`: a file, or standard input for none or `-`, read as a stream.
fn open_input(path: Option<&str>) -> Result<Box<dyn std::io::Read>, CliError> {
    match path {
        None | Some("-") => Ok(Box::new(std::io::stdin())),
        Some("") => Err(CliError::Usage("an empty input file name".into())),
        Some(p) => std::fs::File::open(p)
            .map(|f| Box::new(f) as Box<dyn std::io::Read>)
            .map_err(|e| CliError::Failed(format!("{p}: cannot read: {e}"))),
    }
}

fn cmd_decode(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("decode", argv, DECODE_OPTS)?;
    let (kind, file) = match a.positional.as_slice() {
        [k] => (k.as_str(), None),
        [k, f] => (k.as_str(), Some(f.as_str())),
        _ => {
            return Err(CliError::Usage(format!(
                "`aaubot decode` needs can, fts or imu and an optional FILE (- for stdin)\n{}",
                usage(DECODE_OPTS)
            )));
        }
    };
    let int = |name: &str, default: i64| -> Result<i64, CliError> {
        a.value(name).map_or(Ok(default), |s| {
            codecs::parse_int(s).map_err(CliError::Usage)
        })
    };
    let summary = match kind {
        "can" => {
            let model = load(&a)?;
            let map = aaubot_core::io::canopen::EposMap::new(&model);
            codecs::decode_can(&mut *open_input(file)?, &map, out).map_err(decode_io)?
        }
        "fts" => {
            codecs::decode_fts(&mut *open_input(file)?, a.has("sosm"), out).map_err(decode_io)?
        }
        "imu" => {
            let mode = u16::try_from(int("mode", 0x0004)?)
                .map_err(|_| CliError::Usage("--mode is 16 bits".into()))?;
            let settings = u32::try_from(int("settings", 0x0000_0005)?)
                .map_err(|_| CliError::Usage("--settings is 32 bits".into()))?;
            codecs::decode_imu(&mut *open_input(file)?, mode, settings, out).map_err(decode_io)?
        }
        other => {
            return Err(CliError::Usage(format!(
                "unknown device {other:?}: can, fts or imu"
            )));
        }
    };
    let _ = writeln!(err, "{}", summary.json());
    Ok(())
}

fn cmd_encode(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("encode", argv, ENCODE_OPTS)?;
    let (kind, what) = match a.positional.as_slice() {
        [k, w] => (k.as_str(), w.as_str()),
        _ => {
            return Err(CliError::Usage(format!(
                "`aaubot encode` needs a device (can, fts, imu) and a frame name\n{}",
                usage(ENCODE_OPTS)
            )));
        }
    };
    let opt = |name: &str| a.value(name).map(str::to_string);
    let bytes = match kind {
        "can" => {
            let model = load(&a)?;
            let map = aaubot_core::io::canopen::EposMap::new(&model);
            for line in codecs::encode_can(what, &opt, &map).map_err(CliError::Usage)? {
                writeln!(out, "{line}").map_err(io)?;
            }
            return Ok(());
        }
        "fts" => codecs::encode_fts(what, &opt).map_err(CliError::Usage)?,
        "imu" => codecs::encode_imu(what, &opt).map_err(CliError::Usage)?,
        other => {
            return Err(CliError::Usage(format!(
                "unknown device {other:?}: can, fts or imu"
            )));
        }
    };
    match a.value("out") {
        Some(p) => {
            files::write_atomic(p, &bytes).map_err(CliError::Failed)?;
            let _ = writeln!(err, "wrote {} bytes to {p}", bytes.len());
            Ok(())
        }
        None => writeln!(out, "{}", codecs::hex(&bytes)).map_err(io),
    }
}

fn cmd_fts_calibration(argv: &[String], out: &mut dyn Write) -> Result<(), CliError> {
    use aaubot_core::fts::simulate_calibration;
    let a = parse_opts("fts-calibration", argv, CALIBRATION_OPTS)?;
    no_positionals("fts-calibration", &a, CALIBRATION_OPTS)?;
    let model = load(&a)?;
    let p = model.params();
    let (truth, thesis_rms) = match a.value("foot").unwrap_or("right") {
        "right" => (p.fts.calibration_right, [4.7, 0.9, 0.7, 0.4, 0.9, 1.9]),
        "left" => (p.fts.calibration_left, [9.8, 6.1, 0.7, 0.9, 0.6, 7.1]),
        other => {
            return Err(CliError::Usage(format!(
                "--foot {}: right or left",
                aaubot_core::limits::echo_quoted(other)
            )));
        }
    };
    let noise = number(&a, "noise", 0.5, 0.0, 100.0)? / 100.0;
    let floor = number(&a, "floor", 0.5, 0.0, 1e6)?;
    let roll = number(&a, "roll", 10.0, -90.0, 90.0)?;
    let seed = integer(&a, "seed", 1, 0, 1_000_000_000_000_000_000)?;
    let report =
        simulate_calibration(&truth, p.gravity_mps2, roll, noise, floor, seed).map_err(|e| {
            CliError::Failed(format!(
                "{e} (Table A.1 alone ties M_z to F_y: use --roll to add tilted load cases)"
            ))
        })?;
    let names = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"];
    if a.has("json") {
        let v = serde_json::json!({
            "cases": report.cases,
            "rms_deviation_percent": names.iter().zip(report.rms_percent).map(|(n, r)| (n.to_string(), serde_json::json!(r))).collect::<serde_json::Map<_, _>>(),
            "thesis_rms_deviation_percent": names.iter().zip(thesis_rms).map(|(n, r)| (n.to_string(), serde_json::json!(r))).collect::<serde_json::Map<_, _>>(),
            "max_relative_error": report.max_relative_error,
            "estimated": report.estimated,
        });
        writeln!(out, "{v}").map_err(io)
    } else {
        writeln!(out, "FTS calibration on {} generated load cases (noise {:.2} % + {} um/m, seed {seed}); test loads of Table A.1", report.cases, noise * 100.0, floor).map_err(io)?;
        writeln!(
            out,
            "{:<6} {:>12} {:>14}",
            "axis", "RMS dev. %", "thesis (A.2/3)"
        )
        .map_err(io)?;
        for k in 0..6 {
            writeln!(
                out,
                "{:<6} {:>12.2} {:>14.1}",
                names[k], report.rms_percent[k], thesis_rms[k]
            )
            .map_err(io)?;
        }
        writeln!(
            out,
            "largest matrix element error: {:.2} % of the largest element",
            report.max_relative_error * 100.0
        )
        .map_err(io)
    }
}

fn cmd_render(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("render", argv, RENDER_OPTS)?;
    no_positionals("render", &a, RENDER_OPTS)?;
    let Some(out_dir) = a.value("out") else {
        return Err(CliError::Usage(format!(
            "`aaubot render` needs --out DIR\n{}",
            usage(RENDER_OPTS)
        )));
    };
    let camera = camera_arg(&a)?;
    let size = a.value("size").unwrap_or("1280x720");
    let (width, height) = size
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
        .filter(|(w, h)| (16..=8192).contains(w) && (16..=8192).contains(h))
        .ok_or_else(|| {
            CliError::Usage(format!(
                "--size {size:?}: give WxH, each 16..8192 pixels (e.g. 1280x720)"
            ))
        })?;
    let fps = number(&a, "fps", 5.0, 0.1, 240.0)?;
    let seconds = match a.value("seconds") {
        Some(_) => Some(number(&a, "seconds", 1.0, 0.0, 3600.0)?),
        None => None,
    };
    let (model, gait, preset_scenario) = load_with_preset(&a)?;
    let job = render::RenderJob {
        scenario: a.value("scenario").unwrap_or(preset_scenario.as_str()),
        seconds,
        fps,
        width,
        height,
        camera,
        out_dir: std::path::Path::new(out_dir),
        overlay: a.has("overlay"),
    };
    let report = render::render_frames(&model, &gait, &job, err).map_err(CliError::Failed)?;
    let fps_rendered = report.frames as f64 / report.render_s.max(1e-9);
    if a.has("json") {
        let v = serde_json::json!({
            "frames": report.frames,
            "seconds": report.seconds,
            "source": report.source,
            "adapter": report.adapter,
            "render_fps": fps_rendered,
            "out": out_dir,
        });
        let _ = writeln!(out, "{v}");
    } else {
        let _ = writeln!(
            out,
            "{} frames ({:.1} s of {}) in {out_dir}/ with contact_sheet.png; {:.1} frames/s on {}",
            report.frames, report.seconds, report.source, fps_rendered, report.adapter
        );
    }
    Ok(())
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

/// Model, gait and scenario from `--params`, `--gait` and then `--preset FILE` on top.
fn load_with_preset(
    a: &args::Args,
) -> Result<
    (
        aaubot_core::model::RobotModel,
        aaubot_core::trajectory::GaitParams,
        String,
    ),
    CliError,
> {
    let model = load(a)?;
    let gait = load_gait(a.value("gait"))?;
    let Some(path) = a.value("preset") else {
        return Ok((model, gait, "walk".to_string()));
    };
    let text = files::read_config(path).map_err(CliError::Failed)?;
    let mut app = aaubot_viewer::app::App::new(model, gait);
    app.load_preset(&text)
        .map_err(|e| CliError::Failed(format!("{path}: {e}")))?;
    Ok((
        app.model().clone(),
        app.gait().clone(),
        app.scenario().to_string(),
    ))
}

fn cmd_view(argv: &[String], out: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("view", argv, VIEW_OPTS)?;
    no_positionals("view", &a, VIEW_OPTS)?;
    let camera = camera_arg(&a)?;
    let frames = match a.value("frames") {
        Some(_) => Some(integer(&a, "frames", 1, 1, 1_000_000_000)?),
        None => None,
    };
    let (model, gait, preset_scenario) = load_with_preset(&a)?;
    let scenario = a.value("scenario").unwrap_or(preset_scenario.as_str());
    let known = render::scenarios();
    if !known.iter().any(|s| s.0 == scenario) {
        let names: Vec<&str> = known.iter().map(|s| s.0).collect();
        return Err(CliError::Usage(format!(
            "unknown scenario {scenario:?}; known: {}",
            names.join(", ")
        )));
    }
    let mut app = aaubot_viewer::app::App::new(model, gait);
    app.set_scenario(scenario);
    let drawn = view::run_window(app, camera, frames).map_err(CliError::Failed)?;
    let _ = writeln!(out, "view: {drawn} frames drawn");
    Ok(())
}

fn cmd_scene(argv: &[String], out: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("scene", argv, SCENE_OPTS)?;
    no_positionals("scene", &a, SCENE_OPTS)?;
    let model = load(&a)?;
    let t = number(&a, "t", 0.0, 0.0, 3600.0)?;
    // `trajectory` is the render scenario `walk` (the planned gait replayed kinematically).
    let scenario = match a.value("source").unwrap_or("trajectory") {
        "trajectory" => "walk",
        "stand" => "stand",
        other => {
            return Err(CliError::Usage(format!(
                "--source must be trajectory or stand, got {other:?}\n{}",
                usage(SCENE_OPTS)
            )));
        }
    };
    let gait = load_gait(a.value("gait"))?;
    let mut run = render::SceneSource::new(scenario, &model, &gait).map_err(CliError::Failed)?;
    let scene = run.scene_at(t).map_err(CliError::Failed)?;
    let what = run.describe();
    if let Some(path) = a.value("png") {
        let caption = format!("t = {:.2} s, {what}", scene.time_s);
        sketch::sketch(&scene, 400, &caption)
            .save(std::path::Path::new(path))
            .map_err(|e| CliError::Failed(format!("{path}: cannot write: {e}")))?;
    }
    if a.has("json") {
        let mut v = sketch::scene_json(&scene);
        v["source"] = serde_json::Value::from(what);
        let _ = writeln!(out, "{v}");
    } else {
        let com = scene
            .marker(aaubot_core::scene::MarkerKind::Com)
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "scene at t = {:.2} s ({what}): {} link boxes, {} support polygon points, CoM ({:.3}, {:.3}, {:.3}) m, {} contact forces",
            scene.time_s,
            scene.links.len(),
            scene.support_polygon_m.len(),
            com.x,
            com.y,
            com.z,
            scene.contact_forces.len()
        );
    }
    Ok(())
}

fn cmd_estimate_friction(argv: &[String], out: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("estimate-friction", argv, ESTIMATE_FRICTION_OPTS)?;
    no_positionals("estimate-friction", &a, ESTIMATE_FRICTION_OPTS)?;
    let model = load(&a)?;
    let exp = aaubot_core::identify::Experiment::default();
    let e = aaubot_core::identify::estimate_friction(&model, &exp).map_err(CliError::Failed)?;
    let rel = |est: f64, truth: f64| 100.0 * (est / truth - 1.0);
    if a.has("json") {
        let v = serde_json::json!({
            "joint": model.joint_label(aaubot_core::identify::JOINT),
            "viscous_nms_per_rad": e.viscous_nms_per_rad,
            "coulomb_nm": e.coulomb_nm,
            "stiction_nm": e.stiction_nm,
            "inertia_at_motor_kgm2": e.inertia_kgm2,
            "true_viscous_nms_per_rad": e.truth.0,
            "true_coulomb_nm": e.truth.1,
            "viscous_error_pct": rel(e.viscous_nms_per_rad, e.truth.0),
            "coulomb_error_pct": rel(e.coulomb_nm, e.truth.1),
            "normalised_rms_output_error": e.normalised_rms_error,
            "iterations": e.iterations,
            "samples": e.time_s.len(),
        });
        writeln!(out, "{v}").map_err(io)
    } else {
        writeln!(
            out,
            "Appendix C on {} ({} samples at {} Hz, square {} A + ramp {} A):
  viscous {:.3} Nm s/rad (plant {:.3}, {:+.2} %)
  Coulomb {:.3} Nm (plant {:.3}, {:+.2} %)
  stiction {:.2} Nm (fixed, as the thesis)
  inertia at the motor {:.3e} kg m^2
  normalised RMS output error {:.1} % (the thesis: 15 % on the real robot), {} iterations",
            model.joint_label(aaubot_core::identify::JOINT),
            e.time_s.len(),
            exp.rate_hz,
            exp.square_a,
            exp.ramp_a,
            e.viscous_nms_per_rad,
            e.truth.0,
            rel(e.viscous_nms_per_rad, e.truth.0),
            e.coulomb_nm,
            e.truth.1,
            rel(e.coulomb_nm, e.truth.1),
            e.stiction_nm,
            e.inertia_kgm2,
            100.0 * e.normalised_rms_error,
            e.iterations
        )
        .map_err(io)
    }
}

fn cmd_busload(argv: &[String], out: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("busload", argv, BUSLOAD_OPTS)?;
    no_positionals("busload", &a, BUSLOAD_OPTS)?;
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

fn cmd_run(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("run", argv, RUN_OPTS)?;
    no_positionals("run", &a, RUN_OPTS)?;
    if a.has("list") {
        return write!(out, "{}", run::list_text()).map_err(io);
    }
    let spec = scenario_arg(&a)?;
    let seconds = number(&a, "seconds", 30.0, 0.0, 3600.0)?;
    let rate = control_rate(&a, err)?;
    let model = load(&a)?;
    let mut settings = aaubot_core::sim::LoopSettings {
        control_rate_hz: rate,
        ..Default::default()
    };
    settings.gait = load_gait(a.value("gait"))?;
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
    let (run, report) =
        run::run_scenario(&model, spec, &settings, seconds, err).map_err(CliError::Failed)?;
    if let Some(path) = a.value("csv") {
        staged
            .write(std::path::Path::new(path), run::csv(&run).as_bytes())
            .map_err(CliError::Failed)?;
    }
    if let (Some(dir), Some(tmp)) = (a.value("plots"), plots_tmp.as_ref()) {
        let files = run::figures(&run, tmp).map_err(|e| CliError::Failed(format!("{dir}: {e}")))?;
        let _ = writeln!(err, "figures: {}", files.join(", "));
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

fn scenario_arg(a: &args::Args) -> Result<&'static aaubot_core::sim::ScenarioSpec, CliError> {
    let name = a.value("scenario").unwrap_or("ideal");
    aaubot_core::sim::scenario(name)
        .ok_or_else(|| CliError::Usage(format!("unknown scenario {name:?}\n{}", run::list_text())))
}

fn cmd_capture(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("capture", argv, CAPTURE_OPTS)?;
    no_positionals("capture", &a, CAPTURE_OPTS)?;
    let spec = scenario_arg(&a)?;
    let dir = a.value("out").ok_or_else(|| {
        CliError::Usage(format!(
            "`aaubot capture` needs --out DIR\n{}",
            usage(CAPTURE_OPTS)
        ))
    })?;
    let seconds = number(&a, "seconds", 2.0, 0.0, 600.0)?;
    let settings = aaubot_core::sim::LoopSettings {
        control_rate_hz: control_rate(&a, err)?,
        bus: Some(bus_settings(&a)?),
        ..Default::default()
    };
    let model = aaubot_core::model::RobotModel::thesis();
    let _ = writeln!(err, "capture {}: {seconds} s through frames ...", spec.name);
    let (run, files) = buses::capture(&model, spec, &settings, seconds, std::path::Path::new(dir))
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

fn cmd_operator(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("operator", argv, OPERATOR_OPTS)?;
    if a.positional.is_empty() {
        return Err(CliError::Usage(format!(
            "`aaubot operator` needs commands separated by `,` (`wait SECONDS` runs the session): {}\n{}",
            aaubot_core::operator::Command::NAMES.join(", "),
            usage(OPERATOR_OPTS)
        )));
    }
    let spec = scenario_arg(&a)?;
    let settings = aaubot_core::sim::LoopSettings {
        control_rate_hz: control_rate(&a, err)?,
        bus: Some(bus_settings(&a)?),
        ..Default::default()
    };
    // Commas may stick to the words (`start-motors, go`).
    let mut script = Vec::new();
    for p in &a.positional {
        let word = p.trim_end_matches(',');
        if !word.is_empty() {
            script.push(word.to_string());
        }
        if p.ends_with(',') {
            script.push(",".to_string());
        }
    }
    let model = aaubot_core::model::RobotModel::thesis();
    let op = buses::operator(&model, spec, &settings, &script, out).map_err(CliError::Failed)?;
    let _ = writeln!(
        err,
        "operator: stage {:?} at t = {:.2} s",
        op.stage(),
        op.run().time_s()
    );
    Ok(())
}

fn cmd_sim(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    use aaubot_core::plant::{Plant, PlantSettings};
    let a = parse_opts("sim", argv, SIM_OPTS)?;
    no_positionals("sim", &a, SIM_OPTS)?;
    let seconds = match a.value("hold") {
        Some(_) => number(&a, "hold", 10.0, 0.0, 3600.0)?,
        None => {
            return Err(CliError::Usage(format!(
                "`aaubot sim` needs --hold SECONDS\n{}",
                usage(SIM_OPTS)
            )));
        }
    };
    let push = number(&a, "push", 0.0, -100.0, 100.0)?;
    let model = load(&a)?;
    let mut plant = Plant::new(&model, PlantSettings::default())
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let mut s = plant.standing(&[0.0; aaubot_core::model::NUM_JOINTS]);
    s.base_velocity.v.y = push;
    let reference = s.q;
    let dt = plant.settings().dt_s;
    let steps = (seconds / dt).round() as usize;
    let started = std::time::Instant::now();
    let mut com0 = None;
    let mut last = aaubot_core::plant::PlantOutputs::default();
    let mut fell = None;
    for k in 0..steps {
        let i = plant.hold_currents(&s, &reference, 2.0, 0.01);
        last = plant.step(&mut s, &i);
        if com0.is_none() {
            com0 = Some(last.com);
        }
        if let Some(f) = plant.fall(&s) {
            fell = Some((f.to_string(), s.time_s));
            break;
        }
        if k > 0 && k % (steps / 10).max(1) == 0 {
            let _ = write!(err, "\rsim: {:.1} / {seconds:.1} s", s.time_s);
        }
    }
    let _ = writeln!(err);
    let wall = started.elapsed().as_secs_f64();
    let drift = com0.map_or(0.0, |c| (last.com - c).length());
    let normal = last.foot_normal_n[0] + last.foot_normal_n[1];
    let weight = model.total_mass_kg * model.gravity();
    let v = serde_json::json!({
        "seconds": s.time_s,
        "fell": fell.is_some(),
        "fall": fell.as_ref().map(|f| f.0.clone()),
        "fall_time_s": fell.as_ref().map(|f| f.1),
        "total_normal_force_n": normal,
        "weight_n": weight,
        "com_drift_m": drift,
        "physics_rate_hz": 1.0 / dt,
        "wall_seconds": wall,
        "real_time_factor": if wall > 0.0 { s.time_s / wall } else { 0.0 },
    });
    if a.has("json") {
        writeln!(out, "{v}").map_err(io)
    } else {
        writeln!(
            out,
            "{}: {:.2} s at {:.0} Hz; normal force {:.1} N (weight {:.1} N), CoM drift {:.2} mm, {:.0}x real time",
            if fell.is_some() { "FELL" } else { "stood" },
            s.time_s,
            1.0 / dt,
            normal,
            weight,
            drift * 1e3,
            s.time_s / wall.max(1e-9)
        )
        .map_err(io)
    }
}
