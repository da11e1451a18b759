use super::*;
use crate::control::controller::encoders;
use crate::dynamics::control_model::{ACTUATED, actuated_of};
use crate::plant::sensors::{SensorSettings, Sensors};
use crate::plant::{Plant, PlantSettings};
use crate::trajectory::{GaitParams, GaitPlan};

/// Runs the plant (its gears `gear_factor` times as stiff as the filter's) holding the gait's
/// first posture with the drives' position loop, moving the waist and an arm, and returns the
/// filter's worst and RMS angle errors and the RMS error of the naive estimate theta_m / G [rad].
fn hold_and_estimate(seconds: f64, gear_factor: f64) -> (f64, f64, f64) {
    hold_and_estimate_with(seconds, gear_factor, false).0
}

/// [`hold_and_estimate`], optionally with every sigma point propagated; also the final
/// estimate.
fn hold_and_estimate_with(
    seconds: f64,
    gear_factor: f64,
    full_sigma: bool,
) -> ((f64, f64, f64), Actuated) {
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
    filter.set_full_sigma_points(full_sigma);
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
        let current = plant.hold(&s, &reference);
        let mut out = Default::default();
        for _ in 0..steps {
            out = plant.step(&mut s, &current);
        }
        let reading = sensors.read(&plant, &s, &out);
        let (angle, rate) = encoders(&model, &reading);
        filter
            .step(&actuated_of(&current), &angle, &rate, 1.0)
            .unwrap();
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
fn the_affine_shortcut_gives_the_full_unscented_filter() {
    // Once M, the load and the friction regimes are fixed at the mean the process model is
    // affine: n + 1 propagated points must give what 2n + 1 give.
    let (_, short) = hold_and_estimate_with(0.5, 1.0, false);
    let (_, full) = hold_and_estimate_with(0.5, 1.0, true);
    for a in 0..short.len() {
        assert!(
            (short[a] - full[a]).abs() < 1e-9,
            "joint {a}: {} vs {}",
            short[a],
            full[a]
        );
    }
}

#[test]
fn the_process_model_across_points_gives_each_point_its_own_step_to_the_bit() {
    // The filter propagates its points state by state (lanes); the scalar step per point is
    // the reference. A mean with moving and resting joints, so that some are held by friction.
    let model = RobotModel::thesis();
    let plan = GaitPlan::new(&model, &GaitParams::default()).unwrap();
    let q0 = actuated_of(&plan_ik(&plan, &plan.target(0.0)));
    let mut process = Process::new(ControlModel::new(&model), &FilterSettings::default());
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
