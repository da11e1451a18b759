//! Parameters of AAU-BOT1 and the validated model built from them.
//!
//! [`RobotParams`] is plain, serialisable data: the thesis's tables (see [`RobotParams::thesis`])
//! that a user may edit and save as JSON. [`RobotModel::new`] checks every value and derives what
//! the algorithms need (corrected masses, zero-pose geometry, kinematic trees). A model never
//! changes after it is built; everything that moves lives in state structs elsewhere.
//!
//! Numbering follows the thesis: joints 1-19 (1-7 right toe .. right hip yaw, 8-14 left hip yaw ..
//! left toe, 15-17 waist yaw, pitch, roll, 18/19 arm pitch) and links 1-20 (Table 5.4). In code,
//! arrays are indexed from 0 (`joint number - 1`).

mod thesis;

pub mod tree;

use crate::math::Axis;
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;
use core::fmt;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use tree::{KinematicTree, Root};

/// Number of joints (19: 17 actuated, 2 passive toes).
pub const NUM_JOINTS: usize = 19;

/// Number of actuated joints.
pub const ACTUATED_COUNT: usize = 17;

/// The actuated joints (0-based thesis numbers): all but the passive toes 1 and 14.
pub const ACTUATED: [usize; ACTUATED_COUNT] =
    [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 14, 15, 16, 17, 18];

/// The passive toe joints (right, left), 0-based: the thesis's joints 1 and 14.
pub const TOE_JOINTS: [usize; 2] = [0, 13];
/// Number of links (Table 5.4).
pub const NUM_LINKS: usize = 20;

/// Where a joint limit comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LimitSource {
    /// Table 7.2.
    Thesis,
    /// Not in the thesis ("?" or "-" in Table 7.2): chosen, see `docs/model.md`.
    Chosen,
}

/// One link: Table 5.4 (mass and diagonal inertia from the drawing) and Table 5.1 (b_i).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkParams {
    /// Thesis link number, 1-20.
    pub number: u8,
    /// Name, snake case (`right_shin`).
    pub name: String,
    /// Mass from the Solidworks drawing, before the correction of Section 5.3.1 [kg].
    pub mass_kg: f64,
    /// Diagonal of the inertia tensor about the link CoM, drawing values [kg m^2].
    pub inertia_diag_kgm2: [f64; 3],
    /// CoM vector b_i: from the link's inboard joint (SSP-R chain) to its CoM, zero pose [m].
    pub com_vector_m: [f64; 3],
    /// Whether the mass correction of Section 5.3.1 scales this link (thighs, shins, torso).
    pub mass_corrected: bool,
}

/// One joint: axis, place in the SSP-R chain (Tables 5.1-5.2), limits (Table 7.2), drive, EPOS.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointParams {
    /// Thesis joint number, 1-19.
    pub number: u8,
    /// Name, snake case (`right_hip_pitch`).
    pub name: String,
    /// Rotation axis in the joint frame (all frames are aligned at the zero pose).
    pub axis: Axis,
    /// The joint before this one in the SSP-R chain (Table 5.2); `None` for joint 1.
    pub predecessor: Option<u8>,
    /// Link vector a_i from the predecessor joint to this joint, zero pose [m] (Table 5.1).
    pub link_vector_m: [f64; 3],
    /// Link on the SSP-R root side of the joint.
    pub parent_link: u8,
    /// Link on the far side; the joint angle turns it relative to `parent_link`.
    pub child_link: u8,
    /// Name of the drive type in [`RobotParams::drives`]; `None` for the passive toes.
    pub drive: Option<String>,
    /// Lower limit [rad].
    pub lower_rad: f64,
    /// Upper limit [rad].
    pub upper_rad: f64,
    /// Where the limits come from.
    pub limit_source: LimitSource,
    /// EPOS node ids driving this joint (second id: second motor of a dual joint).
    pub epos_ids: Vec<u8>,
    /// CAN bus (1-5) of the EPOS nodes.
    pub can_bus: Option<u8>,
}

/// A DC motor (Maxon RE series).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorParams {
    /// Catalogue name.
    pub catalogue: String,
    /// Power rating (Table 3.1) [W].
    pub power_w: f64,
    /// Torque constant k_t [Nm/A] (not in the thesis: catalogue-like value).
    pub torque_constant_nm_per_a: f64,
    /// Nominal (max. continuous) current i_N [A] (not in the thesis: catalogue-like value).
    pub nominal_current_a: f64,
    /// Nominal motor speed [rpm] (not in the thesis: catalogue-like value).
    pub nominal_speed_rpm: f64,
}

