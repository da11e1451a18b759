//! The unscented Kalman filter of Chapter 8: scaled symmetric sigma points (Eq. 8.2-8.3), their
//! weights (8.6), prediction (8.4-8.11) and update (8.12-8.14). Process and observation models
//! are traits, so the same filter runs the AAU-BOT1 estimator ([`robot`]) and the linear test
//! models that check it against a plain Kalman filter.
//!
//! Numerics the thesis leaves open (docs/control.md):
//! - Means and covariances are sums of deviations from the 0th sigma point (equal to Eq. 8.5,
//!   8.9-8.11 since the weights sum to one). With alpha = 1e-2 the weights are about -1e4 and
//!   +73, and summing the points themselves would cancel away the small spread.
//! - A covariance that is not positive definite (rounding, or the negative w_c,0 of a small
//!   alpha) is symmetrised and given a diagonal jitter, growing tenfold until its Cholesky
//!   factor exists (at most [`MAX_JITTER_TRIES`] times); each step reports how often that was
//!   needed. A step whose result is not finite is refused: the filter keeps its last estimate
//!   and says so. NaN never enters the state.

pub mod robot;
pub mod tilt;

use alloc::vec::Vec;
use nalgebra::{DMatrix, DVector};

/// Jitter attempts before a covariance is declared broken.
pub const MAX_JITTER_TRIES: usize = 8;

/// The discrete process model x(k) = f(x(k-1), u(k-1)) (Eq. 8.4).
pub trait ProcessModel {
    /// Once per sample, before the sigma points are propagated: work shared by all of them
    /// (Section 8.2.3: the mass matrix and the load, computed at the mean).
    fn prepare(&mut self, _mean: &[f64], _input: &[f64]) {}
    /// Propagates one sigma point in place.
    fn propagate(&self, x: &mut [f64], input: &[f64]);
    /// Propagates `count` points stored state by state (`rows[r * count + i]` is state `r` of
    /// point `i`), with the same numbers as [`ProcessModel::propagate`] on each point. A model
    /// that works across the points at once (each state's row is contiguous, so the loops run
    /// over lanes) overrides it; the default copies each point out and back.
    fn propagate_rows(&self, rows: &mut [f64], count: usize, input: &[f64]) {
        let n = rows.len() / count.max(1);
        let mut x = Vec::from_iter(core::iter::repeat_n(0.0, n));
        for i in 0..count {
            for (r, v) in x.iter_mut().enumerate() {
                *v = rows[r * count + i];
            }
            self.propagate(&mut x, input);
            for (r, v) in x.iter().enumerate() {
                rows[r * count + i] = *v;
            }
        }
    }
    /// Whether, once prepared, the propagation is affine in the state (x -> F x + c). Then
    /// the minus points are the mirror images of the plus points and the mean maps onto the
    /// predicted mean, so the filter propagates n + 1 points instead of 2n + 1 and sums the
    /// covariance over n deviations: the same numbers (to rounding) at half the cost. The
    /// AAU-BOT1 process model is affine once M, the load and the friction regimes are fixed at
    /// the mean (Section 8.2.3).
    fn affine(&self) -> bool {
        false
    }
    /// For an affine model (x -> F x + c once prepared), F P F^T from the model's own
    /// structure, or `None` (the default) to let the filter form it from propagated sigma
    /// points. The two are the same matrix to rounding: the unscented transform of an affine
    /// map is exact, 2 w_1 (n + lambda) sum_i (F L e_i)(F L e_i)^T = F P F^T (Eq. 8.6, 8.9).
    /// With it (and redrawn points) the filter propagates only the mean, and P needs no
    /// Cholesky factor in the prediction.
    fn covariance_map(&self, _p: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        None
    }
}

/// The observation model z = h(x, u) (Eq. 8.7).
pub trait ObservationModel {
    /// Observation length.
    fn dimension(&self) -> usize;
    /// `z = h(x, u)`.
    fn observe(&self, x: &[f64], input: &[f64], z: &mut [f64]);
    /// If h is linear, z = H x, the rows of H as (state index, coefficient) lists. The filter
    /// then forms P_xz = P H^T and P_zz = H P H^T + R from the predicted covariance directly:
    /// the same numbers as redrawn sigma points give (exactly, for a linear h), without the
    /// second factorisation and the n x (2n+1) x m products. `None`: use the sigma points.
    fn linear_rows(&self) -> Option<&[Vec<(usize, f64)>]> {
        None
    }
}

