//! Dysfunctional gait patterns (limping), made "through control of the robot, and not by any
//! mechanical changes to the structure" (thesis line ~254): each pattern changes what the gait
//! asks of IK (feet, pelvis, torso) and, for the antalgic gait, the timing of the steps; IK, the
//! joint limits of Table 7.2 and the stability check of Section 7.3 are the healthy gait's.
//! `docs/gait-analysis.md` gives each pattern's clinical description and how it maps to the
//! robot's joints.
//!
//! A pattern is a list of impairments, each a dysfunction on a side with a severity in 0..1;
//! they combine by adding their offsets (the antalgic time warp composes with the rest). The
//! healthy gait is the empty list, and then the plan is exactly the healthy one.

use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;
use core::fmt;
use serde::{Deserialize, Serialize};

/// A dysfunction of clinical gait analysis that the robot can imitate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Dysfunction {
    /// Stiff-knee gait: the swing knee's flexion is capped, the foot clearance kept by hip
    /// hiking (pelvis raised on the swing side) and circumduction (the swing foot swung out).
    StiffKnee,
    /// Drop foot: the ankle cannot dorsiflex in swing, the foot hangs toe-down; the robot
    /// compensates with steppage (a higher lift) and hip hiking.
    DropFoot,
    /// Hip abductor weakness (Trendelenburg): in stance on the weak side the pelvis drops on the
    /// other side, and the torso leans over the stance leg.
    Trendelenburg,
    /// Antalgic gait: a shortened single stance on the painful side (the other side's longer).
    Antalgic,
    /// Functional leg-length difference: one knee kept flexed, the pelvis lower on that side.
    LegLength,
    /// Crouch gait: knees and hips flexed through stance (the pelvis lower, tilted forward).
    Crouch,
}

impl Dysfunction {
    /// Every dysfunction, in the order of the issue and the docs.
    pub const ALL: [Dysfunction; 6] = [
        Dysfunction::StiffKnee,
        Dysfunction::DropFoot,
        Dysfunction::Trendelenburg,
        Dysfunction::Antalgic,
        Dysfunction::LegLength,
        Dysfunction::Crouch,
    ];

    /// The name in scenario names (`stiff-knee`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Dysfunction::StiffKnee => "stiff-knee",
            Dysfunction::DropFoot => "drop-foot",
            Dysfunction::Trendelenburg => "trendelenburg",
            Dysfunction::Antalgic => "antalgic",
            Dysfunction::LegLength => "leg-length",
            Dysfunction::Crouch => "crouch",
        }
    }

    /// The dysfunction of a name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|d| d.name() == name)
    }
}

/// The side of the body an impairment is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Side {
    /// The right leg (green in the figures).
    Right,
    /// The left leg (blue).
    Left,
}

impl Side {
    /// `right` / `left`.
    pub fn name(self) -> &'static str {
        match self {
            Side::Right => "right",
            Side::Left => "left",
        }
    }

    /// The side of a name (`right`, `left`).
    pub fn from_name(name: &str) -> Option<Self> {
        [Side::Right, Side::Left]
            .into_iter()
            .find(|s| s.name() == name)
    }

    /// +1 for the right side, -1 for the left: the sign that mirrors an offset.
    fn sign(self) -> f64 {
        match self {
            Side::Right => 1.0,
            Side::Left => -1.0,
        }
    }
}

/// One impairment: a dysfunction on a side with a severity (0 healthy, 1 the most this
/// imitation goes to).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Impairment {
    /// What is impaired.
    pub dysfunction: Dysfunction,
    /// On which side.
    pub side: Side,
    /// How much, 0..1.
    pub severity: f64,
}

