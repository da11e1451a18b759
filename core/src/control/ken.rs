//! The Ken method's support phases (Section 6.5.1, Eq. 6.12-6.13, Figure 6.11; Takahashi and
//! Kawamura 2002): each foot in the air, on its heel, flat or on its toe, and the phases of
//! human-like walking with toe support that those contacts make, estimated from the sensors.
//!
//! The thesis defines the phases by Eq. (6.12), which its text does not reproduce, and detects
//! them by Eq. (6.13) from the heights of toes and heels. Eq. (6.13) as printed cannot be used:
//! its q6 and q7 have the same condition (all four points down), q5 and q8 too (right flat, left
//! heel up), q4 has both feet on their toes, and no case has a foot on its heel alone, which a
//! heel strike is. The thesis then estimates only three phases, by Eq. (6.14) from the foot
//! forces, "since the robot only is able perform static walk". We read the eight phases from
//! Figure 6.11's names (DSP-LT-RH, SSP-LT, DSP-LT, ...: a half cycle of standing on the left
//! foot, rolling onto its toe, the right heel striking, the right foot flat) and the initial
//! double support, and detect each foot's contact from what the robot measures:
//!
//! - **loaded**: Eq. (6.14)'s thresholds with hysteresis ([`super::phase::PhaseEstimator`]);
//! - **on its toe**: the passive toe joint's potentiometer reads a bend of more than
//!   [`KenSettings::toe_bend_rad`] (the foot rotating about the toe joint), or the CoP lies
//!   ahead of the toe joint;
//! - **on its heel**: within [`KenSettings::heel_strike_s`] of the foot becoming loaded, the
//!   sensor's CoP (Eq. 3.4-3.5) lies in the rear [`KenSettings::heel_share`] of the sole between
//!   the heel's back edge and the toe joint. A sensor cannot tell a foot on its heel from a flat
//!   foot loaded at its back (the static gait's front foot in double support, whose CoP sits
//!   there for seconds): the window makes a heel strike the landing event it is;
//! - otherwise **flat**.
//!
//! With the left sensor defective (Section 9.1) the left foot's load is inferred (m g - F_z,r)
//! and its CoP is unknown: it reads flat or, by its potentiometer, on its toe, never on its
//! heel. Phases outside the method (both heels, both toes, a heel with the other foot in the
//! air, both feet in the air) are [`KenPhase::Other`].

use crate::limits::positive;
use crate::model::RobotModel;
use alloc::string::String;

/// One foot's contact with the ground.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FootContact {
    /// Unloaded.
    Air,
    /// Loaded on the heel alone (a heel strike).
    Heel,
    /// Loaded, the sole flat.
    Flat,
    /// Loaded on the toe, the foot rotated about the toe joint (toe off).
    Toe,
}

/// The Ken method's phases and the initial double support (Figure 6.11), `Other` for any pair
/// of contacts outside the method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum KenPhase {
    /// Both feet flat: the initial double support, and the static gait's double support (its
    /// q5).
    Dsp,
    /// On the left foot flat, the right in the air.
    SspL,
    /// On the left toe, the right in the air.
    SspLt,
    /// The left foot on its toe, the right heel striking.
    DspLtRh,
    /// The left foot on its toe, the right flat.
    DspLt,
    /// On the right foot flat, the left in the air.
    SspR,
    /// On the right toe, the left in the air.
    SspRt,
    /// The right foot on its toe, the left heel striking.
    DspRtLh,
    /// The right foot on its toe, the left flat.
    DspRt,
    /// Contacts the method does not have.
    Other,
}

impl KenPhase {
    /// Every phase in the order of their codes (the telemetry's `ken_phase` column) with its
    /// name in Figure 6.11's notation.
    pub const ALL: [(KenPhase, &'static str); 10] = [
        (KenPhase::Dsp, "DSP"),
        (KenPhase::SspL, "SSP-L"),
        (KenPhase::SspLt, "SSP-LT"),
        (KenPhase::DspLtRh, "DSP-LT-RH"),
        (KenPhase::DspLt, "DSP-LT"),
        (KenPhase::SspR, "SSP-R"),
        (KenPhase::SspRt, "SSP-RT"),
        (KenPhase::DspRtLh, "DSP-RT-LH"),
        (KenPhase::DspRt, "DSP-RT"),
        (KenPhase::Other, "other"),
    ];

    /// Its code, the position in [`KenPhase::ALL`].
    pub fn code(self) -> usize {
        Self::ALL
            .iter()
            .position(|(p, _)| *p == self)
            .expect("every phase is listed")
    }

    /// Its name in Figure 6.11's notation.
    pub fn name(self) -> &'static str {
        Self::ALL[self.code()].1
    }

