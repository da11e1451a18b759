//! `cargo xtask test | bench | web`: the project's tasks, in Rust so they run wherever cargo does.
//!
//! - `test`: formatting, clippy with `-D warnings`, every test of the workspace, and a build of
//!   the core for a bare-metal target (`thumbv7em-none-eabihf`) proving it is `no_std`. Installs
//!   the rustup target and components when missing.
//! - `bench`: the criterion benches and `aaubot bench --json` (release).
//! - `web`: the browser page (arrives with the Web issue).

use std::process::{Command, ExitCode};
use std::time::Instant;

const BARE_METAL: &str = "thumbv7em-none-eabihf";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("test") => test(),
        Some("bench") => bench(),
        Some("web") => Err("`cargo xtask web` (build and serve the browser page) arrives with the Web issue; \
                            until then use the `aaubot` CLI: cargo run --release -p aaubot-native -- help"
            .to_string()),
        _ => Err("usage: cargo xtask test | bench | web".to_string()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Runs a command, echoing it, and fails with its name if it fails.
fn run(program: &str, args: &[&str]) -> Result<(), String> {
    eprintln!("xtask: $ {program} {}", args.join(" "));
    let t = Instant::now();
    let status = Command::new(program)
        .args(args)
        .status()
        .map_err(|e| format!("cannot start {program}: {e}"))?;
    eprintln!("xtask:   ({:.1} s)", t.elapsed().as_secs_f64());
    if status.success() {
        Ok(())
    } else {
        Err(format!("`{program} {}` failed ({status})", args.join(" ")))
    }
}

fn output(program: &str, args: &[&str]) -> Option<String> {
    let out = Command::new(program).args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Adds the rustup pieces the checks need, when rustup manages the toolchain.
fn ensure_toolchain() -> Result<(), String> {
    let Some(installed) = output("rustup", &["target", "list", "--installed"]) else {
        eprintln!(
            "xtask: rustup not found; assuming the toolchain has {BARE_METAL}, clippy and rustfmt"
        );
        return Ok(());
    };
    if !installed.lines().any(|l| l.trim() == BARE_METAL) {
        run("rustup", &["target", "add", BARE_METAL])?;
    }
    let components = output("rustup", &["component", "list", "--installed"]).unwrap_or_default();
    for c in ["clippy", "rustfmt"] {
        if !components.lines().any(|l| l.starts_with(c)) {
            run("rustup", &["component", "add", c])?;
        }
    }
    Ok(())
}

fn test() -> Result<(), String> {
    let t = Instant::now();
    ensure_toolchain()?;
    run("cargo", &["fmt", "--all", "--check"])?;
    run(
        "cargo",
        &[
            "clippy",
            "--workspace",
            "--all-targets",
            "--",
            "-D",
            "warnings",
        ],
    )?;
    run("cargo", &["test", "--workspace"])?;
    run(
        "cargo",
        &[
            "build",
            "-p",
            "aaubot-core",
            "--no-default-features",
            "--target",
            BARE_METAL,
        ],
    )?;
    eprintln!(
        "xtask: all checks passed in {:.0} s",
        t.elapsed().as_secs_f64()
    );
    Ok(())
}

fn bench() -> Result<(), String> {
    run(
        "cargo",
        &["bench", "-p", "aaubot-native", "--bench", "model"],
    )?;
    run(
        "cargo",
        &[
            "run",
            "--release",
            "-p",
            "aaubot-native",
            "--",
            "bench",
            "--json",
        ],
    )
}
