//! `aaubot dynamic` (issue 21): the dynamic gait's plan, its check, its figures and frames,
//! the speed search, and bad arguments refused by name.

use aaubot_tests::{aaubot, in_halves, scratch_dir};
use serde_json::Value;

fn png_width(path: &std::path::Path) -> u32 {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    reader.info().width
}

#[test]
fn a_six_step_plan_with_its_figures_and_frames() {
    let dir = scratch_dir("dynamic-plan");
    let out = dir.to_string_lossy().into_owned();
    let (code, stdout, err) = aaubot(&["dynamic", "--steps", "6", "--json", "--out", &out]);
    assert_eq!(code, 0, "{err}");
    let s: Value = serde_json::from_str(&stdout).unwrap();
    // Six steps: the first (half) and the closing step set the foot down flat, the other
    // four strike with the heel; every step begins with a toe off.
    assert_eq!(s["steps"], 6);
    assert_eq!(s["heel_strikes"], 4, "{s}");
    assert_eq!(s["toe_offs"], 6, "{s}");
    let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
    assert!((f("speed_mps") - 0.2).abs() < 1e-12);
    assert!((f("step_length_m") - f("speed_mps") * f("step_time_s")).abs() < 1e-12);
    // A half step, four whole ones, the closing one: 4.5 step lengths.
    assert!(
        (f("distance_m") - 4.5 * f("step_length_m")).abs() < 1e-9,
        "{s}"
    );
    assert!(f("zmp_margin_m") > 0.005, "{s}");
    assert!(f("cart_tracking_m") < 0.002, "{s}");
    let holds = f("zmp_margin_m") > 0.0 && f("joint_limit_margin_rad") >= 2f64.to_radians();
    assert_eq!(s["holds"], holds, "the verdict follows the margins: {s}");
    assert_eq!(png_width(&dir.join("zmp.png")), 1200);
    assert_eq!(png_width(&dir.join("timeline.png")), 1200);
    assert_eq!(png_width(&dir.join("frames.png")), 4 * 320);
    let saved: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap();
    assert_eq!(saved["heel_strikes"], s["heel_strikes"]);
}

