//! Static gait generation (Chapter 7): gait parameters (Table 7.1), keyframes, cubic splines,
//! inverse kinematics at every sample, validity (Figure 7.2) and the stability margin.
//!
//! ## The gait
//!
//! One gait cycle is two steps, 30 s (Table 7.1). It starts in double support with the GCoM over
//! the right (rear) foot and the left foot half a stride ahead (Section 9.2):
//!
//! | t [s] | phase | what happens |
//! |---|---|---|
//! | 0-6 | DSP | the pelvis carries the weight from the right (rear) foot to the left (front) foot |
//! | 6-15 | SSP-L | the right foot swings 0.30 m forward, its ankle highest at 9 s, 0.15 m into the swing |
//! | 15-21 | DSP | the weight goes from the left (now rear) foot to the right foot |
//! | 21-30 | SSP-R | the left foot swings forward |
//!
//! Figure 7.3's four situations per step are the keyframes at t = 0, 6, 9, 15 (and mirrored at
//! 15, 21, 24, 30): (1) touch-down, the weight on the rear foot; (2) lift-off, the weight on the
//! front foot; (3) the swing ankle at its highest; (4) touch-down ([`Keyframes`]). Pelvis, torso
//! and arms join their keyframes with MATLAB's `spline` per segment with zero end slopes
//! ([`spline::SegmentSpline`]), so Table 7.1's min and max values are the extremes of the motion
//! and one cycle joins the next smoothly; the swing foot follows a clamped spline (zero speed at
//! lift-off and touch-down) and stands still otherwise. Feet stay flat and the pelvis keeps its
//! orientation (Table 7.2's note). The default gait is Table 7.3. `docs/trajectory.md` has the
//! readings, the arithmetic behind them and the pictures.

pub mod dynamic;
pub mod pattern;
pub mod search;
pub mod spline;
pub mod track;

use crate::ik::{IkError, PostureIk, PostureTarget, UnsupportedGeometry};
use crate::kinematics::{
    JointVector, KinematicsData, Root, center_of_mass, forward_kinematics, forward_kinematics_cs,
};
use crate::math::{Axis, Pose, rotation};
use crate::model::{NUM_JOINTS, RobotModel};
use crate::support::ConvexPolygon;
use alloc::vec::Vec;
use core::fmt;
use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};
use spline::{CubicSpline, SegmentSpline, SplineError};

/// Gait parameters, Table 7.1. The last five are the ones the search varies.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitParams {
    /// Average speed v_avg [m/s] (0.01).
    pub average_speed_mps: f64,
    /// Step length l_step [m] (0.30): how far each foot moves per cycle.
    pub step_length_m: f64,
    /// SSP share of a step (0.6: 9 s of 15 s).
    pub ssp_fraction: f64,
    /// Highest ankle height above the ground during the swing, h_a,max [m] (0.133).
    pub max_ankle_height_m: f64,
    /// Where the swing ankle is highest, as a share of the step length (0.5).
    pub max_ankle_height_length_fraction: f64,
    /// When the swing ankle is highest, as a share of the step time from the step's start (0.6).
    pub max_ankle_height_time_fraction: f64,
    /// Distance between the feet centre lines, y_fd [m] (0.234, see `docs/model.md`).
    pub feet_distance_m: f64,
    /// Arm pitch amplitude [rad] (pi/6): the arms swing between -pi/6 and pi/6.
    pub arm_pitch_amplitude_rad: f64,
    /// Shift of every pelvis x keyframe [m] (not in the thesis, 0: the pelvis's single-support
    /// travel is centred on the stance ankle, docs/trajectory.md).
    pub pelvis_x_offset_m: f64,
    /// Min. pelvis height h_p,min [m] (pelvis centre above the ground).
    pub pelvis_height_min_m: f64,
    /// Pelvis height rise h_p,max - h_p,min [m].
    pub pelvis_height_rise_m: f64,
    /// Max. pelvis x-movement x_p,max [m]: how far the pelvis moves forward in single support,
    /// over the stance ankle (the rest of the half stride it moves in double support).
    pub pelvis_x_movement_m: f64,
    /// Max. pelvis y-movement as a factor of half the feet distance (y_p,max = factor * y_fd / 2).
    pub pelvis_y_factor: f64,
    /// Max. torso roll theta_17,max [rad].
    pub torso_roll_max_rad: f64,
    /// A dysfunctional gait pattern ([`pattern`]; not in the thesis): empty for the healthy
    /// gait, which then plans exactly as without it.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub pattern: Vec<pattern::Impairment>,
}

/// The default gait is the thesis's: Table 7.1's fixed values with the best variant of Table 7.3.
impl Default for GaitParams {
    fn default() -> Self {
        Self::thesis_best()
    }
}

impl GaitParams {
    /// Table 7.1's fixed values with the best variant of Table 7.3.
    pub fn thesis_best() -> Self {
        Self {
            average_speed_mps: 0.01,
            step_length_m: 0.30,
            ssp_fraction: 0.6,
            max_ankle_height_m: 0.133,
            max_ankle_height_length_fraction: 0.5,
            max_ankle_height_time_fraction: 0.6,
            feet_distance_m: 0.012 + 0.280 + 0.012 - 0.07,
            arm_pitch_amplitude_rad: core::f64::consts::PI / 6.0,
            pelvis_x_offset_m: 0.0,
            pelvis_height_min_m: 0.78,
            pelvis_height_rise_m: 0.03,
            pelvis_x_movement_m: 0.147,
            pelvis_y_factor: 1.12,
            torso_roll_max_rad: core::f64::consts::PI / 14.0 * 1.8,
            pattern: Vec::new(),
        }
    }

