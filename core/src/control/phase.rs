//! The phase estimator (Section 6.5) and the ZMP estimator (Section 6.2).
//!
//! Phase, Eq. (6.14): the vertical foot forces against thresholds, with hysteresis so impacts
//! and lift-offs do not flicker. With the left FTS defective (the real robot's state, on by
//! default) the left force is what the right one leaves of the weight, m g - F_z,r: in static
//! gait the feet carry the whole weight. Eq. (6.13)'s height rule is the option
//! [`phase_from_heights`].
//!
//! ZMP: the measured CoP where a sensor can see it, else the model's GCoM from the estimated
//! angles, as Section 6.2 describes: with both sensors always measured; with the left one
//! defective, measured in SSP-R, the model GCoM in SSP-L, and in double support
//! [`ZmpSource::SplitForces`]: the right CoP alone is not the robot's ZMP there (part of the
//! weight is on the unmeasured foot), but the split of the weight between the feet is measured
//! (docs/control.md).

use super::ken::KenSettings;
use crate::trajectory::SupportPhase;
use alloc::format;
use alloc::string::String;

/// Thresholds of the phase estimator.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseSettings {
    /// A foot counts as loaded above this fraction of the weight.
    pub on_fraction: f64,
    /// ... and as unloaded below this one (hysteresis).
    pub off_fraction: f64,
    /// The left FTS is defective (Section 6.2): its force is inferred.
    pub left_fts_defective: bool,
    /// How the double support phase splits the robot between the right and the left model.
    #[serde(default)]
    pub weight_mode: WeightMode,
    /// Add the weight of the parts below each sensor (the foot and its toe, 2.49 kg: 3.9 % of
    /// the robot's weight) back to what it measures, so the thresholds compare the ground's
    /// force rather than the ground's force less the foot's weight (issue 16: the measured force
    /// of a foot that touched down stays below 15 % of the weight until the ground carries
    /// 19 %), and the balance point is the ground's CoP and force split
    /// ([`super::zmp::ZmpEstimator::with_foot_weight`]). The foot is taken as level and at
    /// rest: the static gait sets its feet down flat. Not in the thesis, which does not say how
    /// its thresholds or its centre of pressure treat the foot's own weight.
    #[serde(default)]
    pub foot_weight_compensation: bool,
    /// Where double support's balance point comes from in y while the left sensor is
    /// defective ([`zmp_source`]).
    #[serde(default)]
    pub double_support_y: DoubleSupportY,
    /// The Ken method's contact thresholds ([`super::ken`]; an observer: the control law uses
    /// the three phases of Eq. 6.14).
    #[serde(default)]
    pub ken: KenSettings,
}

/// The balance point's y in double support with the left FTS defective.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DoubleSupportY {
    /// The thesis's (Section 6.2): the right CoP and the left foot's inferred share m g - F_z,r
    /// at its sole's centre. Where on its 0.12 m width the left share acts is unknown: the
    /// error is up to F_z,l / (m g) x 0.06 m (standing on Table 7.3's first posture the left
    /// foot carries 50-115 N on its inner edge: 5-11 mm, as large as Section 6.4's step).
    #[default]
    Forces,
    /// The model GCoM from the estimated angles, as x already is in that phase (its error is
    /// the estimator's and the model's masses', not the left share's unknown CoP).
    ModelGcom,
}

/// The double support weight w of the right model (Eq. 6.8-6.10 blend the two models with it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WeightMode {
    /// Eq. (6.15): from where the model GCoM lies between the feet (the thesis's rule).
    #[default]
    Gcom,
    /// The measured split of the vertical foot forces, F_z,r / (F_z,r + F_z,l) (the left one
    /// inferred when its sensor is defective): not in the thesis, offered to compare.
    Forces,
    /// Always 1/2 in double support.
    Half,
}

