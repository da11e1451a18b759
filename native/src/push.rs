//! Push recovery (issue 16): the largest impulse on the pelvis the walking robot survives, per
//! direction (+-x, +-y) and phase (double, single support), found by bisection. A push
//! "survives" when the cycle it falls in completes with the contact pattern as planned.

use aaubot_core::config::Config;
use aaubot_core::sim::{CONTROL_TESTS, ClosedLoop, ScenarioSpec, Task};
use std::io::Write;

/// What `aaubot push` runs.
#[derive(Clone, Debug, PartialEq)]
pub struct PushSpec {
    /// Push scenarios (`push-*` of [`CONTROL_TESTS`]).
    pub scenarios: Vec<String>,
    /// Sensor seed.
    pub seed: u64,
    /// Control rate [Hz].
    pub rate_hz: f64,
    /// The bisection's upper end [N s] (a push this large is expected to fell the robot).
    pub max_impulse_ns: f64,
    /// Bisection steps: the threshold is known to max / 2^steps.
    pub steps: u32,
    /// Worker threads.
    pub threads: usize,
}

impl Default for PushSpec {
    fn default() -> Self {
        Self {
            scenarios: push_scenarios().map(|s| s.name.to_string()).collect(),
            seed: 1,
            rate_hz: 250.0,
            max_impulse_ns: 80.0,
            steps: 7,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }
}

/// The push scenarios.
pub fn push_scenarios() -> impl Iterator<Item = &'static ScenarioSpec> {
    CONTROL_TESTS
        .iter()
        .filter(|s| matches!(s.task, Task::Push { .. }))
}

/// The bisection's result for one scenario.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PushThreshold {
    /// Scenario name.
    pub scenario: String,
    /// The largest impulse survived [N s].
    pub survived_ns: f64,
    /// The smallest impulse that felled it [N s] (the bisection's upper end if none did:
    /// then `survived_ns` equals it).
    pub fell_ns: f64,
    /// How the smallest felling push ended.
    pub fall: Option<String>,
}

/// Whether the robot completes the push's cycle with impulse `size` [N s]; the fall if not.
pub fn survives(
    config: &Config,
    spec: &ScenarioSpec,
    size: f64,
    seed: u64,
    rate_hz: f64,
) -> Result<(bool, Option<String>), String> {
    let mut settings = config.loop_settings();
    settings.control_rate_hz = rate_hz;
    settings.sensors.seed = seed;
    let pushed = ScenarioSpec {
        task: spec.task.with_push_impulse(size),
        ..*spec
    };
    let mut run = ClosedLoop::new(&config.model, &pushed, &settings).map_err(|e| e.to_string())?;
    let seconds = run.walk_seconds(1);
    run.run(seconds, &mut |_| {});
    let report = run.report(0.0);
    Ok((report.completed, report.fall_reason))
}

/// Bisects each scenario's threshold, `spec.threads` scenarios at a time, a progress line per
/// finished scenario.
pub fn run_push(
    config: &Config,
    spec: &PushSpec,
    progress: &mut dyn Write,
) -> Result<Vec<PushThreshold>, String> {
    let jobs: Vec<ScenarioSpec> = spec
        .scenarios
        .iter()
        .map(|n| {
            aaubot_core::sim::scenario(n)
                .filter(|s| matches!(s.task, Task::Push { .. }))
                .copied()
                .ok_or_else(|| format!("{n:?} is not a push scenario"))
        })
        .collect::<Result<_, _>>()?;
    let thresholds = crate::pool::run_jobs(
        &jobs,
        spec.threads,
        "push",
        |job| bisect(config, job, spec),
        |job, r| match r {
            Ok(t) => format!(
                "{}: survives {:.1} N s, falls at {:.1} N s",
                t.scenario, t.survived_ns, t.fell_ns
            ),
            Err(e) => format!("{}: {e}", job.name),
        },
        progress,
    )?;
    thresholds.into_iter().collect()
}

fn bisect(config: &Config, job: &ScenarioSpec, spec: &PushSpec) -> Result<PushThreshold, String> {
    let (mut lo, mut hi) = (0.0, spec.max_impulse_ns);
    let (ok, fall) = survives(config, job, hi, spec.seed, spec.rate_hz)?;
    let mut fall_at_hi = fall;
    if ok {
        return Ok(PushThreshold {
            scenario: job.name.to_string(),
            survived_ns: hi,
            fell_ns: hi,
            fall: None,
        });
    }
    for _ in 0..spec.steps {
        let mid = 0.5 * (lo + hi);
        let (ok, fall) = survives(config, job, mid, spec.seed, spec.rate_hz)?;
        if ok {
            lo = mid;
        } else {
            hi = mid;
            fall_at_hi = fall;
        }
    }
    Ok(PushThreshold {
        scenario: job.name.to_string(),
        survived_ns: lo,
        fell_ns: hi,
        fall: fall_at_hi,
    })
}

/// The table of thresholds.
pub fn table(points: &[PushThreshold], spec: &PushSpec) -> String {
    let mut s = format!(
        "largest pelvis impulse survived (0.1 s push, one cycle, seed {}, {:.0} Hz; bisection to {:.2} N s)\n",
        spec.seed,
        spec.rate_hz,
        spec.max_impulse_ns / f64::from(1u32 << spec.steps.min(30))
    );
    s.push_str(&format!(
        "{:<20} {:>12} {:>10}  {}\n",
        "scenario", "survives", "falls", "fall"
    ));
    for p in points {
        s.push_str(&format!(
            "{:<20} {:>8.1} N s {:>6.1} N s  {}\n",
            p.scenario,
            p.survived_ns,
            p.fell_ns,
            p.fall.as_deref().unwrap_or("")
        ));
    }
    s
}
