//! The posture loop of one joint as the sampled system it is (issue 16): the drive's two-mass
//! model of Section 5.4 (motor rotor, gear spring K_g with damping mu_g, the link), held by a
//! zero-order hold over the control period, observed through the UKF of Chapter 8 (on a linear
//! model the UKF is the Kalman filter, `docs/control.md`), and closed by the posture law.
//!
//! Two uses:
//! - **Analysis.** The closed loop's eigenvalues (plant + estimator + controller, linearised at a
//!   posture) at a control rate, for the continuous-time design of Section 6.3 and for the
//!   sampled design below (`aaubot analyze`).
//! - **Design.** The LQR of Eq. (6.4)-(6.6) designed in discrete time at the control period on
//!   the two-mass model instead of on the rigid double integrator, so the gear mode (30-60 Hz,
//!   above the 250 Hz loop's reach with the rigid design's rate gain scaled by a stance inertia
//!   of 50 kg m^2) is part of the design. The exogenous input is still the acceleration v of the
//!   computed torque (6.1): the gains multiply v, and the full M decouples the joints as before.
//!
//! The joint's state is x = [theta, theta_dot, omega_m, theta_delta] (joint angle and rate,
//! motor rate, gear twist on the motor side, as the UKF's states) and the input the current per
//! motor. Linearised about a posture with the gravity load compensated by G(theta_hat), the link
//! sees J theta_ddot = eta G (K_g theta_delta + mu_g theta_delta_dot) + k_grav theta - mu theta_dot
//! and the rotor J_m omega_m_dot = n k_t i - (K_g theta_delta + mu_g theta_delta_dot) - b_m omega_m
//! (Eq. 5.31-5.39 without friction's dead zone).

use super::lqr::JointWeights;
use super::posture::torque_to_current;
use crate::dynamics::DofMatrix;
use crate::dynamics::control_model::{ACTUATED_COUNT as N, Actuated, ControlModel, DriveConsts};
use crate::estimator::robot::FilterSettings;
use alloc::vec::Vec;
use nalgebra::{Complex, DMatrix};

/// The linear two-mass model of one joint at one posture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointPlant {
    /// The link-side inertia the joint drives, M_aa of the (blended) control model [kg m^2].
    pub link_inertia: f64,
    /// Gravity stiffness -dG_a/dtheta_a [Nm/rad] (positive: an inverted pendulum).
    pub gravity_stiffness: f64,
    /// Joint-side viscous friction [Nm s/rad].
    pub joint_viscous: f64,
    /// The drive train.
    pub drive: DriveConsts,
    /// K_g [Nm/rad], motor side.
    pub gear_stiffness: f64,
    /// mu_g [Nm s/rad], motor side.
    pub gear_damping: f64,
    /// eta_g.
    pub efficiency: f64,
}

/// Number of plant states per joint.
pub const JOINT_STATES: usize = 4;

impl JointPlant {
    /// Each actuated joint of `cm` at posture `q` with the right model's weight `w`.
    pub fn at_posture(cm: &mut ControlModel, q: &Actuated, w: f64) -> [JointPlant; N] {
        let zero = [0.0; N];
        let mut m = DofMatrix::zeros(N);
        let mut load = [0.0; N];
        cm.blended(q, &zero, w, &mut m, &mut load);
        let h = 1e-4;
        core::array::from_fn(|a| {
            let (mut qp, mut qm) = (*q, *q);
            qp[a] += h;
            qm[a] -= h;
            let (mut lp, mut lm) = ([0.0; N], [0.0; N]);
            let mut scratch = DofMatrix::zeros(N);
            cm.blended(&qp, &zero, w, &mut scratch, &mut lp);
            cm.blended(&qm, &zero, w, &mut scratch, &mut lm);
            JointPlant {
                link_inertia: m.a[a][a],
                gravity_stiffness: -(lp[a] - lm[a]) / (2.0 * h),
                joint_viscous: cm.joint_friction[a].viscous,
                drive: cm.drives[a],
                gear_stiffness: cm.gear_stiffness,
                gear_damping: cm.gear_damping,
                efficiency: cm.gear_efficiency,
            }
        })
    }

