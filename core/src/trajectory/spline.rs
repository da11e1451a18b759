//! Cubic spline interpolation with MATLAB's `spline` end conditions (Section 7.3: "the MATLAB
//! function spline is used"): not-a-knot for four or more points, the interpolating parabola for
//! three, the line for two. Also a clamped variant (given end slopes) for the swing foot.

use alloc::vec::Vec;
use core::fmt;

/// A piecewise cubic: on `[x_i, x_{i+1}]`, `s(t) = y_i + b_i d + c_i d^2 + e_i d^3`, `d = t - x_i`.
#[derive(Clone, Debug, PartialEq)]
pub struct CubicSpline {
    x: Vec<f64>,
    /// Per interval: [y_i, b_i, c_i, e_i].
    coef: Vec<[f64; 4]>,
}

/// Why a spline cannot be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SplineError {
    /// Fewer than two points, or x and y of different lengths.
    TooFewPoints,
    /// The x values are not strictly increasing (or not finite).
    NotIncreasing,
    /// A y value is not finite.
    NonFinite,
}

impl fmt::Display for SplineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SplineError::TooFewPoints => "a spline needs at least two points, as many x as y",
            SplineError::NotIncreasing => "spline knots must be finite and strictly increasing",
            SplineError::NonFinite => "spline values must be finite",
        })
    }
}

fn check(x: &[f64], y: &[f64]) -> Result<(), SplineError> {
    if x.len() < 2 || x.len() != y.len() {
        return Err(SplineError::TooFewPoints);
    }
    if !x.windows(2).all(|w| w[1] > w[0]) || !x.iter().all(|v| v.is_finite()) {
        return Err(SplineError::NotIncreasing);
    }
    if !y.iter().all(|v| v.is_finite()) {
        return Err(SplineError::NonFinite);
    }
    Ok(())
}

/// Solves a tridiagonal system in place (Thomas algorithm): `sub[i] u[i-1] + diag[i] u[i] +
/// sup[i] u[i+1] = rhs[i]`. The systems built here are diagonally dominant.
fn solve_tridiagonal(sub: &[f64], diag: &mut [f64], sup: &[f64], rhs: &mut [f64]) {
    let n = diag.len();
    for i in 1..n {
        let w = sub[i] / diag[i - 1];
        diag[i] -= w * sup[i - 1];
        rhs[i] -= w * rhs[i - 1];
    }
    rhs[n - 1] /= diag[n - 1];
    for i in (0..n - 1).rev() {
        rhs[i] = (rhs[i] - sup[i] * rhs[i + 1]) / diag[i];
    }
}

impl CubicSpline {
    /// MATLAB's `spline(x, y)`: not-a-knot ends (n >= 4), parabola (n = 3), line (n = 2).
    pub fn not_a_knot(x: &[f64], y: &[f64]) -> Result<Self, SplineError> {
        check(x, y)?;
        let n = x.len();
        if n == 2 {
            let slope = (y[1] - y[0]) / (x[1] - x[0]);
            return Ok(Self::from_second_derivatives(
                x,
                y,
                &[0.0, 0.0],
                Some(slope),
            ));
        }
        let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        let delta: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
        if n == 3 {
            // The parabola through the three points: constant second derivative.
            let m = 2.0 * (delta[1] - delta[0]) / (h[0] + h[1]);
            return Ok(Self::from_second_derivatives(x, y, &[m, m, m], None));
        }
        // Unknowns: second derivatives M_1..M_{n-2}; rows i = 1..n-2:
        //   h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (delta_i - delta_{i-1}).
        // Not-a-knot (third derivative continuous at x_1 and x_{n-2}) eliminates M_0 and M_{n-1}:
        //   M_0 = ((h_0 + h_1) M_1 - h_0 M_2) / h_1, and the mirror image at the end.
        let k = n - 2;
        let mut sub = alloc::vec![0.0; k];
        let mut diag = alloc::vec![0.0; k];
        let mut sup = alloc::vec![0.0; k];
        let mut rhs = alloc::vec![0.0; k];
        for r in 0..k {
            let i = r + 1;
            sub[r] = h[i - 1];
            diag[r] = 2.0 * (h[i - 1] + h[i]);
            sup[r] = h[i];
            rhs[r] = 6.0 * (delta[i] - delta[i - 1]);
        }
        let (h0, h1) = (h[0], h[1]);
        diag[0] += h0 * (h0 + h1) / h1;
        sup[0] -= h0 * h0 / h1;
        let (ha, hb) = (h[n - 3], h[n - 2]);
        diag[k - 1] += hb * (ha + hb) / ha;
        sub[k - 1] -= hb * hb / ha;
        solve_tridiagonal(&sub, &mut diag, &sup, &mut rhs);
        let mut m = alloc::vec![0.0; n];
        m[1..n - 1].copy_from_slice(&rhs);
        m[0] = ((h0 + h1) * m[1] - h0 * m[2]) / h1;
        m[n - 1] = ((ha + hb) * m[n - 2] - hb * m[n - 3]) / ha;
        Ok(Self::from_second_derivatives(x, y, &m, None))
    }

