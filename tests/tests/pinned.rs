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

/// (scenario, hash after 30 s direct, hash after 30 s through frames). A run that falls stops
/// at its fall: its hash is the state there. Re-pinned by issue 16 (the UKF's two implicit steps
/// per sample, three more heel contact points, friction per drive), then by the UKF's layout for
/// speed (its covariance sums and Cholesky factors summed in another order; the same filter to
/// rounding, docs/control.md). `independent-joint` re-pinned when Appendix E got its designs per
/// phase and its feedforward (it now walks the cycle instead of falling at 6.7 s).
const PINNED: [(&str, u64, u64); 8] = [
    ("ideal", 0xce344e19ca14f4e8, 0x1919a380a7216687),
    ("mass-to-torso", 0xb4ca0c310b37ec14, 0xb7b85cf154f2ffb8),
    ("mass-to-legs", 0x7044635cb6df8e4b, 0x73ca7d858fcf3e96),
    ("gear-stiff-x10", 0xad4ea4dbbd085394, 0x0a090198dc31cd83),
    ("gear-stiff-div10", 0xb07a0ffbfcbcbfc4, 0xb14e94034a2fa894),
    ("coulomb-plus10", 0x9b723c305ac159a3, 0x00f5a5866a78385c),
    ("coulomb-minus10", 0xeb5aa6043aaa8b8a, 0xd2122ee5267d8252),
    ("independent-joint", 0x85ff9fb88dd4e730, 0x3992f787511c0eaa),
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
    let got: Vec<(String, u64, u64)> = std::thread::scope(|scope| {
        let handles: Vec<_> = PINNED
            .chunks(4)
            .map(|chunk| {
                scope.spawn(move || {
                    chunk
                        .iter()
                        .map(|(name, _, _)| {
                            let direct = hash_after(name, 30.0, None);
                            let frames = hash_after(name, 30.0, Some(BusSettings::default()));
                            (name.to_string(), direct, frames)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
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
