//! Step adjustment for the dynamic walk (issue 21; ours, beyond the thesis, whose static gait
//! never needs to step): the "stepping strategy" that takes over where the ankles of
//! [`super::stabilizer`] run out.
//!
//! The ankles move the centre of pressure only within the stance sole, a few centimetres; a
//! DCM error past that grows e-fold every 1 / omega (about 0.28 s) until the robot falls,
//! ankles at their limit. On the linear inverted pendulum the DCM xi comes to rest over the
//! point where the next foot sets down (the capture point; Pratt et al. 2006, Englsberger et
//! al. 2011): a swing foot that lands `e` further on than planned, where `e` is the DCM's
//! error at touch-down, leaves the DCM where the plan has it relative to that foot.
//!
//! So, while a foot swings, the DCM error now, `e(t)` (estimated on the stance foot's model
//! alone, from the estimated joint angles: the stabiliser's blend of both feet's models jumps
//! when the phase estimator flickers), is carried to touch-down by the pendulum's divergence,
//! `e(t) exp(omega T_left)`, and `gain` times that (past a dead zone, within the limits) is
//! where the foot lands relative to its plan. The offset blends in over the swing (minimum
//! jerk from the offset the foot had at lift-off, frozen after `freeze_fraction` of the
//! swing) and stays with the foot while it stands. After touch-down the rest of the walk (its
//! pelvis, GCoM and ZMP) moves onto the foot where it landed, over `shift_s`, so the body
//! goes on over that foot as planned instead of being sent back over its old path (which
//! made every adjusted landing a tracking error of the new stance leg: docs/dynamic.md). The
//! legs' references are the plan's IK solved again with each foot where it stands and the
//! pelvis moved; rates and accelerations by central differences of the change.

use super::stabilizer::DcmError;
use crate::ik::{Leg, PostureIk};
use crate::kinematics::JointVector;
use crate::limits::non_negative;
use crate::math::Pose;
use crate::model::NUM_JOINTS;
use crate::trajectory::dynamic::swing::min_jerk;
use crate::trajectory::track::PlannedPoses;
use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;
use glam::{DVec2, DVec3};

/// Gains and limits (ours: docs/dynamic.md, "Stepping").
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SteppingSettings {
    /// On or off (it acts only on a dynamic walk, with the DCM stabiliser on).
    pub enabled: bool,
    /// The share of the predicted touch-down DCM error the foot's landing takes (x, y) [-]:
    /// 1 is the capture point.
    pub gain: [f64; 2],
    /// DCM errors up to this take no step (x, y) [m]: the ankles' job.
    pub deadband_m: [f64; 2],
    /// Largest forward and backward change of a landing [m].
    pub max_x_m: f64,
    /// Largest change of a landing away from the other foot [m].
    pub max_outward_m: f64,
    /// Largest change of a landing towards the other foot [m] (the legs must not meet).
    pub max_inward_m: f64,
    /// Share of the swing after which its landing is fixed [-]: a late change would have to
    /// move the leg faster than its drives can.
    pub freeze_fraction: f64,
    /// Time over which the rest of the walk moves onto an adjusted landing, from its
    /// touch-down [s] (about the double support that follows).
    pub shift_s: f64,
    /// Time constant of the low-pass on the GCoM's rate [s].
    pub rate_filter_s: f64,
    /// Time constant of the low-pass on the DCM error [s]: the prediction to touch-down
    /// multiplies whatever it is given.
    pub error_filter_s: f64,
}

impl Default for SteppingSettings {
    fn default() -> Self {
        Self {
            enabled: false,
            gain: [0.5, 1.0],
            deadband_m: [0.02, 0.0],
            max_x_m: 0.1,
            max_outward_m: 0.1,
            max_inward_m: 0.03,
            freeze_fraction: 0.7,
            shift_s: 0.2,
            rate_filter_s: 0.02,
            error_filter_s: 0.05,
        }
    }
}

