//! The simulated robot (Sections 5.3.3, 5.4): a free-floating body on spring-damper ground
//! contacts, driven through two-mass gears by DC motors, with joint and motor friction.
//!
//! The step is a chain of named stages (as MuJoCo's): kinematics of the contact corners, mass
//! matrix and bias, contact forces, drive and friction torques, accelerations, then a
//! semi-implicit Euler update (velocities first, then positions) at a fixed `dt`.
//!
//! - Dynamics: the floating model of [`crate::dynamics`] (pelvis + 19 joints): exact double
//!   support, where the thesis blended two single-support mass matrices (Eq. 5.28).
//! - Gears, Eq. (5.31)-(5.39): motor shaft I_m, torsion K_g and damping mu_g on the motor side,
//!   efficiency eta_g towards the joint; motor torque = motors x k_t x i, the current clamped at
//!   4 i_N (Eq. 6.16's absolute limit).
//! - Friction, Section 5.3.2 / App. C: the motor-side share on the motor shaft (Eq. 5.21 per motor),
//!   the joint-side share through the coupled stick-slip procedure.
//! - Contact, Section 5.3.3: springs and dampers at the four corners of each sole (and two points
//!   under the toe joint, [`PER_FOOT`]), vertical and horizontal; a corner's horizontal springs
//!   are anchored where it touched down and the anchor slides when the tangential force exceeds
//!   mu x normal force.
//! - Toes: the passive spring tau = -k_t theta (Eq. 5.12) and a little damping.

pub mod sensors;

use crate::dynamics::friction::{JointFriction, coupled_friction_with_mass};
use crate::dynamics::spatial::{Force, Motion};
use crate::dynamics::{DofMatrix, DynData, DynKind, DynModel, MAX_DOF};
use crate::kinematics::{JointVector, KinematicsData, Root, center_of_mass, forward_kinematics};
use crate::math::Pose;
use crate::model::{
    LINK_LEFT_FOOT, LINK_LEFT_TOE, LINK_PELVIS, LINK_RIGHT_FOOT, LINK_RIGHT_TOE, LINK_TORSO,
    NUM_JOINTS, NUM_LINKS, RobotModel,
};
use crate::support::{Foot, foot_corners};
use glam::{DMat3, DVec3};

/// Settings of the plant that the thesis does not give (docs/model.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantSettings {
    /// Integration step [s].
    pub dt_s: f64,
    /// Vertical contact stiffness per corner [N/m].
    pub contact_stiffness_n_per_m: f64,
    /// Vertical contact damping per corner [N s/m].
    pub contact_damping_ns_per_m: f64,
    /// Horizontal (anchor) stiffness per corner [N/m].
    pub tangential_stiffness_n_per_m: f64,
    /// Horizontal damping per corner [N s/m].
    pub tangential_damping_ns_per_m: f64,
    /// Coulomb friction coefficient of the sole on the floor.
    pub ground_friction: f64,
    /// Toe joint damping [Nm s/rad].
    pub toe_damping_nms_per_rad: f64,
    /// Added inertia (armature) of the toe joints [kg m^2]: the 0.17 kg toe link alone cannot
    /// follow its stiff ground contact with a 2 kHz step (as MuJoCo's `armature` would fix).
    pub toe_armature_kgm2: f64,
    /// Switches for tests: joint and motor friction, gear damping, contact.
    pub friction: bool,
    /// Gear torsion damping mu_g on.
    pub gear_damping: bool,
    /// Ground contact on.
    pub contact: bool,
}

/// A plant setting outside its domain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InvalidSetting {
    /// Field name in [`PlantSettings`].
    pub field: &'static str,
    /// Its value.
    pub value: f64,
}

impl core::fmt::Display for InvalidSetting {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "plant setting {} = {} is out of range",
            self.field, self.value
        )
    }
}

impl PlantSettings {
    /// Checks every value: a step in (0, 10 ms], finite non-negative stiffness, damping, friction.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        if !(self.dt_s > 0.0 && self.dt_s <= 0.01) {
            return Err(InvalidSetting {
                field: "dt_s",
                value: self.dt_s,
            });
        }
        let fields = [
            ("contact_stiffness_n_per_m", self.contact_stiffness_n_per_m),
            ("contact_damping_ns_per_m", self.contact_damping_ns_per_m),
            (
                "tangential_stiffness_n_per_m",
                self.tangential_stiffness_n_per_m,
            ),
            (
                "tangential_damping_ns_per_m",
                self.tangential_damping_ns_per_m,
            ),
            ("ground_friction", self.ground_friction),
            ("toe_damping_nms_per_rad", self.toe_damping_nms_per_rad),
            ("toe_armature_kgm2", self.toe_armature_kgm2),
        ];
        for (field, value) in fields {
            if !(value.is_finite() && value >= 0.0) {
                return Err(InvalidSetting { field, value });
            }
        }
        if self.tangential_stiffness_n_per_m == 0.0 {
            return Err(InvalidSetting {
                field: "tangential_stiffness_n_per_m",
                value: 0.0,
            });
        }
        Ok(())
    }
}

