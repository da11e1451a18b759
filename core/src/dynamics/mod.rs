//! Rigid-body dynamics (Section 5.3): the terms of Eq. (5.17), tau = M(theta) theta_ddot +
//! V(theta, theta_dot) + G(theta), by Featherstone's recursive Newton-Euler algorithm (RNEA) and
//! composite rigid-body algorithm (CRBA) instead of the thesis's symbolic Lagrange model.
//!
//! The two are the same equations: Lagrange-d'Alembert (Eq. 5.10) and Newton-Euler both state
//! d'Alembert's principle for the same rigid links, so they give the same M, V and G; the recursive
//! form evaluates them in O(n) / O(n^2) without the symbolic expansion that made the thesis's model
//! too heavy to differentiate. The tests check them against independent quantities: the kinetic
//! energy from the links' velocities, the gradient of the potential energy, the skew symmetry of
//! M_dot - 2C, and free fall.
//!
//! Trees ([`DynKind`]):
//! - the two 17-joint control models (Section 5.3.4): rooted at the right / left foot, toes
//!   removed (locked flat), the foot fixed to the ground;
//! - the floating-base simulation model: the pelvis with six free coordinates and all 19 joints.
//!   Base velocity coordinates are the pelvis's linear then angular velocity in the pelvis frame
//!   (as Pinocchio's free-flyer): `base_vx, base_vy, base_vz, base_wx, base_wy, base_wz`.

pub mod control_model;
pub mod friction;
pub mod spatial;

use crate::kinematics::{JointVector, Root};
use crate::math::{Axis, sin_cos};
use crate::model::{NUM_JOINTS, NUM_LINKS, RobotModel};
use alloc::string::String;
use alloc::vec::Vec;
use glam::{DMat3, DVec3};
use spatial::{Force, Inertia, Motion, Transform};

/// Most generalised coordinates of any tree (floating: 6 + 19).
pub const MAX_DOF: usize = 25;

/// Which dynamic model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DynKind {
    /// Control model standing on the right foot (17 joints).
    RightFoot,
    /// Control model standing on the left foot (17 joints).
    LeftFoot,
    /// Simulation model: floating pelvis + 19 joints (25 coordinates).
    Floating,
}

/// A square matrix of up to [`MAX_DOF`] rows, fixed storage (no allocation per evaluation).
#[derive(Clone, Debug, PartialEq)]
pub struct DofMatrix {
    /// Size.
    pub n: usize,
    /// Elements, `a[row][col]`.
    pub a: [[f64; MAX_DOF]; MAX_DOF],
}

impl DofMatrix {
    /// A zero matrix of size `n`.
    pub fn zeros(n: usize) -> Self {
        Self {
            n,
            a: [[0.0; MAX_DOF]; MAX_DOF],
        }
    }

    /// `self * x` into `y`.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        for r in 0..self.n {
            y[r] = (0..self.n).map(|c| self.a[r][c] * x[c]).sum();
        }
    }

    /// Cholesky factor L (lower) of a symmetric positive definite matrix; `None` if it is not.
    pub fn cholesky(&self) -> Option<DofMatrix> {
        let n = self.n;
        let mut l = DofMatrix::zeros(n);
        for j in 0..n {
            let mut d = self.a[j][j];
            for k in 0..j {
                d -= l.a[j][k] * l.a[j][k];
            }
            if !(d > 0.0) {
                return None;
            }
            let djj = libm::sqrt(d);
            l.a[j][j] = djj;
            for i in j + 1..n {
                let mut s = self.a[i][j];
                for k in 0..j {
                    s -= l.a[i][k] * l.a[j][k];
                }
                l.a[i][j] = s / djj;
            }
        }
        Some(l)
    }

    /// Solves `self x = b` for SPD `self` (Cholesky); `None` if not positive definite.
    pub fn solve_spd(&self, b: &[f64], x: &mut [f64]) -> Option<()> {
        let l = self.cholesky()?;
        let n = self.n;
        let mut y = [0.0; MAX_DOF];
        for i in 0..n {
            let s: f64 = (0..i).map(|k| l.a[i][k] * y[k]).sum();
            y[i] = (b[i] - s) / l.a[i][i];
        }
        for i in (0..n).rev() {
            let s: f64 = (i + 1..n).map(|k| l.a[k][i] * x[k]).sum();
            x[i] = (y[i] - s) / l.a[i][i];
        }
        Some(())
    }
}

