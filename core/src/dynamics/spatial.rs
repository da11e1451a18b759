//! Spatial vector algebra (Featherstone, "Rigid Body Dynamics Algorithms", ch. 2) in the minimal
//! form the recursive algorithms need: motion and force vectors as (angular, linear) pairs,
//! rigid transforms between body frames, and rigid-body inertias as (mass, first moment, rotational
//! inertia about the frame origin).

use glam::{DMat3, DVec3};

/// A spatial motion vector (angular, linear at the frame origin).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    /// Angular part [rad/s or rad/s^2].
    pub w: DVec3,
    /// Linear part at the frame origin [m/s or m/s^2].
    pub v: DVec3,
}

/// A spatial force vector (moment about the frame origin, force).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    /// Moment [Nm].
    pub n: DVec3,
    /// Force [N].
    pub f: DVec3,
}

impl core::ops::Add for Motion {
    type Output = Motion;
    fn add(self, o: Motion) -> Motion {
        Motion {
            w: self.w + o.w,
            v: self.v + o.v,
        }
    }
}

impl core::ops::Mul<f64> for Motion {
    type Output = Motion;
    fn mul(self, s: f64) -> Motion {
        Motion {
            w: self.w * s,
            v: self.v * s,
        }
    }
}

impl core::ops::Add for Force {
    type Output = Force;
    fn add(self, o: Force) -> Force {
        Force {
            n: self.n + o.n,
            f: self.f + o.f,
        }
    }
}

impl core::ops::AddAssign for Force {
    fn add_assign(&mut self, o: Force) {
        self.n += o.n;
        self.f += o.f;
    }
}

impl Motion {
    /// Motion cross motion, `self x_m m`.
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            w: self.w.cross(m.w),
            v: self.w.cross(m.v) + self.v.cross(m.w),
        }
    }

    /// Motion cross force, `self x_f f`.
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            n: self.w.cross(f.n) + self.v.cross(f.f),
            f: self.w.cross(f.f),
        }
    }

    /// The power pairing with a force: `f . m`.
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.w.dot(f.n) + self.v.dot(f.f)
    }
}

/// A rigid transform from a parent frame to a child frame: the child's axes `e` (columns, in
/// parent coordinates) and its origin `r` (in parent coordinates). Joint transforms turn about
/// one principal axis; `axis`, `c`, `s` let the recursions rotate vectors with 4 multiplications
/// instead of 9.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Child axes in parent coordinates.
    pub e: DMat3,
    /// Child origin in parent coordinates.
    pub r: DVec3,
    /// The axis `e` turns about.
    pub axis: crate::math::Axis,
    /// Cosine of the turn.
    pub c: f64,
    /// Sine of the turn.
    pub s: f64,
}

impl Transform {
    /// The identity.
    pub const IDENTITY: Transform = Transform {
        e: DMat3::IDENTITY,
        r: DVec3::ZERO,
        axis: crate::math::Axis::X,
        c: 1.0,
        s: 0.0,
    };

    /// The transform turning by (c, s) about `axis`, child origin at `r`.
    pub fn about_axis(axis: crate::math::Axis, c: f64, s: f64, r: DVec3) -> Self {
        Self {
            e: crate::math::rotation_cs(axis, c, s),
            r,
            axis,
            c,
            s,
        }
    }

    /// `e * v`.
    #[inline]
    pub fn rot(&self, v: DVec3) -> DVec3 {
        let (c, s) = (self.c, self.s);
        match self.axis {
            crate::math::Axis::X => DVec3::new(v.x, c * v.y - s * v.z, s * v.y + c * v.z),
            crate::math::Axis::Y => DVec3::new(c * v.x + s * v.z, v.y, c * v.z - s * v.x),
            crate::math::Axis::Z => DVec3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z),
        }
    }

    /// `e^T * v`.
    #[inline]
    pub fn rot_t(&self, v: DVec3) -> DVec3 {
        let (c, s) = (self.c, self.s);
        match self.axis {
            crate::math::Axis::X => DVec3::new(v.x, c * v.y + s * v.z, c * v.z - s * v.y),
            crate::math::Axis::Y => DVec3::new(c * v.x - s * v.z, v.y, s * v.x + c * v.z),
            crate::math::Axis::Z => DVec3::new(c * v.x + s * v.y, c * v.y - s * v.x, v.z),
        }
    }

    /// A parent-frame motion vector in child coordinates.
    #[inline]
    pub fn apply_motion(&self, m: &Motion) -> Motion {
        Motion {
            w: self.rot_t(m.w),
            v: self.rot_t(m.v - self.r.cross(m.w)),
        }
    }

    /// A child-frame force vector in parent coordinates (the transpose map).
    #[inline]
    pub fn apply_force_transpose(&self, f: &Force) -> Force {
        let fp = self.rot(f.f);
        Force {
            n: self.rot(f.n) + self.r.cross(fp),
            f: fp,
        }
    }
}

fn skew(v: DVec3) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(0.0, v.z, -v.y),
        DVec3::new(-v.z, 0.0, v.x),
        DVec3::new(v.y, -v.x, 0.0),
    )
}

/// A rigid-body (or composite) inertia about a frame's origin, in that frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass [kg].
    pub m: f64,
    /// First moment m c [kg m].
    pub h: DVec3,
    /// Rotational inertia about the frame origin [kg m^2].
    pub i: DMat3,
}

