//! What a closed-loop run shows: its report (the JSON of `aaubot run`), the drives' duty, the
//! telemetry CSV and the plant state hash, each computed from the run's record rather than the
//! loop.

use super::foot_roll::foot_roll;
use super::settings::LoopSettings;
use super::telemetry::Telemetry;
use crate::control::ken::KenPhase;
use crate::dynamics::control_model::{ACTUATED, ACTUATED_COUNT as N, Actuated, ControlModel};
use crate::model::{NUM_JOINTS, RobotModel};
use crate::plant::PlantState;
use crate::rig::BusStats;
use crate::trajectory::SupportPhase;
use alloc::collections::BTreeMap;
use alloc::format;
use alloc::string::{String, ToString};
use alloc::vec;
use alloc::vec::Vec;

/// The figures of a run (the JSON report of `aaubot run`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Report {
    /// Scenario name.
    pub scenario: String,
    /// The gait's dysfunctional pattern (`stiff-knee:right:0.5`; empty for the healthy gait).
    pub gait_pattern: String,
    /// Simulated time [s].
    pub seconds: f64,
    /// No fall and the contact pattern as planned.
    pub completed: bool,
    /// Whether the robot fell.
    pub fell: bool,
    /// Why and when it fell.
    pub fall_reason: Option<String>,
    /// Whether the feet touched the ground as planned in the middle of every phase.
    pub contact_as_planned: bool,
    /// Names of the actuated joints, in report order.
    pub joints: Vec<String>,
    /// Largest |reference - actual| per actuated joint [deg].
    pub max_tracking_error_deg: Vec<f64>,
    /// The largest of them [deg].
    pub max_tracking_error_deg_all: f64,
    /// RMS of the UKF's angle error per joint [rad].
    pub ukf_rms_angle_error_rad: Vec<f64>,
    /// The largest of them [rad].
    pub ukf_rms_angle_error_rad_all: f64,
    /// Whether the controller acted on the filter's estimate. `false` is Section 8.4's
    /// evaluation (`control/filter/in_the_loop`): the controller was given the plant's true
    /// state, the filter ran beside it, and the UKF figures are the filter's alone.
    #[serde(default = "estimated")]
    pub estimator_in_the_loop: bool,
    /// The filter's gear stiffness over the model's at the end: 1 unless the IMU adapts it
    /// (`control/filter/imu_stiffness_time_s`).
    #[serde(default = "unit_scale")]
    pub filter_stiffness_scale: f64,
    /// The largest move of a foot from its planned place (x, y) [m] by the dynamic walk's
    /// step adjustment (`control/stepping`), either foot, over the run: zero when it is off.
    #[serde(default)]
    pub max_step_offset_m: [f64; 2],
    /// Per actuated joint, the smallest distance of the plant's joint angle to its Table 7.2
    /// range over the run [rad]: negative where the joint went past a limit (the plant has no
    /// joint stops, so a walk can; issue 21 asks for 2 deg to spare).
    #[serde(default)]
    pub joint_limit_margin_rad: Vec<f64>,
    /// The smallest of them [rad] (0 in a report without telemetry).
    #[serde(default)]
    pub min_joint_limit_margin_rad: f64,
    /// Smallest signed distance of the actual GCoM to the actual support polygon [m].
    pub min_stability_margin_m: f64,
    /// The share of the samples with the actual GCoM outside the actual support polygon (or no
    /// foot on the ground): 0 for a statically stable gait, which the thesis's is; a dynamic
    /// walk has its GCoM outside in every single support's second half (Section 2.3).
    #[serde(default)]
    pub gcom_outside_support_fraction: f64,
    /// Smallest distance of the plant's ZMP, its feet's centre of pressure, inside the actual
    /// support polygon [m] (Eq. 2.9; `Telemetry::zmp_margin_m`) over the samples whose support
    /// is an area (the ZMP more than 1 um inside; 0 without such samples). Where the support is
    /// a line or a point, a foot turning about its heel or toe edge with the other in the air,
    /// the ZMP lies on it: those samples are [`Self::zmp_on_edge_seconds`].
    #[serde(default)]
    pub min_zmp_margin_m: f64,
    /// Time the support was a line or a point, the ZMP on it [s].
    #[serde(default)]
    pub zmp_on_edge_seconds: f64,
    /// Time no foot touched the ground [s].
    #[serde(default)]
    pub flight_seconds: f64,
    /// Planned steps completed: planned single supports whose swinging foot carried again, at
    /// 5 % of the weight, between the middle of its swing and the end of the double support
    /// planned after it (before any fall: the telemetry ends there).
    #[serde(default)]
    pub steps: usize,
    /// The mean time between those steps' landings [s] (0 below two steps).
    #[serde(default)]
    pub mean_step_time_s: f64,
    /// The mean length of those steps: the pelvis's advance between their landings, over
    /// their number less one [m] (the first half step and the closing step included; 0 below
    /// two steps).
    #[serde(default)]
    pub mean_step_length_m: f64,
    /// Peak |current| / i_N per joint.
    pub peak_current_over_nominal: Vec<f64>,
    /// Time each joint's current spent above its nominal current i_N [s], in the order of
    /// `joints` (Figure 6.14: "below the nominal value or only shortly exceed").
    pub seconds_over_nominal: Vec<f64>,
    /// Time each joint's current spent at the controller's limit (Eq. 6.17) [s].
    pub seconds_at_limit: Vec<f64>,
    /// [`Self::seconds_at_limit`] counted only in true single support: one foot carrying more
    /// than [`SINGLE_SUPPORT_FRACTION`] of the weight (the plant's ground forces), the other
    /// less. Separates the saturation of the stance loops from that of the closed chain of
    /// double support (docs/control.md, "Where the 250 Hz saturation happens").
    #[serde(default)]
    pub seconds_at_limit_single_support: Vec<f64>,
    /// Full-scale reversals of each joint's current: from at least 90 % of the limit one way to
    /// at least 90 % the other way between consecutive control samples (the 250 Hz limit cycle).
    pub current_reversals: Vec<usize>,
    /// The thermal check of Section 6.6, per joint: the RMS current over i_N (the winding heats
    /// with i^2, so continuous operation needs at most 1).
    #[serde(default)]
    pub rms_current_over_nominal: Vec<f64>,
    /// The share of the run each joint's current spent above i_N.
    #[serde(default)]
    pub overload_duty: Vec<f64>,
    /// The share Figure 6.13 allows at the joint's peak overload K = max|i| / i_N: maxon's
    /// I_on = I_N sqrt(T / t_on), so t_on / T = 1 / K^2 (6.25 % at the 4 i_N of Eq. 6.16, where
    /// the thesis reads about 8 % off the figure); 1 for K <= 1.
    #[serde(default)]
    pub allowed_overload_duty: Vec<f64>,
    /// Per joint: the RMS current within i_N and the overload duty within the allowed share.
    #[serde(default)]
    pub thermal_ok: Vec<bool>,
    /// Time spent in each estimated phase [s].
    pub phase_seconds: PhaseSeconds,
    /// Time in each of the Ken method's phases the sensors showed (`control::ken`), by the
    /// names of Figure 6.11 [s].
    #[serde(default)]
    pub ken_phase_seconds: BTreeMap<String, f64>,
    /// Largest balance corrections of theta_16 and theta_17 [deg].
    pub max_compensation_deg: [f64; 2],
    /// How far the pelvis moved forward [m].
    pub pelvis_advance_m: f64,
    /// The pelvis's advance over the run's time [m/s].
    #[serde(default)]
    pub mean_speed_mps: f64,
    /// Foot landings seen in the plant's foot forces, both feet (a foot lands when its force
    /// rises above 5 % of the weight after 50 ms below 1 %, having carried before): a foot
    /// that touches down twice in one step counts twice.
    #[serde(default)]
    pub landings: usize,
    /// Of the landings, heel strikes: the heel alone carrying for the first 20 ms, then the
    /// foot flat (`sim::foot_roll`, issue 21).
    #[serde(default)]
    pub heel_strikes: usize,
    /// Lift-offs of both feet (the last sample above 1 % of the weight before 50 ms below).
    #[serde(default)]
    pub lift_offs: usize,
    /// Of the lift-offs, toe offs: the front of the sole alone carrying for the last 20 ms,
    /// the heel having carried before (`sim::foot_roll`).
    #[serde(default)]
    pub toe_offs: usize,
    /// Per landing that goes on to carry the phase estimator's `on_fraction` of the weight
    /// (Eq. 6.14's "loaded"; a swing foot's scuff is left out), in the order of the
    /// touch-downs: the time from the plant's touch-down (the first sample of the landing above
    /// 1 % of the weight) to the phase estimator's first double support at or after it [s]; a
    /// landing the estimator never answered (the run ended first) is left out. Issue 16 asks
    /// for at most 0.2 s.
    #[serde(default)]
    pub phase_detection_delay_s: Vec<f64>,
    /// The largest of them (0 without landings) [s].
    #[serde(default)]
    pub max_phase_detection_delay_s: f64,
    /// The motors' positive mechanical work, the sum over the drives of max(0, tau_m omega_m)
    /// with tau_m = motors k_t i and omega_m = G theta_dot [J].
    #[serde(default)]
    pub positive_work_j: f64,
    /// Mechanical cost of transport: the positive work over weight times the pelvis's advance
    /// (0 below 1 cm of advance) [-].
    #[serde(default)]
    pub cost_of_transport: f64,
    /// Samples the filter refused.
    pub filter_faults: usize,
    /// Control rate [Hz].
    pub control_rate_hz: f64,
    /// Bus figures when the loop ran through frames.
    #[serde(default)]
    pub bus: Option<BusReport>,
    /// Wall-clock time of the run [s].
    pub wall_seconds: f64,
}

