//! `aaubot analyze`: the posture loop of every joint as the sampled system it is
//! (`control::sampled`): the two-mass drive held over the control period, the UKF in steady
//! state with its own implicit model, and the computed-torque LQR, linearised at the middle of
//! the gait's first SSP-R and SSP-L. Prints the closed loop's spectral radius per joint (below 1
//! is stable) with the UKF taking one implicit step per sample (the design before issue 16) and
//! the configured number (after), at each control rate.

use super::{
    GAIT, PARAMS, PRESET, RATES, SET, config_arg, emit_json, io, no_positionals, parse_opts,
};
use crate::CliError;
use crate::args::OptSpec;
use crate::files;
use aaubot_core::control::feedforward::{FeedforwardDemand, Peaks, feedforward_demand};
use aaubot_core::control::posture::{CurrentDemand, PostureController};
use aaubot_core::control::sampled::{JointLoopReport, analyze_posture_loops};
use aaubot_core::dynamics::control_model::{ACTUATED, ACTUATED_COUNT};
use aaubot_core::model::RobotModel;
use aaubot_core::trajectory::GaitPlan;
use aaubot_core::trajectory::track::ReferenceTrack;
use std::fmt::Write as _;
use std::io::Write;

/// The options of `aaubot analyze`.
pub const OPTS: &[OptSpec] = &[
    RATES,
    OptSpec {
        name: "json",
        short: None,
        takes_value: true,
        help: "write every joint, posture, rate and filter setting as JSON to FILE (- for standard output)",
    },
    OptSpec {
        name: "feedforward",
        short: None,
        takes_value: false,
        help: "instead: what the gait asks of each drive with no tracking error (the posture law on its own reference over one cycle at the first rate; control::feedforward), against the current limit",
    },
    GAIT,
    PRESET,
    SET,
    PARAMS,
];

/// Runs `aaubot analyze` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, _err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("analyze", argv, OPTS)?;
    no_positionals("analyze", &a, OPTS)?;
    let config = config_arg(&a, "ideal")?;
    let rates = match a.value("rates") {
        Some(text) => super::matrix::rates(text)?,
        None => vec![250.0, 400.0, 500.0],
    };
    if let Some(p) = a.value("json").filter(|p| *p != "-") {
        files::check_output(p).map_err(|e| CliError::Usage(format!("--json: {e}")))?;
    }
    let plan = GaitPlan::new(&config.model, &config.gait)
        .map_err(|e| CliError::Failed(format!("gait: {e}")))?;
    if a.has("feedforward") {
        return feedforward(&a, &config, &plan, rates[0], out);
    }
    let posture = PostureController::new(&config.model, config.control.posture)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let configured = config.control.filter.substeps;
    let substeps: Vec<u32> = if configured == 1 {
        vec![1]
    } else {
        vec![1, configured]
    };
    let reports = analyze_posture_loops(
        &config.model,
        &plan,
        posture.gains(),
        &config.control.filter,
        &rates,
        &substeps,
    );
    if emit_json(&a, &to_json(&config.model, &reports), out)? {
        return Ok(());
    }
    write!(out, "{}", table(&config.model, &reports, &rates, &substeps)).map_err(io)
}

/// `--feedforward`: the gait's feedforward demand over one cycle at `rate_hz`, as a table or
/// JSON.
fn feedforward(
    a: &crate::args::Args,
    config: &aaubot_core::config::Config,
    plan: &GaitPlan,
    rate_hz: f64,
    out: &mut dyn Write,
) -> Result<(), CliError> {
    let track = ReferenceTrack::of_gait(plan, rate_hz)
        .map_err(|e| CliError::Failed(format!("gait: {e:?}")))?;
    let model = &config.model;
    let posture = &config.control.posture;
    let d = feedforward_demand(model, posture, &track, track.span_s()).map_err(CliError::Failed)?;
    let mut value = demand_json(model, &d);
    value["rate_hz"] = serde_json::json!(rate_hz);
    value["cycle_s"] = serde_json::json!(track.span_s());
    if emit_json(a, &value, out)? {
        return Ok(());
    }
    write!(out, "{}", feedforward_table(model, &d, track.span_s())).map_err(io)
}

fn feedforward_table(model: &RobotModel, d: &FeedforwardDemand, cycle_s: f64) -> String {
    let mut s = format!(
        "feedforward current per drive over one {cycle_s:.1} s cycle, no tracking error (x the limit; parts at the peak in A)\n{:<26} {:>7} {:>9} {:>7} {:>8} {:>9} {:>7} {:>9} {:>7} {:>9} {:>7}\n",
        "joint",
        "limit A",
        "over iN s",
        "peak",
        "at s",
        "over s",
        "SSP pk",
        "inertial",
        "load",
        "friction",
        "rotor"
    );
    let p = &d.all.parts;
    for (a, &j) in ACTUATED.iter().enumerate() {
        let mark = if d.all.over_limit[a] > 1.0 { '!' } else { ' ' };
        let _ = writeln!(
            s,
            "{:<26} {:>7.2} {:>9.2} {:>6.2}{mark} {:>8.2} {:>9.3} {:>7.2} {:>9.2} {:>7.2} {:>9.2} {:>7.2}",
            model.joint_label(j),
            d.limit_a[a],
            d.seconds_over_nominal[a],
            d.all.over_limit[a],
            d.all.at_s[a],
            d.all.seconds_over_limit[a],
            d.single_support.over_limit[a],
            p.inertial_a[a],
            p.load_a[a],
            p.friction_a[a],
            p.rotor_a[a],
        );
    }
    s
}

