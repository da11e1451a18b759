//! The fastest dynamic walk the closed loop completes (issue 21: "the fastest speed that
//! completes 20 steps is found by search and reported"): at each speed the `dynamic` scenario
//! over every seed, the plan's steps from standing to standing, and it walks when no seed
//! falls and each one's pelvis ends within 10 % of the plan's advance. A scan in 0.05 m/s
//! from 0.1 m/s up to the first speed that does not walk, then bisection between the last that
//! walked and it. `aaubot dynamic --search --closed-loop`.

use crate::files::SavePng;
use crate::plot::{Axes, Canvas, Rgb, colors, legend};
use aaubot_core::config::Config;
use aaubot_core::sim::scenario;
use aaubot_core::trajectory::dynamic::DynamicPlan;
use std::io::Write;

/// How the search runs.
#[derive(Clone, Debug, PartialEq)]
pub struct WalkSearch {
    /// Sensor seeds each speed must walk for.
    pub seeds: Vec<u64>,
    /// Control rate [Hz].
    pub rate_hz: f64,
    /// Worker threads (seeds run side by side).
    pub threads: usize,
    /// The scan's first speed and step [m/s].
    pub scan_from_mps: f64,
    /// The scan's step [m/s].
    pub scan_step_mps: f64,
    /// The scan's last speed [m/s].
    pub scan_to_mps: f64,
    /// Bisection steps after the scan (the answer to step / 2^n).
    pub bisections: u32,
}

impl Default for WalkSearch {
    fn default() -> Self {
        Self {
            seeds: vec![1, 2, 3],
            rate_hz: 250.0,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            scan_from_mps: 0.1,
            scan_step_mps: 0.05,
            scan_to_mps: 0.6,
            bisections: 3,
        }
    }
}

/// One speed tried.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SpeedTry {
    /// The commanded speed [m/s].
    pub speed_mps: f64,
    /// Whether every seed walked.
    pub walks: bool,
    /// Seeds that walked, of `seeds`.
    pub seeds_walked: usize,
    /// Seeds run.
    pub seeds: usize,
    /// Why it did not walk, per failing seed (a fall, too short an advance, or no plan).
    pub failures: Vec<String>,
    /// The worst tracking error over the seeds that ran [deg] (`None`: none ran, e.g. no plan).
    pub worst_tracking_error_deg: Option<f64>,
    /// The least joint-limit margin over the seeds that ran [deg] (negative past a Table 7.2
    /// limit; `None`: none ran).
    pub min_joint_limit_margin_deg: Option<f64>,
    /// Heel strikes over the seeds (of `landings`).
    pub heel_strikes: usize,
    /// Landings over the seeds.
    pub landings: usize,
    /// Toe offs over the seeds.
    pub toe_offs: usize,
    /// Mean cost of transport over the seeds that ran (`None`: none ran).
    pub cost_of_transport: Option<f64>,
    /// The fewest planned steps a seed completed (the run report's `steps`; `None`: none ran).
    pub least_steps: Option<usize>,
    /// The median over the seeds of the time the plant's ZMP spent on a line or point of
    /// support, a foot turning about an edge with the other in the air [s] (the run report's
    /// `zmp_on_edge_seconds`; `None`: none ran).
    pub median_zmp_on_edge_s: Option<f64>,
    /// Seeds whose walk had both feet off the ground at some instant.
    pub walks_with_flight: usize,
}

/// The search's answer.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct WalkSearchResult {
    /// The fastest speed that walked for every seed [m/s] (`None`: not even the first).
    pub fastest_walking_mps: Option<f64>,
    /// The slowest speed tried that did not walk [m/s].
    pub slowest_failing_mps: Option<f64>,
    /// Every speed tried, in the order tried.
    pub tried: Vec<SpeedTry>,
}

