//! Force-torque sensor calibration and use (Section 3.2.2, Appendix A).
//!
//! Each FTS has six strain-gauge bridges, read by three two-channel Lorenz amplifiers. We take
//! amplifier k's channel A as shear bridge V_s,k and channel B as bending bridge V_b,k, so the six
//! channels are in the column order of Eq. (A.5)/(A.6): V_s1 V_b1 V_s2 V_b2 V_s3 V_b3; and one raw
//! count as one um/m of strain (the amplifiers' scaling is not in the thesis; A-L6). The
//! measured wrench is F = C (V - V_0) with the zero point V_0 taken at start-up (Section A.2).

use crate::kinematics::Wrench;
use crate::math::{Axis, mat_vec, rotation};
pub use crate::math::{Mat6, Singular, Vec6, invert, least_squares};
use core::fmt;
use glam::{DMat3, DVec3};

/// The wrench of strain signals `v` [um/m] with zero point `v0`, Eq. (A.1): F = C (V - V_0).
pub fn wrench_from_strain(c: &Mat6, v: &Vec6, v0: &Vec6) -> Wrench {
    let d: Vec6 = core::array::from_fn(|k| v[k] - v0[k]);
    let f = mat_vec(c, &d);
    Wrench {
        force_n: DVec3::new(f[0], f[1], f[2]),
        moment_nm: DVec3::new(f[3], f[4], f[5]),
    }
}

/// One calibration situation of Table A.1: rig tilt, rotation, FTS rotation, loads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadCase {
    /// theta_x [deg].
    pub theta_x_deg: f64,
    /// theta_y [deg].
    pub theta_y_deg: f64,
    /// theta_z [deg].
    pub theta_z_deg: f64,
    /// theta_z,FTS [deg]: the FTS turned relative to the beam.
    pub theta_z_fts_deg: f64,
    /// Load mass [kg].
    pub load_kg: f64,
}

/// The stick of the test rig: the load hangs at [l2, 0, l1] from the FTS centre (Eq. A.4). Not
/// in the thesis: 0.50 m high and 0.10 m to the side, a rig that excites every moment axis.
pub const RIG_STICK_M: (f64, f64) = (0.50, 0.10);

/// Table A.1: the nine calibration situations, four loads each (5, 15, 25, 35 kg).
pub fn table_a1_calibration() -> impl Iterator<Item = LoadCase> {
    let situations = [
        (0.0, 9.0, 0.0, 0.0),
        (0.0, 20.0, 0.0, 0.0),
        (0.0, 34.0, 0.0, 0.0),
        (0.0, 9.0, 80.0, 120.0),
        (0.0, 20.0, 80.0, 120.0),
        (0.0, 34.0, 80.0, 120.0),
        (0.0, 9.0, -80.0, -120.0),
        (0.0, 20.0, -80.0, -120.0),
        (0.0, 34.0, -80.0, -120.0),
    ];
    situations.into_iter().flat_map(|(x, y, z, zf)| {
        [5.0, 15.0, 25.0, 35.0].into_iter().map(move |m| LoadCase {
            theta_x_deg: x,
            theta_y_deg: y,
            theta_z_deg: z,
            theta_z_fts_deg: zf,
            load_kg: m,
        })
    })
}

/// Table A.1's nine situations again with the rig also tilted by `theta_x_deg` about x, four
/// loads each. The printed Table A.1 has theta_x = 0 throughout; with the rig of Eq. (A.3)-(A.4)
/// that ties M_z to F_y for every load (the thesis notes the singular skew matrix), so its 36
/// cases span five of the six axes and the least squares of Eq. (A.2) has no unique solution. A
/// tilt about x supplies the sixth.
pub fn calibration_with_roll(theta_x_deg: f64) -> impl Iterator<Item = LoadCase> {
    table_a1_calibration().chain(table_a1_calibration().map(move |c| LoadCase { theta_x_deg, ..c }))
}

/// Table A.1: the test loads (10, 20, 30, 40 kg in two situations).
pub fn table_a1_test() -> impl Iterator<Item = LoadCase> {
    [(0.0, 34.0, 80.0, 120.0), (0.0, 20.0, -80.0, -120.0)]
        .into_iter()
        .flat_map(|(x, y, z, zf)| {
            [10.0, 20.0, 30.0, 40.0].into_iter().map(move |m| LoadCase {
                theta_x_deg: x,
                theta_y_deg: y,
                theta_z_deg: z,
                theta_z_fts_deg: zf,
                load_kg: m,
            })
        })
}

