use super::preview::{PreviewGains, PreviewSettings};
use super::swing::Contact;
use super::*;
use crate::model::RobotModel;

fn settings() -> PreviewSettings {
    PreviewSettings {
        dt_s: 0.004,
        com_height_m: 0.8,
        gravity_mps2: 9.82,
        preview_s: 2.0,
        q_error: 1.0,
        r_jerk: 1e-6,
    }
}

#[test]
fn preview_control_follows_a_step_of_the_zmp_and_anticipates_it() {
    let gains = PreviewGains::new(&settings()).unwrap();
    // Kajita et al. 2003, Fig. 6: the gains on the future vanish within the horizon.
    assert!(gains.g_d[gains.g_d.len() - 1].abs() < 5e-3 * gains.g_d[0].abs());
    let n = 1500;
    let reference: Vec<f64> = (0..n).map(|k| if k < 750 { 0.0 } else { 0.1 }).collect();
    let out = gains.track([0.0, 0.0, 0.0], &reference);
    // The CoM starts moving before the step (preview), the ZMP moving against it first.
    assert!(out[700].com[0] > 1e-3, "{:?}", out[700]);
    // The ZMP settles on the new value and the CoM over it.
    let last = out[n - 1];
    assert!((last.zmp - 0.1).abs() < 1e-3, "{last:?}");
    assert!((last.com[0] - 0.1).abs() < 2e-3, "{last:?}");
    // The cart-table ZMP is C x: consistent with the CoM's acceleration.
    let k = 760;
    assert!((out[k].zmp - (out[k].com[0] - 0.8 / 9.82 * out[k].com[2])).abs() < 1e-12);
}

#[test]
fn preview_settings_are_checked() {
    let mut s = settings();
    s.r_jerk = 0.0;
    assert!(PreviewGains::new(&s).is_err());
    s = settings();
    s.dt_s = f64::NAN;
    assert!(PreviewGains::new(&s).is_err());
}

#[test]
fn footsteps_start_with_a_half_step_and_close_side_by_side() {
    let p = DynamicParams::default();
    let steps = footsteps::plan(&p);
    assert_eq!(steps.len(), p.steps);
    let l = p.step_length_m();
    assert!((steps[0].to_x_m - 0.5 * l).abs() < 1e-12);
    assert_eq!(steps[0].side, 0);
    for w in steps.windows(2) {
        assert_ne!(w[0].side, w[1].side);
        assert!((w[1].lift_s - w[0].land_s - p.double_support_s()).abs() < 1e-12);
    }
    let last = steps[steps.len() - 1];
    let before = steps[steps.len() - 2];
    assert!((last.to_x_m - before.to_x_m).abs() < 1e-12, "side by side");
    // The walked distance: a half step, then whole steps, then the closing one.
    assert!((last.to_x_m - (p.steps as f64 - 1.5) * l).abs() < 1e-9);
}

