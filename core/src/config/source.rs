//! The scenarios as data, and what produces the scene of each at increasing times: the
//! kinematic `walk` replay of the plan, the plant `stand`ing with its joints held, a Chapter 9
//! closed loop, or an operator session on one. For `aaubot render`, the app and the tests.

use super::Config;
use crate::kinematics::KinematicsData;
use crate::model::{NUM_JOINTS, RobotModel};
use crate::plant::{Plant, PlantOutputs, PlantSettings, PlantState};
use crate::scene::Scene;
use crate::sim::ClosedLoop;
use crate::trajectory::{GaitParams, GaitPlan, InvalidReason};
use alloc::boxed::Box;
use alloc::format;
use alloc::string::{String, ToString};
use alloc::vec::Vec;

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
    (
        "dynamic-walk",
        "the planned dynamic walk (heel strike, toe off; the `dynamic` parameters), replayed kinematically (no dynamics)",
    ),
];

/// Every scenario `aaubot render`, `aaubot view` and the app know: [`SCENARIOS`], then the
/// closed-loop system tests of Chapter 9 ([`crate::sim::SCENARIOS`]: the simulated robot
/// walking under the UKF, computed torque and balance control) and the controller's own tests
/// ([`crate::sim::CONTROL_TESTS`]: standing, balance steps, pushes).
pub fn scenarios() -> Vec<(&'static str, &'static str)> {
    SCENARIOS
        .iter()
        .copied()
        .chain(crate::sim::all_scenarios().map(|s| (s.name, s.what)))
        .collect()
}

