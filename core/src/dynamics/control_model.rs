//! What the control system knows of the robot (Section 5.3.4): the 17-joint control models
//! standing on the right and on the left foot, their blend in double support (Eq. 6.10, with
//! the free foot's share of the weight of Appendix D.2.1 when asked for), and each joint's
//! drive train. It is built from the *nominal* model: the plant may differ
//! (Chapter 9's scenarios change the plant only).

use crate::dynamics::friction::JointFriction;
use crate::dynamics::spatial::Force;
use crate::dynamics::{DofMatrix, DynData, DynKind, DynModel, MAX_DOF, toes_flat};
use crate::kinematics::JointVector;
use crate::model::{LINK_LEFT_FOOT, LINK_RIGHT_FOOT, NUM_JOINTS, NUM_LINKS, RobotModel};
use glam::{DMat3, DVec3};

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

/// What carries the robot's weight in each single-support model of a double support.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DoubleSupportLoad {
    /// Eq. (6.10) as printed: each model stands on its own foot alone, so the right model
    /// (weight w) puts the whole robot's moment on the right ankle and the left model on the
    /// left one; blended, each foot carries its share of the weight with its centre of
    /// pressure under the GCoM, between the feet: off either sole, which the ground can only
    /// give as an internal force of the closed chain (docs/control.md).
    #[default]
    Blend,
    /// Appendix D.2.1 (where the thesis writes it for its simulation model): the weight is
    /// first split between the feet by the model weight, and each model's free foot is
    /// pushed up by its share, (1 - w) m g on the left foot in the right model and w m g on
    /// the right foot in the left one, acting under the free foot's ankle. Each foot's share
    /// then acts near its own ankle and the hips carry the lateral moment.
    Distributed,
    /// The chain closed (ours, not in the thesis): while both feet carry, each model's free
    /// foot takes a ground wrench lambda (6 components, at its ankle), tau = M v + V + G -
    /// J^T lambda, with lambda = argmin |S tau|^2 + rho |lambda - lambda_0|^2, S = diag(1 /
    /// tau_max), lambda_0 Appendix D.2.1's share of the weight at the free ankle
    /// ([`ControlModel::constrained`]). The lateral moment then goes where the drives have
    /// room for it, also while Eq. (6.15)'s w is already 1 or 0 with the other foot still
    /// carrying, where the printed law saturates the stance ankle roll (docs/control.md). The
    /// filter keeps Eq. (6.10)'s blend: it has no acceleration demand to close the chain with.
    Constrained,
}

impl DoubleSupportLoad {
    /// Every mode with its name in presets.
    pub const ALL: [(DoubleSupportLoad, &'static str); 3] = [
        (DoubleSupportLoad::Blend, "blend"),
        (DoubleSupportLoad::Distributed, "distributed"),
        (DoubleSupportLoad::Constrained, "constrained"),
    ];
}

/// The nominal control model.
#[derive(Clone, Debug)]
pub struct ControlModel {
    model: RobotModel,
    right: DynModel,
    left: DynModel,
    /// Body of the free foot in the right and in the left model.
    free_foot: [usize; 2],
    /// The free foot's sole about its ankle, in the right and in the left model.
    free_sole: [SoleBounds; 2],
    /// How double support shares the weight.
    double_support_load: DoubleSupportLoad,
    /// How strongly [`DoubleSupportLoad::Constrained`] keeps the free foot's wrench near its
    /// prior force (a ridge relative to the normal equations' mean diagonal).
    chain_prior: f64,
    /// The free foot's wrench the best its contact can take ([`SoleBounds::best_wrench`]).
    chain_sole_limits: bool,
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
            free_foot: [
                right.body_of_link(LINK_LEFT_FOOT),
                left.body_of_link(LINK_RIGHT_FOOT),
            ],
            free_sole: [SoleBounds::of(model, 1), SoleBounds::of(model, 0)],
            double_support_load: DoubleSupportLoad::default(),
            chain_prior: DEFAULT_CHAIN_PRIOR,
            chain_sole_limits: false,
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

    /// The same model with double support's weight shared by `load`.
    pub fn with_double_support_load(mut self, load: DoubleSupportLoad) -> Self {
        self.set_double_support_load(load);
        self
    }

    /// Shares double support's weight by `load` from now on.
    pub fn set_double_support_load(&mut self, load: DoubleSupportLoad) {
        self.double_support_load = load;
    }

    /// How double support shares the weight.
    pub fn double_support_load(&self) -> DoubleSupportLoad {
        self.double_support_load
    }

    /// [`DoubleSupportLoad::Constrained`]'s pull towards the free foot's prior force (0: the
    /// least torque alone; large: that force alone, e.g. Appendix D.2.1's distributed load).
    pub fn with_chain_prior(mut self, prior: f64) -> Self {
        self.chain_prior = prior;
        self
    }

    /// [`DoubleSupportLoad::Constrained`] with the free foot's wrench cut to its sole (no pull,
    /// the centre of pressure on the sole).
    pub fn with_chain_sole_limits(mut self, on: bool) -> Self {
        self.chain_sole_limits = on;
        self
    }

