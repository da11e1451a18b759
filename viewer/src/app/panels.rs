//! The tuning panel (sliders generated from [`crate::tuning::TUNABLES`]), the gait's live
//! verdict, the parameter keys shared with the web page's JS API, and the closed-loop plots.

use super::App;
use super::plotting;
use crate::tuning::{GROUPS, Kind, Tunable, group};
use aaubot_core::config::Config;
use aaubot_core::dynamics::control_model::ACTUATED;
use aaubot_core::model::RobotModel;
use aaubot_core::sim::{ClosedLoop, Perturbation, Telemetry};
use aaubot_core::trajectory::{GaitParams, GaitPlan};
use egui_plot::{Bar, BarChart, Line, Plot, PlotPoints, Polygon};

/// Sample rate of the verdict's check [Hz]: coarse enough to follow a slider in the browser;
/// `aaubot trajectory` checks at 100 Hz.
const VERDICT_RATE_HZ: f64 = 25.0;

/// The validity verdict of a gait (Section 7.3: V_l, V_a, V_sm) and its stability margin.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GaitVerdict {
    /// Every sample passed.
    pub valid: bool,
    /// What failed first, and when ("" when valid).
    pub reason: String,
    /// Smallest stability margin [m] (NaN when the plan could not be built).
    pub min_margin_m: f64,
    /// When it occurred [s].
    pub min_margin_time_s: f64,
}

impl GaitVerdict {
    /// Checks `gait` on `model` over one cycle at [`VERDICT_RATE_HZ`].
    pub fn of(model: &RobotModel, gait: &GaitParams) -> Self {
        match GaitPlan::new(model, gait) {
            Err(e) => Self {
                valid: false,
                reason: e.to_string(),
                min_margin_m: f64::NAN,
                min_margin_time_s: f64::NAN,
            },
            Ok(plan) => {
                let ev = plan.evaluate(VERDICT_RATE_HZ, 2f64.to_radians(), false);
                Self {
                    valid: ev.valid(),
                    reason: ev
                        .first_invalid
                        .map(|i| format!("{} at t = {:.2} s", i.reason, i.time_s))
                        .unwrap_or_default(),
                    min_margin_m: ev.min_margin_m,
                    min_margin_time_s: ev.min_margin_time_s,
                }
            }
        }
    }

    /// One line: `valid, min. margin 28.1 mm at 12.30 s` or `invalid: ...`.
    pub fn describe(&self) -> String {
        let margin = if self.min_margin_m.is_finite() {
            format!(
                "min. stability margin {:.1} mm at {:.2} s",
                1e3 * self.min_margin_m,
                self.min_margin_time_s
            )
        } else {
            "no margin".into()
        };
        if self.valid {
            format!("valid, {margin}")
        } else {
            format!("invalid: {}; {margin}", self.reason)
        }
    }
}

