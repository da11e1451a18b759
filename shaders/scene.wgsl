// Lit, instanced shapes: the visual geometry (core::scene::visual), link boxes and markers.
//
// A unit mesh (cube, sphere or cylinder, extents +-1, with normals) is drawn once per instance; each
// instance carries its model matrix (rotation x half extents, then the centre) and a colour.
// Everything is plain vertex attributes and one uniform buffer, so the shader runs within the
// WebGL2 downlevel limits (no storage buffers).

struct Camera {
    view_proj: mat4x4<f32>,
    // World position of the eye (w unused).
    eye: vec4<f32>,
    // Direction towards the key light, world (w unused).
    light_dir: vec4<f32>,
};

@group(0) @binding(0) var<uniform> camera: Camera;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // Instance: model matrix columns and colour (alpha unused).
    @location(2) m0: vec4<f32>,
    @location(3) m1: vec4<f32>,
    @location(4) m2: vec4<f32>,
    @location(5) m3: vec4<f32>,
    @location(6) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let model = mat4x4<f32>(v.m0, v.m1, v.m2, v.m3);
    let world = model * vec4<f32>(v.position, 1.0);
    // Normals of a scaled box: the inverse transpose of a rotation times a diagonal scale is the
    // rotation times the inverse scale; the scale is each column's length.
    let inv_scale = vec3<f32>(1.0 / length(v.m0.xyz), 1.0 / length(v.m1.xyz), 1.0 / length(v.m2.xyz));
    let n = mat3x3<f32>(v.m0.xyz, v.m1.xyz, v.m2.xyz) * (v.normal * inv_scale * inv_scale);
    var out: VertexOut;
    out.clip = camera.view_proj * world;
    out.world = world.xyz;
    out.normal = normalize(n);
    out.color = v.color.rgb;
    return out;
}

@fragment
fn fs_main(f: VertexOut) -> @location(0) vec4<f32> {
    let n = normalize(f.normal);
    let l = normalize(camera.light_dir.xyz);
    let view = normalize(camera.eye.xyz - f.world);
    // Key light (Lambert), a weak fill from below-behind so shadowed faces keep their shape,
    // sky ambient, and a small Blinn-Phong highlight.
    let key = max(dot(n, l), 0.0);
    let fill = 0.25 * max(dot(n, -l), 0.0);
    let ambient = 0.25 + 0.10 * n.z;
    let h = normalize(l + view);
    let spec = 0.15 * pow(max(dot(n, h), 0.0), 32.0);
    let rgb = f.color * (ambient + 0.75 * key + fill) + vec3<f32>(spec);
    return vec4<f32>(rgb, 1.0);
}