    /// The same joint driving another link inertia, without gravity (what the design uses: the
    /// computed torque compensates the load).
    pub fn with_inertia(&self, link_inertia: f64) -> Self {
        Self {
            link_inertia,
            gravity_stiffness: 0.0,
            ..*self
        }
    }

    /// The rigid drive's inertia at the joint, J + eta G^2 J_m: what the computed torque's
    /// acceleration v is multiplied by (the rotor term included).
    pub fn rigid_inertia(&self) -> f64 {
        let g = self.drive.gear_ratio;
        self.link_inertia + self.efficiency * g * g * self.drive.motor_inertia
    }

    /// The current per motor of one unit of v [A s^2/rad]: 1 / b of the rigid drive.
    pub fn current_per_acceleration(&self) -> f64 {
        torque_to_current(&self.drive, self.efficiency, self.rigid_inertia(), 0.0)
    }

    /// dx/dt = A x + B i.
    pub fn continuous(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let d = &self.drive;
        let (g, eta, kg, mug) = (
            d.gear_ratio,
            self.efficiency,
            self.gear_stiffness,
            self.gear_damping,
        );
        let (jl, jm) = (self.link_inertia, d.motor_inertia);
        // Rows: theta, theta_dot, omega_m, theta_delta.
        #[rustfmt::skip]
        let a = DMatrix::from_row_slice(4, 4, &[
            0.0, 1.0, 0.0, 0.0,
            self.gravity_stiffness / jl, -(eta * g * mug * g + self.joint_viscous) / jl, eta * g * mug / jl, eta * g * kg / jl,
            0.0, mug * g / jm, -(mug + d.motor_viscous) / jm, -kg / jm,
            0.0, -g, 1.0, 0.0,
        ]);
        let b = DMatrix::from_row_slice(4, 1, &[0.0, 0.0, d.motors * d.torque_constant / jm, 0.0]);
        (a, b)
    }

    /// The exact zero-order-hold discretisation over `h`: what the plant does between two
    /// control samples (the simulator's 2 kHz steps converge to it).
    pub fn zoh(&self, h: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let (a, b) = self.continuous();
        let mut m = DMatrix::zeros(5, 5);
        m.view_mut((0, 0), (4, 4)).copy_from(&(a * h));
        m.view_mut((0, 4), (4, 1)).copy_from(&(b * h));
        let e = expm(&m);
        (
            e.view((0, 0), (4, 4)).into_owned(),
            e.view((0, 4), (4, 1)).into_owned(),
        )
    }

    /// The UKF's process step over `h` for this joint alone (linearly implicit in the rates,
    /// `estimator::robot`): x(k+1) = A_f x(k) + B_f i(k).
    pub fn filter_step(&self, h: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let d = &self.drive;
        let (g, eta, kg, mug) = (
            d.gear_ratio,
            self.efficiency,
            self.gear_stiffness,
            self.gear_damping,
        );
        let jl = self.link_inertia;
        let c = mug + h * kg;
        let inertia = d.motor_inertia / h + c + d.motor_viscous;
        // omega_m(k+1) = a + b theta_dot(k+1), a linear in (omega_m, theta_delta, i).
        let a_w = d.motor_inertia / h / inertia;
        let a_d = -kg / inertia;
        let a_i = d.motors * d.torque_constant / inertia;
        let b = c * g / inertia;
        // (J/h + eta G c (G - b) + mu) theta_dot(k+1) = J/h theta_dot + eta G (K_g delta + c a)
        //   + k_grav theta (the load at the mean, explicit).
        let lhs = jl / h + eta * g * c * (g - b) + self.joint_viscous;
        let r_theta = self.gravity_stiffness / lhs;
        let r_rate = jl / h / lhs;
        let r_w = eta * g * c * a_w / lhs;
        let r_d = eta * g * (kg + c * a_d) / lhs;
        let r_i = eta * g * c * a_i / lhs;
        // New rate row, then the others from it.
        let rate = [r_theta, r_rate, r_w, r_d, r_i];
        let w = [
            b * rate[0],
            b * rate[1],
            a_w + b * rate[2],
            a_d + b * rate[3],
            a_i + b * rate[4],
        ];
        let mut af = DMatrix::zeros(4, 4);
        let mut bf = DMatrix::zeros(4, 1);
        for k in 0..4 {
            let unit_theta = if k == 0 { 1.0 } else { 0.0 };
            let unit_delta = if k == 3 { 1.0 } else { 0.0 };
            af[(0, k)] = unit_theta + h * rate[k];
            af[(1, k)] = rate[k];
            af[(2, k)] = w[k];
            af[(3, k)] = unit_delta + h * (w[k] - g * rate[k]);
        }
        bf[(0, 0)] = h * rate[4];
        bf[(1, 0)] = rate[4];
        bf[(2, 0)] = w[4];
        bf[(3, 0)] = h * (w[4] - g * rate[4]);
        (af, bf)
    }