#[test]
fn the_speed_search_brackets_its_answer() {
    let (code, stdout, err) = aaubot(&[
        "dynamic",
        "--search",
        "--steps",
        "4",
        "--limit-margin-deg",
        "0",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let r: Value = serde_json::from_str(&stdout).unwrap();
    let tried = r["tried"].as_array().unwrap();
    let holding: Vec<f64> = tried
        .iter()
        .filter(|t| t["holds"] == true)
        .map(|t| t["speed_mps"].as_f64().unwrap())
        .collect();
    match r["fastest_holding_mps"].as_f64() {
        Some(v) => {
            // The answer is the fastest speed tried that holds, and a faster one failed.
            assert!(holding.iter().all(|h| *h <= v + 1e-12), "{r}");
            assert!(
                tried
                    .iter()
                    .any(|t| t["holds"] == false && t["speed_mps"].as_f64().unwrap() > v)
            );
        }
        None => assert!(holding.is_empty(), "{r}"),
    }
    // Every failure says why: the IK's refusal, or its margins.
    for t in tried.iter().filter(|t| t["holds"] == false) {
        assert!(
            t.get("why").is_some() || t.get("zmp_margin_m").is_some(),
            "{t}"
        );
    }
}

#[test]
fn bad_arguments_are_refused_by_name() {
    for (args, says) in [
        (vec!["dynamic", "--param", "nope=1"], "the fields: "),
        (vec!["dynamic", "--set", "dynamic.nope=1"], "dynamic.nope"),
        (vec!["dynamic", "--param", "speed_mps=fast"], "not a number"),
        (vec!["dynamic", "--param", "steps"], "FIELD=VALUE"),
        (vec!["dynamic", "--speed", "5"], "--speed"),
        (vec!["dynamic", "--steps", "1"], "--steps"),
        (
            vec!["run", "--scenario", "dynamic", "--speed", "fast"],
            "--speed",
        ),
        (vec!["run", "--speed", "0.3"], "--scenario dynamic"),
        (
            vec!["dynamic", "--param", "heel_strike_rad=2"],
            "heel_strike_rad",
        ),
    ] {
        let (code, _, err) = aaubot(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

/// `aaubot dynamic` reads the configuration every front reads: `--set dynamic.FIELD=V`,
/// `--param FIELD=V` (the same assignment) and a preset's `dynamic` section plan the same walk,
/// and a different one from the defaults.
#[test]
fn the_plan_takes_its_parameters_from_the_shared_configuration() {
    let dir = scratch_dir("dynamic-config");
    let preset = dir.join("preset.json");
    std::fs::write(&preset, r#"{"dynamic": {"swing_height_m": 0.05}}"#).unwrap();
    let preset = preset.to_string_lossy().into_owned();
    let plan = |extra: &[&str]| {
        let mut args = vec!["dynamic", "--steps", "4", "--json"];
        args.extend_from_slice(extra);
        let (code, stdout, err) = aaubot(&args);
        assert_eq!(code, 0, "{args:?}: {err}");
        let mut s: Value = serde_json::from_str(&stdout).unwrap();
        s.as_object_mut().unwrap().remove("plan_wall_s");
        s
    };
    let by_set = plan(&["--set", "dynamic.swing_height_m=0.05"]);
    assert_eq!(by_set, plan(&["--param", "swing_height_m=0.05"]));
    assert_eq!(by_set, plan(&["--preset", &preset]));
    assert_ne!(by_set, plan(&[]), "the swing height changes the plan");
    // --speed wins over the configuration's speed, as documented.
    let fast = plan(&["--set", "dynamic.speed_mps=0.25", "--speed", "0.15"]);
    assert!(
        (fast["speed_mps"].as_f64().unwrap() - 0.15).abs() < 1e-12,
        "{fast}"
    );
}

#[test]
fn a_faster_cadence_gives_half_a_metre_per_second_a_plan() {
    // At the default cadence 0.5 m/s asks 0.35 m steps, which the rear leg cannot reach at
    // the 0.80 m pelvis; 0.8 s shorter per m/s and a 0.45 s floor make them 0.225 m in
    // 0.45 s, and the plan holds its multibody ZMP 8.6 mm inside (the joints not: 0.060 rad
    // past Table 7.2's limit, 0.023-0.055 at 0.2-0.3 m/s; docs/dynamic.md).
    let (code, _, err) = aaubot(&["dynamic", "--speed", "0.5", "--json"]);
    assert_ne!(code, 0);
    assert!(err.contains("cannot reach"), "{err}");
    let (code, stdout, err) = aaubot(&[
        "dynamic",
        "--speed",
        "0.5",
        "--json",
        "--set",
        "dynamic.step_time_per_mps_s=0.8",
        "--set",
        "dynamic.step_time_min_s=0.45",
    ]);
    assert_eq!(code, 0, "{err}");
    let s: Value = serde_json::from_str(&stdout).unwrap();
    let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
    assert_eq!(s["steps"], 20);
    assert!((f("step_time_s") - 0.45).abs() < 1e-12, "{s}");
    assert!((f("step_length_m") - 0.225).abs() < 1e-12, "{s}");
    assert!(f("zmp_margin_m") > 0.004, "{s}");
    let (code, _, err) = aaubot(&["dynamic", "--set", "dynamic.step_time_min_s=0.9"]);
    assert_ne!(code, 0);
    assert!(err.contains("step_time_min_s"), "{err}");
}

/// The `dynamic` scenario in closed loop (issue 21): the default walk (0.2 m/s, 20 steps)
/// from standing to standing without a fall, the pelvis as far on as planned, at seed 1 and
/// 250 Hz (over seeds 1-10 and 250/400/500 Hz: docs/dynamic.md), and the stabiliser in the
/// waist loop's place.
#[test]
fn the_dynamic_walk_walks_in_closed_loop() {
    use aaubot_core::model::RobotModel;
    use aaubot_core::sim::{ClosedLoop, LoopSettings, scenario};
    use aaubot_core::trajectory::dynamic::swing::Contact;
    let model = RobotModel::thesis();
    let settings = LoopSettings::default();
    let mut run = ClosedLoop::new(&model, scenario("dynamic").unwrap(), &settings).unwrap();
    let span = run.cycle_s();
    assert!(!run.track().repeats());
    run.run(span + 2.0, &mut |_| {});
    assert!(run.fell().is_none(), "fell: {:?}", run.fell());
    let plan =
        aaubot_core::trajectory::dynamic::DynamicPlan::new(&model, &settings.dynamic).unwrap();
    let last = plan.samples().last().unwrap();
    let planned = last.pelvis.translation.x - plan.samples()[0].pelvis.translation.x;
    let report = run.report(0.0);
    assert!(
        (report.pelvis_advance_m - planned).abs() < 0.05 * planned,
        "advanced {:.3} m of {planned:.3} m",
        report.pelvis_advance_m
    );
    assert!(report.max_compensation_deg.iter().all(|c| *c == 0.0));
    // The contact as planned (the rule for a walk that does not repeat: every single support's
    // middle on its stance foot alone, both feet carrying at some instant of every double
    // support), so the robustness matrix's `pass`.
    assert!(report.completed, "contact off plan");
    // Every planned step completed, at the plan's cadence and length: the mean time between
    // the landings against the plan's touch-downs, the pelvis's advance per step against the
    // landing feet's (both over the walk's 19 intervals, the half step and the closing one in
    // them).
    let steps = plan.steps();
    assert_eq!(report.steps, steps.len());
    let intervals = (steps.len() - 1) as f64;
    let planned_time = (steps[steps.len() - 1].land_s - steps[0].land_s) / intervals;
    let planned_length = (steps[steps.len() - 1].to_x_m - steps[0].to_x_m) / intervals;
    assert!(
        (report.mean_step_time_s - planned_time).abs() < 0.02,
        "{} s per step against {planned_time} s",
        report.mean_step_time_s
    );
    assert!(
        (report.mean_step_length_m - planned_length).abs() < 0.1 * planned_length,
        "{} m per step against {planned_length} m",
        report.mean_step_length_m
    );
    // A dynamic walk: the GCoM outside the support polygon for much of the walk (0.46-0.59 of
    // it over seeds 1-10 x 250/400/500 Hz), the ZMP inside it, on its edge only while a foot
    // turns about its heel or toe alone.
    assert!(
        (0.2..0.8).contains(&report.gcom_outside_support_fraction),
        "{}",
        report.gcom_outside_support_fraction
    );
    // In single support the ZMP is at most half a sole's 0.12 m width inside; over seeds 1-10 x
    // 250/400/500 Hz the 0.2 m/s walk spent 0.02-0.16 s on an edge (the rear foot's toe alone
    // before the front foot lands) and at most 16 ms with both feet in the air, against
    // 0.6-2.7 s and 10-84 ms at 0.3 m/s (docs/dynamic.md).
    assert!(
        report.min_zmp_margin_m > 0.0 && report.min_zmp_margin_m < 0.06,
        "{}",
        report.min_zmp_margin_m
    );
    assert!(
        report.zmp_on_edge_seconds < 0.3 && report.flight_seconds < 0.03,
        "{} s on an edge, {} s in the air",
        report.zmp_on_edge_seconds,
        report.flight_seconds
    );
    // Every one of the 20 steps lands (a foot touching down twice in a step counts twice).
    assert!(report.landings >= 20, "{} landings", report.landings);
    assert!(report.cost_of_transport > 0.0 && report.cost_of_transport.is_finite());
    assert!((report.mean_speed_mps * report.seconds - report.pelvis_advance_m).abs() < 1e-9);
    // Heel strike and toe off in the plant's contact forces (`sim::foot_roll`), against the
    // plan's: every foot leaves rolling on its toe; of the 18 heel strikes planned (the first
    // and the closing step land flat) 8-17 land heel first, then flat (seeds 1-3 x 250/400/500
    // Hz; here 13), the others flat because the heel arrives a few mm late (docs/dynamic.md).
    let planned = |from: Contact, to: Contact| {
        (0..2)
            .map(|f| {
                plan.samples()
                    .windows(2)
                    .filter(|w| w[0].feet[f].contact == from && w[1].feet[f].contact == to)
                    .count()
            })
            .sum::<usize>()
    };
    let (strikes, offs) = (
        planned(Contact::Air, Contact::Heel),
        planned(Contact::Toe, Contact::Air),
    );
    assert_eq!((strikes, offs), (18, 20));
    assert_eq!(report.lift_offs, report.landings);
    assert!(
        report.toe_offs >= offs - 2,
        "{} toe offs of {offs}",
        report.toe_offs
    );
    assert!(
        (8..=strikes).contains(&report.heel_strikes),
        "{} heel strikes of {strikes}",
        report.heel_strikes
    );
    // Both feet took their turns: single support on each side for seconds.
    assert!(
        report.phase_seconds.left_support > 3.0,
        "{:?}",
        report.phase_seconds
    );
    assert!(
        report.phase_seconds.right_support > 3.0,
        "{:?}",
        report.phase_seconds
    );
}

#[test]
fn run_speed_is_the_dynamic_speed_setting() {
    let hash = |extra: &[&str]| {
        let mut args = vec!["run", "--scenario", "dynamic", "--seconds", "4", "--hash"];
        args.extend_from_slice(extra);
        let (code, out, err) = aaubot(&args);
        assert_eq!(code, 0, "{err}");
        out.lines()
            .find(|l| l.contains("hash"))
            .unwrap_or_else(|| panic!("no hash in {out}"))
            .to_string()
    };
    let by_flag = hash(&["--speed", "0.1"]);
    assert_eq!(by_flag, hash(&["--set", "dynamic.speed_mps=0.1"]));
    assert_ne!(by_flag, hash(&[]));
}

/// Pushes on the dynamic walk (issue 21, with the Control issue's push test): `aaubot push
/// --walk dynamic` (seed 1, 250 Hz) measured the smallest threshold sideways to the right in
/// double support, 10.0 N s, and 20.6 N s forward in double support (docs/dynamic.md). Bounds:
/// 20 % below the smallest survives to the end standing, three times the forward one fells it
/// after the push.
#[test]
fn the_dynamic_walk_survives_pushes_below_its_measured_thresholds_and_not_far_above() {
    use aaubot_core::model::RobotModel;
    use aaubot_core::sim::{ClosedLoop, LoopSettings, scenario};
    let with = |name: &str, size: f64| {
        let mut spec = *scenario(name).unwrap();
        spec.task = spec.task.on_the_dynamic_walk().with_push_impulse(size);
        let model = RobotModel::thesis();
        let mut run = ClosedLoop::new(&model, &spec, &LoopSettings::default()).unwrap();
        let seconds = run.walk_seconds(1);
        run.run(seconds, &mut |_| {});
        (run.fell().map(str::to_string), run.report(0.0))
    };
    let (soft, hard) = std::thread::scope(|s| {
        let a = s.spawn(|| with("push-minus-y-dsp", 8.0));
        let b = s.spawn(|| with("push-x-dsp", 62.0));
        (a.join().unwrap(), b.join().unwrap())
    });
    assert!(soft.0.is_none(), "8 N s to the right fell it: {:?}", soft.0);
    assert!(soft.1.pelvis_advance_m > 2.5, "{}", soft.1.pelvis_advance_m);
    let fall = hard
        .0
        .expect("62 N s forward should fell the walking robot");
    // It falls after the push, which comes in the fifth step (about 7 s in at 0.2 m/s).
    let at: f64 = fall
        .rsplit("t = ")
        .next()
        .unwrap()
        .trim_end_matches(" s")
        .parse()
        .unwrap();
    assert!((6.0..12.0).contains(&at), "{fall}");
}

#[test]
fn aaubot_push_names_a_bad_walk_and_reports_the_dynamic_one() {
    let (code, _, err) = aaubot(&["push", "--walk", "sideways"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--walk") && err.contains("sideways"), "{err}");
    // One bisection step of one push: the 30 N s end fells it (this push's threshold is
    // 14.4-17.5 N s over seeds 1-3 and 250 / 500 Hz, docs/dynamic.md), then the middle,
    // 15 N s, decides which half is reported. Seed 1's threshold moved from 17.5 to 14.4 N s
    // when the UKF's covariance was mapped (the same filter to rounding), so the test checks
    // the bisection, not on which side of 15 N s a threshold lies.
    let (code, out, err) = aaubot(&[
        "push",
        "--walk",
        "dynamic",
        "--scenarios",
        "push-y-ssp",
        "--max",
        "30",
        "--steps",
        "1",
        "--json",
        "-",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let p = &v[0];
    assert_eq!(p["scenario"], "push-y-ssp");
    let (fell, survived) = (
        p["fell_ns"].as_f64().unwrap(),
        p["survived_ns"].as_f64().unwrap(),
    );
    assert!(
        [(30.0, 15.0), (15.0, 0.0)].contains(&(fell, survived)),
        "one step from 30 N s: {p}"
    );
    // In the middle of the fifth step's single support.
    let at = p["at_s"].as_f64().unwrap();
    assert!((5.0..10.0).contains(&at), "{p}");
    assert!(p["fall"].as_str().unwrap().contains("tilted"), "{p}");
    assert!(err.contains("push 1/1"), "{err}");
}

/// The closed-loop speed search (issue 21): `aaubot dynamic --search --closed-loop` over seeds
/// 1-3 at 250 Hz finds 0.3000 m/s (0.3063 does not; docs/dynamic.md). Here a short search:
/// 0.3 m/s walks for seed 1, 0.35 and 0.325 m/s have no plan (the rear leg cannot reach), so
/// the answer is 0.3 and the first failure 0.325.
#[test]
fn the_closed_loop_speed_search_finds_the_last_speed_that_walks() {
    use aaubot_native::walk_search::{WalkSearch, fastest_walking};
    let config = aaubot_core::config::Config::default();
    let spec = WalkSearch {
        seeds: vec![1],
        scan_from_mps: 0.3,
        scan_step_mps: 0.05,
        scan_to_mps: 0.4,
        bisections: 1,
        ..WalkSearch::default()
    };
    let mut progress = Vec::new();
    let r = fastest_walking(&config, &spec, &mut progress);
    assert_eq!(r.fastest_walking_mps, Some(0.3));
    assert_eq!(r.slowest_failing_mps, Some(0.325));
    let speeds: Vec<f64> = r.tried.iter().map(|t| t.speed_mps).collect();
    assert_eq!(speeds, [0.3, 0.35, 0.325]);
    let walked = &r.tried[0];
    assert!(walked.walks && walked.failures.is_empty(), "{walked:?}");
    assert!(walked.landings >= 20 && walked.toe_offs >= 18, "{walked:?}");
    // At 0.3 m/s the walk completes its 20 steps but is at the edge of its support: over seeds
    // 1-10 x 250/400/500 Hz every walk had a flight and 0.6-2.7 s with its ZMP on an edge
    // (docs/dynamic.md), against flights in 12 of 30 walks (16 ms at most) and 0.02-0.16 s on
    // an edge at 0.2 m/s.
    assert_eq!(walked.least_steps, Some(20), "{walked:?}");
    assert_eq!(walked.walks_with_flight, 1, "{walked:?}");
    assert!(
        walked.median_zmp_on_edge_s.is_some_and(|s| s > 0.3),
        "{walked:?}"
    );
    // No plan, no figures.
    assert_eq!(r.tried[1].least_steps, None);
    assert_eq!(r.tried[1].median_zmp_on_edge_s, None);
    assert!(
        r.tried[1].failures[0].contains("cannot reach"),
        "{:?}",
        r.tried[1]
    );
    assert_eq!(String::from_utf8(progress).unwrap().lines().count(), 3);
    // Its figure (`--out DIR`): a PNG of the speeds that ran.
    let dir = scratch_dir("speed-search");
    let png = dir.join("closed_loop_speeds.png");
    aaubot_native::walk_search::figure(&r, &spec, &png).unwrap();
    assert_eq!(png_width(&png), 900);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_closed_loop_options_go_with_the_search() {
    let (code, _, err) = aaubot(&["dynamic", "--closed-loop"]);
    assert_eq!(code, 2);
    assert!(err.contains("--search"), "{err}");
    let (code, _, err) = aaubot(&["dynamic", "--seeds", "1-3"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--seeds is for --search --closed-loop"),
        "{err}"
    );
    let (code, _, err) = aaubot(&["dynamic", "--search", "--closed-loop", "--seeds", "x"]);
    assert_eq!(code, 2);
    assert!(err.contains("--seeds"), "{err}");
}

/// The Ken method's phases (Section 6.5.1, Figure 6.11; `control::ken`) the sensors show over
/// a run of `scenario` with sensor seed `seed`, `left_sensor` working or not: seconds per phase.
fn ken_seconds(
    scenario_name: &str,
    seed: u64,
    left_sensor: bool,
) -> std::collections::BTreeMap<String, f64> {
    use aaubot_core::model::RobotModel;
    use aaubot_core::sim::{ClosedLoop, LoopSettings, scenario};
    let model = RobotModel::thesis();
    let mut settings = LoopSettings::default();
    settings.sensors.seed = seed;
    settings.control.phase.left_fts_defective = !left_sensor;
    let mut run = ClosedLoop::new(&model, scenario(scenario_name).unwrap(), &settings).unwrap();
    let span = run.cycle_s();
    run.run(span, &mut |_| {});
    assert!(run.fell().is_none(), "{scenario_name} seed {seed} fell");
    run.report(0.0).ken_phase_seconds
}

#[test]
fn the_dynamic_walk_shows_all_eight_ken_phases_and_the_static_gait_three() {
    const EIGHT: [&str; 8] = [
        "SSP-L",
        "SSP-LT",
        "DSP-LT-RH",
        "DSP-LT",
        "SSP-R",
        "SSP-RT",
        "DSP-RT-LH",
        "DSP-RT",
    ];
    for seed in [1, 2] {
        // With both foot sensors, every phase of Figure 6.11 for at least twice the 20 ms a
        // phase must hold to be reported (each of the ten toe offs and heel strikes a side
        // lasts some tens of ms; docs/control.md). The shortest phase over seeds 1-6 is
        // 0.068-0.236 s, DSP-LT in five of them.
        let dynamic = ken_seconds("dynamic", seed, true);
        for phase in EIGHT {
            assert!(dynamic[phase] > 0.04, "seed {seed}: {phase} {dynamic:?}");
        }
        // With the left sensor defective (the thesis's robot) its heel cannot be seen.
        let defective = ken_seconds("dynamic", seed, false);
        assert_eq!(defective["DSP-RT-LH"], 0.0, "seed {seed}: {defective:?}");
        assert!(defective["DSP-LT-RH"] > 0.1, "seed {seed}: {defective:?}");
        // The static gait: "for static gait the robot only attains three different phases"
        // (Section 6.5.1): both feet flat, and each single support. Any other phase at most
        // for a few samples (none with the 20 ms hold; without it seed 2 showed 4 and 8 ms on
        // a toe, the stance CoP touching the toe joint's line).
        let ideal = ken_seconds("ideal", seed, false);
        for (phase, s) in &ideal {
            let three = ["DSP", "SSP-L", "SSP-R"].contains(&phase.as_str());
            assert!(three == (*s > 1.0), "seed {seed}: {phase} {s} s: {ideal:?}");
            assert!(three || *s < 0.02, "seed {seed}: {phase} {s} s: {ideal:?}");
        }
    }
}

#[test]
fn the_plans_feedforward_currents_are_reported_per_joint() {
    // `aaubot dynamic --json`: the posture law on the plan with no tracking error
    // (control::feedforward). At 0.3 m/s the swing's hip pitch is past 2 i_N in single
    // support, the reflected rotor the largest part (docs/dynamic.md).
    let (code, stdout, err) = aaubot(&["dynamic", "--speed", "0.3", "--json"]);
    assert_eq!(code, 0, "{err}");
    let s: Value = serde_json::from_str(&stdout).unwrap();
    let c = &s["feedforward_current"];
    for key in [
        "limit_a",
        "peak_over_limit",
        "seconds_over_limit",
        "peak_over_limit_single_support",
    ] {
        assert_eq!(c[key].as_array().map(Vec::len), Some(17), "{key}: {c}");
    }
    assert!(
        c["worst_joint_single_support"]
            .as_str()
            .unwrap()
            .ends_with("hip_pitch"),
        "{c}"
    );
    assert!(
        c["worst_peak_over_limit_single_support"].as_f64().unwrap() > 1.5,
        "{c}"
    );
    let parts = &c["worst_parts_a_single_support"];
    let f = |k: &str| parts[k].as_f64().unwrap().abs();
    assert!(f("rotor") > f("inertial"), "{parts}");
    let (code, stdout, err) = aaubot(&["analyze", "--feedforward", "--json", "-"]);
    assert_eq!(code, 0, "{err}");
    let a: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(a["cycle_s"].as_f64(), Some(30.0), "{a}");
    assert!(
        a["worst_joint"].as_str().unwrap().ends_with("ankle_roll"),
        "{a}"
    );
    assert!(a["worst_peak_over_limit"].as_f64().unwrap() > 1.4, "{a}");
}

/// A landing the step adjustment moved: its tick, the foot, and the move (x, y) [m].
type Landing = (usize, usize, [f64; 2]);

/// The dynamic walk with `control/stepping` on or off, at `speed` [m/s], `seed` and `rate`
/// [Hz], pushed by `push` (scenario, N s) in its fifth step if given: the fall, and each
/// landing's move (tick, foot, x and y [m]).
fn walk_with_stepping(
    stepping: bool,
    speed: f64,
    seed: u64,
    rate: f64,
    push: Option<(&str, f64)>,
) -> (Option<String>, Vec<Landing>) {
    use aaubot_core::model::RobotModel;
    use aaubot_core::sim::{ClosedLoop, LoopSettings, scenario};
    let mut settings = LoopSettings::default();
    settings.control.stepping.enabled = stepping;
    settings.dynamic.speed_mps = speed;
    settings.sensors.seed = seed;
    settings.control_rate_hz = rate;
    let mut spec = *scenario(push.map_or("dynamic", |p| p.0)).unwrap();
    if let Some((_, size)) = push {
        spec.task = spec.task.on_the_dynamic_walk().with_push_impulse(size);
    }
    let model = RobotModel::thesis();
    let mut run = ClosedLoop::new(&model, &spec, &settings).unwrap();
    let seconds = run.walk_seconds(1);
    run.run(seconds, &mut |_| {});
    let landings = run
        .thesis_controller()
        .and_then(|c| c.step_adjuster())
        .map(|s| {
            s.landings()
                .iter()
                .map(|(k, side, moved)| (*k, *side, moved.to_array()))
                .collect()
        })
        .unwrap_or_default();
    (run.fell().map(str::to_string), landings)
}

/// The step adjustment (`control::stepping`, docs/dynamic.md "Stepping") at the edge of the
/// closed loop's speed: at 0.305 and 0.31 m/s, seeds 1-5 x 250/400/500 Hz (30 walks each way),
/// 12 walks fall without it and 4 with it (December 2026). Bound: it at least halves the falls,
/// and without it at least 6 fall (the test's points are at the edge, not past it).
#[test]
fn stepping_at_least_halves_the_falls_at_the_edge_of_the_walks_speed() {
    let points: Vec<(bool, f64, u64, f64)> = [false, true]
        .into_iter()
        .flat_map(|on| {
            [0.305, 0.31].into_iter().flat_map(move |v| {
                (1..=5u64)
                    .flat_map(move |seed| [250.0, 400.0, 500.0].map(|rate| (on, v, seed, rate)))
            })
        })
        .collect();
    let falls = in_halves(&points, |&(on, v, seed, rate)| {
        (on, walk_with_stepping(on, v, seed, rate, None).0.is_some())
    });
    let count = |on: bool| falls.iter().filter(|(o, f)| *o == on && *f).count();
    let (without, with) = (count(false), count(true));
    assert!(without >= 6, "{without} of 30 fall without stepping");
    assert!(
        2 * with <= without,
        "{with} of 30 fall with stepping, {without} without"
    );
}

/// What the step adjustment does at 0.31 m/s (seed 1, 250 Hz): the walk ends standing, each
/// of the 20 landings is recorded, and they move sideways by centimetres (the walk drifts
/// 8.4 cm to the right over the 20 steps, docs/dynamic.md) but forward or back by millimetres
/// (inside the x dead zone of 2 cm, at half gain), within the limits.
#[test]
fn at_the_edge_of_the_walks_speed_the_landings_move_sideways() {
    let (fall, landings) = walk_with_stepping(true, 0.31, 1, 250.0, None);
    assert!(fall.is_none(), "{fall:?}");
    assert_eq!(landings.len(), 20, "{landings:?}");
    let largest = |axis: usize| {
        landings
            .iter()
            .fold(0.0f64, |m, (_, _, d)| m.max(d[axis].abs()))
    };
    assert!(largest(1) > 0.01, "{landings:?}");
    assert!(largest(1) <= 0.1 + 1e-12, "{landings:?}");
    assert!(largest(0) < 0.01, "{landings:?}");
    // The feet take turns, right first.
    assert!(landings.iter().enumerate().all(|(i, l)| l.1 == i % 2));
}

/// The swing ankle kept inside its limit (`dynamic.ankle_margin_rad`, off by default;
/// docs/dynamic.md "The swing ankle"): at 0.2 m/s, seeds 1-10 x 250/400/500 Hz, the walk
/// came within 0.19 deg of Table 7.2's limits at worst with 2 deg asked, and went 2.42-2.93
/// deg past them without it; no walk fell either way (December 2026). Here seeds 1-2 at each
/// rate: with it no fall and no joint more than 0.5 deg past its limit, without it every walk
/// at least 2 deg past.
#[test]
fn the_swing_ankle_margin_keeps_the_walk_inside_the_joint_limits() {
    use aaubot_core::model::RobotModel;
    use aaubot_core::sim::{ClosedLoop, LoopSettings, scenario};
    let points: Vec<(bool, u64, f64)> = [false, true]
        .into_iter()
        .flat_map(|on| {
            (1..=2u64).flat_map(move |seed| [250.0, 400.0, 500.0].map(|r| (on, seed, r)))
        })
        .collect();
    let walks = in_halves(&points, |&(on, seed, rate)| {
        let mut settings = LoopSettings::default();
        if on {
            settings.dynamic.ankle_margin_rad = 2f64.to_radians();
        }
        settings.sensors.seed = seed;
        settings.control_rate_hz = rate;
        let model = RobotModel::thesis();
        let mut run = ClosedLoop::new(&model, scenario("dynamic").unwrap(), &settings).unwrap();
        let seconds = run.walk_seconds(1);
        run.run(seconds, &mut |_| {});
        let margin = run.report(0.0).min_joint_limit_margin_rad.to_degrees();
        (on, seed, rate, run.fell().map(str::to_string), margin)
    });
    for (on, seed, rate, fell, margin) in walks {
        let at = format!("seed {seed}, {rate} Hz, margin asked: {on}");
        assert!(fell.is_none(), "{at}: fell: {fell:?}");
        if on {
            assert!(margin > -0.5, "{at}: {margin:.2} deg from the limit");
        } else {
            assert!(margin < -2.0, "{at}: {margin:.2} deg from the limit");
        }
    }
}
