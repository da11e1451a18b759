//! The feet of a dynamic walk, with heel strike and toe off (Section 2.3.1's heel rocker and
//! push-off), the ZMP reference on them, and the upper body's counter-motion (Section 2.3.2).
//!
//! A step of the `side` foot ([`Footstep`]): in the double support before its lift-off, once
//! the other foot is flat, it rolls about its toe joint, heel up to `toe_off_rad` (toe off: the
//! toe joint stays on the ground, the passive toe flat); in single support it swings, its toe joint on a minimum-jerk
//! path forward and lifted by `swing_height_m`, its pitch turning to `heel_strike_rad` toe up;
//! it lands on its heel's back edge where that edge lies when the foot is flat, and rolls down
//! about it to flat in the first `heel_rocker_fraction` of the double support (heel strike,
//! then foot flat).

use super::DynamicParams;
use super::footsteps::Footstep;
use crate::math::{Axis, Pose, rotation};
use crate::model::RobotModel;
use alloc::vec::Vec;
use glam::{DVec2, DVec3};

/// How a foot touches the ground.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Contact {
    /// The whole sole.
    Flat,
    /// The heel's back edge (heel strike, rolling down).
    Heel,
    /// The toe (toe off: the foot rolls about the toe joint, the toe flat).
    Toe,
    /// Swinging.
    Air,
}

/// One foot at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootState {
    /// The foot's pose at its toe joint (the IK's target).
    pub pose: Pose,
    /// Its pitch [rad]: positive heel up, negative toe up.
    pub pitch_rad: f64,
    /// Its contact.
    pub contact: Contact,
    /// The toe joint is on the ground (standing, or rolling about it).
    pub toe_on_ground: bool,
    /// The passive toe's bend against the foot [rad]: the foot's pitch while it rolls about
    /// the toe (the toe flat on the ground), relaxing back to zero in the first part of the
    /// swing (its spring, Eq. 5.12), zero otherwise.
    pub toe_bend_rad: f64,
}

/// Share of the swing in which a lifted toe relaxes back to straight.
const TOE_RELAX: f64 = 0.3;

/// Minimum-jerk progress 0..1 (zero speed and acceleration at both ends).
pub(crate) fn min_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}

