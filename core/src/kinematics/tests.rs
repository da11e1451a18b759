use super::*;
use crate::math::rotation_rpy;
use crate::model::{LINK_LEFT_TOE, RobotModel};
use crate::test_rng::Lcg;

/// A random posture inside the joint limits (arms within +-60 deg).
pub(crate) fn random_q(model: &RobotModel, rng: &mut Lcg) -> JointVector {
    let mut q = [0.0; NUM_JOINTS];
    for j in 0..NUM_JOINTS {
        let (lo, hi) = (model.lower_rad[j].max(-1.0), model.upper_rad[j].min(1.0));
        q[j] = rng.range(lo, hi);
    }
    q
}

fn fk(model: &RobotModel, root: Root, pose: &Pose, q: &JointVector) -> KinematicsData {
    let mut d = KinematicsData::default();
    forward_kinematics(model, model.tree(root), pose, q, &mut d);
    d
}

#[test]
fn zero_pose_geometry_from_the_link_vectors() {
    let m = RobotModel::thesis();
    let d = fk(&m, Root::RightFoot, &Pose::IDENTITY, &[0.0; NUM_JOINTS]);
    // Ankle = a_2, knee = a_2 + a_4, hip pitch = a_2 + a_4 + a_5, hip yaw adds a_7 (Table 5.1).
    let close = |a: DVec3, b: [f64; 3]| (a - DVec3::from_array(b)).length() < 1e-12;
    assert!(close(d.joint_origin[1], [-0.128, 0.0, 0.093]));
    assert!(close(d.joint_origin[3], [-0.128, 0.0, 0.463]));
    assert!(close(d.joint_origin[4], [-0.128, 0.012, 0.773]));
    assert!(close(d.joint_origin[6], [-0.131, 0.012, 0.837]));
    // Pelvis height above the toe joint, hip yaw level: 0.093 + 0.370 + 0.310 + 0.064 = 0.837 m.
    assert!((d.joint_origin[7].z - 0.837).abs() < 1e-12);
    // The left toe joint: 0.012 + 0.280 + 0.012 = 0.304 m to the left, back on the ground.
    assert!(close(d.joint_origin[13], [0.0, 0.304, 0.0]));
    // Waist at the pelvis centre; shoulders symmetric about it.
    let w = d.joint_origin[14];
    assert!(close(w, [-0.131, 0.152, 0.837]));
    let (rs, ls) = (d.joint_origin[17], d.joint_origin[18]);
    assert!((rs.y + ls.y - 2.0 * w.y).abs() < 1e-12 && (rs.z - ls.z).abs() < 1e-12);
    // Leg length from ankle to hip pitch, straight: |a_4 + a_5|.
    let leg = (d.joint_origin[4] - d.joint_origin[1]).length();
    assert!((leg - (0.68f64.powi(2) + 0.012f64.powi(2)).sqrt()).abs() < 1e-12);
}

#[test]
fn com_at_zero_pose_matches_a_direct_sum_of_the_tables() {
    let m = RobotModel::thesis();
    let p = m.params();
    let d = fk(&m, Root::RightFoot, &Pose::IDENTITY, &[0.0; NUM_JOINTS]);
    let com = center_of_mass(&m, &d);
    // Independent path: walk the predecessor chain of the raw tables for each link.
    let joint_pos = |n: u8| {
        let mut acc = DVec3::ZERO;
        let mut cur = Some(n);
        while let Some(c) = cur {
            let jp = &p.joints[usize::from(c) - 1];
            acc += DVec3::from_array(jp.link_vector_m);
            cur = jp.predecessor;
        }
        acc
    };
    let mut sum = DVec3::ZERO;
    for (k, l) in p.links.iter().enumerate() {
        let inboard = p.joints.iter().find(|j| usize::from(j.child_link) == k + 1);
        let frame = inboard.map_or(DVec3::ZERO, |j| joint_pos(j.number));
        sum += (frame + DVec3::from_array(l.com_vector_m)) * m.link_mass_kg[k];
    }
    let direct = sum / 64.2;
    assert!((com - direct).length() < 1e-12, "{com} vs {direct}");
    // Sanity: about mid-way between the feet, above the hips' level minus a bit.
    assert!(
        com.y > 0.10 && com.y < 0.20 && com.z > 0.6 && com.z < 1.0,
        "{com}"
    );
}

