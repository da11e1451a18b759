//! `aaubot inspect`: CoM, GCoM, joints, link CoMs, feet, support polygon, margin; mass matrix, Coriolis and gravity terms.

use super::{JSON, PARAMS, io, load, no_positionals, parse_opts};
use crate::CliError;
use crate::args::OptSpec;
use crate::report;
use std::io::Write;

/// The options of `aaubot inspect`.
pub const OPTS: &[OptSpec] = &[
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

/// Runs `aaubot inspect` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, _err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("inspect", argv, OPTS)?;
    no_positionals("inspect", &a, OPTS)?;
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
