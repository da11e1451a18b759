//! The robot's link tree and its rootings (Section 5.2, Tables 5.2-5.3): which joint joins
//! which links, walked from a chosen root link. The model owns its topology (as Pinocchio's
//! `Model` holds `parents`); [`crate::kinematics`] walks it.

use super::{LINK_LEFT_TOE, LINK_PELVIS, LINK_RIGHT_TOE, NUM_JOINTS, NUM_LINKS, RobotModel};
use crate::math::Axis;
use alloc::vec::Vec;
use glam::DVec3;

/// Which link is the root of a kinematic tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Root {
    /// SSP-R: the right toe is fixed, origin at the right toe joint (Table 5.2).
    RightFoot = 0,
    /// SSP-L: the left toe is fixed, origin at the left toe joint (Table 5.3).
    LeftFoot = 1,
    /// The simulation model's root: the pelvis, origin at its centre (Section 5.3.4).
    Pelvis = 2,
}

impl Root {
    /// Root link index (0-based).
    pub fn link(self) -> usize {
        match self {
            Root::RightFoot => LINK_RIGHT_TOE,
            Root::LeftFoot => LINK_LEFT_TOE,
            Root::Pelvis => LINK_PELVIS,
        }
    }
}

/// One joint of a tree, in the order the tree visits them (parents first).
#[derive(Clone, Copy, Debug)]
pub struct TreeStep {
    /// Joint index (0-based).
    pub joint: usize,
    /// Link already placed.
    pub parent: usize,
    /// Link this step places.
    pub child: usize,
    /// +1 when the tree walks the joint in its SSP-R direction, -1 when reversed.
    pub sign: f64,
    /// The joint axis (in the parent frame, at the zero pose all frames are aligned).
    pub axis: Axis,
    /// Joint origin relative to the parent link's anchor, parent frame [m].
    pub joint_in_parent: DVec3,
    /// Child link's anchor relative to the joint origin, child frame [m].
    pub child_anchor_from_joint: DVec3,
}

/// A rooting of the robot's link tree: the order and offsets of every joint.
#[derive(Clone, Debug, Default)]
pub struct KinematicTree {
    /// Root link index.
    pub root_link: usize,
    /// Joints, parents before children.
    pub steps: Vec<TreeStep>,
}

impl KinematicTree {
    /// Builds the tree with `root` as the fixed link, by a breadth-first walk over the joints.
    pub fn build(model: &RobotModel, root: Root) -> Self {
        let root_link = root.link();
        let mut placed = [false; NUM_LINKS];
        placed[root_link] = true;
        let mut steps = Vec::with_capacity(NUM_JOINTS);
        let mut used = [false; NUM_JOINTS];
        while steps.len() < NUM_JOINTS {
            let before = steps.len();
            for j in 0..NUM_JOINTS {
                if used[j] {
                    continue;
                }
                let (p, c) = (model.joint_parent[j], model.joint_child[j]);
                let (parent, child, sign) = if placed[p] {
                    (p, c, 1.0)
                } else if placed[c] {
                    (c, p, -1.0)
                } else {
                    continue;
                };
                let jz = model.joint_zero_m[j];
                steps.push(TreeStep {
                    joint: j,
                    parent,
                    child,
                    sign,
                    axis: model.joint_axis[j],
                    joint_in_parent: jz - model.link_anchor_zero_m[parent],
                    child_anchor_from_joint: model.link_anchor_zero_m[child] - jz,
                });
                used[j] = true;
                placed[child] = true;
            }
            // RobotModel::new validated a connected tree, so every pass places a joint.
            assert!(steps.len() > before, "link graph is not connected");
        }
        Self { root_link, steps }
    }
}
