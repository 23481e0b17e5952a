//! Cubic splines for the EMD envelopes: scipy's `CubicSpline` with
//! not-a-knot ends, and PyEMD's natural 3-point spline.
//!
//! # Not-a-knot cubic spline (`scipy.interpolate.CubicSpline(x, y)`)
//! For knots `x_0 < … < x_{n-1}` (`n ≥ 4`), `Δ_i = x_{i+1} − x_i` and slopes
//! `m_i = (y_{i+1} − y_i)/Δ_i`, the derivatives `s_i` solve the tridiagonal system
//!
//! ```text
//! Δ_i s_{i-1} + 2(Δ_{i-1} + Δ_i) s_i + Δ_{i-1} s_{i+1} = 3(Δ_i m_{i-1} + Δ_{i-1} m_i),  i = 1..n-2
//! Δ_1 s_0 + (x_2 − x_0) s_1 = ((Δ_0 + 2(x_2 − x_0)) Δ_1 m_0 + Δ_0² m_1) / (x_2 − x_0)
//! (x_{n-1} − x_{n-3}) s_{n-2} + Δ_{n-3} s_{n-1} = (Δ_{n-2}² m_{n-3} + (2(x_{n-1} − x_{n-3}) + Δ_{n-2}) Δ_{n-3} m_{n-2}) / (x_{n-1} − x_{n-3})
//! ```
//!
//! (the last two rows make the third derivative continuous at `x_1` and
//! `x_{n-2}`). The system is solved like LAPACK's `dgtsv` (Gaussian elimination
//! with partial pivoting, which scipy's `solve_banded` calls for a tridiagonal
//! matrix), and each piece is the cubic Hermite polynomial
//! `p(u) = y_i + s_i u + c_1 u² + c_0 u³`, `u = t − x_i`, with
//! `τ = (s_i + s_{i+1} − 2 m_i)/Δ_i`, `c_0 = τ/Δ_i`, `c_1 = (m_i − s_i)/Δ_i − τ`,
//! summed in scipy's `PPoly` order. Points outside `[x_0, x_{n-1}]` are
//! extrapolated with the end pieces (scipy's default `extrapolate=True`).
//!
//! # Natural 3-point spline (PyEMD `splines.cubic_spline_3pts`)
//! Through three knots, with zero second derivative at both ends; used by
//! PyEMD when an envelope has exactly three knots.
use crate::error::Error;

/// A piecewise cubic in scipy's local power basis.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    x: Vec<f64>,
    /// Per interval `[c0, c1, c2, c3]`: `p(u) = c3 + c2 u + c1 u² + c0 u³`.
    coef: Vec<[f64; 4]>,
}

fn check_knots(x: &[f64], y: &[f64], min: usize) -> Result<(), Error> {
    if x.len() != y.len() {
        return Err(Error::InvalidKnots {
            reason: format!("{} positions but {} values", x.len(), y.len()),
        });
    }
    if x.len() < min {
        return Err(Error::InvalidKnots {
            reason: format!("{} knots given but at least {min} are needed", x.len()),
        });
    }
    if let Some(i) = x.iter().chain(y).position(|v| !v.is_finite()) {
        return Err(Error::InvalidKnots {
            reason: format!("non-finite knot coordinate at position {i}"),
        });
    }
    // (finite checked above, so `<=` is the negation of `>`)
    if let Some(i) = x.windows(2).position(|w| w[1] <= w[0]) {
        return Err(Error::InvalidKnots {
            reason: format!(
                "positions must be strictly increasing, but x[{}] = {} >= x[{}] = {}",
                i,
                x[i],
                i + 1,
                x[i + 1]
            ),
        });
    }
    Ok(())
}

