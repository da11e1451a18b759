use super::*;
use crate::host::Host;
use crate::io::canopen::Cia402State;
use crate::model::RobotModel;
use alloc::vec;

fn readings() -> SensorReadings {
    SensorReadings::default()
}

fn started(settings: BusSettings) -> (RobotBus, Host) {
    let model = RobotModel::thesis();
    let mut bus = RobotBus::new(&model, 250.0, settings).unwrap();
    let mut host = Host::new(&model);
    host.power_up(&mut bus, &readings(), &[0.0; NUM_JOINTS]);
    (bus, host)
}

#[test]
fn the_startup_enables_every_drive_and_the_sync_brings_every_txpdo() {
    let (mut bus, mut host) = started(BusSettings::default());
    assert_eq!(bus.drives().len(), 23, "Table B.1: 23 EPOS");
    for d in bus.drives() {
        assert_eq!(
            d.state(),
            Cia402State::OperationEnabled,
            "node {}",
            d.axis.node
        );
    }
    let mut r = readings();
    r.encoder_qc[5] = 12345;
    r.motor_rpm[5] = -77;
    let frames = bus.sync(0.004, &r);
    assert_eq!(frames.len(), 23, "one TxPDO per drive");
    let got = host.read(&frames);
    assert_eq!(got.missing, 0);
    assert_eq!((got.encoder_qc[5], got.motor_rpm[5]), (12345, -77));
}

#[test]
fn current_commands_reach_the_drives_rounded_to_ma() {
    let (mut bus, host) = started(BusSettings::default());
    let r = readings();
    bus.sync(0.004, &r);
    let mut i = [0.0; NUM_JOINTS];
    i[8] = 1.2344;
    i[11] = -0.5;
    let (applied, _) = bus.deliver(&host.current_commands(&i), &r, &[0.0; NUM_JOINTS]);
    assert!((applied[8] - 1.234).abs() < 1e-12, "{}", applied[8]);
    assert_eq!(applied[11], -0.5);
    assert_eq!(applied[0], 0.0, "no drive on joint 1");
}

#[test]
fn a_dual_joints_second_drive_runs_at_zero_current_beside_velocity_mode() {
    let model = RobotModel::thesis();
    let map = EposMap::new(&model);
    let second = map
        .axes()
        .find(|a| a.second_motor)
        .copied()
        .expect("a dual joint");
    let first = map
        .axes()
        .find(|a| a.joint == second.joint && !a.second_motor)
        .copied()
        .unwrap();
    let (mut bus, host) = started(BusSettings::default());
    let r = readings();
    let mut i = [0.0; NUM_JOINTS];
    i[second.joint] = 2.0;
    bus.sync(0.004, &r);
    let (applied, _) = bus.deliver(&host.current_commands(&i), &r, &[0.0; NUM_JOINTS]);
    assert_eq!(
        applied[second.joint], 2.0,
        "current mode: both motors carry 2 A"
    );
    // The first drive to velocity mode by SDO: its partner drops to zero current.
    let sdo = canopen::encode(&CanMessage::Sdo {
        node: first.node,
        request: true,
        sdo: Sdo::Download {
            index: object::MODES_OF_OPERATION,
            sub: 0,
            size: 1,
            value: OperationMode::Velocity.code() as u8 as u32,
        },
    })
    .unwrap();
    let mut frames = vec![sdo];
    frames.extend(host.current_commands(&i));
    bus.sync(0.008, &r);
    let (applied, answers) = bus.deliver(&frames, &r, &[0.0; NUM_JOINTS]);
    assert_eq!(answers.len(), 1, "the SDO is acknowledged");
    assert_eq!(
        bus.drive(first.node).unwrap().mode(),
        OperationMode::Velocity
    );
    assert_eq!(bus.drive(second.node).unwrap().current_a(), 0.0);
    // The first drive holds zero speed (motor at rest: ~0 A); the average is not 2 A.
    assert!(
        applied[second.joint].abs() < 1e-9,
        "{}",
        applied[second.joint]
    );
}

#[test]
fn quick_stop_halts_every_drive_within_one_cycle() {
    let (mut bus, host) = started(BusSettings::default());
    let mut r = readings();
    r.motor_rpm = [600; NUM_JOINTS];
    let mut i = [1.0; NUM_JOINTS];
    i[0] = 0.0;
    bus.sync(0.004, &r);
    bus.deliver(&host.current_commands(&i), &r, &[0.0; NUM_JOINTS]);
    let qs = canopen::encode(&CanMessage::Controlword(canopen::controlword::QUICK_STOP)).unwrap();
    let mut frames = vec![qs];
    frames.extend(host.current_commands(&i));
    bus.sync(0.008, &r);
    let (applied, _) = bus.deliver(&frames, &r, &[0.0; NUM_JOINTS]);
    for d in bus.drives() {
        assert_eq!(
            d.state(),
            Cia402State::QuickStopActive,
            "node {}",
            d.axis.node
        );
        assert!(
            d.current_a() < 0.0,
            "node {} brakes: {}",
            d.axis.node,
            d.current_a()
        );
    }
    assert!(applied.iter().all(|i| *i <= 0.0));
}

