//! The dysfunctional gait patterns (issue 19): each changes the joints it should and only
//! within its severity's bounds; severity 0 and the healthy pattern are the default gait bit
//! for bit, in the plan and in the closed loop; the antalgic pattern is the healthy plan on a
//! warped clock; the pattern scenarios walk in the closed loop and the CLI's table says so.

use aaubot_core::config::Config;
use aaubot_core::kinematics::KinematicsData;
use aaubot_core::model::RobotModel;
use aaubot_core::sim::state_hash;
use aaubot_core::trajectory::pattern::{self, Dysfunction, Impairment, Side};
use aaubot_core::trajectory::{GaitParams, GaitPlan, SupportPhase};

// Joint indices (0-based, Table 5.3's order).
const R_ANKLE_ROLL: usize = 1;
const R_ANKLE_PITCH: usize = 2;
const R_KNEE: usize = 3;
const R_HIP_PITCH: usize = 4;
const R_HIP_ROLL: usize = 5;
const L_HIP_ROLL: usize = 8;
const L_HIP_PITCH: usize = 9;
const L_KNEE: usize = 10;
const L_ANKLE_PITCH: usize = 11;
const L_ANKLE_ROLL: usize = 12;
const WAIST_ROLL: usize = 16;
const ARMS: [usize; 2] = [17, 18];

/// Sample rate of the plan in these tests [Hz].
const RATE: f64 = 20.0;

/// The joint angles of one cycle at [`RATE`], with each sample's planned phase; samples that
/// break a joint limit are kept (the pattern's effect is what is measured, not its validity).
fn joints(gait: &GaitParams) -> Vec<([f64; 19], SupportPhase)> {
    let plan = GaitPlan::new(&RobotModel::thesis(), gait).unwrap();
    let mut kin = KinematicsData::default();
    let n = (plan.cycle_s() * RATE).round() as usize;
    (0..n)
        .map(|i| {
            let t = i as f64 / RATE;
            let (s, _) = plan.sample_checked(t, -1e9, &mut kin).unwrap();
            let mut q = [0.0; 19];
            for (j, v) in q.iter_mut().enumerate() {
                *v = s.q[j];
            }
            (q, s.phase)
        })
        .collect()
}

fn with(d: Dysfunction, side: Side, severity: f64) -> GaitParams {
    GaitParams {
        pattern: vec![Impairment {
            dysfunction: d,
            side,
            severity,
        }],
        ..GaitParams::default()
    }
}

/// Largest |difference| of joint `j` from the healthy gait, over the samples `keep` selects.
fn max_change(
    healthy: &[([f64; 19], SupportPhase)],
    other: &[([f64; 19], SupportPhase)],
    j: usize,
    keep: impl Fn(SupportPhase) -> bool,
) -> f64 {
    healthy
        .iter()
        .zip(other)
        .filter(|(h, _)| keep(h.1))
        .map(|(h, o)| (h.0[j] - o.0[j]).abs())
        .fold(0.0, f64::max)
}

fn deg(rad: f64) -> f64 {
    rad.to_degrees()
}

/// Largest |angle| of joint `j` over the samples `keep` selects.
fn peak(
    samples: &[([f64; 19], SupportPhase)],
    j: usize,
    keep: impl Fn(SupportPhase) -> bool,
) -> f64 {
    samples
        .iter()
        .filter(|s| keep(s.1))
        .map(|s| s.0[j].abs())
        .fold(0.0, f64::max)
}

/// The right foot swings in SSP-L (the left foot stands), the left in SSP-R.
fn right_swings(p: SupportPhase) -> bool {
    p == SupportPhase::LeftSupport
}
fn left_swings(p: SupportPhase) -> bool {
    p == SupportPhase::RightSupport
}
fn any(_: SupportPhase) -> bool {
    true
}

#[test]
fn severity_zero_of_every_pattern_is_the_healthy_plan_bit_for_bit() {
    let healthy = joints(&GaitParams::default());
    for d in Dysfunction::ALL {
        for side in [Side::Right, Side::Left] {
            let zero = joints(&with(d, side, 0.0));
            for (k, (h, z)) in healthy.iter().zip(&zero).enumerate() {
                for j in 0..19 {
                    assert_eq!(
                        h.0[j].to_bits(),
                        z.0[j].to_bits(),
                        "{}:{}:0 changed joint {j} at sample {k}",
                        d.name(),
                        side.name()
                    );
                }
            }
        }
    }
}

