//! aaubot-web: the shared egui app ([`aaubot_viewer::app::App`]) in the browser. eframe's web
//! runner drives it on the page's canvas, and the page logs which renderer it has. Two builds:
//! the default `webgl` feature draws with glow on WebGL2 (the viewer's
//! `gl_renderer`), the `webgpu` feature with wgpu on WebGPU; `index.html` loads the second where
//! the browser hands out a WebGPU adapter, the first otherwise (docs/web.md). The app it starts is
//! the desktop window's ([`aaubot_viewer::eframe_app::EframeApp`]), so the 3-D view is painted
//! in one place for both; this crate adds the page's JS API and its frame statistics.
//!
//! Built by `cargo xtask web` (wasm32-unknown-unknown, wasm-bindgen `--target web`). On other
//! targets the crate is empty.

#[cfg(target_arch = "wasm32")]
mod browser {
    use aaubot_viewer::app::App;
    use aaubot_viewer::eframe_app::{EframeApp, FrameHook};
    use wasm_bindgen::prelude::*;

    use std::cell::RefCell;
    use std::rc::Rc;

    thread_local! {
        /// The running app, shared with the JS API (the browser runs one thread).
        static APP: RefCell<Option<Rc<RefCell<App>>>> = const { RefCell::new(None) };
        /// The wgpu backend and adapter, once known.
        static BACKEND: RefCell<String> = const { RefCell::new(String::new()) };
        /// Frames drawn and the time of the first one [s].
        static FRAMES: RefCell<(u64, std::collections::VecDeque<f64>)> =
            const { RefCell::new((0, std::collections::VecDeque::new())) };
        /// egui's context, to ask for a frame after the JS API changed something (egui draws
        /// only on input or when asked).
        static CTX: RefCell<Option<eframe::egui::Context>> = const { RefCell::new(None) };
        /// When the first frame was drawn, from the page's navigation start [ms].
        static FIRST_FRAME_MS: RefCell<f64> = const { RefCell::new(f64::NAN) };
    }

    /// Frames the frame rate is measured over.
    const RECENT_FRAMES: usize = 30;

    fn with_app<R>(f: impl FnOnce(&mut App) -> R) -> Result<R, JsValue> {
        APP.with(|a| {
            let a = a.borrow();
            let app = a
                .as_ref()
                .ok_or_else(|| JsValue::from_str("the app has not started yet"))?;
            let mut app = app
                .try_borrow_mut()
                .map_err(|_| JsValue::from_str("the app is busy drawing"))?;
            let result = f(&mut app);
            CTX.with(|c| {
                if let Some(ctx) = c.borrow().as_ref() {
                    ctx.request_repaint();
                }
            });
            Ok(result)
        })
    }

    /// Sets a parameter: `scenario`, `speed`, `playing`, `gait.<field>` (Table 7.1),
    /// `model/<JSON pointer>` (as `aaubot model --json`'s `params`), `control/<JSON pointer>`
    /// (`core::scenario::ControlParams`) or `plant/<field>` (the closed-loop plant's
    /// perturbation); every slider's key is in the parameter table (`viewer/src/tuning.rs`). A
    /// bad value is refused with the reason and nothing changes.
    #[wasm_bindgen(js_name = setParam)]
    pub fn set_param(key: &str, value: &str) -> Result<(), JsValue> {
        with_app(|app| app.set_param(key, value))?.map_err(|e| JsValue::from_str(&e))
    }

    /// Reads a parameter (the keys of [`set_param`]) as JSON text.
    #[wasm_bindgen(js_name = getParam)]
    pub fn get_param(key: &str) -> Result<String, JsValue> {
        with_app(|app| app.get_param(key).map(|v| v.to_string()))?
            .map_err(|e| JsValue::from_str(&e))
    }

    /// Where parameter `key`'s widget was drawn in the last frame, as JSON
    /// `{"x", "y", "width", "height", "visible"}` in CSS pixels of the page (for tests that
    /// drag a slider with a real pointer); an error when it is not drawn.
    #[wasm_bindgen(js_name = widgetRect)]
    pub fn widget_rect(key: &str) -> Result<String, JsValue> {
        let (rect, visible) = with_app(|app| app.widget_rect(key))?
            .ok_or_else(|| JsValue::from_str(&format!("{key:?}: no widget drawn")))?;
        // egui's points are CSS pixels at zoom 1; the canvas may sit anywhere on the page.
        let (left, top) = web_sys::window()
            .and_then(|w| w.document())
            .and_then(|d| d.get_element_by_id("aaubot"))
            .map_or((0.0, 0.0), |c| {
                let r = c.get_bounding_client_rect();
                (r.left(), r.top())
            });
        Ok(serde_json::json!({
            "x": left + f64::from(rect.min.x),
            "y": top + f64::from(rect.min.y),
            "width": f64::from(rect.width()),
            "height": f64::from(rect.height()),
            "visible": visible,
        })
        .to_string())
    }