/// A drive type: Table 3.1 (motors, gears, belts) and Table 5.5 (motor-shaft inertias).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveParams {
    /// Drive type name (`hip_roll`), referenced by [`JointParams::drive`].
    pub name: String,
    /// The motor.
    pub motor: MotorParams,
    /// Motors per joint (2 for hip roll, knee pitch and ankle pitch).
    pub motors_per_joint: u8,
    /// Harmonic Drive gear designation.
    pub harmonic_drive: String,
    /// Harmonic Drive ratio.
    pub harmonic_drive_ratio: f64,
    /// Belt sprocket teeth, driven / driving.
    pub belt_teeth: [f64; 2],
    /// Total gear ratio G from joint to motor (Table 3.1, last column).
    pub total_gear_ratio: f64,
    /// I_motor per motor [kg m^2] (Table 5.5).
    pub rotor_inertia_kgm2: f64,
    /// I_belt [kg m^2] (Table 5.5).
    pub belt_inertia_kgm2: f64,
    /// I_CPU of the Harmonic Drive [kg m^2] (Table 5.5).
    pub harmonic_drive_inertia_kgm2: f64,
    /// I_m, total motor-shaft inertia of the joint, all motors [kg m^2] (Table 5.5, Eq. 5.30).
    pub motor_shaft_inertia_kgm2: f64,
    /// This drive's friction as a multiple of Appendix C's (measured on the hip yaw drive):
    /// every Coulomb, viscous and stiction value of [`FrictionParams`] is scaled by it. Not in
    /// the thesis: the built-in model uses n G / (n G)_hip_yaw (most of a drive's friction sits
    /// on its fast side, motor, belt and wave generator, and reaches the joint multiplied by the
    /// ratio and the number of motors; docs/model.md). A model file without it gets 1.
    #[serde(default = "unit_scale")]
    pub friction_scale: f64,
}

fn unit_scale() -> f64 {
    1.0
}

/// The joint-side friction of one drive: [`FrictionParams`] scaled by its
/// [`DriveParams::friction_scale`] (Coulomb, viscous, stiction; whole drive, joint side).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveFriction {
    /// mu [Nm s/rad].
    pub viscous_nms_per_rad: f64,
    /// tau_c [Nm].
    pub coulomb_nm: f64,
    /// tau_s above Coulomb [Nm].
    pub stiction_nm: f64,
}

impl DriveParams {
    /// Belt ratio G_belt.
    pub fn belt_ratio(&self) -> f64 {
        self.belt_teeth[0] / self.belt_teeth[1]
    }

    /// I_m from its parts by Eq. (5.30): I_motor + I_belt + I_CPU / G_belt^2 (all motors).
    pub fn motor_shaft_inertia_eq_5_30(&self) -> f64 {
        let g = self.belt_ratio();
        f64::from(self.motors_per_joint) * self.rotor_inertia_kgm2
            + self.belt_inertia_kgm2
            + self.harmonic_drive_inertia_kgm2 / (g * g)
    }
}

/// Mass correction of Section 5.3.1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassCorrection {
    /// Total mass of the Solidworks drawing [kg] (58.275).
    pub drawing_total_kg: f64,
    /// Weighed mass of the robot [kg] (64.2).
    pub robot_total_kg: f64,
}

/// Gear model parameters, Table 5.6 (motor side).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearParams {
    /// K_g, gear torsion stiffness on the high-speed shaft [Nm/rad].
    pub stiffness_nm_per_rad: f64,
    /// eta_g, gear efficiency.
    pub efficiency: f64,
    /// mu_g, gear slack damping [Nm/(rad/s)].
    pub damping_nms_per_rad: f64,
}

/// Friction of one drive train, Appendix C (joint side, whole drive; see `docs/model.md`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionParams {
    /// mu, viscous friction [Nm/(rad/s)] (thesis prints "Nm").
    pub viscous_nms_per_rad: f64,
    /// tau_c, Coulomb friction [Nm].
    pub coulomb_nm: f64,
    /// tau_s, stiction above Coulomb [Nm].
    pub stiction_nm: f64,
    /// Share of the friction put on the motor shaft (Section 5.4: "distributed equally").
    pub motor_side_share: f64,
}

/// Joint sensors, Section 3.2.1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorParams {
    /// Encoder pulses per motor turn (512 CPT).
    pub encoder_pulses_per_rev: u32,
    /// Quadrature counts per motor turn (2048).
    pub encoder_quadcounts_per_rev: u32,
    /// Potentiometer A/D resolution [bit] (10).
    pub potentiometer_bits: u8,
    /// Potentiometer measurement span [rad] (270 deg).
    pub potentiometer_span_rad: f64,
    /// Potentiometer noise, one standard deviation [rad] (not in the thesis).
    pub potentiometer_noise_rad: f64,
}

/// Force-torque sensors, Section 3.2.2 and Appendix A.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FtsParams {
    /// Overload limits |Fx|, |Fy|, |Fz| [N], |Mx|, |My|, |Mz| [Nm] (Table 3.2).
    pub max_load: [f64; 6],
    /// Calibration matrix of the right FTS, Eq. (A.5): rows Fx..Mz, columns Vs1 Vb1 Vs2 Vb2 Vs3 Vb3.
    pub calibration_right: [[f64; 6]; 6],
    /// Calibration matrix of the left FTS, Eq. (A.6).
    pub calibration_left: [[f64; 6]; 6],
    /// Distance of the FTS centre below the ankle joint [m] (not in the thesis).
    pub centre_below_ankle_m: f64,
}

/// Sole outline of each foot, relative to its toe joint in the foot frame (not in the thesis).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FootGeometry {
    /// x of the front edge of the toe, ahead of the toe joint [m].
    pub toe_front_x_m: f64,
    /// x of the centre of the heel's half circle [m].
    pub heel_centre_x_m: f64,
    /// Half the width of the foot, also the heel radius [m].
    pub half_width_m: f64,
    /// z of the sole below the toe joint (0: the toe joint lies on the ground, as in App. D) [m].
    pub sole_z_m: f64,
    /// Points on the heel's half circle (Appendix D.2.2: 30).
    pub heel_circle_points: u16,
}

