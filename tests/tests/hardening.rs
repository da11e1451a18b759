//! Hostile and careless input, as the Hardening issue found it: each case failed before (abort,
//! panic, hang, silent truncation, half-written output) and now gets a clear error naming the
//! field, or does the safe thing. `docs/limits.md` lists the limits.

use aaubot_tests::{aaubot, scratch_dir};

fn gait_file(dir: &std::path::Path, name: &str, json: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, json).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn gaits_that_would_size_a_loop_beyond_the_limits_are_refused_by_field() {
    // Were: allocation of 37 TB aborted, "capacity overflow" and index panics, hangs in
    // trajectory / search / render, and "valid" with 0 samples at 1e308 m/s.
    let dir = scratch_dir("hard-gait");
    let cases = [
        (r#"{"average_speed_mps": 1e-9}"#, "average_speed_mps"),
        (r#"{"average_speed_mps": 1e-300}"#, "average_speed_mps"),
        (r#"{"average_speed_mps": 1e308}"#, "average_speed_mps"),
        (r#"{"step_length_m": 1e15}"#, "step_length_m"),
        (r#"{"step_length_m": 1e-9}"#, "average_speed_mps"),
    ];
    for (k, (json, field)) in cases.iter().enumerate() {
        let g = gait_file(&dir, &format!("g{k}.json"), json);
        for cmd in [
            vec!["run", "--seconds", "1", "--gait", &g],
            vec!["trajectory", "--gait", &g],
            vec!["search", "--grid", "b", "--rate", "5", "--gait", &g],
            vec!["render", "--gait", &g, "--out", dir.to_str().unwrap()],
        ] {
            let (code, _, err) = aaubot(&cmd);
            assert_eq!(code, 1, "{cmd:?}: {err}");
            assert!(err.contains(field), "{cmd:?} names {field}: {err}");
        }
    }
}

#[test]
fn epos_ids_must_be_canopen_node_ids_unique_across_the_robot() {
    // Was: id 0 accepted, then `run --frames` panicked ("TxPDO encodes: Range"); 128 and
    // duplicates were accepted silently.
    let dir = scratch_dir("hard-epos");
    let (_, model, _) = aaubot(&["model", "--json"]);
    let base: serde_json::Value = serde_json::from_str(&model).unwrap();
    let params = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v = base["params"].clone();
        if v.is_null() {
            v = base.clone();
        }
        edit(&mut v);
        let p = dir.join("p.json");
        std::fs::write(&p, v.to_string()).unwrap();
        p.to_str().unwrap().to_string()
    };
    for (edit, says) in [
        (
            Box::new(|v: &mut serde_json::Value| v["joints"][2]["epos_ids"][0] = 0.into())
                as Box<dyn Fn(&mut serde_json::Value)>,
            "joints[2].epos_ids[0]",
        ),
        (
            Box::new(|v: &mut serde_json::Value| v["joints"][2]["epos_ids"][0] = 128.into()),
            "joints[2].epos_ids[0]",
        ),
        (
            Box::new(|v: &mut serde_json::Value| {
                let first = v["joints"][1]["epos_ids"][0].clone();
                v["joints"][2]["epos_ids"][0] = first;
            }),
            "already joints[1]",
        ),
    ] {
        let p = params(&*edit);
        let (code, _, err) = aaubot(&["run", "--frames", "--seconds", "0.1", "--params", &p]);
        assert_eq!(code, 1, "{err}");
        assert!(err.contains(says), "{says}: {err}");
    }
}

#[test]
fn a_failing_run_leaves_none_of_its_outputs() {
    // Was: `run --csv A --plots BAD --json B` exited 1 with A written.
    let dir = scratch_dir("hard-outputs");
    let a = dir.join("a.csv");
    let blocker = dir.join("file");
    std::fs::write(&blocker, "not a folder").unwrap();
    let bad = blocker.join("plots");
    let b = dir.join("b.json");
    let (code, _, err) = aaubot(&[
        "run",
        "--seconds",
        "0.2",
        "--csv",
        a.to_str().unwrap(),
        "--plots",
        bad.to_str().unwrap(),
        "--json",
        b.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(!a.exists() && !b.exists(), "no output of a failed run");
    // The same for `trajectory --csv A --plot BAD` and `search --plot BAD --json B`.
    let (code, _, err) = aaubot(&[
        "trajectory",
        "--rate",
        "10",
        "--csv",
        a.to_str().unwrap(),
        "--plot",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(!a.exists(), "no CSV of a failed trajectory");
    let (code, _, err) = aaubot(&[
        "search",
        "--grid",
        "b",
        "--rate",
        "5",
        "--plot",
        bad.to_str().unwrap(),
        "--json",
        b.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(!b.exists(), "no JSON of a failed search");
    // Empty paths are refused before any work.
    let (code, _, err) = aaubot(&["run", "--seconds", "0.1", "--csv", ""]);
    assert_eq!(code, 2, "{err}");
    let (code, _, err) = aaubot(&["render", "--out", ""]);
    assert_ne!(code, 0, "{err}");
    assert!(err.contains("empty"), "{err}");
    // A successful run writes them all, whole.
    let (code, _, err) = aaubot(&[
        "run",
        "--seconds",
        "0.2",
        "--csv",
        a.to_str().unwrap(),
        "--json",
        b.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::read_to_string(&a).unwrap().starts_with("t_s,"));
    serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(&b).unwrap()).unwrap();
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn a_render_into_a_folder_of_an_earlier_longer_render_keeps_no_old_frames() {
    let dir = scratch_dir("hard-render");
    let out = dir.to_str().unwrap();
    let keep = dir.join("notes.txt");
    std::fs::write(&keep, "mine").unwrap();
    let frames = |n: &str| {
        let (code, _, err) = aaubot(&[
            "render",
            "--seconds",
            n,
            "--fps",
            "2",
            "--size",
            "64x48",
            "--out",
            out,
        ]);
        assert_eq!(code, 0, "{err}");
        std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with("frame_"))
            .count()
    };
    assert_eq!(frames("2"), 5);
    assert_eq!(
        frames("0.5"),
        2,
        "the three frames of the longer render are gone"
    );
    assert_eq!(
        std::fs::read_to_string(&keep).unwrap(),
        "mine",
        "other files stay"
    );
}

#[test]
fn command_line_hygiene() {
    // `<command> --help` prints the command's options (was an error).
    for cmd in ["run", "search", "trajectory", "render", "decode", "export"] {
        let (code, out, err) = aaubot(&[cmd, "--help"]);
        assert_eq!(code, 0, "{cmd}: {err}");
        assert!(
            out.contains("options:") && out.contains(cmd),
            "{cmd}: {out}"
        );
    }
    // Whole-number options refuse fractions (were cut to 1).
    let (code, _, err) = aaubot(&["run", "--seed", "1.5"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--seed") && err.contains("whole number"),
        "{err}"
    );
    let (code, _, err) = aaubot(&["search", "--grid", "b", "--threads", "1.5"]);
    assert_eq!(code, 2);
    assert!(err.contains("--threads"), "{err}");
    // A control rate the loop cannot hold: refused below 100 Hz, warned below 200 Hz.
    let (code, _, err) = aaubot(&["run", "--rate", "10", "--seconds", "0.1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--rate"), "{err}");
    let (code, _, err) = aaubot(&["run", "--rate", "150", "--seconds", "0.1"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning") && err.contains("200 Hz"), "{err}");
    // An SDO value that does not fit its size is refused (was truncated silently).
    let (code, _, err) = aaubot(&[
        "encode",
        "can",
        "sdo-write",
        "--node",
        "1",
        "--index",
        "0x6060",
        "--size",
        "2",
        "--value",
        "0x1FFFF",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("does not fit"), "{err}");
    // A huge unknown option is echoed in a few dozen bytes, not whole.
    let key = format!("--{}", "k".repeat(1 << 20));
    let (code, _, err) = aaubot(&["run", &key]);
    assert_eq!(code, 2);
    assert!(err.len() < 4000, "{} bytes of error", err.len());
    // A gait field of 1 MB: named, cut.
    let dir = scratch_dir("hard-key");
    let g = gait_file(
        &dir,
        "g.json",
        &format!("{{\"{}\": 1}}", "x".repeat(1 << 20)),
    );
    let (code, _, err) = aaubot(&["trajectory", "--gait", &g]);
    assert_eq!(code, 1);
    assert!(
        err.len() < 2000 && err.contains("bytes"),
        "{} bytes: {}",
        err.len(),
        &err[..200.min(err.len())]
    );
}
