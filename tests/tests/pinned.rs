//! Behaviour pinned across the Architecture issue's moves (issue 14): the plant state hash of
//! every Chapter 9 scenario after 30 s, read directly and through frames, and a hash of the
//! `walk` replay's link poses over one cycle. The numbers were taken before the controller, the
//! loop and the configuration moved; a move that changes one of them changed behaviour.
//!
//! The hashes are bit-exact (libm everywhere, no parallel reduction): a change of the physics,
//! the controller or the gait must re-pin them on purpose, saying why in its commit.

use aaubot_core::kinematics::KinematicsData;
use aaubot_core::model::RobotModel;
use aaubot_core::rig::BusSettings;
use aaubot_core::sim::{ClosedLoop, LoopSettings, SCENARIOS, state_hash};
use aaubot_core::trajectory::{GaitParams, GaitPlan};
use aaubot_tests::in_halves;

/// (scenario, hash after 30 s direct, hash after 30 s through frames). A run that falls stops
/// at its fall: its hash is the state there. Re-pinned by issue 16 (the UKF's two implicit steps
/// per sample, three more heel contact points, friction per drive), then by the UKF's layout for
/// speed (its covariance sums and Cholesky factors summed in another order; the same filter to
/// rounding, docs/control.md). `independent-joint` re-pinned when Appendix E got its designs per
/// phase and its feedforward (it now walks the cycle instead of falling at 6.7 s). All
/// re-pinned when the UKF's predicted covariance came from the process model's structure
/// (F P F^T instead of sigma points: the same matrix to 1e-9 of its largest entry).
const PINNED: [(&str, u64, u64); 8] = [
    ("ideal", 0x414177b75fe357a2, 0x8e206bcbe7429208),
    ("mass-to-torso", 0x6a37dec6183a05d9, 0x4dffeac97147d1b9),
    ("mass-to-legs", 0x7cce49bee8c6412b, 0xbc195dc2a7b47b5a),
    ("gear-stiff-x10", 0xe3d204e43548e766, 0x68d2cc6052d5ec63),
    ("gear-stiff-div10", 0x7a1ba673cd2e2e5d, 0xb055f931446ee36d),
    ("coulomb-plus10", 0x0bac0273175456ef, 0xb77966c1638a8131),
    ("coulomb-minus10", 0x6c7dfeef20e61cd7, 0xacc49e8d008ab54f),
    ("independent-joint", 0x96f749fadd05170b, 0x3992f787511c0eaa),
];

/// FNV-1a over the bits of the walk replay's link positions, 10 samples a second.
const PINNED_WALK: u64 = 0x4e1aa6435730f99d;

fn hash_after(name: &str, seconds: f64, bus: Option<BusSettings>) -> u64 {
    let model = RobotModel::thesis();
    let spec = SCENARIOS.iter().find(|s| s.name == name).unwrap();
    let settings = LoopSettings {
        bus,
        ..Default::default()
    };
    let mut run = ClosedLoop::new(&model, spec, &settings).unwrap();
    run.run(seconds, &mut |_| {});
    state_hash(run.state())
}

#[test]
fn every_chapter_9_scenario_keeps_its_state_hash_direct_and_through_frames() {
    assert_eq!(PINNED.len(), SCENARIOS.len());
    let got: Vec<(String, u64, u64)> = in_halves(&PINNED, |(name, _, _)| {
        let direct = hash_after(name, 30.0, None);
        let frames = hash_after(name, 30.0, Some(BusSettings::default()));
        (name.to_string(), direct, frames)
    });
    for (name, direct, frames) in &got {
        println!("    (\"{name}\", 0x{direct:016x}, 0x{frames:016x}),");
    }
    for ((name, direct, frames), (pinned_name, d, f)) in got.iter().zip(PINNED) {
        assert_eq!(name, pinned_name);
        assert_eq!(*direct, d, "{name}: the direct run's state hash changed");
        assert_eq!(
            *frames, f,
            "{name}: the frame-routed run's state hash changed"
        );
    }
}

/// The filter's covariance through its n + 1 sigma points (`affine-points`, the default until
/// stop 35) still gives the ideal run of before, to the bit: only the prediction's path changed.
#[test]
fn the_sigma_point_prediction_keeps_the_ideal_runs_hash_of_before_the_structured_map() {
    use aaubot_core::estimator::robot::Prediction;
    let model = RobotModel::thesis();
    let spec = SCENARIOS.iter().find(|s| s.name == "ideal").unwrap();
    let mut settings = LoopSettings::default();
    settings.control.filter.prediction = Prediction::AffinePoints;
    let mut run = ClosedLoop::new(&model, spec, &settings).unwrap();
    run.run(30.0, &mut |_| {});
    assert_eq!(state_hash(run.state()), 0xce34_4e19_ca14_f4e8);
}

/// The `walk` replay is the plan sampled at the scene times: its hash pins the gait (Table
/// 7.3's keyframes, splines and IK) as the viewer replays it.
pub fn walk_hash(model: &RobotModel, gait: &GaitParams) -> u64 {
    let plan = GaitPlan::new(model, gait).unwrap();
    let mut kin = KinematicsData::default();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let samples = (plan.cycle_s() * 10.0).round() as usize;
    for k in 0..=samples {
        let t = k as f64 / 10.0;
        let _ = plan.sample(t, -1e9, &mut kin);
        for p in kin.link_com.iter().chain(kin.joint_origin.iter()) {
            for v in p.to_array() {
                for b in v.to_bits().to_le_bytes() {
                    h ^= u64::from(b);
                    h = h.wrapping_mul(0x0100_0000_01b3);
                }
            }
        }
    }
    h
}

#[test]
fn the_walk_replay_keeps_its_hash() {
    let got = walk_hash(&RobotModel::thesis(), &GaitParams::default());
    println!("walk 0x{got:016x}");
    assert_eq!(got, PINNED_WALK, "the walk replay changed");
}
