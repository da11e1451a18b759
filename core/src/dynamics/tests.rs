use super::*;
use crate::kinematics::{
    KinematicsData, LinkMotion, center_of_mass, forward_kinematics, link_inertia_world, link_motion,
};
use crate::math::{Pose, rotation_rpy};
use crate::test_rng::Lcg;

fn random_q(m: &RobotModel, rng: &mut Lcg) -> JointVector {
    core::array::from_fn(|j| rng.range(m.lower_rad[j].max(-1.0), m.upper_rad[j].min(1.0)))
}

fn random_vec(n: usize, rng: &mut Lcg, scale: f64) -> [f64; MAX_DOF] {
    let mut v = [0.0; MAX_DOF];
    for x in v.iter_mut().take(n) {
        *x = rng.range(-scale, scale);
    }
    v
}

const KINDS: [DynKind; 3] = [DynKind::RightFoot, DynKind::LeftFoot, DynKind::Floating];

#[test]
fn sizes_and_names() {
    let m = RobotModel::thesis();
    let r = DynModel::new(&m, DynKind::RightFoot);
    assert_eq!(r.dof(), 17);
    assert!(
        !r.coordinate_names().iter().any(|n| n.contains("toe")),
        "toes removed"
    );
    let f = DynModel::new(&m, DynKind::Floating);
    assert_eq!(f.dof(), 25);
    assert_eq!(f.coordinate_names()[0], "base_vx");
    assert!(
        f.coordinate_names()
            .iter()
            .any(|n| n == "j05_right_hip_pitch")
    );
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let m = RobotModel::thesis();
    let mut rng = Lcg(1);
    let mut data = DynData::default();
    for kind in KINDS {
        let dm = DynModel::new(&m, kind);
        for _ in 0..200 {
            let q = random_q(&m, &mut rng);
            let mut mm = DofMatrix::zeros(dm.dof());
            dm.crba(&q, &mut data, &mut mm);
            for r in 0..dm.dof() {
                for c in 0..dm.dof() {
                    assert!((mm.a[r][c] - mm.a[c][r]).abs() < 1e-12);
                }
            }
            assert!(mm.cholesky().is_some(), "{kind:?} not positive definite");
        }
        if kind == DynKind::Floating {
            let mut mm = DofMatrix::zeros(25);
            dm.crba(&[0.0; 19], &mut data, &mut mm);
            for k in 0..3 {
                assert!(
                    (mm.a[k][k] - 64.2).abs() < 1e-9,
                    "base block holds the total mass"
                );
            }
        }
    }
}

#[test]
fn rnea_equals_m_qdd_plus_v_plus_g_and_crba_matches_rnea_differences() {
    let m = RobotModel::thesis();
    let mut rng = Lcg(2);
    let mut data = DynData::default();
    for kind in KINDS {
        let dm = DynModel::new(&m, kind);
        let n = dm.dof();
        for _ in 0..50 {
            let q = random_q(&m, &mut rng);
            let rot = rotation_rpy(
                rng.range(-0.3, 0.3),
                rng.range(-0.3, 0.3),
                rng.range(-1.0, 1.0),
            );
            let (qd, qdd) = (random_vec(n, &mut rng, 1.0), random_vec(n, &mut rng, 2.0));
            let mut tau = [0.0; MAX_DOF];
            dm.rnea(&rot, &q, &qd[..n], &qdd[..n], &mut data, &mut tau[..n]);
            let mut mm = DofMatrix::zeros(n);
            dm.crba(&q, &mut data, &mut mm);
            let (mut v, mut g, mut mq) = ([0.0; MAX_DOF], [0.0; MAX_DOF], [0.0; MAX_DOF]);
            dm.velocity_term(&rot, &q, &qd[..n], &mut data, &mut v[..n]);
            dm.gravity_term(&rot, &q, &mut data, &mut g[..n]);
            mm.mul_vec(&qdd, &mut mq);
            for k in 0..n {
                let sum = mq[k] + v[k] + g[k];
                assert!(
                    (tau[k] - sum).abs() < 1e-9 * (1.0 + tau[k].abs()),
                    "{kind:?} coordinate {k}: {} vs {sum}",
                    tau[k]
                );
            }
            // Columns of M as differences of RNEA in the acceleration (RNEA is affine in qdd).
            let h = 1e-3;
            for col in 0..n {
                let mut e = qdd;
                e[col] += h;
                let mut t2 = [0.0; MAX_DOF];
                dm.rnea(&rot, &q, &qd[..n], &e[..n], &mut data, &mut t2[..n]);
                for r in 0..n {
                    assert!(
                        ((t2[r] - tau[r]) / h - mm.a[r][col]).abs() < 1e-7,
                        "{kind:?} M[{r}][{col}]"
                    );
                }
            }
        }
    }
}