    /// `n` of the UKF's implicit steps of h / n each: its model of one sample.
    pub fn filter_steps(&self, h: f64, n: usize) -> (DMatrix<f64>, DMatrix<f64>) {
        let (a1, b1) = self.filter_step(h / n as f64);
        let mut a = DMatrix::identity(4, 4);
        let mut b = DMatrix::zeros(4, 1);
        for _ in 0..n {
            b = &a1 * &b + &b1;
            a = &a1 * &a;
        }
        (a, b)
    }

    /// The encoders' observation: motor angle G theta + theta_delta and motor rate.
    pub fn observation(&self) -> DMatrix<f64> {
        let g = self.drive.gear_ratio;
        DMatrix::from_row_slice(2, 4, &[g, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0])
    }
}

/// exp(M) by scaling and squaring with a Taylor series (small, well-scaled matrices).
pub fn expm(m: &DMatrix<f64>) -> DMatrix<f64> {
    let n = m.nrows();
    let norm = m.iter().map(|v| libm::fabs(*v)).fold(0.0, f64::max) * n as f64;
    let mut squarings = 0;
    let mut scale = 1.0;
    while norm * scale > 0.5 {
        scale *= 0.5;
        squarings += 1;
    }
    let a = m * scale;
    let mut term = DMatrix::identity(n, n);
    let mut sum = DMatrix::identity(n, n);
    for k in 1..=14 {
        term = &term * &a / k as f64;
        sum += &term;
    }
    for _ in 0..squarings {
        sum = &sum * &sum;
    }
    sum
}

/// The stabilising solution of the discrete algebraic Riccati equation
/// P = A^T P A - A^T P B (R + B^T P B)^-1 B^T P A + Q, by the structure-preserving doubling
/// algorithm (quadratic convergence; no initial stabilising gain needed). `None` when it does
/// not converge (not stabilisable or not detectable).
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let r_inv = r.clone().try_inverse()?;
    let mut ak = a.clone();
    let mut gk = b * r_inv * b.transpose();
    let mut hk = q.clone();
    let id = DMatrix::<f64>::identity(n, n);
    for _ in 0..80 {
        let w = (&id + &gk * &hk).try_inverse()?;
        let a_next = &ak * &w * &ak;
        let g_next = &gk + &ak * &w * &gk * ak.transpose();
        let h_next = &hk + ak.transpose() * &hk * &w * &ak;
        let change = (&h_next - &hk).norm() / (1.0 + h_next.norm());
        ak = a_next;
        gk = g_next;
        hk = h_next;
        if !hk.iter().all(|v| v.is_finite()) {
            return None;
        }
        if change < 1e-13 {
            return Some((&hk + hk.transpose()) * 0.5);
        }
    }
    None
}

