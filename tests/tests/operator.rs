//! The operator program of Section 4.4 through the typed command API: the start-up in order,
//! commands in the wrong stage refused with what they need, the order to go starting the walk,
//! quick stop, disabled transmissions and a drive fault as the operator sees them.

use aaubot_core::io::canopen::{Cia402State, OperationMode};
use aaubot_core::model::RobotModel;
use aaubot_core::operator::{Command, Operator, Reply, Stage};
use aaubot_core::rig::{BusSettings, emcy};
use aaubot_core::sim::{LoopSettings, scenario};

fn session(bus: BusSettings) -> Operator {
    let settings = LoopSettings {
        bus: Some(bus),
        ..Default::default()
    };
    Operator::new(&RobotModel::thesis(), scenario("ideal").unwrap(), &settings).unwrap()
}

fn ok(op: &mut Operator, c: Command) -> Reply {
    op.command(c).unwrap_or_else(|r| panic!("{c:?}: {r}"))
}

fn ready(op: &mut Operator) {
    ok(op, Command::ResetAllEpos);
    ok(op, Command::SetupMode(OperationMode::Current));
    ok(op, Command::StartMotors);
    ok(op, Command::StartFtsStreaming);
    ok(op, Command::ImuSetup);
}

#[test]
fn the_start_up_in_order_then_go_walks() {
    let mut op = session(BusSettings::default());
    assert_eq!(op.stage(), Stage::PowerOn);
    // Out of order: refused, with what is missing, and nothing changes.
    let r = op.command(Command::StartMotors).unwrap_err();
    assert!(r.needs.contains("setup-mode"), "{r}");
    let r = op.command(Command::GiveOrderToGo).unwrap_err();
    assert!(r.needs.contains("start-motors"), "{r}");
    assert_eq!(op.stage(), Stage::PowerOn);
    ok(&mut op, Command::SetupMode(OperationMode::Current));
    ok(&mut op, Command::StartMotors);
    assert_eq!(op.stage(), Stage::Waiting);
    for d in op.run().frame_io().unwrap().bus.drives() {
        assert_eq!(d.state(), Cia402State::OperationEnabled);
        assert_eq!(d.mode(), OperationMode::Current);
    }
    // The FTS must stream before the walk: the phase estimator needs the foot forces.
    let r = op.command(Command::GiveOrderToGo).unwrap_err();
    assert!(r.needs.contains("FTS"), "{r}");
    ok(&mut op, Command::StartFtsStreaming);
    assert!(
        op.command(Command::StartFtsStreaming).is_err(),
        "already streaming"
    );
    // Waiting: the drives are kept alive, the robot hangs, time does not advance.
    for _ in 0..50 {
        op.tick();
    }
    assert_eq!(op.run().time_s(), 0.0);
    assert!(
        op.run()
            .frame_io()
            .unwrap()
            .bus
            .drives()
            .iter()
            .all(|d| d.state() == Cia402State::OperationEnabled),
        "no time-out while waiting"
    );
    let Reply::FtsStatus {
        streaming,
        packets,
        errors,
    } = ok(&mut op, Command::FtsStatus)
    else {
        panic!()
    };
    assert!(
        streaming && packets.iter().all(|p| *p > 200) && errors.iter().all(|e| *e == 0),
        "{packets:?} {errors:?}"
    );
    let Reply::Measurements(q) = ok(&mut op, Command::RequestMeasurements) else {
        panic!()
    };
    assert_eq!(q.len(), 19);
    ok(&mut op, Command::GiveOrderToGo);
    assert_eq!(op.stage(), Stage::Running);
    for _ in 0..(250 * 4) {
        op.tick();
    }
    let run = op.run();
    assert!((run.time_s() - 4.0).abs() < 1e-9);
    assert!(run.fell().is_none(), "{:?}", run.fell());
    let phases: std::collections::BTreeSet<String> = run
        .telemetry
        .iter()
        .map(|t| format!("{:?}", t.phase))
        .collect();
    assert!(phases.len() >= 2, "the phase changes: {phases:?}");
    // Setting a mode while walking is refused.
    assert!(
        op.command(Command::SetupMode(OperationMode::Velocity))
            .is_err()
    );
}

