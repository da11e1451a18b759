//! The AAU-BOT1 filter of Section 8.3: 68 states (theta_dot_m, theta_delta, theta, theta_dot of
//! the 17 actuated joints; theta_m = G theta + theta_delta is eliminated), 34 observations
//! (motor angle and rate from the encoders), the motor currents as input.
//!
//! The process model is the control model's dynamics with the gear model (Eq. 5.31-5.39) over
//! one control period h. As Section 8.2.3 prescribes, M and the load V + G are computed once per
//! sample, at the mean, and shared by all 137 sigma points. Per sample, at the mean, we also
//! decide each joint's friction regime (the dead zone of Section 8.3.3): a joint whose estimated
//! rate was below `dead_zone_rad_s` counts as at rest, and the coupled stick-slip rule of Section
//! 5.3.2 decides whether friction holds it (then it stays still in every sigma point) or it
//! breaks away; moving joints get Coulomb friction with the mean's sign. That is what lets the
//! filter estimate a velocity of exactly zero.
//!
//! The gear is stiff (eta G^2 K_g = 74 kNm/rad at the joint) against a 4 ms step, so the step is
//! linearly implicit in the rates: the gear torque at the end of the step, K_g theta_delta(k+1) +
//! mu_g theta_delta_dot(k+1), is eliminated through the motor equation, leaving
//! (M/h + D) theta_dot(k+1) = M/h theta_dot(k) + eta G (K_g theta_delta + c a) - load - friction,
//! with one matrix for all sigma points, factorised once per sample (docs/control.md).
//!
//! With M, the load and the regimes fixed, the step is affine in the state, and the unscented
//! transform of an affine map is exact: by default the filter propagates the mean alone and
//! maps the covariance, F P F^T, from the step's structure ([`covariance`];
//! [`FilterSettings::prediction`] keeps the sigma-point paths).

use super::tilt::TiltObservation;
use super::{ObservationModel, ProcessModel, StepInfo, Ukf, UkfError, UkfParams, row};
use crate::dynamics::DofMatrix;
use crate::dynamics::control_model::{
    ACTUATED_COUNT as N, Actuated, ControlModel, DoubleSupportLoad,
};
use crate::dynamics::friction::{JointFriction, coupled_friction_with_mass};
use crate::kinematics::Root;
use crate::limits::{non_negative, positive};
use crate::model::RobotModel;
use alloc::format;
use alloc::string::{String, ToString};
use alloc::vec::Vec;
use nalgebra::{DMatrix, DVector};

/// Number of states.
pub const STATES: usize = 4 * N;
/// Number of observations.
pub const OBSERVATIONS: usize = 2 * N;

/// Offsets of the state groups in the state vector (Eq. 8.1 without theta_m).
const MOTOR_RATE: usize = 0;
const TORSION: usize = N;
const ANGLE: usize = 2 * N;
const RATE: usize = 3 * N;