/// Every parameter of AAU-BOT1, as data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotParams {
    /// Gravitational acceleration g [m/s^2] (Eq. 2.2: 9.82).
    pub gravity_mps2: f64,
    /// Links 1-20.
    pub links: Vec<LinkParams>,
    /// Joints 1-19.
    pub joints: Vec<JointParams>,
    /// Mass correction, Section 5.3.1.
    pub mass_correction: MassCorrection,
    /// Drive types, Tables 3.1 and 5.5.
    pub drives: Vec<DriveParams>,
    /// Gear model, Table 5.6.
    pub gear: GearParams,
    /// Friction, Appendix C.
    pub friction: FrictionParams,
    /// Encoders and potentiometers, Section 3.2.1.
    pub sensors: SensorParams,
    /// Force-torque sensors.
    pub fts: FtsParams,
    /// Foot sole outline.
    pub foot: FootGeometry,
    /// Toe spring constant k_t [Nm/rad] (Eq. 5.12; value not in the thesis).
    pub toe_spring_nm_per_rad: f64,
}

impl Default for RobotParams {
    fn default() -> Self {
        Self::thesis()
    }
}

/// A parameter set that cannot make a model.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelError {
    /// A field holds a value outside its domain.
    InvalidValue {
        /// Path of the field, as in the JSON (`links[3].mass_kg`).
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The tables do not describe one tree of 19 joints and 20 links.
    Structure(String),
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::InvalidValue { field, reason } => write!(f, "{field}: {reason}"),
            ModelError::Structure(s) => write!(f, "model structure: {s}"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ModelError {}

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ModelError {
    ModelError::InvalidValue {
        field: field.into(),
        reason: reason.into(),
    }
}

fn check_positive(field: &str, v: f64) -> Result<(), ModelError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be finite and > 0, got {v}")))
    }
}

fn check_non_negative(field: &str, v: f64) -> Result<(), ModelError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be finite and >= 0, got {v}")))
    }
}

fn check_finite(field: &str, v: &[f64]) -> Result<(), ModelError> {
    match v.iter().find(|x| !x.is_finite()) {
        None => Ok(()),
        Some(x) => Err(invalid(field, format!("must be finite, got {x}"))),
    }
}

/// The validated, immutable model of AAU-BOT1.
///
/// Built once from [`RobotParams`]; holds the derived quantities the algorithms read.
#[derive(Clone, Debug)]
pub struct RobotModel {
    params: RobotParams,
    /// Link masses after the correction of Section 5.3.1 [kg].
    pub link_mass_kg: [f64; NUM_LINKS],
    /// Diagonal inertias after the correction [kg m^2].
    pub link_inertia_kgm2: [DVec3; NUM_LINKS],
    /// Total mass [kg].
    pub total_mass_kg: f64,
    /// Joint axes.
    pub joint_axis: [Axis; NUM_JOINTS],
    /// Parent link index (0-based) of each joint in the SSP-R orientation.
    pub joint_parent: [usize; NUM_JOINTS],
    /// Child link index (0-based) of each joint in the SSP-R orientation.
    pub joint_child: [usize; NUM_JOINTS],
    /// Joint origins at the zero pose, SSP-R body frame (Eq. 5.7 with all angles 0) [m].
    pub joint_zero_m: [DVec3; NUM_JOINTS],
    /// Link CoMs at the zero pose, SSP-R body frame (Eq. 5.6 with all angles 0) [m].
    pub link_com_zero_m: [DVec3; NUM_LINKS],
    /// Each link's reference point at the zero pose (its inboard joint; the pelvis centre for
    /// the pelvis): link frames are placed there, aligned with the body frame at the zero pose.
    pub link_anchor_zero_m: [DVec3; NUM_LINKS],
    /// Each link's CoM relative to its anchor, link frame (`link_com_zero_m - link_anchor_zero_m`).
    pub link_com_local_m: [DVec3; NUM_LINKS],
    /// Lower joint limits [rad].
    pub lower_rad: [f64; NUM_JOINTS],
    /// Upper joint limits [rad].
    pub upper_rad: [f64; NUM_JOINTS],
    /// Total gear ratio of each joint (0 for the passive toes).
    pub gear_ratio: [f64; NUM_JOINTS],
    trees: [KinematicTree; 3],
}

/// Link index (0-based) of the right toe, root of the SSP-R tree.
pub const LINK_RIGHT_TOE: usize = 0;
/// Link index of the right foot.
pub const LINK_RIGHT_FOOT: usize = 1;
/// Link index of the pelvis.
pub const LINK_PELVIS: usize = 7;
/// Link index of the left foot.
pub const LINK_LEFT_FOOT: usize = 13;
/// Link index of the left toe, root of the SSP-L tree.
pub const LINK_LEFT_TOE: usize = 14;
/// Link index of the torso.
pub const LINK_TORSO: usize = 17;
/// The links below each force-torque sensor (right, left): the foot and its toe. The sensor sits
/// between the ankle and the foot, so it reads the ground's force on them plus their weight.
pub const BELOW_FTS: [[usize; 2]; 2] = [
    [LINK_RIGHT_FOOT, LINK_RIGHT_TOE],
    [LINK_LEFT_FOOT, LINK_LEFT_TOE],
];
/// Joint index (0-based) of the waist yaw joint, whose origin is the pelvis centre.
pub const JOINT_WAIST_YAW: usize = 14;

