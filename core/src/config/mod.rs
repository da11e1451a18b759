//! One configuration for every front: the scenario, the robot model, the gait, the control
//! parameters, the plant perturbation and the frame routing, with the keys the page, the CLI
//! (`--set KEY=VALUE`) and presets use:
//!
//! | key | what |
//! |---|---|
//! | `scenario` | a scenario name ([`source::scenarios`]) |
//! | `frames` | closed-loop scenarios through the simulated frames (`true` / `false`) |
//! | `gait.<field>` | a gait parameter (Table 7.1, [`GaitParams`]) |
//! | `model/<JSON pointer>` | a model parameter (as `aaubot model --json`'s `params`) |
//! | `control/<JSON pointer>` | a control parameter ([`ControlParams`]) |
//! | `plant/<field>` | the plant perturbation of the closed-loop scenarios ([`Perturbation`]) |
//!
//! [`Config::set`] and [`Config::merge_preset`] return a new, validated configuration (or an
//! error naming the key) and leave `self` untouched; [`Config::build`] makes its run once.
//!
//! ```
//! use aaubot_core::config::Config;
//!
//! let base = Config::default(); // the ideal scenario on the Table 7.3 gait
//! let tuned = base.set("control/balance/kp_rad_per_m/1", "3.1").unwrap();
//! assert_eq!(tuned.get("control/balance/kp_rad_per_m/1").unwrap(), 3.1);
//! let err = base.set("control/balance/kp_rad_per_m/1", "-1").unwrap_err();
//! assert_eq!(err.key, "control/balance/kp_rad_per_m/1");
//! // A preset is the JSON of the page's "save preset".
//! let again = Config::default().merge_preset(&tuned.preset_json()).unwrap();
//! assert_eq!(again, tuned);
//! ```

pub mod source;

use crate::control::ControlParams;
use crate::model::{RobotModel, RobotParams};
use crate::sim::{ClosedLoop, LoopSettings, Perturbation, perturbed_model};
use crate::trajectory::GaitParams;
use crate::trajectory::dynamic::DynamicParams;
use alloc::format;
use alloc::string::{String, ToString};
use alloc::vec::Vec;
use serde_json::Value;
use source::SceneSource;

/// A configuration refused: the key (or preset section) and why.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    /// The key (`control/balance/limit_rad`), or the preset's section (`preset`, `gait`, ...).
    pub key: String,
    /// Why, naming the key and the value.
    pub message: String,
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.message)
    }
}

/// What a preset file holds: the scenario and every parameter (any subset; the rest keep the
/// configuration's current values).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preset {
    /// Scenario name (see [`source::scenarios`]).
    pub scenario: Option<String>,
    /// Gait parameters (any subset of the fields, as `--gait` files).
    pub gait: Option<Value>,
    /// Model parameters (as `aaubot model --json`'s `params`).
    pub model: Option<Value>,
    /// Control parameters of the closed-loop scenarios ([`ControlParams`]).
    pub control: Option<Value>,
    /// The plant perturbation of the closed-loop scenarios ([`Perturbation`]; choosing a
    /// scenario sets its own, this overrides it).
    pub plant: Option<Value>,
    /// Closed-loop scenarios through the simulated CAN and serial frames.
    pub frames: Option<bool>,
    /// The dynamic gait (any subset of [`DynamicParams`]'s fields; the `dynamic-walk`
    /// scenario).
    #[serde(default)]
    pub dynamic: Option<Value>,
}

/// The whole configuration of a run.
#[derive(Clone, Debug)]
pub struct Config {
    /// Scenario name (see [`source::scenarios`]).
    pub scenario: String,
    /// The nominal robot model (the controller's; the plant adds the perturbation).
    pub model: RobotModel,
    /// The gait (Table 7.3 by default).
    pub gait: GaitParams,
    /// The controller's tunables.
    pub control: ControlParams,
    /// How the closed-loop plant differs from the nominal model.
    pub plant: Perturbation,
    /// Closed-loop scenarios through the simulated frames.
    pub frames: bool,
    /// The dynamic gait's parameters (the `dynamic-walk` scenario; docs/dynamic.md).
    pub dynamic: DynamicParams,
}

/// Two configurations are equal when they would run the same: the model compared by its
/// parameters (the model itself is built from them).
impl PartialEq for Config {
    fn eq(&self, other: &Self) -> bool {
        self.scenario == other.scenario
            && self.model.params() == other.model.params()
            && self.gait == other.gait
            && self.control == other.control
            && self.plant == other.plant
            && self.frames == other.frames
            && self.dynamic == other.dynamic
    }
}

