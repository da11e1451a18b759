//! Visual geometry: what the robot looks like, separate from its inertia boxes (as MuJoCo keeps
//! visual geoms apart from the inertia that the dynamics uses).
//!
//! Every shape is laid out in the zero pose (SSP-R frame, Figure 5.2) from the model's joint
//! origins and sole outline, so the limbs run along the bones (Eq. 5.5-5.7) and the soles cover
//! the contact outline (Section 5.3.3); each shape is carried by one link and moves with it.
//! The thesis gives no visual dimensions (only the link table and Figure 2.1's photograph): the
//! radii and the torso and head sizes below are a 1.8 m adult's proportions, chosen so the figure
//! reads as the robot, and they are display-only parameters ([`VisualDims`]): nothing in the
//! dynamics, contact or control reads them.

use crate::kinematics::KinematicsData;
use crate::model::RobotModel;
use alloc::vec::Vec;
use glam::{DMat3, DVec3};

/// Which side of the robot a link belongs to; it picks the colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// Right leg and arm (green in Figure 2.5).
    Right,
    /// Left leg and arm.
    Left,
    /// Pelvis, waist and torso.
    Trunk,
}

impl Part {
    /// The part of link `k`, from its name's `right_` / `left_` prefix in the link table.
    pub fn of_link(model: &RobotModel, k: usize) -> Part {
        let name = model.params().links[k].name.as_str();
        if name.starts_with("right") {
            Part::Right
        } else if name.starts_with("left") {
            Part::Left
        } else {
            Part::Trunk
        }
    }

    /// Linear RGB colour in [0, 1].
    pub fn rgb(self) -> [f32; 3] {
        match self {
            Part::Right => [0.20, 0.62, 0.25],
            Part::Left => [0.22, 0.40, 0.78],
            Part::Trunk => [0.62, 0.62, 0.64],
        }
    }
}

/// One visual shape, in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShapeKind {
    /// A capsule: the segment from `a_m` to `b_m` swept by a sphere of `radius_m`.
    Capsule {
        /// One end of the axis [m].
        a_m: DVec3,
        /// The other end [m].
        b_m: DVec3,
        /// Radius [m].
        radius_m: f64,
    },
    /// An ellipsoid with semi-axes `radii_m` along the columns of `rotation`.
    Ellipsoid {
        /// Centre [m].
        center_m: DVec3,
        /// Orientation (the carrying link's frame).
        rotation: DMat3,
        /// Semi-axes [m].
        radii_m: DVec3,
    },
    /// A box (the soles), half sizes `half_extent_m` along the columns of `rotation`.
    Slab {
        /// Centre [m].
        center_m: DVec3,
        /// Orientation (the carrying link's frame).
        rotation: DMat3,
        /// Half sizes [m].
        half_extent_m: DVec3,
    },
}

/// A visual shape and the link that carries it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shape {
    /// Carrying link (0-based, thesis order).
    pub link: usize,
    /// Geometry in the world.
    pub kind: ShapeKind,
    /// Side, for the colour.
    pub part: Part,
}

impl ShapeKind {
    /// Axis-aligned bounds (min, max) [m].
    pub fn bounds(&self) -> (DVec3, DVec3) {
        match *self {
            ShapeKind::Capsule { a_m, b_m, radius_m } => (
                a_m.min(b_m) - DVec3::splat(radius_m),
                a_m.max(b_m) + DVec3::splat(radius_m),
            ),
            ShapeKind::Ellipsoid {
                center_m,
                rotation,
                radii_m,
            } => {
                // The ellipsoid's extent along world axis i: |R_i . diag(r)| (row norm).
                let m = rotation * DMat3::from_diagonal(radii_m);
                let t = m.transpose();
                let e = DVec3::new(t.x_axis.length(), t.y_axis.length(), t.z_axis.length());
                (center_m - e, center_m + e)
            }
            ShapeKind::Slab {
                center_m,
                rotation,
                half_extent_m,
            } => {
                // Half extents of the turned box along the world axes: |R| h.
                let r = rotation;
                let abs = DMat3::from_cols(r.x_axis.abs(), r.y_axis.abs(), r.z_axis.abs());
                let e = abs * half_extent_m;
                (center_m - e, center_m + e)
            }
        }
    }
}

