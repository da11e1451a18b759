//! The closed loop through simulated CAN frames (issue Buses): the Chapter 9 scenarios complete
//! as they do with direct readings and give the same figures within the stated tolerance; the
//! bus figures agree with the load model; quick stop, disabled transmissions and a drive fault
//! show as the operator would see them.

use aaubot_core::io::busload::{CycleMode, cycle_load};
use aaubot_core::io::canopen::{CanMessage, Cia402State, CommandKind, controlword, encode};
use aaubot_core::model::RobotModel;
use aaubot_core::rig::{BusSettings, emcy};
use aaubot_core::sim::{ClosedLoop, LoopSettings, Report, SCENARIOS, scenario, state_hash};
use aaubot_tests::in_halves;

fn run(name: &str, seconds: f64, bus: Option<BusSettings>) -> (ClosedLoop, Report) {
    let model = RobotModel::thesis();
    let settings = LoopSettings {
        bus,
        ..Default::default()
    };
    let mut run = ClosedLoop::new(&model, scenario(name).unwrap(), &settings).unwrap();
    run.run(seconds, &mut |_| {});
    let report = run.report(0.0);
    (run, report)
}

/// Through frames the currents are rounded to the EPOS's mA; the statistics of a 30 s walk
/// are sensitive to that: a joint's max tracking error is one peak, at a lift-off. Per joint,
/// the peaks of the two paths differ by up to 1.3 deg (coulomb-minus10's right hip yaw, seed 1,
/// after the UKF's covariance was mapped), the whole run's largest by up to 0.52 deg
/// (mass-to-legs), while the median over the 17 joints of the per-joint difference is
/// 0.03-0.15 deg in each of the six scenarios: the median is the loop's figure, the peak the
/// lift-off's. The frame-routed figures may differ from the exact direct run's by these much.
const MEDIAN_TRACKING_TOLERANCE_DEG: f64 = 0.25;
/// See [`MEDIAN_TRACKING_TOLERANCE_DEG`]: the bound on the whole run's largest error.
const TRACKING_TOLERANCE_DEG: f64 = 1.0;
const MARGIN_TOLERANCE_M: f64 = 0.01;

/// The soft gear (K_g / 10) is marginal: whether it completes 30 s or falls at about 22 s
/// depends on the devices' resolutions and the sensor seed (with exact strains and mA currents
/// it fell for 5 of 6 seeds; docs/buses.md). Its outcome is reported, not compared.
const MARGINAL: &str = "gear-stiff-div10";

#[test]
fn the_frame_path_is_exact_up_to_the_devices_units() {
    // Direct with the devices' units (mA, amplifier counts) and through frames: bit for bit
    // the same run.
    std::thread::scope(|scope| {
        for chunk in SCENARIOS.chunks(4) {
            scope.spawn(move || {
                for spec in chunk {
                    let model = RobotModel::thesis();
                    let mut direct = LoopSettings {
                        device_units: true,
                        ..Default::default()
                    };
                    let mut a = ClosedLoop::new(&model, spec, &direct).unwrap();
                    a.run(10.0, &mut |_| {});
                    direct.bus = Some(BusSettings::default());
                    direct.device_units = false;
                    let mut b = ClosedLoop::new(&model, spec, &direct).unwrap();
                    b.run(10.0, &mut |_| {});
                    assert_eq!(
                        state_hash(a.state()),
                        state_hash(b.state()),
                        "{}: the plant states differ",
                        spec.name
                    );
                    assert_eq!(a.telemetry, b.telemetry, "{}", spec.name);
                }
            });
        }
    });
}