/// Tries speed `v` over the seeds, side by side.
pub fn try_speed(config: &Config, v: f64, spec: &WalkSearch) -> SpeedTry {
    let mut c = config.clone();
    c.dynamic.speed_mps = v;
    let planned = DynamicPlan::new(&c.model, &c.dynamic).map(|p| {
        let s = p.samples();
        s.last().map_or(0.0, |l| l.pelvis.translation.x) - s[0].pelvis.translation.x
    });
    let mut t = SpeedTry {
        speed_mps: v,
        walks: false,
        seeds_walked: 0,
        seeds: spec.seeds.len(),
        failures: Vec::new(),
        worst_tracking_error_deg: None,
        min_joint_limit_margin_deg: None,
        heel_strikes: 0,
        landings: 0,
        toe_offs: 0,
        cost_of_transport: None,
        least_steps: None,
        median_zmp_on_edge_s: None,
        walks_with_flight: 0,
    };
    let planned = match planned {
        Ok(d) => d,
        Err(e) => {
            t.failures.push(format!("no plan: {e}"));
            return t;
        }
    };
    let walk = scenario("dynamic").expect("the dynamic scenario exists");
    let reports = crate::pool::run_jobs(
        &spec.seeds,
        spec.threads,
        "walk",
        |&seed| crate::matrix::run_report(&c, walk, seed, spec.rate_hz, 1),
        |_, _| String::new(),
        &mut std::io::sink(),
    )
    .unwrap_or_else(|e| spec.seeds.iter().map(|_| Err(e.clone())).collect());
    let mut costs = Vec::new();
    let mut on_edge = Vec::new();
    for (seed, r) in spec.seeds.iter().zip(reports) {
        let r = match r {
            Ok(r) => r,
            Err(e) => {
                t.failures.push(format!("seed {seed}: {e}"));
                continue;
            }
        };
        let worst =
            |a: Option<f64>, b: f64, pick: fn(f64, f64) -> f64| Some(a.map_or(b, |a| pick(a, b)));
        t.worst_tracking_error_deg = worst(
            t.worst_tracking_error_deg,
            r.max_tracking_error_deg_all,
            f64::max,
        );
        t.min_joint_limit_margin_deg = worst(
            t.min_joint_limit_margin_deg,
            r.min_joint_limit_margin_rad.to_degrees(),
            f64::min,
        );
        t.heel_strikes += r.heel_strikes;
        t.landings += r.landings;
        t.toe_offs += r.toe_offs;
        costs.push(r.cost_of_transport);
        on_edge.push(r.zmp_on_edge_seconds);
        t.least_steps = Some(t.least_steps.map_or(r.steps, |n| n.min(r.steps)));
        t.walks_with_flight += usize::from(r.flight_seconds > 0.0);
        if let Some(f) = &r.fall_reason {
            t.failures.push(format!("seed {seed}: fell, {f}"));
        } else if (r.pelvis_advance_m - planned).abs() > 0.1 * planned {
            t.failures.push(format!(
                "seed {seed}: advanced {:.2} m of the plan's {planned:.2} m",
                r.pelvis_advance_m
            ));
        } else {
            t.seeds_walked += 1;
        }
    }
    t.cost_of_transport =
        (!costs.is_empty()).then(|| costs.iter().sum::<f64>() / costs.len() as f64);
    t.median_zmp_on_edge_s = median(&mut on_edge);
    t.walks = t.seeds_walked == t.seeds && t.seeds > 0;
    t
}

/// The median of `v` (the mean of the middle two for an even count; `None` when empty).
fn median(v: &mut [f64]) -> Option<f64> {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(v[n / 2]),
        _ => Some(0.5 * (v[n / 2 - 1] + v[n / 2])),
    }
}

