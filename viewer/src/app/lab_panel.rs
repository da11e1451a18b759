//! The app's gait analysis: the gait report and the C3D file of the configuration shown, as
//! `aaubot gait-report` and `aaubot export c3d` make them (the same [`crate::lab`] code), walked
//! in the background a slice of each frame so the page stays live and shows its progress;
//! then the report's curves over the gait cycle against the healthy band, the ground reaction
//! forces, the temporal-spatial table, and the files to download (page) or save (desktop).

use super::plotting;
use crate::lab::gait_lab::Recording;
use crate::lab::gait_report::{self, CURVES, GaitReport, Walk};
use crate::lab::walk::LabWalk;
use aaubot_core::config::Config;

/// The sensor seed of the page's analysis (one walk of each; the CLI takes several seeds).
pub const ANALYSIS_SEED: u64 = 1;

/// Share of a frame's interval the analysis may step for, and its bounds [s]: half the frame,
/// so a slow renderer (a software GPU at 2 frames/s) still walks at half speed, and at least
/// 8 ms, at most 250 ms, so the page answers within a quarter second.
const FRAME_SHARE: f64 = 0.5;
const BUDGET_S: (f64, f64) = (0.008, 0.25);

/// Control samples stepped between clock readings.
const STEPS_PER_CHECK: usize = 8;

/// What the analysis has made.
pub struct LabFiles {
    /// The report, as `report.json` holds it.
    pub report: GaitReport,
    /// `report.json`.
    pub json: String,
    /// `report.html`, self-contained (its figures inline).
    pub html: String,
    /// The C3D file of the analysed walk (markers, two force platforms, events).
    pub c3d: Vec<u8>,
}

/// A gait analysis: walking, done, or failed with a reason.
pub enum LabJob {
    /// Walking the configuration (with its C3D recording), then the healthy reference.
    Walking {
        /// The configuration analysed.
        config: Box<Config>,
        /// Its walk, and the healthy reference's (none when the configuration is the healthy
        /// reference itself: its own walk is the band).
        walks: Box<[Option<LabWalk>; 2]>,
        /// Walks that have ended.
        finished: Vec<(Walk, Option<Recording>)>,
    },
    /// The report and files.
    Done(Box<LabFiles>),
    /// Why no report could be made.
    Failed(String),
}

impl LabJob {
    /// Starts the analysis of `config` (a closed-loop scenario).
    pub fn start(config: &Config) -> Self {
        let walks = || -> Result<[Option<LabWalk>; 2], String> {
            let healthy = gait_report::healthy_reference(config)?;
            let own = LabWalk::for_report(config, ANALYSIS_SEED, true)?;
            let reference = if healthy.preset_json() == config.preset_json() {
                None
            } else {
                Some(LabWalk::for_report(&healthy, ANALYSIS_SEED, false)?)
            };
            Ok([Some(own), reference])
        };
        match walks() {
            Ok(walks) => LabJob::Walking {
                config: Box::new(config.clone()),
                walks: Box::new(walks),
                finished: Vec::new(),
            },
            Err(e) => LabJob::Failed(format!("gait analysis: {e}")),
        }
    }

    /// Walks for at most `budget_s` of wall time (checked every few samples); builds the
    /// report when the walks have ended.
    pub fn advance(&mut self, budget_s: f64) {
        let started = web_time::Instant::now();
        let LabJob::Walking {
            config,
            walks,
            finished,
        } = self
        else {
            return;
        };
        for slot in walks.iter_mut() {
            let Some(walk) = slot.as_mut() else {
                continue;
            };
            while !walk.advance(STEPS_PER_CHECK) {
                if started.elapsed().as_secs_f64() >= budget_s {
                    return;
                }
            }
            if let Some(walk) = slot.take() {
                let (gait, recording) = walk.finish();
                finished.push((gait.expect("a report walk records the gait"), recording));
            }
        }
        let config = config.clone();
        let finished = core::mem::take(finished);
        *self = match assemble(&config, finished) {
            Ok(files) => LabJob::Done(Box::new(files)),
            Err(e) => LabJob::Failed(format!("gait analysis: {e}")),
        };
    }

    /// Progress 0 to 1, and what is being walked.
    pub fn progress(&self) -> (f64, String) {
        match self {
            LabJob::Walking {
                walks, finished, ..
            } => {
                let total = finished.len() + walks.iter().flatten().count();
                let current = walks.iter().flatten().next();
                let part = current.map_or(0.0, LabWalk::progress);
                let what = match current {
                    Some(w) => {
                        let (done, planned) = w.seconds();
                        let which = if finished.is_empty() {
                            "this gait"
                        } else {
                            "the healthy reference"
                        };
                        format!("walking {which}: {done:.0} of {planned:.0} s")
                    }
                    None => "building the report".into(),
                };
                ((finished.len() as f64 + part) / total.max(1) as f64, what)
            }
            LabJob::Done(_) => (1.0, "done".into()),
            LabJob::Failed(why) => (0.0, why.clone()),
        }
    }

    /// The files, once done.
    pub fn files(&self) -> Option<&LabFiles> {
        match self {
            LabJob::Done(files) => Some(files),
            _ => None,
        }
    }

    /// The state's name: `walking`, `done` or `failed`.
    pub fn state(&self) -> &'static str {
        match self {
            LabJob::Walking { .. } => "walking",
            LabJob::Done(_) => "done",
            LabJob::Failed(_) => "failed",
        }
    }
}