impl Default for Config {
    /// The page's opening configuration: the closed-loop `ideal` scenario on Table 7.3's gait
    /// with the thesis's model and our documented control defaults.
    fn default() -> Self {
        Self::for_scenario("ideal")
    }
}

impl Config {
    /// The default configuration with scenario `name` and its own plant (unchecked name).
    pub fn for_scenario(name: &str) -> Self {
        Self::new(name, RobotModel::thesis(), GaitParams::default())
    }

    /// Scenario `name` (unchecked) with its own plant on `model` and `gait`, the control
    /// parameters at their defaults.
    pub fn new(name: &str, model: RobotModel, gait: GaitParams) -> Self {
        Self {
            scenario: name.to_string(),
            model,
            gait,
            control: ControlParams::default(),
            plant: scenario_plant(name),
            frames: false,
            dynamic: DynamicParams::default(),
        }
    }

    /// The value of `key` as JSON.
    pub fn get(&self, key: &str) -> Result<Value, ConfigError> {
        let unknown = || error(key, format!("unknown parameter {key:?}"));
        let found = match key {
            "scenario" => Some(Value::from(self.scenario.as_str())),
            "frames" => Some(Value::from(self.frames)),
            _ => {
                if key == "gait.pattern" {
                    Some(Value::from(crate::trajectory::pattern::to_text(
                        &self.gait.pattern,
                    )))
                } else if let Some(field) = key.strip_prefix("gait.") {
                    to_json(&self.gait).get(field).cloned()
                } else if let Some(field) = key.strip_prefix("dynamic.") {
                    to_json(&self.dynamic).get(field).cloned()
                } else if let Some(pointer) = key.strip_prefix("model") {
                    to_json(self.model.params()).pointer(pointer).cloned()
                } else if let Some(pointer) = key.strip_prefix("control") {
                    to_json(&self.control).pointer(pointer).cloned()
                } else if let Some(field) = key.strip_prefix("plant/") {
                    to_json(&self.plant).get(field).cloned()
                } else {
                    None
                }
            }
        };
        found.ok_or_else(unknown)
    }

    /// This configuration with `key` set from the text `value` (a number, true / false, or a
    /// choice's name), validated once at its type; `self` is untouched.
    pub fn set(&self, key: &str, value: &str) -> Result<Config, ConfigError> {
        let mut next = self.clone();
        match key {
            "scenario" => next.set_scenario(value)?,
            "frames" => {
                next.frames = match value.trim() {
                    "true" | "1" => true,
                    "false" | "0" => false,
                    other => {
                        return Err(error(key, format!("frames {other:?}: not true or false")));
                    }
                }
            }
            _ => {
                if let Some(field) = key.strip_prefix("gait.") {
                    next.gait = self.gait_with(field, value).map_err(|m| error(key, m))?;
                } else if let Some(field) = key.strip_prefix("dynamic.") {
                    next.dynamic = self.dynamic_with(field, value).map_err(|m| error(key, m))?;
                } else if let Some(pointer) = key.strip_prefix("model") {
                    next.model = self.model_with(pointer, value).map_err(|m| error(key, m))?;
                } else if let Some(pointer) = key.strip_prefix("control") {
                    next.control = self
                        .control_with(pointer, value)
                        .map_err(|m| error(key, m))?;
                } else if let Some(field) = key.strip_prefix("plant/") {
                    next.plant = self.plant_with(field, value).map_err(|m| error(key, m))?;
                } else {
                    return Err(error(key, format!("unknown parameter {key:?}")));
                }
            }
        }
        Ok(next)
    }

    /// This configuration with every one of `assignments` made ([`Config::set`]), each checked
    /// as it is made, in an order that keeps every step valid: an assignment refused only
    /// because another one is still to come (the phase thresholds' order: `on_fraction` 0.05
    /// while `off_fraction` is still 0.05) is made again after the rest. So the order of
    /// `aaubot --set` options does not matter. A key given twice keeps its last value. The
    /// error is the first assignment that no order admits; `self` is untouched.
    pub fn set_all(&self, assignments: &[(&str, &str)]) -> Result<Config, ConfigError> {
        let mut pending: Vec<(&str, &str)> = assignments
            .iter()
            .enumerate()
            .filter(|(i, (key, _))| !assignments[i + 1..].iter().any(|(k, _)| k == key))
            .map(|(_, &a)| a)
            .collect();
        let mut next = self.clone();
        loop {
            let mut refused = Vec::new();
            let mut first_error = None;
            for &(key, value) in &pending {
                match next.set(key, value) {
                    Ok(c) => next = c,
                    Err(e) => {
                        first_error.get_or_insert(e);
                        refused.push((key, value));
                    }
                }
            }
            match first_error {
                None => return Ok(next),
                // No assignment went through in this pass: none ever will.
                Some(e) if refused.len() == pending.len() => return Err(e),
                Some(_) => pending = refused,
            }
        }
    }

