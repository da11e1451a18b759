//! The thesis's numbers, table by table. Everything a user may change lives in
//! [`RobotParams`]; this file only fills it with the defaults. Values not in the thesis are
//! marked `CHOSEN` and explained in `docs/model.md`.

use super::*;
use alloc::string::ToString;
use alloc::vec;

const DEG: f64 = core::f64::consts::PI / 180.0;

/// One row of Table 5.1 (b_i) and Table 5.4 (mass, inertia).
fn link(
    number: u8,
    name: &str,
    mass_kg: f64,
    inertia: [f64; 3],
    com: [f64; 3],
    corrected: bool,
) -> LinkParams {
    LinkParams {
        number,
        name: name.to_string(),
        mass_kg,
        inertia_diag_kgm2: inertia,
        com_vector_m: com,
        mass_corrected: corrected,
    }
}

/// One joint: Table 5.1 (a_i), Tables 5.2/5.3 (chains), Table 7.2 (limits), Table 4.5 / B.1 (EPOS).
#[allow(clippy::too_many_arguments)]
fn joint(
    number: u8,
    name: &str,
    axis: Axis,
    predecessor: Option<u8>,
    link_vector: [f64; 3],
    links: (u8, u8),
    drive: Option<&str>,
    limits_deg: (f64, f64),
    limit_source: LimitSource,
    epos_ids: &[u8],
    can_bus: Option<u8>,
) -> JointParams {
    JointParams {
        number,
        name: name.to_string(),
        axis,
        predecessor,
        link_vector_m: link_vector,
        parent_link: links.0,
        child_link: links.1,
        drive: drive.map(|d| d.to_string()),
        lower_rad: limits_deg.0 * DEG,
        upper_rad: limits_deg.1 * DEG,
        limit_source,
        epos_ids: epos_ids.to_vec(),
        can_bus,
    }
}

fn motor(catalogue: &str, power_w: f64, kt: f64, i_n: f64, rpm: f64) -> MotorParams {
    MotorParams {
        catalogue: catalogue.to_string(),
        power_w,
        torque_constant_nm_per_a: kt,
        nominal_current_a: i_n,
        nominal_speed_rpm: rpm,
    }
}

/// Table 3.1 (motor, Harmonic Drive, belt, total ratio) and Table 5.5 (motor-shaft inertias).
#[allow(clippy::too_many_arguments)]
fn drive(
    name: &str,
    motor: MotorParams,
    motors_per_joint: u8,
    harmonic_drive: &str,
    hd_ratio: f64,
    belt_teeth: [f64; 2],
    total_gear_ratio: f64,
    inertia_e7: [f64; 4],
) -> DriveParams {
    DriveParams {
        name: name.to_string(),
        motor,
        motors_per_joint,
        harmonic_drive: harmonic_drive.to_string(),
        harmonic_drive_ratio: hd_ratio,
        belt_teeth,
        total_gear_ratio,
        rotor_inertia_kgm2: inertia_e7[0] * 1e-7,
        belt_inertia_kgm2: inertia_e7[1] * 1e-7,
        harmonic_drive_inertia_kgm2: inertia_e7[2] * 1e-7,
        motor_shaft_inertia_kgm2: inertia_e7[3] * 1e-7,
        // Set from the ratios once every drive is known (`scale_friction_by_ratio`).
        friction_scale: 1.0,
    }
}

/// The drive Appendix C measured the friction on.
const FRICTION_REFERENCE_DRIVE: &str = "hip_yaw";

/// CHOSEN: Appendix C measured one drive (the hip yaw, n G = 211) and the thesis applies its
/// values to all. A drive's friction sits mostly on its fast side (motor brushes and bearings,
/// belt, wave generator: Section 5.4 puts half of it on the motor shaft) and reaches the joint
/// multiplied by the ratio and the number of motors, so a drive with less reach than the hip
/// yaw gets n G / (n G)_hip_yaw of it: the arms 0.59 (6.0 Nm, below their 9.1 Nm rated torque,
/// where 10.19 Nm exceeded it), the ankle roll 0.95. Drives with more reach keep the measured
/// value: scaling a single measurement up (to 30 Nm on the ankle pitch) is an extrapolation
/// nothing in the thesis supports, while the arms' 10.19 Nm is physically impossible for a
/// drive rated 9.1 Nm. Full n G scaling is `drives/K/friction_scale` per drive (docs/model.md).
fn scale_friction_by_ratio(drives: &mut [DriveParams]) {
    let reach = |d: &DriveParams| f64::from(d.motors_per_joint) * d.total_gear_ratio;
    let Some(reference) = drives
        .iter()
        .find(|d| d.name == FRICTION_REFERENCE_DRIVE)
        .map(reach)
    else {
        return;
    };
    for d in drives {
        d.friction_scale = (reach(d) / reference).min(1.0);
    }
}

