//! The WebGL2 scene renderer (glow): the page's WebGL2 build draws the 3-D view with it, inside
//! egui_glow's pass, instead of through wgpu's WebGL2 path (naga at run time, wgpu-core,
//! wgpu-hal: 2.4 MB of the page's wasm, docs/web.md). It draws the same [`DrawList`] as the wgpu
//! renderer ([`crate::renderer`]) in the same order, with the same shaders: `build.rs` translates
//! `shaders/*.wgsl` to GLSL ES 3.00 with naga when the viewer is built.
//!
//! A frame: the scene into an offscreen target of its own (linear colour, [`PICTURE_FORMAT`],
//! with depth and stencil; 4x multisampled on a GPU, resolved into a texture), then that texture
//! drawn over the view's rectangle of egui's framebuffer, encoded to sRGB (the canvas is a plain
//! RGBA8 surface) and turned upright (the translated shaders flip y, as wgpu's GL backend does).

use crate::draw_list::{
    CameraUniform, CubeVertex, DrawList, GroundUniform, Instance, LineVertex, MeshRange, PerMesh,
    Roundness, SKY_RGBA, meshes,
};
use glow::HasContext;

/// The translated shaders (build.rs).
mod glsl {
    macro_rules! out {
        ($f:literal) => {
            include_str!(concat!(env!("OUT_DIR"), "/", $f))
        };
    }
    pub const SCENE: [&str; 2] = [out!("scene.vs.glsl"), out!("scene.fs.glsl")];
    pub const SHADOW: [&str; 2] = [out!("shadow.vs.glsl"), out!("shadow.fs.glsl")];
    pub const GRID: [&str; 2] = [out!("grid.vs.glsl"), out!("grid.fs.glsl")];
    pub const LINES: [&str; 2] = [out!("lines.vs.glsl"), out!("lines.fs.glsl")];
}

/// Draws the offscreen picture over the view: one triangle covering the viewport, the picture
/// flipped upright and encoded from linear to sRGB (the picture holds linear values).
const PRESENT_VS: &str = "#version 300 es
precision highp float;
out vec2 uv;
void main() {
    vec2 ndc = vec2(float((gl_VertexID & 1) * 4 - 1), float((gl_VertexID & 2) * 2 - 1));
    uv = vec2(0.5 * (ndc.x + 1.0), 0.5 * (1.0 - ndc.y));
    gl_Position = vec4(ndc, 0.0, 1.0);
}
";
const PRESENT_FS: &str = "#version 300 es
precision highp float;
uniform sampler2D picture;
in vec2 uv;
out vec4 color;
void main() {
    vec3 c = clamp(texture(picture, uv).rgb, 0.0, 1.0);
    vec3 srgb = mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
    color = vec4(srgb, 1.0);
}
";

/// The offscreen picture's colour format: linear, 10 bits a channel. Not `SRGB8_ALPHA8` (which
/// the wgpu renderer's `Rgba8UnormSrgb` is): SwiftShader encodes and decodes sRGB in software at
/// every blend, write and texel fetch, and the page drew 17.4-20.5 frames/s with it against
/// 21.3-23.5 with this (docs/web.md, "Fast"); 10 linear bits resolve the darks about as finely
/// as 8 sRGB bits (8 linear bits would band them: a step of 1/255 near black is 6 sRGB levels).
/// Blending uses the source's alpha only and the present pass reads colour only, so nothing
/// reads the picture's 2 bits of alpha.
const PICTURE_FORMAT: u32 = glow::RGB10_A2;

/// Uniform block binding points: the camera (group 0 in the WGSL) and the ground (group 1).
const CAMERA_BINDING: u32 = 0;
const GROUND_BINDING: u32 = 1;

/// Samples per pixel on a GPU (the wgpu renderer's [`crate::renderer::SAMPLES`] too).
const GPU_SAMPLES: i32 = 4;

/// The offscreen target of one size.
struct Target {
    size: [u32; 2],
    /// Where the scene is drawn: the picture's own framebuffer at one sample, else the
    /// multisampled one.
    draw: glow::Framebuffer,
    /// The single-sampled framebuffer around `picture`, when `draw` is multisampled.
    resolve: Option<glow::Framebuffer>,
    picture: glow::Texture,
    renderbuffers: Vec<glow::Renderbuffer>,
}

