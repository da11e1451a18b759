//! The wgpu scene renderer: draws a [`Scene`] into any texture view it is given (a window
//! surface, an egui paint callback or an offscreen texture), the shape of the wgpu examples'
//! `render(view, device, queue)`.

use crate::camera::CameraView;
use aaubot_core::DVec3;
use aaubot_core::scene::{MarkerKind, SUPPORT_RGB, Scene, ShapeKind};
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

/// Colour format of the frames the renderer draws into (offscreen and in the app's 3-D view) (sRGB-encoded 8-bit RGBA, what PNG files hold).
pub const FRAME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// Multisampling of those frames (lavapipe and llvmpipe both support 4).
pub const SAMPLES: u32 = 4;

/// Depth buffer format of every pass; the stencil lets each pixel of the planar shadow be
/// darkened once.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24PlusStencil8;

/// What the renderer draws of a scene: the "show ..." toggles of the app.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layers {
    /// The visual geometry (what the robot looks like).
    pub robot: bool,
    /// The inertia boxes of Table 5.4 (with the link vectors).
    pub inertia_boxes: bool,
    /// Every link's frame as red, green and blue axes.
    pub frames: bool,
    /// The robot's shadow on the ground.
    pub shadow: bool,
}

impl Default for Layers {
    fn default() -> Self {
        Self {
            robot: true,
            inertia_boxes: false,
            frames: false,
            shadow: true,
        }
    }
}

impl Layers {
    /// The layers named in a comma-separated `list` of `robot`, `inertia`, `frames`,
    /// `shadow` (the others off); an unknown word is an error naming it.
    pub fn parse(list: &str) -> Result<Layers, String> {
        let mut l = Layers {
            robot: false,
            inertia_boxes: false,
            frames: false,
            shadow: false,
        };
        for word in list.split(',').map(str::trim).filter(|w| !w.is_empty()) {
            match word {
                "robot" => l.robot = true,
                "inertia" => l.inertia_boxes = true,
                "frames" => l.frames = true,
                "shadow" => l.shadow = true,
                other => {
                    return Err(format!(
                        "{:?} is not one of robot, inertia, frames, shadow",
                        other.chars().take(40).collect::<String>()
                    ));
                }
            }
        }
        Ok(l)
    }

    /// The layers on, as [`Layers::parse`] reads them.
    pub fn names(&self) -> String {
        [
            (self.robot, "robot"),
            (self.inertia_boxes, "inertia"),
            (self.frames, "frames"),
            (self.shadow, "shadow"),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .map(|(_, n)| *n)
        .collect::<Vec<_>>()
        .join(",")
    }
}

/// Length of a drawn link-frame axis [m] (longer than the limbs are thick, so it shows).
const FRAME_AXIS_M: f64 = 0.15;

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

/// Segments around the sphere's and the cylinder's axis.
const ROUND_SEGMENTS: u16 = 16;
/// Rings of the sphere from pole to pole.
const SPHERE_RINGS: u16 = 8;

/// The unit sphere (radius 1), normals = positions; triangles counter-clockwise from outside.
fn sphere() -> (Vec<CubeVertex>, Vec<u16>) {
    let (n, m) = (ROUND_SEGMENTS, SPHERE_RINGS);
    let mut v = Vec::new();
    for i in 0..=m {
        let polar = std::f32::consts::PI * f32::from(i) / f32::from(m);
        for j in 0..=n {
            let az = std::f32::consts::TAU * f32::from(j) / f32::from(n);
            let p = [polar.sin() * az.cos(), polar.sin() * az.sin(), -polar.cos()];
            v.push(CubeVertex {
                position: p,
                normal: p,
            });
        }
    }
    let mut idx = Vec::new();
    for i in 0..m {
        for j in 0..n {
            let (a, b) = (i * (n + 1) + j, (i + 1) * (n + 1) + j);
            idx.extend_from_slice(&[a, a + 1, b + 1, a, b + 1, b]);
        }
    }
    let idx = outward(&v, idx);
    (v, idx)
}

/// The unit cylinder's side (radius 1, z from -1 to 1), radial normals; the capsule's end
/// spheres close it.
fn cylinder() -> (Vec<CubeVertex>, Vec<u16>) {
    let n = ROUND_SEGMENTS;
    let mut v = Vec::new();
    for j in 0..=n {
        let az = std::f32::consts::TAU * f32::from(j) / f32::from(n);
        let (c, s) = (az.cos(), az.sin());
        for z in [-1.0, 1.0] {
            v.push(CubeVertex {
                position: [c, s, z],
                normal: [c, s, 0.0],
            });
        }
    }
    let mut idx = Vec::new();
    for j in 0..n {
        let (a, b) = (2 * j, 2 * j + 2);
        idx.extend_from_slice(&[a, b, b + 1, a, b + 1, a + 1]);
    }
    let idx = outward(&v, idx);
    (v, idx)
}

/// `idx` with every triangle turned counter-clockwise seen from outside (its face normal along
/// its vertices' normals), so back-face culling keeps the outside.
fn outward(v: &[CubeVertex], mut idx: Vec<u16>) -> Vec<u16> {
    let at = |i: u16| Vec3::from(v[usize::from(i)].position);
    let normal = |i: u16| Vec3::from(v[usize::from(i)].normal);
    for t in idx.chunks_mut(3) {
        let face = (at(t[1]) - at(t[0])).cross(at(t[2]) - at(t[0]));
        if face.dot(normal(t[0]) + normal(t[1]) + normal(t[2])) < 0.0 {
            t.swap(1, 2);
        }
    }
    idx
}

/// Where one mesh lies in the shared index buffer (its indices are absolute: WebGL2 has no
/// base vertex).
#[derive(Clone, Copy, Debug)]
struct MeshRange {
    first_index: u32,
    index_count: u32,
}

/// Instance ranges (start, end) of each mesh, indexed by [`Mesh`].
type PerMesh = [(u32, u32); 3];

/// The meshes every instance draws with; the discriminant is the index into [`meshes`]'s
/// ranges and [`Batches`]'s lists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mesh {
    Cube,
    Sphere,
    Cylinder,
}

