//! The reference a closed loop follows, sample by sample at the control rate, whichever gait
//! it came from: the static gait of Chapter 7 (one cycle, repeated a stride further on each
//! time) or the dynamic walk of issue 21 (from standing to standing, then held).
//!
//! The controller of Chapter 6 reads per control sample: the joint references with their rates
//! and accelerations (Section 6.3's feed-forward), the planned GCoM and ZMP (Section 6.2's
//! balance reference), the planned support phase and the toe-joint positions of both feet
//! (where its model stands, Eq. 6.15's weight). [`ReferenceTrack`] holds exactly that, so the
//! controller needs neither plan.

use super::dynamic::swing::Contact;
use super::dynamic::{DynamicPlan, multibody_zmp};
use super::{GaitPlan, GaitSample, Invalid, ReferenceSample, SupportPhase};
use crate::kinematics::JointVector;
use crate::math::Pose;
use crate::model::{NUM_JOINTS, RobotModel};
use crate::support::ConvexPolygon;
use alloc::vec::Vec;
use glam::{DVec2, DVec3};

/// One control sample of the reference.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackSample {
    /// Angles, rates, accelerations, planned phase and GCoM.
    pub reference: ReferenceSample,
    /// Planned ZMP (x, y) [m]: what a measured CoP is compared with.
    pub zmp: DVec2,
    /// Toe-joint positions of the right and left foot [m].
    pub feet: [DVec3; 2],
    /// A dynamic walk's pelvis and feet poses, the IK's targets (none for the static gait,
    /// whose cycle comes as angles): what moving a footstep needs to solve a leg again
    /// ([`crate::control::stepping`]).
    pub poses: Option<PlannedPoses>,
}

/// Where a dynamic walk's sample puts the pelvis and the feet, and each foot's swing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedPoses {
    /// The pelvis in the world.
    pub pelvis: Pose,
    /// The feet (right, left) at their toe joints, as [`crate::ik::PostureIk::solve_leg`]
    /// takes them.
    pub feet: [Pose; 2],
    /// Per foot, the swing this sample lies in: the ticks of its first sample in the air and
    /// of its first on the ground again (touch-down); none on the ground.
    pub swing: [Option<(usize, usize)>; 2],
}

impl PlannedPoses {
    /// How far foot `side` is through its swing at tick `k` (0 at its last tick on the
    /// ground, 1 at touch-down) and the time left to touch-down [s], when it swings.
    pub fn swing_progress(&self, side: usize, k: usize, rate_hz: f64) -> Option<(f64, f64)> {
        let (lift, land) = self.swing[side]?;
        let start = lift as f64 - 1.0;
        let tau = (k as f64 - start) / (land as f64 - start);
        Some((tau, (land as f64 - k as f64) / rate_hz))
    }
}

/// What follows the last sample.
#[derive(Clone, Copy, Debug, PartialEq)]
enum After {
    /// The samples are one cycle; the next cycle is the same a stride `[m]` further on in x.
    Repeat { stride_m: f64 },
    /// The walk ends standing: the last sample holds, at rest.
    Hold,
}

/// The reference of a closed loop at its control rate.
#[derive(Clone, Debug)]
pub struct ReferenceTrack {
    samples: Vec<TrackSample>,
    rate_hz: f64,
    after: After,
    /// A foot's sole outline relative to its toe joint (x, y), flat and facing forward.
    sole: ConvexPolygon,
    /// Appendix E's design postures: the middles of the first right and left single supports
    /// and of the double support between them.
    design_ticks: DesignTicks,
}

/// The ticks of a track's Appendix E design postures, one per support phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DesignTicks {
    /// The middle of the first right single support.
    pub right: usize,
    /// The middle of the first left single support.
    pub left: usize,
    /// The middle of the first double support that follows a single support (the robot
    /// handing its weight over from one foot to the other, not the start from standing).
    pub double: usize,
}

impl DesignTicks {
    /// The tick of `phase`'s design posture.
    pub fn of(&self, phase: SupportPhase) -> usize {
        match phase {
            SupportPhase::RightSupport => self.right,
            SupportPhase::LeftSupport => self.left,
            SupportPhase::DoubleSupport => self.double,
        }
    }