impl App {
    /// Sets a parameter by key: `scenario`, `speed` (0-8], `playing`, `show` (the view's layers,
    /// as `aaubot render --show`), `camera` (front, side, top, follow, as the view's buttons),
    /// `quality` (the 3-D view's: auto, full, fast; [`crate::draw_list::ViewQuality`]),
    /// `gait.<field>`,
    /// `model/<JSON pointer>`, `control/<JSON pointer>`, `plant/<field>` (the keys of
    /// [`crate::tuning::TUNABLES`] and more). Values are text (numbers, true / false, a choice's
    /// name). A bad key or value is refused with the reason and nothing changes.
    pub fn set_param(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "speed" => {
                let v: f64 = value.trim().parse().map_err(|_| {
                    format!(
                        "speed {}: not a number",
                        aaubot_core::limits::echo_quoted(value)
                    )
                })?;
                if !(v.is_finite() && v > 0.0 && v <= 8.0) {
                    return Err(format!("speed {v}: must be in (0, 8]"));
                }
                self.speed = v;
                Ok(())
            }
            "show" => {
                let layers =
                    crate::draw_list::Layers::parse(value).map_err(|e| format!("show {e}"))?;
                self.set_layers(layers);
                Ok(())
            }
            "quality" => {
                self.view_quality =
                    crate::draw_list::ViewQuality::parse(value.trim()).ok_or_else(|| {
                        format!(
                            "quality {}: not auto, full or fast",
                            aaubot_core::limits::echo_quoted(value)
                        )
                    })?;
                Ok(())
            }
            "camera" => {
                let preset = crate::camera::CameraPreset::parse(value.trim()).ok_or_else(|| {
                    format!(
                        "camera {}: not front, side, top or follow",
                        aaubot_core::limits::echo_quoted(value)
                    )
                })?;
                self.set_camera(preset);
                Ok(())
            }
            "playing" => {
                self.playing = match value.trim() {
                    "true" | "1" => true,
                    "false" | "0" => false,
                    other => {
                        return Err(format!(
                            "playing {}: not true or false",
                            aaubot_core::limits::echo_quoted(other)
                        ));
                    }
                };
                Ok(())
            }
            _ if key.starts_with("gait.") => {
                self.set_gait_parameter(key.trim_start_matches("gait."), value)
            }
            _ => {
                let result = self.set_config(key, value);
                self.control_edits.clear();
                self.model_edits.clear();
                result
            }
        }
    }

    /// Reads a parameter (the keys of [`App::set_param`]) as JSON.
    pub fn get_param(&self, key: &str) -> Result<serde_json::Value, String> {
        use serde_json::Value;
        match key {
            "speed" => Ok(Value::from(self.speed)),
            "playing" => Ok(Value::from(self.playing)),
            "show" => Ok(Value::from(self.layers().names())),
            "camera" => Ok(Value::from(self.camera_preset().name())),
            "quality" => Ok(Value::from(self.view_quality.name())),
            _ => self.config.get(key).map_err(|e| e.message),
        }
    }

    /// The default of a parameter: the thesis's value the core's `Default` gives (the plant's
    /// is the current scenario's own perturbation).
    pub fn default_param(&self, key: &str) -> Result<serde_json::Value, String> {
        Config::for_scenario(&self.config.scenario)
            .get(key)
            .map_err(|e| e.message)
    }

    /// Sets field `field` of the closed-loop plant's perturbation (`mass`:
    /// nominal / torso / legs, `gear_stiffness_factor`, `coulomb_factor`).
    pub fn set_plant_parameter(&mut self, field: &str, value: &str) -> Result<(), String> {
        self.set_config(&format!("plant/{field}"), value)
    }

    /// What a test or a user script wants to know of the run shown: `time_s`, `scenario`,
    /// `playing`, `fallen`, `message`, `recorded_scenes`, and for the closed-loop scenarios
    /// `phase` (the estimated support phase), `max_tracking_error_deg` (largest |reference -
    /// actual| of any joint so far), `compensation_rad` (the balance controller's theta_16 and
    /// theta_17 corrections at the instant shown) and `gait_valid`; `drawer_open` and
    /// `help_open` (the narrow layout's controls drawer and the keyboard help).
    pub fn status(&self) -> serde_json::Value {
        let message = self.message.clone();
        let mut v = serde_json::json!({
            "time_s": self.scene().map_or(0.0, |s| s.time_s),
            "scenario": self.scenario(),
            "playing": self.playing,
            "fallen": message.as_deref().is_some_and(|m| m.contains("fell")),
            "message": message,
            "recorded_scenes": self.history_len(),
            "gait_valid": self.verdict.valid,
            "drawer_open": self.drawer_open(),
            "help_open": self.help_open(),
        });
        if let Some(run) = self.run.as_ref().and_then(|r| r.closed_loop()) {
            let max_err = run
                .telemetry
                .iter()
                .flat_map(|s| (0..ACTUATED.len()).map(move |k| (s.q_ref[k] - s.q[k]).abs()))
                .fold(0.0, f64::max);
            // The sample of the instant shown (the run may have been computed further).
            let shown = self.scene().map_or(f64::INFINITY, |s| s.time_s);
            let k = run.telemetry.partition_point(|s| s.time_s <= shown + 1e-9);
            let last = run.telemetry[..k].last();
            v["phase"] = serde_json::Value::from(last.map(|s| format!("{:?}", s.phase)));
            v["max_tracking_error_deg"] = serde_json::Value::from(max_err.to_degrees());
            v["compensation_rad"] = serde_json::Value::from(
                last.map_or(vec![0.0, 0.0], |s| s.compensation_rad.to_vec()),
            );
        }
        v
    }

    /// The plant perturbation of the closed-loop scenarios.
    pub fn plant(&self) -> &Perturbation {
        &self.config.plant
    }

    /// The gait's validity verdict (Section 7.3), kept up to date with every gait change.
    pub fn verdict(&self) -> &GaitVerdict {
        &self.verdict
    }

    /// Screen rectangle [points] of parameter `key`'s widget in the last frame, and whether it
    /// was visible (not scrolled away); `None` when it was not drawn.
    pub fn widget_rect(&self, key: &str) -> Option<(egui::Rect, bool)> {
        self.rects.get(key).map(|r| (*r, r.is_positive()))
    }

    /// Back to the thesis defaults: gait, model, control and the scenario's own plant.
    pub fn reset_all(&mut self) {
        let defaults = Config::for_scenario(&self.config.scenario);
        let _ = self.adopt(Ok(defaults), "");
        self.drafts.clear();
        self.draft_verdict = None;
        self.control_edits.clear();
        self.model_edits.clear();
        self.refresh_edits();
        self.message = None;
    }

    /// The gait verdict line, live while a trajectory slider is dragged.
    pub(super) fn verdict_line(&self, ui: &mut egui::Ui) {
        let (what, v) = match &self.draft_verdict {
            Some((key, v)) => (format!("Gait with {key} as dragged: "), v),
            None => ("Gait: ".to_string(), &self.verdict),
        };
        let colour = if v.valid {
            egui::Color32::from_rgb(20, 140, 50)
        } else {
            egui::Color32::from_rgb(190, 30, 30)
        };
        ui.colored_label(colour, format!("{what}{}", v.describe()));
    }

    /// Sliders, switches and choices of every group of the parameter table.
    pub(super) fn tuning_panel(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.heading("Tuning");
            let r = ui.button("Reset all to thesis defaults");
            self.rects.insert("reset-all".into(), r.rect);
            if r.clicked() {
                self.reset_all();
            }
        });
        self.verdict_line(ui);
        // The configuration as JSON once per frame, not once per slider.
        let values = Values::of(&self.config);
        for (k, name) in GROUPS.iter().enumerate() {
            egui::CollapsingHeader::new(*name)
                .id_salt(*name)
                // Balance opens by default: the gains a user tries first.
                .default_open(k == 0)
                .show(ui, |ui| {
                    if name.starts_with("Plant") && !self.is_closed_loop() {
                        ui.label("(acts on the closed-loop scenarios: choose one above)");
                    }
                    for t in group(name) {
                        let current = values.get(t.key).unwrap_or_default();
                        self.tunable_ui(ui, t, current);
                    }
                });
        }
    }

    pub(super) fn is_closed_loop(&self) -> bool {
        self.run.as_ref().is_some_and(|r| r.closed_loop().is_some())
    }

    /// One entry's widget; its rectangle is kept for [`App::widget_rect`].
    fn tunable_ui(&mut self, ui: &mut egui::Ui, t: &'static Tunable, current: serde_json::Value) {
        let default = self
            .default_param_cached(t.key)
            .map_or("?".into(), |d| d.to_string());
        let hover = format!("{} - default {default} - {}", t.key, t.reference);
        let mut apply: Option<String> = None;
        let response = match t.kind {
            Kind::Number { min, max, log } => {
                let mut v = self
                    .drafts
                    .get(t.key)
                    .copied()
                    .unwrap_or_else(|| current.as_f64().unwrap_or(f64::NAN));
                let r = ui.add(
                    egui::Slider::new(&mut v, min..=max)
                        .logarithmic(log)
                        // A value set beyond the range (typed, or by setParam) is kept.
                        .clamping(egui::SliderClamping::Edits)
                        .text(t.label_with_unit()),
                );
                if r.changed() && v.is_finite() {
                    self.drafts.insert(t.key.to_string(), v);
                    if let Some(field) = t.key.strip_prefix("gait.") {
                        self.preview_gait(t.key, field, v);
                    }
                }
                // Applied on release: a drag restarts the run once, not every frame.
                if !r.is_pointer_button_down_on()
                    && let Some(v) = self.drafts.remove(t.key)
                {
                    apply = Some(v.to_string());
                }
                r
            }
            Kind::Switch => {
                let mut on = current.as_bool().unwrap_or(false);
                let r = ui.checkbox(&mut on, t.label);
                if r.changed() {
                    apply = Some(on.to_string());
                }
                r
            }
            Kind::Choice(options) => {
                let now = current.as_str().unwrap_or("?").to_string();
                let mut chosen = now.clone();
                let r = egui::ComboBox::new(t.key, t.label)
                    .selected_text(chosen.clone())
                    .show_ui(ui, |ui| {
                        for o in options {
                            ui.selectable_value(&mut chosen, o.to_string(), *o);
                        }
                    })
                    .response;
                if chosen != now {
                    apply = Some(chosen);
                }
                r
            }
        };
        let response = response.on_hover_text(hover);
        let visible = response.rect.intersect(ui.clip_rect());
        self.rects.insert(
            t.key.to_string(),
            if visible.is_positive() {
                response.rect
            } else {
                egui::Rect::NOTHING
            },
        );
        if let Some(value) = apply {
            if t.key.starts_with("gait.") {
                self.draft_verdict = None;
            }
            let _ = self.set_param(t.key, &value);
        }
    }

    /// The defaults of the table's entries for the hover texts, computed once per scenario
    /// (only the plant's depend on it).
    fn default_param_cached(&mut self, key: &str) -> Option<serde_json::Value> {
        if self.defaults.0 != self.config.scenario {
            let defaults = Config::for_scenario(&self.config.scenario);
            let table = crate::tuning::TUNABLES
                .iter()
                .filter_map(|t| Some((t.key.to_string(), defaults.get(t.key).ok()?)))
                .collect();
            self.defaults = (self.config.scenario.clone(), table);
        }
        self.defaults.1.get(key).cloned()
    }

    /// The verdict of the gait with `field` at `value` (a slider being dragged).
    fn preview_gait(&mut self, key: &str, field: &str, value: f64) {
        let mut json = serde_json::to_value(&self.config.gait).unwrap_or_default();
        if let Some(slot) = json.get_mut(field) {
            *slot = serde_json::Value::from(value);
        }
        let verdict = match serde_json::from_value::<GaitParams>(json) {
            Ok(g) => match g.validate() {
                Ok(()) => GaitVerdict::of(&self.config.model, &g),
                Err(e) => GaitVerdict {
                    valid: false,
                    reason: format!("{e}"),
                    min_margin_m: f64::NAN,
                    min_margin_time_s: f64::NAN,
                },
            },
            Err(e) => GaitVerdict {
                valid: false,
                reason: e.to_string(),
                min_margin_m: f64::NAN,
                min_margin_time_s: f64::NAN,
            },
        };
        self.draft_verdict = Some((key.to_string(), verdict));
    }
}