#[test]
fn no_pattern_moves_the_arms() {
    let healthy = joints(&GaitParams::default());
    for d in Dysfunction::ALL {
        let p = joints(&with(d, Side::Right, 1.0));
        for j in ARMS {
            // The antalgic warp moves the arms' phase with the clock; the rest leave them.
            if d != Dysfunction::Antalgic {
                assert!(max_change(&healthy, &p, j, any) < 1e-12, "{}", d.name());
            }
        }
    }
}

#[test]
fn stiff_knee_caps_the_swing_knee_and_leaves_the_other_swing_alone() {
    let healthy = joints(&GaitParams::default());
    // The knee at mid swing (the middle sample of the right swing) flexes less the more
    // severe; no sample of the swing flexes more than the healthy swing's most.
    let mid_swing = |p: &[([f64; 19], SupportPhase)]| {
        let swing: Vec<f64> = p
            .iter()
            .filter(|x| right_swings(x.1))
            .map(|x| x.0[R_KNEE].abs())
            .collect();
        swing[swing.len() / 2]
    };
    let flexion = mid_swing(&healthy);
    let healthy_peak = peak(&healthy, R_KNEE, right_swings);
    let mut previous = flexion;
    for s in [0.25, 0.5, 1.0] {
        let p = joints(&with(Dysfunction::StiffKnee, Side::Right, s));
        let capped = mid_swing(&p);
        assert!(
            capped < previous - 1e-3,
            "severity {s}: {capped} vs {previous}"
        );
        assert!(peak(&p, R_KNEE, right_swings) <= healthy_peak + 1e-12);
        previous = capped;
        // The hike (4 deg x severity) turns the pelvis about the stance hip: the stance hip's
        // roll takes it all, the waist roll keeps the torso upright, and the rest of the
        // stance leg does not move.
        let hike = s * 4f64.to_radians();
        let stance_roll = max_change(&healthy, &p, L_HIP_ROLL, right_swings);
        assert!(
            (stance_roll - hike).abs() < 0.02 * hike,
            "severity {s}: {}",
            deg(stance_roll)
        );
        let waist = max_change(&healthy, &p, WAIST_ROLL, right_swings);
        assert!(
            (waist - hike).abs() < 0.02 * hike,
            "severity {s}: {}",
            deg(waist)
        );
        for j in [L_HIP_PITCH, L_KNEE, L_ANKLE_PITCH, L_ANKLE_ROLL] {
            assert!(max_change(&healthy, &p, j, any) < 1e-6, "stance joint {j}");
        }
        // Outside the right swing nothing changes: the left swing and both double supports.
        for j in 0..19 {
            assert!(
                max_change(&healthy, &p, j, |ph| !right_swings(ph)) < 1e-9,
                "joint {j}"
            );
        }
    }
    assert!(
        deg(flexion - previous) > 10.0,
        "the cap is {} deg",
        deg(flexion - previous)
    );
}

#[test]
fn drop_foot_points_the_swing_toe_down_within_its_severity() {
    let healthy = joints(&GaitParams::default());
    for s in [0.25, 0.5, 1.0] {
        let p = joints(&with(Dysfunction::DropFoot, Side::Left, s));
        // The left ankle pitches by the drop (up to 20 deg x severity) in the left swing.
        let drop = max_change(&healthy, &p, L_ANKLE_PITCH, left_swings);
        assert!(
            drop > 0.8 * s * 20f64.to_radians() && drop < 1.3 * s * 20f64.to_radians(),
            "severity {s}: {} deg",
            deg(drop)
        );
        // The hip hike (up to 4 deg) shows in the hip roll; the ankle roll follows the pelvis.
        let hike = max_change(&healthy, &p, L_HIP_ROLL, left_swings);
        assert!(hike > 0.5 * s * 4f64.to_radians() && hike < 1.5 * s * 4f64.to_radians());
        for j in 0..19 {
            assert!(
                max_change(&healthy, &p, j, |ph| !left_swings(ph)) < 1e-9,
                "joint {j}"
            );
        }
        // The right ankle pitch is not touched: the swing foot is the left.
        assert!(max_change(&healthy, &p, R_ANKLE_PITCH, any) < 1e-9);
    }
}

