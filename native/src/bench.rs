//! `aaubot bench`: the project's key timing loops, the same workloads the criterion benches run
//! (`cargo bench -p aaubot-native`), so anyone can see the speed on their machine.

use aaubot_core::DVec3;
use aaubot_core::ik::PostureIk;
use aaubot_core::kinematics::{
    JointVector, KinematicsData, Root, center_of_mass, forward_kinematics,
};
use aaubot_core::math::Pose;
use aaubot_core::model::{LINK_LEFT_FOOT, LINK_PELVIS, LINK_RIGHT_FOOT, NUM_JOINTS, RobotModel};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Deterministic postures inside the limits, knees flexed (the inputs of the workloads).
pub fn sample_postures(model: &RobotModel, n: usize) -> Vec<JointVector> {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let mut q = [0.0; NUM_JOINTS];
            for (j, v) in q.iter_mut().enumerate() {
                let (lo, hi) = (model.lower_rad[j].max(-1.0), model.upper_rad[j].min(1.0));
                *v = lo + (hi - lo) * next();
            }
            q[0] = 0.0;
            q[13] = 0.0;
            q[3] = -0.2 - 0.8 * next();
            q[10] = 0.2 + 0.8 * next();
            q
        })
        .collect()
}

/// FK of all 20 links and the CoM (SSP-R tree).
pub struct FkCom {
    model: RobotModel,
    postures: Vec<JointVector>,
    data: KinematicsData,
}

impl FkCom {
    /// Sets up the workload on the thesis model.
    pub fn new() -> Self {
        let model = RobotModel::thesis();
        let postures = sample_postures(&model, 64);
        Self {
            model,
            postures,
            data: KinematicsData::default(),
        }
    }

    /// One FK + CoM for posture `i mod 64`.
    #[inline]
    pub fn run(&mut self, i: usize) -> DVec3 {
        let q = &self.postures[i & 63];
        forward_kinematics(
            &self.model,
            self.model.tree(Root::RightFoot),
            &Pose::IDENTITY,
            black_box(q),
            &mut self.data,
        );
        center_of_mass(&self.model, &self.data)
    }
}

impl Default for FkCom {
    fn default() -> Self {
        Self::new()
    }
}

/// IK of both legs (foot and pelvis poses from FK of sample postures).
pub struct IkLegs {
    ik: PostureIk,
    targets: Vec<(Pose, Pose, Pose)>,
    q: JointVector,
}

impl IkLegs {
    /// Sets up the workload on the thesis model.
    pub fn new() -> Self {
        let model = RobotModel::thesis();
        let ik = PostureIk::new(&model).expect("thesis geometry suits the closed form");
        let mut d = KinematicsData::default();
        let targets = sample_postures(&model, 64)
            .iter()
            .map(|q| {
                forward_kinematics(
                    &model,
                    model.tree(Root::RightFoot),
                    &Pose::IDENTITY,
                    q,
                    &mut d,
                );
                (
                    Pose::new(d.link_rotation[LINK_RIGHT_FOOT], d.joint_origin[0]),
                    Pose::new(d.link_rotation[LINK_LEFT_FOOT], d.joint_origin[13]),
                    d.link_pose(LINK_PELVIS),
                )
            })
            .collect();
        Self {
            ik,
            targets,
            q: [0.0; NUM_JOINTS],
        }
    }

    /// One solve of both legs for target `i mod 64`.
    #[inline]
    pub fn run(&mut self, i: usize) -> f64 {
        let (r, l, p) = black_box(&self.targets[i & 63]);
        self.ik
            .solve_legs(r, l, p, &mut self.q)
            .expect("sample postures are reachable");
        self.q[3]
    }
}

impl Default for IkLegs {
    fn default() -> Self {
        Self::new()
    }
}

/// One gait variant (our default gait, valid) evaluated over a full cycle at 100 Hz: the unit of
/// work of the trajectory search and of the viewer's live regeneration.
pub struct TrajectoryEval {
    model: RobotModel,
    gait: aaubot_core::trajectory::GaitParams,
}

impl TrajectoryEval {
    /// Sets up the workload.
    pub fn new() -> Self {
        Self {
            model: RobotModel::thesis(),
            gait: aaubot_core::trajectory::GaitParams::ours(),
        }
    }

    /// Plans and evaluates the gait once; returns its minimum margin.
    pub fn run(&mut self) -> f64 {
        let plan = aaubot_core::trajectory::GaitPlan::new(&self.model, black_box(&self.gait))
            .expect("valid gait");
        plan.evaluate(100.0, 2f64.to_radians(), false).min_margin_m
    }
}

impl Default for TrajectoryEval {
    fn default() -> Self {
        Self::new()
    }
}

/// Median time per call of `f` in microseconds: batches of calls for about `budget` in all.
pub fn median_us(budget: Duration, mut f: impl FnMut(usize)) -> f64 {
    // Calibrate a batch to about 2 ms.
    let mut batch = 1usize;
    loop {
        let t = Instant::now();
        for i in 0..batch {
            f(i);
        }
        if t.elapsed() > Duration::from_micros(2000) || batch > 1 << 26 {
            break;
        }
        batch *= 2;
    }
    let mut samples = Vec::new();
    let start = Instant::now();
    while start.elapsed() < budget || samples.len() < 5 {
        let t = Instant::now();
        for i in 0..batch {
            f(i);
        }
        samples.push(t.elapsed().as_secs_f64() * 1e6 / batch as f64);
    }
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// Runs every workload and returns `(key, median)` pairs, printing progress to `progress`.
pub fn run_all(budget: Duration, progress: &mut dyn std::io::Write) -> Vec<(&'static str, f64)> {
    let mut out = Vec::new();
    let _ = writeln!(progress, "bench: fk_com_us ...");
    let mut fk = FkCom::new();
    out.push((
        "fk_com_us",
        median_us(budget, |i| {
            black_box(fk.run(i));
        }),
    ));
    let _ = writeln!(progress, "bench: ik_legs_us ...");
    let mut ik = IkLegs::new();
    out.push((
        "ik_legs_us",
        median_us(budget, |i| {
            black_box(ik.run(i));
        }),
    ));
    let _ = writeln!(progress, "bench: trajectory_eval_ms ...");
    let mut tr = TrajectoryEval::new();
    let us = median_us(budget, |_| {
        black_box(tr.run());
    });
    out.push(("trajectory_eval_ms", us / 1000.0));
    out
}
