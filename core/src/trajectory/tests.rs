use super::*;
use crate::kinematics::KinematicsData;

fn plan() -> GaitPlan {
    GaitPlan::new(&RobotModel::thesis(), &GaitParams::thesis_best()).unwrap()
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
    // Every keyframe has zero slope, so the velocity is continuous across the join.
    let h = 1e-5;
    let v = |t: f64| {
        (p.target(t + h).pelvis.translation - p.target(t - h).pelvis.translation) / (2.0 * h)
    };
    let (before, after) = (v(30.0 - 2.0 * h), v(30.0 + 2.0 * h));
    assert!((before - after).length() < 1e-4, "{before} vs {after}");
}

fn search(grid: &search::SearchGrid, rate_hz: f64) -> Vec<search::VariantResult> {
    let m = RobotModel::thesis();
    let base = GaitParams::thesis_best();
    (0..grid.len())
        .map(|i| search::evaluate_variant(&m, grid, &base, i, rate_hz, 2f64.to_radians(), true))
        .collect()
}

#[test]
fn table_7_3_is_valid_and_most_critical_around_6_s() {
    // Section 7.4 (thesis line ~2214): for the best trajectory "the most critical point is around
    // 6 s". The cycle mirrors at 15 s, so the mirrored instant (21 s) counts as well.
    let ev = plan().evaluate(100.0, 2f64.to_radians(), false);
    assert_eq!(ev.samples, 3000);
    assert!(
        ev.valid(),
        "{:?}",
        ev.first_invalid
            .map(|i| (i.time_s, alloc::format!("{}", i.reason)))
    );
    let t = ev.min_margin_time_s;
    assert!(
        (5.5..=6.5).contains(&t) || (20.5..=21.5).contains(&t),
        "minimum margin {} m at {t} s",
        ev.min_margin_m
    );
    assert!(ev.min_margin_m > 0.02, "{}", ev.min_margin_m);
}

#[test]
fn every_sample_of_table_7_3_is_valid_with_positive_margin() {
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
        ..GaitParams::thesis_best()
    };
    let ev = GaitPlan::new(&m, &high).unwrap().evaluate(50.0, 0.0, true);
    let inv = ev.first_invalid.expect("invalid");
    assert_eq!(inv.reason.condition(), "reach");
    assert_eq!(inv.time_s, 0.0);
    // No sideways shift: the GCoM stays between the feet and leaves the stance foot in SSP (the
    // joint limits widened by 1 rad, so that V_sm is what fails).
    let still = GaitParams {
        pelvis_y_factor: 0.0,
        torso_roll_max_rad: 0.0,
        ..GaitParams::thesis_best()
    };
    let ev = GaitPlan::new(&m, &still)
        .unwrap()
        .evaluate(50.0, -1.0, true);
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
        ..GaitParams::thesis_best()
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
        ..GaitParams::thesis_best()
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

#[test]
fn every_channel_keeps_to_its_table_7_1_bounds_and_reaches_them() {
    // No overshoot: Table 7.1's min and max values are the extremes of the motion (1e-9), and
    // the pelvis never moves backwards.
    let p = plan();
    let g = GaitParams::thesis_best();
    let (y_mid, y_amp) = (
        0.5 * g.feet_distance_m,
        g.pelvis_y_factor * 0.5 * g.feet_distance_m,
    );
    let (h_min, h_max) = (
        g.pelvis_height_min_m,
        g.pelvis_height_min_m + g.pelvis_height_rise_m,
    );
    let mut lo = [f64::INFINITY; 5];
    let mut hi = [f64::NEG_INFINITY; 5];
    let mut last_x = f64::NEG_INFINITY;
    for k in 0..=30_000 {
        let t = k as f64 * 1e-3;
        let target = p.target(t);
        let pelvis = target.pelvis.translation;
        let m = &target.torso_rotation;
        // rotation(X, roll): the (2, 1) entry is sin(roll).
        let roll = libm::atan2(m.y_axis.z, m.y_axis.y);
        let (r, l) = p.feet(t);
        let ankle_rise = r.z.max(l.z);
        let values = [
            pelvis.y,
            pelvis.z,
            roll,
            target.arm_pitch_rad[0],
            ankle_rise,
        ];
        for c in 0..5 {
            lo[c] = lo[c].min(values[c]);
            hi[c] = hi[c].max(values[c]);
        }
        assert!(pelvis.x >= last_x - 1e-12, "pelvis backwards at {t} s");
        last_x = pelvis.x;
        assert!(
            (target.arm_pitch_rad[0] + target.arm_pitch_rad[1]).abs() < 1e-15,
            "arms in opposition"
        );
    }
    let bounds = [
        (y_mid - y_amp, y_mid + y_amp),
        (h_min, h_max),
        (-g.torso_roll_max_rad, g.torso_roll_max_rad),
        (-g.arm_pitch_amplitude_rad, g.arm_pitch_amplitude_rad),
        (0.0, g.max_ankle_height_m - 0.093),
    ];
    let names = [
        "pelvis y",
        "pelvis height",
        "torso roll",
        "arm pitch",
        "ankle lift",
    ];
    for c in 0..5 {
        assert!(
            (lo[c] - bounds[c].0).abs() < 1e-9 && (hi[c] - bounds[c].1).abs() < 1e-9,
            "{}: [{}, {}] against Table 7.1's [{}, {}]",
            names[c],
            lo[c],
            hi[c],
            bounds[c].0,
            bounds[c].1
        );
    }
    // Pelvis x: x_p,max in single support, centred on the stance ankle (left foot, toe at 0.15).
    let ankle = 0.15 + p.ankle_x();
    let (x6, x15) = (
        p.target(6.0).pelvis.translation.x,
        p.target(15.0).pelvis.translation.x,
    );
    assert!((x6 - (ankle - 0.5 * g.pelvis_x_movement_m)).abs() < 1e-12);
    assert!((x15 - (ankle + 0.5 * g.pelvis_x_movement_m)).abs() < 1e-12);
    // Heights: lowest only at touch-down, highest from mid-DSP through the swing apex.
    assert!((p.target(0.0).pelvis.translation.z - h_min).abs() < 1e-12);
    for t in [3.0, 6.0, 9.0] {
        assert!(
            (p.target(t).pelvis.translation.z - h_max).abs() < 1e-12,
            "{t} s"
        );
    }
}

