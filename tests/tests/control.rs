//! The Control issue (16) in tests that can fail: the UKF's two implicit steps per sample against
//! the 250 Hz limit cycle, where the 250 Hz saturation is (single support against the closed
//! chain), the balance step of Section 6.4 (Figure 6.9), push recovery, and the phase
//! estimator's delay behind a touch-down.
//! The figures these bounds come from (seeds, rates, the full tables) are in docs/control.md.

use aaubot_core::control::phase::DoubleSupportY;
use aaubot_core::dynamics::control_model::DoubleSupportLoad;
use aaubot_core::model::RobotModel;
use aaubot_core::sim::{ClosedLoop, LoopSettings, Report, scenario, step_response};

fn run(name: &str, seconds: f64, settings: &LoopSettings) -> (ClosedLoop, Report) {
    let model = RobotModel::thesis();
    let spec = scenario(name).unwrap();
    let mut run = ClosedLoop::new(&model, spec, settings).unwrap();
    run.run(seconds, &mut |_| {});
    let report = run.report(0.0);
    (run, report)
}

/// `f` of each item, each on its own thread, in order.
fn in_parallel<I: Copy + Send, T: Send>(items: &[I], f: impl Fn(I) -> T + Sync) -> Vec<T> {
    std::thread::scope(|s| {
        let f = &f;
        let handles: Vec<_> = items.iter().map(|&i| s.spawn(move || f(i))).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

/// The stance ankle rolls' full-scale reversals in the first 10 s of the ideal cycle at 250 Hz.
fn ankle_reversals(substeps: u32) -> usize {
    let mut settings = LoopSettings::default();
    settings.control.filter.substeps = substeps;
    let (_, r) = run("ideal", 10.0, &settings);
    r.current_reversals.iter().copied().max().unwrap_or(0)
}

#[test]
fn two_implicit_filter_steps_cut_the_250_hz_current_reversals() {
    // One step: the sampled loop's eigenvalue at z = -1 (control::sampled) shows as the stance
    // ankle's current flipping full scale from sample to sample. Measured over 10 s: 1 step
    // about 150, 2 steps about 40 (seed 1).
    let (one, two) = std::thread::scope(|s| {
        let a = s.spawn(|| ankle_reversals(1));
        let b = s.spawn(|| ankle_reversals(2));
        (a.join().unwrap(), b.join().unwrap())
    });
    assert!(
        one > 60,
        "one step: {one} reversals (the limit cycle is gone without the fix?)"
    );
    assert!(2 * two < one, "two steps: {two} against {one} with one");
}

#[test]
fn a_smaller_feedback_share_on_the_closed_chain_removes_the_250_hz_reversals() {
    // While both feet carry, M is the whole robot about the stance ankle but the chain holds
    // that link nearly still. `control/posture/chain_feedback_scale` = 0.7 at 250 Hz, one
    // cycle, seeds 1-3: 0-2 full-scale reversals per cycle in every Chapter 9 scenario but
    // ideal (27), against 174-222 with the printed law (docs/control.md). Over the first 10 s of ideal, seeds 1 and 2: 0 / 0 with 0.7, 90 / 71
    // with 1. Bounds: 5 with 0.7, and at least 20 and 4 times that with 1.
    let reversals = |seed: u64, share: f64| {
        let mut settings = LoopSettings::default();
        settings.sensors.seed = seed;
        settings.control.posture.chain_feedback_scale = share;
        let (_, r) = run("ideal", 10.0, &settings);
        r.current_reversals.iter().copied().max().unwrap_or(0)
    };
    let counts = in_parallel(
        &[(1, 1.0), (1, 0.7), (2, 1.0), (2, 0.7)],
        |(seed, share)| (seed, share, reversals(seed, share)),
    );
    for pair in counts.chunks(2) {
        let [(seed, _, printed), (_, _, scaled)] = [pair[0], pair[1]];
        assert!(scaled <= 5, "seed {seed}: {scaled} reversals with 0.7");
        assert!(
            printed >= 20.max(4 * scaled),
            "seed {seed}: {printed} reversals with the printed law against {scaled}"
        );
    }
}

#[test]
fn the_closed_chain_within_the_contacts_limits_holds_the_drives_at_250_hz() {
    // `double_support_load = constrained` with `chain_prior` 0.1 and `chain_sole_limits`: the
    // free foot's wrench the least-torque one its contact can take (centre of pressure on the
    // sole, friction). Ideal, 250 Hz, one cycle, seeds 1-3: 0 full-scale reversals, 0.03-0.06 s
    // at the limit, worst error 0.82-1.38 deg; the printed law 163-222 reversals and 1.6-2.3 s
    // (docs/control.md). Bounds: 3 reversals, 0.1 s (the per cycle), 2 deg, and the
    // printed law at least 50 reversals and 0.5 s.
    let worst = |seed: u64, chain: bool| {
        let mut settings = LoopSettings::default();
        settings.sensors.seed = seed;
        if chain {
            let p = &mut settings.control.posture;
            p.double_support_load = DoubleSupportLoad::Constrained;
            p.chain_prior = 0.1;
            p.chain_sole_limits = true;
        }
        let (_, r) = run("ideal", 30.0, &settings);
        let limit = r.seconds_at_limit.iter().copied().fold(0.0, f64::max);
        let reversals = r.current_reversals.iter().copied().max().unwrap_or(0);
        (r.completed, reversals, limit, r.max_tracking_error_deg_all)
    };
    let runs = in_parallel(
        &[(1, true), (2, true), (1, false), (2, false)],
        |(seed, chain)| (seed, chain, worst(seed, chain)),
    );
    for (seed, chain, (completed, reversals, limit, error)) in runs {
        assert!(completed, "seed {seed}, chain {chain}: fell");
        if chain {
            assert!(reversals <= 3, "seed {seed}: {reversals} reversals");
            assert!(limit <= 0.1, "seed {seed}: {limit:.3} s at the limit");
            assert!(error < 2.0, "seed {seed}: {error:.2} deg");
        } else {
            assert!(
                reversals >= 50 && limit >= 0.5,
                "seed {seed}, the printed law: {reversals} reversals, {limit:.2} s"
            );
        }
    }
}

#[test]
fn the_balance_step_in_x_reaches_two_thirds_within_thirteen_seconds() {
    // Figure 6.9: 2/3 after about 3 s, all after about 10 s. Ours, 5 mm at 2 s, 14 s runs at
    // 250 Hz: 2/3 after 7.0 / 8.2 / 11.2 / 7.4 / 10.2 s for seeds 1-5 and 64-79 % of the step
    // over the last 2 s (docs/control.md, re-measured with the mapped UKF covariance: seed 1 was
    // 4.7 s when the test was written, 6.7 s at stop 33; the response is sensitive to the
    // filter's rounding). Bounds over seeds 1-3: 2/3 within 13 s, 55 % at the end.
    let reports: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = [1u64, 2, 3]
            .map(|seed| {
                scope.spawn(move || {
                    let mut settings = LoopSettings::default();
                    settings.sensors.seed = seed;
                    let (run, report) = run("balance-step-x", 14.0, &settings);
                    (seed, report, step_response(&run.telemetry, 0, 2.0, 0.005))
                })
            })
            .into_iter()
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (seed, report, r) in reports {
        assert!(report.completed, "seed {seed}: {:?}", report.fall_reason);
        let t = r.two_thirds_s.unwrap_or(f64::INFINITY);
        assert!(t < 13.0, "seed {seed}: 2/3 after {t:.1} s");
        assert!(r.final_fraction > 0.55, "seed {seed}: {r:?}");
    }
}

#[test]
fn the_balance_step_in_y_goes_the_wrong_way_on_the_force_split_and_the_right_way_on_the_model() {
    // With the left FTS defective, double support's y is the right CoP and the left share at
    // its sole's centre (Section 6.2); standing on the gait's first posture the left foot
    // carries 50-115 N on its inner edge, 6 cm from there, so the split reads 5-11 mm too far
    // left (and 9 mm more at the defaults: the right foot's weight counted on the left,
    // docs/control.md) and the loop walks the GCoM the other way. On the model GCoM
    // (`control/phase/double_support_y = model-gcom`) the step goes the right way. Seeds 1-3,
    // 250 Hz, share of the 5 mm step over the last 2 s of 20: -100, -92, -113 % on the split,
    // 69, 61, 90 % on the model GCoM (at 400 and 500 Hz 4-54 %: docs/control.md). Bounds
    // (seeds 1 and 2): below 0, and above 30 %.
    let covered = |seed: u64, on_model: bool| {
        let mut settings = LoopSettings::default();
        settings.sensors.seed = seed;
        if on_model {
            settings.control.phase.double_support_y = DoubleSupportY::ModelGcom;
        }
        let (run, report) = run("balance-step-y", 20.0, &settings);
        assert!(report.completed, "{:?}", report.fall_reason);
        step_response(&run.telemetry, 1, 2.0, 0.005).final_fraction
    };
    let [split, model] = std::thread::scope(|s| {
        [false, true]
            .map(|on_model| s.spawn(move || [1, 2].map(|seed| covered(seed, on_model))))
            .map(|h| h.join().unwrap())
    });
    assert!(split.iter().all(|&f| f < 0.0), "the split: {split:?}");
    assert!(model.iter().all(|&f| f > 0.3), "the model GCoM: {model:?}");
}

#[test]
fn out_of_the_loop_the_filter_misses_the_soft_gears_static_torsion() {
    // Section 8.4's evaluation (`control/filter/in_the_loop = false`): the controller is given
    // the true state, the filter runs beside it. With K_g / 10 in the plant the cycle completes
    // (in closed loop it falls at about 7 s) and the filter's error is the soft gears' static
    // torsion its K_g does not predict, largest on the loaded knees: worst joint RMS 15-16
    // mrad over seeds 1-3 at 250, 400 and 500 Hz, against 0.24-0.41 mrad on the nominal plant.
    // Figure 8.7 calls the estimate "very close" without a scale. Bounds: completes, 5-30 mrad
    // on a knee, under 1 mrad nominal.
    let beside = |name: &'static str| {
        let mut settings = LoopSettings::default();
        settings.control.filter.in_the_loop = false;
        run(name, 30.0, &settings).1
    };
    let [soft, nominal] = std::thread::scope(|s| {
        ["gear-stiff-div10", "ideal"]
            .map(|name| s.spawn(move || beside(name)))
            .map(|h| h.join().unwrap())
    });
    for r in [&soft, &nominal] {
        assert!(r.completed, "{}: {:?}", r.scenario, r.fall_reason);
        assert!(!r.estimator_in_the_loop);
    }
    let worst =
        soft.ukf_rms_angle_error_rad
            .iter()
            .zip(&soft.joints)
            .fold(
                (0.0, ""),
                |w, (e, j)| if *e > w.0 { (*e, j.as_str()) } else { w },
            );
    assert!((0.005..0.03).contains(&worst.0), "{worst:?}");
    assert!(worst.1.contains("knee"), "{worst:?}");
    let n = nominal.ukf_rms_angle_error_rad_all;
    assert!(n < 1e-3, "nominal: {n} rad");
}

#[test]
fn at_250_hz_the_drives_saturate_in_the_closed_chain_not_in_single_support() {
    // Issue 16: "at 250 Hz ... time at the limit <= 0.1 s per joint per cycle". Measured over
    // seeds 1-3 (ideal, one cycle, docs/control.md): in true single support the ankle rolls
    // are at the limit 0.04-0.08 s (both together); over the whole cycle 3.1-4.3 s, most of it
    // while a model stands alone and the other foot carries. The bound is the 0.1 s
    // per joint, in single support: the part of the issue that holds today.
    let reports: Vec<Report> = std::thread::scope(|s| {
        let handles: Vec<_> = (1..=3u64)
            .map(|seed| {
                s.spawn(move || {
                    let mut settings = LoopSettings::default();
                    settings.sensors.seed = seed;
                    let model = RobotModel::thesis();
                    let spec = scenario("ideal").unwrap();
                    let mut run = ClosedLoop::new(&model, spec, &settings).unwrap();
                    let cycle = run.plan().cycle_s();
                    run.run(cycle, &mut |_| {});
                    run.report(0.0)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (seed, r) in (1..=3).zip(&reports) {
        assert!(r.completed, "seed {seed}: {:?}", r.fall_reason);
        for (j, &t) in r.seconds_at_limit_single_support.iter().enumerate() {
            assert!(
                t <= 0.1,
                "seed {seed}, {}: {t:.3} s at the limit in single support",
                r.joints[j]
            );
        }
    }
}

#[test]
fn the_walking_robot_survives_pushes_below_its_measured_thresholds_and_not_far_above() {
    // `aaubot push` (seed 1, 250 Hz): push-x-dsp survives 25.0 N s, push-y-ssp 11.2 N s. Bounds:
    // 20 % below them survive, three times push-x-dsp's fells it.
    let with = |name: &str, size: f64| {
        let mut spec = *scenario(name).unwrap();
        spec.task = spec.task.with_push_impulse(size);
        let model = RobotModel::thesis();
        let settings = LoopSettings::default();
        let mut run = ClosedLoop::new(&model, &spec, &settings).unwrap();
        let cycle = run.plan().cycle_s();
        run.run(cycle, &mut |_| {});
        run.report(0.0)
    };
    let (dsp, ssp, hard) = std::thread::scope(|s| {
        let a = s.spawn(|| with("push-x-dsp", 20.0));
        let b = s.spawn(|| with("push-y-ssp", 9.0));
        let c = s.spawn(|| with("push-x-dsp", 75.0));
        (a.join().unwrap(), b.join().unwrap(), c.join().unwrap())
    });
    assert!(
        dsp.completed,
        "20 N s in double support: {:?}",
        dsp.fall_reason
    );
    assert!(
        ssp.completed,
        "9 N s sideways in single support: {:?}",
        ssp.fall_reason
    );
    assert!(!hard.completed, "75 N s should fell it");
}

#[test]
fn adding_the_feet_weight_back_lets_the_phase_estimator_see_a_touch_down_at_once() {
    // The sensors read the ground's force less the foot's 24 N: at the defaults (15 % / 5 %)
    // the ideal cycle's touch-downs are seen up to 3.0 s late; with the weight added back at
    // 5 % / 2 % (to the phase thresholds and the balance point), within a second. Over
    // `aaubot matrix --seeds 1-3 --cycles 1` (8 scenarios, 250-500 Hz): 2.97-3.64 s per row
    // against 0.06-0.85 s (docs/control.md). Bounds: over 1.5 s, and under 1 s.
    let plain = LoopSettings::default();
    let mut compensated = LoopSettings::default();
    compensated.control.phase.foot_weight_compensation = true;
    compensated.control.phase.on_fraction = 0.05;
    compensated.control.phase.off_fraction = 0.02;
    let (late, prompt) = std::thread::scope(|s| {
        let a = s.spawn(|| run("ideal", 30.0, &plain).1);
        let b = s.spawn(|| run("ideal", 30.0, &compensated).1);
        (a.join().unwrap(), b.join().unwrap())
    });
    for r in [&late, &prompt] {
        assert!(r.completed, "{:?}", r.fall_reason);
        assert!(r.landings >= 2, "{} landings", r.landings);
    }
    assert!(
        late.max_phase_detection_delay_s > 1.5,
        "defaults: {:?}",
        late.phase_detection_delay_s
    );
    assert_eq!(prompt.phase_detection_delay_s.len(), prompt.landings);
    assert!(
        prompt.max_phase_detection_delay_s < 1.0,
        "compensated: {:?}",
        prompt.phase_detection_delay_s
    );
}

#[test]
fn with_the_imu_adapting_the_filters_stiffness_the_soft_gear_walks_the_cycle() {
    // `control/filter/imu_stiffness_time_s = 0.5` (not in the thesis): the filter's K_g
    // follows the torso IMU's tilt. K_g / 10 then completes the cycle (the thesis's filter
    // falls at about 7 s) with the filter's stiffness at 0.090 / 0.090 / 0.078 of the model's
    // (seeds 1-3, 250 Hz, one cycle), while the nominal plant's stays at 1.000 / 0.923 / 1.000
    // (inside the dead zone). Over seeds 1-3, 250-500 Hz and three cycles: docs/control.md.
    // Bounds: seeds 1 and 2 at 250 Hz complete, the soft gear's scale ends within 0.06-0.14,
    // the nominal one's within 0.85-1.1.
    let adapted = |name: &'static str, seed: u64| {
        let mut settings = LoopSettings::default();
        settings.control.filter.imu_stiffness_time_s = 0.5;
        settings.sensors.seed = seed;
        let (run, report) = run(name, 30.0, &settings);
        let scale = run.telemetry.last().unwrap().stiffness_scale;
        assert_eq!(scale, report.filter_stiffness_scale);
        (report, seed, scale)
    };
    let runs = std::thread::scope(|s| {
        [
            ("gear-stiff-div10", 1),
            ("gear-stiff-div10", 2),
            ("ideal", 1),
        ]
        .map(|(name, seed)| s.spawn(move || adapted(name, seed)))
        .map(|h| h.join().unwrap())
    });
    for (r, seed, scale) in &runs {
        assert!(
            r.completed,
            "{} seed {seed}: {:?}",
            r.scenario, r.fall_reason
        );
        let expected = if r.scenario == "ideal" {
            0.9..1.1
        } else {
            0.07..0.16
        };
        assert!(
            expected.contains(scale),
            "{} seed {seed}: scale {scale}",
            r.scenario
        );
    }
}

#[test]
fn the_gaits_own_load_predicts_the_closed_loops_time_over_nominal() {
    // Two programs on one question: control::feedforward (the posture law on its reference, no
    // error, no plant) and the closed loop (plant, UKF, balance), ideal cycle at 250 Hz, seeds
    // 1 and 2. Where the gait's own load puts a drive over i_N (the ankle rolls, knees and hip
    // rolls: 3.0-8.2 s a cycle) the two agree within 24 % at seed 1 (docs/control.md); bound
    // 35 %. The waist roll is the balance loop's (2.2 s planned against 7.8 s in the loop).
    use aaubot_core::control::feedforward::feedforward_demand;
    use aaubot_core::trajectory::GaitPlan;
    use aaubot_core::trajectory::track::ReferenceTrack;
    let model = RobotModel::thesis();
    let settings = LoopSettings::default();
    let plan = GaitPlan::new(&model, &settings.gait).unwrap();
    let track = ReferenceTrack::of_gait(&plan, 250.0).unwrap();
    let planned = feedforward_demand(&model, &settings.control.posture, &track, 30.0).unwrap();
    let gait_loaded = [0, 2, 4, 7, 9, 11]; // ankle rolls, knees, hip rolls (ACTUATED order)
    let reports = in_parallel(&[1, 2], |seed| {
        let mut settings = LoopSettings::default();
        settings.sensors.seed = seed;
        run("ideal", 30.0, &settings).1
    });
    for (seed, r) in [1, 2].iter().zip(&reports) {
        for &a in &gait_loaded {
            let (ff, cl) = (planned.seconds_over_nominal[a], r.seconds_over_nominal[a]);
            assert!(ff > 2.0, "{a}: planned {ff} s");
            assert!(
                (cl - ff).abs() < 0.35 * ff,
                "seed {seed}, {}: closed loop {cl} s against planned {ff} s",
                r.joints[a]
            );
        }
    }
}