/// Seconds per estimated phase.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PhaseSeconds {
    /// Double support.
    pub double_support: f64,
    /// On the left foot.
    pub left_support: f64,
    /// On the right foot.
    pub right_support: f64,
}

fn unit_scale() -> f64 {
    1.0
}

fn estimated() -> bool {
    true
}

impl Report {
    /// The figures of a run: its scenario `name`, the `telemetry` of its samples under
    /// `settings` on the nominal `model`, how it ended (`fell`), the samples its filter
    /// refused, its bus figures and the caller's wall-clock time.
    pub fn of(run: RunRecord<'_>, wall_seconds: f64) -> Self {
        let tel = run.telemetry;
        let dt = 1.0 / run.settings.control_rate_hz;
        let mut max_err = [0.0f64; N];
        let mut ukf2 = [0.0f64; N];
        let mut phases = PhaseSeconds::default();
        let mut ken = [0.0f64; KenPhase::ALL.len()];
        let mut margin = f64::INFINITY;
        let mut comp = [0.0f64; 2];
        let cm = ControlModel::new(run.model);
        let nominal: [f64; N] = core::array::from_fn(|a| cm.drives[a].nominal_current_a);
        let limit_factor = run.settings.control.posture.current_limit_factor;
        let duty = CurrentDuty::of(tel.iter().map(|s| &s.current_a), &nominal, limit_factor, dt);
        let weight_n = run.model.total_mass_kg * run.model.gravity();
        let single = CurrentDuty::of(
            tel.iter()
                .filter(|s| in_single_support(s.foot_force_n, weight_n))
                .map(|s| &s.current_a),
            &nominal,
            limit_factor,
            dt,
        );
        for s in tel {
            for a in 0..N {
                max_err[a] = max_err[a].max(libm::fabs(s.q_ref[a] - s.q[a]));
                ukf2[a] += (s.q_est[a] - s.q[a]) * (s.q_est[a] - s.q[a]);
            }
            match s.phase {
                SupportPhase::DoubleSupport => phases.double_support += dt,
                SupportPhase::LeftSupport => phases.left_support += dt,
                SupportPhase::RightSupport => phases.right_support += dt,
            }
            ken[s.ken_phase.code()] += dt;
            margin = margin.min(s.margin_m);
            for k in 0..2 {
                comp[k] = comp[k].max(libm::fabs(s.compensation_rad[k]).to_degrees());
            }
        }
        let limit_margin = joint_limit_margins(tel, run.model);
        let n = tel.len().max(1) as f64;
        let max_tracking_error_deg: Vec<f64> = max_err.iter().map(|e| e.to_degrees()).collect();
        let ukf: Vec<f64> = ukf2.iter().map(|s| libm::sqrt(s / n)).collect();
        let contact = contact_as_planned(&run);
        let fell = run.fell.is_some();
        let advance = match (tel.first(), tel.last()) {
            (Some(a), Some(b)) => b.pelvis_m[0] - a.pelvis_m[0],
            _ => 0.0,
        };
        let work = positive_work_j(tel, &cm, dt);
        let forces: Vec<[f64; 2]> = tel.iter().map(|s| s.foot_force_n).collect();
        let heels: Vec<[f64; 2]> = tel.iter().map(|s| s.heel_force_n).collect();
        let touchdowns = super::foot_roll::touchdowns(&forces, weight_n, dt);
        let loaded = run.settings.control.phase.on_fraction;
        let answerable = super::foot_roll::loaded_touchdowns(&forces, weight_n, dt, loaded);
        let delays = phase_detection_delays(tel, &answerable, dt);
        let roll = foot_roll(&forces, &heels, weight_n, dt);
        let steps = walked_steps(tel, 0.05 * weight_n);
        let per_step = |of: fn(&Telemetry) -> f64| match (steps.first(), steps.last()) {
            (Some(&a), Some(&b)) if steps.len() >= 2 => {
                (of(&tel[b]) - of(&tel[a])) / (steps.len() - 1) as f64
            }
            _ => 0.0,
        };
        let outside = tel.iter().filter(|s| s.margin_m < 0.0).count();
        let zmp = ZmpFigures::of(tel, dt);
        Self {
            scenario: run.name.to_string(),
            gait_pattern: crate::trajectory::pattern::to_text(&run.settings.gait.pattern),
            seconds: run.seconds,
            completed: !fell && contact,
            fell,
            fall_reason: run.fell.map(String::from),
            contact_as_planned: contact,
            joints: ACTUATED.iter().map(|&j| run.model.joint_label(j)).collect(),
            max_tracking_error_deg_all: max_tracking_error_deg.iter().copied().fold(0.0, f64::max),
            max_tracking_error_deg,
            ukf_rms_angle_error_rad_all: ukf.iter().copied().fold(0.0, f64::max),
            estimator_in_the_loop: run.settings.control.filter.in_the_loop,
            filter_stiffness_scale: run.telemetry.last().map_or(1.0, |t| t.stiffness_scale),
            max_step_offset_m: largest_step_offset(tel),
            ukf_rms_angle_error_rad: ukf,
            min_joint_limit_margin_rad: if tel.is_empty() {
                0.0
            } else {
                limit_margin.iter().copied().fold(f64::INFINITY, f64::min)
            },
            joint_limit_margin_rad: limit_margin.to_vec(),
            min_stability_margin_m: if margin.is_finite() { margin } else { 0.0 },
            gcom_outside_support_fraction: outside as f64 / tel.len().max(1) as f64,
            min_zmp_margin_m: zmp.least_inside_m,
            zmp_on_edge_seconds: zmp.on_edge_s,
            flight_seconds: zmp.flight_s,
            steps: steps.len(),
            mean_step_time_s: per_step(|s| s.time_s),
            mean_step_length_m: per_step(|s| s.pelvis_m[0]),
            peak_current_over_nominal: duty.peak_over_nominal.to_vec(),
            seconds_over_nominal: duty.seconds_over_nominal.to_vec(),
            seconds_at_limit: duty.seconds_at_limit.to_vec(),
            seconds_at_limit_single_support: single.seconds_at_limit.to_vec(),
            current_reversals: duty.reversals.to_vec(),
            rms_current_over_nominal: duty.rms_over_nominal.to_vec(),
            overload_duty: duty.overload_duty().to_vec(),
            allowed_overload_duty: duty.allowed_overload_duty().to_vec(),
            thermal_ok: duty.thermal_ok().to_vec(),
            phase_seconds: phases,
            ken_phase_seconds: KenPhase::ALL
                .iter()
                .zip(ken)
                .map(|((_, name), s)| (String::from(*name), s))
                .collect(),
            max_compensation_deg: comp,
            pelvis_advance_m: advance,
            mean_speed_mps: if run.seconds > 0.0 {
                advance / run.seconds
            } else {
                0.0
            },
            landings: touchdowns.len(),
            heel_strikes: roll.heel_strikes,
            lift_offs: roll.lift_offs,
            toe_offs: roll.toe_offs,
            max_phase_detection_delay_s: delays.iter().copied().fold(0.0, f64::max),
            phase_detection_delay_s: delays,
            positive_work_j: work,
            cost_of_transport: if advance > 0.01 {
                work / (weight_n * advance)
            } else {
                0.0
            },
            filter_faults: run.filter_faults,
            control_rate_hz: run.settings.control_rate_hz,
            bus: run.bus,
            wall_seconds,
        }
    }
}