    /// The middles of the first runs of each phase in `phases` (a double support only after
    /// a single support); a phase that never occurs takes the right support's tick, or 0.
    fn of_phases(phases: &[SupportPhase]) -> Self {
        let middle = |wanted: SupportPhase, from: usize| {
            let start = from + phases[from..].iter().position(|p| *p == wanted)?;
            let len = phases[start..]
                .iter()
                .position(|p| *p != wanted)
                .unwrap_or(phases.len() - start);
            Some(start + len / 2)
        };
        let right = middle(SupportPhase::RightSupport, 0).unwrap_or(0);
        let left = middle(SupportPhase::LeftSupport, 0).unwrap_or(right);
        let first_single = phases
            .iter()
            .position(|p| *p != SupportPhase::DoubleSupport)
            .unwrap_or(0);
        let double = middle(SupportPhase::DoubleSupport, first_single).unwrap_or(right);
        Self {
            right,
            left,
            double,
        }
    }
}

impl ReferenceTrack {
    /// The static gait's cycle at `rate_hz` (Chapter 7; [`GaitPlan::reference`], its ZMP by
    /// the cart-table model, [`GaitPlan::planned_zmp`]).
    pub fn of_gait(plan: &GaitPlan, rate_hz: f64) -> Result<Self, Invalid> {
        let refs = plan.reference(rate_hz)?;
        let zmp = plan.planned_zmp(&refs, rate_hz);
        let tick = |t_s: f64| ((t_s * rate_hz) as usize).min(refs.len() - 1);
        let middles = plan.params().phase_middles_s();
        // [DSP from standing, SSP-L, DSP, SSP-R] (a limp moves them, not their order).
        let design_ticks = DesignTicks {
            right: tick(middles[3].1),
            left: tick(middles[1].1),
            double: tick(middles[2].1),
        };
        let samples = refs
            .into_iter()
            .zip(zmp)
            .map(|(reference, zmp)| {
                let (right, left) = plan.feet(reference.sample.time_s);
                TrackSample {
                    reference,
                    zmp,
                    feet: [right, left],
                    poses: None,
                }
            })
            .collect();
        Ok(Self {
            samples,
            rate_hz,
            after: After::Repeat {
                stride_m: plan.params().step_length_m,
            },
            sole: sole_outline(plan.model()),
            design_ticks,
        })
    }

    /// The dynamic walk, whose samples must be at the control rate (plan it with
    /// `rate_hz` = the loop's). Rates and accelerations by central differences of the
    /// samples (one-sided at the ends), the planned ZMP the plan's multibody ZMP (Eq. 2.9,
    /// what the plant's contact forces will show), the phase from the feet's contacts.
    pub fn of_dynamic(plan: &DynamicPlan) -> Self {
        let model = plan.model();
        let rate_hz = plan.params().rate_hz;
        let s = plan.samples();
        let zmp = multibody_zmp(model, s, rate_hz);
        let q: Vec<JointVector> = s.iter().map(|x| x.q).collect();
        let (qd, qdd) = differences(&q, rate_hz);
        let sole = sole_outline(model);
        let swings = swing_runs(s);
        let samples: Vec<TrackSample> = s
            .iter()
            .enumerate()
            .map(|(k, x)| {
                let phase = phase_of(x.feet[0].contact, x.feet[1].contact);
                let gcom = x.com.truncate();
                let feet = [x.feet[0].pose.translation, x.feet[1].pose.translation];
                TrackSample {
                    reference: ReferenceSample {
                        sample: GaitSample {
                            time_s: x.time_s,
                            q: x.q,
                            phase,
                            gcom,
                            margin_m: support_margin(&sole, phase, feet, gcom),
                        },
                        qd: qd[k],
                        qdd: qdd[k],
                    },
                    zmp: zmp[k],
                    feet,
                    poses: Some(PlannedPoses {
                        pelvis: x.pelvis,
                        feet: [x.feet[0].pose, x.feet[1].pose],
                        swing: core::array::from_fn(|side| {
                            swings[side].iter().copied().find(|&(a, b)| a <= k && k < b)
                        }),
                    }),
                }
            })
            .collect();
        let phases: Vec<SupportPhase> = samples.iter().map(|x| x.reference.sample.phase).collect();
        Self {
            design_ticks: DesignTicks::of_phases(&phases),
            samples,
            rate_hz,
            after: After::Hold,
            sole,
        }
    }

    /// The sample of control tick `k` (any k: a static cycle repeats a stride further on, a
    /// dynamic walk holds its last posture at rest).
    pub fn at(&self, k: usize) -> TrackSample {
        let n = self.samples.len();
        match self.after {
            After::Repeat { stride_m } => {
                let mut s = self.samples[k % n].clone();
                let shift = (k / n) as f64 * stride_m;
                s.reference.sample.gcom.x += shift;
                s.zmp.x += shift;
                for f in &mut s.feet {
                    f.x += shift;
                }
                s
            }
            After::Hold if k < n => self.samples[k].clone(),
            After::Hold => {
                let mut s = self.samples[n - 1].clone();
                s.reference.qd = [0.0; NUM_JOINTS];
                s.reference.qdd = [0.0; NUM_JOINTS];
                s
            }
        }
    }