impl Default for PlantSettings {
    fn default() -> Self {
        Self {
            dt_s: 0.0005,
            contact_stiffness_n_per_m: 2.0e5,
            contact_damping_ns_per_m: 300.0,
            tangential_stiffness_n_per_m: 2.0e5,
            tangential_damping_ns_per_m: 300.0,
            ground_friction: 0.8,
            toe_damping_nms_per_rad: 0.5,
            toe_armature_kgm2: 0.01,
            friction: true,
            gear_damping: true,
            contact: true,
        }
    }
}

/// One actuated joint's drive train.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Drive {
    joint: usize,
    gear_ratio: f64,
    motors: f64,
    torque_constant: f64,
    current_limit_a: f64,
    motor_inertia: f64,
    motor_viscous: f64,
    motor_coulomb: f64,
}

/// Everything that changes while stepping.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantState {
    /// Time [s].
    pub time_s: f64,
    /// Pelvis pose in the world (origin at the pelvis centre).
    pub base: Pose,
    /// Pelvis linear and angular velocity in the pelvis frame.
    pub base_velocity: Motion,
    /// Joint angles [rad].
    pub q: JointVector,
    /// Joint rates [rad/s].
    pub qd: JointVector,
    /// Joint rates of the previous step (the stick-slip procedure compares them).
    pub qd_prev: JointVector,
    /// Motor angle relative to G theta: the gear torsion theta_delta per joint [rad] (motor side).
    pub gear_torsion: JointVector,
    /// Motor shaft rates [rad/s].
    pub motor_rate: JointVector,
    /// Contact anchors of the sole points (right foot: toe L, R, heel L, R, ball L, R, heel side
    /// L, heel back, heel side R; then the left foot), `None` in the air.
    pub anchors: [Option<(f64, f64)>; CORNERS],
}

/// Per-step outputs (forces and what the sensors see).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlantOutputs {
    /// Corner contact forces, world [N].
    pub corner_force_n: [DVec3; CORNERS],
    /// Sum of vertical contact forces per foot [N] (right, left).
    pub foot_normal_n: [f64; 2],
    /// Centre of mass, world [m].
    pub com: DVec3,
}

impl PlantOutputs {
    /// Sum of the vertical contact forces on each foot's heel ([`HEEL_POINTS`]) [N] (right,
    /// left): with [`PlantOutputs::foot_normal_n`], whether a foot stands on its heel, flat or
    /// on its toe.
    pub fn heel_normal_n(&self) -> [f64; 2] {
        core::array::from_fn(|foot| {
            HEEL_POINTS
                .iter()
                .map(|&c| self.corner_force_n[PER_FOOT * foot + c].z)
                .sum()
        })
    }
}

/// Why the robot is considered fallen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fall {
    /// The pelvis centre below this height [m].
    PelvisLow(f64),
    /// The pelvis (planned level) tilted more than 45 deg from upright [rad].
    PelvisTilt(f64),
    /// The torso tilted more than 45 deg from upright [rad], as the pelvis: Table 7.3's gait
    /// leans it by theta_17,max = 23.1 deg, plus at most the balance correction's 0.1 rad
    /// (29 deg in all). The limit was 70 deg while our former gait leant 36 deg.
    TorsoTilt(f64),
    /// A link other than the feet and toes touches the ground (link number).
    LinkOnGround(usize),
    /// The state became non-finite.
    NonFinite,
}

impl core::fmt::Display for Fall {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Fall::PelvisLow(z) => write!(f, "pelvis centre down to {z:.2} m (below 0.45 m)"),
            Fall::PelvisTilt(a) => write!(f, "pelvis tilted {:.1} deg (over 45)", a.to_degrees()),
            Fall::TorsoTilt(a) => write!(f, "torso tilted {:.1} deg (over 45)", a.to_degrees()),
            Fall::LinkOnGround(k) => write!(f, "link {k} on the ground"),
            Fall::NonFinite => f.write_str("the state became non-finite"),
        }
    }
}

