//! The closed loop and the system tests of Chapter 9: the plant with its sensors, the link to
//! the controller (direct, in the devices' units, or through frames), the controller of
//! [`crate::control`], telemetry and the run's report.
//!
//! Each scenario is one gait cycle (30 s, two steps) from double support with the GCoM over
//! the right foot; its perturbation changes the plant only, the controller and the filter keep
//! the nominal model, as in the thesis.

pub mod closed_loop;
pub mod foot_roll;
pub mod gait_events;
pub mod link;
pub mod report;
pub mod scenarios;
pub mod settings;
pub mod telemetry;

pub use crate::control::{ControlParams, ControllerKind, LastSample};
pub use closed_loop::{ClosedLoop, LoopError, closed_loops_built};
pub use link::{FrameIo, Link};
pub use report::{
    BusReport, CurrentDuty, PhaseSeconds, Report, RunRecord, StepResponse, phase_code, state_hash,
    step_response, telemetry_column_names, telemetry_columns, telemetry_csv,
};
pub use scenarios::{
    CONTROL_TESTS, DYNAMIC_PUSH_STEP, MassPlacement, PelvisPush, Perturbation, PushPhase,
    SCENARIOS, ScenarioSpec, Task, all_scenarios, perturbed_model, scenario,
};
pub use settings::LoopSettings;
pub use telemetry::Telemetry;