/// Tuning of the filter, Eq. (8.15)-(8.18), and its sample time.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilterSettings {
    /// Sigma-point parameters (Eq. 8.17).
    pub ukf: UkfParams,
    /// Q per state group: motor rate, gear torsion, joint angle, joint rate (Eq. 8.15).
    pub process_noise: [f64; 4],
    /// R per observation group: motor angle, motor rate (Eq. 8.16).
    pub observation_noise: [f64; 2],
    /// P_xx(0) diagonal (Eq. 8.18).
    pub initial_covariance: f64,
    /// Dead zone of Section 8.3.3: a joint slower than this counts as at rest [rad/s].
    pub dead_zone_rad_s: f64,
    /// Sample time h [s] (250 Hz).
    pub dt_s: f64,
    /// Implicit steps of the process model per sample (h / n each; M, the load and the
    /// friction regimes stay those of the mean). One step of 4 ms damps the gear mode
    /// (K_g / I_m: 41 Hz on the ankle roll) so differently from the plant that the sampled loop
    /// oscillates at the Nyquist frequency (`control::sampled`, docs/control.md); two are
    /// enough at 250-500 Hz. Not in the thesis.
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// The controller acts on this filter's estimate (the default). `false` is Section 8.4's
    /// evaluation: the closed loop gives the controller the plant's true joint angles and
    /// rates, and the filter runs beside it on the sensors alone, so its error (Figures
    /// 8.5-8.7) is measured without the loop's feedback on it (a K_g / 10 plant falls in
    /// closed loop before there is much to measure). Not a controller a robot could run.
    #[serde(default = "in_the_loop_by_default")]
    pub in_the_loop: bool,
    /// Time constant of adapting the filter's gear stiffness to the IMU's tilt
    /// ([`RobotFilter::adapt_stiffness`]) [s]; 0 (the default, the thesis's filter) leaves K_g
    /// at the model's. A gear softer than the model (Section 8.4's K_g / 10) shows in the tilt
    /// as the static torsion the encoders cannot see. 0.5 s is what we measured to work
    /// (with the load gate below: 26 of 27 points of ideal and both gear scenarios over seeds
    /// 1-3, 250-500 Hz and three cycles); with 2 s K_g / 10 is still at 0.16 of the model's
    /// when its SSP-R begins and falls (seed 1, 23 s; docs/control.md). Not in the thesis.
    #[serde(default)]
    pub imu_stiffness_time_s: f64,
    /// The dead zone of that adaptation [rad]: innovations of the tilt up to this size are
    /// taken as the tilt model's own error, not the gear's (the dead-zone modification of
    /// robust adaptive control). The level-sole model misses by up to 12 mrad on the nominal
    /// plant (ideal, seed 1, 250 Hz: median 3.8, 90 % 7.1, 99 % 10 mrad), while K_g / 10 gives
    /// a median of 25 mrad before adapting; 10 mrad. Not in the thesis.
    #[serde(default = "default_stiffness_deadband")]
    pub imu_stiffness_deadband_rad: f64,
    /// The adaptation runs only while the stance foot carries at least this share of the
    /// robot's weight (its FTS, as the phase estimator reads it): then the sole is surely
    /// level and the torsion large. In a weight transfer (and while the phase estimator is
    /// behind a touch-down) the unloading sole starts to roll, and the tilt model with it.
    /// Not in the thesis.
    #[serde(default = "default_stiffness_min_load")]
    pub imu_stiffness_min_load: f64,
    /// The adapted stiffness stays within these factors of the model's.
    #[serde(default = "default_stiffness_limits")]
    pub imu_stiffness_limits: [f64; 2],
    /// How the predicted covariance is formed: `structured` (F P F^T from the model, the
    /// default), `affine-points` (n + 1 sigma points, the filter before December 2026) or
    /// `all-points` (2n + 1, Eq. 8.4 literally). The same filter to rounding; the cost differs
    /// (docs/control.md). Not in the thesis.
    #[serde(default)]
    pub prediction: Prediction,
}

fn default_stiffness_deadband() -> f64 {
    1e-2
}

fn default_stiffness_min_load() -> f64 {
    0.9
}

fn default_stiffness_limits() -> [f64; 2] {
    [0.02, 50.0]
}

fn default_substeps() -> u32 {
    2
}

fn in_the_loop_by_default() -> bool {
    true
}

impl Default for FilterSettings {
    fn default() -> Self {
        Self {
            ukf: UkfParams::default(),
            process_noise: [1e-6, 1e-6, 5e-7, 5e-5],
            observation_noise: [1e-5, 5e-4],
            initial_covariance: 1e-10,
            dead_zone_rad_s: 1e-3,
            dt_s: 1.0 / 250.0,
            substeps: default_substeps(),
            in_the_loop: true,
            imu_stiffness_time_s: 0.0,
            imu_stiffness_deadband_rad: default_stiffness_deadband(),
            imu_stiffness_min_load: default_stiffness_min_load(),
            imu_stiffness_limits: default_stiffness_limits(),
            prediction: Prediction::default(),
        }
    }
}

