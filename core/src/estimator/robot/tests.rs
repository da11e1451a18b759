use super::*;
use crate::control::controller::encoders;
use crate::dynamics::control_model::{ACTUATED, actuated_of};
use crate::kinematics::JointVector;
use crate::plant::sensors::{SensorSettings, Sensors};
use crate::plant::{Plant, PlantSettings, PlantState};
use crate::readings::SensorReadings;
use crate::trajectory::{GaitParams, GaitPlan};

/// The plant, its sensors and the filter's model for one filter sample.
struct Rig<'a> {
    model: &'a RobotModel,
    plant: &'a mut Plant,
    sensors: &'a mut Sensors,
    /// Plant steps per filter sample.
    steps: usize,
}

impl Rig<'_> {
    /// Holds `reference` with the drives' position loop for one filter sample, steps the
    /// filter on the encoders and returns the sensors' reading and the motor angles [rad].
    fn hold_one_sample(
        self,
        s: &mut PlantState,
        filter: &mut RobotFilter,
        reference: &JointVector,
    ) -> (SensorReadings, Actuated) {
        let current = self.plant.hold(s, reference);
        let mut out = Default::default();
        for _ in 0..self.steps {
            out = self.plant.step(s, &current);
        }
        let reading = self.sensors.read(self.plant, s, &out);
        let (angle, rate) = encoders(self.model, &reading);
        filter
            .step(&actuated_of(&current), &angle, &rate, 1.0)
            .unwrap();
        (reading, angle)
    }
}

/// Runs the plant (its gears `gear_factor` times as stiff as the filter's) holding the gait's
/// first posture with the drives' position loop, moving the waist and an arm, and returns the
/// filter's worst and RMS angle errors and the RMS error of the naive estimate theta_m / G [rad].
fn hold_and_estimate(seconds: f64, gear_factor: f64) -> (f64, f64, f64) {
    hold_and_estimate_with(seconds, gear_factor, Prediction::default()).0
}

/// [`hold_and_estimate`] with the covariance predicted the way `prediction` says; also the
/// final estimate and covariance.
fn hold_and_estimate_with(
    seconds: f64,
    gear_factor: f64,
    prediction: Prediction,
) -> ((f64, f64, f64), Actuated, DMatrix<f64>) {
    let model = RobotModel::thesis();
    let plan = GaitPlan::new(&model, &GaitParams::default()).unwrap();
    let q0 = plan.target(0.0);
    let q0 = plan_ik(&plan, &q0);
    let mut plant_model_params = model.params().clone();
    plant_model_params.gear.stiffness_nm_per_rad *= gear_factor;
    let plant_model = RobotModel::new(plant_model_params).unwrap();
    let mut plant = Plant::new(&plant_model, PlantSettings::default()).unwrap();
    let mut s = plant.standing(&q0);
    let mut sensors = Sensors::new(&plant, SensorSettings::default());
    let settings = FilterSettings::default();
    let mut filter = RobotFilter::new(&model, &settings, &actuated_of(&q0), 1.0).unwrap();
    filter.set_prediction(prediction);
    let steps = libm::round(settings.dt_s / plant.settings().dt_s) as usize;
    let mut worst: f64 = 0.0;
    let mut sum2 = 0.0;
    let mut naive2 = 0.0;
    let mut count = 0.0;
    let samples = libm::round(seconds / settings.dt_s) as usize;
    for k in 0..samples {
        let t = k as f64 * settings.dt_s;
        let mut reference = q0;
        // Slow motions: the waist pitch and the right arm.
        reference[15] += 0.05 * libm::sin(1.5 * t);
        reference[17] += 0.2 * libm::sin(0.8 * t);
        let rig = Rig {
            model: &model,
            plant: &mut plant,
            sensors: &mut sensors,
            steps,
        };
        let (_, angle) = rig.hold_one_sample(&mut s, &mut filter, &reference);
        let est = filter.angles();
        for a in 0..ACTUATED.len() {
            let e = est[a] - s.q[ACTUATED[a]];
            worst = worst.max(libm::fabs(e));
            sum2 += e * e;
            let naive = angle[a] / model.drive(ACTUATED[a]).unwrap().total_gear_ratio;
            naive2 += (naive - s.q[ACTUATED[a]]) * (naive - s.q[ACTUATED[a]]);
            count += 1.0;
        }
    }
    (
        (worst, libm::sqrt(sum2 / count), libm::sqrt(naive2 / count)),
        filter.angles(),
        filter.ukf().covariance().clone(),
    )
}