#[test]
fn three_trees_place_the_robot_identically() {
    let m = RobotModel::thesis();
    let mut rng = Lcg(42);
    for _ in 0..500 {
        let q = random_q(&m, &mut rng);
        let base = Pose::new(rotation_rpy(0.1, -0.2, 0.3), DVec3::new(0.2, -0.1, 0.05));
        let r = fk(&m, Root::RightFoot, &base, &q);
        let l = fk(&m, Root::LeftFoot, &r.link_pose(LINK_LEFT_TOE), &q);
        let p = fk(&m, Root::Pelvis, &r.link_pose(LINK_PELVIS), &q);
        for k in 0..NUM_LINKS {
            for other in [&l, &p] {
                assert!(
                    (r.link_com[k] - other.link_com[k]).length() < 1e-12,
                    "link {k}"
                );
                assert!(
                    crate::math::max_abs_diff(&r.link_rotation[k], &other.link_rotation[k]) < 1e-12
                );
            }
        }
        for j in 0..NUM_JOINTS {
            assert!((r.joint_origin[j] - l.joint_origin[j]).length() < 1e-12);
            assert!((r.joint_origin[j] - p.joint_origin[j]).length() < 1e-12);
        }
        let c = center_of_mass(&m, &r);
        assert!((c - center_of_mass(&m, &l)).length() < 1e-12);
        assert!((c - center_of_mass(&m, &p)).length() < 1e-12);
    }
}

/// Whether `knee` lies ahead (+x) of the line from `hip` to `ankle`, in the sagittal plane.
fn knee_ahead(hip: DVec3, knee: DVec3, ankle: DVec3) -> bool {
    let t = (knee.z - hip.z) / (ankle.z - hip.z);
    knee.x > hip.x + t * (ankle.x - hip.x) + 0.01
}

#[test]
fn joint_signs_follow_table_7_2() {
    // Knee flexion is negative on the right and positive on the left (Table 7.2): both bend the
    // knee forward of the hip-ankle line, as a human knee bends.
    let m = RobotModel::thesis();
    for root in [Root::Pelvis, Root::RightFoot, Root::LeftFoot] {
        let mut q = [0.0; NUM_JOINTS];
        q[3] = -0.5;
        q[10] = 0.5;
        let d = fk(&m, root, &Pose::IDENTITY, &q);
        let o = &d.joint_origin;
        assert!(knee_ahead(o[4], o[3], o[1]), "right knee, {root:?}");
        assert!(knee_ahead(o[9], o[10], o[11]), "left knee, {root:?}");
    }
}

/// A smooth joint trajectory q(t) = q0 + qd t + qdd t^2 / 2.
fn at(q0: &JointVector, qd: &JointVector, qdd: &JointVector, t: f64) -> JointVector {
    core::array::from_fn(|j| q0[j] + qd[j] * t + 0.5 * qdd[j] * t * t)
}

#[test]
fn link_motion_matches_finite_differences() {
    let m = RobotModel::thesis();
    let mut rng = Lcg(3);
    let tree = m.tree(Root::RightFoot);
    for _ in 0..50 {
        let q0 = random_q(&m, &mut rng);
        let qd: JointVector = core::array::from_fn(|_| rng.range(-1.0, 1.0));
        let qdd: JointVector = core::array::from_fn(|_| rng.range(-2.0, 2.0));
        let d0 = fk(&m, Root::RightFoot, &Pose::IDENTITY, &q0);
        let mut mo = LinkMotion::default();
        link_motion(tree, &d0, &qd, &qdd, &mut mo);
        let h = 1e-4;
        let dp = fk(&m, Root::RightFoot, &Pose::IDENTITY, &at(&q0, &qd, &qdd, h));
        let dm = fk(
            &m,
            Root::RightFoot,
            &Pose::IDENTITY,
            &at(&q0, &qd, &qdd, -h),
        );
        for k in 0..NUM_LINKS {
            let v = (dp.link_com[k] - dm.link_com[k]) / (2.0 * h);
            let a = (dp.link_com[k] - 2.0 * d0.link_com[k] + dm.link_com[k]) / (h * h);
            assert!((v - mo.com_velocity[k]).length() < 1e-7, "v link {k}");
            assert!((a - mo.com_acceleration[k]).length() < 1e-4, "a link {k}");
            // Angular velocity from the rotation's derivative: skew(w) = Rdot R^T.
            let rdot = (dp.link_rotation[k] - dm.link_rotation[k]) * (1.0 / (2.0 * h));
            let s = rdot * d0.link_rotation[k].transpose();
            let w = DVec3::new(s.y_axis.z, s.z_axis.x, s.x_axis.y);
            assert!(
                (w - mo.omega[k]).length() < 1e-6,
                "w link {k}: {w} vs {}",
                mo.omega[k]
            );
        }
    }
}