/// Contact points per foot: the four corners of Section 5.3.3 (toe front left/right on the toe,
/// heel left/right on the foot, the heel's at 45 deg on its half circle), two under the toe
/// joint on the foot, and three more on the heel's half circle (its left side, its back, its
/// right side: 0, 90 and 180 deg). The toe joint lies on the ground line (Appendix D); without
/// points there the sole would fold at its passive toe hinge, held only by the toe spring. The
/// heel points are ours: with the two 45 deg corners alone the plant's support polygon ended
/// 17 mm short of the heel outline the gait is planned on (`support::foot_polygon`), and the
/// Table 7.3 gait, 30 mm ahead of that outline at lift-off, rolled back over the corner
/// (docs/control.md); with them the polygon is the outline within 4.6 mm.
pub const PER_FOOT: usize = 9;
/// Of a foot's contact points, those on its heel (behind the ball under the toe joint): the two
/// 45 deg heel corners and the three on the heel's half circle.
pub const HEEL_POINTS: [usize; 5] = [2, 3, 6, 7, 8];
/// Contact points of both feet.
pub const CORNERS: usize = 2 * PER_FOOT;

/// Joint rate below which the stick-slip procedure treats a joint as at rest [rad/s].
pub const REST_RATE: f64 = 1e-4;

/// The simulated robot.
#[derive(Clone, Debug)]
pub struct Plant {
    model: RobotModel,
    dyn_model: DynModel,
    settings: PlantSettings,
    drives: [Option<Drive>; NUM_JOINTS],
    /// Joint-side friction per joint (zero where there is no drive).
    joint_friction: [JointFriction; NUM_JOINTS],
    /// Corner offsets (zero-pose positions) and their links.
    corners: [(usize, DVec3); CORNERS],
    data: DynData,
    kin: KinematicsData,
    /// A force on the pelvis (world frame, at its anchor) from outside: a push [N].
    push_n: DVec3,
}

/// Gains of the drives' position mode, motor side. The thesis names the mode (Section 4.4) but
/// gives no gains: these are ours, a parameter, and they hold the standing robot on both feet
/// (the plant's tests and `aaubot sim --hold`, docs/dynamics.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoldGains {
    /// Proportional gain on the motor angle [Nm/rad].
    pub kp_nm_per_rad: f64,
    /// Damping on the motor rate [Nm s/rad].
    pub kd_nms_per_rad: f64,
}

/// The position mode's gains everywhere the robot holds a posture.
pub const HOLD_GAINS: HoldGains = HoldGains {
    kp_nm_per_rad: 2.0,
    kd_nms_per_rad: 0.01,
};

/// The equations of motion of one step, M a = tau - bias, as the stages build them.
struct StepEquations {
    /// Mass matrix (with the implicit gear and toe terms on its diagonal).
    m: DofMatrix,
    /// Bias forces (Coriolis, centrifugal, gravity).
    bias: [f64; MAX_DOF],
    /// Generalized forces: contacts, gear torques, toe springs.
    tau: [f64; MAX_DOF],
}

impl Plant {
    /// A plant for `model`; settings outside their domain are refused.
    pub fn new(model: &RobotModel, settings: PlantSettings) -> Result<Self, InvalidSetting> {
        settings.validate()?;
        Ok(Self::new_unchecked(model, settings))
    }

