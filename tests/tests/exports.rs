//! The URDF and MJCF exports, read back by independent parsers, agree with our own model:
//! masses, inertias, axes, limits, and the forward kinematics they imply.

use aaubot_core::DMat3;
use aaubot_core::DVec3;
use aaubot_core::kinematics::{JointVector, KinematicsData, Root, forward_kinematics};
use aaubot_core::math::Pose;
use aaubot_core::model::{LINK_PELVIS, NUM_JOINTS, NUM_LINKS, RobotModel};
use aaubot_native::export;
use std::collections::HashMap;

fn sample_q(seed: u64) -> JointVector {
    let m = RobotModel::thesis();
    let mut s = seed;
    core::array::from_fn(|j| {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let u = (s >> 11) as f64 / (1u64 << 53) as f64;
        let (lo, hi) = (m.lower_rad[j].max(-1.0), m.upper_rad[j].min(1.0));
        lo + (hi - lo) * u
    })
}

/// Our FK in the pelvis frame: joint origins.
fn our_joints(m: &RobotModel, q: &JointVector) -> [DVec3; NUM_JOINTS] {
    let mut d = KinematicsData::default();
    forward_kinematics(m, m.tree(Root::Pelvis), &Pose::IDENTITY, q, &mut d);
    d.joint_origin
}

fn axis_rotation(axis: DVec3, angle: f64) -> DMat3 {
    DMat3::from_axis_angle(axis.normalize(), angle)
}

#[test]
fn urdf_parses_and_matches_the_model() {
    let m = RobotModel::thesis();
    let text = export::urdf(&m);
    let robot = urdf_rs::read_from_string(&text).expect("URDF parses");
    assert_eq!(robot.links.len(), NUM_LINKS);
    assert_eq!(robot.joints.len(), NUM_JOINTS);
    let total: f64 = robot.links.iter().map(|l| l.inertial.mass.value).sum();
    assert!((total - 64.2).abs() < 1e-9, "{total}");
    for k in 0..NUM_LINKS {
        let l = robot
            .links
            .iter()
            .find(|l| l.name == m.link_label(k))
            .expect("link present");
        assert_eq!(l.inertial.mass.value, m.link_mass_kg[k]);
        let i = &l.inertial.inertia;
        assert_eq!([i.ixx, i.iyy, i.izz], m.link_inertia_kgm2[k].to_array());
        assert_eq!([i.ixy, i.ixz, i.iyz], [0.0; 3]);
    }
    for j in 0..NUM_JOINTS {
        let uj = robot
            .joints
            .iter()
            .find(|x| x.name == m.joint_label(j))
            .expect("joint present");
        assert!(matches!(uj.joint_type, urdf_rs::JointType::Revolute));
        assert_eq!(uj.limit.lower, m.lower_rad[j]);
        assert_eq!(uj.limit.upper, m.upper_rad[j]);
        let a = DVec3::from_array(*uj.axis.xyz);
        assert!(
            (a.abs() - m.joint_axis[j].unit()).length() < 1e-15,
            "axis of {}",
            uj.name
        );
    }

    // FK through the URDF's own tree: child = parent * Trans(origin) * Rot(axis, q).
    let by_child: HashMap<&str, &urdf_rs::Joint> = robot
        .joints
        .iter()
        .map(|j| (j.child.link.as_str(), j))
        .collect();
    for seed in 1..50 {
        let q = sample_q(seed);
        let ours = our_joints(&m, &q);
        let mut pose: HashMap<String, (DMat3, DVec3)> = HashMap::new();
        pose.insert(m.link_label(LINK_PELVIS), (DMat3::IDENTITY, DVec3::ZERO));
        while pose.len() < NUM_LINKS {
            for l in &robot.links {
                if pose.contains_key(&l.name) {
                    continue;
                }
                let j = by_child[l.name.as_str()];
                let Some(&(rp, pp)) = pose.get(&j.parent.link) else {
                    continue;
                };
                let origin = pp + rp * DVec3::from_array(*j.origin.xyz);
                let number: usize = j.name[1..3].parse().unwrap();
                let rc = rp * axis_rotation(DVec3::from_array(*j.axis.xyz), q[number - 1]);
                pose.insert(l.name.clone(), (rc, origin));
                assert!(
                    (origin - ours[number - 1]).length() < 1e-12,
                    "joint {} seed {seed}",
                    j.name
                );
            }
        }
    }
}

