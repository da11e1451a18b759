//! The egui application shared by the desktop window and the web page: playback of a scenario
//! over a recorded history, the gait parameter panel (generated from the parameter struct) and
//! live plots, the preset editor, and the 3-D view. [`App::show`] lays the window out: controls
//! on the right, the 3-D view in the middle. The view is an image whose texture the host renders
//! (with [`crate::viewport::Viewport3d`]) at the size the app asks for ([`App::view_request`]),
//! from the camera the app chooses ([`App::camera_view`]); dragging orbits, scrolling zooms.
//!
//! Keyboard: Space play/pause, Right arrow one step, R reset, and more (see [`SHORTCUTS`]; "?"
//! shows them over the view). On a narrow window (a phone held upright) the controls fold into
//! a drawer below the view; one finger orbits, two fingers pinch to zoom.

use crate::camera::{CameraPreset, CameraView, OrbitCamera};
use crate::draw_list::Layers;
use aaubot_core::config::Config;
use aaubot_core::config::source::{SceneSource, scenarios};
use aaubot_core::model::RobotModel;
use aaubot_core::scene::{MarkerKind, Scene};
use aaubot_core::sim::ControlParams;
use aaubot_core::trajectory::GaitParams;

/// The documented keyboard shortcuts (key, action).
pub const SHORTCUTS: &[(&str, &str)] = &[
    ("Space", "play / pause"),
    ("Right arrow", "one step (paused)"),
    ("R", "reset to t = 0"),
    ("1 2 3 4", "camera: follow, front, side, top"),
    ("B", "show the inertia boxes"),
    ("F", "show the link frames"),
    ("G", "show the shadow"),
    ("?", "this help"),
    ("Esc", "close the help"),
];

/// What the pointer and fingers do in the 3-D view (gesture, action), shown with the keys.
pub const GESTURES: &[(&str, &str)] = &[("drag / one finger", "orbit"), ("scroll / pinch", "zoom")];

/// Below this width [points] the controls fold into a drawer under the 3-D view.
pub const NARROW_WIDTH_PT: f32 = 600.0;

/// Scenario time between recorded scenes [s].
pub const RECORD_DT_S: f64 = 0.05;

/// Playback speeds offered, as factors of real time.
pub const SPEEDS: [f64; 9] = [
    1.0 / 32.0,
    1.0 / 16.0,
    1.0 / 8.0,
    0.25,
    0.5,
    1.0,
    2.0,
    4.0,
    8.0,
];

pub use aaubot_core::config::Preset;

/// The application state.
pub struct App {
    /// The configuration (scenario, model, gait, control, plant, frames): the one every front
    /// shares; the rest of the app is UI state around it.
    config: Config,
    /// The run of `config`, built once per change.
    run: Option<SceneSource>,
    /// Recorded scenes, every [`RECORD_DT_S`] of scenario time.
    history: Vec<Scene>,
    /// What the CoM and margin plots draw of each recorded scene, in step with `history`
    /// ([`App::plot_rows`]).
    plot_rows: Vec<PlotRow>,
    /// Index of the scene shown.
    cursor: usize,
    /// Playing (advancing scenario time with the wall clock).
    pub playing: bool,
    /// Playback speed factor.
    pub speed: f64,
    /// The impulse of the "push" buttons [N s] (0.1 s on the pelvis; `aaubot push` measures
    /// what the walking robot survives: about 20-28 N s, 11-14 N s sideways on one foot).
    pub push_ns: f64,
    /// Scenario time not yet recorded [s].
    pending_s: f64,
    /// What stopped the run or was refused, shown until the next action.
    pub message: Option<String>,
    /// How the host draws the 3-D view (the `quality` parameter).
    pub view_quality: crate::draw_list::ViewQuality,
    /// Text of each gait parameter being edited.
    edits: Vec<(String, String)>,
    /// Text of each model parameter being edited, by JSON pointer (`/links/17/mass_kg`).
    model_edits: std::collections::BTreeMap<String, String>,
    /// The actuated joint (index into `ACTUATED`) the closed-loop plots show.
    plot_joint: usize,
    /// Text of each control parameter being edited, by JSON pointer.
    control_edits: std::collections::BTreeMap<String, String>,
    /// The preset editor's text.
    preset_text: String,
    /// The 3-D view.
    view: View3d,
    /// The validity verdict of the gait in use (Section 7.3).
    verdict: panels::GaitVerdict,
    /// Slider values being dragged, applied on release, by parameter key.
    drafts: std::collections::BTreeMap<String, f64>,
    /// The verdict of a gait slider's value while it is dragged.
    draft_verdict: Option<(String, panels::GaitVerdict)>,
    /// The operator panel's last answer.
    operator_reply: String,
    /// Screen rectangle of each parameter's widget in the last frame (for tests).
    rects: std::collections::BTreeMap<String, egui::Rect>,
    /// The gait-pattern selector: dysfunction (0 healthy, then `Dysfunction::ALL`), side
    /// (0 right, 1 left) and severity, applied with its button.
    pattern_draft: (usize, usize, f64),
    /// The keyboard help over the view is shown.
    help_open: bool,
    /// On a narrow window: the controls drawer is open.
    drawer_open: bool,
    /// Whether [`crate::fonts`] are installed in the context that draws the app.
    fonts_installed: bool,
    /// The gait analysis (report and C3D), walking in the background or done.
    lab: Option<lab_panel::LabJob>,
    /// The table's defaults for the hover texts, and the scenario they are for.
    defaults: (
        String,
        std::collections::BTreeMap<String, serde_json::Value>,
    ),
}

pub mod lab_panel;
mod operator;
mod panels;
mod plotting;
pub use panels::GaitVerdict;

/// A paint callback for the 3-D view ([`App::set_view_callback`]): what
/// [`egui::PaintCallback::callback`] holds for the host's renderer.
pub type ViewCallback = std::sync::Arc<dyn std::any::Any + Send + Sync>;

/// The 3-D view's camera (a preset plus the user's orbit on top of it) and its texture.
#[derive(Clone, Debug)]
struct View3d {
    preset: CameraPreset,
    /// Orbit added by dragging [rad].
    d_azimuth_rad: f32,
    d_elevation_rad: f32,
    /// Distance factor from scrolling (1 = the preset's framing).
    zoom: f32,
    /// The texture the host renders the view into, once it has one.
    texture: Option<egui::TextureId>,
    /// Or a paint callback that draws the view itself (the WebGL2 renderer's: an
    /// `egui_glow::CallbackFn`, drawn into egui's own pass).
    callback: Option<ViewCallback>,
    /// Pixel size the view occupied in the last frame.
    wanted_px: [u32; 2],
    /// What the view draws (the "show" toggles).
    layers: Layers,
}

