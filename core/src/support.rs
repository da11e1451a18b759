//! Support area (Section 2.2.1), stability margin (Figure 7.1) and the double support weight
//! factor (Eq. 6.15 / D.9).
//!
//! The support area is the convex hull of the ground contact points. Each foot's sole is a
//! rectangle ending in a heel half circle sampled by 30 points (Appendix D.2.2); the foot's
//! dimensions are not in the thesis ([`crate::model::FootGeometry`], `docs/model.md`).

use crate::kinematics::KinematicsData;
use crate::model::{LINK_LEFT_FOOT, LINK_LEFT_TOE, LINK_RIGHT_FOOT, LINK_RIGHT_TOE, RobotModel};
use alloc::vec::Vec;
use glam::{DVec2, DVec3};

/// One of the two feet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Foot {
    /// Right foot (links 1-2, toe joint 1).
    Right,
    /// Left foot (links 14-15, toe joint 14).
    Left,
}

impl Foot {
    /// (toe link, foot link, toe joint) indices, 0-based.
    fn indices(self) -> (usize, usize, usize) {
        match self {
            Foot::Right => (LINK_RIGHT_TOE, LINK_RIGHT_FOOT, 0),
            Foot::Left => (LINK_LEFT_TOE, LINK_LEFT_FOOT, 13),
        }
    }
}

/// Sole outline points relative to the toe joint, foot frame: the two toe corners (on the toe
/// link) and the heel half circle (on the foot link), `heel_circle_points` points.
fn outline_offsets(model: &RobotModel) -> (Vec<DVec3>, Vec<DVec3>) {
    let f = &model.params().foot;
    let toe = alloc::vec![
        DVec3::new(f.toe_front_x_m, f.half_width_m, f.sole_z_m),
        DVec3::new(f.toe_front_x_m, -f.half_width_m, f.sole_z_m),
    ];
    let n = usize::from(f.heel_circle_points);
    let heel = (0..n)
        .map(|i| {
            // From +90 deg (left edge) through 180 deg (heel tip) to 270 deg (right edge).
            let a =
                core::f64::consts::FRAC_PI_2 + core::f64::consts::PI * i as f64 / (n - 1) as f64;
            let (s, c) = libm::sincos(a);
            DVec3::new(
                f.heel_centre_x_m + f.half_width_m * c,
                f.half_width_m * s,
                f.sole_z_m,
            )
        })
        .collect();
    (toe, heel)
}

/// World positions of a foot's sole outline (toe corners first, then the heel circle).
pub fn sole_outline(model: &RobotModel, data: &KinematicsData, foot: Foot) -> Vec<DVec3> {
    let (toe_link, foot_link, toe_joint) = foot.indices();
    let base = model.joint_zero_m[toe_joint];
    let (toe, heel) = outline_offsets(model);
    let mut out = Vec::with_capacity(toe.len() + heel.len());
    out.extend(
        toe.iter()
            .map(|o| data.point_on_link(model, toe_link, base + *o)),
    );
    out.extend(
        heel.iter()
            .map(|o| data.point_on_link(model, foot_link, base + *o)),
    );
    out
}

/// The four ground-contact corners of a foot (Section 5.3.3: two on the toe, two on the heel):
/// toe front corners, and the heel corners at 45 deg on the heel half circle.
/// Order: toe left, toe right, heel left, heel right.
pub fn foot_corners(model: &RobotModel, data: &KinematicsData, foot: Foot) -> [DVec3; 4] {
    let (toe_link, foot_link, toe_joint) = foot.indices();
    let f = &model.params().foot;
    let base = model.joint_zero_m[toe_joint];
    let d = f.half_width_m * core::f64::consts::FRAC_1_SQRT_2;
    let toe = |y: f64| {
        data.point_on_link(
            model,
            toe_link,
            base + DVec3::new(f.toe_front_x_m, y, f.sole_z_m),
        )
    };
    let heel = |y: f64| {
        data.point_on_link(
            model,
            foot_link,
            base + DVec3::new(f.heel_centre_x_m - d, y, f.sole_z_m),
        )
    };
    [toe(f.half_width_m), toe(-f.half_width_m), heel(d), heel(-d)]
}

