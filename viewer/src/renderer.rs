//! The wgpu scene renderer: draws a [`Scene`] into any texture view it is given (a window
//! surface, an egui paint callback or an offscreen texture), the shape of the wgpu examples'
//! `render(view, device, queue)`.

use crate::camera::CameraView;
use aaubot_core::DVec3;
use aaubot_core::scene::{MarkerKind, SUPPORT_RGB, Scene};
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

/// Colour format of the frames the renderer draws into (offscreen and in the app's 3-D view) (sRGB-encoded 8-bit RGBA, what PNG files hold).
pub const FRAME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// Multisampling of those frames (lavapipe and llvmpipe both support 4).
pub const SAMPLES: u32 = 4;

/// Depth buffer format of every pass.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Background colour (a light sky), linear RGB.
pub const SKY: wgpu::Color = wgpu::Color {
    r: 0.78,
    g: 0.84,
    b: 0.92,
    a: 1.0,
};

/// Half size of a marker cube [m].
const MARKER_HALF_M: f32 = 0.018;
/// Half size of the ground quad [m].
const GROUND_HALF_M: f32 = 6.0;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct CameraUniform {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    light_dir: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GroundUniform {
    placement: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct CubeVertex {
    position: [f32; 3],
    normal: [f32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Instance {
    model: [[f32; 4]; 4],
    color: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct LineVertex {
    position: [f32; 3],
    color: [f32; 4],
}

fn v3(p: DVec3) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

fn rgba(c: [f32; 3]) -> [f32; 4] {
    [c[0], c[1], c[2], 1.0]
}

/// The unit cube (corners at +-1): 24 vertices (flat normals per face), 36 indices.
fn cube() -> (Vec<CubeVertex>, Vec<u16>) {
    let mut v = Vec::with_capacity(24);
    let mut idx = Vec::with_capacity(36);
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let mut n = [0.0; 3];
            n[axis] = sign;
            let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
            let base = v.len() as u16;
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let mut p = [0.0; 3];
                p[axis] = sign;
                p[u] = a;
                p[w] = b;
                v.push(CubeVertex {
                    position: p,
                    normal: n,
                });
            }
            // Counter-clockwise seen from outside.
            if sign > 0.0 {
                idx.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
            } else {
                idx.extend_from_slice(&[base, base + 2, base + 1, base, base + 3, base + 2]);
            }
        }
    }
    (v, idx)
}

/// GPU resources for drawing scenes; create once per device and colour format.
pub struct SceneRenderer {
    boxes: wgpu::RenderPipeline,
    grid: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    cube_vertices: wgpu::Buffer,
    cube_indices: wgpu::Buffer,
    cube_index_count: u32,
    camera_buffer: wgpu::Buffer,
    camera_group: wgpu::BindGroup,
    ground_buffer: wgpu::Buffer,
    ground_group: wgpu::BindGroup,
    instances: wgpu::Buffer,
    instance_capacity: usize,
    instance_count: u32,
    line_vertices: wgpu::Buffer,
    line_capacity: usize,
    line_count: u32,
}

fn uniform_layout(device: &wgpu::Device, label: &str) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    })
}

fn depth_state(bias_lines: bool) -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(!bias_lines),
        depth_compare: Some(wgpu::CompareFunction::LessEqual),
        stencil: Default::default(),
        bias: Default::default(),
    }
}