    /// Gait cycle time t_cycle = l_step / v_avg [s].
    pub fn cycle_s(&self) -> f64 {
        self.step_length_m / self.average_speed_mps
    }

    /// Step time, half a cycle [s].
    pub fn step_s(&self) -> f64 {
        0.5 * self.cycle_s()
    }

    /// DSP time [s].
    pub fn dsp_s(&self) -> f64 {
        (1.0 - self.ssp_fraction) * self.step_s()
    }

    /// The middle of each phase of a cycle, in order: the first double support, SSP-L, the
    /// second double support, SSP-R [s] (the right foot swings first), in real time: an
    /// antalgic pattern's single stances last [`pattern::stance_factors`] of the healthy ones.
    pub fn phase_middles_s(&self) -> [(SupportPhase, f64); 4] {
        let (step, dsp) = (self.step_s(), self.dsp_s());
        let [f_right, f_left] = pattern::stance_factors(&self.pattern);
        if [f_right, f_left] != [1.0, 1.0] {
            let ssp = step - dsp;
            let ssp_l_end = dsp + f_left * ssp;
            return [
                (SupportPhase::DoubleSupport, 0.5 * dsp),
                (SupportPhase::LeftSupport, dsp + 0.5 * f_left * ssp),
                (SupportPhase::DoubleSupport, ssp_l_end + 0.5 * dsp),
                (
                    SupportPhase::RightSupport,
                    ssp_l_end + dsp + 0.5 * f_right * ssp,
                ),
            ];
        }
        [
            (SupportPhase::DoubleSupport, 0.5 * dsp),
            (SupportPhase::LeftSupport, dsp + 0.5 * (step - dsp)),
            (SupportPhase::DoubleSupport, step + 0.5 * dsp),
            (SupportPhase::RightSupport, step + dsp + 0.5 * (step - dsp)),
        ]
    }

    /// The five varied parameters, in Table 7.1's order.
    pub fn varied(&self) -> [f64; 5] {
        [
            self.pelvis_height_min_m,
            self.pelvis_height_rise_m,
            self.pelvis_x_movement_m,
            self.pelvis_y_factor,
            self.torso_roll_max_rad,
        ]
    }

    /// Checks every value; the error names the field.
    pub fn validate(&self) -> Result<(), GaitError> {
        let positive = [
            ("average_speed_mps", self.average_speed_mps),
            ("step_length_m", self.step_length_m),
            ("max_ankle_height_m", self.max_ankle_height_m),
            ("feet_distance_m", self.feet_distance_m),
            ("pelvis_height_min_m", self.pelvis_height_min_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(GaitError::InvalidParameter {
                    field: name,
                    value: v,
                });
            }
        }
        let fractions = [
            ("ssp_fraction", self.ssp_fraction),
            (
                "max_ankle_height_length_fraction",
                self.max_ankle_height_length_fraction,
            ),
        ];
        for (name, v) in fractions {
            if !(v > 0.0 && v < 1.0) {
                return Err(GaitError::InvalidParameter {
                    field: name,
                    value: v,
                });
            }
        }
        use crate::limits::{MAX_CYCLE_S, MAX_STEP_LENGTH_M, MIN_CYCLE_S};
        if self.step_length_m > MAX_STEP_LENGTH_M {
            return Err(GaitError::Limit {
                field: "step_length_m",
                value: self.step_length_m,
                limit: "at most 2 m (limits::MAX_STEP_LENGTH_M)",
            });
        }
        let cycle = self.cycle_s();
        if !(MIN_CYCLE_S..=MAX_CYCLE_S).contains(&cycle) {
            return Err(GaitError::Limit {
                field: "average_speed_mps",
                value: self.average_speed_mps,
                limit: "the cycle step_length_m / average_speed_mps must last 1-600 s (limits::MIN_CYCLE_S, MAX_CYCLE_S)",
            });
        }
        let t = self.max_ankle_height_time_fraction;
        if !(t > 1.0 - self.ssp_fraction && t < 1.0) {
            return Err(GaitError::InvalidParameter {
                field: "max_ankle_height_time_fraction",
                value: t,
            });
        }
        let finite = [
            ("arm_pitch_amplitude_rad", self.arm_pitch_amplitude_rad),
            ("pelvis_x_offset_m", self.pelvis_x_offset_m),
            ("pelvis_height_rise_m", self.pelvis_height_rise_m),
            ("pelvis_x_movement_m", self.pelvis_x_movement_m),
            ("pelvis_y_factor", self.pelvis_y_factor),
            ("torso_roll_max_rad", self.torso_roll_max_rad),
        ];
        for (name, v) in finite {
            if !v.is_finite() {
                return Err(GaitError::InvalidParameter {
                    field: name,
                    value: v,
                });
            }
        }
        pattern::validate(&self.pattern).map_err(GaitError::Pattern)
    }
}