impl Default for Inertia {
    fn default() -> Self {
        Self {
            m: 0.0,
            h: DVec3::ZERO,
            i: DMat3::ZERO,
        }
    }
}

impl Inertia {
    /// A body of mass `m`, CoM `c` and rotational inertia `i_com` about its CoM (frame axes).
    pub fn from_com(m: f64, c: DVec3, i_com: DMat3) -> Self {
        // Parallel axis: I_o = I_c - m skew(c)^2.
        let s = skew(c);
        Self {
            m,
            h: c * m,
            i: i_com - s * s * m,
        }
    }

    /// The force of momentum rate `self * a` (also the momentum `self * v`).
    #[inline]
    pub fn mul_motion(&self, a: &Motion) -> Force {
        let f = a.v * self.m - self.h.cross(a.w);
        Force {
            n: self.i * a.w + self.h.cross(a.v),
            f,
        }
    }

    /// This inertia (in child coordinates) expressed in the parent frame of `x`: `X^T I X`.
    pub fn to_parent(&self, x: &Transform) -> Inertia {
        let h = x.rot(self.h);
        // e I e^T: rotate the columns, then the rows.
        let ei = DMat3::from_cols(
            x.rot(self.i.x_axis),
            x.rot(self.i.y_axis),
            x.rot(self.i.z_axis),
        );
        let t = ei.transpose();
        let i = DMat3::from_cols(x.rot(t.x_axis), x.rot(t.y_axis), x.rot(t.z_axis)).transpose();
        // Keep it exactly symmetric (rounding of the two rotations differs by an ulp).
        let i = (i + i.transpose()) * 0.5;
        let r = x.r;
        // -skew(r) skew(h) - skew(h) skew(r) - m skew(r)^2, with skew(a) skew(b) = b a^T - (a.b) 1.
        let outer = |a: DVec3, b: DVec3| DMat3::from_cols(a * b.x, a * b.y, a * b.z);
        let d = 2.0 * r.dot(h) + self.m * r.length_squared();
        let shift = DMat3::from_diagonal(DVec3::splat(d))
            - outer(h, r)
            - outer(r, h)
            - outer(r, r) * self.m;
        Inertia {
            m: self.m,
            h: h + r * self.m,
            i: i + shift,
        }
    }
}

impl core::ops::AddAssign for Inertia {
    fn add_assign(&mut self, o: Inertia) {
        self.m += o.m;
        self.h += o.h;
        self.i += o.i;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rotation_rpy;

    #[test]
    fn axis_rotations_equal_the_matrix() {
        for axis in [
            crate::math::Axis::X,
            crate::math::Axis::Y,
            crate::math::Axis::Z,
        ] {
            let x = Transform::about_axis(axis, 0.8f64.cos(), 0.8f64.sin(), DVec3::ZERO);
            let v = DVec3::new(0.3, -1.2, 0.7);
            assert!((x.rot(v) - x.e * v).length() < 1e-15);
            assert!((x.rot_t(v) - x.e.transpose() * v).length() < 1e-15);
        }
        let _ = rotation_rpy(0.0, 0.0, 0.0);
    }

    #[test]
    fn fast_shift_equals_the_skew_formula() {
        let x = Transform::about_axis(
            crate::math::Axis::X,
            0.3f64.cos(),
            -(0.3f64.sin()),
            DVec3::new(0.3, 0.2, -0.6),
        );
        let body = Inertia::from_com(
            2.0,
            DVec3::new(0.1, -0.05, 0.2),
            DMat3::from_diagonal(DVec3::new(0.01, 0.02, 0.015)),
        );
        let fast = body.to_parent(&x);
        let h = x.e * body.h;
        let (sr, sh) = (skew(x.r), skew(h));
        let slow = x.e * body.i * x.e.transpose() - sr * sh - sh * sr - sr * sr * body.m;
        assert!(crate::math::max_abs_diff(&fast.i, &slow) < 1e-15);
    }

    #[test]
    fn transform_preserves_power_and_inertia_moves_with_its_body() {
        let x = Transform::about_axis(
            crate::math::Axis::Y,
            0.6f64.cos(),
            0.6f64.sin(),
            DVec3::new(0.1, -0.4, 0.7),
        );
        let m = Motion {
            w: DVec3::new(0.3, -1.0, 0.5),
            v: DVec3::new(2.0, 0.1, -0.3),
        };
        let f = Force {
            n: DVec3::new(-0.2, 0.4, 1.0),
            f: DVec3::new(5.0, -1.0, 2.0),
        };
        // (X m) . f_child == m . (X^T f_child)
        let lhs = x.apply_motion(&m).dot(&f);
        let rhs = m.dot(&x.apply_force_transpose(&f));
        assert!((lhs - rhs).abs() < 1e-12);
        // Kinetic energy of a body is the same in either frame.
        let body = Inertia::from_com(
            3.0,
            DVec3::new(0.05, 0.02, -0.1),
            DMat3::from_diagonal(DVec3::new(0.02, 0.03, 0.01)),
        );
        let child_v = x.apply_motion(&m);
        let e_child = child_v.dot(&body.mul_motion(&child_v));
        let e_parent = m.dot(&body.to_parent(&x).mul_motion(&m));
        assert!(
            (e_child - e_parent).abs() < 1e-12,
            "{e_child} vs {e_parent}"
        );
    }
}
