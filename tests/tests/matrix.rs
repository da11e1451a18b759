//! `aaubot matrix`, reduced to what a test run affords (the ideal scenario and Appendix E at
//! 250 Hz, seeds 1-2, one cycle: 4 runs of 30 s): every point is there, in order, and each is the
//! same run `aaubot run` makes for its seed and rate. The full matrix (the 8 scenarios, seeds
//! 1-10, 250/400/500 Hz, 3 cycles) is the command's default and its figures are in
//! docs/control.md.

use aaubot_tests::aaubot;
use serde_json::Value;

#[test]
fn the_matrix_runs_every_point_and_agrees_with_run() {
    let (code, out, err) = aaubot(&[
        "matrix",
        "--scenarios",
        "ideal,independent-joint",
        "--seeds",
        "1-2",
        "--rates",
        "250",
        "--cycles",
        "1",
        "--json",
        "-",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        err.matches("matrix ").count(),
        4,
        "a progress line per point: {err}"
    );
    let points: Vec<Value> = serde_json::from_str(&out).unwrap();
    let order: Vec<(String, u64)> = points
        .iter()
        .map(|p| {
            (
                p["scenario"].as_str().unwrap().to_string(),
                p["seed"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        order,
        [
            ("ideal".to_string(), 1),
            ("ideal".to_string(), 2),
            ("independent-joint".to_string(), 1),
            ("independent-joint".to_string(), 2)
        ]
    );
    for p in &points {
        let fell = !p["fall"].is_null();
        if p["pass"].as_bool().unwrap() {
            assert!(
                !fell && (p["seconds"].as_f64().unwrap() - 30.0).abs() < 1e-6,
                "{p}"
            );
        }
        // The same run as `aaubot run` with that seed and rate.
        let seed = p["seed"].to_string();
        let (code, report, err) = aaubot(&[
            "run",
            "--scenario",
            p["scenario"].as_str().unwrap(),
            "--seed",
            &seed,
            "--seconds",
            "30",
            "--json",
            "-",
        ]);
        assert_eq!(code, 0, "{err}");
        let r: Value = serde_json::from_str(&report).unwrap();
        assert_eq!(r["completed"], p["pass"], "{p}");
        assert_eq!(
            r["max_tracking_error_deg_all"], p["max_tracking_error_deg"],
            "{p}"
        );
        assert_eq!(r["seconds"], p["seconds"], "{p}");
        let limit = r["min_joint_limit_margin_rad"]
            .as_f64()
            .unwrap()
            .to_degrees();
        assert_eq!(
            p["min_joint_limit_margin_deg"].as_f64().unwrap(),
            limit,
            "{p}"
        );
        for key in ["landings", "heel_strikes", "lift_offs", "toe_offs"] {
            assert_eq!(r[key], p[key], "{key}: {p}");
        }
    }
}

#[test]
fn the_matrix_prints_a_table_and_refuses_bad_axes() {
    let (code, out, err) = aaubot(&[
        "matrix",
        "--scenarios",
        "ideal",
        "--seeds",
        "3",
        "--rates",
        "400",
        "--cycles",
        "1",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("ideal") && out.contains("400Hz") && out.contains("of 1 points pass"),
        "{out}"
    );
    for (option, value) in [
        ("--scenarios", "walk"),
        ("--seeds", "5-1"),
        ("--seeds", "x"),
        ("--rates", "50"),
        ("--cycles", "0"),
    ] {
        let (code, _, err) = aaubot(&["matrix", option, value]);
        assert_eq!(code, 2, "{option} {value}: {err}");
        assert!(err.contains(option), "{option} {value}: {err}");
    }
}
