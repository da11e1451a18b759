use super::*;
use alloc::vec;
use alloc::vec::Vec;

/// x(k) = A x(k-1) + B u(k-1).
struct Linear {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    /// Declare the model affine (the filter's shortcut) or not (every sigma point).
    affine: bool,
}

impl ProcessModel for Linear {
    fn affine(&self) -> bool {
        self.affine
    }
    fn propagate(&self, x: &mut [f64], u: &[f64]) {
        let next =
            &self.a * DVector::from_column_slice(x) + &self.b * DVector::from_column_slice(u);
        x.copy_from_slice(next.as_slice());
    }
}

/// z = C x, optionally declaring itself linear.
struct LinearObs {
    c: DMatrix<f64>,
    rows: Option<Vec<Vec<(usize, f64)>>>,
}

impl LinearObs {
    fn declared(mut self) -> Self {
        self.rows = Some(
            (0..self.c.nrows())
                .map(|r| (0..self.c.ncols()).map(|k| (k, self.c[(r, k)])).collect())
                .collect(),
        );
        self
    }
}

impl ObservationModel for LinearObs {
    fn dimension(&self) -> usize {
        self.c.nrows()
    }
    fn observe(&self, x: &[f64], _u: &[f64], z: &mut [f64]) {
        z.copy_from_slice((&self.c * DVector::from_column_slice(x)).as_slice());
    }
    fn linear_rows(&self) -> Option<&[Vec<(usize, f64)>]> {
        self.rows.as_deref()
    }
}

/// A deterministic pseudo-random sequence in [-1, 1).
fn noise(seed: &mut u64) -> f64 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

fn linear_system(seed: &mut u64) -> (Linear, LinearObs, DMatrix<f64>, DMatrix<f64>) {
    let n = 4;
    let mut a = DMatrix::from_fn(n, n, |_, _| 0.2 * noise(seed));
    for i in 0..n {
        a[(i, i)] += 0.8;
    }
    let b = DMatrix::from_fn(n, 2, |_, _| noise(seed));
    let c = DMatrix::from_fn(3, n, |_, _| noise(seed));
    let q = DMatrix::from_diagonal(&DVector::from_fn(n, |i, _| 1e-3 * (1.0 + i as f64)));
    let r = DMatrix::from_diagonal(&DVector::from_fn(3, |i, _| 1e-2 * (2.0 + i as f64)));
    (
        Linear {
            a,
            b,
            affine: false,
        },
        LinearObs { c, rows: None },
        q,
        r,
    )
}

/// The textbook linear Kalman filter, written independently of the UKF.
fn kalman_step(
    x: &mut DVector<f64>,
    p: &mut DMatrix<f64>,
    sys: &Linear,
    obs: &LinearObs,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    u: &DVector<f64>,
    z: &DVector<f64>,
) {
    let xp = &sys.a * &*x + &sys.b * u;
    let pp = &sys.a * &*p * sys.a.transpose() + q;
    let s = &obs.c * &pp * obs.c.transpose() + r;
    let k = &pp * obs.c.transpose() * s.try_inverse().unwrap();
    *x = &xp + &k * (z - &obs.c * &xp);
    *p = &pp - &k * &obs.c * &pp;
}

/// Largest difference of estimate and covariance from the Kalman filter's over 60 steps.
fn difference_from_kalman(params: UkfParams, with_process_noise: bool) -> f64 {
    difference_from_kalman_with(params, with_process_noise, false, false)
}

fn difference_from_kalman_with(
    params: UkfParams,
    with_process_noise: bool,
    declared: bool,
    affine: bool,
) -> f64 {
    let mut seed = 0x1234_5678_9abc_def1;
    let (sys, obs, mut q, r) = linear_system(&mut seed);
    let obs = if declared { obs.declared() } else { obs };
    if !with_process_noise {
        q.fill(0.0);
    }
    let x0 = DVector::from_vec(vec![0.3, -0.2, 0.1, 0.5]);
    let p0 = DMatrix::<f64>::identity(4, 4) * 0.1;
    let mut ukf = Ukf::new(x0.clone(), p0.clone(), q.clone(), r.clone(), params).unwrap();
    let (mut x, mut p) = (x0, p0);
    let mut truth = DVector::from_vec(vec![0.0, 0.1, -0.1, 0.2]);
    let mut sys_f = Linear {
        a: sys.a.clone(),
        b: sys.b.clone(),
        affine,
    };
    let mut worst: f64 = 0.0;
    for _ in 0..60 {
        let u = DVector::from_fn(2, |_, _| noise(&mut seed));
        truth = &sys.a * &truth + &sys.b * &u + DVector::from_fn(4, |_, _| 0.03 * noise(&mut seed));
        let z = &obs.c * &truth + DVector::from_fn(3, |_, _| 0.1 * noise(&mut seed));
        ukf.step(&mut sys_f, &obs, u.as_slice(), z.as_slice())
            .unwrap();
        kalman_step(&mut x, &mut p, &sys, &obs, &q, &r, &u, &z);
        worst = worst
            .max((ukf.state() - &x).amax())
            .max((ukf.covariance() - &p).amax());
    }
    worst
}