impl FilterSettings {
    /// Checks every value's domain; the error names the field (relative to the settings).
    pub fn validate(&self) -> Result<(), String> {
        for (k, q) in self.process_noise.iter().enumerate() {
            positive(&format!("process_noise/{k}"), *q)?;
        }
        for (k, r) in self.observation_noise.iter().enumerate() {
            positive(&format!("observation_noise/{k}"), *r)?;
        }
        positive("initial_covariance", self.initial_covariance)?;
        non_negative("dead_zone_rad_s", self.dead_zone_rad_s)?;
        non_negative("imu_stiffness_time_s", self.imu_stiffness_time_s)?;
        non_negative(
            "imu_stiffness_deadband_rad",
            self.imu_stiffness_deadband_rad,
        )?;
        non_negative("imu_stiffness_min_load", self.imu_stiffness_min_load)?;
        let [low, high] = self.imu_stiffness_limits;
        positive("imu_stiffness_limits/0", low)?;
        positive("imu_stiffness_limits/1", high)?;
        if !(low <= 1.0 && 1.0 <= high) {
            return Err(format!(
                "imu_stiffness_limits = [{low}, {high}]: must hold the model's stiffness (1)"
            ));
        }
        if !(1..=64).contains(&self.substeps) {
            return Err(format!(
                "substeps = {}: must be 1 to 64 (implicit steps per sample)",
                self.substeps
            ));
        }
        super::Weights::new(68, &self.ukf)
            .map_err(|_| "ukf: alpha and kappa must give alpha^2 (n + kappa) > 0".to_string())?;
        Ok(())
    }
}

/// The process model with what it prepared at the mean.
#[derive(Clone, Debug)]
struct Process {
    cm: ControlModel,
    /// The length of one implicit step (the sample time over `substeps`).
    h: f64,
    substeps: usize,
    dead_zone: f64,
    /// Double-support weight of the right model (Eq. 6.10), set per sample.
    weight: f64,
    /// M / h at the mean.
    m_h: DofMatrix,
    load: Actuated,
    /// Joints held still by friction in this sample.
    held: [bool; N],
    /// Constant joint friction of the free joints (Coulomb with the mean's sign, or breakaway).
    joint_friction: Actuated,
    /// Viscous joint friction of moving joints (in the implicit matrix).
    joint_viscous: Actuated,
    /// Constant motor-side friction.
    motor_friction: Actuated,
    /// Per joint: c = mu_g + h K_g and I' = I_m/h + c + motor viscous.
    c: Actuated,
    inertia: Actuated,
    /// Cholesky factor of (M/h + D) over the free joints, their indices.
    factor: DofMatrix,
    free: [usize; N],
    free_count: usize,
    /// How the filter predicts the covariance (the shortcuts change nothing but the cost).
    prediction: Prediction,
}

/// How the filter forms the predicted covariance of Eq. (8.9). All three give the same matrix
/// to rounding (the process model is affine once prepared); they differ in cost only.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Prediction {
    /// F P F^T from the model's structure ([`covariance`]; the default, the cheapest).
    #[default]
    Structured,
    /// The mean and the n plus sigma points propagated, the minus points mirrored.
    AffinePoints,
    /// All 2n + 1 sigma points propagated (Eq. 8.4 literally).
    AllPoints,
}

impl Process {
    fn new(cm: ControlModel, settings: &FilterSettings) -> Self {
        let substeps = settings.substeps.clamp(1, 64) as usize;
        let h = settings.dt_s / substeps as f64;
        let c = core::array::from_fn(|_| cm.gear_damping + h * cm.gear_stiffness);
        let inertia = core::array::from_fn(|a| {
            cm.drives[a].motor_inertia / h + c[a] + cm.drives[a].motor_viscous
        });
        Self {
            cm,
            h,
            substeps,
            dead_zone: settings.dead_zone_rad_s,
            weight: 1.0,
            m_h: DofMatrix::zeros(N),
            load: [0.0; N],
            held: [false; N],
            joint_friction: [0.0; N],
            joint_viscous: [0.0; N],
            motor_friction: [0.0; N],
            c,
            inertia,
            factor: DofMatrix::zeros(N),
            free: [0; N],
            free_count: 0,
            prediction: settings.prediction,
        }
    }