    /// This configuration with a preset merged in (see [`Preset`]): each section present
    /// replaces the fields it names. Validated once; `self` is untouched.
    pub fn merge_preset(&self, text: &str) -> Result<Config, ConfigError> {
        let preset: Preset = serde_json::from_str(text)
            .map_err(|e| error("preset", format!("not a valid preset: {e}")))?;
        let mut next = self.clone();
        if let Some(v) = preset.model {
            let params: RobotParams = merged(self.model.params(), v)
                .map_err(|e| error("model", format!("model: {e}")))?;
            next.model =
                RobotModel::new(params).map_err(|e| error("model", format!("model: {e}")))?;
        }
        if let Some(v) = preset.gait {
            let gait: GaitParams =
                merged(&self.gait, v).map_err(|e| error("gait", format!("gait: {e}")))?;
            gait.validate()
                .map_err(|e| error("gait", format!("gait: {e}")))?;
            next.gait = gait;
        }
        if let Some(v) = preset.control {
            let control: ControlParams =
                merged(&self.control, v).map_err(|e| error("control", format!("control: {e}")))?;
            control
                .validate()
                .map_err(|e| error("control", format!("control: {e}")))?;
            next.control = control;
        }
        if let Some(name) = preset.scenario {
            next.set_scenario(&name)?;
        }
        if let Some(v) = preset.plant {
            let plant: Perturbation =
                merged(&next.plant, v).map_err(|e| error("plant", format!("plant: {e}")))?;
            perturbed_model(&next.model, &plant)
                .map_err(|e| error("plant", format!("plant: {e}")))?;
            next.plant = plant;
        }
        if let Some(f) = preset.frames {
            next.frames = f;
        }
        if let Some(v) = preset.dynamic {
            let dynamic: DynamicParams =
                merged(&self.dynamic, v).map_err(|e| error("dynamic", format!("dynamic: {e}")))?;
            dynamic
                .validate()
                .map_err(|e| error("dynamic", e.to_string()))?;
            next.dynamic = dynamic;
        }
        Ok(next)
    }

    /// The configuration as a preset (pretty JSON): what the page saves and `--preset` reads.
    pub fn preset_json(&self) -> String {
        let preset = Preset {
            scenario: Some(self.scenario.clone()),
            gait: serde_json::to_value(&self.gait).ok(),
            model: serde_json::to_value(self.model.params()).ok(),
            control: serde_json::to_value(&self.control).ok(),
            plant: serde_json::to_value(self.plant).ok(),
            frames: Some(self.frames),
            dynamic: serde_json::to_value(&self.dynamic).ok(),
        };
        serde_json::to_string_pretty(&preset).unwrap_or_default()
    }

    /// The closed-loop settings of this configuration (defaults for everything it does not
    /// hold: control rate, sensor noise, plant numerics).
    pub fn loop_settings(&self) -> LoopSettings {
        let mut settings = LoopSettings::with_control(&self.control, &self.gait);
        settings.dynamic = self.dynamic.clone();
        if self.frames {
            settings.bus = Some(Default::default());
        }
        settings
    }

    /// The closed loop of this configuration's scenario at the loop's defaults (250 Hz, sensor
    /// seed 1): what `aaubot run --preset` runs and the page's `hashOfRun` hashes. Refused for
    /// the replays (`walk`, `stand`).
    pub fn closed_loop(&self) -> Result<ClosedLoop, ConfigError> {
        let spec = crate::sim::scenario(&self.scenario).ok_or_else(|| {
            error(
                "scenario",
                format!("{} is a replay, not a closed-loop scenario", self.scenario),
            )
        })?;
        let spec = crate::sim::ScenarioSpec {
            perturbation: self.plant,
            ..*spec
        };
        ClosedLoop::build(&self.model, &spec, &self.loop_settings())
            .map_err(|e| error("scenario", e.to_string()))
    }