/// Camera presets offered above the 3-D view.
const CAMERAS: [(CameraPreset, &str); 4] = [
    (CameraPreset::Follow, "Follow"),
    (CameraPreset::Front, "Front"),
    (CameraPreset::Side, "Side"),
    (CameraPreset::Top, "Top"),
];

/// Orbit per dragged pixel [rad].
const ORBIT_RAD_PER_PX: f32 = 0.008;

impl Default for App {
    fn default() -> Self {
        Self::new(RobotModel::thesis(), GaitParams::default())
    }
}

impl App {
    /// An app showing the `walk` scenario of `gait`.
    pub fn new(model: RobotModel, gait: GaitParams) -> Self {
        Self::with_config(Config::new("walk", model, gait))
    }

    /// An app showing `config` (its scenario from t = 0).
    pub fn with_config(config: Config) -> Self {
        let mut app = Self {
            config,
            run: None,
            history: Vec::new(),
            plot_rows: Vec::new(),
            cursor: 0,
            playing: false,
            speed: 1.0,
            push_ns: 15.0,
            pending_s: 0.0,
            message: None,
            view_quality: Default::default(),
            edits: Vec::new(),
            model_edits: Default::default(),
            // The left knee: the largest tracking errors of the cycle (docs/control.md).
            plot_joint: 9,
            control_edits: Default::default(),
            preset_text: String::new(),
            verdict: GaitVerdict::default(),
            drafts: Default::default(),
            draft_verdict: None,
            rects: Default::default(),
            operator_reply: String::new(),
            pattern_draft: (0, 0, 0.5),
            help_open: false,
            drawer_open: false,
            fonts_installed: false,
            lab: None,
            defaults: Default::default(),
            view: View3d {
                preset: CameraPreset::Follow,
                d_azimuth_rad: 0.0,
                d_elevation_rad: 0.0,
                zoom: 1.0,
                texture: None,
                callback: None,
                wanted_px: [960, 720],
                layers: Layers::default(),
            },
        };
        app.refresh_edits();
        app.verdict = GaitVerdict::of(&app.config.model, &app.config.gait);
        app.reset();
        app
    }

    /// The gait parameters in use.
    pub fn gait(&self) -> &GaitParams {
        &self.config.gait
    }

    /// The scene shown now, if any.
    pub fn scene(&self) -> Option<&Scene> {
        self.history.get(self.cursor)
    }

    /// Shows the scenario at time `t` (snapped to the recording's [`RECORD_DT_S`]), computing
    /// the scenes up to it; `None` when the scenario stopped before (the message says why).
    pub fn seek(&mut self, t: f64) -> Option<&Scene> {
        let target = record_index(t);
        while self.history.len() <= target && self.run.is_some() {
            self.record_next();
        }
        if self.history.len() <= target {
            return None;
        }
        self.cursor = target;
        self.scene()
    }

    /// Switches to scenario `name` (see [`scenarios`]) and restarts.
    pub fn set_scenario(&mut self, name: &str) {
        self.choose_scenario(name);
    }

    /// Recorded scenes.
    pub fn history_len(&self) -> usize {
        self.history.len()
    }

    /// Restarts the scenario at t = 0 (with the current parameters).
    pub fn reset(&mut self) {
        self.clear_history();
        match self.config.build() {
            Ok(run) => self.start(run),
            Err(e) => self.stop(e.message),
        }
    }

    /// Shows `run` from t = 0.
    fn start(&mut self, run: SceneSource) {
        self.clear_history();
        self.run = Some(run);
        self.record_next();
    }

    /// Forgets the recorded scenes (and what the plots drew of them): a run starts anew.
    fn clear_history(&mut self) {
        self.history.clear();
        self.plot_rows.clear();
        self.cursor = 0;
        self.pending_s = 0.0;
    }

    fn stop(&mut self, why: String) {
        self.playing = false;
        self.message = Some(why);
    }

    /// Computes and records the next scene; pauses with a message when the scenario fails.
    fn record_next(&mut self) {
        let Some(run) = self.run.as_mut() else {
            return;
        };
        let t = self.history.len() as f64 * RECORD_DT_S;
        match run.scene_at(t) {
            Ok(scene) => {
                self.history.push(scene);
                self.cursor = self.history.len() - 1;
            }
            Err(e) => {
                self.run = None;
                self.stop(e);
            }
        }
    }

    /// Whether the scene is a closed-loop scenario the "push" buttons can push (not the
    /// operator's session, whose walk the operator commands).
    pub fn can_push(&self) -> bool {
        matches!(self.run, Some(SceneSource::Closed(_)))
    }

    /// Pushes the simulated robot's pelvis with `impulse_ns` (x, y) [N s] over 0.1 s from the
    /// simulation's latest time on (the "push" buttons). False, with a message, when the scene
    /// is not a closed loop or the impulse is refused.
    pub fn push_pelvis(&mut self, impulse_ns: [f64; 2]) -> bool {
        let Some(run) = self.run.as_mut().and_then(SceneSource::closed_loop_mut) else {
            self.message = Some("push: only a closed-loop scenario can be pushed".into());
            return false;
        };
        match run.push(impulse_ns, 0.1) {
            Ok(()) => {
                // Show the push as it happens: jump to the newest scene.
                self.cursor = self.history.len().saturating_sub(1);
                true
            }
            Err(e) => {
                self.message = Some(format!("push: {e}"));
                false
            }
        }
    }

    /// One recorded step forward: replays the history if the cursor is behind, else computes.
    pub fn step_once(&mut self) {
        if self.cursor + 1 < self.history.len() {
            self.cursor += 1;
        } else {
            self.record_next();
        }
    }

    /// Advances playback by `wall_s` seconds of wall time at the current speed.
    pub fn advance(&mut self, wall_s: f64) {
        if !self.playing || !wall_s.is_finite() || wall_s <= 0.0 {
            return;
        }
        self.pending_s += wall_s * self.speed;
        while self.pending_s >= RECORD_DT_S && self.playing {
            self.pending_s -= RECORD_DT_S;
            self.step_once();
        }
    }

