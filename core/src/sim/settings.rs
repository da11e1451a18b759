//! Every setting of a closed-loop run: rate, gait, controller, plant numerics, sensor noise and
//! the link to the controller.

use crate::control::ControlParams;
use crate::plant::PlantSettings;
use crate::plant::sensors::SensorSettings;
use crate::rig::BusSettings;
use crate::trajectory::GaitParams;
use crate::trajectory::dynamic::DynamicParams;

/// Every setting of a closed-loop run.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopSettings {
    /// Control rate [Hz] (250; 400 and 500 on request).
    pub control_rate_hz: f64,
    /// The gait.
    pub gait: GaitParams,
    /// The dynamic walk (the `dynamic` scenario's; planned at the control rate, whatever its
    /// `rate_hz`).
    pub dynamic: DynamicParams,
    /// The controller's tunables.
    pub control: ControlParams,
    /// Plant.
    pub plant: PlantSettings,
    /// Sensor noise.
    pub sensors: SensorSettings,
    /// Route the drives' readings and commands through simulated CAN frames (`None`: read
    /// the sensor models directly).
    pub bus: Option<BusSettings>,
    /// Give the direct path the devices' resolutions: currents in the EPOS's mA, strains in
    /// the Lorenz amplifiers' counts. The frame path always has them; with this set the two
    /// paths give bit-identical runs (tests/tests/buses.rs).
    pub device_units: bool,
}

impl Default for LoopSettings {
    fn default() -> Self {
        Self {
            control_rate_hz: 250.0,
            gait: GaitParams::default(),
            dynamic: DynamicParams::default(),
            control: ControlParams::default(),
            plant: PlantSettings::default(),
            sensors: SensorSettings::default(),
            bus: None,
            device_units: false,
        }
    }
}

impl LoopSettings {
    /// Loop settings with `control` and `gait` and everything else at its default.
    pub fn with_control(control: &ControlParams, gait: &GaitParams) -> Self {
        Self {
            gait: gait.clone(),
            control: control.clone(),
            ..Default::default()
        }
    }
}