/// A gait that cannot be planned at all (as opposed to one that is planned and invalid).
#[derive(Clone, Debug, PartialEq)]
pub enum GaitError {
    /// A parameter outside its domain.
    InvalidParameter {
        /// Field name in [`GaitParams`].
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A parameter that would size the plan beyond [`crate::limits`].
    Limit {
        /// Field name in [`GaitParams`].
        field: &'static str,
        /// Its value.
        value: f64,
        /// The limit, in words.
        limit: &'static str,
    },
    /// The model's legs do not suit the closed-form IK.
    Geometry(UnsupportedGeometry),
    /// A keyframe spline could not be built.
    Spline(SplineError),
    /// A dysfunctional pattern refused (severity, a repeated impairment).
    Pattern(pattern::PatternError),
}

impl fmt::Display for GaitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GaitError::InvalidParameter { field, value } => {
                write!(f, "gait parameter {field} = {value} is out of range")
            }
            GaitError::Limit {
                field,
                value,
                limit,
            } => write!(f, "gait parameter {field} = {value}: {limit}"),
            GaitError::Geometry(g) => write!(f, "{g}"),
            GaitError::Spline(s) => write!(f, "keyframes: {s}"),
            GaitError::Pattern(p) => write!(f, "gait {p}"),
        }
    }
}

/// The planned support phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SupportPhase {
    /// Both feet on the ground.
    DoubleSupport,
    /// Standing on the left foot (the right one swings).
    LeftSupport,
    /// Standing on the right foot.
    RightSupport,
}

/// Which validity condition of Figure 7.2 failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InvalidReason {
    /// V_l: a leg cannot reach.
    Reach(IkError),
    /// V_a: an angle outside its Table 7.2 limit tightened by the margin.
    Angle(IkError),
    /// V_sm: the GCoM outside the support area (margin in m, negative).
    Margin(f64),
    /// The cycle holds no sample at the rate asked for: nothing was checked.
    NoSamples,
    /// The cycle holds more samples at the rate asked for than
    /// [`crate::limits::MAX_CYCLE_SAMPLES`]: nothing was checked.
    TooManySamples,
}

impl InvalidReason {
    /// Short name of the condition: `reach`, `angle` or `margin`.
    pub fn condition(&self) -> &'static str {
        match self {
            InvalidReason::Reach(_) => "reach",
            InvalidReason::Angle(_) => "angle",
            InvalidReason::Margin(_) => "margin",
            InvalidReason::NoSamples => "no-samples",
            InvalidReason::TooManySamples => "too-many-samples",
        }
    }
}

impl fmt::Display for InvalidReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InvalidReason::Reach(e) => write!(f, "V_l (reach): {e}"),
            InvalidReason::Angle(e) => write!(f, "V_a (angle limit): {e}"),
            InvalidReason::Margin(m) => write!(
                f,
                "V_sm (stability): GCoM {:.1} mm outside the support area",
                -m * 1e3
            ),
            InvalidReason::NoSamples => {
                f.write_str("the cycle holds no sample at this rate: nothing was checked")
            }
            InvalidReason::TooManySamples => write!(
                f,
                "the cycle holds more than {} samples at this rate (limits::MAX_CYCLE_SAMPLES)",
                crate::limits::MAX_CYCLE_SAMPLES
            ),
        }
    }
}

/// The first failed condition and when.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Invalid {
    /// Time in the cycle [s].
    pub time_s: f64,
    /// The failed condition.
    pub reason: InvalidReason,
}

/// One sample of the reference trajectory.
#[derive(Clone, Debug, PartialEq)]
pub struct GaitSample {
    /// Time in the cycle [s].
    pub time_s: f64,
    /// Joint angles theta_ref [rad].
    pub q: JointVector,
    /// Planned support phase.
    pub phase: SupportPhase,
    /// GCoM (x, y) in the gait's world frame [m].
    pub gcom: DVec2,
    /// Signed distance of the GCoM to the planned support area [m].
    pub margin_m: f64,
}

/// The keyframes of one cycle, per channel as (t [s], value) pairs from t = 0 to the cycle time:
/// Figure 7.3's four situations of a step at t = 0, t_DSP, t_a,max and t_step, their mirror images
/// in the second step, and the height's knot in mid-DSP. `docs/trajectory.md` gives the thesis
/// lines and the arithmetic behind each reading:
///
/// - pelvis x: x_p,max is the pelvis's travel in single support, over the stance ankle, from
///   `ankle - x_p / 2` at lift-off to `ankle + x_p / 2` at touch-down; the rest of the half stride,
///   `l_step / 2 - x_p`, is covered in double support;
/// - pelvis y: the mid-line `+- y_p,max`, over the supporting foot from lift-off to touch-down;
/// - pelvis height: h_p,min only at touch-down / heel strike (Section 2.3.1: the CoM is lowest at
///   heel strike), h_p,max while the pelvis crosses between the feet in mid-DSP and through single
///   support until the swing apex;
/// - torso roll: `+- theta_17,max` towards the supporting foot, with the pelvis y;
/// - arm phase: -1 .. 1, the arms in opposition to the legs (the amplitude scales it).
#[derive(Clone, Debug, PartialEq)]
pub struct Keyframes {
    /// Pelvis centre x [m] (gait world frame, first cycle).
    pub pelvis_x: Vec<(f64, f64)>,
    /// Pelvis centre y [m].
    pub pelvis_y: Vec<(f64, f64)>,
    /// Pelvis centre height above the ground [m].
    pub pelvis_z: Vec<(f64, f64)>,
    /// Torso roll theta_17 [rad].
    pub torso_roll: Vec<(f64, f64)>,
    /// Arm phase (-1 .. 1; times the amplitude it is theta_18, minus it theta_19).
    pub arm_phase: Vec<(f64, f64)>,
}

