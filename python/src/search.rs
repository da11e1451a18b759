//! `aaubot.search`: the gait search of Section 7.4 (grids A and B of Table 7.1 as printed, and
//! our C) on a thread pool with the GIL released. Variants are handed out and stored by index,
//! so the result does not depend on the number of threads (as `aaubot search`).

use crate::config::Config;
use aaubot_core::trajectory::GaitParams;
use aaubot_core::trajectory::search::{SearchGrid, VariantResult, best, evaluate_variant};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The grid by its name.
fn grid(py: Python<'_>, name: &str) -> PyResult<SearchGrid> {
    match name {
        "a" | "A" => Ok(SearchGrid::a()),
        "b" | "B" => Ok(SearchGrid::b()),
        "c" | "C" => Ok(SearchGrid::c()),
        other => Err(crate::config_error(
            py,
            "grid",
            &format!("grid {other:?}: not a, b or c (Table 7.1's searches A and B, our C)"),
        )),
    }
}

/// Evaluates every variant of `grid` on `threads` threads, in index order.
fn evaluate_all(
    model: &aaubot_core::model::RobotModel,
    grid: &SearchGrid,
    base: &GaitParams,
    rate_hz: f64,
    margin_rad: f64,
    full: bool,
    threads: usize,
) -> Vec<VariantResult> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<VariantResult>>> = Mutex::new(vec![None; grid.len()]);
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= grid.len() {
                        break;
                    }
                    let r = evaluate_variant(model, grid, base, i, rate_hz, margin_rad, !full);
                    results.lock().expect("no worker panics holding the lock")[i] = Some(r);
                }
            });
        }
    });
    results
        .into_inner()
        .expect("the workers ended")
        .into_iter()
        .map(|r| r.expect("every index evaluated"))
        .collect()
}

/// One variant as a dict: `index`, `params` (the gait, as `gait.<field>` keys name it),
/// `valid`, `min_margin_m`, `min_margin_time_s`, `failure` (`reach` / `angle` / `margin` / ...
/// with `failure_time_s`, or `None`).
fn variant<'py>(py: Python<'py>, r: &VariantResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("index", r.index)?;
    let params = serde_json::to_value(&r.params)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    d.set_item("params", crate::convert::value(py, &params)?)?;
    d.set_item("valid", r.invalid.is_none())?;
    d.set_item("min_margin_m", r.min_margin_m)?;
    d.set_item("min_margin_time_s", r.min_margin_time_s)?;
    d.set_item("failure", r.invalid.as_ref().map(|i| i.reason.condition()))?;
    d.set_item("failure_time_s", r.invalid.as_ref().map(|i| i.time_s))?;
    Ok(d)
}

/// The gait search of Section 7.4 over `grid` (`"a"`: Table 7.1's 6,237 variants, `"b"`: 693,
/// `"c"`: ours) around `config`'s gait, sampled at `rate_hz` (100 Hz) with the joint limit
/// margin `limit_margin_deg` (2 deg). With `full`, every variant is evaluated over the whole
/// cycle. Returns `{"grid", "variants": [...], "valid_count", "best"}` (`best`: the valid
/// variant with the largest minimum margin, ties to the lower index; `None` if none is valid).
#[pyfunction]
#[pyo3(signature = (grid="b", config=None, rate_hz=100.0, limit_margin_deg=2.0, full=false, threads=None))]
pub fn search<'py>(
    py: Python<'py>,
    grid: &str,
    config: Option<PyRef<'_, Config>>,
    rate_hz: f64,
    limit_margin_deg: f64,
    full: bool,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let name = grid.to_ascii_lowercase();
    let g = self::grid(py, &name)?;
    let config = config.map_or_else(aaubot_core::config::Config::default, |c| c.inner.clone());
    if !(rate_hz.is_finite() && (1.0..=10_000.0).contains(&rate_hz)) {
        return Err(crate::config_error(
            py,
            "rate_hz",
            &format!("rate_hz {rate_hz}: not within 1-10000 Hz"),
        ));
    }
    if !(limit_margin_deg.is_finite() && (0.0..=45.0).contains(&limit_margin_deg)) {
        return Err(crate::config_error(
            py,
            "limit_margin_deg",
            &format!("limit_margin_deg {limit_margin_deg}: not within 0-45 deg"),
        ));
    }
    let threads = threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, 256);
    let margin = limit_margin_deg.to_radians();
    let results = py.detach(|| {
        evaluate_all(
            &config.model,
            &g,
            &config.gait,
            rate_hz,
            margin,
            full,
            threads,
        )
    });
    let out = PyDict::new(py);
    out.set_item("grid", name)?;
    let list = PyList::empty(py);
    for r in &results {
        list.append(variant(py, r)?)?;
    }
    out.set_item("variants", list)?;
    out.set_item(
        "valid_count",
        results.iter().filter(|r| r.invalid.is_none()).count(),
    )?;
    out.set_item("best", best(&results).map(|b| variant(py, b)).transpose()?)?;
    Ok(out)
}
