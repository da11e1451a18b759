//! Push recovery (issue 16): the largest impulse on the pelvis the walking robot survives, per
//! direction (+-x, +-y) and phase (double, single support), found by bisection. On the static
//! gait a push "survives" when the cycle it falls in completes with the contact pattern as
//! planned; on the dynamic walk (`dynamic`, issue 21) when the walk ends standing without a
//! fall (its contact check fails unpushed too: the landings come late, docs/dynamic.md).

use aaubot_core::config::Config;
use aaubot_core::sim::{CONTROL_TESTS, ClosedLoop, DYNAMIC_PUSH_STEP, ScenarioSpec, Task};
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
    /// Push the dynamic walk (`LoopSettings::dynamic`, in the [`DYNAMIC_PUSH_STEP`]th step)
    /// instead of the static gait.
    pub dynamic: bool,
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
            dynamic: false,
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
    /// When the push begins [s].
    pub at_s: f64,
}

/// Whether the robot survives the push of `spec` with impulse `size` [N s]: the static gait's
/// cycle completed as planned, or the dynamic walk (`spec`'s task on it) ended without a fall;
/// the fall if not, and when the push began [s].
pub fn survives(
    config: &Config,
    spec: &ScenarioSpec,
    size: f64,
    seed: u64,
    rate_hz: f64,
) -> Result<(bool, Option<String>, f64), String> {
    let mut settings = config.loop_settings();
    settings.control_rate_hz = rate_hz;
    settings.sensors.seed = seed;
    let pushed = ScenarioSpec {
        task: spec.task.with_push_impulse(size),
        ..*spec
    };
    let mut run = ClosedLoop::new(&config.model, &pushed, &settings).map_err(|e| e.to_string())?;
    // Only a dynamic walk too short for the push's step leaves it unscheduled.
    let at_s = run.pelvis_push().map(|p| p.from_s).ok_or_else(|| {
        format!("the dynamic walk has too few steps for a push in step {DYNAMIC_PUSH_STEP}")
    })?;
    let seconds = run.walk_seconds(1);
    run.run(seconds, &mut |_| {});
    let report = run.report(0.0);
    let ok = if pushed.task.walks_dynamic() {
        report.fall_reason.is_none()
    } else {
        report.completed
    };
    Ok((ok, report.fall_reason, at_s))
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
                .map(|s| ScenarioSpec {
                    task: if spec.dynamic {
                        s.task.on_the_dynamic_walk()
                    } else {
                        s.task
                    },
                    ..*s
                })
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
    let (ok, fall, at_s) = survives(config, job, hi, spec.seed, spec.rate_hz)?;
    let mut fall_at_hi = fall;
    if ok {
        return Ok(PushThreshold {
            scenario: job.name.to_string(),
            survived_ns: hi,
            fell_ns: hi,
            fall: None,
            at_s,
        });
    }
    for _ in 0..spec.steps {
        let mid = 0.5 * (lo + hi);
        let (ok, fall, _) = survives(config, job, mid, spec.seed, spec.rate_hz)?;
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
        at_s,
    })
}

/// The table of thresholds.
pub fn table(points: &[PushThreshold], spec: &PushSpec) -> String {
    let walk = if spec.dynamic {
        format!("the dynamic walk, step {DYNAMIC_PUSH_STEP}, to the end standing")
    } else {
        "the static gait, one cycle".to_string()
    };
    let mut s = format!(
        "largest pelvis impulse survived (0.1 s push, {walk}, seed {}, {:.0} Hz; bisection to {:.2} N s)\n",
        spec.seed,
        spec.rate_hz,
        spec.max_impulse_ns / f64::from(1u32 << spec.steps.min(30))
    );
    s.push_str(&format!(
        "{:<20} {:>8} {:>12} {:>10}  {}\n",
        "scenario", "at", "survives", "falls", "fall"
    ));
    for p in points {
        let falls = match p.fall {
            Some(_) => format!("{:>6.1} N s", p.fell_ns),
            None => format!("{:>10}", "none"),
        };
        s.push_str(&format!(
            "{:<20} {:>6.2} s {:>8.1} N s {falls}  {}\n",
            p.scenario,
            p.at_s,
            p.survived_ns,
            p.fall
                .as_deref()
                .unwrap_or("survived the largest push tried")
        ));
    }
    s
}
