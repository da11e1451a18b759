//! ZMP preview control on the cart-table model (Kajita et al. 2003, "Biped walking pattern
//! generation by using preview control of zero-moment point"; the servo form with the integral
//! of the ZMP error of Katayama et al. 1985), one horizontal axis at a time.
//!
//! The cart-table model is the linear inverted pendulum seen from its ZMP: a CoM at constant
//! height z_c, driven by its jerk u, whose ZMP is p = c - (z_c / g) c'' (Eq. 2.9 with the
//! whole mass in one point at constant height and no angular momentum). Sampled at dt:
//!
//! ```text
//! x_{k+1} = A x_k + B u_k,  x = (c, c', c''),  p_k = C x_k
//! A = [1 dt dt^2/2; 0 1 dt; 0 0 1],  B = (dt^3/6, dt^2/2, dt),  C = (1, 0, -z_c / g)
//! ```
//!
//! The controller minimises sum Q_e (sum of e)^2 + R u^2 with e = p - p_ref, on the plant
//! augmented by the error's sum; its law is
//! `u_k = -G_i sum_{j<=k} e_j - G_x x_k - sum_{j=1..N} G_d(j) p_ref(k + j)`, with the gains
//! from the discrete Riccati equation. Why this planner and not DCM planning (Englsberger 2015):
//! it takes any ZMP reference (heel-to-toe paths, uneven step times, starting and stopping)
//! without a closed-form step model, and its ZMP tracking error is the check of the result.

use alloc::vec::Vec;
use nalgebra::{Matrix1x3, Matrix3, Matrix4, Matrix4x3, Vector3, Vector4};

/// The preview controller's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreviewSettings {
    /// Sample time [s].
    pub dt_s: f64,
    /// CoM height of the cart-table model [m].
    pub com_height_m: f64,
    /// Gravity [m/s^2].
    pub gravity_mps2: f64,
    /// Preview horizon [s] (Kajita: 1.6 s; the gains vanish after about 1.2 s at z_c = 0.8 m).
    pub preview_s: f64,
    /// Weight of the ZMP error's sum.
    pub q_error: f64,
    /// Weight of the jerk (Kajita: 1e-6 with Q_e = 1).
    pub r_jerk: f64,
}

/// The controller's gains.
#[derive(Clone, Debug, PartialEq)]
pub struct PreviewGains {
    /// On the ZMP error's sum.
    pub g_i: f64,
    /// On the state (c, c', c'').
    pub g_x: [f64; 3],
    /// On the reference j samples ahead, j = 1..N (index j - 1).
    pub g_d: Vec<f64>,
    a: Matrix3<f64>,
    b: Vector3<f64>,
    c: Matrix1x3<f64>,
}