/// The thesis's tuning (Eq. 8.17) and two textbook ones, all redrawing the sigma points.
fn tunings() -> [UkfParams; 3] {
    let redrawn = |alpha, beta, kappa| UkfParams {
        alpha,
        beta,
        kappa,
        redraw: true,
    };
    [
        UkfParams::default(),
        redrawn(1.0, 0.0, 0.0),
        redrawn(0.5, 2.0, 1.0),
    ]
}

#[test]
fn on_a_linear_model_it_equals_the_linear_kalman_filter() {
    // The thesis's tuning (Eq. 8.17) and textbook ones, with the sigma points redrawn from
    // the predicted covariance (the default, which carries Q into the gain).
    for params in tunings() {
        let d = difference_from_kalman(params, true);
        assert!(
            d < 1e-9,
            "UKF and Kalman filter differ by {d:e} ({params:?})"
        );
    }
}

#[test]
fn declared_linear_observations_and_affine_processes_give_the_same_filter() {
    for params in tunings() {
        for affine in [false, true] {
            let d = difference_from_kalman_with(params, true, true, affine);
            assert!(
                d < 1e-9,
                "linear path (affine {affine}) differs from the Kalman filter by {d:e}"
            );
        }
        let d = difference_from_kalman_with(params, true, false, true);
        assert!(
            d < 1e-9,
            "affine shortcut differs from the Kalman filter by {d:e}"
        );
    }
}

#[test]
fn the_literal_eq_8_7_form_equals_the_kalman_filter_only_without_process_noise() {
    // Eq. (8.7) observes the propagated points, whose spread lacks Q: P_xz and P_zz miss it.
    let literal = UkfParams {
        redraw: false,
        ..UkfParams::default()
    };
    let d = difference_from_kalman(literal, false);
    assert!(d < 1e-9, "without Q: {d:e}");
    let d = difference_from_kalman(literal, true);
    assert!(d > 1e-4, "with Q the literal form differs: {d:e}");
}

#[test]
fn weights_follow_eq_8_6() {
    let p = UkfParams::default();
    let n = 68;
    let w = Weights::new(n, &p).unwrap();
    let lambda = 1e-4 * (68.0 + 1e-5) - 68.0;
    assert!((w.lambda - lambda).abs() < 1e-12);
    let sum_m = w.mean0 + 2.0 * n as f64 * w.other;
    let sum_c = w.cov0 + 2.0 * n as f64 * w.other;
    assert!((sum_m - 1.0).abs() < 1e-9, "{sum_m}");
    assert!((sum_c - (2.0 - 1e-4 + 2.0)).abs() < 1e-9, "{sum_c}");
    assert!(Weights::new(3, &UkfParams { alpha: 0.0, ..p }).is_err());
}

/// x -> x^2 (a nonlinear map whose Gaussian moments are known), observed directly.
struct Square;
impl ProcessModel for Square {
    fn propagate(&self, x: &mut [f64], _u: &[f64]) {
        x[0] = x[0] * x[0];
    }
}
struct Direct;
impl ObservationModel for Direct {
    fn dimension(&self) -> usize {
        1
    }
    fn observe(&self, x: &[f64], _u: &[f64], z: &mut [f64]) {
        z[0] = x[0];
    }
}

#[test]
fn the_unscented_transform_gets_the_mean_of_a_square_right() {
    // E[x^2] = mu^2 + sigma^2 for x ~ N(mu, sigma^2): the UT is exact for quadratics. With a
    // huge R the update leaves the prediction almost as it is.
    let (mu, var) = (1.5, 0.04);
    for params in [
        UkfParams::default(),
        UkfParams {
            alpha: 1.0,
            beta: 2.0,
            kappa: 2.0,
            redraw: true,
        },
    ] {
        let mut ukf = Ukf::new(
            DVector::from_element(1, mu),
            DMatrix::from_element(1, 1, var),
            DMatrix::zeros(1, 1),
            DMatrix::from_element(1, 1, 1e30),
            params,
        )
        .unwrap();
        ukf.step(&mut Square, &Direct, &[], &[0.0]).unwrap();
        let mean = ukf.state()[0];
        assert!((mean - (mu * mu + var)).abs() < 1e-9, "{mean}");
    }
}

#[test]
fn an_indefinite_covariance_is_regularised_or_refused_never_nan() {
    let mut seed = 7;
    let (mut sys, obs, q, r) = linear_system(&mut seed);
    let x0 = DVector::from_element(4, 0.1);
    // Slightly indefinite (rounding-sized): regularised, reported, finite.
    let mut p0 = DMatrix::<f64>::identity(4, 4) * 1e-6;
    p0[(3, 3)] = -1e-19;
    let mut ukf = Ukf::new(x0.clone(), p0, q.clone(), r.clone(), UkfParams::default()).unwrap();
    let info = ukf.step(&mut sys, &obs, &[0.0, 0.0], &[0.0; 3]).unwrap();
    assert!(info.regularisations > 0);
    assert!(ukf.state().iter().all(|v| v.is_finite()));
    // Badly indefinite: refused, the estimate kept.
    let mut p0 = DMatrix::<f64>::identity(4, 4);
    p0[(0, 0)] = -1.0;
    let mut ukf = Ukf::new(x0.clone(), p0.clone(), q, r, UkfParams::default()).unwrap();
    let err = ukf
        .step(&mut sys, &obs, &[0.0, 0.0], &[0.0; 3])
        .unwrap_err();
    assert_eq!(err, UkfError::NotPositiveDefinite("P_xx"));
    assert_eq!(ukf.state(), &x0);
    assert_eq!(ukf.covariance(), &p0);
}

