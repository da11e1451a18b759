//! `aaubot.Model`: the robot model of Chapter 5 (tables, forward kinematics, CoM, ZMP, IK and
//! the M / V / G terms of Eq. 5.17), with numpy arrays in and out. SI units: m, rad, kg, N m.

use crate::config::Config;
use crate::convert::{array1, array2, fixed, pose, pose_matrix, vec3};
use aaubot_core::dynamics::{DofMatrix, DynData, DynKind, DynModel};
use aaubot_core::ik::{PostureIk, PostureTarget};
use aaubot_core::kinematics::{
    self, KinematicsData, LinkMotion, Root, center_of_mass, forward_kinematics, link_motion,
    zero_moment_point,
};
use aaubot_core::math::Pose;
use aaubot_core::model::{NUM_JOINTS, NUM_LINKS, RobotModel};
use glam::DMat3;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Joint angles: all 19 joints of Table 5.1, in thesis order [rad].
type Q = [f64; NUM_JOINTS];

/// Lower and upper bounds as two arrays.
type Bounds<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// The robot model: `Model()` is the thesis's, `Model(config)` a configuration's (its
/// `model/...` keys). Joint vectors have the 19 entries of Table 5.1 in thesis order.
#[pyclass(module = "aaubot._aaubot")]
pub struct Model {
    model: RobotModel,
}

/// The kinematic root by name: `right_foot` (SSP-R, Table 5.2), `left_foot` (SSP-L, Table
/// 5.3) or `pelvis` (the simulation model's floating base).
fn root(py: Python<'_>, name: &str) -> PyResult<Root> {
    match name {
        "right_foot" => Ok(Root::RightFoot),
        "left_foot" => Ok(Root::LeftFoot),
        "pelvis" => Ok(Root::Pelvis),
        other => Err(crate::config_error(
            py,
            "root",
            &format!("root {other:?}: not right_foot, left_foot or pelvis"),
        )),
    }
}

/// The dynamic model by name: `right_foot` / `left_foot` (the 17-joint control models of
/// Section 5.4, toes locked) or `floating` (the simulation model: 6 base + 19 joints).
fn dyn_kind(py: Python<'_>, name: &str) -> PyResult<DynKind> {
    match name {
        "right_foot" => Ok(DynKind::RightFoot),
        "left_foot" => Ok(DynKind::LeftFoot),
        "floating" => Ok(DynKind::Floating),
        other => Err(crate::config_error(
            py,
            "kind",
            &format!("kind {other:?}: not right_foot, left_foot or floating"),
        )),
    }
}

/// A vector of the dynamic model's `n` velocity coordinates.
fn coords(
    py: Python<'_>,
    name: &str,
    a: PyReadonlyArray1<'_, f64>,
    n: usize,
) -> PyResult<Vec<f64>> {
    let v = a.as_array().to_vec();
    if v.len() != n {
        return Err(crate::config_error(
            py,
            name,
            &format!("{name}: {} values, this model has {n} coordinates", v.len()),
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(crate::config_error(
            py,
            name,
            &format!("{name}: not all finite"),
        ));
    }
    Ok(v)
}

/// A 4x4 array as a pose.
fn pose_arg(py: Python<'_>, name: &str, a: PyReadonlyArray2<'_, f64>) -> PyResult<Pose> {
    let m = a.as_array();
    if m.shape() != [4, 4] {
        return Err(crate::config_error(
            py,
            name,
            &format!("{name}: shape {:?}, expected (4, 4)", m.shape()),
        ));
    }
    let mut rows = [[0.0; 4]; 4];
    for (r, row) in rows.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = m[[r, c]];
        }
    }
    pose(py, name, &rows)
}

/// A square matrix as rows.
fn rows_of(m: &DofMatrix) -> Vec<Vec<f64>> {
    (0..m.n).map(|r| m.a[r][..m.n].to_vec()).collect()
}

impl Model {
    fn place(&self, q: &Q, root: Root) -> KinematicsData {
        let mut data = KinematicsData::default();
        forward_kinematics(
            &self.model,
            self.model.tree(root),
            &Pose::IDENTITY,
            q,
            &mut data,
        );
        data
    }

    fn dyn_model(&self, py: Python<'_>, kind: &str) -> PyResult<DynModel> {
        Ok(DynModel::new(&self.model, dyn_kind(py, kind)?))
    }
}

#[pymethods]
impl Model {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(config: Option<PyRef<'_, Config>>) -> Self {
        let model = config.map_or_else(RobotModel::thesis, |c| c.inner.model.clone());
        Self { model }
    }

    /// Total mass [kg] (Table 5.4: 64 kg).
    #[getter]
    fn mass_kg(&self) -> f64 {
        self.model.total_mass_kg
    }