/// The sigma-point spread and weighting, Eq. (8.3) and (8.6).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UkfParams {
    /// alpha: spread of the sigma points (Eq. 8.17: 1e-2).
    pub alpha: f64,
    /// beta: extra weight of the 0th point in covariances (2, optimal for Gaussians).
    pub beta: f64,
    /// kappa: fine tuning of the spread (1e-5).
    pub kappa: f64,
    /// Redraw the sigma points from the predicted mean and covariance (which includes Q) before
    /// the observation model. `false` is Eq. (8.7) literally: the propagated points are
    /// observed, so P_xz and P_zz miss the process noise and the gain is too small; `true` (the
    /// default) costs one more Cholesky factorisation and makes the filter exactly the Kalman
    /// filter on linear models.
    pub redraw: bool,
}

impl Default for UkfParams {
    fn default() -> Self {
        Self {
            alpha: 1e-2,
            beta: 2.0,
            kappa: 1e-5,
            redraw: true,
        }
    }
}

/// Why the filter refused a step or a set-up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum UkfError {
    /// Matrix or vector sizes do not agree.
    Dimension {
        /// What was checked.
        what: &'static str,
        /// Size expected.
        expected: usize,
        /// Size given.
        got: usize,
    },
    /// alpha, kappa give n + lambda <= 0, or a value is not finite.
    BadParams,
    /// A covariance stayed indefinite after [`MAX_JITTER_TRIES`] jitters.
    NotPositiveDefinite(&'static str),
    /// The step produced a non-finite number (the estimate was kept).
    NonFinite(&'static str),
}

impl core::fmt::Display for UkfError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            UkfError::Dimension {
                what,
                expected,
                got,
            } => write!(f, "UKF: {what} has size {got}, expected {expected}"),
            UkfError::BadParams => {
                write!(
                    f,
                    "UKF: alpha and kappa must be finite with alpha^2 (n + kappa) > 0"
                )
            }
            UkfError::NotPositiveDefinite(what) => {
                write!(
                    f,
                    "UKF: {what} is not positive definite even after regularisation"
                )
            }
            UkfError::NonFinite(what) => {
                write!(
                    f,
                    "UKF: {what} became non-finite; the last estimate was kept"
                )
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for UkfError {}

/// What one step did besides estimating.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepInfo {
    /// Jitters added to make a covariance positive definite in this step.
    pub regularisations: usize,
}

/// The sigma-point weights of Eq. (8.6).
#[derive(Clone, Debug, PartialEq)]
pub struct Weights {
    /// lambda of Eq. (8.3).
    pub lambda: f64,
    /// w_m,0.
    pub mean0: f64,
    /// w_c,0.
    pub cov0: f64,
    /// w_m,i = w_c,i for i >= 1.
    pub other: f64,
}

impl Weights {
    /// The weights for `n` states.
    pub fn new(n: usize, p: &UkfParams) -> Result<Self, UkfError> {
        let nf = n as f64;
        let lambda = p.alpha * p.alpha * (nf + p.kappa) - nf;
        let spread = nf + lambda;
        if !(spread > 0.0 && spread.is_finite() && p.beta.is_finite()) {
            return Err(UkfError::BadParams);
        }
        Ok(Self {
            lambda,
            mean0: lambda / spread,
            cov0: lambda / spread + (1.0 - p.alpha * p.alpha + p.beta),
            other: 1.0 / (2.0 * spread),
        })
    }

    /// Weight of sigma point `i` in means.
    fn mean(&self, i: usize) -> f64 {
        if i == 0 { self.mean0 } else { self.other }
    }

    /// Weight of sigma point `i` in covariances.
    fn cov(&self, i: usize) -> f64 {
        if i == 0 { self.cov0 } else { self.other }
    }
}

/// An unscented Kalman filter of `n` states and `m` observations.
///
/// ```
/// use aaubot_core::estimator::{ObservationModel, ProcessModel, Ukf, UkfParams};
/// use nalgebra::{DMatrix, DVector};
///
/// /// A constant that the filter estimates from noisy readings of itself.
/// struct Constant;
/// impl ProcessModel for Constant {
///     fn propagate(&self, _x: &mut [f64], _u: &[f64]) {}
/// }
/// impl ObservationModel for Constant {
///     fn dimension(&self) -> usize { 1 }
///     fn observe(&self, x: &[f64], _u: &[f64], z: &mut [f64]) { z[0] = x[0]; }
/// }
/// let one = |v: f64| DMatrix::from_element(1, 1, v);
/// let mut ukf =
///     Ukf::new(DVector::from_element(1, 0.0), one(1.0), one(1e-9), one(0.01), UkfParams::default())
///         .unwrap();
/// for z in [1.1, 0.9, 1.05, 0.95, 1.0] {
///     ukf.step(&mut Constant, &Constant, &[], &[z]).unwrap();
/// }
/// assert!((ukf.state()[0] - 1.0).abs() < 0.05);
/// assert!(ukf.covariance()[(0, 0)] < 0.01);
/// ```
#[derive(Clone, Debug)]
pub struct Ukf {
    /// State estimate x(k|k).
    x: DVector<f64>,
    /// Its covariance P_xx(k|k).
    p: DMatrix<f64>,
    /// Process noise covariance Q.
    pub q: DMatrix<f64>,
    /// Observation noise covariance R.
    pub r: DMatrix<f64>,
    params: UkfParams,
    weights: Weights,
    /// Sigma points, one per column (n x 2n+1), allocated on first use: a filter whose
    /// covariance the process model maps and whose observations are linear never forms them.
    sigma: DMatrix<f64>,
    /// Their observations (m x 2n+1), allocated with them.
    zs: DMatrix<f64>,
}

impl Ukf {
    /// A filter starting at `x0` with covariance `p0`, noises `q` (n x n) and `r` (m x m).
    pub fn new(
        x0: DVector<f64>,
        p0: DMatrix<f64>,
        q: DMatrix<f64>,
        r: DMatrix<f64>,
        params: UkfParams,
    ) -> Result<Self, UkfError> {
        let n = x0.len();
        let m = r.nrows();
        let square = |what, a: &DMatrix<f64>, size: usize| {
            if a.nrows() != size || a.ncols() != size {
                Err(UkfError::Dimension {
                    what,
                    expected: size,
                    got: a.nrows().max(a.ncols()),
                })
            } else {
                Ok(())
            }
        };
        square("P0", &p0, n)?;
        square("Q", &q, n)?;
        square("R", &r, m)?;
        if !(x0.iter().chain(p0.iter()).chain(q.iter()).chain(r.iter())).all(|v| v.is_finite()) {
            return Err(UkfError::NonFinite("the initial state or a covariance"));
        }
        let weights = Weights::new(n, &params)?;
        Ok(Self {
            sigma: DMatrix::zeros(0, 0),
            zs: DMatrix::zeros(0, 0),
            x: x0,
            p: p0,
            q,
            r,
            params,
            weights,
        })
    }

    /// The state estimate.
    pub fn state(&self) -> &DVector<f64> {
        &self.x
    }

    /// Its covariance.
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// Replaces the estimate (e.g. a re-initialisation from measurements).
    pub fn set_state(&mut self, x: DVector<f64>, p: DMatrix<f64>) -> Result<(), UkfError> {
        if x.len() != self.x.len() || p.shape() != self.p.shape() {
            return Err(UkfError::Dimension {
                what: "state",
                expected: self.x.len(),
                got: x.len(),
            });
        }
        if !(x.iter().chain(p.iter()).all(|v| v.is_finite())) {
            return Err(UkfError::NonFinite("the new state"));
        }
        self.x = x;
        self.p = p;
        Ok(())
    }

    /// The tuning parameters.
    pub fn params(&self) -> &UkfParams {
        &self.params
    }

    /// The weights in use.
    pub fn weights(&self) -> &Weights {
        &self.weights
    }

    /// Number of sigma points, 2n + 1.
    pub fn sigma_points(&self) -> usize {
        2 * self.x.len() + 1
    }

    /// One prediction and update with input `u(k-1)` and observation `z(k)`. On an error the
    /// estimate is unchanged.
    pub fn step(
        &mut self,
        f: &mut impl ProcessModel,
        h: &impl ObservationModel,
        u: &[f64],
        z: &[f64],
    ) -> Result<StepInfo, UkfError> {
        let n = self.x.len();
        let m = self.r.nrows();
        if z.len() != m || h.dimension() != m {
            return Err(UkfError::Dimension {
                what: "observation",
                expected: m,
                got: z.len(),
            });
        }
        if !(all_finite(z) && all_finite(u)) {
            return Err(UkfError::NonFinite("the observation or input"));
        }
        let mut info = StepInfo::default();
        // 2. Propagation, Eq. (8.4), with the shared work done once at the mean; 3. the
        // predicted mean, Eq. (8.5), and covariance, Eq. (8.9). An affine model that maps the
        // covariance itself needs neither sigma points nor the factor of P.
        f.prepare(self.x.as_slice(), u);
        let mapped = if f.affine() && self.params.redraw {
            f.covariance_map(&self.p)
        } else {
            None
        };
        let (x_pred, spread) = if let Some(spread) = mapped {
            let mut x_pred = self.x.clone();
            f.propagate(x_pred.as_mut_slice(), u);
            if !(all_finite(x_pred.as_slice()) && all_finite(spread.as_slice())) {
                return Err(UkfError::NonFinite("the predicted mean or covariance"));
            }
            (x_pred, spread)
        } else if f.affine() {
            // 1. Sigma points, Eq. (8.2): x +- columns of sqrt((n + lambda) P).
            let l = cholesky_regularised(&self.p, &mut info, "P_xx")?;
            self.predict_affine(f, u, &l, h.linear_rows().is_some() && self.params.redraw)?
        } else {
            let l = cholesky_regularised(&self.p, &mut info, "P_xx")?;
            let mean = self.x.clone();
            self.spread_sigma_points(&mean, &l);
            for i in 0..2 * n + 1 {
                f.propagate(self.sigma.column_mut(i).as_mut_slice(), u);
            }
            if !self.sigma.iter().all(|v| v.is_finite()) {
                return Err(UkfError::NonFinite("a propagated sigma point"));
            }
            let x_pred = weighted_mean(&self.sigma, &self.weights);
            let spread = self.spread_covariance(&x_pred);
            (x_pred, spread)
        };
        let p_pred = spread + &self.q;
        // 4.-6. Predicted observation and its covariances, Eq. (8.7)-(8.11).
        let (z_pred, pzz, pxz) = match h.linear_rows() {
            Some(rows) if self.params.redraw => {
                let mut z_pred = DVector::zeros(m);
                let mut pxz = DMatrix::zeros(n, m);
                for (r, row) in rows.iter().enumerate() {
                    for &(state, c) in row {
                        z_pred[r] += c * x_pred[state];
                        for i in 0..n {
                            pxz[(i, r)] += c * p_pred[(i, state)];
                        }
                    }
                }
                let mut pzz = self.r.clone();
                for (r, row) in rows.iter().enumerate() {
                    for &(state, c) in row {
                        for k in 0..m {
                            pzz[(r, k)] += c * pxz[(state, k)];
                        }
                    }
                }
                (z_pred, pzz, pxz)
            }
            _ => {
                if self.params.redraw {
                    let l = cholesky_regularised(&p_pred, &mut info, "P_xx(k|k-1)")?;
                    self.spread_sigma_points(&x_pred, &l);
                }
                let mut zi = Vec::from_iter(core::iter::repeat_n(0.0, m));
                for i in 0..2 * n + 1 {
                    h.observe(self.sigma.column(i).as_slice(), u, &mut zi);
                    self.zs.set_column(i, &DVector::from_column_slice(&zi));
                }
                let z_pred = weighted_mean(&self.zs, &self.weights);
                let dx = deviations(&self.sigma, &x_pred);
                let dz = deviations(&self.zs, &z_pred);
                let pzz = &weighted_columns(&dz, &self.weights) * dz.transpose() + &self.r;
                let pxz = &weighted_columns(&dx, &self.weights) * dz.transpose();
                (z_pred, pzz, pxz)
            }
        };
        // 7.-9. Gain and update, Eq. (8.12)-(8.14), through the Cholesky factor L of P_zz:
        // with Y = L^-1 P_xz^T, K P_zz K^T = Y^T Y and K (z - z_pred) = Y^T L^-1 (z - z_pred).
        let l = cholesky_regularised(&pzz, &mut info, "P_zz")?;
        // Y row by row (each row is n long and contiguous): forward substitution on all n
        // right-hand sides at once; the innovation rides along as an extra column.
        let mut y = Vec::from_iter(core::iter::repeat_n(0.0, m * n));
        let mut nu: Vec<f64> = z.iter().zip(z_pred.iter()).map(|(a, b)| a - b).collect();
        for i in 0..m {
            let (done, rest) = y.split_at_mut(i * n);
            let yi = &mut rest[..n];
            yi.copy_from_slice(pxz.column(i).as_slice());
            let mut nui = nu[i];
            for k in 0..i {
                let lik = l[(i, k)];
                axpy(yi, -lik, &done[k * n..(k + 1) * n]);
                nui -= lik * nu[k];
            }
            let d = 1.0 / l[(i, i)];
            for v in yi.iter_mut() {
                *v *= d;
            }
            nu[i] = nui * d;
        }
        let mut x_new = x_pred;
        for i in 0..m {
            axpy(x_new.as_mut_slice(), nu[i], &y[i * n..(i + 1) * n]);
        }
        // P -= Y^T Y, the sum of the outer products of Y's rows. P(k|k-1) and Y^T Y are both
        // exactly symmetric, so the result is too.
        let ones = Vec::from_iter(core::iter::repeat_n(1.0, m));
        let p_new = p_pred - sum_of_outer_products(&y, n, &ones);
        if !(all_finite(x_new.as_slice()) && all_finite(p_new.as_slice())) {
            return Err(UkfError::NonFinite("the estimate"));
        }
        self.x = x_new;
        self.p = p_new;
        Ok(info)
    }
}

impl Ukf {
    /// Eq. (8.9) without Q: sum of w_c,i (X_i - x)(X_i - x)^T over the sigma points.
    fn spread_covariance(&self, mean: &DVector<f64>) -> DMatrix<f64> {
        let n = mean.len();
        let count = self.sigma.ncols();
        let mut deviations = self.sigma.as_slice().to_vec();
        for point in deviations.chunks_exact_mut(n) {
            for (d, m) in point.iter_mut().zip(mean.iter()) {
                *d -= m;
            }
        }
        let weights: Vec<f64> = (0..count).map(|i| self.weights.cov(i)).collect();
        sum_of_outer_products(&deviations, n, &weights)
    }
}

/// Row `r` of a state-major buffer of `count` columns.
fn row(v: &[f64], r: usize, count: usize) -> &[f64] {
    &v[r * count..(r + 1) * count]
}

impl Ukf {
    /// Steps 2 and 3 for an affine process model: the mean and the n plus points are
    /// propagated, state by state (so the model can run across the points at once), the minus
    /// points are their mirror images X_{i+n} = 2 X_0 - X_i, and Eq. (8.9) without Q is 2 w_1
    /// times the sum over the plus points of (X_i - X_0)(X_i - X_0)^T (the minus points add the
    /// same, the 0th point nothing). `points_unused`: the observation step does not read the
    /// propagated points (a linear h with redrawn points), so the minus points are not formed.
    fn predict_affine(
        &mut self,
        f: &impl ProcessModel,
        u: &[f64],
        l: &DMatrix<f64>,
        points_unused: bool,
    ) -> Result<(DVector<f64>, DMatrix<f64>), UkfError> {
        let n = self.x.len();
        let count = n + 1;
        let scale = libm::sqrt(n as f64 + self.weights.lambda);
        // Eq. (8.2) state by state: point 0 is the mean, point 1 + c adds column c of scale L.
        let mut rows = Vec::from_iter(core::iter::repeat_n(0.0, n * count));
        for r in 0..n {
            let row = &mut rows[r * count..(r + 1) * count];
            row.fill(self.x[r]);
            for c in 0..=r {
                row[1 + c] += scale * l[(r, c)];
            }
        }
        f.propagate_rows(&mut rows, count, u);
        if !all_finite(&rows) {
            return Err(UkfError::NonFinite("a propagated sigma point"));
        }
        let x_pred = DVector::from_fn(n, |r, _| rows[r * count]);
        if !points_unused {
            self.allocate_points();
            for r in 0..n {
                let row = &rows[r * count..(r + 1) * count];
                self.sigma[(r, 0)] = row[0];
                for i in 1..=n {
                    self.sigma[(r, i)] = row[i];
                    self.sigma[(r, i + n)] = 2.0 * row[0] - row[i];
                }
            }
        }
        // The plus points' deviations from the 0th point, point by point.
        let mut deviations = Vec::from_iter(core::iter::repeat_n(0.0, n * n));
        for r in 0..n {
            let row = &rows[r * count..(r + 1) * count];
            for (i, v) in row[1..].iter().enumerate() {
                deviations[i * n + r] = v - row[0];
            }
        }
        let weights = Vec::from_iter(core::iter::repeat_n(2.0 * self.weights.other, n));
        let spread = sum_of_outer_products(&deviations, n, &weights);
        Ok((x_pred, spread))
    }

    /// The sigma points' storage, on first use.
    fn allocate_points(&mut self) {
        let (n, m) = (self.x.len(), self.r.nrows());
        if self.sigma.ncols() != 2 * n + 1 {
            self.sigma = DMatrix::zeros(n, 2 * n + 1);
            self.zs = DMatrix::zeros(m, 2 * n + 1);
        }
    }

    /// Eq. (8.2): the mean, and the mean +- the columns of sqrt(n + lambda) L (L L^T = P).
    fn spread_sigma_points(&mut self, mean: &DVector<f64>, l: &DMatrix<f64>) {
        self.allocate_points();
        let n = mean.len();
        let scale = libm::sqrt(n as f64 + self.weights.lambda);
        for i in 0..2 * n + 1 {
            self.sigma.set_column(i, mean);
        }
        for c in 0..n {
            for r in c..n {
                let d = scale * l[(r, c)];
                self.sigma[(r, 1 + c)] += d;
                self.sigma[(r, 1 + n + c)] -= d;
            }
        }
    }
}

/// Sum of weighted deviations from the 0th column plus that column (Eq. 8.5 rearranged).
fn weighted_mean(points: &DMatrix<f64>, w: &Weights) -> DVector<f64> {
    let base = points.column(0).into_owned();
    let mut mean = base.clone();
    for i in 1..points.ncols() {
        mean.axpy(w.mean(i), &(points.column(i) - &base), 1.0);
    }
    // The 0th point's own deviation is zero: its weight drops out.
    mean
}

fn deviations(points: &DMatrix<f64>, mean: &DVector<f64>) -> DMatrix<f64> {
    let mut d = points.clone();
    for mut c in d.column_iter_mut() {
        c -= mean;
    }
    d
}

fn weighted_columns(d: &DMatrix<f64>, w: &Weights) -> DMatrix<f64> {
    let mut out = d.clone();
    for (i, mut c) in out.column_iter_mut().enumerate() {
        c *= w.cov(i);
    }
    out
}

/// sum over k of w_k v_k v_k^T, the `vectors` laid one after the other (`n` values each). The
/// lower triangle is summed row by row, four vectors at a time (each entry loaded and stored
/// once per four products; the loop over a row's columns is independent, so it vectorises
/// without reassociating any sum), and mirrored.
fn sum_of_outer_products(vectors: &[f64], n: usize, weights: &[f64]) -> DMatrix<f64> {
    debug_assert_eq!(vectors.len(), n * weights.len());
    let mut p = Vec::from_iter(core::iter::repeat_n(0.0, n * n));
    let v = |k: usize| &vectors[k * n..(k + 1) * n];
    let mut k = 0;
    while k + 4 <= weights.len() {
        let [v0, v1, v2, v3] = [v(k), v(k + 1), v(k + 2), v(k + 3)];
        for r in 0..n {
            let w = [0, 1, 2, 3].map(|j| weights[k + j] * v(k + j)[r]);
            let row = &mut p[r * n..=r * n + r];
            let columns = v0[..=r].iter().zip(&v1[..=r]).zip(&v2[..=r]).zip(&v3[..=r]);
            for (pc, (((a, b), c), d)) in row.iter_mut().zip(columns) {
                *pc += w[0] * a + w[1] * b + w[2] * c + w[3] * d;
            }
        }
        k += 4;
    }
    for k in k..weights.len() {
        let vk = v(k);
        for r in 0..n {
            let w = weights[k] * vk[r];
            axpy(&mut p[r * n..=r * n + r], w, &vk[..=r]);
        }
    }
    // Row-major lower triangle mirrored: the symmetric matrix reads the same column-major.
    for r in 0..n {
        for c in 0..r {
            p[c * n + r] = p[r * n + c];
        }
    }
    DMatrix::from_vec(n, n, p)
}

/// Whether every value is finite: x * 0 is 0 for a finite x and NaN for an infinite or NaN
/// one, summed in four lanes (no branch per value, so the loop vectorises).
fn all_finite(values: &[f64]) -> bool {
    let mut lanes = [0.0; 4];
    let mut chunks = values.chunks_exact(4);
    for c in &mut chunks {
        for (l, v) in lanes.iter_mut().zip(c) {
            *l += v * 0.0;
        }
    }
    let tail: f64 = chunks.remainder().iter().map(|v| v * 0.0).sum();
    lanes[0] + lanes[1] + lanes[2] + lanes[3] + tail == 0.0
}

/// y += a x.
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (v, u) in y.iter_mut().zip(x) {
        *v += a * u;
    }
}

