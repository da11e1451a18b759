//! The system tests of Chapter 9 as data: a name, what it tests, how the plant differs from the
//! nominal model (the controller and the filter keep the nominal model, as in the thesis) and
//! which posture law closes the loop.

use crate::control::ControllerKind;
use crate::model::{LINK_TORSO, RobotModel};
use alloc::format;
use alloc::string::{String, ToString};

/// Where the mass the drawings miss (Section 5.3.1, about 6 kg) is put in the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MassPlacement {
    /// Over thighs, shins and torso by their mass (the nominal model).
    Nominal,
    /// All in the torso: about 4 kg moves from the legs to the torso.
    Torso,
    /// All in the thighs and shins: about 2 kg moves from the torso to the legs.
    Legs,
}

/// How a scenario's plant differs from the nominal model.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Perturbation {
    /// Mass distribution (Section 9.1).
    pub mass: MassPlacement,
    /// Gear stiffness K_g factor (Section 8.4: x10, /10).
    pub gear_stiffness_factor: f64,
    /// Coulomb friction factor (Section 9.2.3: +-10 %).
    pub coulomb_factor: f64,
}

impl Default for Perturbation {
    fn default() -> Self {
        Self {
            mass: MassPlacement::Nominal,
            gear_stiffness_factor: 1.0,
            coulomb_factor: 1.0,
        }
    }
}

/// A named system test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScenarioSpec {
    /// Name for `aaubot run --scenario`.
    pub name: &'static str,
    /// One line on what it tests.
    pub what: &'static str,
    /// The plant's perturbation.
    pub perturbation: Perturbation,
    /// The controller.
    pub controller: ControllerKind,
}

const fn spec(
    name: &'static str,
    what: &'static str,
    mass: MassPlacement,
    gear: f64,
    coulomb: f64,
    controller: ControllerKind,
) -> ScenarioSpec {
    ScenarioSpec {
        name,
        what,
        perturbation: Perturbation {
            mass,
            gear_stiffness_factor: gear,
            coulomb_factor: coulomb,
        },
        controller,
    }
}

/// The scenarios of Chapter 9 and the Appendix E controller.
pub const SCENARIOS: [ScenarioSpec; 8] = [
    spec(
        "ideal",
        "nominal plant (Section 9.2.1)",
        MassPlacement::Nominal,
        1.0,
        1.0,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "mass-to-torso",
        "the missing mass all in the torso: ~4 kg from the legs (9.2.2)",
        MassPlacement::Torso,
        1.0,
        1.0,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "mass-to-legs",
        "the missing mass all in the legs: ~2 kg from the torso (9.2.2)",
        MassPlacement::Legs,
        1.0,
        1.0,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "gear-stiff-x10",
        "gear stiffness K_g x 10 (8.4)",
        MassPlacement::Nominal,
        10.0,
        1.0,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "gear-stiff-div10",
        "gear stiffness K_g / 10 (8.4)",
        MassPlacement::Nominal,
        0.1,
        1.0,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "coulomb-plus10",
        "Coulomb friction +10 % (9.2.3)",
        MassPlacement::Nominal,
        1.0,
        1.1,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "coulomb-minus10",
        "Coulomb friction -10 % (9.2.3)",
        MassPlacement::Nominal,
        1.0,
        0.9,
        ControllerKind::ComputedTorque,
    ),
    spec(
        "independent-joint",
        "nominal plant, the independent-joint LQRs of Appendix E",
        MassPlacement::Nominal,
        1.0,
        1.0,
        ControllerKind::IndependentJoint,
    ),
];

/// The scenario called `name`.
pub fn scenario(name: &str) -> Option<&'static ScenarioSpec> {
    SCENARIOS.iter().find(|s| s.name == name)
}

/// The model of the plant for a perturbation of the nominal `model`.
pub fn perturbed_model(model: &RobotModel, p: &Perturbation) -> Result<RobotModel, String> {
    let mut params = model.params().clone();
    match p.mass {
        MassPlacement::Nominal => {}
        MassPlacement::Torso | MassPlacement::Legs => {
            let torso = p.mass == MassPlacement::Torso;
            for (k, l) in params.links.iter_mut().enumerate() {
                if l.mass_corrected {
                    l.mass_corrected = (k == LINK_TORSO) == torso;
                }
            }
        }
    }
    if !(p.gear_stiffness_factor > 0.0 && p.gear_stiffness_factor.is_finite()) {
        return Err(format!(
            "gear stiffness factor {} must be > 0",
            p.gear_stiffness_factor
        ));
    }
    if !(p.coulomb_factor >= 0.0 && p.coulomb_factor.is_finite()) {
        return Err(format!("Coulomb factor {} must be >= 0", p.coulomb_factor));
    }
    params.gear.stiffness_nm_per_rad *= p.gear_stiffness_factor;
    params.friction.coulomb_nm *= p.coulomb_factor;
    RobotModel::new(params).map_err(|e| e.to_string())
}