#[test]
fn position_mode_moves_and_nudges_joints_only_before_the_order() {
    let mut op = session(BusSettings::default());
    assert!(op.command(Command::MoveJointsToZero).is_err(), "motors off");
    ok(&mut op, Command::SetupMode(OperationMode::Position));
    ok(&mut op, Command::StartMotors);
    ok(&mut op, Command::EnableInitialZeroPositioning);
    ok(
        &mut op,
        Command::NudgeJoint {
            joint: 11,
            delta_rad: 0.05,
        },
    );
    let r = op
        .command(Command::NudgeJoint {
            joint: 1,
            delta_rad: 0.05,
        })
        .unwrap_err();
    assert!(r.needs.contains("passive toe"), "{r}");
    // The knee's drives pull towards the nudged target.
    op.tick();
    let io = op.run().frame_io().unwrap();
    let knee: Vec<f64> = io
        .bus
        .drives()
        .iter()
        .filter(|d| d.axis.joint == 10)
        .map(|d| d.current_a())
        .collect();
    assert!(knee.iter().any(|i| i.abs() > 0.1), "{knee:?}");
    // Go in position mode is refused (the walk commands currents), and the zero positioning
    // is required first.
    let r = op.command(Command::GiveOrderToGo).unwrap_err();
    assert!(r.needs.contains("current mode"), "{r}");
    ok(&mut op, Command::MoveJointsToZero);
}

#[test]
fn quick_stop_halts_every_drive_within_one_cycle() {
    let mut op = session(BusSettings::default());
    ready(&mut op);
    ok(&mut op, Command::GiveOrderToGo);
    for _ in 0..500 {
        op.tick();
    }
    ok(&mut op, Command::QuickStopAll);
    assert_eq!(op.stage(), Stage::Stopped);
    for d in op.run().frame_io().unwrap().bus.drives() {
        assert_eq!(
            d.state(),
            Cia402State::QuickStopActive,
            "node {}",
            d.axis.node
        );
    }
    assert!(op.command(Command::GiveOrderToGo).is_err());
}

#[test]
fn disabled_transmissions_time_out_the_drives_and_a_fault_shows_in_the_history() {
    let mut bus = BusSettings::default();
    bus.faults.drive_fault = Some((12, 0.05));
    let mut op = session(bus);
    ready(&mut op);
    for _ in 0..20 {
        op.tick();
    }
    let Reply::ErrorHistory(h) = ok(&mut op, Command::ErrorHistory) else {
        panic!()
    };
    let node12: Vec<_> = h.iter().filter(|(n, _)| *n == 12).collect();
    assert_eq!(node12[0].1, vec![emcy::OVER_CURRENT], "{h:?}");
    assert!(
        h.iter()
            .filter(|(n, _)| *n != 12)
            .all(|(_, c)| c.is_empty()),
        "{h:?}"
    );
    // Go refused with a faulted drive.
    let r = op.command(Command::GiveOrderToGo).unwrap_err();
    assert!(r.needs.contains("faulted"), "{r}");
    ok(&mut op, Command::DisableCanTransmissions);
    for _ in 0..10 {
        op.tick();
    }
    ok(&mut op, Command::EnableCanTransmissions);
    let Reply::ErrorHistory(h) = ok(&mut op, Command::ErrorHistory) else {
        panic!()
    };
    assert!(
        h.iter()
            .filter(|(n, _)| *n != 12)
            .all(|(_, c)| c == &vec![emcy::LIFE_GUARD]),
        "every other drive timed out: {h:?}"
    );
    let Reply::CanErrors(stats) = ok(&mut op, Command::ReadCanErrorCounts) else {
        panic!()
    };
    assert_eq!(stats.len(), 5);
    ok(&mut op, Command::ResetCanErrorCounts);
    // Reset all EPOS clears the faults (the history stays), and the start-up can begin again.
    ok(&mut op, Command::ResetAllEpos);
    assert!(
        op.run()
            .frame_io()
            .unwrap()
            .bus
            .drives()
            .iter()
            .all(|d| d.state() == Cia402State::SwitchOnDisabled)
    );
    ok(&mut op, Command::SetupMode(OperationMode::Current));
    ok(&mut op, Command::StartMotors);
}

#[test]
fn commands_parse_from_their_cli_names_and_bad_ones_are_named() {
    for name in Command::NAMES {
        let words: Vec<&str> = match name {
            "setup-mode" => vec![name, "velocity"],
            "nudge-joint" => vec![name, "11", "0.1"],
            _ => vec![name],
        };
        Command::parse(&words).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    assert!(
        Command::parse(&["setup-mode", "homing"])
            .unwrap_err()
            .contains("homing")
    );
    assert!(Command::parse(&["nudge-joint", "x"]).is_err());
    assert!(Command::parse(&["fly"]).unwrap_err().contains("fly"));
}