    /// Sets the gear stiffness K_g the model uses (and what depends on it).
    fn set_gear_stiffness(&mut self, k_g: f64) {
        self.cm.gear_stiffness = k_g;
        let h = self.h;
        for a in 0..N {
            let d = &self.cm.drives[a];
            self.c[a] = self.cm.gear_damping + h * k_g;
            self.inertia[a] = d.motor_inertia / h + self.c[a] + d.motor_viscous;
        }
    }

    /// The gear torque on the motor side, K_g theta_delta + mu_g theta_delta_dot.
    fn gear_torque(&self, a: usize, x: &[f64]) -> f64 {
        let g = self.cm.drives[a].gear_ratio;
        self.cm.gear_stiffness * x[TORSION + a]
            + self.cm.gear_damping * (x[MOTOR_RATE + a] - g * x[RATE + a])
    }

    /// Motor torque of the commanded current (all motors of the joint).
    fn motor_torque(&self, a: usize, current: f64) -> f64 {
        let d = &self.cm.drives[a];
        let i = current.clamp(-4.0 * d.nominal_current_a, 4.0 * d.nominal_current_a);
        d.motors * d.torque_constant * i
    }

    /// a and b of w_m(k+1) = a + b theta_dot(k+1) (the motor equation solved for its rate).
    fn motor_terms(&self, a: usize, x: &[f64], current: f64) -> (f64, f64) {
        let d = &self.cm.drives[a];
        let num = d.motor_inertia / self.h * x[MOTOR_RATE + a] + self.motor_torque(a, current)
            - self.motor_friction[a]
            - self.cm.gear_stiffness * x[TORSION + a];
        (
            num / self.inertia[a],
            self.c[a] * d.gear_ratio / self.inertia[a],
        )
    }
}

impl ProcessModel for Process {
    fn prepare(&mut self, mean: &[f64], u: &[f64]) {
        let q: Actuated = core::array::from_fn(|a| mean[ANGLE + a]);
        let qd: Actuated = core::array::from_fn(|a| mean[RATE + a]);
        let mut m = DofMatrix::zeros(N);
        let mut load = [0.0; N];
        self.cm.blended(&q, &qd, self.weight, &mut m, &mut load);
        self.load = load;
        let eta = self.cm.gear_efficiency;
        // Motor-side friction at the mean: Coulomb against the motion, or holding the shaft
        // up to its Coulomb level when it rests.
        for a in 0..N {
            let d = &self.cm.drives[a];
            let w = mean[MOTOR_RATE + a];
            let net = self.motor_torque(a, u[a]) - self.gear_torque(a, mean);
            self.motor_friction[a] = if libm::fabs(w) > self.dead_zone * d.gear_ratio {
                d.motor_coulomb * w.signum()
            } else {
                net.clamp(-d.motor_coulomb, d.motor_coulomb)
            };
        }
        // Joint friction regimes at the mean (Section 5.3.2 with the dead zone of 8.3.3).
        let rates: Actuated = core::array::from_fn(|a| {
            if libm::fabs(qd[a]) < self.dead_zone {
                0.0
            } else {
                qd[a]
            }
        });
        let drive: Actuated = core::array::from_fn(|a| {
            eta * self.cm.drives[a].gear_ratio * self.gear_torque(a, mean)
        });
        let coeffs = self.cm.joint_friction;
        let mut tau_f = [0.0; N];
        let mut acc = [0.0; N];
        let solved = coupled_friction_with_mass(
            &m, &rates, &rates, &drive, &load, &coeffs, &mut tau_f, &mut acc,
        );
        self.free_count = 0;
        for a in 0..N {
            let JointFriction {
                viscous,
                coulomb,
                stiction,
            } = self.cm.joint_friction[a];
            let moving = rates[a] != 0.0;
            self.held[a] = solved && !moving && libm::fabs(tau_f[a]) < coulomb + stiction;
            self.joint_viscous[a] = if moving { viscous } else { 0.0 };
            self.joint_friction[a] = if moving {
                coulomb * rates[a].signum()
            } else if self.held[a] {
                0.0
            } else {
                tau_f[a]
            };
            if !self.held[a] {
                self.free[self.free_count] = a;
                self.free_count += 1;
            }
        }
        // (M/h + D) over the free joints, D = eta G c (G - b) + viscous.
        for r in 0..N {
            for c in 0..N {
                self.m_h.a[r][c] = m.a[r][c] / self.h;
            }
        }
        let mut a_ff = DofMatrix::zeros(self.free_count);
        for (i, &r) in self.free[..self.free_count].iter().enumerate() {
            for (k, &c) in self.free[..self.free_count].iter().enumerate() {
                a_ff.a[i][k] = self.m_h.a[r][c];
            }
            let g = self.cm.drives[r].gear_ratio;
            let b = self.c[r] * g / self.inertia[r];
            a_ff.a[i][i] += eta * g * self.c[r] * (g - b) + self.joint_viscous[r];
        }
        // M is positive definite and D >= 0: the factor exists for any physical model.
        self.factor = a_ff
            .cholesky()
            .unwrap_or_else(|| DofMatrix::zeros(self.free_count));
    }