    /// The app's state as JSON: [`aaubot_viewer::app::App::status`] (time, scenario, phase,
    /// fallen, max tracking error, balance compensation, ...) plus `frames` (drawn so far),
    /// `frame_rate_hz` (over the last 30 frames), `first_frame_ms` (from navigation start) and
    /// the wgpu `backend`.
    #[wasm_bindgen]
    pub fn state() -> Result<String, JsValue> {
        let backend = BACKEND.with(|b| b.borrow().clone());
        // Over the last frames only: egui draws on demand, so idle time is no frame time.
        let (frames, rate) = FRAMES.with(|f| {
            let f = f.borrow();
            let span = f.1.back().zip(f.1.front()).map_or(0.0, |(l, e)| l - e);
            let rate = if span > 0.0 {
                (f.1.len() - 1) as f64 / span
            } else {
                0.0
            };
            (f.0, rate)
        });
        with_app(|app| {
            let mut v = app.status();
            v["frame_rate_hz"] = serde_json::Value::from(rate);
            v["first_frame_ms"] = serde_json::Value::from(FIRST_FRAME_MS.with(|f| *f.borrow()));
            v["frames"] = serde_json::Value::from(frames);
            v["backend"] = serde_json::Value::from(backend);
            v.to_string()
        })
    }

    /// Shows the run at time `t` [s] (computing it up to there; paused), so that two tunings can
    /// be compared at the same instant. Returns the time reached: less when the run stopped
    /// earlier (the message in `state()` says why).
    #[wasm_bindgen]
    pub fn seek(t: f64) -> Result<f64, JsValue> {
        if !(t.is_finite() && (0.0..=600.0).contains(&t)) {
            return Err(JsValue::from_str("t must be in 0..=600 s"));
        }
        with_app(|app| {
            app.playing = false;
            app.seek(t);
            app.scene().map_or(0.0, |s| s.time_s)
        })
    }

    /// The closed loop's telemetry so far as CSV (the columns of `aaubot run --csv`); an
    /// error outside the closed-loop scenarios.
    #[wasm_bindgen(js_name = telemetryCsv)]
    pub fn telemetry_csv() -> Result<String, JsValue> {
        with_app(|app| app.telemetry_csv())?
            .ok_or_else(|| JsValue::from_str("no telemetry: choose a closed-loop scenario"))
    }

    /// Starts the gait analysis of the configuration shown (the "Gait analysis" panel's
    /// button): its walk and the healthy reference's, stepped a slice of each frame.
    #[wasm_bindgen(js_name = startGaitAnalysis)]
    pub fn start_gait_analysis() -> Result<(), JsValue> {
        with_app(|app| app.start_gait_analysis())
    }

    /// Steps the gait analysis for up to `ms` milliseconds now (the frames do it anyway; for
    /// scripts and tests that want it sooner).
    #[wasm_bindgen(js_name = advanceGaitAnalysis)]
    pub fn advance_gait_analysis(ms: f64) -> Result<(), JsValue> {
        let ms = if ms.is_finite() {
            ms.clamp(0.0, 10_000.0)
        } else {
            0.0
        };
        with_app(|app| app.advance_gait_analysis(ms / 1000.0))
    }

    /// The gait analysis as JSON: `{"state": "none" | "walking" | "done" | "failed",
    /// "progress": 0..1, "what": "..."}`.
    #[wasm_bindgen(js_name = gaitAnalysis)]
    pub fn gait_analysis() -> Result<String, JsValue> {
        with_app(|app| {
            let (state, (progress, what)) = match app.gait_analysis() {
                Some(job) => (job.state(), job.progress()),
                None => ("none", (0.0, String::new())),
            };
            serde_json::json!({ "state": state, "progress": progress, "what": what }).to_string()
        })
    }

    /// The finished analysis's files: `report.json`, `report.html` (self-contained) and the
    /// walk's C3D file. Throws until the analysis is done.
    fn lab_file<R>(
        f: impl FnOnce(&aaubot_viewer::app::lab_panel::LabFiles) -> R,
    ) -> Result<R, JsValue> {
        with_app(|app| app.gait_analysis().and_then(|j| j.files()).map(f))?.ok_or_else(|| {
            JsValue::from_str("no gait analysis is done: start one (startGaitAnalysis) and wait")
        })
    }

