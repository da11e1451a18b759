//! Scenarios: what produces the scene at each time, for `aaubot render`, the app and the tests.

use aaubot_core::kinematics::KinematicsData;
use aaubot_core::model::{NUM_JOINTS, RobotModel};
use aaubot_core::plant::{Plant, PlantOutputs, PlantSettings, PlantState};
use aaubot_core::scene::Scene;
use aaubot_core::sim::{ClosedLoop, ControlParams, Perturbation};
use aaubot_core::trajectory::{GaitParams, GaitPlan, InvalidReason};

/// The kinematic and standing scenarios; [`scenarios`] adds the closed-loop ones.
pub const SCENARIOS: &[(&str, &str)] = &[
    (
        "walk",
        "the planned static gait, replayed kinematically (no dynamics)",
    ),
    (
        "stand",
        "the simulated robot standing with every joint held",
    ),
];

/// Every scenario `aaubot render`, `aaubot view` and the app know: [`SCENARIOS`], then the
/// closed-loop system tests of Chapter 9 (`core::scenario::SCENARIOS`: the simulated robot
/// walking under the UKF, computed torque and balance control).
pub fn scenarios() -> Vec<(&'static str, &'static str)> {
    SCENARIOS
        .iter()
        .copied()
        .chain(aaubot_core::sim::SCENARIOS.iter().map(|s| (s.name, s.what)))
        .collect()
}

/// Produces the scene of a scenario at increasing times.
pub enum ScenarioRun {
    /// Kinematic replay of the gait plan.
    Walk {
        /// The plan.
        plan: Box<GaitPlan>,
        /// Sole height (the ground).
        ground_z_m: f64,
    },
    /// The closed loop of a Chapter 9 scenario.
    Closed(Box<ClosedLoop>),
    /// An operator session (Section 4.4) on a closed-loop scenario's robot, through frames.
    Operator {
        /// The session.
        session: Box<aaubot_core::operator::Operator>,
        /// Session time [s]: harness cycles before the order to go, the walk after it.
        time_s: f64,
    },
    /// The plant holding its joints.
    Stand {
        /// The plant.
        plant: Box<Plant>,
        /// Its state.
        state: Box<PlantState>,
        /// Outputs of the last step.
        last: Box<PlantOutputs>,
    },
}

impl ScenarioRun {
    /// Starts scenario `name` (see [`scenarios`]) with the default control parameters.
    pub fn new(name: &str, model: &RobotModel, gait: &GaitParams) -> Result<Self, String> {
        Self::with_control(name, model, gait, &ControlParams::default())
    }

    /// Starts scenario `name` with `control` for the closed-loop scenarios.
    pub fn with_control(
        name: &str,
        model: &RobotModel,
        gait: &GaitParams,
        control: &ControlParams,
    ) -> Result<Self, String> {
        Self::with_plant(name, model, gait, control, None)
    }

    /// Starts scenario `name` with `control`; `plant`, when given, replaces a closed-loop
    /// scenario's own plant perturbation (the perturbation panel's sliders).
    pub fn with_plant(
        name: &str,
        model: &RobotModel,
        gait: &GaitParams,
        control: &ControlParams,
        plant: Option<&Perturbation>,
    ) -> Result<Self, String> {
        Self::with_options(name, model, gait, control, plant, false)
    }

    /// As [`ScenarioRun::with_plant`]; `frames` routes a closed loop through the simulated
    /// buses.
    pub fn with_options(
        name: &str,
        model: &RobotModel,
        gait: &GaitParams,
        control: &ControlParams,
        plant: Option<&Perturbation>,
        frames: bool,
    ) -> Result<Self, String> {
        match name {
            "walk" => {
                let plan = GaitPlan::new(model, gait).map_err(|e| e.to_string())?;
                Ok(ScenarioRun::Walk {
                    plan: Box::new(plan),
                    ground_z_m: model.params().foot.sole_z_m,
                })
            }
            "stand" => {
                let plant =
                    Plant::new(model, PlantSettings::default()).map_err(|e| e.to_string())?;
                let state = plant.standing(&[0.0; NUM_JOINTS]);
                Ok(ScenarioRun::Stand {
                    plant: Box::new(plant),
                    state: Box::new(state),
                    last: Box::default(),
                })
            }
            other if aaubot_core::sim::scenario(other).is_some() => {
                let mut spec = *aaubot_core::sim::scenario(other).expect("checked");
                if let Some(p) = plant {
                    spec.perturbation = *p;
                }
                let mut settings = aaubot_core::sim::LoopSettings::with_control(control, gait);
                if frames {
                    settings.bus = Some(Default::default());
                }
                let run = ClosedLoop::new(model, &spec, &settings).map_err(|e| e.to_string())?;
                Ok(ScenarioRun::Closed(Box::new(run)))
            }
            other => {
                let names: Vec<&str> = scenarios().iter().map(|s| s.0).collect();
                Err(format!(
                    "unknown scenario {other:?}; known: {}",
                    names.join(", ")
                ))
            }
        }
    }

