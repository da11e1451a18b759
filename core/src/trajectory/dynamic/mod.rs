//! Dynamic gait generation (issue 21; beyond the thesis, whose gait is static, Chapter 7):
//! a walk at a commanded speed with heel strike and toe off, from standing to standing.
//!
//! The pieces, each its own file:
//! - [`footsteps`]: the footstep plan for the speed (step time and length as functions of
//!   speed, [`DynamicParams::step_time_s`]);
//! - a ZMP reference on the footsteps: on the stance foot in single support, moving from the
//!   rear foot to the front one in double support;
//! - [`preview`]: the CoM from the ZMP reference by preview control on the cart-table model
//!   (Kajita et al. 2003);
//! - [`swing`]: the feet: toe off (the rear foot rolls about its toe joint through double
//!   support), the swing, heel strike (the front foot lands on its heel, toe up, and rolls
//!   down to flat);
//! - the posture by the thesis's closed-form IK ([`crate::ik`]): the pelvis placed so that the
//!   multibody CoM follows the planned one, pelvis yaw with the swing leg and the torso and arms
//!   counter-rotating (Section 2.3.2);
//! - the check ([`DynamicPlan::evaluate`]): the multibody ZMP of the planned motion (Eq. 2.9
//!   with every link's mass and rotational inertia) against the support polygon of the feet's
//!   contacts, and the joint limits of Table 7.2.
//!
//! Frames: the gait's world (x forward, y left, z up), the right foot's toe joint at the origin
//! at the start, the left one `feet_distance_m` to its left.

pub mod footsteps;
pub mod preview;
pub mod swing;

use crate::ik::{IkError, PostureIk, PostureTarget};
use crate::kinematics::{JointVector, KinematicsData, Root, center_of_mass, forward_kinematics};
use crate::math::{Axis, Pose, rotation};
use crate::model::{
    LINK_LEFT_FOOT, LINK_LEFT_TOE, LINK_RIGHT_FOOT, LINK_RIGHT_TOE, NUM_JOINTS, NUM_LINKS,
    RobotModel, TOE_JOINTS,
};
use crate::support::ConvexPolygon;
use alloc::vec::Vec;
use footsteps::Footstep;
use glam::{DMat3, DVec2, DVec3};
use preview::{PreviewGains, PreviewSettings};
use serde::{Deserialize, Serialize};

/// The dynamic gait's parameters. Defaults: 0.2 m/s, 20 steps, the static gait's feet
/// distance (Table 7.3), values of human walking scaled to the robot where the thesis is
/// silent (each field says why).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DynamicParams {
    /// Commanded walking speed [m/s] (the requirement, thesis line ~259: at least 1 m/s;
    /// 0.2 by default, the fastest the `dynamic` closed loop walks over seeds:
    /// docs/dynamic.md).
    pub speed_mps: f64,
    /// Steps from standing to standing, the first a half step and the last the closing step.
    pub steps: usize,
    /// Step time at a standstill [s]: the cadence law of [`Self::step_time_s`] starts here
    /// (0.85 s, about 70 steps/min, a person's slow walk).
    pub step_time_at_rest_s: f64,
    /// How much shorter a step gets per m/s of speed [s per m/s] (0.3: a person's cadence
    /// rises from about 70 to 110 steps/min between 0.3 and 1.2 m/s; larger values take
    /// shorter steps, which the rear leg can reach at higher speeds: docs/dynamic.md).
    pub step_time_per_mps_s: f64,
    /// Shortest step time [s] (0.55 s, about 110 steps/min).
    pub step_time_min_s: f64,
    /// Double support as a fraction of a step (a person: about 0.2 at 1.2 m/s, 10 % of the
    /// cycle per double support; Section 2.3).
    pub double_support_fraction: f64,
    /// Standing in double support before the first lift-off, the ZMP moving onto the first
    /// stance foot [s].
    pub start_s: f64,
    /// Standing after the closing step, the ZMP moving back between the feet [s].
    pub stop_s: f64,
    /// Distance between the feet's centre lines [m] (Table 7.3's 0.234 m).
    pub feet_distance_m: f64,
    /// Pelvis centre height [m] (0.80, within the static gait's 0.78-0.81 m: lower, the knees
    /// bend more and the stance ankle's dorsiflexion passes Table 7.2's limit sooner; higher,
    /// the rear leg cannot reach a 0.23 m step, the ankle-hip distance being at most 0.68 m:
    /// docs/dynamic.md).
    pub pelvis_height_m: f64,
    /// Swing foot lift above its straight path [m] (4 cm: with the 0.1 rad toe-down it keeps
    /// the passive toe off the ground in closed loop; each centimetre more folds the knee and
    /// asks more of the ankle).
    pub swing_height_m: f64,
    /// Foot pitch at heel strike, toe up [rad] (a person: about 0.2-0.3 rad; 0.15 here, the
    /// robot's ankle pitch limit being 23.7 deg, Table 7.2).
    pub heel_strike_rad: f64,
    /// Foot pitch at toe off, heel up [rad].
    pub toe_off_rad: f64,
    /// Extra pitch of the swing foot at mid-swing [rad], toe down positive, the foot turning
    /// about its ankle (0.1: the knee folds to lift the foot, and a level foot needs more
    /// ankle than Table 7.2's limit; at 0.25 the passive toe, relaxed straight, drags over
    /// the ground in closed loop and the robot falls within two steps: docs/dynamic.md).
    pub swing_toe_down_rad: f64,
    /// Share of the double support in which the front foot rolls from its heel to flat; the
    /// rear foot's toe off takes the rest.
    pub heel_rocker_fraction: f64,
    /// How close a swinging foot's ankle pitch may come to Table 7.2's limits [rad]
    /// (negative, the default: no limit, the plan as it was). Where the planned swing would
    /// bring it closer, the foot pitches further heel up about its ankle, faded in after
    /// lift-off and out before touch-down (20 ms each). In the early swing the trailing
    /// shank leans forward over a foot still heel up from the toe off, and the ankle's dorsal
    /// limit (25.67 deg) is passed: by 1.3 deg at 0.2 m/s and 3.2 deg at 0.3 m/s. The price
    /// is the front of the foot hanging lower (the toe joint by about 0.13 m per radian). In
    /// closed loop (seeds 1-10 x 250/400/500 Hz) 2 deg keeps the 0.2 m/s walk within 0.2 deg
    /// of the limits where it otherwise goes 2.4-2.9 deg past, with no falls either way;
    /// at 0.25 m/s one walk of 30 falls, and at 0.3 m/s all do (docs/dynamic.md).
    pub ankle_margin_rad: f64,
    /// Speed at which a heel-striking swing foot comes down onto the ground [m/s] (0: it
    /// arrives at rest, as the plan always did; the first and the closing step, which set the
    /// foot down flat, always do). In closed loop at 0.2 m/s a foot planned to arrive at rest
    /// touches down 32-86 ms late on average (worst 150 ms; seeds 1-5, 250-500 Hz), because a
    /// few millimetres of tracking error take the plan's slowest part; 0.1 brings that to
    /// 6-31 ms (worst 104), but the leg then stops at once at touch-down, which moves the
    /// multibody ZMP out of the support at 0.3 m/s. So 0 by default, a slider to try
    /// (docs/dynamic.md).
    pub strike_speed_mps: f64,
    /// Arm swing amplitude per speed [rad per m/s] (in opposition to the legs).
    pub arm_swing_rad_per_mps: f64,
    /// Pelvis yaw amplitude per speed [rad per m/s] (the swing side's hip forward; the torso
    /// counter-rotates, staying facing forward).
    pub pelvis_yaw_rad_per_mps: f64,
    /// Planning rate [Hz] (the thesis's control rate).
    pub rate_hz: f64,
    /// Passes of the second-stage correction (Kajita 2003): the CoM re-planned against the
    /// multibody ZMP's error.
    pub correction_passes: usize,
    /// Preview horizon [s] (2 s: the gains on the future fall to 0.2 % of the first within
    /// it at the CoM's 0.67 m and 250 Hz).
    pub preview_s: f64,
}