    /// Spline with the first derivative given at both ends ("complete" or clamped spline).
    pub fn clamped(
        x: &[f64],
        y: &[f64],
        slope_start: f64,
        slope_end: f64,
    ) -> Result<Self, SplineError> {
        check(x, y)?;
        if !(slope_start.is_finite() && slope_end.is_finite()) {
            return Err(SplineError::NonFinite);
        }
        let n = x.len();
        let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        let delta: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
        // Unknowns M_0..M_{n-1}; end rows from s'(x_0) = slope_start, s'(x_{n-1}) = slope_end.
        let mut sub = alloc::vec![0.0; n];
        let mut diag = alloc::vec![0.0; n];
        let mut sup = alloc::vec![0.0; n];
        let mut rhs = alloc::vec![0.0; n];
        diag[0] = 2.0 * h[0];
        sup[0] = h[0];
        rhs[0] = 6.0 * (delta[0] - slope_start);
        for i in 1..n - 1 {
            sub[i] = h[i - 1];
            diag[i] = 2.0 * (h[i - 1] + h[i]);
            sup[i] = h[i];
            rhs[i] = 6.0 * (delta[i] - delta[i - 1]);
        }
        sub[n - 1] = h[n - 2];
        diag[n - 1] = 2.0 * h[n - 2];
        rhs[n - 1] = 6.0 * (slope_end - delta[n - 2]);
        solve_tridiagonal(&sub, &mut diag, &sup, &mut rhs);
        Ok(Self::from_second_derivatives(x, y, &rhs, None))
    }

    /// Coefficients from the knot values and second derivatives M_i (for n = 2, `line_slope`).
    fn from_second_derivatives(x: &[f64], y: &[f64], m: &[f64], line_slope: Option<f64>) -> Self {
        let n = x.len();
        let mut coef = Vec::with_capacity(n - 1);
        for i in 0..n - 1 {
            let h = x[i + 1] - x[i];
            if let Some(s) = line_slope {
                coef.push([y[i], s, 0.0, 0.0]);
                continue;
            }
            let b = (y[i + 1] - y[i]) / h - h * (2.0 * m[i] + m[i + 1]) / 6.0;
            coef.push([y[i], b, 0.5 * m[i], (m[i + 1] - m[i]) / (6.0 * h)]);
        }
        Self {
            x: x.to_vec(),
            coef,
        }
    }

    /// The knots.
    pub fn knots(&self) -> &[f64] {
        &self.x
    }

    /// Index of the interval holding `t` (the first / last interval extrapolates).
    #[inline]
    fn interval(&self, t: f64) -> usize {
        let i = self.x.partition_point(|&xk| xk <= t);
        i.saturating_sub(1).min(self.coef.len() - 1)
    }

    /// The interval holding `t`, for [`CubicSpline::value_in`]: splines on the same knots can
    /// share one look-up.
    #[inline]
    pub fn locate(&self, t: f64) -> usize {
        self.interval(t)
    }

    /// Value at `t` in interval `i` (from [`CubicSpline::locate`] on a spline with the same knots).
    #[inline]
    pub fn value_in(&self, i: usize, t: f64) -> f64 {
        let d = t - self.x[i];
        let [a, b, c, e] = self.coef[i];
        a + d * (b + d * (c + d * e))
    }

