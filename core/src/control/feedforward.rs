//! What a reference asks of the drives before any tracking error: the posture law (Eq. 6.1
//! with Eq. 6.10's blend, Eq. 6.11's friction compensation and the rotor term) evaluated on
//! the reference itself, theta = theta_ref and theta_dot = theta_dot_ref, so that v is the
//! feedforward acceleration alone. A joint whose feedforward demand passes the current limit
//! (Eq. 6.17) cannot follow its reference whatever the feedback does: the plan asks more
//! than the drive can give. Not in the thesis (its static gait is far below the limits);
//! issue 21 asks where the limit to more speed comes from, and this is the currents' answer
//! for a plan, beside the joint limits and the ZMP (docs/dynamic.md).

use super::posture::{CurrentDemand, PostureController, PostureSettings, Support};
use crate::dynamics::control_model::{Actuated, actuated_of};
use crate::model::{ACTUATED_COUNT as N, RobotModel};
use crate::support::double_support_weight;
use crate::trajectory::SupportPhase;
use crate::trajectory::track::{ReferenceTrack, TrackSample};
use alloc::string::{String, ToString};

/// The peaks of a demand over some samples, per drive in [`crate::model::ACTUATED`] order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Peaks {
    /// The largest |demand| over the limit (above 1: the plan asks more than the drive has).
    pub over_limit: Actuated,
    /// When the peak is asked [s].
    pub at_s: Actuated,
    /// Time with the demand above the limit [s].
    pub seconds_over_limit: Actuated,
    /// The parts of the demand at each joint's own peak [A] (each joint's entry of
    /// [`CurrentDemand`] at its peak sample).
    pub parts: CurrentDemand,
}

impl Peaks {
    /// The joint (index in [`crate::model::ACTUATED`] order) with the largest peak over its limit.
    pub fn worst_joint(&self) -> usize {
        (0..N)
            .max_by(|&a, &b| self.over_limit[a].total_cmp(&self.over_limit[b]))
            .unwrap_or(0)
    }

    /// Counts one sample of `dt` at time `t` in which `demand` asks `over` (per joint) times
    /// the limit.
    fn add(&mut self, demand: &CurrentDemand, over: &Actuated, t: f64, dt: f64) {
        for a in 0..N {
            if over[a] > 1.0 {
                self.seconds_over_limit[a] += dt;
            }
            if over[a] > self.over_limit[a] {
                self.over_limit[a] = over[a];
                self.at_s[a] = t;
                copy_joint(&mut self.parts, demand, a);
            }
        }
    }
}

/// Each drive's feedforward demand over a reference.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FeedforwardDemand {
    /// The current limit, `current_limit_factor` x i_N [A], in [`crate::model::ACTUATED`] order.
    pub limit_a: Actuated,
    /// Time with |demand| above the nominal current i_N (Figure 6.14's line) [s].
    pub seconds_over_nominal: Actuated,
    /// Over every sample.
    pub all: Peaks,
    /// Over the planned single support (the swing and its stance, away from the contact
    /// changes of the double support).
    pub single_support: Peaks,
}

/// The right model's weight the reference plans: Eq. (6.15) on the planned GCoM in double
/// support (the controller's rule, on its reference instead of its estimate).
fn planned_weight(track: &ReferenceTrack, s: &TrackSample) -> f64 {
    match s.reference.sample.phase {
        SupportPhase::RightSupport => 1.0,
        SupportPhase::LeftSupport => 0.0,
        SupportPhase::DoubleSupport => double_support_weight(
            s.reference.sample.gcom,
            &track.foot_outline(s.feet[0]),
            &track.foot_outline(s.feet[1]),
        ),
    }
}

/// The posture law's unsaturated demand on `track` for `seconds` (at the track's rate), with
/// no tracking error: the controller of the nominal `model` and `settings` given its own
/// reference as the measured state.
pub fn feedforward_demand(
    model: &RobotModel,
    settings: &PostureSettings,
    track: &ReferenceTrack,
    seconds: f64,
) -> Result<FeedforwardDemand, String> {
    let mut c = PostureController::new(model, *settings).map_err(|e| e.to_string())?;
    let dt = 1.0 / track.rate_hz();
    let ticks = libm::ceil(seconds.max(0.0) * track.rate_hz()) as usize;
    let mut d = FeedforwardDemand {
        limit_a: c.current_limits(),
        ..FeedforwardDemand::default()
    };
    for k in 0..ticks {
        let sample = track.at(k);
        let weight = planned_weight(track, &sample);
        let s = sample.reference;
        let (q, qd, qdd) = (
            actuated_of(&s.sample.q),
            actuated_of(&s.qd),
            actuated_of(&s.qdd),
        );
        let single = s.sample.phase != SupportPhase::DoubleSupport;
        // Both feet down as planned: what the closed chain (`double_support_load`) needs.
        let support = Support {
            weight,
            ground_n: None,
            both_feet: !single,
        };
        let out = c.step_on(&q, &qd, &qdd, &q, &qd, support, dt);
        let over: Actuated = core::array::from_fn(|a| out.demand.demand_a[a].abs() / d.limit_a[a]);
        let t = k as f64 * dt;
        for a in 0..N {
            if over[a] * settings.current_limit_factor > 1.0 {
                d.seconds_over_nominal[a] += dt;
            }
        }
        d.all.add(&out.demand, &over, t, dt);
        if single {
            d.single_support.add(&out.demand, &over, t, dt);
        }
    }
    Ok(d)
}