/// A speed as a person types it, to 0.1 mm/s: near its edge the walk's outcome changes with
/// the last bit of the speed (0.3 m/s walks for seed 1, 0.1 + 4 x 0.05 = 0.30000000000000004
/// m/s falls), so the speeds tried are the ones printed, and `aaubot run --set
/// dynamic.speed_mps=V` repeats each.
fn rounded(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

/// The scan and the bisection, a progress line per speed tried.
pub fn fastest_walking(
    config: &Config,
    spec: &WalkSearch,
    progress: &mut dyn Write,
) -> WalkSearchResult {
    let mut tried = Vec::new();
    let mut attempt = |v: f64, tried: &mut Vec<SpeedTry>| -> bool {
        let t = try_speed(config, v, spec);
        let _ = writeln!(
            progress,
            "dynamic --search --closed-loop: {v:.4} m/s walks for {} of {} seeds{}",
            t.seeds_walked,
            t.seeds,
            t.failures
                .first()
                .map(|f| format!(" ({f})"))
                .unwrap_or_default()
        );
        let ok = t.walks;
        tried.push(t);
        ok
    };
    let (mut best, mut fail) = (None::<f64>, None::<f64>);
    let n = ((spec.scan_to_mps - spec.scan_from_mps) / spec.scan_step_mps + 1e-9).floor() as u32;
    for k in 0..=n {
        let v = rounded(spec.scan_from_mps + f64::from(k) * spec.scan_step_mps);
        if attempt(v, &mut tried) {
            best = Some(v);
        } else {
            fail = Some(v);
            break;
        }
    }
    if let (Some(mut lo), Some(mut hi)) = (best, fail) {
        for _ in 0..spec.bisections {
            let mid = rounded(0.5 * (lo + hi));
            if attempt(mid, &mut tried) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        best = Some(lo);
        fail = Some(hi);
    }
    WalkSearchResult {
        fastest_walking_mps: best,
        slowest_failing_mps: fail,
        tried,
    }
}

/// The table of the speeds tried, sorted by speed.
pub fn table(r: &WalkSearchResult, spec: &WalkSearch) -> String {
    let mut s = format!(
        "the dynamic walk in closed loop, seeds {:?}, {:.0} Hz: fastest walking {}\n",
        spec.seeds,
        spec.rate_hz,
        match (r.fastest_walking_mps, r.slowest_failing_mps) {
            (Some(v), Some(f)) => format!("{v:.4} m/s ({f:.4} m/s does not)"),
            (Some(v), None) => format!("{v:.4} m/s (every speed tried walks)"),
            (None, _) => "none".to_string(),
        }
    );
    s.push_str(&format!(
        "{:>10} {:>7} {:>9} {:>11} {:>14} {:>9} {:>5} {:>6} {:>8} {:>7}  {}\n",
        "speed",
        "walked",
        "max err",
        "limit left",
        "heel strikes",
        "toe offs",
        "CoT",
        "steps",
        "on edge",
        "flights",
        "why not"
    ));
    let mut rows: Vec<&SpeedTry> = r.tried.iter().collect();
    rows.sort_by(|a, b| a.speed_mps.total_cmp(&b.speed_mps));
    // A speed no seed ran (no plan) has no figures: a dash, not a zero.
    let figure = |v: Option<f64>, width: usize, unit: &str| match v {
        Some(v) => format!("{v:>width$.2}{unit}"),
        None => format!("{:>w$}", "-", w = width + unit.len()),
    };
    for t in rows {
        s.push_str(&format!(
            "{:>6.4} m/s {:>4}/{:<2} {} {} {:>8}/{:<5} {:>9} {} {:>6} {} {:>4}/{:<2}  {}\n",
            t.speed_mps,
            t.seeds_walked,
            t.seeds,
            figure(t.worst_tracking_error_deg, 6, "deg"),
            figure(t.min_joint_limit_margin_deg, 8, "deg"),
            t.heel_strikes,
            t.landings,
            t.toe_offs,
            figure(t.cost_of_transport, 5, ""),
            t.least_steps.map_or("-".to_string(), |n| n.to_string()),
            figure(t.median_zmp_on_edge_s, 7, "s"),
            t.walks_with_flight,
            t.seeds,
            t.failures.first().map(String::as_str).unwrap_or("")
        ));
    }
    s
}

/// The figure of the speeds tried (`aaubot dynamic --search --closed-loop --out DIR` writes it
/// as `closed_loop_speeds.png`): above, the share of the seeds that walked and of those whose
/// walk had a flight; below, the median time the ZMP spent on an edge of its support. The
/// speeds no seed ran (no plan) are left out.
pub fn figure(
    r: &WalkSearchResult,
    spec: &WalkSearch,
    path: &std::path::Path,
) -> std::io::Result<()> {
    let mut rows: Vec<&SpeedTry> = r
        .tried
        .iter()
        .filter(|t| t.median_zmp_on_edge_s.is_some())
        .collect();
    rows.sort_by(|a, b| a.speed_mps.total_cmp(&b.speed_mps));
    let v: Vec<f64> = rows.iter().map(|t| t.speed_mps).collect();
    let share = |n: usize, t: &SpeedTry| n as f64 / t.seeds.max(1) as f64;
    let walked: Vec<f64> = rows.iter().map(|t| share(t.seeds_walked, t)).collect();
    let flights: Vec<f64> = rows.iter().map(|t| share(t.walks_with_flight, t)).collect();
    let edge: Vec<f64> = rows
        .iter()
        .map(|t| t.median_zmp_on_edge_s.unwrap_or(0.0))
        .collect();
    let x = match (v.first(), v.last()) {
        (Some(&a), Some(&b)) if b > a => (a - 0.01, b + 0.01),
        (Some(&a), _) => (a - 0.05, a + 0.05),
        _ => (0.0, 1.0),
    };
    let mut c = Canvas::new(900, 620);
    let top = Axes::new((70.0, 40.0, 800.0, 230.0), x, (0.0, 1.45));
    top.draw_frame(
        &mut c,
        &format!(
            "The dynamic walk in closed loop, {} seeds at {:.0} Hz: share that walked, share with a flight",
            spec.seeds.len(),
            spec.rate_hz
        ),
        "",
        "share",
    );
    for (ys, colour) in [(&walked, colors::BLUE), (&flights, colors::RED)] {
        line_with_dots(&mut c, &top, &v, ys, colour);
    }
    legend(
        &mut c,
        &top,
        &[
            ("walked", colors::BLUE),
            ("both feet in the air at some instant", colors::RED),
        ],
    );
    let hi = edge.iter().copied().fold(0.0, f64::max) * 1.15 + 0.05;
    let bottom = Axes::new((70.0, 330.0, 800.0, 230.0), x, (0.0, hi));
    bottom.draw_frame(
        &mut c,
        "Median time the ZMP was on an edge of its support (a foot turning about its heel or toe alone)",
        "commanded speed [m/s]",
        "[s]",
    );
    line_with_dots(&mut c, &bottom, &v, &edge, colors::BLUE);
    c.save(path)
}

/// `ys` over `xs` on `axes` as a line with a dot at each point (a speed tried).
fn line_with_dots(c: &mut Canvas, axes: &Axes, xs: &[f64], ys: &[f64], colour: Rgb) {
    axes.series(c, xs, ys, colour, 2.0);
    for (&x, &y) in xs.iter().zip(ys) {
        let (px, py) = axes.px(x, y);
        c.dot(px, py, 3.5, colour);
    }
}
