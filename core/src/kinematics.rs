//! Forward kinematics (Section 5.2), CoM (2.1), GCoM (2.2), ZMP (2.5-2.9) and CoP (2.3, 3.4-3.5).
//!
//! The thesis writes the robot as open chains from the supporting toe (Tables 5.2-5.3). Because all
//! joint frames are aligned with the body frame at the zero pose (Section 5.2.2), the geometry is
//! fully given by the zero-pose positions of the joints and link CoMs ([`RobotModel`]); any link
//! can then be the root. [`KinematicTree`] holds one such rooting: the SSP-R chains (root: right
//! toe), the SSP-L chains (root: left toe) or the pelvis-rooted tree of the simulation model.
//!
//! Joint angles always mean the same physical rotation: joint i turns its SSP-R child link
//! relative to its SSP-R parent link by `+theta_i` about its axis (counter-clockwise positive,
//! Figure 5.4). A tree that walks a joint the other way applies `-theta_i`.

use crate::math::{Pose, post_rotate, sin_cos};
pub use crate::model::tree::{KinematicTree, Root, TreeStep};
use crate::model::{LINK_PELVIS, NUM_JOINTS, NUM_LINKS, RobotModel};
use glam::{DMat3, DVec3};

/// Joint angles in thesis order, theta_1..theta_19 [rad].
pub type JointVector = [f64; NUM_JOINTS];

/// Where every frame, joint and CoM is: the output of [`forward_kinematics`].
#[derive(Clone, Debug, PartialEq)]
pub struct KinematicsData {
    /// Orientation of each link frame in the world.
    pub link_rotation: [DMat3; NUM_LINKS],
    /// World position of each link's anchor (see [`RobotModel::link_anchor_zero_m`]) [m].
    pub link_anchor: [DVec3; NUM_LINKS],
    /// World position of each joint origin [m] (Eq. 5.7).
    pub joint_origin: [DVec3; NUM_JOINTS],
    /// World direction of each joint axis, signed so that `+theta` turns the tree's child link
    /// about it relative to the tree's parent (the SSP-R axis, negated on reversed steps).
    pub joint_axis: [DVec3; NUM_JOINTS],
    /// World position of each link CoM [m] (Eq. 5.6).
    pub link_com: [DVec3; NUM_LINKS],
}

impl Default for KinematicsData {
    fn default() -> Self {
        Self {
            link_rotation: [DMat3::IDENTITY; NUM_LINKS],
            link_anchor: [DVec3::ZERO; NUM_LINKS],
            joint_origin: [DVec3::ZERO; NUM_JOINTS],
            joint_axis: [DVec3::ZERO; NUM_JOINTS],
            link_com: [DVec3::ZERO; NUM_LINKS],
        }
    }
}

impl KinematicsData {
    /// Pose of link `k`'s frame: its orientation and its anchor point.
    pub fn link_pose(&self, k: usize) -> Pose {
        Pose::new(self.link_rotation[k], self.link_anchor[k])
    }

    /// World position of a point of link `k` given by its zero-pose position (SSP-R frame).
    pub fn point_on_link(&self, model: &RobotModel, k: usize, zero_pose_point: DVec3) -> DVec3 {
        self.link_rotation[k] * (zero_pose_point - model.link_anchor_zero_m[k])
            + self.link_anchor[k]
    }
}

/// Forward kinematics (Eq. 5.5-5.7): places every link, joint and CoM for angles `q`, with the
/// root link's frame at `root_pose` (world from root frame; its origin is the root's anchor:
/// the right toe joint, the left toe joint or the pelvis centre).
pub fn forward_kinematics(
    model: &RobotModel,
    tree: &KinematicTree,
    root_pose: &Pose,
    q: &JointVector,
    data: &mut KinematicsData,
) {
    fk_with(model, tree, root_pose, |j| sin_cos(q[j]), data);
}

/// Cosine and sine of each joint angle, (cos theta_i, sin theta_i).
pub type JointCosSin = [(f64, f64); NUM_JOINTS];

/// [`forward_kinematics`] from the angles' cosines and sines, as IK produces them: saves the
/// 19 sine/cosine evaluations when the caller already has them (the gait search).
pub fn forward_kinematics_cs(
    model: &RobotModel,
    tree: &KinematicTree,
    root_pose: &Pose,
    cs: &JointCosSin,
    data: &mut KinematicsData,
) {
    fk_with(model, tree, root_pose, |j| (cs[j].1, cs[j].0), data);
}

