//! The process model's covariance map P -> F P F^T (Eq. 8.9 without Q), from the model's
//! structure instead of from propagated sigma points.
//!
//! Once [`Process::prepare`] has fixed M, the load and the friction regimes at the mean, one
//! implicit step of length h is affine (Section 8.2.3): with r the free joints' new rates,
//!
//! - r = A^-1 (M/h theta_dot + d_delta theta_delta + d_m omega_m + const), A = M/h + D over the
//!   free joints (held joints: r = 0), so r = K x with K = A^-1 V;
//! - every other new state is its own joint's old states and its own joint's r:
//!   omega_m' = alpha omega_m + beta theta_delta + b r, theta_delta' = theta_delta + h (omega_m' -
//!   G r), theta_dot' = r, theta' = theta + h r.
//!
//! So x' = D x + B r + c with D block-diagonal per joint and B one entry per state, and
//!
//!   F P F^T = D P D^T + B Z + Z^T B^T + B S B^T,  W = K P, Z = W D^T, S = W K^T,
//!
//! where W needs V P (17 rows of 19 non-zeros) and two triangular solves with the factor that
//! `prepare` already made. That is about 90 000 multiply-adds per implicit step against 310 000
//! for the sigma points (the Cholesky factor of P, 69 propagated points and the sum of their
//! outer products), for the same matrix: the unscented transform of an affine map is exact,
//! 2 w_1 (n + lambda) sum_i (F L e_i)(F L e_i)^T = F L L^T F^T (Eq. 8.6, 8.9). Tests check the
//! two against each other.

use super::{ANGLE, Actuated, MOTOR_RATE, N, Process, RATE, STATES, TORSION};
use crate::estimator::axpy;
use alloc::vec::Vec;
use nalgebra::DMatrix;

/// The per-joint coefficients of one implicit step's linear part (see the module's text).
struct StepTerms {
    /// omega_m' = alpha omega_m + beta theta_delta + b r (+ const).
    alpha: Actuated,
    beta: Actuated,
    b: Actuated,
    /// The joint equation's right-hand side: d_delta theta_delta + d_m omega_m (+ M/h theta_dot).
    d_torsion: Actuated,
    d_motor: Actuated,
    /// Each state's coefficient on its joint's new rate r (B), state by state.
    rate_gain: [f64; STATES],
}

impl Process {
    fn step_terms(&self) -> StepTerms {
        let h = self.h;
        let eta = self.cm.gear_efficiency;
        let k_g = self.cm.gear_stiffness;
        let mut t = StepTerms {
            alpha: [0.0; N],
            beta: [0.0; N],
            b: [0.0; N],
            d_torsion: [0.0; N],
            d_motor: [0.0; N],
            rate_gain: [0.0; STATES],
        };
        for a in 0..N {
            let d = &self.cm.drives[a];
            let g = d.gear_ratio;
            let inertia = self.inertia[a];
            t.alpha[a] = d.motor_inertia / h / inertia;
            t.beta[a] = -k_g / inertia;
            t.b[a] = self.c[a] * g / inertia;
            t.d_torsion[a] = eta * g * (k_g + self.c[a] * t.beta[a]);
            t.d_motor[a] = eta * g * self.c[a] * t.alpha[a];
            t.rate_gain[MOTOR_RATE + a] = t.b[a];
            t.rate_gain[TORSION + a] = h * (t.b[a] - g);
            t.rate_gain[ANGLE + a] = h;
            t.rate_gain[RATE + a] = 1.0;
        }
        t
    }

    /// F P F^T for the `substeps` implicit steps of one sample; `p` symmetric (its lower
    /// triangle is read).
    pub(super) fn structured_covariance(&self, p: &DMatrix<f64>) -> DMatrix<f64> {
        let terms = self.step_terms();
        let mut p = p.as_slice().to_vec();
        // Only the lower triangle is trusted: mirror it so that rows and columns agree.
        mirror_lower(&mut p);
        let mut next = Vec::with_capacity(p.len());
        for _ in 0..self.substeps {
            self.step_covariance(&p, &terms, &mut next);
            core::mem::swap(&mut p, &mut next);
        }
        DMatrix::from_vec(STATES, STATES, p)
    }

