//! One reading of every sensor of AAU-BOT1 (Section 3.2): plain data below the plant's sensor
//! models, the simulated devices and the controller, so that the controller never imports the
//! plant and the devices never import the sensor models.

use crate::kinematics::Wrench;
use crate::math::Vec6;
use crate::model::NUM_JOINTS;
use glam::DVec3;

/// One reading of every sensor.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SensorReadings {
    /// Time [s].
    pub time_s: f64,
    /// Motor position per joint [qc] (0 for the passive toes).
    pub encoder_qc: [i32; NUM_JOINTS],
    /// Motor speed per joint [rpm], as the EPOS reports it (integer).
    pub motor_rpm: [i32; NUM_JOINTS],
    /// Potentiometer A/D counts per joint (512 at 0 rad).
    pub potentiometer: [u16; NUM_JOINTS],
    /// True wrench at each FTS centre in its foot's frame: right, left.
    pub fts_wrench: [Wrench; 2],
    /// Raw strain signals of each FTS [um/m], V = C^-1 F + V_0 + noise.
    pub fts_strain: [Vec6; 2],
    /// Torso roll, pitch, yaw [deg] (Z-Y-X Euler angles of the torso frame).
    pub imu_euler_deg: [f64; 3],
    /// Torso rate of turn in its frame [rad/s].
    pub imu_rate: DVec3,
    /// Specific force in the torso frame [m/s^2] (+g up when at rest).
    pub imu_specific_force: DVec3,
}
