//! `aaubot view`: the app in a desktop window (winit + wgpu + egui). The 3-D view fills the
//! window, following the pelvis; the app's panels float over it, as in `aaubot render --overlay`.
//! Needs a display (X11 or Wayland); without one it says so and exits.

use aaubot_viewer::app::App;
use aaubot_viewer::offscreen::paint_egui;
use aaubot_viewer::renderer::{DEPTH_FORMAT, SceneRenderer};
use aaubot_viewer::{CameraPreset, OrbitCamera};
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
    scene: SceneRenderer,
    egui_renderer: egui_wgpu::Renderer,
    egui_state: egui_winit::State,
    depth: wgpu::TextureView,
}

struct Viewer {
    app: App,
    ctx: egui::Context,
    camera: CameraPreset,
    gfx: Option<Gfx>,
    last: Instant,
    frames: u64,
    exit_after: Option<u64>,
    error: Option<String>,
}

fn depth_view(device: &wgpu::Device, width: u32, height: u32) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some("window depth"),
            size: wgpu::Extent3d {
                width: width.max(1),
                height: height.max(1),
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&Default::default())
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
        let scene = SceneRenderer::new(&device, config.format, 1);
        let egui_renderer = egui_wgpu::Renderer::new(&device, config.format, Default::default());
        let egui_state = egui_winit::State::new(
            self.ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(device.limits().max_texture_dimension_2d as usize),
        );
        let depth = depth_view(&device, config.width, config.height);
        Ok(Gfx {
            window,
            surface,
            device,
            queue,
            config,
            scene,
            egui_renderer,
            egui_state,
            depth,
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
        let full = self.ctx.run_ui(input, |root| {
            egui::Frame::window(root.style()).show(root, |panel| {
                panel.set_max_width(560.0);
                app.ui(panel, dt);
            });
        });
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
        if let Some(scene) = self.app.scene() {
            let camera = OrbitCamera::preset(self.camera, scene).view();
            let aspect = g.config.width as f32 / g.config.height.max(1) as f32;
            g.scene.prepare(&g.device, &g.queue, scene, &camera, aspect);
            g.scene.render(&mut encoder, &view, None, &g.depth);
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
                    g.depth = depth_view(&g.device, g.config.width, g.config.height);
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
pub fn run_window(app: App, camera: CameraPreset, exit_after: Option<u64>) -> Result<u64, String> {
    let event_loop = EventLoop::new().map_err(|e| {
        format!("cannot open a window ({e}); `aaubot view` needs a display: use `aaubot render` without one")
    })?;
    let mut viewer = Viewer {
        app,
        ctx: egui::Context::default(),
        camera,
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
