//! `aaubot gait-report` (issue 19): the healthy gait against itself scores zero and is
//! symmetric; a stiff knee scores above it, most on its own side's knee; the antalgic gait
//! shows its short stance in the symmetry index; the files are whole (JSON parses, PNGs
//! decode, the HTML page needs nothing outside itself).

use aaubot_tests::{aaubot, scratch_dir};
use serde_json::Value;

fn report(pattern: Option<&str>, name: &str) -> (Value, std::path::PathBuf) {
    report_at(pattern, name, "1")
}

/// [`report`] at sensor seeds `seeds` (`--seeds`).
fn report_at(pattern: Option<&str>, name: &str, seeds: &str) -> (Value, std::path::PathBuf) {
    let dir = scratch_dir(name);
    let out = dir.to_string_lossy().into_owned();
    let mut args = vec!["gait-report", "--seeds", seeds, "--out", &out];
    if let Some(p) = pattern {
        args.extend(["--pattern", p]);
    }
    let (code, _, err) = aaubot(&args);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("gait profile score"), "{err}");
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    (json, dir)
}

/// Runs the app's gait analysis of the default scenario (the healthy gait, which is its own
/// reference) to the end, as the page's frames do; its report and C3D file.
fn app_analysis() -> (Value, Vec<u8>) {
    use aaubot_viewer::app::App;
    let mut app = App::with_config(aaubot_core::config::Config::for_scenario("ideal"));
    app.start_gait_analysis();
    let job = app.gait_analysis().expect("started");
    assert_eq!(job.state(), "walking", "{}", job.progress().1);
    let mut last = 0.0;
    for _ in 0..10_000 {
        app.advance_gait_analysis(0.5);
        let job = app.gait_analysis().unwrap();
        let (fraction, what) = job.progress();
        if job.state() != "walking" {
            break;
        }
        assert!(
            fraction >= last && fraction < 1.0,
            "{fraction} after {last}: {what}"
        );
        last = fraction;
    }
    let job = app.gait_analysis().unwrap();
    let files = job
        .files()
        .unwrap_or_else(|| panic!("{}", job.progress().1));
    (
        serde_json::from_str(&files.json).unwrap(),
        files.c3d.clone(),
    )
}

/// The C3D header (words of 16 bits, little-endian: Intel): 16 markers, 12 analog channels
/// (two platforms), two cycles and a second of frames at 250 Hz.
fn check_c3d_header(c3d: &[u8]) {
    let word = |w: usize| i16::from_le_bytes([c3d[2 * w], c3d[2 * w + 1]]);
    assert_eq!(c3d[1], 0x50, "the C3D key byte");
    assert_eq!(word(1), 16, "markers");
    assert_eq!(word(2), 12, "analog channels per frame");
    let frames = i32::from(word(4)) - i32::from(word(3)) + 1;
    assert_eq!(frames, (61.0f64 * 250.0) as i32, "frames");
    let rate = f32::from_le_bytes(c3d[20..24].try_into().unwrap());
    assert_eq!(rate, 250.0);
    // The data section is the frames' points and analog values as floats (4 bytes each).
    let data = frames as usize * (16 * 4 + 12) * 4;
    assert!(c3d.len() >= data, "{} bytes for {data} of data", c3d.len());
}

fn gvs(r: &Value, key: &str) -> [f64; 2] {
    let row = r["gait_variable_scores_deg"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v[0] == key)
        .unwrap();
    [row[1][0].as_f64().unwrap(), row[1][1].as_f64().unwrap()]
}

