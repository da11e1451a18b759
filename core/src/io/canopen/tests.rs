use super::*;
use crate::test_rng::Lcg;
use embedded_can::Frame;

fn f(id: u16, hex: &str) -> CanFrame {
    let bytes: alloc::vec::Vec<u8> = hex
        .split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect();
    CanFrame::data_frame(id, &bytes).unwrap()
}

fn round_trip(msg: CanMessage) -> CanFrame {
    let fr = encode(&msg).unwrap();
    assert_eq!(decode(&fr).unwrap(), msg, "{fr:?}");
    fr
}

#[test]
fn sdo_reference_vectors_of_protocols_md() {
    // PROTOCOLS.md 2.4, node 5.
    let w = |index, size, value| CanMessage::Sdo {
        node: 5,
        request: true,
        sdo: Sdo::Download {
            index,
            sub: 0,
            size,
            value,
        },
    };
    assert_eq!(
        round_trip(w(0x6040, 2, 0x000F)),
        f(0x605, "2B 40 60 00 0F 00 00 00")
    );
    assert_eq!(
        round_trip(w(0x6060, 1, 0xFD)),
        f(0x605, "2F 60 60 00 FD 00 00 00")
    );
    assert_eq!(
        round_trip(w(0x206B, 4, (-1000i32) as u32)),
        f(0x605, "23 6B 20 00 18 FC FF FF")
    );
    assert_eq!(
        round_trip(w(0x2030, 2, 1500)),
        f(0x605, "2B 30 20 00 DC 05 00 00")
    );
    let ack = CanMessage::Sdo {
        node: 5,
        request: false,
        sdo: Sdo::DownloadAck {
            index: 0x6040,
            sub: 0,
        },
    };
    assert_eq!(round_trip(ack), f(0x585, "60 40 60 00 00 00 00 00"));
    let read = CanMessage::Sdo {
        node: 5,
        request: true,
        sdo: Sdo::Upload {
            index: 0x6064,
            sub: 0,
        },
    };
    assert_eq!(round_trip(read), f(0x605, "40 64 60 00 00 00 00 00"));
    let resp = |index, size, value| CanMessage::Sdo {
        node: 5,
        request: false,
        sdo: Sdo::UploadResponse {
            index,
            sub: 0,
            size,
            value,
        },
    };
    assert_eq!(
        round_trip(resp(0x6064, 4, 123456)),
        f(0x585, "43 64 60 00 40 E2 01 00")
    );
    assert_eq!(
        round_trip(resp(0x6041, 2, 0x0237)),
        f(0x585, "4B 41 60 00 37 02 00 00")
    );
    assert_eq!(
        round_trip(resp(0x6061, 1, 0xFF)),
        f(0x585, "4F 61 60 00 FF 00 00 00")
    );
    let abort = CanMessage::Sdo {
        node: 5,
        request: false,
        sdo: Sdo::Abort {
            index: 0x1234,
            sub: 0,
            code: 0x0602_0000,
        },
    };
    assert_eq!(round_trip(abort), f(0x585, "80 34 12 00 00 00 02 06"));
    assert_eq!(abort_name(0x0602_0000), "object does not exist");
    // 3 bytes: computed command 0x27.
    assert_eq!(encode(&w(0x2000, 3, 0x010203)).unwrap().data()[0], 0x27);
    // A response's unused bytes are masked off by its size.
    assert_eq!(
        decode(&f(0x585, "4F 61 60 00 FF AA BB CC")).unwrap(),
        resp(0x6061, 1, 0xFF)
    );
    assert_eq!(
        decode(&f(0x585, "C0 00 00 00 00 00 00 00")),
        Err(CanError::SdoCommand(0xC0))
    );
}

#[test]
fn nmt_sync_emcy_heartbeat_controlword() {
    assert_eq!(
        round_trip(CanMessage::Nmt {
            command: nmt::START,
            node: 0
        }),
        f(0x000, "01 00")
    );
    assert_eq!(
        round_trip(CanMessage::Nmt {
            command: nmt::START,
            node: 5
        }),
        f(0x000, "01 05")
    );
    assert_eq!(
        round_trip(CanMessage::Nmt {
            command: nmt::RESET_NODE,
            node: 0
        }),
        f(0x000, "81 00")
    );
    assert_eq!(round_trip(CanMessage::Sync).data().len(), 0);
    let emcy = CanMessage::Emcy {
        node: 5,
        code: 0x2310,
        register: 0x02,
        vendor: [0; 5],
    };
    assert_eq!(round_trip(emcy), f(0x085, "10 23 02 00 00 00 00 00"));
    assert_eq!(emcy_name(0x2310), "over current");
    assert_eq!(
        round_trip(CanMessage::Controlword(controlword::ENABLE_OPERATION)),
        f(0x501, "0F 00")
    );
    assert_eq!(
        round_trip(CanMessage::Heartbeat {
            node: 7,
            state: 0x05
        }),
        f(0x707, "05")
    );
}