/// Per actuated joint, the smallest distance of the true joint angle to the model's range
/// (Table 7.2) over the telemetry [rad], negative past a limit; infinite without samples.
fn joint_limit_margins(tel: &[Telemetry], model: &RobotModel) -> [f64; N] {
    let mut margin = [f64::INFINITY; N];
    for s in tel {
        for (a, m) in margin.iter_mut().enumerate() {
            let j = ACTUATED[a];
            let d = (s.q[a] - model.lower_rad[j]).min(model.upper_rad[j] - s.q[a]);
            *m = m.min(d);
        }
    }
    margin
}

/// The motors' positive mechanical work over the telemetry [J]: per drive and sample
/// max(0, motors k_t i G theta_dot) dt.
fn positive_work_j(tel: &[Telemetry], cm: &ControlModel, dt: f64) -> f64 {
    tel.iter()
        .map(|s| {
            (0..N)
                .map(|a| {
                    let d = &cm.drives[a];
                    let power =
                        d.motors * d.torque_constant * s.current_a[a] * d.gear_ratio * s.qd[a];
                    power.max(0.0) * dt
                })
                .sum::<f64>()
        })
        .sum()
}

/// The phase estimator's delay behind each touch-down (sample indices into `tel`): the time to
/// its first double support at or after the touch-down [s].
fn phase_detection_delays(tel: &[Telemetry], touchdowns: &[usize], dt: f64) -> Vec<f64> {
    touchdowns
        .iter()
        .filter_map(|&k| {
            tel[k..]
                .iter()
                .position(|s| s.phase == SupportPhase::DoubleSupport)
                .map(|wait| wait as f64 * dt)
        })
        .collect()
}

/// What a report is made of: a run's record, apart from the loop that made it.
#[derive(Clone, Debug)]
pub struct RunRecord<'a> {
    /// Scenario name.
    pub name: &'a str,
    /// Simulated time reached [s].
    pub seconds: f64,
    /// The run's settings.
    pub settings: &'a LoopSettings,
    /// The nominal model.
    pub model: &'a RobotModel,
    /// One entry per control sample.
    pub telemetry: &'a [Telemetry],
    /// The gait repeats its cycle (the static gait; a dynamic walk does not).
    pub periodic: bool,
    /// Why and when it fell.
    pub fell: Option<&'a str>,
    /// Samples the filter refused.
    pub filter_faults: usize,
    /// Bus figures of a frame-routed run.
    pub bus: Option<BusReport>,
}

