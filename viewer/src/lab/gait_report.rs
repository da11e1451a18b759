//! `aaubot gait-report`: a clinical gait report of a walk in the closed loop, against the
//! healthy gait as a band: gait events, temporal-spatial parameters with symmetry indices,
//! kinematics over 0-100 % of the gait cycle, vertical ground reaction forces per foot by body
//! weight, CoP paths, and a gait-profile score. JSON + PNG + one self-contained HTML page.
//!
//! Conventions of clinical gait analysis (Baker, "Measuring Walking", 2013): a gait cycle runs
//! from one foot strike to the next of the same foot; angles are segment angles from the
//! simulated robot's link orientations, zero in the upright posture with the feet flat:
//! pelvic tilt (anterior +), obliquity (the side's own iliac crest up +), hip flexion (+) and
//! abduction (+, away from the midline), knee flexion (+), ankle dorsiflexion (+).

use crate::lab::plot::{Axes, Canvas, Rgb, colors};
use aaubot_core::config::Config;
use aaubot_core::plant::CORNERS;
use aaubot_core::sim::gait_events::{EventKind, EventSettings, GaitEvent, detect};
use glam::{DMat3, DVec3};
use serde::Serialize;

/// Points per gait cycle (0, 1, ..., 100 %).
pub const CYCLE_POINTS: usize = 101;

/// The kinematic curves, in the report's order: (key, title).
pub const CURVES: [(&str, &str); 6] = [
    ("pelvic_tilt", "pelvic tilt (ant +) [deg]"),
    ("pelvic_obliquity", "pelvic obliquity (up +) [deg]"),
    ("hip_flexion", "hip flexion [deg]"),
    ("hip_abduction", "hip abduction [deg]"),
    ("knee_flexion", "knee flexion [deg]"),
    ("ankle_dorsiflexion", "ankle dorsiflexion [deg]"),
];

use crate::lab::gait_lab::{
    HEEL_BACK, J_ANKLE, J_HIP, J_KNEE, L_FOOT as FOOT, L_SHIN as SHIN, L_THIGH as THIGH, PER_FOOT,
    out,
};
use aaubot_core::model::LINK_PELVIS as PELVIS;

/// One sample of a recorded walk.
#[derive(Clone, Debug)]
struct Sample {
    t: f64,
    /// Per curve, per side (right, left) [deg].
    angles: [[f64; 2]; 6],
    /// Vertical force per foot [N].
    force: [f64; 2],
    /// CoP per foot (x, y) [m], when loaded.
    cop: [Option<[f64; 2]>; 2],
    /// Heel (back contact point) per foot [m].
    heel: [DVec3; 2],
    /// Net joint torques by inverse dynamics, per sagittal joint (hip, knee, ankle pitch), per
    /// side, thesis sign [N m].
    torque: [[f64; 2]; 3],
    /// Their joint rates [rad/s].
    rate: [[f64; 2]; 3],
    /// The thesis joint angles of those joints [rad] (for the clinical sign).
    q: [[f64; 2]; 3],
    /// The base's residual force of inverse dynamics with the measured contact forces [N]: zero
    /// for a consistent motion (the check of the torques).
    residual_n: f64,
}

/// The sagittal joints whose moments the report gives: hip pitch, knee, ankle pitch (thesis
/// joint indices, right, left).
const SAGITTAL: [[usize; 2]; 3] = [J_HIP, J_KNEE, J_ANKLE];

/// Inverse dynamics of one plant sample (RNEA on the floating model): the joint torques that
/// produce the motion with the measured contact forces, `tau = RNEA(q, nu, nu_dot) - J^T F`,
/// and the base's residual (RNEA's base wrench minus the contacts': zero when the contact
/// forces account for the motion).
fn inverse_dynamics(
    run: &aaubot_core::sim::ClosedLoop,
    dm: &aaubot_core::dynamics::DynModel,
    data: &mut aaubot_core::dynamics::DynData,
    nu: &[f64],
    nu_dot: &[f64],
    kin: &aaubot_core::kinematics::KinematicsData,
    corners: &[DVec3; CORNERS],
) -> ([f64; aaubot_core::model::NUM_JOINTS], f64) {
    use aaubot_core::dynamics::spatial::Force;
    use aaubot_core::model::{NUM_JOINTS, NUM_LINKS};
    let n = dm.dof();
    let state = run.state();
    let mut tau = vec![0.0; n];
    dm.rnea(
        &state.base.rotation,
        &state.q,
        &nu[..n],
        &nu_dot[..n],
        data,
        &mut tau,
    );
    let mut f_ext = [Force::default(); NUM_LINKS];
    let links = run.plant().contact_links();
    for c in 0..CORNERS {
        let link = links[c];
        let r = kin.link_rotation[link];
        let local = r.transpose() * (corners[c] - kin.link_anchor[link]);
        let fb = r.transpose() * run.outputs().corner_force_n[c];
        f_ext[dm.body_of_link(link)] += Force {
            n: local.cross(fb),
            f: fb,
        };
    }
    let mut ext = vec![0.0; n];
    dm.external_generalized(data, &f_ext, &mut ext);
    let mut joint = [0.0; NUM_JOINTS];
    for (k, &j) in dm.coordinate_joints().iter().enumerate() {
        joint[j] = tau[6 + k] - ext[6 + k];
    }
    let residual = DVec3::new(tau[0] - ext[0], tau[1] - ext[1], tau[2] - ext[2]).length();
    (joint, residual)
}

