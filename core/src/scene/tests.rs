use super::*;
use crate::kinematics::{Root, forward_kinematics};
use crate::math::Pose;
use crate::plant::PlantSettings;

fn standing_kinematics(model: &RobotModel, q: &crate::kinematics::JointVector) -> KinematicsData {
    let mut kin = KinematicsData::default();
    forward_kinematics(
        model,
        model.tree(Root::RightFoot),
        &Pose::IDENTITY,
        q,
        &mut kin,
    );
    kin
}

#[test]
fn inertia_box_has_the_links_mass_and_inertia() {
    let model = RobotModel::thesis();
    for k in 0..NUM_LINKS {
        let m = model.link_mass_kg[k];
        let i = model.link_inertia_kgm2[k];
        let h = inertia_box_half_extents(m, i);
        let (a, b, c) = (2.0 * h.x, 2.0 * h.y, 2.0 * h.z);
        let back = DVec3::new(b * b + c * c, a * a + c * c, a * a + b * b) * (m / 12.0);
        let clamped = h.min_element() <= MIN_HALF_EXTENT_M + 1e-12;
        if !clamped {
            assert!(
                (back - i).abs().max_element() < 1e-12 * i.max_element().max(1.0),
                "link {k}: {back} vs {i}"
            );
        }
        assert!(
            h.min_element() >= MIN_HALF_EXTENT_M && h.max_element() < 0.5,
            "link {k}: {h}"
        );
    }
    // The box of a link whose inertia cannot belong to a solid (triangle inequality broken) is
    // clamped, never NaN.
    let h = inertia_box_half_extents(1.0, DVec3::new(1.0, 0.1, 0.1));
    assert!(h.is_finite() && h.x == MIN_HALF_EXTENT_M);
    assert!(inertia_box_half_extents(0.0, DVec3::ONE).is_finite());
}

#[test]
fn standing_scene_puts_boxes_at_the_link_coms_and_the_gcom_inside_the_support() {
    let model = RobotModel::thesis();
    let q = [0.0; crate::model::NUM_JOINTS];
    let kin = standing_kinematics(&model, &q);
    let sole = model.params().foot.sole_z_m;
    let scene = Scene::from_kinematics(&model, &kin, 1.5, sole).unwrap();
    assert_eq!(scene.links.len(), NUM_LINKS);
    for b in &scene.links {
        assert_eq!(b.center_m, kin.link_com[b.link]);
    }
    // Sides: every right link lies at smaller y than the pelvis centre, every left one at larger.
    let py = scene.pelvis_m.y;
    for b in &scene.links {
        match b.part {
            Part::Right => assert!(b.center_m.y < py, "link {}", b.link),
            Part::Left => assert!(b.center_m.y > py, "link {}", b.link),
            Part::Trunk => {}
        }
    }
    let rights = scene.links.iter().filter(|b| b.part == Part::Right).count();
    let lefts = scene.links.iter().filter(|b| b.part == Part::Left).count();
    assert_eq!(rights, lefts);
    // Both soles touch the ground: the support polygon spans both feet and holds the GCoM.
    let poly: Vec<_> = scene
        .support_polygon_m
        .iter()
        .map(|p| p.truncate())
        .collect();
    assert!(poly.len() >= 4);
    let gcom = scene.marker(MarkerKind::Gcom).unwrap();
    assert!(crate::support::contains(&poly, gcom.truncate()));
    assert!((gcom.z - sole).abs() < 1e-12);
    let com = scene.marker(MarkerKind::Com).unwrap();
    assert!(
        (com.truncate() - gcom.truncate()).length() < 1e-12 && com.z > 0.6,
        "{com} {gcom}"
    );
    let (lo, hi) = scene.bounds();
    assert!(
        hi.z - lo.z > 1.4 && hi.z - lo.z < 2.0,
        "height {}",
        hi.z - lo.z
    );
    assert_eq!(scene.bones.len(), crate::model::NUM_JOINTS);
    assert_eq!(scene.time_s, 1.5);
}

