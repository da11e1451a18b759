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

/// What the robot is asked to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Task {
    /// Walk the gait (Chapter 9).
    Walk,
    /// Stand in double support at the gait's first posture with the balance loop active
    /// (Section 6.4's standstill); from `at_s` the balance reference is `step_m` (x, y) further
    /// on (Figures 6.9/6.10; [0, 0] stands).
    Stand {
        /// The step on the balance reference (x, y) [m].
        step_m: [f64; 2],
        /// When it is given [s].
        at_s: f64,
    },
    /// Walk the dynamic gait (issue 21: heel strike and toe off, from standing to standing;
    /// `LoopSettings::dynamic`).
    DynamicWalk,
    /// Walk and be pushed: a constant force on the pelvis of impulse `impulse_ns` (x, y)
    /// [N s] for `duration_s`, starting in the middle of a phase of the first cycle (the
    /// static gait) or of the [`DYNAMIC_PUSH_STEP`]th step (the dynamic walk).
    Push {
        /// The impulse (x, y) [N s].
        impulse_ns: [f64; 2],
        /// In which phase it starts.
        phase: PushPhase,
        /// How long it lasts [s].
        duration_s: f64,
        /// Whether the robot walks the dynamic gait (`LoopSettings::dynamic`) instead of the
        /// static one.
        dynamic: bool,
    },
}

/// A constant force on the pelvis over an interval: what a push does to the plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PelvisPush {
    /// The force (x, y) [N].
    pub force_n: [f64; 2],
    /// From when [s].
    pub from_s: f64,
    /// Until when [s].
    pub until_s: f64,
}

impl PelvisPush {
    /// Impulse `impulse_ns` (x, y) [N s] spread over `duration_s` from `from_s`; `None` for a
    /// non-finite impulse or start, or a duration that is not positive and finite.
    pub fn new(impulse_ns: [f64; 2], from_s: f64, duration_s: f64) -> Option<Self> {
        let finite = impulse_ns.iter().all(|v| v.is_finite()) && from_s.is_finite();
        (finite && duration_s > 0.0 && duration_s.is_finite()).then(|| Self {
            force_n: [impulse_ns[0] / duration_s, impulse_ns[1] / duration_s],
            from_s,
            until_s: from_s + duration_s,
        })
    }

    /// The force at time `t` [N].
    pub fn force_at(&self, t: f64) -> [f64; 2] {
        if t >= self.from_s && t < self.until_s {
            self.force_n
        } else {
            [0.0, 0.0]
        }
    }
}

/// When a push starts: the middle of the first cycle's second double support (after a whole
/// single support, the robot moving) or of its first single support (SSP-L).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PushPhase {
    /// Double support.
    Double,
    /// Single support.
    Single,
}

/// Which step of the dynamic walk a push comes in (counted from 1, the first half step): the
/// fifth, when the walk has reached its speed (the first step is a half step; at the default
/// 0.2 m/s the fifth starts about 6 s in).
pub const DYNAMIC_PUSH_STEP: usize = 5;

impl PushPhase {
    /// The start time in the dynamic walk whose planned phases are `runs` (each phase's
    /// start and end [s], in order; [`crate::trajectory::track::ReferenceTrack::phase_runs`]):
    /// the middle of the [`DYNAMIC_PUSH_STEP`]th single support, or of the double support
    /// after it. `None` if the walk has fewer steps.
    pub fn start_in_walk_s(
        self,
        runs: &[(crate::trajectory::SupportPhase, f64, f64)],
    ) -> Option<f64> {
        use crate::trajectory::SupportPhase::DoubleSupport;
        let at = runs
            .iter()
            .enumerate()
            .filter(|(_, r)| r.0 != DoubleSupport)
            .nth(DYNAMIC_PUSH_STEP - 1)?
            .0;
        let run = match self {
            PushPhase::Single => runs[at],
            PushPhase::Double => *runs.get(at + 1).filter(|r| r.0 == DoubleSupport)?,
        };
        Some(0.5 * (run.1 + run.2))
    }

    /// The start time in the gait `g` [s].
    pub fn start_s(self, g: &crate::trajectory::GaitParams) -> f64 {
        let middles = g.phase_middles_s();
        match self {
            PushPhase::Double => middles[2].1,
            PushPhase::Single => middles[1].1,
        }
    }
}

impl Task {
    /// The balance reference's step and when it is given (standing), if any.
    pub fn standing(&self) -> Option<([f64; 2], f64)> {
        match *self {
            Task::Stand { step_m, at_s } => Some((step_m, at_s)),
            _ => None,
        }
    }

    /// The push this task schedules, if any: in gait `g` for the static walk, or in the
    /// dynamic walk whose planned phases are `walk_runs`
    /// ([`crate::trajectory::track::ReferenceTrack::phase_runs`], [`PushPhase::start_in_walk_s`]).
    pub fn scheduled_push(
        &self,
        g: &crate::trajectory::GaitParams,
        walk_runs: &[(crate::trajectory::SupportPhase, f64, f64)],
    ) -> Option<PelvisPush> {
        match *self {
            Task::Push {
                impulse_ns,
                phase,
                duration_s,
                dynamic,
            } => {
                let start = if dynamic {
                    phase.start_in_walk_s(walk_runs)?
                } else {
                    phase.start_s(g)
                };
                PelvisPush::new(impulse_ns, start, duration_s)
            }
            _ => None,
        }
    }