    /// The phase of the contacts of the right and the left foot.
    pub fn of(right: FootContact, left: FootContact) -> Self {
        use FootContact::{Air, Flat, Heel, Toe};
        match (right, left) {
            (Flat, Flat) => KenPhase::Dsp,
            (Air, Flat) => KenPhase::SspL,
            (Air, Toe) => KenPhase::SspLt,
            (Heel, Toe) => KenPhase::DspLtRh,
            (Flat, Toe) => KenPhase::DspLt,
            (Flat, Air) => KenPhase::SspR,
            (Toe, Air) => KenPhase::SspRt,
            (Toe, Heel) => KenPhase::DspRtLh,
            (Toe, Flat) => KenPhase::DspRt,
            _ => KenPhase::Other,
        }
    }
}

/// Thresholds of the contact detection (not in the thesis: Eq. 6.13's epsilons are "determined
/// experimentally" and not given).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KenSettings {
    /// A toe bent by more than this is toe support [rad]. 3 deg: six times the
    /// potentiometer's 0.5 deg noise (standard deviation), half the 0.1 rad the dynamic walk's
    /// toe off rolls through (`dynamic.toe_off_rad`).
    pub toe_bend_rad: f64,
    /// A CoP in this rear share of the sole (from the heel's back edge to the toe joint) is
    /// heel support. 1/4: the heel's half circle is 0.06 m of the sole's 0.23 m behind the toe
    /// joint; a foot standing flat has its CoP near the ankle, about half way.
    pub heel_share: f64,
    /// How long after a foot becomes loaded a rear CoP still counts as heel support [s].
    /// 0.25 s: heel strike to foot flat takes about a tenth of a human gait cycle (0.1 s of
    /// 1 s); our dynamic steps at 0.3 m/s are slower (docs/dynamic.md).
    pub heel_strike_s: f64,
    /// A new phase is reported once it has held this long [s] (0: at once). 20 ms, five samples
    /// at 250 Hz: without it the phase flickers where a CoP crosses a threshold (the dynamic
    /// walk entered SSP-LT 24-31 times for its 10 or so left toe offs).
    #[serde(default = "default_hold_s")]
    pub hold_s: f64,
}

fn default_hold_s() -> f64 {
    0.02
}

impl Default for KenSettings {
    fn default() -> Self {
        Self {
            toe_bend_rad: 3f64.to_radians(),
            heel_share: 0.25,
            heel_strike_s: 0.25,
            hold_s: default_hold_s(),
        }
    }
}

impl KenSettings {
    /// Checks the domains; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        positive("toe_bend_rad", self.toe_bend_rad)?;
        positive("heel_strike_s", self.heel_strike_s)?;
        crate::limits::non_negative("hold_s", self.hold_s)?;
        if !(self.heel_share > 0.0 && self.heel_share < 1.0) {
            return Err(alloc::format!(
                "heel_share = {}: must be in (0, 1)",
                self.heel_share
            ));
        }
        Ok(())
    }
}

/// What one foot's sensors say.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootReading {
    /// Loaded by Eq. (6.14)'s thresholds.
    pub loaded: bool,
    /// The toe joint's angle from its potentiometer [rad].
    pub toe_rad: f64,
    /// The CoP along the sole from the toe joint [m] (`None`: not measured).
    pub cop_x_m: Option<f64>,
}

/// The contact classifier for one robot's feet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KenEstimator {
    settings: KenSettings,
    /// x of the heel's back edge from the toe joint [m] (negative).
    heel_back_x_m: f64,
    /// How long each foot (right, left) has been loaded [s] (infinite: from the start).
    loaded_s: [f64; 2],
    /// The phase reported, and a different one the contacts show with how long they have.
    reported: KenPhase,
    candidate: (KenPhase, f64),
}