#[test]
fn lifting_a_foot_shrinks_the_support_polygon_to_the_other() {
    let model = RobotModel::thesis();
    let mut q = [0.0; crate::model::NUM_JOINTS];
    // Bend the left knee and hip: the left foot leaves the ground (SSP-R rooting).
    q[9] = 0.3;
    q[10] = -0.6;
    q[11] = 0.3;
    let kin = standing_kinematics(&model, &q);
    let sole = model.params().foot.sole_z_m;
    let scene = Scene::from_kinematics(&model, &kin, 0.0, sole).unwrap();
    let right = &scene.footprints[0].outline_m;
    let max_y = right.iter().map(|p| p.y).fold(f64::MIN, f64::max);
    assert!(!scene.support_polygon_m.is_empty());
    for p in &scene.support_polygon_m {
        assert!(
            p.y <= max_y + 1e-9,
            "support point {p} outside the right sole"
        );
    }
}

#[test]
fn a_diverged_state_is_an_error_not_a_picture() {
    let model = RobotModel::thesis();
    let mut q = [0.0; crate::model::NUM_JOINTS];
    q[4] = f64::NAN;
    let kin = standing_kinematics(&model, &q);
    let err = Scene::from_kinematics(&model, &kin, 0.0, 0.0).unwrap_err();
    assert!(matches!(err, SceneError::NonFinite { .. }));
    assert!(alloc::format!("{err}").contains("non-finite"));
}

#[test]
fn plant_scene_carries_the_contact_forces_and_their_cop() {
    let model = RobotModel::thesis();
    let mut plant = Plant::new(&model, PlantSettings::default()).unwrap();
    let q = [0.0; crate::model::NUM_JOINTS];
    let mut s = plant.standing(&q);
    let mut out = PlantOutputs::default();
    for _ in 0..4000 {
        let i = plant.hold(&s, &q);
        out = plant.step(&mut s, &i);
    }
    let scene = Scene::from_plant(&plant, &s, &out).unwrap();
    let total: f64 = scene.contact_forces.iter().map(|a| a.force_n.z).sum();
    assert!((total - (out.foot_normal_n[0] + out.foot_normal_n[1])).abs() < 1e-9);
    assert!(total > 500.0);
    // Arrows start on the ground and point up.
    for a in &scene.contact_forces {
        assert!(a.origin_m.z.abs() < 2e-3 && a.tip_m().z > a.origin_m.z);
    }
    let cop = scene.marker(MarkerKind::Cop).unwrap();
    let gcom = scene.marker(MarkerKind::Gcom).unwrap();
    // Standing still, the CoP is under the CoM (within a centimetre).
    assert!(
        (cop.truncate() - gcom.truncate()).length() < 0.01,
        "{cop} vs {gcom}"
    );
}

#[test]
fn trails_keep_the_newest_points() {
    let mut trails = Trails::new(3);
    let mut scene = Scene::default();
    for i in 0..5 {
        scene.add_marker(MarkerKind::Com, DVec3::new(i as f64, 0.0, 1.0));
        trails.push(&scene);
    }
    trails.fill(&mut scene);
    assert_eq!(scene.trails.len(), 1);
    let xs: Vec<f64> = scene.trails[0].points_m.iter().map(|p| p.x).collect();
    assert_eq!(xs, [2.0, 3.0, 4.0]);
    trails.clear();
    trails.fill(&mut scene);
    assert!(scene.trails.is_empty());
}

/// The capsule carried by `link` (the first, when it carries several).
fn capsule_of(scene: &Scene, link: usize) -> (DVec3, DVec3, f64) {
    scene
        .visuals
        .iter()
        .find_map(|s| match s.kind {
            ShapeKind::Capsule { a_m, b_m, radius_m } if s.link == link => {
                Some((a_m, b_m, radius_m))
            }
            _ => None,
        })
        .unwrap_or_else(|| panic!("no capsule on link {link}"))
}

