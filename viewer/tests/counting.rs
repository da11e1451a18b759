//! A slider change validates once and builds its run once (issue 14): the page and the desktop
//! app change one key of the configuration, `Config::set` validates it at its type, and the
//! closed loop (LQR design, UKF set-up) is built once and kept. Counted by the core's process
//! counters, so this file holds one test (its own process).

use aaubot_core::config::Config;
use aaubot_viewer::app::App;

#[test]
fn a_slider_change_validates_once_and_builds_the_run_once() {
    let mut app = App::with_config(Config::default());
    assert_eq!(app.scenario(), "ideal");
    let key = "control/balance/kp_rad_per_m/1";
    let (validated, built) = (
        aaubot_core::control::validations(),
        aaubot_core::sim::closed_loops_built(),
    );
    app.set_param(key, "3.1").unwrap();
    assert_eq!(aaubot_core::control::validations() - validated, 1);
    assert_eq!(aaubot_core::sim::closed_loops_built() - built, 1);
    assert_eq!(app.get_param(key).unwrap(), 3.1);
    assert!(app.scene().is_some(), "the new run's first scene is shown");
    // A refused value validates once and builds nothing; the run shown stays.
    let (validated, built) = (
        aaubot_core::control::validations(),
        aaubot_core::sim::closed_loops_built(),
    );
    let err = app.set_param(key, "-1").unwrap_err();
    assert!(err.contains("kp_rad_per_m/1"), "{err}");
    assert_eq!(aaubot_core::control::validations() - validated, 1);
    assert_eq!(aaubot_core::sim::closed_loops_built() - built, 0);
    assert_eq!(app.get_param(key).unwrap(), 3.1);
    // A preset: one validation of its control section, one build.
    let preset = app.preset_json();
    let (validated, built) = (
        aaubot_core::control::validations(),
        aaubot_core::sim::closed_loops_built(),
    );
    app.load_preset(&preset).unwrap();
    assert_eq!(aaubot_core::control::validations() - validated, 1);
    assert_eq!(aaubot_core::sim::closed_loops_built() - built, 1);
}