impl KenEstimator {
    /// For `model`'s soles.
    pub fn new(model: &RobotModel, settings: KenSettings) -> Self {
        let f = &model.params().foot;
        Self {
            settings,
            heel_back_x_m: f.heel_centre_x_m - f.half_width_m,
            // A robot starts standing: no landing to see.
            loaded_s: [f64::INFINITY; 2],
            reported: KenPhase::Dsp,
            candidate: (KenPhase::Dsp, 0.0),
        }
    }

    /// One foot's contact, loaded for `loaded_s`.
    pub fn contact(&self, r: &FootReading, loaded_s: f64) -> FootContact {
        if !r.loaded {
            return FootContact::Air;
        }
        let heel_edge = self.heel_back_x_m * (1.0 - self.settings.heel_share);
        let landing = loaded_s < self.settings.heel_strike_s;
        match r.cop_x_m {
            _ if r.toe_rad.abs() > self.settings.toe_bend_rad => FootContact::Toe,
            Some(x) if x > 0.0 => FootContact::Toe,
            Some(x) if landing && x < heel_edge => FootContact::Heel,
            _ => FootContact::Flat,
        }
    }

    /// The phase of the feet (right, left) one sample of `dt` on: the contacts' phase once it
    /// has held for [`KenSettings::hold_s`].
    pub fn update(&mut self, feet: &[FootReading; 2], dt: f64) -> KenPhase {
        for (t, r) in self.loaded_s.iter_mut().zip(feet) {
            *t = if r.loaded { *t + dt } else { 0.0 };
        }
        let seen = KenPhase::of(
            self.contact(&feet[0], self.loaded_s[0]),
            self.contact(&feet[1], self.loaded_s[1]),
        );
        if seen == self.reported {
            self.candidate = (seen, 0.0);
        } else {
            let held = if seen == self.candidate.0 {
                self.candidate.1 + dt
            } else {
                dt
            };
            self.candidate = (seen, held);
            // Half a sample's slack: held is a sum of dt's.
            if held >= self.settings.hold_s - 0.5 * dt {
                self.reported = seen;
            }
        }
        self.reported
    }
}

/// A potentiometer's angle from its A/D counts (`bits` over `span_rad`, the middle at 0 rad).
pub fn potentiometer_rad(counts: u16, bits: u32, span_rad: f64) -> f64 {
    let full = f64::from(1u32 << bits.min(24));
    (f64::from(counts) - full / 2.0) / full * span_rad
}

#[cfg(test)]
mod tests {
    use super::*;

    fn foot(loaded: bool, toe_deg: f64, cop_x_m: Option<f64>) -> FootReading {
        FootReading {
            loaded,
            toe_rad: toe_deg.to_radians(),
            cop_x_m,
        }
    }

    #[test]
    fn contacts_from_load_toe_bend_and_centre_of_pressure() {
        let k = KenEstimator::new(&RobotModel::thesis(), KenSettings::default());
        // The thesis foot: heel back edge 0.23 m behind the toe joint; the rear quarter is
        // behind -0.1725 m. Just landed (0.1 s loaded):
        let c = |r: FootReading| k.contact(&r, 0.1);
        assert_eq!(c(foot(false, 20.0, Some(-0.2))), FootContact::Air);
        assert_eq!(c(foot(true, 0.0, Some(-0.20))), FootContact::Heel);
        assert_eq!(c(foot(true, 0.0, Some(-0.12))), FootContact::Flat);
        assert_eq!(c(foot(true, 0.0, Some(0.02))), FootContact::Toe);
        assert_eq!(c(foot(true, 8.0, Some(-0.05))), FootContact::Toe);
        assert_eq!(c(foot(true, -8.0, None)), FootContact::Toe);
        // No CoP (a defective sensor): flat unless the toe is bent.
        assert_eq!(c(foot(true, 1.0, None)), FootContact::Flat);
        // Loaded for a second, a rear CoP is a flat foot loaded at its back.
        assert_eq!(
            k.contact(&foot(true, 0.0, Some(-0.20)), 1.0),
            FootContact::Flat
        );
    }

