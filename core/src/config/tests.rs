use super::*;

#[test]
fn set_returns_a_new_configuration_and_leaves_the_old_one() {
    let base = Config::default();
    let next = base.set("gait.step_length_m", "0.25").unwrap();
    assert_eq!(next.gait.step_length_m, 0.25);
    assert_eq!(base.gait.step_length_m, GaitParams::default().step_length_m);
    assert_eq!(next.get("gait.step_length_m").unwrap(), 0.25);
}

#[test]
fn set_all_makes_the_assignments_in_an_order_that_keeps_each_valid() {
    let base = Config::default();
    let lower = [
        ("control/phase/on_fraction", "0.05"),
        ("control/phase/off_fraction", "0.02"),
    ];
    // One at a time, this order is refused at its first step (0.05 is not above 0.05).
    let e = base.set(lower[0].0, lower[0].1).unwrap_err();
    assert!(e.message.contains("on_fraction"), "{}", e.message);
    for order in [lower, [lower[1], lower[0]]] {
        let c = base.set_all(&order).unwrap();
        assert_eq!(c.control.phase.on_fraction, 0.05);
        assert_eq!(c.control.phase.off_fraction, 0.02);
    }
    // A key given twice keeps its last value, also where the first one alone is refused.
    let c = base
        .set_all(&[
            ("control/phase/on_fraction", "0.01"),
            ("gait.step_length_m", "0.25"),
            ("control/phase/on_fraction", "0.3"),
        ])
        .unwrap();
    assert_eq!(c.control.phase.on_fraction, 0.3);
    assert_eq!(c.gait.step_length_m, 0.25);
    // No order admits an off threshold above the on one: the first refused key is named,
    // and nothing of the rest is kept.
    let e = base
        .set_all(&[
            ("gait.step_length_m", "0.25"),
            ("control/phase/off_fraction", "0.4"),
            ("control/phase/on_fraction", "0.3"),
        ])
        .unwrap_err();
    assert_eq!(e.key, "control/phase/off_fraction");
    assert_eq!(base.gait.step_length_m, GaitParams::default().step_length_m);
    let e = base.set_all(&[("nonsense", "1")]).unwrap_err();
    assert_eq!(e.key, "nonsense");
    assert_eq!(base.set_all(&[]).unwrap(), base);
}

#[test]
fn every_kind_of_key_reads_and_writes() {
    let c = Config::default()
        .set("control/phase/left_fts_defective", "true")
        .unwrap()
        .set("control/phase/weight_mode", "forces")
        .unwrap()
        .set("plant/mass", "torso")
        .unwrap()
        .set("model/links/17/mass_kg", "2.5")
        .unwrap()
        .set("frames", "true")
        .unwrap();
    assert_eq!(c.get("control/phase/left_fts_defective").unwrap(), true);
    assert_eq!(c.get("control/phase/weight_mode").unwrap(), "forces");
    assert_eq!(c.get("plant/mass").unwrap(), "torso");
    assert_eq!(c.get("model/links/17/mass_kg").unwrap(), 2.5);
    assert_eq!(c.get("frames").unwrap(), true);
}

#[test]
fn bad_keys_and_values_are_refused_naming_the_key() {
    let base = Config::default();
    for (key, value, named) in [
        ("nonsense", "1", "nonsense"),
        ("gait.no_such_field", "1", "no_such_field"),
        ("gait.step_length_m", "NaN", "step_length_m"),
        ("gait.step_length_m", "1e9", "step_length_m"),
        ("control/balance/kp_rad_per_m/9", "1", "kp_rad_per_m/9"),
        ("control/balance/kp_rad_per_m/1", "-1", "kp_rad_per_m/1"),
        ("control/posture/legs/effort", "0", "posture.legs.effort"),
        ("control/phase/weight_mode", "sideways", "weight_mode"),
        ("control/posture/chain_prior", "-1", "chain_prior"),
        ("control/posture/chain_prior", "1e9", "chain_prior"),
        (
            "control/posture/chain_contact_fraction",
            "2",
            "chain_contact_fraction",
        ),
        (
            "control/posture/chain_feedback_scale",
            "-0.1",
            "chain_feedback_scale",
        ),
        (
            "control/posture/double_support_load",
            "sideways",
            "double_support_load",
        ),
        (
            "control/filter/imu_stiffness_time_s",
            "-1",
            "imu_stiffness_time_s",
        ),
        (
            "control/filter/imu_stiffness_limits/0",
            "2",
            "imu_stiffness_limits",
        ),
        (
            "control/filter/imu_stiffness_deadband_rad",
            "NaN",
            "imu_stiffness_deadband_rad",
        ),
        ("plant/gear_stiffness_factor", "0", "gear_stiffness_factor"),
        ("model/links/17/mass_kg", "-2", "mass_kg"),
        ("scenario", "fly", "fly"),
        ("frames", "maybe", "frames"),
    ] {
        let e = base.set(key, value).unwrap_err();
        assert_eq!(e.key, key);
        assert!(e.message.contains(named), "{key}={value}: {}", e.message);
    }
}

#[test]
fn a_hostile_value_is_echoed_bounded() {
    let long = "x".repeat(100_000);
    let e = Config::default()
        .set("control/balance/limit_rad", &long)
        .unwrap_err();
    assert!(e.message.len() < 200, "{} bytes", e.message.len());
}

#[test]
fn choosing_a_scenario_brings_its_plant_and_a_preset_can_override_it() {
    let c = Config::default().set("scenario", "gear-stiff-x10").unwrap();
    assert_eq!(c.plant.gear_stiffness_factor, 10.0);
    let p = Config::default()
        .merge_preset(r#"{"scenario": "gear-stiff-x10", "plant": {"gear_stiffness_factor": 3}}"#)
        .unwrap();
    assert_eq!(p.plant.gear_stiffness_factor, 3.0);
}

#[test]
fn a_preset_round_trips_and_a_bad_one_names_its_section() {
    let tuned = Config::default()
        .set("control/balance/ki_rad_per_m_s/0", "0.7")
        .unwrap()
        .set("gait.average_speed_mps", "0.012")
        .unwrap();
    assert_eq!(
        Config::default()
            .merge_preset(&tuned.preset_json())
            .unwrap(),
        tuned
    );
    for (text, section) in [
        ("{not json", "preset"),
        (r#"{"gait": {"step_length_m": -1}}"#, "gait"),
        (r#"{"control": {"balance": {"limit_rad": -1}}}"#, "control"),
        (r#"{"model": {"links": 3}}"#, "model"),
        (r#"{"plant": {"mass": "moon"}}"#, "plant"),
        (r#"{"scenario": "fly"}"#, "scenario"),
        (r#"{"wings": 2}"#, "preset"),
    ] {
        let e = Config::default().merge_preset(text).unwrap_err();
        assert_eq!(e.key, section, "{text}: {}", e.message);
    }
}

#[test]
fn build_makes_the_scenario_of_the_configuration() {
    for name in ["walk", "stand", "ideal", "independent-joint"] {
        let run = Config::for_scenario(name).build().unwrap();
        assert!(!run.describe().is_empty(), "{name}");
    }
    assert!(Config::for_scenario("walk").closed_loop().is_err());
    let run = Config::default()
        .set("frames", "true")
        .unwrap()
        .closed_loop()
        .unwrap();
    assert!(run.frame_io().is_some());
}
