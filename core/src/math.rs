//! Rotations about the principal axes (Eq. 5.2-5.4) and rigid poses.
//!
//! Every joint of AAU-BOT1 turns about one of x, y, z of its frame, and all joint frames are
//! aligned with the body frame at the zero pose (Section 5.2.2), so an elementary rotation is all
//! the kinematics needs. `libm` computes every sine and cosine (same numbers on every target).

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// A principal axis of a joint frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// Roll axis (forward).
    X,
    /// Pitch axis (left).
    Y,
    /// Yaw axis (up).
    Z,
}

impl Axis {
    /// The unit vector of the axis.
    pub fn unit(self) -> DVec3 {
        match self {
            Axis::X => DVec3::X,
            Axis::Y => DVec3::Y,
            Axis::Z => DVec3::Z,
        }
    }

    /// Name as used in exports and reports (`"x"`, `"y"`, `"z"`).
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }
}

/// Sine and cosine of `angle_rad`, from libm. Zero, common for joints that hold still (toes,
/// hip and waist yaw in the gait), skips the call; libm gives the same (0, 1) for it.
#[inline]
pub fn sin_cos(angle_rad: f64) -> (f64, f64) {
    if angle_rad == 0.0 {
        (0.0, 1.0)
    } else {
        libm::sincos(angle_rad)
    }
}

/// The rotation matrix about `axis` by the angle whose cosine is `c` and sine is `s`
/// (Eq. 5.2 for x, 5.3 for y, 5.4 for z).
#[inline]
pub fn rotation_cs(axis: Axis, c: f64, s: f64) -> DMat3 {
    match axis {
        Axis::X => DMat3::from_cols(DVec3::X, DVec3::new(0.0, c, s), DVec3::new(0.0, -s, c)),
        Axis::Y => DMat3::from_cols(DVec3::new(c, 0.0, -s), DVec3::Y, DVec3::new(s, 0.0, c)),
        Axis::Z => DMat3::from_cols(DVec3::new(c, s, 0.0), DVec3::new(-s, c, 0.0), DVec3::Z),
    }
}

/// The rotation matrix about `axis` by `angle_rad` (Eq. 5.2-5.4).
#[inline]
pub fn rotation(axis: Axis, angle_rad: f64) -> DMat3 {
    let (s, c) = sin_cos(angle_rad);
    rotation_cs(axis, c, s)
}

/// `m * rotation_cs(axis, c, s)`, computed on the two columns that change (12 flops instead of 45).
#[inline]
pub fn post_rotate(m: &DMat3, axis: Axis, c: f64, s: f64) -> DMat3 {
    let (a, b, k) = (m.x_axis, m.y_axis, m.z_axis);
    match axis {
        Axis::X => DMat3::from_cols(a, b * c + k * s, k * c - b * s),
        Axis::Y => DMat3::from_cols(a * c - k * s, b, a * s + k * c),
        Axis::Z => DMat3::from_cols(a * c + b * s, b * c - a * s, k),
    }
}

/// A rigid pose: a rotation and the position of the frame origin, both in the parent frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Orientation of the frame in the parent frame.
    pub rotation: DMat3,
    /// Origin of the frame in the parent frame [m].
    pub translation: DVec3,
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    /// The identity pose.
    pub const IDENTITY: Pose = Pose {
        rotation: DMat3::IDENTITY,
        translation: DVec3::ZERO,
    };

    /// A pose from a rotation and a translation.
    pub fn new(rotation: DMat3, translation: DVec3) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// Maps a point given in this frame to the parent frame.
    #[inline]
    pub fn transform_point(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.translation
    }

    /// Maps a point given in the parent frame into this frame.
    #[inline]
    pub fn inverse_transform_point(&self, p: DVec3) -> DVec3 {
        self.rotation.transpose() * (p - self.translation)
    }

    /// The inverse pose.
    pub fn inverse(&self) -> Pose {
        let rt = self.rotation.transpose();
        Pose::new(rt, -(rt * self.translation))
    }

    /// `self * other`: `other` is given in this frame.
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose::new(
            self.rotation * other.rotation,
            self.transform_point(other.translation),
        )
    }
}

/// Roll-pitch-yaw rotation `Rz(yaw) * Ry(pitch) * Rx(roll)`.
pub fn rotation_rpy(roll: f64, pitch: f64, yaw: f64) -> DMat3 {
    rotation(Axis::Z, yaw) * rotation(Axis::Y, pitch) * rotation(Axis::X, roll)
}

/// Largest absolute element difference between two matrices.
pub fn max_abs_diff(a: &DMat3, b: &DMat3) -> f64 {
    let d = *a - *b;
    d.x_axis
        .abs()
        .max(d.y_axis.abs())
        .max(d.z_axis.abs())
        .max_element()
}

/// 6 x 6 algebra for the force-torque sensors (Appendix A): a calibration matrix and its
/// inverse, the least-squares fit of Eq. (A.2).
/// A 6 x 6 matrix, rows of columns: `m[row][col]`.
pub type Mat6 = [[f64; 6]; 6];
/// A 6-vector: Fx, Fy, Fz, Mx, My, Mz or six strain signals.
pub type Vec6 = [f64; 6];