impl Default for DynamicParams {
    fn default() -> Self {
        Self {
            speed_mps: 0.2,
            steps: 20,
            step_time_at_rest_s: 0.85,
            step_time_per_mps_s: 0.3,
            step_time_min_s: 0.55,
            double_support_fraction: 0.3,
            start_s: 1.0,
            stop_s: 1.5,
            feet_distance_m: 0.012 + 0.280 + 0.012 - 0.07,
            pelvis_height_m: 0.80,
            swing_height_m: 0.04,
            heel_strike_rad: 0.1,
            toe_off_rad: 0.1,
            swing_toe_down_rad: 0.1,
            heel_rocker_fraction: 0.4,
            ankle_margin_rad: -1.0,
            strike_speed_mps: 0.0,
            arm_swing_rad_per_mps: 0.3,
            pelvis_yaw_rad_per_mps: 0.08,
            rate_hz: 250.0,
            preview_s: 2.0,
            correction_passes: 2,
        }
    }
}

impl DynamicParams {
    /// Step time [s] at the commanded speed: `step_time_at_rest_s` less `step_time_per_mps_s`
    /// per m/s, never below `step_time_min_s` (by default 0.85 s slowly down to 0.55 s at
    /// 1 m/s and above; a person's cadence rises from about 70 to 110 steps/min between 0.3
    /// and 1.2 m/s).
    pub fn step_time_s(&self) -> f64 {
        let rest = self.step_time_at_rest_s;
        // `min`: unvalidated parameters with the floor above the start must not make clamp panic.
        (rest - self.step_time_per_mps_s * self.speed_mps)
            .clamp(self.step_time_min_s.min(rest), rest)
    }

    /// Step length [m]: speed times step time.
    pub fn step_length_m(&self) -> f64 {
        self.speed_mps * self.step_time_s()
    }

    /// Single support per step [s].
    pub fn single_support_s(&self) -> f64 {
        (1.0 - self.double_support_fraction) * self.step_time_s()
    }

    /// Double support per step [s].
    pub fn double_support_s(&self) -> f64 {
        self.double_support_fraction * self.step_time_s()
    }

    /// The first lift-off [s]: the robot stands still for the preview horizon (so the
    /// preview controller's anticipation starts from rest, not with a jerk at t = 0), then
    /// shifts its ZMP onto the first stance foot for `start_s`.
    pub fn first_lift_s(&self) -> f64 {
        self.preview_s + self.start_s
    }