#[test]
fn trendelenburg_drops_the_pelvis_and_leans_the_torso_in_stance_on_the_weak_side() {
    let healthy = joints(&GaitParams::default());
    for s in [0.25, 0.5, 1.0] {
        let p = joints(&with(Dysfunction::Trendelenburg, Side::Right, s));
        // In right stance the torso leans 8 deg x severity to the right and the pelvis drops
        // 6 deg x severity on the left: the waist roll joint between them turns by both.
        let waist = max_change(&healthy, &p, WAIST_ROLL, left_swings);
        assert!(
            (deg(waist) - 14.0 * s).abs() < 0.02 * 14.0 * s,
            "{}",
            deg(waist)
        );
        // The drop turns about the stance hip, whose roll takes it exactly.
        let drop = max_change(&healthy, &p, R_HIP_ROLL, left_swings);
        assert!(
            (deg(drop) - 6.0 * s).abs() < 0.02 * 6.0 * s,
            "{}",
            deg(drop)
        );
        for j in [R_ANKLE_ROLL, R_ANKLE_PITCH, R_KNEE, R_HIP_PITCH] {
            assert!(max_change(&healthy, &p, j, any) < 1e-6, "stance joint {j}");
        }
        for j in 0..19 {
            assert!(
                max_change(&healthy, &p, j, |ph| !left_swings(ph)) < 1e-9,
                "joint {j}"
            );
        }
    }
}

#[test]
fn antalgic_is_the_healthy_plan_on_a_clock_that_shortens_the_painful_stance() {
    let model = RobotModel::thesis();
    let healthy = GaitPlan::new(&model, &GaitParams::default()).unwrap();
    for s in [0.25, 0.5, 1.0] {
        let gait = with(Dysfunction::Antalgic, Side::Right, s);
        let plan = GaitPlan::new(&model, &gait).unwrap();
        assert_eq!(plan.cycle_s(), healthy.cycle_s());
        let (mut a, mut b) = (KinematicsData::default(), KinematicsData::default());
        // The right single stance (SSP-R) lasts (1 - 0.4 s) of the healthy one, SSP-L the rest.
        let dt = 0.01;
        let n = (plan.cycle_s() / dt).round() as usize;
        let count =
            |p: &GaitPlan, phase| (0..n).filter(|&i| p.phase(i as f64 * dt) == phase).count();
        let (ssp_r, ssp_l) = (
            count(&plan, SupportPhase::RightSupport) as f64,
            count(&plan, SupportPhase::LeftSupport) as f64,
        );
        let healthy_ssp = count(&healthy, SupportPhase::RightSupport) as f64;
        assert!(
            (ssp_r / healthy_ssp - (1.0 - 0.4 * s)).abs() < 0.01,
            "{ssp_r}"
        );
        assert!(
            (ssp_l / healthy_ssp - (1.0 + 0.4 * s)).abs() < 0.01,
            "{ssp_l}"
        );
        for i in 0..n {
            let t = i as f64 * dt;
            let (x, _) = plan.sample_checked(t, -1e9, &mut a).unwrap();
            let (y, _) = healthy
                .sample_checked(plan.plan_time(t), -1e9, &mut b)
                .unwrap();
            for j in 0..19 {
                assert_eq!(x.q[j].to_bits(), y.q[j].to_bits(), "t {t} joint {j}");
            }
        }
    }
}

