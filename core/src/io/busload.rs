//! CAN timing of the five AAU-BOT1 buses (docs/codecs.md, PROTOCOLS.md section 5): the exact
//! length of a classical base-format frame on the wire (bit stuffing from SOF through the CRC,
//! CRC-15/CAN computed bitwise), the worst case 55 + 10 n bits, and the load of one control
//! cycle per bus: a SYNC, the RxPDOs of the commanded mode on that bus (Tables 4.3-4.5) and k
//! TxPDOs of 8 bytes per EPOS (Table B.1's node lists). At 1 Mbit/s (assumption A-E7) a bit is
//! 1 us. Error frames, retransmissions and driver latency are not modelled.

use super::canopen::{CommandKind, command_pdos};
use alloc::vec::Vec;

/// Bit rate of every bus [bit/s] (A-E7: the thesis does not state it).
pub const BIT_RATE: f64 = 1.0e6;

/// EPOS node ids per bus, Table B.1 (bus 1 first).
pub const BUS_NODES: [&[u8]; 5] = [
    &[15, 16, 17],
    &[8, 9, 10, 19, 30],
    &[5, 6, 7, 18, 25],
    &[11, 12, 13, 31, 32],
    &[2, 3, 4, 23, 24],
];

/// The bus (1-5) of EPOS `node`, per Table B.1.
pub fn bus_of(node: u8) -> Option<u8> {
    BUS_NODES
        .iter()
        .position(|nodes| nodes.contains(&node))
        .map(|b| b as u8 + 1)
}

/// CRC-15/CAN (polynomial 0x4599, initial value 0) of a bit sequence, MSB first.
pub fn crc15(bits: &[bool]) -> u16 {
    let mut crc: u16 = 0;
    for &b in bits {
        let top = (crc >> 14) & 1 == 1;
        crc = (crc << 1) & 0x7FFF;
        if top != b {
            crc ^= 0x4599;
        }
    }
    crc
}

fn push_bits(out: &mut Vec<bool>, value: u32, count: u32) {
    for k in (0..count).rev() {
        out.push((value >> k) & 1 == 1);
    }
}

/// Exact length in bits of a base-format data frame with identifier `id` (11 bits) and `data`
/// (0-8 bytes), including the stuff bits and the 3-bit intermission. `None` for an invalid id
/// or more than 8 bytes.
pub fn frame_bits(id: u16, data: &[u8]) -> Option<u32> {
    if id > 0x7FF || data.len() > 8 {
        return None;
    }
    // SOF, identifier, RTR, IDE, r0, DLC, data: the part the CRC covers.
    let mut bits = Vec::with_capacity(19 + 8 * data.len() + 15);
    bits.push(false);
    push_bits(&mut bits, u32::from(id), 11);
    bits.extend([false, false, false]);
    push_bits(&mut bits, data.len() as u32, 4);
    for &byte in data {
        push_bits(&mut bits, u32::from(byte), 8);
    }
    let crc = crc15(&bits);
    push_bits(&mut bits, u32::from(crc), 15);
    // Stuffing from SOF to the end of the CRC: after five equal bits one complementary bit,
    // which counts towards the next run.
    let mut stuffed = 0u32;
    let mut run = 0u32;
    let mut last = None;
    for &b in &bits {
        if Some(b) == last {
            run += 1;
        } else {
            run = 1;
            last = Some(b);
        }
        if run == 5 {
            stuffed += 1;
            last = Some(!b);
            run = 1;
        }
    }
    // CRC delimiter, ACK slot, ACK delimiter, EOF (7), intermission (3).
    Some(bits.len() as u32 + stuffed + 1 + 2 + 7 + 3)
}

/// Worst-case length of a base-format frame with `n` data bytes: 55 + 10 n bits.
pub fn worst_case_bits(n: usize) -> u32 {
    55 + 10 * n.min(8) as u32
}

/// What the controller commands in a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CycleMode {
    /// One RxPDO family (velocity, position or current).
    Single(CommandKind),
    /// Velocity and current frames both (the thesis's dual-motor joints: the second drive in
    /// current mode while the first runs velocity, Section 4.2).
    VelocityAndCurrent,
}