/// The tunable parts of the configuration as JSON, for one frame of the panel.
struct Values {
    gait: serde_json::Value,
    control: serde_json::Value,
    plant: serde_json::Value,
}

impl Values {
    fn of(config: &Config) -> Self {
        Self {
            gait: serde_json::to_value(&config.gait).unwrap_or_default(),
            control: serde_json::to_value(&config.control).unwrap_or_default(),
            plant: serde_json::to_value(config.plant).unwrap_or_default(),
        }
    }

    /// The value of a `gait.`, `control/` or `plant/` key.
    fn get(&self, key: &str) -> Option<serde_json::Value> {
        if let Some(field) = key.strip_prefix("gait.") {
            self.gait.get(field).cloned()
        } else if let Some(pointer) = key.strip_prefix("control") {
            self.control.pointer(pointer).cloned()
        } else if let Some(field) = key.strip_prefix("plant/") {
            self.plant.get(field).cloned()
        } else {
            None
        }
    }
}

/// The closed loop's telemetry (every 5th control sample), on the time axis `link`: the
/// chosen joint's reference, actual and estimated angle, the tracking and estimation errors of
/// all joints, the joint's current against nominal, the balance point in x and y against the
/// plan, and the support polygon with the GCoM and ZMP paths; then the buses' load.
pub(super) fn closed_loop_plots(
    ui: &mut egui::Ui,
    run: &ClosedLoop,
    link: egui::Id,
    joint: &mut usize,
) {
    let model = run.plant().model();
    let tel = &run.telemetry;
    let max_points = plotting::points_for(ui);
    let series = |f: &dyn Fn(&Telemetry) -> f64| -> PlotPoints {
        let line = tel.iter().step_by(5).map(|s| [s.time_s, f(s)]).collect();
        plotting::decimated(line, max_points).into()
    };
    let a = (*joint).min(ACTUATED.len() - 1);
    egui::ComboBox::from_label("Joint")
        .selected_text(model.joint_label(ACTUATED[a]))
        .show_ui(ui, |ui| {
            for (k, j) in ACTUATED.iter().enumerate() {
                ui.selectable_value(joint, k, model.joint_label(*j));
            }
        });
    ui.label("angle [deg]: reference, actual, UKF estimate");
    plotting::show(
        ui,
        120.0,
        Plot::new("joint angle")
            .legend(egui_plot::Legend::default())
            .link_axis(link, [true, false]),
        |p| {
            p.line(Line::new("reference", series(&|s| s.q_ref[a].to_degrees())));
            p.line(Line::new("actual", series(&|s| s.q[a].to_degrees())));
            p.line(Line::new("estimate", series(&|s| s.q_est[a].to_degrees())));
        },
    );
    // An error of this joint and the largest of all joints, `scale` x (a - b).
    let error_plot = |ui: &mut egui::Ui,
                      id: &str,
                      label: &str,
                      scale: f64,
                      a_of: &dyn Fn(&Telemetry, usize) -> f64,
                      b_of: &dyn Fn(&Telemetry, usize) -> f64| {
        ui.label(label);
        plotting::show(
            ui,
            100.0,
            Plot::new(id)
                .legend(egui_plot::Legend::default())
                .link_axis(link, [true, false]),
            |p| {
                p.line(Line::new(
                    "this joint",
                    series(&|s| scale * (a_of(s, a) - b_of(s, a))),
                ));
                p.line(Line::new(
                    "largest |error|",
                    series(&|s| {
                        (0..ACTUATED.len())
                            .map(|k| scale * (a_of(s, k) - b_of(s, k)).abs())
                            .fold(0.0, f64::max)
                    }),
                ));
            },
        );
    };
    error_plot(
        ui,
        "tracking error",
        "tracking error [deg]: this joint, and the largest of all joints",
        1f64.to_degrees(),
        &|s, k| s.q_ref[k],
        &|s, k| s.q[k],
    );
    error_plot(
        ui,
        "estimate error",
        "UKF estimate - truth [mrad]: this joint, and the largest of all joints",
        1e3,
        &|s, k| s.q_est[k],
        &|s, k| s.q[k],
    );
    let nominal = model
        .drive(ACTUATED[a])
        .map_or(1.0, |d| d.motor.nominal_current_a);
    ui.label("motor current / i_N (the limit is 2, Eq. 6.17)");
    plotting::show(
        ui,
        90.0,
        Plot::new("current").link_axis(link, [true, false]),
        |p| {
            p.line(Line::new("i / i_N", series(&|s| s.current_a[a] / nominal)));
        },
    );
    for (axis, name) in [(0, "x"), (1, "y")] {
        ui.label(format!(
            "balance {name} [m]: planned GCoM, actual GCoM, the ZMP the controller used"
        ));
        plotting::show(
            ui,
            100.0,
            Plot::new(format!("balance {name}"))
                .legend(egui_plot::Legend::default())
                .link_axis(link, [true, false])
                .x_axis_label("t [s]"),
            |p| {
                p.line(Line::new("planned", series(&|s| s.gcom_ref[axis])));
                p.line(Line::new("actual", series(&|s| s.gcom[axis])));
                p.line(Line::new("used ZMP", series(&|s| s.zmp_est[axis])));
            },
        );
    }
    support_plot(ui, run);
    bus_load_plot(ui, run);
}