/// Display sizes of the visual geometry [m] (our choice: a 1.8 m adult's proportions; the
/// thesis has no visual dimensions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VisualDims {
    /// Thigh radius.
    pub thigh_radius_m: f64,
    /// Shin radius.
    pub shin_radius_m: f64,
    /// Hip bracket radius (between the hip yaw and hip pitch joints).
    pub hip_radius_m: f64,
    /// Sole thickness (heel to the toe joint).
    pub sole_thickness_m: f64,
    /// Instep radius (from the ankle to the ball of the foot).
    pub instep_radius_m: f64,
    /// Pelvis radius (a capsule between the hip yaw joints).
    pub pelvis_radius_m: f64,
    /// Waist radius (from the pelvis to the waist joints).
    pub waist_radius_m: f64,
    /// Torso semi-axes: depth (x), half width (y), half height (z).
    pub torso_radii_m: DVec3,
    /// Torso centre above the waist roll joint.
    pub torso_center_above_waist_m: f64,
    /// Shoulder girdle radius (a capsule between the arm joints).
    pub shoulder_radius_m: f64,
    /// Neck radius.
    pub neck_radius_m: f64,
    /// Head radius.
    pub head_radius_m: f64,
    /// Head centre above the shoulder joints.
    pub head_above_shoulders_m: f64,
    /// Arm radius.
    pub arm_radius_m: f64,
    /// Upper arm length, shoulder joint to elbow (straight down at zero arm angle).
    pub upper_arm_length_m: f64,
    /// Forearm length, elbow to wrist.
    pub forearm_length_m: f64,
    /// Elbow bend, forward from straight [rad]: the arm link's CoM (Table 5.4) lies 0.10 m
    /// ahead of the shoulder joint, so the arm is not a straight rod hanging down.
    pub elbow_bend_rad: f64,
    /// Hand radius.
    pub hand_radius_m: f64,
}

impl Default for VisualDims {
    fn default() -> Self {
        Self {
            thigh_radius_m: 0.065,
            shin_radius_m: 0.05,
            hip_radius_m: 0.06,
            sole_thickness_m: 0.035,
            instep_radius_m: 0.035,
            pelvis_radius_m: 0.085,
            waist_radius_m: 0.075,
            torso_radii_m: DVec3::new(0.12, 0.19, 0.25),
            torso_center_above_waist_m: 0.24,
            shoulder_radius_m: 0.055,
            neck_radius_m: 0.05,
            head_radius_m: 0.11,
            head_above_shoulders_m: 0.26,
            arm_radius_m: 0.042,
            upper_arm_length_m: 0.28,
            forearm_length_m: 0.25,
            elbow_bend_rad: 0.7,
            hand_radius_m: 0.05,
        }
    }
}

/// Link and joint indices (0-based, Table 7.2 order) of one leg.
struct Leg {
    part: Part,
    toe_link: usize,
    foot_link: usize,
    shin_link: usize,
    thigh_link: usize,
    bracket_link: usize,
    toe_joint: usize,
    ankle_joint: usize,
    knee_joint: usize,
    hip_pitch_joint: usize,
    hip_yaw_joint: usize,
}

const RIGHT_LEG: Leg = Leg {
    part: Part::Right,
    toe_link: 0,
    foot_link: 1,
    shin_link: 3,
    thigh_link: 4,
    bracket_link: 6,
    toe_joint: 0,
    ankle_joint: 2,
    knee_joint: 3,
    hip_pitch_joint: 4,
    hip_yaw_joint: 6,
};

const LEFT_LEG: Leg = Leg {
    part: Part::Left,
    toe_link: 14,
    foot_link: 13,
    shin_link: 11,
    thigh_link: 10,
    bracket_link: 8,
    toe_joint: 13,
    ankle_joint: 11,
    knee_joint: 10,
    hip_pitch_joint: 9,
    hip_yaw_joint: 7,
};

const PELVIS_LINK: usize = crate::model::LINK_PELVIS;
const WAIST_LINK: usize = 15;
const TORSO_LINK: usize = crate::model::LINK_TORSO;
const WAIST_ROLL_JOINT: usize = 16;
/// (arm link, shoulder joint, part) of each arm.
const ARMS: [(usize, usize, Part); 2] = [(18, 17, Part::Right), (19, 18, Part::Left)];

/// Builds shapes from zero-pose coordinates, each placed with its link's pose in `kin`.
struct Placer<'a> {
    model: &'a RobotModel,
    kin: &'a KinematicsData,
    out: Vec<Shape>,
}