#[test]
fn kinetic_energy_matches_the_links_velocities() {
    // Independent: 1/2 qd^T M qd against sum of 1/2 m v^2 + 1/2 w^T I w from the kinematics.
    let m = RobotModel::thesis();
    let dm = DynModel::new(&m, DynKind::RightFoot);
    let mut rng = Lcg(3);
    let mut data = DynData::default();
    for _ in 0..50 {
        let q = toes_flat(&random_q(&m, &mut rng));
        let qd17 = random_vec(17, &mut rng, 1.0);
        let mut qd19 = [0.0; 19];
        for (k, j) in dm.coordinate_joints().iter().enumerate() {
            qd19[*j] = qd17[k];
        }
        let mut mm = DofMatrix::zeros(17);
        dm.crba(&q, &mut data, &mut mm);
        let mut mq = [0.0; MAX_DOF];
        mm.mul_vec(&qd17, &mut mq);
        let t_dyn: f64 = 0.5 * (0..17).map(|k| qd17[k] * mq[k]).sum::<f64>();
        let mut kd = KinematicsData::default();
        forward_kinematics(&m, m.tree(Root::RightFoot), &Pose::IDENTITY, &q, &mut kd);
        let mut mo = LinkMotion::default();
        link_motion(m.tree(Root::RightFoot), &kd, &qd19, &[0.0; 19], &mut mo);
        let t_kin: f64 = (0..NUM_LINKS)
            .map(|k| {
                let w = mo.omega[k];
                0.5 * m.link_mass_kg[k] * mo.com_velocity[k].length_squared()
                    + 0.5 * w.dot(link_inertia_world(&m, &kd, k) * w)
            })
            .sum();
        assert!(
            (t_dyn - t_kin).abs() < 1e-10 * (1.0 + t_kin),
            "{t_dyn} vs {t_kin}"
        );
    }
}

#[test]
fn gravity_term_is_the_gradient_of_the_potential_energy() {
    let m = RobotModel::thesis();
    let dm = DynModel::new(&m, DynKind::LeftFoot);
    let mut rng = Lcg(4);
    let mut data = DynData::default();
    let pe = |q: &JointVector| {
        let mut kd = KinematicsData::default();
        forward_kinematics(&m, m.tree(Root::LeftFoot), &Pose::IDENTITY, q, &mut kd);
        m.total_mass_kg * m.gravity() * center_of_mass(&m, &kd).z
    };
    for _ in 0..30 {
        let q = toes_flat(&random_q(&m, &mut rng));
        let mut g = [0.0; MAX_DOF];
        dm.gravity_term(&DMat3::IDENTITY, &q, &mut data, &mut g[..17]);
        for (k, j) in dm.coordinate_joints().iter().enumerate() {
            let h = 1e-6;
            let (mut qp, mut qm) = (q, q);
            qp[*j] += h;
            qm[*j] -= h;
            let fd = (pe(&qp) - pe(&qm)) / (2.0 * h);
            assert!(
                (fd - g[k]).abs() < 1e-5,
                "joint {}: {fd} vs {}",
                j + 1,
                g[k]
            );
        }
    }
}

#[test]
fn velocity_term_satisfies_the_energy_identity() {
    // qd^T V(q, qd) = 1/2 qd^T M_dot qd (M_dot - 2C is skew-symmetric).
    let m = RobotModel::thesis();
    let mut rng = Lcg(5);
    let mut data = DynData::default();
    for kind in KINDS {
        let dm = DynModel::new(&m, kind);
        let n = dm.dof();
        for _ in 0..20 {
            let q = random_q(&m, &mut rng);
            let qd = random_vec(n, &mut rng, 1.0);
            let mut v = [0.0; MAX_DOF];
            dm.velocity_term(&DMat3::IDENTITY, &q, &qd[..n], &mut data, &mut v[..n]);
            let lhs: f64 = (0..n).map(|k| qd[k] * v[k]).sum();
            // M_dot along the joint motion (the floating base's pose does not enter M).
            let h = 1e-6;
            let step = |s: f64| {
                let mut qq = q;
                for (k, j) in dm.coordinate_joints().iter().enumerate() {
                    qq[*j] += s * qd[dm.base_dof() + k];
                }
                let mut mm = DofMatrix::zeros(n);
                dm.crba(&qq, &mut DynData::default(), &mut mm);
                mm
            };
            let (mp, mn) = (step(h), step(-h));
            let mut rhs = 0.0;
            for r in 0..n {
                for c in 0..n {
                    rhs += 0.5 * qd[r] * (mp.a[r][c] - mn.a[r][c]) / (2.0 * h) * qd[c];
                }
            }
            if kind != DynKind::Floating {
                assert!(
                    (lhs - rhs).abs() < 1e-6 * (1.0 + lhs.abs()),
                    "{kind:?}: {lhs} vs {rhs}"
                );
            }
        }
    }
}

