//! Arbitrary bytes as a configuration (the core parts of a preset: `gait`, `control`, `plant`,
//! each any subset of its fields over the defaults): refused with an error, or accepted and
//! one simulated second of the closed loop runs without a panic, an abort or a hang.
#![no_main]
use aaubot_core::model::RobotModel;
use aaubot_core::sim::{
    ClosedLoop, ControlParams, LoopSettings, Perturbation, SCENARIOS, ScenarioSpec,
};
use aaubot_core::trajectory::GaitParams;
use libfuzzer_sys::fuzz_target;
use serde_json::Value;

fn part<T: serde::de::DeserializeOwned + serde::Serialize + Default>(
    v: &Value,
    key: &str,
) -> Option<T> {
    match v.get(key) {
        None => Some(T::default()),
        Some(x) => {
            let mut base = serde_json::to_value(T::default()).ok()?;
            if let (Some(b), Some(o)) = (base.as_object_mut(), x.as_object()) {
                for (k, x) in o {
                    b.insert(k.clone(), x.clone());
                }
            } else {
                return None;
            }
            serde_json::from_value(base).ok()
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(v) = serde_json::from_slice::<Value>(data) else {
        return;
    };
    let (Some(gait), Some(control), Some(plant)) = (
        part::<GaitParams>(&v, "gait"),
        part::<ControlParams>(&v, "control"),
        part::<Perturbation>(&v, "plant"),
    ) else {
        return;
    };
    if gait.validate().is_err() || control.validate().is_err() {
        return;
    }
    let settings = LoopSettings {
        gait,
        posture: control.posture,
        balance: control.balance,
        filter: control.filter,
        phase: control.phase,
        independent: control.independent,
        ..LoopSettings::default()
    };
    let spec = ScenarioSpec {
        perturbation: plant,
        ..SCENARIOS[0]
    };
    if let Ok(mut run) = ClosedLoop::new(&RobotModel::thesis(), &spec, &settings) {
        run.run(1.0, &mut |_| {});
    }
});
