//! Frame tests: scenarios rendered offscreen (Mesa lavapipe or llvmpipe without a GPU) at fixed
//! times, compared with the references in `tests/golden/`, plus checks that do not depend on
//! pixels matching a reference: the robot's silhouette is where the camera must see it, and of
//! two frames one second apart only the swing leg's region changes.
//!
//! Tolerance: a pixel differs when any channel differs by more than 24 of 255; a frame matches
//! when at most 0.5 % of its pixels differ (rasterisation differs slightly between drivers and
//! versions; a moved link changes far more). On a mismatch the test writes `NAME-actual.png`
//! and `NAME-diff.png` beside the reference. `cargo xtask bless` rewrites the references.

use aaubot_core::DVec3;
use aaubot_core::model::RobotModel;
use aaubot_core::scene::Scene;
use aaubot_core::trajectory::{GaitParams, GaitPlan, SupportPhase};
use aaubot_native::render::{SceneSource, rgba_png};
use aaubot_viewer::{CameraPreset, CameraView, Layers, Offscreen, OrbitCamera};
use std::path::PathBuf;

const W: u32 = 320;
const H: u32 = 240;
const CHANNEL_TOLERANCE: u8 = 24;
const MAX_DIFFERING_FRACTION: f64 = 0.005;

fn golden_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/golden"))
}

fn scene_of(scenario: &str, t: f64) -> Scene {
    let model = RobotModel::thesis();
    let mut run = SceneSource::new(scenario, &model, &GaitParams::default()).unwrap();
    run.scene_at(t).unwrap()
}

fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgba, "references are RGBA");
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// Per-pixel "differs" mask of two RGBA images of the same size.
fn differing(a: &[u8], b: &[u8]) -> Vec<bool> {
    a.chunks(4)
        .zip(b.chunks(4))
        .map(|(p, q)| {
            p.iter()
                .zip(q)
                .take(3)
                .any(|(x, y)| x.abs_diff(*y) > CHANNEL_TOLERANCE)
        })
        .collect()
}

fn compare_with_golden(name: &str, rgba: &[u8]) {
    let path = golden_dir().join(format!("{name}.png"));
    if std::env::var_os("AAUBOT_BLESS").is_some() {
        std::fs::write(&path, rgba_png(W, H, rgba)).unwrap();
        eprintln!("blessed {}", path.display());
        return;
    }
    let bytes = std::fs::read(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; run `cargo xtask bless` to create it",
            path.display()
        )
    });
    let (w, h, reference) = decode_png(&bytes);
    assert_eq!((w, h), (W, H), "{}: size", path.display());
    let mask = differing(rgba, &reference);
    let fraction = mask.iter().filter(|d| **d).count() as f64 / mask.len() as f64;
    if fraction > MAX_DIFFERING_FRACTION {
        let actual = golden_dir().join(format!("{name}-actual.png"));
        let diff = golden_dir().join(format!("{name}-diff.png"));
        std::fs::write(&actual, rgba_png(W, H, rgba)).unwrap();
        let diff_rgba: Vec<u8> = mask
            .iter()
            .flat_map(|d| {
                if *d {
                    [255, 0, 0, 255]
                } else {
                    [255, 255, 255, 255]
                }
            })
            .collect();
        std::fs::write(&diff, rgba_png(W, H, &diff_rgba)).unwrap();
        panic!(
            "{name}: {:.2} % of pixels differ (allowed {:.2} %); see {} and {}",
            100.0 * fraction,
            100.0 * MAX_DIFFERING_FRACTION,
            actual.display(),
            diff.display()
        );
    }
}

/// Pixel position of world point `p`.
fn project(camera: &CameraView, p: DVec3) -> (f64, f64) {
    let m = camera.view_projection(W as f32 / H as f32);
    let c = m * glam::Vec4::new(p.x as f32, p.y as f32, p.z as f32, 1.0);
    let (x, y) = (c.x / c.w, c.y / c.w);
    (
        f64::from((x + 1.0) * 0.5) * f64::from(W),
        f64::from((1.0 - y) * 0.5) * f64::from(H),
    )
}

