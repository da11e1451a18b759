//! The parameter table behind the tuning sliders: every key resolves to a value of its kind,
//! defaults lie in the slider ranges, values set through the key reach the app, bad ones are
//! refused with nothing changed; the plant perturbation and the gait verdict follow.

use aaubot_viewer::app::{App, GaitVerdict};
use aaubot_viewer::tuning::{GROUPS, Kind, TUNABLES, group, tunable};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

#[test]
fn every_key_resolves_to_a_value_of_its_kind_with_the_default_in_range() {
    let app = App::default();
    let mut keys = std::collections::BTreeSet::new();
    for t in TUNABLES.iter() {
        assert!(keys.insert(t.key), "{} twice", t.key);
        assert!(GROUPS.contains(&t.group), "{}: group {}", t.key, t.group);
        assert!(!t.reference.is_empty(), "{}: no reference", t.key);
        let v = app.get_param(t.key).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(v, app.default_param(t.key).unwrap(), "{}", t.key);
        match t.kind {
            Kind::Number { min, max, log } => {
                let x = v
                    .as_f64()
                    .unwrap_or_else(|| panic!("{}: {v} not a number", t.key));
                assert!(min < max && (!log || min > 0.0), "{}: range", t.key);
                assert!(
                    (min..=max).contains(&x),
                    "{}: default {x} outside {min}..{max}",
                    t.key
                );
            }
            Kind::Switch => assert!(v.is_boolean(), "{}: {v}", t.key),
            Kind::Choice(options) => {
                let name = v.as_str().unwrap_or_else(|| panic!("{}: {v}", t.key));
                assert!(
                    options.contains(&name),
                    "{}: {name} not in {options:?}",
                    t.key
                );
            }
        }
    }
    for g in GROUPS {
        assert!(group(g).count() > 0, "group {g} is empty");
    }
    assert!(tunable("control/balance/kp_rad_per_m/1").is_some());
    assert!(tunable("control/balance/nope").is_none());
}

#[test]
fn a_value_in_each_sliders_range_reaches_the_app_or_is_refused_whole() {
    for t in TUNABLES.iter() {
        let Kind::Number { min, max, log } = t.kind else {
            continue;
        };
        let mut app = App::default();
        let before = app.preset_json();
        // A quarter into the range: away from the default for most entries.
        let x = if log {
            (min.ln() + 0.25 * (max.ln() - min.ln())).exp()
        } else {
            min + 0.25 * (max - min)
        };
        match app.set_param(t.key, &x.to_string()) {
            Ok(()) => {
                let got = app.get_param(t.key).unwrap().as_f64().unwrap();
                assert!(
                    (got - x).abs() <= 1e-12 * x.abs().max(1.0),
                    "{}: {got} != {x}",
                    t.key
                );
            }
            Err(e) => {
                // Refused (e.g. a gait the legs cannot reach): named, and nothing changed.
                assert!(!e.is_empty());
                assert_eq!(app.preset_json(), before, "{}: refused but changed", t.key);
            }
        }
    }
}

#[test]
fn bad_values_and_keys_are_refused_and_change_nothing() {
    let mut app = App::default();
    let before = app.preset_json();
    for (key, value, says) in [
        ("control/balance/kp_rad_per_m/0", "abc", "not a number"),
        (
            "control/balance/kp_rad_per_m/0",
            "-1",
            "must be finite and >= 0",
        ),
        ("control/balance/kp_rad_per_m/0", "NaN", "not finite"),
        ("control/phase/weight_mode", "bogus", "gcom"),
        ("control/balance/enabled", "maybe", "not true or false"),
        ("plant/gear_stiffness_factor", "0", "must be > 0"),
        ("plant/mass", "arms", "nominal"),
        ("plant/nope", "1", "no such plant parameter"),
        ("speed", "100", "must be in (0, 8]"),
        ("nope", "1", "unknown parameter"),
    ] {
        let e = app.set_param(key, value).expect_err(key);
        assert!(e.contains(says), "{key} = {value}: {e}");
        assert_eq!(
            app.preset_json(),
            before,
            "{key} = {value} changed the configuration"
        );
    }
}