/// How large each pattern gets at severity 1 (our choices: the thesis has no limping gait; each
/// is sized from the clinical descriptions in `docs/gait-analysis.md` and kept small enough that
/// the healthy gait's joint limits and stability margin can still be met at severity 0.5).
pub mod extent {
    /// Stiff knee: share of the swing foot's lift removed (the knee then flexes less).
    pub const STIFF_KNEE_LIFT_CUT: f64 = 0.6;
    /// Stiff knee / drop foot: hip hiking, the pelvis raised on the swing side [rad] (4 deg).
    pub const HIP_HIKE_RAD: f64 = 4.0 * core::f64::consts::PI / 180.0;
    /// Stiff knee: circumduction, the swing foot swung outward at mid-swing [m].
    pub const CIRCUMDUCTION_M: f64 = 0.04;
    /// Drop foot: the swing foot's toe-down pitch at mid-swing [rad] (20 deg).
    pub const DROP_FOOT_PITCH_RAD: f64 = 20.0 * core::f64::consts::PI / 180.0;
    /// Drop foot: steppage, extra lift of the swing foot [m].
    pub const STEPPAGE_M: f64 = 0.0;
    /// Trendelenburg: pelvic drop on the swing side in stance on the weak side [rad] (6 deg).
    pub const PELVIC_DROP_RAD: f64 = 6.0 * core::f64::consts::PI / 180.0;
    /// Trendelenburg: extra torso lean over the stance leg [rad] (8 deg).
    pub const TORSO_LEAN_RAD: f64 = 8.0 * core::f64::consts::PI / 180.0;
    /// Antalgic: share of the painful side's single stance removed (the other side's grows by
    /// as much; the cycle time is kept).
    pub const ANTALGIC_SHORTENING: f64 = 0.4;
    /// Leg length: pelvic obliquity, the pelvis lower on the flexed side [rad] (4 deg).
    pub const OBLIQUITY_RAD: f64 = 4.0 * core::f64::consts::PI / 180.0;
    /// Leg length: the pelvis lowered [m].
    pub const LEG_LENGTH_DROP_M: f64 = 0.01;
    /// Crouch: the pelvis lowered through the cycle [m]. Small: with the feet flat every
    /// centimetre costs the rear ankle about 3 deg of dorsiflexion, and Table 7.2 leaves it
    /// 23.67 deg, which Table 7.3's gait already nearly uses (`docs/gait-analysis.md`).
    pub const CROUCH_DROP_M: f64 = 0.02;
    /// Crouch: the pelvis moved back over the heels [m] (what keeps the ankles within limits
    /// longest, 0-6 cm tried).
    pub const CROUCH_BACK_M: f64 = 0.03;
    /// Crouch: the pelvis tilted forward (anterior tilt) [rad] (8 deg).
    pub const CROUCH_TILT_RAD: f64 = 8.0 * core::f64::consts::PI / 180.0;
    /// Crouch: the trunk leaned forward [rad] (11.5 deg), which brings the GCoM back over the
    /// feet as the pelvis moves back.
    pub const CROUCH_TRUNK_LEAN_RAD: f64 = 0.2;
}

/// A pattern refused: why, naming the part.
#[derive(Clone, Debug, PartialEq)]
pub struct PatternError(pub String);

impl fmt::Display for PatternError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// At most this many impairments combine in one pattern.
pub const MAX_IMPAIRMENTS: usize = 6;

/// Checks a pattern: severities within 0..1, a dysfunction at most once per side.
pub fn validate(pattern: &[Impairment]) -> Result<(), PatternError> {
    if pattern.len() > MAX_IMPAIRMENTS {
        return Err(PatternError(format!(
            "pattern: {} impairments, at most {MAX_IMPAIRMENTS}",
            pattern.len()
        )));
    }
    for (i, p) in pattern.iter().enumerate() {
        if !(p.severity.is_finite() && (0.0..=1.0).contains(&p.severity)) {
            return Err(PatternError(format!(
                "pattern/{i}/severity = {}: must be within 0..1",
                p.severity
            )));
        }
        if pattern[..i]
            .iter()
            .any(|q| q.dysfunction == p.dysfunction && q.side == p.side)
        {
            return Err(PatternError(format!(
                "pattern/{i}: {} on the {} side twice",
                p.dysfunction.name(),
                p.side.name()
            )));
        }
    }
    Ok(())
}