/// One body of a dynamic tree.
#[derive(Clone, Copy, Debug)]
struct Body {
    /// Parent body index (`None`: the root).
    parent: Option<usize>,
    /// Joint connecting it to the parent (thesis joint index), `None` for the root.
    joint: Option<usize>,
    /// Velocity coordinate of the joint; `None` for a locked joint (toes of the control models).
    dof: Option<usize>,
    axis: Axis,
    sign: f64,
    joint_in_parent: DVec3,
    child_anchor_from_joint: DVec3,
    /// Motion subspace in the body frame (unit joint rate).
    s: Motion,
    inertia: Inertia,
}

/// A dynamic model: bodies in tree order, coordinates, gravity.
#[derive(Clone, Debug)]
pub struct DynModel {
    kind: DynKind,
    bodies: Vec<Body>,
    dof: usize,
    /// Joint index (0-based) of each joint coordinate, in coordinate order after the base.
    coord_joints: Vec<usize>,
    gravity: f64,
    names: Vec<String>,
    /// Body index of each link.
    body_link: [usize; NUM_LINKS],
}

/// Workspace of one evaluation (per body velocity, acceleration, force, transform).
#[derive(Clone, Debug)]
pub struct DynData {
    x: [Transform; NUM_LINKS],
    v: [Motion; NUM_LINKS],
    a: [Motion; NUM_LINKS],
    f: [Force; NUM_LINKS],
    ic: [Inertia; NUM_LINKS],
}

impl Default for DynData {
    fn default() -> Self {
        Self {
            x: [Transform::IDENTITY; NUM_LINKS],
            v: [Motion::default(); NUM_LINKS],
            a: [Motion::default(); NUM_LINKS],
            f: [Force::default(); NUM_LINKS],
            ic: [Inertia::default(); NUM_LINKS],
        }
    }
}

impl DynModel {
    /// Builds the tree of `kind` from the model's geometry and inertias.
    pub fn new(model: &RobotModel, kind: DynKind) -> Self {
        let root = match kind {
            DynKind::RightFoot => Root::RightFoot,
            DynKind::LeftFoot => Root::LeftFoot,
            DynKind::Floating => Root::Pelvis,
        };
        let tree = model.tree(root);
        let base_dof = if kind == DynKind::Floating { 6 } else { 0 };
        let locked = |j: usize| kind != DynKind::Floating && (j == 0 || j == 13);
        let link_inertia = |k: usize| {
            let i = model.link_inertia_kgm2[k];
            Inertia::from_com(
                model.link_mass_kg[k],
                model.link_com_local_m[k],
                DMat3::from_diagonal(i),
            )
        };
        let mut index_of_link = [usize::MAX; NUM_LINKS];
        let mut bodies = Vec::with_capacity(NUM_LINKS);
        index_of_link[tree.root_link] = 0;
        bodies.push(Body {
            parent: None,
            joint: None,
            dof: None,
            axis: Axis::X,
            sign: 1.0,
            joint_in_parent: DVec3::ZERO,
            child_anchor_from_joint: DVec3::ZERO,
            s: Motion::default(),
            inertia: link_inertia(tree.root_link),
        });
        let mut coord_joints = Vec::new();
        let mut names: Vec<String> = if base_dof == 6 {
            [
                "base_vx", "base_vy", "base_vz", "base_wx", "base_wy", "base_wz",
            ]
            .iter()
            .map(|s| String::from(*s))
            .collect()
        } else {
            Vec::new()
        };
        for (n, st) in tree.steps.iter().enumerate() {
            let is_leaf = tree.steps[n + 1..]
                .iter()
                .all(|later| later.parent != st.child);
            if locked(st.joint) && is_leaf {
                // A locked leaf (a control model's toe) is welded into its parent: one body fewer
                // in every pass. Its frame at the flat toe is the parent's, shifted.
                let parent = index_of_link[st.parent];
                let mut x = Transform::about_axis(st.axis, 1.0, 0.0, DVec3::ZERO);
                x.r = st.joint_in_parent + x.rot(st.child_anchor_from_joint);
                let welded = link_inertia(st.child).to_parent(&x);
                bodies[parent].inertia += welded;
                index_of_link[st.child] = parent;
                continue;
            }
            let dof = if locked(st.joint) {
                None
            } else {
                coord_joints.push(st.joint);
                names.push(model.joint_label(st.joint));
                Some(base_dof + coord_joints.len() - 1)
            };
            let a = st.axis.unit() * st.sign;
            let d = st.child_anchor_from_joint;
            index_of_link[st.child] = bodies.len();
            bodies.push(Body {
                parent: Some(index_of_link[st.parent]),
                joint: Some(st.joint),
                dof,
                axis: st.axis,
                sign: st.sign,
                joint_in_parent: st.joint_in_parent,
                child_anchor_from_joint: d,
                s: Motion {
                    w: a,
                    v: a.cross(d),
                },
                inertia: link_inertia(st.child),
            });
        }
        let dof = base_dof + coord_joints.len();
        Self {
            kind,
            bodies,
            dof,
            coord_joints,
            gravity: model.gravity(),
            names,
            body_link: index_of_link,
        }
    }