    /// The configuration shown.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Changes the configuration through `change` (one [`Config::set`] or
    /// [`Config::merge_preset`], validated once there), builds its run once and shows it from
    /// t = 0; on any problem the configuration and the run stay as they were and the message
    /// says why (`context` prefixes a refusal of the build).
    fn adopt(
        &mut self,
        change: Result<Config, aaubot_core::config::ConfigError>,
        context: &str,
    ) -> Result<(), String> {
        let next = change.map_err(|e| e.message)?;
        let run = next
            .build()
            .map_err(|e| format!("{context}{}", e.message))?;
        if next.gait != self.config.gait || next.model.params() != self.config.model.params() {
            self.verdict = GaitVerdict::of(&next.model, &next.gait);
        }
        self.config = next;
        self.start(run);
        Ok(())
    }

    /// Sets configuration `key` (the keys of [`aaubot_core::config`]) from the text `value`
    /// and restarts; the message shows a refusal.
    fn set_config(&mut self, key: &str, value: &str) -> Result<(), String> {
        let change = self.config.set(key, value);
        let context = format!("{key} = {}: ", aaubot_core::limits::echo(value.trim()));
        let result = self.adopt(change, &context);
        match &result {
            Ok(()) => self.message = None,
            Err(e) => {
                self.playing = false;
                self.message = Some(e.clone());
            }
        }
        result
    }

    /// Sets gait parameter `name` from the text `value`; on any problem the parameters stay as
    /// they were and the message says why.
    pub fn set_gait_parameter(&mut self, name: &str, value: &str) -> Result<(), String> {
        let result = self.set_config(&format!("gait.{name}"), value);
        self.refresh_edits();
        result
    }

    /// The current scenario and parameters as a preset (JSON).
    pub fn preset_json(&self) -> String {
        self.config.preset_json()
    }

    /// Loads a preset (see [`Preset`]). A bad preset (not JSON, an unknown field, an invalid
    /// value, an unknown scenario) is refused with the reason, and the running state is untouched.
    pub fn load_preset(&mut self, text: &str) -> Result<(), String> {
        let change = self.config.merge_preset(text);
        let result = self.adopt(change, "");
        match &result {
            Ok(()) => {
                self.message = None;
                self.refresh_edits();
                self.model_edits.clear();
                self.control_edits.clear();
            }
            Err(e) => {
                self.playing = false;
                self.message = Some(format!("preset refused: {e}"));
            }
        }
        result.map_err(|e| format!("preset refused: {e}"))
    }

    /// The control parameters of the closed-loop scenarios.
    pub fn control(&self) -> &ControlParams {
        &self.config.control
    }

    /// Sets the control parameter at JSON pointer `path` (into [`ControlParams`], e.g.
    /// `/balance/ki_rad_per_m_s/0` or `/phase/left_fts_defective`) from the text `value` (a
    /// number, or true / false). Validated, and tried on the scenario; on any problem nothing
    /// changes and the message says why.
    pub fn set_control_parameter(&mut self, path: &str, value: &str) -> Result<(), String> {
        let result = self.set_config(&format!("control{path}"), value);
        self.control_edits.remove(path);
        result
    }

    /// The closed loop's telemetry so far as CSV (every control sample; the columns of
    /// `aaubot run --csv`); `None` outside the closed-loop scenarios.
    pub fn telemetry_csv(&self) -> Option<String> {
        match &self.run {
            Some(run) => run.closed_loop().map(|r| r.telemetry_csv()),
            _ => None,
        }
    }

    /// Back to the thesis's and our documented defaults (docs/control.md).
    pub fn reset_control(&mut self) {
        let next = Config {
            control: ControlParams::default(),
            ..self.config.clone()
        };
        let _ = self.adopt(Ok(next), "");
        self.control_edits.clear();
        self.message = None;
    }

    fn control_panel(&mut self, ui: &mut egui::Ui) {
        let json = serde_json::to_value(&self.config.control).unwrap_or_default();
        let mut apply = None;
        let mut reset = false;
        ui.collapsing(
            "Control parameters (Chapters 6 and 8; closed-loop scenarios)",
            |ui| {
                if ui.button("Reset control to defaults").clicked() {
                    reset = true;
                }
                egui::ScrollArea::vertical()
                    .id_salt("control")
                    .max_height(260.0)
                    .show(ui, |ui| {
                        value_ui(ui, "", &json, &mut self.control_edits, &mut apply);
                    });
            },
        );
        if reset {
            self.reset_control();
        }
        if let Some((path, text)) = apply {
            let _ = self.set_control_parameter(&path, &text);
        }
    }

    /// The scenario shown.
    pub fn scenario(&self) -> &str {
        &self.config.scenario
    }

    /// The robot model in use.
    pub fn model(&self) -> &RobotModel {
        &self.config.model
    }

    /// Sets the model parameter at JSON pointer `path` (as in `aaubot model --json`'s `params`,
    /// e.g. `/links/17/mass_kg`) from the text `value`. The model is rebuilt and validated; on
    /// any problem it stays as it was and the message says why.
    pub fn set_model_parameter(&mut self, path: &str, value: &str) -> Result<(), String> {
        let result = self.set_config(&format!("model{path}"), value);
        self.model_edits.remove(path);
        result
    }

    /// Walks a dysfunctional gait pattern (`NAME:SIDE:SEVERITY`, docs/gait-analysis.md) in the
    /// closed loop: the scenario `pattern:...`, its gait planned under the pattern; `healthy`
    /// goes back to the `ideal` scenario with the healthy gait. Refused with the reason (no
    /// gait within the joint limits, a bad name), the running state untouched.
    pub fn set_pattern(&mut self, text: &str) -> Result<(), String> {
        let text = text.trim();
        if text.is_empty() || text == "healthy" {
            let change = self
                .config
                .set("gait.pattern", "healthy")
                .and_then(|c| c.set("scenario", "ideal"));
            let result = self.adopt(change, "pattern healthy: ");
            self.message = result.as_ref().err().cloned();
            self.refresh_edits();
            return result;
        }
        let result = self.set_config("scenario", &format!("pattern:{text}"));
        self.refresh_edits();
        result
    }