    /// One implicit step's F P F^T into `out`; `p` symmetric, n x n (row k is column k).
    fn step_covariance(&self, p: &[f64], t: &StepTerms, out: &mut Vec<f64>) {
        let n = STATES;
        let prow = |k: usize| &p[k * n..(k + 1) * n];
        let nf = self.free_count;
        // W = A^-1 V P, row i = Cov(r of free joint i, x).
        let mut w = Vec::with_capacity(nf * n);
        for &r in &self.free[..nf] {
            let (dt, dm) = (t.d_torsion[r], t.d_motor[r]);
            let start = w.len();
            w.extend(
                prow(TORSION + r)
                    .iter()
                    .zip(prow(MOTOR_RATE + r))
                    .map(|(pt, pm)| dt * pt + dm * pm),
            );
            for c in 0..N {
                axpy(&mut w[start..], self.m_h.a[r][c], prow(RATE + c));
            }
        }
        self.solve_rows(&mut w, n);
        let rate_cov = self.rate_covariance(&w, t);
        // Z = W D^T, per joint (zero rows for held joints).
        let mut z = zeros(N * n);
        for (i, &a) in self.free[..nf].iter().enumerate() {
            apply_d(
                &w[i * n..(i + 1) * n],
                &mut z[a * n..(a + 1) * n],
                t,
                self.h,
            );
        }
        // P D^T, the rows that D reads (motor rate, torsion, angle: the first three groups).
        let mut pd = zeros(RATE * n);
        for k in 0..RATE {
            apply_d(prow(k), &mut pd[k * n..(k + 1) * n], t, self.h);
        }
        // Row i of F P F^T (its lower triangle): D P D^T + B Z + Z^T B^T + B S B^T.
        out.clear();
        let h = self.h;
        for i in 0..n {
            let a = i % N;
            let (xm, xd) = (&pd[(MOTOR_RATE + a) * n..], &pd[(TORSION + a) * n..]);
            let (c_m, c_d) = match i / N {
                0 => (t.alpha[a], t.beta[a]),
                1 => (h * t.alpha[a], 1.0 + h * t.beta[a]),
                _ => (0.0, 0.0),
            };
            let start = out.len();
            match i / N {
                0 | 1 => out.extend(
                    xm[..=i]
                        .iter()
                        .zip(&xd[..=i])
                        .map(|(m, d)| c_m * m + c_d * d),
                ),
                2 => out.extend_from_slice(&pd[i * n..=i * n + i]),
                _ => out.extend(core::iter::repeat_n(0.0, i + 1)),
            }
            let row = &mut out[start..];
            let bi = t.rate_gain[i];
            let zi = &z[a * n..=a * n + i];
            // Per joint b of column j: Z^T's entry Z[b][i] and B S B^T's S[a][b] b_i, both
            // times b_j.
            let per_joint: Actuated = core::array::from_fn(|b| z[b * n + i] + bi * rate_cov[a][b]);
            // Column by column within each group of N states, so the loop runs over joints.
            for ((v, zj), gain) in row
                .chunks_mut(N)
                .zip(zi.chunks(N))
                .zip(t.rate_gain.chunks(N))
            {
                for (((v, zj), bj), pj) in v.iter_mut().zip(zj).zip(gain).zip(&per_joint) {
                    *v += bi * zj + bj * pj;
                }
            }
            out.extend(core::iter::repeat_n(0.0, n - i - 1));
        }
        mirror_lower_row_major(out);
    }

    /// S = W K^T = A^-1 (W V^T)^T, the covariance of the new joint rates, embedded in all
    /// joints (held ones: r = 0, no covariance) and made exactly symmetric.
    fn rate_covariance(&self, w: &[f64], t: &StepTerms) -> [[f64; N]; N] {
        let n = STATES;
        let nf = self.free_count;
        let mut s = zeros(nf * nf);
        for (k, &r) in self.free[..nf].iter().enumerate() {
            for i in 0..nf {
                let wi = &w[i * n..(i + 1) * n];
                let mut v = t.d_torsion[r] * wi[TORSION + r] + t.d_motor[r] * wi[MOTOR_RATE + r];
                for c in 0..N {
                    v += self.m_h.a[r][c] * wi[RATE + c];
                }
                // Row k of the right-hand side is column k of W V^T.
                s[k * nf + i] = v;
            }
        }
        self.solve_rows(&mut s, nf);
        let mut rate_cov = [[0.0; N]; N];
        for (i, &a) in self.free[..nf].iter().enumerate() {
            for (k, &b) in self.free[..nf].iter().enumerate() {
                rate_cov[a][b] = 0.5 * (s[i * nf + k] + s[k * nf + i]);
            }
        }
        rate_cov
    }

    /// Solves A X = R in place for the free joints' factor (A = L L^T), the rows of R being
    /// `len`-long right-hand sides laid one after the other (forward, then back substitution
    /// along each row; the loops over a row vectorise).
    fn solve_rows(&self, rows: &mut [f64], len: usize) {
        let l = &self.factor;
        let nf = self.free_count;
        for i in 0..nf {
            let (done, rest) = rows.split_at_mut(i * len);
            let ri = &mut rest[..len];
            for k in 0..i {
                axpy(ri, -l.a[i][k], &done[k * len..(k + 1) * len]);
            }
            let d = 1.0 / l.a[i][i];
            ri.iter_mut().for_each(|v| *v *= d);
        }
        for i in (0..nf).rev() {
            let (head, tail) = rows.split_at_mut((i + 1) * len);
            let ri = &mut head[i * len..];
            for k in i + 1..nf {
                axpy(ri, -l.a[k][i], &tail[(k - i - 1) * len..(k - i) * len]);
            }
            let d = 1.0 / l.a[i][i];
            ri.iter_mut().for_each(|v| *v *= d);
        }
    }
}

/// out = D v (v a state-long vector: D's per-joint rows applied to it).
fn apply_d(v: &[f64], out: &mut [f64], t: &StepTerms, h: f64) {
    for a in 0..N {
        let (vm, vd) = (v[MOTOR_RATE + a], v[TORSION + a]);
        out[MOTOR_RATE + a] = t.alpha[a] * vm + t.beta[a] * vd;
        out[TORSION + a] = h * t.alpha[a] * vm + (1.0 + h * t.beta[a]) * vd;
        out[ANGLE + a] = v[ANGLE + a];
        out[RATE + a] = 0.0;
    }
}

fn zeros(len: usize) -> Vec<f64> {
    Vec::from_iter(core::iter::repeat_n(0.0, len))
}

/// Copies the lower triangle of a column-major square matrix onto its upper one.
fn mirror_lower(m: &mut [f64]) {
    let n = STATES;
    for c in 0..n {
        for r in c + 1..n {
            m[r * n + c] = m[c * n + r];
        }
    }
}

/// Copies the lower triangle of a row-major square matrix onto its upper one (the result
/// reads the same column-major).
fn mirror_lower_row_major(m: &mut [f64]) {
    let n = STATES;
    for r in 0..n {
        for c in 0..r {
            m[c * n + r] = m[r * n + c];
        }
    }
}