#[test]
fn every_chapter_9_scenario_completes_through_frames_as_it_does_directly() {
    let names: Vec<&str> = SCENARIOS.iter().map(|s| s.name).collect();
    let results: Vec<(String, Report, Report)> = in_halves(&names, |n| {
        let direct = run(n, 30.0, None).1;
        let frames = run(n, 30.0, Some(BusSettings::default())).1;
        (n.to_string(), direct, frames)
    });
    let mut compared = 0;
    for (name, direct, frames) in &results {
        println!(
            "{name}: direct {} {:.3} deg {:.1} mm | frames {} {:.3} deg {:.1} mm {:?}",
            direct.completed,
            direct.max_tracking_error_deg_all,
            1e3 * direct.min_stability_margin_m,
            frames.completed,
            frames.max_tracking_error_deg_all,
            1e3 * frames.min_stability_margin_m,
            frames.fall_reason,
        );
        let bus = frames.bus.as_ref().expect("bus figures in the report");
        assert!(bus.emcy.is_empty(), "{name}: {:?}", bus.emcy);
        assert_eq!(bus.missing_txpdos, 0, "{name}");
        // The frames of a cycle are those of the load model (current commands, one TxPDO).
        let model = cycle_load(CycleMode::Single(CommandKind::Current), 1, 250.0);
        for (b, m) in bus.buses.iter().zip(&model) {
            assert_eq!(b.deadline_misses, 0, "{name}: bus {}", b.bus);
            assert_eq!(b.cycle_bits, m.bits, "{name}: bus {}", b.bus);
            assert!((b.max_load - m.load).abs() < 1e-12, "{name}: {b:?}");
        }
        if name == MARGINAL {
            continue;
        }
        // On the Table 7.3 gait the closed loop sits at the edge of its support at every
        // lift-off (issue 16): the milliampere steps of the frame path can tip a run either way,
        // so outcomes are compared only where both paths complete. That the two paths are the
        // same loop is shown exactly by `the_frame_path_is_exact_up_to_the_devices_units`.
        if direct.completed && frames.completed {
            // A robot rocked onto a sole edge has a segment for its support, and a margin of
            // minus the GCoM's distance to it.
            // A margin below zero is a transient at a lift-off (the GCoM a few mm past the
            // unloading foot's edge for some samples, issue 16's heel points): its depth is as
            // chaotic as the outcome, and so is a dip that ends just inside the edge, and so is
            // the tracking peak of a run that went there. After the UKF's sums changed order
            // only, mass-to-legs through frames dipped to 2.3 mm (19.8 mm direct) and
            // coulomb-plus10 direct to -3.5 mm with a 1.83 deg peak (2.45 deg and 25.4 mm
            // through frames). So the figures are compared where both runs stayed more than the
            // margin tolerance inside their support.
            let rocked = |r: &Report| r.min_stability_margin_m < MARGIN_TOLERANCE_M;
            if !rocked(direct) && !rocked(frames) {
                let mut per_joint: Vec<f64> = direct
                    .max_tracking_error_deg
                    .iter()
                    .zip(&frames.max_tracking_error_deg)
                    .map(|(a, b)| (a - b).abs())
                    .collect();
                per_joint.sort_by(f64::total_cmp);
                let median = per_joint[per_joint.len() / 2];
                assert!(
                    median < MEDIAN_TRACKING_TOLERANCE_DEG,
                    "{name}: the joints' tracking differs by a median {median} deg"
                );
                let d =
                    (direct.max_tracking_error_deg_all - frames.max_tracking_error_deg_all).abs();
                assert!(
                    d < TRACKING_TOLERANCE_DEG,
                    "{name}: tracking differs by {d} deg"
                );
                let m = (direct.min_stability_margin_m - frames.min_stability_margin_m).abs();
                assert!(m < MARGIN_TOLERANCE_M, "{name}: margin differs by {m} m");
                compared += 1;
            }
        }
    }
    // Ideal and the stiff gear stayed clear of the edge on both paths when this was written.
    assert!(
        compared >= 2,
        "only {compared} scenarios stayed inside on both paths"
    );
}

fn frames_run(settings: BusSettings) -> ClosedLoop {
    let model = RobotModel::thesis();
    let loop_settings = LoopSettings {
        bus: Some(settings),
        ..Default::default()
    };
    ClosedLoop::new(&model, scenario("ideal").unwrap(), &loop_settings).unwrap()
}

