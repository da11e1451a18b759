//! `aaubot capture` (a frame-routed scenario's traffic: candump logs per CAN bus, raw dumps
//! per serial line, and the inputs the controller used), `aaubot operator` (operator commands
//! against a scenario) and the bus figures `aaubot run --frames` adds to its report.

use aaubot_core::io::can::format_candump;
use aaubot_core::model::RobotModel;
use aaubot_core::operator::{Command, Operator, Reply};
use aaubot_core::rig::serial::FTS_LINES;
use aaubot_core::rig::{BUSES, BusSettings};
use aaubot_core::sim::{BusReport, ClosedLoop, LoopSettings, ScenarioSpec};
use std::io::Write;
use std::path::Path;

/// The files of a capture, relative to its folder.
pub fn capture_files() -> Vec<String> {
    let mut f: Vec<String> = (1..=BUSES).map(|b| format!("can{b}.log")).collect();
    f.extend((1..=FTS_LINES).map(|k| format!("fts{k}.sosm")));
    f.push("imu.mt".into());
    f.push("inputs.csv".into());
    f
}

/// Runs `spec` through frames for `seconds` with every bus and line recorded, and writes the
/// capture into `dir`: `canB.log` (candump, interface `canB`), `ftsK.sosm` (raw SOSM bytes of
/// line K: 1-3 right foot, 4-6 left), `imu.mt` (raw MTData frames) and `inputs.csv` (per
/// control cycle: the encoder counts, motor speeds and strains the controller used).
pub fn capture(
    model: &RobotModel,
    spec: &ScenarioSpec,
    settings: &LoopSettings,
    seconds: f64,
    dir: &Path,
) -> Result<(ClosedLoop, Vec<String>), String> {
    let mut settings = settings.clone();
    settings.bus.get_or_insert_with(BusSettings::default);
    let mut run = ClosedLoop::new(model, spec, &settings).map_err(|e| e.to_string())?;
    {
        let io = run.frame_io_mut().expect("a frame-routed run");
        io.bus.set_capture(true);
        io.serial.set_capture(true);
        io.record_inputs(true);
    }
    run.run(seconds, &mut |_| {});
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let io = run.frame_io().expect("a frame-routed run");
    let mut logs = vec![String::new(); BUSES];
    for c in io.bus.captured() {
        let b = usize::from(c.bus) - 1;
        logs[b].push_str(&format_candump(
            c.time_s,
            &format!("can{}", c.bus),
            &c.frame,
        ));
        logs[b].push('\n');
    }
    let write = |name: &str, bytes: &[u8]| crate::files::write_atomic(dir.join(name), bytes);
    for (b, log) in logs.iter().enumerate() {
        write(&format!("can{}.log", b + 1), log.as_bytes())?;
    }
    if let Some(lines) = io.serial.captured() {
        for k in 0..FTS_LINES {
            write(&format!("fts{}.sosm", k + 1), &lines[k])?;
        }
        write("imu.mt", &lines[FTS_LINES])?;
    }
    write("inputs.csv", inputs_csv(io.recorded_inputs()).as_bytes())?;
    Ok((run, capture_files()))
}

/// The controller's inputs as CSV: time, 19 encoder counts, 19 speeds, 12 strains.
pub fn inputs_csv(rows: &[aaubot_core::plant::sensors::SensorReadings]) -> String {
    let mut s = String::from("t_s");
    for j in 1..=19 {
        s.push_str(&format!(",qc_j{j:02}"));
    }
    for j in 1..=19 {
        s.push_str(&format!(",rpm_j{j:02}"));
    }
    for foot in ["r", "l"] {
        for c in 0..6 {
            s.push_str(&format!(",strain_{foot}{c}_um_m"));
        }
    }
    s.push('\n');
    for r in rows {
        s.push_str(&format!("{}", r.time_s));
        for v in r.encoder_qc {
            s.push_str(&format!(",{v}"));
        }
        for v in r.motor_rpm {
            s.push_str(&format!(",{v}"));
        }
        for v in r.fts_strain.iter().flatten() {
            s.push_str(&format!(",{v}"));
        }
        s.push('\n');
    }
    s
}

/// The bus lines of a report's summary.
pub fn bus_summary(b: &BusReport) -> String {
    let mut s = String::from(
        "  buses: load / deadline misses / lost / CRC errors / last TxPDO after SYNC\n",
    );
    for x in &b.buses {
        s.push_str(&format!(
            "    bus {}: {:5.1} % / {} / {} / {} / {:.0} us\n",
            x.bus,
            100.0 * x.max_load,
            x.deadline_misses,
            x.lost_frames,
            x.crc_errors,
            1e6 * x.last_txpdo_latency_s
        ));
    }
    s.push_str(&format!(
        "  TxPDOs missing {}, EMCYs {}\n",
        b.missing_txpdos,
        b.emcy.len()
    ));
    for (t, node, code) in b.emcy.iter().take(10) {
        s.push_str(&format!(
            "    {t:.3} s node {node}: {code:#06x} {}\n",
            aaubot_core::operator::fault_name(*code)
        ));
    }
    s
}

/// Runs operator `script` (commands separated by `,`; `wait SECONDS` lets the session run)
/// on `spec`, writing one JSON line per command to `out`. Stops at the first refusal, which is
/// returned as the error.
pub fn operator(
    model: &RobotModel,
    spec: &ScenarioSpec,
    settings: &LoopSettings,
    script: &[String],
    out: &mut dyn Write,
) -> Result<Operator, String> {
    let mut op = Operator::new(model, spec, settings)?;
    let rate = settings.control_rate_hz;
    let words: Vec<&str> = script.iter().map(String::as_str).collect();
    for step in words.split(|w| *w == ",").filter(|s| !s.is_empty()) {
        if step[0] == "wait" {
            let s: f64 = step
                .get(1)
                .and_then(|v| v.parse().ok())
                .filter(|v: &f64| v.is_finite() && *v >= 0.0 && *v <= 3600.0)
                .ok_or("wait needs SECONDS (0-3600)")?;
            for _ in 0..(s * rate).round() as usize {
                op.tick();
            }
            let line = serde_json::json!({
                "command": "wait",
                "seconds": s,
                "stage": op.stage(),
                "time_s": op.run().time_s(),
                "fell": op.run().fell(),
            });
            writeln!(out, "{line}").map_err(|e| e.to_string())?;
            continue;
        }
        let command = Command::parse(step)?;
        let result = op.command(command);
        // A command takes one control period.
        op.tick();
        let line = match &result {
            Ok(reply) => serde_json::json!({
                "command": step.join(" "),
                "ok": true,
                "stage": op.stage(),
                "reply": reply_json(reply),
            }),
            Err(r) => serde_json::json!({
                "command": step.join(" "),
                "ok": false,
                "refusal": r,
            }),
        };
        writeln!(out, "{line}").map_err(|e| e.to_string())?;
        if let Err(r) = result {
            return Err(r.to_string());
        }
    }
    Ok(op)
}

fn reply_json(r: &Reply) -> serde_json::Value {
    match r {
        Reply::ErrorHistory(h) => serde_json::Value::Array(
            h.iter()
                .map(|(node, codes)| {
                    serde_json::json!({
                        "node": node,
                        "errors": codes.iter().map(|c| serde_json::json!({
                            "code": format!("{c:#06x}"),
                            "name": aaubot_core::operator::fault_name(*c),
                        })).collect::<Vec<_>>(),
                    })
                })
                .collect(),
        ),
        other => serde_json::to_value(other).unwrap_or_default(),
    }
}
