//! The Python package (`python/`): a venv with what its tests need, the package built and
//! installed by `pip install ./python` (maturin as the PEP 517 backend), and its pytest suite
//! (which compares it with the CLI the workspace tests built).

use crate::{output, run, run_env};
use std::path::{Path, PathBuf};

/// What the package's tests import besides the package (PyPI names). Ray is the distributed
/// sweep engine, cma the tuner, pyarrow the Parquet writer, matplotlib the examples' plots,
/// ezc3d the independent reader of the C3D files `aaubot export c3d` writes.
const TEST_PACKAGES: &[&str] = &[
    "maturin>=1.7,<2",
    "pytest>=7",
    "numpy>=1.23",
    "ray>=2.9",
    "cma>=3.3",
    "pyarrow>=12",
    "matplotlib>=3.6",
    "ezc3d>=1.5",
];

/// The venv's folder: beside the build outputs, so a fresh clone makes its own.
fn venv_dir() -> PathBuf {
    absolute(&crate::web::target_dir()).join("aaubot-pyvenv")
}

fn absolute(p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().map_or_else(|_| p.to_path_buf(), |d| d.join(p))
    }
}

/// Makes the venv and installs the test packages (once; pip skips what is there).
fn ensure_venv() -> Result<PathBuf, String> {
    let venv = venv_dir();
    let python = venv.join("bin").join("python3");
    if !python.exists() {
        let dir = venv.to_string_lossy().into_owned();
        if run("python3", &["-m", "venv", &dir]).is_err() {
            // Debian splits venv out of its python3.
            crate::apt_install(&["python3-venv"])?;
            run("python3", &["-m", "venv", &dir])?;
        }
    }
    let py = python.to_string_lossy().into_owned();
    let probe = "import maturin, pytest, numpy, ray, cma, pyarrow, matplotlib, ezc3d";
    if output(&py, &["-c", probe]).is_none() {
        let mut args = vec!["-m", "pip", "install", "-q"];
        args.extend_from_slice(TEST_PACKAGES);
        run(&py, &args)?;
    }
    Ok(python)
}

/// Formatting and clippy of the extension crate (outside the root workspace: it links against
/// the Python that imports it), its build and install, and its tests. `cli` is the `aaubot`
/// binary the tests compare against.
pub fn test(cli: &Path) -> Result<(), String> {
    let python = ensure_venv()?;
    let py = python.to_string_lossy().into_owned();
    let manifest = "python/Cargo.toml";
    run("cargo", &["fmt", "--manifest-path", manifest, "--check"])?;
    // The venv first on PATH: maturin's build hook runs the `maturin` command.
    let bin = python.parent().map(Path::to_path_buf).unwrap_or_default();
    let path = std::env::var("PATH").unwrap_or_default();
    let path = format!("{}:{path}", bin.to_string_lossy());
    let pyo3 = [("PYO3_PYTHON", py.as_str()), ("PATH", path.as_str())];
    run_env(
        "cargo",
        &[
            "clippy",
            "--manifest-path",
            manifest,
            "--",
            "-D",
            "warnings",
        ],
        &pyo3,
    )?;
    // The install the README gives, with the venv's maturin (no download per run).
    run_env(
        &py,
        &[
            "-m",
            "pip",
            "install",
            "-q",
            "--no-build-isolation",
            "--force-reinstall",
            "--no-deps",
            "./python",
        ],
        &pyo3,
    )?;
    let cli = absolute(cli).to_string_lossy().into_owned();
    // From the tests' folder, so `import aaubot` finds the installed package, not the source.
    run_env(
        &py,
        &[
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "python/tests",
        ],
        &[
            ("AAUBOT_BIN", cli.as_str()),
            ("RAY_DISABLE_USAGE_STATS", "1"),
            ("PATH", path.as_str()),
        ],
    )
}

/// The CLI binary `cargo test --workspace` built.
pub fn debug_cli() -> PathBuf {
    crate::web::target_dir().join("debug").join("aaubot")
}