#[test]
fn bad_parameters_are_refused_by_name() {
    let model = RobotModel::thesis();
    for (field, set) in [
        (
            "speed_mps",
            (|p: &mut DynamicParams| p.speed_mps = -1.0) as fn(&mut DynamicParams),
        ),
        ("steps", |p| p.steps = 0),
        ("heel_strike_rad", |p| p.heel_strike_rad = f64::NAN),
        ("strike_speed_mps", |p| p.strike_speed_mps = -0.1),
        ("rate_hz", |p| p.rate_hz = 1e9),
        ("step_time_at_rest_s", |p| p.step_time_at_rest_s = 0.0),
        ("step_time_min_s", |p| p.step_time_min_s = 2.0),
        ("step_time_per_mps_s", |p| {
            p.step_time_per_mps_s = f64::INFINITY
        }),
    ] {
        let mut p = DynamicParams::default();
        set(&mut p);
        match DynamicPlan::new(&model, &p) {
            Err(DynamicError::Param { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}

#[test]
fn the_cadence_law_shortens_the_step_with_speed_down_to_its_floor() {
    let at = |speed_mps: f64, per: f64| {
        DynamicParams {
            speed_mps,
            step_time_per_mps_s: per,
            ..DynamicParams::default()
        }
        .step_time_s()
    };
    // The defaults: 0.85 s less 0.3 s per m/s, at least 0.55 s.
    assert!((at(0.2, 0.3) - 0.79).abs() < 1e-12);
    assert!((at(0.5, 0.3) - 0.70).abs() < 1e-12);
    assert_eq!(at(1.5, 0.3), 0.55);
    // A faster cadence: shorter steps for the same speed, the same floor.
    assert!((at(0.5, 0.6) - 0.55).abs() < 1e-12);
    assert_eq!(at(0.8, 0.6), 0.55);
    assert_eq!(at(0.5, 0.0), 0.85);
    let p = DynamicParams {
        speed_mps: 0.5,
        step_time_per_mps_s: 0.6,
        ..DynamicParams::default()
    };
    assert!((p.step_length_m() - 0.275).abs() < 1e-12);
}

/// A short walk: 6 steps at `speed`.
fn short_walk(speed: f64) -> (RobotModel, DynamicPlan) {
    let model = RobotModel::thesis();
    let p = DynamicParams {
        speed_mps: speed,
        steps: 6,
        ..DynamicParams::default()
    };
    let plan = DynamicPlan::new(&model, &p).unwrap_or_else(|e| panic!("{speed} m/s: {e}"));
    (model, plan)
}

#[test]
fn heel_strike_comes_before_foot_flat_and_toe_off_rolls_about_the_toe() {
    let (_, plan) = short_walk(0.3);
    let s = plan.samples();
    for side in 0..2 {
        let contacts: Vec<Contact> = s.iter().map(|x| x.feet[side].contact).collect();
        // Each swing ends on the heel, then the foot is flat (the first, half step and the
        // closing step set the foot down flat, as a person starting and stopping does); each
        // begins from the toe.
        let steps = plan.steps();
        let (first, closing) = (steps[0], steps[steps.len() - 1]);
        for k in 1..contacts.len() {
            if contacts[k - 1] == Contact::Air && contacts[k] != Contact::Air {
                let t = s[k].time_s;
                let flat = (side == closing.side && t > closing.lift_s)
                    || (side == first.side && t <= first.land_s + 1e-9);
                let expected = if flat { Contact::Flat } else { Contact::Heel };
                assert_eq!(
                    contacts[k], expected,
                    "side {side} lands at {}",
                    s[k].time_s
                );
            }
            if contacts[k - 1] != Contact::Air && contacts[k] == Contact::Air {
                assert_eq!(
                    contacts[k - 1],
                    Contact::Toe,
                    "side {side} lifts at {}",
                    s[k].time_s
                );
            }
        }
        // Rolling about the toe joint: it stays where it stood while the heel rises.
        for w in s.windows(2) {
            let (a, b) = (&w[0].feet[side], &w[1].feet[side]);
            if a.contact == Contact::Toe && b.contact == Contact::Toe {
                assert!((a.pose.translation - b.pose.translation).length() < 1e-12);
                assert!(b.pitch_rad >= a.pitch_rad);
            }
        }
    }
    let strikes = s
        .windows(2)
        .filter(|w| w[0].feet[0].contact == Contact::Air && w[1].feet[0].contact == Contact::Heel)
        .count();
    // The right foot swings in steps 1, 3 and 5; the first sets it down flat.
    assert_eq!(
        strikes, 2,
        "the right foot strikes with its heel twice in six steps"
    );
}

#[test]
fn the_multibody_zmp_stays_in_the_support_polygon_at_0_1_and_0_3_mps() {
    for speed in [0.1, 0.3] {
        let (model, plan) = short_walk(speed);
        let e = plan.evaluate(&model);
        assert!(
            e.cart_tracking_m < 0.002,
            "{speed} m/s: the cart-table ZMP {} m off its reference",
            e.cart_tracking_m
        );
        // With the second stage (the CoM re-planned against the multibody ZMP's error); a
        // single stage leaves it 15.8 mm outside at 0.3 m/s (`--param correction_passes=0`).
        assert!(
            e.zmp_margin_m > 0.005,
            "{speed} m/s: the multibody ZMP {:.1} mm from the edge at {:.2} s",
            1e3 * e.zmp_margin_m,
            e.zmp_margin_at_s
        );
        // The multibody CoM follows the (corrected) plan: the pelvis is placed for it.
        let worst = plan
            .samples()
            .iter()
            .map(|s| (s.com - s.com_plan).truncate().length())
            .fold(0.0, f64::max);
        assert!(worst < 1e-4, "{speed} m/s: the CoM {worst} m off the plan");
    }
}

#[test]
#[ignore = "issue 21, not met: at 0.3 m/s the swing ankle pitch (joint 3) goes 0.055 rad past Table 7.2's limit in the first whole step (the 0.1 rad toe-down that keeps the passive toe off the ground); with ankle_margin_rad = 3 deg the swing keeps it, but the rear foot at its toe off stays within 0.15 deg of the limit and the swing hip pitch within 1.7 deg; at 0.5 m/s the rear leg cannot reach (ankle-hip 0.6802 m of 0.6801 m) at the 0.80 m pelvis"]
fn the_joints_stay_in_their_limits_at_0_3_and_0_5_mps() {
    let model = RobotModel::thesis();
    for speed in [0.3, 0.5] {
        let p = DynamicParams {
            speed_mps: speed,
            ..DynamicParams::default()
        };
        let plan = DynamicPlan::new(&model, &p).unwrap_or_else(|e| panic!("{speed} m/s: {e}"));
        let e = plan.evaluate(&model);
        assert!(
            e.joint_limit_margin_rad > 2f64.to_radians(),
            "{speed} m/s: joint {} {:.3} rad from its limit at {:.2} s",
            e.joint_limit_joint,
            e.joint_limit_margin_rad,
            e.joint_limit_at_s
        );
        assert!(e.zmp_margin_m > 0.0);
    }
}

#[test]
fn the_walk_ends_standing_where_the_steps_say() {
    let (_, plan) = short_walk(0.3);
    let s = plan.samples();
    let last = &s[s.len() - 1];
    let steps = plan.steps();
    let x = steps[steps.len() - 1].to_x_m;
    for f in &last.feet {
        assert_eq!(f.contact, Contact::Flat);
        assert!((f.pose.translation.x - x).abs() < 1e-12);
    }
    // The CoM has come to rest between the feet.
    let v = (s[s.len() - 1].com_plan - s[s.len() - 2].com_plan).length() * plan.params().rate_hz;
    assert!(v < 0.05, "CoM speed at the end {v} m/s");
}

#[test]
fn the_swing_heel_comes_down_at_the_strike_speed_and_lands_where_planned() {
    let model = RobotModel::thesis();
    for v in [0.0, 0.1, 0.3] {
        let p = DynamicParams {
            steps: 6,
            strike_speed_mps: v,
            ..DynamicParams::default()
        };
        let plan = DynamicPlan::new(&model, &p).unwrap();
        let feet = super::swing::FeetPlan::new(&model, &p, plan.steps());
        let at_rest = DynamicParams {
            strike_speed_mps: 0.0,
            ..p.clone()
        };
        let still = super::swing::FeetPlan::new(&model, &at_rest, plan.steps());
        let eps = 1e-5;
        let steps = plan.steps();
        for (k, s) in steps.iter().enumerate() {
            // The first and the closing step set the foot down flat, at rest.
            let flat = k == 0 || k + 1 == steps.len();
            let speed = if flat { 0.0 } else { v };
            let foot = |t: f64| feet.state(t)[s.side];
            let heel_z = |t: f64| feet.heel(&foot(t)).z;
            // At touch-down the heel is on the ground, reached continuously, moving down.
            assert!(heel_z(s.land_s).abs() < 1e-9, "{v}: {}", heel_z(s.land_s));
            let rate = (heel_z(s.land_s - eps) - heel_z(s.land_s - 2.0 * eps)) / eps;
            assert!(
                (rate + speed).abs() < 0.01 * speed + 1e-3,
                "{v} m/s, step {k}: heel rate {rate}"
            );
            // Nothing changes at lift-off: 10 ms into the swing the heel is where the plan
            // that lands at rest has it, to a micrometre (the extra height grows as tau^3).
            let t = s.lift_s + 0.01;
            let apart = feet.heel(&feet.state(t)[s.side]) - still.heel(&still.state(t)[s.side]);
            assert!(apart.length() < 1e-6, "{v} m/s: {apart}");
        }
    }
}

#[test]
fn the_ankle_margin_keeps_the_swinging_ankle_inside_its_limits() {
    let model = RobotModel::thesis();
    let walk = |margin: f64| {
        let p = DynamicParams {
            speed_mps: 0.3,
            steps: 6,
            ankle_margin_rad: margin,
            ..DynamicParams::default()
        };
        DynamicPlan::new(&model, &p).unwrap()
    };
    let margin = 3f64.to_radians();
    let (before, after) = (walk(-1.0), walk(margin));
    let fade = 2.0 * ANKLE_SMOOTHING_S;
    let limit_left = |s: &DynamicSample, side: usize| {
        let j = ANKLE_PITCH[side];
        (s.q[j] - model.lower_rad[j]).min(model.upper_rad[j] - s.q[j])
    };
    // How far each sample is from the ground contacts before and after it [s].
    let in_the_air_for = |samples: &[DynamicSample], k: usize, side: usize| {
        let on_ground = |i: &usize| samples[*i].feet[side].contact != Contact::Air;
        let back = (0..=k)
            .rev()
            .find(on_ground)
            .map_or(f64::INFINITY, |i| samples[k].time_s - samples[i].time_s);
        let ahead = (k..samples.len())
            .find(on_ground)
            .map_or(f64::INFINITY, |i| samples[i].time_s - samples[k].time_s);
        back.min(ahead)
    };
    let mut worst_before = f64::INFINITY;
    let mut largest_step = [0.0f64; 2];
    let mut largest = 0.0f64;
    for side in 0..2 {
        for (k, (b, a)) in before.samples().iter().zip(after.samples()).enumerate() {
            if b.feet[side].contact != Contact::Air {
                // A foot on the ground is where the plan puts it.
                assert_eq!(a.feet[side], b.feet[side], "side {side} at {}", a.time_s);
                continue;
            }
            worst_before = worst_before.min(limit_left(b, side));
            if in_the_air_for(after.samples(), k, side) > fade {
                assert!(
                    limit_left(a, side) > margin - 1e-4,
                    "side {side} at {:.3} s: {:.4} rad from the limit",
                    a.time_s,
                    limit_left(a, side)
                );
            }
            if k > 0 {
                let further = |s: &[DynamicSample], i: usize| s[i].feet[side].pitch_rad;
                let step = (further(after.samples(), k) - further(before.samples(), k))
                    - (further(after.samples(), k - 1) - further(before.samples(), k - 1));
                largest_step[side] = largest_step[side].max(step.abs());
                largest = largest.max(further(after.samples(), k) - further(before.samples(), k));
            }
        }
    }
    // The plan as it was goes past the dorsal limit in the early swing (0.055 rad at 0.3 m/s).
    assert!(worst_before < -0.03, "{worst_before}");
    // The further pitch comes in smoothly: a smooth step over the fade rises at most 1.5 x
    // its height / its time; a jump would put all of it (about 0.09 rad) into one sample.
    let dt = 1.0 / after.params().rate_hz;
    assert!(largest > 0.05, "{largest}");
    let smooth = 1.5 * largest / fade * dt;
    assert!(
        largest_step.iter().all(|&s| s < 1.5 * smooth),
        "{largest_step:?} against {smooth}"
    );
    // Turning the swinging foot about its ankle leaves the multibody ZMP where it was.
    let (zb, za) = (before.evaluate(&model), after.evaluate(&model));
    assert!(
        (za.zmp_margin_m - zb.zmp_margin_m).abs() < 1e-3,
        "{} {}",
        za.zmp_margin_m,
        zb.zmp_margin_m
    );
}