/// A foot carries in true single support above this share of the weight, the other below it
/// (3 %, 19 N on the thesis robot: above the sensors' noise, below the 15 % of Eq. 6.14 that
/// the phase estimator needs).
pub const SINGLE_SUPPORT_FRACTION: f64 = 0.03;

/// Exactly one foot carries more than [`SINGLE_SUPPORT_FRACTION`] of `weight_n`, by the
/// ground's vertical forces (right, left) [N].
pub fn in_single_support(foot_force_n: [f64; 2], weight_n: f64) -> bool {
    let least = SINGLE_SUPPORT_FRACTION * weight_n;
    (foot_force_n[0] > least) != (foot_force_n[1] > least)
}

/// How each drive's current used its rating over a run: time over nominal, time at the limit and
/// full-scale reversals between consecutive samples.
#[derive(Clone, Debug, PartialEq)]
pub struct CurrentDuty {
    /// Time with |i| above i_N [s].
    pub seconds_over_nominal: [f64; N],
    /// Time with |i| at the limit (limit factor x i_N, to 1e-6) [s].
    pub seconds_at_limit: [f64; N],
    /// Sign changes between consecutive samples with both magnitudes at least 90 % of the limit.
    pub reversals: [usize; N],
    /// RMS current over i_N.
    pub rms_over_nominal: [f64; N],
    /// Peak |i| over i_N.
    pub peak_over_nominal: [f64; N],
    /// Time the samples cover [s].
    pub seconds: f64,
}

impl CurrentDuty {
    /// The duty of the currents `samples` (one per control period `dt`) against the nominal
    /// currents `nominal` and the limit `limit_factor` x nominal.
    pub fn of<'a>(
        samples: impl Iterator<Item = &'a Actuated>,
        nominal: &[f64; N],
        limit_factor: f64,
        dt: f64,
    ) -> Self {
        let mut d = Self {
            seconds_over_nominal: [0.0; N],
            seconds_at_limit: [0.0; N],
            reversals: [0; N],
            rms_over_nominal: [0.0; N],
            peak_over_nominal: [0.0; N],
            seconds: 0.0,
        };
        let mut previous: Option<&Actuated> = None;
        let mut squares = [0.0; N];
        let mut count = 0usize;
        for i in samples {
            count += 1;
            for a in 0..N {
                let k = i[a] / nominal[a];
                squares[a] += k * k;
                d.peak_over_nominal[a] = d.peak_over_nominal[a].max(libm::fabs(k));
                let (m, lim) = (libm::fabs(i[a]), limit_factor * nominal[a]);
                if m > nominal[a] {
                    d.seconds_over_nominal[a] += dt;
                }
                if m >= lim * (1.0 - 1e-6) {
                    d.seconds_at_limit[a] += dt;
                }
                if let Some(p) = previous {
                    let full = 0.9 * lim;
                    if libm::fabs(p[a]) >= full && m >= full && p[a] * i[a] < 0.0 {
                        d.reversals[a] += 1;
                    }
                }
            }
            previous = Some(i);
        }
        d.seconds = count as f64 * dt;
        for a in 0..N {
            d.rms_over_nominal[a] = libm::sqrt(squares[a] / count.max(1) as f64);
        }
        d
    }

    /// The share of the time above i_N, per joint.
    pub fn overload_duty(&self) -> [f64; N] {
        core::array::from_fn(|a| self.seconds_over_nominal[a] / self.seconds.max(f64::MIN_POSITIVE))
    }

    /// The overload share Figure 6.13 allows at each joint's peak overload K = max |i| / i_N:
    /// 1 / K^2 (maxon's I_on = I_N sqrt(T / t_on)), 1 for K <= 1.
    pub fn allowed_overload_duty(&self) -> [f64; N] {
        self.peak_over_nominal
            .map(|k| if k <= 1.0 { 1.0 } else { 1.0 / (k * k) })
    }

    /// Per joint: RMS current within i_N and overload duty within the allowed share.
    pub fn thermal_ok(&self) -> [bool; N] {
        let (duty, allowed) = (self.overload_duty(), self.allowed_overload_duty());
        core::array::from_fn(|a| self.rms_over_nominal[a] <= 1.0 && duty[a] <= allowed[a] + 1e-12)
    }
}

/// What the buses did in a frame-routed run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BusReport {
    /// Every bus's counters (load, deadline misses, lost and corrupted frames).
    pub buses: Vec<BusStats>,
    /// EMCYs received: time [s], node, code.
    pub emcy: Vec<(f64, u8, u16)>,
    /// TxPDOs that did not arrive.
    pub missing_txpdos: u64,
}

/// In the middle of every planned phase reached, the plant's feet carry load as planned: both
/// in double support, only the stance foot in single support (5 % of the weight as threshold).
fn contact_as_planned(run: &RunRecord<'_>) -> bool {
    let tel = run.telemetry;
    if tel.is_empty() {
        return false;
    }
    let threshold = 0.05 * run.model.total_mass_kg * run.model.gravity();
    if !run.periodic {
        return contact_as_planned_per_run(tel, threshold);
    }
    let g = &run.settings.gait;
    let checks = g.phase_middles_s().map(|(_, t)| t);
    let end = run.seconds;
    let rate = run.settings.control_rate_hz;
    let cycle = g.cycle_s();
    let mut k = 0;
    loop {
        for t in checks {
            let t = t + k as f64 * cycle;
            if t >= end {
                return true;
            }
            let i = ((t * rate) as usize).min(tel.len() - 1);
            // The planned phase at that instant says which feet carry (standing: both).
            if !loaded_as(tel[i].phase_plan, tel[i].foot_force_n, threshold) {
                return false;
            }
        }
        k += 1;
    }
}

/// The feet carry load as `phase` plans: both in double support, the stance foot alone in
/// single support.
fn loaded_as(phase: SupportPhase, force_n: [f64; 2], threshold: f64) -> bool {
    let loaded = [force_n[0] > threshold, force_n[1] > threshold];
    let expect = match phase {
        SupportPhase::DoubleSupport => [true, true],
        SupportPhase::RightSupport => [true, false],
        SupportPhase::LeftSupport => [false, true],
    };
    loaded == expect
}

