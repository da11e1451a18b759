//! `aaubot operator`: the operator program of Section 4.4.

use super::{
    FRAME_OPTS, RATE, SCENARIO_IDEAL, bus_settings, control_rate, parse_opts, scenario_arg,
};
use crate::CliError;
use crate::args::{OptSpec, usage};
use crate::buses;
use std::io::Write;

/// The options of `aaubot operator`.
pub const OPTS: &[OptSpec] = &[
    SCENARIO_IDEAL,
    RATE,
    FRAME_OPTS[1],
    FRAME_OPTS[2],
    FRAME_OPTS[3],
    FRAME_OPTS[4],
    FRAME_OPTS[5],
];

/// Runs `aaubot operator` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("operator", argv, OPTS)?;
    if a.positional.is_empty() {
        return Err(CliError::Usage(format!(
            "`aaubot operator` needs commands separated by `,` (`wait SECONDS` runs the session): {}\n{}",
            aaubot_core::operator::Command::NAMES.join(", "),
            usage(OPTS)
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