/// Convex hull of 2-D points, counter-clockwise, no repeated or collinear points
/// (Andrew's monotone chain). Fewer than three distinct points give them back as they are.
pub fn convex_hull(points: &[DVec2]) -> Vec<DVec2> {
    let mut pts: Vec<DVec2> = points.iter().copied().filter(|p| p.is_finite()).collect();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<DVec2> = Vec::with_capacity(pts.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let iter: &mut dyn Iterator<Item = &DVec2> = if pass == 0 {
            &mut pts.iter()
        } else {
            &mut pts.iter().rev()
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Closest point to `p` on segment `a`-`b`.
fn closest_on_segment(a: DVec2, b: DVec2, p: DVec2) -> DVec2 {
    let ab = b - a;
    let len2 = ab.length_squared();
    if len2 == 0.0 {
        return a;
    }
    let t = ((p - a).dot(ab) / len2).clamp(0.0, 1.0);
    a + ab * t
}

/// Closest point to `p` on the boundary of the polygon `hull` (any orientation).
pub fn closest_boundary_point(hull: &[DVec2], p: DVec2) -> Option<DVec2> {
    let n = hull.len();
    (0..n)
        .map(|i| closest_on_segment(hull[i], hull[(i + 1) % n], p))
        .min_by(|a, b| a.distance_squared(p).total_cmp(&b.distance_squared(p)))
}

/// Whether `p` lies inside (or on) the counter-clockwise convex polygon `hull`.
pub fn contains(hull: &[DVec2], p: DVec2) -> bool {
    let n = hull.len();
    n >= 3 && (0..n).all(|i| (hull[(i + 1) % n] - hull[i]).perp_dot(p - hull[i]) >= 0.0)
}

/// Signed distance from `p` to the counter-clockwise convex polygon `hull`: positive inside
/// (distance to the nearest edge), negative outside (Figure 7.1's stability margin). An empty
/// hull gives negative infinity; one or two points give minus the distance to them.
pub fn signed_distance(hull: &[DVec2], p: DVec2) -> f64 {
    let Some(closest) = closest_boundary_point(hull, p) else {
        return f64::NEG_INFINITY;
    };
    let d = closest.distance(p);
    if contains(hull, p) { d } else { -d }
}

/// A convex polygon prepared for fast signed distances: unit inward normals per edge, so a
/// point inside costs one dot product per edge (the stability margin is taken at every sample
/// of every gait variant of the search).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConvexPolygon {
    vertices: Vec<DVec2>,
    /// Per edge i (vertex i to i+1), structure of arrays so the loop vectorises: inward unit
    /// normal (nx, ny) and offset c; `n . p - c` is the distance to the edge's line.
    nx: Vec<f64>,
    ny: Vec<f64>,
    c: Vec<f64>,
}

impl ConvexPolygon {
    /// Prepares the convex hull of `points`.
    pub fn from_points(points: &[DVec2]) -> Self {
        let vertices = convex_hull(points);
        let n = vertices.len();
        let (mut nx, mut ny, mut c) = (Vec::new(), Vec::new(), Vec::new());
        if n >= 3 {
            for i in 0..n {
                let e = (vertices[(i + 1) % n] - vertices[i]).normalize();
                let inward = e.perp();
                nx.push(inward.x);
                ny.push(inward.y);
                c.push(inward.dot(vertices[i]));
            }
        }
        Self {
            vertices,
            nx,
            ny,
            c,
        }
    }

    /// The hull's vertices, counter-clockwise.
    pub fn vertices(&self) -> &[DVec2] {
        &self.vertices
    }

    /// Signed distance of `p`, as [`signed_distance`] on the vertices, faster.
    pub fn signed_distance(&self, p: DVec2) -> f64 {
        if !p.is_finite() {
            // Never report a NaN point as inside (f64::min would skip the NaNs).
            return f64::NEG_INFINITY;
        }
        if self.c.is_empty() {
            return signed_distance(&self.vertices, p);
        }
        let inside = self
            .nx
            .iter()
            .zip(&self.ny)
            .zip(&self.c)
            .map(|((nx, ny), c)| nx * p.x + ny * p.y - c)
            .fold(f64::INFINITY, f64::min);
        if inside >= 0.0 {
            inside
        } else {
            // Outside: the distance to the boundary needs the segments.
            signed_distance(&self.vertices, p)
        }
    }
}

/// The support polygon: convex hull (x, y) of the sole outline points of both feet that lie
/// within `tolerance_m` of the ground plane `z = ground_z`.
pub fn support_polygon(
    model: &RobotModel,
    data: &KinematicsData,
    ground_z: f64,
    tolerance_m: f64,
) -> Vec<DVec2> {
    let mut pts = Vec::new();
    for foot in [Foot::Right, Foot::Left] {
        pts.extend(
            sole_outline(model, data, foot)
                .into_iter()
                .filter(|p| (p.z - ground_z).abs() <= tolerance_m)
                .map(|p| p.truncate()),
        );
    }
    convex_hull(&pts)
}

/// Support polygon of one foot alone (its whole sole, whether or not it touches the ground).
pub fn foot_polygon(model: &RobotModel, data: &KinematicsData, foot: Foot) -> Vec<DVec2> {
    let pts: Vec<DVec2> = sole_outline(model, data, foot)
        .iter()
        .map(|p| p.truncate())
        .collect();
    convex_hull(&pts)
}

/// Double support weight factor of the right model, Eq. (6.15) with the distances of D.2.2:
/// 1 when `p` (GCoM or CoP) is inside the right foot's polygon, 0 inside the left one, else
/// `dy_left / (dy_left + dy_right)` with `dy` the y-component of the shortest distance to that
/// foot. Appendix D's w_DSP weights the left model: w_DSP = 1 - this value.
pub fn double_support_weight(p: DVec2, right: &[DVec2], left: &[DVec2]) -> f64 {
    if contains(right, p) {
        return 1.0;
    }
    if contains(left, p) {
        return 0.0;
    }
    let (Some(cr), Some(cl)) = (
        closest_boundary_point(right, p),
        closest_boundary_point(left, p),
    ) else {
        return 0.5;
    };
    let (dy_r, dy_l) = ((cr.y - p.y).abs(), (cl.y - p.y).abs());
    if dy_r + dy_l > 1e-12 {
        return dy_l / (dy_r + dy_l);
    }
    // The point lies ahead of or behind both feet: fall back to the full distances.
    let (d_r, d_l) = (cr.distance(p), cl.distance(p));
    if d_r + d_l > 0.0 {
        d_l / (d_r + d_l)
    } else {
        0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Lcg;

    #[test]
    fn hull_of_a_square_with_inner_points() {
        let pts = [
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
            DVec2::new(0.5, 0.5),
            DVec2::new(0.5, 0.0),
            DVec2::new(0.2, 0.7),
        ];
        let h = convex_hull(&pts);
        assert_eq!(h.len(), 4, "{h:?}");
        assert!((signed_distance(&h, DVec2::new(0.5, 0.5)) - 0.5).abs() < 1e-15);
        assert!((signed_distance(&h, DVec2::new(0.5, 0.9)) - 0.1).abs() < 1e-12);
        assert!((signed_distance(&h, DVec2::new(2.0, 0.5)) + 1.0).abs() < 1e-15);
        assert!((signed_distance(&h, DVec2::new(2.0, 2.0)) + 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn hull_matches_brute_force() {
        // Brute force: a point set's hull edges are the pairs with every point on one side.
        let mut rng = Lcg(7);
        for _ in 0..200 {
            let n = 3 + (rng.next_f64() * 40.0) as usize;
            let pts: Vec<DVec2> = (0..n)
                .map(|_| DVec2::new(rng.next_f64(), rng.next_f64()))
                .collect();
            let h = convex_hull(&pts);
            let mut brute = Vec::new();
            for (i, a) in pts.iter().enumerate() {
                for (j, b) in pts.iter().enumerate() {
                    if i != j && pts.iter().all(|p| (*b - *a).perp_dot(*p - *a) >= 0.0) {
                        brute.push((*a, *b));
                    }
                }
            }
            assert_eq!(h.len(), brute.len(), "edge count");
            for k in 0..h.len() {
                let e = (h[k], h[(k + 1) % h.len()]);
                assert!(
                    brute.contains(&e),
                    "hull edge {e:?} is not a brute-force edge"
                );
            }
            for p in &pts {
                assert!(
                    signed_distance(&h, *p) >= -1e-15,
                    "input point outside its hull"
                );
            }
        }
    }

    #[test]
    fn signed_distance_signs_and_degenerate_hulls() {
        let tri = convex_hull(&[DVec2::ZERO, DVec2::new(2.0, 0.0), DVec2::new(0.0, 2.0)]);
        assert!(signed_distance(&tri, DVec2::new(0.2, 0.2)) > 0.0);
        assert!(signed_distance(&tri, DVec2::new(-0.2, 0.2)) < 0.0);
        assert_eq!(signed_distance(&tri, DVec2::new(1.0, 0.0)), 0.0);
        assert_eq!(signed_distance(&[], DVec2::ZERO), f64::NEG_INFINITY);
        let seg = convex_hull(&[DVec2::ZERO, DVec2::X]);
        assert!((signed_distance(&seg, DVec2::new(0.5, 1.0)) + 1.0).abs() < 1e-15);
    }

    #[test]
    fn prepared_polygon_agrees_with_the_plain_distance() {
        let mut rng = Lcg(21);
        for _ in 0..50 {
            let pts: Vec<DVec2> = (0..12)
                .map(|_| DVec2::new(rng.next_f64(), rng.next_f64()))
                .collect();
            let poly = ConvexPolygon::from_points(&pts);
            let hull = convex_hull(&pts);
            for _ in 0..40 {
                let p = DVec2::new(rng.range(-0.5, 1.5), rng.range(-0.5, 1.5));
                assert!((poly.signed_distance(p) - signed_distance(&hull, p)).abs() < 1e-12);
            }
            assert_eq!(
                poly.signed_distance(DVec2::new(f64::NAN, 0.5)),
                f64::NEG_INFINITY
            );
        }
    }

    #[test]
    fn weight_factor_limits_and_midpoint() {
        let sq = |x0: f64, y0: f64| {
            convex_hull(&[
                DVec2::new(x0, y0),
                DVec2::new(x0 + 0.2, y0),
                DVec2::new(x0 + 0.2, y0 + 0.1),
                DVec2::new(x0, y0 + 0.1),
            ])
        };
        let right = sq(0.0, -0.15);
        let left = sq(0.0, 0.05);
        assert_eq!(
            double_support_weight(DVec2::new(0.1, -0.1), &right, &left),
            1.0
        );
        assert_eq!(
            double_support_weight(DVec2::new(0.1, 0.1), &right, &left),
            0.0
        );
        assert!((double_support_weight(DVec2::new(0.1, 0.0), &right, &left) - 0.5).abs() < 1e-12);
        // A quarter of the gap from the right foot: 3/4 on the right model.
        let w = double_support_weight(DVec2::new(0.1, -0.025), &right, &left);
        assert!((w - 0.75).abs() < 1e-12, "{w}");
    }
}