impl RobotModel {
    /// The thesis's AAU-BOT1.
    pub fn thesis() -> Self {
        // The built-in tables are checked by the tests; failing here is a programming error.
        Self::new(RobotParams::thesis()).expect("built-in thesis parameters are valid")
    }

    /// Validates `params` and derives the model.
    pub fn new(params: RobotParams) -> Result<Self, ModelError> {
        validate_scalars(&params)?;
        let (joint_parent, joint_child, joint_axis) = validate_structure(&params)?;
        let (link_mass_kg, link_inertia_kgm2) = corrected_masses(&params)?;
        let total_mass_kg = link_mass_kg.iter().sum();

        // Zero pose: all frames aligned, so positions are sums of link vectors (Eq. 5.7).
        let mut joint_zero_m = [DVec3::ZERO; NUM_JOINTS];
        for j in ssp_r_order(&params) {
            let jp = &params.joints[j];
            let base = jp
                .predecessor
                .map_or(DVec3::ZERO, |p| joint_zero_m[usize::from(p) - 1]);
            joint_zero_m[j] = base + DVec3::from_array(jp.link_vector_m);
        }
        let mut inboard = [None; NUM_LINKS];
        for j in 0..NUM_JOINTS {
            inboard[joint_child[j]] = Some(j);
        }
        let mut link_anchor_zero_m = [DVec3::ZERO; NUM_LINKS];
        let mut link_com_zero_m = [DVec3::ZERO; NUM_LINKS];
        for (k, lp) in params.links.iter().enumerate() {
            // Eq. (5.6): b_i is given in the frame of the link's inboard joint; the root link's
            // frame is the body frame, at joint 1.
            let frame = inboard[k].map_or(joint_zero_m[0], |j| joint_zero_m[j]);
            link_com_zero_m[k] = frame + DVec3::from_array(lp.com_vector_m);
            link_anchor_zero_m[k] = frame;
        }
        link_anchor_zero_m[LINK_PELVIS] = joint_zero_m[JOINT_WAIST_YAW];
        let link_com_local_m = core::array::from_fn(|k| link_com_zero_m[k] - link_anchor_zero_m[k]);

        let mut lower_rad = [0.0; NUM_JOINTS];
        let mut upper_rad = [0.0; NUM_JOINTS];
        let mut gear_ratio = [0.0; NUM_JOINTS];
        for (j, jp) in params.joints.iter().enumerate() {
            lower_rad[j] = jp.lower_rad;
            upper_rad[j] = jp.upper_rad;
            if let Some(d) = &jp.drive {
                gear_ratio[j] = params
                    .drives
                    .iter()
                    .find(|dp| &dp.name == d)
                    .map(|dp| dp.total_gear_ratio)
                    .unwrap_or(0.0);
            }
        }

        let mut model = RobotModel {
            params,
            link_mass_kg,
            link_inertia_kgm2,
            total_mass_kg,
            joint_axis,
            joint_parent,
            joint_child,
            joint_zero_m,
            link_com_zero_m,
            link_anchor_zero_m,
            link_com_local_m,
            lower_rad,
            upper_rad,
            gear_ratio,
            trees: Default::default(),
        };
        model.trees = [
            KinematicTree::build(&model, Root::RightFoot),
            KinematicTree::build(&model, Root::LeftFoot),
            KinematicTree::build(&model, Root::Pelvis),
        ];
        Ok(model)
    }

    /// The parameters the model was built from.
    pub fn params(&self) -> &RobotParams {
        &self.params
    }

    /// The kinematic tree rooted at `root`.
    pub fn tree(&self, root: Root) -> &KinematicTree {
        &self.trees[root as usize]
    }

    /// The drive type of joint `j` (0-based), `None` for a passive toe.
    pub fn drive(&self, j: usize) -> Option<&DriveParams> {
        let name = self.params.joints[j].drive.as_ref()?;
        self.params.drives.iter().find(|d| &d.name == name)
    }

    /// The friction of joint `j`'s drive (Appendix C's values times its friction scale); zero
    /// for a joint without a drive.
    pub fn drive_friction(&self, j: usize) -> DriveFriction {
        let fr = &self.params.friction;
        let k = self.drive(j).map_or(0.0, |d| d.friction_scale);
        DriveFriction {
            viscous_nms_per_rad: k * fr.viscous_nms_per_rad,
            coulomb_nm: k * fr.coulomb_nm,
            stiction_nm: k * fr.stiction_nm,
        }
    }

    /// Gravitational acceleration [m/s^2].
    pub fn gravity(&self) -> f64 {
        self.params.gravity_mps2
    }

    /// Joint name with its thesis number, as in the exports: `j05_right_hip_pitch`.
    pub fn joint_label(&self, j: usize) -> String {
        format!("j{:02}_{}", j + 1, self.params.joints[j].name)
    }

    /// Link name with its thesis number: `l08_pelvis`.
    pub fn link_label(&self, k: usize) -> String {
        format!("l{:02}_{}", k + 1, self.params.links[k].name)
    }
}

/// Order in which joint positions can be accumulated: every predecessor first.
fn ssp_r_order(params: &RobotParams) -> Vec<usize> {
    let mut done = [false; NUM_JOINTS];
    let mut order = Vec::with_capacity(NUM_JOINTS);
    while order.len() < NUM_JOINTS {
        for (j, jp) in params.joints.iter().enumerate() {
            let ready = jp.predecessor.is_none_or(|p| done[usize::from(p) - 1]);
            if !done[j] && ready {
                done[j] = true;
                order.push(j);
            }
        }
    }
    order
}

