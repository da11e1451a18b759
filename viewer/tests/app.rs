//! The app driven through its widgets by label (egui_kittest): play/pause, stepping, a parameter
//! changed through its text field, and bad values refused with a message and nothing lost.

use aaubot_viewer::app::App;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

fn harness() -> Harness<'static, App> {
    // 1/60 s of wall time per frame, as a 60 Hz display; tall enough that the panels below
    // the tuning sliders and plots are on screen.
    Harness::builder()
        .with_size(egui::vec2(600.0, 6000.0))
        .build_ui_state(|ui, app: &mut App| app.ui(ui, 1.0 / 60.0), App::default())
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
    h.get_by_label("Gait parameters by name (Table 7.1)")
        .click();
    h.run_steps(2);
    // A valid value: the pelvis height rises by 1 cm.
    let field = h.get_by_label("pelvis_height_min_m");
    field.focus();
    field.type_text("5"); // appended: 0.78 -> 0.785
    h.run_steps(1);
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
    let after = h.state().gait().clone();
    assert!(
        (after.pelvis_height_min_m - 0.785).abs() < 1e-12,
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

fn window_harness() -> Harness<'static, App> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 720.0))
        .build_ui_state(|ui, app: &mut App| app.show(ui, 1.0 / 60.0), App::default())
}

#[test]
fn the_window_layout_gives_the_3d_view_the_space_left_of_the_controls() {
    let mut h = window_harness();
    h.run_steps(3);
    // Without a renderer the view says so instead of showing a blank image.
    h.get_by_label("3-D view: no graphics renderer in this host");
    let [w, hgt] = h.state().view_request();
    assert!(
        (500..=800).contains(&w) && (650..=720).contains(&hgt),
        "the view is asked at the size it occupies left of a 560-point panel: {w}x{hgt}"
    );
    // The playback bar is in the same window.
    h.get_by_label("Play");
}

#[test]
fn camera_presets_and_dragging_move_the_eye() {
    let mut h = window_harness();
    h.run_steps(2);
    let follow = h.state().camera_view().expect("a scene to look at");
    h.get_by_label("Side").click();
    h.run_steps(2);
    let side = h.state().camera_view().unwrap();
    assert!(
        (side.eye - follow.eye).length() > 0.5,
        "choosing Side moves the eye"
    );
    // The Side preset looks from -y: the eye's y is well below the target's.
    assert!(side.eye.y < side.target.y - 1.0, "{side:?}");
    let app = h.state_mut();
    let target = side.target;
    let distance = (side.eye - target).length();
    app.orbit(egui::vec2(100.0, 0.0), 0.0);
    let orbited = app.camera_view().unwrap();
    assert!((orbited.eye - side.eye).length() > 0.3, "a drag orbits");
    assert!(
        ((orbited.eye - target).length() - distance).abs() < 1e-3,
        "orbiting keeps the distance"
    );
    app.orbit(egui::Vec2::ZERO, 200.0);
    let zoomed = app.camera_view().unwrap();
    assert!(
        (zoomed.eye - target).length() < 0.8 * distance,
        "scrolling up comes closer"
    );
    app.orbit(egui::vec2(f32::NAN, 0.0), f32::NAN);
    assert_eq!(app.camera_view().unwrap(), zoomed, "a NaN drag is ignored");
    app.set_camera(aaubot_viewer::CameraPreset::Side);
    assert_eq!(
        app.camera_view().unwrap(),
        side,
        "a preset forgets the orbit"
    );
}