/// FK with `sin_cos(j) = (sin theta_j, cos theta_j)`.
#[inline(always)]
fn fk_with(
    model: &RobotModel,
    tree: &KinematicTree,
    root_pose: &Pose,
    sin_cos: impl Fn(usize) -> (f64, f64),
    data: &mut KinematicsData,
) {
    let r = tree.root_link;
    data.link_rotation[r] = root_pose.rotation;
    data.link_anchor[r] = root_pose.translation;
    for st in &tree.steps {
        let rp = data.link_rotation[st.parent];
        let origin = rp * st.joint_in_parent + data.link_anchor[st.parent];
        let axis = st.axis;
        // A reversed step turns by -theta: same cosine, negated sine.
        let (s, c) = sin_cos(st.joint);
        let rc = post_rotate(&rp, axis, c, st.sign * s);
        data.joint_origin[st.joint] = origin;
        data.joint_axis[st.joint] = rp.col(axis as usize) * st.sign;
        data.link_rotation[st.child] = rc;
        data.link_anchor[st.child] = rc * st.child_anchor_from_joint + origin;
    }
    for k in 0..NUM_LINKS {
        data.link_com[k] = data.link_rotation[k] * model.link_com_local_m[k] + data.link_anchor[k];
    }
}

/// Centre of mass, Eq. (2.1).
pub fn center_of_mass(model: &RobotModel, data: &KinematicsData) -> DVec3 {
    let mut sum = DVec3::ZERO;
    for k in 0..NUM_LINKS {
        sum += data.link_com[k] * model.link_mass_kg[k];
    }
    sum / model.total_mass_kg
}

/// Ground centre of mass, Eq. (2.2): the CoM projected along gravity (world -z) onto the ground
/// plane `z = ground_z`. With gravity along -z, Eq. (2.2) fixes x and y to those of the CoM.
pub fn ground_center_of_mass(com: DVec3, ground_z: f64) -> DVec3 {
    DVec3::new(com.x, com.y, ground_z)
}

/// Link motion from joint rates: angular velocity and acceleration of each link and the linear
/// velocity and acceleration of each CoM (world frame), for a tree whose root is at rest.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkMotion {
    /// Angular velocity of each link [rad/s] (Eq. 5.14).
    pub omega: [DVec3; NUM_LINKS],
    /// Angular acceleration of each link [rad/s^2].
    pub omega_dot: [DVec3; NUM_LINKS],
    /// Velocity of each link CoM [m/s].
    pub com_velocity: [DVec3; NUM_LINKS],
    /// Acceleration of each link CoM [m/s^2].
    pub com_acceleration: [DVec3; NUM_LINKS],
}

impl Default for LinkMotion {
    fn default() -> Self {
        Self {
            omega: [DVec3::ZERO; NUM_LINKS],
            omega_dot: [DVec3::ZERO; NUM_LINKS],
            com_velocity: [DVec3::ZERO; NUM_LINKS],
            com_acceleration: [DVec3::ZERO; NUM_LINKS],
        }
    }
}

/// Velocities and accelerations of all links for joint rates `qd` and accelerations `qdd`, the
/// root fixed (the SSP models), from the positions in `data` (run [`forward_kinematics`] first).
///
/// Recursive form of Eq. (5.8)-(5.9) and (5.14): omega_c = omega_p + z theta_dot, and the anchor
/// point of the child moves as a point of the parent plus the joint's rotation about its origin.
pub fn link_motion(
    tree: &KinematicTree,
    data: &KinematicsData,
    qd: &JointVector,
    qdd: &JointVector,
    out: &mut LinkMotion,
) {
    // Velocity and acceleration of each link's anchor point.
    let mut v_anchor = [DVec3::ZERO; NUM_LINKS];
    let mut a_anchor = [DVec3::ZERO; NUM_LINKS];
    let r = tree.root_link;
    out.omega[r] = DVec3::ZERO;
    out.omega_dot[r] = DVec3::ZERO;
    for st in &tree.steps {
        let (p, c, j) = (st.parent, st.child, st.joint);
        let z = data.joint_axis[j];
        let (w_p, wd_p) = (out.omega[p], out.omega_dot[p]);
        let w_rel = z * qd[j];
        let w_c = w_p + w_rel;
        // z is fixed in the parent, so d/dt (z qd) = omega_p x z qd + z qdd.
        let wd_c = wd_p + w_p.cross(w_rel) + z * qdd[j];
        // The joint origin is a point of the parent.
        let r_pj = data.joint_origin[j] - data.link_anchor[p];
        let v_j = v_anchor[p] + w_p.cross(r_pj);
        let a_j = a_anchor[p] + wd_p.cross(r_pj) + w_p.cross(w_p.cross(r_pj));
        // The child's anchor is a point of the child, rotating about the joint origin.
        let r_jc = data.link_anchor[c] - data.joint_origin[j];
        v_anchor[c] = v_j + w_c.cross(r_jc);
        a_anchor[c] = a_j + wd_c.cross(r_jc) + w_c.cross(w_c.cross(r_jc));
        out.omega[c] = w_c;
        out.omega_dot[c] = wd_c;
    }
    for k in 0..NUM_LINKS {
        let rk = data.link_com[k] - data.link_anchor[k];
        let (w, wd) = (out.omega[k], out.omega_dot[k]);
        out.com_velocity[k] = v_anchor[k] + w.cross(rk);
        out.com_acceleration[k] = a_anchor[k] + wd.cross(rk) + w.cross(w.cross(rk));
    }
}

