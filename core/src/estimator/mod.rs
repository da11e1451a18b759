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
}

/// The observation model z = h(x, u) (Eq. 8.7).
pub trait ObservationModel {
    /// Observation length.
    fn dimension(&self) -> usize;
    /// `z = h(x, u)`.
    fn observe(&self, x: &[f64], input: &[f64], z: &mut [f64]);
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
    /// Sigma points, one per column (n x 2n+1).
    sigma: DMatrix<f64>,
    /// Their observations (m x 2n+1).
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
            sigma: DMatrix::zeros(n, 2 * n + 1),
            zs: DMatrix::zeros(m, 2 * n + 1),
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
        self.sigma.ncols()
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
        if !z.iter().chain(u).all(|v| v.is_finite()) {
            return Err(UkfError::NonFinite("the observation or input"));
        }
        let mut info = StepInfo::default();
        // 1. Sigma points, Eq. (8.2): x +- columns of sqrt((n + lambda) P).
        let l = cholesky_regularised(&self.p, &mut info, "P_xx")?.l();
        let mean = self.x.clone();
        self.spread_sigma_points(&mean, &l);
        // 2. Propagation, Eq. (8.4), with the shared work done once at the mean.
        f.prepare(self.x.as_slice(), u);
        for i in 0..2 * n + 1 {
            f.propagate(self.sigma.column_mut(i).as_mut_slice(), u);
        }
        if !self.sigma.iter().all(|v| v.is_finite()) {
            return Err(UkfError::NonFinite("a propagated sigma point"));
        }
        // 3. Predicted mean, Eq. (8.5), and covariance, Eq. (8.9).
        let x_pred = weighted_mean(&self.sigma, &self.weights);
        let dx = deviations(&self.sigma, &x_pred);
        let dxw = weighted_columns(&dx, &self.weights);
        let p_pred = &dxw * dx.transpose() + &self.q;
        let dxw = if self.params.redraw {
            let l = cholesky_regularised(&p_pred, &mut info, "P_xx(k|k-1)")?.l();
            self.spread_sigma_points(&x_pred, &l);
            weighted_columns(&deviations(&self.sigma, &x_pred), &self.weights)
        } else {
            dxw
        };
        // 4.-5. Observations of the propagated points and their mean, Eq. (8.7)-(8.8).
        let mut zi = Vec::from_iter(core::iter::repeat_n(0.0, m));
        for i in 0..2 * n + 1 {
            h.observe(self.sigma.column(i).as_slice(), u, &mut zi);
            self.zs.set_column(i, &DVector::from_column_slice(&zi));
        }
        let z_pred = weighted_mean(&self.zs, &self.weights);
        // 6. Innovation covariance and cross correlation, Eq. (8.10)-(8.11).
        let dz = deviations(&self.zs, &z_pred);
        let pzz = &weighted_columns(&dz, &self.weights) * dz.transpose() + &self.r;
        let pxz = &dxw * dz.transpose();
        // 7. Gain, Eq. (8.12): K = P_xz P_zz^-1, through the Cholesky factor of P_zz.
        let lzz = cholesky_regularised(&pzz, &mut info, "P_zz")?;
        let k = lzz.solve(&pxz.transpose()).transpose();
        // 8.-9. Update, Eq. (8.13)-(8.14).
        let innovation = DVector::from_column_slice(z) - &z_pred;
        let x_new = &x_pred + &k * innovation;
        let mut p_new = &p_pred - &k * pzz * k.transpose();
        symmetrise(&mut p_new);
        if !(x_new.iter().chain(p_new.iter()).all(|v| v.is_finite())) {
            return Err(UkfError::NonFinite("the estimate"));
        }
        self.x = x_new;
        self.p = p_new;
        Ok(info)
    }
}

impl Ukf {
    /// Eq. (8.2): the mean, and the mean +- the columns of sqrt(n + lambda) L (L L^T = P).
    fn spread_sigma_points(&mut self, mean: &DVector<f64>, l: &DMatrix<f64>) {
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
) -> Result<nalgebra::Cholesky<f64, nalgebra::Dyn>, UkfError> {
    if let Some(c) = a.clone().cholesky() {
        return Ok(c);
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
        if let Some(l) = c.cholesky() {
            return Ok(l);
        }
        jitter *= 10.0;
    }
    Err(UkfError::NotPositiveDefinite(what))
}

#[cfg(test)]
mod tests;