    /// The first sample (where the plant starts standing).
    pub fn first(&self) -> &TrackSample {
        &self.samples[0]
    }

    /// The planned phase at time `t` [s].
    pub fn phase(&self, t: f64) -> SupportPhase {
        let k = libm::floor(t * self.rate_hz).max(0.0) as usize;
        self.at(k).reference.sample.phase
    }

    /// Its planned phases in order, each with its start and end [s] (one cycle of a static
    /// gait, the whole of a dynamic walk).
    pub fn phase_runs(&self) -> Vec<(SupportPhase, f64, f64)> {
        let mut runs: Vec<(SupportPhase, f64, f64)> = Vec::new();
        for (k, s) in self.samples.iter().enumerate() {
            let t = k as f64 / self.rate_hz;
            let phase = s.reference.sample.phase;
            match runs.last_mut() {
                Some(last) if last.0 == phase => last.2 = t + 1.0 / self.rate_hz,
                _ => runs.push((phase, t, t + 1.0 / self.rate_hz)),
            }
        }
        runs
    }

    /// The control rate of its samples [Hz].
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The time its samples cover [s]: a static gait's cycle, a dynamic walk's whole length.
    pub fn span_s(&self) -> f64 {
        self.samples.len() as f64 / self.rate_hz
    }

    /// Whether it repeats (a static gait) or ends standing (a dynamic walk).
    pub fn repeats(&self) -> bool {
        matches!(self.after, After::Repeat { .. })
    }

    /// The ticks of Appendix E's design postures (the middles of the first single supports
    /// and of the double support between them).
    pub fn design_ticks(&self) -> DesignTicks {
        self.design_ticks
    }

    /// A foot's sole outline (x, y) with its toe joint at `toe`, flat and facing forward (a
    /// rolling foot's outline is its projection when flat: the controller's model stands on
    /// flat feet).
    pub fn foot_outline(&self, toe: DVec3) -> Vec<DVec2> {
        self.sole
            .vertices()
            .iter()
            .map(|p| *p + toe.truncate())
            .collect()
    }
}

/// The support phase of two feet's contacts.
fn phase_of(right: Contact, left: Contact) -> SupportPhase {
    match (right == Contact::Air, left == Contact::Air) {
        (false, true) => SupportPhase::RightSupport,
        (true, false) => SupportPhase::LeftSupport,
        _ => SupportPhase::DoubleSupport,
    }
}

/// Signed distance of `gcom` to the flat soles' support area of `phase` [m].
fn support_margin(sole: &ConvexPolygon, phase: SupportPhase, feet: [DVec3; 2], gcom: DVec2) -> f64 {
    let placed = |toe: DVec3| sole.vertices().iter().map(move |p| *p + toe.truncate());
    let area = match phase {
        SupportPhase::RightSupport => {
            ConvexPolygon::from_points(&placed(feet[0]).collect::<Vec<_>>())
        }
        SupportPhase::LeftSupport => {
            ConvexPolygon::from_points(&placed(feet[1]).collect::<Vec<_>>())
        }
        SupportPhase::DoubleSupport => {
            ConvexPolygon::from_points(&placed(feet[0]).chain(placed(feet[1])).collect::<Vec<_>>())
        }
    };
    area.signed_distance(gcom)
}