/// [`contact_as_planned`] for a walk that does not repeat (the dynamic walk): over every run of
/// one planned phase in the telemetry. A single support is checked in its middle, as the
/// periodic gait's phases are (a run cut off by the end of the telemetry is not). A double
/// support passes if at some sample of it both feet carry: a dynamic walk's double support is
/// 0.2-0.3 s, and the landing foot touches tens of milliseconds early or late and bounces off
/// its heel (seed 1, 250 Hz, 0.2 m/s: one foot under 5 % of the weight in the middle of 7 of
/// the walk's 19 double supports, and both feet loaded for 64-212 ms in each of the 19). What
/// fails is a double support in which the feet never carry together, the walk running or
/// hopping from foot to foot, or the closing stand on one foot.
fn contact_as_planned_per_run(tel: &[Telemetry], threshold: f64) -> bool {
    planned_runs(tel).into_iter().all(|run| {
        let loaded = |s: &Telemetry| loaded_as(s.phase_plan, s.foot_force_n, threshold);
        match tel[run.start].phase_plan {
            SupportPhase::DoubleSupport => tel[run.clone()].iter().any(loaded),
            _ if run.end == tel.len() => true,
            _ => loaded(&tel[(run.start + run.end) / 2]),
        }
    })
}

/// The runs of one planned phase in `tel`, in order: sample ranges that cover it.
fn planned_runs(tel: &[Telemetry]) -> Vec<core::ops::Range<usize>> {
    let mut runs = Vec::new();
    let mut start = 0;
    for i in 1..=tel.len() {
        if i == tel.len() || tel[i].phase_plan != tel[start].phase_plan {
            runs.push(start..i);
            start = i;
        }
    }
    runs
}

/// Where the plant's ZMP was against its support over a run (the report's `min_zmp_margin_m`,
/// `zmp_on_edge_seconds`, `flight_seconds`).
struct ZmpFigures {
    least_inside_m: f64,
    on_edge_s: f64,
    flight_s: f64,
}

impl ZmpFigures {
    fn of(tel: &[Telemetry], dt: f64) -> Self {
        let mut f = Self {
            least_inside_m: f64::INFINITY,
            on_edge_s: 0.0,
            flight_s: 0.0,
        };
        for m in tel.iter().map(|s| s.zmp_margin_m) {
            if m > ZMP_ON_EDGE_M {
                f.least_inside_m = f.least_inside_m.min(m);
            } else if m >= -ZMP_ON_EDGE_M {
                f.on_edge_s += dt;
            } else if m <= -1.0 {
                f.flight_s += dt;
            }
        }
        if !f.least_inside_m.is_finite() {
            f.least_inside_m = 0.0;
        }
        f
    }
}

/// A ZMP this close to its support polygon's boundary is on it [m]: on a line or point support
/// the centre of pressure lies on it to rounding (1e-16 m), while inside an area it is
/// millimetres in.
const ZMP_ON_EDGE_M: f64 = 1e-6;

/// The samples at which planned steps landed: for each planned single support in `tel`, the
/// first sample from the middle of its swing to the end of the double support planned after it
/// at which the swinging foot carries more than `threshold` [N] (a swing the telemetry ends in
/// is searched to its end: a cycle of the static gait ends on its second touch-down). A swing
/// whose foot stays in the air through that double support, or in which the robot fell, gives
/// none.
fn walked_steps(tel: &[Telemetry], threshold: f64) -> Vec<usize> {
    let runs = planned_runs(tel);
    let mut landed = Vec::new();
    for (k, run) in runs.iter().enumerate() {
        let foot = match tel[run.start].phase_plan {
            SupportPhase::RightSupport => 1,
            SupportPhase::LeftSupport => 0,
            SupportPhase::DoubleSupport => continue,
        };
        // Through the double support planned next, if there is one.
        let end = match runs.get(k + 1) {
            Some(next) if tel[next.start].phase_plan == SupportPhase::DoubleSupport => next.end,
            _ => run.end,
        };
        let mid = (run.start + run.end) / 2;
        landed.extend((mid..end).find(|&i| tel[i].foot_force_n[foot] > threshold));
    }
    landed
}

/// A state hash of the plant (FNV-1a over the bits of time, base pose and joint angles), the
/// same on every platform that runs the core (libm everywhere).
pub fn state_hash(s: &PlantState) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    eat(s.time_s);
    for v in s.base.translation.to_array() {
        eat(v);
    }
    for c in [
        s.base.rotation.x_axis,
        s.base.rotation.y_axis,
        s.base.rotation.z_axis,
    ] {
        for v in c.to_array() {
            eat(v);
        }
    }
    for j in 0..NUM_JOINTS {
        eat(s.q[j]);
        eat(s.qd[j]);
    }
    h
}

/// The per-joint telemetry quantities, in column order: `{joint}_{suffix}`.
const JOINT_COLUMNS: [&str; 9] = [
    "ref_rad",
    "rad",
    "est_rad",
    "current_a",
    "demand_a",
    "inertial_a",
    "load_a",
    "friction_a",
    "rotor_a",
];

/// The columns after the joints'.
const LOOP_COLUMNS: [&str; 25] = [
    "comp16_rad",
    "comp17_rad",
    "gcom_ref_x_m",
    "gcom_ref_y_m",
    "gcom_x_m",
    "gcom_y_m",
    "zmp_est_x_m",
    "zmp_est_y_m",
    "phase",
    "phase_plan",
    "weight",
    "force_right_n",
    "force_left_n",
    "margin_m",
    "filter_stiffness_scale",
    "heel_force_right_n",
    "heel_force_left_n",
    "ken_phase",
    "step_offset_right_x_m",
    "step_offset_right_y_m",
    "step_offset_left_x_m",
    "step_offset_left_y_m",
    "dcm_error_x_m",
    "dcm_error_y_m",
    "zmp_margin_m",
];

/// The largest |offset| (x, y) of either foot's step adjustment over `tel` [m].
fn largest_step_offset(tel: &[Telemetry]) -> [f64; 2] {
    tel.iter()
        .flat_map(|t| t.step_offset_m)
        .fold([0.0, 0.0], |m, o| {
            [m[0].max(o[0].abs()), m[1].max(o[1].abs())]
        })
}

/// The telemetry's column names, as the CSV's header and [`telemetry_columns`] give them:
/// `t_s`, then per actuated joint (`model` names them) the [`JOINT_COLUMNS`], then the loop's.
pub fn telemetry_column_names(model: &RobotModel) -> Vec<String> {
    let mut names = vec![String::from("t_s")];
    for &j in ACTUATED.iter() {
        let joint = model.joint_label(j);
        names.extend(JOINT_COLUMNS.iter().map(|c| format!("{joint}_{c}")));
    }
    names.extend(LOOP_COLUMNS.iter().map(|c| String::from(*c)));
    names
}