#[test]
fn the_preset_editor_applies_pasted_json_and_refuses_bad_json() {
    // The whole app, in a window tall enough to show the preset editor below the tuning panel.
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 3000.0))
        .build_ui_state(|ui, app: &mut App| app.show(ui, 1.0 / 60.0), App::default());
    h.run_steps(2);
    h.get_by_label("Preset (JSON)").click();
    h.run_steps(2);
    h.get_by_label("Show current").click();
    h.run_steps(2);
    let good = h.state().preset_json().replace("\"walk\"", "\"stand\"");
    h.state_mut()
        .load_preset("{\"scenario\": \"walk\"}")
        .unwrap();
    // Paste into the editor: replace its text with a preset choosing `stand`.
    let editor = h.get_by_role(egui::accesskit::Role::MultilineTextInput);
    editor.focus();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run_steps(1);
    h.get_by_role(egui::accesskit::Role::MultilineTextInput)
        .type_text(&good);
    h.run_steps(1);
    h.get_by_label("Apply preset").click();
    h.run_steps(2);
    assert_eq!(h.state().scenario(), "stand", "{:?}", h.state().message);
    assert_eq!(h.state().message.as_deref(), Some("preset applied"));
    // Bad JSON: refused with a message, the scenario kept.
    let editor = h.get_by_role(egui::accesskit::Role::MultilineTextInput);
    editor.focus();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run_steps(1);
    h.get_by_role(egui::accesskit::Role::MultilineTextInput)
        .type_text("{\"gait\": {\"step_length_m\": \"long\"}}");
    h.run_steps(1);
    // The long text scrolled the panel to its end: bring the button back before clicking.
    h.get_by_label("Apply preset").scroll_to_me();
    h.run_steps(2);
    h.get_by_label("Apply preset").click();
    h.run_steps(2);
    assert_eq!(h.state().scenario(), "stand");
    let msg = h.state().message.clone().unwrap_or_default();
    assert!(msg.contains("preset refused"), "{msg}");
}

#[test]
fn the_closed_loop_scenarios_play_in_the_app() {
    let mut h = harness();
    h.run_steps(1);
    h.state_mut().set_scenario("ideal");
    assert_eq!(h.state().scenario(), "ideal");
    assert!(h.state().message.is_none(), "{:?}", h.state().message);
    // Ten steps of 50 ms: the simulated robot stands on both feet, its contact forces drawn.
    for _ in 0..10 {
        h.state_mut().step_once();
    }
    let scene = h.state().scene().expect("a scene of the simulated robot");
    assert!((scene.time_s - 0.5).abs() < 0.01, "{}", scene.time_s);
    assert!(
        !scene.contact_forces.is_empty(),
        "the simulated feet carry the robot"
    );
    assert!(h.state().message.is_none(), "{:?}", h.state().message);
}