impl Keyframes {
    /// The keyframes of `p` for ankles `ankle_x` ahead of the toe joints and soles at `sole_z`.
    pub fn of_cycle(p: &GaitParams, ankle_x: f64, sole_z: f64) -> Self {
        let (t_step, t_dsp) = (p.step_s(), p.dsp_s());
        let t_apex = p.max_ankle_height_time_fraction * t_step;
        let half_stride = 0.5 * p.step_length_m;
        // Share of the single support gone by at the swing apex (1/3: 3 s of 9 s).
        let swing_share = (t_apex - t_dsp) / (t_step - t_dsp);
        // First step: the left foot (toe joint at x = l_step / 2) is in front and takes the weight.
        let front_ankle = half_stride + ankle_x + p.pelvis_x_offset_m;
        let x_lift = front_ankle - 0.5 * p.pelvis_x_movement_m;
        let y_mid = 0.5 * p.feet_distance_m;
        let y_amp = p.pelvis_y_factor * 0.5 * p.feet_distance_m;
        let (h_min, h_max) = (
            sole_z + p.pelvis_height_min_m,
            sole_z + p.pelvis_height_min_m + p.pelvis_height_rise_m,
        );
        let roll = p.torso_roll_max_rad;
        // w: -1 weight on the right foot, +1 on the left. Positive roll tilts the torso to -y.
        let step_x = [
            (0.0, x_lift - (half_stride - p.pelvis_x_movement_m)),
            (t_dsp, x_lift),
            (t_apex, x_lift + p.pelvis_x_movement_m * swing_share),
        ];
        let step_w = [(0.0, -1.0), (t_dsp, 1.0)];
        let step_z = [(0.0, h_min), (0.5 * t_dsp, h_max), (t_apex, h_max)];
        let step_arm = [
            (0.0, -1.0),
            (t_dsp, -1.0),
            (t_apex, -1.0 + 2.0 * swing_share),
        ];
        // The second step mirrors the first, a step later and half a stride ahead; the cycle
        // closes on its first keyframe one cycle later (a stride ahead in x).
        let cycle = |first: &[(f64, f64)], mirror: &dyn Fn(f64) -> f64| {
            let mut v: Vec<(f64, f64)> = first.to_vec();
            v.extend(first.iter().map(|&(t, y)| (t + t_step, mirror(y))));
            v.push((2.0 * t_step, mirror(mirror(first[0].1))));
            v
        };
        let x_of = |x: f64| x + half_stride;
        let flip = |w: f64| -w;
        let same = |z: f64| z;
        let w = cycle(&step_w, &flip);
        Self {
            pelvis_x: cycle(&step_x, &x_of),
            pelvis_y: w.iter().map(|&(t, w)| (t, y_mid + y_amp * w)).collect(),
            pelvis_z: cycle(&step_z, &same),
            torso_roll: w.iter().map(|&(t, w)| (t, -roll * w)).collect(),
            arm_phase: cycle(&step_arm, &flip),
        }
    }
}

/// The gait's world frame: origin on the ground at the right toe joint at t = 0, x forward.
/// Foot poses are at the toe joints.
///
/// ```
/// use aaubot_core::kinematics::KinematicsData;
/// use aaubot_core::model::RobotModel;
/// use aaubot_core::trajectory::{GaitParams, GaitPlan, SupportPhase};
///
/// let model = RobotModel::thesis();
/// let plan = GaitPlan::new(&model, &GaitParams::default()).unwrap(); // Table 7.3
/// assert!((plan.cycle_s() - 30.0).abs() < 1e-9); // l_step / v_avg = 0.3 m / 0.01 m/s
/// let mut kin = KinematicsData::default();
/// let s = plan.sample(10.0, 0.0, &mut kin).unwrap(); // valid: V_l, V_a, V_sm hold
/// assert_eq!(s.phase, SupportPhase::LeftSupport); // the right foot swings first
/// assert!(s.margin_m > 0.02); // the GCoM 2 cm inside the left sole at least
/// ```
#[derive(Clone, Debug)]
pub struct GaitPlan {
    model: RobotModel,
    ik: PostureIk,
    params: GaitParams,
    pelvis_x: SegmentSpline,
    pelvis_y: SegmentSpline,
    pelvis_z: SegmentSpline,
    torso_roll: SegmentSpline,
    arm_phase: SegmentSpline,
    /// Swing foot: progress 0..1 along the step over the SSP, and its height rising to the apex
    /// and falling after it.
    swing_x: CubicSpline,
    swing_rise: CubicSpline,
    swing_fall: CubicSpline,
    t_apex: f64,
    /// One foot's sole hull relative to its toe joint (feet are flat and face forward).
    foot_hull: ConvexPolygon,
    /// Ankle relative to the toe joint, x [m]: the pelvis keyframes are placed over the ankles.
    ankle_x: f64,
    /// Hull of both feet in each DSP (feet are still then): [0-6 s, 15-21 s].
    dsp_hulls: [ConvexPolygon; 2],
    /// Real duration of each foot's single stance (right, left) as a factor of the plan's: the
    /// antalgic time warp ([`pattern::stance_factors`]); [1, 1] otherwise.
    stance_factors: [f64; 2],
}