#[test]
fn the_visual_robot_has_human_proportions_and_its_soles_on_the_ground() {
    let model = RobotModel::thesis();
    let kin = standing_kinematics(&model, &[0.0; crate::model::NUM_JOINTS]);
    let scene = Scene::from_kinematics(&model, &kin, 0.0, 0.0).unwrap();
    // Every shape is finite and has a positive size.
    for s in &scene.visuals {
        let (lo, hi) = s.kind.bounds();
        assert!(
            lo.is_finite() && hi.is_finite() && (hi - lo).min_element() > 0.0,
            "{s:?}"
        );
    }
    // Standing tall (the 1.8 m of the robot's requirement, thesis line ~254): the head's top.
    let top = scene
        .visuals
        .iter()
        .map(|s| s.kind.bounds().1.z)
        .fold(f64::MIN, f64::max);
    assert!((1.70..=1.85).contains(&top), "top of the head at {top} m");
    // The lowest visual point is the sole plane: the soles stand on the ground, not in it.
    let bottom = scene
        .visuals
        .iter()
        .map(|s| s.kind.bounds().0.z)
        .fold(f64::MAX, f64::min);
    assert!(bottom.abs() < 1e-9, "lowest point {bottom} m");
    // The arms are limbs, not Table 5.4's 46 x 42 cm plates: long and thin, hanging down.
    for arm in [18, 19] {
        let (mut length, mut width) = (0.0, 0.0);
        for s in scene.visuals.iter().filter(|s| s.link == arm) {
            if let ShapeKind::Capsule { a_m, b_m, radius_m } = s.kind {
                length += (a_m - b_m).length();
                width = f64::max(width, 2.0 * radius_m);
            }
        }
        assert!(
            length / width > 5.0,
            "arm {arm}: {length} m long, {width} m wide"
        );
        let (a, b, _) = capsule_of(&scene, arm);
        assert!(a.z > b.z, "arm {arm} hangs down");
    }
    // The sides keep their colours: right shapes at smaller y than the pelvis, left at larger.
    let py = scene.pelvis_m.y;
    for s in &scene.visuals {
        let (lo, hi) = s.kind.bounds();
        match s.part {
            Part::Right => assert!(0.5 * (lo.y + hi.y) < py, "{s:?}"),
            Part::Left => assert!(0.5 * (lo.y + hi.y) > py, "{s:?}"),
            Part::Trunk => {}
        }
    }
    // The soles cover the contact outline the plant uses (Section 5.3.3).
    for fp in &scene.footprints {
        for p in &fp.outline_m {
            let inside = scene.visuals.iter().any(|s| {
                let (lo, hi) = s.kind.bounds();
                matches!(s.kind, ShapeKind::Slab { .. })
                    && p.x >= lo.x - 1e-9
                    && p.x <= hi.x + 1e-9
                    && p.y >= lo.y - 1e-9
                    && p.y <= hi.y + 1e-9
            });
            assert!(inside, "sole point {p} not under a sole slab");
        }
    }
}

#[test]
fn the_limbs_run_along_the_bones_in_any_pose() {
    // Thigh from the hip pitch joint to the knee, shin from the knee to the ankle, for bent
    // knees and hips: the shapes move with their links and stay on the joints.
    let model = RobotModel::thesis();
    let mut q = [0.0; crate::model::NUM_JOINTS];
    q[2] = 0.2;
    q[3] = -0.6;
    q[4] = 0.3;
    q[10] = 0.5;
    q[9] = -0.4;
    q[17] = 0.7;
    let kin = standing_kinematics(&model, &q);
    let scene = Scene::from_kinematics(&model, &kin, 0.0, 0.0).unwrap();
    let zero_kin = standing_kinematics(&model, &[0.0; crate::model::NUM_JOINTS]);
    let zero_scene = Scene::from_kinematics(&model, &zero_kin, 0.0, 0.0).unwrap();
    let close = |a: DVec3, b: DVec3| (a - b).length() < 1e-12;
    for (thigh, shin, ankle, knee, hip) in [(4, 3, 2, 3, 4), (10, 11, 11, 10, 9)] {
        let (a, b, _) = capsule_of(&scene, thigh);
        assert!(close(a, kin.joint_origin[knee]) && close(b, kin.joint_origin[hip]));
        let (a, b, _) = capsule_of(&scene, shin);
        assert!(close(a, kin.joint_origin[ankle]) && close(b, kin.joint_origin[knee]));
    }
    // The right arm swung by 0.7 rad: seen from the torso, it is turned 0.7 rad from its zero
    // pose direction, and still starts at the shoulder.
    let (shoulder, wrist, _) = capsule_of(&scene, 18);
    assert!(close(shoulder, kin.joint_origin[17]));
    let torso = kin.link_rotation[crate::model::LINK_TORSO];
    let now = torso.transpose() * (wrist - shoulder).normalize();
    let (zero_shoulder, zero_elbow, _) = capsule_of(&zero_scene, 18);
    let zero = (zero_elbow - zero_shoulder).normalize();
    assert!(
        (now.angle_between(zero) - 0.7).abs() < 1e-9,
        "{now} vs {zero}"
    );
}