/// Joint `a`'s entries of `from` into `to`.
fn copy_joint(to: &mut CurrentDemand, from: &CurrentDemand, a: usize) {
    to.demand_a[a] = from.demand_a[a];
    to.inertial_a[a] = from.inertial_a[a];
    to.load_a[a] = from.load_a[a];
    to.friction_a[a] = from.friction_a[a];
    to.rotor_a[a] = from.rotor_a[a];
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::control_model::DoubleSupportLoad;
    use crate::trajectory::dynamic::{DynamicParams, DynamicPlan};
    use crate::trajectory::{GaitParams, GaitPlan};

    fn dynamic_demand(speed_mps: f64, settings: &PostureSettings) -> FeedforwardDemand {
        let model = RobotModel::thesis();
        let params = DynamicParams {
            speed_mps,
            steps: 6,
            ..DynamicParams::default()
        };
        let plan = DynamicPlan::new(&model, &params).unwrap();
        let track = ReferenceTrack::of_dynamic(&plan);
        feedforward_demand(&model, settings, &track, track.span_s()).unwrap()
    }

    /// Table 7.3's cycle (30 s) at 250 Hz with `settings`.
    fn static_demand(settings: &PostureSettings) -> FeedforwardDemand {
        let model = RobotModel::thesis();
        let plan = GaitPlan::new(&model, &GaitParams::default()).unwrap();
        let track = ReferenceTrack::of_gait(&plan, 250.0).unwrap();
        feedforward_demand(&model, settings, &track, 30.0).unwrap()
    }

    #[test]
    fn the_printed_law_asks_the_ankle_rolls_past_their_limit_in_double_support() {
        // Table 7.3's gait is slow: no rotor or inertial demand to speak of. But Eq. (6.10)
        // blends two single-support loads, each carrying the whole robot about its ankle, and
        // in double support that asks each ankle roll 8.3 A of load and 2.0 A of friction
        // compensation against its 6.64 A limit: 1.55 x for 1.94-1.98 s a cycle with no
        // tracking error at all. Every other joint stays below; the closed chain
        // (`double_support_load = constrained`) cuts the ankles' time to 0.23 s.
        let printed = static_demand(&PostureSettings::default());
        let ankle_rolls = [0, 11]; // j02 and j13 in ACTUATED order
        for a in 0..N {
            assert!(
                printed.all.parts.rotor_a[a].abs() < 0.01 * printed.limit_a[a],
                "{a}"
            );
            assert!(
                printed.all.parts.inertial_a[a].abs() < 0.05 * printed.limit_a[a],
                "{a}"
            );
            if ankle_rolls.contains(&a) {
                assert!(
                    printed.all.over_limit[a] > 1.4,
                    "{a}: {}",
                    printed.all.over_limit[a]
                );
                assert!(printed.all.seconds_over_limit[a] > 1.5, "{a}");
                assert!(printed.single_support.over_limit[a] < 1.0, "{a}");
                assert!(
                    printed.all.parts.load_a[a] > printed.limit_a[a],
                    "{a}: the load alone"
                );
            } else {
                assert!(
                    printed.all.over_limit[a] < 1.0,
                    "{a}: {}",
                    printed.all.over_limit[a]
                );
            }
        }
        let chain = static_demand(&PostureSettings {
            double_support_load: DoubleSupportLoad::Constrained,
            ..PostureSettings::default()
        });
        for a in ankle_rolls {
            assert!(
                chain.all.seconds_over_limit[a] < 0.25 * printed.all.seconds_over_limit[a],
                "{a}: {} against {}",
                chain.all.seconds_over_limit[a],
                printed.all.seconds_over_limit[a]
            );
        }
    }

    #[test]
    fn the_demand_is_the_plans_not_the_limits() {
        // Doubling the current limit factor halves every ratio and changes nothing else.
        let at = |factor: f64| PostureSettings {
            current_limit_factor: factor,
            ..PostureSettings::default()
        };
        let (two, four) = (dynamic_demand(0.2, &at(2.0)), dynamic_demand(0.2, &at(4.0)));
        for a in 0..N {
            let ratio = four.all.over_limit[a] / two.all.over_limit[a];
            assert!((ratio - 0.5).abs() < 1e-12, "{a}: {ratio}");
            assert_eq!(four.all.parts.demand_a[a], two.all.parts.demand_a[a]);
            let parts = &two.all.parts;
            let sum =
                parts.inertial_a[a] + parts.load_a[a] + parts.friction_a[a] + parts.rotor_a[a];
            assert!(
                (sum - parts.demand_a[a]).abs() < 1e-9 * (1.0 + sum.abs()),
                "{a}"
            );
        }
    }

    #[test]
    fn a_faster_walk_swings_its_hips_past_the_limit_by_the_rotors() {
        // Single support, 6 steps: the worst joint is a hip pitch (the swing leg reversing
        // after lift-off), past 2 i_N at 0.3 m/s with the reflected rotor inertia (G^2 I_m,
        // 2.8 kg m^2 on the hip pitch) the largest part; 0.1 m/s stays below
        // (docs/dynamic.md: 0.96 / 1.23 / 2.27 over 20 steps at 0.1 / 0.2 / 0.3 m/s).
        let settings = PostureSettings::default();
        let [slow, fast] = [0.1, 0.3].map(|v| dynamic_demand(v, &settings));
        let hip_pitch = [3, 8]; // j05 and j10 in ACTUATED order
        let w = fast.single_support.worst_joint();
        assert!(hip_pitch.contains(&w), "worst {w}");
        assert!(fast.single_support.over_limit[w] > 1.5);
        assert!(fast.single_support.seconds_over_limit[w] > 0.0);
        let parts = &fast.single_support.parts;
        assert!(
            parts.rotor_a[w].abs() > parts.inertial_a[w].abs(),
            "{parts:?}"
        );
        for a in 0..N {
            assert!(slow.single_support.over_limit[a] < 1.0, "{a}");
        }
    }
}