    /// Value, first and second derivative at `t` (outside the knots: the end pieces extended).
    #[inline]
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let i = self.interval(t);
        let d = t - self.x[i];
        let [a, b, c, e] = self.coef[i];
        (
            a + d * (b + d * (c + d * e)),
            b + d * (2.0 * c + 3.0 * e * d),
            2.0 * c + 6.0 * e * d,
        )
    }

    /// Value at `t`.
    #[inline]
    pub fn value(&self, t: f64) -> f64 {
        self.eval(t).0
    }
}

/// Keyframes joined by one cubic per segment with zero slope at both of its ends: MATLAB's
/// `spline(x, [0 y 0])` applied to each pair of consecutive keyframes. On two points that clamped
/// spline is the cubic Hermite step `y0 + (y1 - y0) (3 s^2 - 2 s^3)`, monotone between its ends,
/// so the curve never leaves the range of its two keyframes: a keyframe's value is the extreme of
/// the motion near it, as Table 7.1 names its "min" and "max" values (`docs/trajectory.md`, "no
/// overshoot"). First derivatives are continuous (zero at every keyframe), second derivatives
/// jump at the keyframes.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentSpline {
    x: Vec<f64>,
    y: Vec<f64>,
}

impl SegmentSpline {
    /// Keyframes at strictly increasing, finite `x` with finite values `y` (at least two).
    pub fn new(x: &[f64], y: &[f64]) -> Result<Self, SplineError> {
        check(x, y)?;
        Ok(Self {
            x: x.to_vec(),
            y: y.to_vec(),
        })
    }

    /// The keyframe times.
    pub fn knots(&self) -> &[f64] {
        &self.x
    }

    /// The keyframe values.
    pub fn values(&self) -> &[f64] {
        &self.y
    }

