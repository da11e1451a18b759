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
use aaubot_core::control::posture::PostureController;
use aaubot_core::control::sampled::{JointLoopReport, analyze_posture_loops};
use aaubot_core::dynamics::control_model::{ACTUATED, ACTUATED_COUNT};
use aaubot_core::trajectory::GaitPlan;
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