/// The discrete LQR gain K of u = -K x for x(k+1) = A x + B u and the cost sum x'Qx + u'Ru.
pub fn dlqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let p = dare(a, b, q, r)?;
    let s = r + b.transpose() * &p * b;
    Some(s.try_inverse()? * b.transpose() * p * a)
}

/// The steady-state gain of the Kalman filter on x(k+1) = A x + w, y = C x + v (Q, R the
/// covariances), in the UKF's order: predict, then correct with the new measurement.
pub fn steady_kalman_gain(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    // The filter's predicted covariance solves the dual Riccati equation.
    let p = dare(&a.transpose(), &c.transpose(), q, r)?;
    let s = c * &p * c.transpose() + r;
    Some(&p * c.transpose() * s.try_inverse()?)
}

/// The linear part of a posture law for one joint: the current per motor is
/// i = -(gain . x_hat) - integral_gain z, with z the integral of the estimated angle error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLaw {
    /// On the estimated [theta, theta_dot, omega_m, theta_delta] [A per unit].
    pub gain: [f64; JOINT_STATES],
    /// On the integral of the angle error [A/(rad s)].
    pub integral_gain: f64,
}

/// Eigenvalues of one joint's sampled closed loop: plant (ZOH over h), the UKF in steady state
/// (its own implicit model with its substeps, Q and R of Eq. 8.15-8.16 for this joint's
/// states), the law, and
/// `delay` samples of computation delay (0: the current decided from the reading at k acts from
/// k, as in the simulator; 1: from k+1, as a real computer that reads, computes, then writes).
/// `None` when the filter's Riccati equation has no solution.
pub fn closed_loop_eigenvalues(
    plant: &JointPlant,
    law: &JointLaw,
    h: f64,
    filter: &FilterSettings,
    delay: usize,
) -> Option<Vec<Complex<f64>>> {
    mismatched_loop_eigenvalues(plant, plant, law, h, filter, delay)
}

/// As [`closed_loop_eigenvalues`] with the filter's process model `model` other than the
/// `plant` it observes (the controller designed on `model` too, through `law`): e.g. the
/// single-support joint the control model assumes against the joint the plant has.
pub fn mismatched_loop_eigenvalues(
    plant: &JointPlant,
    model: &JointPlant,
    law: &JointLaw,
    h: f64,
    filter: &FilterSettings,
    delay: usize,
) -> Option<Vec<Complex<f64>>> {
    let (process_noise, observation_noise) = (filter.process_noise, filter.observation_noise);
    let (ap, bp) = plant.zoh(h);
    let (af, bf) = model.filter_steps(h, filter.substeps.max(1) as usize);
    let c = plant.observation();
    // The UKF's Q per group is ordered motor rate, torsion, angle, rate.
    let qf = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(alloc::vec![
        process_noise[2],
        process_noise[3],
        process_noise[0],
        process_noise[1]
    ]));
    let rf = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(alloc::vec![
        observation_noise[0],
        observation_noise[1]
    ]));
    let l = steady_kalman_gain(&af, &c, &qf, &rf)?;
    let i4 = DMatrix::<f64>::identity(4, 4);
    let ilc = &i4 - &l * &c;
    let k = DMatrix::from_row_slice(1, 4, &law.gain);
    // State s(k) = [x(k), x_hat(k-1), u(k-1), z(k), (u applied now, when delayed)].
    let dim = 10 + delay;
    // x_hat(k) = (I - LC)(A_f x_hat(k-1) + B_f u(k-1)) + L C x(k)
    let mut xhat = DMatrix::zeros(4, dim);
    xhat.view_mut((0, 0), (4, 4)).copy_from(&(&l * &c));
    xhat.view_mut((0, 4), (4, 4)).copy_from(&(&ilc * &af));
    xhat.view_mut((0, 8), (4, 1)).copy_from(&(&ilc * &bf));
    // u(k) = -K x_hat(k) - k_z z(k)
    let mut u = -&k * &xhat;
    u[(0, 9)] -= law.integral_gain;
    let mut t = DMatrix::zeros(dim, dim);
    // x(k+1) = A_p x(k) + B_p (u(k), or the one decided a sample ago).
    t.view_mut((0, 0), (4, 4)).copy_from(&ap);
    if delay == 0 {
        let bu = &bp * &u;
        let block = t.view((0, 0), (4, dim)).into_owned() + bu;
        t.view_mut((0, 0), (4, dim)).copy_from(&block);
    } else {
        t.view_mut((0, 10), (4, 1)).copy_from(&bp);
    }
    t.view_mut((4, 0), (4, dim)).copy_from(&xhat);
    // The filter is told the current that acted.
    if delay == 0 {
        t.view_mut((8, 0), (1, dim)).copy_from(&u);
    } else {
        t[(8, 10)] = 1.0;
        t.view_mut((10, 0), (1, dim)).copy_from(&u);
    }
    // z(k+1) = z(k) + h theta_hat(k)
    let mut z = xhat.row(0).into_owned() * h;
    z[(0, 9)] += 1.0;
    t.view_mut((9, 0), (1, dim)).copy_from(&z);
    Some(t.complex_eigenvalues().iter().copied().collect())
}