/// Solves a tridiagonal system like LAPACK `dgtsv` with one right-hand side
/// (Gaussian elimination with partial pivoting). `dl`: sub-diagonal (n-1),
/// `d`: diagonal (n), `du`: super-diagonal (n-1), `b`: right-hand side (n),
/// overwritten by the solution.
fn dgtsv(dl: &mut [f64], d: &mut [f64], du: &mut [f64], b: &mut [f64]) -> Result<(), Error> {
    let n = d.len();
    let singular = || Error::InvalidKnots {
        reason: "the spline system is singular".to_string(),
    };
    if n == 0 {
        return Ok(());
    }
    for i in 0..n.saturating_sub(2) {
        if d[i].abs() >= dl[i].abs() {
            if d[i] != 0.0 {
                let fact = dl[i] / d[i];
                d[i + 1] -= fact * du[i];
                b[i + 1] -= fact * b[i];
            } else {
                return Err(singular());
            }
            dl[i] = 0.0;
        } else {
            let fact = d[i] / dl[i];
            d[i] = dl[i];
            let temp = d[i + 1];
            d[i + 1] = du[i] - fact * temp;
            dl[i] = du[i + 1];
            du[i + 1] = -fact * dl[i];
            du[i] = temp;
            let temp = b[i];
            b[i] = b[i + 1];
            b[i + 1] = temp - fact * b[i + 1];
        }
    }
    if n > 1 {
        let i = n - 2;
        if d[i].abs() < dl[i].abs() {
            let fact = d[i] / dl[i];
            d[i] = dl[i];
            let temp = d[i + 1];
            d[i + 1] = du[i] - fact * temp;
            du[i] = temp;
            let temp = b[i];
            b[i] = b[i + 1];
            b[i + 1] = temp - fact * b[i + 1];
        } else if d[i] != 0.0 {
            let fact = dl[i] / d[i];
            d[i + 1] -= fact * du[i];
            b[i + 1] -= fact * b[i];
        } else {
            return Err(singular());
        }
    }
    if d[n - 1] == 0.0 {
        return Err(singular());
    }
    b[n - 1] /= d[n - 1];
    if n > 1 {
        b[n - 2] = (b[n - 2] - du[n - 2] * b[n - 1]) / d[n - 2];
    }
    for i in (0..n.saturating_sub(2)).rev() {
        b[i] = (b[i] - du[i] * b[i + 1] - dl[i] * b[i + 2]) / d[i];
    }
    Ok(())
}

impl CubicSpline {
    /// The not-a-knot cubic spline through `(x_i, y_i)`, `n ≥ 4` knots with
    /// strictly increasing finite `x` (scipy's `CubicSpline(x, y)`).
    pub fn not_a_knot(x: &[f64], y: &[f64]) -> Result<Self, Error> {
        check_knots(x, y, 4)?;
        let n = x.len();
        let dx: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        let slope: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / dx[i]).collect();
        // Bands: d (diagonal), du (super), dl (sub), as scipy fills them.
        let mut d = vec![0.0; n];
        let mut du = vec![0.0; n - 1];
        let mut dl = vec![0.0; n - 1];
        let mut b = vec![0.0; n];
        for i in 1..n - 1 {
            d[i] = 2.0 * (dx[i - 1] + dx[i]);
            b[i] = 3.0 * (dx[i] * slope[i - 1] + dx[i - 1] * slope[i]);
        }
        du[1..n - 1].copy_from_slice(&dx[..n - 2]);
        dl[..n - 2].copy_from_slice(&dx[1..n - 1]);
        // not-a-knot at the start
        d[0] = dx[1];
        let d0 = x[2] - x[0];
        du[0] = d0;
        b[0] = ((dx[0] + 2.0 * d0) * dx[1] * slope[0] + dx[0] * dx[0] * slope[1]) / d0;
        // not-a-knot at the end
        d[n - 1] = dx[n - 3];
        let d1 = x[n - 1] - x[n - 3];
        dl[n - 2] = d1;
        b[n - 1] = (dx[n - 2] * dx[n - 2] * slope[n - 3]
            + (2.0 * d1 + dx[n - 2]) * dx[n - 3] * slope[n - 2])
            / d1;
        dgtsv(&mut dl, &mut d, &mut du, &mut b)?;
        Ok(Self::hermite(x, y, &b, &dx, &slope))
    }

    /// scipy's `CubicHermiteSpline` coefficients from knot derivatives `s`.
    fn hermite(x: &[f64], y: &[f64], s: &[f64], dx: &[f64], slope: &[f64]) -> Self {
        let coef = (0..x.len() - 1)
            .map(|i| {
                let t = (s[i] + s[i + 1] - 2.0 * slope[i]) / dx[i];
                [t / dx[i], (slope[i] - s[i]) / dx[i] - t, s[i], y[i]]
            })
            .collect();
        Self {
            x: x.to_vec(),
            coef,
        }
    }

    /// The knots.
    pub fn knots(&self) -> &[f64] {
        &self.x
    }

    /// Interval index of `t` like scipy's `find_interval_ascending`
    /// (`x_i ≤ t < x_{i+1}`, the last knot in the last interval,
    /// outside points in the end intervals).
    fn interval(&self, t: f64, hint: usize) -> usize {
        let n = self.x.len();
        if t >= self.x[n - 1] {
            return n - 2;
        }
        if t < self.x[0] {
            return 0;
        }
        let mut i = hint.min(n - 2);
        if t >= self.x[i] && t < self.x[i + 1] {
            return i;
        }
        // Binary search: the last i with x[i] <= t.
        i = self.x.partition_point(|&v| v <= t) - 1;
        i.min(n - 2)
    }

    fn eval_piece(&self, i: usize, t: f64) -> f64 {
        let s = t - self.x[i];
        let c = &self.coef[i];
        // scipy PPoly order: res = c3 + c2 s + c1 s² + c0 s³ with z = s^k.
        let mut res = 0.0;
        let mut z = 1.0;
        res += c[3] * z;
        z *= s;
        res += c[2] * z;
        z *= s;
        res += c[1] * z;
        z *= s;
        res += c[0] * z;
        res
    }

    /// Value at `t`.
    pub fn eval(&self, t: f64) -> f64 {
        self.eval_piece(self.interval(t, 0), t)
    }

    /// Values at the samples `t = 0, 1, …, out.len() − 1` (written into `out`),
    /// walking the intervals once.
    pub fn eval_samples_into(&self, out: &mut [f64]) {
        let nk = self.x.len();
        let mut i = 0;
        for (k, o) in out.iter_mut().enumerate() {
            let t = k as f64;
            while i + 2 < nk && t >= self.x[i + 1] {
                i += 1;
            }
            *o = self.eval_piece(i, t);
        }
    }

    /// Values at every `t` (fast for increasing `t`).
    pub fn eval_many(&self, t: &[f64]) -> Vec<f64> {
        let mut hint = 0;
        t.iter()
            .map(|&v| {
                hint = self.interval(v, hint);
                self.eval_piece(hint, v)
            })
            .collect()
    }
}