    fn new_unchecked(model: &RobotModel, settings: PlantSettings) -> Self {
        let p = model.params();
        let fr = &p.friction;
        let share = fr.motor_side_share;
        let eta = p.gear.efficiency;
        let mut drives = [None; NUM_JOINTS];
        for (j, slot) in drives.iter_mut().enumerate() {
            if let Some(d) = model.drive(j) {
                let g = d.total_gear_ratio;
                *slot = Some(Drive {
                    joint: j,
                    gear_ratio: g,
                    motors: f64::from(d.motors_per_joint),
                    torque_constant: d.motor.torque_constant_nm_per_a,
                    current_limit_a: 4.0 * d.motor.nominal_current_a,
                    motor_inertia: d.motor_shaft_inertia_kgm2,
                    // The motor-side share of the drive's friction, through the gear.
                    motor_viscous: share * model.drive_friction(j).viscous_nms_per_rad
                        / (eta * g * g),
                    motor_coulomb: share * model.drive_friction(j).coulomb_nm / (eta * g),
                });
            }
        }
        let jf = core::array::from_fn(|j| {
            let f = model.drive_friction(j);
            JointFriction {
                viscous: (1.0 - share) * f.viscous_nms_per_rad,
                coulomb: (1.0 - share) * f.coulomb_nm,
                stiction: (1.0 - share) * f.stiction_nm,
            }
        });
        // Corner positions at the zero pose and the links they sit on.
        let mut zero = KinematicsData::default();
        forward_kinematics(
            model,
            model.tree(Root::RightFoot),
            &Pose::IDENTITY,
            &[0.0; NUM_JOINTS],
            &mut zero,
        );
        let mut corners = [(0, DVec3::ZERO); CORNERS];
        let f = &p.foot;
        for (fi, foot) in [Foot::Right, Foot::Left].into_iter().enumerate() {
            let pts = foot_corners(model, &zero, foot);
            let (toe, heel, toe_joint) = if fi == 0 {
                (LINK_RIGHT_TOE, LINK_RIGHT_FOOT, 0)
            } else {
                (LINK_LEFT_TOE, LINK_LEFT_FOOT, 13)
            };
            for k in 0..4 {
                corners[PER_FOOT * fi + k] = (if k < 2 { toe } else { heel }, pts[k]);
            }
            let tj = model.joint_zero_m[toe_joint];
            corners[PER_FOOT * fi + 4] = (heel, tj + DVec3::new(0.0, f.half_width_m, f.sole_z_m));
            corners[PER_FOOT * fi + 5] = (heel, tj + DVec3::new(0.0, -f.half_width_m, f.sole_z_m));
            let hc = tj + DVec3::new(f.heel_centre_x_m, 0.0, f.sole_z_m);
            corners[PER_FOOT * fi + 6] = (heel, hc + DVec3::new(0.0, f.half_width_m, 0.0));
            corners[PER_FOOT * fi + 7] = (heel, hc - DVec3::new(f.half_width_m, 0.0, 0.0));
            corners[PER_FOOT * fi + 8] = (heel, hc - DVec3::new(0.0, f.half_width_m, 0.0));
        }
        Self {
            model: model.clone(),
            dyn_model: DynModel::new(model, DynKind::Floating),
            settings,
            drives,
            joint_friction: jf,
            corners,
            data: DynData::default(),
            kin: KinematicsData::default(),
            push_n: DVec3::ZERO,
        }
    }

    /// The model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The settings.
    pub fn settings(&self) -> &PlantSettings {
        &self.settings
    }

    /// A state standing on both feet at the zero pose: soles on the ground, at rest, the gears
    /// pre-loaded with the static torques so nothing jumps at t = 0.
    pub fn standing(&self, q: &JointVector) -> PlantState {
        let mut kin = KinematicsData::default();
        forward_kinematics(
            &self.model,
            self.model.tree(Root::RightFoot),
            &Pose::IDENTITY,
            q,
            &mut kin,
        );
        let sole = self.model.params().foot.sole_z_m;
        // Put the right sole on the ground (z = 0 world) and express the pelvis pose.
        let mut base = kin.link_pose(LINK_PELVIS);
        base.translation.z -= sole;
        let mut s = PlantState {
            time_s: 0.0,
            base,
            base_velocity: Motion::default(),
            q: *q,
            qd: [0.0; NUM_JOINTS],
            qd_prev: [0.0; NUM_JOINTS],
            gear_torsion: [0.0; NUM_JOINTS],
            motor_rate: [0.0; NUM_JOINTS],
            anchors: [None; CORNERS],
        };
        // Corners that start on the ground are anchored where they are.
        let points = self.contact_points(&self.place(&s));
        for (anchor, p) in s.anchors.iter_mut().zip(points) {
            if p.z <= 1e-6 {
                *anchor = Some((p.x, p.y));
            }
        }
        s
    }

    /// Motor currents of the EPOS position mode holding `reference` with the [`HOLD_GAINS`]
    /// (the `stand` scenario, `aaubot sim --hold`, the friction experiment's other joints).
    pub fn hold(&self, s: &PlantState, reference: &JointVector) -> JointVector {
        self.hold_currents(
            s,
            reference,
            HOLD_GAINS.kp_nm_per_rad,
            HOLD_GAINS.kd_nms_per_rad,
        )
    }