fn validate_scalars(p: &RobotParams) -> Result<(), ModelError> {
    check_positive("gravity_mps2", p.gravity_mps2)?;
    for (i, l) in p.links.iter().enumerate() {
        check_positive(&format!("links[{i}].mass_kg"), l.mass_kg)?;
        for (a, v) in l.inertia_diag_kgm2.iter().enumerate() {
            check_positive(&format!("links[{i}].inertia_diag_kgm2[{a}]"), *v)?;
        }
        let [ix, iy, iz] = l.inertia_diag_kgm2;
        // A physical body has principal moments that satisfy the triangle inequality.
        let tol = 1e-9;
        if ix + iy < iz - tol || iy + iz < ix - tol || ix + iz < iy - tol {
            return Err(invalid(
                format!("links[{i}].inertia_diag_kgm2"),
                "violates the triangle inequality (no physical body has these moments)",
            ));
        }
        check_finite(&format!("links[{i}].com_vector_m"), &l.com_vector_m)?;
    }
    for (i, j) in p.joints.iter().enumerate() {
        check_finite(&format!("joints[{i}].link_vector_m"), &j.link_vector_m)?;
        check_finite(
            &format!("joints[{i}].lower_rad"),
            &[j.lower_rad, j.upper_rad],
        )?;
        if j.lower_rad >= j.upper_rad {
            return Err(invalid(
                format!("joints[{i}].lower_rad"),
                format!(
                    "must be below upper_rad ({} >= {})",
                    j.lower_rad, j.upper_rad
                ),
            ));
        }
    }
    for (i, d) in p.drives.iter().enumerate() {
        let f = |name: &str| format!("drives[{i}].{name}");
        check_positive(&f("total_gear_ratio"), d.total_gear_ratio)?;
        check_positive(&f("harmonic_drive_ratio"), d.harmonic_drive_ratio)?;
        check_positive(&f("belt_teeth[0]"), d.belt_teeth[0])?;
        check_positive(&f("belt_teeth[1]"), d.belt_teeth[1])?;
        check_positive(
            &f("motor.torque_constant_nm_per_a"),
            d.motor.torque_constant_nm_per_a,
        )?;
        check_positive(&f("motor.nominal_current_a"), d.motor.nominal_current_a)?;
        check_positive(&f("motor.nominal_speed_rpm"), d.motor.nominal_speed_rpm)?;
        check_positive(&f("motor_shaft_inertia_kgm2"), d.motor_shaft_inertia_kgm2)?;
        check_non_negative(&f("friction_scale"), d.friction_scale)?;
        check_non_negative(&f("rotor_inertia_kgm2"), d.rotor_inertia_kgm2)?;
        check_non_negative(&f("belt_inertia_kgm2"), d.belt_inertia_kgm2)?;
        check_non_negative(
            &f("harmonic_drive_inertia_kgm2"),
            d.harmonic_drive_inertia_kgm2,
        )?;
        if d.motors_per_joint == 0 || d.motors_per_joint > 2 {
            return Err(invalid(f("motors_per_joint"), "must be 1 or 2"));
        }
    }
    check_positive(
        "mass_correction.drawing_total_kg",
        p.mass_correction.drawing_total_kg,
    )?;
    check_positive(
        "mass_correction.robot_total_kg",
        p.mass_correction.robot_total_kg,
    )?;
    check_positive("gear.stiffness_nm_per_rad", p.gear.stiffness_nm_per_rad)?;
    check_non_negative("gear.damping_nms_per_rad", p.gear.damping_nms_per_rad)?;
    if !(p.gear.efficiency > 0.0 && p.gear.efficiency <= 1.0) {
        return Err(invalid(
            "gear.efficiency",
            format!("must be in (0, 1], got {}", p.gear.efficiency),
        ));
    }
    check_non_negative(
        "friction.viscous_nms_per_rad",
        p.friction.viscous_nms_per_rad,
    )?;
    check_non_negative("friction.coulomb_nm", p.friction.coulomb_nm)?;
    check_non_negative("friction.stiction_nm", p.friction.stiction_nm)?;
    let share = p.friction.motor_side_share;
    if !(0.0..=1.0).contains(&share) {
        return Err(invalid(
            "friction.motor_side_share",
            format!("must be in [0, 1], got {share}"),
        ));
    }
    if p.sensors.encoder_quadcounts_per_rev == 0 {
        return Err(invalid("sensors.encoder_quadcounts_per_rev", "must be > 0"));
    }
    if p.sensors.potentiometer_bits == 0 || p.sensors.potentiometer_bits > 24 {
        return Err(invalid("sensors.potentiometer_bits", "must be 1-24"));
    }
    check_positive(
        "sensors.potentiometer_span_rad",
        p.sensors.potentiometer_span_rad,
    )?;
    check_non_negative(
        "sensors.potentiometer_noise_rad",
        p.sensors.potentiometer_noise_rad,
    )?;
    for (a, v) in p.fts.max_load.iter().enumerate() {
        check_positive(&format!("fts.max_load[{a}]"), *v)?;
    }
    for (r, row) in p.fts.calibration_right.iter().enumerate() {
        check_finite(&format!("fts.calibration_right[{r}]"), row)?;
    }
    for (r, row) in p.fts.calibration_left.iter().enumerate() {
        check_finite(&format!("fts.calibration_left[{r}]"), row)?;
    }
    check_finite("fts.centre_below_ankle_m", &[p.fts.centre_below_ankle_m])?;
    check_positive("foot.half_width_m", p.foot.half_width_m)?;
    check_finite("foot.sole_z_m", &[p.foot.sole_z_m])?;
    check_finite("foot.toe_front_x_m", &[p.foot.toe_front_x_m])?;
    if !(p.foot.heel_centre_x_m.is_finite() && p.foot.heel_centre_x_m < p.foot.toe_front_x_m) {
        return Err(invalid(
            "foot.heel_centre_x_m",
            "must be finite and behind toe_front_x_m",
        ));
    }
    if p.foot.heel_circle_points < 2 || p.foot.heel_circle_points > 360 {
        return Err(invalid("foot.heel_circle_points", "must be 2-360"));
    }
    check_non_negative("toe_spring_nm_per_rad", p.toe_spring_nm_per_rad)?;
    Ok(())
}

