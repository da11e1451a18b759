//! What a frame of the 3-D view draws, independent of the graphics API: the unit meshes, the
//! instances (each shape's model matrix and colour, sorted by mesh, the shadow casters first),
//! the line list, and the camera and ground uniforms. The wgpu renderer ([`crate::renderer`])
//! and the WebGL2 one ([`crate::gl_renderer`]) both upload a [`DrawList`] and draw it in the
//! same order with the same shaders' logic, so the two pages show the same robot.

use crate::camera::CameraView;
use aaubot_core::DVec3;
use aaubot_core::scene::{MarkerKind, SUPPORT_RGB, Scene, ShapeKind};
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};

/// Background colour (a light sky), linear RGBA.
pub const SKY_RGBA: [f64; 4] = [0.78, 0.84, 0.92, 1.0];

/// Direction towards the key light, world (before normalising): from the front right, high.
const LIGHT_TOWARDS: [f32; 3] = [0.45, -0.35, 0.82];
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

/// Half size of a marker cube [m].
const MARKER_HALF_M: f32 = 0.018;
/// Half size of the ground quad [m].
pub(crate) const GROUND_HALF_M: f32 = 6.0;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct CameraUniform {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    light_dir: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct GroundUniform {
    placement: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct CubeVertex {
    pub(crate) position: [f32; 3],
    pub(crate) normal: [f32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct Instance {
    model: [[f32; 4]; 4],
    color: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct LineVertex {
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

/// How the hosts draw the 3-D view (the page's `quality` parameter): `Auto` draws at full
/// quality on a GPU and fast on a software rasteriser.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ViewQuality {
    /// Full on a GPU, fast on a software rasteriser (SwiftShader, llvmpipe, lavapipe).
    #[default]
    Auto,
    /// 4x multisampling at the view's resolution, the finer round meshes.
    Full,
    /// One sample at half the view's resolution, the coarser round meshes (WebGL2).
    Fast,
}

impl ViewQuality {
    /// Parses `auto`, `full` or `fast`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "auto" => Some(Self::Auto),
            "full" => Some(Self::Full),
            "fast" => Some(Self::Fast),
            _ => None,
        }
    }

    /// The name [`ViewQuality::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Full => "full",
            Self::Fast => "fast",
        }
    }

    /// Whether to draw fast on an adapter that is (or is not) a software rasteriser.
    pub fn fast_on(self, software: bool) -> bool {
        match self {
            Self::Auto => software,
            Self::Full => false,
            Self::Fast => true,
        }
    }
}

/// How finely the round meshes are cut: segments around the sphere's and the cylinder's axis,
/// and rings of the sphere from pole to pole.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Roundness {
    pub(crate) segments: u16,
    pub(crate) rings: u16,
}

impl Roundness {
    /// The meshes of every frame the wgpu renderer draws (and of the golden frames): a sphere
    /// of 256 triangles.
    pub(crate) const FULL: Roundness = Roundness {
        segments: 16,
        rings: 8,
    };
    /// For a software rasteriser drawing the view at half resolution, where a limb's sphere is
    /// a few pixels across and each triangle costs SwiftShader about half a microsecond: 64
    /// triangles a sphere (docs/web.md, Fast).
    pub(crate) const COARSE: Roundness = Roundness {
        segments: 8,
        rings: 4,
    };
}

/// The unit sphere (radius 1), normals = positions; triangles counter-clockwise from outside.
fn sphere(round: Roundness) -> (Vec<CubeVertex>, Vec<u16>) {
    let (n, m) = (round.segments, round.rings);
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
fn cylinder(round: Roundness) -> (Vec<CubeVertex>, Vec<u16>) {
    let n = round.segments;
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
pub(crate) struct MeshRange {
    pub(crate) first_index: u32,
    pub(crate) index_count: u32,
}

/// Instance ranges (start, end) of each mesh, indexed by [`Mesh`].
pub(crate) type PerMesh = [(u32, u32); 3];

/// The meshes every instance draws with; the discriminant is the index into [`meshes`]'s
/// ranges and [`Batches`]'s lists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mesh {
    Cube,
    Sphere,
    Cylinder,
}

/// The three meshes, the round ones cut as `round` says, in one vertex and one index list, in
/// [`Mesh`] order.
pub(crate) fn meshes(round: Roundness) -> (Vec<CubeVertex>, Vec<u16>, [MeshRange; 3]) {
    let (mut vertices, mut indices) = (Vec::new(), Vec::new());
    let ranges = [cube(), sphere(round), cylinder(round)].map(|(v, i)| {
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

/// One frame's data for the GPU: what [`DrawList::of`] computes from a scene and a camera.
pub struct DrawList {
    pub(crate) camera: CameraUniform,
    pub(crate) ground: GroundUniform,
    /// Every instance, grouped by mesh in [`meshes`]'s order.
    pub(crate) instances: Vec<Instance>,
    /// Each mesh's instances in `instances`.
    pub(crate) ranges: PerMesh,
    /// Each mesh's shadow casters (the first of its instances).
    pub(crate) shadow_ranges: PerMesh,
    /// Whether the shadows are drawn (the layer).
    pub(crate) shadow: bool,
    /// A line list (two vertices per segment).
    pub(crate) lines: Vec<LineVertex>,
}

impl DrawList {
    /// The `layers` of `scene` seen by `camera` in a target of `aspect` = width / height.
    pub fn of(scene: &Scene, camera: &CameraView, aspect: f32, layers: Layers) -> Self {
        let eye = camera.eye;
        let view_proj = camera.view_projection(aspect);
        let light = Vec3::from(LIGHT_TOWARDS).normalize();
        let camera = CameraUniform {
            view_proj: view_proj.to_cols_array_2d(),
            eye: [eye.x, eye.y, eye.z, 1.0],
            light_dir: [light.x, light.y, light.z, 0.0],
        };
        let ground = GroundUniform {
            placement: [
                scene.pelvis_m.x as f32,
                scene.pelvis_m.y as f32,
                scene.ground_z_m as f32,
                GROUND_HALF_M,
            ],
        };
        let (instances, ranges, shadow_ranges) = Batches::of(scene, layers).flatten();
        Self {
            camera,
            ground,
            instances,
            ranges,
            shadow_ranges,
            shadow: layers.shadow,
            lines: lines_of(scene, layers),
        }
    }
}

/// Whether a graphics adapter's or renderer's name is a software rasteriser's (SwiftShader,
/// llvmpipe, lavapipe): the hosts draw the 3-D view at one sample and half resolution there.
pub fn is_software_name(name: &str) -> bool {
    let name = name.to_lowercase();
    ["swiftshader", "llvmpipe", "lavapipe", "software"]
        .iter()
        .any(|s| name.contains(s))
}
