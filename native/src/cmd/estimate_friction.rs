//! `aaubot estimate-friction`: Appendix C's friction estimation.

use super::{JSON, PARAMS, io, load, no_positionals, parse_opts};
use crate::CliError;
use crate::args::OptSpec;
use std::io::Write;

/// The options of `aaubot estimate-friction`.
pub const OPTS: &[OptSpec] = &[JSON, PARAMS];

/// Runs `aaubot estimate-friction` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, _err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("estimate-friction", argv, OPTS)?;
    no_positionals("estimate-friction", &a, OPTS)?;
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