/// Parses `name:side:severity[+name:side:severity...]` (`stiff-knee:right:0.5`).
pub fn parse(text: &str) -> Result<Vec<Impairment>, PatternError> {
    let mut out = Vec::new();
    for part in text.split('+') {
        let fields: Vec<&str> = part.trim().split(':').collect();
        let [name, side, severity] = fields[..] else {
            return Err(PatternError(format!(
                "pattern {}: give NAME:SIDE:SEVERITY (e.g. stiff-knee:right:0.5)",
                crate::limits::echo_quoted(part)
            )));
        };
        let dysfunction = Dysfunction::from_name(name).ok_or_else(|| {
            let names: Vec<&str> = Dysfunction::ALL.iter().map(|d| d.name()).collect();
            PatternError(format!(
                "pattern {}: unknown; known: {}",
                crate::limits::echo_quoted(name),
                names.join(", ")
            ))
        })?;
        let side = Side::from_name(side).ok_or_else(|| {
            PatternError(format!(
                "pattern side {}: right or left",
                crate::limits::echo_quoted(side)
            ))
        })?;
        let severity: f64 = severity.trim().parse().map_err(|_| {
            PatternError(format!(
                "pattern severity {}: a number within 0..1",
                crate::limits::echo_quoted(severity)
            ))
        })?;
        out.push(Impairment {
            dysfunction,
            side,
            severity,
        });
    }
    validate(&out)?;
    Ok(out)
}

/// The text [`parse`] reads: `stiff-knee:right:0.5+crouch:left:0.2` (empty for healthy).
pub fn to_text(pattern: &[Impairment]) -> String {
    let parts: Vec<String> = pattern
        .iter()
        .map(|p| format!("{}:{}:{}", p.dysfunction.name(), p.side.name(), p.severity))
        .collect();
    parts.join("+")
}

/// What the pattern adds to the healthy gait's targets at one instant (all zero when healthy).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Offsets {
    /// Pelvis roll about x [rad] (positive raises the left side).
    pub pelvis_roll_rad: f64,
    /// Pelvis pitch about y [rad] (positive tilts it forward).
    pub pelvis_pitch_rad: f64,
    /// Pelvis forward shift [m].
    pub pelvis_x_m: f64,
    /// Pelvis sideways shift [m] (with the height, what turns a roll about the pelvis centre
    /// into one about a hip).
    pub pelvis_y_m: f64,
    /// Pelvis height [m].
    pub pelvis_z_m: f64,
    /// Torso roll about x [rad] (positive tilts it to -y, the right).
    pub torso_roll_rad: f64,
    /// Torso pitch about y [rad] (positive leans it forward).
    pub torso_pitch_rad: f64,
    /// Per foot (right, left): the factor on the swing lift.
    pub lift_factor: [f64; 2],
    /// Per foot: extra lift in swing [m].
    pub lift_m: [f64; 2],
    /// Per foot: lateral offset, outward positive [m].
    pub outward_m: [f64; 2],
    /// Per foot: toe-down pitch about y [rad].
    pub foot_pitch_rad: [f64; 2],
    /// Per foot: roll about x [rad]: a swing foot rolls with its leg (hip hiking tilts the
    /// pelvis, circumduction the leg) instead of the ankle roll holding it level, as a free
    /// foot does; zero at touch-down.
    pub foot_roll_rad: [f64; 2],
}

/// The leg length the circumduction's foot roll is reckoned with (hip to ankle at the
/// stance posture of Table 7.3, about 0.75 m) [m].
const LEG_LENGTH_M: f64 = 0.75;

/// The hip roll axes relative to the pelvis reference IK places (right, left: y, z) [m]: 0.14 m
/// to each side and 0.064 m below, from forward kinematics of the thesis model (Table 5.2's
/// offsets). A pelvic roll in a pattern turns about one hip, as a person's pelvis does (the
/// stance hip in a hike or a Trendelenburg drop, the longer leg's in an obliquity), so that
/// leg's length is not asked to change; with an edited model the pivot is near, not at, the hip.
pub const HIP_FROM_PELVIS_M: [[f64; 2]; 2] = [[-0.14, -0.064], [0.14, -0.064]];