    /// The walk's length [s]: standing, the start, the steps, stop.
    pub fn duration_s(&self) -> f64 {
        self.first_lift_s() + self.steps as f64 * self.step_time_s() + self.stop_s
    }

    /// Checks the values; the field named on a bad one.
    pub fn validate(&self) -> Result<(), DynamicError> {
        let bad = |field: &'static str, why: &'static str| Err(DynamicError::Param { field, why });
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(positive(self.speed_mps) && self.speed_mps <= 2.0) {
            return bad("speed_mps", "must be in (0, 2] m/s");
        }
        if !(2..=200).contains(&self.steps) {
            return bad("steps", "must be 2..=200");
        }
        if !(self.step_time_at_rest_s.is_finite()
            && (0.2..=3.0).contains(&self.step_time_at_rest_s))
        {
            return bad("step_time_at_rest_s", "must be in [0.2, 3] s");
        }
        if !(self.step_time_min_s.is_finite()
            && self.step_time_min_s >= 0.2
            && self.step_time_min_s <= self.step_time_at_rest_s)
        {
            return bad("step_time_min_s", "must be in [0.2 s, step_time_at_rest_s]");
        }
        if !(self.step_time_per_mps_s.is_finite()
            && (0.0..=3.0).contains(&self.step_time_per_mps_s))
        {
            return bad("step_time_per_mps_s", "must be in [0, 3] s per m/s");
        }
        if !(self.double_support_fraction > 0.05 && self.double_support_fraction < 0.6) {
            return bad("double_support_fraction", "must be in (0.05, 0.6)");
        }
        for (field, v) in [
            ("start_s", self.start_s),
            ("stop_s", self.stop_s),
            ("feet_distance_m", self.feet_distance_m),
            ("pelvis_height_m", self.pelvis_height_m),
            ("rate_hz", self.rate_hz),
            ("preview_s", self.preview_s),
        ] {
            if !positive(v) {
                return bad(field, "must be finite and > 0");
            }
        }
        for (field, v) in [
            ("swing_height_m", self.swing_height_m),
            ("heel_strike_rad", self.heel_strike_rad),
            ("toe_off_rad", self.toe_off_rad),
            ("strike_speed_mps", self.strike_speed_mps),
            ("arm_swing_rad_per_mps", self.arm_swing_rad_per_mps),
            ("pelvis_yaw_rad_per_mps", self.pelvis_yaw_rad_per_mps),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return bad(field, "must be in [0, 1]");
            }
        }
        if !(self.swing_toe_down_rad.is_finite() && self.swing_toe_down_rad.abs() <= 1.0) {
            return bad("swing_toe_down_rad", "must be in [-1, 1]");
        }
        if !(self.ankle_margin_rad.is_finite() && self.ankle_margin_rad <= 0.2) {
            return bad("ankle_margin_rad", "must be finite and at most 0.2 rad");
        }
        if !(self.heel_rocker_fraction > 0.0 && self.heel_rocker_fraction <= 1.0) {
            return bad("heel_rocker_fraction", "must be in (0, 1]");
        }
        if !(100.0..=2000.0).contains(&self.rate_hz) {
            return bad("rate_hz", "must be 100..=2000 Hz");
        }
        Ok(())
    }
}

/// Why no dynamic plan.
#[derive(Clone, Debug, PartialEq)]
pub enum DynamicError {
    /// A parameter out of range: its field and why.
    Param {
        /// The field.
        field: &'static str,
        /// Why.
        why: &'static str,
    },
    /// The preview controller's gains.
    Preview(&'static str),
    /// The IK failed at a time.
    Ik {
        /// When [s].
        time_s: f64,
        /// Why.
        error: IkError,
    },
    /// The model's legs are not the closed form's geometry.
    Geometry(&'static str),
}

impl core::fmt::Display for DynamicError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DynamicError::Param { field, why } => write!(f, "dynamic gait: {field} {why}"),
            DynamicError::Preview(why) => write!(f, "dynamic gait: preview control: {why}"),
            DynamicError::Ik { time_s, error } => {
                write!(f, "dynamic gait: IK at t = {time_s:.3} s: {error}")
            }
            DynamicError::Geometry(why) => write!(f, "dynamic gait: {why}"),
        }
    }
}

/// One sample of the dynamic plan.
#[derive(Clone, Debug, PartialEq)]
pub struct DynamicSample {
    /// Time [s].
    pub time_s: f64,
    /// Joint angles [rad] (the passive toes at the angle that keeps a rolling foot's toe
    /// flat on the ground).
    pub q: JointVector,
    /// Pelvis pose in the world.
    pub pelvis: Pose,
    /// The feet (right, left): pose at the toe joint and contact.
    pub feet: [swing::FootState; 2],
    /// The ZMP reference (x, y) [m].
    pub zmp_ref: DVec2,
    /// The cart-table model's CoM (planned) [m].
    pub com_plan: DVec3,
    /// The cart-table model's ZMP [m].
    pub zmp_cart: DVec2,
    /// The multibody CoM of the posture [m].
    pub com: DVec3,
}

