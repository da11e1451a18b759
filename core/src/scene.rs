//! Render-ready description of a state (plain data, no GPU): what the viewer, the headless
//! renderer and the web page draw, in world coordinates and SI units.
//!
//! - Visual geometry ([`visual`]): capsules along the bones, the soles, a torso and head of human
//!   proportion: what the robot looks like.
//! - Links: one box per link, the box of uniform density with the link's mass and principal
//!   inertias (Table 5.4), centred at its CoM and turned with the link (MuJoCo's "inertia box").
//!   Sizes therefore come from the same table the dynamics uses, never from a second source.
//! - Bones: the link vectors, from each link's inboard joint to the next joint (Eq. 5.5-5.7).
//! - Footprints and the support polygon (Section 2.3, Figure 2.5), markers for CoM, GCoM, ZMP and
//!   CoP (Eq. 2.1, 2.5-2.9), contact forces as arrows, and bounded trails of the markers.
//!
//! Colours follow Figure 2.5: the right side green, the support area red; we draw the left side
//! blue and the trunk grey (the thesis does not colour them).

use crate::kinematics::{
    KinematicsData, center_of_mass, cop_from_point_forces, ground_center_of_mass,
};
use crate::model::{NUM_LINKS, RobotModel};
use crate::plant::{Plant, PlantOutputs, PlantState};
use crate::support::{Foot, sole_outline, support_polygon};
use alloc::collections::VecDeque;
use alloc::vec::Vec;
use glam::{DMat3, DVec3};

pub mod visual;
pub use visual::{Part, Shape, ShapeKind, VisualDims, visual_shapes};

/// Smallest half extent of a link box [m]: links with a nearly flat inertia ellipsoid (the toes)
/// would otherwise vanish edge-on.
pub const MIN_HALF_EXTENT_M: f64 = 0.01;

/// Length of a contact-force arrow per newton [m/N]: the weight of the robot (630 N) is 0.63 m.
pub const FORCE_ARROW_M_PER_N: f64 = 1e-3;

/// Contact points closer to the ground than this count for the support polygon [m].
pub const SUPPORT_TOLERANCE_M: f64 = 2e-3;

/// Colour of the support polygon (red, Figure 2.5).
pub const SUPPORT_RGB: [f32; 3] = [0.85, 0.12, 0.10];

/// One link drawn as a box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkBox {
    /// Link index (0-based, thesis order).
    pub link: usize,
    /// Box centre: the link's CoM in the world [m].
    pub center_m: DVec3,
    /// Orientation of the box (the link frame) in the world.
    pub rotation: DMat3,
    /// Half the box's size along the link frame's x, y, z [m].
    pub half_extent_m: DVec3,
    /// Side, for the colour.
    pub part: Part,
}

/// A link's frame: its anchor and orientation (drawn as axes on request).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkFrame {
    /// The link's anchor, its inboard joint [m].
    pub origin_m: DVec3,
    /// The link frame's axes in the world.
    pub rotation: DMat3,
}

/// A line segment (a link vector).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Start [m].
    pub from_m: DVec3,
    /// End [m].
    pub to_m: DVec3,
    /// Side, for the colour.
    pub part: Part,
}

/// What a marker stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MarkerKind {
    /// Centre of mass, Eq. (2.1).
    Com,
    /// Ground projection of the CoM.
    Gcom,
    /// Zero moment point, Eq. (2.5)-(2.9).
    Zmp,
    /// Centre of pressure of the contact forces.
    Cop,
}

impl MarkerKind {
    /// Every kind, in drawing order.
    pub const ALL: [MarkerKind; 4] = [
        MarkerKind::Com,
        MarkerKind::Gcom,
        MarkerKind::Zmp,
        MarkerKind::Cop,
    ];

    /// Linear RGB colour in [0, 1].
    pub fn rgb(self) -> [f32; 3] {
        match self {
            MarkerKind::Com => [0.95, 0.75, 0.10],
            MarkerKind::Gcom => [0.95, 0.55, 0.05],
            MarkerKind::Zmp => [0.75, 0.15, 0.80],
            MarkerKind::Cop => [0.10, 0.75, 0.85],
        }
    }

    /// Short label for legends.
    pub fn label(self) -> &'static str {
        match self {
            MarkerKind::Com => "CoM",
            MarkerKind::Gcom => "GCoM",
            MarkerKind::Zmp => "ZMP",
            MarkerKind::Cop => "CoP",
        }
    }
}

/// A point marker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Marker {
    /// What it marks.
    pub kind: MarkerKind,
    /// Where [m].
    pub position_m: DVec3,
}

/// A contact force drawn as an arrow from its point of application.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceArrow {
    /// Point of application [m].
    pub origin_m: DVec3,
    /// The force [N].
    pub force_n: DVec3,
}

impl ForceArrow {
    /// Arrow tip at [`FORCE_ARROW_M_PER_N`].
    pub fn tip_m(&self) -> DVec3 {
        self.origin_m + self.force_n * FORCE_ARROW_M_PER_N
    }
}