    fn affine(&self) -> bool {
        self.prediction != Prediction::AllPoints
    }

    fn covariance_map(&self, p: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        (self.prediction == Prediction::Structured).then(|| self.structured_covariance(p))
    }

    fn propagate(&self, x: &mut [f64], u: &[f64]) {
        for _ in 0..self.substeps {
            self.implicit_step(x, u);
        }
    }

    fn propagate_rows(&self, rows: &mut [f64], count: usize, u: &[f64]) {
        let mut scratch = Lanes::new(count);
        for _ in 0..self.substeps {
            self.implicit_step_rows(rows, count, u, &mut scratch);
        }
    }
}

/// Work rows of [`Process::implicit_step_rows`], one per joint, `count` lanes each.
struct Lanes {
    count: usize,
    /// a of the motor equation w_m(k+1) = a + b theta_dot(k+1), per joint.
    motor: Vec<f64>,
    /// The right-hand side, then the forward substitution's result, per free joint.
    y: Vec<f64>,
    /// The new joint rates, per joint (zero for held ones).
    rate: Vec<f64>,
}

impl Lanes {
    fn new(count: usize) -> Self {
        let zeros = || Vec::from_iter(core::iter::repeat_n(0.0, N * count));
        Self {
            count,
            motor: zeros(),
            y: zeros(),
            rate: zeros(),
        }
    }
}

impl Process {
    /// One linearly implicit step of length h (M, load and regimes from `prepare`).
    fn implicit_step(&self, x: &mut [f64], u: &[f64]) {
        let h = self.h;
        let eta = self.cm.gear_efficiency;
        let k_g = self.cm.gear_stiffness;
        let mut motor = [(0.0, 0.0); N];
        for a in 0..N {
            motor[a] = self.motor_terms(a, x, u[a]);
        }
        // Right-hand side over the free joints.
        let nf = self.free_count;
        let mut rhs = [0.0; N];
        for (i, &r) in self.free[..nf].iter().enumerate() {
            let mut momentum = 0.0;
            for c in 0..N {
                momentum += self.m_h.a[r][c] * x[RATE + c];
            }
            let g = self.cm.drives[r].gear_ratio;
            rhs[i] = momentum + eta * g * (k_g * x[TORSION + r] + self.c[r] * motor[r].0)
                - self.load[r]
                - self.joint_friction[r];
        }
        // Forward and back substitution with the shared factor.
        let l = &self.factor;
        let mut y = [0.0; N];
        for i in 0..nf {
            let s: f64 = (0..i).map(|k| l.a[i][k] * y[k]).sum();
            y[i] = (rhs[i] - s) / l.a[i][i];
        }
        let mut new_rate = [0.0; N];
        for i in (0..nf).rev() {
            let s: f64 = (i + 1..nf).map(|k| l.a[k][i] * new_rate[k]).sum();
            new_rate[i] = (y[i] - s) / l.a[i][i];
        }
        let mut rate = [0.0; N];
        for (i, &r) in self.free[..nf].iter().enumerate() {
            rate[r] = new_rate[i];
        }
        for a in 0..N {
            let g = self.cm.drives[a].gear_ratio;
            let (ma, mb) = motor[a];
            let w_m = ma + mb * rate[a];
            x[MOTOR_RATE + a] = w_m;
            x[TORSION + a] += h * (w_m - g * rate[a]);
            x[RATE + a] = rate[a];
            x[ANGLE + a] += h * rate[a];
        }
    }
}