/// A planned dynamic walk.
#[derive(Clone, Debug)]
pub struct DynamicPlan {
    model: RobotModel,
    params: DynamicParams,
    steps: Vec<Footstep>,
    samples: Vec<DynamicSample>,
}

/// Fixed-point passes of the pelvis placement at most.
const OFFSET_PASSES: usize = 8;

/// Passes of the ankle-limit pitch at most ([`DynamicParams::ankle_margin_rad`]; the ankle
/// follows the foot's pitch one to one, and the CoM's small shift leaves a little for a
/// second pass).
const ANKLE_PASSES: usize = 3;

/// Half the width of the ankle-limit pitch's smoothing windows [s] (its fades take two of
/// them: 20 ms). Short on purpose: in closed loop at 0.25 m/s, 40 ms windows (the pitch
/// spread further into the late swing and faded out just before touch-down) fell at 25 of
/// 30 points, 20 ms at 4 and 10 ms at 1 (docs/dynamic.md).
const ANKLE_SMOOTHING_S: f64 = 0.01;

/// The ankle pitch joints (right, left), 0-based (thesis joints 3 and 12).
const ANKLE_PITCH: [usize; 2] = [2, 11];

/// Whether foot `side` may pitch further: only in the air. A foot on the ground is held by
/// the ZMP plan: a stance heel rising in single support would take away the sole under the
/// ZMP, which runs there 2 cm behind to 4 cm ahead of the sole's centre; a rear foot rolling
/// further about its toe in double support straightens the leg, which is at its reach.
fn can_pitch_further(feet: &[swing::FootState; 2], side: usize) -> bool {
    feet[side].contact == swing::Contact::Air
}

/// 0 where foot `side` cannot pitch further, rising smoothly (zero slope at both ends) to 1
/// within `ramp` samples of it.
fn in_the_air_envelope(samples: &[DynamicSample], side: usize, ramp: usize) -> Vec<f64> {
    let n = samples.len();
    // The distance to the nearest sample on the ground, in samples, first looking back,
    // then ahead.
    let mut out = alloc::vec![f64::INFINITY; n];
    for pass in 0..2 {
        let mut since = f64::INFINITY;
        for i in 0..n {
            let k = if pass == 0 { i } else { n - 1 - i };
            since = if can_pitch_further(&samples[k].feet, side) {
                since + 1.0
            } else {
                0.0
            };
            out[k] = out[k].min(since);
        }
    }
    for v in out.iter_mut() {
        *v = swing::smooth(*v / ramp.max(1) as f64);
    }
    out
}

/// The largest value (`mean` false) or the mean (`mean` true) within `radius` samples of
/// each sample (shorter windows at the ends).
fn running(x: &[f64], radius: usize, mean: bool) -> Vec<f64> {
    let mut out = alloc::vec![0.0; x.len()];
    for (k, v) in out.iter_mut().enumerate() {
        let window = &x[k.saturating_sub(radius)..(k + radius + 1).min(x.len())];
        let mut acc = 0.0f64;
        for w in window {
            acc = if mean { acc + w } else { acc.max(*w) };
        }
        *v = if mean { acc / window.len() as f64 } else { acc };
    }
    out
}

/// Which way each ankle pitch joint moves as its foot pitches heel up about it (+1 or -1:
/// the joint's axis in the pelvis-rooted tree against the world's y), from the standing
/// posture `q0` (the foot's turn when the joint alone moves).
fn ankle_rates(model: &RobotModel, q0: &JointVector) -> [f64; 2] {
    let mut kin = KinematicsData::default();
    let mut foot_rotation = |q: &JointVector, side: usize| {
        forward_kinematics(
            model,
            model.tree(Root::Pelvis),
            &Pose::default(),
            q,
            &mut kin,
        );
        kin.link_rotation[if side == 0 {
            LINK_RIGHT_FOOT
        } else {
            LINK_LEFT_FOOT
        }]
    };
    core::array::from_fn(|side| {
        let before = foot_rotation(q0, side);
        let mut q = *q0;
        q[ANKLE_PITCH[side]] += 0.01;
        let turn = foot_rotation(&q, side) * before.transpose();
        // A turn about y by a small angle a: sin a = (R_xz - R_zx) / 2, heel up positive.
        libm::copysign(1.0, turn.z_axis.x - turn.x_axis.z)
    })
}