#[test]
fn static_zmp_is_the_gcom_and_dynamic_zmp_matches_momentum_rates() {
    let m = RobotModel::thesis();
    let tree = m.tree(Root::RightFoot);
    let mut rng = Lcg(11);
    let g = m.gravity();
    for _ in 0..30 {
        let q0 = random_q(&m, &mut rng);
        let zero = [0.0; NUM_JOINTS];
        let d0 = fk(&m, Root::RightFoot, &Pose::IDENTITY, &q0);
        let mut mo = LinkMotion::default();
        link_motion(tree, &d0, &zero, &zero, &mut mo);
        let zmp = zero_moment_point(&m, &d0, &mo, 0.0).unwrap();
        let gcom = ground_center_of_mass(center_of_mass(&m, &d0), 0.0);
        assert!((zmp - gcom).length() < 1e-12, "static ZMP = GCoM");

        // Moving: compare with the ZMP from finite-difference rates of the total momenta.
        let qd: JointVector = core::array::from_fn(|_| rng.range(-0.5, 0.5));
        let qdd: JointVector = core::array::from_fn(|_| rng.range(-1.0, 1.0));
        link_motion(tree, &d0, &qd, &qdd, &mut mo);
        let zmp = zero_moment_point(&m, &d0, &mo, 0.0).unwrap();
        let momenta = |t: f64| {
            let q = at(&q0, &qd, &qdd, t);
            let qdt: JointVector = core::array::from_fn(|j| qd[j] + qdd[j] * t);
            let d = fk(&m, Root::RightFoot, &Pose::IDENTITY, &q);
            let mut mo = LinkMotion::default();
            link_motion(tree, &d, &qdt, &zero, &mut mo);
            let (mut lin, mut ang) = (DVec3::ZERO, DVec3::ZERO);
            for k in 0..NUM_LINKS {
                let mv = mo.com_velocity[k] * m.link_mass_kg[k];
                lin += mv;
                ang += d.link_com[k].cross(mv) + link_inertia_world(&m, &d, k) * mo.omega[k];
            }
            (lin, ang)
        };
        let h = 1e-5;
        let ((lp, ap), (lm, am)) = (momenta(h), momenta(-h));
        let force = (lp - lm) / (2.0 * h) + DVec3::Z * (m.total_mass_kg * g);
        let mut moment = (ap - am) / (2.0 * h);
        for k in 0..NUM_LINKS {
            moment += d0.link_com[k].cross(DVec3::Z * (m.link_mass_kg[k] * g));
        }
        // Moment about P on the ground vanishes in x, y: P = (-M_y / F_z, M_x / F_z) for P_z = 0.
        let px = -moment.y / force.z;
        let py = moment.x / force.z;
        assert!(
            (zmp.x - px).abs() < 1e-6 && (zmp.y - py).abs() < 1e-6,
            "{zmp} vs ({px}, {py})"
        );
    }
}

#[test]
fn cop_from_points_equals_cop_from_the_wrench() {
    // Eq. (2.3) and Eq. (3.4)-(3.5) agree. Forces act at sole points (z = 0); the sensor centre
    // sits `h` above the sole. With h = 0 and vertical forces this is the thesis's formula; with
    // shear forces the height term keeps the two equal.
    let pts = [
        DVec3::new(0.05, 0.04, 0.0),
        DVec3::new(0.05, -0.04, 0.0),
        DVec3::new(-0.15, 0.0, 0.0),
    ];
    let fz = [120.0, 80.0, 300.0];
    let cop = cop_from_point_forces(&pts, &fz).unwrap();
    for (h, shear) in [(0.0, 0.0), (0.05, 1.0)] {
        let mut w = Wrench::default();
        for (k, (p, f)) in pts.iter().zip(fz).enumerate() {
            let force = DVec3::new(shear * (10.0 + k as f64), -shear * 7.0, f);
            w.force_n += force;
            w.moment_nm += (*p - DVec3::Z * h).cross(force);
        }
        let (x, y) = cop_from_wrench(&w, h, 1.0).unwrap();
        assert!(
            (x - cop.x).abs() < 1e-14 && (y - cop.y).abs() < 1e-14,
            "h = {h}: ({x}, {y}) vs {cop}"
        );
    }
    assert!(cop_from_wrench(&Wrench::default(), 0.0, 1.0).is_none());
    assert!(cop_from_point_forces(&pts, &[0.0; 3]).is_none());
}
