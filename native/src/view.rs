//! `aaubot view`: the app in a desktop window (winit + wgpu + egui), laid out by `App::show`:
//! controls on the right, the 3-D view (rendered by `Viewport3d` into a texture egui shows) in
//! the middle. Needs a display (X11 or Wayland); without one it says so and exits.

use aaubot_viewer::app::App;
use aaubot_viewer::offscreen::paint_egui;
use aaubot_viewer::{CameraPreset, Viewport3d};
use std::sync::Arc;
use std::time::Instant;
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::window::{Window, WindowId};

struct Gfx {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    config: wgpu::SurfaceConfiguration,
    viewport: Viewport3d,
    egui_renderer: egui_wgpu::Renderer,
    egui_state: egui_winit::State,
}

struct Viewer {
    app: App,
    ctx: egui::Context,
    gfx: Option<Gfx>,
    last: Instant,
    frames: u64,
    exit_after: Option<u64>,
    error: Option<String>,
}

impl Viewer {
    fn open(&self, event_loop: &ActiveEventLoop) -> Result<Gfx, String> {
        let attrs = Window::default_attributes()
            .with_title("AAU-BOT1")
            .with_inner_size(winit::dpi::LogicalSize::new(1280.0, 760.0));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(|e| format!("cannot open a window: {e}"))?,
        );
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(
                Box::new(event_loop.owned_display_handle()),
            ));
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| format!("cannot draw into the window: {e}"))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            compatible_surface: Some(&surface),
            ..Default::default()
        }))
        .map_err(|e| format!("no graphics adapter for the window: {e}"))?;
        let (device, queue) = pollster::block_on(adapter.request_device(&Default::default()))
            .map_err(|e| format!("the adapter refused a device: {e}"))?;
        let size = window.inner_size();
        let config = surface
            .get_default_config(&adapter, size.width.max(1), size.height.max(1))
            .ok_or("the window surface is not supported by the adapter")?;
        surface.configure(&device, &config);
        let viewport = Viewport3d::new(&device);
        let egui_renderer = egui_wgpu::Renderer::new(&device, config.format, Default::default());
        let egui_state = egui_winit::State::new(
            self.ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(device.limits().max_texture_dimension_2d as usize),
        );
        Ok(Gfx {
            window,
            surface,
            device,
            queue,
            config,
            viewport,
            egui_renderer,
            egui_state,
        })
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) {
        let Some(g) = self.gfx.as_mut() else {
            return;
        };
        let dt = self.last.elapsed().as_secs_f64().min(0.1);
        self.last = Instant::now();
        let input = g.egui_state.take_egui_input(&g.window);
        let app = &mut self.app;
        let full = self.ctx.run_ui(input, |root| app.show(root, dt));
        g.egui_state
            .handle_platform_output(&g.window, full.platform_output.clone());
        let frame = match g.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            _ => {
                // Lost, outdated or occluded: reconfigure and try on the next frame.
                g.surface.configure(&g.device, &g.config);
                return;
            }
        };
        let view = frame.texture.create_view(&Default::default());
        let mut encoder = g.device.create_command_encoder(&Default::default());
        // The view's texture is sampled when egui paints below, so rendering it now shows
        // this frame's scene (at the size the view had in this frame's layout).
        if let (Some(scene), Some(camera)) = (self.app.scene(), self.app.camera_view()) {
            let id = g.viewport.paint(
                &g.device,
                &g.queue,
                &mut g.egui_renderer,
                scene,
                &camera,
                self.app.view_request(),
            );
            self.app.set_view_texture(Some(id));
        }
        paint_egui(
            &mut g.egui_renderer,
            &g.device,
            &g.queue,
            &mut encoder,
            &view,
            &self.ctx,
            full,
            [g.config.width, g.config.height],
        );
        g.queue.submit([encoder.finish()]);
        g.queue.present(frame);
        self.frames += 1;
        if self.exit_after.is_some_and(|n| self.frames >= n) {
            event_loop.exit();
        }
    }
}

impl ApplicationHandler for Viewer {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_none() {
            match self.open(event_loop) {
                Ok(g) => self.gfx = Some(g),
                Err(e) => {
                    self.error = Some(e);
                    event_loop.exit();
                }
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if let Some(g) = self.gfx.as_mut() {
            let response = g.egui_state.on_window_event(&g.window, &event);
            if response.repaint {
                g.window.request_redraw();
            }
        }
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let Some(g) = self.gfx.as_mut() {
                    g.config.width = size.width.max(1);
                    g.config.height = size.height.max(1);
                    g.surface.configure(&g.device, &g.config);
                }
            }
            WindowEvent::RedrawRequested => self.redraw(event_loop),
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(g) = self.gfx.as_ref() {
            g.window.request_redraw();
        }
    }
}

/// Opens the window on `app` and runs until it is closed (or after `exit_after` frames, for
/// smoke tests). Returns the number of frames drawn.
pub fn run_window(
    mut app: App,
    camera: CameraPreset,
    exit_after: Option<u64>,
) -> Result<u64, String> {
    app.set_camera(camera);
    let event_loop = EventLoop::new().map_err(|e| {
        format!("cannot open a window ({e}); `aaubot view` needs a display: use `aaubot render` without one")
    })?;
    let mut viewer = Viewer {
        app,
        ctx: egui::Context::default(),
        gfx: None,
        last: Instant::now(),
        frames: 0,
        exit_after,
        error: None,
    };
    event_loop
        .run_app(&mut viewer)
        .map_err(|e| format!("the window's event loop failed: {e}"))?;
    match viewer.error {
        Some(e) => Err(e),
        None => Ok(viewer.frames),
    }
}