/// The three meshes in one vertex and one index list, in [`Mesh`] order.
fn meshes() -> (Vec<CubeVertex>, Vec<u16>, [MeshRange; 3]) {
    let (mut vertices, mut indices) = (Vec::new(), Vec::new());
    let ranges = [cube(), sphere(), cylinder()].map(|(v, i)| {
        let range = MeshRange {
            first_index: indices.len() as u32,
            index_count: i.len() as u32,
        };
        let base = vertices.len() as u16;
        vertices.extend(v);
        indices.extend(i.into_iter().map(|k| k + base));
        range
    });
    (vertices, indices, ranges)
}

/// GPU resources for drawing scenes; create once per device and colour format.
pub struct SceneRenderer {
    boxes: wgpu::RenderPipeline,
    shadow: wgpu::RenderPipeline,
    grid: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    mesh_vertices: wgpu::Buffer,
    mesh_indices: wgpu::Buffer,
    mesh_ranges: [MeshRange; 3],
    /// Instances of each mesh in the instance buffer.
    instance_ranges: PerMesh,
    /// Instances that cast a shadow: the robot's shapes, not the markers.
    shadow_ranges: PerMesh,
    layers: Layers,
    camera_buffer: wgpu::Buffer,
    camera_group: wgpu::BindGroup,
    ground_buffer: wgpu::Buffer,
    ground_group: wgpu::BindGroup,
    instances: wgpu::Buffer,
    instance_capacity: usize,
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

/// How a pipeline uses the depth-stencil target.
#[derive(Clone, Copy, PartialEq, Eq)]
enum DepthUse {
    /// Tests and writes depth (the ground and the shapes).
    Solid,
    /// Tests depth only (lines drawn over what they lie on).
    Overlay,
    /// Tests depth, writes none, and darkens a pixel only once (stencil 0 -> 1).
    Shadow,
}

fn depth_state(use_: DepthUse) -> wgpu::DepthStencilState {
    let once = wgpu::StencilFaceState {
        compare: wgpu::CompareFunction::Equal,
        fail_op: wgpu::StencilOperation::Keep,
        depth_fail_op: wgpu::StencilOperation::Keep,
        pass_op: wgpu::StencilOperation::IncrementClamp,
    };
    wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(use_ == DepthUse::Solid),
        depth_compare: Some(wgpu::CompareFunction::LessEqual),
        stencil: if use_ == DepthUse::Shadow {
            wgpu::StencilState {
                front: once,
                back: once,
                read_mask: 0xff,
                write_mask: 0xff,
            }
        } else {
            Default::default()
        },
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
        let shadow_wgsl = module("shadow.wgsl", include_str!("../../shaders/shadow.wgsl"));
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
                        depth: DepthUse| {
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
                depth_stencil: Some(depth_state(depth)),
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
        let mesh_buffers = [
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
        ];
        let boxes = pipeline(
            "boxes",
            &camera_only,
            &scene_wgsl,
            &mesh_buffers,
            wgpu::PrimitiveTopology::TriangleList,
            Some(wgpu::Face::Back),
            DepthUse::Solid,
        );
        let shadow = pipeline(
            "shadow",
            &camera_ground,
            &shadow_wgsl,
            &mesh_buffers,
            wgpu::PrimitiveTopology::TriangleList,
            None,
            DepthUse::Shadow,
        );
        let grid = pipeline(
            "grid",
            &camera_ground,
            &grid_wgsl,
            &[],
            wgpu::PrimitiveTopology::TriangleList,
            None,
            DepthUse::Solid,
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
            DepthUse::Overlay,
        );
        let (mv, mi, mesh_ranges) = meshes();
        let mesh_vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh vertices"),
            contents: bytemuck::cast_slice(&mv),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let mesh_indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh indices"),
            contents: bytemuck::cast_slice(&mi),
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
            shadow,
            grid,
            lines,
            mesh_vertices,
            mesh_indices,
            mesh_ranges,
            instance_ranges: [(0, 0); 3],
            shadow_ranges: [(0, 0); 3],
            layers: Layers::default(),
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
            line_vertices: vertex_buffer(
                device,
                "lines",
                line_capacity * std::mem::size_of::<LineVertex>(),
            ),
            line_capacity,
            line_count: 0,
        }
    }