impl Process {
    /// [`Process::implicit_step`] on `count` points at once, stored state by state: every
    /// operation runs along the points (contiguous lanes the compiler vectorises) in the order
    /// of the scalar step, so each point gets the scalar step's numbers to the bit.
    fn implicit_step_rows(&self, x: &mut [f64], count: usize, u: &[f64], w: &mut Lanes) {
        debug_assert_eq!(w.count, count);
        let h = self.h;
        let eta = self.cm.gear_efficiency;
        let k_g = self.cm.gear_stiffness;
        let state = |k: usize| k * count..(k + 1) * count;
        for a in 0..N {
            let d = &self.cm.drives[a];
            let (im_h, tau) = (d.motor_inertia / self.h, self.motor_torque(a, u[a]));
            let (friction, inertia) = (self.motor_friction[a], self.inertia[a]);
            let (wm, td) = (row(x, MOTOR_RATE + a, count), row(x, TORSION + a, count));
            for ((m, wm), td) in w.motor[state(a)].iter_mut().zip(wm).zip(td) {
                *m = (im_h * wm + tau - friction - k_g * td) / inertia;
            }
        }
        let nf = self.free_count;
        for (i, &r) in self.free[..nf].iter().enumerate() {
            let y = &mut w.y[state(i)];
            y.fill(0.0);
            for c in 0..N {
                let m = self.m_h.a[r][c];
                for (v, rate) in y.iter_mut().zip(row(x, RATE + c, count)) {
                    *v += m * rate;
                }
            }
            let g = self.cm.drives[r].gear_ratio;
            let (c_r, load, friction) = (self.c[r], self.load[r], self.joint_friction[r]);
            let torsion = row(x, TORSION + r, count);
            for ((v, td), ma) in y.iter_mut().zip(torsion).zip(row(&w.motor, r, count)) {
                *v = *v + eta * g * (k_g * td + c_r * ma) - load - friction;
            }
        }
        // Forward substitution in place (row i only reads the rows before it), then back
        // substitution into the joints' rate rows; both with the scalar step's sums.
        let l = &self.factor;
        let mut sum = Vec::from_iter(core::iter::repeat_n(0.0, count));
        for i in 0..nf {
            sum.fill(-0.0);
            for k in 0..i {
                let lik = l.a[i][k];
                for (s, y) in sum.iter_mut().zip(row(&w.y, k, count)) {
                    *s += lik * y;
                }
            }
            let d = l.a[i][i];
            for (y, s) in w.y[state(i)].iter_mut().zip(&sum) {
                *y = (*y - s) / d;
            }
        }
        w.rate.fill(0.0);
        for i in (0..nf).rev() {
            sum.fill(-0.0);
            for k in i + 1..nf {
                let lki = l.a[k][i];
                for (s, v) in sum.iter_mut().zip(row(&w.rate, self.free[k], count)) {
                    *s += lki * v;
                }
            }
            let d = l.a[i][i];
            let (y, rate) = (row(&w.y, i, count), &mut w.rate[state(self.free[i])]);
            for ((v, y), s) in rate.iter_mut().zip(y).zip(&sum) {
                *v = (y - s) / d;
            }
        }
        for a in 0..N {
            let g = self.cm.drives[a].gear_ratio;
            let b = self.c[a] * g / self.inertia[a];
            let (rate, motor) = (row(&w.rate, a, count), row(&w.motor, a, count));
            for j in 0..count {
                let w_m = motor[j] + b * rate[j];
                x[(MOTOR_RATE + a) * count + j] = w_m;
                x[(TORSION + a) * count + j] += h * (w_m - g * rate[j]);
                x[(RATE + a) * count + j] = rate[j];
                x[(ANGLE + a) * count + j] += h * rate[j];
            }
        }
    }
}

