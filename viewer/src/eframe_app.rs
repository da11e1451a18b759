//! The one eframe app the desktop window (`aaubot view`, [`run_native`]) and the web page
//! (`eframe::WebRunner`) both start: the shared [`App`] plus its 3-D view, which is rendered here
//! by [`Viewport3d`] into a texture egui shows, before egui paints. So the view is painted in one
//! place for both hosts; `aaubot render` paints it offscreen with the same viewport.

use crate::app::App;
#[cfg(feature = "glow")]
use crate::gl_renderer::GlSceneRenderer;
#[cfg(feature = "wgpu")]
use crate::viewport::Viewport3d;
use std::cell::{Cell, RefCell};
use std::rc::Rc;

/// Called once per frame before drawing, with the input time [s] (the page counts its frames
/// and notes the backend for its JS API).
pub type FrameHook = Box<dyn FnMut(&eframe::Frame, f64)>;

/// The shared app as an eframe app.
pub struct EframeApp {
    app: Rc<RefCell<App>>,
    /// The wgpu view and whether it draws fast (one sample).
    #[cfg(feature = "wgpu")]
    viewport: Option<(Viewport3d, bool)>,
    #[cfg(feature = "glow")]
    gl_view: Option<Result<GlView, String>>,
    last_s: Option<f64>,
    hook: Option<FrameHook>,
    frames: Rc<Cell<u64>>,
    close_after: Option<u64>,
}

impl EframeApp {
    /// The eframe app around `app` (shared with the host, which may call into it between
    /// frames).
    pub fn new(app: Rc<RefCell<App>>) -> Self {
        Self {
            app,
            #[cfg(feature = "wgpu")]
            viewport: None,
            #[cfg(feature = "glow")]
            gl_view: None,
            last_s: None,
            hook: None,
            frames: Rc::new(Cell::new(0)),
            close_after: None,
        }
    }

    /// With `hook` called at the start of every frame.
    pub fn with_hook(mut self, hook: FrameHook) -> Self {
        self.hook = Some(hook);
        self
    }

    /// Closes the window after `frames` frames (smoke tests), counting into `counter`.
    pub fn closing_after(mut self, frames: Option<u64>, counter: Rc<Cell<u64>>) -> Self {
        self.close_after = frames;
        self.frames = counter;
        self
    }

    /// Renders the 3-D view for the app's current scene and camera (before egui paints), with
    /// whichever renderer eframe runs: wgpu (the desktop, the WebGPU page) or glow (the WebGL2
    /// page).
    fn paint_view(&mut self, frame: &eframe::Frame) {
        #[cfg(feature = "wgpu")]
        if let Some(rs) = frame.wgpu_render_state() {
            self.paint_view_wgpu(rs);
            return;
        }
        #[cfg(feature = "glow")]
        if let Some(gl) = frame.gl() {
            self.paint_view_glow(gl);
            return;
        }
        let _ = frame;
        self.app.borrow_mut().set_view_texture(None);
    }

    /// Software rasterisers (SwiftShader, llvmpipe, lavapipe) spend most of a frame on 4x MSAA
    /// and on the view's pixels: there one sample at half the resolution, a quarter the cost; a
    /// GPU keeps full quality (the app's `quality` parameter can choose either).
    #[cfg(feature = "wgpu")]
    fn paint_view_wgpu(&mut self, rs: &egui_wgpu::RenderState) {
        let software = is_software(&rs.adapter.get_info());
        let mut app = self.app.borrow_mut();
        let fast = app.view_quality.fast_on(software);
        let mut renderer = rs.renderer.write();
        if self.viewport.as_ref().is_some_and(|(_, f)| *f != fast)
            && let Some((old, _)) = self.viewport.take()
        {
            old.release(&mut renderer);
        }
        let (viewport, _) = self.viewport.get_or_insert_with(|| {
            (
                Viewport3d::with_samples(&rs.device, if fast { 1 } else { 4 }),
                fast,
            )
        });
        let size = view_size(app.view_request(), fast);
        if let (Some(scene), Some(camera)) = (app.scene(), app.camera_view()) {
            let layers = app.layers();
            let id = viewport.paint(
                &rs.device,
                &rs.queue,
                &mut renderer,
                scene,
                &camera,
                size,
                layers,
            );
            app.set_view_texture(Some(id));
        }
    }

