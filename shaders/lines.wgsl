// Coloured lines: bones (link vectors), the support polygon, footprints, contact-force arrows and
// marker trails (core::scene). Drawn as a line list with a colour per vertex; a small depth bias
// towards the camera keeps lines on the ground visible over the grid.

struct Camera {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    light_dir: vec4<f32>,
};

@group(0) @binding(0) var<uniform> camera: Camera;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let clip = camera.view_proj * vec4<f32>(v.position, 1.0);
    out.clip = vec4<f32>(clip.xy, clip.z - 1e-4 * clip.w, clip.w);
    out.color = v.color;
    return out;
}

@fragment
fn fs_main(f: VertexOut) -> @location(0) vec4<f32> {
    return f.color;
}
