//! `aaubot fts-calibration`: the calibration of Appendix A on simulated loads.

use super::{JSON, PARAMS, integer, io, load, no_positionals, number, parse_opts};
use crate::CliError;
use crate::args::OptSpec;
use std::io::Write;

/// The options of `aaubot fts-calibration`.
pub const OPTS: &[OptSpec] = &[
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

/// Runs `aaubot fts-calibration` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, _err: &mut dyn Write) -> Result<(), CliError> {
    use aaubot_core::fts::simulate_calibration;
    let a = parse_opts("fts-calibration", argv, OPTS)?;
    no_positionals("fts-calibration", &a, OPTS)?;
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