/// The largest eigenvalue magnitude (below 1: the sampled loop is stable).
pub fn spectral_radius(eigenvalues: &[Complex<f64>]) -> f64 {
    eigenvalues
        .iter()
        .map(|z| libm::hypot(z.re, z.im))
        .fold(0.0, f64::max)
}

/// The sampled design of one joint at one link inertia: gains on [e, e_dot, omega_m - G
/// theta_dot_ref, theta_delta - theta_delta_ref, integral] giving the acceleration v.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampledGains {
    /// The link inertia it was designed at [kg m^2].
    pub link_inertia: f64,
    /// v = -k . [e, e_dot, omega_m error, twist error, integral].
    pub k: [f64; 5],
}

/// Designs v = -K s for the joint at link inertia `link_inertia`, gravity compensated, sampled
/// over `h` (ZOH): the plant's input is the current i = v / b (b of the rigid drive), so the
/// weights keep the continuous design's meaning at low frequency.
pub fn design_joint(
    plant: &JointPlant,
    link_inertia: f64,
    weights: &JointWeights,
    h: f64,
) -> Option<SampledGains> {
    let p = plant.with_inertia(link_inertia);
    let (ad, bd) = p.zoh(h);
    let per_v = p.current_per_acceleration();
    let mut a = DMatrix::zeros(5, 5);
    a.view_mut((0, 0), (4, 4)).copy_from(&ad);
    a[(4, 4)] = 1.0;
    a[(4, 0)] = h;
    let mut b = DMatrix::zeros(5, 1);
    b.view_mut((0, 0), (4, 1)).copy_from(&(bd * per_v));
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(alloc::vec![
        weights.angle * h,
        weights.rate * h,
        0.0,
        0.0,
        weights.integral * h
    ]));
    let r = DMatrix::from_element(1, 1, weights.effort * h);
    let k = dlqr(&a, &b, &q, &r)?;
    Some(SampledGains {
        link_inertia,
        k: core::array::from_fn(|i| k[(0, i)]),
    })
}

/// The current law of a sampled design in the analysis's terms (v through the rigid drive,
/// gravity compensated from the estimate, the twist reference following the compensation).
pub fn sampled_law(plant: &JointPlant, gains: &SampledGains) -> JointLaw {
    let per_v = plant.current_per_acceleration();
    let k = gains.k;
    let twist_per_torque = 1.0 / (plant.efficiency * plant.drive.gear_ratio * plant.gear_stiffness);
    let gravity = torque_to_current(&plant.drive, plant.efficiency, plant.gravity_stiffness, 0.0);
    // theta_delta_ref = G(theta_hat) / (eta G K_g), G(theta_hat) = -k_grav theta_hat.
    let twist_ref_per_theta = -plant.gravity_stiffness * twist_per_torque;
    JointLaw {
        gain: [
            per_v * (k[0] - k[3] * twist_ref_per_theta) + gravity,
            per_v * k[1],
            per_v * k[2],
            per_v * k[3],
        ],
        integral_gain: per_v * k[4],
    }
}