fn symmetrise(p: &mut DMatrix<f64>) {
    let n = p.nrows();
    for r in 0..n {
        for c in r + 1..n {
            let v = 0.5 * (p[(r, c)] + p[(c, r)]);
            p[(r, c)] = v;
            p[(c, r)] = v;
        }
    }
}

/// The Cholesky factor of `a`, jittering its diagonal when it is not positive definite.
fn cholesky_regularised(
    a: &DMatrix<f64>,
    info: &mut StepInfo,
    what: &'static str,
) -> Result<DMatrix<f64>, UkfError> {
    if let Some(l) = cholesky_lower(a) {
        return Ok(l);
    }
    let mut b = a.clone();
    symmetrise(&mut b);
    let n = b.nrows().max(1);
    let scale = (b.trace().abs() / n as f64).max(f64::MIN_POSITIVE);
    let mut jitter = 1e-12 * scale;
    for _ in 0..MAX_JITTER_TRIES {
        info.regularisations += 1;
        let mut c = b.clone();
        for i in 0..c.nrows() {
            c[(i, i)] += jitter;
        }
        if let Some(l) = cholesky_lower(&c) {
            return Ok(l);
        }
        jitter *= 10.0;
    }
    Err(UkfError::NotPositiveDefinite(what))
}

/// The lower Cholesky factor L of a symmetric `a` (L L^T = a; its lower triangle is read), or
/// `None` when a pivot is not positive and finite. Column by column (left-looking): column j
/// is a's column less the columns before it, weighted by row j of L, four columns at a time
/// (contiguous in the column-major storage, independent along the column, so the loop
/// vectorises).
fn cholesky_lower(a: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let mut l = Vec::from_iter(core::iter::repeat_n(0.0, n * n));
    for j in 0..n {
        let (done, rest) = l.split_at_mut(j * n);
        let column = &mut rest[j..n];
        column.copy_from_slice(&a.as_slice()[j * n + j..(j + 1) * n]);
        let earlier = |k: usize| &done[k * n + j..(k + 1) * n];
        let mut k = 0;
        while k + 4 <= j {
            let [c0, c1, c2, c3] = [earlier(k), earlier(k + 1), earlier(k + 2), earlier(k + 3)];
            let w = [c0[0], c1[0], c2[0], c3[0]];
            let others = c0.iter().zip(c1).zip(c2).zip(c3);
            for (x, (((a, b), c), d)) in column.iter_mut().zip(others) {
                *x -= w[0] * a + w[1] * b + w[2] * c + w[3] * d;
            }
            k += 4;
        }
        for k in k..j {
            let ck = earlier(k);
            axpy(column, -ck[0], ck);
        }
        let pivot = column[0];
        if !(pivot > 0.0 && pivot.is_finite()) {
            return None;
        }
        let d = libm::sqrt(pivot);
        let inverse = 1.0 / d;
        column[0] = d;
        for x in &mut column[1..] {
            *x *= inverse;
        }
    }
    Some(DMatrix::from_vec(n, n, l))
}

#[cfg(test)]
mod tests;
