use super::*;
use crate::model::RobotParams;

fn model_with(f: impl FnOnce(&mut RobotParams)) -> RobotModel {
    let mut p = RobotParams::thesis();
    f(&mut p);
    RobotModel::new(p).unwrap()
}

#[test]
fn free_fall_accelerates_at_g() {
    let m = RobotModel::thesis();
    let mut plant = Plant::new(
        &m,
        PlantSettings {
            contact: false,
            ..Default::default()
        },
    )
    .unwrap();
    let mut s = plant.standing(&[0.0; NUM_JOINTS]);
    s.base.translation.z += 1.0;
    let z0 = s.base.translation.z;
    let steps = 400; // 0.2 s
    for _ in 0..steps {
        plant.step(&mut s, &[0.0; NUM_JOINTS]);
    }
    let t = s.time_s;
    let fall = z0 - s.base.translation.z;
    let expected = 0.5 * m.gravity() * t * t;
    // Semi-implicit Euler: within one step's worth of velocity.
    assert!(
        (fall - expected).abs() < m.gravity() * t * plant.settings().dt_s * 1.01,
        "{fall} vs {expected}"
    );
    assert!(
        (s.base_velocity.v.z + m.gravity() * t).abs() < 1e-6,
        "vertical speed g t: {} vs {} (w {}, qd {:?})",
        s.base_velocity.v.z,
        -m.gravity() * t,
        s.base_velocity.w,
        s.qd
    );
    assert!(
        s.base_velocity.w.length() < 1e-9,
        "no rotation from gravity alone"
    );
}

#[test]
fn energy_is_conserved_without_friction_damping_and_contact() {
    // A lossless plant (gear efficiency 1, no friction, no damping, no ground): total energy
    // (kinetic, gravity, gear and toe springs, motor shafts) over 10 s.
    // Weightless (gravity would turn the fall's potential energy into a huge kinetic energy and
    // hide the error), lossless gears.
    let m = model_with(|p| {
        p.gear.efficiency = 1.0;
        p.gravity_mps2 = 1e-12;
    });
    let settings = PlantSettings {
        friction: false,
        gear_damping: false,
        contact: false,
        toe_damping_nms_per_rad: 0.0,
        dt_s: 0.0001,
        ..Default::default()
    };
    let mut plant = Plant::new(&m, settings).unwrap();
    let mut q = [0.0; NUM_JOINTS];
    q[3] = -0.4;
    q[10] = 0.4;
    let mut s = plant.standing(&q);
    s.base.translation.z += 5.0;
    for j in 0..NUM_JOINTS {
        s.qd[j] = 0.3 * ((j as f64) * 0.7).sin();
    }
    let e0 = plant.energy(&s);
    let mut worst: f64 = 0.0;
    let steps = (10.0 / settings.dt_s) as usize;
    for k in 0..steps {
        plant.step(&mut s, &[0.0; NUM_JOINTS]);
        if k % 500 == 0 {
            worst = worst.max((plant.energy(&s) - e0).abs());
        }
    }
    // Stated tolerance: 1 % of the initial energy over 10 s.
    let tol = 0.01 * e0;
    assert!(
        e0 > 0.1 && worst < tol,
        "energy drift {worst} J of {e0} J (tolerance {tol} J)"
    );
}

fn hold(plant: &mut Plant, s: &mut PlantState, seconds: f64) -> (f64, DVec3) {
    let reference = s.q;
    let steps = (seconds / plant.settings().dt_s) as usize;
    let mut out = PlantOutputs::default();
    for _ in 0..steps {
        let i = plant.hold(s, &reference);
        out = plant.step(s, &i);
        assert!(plant.fall(s).is_none(), "fell at {}", s.time_s);
    }
    (out.foot_normal_n[0] + out.foot_normal_n[1], out.com)
}