/// The feedforward demand as JSON: per joint in the order of `joints`, and the worst joint
/// with the parts of its peak.
pub(crate) fn demand_json(model: &RobotModel, d: &FeedforwardDemand) -> serde_json::Value {
    let mut v = serde_json::json!({
        "joints": ACTUATED.iter().map(|&j| model.joint_label(j)).collect::<Vec<_>>(),
        "limit_a": d.limit_a,
        "seconds_over_nominal": d.seconds_over_nominal,
    });
    peaks_json(model, &d.all, "", &mut v);
    peaks_json(model, &d.single_support, "_single_support", &mut v);
    v
}

/// `peaks`' entries into `v`, each key ending in `suffix`.
fn peaks_json(model: &RobotModel, peaks: &Peaks, suffix: &str, v: &mut serde_json::Value) {
    let w = peaks.worst_joint();
    let entries = [
        ("peak_over_limit", serde_json::json!(peaks.over_limit)),
        ("peak_at_s", serde_json::json!(peaks.at_s)),
        (
            "seconds_over_limit",
            serde_json::json!(peaks.seconds_over_limit),
        ),
        (
            "worst_joint",
            serde_json::json!(model.joint_label(ACTUATED[w])),
        ),
        (
            "worst_peak_over_limit",
            serde_json::json!(peaks.over_limit[w]),
        ),
        ("worst_at_s", serde_json::json!(peaks.at_s[w])),
        (
            "worst_seconds_over_limit",
            serde_json::json!(peaks.seconds_over_limit[w]),
        ),
        ("worst_parts_a", parts(&peaks.parts, w)),
    ];
    for (key, value) in entries {
        v[format!("{key}{suffix}")] = value;
    }
}

/// Joint `a`'s demand and its parts [A].
fn parts(p: &CurrentDemand, a: usize) -> serde_json::Value {
    serde_json::json!({
        "demand": p.demand_a[a],
        "inertial": p.inertial_a[a],
        "load": p.load_a[a],
        "friction": p.friction_a[a],
        "rotor": p.rotor_a[a],
    })
}

fn to_json(
    model: &aaubot_core::model::RobotModel,
    reports: &[JointLoopReport],
) -> serde_json::Value {
    serde_json::Value::Array(
        reports
            .iter()
            .map(|r| {
                serde_json::json!({
                    "joint": model.joint_label(ACTUATED[r.actuated]),
                    "posture": r.posture.name(),
                    "rate_hz": r.rate_hz,
                    "filter_substeps": r.filter_substeps,
                    "link_inertia_kgm2": r.link_inertia,
                    "spectral_radius": r.spectral_radius,
                    "dominant_re": r.dominant.re,
                    "dominant_im": r.dominant.im,
                    "dominant_hz": r.dominant_hz(),
                    "stable": r.spectral_radius < 1.0,
                })
            })
            .collect(),
    )
}

/// One row per joint and posture; per rate and filter setting the spectral radius (with `!`
/// where the loop is unstable, and the dominant frequency).
fn table(
    model: &aaubot_core::model::RobotModel,
    reports: &[JointLoopReport],
    rates: &[f64],
    substeps: &[u32],
) -> String {
    let mut s = String::from(
        "spectral radius of each joint's sampled loop (plant ZOH + UKF + LQR; < 1 stable, ! unstable, with the dominant frequency)\n",
    );
    let _ = write!(s, "{:<26} {:<6}", "joint", "stance");
    for r in rates {
        for n in substeps {
            let _ = write!(s, " {:>17}", format!("{r:.0}Hz ukf x{n}"));
        }
    }
    s.push('\n');
    for posture in ["ssp-r", "ssp-l"] {
        for a in 0..ACTUATED_COUNT {
            let _ = write!(s, "{:<26} {:<6}", model.joint_label(ACTUATED[a]), posture);
            for &rate in rates {
                for &n in substeps {
                    let cell = reports
                        .iter()
                        .find(|r| {
                            r.actuated == a
                                && r.posture.name() == posture
                                && r.rate_hz == rate
                                && r.filter_substeps == n
                        })
                        .map_or("-".to_string(), |r| {
                            let mark = if r.spectral_radius < 1.0 { ' ' } else { '!' };
                            format!("{:.4}{mark} {:>5.0}Hz", r.spectral_radius, r.dominant_hz())
                        });
                    let _ = write!(s, " {cell:>17}");
                }
            }
            s.push('\n');
        }
    }
    let unstable = |n: u32| {
        reports
            .iter()
            .filter(|r| r.filter_substeps == n && r.spectral_radius >= 1.0)
            .count()
    };
    for &n in substeps {
        let _ = writeln!(
            s,
            "UKF with {n} implicit step(s) per sample: {} of {} loops unstable",
            unstable(n),
            reports.iter().filter(|r| r.filter_substeps == n).count()
        );
    }
    s
}
