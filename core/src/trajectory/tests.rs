use super::*;
use crate::kinematics::KinematicsData;

fn plan() -> GaitPlan {
    GaitPlan::new(&RobotModel::thesis(), &GaitParams::ours()).unwrap()
}

#[test]
fn schedule_of_section_9_2() {
    let p = plan();
    assert_eq!(p.cycle_s(), 30.0);
    assert_eq!(p.phase(0.0), SupportPhase::DoubleSupport);
    assert_eq!(p.phase(5.99), SupportPhase::DoubleSupport);
    assert_eq!(p.phase(6.0), SupportPhase::LeftSupport);
    assert_eq!(p.phase(14.99), SupportPhase::LeftSupport);
    assert_eq!(p.phase(15.0), SupportPhase::DoubleSupport);
    assert_eq!(p.phase(21.0), SupportPhase::RightSupport);
    assert_eq!(p.phase(30.0), SupportPhase::DoubleSupport);
}

#[test]
fn feet_move_only_in_their_swing_and_stay_apart() {
    let p = plan();
    let (r0, l0) = p.feet(0.0);
    assert_eq!(r0, DVec3::ZERO);
    assert!((l0 - DVec3::new(0.15, 0.234, 0.0)).length() < 1e-12);
    for k in 0..=3000 {
        let t = k as f64 * 0.01;
        let (r, l) = p.feet(t);
        assert!(
            (l.y - r.y - 0.234).abs() < 1e-12,
            "constant distance between the feet"
        );
        assert!(r.z >= 0.0 && l.z >= 0.0);
        match p.phase(t) {
            SupportPhase::DoubleSupport => assert!(r.z == 0.0 && l.z == 0.0),
            SupportPhase::LeftSupport => assert_eq!(l.z, 0.0),
            SupportPhase::RightSupport => assert_eq!(r.z, 0.0),
        }
    }
    // The right ankle is highest (0.133 m) 0.15 m into its swing, at 9 s.
    let (r9, _) = p.feet(9.0);
    assert!((r9.x - 0.15).abs() < 1e-12);
    assert!((r9.z + 0.093 - 0.133).abs() < 1e-12);
    // After the cycle both feet moved one stride.
    let (r30, l30) = p.feet(30.0);
    assert!((r30.x - 0.30).abs() < 1e-12 && (l30.x - 0.45).abs() < 1e-12);
}

#[test]
fn the_cycle_is_periodic() {
    // Targets one cycle apart differ by one stride in x; rates match across the join.
    let p = plan();
    for t in [0.0, 3.0, 7.5, 16.0, 29.9] {
        let (a, b) = (p.target(t), p.target(t + 30.0));
        assert!(
            (b.pelvis.translation - a.pelvis.translation - DVec3::new(0.3, 0.0, 0.0)).length()
                < 1e-12
        );
        assert!(crate::math::max_abs_diff(&a.torso_rotation, &b.torso_rotation) < 1e-12);
    }
    let h = 1e-3;
    let v = |t: f64| {
        (p.target(t + h).pelvis.translation - p.target(t - h).pelvis.translation) / (2.0 * h)
    };
    let (before, after) = (v(30.0 - 2.0 * h), v(30.0 + 2.0 * h));
    assert!((before - after).length() < 1e-4, "{before} vs {after}");
}

#[test]
fn ours_is_the_best_of_search_c() {
    use search::{SearchGrid, best, evaluate_variant};
    let m = RobotModel::thesis();
    let grid = SearchGrid::c();
    let base = GaitParams::thesis_best();
    let results: Vec<_> = (0..grid.len())
        .map(|i| evaluate_variant(&m, &grid, &base, i, 100.0, 2f64.to_radians()))
        .collect();
    let b = best(&results).expect("search C has valid variants");
    assert_eq!(
        b.params.varied().map(f64::to_bits),
        GaitParams::ours().varied().map(f64::to_bits)
    );
    assert!(b.min_margin_m > 0.04, "{}", b.min_margin_m);
}