fn plan_ik(plan: &GaitPlan, target: &crate::ik::PostureTarget) -> crate::kinematics::JointVector {
    crate::ik::PostureIk::new(plan.model())
        .unwrap()
        .solve(target)
        .unwrap()
}

#[test]
fn the_filter_follows_the_joint_angles_of_a_moving_robot() {
    // Nominal gears: 0.1 mrad RMS, several times better than ignoring the gear torsion.
    let (worst, rms, naive) = hold_and_estimate(2.0, 1.0);
    assert!(
        worst < 2e-3 && rms < 5e-4,
        "worst {worst:e} rad, rms {rms:e} rad"
    );
    assert!(rms < 0.5 * naive, "UKF {rms:e} vs theta_m / G {naive:e}");
}

#[test]
fn the_filter_copes_with_gears_ten_times_stiffer_or_softer() {
    // Section 8.4: the plant's K_g x10 and /10, the filter keeping the nominal one.
    let (worst, rms, _) = hold_and_estimate(2.0, 10.0);
    assert!(
        worst < 3e-3 && rms < 1e-3,
        "x10: worst {worst:e}, rms {rms:e}"
    );
    let (worst, rms, _) = hold_and_estimate(2.0, 0.1);
    assert!(
        worst < 1.5e-2 && rms < 4e-3,
        "/10: worst {worst:e}, rms {rms:e}"
    );
}

#[test]
fn every_prediction_of_the_covariance_gives_the_full_unscented_filter() {
    // Once M, the load and the friction regimes are fixed at the mean the process model is
    // affine: n + 1 propagated points, and F P F^T from the model's structure, must give what
    // 2n + 1 points give, over 125 samples of a moving robot.
    let (_, full, p_full) = hold_and_estimate_with(0.5, 1.0, Prediction::AllPoints);
    let scale = p_full.amax();
    for prediction in [Prediction::AffinePoints, Prediction::Structured] {
        let (_, short, p) = hold_and_estimate_with(0.5, 1.0, prediction);
        for a in 0..short.len() {
            assert!(
                (short[a] - full[a]).abs() < 1e-9,
                "{prediction:?}, joint {a}: {} vs {}",
                short[a],
                full[a]
            );
        }
        let d = (&p - &p_full).amax();
        assert!(
            d < 1e-6 * scale,
            "{prediction:?}: covariance differs by {d:e} (largest entry {scale:e})"
        );
    }
}

#[test]
fn the_structured_covariance_map_is_the_unscented_transform_of_one_sample() {
    // One prediction from a full covariance (correlated states) at a mean with moving and
    // resting joints: F P F^T from the model's structure against the propagated sigma points.
    let model = RobotModel::thesis();
    let (process, mean, currents) = prepared_process_with_held_joints(&model);
    let p = DMatrix::from_fn(STATES, STATES, |r, c| {
        let (i, j) = (r as f64, c as f64);
        1e-6 * libm::exp(-0.05 * libm::fabs(i - j)) * (1.0 + 0.1 * libm::cos(i + j))
    });
    let p = &p * p.transpose() / STATES as f64 + DMatrix::identity(STATES, STATES) * 1e-9;
    let mapped = process.structured_covariance(&p);
    let settings = FilterSettings::default();
    let mut ukf = Ukf::new(
        DVector::from_column_slice(&mean),
        p.clone(),
        DMatrix::zeros(STATES, STATES),
        DMatrix::identity(OBSERVATIONS, OBSERVATIONS),
        settings.ukf,
    )
    .unwrap();
    // A second method: F column by column from unit steps of the (exactly affine) prepared
    // model, then the dense product.
    let mut f = DMatrix::zeros(STATES, STATES);
    let mut base = mean;
    process.propagate(&mut base, &currents);
    for k in 0..STATES {
        let mut x = mean;
        x[k] += 1.0;
        process.propagate(&mut x, &currents);
        for r in 0..STATES {
            f[(r, k)] = x[r] - base[r];
        }
    }
    let dense = &f * &p * f.transpose();
    let scale = dense.amax();
    let d = (&mapped - &dense).amax();
    assert!(
        d < 1e-12 * scale,
        "F P F^T differs from the dense product by {d:e} (largest entry {scale:e})"
    );
    // And the filter's own sigma points (n + 1 of them, alpha = 1e-2): these lose digits to
    // the small spread (deviations of 1e-4 from states of order 1 to 100), hence the wider bound.
    let l = super::super::cholesky_lower(&p).unwrap();
    let (_, points) = ukf.predict_affine(&process, &currents, &l, true).unwrap();
    let d_points = (&points - &dense).amax();
    assert!(
        d_points < 1e-7 * scale,
        "the sigma points differ from the dense product by {d_points:e}"
    );
    assert_eq!(mapped, mapped.transpose(), "the map is exactly symmetric");
}

