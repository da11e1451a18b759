//! `aaubot.Plant`: the simulated robot of Chapter 5 (floating base, two-mass drives, friction,
//! spring contacts, passive toes) with its sensor models, stepped with motor currents: what the
//! controller of Chapter 6 sees and commands, for controllers written in Python.

use crate::config::Config;
use crate::convert::{array1, array2, fixed, mat3, vec3};
use aaubot_core::model::NUM_JOINTS;
use aaubot_core::plant::sensors::{SensorSettings, Sensors};
use aaubot_core::plant::{Plant as CorePlant, PlantOutputs, PlantSettings, PlantState};
use aaubot_core::sim::perturbed_model;
use aaubot_core::trajectory::GaitPlan;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The plant of a configuration (`Plant(config=None, seed=1)`): its perturbed model (the
/// scenario's `plant/...`), standing at the first posture of its gait, the sensors' noise from
/// `seed`. `step(current_a)` advances it by `dt_s` with one motor current per joint (19, thesis
/// order; the passive toes' entries are ignored).
#[pyclass(module = "aaubot._aaubot")]
pub struct Plant {
    plant: CorePlant,
    state: PlantState,
    out: PlantOutputs,
    sensors: Sensors,
}

#[pymethods]
impl Plant {
    #[new]
    #[pyo3(signature = (config=None, seed=1, dt_s=None))]
    fn new(
        py: Python<'_>,
        config: Option<PyRef<'_, Config>>,
        seed: u64,
        dt_s: Option<f64>,
    ) -> PyResult<Self> {
        let config = config.map_or_else(aaubot_core::config::Config::default, |c| c.inner.clone());
        let bad = |key: &str, m: String| crate::config_error(py, key, &m);
        let model = perturbed_model(&config.model, &config.plant).map_err(|m| bad("plant", m))?;
        let mut settings = PlantSettings::default();
        if let Some(dt) = dt_s {
            settings.dt_s = dt;
        }
        let plant = CorePlant::new(&model, settings).map_err(|e| bad("dt_s", e.to_string()))?;
        let plan =
            GaitPlan::new(&config.model, &config.gait).map_err(|e| bad("gait", e.to_string()))?;
        let q0 = plan.initial_posture().map_err(|e| {
            bad(
                "gait",
                format!("gait at t = {:.2} s: {}", e.time_s, e.reason),
            )
        })?;
        if seed == 0 {
            return Err(bad("seed", "seed 0: seeds start at 1".to_string()));
        }
        let sensors = Sensors::new(
            &plant,
            SensorSettings {
                seed,
                ..SensorSettings::default()
            },
        );
        let state = plant.standing(&q0);
        Ok(Self {
            plant,
            state,
            out: PlantOutputs::default(),
            sensors,
        })
    }

    /// The integration step [s].
    #[getter]
    fn dt_s(&self) -> f64 {
        self.plant.settings().dt_s
    }

    /// Simulated time [s].
    #[getter]
    fn time_s(&self) -> f64 {
        self.state.time_s
    }

    /// One integration step with motor currents `current_a` (19) [A]; the plant saturates
    /// nothing itself (the drives' 4 i_N is the controller's to keep).
    fn step(&mut self, py: Python<'_>, current_a: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let i = fixed::<NUM_JOINTS>(py, "current_a", current_a)?;
        self.out = self.plant.step(&mut self.state, &i);
        Ok(())
    }

    /// `n` steps with the same currents, the GIL released (faster than `n` calls).
    fn step_n(
        &mut self,
        py: Python<'_>,
        current_a: PyReadonlyArray1<'_, f64>,
        n: usize,
    ) -> PyResult<()> {
        let i = fixed::<NUM_JOINTS>(py, "current_a", current_a)?;
        let (plant, state, out) = (&mut self.plant, &mut self.state, &mut self.out);
        py.detach(|| {
            for _ in 0..n {
                *out = plant.step(state, &i);
            }
        });
        Ok(())
    }

    /// The EPOS position mode's currents holding joint angles `reference` (19) [A]: a PD on the
    /// motor angle, limited to 2 i_N (Eq. 6.17), as the `stand` replay drives the plant.
    fn hold_currents<'py>(
        &self,
        py: Python<'py>,
        reference: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = fixed::<NUM_JOINTS>(py, "reference", reference)?;
        Ok(array1(py, &self.plant.hold(&self.state, &q)))
    }

    /// The true state: `time_s`, `q`, `qd`, `gear_torsion`, `motor_rate` (19 each),
    /// `base_position` (3), `base_rotation` (3 x 3), `com` (3), `foot_normal_n` (right, left).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.state;
        let d = PyDict::new(py);
        d.set_item("time_s", s.time_s)?;
        d.set_item("q", array1(py, &s.q))?;
        d.set_item("qd", array1(py, &s.qd))?;
        d.set_item("gear_torsion", array1(py, &s.gear_torsion))?;
        d.set_item("motor_rate", array1(py, &s.motor_rate))?;
        d.set_item("base_position", vec3(py, s.base.translation))?;
        d.set_item("base_rotation", mat3(py, &s.base.rotation)?)?;
        d.set_item("com", vec3(py, self.out.com))?;
        d.set_item("foot_normal_n", array1(py, &self.out.foot_normal_n))?;
        Ok(d)
    }

    /// What the sensors read now (with noise): `encoder_qc`, `motor_rpm`, `potentiometer` (19
    /// each, device units), `fts_force_n` / `fts_moment_nm` (2 x 3: right, left),
    /// `imu_euler_deg`, `imu_rate`, `imu_specific_force` (3 each).
    fn read<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = self.sensors.read(&self.plant, &self.state, &self.out);
        let d = PyDict::new(py);
        let ints = |v: &[i32]| -> Vec<f64> { v.iter().map(|&x| f64::from(x)).collect() };
        d.set_item("time_s", r.time_s)?;
        d.set_item("encoder_qc", array1(py, &ints(&r.encoder_qc)))?;
        d.set_item("motor_rpm", array1(py, &ints(&r.motor_rpm)))?;
        let pots: Vec<f64> = r.potentiometer.iter().map(|&x| f64::from(x)).collect();
        d.set_item("potentiometer", array1(py, &pots))?;
        let rows = |f: &dyn Fn(usize) -> glam::DVec3| -> Vec<Vec<f64>> {
            (0..2).map(|k| f(k).to_array().to_vec()).collect()
        };
        d.set_item(
            "fts_force_n",
            array2(py, &rows(&|k| r.fts_wrench[k].force_n))?,
        )?;
        d.set_item(
            "fts_moment_nm",
            array2(py, &rows(&|k| r.fts_wrench[k].moment_nm))?,
        )?;
        d.set_item("imu_euler_deg", array1(py, &r.imu_euler_deg))?;
        d.set_item("imu_rate", vec3(py, r.imu_rate))?;
        d.set_item("imu_specific_force", vec3(py, r.imu_specific_force))?;
        Ok(d)
    }

    /// Why the robot counts as fallen (text), or `None`.
    fn fall(&self) -> Option<String> {
        self.plant.fall(&self.state).map(|f| f.to_string())
    }

    /// Total mechanical energy [J] (kinetic + potential + springs).
    fn energy(&mut self) -> f64 {
        self.plant.energy(&self.state)
    }

    fn __repr__(&self) -> String {
        format!(
            "aaubot.Plant(time_s={:.4}, dt_s={})",
            self.state.time_s,
            self.plant.settings().dt_s
        )
    }
}