impl SceneRenderer {
    /// Pipelines and buffers for drawing into targets of `color_format` (with a
    /// [`DEPTH_FORMAT`] depth attachment and `sample_count` samples).
    pub fn new(
        device: &wgpu::Device,
        color_format: wgpu::TextureFormat,
        sample_count: u32,
    ) -> Self {
        let camera_layout = uniform_layout(device, "camera");
        let ground_layout = uniform_layout(device, "ground");
        let module = |label: &str, src: &str| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(src.into()),
            })
        };
        let scene_wgsl = module("scene.wgsl", include_str!("../../shaders/scene.wgsl"));
        let grid_wgsl = module("grid.wgsl", include_str!("../../shaders/grid.wgsl"));
        let lines_wgsl = module("lines.wgsl", include_str!("../../shaders/lines.wgsl"));
        let layout = |groups: &[Option<&wgpu::BindGroupLayout>]| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: groups,
                immediate_size: 0,
            })
        };
        let camera_only = layout(&[Some(&camera_layout)]);
        let camera_ground = layout(&[Some(&camera_layout), Some(&ground_layout)]);
        let target = [Some(wgpu::ColorTargetState {
            format: color_format,
            blend: Some(wgpu::BlendState::ALPHA_BLENDING),
            write_mask: wgpu::ColorWrites::ALL,
        })];
        let multisample = wgpu::MultisampleState {
            count: sample_count,
            ..Default::default()
        };
        let cube_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let instance_attrs = wgpu::vertex_attr_array![
            2 => Float32x4, 3 => Float32x4, 4 => Float32x4, 5 => Float32x4, 6 => Float32x4
        ];
        let line_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let pipeline = |label: &str,
                        layout: &wgpu::PipelineLayout,
                        module: &wgpu::ShaderModule,
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        topology: wgpu::PrimitiveTopology,
                        cull: Option<wgpu::Face>,
                        lines: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    cull_mode: cull,
                    ..Default::default()
                },
                depth_stencil: Some(depth_state(lines)),
                multisample,
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &target,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let boxes = pipeline(
            "boxes",
            &camera_only,
            &scene_wgsl,
            &[
                Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<CubeVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &cube_attrs,
                }),
                Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Instance>() as u64,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &instance_attrs,
                }),
            ],
            wgpu::PrimitiveTopology::TriangleList,
            Some(wgpu::Face::Back),
            false,
        );
        let grid = pipeline(
            "grid",
            &camera_ground,
            &grid_wgsl,
            &[],
            wgpu::PrimitiveTopology::TriangleList,
            None,
            false,
        );
        let lines = pipeline(
            "lines",
            &camera_only,
            &lines_wgsl,
            &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<LineVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &line_attrs,
            })],
            wgpu::PrimitiveTopology::LineList,
            None,
            true,
        );
        let (cv, ci) = cube();
        let cube_vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("cube vertices"),
            contents: bytemuck::cast_slice(&cv),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let cube_indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("cube indices"),
            contents: bytemuck::cast_slice(&ci),
            usage: wgpu::BufferUsages::INDEX,
        });
        let uniform = |label: &str, size: usize| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let camera_buffer = uniform("camera", std::mem::size_of::<CameraUniform>());
        let ground_buffer = uniform("ground", std::mem::size_of::<GroundUniform>());
        let group = |layout: &wgpu::BindGroupLayout, buffer: &wgpu::Buffer| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buffer.as_entire_binding(),
                }],
            })
        };
        let camera_group = group(&camera_layout, &camera_buffer);
        let ground_group = group(&ground_layout, &ground_buffer);
        let instance_capacity = 64;
        let line_capacity = 1024;
        Self {
            boxes,
            grid,
            lines,
            cube_vertices,
            cube_indices,
            cube_index_count: ci.len() as u32,
            camera_buffer,
            camera_group,
            ground_buffer,
            ground_group,
            instances: vertex_buffer(
                device,
                "instances",
                instance_capacity * std::mem::size_of::<Instance>(),
            ),
            instance_capacity,
            instance_count: 0,
            line_vertices: vertex_buffer(
                device,
                "lines",
                line_capacity * std::mem::size_of::<LineVertex>(),
            ),
            line_capacity,
            line_count: 0,
        }
    }

    /// Uploads `scene` as seen by `camera` into a target of `aspect` = width / height.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        camera: &CameraView,
        aspect: f32,
    ) {
        let eye = camera.eye;
        let view_proj = camera.view_projection(aspect);
        let light = Vec3::new(0.45, -0.35, 0.82).normalize();
        let cam = CameraUniform {
            view_proj: view_proj.to_cols_array_2d(),
            eye: [eye.x, eye.y, eye.z, 1.0],
            light_dir: [light.x, light.y, light.z, 0.0],
        };
        queue.write_buffer(&self.camera_buffer, 0, bytemuck::bytes_of(&cam));
        let ground = GroundUniform {
            placement: [
                scene.pelvis_m.x as f32,
                scene.pelvis_m.y as f32,
                scene.ground_z_m as f32,
                GROUND_HALF_M,
            ],
        };
        queue.write_buffer(&self.ground_buffer, 0, bytemuck::bytes_of(&ground));

        let instances = instances_of(scene);
        if instances.len() > self.instance_capacity {
            self.instance_capacity = instances.len().next_power_of_two();
            self.instances = vertex_buffer(
                device,
                "instances",
                self.instance_capacity * std::mem::size_of::<Instance>(),
            );
        }
        queue.write_buffer(&self.instances, 0, bytemuck::cast_slice(&instances));
        self.instance_count = instances.len() as u32;

        let lines = lines_of(scene);
        if lines.len() > self.line_capacity {
            self.line_capacity = lines.len().next_power_of_two();
            self.line_vertices = vertex_buffer(
                device,
                "lines",
                self.line_capacity * std::mem::size_of::<LineVertex>(),
            );
        }
        queue.write_buffer(&self.line_vertices, 0, bytemuck::cast_slice(&lines));
        self.line_count = lines.len() as u32;
    }

    /// Records the draw calls of the last [`SceneRenderer::prepare`] into `pass`.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_bind_group(0, &self.camera_group, &[]);
        // Ground first, then the boxes, then the lines (which do not write depth).
        pass.set_pipeline(&self.grid);
        pass.set_bind_group(1, &self.ground_group, &[]);
        pass.draw(0..6, 0..1);
        pass.set_pipeline(&self.boxes);
        pass.set_vertex_buffer(0, self.cube_vertices.slice(..));
        pass.set_vertex_buffer(1, self.instances.slice(..));
        pass.set_index_buffer(self.cube_indices.slice(..), wgpu::IndexFormat::Uint16);
        pass.draw_indexed(0..self.cube_index_count, 0, 0..self.instance_count);
        if self.line_count > 0 {
            pass.set_pipeline(&self.lines);
            pass.set_vertex_buffer(0, self.line_vertices.slice(..));
            pass.draw(0..self.line_count, 0..1);
        }
    }

    /// A whole frame into `view` (cleared to [`SKY`]) with depth target `depth`.
    pub fn render(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        view: &wgpu::TextureView,
        resolve: Option<&wgpu::TextureView>,
        depth: &wgpu::TextureView,
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: resolve,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(SKY),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        self.draw(&mut pass);
    }
}

