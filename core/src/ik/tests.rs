use super::*;
use crate::kinematics::{KinematicsData, Root, forward_kinematics};
use crate::math::{Pose, max_abs_diff, rotation_rpy};
use crate::model::{LINK_LEFT_FOOT, LINK_PELVIS, LINK_RIGHT_FOOT, LINK_TORSO, RobotModel};
use crate::test_rng::Lcg;

/// A random posture inside the limits with both toes flat and the knees on the flexed branch
/// (the other root of Eq. 5.46 mirrors the knee through straight).
fn random_leg_posture(model: &RobotModel, rng: &mut Lcg) -> JointVector {
    let mut q = [0.0; NUM_JOINTS];
    for j in 0..NUM_JOINTS {
        q[j] = rng.range(model.lower_rad[j].max(-1.2), model.upper_rad[j].min(1.2));
    }
    q[0] = 0.0;
    q[13] = 0.0;
    q[3] = rng.range(model.lower_rad[3], -0.02);
    q[10] = rng.range(0.02, model.upper_rad[10]);
    q
}

fn fk(model: &RobotModel, root: Root, pose: &Pose, q: &JointVector) -> KinematicsData {
    let mut d = KinematicsData::default();
    forward_kinematics(model, model.tree(root), pose, q, &mut d);
    d
}

fn target_of(d: &KinematicsData, q: &JointVector) -> PostureTarget {
    PostureTarget {
        right_foot: Pose::new(d.link_rotation[LINK_RIGHT_FOOT], d.joint_origin[0]),
        left_foot: Pose::new(d.link_rotation[LINK_LEFT_FOOT], d.joint_origin[13]),
        pelvis: d.link_pose(LINK_PELVIS),
        torso_rotation: d.link_rotation[LINK_TORSO],
        arm_pitch_rad: [q[17], q[18]],
    }
}

#[test]
fn fk_ik_fk_round_trip_over_random_postures() {
    let m = RobotModel::thesis();
    let ik = PostureIk::new(&m).unwrap();
    let mut rng = Lcg(2024);
    let mut worst_angle: f64 = 0.0;
    let mut worst_pos: f64 = 0.0;
    for i in 0..5000 {
        let q = random_leg_posture(&m, &mut rng);
        // Alternate stance: SSP-R (right toe at the origin) and SSP-L (left toe at the origin).
        let root = if i % 2 == 0 {
            Root::RightFoot
        } else {
            Root::LeftFoot
        };
        let base = Pose::new(rotation_rpy(0.0, 0.0, rng.range(-0.5, 0.5)), DVec3::ZERO);
        let d = fk(&m, root, &base, &q);
        let solved = ik
            .solve(&target_of(&d, &q))
            .unwrap_or_else(|e| panic!("posture {i}: {e}"));
        for j in 0..NUM_JOINTS {
            worst_angle = worst_angle.max((solved[j] - q[j]).abs());
        }
        let back = fk(&m, root, &base, &solved);
        for k in 0..NUM_JOINTS {
            worst_pos = worst_pos.max((back.joint_origin[k] - d.joint_origin[k]).length());
        }
        assert!(
            max_abs_diff(
                &back.link_rotation[LINK_TORSO],
                &d.link_rotation[LINK_TORSO]
            ) < 1e-9
        );
    }
    assert!(worst_angle < 1e-9, "worst angle error {worst_angle:e} rad");
    assert!(worst_pos < 1e-9, "worst position error {worst_pos:e} m");
}