/// GL objects for drawing scenes; made once per context.
pub struct GlSceneRenderer {
    boxes: glow::Program,
    shadow: glow::Program,
    grid: glow::Program,
    lines: glow::Program,
    present: glow::Program,
    /// Mesh vertices (attributes 0-1) and instances (2-6).
    mesh_vao: glow::VertexArray,
    mesh_buffer: glow::Buffer,
    index_buffer: glow::Buffer,
    instance_buffer: glow::Buffer,
    line_vao: glow::VertexArray,
    line_buffer: glow::Buffer,
    /// No attributes: the grid and the present pass make their vertices from gl_VertexID.
    empty_vao: glow::VertexArray,
    camera_ubo: glow::Buffer,
    ground_ubo: glow::Buffer,
    mesh_ranges: [MeshRange; 3],
    samples: i32,
    /// Drawing fast (one sample, coarse meshes).
    fast: bool,
    target: Option<Target>,
}

/// What a link or compile step said when it failed, naming the shader.
fn program(gl: &glow::Context, name: &str, [vs, fs]: [&str; 2]) -> Result<glow::Program, String> {
    unsafe {
        let program = gl.create_program()?;
        let mut shaders = Vec::new();
        for (kind, src) in [(glow::VERTEX_SHADER, vs), (glow::FRAGMENT_SHADER, fs)] {
            let shader = gl.create_shader(kind)?;
            gl.shader_source(shader, src);
            gl.compile_shader(shader);
            if !gl.get_shader_compile_status(shader) {
                return Err(format!("{name}: {}", gl.get_shader_info_log(shader)));
            }
            gl.attach_shader(program, shader);
            shaders.push(shader);
        }
        gl.link_program(program);
        if !gl.get_program_link_status(program) {
            return Err(format!("{name}: {}", gl.get_program_info_log(program)));
        }
        for s in shaders {
            gl.detach_shader(program, s);
            gl.delete_shader(s);
        }
        // naga names each stage's uniform block after the struct, its group and the stage.
        for (block, binding) in [("Camera", CAMERA_BINDING), ("Ground", GROUND_BINDING)] {
            for stage in ["Vertex", "Fragment"] {
                let block_name = format!("{block}_block_{binding}{stage}");
                if let Some(index) = gl.get_uniform_block_index(program, &block_name) {
                    gl.uniform_block_binding(program, index, binding);
                }
            }
        }
        Ok(program)
    }
}

fn f32_attribute(gl: &glow::Context, index: u32, size: i32, stride: usize, offset: usize) {
    unsafe {
        gl.enable_vertex_attrib_array(index);
        gl.vertex_attrib_pointer_f32(
            index,
            size,
            glow::FLOAT,
            false,
            stride as i32,
            offset as i32,
        );
    }
}

/// Whether the GL context draws in software (SwiftShader, llvmpipe, ...): one sample at half
/// resolution there, as the wgpu path does ([`crate::eframe_app::is_software`]).
pub fn is_software_gl(gl: &glow::Context) -> bool {
    crate::draw_list::is_software_name(&renderer_name(gl))
}

/// The GL renderer's name, and the browser's unmasked one where it tells it
/// (WEBGL_debug_renderer_info).
pub fn renderer_name(gl: &glow::Context) -> String {
    /// `UNMASKED_RENDERER_WEBGL`.
    const UNMASKED_RENDERER: u32 = 0x9246;
    // SAFETY (this module's every block): string queries and calls on the live context eframe
    // hands out, with objects this renderer made on it.
    let mut name = unsafe { gl.get_parameter_string(glow::RENDERER) };
    if gl
        .supported_extensions()
        .contains("WEBGL_debug_renderer_info")
    {
        let unmasked = unsafe { gl.get_parameter_string(UNMASKED_RENDERER) };
        if !unmasked.is_empty() && unmasked != name {
            name = format!("{name}; {unmasked}");
        }
    }
    name
}