impl GaitPlan {
    /// Plans the gait of `params` for `model`.
    pub fn new(model: &RobotModel, params: &GaitParams) -> Result<Self, GaitError> {
        params.validate()?;
        let ik = PostureIk::new(model).map_err(GaitError::Geometry)?;
        let p = params.clone();
        let (t_step, t_dsp) = (p.step_s(), p.dsp_s());
        let t_apex = p.max_ankle_height_time_fraction * t_step;
        let f = &model.params().foot;
        let ankle_x = model.joint_zero_m[1].x - model.joint_zero_m[0].x;

        let keys = Keyframes::of_cycle(&p, ankle_x, f.sole_z_m);
        let sp = |v: &[(f64, f64)]| {
            let (t, y): (Vec<f64>, Vec<f64>) = v.iter().copied().unzip();
            SegmentSpline::new(&t, &y).map_err(GaitError::Spline)
        };
        // Swing: progress 0 -> share of the step length at the apex -> 1; height 0 -> lift -> 0.
        let ankle_rest = model.joint_zero_m[1].z - model.joint_zero_m[0].z;
        let lift = p.max_ankle_height_m - ankle_rest;
        let swing_t = [t_dsp, t_apex, t_step];
        let swing_x = CubicSpline::clamped(
            &swing_t,
            &[0.0, p.max_ankle_height_length_fraction, 1.0],
            0.0,
            0.0,
        )
        .map_err(GaitError::Spline)?;
        // Height: rise and fall as two clamped pieces with zero slope at the apex too, so the
        // ankle is highest exactly at t_a,max (a single spline through three points overshoots).
        let rise = CubicSpline::clamped(&swing_t[..2], &[0.0, lift], 0.0, 0.0)
            .map_err(GaitError::Spline)?;
        let fall = CubicSpline::clamped(&swing_t[1..], &[lift, 0.0], 0.0, 0.0)
            .map_err(GaitError::Spline)?;

        let foot_hull = flat_sole_hull(model);
        let mut plan = Self {
            model: model.clone(),
            ik,
            params: p,
            pelvis_x: sp(&keys.pelvis_x)?,
            pelvis_y: sp(&keys.pelvis_y)?,
            pelvis_z: sp(&keys.pelvis_z)?,
            torso_roll: sp(&keys.torso_roll)?,
            arm_phase: sp(&keys.arm_phase)?,
            swing_x,
            swing_rise: rise,
            swing_fall: fall,
            t_apex,
            foot_hull,
            ankle_x,
            dsp_hulls: Default::default(),
            stance_factors: pattern::stance_factors(&params.pattern),
        };
        for (k, t) in [0.5 * t_dsp, t_step + 0.5 * t_dsp].into_iter().enumerate() {
            let (r, l) = plan.feet_at(t);
            plan.dsp_hulls[k] = plan.both_feet_hull(r.truncate(), l.truncate());
        }
        Ok(plan)
    }

    /// The parameters planned.
    pub fn params(&self) -> &GaitParams {
        &self.params
    }

    /// The model planned for.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// Cycle time [s].
    pub fn cycle_s(&self) -> f64 {
        self.params.cycle_s()
    }

    /// x of the ankle relative to the toe joint [m] (the pelvis keyframes' reference).
    pub fn ankle_x(&self) -> f64 {
        self.ankle_x
    }

    /// Planned support phase at `t` (any t; the schedule repeats every cycle).
    pub fn phase(&self, t: f64) -> SupportPhase {
        self.phase_at(self.plan_time(t))
    }

    /// The phase at plan time `tp`.
    fn phase_at(&self, tp: f64) -> SupportPhase {
        let (t_step, t_dsp) = (self.params.step_s(), self.params.dsp_s());
        let period = 2.0 * t_step;
        let tc = tp - libm::floor(tp / period) * period;
        if tc < t_dsp || (tc >= t_step && tc < t_step + t_dsp) {
            SupportPhase::DoubleSupport
        } else if tc < t_step {
            SupportPhase::LeftSupport
        } else {
            SupportPhase::RightSupport
        }
    }

    /// Plan time at real time `t`: the identity, but for the antalgic pattern, which spends
    /// less real time in the painful side's single stance and more in the other's
    /// ([`pattern::progress_of_real`]); double supports and the cycle time are kept.
    pub fn plan_time(&self, t: f64) -> f64 {
        if self.stance_factors == [1.0, 1.0] {
            return t;
        }
        let (t_step, t_dsp) = (self.params.step_s(), self.params.dsp_s());
        let t_ssp = t_step - t_dsp;
        let [f_right, f_left] = self.stance_factors;
        let cycle = self.cycle_s();
        let c = libm::floor(t / cycle);
        let tr = t - c * cycle;
        // Real time line: DSP, SSP-L (the left foot stands), DSP, SSP-R.
        let ssp_l_end = t_dsp + f_left * t_ssp;
        let tp = if tr < t_dsp {
            tr
        } else if tr < ssp_l_end {
            t_dsp + t_ssp * pattern::progress_of_real(tr - t_dsp, f_left, t_ssp)
        } else if tr < ssp_l_end + t_dsp {
            t_step + (tr - ssp_l_end)
        } else {
            let u = pattern::progress_of_real(tr - ssp_l_end - t_dsp, f_right, t_ssp);
            t_step + t_dsp + t_ssp * u
        };
        c * cycle + tp
    }

    /// Where each foot is in its swing and stance at plan time `tp` (the pattern's envelope).
    fn cycle_point(&self, tp: f64) -> pattern::CyclePoint {
        let (t_step, t_dsp) = (self.params.step_s(), self.params.dsp_s());
        let (tc, _) = self.cycle_time(tp);
        let bump = |tl: f64| {
            if tl > t_dsp && tl < t_step {
                let s = libm::sin(core::f64::consts::PI * (tl - t_dsp) / (t_step - t_dsp));
                s * s
            } else {
                0.0
            }
        };
        let swing = [bump(tc), bump(tc - t_step)];
        pattern::CyclePoint {
            swing,
            stance: [swing[1], swing[0]],
        }
    }