impl WeightMode {
    /// Every mode with its name in presets (`"gcom"`, `"forces"`, `"half"`).
    pub const ALL: [(WeightMode, &'static str); 3] = [
        (WeightMode::Gcom, "gcom"),
        (WeightMode::Forces, "forces"),
        (WeightMode::Half, "half"),
    ];
}

/// Weight of the right model from the vertical foot forces [N]: the share the right foot
/// carries (1/2 when neither carries anything).
pub fn force_weight(right_n: f64, left_n: f64) -> f64 {
    let (r, l) = (right_n.max(0.0), left_n.max(0.0));
    if r + l > 1e-9 { r / (r + l) } else { 0.5 }
}

impl Default for PhaseSettings {
    fn default() -> Self {
        Self {
            on_fraction: 0.15,
            off_fraction: 0.05,
            left_fts_defective: true,
            weight_mode: WeightMode::Gcom,
            foot_weight_compensation: false,
            double_support_y: DoubleSupportY::Forces,
            ken: KenSettings::default(),
        }
    }
}

impl PhaseSettings {
    /// Checks the thresholds' order; the error names the fields.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.off_fraction >= 0.0
            && self.off_fraction < self.on_fraction
            && self.on_fraction <= 1.0)
        {
            return Err(format!(
                "on_fraction/off_fraction: need 0 <= off_fraction ({}) < on_fraction ({}) <= 1",
                self.off_fraction, self.on_fraction
            ));
        }
        self.ken.validate().map_err(|e| format!("ken/{e}"))?;
        Ok(())
    }
}

/// Eq. (6.14) with hysteresis.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseEstimator {
    settings: PhaseSettings,
    weight_n: f64,
    /// Weight of the parts below each sensor (right, left) [N].
    foot_weight_n: [f64; 2],
    loaded: [bool; 2],
}

impl PhaseEstimator {
    /// For a robot of weight `weight_n`, starting in `phase`.
    pub fn new(settings: PhaseSettings, weight_n: f64, phase: SupportPhase) -> Self {
        let loaded = match phase {
            SupportPhase::DoubleSupport => [true, true],
            SupportPhase::RightSupport => [true, false],
            SupportPhase::LeftSupport => [false, true],
        };
        Self {
            settings,
            weight_n,
            foot_weight_n: [0.0; 2],
            loaded,
        }
    }

    /// The weight of the parts below the right and the left sensor [N], which
    /// [`PhaseSettings::foot_weight_compensation`] adds back.
    pub fn with_foot_weight(mut self, foot_weight_n: [f64; 2]) -> Self {
        self.foot_weight_n = foot_weight_n;
        self
    }

    /// The ground's vertical forces on the feet (right, left) [N] from the measured ones: the
    /// feet's weight added back when compensating, the left one what the right one leaves of
    /// the robot's weight when its sensor is defective.
    pub fn ground_forces_n(&self, right_n: f64, left_n: f64) -> [f64; 2] {
        let below = if self.settings.foot_weight_compensation {
            self.foot_weight_n
        } else {
            [0.0; 2]
        };
        self.ground_forces_below(right_n, left_n, below)
    }

    /// [`Self::ground_forces_n`] with the feet's weight always added back, whatever
    /// `foot_weight_compensation` says (for the posture law's closed chain).
    pub fn ground_forces_with_feet_n(&self, right_n: f64, left_n: f64) -> [f64; 2] {
        self.ground_forces_below(right_n, left_n, self.foot_weight_n)
    }

    /// The measured forces with `below` (right, left) [N] added back, the left one inferred
    /// from the weight when its sensor is defective.
    fn ground_forces_below(&self, right_n: f64, left_n: f64, below: [f64; 2]) -> [f64; 2] {
        let right = right_n + below[0];
        let left = if self.settings.left_fts_defective {
            self.weight_n - right
        } else {
            left_n + below[1]
        };
        [right, left]
    }

    /// The settings.
    pub fn settings(&self) -> &PhaseSettings {
        &self.settings
    }

    /// The phase for measured vertical forces (right, left) [N]; the left one is ignored when
    /// its sensor is defective. Non-finite forces keep the last phase.
    pub fn update(&mut self, right_n: f64, left_n: f64) -> SupportPhase {
        for (k, f) in self
            .ground_forces_n(right_n, left_n)
            .into_iter()
            .enumerate()
        {
            if !f.is_finite() {
                continue;
            }
            let fraction = f / self.weight_n;
            if self.loaded[k] && fraction < self.settings.off_fraction {
                self.loaded[k] = false;
            } else if !self.loaded[k] && fraction > self.settings.on_fraction {
                self.loaded[k] = true;
            }
        }
        self.phase()
    }