    /// Link masses [kg], links 1-20 of Table 5.4.
    #[getter]
    fn link_masses_kg<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.model.link_mass_kg)
    }

    /// The 19 joint names (Table 5.1), in thesis order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        (0..NUM_JOINTS).map(|j| self.model.joint_label(j)).collect()
    }

    /// The 20 link names, in thesis order.
    #[getter]
    fn link_names(&self) -> Vec<String> {
        (0..NUM_LINKS).map(|k| self.model.link_label(k)).collect()
    }

    /// Lower and upper joint limits [rad] (Table 7.2), two arrays of 19.
    #[getter]
    fn joint_limits<'py>(&self, py: Python<'py>) -> PyResult<Bounds<'py>> {
        let p = self.model.params();
        let lo: Vec<f64> = p.joints.iter().map(|j| j.lower_rad).collect();
        let hi: Vec<f64> = p.joints.iter().map(|j| j.upper_rad).collect();
        Ok((array1(py, &lo), array1(py, &hi)))
    }

    /// Every parameter of the model (the tables of Chapter 5 and Appendix C) as a dict, as
    /// `aaubot model --json` prints its `params`.
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(self.model.params())
            .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
        crate::convert::value(py, &v)
    }

    /// Forward kinematics (Eq. 5.5-5.7) at angles `q` (19) with `root` at the world origin:
    /// a dict of `link_rotation` (20, 3, 3), `link_anchor` (20, 3), `link_com` (20, 3),
    /// `joint_origin` (19, 3), `joint_axis` (19, 3) [m].
    #[pyo3(signature = (q, root="right_foot"))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        root: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        let q = fixed::<NUM_JOINTS>(py, "q", q)?;
        let data = self.place(&q, self::root(py, root)?);
        let d = PyDict::new(py);
        let points = |v: &[glam::DVec3]| -> Vec<Vec<f64>> {
            v.iter().map(|p| p.to_array().to_vec()).collect()
        };
        let rotations: Vec<Vec<f64>> = data
            .link_rotation
            .iter()
            .map(|r| r.transpose().to_cols_array().to_vec())
            .collect();
        d.set_item(
            "link_rotation",
            array2(py, &rotations)?.reshape([NUM_LINKS, 3, 3])?,
        )?;
        d.set_item("link_anchor", array2(py, &points(&data.link_anchor))?)?;
        d.set_item("link_com", array2(py, &points(&data.link_com))?)?;
        d.set_item("joint_origin", array2(py, &points(&data.joint_origin))?)?;
        d.set_item("joint_axis", array2(py, &points(&data.joint_axis))?)?;
        Ok(d)
    }

    /// The centre of mass (Eq. 5.6) at `q` with `root` at the origin [m].
    #[pyo3(signature = (q, root="right_foot"))]
    fn com<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        root: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = fixed::<NUM_JOINTS>(py, "q", q)?;
        let data = self.place(&q, self::root(py, root)?);
        Ok(vec3(py, center_of_mass(&self.model, &data)))
    }

    /// The zero moment point (Eq. 2.7-2.9) on the ground `z = ground_z` for angles, rates and
    /// accelerations `q`, `qd`, `qdd` (19 each) with the foot `root` fixed; `None` in free fall.
    #[pyo3(signature = (q, qd, qdd, root="right_foot", ground_z=0.0))]
    fn zmp<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        qd: PyReadonlyArray1<'_, f64>,
        qdd: PyReadonlyArray1<'_, f64>,
        root: &str,
        ground_z: f64,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        let (q, qd, qdd) = (
            fixed::<NUM_JOINTS>(py, "q", q)?,
            fixed::<NUM_JOINTS>(py, "qd", qd)?,
            fixed::<NUM_JOINTS>(py, "qdd", qdd)?,
        );
        let root = self::root(py, root)?;
        let data = self.place(&q, root);
        let mut motion = LinkMotion::default();
        link_motion(self.model.tree(root), &data, &qd, &qdd, &mut motion);
        Ok(zero_moment_point(&self.model, &data, &motion, ground_z).map(|p| vec3(py, p)))
    }

    /// Closed-form inverse kinematics (Section 5.2): joint angles (19) that put the right and
    /// left foot frames (origin at the toe joint) and the pelvis (origin at its centre) at the
    /// given 4x4 poses in one world frame, the torso at `torso_rotation` (3x3, default upright)
    /// and the arms at `arm_pitch` [rad]. Raises `ConfigError` (key `ik`) when out of reach.
    #[pyo3(signature = (right_foot, left_foot, pelvis, torso_rotation=None, arm_pitch=(0.0, 0.0)))]
    fn ik<'py>(
        &self,
        py: Python<'py>,
        right_foot: PyReadonlyArray2<'_, f64>,
        left_foot: PyReadonlyArray2<'_, f64>,
        pelvis: PyReadonlyArray2<'_, f64>,
        torso_rotation: Option<PyReadonlyArray2<'_, f64>>,
        arm_pitch: (f64, f64),
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let torso = match torso_rotation {
            None => DMat3::IDENTITY,
            Some(r) => {
                let m = r.as_array();
                if m.shape() != [3, 3] {
                    return Err(crate::config_error(
                        py,
                        "torso_rotation",
                        "torso_rotation: expected a 3x3 array",
                    ));
                }
                let mut rows = [[0.0; 4]; 4];
                for i in 0..3 {
                    for j in 0..3 {
                        rows[i][j] = m[[i, j]];
                    }
                }
                rows[3][3] = 1.0;
                pose(py, "torso_rotation", &rows)?.rotation
            }
        };
        let target = PostureTarget {
            right_foot: pose_arg(py, "right_foot", right_foot)?,
            left_foot: pose_arg(py, "left_foot", left_foot)?,
            pelvis: pose_arg(py, "pelvis", pelvis)?,
            torso_rotation: torso,
            arm_pitch_rad: [arm_pitch.0, arm_pitch.1],
        };
        let ik = PostureIk::new(&self.model)
            .map_err(|e| crate::config_error(py, "model", &format!("model: {}", e.0)))?;
        let q = ik
            .solve(&target)
            .map_err(|e| crate::config_error(py, "ik", &e.to_string()))?;
        Ok(array1(py, &q))
    }

    /// The pose of link `k` (0-19) as a 4x4 matrix after [`Model.fk`] at `q` with `root`.
    #[pyo3(signature = (q, link, root="right_foot"))]
    fn link_pose<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        link: usize,
        root: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        if link >= NUM_LINKS {
            return Err(crate::config_error(
                py,
                "link",
                &format!("link {link}: links are 0-{}", NUM_LINKS - 1),
            ));
        }
        let q = fixed::<NUM_JOINTS>(py, "q", q)?;
        let data = self.place(&q, self::root(py, root)?);
        pose_matrix(py, &data.link_pose(link))
    }

    /// The names of the dynamic model's velocity coordinates (`kind` as [`Model.mass_matrix`]).
    #[pyo3(signature = (kind="right_foot"))]
    fn coordinates(&self, py: Python<'_>, kind: &str) -> PyResult<Vec<String>> {
        Ok(self.dyn_model(py, kind)?.coordinate_names().to_vec())
    }

    /// The mass matrix M(q) of Eq. 5.17 (CRBA) for the model `kind` (`right_foot`,
    /// `left_foot`: 17 x 17; `floating`: 25 x 25) [kg m^2, kg m, kg].
    #[pyo3(signature = (q, kind="right_foot"))]
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        kind: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = fixed::<NUM_JOINTS>(py, "q", q)?;
        let dm = self.dyn_model(py, kind)?;
        let mut data = DynData::default();
        let mut m = DofMatrix::zeros(dm.dof());
        dm.crba(&q, &mut data, &mut m);
        array2(py, &rows_of(&m))
    }

    /// The velocity term V(q, qd) of Eq. 5.17 [N m] (`qd`: the model's coordinates).
    #[pyo3(signature = (q, qd, kind="right_foot"))]
    fn velocity_term<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        qd: PyReadonlyArray1<'_, f64>,
        kind: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = fixed::<NUM_JOINTS>(py, "q", q)?;
        let dm = self.dyn_model(py, kind)?;
        let qd = coords(py, "qd", qd, dm.dof())?;
        let mut v = vec![0.0; dm.dof()];
        dm.velocity_term(&DMat3::IDENTITY, &q, &qd, &mut DynData::default(), &mut v);
        Ok(array1(py, &v))
    }

    /// The gravity term G(q) of Eq. 5.17 [N m] with the root upright.
    #[pyo3(signature = (q, kind="right_foot"))]
    fn gravity_term<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        kind: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = fixed::<NUM_JOINTS>(py, "q", q)?;
        let dm = self.dyn_model(py, kind)?;
        let mut g = vec![0.0; dm.dof()];
        dm.gravity_term(&DMat3::IDENTITY, &q, &mut DynData::default(), &mut g);
        Ok(array1(py, &g))
    }

    /// Inverse dynamics (RNEA): tau = M qdd + V + G [N m] for the model `kind`.
    #[pyo3(signature = (q, qd, qdd, kind="right_foot"))]
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        qd: PyReadonlyArray1<'_, f64>,
        qdd: PyReadonlyArray1<'_, f64>,
        kind: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = fixed::<NUM_JOINTS>(py, "q", q)?;
        let dm = self.dyn_model(py, kind)?;
        let qd = coords(py, "qd", qd, dm.dof())?;
        let qdd = coords(py, "qdd", qdd, dm.dof())?;
        let mut tau = vec![0.0; dm.dof()];
        dm.rnea(
            &DMat3::IDENTITY,
            &q,
            &qd,
            &qdd,
            &mut DynData::default(),
            &mut tau,
        );
        Ok(array1(py, &tau))
    }

    /// The ground projection of the CoM (the GCoM of Section 2.2) at `q` [m].
    #[pyo3(signature = (q, root="right_foot"))]
    fn gcom<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        root: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = fixed::<NUM_JOINTS>(py, "q", q)?;
        let data = self.place(&q, self::root(py, root)?);
        Ok(vec3(
            py,
            kinematics::ground_center_of_mass(center_of_mass(&self.model, &data), 0.0),
        ))
    }

    fn __repr__(&self) -> String {
        format!("aaubot.Model(mass_kg={:.3})", self.model.total_mass_kg)
    }
}
