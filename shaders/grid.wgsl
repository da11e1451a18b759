// The ground: a large quad at z = ground height with a procedural 0.1 m / 1 m grid, fading out
// with distance so the horizon does not alias. Uniform buffer only (WebGL2 downlevel).

struct Camera {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    light_dir: vec4<f32>,
};

struct Ground {
    // x, y: centre of the quad (follows the robot); z: ground height; w: half size [m].
    placement: vec4<f32>,
};

@group(0) @binding(0) var<uniform> camera: Camera;
@group(1) @binding(0) var<uniform> ground: Ground;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec2<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> VertexOut {
    // Two triangles from the vertex index: no vertex buffer.
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let c = corners[i % 6u];
    let xy = ground.placement.xy + c * ground.placement.w;
    var out: VertexOut;
    out.clip = camera.view_proj * vec4<f32>(xy, ground.placement.z, 1.0);
    out.world = xy;
    return out;
}

// Coverage of grid lines of spacing `cell` at `p`, one pixel wide whatever the distance.
fn grid_lines(p: vec2<f32>, cell: f32) -> f32 {
    let q = p / cell;
    let w = fwidth(q);
    let d = abs(fract(q - 0.5) - 0.5) / max(w, vec2<f32>(1e-6));
    return 1.0 - min(min(d.x, d.y), 1.0);
}

@fragment
fn fs_main(f: VertexOut) -> @location(0) vec4<f32> {
    let fine = grid_lines(f.world, 0.1);
    let coarse = grid_lines(f.world, 1.0);
    let dist = length(f.world - camera.eye.xy);
    let fade = clamp(1.0 - dist / (0.9 * ground.placement.w), 0.0, 1.0);
    let base = vec3<f32>(0.86, 0.86, 0.84);
    let line = vec3<f32>(0.55, 0.55, 0.55);
    let k = max(0.35 * fine, 0.9 * coarse) * fade;
    return vec4<f32>(mix(base, line, k), 1.0);
}