/// A process model that breaks.
struct Broken;
impl ProcessModel for Broken {
    fn propagate(&self, x: &mut [f64], _u: &[f64]) {
        x[0] = f64::NAN;
    }
}

#[test]
fn non_finite_inputs_and_models_are_refused_and_the_estimate_kept() {
    let mut seed = 9;
    let (mut sys, obs, q, r) = linear_system(&mut seed);
    let x0 = DVector::from_element(4, 0.1);
    let p0 = DMatrix::<f64>::identity(4, 4) * 0.01;
    let mut ukf = Ukf::new(
        x0.clone(),
        p0.clone(),
        q.clone(),
        r.clone(),
        UkfParams::default(),
    )
    .unwrap();
    assert!(matches!(
        ukf.step(&mut sys, &obs, &[0.0, 0.0], &[f64::NAN, 0.0, 0.0]),
        Err(UkfError::NonFinite(_))
    ));
    assert!(matches!(
        ukf.step(&mut sys, &obs, &[0.0, 0.0], &[0.0; 2]),
        Err(UkfError::Dimension { .. })
    ));
    assert!(matches!(
        ukf.step(&mut Broken, &obs, &[0.0, 0.0], &[0.0; 3]),
        Err(UkfError::NonFinite(_))
    ));
    assert_eq!(ukf.state(), &x0);
    assert_eq!(ukf.covariance(), &p0);
    // Bad set-ups are refused too.
    assert!(matches!(
        Ukf::new(
            x0.clone(),
            DMatrix::identity(3, 3),
            q.clone(),
            r.clone(),
            UkfParams::default()
        ),
        Err(UkfError::Dimension { .. })
    ));
    let mut bad = q.clone();
    bad[(0, 0)] = f64::INFINITY;
    assert!(Ukf::new(x0, p0, bad, r, UkfParams::default()).is_err());
}

#[test]
fn the_outer_product_sum_matches_the_plain_sum() {
    // Vector counts with blocks of four, a remainder, and none at all.
    let mut seed = 7;
    for n in [1, 2, 5, 8, 13] {
        for count in [0, 1, 3, 4, 9] {
            let v: Vec<f64> = (0..n * count).map(|_| noise(&mut seed)).collect();
            let w: Vec<f64> = (0..count).map(|_| noise(&mut seed)).collect();
            let p = sum_of_outer_products(&v, n, &w);
            for r in 0..n {
                for c in 0..n {
                    let want: f64 = (0..count).map(|k| w[k] * v[k * n + r] * v[k * n + c]).sum();
                    assert!(
                        (p[(r, c)] - want).abs() <= 1e-14 * (1.0 + want.abs()),
                        "n {n}, count {count}, ({r}, {c}): {} vs {want}",
                        p[(r, c)]
                    );
                }
            }
        }
    }
}

#[test]
fn the_cholesky_factor_matches_nalgebras_and_refuses_what_is_not_positive_definite() {
    let mut seed = 11;
    for n in [1, 3, 4, 7, 12, 34] {
        let b = DMatrix::from_fn(n, n, |_, _| noise(&mut seed));
        let a = &b * b.transpose() + DMatrix::identity(n, n) * 0.1;
        let ours = cholesky_lower(&a).expect("positive definite");
        let theirs = a.clone().cholesky().unwrap().l();
        let worst = (&ours - &theirs).abs().max();
        assert!(worst < 1e-12 * a.abs().max(), "n {n}: differs by {worst:e}");
        for r in 0..n {
            for c in r + 1..n {
                assert_eq!(ours[(r, c)], 0.0, "n {n}: upper ({r}, {c})");
            }
        }
        let mut indefinite = a.clone();
        indefinite[(n - 1, n - 1)] = -1.0;
        assert!(cholesky_lower(&indefinite).is_none(), "n {n}: indefinite");
        let mut nan = a.clone();
        nan[(n / 2, n / 2)] = f64::NAN;
        assert!(cholesky_lower(&nan).is_none(), "n {n}: NaN");
    }
}

#[test]
fn the_finite_check_finds_any_infinite_or_nan_value_at_any_place() {
    for len in [0usize, 1, 3, 4, 5, 9, 68] {
        let values: Vec<f64> = (0..len).map(|k| 1e300 * (k as f64 - 3.0)).collect();
        assert!(super::all_finite(&values), "{len} finite values");
        for at in 0..len {
            for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
                let mut v = values.clone();
                v[at] = bad;
                assert!(!super::all_finite(&v), "{bad} at {at} of {len}");
            }
        }
    }
}