#[test]
fn the_thesis_best_fails_our_ankle_limits_early() {
    // With our keyframes and geometry the pelvis of Table 7.3 (0.78 m) is too low for the ankle
    // pitch range (docs/trajectory.md): it fails V_a in the first double support.
    let m = RobotModel::thesis();
    let ev = GaitPlan::new(&m, &GaitParams::thesis_best())
        .unwrap()
        .evaluate(100.0, 2f64.to_radians(), true);
    let inv = ev.first_invalid.expect("invalid");
    assert_eq!(inv.reason.condition(), "angle");
    assert!(inv.time_s < 6.0);
}

#[test]
fn every_sample_of_our_gait_is_valid_with_positive_margin() {
    let p = plan();
    let ev = p.evaluate(100.0, 2f64.to_radians(), false);
    assert_eq!(ev.samples, 3000);
    assert!(
        ev.valid(),
        "{:?}",
        ev.first_invalid
            .map(|i| (i.time_s, alloc::format!("{}", i.reason)))
    );
    assert!(ev.min_margin_m > 0.0, "{}", ev.min_margin_m);
}

#[test]
fn ik_of_the_trajectory_and_fk_back_agree() {
    let p = plan();
    let mut d = KinematicsData::default();
    for k in 0..300 {
        let t = k as f64 * 0.1;
        let target = p.target(t);
        let s = p.sample(t, 0.0, &mut d).unwrap();
        let err_l = (d.joint_origin[13] - target.left_foot.translation).length();
        let err_p = (d.link_pose(crate::model::LINK_PELVIS).translation
            - target.pelvis.translation)
            .length();
        assert!(err_l < 1e-9 && err_p < 1e-9, "t = {t}: {err_l} {err_p}");
        assert!(s.q[0] == 0.0 && s.q[13] == 0.0, "toes flat");
    }
}

#[test]
fn invalid_gaits_say_which_condition_failed_and_when() {
    let m = RobotModel::thesis();
    // Too high a pelvis: the legs cannot reach.
    let high = GaitParams {
        pelvis_height_min_m: 0.90,
        ..GaitParams::ours()
    };
    let ev = GaitPlan::new(&m, &high).unwrap().evaluate(50.0, 0.0, true);
    let inv = ev.first_invalid.expect("invalid");
    assert_eq!(inv.reason.condition(), "reach");
    assert_eq!(inv.time_s, 0.0);
    // No sideways shift: the GCoM stays between the feet and leaves the stance foot in SSP.
    let still = GaitParams {
        pelvis_y_factor: 0.0,
        torso_roll_max_rad: 0.0,
        ..GaitParams::ours()
    };
    let ev = GaitPlan::new(&m, &still).unwrap().evaluate(50.0, 0.0, true);
    let inv = ev.first_invalid.expect("invalid");
    assert_eq!(inv.reason.condition(), "margin");
    assert!(
        inv.time_s >= 6.0 - 1e-9,
        "fails when the right foot lifts, at {}",
        inv.time_s
    );
    // A low pelvis bends the knees past their limits.
    let low = GaitParams {
        pelvis_height_min_m: 0.60,
        ..GaitParams::ours()
    };
    let ev = GaitPlan::new(&m, &low)
        .unwrap()
        .evaluate(50.0, 2f64.to_radians(), true);
    assert_eq!(
        ev.first_invalid.expect("invalid").reason.condition(),
        "angle"
    );
    // Out-of-domain parameters are refused by name.
    let bad = GaitParams {
        average_speed_mps: -1.0,
        ..GaitParams::ours()
    };
    assert!(matches!(
        GaitPlan::new(&m, &bad),
        Err(GaitError::InvalidParameter {
            field: "average_speed_mps",
            ..
        })
    ));
}

#[test]
fn reference_rates_match_the_angles() {
    let p = plan();
    let r = p.reference(50.0).unwrap();
    assert_eq!(r.len(), 1500);
    for w in r.windows(2).step_by(37) {
        let dt = w[1].sample.time_s - w[0].sample.time_s;
        for j in 0..NUM_JOINTS {
            let fd = (w[1].sample.q[j] - w[0].sample.q[j]) / dt;
            let mid = 0.5 * (w[0].qd[j] + w[1].qd[j]);
            assert!((fd - mid).abs() < 1e-3, "joint {}: {fd} vs {mid}", j + 1);
        }
    }
}