#[test]
fn mjcf_is_well_formed_and_matches_the_model() {
    let m = RobotModel::thesis();
    let text = export::mjcf(&m);
    let doc = roxmltree::Document::parse(&text).expect("MJCF is well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "mujoco");
    let bodies: Vec<_> = root
        .descendants()
        .filter(|n| n.has_tag_name("body"))
        .collect();
    assert_eq!(bodies.len(), NUM_LINKS);
    let hinges: Vec<_> = root
        .descendants()
        .filter(|n| n.has_tag_name("joint"))
        .collect();
    assert_eq!(hinges.len(), NUM_JOINTS);
    assert_eq!(
        root.descendants()
            .filter(|n| n.has_tag_name("freejoint"))
            .count(),
        1
    );
    assert!(
        root.descendants()
            .any(|n| n.has_tag_name("geom") && n.attribute("type") == Some("plane"))
    );
    let sole_boxes = root
        .descendants()
        .filter(|n| n.has_tag_name("geom") && n.attribute("type") == Some("box"))
        .count();
    assert_eq!(sole_boxes, 4, "box geoms on both feet and both toes");

    let vec3 = |s: &str| -> DVec3 {
        let v: Vec<f64> = s.split_whitespace().map(|x| x.parse().unwrap()).collect();
        DVec3::new(v[0], v[1], v[2])
    };
    let mass: f64 = root
        .descendants()
        .filter(|n| n.has_tag_name("inertial"))
        .map(|n| n.attribute("mass").unwrap().parse::<f64>().unwrap())
        .sum();
    assert!((mass - 64.2).abs() < 1e-9);
    // Armature = G^2 I_m on the knee (Table 3.1: 133, Table 5.5: 520.3e-7).
    let knee = hinges
        .iter()
        .find(|n| n.attribute("name") == Some("j04_right_knee_pitch"))
        .unwrap();
    let arm: f64 = knee.attribute("armature").unwrap().parse().unwrap();
    assert!((arm - 133.0 * 133.0 * 520.3e-7).abs() < 1e-12);
    let damping: f64 = knee.attribute("damping").unwrap().parse().unwrap();
    assert_eq!(damping, 5.28);

    // FK through nested bodies: a body sits at `pos` in its parent and turns about its hinge.
    for seed in 1..20 {
        let q = sample_q(seed);
        let ours = our_joints(&m, &q);
        fn walk(
            n: roxmltree::Node,
            r: DMat3,
            p: DVec3,
            q: &JointVector,
            ours: &[DVec3; NUM_JOINTS],
            start: DVec3,
            vec3: &dyn Fn(&str) -> DVec3,
        ) {
            for b in n.children().filter(|c| c.has_tag_name("body")) {
                let origin = p + r * vec3(b.attribute("pos").unwrap());
                let mut rc = r;
                if let Some(j) = b.children().find(|c| c.has_tag_name("joint")) {
                    let name = j.attribute("name").unwrap();
                    let number: usize = name[1..3].parse().unwrap();
                    // The free body's position is the pelvis centre shifted to stand on the ground.
                    assert!(
                        (origin - start - ours[number - 1]).length() < 1e-12,
                        "{name}"
                    );
                    rc = r * DMat3::from_axis_angle(
                        vec3(j.attribute("axis").unwrap()),
                        q[number - 1],
                    );
                }
                walk(b, rc, origin, q, ours, start, vec3);
            }
        }
        let world = root
            .children()
            .find(|c| c.has_tag_name("worldbody"))
            .unwrap();
        let pelvis = world.children().find(|c| c.has_tag_name("body")).unwrap();
        let start = vec3(pelvis.attribute("pos").unwrap());
        walk(pelvis, DMat3::IDENTITY, start, &q, &ours, start, &vec3);
    }
}

/// A name from random pieces: the safe set, and the characters an XML writer must not pass
/// through (quotes, angle brackets, ampersands, non-ASCII, control characters).
fn random_name(seed: &mut u64) -> String {
    const PIECES: &[&str] = &[
        "a",
        "Z",
        "7",
        "_",
        "-",
        ".",
        "knee",
        "\"",
        "'",
        "<",
        ">",
        "&",
        "é",
        "⟨",
        "\u{0}",
        "\n",
        "\t",
        " ",
        "/",
        "=",
        "<joint name=\"x\"/>",
    ];
    let mut next = || {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 33) as usize
    };
    let n = 1 + next() % 6;
    // Half the names from the safe pieces only, so that both outcomes are exercised.
    let pool = if next() % 2 == 0 { 7 } else { PIECES.len() };
    (0..n).map(|_| PIECES[next() % pool]).collect()
}