    /// The gait report as JSON (as `aaubot gait-report` writes `report.json`).
    #[wasm_bindgen(js_name = gaitReportJson)]
    pub fn gait_report_json() -> Result<String, JsValue> {
        lab_file(|f| f.json.clone())
    }

    /// The gait report as one self-contained HTML page.
    #[wasm_bindgen(js_name = gaitReportHtml)]
    pub fn gait_report_html() -> Result<String, JsValue> {
        lab_file(|f| f.html.clone())
    }

    /// The analysed walk as a C3D file (markers, two force platforms, gait events).
    #[wasm_bindgen(js_name = gaitC3d)]
    pub fn gait_c3d() -> Result<Vec<u8>, JsValue> {
        lab_file(|f| f.c3d.clone())
    }

    /// Starts an operator session (Section 4.4) on the current closed-loop scenario.
    #[wasm_bindgen(js_name = startOperatorSession)]
    pub fn start_operator_session() -> Result<(), JsValue> {
        with_app(|app| app.start_operator_session())?.map_err(|e| JsValue::from_str(&e))
    }

    /// Runs an operator command by its CLI words (`setup-mode current`, `start-motors`,
    /// `go`, `quick-stop-all`, ...) in the session; returns the answer, throws the refusal.
    #[wasm_bindgen]
    pub fn operator(words: &str) -> Result<String, JsValue> {
        with_app(|app| app.operator_command(words))?.map_err(|e| JsValue::from_str(&e))
    }

    /// The whole configuration (scenario, gait, model, control) as the app's preset JSON.
    #[wasm_bindgen(js_name = presetJson)]
    pub fn preset_json() -> Result<String, JsValue> {
        with_app(|app| app.preset_json())
    }

    /// Loads a preset (any subset of the configuration). A bad one is refused with the field
    /// named and the running configuration stays as it was.
    #[wasm_bindgen(js_name = loadPreset)]
    pub fn load_preset(text: &str) -> Result<(), JsValue> {
        with_app(|app| app.load_preset(text))?.map_err(|e| JsValue::from_str(&e))
    }

    /// The configuration as a URL hash (`#` + the URI-encoded compact preset JSON): a link with
    /// it reproduces the tuning.
    #[wasm_bindgen(js_name = shareHash)]
    pub fn share_hash() -> Result<String, JsValue> {
        let json = with_app(|app| app.preset_json())?;
        let compact = serde_json::from_str::<serde_json::Value>(&json)
            .map(|v| v.to_string())
            .unwrap_or(json);
        Ok(format!(
            "#{}",
            String::from(js_sys::encode_uri_component(&compact))
        ))
    }

    /// Applies the page's URL hash, if any, as a preset (at start-up). A bad hash is refused with
    /// the reason shown in the app; the defaults stay.
    fn apply_url_hash(app: &mut App) {
        let Some(hash) = web_sys::window().and_then(|w| w.location().hash().ok()) else {
            return;
        };
        let encoded = hash.trim_start_matches('#');
        if encoded.is_empty() {
            return;
        }
        match js_sys::decode_uri_component(encoded) {
            Ok(text) => {
                let text = String::from(text);
                if let Err(e) = app.load_preset(&text) {
                    log(&format!("aaubot: the URL hash was refused: {e}"));
                }
            }
            Err(_) => {
                app.message = Some("the URL hash is not valid URI encoding".to_string());
            }
        }
    }

    /// Once per frame, before the shared eframe app draws: the page's frame statistics for
    /// its JS API, and the backend in the log once.
    fn frame_hook() -> FrameHook {
        let mut logged_backend = false;
        Box::new(move |frame: &eframe::Frame, now: f64| {
            if !logged_backend && let Some(text) = backend_of(frame) {
                log(&format!("aaubot: backend {text}"));
                BACKEND.with(|b| *b.borrow_mut() = text);
                logged_backend = true;
            }
            FRAMES.with(|f| {
                let mut f = f.borrow_mut();
                if f.0 == 0 {
                    let ms = web_sys::window()
                        .and_then(|w| w.performance())
                        .map_or(f64::NAN, |p| p.now());
                    FIRST_FRAME_MS.with(|t| *t.borrow_mut() = ms);
                }
                f.0 += 1;
                f.1.push_back(now);
                if f.1.len() > RECENT_FRAMES {
                    f.1.pop_front();
                }
            });
        })
    }

