//! The 3-D view as an egui image. The scene is rendered (with depth and 4x MSAA, which an egui
//! paint callback's pass does not have) into a texture of the view's size, and that texture is
//! registered with egui's wgpu renderer. The app then shows it as an ordinary image, so the same
//! `App::show` draws the robot in the desktop window, in the browser (eframe hands out its
//! `egui_wgpu::Renderer`) and in any other egui-wgpu host.

use crate::camera::CameraView;
use crate::renderer::{DEPTH_FORMAT, FRAME_FORMAT, Layers, SAMPLES, SceneRenderer, target_texture};
use aaubot_core::scene::Scene;

/// Colour, multisample and depth targets of one size.
struct Targets {
    size: [u32; 2],
    /// The multisampled target (none at one sample: the pass draws into `color`).
    msaa: Option<wgpu::TextureView>,
    /// The picture as the pass writes it: sRGB, linear values encoded on the way in.
    color: wgpu::TextureView,
    /// The same texture as egui samples it: its sRGB bytes read as they are. egui-wgpu takes
    /// a texture's values for gamma-encoded colour (its own textures are `Rgba8Unorm`), so the
    /// sRGB view, which decodes, showed the view darker than the offscreen frames (a green of
    /// sRGB 109 as 38).
    shown: wgpu::TextureView,
    depth: wgpu::TextureView,
}

impl Targets {
    fn new(device: &wgpu::Device, size: [u32; 2], samples: u32) -> Self {
        let texture = |label: &str, format, samples, usage| {
            target_texture(device, label, size, format, samples, usage)
                .create_view(&Default::default())
        };
        let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let raw = FRAME_FORMAT.remove_srgb_suffix();
        let picture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("view colour"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FRAME_FORMAT,
            usage: attach | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[raw],
        });
        Self {
            size,
            msaa: (samples > 1).then(|| texture("view msaa", FRAME_FORMAT, samples, attach)),
            color: picture.create_view(&Default::default()),
            shown: picture.create_view(&wgpu::TextureViewDescriptor {
                format: Some(raw),
                ..Default::default()
            }),
            depth: texture("view depth", DEPTH_FORMAT, samples, attach),
        }
    }
}

/// The scene renderer and the texture egui shows.
pub struct Viewport3d {
    renderer: SceneRenderer,
    samples: u32,
    targets: Option<Targets>,
    texture: Option<egui::TextureId>,
}

impl Viewport3d {
    /// A viewport on `device` (the device egui's renderer uses), 4x multisampled.
    pub fn new(device: &wgpu::Device) -> Self {
        Self::with_samples(device, SAMPLES)
    }

    /// A viewport with `samples` per pixel (1: no multisampling, for software rasterisers
    /// where 4x costs more than the rest of the frame).
    pub fn with_samples(device: &wgpu::Device, samples: u32) -> Self {
        let samples = if samples > 1 { SAMPLES } else { 1 };
        Self {
            renderer: SceneRenderer::new(device, FRAME_FORMAT, samples),
            samples,
            targets: None,
            texture: None,
        }
    }

    /// Frees the texture egui was given (the viewport is being replaced).
    pub fn release(self, egui_renderer: &mut egui_wgpu::Renderer) {
        if let Some(id) = self.texture {
            egui_renderer.free_texture(&id);
        }
    }

    /// Renders the `layers` of `scene` seen by `camera` into a texture of `size_px` (clamped to
    /// 1..=`max_side` per side) and returns egui's id of it. Resizing keeps the id: egui's renderer is told
    /// to sample the new texture.
    pub fn paint(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        egui_renderer: &mut egui_wgpu::Renderer,
        scene: &Scene,
        camera: &CameraView,
        size_px: [u32; 2],
        layers: Layers,
    ) -> egui::TextureId {
        let max_side = device.limits().max_texture_dimension_2d;
        let size = size_px.map(|s| s.clamp(1, max_side));
        let resized = self.targets.as_ref().is_none_or(|t| t.size != size);
        if resized {
            self.targets = Some(Targets::new(device, size, self.samples));
        }
        let targets = self.targets.as_ref().expect("targets were just made");
        let aspect = size[0] as f32 / size[1] as f32;
        self.renderer.set_layers(layers);
        self.renderer.prepare(device, queue, scene, camera, aspect);
        let mut encoder = device.create_command_encoder(&Default::default());
        match &targets.msaa {
            Some(msaa) => {
                self.renderer
                    .render(&mut encoder, msaa, Some(&targets.color), &targets.depth)
            }
            None => self
                .renderer
                .render(&mut encoder, &targets.color, None, &targets.depth),
        }
        queue.submit([encoder.finish()]);
        let filter = wgpu::FilterMode::Linear;
        match self.texture {
            Some(id) if resized => {
                egui_renderer.update_egui_texture_from_wgpu_texture(
                    device,
                    &targets.shown,
                    filter,
                    id,
                );
                id
            }
            Some(id) => id,
            None => {
                let id = egui_renderer.register_native_texture(device, &targets.shown, filter);
                self.texture = Some(id);
                id
            }
        }
    }
}