    /// How the scenario is computed, for the output.
    pub fn describe(&self) -> String {
        match self {
            ScenarioRun::Walk { .. } => SCENARIOS[0].1.to_string(),
            ScenarioRun::Stand { .. } => SCENARIOS[1].1.to_string(),
            ScenarioRun::Operator { session, .. } => format!(
                "an operator session (Section 4.4) on {}: stage {:?}",
                session.run().spec().name,
                session.stage()
            ),
            ScenarioRun::Closed(run) => format!(
                "the simulated robot in the closed loop (UKF + computed torque + balance at {:.0} Hz): {}",
                run.settings().control_rate_hz,
                run.spec().what
            ),
        }
    }

    /// The closed loop behind the run (a scenario's, or an operator session's).
    pub fn closed_loop(&self) -> Option<&ClosedLoop> {
        match self {
            ScenarioRun::Closed(run) => Some(run),
            ScenarioRun::Operator { session, .. } => Some(session.run()),
            _ => None,
        }
    }

    /// Natural length [s]: one gait cycle, or 2 s of standing.
    pub fn default_seconds(&self) -> f64 {
        match self {
            ScenarioRun::Walk { plan, .. } => plan.cycle_s(),
            ScenarioRun::Closed(run) => run.plan().cycle_s(),
            ScenarioRun::Operator { session, .. } => session.run().plan().cycle_s(),
            ScenarioRun::Stand { .. } => 2.0,
        }
    }

    /// The scene at time `t` (not before the previous call's time).
    pub fn scene_at(&mut self, t: f64) -> Result<Scene, String> {
        match self {
            ScenarioRun::Walk { plan, ground_z_m } => {
                let mut kin = KinematicsData::default();
                // Limits are not checked (a huge negative margin): the scene shows the posture
                // even where the gait is invalid; only an unreachable posture stops it.
                if let Err(i) = plan.sample(t, -1e9, &mut kin)
                    && !matches!(i.reason, InvalidReason::Margin(_))
                {
                    return Err(format!("no posture at t = {t:.2} s: {}", i.reason));
                }
                Scene::from_kinematics(plan.model(), &kin, t, *ground_z_m)
                    .map_err(|e| e.to_string())
            }
            ScenarioRun::Closed(run) => {
                // At least one control sample, then every sample up to t.
                while run.telemetry.is_empty() || run.time_s() < t - 1e-9 {
                    if !run.step() {
                        let why = run.fell().unwrap_or("the run stopped").to_string();
                        return Err(format!("the robot fell: {why}"));
                    }
                }
                Scene::from_plant(run.plant(), run.state(), run.outputs())
                    .map_err(|e| e.to_string())
            }
            ScenarioRun::Operator { session, time_s } => {
                let dt = 1.0 / session.run().settings().control_rate_hz;
                while *time_s < t - 1e-9 {
                    session.tick();
                    *time_s += dt;
                    if let Some(why) = session.run().fell() {
                        return Err(format!("the robot fell: {why}"));
                    }
                }
                let run = session.run();
                Scene::from_plant(run.plant(), run.state(), run.outputs())
                    .map_err(|e| e.to_string())
            }
            ScenarioRun::Stand { plant, state, last } => {
                let reference = [0.0; NUM_JOINTS];
                // At least one step: the contact forces (and their CoP) come from a step.
                while state.time_s == 0.0 || state.time_s < t - 0.5 * plant.settings().dt_s {
                    let i = plant.hold_currents(state, &reference, 2.0, 0.01);
                    **last = plant.step(state, &i);
                    if let Some(f) = plant.fall(state) {
                        return Err(format!("the robot fell at t = {:.2} s: {f}", state.time_s));
                    }
                }
                Scene::from_plant(plant, state, last).map_err(|e| e.to_string())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_control_parameters_reach_the_closed_loop() {
        let mut control = ControlParams::default();
        control.balance.limit_rad = 0.05;
        control.posture.feedforward = 0.5;
        let run = ScenarioRun::with_control(
            "ideal",
            &RobotModel::thesis(),
            &GaitParams::default(),
            &control,
        )
        .unwrap();
        let ScenarioRun::Closed(run) = run else {
            panic!("ideal is a closed-loop scenario");
        };
        assert_eq!(run.settings().control.balance.limit_rad, 0.05);
        assert_eq!(run.settings().control.posture.feedforward, 0.5);
        control.posture.legs.effort = 0.0;
        assert!(
            ScenarioRun::with_control(
                "ideal",
                &RobotModel::thesis(),
                &GaitParams::default(),
                &control
            )
            .is_err()
        );
    }
}