#[test]
fn random_names_are_refused_by_name_or_read_back_unchanged_by_the_parsers() {
    // Property test over 300 parameter sets with random link and joint names: a model either
    // refuses a name (the error names the field) or exports URDF and MJCF that urdf-rs and
    // roxmltree read back with the same 20 links, 19 joints and the same names.
    let base = RobotModel::thesis().params().clone();
    let mut seed = 11u64;
    let (mut refused, mut accepted) = (0, 0);
    for _ in 0..300 {
        let mut p = base.clone();
        let k = (seed % NUM_LINKS as u64) as usize;
        p.links[k].name = random_name(&mut seed);
        let j = (seed % NUM_JOINTS as u64) as usize;
        p.joints[j].name = random_name(&mut seed);
        let model = match RobotModel::new(p.clone()) {
            Err(e) => {
                let e = e.to_string();
                assert!(
                    e.contains(&format!("links[{k}].name"))
                        || e.contains(&format!("joints[{j}].name")),
                    "{e}"
                );
                refused += 1;
                continue;
            }
            Ok(m) => m,
        };
        accepted += 1;
        let urdf = urdf_rs::read_from_string(&export::urdf(&model)).expect("URDF parses");
        assert_eq!(urdf.links.len(), NUM_LINKS);
        assert_eq!(urdf.joints.len(), NUM_JOINTS);
        for (n, l) in urdf.links.iter().enumerate() {
            assert_eq!(l.name, model.link_label(n));
        }
        let mjcf = export::mjcf(&model);
        let doc = roxmltree::Document::parse(&mjcf).expect("MJCF is well-formed XML");
        let bodies: Vec<&str> = doc
            .descendants()
            .filter(|n| n.has_tag_name("body"))
            .filter_map(|n| n.attribute("name"))
            .collect();
        let hinges = doc
            .descendants()
            .filter(|n| n.has_tag_name("joint") && n.attribute("type") == Some("hinge"))
            .count();
        assert_eq!(bodies.len(), NUM_LINKS);
        assert_eq!(hinges, NUM_JOINTS);
        assert!(bodies.contains(&model.link_label(k).as_str()));
    }
    assert!(
        refused > 50 && accepted > 20,
        "{refused} refused, {accepted} accepted"
    );
    // The crafted name of the report: an extra joint smuggled in through a joint name.
    let mut p = base.clone();
    p.joints[3].name = "knee\"/><joint name=\"evil".into();
    let e = RobotModel::new(p).unwrap_err().to_string();
    assert!(
        e.contains("joints[3].name") && e.contains("not a name"),
        "{e}"
    );
}
