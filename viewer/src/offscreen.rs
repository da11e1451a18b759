//! Offscreen rendering with no window and no display: frames into a texture, read back as RGBA.
//! Without a GPU, wgpu picks Mesa's CPU drivers (lavapipe for Vulkan, llvmpipe for GL).

use crate::app::App;
use crate::camera::CameraView;
use crate::renderer::{DEPTH_FORMAT, FRAME_FORMAT, SAMPLES, SceneRenderer, target_texture};
use crate::viewport::Viewport3d;
use aaubot_core::scene::Scene;

/// Why offscreen rendering could not start.
#[derive(Debug)]
pub enum RenderError {
    /// No adapter at all (no GPU and no Mesa CPU driver): install `mesa-vulkan-drivers`.
    NoAdapter(String),
    /// The adapter refused a device.
    NoDevice(String),
    /// The size is zero or beyond the adapter's limit.
    BadSize {
        /// Requested width [px].
        width: u32,
        /// Requested height [px].
        height: u32,
        /// The adapter's largest 2-D texture side [px].
        max: u32,
    },
    /// Reading the frame back failed.
    Readback(String),
}

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RenderError::NoAdapter(e) => write!(
                f,
                "no graphics adapter ({e}); without a GPU install Mesa's CPU driver: apt-get install mesa-vulkan-drivers"
            ),
            RenderError::NoDevice(e) => write!(f, "the graphics adapter refused a device: {e}"),
            RenderError::BadSize { width, height, max } => {
                write!(
                    f,
                    "frame size {width}x{height}: each side must be 1..={max}"
                )
            }
            RenderError::Readback(e) => write!(f, "reading the frame back failed: {e}"),
        }
    }
}

impl std::error::Error for RenderError {}

/// A device, the renderer and offscreen targets of one size.
pub struct Offscreen {
    device: wgpu::Device,
    queue: wgpu::Queue,
    renderer: SceneRenderer,
    msaa: wgpu::TextureView,
    color: wgpu::Texture,
    color_view: wgpu::TextureView,
    depth: wgpu::TextureView,
    readback: wgpu::Buffer,
    width: u32,
    height: u32,
    padded_row: u32,
    adapter: wgpu::AdapterInfo,
    last_cpu_s: f64,
    /// egui's renderer for overlays, created on first use.
    egui: Option<egui_wgpu::Renderer>,
    /// The app's 3-D view for [`Offscreen::render_app`], created on first use.
    viewport: Option<Viewport3d>,
}

