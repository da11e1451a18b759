//! The `aaubot` command line, end to end (in-process, through the binary's entry point).

use aaubot_tests::{aaubot, scratch_dir};
use serde_json::Value;

#[test]
fn model_json_has_the_documented_keys_and_reads_back() {
    let (code, out, err) = aaubot(&["model", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert!((v["total_mass_kg"].as_f64().unwrap() - 64.2).abs() < 1e-9);
    assert_eq!(v["com_zero_pose_ssp_r"].as_array().unwrap().len(), 3);
    assert_eq!(v["com_zero_pose_pelvis"].as_array().unwrap().len(), 3);
    let joints = v["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 19);
    for key in [
        "number",
        "name",
        "axis",
        "lower_rad",
        "upper_rad",
        "gear_ratio",
    ] {
        assert!(joints.iter().all(|j| !j[key].is_null()), "joints[].{key}");
    }
    assert_eq!(joints[3]["gear_ratio"].as_f64(), Some(133.0));
    assert_eq!(v["links"].as_array().unwrap().len(), 20);

    // The output is a valid --params file and reproduces itself.
    let dir = scratch_dir("model");
    let path = dir.join("model.json");
    std::fs::write(&path, &out).unwrap();
    let (code, again, err) = aaubot(&["model", "--json", "--params", path.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(again, out);
}

#[test]
fn edited_params_change_the_model_and_bad_ones_name_the_field() {
    let (_, out, _) = aaubot(&["model", "--json"]);
    let mut v: Value = serde_json::from_str(&out).unwrap();
    let dir = scratch_dir("params");

    // Heavier torso: more total mass.
    v["params"]["links"][17]["mass_kg"] = serde_json::json!(13.681);
    let path = dir.join("heavy.json");
    std::fs::write(&path, v["params"].to_string()).unwrap();
    let (code, out, err) = aaubot(&["model", "--json", "--params", path.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let total = serde_json::from_str::<Value>(&out).unwrap()["total_mass_kg"]
        .as_f64()
        .unwrap();
    // The correction still scales to the weighed 64.2 kg; the share of the torso grows.
    assert!((total - 64.2).abs() < 1e-9);

    v["params"]["links"][17]["mass_kg"] = serde_json::json!(-1.0);
    std::fs::write(&path, v["params"].to_string()).unwrap();
    let (code, _, err) = aaubot(&["inspect", "--params", path.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("links[17].mass_kg"), "{err}");

    v["params"]["links"][17]["mass_kg"] = serde_json::json!("a lot");
    std::fs::write(&path, v["params"].to_string()).unwrap();
    let (code, _, err) = aaubot(&["export", "urdf", "--params", path.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("links[17].mass_kg"), "{err}");

    let (code, _, err) = aaubot(&[
        "model",
        "--params",
        dir.join("missing.json").to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("cannot read"), "{err}");
}

fn inspect(q: &str, frame: &str) -> Value {
    let (code, out, err) = aaubot(&["inspect", "--q", q, "--frame", frame, "--json"]);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&out).unwrap()
}

fn vec3(v: &Value) -> [f64; 3] {
    [
        v[0].as_f64().unwrap(),
        v[1].as_f64().unwrap(),
        v[2].as_f64().unwrap(),
    ]
}

#[test]
fn inspect_reports_the_geometry_in_each_frame() {
    // A double-support posture: both knees bent, with ankle and hip pitch cancelling so that both
    // feet stay flat on the ground, plus a torso roll and swinging arms.
    let q = "0,0,0.2,-0.4,0.2,0,0,0,0,-0.2,0.4,-0.2,0,0,0,0,0.1,0.3,-0.3";
    let r = inspect(q, "ssp-r");
    assert_eq!(r["joint_origins"].as_array().unwrap().len(), 19);
    assert_eq!(r["link_coms"].as_array().unwrap().len(), 20);
    assert_eq!(r["foot_corners"]["right"].as_array().unwrap().len(), 4);
    assert!(
        r["support_polygon"].as_array().unwrap().len() > 8,
        "both feet on the ground"
    );
    let margin = r["stability_margin_m"].as_f64().unwrap();
    assert!(margin > 0.0, "{margin}");
    // GCoM is the CoM on the ground.
    let (com, gcom) = (vec3(&r["com"]), vec3(&r["gcom"]));
    assert_eq!([com[0], com[1]], [gcom[0], gcom[1]]);
    assert_eq!(gcom[2], 0.0);

    // Both feet are flat and level, so SSP-L sees the same robot shifted by the left toe.
    let l = inspect(q, "ssp-l");
    let left_toe = vec3(&r["joint_origins"][13]);
    let com_l = vec3(&l["com"]);
    for a in 0..3 {
        assert!((com_l[a] - (com[a] - left_toe[a])).abs() < 1e-12);
    }
    assert!((l["stability_margin_m"].as_f64().unwrap() - margin).abs() < 1e-12);

    // Pelvis frame: the pelvis centre (waist yaw joint, 15) is the origin.
    let p = inspect(q, "pelvis");
    let w = vec3(&p["joint_origins"][14]);
    assert!(w.iter().all(|x| x.abs() < 1e-12), "{w:?}");
}

#[test]
fn bad_arguments_are_usage_errors() {
    let (code, _, err) = aaubot(&["inspect", "--q", "1,2,3"]);
    assert_eq!(code, 2);
    assert!(err.contains("19"), "{err}");
    let (code, _, err) = aaubot(&["inspect", "--frame", "moon"]);
    assert_eq!(code, 2);
    assert!(err.contains("ssp-r"), "{err}");
    let (code, _, err) = aaubot(&["export", "sdf"]);
    assert_eq!(code, 2);
    assert!(err.contains("urdf, mjcf, c3d, trc or mot"), "{err}");
    let (code, _, err) = aaubot(&["model", "--verbose"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--verbose") && err.contains("--params"),
        "{err}"
    );
    let (code, _, _) = aaubot(&["fly"]);
    assert_eq!(code, 2);
    let (code, out, _) = aaubot(&["help"]);
    assert_eq!(code, 0);
    assert!(out.contains("inspect") && out.contains("export"));
}

#[test]
fn export_writes_files() {
    let dir = scratch_dir("export");
    for fmt in ["urdf", "mjcf"] {
        let path = dir.join(format!("aaubot1.{fmt}"));
        let (code, _, err) = aaubot(&["export", fmt, "-o", path.to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("j19_left_arm_pitch"));
    }
}

#[test]
fn bench_json_reports_the_model_keys() {
    let (code, out, err) = aaubot(&["bench", "--json", "--seconds", "0.02"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    for key in [
        "fk_com_us",
        "ik_legs_us",
        "trajectory_eval_ms",
        "search_a_full_s",
        "bus_cycle_us",
        "scenario_frames_s",
    ] {
        let t = v[key].as_f64().unwrap_or(-1.0);
        assert!(t > 0.0 && t.is_finite(), "{key} = {t}");
    }
}

#[test]
fn inspect_reports_the_dynamic_terms_of_each_model() {
    let q = "0,0,0.2,-0.4,0.2,0,0,0,0,-0.2,0.4,-0.2,0,0,0,0,0.1,0.3,-0.3";
    for (frame, n) in [("ssp-r", 17), ("ssp-l", 17), ("floating", 25)] {
        let (code, out, err) = aaubot(&[
            "inspect",
            "--q",
            q,
            "--frame",
            frame,
            "--json",
            "--qd",
            "0,0.1,0,0.2,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0",
        ]);
        assert_eq!(code, 0, "{err}");
        let v: Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["coordinates"].as_array().unwrap().len(), n);
        let m = v["mass_matrix"].as_array().unwrap();
        assert_eq!(m.len(), n);
        for r in 0..n {
            for c in 0..n {
                assert_eq!(m[r][c], m[c][r], "{frame}: symmetric");
            }
        }
        assert_eq!(v["coriolis"].as_array().unwrap().len(), n);
        assert_eq!(v["gravity"].as_array().unwrap().len(), n);
    }
    let (_, out, _) = aaubot(&["inspect", "--frame", "floating", "--json"]);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["coordinates"][0], "base_vx");
    // The base's vertical force at rest carries the whole weight: m g = 64.2 * 9.82.
    assert!((v["gravity"][2].as_f64().unwrap() - 64.2 * 9.82).abs() < 1e-9);
    let (code, _, err) = aaubot(&["inspect", "--qd", "1,2"]);
    assert_eq!(code, 2);
    assert!(err.contains("19"), "{err}");
}

#[test]
fn sim_hold_stands_and_a_push_falls() {
    let (code, out, err) = aaubot(&["sim", "--hold", "2", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["fell"], false);
    let weight = v["weight_n"].as_f64().unwrap();
    assert!((v["total_normal_force_n"].as_f64().unwrap() - weight).abs() < 0.01 * weight);
    assert!(v["com_drift_m"].as_f64().unwrap() < 0.002);
    let (code, out, _) = aaubot(&["sim", "--hold", "3", "--push", "1.5", "--json"]);
    assert_eq!(code, 0);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["fell"], true);
    assert!(v["fall"].as_str().is_some());
    let (code, _, err) = aaubot(&["sim"]);
    assert_eq!(code, 2);
    assert!(err.contains("--hold"), "{err}");
}

#[test]
fn scene_describes_what_the_renderer_draws() {
    let (code, out, err) = aaubot(&["scene", "--t", "5", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["links"].as_array().unwrap().len(), 20);
    assert_eq!(v["bones"].as_array().unwrap().len(), 19);
    assert!(v["source"].as_str().unwrap().contains("kinematically"));
    assert!(v["support_polygon_m"].as_array().unwrap().len() >= 3);
    let com = vec3(&v["markers"]["com"]);
    let gcom = vec3(&v["markers"]["gcom"]);
    assert_eq!([com[0], com[1]], [gcom[0], gcom[1]]);
    // The simulated robot stands on its contact forces, and a sketch is written.
    let dir = scratch_dir("scene");
    let png = dir.join("stand.png");
    let (code, out, err) = aaubot(&[
        "scene",
        "--source",
        "stand",
        "--t",
        "0.5",
        "--json",
        "--png",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let fz: f64 = v["contact_forces"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["force_n"][2].as_f64().unwrap())
        .sum();
    assert!((fz - 64.2 * 9.81).abs() < 0.05 * 64.2 * 9.81, "{fz}");
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    // Bad input: usage errors with the reason.
    let (code, _, err) = aaubot(&["scene", "--source", "moon"]);
    assert_eq!(code, 2);
    assert!(err.contains("--source"), "{err}");
    let (code, _, err) = aaubot(&["scene", "--t", "nan"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn render_writes_frames_a_contact_sheet_and_an_overlay() {
    let dir = scratch_dir("render");
    let plain = dir.join("plain");
    let (code, out, err) = aaubot(&[
        "render",
        "--scenario",
        "stand",
        "--seconds",
        "0.2",
        "--fps",
        "10",
        "--size",
        "160x120",
        "--camera",
        "front",
        "--json",
        "--out",
        plain.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["frames"], 3);
    assert!(v["adapter"].as_str().unwrap().len() > 2);
    for f in [
        "frame_00000.png",
        "frame_00001.png",
        "frame_00002.png",
        "contact_sheet.png",
    ] {
        let bytes = std::fs::read(plain.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(&bytes[1..4], b"PNG", "{f}");
    }
    // The overlay draws the whole app as its window shows it.
    let over = dir.join("overlay");
    let (code, _, err) = aaubot(&[
        "render",
        "--scenario",
        "stand",
        "--seconds",
        "0",
        "--size",
        "800x480",
        "--camera",
        "front",
        "--overlay",
        "--out",
        over.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = aaubot(&[
        "render",
        "--scenario",
        "stand",
        "--seconds",
        "0",
        "--size",
        "800x480",
        "--camera",
        "front",
        "--out",
        plain.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let read = |p: std::path::PathBuf| {
        let decoder = png::Decoder::new(std::io::Cursor::new(std::fs::read(p).unwrap()));
        let mut r = decoder.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        r.next_frame(&mut buf).unwrap();
        buf
    };
    let (a, b) = (
        read(over.join("frame_00000.png")),
        read(plain.join("frame_00000.png")),
    );
    let changed = |x0: usize, x1: usize, y0: usize, y1: usize| {
        let mut n = 0;
        for y in y0..y1 {
            for x in x0..x1 {
                let i = 4 * (y * 800 + x);
                n += usize::from(a[i..i + 3] != b[i..i + 3]);
            }
        }
        n as f64 / ((x1 - x0) * (y1 - y0)) as f64
    };
    // The app's layout: controls on the right (dark panel over what was sky), the 3-D view on
    // the left with the robot in it (right-leg green or left-leg blue pixels).
    assert!(changed(700, 800, 0, 60) > 0.5, "panel area unchanged");
    let robot_pixels = (0..480)
        .flat_map(|y| (0..400).map(move |x| 4 * (y * 800 + x)))
        .filter(|&i| {
            let (r, g, b) = (i32::from(a[i]), i32::from(a[i + 1]), i32::from(a[i + 2]));
            (g > r + 40 && g > b + 20) || (b > r + 60 && b > g + 30)
        })
        .count();
    assert!(
        robot_pixels > 500,
        "the 3-D view shows the robot ({robot_pixels} leg-coloured pixels)"
    );
    // The view in the app has the offscreen frame's colours: egui reads the view's texture as
    // gamma-encoded, so a decoding (sRGB) view showed the right leg's green 182 as 121.
    let median_green = |img: &[u8], width: usize, x1: usize| {
        let mut greens: Vec<u8> = (0..480)
            .flat_map(|y| (0..x1).map(move |x| 4 * (y * width + x)))
            .filter(|&i| {
                let (r, g, b) = (
                    i32::from(img[i]),
                    i32::from(img[i + 1]),
                    i32::from(img[i + 2]),
                );
                g > r + 40 && g > b + 40
            })
            .map(|i| img[i + 1])
            .collect();
        greens.sort_unstable();
        greens.get(greens.len() / 2).copied().unwrap_or(0)
    };
    let (in_app, offscreen) = (median_green(&a, 800, 400), median_green(&b, 800, 800));
    assert!(
        offscreen > 150 && (i32::from(in_app) - i32::from(offscreen)).abs() <= 12,
        "the right leg's green: {in_app} in the app's view, {offscreen} offscreen"
    );
    // Bad input: usage errors that say what was wrong.
    for (args, what) in [
        (vec!["render", "--out", "/tmp/x", "--size", "0x0"], "--size"),
        (
            vec!["render", "--out", "/tmp/x", "--camera", "under"],
            "--camera",
        ),
        (vec!["render"], "--out"),
    ] {
        let (code, _, err) = aaubot(&args);
        assert_eq!(code, 2, "{args:?}");
        assert!(err.contains(what), "{args:?}: {err}");
    }
    let (code, _, err) = aaubot(&[
        "render",
        "--scenario",
        "moon",
        "--out",
        dir.join("m").to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("unknown scenario"), "{err}");
}

#[test]
fn render_takes_a_preset_and_refuses_a_bad_one_by_name() {
    let dir = scratch_dir("preset");
    let good = dir.join("stand.json");
    std::fs::write(&good, r#"{"scenario": "stand"}"#).unwrap();
    let (code, out, err) = aaubot(&[
        "render",
        "--preset",
        good.to_str().unwrap(),
        "--seconds",
        "0",
        "--size",
        "64x48",
        "--json",
        "--out",
        dir.join("f").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert!(v["source"].as_str().unwrap().contains("standing"), "{v}");
    let bad = dir.join("bad.json");
    std::fs::write(&bad, r#"{"gait": {"pelvis_height_min_m": -1}}"#).unwrap();
    let (code, _, err) = aaubot(&[
        "render",
        "--preset",
        bad.to_str().unwrap(),
        "--out",
        dir.join("g").to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(
        err.contains("bad.json") && err.contains("pelvis_height_min_m"),
        "{err}"
    );
}

#[test]
fn run_lists_scenarios_reports_json_csv_plots_and_refuses_bad_input() {
    let (code, out, err) = aaubot(&["run", "--list"]);
    assert_eq!(code, 0, "{err}");
    for name in [
        "ideal",
        "mass-to-torso",
        "mass-to-legs",
        "gear-stiff-x10",
        "gear-stiff-div10",
        "coulomb-plus10",
        "coulomb-minus10",
        "independent-joint",
    ] {
        assert!(out.contains(name), "{name} missing from\n{out}");
    }
    let dir = scratch_dir("run");
    let csv = dir.join("t.csv");
    let plots = dir.join("plots");
    let (code, out, err) = aaubot(&[
        "run",
        "--scenario",
        "ideal",
        "--seconds",
        "2",
        "--json",
        "-",
        "--csv",
        csv.to_str().unwrap(),
        "--plots",
        plots.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("run ideal"), "progress on stderr: {err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    for key in [
        "scenario",
        "completed",
        "fell",
        "max_tracking_error_deg",
        "max_tracking_error_deg_all",
        "ukf_rms_angle_error_rad",
        "min_stability_margin_m",
        "peak_current_over_nominal",
        "phase_seconds",
        "wall_seconds",
    ] {
        assert!(!v[key].is_null(), "report lacks {key}: {out}");
    }
    assert_eq!(v["scenario"], "ideal");
    assert_eq!(v["max_tracking_error_deg"].as_array().unwrap().len(), 17);
    assert!((v["seconds"].as_f64().unwrap() - 2.0).abs() < 1e-9);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 500, "a row per 250 Hz sample");
    assert!(text.starts_with("t_s,j02_right_ankle_roll_ref_rad"));
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    // The step adjustment's landing offsets and the DCM error (zero on the static gait), then
    // the ZMP's margin last.
    assert_eq!(header[header.len() - 2], "dcm_error_y_m");
    assert_eq!(header.last(), Some(&"zmp_margin_m"));
    let row: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(header.len(), row.len());
    let ken = header.iter().position(|h| *h == "ken_phase").unwrap();
    // Standing on both flat feet at the start: the Ken method's DSP, by its name.
    assert_eq!(row[ken], "DSP");
    // Standing on flat feet at the start, each heel carries part of its foot's force.
    let column = |name: &str| -> f64 {
        let k = header.iter().position(|h| *h == name).unwrap();
        row[k].parse().unwrap()
    };
    let (heel, foot) = (column("heel_force_left_n"), column("force_left_n"));
    assert!(heel > 0.0 && heel < foot, "left heel {heel} N of {foot} N");
    // At 1 s, settled and moving slowly, the centre of pressure is within 1 cm of under the
    // GCoM, inside the two soles' hull (at the first sample the robot is still dropping onto
    // its springs and carries half its weight, so the two differ there by 5 cm).
    let settled: Vec<&str> = text.lines().nth(1 + 250).unwrap().split(',').collect();
    let at_1s = |name: &str| -> f64 {
        let k = header.iter().position(|h| *h == name).unwrap();
        settled[k].parse().unwrap()
    };
    let (zmp, gcom) = (at_1s("zmp_margin_m"), at_1s("margin_m"));
    assert!(
        zmp > 0.0 && (zmp - gcom).abs() < 0.01,
        "ZMP {zmp} m, GCoM {gcom} m inside"
    );
    for f in [
        "fig9_1_joint_angles.png",
        "fig9_2_tracking_error.png",
        "fig9_3_balance.png",
        "fig9_4_currents.png",
        "fig8_5_ukf_angles.png",
        "fig8_6_ukf_rates.png",
        "fig8_7_ukf_error.png",
        "fig_foot_roll.png",
    ] {
        let bytes = std::fs::read(plots.join(f)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{f}");
    }
    // The figures named on stderr are where they are left, not in the staging folder.
    let named = err
        .lines()
        .find_map(|l| l.strip_prefix("figures: "))
        .unwrap();
    for path in named.split(", ") {
        assert!(
            std::path::Path::new(path).is_file(),
            "{path} named but absent: {err}"
        );
    }
    // The hash is printed and repeats (the run is deterministic).
    let (_, a, _) = aaubot(&["run", "--seconds", "1", "--hash"]);
    let (_, b, _) = aaubot(&["run", "--seconds", "1", "--hash"]);
    let hash = |s: &str| {
        s.lines()
            .find(|l| l.starts_with("state hash"))
            .map(str::to_string)
    };
    assert!(hash(&a).is_some(), "{a}");
    assert_eq!(hash(&a), hash(&b));
    // Bad input: clear usage errors.
    for (args, what) in [
        (vec!["run", "--scenario", "moonwalk"], "unknown scenario"),
        (vec!["run", "--seconds", "-1"], "--seconds"),
        (vec!["run", "--rate", "abc"], "--rate"),
    ] {
        let (code, _, err) = aaubot(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(what), "{args:?}: {err}");
    }
}

#[test]
fn busload_prints_the_worst_case_table_beside_table_b1() {
    let (code, out, err) = aaubot(&[
        "busload", "--mode", "position", "--txpdos", "2", "--rate", "500", "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let buses = v["buses"].as_array().unwrap();
    assert_eq!(buses.len(), 5);
    // Bus 1 (three EPOS) is lightly loaded and nearly error-free in Table B.1; buses 2-5 run at
    // 82-84 % and show the errors.
    assert!((buses[0]["load"].as_f64().unwrap() - 0.5475).abs() < 1e-9);
    for b in &buses[1..] {
        let load = b["load"].as_f64().unwrap();
        assert!(load > 0.8 && load < 0.85, "{b}");
        assert!(b["thesis_worst_error_pct"].as_f64().unwrap() > 15.0, "{b}");
    }
    let (code, text, _) = aaubot(&["busload"]);
    assert_eq!(code, 0);
    assert!(
        text.contains("bits/cycle") && text.contains("690"),
        "{text}"
    );
    for (args, what) in [
        (vec!["busload", "--mode", "torque"], "--mode"),
        (vec!["busload", "--txpdos", "1.5"], "--txpdos"),
        (vec!["busload", "--rate", "0"], "--rate"),
    ] {
        let (code, _, err) = aaubot(&args);
        assert_eq!(code, 2, "{args:?}");
        assert!(err.contains(what), "{args:?}: {err}");
    }
}

#[test]
fn estimate_friction_recovers_the_plants_values() {
    let (code, out, err) = aaubot(&["estimate-friction", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    for key in ["viscous_error_pct", "coulomb_error_pct"] {
        let e = v[key].as_f64().unwrap();
        assert!(e.abs() < 5.0, "{key} {e} %");
    }
    let nrms = v["normalised_rms_output_error"].as_f64().unwrap();
    assert!(nrms > 0.0 && nrms < 0.3, "{nrms}");
    assert_eq!(v["joint"], "j08_left_hip_yaw");
}

#[test]
fn the_bus_commands_run_and_refuse_clearly() {
    // run --frames reports the buses and an injected fault by name.
    let (code, out, err) = aaubot(&[
        "run",
        "--seconds",
        "1",
        "--frames",
        "--drive-fault",
        "9:0.5",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("bus 5:") && out.contains("node 9: 0x2310 over current"),
        "{out}"
    );
    for (args, says) in [
        (vec!["run", "--txpdos", "2"], "--txpdos needs --frames"),
        (
            vec!["run", "--frames", "--drive-fault", "nine"],
            "NODE:SECONDS",
        ),
        (vec!["run", "--frames", "--frame-loss", "2"], "--frame-loss"),
        (vec!["capture", "--seconds", "1"], "--out"),
        (vec!["operator"], "start-motors"),
        (vec!["operator", "fly"], "unknown operator command"),
    ] {
        let (code, _, err) = aaubot(&args);
        assert!(code != 0 && err.contains(says), "{args:?}: {code} {err}");
    }
    // The operator program: in order it goes, out of order it is refused (exit 1).
    let (code, out, err) = aaubot(&[
        "operator",
        "setup-mode",
        "current,",
        "start-motors,",
        "start-fts-streaming,",
        "go,",
        "wait",
        "0.2,",
        "quick-stop-all",
    ]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 6);
    assert_eq!(lines[3]["stage"], "running");
    assert_eq!(lines[5]["stage"], "stopped");
    let (code, out, err) = aaubot(&["operator", "go"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("go refused") && out.contains("\"ok\":false"),
        "{out} {err}"
    );
    // A capture writes the logs `aaubot decode` reads back.
    let dir = scratch_dir("capture");
    let (code, out, err) = aaubot(&[
        "capture",
        "--seconds",
        "0.1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("can1.log"), "{out}");
    let log = dir.join("can3.log");
    let (code, out, err) = aaubot(&["decode", "can", log.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.lines().count() > 100
            && out.contains("\"kind\":\"txpdo1\"")
            && out.contains("\"kind\":\"sync\""),
        "{}",
        &out[..out.len().min(400)]
    );
}

/// The hash `aaubot run ARGS --hash` prints.
fn run_hash(args: &[&str]) -> String {
    let mut argv = vec!["run"];
    argv.extend_from_slice(args);
    argv.push("--hash");
    let (code, out, err) = aaubot(&argv);
    assert_eq!(code, 0, "{err}");
    out.lines()
        .find_map(|l| l.strip_prefix("state hash "))
        .unwrap_or_else(|| panic!("no hash in {out}"))
        .to_string()
}

#[test]
fn preset_prints_the_configuration_and_run_replays_it_with_sets_on_top() {
    let dir = scratch_dir("replay");
    let (code, preset, err) = aaubot(&["preset"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&preset).unwrap();
    assert_eq!(v["scenario"], "ideal");
    for section in ["gait", "model", "control", "plant", "frames"] {
        assert!(!v[section].is_null(), "{section}");
    }
    let file = dir.join("default.json");
    std::fs::write(&file, &preset).unwrap();
    let path = file.to_str().unwrap();
    // The default preset is the default run; a --set changes it, and the same --set gives the
    // same run whether set on the command line or saved in a preset by `aaubot preset --set`.
    let plain = run_hash(&["--seconds", "2"]);
    assert_eq!(run_hash(&["--preset", path, "--seconds", "2"]), plain);
    let key = "control/balance/kp_rad_per_m/1=3.1";
    let tuned = run_hash(&["--preset", path, "--seconds", "2", "--set", key]);
    assert_ne!(tuned, plain);
    let tuned_file = dir.join("tuned.json");
    let (code, _, err) = aaubot(&["preset", "--set", key, "-o", tuned_file.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        run_hash(&["--preset", tuned_file.to_str().unwrap(), "--seconds", "2"]),
        tuned
    );
    // Later --set wins; a scenario from --set or the preset is the one run.
    let twice = run_hash(&[
        "--seconds",
        "2",
        "--set",
        "control/balance/kp_rad_per_m/1=9",
        "--set",
        key,
    ]);
    assert_eq!(twice, tuned);
    let (code, out, err) = aaubot(&["run", "--set", "scenario=mass-to-legs", "--seconds", "1"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("mass-to-legs"), "{out}");
}

#[test]
fn a_bad_set_is_refused_with_its_key_and_exit_2() {
    for (set, named) in [
        (
            "control/balance/kp_rad_per_m/9=1",
            "control/balance/kp_rad_per_m/9",
        ),
        ("control/balance/kp_rad_per_m/1=-1", "kp_rad_per_m/1"),
        ("control/balance/kp_rad_per_m/1=abc", "kp_rad_per_m/1"),
        ("gait.step_length_m=0", "step_length_m"),
        ("plant/mass=moon", "plant/mass"),
        ("nonsense=1", "nonsense"),
        ("no-equals-sign", "KEY=VALUE"),
    ] {
        for args in [
            vec!["run", "--set", set, "--seconds", "1"],
            vec!["preset", "--set", set],
        ] {
            let (code, out, err) = aaubot(&args);
            assert_eq!(code, 2, "{args:?}: {out}{err}");
            assert!(err.contains(named), "{args:?}: {err}");
        }
    }
    // render and view read the same configuration (view refuses before opening a window).
    let dir = scratch_dir("badset");
    let (code, _, err) = aaubot(&[
        "render",
        "--set",
        "gait.nope=1",
        "--out",
        dir.join("f").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("gait.nope"), "{err}");
    let (code, _, err) = aaubot(&["view", "--set", "gait.nope=1"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn every_command_answers_help_from_its_table() {
    let (_, help, _) = aaubot(&["help"]);
    for c in aaubot_native::cmd::COMMANDS {
        assert!(help.contains(c.name), "{} missing from help", c.name);
        let (code, out, err) = aaubot(&[c.name, "--help"]);
        assert_eq!(code, 0, "{} --help: {err}", c.name);
        for o in c.opts {
            assert!(
                out.contains(&format!("--{}", o.name)),
                "{} --help lacks --{}",
                c.name,
                o.name
            );
        }
    }
}