    /// The run of this configuration, built once (a closed loop designs its LQRs and sets up
    /// its filter here). Refused when the gait cannot be planned on the model.
    pub fn build(&self) -> Result<SceneSource, ConfigError> {
        SceneSource::of_config(self).map_err(|m| error("scenario", m))
    }

    /// The scenario as the key `scenario` sets it: a known name, its own plant. A pattern
    /// scenario (`pattern:<name>:<side>:<severity>`) also sets the gait: the pattern on the
    /// gait's parameters, or on the most stable variant of search A where they do not hold
    /// under it ([`crate::trajectory::search::gait_for_pattern`]).
    fn set_scenario(&mut self, name: &str) -> Result<(), ConfigError> {
        if let Some(text) = name.strip_prefix(crate::sim::scenarios::PATTERN_PREFIX) {
            return self.set_pattern_scenario(name, text);
        }
        if !source::scenarios().iter().any(|(n, _)| *n == name) {
            let names: alloc::vec::Vec<&str> = source::scenarios().iter().map(|s| s.0).collect();
            return Err(error(
                "scenario",
                format!(
                    "unknown scenario {}; known: {}, and pattern:<name>:<side>:<severity>",
                    crate::limits::echo_quoted(name),
                    names.join(", ")
                ),
            ));
        }
        if self.scenario != name {
            self.scenario = name.to_string();
            self.plant = scenario_plant(name);
        }
        Ok(())
    }

    fn set_pattern_scenario(&mut self, name: &str, text: &str) -> Result<(), ConfigError> {
        let refused = |m: String| error("scenario", format!("scenario {name}: {m}"));
        let patterned = self.gait_with_pattern(text).map_err(refused)?;
        let gait = crate::trajectory::search::gait_for_pattern(&self.model, &patterned)
            .map_err(|e| {
                refused(format!(
                    "no variant of search A walks it within the joint limits and the stability margin (first failure of the gait: {} at {:.2} s)",
                    e.reason, e.time_s
                ))
            })?;
        self.scenario = name.to_string();
        self.plant = scenario_plant(name);
        self.gait = gait;
        Ok(())
    }

    fn gait_with(&self, name: &str, value: &str) -> Result<GaitParams, String> {
        if name == "pattern" {
            return self.gait_with_pattern(value);
        }
        let v = finite_number(name, value)?;
        let mut json = to_json(&self.gait);
        let slot = json
            .get_mut(name)
            .ok_or_else(|| format!("{name}: no such gait parameter"))?;
        *slot = Value::from(v);
        let gait: GaitParams = serde_json::from_value(json).map_err(|e| format!("{name}: {e}"))?;
        gait.validate().map_err(|e| format!("{name} = {v}: {e}"))?;
        Ok(gait)
    }

    /// The gait with the dysfunctional pattern `text` (`stiff-knee:right:0.5+...`; empty or
    /// `healthy` for none), the other gait parameters as they are.
    fn gait_with_pattern(&self, text: &str) -> Result<GaitParams, String> {
        let text = text.trim();
        let pattern = if text.is_empty() || text == "healthy" {
            alloc::vec::Vec::new()
        } else {
            crate::trajectory::pattern::parse(text).map_err(|e| e.to_string())?
        };
        let gait = GaitParams {
            pattern,
            ..self.gait.clone()
        };
        gait.validate().map_err(|e| e.to_string())?;
        Ok(gait)
    }

    fn dynamic_with(&self, name: &str, value: &str) -> Result<DynamicParams, String> {
        let mut json = to_json(&self.dynamic);
        let slot = json
            .get_mut(name)
            .ok_or_else(|| format!("{name}: no such dynamic gait parameter"))?;
        *slot = if slot.is_u64() {
            let v: u64 = value.trim().parse().map_err(|_| {
                format!(
                    "{name}: {} is not a whole number",
                    crate::limits::echo_quoted(value)
                )
            })?;
            Value::from(v)
        } else {
            Value::from(finite_number(name, value)?)
        };
        let dynamic: DynamicParams =
            serde_json::from_value(json).map_err(|e| format!("{name}: {e}"))?;
        dynamic.validate().map_err(|e| e.to_string())?;
        Ok(dynamic)
    }