    /// Motor currents of the EPOS position mode holding `reference` joint angles: a PD on the
    /// motor angle (G theta_ref against G theta + theta_delta, as the encoder sees it), gains on
    /// the motor side, current limited to 2 i_N (Eq. 6.17).
    pub fn hold_currents(
        &self,
        s: &PlantState,
        reference: &JointVector,
        kp_nm_per_rad: f64,
        kd_nms_per_rad: f64,
    ) -> JointVector {
        let mut i = [0.0; NUM_JOINTS];
        for j in 0..NUM_JOINTS {
            if let Some(d) = self.drives[j] {
                let motor_angle = d.gear_ratio * s.q[j] + s.gear_torsion[j];
                let torque = kp_nm_per_rad * (d.gear_ratio * reference[j] - motor_angle)
                    - kd_nms_per_rad * s.motor_rate[j];
                let limit = 0.5 * d.current_limit_a;
                i[j] = (torque / (d.motors * d.torque_constant)).clamp(-limit, limit);
            }
        }
        i
    }

    /// Where every link of state `s` is in the world (FK from the pelvis pose).
    pub fn kinematics(&self, s: &PlantState) -> KinematicsData {
        self.place(s)
    }

    /// The link each contact point sits on (a foot or its toe), in [`Plant::contact_points`]'
    /// order: where inverse dynamics applies the measured corner forces.
    pub fn contact_links(&self) -> [usize; CORNERS] {
        core::array::from_fn(|c| self.corners[c].0)
    }

    /// World positions of the contact points ([`PER_FOOT`] per foot, right foot first) for the
    /// placed links `kin` (from [`Plant::kinematics`]).
    pub fn contact_points(&self, kin: &KinematicsData) -> [DVec3; CORNERS] {
        core::array::from_fn(|c| {
            let (link, zp) = self.corners[c];
            kin.point_on_link(&self.model, link, zp)
        })
    }

    fn place(&self, s: &PlantState) -> KinematicsData {
        let mut kin = KinematicsData::default();
        forward_kinematics(
            &self.model,
            self.model.tree(Root::Pelvis),
            &s.base,
            &s.q,
            &mut kin,
        );
        kin
    }

    /// The gear torque on the joint side, Eq. (5.33)-(5.36): eta G (K_g theta_delta + mu_g
    /// theta_delta_dot).
    fn gear_torques(&self, s: &PlantState, d: &Drive) -> (f64, f64) {
        let p = &self.model.params().gear;
        let j = d.joint;
        let twist_rate = s.motor_rate[j] - d.gear_ratio * s.qd[j];
        let damping = if self.settings.gear_damping {
            p.damping_nms_per_rad
        } else {
            0.0
        };
        let high = p.stiffness_nm_per_rad * s.gear_torsion[j] + damping * twist_rate;
        (high, p.efficiency * d.gear_ratio * high)
    }

    /// The floating model's velocity coordinates of `s`: pelvis linear, angular, then the joints.
    pub fn generalized_velocity(&self, s: &PlantState) -> [f64; MAX_DOF] {
        let mut nu = [0.0; MAX_DOF];
        nu[..3].copy_from_slice(&s.base_velocity.v.to_array());
        nu[3..6].copy_from_slice(&s.base_velocity.w.to_array());
        for (k, j) in self.dyn_model.coordinate_joints().iter().enumerate() {
            nu[6 + k] = s.qd[*j];
        }
        nu
    }

    /// Advances `s` by one step with motor currents `current_a` (per motor, thesis joint order;
    /// passive toes ignored). Returns contact forces and the CoM.
    ///
    /// The stages in the order MuJoCo's `mj_step` runs its own: positions, mass matrix and bias,
    /// contact forces, actuation (drive trains), accelerations (with friction), integration.
    pub fn step(&mut self, s: &mut PlantState, current_a: &JointVector) -> PlantOutputs {
        let mut out = PlantOutputs::default();
        self.positions(s, &mut out);
        let mut eq = self.mass_and_bias(s);
        self.contacts(s, &mut out, &mut eq);
        let motor_acc = self.actuation(s, current_a, &mut eq);
        let acc = self.accelerations(s, &eq);
        self.integrate(s, &acc, &motor_acc);
        out
    }

    /// Stage 1: positions of links and contact corners, and the CoM.
    fn positions(&mut self, s: &PlantState, out: &mut PlantOutputs) {
        forward_kinematics(
            &self.model,
            self.model.tree(Root::Pelvis),
            &s.base,
            &s.q,
            &mut self.kin,
        );
        out.com = center_of_mass(&self.model, &self.kin);
    }