/// The current law of the continuous design of Section 6.3 in the analysis's terms: v = -kp e
/// - kd e_dot - ki z through the rigid drive, gravity compensated from the estimate.
pub fn continuous_law(plant: &JointPlant, kp: f64, kd: f64, ki: f64) -> JointLaw {
    let per_v = plant.current_per_acceleration();
    let gravity = torque_to_current(&plant.drive, plant.efficiency, plant.gravity_stiffness, 0.0);
    JointLaw {
        gain: [per_v * kp + gravity, per_v * kd, 0.0, 0.0],
        integral_gain: per_v * ki,
    }
}

/// A stance posture of the gait to linearise at: the middle of its first SSP-R (the right
/// model, w = 1) or SSP-L (the left model, w = 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StancePosture {
    /// The middle of the first right single support.
    RightSupport,
    /// The middle of the first left single support.
    LeftSupport,
}

impl StancePosture {
    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            StancePosture::RightSupport => "ssp-r",
            StancePosture::LeftSupport => "ssp-l",
        }
    }
}

/// One joint's sampled loop at one posture, rate and filter setting.
#[derive(Clone, Debug, PartialEq)]
pub struct JointLoopReport {
    /// Actuated index (in [`crate::dynamics::control_model::ACTUATED`] order).
    pub actuated: usize,
    /// The posture.
    pub posture: StancePosture,
    /// Control rate [Hz].
    pub rate_hz: f64,
    /// The UKF's implicit steps per sample.
    pub filter_substeps: u32,
    /// The link inertia at the posture [kg m^2].
    pub link_inertia: f64,
    /// The largest eigenvalue magnitude (stable below 1).
    pub spectral_radius: f64,
    /// That eigenvalue.
    pub dominant: Complex<f64>,
}

impl JointLoopReport {
    /// The dominant eigenvalue's frequency [Hz] (the sample rate's half for z = -1).
    pub fn dominant_hz(&self) -> f64 {
        libm::fabs(libm::atan2(self.dominant.im, self.dominant.re)) * self.rate_hz
            / core::f64::consts::TAU
    }
}

/// The posture at the middle of the first interval of `posture`'s phase in the plan.
fn stance_posture(plan: &crate::trajectory::GaitPlan, posture: StancePosture) -> Option<Actuated> {
    let middles = plan.params().phase_middles_s();
    let t = match posture {
        StancePosture::RightSupport => middles[3].1,
        StancePosture::LeftSupport => middles[1].1,
    };
    let mut kin = crate::kinematics::KinematicsData::default();
    let (sample, _) = plan.sample_checked(t, 0.0, &mut kin).ok()?;
    Some(crate::dynamics::control_model::actuated_of(&sample.q))
}