    /// Number of generalised coordinates (17 or 25).
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// The model kind.
    pub fn kind(&self) -> DynKind {
        self.kind
    }

    /// Names of the coordinates, in order (joints as `j05_right_hip_pitch`).
    pub fn coordinate_names(&self) -> &[String] {
        &self.names
    }

    /// Thesis joint index of each joint coordinate (after the base's six, if floating).
    pub fn coordinate_joints(&self) -> &[usize] {
        &self.coord_joints
    }

    /// Number of base coordinates (6 floating, 0 fixed).
    pub fn base_dof(&self) -> usize {
        if self.kind == DynKind::Floating { 6 } else { 0 }
    }

    /// Joint transforms for posture `q`; locked joints (the control models' toes) stay flat.
    fn transforms(&self, q: &JointVector, data: &mut DynData) {
        for (b, body) in self.bodies.iter().enumerate().skip(1) {
            let j = body.joint.unwrap_or(0);
            let (s, c) = if body.dof.is_some() {
                sin_cos(q[j])
            } else {
                (0.0, 1.0)
            };
            let mut x = Transform::about_axis(body.axis, c, body.sign * s, DVec3::ZERO);
            x.r = body.joint_in_parent + x.rot(body.child_anchor_from_joint);
            data.x[b] = x;
        }
    }

    /// The root's acceleration that stands for gravity: the base accelerating upwards at g,
    /// in root coordinates (`root_rotation`: the root body's orientation in the world).
    fn gravity_motion(&self, root_rotation: &DMat3) -> Motion {
        Motion {
            w: DVec3::ZERO,
            v: root_rotation.transpose() * DVec3::new(0.0, 0.0, self.gravity),
        }
    }

    /// Inverse dynamics by RNEA: the generalised forces `tau` (length [`DynModel::dof`]) for
    /// velocities `qd` and accelerations `qdd` (same length), posture `q` (all 19 angles) and the
    /// root's orientation in the world (the foot's for the control models, the pelvis's for the
    /// floating model). For the floating model the first six entries of `tau` are the force and
    /// moment the base would need (zero when the motion is free).
    pub fn rnea(
        &self,
        root_rotation: &DMat3,
        q: &JointVector,
        qd: &[f64],
        qdd: &[f64],
        data: &mut DynData,
        tau: &mut [f64],
    ) {
        self.transforms(q, data);
        self.rnea_placed(root_rotation, qd, qdd, data, tau);
    }

    /// M(q) and the bias V + G (RNEA at zero acceleration), the joint transforms computed once:
    /// what a forward-dynamics step needs.
    pub fn mass_and_bias(
        &self,
        root_rotation: &DMat3,
        q: &JointVector,
        qd: &[f64],
        data: &mut DynData,
        m: &mut DofMatrix,
        bias: &mut [f64],
    ) {
        self.transforms(q, data);
        self.crba_placed(data, m);
        let zero = [0.0; MAX_DOF];
        self.rnea_placed(root_rotation, qd, &zero[..self.dof], data, bias);
    }