fn vertex_buffer(device: &wgpu::Device, label: &str, size: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16) as u64,
        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Link boxes and marker cubes as instances (model matrix = rotation x half extents, centre).
fn instances_of(scene: &Scene) -> Vec<Instance> {
    let mut out = Vec::with_capacity(scene.links.len() + scene.markers.len());
    for b in &scene.links {
        let r = b.rotation;
        let h = b.half_extent_m;
        let col = |c: DVec3, s: f64| {
            let v = c * s;
            [v.x as f32, v.y as f32, v.z as f32, 0.0]
        };
        let c = v3(b.center_m);
        out.push(Instance {
            model: [
                col(r.x_axis, h.x),
                col(r.y_axis, h.y),
                col(r.z_axis, h.z),
                [c[0], c[1], c[2], 1.0],
            ],
            color: rgba(b.part.rgb()),
        });
    }
    for m in &scene.markers {
        let c = v3(m.position_m);
        let model =
            Mat4::from_translation(Vec3::from(c)) * Mat4::from_scale(Vec3::splat(MARKER_HALF_M));
        out.push(Instance {
            model: model.to_cols_array_2d(),
            color: rgba(m.kind.rgb()),
        });
    }
    out
}

/// Bones, soles, support polygon, force arrows and trails as a line list.
fn lines_of(scene: &Scene) -> Vec<LineVertex> {
    let mut out = Vec::new();
    let mut seg = |a: DVec3, b: DVec3, color: [f32; 4]| {
        out.push(LineVertex {
            position: v3(a),
            color,
        });
        out.push(LineVertex {
            position: v3(b),
            color,
        });
    };
    let black = [0.08, 0.08, 0.08, 1.0];
    for s in &scene.bones {
        seg(s.from_m, s.to_m, black);
    }
    let loop_of = |pts: &[DVec3], color: [f32; 4], seg: &mut dyn FnMut(DVec3, DVec3, [f32; 4])| {
        for i in 0..pts.len() {
            seg(pts[i], pts[(i + 1) % pts.len()], color);
        }
    };
    for f in &scene.footprints {
        loop_of(&f.outline_m, [0.25, 0.25, 0.25, 1.0], &mut seg);
    }
    loop_of(&scene.support_polygon_m, rgba(SUPPORT_RGB), &mut seg);
    for a in &scene.contact_forces {
        seg(a.origin_m, a.tip_m(), rgba(MarkerKind::Cop.rgb()));
    }
    for t in &scene.trails {
        for w in t.points_m.windows(2) {
            seg(w[0], w[1], rgba(t.kind.rgb()));
        }
    }
    out
}

/// A 2-D render target of `size` pixels (colour or depth, `samples` per pixel).
pub fn target_texture(
    device: &wgpu::Device,
    label: &str,
    size: [u32; 2],
    format: wgpu::TextureFormat,
    samples: u32,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: samples,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}