    fn model_with(&self, path: &str, value: &str) -> Result<RobotModel, String> {
        let mut json = to_json(self.model.params());
        let slot = json
            .pointer_mut(path)
            .filter(|s| s.is_number() || s.is_boolean())
            .ok_or_else(|| format!("{path}: no such numeric model parameter"))?;
        let v = if slot.is_boolean() {
            switch(path, value)?
        } else {
            Value::from(finite_number(path, value)?)
        };
        *slot = v.clone();
        let params: RobotParams =
            serde_json::from_value(json).map_err(|e| format!("{path}: {e}"))?;
        RobotModel::new(params).map_err(|e| format!("{path} = {v}: {e}"))
    }

    fn control_with(&self, path: &str, value: &str) -> Result<ControlParams, String> {
        let mut json = to_json(&self.control);
        let slot = json
            .pointer_mut(path)
            .ok_or_else(|| format!("{path}: no such control parameter"))?;
        let text = value.trim();
        *slot = match slot {
            Value::Bool(_) => switch(path, value)?,
            // An integer field (e.g. /filter/substeps) takes a whole number only.
            Value::Number(n) if n.is_u64() => {
                let v: u64 = text.parse().map_err(|_| {
                    format!(
                        "{path}: {} is not a whole number",
                        crate::limits::echo_quoted(value)
                    )
                })?;
                Value::from(v)
            }
            Value::Number(_) => {
                let v: f64 = text.parse().map_err(|_| {
                    format!(
                        "{path}: {} is not a number",
                        crate::limits::echo_quoted(value)
                    )
                })?;
                if !v.is_finite() {
                    return Err(format!("{path}: {v} is not finite"));
                }
                Value::from(v)
            }
            // A choice (e.g. /phase/weight_mode): serde names the options when it is unknown.
            Value::String(_) => Value::String(text.to_string()),
            _ => return Err(format!("{path}: not a number, a switch or a choice")),
        };
        let control: ControlParams =
            serde_json::from_value(json).map_err(|e| format!("{path}: {e}"))?;
        control.validate()?;
        Ok(control)
    }

    fn plant_with(&self, field: &str, value: &str) -> Result<Perturbation, String> {
        let mut json = to_json(&self.plant);
        let slot = json
            .get_mut(field)
            .ok_or_else(|| format!("plant/{field}: no such plant parameter"))?;
        let text = value.trim();
        *slot = if slot.is_string() {
            Value::from(text)
        } else {
            let v: f64 = text.parse().map_err(|_| {
                format!(
                    "plant/{field}: {} is not a number",
                    crate::limits::echo_quoted(value)
                )
            })?;
            Value::from(v)
        };
        let plant: Perturbation =
            serde_json::from_value(json).map_err(|e| format!("plant/{field}: {e}"))?;
        perturbed_model(&self.model, &plant).map_err(|e| format!("plant/{field} = {text}: {e}"))?;
        Ok(plant)
    }
}

/// The perturbation scenario `name` brings (the nominal plant for the replays).
pub fn scenario_plant(name: &str) -> Perturbation {
    crate::sim::scenario(name).map_or_else(Perturbation::default, |s| s.perturbation)
}

fn error(key: &str, message: String) -> ConfigError {
    ConfigError {
        key: key.to_string(),
        message,
    }
}

fn to_json<T: serde::Serialize + ?Sized>(value: &T) -> Value {
    serde_json::to_value(value).unwrap_or(Value::Null)
}

/// `base` with the fields of `patch` replaced (objects merge, everything else replaces).
fn merged<T>(base: &T, patch: Value) -> Result<T, serde_json::Error>
where
    T: serde::Serialize + serde::de::DeserializeOwned,
{
    let mut json = to_json(base);
    merge(&mut json, patch);
    serde_json::from_value(json)
}

/// Merges `patch` into `base`: objects field by field, everything else replaced.
pub fn merge(base: &mut Value, patch: Value) {
    match (base, patch) {
        (Value::Object(b), Value::Object(p)) => {
            for (k, v) in p {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

fn finite_number(name: &str, value: &str) -> Result<f64, String> {
    let v: f64 = value.trim().parse().map_err(|_| {
        format!(
            "{name}: {} is not a number",
            crate::limits::echo_quoted(value)
        )
    })?;
    if !v.is_finite() {
        return Err(format!(
            "{name}: {} is not a finite number",
            crate::limits::echo_quoted(value)
        ));
    }
    Ok(v)
}

fn switch(path: &str, value: &str) -> Result<Value, String> {
    match value.trim() {
        "true" => Ok(Value::Bool(true)),
        "false" => Ok(Value::Bool(false)),
        _ => Err(format!(
            "{path}: {} is not true or false",
            crate::limits::echo_quoted(value)
        )),
    }
}

#[cfg(test)]
mod tests;
