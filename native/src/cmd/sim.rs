//! `aaubot sim`: stand on both feet with the joints held; fall, forces, drift.

use super::{JSON, PARAMS, io, load, no_positionals, number, parse_opts};
use crate::CliError;
use crate::args::{OptSpec, usage};
use std::io::Write;

/// The options of `aaubot sim`.
pub const OPTS: &[OptSpec] = &[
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

/// Runs `aaubot sim` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    use aaubot_core::plant::{Plant, PlantSettings};
    let a = parse_opts("sim", argv, OPTS)?;
    no_positionals("sim", &a, OPTS)?;
    let seconds = match a.value("hold") {
        Some(_) => number(&a, "hold", 10.0, 0.0, 3600.0)?,
        None => {
            return Err(CliError::Usage(format!(
                "`aaubot sim` needs --hold SECONDS\n{}",
                usage(OPTS)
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
        let i = plant.hold(&s, &reference);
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