#[test]
fn without_transmissions_the_drives_time_out_and_say_so() {
    let s = BusSettings::default();
    let (mut bus, mut host) = started(s);
    let r = readings();
    bus.set_transmissions(false);
    let mut emcy = Vec::new();
    for k in 0..=s.drive.timeout_cycles + 1 {
        let frames = bus.sync(0.004 * f64::from(k + 2), &r);
        emcy.extend(host.read(&frames).emcy.clone());
        bus.deliver(
            &host.current_commands(&[0.1; NUM_JOINTS]),
            &r,
            &[0.0; NUM_JOINTS],
        );
    }
    let frames = bus.sync(1.0, &r);
    emcy.extend(host.read(&frames).emcy.clone());
    for d in bus.drives() {
        assert_eq!(d.state(), Cia402State::Fault, "node {}", d.axis.node);
        assert_eq!(d.error_history(), &[emcy::LIFE_GUARD]);
    }
    assert_eq!(emcy.len(), 23, "every drive sent its EMCY: {emcy:?}");
    assert!(emcy.iter().all(|(_, c)| *c == emcy::LIFE_GUARD));
}

#[test]
fn a_joint_past_its_limit_faults_its_drive_and_an_injected_fault_shows_in_the_history() {
    let model = RobotModel::thesis();
    let mut s = BusSettings::default();
    s.faults.drive_fault = Some((9, 0.01));
    let (mut bus, mut host) = started(s);
    let r = readings();
    let mut q = [0.0; NUM_JOINTS];
    let j = bus.drive(4).unwrap().axis.joint;
    q[j] = model.params().joints[j].upper_rad + 0.01;
    bus.sync(0.004, &r);
    bus.deliver(&host.current_commands(&[0.0; NUM_JOINTS]), &r, &q);
    assert_eq!(
        bus.drive(4).unwrap().error_history(),
        &[emcy::POSITIVE_LIMIT]
    );
    let frames = bus.sync(0.012, &r);
    let got = host.read(&frames).emcy.clone();
    assert!(got.contains(&(4, emcy::POSITIVE_LIMIT)), "{got:?}");
    assert!(got.contains(&(9, emcy::OVER_CURRENT)), "{got:?}");
    // The error history over SDO, as the operator program reads it.
    let ask = canopen::encode(&CanMessage::Sdo {
        node: 9,
        request: true,
        sdo: Sdo::Upload {
            index: object::ERROR_HISTORY,
            sub: 1,
        },
    })
    .unwrap();
    let (_, answers) = bus.deliver(&[ask], &r, &q);
    let answer = canopen::decode(&answers[0]).unwrap();
    assert!(
        matches!(answer, CanMessage::Sdo { node: 9, sdo: Sdo::UploadResponse { value, .. }, .. } if value == u32::from(emcy::OVER_CURRENT)),
        "{answer:?}"
    );
}

#[test]
fn the_load_matches_the_busload_model_and_faults_are_seeded() {
    use crate::io::busload::{CycleMode, cycle_load};
    let (mut bus, host) = started(BusSettings::default());
    let r = readings();
    bus.sync(0.004, &r);
    bus.deliver(
        &host.current_commands(&[0.5; NUM_JOINTS]),
        &r,
        &[0.0; NUM_JOINTS],
    );
    let model = cycle_load(CycleMode::Single(CommandKind::Current), 1, 250.0);
    for (s, m) in bus.stats().iter().zip(&model) {
        // Our cycle sends the same SYNC, RxPDOs and TxPDOs: the worst-case bits agree.
        assert_eq!(s.cycle_bits, m.bits, "bus {}", s.bus);
    }
    let run = |seed: u64| {
        let s = BusSettings {
            faults: FaultSettings {
                seed,
                frame_loss: 0.01,
                corruption: 0.01,
                drive_fault: None,
            },
            ..Default::default()
        };
        let (mut bus, mut host) = started(s);
        let mut missing = 0;
        for k in 0..250 {
            let frames = bus.sync(0.004 * f64::from(k), &r);
            missing += host.read(&frames).missing;
            bus.deliver(
                &host.current_commands(&[0.0; NUM_JOINTS]),
                &r,
                &[0.0; NUM_JOINTS],
            );
        }
        let lost: u64 = bus.stats().iter().map(|s| s.lost_frames).sum();
        let crc: u64 = bus.stats().iter().map(|s| s.crc_errors).sum();
        (lost, crc, missing)
    };
    let a = run(7);
    assert_eq!(a, run(7), "the same seed, the same faults");
    assert_ne!(a, run(8));
    assert!(a.0 > 0 && a.1 > 0 && a.2 > 0, "{a:?}");
}