/// Adds a pelvic roll by `roll` about the hip of leg `pivot` (0 right, 1 left): the roll and
/// the pelvis shift that keeps that hip where it was.
fn roll_about_hip(o: &mut Offsets, roll: f64, pivot: usize) {
    let [y, z] = HIP_FROM_PELVIS_M[pivot];
    let (sin, cos) = (libm::sin(roll), libm::cos(roll));
    o.pelvis_roll_rad += roll;
    o.pelvis_y_m += y - (y * cos - z * sin);
    o.pelvis_z_m += z - (y * sin + z * cos);
}

/// Where in the cycle each foot is: its swing bump (0 at lift-off and touch-down, 1 mid swing),
/// its stance bump (the same over the other foot's swing), and its swing progress.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CyclePoint {
    /// Per foot (right, left): sin^2 of pi x swing progress, 0 outside the swing.
    pub swing: [f64; 2],
    /// Per foot: the other foot's swing bump (this foot alone carries the robot).
    pub stance: [f64; 2],
}

/// The offsets of `pattern` at a cycle point.
pub fn offsets(pattern: &[Impairment], c: &CyclePoint) -> Offsets {
    use extent::*;
    let mut o = Offsets {
        lift_factor: [1.0; 2],
        ..Offsets::default()
    };
    for p in pattern {
        let s = p.severity;
        let k = usize::from(p.side == Side::Left);
        // Raising the right side of the pelvis is a negative roll, the left a positive one.
        let up = -p.side.sign();
        match p.dysfunction {
            Dysfunction::StiffKnee => {
                o.lift_factor[k] *= 1.0 - STIFF_KNEE_LIFT_CUT * s;
                let hike = up * HIP_HIKE_RAD * s * c.swing[k];
                let out = CIRCUMDUCTION_M * s * c.swing[k];
                roll_about_hip(&mut o, hike, 1 - k);
                o.outward_m[k] += out;
                // The right leg swung out (to -y) is a negative roll, the left a positive one.
                o.foot_roll_rad[k] += hike - p.side.sign() * libm::atan2(out, LEG_LENGTH_M);
            }
            Dysfunction::DropFoot => {
                let hike = up * HIP_HIKE_RAD * s * c.swing[k];
                o.foot_pitch_rad[k] += DROP_FOOT_PITCH_RAD * s * c.swing[k];
                o.lift_m[k] += STEPPAGE_M * s * c.swing[k];
                roll_about_hip(&mut o, hike, 1 - k);
                o.foot_roll_rad[k] += hike;
            }
            Dysfunction::Trendelenburg => {
                // In stance on the weak side the other side drops (the weak side is then the
                // higher: `up`), and the torso leans over the stance leg (positive torso roll
                // leans right).
                roll_about_hip(&mut o, up * PELVIC_DROP_RAD * s * c.stance[k], k);
                o.torso_roll_rad += p.side.sign() * TORSO_LEAN_RAD * s * c.stance[k];
            }
            Dysfunction::Antalgic => {}
            Dysfunction::LegLength => {
                roll_about_hip(&mut o, -up * OBLIQUITY_RAD * s, 1 - k);
                o.pelvis_z_m -= LEG_LENGTH_DROP_M * s;
            }
            Dysfunction::Crouch => {
                // Knees and hips flex as the pelvis sinks; the pelvis moves back over the
                // heels and the trunk leans forward to keep the GCoM over the feet.
                o.pelvis_z_m -= CROUCH_DROP_M * s;
                o.pelvis_x_m -= CROUCH_BACK_M * s;
                o.pelvis_pitch_rad += CROUCH_TILT_RAD * s;
                o.torso_pitch_rad += CROUCH_TRUNK_LEAN_RAD * s;
            }
        }
    }
    o
}

/// The antalgic time warp: the real duration of each foot's single stance as a factor of the
/// healthy one (right, left); 1 without an antalgic impairment. The painful side's stance
/// shortens by [`extent::ANTALGIC_SHORTENING`] x severity and the other's lengthens as much.
pub fn stance_factors(pattern: &[Impairment]) -> [f64; 2] {
    let mut f = [1.0, 1.0];
    for p in pattern {
        if p.dysfunction == Dysfunction::Antalgic {
            let d = extent::ANTALGIC_SHORTENING * p.severity;
            let k = usize::from(p.side == Side::Left);
            f[k] -= d;
            f[1 - k] += d;
        }
    }
    // Each side gains what the other loses (0.6..1.4 each), so the cycle time is kept.
    f
}