    /// Whether each foot (right, left) counts as loaded now.
    pub fn loaded(&self) -> [bool; 2] {
        self.loaded
    }

    /// The current phase (both unloaded, e.g. a fall, reads as double support).
    pub fn phase(&self) -> SupportPhase {
        match self.loaded {
            [true, false] => SupportPhase::RightSupport,
            [false, true] => SupportPhase::LeftSupport,
            _ => SupportPhase::DoubleSupport,
        }
    }
}

/// Eq. (6.13) reduced to the static gait's three phases: a foot whose toe and heel are both
/// below `threshold_m` stands on the ground. Heights (right toe, right heel, left toe, left
/// heel) [m].
pub fn phase_from_heights(z: [f64; 4], threshold_m: f64) -> SupportPhase {
    let right = z[0] < threshold_m && z[1] < threshold_m;
    let left = z[2] < threshold_m && z[3] < threshold_m;
    match (right, left) {
        (true, false) => SupportPhase::RightSupport,
        (false, true) => SupportPhase::LeftSupport,
        _ => SupportPhase::DoubleSupport,
    }
}

/// Where the balance point came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ZmpSource {
    /// CoP measured by the force-torque sensors.
    Measured,
    /// Double support with the left sensor defective: y from the force split (the right CoP
    /// and the left foot's inferred share at its sole centre), x from the model GCoM (the sole
    /// is 0.28 m long: where on it the left share acts is unknown; 0.12 m wide across).
    SplitForces,
    /// The model's GCoM from the estimated joint angles.
    ModelGcom,
}