    fn pattern_panel(&mut self, ui: &mut egui::Ui) {
        use aaubot_core::trajectory::pattern::Dysfunction;
        let names: Vec<&str> = core::iter::once("healthy")
            .chain(Dysfunction::ALL.iter().map(|d| d.name()))
            .collect();
        ui.collapsing("Gait pattern (limping; docs/gait-analysis.md)", |ui| {
            let (mut kind, mut side, mut severity) = self.pattern_draft;
            ui.horizontal(|ui| {
                egui::ComboBox::from_label("Pattern")
                    .selected_text(names[kind.min(names.len() - 1)])
                    .show_ui(ui, |ui| {
                        for (i, n) in names.iter().enumerate() {
                            ui.selectable_value(&mut kind, i, *n);
                        }
                    });
                ui.radio_value(&mut side, 0, "right");
                ui.radio_value(&mut side, 1, "left");
            });
            ui.add(
                egui::Slider::new(&mut severity, 0.0..=1.0)
                    .step_by(0.05)
                    .text("Severity"),
            );
            self.pattern_draft = (kind, side, severity);
            if ui
                .button("Walk this pattern")
                .on_hover_text("plans the gait under the pattern (Table 7.3, else the most stable variant of search A) and restarts the closed loop")
                .clicked()
            {
                let text = if kind == 0 {
                    "healthy".to_string()
                } else {
                    format!("{}:{}:{severity}", names[kind], ["right", "left"][side])
                };
                let _ = self.set_pattern(&text);
            }
            let now = aaubot_core::trajectory::pattern::to_text(&self.config.gait.pattern);
            ui.label(format!(
                "walking: {}",
                if now.is_empty() { "healthy" } else { now.as_str() }
            ));
        });
    }

    fn model_panel(&mut self, ui: &mut egui::Ui) {
        let json = serde_json::to_value(self.config.model.params()).unwrap_or_default();
        let mut apply = None;
        ui.collapsing("Model parameters (as `aaubot model --json`)", |ui| {
            egui::ScrollArea::vertical()
                .max_height(260.0)
                .show(ui, |ui| {
                    value_ui(ui, "", &json, &mut self.model_edits, &mut apply);
                });
        });
        if let Some((path, text)) = apply {
            let _ = self.set_model_parameter(&path, &text);
        }
    }

    /// The numeric fields of the gait parameters, generated from the struct itself.
    fn refresh_edits(&mut self) {
        let json = serde_json::to_value(&self.config.gait).unwrap_or_default();
        self.edits = json
            .as_object()
            .map(|o| {
                o.iter()
                    .filter_map(|(k, v)| v.as_f64().map(|x| (k.clone(), short_number(x))))
                    .collect()
            })
            .unwrap_or_default();
    }

    fn choose_scenario(&mut self, name: &str) {
        if self.config.scenario != name {
            let _ = self.set_config("scenario", name);
        }
    }

    fn shortcuts(&mut self, ui: &egui::Ui) {
        use egui::Key;
        let pressed = |k: Key| ui.input(|i| i.key_pressed(k));
        if pressed(Key::Escape) {
            self.help_open = false;
        }
        // Typing into a parameter field must not toggle playback.
        if ui.memory(|m| m.focused().is_some()) {
            return;
        }
        if pressed(Key::Space) {
            self.playing = !self.playing;
        }
        if pressed(Key::ArrowRight) && !self.playing {
            self.step_once();
        }
        if pressed(Key::R) {
            self.reset();
        }
        for (key, (preset, _)) in [Key::Num1, Key::Num2, Key::Num3, Key::Num4]
            .into_iter()
            .zip(CAMERAS)
        {
            if pressed(key) {
                self.set_camera(preset);
            }
        }
        let layers = &mut self.view.layers;
        for (key, on) in [
            (Key::B, &mut layers.inertia_boxes),
            (Key::F, &mut layers.frames),
            (Key::G, &mut layers.shadow),
        ] {
            if pressed(key) {
                *on = !*on;
            }
        }
        if pressed(Key::Questionmark) {
            self.help_open = !self.help_open;
        }
    }

    /// Keys, gestures and playback: what runs every frame whether the controls are shown or
    /// folded away.
    fn tick(&mut self, ui: &egui::Ui, wall_dt_s: f64) {
        self.install_fonts_once(ui.ctx());
        self.shortcuts(ui);
        self.advance(wall_dt_s);
        if let Some(job) = self.lab.as_mut()
            && job.state() == "walking"
        {
            job.advance(lab_panel::frame_budget_s(wall_dt_s));
            ui.ctx().request_repaint();
        }
        if self.playing {
            ui.ctx().request_repaint();
        }
    }

    /// Starts the gait analysis of the configuration shown: its walk (two cycles and a
    /// second, with a C3D recording) and the healthy reference's, stepped in the background
    /// a slice of each frame ([`App::gait_analysis`] says how far). Refused, with a message,
    /// for a replay scenario.
    pub fn start_gait_analysis(&mut self) {
        let job = lab_panel::LabJob::start(&self.config);
        if let lab_panel::LabJob::Failed(why) = &job {
            self.message = Some(why.clone());
        }
        self.lab = Some(job);
    }

    /// Steps the gait analysis for at most `budget_s` of wall time (what each frame does;
    /// for scripts and tests that want it done sooner).
    pub fn advance_gait_analysis(&mut self, budget_s: f64) {
        if let Some(job) = self.lab.as_mut() {
            job.advance(budget_s);
        }
    }

    /// The gait analysis: none started, or its job (progress, files).
    pub fn gait_analysis(&self) -> Option<&lab_panel::LabJob> {
        self.lab.as_ref()
    }