#[test]
fn the_a7_offset_matters_and_is_kept() {
    // With a hip yaw the 3 mm x-offset of a_7 moves the hip pitch point: ignoring it (as the
    // thesis does) would leave millimetres of error that our solution does not have.
    let m = RobotModel::thesis();
    let ik = PostureIk::new(&m).unwrap();
    let mut q = [0.0; NUM_JOINTS];
    q[3] = -0.6;
    q[2] = 0.3;
    q[4] = 0.3;
    q[6] = 0.4; // right hip yaw
    q[10] = 0.5;
    q[11] = -0.25;
    q[9] = -0.25;
    let d = fk(&m, Root::RightFoot, &Pose::IDENTITY, &q);
    let solved = ik.solve(&target_of(&d, &q)).unwrap();
    assert!((solved[6] - 0.4).abs() < 1e-12);
    let back = fk(&m, Root::RightFoot, &Pose::IDENTITY, &solved);
    assert!((back.joint_origin[14] - d.joint_origin[14]).length() < 1e-12);
}

#[test]
fn unreachable_targets_say_which_leg_and_how_far() {
    let m = RobotModel::thesis();
    let ik = PostureIk::new(&m).unwrap();
    let d = fk(&m, Root::RightFoot, &Pose::IDENTITY, &[0.0; NUM_JOINTS]);
    let mut t = target_of(&d, &[0.0; NUM_JOINTS]);
    // Lift the pelvis 5 cm above the straight-leg height.
    t.pelvis.translation.z += 0.05;
    match ik.solve(&t) {
        Err(IkError::Unreachable {
            leg: Leg::Right,
            distance_m,
            max_m,
            ..
        }) => {
            assert!(distance_m > max_m, "{distance_m} {max_m}");
            assert!((max_m - (0.68f64.powi(2) + 0.012f64.powi(2)).sqrt()).abs() < 1e-12);
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
    // Move only the left foot 30 cm down: the left leg is the one that cannot reach.
    let mut t = target_of(&d, &[0.0; NUM_JOINTS]);
    t.pelvis.translation.z -= 0.1;
    t.left_foot.translation.z -= 0.3;
    assert!(matches!(
        ik.solve(&t),
        Err(IkError::Unreachable { leg: Leg::Left, .. })
    ));
    // Non-finite input is refused, not propagated.
    let mut t = target_of(&d, &[0.0; NUM_JOINTS]);
    t.pelvis.translation.x = f64::NAN;
    assert_eq!(ik.solve(&t), Err(IkError::NonFinite));
}

#[test]
fn joint_limits_with_the_two_degree_margin() {
    let m = RobotModel::thesis();
    let ik = PostureIk::new(&m).unwrap();
    let margin = 2f64.to_radians();
    let mut q = [0.0; NUM_JOINTS];
    q[3] = -0.5;
    q[10] = 0.5;
    assert!(ik.check_limits(&q, margin).is_ok());
    // Right knee at +4 deg: inside the physical +5 deg, outside 5 - 2 = 3 deg.
    q[3] = 4f64.to_radians();
    match ik.check_limits(&q, margin) {
        Err(IkError::JointLimit {
            joint: 4,
            upper_rad,
            ..
        }) => {
            assert!((upper_rad - 3f64.to_radians()).abs() < 1e-12);
        }
        other => panic!("expected joint 4 limit, got {other:?}"),
    }
    assert!(ik.check_limits(&q, 0.0).is_ok());
    q[3] = f64::NAN;
    assert!(
        ik.check_limits(&q, 0.0).is_err(),
        "NaN is never within limits"
    );
}

#[test]
fn torso_angles_invert_the_waist_chain() {
    let mut rng = Lcg(5);
    for _ in 0..1000 {
        let pelvis = rotation_rpy(
            rng.range(-0.3, 0.3),
            rng.range(-0.3, 0.3),
            rng.range(-1.0, 1.0),
        );
        let (y, p, r) = (
            rng.range(-0.7, 0.7),
            rng.range(-1.0, 1.0),
            rng.range(-0.8, 0.8),
        );
        let torso = pelvis
            * crate::math::rotation(Axis::Z, y)
            * crate::math::rotation(Axis::Y, p)
            * crate::math::rotation(Axis::X, r);
        let [ys, ps, rs] = PostureIk::solve_torso(&pelvis, &torso);
        assert!((ys - y).abs() < 1e-12 && (ps - p).abs() < 1e-12 && (rs - r).abs() < 1e-12);
    }
}
