//! Joint friction with stick-slip for coupled joints (Section 5.3.2).
//!
//! Per joint, Eq. (5.21): viscous + Coulomb while moving, stiction up to tau_c + tau_s at rest.
//! Because the joints are coupled through the mass matrix, whether a joint at rest stays at rest
//! depends on the others; the thesis's procedure decides it through M^-1:
//! 1. joints moving in the same direction as at the previous sample get viscous + Coulomb friction;
//! 2. the acceleration of the torques known so far, theta_ddot_t = M^-1 (tau_j - tau_l - tau_f);
//! 3. the friction that would hold the other joints still: (M^-1[U,U])^-1 theta_ddot_t[U];
//! 4. a joint whose holding friction exceeds tau_c + tau_s breaks away (friction tau_c + tau_s,
//!    against the holding torque's sign) or, if it was reversing, keeps moving (viscous + Coulomb);
//!    the others are held;
//! 5. theta_ddot = M^-1 (tau_j - tau_l - tau_f).
//!
//! The thesis's pseudo code gives a breaking-away joint `sign(theta_dot)(tau_c + tau_s)`, which is
//! zero for a joint at rest; the sign that makes the joint move against its friction is the
//! holding torque's, which we use (documented in docs/model.md).

use super::{DofMatrix, MAX_DOF};

/// Friction coefficients of one joint (joint side).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointFriction {
    /// Viscous mu [Nm/(rad/s)].
    pub viscous: f64,
    /// Coulomb tau_c [Nm].
    pub coulomb: f64,
    /// Stiction above Coulomb, tau_s [Nm].
    pub stiction: f64,
}

fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Step 1: viscous + Coulomb friction of the joints moving on in the same direction; the others
/// are marked undecided (friction 0 for now).
fn moving_friction(
    n: usize,
    qd_prev: &[f64],
    qd: &[f64],
    coeffs: &[JointFriction],
    tau_f: &mut [f64],
) -> [bool; MAX_DOF] {
    let mut undecided = [false; MAX_DOF];
    for i in 0..n {
        let c = &coeffs[i];
        if qd[i] != 0.0 && sign(qd[i]) == sign(qd_prev[i]) {
            tau_f[i] = sign(qd[i]) * c.coulomb + qd[i] * c.viscous;
        } else {
            tau_f[i] = 0.0;
            undecided[i] = true;
        }
    }
    undecided
}

/// Step 4 for one undecided joint with holding friction `h`: break away (against `h`), keep
/// reversing (viscous + Coulomb), or hold.
fn decide(h: f64, limit: f64, qd: f64, c: &JointFriction) -> f64 {
    if h.abs() > limit {
        if qd == 0.0 {
            sign(h) * limit
        } else {
            sign(qd) * c.coulomb + qd * c.viscous
        }
    } else {
        h
    }
}

/// Solves `a x = b` (size `n`, dense, partial pivoting) in place; `false` if singular.
fn solve_dense(a: &mut [[f64; MAX_DOF]; MAX_DOF], b: &mut [f64; MAX_DOF], n: usize) -> bool {
    for col in 0..n {
        let piv = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap_or(col);
        if !(a[piv][col].abs() > 1e-300) {
            return false;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for r in col + 1..n {
            let f = a[r][col] / a[col][col];
            for k in col..n {
                a[r][k] -= f * a[col][k];
            }
            b[r] -= f * b[col];
        }
    }
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * b[k]).sum();
        b[r] = (b[r] - s) / a[r][r];
    }
    true
}

/// The friction torques and accelerations of the coupled stick-slip procedure. `minv` is M^-1,
/// `qd_prev` and `qd` the joint rates at the previous and this sample, `tau_j` the drive torques,
/// `tau_l` the load torques V + G (Eq. 5.19). Writes `tau_f` and `qdd`.
pub fn coupled_friction(
    minv: &DofMatrix,
    qd_prev: &[f64],
    qd: &[f64],
    tau_j: &[f64],
    tau_l: &[f64],
    coeffs: &[JointFriction],
    tau_f: &mut [f64],
    qdd: &mut [f64],
) {
    let n = minv.n;
    // 1. Joints moving on in the same direction.
    let undecided = moving_friction(n, qd_prev, qd, coeffs, tau_f);
    // 2. Acceleration of the torques known so far.
    let net: [f64; MAX_DOF] = core::array::from_fn(|i| {
        if i < n {
            tau_j[i] - tau_l[i] - tau_f[i]
        } else {
            0.0
        }
    });
    let mut acc = [0.0; MAX_DOF];
    minv.mul_vec(&net, &mut acc);
    // 3. Friction that holds the undecided joints still.
    let idx: heapless_list::List = heapless_list::List::from_mask(&undecided, n);
    let mut a = [[0.0; MAX_DOF]; MAX_DOF];
    let mut hold = [0.0; MAX_DOF];
    for (r, &i) in idx.iter().enumerate() {
        for (c, &k) in idx.iter().enumerate() {
            a[r][c] = minv.a[i][k];
        }
        hold[r] = acc[i];
    }
    let solved = solve_dense(&mut a, &mut hold, idx.len());
    // 4. Break away, keep reversing, or hold.
    for (r, &i) in idx.iter().enumerate() {
        let c = &coeffs[i];
        let limit = c.coulomb + c.stiction;
        let h = if solved {
            hold[r]
        } else {
            f64::INFINITY * sign(acc[i])
        };
        tau_f[i] = decide(h, limit, qd[i], c);
    }
    // 5. Accelerations.
    let net: [f64; MAX_DOF] = core::array::from_fn(|i| {
        if i < n {
            tau_j[i] - tau_l[i] - tau_f[i]
        } else {
            0.0
        }
    });
    minv.mul_vec(&net, qdd);
}

