//! `aaubot gait-report`: a clinical gait report of a walk (docs/gait-analysis.md).

use super::{PRESET, SET, config_arg, no_positionals, parse_opts};
use crate::CliError;
use crate::args::OptSpec;
use crate::{files, gait_report};
use std::io::Write;

/// The options of `aaubot gait-report`.
pub const OPTS: &[OptSpec] = &[
    OptSpec {
        name: "pattern",
        short: None,
        takes_value: true,
        help: "NAME:SIDE:SEVERITY (e.g. stiff-knee:right:0.5); default the healthy gait",
    },
    OptSpec {
        name: "seeds",
        short: None,
        takes_value: true,
        help: "sensor seeds: a range A-B or a list (default 1-3); the curves are their mean, the healthy band their range",
    },
    OptSpec {
        name: "out",
        short: None,
        takes_value: true,
        help: "folder for report.json, kinematics.png, kinetics.png, moments.png, report.html (required)",
    },
    PRESET,
    SET,
];

/// Runs `aaubot gait-report` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], _out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("gait-report", argv, OPTS)?;
    no_positionals("gait-report", &a, OPTS)?;
    let dir = a
        .value("out")
        .ok_or_else(|| CliError::Usage("`aaubot gait-report` needs --out DIR".into()))?;
    let mut config = config_arg(&a, "ideal")?;
    // The reference: the same configuration walking the healthy gait, nominal plant.
    let healthy = gait_report::healthy_reference(&config).map_err(CliError::Usage)?;
    if let Some(p) = a.value("pattern") {
        config = config
            .set("scenario", &format!("pattern:{p}"))
            .map_err(|e| CliError::Usage(format!("--pattern: {e}")))?;
    }
    let seeds = match a.value("seeds") {
        Some(text) => super::matrix::seeds(text)?,
        None => vec![1, 2, 3],
    };
    let started = std::time::Instant::now();
    let (report, walks) =
        gait_report::build(&config, &healthy, &seeds, err).map_err(CliError::Failed)?;
    let kinematics = gait_report::kinematics_png(&report);
    let kinetics = gait_report::kinetics_png(&report, &walks[0]);
    let moments = gait_report::moments_png(&report);
    let html = gait_report::html(&report, &kinematics, &kinetics, &moments);
    let json =
        serde_json::to_string_pretty(&report).map_err(|e| CliError::Failed(e.to_string()))?;
    std::fs::create_dir_all(dir).map_err(|e| CliError::Failed(format!("{dir}: {e}")))?;
    let path = |name: &str| std::path::Path::new(dir).join(name);
    for (name, bytes) in [
        ("report.json", json.as_bytes()),
        ("kinematics.png", &kinematics[..]),
        ("kinetics.png", &kinetics[..]),
        ("moments.png", &moments[..]),
        ("report.html", html.as_bytes()),
    ] {
        files::write_atomic(path(name), bytes).map_err(CliError::Failed)?;
    }
    let _ = writeln!(
        err,
        "wrote {dir}/report.json, kinematics.png, kinetics.png, moments.png, report.html in {:.1} s: {} , gait profile score {:.2} deg",
        started.elapsed().as_secs_f64(),
        report.pattern,
        report.gait_profile_score_deg
    );
    Ok(())
}