    /// Stage 2: mass matrix and bias (also the bodies' velocities).
    fn mass_and_bias(&mut self, s: &PlantState) -> StepEquations {
        let n = self.dyn_model.dof();
        let nu = self.generalized_velocity(s);
        let mut eq = StepEquations {
            m: DofMatrix::zeros(n),
            bias: [0.0; MAX_DOF],
            tau: [0.0; MAX_DOF],
        };
        self.dyn_model.mass_and_bias(
            &s.base.rotation,
            &s.q,
            &nu[..n],
            &mut self.data,
            &mut eq.m,
            &mut eq.bias[..n],
        );
        eq
    }

    /// Stage 3: contact forces at the corners, as generalized forces.
    fn contacts(&mut self, s: &mut PlantState, out: &mut PlantOutputs, eq: &mut StepEquations) {
        let n = self.dyn_model.dof();
        let mut f_ext = [Force::default(); NUM_LINKS];
        if self.settings.contact {
            for c in 0..CORNERS {
                let (link, zp) = self.corners[c];
                let r = self.kin.link_rotation[link];
                let local = zp - self.model.link_anchor_zero_m[link];
                let p = self.kin.point_on_link(&self.model, link, zp);
                let b = self.dyn_model.body_of_link(link);
                let vb = DynModel::body_velocity(&self.data, b);
                let v = r * (vb.v + vb.w.cross(local));
                let f = self.contact_force(c, p, v, &mut s.anchors[c]);
                out.corner_force_n[c] = f;
                out.foot_normal_n[c / PER_FOOT] += f.z;
                let fb = r.transpose() * f;
                f_ext[b] += Force {
                    n: local.cross(fb),
                    f: fb,
                };
            }
        }
        if self.push_n != DVec3::ZERO {
            let b = self.dyn_model.body_of_link(LINK_PELVIS);
            f_ext[b] += Force {
                n: DVec3::ZERO,
                f: self.kin.link_rotation[LINK_PELVIS].transpose() * self.push_n,
            };
        }
        self.dyn_model
            .external_generalized(&self.data, &f_ext, &mut eq.tau[..n]);
    }

    /// Pushes the pelvis with force `f` (world frame, at the pelvis anchor) [N] from the next
    /// step on, until it is set again (zero: no push).
    pub fn set_push(&mut self, f: DVec3) {
        self.push_n = if f.is_finite() { f } else { DVec3::ZERO };
    }

    /// Stage 4: drive torques at the joints and the motor shafts' own dynamics. The gear's
    /// joint-side stiffness and damping, eta G^2 (mu_g + dt K_g), are far stiffer than light
    /// links (a foot, a toe) can follow with an explicit step: they go into the mass matrix's
    /// diagonal (linearly implicit Euler, (M + dt C) a = F), as does the toes' damping.
    fn actuation(
        &mut self,
        s: &PlantState,
        current_a: &JointVector,
        eq: &mut StepEquations,
    ) -> [f64; NUM_JOINTS] {
        let dt = self.settings.dt_s;
        let mut motor_acc = [0.0; NUM_JOINTS];
        let gear = self.model.params().gear.clone();
        let damping_g = if self.settings.gear_damping {
            gear.damping_nms_per_rad
        } else {
            0.0
        };
        for (k, j) in self.dyn_model.coordinate_joints().iter().enumerate() {
            let j = *j;
            match self.drives[j] {
                Some(d) => {
                    let (high, low) = self.gear_torques(s, &d);
                    // The part of the gear torque that follows this step's joint rate change.
                    let c = gear.efficiency
                        * d.gear_ratio
                        * d.gear_ratio
                        * (damping_g + dt * gear.stiffness_nm_per_rad);
                    eq.m.a[6 + k][6 + k] += dt * c;
                    eq.tau[6 + k] += low;
                    let i = current_a[j].clamp(-d.current_limit_a, d.current_limit_a);
                    let i = if i.is_finite() { i } else { 0.0 };
                    let tm = d.motors * d.torque_constant * i;
                    // Eq. (5.31) with the motor-side friction of Eq. (5.21) on the shaft alone.
                    let w = s.motor_rate[j];
                    let net = tm - high;
                    let fric = if !self.settings.friction {
                        0.0
                    } else if w != 0.0 {
                        d.motor_viscous * w + d.motor_coulomb * w.signum()
                    } else {
                        net.clamp(-d.motor_coulomb, d.motor_coulomb)
                    };
                    let mut acc = (net - fric) / d.motor_inertia;
                    // A shaft that would reverse within the step sticks instead (Coulomb).
                    if w != 0.0
                        && (w + acc * dt).signum() != w.signum()
                        && (net.abs() <= d.motor_coulomb)
                    {
                        acc = -w / dt;
                    }
                    motor_acc[j] = acc;
                }
                None => {
                    // Passive toe: spring (Eq. 5.12) and damping.
                    eq.tau[6 + k] += -self.model.params().toe_spring_nm_per_rad * s.q[j]
                        - self.settings.toe_damping_nms_per_rad * s.qd[j];
                    eq.m.a[6 + k][6 + k] += self.settings.toe_armature_kgm2
                        + dt * (self.settings.toe_damping_nms_per_rad
                            + dt * self.model.params().toe_spring_nm_per_rad);
                }
            }
        }
        motor_acc
    }

