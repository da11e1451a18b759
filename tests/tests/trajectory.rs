//! The trajectory commands end to end: search determinism across thread counts, the JSON
//! summary, CSV and plots.

use aaubot_tests::{aaubot, scratch_dir};
use serde_json::Value;

fn search(threads: &str, dir: &std::path::Path) -> Value {
    let path = dir.join(format!("search-{threads}.json"));
    let (code, out, err) = aaubot(&[
        "search",
        "--grid",
        "c",
        "--rate",
        "10",
        "--threads",
        threads,
        "--json",
        path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("valid") && out.contains("Table 7.3"), "{out}");
    assert!(
        err.contains("3150/3150"),
        "progress bar reaches the end: {err}"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn search_is_deterministic_in_any_thread_count_and_reports_its_summary() {
    let dir = scratch_dir("search");
    let (one, two) = (search("1", &dir), search("2", &dir));
    assert_eq!(
        one["variants"], two["variants"],
        "same results with 1 and 2 threads"
    );
    assert_eq!(one["best"], two["best"]);
    assert_eq!(one["total"], 3150);
    let valid = one["valid"].as_u64().unwrap();
    assert!(valid > 0 && valid < 3150);
    let invalid = &one["invalid"];
    let sum = invalid["reach"].as_u64().unwrap()
        + invalid["angle"].as_u64().unwrap()
        + invalid["margin"].as_u64().unwrap();
    assert_eq!(valid + sum, 3150);
    let best = &one["best"];
    for key in [
        "pelvis_height_min_m",
        "pelvis_height_rise_m",
        "pelvis_x_movement_m",
        "pelvis_y_factor",
        "torso_roll_max_rad",
        "min_margin_m",
    ] {
        assert!(best[key].as_f64().is_some(), "best.{key}");
    }
    assert!(best["min_margin_m"].as_f64().unwrap() > 0.0);
    assert!(one["seconds"].as_f64().unwrap() >= 0.0);
    // Invalid variants say which condition failed and when.
    let bad = one["variants"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["valid"] == false)
        .unwrap();
    assert!(["reach", "angle", "margin"].contains(&bad["invalid_condition"].as_str().unwrap()));
    assert!(bad["invalid_time_s"].as_f64().is_some());
}

#[test]
fn search_refuses_unknown_grids() {
    let (code, _, err) = aaubot(&["search", "--grid", "z"]);
    assert_eq!(code, 2);
    assert!(err.contains("a, b or c"), "{err}");
}

#[test]
fn trajectory_writes_csv_and_the_figures() {
    let dir = scratch_dir("trajectory");
    let csv = dir.join("ref.csv");
    let plots = dir.join("plots");
    let (code, out, err) = aaubot(&[
        "trajectory",
        "--rate",
        "50",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        plots.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("gait: valid"), "{out}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 2 + 19 + 19 + 3);
    assert_eq!(lines.count(), 1500, "30 s at 50 Hz");
    for name in ["joint_angles", "stability_margin", "gcom_path", "keyframes"] {
        let bytes = std::fs::read(plots.join(format!("{name}.png"))).unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert!(
            info.width >= 800 && info.height >= 350,
            "{name}: {}x{}",
            info.width,
            info.height
        );
        let ink = buf.chunks(3).filter(|p| p != &[255, 255, 255]).count();
        assert!(ink > 2000, "{name} is not blank ({ink} inked pixels)");
    }
    // A gait that cannot be walked is reported with its reason, and still plotted.
    let gait = dir.join("low.json");
    std::fs::write(
        &gait,
        r#"{"pelvis_height_min_m": 0.74, "pelvis_height_rise_m": 0.03}"#,
    )
    .unwrap();
    let (code, out, _) = aaubot(&[
        "trajectory",
        "--gait",
        gait.to_str().unwrap(),
        "--rate",
        "20",
        "--json",
    ]);
    assert_eq!(code, 0);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["valid"], false);
    assert!(
        v["verdict"].as_str().unwrap().contains("V_a"),
        "{}",
        v["verdict"]
    );
    // Bad gait files name the field.
    std::fs::write(&gait, r#"{"pelvis_height_min_m": "high"}"#).unwrap();
    let (code, _, err) = aaubot(&["trajectory", "--gait", gait.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("pelvis_height_min_m"), "{err}");
}

#[test]
fn search_b_reports_heights_failures_and_draws_figure_7_5() {
    let dir = scratch_dir("search-b");
    let path = dir.join("b.json");
    let (code, out, err) = aaubot(&[
        "search",
        "--grid",
        "b",
        "--rate",
        "20",
        "--plot",
        dir.to_str().unwrap(),
        "--json",
        path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("valid by min pelvis height: 0.78 m"), "{out}");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(v["total"], 693);
    assert_eq!(v["thesis"], true);
    let heights = v["valid_by_height"].as_array().unwrap();
    assert_eq!(heights.len(), 1);
    assert_eq!(heights[0]["valid"], v["valid"]);
    // Every invalid variant is counted once under its first failure.
    let failed: u64 = v["failures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["count"].as_u64().unwrap())
        .sum();
    assert_eq!(failed + v["valid"].as_u64().unwrap(), 693);
    // Table 7.3's sideways values come back as search B's best.
    assert_eq!(v["best"]["pelvis_y_factor"], 1.12);
    let png = std::fs::read(dir.join("search_b.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

#[test]
fn search_json_to_standard_output_is_json_alone_and_writes_no_file() {
    // `--json -` (as `aaubot run --json -`): standard output is the JSON, the summary goes to
    // standard error, and no file named "-" appears (it used to).
    let (code, out, err) = aaubot(&["search", "--grid", "b", "--rate", "5", "--json", "-"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).expect("standard output is one JSON document");
    assert_eq!(
        (v["grid"].as_str(), v["total"].as_u64()),
        (Some("B"), Some(693))
    );
    assert!(err.contains("valid") && err.contains("search B"), "{err}");
    assert!(!std::path::Path::new("-").exists(), "no file named -");
}