/// Top view: the support polygon now, with the paths of the planned and actual GCoM and of the
/// ZMP estimate so far; in the dynamic walk also the planned and actual DCM (what its
/// stabiliser feeds back, `stabilizer::dcm_path`, with z_c the GCoM's height now).
fn support_plot(ui: &mut egui::Ui, run: &ClosedLoop) {
    let dynamic = run.spec().task.walks_dynamic();
    ui.label(if dynamic {
        "top view [m]: support polygon now, planned and actual GCoM, ZMP estimate, planned and actual DCM"
    } else {
        "top view [m]: support polygon now, planned and actual GCoM, ZMP estimate"
    });
    // Off screen nothing is computed: the scene for the polygon, the DCM paths.
    let height = 180.0;
    if !plotting::on_screen(ui, height) {
        return;
    }
    let tel = &run.telemetry;
    // Paths in the plane: every 5th sample, and further thinned to the plot's points.
    let stride = 5 * (tel.len() / 5 / plotting::points_for(ui)).max(1);
    let path = |f: &dyn Fn(&Telemetry) -> [f64; 2]| -> PlotPoints {
        tel.iter().step_by(stride).map(f).collect::<Vec<_>>().into()
    };
    let polygon = aaubot_core::scene::Scene::from_plant(run.plant(), run.state(), run.outputs())
        .ok()
        .map(|now| {
            now.support_polygon_m
                .iter()
                .map(|p| [p.x, p.y])
                .collect::<Vec<_>>()
        });
    let dcm = dynamic.then(|| dcm_paths(run));
    Plot::new("support")
        .height(height)
        .data_aspect(1.0)
        .legend(egui_plot::Legend::default())
        .show(ui, |p| {
            if let Some(poly) = polygon.filter(|p| p.len() > 2) {
                p.polygon(Polygon::new("support polygon", PlotPoints::from(poly)));
            }
            p.line(Line::new("planned GCoM", path(&|s| s.gcom_ref)));
            p.line(Line::new("actual GCoM", path(&|s| s.gcom)));
            p.line(Line::new("ZMP estimate", path(&|s| s.zmp_est)));
            if let Some([planned, actual]) = dcm {
                p.line(Line::new("planned DCM", PlotPoints::from(planned)));
                p.line(Line::new("actual DCM", PlotPoints::from(actual)));
            }
        });
}

