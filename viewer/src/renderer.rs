//! The wgpu scene renderer: draws a [`Scene`] into any texture view it is given (a window
//! surface, an egui paint callback or an offscreen texture), the shape of the wgpu examples'
//! `render(view, device, queue)`.

use crate::camera::CameraView;
pub use crate::draw_list::Layers;
use crate::draw_list::{
    CameraUniform, CubeVertex, DrawList, GroundUniform, Instance, LineVertex, MeshRange, PerMesh,
    Roundness, SKY_RGBA, meshes,
};
use aaubot_core::scene::Scene;
use wgpu::util::DeviceExt;

/// Colour format of the frames the renderer draws into (offscreen and in the app's 3-D view) (sRGB-encoded 8-bit RGBA, what PNG files hold).
pub const FRAME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// Multisampling of those frames (lavapipe and llvmpipe both support 4).
pub const SAMPLES: u32 = 4;

/// Depth buffer format of every pass; the stencil lets each pixel of the planar shadow be
/// darkened once.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24PlusStencil8;

/// Background colour (a light sky), linear RGB ([`SKY_RGBA`]).
pub const SKY: wgpu::Color = wgpu::Color {
    r: SKY_RGBA[0],
    g: SKY_RGBA[1],
    b: SKY_RGBA[2],
    a: SKY_RGBA[3],
};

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
    /// Whether the last prepared frame draws its shadows.
    draw_shadows: bool,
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
    /// [`DEPTH_FORMAT`] depth attachment and `sample_count` samples; at one sample the round
    /// meshes are the coarser ones of a software rasteriser's fast drawing).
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
        // One sample is the fast drawing of a software rasteriser (`Viewport3d::with_samples`):
        // coarser round meshes there too, as the WebGL2 renderer's.
        let round = if sample_count > 1 {
            Roundness::FULL
        } else {
            Roundness::COARSE
        };
        let (mv, mi, mesh_ranges) = meshes(round);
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
            draw_shadows: false,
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
        let frame = DrawList::of(scene, camera, aspect, self.layers);
        queue.write_buffer(&self.camera_buffer, 0, bytemuck::bytes_of(&frame.camera));
        queue.write_buffer(&self.ground_buffer, 0, bytemuck::bytes_of(&frame.ground));
        let instances = frame.instances;
        self.instance_ranges = frame.ranges;
        self.shadow_ranges = frame.shadow_ranges;
        self.draw_shadows = frame.shadow;
        if instances.len() > self.instance_capacity {
            self.instance_capacity = instances.len().next_power_of_two();
            self.instances = vertex_buffer(
                device,
                "instances",
                self.instance_capacity * std::mem::size_of::<Instance>(),
            );
        }
        queue.write_buffer(&self.instances, 0, bytemuck::cast_slice(&instances));

        let lines = frame.lines;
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
        if self.draw_shadows {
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
