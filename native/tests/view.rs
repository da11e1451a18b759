//! `aaubot view` as a process (winit wants the main thread): without a display it says so and
//! fails cleanly; under Xvfb (when `xvfb-run` is installed, as `.ci/run` does) it opens the
//! window, draws frames and closes.

use std::process::Command;

const AAUBOT: &str = env!("CARGO_BIN_EXE_aaubot");

#[test]
fn without_a_display_view_explains_and_exits() {
    let out = Command::new(AAUBOT)
        .args(["view", "--frames", "5"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("needs a display") && err.contains("aaubot render"),
        "{err}"
    );
}

#[test]
fn under_xvfb_view_draws_frames_and_closes() {
    if Command::new("xvfb-run").arg("--help").output().is_err() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install xvfb (apt-get install xvfb xauth)"
        );
        eprintln!("skipped: xvfb-run not installed");
        return;
    }
    let out = Command::new("xvfb-run")
        .args([
            "-a",
            "-s",
            "-screen 0 1280x800x24",
            AAUBOT,
            "view",
            "--scenario",
            "stand",
            "--frames",
            "20",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("20 frames drawn"), "{stdout}");
}