    fn rnea_placed(
        &self,
        root_rotation: &DMat3,
        qd: &[f64],
        qdd: &[f64],
        data: &mut DynData,
        tau: &mut [f64],
    ) {
        let g = self.gravity_motion(root_rotation);
        // Root: fixed (control models) or the base's own velocity and acceleration.
        let (v0, a0) = if self.kind == DynKind::Floating {
            (
                Motion {
                    v: DVec3::new(qd[0], qd[1], qd[2]),
                    w: DVec3::new(qd[3], qd[4], qd[5]),
                },
                Motion {
                    v: DVec3::new(qdd[0], qdd[1], qdd[2]),
                    w: DVec3::new(qdd[3], qdd[4], qdd[5]),
                },
            )
        } else {
            (Motion::default(), Motion::default())
        };
        data.v[0] = v0;
        data.a[0] = a0 + g;
        let i0 = &self.bodies[0].inertia;
        data.f[0] = i0.mul_motion(&data.a[0]) + data.v[0].cross_force(&i0.mul_motion(&data.v[0]));
        for b in 1..self.bodies.len() {
            let body = &self.bodies[b];
            let p = body.parent.unwrap_or(0);
            let x = data.x[b];
            let mut v = x.apply_motion(&data.v[p]);
            let mut a = x.apply_motion(&data.a[p]);
            if let Some(k) = body.dof {
                let vj = body.s * qd[k];
                v = v + vj;
                a = a + body.s * qdd[k] + v.cross_motion(&vj);
            }
            data.v[b] = v;
            data.a[b] = a;
            let iv = body.inertia.mul_motion(&v);
            data.f[b] = body.inertia.mul_motion(&a) + v.cross_force(&iv);
        }
        for b in (1..self.bodies.len()).rev() {
            let body = &self.bodies[b];
            if let Some(k) = body.dof {
                tau[k] = body.s.dot(&data.f[b]);
            }
            let p = body.parent.unwrap_or(0);
            // A fixed root carries whatever reaches it; nothing reads its force.
            if p == 0 && self.kind != DynKind::Floating {
                continue;
            }
            let fp = data.x[b].apply_force_transpose(&data.f[b]);
            data.f[p] += fp;
        }
        if self.kind == DynKind::Floating {
            let f0 = data.f[0];
            tau[..3].copy_from_slice(&f0.f.to_array());
            tau[3..6].copy_from_slice(&f0.n.to_array());
        }
    }

    /// Body index of thesis link `k` in this tree. A control model's toe is welded into its foot,
    /// so its index is the foot's (forces on it are then given at the foot body's origin).
    pub fn body_of_link(&self, k: usize) -> usize {
        self.body_link.get(k).copied().unwrap_or(0)
    }

    /// Body `b`'s axes and origin in root coordinates, from the joint transforms of the last
    /// `mass_and_bias` / `crba` / `rnea` call (the chain of parent-to-child transforms).
    pub fn body_placement(&self, data: &DynData, b: usize) -> (DMat3, DVec3) {
        match self.bodies.get(b).and_then(|body| body.parent) {
            None => (DMat3::IDENTITY, DVec3::ZERO),
            Some(p) => {
                let (e_p, r_p) = self.body_placement(data, p);
                let x = &data.x[b];
                (e_p * x.e, r_p + e_p * x.r)
            }
        }
    }

    /// The point of body `b`'s own joint (the joint to its parent) in the body's coordinates:
    /// the child origin lies at the joint plus the turned anchor, so the joint is at -anchor.
    pub fn joint_point_in_body(&self, b: usize) -> DVec3 {
        self.bodies
            .get(b)
            .map_or(DVec3::ZERO, |body| -body.child_anchor_from_joint)
    }

    /// Spatial velocity of body `b` in its own frame, from the last RNEA / `mass_and_bias`.
    pub fn body_velocity(data: &DynData, b: usize) -> Motion {
        data.v[b]
    }

    /// Generalised forces of external forces on the bodies (`f_ext[b]` at body b's origin, in
    /// body coordinates): J^T F, added to the right-hand side of M a = tau - bias. Uses the joint
    /// transforms of the last `mass_and_bias` / `crba` / `rnea` call.
    pub fn external_generalized(
        &self,
        data: &DynData,
        f_ext: &[Force; NUM_LINKS],
        tau: &mut [f64],
    ) {
        let mut f = *f_ext;
        tau[..self.dof].fill(0.0);
        for b in (1..self.bodies.len()).rev() {
            let body = &self.bodies[b];
            if let Some(k) = body.dof {
                tau[k] = body.s.dot(&f[b]);
            }
            let p = body.parent.unwrap_or(0);
            let fp = data.x[b].apply_force_transpose(&f[b]);
            f[p] += fp;
        }
        if self.kind == DynKind::Floating {
            tau[..3].copy_from_slice(&f[0].f.to_array());
            tau[3..6].copy_from_slice(&f[0].n.to_array());
        }
    }