/// The outline of one sole.
#[derive(Clone, Debug, PartialEq)]
pub struct Footprint {
    /// Which foot.
    pub foot: Foot,
    /// Outline points in order around the sole [m].
    pub outline_m: Vec<DVec3>,
}

/// Past marker positions, oldest first.
#[derive(Clone, Debug, PartialEq)]
pub struct Trail {
    /// Whose trail.
    pub kind: MarkerKind,
    /// Positions [m], oldest first.
    pub points_m: Vec<DVec3>,
}

/// Why a state cannot be drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SceneError {
    /// A link's pose is NaN or infinite (the simulation diverged).
    NonFinite {
        /// Link index (0-based).
        link: usize,
    },
}

impl core::fmt::Display for SceneError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SceneError::NonFinite { link } => {
                write!(
                    f,
                    "link {} has a non-finite pose (the state diverged)",
                    link + 1
                )
            }
        }
    }
}

/// Everything to draw for one instant.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Scene {
    /// Time of the state [s].
    pub time_s: f64,
    /// Height of the ground plane [m].
    pub ground_z_m: f64,
    /// One box per link (the inertia boxes).
    pub links: Vec<LinkBox>,
    /// What the robot looks like ([`visual`]).
    pub visuals: Vec<Shape>,
    /// Every link's frame.
    pub frames: Vec<LinkFrame>,
    /// Link vectors.
    pub bones: Vec<Segment>,
    /// Both soles.
    pub footprints: Vec<Footprint>,
    /// The support polygon on the ground, counter-clockwise (empty in the air).
    pub support_polygon_m: Vec<DVec3>,
    /// Point markers.
    pub markers: Vec<Marker>,
    /// Contact forces (empty when the state has none, e.g. a kinematic replay).
    pub contact_forces: Vec<ForceArrow>,
    /// Marker trails (filled from a [`Trails`] recorder).
    pub trails: Vec<Trail>,
    /// The pelvis centre [m]: what a following camera looks at.
    pub pelvis_m: DVec3,
}

/// The uniform box with mass `mass_kg` and principal inertias `inertia_kgm2` about its centre:
/// from I_x = m (b^2 + c^2) / 12 (and its two permutations), the full side a is
/// sqrt(6 (I_y + I_z - I_x) / m). Returned as half extents, at least [`MIN_HALF_EXTENT_M`].
pub fn inertia_box_half_extents(mass_kg: f64, inertia_kgm2: DVec3) -> DVec3 {
    let side = |a: f64, b: f64, c: f64| {
        let sq = 6.0 * (b + c - a) / mass_kg;
        if sq.is_finite() && sq > 0.0 {
            (0.5 * libm::sqrt(sq)).max(MIN_HALF_EXTENT_M)
        } else {
            MIN_HALF_EXTENT_M
        }
    };
    let i = inertia_kgm2;
    DVec3::new(
        side(i.x, i.y, i.z),
        side(i.y, i.z, i.x),
        side(i.z, i.x, i.y),
    )
}

impl Scene {
    /// The scene of placed links `kin` (from forward kinematics): boxes, bones, soles, the
    /// support polygon of the soles touching `ground_z_m`, and the CoM / GCoM markers.
    pub fn from_kinematics(
        model: &RobotModel,
        kin: &KinematicsData,
        time_s: f64,
        ground_z_m: f64,
    ) -> Result<Scene, SceneError> {
        check_finite(kin)?;
        let links = (0..NUM_LINKS)
            .map(|k| LinkBox {
                link: k,
                center_m: kin.link_com[k],
                rotation: kin.link_rotation[k],
                half_extent_m: inertia_box_half_extents(
                    model.link_mass_kg[k],
                    model.link_inertia_kgm2[k],
                ),
                part: Part::of_link(model, k),
            })
            .collect();
        let footprints = [Foot::Right, Foot::Left]
            .into_iter()
            .map(|foot| Footprint {
                foot,
                outline_m: sole_outline(model, kin, foot),
            })
            .collect();
        let support_polygon_m = support_polygon(model, kin, ground_z_m, SUPPORT_TOLERANCE_M)
            .into_iter()
            .map(|p| p.extend(ground_z_m))
            .collect();
        let com = center_of_mass(model, kin);
        let frames = (0..NUM_LINKS)
            .map(|k| LinkFrame {
                origin_m: kin.link_anchor[k],
                rotation: kin.link_rotation[k],
            })
            .collect();
        Ok(Scene {
            time_s,
            ground_z_m,
            links,
            visuals: visual_shapes(model, kin, &VisualDims::default()),
            frames,
            bones: bones(model, kin),
            footprints,
            support_polygon_m,
            markers: alloc::vec![
                Marker {
                    kind: MarkerKind::Com,
                    position_m: com,
                },
                Marker {
                    kind: MarkerKind::Gcom,
                    position_m: ground_center_of_mass(com, ground_z_m),
                },
            ],
            contact_forces: Vec::new(),
            trails: Vec::new(),
            pelvis_m: kin.link_anchor[crate::model::LINK_PELVIS],
        })
    }