impl SteppingSettings {
    /// Checks every value's domain; the error names the field (relative to the settings).
    pub fn validate(&self) -> Result<(), String> {
        for k in 0..2 {
            non_negative(&format!("gain/{k}"), self.gain[k])?;
            non_negative(&format!("deadband_m/{k}"), self.deadband_m[k])?;
        }
        non_negative("max_x_m", self.max_x_m)?;
        non_negative("max_outward_m", self.max_outward_m)?;
        non_negative("max_inward_m", self.max_inward_m)?;
        non_negative("shift_s", self.shift_s)?;
        non_negative("rate_filter_s", self.rate_filter_s)?;
        non_negative("error_filter_s", self.error_filter_s)?;
        if !(self.freeze_fraction.is_finite() && (0.0..=1.0).contains(&self.freeze_fraction)) {
            return Err(format!(
                "freeze_fraction = {}: must be within [0, 1]",
                self.freeze_fraction
            ));
        }
        Ok(())
    }
}

/// `v` less `deadband` towards zero (zero inside it).
fn past_deadband(v: f64, deadband: f64) -> f64 {
    if v > deadband {
        v - deadband
    } else if v < -deadband {
        v + deadband
    } else {
        0.0
    }
}

/// One foot's swing as the adjuster sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Swing {
    /// The offset at lift-off [m].
    from: DVec2,
    /// The offset it lands with [m].
    to: DVec2,
}

/// The step adjuster's state: each foot's offset from its planned place.
#[derive(Clone, Debug, PartialEq)]
pub struct StepAdjuster {
    settings: SteppingSettings,
    /// Each foot's offset now (right, left) [m].
    offset: [DVec2; 2],
    swing: [Option<Swing>; 2],
    /// The last change of the legs' angles that solved (held when the IK does not reach).
    last_change: [JointVector; 3],
    /// Every landing so far: its touch-down tick, the foot, and how far it was moved from
    /// where the (moved) walk had it (x, y) [m].
    landings: Vec<(usize, usize, DVec2)>,
    /// The DCM error of the GCoM on the stance foot's model, and its low-passed value [m].
    dcm: DcmError,
    error: DVec2,
    /// The foot whose model places the GCoM: the swing's stance foot, in double support the
    /// foot that landed last (the next stance).
    stance: usize,
    /// How far the rest of the walk is moved (x, y) [m]: from, to, and the ticks of the
    /// move's start and length.
    shift: (DVec2, DVec2, usize, usize),
}

/// Which side is the other foot's, per foot: +1 if the other foot lies to +y (the right
/// foot's outward is -y), as the plan places them (right at y = 0, left at +feet distance).
const OUTWARD_SIGN: [f64; 2] = [-1.0, 1.0];

impl StepAdjuster {
    /// The adjuster for a DCM of natural frequency `omega` [1/s].
    pub fn new(settings: SteppingSettings, omega: f64) -> Self {
        Self {
            settings,
            offset: [DVec2::ZERO; 2],
            swing: [None; 2],
            last_change: [[0.0; NUM_JOINTS]; 3],
            landings: Vec::new(),
            dcm: DcmError::new(omega, settings.rate_filter_s),
            error: DVec2::ZERO,
            stance: 1,
            shift: (DVec2::ZERO, DVec2::ZERO, 0, 0),
        }
    }

    /// How far the rest of the walk is moved at tick `k` (x, y) [m]: the plan's pelvis, GCoM
    /// and ZMP go with it.
    pub fn shift_at(&self, k: usize) -> DVec2 {
        let (from, to, start, ticks) = self.shift;
        if ticks == 0 || k >= start + ticks {
            return to;
        }
        let tau = k.saturating_sub(start) as f64 / ticks as f64;
        from + (to - from) * min_jerk(tau)
    }

    /// Each foot's offset from its planned place now (right, left) [m].
    pub fn offsets(&self) -> [DVec2; 2] {
        self.offset
    }

    /// Every landing so far: its touch-down tick, the foot (0 right, 1 left), and how far
    /// it was moved from where the walk (moved by the earlier landings) had it (x, y) [m].
    pub fn landings(&self) -> &[(usize, usize, DVec2)] {
        &self.landings
    }