/// `m v` for a 6 x 6 matrix.
pub fn mat_vec(m: &Mat6, v: &Vec6) -> Vec6 {
    core::array::from_fn(|r| (0..6).map(|c| m[r][c] * v[c]).sum())
}

/// A matrix that cannot be inverted (the load cases do not excite all six axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Singular;

impl core::fmt::Display for Singular {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("matrix is singular: the measurements do not span all six axes")
    }
}

/// Inverse of a 6 x 6 matrix by Gauss-Jordan elimination with partial pivoting.
pub fn invert(m: &Mat6) -> Result<Mat6, Singular> {
    let mut a = *m;
    let mut inv: Mat6 =
        core::array::from_fn(|r| core::array::from_fn(|c| if r == c { 1.0 } else { 0.0 }));
    let scale = m.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
    if !(scale > 0.0 && scale.is_finite()) {
        return Err(Singular);
    }
    for col in 0..6 {
        let piv = (col..6)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap_or(col);
        if !(a[piv][col].abs() > 1e-12 * scale) {
            return Err(Singular);
        }
        a.swap(col, piv);
        inv.swap(col, piv);
        let p = a[col][col];
        for k in 0..6 {
            a[col][k] /= p;
            inv[col][k] /= p;
        }
        for r in 0..6 {
            if r != col {
                let f = a[r][col];
                for k in 0..6 {
                    a[r][k] -= f * a[col][k];
                    inv[r][k] -= f * inv[col][k];
                }
            }
        }
    }
    Ok(inv)
}

/// Least-squares calibration matrix, Eq. (A.2): C = F V^T (V V^T)^-1 from `m` pairs of applied
/// wrench F and zero-corrected strain V.
pub fn least_squares(wrenches: &[Vec6], strains: &[Vec6]) -> Result<Mat6, Singular> {
    let mut fvt = [[0.0; 6]; 6];
    let mut vvt = [[0.0; 6]; 6];
    for (f, v) in wrenches.iter().zip(strains) {
        for r in 0..6 {
            for c in 0..6 {
                fvt[r][c] += f[r] * v[c];
                vvt[r][c] += v[r] * v[c];
            }
        }
    }
    let inv = invert(&vvt)?;
    Ok(core::array::from_fn(|r| {
        core::array::from_fn(|c| (0..6).map(|k| fvt[r][k] * inv[k][c]).sum())
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elementary_rotations_match_eq_5_2_to_5_4() {
        let (s, c) = libm::sincos(0.3);
        let rx = rotation(Axis::X, 0.3);
        // Eq. (5.2): row 2 = [0 c -s], row 3 = [0 s c].
        assert_eq!(rx.row(1), DVec3::new(0.0, c, -s));
        assert_eq!(rx.row(2), DVec3::new(0.0, s, c));
        let ry = rotation(Axis::Y, 0.3);
        // Eq. (5.3): row 1 = [c 0 s], row 3 = [-s 0 c].
        assert_eq!(ry.row(0), DVec3::new(c, 0.0, s));
        assert_eq!(ry.row(2), DVec3::new(-s, 0.0, c));
        let rz = rotation(Axis::Z, 0.3);
        // Eq. (5.4): row 1 = [c -s 0], row 2 = [s c 0].
        assert_eq!(rz.row(0), DVec3::new(c, -s, 0.0));
        assert_eq!(rz.row(1), DVec3::new(s, c, 0.0));
    }

    #[test]
    fn post_rotate_equals_full_product() {
        let m = rotation_rpy(0.3, -0.7, 1.1);
        for axis in [Axis::X, Axis::Y, Axis::Z] {
            let (s, c) = libm::sincos(0.9);
            let fast = post_rotate(&m, axis, c, s);
            let full = m * rotation_cs(axis, c, s);
            assert!(max_abs_diff(&fast, &full) < 1e-15, "{axis:?}");
        }
    }

    #[test]
    fn counter_clockwise_positive() {
        // Section 2.1: positive rotations are counter-clockwise; yaw by +90 deg turns x into y.
        let r = rotation(Axis::Z, core::f64::consts::FRAC_PI_2);
        assert!((r * DVec3::X - DVec3::Y).length() < 1e-15);
        // Pitch by +90 deg turns z into x.
        let r = rotation(Axis::Y, core::f64::consts::FRAC_PI_2);
        assert!((r * DVec3::Z - DVec3::X).length() < 1e-15);
    }

    #[test]
    fn pose_inverse_round_trip() {
        let p = Pose::new(rotation_rpy(0.1, 0.2, 0.3), DVec3::new(1.0, -2.0, 0.5));
        let q = DVec3::new(0.3, 0.4, -0.2);
        let back = p.inverse().transform_point(p.transform_point(q));
        assert!((back - q).length() < 1e-15);
        assert!((p.inverse_transform_point(p.transform_point(q)) - q).length() < 1e-15);
    }
}