type Structure = ([usize; NUM_JOINTS], [usize; NUM_JOINTS], [Axis; NUM_JOINTS]);

fn validate_structure(p: &RobotParams) -> Result<Structure, ModelError> {
    if p.links.len() != NUM_LINKS {
        return Err(ModelError::Structure(format!(
            "expected {NUM_LINKS} links, got {}",
            p.links.len()
        )));
    }
    if p.joints.len() != NUM_JOINTS {
        return Err(ModelError::Structure(format!(
            "expected {NUM_JOINTS} joints, got {}",
            p.joints.len()
        )));
    }
    for (i, l) in p.links.iter().enumerate() {
        if usize::from(l.number) != i + 1 {
            return Err(invalid(
                format!("links[{i}].number"),
                format!("must be {}", i + 1),
            ));
        }
    }
    let mut parent = [0; NUM_JOINTS];
    let mut child = [0; NUM_JOINTS];
    let mut axis = [Axis::X; NUM_JOINTS];
    let mut has_inboard = [false; NUM_LINKS];
    for (i, j) in p.joints.iter().enumerate() {
        let f = |name: &str| format!("joints[{i}].{name}");
        if usize::from(j.number) != i + 1 {
            return Err(invalid(f("number"), format!("must be {}", i + 1)));
        }
        let link_ok = |n: u8| (1..=NUM_LINKS as u8).contains(&n);
        if !link_ok(j.parent_link) {
            return Err(invalid(f("parent_link"), "must be a link number 1-20"));
        }
        if !link_ok(j.child_link) || j.child_link == j.parent_link {
            return Err(invalid(
                f("child_link"),
                "must be a link number 1-20 other than parent_link",
            ));
        }
        let c = usize::from(j.child_link) - 1;
        if has_inboard[c] {
            return Err(invalid(
                f("child_link"),
                "link is already the child of another joint",
            ));
        }
        has_inboard[c] = true;
        match j.predecessor {
            None if i == 0 => {}
            None => {
                return Err(invalid(
                    f("predecessor"),
                    "only joint 1 starts the SSP-R chain",
                ));
            }
            Some(pred) => {
                if pred == 0 || usize::from(pred) > NUM_JOINTS || usize::from(pred) == i + 1 {
                    return Err(invalid(
                        f("predecessor"),
                        "must be another joint number 1-19",
                    ));
                }
                // The joint's parent link must be the link its predecessor moves.
                if p.joints[usize::from(pred) - 1].child_link != j.parent_link {
                    return Err(invalid(
                        f("parent_link"),
                        "must be the child_link of the predecessor joint",
                    ));
                }
            }
        }
        if let Some(d) = &j.drive
            && !p.drives.iter().any(|dp| &dp.name == d)
        {
            return Err(invalid(
                f("drive"),
                format!("no drive named {d:?} in drives"),
            ));
        }
        parent[i] = usize::from(j.parent_link) - 1;
        child[i] = c;
        axis[i] = j.axis;
    }
    if p.joints[0].parent_link != 1 {
        return Err(invalid(
            "joints[0].parent_link",
            "joint 1 must start at link 1 (right toe)",
        ));
    }
    validate_identifiers(p)?;
    // Every link but the root has exactly one inboard joint; with 19 joints and 20 links and
    // predecessors pointing at earlier parents, this makes a tree. Reject cycles explicitly.
    for (i, j) in p.joints.iter().enumerate() {
        let mut seen = 0;
        let mut cur = j.predecessor;
        while let Some(c) = cur {
            seen += 1;
            if seen > NUM_JOINTS || usize::from(c) == i + 1 {
                return Err(invalid(
                    format!("joints[{i}].predecessor"),
                    "predecessors form a cycle",
                ));
            }
            cur = p.joints[usize::from(c) - 1].predecessor;
        }
    }
    Ok((parent, child, axis))
}

/// Longest link, joint or drive name.
pub const MAX_NAME_LEN: usize = 64;

