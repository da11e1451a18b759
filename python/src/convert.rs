//! Conversions between the core's values and Python's: JSON through Python's own `json`
//! module (so a report is exactly what `aaubot run --json` writes), vectors as numpy arrays.

use numpy::{PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::prelude::*;

/// A JSON text as Python objects (`json.loads`).
pub fn from_json<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// A serde_json value as Python objects.
pub fn value<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    from_json(py, &v.to_string())
}

/// A vector as a 1-D float array.
pub fn array1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// Rows of equal length as a 2-D float array.
pub fn array2<'py>(py: Python<'py>, rows: &[Vec<f64>]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray2::from_vec2(py, rows)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
}

/// A 3-vector as an array.
pub fn vec3<'py>(py: Python<'py>, v: glam::DVec3) -> Bound<'py, PyArray1<f64>> {
    array1(py, &v.to_array())
}

/// A rotation as a 3x3 array (rows).
pub fn mat3<'py>(py: Python<'py>, m: &glam::DMat3) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let t = m.transpose();
    array2(
        py,
        &[
            t.x_axis.to_array().to_vec(),
            t.y_axis.to_array().to_vec(),
            t.z_axis.to_array().to_vec(),
        ],
    )
}

/// A float array of exactly `N` entries, or a `ConfigError` naming `name`.
pub fn fixed<const N: usize>(
    py: Python<'_>,
    name: &str,
    a: PyReadonlyArray1<'_, f64>,
) -> PyResult<[f64; N]> {
    let v = a
        .as_slice()
        .map(<[f64]>::to_vec)
        .unwrap_or_else(|_| a.as_array().to_vec());
    let n = v.len();
    let out: [f64; N] = v
        .try_into()
        .map_err(|_| crate::config_error(py, name, &format!("{name}: {n} values, expected {N}")))?;
    if let Some(i) = out.iter().position(|x| !x.is_finite()) {
        return Err(crate::config_error(
            py,
            name,
            &format!("{name}[{i}] is not a finite number"),
        ));
    }
    Ok(out)
}

/// A pose from a 4x4 homogeneous matrix (rotation rows and translation column).
pub fn pose(py: Python<'_>, name: &str, m: &[[f64; 4]; 4]) -> PyResult<aaubot_core::math::Pose> {
    let r = glam::DMat3::from_cols(
        glam::DVec3::new(m[0][0], m[1][0], m[2][0]),
        glam::DVec3::new(m[0][1], m[1][1], m[2][1]),
        glam::DVec3::new(m[0][2], m[1][2], m[2][2]),
    );
    let orthonormal = (r.transpose() * r - glam::DMat3::IDENTITY)
        .to_cols_array()
        .iter()
        .all(|e| e.abs() < 1e-6);
    if !orthonormal || r.determinant() < 0.0 || m.iter().flatten().any(|x| !x.is_finite()) {
        return Err(crate::config_error(
            py,
            name,
            &format!("{name}: not a rigid transform (a 4x4 with a rotation in its upper 3x3)"),
        ));
    }
    Ok(aaubot_core::math::Pose {
        rotation: r,
        translation: glam::DVec3::new(m[0][3], m[1][3], m[2][3]),
    })
}

/// A pose as a 4x4 homogeneous matrix.
pub fn pose_matrix<'py>(
    py: Python<'py>,
    p: &aaubot_core::math::Pose,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let r = p.rotation.transpose();
    let t = p.translation;
    let row = |a: glam::DVec3, x: f64| vec![a.x, a.y, a.z, x];
    array2(
        py,
        &[
            row(r.x_axis, t.x),
            row(r.y_axis, t.y),
            row(r.z_axis, t.z),
            vec![0.0, 0.0, 0.0, 1.0],
        ],
    )
}