#[test]
fn leg_length_keeps_one_knee_flexed_and_crouch_both() {
    let healthy = joints(&GaitParams::default());
    let mut previous = [0.0; 2];
    for s in [0.25, 0.5, 1.0] {
        let p = joints(&with(Dysfunction::LegLength, Side::Right, s));
        // The right knee more flexed in its stance (the left foot swinging), by more than the
        // left knee; the obliquity (4 deg) shows at both hip rolls in every phase.
        let r = max_change(&healthy, &p, R_KNEE, left_swings);
        assert!(r > previous[0], "severity {s}");
        previous[0] = r;
        for ph in [
            SupportPhase::DoubleSupport,
            SupportPhase::LeftSupport,
            SupportPhase::RightSupport,
        ] {
            let roll = max_change(&healthy, &p, R_HIP_ROLL, |x| x == ph);
            assert!(roll > 0.5 * s * 4f64.to_radians(), "{ph:?}");
        }
        let c = joints(&with(Dysfunction::Crouch, Side::Right, s));
        // Crouch: both knees and hips flexed more in their stance, symmetric whichever side.
        let (rk, lk) = (
            max_change(&healthy, &c, R_KNEE, left_swings),
            max_change(&healthy, &c, L_KNEE, right_swings),
        );
        assert!(
            rk > previous[1] && deg(rk) > 5.0 * s,
            "severity {s}: {}",
            deg(rk)
        );
        assert!((rk - lk).abs() < 0.1 * rk, "{} vs {}", deg(rk), deg(lk));
        previous[1] = rk;
        assert!(max_change(&healthy, &c, R_HIP_PITCH, left_swings) > 0.0);
        assert!(max_change(&healthy, &c, L_HIP_PITCH, right_swings) > 0.0);
        // Crouch is in the sagittal plane: the rolls move only by the little the tilted pelvis
        // and trunk change the lateral geometry (under 3 deg), the arms not at all.
        for j in [
            R_ANKLE_ROLL,
            L_ANKLE_ROLL,
            R_HIP_ROLL,
            L_HIP_ROLL,
            WAIST_ROLL,
        ] {
            assert!(
                max_change(&healthy, &c, j, any) < 3f64.to_radians(),
                "roll joint {j}"
            );
        }
    }
}

#[test]
fn the_healthy_pattern_is_the_default_configuration_and_closed_loop() {
    let default = Config::default();
    let healthy = default.set("gait.pattern", "healthy").unwrap();
    assert_eq!(healthy.gait, default.gait);
    assert!(healthy == default);
    // Set and cleared again: the same gait, bit for bit.
    let limped = default.set("gait.pattern", "stiff-knee:right:0.5").unwrap();
    assert!(limped != default);
    assert_eq!(limped.get("gait.pattern").unwrap(), "stiff-knee:right:0.5");
    let cleared = limped.set("gait.pattern", "").unwrap();
    assert_eq!(cleared.gait, default.gait);
    // The pattern scenario at severity 0 walks exactly as the ideal scenario does.
    let zero = default
        .set("scenario", "pattern:stiff-knee:right:0")
        .unwrap();
    let hash = |c: &Config| {
        let mut run = c.closed_loop().unwrap();
        run.run(8.0, &mut |_| {});
        state_hash(run.state())
    };
    assert_eq!(
        hash(&zero),
        hash(&default.set("scenario", "ideal").unwrap())
    );
}

#[test]
fn pattern_text_errors_name_what_is_wrong() {
    let c = Config::default();
    for (text, needle) in [
        ("limp:right:0.5", "unknown"),
        ("crouch:up:0.5", "right or left"),
        ("crouch:right:2", "within 0..1"),
        ("crouch:right:x", "a number"),
        ("crouch", "NAME:SIDE:SEVERITY"),
    ] {
        let e = c.set("gait.pattern", text).unwrap_err();
        assert_eq!(e.key, "gait.pattern", "{text}");
        assert!(e.message.contains(needle), "{text}: {}", e.message);
        let e = c.set("scenario", &format!("pattern:{text}")).unwrap_err();
        assert_eq!(e.key, "scenario");
        assert!(e.message.contains(needle), "{text}: {}", e.message);
    }
    assert_eq!(
        c.set("gait.pattern", "crouch:right:2").unwrap_err().key,
        "gait.pattern"
    );
    // Parsed and printed, the text comes back.
    let p = pattern::parse("trendelenburg:left:0.3+antalgic:right:0.6").unwrap();
    assert_eq!(
        pattern::to_text(&p),
        "trendelenburg:left:0.3+antalgic:right:0.6"
    );
}