impl Offscreen {
    /// Opens the default adapter (a GPU if there is one, else a CPU driver) for frames of
    /// `width` x `height` pixels.
    pub fn new(width: u32, height: u32) -> Result<Self, RenderError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter =
            pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
                .or_else(|_| {
                    pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                        force_fallback_adapter: true,
                        ..Default::default()
                    }))
                })
                .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let max = adapter.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::BadSize { width, height, max });
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("aaubot offscreen"),
            required_limits:
                wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoDevice(e.to_string()))?;
        let renderer = SceneRenderer::new(&device, FRAME_FORMAT, SAMPLES);
        let texture = |label: &str, format, samples, usage| {
            target_texture(&device, label, [width, height], format, samples, usage)
        };
        let msaa = texture(
            "msaa",
            FRAME_FORMAT,
            SAMPLES,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        )
        .create_view(&Default::default());
        let color = texture(
            "frame",
            FRAME_FORMAT,
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let color_view = color.create_view(&Default::default());
        let depth = texture(
            "depth",
            DEPTH_FORMAT,
            SAMPLES,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        )
        .create_view(&Default::default());
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let padded_row = (4 * width).div_ceil(align) * align;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(padded_row) * u64::from(height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Ok(Self {
            adapter: adapter.get_info(),
            device,
            queue,
            renderer,
            msaa,
            color,
            color_view,
            depth,
            readback,
            width,
            height,
            padded_row,
            last_cpu_s: 0.0,
            egui: None,
            viewport: None,
        })
    }

    /// Name and backend of the adapter in use, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan)`.
    pub fn adapter_name(&self) -> String {
        format!("{} ({:?})", self.adapter.name, self.adapter.backend)
    }

    /// CPU time of the last frame's preparation and command recording (before the driver
    /// rasterises) [s]: the renderer's own cost.
    pub fn last_cpu_s(&self) -> f64 {
        self.last_cpu_s
    }

    /// Frame size (width, height) [px].
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// What [`Offscreen::render`] draws of a scene (the visual robot and its shadow unless set).
    pub fn set_layers(&mut self, layers: crate::draw_list::Layers) {
        self.renderer.set_layers(layers);
    }

    /// Renders `scene` from `camera`; returns tightly packed sRGB RGBA rows, top row first.
    pub fn render(&mut self, scene: &Scene, camera: &CameraView) -> Result<Vec<u8>, RenderError> {
        self.render_frame(scene, camera)
    }

    fn render_frame(&mut self, scene: &Scene, camera: &CameraView) -> Result<Vec<u8>, RenderError> {
        let cpu = std::time::Instant::now();
        let aspect = self.width as f32 / self.height as f32;
        self.renderer
            .prepare(&self.device, &self.queue, scene, camera, aspect);
        let mut encoder = self.device.create_command_encoder(&Default::default());
        self.renderer.render(
            &mut encoder,
            &self.msaa,
            Some(&self.color_view),
            &self.depth,
        );
        self.last_cpu_s = cpu.elapsed().as_secs_f64();
        self.finish(encoder)
    }

    /// Copies the resolved frame out, submits `encoder` and reads the pixels back.
    fn finish(&mut self, mut encoder: wgpu::CommandEncoder) -> Result<Vec<u8>, RenderError> {
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.color,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d {
                width: self.width,
                height: self.height,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);
        self.read_back()
    }

    /// The whole app as its window shows it ([`App::show`]: controls on the right, the 3-D view
    /// in the middle, from the app's own camera), for `aaubot render --overlay`.
    pub fn render_app(
        &mut self,
        app: &mut App,
        ctx: &egui::Context,
    ) -> Result<Vec<u8>, RenderError> {
        let cpu = std::time::Instant::now();
        let egui_renderer = self.egui.get_or_insert_with(|| {
            egui_wgpu::Renderer::new(&self.device, FRAME_FORMAT, Default::default())
        });
        let viewport = self
            .viewport
            .get_or_insert_with(|| Viewport3d::new(&self.device));
        let (device, queue) = (&self.device, &self.queue);
        let mut paint_view = |app: &mut App| {
            if let (Some(scene), Some(camera)) = (app.scene(), app.camera_view()) {
                let id = viewport.paint(
                    device,
                    queue,
                    egui_renderer,
                    scene,
                    &camera,
                    app.view_request(),
                    app.layers(),
                );
                app.set_view_texture(Some(id));
            }
        };
        // The first frame needs a texture to lay out; later ones repaint it at the size the
        // layout asked for, before egui samples it.
        paint_view(app);
        let size = egui::vec2(self.width as f32, self.height as f32);
        let input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, size)),
            ..Default::default()
        };
        let full = ctx.run_ui(input, |root| app.show(root, 0.0));
        paint_view(app);
        let mut encoder = self.device.create_command_encoder(&Default::default());
        clear(&mut encoder, &self.color_view);
        paint_egui(
            egui_renderer,
            &self.device,
            &self.queue,
            &mut encoder,
            &self.color_view,
            ctx,
            full,
            [self.width, self.height],
        );
        self.last_cpu_s = cpu.elapsed().as_secs_f64();
        self.finish(encoder)
    }

    fn read_back(&mut self) -> Result<Vec<u8>, RenderError> {
        let slice = self.readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| RenderError::Readback(e.to_string()))?
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        let mut rgba = Vec::with_capacity((4 * self.width * self.height) as usize);
        {
            let data = self
                .readback
                .get_mapped_range(..)
                .map_err(|e| RenderError::Readback(e.to_string()))?;
            for row in data.chunks(self.padded_row as usize) {
                rgba.extend_from_slice(&row[..(4 * self.width) as usize]);
            }
        }
        self.readback.unmap();
        Ok(rgba)
    }
}

/// Paints one egui pass (`full`, from `ctx.run_ui`) over `target` (which keeps its contents):
/// applies and drains the texture changes, uploads the meshes and records the draw. Shared by
/// offscreen overlays and the desktop window.
pub fn paint_egui(
    egui_renderer: &mut egui_wgpu::Renderer,
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    encoder: &mut wgpu::CommandEncoder,
    target: &wgpu::TextureView,
    ctx: &egui::Context,
    full: egui::FullOutput,
    size_in_pixels: [u32; 2],
) {
    // Every delta must be applied (and drained): egui checks it in debug builds.
    let mut textures = full.textures_delta;
    for (id, deltas) in textures.set.drain() {
        for delta in &deltas {
            egui_renderer.update_texture(device, queue, id, delta);
        }
    }
    let jobs = ctx.tessellate(full.shapes, full.pixels_per_point);
    let screen = egui_wgpu::ScreenDescriptor {
        size_in_pixels,
        pixels_per_point: full.pixels_per_point,
    };
    egui_renderer.update_buffers(device, queue, encoder, &jobs, &screen);
    {
        let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("egui"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        egui_renderer.render(&mut pass.forget_lifetime(), &jobs, &screen);
    }
    for id in textures.free.drain() {
        egui_renderer.free_texture(&id);
    }
}

/// Clears `target` to the sky colour (the app's panels do not cover every pixel).
fn clear(encoder: &mut wgpu::CommandEncoder, target: &wgpu::TextureView) {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("clear"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(crate::renderer::SKY),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    });
}