#[test]
fn pdo_layouts_of_protocols_md_2_10() {
    let cmd = |kind, cob_id, raw: &[i32]| {
        let nodes = command_pdos(kind).find(|(c, _)| *c == cob_id).unwrap().1;
        let mut c = Command {
            kind,
            cob_id,
            count: raw.len() as u8,
            nodes: [0; 4],
            raw: [0; 4],
        };
        c.nodes[..nodes.len()].copy_from_slice(nodes);
        c.raw[..raw.len()].copy_from_slice(raw);
        CanMessage::Command(c)
    };
    assert_eq!(
        round_trip(cmd(CommandKind::Velocity, 0x202, &[1000, -1000])),
        f(0x202, "E8 03 00 00 18 FC FF FF")
    );
    assert_eq!(
        round_trip(cmd(CommandKind::Velocity, 0x204, &[-1])),
        f(0x204, "FF FF FF FF")
    );
    assert_eq!(
        round_trip(cmd(CommandKind::Position, 0x302, &[2048, -76800])),
        f(0x302, "00 08 00 00 00 D4 FE FF")
    );
    assert_eq!(
        round_trip(cmd(CommandKind::Current, 0x402, &[500, -500, 514])),
        f(0x402, "F4 01 0C FE 02 02")
    );
    assert_eq!(
        round_trip(cmd(CommandKind::Current, 0x405, &[1, -2, 3, -4])),
        f(0x405, "01 00 FE FF 03 00 FC FF")
    );
    let fb = |pdo, v: Option<i32>, p: Option<i32>, i: Option<i16>, a: Option<i16>| {
        CanMessage::Feedback(Feedback {
            node: 5,
            pdo,
            velocity_rpm: v,
            position_qc: p,
            current_ma: i,
            analog_mv: a,
        })
    };
    assert_eq!(
        round_trip(fb(1, Some(-1500), Some(159232), None, None)),
        f(0x185, "24 FA FF FF 00 6E 02 00")
    );
    assert_eq!(
        round_trip(fb(2, Some(250), None, Some(-731), Some(2480))),
        f(0x285, "FA 00 00 00 25 FD B0 09")
    );
    assert_eq!(
        round_trip(fb(3, None, Some(-2048), Some(12000), Some(5000))),
        f(0x385, "00 F8 FF FF E0 2E 88 13")
    );
    // Table 4.5's 0x40B holds three currents in six bytes (A-E12).
    assert_eq!(
        command_pdos(CommandKind::Current)
            .find(|(c, _)| *c == 0x40B)
            .unwrap()
            .1,
        &[11, 12, 13]
    );
    // Wrong lengths are typed errors.
    assert_eq!(
        decode(&f(0x202, "00 00 00 00")),
        Err(CanError::Length {
            cob_id: 0x202,
            expected: 8,
            got: 4
        })
    );
    assert_eq!(
        decode(&f(0x185, "00")),
        Err(CanError::Length {
            cob_id: 0x185,
            expected: 8,
            got: 1
        })
    );
    assert_eq!(
        decode(&f(0x203, "00 00 00 00")),
        Err(CanError::UnknownId(0x203))
    );
    assert_eq!(decode(&f(0x7FF, "")), Err(CanError::UnknownId(0x7FF)));
}

#[test]
fn every_epos_has_a_command_slot_on_its_bus() {
    let m = RobotModel::thesis();
    let map = EposMap::new(&m);
    assert_eq!(map.axes().count(), 23);
    for a in map.axes().filter(|a| !a.second_motor) {
        for kind in [
            CommandKind::Velocity,
            CommandKind::Position,
            CommandKind::Current,
        ] {
            assert!(
                command_slot(kind, a.node).is_some(),
                "node {} {kind:?}",
                a.node
            );
        }
    }
    assert!(map.axis(23).unwrap().second_motor && map.axis(23).unwrap().joint == 2);
}

