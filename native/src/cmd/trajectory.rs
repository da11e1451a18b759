//! `aaubot trajectory`: the static gait: verdict, margin, references, figures.

use super::{JSON, PARAMS, io, load, load_gait, no_positionals, number, parse_opts};
use crate::CliError;
use crate::args::OptSpec;
use crate::{figures, files, render};
use std::io::Write;

/// The options of `aaubot trajectory`.
pub const OPTS: &[OptSpec] = &[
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

/// Runs `aaubot trajectory` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    use aaubot_core::trajectory::GaitPlan;
    let a = parse_opts("trajectory", argv, OPTS)?;
    no_positionals("trajectory", &a, OPTS)?;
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