/// The planned and actual DCM along the telemetry (every 5th sample, as the other paths).
fn dcm_paths(run: &ClosedLoop) -> [Vec<[f64; 2]>; 2] {
    use aaubot_core::control::stabilizer::{com_height, dcm_path};
    let model = run.plant().model();
    let omega = (model.gravity() / com_height(model, &run.state().q).max(0.1)).sqrt();
    let samples: Vec<&Telemetry> = run.telemetry.iter().step_by(5).collect();
    let t: Vec<f64> = samples.iter().map(|s| s.time_s).collect();
    let of = |f: &dyn Fn(&Telemetry) -> [f64; 2]| {
        let c: Vec<[f64; 2]> = samples.iter().map(|s| f(s)).collect();
        dcm_path(&t, &c, omega)
    };
    [of(&|s| s.gcom_ref), of(&|s| s.gcom)]
}

/// Load of each CAN bus per control cycle: measured on the simulated buses when the loop runs
/// through frames (the last cycle, and the largest so far), else the worst-case model of the
/// loop's frames (current commands, one TxPDO per drive; Appendix B, `aaubot busload`).
fn bus_load_plot(ui: &mut egui::Ui, run: &ClosedLoop) {
    use aaubot_core::io::busload::{BIT_RATE, CycleMode, cycle_load};
    use aaubot_core::io::canopen::CommandKind;
    let rate_hz = run.settings().control_rate_hz;
    let bars: Vec<Bar> = match run.frame_io() {
        Some(io) => {
            ui.label(format!(
                "CAN bus load at {rate_hz:.0} Hz [%], measured: last cycle (largest so far)"
            ));
            io.bus
                .stats()
                .iter()
                .map(|b| {
                    let now = f64::from(b.cycle_bits) * rate_hz / BIT_RATE;
                    Bar::new(f64::from(b.bus), 100.0 * now).name(format!(
                        "bus {}: max {:.1} %, {} deadline misses",
                        b.bus,
                        100.0 * b.max_load,
                        b.deadline_misses
                    ))
                })
                .collect()
        }
        None => {
            ui.label(format!(
                "CAN bus load at {rate_hz:.0} Hz [%] (worst-case stuffing, current commands)"
            ));
            cycle_load(CycleMode::Single(CommandKind::Current), 1, rate_hz)
                .iter()
                .map(|b| Bar::new(f64::from(b.bus), 100.0 * b.load).name(format!("bus {}", b.bus)))
                .collect()
        }
    };
    plotting::show(
        ui,
        100.0,
        Plot::new("bus load")
            .include_y(0.0)
            .include_y(100.0)
            .x_axis_label("bus"),
        |p| p.bar_chart(BarChart::new("load", bars).width(0.6)),
    );
}