/// A name that exports (URDF, MJCF), CSV headers and file names carry unchanged: 1-64 of ASCII
/// letters, digits, `_`, `-` and `.`. Anything else (quotes, angle brackets, spaces, control or
/// non-ASCII characters) is refused here rather than escaped everywhere it is written.
fn check_name(field: &str, name: &str) -> Result<(), ModelError> {
    let ok = |b: u8| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.');
    if name.is_empty() || name.len() > MAX_NAME_LEN || !name.bytes().all(ok) {
        return Err(invalid(
            field,
            format!(
                "{:?} is not a name: 1-{MAX_NAME_LEN} of ASCII letters, digits, '_', '-', '.'",
                crate::limits::echo(name)
            ),
        ));
    }
    Ok(())
}

/// Names unique and safe ([`check_name`]); EPOS node ids 1-127 (CANopen's node-id range),
/// unique across the robot, one or two per driven joint and none on a passive one, each joint's
/// drives on one CAN bus 1-5.
fn validate_identifiers(p: &RobotParams) -> Result<(), ModelError> {
    for (i, l) in p.links.iter().enumerate() {
        check_name(&format!("links[{i}].name"), &l.name)?;
        if let Some(k) = p.links[..i].iter().position(|o| o.name == l.name) {
            return Err(invalid(
                format!("links[{i}].name"),
                format!("{:?} is also links[{k}].name", l.name),
            ));
        }
    }
    for (i, d) in p.drives.iter().enumerate() {
        check_name(&format!("drives[{i}].name"), &d.name)?;
    }
    let mut owner = [None::<usize>; 128];
    for (i, j) in p.joints.iter().enumerate() {
        let f = |name: &str| format!("joints[{i}].{name}");
        check_name(&f("name"), &j.name)?;
        if let Some(k) = p.joints[..i].iter().position(|o| o.name == j.name) {
            return Err(invalid(
                f("name"),
                format!("{:?} is also joints[{k}].name", j.name),
            ));
        }
        let expected = if j.drive.is_some() { 1..=2 } else { 0..=0 };
        if !expected.contains(&j.epos_ids.len()) {
            return Err(invalid(
                f("epos_ids"),
                "a driven joint has one or two EPOS ids (two: a dual-motor joint), a passive one none",
            ));
        }
        for (n, &id) in j.epos_ids.iter().enumerate() {
            if !(1..=127).contains(&id) {
                return Err(invalid(
                    format!("joints[{i}].epos_ids[{n}]"),
                    format!("{id} is not a CANopen node id (1-127)"),
                ));
            }
            if let Some(k) = owner[usize::from(id)] {
                return Err(invalid(
                    format!("joints[{i}].epos_ids[{n}]"),
                    format!("EPOS id {id} is already joints[{k}]'s"),
                ));
            }
            owner[usize::from(id)] = Some(i);
        }
        match (j.epos_ids.is_empty(), j.can_bus) {
            (true, None) => {}
            (false, Some(b)) if (1..=5).contains(&b) => {}
            (false, _) => {
                return Err(invalid(f("can_bus"), "a driven joint is on CAN bus 1-5"));
            }
            (true, Some(_)) => {
                return Err(invalid(f("can_bus"), "a joint without EPOS has no CAN bus"));
            }
        }
    }
    Ok(())
}