/// The ZMP estimator's choice (Section 6.2) for the estimated phase; `double_support_y` picks
/// double support's source while the left sensor is defective.
pub fn zmp_source(
    phase: SupportPhase,
    left_fts_defective: bool,
    double_support_y: DoubleSupportY,
) -> ZmpSource {
    match (phase, left_fts_defective, double_support_y) {
        (SupportPhase::LeftSupport, true, _) => ZmpSource::ModelGcom,
        (SupportPhase::DoubleSupport, true, DoubleSupportY::Forces) => ZmpSource::SplitForces,
        (SupportPhase::DoubleSupport, true, DoubleSupportY::ModelGcom) => ZmpSource::ModelGcom,
        _ => ZmpSource::Measured,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_force_weight_is_the_right_feet_share() {
        assert_eq!(force_weight(300.0, 100.0), 0.75);
        assert_eq!(force_weight(0.0, 630.0), 0.0);
        // Negative readings (sensor noise at lift-off) count as unloaded.
        assert_eq!(force_weight(-5.0, 630.0), 0.0);
        assert_eq!(force_weight(0.0, 0.0), 0.5);
        // With the left sensor defective, the left force is what the right leaves of m g.
        let p = PhaseEstimator::new(PhaseSettings::default(), 630.0, SupportPhase::DoubleSupport);
        assert_eq!(p.ground_forces_n(200.0, 0.0)[1], 430.0);
    }

    #[test]
    fn forces_give_the_phase_with_hysteresis() {
        let w = 630.0;
        let mut p = PhaseEstimator::new(
            PhaseSettings {
                left_fts_defective: false,
                ..Default::default()
            },
            w,
            SupportPhase::DoubleSupport,
        );
        assert_eq!(p.update(0.5 * w, 0.5 * w), SupportPhase::DoubleSupport);
        // Unloading the right foot: still double support at 8 % (above the off threshold).
        assert_eq!(p.update(0.08 * w, 0.92 * w), SupportPhase::DoubleSupport);
        assert_eq!(p.update(0.02 * w, 0.98 * w), SupportPhase::LeftSupport);
        // Touch-down: 10 % is below the on threshold, 20 % is above.
        assert_eq!(p.update(0.10 * w, 0.90 * w), SupportPhase::LeftSupport);
        assert_eq!(p.update(0.20 * w, 0.80 * w), SupportPhase::DoubleSupport);
        assert_eq!(p.update(f64::NAN, f64::NAN), SupportPhase::DoubleSupport);
    }

    #[test]
    fn a_defective_left_sensor_is_replaced_by_the_weight_balance() {
        let w = 630.0;
        let mut p = PhaseEstimator::new(PhaseSettings::default(), w, SupportPhase::DoubleSupport);
        // The left reading is garbage; the right one decides both.
        assert_eq!(p.update(w, -1e6), SupportPhase::RightSupport);
        assert_eq!(p.update(0.5 * w, 1e6), SupportPhase::DoubleSupport);
        assert_eq!(p.update(0.0, 0.0), SupportPhase::LeftSupport);
        assert_eq!(
            zmp_source(SupportPhase::LeftSupport, true, DoubleSupportY::Forces),
            ZmpSource::ModelGcom
        );
        assert_eq!(
            zmp_source(SupportPhase::DoubleSupport, true, DoubleSupportY::Forces),
            ZmpSource::SplitForces
        );
        assert_eq!(
            zmp_source(SupportPhase::DoubleSupport, true, DoubleSupportY::ModelGcom),
            ZmpSource::ModelGcom
        );
        assert_eq!(
            zmp_source(SupportPhase::RightSupport, true, DoubleSupportY::ModelGcom),
            ZmpSource::Measured
        );
        assert_eq!(
            zmp_source(SupportPhase::RightSupport, true, DoubleSupportY::Forces),
            ZmpSource::Measured
        );
        assert_eq!(
            zmp_source(SupportPhase::DoubleSupport, false, DoubleSupportY::Forces),
            ZmpSource::Measured
        );
    }

    #[test]
    fn heights_give_the_phase() {
        assert_eq!(
            phase_from_heights([0.0, 0.0, 0.05, 0.05], 0.005),
            SupportPhase::RightSupport
        );
        assert_eq!(
            phase_from_heights([0.05, 0.0, 0.0, 0.0], 0.005),
            SupportPhase::LeftSupport
        );
        assert_eq!(
            phase_from_heights([0.0; 4], 0.005),
            SupportPhase::DoubleSupport
        );
    }

    #[test]
    fn the_feet_weight_is_added_back_only_when_compensating() {
        let w = 630.0;
        let feet = [24.4, 24.6];
        let mut settings = PhaseSettings::default();
        let plain =
            PhaseEstimator::new(settings, w, SupportPhase::DoubleSupport).with_foot_weight(feet);
        assert_eq!(plain.ground_forces_n(200.0, 0.0), [200.0, 430.0]);
        settings.foot_weight_compensation = true;
        let p =
            PhaseEstimator::new(settings, w, SupportPhase::DoubleSupport).with_foot_weight(feet);
        // Defective left sensor: the left foot carries what the right one's ground force leaves.
        assert_eq!(p.ground_forces_n(200.0, 0.0), [224.4, 630.0 - 224.4]);
        settings.left_fts_defective = false;
        let p =
            PhaseEstimator::new(settings, w, SupportPhase::DoubleSupport).with_foot_weight(feet);
        assert_eq!(p.ground_forces_n(200.0, 100.0), [224.4, 124.6]);
        // A swinging foot's sensor reads minus its weight: the ground force is zero.
        let mut p =
            PhaseEstimator::new(settings, w, SupportPhase::RightSupport).with_foot_weight(feet);
        assert_eq!(p.update(605.6, -24.6), SupportPhase::RightSupport);
        // Touch-down: 20 N measured on the left is 44.6 N from the ground, above 5 % (31.5 N).
        settings.on_fraction = 0.05;
        settings.off_fraction = 0.01;
        let mut p =
            PhaseEstimator::new(settings, w, SupportPhase::RightSupport).with_foot_weight(feet);
        assert_eq!(p.update(585.6, 20.0), SupportPhase::DoubleSupport);
    }
}