impl DynamicPlan {
    /// Plans the walk of `params` on `model`.
    pub fn new(model: &RobotModel, params: &DynamicParams) -> Result<Self, DynamicError> {
        params.validate()?;
        let ik = PostureIk::new(model).map_err(|e| DynamicError::Geometry(e.0))?;
        let steps = footsteps::plan(params);
        let feet = swing::FeetPlan::new(model, params, &steps);
        let dt = 1.0 / params.rate_hz;
        let n = libm::ceil(params.duration_s() / dt) as usize + 1;
        let times: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let zmp_ref: Vec<DVec2> = times.iter().map(|&t| feet.zmp_reference(t)).collect();
        let mut kin = KinematicsData::default();
        // The CoM's height and offset from the pelvis in the standing posture.
        let stand = feet.state(0.0);
        let standing = |pelvis: DVec3| PostureTarget {
            right_foot: stand[0].pose,
            left_foot: stand[1].pose,
            pelvis: Pose::new(DMat3::IDENTITY, pelvis),
            torso_rotation: DMat3::IDENTITY,
            arm_pitch_rad: [0.0, 0.0],
        };
        let mid = DVec3::new(
            zmp_ref[0].x,
            0.5 * params.feet_distance_m,
            params.pelvis_height_m,
        );
        let q0 = ik
            .solve(&standing(mid))
            .map_err(|error| DynamicError::Ik { time_s: 0.0, error })?;
        forward_kinematics(
            model,
            model.tree(Root::Pelvis),
            &Pose::new(DMat3::IDENTITY, mid),
            &q0,
            &mut kin,
        );
        let com0 = center_of_mass(model, &kin);
        let signs = toe_signs(model, &q0, &Pose::new(DMat3::IDENTITY, mid));
        let settings = PreviewSettings {
            dt_s: dt,
            com_height_m: com0.z,
            gravity_mps2: model.gravity(),
            preview_s: params.preview_s,
            q_error: 1.0,
            r_jerk: 1e-6,
        };
        let gains = PreviewGains::new(&settings).map_err(|e| DynamicError::Preview(e.0))?;
        let xs: Vec<f64> = zmp_ref.iter().map(|p| p.x).collect();
        let ys: Vec<f64> = zmp_ref.iter().map(|p| p.y).collect();
        let cart_x = gains.track([xs[0], 0.0, 0.0], &xs);
        let cart_y = gains.track([ys[0], 0.0, 0.0], &ys);
        let mut com_xy: Vec<DVec2> = (0..n)
            .map(|k| DVec2::new(cart_x[k].com[0], cart_y[k].com[0]))
            .collect();
        let zmp_cart: Vec<DVec2> = (0..n)
            .map(|k| DVec2::new(cart_x[k].zmp, cart_y[k].zmp))
            .collect();
        let postures = Postures {
            model,
            ik: &ik,
            feet: &feet,
            signs,
            q0,
            offset0: com0 - mid,
            pelvis_height_m: params.pelvis_height_m,
            com_height_m: com0.z,
            ankle_margin_rad: params.ankle_margin_rad,
            ankle_rate: ankle_rates(model, &q0),
            smoothing_samples: libm::round(ANKLE_SMOOTHING_S * params.rate_hz) as usize,
        };
        let mut pitch = PitchedFeet::default();
        let mut samples = postures.solve(&times, &com_xy, &zmp_ref, &zmp_cart, &mut pitch)?;
        // Kajita et al. 2003's second stage: the cart-table model ignores the swinging legs'
        // dynamics, so the multibody ZMP strays from the plan; preview control on the error
        // (the reference: minus it) shifts the CoM so that the multibody ZMP comes back.
        for _ in 0..params.correction_passes {
            let zmp = multibody_zmp(model, &samples, params.rate_hz);
            let error: Vec<DVec2> = zmp.iter().zip(&zmp_ref).map(|(p, r)| *p - *r).collect();
            let ex: Vec<f64> = error.iter().map(|e| -e.x).collect();
            let ey: Vec<f64> = error.iter().map(|e| -e.y).collect();
            let (dx, dy) = (gains.track([0.0; 3], &ex), gains.track([0.0; 3], &ey));
            for k in 0..n {
                com_xy[k] += DVec2::new(dx[k].com[0], dy[k].com[0]);
            }
            samples = postures.solve(&times, &com_xy, &zmp_ref, &zmp_cart, &mut pitch)?;
        }
        Ok(Self {
            model: model.clone(),
            params: params.clone(),
            steps,
            samples,
        })
    }

    /// The model it was planned on.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The parameters.
    pub fn params(&self) -> &DynamicParams {
        &self.params
    }

    /// The footsteps.
    pub fn steps(&self) -> &[Footstep] {
        &self.steps
    }

    /// The samples at the planning rate.
    pub fn samples(&self) -> &[DynamicSample] {
        &self.samples
    }

    /// Index of the sample nearest time `t` (the first before the start, the last after
    /// the end).
    pub fn index_at(&self, t: f64) -> usize {
        let k = libm::round(t * self.params.rate_hz).max(0.0) as usize;
        k.min(self.samples.len().saturating_sub(1))
    }

    /// Places the links of sample `s` (forward kinematics from its pelvis).
    pub fn place(&self, s: &DynamicSample, kin: &mut KinematicsData) {
        let tree = self.model.tree(Root::Pelvis);
        forward_kinematics(&self.model, tree, &s.pelvis, &s.q, kin);
    }

    /// Checks the plan on `model`: the multibody ZMP against the contacts' support polygon,
    /// the cart-table model's ZMP tracking, and the joint limits.
    pub fn evaluate(&self, model: &RobotModel) -> DynamicEvaluation {
        let zmp = multibody_zmp(model, &self.samples, self.params.rate_hz);
        let mut worst_margin = (f64::INFINITY, 0.0);
        let mut tracking = 0.0f64;
        let mut limit = (f64::INFINITY, 0usize, 0.0);
        for (s, p) in self.samples.iter().zip(&zmp) {
            let hull = support_polygon(model, &s.feet);
            let m = hull.signed_distance(*p);
            if m < worst_margin.0 {
                worst_margin = (m, s.time_s);
            }
            tracking = tracking.max((s.zmp_cart - s.zmp_ref).length());
            for j in 0..NUM_JOINTS {
                if TOE_JOINTS.contains(&j) {
                    continue;
                }
                let d = (s.q[j] - model.lower_rad[j]).min(model.upper_rad[j] - s.q[j]);
                if d < limit.0 {
                    limit = (d, j + 1, s.time_s);
                }
            }
        }
        DynamicEvaluation {
            zmp_margin_m: worst_margin.0,
            zmp_margin_at_s: worst_margin.1,
            cart_tracking_m: tracking,
            joint_limit_margin_rad: limit.0,
            joint_limit_joint: limit.1,
            joint_limit_at_s: limit.2,
            multibody_zmp: zmp,
        }
    }
}