    /// Whether the robot walks the dynamic gait: [`Task::DynamicWalk`], or a push on it.
    pub fn walks_dynamic(&self) -> bool {
        matches!(*self, Task::DynamicWalk | Task::Push { dynamic: true, .. })
    }

    /// The same push on the dynamic walk (`aaubot push --walk dynamic`); other tasks
    /// unchanged.
    pub fn on_the_dynamic_walk(&self) -> Task {
        match *self {
            Task::Push {
                impulse_ns,
                phase,
                duration_s,
                ..
            } => Task::Push {
                impulse_ns,
                phase,
                duration_s,
                dynamic: true,
            },
            t => t,
        }
    }

    /// The same push with another impulse (direction kept, `size` N s); other tasks unchanged.
    pub fn with_push_impulse(&self, size_ns: f64) -> Task {
        match *self {
            Task::Push {
                impulse_ns,
                phase,
                duration_s,
                dynamic,
            } => {
                let n = libm::hypot(impulse_ns[0], impulse_ns[1]);
                let unit = if n > 0.0 {
                    [impulse_ns[0] / n, impulse_ns[1] / n]
                } else {
                    [0.0, 0.0]
                };
                Task::Push {
                    impulse_ns: [unit[0] * size_ns, unit[1] * size_ns],
                    phase,
                    duration_s,
                    dynamic,
                }
            }
            t => t,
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
    /// What the robot does.
    pub task: Task,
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
        task: Task::Walk,
    }
}

/// The balance step tests of Section 6.4: the size of the step on the reference [m] (the
/// thesis's figures are missing; the 0.1 rad limit of the torso correction moves the GCoM about
/// 6 mm, so 5 mm is within reach) and when [s].
pub const BALANCE_STEP_M: f64 = 0.005;
/// When the step is given: after the balance loop's 1 s start and 1 s of standing.
pub const BALANCE_STEP_AT_S: f64 = 2.0;

/// The push tests' impulse [N s] (`aaubot push` bisects the largest one survived) and duration
/// [s]: a 0.1 s shove.
pub const PUSH_IMPULSE_NS: f64 = 10.0;
/// A push lasts 0.1 s.
pub const PUSH_DURATION_S: f64 = 0.1;

const fn test(name: &'static str, what: &'static str, task: Task) -> ScenarioSpec {
    ScenarioSpec {
        name,
        what,
        perturbation: Perturbation {
            mass: MassPlacement::Nominal,
            gear_stiffness_factor: 1.0,
            coulomb_factor: 1.0,
        },
        controller: ControllerKind::ComputedTorque,
        task,
    }
}

const fn push(
    name: &'static str,
    what: &'static str,
    dir: [f64; 2],
    phase: PushPhase,
) -> ScenarioSpec {
    test(
        name,
        what,
        Task::Push {
            impulse_ns: [dir[0] * PUSH_IMPULSE_NS, dir[1] * PUSH_IMPULSE_NS],
            phase,
            duration_s: PUSH_DURATION_S,
            dynamic: false,
        },
    )
}

/// The controller's own tests on the nominal plant: Section 6.4's standstill and balance steps,
/// and pushes on the pelvis while walking (ours).
pub const CONTROL_TESTS: [ScenarioSpec; 12] = [
    // "stand" is the held-joints standing of the page and `aaubot render` (config::source).
    test(
        "stand-balance",
        "standing in closed loop at the gait's first posture, balance active (6.4)",
        Task::Stand {
            step_m: [0.0, 0.0],
            at_s: 0.0,
        },
    ),
    test(
        "balance-step-x",
        "standing; a 5 mm step on the balance reference in x at 2 s (Fig. 6.9)",
        Task::Stand {
            step_m: [BALANCE_STEP_M, 0.0],
            at_s: BALANCE_STEP_AT_S,
        },
    ),
    test(
        "balance-step-y",
        "standing; a 5 mm step on the balance reference in y at 2 s (Fig. 6.10)",
        Task::Stand {
            step_m: [0.0, BALANCE_STEP_M],
            at_s: BALANCE_STEP_AT_S,
        },
    ),
    test(
        "dynamic",
        "walking the dynamic gait (planned with heel strike and toe off) with the DCM stabiliser (docs/dynamic.md)",
        Task::DynamicWalk,
    ),
    push(
        "push-x-dsp",
        "walking; 10 N s forward on the pelvis, mid double support",
        [1.0, 0.0],
        PushPhase::Double,
    ),
    push(
        "push-minus-x-dsp",
        "walking; 10 N s backward on the pelvis, mid double support",
        [-1.0, 0.0],
        PushPhase::Double,
    ),
    push(
        "push-y-dsp",
        "walking; 10 N s to the left on the pelvis, mid double support",
        [0.0, 1.0],
        PushPhase::Double,
    ),
    push(
        "push-minus-y-dsp",
        "walking; 10 N s to the right on the pelvis, mid double support",
        [0.0, -1.0],
        PushPhase::Double,
    ),
    push(
        "push-x-ssp",
        "walking; 10 N s forward on the pelvis, mid single support",
        [1.0, 0.0],
        PushPhase::Single,
    ),
    push(
        "push-minus-x-ssp",
        "walking; 10 N s backward on the pelvis, mid single support",
        [-1.0, 0.0],
        PushPhase::Single,
    ),
    push(
        "push-y-ssp",
        "walking; 10 N s to the left on the pelvis, mid single support",
        [0.0, 1.0],
        PushPhase::Single,
    ),
    push(
        "push-minus-y-ssp",
        "walking; 10 N s to the right on the pelvis, mid single support",
        [0.0, -1.0],
        PushPhase::Single,
    ),
];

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

/// The dysfunctional-gait scenarios `pattern:<name>:<side>:<severity>` (`trajectory::pattern`):
/// the nominal plant and the thesis's controller walking the gait's pattern. The pattern itself
/// lives in the gait (`gait.pattern`), which choosing the scenario sets (`config::Config`).
pub const PATTERN_SCENARIO: ScenarioSpec = spec(
    "pattern",
    "a dysfunctional gait pattern: pattern:<name>:<side>:<severity> (docs/gait-analysis.md)",
    MassPlacement::Nominal,
    1.0,
    1.0,
    ControllerKind::ComputedTorque,
);

/// The prefix of the pattern scenarios' names.
pub const PATTERN_PREFIX: &str = "pattern:";

/// The scenario called `name` (Chapter 9's, the controller's own tests, or a pattern's).
pub fn scenario(name: &str) -> Option<&'static ScenarioSpec> {
    if name.starts_with(PATTERN_PREFIX) {
        return Some(&PATTERN_SCENARIO);
    }
    all_scenarios().find(|s| s.name == name)
}