/// The wrench a load case puts on the FTS, Eq. (A.3)-(A.4), with the load force F_g = -m g
/// (downwards in the base frame) and the stick of [`RIG_STICK_M`].
pub fn applied_wrench(case: &LoadCase, gravity: f64) -> Vec6 {
    let d = core::f64::consts::PI / 180.0;
    let beam: DMat3 = rotation(Axis::X, case.theta_x_deg * d)
        * rotation(Axis::Y, case.theta_y_deg * d)
        * rotation(Axis::Z, case.theta_z_deg * d);
    let to_fts = rotation(Axis::Z, case.theta_z_fts_deg * d);
    let load = beam.transpose() * DVec3::new(0.0, 0.0, -case.load_kg * gravity);
    let (l1, l2) = RIG_STICK_M;
    // The skew matrix of Eq. (A.4) is that of the stick vector [l2, 0, l1]: M = r x F.
    let moment = to_fts * DVec3::new(l2, 0.0, l1).cross(load);
    let force = to_fts * load;
    [force.x, force.y, force.z, moment.x, moment.y, moment.z]
}

/// RMS deviation per axis between applied and computed wrenches, in percent of the RMS applied
/// value (Table A.2's measure).
pub fn rms_deviation_percent(applied: &[Vec6], computed: &[Vec6]) -> Vec6 {
    core::array::from_fn(|k| {
        let (mut err, mut ref_) = (0.0, 0.0);
        for (a, c) in applied.iter().zip(computed) {
            err += (c[k] - a[k]) * (c[k] - a[k]);
            ref_ += a[k] * a[k];
        }
        if ref_ > 0.0 {
            100.0 * libm::sqrt(err / ref_)
        } else {
            0.0
        }
    })
}

/// The result of a simulated calibration (Appendix A on generated data).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationReport {
    /// The least-squares matrix, Eq. (A.2).
    pub estimated: Mat6,
    /// RMS deviation per axis on the test loads [%] (Table A.2's measure).
    pub rms_percent: Vec6,
    /// Largest element error of the estimate relative to the largest element of the truth.
    pub max_relative_error: f64,
    /// Calibration load cases used.
    pub cases: usize,
}

/// Appendix A on generated data: the wrenches of the calibration load cases (A.3-A.4) through the
/// inverse of `truth` give strains, with Gaussian noise of `noise_fraction` of each signal plus
/// `noise_floor` um/m (seeded); least squares (A.2) estimates the matrix, and Table A.1's test
/// loads measure it. `roll_deg` adds the tilted copy of the situations ([`calibration_with_roll`]);
/// 0 uses the printed cases only, which cannot determine the matrix.
pub fn simulate_calibration(
    truth: &Mat6,
    gravity: f64,
    roll_deg: f64,
    noise_fraction: f64,
    noise_floor: f64,
    seed: u64,
) -> Result<CalibrationReport, Singular> {
    let to_strain = invert(truth)?;
    let mut rng = seed.max(1);
    let mut gauss = move || {
        // xorshift64* and Box-Muller.
        let mut next = || {
            rng ^= rng >> 12;
            rng ^= rng << 25;
            rng ^= rng >> 27;
            (rng.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        };
        let (u, v) = (next().max(1e-300), next());
        libm::sqrt(-2.0 * libm::log(u)) * libm::cos(core::f64::consts::TAU * v)
    };
    let cases: alloc::vec::Vec<LoadCase> = if roll_deg == 0.0 {
        table_a1_calibration().collect()
    } else {
        calibration_with_roll(roll_deg).collect()
    };
    let fs: alloc::vec::Vec<Vec6> = cases.iter().map(|c| applied_wrench(c, gravity)).collect();
    let vs: alloc::vec::Vec<Vec6> = fs
        .iter()
        .map(|f| {
            let v = mat_vec(&to_strain, f);
            core::array::from_fn(|k| {
                v[k] * (1.0 + noise_fraction * gauss()) + noise_floor * gauss()
            })
        })
        .collect();
    let estimated = least_squares(&fs, &vs)?;
    let (mut applied, mut computed) = (alloc::vec::Vec::new(), alloc::vec::Vec::new());
    for case in table_a1_test() {
        let f = applied_wrench(&case, gravity);
        let v = mat_vec(&to_strain, &f);
        let w = wrench_from_strain(&estimated, &v, &[0.0; 6]);
        applied.push(f);
        computed.push([
            w.force_n.x,
            w.force_n.y,
            w.force_n.z,
            w.moment_nm.x,
            w.moment_nm.y,
            w.moment_nm.z,
        ]);
    }
    let scale = truth.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let max_err = (0..6)
        .flat_map(|r| (0..6).map(move |c| (r, c)))
        .fold(0.0f64, |m, (r, c)| {
            m.max((estimated[r][c] - truth[r][c]).abs())
        });
    Ok(CalibrationReport {
        estimated,
        rms_percent: rms_deviation_percent(&applied, &computed),
        max_relative_error: max_err / scale,
        cases: cases.len(),
    })
}

/// An FTS load beyond Table 3.2's limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Overload {
    /// Axis 0-5: Fx, Fy, Fz, Mx, My, Mz.
    pub axis: usize,
    /// The value [N or Nm].
    pub value: f64,
    /// The limit.
    pub limit: f64,
}

