//! `aaubot matrix`: the robustness matrix of the closed loop (issue Control): scenarios x sensor
//! seeds x control rates x cycles, run in parallel on all cores. A point passes when the robot
//! completes every cycle with the contact pattern as planned; the table and the JSON give each
//! point's worst tracking error, worst current over nominal, time at the current limit, the
//! UKF's RMS error and, for a fall, when and why.

use aaubot_core::config::Config;
use aaubot_core::sim::{ClosedLoop, Report, SCENARIOS, ScenarioSpec};
use std::io::Write;

/// What the matrix runs.
#[derive(Clone, Debug, PartialEq)]
pub struct MatrixSpec {
    /// Scenario names (closed-loop ones).
    pub scenarios: Vec<String>,
    /// Sensor noise seeds.
    pub seeds: Vec<u64>,
    /// Control rates [Hz].
    pub rates_hz: Vec<f64>,
    /// Gait cycles per run (30 s each on Table 7.3's gait).
    pub cycles: u32,
    /// Worker threads.
    pub threads: usize,
}

impl Default for MatrixSpec {
    /// The matrix: the 7 Chapter 9 scenarios and Appendix E, seeds 1-10, 250, 400 and
    /// 500 Hz, 3 cycles (240 runs of 90 s).
    fn default() -> Self {
        Self {
            scenarios: SCENARIOS.iter().map(|s| s.name.to_string()).collect(),
            seeds: (1..=10).collect(),
            rates_hz: vec![250.0, 400.0, 500.0],
            cycles: 3,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }
}

/// One point of the matrix.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MatrixPoint {
    /// Scenario name.
    pub scenario: String,
    /// Sensor seed.
    pub seed: u64,
    /// Control rate [Hz].
    pub rate_hz: f64,
    /// Every cycle completed with the contact pattern as planned.
    pub pass: bool,
    /// Simulated time reached [s].
    pub seconds: f64,
    /// Largest |reference - actual| of any joint [deg].
    pub max_tracking_error_deg: f64,
    /// Largest |i| / i_N of any joint.
    pub max_current_over_nominal: f64,
    /// Longest time any joint's current spent at the limit [s].
    pub max_seconds_at_limit: f64,
    /// Most full-scale current reversals of any joint.
    pub max_current_reversals: usize,
    /// Largest RMS angle error of the UKF [rad].
    pub ukf_rms_angle_error_rad: f64,
    /// Longest time the phase estimator took to see double support after a touch-down [s].
    pub max_phase_detection_delay_s: f64,
    /// The least any joint kept to its Table 7.2 range [deg]; negative past it.
    pub min_joint_limit_margin_deg: f64,
    /// Planned steps completed (the run report's `steps`).
    pub steps: usize,
    /// The least the plant's ZMP kept inside an area of support [m] (the run report's
    /// `min_zmp_margin_m`).
    pub min_zmp_margin_m: f64,
    /// Time with the ZMP on a line or point of support [s] (the run report's).
    pub zmp_on_edge_seconds: f64,
    /// Time with both feet off the ground [s] (the run report's).
    pub flight_seconds: f64,
    /// The share of the run with the GCoM outside the support polygon (the run report's).
    pub gcom_outside_support_fraction: f64,
    /// Mechanical cost of transport (the run report's).
    pub cost_of_transport: f64,
    /// Foot landings in the plant's contact forces, both feet (the run report's).
    pub landings: usize,
    /// Of them, heel strikes (`sim::foot_roll`; the dynamic walk plans them, the static gait
    /// does not).
    pub heel_strikes: usize,
    /// Lift-offs, both feet.
    pub lift_offs: usize,
    /// Of them, toe offs.
    pub toe_offs: usize,
    /// Why and when it fell, if it did.
    pub fall: Option<String>,
    /// Wall time of the run [s].
    pub wall_s: f64,
}

impl MatrixPoint {
    fn of(report: &Report, seed: u64) -> Self {
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        Self {
            scenario: report.scenario.clone(),
            seed,
            rate_hz: report.control_rate_hz,
            pass: report.completed,
            seconds: report.seconds,
            max_tracking_error_deg: report.max_tracking_error_deg_all,
            max_current_over_nominal: max(&report.peak_current_over_nominal),
            max_seconds_at_limit: max(&report.seconds_at_limit),
            max_current_reversals: report.current_reversals.iter().copied().max().unwrap_or(0),
            ukf_rms_angle_error_rad: report.ukf_rms_angle_error_rad_all,
            max_phase_detection_delay_s: report.max_phase_detection_delay_s,
            min_joint_limit_margin_deg: report.min_joint_limit_margin_rad.to_degrees(),
            steps: report.steps,
            min_zmp_margin_m: report.min_zmp_margin_m,
            zmp_on_edge_seconds: report.zmp_on_edge_seconds,
            flight_seconds: report.flight_seconds,
            gcom_outside_support_fraction: report.gcom_outside_support_fraction,
            cost_of_transport: report.cost_of_transport,
            landings: report.landings,
            heel_strikes: report.heel_strikes,
            lift_offs: report.lift_offs,
            toe_offs: report.toe_offs,
            fall: report.fall_reason.clone(),
            wall_s: report.wall_seconds,
        }
    }
}