/// One bus's figures for one control cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct BusLoad {
    /// Bus number 1-5.
    pub bus: u8,
    /// EPOS on the bus.
    pub nodes: usize,
    /// RxPDOs per cycle.
    pub rx_frames: usize,
    /// TxPDOs per cycle.
    pub tx_frames: usize,
    /// Worst-case bits per cycle.
    pub bits: u32,
    /// Load at the control rate: bits x rate / bit rate.
    pub load: f64,
    /// Worst-case time from the start of SYNC to the end of the last TxPDO [s] (all TxPDOs
    /// queue at the SYNC and go out back to back).
    pub last_txpdo_latency_s: f64,
    /// The cycle's frames do not fit its period: a deadline miss every cycle.
    pub overrun: bool,
}

/// The worst-case load of every bus in one cycle of `mode` at `rate_hz` with `txpdos` TxPDOs
/// per EPOS.
pub fn cycle_load(mode: CycleMode, txpdos: usize, rate_hz: f64) -> Vec<BusLoad> {
    let kinds: &[CommandKind] = match mode {
        CycleMode::Single(CommandKind::Velocity) => &[CommandKind::Velocity],
        CycleMode::Single(CommandKind::Position) => &[CommandKind::Position],
        CycleMode::Single(CommandKind::Current) => &[CommandKind::Current],
        CycleMode::VelocityAndCurrent => &[CommandKind::Velocity, CommandKind::Current],
    };
    (1..=5u8)
        .map(|bus| {
            let nodes = BUS_NODES[usize::from(bus - 1)];
            let mut rx_frames = 0;
            let mut bits = worst_case_bits(0); // SYNC
            for &kind in kinds {
                for (_, pdo_nodes) in command_pdos(kind) {
                    if bus_of(pdo_nodes[0]) == Some(bus) {
                        rx_frames += 1;
                        bits += worst_case_bits(payload_len(kind, pdo_nodes.len()));
                    }
                }
            }
            let tx_frames = txpdos * nodes.len();
            let tx_bits = tx_frames as u32 * worst_case_bits(8);
            bits += tx_bits;
            let period = 1.0 / rate_hz;
            let load = f64::from(bits) * rate_hz / BIT_RATE;
            BusLoad {
                bus,
                nodes: nodes.len(),
                rx_frames,
                tx_frames,
                bits,
                load,
                last_txpdo_latency_s: f64::from(worst_case_bits(0) + tx_bits) / BIT_RATE,
                overrun: f64::from(bits) / BIT_RATE > period,
            }
        })
        .collect()
}

/// Payload bytes of an RxPDO of `kind` carrying `values` set points (int32 for velocity and
/// position, int16 for current, Tables 4.3-4.5).
fn payload_len(kind: CommandKind, values: usize) -> usize {
    match kind {
        CommandKind::Velocity | CommandKind::Position => 4 * values,
        CommandKind::Current => 2 * values,
    }
}