/// z = [G theta + theta_delta; theta_dot_m], linear.
#[derive(Clone, Debug)]
struct Encoders {
    gear: Actuated,
    rows: alloc::vec::Vec<alloc::vec::Vec<(usize, f64)>>,
}

impl Encoders {
    fn new(gear: Actuated) -> Self {
        let mut rows = alloc::vec::Vec::with_capacity(OBSERVATIONS);
        for a in 0..N {
            rows.push(alloc::vec![(ANGLE + a, gear[a]), (TORSION + a, 1.0)]);
        }
        for a in 0..N {
            rows.push(alloc::vec![(MOTOR_RATE + a, 1.0)]);
        }
        Self { gear, rows }
    }
}

impl ObservationModel for Encoders {
    fn dimension(&self) -> usize {
        OBSERVATIONS
    }
    fn observe(&self, x: &[f64], _u: &[f64], z: &mut [f64]) {
        for a in 0..N {
            z[a] = self.gear[a] * x[ANGLE + a] + x[TORSION + a];
            z[N + a] = x[MOTOR_RATE + a];
        }
    }
    fn linear_rows(&self) -> Option<&[alloc::vec::Vec<(usize, f64)>]> {
        Some(&self.rows)
    }
}

/// The AAU-BOT1 unscented Kalman estimator.
#[derive(Clone, Debug)]
pub struct RobotFilter {
    ukf: Ukf,
    process: Process,
    encoders: Encoders,
    z: [f64; OBSERVATIONS],
    /// The model's gear stiffness K_g, before any adaptation [Nm/rad].
    nominal_stiffness: f64,
}

impl RobotFilter {
    /// A filter for the nominal `model`, started at joint angles `q0` at rest with the gears
    /// twisted by the static load (so the first samples do not see a jump).
    pub fn new(
        model: &RobotModel,
        settings: &FilterSettings,
        q0: &Actuated,
        weight: f64,
    ) -> Result<Self, UkfError> {
        if !(settings.dt_s > 0.0 && settings.dt_s.is_finite()) {
            return Err(UkfError::BadParams);
        }
        let mut cm = ControlModel::new(model);
        let mut m = DofMatrix::zeros(N);
        let mut load = [0.0; N];
        cm.blended(q0, &[0.0; N], weight, &mut m, &mut load);
        let mut x0 = DVector::zeros(STATES);
        for a in 0..N {
            x0[ANGLE + a] = q0[a];
            // eta G K_g theta_delta = load.
            x0[TORSION + a] =
                load[a] / (cm.gear_efficiency * cm.drives[a].gear_ratio * cm.gear_stiffness);
        }
        let group = |g: usize| g / N;
        let q = DMatrix::from_diagonal(&DVector::from_fn(STATES, |i, _| {
            settings.process_noise[group(i)]
        }));
        let r = DMatrix::from_diagonal(&DVector::from_fn(OBSERVATIONS, |i, _| {
            settings.observation_noise[i / N]
        }));
        let p0 = DMatrix::identity(STATES, STATES) * settings.initial_covariance;
        let encoders = Encoders::new(core::array::from_fn(|a| cm.drives[a].gear_ratio));
        let nominal_stiffness = cm.gear_stiffness;
        let mut process = Process::new(cm, settings);
        process.weight = weight;
        Ok(Self {
            ukf: Ukf::new(x0, p0, q, r, settings.ukf)?,
            process,
            encoders,
            z: [0.0; OBSERVATIONS],
            nominal_stiffness,
        })
    }

    /// One sample: the currents applied since the last sample, the encoder readings now (motor
    /// angle [rad], motor rate [rad/s]) and the double-support weight of the right model.
    pub fn step(
        &mut self,
        currents: &Actuated,
        motor_angle: &Actuated,
        motor_rate: &Actuated,
        weight: f64,
    ) -> Result<StepInfo, UkfError> {
        self.process.weight = weight;
        self.z[..N].copy_from_slice(motor_angle);
        self.z[N..].copy_from_slice(motor_rate);
        let z = self.z;
        self.ukf
            .step(&mut self.process, &self.encoders, currents, &z)
    }

