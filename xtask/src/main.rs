//! `cargo xtask test | bench | web`: the project's tasks, in Rust so they run wherever cargo does.
//!
//! - `test`: formatting, clippy with `-D warnings`, every test of the workspace, and a build of
//!   the core for a bare-metal target (`thumbv7em-none-eabihf`) proving it is `no_std`. Installs
//!   the rustup target and components when missing.
//!   Installs Mesa's CPU Vulkan driver (lavapipe) when no Vulkan driver is present, so the frame
//!   tests render the same way on every machine without a GPU.
//!   Then the Python package (`python.rs`), and the web page in headless Chromium: builds the site (`web`), installs Debian's
//!   `chromium` and `chromium-driver` when missing, serves the site and runs the browser test.
//! - `bless`: regenerates the reference frames in `tests/golden/` on purpose.
//! - `bench`: the criterion benches and `aaubot bench --json` (release).
//! - `browser`: only the browser stage of `test`.
//! - `python`: only the Python stage of `test`: a venv (maturin, pytest, numpy, ray, cma,
//!   pyarrow), `pip install ./python`, and pytest on `python/tests` (`python.rs`).
//! - `web [--build-only] [--port N]`: builds the browser page and serves it on 127.0.0.1
//!   (`web.rs`).

mod python;
mod wasm_size;
mod web;

use std::process::{Command, ExitCode};
use std::time::Instant;

const BARE_METAL: &str = "thumbv7em-none-eabihf";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("test") => test(),
        Some("bench") => bench(),
        Some("bless") => bless(),
        Some("web") => web::web(&args[1..]),
        Some("browser") => browser_test(),
        Some("python") => python::test(&python::debug_cli()),
        _ => Err("usage: cargo xtask test | bless | bench | web | browser | python".to_string()),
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
    run_env(program, args, &[])
}

/// [`run`] with extra environment variables.
fn run_env(program: &str, args: &[&str], env: &[(&str, &str)]) -> Result<(), String> {
    eprintln!("xtask: $ {program} {}", args.join(" "));
    let t = Instant::now();
    let mut cmd = Command::new(program);
    cmd.args(args).envs(env.iter().copied());
    if let Some(dir) = RUNTIME_DIR.get() {
        cmd.env("XDG_RUNTIME_DIR", dir);
    }
    let status = cmd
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

/// Installs lavapipe (Debian `mesa-vulkan-drivers`) when no Vulkan driver is registered and apt
/// is there. Without it wgpu falls back to OpenGL (llvmpipe), which also renders, slightly
/// differently; the reference frames are made with lavapipe.
fn ensure_software_vulkan() {
    let icd_dirs = ["/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d"];
    let has_driver = icd_dirs
        .iter()
        .any(|d| std::fs::read_dir(d).is_ok_and(|mut entries| entries.next().is_some()));
    if has_driver || output("apt-get", &["--version"]).is_none() {
        return;
    }
    if let Err(e) = apt_install(&["mesa-vulkan-drivers"]) {
        eprintln!("xtask: could not install lavapipe ({e}); frames will render with OpenGL");
    }
}

/// `apt-get install` of Debian `packages` (through sudo when not root).
fn apt_install(packages: &[&str]) -> Result<(), String> {
    if output("apt-get", &["--version"]).is_none() {
        return Err(format!("no apt-get to install {}", packages.join(" ")));
    }
    let sudo = output("id", &["-u"]).is_some_and(|u| u.trim() != "0");
    let install = |args: &[&str]| {
        if sudo {
            let mut all = vec!["apt-get"];
            all.extend_from_slice(args);
            run("sudo", &all)
        } else {
            run("apt-get", args)
        }
    };
    let mut args = vec!["install", "-y", "-qq"];
    args.extend_from_slice(packages);
    install(&["update", "-qq"]).and_then(|_| install(&args))
}

/// Headless Chromium and its WebDriver for the browser test (Debian 12: 27 s to install).
fn ensure_chromium() -> Result<(), String> {
    let has = |p: &str| output(p, &["--version"]).is_some();
    if has("chromium") && has("chromedriver") {
        return Ok(());
    }
    apt_install(&["chromium", "chromium-driver"])
}

/// The web page in headless Chromium (tests/tests/browser.rs): builds the site, serves it on
/// a free local port and runs the ignored browser test against it.
fn browser_test() -> Result<(), String> {
    let site = web::build()?;
    // The web crate is empty on the host: lint it for the browser too, as both builds of the
    // site are built (WebGL2 with the default features, WebGPU with `webgpu` alone); the
    // viewer's WebGL2 renderer is compiled only here.
    for features in [
        &[][..],
        &["--no-default-features", "--features", "webgpu"][..],
    ] {
        let mut args = vec![
            "clippy",
            "-p",
            "aaubot-web",
            "--target",
            "wasm32-unknown-unknown",
        ];
        args.extend_from_slice(features);
        args.extend_from_slice(&["--", "-D", "warnings"]);
        run("cargo", &args)?;
    }
    ensure_chromium()?;
    let url = web::serve_in_background(&site)?;
    // Absolute: the test runs in tests/, not here.
    let target = web::target_dir();
    let target = if target.is_absolute() {
        target
    } else {
        std::env::current_dir()
            .map_err(|e| e.to_string())?
            .join(target)
    };
    let out = target.join("browser");
    let out = out.to_string_lossy().into_owned();
    // The test runs in tests/: the site's path must not be relative to here.
    let site = std::env::current_dir()
        .map_err(|e| e.to_string())?
        .join(&site);
    run_env(
        "cargo",
        &[
            "test",
            "-p",
            "aaubot-tests",
            "--test",
            "browser",
            "--",
            "--ignored",
            "--nocapture",
            // One browser at a time: two software-rendering Chromiums on two cores crawl.
            "--test-threads=1",
        ],
        &[
            ("AAUBOT_WEB_URL", &url),
            ("AAUBOT_BROWSER_OUT", &out),
            ("AAUBOT_WEB_SITE", &site.to_string_lossy()),
        ],
    )?;
    eprintln!("xtask: browser screenshot and figures in {out}");
    Ok(())
}

/// A private runtime folder for the children (set only where none exists) silences a harmless
/// lavapipe warning.
static RUNTIME_DIR: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();

fn ensure_runtime_dir() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    let dir = std::env::temp_dir().join("aaubot-xdg-runtime");
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        let _ = RUNTIME_DIR.set(dir);
    }
}

fn bless() -> Result<(), String> {
    ensure_software_vulkan();
    ensure_runtime_dir();
    run_env(
        "cargo",
        &["test", "-p", "aaubot-tests", "--test", "frames"],
        &[("AAUBOT_BLESS", "1")],
    )?;
    eprintln!("xtask: reference frames rewritten in tests/golden/; look at them, then commit");
    Ok(())
}

fn test() -> Result<(), String> {
    let t = Instant::now();
    ensure_toolchain()?;
    ensure_software_vulkan();
    ensure_runtime_dir();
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
    python::test(&python::debug_cli())?;
    browser_test()?;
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