/// Section 5.3.1: the mass missing from the drawing (wires, small parts) is added to the thighs,
/// shins and torso in proportion to their mass; their inertias scale by the same factor.
fn corrected_masses(p: &RobotParams) -> Result<([f64; NUM_LINKS], [DVec3; NUM_LINKS]), ModelError> {
    let drawing: f64 = p.links.iter().map(|l| l.mass_kg).sum();
    let corrected_drawing: f64 = p
        .links
        .iter()
        .filter(|l| l.mass_corrected)
        .map(|l| l.mass_kg)
        .sum();
    let missing = p.mass_correction.robot_total_kg - drawing;
    let factor = if missing == 0.0 {
        1.0
    } else if corrected_drawing > 0.0 {
        1.0 + missing / corrected_drawing
    } else {
        return Err(invalid(
            "links[].mass_corrected",
            "no link is marked for the mass correction, but the robot mass differs from the links' sum",
        ));
    };
    if !(factor.is_finite() && factor > 0.0) {
        return Err(invalid(
            "mass_correction.robot_total_kg",
            format!("leaves corrected links with a non-positive mass (factor {factor})"),
        ));
    }
    let mut mass = [0.0; NUM_LINKS];
    let mut inertia = [DVec3::ZERO; NUM_LINKS];
    for (k, l) in p.links.iter().enumerate() {
        let f = if l.mass_corrected { factor } else { 1.0 };
        mass[k] = l.mass_kg * f;
        inertia[k] = DVec3::from_array(l.inertia_diag_kgm2) * f;
    }
    Ok((mass, inertia))
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::string::ToString;

    #[test]
    fn table_5_4_sums_to_the_drawing_mass() {
        let p = RobotParams::thesis();
        let sum: f64 = p.links.iter().map(|l| l.mass_kg).sum();
        // Section 5.3.1: "The total weight of the Solidworks model is 58.275 kg"; the rows of
        // Table 5.4 add up to 58.279 kg (the left shin is 4 g heavier than the right one). The
        // correction scales to 64.2 kg from the rows' sum (docs/model.md).
        assert!((sum - 58.279).abs() < 1e-9, "{sum}");
        assert!((sum - p.mass_correction.drawing_total_kg).abs() < 0.005);
    }

    #[test]
    fn corrected_total_mass_is_64_2_kg() {
        let m = RobotModel::thesis();
        assert!((m.total_mass_kg - 64.2).abs() < 1e-9, "{}", m.total_mass_kg);
        // Only thighs, shins and torso change, all by the same factor, inertia too.
        let p = m.params();
        let factor = 1.0 + (64.2 - 58.279) / (5.275 + 6.656 + 6.656 + 5.279 + 11.681);
        for (k, l) in p.links.iter().enumerate() {
            let expect = if l.mass_corrected { factor } else { 1.0 };
            assert!(
                (m.link_mass_kg[k] / l.mass_kg - expect).abs() < 1e-12,
                "link {}",
                k + 1
            );
            assert!((m.link_inertia_kgm2[k].x / l.inertia_diag_kgm2[0] - expect).abs() < 1e-12);
        }
        assert_eq!(p.links.iter().filter(|l| l.mass_corrected).count(), 5);
    }

    #[test]
    fn total_gear_ratio_is_harmonic_drive_times_belt() {
        // Table 3.1: total = HD ratio * belt ratio, rounded to an integer.
        for d in &RobotParams::thesis().drives {
            let product = d.harmonic_drive_ratio * d.belt_ratio();
            assert!(
                (product - d.total_gear_ratio).abs() < 0.51,
                "{}: {product}",
                d.name
            );
        }
    }

    #[test]
    fn motor_shaft_inertia_follows_eq_5_30() {
        // Table 5.5's totals follow Eq. (5.30) to its printed precision, except hip pitch,
        // whose printed total (464.8e-7) the parts do not give (410.7e-7); see docs/model.md.
        for d in &RobotParams::thesis().drives {
            let eq = d.motor_shaft_inertia_eq_5_30();
            let rel = (eq - d.motor_shaft_inertia_kgm2).abs() / d.motor_shaft_inertia_kgm2;
            if d.name == "hip_pitch" {
                assert!(rel > 0.1, "hip pitch now agrees: update docs/model.md");
            } else {
                assert!(
                    rel < 0.002,
                    "{}: {eq} vs {}",
                    d.name,
                    d.motor_shaft_inertia_kgm2
                );
            }
        }
    }

    #[test]
    fn twenty_three_motors_and_epos_buses_of_table_b_1() {
        let p = RobotParams::thesis();
        let motors: usize = p.joints.iter().map(|j| j.epos_ids.len()).sum();
        assert_eq!(motors, 23, "Section 3.1: 23 DC motors");
        let mut per_bus = [0; 6];
        for j in &p.joints {
            if let Some(b) = j.can_bus {
                per_bus[usize::from(b)] += j.epos_ids.len();
            }
        }
        assert_eq!(per_bus[1..], [3, 5, 5, 5, 5]);
        let mut ids: Vec<u8> = p.joints.iter().flat_map(|j| j.epos_ids.clone()).collect();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), 23, "EPOS ids are unique");
        for (i, j) in p.joints.iter().enumerate() {
            if let Some(first) = j.epos_ids.first() {
                assert_eq!(usize::from(*first), i + 1, "EPOS id j drives joint j");
            }
            let dual = j.epos_ids.len() == 2;
            let drive = p.drives.iter().find(|d| Some(&d.name) == j.drive.as_ref());
            assert_eq!(
                dual,
                drive.is_some_and(|d| d.motors_per_joint == 2),
                "joint {}",
                i + 1
            );
        }
    }

    #[test]
    fn bad_parameters_give_errors_naming_the_field() {
        let mut p = RobotParams::thesis();
        p.links[3].mass_kg = -1.0;
        let e = RobotModel::new(p).unwrap_err();
        assert!(
            matches!(&e, ModelError::InvalidValue { field, .. } if field == "links[3].mass_kg"),
            "{e}"
        );

        let mut p = RobotParams::thesis();
        p.gear.efficiency = f64::NAN;
        let e = RobotModel::new(p).unwrap_err();
        assert!(e.to_string().starts_with("gear.efficiency"), "{e}");

        let mut p = RobotParams::thesis();
        p.links[17].inertia_diag_kgm2 = [0.1, 0.1, 0.5];
        let e = RobotModel::new(p).unwrap_err();
        assert!(e.to_string().contains("triangle"), "{e}");

        let mut p = RobotParams::thesis();
        p.joints[4].lower_rad = 1.0;
        p.joints[4].upper_rad = 0.5;
        assert!(RobotModel::new(p).is_err());

        let mut p = RobotParams::thesis();
        p.joints[15].predecessor = Some(17);
        assert!(
            RobotModel::new(p).is_err(),
            "cycle or wrong parent must be rejected"
        );

        let mut p = RobotParams::thesis();
        p.joints.pop();
        assert!(matches!(RobotModel::new(p), Err(ModelError::Structure(_))));

        let mut p = RobotParams::thesis();
        p.joints[2].drive = Some("warp_drive".into());
        assert!(
            RobotModel::new(p)
                .unwrap_err()
                .to_string()
                .contains("warp_drive")
        );
    }

    #[test]
    fn joint_labels_match_the_exports() {
        let m = RobotModel::thesis();
        assert_eq!(m.joint_label(0), "j01_right_toe_pitch");
        assert_eq!(m.joint_label(4), "j05_right_hip_pitch");
        assert_eq!(m.joint_label(18), "j19_left_arm_pitch");
        assert_eq!(m.link_label(7), "l08_pelvis");
    }
}
