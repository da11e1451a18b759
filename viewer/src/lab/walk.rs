//! A closed-loop walk stepped a budget at a time with the gait lab's recorders on it: the
//! walks behind `aaubot gait-report` and `aaubot export c3d` (stepped to the end in one loop)
//! and behind the page's gait analysis (stepped a few milliseconds per frame, so the page
//! stays live and shows the progress).

use super::gait_lab::{C3dRecorder, Recording};
use super::gait_report::{GaitRecorder, Walk, walk_seconds};
use aaubot_core::config::Config;
use aaubot_core::sim::ClosedLoop;

/// A walk in progress.
pub struct LabWalk {
    run: ClosedLoop,
    steps: usize,
    done: usize,
    fell: Option<String>,
    gait: Option<GaitRecorder>,
    c3d: Option<C3dRecorder>,
}

impl LabWalk {
    /// `steps` control samples of `run`, recording the gait report's samples when `gait` and a
    /// C3D file (a frame every `every` samples) when `c3d` names the configuration.
    pub fn with_run(
        run: ClosedLoop,
        steps: usize,
        gait: bool,
        c3d: Option<(&Config, usize)>,
    ) -> Result<Self, String> {
        let c3d = match c3d {
            Some((config, every)) => Some(C3dRecorder::new(config, &run, steps, every)?),
            None => None,
        };
        Ok(Self {
            gait: gait.then(|| GaitRecorder::new(&run, steps)),
            c3d,
            run,
            steps,
            done: 0,
            fell: None,
        })
    }

    /// The gait report's walk of `config` at sensor seed `seed` (two cycles and a second), with
    /// a C3D recording at the control rate when `with_c3d`.
    pub fn for_report(config: &Config, seed: u64, with_c3d: bool) -> Result<Self, String> {
        let spec = aaubot_core::sim::scenario(&config.scenario)
            .ok_or_else(|| format!("{} is not a closed-loop scenario", config.scenario))?;
        let spec = aaubot_core::sim::ScenarioSpec {
            perturbation: config.plant,
            ..*spec
        };
        let mut settings = config.loop_settings();
        settings.sensors.seed = seed;
        let run = ClosedLoop::new(&config.model, &spec, &settings).map_err(|e| e.to_string())?;
        let seconds = walk_seconds(run.plan().cycle_s());
        let steps = (seconds * run.settings().control_rate_hz).round() as usize;
        Self::with_run(run, steps, true, with_c3d.then_some((config, 1)))
    }

    /// Steps at most `max_steps` control samples; true when the walk has ended (its length
    /// reached, or the robot fell).
    pub fn advance(&mut self, max_steps: usize) -> bool {
        for _ in 0..max_steps {
            if self.is_finished() {
                break;
            }
            if !self.run.step() {
                self.fell = Some(self.run.fell().unwrap_or("the loop stopped").to_string());
                break;
            }
            self.done += 1;
            if let Some(g) = self.gait.as_mut() {
                g.observe(&self.run);
            }
            if let Some(c) = self.c3d.as_mut() {
                c.observe(&self.run);
            }
        }
        self.is_finished()
    }

    /// The walk has ended.
    pub fn is_finished(&self) -> bool {
        self.done >= self.steps || self.fell.is_some()
    }

    /// The fraction walked, 0 to 1.
    pub fn progress(&self) -> f64 {
        if self.is_finished() {
            1.0
        } else {
            self.done as f64 / self.steps.max(1) as f64
        }
    }

    /// Simulated seconds walked and planned.
    pub fn seconds(&self) -> (f64, f64) {
        let rate = self.run.settings().control_rate_hz;
        (self.done as f64 / rate, self.steps as f64 / rate)
    }

    /// Steps to the end, calling `progress(walked_s, planned_s)` every tenth of the walk.
    pub fn run_to_end(&mut self, progress: &mut dyn FnMut(f64, f64)) {
        let tenth = (self.steps / 10).max(1);
        while !self.advance(tenth) {
            let (done, total) = self.seconds();
            progress(done, total);
        }
    }

    /// What was recorded: the report's walk and the C3D recording, those asked for.
    pub fn finish(self) -> (Option<Walk>, Option<Recording>) {
        let fell = self.fell;
        (
            self.gait.map(|g| g.finish(fell.clone())),
            self.c3d.map(|c| c.finish(fell)),
        )
    }
}