impl fmt::Display for Overload {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"];
        write!(
            f,
            "FTS overload: {} = {:.1} beyond +-{:.0}",
            names[self.axis.min(5)],
            self.value,
            self.limit
        )
    }
}

/// Checks a wrench against Table 3.2's limits (`max_load`); the first exceeded axis is the error.
pub fn check_overload(w: &Wrench, max_load: &Vec6) -> Result<(), Overload> {
    let v = [
        w.force_n.x,
        w.force_n.y,
        w.force_n.z,
        w.moment_nm.x,
        w.moment_nm.y,
        w.moment_nm.z,
    ];
    for k in 0..6 {
        if !(v[k].abs() <= max_load[k]) {
            return Err(Overload {
                axis: k,
                value: v[k],
                limit: max_load[k],
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotParams;

    #[test]
    fn inverse_times_matrix_is_identity() {
        let c = RobotParams::thesis().fts.calibration_right;
        let inv = invert(&c).unwrap();
        for r in 0..6 {
            for k in 0..6 {
                let v: f64 = (0..6).map(|j| c[r][j] * inv[j][k]).sum();
                assert!(
                    (v - if r == k { 1.0 } else { 0.0 }).abs() < 1e-9,
                    "({r},{k}) = {v}"
                );
            }
        }
        assert_eq!(invert(&[[0.0; 6]; 6]), Err(Singular));
        let mut rank5 = c;
        rank5[5] = rank5[4];
        assert_eq!(invert(&rank5), Err(Singular));
    }

    #[test]
    fn calibration_recovers_the_matrix_it_generated_the_data_from() {
        // Appendix A's procedure on simulated data: load cases through the right FTS's true
        // matrix (A.5), strain noise, least squares (A.2), then Table A.1's test loads.
        let p = RobotParams::thesis();
        let truth = p.fts.calibration_right;
        let g = p.gravity_mps2;
        // The printed cases alone do not determine the matrix (rank 5, see calibration_with_roll).
        let printed: alloc::vec::Vec<Vec6> = table_a1_calibration()
            .map(|c| applied_wrench(&c, g))
            .collect();
        assert_eq!(printed.len(), 36);
        let to_strain = invert(&truth).unwrap();
        let printed_v: alloc::vec::Vec<Vec6> =
            printed.iter().map(|f| mat_vec(&to_strain, f)).collect();
        assert_eq!(least_squares(&printed, &printed_v), Err(Singular));
        assert_eq!(
            simulate_calibration(&truth, g, 0.0, 0.0, 0.0, 7),
            Err(Singular)
        );
        // With the tilted situations: exact without noise, within a few percent with 0.5 %.
        let exact = simulate_calibration(&truth, g, 10.0, 0.0, 0.0, 7).unwrap();
        assert_eq!(exact.cases, 72);
        assert!(
            exact.max_relative_error < 1e-9,
            "{}",
            exact.max_relative_error
        );
        let noisy = simulate_calibration(&truth, g, 10.0, 0.005, 0.5, 7).unwrap();
        assert!(
            noisy.rms_percent.iter().all(|r| *r < 5.0),
            "{:?}",
            noisy.rms_percent
        );
        assert!(
            noisy.max_relative_error < 0.05,
            "{}",
            noisy.max_relative_error
        );
        // Same seed, same result; another seed, another noise.
        assert_eq!(
            simulate_calibration(&truth, g, 10.0, 0.005, 0.5, 7).unwrap(),
            noisy
        );
        assert_ne!(
            simulate_calibration(&truth, g, 10.0, 0.005, 0.5, 8).unwrap(),
            noisy
        );
    }

    #[test]
    fn zero_point_overload_and_cop() {
        let p = RobotParams::thesis();
        let c = p.fts.calibration_right;
        let v0 = [10.0, -5.0, 3.0, 0.0, 2.0, 1.0];
        let w = wrench_from_strain(&c, &v0, &v0);
        assert_eq!(w, Wrench::default(), "the zero point reads zero");
        let standing = Wrench {
            force_n: DVec3::new(0.0, 0.0, 630.0),
            moment_nm: DVec3::new(6.3, -12.6, 0.0),
        };
        assert!(check_overload(&standing, &p.fts.max_load).is_ok());
        let (x, y) = crate::kinematics::cop_from_wrench(&standing, 0.0, 1.0).unwrap();
        assert!(
            (x - 0.02).abs() < 1e-12 && (y - 0.01).abs() < 1e-12,
            "Eq. (3.4)-(3.5)"
        );
        let heavy = Wrench {
            force_n: DVec3::new(0.0, 0.0, 2500.0),
            moment_nm: DVec3::ZERO,
        };
        assert_eq!(check_overload(&heavy, &p.fts.max_load).unwrap_err().axis, 2);
        let nan = Wrench {
            force_n: DVec3::new(f64::NAN, 0.0, 0.0),
            moment_nm: DVec3::ZERO,
        };
        assert!(check_overload(&nan, &p.fts.max_load).is_err());
    }
}