    fn gait_analysis_panel(&mut self, ui: &mut egui::Ui) {
        let closed = aaubot_core::sim::scenario(&self.config.scenario).is_some();
        let walking = self.lab.as_ref().is_some_and(|j| j.state() == "walking");
        let button = ui
            .add_enabled(
                closed && !walking,
                egui::Button::new("Analyse this gait (report and C3D)"),
            )
            .on_hover_text(
                "walks the configuration shown for two gait cycles and a second, and the healthy gait as the reference band, as `aaubot gait-report` does (one sensor seed)",
            )
            .on_disabled_hover_text("a closed-loop scenario is analysed, not a replay");
        if button.clicked() {
            self.start_gait_analysis();
        }
        let Some(job) = self.lab.as_ref() else {
            return;
        };
        let (fraction, what) = job.progress();
        match job {
            lab_panel::LabJob::Walking { .. } => {
                ui.add(egui::ProgressBar::new(fraction as f32).text(what));
            }
            lab_panel::LabJob::Failed(why) => {
                ui.colored_label(egui::Color32::from_rgb(190, 30, 30), why);
            }
            lab_panel::LabJob::Done(files) => {
                lab_panel::parameter_table(ui, &files.report);
                #[cfg(target_arch = "wasm32")]
                ui.label(
                    "Download the report and the C3D file with the buttons at the page's edge.",
                );
                #[cfg(not(target_arch = "wasm32"))]
                let saved = lab_files_buttons(ui, files);
                lab_panel::report_plots(ui, files);
                #[cfg(not(target_arch = "wasm32"))]
                if let Some(m) = saved {
                    self.message = Some(m);
                }
            }
        }
    }

    /// The 3-D view's camera preset.
    pub fn camera_preset(&self) -> CameraPreset {
        self.view.preset
    }

    /// Chooses a camera preset and forgets the user's orbit and zoom.
    pub fn set_camera(&mut self, preset: CameraPreset) {
        self.view.preset = preset;
        self.view.d_azimuth_rad = 0.0;
        self.view.d_elevation_rad = 0.0;
        self.view.zoom = 1.0;
    }

    /// What the 3-D view draws: the visual robot, its inertia boxes, link frames, shadow.
    pub fn layers(&self) -> Layers {
        self.view.layers
    }

    /// Sets what the 3-D view draws.
    pub fn set_layers(&mut self, layers: Layers) {
        self.view.layers = layers;
    }

    /// The camera of the 3-D view for the scene shown (none before the first scene).
    pub fn camera_view(&self) -> Option<CameraView> {
        let scene = self.scene()?;
        let mut orbit = OrbitCamera::preset(self.view.preset, scene);
        orbit.azimuth_rad += self.view.d_azimuth_rad;
        orbit.elevation_rad = (orbit.elevation_rad + self.view.d_elevation_rad).clamp(-0.2, 1.5);
        orbit.distance_m *= self.view.zoom;
        Some(orbit.view())
    }

    /// Orbits the view by a pointer drag of `drag_px` and zooms by `scroll_px` of wheel
    /// (positive: closer).
    pub fn orbit(&mut self, drag_px: egui::Vec2, scroll_px: f32) {
        if !(drag_px.is_finite() && scroll_px.is_finite()) {
            return;
        }
        self.view.d_azimuth_rad -= drag_px.x * ORBIT_RAD_PER_PX;
        self.view.d_elevation_rad += drag_px.y * ORBIT_RAD_PER_PX;
        self.view.zoom = (self.view.zoom * (-scroll_px * 0.002).exp()).clamp(0.2, 5.0);
    }