/// Bounding box (x0, y0, x1, y1) of the set pixels of a mask.
fn bbox(mask: &[bool]) -> Option<(f64, f64, f64, f64)> {
    let mut b: Option<(f64, f64, f64, f64)> = None;
    for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        let (x, y) = ((i as u32 % W) as f64, (i as u32 / W) as f64);
        b = Some(match b {
            None => (x, y, x, y),
            Some((x0, y0, x1, y1)) => (x0.min(x), y0.min(y), x1.max(x), y1.max(y)),
        });
    }
    b
}

fn foot_center(scene: &Scene, index: usize) -> DVec3 {
    let o = &scene.footprints[index].outline_m;
    o.iter().copied().sum::<DVec3>() / o.len() as f64
}

#[test]
fn frames_match_the_references() {
    let mut off = Offscreen::new(W, H).expect("offscreen rendering");
    eprintln!("adapter: {}", off.adapter_name());
    for (name, scenario, t, preset) in [
        ("walk_5s_follow", "walk", 5.0, CameraPreset::Follow),
        ("walk_12s_side", "walk", 12.0, CameraPreset::Side),
        ("stand_1s_front", "stand", 1.0, CameraPreset::Front),
    ] {
        let scene = scene_of(scenario, t);
        let camera = OrbitCamera::preset(preset, &scene).view();
        let rgba = off.render(&scene, &camera).unwrap();
        assert_eq!(rgba.len(), (4 * W * H) as usize);
        compare_with_golden(name, &rgba);
    }
}

#[test]
fn the_silhouette_is_where_the_camera_sees_the_robot() {
    let mut off = Offscreen::new(W, H).unwrap();
    let scene = scene_of("stand", 0.5);
    let camera = OrbitCamera::preset(CameraPreset::Front, &scene).view();
    let with_robot = off.render(&scene, &camera).unwrap();
    // The same view with nothing but the ground: the robot is what differs.
    let empty = Scene {
        ground_z_m: scene.ground_z_m,
        pelvis_m: scene.pelvis_m,
        ..Scene::default()
    };
    let ground_only = off.render(&empty, &camera).unwrap();
    let mask = differing(&with_robot, &ground_only);
    let (x0, y0, x1, y1) = bbox(&mask).expect("the robot is visible");
    let (px, py) = project(&camera, scene.pelvis_m);
    assert!(
        px > x0 && px < x1 && py > y0 && py < y1,
        "pelvis ({px}, {py}) outside ({x0}, {y0})-({x1}, {y1})"
    );
    // Height: from the top of the boxes to the soles, as projected.
    let (lo, hi) = scene.bounds();
    let (_, top) = project(
        &camera,
        DVec3::new(scene.pelvis_m.x, scene.pelvis_m.y, hi.z),
    );
    let (_, bottom) = project(
        &camera,
        DVec3::new(scene.pelvis_m.x, scene.pelvis_m.y, lo.z),
    );
    let expected = bottom - top;
    let seen = y1 - y0;
    assert!(
        (seen - expected).abs() < 0.12 * expected,
        "silhouette {seen} px tall, expected {expected} px"
    );
    // The robot fills a sensible part of the frame (the camera framed it).
    assert!(
        seen > 0.6 * f64::from(H) && seen < 0.95 * f64::from(H),
        "{seen} px of {H}"
    );
}