/// The feet's further pitch that keeps the ankles inside their limits, carried from one CoM
/// pass to the next ([`DynamicParams::ankle_margin_rad`]).
#[derive(Default)]
struct PitchedFeet {
    /// Applied, per sample (right, left) [rad].
    further: Vec<[f64; 2]>,
    /// Needed pointwise, before the smoothing [rad].
    needed: Vec<[f64; 2]>,
}

/// What placing the posture on a CoM path needs.
struct Postures<'a> {
    model: &'a RobotModel,
    ik: &'a PostureIk,
    feet: &'a swing::FeetPlan,
    signs: [f64; 2],
    q0: JointVector,
    offset0: DVec3,
    pelvis_height_m: f64,
    com_height_m: f64,
    /// [`DynamicParams::ankle_margin_rad`].
    ankle_margin_rad: f64,
    /// How each ankle pitch joint moves per radian of its foot's pitch (heel up) [rad/rad].
    ankle_rate: [f64; 2],
    /// Half the width of the further pitch's smoothing windows [samples].
    smoothing_samples: usize,
}

impl Postures<'_> {
    /// The posture at each time with the multibody CoM on `com_xy`: the feet from the plan,
    /// the pelvis where the CoM lands on the path (fixed-point passes on the CoM's offset from
    /// the pelvis until it moves less than a micrometre; it changes slowly, so from the
    /// previous sample's one or two passes do).
    fn solve(
        &self,
        times: &[f64],
        com_xy: &[DVec2],
        zmp_ref: &[DVec2],
        zmp_cart: &[DVec2],
        pitch: &mut PitchedFeet,
    ) -> Result<Vec<DynamicSample>, DynamicError> {
        if self.ankle_margin_rad < 0.0 {
            return self.solve_with(times, com_xy, zmp_ref, zmp_cart, &[]);
        }
        let n = times.len();
        if pitch.further.len() != n {
            *pitch = PitchedFeet {
                further: alloc::vec![[0.0; 2]; n],
                needed: alloc::vec![[0.0; 2]; n],
            };
        }
        // The last CoM pass's pitch first; should the new CoM put a leg out of reach with it
        // (the stance leg comes within 0.1 mm of its reach at 0.1 m/s), the plan's own feet.
        let mut samples = match self.solve_with(times, com_xy, zmp_ref, zmp_cart, &pitch.further) {
            Ok(samples) => samples,
            Err(_) => {
                pitch.further.iter_mut().for_each(|f| *f = [0.0; 2]);
                pitch.needed.iter_mut().for_each(|f| *f = [0.0; 2]);
                self.solve_with(times, com_xy, zmp_ref, zmp_cart, &[])?
            }
        };
        // The ankle's excess is met pointwise, then spread smoothly; a second pass adds what
        // the pelvis's shift with the CoM left. A later call (the CoM corrected) starts from
        // this one's pitch.
        for _ in 0..ANKLE_PASSES {
            let mut any = false;
            for (k, s) in samples.iter().enumerate() {
                for side in 0..2 {
                    // What this sample needs, given what it has (where the pitch fades in
                    // or out it has less than it asked, and asking again must not grow).
                    let d = self.further_pitch_needed(s, side);
                    let need = &mut pitch.needed[k][side];
                    if d > 1e-5 && pitch.further[k][side] + d > *need {
                        *need = pitch.further[k][side] + d;
                        any = true;
                    }
                }
            }
            if !any {
                break;
            }
            let spread = self.smoothed(&pitch.needed, &samples);
            // A pitch the pelvis's shift puts out of a leg's reach ends the passes; the check
            // then reports what is left.
            let Ok(again) = self.solve_with(times, com_xy, zmp_ref, zmp_cart, &spread) else {
                break;
            };
            pitch.further = spread;
            samples = again;
        }
        Ok(samples)
    }

    /// The further heel-up pitch [rad] that brings sample `s`'s ankle pitch on `side` back to
    /// `ankle_margin_rad` inside Table 7.2's range (0 inside it, for a foot on the ground,
    /// and toward the other limit: heel up only, the trailing leg's dorsiflexion being what
    /// reaches a limit).
    fn further_pitch_needed(&self, s: &DynamicSample, side: usize) -> f64 {
        if !can_pitch_further(&s.feet, side) {
            return 0.0;
        }
        let j = ANKLE_PITCH[side];
        let m = self.ankle_margin_rad;
        let (hi, lo) = (self.model.upper_rad[j] - m, self.model.lower_rad[j] + m);
        let rate = self.ankle_rate[side];
        let d = if s.q[j] > hi {
            (hi - s.q[j]) / rate
        } else if s.q[j] < lo {
            (lo - s.q[j]) / rate
        } else {
            0.0
        };
        d.max(0.0)
    }

    /// `needed` spread over time without falling below it anywhere (a running maximum over
    /// twice the window, then two running means over it), faded in after lift-off and out
    /// before touch-down over twice the window, so that the pitch never jumps (where the
    /// ankle is already past the margin at lift-off, the margin is met once the fade is
    /// done).
    fn smoothed(&self, needed: &[[f64; 2]], samples: &[DynamicSample]) -> Vec<[f64; 2]> {
        let h = self.smoothing_samples;
        let mut out = alloc::vec![[0.0; 2]; needed.len()];
        for side in 0..2 {
            let envelope = in_the_air_envelope(samples, side, 2 * h);
            let mut part = alloc::vec![0.0; needed.len()];
            for (p, n) in part.iter_mut().zip(needed) {
                *p = n[side];
            }
            let spread = running(&running(&running(&part, 2 * h, false), h, true), h, true);
            for (k, v) in spread.iter().enumerate() {
                out[k][side] = v * envelope[k];
            }
        }
        out
    }

    /// [`Self::solve`] with each foot pitched by `further` (empty: as planned). Not inlined:
    /// each of its callers would carry a copy of the posture loop into the page's wasm.
    #[inline(never)]
    fn solve_with(
        &self,
        times: &[f64],
        com_xy: &[DVec2],
        zmp_ref: &[DVec2],
        zmp_cart: &[DVec2],
        further: &[[f64; 2]],
    ) -> Result<Vec<DynamicSample>, DynamicError> {
        let (model, ik) = (self.model, self.ik);
        let mut kin = KinematicsData::default();
        let mut offset = self.offset0;
        let mut samples = Vec::with_capacity(times.len());
        for (k, &t) in times.iter().enumerate() {
            let com_plan = DVec3::new(com_xy[k].x, com_xy[k].y, self.com_height_m);
            let mut state = self.feet.state(t);
            if let Some(f) = further.get(k) {
                state =
                    core::array::from_fn(|side| self.feet.pitched_further(&state[side], f[side]));
            }
            let yaw = self.feet.pelvis_yaw(t);
            let arm = self.feet.arm_swing(t);
            let mut q = self.q0;
            let mut pelvis = Pose::default();
            for _ in 0..OFFSET_PASSES {
                let before = offset;
                let centre = DVec3::new(
                    com_plan.x - offset.x,
                    com_plan.y - offset.y,
                    self.pelvis_height_m,
                );
                pelvis = Pose::new(rotation(Axis::Z, yaw), centre);
                let target = PostureTarget {
                    right_foot: state[0].pose,
                    left_foot: state[1].pose,
                    pelvis,
                    torso_rotation: DMat3::IDENTITY,
                    arm_pitch_rad: [arm, -arm],
                };
                q = ik
                    .solve(&target)
                    .map_err(|error| DynamicError::Ik { time_s: t, error })?;
                level_toes(&mut q, &state, &self.signs);
                forward_kinematics(model, model.tree(Root::Pelvis), &pelvis, &q, &mut kin);
                offset = center_of_mass(model, &kin) - centre;
                if (offset - before).truncate().length() < 1e-6 {
                    break;
                }
            }
            samples.push(DynamicSample {
                time_s: t,
                q,
                pelvis,
                feet: state,
                zmp_ref: zmp_ref[k],
                com_plan,
                zmp_cart: zmp_cart[k],
                com: center_of_mass(model, &kin),
            });
        }
        Ok(samples)
    }
}

