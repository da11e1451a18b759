//! # aaubot-core
//!
//! The computing core of the AAU-BOT1 simulator: the robot's parameters (the thesis's tables),
//! forward kinematics, centre of mass, ZMP, support area and stability margin, and Pieper's
//! closed-form inverse kinematics.
//!
//! The crate is `#![no_std]` with `alloc`; every transcendental function goes through `libm` so
//! native, wasm and bare-metal builds give bit-identical numbers. Units are SI (m, kg, s, rad, N).
//!
//! Layout, one module per block of the thesis, in its order (a map with the closed loop's data
//! walk is `docs/architecture.md`; equation -> file is `docs/equations.md`):
//! - Chapter 2, walking: [`support`] (support area as a convex hull, stability margin, the
//!   double-support weight 6.15 / D.9); [`kinematics`]' CoM (2.1), GCoM (2.2), ZMP (2.8-2.9),
//!   CoP (2.3, 3.4-3.5).
//! - Chapter 3, the robot: [`model`] (Tables 3.1, 3.2, 5.1, 5.4-5.6, 7.2, A.5/A.6, App. C; the
//!   validated, immutable [`model::RobotModel`] and its link tree); [`readings`] (one reading of
//!   every sensor, Section 3.2); [`fts`] (force-torque sensor calibration, 3.2.2 and Appendix A).
//! - Chapter 4, the electronics: [`io`] (codecs of the CAN, Lorenz and Xsens frames); [`rig`]
//!   (the simulated buses, EPOS drives and serial lines, Appendix B); [`host`] (the on-board
//!   computer's CAN side); [`operator`] (the operator program of Section 4.4).
//! - Chapter 5, the model: [`math`] (rotations 5.2-5.4, 6x6 algebra); [`kinematics`] (forward
//!   kinematics over the SSP-R, SSP-L and pelvis-rooted trees, 5.2-5.7); [`dynamics`] (rigid-body
//!   dynamics, gears, friction and the control model, 5.3); [`plant`] (the simulated robot with
//!   ground contact and its sensors); [`ik`] (Pieper's closed-form IK, 5.40-5.58).
//! - Chapter 6, control: [`control`] (computed torque + LQR, balance, phase and ZMP estimation,
//!   saturation, Appendix E; the controller block as [`control::Controller`]).
//! - Chapter 7, the static gait: [`trajectory`] (keyframes, splines, validity, searches A-C).
//! - Chapter 8, estimation: [`estimator`] (the unscented Kalman filter and its robot models).
//! - Chapter 9, system tests: [`sim`] (the closed loop, its link, telemetry, report and the
//!   scenarios as data).
//! - Appendix C: [`identify`] (friction estimation).
//! - The workbench: [`scene`] (what the renderer draws), [`config`] (one configuration for every
//!   front, and the scene sources), [`limits`] (the bounds on every input).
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

// Chapter 2
pub mod support;

// Chapter 3
pub mod model;

pub mod readings;

pub mod fts;

// Chapter 4
pub mod io;

pub mod rig;

pub mod host;

pub mod operator;

// Chapter 5
pub mod math;

pub mod kinematics;

pub mod dynamics;

pub mod plant;

pub mod ik;

// Chapter 6
pub mod control;

// Chapter 7
pub mod trajectory;

// Chapter 8
pub mod estimator;

// Chapter 9
pub mod sim;

// Appendix C
pub mod identify;

// The workbench
pub mod scene;

pub mod config;

pub mod limits;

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
