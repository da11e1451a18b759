//! `aaubot search`: the gait searches of Section 7.4 (A, B) and ours (C).

use super::{PARAMS, THREADS, integer, io, load, load_gait, no_positionals, number, parse_opts};
use crate::CliError;
use crate::args::{OptSpec, usage};
use crate::{figures, files, search};
use std::io::Write;

/// The options of `aaubot search`.
pub const OPTS: &[OptSpec] = &[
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
        help: "write every variant and the summary as JSON to FILE (- for standard output; the text summary then goes to standard error)",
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
    THREADS,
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

/// Runs `aaubot search` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    use aaubot_core::trajectory::search::{SearchGrid, best};
    let a = parse_opts("search", argv, OPTS)?;
    no_positionals("search", &a, OPTS)?;
    let (name, grid) = match a.value("grid") {
        Some("a") => ("A", SearchGrid::a()),
        Some("b") => ("B", SearchGrid::b()),
        Some("c") => ("C", SearchGrid::c()),
        other => {
            return Err(CliError::Usage(format!(
                "--grid must be a, b or c, got {other:?}\n{}",
                usage(OPTS)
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
    // `--json -` makes standard output the JSON, so the summary goes to standard error.
    let json_to_stdout = a.value("json") == Some("-");
    let mut summary = Vec::new();
    let text: &mut dyn Write = &mut summary;
    writeln!(
        text,
        "search {name}: {} variants in {seconds:.1} s ({} threads)",
        results.len(),
        settings.threads
    )
    .map_err(io)?;
    writeln!(text, "valid {valid}; invalid: reach (V_l) {reach}, angle limit (V_a) {angle}, margin (V_sm) {margin}").map_err(io)?;
    let heights: Vec<String> = by_height
        .iter()
        .map(|(h, v, n)| format!("{h} m {v}/{n}"))
        .collect();
    writeln!(text, "valid by min pelvis height: {}", heights.join(", ")).map_err(io)?;
    let top: Vec<String> = failures
        .iter()
        .take(6)
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    if !top.is_empty() {
        writeln!(text, "first failures: {}", top.join(", ")).map_err(io)?;
    }
    match best {
        Some(b) => {
            writeln!(
                text,
                "{:<26} {:>10} {:>10}",
                "best variant", "found", "Table 7.3"
            )
            .map_err(io)?;
            for (k, v) in b.params.varied().iter().enumerate() {
                writeln!(text, "{:<26} {:>10.4} {:>10.4}", names[k], v, table[k]).map_err(io)?;
            }
            writeln!(
                text,
                "{:<26} {:>10.4} (at {:.2} s)",
                "min stability margin [m]", b.min_margin_m, b.min_margin_time_s
            )
            .map_err(io)?;
        }
        None => writeln!(text, "no valid variant").map_err(io)?,
    }
    if json_to_stdout {
        err.write_all(&summary).map_err(io)?;
    } else {
        out.write_all(&summary).map_err(io)?;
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
        let json =
            serde_json::to_string_pretty(&doc).map_err(|e| CliError::Failed(e.to_string()))?;
        if json_to_stdout {
            writeln!(out, "{json}").map_err(io)?;
        } else {
            staged
                .write(std::path::Path::new(path), json.as_bytes())
                .map_err(CliError::Failed)?;
            let _ = writeln!(err, "wrote {path}");
        }
    }
    staged.commit().map_err(CliError::Failed)?;
    Ok(())
}