    /// Zooms the 3-D view by `factor` (above 1: closer), within the orbit's distance range.
    pub fn zoom_by(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.view.zoom = (self.view.zoom / factor).clamp(0.2, 5.0);
        }
    }

    /// Pixel size the 3-D view wants its texture to have (what it occupied last frame).
    pub fn view_request(&self) -> [u32; 2] {
        self.view.wanted_px
    }

    /// The app's fonts ([`crate::fonts`]) into `ctx` on the first frame, whichever host runs the
    /// app (window, page, test harness): [`App::tick`] calls it before any text is laid out.
    fn install_fonts_once(&mut self, ctx: &egui::Context) {
        if !self.fonts_installed {
            crate::fonts::install(ctx);
            self.fonts_installed = true;
        }
    }

    /// Hands the app the texture the host renders the 3-D view into (`None`: no renderer, the
    /// view says so instead).
    pub fn set_view_texture(&mut self, texture: Option<egui::TextureId>) {
        self.view.texture = texture;
        self.view.callback = None;
    }

    /// Hands the app a paint callback that draws the 3-D view over the rectangle it is given
    /// (a host whose renderer draws inside egui's pass; it replaces a texture).
    pub fn set_view_callback(&mut self, callback: ViewCallback) {
        self.view.callback = Some(callback);
        self.view.texture = None;
    }

    /// The whole window (`root`, from `Context::run_ui`): controls on the right, the 3-D view
    /// filling the rest.
    pub fn show(&mut self, root: &mut egui::Ui, wall_dt_s: f64) {
        if root.available_width() < NARROW_WIDTH_PT {
            self.show_narrow(root, wall_dt_s);
        } else {
            // The controls take at most 560 points and never more than 45 % of the window.
            let controls = (0.45 * root.available_width()).min(560.0);
            egui::Panel::right("controls")
                .resizable(true)
                .default_size(controls)
                .show(root, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| self.ui(ui, wall_dt_s));
                });
        }
        egui::CentralPanel::no_frame().show(root, |ui| self.view_3d(ui));
        self.help_window(root.ctx());
    }

    /// A narrow window (a phone held upright): the playback bar at the top, the controls in a
    /// drawer under the 3-D view (open: 55 % of the height; closed: just its handle).
    fn show_narrow(&mut self, root: &mut egui::Ui, wall_dt_s: f64) {
        self.tick(root, wall_dt_s);
        egui::Panel::top("playback").show(root, |ui| self.playback_bar(ui));
        let height = root.available_height();
        let label = if self.drawer_open {
            "Hide controls"
        } else {
            "Controls"
        };
        egui::Panel::bottom("drawer")
            .resizable(false)
            .exact_size(if self.drawer_open {
                0.55 * height
            } else {
                36.0
            })
            .show(root, |ui| {
                let r = ui.add_sized(
                    [ui.available_width(), 28.0],
                    egui::Button::new(label).selected(self.drawer_open),
                );
                self.rects.insert("drawer".to_string(), r.rect);
                if r.clicked() {
                    self.drawer_open = !self.drawer_open;
                }
                if self.drawer_open {
                    egui::ScrollArea::vertical().show(ui, |ui| self.panels(ui));
                }
            });
    }

    /// Whether the controls drawer of a narrow window is open.
    pub fn drawer_open(&self) -> bool {
        self.drawer_open
    }

    /// The keys and gestures over the view, while asked for ("?" or the view's "?" button).
    fn help_window(&mut self, ctx: &egui::Context) {
        let mut open = self.help_open;
        egui::Window::new("Keyboard and touch")
            .open(&mut open)
            .collapsible(false)
            .resizable(false)
            .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
            .show(ctx, |ui| {
                egui::Grid::new("help").striped(true).show(ui, |ui| {
                    for (k, what) in SHORTCUTS.iter().chain(GESTURES) {
                        ui.strong(*k);
                        ui.label(*what);
                        ui.end_row();
                    }
                });
            });
        self.help_open = open && self.help_open;
    }

    /// Whether the keyboard help is shown.
    pub fn help_open(&self) -> bool {
        self.help_open
    }

    /// "Show" toggles of the 3-D view: inertia boxes, link frames, shadow.
    fn layer_toggles(&mut self, ui: &mut egui::Ui) {
        let white = |t: &str| egui::RichText::new(t).color(egui::Color32::WHITE);
        ui.horizontal(|ui| {
            ui.label(white("Show"));
            let r = ui.checkbox(&mut self.view.layers.inertia_boxes, white("inertia boxes"));
            self.rects.insert("show/inertia_boxes".to_string(), r.rect);
            let r = ui.checkbox(&mut self.view.layers.frames, white("frames"));
            self.rects.insert("show/frames".to_string(), r.rect);
            let r = ui.checkbox(&mut self.view.layers.shadow, white("shadow"));
            self.rects.insert("show/shadow".to_string(), r.rect);
        });
    }

    fn view_3d(&mut self, ui: &mut egui::Ui) {
        let size = ui.available_size();
        let ppp = ui.ctx().pixels_per_point();
        self.view.wanted_px = [
            (size.x * ppp).round().max(1.0) as u32,
            (size.y * ppp).round().max(1.0) as u32,
        ];
        let rect = ui.max_rect();
        let response = match (self.view.texture, &self.view.callback) {
            (_, Some(callback)) => {
                ui.painter().add(egui::PaintCallback {
                    rect,
                    callback: callback.clone(),
                });
                ui.allocate_rect(rect, egui::Sense::click_and_drag())
            }
            (Some(id), None) => ui.put(
                rect,
                egui::Image::new((id, size)).sense(egui::Sense::click_and_drag()),
            ),
            (None, None) => ui.put(
                rect,
                egui::Label::new("3-D view: no graphics renderer in this host")
                    .sense(egui::Sense::click_and_drag()),
            ),
        };
        if response.dragged() {
            self.orbit(response.drag_delta(), 0.0);
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.orbit(egui::Vec2::ZERO, scroll);
            }
            // Two fingers pinching (or ctrl + scroll): closer as they spread.
            let pinch = ui.input(|i| i.zoom_delta());
            if pinch != 1.0 {
                self.zoom_by(pinch);
            }
        }
        // Camera presets and the "show" toggles over the view's top-left corner.
        let bar =
            egui::Rect::from_min_size(rect.min + egui::vec2(8.0, 8.0), egui::vec2(360.0, 52.0));
        ui.scope_builder(egui::UiBuilder::new().max_rect(bar), |ui| {
            // A dark backing keeps the labels readable over the light sky.
            egui::Frame::NONE
                .fill(egui::Color32::from_black_alpha(170))
                .corner_radius(4.0)
                .inner_margin(4.0)
                .show(ui, |ui| {
                    ui.horizontal(|ui| {
                        ui.colored_label(egui::Color32::WHITE, "Camera");
                        for (preset, name) in CAMERAS {
                            // White text: the backing is dark in the light theme too.
                            let text = egui::RichText::new(name).color(egui::Color32::WHITE);
                            if ui
                                .selectable_label(self.view.preset == preset, text)
                                .clicked()
                            {
                                self.set_camera(preset);
                            }
                        }
                        let help = egui::RichText::new("?").color(egui::Color32::WHITE);
                        let r = ui.selectable_label(self.help_open, help);
                        self.rects.insert("help".to_string(), r.rect);
                        if r.on_hover_text("keys and gestures").clicked() {
                            self.help_open = !self.help_open;
                        }
                    });
                    self.layer_toggles(ui);
                });
        });
    }

    /// The panels (playback, parameters, plots, presets, shortcuts) into `ui`.
    pub fn ui(&mut self, ui: &mut egui::Ui, wall_dt_s: f64) {
        self.tick(ui, wall_dt_s);
        self.playback_bar(ui);
        self.panels(ui);
    }

    /// The panels below the playback bar, without the per-frame work of [`App::tick`].
    fn panels(&mut self, ui: &mut egui::Ui) {
        if let Some(m) = &self.message {
            ui.colored_label(egui::Color32::from_rgb(190, 30, 30), m);
        }
        ui.separator();
        self.tuning_panel(ui);
        ui.separator();
        egui::CollapsingHeader::new("Plots")
            .default_open(true)
            .show(ui, |ui| self.plots(ui));
        ui.collapsing("Gait parameters by name (Table 7.1)", |ui| {
            self.parameter_panel(ui)
        });
        self.pattern_panel(ui);
        ui.collapsing("Gait analysis (report, C3D)", |ui| {
            self.gait_analysis_panel(ui)
        });
        self.operator_panel(ui);
        self.model_panel(ui);
        self.control_panel(ui);
        self.preset_panel(ui);
        ui.separator();
        ui.collapsing("Keyboard shortcuts", |ui| {
            for (k, what) in SHORTCUTS.iter().chain(GESTURES) {
                ui.label(format!("{k}: {what}"));
            }
        });
    }

    fn playback_bar(&mut self, ui: &mut egui::Ui) {
        // Wrapped: in one row its buttons made the controls about 870 px of a 1280 px window
        // (the panel grows to fit a row that cannot wrap), leaving the 3-D view 400 px.
        ui.horizontal_wrapped(|ui| {
            let mut chosen = self.config.scenario.clone();
            egui::ComboBox::from_label("Scenario")
                .selected_text(chosen.clone())
                .show_ui(ui, |ui| {
                    for (name, what) in scenarios() {
                        ui.selectable_value(&mut chosen, name.to_string(), name)
                            .on_hover_text(what);
                    }
                });
            self.choose_scenario(&chosen);
            if ui
                .button(if self.playing { "Pause" } else { "Play" })
                .clicked()
            {
                self.playing = !self.playing;
            }
            if ui.button("Step").clicked() {
                self.playing = false;
                self.step_once();
            }
            if ui.button("Reset").clicked() {
                self.message = None;
                self.reset();
            }
            if self.can_push() {
                ui.add(
                    egui::DragValue::new(&mut self.push_ns)
                        .range(0.0..=200.0)
                        .speed(0.5)
                        .suffix(" N s"),
                )
                .on_hover_text("impulse of a push on the pelvis (over 0.1 s)");
                for (label, dir) in [
                    ("push +x", [1.0, 0.0]),
                    ("push -x", [-1.0, 0.0]),
                    ("push +y", [0.0, 1.0]),
                    ("push -y", [0.0, -1.0]),
                ] {
                    if ui.button(label).clicked() {
                        let n = self.push_ns;
                        self.push_pelvis([dir[0] * n, dir[1] * n]);
                    }
                }
            }
            let mut k = SPEEDS
                .iter()
                .position(|s| (*s - self.speed).abs() < 1e-12)
                .unwrap_or(5);
            let label = |s: f64| {
                if s < 1.0 {
                    format!("1/{:.0}x", 1.0 / s)
                } else {
                    format!("{s:.0}x")
                }
            };
            ui.add(
                egui::Slider::new(&mut k, 0..=SPEEDS.len() - 1)
                    .text("Speed")
                    .custom_formatter(|v, _| label(SPEEDS[(v as usize).min(SPEEDS.len() - 1)])),
            );
            self.speed = SPEEDS[k];
        });
        if !self.history.is_empty() {
            let last = self.history.len() - 1;
            let mut c = self.cursor;
            ui.add(
                egui::Slider::new(&mut c, 0..=last)
                    .text("Time")
                    .custom_formatter(|v, _| format!("{:.2} s", v * RECORD_DT_S)),
            );
            if c != self.cursor {
                self.playing = false;
                self.cursor = c;
            }
        }
    }

    /// Save and load the whole configuration as JSON: copy it out, paste one in (a bad one is
    /// refused with the field named, the running configuration untouched), and on the desktop
    /// read or write a file.
    fn preset_panel(&mut self, ui: &mut egui::Ui) {
        ui.collapsing("Preset (JSON)", |ui| {
            ui.horizontal(|ui| {
                if ui.button("Show current").clicked() {
                    self.preset_text = self.preset_json();
                }
                if ui.button("Apply preset").clicked() {
                    let text = self.preset_text.clone();
                    if self.load_preset(&text).is_ok() {
                        self.message = Some("preset applied".into());
                    }
                }
            });
            #[cfg(not(target_arch = "wasm32"))]
            self.preset_file_buttons(ui);
            // Its own scroll area: a whole preset is hundreds of lines, which would otherwise
            // push the buttons out of the panel.
            egui::ScrollArea::vertical()
                .id_salt("preset text")
                .max_height(220.0)
                .show(ui, |ui| {
                    ui.add(
                        egui::TextEdit::multiline(&mut self.preset_text)
                            .code_editor()
                            .desired_rows(6)
                            .desired_width(f32::INFINITY)
                            .hint_text("paste a preset here, then Apply"),
                    );
                });
        });
    }

    /// Save / Load of `aaubot-preset.json` in the working directory, and the telemetry export
    /// (desktop only).
    #[cfg(not(target_arch = "wasm32"))]
    fn preset_file_buttons(&mut self, ui: &mut egui::Ui) {
        const FILE: &str = "aaubot-preset.json";
        const CSV: &str = "aaubot-telemetry.csv";
        if let Some(csv) = self.telemetry_csv()
            && ui.button(format!("Export telemetry to {CSV}")).clicked()
        {
            self.message = Some(match std::fs::write(CSV, csv) {
                Ok(()) => format!("wrote {CSV}"),
                Err(e) => format!("could not write {CSV}: {e}"),
            });
        }
        ui.horizontal(|ui| {
            if ui.button(format!("Save to {FILE}")).clicked() {
                self.message = Some(match std::fs::write(FILE, self.preset_json()) {
                    Ok(()) => format!("saved {FILE}"),
                    Err(e) => format!("could not write {FILE}: {e}"),
                });
            }
            if ui.button(format!("Load {FILE}")).clicked() {
                match std::fs::read_to_string(FILE) {
                    Ok(text) => {
                        if self.load_preset(&text).is_ok() {
                            self.preset_text = text;
                            self.message = Some(format!("loaded {FILE}"));
                        }
                    }
                    Err(e) => self.message = Some(format!("could not read {FILE}: {e}")),
                }
            }
        });
    }

    fn parameter_panel(&mut self, ui: &mut egui::Ui) {
        let mut apply: Option<(String, String)> = None;
        egui::Grid::new("gait").num_columns(2).show(ui, |ui| {
            for (name, text) in &mut self.edits {
                let label = ui.label(name.as_str());
                let r = ui
                    .add(egui::TextEdit::singleline(text).desired_width(90.0))
                    .labelled_by(label.id);
                if r.lost_focus() {
                    apply = Some((name.clone(), text.clone()));
                }
                ui.end_row();
            }
        });
        if let Some((name, value)) = apply {
            let _ = self.set_gait_parameter(&name, &value);
        }
    }

    fn plots(&mut self, ui: &mut egui::Ui) {
        use egui_plot::{Line, Plot, PlotPoints};
        let max_points = plotting::points_for(ui);
        let rows = self.plot_rows();
        let series = |value: fn(&PlotRow) -> f64| -> PlotPoints {
            let line = rows.iter().map(|r| [r.time_s, value(r)]).collect();
            plotting::decimated(line, max_points).into()
        };
        // Both plots share the time axis: zooming or panning one moves the other.
        let link = egui::Id::unique("aaubot time axis");
        ui.label("CoM [m]");
        plotting::show(
            ui,
            140.0,
            Plot::new("com")
                .legend(egui_plot::Legend::default())
                .link_axis(link, [true, false]),
            |p| {
                p.line(Line::new("CoM x", series(|r| r.com_m[0])));
                p.line(Line::new("CoM y", series(|r| r.com_m[1])));
                p.line(Line::new("CoM z", series(|r| r.com_m[2])));
            },
        );
        ui.label("stability margin [mm] (GCoM to the support polygon's edge, Figure 7.1)");
        plotting::show(
            ui,
            110.0,
            Plot::new("margin")
                .link_axis(link, [true, false])
                .x_axis_label("t [s]"),
            |p| {
                p.line(Line::new("margin", series(|r| 1e3 * r.margin_m)));
            },
        );
        if let Some(run) = self.run.as_ref().and_then(|r| r.closed_loop()) {
            panels::closed_loop_plots(ui, run, link, &mut self.plot_joint);
        }
    }

    /// What the plots draw of every recorded scene, the new scenes' computed now: a frame costs
    /// the same late in a run as early (computing all of them each frame, the margin's hull
    /// per scene among them, had made the page's own time per frame grow from 9.0 to 12.0 ms
    /// over 90 s of the closed loop, docs/web.md).
    fn plot_rows(&mut self) -> &[PlotRow] {
        let done = self.plot_rows.len();
        if done < self.history.len() {
            self.plot_rows
                .extend(self.history[done..].iter().map(PlotRow::of));
        }
        &self.plot_rows
    }
}