#[test]
fn si_conversions() {
    let m = RobotModel::thesis();
    let map = EposMap::new(&m);
    // Ankle pitch, G = 311: 1 rad = 311 * 2048 / 2 pi = 101 370.2 qc (PROTOCOLS.md 2.9: "about
    // 101 371").
    let ankle = *map.axis(3).unwrap();
    assert_eq!(map.position_qc(&ankle, 1.0), 101_370);
    assert!((map.joint_angle_rad(&ankle, 101_370) - 1.0).abs() < 1e-5);
    // 1 rad/s at G = 311 is 2969.8 rpm.
    assert_eq!(map.velocity_rpm(&ankle, 1.0), 2970);
    // Dual motor: 3 A on the joint is 1.5 A per motor.
    assert_eq!(map.current_ma(&ankle, 3.0), 1500);
    let hip_pitch = *map.axis(5).unwrap();
    assert_eq!(map.current_ma(&hip_pitch, 3.0), 3000);
    // Saturation instead of wrap-around or panic.
    assert_eq!(map.position_qc(&ankle, 1e12), i32::MAX);
    assert_eq!(map.current_ma(&ankle, f64::NAN), 0);
    assert_eq!(map.current_ma(&ankle, -1e9), i16::MIN);
}

#[test]
fn cia402_states_and_modes() {
    for s in [
        Cia402State::NotReadyToSwitchOn,
        Cia402State::SwitchOnDisabled,
        Cia402State::ReadyToSwitchOn,
        Cia402State::SwitchedOn,
        Cia402State::OperationEnabled,
        Cia402State::QuickStopActive,
        Cia402State::FaultReactionActive,
        Cia402State::Fault,
    ] {
        assert_eq!(Cia402State::from_statusword(s.statusword()), Some(s));
        // Other bits (voltage enabled, remote, target reached) do not change the state.
        assert_eq!(
            Cia402State::from_statusword(s.statusword() | 0x0610),
            Some(s)
        );
    }
    assert_eq!(
        Cia402State::from_statusword(0x0237),
        Some(Cia402State::OperationEnabled)
    );
    assert_eq!(OperationMode::from_code(-3), Some(OperationMode::Current));
    assert_eq!(OperationMode::Position.code(), -1);
    assert_eq!(OperationMode::from_code(42), None);
}

#[test]
fn property_round_trips_over_random_values() {
    let mut rng = Lcg(77);
    let mut r32 = || (rng.next_f64() * 4294967296.0) as u32;
    for _ in 0..20_000 {
        let v = r32();
        let node = (v % 127 + 1) as u8;
        let (a, b) = (r32() as i32, r32() as i32);
        let msgs = [
            CanMessage::Feedback(Feedback {
                node,
                pdo: 1,
                velocity_rpm: Some(a),
                position_qc: Some(b),
                current_ma: None,
                analog_mv: None,
            }),
            CanMessage::Feedback(Feedback {
                node,
                pdo: 2,
                velocity_rpm: Some(a),
                position_qc: None,
                current_ma: Some(b as i16),
                analog_mv: Some((b >> 16) as i16),
            }),
            CanMessage::Feedback(Feedback {
                node,
                pdo: 3,
                velocity_rpm: None,
                position_qc: Some(a),
                current_ma: Some(b as i16),
                analog_mv: Some((b >> 16) as i16),
            }),
            CanMessage::Sdo {
                node,
                request: true,
                sdo: Sdo::Download {
                    index: v as u16,
                    sub: (v >> 16) as u8,
                    size: 4,
                    value: a as u32,
                },
            },
            CanMessage::Sdo {
                node,
                request: false,
                sdo: Sdo::UploadResponse {
                    index: v as u16,
                    sub: 1,
                    size: 2,
                    value: (a as u32) & 0xFFFF,
                },
            },
            CanMessage::Sdo {
                node,
                request: false,
                sdo: Sdo::Abort {
                    index: v as u16,
                    sub: 0,
                    code: a as u32,
                },
            },
            CanMessage::Emcy {
                node,
                code: v as u16,
                register: (v >> 8) as u8,
                vendor: [v as u8; 5],
            },
            CanMessage::Controlword(v as u16),
            CanMessage::Nmt {
                command: v as u8,
                node: (v >> 8) as u8,
            },
        ];
        for m in msgs {
            round_trip(m);
        }
    }
}