    /// The renderer the page draws with: wgpu's backend and adapter (`BrowserWebGpu (...)`) or
    /// `Gl (glow: <renderer>)` on the WebGL2 build.
    #[cfg_attr(
        not(any(feature = "webgpu", feature = "webgl")),
        allow(unused_variables)
    )]
    fn backend_of(frame: &eframe::Frame) -> Option<String> {
        #[cfg(feature = "webgpu")]
        if let Some(rs) = frame.wgpu_render_state() {
            let info = rs.adapter.get_info();
            return Some(format!("{:?} ({})", info.backend, info.name));
        }
        #[cfg(feature = "webgl")]
        if let Some(gl) = frame.gl() {
            let name = aaubot_viewer::gl_renderer::renderer_name(gl);
            return Some(format!("Gl (glow: {name})"));
        }
        None
    }

    #[wasm_bindgen]
    extern "C" {
        #[wasm_bindgen(js_namespace = console)]
        fn log(s: &str);
    }

    /// The plant state hash after `seconds` of a closed loop, as hex: the default
    /// configuration's (the ideal scenario), or with `preset` (the JSON of `presetJson()`)
    /// merged in. The same number `aaubot run --seconds N --hash [--preset FILE]` prints
    /// natively (libm everywhere).
    #[wasm_bindgen(js_name = hashOfRun)]
    pub fn hash_of_run(seconds: f64, preset: Option<String>) -> Result<String, JsValue> {
        use aaubot_core::config::Config;
        use aaubot_core::sim::state_hash;
        if !(seconds.is_finite() && (0.0..=3600.0).contains(&seconds)) {
            return Err(JsValue::from_str("seconds must be in 0..=3600"));
        }
        let fail = |e: aaubot_core::config::ConfigError| JsValue::from_str(&e.message);
        let config = match preset {
            None => Config::default(),
            Some(text) => Config::default().merge_preset(&text).map_err(fail)?,
        };
        let mut run = config.closed_loop().map_err(fail)?;
        run.run(seconds, &mut |_| {});
        Ok(format!("{:016x}", state_hash(run.state())))
    }

    /// Makes the canvas's WebGL2 context before eframe asks for one (the first request's
    /// attributes hold): without the browser's default 4x multisampling of the whole canvas
    /// and without its depth buffer. egui smooths its own edges and the 3-D view draws into
    /// its own multisampled target, so neither is needed; on a software rasteriser
    /// (SwiftShader) resolving the canvas every frame costs more than the rest of egui's
    /// drawing (docs/web.md, Fast).
    #[cfg(feature = "webgl")]
    fn plain_webgl2_canvas(canvas: &web_sys::HtmlCanvasElement) {
        let attributes = js_sys::Object::new();
        for (key, value) in [("antialias", false), ("depth", false), ("stencil", false)] {
            let _ = js_sys::Reflect::set(&attributes, &key.into(), &value.into());
        }
        if canvas
            .get_context_with_context_options("webgl2", &attributes)
            .ok()
            .flatten()
            .is_none()
        {
            log("aaubot: no WebGL2 context with the page's attributes; eframe chooses");
        }
    }

    /// Starts the app on the canvas with id `aaubot` (called by `index.html`).
    #[wasm_bindgen(start)]
    pub fn start() {
        wasm_bindgen_futures::spawn_local(async {
            let document = web_sys::window()
                .and_then(|w| w.document())
                .expect("a browser document");
            // A page without the canvas (hash.html) only uses the exported functions.
            let Some(canvas) = document
                .get_element_by_id("aaubot")
                .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
            else {
                return;
            };
            #[cfg(feature = "webgl")]
            plain_webgl2_canvas(&canvas);
            let result = eframe::WebRunner::new()
                .start(
                    canvas,
                    eframe::WebOptions::default(),
                    Box::new(|cc| {
                        CTX.with(|c| *c.borrow_mut() = Some(cc.egui_ctx.clone()));
                        // The front door: the closed loop on the thesis's gait, playing; a URL
                        // hash (a preset) can choose otherwise.
                        let mut app = App::default();
                        app.set_scenario("ideal");
                        app.playing = true;
                        apply_url_hash(&mut app);
                        let app = Rc::new(RefCell::new(app));
                        APP.with(|a| *a.borrow_mut() = Some(app.clone()));
                        Ok(Box::new(EframeApp::new(app).with_hook(frame_hook())))
                    }),
                )
                .await;
            if let Err(e) = result {
                log(&format!("aaubot: the app did not start: {e:?}"));
            }
        });
    }
}