    /// The pattern's offsets at plan time `tp` (none for the healthy gait).
    fn offsets(&self, tp: f64) -> pattern::Offsets {
        pattern::offsets(&self.params.pattern, &self.cycle_point(tp))
    }

    /// Toe-joint positions of the right and left foot at `t` (gait world frame).
    pub fn feet(&self, t: f64) -> (DVec3, DVec3) {
        self.feet_at(self.plan_time(t))
    }

    /// The feet at plan time `t`.
    fn feet_at(&self, t: f64) -> (DVec3, DVec3) {
        let p = &self.params;
        let (tc, shift) = self.cycle_time(t);
        let sole = self.model.params().foot.sole_z_m;
        // The right foot swings in [t_dsp, t_step] of the cycle, the left one a step later; a
        // foot stands at its start before its swing and a stride ahead after it.
        let (fr, zr) = self.swing(tc);
        let (fl, zl) = self.swing(tc - p.step_s());
        if p.pattern.is_empty() {
            let right = DVec3::new(shift + p.step_length_m * fr, 0.0, sole + zr);
            let left = DVec3::new(
                shift + p.step_length_m * (0.5 + fl),
                p.feet_distance_m,
                sole + zl,
            );
            return (right, left);
        }
        let o = self.offsets(t);
        let lift = |k: usize, z: f64| z * o.lift_factor[k] + o.lift_m[k];
        let right = DVec3::new(
            shift + p.step_length_m * fr,
            -o.outward_m[0],
            sole + lift(0, zr),
        );
        let left = DVec3::new(
            shift + p.step_length_m * (0.5 + fl),
            p.feet_distance_m + o.outward_m[1],
            sole + lift(1, zl),
        );
        (right, left)
    }

    /// Swing progress (0..1 of the stride) and foot lift at time `tl` of the foot's own step.
    fn swing(&self, tl: f64) -> (f64, f64) {
        if tl < self.params.dsp_s() {
            (0.0, 0.0)
        } else if tl < self.params.step_s() {
            let z = if tl < self.t_apex {
                self.swing_rise.value(tl)
            } else {
                self.swing_fall.value(tl)
            };
            (self.swing_x.value(tl), z.max(0.0))
        } else {
            (1.0, 0.0)
        }
    }

    fn both_feet_hull(&self, right: DVec2, left: DVec2) -> ConvexPolygon {
        let sole = self.foot_hull.vertices();
        let mut pts: Vec<DVec2> = sole.iter().map(|p| *p + right).collect();
        pts.extend(sole.iter().map(|p| *p + left));
        ConvexPolygon::from_points(&pts)
    }

    /// What IK is asked for at `t`: feet, pelvis, torso and arms (gait world frame).
    pub fn target(&self, t: f64) -> PostureTarget {
        self.target_at(self.plan_time(t))
    }

    /// The target at plan time `t`: the healthy keyframes, and the pattern's offsets on them.
    fn target_at(&self, t: f64) -> PostureTarget {
        let (r, l) = self.feet_at(t);
        let (tc, shift) = self.cycle_time(t);
        let pelvis = DVec3::new(
            self.pelvis_x.value(tc) + shift,
            self.pelvis_y.value(tc),
            self.pelvis_z.value(tc),
        );
        let arm = self.params.arm_pitch_amplitude_rad * self.arm_phase.value(tc);
        let torso_roll = self.torso_roll.value(tc);
        if self.params.pattern.is_empty() {
            return PostureTarget {
                right_foot: Pose::new(DMat3::IDENTITY, r),
                left_foot: Pose::new(DMat3::IDENTITY, l),
                pelvis: Pose::new(DMat3::IDENTITY, pelvis),
                torso_rotation: rotation(Axis::X, torso_roll),
                arm_pitch_rad: [arm, -arm],
            };
        }
        let o = self.offsets(t);
        let pelvis_rotation =
            rotation(Axis::X, o.pelvis_roll_rad) * rotation(Axis::Y, o.pelvis_pitch_rad);
        PostureTarget {
            right_foot: Pose::new(foot_rotation(o.foot_roll_rad[0], o.foot_pitch_rad[0]), r),
            left_foot: Pose::new(foot_rotation(o.foot_roll_rad[1], o.foot_pitch_rad[1]), l),
            pelvis: Pose::new(
                pelvis_rotation,
                pelvis + DVec3::new(o.pelvis_x_m, o.pelvis_y_m, o.pelvis_z_m),
            ),
            torso_rotation: rotation(Axis::X, torso_roll + o.torso_roll_rad)
                * rotation(Axis::Y, o.torso_pitch_rad),
            arm_pitch_rad: [arm, -arm],
        }
    }

    /// Time within the cycle and the x shift of whole cycles.
    fn cycle_time(&self, t: f64) -> (f64, f64) {
        let c = libm::floor(t / self.cycle_s());
        (t - c * self.cycle_s(), c * self.params.step_length_m)
    }

    /// A foot's sole outline (x, y) with its toe joint at `toe` (feet are flat, facing forward).
    pub fn foot_outline(&self, toe: DVec3) -> Vec<DVec2> {
        self.foot_hull
            .vertices()
            .iter()
            .map(|p| *p + toe.truncate())
            .collect()
    }

    /// The planned support area at `t`: one foot's sole in single support, the hull of both in
    /// double support (x, y in the gait world frame).
    pub fn support_area(&self, t: f64) -> Vec<DVec2> {
        let (hull, offset) = self.support_hull(self.plan_time(t));
        hull.vertices().iter().map(|p| *p + offset).collect()
    }

