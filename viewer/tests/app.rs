//! The app driven through its widgets by label (egui_kittest): play/pause, stepping, a parameter
//! changed through its text field, and bad values refused with a message and nothing lost.

use aaubot_viewer::app::App;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

fn harness() -> Harness<'static, App> {
    // 1/60 s of wall time per frame, as a 60 Hz display.
    Harness::new_ui_state(|ui, app: &mut App| app.ui(ui, 1.0 / 60.0), App::default())
}

#[test]
fn play_pause_and_step() {
    let mut h = harness();
    h.run_steps(2);
    assert!(!h.state().playing);
    let recorded = h.state().history_len();
    h.get_by_label("Play").click();
    h.run_steps(30);
    assert!(h.state().playing, "the Play button starts playback");
    assert!(
        h.state().history_len() > recorded,
        "playing records new scenes"
    );
    h.get_by_label("Pause").click();
    h.run_steps(2);
    assert!(!h.state().playing);
    let before = h.state().history_len();
    h.get_by_label("Step").click();
    h.run_steps(1);
    assert_eq!(h.state().history_len(), before + 1, "Step adds one scene");
    // Space toggles playback.
    h.key_press(egui::Key::Space);
    h.run_steps(1);
    assert!(h.state().playing);
    h.get_by_label("Reset").click();
    h.run_steps(1);
    assert_eq!(h.state().history_len(), 1);
}

#[test]
fn a_parameter_field_changes_the_gait_and_bad_values_are_refused() {
    let mut h = harness();
    h.run_steps(2);
    let before = h.state().gait().clone();
    // A valid value: the pelvis height rises by 1 cm.
    let field = h.get_by_label("pelvis_height_min_m");
    field.focus();
    field.type_text("5"); // appended: 0.81 -> 0.815
    h.run_steps(1);
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
    let after = h.state().gait().clone();
    assert!(
        (after.pelvis_height_min_m - 0.815).abs() < 1e-12,
        "{} -> {}",
        before.pelvis_height_min_m,
        after.pelvis_height_min_m
    );
    // Not a number: refused with a message, parameters unchanged.
    let field = h.get_by_label("pelvis_y_factor");
    field.focus();
    field.type_text("abc");
    h.run_steps(1);
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
    assert_eq!(h.state().gait(), &after);
    let msg = h.state().message.clone().unwrap_or_default();
    assert!(msg.contains("not a number"), "{msg}");
    h.get_by_label_contains("not a number");
}

#[test]
fn out_of_range_values_are_refused_through_the_api_too() {
    let mut app = App::default();
    let before = app.gait().clone();
    let e = app
        .set_gait_parameter("pelvis_height_min_m", "-1")
        .unwrap_err();
    assert!(e.contains("pelvis_height_min_m"), "{e}");
    assert_eq!(app.gait(), &before);
    assert!(
        app.set_gait_parameter("no_such", "1")
            .unwrap_err()
            .contains("no such")
    );
    assert!(app.set_gait_parameter("pelvis_y_factor", "inf").is_err());
    assert_eq!(app.gait(), &before);
    assert!(app.scene().is_some(), "the running state is untouched");
}

#[test]
fn the_margin_plot_reads_the_gait_plans_margin() {
    use aaubot_core::model::RobotModel;
    use aaubot_core::trajectory::{GaitParams, GaitPlan};
    let mut app = App::default();
    let scene = app.seek(5.0).unwrap().clone();
    let m = aaubot_viewer::app::stability_margin_m(&scene);
    // Independent: the plan's own margin at the same time.
    let plan = GaitPlan::new(&RobotModel::thesis(), &GaitParams::default()).unwrap();
    let gcom = scene
        .marker(aaubot_core::scene::MarkerKind::Gcom)
        .unwrap()
        .truncate();
    let expected = plan.margin(5.0, gcom);
    assert!(
        m > 0.0 && (m - expected).abs() < 2e-3,
        "scene margin {m}, plan margin {expected}"
    );
}