/// The segment angles of one posture.
fn angles(rot: &[DMat3], side: usize) -> [f64; 6] {
    let pelvis = rot[PELVIS];
    let px = pelvis * DVec3::X;
    let py = pelvis * DVec3::Y;
    let tilt = (-px.z).atan2(px.x.hypot(px.y));
    // The left crest up is +y's z; the right's is its opposite.
    let obliquity = out(side) * py.z.asin();
    let thigh = pelvis.transpose() * (rot[THIGH[side]] * -DVec3::Z);
    let hip_flexion = thigh.x.atan2(-thigh.z);
    let hip_abduction = (out(side) * thigh.y).atan2(-thigh.z);
    let shank = rot[THIGH[side]].transpose() * (rot[SHIN[side]] * -DVec3::Z);
    let knee = (-shank.x).atan2(-shank.z);
    let foot = rot[SHIN[side]].transpose() * (rot[FOOT[side]] * DVec3::X);
    let ankle = foot.z.atan2(foot.x);
    [tilt, obliquity, hip_flexion, hip_abduction, knee, ankle].map(f64::to_degrees)
}

/// A walk recorded from a configuration's scenario.
pub struct Walk {
    samples: Vec<Sample>,
    events: Vec<GaitEvent>,
    weight_n: f64,
    fell: Option<String>,
}

impl Walk {
    /// The gait events found in the feet's forces.
    pub fn events(&self) -> &[GaitEvent] {
        &self.events
    }

    /// Why the walk stopped early, if it fell.
    pub fn fell(&self) -> Option<&str> {
        self.fell.as_deref()
    }
}

/// The healthy reference of `config`: its gait without a pattern, on the nominal plant (the
/// band every report is read against).
pub fn healthy_reference(config: &Config) -> Result<Config, String> {
    config
        .set("gait.pattern", "healthy")
        .and_then(|c| c.set("scenario", "ideal"))
        .map_err(|e| e.to_string())
}

/// How long a report's walk is: two cycles and a second, so each foot's first full cycle
/// (strike to strike) lies inside.
pub fn walk_seconds(cycle_s: f64) -> f64 {
    2.0 * cycle_s + 1.0
}

/// Records a closed loop for the report sample by sample ([`GaitRecorder::observe`] after each
/// control step): segment angles, forces, CoP, and the joint torques by inverse dynamics.
pub struct GaitRecorder {
    dm: aaubot_core::dynamics::DynModel,
    data: aaubot_core::dynamics::DynData,
    previous_nu: [f64; aaubot_core::dynamics::MAX_DOF],
    rate_hz: f64,
    weight_n: f64,
    samples: Vec<Sample>,
}

impl GaitRecorder {
    /// A recorder for `run`, room for `steps` samples.
    pub fn new(run: &aaubot_core::sim::ClosedLoop, steps: usize) -> Self {
        let model = run.plant().model();
        Self {
            dm: aaubot_core::dynamics::DynModel::new(
                model,
                aaubot_core::dynamics::DynKind::Floating,
            ),
            data: aaubot_core::dynamics::DynData::default(),
            previous_nu: run.plant().generalized_velocity(run.state()),
            rate_hz: run.settings().control_rate_hz,
            weight_n: model.total_mass_kg * model.params().gravity_mps2,
            samples: Vec::with_capacity(steps),
        }
    }

