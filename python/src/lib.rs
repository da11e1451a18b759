//! `aaubot._aaubot`: the Rust half of the Python package. Thin bindings of the core:
//!
//! - [`config::Config`]: the one configuration (the page's preset JSON, the `--set` keys);
//! - [`run::run`]: one closed-loop run, the report as `aaubot run --json` writes it, the state
//!   hash as `--hash` prints it and the telemetry as columns (the GIL released while it runs);
//! - [`model::Model`]: the robot model (tables, FK, CoM, ZMP, IK, M / V / G);
//! - [`plant::Plant`]: the simulated robot stepped with motor currents;
//! - [`search::search`]: the gait search of Section 7.4.
//!
//! Errors reach Python as `aaubot.ConfigError` (a `ValueError` with the field in `.key`).
//! Units are SI throughout, as in the core.

mod config;
mod convert;
mod model;
mod plant;
mod run;
mod search;

use pyo3::prelude::*;

pyo3::create_exception!(
    _aaubot,
    ConfigError,
    pyo3::exceptions::PyValueError,
    "A configuration, parameter or argument refused; `.key` names the field."
);

/// A [`ConfigError`] naming `key`.
pub(crate) fn config_error(py: Python<'_>, key: &str, message: &str) -> PyErr {
    let err = ConfigError::new_err(message.to_string());
    // The exception keeps the field as an attribute, so callers need not parse the message.
    let _ = err.value(py).setattr("key", key);
    err
}

/// The module `aaubot._aaubot`.
#[pymodule]
fn _aaubot(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<config::Config>()?;
    m.add_class::<model::Model>()?;
    m.add_class::<plant::Plant>()?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(search::search, m)?)?;
    Ok(())
}
