//! aaubot-web: the shared egui app ([`aaubot_viewer::app::App`]) in the browser. eframe's web
//! runner drives it on the page's canvas; wgpu uses WebGPU where the browser has it and WebGL2
//! otherwise (eframe tries them in that order), and the page logs which. The 3-D view is the
//! same [`aaubot_viewer::Viewport3d`] as on the desktop: the scene is rendered into a texture
//! that egui shows, through the device and egui renderer eframe hands out.
//!
//! Built by `cargo xtask web` (wasm32-unknown-unknown, wasm-bindgen `--target web`). On other
//! targets the crate is empty.

#[cfg(target_arch = "wasm32")]
mod browser {
    use aaubot_viewer::Viewport3d;
    use aaubot_viewer::app::App;
    use wasm_bindgen::prelude::*;

    /// The eframe app: the shared app plus its 3-D view.
    struct WebApp {
        app: App,
        viewport: Option<Viewport3d>,
        last_s: Option<f64>,
        logged_backend: bool,
    }

    impl WebApp {
        /// Renders the 3-D view for the app's current scene and camera (before egui paints).
        fn paint_view(&mut self, frame: &eframe::Frame) {
            let Some(rs) = frame.wgpu_render_state() else {
                self.app.set_view_texture(None);
                return;
            };
            if !self.logged_backend {
                let info = rs.adapter.get_info();
                log(&format!(
                    "aaubot: wgpu backend {:?}, adapter {}",
                    info.backend, info.name
                ));
                self.logged_backend = true;
            }
            let viewport = self
                .viewport
                .get_or_insert_with(|| Viewport3d::new(&rs.device));
            if let (Some(scene), Some(camera)) = (self.app.scene(), self.app.camera_view()) {
                let mut renderer = rs.renderer.write();
                let id = viewport.paint(
                    &rs.device,
                    &rs.queue,
                    &mut renderer,
                    scene,
                    &camera,
                    self.app.view_request(),
                );
                self.app.set_view_texture(Some(id));
            }
        }
    }

    impl eframe::App for WebApp {
        fn ui(&mut self, ui: &mut eframe::egui::Ui, frame: &mut eframe::Frame) {
            let now = ui.input(|i| i.time);
            let dt = self.last_s.map_or(0.0, |t| (now - t).clamp(0.0, 0.1));
            self.last_s = Some(now);
            self.paint_view(frame);
            self.app.show(ui, dt);
        }
    }

    #[wasm_bindgen]
    extern "C" {
        #[wasm_bindgen(js_namespace = console)]
        fn log(s: &str);
    }

    /// The plant state hash after `seconds` of the ideal scenario, as hex: the same number
    /// `aaubot run --scenario ideal --seconds N --hash` prints natively (libm everywhere).
    #[wasm_bindgen(js_name = hashOfRun)]
    pub fn hash_of_run(seconds: f64) -> Result<String, JsValue> {
        use aaubot_core::scenario::{ClosedLoop, LoopSettings, scenario, state_hash};
        if !(seconds.is_finite() && (0.0..=3600.0).contains(&seconds)) {
            return Err(JsValue::from_str("seconds must be in 0..=3600"));
        }
        let model = aaubot_core::model::RobotModel::thesis();
        let spec = scenario("ideal").ok_or_else(|| JsValue::from_str("no ideal scenario"))?;
        let mut run = ClosedLoop::new(&model, spec, &LoopSettings::default())
            .map_err(|e| JsValue::from_str(&e.to_string()))?;
        run.run(seconds, &mut |_| {});
        Ok(format!("{:016x}", state_hash(run.state())))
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
            let result = eframe::WebRunner::new()
                .start(
                    canvas,
                    eframe::WebOptions::default(),
                    Box::new(|_cc| {
                        Ok(Box::new(WebApp {
                            app: App::default(),
                            viewport: None,
                            last_s: None,
                            logged_backend: false,
                        }))
                    }),
                )
                .await;
            if let Err(e) = result {
                log(&format!("aaubot: the app did not start: {e:?}"));
            }
        });
    }
}