    /// Records the sample `run` has just stepped.
    pub fn observe(&mut self, run: &aaubot_core::sim::ClosedLoop) {
        let kin = run.plant().kinematics(run.state());
        let corners = run.plant().contact_points(&kin);
        let nu = run.plant().generalized_velocity(run.state());
        let rate_hz = self.rate_hz;
        let nu_dot: Vec<f64> = nu
            .iter()
            .zip(&self.previous_nu)
            .map(|(a, b)| (a - b) * rate_hz)
            .collect();
        self.previous_nu = nu;
        let (joint_torque, residual_n) =
            inverse_dynamics(run, &self.dm, &mut self.data, &nu, &nu_dot, &kin, &corners);
        let state = run.state();
        let pick = |v: &dyn Fn(usize) -> f64| -> [[f64; 2]; 3] {
            core::array::from_fn(|i| core::array::from_fn(|side| v(SAGITTAL[i][side])))
        };
        let out = run.outputs();
        let mut a = [[0.0; 2]; 6];
        for side in 0..2 {
            for (k, v) in angles(&kin.link_rotation, side).into_iter().enumerate() {
                a[k][side] = v;
            }
        }
        let weight_n = self.weight_n;
        let cop = core::array::from_fn(|f| {
            let (mut fz, mut m) = (0.0, [0.0, 0.0]);
            for c in f * PER_FOOT..(f + 1) * PER_FOOT {
                let z = out.corner_force_n[c].z;
                fz += z;
                m[0] += z * corners[c].x;
                m[1] += z * corners[c].y;
            }
            (fz > 0.05 * weight_n).then(|| [m[0] / fz, m[1] / fz])
        });
        self.samples.push(Sample {
            t: run.time_s(),
            angles: a,
            force: out.foot_normal_n,
            cop,
            heel: [corners[HEEL_BACK], corners[PER_FOOT + HEEL_BACK]],
            torque: pick(&|j| joint_torque[j]),
            rate: pick(&|j| state.qd[j]),
            q: pick(&|j| state.q[j]),
            residual_n,
        });
    }

    /// The walk observed; `fell` says why it stopped early, if it did.
    pub fn finish(self, fell: Option<String>) -> Walk {
        let forces: Vec<(f64, [f64; 2])> = self.samples.iter().map(|s| (s.t, s.force)).collect();
        let events = detect(&forces, self.weight_n, &EventSettings::default());
        Walk {
            samples: self.samples,
            events,
            weight_n: self.weight_n,
            fell,
        }
    }
}

/// Walks `config`'s scenario at sensor seed `seed` for the report ([`walk_seconds`]).
fn record(config: &Config, seed: u64) -> Result<Walk, String> {
    let mut walk = crate::lab::walk::LabWalk::for_report(config, seed, false)?;
    walk.run_to_end(&mut |_, _| {});
    Ok(walk.finish().0.expect("a report walk records the gait"))
}

/// Strike times of one foot.
fn strikes(events: &[GaitEvent], side: usize) -> Vec<f64> {
    events
        .iter()
        .filter(|e| e.foot == side && e.kind == EventKind::FootStrike)
        .map(|e| e.time_s)
        .collect()
}

/// The first event of `kind` for `side` within (a, b).
fn event_in(events: &[GaitEvent], side: usize, kind: EventKind, a: f64, b: f64) -> Option<f64> {
    events
        .iter()
        .find(|e| e.foot == side && e.kind == kind && e.time_s > a && e.time_s < b)
        .map(|e| e.time_s)
}

/// Index of the sample nearest time `t`.
fn at(samples: &[Sample], t: f64) -> usize {
    samples.partition_point(|s| s.t < t).min(samples.len() - 1)
}

/// `f` over one cycle [a, b] resampled to [`CYCLE_POINTS`] (nearest sample).
fn over_cycle(samples: &[Sample], a: f64, b: f64, f: impl Fn(&Sample) -> f64) -> Vec<f64> {
    (0..CYCLE_POINTS)
        .map(|i| f(&samples[at(samples, a + (b - a) * i as f64 / 100.0)]))
        .collect()
}

/// Temporal-spatial parameters of one side, from its first complete gait cycle.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SideParameters {
    /// Gait cycle (stride) time [s].
    pub stride_time_s: f64,
    /// Step time: the other foot's strike to this foot's [s].
    pub step_time_s: f64,
    /// Stride length: this heel's travel strike to strike [m].
    pub stride_length_m: f64,
    /// Step length: this heel ahead of the other at this foot's strike [m].
    pub step_length_m: f64,
    /// Stance [% of the cycle].
    pub stance_percent: f64,
    /// Swing [%].
    pub swing_percent: f64,
    /// Double support (both feet loaded) [%].
    pub double_support_percent: f64,
    /// Cycle start and end [s].
    pub cycle_s: [f64; 2],
}