/// A small index list without allocation.
mod heapless_list {
    use super::MAX_DOF;

    /// Up to [`MAX_DOF`] indices.
    pub struct List {
        idx: [usize; MAX_DOF],
        len: usize,
    }

    impl List {
        /// The indices `i < n` where `mask[i]`.
        pub fn from_mask(mask: &[bool; MAX_DOF], n: usize) -> Self {
            let mut l = Self {
                idx: [0; MAX_DOF],
                len: 0,
            };
            for (i, m) in mask.iter().enumerate().take(n) {
                if *m {
                    l.idx[l.len] = i;
                    l.len += 1;
                }
            }
            l
        }

        /// The indices.
        pub fn iter(&self) -> core::slice::Iter<'_, usize> {
            self.idx[..self.len].iter()
        }

        /// How many.
        pub fn len(&self) -> usize {
            self.len
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_thesis_worked_example() {
        // Section 5.3.2: three joints, joint 1 driven and speeding up, joint 2 reversing, joint 3
        // at rest; tau_c = 3, mu = 1 (tau_s: Appendix C's 1 Nm, not reached here).
        let mut minv = DofMatrix::zeros(3);
        minv.a[0][..3].copy_from_slice(&[1.5, -0.5, 0.5]);
        minv.a[1][..3].copy_from_slice(&[-0.5, 1.5, 0.5]);
        minv.a[2][..3].copy_from_slice(&[0.5, 0.5, 1.5]);
        let c = [JointFriction {
            viscous: 1.0,
            coulomb: 3.0,
            stiction: 1.0,
        }; 3];
        let (mut tau_f, mut qdd) = ([0.0; 3], [0.0; 3]);
        coupled_friction(
            &minv,
            &[0.05, 0.01, 0.0],
            &[0.1, -0.01, 0.0],
            &[4.5, 0.0, 0.0],
            &[1.0, 1.0, 1.0],
            &c,
            &mut tau_f,
            &mut qdd,
        );
        let expect_f = [3.1, -1.2, -0.8];
        let expect_a = [0.4, 0.0, 0.0];
        for i in 0..3 {
            assert!((tau_f[i] - expect_f[i]).abs() < 1e-12, "tau_f {tau_f:?}");
            assert!((qdd[i] - expect_a[i]).abs() < 1e-12, "qdd {qdd:?}");
        }
    }

    #[test]
    fn a_joint_breaks_away_against_its_driving_torque() {
        let mut minv = DofMatrix::zeros(1);
        minv.a[0][0] = 2.0;
        let c = [JointFriction {
            viscous: 1.0,
            coulomb: 3.0,
            stiction: 1.0,
        }];
        let (mut tau_f, mut qdd) = ([0.0], [0.0]);
        // 3.5 Nm at rest: held (friction 3.5, no acceleration).
        coupled_friction(
            &minv,
            &[0.0],
            &[0.0],
            &[3.5],
            &[0.0],
            &c,
            &mut tau_f,
            &mut qdd,
        );
        assert_eq!((tau_f[0], qdd[0]), (3.5, 0.0));
        // 6 Nm: breaks away, friction tau_c + tau_s = 4 against it, acceleration 2 * (6 - 4).
        coupled_friction(
            &minv,
            &[0.0],
            &[0.0],
            &[6.0],
            &[0.0],
            &c,
            &mut tau_f,
            &mut qdd,
        );
        assert_eq!((tau_f[0], qdd[0]), (4.0, 4.0));
        coupled_friction(
            &minv,
            &[0.0],
            &[0.0],
            &[-6.0],
            &[0.0],
            &c,
            &mut tau_f,
            &mut qdd,
        );
        assert_eq!((tau_f[0], qdd[0]), (-4.0, -4.0));
    }
}

/// [`coupled_friction`] from M itself instead of M^-1, for the plant's step. The holding friction
/// of step 3 is computed through the Schur complement: with the undecided joints U held still,
/// the other coordinates F move by M_FF a_F = r_F, and the friction that holds U is
/// tau_hold = r_U - M_UF a_F, the same value as (M^-1[U,U])^-1 theta_ddot_t[U] (tested), at the
/// cost of one Cholesky factorisation of M_FF instead of an inverse of M. Step 5 solves M theta_ddot
/// = tau_j - tau_l - tau_f with one factorisation of M.
pub fn coupled_friction_with_mass(
    m: &DofMatrix,
    qd_prev: &[f64],
    qd: &[f64],
    tau_j: &[f64],
    tau_l: &[f64],
    coeffs: &[JointFriction],
    tau_f: &mut [f64],
    qdd: &mut [f64],
) -> bool {
    let n = m.n;
    let undecided = moving_friction(n, qd_prev, qd, coeffs, tau_f);
    let r: [f64; MAX_DOF] = core::array::from_fn(|i| {
        if i < n {
            tau_j[i] - tau_l[i] - tau_f[i]
        } else {
            0.0
        }
    });
    let u = heapless_list::List::from_mask(&undecided, n);
    let free_mask: [bool; MAX_DOF] = core::array::from_fn(|i| i < n && !undecided[i]);
    let f = heapless_list::List::from_mask(&free_mask, n);
    // M_FF a_F = r_F.
    let mut mff = DofMatrix::zeros(f.len());
    let mut rf = [0.0; MAX_DOF];
    for (a, &i) in f.iter().enumerate() {
        for (b, &k) in f.iter().enumerate() {
            mff.a[a][b] = m.a[i][k];
        }
        rf[a] = r[i];
    }
    let mut af = [0.0; MAX_DOF];
    if f.len() > 0 && mff.solve_spd(&rf, &mut af).is_none() {
        return false;
    }
    for &i in u.iter() {
        let c = &coeffs[i];
        let limit = c.coulomb + c.stiction;
        let coupling: f64 = f.iter().enumerate().map(|(b, &k)| m.a[i][k] * af[b]).sum();
        let h = r[i] - coupling;
        tau_f[i] = decide(h, limit, qd[i], c);
    }
    let net: [f64; MAX_DOF] = core::array::from_fn(|i| {
        if i < n {
            tau_j[i] - tau_l[i] - tau_f[i]
        } else {
            0.0
        }
    });
    m.solve_spd(&net, qdd).is_some()
}

#[cfg(test)]
mod mass_form_tests {
    use super::*;
    use crate::test_rng::Lcg;