    /// The joint-space inertia matrix M(q) by CRBA.
    pub fn crba(&self, q: &JointVector, data: &mut DynData, m: &mut DofMatrix) {
        self.transforms(q, data);
        self.crba_placed(data, m);
    }

    fn crba_placed(&self, data: &mut DynData, m: &mut DofMatrix) {
        m.n = self.dof;
        for row in m.a.iter_mut().take(self.dof) {
            row[..self.dof].fill(0.0);
        }
        for b in 0..self.bodies.len() {
            data.ic[b] = self.bodies[b].inertia;
        }
        let floating = self.kind == DynKind::Floating;
        for b in (1..self.bodies.len()).rev() {
            let p = self.bodies[b].parent.unwrap_or(0);
            // A fixed root's composite inertia is never used.
            if p == 0 && !floating {
                continue;
            }
            let up = data.ic[b].to_parent(&data.x[b]);
            data.ic[p] += up;
        }
        for b in (1..self.bodies.len()).rev() {
            let Some(i) = self.bodies[b].dof else {
                continue;
            };
            let mut f = data.ic[b].mul_motion(&self.bodies[b].s);
            m.a[i][i] = self.bodies[b].s.dot(&f);
            let mut j = b;
            while let Some(p) = self.bodies[j].parent {
                if p == 0 && !floating {
                    break;
                }
                f = data.x[j].apply_force_transpose(&f);
                j = p;
                if j == 0 {
                    break;
                }
                if let Some(k) = self.bodies[j].dof {
                    let v = self.bodies[j].s.dot(&f);
                    m.a[i][k] = v;
                    m.a[k][i] = v;
                }
            }
            if floating && j == 0 {
                // Coupling with the base: the force in base coordinates, [linear; angular].
                let col = [f.f.x, f.f.y, f.f.z, f.n.x, f.n.y, f.n.z];
                for (r, v) in col.iter().enumerate() {
                    m.a[r][i] = *v;
                    m.a[i][r] = *v;
                }
            }
        }
        if self.kind == DynKind::Floating {
            // The base block is the whole robot's composite inertia about the pelvis origin.
            let ic = data.ic[0];
            let unit = [
                Motion {
                    v: DVec3::X,
                    w: DVec3::ZERO,
                },
                Motion {
                    v: DVec3::Y,
                    w: DVec3::ZERO,
                },
                Motion {
                    v: DVec3::Z,
                    w: DVec3::ZERO,
                },
                Motion {
                    v: DVec3::ZERO,
                    w: DVec3::X,
                },
                Motion {
                    v: DVec3::ZERO,
                    w: DVec3::Y,
                },
                Motion {
                    v: DVec3::ZERO,
                    w: DVec3::Z,
                },
            ];
            for c in 0..6 {
                let f = ic.mul_motion(&unit[c]);
                let col = [f.f.x, f.f.y, f.f.z, f.n.x, f.n.y, f.n.z];
                for r in 0..6 {
                    m.a[r][c] = col[r];
                }
            }
        }
    }

    /// Gravity term G(q) of Eq. (5.17): RNEA at rest.
    pub fn gravity_term(
        &self,
        root_rotation: &DMat3,
        q: &JointVector,
        data: &mut DynData,
        g: &mut [f64],
    ) {
        let zero = [0.0; MAX_DOF];
        self.rnea(
            root_rotation,
            q,
            &zero[..self.dof],
            &zero[..self.dof],
            data,
            g,
        );
    }

    /// Velocity term V(q, qd) of Eq. (5.17): RNEA without acceleration minus gravity.
    pub fn velocity_term(
        &self,
        root_rotation: &DMat3,
        q: &JointVector,
        qd: &[f64],
        data: &mut DynData,
        v: &mut [f64],
    ) {
        let zero = [0.0; MAX_DOF];
        let mut g = [0.0; MAX_DOF];
        self.gravity_term(root_rotation, q, data, &mut g[..self.dof]);
        self.rnea(root_rotation, q, qd, &zero[..self.dof], data, v);
        for k in 0..self.dof {
            v[k] -= g[k];
        }
    }
}

/// The joint angles of a posture with the toes flat (what the control models assume).
pub fn toes_flat(q: &JointVector) -> JointVector {
    let mut q = *q;
    q[0] = 0.0;
    q[13] = 0.0;
    q
}

const _: () = assert!(NUM_JOINTS + 6 == MAX_DOF);

#[cfg(test)]
mod tests;