/// Everything the report says, as written to `report.json`.
#[derive(Clone, Debug, Serialize)]
pub struct GaitReport {
    /// The scenario walked.
    pub scenario: String,
    /// The pattern (`healthy` if none).
    pub pattern: String,
    /// Sensor seeds of the walk (the healthy band uses the same).
    pub seeds: Vec<u64>,
    /// Gait events of the first seed's walk.
    pub events: Vec<GaitEvent>,
    /// Per side (right, left).
    pub parameters: [SideParameters; 2],
    /// Cadence [steps/min].
    pub cadence_steps_per_min: f64,
    /// Walking speed [m/s].
    pub speed_mps: f64,
    /// Symmetry index 2 |R - L| / (R + L) [%] of stance %, step time, step length.
    pub symmetry_index_percent: SymmetryIndices,
    /// Gait variable scores: RMS difference from the healthy mean [deg], per curve and side.
    pub gait_variable_scores_deg: Vec<(String, [f64; 2])>,
    /// Gait profile score: RMS of the variable scores [deg].
    pub gait_profile_score_deg: f64,
    /// Mean curves over the seeds, per curve, per side, 0..100 % [deg].
    pub curves: Vec<(String, [Vec<f64>; 2])>,
    /// The healthy band: min and max over its seeds, per curve, per side.
    pub healthy_band: Vec<(String, [[Vec<f64>; 2]; 2])>,
    /// Vertical GRF per foot over its own cycle by body weight.
    pub grf_by_weight: [Vec<f64>; 2],
    /// Internal joint moments by inverse dynamics (RNEA with the measured contact forces) by
    /// body mass, positive towards flexion / dorsiflexion (the kinematic curves' positive
    /// direction), over each side's cycle: hip, knee, ankle [N m / kg].
    pub joint_moments_nm_per_kg: Vec<(String, [Vec<f64>; 2])>,
    /// Joint powers, moment x angular rate (positive: generated) [W / kg].
    pub joint_powers_w_per_kg: Vec<(String, [Vec<f64>; 2])>,
    /// The base residual of the inverse dynamics over the walks, by body weight (how far the
    /// measured contact forces fail to account for the motion: the torques' check): median,
    /// 95th percentile and largest (the spikes are contact changes within a control sample,
    /// which a backward difference of the velocity smears).
    pub inverse_dynamics_residual_of_weight: [f64; 3],
    /// Why a walk stopped early, if one did.
    pub fell: Option<String>,
}

/// The moment and power curves of the first walk: the clinical sign of each sagittal joint
/// from how its thesis angle moves with the clinical angle over the walk.
fn moments_and_powers(
    w: &Walk,
    p: &[SideParameters; 2],
    mass: f64,
) -> [Vec<(String, [Vec<f64>; 2])>; 2] {
    let clinical = [2, 4, 5];
    let names = ["hip", "knee", "ankle"];
    let mut moments = Vec::new();
    let mut powers = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let sign: [f64; 2] = core::array::from_fn(|side| {
            let n = w.samples.len() as f64;
            let (mq, mc) = w.samples.iter().fold((0.0, 0.0), |(a, b), s| {
                (a + s.q[i][side] / n, b + s.angles[clinical[i]][side] / n)
            });
            let cov: f64 = w
                .samples
                .iter()
                .map(|s| (s.q[i][side] - mq) * (s.angles[clinical[i]][side] - mc))
                .sum();
            if cov < 0.0 { -1.0 } else { 1.0 }
        });
        let curve = |f: &dyn Fn(&Sample, usize) -> f64| -> [Vec<f64>; 2] {
            core::array::from_fn(|side| {
                let [a, b] = p[side].cycle_s;
                over_cycle(&w.samples, a, b, |s| f(s, side))
            })
        };
        moments.push((
            name.to_string(),
            curve(&|s, side| sign[side] * s.torque[i][side] / mass),
        ));
        powers.push((
            name.to_string(),
            curve(&|s, side| s.torque[i][side] * s.rate[i][side] / mass),
        ));
    }
    [moments, powers]
}

/// Symmetry indices.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SymmetryIndices {
    /// Of stance %.
    pub stance: f64,
    /// Of step time.
    pub step_time: f64,
    /// Of step length.
    pub step_length: f64,
}

fn symmetry(r: f64, l: f64) -> f64 {
    if r + l == 0.0 {
        0.0
    } else {
        200.0 * (r - l).abs() / (r + l)
    }
}

/// The first complete cycle of `side`, and its parameters.
fn side_parameters(w: &Walk, side: usize) -> Result<SideParameters, String> {
    let s = strikes(&w.events, side);
    let [a, b] = match s[..] {
        [a, b, ..] => [a, b],
        _ => {
            return Err(format!(
                "the {} foot struck {} times: a gait cycle needs two strikes (walk more cycles)",
                if side == 0 { "right" } else { "left" },
                s.len()
            ));
        }
    };
    let other = 1 - side;
    let off = event_in(&w.events, side, EventKind::FootOff, a, b).unwrap_or(b);
    let other_strike = strikes(&w.events, other)
        .into_iter()
        .rfind(|&t| t < b)
        .unwrap_or(a);
    let both = w
        .samples
        .iter()
        .filter(|x| x.t >= a && x.t < b)
        .filter(|x| x.force.iter().all(|&f| f > 0.02 * w.weight_n))
        .count() as f64;
    let n = w
        .samples
        .iter()
        .filter(|x| x.t >= a && x.t < b)
        .count()
        .max(1) as f64;
    let heel = |t: f64, foot: usize| w.samples[at(&w.samples, t)].heel[foot];
    let stride = b - a;
    Ok(SideParameters {
        stride_time_s: stride,
        step_time_s: b - other_strike,
        stride_length_m: heel(b, side).x - heel(a, side).x,
        step_length_m: heel(b, side).x - heel(b, other).x,
        stance_percent: 100.0 * (off - a) / stride,
        swing_percent: 100.0 * (b - off) / stride,
        double_support_percent: 100.0 * both / n,
        cycle_s: [a, b],
    })
}