    /// Where foot `side` should land, from its planned place moved by the walk's `shift`,
    /// for a DCM error `error` (x, y) [m] with `left_s` to touch-down, the other foot
    /// standing at offset `other`.
    fn landing(&self, side: usize, error: DVec2, left_s: f64, shift: DVec2, other: DVec2) -> DVec2 {
        let s = &self.settings;
        let grow = libm::exp(self.dcm.omega() * left_s.max(0.0));
        let x = (s.gain[0] * past_deadband(error.x, s.deadband_m[0]) * grow)
            .clamp(-s.max_x_m, s.max_x_m);
        // Sideways relative to the other foot: outward away from it, inward at most
        // `max_inward_m` closer than planned.
        let y = shift.y + s.gain[1] * past_deadband(error.y, s.deadband_m[1]) * grow;
        let out = OUTWARD_SIGN[side] * (y - other.y);
        let out = out.clamp(-s.max_inward_m, s.max_outward_m);
        DVec2::new(shift.x + x, other.y + OUTWARD_SIGN[side] * out)
    }

    /// The foot whose model should place the GCoM at the sample of `poses` (see `stance`).
    fn stance_at(&self, poses: &PlannedPoses) -> usize {
        if let Some(swinging) = (0..2).find(|&side| poses.swing[side].is_some()) {
            return 1 - swinging;
        }
        // Nobody swings: a swing not yet closed is the foot that has just landed.
        (0..2)
            .find(|&side| self.swing[side].is_some())
            .unwrap_or(self.stance)
    }

    /// The low-passed DCM error (x, y) [m] the landings are chosen from.
    pub fn dcm_error(&self) -> DVec2 {
        self.error
    }

    /// Advances the offsets to tick `k` of a track at `rate_hz` whose sample there has
    /// `poses`, for the GCoM estimated on each foot's model `gcom` (right, left; where the
    /// offsets put the feet) and the planned `gcom_ref` [m] (moved by [`Self::shift_at`]).
    pub fn update(
        &mut self,
        poses: &PlannedPoses,
        k: usize,
        rate_hz: f64,
        gcom: [DVec2; 2],
        gcom_ref: DVec2,
    ) {
        let dt = 1.0 / rate_hz;
        self.stance = self.stance_at(poses);
        let error = self.dcm.update(gcom[self.stance], gcom_ref, dt);
        self.error += (error - self.error) * (dt / (dt + self.settings.error_filter_s));
        let error = self.error;
        let shift = self.shift_at(k);
        for side in 0..2 {
            let other = self.offset[1 - side];
            match poses.swing_progress(side, k, rate_hz) {
                Some((tau, left_s)) => {
                    let mut swing = self.swing[side].unwrap_or(Swing {
                        from: self.offset[side],
                        to: self.offset[side],
                    });
                    if tau <= self.settings.freeze_fraction {
                        swing.to = self.landing(side, error, left_s, shift, other);
                    }
                    self.offset[side] = swing.from + (swing.to - swing.from) * min_jerk(tau);
                    self.swing[side] = Some(swing);
                }
                None => {
                    if let Some(swing) = self.swing[side].take() {
                        self.offset[side] = swing.to;
                        self.landings.push((k, side, swing.to - shift));
                        // The rest of the walk moves onto the foot where it landed.
                        let ticks = libm::round(self.settings.shift_s * rate_hz) as usize;
                        self.shift = (shift, swing.to, k, ticks);
                    }
                }
            }
        }
    }

    /// Foot `side`'s offset at tick `k` as the swing now under way plans it (for the
    /// central differences' neighbours).
    fn offset_at(&self, side: usize, poses: &PlannedPoses, k: usize, rate_hz: f64) -> DVec2 {
        match (self.swing[side], poses.swing_progress(side, k, rate_hz)) {
            (Some(s), Some((tau, _))) => s.from + (s.to - s.from) * min_jerk(tau),
            (Some(s), None) => s.to,
            (None, _) => self.offset[side],
        }
    }