/// World-frame inertia tensor of link `k` about its CoM: R diag(I) R^T.
pub fn link_inertia_world(model: &RobotModel, data: &KinematicsData, k: usize) -> DMat3 {
    let r = data.link_rotation[k];
    r * DMat3::from_diagonal(model.link_inertia_kgm2[k]) * r.transpose()
}

/// Zero moment point on the ground plane `z = ground_z`, Eq. (2.7) solved for x and y (2.8-2.9).
///
/// Uses the full rate of angular momentum of each link, `I w_dot + w x I w` with the world-frame
/// inertia; Eq. (2.8)-(2.9) keep only its diagonal part. The sign of the rotational term in y
/// follows from Eq. (2.7) (+ for x-moments); Eq. (2.9) prints a minus, a typo (see docs/model.md).
/// Returns `None` when the vertical force sum vanishes (free fall): the ZMP is then undefined.
pub fn zero_moment_point(
    model: &RobotModel,
    data: &KinematicsData,
    motion: &LinkMotion,
    ground_z: f64,
) -> Option<DVec3> {
    let g = model.gravity();
    let (mut num_x, mut num_y, mut den) = (0.0, 0.0, 0.0);
    for k in 0..NUM_LINKS {
        let m = model.link_mass_kg[k];
        let p = data.link_com[k];
        let a = motion.com_acceleration[k];
        let inertia = link_inertia_world(model, data, k);
        let w = motion.omega[k];
        let h_dot = inertia * motion.omega_dot[k] + w.cross(inertia * w);
        let fz = m * (a.z + g);
        let h = p.z - ground_z;
        num_x += m * (p.x * (a.z + g) - a.x * h) - h_dot.y;
        num_y += m * (p.y * (a.z + g) - a.y * h) + h_dot.x;
        den += fz;
    }
    if den.abs() < 1e-9 * model.total_mass_kg * g {
        return None;
    }
    Some(DVec3::new(num_x / den, num_y / den, ground_z))
}

/// Centre of pressure of point normal forces, Eq. (2.3): `points[i]` carries `|normal_n[i]|`.
/// `None` when no force acts.
pub fn cop_from_point_forces(points: &[DVec3], normal_n: &[f64]) -> Option<DVec3> {
    let mut sum = DVec3::ZERO;
    let mut total = 0.0;
    for (p, f) in points.iter().zip(normal_n) {
        sum += *p * f.abs();
        total += f.abs();
    }
    (total > 0.0).then(|| sum / total)
}

/// A force-torque measurement: force [N] and moment [Nm] at the sensor centre, sensor frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    /// Force F_x, F_y, F_z [N].
    pub force_n: DVec3,
    /// Moment M_x, M_y, M_z [Nm].
    pub moment_nm: DVec3,
}

/// CoP relative to the FTS centre from its wrench, Eq. (3.4)-(3.5): x = -M_y / F_z,
/// y = M_x / F_z. `height_m` is the sensor centre's height above the sole; Eq. (3.4)-(3.5) take
/// it as 0, a non-zero height adds the shear forces' moment arm (x = (-M_y - F_x h) / F_z,
/// y = (M_x - F_y h) / F_z). `None` when |F_z| is below `min_fz_n` (foot unloaded).
pub fn cop_from_wrench(w: &Wrench, height_m: f64, min_fz_n: f64) -> Option<(f64, f64)> {
    let fz = w.force_n.z;
    if !(fz.abs() >= min_fz_n) || fz == 0.0 {
        return None;
    }
    let x = (-w.moment_nm.y - w.force_n.x * height_m) / fz;
    let y = (w.moment_nm.x - w.force_n.y * height_m) / fz;
    Some((x, y))
}

/// Pose of the pelvis frame (origin at the pelvis centre, the waist yaw joint).
pub fn pelvis_pose(data: &KinematicsData) -> Pose {
    data.link_pose(LINK_PELVIS)
}

#[cfg(test)]
mod tests;