#[test]
fn floating_base_falls_freely_at_g() {
    let m = RobotModel::thesis();
    let dm = DynModel::new(&m, DynKind::Floating);
    let mut rng = Lcg(6);
    let mut data = DynData::default();
    for _ in 0..20 {
        let q = random_q(&m, &mut rng);
        let rot = rotation_rpy(
            rng.range(-0.5, 0.5),
            rng.range(-0.5, 0.5),
            rng.range(-3.0, 3.0),
        );
        // At rest with no forces: M a = -bias.
        let mut bias = [0.0; MAX_DOF];
        dm.gravity_term(&rot, &q, &mut data, &mut bias[..25]);
        let mut mm = DofMatrix::zeros(25);
        dm.crba(&q, &mut data, &mut mm);
        let rhs: [f64; MAX_DOF] = core::array::from_fn(|k| -bias[k]);
        let mut acc = [0.0; MAX_DOF];
        mm.solve_spd(&rhs, &mut acc).unwrap();
        let g_body = rot.transpose() * DVec3::new(0.0, 0.0, -m.gravity());
        for k in 0..3 {
            assert!(
                (acc[k] - g_body[k]).abs() < 1e-9,
                "linear {k}: {} vs {}",
                acc[k],
                g_body[k]
            );
            assert!(acc[3 + k].abs() < 1e-9, "no rotation");
        }
        for (k, a) in acc.iter().enumerate().take(25).skip(6) {
            assert!(a.abs() < 1e-9, "joint coordinate {k} accelerates");
        }
    }
}

#[test]
fn mass_and_bias_equals_crba_and_rnea() {
    let m = RobotModel::thesis();
    let mut rng = Lcg(8);
    for kind in KINDS {
        let dm = DynModel::new(&m, kind);
        let n = dm.dof();
        let q = random_q(&m, &mut rng);
        let qd = random_vec(n, &mut rng, 1.0);
        let (mut data, mut m1, mut m2) =
            (DynData::default(), DofMatrix::zeros(n), DofMatrix::zeros(n));
        let (mut b1, mut b2) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
        dm.mass_and_bias(
            &DMat3::IDENTITY,
            &q,
            &qd[..n],
            &mut data,
            &mut m1,
            &mut b1[..n],
        );
        dm.crba(&q, &mut data, &mut m2);
        dm.rnea(
            &DMat3::IDENTITY,
            &q,
            &qd[..n],
            &[0.0; MAX_DOF][..n],
            &mut data,
            &mut b2[..n],
        );
        assert_eq!(m1, m2);
        assert_eq!(b1, b2);
    }
}

#[test]
fn external_forces_map_by_virtual_work() {
    // tau_k = F . dP/dq_k for a force F at a point P of the left foot (SSP-R model).
    let m = RobotModel::thesis();
    let dm = DynModel::new(&m, DynKind::RightFoot);
    let mut rng = Lcg(9);
    let foot = crate::model::LINK_LEFT_FOOT;
    let local = DVec3::new(0.05, -0.02, -0.03);
    let point = |q: &JointVector| {
        let mut kd = KinematicsData::default();
        forward_kinematics(&m, m.tree(Root::RightFoot), &Pose::IDENTITY, q, &mut kd);
        (
            kd.link_rotation[foot] * local + kd.link_anchor[foot],
            kd.link_rotation[foot],
        )
    };
    for _ in 0..20 {
        let q = toes_flat(&random_q(&m, &mut rng));
        let f = DVec3::new(
            rng.range(-50.0, 50.0),
            rng.range(-50.0, 50.0),
            rng.range(-50.0, 50.0),
        );
        let (_, r) = point(&q);
        let fb = r.transpose() * f;
        let mut f_ext = [spatial::Force::default(); NUM_LINKS];
        f_ext[dm.body_of_link(foot)] = spatial::Force {
            n: local.cross(fb),
            f: fb,
        };
        let mut data = DynData::default();
        let mut mm = DofMatrix::zeros(17);
        dm.crba(&q, &mut data, &mut mm);
        let mut tau = [0.0; MAX_DOF];
        dm.external_generalized(&data, &f_ext, &mut tau[..17]);
        for (k, j) in dm.coordinate_joints().iter().enumerate() {
            let h = 1e-6;
            let (mut qp, mut qm) = (q, q);
            qp[*j] += h;
            qm[*j] -= h;
            let dp = (point(&qp).0 - point(&qm).0) / (2.0 * h);
            assert!(
                (f.dot(dp) - tau[k]).abs() < 1e-5,
                "joint {}: {} vs {}",
                j + 1,
                f.dot(dp),
                tau[k]
            );
        }
    }
}