    /// The WebGL2 page: the frame's draw list goes into a paint callback that egui_glow calls
    /// in its pass ([`GlSceneRenderer::paint`]). A renderer that cannot be made (a shader the
    /// browser refuses) leaves the view's label and says why once.
    #[cfg(feature = "glow")]
    fn paint_view_glow(&mut self, gl: &std::sync::Arc<glow::Context>) {
        let state = self.gl_view.get_or_insert_with(|| GlView::new(gl));
        let mut app = self.app.borrow_mut();
        let view = match state {
            Ok(view) => view,
            Err(e) => {
                if app.message.is_none() {
                    app.message = Some(format!("the 3-D view cannot be drawn: {e}"));
                }
                app.set_view_texture(None);
                return;
            }
        };
        if let Some(e) = view.error.lock().ok().and_then(|mut e| e.take()) {
            app.message = Some(format!("the 3-D view: {e}"));
        }
        let fast = app.view_quality.fast_on(view.software);
        let size = view_size(app.view_request(), fast);
        if let (Some(scene), Some(camera)) = (app.scene(), app.camera_view()) {
            let aspect = size[0] as f32 / size[1] as f32;
            let list = crate::draw_list::DrawList::of(scene, &camera, aspect, app.layers());
            let renderer = view.renderer.clone();
            let error = view.error.clone();
            let callback = egui_glow::CallbackFn::new(move |info, painter| {
                let Ok(mut renderer) = renderer.lock() else {
                    return;
                };
                renderer.set_fast(painter.gl(), fast);
                let v = info.viewport_in_pixels();
                let viewport = [v.left_px, v.from_bottom_px, v.width_px, v.height_px];
                if let Err(e) = renderer.paint(
                    painter.gl(),
                    &list,
                    size,
                    painter.intermediate_fbo(),
                    viewport,
                ) && let Ok(mut slot) = error.lock()
                {
                    *slot = Some(e);
                }
            });
            app.set_view_callback(std::sync::Arc::new(callback));
        }
    }
}

/// The WebGL2 renderer, shared with the paint callbacks, and what it found.
#[cfg(feature = "glow")]
struct GlView {
    renderer: std::sync::Arc<std::sync::Mutex<GlSceneRenderer>>,
    software: bool,
    /// The last paint's failure, for the app to show.
    error: std::sync::Arc<std::sync::Mutex<Option<String>>>,
}

#[cfg(feature = "glow")]
impl GlView {
    fn new(gl: &glow::Context) -> Result<Self, String> {
        let software = crate::gl_renderer::is_software_gl(gl);
        Ok(Self {
            renderer: std::sync::Arc::new(std::sync::Mutex::new(GlSceneRenderer::new(
                gl, software,
            )?)),
            software,
            error: Default::default(),
        })
    }
}

/// The 3-D view's picture size for the view's `wanted` pixels: half when drawing fast.
fn view_size(wanted: [u32; 2], fast: bool) -> [u32; 2] {
    let scale = if fast { 0.5 } else { 1.0 };
    wanted.map(|s| ((s as f32 * scale) as u32).max(1))
}

/// Whether the adapter is a software rasteriser.
#[cfg(feature = "wgpu")]
pub fn is_software(info: &wgpu::AdapterInfo) -> bool {
    info.device_type == wgpu::DeviceType::Cpu || crate::draw_list::is_software_name(&info.name)
}

/// The longest wall time one frame advances the run by [s]. Playback keeps its speed down to
/// 1 / this frames per second (4: software WebGL2 draws the page at about 7 frames/s, where the
/// earlier 0.1 s played the closed loop at 0.7x instead of 1x); a longer gap (a hidden tab, a
/// breakpoint) does not make the next frame compute seconds of simulation.
const MAX_FRAME_WALL_S: f64 = 0.25;

impl eframe::App for EframeApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        // A window asked to close may still be asked for a frame: it draws nothing more.
        if self.close_after.is_some_and(|n| self.frames.get() >= n) {
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        let now = ui.input(|i| i.time);
        let dt = self
            .last_s
            .map_or(0.0, |t| (now - t).clamp(0.0, MAX_FRAME_WALL_S));
        self.last_s = Some(now);
        if let Some(hook) = self.hook.as_mut() {
            hook(frame, now);
        }
        self.paint_view(frame);
        self.app.borrow_mut().show(ui, dt);
        let drawn = self.frames.get() + 1;
        self.frames.set(drawn);
        if self.close_after.is_some_and(|n| drawn >= n) {
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}

/// Opens the desktop window on `app` and runs until it is closed (or after `close_after`
/// frames, for smoke tests). Returns the number of frames drawn.
#[cfg(all(not(target_arch = "wasm32"), feature = "wgpu"))]
pub fn run_native(app: App, close_after: Option<u64>) -> Result<u64, String> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("AAU-BOT1")
            .with_inner_size([1280.0, 760.0]),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    let counter = Rc::new(Cell::new(0));
    let app = Rc::new(RefCell::new(app));
    let shared = counter.clone();
    eframe::run_native(
        "AAU-BOT1",
        options,
        Box::new(move |cc| {
            // Playback advances with the wall clock: draw continuously, as a viewer does.
            let ctx = cc.egui_ctx.clone();
            let hook: FrameHook = Box::new(move |_, _| ctx.request_repaint());
            Ok(Box::new(
                EframeApp::new(app)
                    .with_hook(hook)
                    .closing_after(close_after, shared),
            ))
        }),
    )
    .map_err(|e| {
        format!(
            "cannot open a window ({e}); `aaubot view` needs a display: use `aaubot render` without one"
        )
    })?;
    Ok(counter.get())
}