#[test]
fn control_parameters_are_edited_by_path_validated_and_reach_the_closed_loop() {
    let mut h = harness();
    h.run_steps(1);
    let app = h.state_mut();
    app.set_scenario("ideal");
    app.set_control_parameter("/balance/ki_rad_per_m_s/0", "5")
        .unwrap();
    assert_eq!(app.control().balance.ki_rad_per_m_s[0], 5.0);
    app.set_control_parameter("/phase/left_fts_defective", "false")
        .unwrap();
    assert!(!app.control().phase.left_fts_defective);
    let before = app.control().clone();
    for (path, value, why) in [
        (
            "/balance/ki_rad_per_m_s/0",
            "-1",
            "balance.ki_rad_per_m_s/0",
        ),
        ("/posture/legs/effort", "0", "posture.legs.effort"),
        ("/phase/on_fraction", "0.01", "phase"),
        ("/filter/ukf/alpha", "abc", "not a number"),
        ("/filter/ukf/redraw", "maybe", "not true or false"),
        ("/nothing/here", "1", "no such control parameter"),
    ] {
        let e = app.set_control_parameter(path, value).unwrap_err();
        assert!(e.contains(why), "{path} = {value}: {e}");
        assert_eq!(app.control(), &before, "{path}: nothing changed");
        assert!(app.message.as_deref().is_some_and(|m| m.contains(why)));
    }
    // Presets carry the control parameters; a bad one is refused whole.
    app.load_preset(r#"{"control": {"balance": {"limit_rad": 0.05}}}"#)
        .unwrap();
    assert_eq!(app.control().balance.limit_rad, 0.05);
    assert_eq!(app.control().balance.ki_rad_per_m_s[0], 5.0, "merged");
    assert!(app.preset_json().contains("\"limit_rad\": 0.05"));
    assert!(
        app.load_preset(r#"{"control": {"balance": {"limit_rad": -1}}}"#)
            .is_err()
    );
    assert_eq!(app.control().balance.limit_rad, 0.05);
    app.reset_control();
    assert_eq!(app.control(), &aaubot_core::sim::ControlParams::default());
}

#[test]
fn a_control_switch_is_a_checkbox_in_the_panel() {
    let mut h = harness();
    h.run_steps(1);
    h.get_by_label("Control parameters (Chapters 6 and 8; closed-loop scenarios)")
        .click();
    h.run_steps(2);
    h.get_by_label("phase").click();
    h.run_steps(2);
    assert!(h.state().control().phase.left_fts_defective);
    h.get_by_label("left_fts_defective").click();
    h.run_steps(2);
    assert!(
        !h.state().control().phase.left_fts_defective,
        "{:?}",
        h.state().message
    );
}

#[test]
fn the_closed_loop_shows_its_joint_current_and_balance_plots() {
    let mut h = harness();
    h.run_steps(1);
    h.state_mut().set_scenario("ideal");
    for _ in 0..4 {
        h.state_mut().step_once();
    }
    h.run_steps(2);
    h.get_by_label("angle [deg]: reference, actual, UKF estimate");
    h.get_by_label("motor current / i_N (the limit is 2, Eq. 6.17)");
    h.get_by_label("balance y [m]: planned GCoM, actual GCoM, the ZMP the controller used");
    h.get_by_label("tracking error [deg]: this joint, and the largest of all joints");
    h.get_by_label("UKF estimate - truth [mrad]: this joint, and the largest of all joints");
    h.get_by_label_contains("CAN bus load at 250 Hz");
    // The telemetry exports as CSV, a row per control sample (4 steps of 50 ms at 250 Hz).
    let csv = h.state().telemetry_csv().expect("closed-loop telemetry");
    assert!(csv.starts_with("t_s,j02_right_ankle_roll_ref_rad"));
    assert_eq!(csv.lines().count(), 1 + 50, "{}", csv.lines().count());
    // The kinematic replay has no closed-loop plots.
    h.state_mut().set_scenario("walk");
    h.run_steps(2);
    assert!(
        h.query_by_label("motor current / i_N (the limit is 2, Eq. 6.17)")
            .is_none()
    );
}

#[test]
fn the_push_buttons_push_the_simulated_pelvis_and_only_a_closed_loop() {
    let pelvis_after = |push: Option<[f64; 2]>| {
        let mut h = harness();
        h.run_steps(1);
        h.state_mut().set_scenario("ideal");
        for _ in 0..4 {
            h.state_mut().step_once();
        }
        if let Some(p) = push {
            assert!(h.state_mut().push_pelvis(p), "{:?}", h.state().message);
        }
        for _ in 0..6 {
            h.state_mut().step_once();
        }
        h.state().scene().unwrap().pelvis_m
    };
    let still = pelvis_after(None);
    let pushed = pelvis_after(Some([30.0, 0.0]));
    // 30 N s on 64 kg: about 0.47 m/s; 0.3 s later the pelvis is centimetres further forward.
    assert!(pushed.x - still.x > 0.02, "{} vs {}", pushed.x, still.x);
    let mut h = harness();
    h.run_steps(1);
    h.state_mut().set_scenario("walk");
    assert!(!h.state_mut().push_pelvis([10.0, 0.0]));
    let msg = h.state().message.clone().unwrap_or_default();
    assert!(msg.contains("closed-loop"), "{msg}");
}

#[test]
fn the_pattern_panel_walks_a_limp_and_refuses_what_cannot_be_planned() {
    let mut h = harness();
    h.run_steps(2);
    h.get_by_label("Gait pattern (limping; docs/gait-analysis.md)")
        .click();
    h.run_steps(2);
    // Choose stiff knee, left, through the widgets; the severity slider stays at 0.5.
    h.get_by_label("Pattern").click();
    h.run_steps(2);
    h.get_by_label("stiff-knee").click();
    h.run_steps(2);
    h.get_by_label("left").click();
    h.run_steps(2);
    h.get_by_label("Walk this pattern").click();
    h.run_steps(2);
    assert_eq!(h.state().scenario(), "pattern:stiff-knee:left:0.5");
    assert_eq!(
        aaubot_core::trajectory::pattern::to_text(&h.state().gait().pattern),
        "stiff-knee:left:0.5"
    );
    assert!(h.state().message.is_none(), "{:?}", h.state().message);
    // Crouch at 1 has no gait within Table 7.2's limits: refused, the limp keeps walking.
    let err = h.state_mut().set_pattern("crouch:right:1").unwrap_err();
    assert!(err.contains("search A"), "{err}");
    assert_eq!(h.state().scenario(), "pattern:stiff-knee:left:0.5");
    assert!(
        h.state_mut()
            .set_pattern("limp:right:0.5")
            .unwrap_err()
            .contains("unknown")
    );
    // Back to healthy: the ideal scenario with the default gait.
    h.state_mut().set_pattern("healthy").unwrap();
    assert_eq!(h.state().scenario(), "ideal");
    assert!(h.state().gait().pattern.is_empty());
    assert_eq!(
        *h.state().gait(),
        aaubot_core::trajectory::GaitParams::default()
    );
}

#[test]
fn the_show_toggles_choose_what_the_view_draws() {
    let mut h = window_harness();
    h.run_steps(2);
    let start = h.state().layers();
    assert_eq!(start, aaubot_viewer::Layers::default());
    assert!(start.robot && start.shadow && !start.inertia_boxes && !start.frames);
    h.get_by_label("inertia boxes").click();
    h.get_by_label("frames").click();
    h.get_by_label("shadow").click();
    h.run_steps(2);
    let now = h.state().layers();
    assert!(
        now.inertia_boxes && now.frames && !now.shadow && now.robot,
        "{now:?}"
    );
}

fn phone_harness() -> Harness<'static, App> {
    Harness::builder()
        .with_size(egui::vec2(390.0, 844.0))
        .build_ui_state(|ui, app: &mut App| app.show(ui, 1.0 / 60.0), App::default())
}

#[test]
fn on_a_phone_the_controls_fold_into_a_drawer_under_the_view() {
    let mut h = phone_harness();
    h.run_steps(3);
    // Closed: the view has the screen but for the playback bar and the drawer's handle.
    assert!(!h.state().drawer_open());
    let [w, hgt] = h.state().view_request();
    assert!(
        w >= 370 && hgt > 650,
        "the view fills the phone's width and most of its height: {w}x{hgt}"
    );
    h.get_by_label("Play");
    h.get_by_label("Controls").click();
    h.run_steps(3);
    assert!(h.state().drawer_open());
    let [w2, h2] = h.state().view_request();
    assert!(
        w2 >= 370 && h2 > 250 && h2 < 450,
        "the open drawer takes the lower part; the view stays usable: {w2}x{h2}"
    );
    // The panels are in the drawer.
    h.get_by_label("Plots");
    h.get_by_label("Hide controls").click();
    h.run_steps(2);
    assert!(!h.state().drawer_open());
}

#[test]
fn the_help_overlay_lists_the_keys_and_the_keys_do_what_it_says() {
    let mut h = window_harness();
    h.run_steps(2);
    assert!(!h.state().help_open());
    h.key_press(egui::Key::Questionmark);
    h.run_steps(2);
    assert!(h.state().help_open());
    h.get_by_label("Keyboard and touch");
    for (key, _) in aaubot_viewer::app::SHORTCUTS {
        // "?" is also the view's button.
        assert!(h.get_all_by_label(key).count() >= 1, "{key} is listed");
    }
    h.get_by_label("scroll / pinch");
    h.key_press(egui::Key::Escape);
    h.run_steps(2);
    assert!(!h.state().help_open());
    // The "?" button over the view opens it too.
    h.get_by_label("?").click();
    h.run_steps(2);
    assert!(h.state().help_open());
    h.key_press(egui::Key::Escape);
    let before = h.state().layers();
    h.key_press(egui::Key::B);
    h.key_press(egui::Key::F);
    h.key_press(egui::Key::G);
    h.run_steps(2);
    let after = h.state().layers();
    assert_eq!(
        (after.inertia_boxes, after.frames, after.shadow),
        (!before.inertia_boxes, !before.frames, !before.shadow)
    );
    let follow = h.state().camera_view().unwrap();
    h.key_press(egui::Key::Num3);
    h.run_steps(2);
    let side = h.state().camera_view().unwrap();
    assert!(
        side.eye.y < side.target.y - 1.0,
        "3 is the side camera: {side:?}"
    );
    assert!((side.eye - follow.eye).length() > 0.5);
}

#[test]
fn a_pinch_zooms_the_view() {
    let mut h = window_harness();
    h.run_steps(2);
    let before = h.state().camera_view().unwrap();
    let d0 = (before.eye - before.target).length();
    h.state_mut().zoom_by(2.0);
    let closer = h.state().camera_view().unwrap();
    assert!(((closer.eye - closer.target).length() - 0.5 * d0).abs() < 1e-3 * d0);
    h.state_mut().zoom_by(f32::NAN);
    h.state_mut().zoom_by(0.0);
    assert_eq!(
        h.state().camera_view().unwrap(),
        closer,
        "bad factors are ignored"
    );
    // Through egui's input: a zoom event over the view.
    let centre = egui::pos2(300.0, 360.0);
    h.hover_at(centre);
    h.event(egui::Event::Zoom(0.5));
    h.run_steps(2);
    let farther = h.state().camera_view().unwrap();
    assert!((farther.eye - farther.target).length() > 1.5 * (closer.eye - closer.target).length());
}

#[test]
fn the_show_parameter_sets_the_layers_and_refuses_unknown_ones() {
    let mut app = App::default();
    app.set_param("show", "inertia,frames").unwrap();
    let l = app.layers();
    assert!(
        !l.robot && l.inertia_boxes && l.frames && !l.shadow,
        "{l:?}"
    );
    assert_eq!(app.get_param("show").unwrap(), "inertia,frames");
    let e = app.set_param("show", "robot,boxes").unwrap_err();
    assert!(e.contains("boxes") && e.contains("show"), "{e}");
    assert_eq!(app.layers(), l, "a refused value changes nothing");
}

#[test]
fn the_camera_parameter_moves_the_view_and_refuses_unknown_ones() {
    let mut app = App::default();
    assert_eq!(app.get_param("camera").unwrap(), "follow");
    app.set_param("camera", "front").unwrap();
    assert_eq!(app.get_param("camera").unwrap(), "front");
    let e = app.set_param("camera", "above").unwrap_err();
    assert!(e.contains("camera") && e.contains("above"), "{e}");
    assert_eq!(
        app.get_param("camera").unwrap(),
        "front",
        "a refused value changes nothing"
    );
}

#[test]
fn the_quality_parameter_chooses_how_the_view_is_drawn_and_refuses_unknown_ones() {
    use aaubot_viewer::draw_list::ViewQuality;
    let mut app = App::default();
    assert_eq!(app.get_param("quality").unwrap(), "auto");
    // auto: fast only on a software rasteriser; full and fast whatever the adapter.
    assert!(ViewQuality::Auto.fast_on(true) && !ViewQuality::Auto.fast_on(false));
    app.set_param("quality", "full").unwrap();
    assert_eq!(app.view_quality, ViewQuality::Full);
    assert!(!app.view_quality.fast_on(true));
    app.set_param("quality", " fast ").unwrap();
    assert!(app.view_quality.fast_on(false));
    let e = app.set_param("quality", "sharp").unwrap_err();
    assert!(e.contains("quality") && e.contains("sharp"), "{e}");
    assert_eq!(
        app.get_param("quality").unwrap(),
        "fast",
        "a refused value changes nothing"
    );
}

#[test]
fn the_app_draws_with_its_own_fonts() {
    // The harness starts with egui's default fonts; the app installs its subsets
    // (viewer::fonts) before any text of its first pass.
    let mut h = harness();
    h.run_steps(1);
    let ours = aaubot_viewer::fonts::definitions();
    let installed = h.ctx.fonts(|f| f.definitions().clone());
    assert!(
        installed == ours,
        "installed fonts: {:?}",
        installed.font_data.keys().collect::<Vec<_>>()
    );
}