impl Placer<'_> {
    fn joint(&self, j: usize) -> DVec3 {
        self.model.joint_zero_m[j]
    }

    fn capsule(&mut self, link: usize, part: Part, a: DVec3, b: DVec3, radius_m: f64) {
        let (a_m, b_m) = (
            self.kin.point_on_link(self.model, link, a),
            self.kin.point_on_link(self.model, link, b),
        );
        self.out.push(Shape {
            link,
            kind: ShapeKind::Capsule { a_m, b_m, radius_m },
            part,
        });
    }

    fn ellipsoid(&mut self, link: usize, part: Part, center: DVec3, radii_m: DVec3) {
        self.out.push(Shape {
            link,
            kind: ShapeKind::Ellipsoid {
                center_m: self.kin.point_on_link(self.model, link, center),
                rotation: self.kin.link_rotation[link],
                radii_m,
            },
            part,
        });
    }

    /// A box spanning the zero-pose corners `lo`..`hi` (axis-aligned in the zero pose).
    fn slab(&mut self, link: usize, part: Part, lo: DVec3, hi: DVec3) {
        self.out.push(Shape {
            link,
            kind: ShapeKind::Slab {
                center_m: self.kin.point_on_link(self.model, link, 0.5 * (lo + hi)),
                rotation: self.kin.link_rotation[link],
                half_extent_m: 0.5 * (hi - lo),
            },
            part,
        });
    }

    /// Thigh, shin, hip bracket, instep, and the sole in two slabs split at the toe joint (the
    /// sole outline's heel tip to the toe front, its full width).
    fn leg(&mut self, leg: &Leg, d: &VisualDims) {
        let f = &self.model.params().foot;
        let toe = self.joint(leg.toe_joint);
        let ankle = self.joint(leg.ankle_joint);
        let knee = self.joint(leg.knee_joint);
        let hip = self.joint(leg.hip_pitch_joint);
        let hip_yaw = self.joint(leg.hip_yaw_joint);
        let p = leg.part;
        self.capsule(leg.thigh_link, p, knee, hip, d.thigh_radius_m);
        self.capsule(leg.shin_link, p, ankle, knee, d.shin_radius_m);
        self.capsule(leg.bracket_link, p, hip, hip_yaw, d.hip_radius_m);
        let sole = toe.z + f.sole_z_m;
        let heel_tip = toe.x + f.heel_centre_x_m - f.half_width_m;
        let w = f.half_width_m;
        self.slab(
            leg.foot_link,
            p,
            DVec3::new(heel_tip, toe.y - w, sole),
            DVec3::new(toe.x, toe.y + w, sole + d.sole_thickness_m),
        );
        self.slab(
            leg.toe_link,
            p,
            DVec3::new(toe.x, toe.y - w, sole),
            DVec3::new(
                toe.x + f.toe_front_x_m,
                toe.y + w,
                sole + 0.7 * d.sole_thickness_m,
            ),
        );
        let ball = DVec3::new(toe.x - d.instep_radius_m, toe.y, sole + d.sole_thickness_m);
        self.capsule(leg.foot_link, p, ankle, ball, d.instep_radius_m);
    }

    /// Pelvis, waist, torso, neck, head and arms.
    fn trunk(&mut self, d: &VisualDims) {
        let t = Part::Trunk;
        let (right_hip, left_hip) = (
            self.joint(RIGHT_LEG.hip_yaw_joint),
            self.joint(LEFT_LEG.hip_yaw_joint),
        );
        self.capsule(PELVIS_LINK, t, right_hip, left_hip, d.pelvis_radius_m);
        let waist = self.joint(WAIST_ROLL_JOINT);
        let pelvis_mid = 0.5 * (right_hip + left_hip);
        self.capsule(WAIST_LINK, t, pelvis_mid, waist, d.waist_radius_m);
        let torso = waist + DVec3::Z * d.torso_center_above_waist_m;
        self.ellipsoid(TORSO_LINK, t, torso, d.torso_radii_m);
        let (right_shoulder, left_shoulder) = (self.joint(ARMS[0].1), self.joint(ARMS[1].1));
        // The arm joints are 0.61 m apart: a shoulder girdle joins them to the chest.
        self.capsule(
            TORSO_LINK,
            t,
            right_shoulder,
            left_shoulder,
            d.shoulder_radius_m,
        );
        let shoulders = 0.5 * (right_shoulder + left_shoulder);
        let head = DVec3::new(torso.x, torso.y, shoulders.z + d.head_above_shoulders_m);
        let neck_base = DVec3::new(torso.x, torso.y, torso.z + 0.8 * d.torso_radii_m.z);
        self.capsule(TORSO_LINK, t, neck_base, head, d.neck_radius_m);
        self.ellipsoid(TORSO_LINK, t, head, DVec3::splat(d.head_radius_m));
        for (link, joint, part) in ARMS {
            let shoulder = self.joint(joint);
            let elbow = shoulder - DVec3::Z * d.upper_arm_length_m;
            let (s, c) = libm::sincos(d.elbow_bend_rad);
            let forearm = DVec3::new(s, 0.0, -c);
            let wrist = elbow + forearm * d.forearm_length_m;
            self.capsule(link, part, shoulder, elbow, d.arm_radius_m);
            self.capsule(link, part, elbow, wrist, d.arm_radius_m);
            let hand = wrist + forearm * d.hand_radius_m;
            self.ellipsoid(link, part, hand, DVec3::splat(d.hand_radius_m));
        }
    }
}

/// The visual shapes of the robot placed by `kin`.
pub fn visual_shapes(model: &RobotModel, kin: &KinematicsData, dims: &VisualDims) -> Vec<Shape> {
    let mut placer = Placer {
        model,
        kin,
        out: Vec::with_capacity(24),
    };
    placer.leg(&RIGHT_LEG, dims);
    placer.leg(&LEFT_LEG, dims);
    placer.trunk(dims);
    placer.out
}