    /// The support hull at plan time `t` as a stored polygon and the offset that places it.
    /// Feet stand flat and face forward, so the area only translates: no hull is computed
    /// while sampling.
    fn support_hull(&self, t: f64) -> (&ConvexPolygon, DVec2) {
        let (r, l) = self.feet_at(t);
        self.support_hull_with(t, r, l)
    }

    /// [`GaitPlan::support_hull`] with the feet given.
    fn support_hull_with(&self, t: f64, right: DVec3, left: DVec3) -> (&ConvexPolygon, DVec2) {
        match self.phase_at(t) {
            SupportPhase::DoubleSupport => {
                let (tc, shift) = self.cycle_time(t);
                let k = usize::from(tc >= self.params.step_s());
                (&self.dsp_hulls[k], DVec2::new(shift, 0.0))
            }
            SupportPhase::LeftSupport => (&self.foot_hull, left.truncate()),
            SupportPhase::RightSupport => (&self.foot_hull, right.truncate()),
        }
    }

    /// Stability margin of a GCoM at `t` (signed distance to the planned support area) [m].
    pub fn margin(&self, t: f64, gcom: DVec2) -> f64 {
        let (hull, offset) = self.support_hull(self.plan_time(t));
        hull.signed_distance(gcom - offset)
    }

    /// Joint angles at `t` and the geometry that goes with them, or the first validity condition
    /// that fails (Figure 7.2): V_l (reach), V_a (limits tightened by `margin_rad`), V_sm.
    pub fn sample(
        &self,
        t: f64,
        limit_margin_rad: f64,
        data: &mut KinematicsData,
    ) -> Result<GaitSample, Invalid> {
        let (sample, failed) = self.sample_checked(t, limit_margin_rad, data)?;
        match failed {
            None => Ok(sample),
            Some(reason) => Err(Invalid { time_s: t, reason }),
        }
    }

    /// The sample at `t` with its margin even where it fails V_a or V_sm, and the first condition
    /// that fails (V_a before V_sm). Only V_l (the legs cannot reach) leaves no sample.
    pub fn sample_checked(
        &self,
        t: f64,
        limit_margin_rad: f64,
        data: &mut KinematicsData,
    ) -> Result<(GaitSample, Option<InvalidReason>), Invalid> {
        let tp = self.plan_time(t);
        let target = self.target_at(tp);
        let (q, cs) = self.ik.solve_cs(&target).map_err(|e| Invalid {
            time_s: t,
            reason: InvalidReason::Reach(e),
        })?;
        let angle = self.ik.check_limits(&q, limit_margin_rad).err();
        // FK from the right toe, placed where the plan puts it (the right foot is flat).
        forward_kinematics_cs(
            &self.model,
            self.model.tree(Root::RightFoot),
            &target.right_foot,
            &cs,
            data,
        );
        let gcom = center_of_mass(&self.model, data).truncate();
        let (hull, offset) = self.support_hull_with(
            tp,
            target.right_foot.translation,
            target.left_foot.translation,
        );
        let margin_m = hull.signed_distance(gcom - offset);
        let failed = match angle {
            Some(e) => Some(InvalidReason::Angle(e)),
            None if margin_m <= 0.0 => Some(InvalidReason::Margin(margin_m)),
            None => None,
        };
        let sample = GaitSample {
            time_s: t,
            q,
            phase: self.phase_at(tp),
            gcom,
            margin_m,
        };
        Ok((sample, failed))
    }

    /// Samples in one cycle at `rate_hz`; `None` beyond [`crate::limits::MAX_CYCLE_SAMPLES`] (or
    /// for a rate that is not a positive number).
    pub fn sample_count(&self, rate_hz: f64) -> Option<usize> {
        let n = self.cycle_s() * rate_hz;
        (n.is_finite() && n >= 0.0 && n <= crate::limits::MAX_CYCLE_SAMPLES as f64)
            .then(|| libm::round(n) as usize)
    }

    /// Samples the whole cycle at `rate_hz`. The minimum margin is taken over every sample the
    /// legs reach, valid or not, so an invalid gait reports the margin its plot shows. With
    /// `stop_early` the sampling stops at the first invalid sample, as the thesis's assertion
    /// blocks stop a variant (the margin then covers the samples up to it).
    pub fn evaluate(&self, rate_hz: f64, limit_margin_rad: f64, stop_early: bool) -> Evaluation {
        let Some(n) = self.sample_count(rate_hz) else {
            return Evaluation {
                samples: 0,
                min_margin_m: f64::NAN,
                min_margin_time_s: 0.0,
                first_invalid: Some(Invalid {
                    time_s: 0.0,
                    reason: InvalidReason::TooManySamples,
                }),
            };
        };
        let mut data = KinematicsData::default();
        let mut ev = Evaluation {
            samples: 0,
            min_margin_m: f64::INFINITY,
            min_margin_time_s: 0.0,
            first_invalid: None,
        };
        for i in 0..n {
            let t = i as f64 / rate_hz;
            ev.samples = i + 1;
            let failed = match self.sample_checked(t, limit_margin_rad, &mut data) {
                Ok((s, failed)) => {
                    if s.margin_m < ev.min_margin_m {
                        ev.min_margin_m = s.margin_m;
                        ev.min_margin_time_s = t;
                    }
                    failed.map(|reason| Invalid { time_s: t, reason })
                }
                Err(inv) => Some(inv),
            };
            if let Some(inv) = failed {
                if ev.first_invalid.is_none() {
                    ev.first_invalid = Some(inv);
                }
                if stop_early {
                    break;
                }
            }
        }
        if n == 0 {
            ev.first_invalid = Some(Invalid {
                time_s: 0.0,
                reason: InvalidReason::NoSamples,
            });
        }
        ev
    }

