//! Our floating-base dynamics against MuJoCo's on the exported MJCF (tests/mujoco_check.py): the
//! joint block of the mass matrix, the gravity and the Coriolis terms, at random postures and
//! rates. MuJoCo comes from PyPI (`pip install mujoco`, done by `.ci/run`); without it the test
//! fails in CI (`CI` set) and is skipped with a message elsewhere.

use aaubot_tests::{aaubot, scratch_dir};
use serde_json::{Value, json};
use std::io::Write;
use std::process::{Command, Stdio};

fn mujoco_available() -> bool {
    Command::new("python3")
        .args(["-c", "import mujoco"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

#[test]
fn dynamics_agree_with_mujoco() {
    if !mujoco_available() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install MuJoCo (python3 -m pip install mujoco)"
        );
        eprintln!("skipped: python3 with mujoco not found (pip install mujoco)");
        return;
    }
    let dir = scratch_dir("mujoco");
    let mjcf = dir.join("aaubot1.xml");
    assert_eq!(
        aaubot(&["export", "mjcf", "-o", mjcf.to_str().unwrap()]).0,
        0
    );
    let mut state: u64 = 0x5DEECE66D;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut cases = Vec::new();
    for _ in 0..10 {
        let q: Vec<f64> = (0..19).map(|_| 0.8 * next()).collect();
        let qd: Vec<f64> = (0..19).map(|_| 2.0 * next()).collect();
        let qs = q.iter().map(f64::to_string).collect::<Vec<_>>().join(",");
        let qds = qd.iter().map(f64::to_string).collect::<Vec<_>>().join(",");
        let (code, out, err) = aaubot(&[
            "inspect", "--frame", "floating", "--json", "--q", &qs, "--qd", &qds,
        ]);
        assert_eq!(code, 0, "{err}");
        let v: Value = serde_json::from_str(&out).unwrap();
        cases.push(json!({ "q": q, "qd": qd, "coordinates": v["coordinates"], "mass_matrix": v["mass_matrix"], "gravity": v["gravity"], "coriolis": v["coriolis"] }));
    }
    let job = json!({ "mjcf": mjcf, "cases": cases });
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/mujoco_check.py");
    let mut child = Command::new("python3")
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(job.to_string().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let report = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "MuJoCo disagrees: {report} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("MuJoCo relative differences: {report}");
}