#[test]
fn the_plant_perturbation_follows_the_scenario_and_its_sliders() {
    let mut app = App::default();
    app.set_param("scenario", "gear-stiff-x10").unwrap();
    assert_eq!(app.get_param("plant/gear_stiffness_factor").unwrap(), 10.0);
    app.set_param("plant/gear_stiffness_factor", "3").unwrap();
    app.set_param("plant/mass", "torso").unwrap();
    assert_eq!(app.plant().gear_stiffness_factor, 3.0);
    // A preset carries the plant; a fresh app loading it gets it back.
    let preset = app.preset_json();
    let mut other = App::default();
    other.load_preset(&preset).unwrap();
    assert_eq!(other.plant(), app.plant());
    assert_eq!(other.scenario(), "gear-stiff-x10");
    // Another scenario brings its own plant.
    app.set_param("scenario", "ideal").unwrap();
    assert_eq!(app.get_param("plant/gear_stiffness_factor").unwrap(), 1.0);
    assert_eq!(app.get_param("plant/mass").unwrap(), "nominal");
}

#[test]
fn the_weight_mode_is_a_choice_that_reaches_the_control_parameters() {
    use aaubot_core::control::phase::WeightMode;
    let mut app = App::default();
    app.set_param("control/phase/weight_mode", "forces")
        .unwrap();
    assert_eq!(app.control().phase.weight_mode, WeightMode::Forces);
    for (mode, name) in WeightMode::ALL {
        assert_eq!(serde_json::to_value(mode).unwrap(), name);
    }
}

#[test]
fn the_gait_verdict_follows_the_gait() {
    let mut app = App::default();
    assert!(app.verdict().valid, "{}", app.verdict().describe());
    let model = app.model().clone();
    assert_eq!(app.verdict(), &GaitVerdict::of(&model, app.gait()));
    // Feet further apart than the pelvis can shift over: the GCoM leaves the support area.
    app.set_param("gait.pelvis_y_factor", "0.6").unwrap();
    let v = app.verdict().clone();
    assert_eq!(v, GaitVerdict::of(&model, app.gait()));
    assert!(!v.valid, "{}", v.describe());
    assert!(v.describe().starts_with("invalid: "), "{}", v.describe());
    app.reset_all();
    assert!(app.verdict().valid);
    assert_eq!(
        app.get_param("gait.pelvis_y_factor"),
        app.default_param("gait.pelvis_y_factor")
    );
}

#[test]
fn the_tuning_panel_draws_every_entry_and_records_where() {
    let mut h = Harness::new_ui_state(|ui, app: &mut App| app.ui(ui, 1.0 / 60.0), App::default());
    h.run_steps(2);
    h.get_by_label("Tuning");
    h.get_by_label_contains("Gait: valid");
    // Balance is open: its sliders are drawn and visible.
    let (rect, visible) = h
        .state()
        .widget_rect("control/balance/kp_rad_per_m/1")
        .expect("drawn");
    assert!(visible && rect.width() > 50.0, "{rect:?}");
    // A closed group is not drawn until opened.
    assert!(h.state().widget_rect("gait.step_length_m").is_none());
    h.get_by_label("Trajectory (Table 7.1)").click();
    h.run_steps(2);
    assert!(h.state().widget_rect("gait.step_length_m").is_some());
}

#[test]
fn the_operator_panel_runs_a_session_through_its_buttons() {
    let mut h = Harness::builder()
        .with_size(egui::vec2(700.0, 6000.0))
        .build_ui_state(|ui, app: &mut App| app.ui(ui, 1.0 / 60.0), App::default());
    h.run_steps(1);
    h.state_mut().set_param("scenario", "ideal").unwrap();
    h.run_steps(1);
    h.get_by_label("Operator and buses (Section 4.4, Appendix B)")
        .click();
    h.run_steps(2);
    // The frames switch reaches the app; the closed loop then reports its buses.
    h.get_by_label("closed loop through CAN and serial frames")
        .click();
    h.run_steps(2);
    assert_eq!(h.state().get_param("frames").unwrap(), true);
    h.get_by_label_contains("TxPDOs missing 0");
    h.get_by_label("Start an operator session").click();
    h.run_steps(2);
    // Out of order: the refusal is shown.
    h.get_by_label("GIVE ORDER TO GO").click();
    h.run_steps(2);
    h.get_by_label_contains("go refused");
    for b in [
        "set up current mode",
        "start motors",
        "start FTS streaming",
        "GIVE ORDER TO GO",
    ] {
        h.get_by_label(b).click();
        h.run_steps(2);
    }
    h.get_by_label("stage Running");
    h.state_mut().speed = 4.0;
    h.run_steps(30);
    let t = h.state().status()["time_s"].as_f64().unwrap();
    assert!(t > 0.5, "the walk runs: {t}");
    h.get_by_label("quick stop all").click();
    h.run_steps(2);
    h.get_by_label("stage Stopped");
    // Bad words through the API are named.
    let e = h.state_mut().operator_command("fly").unwrap_err();
    assert!(e.contains("fly"), "{e}");
}
