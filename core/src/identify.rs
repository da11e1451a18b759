//! Friction estimation of Appendix C: the simulated robot stands on its right foot with every
//! joint held by the drives' position loop except the left hip yaw (gravity does not load it
//! while the pelvis is level), which is driven by a current of a square wave plus a ramp. The
//! motor rate, as the encoder speed reading gives it (whole rpm) at the control rate, is the
//! measured output. The model of Eq. (C.1), I theta_ddot_m = k_t i - mu theta_dot_m - tau_c
//! sign(theta_dot_m), with stiction holding a shaft at rest up to tau_c + tau_s, is fitted by
//! output error (Levenberg-Marquardt on the simulated model's rate against the measured one),
//! as Senstools does; tau_s is fixed at the thesis's 1 Nm (Appendix C sets it by hand). The
//! estimates are given on the joint side (mu ηG^2, tau_c ηG), where Appendix C quotes them.
//!
//! The hip yaw's drive is the simulated EPOS on its CAN bus (`io::bus`): the current goes to it
//! as an RxPDO set point (so in whole mA) and the speed comes back in its TxPDO 1 after each
//! SYNC, as on the robot. The other joints are held by the plant's hold loop standing in for
//! their drives' position loops.

use crate::host::Host;
use crate::model::RobotModel;
use crate::plant::sensors::{SensorSettings, Sensors};
use crate::plant::{Plant, PlantSettings};
use crate::rig::{BusSettings, RobotBus};
use crate::trajectory::{GaitParams, GaitPlan};
use alloc::string::{String, ToString};
use alloc::vec::Vec;

/// The left hip yaw joint (0-based thesis number 8).
pub const JOINT: usize = 7;

/// The experiment's input and length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Experiment {
    /// Square-wave amplitude [A].
    pub square_a: f64,
    /// Square-wave period [s].
    pub period_s: f64,
    /// Ramp from -ramp to +ramp over the experiment [A].
    pub ramp_a: f64,
    /// Length [s].
    pub seconds: f64,
    /// Sample rate of the measurement [Hz].
    pub rate_hz: f64,
    /// A weak centring added by the host from the joint's encoder [A/rad]: without it the
    /// ramp's bias walks the joint past its +-30 deg and the drive's limit fault stops the
    /// experiment (the thesis does not say how it kept the joint in range). The fit uses the
    /// current actually sent, so the centring does not bias it.
    pub centring_a_per_rad: f64,
}

impl Default for Experiment {
    fn default() -> Self {
        Self {
            square_a: 3.0,
            period_s: 0.8,
            ramp_a: 1.0,
            seconds: 12.0,
            rate_hz: 250.0,
            centring_a_per_rad: 3.0,
        }
    }
}

impl Experiment {
    /// The input current at `t` [A].
    pub fn current(&self, t: f64) -> f64 {
        let phase = libm::fmod(t, self.period_s) / self.period_s;
        let square = if phase < 0.5 {
            self.square_a
        } else {
            -self.square_a
        };
        square + self.ramp_a * (2.0 * t / self.seconds - 1.0)
    }
}

/// What was measured and estimated.
#[derive(Clone, Debug, PartialEq)]
pub struct FrictionEstimate {
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// Input current [A].
    pub current_a: Vec<f64>,
    /// Measured motor rate [rad/s].
    pub measured_rad_s: Vec<f64>,
    /// The fitted model's motor rate [rad/s].
    pub model_rad_s: Vec<f64>,
    /// Estimated inertia at the motor [kg m^2].
    pub inertia_kgm2: f64,
    /// Estimated viscous friction, joint side [Nm s/rad].
    pub viscous_nms_per_rad: f64,
    /// Estimated Coulomb friction, joint side [Nm].
    pub coulomb_nm: f64,
    /// Stiction used, joint side [Nm] (fixed, as Appendix C).
    pub stiction_nm: f64,
    /// The plant's true values, joint side (viscous, Coulomb).
    pub truth: (f64, f64),
    /// Normalised RMS output error: RMS(model - measured) / RMS(measured).
    pub normalised_rms_error: f64,
    /// Iterations of the fit.
    pub iterations: usize,
}