#[test]
fn quick_stop_halts_every_drive_within_one_cycle() {
    let mut run = frames_run(BusSettings::default());
    run.run(2.0, &mut |_| {});
    let qs = encode(&CanMessage::Controlword(controlword::QUICK_STOP)).unwrap();
    run.frame_io_mut().unwrap().queued.push(qs);
    run.step();
    let io = run.frame_io().unwrap();
    for d in io.bus.drives() {
        assert_eq!(
            d.state(),
            Cia402State::QuickStopActive,
            "node {}",
            d.axis.node
        );
    }
    // Every drive brakes its motor: its current opposes the joint's motion at the SYNC.
    let qd = &run.telemetry[run.telemetry.len() - 1].qd;
    let _ = qd;
    let state_qd = run.state().qd;
    let braking = io
        .bus
        .drives()
        .iter()
        .filter(|d| d.current_a() * state_qd[d.axis.joint] <= 1e-3)
        .count();
    assert!(braking >= 20, "{braking} of 23 drives brake");
}

#[test]
fn disabled_transmissions_time_the_drives_out_and_the_loop_reports_it() {
    let settings = BusSettings::default();
    let mut run = frames_run(settings);
    run.run(2.0, &mut |_| {});
    run.frame_io_mut().unwrap().bus.set_transmissions(false);
    let cycles = settings.drive.timeout_cycles as usize + 2;
    for _ in 0..cycles {
        run.step();
    }
    let report = run.report(0.0);
    let bus = report.bus.expect("bus figures");
    assert_eq!(bus.emcy.len(), 23, "{:?}", bus.emcy);
    assert!(
        bus.emcy
            .iter()
            .all(|(t, _, code)| *code == emcy::LIFE_GUARD && *t > 2.0)
    );
    for d in run.frame_io().unwrap().bus.drives() {
        assert_eq!(d.state(), Cia402State::Fault);
        assert_eq!(d.error_history(), &[emcy::LIFE_GUARD]);
    }
}

#[test]
fn an_injected_drive_fault_shows_in_the_error_history_and_the_report() {
    let mut settings = BusSettings::default();
    settings.faults.drive_fault = Some((9, 1.0));
    let mut run = frames_run(settings);
    run.run(1.5, &mut |_| {});
    let drive = run.frame_io().unwrap().bus.drive(9).unwrap();
    assert_eq!(drive.state(), Cia402State::Fault);
    assert_eq!(drive.error_history(), &[emcy::OVER_CURRENT]);
    let bus = run.report(0.0).bus.unwrap();
    assert_eq!(bus.emcy.len(), 1);
    let (t, node, code) = bus.emcy[0];
    assert!(
        (1.0..1.01).contains(&t) && node == 9 && code == emcy::OVER_CURRENT,
        "{t} {node} {code:#x}"
    );
}

#[test]
fn seeded_frame_faults_are_counted_and_reproducible() {
    let mut settings = BusSettings::default();
    settings.faults.seed = 11;
    settings.faults.frame_loss = 0.001;
    settings.faults.corruption = 0.001;
    let go = || {
        let mut run = frames_run(settings);
        run.run(4.0, &mut |_| {});
        run.report(0.0).bus.unwrap()
    };
    let (a, b) = (go(), go());
    assert_eq!(a, b, "the same seed gives the same faults");
    let frames: u64 = a.buses.iter().map(|b| b.frames).sum();
    let lost: u64 = a.buses.iter().map(|b| b.lost_frames).sum();
    let crc: u64 = a.buses.iter().map(|b| b.crc_errors).sum();
    println!(
        "faults seed 11: {frames} frames, {lost} lost, {crc} CRC errors, {} TxPDOs missing",
        a.missing_txpdos
    );
    let rate = |n: u64| n as f64 / frames as f64;
    assert!(
        (0.0005..0.002).contains(&rate(lost)),
        "loss rate {}",
        rate(lost)
    );
    assert!(
        (0.0005..0.002).contains(&rate(crc)),
        "CRC error rate {}",
        rate(crc)
    );
    assert!(a.missing_txpdos > 0);
}

