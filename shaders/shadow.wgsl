// Planar shadows: every instanced shape of scene.wgsl flattened onto the ground along the key
// light's direction, in one translucent dark tone. The pipeline's stencil test lets each pixel
// be darkened once, however many shapes overlap there. Uniform buffers only (WebGL2 downlevel).

struct Camera {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    light_dir: vec4<f32>,
};

struct Ground {
    // x, y: centre of the ground quad; z: ground height; w: half size [m].
    placement: vec4<f32>,
};

@group(0) @binding(0) var<uniform> camera: Camera;
@group(1) @binding(0) var<uniform> ground: Ground;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) m0: vec4<f32>,
    @location(3) m1: vec4<f32>,
    @location(4) m2: vec4<f32>,
    @location(5) m3: vec4<f32>,
    @location(6) color: vec4<f32>,
};

// Lift of the shadow above the ground [m], so it wins the depth test against the grid.
const LIFT: f32 = 0.001;
// Opacity of the shadow.
const DARKNESS: f32 = 0.30;

@vertex
fn vs_main(v: VertexIn) -> @builtin(position) vec4<f32> {
    let model = mat4x4<f32>(v.m0, v.m1, v.m2, v.m3);
    let world = (model * vec4<f32>(v.position, 1.0)).xyz;
    let l = normalize(camera.light_dir.xyz);
    let g = ground.placement.z;
    // Along the light ray down to the ground: p - l (p.z - g) / l.z (points below stay put).
    let height = max(world.z - g, 0.0);
    let on_ground = vec3<f32>(world.xy - l.xy * height / max(l.z, 0.05), g + LIFT);
    return camera.view_proj * vec4<f32>(on_ground, 1.0);
}

@fragment
fn fs_main() -> @location(0) vec4<f32> {
    return vec4<f32>(0.05, 0.06, 0.08, DARKNESS);
}