    /// What the next [`SceneRenderer::prepare`] draws.
    pub fn set_layers(&mut self, layers: Layers) {
        self.layers = layers;
    }

    /// The layers drawn.
    pub fn layers(&self) -> Layers {
        self.layers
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

        let batches = Batches::of(scene, self.layers);
        let (instances, ranges, shadow_ranges) = batches.flatten();
        self.instance_ranges = ranges;
        self.shadow_ranges = shadow_ranges;
        if instances.len() > self.instance_capacity {
            self.instance_capacity = instances.len().next_power_of_two();
            self.instances = vertex_buffer(
                device,
                "instances",
                self.instance_capacity * std::mem::size_of::<Instance>(),
            );
        }
        queue.write_buffer(&self.instances, 0, bytemuck::cast_slice(&instances));

        let lines = lines_of(scene, self.layers);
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
        // Ground first, then the shadows on it, then the shapes, then the lines (which do not
        // write depth).
        pass.set_pipeline(&self.grid);
        pass.set_bind_group(1, &self.ground_group, &[]);
        pass.draw(0..6, 0..1);
        pass.set_vertex_buffer(0, self.mesh_vertices.slice(..));
        pass.set_index_buffer(self.mesh_indices.slice(..), wgpu::IndexFormat::Uint16);
        if self.layers.shadow {
            pass.set_pipeline(&self.shadow);
            pass.set_stencil_reference(0);
            self.draw_meshes(pass, &self.shadow_ranges);
        }
        pass.set_pipeline(&self.boxes);
        self.draw_meshes(pass, &self.instance_ranges);
        if self.line_count > 0 {
            pass.set_pipeline(&self.lines);
            pass.set_vertex_buffer(0, self.line_vertices.slice(..));
            pass.draw(0..self.line_count, 0..1);
        }
    }

    /// One instanced draw per mesh over its instances in `ranges`. The instances are bound
    /// from their first one and drawn from instance 0 (WebGL2 has no first-instance offset).
    fn draw_meshes(&self, pass: &mut wgpu::RenderPass<'_>, ranges: &PerMesh) {
        let stride = std::mem::size_of::<Instance>() as u64;
        for (mesh, &(start, end)) in self.mesh_ranges.iter().zip(ranges) {
            if end > start {
                let bytes = u64::from(start) * stride..u64::from(end) * stride;
                pass.set_vertex_buffer(1, self.instances.slice(bytes));
                let first = mesh.first_index;
                pass.draw_indexed(first..first + mesh.index_count, 0, 0..end - start);
            }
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
                stencil_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0),
                    store: wgpu::StoreOp::Discard,
                }),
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

/// The model matrix of a unit mesh turned by `rotation`, scaled by `half` along its own axes
/// and moved to `center`.
fn placed(rotation: aaubot_core::DMat3, half: DVec3, center: DVec3) -> [[f32; 4]; 4] {
    let col = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32, 0.0];
    let c = v3(center);
    [
        col(rotation.x_axis * half.x),
        col(rotation.y_axis * half.y),
        col(rotation.z_axis * half.z),
        [c[0], c[1], c[2], 1.0],
    ]
}

