//! What the control system knows of the robot (Section 5.3.4): the 17-joint control models
//! standing on the right and on the left foot, their blend in double support (Eq. 6.10), and
//! each joint's drive train. It is built from the *nominal* model: the plant may differ
//! (Chapter 9's scenarios change the plant only).

use crate::dynamics::friction::JointFriction;
use crate::dynamics::{DofMatrix, DynData, DynKind, DynModel, toes_flat};
use crate::kinematics::JointVector;
use crate::model::{NUM_JOINTS, RobotModel};
use glam::DMat3;

pub use crate::model::{ACTUATED, ACTUATED_COUNT};

/// Waist pitch theta_16 and waist roll theta_17 (0-based joint numbers): the balance
/// controller's joints (Section 6.4).
pub const WAIST_PITCH: usize = 15;
/// See [`WAIST_PITCH`].
pub const WAIST_ROLL: usize = 16;

/// The position of joint `j` in [`ACTUATED`] (`None` for the passive toes).
pub const fn actuated_index(j: usize) -> Option<usize> {
    let mut a = 0;
    while a < ACTUATED_COUNT {
        if ACTUATED[a] == j {
            return Some(a);
        }
        a += 1;
    }
    None
}

/// A vector over the actuated joints, in [`ACTUATED`] order.
pub type Actuated = [f64; ACTUATED_COUNT];

/// One joint's drive train, as the controller and the estimator use it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveConsts {
    /// Total gear ratio G.
    pub gear_ratio: f64,
    /// Motors on the joint (1 or 2).
    pub motors: f64,
    /// k_t per motor [Nm/A].
    pub torque_constant: f64,
    /// Nominal current i_N per motor [A].
    pub nominal_current_a: f64,
    /// I_m, motor-shaft inertia of the joint [kg m^2].
    pub motor_inertia: f64,
    /// Motor-side viscous friction [Nm s/rad].
    pub motor_viscous: f64,
    /// Motor-side Coulomb friction [Nm].
    pub motor_coulomb: f64,
    /// The drive's friction as a multiple of Appendix C's (`DriveParams::friction_scale`; the
    /// friction compensation of Eq. 6.11 scales its estimate the same way).
    pub friction_scale: f64,
}

/// The nominal control model.
#[derive(Clone, Debug)]
pub struct ControlModel {
    model: RobotModel,
    right: DynModel,
    left: DynModel,
    /// Coordinate of each actuated joint in the right and left models.
    coord: [[usize; ACTUATED_COUNT]; 2],
    /// Drive trains, in [`ACTUATED`] order.
    pub drives: [DriveConsts; ACTUATED_COUNT],
    /// Joint-side friction of each drive, in [`ACTUATED`] order (App. C's values times the
    /// drive's friction scale, less the motor-side share).
    pub joint_friction: [JointFriction; ACTUATED_COUNT],
    /// K_g [Nm/rad] (motor side).
    pub gear_stiffness: f64,
    /// mu_g [Nm s/rad] (motor side).
    pub gear_damping: f64,
    /// eta_g.
    pub gear_efficiency: f64,
    data: DynData,
}

impl ControlModel {
    /// The control model of `model`.
    pub fn new(model: &RobotModel) -> Self {
        let right = DynModel::new(model, DynKind::RightFoot);
        let left = DynModel::new(model, DynKind::LeftFoot);
        let coord_of = |m: &DynModel| {
            let joints = m.coordinate_joints();
            core::array::from_fn(|a| {
                joints
                    .iter()
                    .position(|&j| j == ACTUATED[a])
                    .expect("every actuated joint is a coordinate of the control models")
            })
        };
        let p = model.params();
        let share = p.friction.motor_side_share;
        let eta = p.gear.efficiency;
        let fr_of = |a: usize| model.drive_friction(ACTUATED[a]);
        let drives = core::array::from_fn(|a| {
            let d = model
                .drive(ACTUATED[a])
                .expect("every actuated joint has a drive");
            let g = d.total_gear_ratio;
            DriveConsts {
                gear_ratio: g,
                motors: f64::from(d.motors_per_joint),
                torque_constant: d.motor.torque_constant_nm_per_a,
                nominal_current_a: d.motor.nominal_current_a,
                motor_inertia: d.motor_shaft_inertia_kgm2,
                motor_viscous: share * fr_of(a).viscous_nms_per_rad / (eta * g * g),
                motor_coulomb: share * fr_of(a).coulomb_nm / (eta * g),
                friction_scale: d.friction_scale,
            }
        });
        Self {
            coord: [coord_of(&right), coord_of(&left)],
            right,
            left,
            model: model.clone(),
            drives,
            joint_friction: core::array::from_fn(|a| JointFriction {
                viscous: (1.0 - share) * fr_of(a).viscous_nms_per_rad,
                coulomb: (1.0 - share) * fr_of(a).coulomb_nm,
                stiction: (1.0 - share) * fr_of(a).stiction_nm,
            }),
            gear_stiffness: p.gear.stiffness_nm_per_rad,
            gear_damping: p.gear.damping_nms_per_rad,
            gear_efficiency: eta,
            data: DynData::default(),
        }
    }

    /// The robot model it was built from.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// M and the load V + G of the control model at (`q`, `qd`), Eq. (6.8)-(6.10): the right
    /// model weighted by `w`, the left by 1 - w, in [`ACTUATED`] order. The stance foot is
    /// assumed flat on the ground and the toes flat (Section 5.3.4).
    pub fn blended(
        &mut self,
        q: &Actuated,
        qd: &Actuated,
        w: f64,
        m: &mut DofMatrix,
        load: &mut Actuated,
    ) {
        let w = if w.is_finite() {
            w.clamp(0.0, 1.0)
        } else {
            1.0
        };
        *m = DofMatrix::zeros(ACTUATED_COUNT);
        *load = [0.0; ACTUATED_COUNT];
        let full = toes_flat(&to_joints(q));
        for (side, weight) in [(0usize, w), (1usize, 1.0 - w)] {
            if weight == 0.0 {
                continue;
            }
            let dm = if side == 0 { &self.right } else { &self.left };
            let coord = &self.coord[side];
            let mut rates = [0.0; crate::dynamics::MAX_DOF];
            for a in 0..ACTUATED_COUNT {
                rates[coord[a]] = qd[a];
            }
            let n = dm.dof();
            let mut ms = DofMatrix::zeros(n);
            let mut bias = [0.0; crate::dynamics::MAX_DOF];
            dm.mass_and_bias(
                &DMat3::IDENTITY,
                &full,
                &rates[..n],
                &mut self.data,
                &mut ms,
                &mut bias[..n],
            );
            for a in 0..ACTUATED_COUNT {
                load[a] += weight * bias[coord[a]];
                for b in 0..ACTUATED_COUNT {
                    m.a[a][b] += weight * ms.a[coord[a]][coord[b]];
                }
            }
        }
    }
}

/// The actuated joints' values of a full joint vector.
pub fn actuated_of(q: &JointVector) -> Actuated {
    core::array::from_fn(|a| q[ACTUATED[a]])
}

/// A full joint vector with the actuated joints' values (toes 0).
pub fn to_joints(q: &Actuated) -> JointVector {
    let mut out = [0.0; NUM_JOINTS];
    for a in 0..ACTUATED_COUNT {
        out[ACTUATED[a]] = q[a];
    }
    out
}