/// Smooth step 0..1 (zero speed at both ends).
pub(crate) fn smooth(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Where the right ankle's pitch axis lies in the foot frame, from the toe joint (the zero
/// posture, foot flat: the foot frame is the world's) [m]. The left foot mirrors it in y, which
/// a turn about y does not see.
fn ankle_in_foot(model: &RobotModel) -> DVec3 {
    let mut kin = crate::kinematics::KinematicsData::default();
    crate::kinematics::forward_kinematics(
        model,
        model.tree(crate::kinematics::Root::RightFoot),
        &Pose::default(),
        &[0.0; crate::model::NUM_JOINTS],
        &mut kin,
    );
    kin.joint_origin[2] - kin.joint_origin[0]
}

/// The feet's plan.
#[derive(Clone, Debug)]
pub struct FeetPlan {
    params: DynamicParams,
    steps: Vec<Footstep>,
    /// The heel's back edge, ahead of the toe joint (negative) [m].
    heel_back_x_m: f64,
    /// The sole's centre, ahead of the toe joint [m].
    sole_centre_x_m: f64,
    /// The ankle pitch axis's point in the foot frame, from the toe joint [m].
    ankle_in_foot_m: DVec3,
}

/// How far the ZMP travels along the stance sole in single support, behind and ahead of its
/// centre [m]: heel to toe, as a person's CoP (a gentle 6 cm of the 28 cm sole).
const ZMP_ROLL_M: (f64, f64) = (-0.02, 0.04);

impl FeetPlan {
    /// The feet of `steps` on `model`'s foot geometry.
    pub fn new(model: &RobotModel, params: &DynamicParams, steps: &[Footstep]) -> Self {
        let g = &model.params().foot;
        let heel_back = g.heel_centre_x_m - g.half_width_m;
        Self {
            params: params.clone(),
            steps: steps.to_vec(),
            heel_back_x_m: heel_back,
            sole_centre_x_m: 0.5 * (g.toe_front_x_m + heel_back),
            ankle_in_foot_m: ankle_in_foot(model),
        }
    }

    /// The heel-strike pitch of step `k` (toe up positive): none for the first, half step and
    /// the closing step, which set the foot down flat as a person starting and stopping does
    /// (with a heel strike, the half step's landing asks 2.7 deg more of the ankle than
    /// Table 7.2 has at 0.1 m/s, the closing step's 12 deg).
    fn heel_strike(&self, k: usize) -> f64 {
        if k == 0 || k + 1 == self.steps.len() {
            0.0
        } else {
            self.params.heel_strike_rad
        }
    }

    fn foot_y(&self, side: usize) -> f64 {
        if side == 0 {
            0.0
        } else {
            self.params.feet_distance_m
        }
    }

    /// The foot pitched by `pitch` about a pivot on the ground at `pivot` (world) that is the
    /// foot-frame point (`pivot_x`, 0, 0) ahead of the toe joint.
    fn pivoted(pivot: DVec3, pivot_x: f64, pitch: f64) -> Pose {
        let r = rotation(Axis::Y, pitch);
        Pose::new(r, pivot - r * DVec3::new(pivot_x, 0.0, 0.0))
    }

    /// Both feet at `t` (right, left).
    pub fn state(&self, t: f64) -> [FootState; 2] {
        core::array::from_fn(|side| self.foot(side, t))
    }

    fn foot(&self, side: usize, t: f64) -> FootState {
        let p = &self.params;
        let y = self.foot_y(side);
        let flat = |x: f64| FootState {
            pose: Pose::new(rotation(Axis::Y, 0.0), DVec3::new(x, y, 0.0)),
            pitch_rad: 0.0,
            contact: Contact::Flat,
            toe_on_ground: true,
            toe_bend_rad: 0.0,
        };
        let mut x = 0.0;
        let dsp = p.double_support_s();
        for (k_step, s) in self
            .steps
            .iter()
            .enumerate()
            .filter(|(_, s)| s.side == side)
        {
            let strike_rad = self.heel_strike(k_step);
            // The heel rises once the other foot has rolled down flat onto the ground: the rest
            // of the double support.
            let toe_off = (1.0 - p.heel_rocker_fraction) * dsp;
            let off_start = s.lift_s - toe_off;
            if t < off_start {
                return flat(x);
            }
            if t < s.lift_s {
                // Toe off: rolling about the toe joint.
                let pitch = p.toe_off_rad * smooth((t - off_start) / toe_off);
                return FootState {
                    pose: Self::pivoted(DVec3::new(x, y, 0.0), 0.0, pitch),
                    pitch_rad: pitch,
                    contact: if pitch > 0.0 {
                        Contact::Toe
                    } else {
                        Contact::Flat
                    },
                    toe_on_ground: true,
                    toe_bend_rad: pitch,
                };
            }
            let strike = Self::pivoted(
                DVec3::new(s.to_x_m + self.heel_back_x_m, y, 0.0),
                self.heel_back_x_m,
                -strike_rad,
            );
            if t < s.land_s {
                let tau = (t - s.lift_s) / (s.land_s - s.lift_s);
                let k = min_jerk(tau);
                let bump = libm::sin(core::f64::consts::PI * tau);
                let lift = p.swing_height_m * bump * bump;
                // The ankle travels (minimum jerk, lifted) and the foot turns about it, so a
                // change of pitch does not swing the whole leg up and down; toe down in
                // mid-swing by the step's extra pitch (sin^2: no jump of the rate at the ends).
                let start_pitch = p.toe_off_rad;
                let end_pitch = -strike_rad;
                let a0 = DVec3::new(s.from_x_m, y, 0.0)
                    + rotation(Axis::Y, start_pitch) * self.ankle_in_foot_m;
                let a1 = strike.translation + strike.rotation * self.ankle_in_foot_m;
                let sink = self.sink(s, strike_rad, tau);
                let ankle = a0 + (a1 - a0) * k + DVec3::new(0.0, 0.0, lift + sink);
                let pitch =
                    start_pitch * (1.0 - k) + end_pitch * k + p.swing_toe_down_rad * bump * bump;
                let r = rotation(Axis::Y, pitch);
                return FootState {
                    pose: Pose::new(r, ankle - r * self.ankle_in_foot_m),
                    pitch_rad: pitch,
                    contact: Contact::Air,
                    toe_on_ground: false,
                    toe_bend_rad: p.toe_off_rad * (1.0 - smooth(tau / TOE_RELAX)),
                };
            }
            let rocker = p.heel_rocker_fraction * dsp;
            if t < s.land_s + rocker {
                let pitch = -strike_rad * (1.0 - smooth((t - s.land_s) / rocker));
                return FootState {
                    pose: Self::pivoted(
                        DVec3::new(s.to_x_m + self.heel_back_x_m, y, 0.0),
                        self.heel_back_x_m,
                        pitch,
                    ),
                    pitch_rad: pitch,
                    contact: if pitch < 0.0 {
                        Contact::Heel
                    } else {
                        Contact::Flat
                    },
                    toe_on_ground: pitch >= 0.0,
                    toe_bend_rad: 0.0,
                };
            }
            x = s.to_x_m;
        }
        flat(x)
    }

    /// `foot` pitched a further `delta` [rad] (heel up positive) about its ankle, so that the
    /// leg above keeps its pose and only the ankle pitch moves, by `delta`
    /// ([`crate::trajectory::dynamic::DynamicParams::ankle_margin_rad`]); only a swinging
    /// foot (the front of the foot then hangs lower: the toe joint by about 0.13 m x `delta`).
    pub fn pitched_further(&self, foot: &FootState, delta: f64) -> FootState {
        if delta == 0.0 || foot.contact != Contact::Air {
            return *foot;
        }
        let ankle = foot.pose.translation + foot.pose.rotation * self.ankle_in_foot_m;
        let pitch = foot.pitch_rad + delta;
        let r = rotation(Axis::Y, pitch);
        FootState {
            pose: Pose::new(r, ankle - r * self.ankle_in_foot_m),
            pitch_rad: pitch,
            ..*foot
        }
    }

    /// The speed at which a step's heel comes down: `strike_speed_mps` for a heel strike;
    /// none for a step that sets its foot down flat (no rocker would carry the leg on, and
    /// the whole sole would stop at once).
    fn strike_speed(&self, strike_rad: f64) -> f64 {
        if strike_rad > 0.0 {
            self.params.strike_speed_mps
        } else {
            0.0
        }
    }

    /// The swing's extra height that makes the heel come down at [`Self::strike_speed`]:
    /// `v T tau^3 (1 - tau)` over the swing's time `T`, whose rate at touch-down (`tau` = 1)
    /// is `-v`, and which adds no position, rate or acceleration at lift-off. The foot's
    /// pitch rate is zero at touch-down, so the heel comes down as the ankle does.
    fn sink(&self, s: &Footstep, strike_rad: f64, tau: f64) -> f64 {
        let swing_s = s.land_s - s.lift_s;
        self.strike_speed(strike_rad) * swing_s * tau * tau * tau * (1.0 - tau)
    }

    /// The heel's back edge of `foot` in the world (where it strikes).
    pub fn heel(&self, foot: &FootState) -> DVec3 {
        foot.pose.translation + foot.pose.rotation * DVec3::new(self.heel_back_x_m, 0.0, 0.0)
    }

    /// The centre of a foot's sole standing with its toe joint at `x`.
    fn centre(&self, side: usize, x: f64) -> DVec2 {
        DVec2::new(x + self.sole_centre_x_m, self.foot_y(side))
    }

    /// The ZMP reference at `t`: between the feet at the start and the end, on the stance
    /// foot's sole in single support (heel to toe), moving from the rear foot to the front one
    /// in double support.
    pub fn zmp_reference(&self, t: f64) -> DVec2 {
        let p = &self.params;
        let mut x = [0.0f64; 2];
        let mid = |x: &[f64; 2]| (self.centre(0, x[0]) + self.centre(1, x[1])) * 0.5;
        let Some(first) = self.steps.first() else {
            return mid(&x);
        };
        let on = |side: usize, x: f64, tau: f64| {
            let c = self.centre(side, x);
            c + DVec2::new(ZMP_ROLL_M.0 + (ZMP_ROLL_M.1 - ZMP_ROLL_M.0) * tau, 0.0)
        };
        if t < first.lift_s {
            let stance = 1 - first.side;
            let to = on(stance, 0.0, 0.0);
            let shift_from = first.lift_s - p.start_s;
            return mid(&x).lerp(to, smooth((t - shift_from) / p.start_s));
        }
        for (k, s) in self.steps.iter().enumerate() {
            let stance = 1 - s.side;
            let ssp = s.land_s - s.lift_s;
            if t < s.land_s {
                return on(stance, x[stance], (t - s.lift_s) / ssp);
            }
            x[s.side] = s.to_x_m;
            let from = on(stance, x[stance], 1.0);
            match self.steps.get(k + 1) {
                Some(next) if t < next.lift_s => {
                    let to = on(s.side, x[s.side], 0.0);
                    return from.lerp(to, smooth((t - s.land_s) / (next.lift_s - s.land_s)));
                }
                Some(_) => {}
                None => {
                    let settle = 0.5 * p.stop_s;
                    return from.lerp(mid(&x), smooth((t - s.land_s) / settle));
                }
            }
        }
        mid(&x)
    }

    /// The pelvis yaw at `t` [rad]: the swinging side's hip forward, extreme at each heel
    /// strike (positive turns the right hip forward), zero standing.
    pub fn pelvis_yaw(&self, t: f64) -> f64 {
        let amplitude = self.params.pelvis_yaw_rad_per_mps * self.params.speed_mps;
        self.counter_phase(t) * amplitude
    }

    /// The arms' pitch at `t` [rad] for the right arm (the left one is its negative): in
    /// opposition to the legs, the right arm back (positive pitch) as the right foot strikes.
    pub fn arm_swing(&self, t: f64) -> f64 {
        let amplitude = self.params.arm_swing_rad_per_mps * self.params.speed_mps;
        self.counter_phase(t) * amplitude
    }

    /// +1 at a right heel strike, -1 at a left one, 0 standing; smooth between (the closing
    /// step returns to 0).
    fn counter_phase(&self, t: f64) -> f64 {
        let last = self.steps.len().saturating_sub(1);
        let target = |k: usize, s: &Footstep| {
            if k == last {
                0.0
            } else if s.side == 0 {
                1.0
            } else {
                -1.0
            }
        };
        let mut previous = (0.0, self.steps.first().map_or(0.0, |s| s.lift_s));
        for (k, s) in self.steps.iter().enumerate() {
            let value = target(k, s);
            if t < s.land_s {
                let tau = (t - previous.1) / (s.land_s - previous.1);
                return previous.0 + (value - previous.0) * smooth(tau);
            }
            previous = (value, s.land_s);
        }
        previous.0
    }
}