    /// Stage 5: accelerations, with the joint-side stick-slip friction.
    fn accelerations(&self, s: &PlantState, eq: &StepEquations) -> [f64; MAX_DOF] {
        let n = self.dyn_model.dof();
        let (m, bias, tau) = (&eq.m, &eq.bias, &eq.tau);
        let mut acc = [0.0; MAX_DOF];
        if self.settings.friction {
            let mut coeffs = [JointFriction {
                viscous: 0.0,
                coulomb: 0.0,
                stiction: 0.0,
            }; MAX_DOF];
            let mut rates = [0.0; MAX_DOF];
            let mut prev = [0.0; MAX_DOF];
            for (k, j) in self.dyn_model.coordinate_joints().iter().enumerate() {
                if self.drives[*j].is_some() {
                    coeffs[6 + k] = self.joint_friction[*j];
                }
                // Below this rate a joint counts as at rest: floating point never gives exactly 0.
                let rest = |v: f64| if v.abs() < REST_RATE { 0.0 } else { v };
                rates[6 + k] = rest(s.qd[*j]);
                prev[6 + k] = rest(s.qd_prev[*j]);
            }
            for k in 0..6 {
                // The base is frictionless and always "moving": never held by friction.
                rates[k] = 1.0;
                prev[k] = 1.0;
            }
            let mut tau_f = [0.0; MAX_DOF];
            coupled_friction_with_mass(
                m,
                &prev[..n],
                &rates[..n],
                &tau[..n],
                &bias[..n],
                &coeffs[..n],
                &mut tau_f[..n],
                &mut acc[..n],
            );
        } else {
            let rhs: [f64; MAX_DOF] =
                core::array::from_fn(|k| if k < n { tau[k] - bias[k] } else { 0.0 });
            let _ = m.solve_spd(&rhs, &mut acc);
        }
        acc
    }

    /// Stage 6: semi-implicit Euler: velocities, then positions.
    fn integrate(&self, s: &mut PlantState, acc: &[f64; MAX_DOF], motor_acc: &[f64; NUM_JOINTS]) {
        let dt = self.settings.dt_s;
        let bv = &mut s.base_velocity;
        bv.v += DVec3::new(acc[0], acc[1], acc[2]) * dt;
        bv.w += DVec3::new(acc[3], acc[4], acc[5]) * dt;
        s.base.translation += s.base.rotation * bv.v * dt;
        s.base.rotation = orthonormalize(&(s.base.rotation * exp_so3(bv.w * dt)));
        for (k, j) in self.dyn_model.coordinate_joints().iter().enumerate() {
            let j = *j;
            s.qd_prev[j] = s.qd[j];
            let new_rate = s.qd[j] + acc[6 + k] * dt;
            // Friction stops a joint within the step rather than reversing it: it rests, and the
            // next step's stick-slip decides whether it starts again.
            let reversed = self.settings.friction
                && self.drives[j].is_some()
                && s.qd[j] != 0.0
                && new_rate.signum() != s.qd[j].signum();
            s.qd[j] = if reversed { 0.0 } else { new_rate };
            if let Some(d) = self.drives[j] {
                s.motor_rate[j] += motor_acc[j] * dt;
                // Eq. (5.39): theta_delta_dot = theta_m_dot - G theta_dot.
                s.gear_torsion[j] += (s.motor_rate[j] - d.gear_ratio * s.qd[j]) * dt;
            }
            s.q[j] += s.qd[j] * dt;
        }
        s.time_s += dt;
    }