/// The process model prepared at the gait's first posture with some joints moving and every
/// third at rest (held by friction), the mean and the currents.
fn prepared_process_with_held_joints(model: &RobotModel) -> (Process, [f64; STATES], Actuated) {
    let plan = GaitPlan::new(model, &GaitParams::default()).unwrap();
    let q0 = actuated_of(&plan_ik(&plan, &plan.target(0.0)));
    let mut process = Process::new(ControlModel::new(model), &FilterSettings::default());
    let mut mean = [0.0; STATES];
    for a in 0..N {
        mean[ANGLE + a] = q0[a];
        mean[RATE + a] = if a % 3 == 0 {
            0.0
        } else {
            0.05 * (a as f64 - 8.0)
        };
        mean[MOTOR_RATE + a] = mean[RATE + a] * model.drive(ACTUATED[a]).unwrap().total_gear_ratio;
        mean[TORSION + a] = 1e-3 * libm::sin(a as f64);
    }
    let currents: Actuated = core::array::from_fn(|a| 0.3 * libm::cos(a as f64));
    process.prepare(&mean, &currents);
    assert!(
        process.free_count > 0 && process.free_count < N,
        "the test wants held and free joints: {} free",
        process.free_count
    );
    (process, mean, currents)
}

#[test]
fn the_process_model_across_points_gives_each_point_its_own_step_to_the_bit() {
    // The filter propagates its points state by state (lanes); the scalar step per point is
    // the reference. A mean with moving and resting joints, so that some are held by friction.
    let model = RobotModel::thesis();
    let (process, mean, currents) = prepared_process_with_held_joints(&model);
    let count = 9;
    let point = |i: usize, r: usize| mean[r] + 1e-4 * libm::sin((i * STATES + r) as f64);
    let mut rows: Vec<f64> = (0..STATES * count)
        .map(|k| point(k % count, k / count))
        .collect();
    process.propagate_rows(&mut rows, count, &currents);
    for i in 0..count {
        let mut x: Vec<f64> = (0..STATES).map(|r| point(i, r)).collect();
        process.propagate(&mut x, &currents);
        for r in 0..STATES {
            assert_eq!(
                rows[r * count + i].to_bits(),
                x[r].to_bits(),
                "point {i}, state {r}: {} vs {}",
                rows[r * count + i],
                x[r]
            );
        }
    }
}