/// PyEMD's `cubic_spline_3pts(x, y, T)`: the natural cubic spline through
/// three knots, evaluated at the points of `t` inside `[x_0, x_2]` (the others
/// are skipped, as PyEMD returns only those). Returns `(t_inside, values)`.
pub fn natural_spline_3pts(
    x: [f64; 3],
    y: [f64; 3],
    t: &[f64],
) -> Result<(Vec<f64>, Vec<f64>), Error> {
    check_knots(&x, &y, 3)?;
    let [x0, x1, x2] = x;
    let [y0, y1, y2] = y;
    let (x1x0, x2x1) = (x1 - x0, x2 - x1);
    let (y1y0, y2y1) = (y1 - y0, y2 - y1);
    let (ix1x0, ix2x1) = (1.0 / x1x0, 1.0 / x2x1);
    // M k = v, M = [[2a, a, 0], [a, 2(a+b), b], [0, b, 2b]], a = 1/Δ0, b = 1/Δ1.
    let mut m = [
        [2.0 * ix1x0, ix1x0, 0.0],
        [ix1x0, 2.0 * (ix1x0 + ix2x1), ix2x1],
        [0.0, ix2x1, 2.0 * ix2x1],
    ];
    let v1 = 3.0 * y1y0 * ix1x0 * ix1x0;
    let v3 = 3.0 * y2y1 * ix2x1 * ix2x1;
    let mut v = [v1, v1 + v3, v3];
    // Gaussian elimination with partial pivoting (numpy.linalg.solve).
    for col in 0..3 {
        let p = (col..3)
            .max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()).then(b.cmp(&a)))
            .unwrap_or(col);
        m.swap(col, p);
        v.swap(col, p);
        if m[col][col] == 0.0 {
            return Err(Error::InvalidKnots {
                reason: "the 3-point spline system is singular".to_string(),
            });
        }
        for r in col + 1..3 {
            let f = m[r][col] / m[col][col];
            for c in col..3 {
                m[r][c] -= f * m[col][c];
            }
            v[r] -= f * v[col];
        }
    }
    let mut k = [0.0; 3];
    for r in (0..3).rev() {
        let mut acc = v[r];
        for c in r + 1..3 {
            acc -= m[r][c] * k[c];
        }
        k[r] = acc / m[r][r];
    }
    let a1 = k[0] * x1x0 - y1y0;
    let b1 = -k[1] * x1x0 + y1y0;
    let a2 = k[1] * x2x1 - y2y1;
    let b2 = -k[2] * x2x1 + y2y1;
    let mut ts = Vec::new();
    let mut q1 = Vec::new();
    let mut q2 = Vec::new();
    for &tv in t {
        if tv >= x0 && tv <= x2 {
            ts.push(tv);
        }
        if tv >= x0 && tv < x1 {
            let t1 = (tv - x0) / x1x0;
            let t11 = 1.0 - t1;
            q1.push(t11 * y0 + t1 * y1 + t1 * t11 * (a1 * t11 + b1 * t1));
        }
        if tv >= x1 && tv <= x2 {
            let t2 = (tv - x1) / x2x1;
            let t22 = 1.0 - t2;
            q2.push(t22 * y1 + t2 * y2 + t2 * t22 * (a2 * t22 + b2 * t2));
        }
    }
    q1.extend(q2);
    Ok((ts, q1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_a_cubic_exactly() {
        // A not-a-knot spline reproduces any cubic polynomial.
        let f = |t: f64| 0.5 * t * t * t - 2.0 * t * t + t - 3.0;
        let x = [0.0, 1.0, 2.5, 3.0, 4.7, 6.0, 9.0];
        let y: Vec<f64> = x.iter().map(|&v| f(v)).collect();
        let s = CubicSpline::not_a_knot(&x, &y).unwrap();
        for i in 0..=90 {
            let t = -0.5 + i as f64 * 0.1;
            assert!(
                (s.eval(t) - f(t)).abs() < 1e-10 * (1.0 + f(t).abs()),
                "t={t}"
            );
        }
        let many = s.eval_many(&[0.0, 0.5, 3.0, 9.0, 10.0]);
        for (t, v) in [0.0, 0.5, 3.0, 9.0, 10.0].iter().zip(many) {
            assert!((v - f(*t)).abs() < 1e-9);
        }
    }

    #[test]
    fn interpolates_knots_and_pivots() {
        // Irregular spacing forces row interchanges in the dgtsv elimination.
        let x = [0.0, 0.1, 0.2, 5.0, 5.05, 20.0];
        let y = [1.0, -1.0, 2.0, 0.5, 0.0, 3.0];
        let s = CubicSpline::not_a_knot(&x, &y).unwrap();
        for (&xi, &yi) in x.iter().zip(&y) {
            assert!((s.eval(xi) - yi).abs() < 1e-12);
        }
    }

    #[test]
    fn three_point_spline_is_natural_and_interpolates() {
        let (t, q) = natural_spline_3pts(
            [0.0, 2.0, 5.0],
            [1.0, 3.0, -1.0],
            &[-1.0, 0.0, 1.0, 2.0, 3.0, 5.0, 6.0],
        )
        .unwrap();
        assert_eq!(t, vec![0.0, 1.0, 2.0, 3.0, 5.0]);
        assert!((q[0] - 1.0).abs() < 1e-14);
        assert!((q[2] - 3.0).abs() < 1e-14);
        assert!((q[4] + 1.0).abs() < 1e-14);
        // Natural: second derivative zero at the ends, by finite differences
        // of the closed form on a fine grid.
        let fine: Vec<f64> = (0..=5000).map(|i| i as f64 * 1e-3).collect();
        let (_, v) = natural_spline_3pts([0.0, 2.0, 5.0], [1.0, 3.0, -1.0], &fine).unwrap();
        let h = 1e-3;
        let d2_start = (v[2] - 2.0 * v[1] + v[0]) / (h * h);
        let d2_end = (v[5000] - 2.0 * v[4999] + v[4998]) / (h * h);
        assert!(
            d2_start.abs() < 1e-2 && d2_end.abs() < 1e-2,
            "{d2_start} {d2_end}"
        );
    }

    #[test]
    fn rejects_bad_knots() {
        assert!(CubicSpline::not_a_knot(&[0.0, 1.0, 2.0], &[0.0; 3]).is_err());
        assert!(CubicSpline::not_a_knot(&[0.0, 1.0, 1.0, 2.0], &[0.0; 4]).is_err());
        assert!(
            CubicSpline::not_a_knot(&[0.0, 1.0, 2.0, 3.0], &[0.0, f64::NAN, 0.0, 0.0]).is_err()
        );
        assert!(natural_spline_3pts([0.0, 0.0, 1.0], [0.0; 3], &[0.0]).is_err());
    }
}