#[test]
fn stiff_knee_and_trendelenburg_walk_in_the_closed_loop_over_seeds() {
    for scenario in [
        "pattern:stiff-knee:right:0.5",
        "pattern:trendelenburg:left:0.5",
    ] {
        let base = Config::default().set("scenario", scenario).unwrap();
        for seed in [1, 2] {
            let mut settings = base.loop_settings();
            settings.sensors.seed = seed;
            let spec = aaubot_core::sim::scenario(scenario).unwrap();
            let mut run = aaubot_core::sim::ClosedLoop::new(&base.model, spec, &settings).unwrap();
            let cycle = run.plan().cycle_s();
            run.run(cycle, &mut |_| {});
            let r = run.report(0.0);
            assert!(r.completed, "{scenario} seed {seed}: {:?}", r.fell);
            assert_eq!(r.gait_pattern, scenario.trim_start_matches("pattern:"));
        }
    }
}

/// The planned phase changes of one cycle: (time, foot, is a strike) from the plan's phases.
fn planned_changes(plan: &GaitPlan, rate: f64) -> Vec<(f64, usize, bool)> {
    let n = (plan.cycle_s() * rate).round() as usize;
    let mut out = Vec::new();
    for i in 1..=n {
        let (a, b) = (
            plan.phase((i - 1) as f64 / rate),
            plan.phase(i as f64 / rate),
        );
        let t = i as f64 / rate;
        match (a, b) {
            (SupportPhase::DoubleSupport, SupportPhase::LeftSupport) => out.push((t, 0, false)),
            (SupportPhase::LeftSupport, SupportPhase::DoubleSupport) => out.push((t, 0, true)),
            (SupportPhase::DoubleSupport, SupportPhase::RightSupport) => out.push((t, 1, false)),
            (SupportPhase::RightSupport, SupportPhase::DoubleSupport) => out.push((t, 1, true)),
            _ => {}
        }
    }
    out
}

#[test]
fn gait_events_from_the_foot_forces_match_the_planned_phase_changes() {
    use aaubot_core::sim::gait_events::{EventKind, EventSettings, detect};
    for scenario in [
        "ideal",
        "pattern:stiff-knee:right:0.5",
        "pattern:antalgic:left:0.5",
    ] {
        let base = Config::default().set("scenario", scenario).unwrap();
        for seed in [1, 3] {
            let mut settings = base.loop_settings();
            settings.sensors.seed = seed;
            let spec = aaubot_core::sim::scenario(scenario).unwrap();
            let mut run = aaubot_core::sim::ClosedLoop::new(&base.model, spec, &settings).unwrap();
            let cycle = run.plan().cycle_s();
            // Two seconds past the cycle, so the last strike (planned at its end) is seen held.
            run.run(cycle + 2.0, &mut |_| {});
            let forces: Vec<(f64, [f64; 2])> = run
                .telemetry
                .iter()
                .map(|s| (s.time_s, s.foot_force_n))
                .collect();
            let weight = base.model.total_mass_kg * base.model.params().gravity_mps2;
            let events = detect(&forces, weight, &EventSettings::default());
            let planned = planned_changes(run.plan(), 250.0);
            // One off and one strike per foot, in the planned order: R off, R strike, L off,
            // L strike; each nearer its own planned change than any other (half a double
            // support, 3 s, is where the next change could start to compete).
            assert_eq!(
                events.len(),
                planned.len(),
                "{scenario} seed {seed}: {events:?}"
            );
            let half_dsp = 0.5 * base.gait.dsp_s();
            for (e, (t, foot, strike)) in events.iter().zip(&planned) {
                assert_eq!(e.foot, *foot, "{scenario} seed {seed}: {events:?}");
                assert_eq!(
                    e.kind == EventKind::FootStrike,
                    *strike,
                    "{scenario}: {e:?}"
                );
                let offset = e.time_s - t;
                println!(
                    "{scenario} seed {seed}: {} {:?} {offset:+.3} s from the plan",
                    e.context(),
                    e.kind
                );
                assert!(
                    offset.abs() < half_dsp,
                    "{scenario} seed {seed}: {e:?} vs {t}"
                );
            }
        }
    }
}