    #[test]
    fn the_mass_form_equals_the_thesis_form() {
        let mut rng = Lcg(17);
        for _ in 0..200 {
            let n = 2 + (rng.next_f64() * 10.0) as usize;
            // A random SPD matrix: A A^T + n I.
            let mut a = DofMatrix::zeros(n);
            let mut m = DofMatrix::zeros(n);
            for r in 0..n {
                for c in 0..n {
                    a.a[r][c] = rng.range(-1.0, 1.0);
                }
            }
            for r in 0..n {
                for c in 0..n {
                    m.a[r][c] = (0..n).map(|k| a.a[r][k] * a.a[c][k]).sum::<f64>()
                        + if r == c { 0.5 } else { 0.0 };
                }
            }
            let mut minv = DofMatrix::zeros(n);
            for c in 0..n {
                let mut e = [0.0; MAX_DOF];
                e[c] = 1.0;
                let mut x = [0.0; MAX_DOF];
                m.solve_spd(&e, &mut x).unwrap();
                for r in 0..n {
                    minv.a[r][c] = x[r];
                }
            }
            let pick = |rng: &mut Lcg| match (rng.next_f64() * 3.0) as u8 {
                0 => 0.0,
                1 => rng.range(-1.0, 1.0),
                _ => rng.range(-0.01, 0.01),
            };
            let qd: alloc::vec::Vec<f64> = (0..n).map(|_| pick(&mut rng)).collect();
            let prev: alloc::vec::Vec<f64> = (0..n).map(|_| pick(&mut rng)).collect();
            let tj: alloc::vec::Vec<f64> = (0..n).map(|_| rng.range(-8.0, 8.0)).collect();
            let tl: alloc::vec::Vec<f64> = (0..n).map(|_| rng.range(-8.0, 8.0)).collect();
            let c: alloc::vec::Vec<JointFriction> = (0..n)
                .map(|_| JointFriction {
                    viscous: rng.range(0.0, 2.0),
                    coulomb: rng.range(0.0, 4.0),
                    stiction: rng.range(0.0, 1.0),
                })
                .collect();
            let (mut f1, mut a1) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
            let (mut f2, mut a2) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
            coupled_friction(&minv, &prev, &qd, &tj, &tl, &c, &mut f1[..n], &mut a1[..n]);
            assert!(coupled_friction_with_mass(
                &m,
                &prev,
                &qd,
                &tj,
                &tl,
                &c,
                &mut f2[..n],
                &mut a2[..n]
            ));
            for i in 0..n {
                assert!(
                    (f1[i] - f2[i]).abs() < 1e-8 * (1.0 + f1[i].abs()),
                    "tau_f {i}: {} vs {}",
                    f1[i],
                    f2[i]
                );
                assert!(
                    (a1[i] - a2[i]).abs() < 1e-8 * (1.0 + a1[i].abs()),
                    "qdd {i}: {} vs {}",
                    a1[i],
                    a2[i]
                );
            }
        }
    }
}
