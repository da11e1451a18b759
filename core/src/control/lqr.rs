//! Continuous-time LQR (MATLAB's `lqr`, used by Section 6.3.1): the stabilising solution P of
//! the algebraic Riccati equation A^T P + P A - P B R^-1 B^T P + Q = 0 and the gain
//! K = R^-1 B^T P (u = -K x).
//!
//! Method: the matrix sign function of the Hamiltonian H = [[A, -B R^-1 B^T], [-Q, -A^T]]
//! (Newton's iteration Z <- (c Z + (c Z)^-1) / 2 with determinant scaling c). The stable
//! invariant subspace of H is the null space of sign(H) + I, spanned by [I; P]; P follows by
//! least squares. No initial stabilising gain is needed (Kleinman's iteration would need one),
//! and for the small systems of the posture controller it converges in about ten iterations.

use alloc::format;
use alloc::string::String;
use nalgebra::DMatrix;

/// Why no LQR gain exists.
#[derive(Clone, Debug, PartialEq)]
pub enum LqrError {
    /// Sizes do not agree.
    Dimension(String),
    /// R is not positive definite, or a matrix is not finite.
    BadWeights(String),
    /// No stabilising solution (not stabilisable / detectable): the iteration failed.
    NoSolution(String),
}

impl core::fmt::Display for LqrError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LqrError::Dimension(s) => write!(f, "LQR: {s}"),
            LqrError::BadWeights(s) => write!(f, "LQR: {s}"),
            LqrError::NoSolution(s) => write!(f, "LQR: no stabilising solution ({s})"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for LqrError {}

/// The stabilising solution P of the continuous algebraic Riccati equation.
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LqrError> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n || b.nrows() != n || q.shape() != (n, n) || r.shape() != (m, m) {
        return Err(LqrError::Dimension(format!(
            "A {:?}, B {:?}, Q {:?}, R {:?}",
            a.shape(),
            b.shape(),
            q.shape(),
            r.shape()
        )));
    }
    if !(a.iter().chain(b.iter()).chain(q.iter()).chain(r.iter())).all(|v| v.is_finite()) {
        return Err(LqrError::BadWeights("a matrix is not finite".into()));
    }
    let r_inv = r
        .clone()
        .cholesky()
        .ok_or_else(|| LqrError::BadWeights("R is not positive definite".into()))?
        .inverse();
    let s = b * &r_inv * b.transpose();
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&s));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let mut converged = false;
    for _ in 0..100 {
        let lu = z.clone().lu();
        let det = lu.determinant().abs();
        let zi = lu.try_inverse().ok_or_else(|| {
            LqrError::NoSolution("the Hamiltonian has eigenvalues on the imaginary axis".into())
        })?;
        // Determinant scaling speeds up the first iterations.
        let c = if det > 0.0 && det.is_finite() {
            libm::pow(det, -1.0 / (2.0 * n as f64))
        } else {
            1.0
        };
        let next = (&z * c + zi / c) * 0.5;
        let change = (&next - &z).norm();
        let size = next.norm();
        z = next;
        if !(size.is_finite()) {
            return Err(LqrError::NoSolution("the sign iteration diverged".into()));
        }
        if change <= 1e-13 * size {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(LqrError::NoSolution(
            "the sign iteration did not converge".into(),
        ));
    }
    // [W12; W22 + I] P = -[W11 + I; W21].
    let mut lhs = DMatrix::zeros(2 * n, n);
    let mut rhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(z.view((n, n), (n, n)) + DMatrix::identity(n, n)));
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(z.view((0, 0), (n, n)) + DMatrix::identity(n, n))));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-z.view((n, 0), (n, n))));
    let normal = lhs.transpose() * &lhs;
    let p = normal
        .cholesky()
        .ok_or_else(|| {
            LqrError::NoSolution("the stable subspace is degenerate (not stabilisable?)".into())
        })?
        .solve(&(lhs.transpose() * rhs));
    let p = (&p + p.transpose()) * 0.5;
    let residual = a.transpose() * &p + &p * a - &p * &s * &p + q;
    let scale = 1.0 + q.norm() + (a.transpose() * &p).norm();
    if !(residual.norm() <= 1e-8 * scale) {
        return Err(LqrError::NoSolution(format!(
            "Riccati residual {:.1e}",
            residual.norm()
        )));
    }
    Ok(p)
}