    /// The change of the legs' angles (all joints, zero off the legs) that puts each foot of
    /// `poses` at `offsets` from its place with the pelvis moved by `shift` from where the
    /// plan has it, from the plan's angles `q`; none where the IK does not reach.
    fn change(
        ik: &PostureIk,
        poses: &PlannedPoses,
        q: &JointVector,
        offsets: [DVec2; 2],
        shift: DVec2,
    ) -> Option<JointVector> {
        let mut solved = *q;
        let pelvis = Pose::new(
            poses.pelvis.rotation,
            poses.pelvis.translation + DVec3::new(shift.x, shift.y, 0.0),
        );
        for (side, leg) in [Leg::Right, Leg::Left].into_iter().enumerate() {
            if offsets[side] == shift {
                continue;
            }
            let foot = &poses.feet[side];
            let moved = Pose::new(
                foot.rotation,
                foot.translation + DVec3::new(offsets[side].x, offsets[side].y, 0.0),
            );
            ik.solve_leg(leg, &moved, &pelvis, &mut solved).ok()?;
        }
        Some(core::array::from_fn(|j| solved[j] - q[j]))
    }

    /// The changes of the references (angles, rates, accelerations; all joints) at tick `k`
    /// for the offsets, from the track's samples at `k - 1`, `k`, `k + 1` (`samples`: their
    /// poses and planned angles), one tick `dt` [s] apart.
    pub fn reference_change(
        &mut self,
        ik: &PostureIk,
        samples: [(PlannedPoses, JointVector, usize); 3],
        rate_hz: f64,
    ) -> [JointVector; 3] {
        let mut change = [[0.0; NUM_JOINTS]; 3];
        for (i, (poses, q, tick)) in samples.into_iter().enumerate() {
            let offsets = [
                self.offset_at(0, &poses, tick, rate_hz),
                self.offset_at(1, &poses, tick, rate_hz),
            ];
            change[i] = match Self::change(ik, &poses, &q, offsets, self.shift_at(tick)) {
                Some(c) => c,
                None => self.last_change[i],
            };
        }
        self.last_change = change;
        let dt = 1.0 / rate_hz;
        let [before, now, after] = change;
        [
            now,
            core::array::from_fn(|j| (after[j] - before[j]) / (2.0 * dt)),
            core::array::from_fn(|j| (after[j] - 2.0 * now[j] + before[j]) / (dt * dt)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The capture point itself: the whole error, no dead zone.
    fn capture_point() -> SteppingSettings {
        SteppingSettings {
            gain: [1.0, 1.0],
            deadband_m: [0.0, 0.0],
            ..Default::default()
        }
    }

    fn poses(swing: [Option<(usize, usize)>; 2]) -> PlannedPoses {
        PlannedPoses {
            pelvis: Pose::default(),
            feet: [Pose::default(); 2],
            swing,
        }
    }

    #[test]
    fn a_landing_takes_the_predicted_error_within_its_limits() {
        let a = StepAdjuster::new(capture_point(), 3.5);
        // 0.2 s before touch-down the error grows by exp(0.7) = 2.01 by then.
        let l = a.landing(1, DVec2::new(0.02, 0.0), 0.2, DVec2::ZERO, DVec2::ZERO);
        assert!((l.x - 0.02 * libm::exp(0.7)).abs() < 1e-12, "{l}");
        assert_eq!(l.y, 0.0);
        // Too far forward: the limit.
        let l = a.landing(1, DVec2::new(0.2, 0.0), 0.2, DVec2::ZERO, DVec2::ZERO);
        assert_eq!(l.x, 0.1);
        // The left foot (outward +y) may go out 0.1 m but in only 0.03 m.
        assert!(
            (a.landing(1, DVec2::new(0.0, 0.2), 0.0, DVec2::ZERO, DVec2::ZERO)
                .y
                - 0.1)
                .abs()
                < 1e-12
        );
        assert!(
            (a.landing(1, DVec2::new(0.0, -0.2), 0.0, DVec2::ZERO, DVec2::ZERO)
                .y
                + 0.03)
                .abs()
                < 1e-12
        );
        // The right foot's outward is -y; relative to a left foot that stands 0.05 m in.
        let other = DVec2::new(0.0, -0.05);
        assert!(
            (a.landing(0, DVec2::new(0.0, 0.2), 0.0, DVec2::ZERO, other)
                .y
                - (-0.05 + 0.03))
                .abs()
                < 1e-12
        );
    }

    #[test]
    fn an_error_inside_the_dead_zone_takes_no_step() {
        let s = SteppingSettings {
            deadband_m: [0.03, 0.02],
            ..capture_point()
        };
        let a = StepAdjuster::new(s, 3.5);
        assert_eq!(
            a.landing(0, DVec2::new(0.029, -0.019), 0.3, DVec2::ZERO, DVec2::ZERO),
            DVec2::ZERO
        );
        let l = a.landing(0, DVec2::new(0.04, 0.0), 0.0, DVec2::ZERO, DVec2::ZERO);
        assert!((l.x - 0.01).abs() < 1e-12, "{l}");
    }

    #[test]
    fn the_offset_blends_over_the_swing_freezes_and_stays_after_touch_down() {
        let s = SteppingSettings {
            freeze_fraction: 0.5,
            error_filter_s: 0.0,
            ..capture_point()
        };
        let mut a = StepAdjuster::new(s, 3.5);
        let rate = 100.0;
        // The left foot swings over ticks 10..20 (in the air 10-19, down at 20).
        let swinging = poses([None, Some((10, 20))]);
        let standing = poses([None, None]);
        let error = DVec2::new(0.01, 0.0);
        for k in 10..20 {
            let e = if k < 15 { error } else { -error };
            a.update(&swinging, k, rate, [e, e], DVec2::ZERO);
            let (tau, left) = swinging.swing_progress(1, k, rate).unwrap();
            assert!(
                a.offsets()[1].x >= 0.0 && a.offsets()[1].x <= 0.1,
                "tau {tau}"
            );
            assert!(left > 0.0);
        }
        a.update(&standing, 20, rate, [DVec2::ZERO; 2], DVec2::ZERO);
        // Frozen at tau = 0.5 (tick 14: 5 of 10 ticks), the error then 0.01 with 0.06 s left.
        let expected = 0.01 * libm::exp(3.5 * 0.06);
        assert!(
            (a.offsets()[1].x - expected).abs() < 1e-12,
            "{}",
            a.offsets()[1]
        );
        assert_eq!(a.offsets()[0], DVec2::ZERO);
        assert_eq!(a.landings().len(), 1);
        assert_eq!(a.landings()[0].0, 20);
        assert_eq!(a.landings()[0].1, 1);
        // Standing, it stays.
        a.update(&standing, 21, rate, [DVec2::new(0.5, 0.5); 2], DVec2::ZERO);
        assert!((a.offsets()[1].x - expected).abs() < 1e-12);
    }

    #[test]
    fn bad_settings_are_refused_by_name() {
        let bad = SteppingSettings {
            freeze_fraction: 1.5,
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().contains("freeze_fraction"));
        let bad = SteppingSettings {
            max_inward_m: f64::NAN,
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().contains("max_inward_m"));
        assert!(SteppingSettings::default().validate().is_ok());
    }
}

#[cfg(test)]
mod plan_tests {
    use super::*;
    use crate::model::RobotModel;
    use crate::trajectory::dynamic::{DynamicParams, DynamicPlan};
    use crate::trajectory::track::ReferenceTrack;

    #[test]
    fn a_foot_moved_with_the_pelvis_keeps_its_legs_angles() {
        let model = RobotModel::thesis();
        let plan = DynamicPlan::new(&model, &DynamicParams::default()).unwrap();
        let track = ReferenceTrack::of_dynamic(&plan);
        let ik = PostureIk::new(&model).unwrap();
        let (mut left, mut right) = (0.0f64, 0.0f64);
        for k in (0..track.span_s() as usize * 250).step_by(7) {
            let s = track.at(k);
            let poses = s.poses.unwrap();
            let shift = DVec2::new(0.03, -0.02);
            let c = StepAdjuster::change(
                &ik,
                &poses,
                &s.reference.sample.q,
                [DVec2::ZERO, shift],
                shift,
            )
            .unwrap();
            right = right.max(c[1..7].iter().fold(0.0, |m, d| m.max(d.abs())));
            left = left.max(c[7..13].iter().fold(0.0, |m, d| m.max(d.abs())));
            assert!(c[13..].iter().chain(&c[..1]).all(|d| *d == 0.0));
        }
        // The left foot went with the pelvis: its leg as planned. The right foot stayed, so
        // the pelvis is 3.6 cm off it and its leg turns.
        assert!(left < 1e-9, "{left}");
        assert!(right > 0.02, "{right}");
    }
}