#[test]
fn healthy_against_itself_and_a_stiff_knee_against_healthy() {
    let (h, dir) = report(None, "gait-report-healthy");
    assert_eq!(h["pattern"], "healthy");
    // The same walk as its reference: every score is zero.
    assert_eq!(h["gait_profile_score_deg"].as_f64().unwrap(), 0.0);
    // Table 7.3: 0.01 m/s, two steps in 30 s (4 steps/min), within the events' jitter.
    let speed = h["speed_mps"].as_f64().unwrap();
    assert!((speed - 0.01).abs() < 0.001, "{speed}");
    let cadence = h["cadence_steps_per_min"].as_f64().unwrap();
    assert!((cadence - 4.0).abs() < 0.2, "{cadence}");
    for side in 0..2 {
        let p = &h["parameters"][side];
        let stance = p["stance_percent"].as_f64().unwrap();
        let swing = p["swing_percent"].as_f64().unwrap();
        assert!((stance + swing - 100.0).abs() < 1e-9);
        // Static walking: a long stance (the thesis's 9 s single support of a 30 s cycle is
        // 30 % swing).
        assert!((60.0..80.0).contains(&stance), "{stance}");
        let stride = p["stride_length_m"].as_f64().unwrap();
        assert!((stride - 0.3).abs() < 0.02, "stride {stride}");
    }
    let si = h["symmetry_index_percent"]["stance"].as_f64().unwrap();
    assert!(si < 5.0, "healthy stance symmetry {si}");
    // The files: PNGs decode to their size, the page embeds them and loads nothing else.
    for (name, w) in [
        ("kinematics.png", 960),
        ("kinetics.png", 960),
        ("moments.png", 960),
    ] {
        let file = std::fs::File::open(dir.join(name)).unwrap();
        let reader = png::Decoder::new(std::io::BufReader::new(file))
            .read_info()
            .unwrap();
        assert_eq!(reader.info().width, w);
    }
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert_eq!(html.matches("data:image/png;base64,").count(), 3);
    // Inverse dynamics: the measured contact forces account for the motion (the base's
    // residual, median under 2 % of body weight, the accuracy of a force plate; the spikes at
    // contact changes within a control sample stay under 10 % in 95 % of the samples), and the
    // stance knee carries a moment of the order of body weight x a few centimetres.
    let res: Vec<f64> = h["inverse_dynamics_residual_of_weight"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(res[0] < 0.02 && res[1] < 0.10, "{res:?}");
    let knee = &h["joint_moments_nm_per_kg"][1][1][0];
    let peak = knee
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap().abs())
        .fold(0.0, f64::max);
    assert!((0.1..3.0).contains(&peak), "knee moment peak {peak} N m/kg");
    assert!(!html.contains("http://") && !html.contains("https://") && !html.contains("src=\"/"));

    // The app's gait analysis (the page's and the desktop window's panel) is the same report:
    // walked a slice at a time in the background, the same numbers to the last digit.
    let (app_report, c3d) = app_analysis();
    assert_eq!(
        app_report, h,
        "the app's report differs from aaubot gait-report's"
    );
    check_c3d_header(&c3d);

    // The stiff knee at the report's default seeds (1-3; its curves are their mean): one seed
    // is an anecdote. Seed 1 alone puts the right knee's score at 4.03 deg against the left's
    // 2.31 (the left stance of that walk wobbles), seeds 2 and 3 at 4.21 / 0.73 and 4.13 / 0.80.
    let (s, _) = report_at(
        Some("stiff-knee:right:0.5"),
        "gait-report-stiff-knee",
        "1-3",
    );
    assert_eq!(s["pattern"], "stiff-knee:right:0.5");
    let gps = s["gait_profile_score_deg"].as_f64().unwrap();
    assert!(gps > 1.0, "{gps}");
    let knee = gvs(&s, "knee_flexion");
    assert!(
        knee[0] > 2.0 * knee[1],
        "the right knee differs most: {knee:?}"
    );
    let obliquity = gvs(&s, "pelvic_obliquity");
    assert!(obliquity[0] > 0.3, "the hike: {obliquity:?}");
}

#[test]
fn the_antalgic_gait_is_asymmetric_in_stance_and_bad_arguments_are_refused() {
    let (a, _) = report(Some("antalgic:left:0.5"), "gait-report-antalgic");
    let [r, l] = [0, 1].map(|s| a["parameters"][s]["stance_percent"].as_f64().unwrap());
    // The painful left side stands less.
    assert!(l < r - 3.0, "stance R {r} L {l}");
    assert!(a["symmetry_index_percent"]["stance"].as_f64().unwrap() > 4.0);
    let (code, _, err) = aaubot(&[
        "gait-report",
        "--pattern",
        "limp:left:0.5",
        "--out",
        "/tmp/x",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--pattern") && err.contains("unknown"),
        "{err}"
    );
    let (code, _, err) = aaubot(&["gait-report"]);
    assert_eq!(code, 2);
    assert!(err.contains("--out"), "{err}");
}