    /// M and the load V + G of the control model at (`q`, `qd`), Eq. (6.8)-(6.10): the right
    /// model weighted by `w`, the left by 1 - w, in [`ACTUATED`] order. The stance foot is
    /// assumed flat on the ground and the toes flat (Section 5.3.4). With
    /// [`DoubleSupportLoad::Distributed`] each model's load is less J^T F of its free foot's
    /// share of the weight (Appendix D.2.1).
    pub fn blended(
        &mut self,
        q: &Actuated,
        qd: &Actuated,
        w: f64,
        m: &mut DofMatrix,
        load: &mut Actuated,
    ) {
        let distributed = self.double_support_load == DoubleSupportLoad::Distributed;
        self.blend_sides(q, qd, w, m, load, |cm, side, weight, _, mut bias| {
            let dm = cm.side_model(side);
            let n = dm.dof();
            if distributed && weight < 1.0 {
                let share = (1.0 - weight) * cm.model.total_mass_kg * cm.model.gravity();
                let mut pushed = [0.0; MAX_DOF];
                free_foot_push(dm, &cm.data, cm.free_foot[side], share, &mut pushed[..n]);
                for (b, p) in bias[..n].iter_mut().zip(&pushed[..n]) {
                    *b -= p;
                }
            }
            core::array::from_fn(|a| bias[cm.coord[side][a]])
        });
    }

    /// Eq. (6.10)'s blend of the two single-support models: `m` and `load` zeroed, then for each
    /// model with a weight (the right by `w`, the left by 1 - w) its M and V + G at (`q`, `qd`)
    /// (the stance foot and the toes flat), its load in [`ACTUATED`] order from `side_load`
    /// (given the model, the side, its weight, its M and its bias in its own coordinates, with
    /// the model's data at that state), both added times the weight.
    fn blend_sides(
        &mut self,
        q: &Actuated,
        qd: &Actuated,
        w: f64,
        m: &mut DofMatrix,
        load: &mut Actuated,
        mut side_load: impl FnMut(&Self, usize, f64, &DofMatrix, [f64; MAX_DOF]) -> Actuated,
    ) {
        let w = unit_weight(w);
        *m = DofMatrix::zeros(ACTUATED_COUNT);
        *load = [0.0; ACTUATED_COUNT];
        let full = toes_flat(&to_joints(q));
        for (side, weight) in [(0usize, w), (1usize, 1.0 - w)] {
            if weight == 0.0 {
                continue;
            }
            let (ms, bias) = self.side_dynamics(side, &full, qd);
            let side_load = side_load(self, side, weight, &ms, bias);
            add_weighted(&self.coord[side], weight, &ms, &side_load, m, load);
        }
    }

    /// The model standing on `side`'s foot (0 right, 1 left).
    fn side_model(&self, side: usize) -> &DynModel {
        if side == 0 { &self.right } else { &self.left }
    }
}

/// Adds one model's M (in its own coordinates, `coord` mapping the actuated joints there) and
/// its load (in [`ACTUATED`] order), both times `weight`, to the blend of Eq. (6.10).
fn add_weighted(
    coord: &[usize; ACTUATED_COUNT],
    weight: f64,
    ms: &DofMatrix,
    side_load: &Actuated,
    m: &mut DofMatrix,
    load: &mut Actuated,
) {
    for a in 0..ACTUATED_COUNT {
        load[a] += weight * side_load[a];
        for b in 0..ACTUATED_COUNT {
            m.a[a][b] += weight * ms.a[coord[a]][coord[b]];
        }
    }
}

impl ControlModel {
    /// M and V + G of the model standing on `side`'s foot (0 right, 1 left) at the full joint
    /// vector `full` and the actuated rates `qd`, in that model's coordinates; leaves the
    /// model's data at that state (for J^T of its free foot).
    fn side_dynamics(
        &mut self,
        side: usize,
        full: &JointVector,
        qd: &Actuated,
    ) -> (DofMatrix, [f64; MAX_DOF]) {
        // The fields, not `side_model`: the data is borrowed mutably beside the model.
        let dm = if side == 0 { &self.right } else { &self.left };
        let coord = &self.coord[side];
        let mut rates = [0.0; MAX_DOF];
        for a in 0..ACTUATED_COUNT {
            rates[coord[a]] = qd[a];
        }
        let n = dm.dof();
        let mut ms = DofMatrix::zeros(n);
        let mut bias = [0.0; MAX_DOF];
        dm.mass_and_bias(
            &DMat3::IDENTITY,
            full,
            &rates[..n],
            &mut self.data,
            &mut ms,
            &mut bias[..n],
        );
        (ms, bias)
    }
}

/// The motor current per motor that gives joint torque `torque` through gear ratio G,
/// efficiency eta, k_t and the joint's motors, plus the motor-shaft torque `motor_extra`
/// (e.g. accelerating the rotor): i = (tau / (eta G) + extra) / (n k_t).
pub fn torque_to_current(d: &DriveConsts, efficiency: f64, torque: f64, motor_extra: f64) -> f64 {
    (torque / (efficiency * d.gear_ratio) + motor_extra) / (d.motors * d.torque_constant)
}

/// The joint torque of current `i` per motor in steady state: eta G n k_t i.
pub fn current_to_torque(d: &DriveConsts, efficiency: f64, i: f64) -> f64 {
    efficiency * d.gear_ratio * d.motors * d.torque_constant * i
}

impl ControlModel {
    /// Each drive's torque limit at `current_factor` times its nominal current, reciprocal, in
    /// [`ACTUATED`] order: the scale S of [`Self::constrained`] (Eq. 6.17's limit at 2).
    pub fn inverse_torque_limits(&self, current_factor: f64) -> Actuated {
        let limits = self.current_limits(current_factor);
        core::array::from_fn(|a| {
            1.0 / current_to_torque(&self.drives[a], self.gear_efficiency, limits[a])
        })
    }

