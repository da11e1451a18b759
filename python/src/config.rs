//! `aaubot.Config`: the one configuration of every front (core::config::Config), by the same
//! keys as the page's sliders and `aaubot run --set KEY=VALUE`, and the page's preset JSON.

use aaubot_core::config::{Config as CoreConfig, ConfigError as CoreError};
use pyo3::prelude::*;

/// The whole configuration of a run: scenario, model, gait, control, plant, frames.
///
/// `Config()` is the page's opening configuration (the closed-loop `ideal` scenario on Table
/// 7.3's gait); `Config(json)` merges a preset (the page's "save preset", `aaubot preset`) into
/// it. Every change is validated; a refused one raises `aaubot.ConfigError` naming the key and
/// leaves the configuration as it was.
#[pyclass(module = "aaubot._aaubot", from_py_object)]
#[derive(Clone)]
pub struct Config {
    pub(crate) inner: CoreConfig,
}

/// A core error as `aaubot.ConfigError`.
pub(crate) fn refused(py: Python<'_>, e: CoreError) -> PyErr {
    crate::config_error(py, &e.key, &e.message)
}

#[pymethods]
impl Config {
    #[new]
    #[pyo3(signature = (json=None))]
    fn new(py: Python<'_>, json: Option<&str>) -> PyResult<Self> {
        let base = CoreConfig::default();
        let inner = match json {
            None => base,
            Some(text) => base.merge_preset(text).map_err(|e| refused(py, e))?,
        };
        Ok(Self { inner })
    }

    /// A configuration from a preset's JSON text (the defaults for what it leaves out).
    #[staticmethod]
    fn from_json(py: Python<'_>, text: &str) -> PyResult<Self> {
        Self::new(py, Some(text))
    }

    /// The configuration as a preset (JSON text): what the page saves and `--preset` reads.
    fn to_json(&self) -> String {
        self.inner.preset_json()
    }

    /// The value of `key` (`scenario`, `frames`, `gait.<field>`, `model/<pointer>`,
    /// `control/<pointer>`, `plant/<field>`), as Python objects.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let v = self.inner.get(key).map_err(|e| refused(py, e))?;
        crate::convert::value(py, &v)
    }

    /// Sets `key` from the text `value` (a number, true / false, a name), validated; on a
    /// refusal `ConfigError` names the key and nothing changes. Returns the configuration, so
    /// that calls chain.
    fn set<'py>(
        mut slf: PyRefMut<'py, Self>,
        key: &str,
        value: &Bound<'py, PyAny>,
    ) -> PyResult<PyRefMut<'py, Self>> {
        let py = slf.py();
        let text = value_text(value)?;
        slf.inner = slf.inner.set(key, &text).map_err(|e| refused(py, e))?;
        Ok(slf)
    }

    /// A copy with preset `json` merged in (this one unchanged).
    fn merged(&self, py: Python<'_>, json: &str) -> PyResult<Self> {
        let inner = self.inner.merge_preset(json).map_err(|e| refused(py, e))?;
        Ok(Self { inner })
    }

    /// An independent copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    /// The scenario name.
    #[getter]
    fn scenario(&self) -> String {
        self.inner.scenario.clone()
    }

    /// The gait cycle's duration [s] (Table 7.3: 30 s).
    #[getter]
    fn cycle_s(&self) -> f64 {
        self.inner.gait.cycle_s()
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        format!("aaubot.Config(scenario={:?})", self.inner.scenario)
    }

    /// Pickles as its preset JSON (the process and Ray engines send configurations so).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let cls = slf.get_type().getattr("from_json")?;
        Ok((cls, (slf.borrow().to_json(),)))
    }
}

/// The text a key's value is parsed from: Python's bool as `true` / `false`, strings as they
/// are, integers in decimal, and anything else that converts to a float (numpy scalars too) by
/// its shortest round-trip decimal.
fn value_text(value: &Bound<'_, PyAny>) -> PyResult<String> {
    if value.is_instance_of::<pyo3::types::PyBool>() {
        return Ok(value.extract::<bool>()?.to_string());
    }
    if value.is_instance_of::<pyo3::types::PyString>() {
        return value.extract::<String>();
    }
    if let Ok(n) = value.extract::<i64>() {
        // Python and numpy integers (anything with __index__); floats are not taken here.
        return Ok(n.to_string());
    }
    match value.extract::<f64>() {
        Ok(x) => Ok(format!("{x:?}")),
        Err(_) => Ok(value.str()?.to_string()),
    }
}