impl GlSceneRenderer {
    /// Programs and buffers on `gl`; `fast` draws one sample per pixel and coarser round
    /// meshes (a software rasteriser), else four samples and the wgpu renderer's meshes.
    pub fn new(gl: &glow::Context, fast: bool) -> Result<Self, String> {
        unsafe {
            let boxes = program(gl, "scene", glsl::SCENE)?;
            let shadow = program(gl, "shadow", glsl::SHADOW)?;
            let grid = program(gl, "grid", glsl::GRID)?;
            let lines = program(gl, "lines", glsl::LINES)?;
            let present = program(gl, "present", [PRESENT_VS, PRESENT_FS])?;

            let mesh_vao = gl.create_vertex_array()?;
            gl.bind_vertex_array(Some(mesh_vao));
            let mesh_buffer = gl.create_buffer()?;
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(mesh_buffer));
            let stride = std::mem::size_of::<CubeVertex>();
            f32_attribute(gl, 0, 3, stride, 0);
            f32_attribute(gl, 1, 3, stride, 12);
            let index_buffer = gl.create_buffer()?;
            gl.bind_buffer(glow::ELEMENT_ARRAY_BUFFER, Some(index_buffer));
            let instance_buffer = gl.create_buffer()?;
            for a in 2..7 {
                gl.enable_vertex_attrib_array(a);
                gl.vertex_attrib_divisor(a, 1);
            }
            gl.bind_vertex_array(None);

            let line_vao = gl.create_vertex_array()?;
            gl.bind_vertex_array(Some(line_vao));
            let line_buffer = gl.create_buffer()?;
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(line_buffer));
            let stride = std::mem::size_of::<LineVertex>();
            f32_attribute(gl, 0, 3, stride, 0);
            f32_attribute(gl, 1, 4, stride, 12);
            gl.bind_vertex_array(None);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);

            let empty_vao = gl.create_vertex_array()?;
            let ubo = |size: usize| -> Result<glow::Buffer, String> {
                let b = gl.create_buffer()?;
                gl.bind_buffer(glow::UNIFORM_BUFFER, Some(b));
                gl.buffer_data_size(glow::UNIFORM_BUFFER, size as i32, glow::DYNAMIC_DRAW);
                Ok(b)
            };
            let camera_ubo = ubo(std::mem::size_of::<CameraUniform>())?;
            let ground_ubo = ubo(std::mem::size_of::<GroundUniform>())?;
            gl.bind_buffer(glow::UNIFORM_BUFFER, None);
            let mut renderer = Self {
                boxes,
                shadow,
                grid,
                lines,
                present,
                mesh_vao,
                mesh_buffer,
                index_buffer,
                instance_buffer,
                line_vao,
                line_buffer,
                empty_vao,
                camera_ubo,
                ground_ubo,
                mesh_ranges: [MeshRange {
                    first_index: 0,
                    index_count: 0,
                }; 3],
                samples: 0,
                fast: !fast,
                target: None,
            };
            renderer.set_fast(gl, fast);
            Ok(renderer)
        }
    }

    /// Switches between the fast drawing (one sample, coarse meshes) and the full one: new mesh
    /// data and a new target at the next paint. Nothing happens when it is already so.
    pub fn set_fast(&mut self, gl: &glow::Context, fast: bool) {
        if fast == self.fast {
            return;
        }
        let round = if fast {
            Roundness::COARSE
        } else {
            Roundness::FULL
        };
        let (vertices, indices, ranges) = meshes(round);
        unsafe {
            gl.bind_vertex_array(None);
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.mesh_buffer));
            gl.buffer_data_u8_slice(
                glow::ARRAY_BUFFER,
                bytemuck::cast_slice(&vertices),
                glow::STATIC_DRAW,
            );
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
            // The element buffer is the VAO's: bind it there.
            gl.bind_vertex_array(Some(self.mesh_vao));
            gl.bind_buffer(glow::ELEMENT_ARRAY_BUFFER, Some(self.index_buffer));
            gl.buffer_data_u8_slice(
                glow::ELEMENT_ARRAY_BUFFER,
                bytemuck::cast_slice(&indices),
                glow::STATIC_DRAW,
            );
            gl.bind_vertex_array(None);
        }
        self.mesh_ranges = ranges;
        self.samples = if fast { 1 } else { GPU_SAMPLES };
        self.fast = fast;
        self.drop_target(gl);
    }

    fn drop_target(&mut self, gl: &glow::Context) {
        if let Some(old) = self.target.take() {
            unsafe {
                gl.delete_framebuffer(old.draw);
                if let Some(f) = old.resolve {
                    gl.delete_framebuffer(f);
                }
                gl.delete_texture(old.picture);
                for r in old.renderbuffers {
                    gl.delete_renderbuffer(r);
                }
            }
        }
    }

    /// The offscreen target of `size`, made anew when the size changed.
    fn target(&mut self, gl: &glow::Context, size: [u32; 2]) -> Result<&Target, String> {
        if self.target.as_ref().is_some_and(|t| t.size != size) {
            self.drop_target(gl);
        }
        if self.target.is_none() {
            self.target = Some(unsafe { Self::make_target(gl, size, self.samples)? });
        }
        Ok(self.target.as_ref().expect("made above"))
    }

    unsafe fn make_target(
        gl: &glow::Context,
        size: [u32; 2],
        samples: i32,
    ) -> Result<Target, String> {
        let (w, h) = (size[0] as i32, size[1] as i32);
        unsafe {
            let picture = gl.create_texture()?;
            gl.bind_texture(glow::TEXTURE_2D, Some(picture));
            gl.tex_storage_2d(glow::TEXTURE_2D, 1, PICTURE_FORMAT, w, h);
            for (p, v) in [
                (glow::TEXTURE_MIN_FILTER, glow::LINEAR),
                (glow::TEXTURE_MAG_FILTER, glow::LINEAR),
                (glow::TEXTURE_WRAP_S, glow::CLAMP_TO_EDGE),
                (glow::TEXTURE_WRAP_T, glow::CLAMP_TO_EDGE),
            ] {
                gl.tex_parameter_i32(glow::TEXTURE_2D, p, v as i32);
            }
            gl.bind_texture(glow::TEXTURE_2D, None);
            let picture_fbo = gl.create_framebuffer()?;
            gl.bind_framebuffer(glow::FRAMEBUFFER, Some(picture_fbo));
            gl.framebuffer_texture_2d(
                glow::FRAMEBUFFER,
                glow::COLOR_ATTACHMENT0,
                glow::TEXTURE_2D,
                Some(picture),
                0,
            );
            let renderbuffer = |format: u32| -> Result<glow::Renderbuffer, String> {
                let r = gl.create_renderbuffer()?;
                gl.bind_renderbuffer(glow::RENDERBUFFER, Some(r));
                if samples > 1 {
                    gl.renderbuffer_storage_multisample(glow::RENDERBUFFER, samples, format, w, h);
                } else {
                    gl.renderbuffer_storage(glow::RENDERBUFFER, format, w, h);
                }
                Ok(r)
            };
            let mut renderbuffers = Vec::new();
            let (draw, resolve) = if samples > 1 {
                let fbo = gl.create_framebuffer()?;
                gl.bind_framebuffer(glow::FRAMEBUFFER, Some(fbo));
                let color = renderbuffer(PICTURE_FORMAT)?;
                gl.framebuffer_renderbuffer(
                    glow::FRAMEBUFFER,
                    glow::COLOR_ATTACHMENT0,
                    glow::RENDERBUFFER,
                    Some(color),
                );
                renderbuffers.push(color);
                (fbo, Some(picture_fbo))
            } else {
                (picture_fbo, None)
            };
            let depth = renderbuffer(glow::DEPTH24_STENCIL8)?;
            gl.framebuffer_renderbuffer(
                glow::FRAMEBUFFER,
                glow::DEPTH_STENCIL_ATTACHMENT,
                glow::RENDERBUFFER,
                Some(depth),
            );
            renderbuffers.push(depth);
            gl.bind_renderbuffer(glow::RENDERBUFFER, None);
            let status = gl.check_framebuffer_status(glow::FRAMEBUFFER);
            if status != glow::FRAMEBUFFER_COMPLETE {
                return Err(format!(
                    "the 3-D view's framebuffer is incomplete (0x{status:x})"
                ));
            }
            Ok(Target {
                size,
                draw,
                resolve,
                picture,
                renderbuffers,
            })
        }
    }

    /// Draws `frame` into the offscreen target of `size` pixels, then that picture over
    /// `viewport` (x, y from the bottom, width, height [px]: the view's rectangle of `out`,
    /// egui's framebuffer, as the callback is given it). Leaves the state egui_glow restores
    /// after a callback, and turns off what it does not.
    pub fn paint(
        &mut self,
        gl: &glow::Context,
        frame: &DrawList,
        size: [u32; 2],
        out: Option<glow::Framebuffer>,
        viewport: [i32; 4],
    ) -> Result<(), String> {
        let size = size.map(|s| s.max(1));
        let target = self.target(gl, size)?;
        let (draw, resolve, picture) = (target.draw, target.resolve, target.picture);
        unsafe {
            gl.bind_framebuffer(glow::FRAMEBUFFER, Some(draw));
            gl.viewport(0, 0, size[0] as i32, size[1] as i32);
            gl.disable(glow::SCISSOR_TEST);
            gl.color_mask(true, true, true, true);
            gl.depth_mask(true);
            gl.stencil_mask(0xff);
            let sky = SKY_RGBA.map(|c| c as f32);
            gl.clear_color(sky[0], sky[1], sky[2], sky[3]);
            gl.clear_depth_f32(1.0);
            gl.clear_stencil(0);
            gl.clear(glow::COLOR_BUFFER_BIT | glow::DEPTH_BUFFER_BIT | glow::STENCIL_BUFFER_BIT);
            self.draw_scene(gl, frame);
            if let Some(resolve) = resolve {
                let (w, h) = (size[0] as i32, size[1] as i32);
                gl.bind_framebuffer(glow::READ_FRAMEBUFFER, Some(draw));
                gl.bind_framebuffer(glow::DRAW_FRAMEBUFFER, Some(resolve));
                gl.blit_framebuffer(
                    0,
                    0,
                    w,
                    h,
                    0,
                    0,
                    w,
                    h,
                    glow::COLOR_BUFFER_BIT,
                    glow::NEAREST,
                );
            }
            // The picture over the view.
            gl.bind_framebuffer(glow::FRAMEBUFFER, out);
            gl.viewport(viewport[0], viewport[1], viewport[2], viewport[3]);
            gl.enable(glow::SCISSOR_TEST);
            gl.disable(glow::DEPTH_TEST);
            gl.disable(glow::STENCIL_TEST);
            gl.disable(glow::CULL_FACE);
            gl.disable(glow::BLEND);
            gl.depth_mask(true);
            // The program's `picture` sampler reads unit 0 (a sampler uniform's default).
            gl.use_program(Some(self.present));
            gl.active_texture(glow::TEXTURE0);
            gl.bind_texture(glow::TEXTURE_2D, Some(picture));
            gl.bind_vertex_array(Some(self.empty_vao));
            gl.draw_arrays(glow::TRIANGLES, 0, 3);
            gl.bind_texture(glow::TEXTURE_2D, None);
            gl.bind_vertex_array(None);
        }
        Ok(())
    }

    /// The frame's draw calls in the wgpu renderer's order: the ground, the shadows on it, the
    /// shapes, the lines (which test depth but do not write it).
    unsafe fn draw_scene(&self, gl: &glow::Context, frame: &DrawList) {
        unsafe {
            gl.bind_buffer(glow::UNIFORM_BUFFER, Some(self.camera_ubo));
            gl.buffer_sub_data_u8_slice(glow::UNIFORM_BUFFER, 0, bytemuck::bytes_of(&frame.camera));
            gl.bind_buffer(glow::UNIFORM_BUFFER, Some(self.ground_ubo));
            gl.buffer_sub_data_u8_slice(glow::UNIFORM_BUFFER, 0, bytemuck::bytes_of(&frame.ground));
            gl.bind_buffer(glow::UNIFORM_BUFFER, None);
            gl.bind_buffer_base(glow::UNIFORM_BUFFER, CAMERA_BINDING, Some(self.camera_ubo));
            gl.bind_buffer_base(glow::UNIFORM_BUFFER, GROUND_BINDING, Some(self.ground_ubo));

            // wgpu's ALPHA_BLENDING; depth LessEqual; the y flip of the translated shaders
            // turns the meshes' counter-clockwise outsides clockwise on screen.
            gl.enable(glow::BLEND);
            gl.blend_equation(glow::FUNC_ADD);
            gl.blend_func_separate(
                glow::SRC_ALPHA,
                glow::ONE_MINUS_SRC_ALPHA,
                glow::ONE,
                glow::ONE_MINUS_SRC_ALPHA,
            );
            gl.enable(glow::DEPTH_TEST);
            gl.depth_func(glow::LEQUAL);
            gl.front_face(glow::CW);
            gl.disable(glow::CULL_FACE);
            gl.disable(glow::STENCIL_TEST);

            gl.use_program(Some(self.grid));
            gl.bind_vertex_array(Some(self.empty_vao));
            gl.draw_arrays(glow::TRIANGLES, 0, 6);

            gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.instance_buffer));
            gl.buffer_data_u8_slice(
                glow::ARRAY_BUFFER,
                bytemuck::cast_slice(&frame.instances),
                glow::STREAM_DRAW,
            );
            gl.bind_vertex_array(Some(self.mesh_vao));
            if frame.shadow {
                // Each pixel darkened once: stencil 0 -> 1, no depth writes. Flattened onto the
                // ground, a closed mesh's faces towards the light and those away from it each
                // cover its shadow once (a capsule's open cylinder is closed by its spheres), so
                // one of the two sets is culled: half the triangles, the same pixels.
                gl.use_program(Some(self.shadow));
                gl.enable(glow::STENCIL_TEST);
                gl.stencil_func(glow::EQUAL, 0, 0xff);
                gl.stencil_op(glow::KEEP, glow::KEEP, glow::INCR);
                gl.depth_mask(false);
                gl.enable(glow::CULL_FACE);
                gl.cull_face(glow::BACK);
                self.draw_meshes(gl, &frame.shadow_ranges);
                gl.disable(glow::CULL_FACE);
                gl.disable(glow::STENCIL_TEST);
                gl.depth_mask(true);
            }
            gl.use_program(Some(self.boxes));
            gl.enable(glow::CULL_FACE);
            gl.cull_face(glow::BACK);
            self.draw_meshes(gl, &frame.ranges);
            gl.disable(glow::CULL_FACE);

            if !frame.lines.is_empty() {
                gl.use_program(Some(self.lines));
                gl.bind_vertex_array(Some(self.line_vao));
                gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.line_buffer));
                gl.buffer_data_u8_slice(
                    glow::ARRAY_BUFFER,
                    bytemuck::cast_slice(&frame.lines),
                    glow::STREAM_DRAW,
                );
                gl.depth_mask(false);
                gl.draw_arrays(glow::LINES, 0, frame.lines.len() as i32);
                gl.depth_mask(true);
            }
            gl.bind_vertex_array(None);
            gl.front_face(glow::CCW);
        }
    }

    /// One instanced draw per mesh over its instances in `ranges`, the instance attributes
    /// pointed at the range's first (WebGL2 has no first-instance offset).
    unsafe fn draw_meshes(&self, gl: &glow::Context, ranges: &PerMesh) {
        let stride = std::mem::size_of::<Instance>();
        for (mesh, &(start, end)) in self.mesh_ranges.iter().zip(ranges) {
            if end <= start {
                continue;
            }
            let base = start as usize * stride;
            unsafe {
                gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.instance_buffer));
                for k in 0..5u32 {
                    gl.vertex_attrib_pointer_f32(
                        2 + k,
                        4,
                        glow::FLOAT,
                        false,
                        stride as i32,
                        (base + 16 * k as usize) as i32,
                    );
                }
                gl.draw_elements_instanced(
                    glow::TRIANGLES,
                    mesh.index_count as i32,
                    glow::UNSIGNED_SHORT,
                    (mesh.first_index * 2) as i32,
                    (end - start) as i32,
                );
            }
        }
    }
}
