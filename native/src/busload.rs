//! `aaubot busload`: the worst-case CAN load per bus and cycle (core::io::busload) beside the
//! thesis's measured error rates (Table B.1).

use aaubot_core::io::busload::{BusLoad, CycleMode, TABLE_B1, cycle_load};
use aaubot_core::io::canopen::CommandKind;

/// Parses `velocity`, `position`, `current` or `velocity+current`.
pub fn parse_mode(s: &str) -> Option<CycleMode> {
    match s {
        "velocity" => Some(CycleMode::Single(CommandKind::Velocity)),
        "position" => Some(CycleMode::Single(CommandKind::Position)),
        "current" => Some(CycleMode::Single(CommandKind::Current)),
        "velocity+current" => Some(CycleMode::VelocityAndCurrent),
        _ => None,
    }
}

/// Table B.1's largest error rate among a bus's EPOS at `rate_hz`, when the thesis measured it.
pub fn thesis_worst_error_pct(bus: u8, rate_hz: f64) -> Option<f64> {
    let column = [250.0, 400.0, 500.0]
        .iter()
        .position(|r| (r - rate_hz).abs() < 1e-9)?;
    TABLE_B1
        .iter()
        .filter(|(b, _, _)| *b == bus)
        .map(|(_, _, rates)| rates[column])
        .reduce(f64::max)
}

/// The loads of `mode` with `txpdos` TxPDOs at `rate_hz`, as text.
pub fn table_text(loads: &[BusLoad], mode: &str, txpdos: usize, rate_hz: f64) -> String {
    let mut s = format!(
        "worst-case CAN load per cycle ({mode}, {txpdos} TxPDO(s) per EPOS, {rate_hz} Hz, 1 Mbit/s, 55 + 10 n bits per frame)\n\
         bus  EPOS  rx  tx  bits/cycle   load   last TxPDO after SYNC   thesis Table B.1 worst error\n"
    );
    for b in loads {
        let thesis =
            thesis_worst_error_pct(b.bus, rate_hz).map_or("-".to_string(), |e| format!("{e:.3} %"));
        s.push_str(&format!(
            "{:>3}  {:>4}  {:>2}  {:>2}  {:>10}  {:>5.1} %  {:>10.0} us{}   {}\n",
            b.bus,
            b.nodes,
            b.rx_frames,
            b.tx_frames,
            b.bits,
            100.0 * b.load,
            1e6 * b.last_txpdo_latency_s,
            if b.overrun { " OVERRUN" } else { "" },
            thesis
        ));
    }
    s.push_str("Table B.1 was measured in position mode with two TxPDOs per EPOS (`--mode position --txpdos 2`).\n");
    s
}

/// The same as JSON.
pub fn table_json(loads: &[BusLoad], mode: &str, txpdos: usize, rate_hz: f64) -> serde_json::Value {
    serde_json::json!({
        "mode": mode,
        "txpdos_per_epos": txpdos,
        "rate_hz": rate_hz,
        "bit_rate_bps": aaubot_core::io::busload::BIT_RATE,
        "buses": loads.iter().map(|b| serde_json::json!({
            "bus": b.bus,
            "epos": b.nodes,
            "rx_frames": b.rx_frames,
            "tx_frames": b.tx_frames,
            "bits_per_cycle": b.bits,
            "load": b.load,
            "last_txpdo_latency_s": b.last_txpdo_latency_s,
            "overrun": b.overrun,
            "thesis_worst_error_pct": thesis_worst_error_pct(b.bus, rate_hz),
        })).collect::<Vec<_>>(),
    })
}

/// Computes the table.
pub fn loads(mode: CycleMode, txpdos: usize, rate_hz: f64) -> Vec<BusLoad> {
    cycle_load(mode, txpdos, rate_hz)
}