/// Real time within a single stance of healthy duration `t_ssp` that the warp with `factor`
/// spends reaching plan progress `u` (0..1): `t_ssp (u + c (u - sin(2 pi u) / (2 pi)))` with
/// `c = factor - 1`: the plan's rate is 1 at both ends (no jump in the reference's speed) and
/// the whole stance takes `factor x t_ssp`.
fn real_of_progress(u: f64, factor: f64, t_ssp: f64) -> f64 {
    let c = factor - 1.0;
    let tau = 2.0 * core::f64::consts::PI;
    t_ssp * (u + c * (u - libm::sin(tau * u) / tau))
}

/// The plan progress (0..1) at real time `t` (0..factor x t_ssp) into a warped stance: the
/// inverse of [`real_of_progress`] by Newton's method (monotone for factor > 1/2; bisection
/// guards the rest).
pub fn progress_of_real(t: f64, factor: f64, t_ssp: f64) -> f64 {
    if (factor - 1.0).abs() < 1e-15 {
        return (t / t_ssp).clamp(0.0, 1.0);
    }
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    let mut u = (t / (factor * t_ssp)).clamp(0.0, 1.0);
    for _ in 0..60 {
        let f = real_of_progress(u, factor, t_ssp) - t;
        if f.abs() < 1e-13 * t_ssp {
            break;
        }
        if f > 0.0 {
            hi = u;
        } else {
            lo = u;
        }
        let c = factor - 1.0;
        let df = t_ssp * (1.0 + c * (1.0 - libm::cos(2.0 * core::f64::consts::PI * u)));
        let next = u - f / df;
        u = if df > 0.0 && next > lo && next < hi {
            next
        } else {
            0.5 * (lo + hi)
        };
    }
    u
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_print_round_trip() {
        let p = parse("stiff-knee:right:0.5+crouch:left:0.25").unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p[0].dysfunction, Dysfunction::StiffKnee);
        assert_eq!(p[1].side, Side::Left);
        assert_eq!(parse(&to_text(&p)).unwrap(), p);
        for bad in [
            "limp:right:0.5",
            "stiff-knee:up:0.5",
            "stiff-knee:right:1.5",
            "stiff-knee:right:nan",
            "stiff-knee:right",
            "crouch:left:0.1+crouch:left:0.2",
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn healthy_has_no_offsets() {
        let c = CyclePoint {
            swing: [1.0, 0.0],
            stance: [0.0, 1.0],
        };
        let o = offsets(&[], &c);
        assert_eq!(o.lift_factor, [1.0, 1.0]);
        assert_eq!(o.pelvis_roll_rad, 0.0);
        assert_eq!(stance_factors(&[]), [1.0, 1.0]);
    }

    #[test]
    fn the_warp_inverts_and_keeps_the_ends() {
        for factor in [0.6, 0.8, 1.0, 1.2, 1.4] {
            let t_ssp = 9.0;
            let total = real_of_progress(1.0, factor, t_ssp);
            assert!((total - factor * t_ssp).abs() < 1e-12);
            for i in 0..=50 {
                let u = i as f64 / 50.0;
                let t = real_of_progress(u, factor, t_ssp);
                assert!((progress_of_real(t, factor, t_ssp) - u).abs() < 1e-10);
            }
            // The rate at both ends is the healthy one (du/dt = 1 / t_ssp).
            let h = 1e-6;
            let rate = (progress_of_real(h * t_ssp, factor, t_ssp)) / (h * t_ssp);
            assert!((rate * t_ssp - 1.0).abs() < 1e-4, "{factor}: {rate}");
        }
    }

    #[test]
    fn antalgic_moves_stance_time_to_the_other_side() {
        let p = parse("antalgic:left:0.5").unwrap();
        let f = stance_factors(&p);
        assert!((f[1] - 0.8).abs() < 1e-12 && (f[0] - 1.2).abs() < 1e-12);
    }
}