    /// Each drive's current limit, `current_factor` times its nominal current [A], in
    /// [`ACTUATED`] order (Eq. 6.17 at 2).
    pub fn current_limits(&self, current_factor: f64) -> Actuated {
        core::array::from_fn(|a| current_factor * self.drives[a].nominal_current_a)
    }
}

/// The right model's weight in [0, 1] (1 when it is not a number).
fn unit_weight(w: f64) -> f64 {
    if w.is_finite() {
        w.clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// Unknowns of the closed chain: the free foot's ground wrench (force and moment, 3 + 3).
const WRENCH: usize = 6;

/// [`DoubleSupportLoad::Constrained`]'s default pull towards the free foot's prior force
/// (docs/control.md, stop 37: 1 saturates least and tracks worst, 10 the other way round).
pub const DEFAULT_CHAIN_PRIOR: f64 = 3.0;

impl ControlModel {
    /// Eq. (6.1) with both feet on the ground and the chain closed
    /// ([`DoubleSupportLoad::Constrained`]): per model (weighted by `w` as Eq. 6.10), the joint
    /// torques M v + V + G less J^T lambda of the free foot's ground wrench lambda chosen to
    /// make |S tau| smallest, `scale` being S's diagonal (1 / each drive's torque limit, in
    /// [`ACTUATED`] order). Gives the blended M and the load (`tau - M v`: V + G less the
    /// ground's share), as [`Self::blended`] does.
    ///
    /// `ground_n` (right, left) are the vertical forces the ground is taken to put on the feet
    /// [N]: each model's prior for its free foot's force (the other foot's entry), pulled
    /// towards by `chain_prior`. The posture law gives Appendix D.2.1's w m g and (1 - w) m g
    /// (the measured forces instead feed the law's own torques back: docs/control.md).
    #[allow(clippy::too_many_arguments)]
    pub fn constrained(
        &mut self,
        q: &Actuated,
        qd: &Actuated,
        w: f64,
        v: &Actuated,
        scale: &Actuated,
        ground_n: [f64; 2],
        m: &mut DofMatrix,
        load: &mut Actuated,
    ) {
        self.blend_sides(q, qd, w, m, load, |cm, side, _, ms, bias| {
            let dm = cm.side_model(side);
            let coord = &cm.coord[side];
            // tau0 = M v + V + G over the actuated joints.
            let tau0: Actuated = core::array::from_fn(|a| {
                let inertial: f64 = (0..ACTUATED_COUNT)
                    .map(|b| ms.a[coord[a]][coord[b]] * v[b])
                    .sum();
                inertial + bias[coord[a]]
            });
            let foot = cm.free_foot[side];
            let jt = free_foot_wrench_columns(dm, &cm.data, foot, coord);
            // The prior: the free foot's vertical force, upward at its ankle.
            let share = ground_n[1 - side];
            let (axes, _) = dm.body_placement(&cm.data, foot);
            let up = axes.transpose() * DVec3::new(0.0, 0.0, share);
            let prior = [up.x, up.y, up.z, 0.0, 0.0, 0.0];
            let (a, b) = torque_normal_equations(&jt, &tau0, scale, &prior, cm.chain_prior);
            let lambda = if cm.chain_sole_limits {
                cm.free_sole[side].best_wrench(&a, &b)
            } else {
                solve_or_zero(&a, &b)
            };
            // The load is what the torques hold beyond M v: V + G less the ground's share.
            core::array::from_fn(|a| {
                bias[coord[a]] - (0..WRENCH).map(|k| jt[a][k] * lambda[k]).sum::<f64>()
            })
        });
    }
}

/// Where a foot's sole lies about its ankle roll joint, in the foot's level frame: what the
/// ground's wrench on it can be (it pushes, with its centre of pressure on the sole).
#[derive(Clone, Copy, Debug, PartialEq)]
struct SoleBounds {
    /// x of the toe's front edge ahead of the ankle [m].
    front: f64,
    /// x of the heel's back edge (negative: behind the ankle) [m].
    back: f64,
    /// Half the sole's width [m].
    half_width: f64,
}

impl SoleBounds {
    /// Foot `side` (0 right, 1 left) of `model`, from the zero posture's joint positions and the
    /// sole outline (`FootGeometry`).
    fn of(model: &RobotModel, side: usize) -> Self {
        let (toe, ankle) = if side == 0 { (0, 1) } else { (13, 12) };
        let f = &model.params().foot;
        let ahead = model.joint_zero_m[toe].x - model.joint_zero_m[ankle].x;
        Self {
            front: ahead + f.toe_front_x_m,
            back: ahead + f.heel_centre_x_m - f.half_width_m,
            half_width: f.half_width_m,
        }
    }

    /// The rows c of the contact's constraints c . lambda >= 0 on a wrench lambda (force,
    /// then moment at the ankle, in the foot body's own frame: level, x along the sole, while
    /// the foot stands flat; the moment of the horizontal force about the sole below the
    /// ankle is left out, the horizontal forces being small): the centre of pressure on the sole
    /// (n_x = y_c F_z, n_y = -x_c F_z), and friction, |F_x|, |F_y| <= mu F_z and the turning
    /// moment |n_z| <= mu r F_z with r the sole's half width. Together they also ask F_z >= 0.
    fn constraints(&self) -> [[f64; WRENCH]; SOLE_CONSTRAINTS] {
        let (w, f, b) = (self.half_width, self.front, self.back);
        let (mu, turn) = (CHAIN_FRICTION, CHAIN_FRICTION * self.half_width);
        [
            [0.0, 0.0, w, -1.0, 0.0, 0.0],
            [0.0, 0.0, w, 1.0, 0.0, 0.0],
            [0.0, 0.0, f, 0.0, 1.0, 0.0],
            [0.0, 0.0, -b, 0.0, -1.0, 0.0],
            [-1.0, 0.0, mu, 0.0, 0.0, 0.0],
            [1.0, 0.0, mu, 0.0, 0.0, 0.0],
            [0.0, -1.0, mu, 0.0, 0.0, 0.0],
            [0.0, 1.0, mu, 0.0, 0.0, 0.0],
            [0.0, 0.0, turn, 0.0, 0.0, -1.0],
            [0.0, 0.0, turn, 0.0, 0.0, 1.0],
        ]
    }

    /// argmin 1/2 lambda^T A lambda - b^T lambda over the wrenches the contact can take (A
    /// symmetric positive definite): the primal active-set method (Nocedal and Wright,
    /// Algorithm 16.3) from a strictly feasible start (a 1 N push, no moment), each step the
    /// optimum with the working set's constraints held as equalities, by its KKT system. A
    /// constraint that blocks a step is independent of the working set (the step keeps the
    /// set's rows at zero and decreases the blocking one), so the set stays independent and
    /// its multipliers unique. Every iterate is feasible: the last one is returned if the
    /// iterations run out or a system is singular.
    fn best_wrench(&self, a: &DofMatrix, b: &[f64; WRENCH]) -> [f64; WRENCH] {
        let rows = self.constraints();
        let mut x = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let mut active = [false; SOLE_CONSTRAINTS];
        for _ in 0..ACTIVE_SET_ITERATIONS {
            let Some((target, mu)) = kkt_solve(a, b, &rows, &active) else {
                return x;
            };
            let p: [f64; WRENCH] = core::array::from_fn(|k| target[k] - x[k]);
            let size = 1.0 + x.iter().map(|v| v.abs()).fold(0.0, f64::max);
            if p.iter().all(|v| v.abs() <= 1e-12 * size) {
                // At the working set's optimum: done if every held constraint pushes back
                // (mu >= 0), else let go of the one that pulls most.
                let pulls = (0..SOLE_CONSTRAINTS)
                    .filter(|&i| active[i] && mu[i] < 0.0)
                    .min_by(|&i, &j| mu[i].total_cmp(&mu[j]));
                match pulls {
                    Some(i) => active[i] = false,
                    None => return x,
                }
                continue;
            }
            let mut step = 1.0;
            let mut blocking = None;
            for (i, r) in rows.iter().enumerate() {
                let rate = row_times(r, &p);
                if !active[i] && rate < 0.0 {
                    let t = (-row_times(r, &x) / rate).max(0.0);
                    if t < step {
                        step = t;
                        blocking = Some(i);
                    }
                }
            }
            for k in 0..WRENCH {
                x[k] += step * p[k];
            }
            if let Some(i) = blocking {
                active[i] = true;
            }
        }
        x
    }

    /// Whether the contact can take `lambda` (every constraint met to `slack`).
    #[cfg(test)]
    fn allows(&self, lambda: &[f64; WRENCH], slack: f64) -> bool {
        self.constraints()
            .iter()
            .all(|r| row_times(r, lambda) >= -slack)
    }
}

/// The contact's linear constraints on a wrench ([`SoleBounds::constraints`]).
const SOLE_CONSTRAINTS: usize = 10;

/// The friction coefficient the closed chain assumes between a free foot and the floor: a
/// cautious value for rubber on a hard floor (0.6-1.0), below the plant's 0.8 so that the law
/// does not ask the friction the floor only just gives.
const CHAIN_FRICTION: f64 = 0.5;

/// The active-set method's iterations at most (each adds or drops one constraint; ten
/// constraints in six unknowns settle in far fewer).
const ACTIVE_SET_ITERATIONS: usize = 40;

/// The optimum of 1/2 x^T A x - b^T x with the `active` rows held at zero (rows . x = 0),
/// and their multipliers (zero for the others): the KKT system [A -R^T; R 0] [x; mu] = [b; 0]
/// by Gauss-Jordan elimination with partial pivoting; `None` where it is singular. (The
/// plant's `friction::solve_dense` does the same by elimination and back-substitution; its
/// different rounding moves the option's closed loop by more than its test's margin, ideal
/// seed 2 at 250 Hz from 0.03 to 0.13 s at the current limit, so the two stay apart.)
fn kkt_solve(
    a: &DofMatrix,
    b: &[f64; WRENCH],
    rows: &[[f64; WRENCH]; SOLE_CONSTRAINTS],
    active: &[bool; SOLE_CONSTRAINTS],
) -> Option<([f64; WRENCH], [f64; SOLE_CONSTRAINTS])> {
    const N: usize = WRENCH + SOLE_CONSTRAINTS;
    let mut held_at = [0usize; SOLE_CONSTRAINTS];
    let mut count = 0;
    for i in (0..SOLE_CONSTRAINTS).filter(|&i| active[i]) {
        held_at[count] = i;
        count += 1;
    }
    let held = &held_at[..count];
    let n = WRENCH + count;
    let mut m = [[0.0; N + 1]; N];
    for r in 0..WRENCH {
        for c in 0..WRENCH {
            m[r][c] = a.a[r][c];
        }
        m[r][n] = b[r];
    }
    for (j, &i) in held.iter().enumerate() {
        for k in 0..WRENCH {
            m[k][WRENCH + j] = -rows[i][k];
            m[WRENCH + j][k] = rows[i][k];
        }
    }
    let size = m[..n]
        .iter()
        .flat_map(|row| row[..n].iter())
        .map(|v| v.abs())
        .fold(0.0, f64::max);
    for col in 0..n {
        let pivot = (col..n).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if !(m[pivot][col].abs() > 1e-12 * size) {
            return None;
        }
        m.swap(col, pivot);
        for r in 0..n {
            if r != col {
                let f = m[r][col] / m[col][col];
                if f != 0.0 {
                    for c in col..=n {
                        m[r][c] -= f * m[col][c];
                    }
                }
            }
        }
    }
    let x = core::array::from_fn(|k| m[k][n] / m[k][k]);
    let mut mu = [0.0; SOLE_CONSTRAINTS];
    for (j, &i) in held.iter().enumerate() {
        mu[i] = m[WRENCH + j][n] / m[WRENCH + j][WRENCH + j];
    }
    Some((x, mu))
}

/// The product of a constraint's row with a wrench.
fn row_times(row: &[f64; WRENCH], lambda: &[f64; WRENCH]) -> f64 {
    (0..WRENCH).map(|k| row[k] * lambda[k]).sum()
}

/// The columns of J^T of the free foot's ground wrench (force along, then moment about, the
/// foot body's own axes at its joint point) over the actuated joints: row a, column k is the
/// generalised force on joint a of a unit k-th component. Uses the last `mass_and_bias`.
fn free_foot_wrench_columns(
    dm: &DynModel,
    data: &DynData,
    foot: usize,
    coord: &[usize; ACTUATED_COUNT],
) -> [[f64; WRENCH]; ACTUATED_COUNT] {
    let point = dm.joint_point_in_body(foot);
    let mut jt = [[0.0; WRENCH]; ACTUATED_COUNT];
    for k in 0..WRENCH {
        let mut unit = DVec3::ZERO;
        unit[k % 3] = 1.0;
        let wrench = if k < 3 {
            Force {
                n: point.cross(unit),
                f: unit,
            }
        } else {
            Force {
                n: unit,
                f: DVec3::ZERO,
            }
        };
        let mut f_ext = [Force::default(); NUM_LINKS];
        f_ext[foot] = wrench;
        let mut tau = [0.0; MAX_DOF];
        dm.external_generalized(data, &f_ext, &mut tau[..dm.dof()]);
        for a in 0..ACTUATED_COUNT {
            jt[a][k] = tau[coord[a]];
        }
    }
    jt
}

/// The solution of the normal equations `a` x = `b` ([`DofMatrix::solve_spd`]); zero if `a`
/// is not positive definite.
fn solve_or_zero(a: &DofMatrix, b: &[f64; WRENCH]) -> [f64; WRENCH] {
    let mut x = [0.0; WRENCH];
    match a.solve_spd(b, &mut x) {
        Some(()) => x,
        None => [0.0; WRENCH],
    }
}

/// The normal equations A lambda = b of lambda = argmin |S (tau0 - J^T lambda)|^2 + rho m
/// |lambda - prior|^2 (6 x 6, symmetric positive definite with the ridge; a relative 1e-9 of
/// it stays for a chain at a singular posture): their solution is the least-torque wrench,
/// and 1/2 lambda^T A lambda - b^T lambda is the cost less a constant, which
/// [`SoleBounds::best_wrench`] minimises over the wrenches a contact can take.
fn torque_normal_equations(
    jt: &[[f64; WRENCH]; ACTUATED_COUNT],
    tau0: &Actuated,
    scale: &Actuated,
    prior: &[f64; WRENCH],
    prior_weight: f64,
) -> (DofMatrix, [f64; WRENCH]) {
    let mut a = DofMatrix::zeros(WRENCH);
    let mut b = [0.0; WRENCH];
    for j in 0..ACTUATED_COUNT {
        let s2 = scale[j] * scale[j];
        for r in 0..WRENCH {
            b[r] += s2 * jt[j][r] * tau0[j];
            for c in 0..WRENCH {
                a.a[r][c] += s2 * jt[j][r] * jt[j][c];
            }
        }
    }
    let trace: f64 = (0..WRENCH).map(|i| a.a[i][i]).sum();
    let ridge = (1e-9 + prior_weight) * trace / WRENCH as f64;
    for i in 0..WRENCH {
        a.a[i][i] += ridge;
        b[i] += ridge * prior[i];
    }
    (a, b)
}

/// The generalised forces J^T F (length `dm.dof()`) of an upward force `share` [N] on body
/// `foot` along the vertical through its own joint (the ankle's), so that it has no moment
/// about that joint: Appendix D.2.1's reaction on the free foot. Uses the placement of the
/// last `mass_and_bias`; the root is the stance foot, level, so its z is the world's.
fn free_foot_push(dm: &DynModel, data: &DynData, foot: usize, share: f64, tau: &mut [f64]) {
    let (axes, _) = dm.body_placement(data, foot);
    let f = axes.transpose() * DVec3::new(0.0, 0.0, share);
    let mut f_ext = [Force::default(); NUM_LINKS];
    f_ext[foot] = Force {
        n: dm.joint_point_in_body(foot).cross(f),
        f,
    };
    dm.external_generalized(data, &f_ext, tau);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{KinematicsData, Root, center_of_mass, forward_kinematics};
    use crate::math::Pose;
    use crate::test_rng::Lcg;

    /// Right ankle roll (thesis joint 2) and left ankle roll (joint 13), in [`ACTUATED`] order.
    const ANKLE_ROLLS: [usize; 2] = [0, 11];

    fn random_posture(m: &RobotModel, rng: &mut Lcg) -> Actuated {
        core::array::from_fn(|a| {
            let j = ACTUATED[a];
            rng.range(m.lower_rad[j].max(-0.5), m.upper_rad[j].min(0.5))
        })
    }

    fn kinematics(m: &RobotModel, root: Root, q: &Actuated) -> KinematicsData {
        let mut kd = KinematicsData::default();
        forward_kinematics(
            m,
            m.tree(root),
            &Pose::IDENTITY,
            &toes_flat(&to_joints(q)),
            &mut kd,
        );
        kd
    }

    #[test]
    fn the_free_foot_is_placed_where_the_forward_kinematics_puts_it() {
        // The chain of the dynamic model's transforms against Tables 5.2-5.3's kinematics:
        // the free foot's axes and anchor, and its ankle roll joint's origin.
        let m = RobotModel::thesis();
        let mut rng = Lcg(21);
        for (kind, root, foot, ankle) in [
            (DynKind::RightFoot, Root::RightFoot, LINK_LEFT_FOOT, 12),
            (DynKind::LeftFoot, Root::LeftFoot, LINK_RIGHT_FOOT, 1),
        ] {
            let dm = DynModel::new(&m, kind);
            let b = dm.body_of_link(foot);
            for _ in 0..10 {
                let q = random_posture(&m, &mut rng);
                let mut data = DynData::default();
                let mut mm = DofMatrix::zeros(ACTUATED_COUNT);
                dm.crba(&toes_flat(&to_joints(&q)), &mut data, &mut mm);
                let (axes, origin) = dm.body_placement(&data, b);
                let kd = kinematics(&m, root, &q);
                assert!(axes.abs_diff_eq(kd.link_rotation[foot], 1e-12));
                assert!((origin - kd.link_anchor[foot]).length() < 1e-12);
                let joint = origin + axes * dm.joint_point_in_body(b);
                assert!(
                    (joint - kd.joint_origin[ankle]).length() < 1e-12,
                    "{kind:?}: {joint} vs {}",
                    kd.joint_origin[ankle]
                );
            }
        }
    }

    #[test]
    fn the_distributed_load_is_the_gradient_of_appendix_d_potential_energy() {
        // Eq. (D.7)-(D.8): the reaction force on the free foot enters each model as the
        // potential F z of the point it acts at (here the free ankle), so at rest the load of
        // each model is the gradient of m g z_com - F z_ankle, the free foot's F its share
        // of the weight; the blend weights them by w and 1 - w as Eq. (6.10) does.
        let m = RobotModel::thesis();
        let weight = m.total_mass_kg * m.gravity();
        let mut cm = ControlModel::new(&m).with_double_support_load(DoubleSupportLoad::Distributed);
        let potential = |root: Root, ankle: usize, share: f64, q: &Actuated| {
            let kd = kinematics(&m, root, q);
            weight * center_of_mass(&m, &kd).z - share * weight * kd.joint_origin[ankle].z
        };
        let mut rng = Lcg(22);
        for _ in 0..6 {
            let q = random_posture(&m, &mut rng);
            let w = rng.range(0.0, 1.0);
            let (mut mm, mut load) = (DofMatrix::zeros(ACTUATED_COUNT), [0.0; ACTUATED_COUNT]);
            cm.blended(&q, &[0.0; ACTUATED_COUNT], w, &mut mm, &mut load);
            for a in 0..ACTUATED_COUNT {
                let h = 1e-6;
                let (mut qp, mut qm) = (q, q);
                qp[a] += h;
                qm[a] -= h;
                let gradient = |root, ankle, share| {
                    (potential(root, ankle, share, &qp) - potential(root, ankle, share, &qm))
                        / (2.0 * h)
                };
                let expected = w * gradient(Root::RightFoot, 12, 1.0 - w)
                    + (1.0 - w) * gradient(Root::LeftFoot, 1, w);
                assert!(
                    (load[a] - expected).abs() < 1e-5 * (1.0 + expected.abs()),
                    "joint {}, w = {w}: {} vs {expected}",
                    ACTUATED[a] + 1,
                    load[a]
                );
            }
        }
    }

    #[test]
    fn distributing_the_weight_takes_the_lateral_moment_off_the_ankles() {
        // Standing straight on both feet (the zero posture) with the weight split evenly: as
        // printed, each model hangs half the robot's lateral moment on its own ankle roll
        // (half the weight at the feet's half distance); distributed, the two ankles' roll
        // moments nearly cancel, what is left being the GCoM's offset from the feet's middle.
        let m = RobotModel::thesis();
        let q = [0.0; ACTUATED_COUNT];
        let load_of = |mode| {
            let mut cm = ControlModel::new(&m).with_double_support_load(mode);
            let (mut mm, mut load) = (DofMatrix::zeros(ACTUATED_COUNT), [0.0; ACTUATED_COUNT]);
            cm.blended(&q, &[0.0; ACTUATED_COUNT], 0.5, &mut mm, &mut load);
            load
        };
        let (blend, distributed) = (
            load_of(DoubleSupportLoad::Blend),
            load_of(DoubleSupportLoad::Distributed),
        );
        let kd = kinematics(&m, Root::RightFoot, &q);
        let half_span = 0.5 * (kd.joint_origin[12].y - kd.joint_origin[1].y).abs();
        let half_moment = 0.5 * m.total_mass_kg * m.gravity() * half_span;
        for a in ANKLE_ROLLS {
            assert!(
                (blend[a].abs() - half_moment).abs() < 0.2 * half_moment,
                "as printed, joint {}: {} Nm against {half_moment}",
                ACTUATED[a] + 1,
                blend[a]
            );
            assert!(
                distributed[a].abs() < 0.1 * half_moment,
                "distributed, joint {}: {} Nm",
                ACTUATED[a] + 1,
                distributed[a]
            );
        }
    }

    #[test]
    fn a_single_support_is_the_same_in_both_modes() {
        let m = RobotModel::thesis();
        let mut rng = Lcg(23);
        let q = random_posture(&m, &mut rng);
        let qd: Actuated = core::array::from_fn(|_| rng.range(-0.3, 0.3));
        for w in [0.0, 1.0] {
            let mut out = [[0.0; ACTUATED_COUNT]; 2];
            for (mode, load) in [DoubleSupportLoad::Blend, DoubleSupportLoad::Distributed]
                .into_iter()
                .zip(out.iter_mut())
            {
                let mut cm = ControlModel::new(&m).with_double_support_load(mode);
                let mut mm = DofMatrix::zeros(ACTUATED_COUNT);
                cm.blended(&q, &qd, w, &mut mm, load);
            }
            assert_eq!(out[0], out[1], "w = {w}");
        }
    }

    fn constrained_load(
        m: &RobotModel,
        prior: f64,
        q: &Actuated,
        qd: &Actuated,
        w: f64,
        v: &Actuated,
    ) -> (DofMatrix, Actuated) {
        let weight = m.total_mass_kg * m.gravity();
        let ground = [w * weight, (1.0 - w) * weight];
        let mut cm = ControlModel::new(m)
            .with_double_support_load(DoubleSupportLoad::Constrained)
            .with_chain_prior(prior);
        let scale = cm.inverse_torque_limits(2.0);
        let (mut mm, mut load) = (DofMatrix::zeros(ACTUATED_COUNT), [0.0; ACTUATED_COUNT]);
        cm.constrained(q, qd, w, v, &scale, ground, &mut mm, &mut load);
        (mm, load)
    }

    #[test]
    fn the_chain_wrench_columns_agree_with_the_distributed_push() {
        // The closed chain's J^T of a unit upward force at the free ankle, built from its six
        // unit wrenches, is Appendix D.2.1's push of 1 N (two constructions of one J^T F).
        let m = RobotModel::thesis();
        let mut rng = Lcg(41);
        for _ in 0..5 {
            let q = random_posture(&m, &mut rng);
            let mut cm = ControlModel::new(&m);
            for side in 0..2 {
                let dm = if side == 0 { &cm.right } else { &cm.left };
                let n = dm.dof();
                let (mut ms, mut bias) = (DofMatrix::zeros(n), [0.0; MAX_DOF]);
                dm.mass_and_bias(
                    &DMat3::IDENTITY,
                    &toes_flat(&to_joints(&q)),
                    &[0.0; MAX_DOF][..n],
                    &mut cm.data,
                    &mut ms,
                    &mut bias[..n],
                );
                let foot = cm.free_foot[side];
                let jt = free_foot_wrench_columns(dm, &cm.data, foot, &cm.coord[side]);
                let (axes, _) = dm.body_placement(&cm.data, foot);
                let up = axes.transpose() * DVec3::Z;
                let mut push = [0.0; MAX_DOF];
                free_foot_push(dm, &cm.data, foot, 1.0, &mut push[..n]);
                for a in 0..ACTUATED_COUNT {
                    let from_columns = jt[a][0] * up.x + jt[a][1] * up.y + jt[a][2] * up.z;
                    let direct = push[cm.coord[side][a]];
                    assert!(
                        (from_columns - direct).abs() < 1e-12 * (1.0 + direct.abs()),
                        "side {side}, joint {}: {from_columns} vs {direct}",
                        ACTUATED[a] + 1
                    );
                }
            }
        }
    }

    #[test]
    fn a_strong_prior_closes_the_chain_at_the_distributed_load() {
        // With the pull towards the prior far above the torques' own weight, and Appendix
        // D.2.1's shares as the prior, the load is the distributed one.
        let m = RobotModel::thesis();
        let mut rng = Lcg(43);
        let zero = [0.0; ACTUATED_COUNT];
        for _ in 0..3 {
            let q = random_posture(&m, &mut rng);
            let w = rng.range(0.1, 0.9);
            let (_, chain) = constrained_load(&m, 1e6, &q, &zero, w, &zero);
            let mut cm =
                ControlModel::new(&m).with_double_support_load(DoubleSupportLoad::Distributed);
            let (mut mm, mut distributed) = (DofMatrix::zeros(ACTUATED_COUNT), zero);
            cm.blended(&q, &zero, w, &mut mm, &mut distributed);
            let largest = distributed.iter().fold(0.0f64, |s, t| s.max(t.abs()));
            for a in 0..ACTUATED_COUNT {
                assert!(
                    (chain[a] - distributed[a]).abs() < 1e-3 * largest,
                    "w {w:.2}, joint {}: {} vs {} Nm",
                    ACTUATED[a] + 1,
                    chain[a],
                    distributed[a]
                );
            }
        }
    }

    #[test]
    fn the_closed_chain_asks_the_drives_least() {
        // Without the prior the ground wrench minimises |S tau|: Eq. (6.10) as printed (no
        // wrench on the free foot) asks the drives at least as much, and so does every wrench
        // near the chosen one.
        let m = RobotModel::thesis();
        let mut rng = Lcg(47);
        let zero = [0.0; ACTUATED_COUNT];
        for _ in 0..4 {
            let q = random_posture(&m, &mut rng);
            let qd: Actuated = core::array::from_fn(|_| rng.range(-0.2, 0.2));
            let v: Actuated = core::array::from_fn(|_| rng.range(-2.0, 2.0));
            for (side, w) in [(0usize, 1.0), (1usize, 0.0)] {
                let (mm, chain) = constrained_load(&m, 0.0, &q, &qd, w, &v);
                let mut cm = ControlModel::new(&m);
                let scale = cm.inverse_torque_limits(2.0);
                let cost = |load: &Actuated| -> f64 {
                    (0..ACTUATED_COUNT)
                        .map(|a| {
                            let inertial: f64 =
                                (0..ACTUATED_COUNT).map(|b| mm.a[a][b] * v[b]).sum();
                            let t = scale[a] * (inertial + load[a]);
                            t * t
                        })
                        .sum()
                };
                let (mut m2, mut printed) = (DofMatrix::zeros(ACTUATED_COUNT), zero);
                cm.blended(&q, &qd, w, &mut m2, &mut printed);
                let best = cost(&chain);
                assert!(best < cost(&printed), "w {w}: {best} vs {}", cost(&printed));
                // The free foot's J^T at this posture (blended left the model's data there).
                let dm = if side == 0 { &cm.right } else { &cm.left };
                let jt =
                    free_foot_wrench_columns(dm, &cm.data, cm.free_foot[side], &cm.coord[side]);
                for _ in 0..20 {
                    let d: [f64; WRENCH] = core::array::from_fn(|k| {
                        rng.range(-1.0, 1.0) * if k < 3 { 20.0 } else { 2.0 }
                    });
                    let moved: Actuated = core::array::from_fn(|a| {
                        chain[a] - (0..WRENCH).map(|k| jt[a][k] * d[k]).sum::<f64>()
                    });
                    assert!(cost(&moved) >= best * (1.0 - 1e-9), "w {w}, {d:?}");
                }
            }
        }
    }

    #[test]
    fn the_best_wrench_the_contact_can_take_beats_every_other_it_can() {
        let m = RobotModel::thesis();
        let sole = SoleBounds::of(&m, 1);
        let mut rng = Lcg(7);
        let cost = |a: &DofMatrix, b: &[f64; WRENCH], x: &[f64; WRENCH]| -> f64 {
            (0..WRENCH)
                .map(|r| x[r] * (0.5 * (0..WRENCH).map(|k| a.a[r][k] * x[k]).sum::<f64>() - b[r]))
                .sum()
        };
        let (mut limited, mut apex) = (0, 0);
        for _ in 0..300 {
            // A random positive definite A = L L^T + I/10 and the b whose unconstrained
            // optimum is a random wrench of hundreds of newtons and tens of newton metres.
            let l: [[f64; WRENCH]; WRENCH] =
                core::array::from_fn(|_| core::array::from_fn(|_| rng.range(-1.0, 1.0)));
            let mut a = DofMatrix::zeros(WRENCH);
            for r in 0..WRENCH {
                for c in 0..WRENCH {
                    a.a[r][c] = (0..WRENCH).map(|k| l[r][k] * l[c][k]).sum::<f64>()
                        + if r == c { 0.1 } else { 0.0 };
                }
            }
            let want: [f64; WRENCH] =
                core::array::from_fn(|k| rng.range(-1.0, 1.0) * if k < 3 { 300.0 } else { 40.0 });
            let b: [f64; WRENCH] =
                core::array::from_fn(|r| (0..WRENCH).map(|k| a.a[r][k] * want[k]).sum());
            let x = sole.best_wrench(&a, &b);
            assert!(sole.allows(&x, 1e-9), "not a contact wrench: {x:?}");
            if sole.allows(&want, 0.0) {
                // The unconstrained optimum is one the contact can take: it is the answer.
                for k in 0..WRENCH {
                    assert!(
                        (x[k] - want[k]).abs() < 1e-6 * (1.0 + want[k].abs()),
                        "{x:?} {want:?}"
                    );
                }
                continue;
            }
            limited += 1;
            if x[2] < 1e-9 {
                apex += 1;
            }
            // No contact wrench nearby, nor none at all, costs less.
            let best = cost(&a, &b, &x);
            let tolerance = 1e-9 * (1.0 + cost(&a, &b, &want).abs());
            assert!(best <= tolerance, "worse than no wrench: {best}");
            for _ in 0..400 {
                let y: [f64; WRENCH] = core::array::from_fn(|k| {
                    x[k] + rng.range(-1.0, 1.0) * if k < 3 { 5.0 } else { 0.5 }
                });
                if sole.allows(&y, 0.0) {
                    assert!(cost(&a, &b, &y) >= best - tolerance, "{y:?} beats {x:?}");
                }
            }
        }
        assert!(
            limited > 100 && apex > 0,
            "{limited} cases met a limit, {apex} at no push"
        );
    }

    #[test]
    fn the_sole_takes_pushes_with_their_centre_of_pressure_on_it() {
        let m = RobotModel::thesis();
        let sole = SoleBounds::of(&m, 1);
        // The sole runs from the heel 0.102 m behind the ankle to the toe 0.178 m ahead
        // (Appendix D's outline about the zero posture's joints), 0.12 m wide.
        assert!((sole.front - 0.178).abs() < 1e-9 && (sole.back + 0.102).abs() < 1e-9);
        // A pull is not a contact, and no push carries no moment.
        assert!(!sole.allows(&[0.0, 0.0, -10.0, 0.0, 0.0, 0.0], 0.0));
        assert!(!sole.allows(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], 0.0));
        // 100 N with its centre of pressure 3 cm to the side and 5 cm ahead, 10 N of side
        // force and 2 Nm of turning moment: on the sole, within friction.
        assert!(sole.allows(&[10.0, 2.0, 100.0, 3.0, -5.0, 2.0], 0.0));
        // Each limit on its own: 7 cm to the side, 18 cm ahead, 11 cm behind, 51 N sideways
        // (mu 0.5), 3.1 Nm of turning (mu times the 6 cm half width).
        for off in [
            [0.0, 0.0, 100.0, 7.0, 0.0, 0.0],
            [0.0, 0.0, 100.0, 0.0, -18.0, 0.0],
            [0.0, 0.0, 100.0, 0.0, 11.0, 0.0],
            [0.0, -51.0, 100.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 100.0, 0.0, 0.0, 3.1],
        ] {
            assert!(!sole.allows(&off, 0.0), "{off:?}");
        }
    }
}