    /// Value, first and second derivative at `t`; outside the keyframes the end values hold.
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let n = self.x.len();
        if t <= self.x[0] {
            return (self.y[0], 0.0, 0.0);
        }
        if t >= self.x[n - 1] {
            return (self.y[n - 1], 0.0, 0.0);
        }
        let i = self.x.partition_point(|&xk| xk <= t) - 1;
        let h = self.x[i + 1] - self.x[i];
        let s = (t - self.x[i]) / h;
        let dy = self.y[i + 1] - self.y[i];
        (
            self.y[i] + dy * s * s * (3.0 - 2.0 * s),
            dy * 6.0 * s * (1.0 - s) / h,
            dy * (6.0 - 12.0 * s) / (h * h),
        )
    }

    /// Value at `t`.
    #[inline]
    pub fn value(&self, t: f64) -> f64 {
        self.eval(t).0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Lcg;

    #[test]
    fn not_a_knot_reproduces_cubics_exactly() {
        // Not-a-knot is exact for any cubic (MATLAB: spline(0:3, x.^3) is x.^3).
        let p = |t: f64| 2.0 - t + 0.5 * t * t - 0.25 * t * t * t;
        let x = [0.0, 0.7, 1.5, 3.0, 3.2, 5.0];
        let y = x.map(p);
        let s = CubicSpline::not_a_knot(&x, &y).unwrap();
        for k in 0..=50 {
            let t = 5.0 * k as f64 / 50.0;
            let (v, d, dd) = s.eval(t);
            assert!((v - p(t)).abs() < 1e-12);
            assert!((d - (-1.0 + t - 0.75 * t * t)).abs() < 1e-11);
            assert!((dd - (1.0 - 1.5 * t)).abs() < 1e-10);
        }
        let four = CubicSpline::not_a_knot(&[0.0, 1.0, 2.0, 3.0], &[0.0, 1.0, 8.0, 27.0]).unwrap();
        assert!((four.value(1.5) - 3.375).abs() < 1e-12);
    }

    #[test]
    fn matlab_reference_values() {
        // Reference values from SciPy's CubicSpline(bc_type="not-a-knot"), which implements
        // MATLAB's spline end conditions (SciPy 1.17.1).
        let s = CubicSpline::not_a_knot(&[0.0, 1.0, 2.0, 3.0, 4.0], &[0.0, 1.0, 0.0, 1.0, 0.0])
            .unwrap();
        assert!((s.value(0.5) - 1.125).abs() < 1e-14);
        assert!((s.value(2.5) - 0.375).abs() < 1e-14);
        assert!((s.value(3.7) - 0.867).abs() < 1e-14);
        let (_, d, dd) = s.eval(1.25);
        assert!((d + 1.3125).abs() < 1e-14 && (dd + 0.5).abs() < 1e-14);
        let x = [0.0, 0.5, 1.7, 2.0, 3.5, 6.0];
        let y = [1.0, -0.3, 0.8, 0.2, -1.1, 0.4];
        let s = CubicSpline::not_a_knot(&x, &y).unwrap();
        let expect = [
            (0.25, 0.015812295502449114),
            (1.0, 0.22564582020960766),
            (2.7, -0.8615613169708718),
            (5.5, 0.205987342747862),
            (6.5, 0.33845298184340766), // extrapolated with the last piece, as MATLAB does
        ];
        for (t, v) in expect {
            assert!(
                (s.value(t) - v).abs() < 1e-13,
                "s({t}) = {} vs {v}",
                s.value(t)
            );
        }
        // Not-a-knot: the third derivative is the same on both sides of x_1 and x_{n-2}.
        let third = |i: usize| 6.0 * s.coef[i][3];
        assert!((third(0) - third(1)).abs() < 1e-10);
        assert!((third(3) - third(4)).abs() < 1e-10);
        // Clamped (SciPy bc_type="clamped": zero end slopes).
        let c = CubicSpline::clamped(&[6.0, 9.0, 15.0], &[0.0, 0.04, 0.0], 0.0, 0.0).unwrap();
        assert!((c.value(12.0) - 0.0275).abs() < 1e-15);
        assert!((c.value(7.0) - 0.00814814814814815).abs() < 1e-15);
    }

    /// An independent not-a-knot spline: 4 (n-1) polynomial coefficients from a dense system of
    /// interpolation, C1, C2 and not-a-knot conditions, solved by Gaussian elimination.
    fn dense_not_a_knot(x: &[f64], y: &[f64]) -> impl Fn(f64) -> f64 {
        let n = x.len();
        let p = n - 1;
        let u = 4 * p;
        let mut a = alloc::vec![alloc::vec![0.0; u + 1]; u];
        let mut row = 0;
        let put =
            |a: &mut Vec<Vec<f64>>, r: usize, piece: usize, d: f64, order: usize, sign: f64| {
                // derivative `order` of piece's polynomial at local d, coefficients a0..a3
                for k in order..4 {
                    let mut f = 1.0;
                    for j in 0..order {
                        f *= (k - j) as f64;
                    }
                    a[r][4 * piece + k] += sign * f * libm::pow(d, (k - order) as f64);
                }
            };
        for i in 0..p {
            let h = x[i + 1] - x[i];
            put(&mut a, row, i, 0.0, 0, 1.0);
            a[row][u] = y[i];
            row += 1;
            put(&mut a, row, i, h, 0, 1.0);
            a[row][u] = y[i + 1];
            row += 1;
        }
        for i in 0..p - 1 {
            let h = x[i + 1] - x[i];
            for order in 1..3 {
                put(&mut a, row, i, h, order, 1.0);
                put(&mut a, row, i + 1, 0.0, order, -1.0);
                row += 1;
            }
        }
        for i in [0, p - 2] {
            let h = x[i + 1] - x[i];
            put(&mut a, row, i, h, 3, 1.0);
            put(&mut a, row, i + 1, 0.0, 3, -1.0);
            row += 1;
        }
        assert_eq!(row, u);
        for c in 0..u {
            let piv = (c..u)
                .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
                .unwrap();
            a.swap(c, piv);
            for r in 0..u {
                if r != c {
                    let f = a[r][c] / a[c][c];
                    for k in c..=u {
                        a[r][k] -= f * a[c][k];
                    }
                }
            }
        }
        let coef: Vec<f64> = (0..u).map(|i| a[i][u] / a[i][i]).collect();
        let xs = x.to_vec();
        move |t: f64| {
            let i = xs.partition_point(|&v| v <= t).saturating_sub(1).min(p - 1);
            let d = t - xs[i];
            (0..4)
                .map(|k| coef[4 * i + k] * libm::pow(d, k as f64))
                .sum()
        }
    }

    #[test]
    fn matches_the_dense_reference_on_random_data_and_is_c2() {
        let mut rng = Lcg(9);
        for n in 4..14 {
            let mut x = alloc::vec![0.0];
            for _ in 1..n {
                let last = *x.last().unwrap();
                x.push(last + rng.range(0.2, 2.0));
            }
            let y: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
            let s = CubicSpline::not_a_knot(&x, &y).unwrap();
            let dense = dense_not_a_knot(&x, &y);
            for k in 0..=200 {
                let t = x[0] + (x[n - 1] - x[0]) * k as f64 / 200.0;
                assert!((s.value(t) - dense(t)).abs() < 1e-9, "n = {n}");
            }
            // Interpolates, and value, slope and curvature are continuous at every knot.
            for i in 1..n - 1 {
                assert!((s.value(x[i]) - y[i]).abs() < 1e-12);
                let r = s.eval(x[i]);
                let left = {
                    let [a, b, c, e] = s.coef[i - 1];
                    let d = x[i] - x[i - 1];
                    (
                        a + d * (b + d * (c + d * e)),
                        b + d * (2.0 * c + 3.0 * e * d),
                        2.0 * c + 6.0 * e * d,
                    )
                };
                assert!(
                    (left.0 - r.0).abs() < 1e-12
                        && (left.1 - r.1).abs() < 1e-9
                        && (left.2 - r.2).abs() < 1e-8
                );
            }
        }
    }

    #[test]
    fn small_cases_and_errors() {
        let line = CubicSpline::not_a_knot(&[0.0, 2.0], &[1.0, 5.0]).unwrap();
        assert_eq!(line.eval(1.0), (3.0, 2.0, 0.0));
        let par = CubicSpline::not_a_knot(&[0.0, 1.0, 2.0], &[0.0, 1.0, 4.0]).unwrap();
        assert!((par.value(1.5) - 2.25).abs() < 1e-12, "parabola t^2");
        assert_eq!(
            CubicSpline::not_a_knot(&[0.0], &[1.0]),
            Err(SplineError::TooFewPoints)
        );
        assert_eq!(
            CubicSpline::not_a_knot(&[0.0, 0.0, 1.0], &[1.0, 2.0, 3.0]),
            Err(SplineError::NotIncreasing)
        );
        assert_eq!(
            CubicSpline::not_a_knot(&[0.0, 1.0], &[1.0, f64::NAN]),
            Err(SplineError::NonFinite)
        );
    }

    #[test]
    fn clamped_holds_the_end_slopes() {
        let s = CubicSpline::clamped(&[6.0, 9.0, 15.0], &[0.0, 0.04, 0.0], 0.0, 0.0).unwrap();
        assert!(s.eval(6.0).1.abs() < 1e-15 && s.eval(15.0).1.abs() < 1e-15);
        assert!((s.value(9.0) - 0.04).abs() < 1e-15);
        // Clamped is exact for cubics too.
        let p = |t: f64| t * t * t - t;
        let x = [0.0, 0.5, 1.3, 2.0];
        let c = CubicSpline::clamped(&x, &x.map(p), -1.0, 3.0 * 4.0 - 1.0).unwrap();
        assert!((c.value(1.7) - p(1.7)).abs() < 1e-12);
    }

    #[test]
    fn segment_spline_is_matlab_spline_per_segment_with_zero_end_slopes() {
        // Each segment equals the clamped spline through its two keyframes with zero slopes, and
        // stays inside the range of its keyframes.
        let x = [0.0, 3.0, 6.0, 9.0, 15.0];
        let y = [0.78, 0.81, 0.81, 0.80, 0.78];
        let s = SegmentSpline::new(&x, &y).unwrap();
        for i in 0..4 {
            let c = CubicSpline::clamped(&x[i..i + 2], &y[i..i + 2], 0.0, 0.0).unwrap();
            for k in 0..=20 {
                let t = x[i] + (x[i + 1] - x[i]) * k as f64 / 20.0;
                let (v, d, _) = s.eval(t);
                let (cv, cd, _) = c.eval(t);
                assert!((v - cv).abs() < 1e-14 && (d - cd).abs() < 1e-12, "{t}");
                assert!(v >= y[i].min(y[i + 1]) - 1e-15 && v <= y[i].max(y[i + 1]) + 1e-15);
            }
        }
        assert_eq!(s.value(-1.0), 0.78);
        assert_eq!(s.value(20.0), 0.78);
        assert_eq!(
            SegmentSpline::new(&[0.0, 0.0], &[1.0, 2.0]),
            Err(SplineError::NotIncreasing)
        );
    }
}