/// Every closed-loop scenario: Chapter 9's, then the controller's own tests.
pub fn all_scenarios() -> impl Iterator<Item = &'static ScenarioSpec> {
    SCENARIOS.iter().chain(CONTROL_TESTS.iter())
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::SupportPhase::{
        DoubleSupport as D, LeftSupport as L, RightSupport as R,
    };
    use alloc::vec;
    use alloc::vec::Vec;

    /// A walk of `n` steps of 1 s: standing 2 s, then single supports of 0.7 s and double
    /// supports of 0.3 s, alternating left and right.
    fn walk(n: usize) -> Vec<(crate::trajectory::SupportPhase, f64, f64)> {
        let mut runs = vec![(D, 0.0, 2.0)];
        for k in 0..n {
            let t = 2.0 + k as f64;
            runs.push((if k % 2 == 0 { L } else { R }, t, t + 0.7));
            runs.push((D, t + 0.7, t + 1.0));
        }
        runs
    }

    #[test]
    fn a_push_on_the_dynamic_walk_comes_in_the_middle_of_its_fifth_step() {
        let runs = walk(8);
        // The fifth single support runs from 6.0 to 6.7 s, the double support after it to 7.0.
        assert_eq!(PushPhase::Single.start_in_walk_s(&runs), Some(6.35));
        let d = PushPhase::Double.start_in_walk_s(&runs).unwrap();
        assert!((d - 6.85).abs() < 1e-12, "{d}");
        // Too short a walk has no fifth step (or no double support after it).
        assert_eq!(PushPhase::Single.start_in_walk_s(&walk(4)), None);
        let mut cut = walk(5);
        cut.pop();
        assert_eq!(PushPhase::Double.start_in_walk_s(&cut), None);
    }

    #[test]
    fn the_dynamic_push_keeps_its_direction_and_size_and_schedules_only_on_the_walk() {
        let spec = scenario("push-minus-y-ssp").unwrap();
        let on_walk = spec.task.on_the_dynamic_walk().with_push_impulse(4.0);
        assert!(on_walk.walks_dynamic() && !spec.task.walks_dynamic());
        assert!(Task::DynamicWalk.walks_dynamic() && !Task::Walk.walks_dynamic());
        let g = crate::trajectory::GaitParams::default();
        let push = on_walk.scheduled_push(&g, &walk(8)).unwrap();
        assert!(
            (push.force_n[1] + 4.0 / PUSH_DURATION_S).abs() < 1e-9,
            "{push:?}"
        );
        assert_eq!(push.force_n[0], 0.0);
        assert_eq!(push.from_s, 6.35);
        // The static gait's schedule does not apply to it, nor the walk's to the static push.
        assert!(on_walk.scheduled_push(&g, &[]).is_none());
        let static_push = spec.task.scheduled_push(&g, &walk(8)).unwrap();
        assert_eq!(static_push, spec.task.scheduled_push(&g, &[]).unwrap());
        assert_eq!(static_push.from_s, PushPhase::Single.start_s(&g));
    }
}