/// What [`DynamicPlan::evaluate`] finds.
#[derive(Clone, Debug, PartialEq)]
pub struct DynamicEvaluation {
    /// The smallest signed distance of the multibody ZMP to the support polygon's edge
    /// (positive inside) [m] (the first and last two samples take their neighbours' ZMP:
    /// central differences need both sides).
    pub zmp_margin_m: f64,
    /// When [s].
    pub zmp_margin_at_s: f64,
    /// The largest distance of the cart-table model's ZMP from its reference [m].
    pub cart_tracking_m: f64,
    /// The smallest distance of an actuated joint to its limit (Table 7.2) [rad].
    pub joint_limit_margin_rad: f64,
    /// Which joint (thesis number).
    pub joint_limit_joint: usize,
    /// When [s].
    pub joint_limit_at_s: f64,
    /// The multibody ZMP of each sample [m].
    pub multibody_zmp: Vec<DVec2>,
}

/// The sign of each passive toe's angle that keeps the toe flat when its foot pitches heel up
/// (found once on the standing posture `q`: the sign that brings the toe's x axis back to
/// the ground when the foot is pitched by a test angle).
fn toe_signs(model: &RobotModel, q: &JointVector, pelvis: &Pose) -> [f64; 2] {
    let mut kin = KinematicsData::default();
    let test = 0.2;
    core::array::from_fn(|side| {
        let toe_link = if side == 0 {
            LINK_RIGHT_TOE
        } else {
            LINK_LEFT_TOE
        };
        let mut tilt = |sign: f64| {
            let mut q = *q;
            q[TOE_JOINTS[side]] = sign * test;
            forward_kinematics(model, model.tree(Root::Pelvis), pelvis, &q, &mut kin);
            // The toe relative to its foot: pitched by the toe joint alone.
            let foot = kin.link_rotation[if side == 0 {
                LINK_RIGHT_FOOT
            } else {
                LINK_LEFT_FOOT
            }];
            let toe = foot.transpose() * kin.link_rotation[toe_link];
            // Heel up is a positive pitch of the foot: the toe must pitch by minus that
            // relative to the foot, x turning up (positive z in the foot frame).
            (toe * DVec3::X).z
        };
        if tilt(1.0) > tilt(-1.0) { 1.0 } else { -1.0 }
    })
}