/// What the CoM and stability-margin plots draw of one recorded scene.
#[derive(Clone, Copy, Debug)]
struct PlotRow {
    time_s: f64,
    /// The CoM marker (NaN where the scene has none) [m].
    com_m: [f64; 3],
    /// [`stability_margin_m`] [m].
    margin_m: f64,
}

impl PlotRow {
    fn of(scene: &Scene) -> Self {
        let com = scene.marker(MarkerKind::Com);
        Self {
            time_s: scene.time_s,
            com_m: [0, 1, 2].map(|k| com.map_or(f64::NAN, |p| p[k])),
            margin_m: stability_margin_m(scene),
        }
    }
}

/// Save buttons for the gait analysis's files in the working directory (desktop); the message
/// of a click.
#[cfg(not(target_arch = "wasm32"))]
fn lab_files_buttons(ui: &mut egui::Ui, files: &lab_panel::LabFiles) -> Option<String> {
    let mut said = None;
    ui.horizontal(|ui| {
        for (name, bytes) in [
            ("aaubot-gait-report.html", files.html.as_bytes()),
            ("aaubot-gait-report.json", files.json.as_bytes()),
            ("aaubot-walk.c3d", &files.c3d[..]),
        ] {
            if ui.button(format!("Save {name}")).clicked() {
                said = Some(match std::fs::write(name, bytes) {
                    Ok(()) => format!("wrote {name}"),
                    Err(e) => format!("could not write {name}: {e}"),
                });
            }
        }
    });
    said
}