#[test]
fn standing_with_joints_held_carries_the_weight_and_stays_put() {
    let m = RobotModel::thesis();
    let mut plant = Plant::new(&m, PlantSettings::default()).unwrap();
    let mut s = plant.standing(&[0.0; NUM_JOINTS]);
    // Settle from unloaded gears, then 10 s.
    let (_, com_settled) = hold(&mut plant, &mut s, 1.0);
    let (normal, com_end) = hold(&mut plant, &mut s, 10.0);
    let weight = m.total_mass_kg * m.gravity();
    assert!(
        (normal - weight).abs() < 0.01 * weight,
        "normal force {normal} N vs weight {weight} N"
    );
    let drift = (com_end - com_settled).length();
    assert!(drift < 1e-3, "CoM drift {drift} m");
}

#[test]
fn a_strong_push_makes_it_fall_and_the_fall_is_reported() {
    let m = RobotModel::thesis();
    let mut plant = Plant::new(&m, PlantSettings::default()).unwrap();
    let mut s = plant.standing(&[0.0; NUM_JOINTS]);
    let reference = s.q;
    s.base_velocity.v.y = 1.5; // a shove to the left
    let mut fell = None;
    for _ in 0..(4.0 / plant.settings().dt_s) as usize {
        let i = plant.hold(&s, &reference);
        plant.step(&mut s, &i);
        if let Some(f) = plant.fall(&s) {
            fell = Some((f, s.time_s));
            break;
        }
    }
    assert!(fell.is_some(), "a 1.5 m/s shove should topple the robot");
}

#[test]
fn sensors_read_the_standing_robot() {
    use super::sensors::{SensorSettings, Sensors};
    let m = RobotModel::thesis();
    let mut plant = Plant::new(&m, PlantSettings::default()).unwrap();
    let mut s = plant.standing(&[0.0; NUM_JOINTS]);
    let reference = s.q;
    let mut sensors = Sensors::new(&plant, SensorSettings::default());
    let mut last = None;
    for _ in 0..2000 {
        let i = plant.hold(&s, &reference);
        let out = plant.step(&mut s, &i);
        last = Some(sensors.read(&plant, &s, &out));
    }
    let r = last.unwrap();
    // The FTS carry the weight above them: total minus feet and toes.
    let feet: f64 = [0, 1, 13, 14].iter().map(|k| m.link_mass_kg[*k]).sum();
    let fz = r.fts_wrench[0].force_n.z + r.fts_wrench[1].force_n.z;
    assert!(
        (fz - (m.total_mass_kg - feet) * m.gravity()).abs() < 0.02 * m.total_mass_kg * m.gravity(),
        "{fz}"
    );
    // Strain -> wrench with the calibration matrix and the zero point gives the wrench back.
    let zero = sensors.fts_zero();
    let w = crate::fts::wrench_from_strain(
        &m.params().fts.calibration_right,
        &r.fts_strain[0],
        &zero[0],
    );
    assert!(
        (w.force_n.z - r.fts_wrench[0].force_n.z).abs() < 5.0,
        "{} vs {}",
        w.force_n.z,
        r.fts_wrench[0].force_n.z
    );
    // Encoders on the motor side: G theta + torsion in quadcounts.
    let expect =
        libm::floor((311.0 * s.q[2] + s.gear_torsion[2]) * 2048.0 / core::f64::consts::TAU) as i32;
    assert_eq!(r.encoder_qc[2], expect);
    assert_eq!(r.encoder_qc[0], 0, "passive toe has no encoder");
    // Potentiometer near mid scale at the zero pose; IMU upright, feeling +g.
    assert!((i32::from(r.potentiometer[4]) - 512).abs() < 20);
    assert!(r.imu_euler_deg[0].abs() < 1.0 && r.imu_euler_deg[1].abs() < 1.0);
    assert!(
        (r.imu_specific_force.z - m.gravity()).abs() < 0.5,
        "{:?}",
        r.imu_specific_force
    );
    // Same seed, same numbers.
    let mut a = Sensors::new(&plant, SensorSettings::default());
    let mut b = Sensors::new(&plant, SensorSettings::default());
    let out = PlantOutputs::default();
    assert_eq!(a.read(&plant, &s, &out), b.read(&plant, &s, &out));
    let mut c = Sensors::new(
        &plant,
        SensorSettings {
            seed: 2,
            ..Default::default()
        },
    );
    assert_ne!(
        c.read(&plant, &s, &out).fts_strain,
        a.read(&plant, &s, &out).fts_strain
    );
}