/// Runs one point: `config`'s scenario `spec` at `rate_hz` with sensor `seed` for `cycles`.
pub fn run_point(
    config: &Config,
    spec: &ScenarioSpec,
    seed: u64,
    rate_hz: f64,
    cycles: u32,
) -> Result<MatrixPoint, String> {
    Ok(MatrixPoint::of(
        &run_report(config, spec, seed, rate_hz, cycles)?,
        seed,
    ))
}

/// The report of one point ([`run_point`]'s run; also the closed-loop speed search's).
pub fn run_report(
    config: &Config,
    spec: &ScenarioSpec,
    seed: u64,
    rate_hz: f64,
    cycles: u32,
) -> Result<Report, String> {
    let started = std::time::Instant::now();
    let mut settings = config.loop_settings();
    settings.control_rate_hz = rate_hz;
    settings.sensors.seed = seed;
    let spec = on_plant(spec, config);
    let mut run = ClosedLoop::new(&config.model, &spec, &settings).map_err(|e| e.to_string())?;
    let seconds = run.walk_seconds(cycles);
    run.run(seconds, &mut |_| {});
    Ok(run.report(started.elapsed().as_secs_f64()))
}

/// The plant `spec` runs on: the configuration's (`--set plant/...`) for a scenario on the
/// nominal plant, the scenario's own perturbation otherwise (a Chapter 9 scenario keeps what it
/// tests).
fn on_plant(spec: &ScenarioSpec, config: &Config) -> ScenarioSpec {
    if spec.perturbation == aaubot_core::sim::Perturbation::default() {
        ScenarioSpec {
            perturbation: config.plant,
            ..*spec
        }
    } else {
        *spec
    }
}

/// Runs every point of `matrix` on `config` (its model, gait, control and plant; each
/// scenario's own perturbation), `matrix.threads` at a time, writing a progress line per point
/// to `progress`. Points come back in matrix order (scenario, rate, seed).
pub fn run_matrix(
    config: &Config,
    matrix: &MatrixSpec,
    progress: &mut dyn Write,
) -> Result<Vec<MatrixPoint>, String> {
    let mut jobs = Vec::new();
    for name in &matrix.scenarios {
        let spec = *aaubot_core::sim::scenario(name)
            .ok_or_else(|| format!("unknown closed-loop scenario {name:?}"))?;
        for &rate in &matrix.rates_hz {
            for &seed in &matrix.seeds {
                jobs.push((spec, rate, seed));
            }
        }
    }
    let points = crate::pool::run_jobs(
        &jobs,
        matrix.threads,
        "matrix",
        |(spec, rate, seed)| run_point(config, spec, *seed, *rate, matrix.cycles),
        |(spec, rate, seed), point| {
            let what = match point {
                Ok(p) if p.pass => "pass".to_string(),
                Ok(p) => format!("FAIL {}", p.fall.as_deref().unwrap_or("contact off plan")),
                Err(e) => format!("error {e}"),
            };
            format!("{} seed {seed} {rate:.0} Hz: {what}", spec.name)
        },
        progress,
    )?;
    points.into_iter().collect()
}

/// The summary table: one row per scenario and rate (pass count over the seeds, worst error,
/// worst current, longest time at the limit, worst UKF error, longest phase detection delay,
/// least joint-limit margin, first fall).
pub fn table(points: &[MatrixPoint]) -> String {
    let mut s = format!(
        "{:<18} {:>6} {:>6} {:>10} {:>9} {:>9} {:>8} {:>8} {:>10}  first fall\n",
        "scenario",
        "rate",
        "pass",
        "max err",
        "max i/iN",
        "at limit",
        "UKF rms",
        "DSP late",
        "limit left"
    );
    let mut keys: Vec<(String, f64)> = Vec::new();
    for p in points {
        if !keys.iter().any(|k| k.0 == p.scenario && k.1 == p.rate_hz) {
            keys.push((p.scenario.clone(), p.rate_hz));
        }
    }
    for (name, rate) in keys {
        let row: Vec<&MatrixPoint> = points
            .iter()
            .filter(|p| p.scenario == name && p.rate_hz == rate)
            .collect();
        let passed = row.iter().filter(|p| p.pass).count();
        let max = |f: &dyn Fn(&MatrixPoint) -> f64| row.iter().map(|p| f(p)).fold(0.0, f64::max);
        let least = row
            .iter()
            .map(|p| p.min_joint_limit_margin_deg)
            .fold(f64::INFINITY, f64::min);
        let fall = row
            .iter()
            .filter_map(|p| p.fall.as_ref().map(|f| (p.seconds, p.seed, f)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map_or(String::new(), |(_, seed, f)| format!("seed {seed}: {f}"));
        s.push_str(&format!(
            "{:<18} {:>4.0}Hz {:>3}/{:<2} {:>8.2}deg {:>9.2} {:>7.2}s {:>8.1e} {:>7.2}s {:>7.2}deg  {}\n",
            name,
            rate,
            passed,
            row.len(),
            max(&|p| p.max_tracking_error_deg),
            max(&|p| p.max_current_over_nominal),
            max(&|p| p.max_seconds_at_limit),
            max(&|p| p.ukf_rms_angle_error_rad),
            max(&|p| p.max_phase_detection_delay_s),
            least,
            fall
        ));
    }
    let passed = points.iter().filter(|p| p.pass).count();
    s.push_str(&format!("{passed} of {} points pass\n", points.len()));
    s
}
