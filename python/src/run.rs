//! `aaubot.run`: one closed-loop run, as `aaubot run` makes it.

use crate::config::Config;
use aaubot_core::limits::{MAX_CONTROL_RATE_HZ, MIN_CONTROL_RATE_HZ};
use aaubot_core::sim::{self, ClosedLoop, ScenarioSpec};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// The longest run one call makes [s], as `aaubot run --seconds`.
const MAX_SECONDS: f64 = 3600.0;

/// Runs `config`'s closed-loop scenario for `seconds` (default 30 s: one Table 7.3 cycle) at
/// `rate_hz` (250 Hz, the thesis's) with sensor noise seed `seed` (1), as
/// `aaubot run --preset P --seconds S --seed N --rate R` does. Returns the report as a dict,
/// as `--json` writes it, plus `state_hash` (as `--hash` prints it) and, with `telemetry`, a
/// dict of one float array per telemetry column (the CSV's columns; `phase` 0 DSP, 1 SSP-L,
/// 2 SSP-R).
/// The GIL is released while the loop runs.
#[pyfunction]
#[pyo3(signature = (config=None, seconds=None, seed=1, rate_hz=250.0, telemetry=true))]
pub fn run<'py>(
    py: Python<'py>,
    config: Option<Config>,
    seconds: Option<f64>,
    seed: u64,
    rate_hz: f64,
    telemetry: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let config = config.map_or_else(aaubot_core::config::Config::default, |c| c.inner);
    let seconds = seconds.unwrap_or(30.0);
    let bad = |key: &str, m: String| crate::config_error(py, key, &m);
    if !(0.0..=MAX_SECONDS).contains(&seconds) {
        return Err(bad(
            "seconds",
            format!("seconds {seconds}: not within 0-{MAX_SECONDS} s"),
        ));
    }
    if !(MIN_CONTROL_RATE_HZ..=MAX_CONTROL_RATE_HZ).contains(&rate_hz) {
        return Err(bad(
            "rate_hz",
            format!("rate_hz {rate_hz}: not within {MIN_CONTROL_RATE_HZ}-{MAX_CONTROL_RATE_HZ} Hz"),
        ));
    }
    if seed == 0 {
        return Err(bad("seed", "seed 0: seeds start at 1".to_string()));
    }
    let spec = closed_loop_spec(&config).map_err(|m| bad("scenario", m))?;
    let mut settings = config.loop_settings();
    settings.control_rate_hz = rate_hz;
    settings.sensors.seed = seed;
    let outcome = py.detach(move || -> Result<_, String> {
        let started = std::time::Instant::now();
        let mut run =
            ClosedLoop::new(&config.model, &spec, &settings).map_err(|e| e.to_string())?;
        run.run(seconds, &mut |_| {});
        let report = run.report(started.elapsed().as_secs_f64());
        let json = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
        let hash = format!("{:016x}", sim::state_hash(run.state()));
        let names = sim::telemetry_column_names(run.plant().model());
        let columns = if telemetry {
            sim::telemetry_columns(&run.telemetry)
        } else {
            Vec::new()
        };
        Ok((json, hash, names, columns))
    });
    let (json, hash, names, columns) = outcome.map_err(|m| bad("scenario", m))?;
    let out = crate::convert::from_json(py, &json)?.cast_into::<PyDict>()?;
    out.set_item("state_hash", hash)?;
    if telemetry {
        let tel = PyDict::new(py);
        for (name, col) in names.iter().zip(columns) {
            tel.set_item(name, PyArray1::from_vec(py, col))?;
        }
        out.set_item("telemetry", tel)?;
    }
    Ok(out)
}

/// The closed-loop scenario of `config` with the configuration's plant; the replays are refused.
fn closed_loop_spec(config: &aaubot_core::config::Config) -> Result<ScenarioSpec, String> {
    let spec = sim::scenario(&config.scenario).ok_or_else(|| {
        format!(
            "{} is a replay, not a closed-loop scenario (see aaubot.scenarios())",
            config.scenario
        )
    })?;
    Ok(ScenarioSpec {
        perturbation: config.plant,
        ..*spec
    })
}

/// The closed-loop scenarios as `(name, what)` pairs: `group="thesis"` the 7 of Chapter 9 and
/// Appendix E's (the robustness matrix's rows), `"tests"` the controller's own (standing, balance
/// steps, pushes, the dynamic walk), `None` both.
#[pyfunction]
#[pyo3(signature = (group=None))]
pub fn scenarios<'py>(py: Python<'py>, group: Option<&str>) -> PyResult<Bound<'py, PyList>> {
    let specs: Vec<&ScenarioSpec> = match group {
        None => sim::all_scenarios().collect(),
        Some("thesis") => sim::SCENARIOS.iter().collect(),
        Some("tests") => sim::CONTROL_TESTS.iter().collect(),
        Some(other) => {
            return Err(crate::config_error(
                py,
                "group",
                &format!("group {other:?}: not thesis or tests"),
            ));
        }
    };
    PyList::new(py, specs.iter().map(|s| (s.name, s.what)))
}