#[test]
fn bad_settings_are_refused_by_name() {
    let m = RobotModel::thesis();
    let e = Plant::new(
        &m,
        PlantSettings {
            dt_s: f64::NAN,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert_eq!(e.field, "dt_s");
    let e = Plant::new(
        &m,
        PlantSettings {
            contact_damping_ns_per_m: -1.0,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert_eq!(e.field, "contact_damping_ns_per_m");
}

#[test]
fn momentum_about_the_com_is_constant_without_external_forces() {
    // Weightless, no ground, no friction: only internal (gear, toe spring) forces act, so the
    // linear momentum and the angular momentum about the CoM stay constant.
    use crate::dynamics::{DofMatrix, DynData, DynKind, DynModel};
    let m = model_with(|p| p.gravity_mps2 = 1e-12);
    let settings = PlantSettings {
        friction: false,
        contact: false,
        ..Default::default()
    };
    let mut plant = Plant::new(&m, settings).unwrap();
    let dm = DynModel::new(&m, DynKind::Floating);
    let mut s = plant.standing(&[0.0; NUM_JOINTS]);
    for j in 0..NUM_JOINTS {
        s.qd[j] = 0.4 * ((j as f64) * 1.3).cos();
    }
    s.base_velocity.w = DVec3::new(0.1, -0.2, 0.3);
    let momentum = |s: &PlantState| {
        let mut nu = [0.0; MAX_DOF];
        nu[..3].copy_from_slice(&s.base_velocity.v.to_array());
        nu[3..6].copy_from_slice(&s.base_velocity.w.to_array());
        for (k, j) in dm.coordinate_joints().iter().enumerate() {
            nu[6 + k] = s.qd[*j];
        }
        let mut mm = DofMatrix::zeros(25);
        dm.crba(&s.q, &mut DynData::default(), &mut mm);
        let mut h = [0.0; MAX_DOF];
        mm.mul_vec(&nu, &mut h);
        // Base rows: linear and angular momentum at the pelvis origin, pelvis coordinates.
        let r = s.base.rotation;
        let lin = r * DVec3::new(h[0], h[1], h[2]);
        let ang_o = r * DVec3::new(h[3], h[4], h[5]);
        let mut kin = KinematicsData::default();
        forward_kinematics(&m, m.tree(Root::Pelvis), &s.base, &s.q, &mut kin);
        let com = center_of_mass(&m, &kin);
        // About the CoM: L_c = L_o + (o - c) x p.
        (lin, ang_o + (s.base.translation - com).cross(lin))
    };
    let (p0, l0) = momentum(&s);
    for _ in 0..2000 {
        plant.step(&mut s, &[0.0; NUM_JOINTS]);
    }
    let (p1, l1) = momentum(&s);
    // Stated tolerance: 0.1 % over 1 s (semi-implicit Euler with the base velocity in the pelvis
    // frame conserves momentum only to the integration error).
    assert!(
        (p1 - p0).length() < 1e-3 * p0.length(),
        "linear {p0} -> {p1}"
    );
    assert!(
        (l1 - l0).length() < 1e-3 * l0.length(),
        "angular {l0} -> {l1}"
    );
}

#[test]
fn stepping_is_deterministic() {
    let m = RobotModel::thesis();
    let run = || {
        let mut plant = Plant::new(&m, PlantSettings::default()).unwrap();
        let mut s = plant.standing(&[0.0; NUM_JOINTS]);
        let reference = s.q;
        s.base_velocity.v.x = 0.05;
        for _ in 0..1000 {
            let i = plant.hold(&s, &reference);
            plant.step(&mut s, &i);
        }
        s
    };
    assert_eq!(run(), run(), "same inputs, same state, bit for bit");
}