#[test]
fn model_parameters_are_edited_by_path_and_validated() {
    let mut app = App::default();
    // The torso (link 18, index 17) drawn one kilogram heavier: the model (which scales the
    // drawing masses to the weighed total, docs/model.md) gives it a larger share.
    let share = app.model().link_mass_kg[17];
    let torso = app.model().params().links[17].mass_kg;
    app.set_model_parameter("/links/17/mass_kg", &format!("{}", torso + 1.0))
        .unwrap();
    assert_eq!(app.model().params().links[17].mass_kg, torso + 1.0);
    assert!(
        app.model().link_mass_kg[17] > share + 0.5,
        "{share} -> {}",
        app.model().link_mass_kg[17]
    );
    let before = app.model().params().clone();
    // A negative mass: refused by the model's validation, named, nothing changed.
    let e = app
        .set_model_parameter("/links/17/mass_kg", "-1")
        .unwrap_err();
    assert!(e.contains("mass"), "{e}");
    assert_eq!(app.model().params(), &before);
    assert!(
        app.set_model_parameter("/links/17/name", "1").is_err(),
        "only numbers are edited"
    );
    assert!(app.set_model_parameter("/no/such", "1").is_err());
    assert!(app.scene().is_some());
}

#[test]
fn presets_round_trip_and_bad_ones_change_nothing() {
    let mut app = App::default();
    app.set_gait_parameter("pelvis_height_min_m", "0.82")
        .unwrap();
    let saved = app.preset_json();
    let mut other = App::default();
    other.load_preset(&saved).unwrap();
    assert_eq!(other.gait(), app.gait());
    assert_eq!(other.model().params(), app.model().params());
    // A subset: only the scenario and one gait value.
    other
        .load_preset(r#"{"scenario": "stand", "gait": {"pelvis_y_factor": 0.8}}"#)
        .unwrap();
    assert_eq!(other.gait().pelvis_y_factor, 0.8);
    assert_eq!(other.gait().pelvis_height_min_m, 0.82);
    // Bad presets: refused with the reason, nothing changed, the run paused.
    let before = (
        other.gait().clone(),
        other.model().params().clone(),
        other.history_len(),
    );
    for (bad, why) in [
        ("{", "not a valid preset"),
        (r#"{"colour": 1}"#, "unknown field"),
        (r#"{"gait": {"pelvis_height_min_m": -3}}"#, "gait"),
        (r#"{"model": {"links": 5}}"#, "model"),
        (r#"{"scenario": "moon"}"#, "unknown scenario"),
    ] {
        let e = other.load_preset(bad).unwrap_err();
        assert!(e.contains(why), "{bad}: {e}");
        assert!(
            other
                .message
                .as_deref()
                .unwrap_or("")
                .contains("preset refused")
        );
        assert!(!other.playing);
        assert_eq!(
            (
                other.gait().clone(),
                other.model().params().clone(),
                other.history_len()
            ),
            before
        );
    }
}

#[test]
fn cameras_frame_an_empty_scene_sensibly() {
    use aaubot_core::scene::Scene;
    use aaubot_viewer::{CameraPreset, OrbitCamera};
    let empty = Scene::default();
    for preset in [
        CameraPreset::Front,
        CameraPreset::Side,
        CameraPreset::Top,
        CameraPreset::Follow,
    ] {
        let cam = OrbitCamera::preset(preset, &empty);
        assert!(
            cam.distance_m.is_finite() && cam.distance_m > 0.5 && cam.distance_m < 10.0,
            "{preset:?}: {cam:?}"
        );
        assert!(cam.view().view_projection(1.5).is_finite());
    }
}

#[test]
fn the_speed_slider_changes_the_playback_speed() {
    let mut h = harness();
    h.run_steps(2);
    assert_eq!(h.state().speed, 1.0);
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "Speed")
        .focus();
    h.run_steps(1);
    h.key_press(egui::Key::ArrowRight);
    h.run_steps(2);
    assert_eq!(h.state().speed, 2.0, "one notch up from 1x is 2x");
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "Speed")
        .focus();
    h.run_steps(1);
    h.key_press(egui::Key::ArrowLeft);
    h.run_steps(2);
    assert_eq!(h.state().speed, 1.0, "and one notch down is 1x again");
}