/// Produces the scene of a scenario at increasing times.
pub enum SceneSource {
    /// Kinematic replay of the gait plan.
    Walk {
        /// The plan.
        plan: Box<GaitPlan>,
        /// Sole height (the ground).
        ground_z_m: f64,
    },
    /// Kinematic replay of a dynamic walk's plan (docs/dynamic.md).
    DynamicWalk {
        /// The plan.
        plan: Box<crate::trajectory::dynamic::DynamicPlan>,
        /// Its multibody ZMP per sample, shown as the scene's ZMP marker.
        zmp: Vec<glam::DVec2>,
    },
    /// The closed loop of a Chapter 9 scenario.
    Closed(Box<ClosedLoop>),
    /// An operator session (Section 4.4) on a closed-loop scenario's robot, through frames.
    Operator {
        /// The session.
        session: Box<crate::operator::Operator>,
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

impl SceneSource {
    /// Starts scenario `name` (see [`scenarios`]) with the default control parameters and the
    /// scenario's own plant.
    pub fn new(name: &str, model: &RobotModel, gait: &GaitParams) -> Result<Self, String> {
        Self::of_config(&Config::new(name, model.clone(), gait.clone()))
    }

    /// The run of `config` (validated by its type: the control parameters are not checked
    /// again here).
    pub fn of_config(config: &Config) -> Result<Self, String> {
        let (model, gait) = (&config.model, &config.gait);
        match config.scenario.as_str() {
            "walk" => {
                let plan = GaitPlan::new(model, gait).map_err(|e| e.to_string())?;
                Ok(SceneSource::Walk {
                    plan: Box::new(plan),
                    ground_z_m: model.params().foot.sole_z_m,
                })
            }
            "dynamic-walk" => {
                let plan = crate::trajectory::dynamic::DynamicPlan::new(model, &config.dynamic)
                    .map_err(|e| e.to_string())?;
                let zmp = plan.evaluate(model).multibody_zmp;
                Ok(SceneSource::DynamicWalk {
                    plan: Box::new(plan),
                    zmp,
                })
            }
            "stand" => {
                let plant =
                    Plant::new(model, PlantSettings::default()).map_err(|e| e.to_string())?;
                let state = plant.standing(&[0.0; NUM_JOINTS]);
                Ok(SceneSource::Stand {
                    plant: Box::new(plant),
                    state: Box::new(state),
                    last: Box::default(),
                })
            }
            other if crate::sim::scenario(other).is_some() => {
                let mut spec = *crate::sim::scenario(other).expect("checked");
                spec.perturbation = config.plant;
                let run = ClosedLoop::build(model, &spec, &config.loop_settings())
                    .map_err(|e| e.to_string())?;
                Ok(SceneSource::Closed(Box::new(run)))
            }
            other => {
                let names: Vec<&str> = scenarios().iter().map(|s| s.0).collect();
                Err(format!(
                    "unknown scenario {}; known: {}",
                    crate::limits::echo_quoted(other),
                    names.join(", ")
                ))
            }
        }
    }

    /// How the scenario is computed, for the output.
    pub fn describe(&self) -> String {
        match self {
            SceneSource::Walk { .. } => SCENARIOS[0].1.to_string(),
            SceneSource::Stand { .. } => SCENARIOS[1].1.to_string(),
            SceneSource::DynamicWalk { plan, .. } => format!(
                "{} at {:.2} m/s, {} steps",
                SCENARIOS[2].1,
                plan.params().speed_mps,
                plan.steps().len()
            ),
            SceneSource::Operator { session, .. } => format!(
                "an operator session (Section 4.4) on {}: stage {:?}",
                session.run().spec().name,
                session.stage()
            ),
            SceneSource::Closed(run) => format!(
                "the simulated robot in the closed loop (UKF + computed torque + balance at {:.0} Hz): {}",
                run.settings().control_rate_hz,
                run.spec().what
            ),
        }
    }

    /// The closed loop behind the run (a scenario's, or an operator session's).
    pub fn closed_loop(&self) -> Option<&ClosedLoop> {
        match self {
            SceneSource::Closed(run) => Some(run),
            SceneSource::Operator { session, .. } => Some(session.run()),
            _ => None,
        }
    }

    /// The closed loop behind the run, to act on (the page's push).
    pub fn closed_loop_mut(&mut self) -> Option<&mut ClosedLoop> {
        match self {
            SceneSource::Closed(run) => Some(run),
            _ => None,
        }
    }

    /// Natural length [s]: one gait cycle, or 2 s of standing.
    pub fn default_seconds(&self) -> f64 {
        match self {
            SceneSource::Walk { plan, .. } => plan.cycle_s(),
            SceneSource::DynamicWalk { plan, .. } => plan.params().duration_s(),
            SceneSource::Closed(run) => run.cycle_s(),
            SceneSource::Operator { session, .. } => session.run().cycle_s(),
            SceneSource::Stand { .. } => 2.0,
        }
    }

    /// The scene at time `t` (not before the previous call's time).
    pub fn scene_at(&mut self, t: f64) -> Result<Scene, String> {
        match self {
            SceneSource::Walk { plan, ground_z_m } => {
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
            SceneSource::DynamicWalk { plan, zmp } => {
                let k = plan.index_at(t);
                let mut kin = KinematicsData::default();
                plan.place(&plan.samples()[k], &mut kin);
                let mut scene = Scene::from_kinematics(plan.model(), &kin, t, 0.0)
                    .map_err(|e| e.to_string())?;
                if let Some(p) = zmp.get(k) {
                    scene.add_marker(crate::scene::MarkerKind::Zmp, p.extend(0.0));
                }
                Ok(scene)
            }
            SceneSource::Closed(run) => {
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
            SceneSource::Operator { session, time_s } => {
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
            SceneSource::Stand { plant, state, last } => {
                let reference = [0.0; NUM_JOINTS];
                // At least one step: the contact forces (and their CoP) come from a step.
                while state.time_s == 0.0 || state.time_s < t - 0.5 * plant.settings().dt_s {
                    let i = plant.hold(state, &reference);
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
    use crate::control::ControlParams;

    #[test]
    fn the_control_parameters_reach_the_closed_loop() {
        let mut control = ControlParams::default();
        control.balance.limit_rad = 0.05;
        control.posture.feedforward = 0.5;
        let config = Config {
            control,
            ..Config::default()
        };
        let SceneSource::Closed(run) = SceneSource::of_config(&config).unwrap() else {
            panic!("ideal is a closed-loop scenario");
        };
        assert_eq!(run.settings().control.balance.limit_rad, 0.05);
        assert_eq!(run.settings().control.posture.feedforward, 0.5);
    }

    #[test]
    fn the_dynamic_walk_replays_its_plan_with_the_parameters_set() {
        let config = Config::for_scenario("dynamic-walk")
            .set("dynamic.speed_mps", "0.25")
            .and_then(|c| c.set("dynamic.steps", "4"))
            .unwrap();
        assert_eq!(config.get("dynamic.steps").unwrap(), 4);
        let mut run = SceneSource::of_config(&config).unwrap();
        let SceneSource::DynamicWalk { plan, .. } = &run else {
            panic!("dynamic-walk is a replay of the dynamic plan");
        };
        assert_eq!(plan.params().speed_mps, 0.25);
        let end = run.default_seconds();
        assert!((end - config.dynamic.duration_s()).abs() < 1e-12);
        let scene = run.scene_at(0.5 * end).unwrap();
        assert!(scene.marker(crate::scene::MarkerKind::Zmp).is_some());
        // Bad values are refused by name, the configuration untouched.
        for (key, value) in [
            ("dynamic.steps", "1.5"),
            ("dynamic.speed_mps", "-1"),
            ("dynamic.nope", "1"),
        ] {
            let e = config.set(key, value).unwrap_err();
            assert_eq!(e.key, key, "{e:?}");
        }
        // A preset carries the dynamic gait.
        let back = Config::default()
            .merge_preset(&config.preset_json())
            .unwrap();
        assert_eq!(back, config);
    }
}