/// The code of a phase in [`telemetry_columns`]' `phase` (the estimator's, Section 6.5) and
/// `phase_plan` (the gait's) columns: 0 double support, 1 on the left foot, 2 on the right foot.
pub fn phase_code(p: SupportPhase) -> f64 {
    match p {
        SupportPhase::DoubleSupport => 0.0,
        SupportPhase::LeftSupport => 1.0,
        SupportPhase::RightSupport => 2.0,
    }
}

/// The telemetry as columns at full precision, named as [`telemetry_column_names`] (the phase
/// as [`phase_code`]): what the Python package hands out as arrays.
pub fn telemetry_columns(telemetry: &[Telemetry]) -> Vec<Vec<f64>> {
    let rows: Vec<Vec<f64>> = telemetry.iter().map(telemetry_row).collect();
    let width = 1 + N * JOINT_COLUMNS.len() + LOOP_COLUMNS.len();
    (0..width)
        .map(|c| rows.iter().map(|r| r[c]).collect())
        .collect()
}

/// One sample in column order.
fn telemetry_row(t: &Telemetry) -> Vec<f64> {
    let d = &t.demand;
    let mut row = vec![t.time_s];
    for a in 0..N {
        row.extend([
            t.q_ref[a],
            t.q[a],
            t.q_est[a],
            t.current_a[a],
            d.demand_a[a],
            d.inertial_a[a],
            d.load_a[a],
            d.friction_a[a],
            d.rotor_a[a],
        ]);
    }
    row.extend([
        t.compensation_rad[0],
        t.compensation_rad[1],
        t.gcom_ref[0],
        t.gcom_ref[1],
        t.gcom[0],
        t.gcom[1],
        t.zmp_est[0],
        t.zmp_est[1],
        phase_code(t.phase),
        phase_code(t.phase_plan),
        t.weight,
        t.foot_force_n[0],
        t.foot_force_n[1],
        t.margin_m,
        t.stiffness_scale,
        t.heel_force_n[0],
        t.heel_force_n[1],
        t.ken_phase.code() as f64,
        t.step_offset_m[0][0],
        t.step_offset_m[0][1],
        t.step_offset_m[1][0],
        t.step_offset_m[1][1],
        t.dcm_error_m[0],
        t.dcm_error_m[1],
        t.zmp_margin_m,
    ]);
    row
}

/// Telemetry as CSV: time, then per joint reference, actual, estimate [rad] and current [A],
/// then balance, GCoM, ZMP estimate, estimated and planned phase, weight, foot forces, the
/// stability margin, the filter's stiffness scale, the heels' part of the foot forces, the Ken
/// phase, the step adjustment's foot offsets, the DCM error and the ZMP's margin. `model`
/// names the joints.
pub fn telemetry_csv(model: &RobotModel, telemetry: &[Telemetry]) -> String {
    let mut s = telemetry_column_names(model).join(",");
    s.push('\n');
    for t in telemetry {
        s.push_str(&format!("{:.4}", t.time_s));
        for a in 0..N {
            let d = &t.demand;
            s.push_str(&format!(
                ",{:.6e},{:.6e},{:.6e},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5}",
                t.q_ref[a],
                t.q[a],
                t.q_est[a],
                t.current_a[a],
                d.demand_a[a],
                d.inertial_a[a],
                d.load_a[a],
                d.friction_a[a],
                d.rotor_a[a]
            ));
        }
        s.push_str(&format!(
            ",{:.6e},{:.6e},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{},{},{:.4},{:.2},{:.2},{:.5},{:.5},{:.2},{:.2},{},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5}\n",
            t.compensation_rad[0],
            t.compensation_rad[1],
            t.gcom_ref[0],
            t.gcom_ref[1],
            t.gcom[0],
            t.gcom[1],
            t.zmp_est[0],
            t.zmp_est[1],
            phase_name(t.phase),
            phase_name(t.phase_plan),
            t.weight,
            t.foot_force_n[0],
            t.foot_force_n[1],
            t.margin_m,
            t.stiffness_scale,
            t.heel_force_n[0],
            t.heel_force_n[1],
            t.ken_phase.name(),
            t.step_offset_m[0][0],
            t.step_offset_m[0][1],
            t.step_offset_m[1][0],
            t.step_offset_m[1][1],
            t.dcm_error_m[0],
            t.dcm_error_m[1],
            t.zmp_margin_m
        ));
    }
    s
}

fn phase_name(p: SupportPhase) -> &'static str {
    match p {
        SupportPhase::DoubleSupport => "DSP",
        SupportPhase::LeftSupport => "SSP-L",
        SupportPhase::RightSupport => "SSP-R",
    }
}

/// A balance step test's response (Section 6.4, Figures 6.9/6.10): how the achieved ZMP (the
/// plant's GCoM: at standstill they coincide) follows a step on the balance reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResponse {
    /// Seconds after the step until the GCoM, averaged over 1 s, covered 2/3 of it (the thesis:
    /// about 3 s); `None` if it never did.
    pub two_thirds_s: Option<f64>,
    /// The same for 90 % (the thesis: all of it in about 10 s).
    pub ninety_percent_s: Option<f64>,
    /// The share of the step covered over the last 2 s of the run (negative: the wrong way).
    pub final_fraction: f64,
}

/// The response along `axis` (0: x, 1: y) to a step of `step_m` given at `at_s`.
pub fn step_response(telemetry: &[Telemetry], axis: usize, at_s: f64, step_m: f64) -> StepResponse {
    let axis = axis.min(1);
    let Some(k0) = telemetry.iter().position(|t| t.time_s >= at_s) else {
        return StepResponse {
            two_thirds_s: None,
            ninety_percent_s: None,
            final_fraction: 0.0,
        };
    };
    let base = telemetry[k0].gcom[axis];
    let share = |t: &Telemetry| {
        if step_m == 0.0 {
            0.0
        } else {
            (t.gcom[axis] - base) / step_m
        }
    };
    let after = &telemetry[k0..];
    let window = |k: usize, seconds: f64| -> f64 {
        let t_end = after[k].time_s;
        let mut sum = 0.0;
        let mut n = 0usize;
        for t in after[..=k].iter().rev() {
            if t_end - t.time_s >= seconds {
                break;
            }
            sum += share(t);
            n += 1;
        }
        sum / n.max(1) as f64
    };
    let reach = |level: f64| {
        (0..after.len())
            .find(|&k| window(k, 1.0) >= level)
            .map(|k| after[k].time_s - at_s)
    };
    StepResponse {
        two_thirds_s: reach(2.0 / 3.0),
        ninety_percent_s: reach(0.9),
        final_fraction: if after.is_empty() {
            0.0
        } else {
            window(after.len() - 1, 2.0)
        },
    }
}

