//! One control sample as the closed loop records it: what the controller decided and the
//! plant's true state at the end of the sample (for the report, the plots and the CSV).

use crate::control::ken::KenPhase;
use crate::control::phase::ZmpSource;
use crate::control::posture::CurrentDemand;
use crate::dynamics::control_model::Actuated;
use crate::trajectory::SupportPhase;

/// One control sample of telemetry.
#[derive(Clone, Debug, PartialEq)]
pub struct Telemetry {
    /// Time [s].
    pub time_s: f64,
    /// Reference angles with the balance corrections [rad].
    pub q_ref: Actuated,
    /// True joint angles (plant) [rad].
    pub q: Actuated,
    /// Estimated joint angles [rad].
    pub q_est: Actuated,
    /// True joint rates (plant) [rad/s].
    pub qd: Actuated,
    /// Estimated joint rates [rad/s].
    pub qd_est: Actuated,
    /// Commanded current per motor [A].
    pub current_a: Actuated,
    /// The unsaturated demand and its parts [A].
    pub demand: CurrentDemand,
    /// Balance corrections of theta_16, theta_17 [rad].
    pub compensation_rad: [f64; 2],
    /// Planned GCoM (x, y) [m].
    pub gcom_ref: [f64; 2],
    /// True GCoM of the plant (x, y) [m].
    pub gcom: [f64; 2],
    /// The balance point the controller used (x, y) [m].
    pub zmp_est: [f64; 2],
    /// Its source.
    pub zmp_source: ZmpSource,
    /// Estimated phase.
    pub phase: SupportPhase,
    /// Planned phase.
    pub phase_plan: SupportPhase,
    /// The Ken method's phase the sensors show (`control::ken`).
    pub ken_phase: KenPhase,
    /// Right model weight w.
    pub weight: f64,
    /// The filter's gear stiffness over the model's (`control/filter/imu_stiffness_time_s`).
    pub stiffness_scale: f64,
    /// Each foot's landing offset from its plan (right, left; x, y) [m]
    /// (`control/stepping`).
    pub step_offset_m: [[f64; 2]; 2],
    /// The dynamic walk's DCM error (x, y) [m] (`ControlStep::dcm_error_m`).
    pub dcm_error_m: [f64; 2],
    /// Vertical foot forces of the plant (right, left) [N].
    pub foot_force_n: [f64; 2],
    /// Their part on the heels (`PlantOutputs::heel_normal_n`) [N].
    pub heel_force_n: [f64; 2],
    /// Signed distance of the true GCoM to the true support polygon [m].
    pub margin_m: f64,
    /// Signed distance of the plant's ZMP (its feet's centre of pressure) to the same polygon
    /// [m]: 0 where a foot turns about an edge.
    pub zmp_margin_m: f64,
    /// Pelvis position in the world [m].
    pub pelvis_m: [f64; 3],
}