/// Every actuated joint's sampled posture loop (the continuous design of Section 6.3 with the
/// gains `gains`, per joint) at the two stance postures of `plan`, at each rate, with the UKF
/// taking each of `substeps` implicit steps per sample. Joints whose filter Riccati equation has
/// no solution are left out.
pub fn analyze_posture_loops(
    model: &crate::model::RobotModel,
    plan: &crate::trajectory::GaitPlan,
    gains: &[crate::control::lqr::JointGains; N],
    filter: &FilterSettings,
    rates_hz: &[f64],
    substeps: &[u32],
) -> Vec<JointLoopReport> {
    let mut cm = ControlModel::new(model);
    let mut out = Vec::new();
    for posture in [StancePosture::RightSupport, StancePosture::LeftSupport] {
        let Some(q) = stance_posture(plan, posture) else {
            continue;
        };
        let w = if posture == StancePosture::RightSupport {
            1.0
        } else {
            0.0
        };
        let plants = JointPlant::at_posture(&mut cm, &q, w);
        for &rate_hz in rates_hz {
            for &n in substeps {
                let f = FilterSettings {
                    substeps: n,
                    ..*filter
                };
                for (a, p) in plants.iter().enumerate() {
                    let g = gains[a];
                    let law = continuous_law(p, g.kp, g.kd, g.ki);
                    let Some(e) = closed_loop_eigenvalues(p, &law, 1.0 / rate_hz, &f, 0) else {
                        continue;
                    };
                    let dominant = e
                        .iter()
                        .copied()
                        .max_by(|x, y| x.norm_sqr().total_cmp(&y.norm_sqr()))
                        .unwrap_or_default();
                    out.push(JointLoopReport {
                        actuated: a,
                        posture,
                        rate_hz,
                        filter_substeps: n,
                        link_inertia: p.link_inertia,
                        spectral_radius: spectral_radius(&e),
                        dominant,
                    });
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::lqr::joint_gains;
    use crate::dynamics::control_model::ACTUATED;
    use crate::model::RobotModel;

    fn ankle_roll_in_stance() -> JointPlant {
        let model = RobotModel::thesis();
        let mut cm = ControlModel::new(&model);
        let a = ACTUATED.iter().position(|&j| j == 1).unwrap();
        JointPlant::at_posture(&mut cm, &[0.0; N], 1.0)[a]
    }

    #[test]
    fn a_stance_ankle_locked_by_the_closed_chain_stays_stable() {
        // In double support the other leg holds the pelvis: the stance ankle roll's link meets
        // a stiffness k_c and more inertia than the single-support model says, while the
        // filter and the law keep that model. Linearly this stays stable at every rate for
        // k_c from 1e3 to 1e7 Nm/rad and three times the inertia (radius 0.993-1 - 1e-7: the
        // locked link slows the integral's pole only), so the double support's full-scale
        // current reversals at 250 Hz are the saturation's relay, not a sampled-loop
        // instability (docs/control.md).
        let model = RobotModel::thesis();
        let plan = crate::trajectory::GaitPlan::new(&model, &Default::default()).unwrap();
        let mut cm = ControlModel::new(&model);
        let q = stance_posture(&plan, StancePosture::RightSupport).unwrap();
        let p = JointPlant::at_posture(&mut cm, &q, 1.0)[0];
        let gains = crate::control::posture::PostureController::new(&model, Default::default())
            .unwrap()
            .gains()[0];
        let law = continuous_law(&p, gains.kp, gains.kd, gains.ki);
        for k_c in [1e3, 1e5, 1e7] {
            for inertia in [1.0, 3.0] {
                let locked = JointPlant {
                    gravity_stiffness: p.gravity_stiffness - k_c,
                    link_inertia: p.link_inertia * inertia,
                    ..p
                };
                for rate in [250.0, 400.0, 500.0] {
                    let e = mismatched_loop_eigenvalues(
                        &locked,
                        &p,
                        &law,
                        1.0 / rate,
                        &FilterSettings::default(),
                        0,
                    )
                    .unwrap();
                    let r = spectral_radius(&e);
                    assert!(r < 1.0, "k_c {k_c}, inertia x{inertia}, {rate} Hz: {r}");
                }
            }
        }
    }

    #[test]
    fn the_zoh_matches_fine_euler_steps() {
        let p = ankle_roll_in_stance();
        let (a, b) = p.continuous();
        let h = 0.004;
        let (ad, bd) = p.zoh(h);
        let mut x = nalgebra::DVector::from_vec(alloc::vec![1e-3, 0.0, 0.1, 1e-3]);
        let x0 = x.clone();
        let n = 200_000;
        let dt = h / n as f64;
        for _ in 0..n {
            let dx = &a * &x + &b * 0.5;
            x += dx * dt;
        }
        let exact = &ad * x0 + &bd * 0.5;
        assert!(
            (&exact - &x).norm() < 1e-6 * (1.0 + x.norm()),
            "{exact} vs {x}"
        );
    }

    #[test]
    fn the_sampled_design_keeps_the_continuous_gains_and_does_not_cure_the_one_step_filter() {
        // docs/control.md: at 400 Hz kp 137.6, kd 21.15, ki 217.6 against 141 / 21.9 / 224, and
        // with the one-step UKF its loop is as unstable as the continuous design's.
        let p = ankle_roll_in_stance();
        let w = crate::control::posture::PostureSettings::default().legs;
        let g = joint_gains(&w).unwrap();
        let gains = design_joint(&p, p.link_inertia, &w, 1.0 / 400.0).unwrap();
        let near = |a: f64, b: f64| (a - b).abs() < 0.05 * b;
        assert!(
            near(gains.k[0], g.kp) && near(gains.k[1], g.kd) && near(gains.k[4], g.ki),
            "{gains:?} vs {g:?}"
        );
        let one = FilterSettings {
            substeps: 1,
            ..FilterSettings::default()
        };
        let h = 1.0 / 250.0;
        let at_250 = design_joint(&p, p.link_inertia, &w, h).unwrap();
        let e = closed_loop_eigenvalues(&p, &sampled_law(&p, &at_250), h, &one, 0).unwrap();
        assert!(spectral_radius(&e) > 1.0, "{}", spectral_radius(&e));
    }

    #[test]
    fn dlqr_of_the_sampled_double_integrator_matches_the_closed_form_limit() {
        // For h -> 0 the discrete LQR with Q h, R h tends to the continuous one.
        let h = 1e-4;
        let a = DMatrix::from_row_slice(2, 2, &[1.0, h, 0.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.5 * h * h, h]);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(alloc::vec![1.0 * h, 0.0]));
        let r = DMatrix::from_element(1, 1, h);
        let k = dlqr(&a, &b, &q, &r).unwrap();
        // Continuous: kp = 1, kd = sqrt(2).
        assert!((k[(0, 0)] - 1.0).abs() < 1e-2, "{k}");
        assert!((k[(0, 1)] - 2f64.sqrt()).abs() < 1e-2, "{k}");
    }

    #[test]
    fn one_implicit_filter_step_makes_the_stance_ankle_oscillate_at_250_hz_and_two_do_not() {
        let p = ankle_roll_in_stance();
        let w = crate::control::posture::PostureSettings::default().legs;
        let g = joint_gains(&w).unwrap();
        let rho = |law: &JointLaw, h: f64, substeps: u32, delay: usize| {
            let f = FilterSettings {
                substeps,
                ..FilterSettings::default()
            };
            let e = closed_loop_eigenvalues(&p, law, h, &f, delay).unwrap();
            (spectral_radius(&e), e)
        };
        let rigid = continuous_law(&p, g.kp, g.kd, g.ki);
        // One step: an eigenvalue outside the unit circle at z = -1 (Nyquist), as the
        // simulated loop's sample-to-sample current reversals.
        let (r1, e1) = rho(&rigid, 1.0 / 250.0, 1, 0);
        assert!(r1 > 1.05, "{r1}");
        let worst = e1
            .iter()
            .copied()
            .max_by(|a, b| a.norm_sqr().total_cmp(&b.norm_sqr()))
            .unwrap();
        assert!(worst.re < -1.0 && worst.im.abs() < 1e-6, "{worst}");
        for rate in [250.0, 400.0, 500.0] {
            let h = 1.0 / rate;
            let (r2, _) = rho(&rigid, h, 2, 0);
            assert!(r2 < 1.0, "{rate} Hz, two steps: {r2}");
            let gains = design_joint(&p, p.link_inertia, &w, h).unwrap();
            let (rs, _) = rho(&sampled_law(&p, &gains), h, 2, 0);
            assert!(rs < 1.0, "{rate} Hz, sampled design: {rs}");
            let (rd, _) = rho(&rigid, h, 2, 1);
            assert!(rd < 1.0, "{rate} Hz, with a sample of delay: {rd}");
        }
    }
}