    /// The scene of a simulated state: [`Scene::from_kinematics`] on the ground z = 0, plus the
    /// contact forces of the last step and the CoP they imply.
    pub fn from_plant(
        plant: &Plant,
        state: &PlantState,
        outputs: &PlantOutputs,
    ) -> Result<Scene, SceneError> {
        let kin = plant.kinematics(state);
        let mut scene = Scene::from_kinematics(plant.model(), &kin, state.time_s, 0.0)?;
        let points = plant.contact_points(&kin);
        scene.add_contact_forces(&points, &outputs.corner_force_n);
        Ok(scene)
    }

    /// Adds the non-zero forces `forces_n[i]` acting at `points_m[i]` as arrows, and the CoP of
    /// their vertical parts as a marker (when they carry any load).
    pub fn add_contact_forces(&mut self, points_m: &[DVec3], forces_n: &[DVec3]) {
        let mut loaded = Vec::new();
        let mut normal = Vec::new();
        for (p, f) in points_m.iter().zip(forces_n) {
            if f.is_finite() && f.length_squared() > 0.0 {
                self.contact_forces.push(ForceArrow {
                    origin_m: *p,
                    force_n: *f,
                });
                loaded.push(*p);
                normal.push(f.z);
            }
        }
        if let Some(cop) = cop_from_point_forces(&loaded, &normal) {
            self.add_marker(MarkerKind::Cop, DVec3::new(cop.x, cop.y, self.ground_z_m));
        }
    }

    /// Adds (or moves) the marker of `kind`.
    pub fn add_marker(&mut self, kind: MarkerKind, position_m: DVec3) {
        self.markers.retain(|m| m.kind != kind);
        self.markers.push(Marker { kind, position_m });
    }

    /// The marker of `kind`, if the scene has one.
    pub fn marker(&self, kind: MarkerKind) -> Option<DVec3> {
        self.markers
            .iter()
            .find(|m| m.kind == kind)
            .map(|m| m.position_m)
    }

    /// Axis-aligned bounds of every link box and visual shape [m] (min, max): what a camera
    /// frames.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for s in &self.visuals {
            let (a, b) = s.kind.bounds();
            lo = lo.min(a);
            hi = hi.max(b);
        }
        for b in &self.links {
            let turned_box = ShapeKind::Slab {
                center_m: b.center_m,
                rotation: b.rotation,
                half_extent_m: b.half_extent_m,
            };
            let (a, z) = turned_box.bounds();
            lo = lo.min(a);
            hi = hi.max(z);
        }
        (lo, hi)
    }
}

fn check_finite(kin: &KinematicsData) -> Result<(), SceneError> {
    for k in 0..NUM_LINKS {
        let r = kin.link_rotation[k];
        let ok = kin.link_anchor[k].is_finite()
            && kin.link_com[k].is_finite()
            && r.x_axis.is_finite()
            && r.y_axis.is_finite()
            && r.z_axis.is_finite();
        if !ok {
            return Err(SceneError::NonFinite { link: k });
        }
    }
    Ok(())
}

/// Link vectors of the pelvis-rooted tree: from each parent link's anchor (its inboard joint) to
/// the joint that carries the child.
fn bones(model: &RobotModel, kin: &KinematicsData) -> Vec<Segment> {
    model
        .tree(crate::kinematics::Root::Pelvis)
        .steps
        .iter()
        .map(|st| Segment {
            from_m: kin.link_anchor[st.parent],
            to_m: kin.joint_origin[st.joint],
            part: Part::of_link(model, st.child),
        })
        .collect()
}

/// Records marker positions over time for trails, keeping the newest `capacity` of each kind.
#[derive(Clone, Debug)]
pub struct Trails {
    capacity: usize,
    points: [VecDeque<DVec3>; 4],
}

impl Trails {
    /// A recorder keeping at most `capacity` points per marker.
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity,
            points: Default::default(),
        }
    }

    /// Records the markers of `scene`.
    pub fn push(&mut self, scene: &Scene) {
        for m in &scene.markers {
            let i = MarkerKind::ALL
                .iter()
                .position(|k| *k == m.kind)
                .unwrap_or(0);
            let q = &mut self.points[i];
            if self.capacity == 0 {
                continue;
            }
            while q.len() >= self.capacity {
                q.pop_front();
            }
            q.push_back(m.position_m);
        }
    }

    /// Forgets everything (a reset or a jump in time).
    pub fn clear(&mut self) {
        for q in &mut self.points {
            q.clear();
        }
    }

    /// Copies the recorded trails into `scene`.
    pub fn fill(&self, scene: &mut Scene) {
        scene.trails = MarkerKind::ALL
            .iter()
            .zip(&self.points)
            .filter(|(_, q)| !q.is_empty())
            .map(|(kind, q)| Trail {
                kind: *kind,
                points_m: q.iter().copied().collect(),
            })
            .collect();
    }
}

#[cfg(test)]
mod tests;