/// Signed distance of the GCoM to the support polygon's edge (positive inside) [m].
pub fn stability_margin_m(scene: &Scene) -> f64 {
    let hull: Vec<_> = scene
        .support_polygon_m
        .iter()
        .map(|p| p.truncate())
        .collect();
    match scene.marker(MarkerKind::Gcom) {
        Some(g) if !hull.is_empty() => aaubot_core::support::signed_distance(&hull, g.truncate()),
        _ => f64::NAN,
    }
}

/// Index of the recorded scene nearest to time `t` (0 for negative or non-finite times).
fn record_index(t: f64) -> usize {
    let k = t / RECORD_DT_S;
    if k.is_finite() && k > 0.0 {
        k.round() as usize
    } else {
        0
    }
}

/// `x` with at most 9 decimals and no trailing zeros (0.06999999999999999 shows as 0.07).
fn short_number(x: f64) -> String {
    let s = format!("{x:.9}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// The editor of one parameter value, recursively: objects and arrays fold, numbers are text
/// fields (applied on Enter or focus loss), other values are shown as they are.
fn value_ui(
    ui: &mut egui::Ui,
    path: &str,
    value: &serde_json::Value,
    edits: &mut std::collections::BTreeMap<String, String>,
    apply: &mut Option<(String, String)>,
) {
    use serde_json::Value;
    let children: Vec<(String, &Value)> = match value {
        Value::Object(map) => map.iter().map(|(k, v)| (k.clone(), v)).collect(),
        Value::Array(items) => items
            .iter()
            .enumerate()
            .map(|(i, v)| (i.to_string(), v))
            .collect(),
        _ => Vec::new(),
    };
    for (key, child) in children {
        let p = format!("{path}/{key}");
        match child {
            Value::Number(n) => {
                ui.horizontal(|ui| {
                    let label = ui.label(key.as_str());
                    let text = edits
                        .entry(p.clone())
                        .or_insert_with(|| short_number(n.as_f64().unwrap_or(f64::NAN)));
                    let r = ui
                        .add(egui::TextEdit::singleline(text).desired_width(90.0))
                        .labelled_by(label.id);
                    if r.lost_focus() {
                        *apply = Some((p.clone(), text.clone()));
                    }
                });
            }
            Value::Object(_) | Value::Array(_) => {
                // The link and joint names say more than their indices.
                let title = child
                    .get("name")
                    .and_then(Value::as_str)
                    .map_or(key.clone(), |n| format!("{key}: {n}"));
                egui::CollapsingHeader::new(title)
                    .id_salt(p.as_str())
                    .show(ui, |ui| value_ui(ui, &p, child, edits, apply));
            }
            Value::Bool(b) => {
                let mut on = *b;
                if ui.checkbox(&mut on, key.as_str()).changed() {
                    *apply = Some((p.clone(), on.to_string()));
                }
            }
            other => {
                ui.label(format!("{key}: {other}"));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{App, PlotRow};

    /// The plots' rows follow the recorded scenes: one per scene with the scene's own values,
    /// and none of an earlier run's after a reset.
    #[test]
    fn plot_rows_stay_in_step_with_the_history() {
        let mut app = App::default();
        app.seek(1.0)
            .expect("the default scenario plays its first second");
        let first_run = app.plot_rows().len();
        assert_eq!(first_run, app.history_len());
        app.seek(2.0).expect("and its second");
        assert_eq!(app.plot_rows().len(), app.history_len());
        for (row, scene) in app.plot_rows.iter().zip(&app.history) {
            let again = PlotRow::of(scene);
            assert_eq!(row.time_s, scene.time_s);
            assert_eq!(row.margin_m.to_bits(), again.margin_m.to_bits());
            assert_eq!(row.com_m.map(f64::to_bits), again.com_m.map(f64::to_bits));
        }
        app.reset();
        assert_eq!(app.plot_rows().len(), app.history_len());
        assert!(app.history_len() < first_run);
    }
}
