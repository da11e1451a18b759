//! The real `aaubot` binary, as a user runs it: exit codes and output streams.

use std::process::Command;

fn aaubot(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_aaubot"))
        .args(args)
        .output()
        .expect("run aaubot")
}

#[test]
fn model_json_on_stdout_exit_zero() {
    let out = aaubot(&["model", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    assert!((v["total_mass_kg"].as_f64().unwrap() - 64.2).abs() < 1e-9);
}

#[test]
fn usage_errors_exit_two_with_a_message_on_stderr() {
    let out = aaubot(&["inspect", "--q", "0,0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("error:") && err.contains("19"), "{err}");
    let out = aaubot(&[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("usage"));
}

/// Commands that draw nothing need no GPU or window stack at run time: the binary links none
/// (wgpu and winit load Vulkan, GL and the display libraries when a window or an adapter is
/// made), and `aaubot model` runs with no display and no Vulkan loader to find.
#[test]
fn the_binary_links_no_gpu_or_window_library() {
    let Ok(out) = Command::new("ldd")
        .arg(env!("CARGO_BIN_EXE_aaubot"))
        .output()
    else {
        eprintln!("skipped: no ldd");
        return;
    };
    let linked = String::from_utf8_lossy(&out.stdout).to_lowercase();
    for lib in [
        "vulkan",
        "libgl",
        "libegl",
        "libx11",
        "wayland",
        "xkbcommon",
        "libxcb",
    ] {
        assert!(!linked.contains(lib), "the binary links {lib}:\n{linked}");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_aaubot"))
        .args(["model", "--json"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env("VK_ICD_FILENAMES", "/nonexistent")
        .env("LD_LIBRARY_PATH", "/nonexistent")
        .output()
        .expect("run aaubot");
    assert!(out.status.success());
}
