//! `aaubot patterns`: which dysfunctional gait patterns the robot walks in the closed loop, and
//! where each stops working. Every pattern x side x severity: the gait chosen for it (Table
//! 7.3 where it holds under the pattern, else search A's most stable variant), then the closed
//! loop on the nominal plant for the cycles asked.

use crate::matrix::{MatrixPoint, run_point};
use crate::pool::run_jobs;
use aaubot_core::config::Config;
use aaubot_core::trajectory::pattern::{Dysfunction, Side};
use std::io::Write;

/// One point: the pattern and what became of it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PatternPoint {
    /// The scenario name (`pattern:stiff-knee:right:0.5`).
    pub scenario: String,
    /// The pattern's name.
    pub pattern: &'static str,
    /// Its side.
    pub side: &'static str,
    /// Its severity.
    pub severity: f64,
    /// The gait walked: Table 7.3's, or search A's variant (its five varied parameters).
    pub gait: Option<[f64; 5]>,
    /// Why no gait holds under the pattern (joint limits, margin), if none does.
    pub plan_failure: Option<String>,
    /// The closed-loop runs (every seed at every rate), when there was a gait.
    pub runs: Vec<MatrixPoint>,
}

impl PatternPoint {
    /// Walked every cycle with the contact pattern as planned, at every seed and rate.
    pub fn walks(&self) -> bool {
        !self.runs.is_empty() && self.runs.iter().all(|r| r.pass)
    }

    /// A short cell for the table: `ok 2.7` (every run completed; the worst error of any, deg),
    /// `fell 2/3 12.3` (runs that fell of those made, the earliest fall's time), `contact`,
    /// `plan` (no gait).
    fn cell(&self) -> String {
        if self.runs.is_empty() {
            return "plan".to_string();
        }
        let worst = self
            .runs
            .iter()
            .map(|r| r.max_tracking_error_deg)
            .fold(0.0, f64::max);
        if self.walks() {
            return format!("ok {worst:.1}");
        }
        let fell: Vec<&MatrixPoint> = self.runs.iter().filter(|r| r.fall.is_some()).collect();
        match fell.iter().map(|r| r.seconds).reduce(f64::min) {
            Some(first) => format!("fell {}/{} {first:.1}", fell.len(), self.runs.len()),
            None => "contact".to_string(),
        }
    }
}

/// What `aaubot patterns` runs.
#[derive(Clone, Debug)]
pub struct PatternSpec {
    /// The dysfunctions.
    pub patterns: Vec<Dysfunction>,
    /// The sides.
    pub sides: Vec<Side>,
    /// The severities.
    pub severities: Vec<f64>,
    /// Sensor seeds.
    pub seeds: Vec<u64>,
    /// Control rates [Hz].
    pub rates_hz: Vec<f64>,
    /// Gait cycles per run.
    pub cycles: u32,
    /// Worker threads.
    pub threads: usize,
}

impl Default for PatternSpec {
    fn default() -> Self {
        Self {
            patterns: Dysfunction::ALL.to_vec(),
            sides: vec![Side::Right, Side::Left],
            severities: vec![0.25, 0.5, 0.75, 1.0],
            seeds: vec![1, 2, 3],
            rates_hz: vec![250.0],
            cycles: 1,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }
}

/// One point: plan the gait under the pattern on `base`, then walk it at every seed and rate.
fn run_one(
    base: &Config,
    d: Dysfunction,
    side: Side,
    severity: f64,
    spec: &PatternSpec,
) -> PatternPoint {
    let scenario = format!("pattern:{}:{}:{severity}", d.name(), side.name());
    let mut point = PatternPoint {
        scenario: scenario.clone(),
        pattern: d.name(),
        side: side.name(),
        severity,
        gait: None,
        plan_failure: None,
        runs: Vec::new(),
    };
    let config = match base.set("scenario", &scenario) {
        Ok(c) => c,
        Err(e) => {
            point.plan_failure = Some(e.message);
            return point;
        }
    };
    point.gait = Some(config.gait.varied());
    let Some(s) = aaubot_core::sim::scenario(&scenario) else {
        point.plan_failure = Some("not a scenario".into());
        return point;
    };
    let s = aaubot_core::sim::ScenarioSpec {
        perturbation: config.plant,
        ..*s
    };
    for &rate in &spec.rates_hz {
        for &seed in &spec.seeds {
            match run_point(&config, &s, seed, rate, spec.cycles) {
                Ok(r) => point.runs.push(r),
                Err(e) => {
                    point.plan_failure = Some(e);
                    return point;
                }
            }
        }
    }
    point
}

/// Runs every point of `spec` on `base`, a progress line per point to `progress`.
pub fn run_patterns(
    base: &Config,
    spec: &PatternSpec,
    progress: &mut dyn Write,
) -> Result<Vec<PatternPoint>, String> {
    let mut jobs = Vec::new();
    for &d in &spec.patterns {
        for &side in &spec.sides {
            for &sev in &spec.severities {
                jobs.push((d, side, sev));
            }
        }
    }
    let results = run_jobs(
        &jobs,
        spec.threads,
        "patterns",
        |&(d, side, sev)| Ok(run_one(base, d, side, sev, spec)),
        |_, r: &Result<PatternPoint, String>| match r {
            Ok(p) => format!("{} {}", p.scenario, p.cell()),
            Err(e) => e.clone(),
        },
        progress,
    )?;
    results.into_iter().collect()
}

/// The table: a row per pattern and side, a column per severity.
pub fn table(points: &[PatternPoint], severities: &[f64]) -> String {
    let mut s = format!("{:<16}{:<7}", "pattern", "side");
    for sev in severities {
        s.push_str(&format!("{:>11}", format!("{sev}")));
    }
    s.push('\n');
    let mut rows: Vec<(&str, &str)> = Vec::new();
    for p in points {
        if !rows.contains(&(p.pattern, p.side)) {
            rows.push((p.pattern, p.side));
        }
    }
    for (pattern, side) in rows {
        s.push_str(&format!("{pattern:<16}{side:<7}"));
        for sev in severities {
            let cell = points
                .iter()
                .find(|p| p.pattern == pattern && p.side == side && p.severity == *sev)
                .map_or("-".to_string(), PatternPoint::cell);
            s.push_str(&format!("{cell:>11}"));
        }
        s.push('\n');
    }
    let walked = points.iter().filter(|p| p.walks()).count();
    s.push_str(&format!(
        "{walked} of {} walk; ok E: every run completed, worst tracking error E deg; fell K/N T: K of N runs fell, the first at T s; plan: no gait within the joint limits and the margin; contact: the feet off plan\n",
        points.len()
    ));
    s
}