    /// The posture at t = 0 (where a closed loop's plant starts standing): the first sample of
    /// [`GaitPlan::reference`].
    pub fn initial_posture(&self) -> Result<JointVector, Invalid> {
        let mut data = KinematicsData::default();
        Ok(self.sample_checked(0.0, 0.0, &mut data)?.0.q)
    }

    /// The reference trajectory for the controller at `rate_hz` (250 Hz in the thesis): angles,
    /// rates and accelerations (central differences of the IK, step `1e-4` s), GCoM and phase.
    /// Samples that fail IK are an error: plan only valid gaits.
    pub fn reference(&self, rate_hz: f64) -> Result<Vec<ReferenceSample>, Invalid> {
        let n = self.sample_count(rate_hz).ok_or(Invalid {
            time_s: 0.0,
            reason: InvalidReason::TooManySamples,
        })?;
        if n == 0 {
            return Err(Invalid {
                time_s: 0.0,
                reason: InvalidReason::NoSamples,
            });
        }
        let mut data = KinematicsData::default();
        let mut out = Vec::with_capacity(n);
        let h = 1e-4;
        let solve = |t: f64| {
            self.ik.solve(&self.target(t)).map_err(|e| Invalid {
                time_s: t,
                reason: InvalidReason::Reach(e),
            })
        };
        for i in 0..n {
            let t = i as f64 / rate_hz;
            // Samples of a gait that fails V_a or V_sm are kept: the caller reads the margin.
            let (s, _) = self.sample_checked(t, 0.0, &mut data)?;
            let (qp, qm) = (solve(t + h)?, solve(t - h)?);
            let qd = core::array::from_fn(|j| (qp[j] - qm[j]) / (2.0 * h));
            let qdd = core::array::from_fn(|j| (qp[j] - 2.0 * s.q[j] + qm[j]) / (h * h));
            out.push(ReferenceSample { sample: s, qd, qdd });
        }
        Ok(out)
    }
}

/// One foot's sole hull (x, y) relative to its toe joint, flat and facing forward.
pub(crate) fn flat_sole_hull(model: &RobotModel) -> ConvexPolygon {
    let mut d = KinematicsData::default();
    forward_kinematics(
        model,
        model.tree(Root::RightFoot),
        &Pose::IDENTITY,
        &[0.0; NUM_JOINTS],
        &mut d,
    );
    ConvexPolygon::from_points(&crate::support::foot_polygon(
        model,
        &d,
        crate::support::Foot::Right,
    ))
}

/// A foot's orientation rolled about x, then pitched about y (toe down for positive pitch).
fn foot_rotation(roll: f64, pitch: f64) -> DMat3 {
    rotation(Axis::X, roll) * rotation(Axis::Y, pitch)
}

/// A reference sample with rates and accelerations.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSample {
    /// Angles, phase, GCoM, margin.
    pub sample: GaitSample,
    /// theta_dot_ref [rad/s].
    pub qd: JointVector,
    /// theta_ddot_ref [rad/s^2].
    pub qdd: JointVector,
}

/// The result of sampling one gait over a cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// Samples taken (all of the cycle unless stopped early).
    pub samples: usize,
    /// Smallest stability margin seen [m] (negative: the GCoM left the support area).
    pub min_margin_m: f64,
    /// When it occurred [s].
    pub min_margin_time_s: f64,
    /// The first failed condition, if any.
    pub first_invalid: Option<Invalid>,
}

impl Evaluation {
    /// Valid: every sample passed V_l, V_a and V_sm.
    pub fn valid(&self) -> bool {
        self.first_invalid.is_none()
    }
}

impl GaitPlan {
    /// The planned ZMP of each reference sample by the cart-table model, ZMP = GCoM - (z_c / g)
    /// a_c (Eq. 2.9 without the rate of angular momentum): the CoM from the posture on its planned
    /// stance foot, its acceleration by central differences over the periodic cycle. `refs` are
    /// [`GaitPlan::reference`] at `rate` [Hz].
    pub fn planned_zmp(&self, refs: &[ReferenceSample], rate: f64) -> Vec<DVec2> {
        let (model, plan) = (self.model(), self);
        let mut kin = KinematicsData::default();
        let com: Vec<DVec3> = refs
            .iter()
            .map(|r| {
                let t = r.sample.time_s;
                let (right, left) = plan.feet(t);
                let (root, toe) = match plan.phase(t) {
                    SupportPhase::LeftSupport => (Root::LeftFoot, left),
                    _ => (Root::RightFoot, right),
                };
                forward_kinematics(
                    model,
                    model.tree(root),
                    &Pose::new(DMat3::IDENTITY, toe),
                    &r.sample.q,
                    &mut kin,
                );
                center_of_mass(model, &kin)
            })
            .collect();
        let n = com.len();
        let stride = plan.params().step_length_m;
        // Neighbours across the cycle's ends are a stride apart in x.
        let at = |i: isize| {
            let k = i.rem_euclid(n as isize) as usize;
            let shift = i.div_euclid(n as isize) as f64 * stride;
            com[k] + DVec3::new(shift, 0.0, 0.0)
        };
        let g = model.gravity();
        (0..n as isize)
            .map(|i| {
                let c = at(i);
                let a = (at(i + 1) - 2.0 * c + at(i - 1)) * rate * rate;
                DVec2::new(c.x - c.z / g * a.x, c.y - c.z / g * a.y)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests;