/// Each foot's swings in a dynamic plan's samples: (first tick in the air, first tick on the
/// ground again); a swing still in the air at the end runs to the last sample.
fn swing_runs(s: &[super::dynamic::DynamicSample]) -> [Vec<(usize, usize)>; 2] {
    core::array::from_fn(|side| {
        let mut runs = Vec::new();
        let mut start = None;
        for (k, x) in s.iter().enumerate() {
            match (x.feet[side].contact == Contact::Air, start) {
                (true, None) => start = Some(k),
                (false, Some(a)) => {
                    runs.push((a, k));
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(a) = start {
            runs.push((a, s.len()));
        }
        runs
    })
}

/// The sole outline of the model's foot relative to its toe joint.
fn sole_outline(model: &RobotModel) -> ConvexPolygon {
    super::flat_sole_hull(model)
}

/// Rates and accelerations of samples at `rate_hz` by central differences (one-sided at the
/// ends, where a walk from and to standing is at rest anyway).
fn differences(q: &[JointVector], rate_hz: f64) -> (Vec<JointVector>, Vec<JointVector>) {
    let n = q.len();
    let h = 1.0 / rate_hz;
    let mut qd = alloc::vec![[0.0; NUM_JOINTS]; n];
    let mut qdd = alloc::vec![[0.0; NUM_JOINTS]; n];
    for k in 1..n.saturating_sub(1) {
        for j in 0..NUM_JOINTS {
            qd[k][j] = (q[k + 1][j] - q[k - 1][j]) / (2.0 * h);
            qdd[k][j] = (q[k + 1][j] - 2.0 * q[k][j] + q[k - 1][j]) / (h * h);
        }
    }
    if n >= 2 {
        qd[0] = qd[1];
        qd[n - 1] = qd[n - 2];
    }
    (qd, qdd)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::GaitParams;
    use crate::trajectory::dynamic::DynamicParams;

    #[test]
    fn a_static_cycle_repeats_a_stride_on_with_the_plan_s_feet() {
        let model = RobotModel::thesis();
        let plan = GaitPlan::new(&model, &GaitParams::default()).unwrap();
        let track = ReferenceTrack::of_gait(&plan, 50.0).unwrap();
        assert!(track.repeats());
        let n = (track.span_s() * 50.0).round() as usize;
        let stride = plan.params().step_length_m;
        for k in [0, 7, n / 2, n - 1] {
            let (a, b) = (track.at(k), track.at(k + 2 * n));
            assert_eq!(a.reference.sample.q, b.reference.sample.q);
            assert!((b.zmp.x - a.zmp.x - 2.0 * stride).abs() < 1e-12);
            assert!((b.feet[1].x - a.feet[1].x - 2.0 * stride).abs() < 1e-12);
            let t = (k + 2 * n) as f64 / 50.0;
            let (r, l) = plan.feet(t);
            assert!((b.feet[0] - r).length() < 1e-9 && (b.feet[1] - l).length() < 1e-9);
            assert_eq!(track.phase(t), plan.phase(t));
        }
        assert_design_postures_in_their_phases(&track);
    }

    /// Each of Appendix E's design ticks lies in its phase, the double support's after a
    /// single support (the hand-over between steps, not the start from standing).
    fn assert_design_postures_in_their_phases(track: &ReferenceTrack) {
        let d = track.design_ticks();
        for phase in [
            SupportPhase::RightSupport,
            SupportPhase::LeftSupport,
            SupportPhase::DoubleSupport,
        ] {
            assert_eq!(track.at(d.of(phase)).reference.sample.phase, phase);
        }
        assert!(d.double > d.left.min(d.right), "{d:?}");
    }

    #[test]
    fn a_dynamic_walk_follows_its_samples_then_holds_at_rest() {
        let model = RobotModel::thesis();
        let params = DynamicParams {
            steps: 4,
            ..Default::default()
        };
        let plan = DynamicPlan::new(&model, &params).unwrap();
        let track = ReferenceTrack::of_dynamic(&plan);
        assert!(!track.repeats());
        let s = plan.samples();
        assert_eq!(track.span_s(), s.len() as f64 / params.rate_hz);
        let mut phases = [0usize; 3];
        for (k, x) in s.iter().enumerate() {
            let r = track.at(k);
            assert_eq!(r.reference.sample.q, x.q);
            assert_eq!(r.feet[0], x.feet[0].pose.translation);
            // Single support exactly where one foot is in the air.
            let air = [x.feet[0].contact, x.feet[1].contact].map(|c| c == Contact::Air);
            let expect = match air {
                [false, true] => SupportPhase::RightSupport,
                [true, false] => SupportPhase::LeftSupport,
                _ => SupportPhase::DoubleSupport,
            };
            assert_eq!(r.reference.sample.phase, expect);
            phases[expect as usize] += 1;
        }
        assert!(phases.iter().all(|&n| n > 0), "{phases:?}");
        // The rates are the samples' differences: one step of qd * dt reaches the next sample.
        let k = s.len() / 2;
        let dt = 1.0 / params.rate_hz;
        let r = track.at(k);
        for j in 0..NUM_JOINTS {
            let mid = (s[k + 1].q[j] - s[k - 1].q[j]) / 2.0;
            assert!((r.reference.qd[j] * dt - mid).abs() < 1e-12);
        }
        // After the end: the last posture, at rest.
        let end = track.at(s.len() + 100);
        assert_eq!(end.reference.sample.q, s[s.len() - 1].q);
        assert!(
            end.reference
                .qd
                .iter()
                .chain(&end.reference.qdd)
                .all(|v| *v == 0.0)
        );
        assert_design_postures_in_their_phases(&track);
    }
}