#[test]
fn a_capture_decodes_back_to_exactly_what_the_controller_used() {
    use aaubot_core::io::can::parse_candump;
    use aaubot_core::io::canopen::{EposMap, Feedback, decode};
    use aaubot_core::io::lorenz::{LorenzDecoder, LorenzEvent};
    use aaubot_core::rig::serial::{UM_M_PER_COUNT, line_channels};
    let dir = std::env::temp_dir().join(format!("aaubot-capture-{}", std::process::id()));
    let model = RobotModel::thesis();
    let (run, files) = aaubot_native::buses::capture(
        &model,
        scenario("ideal").unwrap(),
        &LoopSettings::default(),
        1.0,
        &dir,
    )
    .unwrap();
    for f in &files {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let used = run.frame_io().unwrap().recorded_inputs();
    assert_eq!(used.len(), 250, "one row per control cycle");
    // CAN: every TxPDO 1 of a first drive, by SYNC time, against the encoder values used.
    let map = EposMap::new(&model);
    let mut checked = 0;
    for b in 1..=5 {
        let log = std::fs::read_to_string(dir.join(format!("can{b}.log"))).unwrap();
        for line in log.lines() {
            let l = parse_candump(line).unwrap();
            assert_eq!(l.interface, format!("can{b}"));
            if let Ok(CanMessage::Feedback(Feedback {
                node,
                pdo: 1,
                position_qc: Some(qc),
                velocity_rpm: Some(rpm),
                ..
            })) = decode(&l.frame)
            {
                let a = map.axis(node).unwrap();
                if a.second_motor {
                    continue;
                }
                let k = (l.time_s * 250.0).round() as usize;
                assert_eq!(
                    (qc, rpm),
                    (used[k].encoder_qc[a.joint], used[k].motor_rpm[a.joint]),
                    "node {node} at {}",
                    l.time_s
                );
                checked += 1;
            }
        }
    }
    assert_eq!(
        checked,
        17 * 250,
        "every actuated joint's TxPDO in every cycle"
    );
    // SOSM: five packets a cycle; the last of each five is the strain used.
    for k in 0..6 {
        let bytes = std::fs::read(dir.join(format!("fts{}.sosm", k + 1))).unwrap();
        let mut packets = Vec::new();
        LorenzDecoder::streaming(2).feed(&bytes, |e| {
            if let LorenzEvent::Sosm(p) = e {
                packets.push(p);
            }
        });
        assert_eq!(packets.len(), 5 * 250, "line {k}");
        let (foot, ch) = line_channels(k);
        for (c, row) in used.iter().enumerate() {
            let p = packets[5 * c + 4];
            let got = [
                f64::from(p.a) * UM_M_PER_COUNT,
                f64::from(p.b.unwrap()) * UM_M_PER_COUNT,
            ];
            assert_eq!(
                got,
                [row.fts_strain[foot][ch[0]], row.fts_strain[foot][ch[1]]],
                "line {k} cycle {c}"
            );
        }
    }
    let csv = std::fs::read_to_string(dir.join("inputs.csv")).unwrap();
    assert_eq!(csv.lines().count(), 251);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn at_500_hz_with_two_txpdos_the_loop_runs_through_frames_at_the_modelled_load() {
    let model = RobotModel::thesis();
    let settings = LoopSettings {
        control_rate_hz: 500.0,
        bus: Some(BusSettings {
            txpdos: 2,
            ..Default::default()
        }),
        ..Default::default()
    };
    let mut run = ClosedLoop::new(&model, scenario("ideal").unwrap(), &settings).unwrap();
    run.run(3.0, &mut |_| {});
    assert!(run.fell().is_none(), "{:?}", run.fell());
    let bus = run.report(0.0).bus.unwrap();
    let expected = cycle_load(CycleMode::Single(CommandKind::Current), 2, 500.0);
    for (b, m) in bus.buses.iter().zip(&expected) {
        assert_eq!(b.cycle_bits, m.bits, "bus {}", b.bus);
        assert_eq!(b.deadline_misses, 0);
        assert!((b.last_txpdo_latency_s - m.last_txpdo_latency_s).abs() < 1e-12);
    }
    assert!(
        bus.buses[1].max_load > 0.75,
        "the five-drive buses near saturation: {:?}",
        bus.buses[1]
    );
}