/// Curves of one walk over each side's first cycle: per curve, per side.
fn walk_curves(w: &Walk, p: &[SideParameters; 2]) -> Vec<[Vec<f64>; 2]> {
    (0..CURVES.len())
        .map(|k| {
            core::array::from_fn(|side| {
                let [a, b] = p[side].cycle_s;
                over_cycle(&w.samples, a, b, |s| s.angles[k][side])
            })
        })
        .collect()
}

fn mean(curves: &[&Vec<f64>]) -> Vec<f64> {
    (0..CYCLE_POINTS)
        .map(|i| curves.iter().map(|c| c[i]).sum::<f64>() / curves.len() as f64)
        .collect()
}

fn rms_difference(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

/// Walks `config` and `healthy` (the reference band) at `seeds` for two cycles each and
/// builds the report; the walks of `config` come back for the figures.
pub fn build(
    config: &Config,
    healthy: &Config,
    seeds: &[u64],
    progress: &mut dyn std::io::Write,
) -> Result<(GaitReport, Vec<Walk>), String> {
    let mut walks = Vec::new();
    let mut reference = Vec::new();
    for &seed in seeds {
        for (c, list) in [(config, &mut walks), (healthy, &mut reference)] {
            let _ = writeln!(progress, "gait-report: {} seed {seed}", c.scenario);
            list.push(record(c, seed)?);
        }
    }
    let report = assemble(config, seeds, &walks, &reference)?;
    Ok((report, walks))
}

/// The report of `walks` (of `config`, one per seed of `seeds`) against `reference` (the
/// healthy walks, the band): what [`build`] walks, and what the page assembles from the walks
/// it stepped a frame at a time.
pub fn assemble(
    config: &Config,
    seeds: &[u64],
    walks: &[Walk],
    reference: &[Walk],
) -> Result<GaitReport, String> {
    if walks.is_empty() || reference.is_empty() {
        return Err("a gait report needs at least one walk and one healthy walk".into());
    }
    let pattern = aaubot_core::trajectory::pattern::to_text(&config.gait.pattern);
    let params_of = |w: &Walk| -> Result<[SideParameters; 2], String> {
        Ok([side_parameters(w, 0)?, side_parameters(w, 1)?])
    };
    let parameters = params_of(&walks[0])?;
    let curves_of = |ws: &[Walk]| -> Result<Vec<Vec<[Vec<f64>; 2]>>, String> {
        ws.iter()
            .map(|w| Ok(walk_curves(w, &params_of(w)?)))
            .collect()
    };
    let (mine, theirs) = (curves_of(walks)?, curves_of(reference)?);
    let mut curves = Vec::new();
    let mut healthy_band = Vec::new();
    let mut scores = Vec::new();
    let mut squares = Vec::new();
    for (k, (key, _)) in CURVES.iter().enumerate() {
        let m: [Vec<f64>; 2] = core::array::from_fn(|side| {
            mean(&mine.iter().map(|c| &c[k][side]).collect::<Vec<_>>())
        });
        let h: [Vec<f64>; 2] = core::array::from_fn(|side| {
            mean(&theirs.iter().map(|c| &c[k][side]).collect::<Vec<_>>())
        });
        let b: [[Vec<f64>; 2]; 2] = core::array::from_fn(|side| {
            let pick = |f: fn(f64, f64) -> f64, init: f64| {
                (0..CYCLE_POINTS)
                    .map(|i| theirs.iter().map(|c| c[k][side][i]).fold(init, f))
                    .collect::<Vec<f64>>()
            };
            [
                pick(f64::min, f64::INFINITY),
                pick(f64::max, f64::NEG_INFINITY),
            ]
        });
        let gvs = [rms_difference(&m[0], &h[0]), rms_difference(&m[1], &h[1])];
        // Pelvic tilt is one curve for both sides (counted once, as in the GPS).
        let sides = if *key == "pelvic_tilt" { 1 } else { 2 };
        squares.extend(gvs[..sides].iter().map(|g| g * g));
        scores.push((key.to_string(), gvs));
        curves.push((key.to_string(), m));
        healthy_band.push((key.to_string(), b));
    }
    let w = &walks[0];
    let grf_by_weight = core::array::from_fn(|side| {
        let [a, b] = parameters[side].cycle_s;
        over_cycle(&w.samples, a, b, |s| s.force[side] / w.weight_n)
    });
    // The walking robot's mass (the plant's: a perturbed scenario moves mass, not adds it).
    let mass = w.weight_n / config.model.params().gravity_mps2;
    let [joint_moments_nm_per_kg, joint_powers_w_per_kg] = moments_and_powers(w, &parameters, mass);
    let mut residuals: Vec<f64> = walks
        .iter()
        .flat_map(|w| w.samples.iter().map(|s| s.residual_n / w.weight_n))
        .collect();
    residuals.sort_by(f64::total_cmp);
    let quantile = |q: f64| residuals[((residuals.len() - 1) as f64 * q) as usize];
    let residual = [quantile(0.5), quantile(0.95), quantile(1.0)];
    let [r, l] = &parameters;
    let stride = 0.5 * (r.stride_time_s + l.stride_time_s);
    let report = GaitReport {
        scenario: config.scenario.clone(),
        pattern: if pattern.is_empty() {
            "healthy".into()
        } else {
            pattern
        },
        seeds: seeds.to_vec(),
        events: w.events.clone(),
        cadence_steps_per_min: 2.0 * 60.0 / stride,
        speed_mps: 0.5 * (r.stride_length_m + l.stride_length_m) / stride,
        symmetry_index_percent: SymmetryIndices {
            stance: symmetry(r.stance_percent, l.stance_percent),
            step_time: symmetry(r.step_time_s, l.step_time_s),
            step_length: symmetry(r.step_length_m, l.step_length_m),
        },
        gait_variable_scores_deg: scores,
        gait_profile_score_deg: (squares.iter().sum::<f64>() / squares.len() as f64).sqrt(),
        curves,
        healthy_band,
        grf_by_weight,
        fell: walks.iter().chain(reference).find_map(|w| w.fell.clone()),
        joint_moments_nm_per_kg,
        joint_powers_w_per_kg,
        inverse_dynamics_residual_of_weight: residual,
        parameters,
    };
    Ok(report)
}

/// Draws a band between `lo` and `hi` over 0..100 %.
fn band(axes: &Axes, c: &mut Canvas, lo: &[f64], hi: &[f64], color: Rgb) {
    for i in 0..CYCLE_POINTS - 1 {
        let (x0, y0) = axes.px(i as f64, hi[i].max(hi[i + 1]).min(axes.y.1));
        let (x1, y1) = axes.px((i + 1) as f64, lo[i].min(lo[i + 1]).max(axes.y.0));
        c.fill_rect(x0, y0, x1, y1, color);
    }
}

/// The healthy band's colour.
const BAND: Rgb = [215, 215, 228];

fn range_of(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let pad = 0.08 * (hi - lo).max(1.0);
    (lo - pad, hi + pad)
}

/// The kinematics figure: six panels over the gait cycle, right (green) and left (blue) means
/// over the healthy band (both sides' range over the seeds).
pub fn kinematics_png(r: &GaitReport) -> Vec<u8> {
    let (pw, ph) = (430.0, 200.0);
    let mut c = Canvas::new(960, 720);
    let xs: Vec<f64> = (0..CYCLE_POINTS).map(|i| i as f64).collect();
    c.text(
        20.0,
        10.0,
        &format!(
            "kinematics: {} (band: healthy, green right, blue left)",
            r.pattern
        ),
        colors::BLACK,
        1,
    );
    for (k, (key, title)) in CURVES.iter().enumerate() {
        let (col, row) = (k % 2, k / 2);
        let rect = (
            60.0 + col as f64 * (pw + 30.0),
            40.0 + row as f64 * (ph + 30.0),
            pw - 30.0,
            ph - 20.0,
        );
        let (m, b) = (&r.curves[k].1, &r.healthy_band[k].1);
        let y = range_of(m.iter().chain(b.iter().flatten()).flatten().copied());
        let axes = Axes::new(rect, (0.0, 100.0), y);
        for side in b {
            band(&axes, &mut c, &side[0], &side[1], BAND);
        }
        axes.draw_frame(&mut c, title, "% gait cycle", "");
        axes.series(&mut c, &xs, &m[0], colors::GREEN, 2.0);
        axes.series(&mut c, &xs, &m[1], colors::BLUE, 2.0);
        let _ = key;
    }
    c.to_png()
}

/// The kinetics figure: vertical GRF by body weight over each foot's cycle, and the CoP paths.
pub fn kinetics_png(r: &GaitReport, w: &Walk) -> Vec<u8> {
    let mut c = Canvas::new(960, 300);
    let xs: Vec<f64> = (0..CYCLE_POINTS).map(|i| i as f64).collect();
    let y = range_of(r.grf_by_weight.iter().flatten().copied().chain([0.0, 1.0]));
    let axes = Axes::new((60.0, 40.0, 380.0, 220.0), (0.0, 100.0), y);
    axes.draw_frame(&mut c, "vertical GRF / body weight", "% gait cycle", "");
    axes.hline(&mut c, 1.0, colors::GREY, 4.0);
    axes.series(&mut c, &xs, &r.grf_by_weight[0], colors::GREEN, 2.0);
    axes.series(&mut c, &xs, &r.grf_by_weight[1], colors::BLUE, 2.0);
    let cops: [Vec<[f64; 2]>; 2] =
        core::array::from_fn(|f| w.samples.iter().filter_map(|s| s.cop[f]).collect());
    let xr = range_of(cops.iter().flatten().map(|p| p[0]));
    let yr = range_of(cops.iter().flatten().map(|p| p[1]));
    let axes = Axes::new((500.0, 40.0, 380.0, 220.0), xr, yr);
    axes.draw_frame(&mut c, "CoP paths (lab x-y, m)", "x [m]", "y [m]");
    for (f, color) in [(0, colors::GREEN), (1, colors::BLUE)] {
        let px: Vec<f64> = cops[f].iter().map(|p| p[0]).collect();
        let py: Vec<f64> = cops[f].iter().map(|p| p[1]).collect();
        for (x, y) in px.iter().zip(&py).step_by(5) {
            let (a, b) = axes.px(*x, *y);
            c.dot(a, b, 1.2, color);
        }
    }
    c.to_png()
}

/// The joint moments and powers figure: hip, knee, ankle moments (top) and powers (bottom)
/// over the gait cycle, right green, left blue.
pub fn moments_png(r: &GaitReport) -> Vec<u8> {
    let mut c = Canvas::new(960, 480);
    let xs: Vec<f64> = (0..CYCLE_POINTS).map(|i| i as f64).collect();
    c.text(
        20.0,
        10.0,
        &format!(
            "joint moments and powers by inverse dynamics: {}",
            r.pattern
        ),
        colors::BLACK,
        1,
    );
    for (row, (list, unit)) in [
        (&r.joint_moments_nm_per_kg, "moment [N m/kg]"),
        (&r.joint_powers_w_per_kg, "power [W/kg]"),
    ]
    .into_iter()
    .enumerate()
    {
        for (col, (name, curves)) in list.iter().enumerate() {
            let rect = (
                60.0 + col as f64 * 305.0,
                40.0 + row as f64 * 220.0,
                250.0,
                160.0,
            );
            let y = range_of(curves.iter().flatten().copied().chain([0.0]));
            let axes = Axes::new(rect, (0.0, 100.0), y);
            axes.draw_frame(&mut c, &format!("{name} {unit}"), "% gait cycle", "");
            axes.hline(&mut c, 0.0, colors::GREY, 3.0);
            axes.series(&mut c, &xs, &curves[0], colors::GREEN, 2.0);
            axes.series(&mut c, &xs, &curves[1], colors::BLUE, 2.0);
        }
    }
    c.to_png()
}

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                s.push(A[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The self-contained HTML page: the tables and both figures inline.
pub fn html(r: &GaitReport, kinematics: &[u8], kinetics: &[u8], moments: &[u8]) -> String {
    let [rp, lp] = &r.parameters;
    let row = |name: &str, a: f64, b: f64, unit: &str| {
        format!("<tr><td>{name}</td><td>{a:.3}</td><td>{b:.3}</td><td>{unit}</td></tr>\n")
    };
    let mut t = String::new();
    t += &row("stride time", rp.stride_time_s, lp.stride_time_s, "s");
    t += &row("step time", rp.step_time_s, lp.step_time_s, "s");
    t += &row("stride length", rp.stride_length_m, lp.stride_length_m, "m");
    t += &row("step length", rp.step_length_m, lp.step_length_m, "m");
    t += &row("stance", rp.stance_percent, lp.stance_percent, "% cycle");
    t += &row("swing", rp.swing_percent, lp.swing_percent, "% cycle");
    t += &row(
        "double support",
        rp.double_support_percent,
        lp.double_support_percent,
        "% cycle",
    );
    let mut g = String::new();
    for (key, [a, b]) in &r.gait_variable_scores_deg {
        g += &format!("<tr><td>{key}</td><td>{a:.2}</td><td>{b:.2}</td><td>deg</td></tr>\n");
    }
    let mut e = String::new();
    for ev in &r.events {
        e += &format!(
            "<tr><td>{:.3}</td><td>{}</td><td>{}</td></tr>\n",
            ev.time_s,
            ev.context(),
            ev.kind.c3d_label()
        );
    }
    let si = &r.symmetry_index_percent;
    format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>AAU-BOT1 gait report: {pattern}</title>\n\
<style>body{{font-family:sans-serif;max-width:960px;margin:2em auto;color:#222}}table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}td:first-child{{text-align:left}}</style></head><body>\n\
<h1>Gait report: {pattern}</h1>\n<p>Scenario <code>{scenario}</code>, sensor seeds {seeds:?}, the healthy gait (scenario <code>ideal</code>) at the same seeds as the reference band. Angles are segment angles (clinical conventions, docs/gait-analysis.md).</p>\n\
<h2>Temporal-spatial parameters</h2>\n<p>Cadence {cadence:.3} steps/min, speed {speed:.4} m/s. Symmetry indices 2|R-L|/(R+L): stance {si_s:.1} %, step time {si_t:.1} %, step length {si_l:.1} %.</p>\n\
<table><tr><th></th><th>right</th><th>left</th><th></th></tr>\n{t}</table>\n\
<h2>Gait profile</h2>\n<p>Gait profile score {gps:.2} deg (RMS of the variable scores: each the RMS difference from the healthy mean over the cycle).</p>\n\
<table><tr><th>variable</th><th>right</th><th>left</th><th></th></tr>\n{g}</table>\n\
<h2>Kinematics</h2>\n<img alt=\"kinematics\" src=\"data:image/png;base64,{k}\">\n\
<h2>Kinetics</h2>\n<img alt=\"kinetics\" src=\"data:image/png;base64,{f}\">\n\
<p>Joint moments (internal, positive towards flexion / dorsiflexion) and powers by inverse dynamics: RNEA on the floating model with the measured contact forces; its base residual is {res_med:.1} % of body weight (median; 95th percentile {res_95:.1} %).</p>\n<img alt=\"moments\" src=\"data:image/png;base64,{m}\">\n\
<h2>Events</h2>\n<table><tr><th>t [s]</th><th>foot</th><th>event</th></tr>\n{e}</table>\n{fell}</body></html>\n",
        pattern = escape(&r.pattern),
        scenario = escape(&r.scenario),
        seeds = r.seeds,
        cadence = r.cadence_steps_per_min,
        speed = r.speed_mps,
        si_s = si.stance,
        si_t = si.step_time,
        si_l = si.step_length,
        gps = r.gait_profile_score_deg,
        k = base64(kinematics),
        f = base64(kinetics),
        m = base64(moments),
        res_med = 100.0 * r.inverse_dynamics_residual_of_weight[0],
        res_95 = 100.0 * r.inverse_dynamics_residual_of_weight[1],
        fell = r.fell.as_ref().map_or(String::new(), |f| format!(
            "<p><b>A walk fell:</b> {}</p>",
            escape(f)
        )),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_rfc_examples() {
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn upright_with_flat_feet_is_zero_everywhere() {
        let rot = [DMat3::IDENTITY; 20];
        for side in 0..2 {
            assert!(angles(&rot, side).iter().all(|a| a.abs() < 1e-12));
        }
        // The right leg swung forward 20 deg as a whole (distal ends ahead), the foot kept
        // flat: hip flexion 20, knee 0, the foot plantarflexed 20 relative to the shank.
        let mut rot = [DMat3::IDENTITY; 20];
        rot[THIGH[0]] = DMat3::from_rotation_y(-20f64.to_radians());
        rot[SHIN[0]] = rot[THIGH[0]];
        let a = angles(&rot, 0);
        assert!((a[2] - 20.0).abs() < 1e-9, "hip flexion {}", a[2]);
        assert!(a[4].abs() < 1e-9, "knee {}", a[4]);
        assert!((a[5] + 20.0).abs() < 1e-9, "ankle {}", a[5]);
        // The shank alone swung back 20 deg (the ankle behind the knee): knee flexion 20; the
        // toes lifted 20 deg under a vertical shank: dorsiflexion 20.
        let mut rot = [DMat3::IDENTITY; 20];
        rot[SHIN[1]] = DMat3::from_rotation_y(20f64.to_radians());
        rot[FOOT[1]] = rot[SHIN[1]] * DMat3::from_rotation_y(-20f64.to_radians());
        let a = angles(&rot, 1);
        assert!((a[4] - 20.0).abs() < 1e-9, "knee {}", a[4]);
        assert!((a[5] - 20.0).abs() < 1e-9, "ankle {}", a[5]);
        // Hip abduction: the left thigh's foot end out to +y.
        let mut rot = [DMat3::IDENTITY; 20];
        rot[THIGH[1]] = DMat3::from_rotation_x(10f64.to_radians());
        let a = angles(&rot, 1);
        assert!((a[3] - 10.0).abs() < 1e-9, "abduction {}", a[3]);
    }
}