impl RobotParams {
    /// The AAU-BOT1 of the thesis, with the gaps filled as documented in `docs/model.md`.
    pub fn thesis() -> Self {
        use Axis::{X, Y, Z};
        use LimitSource::{Chosen, Thesis};
        // CHOSEN: catalogue-like Maxon RE data (24 V windings); the thesis gives only the power
        // rating (Table 3.1) and the rotor inertia (Table 5.5), which identify RE 30/35/40.
        let re30 = motor("Maxon RE 30, 60 W", 60.0, 0.0259, 3.44, 7630.0);
        let re35 = motor("Maxon RE 35, 90 W", 90.0, 0.0302, 3.32, 6650.0);
        let re40 = motor("Maxon RE 40, 150 W", 150.0, 0.0302, 5.77, 6940.0);
        let mut params = RobotParams {
            gravity_mps2: 9.82,
            links: vec![
                link(
                    1,
                    "right_toe",
                    0.172,
                    [0.00033, 0.00015, 0.00047],
                    [0.000, 0.000, -0.014],
                    false,
                ),
                link(
                    2,
                    "right_foot",
                    2.321,
                    [0.0062, 0.0130, 0.0114],
                    [-0.151, -0.011, 0.053],
                    false,
                ),
                link(
                    3,
                    "right_ankle_cross_axle",
                    0.470,
                    [0.00017, 0.00034, 0.00040],
                    [-0.006, 0.006, 0.000],
                    false,
                ),
                link(
                    4,
                    "right_shin",
                    5.275,
                    [0.0727, 0.0725, 0.0129],
                    [-0.002, 0.032, 0.124],
                    true,
                ),
                link(
                    5,
                    "right_thigh",
                    6.656,
                    [0.0910, 0.0926, 0.0238],
                    [-0.002, 0.034, 0.166],
                    true,
                ),
                link(
                    6,
                    "right_hip_cross_axle",
                    0.640,
                    [0.00043, 0.00032, 0.00061],
                    [-0.002, -0.007, 0.000],
                    false,
                ),
                link(
                    7,
                    "right_hip_bracket",
                    3.052,
                    [0.0158, 0.0120, 0.0088],
                    [-0.050, -0.028, 0.044],
                    false,
                ),
                link(
                    8,
                    "pelvis",
                    4.689,
                    [0.0525, 0.0122, 0.0629],
                    [-0.022, 0.140, 0.016],
                    false,
                ),
                link(
                    9,
                    "left_hip_bracket",
                    3.052,
                    [0.0158, 0.0120, 0.0088],
                    [-0.046, 0.028, -0.021],
                    false,
                ),
                link(
                    10,
                    "left_hip_cross_axle",
                    0.640,
                    [0.00043, 0.00032, 0.00061],
                    [-0.002, 0.007, 0.000],
                    false,
                ),
                link(
                    11,
                    "left_thigh",
                    6.656,
                    [0.0910, 0.0926, 0.0238],
                    [-0.002, 0.046, -0.144],
                    true,
                ),
                link(
                    12,
                    "left_shin",
                    5.279,
                    [0.0729, 0.0727, 0.0129],
                    [-0.002, -0.031, -0.245],
                    true,
                ),
                link(
                    13,
                    "left_ankle_cross_axle",
                    0.470,
                    [0.00017, 0.00034, 0.00040],
                    [0.006, -0.006, 0.000],
                    false,
                ),
                link(
                    14,
                    "left_foot",
                    2.321,
                    [0.0062, 0.0130, 0.0114],
                    [-0.024, 0.011, -0.040],
                    false,
                ),
                link(
                    15,
                    "left_toe",
                    0.172,
                    [0.00033, 0.00015, 0.00047],
                    [0.000, 0.000, -0.015],
                    false,
                ),
                link(
                    16,
                    "waist_bracket",
                    2.167,
                    [0.0094, 0.0066, 0.0055],
                    [-0.004, -0.038, 0.109],
                    false,
                ),
                link(
                    17,
                    "waist_cross_axle",
                    0.754,
                    [0.00034, 0.00094, 0.00119],
                    [-0.005, -0.003, 0.000],
                    false,
                ),
                link(
                    18,
                    "torso",
                    11.681,
                    [0.6378, 0.3674, 0.3748],
                    [-0.007, -0.005, 0.281],
                    true,
                ),
                link(
                    19,
                    "right_arm",
                    0.906,
                    [0.0133, 0.0291, 0.0161],
                    [0.096, 0.000, -0.238],
                    false,
                ),
                link(
                    20,
                    "left_arm",
                    0.906,
                    [0.0133, 0.0291, 0.0161],
                    [0.096, 0.000, -0.238],
                    false,
                ),
            ],
            joints: vec![
                joint(
                    1,
                    "right_toe_pitch",
                    Y,
                    None,
                    [0.0, 0.0, 0.0],
                    (1, 2),
                    None,
                    (-45.0, 45.0),
                    Chosen,
                    &[],
                    None,
                ),
                joint(
                    2,
                    "right_ankle_roll",
                    X,
                    Some(1),
                    [-0.128, 0.0, 0.093],
                    (2, 3),
                    Some("ankle_roll"),
                    (-10.99, 42.17),
                    Thesis,
                    &[2],
                    Some(5),
                ),
                joint(
                    3,
                    "right_ankle_pitch",
                    Y,
                    Some(2),
                    [0.0, 0.0, 0.0],
                    (3, 4),
                    Some("ankle_pitch"),
                    (-24.95, 25.67),
                    Thesis,
                    &[3, 23],
                    Some(5),
                ),
                joint(
                    4,
                    "right_knee_pitch",
                    Y,
                    Some(3),
                    [0.0, 0.0, 0.370],
                    (4, 5),
                    Some("knee_pitch"),
                    (-67.52, 5.0),
                    Thesis,
                    &[4, 24],
                    Some(5),
                ),
                joint(
                    5,
                    "right_hip_pitch",
                    Y,
                    Some(4),
                    [0.0, 0.012, 0.310],
                    (5, 6),
                    Some("hip_pitch"),
                    (-15.17, 37.18),
                    Thesis,
                    &[5],
                    Some(3),
                ),
                joint(
                    6,
                    "right_hip_roll",
                    X,
                    Some(5),
                    [0.0, 0.0, 0.0],
                    (6, 7),
                    Some("hip_roll"),
                    (-18.76, 15.73),
                    Thesis,
                    &[6, 25],
                    Some(3),
                ),
                joint(
                    7,
                    "right_hip_yaw",
                    Z,
                    Some(6),
                    [-0.003, 0.0, 0.064],
                    (7, 8),
                    Some("hip_yaw"),
                    (-30.0, 30.0),
                    Chosen,
                    &[7],
                    Some(3),
                ),
                joint(
                    8,
                    "left_hip_yaw",
                    Z,
                    Some(7),
                    [0.0, 0.280, 0.0],
                    (8, 9),
                    Some("hip_yaw"),
                    (-30.0, 30.0),
                    Chosen,
                    &[8],
                    Some(2),
                ),
                joint(
                    9,
                    "left_hip_roll",
                    X,
                    Some(8),
                    [0.003, 0.0, -0.064],
                    (9, 10),
                    Some("hip_roll"),
                    (-18.76, 15.73),
                    Thesis,
                    &[9, 30],
                    Some(2),
                ),
                joint(
                    10,
                    "left_hip_pitch",
                    Y,
                    Some(9),
                    [0.0, 0.0, 0.0],
                    (10, 11),
                    Some("hip_pitch"),
                    (-37.18, 15.17),
                    Thesis,
                    &[10],
                    Some(2),
                ),
                joint(
                    11,
                    "left_knee_pitch",
                    Y,
                    Some(10),
                    [0.0, 0.012, -0.310],
                    (11, 12),
                    Some("knee_pitch"),
                    (-5.0, 67.52),
                    Thesis,
                    &[11, 31],
                    Some(4),
                ),
                joint(
                    12,
                    "left_ankle_pitch",
                    Y,
                    Some(11),
                    [0.0, 0.0, -0.370],
                    (12, 13),
                    Some("ankle_pitch"),
                    (-25.67, 24.95),
                    Thesis,
                    &[12, 32],
                    Some(4),
                ),
                joint(
                    13,
                    "left_ankle_roll",
                    X,
                    Some(12),
                    [0.0, 0.0, 0.0],
                    (13, 14),
                    Some("ankle_roll"),
                    (-10.99, 42.17),
                    Thesis,
                    &[13],
                    Some(4),
                ),
                joint(
                    14,
                    "left_toe_pitch",
                    Y,
                    Some(13),
                    [0.128, 0.0, -0.093],
                    (14, 15),
                    None,
                    (-45.0, 45.0),
                    Chosen,
                    &[],
                    None,
                ),
                // CHOSEN: a_15 = [0 0 0] in Table 5.1 puts the waist above the right hip; the arms
                // are symmetric about the torso, so the waist yaw sits at the pelvis centre, half
                // of a_8 from the right hip yaw.
                joint(
                    15,
                    "waist_yaw",
                    Z,
                    Some(7),
                    [0.0, 0.140, 0.0],
                    (8, 16),
                    Some("waist_yaw"),
                    (-45.0, 45.0),
                    Chosen,
                    &[15],
                    Some(1),
                ),
                joint(
                    16,
                    "waist_pitch",
                    Y,
                    Some(15),
                    [0.0, 0.0, 0.150],
                    (16, 17),
                    Some("waist_pitch"),
                    (-60.0, 60.0),
                    Thesis,
                    &[16],
                    Some(1),
                ),
                joint(
                    17,
                    "waist_roll",
                    X,
                    Some(16),
                    [0.0, 0.0, 0.0],
                    (17, 18),
                    Some("waist_roll"),
                    (-50.0, 50.0),
                    Thesis,
                    &[17],
                    Some(1),
                ),
                joint(
                    18,
                    "right_arm_pitch",
                    Y,
                    Some(17),
                    [0.005, -0.305, 0.419],
                    (18, 19),
                    Some("shoulder_pitch"),
                    (-180.0, 180.0),
                    Chosen,
                    &[18],
                    Some(3),
                ),
                joint(
                    19,
                    "left_arm_pitch",
                    Y,
                    Some(17),
                    [0.005, 0.305, 0.419],
                    (18, 20),
                    Some("shoulder_pitch"),
                    (-180.0, 180.0),
                    Chosen,
                    &[19],
                    Some(2),
                ),
            ],
            mass_correction: MassCorrection {
                drawing_total_kg: 58.275,
                robot_total_kg: 64.2,
            },
            drives: vec![
                drive(
                    "shoulder_pitch",
                    re30.clone(),
                    1,
                    "CPU-S 14-100",
                    100.0,
                    [20.0, 16.0],
                    125.0,
                    [34.5, 5.1, 25.0, 55.6],
                ),
                drive(
                    "waist_roll",
                    re35.clone(),
                    1,
                    "CPU-S 14-100",
                    100.0,
                    [57.0, 19.0],
                    300.0,
                    [64.7, 291.1, 25.0, 358.6],
                ),
                drive(
                    "waist_pitch",
                    re40.clone(),
                    1,
                    "CPU-S 17-120",
                    120.0,
                    [57.0, 19.0],
                    360.0,
                    [138.0, 317.1, 59.0, 461.7],
                ),
                drive(
                    "waist_yaw",
                    re30.clone(),
                    1,
                    "CPU-S 17-100",
                    100.0,
                    [46.0, 16.0],
                    288.0,
                    [34.5, 108.0, 59.0, 149.6],
                ),
                drive(
                    "hip_roll",
                    re40.clone(),
                    2,
                    "CPU-S 20-120",
                    120.0,
                    [69.0, 30.0],
                    276.0,
                    [138.0, 557.6, 137.0, 859.5],
                ),
                drive(
                    "hip_pitch",
                    re40.clone(),
                    1,
                    "CPU-S 20-120",
                    120.0,
                    [57.0, 28.0],
                    244.0,
                    [138.0, 239.7, 137.0, 464.8],
                ),
                drive(
                    "hip_yaw",
                    re30,
                    1,
                    "CPU-S 17-100",
                    100.0,
                    [40.0, 19.0],
                    211.0,
                    [34.5, 51.0, 59.0, 98.8],
                ),
                drive(
                    "knee_pitch",
                    re40.clone(),
                    2,
                    "CPU-S 17-100",
                    100.0,
                    [52.0, 39.0],
                    133.0,
                    [138.0, 211.1, 59.0, 520.3],
                ),
                drive(
                    "ankle_roll",
                    re35,
                    1,
                    "CPU-S 14-100",
                    100.0,
                    [44.0, 22.0],
                    200.0,
                    [64.7, 78.9, 25.0, 149.8],
                ),
                // The text prints the belt as 35/28, but 160 * 35/28 = 200, not the printed 311, and
                // Eq. (5.30) reproduces the printed 354.3e-7 kgm^2 only with 35/18: 35/18 it is.
                drive(
                    "ankle_pitch",
                    re40,
                    2,
                    "CPU-S 20-160",
                    160.0,
                    [35.0, 18.0],
                    311.0,
                    [138.0, 42.1, 137.0, 354.3],
                ),
            ],
            gear: GearParams {
                stiffness_nm_per_rad: 1.0,
                efficiency: 0.82,
                damping_nms_per_rad: 0.012,
            },
            friction: FrictionParams {
                viscous_nms_per_rad: 5.28,
                coulomb_nm: 10.19,
                stiction_nm: 1.0,
                motor_side_share: 0.5,
            },
            sensors: SensorParams {
                encoder_pulses_per_rev: 512,
                encoder_quadcounts_per_rev: 2048,
                potentiometer_bits: 10,
                potentiometer_span_rad: 270.0 * DEG,
                potentiometer_noise_rad: 0.5 * DEG,
            },
            fts: FtsParams {
                max_load: [1000.0, 1000.0, 2000.0, 200.0, 230.0, 30.0],
                calibration_right: [
                    [-0.0247, 0.0301, -0.0007, -0.1314, -0.0077, 0.0190],
                    [-0.0012, 0.0194, -0.0004, 0.0090, 0.0035, 0.0119],
                    [0.2070, -0.0041, 0.2041, 0.0220, 0.2032, -0.0019],
                    [0.0066, -0.0001, 0.0006, -0.0011, -0.0052, -0.0002],
                    [-0.0024, 0.0004, 0.0076, 0.0031, -0.0033, -0.0003],
                    [0.0002, -0.0021, 0.0001, -0.0010, -0.0003, -0.0015],
                ],
                calibration_left: [
                    [-0.0198, -0.0073, 0.0029, -0.0160, -0.0184, 0.0225],
                    [-0.0000, 0.0139, 0.0004, 0.0241, 0.0043, 0.0041],
                    [0.2093, 0.0008, 0.2093, -0.0113, 0.2102, 0.0001],
                    [0.0064, -0.0005, 0.0006, -0.0009, -0.0055, 0.0002],
                    [-0.0032, 0.0002, 0.0073, 0.0012, -0.0037, -0.0000],
                    [0.0001, -0.0012, -0.0001, -0.0025, -0.0005, -0.0005],
                ],
                // CHOSEN: the FTS sits between ankle and foot (Figure 3.1); its centre is put
                // 0.05 m below the ankle joint.
                centre_below_ankle_m: 0.05,
            },
            foot: FootGeometry {
                toe_front_x_m: 0.05,
                heel_centre_x_m: -0.17,
                half_width_m: 0.06,
                sole_z_m: 0.0,
                heel_circle_points: 30,
            },
            toe_spring_nm_per_rad: 50.0,
        };
        scale_friction_by_ratio(&mut params.drives);
        params
    }
}
