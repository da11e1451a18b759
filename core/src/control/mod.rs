//! The control system of Chapter 6: posture control by computed torque and LQR (Section 6.3),
//! the balance controller (6.4), the phase and ZMP estimators (6.5, 6.2), motor saturation
//! (6.6), and the independent-joint alternative of Appendix E.

pub mod balance;
pub mod independent;
pub mod lqr;
pub mod phase;
pub mod posture;