    #[test]
    fn a_heel_strike_is_seen_only_while_the_foot_lands() {
        let mut k = KenEstimator::new(
            &RobotModel::thesis(),
            KenSettings {
                hold_s: 0.0,
                ..KenSettings::default()
            },
        );
        let dt = 0.004;
        let stance = foot(true, 0.0, Some(-0.1));
        // Standing on the left, the right foot in the air, then landing on its heel.
        assert_eq!(
            k.update(&[foot(false, 0.0, None), stance], dt),
            KenPhase::SspL
        );
        let heel = foot(true, 0.0, Some(-0.21));
        let phases: alloc::vec::Vec<KenPhase> =
            (0..100).map(|_| k.update(&[heel, stance], dt)).collect();
        // 0.25 s of heel strike (62 samples of 4 ms; a heel with the other foot flat is not in
        // Figure 6.11: `Other`), then the same reading is a flat foot.
        let struck = phases.iter().filter(|p| **p == KenPhase::Other).count();
        assert!((61..=63).contains(&struck), "{struck}");
        assert_eq!(phases[99], KenPhase::Dsp);
    }

    #[test]
    fn a_half_cycle_of_toe_supported_walking_runs_through_figure_6_11() {
        use FootContact::{Air, Flat, Heel, Toe};
        // Standing on the left, rolling onto its toe, the right heel striking, the right flat,
        // then standing on the right.
        let seq = [
            (Flat, Flat),
            (Air, Flat),
            (Air, Toe),
            (Heel, Toe),
            (Flat, Toe),
            (Flat, Air),
            (Toe, Air),
            (Toe, Heel),
            (Toe, Flat),
        ];
        let phases: alloc::vec::Vec<usize> = seq
            .iter()
            .map(|(r, l)| KenPhase::of(*r, *l).code())
            .collect();
        assert_eq!(phases, (0..9).collect::<alloc::vec::Vec<_>>());
        // Outside the method.
        for (r, l) in [
            (Heel, Heel),
            (Toe, Toe),
            (Heel, Air),
            (Air, Air),
            (Heel, Flat),
        ] {
            assert_eq!(KenPhase::of(r, l), KenPhase::Other);
        }
    }

    #[test]
    fn a_new_phase_is_reported_once_it_has_held() {
        let mut k = KenEstimator::new(&RobotModel::thesis(), KenSettings::default());
        let dt = 0.004;
        let flat = foot(true, 0.0, Some(-0.1));
        let toe = foot(true, 10.0, Some(-0.1));
        assert_eq!(k.update(&[flat, flat], dt), KenPhase::Dsp);
        // A blip of two samples on the right toe is not reported ...
        for _ in 0..2 {
            assert_eq!(k.update(&[toe, flat], dt), KenPhase::Dsp);
        }
        assert_eq!(k.update(&[flat, flat], dt), KenPhase::Dsp);
        // ... five samples (20 ms) are, from the fifth.
        let phases: alloc::vec::Vec<KenPhase> =
            (0..6).map(|_| k.update(&[toe, flat], dt)).collect();
        assert_eq!(phases[3], KenPhase::Dsp);
        assert_eq!(phases[4], KenPhase::DspRt);
        assert_eq!(phases[5], KenPhase::DspRt);
    }

    #[test]
    fn the_potentiometer_reads_zero_in_its_middle_and_its_span_at_the_ends() {
        let span = 270f64.to_radians();
        assert_eq!(potentiometer_rad(512, 10, span), 0.0);
        assert!((potentiometer_rad(0, 10, span) + span / 2.0).abs() < 1e-12);
        let step = potentiometer_rad(513, 10, span);
        assert!((step - span / 1024.0).abs() < 1e-15);
    }

    #[test]
    fn settings_out_of_their_domain_are_refused_by_name() {
        let bad = KenSettings {
            heel_share: 1.0,
            ..KenSettings::default()
        };
        assert!(bad.validate().unwrap_err().contains("heel_share"));
        let bad = KenSettings {
            toe_bend_rad: -1.0,
            ..KenSettings::default()
        };
        assert!(bad.validate().unwrap_err().contains("toe_bend_rad"));
        KenSettings::default().validate().unwrap();
    }
}