#[cfg(test)]
mod work_and_landing_tests {
    use super::*;
    use crate::control::phase::ZmpSource;
    use crate::model::RobotModel;

    /// The report's landings of `tel` (`sim::foot_roll::touchdowns`).
    fn touchdowns(tel: &[Telemetry], weight_n: f64, dt: f64) -> Vec<usize> {
        let forces: Vec<[f64; 2]> = tel.iter().map(|s| s.foot_force_n).collect();
        crate::sim::foot_roll::touchdowns(&forces, weight_n, dt)
    }

    fn sample(current: f64, rate: f64, forces: [f64; 2]) -> Telemetry {
        let mut i = [0.0; N];
        let mut qd = [0.0; N];
        i[3] = current;
        qd[3] = rate;
        Telemetry {
            time_s: 0.0,
            q_ref: [0.0; N],
            q: [0.0; N],
            q_est: [0.0; N],
            qd,
            qd_est: [0.0; N],
            current_a: i,
            demand: Default::default(),
            compensation_rad: [0.0; 2],
            gcom_ref: [0.0; 2],
            gcom: [0.0; 2],
            zmp_est: [0.0; 2],
            zmp_source: ZmpSource::ModelGcom,
            phase: SupportPhase::DoubleSupport,
            phase_plan: SupportPhase::DoubleSupport,
            ken_phase: KenPhase::Dsp,
            weight: 0.5,
            stiffness_scale: 1.0,
            step_offset_m: [[0.0; 2]; 2],
            dcm_error_m: [0.0; 2],
            foot_force_n: forces,
            heel_force_n: [0.0; 2],
            margin_m: 0.0,
            zmp_margin_m: 0.0,
            pelvis_m: [0.0; 3],
        }
    }

    /// A walk that does not repeat: `phases` of `samples` each, with the feet's forces.
    fn walk(phases: &[(SupportPhase, usize, [f64; 2])]) -> Vec<Telemetry> {
        let mut tel = Vec::new();
        for &(phase, n, forces) in phases {
            for _ in 0..n {
                let mut s = sample(0.0, 0.0, forces);
                s.phase_plan = phase;
                tel.push(s);
            }
        }
        tel
    }

    #[test]
    fn a_double_support_of_a_walk_passes_if_the_feet_carry_together_at_some_sample() {
        use SupportPhase::{DoubleSupport as D, LeftSupport as L, RightSupport as R};
        let (on, off, both) = ([300.0, 0.0], [0.0, 300.0], [300.0, 300.0]);
        let t = 30.0;
        // The landing foot late: unloaded in the middle of the double support, but both feet
        // carry for a while before the next single support.
        let late = walk(&[
            (D, 10, both),
            (R, 20, on),
            (D, 6, on),
            (D, 4, both),
            (L, 20, off),
            (D, 10, both),
        ]);
        assert!(contact_as_planned_per_run(&late, t));
        // The feet never carry together: from one foot to the other.
        let hop = walk(&[
            (D, 10, both),
            (R, 20, on),
            (D, 10, on),
            (L, 20, off),
            (D, 10, both),
        ]);
        assert!(!contact_as_planned_per_run(&hop, t));
        // A swing foot on the ground in the middle of its swing.
        let scuff = walk(&[(D, 10, both), (R, 20, both), (D, 10, both)]);
        assert!(!contact_as_planned_per_run(&scuff, t));
        // The closing stand on one foot.
        let one = walk(&[
            (D, 10, both),
            (R, 20, on),
            (D, 10, both),
            (L, 20, off),
            (D, 10, off),
        ]);
        assert!(!contact_as_planned_per_run(&one, t));
        // A single support cut off by the end of the telemetry is not checked.
        let cut = walk(&[(D, 10, both), (R, 20, both)]);
        assert!(contact_as_planned_per_run(&cut, t));
    }

    #[test]
    fn a_planned_step_counts_once_its_swinging_foot_carries_again() {
        use SupportPhase::{DoubleSupport as D, LeftSupport as L, RightSupport as R};
        let t = 30.0;
        let (both, right, left) = ([300.0, 300.0], [300.0, 0.0], [0.0, 300.0]);
        let mut tel = walk(&[
            (D, 10, both),
            (R, 20, right),
            (D, 3, right), // the left foot lands late, in the double support
            (D, 7, both),
            (L, 16, left),
            (L, 4, both), // the right foot lands early, at the swing's end
            (D, 10, both),
            (R, 20, right), // the left foot never lands again
            (D, 10, right),
        ]);
        for (k, s) in tel.iter_mut().enumerate() {
            s.time_s = 0.01 * k as f64;
            s.pelvis_m[0] = 0.002 * k as f64;
        }
        assert_eq!(walked_steps(&tel, t), vec![33, 56]);
        // A swing cut off by the end of the telemetry counts if its foot has carried again.
        assert_eq!(walked_steps(&tel[..58], t), vec![33, 56]);
        assert_eq!(walked_steps(&tel[..55], t), vec![33]);
    }

    #[test]
    fn the_largest_step_offset_is_per_axis_over_both_feet_and_signs() {
        let mut a = sample(0.0, 0.0, [0.0; 2]);
        let mut b = a.clone();
        a.step_offset_m = [[0.01, -0.04], [0.0, 0.02]];
        b.step_offset_m = [[-0.03, 0.0], [0.02, 0.01]];
        assert_eq!(largest_step_offset(&[a, b]), [0.03, 0.04]);
        assert_eq!(largest_step_offset(&[]), [0.0, 0.0]);
    }