/// Stands the plant (its gears `gear_factor` times as stiff as the model's) on the right foot
/// in the posture of the middle of the gait's SSP-R, holding it with the drives' position loop
/// while the waist pitches, the filter adapting its stiffness to the IMU's tilt (time constant
/// 0.25 s, dead zone `deadband`); returns the filter's stiffness scale at the end.
fn adapted_scale(seconds: f64, gear_factor: f64, deadband: f64) -> f64 {
    use crate::estimator::tilt::{TiltObservation, measured_up};
    use crate::kinematics::Root;
    let model = RobotModel::thesis();
    let plan = GaitPlan::new(&model, &GaitParams::default()).unwrap();
    let (_, middle) = GaitParams::default().phase_middles_s()[3];
    assert_eq!(
        plan.phase(middle),
        crate::trajectory::SupportPhase::RightSupport
    );
    let q0 = plan_ik(&plan, &plan.target(middle));
    let mut plant_params = model.params().clone();
    plant_params.gear.stiffness_nm_per_rad *= gear_factor;
    let plant_model = RobotModel::new(plant_params).unwrap();
    let mut plant = Plant::new(&plant_model, PlantSettings::default()).unwrap();
    let mut s = plant.standing(&q0);
    let mut sensors = Sensors::new(&plant, SensorSettings::default());
    let settings = FilterSettings::default();
    let mut filter = RobotFilter::new(&model, &settings, &actuated_of(&q0), 1.0).unwrap();
    let mut tilt = TiltObservation::new(&model);
    let steps = libm::round(settings.dt_s / plant.settings().dt_s) as usize;
    let gain = settings.dt_s / 0.25;
    for k in 0..libm::round(seconds / settings.dt_s) as usize {
        let mut reference = q0;
        reference[15] += 0.05 * libm::sin(1.5 * k as f64 * settings.dt_s);
        let rig = Rig {
            model: &model,
            plant: &mut plant,
            sensors: &mut sensors,
            steps,
        };
        let (reading, _) = rig.hold_one_sample(&mut s, &mut filter, &reference);
        let [roll, pitch, _] = reading.imu_euler_deg;
        let up = measured_up(roll.to_radians(), pitch.to_radians());
        filter.adapt_stiffness(&mut tilt, up, Root::RightFoot, gain, deadband, [0.02, 50.0]);
    }
    filter.stiffness_scale()
}

#[test]
fn the_filter_finds_the_plants_gear_stiffness_from_the_imu_on_one_foot() {
    // Standing on the right foot the gears twist by the static load, the torso tilts with the
    // sag, and the filter's stiffness follows the plant's. Measured after 3 s: without a dead
    // zone 0.090 (K_g / 10), 8.7 (x 10), 1.64 (nominal: the tilt model's own few mrad);
    // with 5 mrad 0.107, 1.007, 1.002; with 10 mrad (the walking default) 0.178, 1, 1: the dead
    // zone trades the unobservable stiff side for staying put.
    let [soft, stiff] = [0.1, 10.0].map(|factor| adapted_scale(3.0, factor, 0.0));
    assert!(
        (0.07..0.14).contains(&soft),
        "K_g / 10, no dead zone: {soft}"
    );
    assert!(stiff > 4.0, "K_g x 10, no dead zone: {stiff}");
    let [soft, nominal] = [0.1, 1.0].map(|factor| adapted_scale(3.0, factor, 5e-3));
    assert!((0.07..0.15).contains(&soft), "K_g / 10, 5 mrad: {soft}");
    assert!(
        (0.95..1.05).contains(&nominal),
        "nominal, 5 mrad: {nominal}"
    );
}

#[test]
fn the_stiffness_adaptation_ignores_a_non_finite_tilt_and_keeps_to_its_limits() {
    use crate::estimator::tilt::TiltObservation;
    use crate::kinematics::Root;
    let model = RobotModel::thesis();
    let plan = GaitPlan::new(&model, &GaitParams::default()).unwrap();
    let q0 = actuated_of(&plan_ik(&plan, &plan.target(0.0)));
    let mut filter = RobotFilter::new(&model, &FilterSettings::default(), &q0, 1.0).unwrap();
    let mut tilt = TiltObservation::new(&model);
    filter.adapt_stiffness(
        &mut tilt,
        [f64::NAN, 0.0],
        Root::RightFoot,
        1.0,
        0.0,
        [0.5, 2.0],
    );
    assert_eq!(filter.stiffness_scale(), 1.0);
    // A tilt far off, again and again, in both directions: the scale ends at a limit.
    let up = tilt.predict(&q0, Root::RightFoot);
    let ends = [1.0, -1.0].map(|sign| {
        for _ in 0..200 {
            let far = [up[0] + sign * 0.2, up[1]];
            filter.adapt_stiffness(&mut tilt, far, Root::RightFoot, 1.0, 0.0, [0.5, 2.0]);
        }
        filter.stiffness_scale()
    });
    let mut sorted = ends;
    sorted.sort_by(f64::total_cmp);
    assert_eq!(sorted, [0.5, 2.0], "{ends:?}");
}
