//! # aaubot-core
//!
//! The computing core of the AAU-BOT1 simulator: the robot's parameters (the thesis's tables),
//! forward kinematics, centre of mass, ZMP, support area and stability margin, and Pieper's
//! closed-form inverse kinematics.
//!
//! The crate is `#![no_std]` with `alloc`; every transcendental function goes through `libm` so
//! native, wasm and bare-metal builds give bit-identical numbers. Units are SI (m, kg, s, rad, N).
//!
//! Layout, one module per block of the thesis (Figure 5.1):
//! - [`model`]: parameters (Tables 3.1, 3.2, 5.1, 5.4-5.6, 7.2, A.5/A.6, App. C) and the validated,
//!   immutable [`model::RobotModel`] built from them.
//! - [`kinematics`]: forward kinematics over the SSP-R, SSP-L and pelvis-rooted trees (Eq. 5.2-5.7),
//!   CoM (2.1), GCoM (2.2), ZMP (2.8-2.9), CoP (2.3, 3.4-3.5).
//! - [`support`]: support area as a convex hull, signed distances, stability margin and the double
//!   support weight factor (6.15 / D.9).
//! - [`ik`]: Pieper's closed-form inverse kinematics (Eq. 5.40-5.58).
//! - [`trajectory`]: the static gait of Chapter 7: keyframes, splines, validity, search.
//!
//! ```
//! use aaubot_core::kinematics::{center_of_mass, forward_kinematics, KinematicsData, Root};
//! use aaubot_core::math::Pose;
//! use aaubot_core::model::RobotModel;
//!
//! let model = RobotModel::thesis();
//! assert!((model.total_mass_kg - 64.2).abs() < 1e-9); // Section 5.3.1
//! let mut q = [0.0; 19];
//! q[3] = -0.3; // right knee flexed (negative on the right, Table 7.2)
//! let mut data = KinematicsData::default();
//! forward_kinematics(&model, model.tree(Root::RightFoot), &Pose::IDENTITY, &q, &mut data);
//! let com = center_of_mass(&model, &data);
//! assert!(com.z > 0.6 && com.z < 0.75);
//! ```
#![no_std]
#![warn(missing_docs)]

extern crate alloc;
#[cfg(feature = "std")]
extern crate std;

pub mod config;
pub mod control;
pub mod dynamics;
pub mod estimator;
pub mod fts;
pub mod host;
pub mod identify;
pub mod ik;

pub mod io;
pub mod kinematics;
pub mod limits;
pub mod math;
pub mod model;
pub mod operator;
pub mod plant;
pub mod readings;
pub mod rig;
pub mod scene;
pub mod sim;
pub mod support;
pub mod trajectory;

pub use glam::{DMat3, DVec3};

/// A small deterministic generator for the unit tests (no dependency, same numbers everywhere).
#[cfg(test)]
pub(crate) mod test_rng {
    /// Linear congruential generator (Knuth's MMIX constants).
    pub struct Lcg(pub u64);

    impl Lcg {
        /// Uniform in [0, 1).
        pub fn next_f64(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }

        /// Uniform in [lo, hi).
        pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next_f64()
        }
    }
}