/// Sets the passive toes to their planned bend ([`swing::FootState::toe_bend_rad`]: flat on
/// the ground while the foot rolls about them; the IK leaves them at zero).
fn level_toes(q: &mut JointVector, feet: &[swing::FootState; 2], signs: &[f64; 2]) {
    for side in 0..2 {
        q[TOE_JOINTS[side]] = signs[side] * feet[side].toe_bend_rad;
    }
}

/// The support polygon of the feet's contacts: a flat foot's whole sole, a foot on its heel
/// the heel's back edge, a foot on its toe the toe's segment (the toe joint line to the toe's
/// front edge).
pub fn support_polygon(model: &RobotModel, feet: &[swing::FootState; 2]) -> ConvexPolygon {
    let g = &model.params().foot;
    let w = g.half_width_m;
    let heel_back = g.heel_centre_x_m - w;
    let mut points = Vec::new();
    for f in feet {
        let at = |x: f64, y: f64| {
            let p = f.pose.translation + f.pose.rotation * DVec3::new(x, y, 0.0);
            DVec2::new(p.x, p.y)
        };
        let toe = f.pose.translation;
        match f.contact {
            swing::Contact::Flat => {
                for (x, y) in [
                    (g.toe_front_x_m, w),
                    (g.toe_front_x_m, -w),
                    (heel_back, w),
                    (heel_back, -w),
                ] {
                    points.push(at(x, y));
                }
            }
            swing::Contact::Heel => {
                points.push(at(heel_back, w));
                points.push(at(heel_back, -w));
            }
            swing::Contact::Toe => {
                for (x, y) in [(0.0, w), (0.0, -w)] {
                    points.push(at(x, y));
                }
                // The toe stays flat: its front edge lies the toe's length ahead on the ground.
                let ahead = f.pose.rotation * DVec3::X;
                let dir = DVec2::new(ahead.x, ahead.y).normalize_or_zero();
                let side = DVec2::new(-dir.y, dir.x) * w;
                let front = DVec2::new(toe.x, toe.y) + dir * g.toe_front_x_m;
                points.push(front + side);
                points.push(front - side);
            }
            swing::Contact::Air => {}
        }
    }
    ConvexPolygon::from_points(&points)
}

/// The multibody ZMP of each sample (Eq. 2.9 with every link's mass and rotational inertia):
/// the point on the ground where the moment of gravity and the links' inertial forces has no
/// horizontal part. Central differences at `rate_hz` for the accelerations and the rates of
/// angular momentum; the ends repeat their neighbours.
pub fn multibody_zmp(model: &RobotModel, samples: &[DynamicSample], rate_hz: f64) -> Vec<DVec2> {
    let mut kin = KinematicsData::default();
    let placed: Vec<([DVec3; NUM_LINKS], [DMat3; NUM_LINKS])> = samples
        .iter()
        .map(|s| {
            forward_kinematics(model, model.tree(Root::Pelvis), &s.pelvis, &s.q, &mut kin);
            (kin.link_com, kin.link_rotation)
        })
        .collect();
    let n = placed.len();
    if n < 5 {
        return samples
            .iter()
            .map(|s| DVec2::new(s.com.x, s.com.y))
            .collect();
    }
    // Each link's spin angular momentum R I R^T w, w from the rotation's central difference.
    let spin = |k: usize, i: usize| -> DVec3 {
        let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
        let dr = placed[b].1[i] * placed[a].1[i].transpose();
        let w = DVec3::new(
            dr.y_axis.z - dr.z_axis.y,
            dr.z_axis.x - dr.x_axis.z,
            dr.x_axis.y - dr.y_axis.x,
        ) * 0.5
            * rate_hz
            / (b - a) as f64;
        let r = placed[k].1[i];
        let inertia = model.link_inertia_kgm2[i];
        r * (inertia * (r.transpose() * w))
    };
    let g = model.gravity();
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let k = k.clamp(2, n - 3);
        let (mut force, mut moment) = (DVec3::ZERO, DVec3::ZERO);
        for i in 0..NUM_LINKS {
            let m = model.link_mass_kg[i];
            let c = placed[k].0[i];
            let acc = (placed[k + 1].0[i] - 2.0 * c + placed[k - 1].0[i]) * rate_hz * rate_hz;
            let f = m * (acc + DVec3::new(0.0, 0.0, g));
            force += f;
            moment += c.cross(f) + (spin(k + 1, i) - spin(k - 1, i)) * 0.5 * rate_hz;
        }
        out.push(DVec2::new(-moment.y / force.z, moment.x / force.z));
    }
    out
}

#[cfg(test)]
mod tests;
