//! Codecs of AAU-BOT1's device frames (Chapters 3-4): CAN frames and CANopen to the Maxon EPOS
//! drives, the Lorenz strain-gauge amplifiers of the force-torque sensors, and the Xsens
//! MTi. No allocation in any decode path, no panic on any
//! input: every decoder takes arbitrary bytes and returns typed errors.

pub mod busload;
pub mod can;
pub mod canopen;
pub mod lorenz;
pub mod xsens;