/// Table B.1: the thesis's measured error rate per EPOS [%] at 250, 400 and 500 Hz (position
/// mode with two TxPDOs per EPOS), as (bus, node, rates).
pub const TABLE_B1: [(u8, u8, [f64; 3]); 23] = [
    (5, 2, [0.013, 0.020, 0.033]),
    (5, 3, [0.007, 0.027, 0.087]),
    (5, 4, [0.000, 0.033, 3.573]),
    (3, 5, [0.007, 0.007, 0.013]),
    (3, 6, [0.000, 0.000, 0.020]),
    (3, 7, [0.000, 0.007, 3.773]),
    (2, 8, [0.000, 0.007, 4.853]),
    (2, 9, [0.000, 0.007, 10.559]),
    (2, 10, [0.000, 0.007, 19.785]),
    (4, 11, [0.013, 0.027, 8.399]),
    (4, 12, [0.000, 0.027, 14.819]),
    (4, 13, [0.000, 0.033, 18.385]),
    (1, 15, [0.000, 0.000, 0.007]),
    (1, 16, [0.000, 0.000, 0.007]),
    (1, 17, [0.000, 0.000, 0.073]),
    (3, 18, [0.000, 0.000, 22.685]),
    (2, 19, [0.000, 0.007, 9.106]),
    (5, 23, [0.000, 0.007, 23.905]),
    (5, 24, [0.000, 0.007, 3.840]),
    (3, 25, [0.000, 0.007, 4.306]),
    (2, 30, [0.000, 0.007, 2.187]),
    (4, 31, [0.000, 0.007, 7.793]),
    (4, 32, [0.000, 0.007, 1.667]),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc15_has_its_check_value() {
        let bits: Vec<bool> = b"123456789"
            .iter()
            .flat_map(|b| (0..8).rev().map(move |k| (b >> k) & 1 == 1))
            .collect();
        assert_eq!(crc15(&bits), 0x059E);
    }

    #[test]
    fn exact_frame_lengths_match_the_worked_examples() {
        // PROTOCOLS.md 5.1: SYNC 51 bits, 0x202 with eight zero bytes 125, a TxPDO 120.
        assert_eq!(frame_bits(0x080, &[]), Some(51));
        assert_eq!(frame_bits(0x202, &[0; 8]), Some(125));
        assert_eq!(
            frame_bits(0x185, &[0x24, 0xFA, 0xFF, 0xFF, 0x00, 0x6E, 0x02, 0x00]),
            Some(120)
        );
        assert_eq!(frame_bits(0x800, &[]), None);
        assert_eq!(frame_bits(0x100, &[0; 9]), None);
    }

    #[test]
    fn no_frame_is_longer_than_the_worst_case_and_some_reach_it() {
        let mut seed: u32 = 0x1234_5678;
        let mut reached = false;
        for n in 0..=8usize {
            for _ in 0..300 {
                seed ^= seed << 13;
                seed ^= seed >> 17;
                seed ^= seed << 5;
                let id = (seed & 0x7FF) as u16;
                let data: Vec<u8> = (0..n).map(|k| (seed >> (k % 4 * 8)) as u8).collect();
                let bits = frame_bits(id, &data).unwrap();
                assert!(bits >= 47 + 8 * n as u32 && bits <= worst_case_bits(n));
            }
            // Alternating runs of four are the worst pattern: 0x0F bytes after id 0x078.
            reached |= frame_bits(0x078, &alloc::vec![0x0F; n]).unwrap() + 3 >= worst_case_bits(n);
        }
        assert!(reached, "the bound is tight to within a few bits");
    }

    #[test]
    fn the_cycle_load_table_matches_the_computed_one() {
        // PROTOCOLS.md 5.2 (k = 1 and 2 TxPDOs per EPOS), bits per cycle per bus.
        let bits =
            |mode, k| -> Vec<u32> { cycle_load(mode, k, 250.0).iter().map(|b| b.bits).collect() };
        let vel = CycleMode::Single(CommandKind::Velocity);
        assert_eq!(bits(vel, 1), [690, 1000, 1000, 960, 960]);
        assert_eq!(bits(vel, 2), [1095, 1675, 1675, 1635, 1635]);
        let cur = CycleMode::Single(CommandKind::Current);
        assert_eq!(bits(cur, 1), [575, 865, 865, 845, 845]);
        assert_eq!(bits(cur, 2), [980, 1540, 1540, 1520, 1520]);
        assert_eq!(
            bits(CycleMode::VelocityAndCurrent, 2),
            [1210, 1810, 1810, 1750, 1750]
        );
        // Position mode with two TxPDOs at 500 Hz, the thesis's throughput test: buses 2-5 at
        // 82-84 %, where Table B.1 shows the errors.
        let pos = cycle_load(CycleMode::Single(CommandKind::Position), 2, 500.0);
        for b in &pos[1..] {
            assert!(b.load > 0.8 && b.load < 0.85, "{b:?}");
        }
        assert!(pos[0].load < 0.6);
        assert!((pos[1].last_txpdo_latency_s - 1405e-6).abs() < 1e-12);
        assert!(pos.iter().all(|b| !b.overrun));
        // Four TxPDOs per EPOS at 500 Hz no longer fit.
        assert!(cycle_load(CycleMode::Single(CommandKind::Position), 4, 500.0)[1].overrun);
    }

    #[test]
    fn table_b1_nodes_sit_on_their_buses() {
        for (bus, node, _) in TABLE_B1 {
            assert_eq!(bus_of(node), Some(bus), "EPOS {node}");
        }
        assert_eq!(bus_of(14), None);
    }
}