#[test]
fn search_a_is_valid_only_at_the_heights_search_b_uses() {
    // Table 7.1's search A as printed (6237 variants): the thesis then fixed h_p,min = 0.78 m for
    // search B "in the directions indicated by the previous search" (Section 7.4).
    let grid = search::SearchGrid::a();
    let r = search(&grid, 50.0);
    let valid: Vec<_> = r.iter().filter(|v| v.invalid.is_none()).collect();
    assert!(!valid.is_empty());
    for v in &valid {
        let h = v.params.pelvis_height_min_m;
        assert!((0.78..=0.79 + 1e-12).contains(&h), "valid at h_p,min = {h}");
    }
    let best = search::best(&r).unwrap();
    assert_eq!(best.params.pelvis_height_min_m, 0.78);
    assert!((5.5..=6.5).contains(&best.min_margin_time_s));
}

#[test]
fn search_b_finds_table_7_3_sideways() {
    // Search B's best has Table 7.3's y factor 1.12 and torso roll 1.8 pi/14; 1.14 and 1.16 are
    // invalid. Its x_p,max and rise are set by the margin at lift-off against the front heel,
    // i.e. by the sole outline the thesis does not give (docs/trajectory.md).
    let grid = search::SearchGrid::b();
    let r = search(&grid, 50.0);
    let best = search::best(&r).unwrap();
    assert_eq!(best.params.pelvis_y_factor, 1.12);
    assert_eq!(
        best.params.torso_roll_max_rad,
        1.8 * core::f64::consts::PI / 14.0
    );
    assert!((5.5..=6.5).contains(&best.min_margin_time_s));
    assert!(
        r.iter()
            .filter(|v| v.params.pelvis_y_factor > 1.13)
            .all(|v| v.invalid.is_some())
    );
}

#[test]
fn an_invalid_gait_reports_the_margin_of_all_its_samples() {
    // A gait that fails V_a early still has its margin computed over the whole cycle: the
    // smallest margin is no larger than the one of any sample.
    let g = GaitParams {
        pelvis_height_min_m: 0.76,
        ..GaitParams::thesis_best()
    };
    let p = GaitPlan::new(&RobotModel::thesis(), &g).unwrap();
    let ev = p.evaluate(20.0, 2f64.to_radians(), false);
    assert_eq!(ev.first_invalid.unwrap().reason.condition(), "angle");
    assert_eq!(ev.samples, 600);
    let mut d = KinematicsData::default();
    let smallest = (0..600)
        .filter_map(|k| p.sample_checked(k as f64 / 20.0, 0.0, &mut d).ok())
        .map(|(s, _)| s.margin_m)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(ev.min_margin_m, smallest);
}

#[test]
fn a_cycle_without_samples_is_never_valid() {
    let ev = plan().evaluate(1e-3, 0.0, false);
    assert!(!ev.valid());
    assert_eq!(ev.first_invalid.unwrap().reason.condition(), "no-samples");
}