/// Runs the experiment on the simulated robot and fits Eq. (C.1).
pub fn estimate_friction(model: &RobotModel, exp: &Experiment) -> Result<FrictionEstimate, String> {
    if !(exp.seconds > 0.5 && exp.rate_hz >= 50.0 && exp.period_s > 0.0) {
        return Err("the experiment needs > 0.5 s, >= 50 Hz and a positive period".into());
    }
    if !(exp.centring_a_per_rad.is_finite() && exp.centring_a_per_rad >= 0.0) {
        return Err("the centring gain must be finite and >= 0".into());
    }
    let Recording {
        time,
        current,
        measured,
    } = run_experiment(model, exp)?;
    let drive = model.drive(JOINT).ok_or("the left hip yaw has no drive")?;
    let (g, kt) = (
        drive.total_gear_ratio,
        drive.motor.torque_constant_nm_per_a * f64::from(drive.motors_per_joint),
    );
    let eta = model.params().gear.efficiency;
    let stiction_joint = model.drive_friction(JOINT).stiction_nm;
    let stiction_motor = stiction_joint / (eta * g);
    let h = 1.0 / exp.rate_hz;
    let simulate = |p: &[f64; 3]| -> Vec<f64> { simulate_c1(p, kt, stiction_motor, h, &current) };
    // Start from a guess a factor of two off in each parameter.
    let mut p = [2e-5, 2e-4, 0.03];
    let residual = |p: &[f64; 3]| -> Vec<f64> {
        simulate(p)
            .iter()
            .zip(&measured)
            .map(|(m, y)| m - y)
            .collect()
    };
    let cost = |r: &[f64]| r.iter().map(|e| e * e).sum::<f64>();
    let mut r = residual(&p);
    let mut lambda = 1e-2;
    let mut iterations = 0;
    for _ in 0..60 {
        iterations += 1;
        // Jacobian by relative finite differences.
        let mut jac: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for k in 0..3 {
            let mut q = p;
            let dp = 1e-4 * p[k];
            q[k] += dp;
            jac[k] = residual(&q)
                .iter()
                .zip(&r)
                .map(|(a, b)| (a - b) / dp)
                .collect();
        }
        let mut jtj = [[0.0; 3]; 3];
        let mut jtr = [0.0; 3];
        for a in 0..3 {
            for b in 0..3 {
                jtj[a][b] = jac[a].iter().zip(&jac[b]).map(|(x, y)| x * y).sum();
            }
            jtr[a] = jac[a].iter().zip(&r).map(|(x, y)| x * y).sum();
        }
        let c0 = cost(&r);
        let mut improved = false;
        for _ in 0..10 {
            let mut m = jtj;
            for a in 0..3 {
                m[a][a] *= 1.0 + lambda;
            }
            let Some(step) = solve3(m, jtr) else { break };
            let q = [p[0] - step[0], p[1] - step[1], p[2] - step[2]];
            if q.iter().all(|v| *v > 0.0) {
                let rq = residual(&q);
                if cost(&rq) < c0 {
                    p = q;
                    r = rq;
                    lambda = (lambda * 0.3).max(1e-9);
                    improved = true;
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved || (c0 - cost(&r)) < 1e-10 * c0 {
            break;
        }
    }
    let model_rate = simulate(&p);
    let rms = |v: &mut dyn Iterator<Item = f64>| {
        let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
        libm::sqrt(s / n.max(1) as f64)
    };
    let err = rms(&mut model_rate.iter().zip(&measured).map(|(m, y)| m - y));
    let size = rms(&mut measured.iter().copied());
    let fr = model.drive_friction(JOINT);
    Ok(FrictionEstimate {
        time_s: time,
        current_a: current,
        measured_rad_s: measured,
        model_rad_s: model_rate,
        inertia_kgm2: p[0],
        viscous_nms_per_rad: p[1] * eta * g * g,
        coulomb_nm: p[2] * eta * g,
        stiction_nm: stiction_joint,
        truth: (fr.viscous_nms_per_rad, fr.coulomb_nm),
        normalised_rms_error: if size > 0.0 { err / size } else { f64::NAN },
        iterations,
    })
}

/// Eq. (C.1) at the motor with parameters (I, mu, tau_c), stiction `tau_s`, the current held
/// over each sample; exact for the linear part within a sample. Returns the rate at each sample.
fn simulate_c1(p: &[f64; 3], kt: f64, tau_s: f64, h: f64, current: &[f64]) -> Vec<f64> {
    let (inertia, mu, tau_c) = (p[0], p[1], p[2]);
    let decay = libm::exp(-mu * h / inertia);
    let mut w: f64 = 0.0;
    let mut out = Vec::with_capacity(current.len());
    for &i in current {
        out.push(w);
        let drive = kt * i;
        if w == 0.0 && libm::fabs(drive) <= tau_c + tau_s {
            continue;
        }
        let sign = if w != 0.0 { w.signum() } else { drive.signum() };
        let target = (drive - tau_c * sign) / mu;
        let next = target + (w - target) * decay;
        // Friction stops the shaft rather than reversing it within a sample.
        w = if w != 0.0 && next.signum() != w.signum() {
            0.0
        } else {
            next
        };
    }
    out
}

fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> Option<[f64; 3]> {
    for c in 0..3 {
        let piv = (c..3).max_by(|&i, &j| libm::fabs(a[i][c]).total_cmp(&libm::fabs(a[j][c])))?;
        if !(libm::fabs(a[piv][c]) > 1e-300) {
            return None;
        }
        a.swap(c, piv);
        b.swap(c, piv);
        for r in c + 1..3 {
            let f = a[r][c] / a[c][c];
            for k in c..3 {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 3];
    for r in (0..3).rev() {
        let s: f64 = (r + 1..3).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

/// What the experiment recorded, one entry per sample.
struct Recording {
    time: Vec<f64>,
    current: Vec<f64>,
    measured: Vec<f64>,
}

/// The experiment on the plant: times, input currents, measured motor rates.
fn run_experiment(model: &RobotModel, exp: &Experiment) -> Result<Recording, String> {
    let plan = GaitPlan::new(model, &GaitParams::default()).map_err(|e| e.to_string())?;
    // Standing on the right foot with the left one at its highest (the swing apex of the
    // SSP-R, 4 cm up). Measured on the Table 7.3 gait: at the apex the fit is within 5 % of the
    // plant's values; 1.5 s before or after it, 14-18 % off (the cause is not pinned down).
    let g = plan.params();
    let t_ssp = g.step_s() * (1.0 + g.max_ankle_height_time_fraction);
    let mut kin = crate::kinematics::KinematicsData::default();
    let sample = plan
        .sample(t_ssp, -1e9, &mut kin)
        .map_err(|e| alloc::format!("no standing posture: {}", e.reason))?;
    let mut plant = Plant::new(model, PlantSettings::default()).map_err(|e| e.to_string())?;
    let mut state = plant.standing(&sample.q);
    let mut sensors = Sensors::new(&plant, SensorSettings::default());
    let reference = sample.q;
    let mut bus = RobotBus::new(model, exp.rate_hz, BusSettings::default())?;
    let mut host = Host::new(model);
    let map = crate::io::canopen::EposMap::new(model);
    let axis = *map
        .axes()
        .find(|a| a.joint == JOINT && !a.second_motor)
        .ok_or("no drive on the left hip yaw")?;
    let first = sensors.read(&plant, &state, &Default::default());
    host.power_up(&mut bus, &first, &state.q);
    let steps = libm::round(1.0 / (exp.rate_hz * plant.settings().dt_s)).max(1.0) as usize;
    let n = libm::round(exp.seconds * exp.rate_hz) as usize;
    let (mut time, mut current, mut measured) = (Vec::new(), Vec::new(), Vec::new());
    let mut out = Default::default();
    for k in 0..n {
        let t = k as f64 / exp.rate_hz;
        let reading = sensors.read(&plant, &state, &out);
        time.push(t);
        let frames = bus.sync(t, &reading);
        let got = host.read(&frames);
        let (rpm, qc) = (got.motor_rpm[JOINT], got.encoder_qc[JOINT]);
        measured.push(f64::from(rpm) * core::f64::consts::TAU / 60.0);
        let angle = map.joint_angle_rad(&axis, qc);
        let mut command = [0.0; crate::model::NUM_JOINTS];
        command[JOINT] = exp.current(t) - exp.centring_a_per_rad * angle;
        let (applied, _) = bus.deliver(&host.current_commands(&command), &reading, &state.q);
        current.push(applied[JOINT]);
        let mut currents = plant.hold(&state, &reference);
        currents[JOINT] = applied[JOINT];
        for _ in 0..steps {
            out = plant.step(&mut state, &currents);
        }
        if let Some(d) = bus.drive(axis.node)
            && let Some(code) = d.error_history().first()
        {
            return Err(alloc::format!(
                "the left hip yaw's drive faulted at t = {t:.2} s: {}",
                crate::io::canopen::emcy_name(*code)
            ));
        }
        if let Some(f) = plant.fall(&state) {
            return Err(alloc::format!("the robot fell during the experiment: {f}"));
        }
    }
    Ok(Recording {
        time,
        current,
        measured,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn appendix_c_recovers_the_plants_friction_within_five_percent() {
        let model = RobotModel::thesis();
        let e = estimate_friction(&model, &Experiment::default()).unwrap();
        let (mu, tc) = e.truth;
        assert!(
            (e.viscous_nms_per_rad / mu - 1.0).abs() < 0.05,
            "mu {} vs {mu}",
            e.viscous_nms_per_rad
        );
        assert!(
            (e.coulomb_nm / tc - 1.0).abs() < 0.05,
            "tau_c {} vs {tc}",
            e.coulomb_nm
        );
        assert!(e.normalised_rms_error < 0.3, "{}", e.normalised_rms_error);
        // The joint moved both ways.
        assert!(
            e.measured_rad_s.iter().any(|w| *w > 1.0) && e.measured_rad_s.iter().any(|w| *w < -1.0)
        );
    }

    #[test]
    fn without_centring_the_joint_hits_its_limit_and_the_drive_says_so() {
        let model = RobotModel::thesis();
        let exp = Experiment {
            centring_a_per_rad: 0.0,
            ..Default::default()
        };
        let e = estimate_friction(&model, &exp).unwrap_err();
        assert!(e.contains("negative limit"), "{e}");
        let bad = Experiment {
            centring_a_per_rad: f64::NAN,
            ..Default::default()
        };
        assert!(estimate_friction(&model, &bad).is_err());
    }
}
