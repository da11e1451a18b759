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