/// Why no gains: the Riccati iteration did not settle, or a setting is out of range.
#[derive(Clone, Debug, PartialEq)]
pub struct PreviewError(pub &'static str);

/// Iterations of the discrete Riccati equation at most, and its relative tolerance.
const RICCATI_ITERATIONS: usize = 20_000;
const RICCATI_TOLERANCE: f64 = 1e-11;

impl PreviewGains {
    /// The gains for `s` (the discrete Riccati equation solved by iteration).
    pub fn new(s: &PreviewSettings) -> Result<Self, PreviewError> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !(ok(s.dt_s) && ok(s.com_height_m) && ok(s.gravity_mps2) && ok(s.preview_s)) {
            return Err(PreviewError(
                "dt, CoM height, gravity and preview must be > 0",
            ));
        }
        if !(ok(s.q_error) && ok(s.r_jerk)) {
            return Err(PreviewError("the weights Q_e and R must be > 0"));
        }
        let dt = s.dt_s;
        let a = Matrix3::new(1.0, dt, dt * dt / 2.0, 0.0, 1.0, dt, 0.0, 0.0, 1.0);
        let b = Vector3::new(dt * dt * dt / 6.0, dt * dt / 2.0, dt);
        let c = Matrix1x3::new(1.0, 0.0, -s.com_height_m / s.gravity_mps2);
        // The plant augmented by the error's sum: X = (sum e, x).
        let ca = c * a;
        let cb = (c * b)[0];
        let mut at = Matrix4::zeros();
        at[(0, 0)] = 1.0;
        at.fixed_view_mut::<1, 3>(0, 1).copy_from(&ca);
        at.fixed_view_mut::<3, 3>(1, 1).copy_from(&a);
        let bt = Vector4::new(cb, b[0], b[1], b[2]);
        let it = Vector4::new(1.0, 0.0, 0.0, 0.0);
        let mut ft = Matrix4x3::zeros();
        ft.fixed_view_mut::<1, 3>(0, 0).copy_from(&ca);
        ft.fixed_view_mut::<3, 3>(1, 0).copy_from(&a);
        let mut q = Matrix4::zeros();
        q[(0, 0)] = s.q_error;
        let k = riccati(&at, &bt, &q, s.r_jerk)?;
        let scale = 1.0 / (s.r_jerk + (bt.transpose() * k * bt)[0]);
        let g_i = scale * (bt.transpose() * k * it)[0];
        let gx = scale * (bt.transpose() * k * ft);
        let ac = at - bt * (scale * (bt.transpose() * k * at));
        let n = libm::round(s.preview_s / dt).max(1.0) as usize;
        let mut g_d = Vec::with_capacity(n);
        g_d.push(-g_i);
        let mut x = -(ac.transpose() * k * it);
        for _ in 1..n {
            g_d.push(scale * (bt.transpose() * x)[0]);
            x = ac.transpose() * x;
        }
        Ok(Self {
            g_i,
            g_x: [gx[0], gx[1], gx[2]],
            g_d,
            a,
            b,
            c,
        })
    }

    /// Tracks the ZMP reference `p_ref` (one value per sample; the last one holds beyond the
    /// end) from the state `x0` = (c, c', c''): per sample the state and the model's ZMP.
    ///
    /// It works relative to the first reference value (and adds it back), so a reference
    /// that holds still asks for no jerk: the truncated preview's gains do not sum exactly to
    /// the state gain's, which in absolute coordinates would kick the cart by the reference's
    /// distance from the origin.
    pub fn track(&self, x0: [f64; 3], p_ref: &[f64]) -> Vec<CartSample> {
        let origin = p_ref.first().copied().unwrap_or(0.0);
        let reference = |k: usize| p_ref[k.min(p_ref.len().saturating_sub(1))] - origin;
        let mut x = Vector3::new(x0[0] - origin, x0[1], x0[2]);
        let mut error_sum = 0.0;
        let mut out = Vec::with_capacity(p_ref.len());
        for k in 0..p_ref.len() {
            let p = (self.c * x)[0];
            out.push(CartSample {
                com: [x[0] + origin, x[1], x[2]],
                zmp: p + origin,
            });
            error_sum += p - reference(k);
            let preview: f64 = self
                .g_d
                .iter()
                .enumerate()
                .map(|(j, g)| g * reference(k + j + 1))
                .sum();
            let u = -self.g_i * error_sum
                - (self.g_x[0] * x[0] + self.g_x[1] * x[1] + self.g_x[2] * x[2])
                - preview;
            x = self.a * x + self.b * u;
        }
        out
    }
}

/// One sample of the cart-table model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartSample {
    /// CoM position, velocity, acceleration [m, m/s, m/s^2].
    pub com: [f64; 3],
    /// The model's ZMP [m].
    pub zmp: f64,
}

/// The discrete Riccati equation's stabilising solution by iteration (value iteration from Q).
fn riccati(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    q: &Matrix4<f64>,
    r: f64,
) -> Result<Matrix4<f64>, PreviewError> {
    let mut k = *q;
    for _ in 0..RICCATI_ITERATIONS {
        let kb = k * b;
        let s = r + (b.transpose() * kb)[0];
        let next = q + a.transpose() * k * a - a.transpose() * kb * (kb.transpose() * a) / s;
        let change = (next - k).norm();
        k = next;
        if !k.iter().all(|v| v.is_finite()) {
            break;
        }
        if change <= RICCATI_TOLERANCE * k.norm() {
            return Ok(k);
        }
    }
    Err(PreviewError("the Riccati iteration did not settle"))
}