/// The LQR gain K = R^-1 B^T P of u = -K x.
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LqrError> {
    let p = care(a, b, q, r)?;
    let r_inv = r
        .clone()
        .cholesky()
        .ok_or_else(|| LqrError::BadWeights("R is not positive definite".into()))?
        .inverse();
    Ok(r_inv * b.transpose() * p)
}

/// Gains of one joint's LQR with integral action, Eq. (6.2)-(6.6): the decoupled double
/// integrator theta_ddot = v extended by x_i = integral of (theta - theta_ref).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointGains {
    /// On the angle error [1/s^2].
    pub kp: f64,
    /// On the rate error [1/s].
    pub kd: f64,
    /// On the integrated angle error [1/s^3].
    pub ki: f64,
}

/// The LQR weights of one joint: Q = diag(angle, rate, integral), R = effort.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointWeights {
    /// Q on the angle [1/rad^2].
    pub angle: f64,
    /// Q on the rate [1/(rad/s)^2].
    pub rate: f64,
    /// Q on the integrated angle [1/(rad s)^2].
    pub integral: f64,
    /// R on the acceleration command [1/(rad/s^2)^2].
    pub effort: f64,
}

/// The gains of Eq. (6.4) for one joint from its weights.
pub fn joint_gains(w: &JointWeights) -> Result<JointGains, LqrError> {
    let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
    let b = DMatrix::from_row_slice(3, 1, &[0.0, 1.0, 0.0]);
    if !(w.angle >= 0.0 && w.rate >= 0.0 && w.integral >= 0.0) {
        return Err(LqrError::BadWeights(format!(
            "state weights must be >= 0, got {w:?}"
        )));
    }
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(alloc::vec![
        w.angle, w.rate, w.integral
    ]));
    let r = DMatrix::from_element(1, 1, w.effort);
    let k = lqr(&a, &b, &q, &r)?;
    Ok(JointGains {
        kp: k[(0, 0)],
        kd: k[(0, 1)],
        ki: k[(0, 2)],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_double_integrator_matches_its_analytic_solution() {
        // x_ddot = u, Q = diag(q1, q2), R = r: K = [sqrt(q1/r), sqrt((q2 + 2 sqrt(q1 r)) / r)].
        for (q1, q2, r) in [
            (1.0, 0.0, 1.0),
            (100.0, 3.0, 0.5),
            (2500.0, 10.0, 1.0),
            (1e-2, 1e2, 1e-3),
        ] {
            let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
            let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
            let q = DMatrix::from_row_slice(2, 2, &[q1, 0.0, 0.0, q2]);
            let rm = DMatrix::from_element(1, 1, r);
            let k = lqr(&a, &b, &q, &rm).unwrap();
            let k1 = libm::sqrt(q1 / r);
            let k2 = libm::sqrt((q2 + 2.0 * libm::sqrt(q1 * r)) / r);
            assert!((k[(0, 0)] - k1).abs() < 1e-9 * (1.0 + k1), "{k} vs {k1}");
            assert!((k[(0, 1)] - k2).abs() < 1e-9 * (1.0 + k2), "{k} vs {k2}");
            let p = care(&a, &b, &q, &rm).unwrap();
            let p12 = libm::sqrt(q1 * r);
            assert!((p[(0, 1)] - p12).abs() < 1e-9 * (1.0 + p12));
        }
    }

    #[test]
    fn the_integral_action_closed_loop_is_stable_and_weights_are_checked() {
        let g = joint_gains(&JointWeights {
            angle: 2500.0,
            rate: 10.0,
            integral: 5000.0,
            effort: 1.0,
        })
        .unwrap();
        assert!(g.kp > 0.0 && g.kd > 0.0 && g.ki > 0.0, "{g:?}");
        // Characteristic polynomial s^3 + kd s^2 + kp s + ki: Routh-Hurwitz kd kp > ki.
        assert!(g.kd * g.kp > g.ki, "{g:?}");
        // Zero effort weight or NaN is refused with a reason.
        for bad in [0.0, f64::NAN, -1.0] {
            let e = joint_gains(&JointWeights {
                angle: 1.0,
                rate: 1.0,
                integral: 1.0,
                effort: bad,
            });
            assert!(matches!(e, Err(LqrError::BadWeights(_))), "{bad}: {e:?}");
        }
        // A system that cannot be stabilised (an unstable mode B does not reach).
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let e = lqr(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1));
        assert!(matches!(e, Err(LqrError::NoSolution(_))), "{e:?}");
    }
}