    #[test]
    fn the_joint_limit_margin_is_the_closest_approach_and_negative_past_a_limit() {
        let model = RobotModel::thesis();
        let knee = 3; // an actuated index
        let j = ACTUATED[knee];
        let (lo, hi) = (model.lower_rad[j], model.upper_rad[j]);
        let mut near = sample(0.0, 0.0, [0.0; 2]);
        near.q[knee] = hi - 0.01;
        let mut past = sample(0.0, 0.0, [0.0; 2]);
        past.q[knee] = lo - 0.02;
        let inside = sample(0.0, 0.0, [0.0; 2]);
        let m = joint_limit_margins(&[inside.clone(), near.clone()], &model);
        assert!((m[knee] - 0.01).abs() < 1e-12, "{}", m[knee]);
        let m = joint_limit_margins(&[inside, near, past], &model);
        assert!((m[knee] + 0.02).abs() < 1e-12, "{}", m[knee]);
        // Every other joint stays at its distance from the zero posture.
        for a in (0..N).filter(|&a| a != knee) {
            let k = ACTUATED[a];
            let d = (0.0 - model.lower_rad[k]).min(model.upper_rad[k]);
            assert!((m[a] - d).abs() < 1e-12, "{a}");
        }
        assert!(joint_limit_margins(&[], &model)[0].is_infinite());
    }

    #[test]
    fn every_csv_row_has_the_header_s_columns_and_both_phases() {
        let model = RobotModel::thesis();
        let mut t = sample(1.0, 0.5, [300.0, 0.0]);
        t.phase_plan = SupportPhase::RightSupport;
        let csv = telemetry_csv(&model, &[t.clone(), t]);
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header, telemetry_column_names(&model));
        let at = |name: &str| header.iter().position(|h| *h == name).unwrap();
        for line in lines {
            let row: Vec<&str> = line.split(',').collect();
            assert_eq!(row.len(), header.len(), "{line}");
            assert_eq!(row[at("phase")], "DSP");
            assert_eq!(row[at("phase_plan")], "SSP-R");
            assert_eq!(row[at("weight")].parse::<f64>().unwrap(), 0.5);
            assert_eq!(row[at("force_right_n")].parse::<f64>().unwrap(), 300.0);
        }
        let columns = telemetry_columns(&[sample(1.0, 0.5, [300.0, 0.0])]);
        assert_eq!(columns.len(), header.len());
        assert_eq!(columns[at("phase_plan")][0], 0.0);
    }

    #[test]
    fn positive_work_counts_the_motor_s_power_when_it_drives() {
        let cm = ControlModel::new(&RobotModel::thesis());
        let d = &cm.drives[3];
        let dt = 0.004;
        // 1 s driving at 1 A and 0.5 rad/s, then 1 s braking (negative power: not counted).
        let tel: Vec<Telemetry> = (0..500)
            .map(|k| sample(1.0, if k < 250 { 0.5 } else { -0.5 }, [300.0; 2]))
            .collect();
        let expect = d.motors * d.torque_constant * d.gear_ratio * 0.5;
        assert!((positive_work_j(&tel, &cm, dt) - expect).abs() < 1e-9 * expect);
    }

    #[test]
    fn a_bouncing_landing_counts_once_and_a_short_dip_not_at_all() {
        let w = 630.0;
        let dt = 0.004;
        let mut f = Vec::new();
        f.extend(core::iter::repeat_n(0.0, 30)); // before the first contact forces
        f.extend(core::iter::repeat_n(300.0, 50)); // standing
        f.extend(core::iter::repeat_n(0.0, 100)); // swing, 0.4 s
        f.extend([200.0, 0.0, 0.0, 250.0, 0.0, 300.0]); // a bouncing landing
        f.extend(core::iter::repeat_n(300.0, 50));
        f.extend(core::iter::repeat_n(0.0, 5)); // 20 ms unloaded: not a swing
        f.extend(core::iter::repeat_n(300.0, 50));
        let tel: Vec<Telemetry> = f.iter().map(|&x| sample(0.0, 0.0, [x, 300.0])).collect();
        assert_eq!(touchdowns(&tel, w, dt).len(), 1);
    }

    #[test]
    fn the_phase_delay_runs_from_the_first_rise_above_one_percent_to_the_estimated_dsp() {
        let (w, dt) = (630.0, 0.004);
        let mut f = Vec::new();
        f.extend(core::iter::repeat_n(300.0, 50)); // standing on the right foot
        f.extend(core::iter::repeat_n(0.0, 100)); // swing
        f.extend([10.0, 20.0, 40.0]); // touch-down at sample 150, 5 % reached at 152
        f.extend(core::iter::repeat_n(300.0, 100));
        // The estimator stays in single support until sample 150 + 30.
        let tel: Vec<Telemetry> = f
            .iter()
            .enumerate()
            .map(|(k, &x)| {
                let mut s = sample(0.0, 0.0, [x, 300.0]);
                if k < 180 {
                    s.phase = SupportPhase::LeftSupport;
                }
                s
            })
            .collect();
        let touch = touchdowns(&tel, w, dt);
        assert_eq!(touch, vec![150]);
        let delays = phase_detection_delays(&tel, &touch, dt);
        assert_eq!(delays.len(), 1);
        assert!((delays[0] - 30.0 * dt).abs() < 1e-12, "{delays:?}");
        // Never answered: the landing is left out.
        let never: Vec<Telemetry> = tel
            .iter()
            .cloned()
            .map(|mut s| {
                s.phase = SupportPhase::LeftSupport;
                s
            })
            .collect();
        assert!(phase_detection_delays(&never, &touch, dt).is_empty());
    }
}

#[cfg(test)]
mod single_support_tests {
    use super::*;

    #[test]
    fn single_support_is_one_foot_carrying_and_the_other_not() {
        let weight = 628.0;
        let least = SINGLE_SUPPORT_FRACTION * weight;
        assert!(in_single_support([weight, 0.0], weight));
        assert!(in_single_support([0.0, weight], weight));
        assert!(in_single_support(
            [weight - 0.5 * least, 0.5 * least],
            weight
        ));
        // The other foot pressing with more than the fraction: the chain is closed.
        assert!(!in_single_support(
            [weight - 2.0 * least, 2.0 * least],
            weight
        ));
        assert!(!in_single_support([0.5 * weight, 0.5 * weight], weight));
        // Neither carrying (in the air, or between two samples of a bounce).
        assert!(!in_single_support([0.0, 0.0], weight));
    }

    #[test]
    fn the_single_support_duty_counts_only_those_samples() {
        // Two samples at the limit, one of them with both feet carrying: only one counts.
        let nominal = [1.0; N];
        let at_limit = [2.0; N];
        let forces = [[628.0, 0.0], [400.0, 228.0]];
        let weight = 628.0;
        let samples = [at_limit, at_limit];
        let single = CurrentDuty::of(
            samples
                .iter()
                .zip(forces)
                .filter(|(_, f)| in_single_support(*f, weight))
                .map(|(i, _)| i),
            &nominal,
            2.0,
            0.004,
        );
        assert_eq!(single.seconds_at_limit, [0.004; N]);
    }
}