/// The instances of a scene sorted by mesh; `casting` of them cast shadows (they come first
/// in each mesh's list).
#[derive(Default)]
struct Batches {
    lists: [Vec<Instance>; 3],
    casting: [usize; 3],
}

impl Batches {
    fn push(&mut self, mesh: Mesh, model: [[f32; 4]; 4], rgb: [f32; 3]) {
        self.lists[mesh as usize].push(Instance {
            model,
            color: rgba(rgb),
        });
    }

    /// From here on, what is pushed casts no shadow.
    fn end_casting(&mut self) {
        self.casting = [0, 1, 2].map(|i| self.lists[i].len());
    }

    fn sphere(&mut self, center: DVec3, radii: DVec3, rotation: aaubot_core::DMat3, rgb: [f32; 3]) {
        self.push(Mesh::Sphere, placed(rotation, radii, center), rgb);
    }

    /// A capsule: the cylinder between the ends and a sphere on each.
    fn capsule(&mut self, a: DVec3, b: DVec3, r: f64, rgb: [f32; 3]) {
        let round = aaubot_core::DMat3::IDENTITY;
        self.sphere(a, DVec3::splat(r), round, rgb);
        self.sphere(b, DVec3::splat(r), round, rgb);
        let axis = b - a;
        let half = 0.5 * axis.length();
        if half > 1e-9 {
            let z = axis / (2.0 * half);
            let (x, y) = z.any_orthonormal_pair();
            let frame = aaubot_core::DMat3::from_cols(x, y, z);
            self.push(
                Mesh::Cylinder,
                placed(frame, DVec3::new(r, r, half), 0.5 * (a + b)),
                rgb,
            );
        }
    }

    /// The visual shapes and inertia boxes of `layers` (casting shadows), then the markers.
    fn of(scene: &Scene, layers: Layers) -> Batches {
        let mut b = Batches::default();
        if layers.robot {
            for s in &scene.visuals {
                let rgb = s.part.rgb();
                match s.kind {
                    ShapeKind::Capsule { a_m, b_m, radius_m } => b.capsule(a_m, b_m, radius_m, rgb),
                    ShapeKind::Ellipsoid {
                        center_m,
                        rotation,
                        radii_m,
                    } => b.sphere(center_m, radii_m, rotation, rgb),
                    ShapeKind::Slab {
                        center_m,
                        rotation,
                        half_extent_m: h,
                    } => b.push(Mesh::Cube, placed(rotation, h, center_m), rgb),
                }
            }
        }
        if layers.inertia_boxes {
            for l in &scene.links {
                let model = placed(l.rotation, l.half_extent_m, l.center_m);
                b.push(Mesh::Cube, model, l.part.rgb());
            }
        }
        b.end_casting();
        for m in &scene.markers {
            let model = Mat4::from_translation(Vec3::from(v3(m.position_m)))
                * Mat4::from_scale(Vec3::splat(MARKER_HALF_M));
            b.push(Mesh::Cube, model.to_cols_array_2d(), m.kind.rgb());
        }
        b
    }

    /// One instance list, each mesh's range in it, and the shadow casters' ranges.
    fn flatten(self) -> (Vec<Instance>, PerMesh, PerMesh) {
        let mut all = Vec::new();
        let mut ranges = [(0, 0); 3];
        let mut casting = [(0, 0); 3];
        for (i, list) in self.lists.into_iter().enumerate() {
            let start = all.len() as u32;
            all.extend(list);
            ranges[i] = (start, all.len() as u32);
            casting[i] = (start, start + self.casting[i] as u32);
        }
        (all, ranges, casting)
    }
}

/// Bones (with the inertia boxes or without the robot), link frames (when asked), soles,
/// support polygon, force arrows and trails as a line list.
fn lines_of(scene: &Scene, layers: Layers) -> Vec<LineVertex> {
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
    if layers.inertia_boxes || !layers.robot {
        for s in &scene.bones {
            seg(s.from_m, s.to_m, black);
        }
    }
    if layers.frames {
        let axis_rgb = [
            [0.9, 0.1, 0.1, 1.0],
            [0.1, 0.75, 0.1, 1.0],
            [0.1, 0.2, 0.95, 1.0],
        ];
        for f in &scene.frames {
            let r = f.rotation;
            for (axis, rgb) in [r.x_axis, r.y_axis, r.z_axis].into_iter().zip(axis_rgb) {
                seg(f.origin_m, f.origin_m + axis * FRAME_AXIS_M, rgb);
            }
        }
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