/// The report and files of the finished walks (the first is the configuration's, with its
/// C3D recording; the second, if any, the healthy reference's).
fn assemble(
    config: &Config,
    mut finished: Vec<(Walk, Option<Recording>)>,
) -> Result<LabFiles, String> {
    if finished.is_empty() {
        return Err("no walk was recorded".into());
    }
    let (walk, recording) = finished.remove(0);
    let recording = recording.ok_or("the walk recorded no C3D")?;
    let reference: Vec<Walk> = finished.into_iter().map(|(w, _)| w).collect();
    let walks = [walk];
    let band = if reference.is_empty() {
        &walks[..]
    } else {
        &reference[..]
    };
    let fell = walks[0].fell().map(str::to_string);
    let report =
        gait_report::assemble(config, &[ANALYSIS_SEED], &walks, band).map_err(|e| match fell {
            Some(why) => format!("{e}; the walk fell: {why}"),
            None => e,
        })?;
    let [walk] = walks;
    let kinematics = gait_report::kinematics_png(&report);
    let kinetics = gait_report::kinetics_png(&report, &walk);
    let moments = gait_report::moments_png(&report);
    Ok(LabFiles {
        json: serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?,
        html: gait_report::html(&report, &kinematics, &kinetics, &moments),
        c3d: recording.c3d.to_bytes()?,
        report,
    })
}

/// The wall time the analysis may take this frame, from the frame's interval.
pub fn frame_budget_s(wall_dt_s: f64) -> f64 {
    let dt = if wall_dt_s.is_finite() {
        wall_dt_s
    } else {
        0.0
    };
    (FRAME_SHARE * dt).clamp(BUDGET_S.0, BUDGET_S.1)
}

/// The report's figures in the app: the kinematic curves over the gait cycle (right and left
/// against the healthy band) and the vertical ground reaction forces.
pub fn report_plots(ui: &mut egui::Ui, files: &LabFiles) {
    use egui_plot::{Legend, Line, Plot, PlotPoints};
    let r = &files.report;
    let cycle = |values: &[f64]| -> PlotPoints {
        values
            .iter()
            .enumerate()
            .map(|(i, v)| [i as f64, *v])
            .collect::<Vec<_>>()
            .into()
    };
    let right = egui::Color32::from_rgb(30, 150, 60);
    let left = egui::Color32::from_rgb(30, 90, 200);
    let band = egui::Color32::from_gray(150);
    // The curves share the gait-cycle axis: zooming one zooms all.
    let link = egui::Id::unique("aaubot gait cycle axis");
    for (k, (_, title)) in CURVES.iter().enumerate() {
        ui.label(*title);
        plotting::show(
            ui,
            90.0,
            Plot::new(("gait curve", k))
                .link_axis(link, [true, false])
                .legend(Legend::default()),
            |p| {
                let [lo, hi] = &r.healthy_band[k].1;
                for (side, name) in [(0, "healthy R"), (1, "healthy L")] {
                    p.line(Line::new(format!("{name} min"), cycle(&lo[side])).color(band));
                    p.line(Line::new(format!("{name} max"), cycle(&hi[side])).color(band));
                }
                let [cr, cl] = &r.curves[k].1;
                p.line(Line::new("right", cycle(cr)).color(right));
                p.line(Line::new("left", cycle(cl)).color(left));
            },
        );
    }
    ui.label("vertical GRF [body weight]");
    plotting::show(
        ui,
        90.0,
        Plot::new("gait grf")
            .link_axis(link, [true, false])
            .x_axis_label("gait cycle [%]")
            .legend(Legend::default()),
        |p| {
            p.line(Line::new("right", cycle(&r.grf_by_weight[0])).color(right));
            p.line(Line::new("left", cycle(&r.grf_by_weight[1])).color(left));
        },
    );
}

/// A row of the temporal-spatial table: name, value of a side, unit.
type TableRow = (
    &'static str,
    fn(&gait_report::SideParameters) -> f64,
    &'static str,
);

/// The temporal-spatial table of the report.
pub fn parameter_table(ui: &mut egui::Ui, r: &GaitReport) {
    ui.label(format!(
        "{}: cadence {:.2} steps/min, speed {:.4} m/s, gait profile score {:.2} deg",
        r.pattern, r.cadence_steps_per_min, r.speed_mps, r.gait_profile_score_deg
    ));
    egui::Grid::new("gait parameters")
        .striped(true)
        .show(ui, |ui| {
            ui.label("");
            ui.label("right");
            ui.label("left");
            ui.end_row();
            let rows: [TableRow; 6] = [
                ("stride time", |p| p.stride_time_s, "s"),
                ("step time", |p| p.step_time_s, "s"),
                ("step length", |p| p.step_length_m, "m"),
                ("stance", |p| p.stance_percent, "%"),
                ("swing", |p| p.swing_percent, "%"),
                ("double support", |p| p.double_support_percent, "%"),
            ];
            for (name, f, unit) in rows {
                ui.label(format!("{name} [{unit}]"));
                for side in 0..2 {
                    ui.label(format!("{:.3}", f(&r.parameters[side])));
                }
                ui.end_row();
            }
        });
    if let Some(why) = &r.fell {
        ui.colored_label(
            egui::Color32::from_rgb(190, 30, 30),
            format!("a walk fell: {why}"),
        );
    }
}
