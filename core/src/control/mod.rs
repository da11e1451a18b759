//! The control system of Chapter 6: posture control by computed torque and LQR (Section 6.3),
//! the balance controller (6.4), the phase and ZMP estimators (6.5, 6.2), motor saturation
//! (6.6), and the independent-joint alternative of Appendix E; [`controller`] puts them
//! together as the controller block of Figure 6.1.

pub mod balance;
pub mod controller;
pub mod feedforward;
pub mod independent;
pub mod ken;
pub mod lqr;
pub mod phase;
pub mod posture;
pub mod sampled;
pub mod stabilizer;
pub mod stepping;
pub mod zmp;

pub use controller::{ControlStep, Controller, ControllerKind, LastSample, ThesisController};

use crate::estimator::robot::FilterSettings;
use alloc::format;
use alloc::string::String;
use balance::BalanceSettings;
use core::sync::atomic::{AtomicUsize, Ordering};
use independent::IndependentSettings;
use phase::PhaseSettings;
use posture::PostureSettings;
use stabilizer::StabilizerSettings;
use stepping::SteppingSettings;

/// Every tunable of the controller as one serialisable value: what the page's control panel,
/// presets and `aaubot run --set control/...` edit.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlParams {
    /// Posture controller (Section 6.3).
    pub posture: PostureSettings,
    /// Balance controller (Section 6.4).
    pub balance: BalanceSettings,
    /// Estimator (Section 8.3; `dt_s` follows the control rate).
    pub filter: FilterSettings,
    /// Phase estimator and the defective left FTS flag.
    pub phase: PhaseSettings,
    /// Appendix E controller.
    pub independent: IndependentSettings,
    /// The dynamic walk's DCM stabiliser (issue 21; acts on a dynamic walk only).
    pub stabilizer: StabilizerSettings,
    /// The dynamic walk's step adjustment (ours; acts on a dynamic walk with the stabiliser).
    pub stepping: SteppingSettings,
}

impl ControlParams {
    /// Checks every value's domain, each settings type by its own `validate`; the error names
    /// the field as `group.field` (the key under `control/`).
    pub fn validate(&self) -> Result<(), String> {
        VALIDATIONS.fetch_add(1, Ordering::Relaxed);
        let within = |group: &str, r: Result<(), String>| r.map_err(|e| format!("{group}.{e}"));
        within("posture", self.posture.validate())?;
        within("balance", self.balance.validate())?;
        within("filter", self.filter.validate())?;
        within("phase", self.phase.validate())?;
        within("independent", self.independent.validate())?;
        within("stabilizer", self.stabilizer.validate())?;
        within("stepping", self.stepping.validate())
    }
}

/// Validations of control parameters in this process (see [`validations`]).
static VALIDATIONS: AtomicUsize = AtomicUsize::new(0);

/// How many times this process has run [`ControlParams::validate`]: the count behind the test
/// that a slider change is validated once.
pub fn validations() -> usize {
    VALIDATIONS.load(Ordering::Relaxed)
}
