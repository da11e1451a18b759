//! `aaubot view`: the app in a desktop window. The window, its event loop and the 3-D view are
//! the shared eframe app (`aaubot_viewer::eframe_app`), the same one the web page starts: the
//! app lays itself out (`App::show`), controls on the right, the 3-D view in the middle. Needs a
//! display (X11 or Wayland); without one it says so and exits.

use aaubot_viewer::CameraPreset;
use aaubot_viewer::app::App;

/// Opens the window on `app` and runs until it is closed (or after `exit_after` frames, for
/// smoke tests). Returns the number of frames drawn.
pub fn run_window(
    mut app: App,
    camera: CameraPreset,
    exit_after: Option<u64>,
) -> Result<u64, String> {
    app.set_camera(camera);
    aaubot_viewer::eframe_app::run_native(app, exit_after)
}