#[test]
fn a_second_later_only_the_swing_leg_has_moved() {
    let model = RobotModel::thesis();
    let plan = GaitPlan::new(&model, &GaitParams::default()).unwrap();
    let (t0, t1) = (8.0, 9.0);
    assert_eq!(
        plan.phase(t0),
        plan.phase(t1),
        "both in one single support phase"
    );
    let (swing, stance) = match plan.phase(t0) {
        SupportPhase::LeftSupport => (0, 1),
        SupportPhase::RightSupport => (1, 0),
        SupportPhase::DoubleSupport => panic!("pick times in single support"),
    };
    let mut off = Offscreen::new(W, H).unwrap();
    let a = scene_of("walk", t0);
    let b = scene_of("walk", t1);
    // One fixed camera for both frames (a following camera would move everything).
    let camera = OrbitCamera::preset(CameraPreset::Front, &a).view();
    let fa = off.render(&a, &camera).unwrap();
    let fb = off.render(&b, &camera).unwrap();
    let mask = differing(&fa, &fb);
    let changed = mask.iter().filter(|m| **m).count();
    assert!(changed > 50, "only {changed} pixels changed");
    // Around the swing foot the picture changed; around the stance foot it did not.
    let changed_near = |p: DVec3, r: f64| {
        let (cx, cy) = project(&camera, p);
        let (mut n, mut c) = (0, 0);
        for (i, m) in mask.iter().enumerate() {
            let (x, y) = ((i as u32 % W) as f64, (i as u32 / W) as f64);
            if (x - cx).hypot(y - cy) <= r {
                n += 1;
                c += usize::from(*m);
            }
        }
        c as f64 / n.max(1) as f64
    };
    let swing_a = changed_near(foot_center(&a, swing), 8.0);
    let swing_b = changed_near(foot_center(&b, swing), 8.0);
    let stance_change = changed_near(foot_center(&a, stance), 8.0);
    eprintln!(
        "changed near swing foot {swing_a:.2} / {swing_b:.2}, near stance foot {stance_change:.2}"
    );
    assert!(
        swing_a.max(swing_b) > 0.1,
        "swing foot region: {swing_a}, {swing_b}"
    );
    assert!(
        stance_change < 0.05,
        "stance foot region changed: {stance_change}"
    );
}

/// Pixels of the arm `link` in a side view (the frame with the arm against the frame without
/// it, shadow off) under `layers`: its drawn length (the bounding box's longer side) over its
/// mean width (area / length), the length and the width [px].
fn arm_aspect(off: &mut Offscreen, layers: Layers, link: usize) -> (f64, f64, f64) {
    let scene = scene_of("stand", 0.5);
    let camera = OrbitCamera::preset(CameraPreset::Side, &scene).view();
    off.set_layers(Layers {
        shadow: false,
        ..layers
    });
    let with_arm = off.render(&scene, &camera).unwrap();
    let mut without = scene.clone();
    without.visuals.retain(|s| s.link != link);
    without.links.retain(|b| b.link != link);
    let rest = off.render(&without, &camera).unwrap();
    let mask = differing(&with_arm, &rest);
    let (x0, y0, x1, y1) = bbox(&mask).expect("the arm is visible");
    let length = (x1 - x0 + 1.0).max(y1 - y0 + 1.0);
    let area = mask.iter().filter(|m| **m).count() as f64;
    (length / (area / length), length, area / length)
}

#[test]
fn the_arms_are_drawn_as_limbs_not_plates() {
    // Issue 18: the inertia box of an arm (Table 5.4) is a 46 x 4.5 x 42 cm plate, seen flat
    // from the side; the visual arm is a 0.53 m limb 8.4 cm thick, about 6 : 1 (less the
    // hand and the elbow's bend). The side camera sees the right arm in front of the torso.
    const RIGHT_ARM: usize = 18;
    let mut off = Offscreen::new(W, H).unwrap();
    let (limb, l_len, l_wid) = arm_aspect(&mut off, Layers::default(), RIGHT_ARM);
    let plate_layers = Layers {
        robot: false,
        inertia_boxes: true,
        ..Layers::default()
    };
    let (plate, p_len, p_wid) = arm_aspect(&mut off, plate_layers, RIGHT_ARM);
    eprintln!(
        "arm: {l_len:.0} px long, {l_wid:.1} px wide ({limb:.1}); inertia box: {p_len:.0} x {p_wid:.1} px ({plate:.1})"
    );
    assert!(limb > 3.5, "the arm is {limb:.1} times as long as wide");
    assert!(plate < 2.0, "the inertia plate: {plate:.1}");
}