    /// The gear stiffness the filter's model uses over the model's nominal one.
    pub fn stiffness_scale(&self) -> f64 {
        self.process.cm.gear_stiffness / self.nominal_stiffness
    }

    /// Adapts the filter's gear stiffness to the IMU's tilt `measured` ([`super::tilt`],
    /// standing on `stance`): normalised least mean squares on ln K_g, `gain` per sample in
    /// (0, 1], with a dead zone of `deadband` [rad] on the innovation, the result kept within
    /// `limits` of the nominal stiffness. A stiffer gear by the factor (1 + e) lowers each
    /// static torsion theta_delta by e theta_delta, so the link angles theta = (theta_m -
    /// theta_delta) / G rise by e theta_delta / G and the predicted tilt by g e, g = sum_a J_a
    /// theta_delta_a / G_a. The step moves ln K_g by gain (g . nu') / (g . g + floor^2), nu'
    /// the innovation shortened by the dead zone.
    pub fn adapt_stiffness(
        &mut self,
        tilt: &mut TiltObservation,
        measured: [f64; 2],
        stance: Root,
        gain: f64,
        deadband: f64,
        limits: [f64; 2],
    ) {
        let lin = tilt.linearise(&self.angles(), stance);
        let x = self.ukf.state();
        let mut g = [0.0; 2];
        for (gk, row) in g.iter_mut().zip(&lin.rows) {
            for &(a, c) in row {
                *gk += c * x[TORSION + a] / self.process.cm.drives[a].gear_ratio;
            }
        }
        let nu = [
            measured[0] - lin.predicted[0],
            measured[1] - lin.predicted[1],
        ];
        let size = libm::hypot(nu[0], nu[1]);
        if !(size > deadband) {
            return;
        }
        let nu = nu.map(|v| v * (1.0 - deadband / size));
        // The floor keeps a sample with almost no load (torsions near zero) from a large step.
        let floor = 1e-3;
        let step =
            gain * (g[0] * nu[0] + g[1] * nu[1]) / (g[0] * g[0] + g[1] * g[1] + floor * floor);
        if !step.is_finite() {
            return;
        }
        let scale = (self.stiffness_scale() * libm::exp(step)).clamp(limits[0], limits[1]);
        self.process
            .set_gear_stiffness(self.nominal_stiffness * scale);
    }

    /// Estimated joint angles theta [rad].
    pub fn angles(&self) -> Actuated {
        core::array::from_fn(|a| self.ukf.state()[ANGLE + a])
    }

    /// Estimated joint rates theta_dot [rad/s].
    pub fn rates(&self) -> Actuated {
        core::array::from_fn(|a| self.ukf.state()[RATE + a])
    }

    /// Estimated gear torsion theta_delta [rad] (motor side).
    pub fn torsion(&self) -> Actuated {
        core::array::from_fn(|a| self.ukf.state()[TORSION + a])
    }

    /// Estimated motor rates [rad/s].
    pub fn motor_rates(&self) -> Actuated {
        core::array::from_fn(|a| self.ukf.state()[MOTOR_RATE + a])
    }

    /// Joints that friction held still in the last sample (dead zone).
    pub fn held(&self) -> [bool; N] {
        self.process.held
    }

    /// The whole state and its covariance.
    pub fn ukf(&self) -> &Ukf {
        &self.ukf
    }

    /// How the covariance is predicted (the same numbers to rounding; for tests and
    /// comparisons of cost).
    pub fn set_prediction(&mut self, prediction: Prediction) {
        self.process.prediction = prediction;
    }

    /// Shares double support's weight as the posture controller does
    /// (`control/posture/double_support_load`), so that the process model predicts what the
    /// commanded torques do.
    pub fn set_double_support_load(&mut self, load: DoubleSupportLoad) {
        self.process.cm.set_double_support_load(load);
    }

    /// Sigma points per step (2 x 68 + 1 = 137).
    pub fn sigma_points(&self) -> usize {
        self.ukf.sigma_points()
    }
}

mod covariance;

#[cfg(test)]
mod tests;