    /// Force of the ground on a corner at `p` moving at `v`, updating its anchor.
    fn contact_force(
        &self,
        _c: usize,
        p: DVec3,
        v: DVec3,
        anchor: &mut Option<(f64, f64)>,
    ) -> DVec3 {
        let st = &self.settings;
        if p.z >= 0.0 {
            *anchor = None;
            return DVec3::ZERO;
        }
        let fz = (-st.contact_stiffness_n_per_m * p.z - st.contact_damping_ns_per_m * v.z).max(0.0);
        let a = anchor.get_or_insert((p.x, p.y));
        let mut ft = glam::DVec2::new(
            -st.tangential_stiffness_n_per_m * (p.x - a.0) - st.tangential_damping_ns_per_m * v.x,
            -st.tangential_stiffness_n_per_m * (p.y - a.1) - st.tangential_damping_ns_per_m * v.y,
        );
        let limit = st.ground_friction * fz;
        if ft.length() > limit {
            // Slip: the anchor follows so that the spring force sits on the friction cone.
            ft = if ft.length() > 0.0 {
                ft * (limit / ft.length())
            } else {
                ft
            };
            let spring = glam::DVec2::new(
                ft.x + st.tangential_damping_ns_per_m * v.x,
                ft.y + st.tangential_damping_ns_per_m * v.y,
            ) / st.tangential_stiffness_n_per_m;
            *a = (p.x + spring.x, p.y + spring.y);
        }
        DVec3::new(ft.x, ft.y, fz)
    }

    /// Whether the robot has fallen in state `s`.
    pub fn fall(&self, s: &PlantState) -> Option<Fall> {
        if !(s.base.translation.is_finite() && s.q.iter().all(|x| x.is_finite())) {
            return Some(Fall::NonFinite);
        }
        let kin = self.place(s);
        let pelvis_z = kin.link_anchor[LINK_PELVIS].z;
        if pelvis_z < 0.45 {
            return Some(Fall::PelvisLow(pelvis_z));
        }
        let tilt = |link: usize| libm::acos(kin.link_rotation[link].z_axis.z.clamp(-1.0, 1.0));
        let pelvis = tilt(LINK_PELVIS);
        if pelvis > core::f64::consts::FRAC_PI_4 {
            return Some(Fall::PelvisTilt(pelvis));
        }
        let torso = tilt(LINK_TORSO);
        if torso > core::f64::consts::FRAC_PI_4 {
            return Some(Fall::TorsoTilt(torso));
        }
        for k in 0..NUM_LINKS {
            let foot = matches!(
                k,
                LINK_RIGHT_TOE | LINK_RIGHT_FOOT | LINK_LEFT_FOOT | LINK_LEFT_TOE | 2 | 12
            );
            if !foot && kin.link_com[k].z < 0.05 {
                return Some(Fall::LinkOnGround(k + 1));
            }
        }
        None
    }

    /// Total energy: kinetic + gravitational potential + gear springs + toe springs [J].
    pub fn energy(&mut self, s: &PlantState) -> f64 {
        let n = self.dyn_model.dof();
        let nu = self.generalized_velocity(s);
        let mut m = DofMatrix::zeros(n);
        self.dyn_model.crba(&s.q, &mut self.data, &mut m);
        let mut mv = [0.0; MAX_DOF];
        m.mul_vec(&nu, &mut mv);
        let kinetic = 0.5 * (0..n).map(|k| nu[k] * mv[k]).sum::<f64>();
        let kin = self.place(s);
        let potential =
            self.model.total_mass_kg * self.model.gravity() * center_of_mass(&self.model, &kin).z;
        let p = self.model.params();
        let mut springs = 0.0;
        for j in 0..NUM_JOINTS {
            if let Some(d) = self.drives[j] {
                springs +=
                    0.5 * p.gear.stiffness_nm_per_rad * s.gear_torsion[j] * s.gear_torsion[j];
                springs += 0.5 * d.motor_inertia * s.motor_rate[j] * s.motor_rate[j];
            } else {
                springs += 0.5 * p.toe_spring_nm_per_rad * s.q[j] * s.q[j];
            }
        }
        kinetic + potential + springs
    }
}

/// exp of a rotation vector (Rodrigues).
fn exp_so3(w: DVec3) -> DMat3 {
    let th = w.length();
    if th < 1e-12 {
        return DMat3::IDENTITY;
    }
    DMat3::from_axis_angle(w / th, th)
}

/// Re-orthonormalises a rotation (Gram-Schmidt on its columns).
fn orthonormalize(r: &DMat3) -> DMat3 {
    let x = r.x_axis.normalize();
    let y = (r.y_axis - x * x.dot(r.y_axis)).normalize();
    DMat3::from_cols(x, y, x.cross(y))
}

#[cfg(test)]
mod tests;
