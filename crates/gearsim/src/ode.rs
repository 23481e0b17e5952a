//! Adaptive Dormand–Prince 5(4) integrator with dense output, steps that end
//! exactly on known time breakpoints, and location of state-dependent
//! switching (the method of MATLAB's `ode45`).
//!
//! # Method
//!
//! One step of size `h` from `(t, y)` evaluates the seven stages
//! `k_i = f(t + c_i h, y + h Σ_j a_ij k_j)` of the Dormand–Prince tableau
//! (Dormand & Prince 1980, doi:10.1016/0771-050X(80)90013-3) and advances with
//! the 5th-order weights `b` (local extrapolation, first-same-as-last). The
//! error estimate is `h Σ (b_i − b*_i) k_i` against the embedded 4th-order
//! weights, measured in the RMS norm
//! `‖e‖ = sqrt(mean_i (e_i / (atol + rtol · max(|y_i|, |y_new,i|)))²)`
//! (Hairer, Nørsett & Wanner, *Solving ODEs I*, II.4). A step is accepted when
//! `‖e‖ ≤ 1`; the next step is `h · min(5, max(0.2, 0.9 ‖e‖^{-1/5}))`.
//!
//! Dense output inside an accepted step uses the 4th-order continuous
//! extension of Shampine (the interpolant of MATLAB's `ntrp45`):
//! `y(t + s h) = y + h Σ_i k_i (B_i1 s + B_i2 s² + B_i3 s³ + B_i4 s⁴)`.
//!
//! # Discontinuities
//!
//! A right-hand side that is only piecewise smooth loses the order of the
//! method when a step straddles a switch. Two kinds are handled:
//!
//! - **Time breakpoints** known in advance ([`OdeSystem::next_breakpoint`],
//!   e.g. the crack switching on and off): a step is shortened to end exactly
//!   on the breakpoint, and the smooth piece for each step is chosen at the
//!   step's midpoint, so no stage ever evaluates the wrong side.
//! - **State switching** ([`OdeSystem::margin`], e.g. the backlash edges
//!   `x = ±1`): the piece is frozen during a step (the piece's smooth formula
//!   is evaluated even slightly past its boundary); after a step the margin is
//!   checked at the end and at interior dense-output points; when it turned
//!   negative the crossing time is found by bisection on the interpolant and
//!   the step is redone to end on it. The next step selects the new piece.
//!
//! # Conventions
//!
//! Time runs forward only (`t1 > t0`). States are fixed-size arrays `[f64; N]`.
#![allow(clippy::needless_range_loop)] // stage loops over fixed-size arrays read clearer indexed
use crate::error::GearsimError;

/// Identifies a smooth piece of a piecewise-smooth right-hand side.
///
/// `state` numbers the state-space region (e.g. contact / free flight) and
/// `time` the time interval between breakpoints (e.g. crack on / off); their
/// meaning belongs to the system.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Piece {
    /// State-space region index.
    pub state: u32,
    /// Time-interval index.
    pub time: u32,
}

/// A first-order system `y' = f(t, y)` of dimension `N`, possibly piecewise smooth.
pub trait OdeSystem<const N: usize> {
    /// The right-hand side `f(t, y)` evaluated with the smooth formula of `piece`.
    fn rhs(&self, t: f64, y: &[f64; N], piece: Piece) -> [f64; N];

    /// The piece valid for a step that starts at state `y` and has its
    /// midpoint at `t_mid` (steps never straddle a breakpoint, so the midpoint
    /// decides the time piece). Smooth systems keep the default.
    fn select_piece(&self, _t_mid: f64, _y: &[f64; N]) -> Piece {
        Piece::default()
    }

    /// Distance of `y` from the boundary of `piece`'s state region: `≥ 0`
    /// inside, `< 0` once the solution has left it. Default: never leaves.
    fn margin(&self, _piece: Piece, _t: f64, _y: &[f64; N]) -> f64 {
        f64::INFINITY
    }

    /// The first known time discontinuity strictly after `t` (or `+∞`).
    fn next_breakpoint(&self, _t: f64) -> f64 {
        f64::INFINITY
    }
}

/// Tolerances of the adaptive step-size control.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance (`> 0`).
    pub rtol: f64,
    /// Absolute tolerance (`> 0`).
    pub atol: f64,
}

impl Default for Tolerances {
    /// `rtol = atol = 1e-9`: the gear states are of order one, so both bound
    /// the local error per step at about `1e-9`.
    fn default() -> Self {
        Tolerances {
            rtol: 1e-9,
            atol: 1e-9,
        }
    }
}

impl Tolerances {
    /// Both tolerances set to `tol`.
    pub fn uniform(tol: f64) -> Self {
        Tolerances {
            rtol: tol,
            atol: tol,
        }
    }

    fn validate(&self) -> Result<(), GearsimError> {
        if !(self.rtol.is_finite() && self.rtol > 0.0 && self.atol.is_finite() && self.atol > 0.0) {
            return Err(GearsimError::InvalidParameter(format!(
                "the tolerances must be positive and finite (got rtol = {}, atol = {})",
                self.rtol, self.atol
            )));
        }
        if self.rtol < 1e-14 {
            return Err(GearsimError::InvalidParameter(format!(
                "the relative tolerance {} is below what double precision can deliver (use at least 1e-14)",
                self.rtol
            )));
        }
        Ok(())
    }
}

/// Counters of one integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps (error too large).
    pub rejected: usize,
    /// Steps redone to end on a state switching point.
    pub switches: usize,
    /// Evaluations of the right-hand side.
    pub evaluations: usize,
}

// Dormand–Prince 5(4) coefficients.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
/// Shampine's continuous extension (rows: stages 1, 3, 4, 5, 6, 7; columns: s, s², s³, s⁴).
const BI: [[f64; 4]; 6] = [
    [1.0, -183.0 / 64.0, 37.0 / 12.0, -145.0 / 128.0],
    [0.0, 1500.0 / 371.0, -1000.0 / 159.0, 1000.0 / 371.0],
    [0.0, -125.0 / 32.0, 125.0 / 12.0, -375.0 / 64.0],
    [0.0, 9477.0 / 3392.0, -729.0 / 106.0, 25515.0 / 6784.0],
    [0.0, -11.0 / 7.0, 11.0 / 3.0, -55.0 / 28.0],
    [0.0, 1.5, -4.0, 2.5],
];

/// One Dormand–Prince step: its stages, result and error estimate.
#[derive(Clone, Debug)]
pub struct Step<const N: usize> {
    /// Start time.
    pub t: f64,
    /// Step size.
    pub h: f64,
    /// State at the start.
    pub y0: [f64; N],
    /// 5th-order state at `t + h`.
    pub y1: [f64; N],
    /// Stages `k_1 … k_7` (`k_7 = f(t + h, y1)`).
    pub k: [[f64; N]; 7],
    /// Piece used for every stage.
    pub piece: Piece,
}

impl<const N: usize> Step<N> {
    /// Dense output at `t + s h`, `s ∈ [0, 1]` (4th order).
    pub fn interpolate(&self, s: f64) -> [f64; N] {
        let s2 = s * s;
        let s3 = s2 * s;
        let s4 = s3 * s;
        let mut w = [0.0; 6];
        for (wi, row) in w.iter_mut().zip(BI.iter()) {
            *wi = row[0] * s + row[1] * s2 + row[2] * s3 + row[3] * s4;
        }
        let stages = [0usize, 2, 3, 4, 5, 6];
        let mut out = self.y0;
        for (n, o) in out.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (wi, &st) in w.iter().zip(stages.iter()) {
                acc += wi * self.k[st][n];
            }
            *o += self.h * acc;
        }
        out
    }
}

/// Takes one Dormand–Prince step of size `h` from `(t, y)` with `k1 = f(t, y)` given.
pub fn dopri_step<const N: usize, S: OdeSystem<N> + ?Sized>(
    sys: &S,
    t: f64,
    y: &[f64; N],
    k1: &[f64; N],
    h: f64,
    piece: Piece,
) -> Step<N> {
    let mut tmp = [0.0; N];
    for n in 0..N {
        tmp[n] = y[n] + h * A21 * k1[n];
    }
    let k2 = sys.rhs(t + C2 * h, &tmp, piece);
    for n in 0..N {
        tmp[n] = y[n] + h * (A31 * k1[n] + A32 * k2[n]);
    }
    let k3 = sys.rhs(t + C3 * h, &tmp, piece);
    for n in 0..N {
        tmp[n] = y[n] + h * (A41 * k1[n] + A42 * k2[n] + A43 * k3[n]);
    }
    let k4 = sys.rhs(t + C4 * h, &tmp, piece);
    for n in 0..N {
        tmp[n] = y[n] + h * (A51 * k1[n] + A52 * k2[n] + A53 * k3[n] + A54 * k4[n]);
    }
    let k5 = sys.rhs(t + C5 * h, &tmp, piece);
    for n in 0..N {
        tmp[n] = y[n] + h * (A61 * k1[n] + A62 * k2[n] + A63 * k3[n] + A64 * k4[n] + A65 * k5[n]);
    }
    let k6 = sys.rhs(t + h, &tmp, piece);
    let mut y1 = [0.0; N];
    for n in 0..N {
        y1[n] = y[n] + h * (B1 * k1[n] + B3 * k3[n] + B4 * k4[n] + B5 * k5[n] + B6 * k6[n]);
    }
    let k7 = sys.rhs(t + h, &y1, piece);
    Step {
        t,
        h,
        y0: *y,
        y1,
        k: [*k1, k2, k3, k4, k5, k6, k7],
        piece,
    }
}

fn error_norm<const N: usize>(step: &Step<N>, tol: &Tolerances) -> f64 {
    let k = &step.k;
    let mut sum = 0.0;
    for n in 0..N {
        let e = step.h
            * (E1 * k[0][n]
                + E3 * k[2][n]
                + E4 * k[3][n]
                + E5 * k[4][n]
                + E6 * k[5][n]
                + E7 * k[6][n]);
        let sc = tol.atol + tol.rtol * step.y0[n].abs().max(step.y1[n].abs());
        sum += (e / sc) * (e / sc);
    }
    (sum / N as f64).sqrt()
}

/// Fixed-step Dormand–Prince integration (5th order) from `t0` to `t1` with
/// `steps` equal steps; for convergence-order studies.
pub fn integrate_fixed<const N: usize, S: OdeSystem<N> + ?Sized>(
    sys: &S,
    t0: f64,
    y0: [f64; N],
    t1: f64,
    steps: usize,
) -> [f64; N] {
    let h = (t1 - t0) / steps as f64;
    let mut y = y0;
    for i in 0..steps {
        let t = t0 + i as f64 * h;
        let piece = sys.select_piece(t + 0.5 * h, &y);
        let k1 = sys.rhs(t, &y, piece);
        y = dopri_step(sys, t, &y, &k1, h, piece).y1;
    }
    y
}

/// Initial step size (Hairer, Nørsett & Wanner, II.4, "Starting step size").
fn initial_step<const N: usize, S: OdeSystem<N> + ?Sized>(
    sys: &S,
    t: f64,
    y: &[f64; N],
    f0: &[f64; N],
    tol: &Tolerances,
    piece: Piece,
    span: f64,
) -> f64 {
    let mut d0 = 0.0;
    let mut d1 = 0.0;
    for n in 0..N {
        let sc = tol.atol + tol.rtol * y[n].abs();
        d0 += (y[n] / sc).powi(2);
        d1 += (f0[n] / sc).powi(2);
    }
    d0 = (d0 / N as f64).sqrt();
    d1 = (d1 / N as f64).sqrt();
    let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h0 = h0.min(span);
    let mut y1 = [0.0; N];
    for n in 0..N {
        y1[n] = y[n] + h0 * f0[n];
    }
    let f1 = sys.rhs(t + h0, &y1, piece);
    let mut d2 = 0.0;
    for n in 0..N {
        let sc = tol.atol + tol.rtol * y[n].abs();
        d2 += ((f1[n] - f0[n]) / sc).powi(2);
    }
    d2 = (d2 / N as f64).sqrt() / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(0.2)
    };
    (100.0 * h0).min(h1).min(span)
}

/// Adaptive integration from `(t0, y0)` to `t1`, calling `observe(step)` for
/// every accepted step (use [`Step::interpolate`] for dense output). Returns
/// the final state and the counters.
///
/// Errors: invalid tolerances or interval, a non-finite state, or a step size
/// that underflows (the problem is too stiff or singular for this method).
pub fn integrate<const N: usize, S, F>(
    sys: &S,
    t0: f64,
    y0: [f64; N],
    t1: f64,
    tol: &Tolerances,
    mut observe: F,
) -> Result<([f64; N], Stats), GearsimError>
where
    S: OdeSystem<N> + ?Sized,
    F: FnMut(&Step<N>),
{
    tol.validate()?;
    if !(t0.is_finite() && t1.is_finite() && t1 > t0) {
        return Err(GearsimError::InvalidParameter(format!(
            "the integration interval [{t0}, {t1}] must be finite and run forward"
        )));
    }
    let mut stats = Stats::default();
    let mut t = t0;
    let mut y = y0;
    let eps = 16.0 * f64::EPSILON;
    let mut bp = sys.next_breakpoint(t);
    let first_stop = bp.min(t1);
    let mut piece = sys.select_piece(0.5 * (t + first_stop), &y);
    let mut k1 = sys.rhs(t, &y, piece);
    stats.evaluations += 1;
    let mut h = initial_step(sys, t, &y, &k1, tol, piece, first_stop - t);
    stats.evaluations += 1;
    while t < t1 {
        let scale = eps * t.abs().max(1.0);
        if bp <= t + scale {
            bp = sys.next_breakpoint(t + scale);
        }
        let stop = bp.min(t1);
        let mut to_stop = false;
        if t + h >= stop - scale {
            h = stop - t;
            to_stop = true;
        } else if t + 2.0 * h > stop {
            // Avoid a sliver step before the stop.
            h = 0.5 * (stop - t);
        }
        // The piece for this step (midpoint rule for time pieces).
        let p = sys.select_piece(t + 0.5 * h, &y);
        if p != piece {
            piece = p;
            k1 = sys.rhs(t, &y, piece);
            stats.evaluations += 1;
        }
        let step = dopri_step(sys, t, &y, &k1, h, piece);
        stats.evaluations += 6;
        let err = error_norm(&step, tol);
        if !err.is_finite() {
            return Err(GearsimError::Integration(format!(
                "the solution became non-finite near t = {t}"
            )));
        }
        if err > 1.0 {
            stats.rejected += 1;
            h *= (0.9 * err.powf(-0.2)).max(0.2);
            if h < scale {
                return Err(GearsimError::Integration(format!(
                    "the step size underflowed at t = {t}; the tolerances cannot be met"
                )));
            }
            continue;
        }
        // Accepted by the error test: look for a state switch inside the step.
        let mut step = step;
        let mut landed_on_switch = false;
        if let Some(s_root) = find_exit(sys, &step) {
            let h_star = s_root * step.h;
            if h_star > scale {
                let redo = dopri_step(sys, t, &y, &k1, h_star, piece);
                stats.evaluations += 6;
                stats.switches += 1;
                step = redo;
                to_stop = false;
                landed_on_switch = true;
            }
        }
        observe(&step);
        stats.accepted += 1;
        let h_used = step.h;
        t = if to_stop { stop } else { t + h_used };
        y = step.y1;
        k1 = step.k[6];
        if !y.iter().all(|v| v.is_finite()) {
            return Err(GearsimError::Integration(format!(
                "the solution became non-finite near t = {t}"
            )));
        }
        let grow = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        };
        if !landed_on_switch {
            h = h_used * grow;
        } else {
            // Keep the pre-switch step size scale for the new piece.
            h = h.max(h_used);
        }
    }
    Ok((y, stats))
}

/// Finds where the solution of an accepted step first leaves its piece, as a
/// fraction `s ∈ (0, 1]` of the step, or `None`.
fn find_exit<const N: usize, S: OdeSystem<N> + ?Sized>(sys: &S, step: &Step<N>) -> Option<f64> {
    let piece = step.piece;
    // Sample the margin at interior points and at the end (grazing crossings
    // that re-enter within a step are caught by the interior samples).
    const SAMPLES: [f64; 5] = [0.2, 0.4, 0.6, 0.8, 1.0];
    let m0 = sys.margin(piece, step.t, &step.y0);
    if !m0.is_finite() && m0 > 0.0 {
        return None;
    }
    let mut s_lo = 0.0;
    for &s in SAMPLES.iter() {
        let ys = if s == 1.0 {
            step.y1
        } else {
            step.interpolate(s)
        };
        let m = sys.margin(piece, step.t + s * step.h, &ys);
        if m < 0.0 {
            // Bisection on the dense output in [s_lo, s]; the margin at s_lo is ≥ 0.
            let mut lo = s_lo;
            let mut hi = s;
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                let ym = step.interpolate(mid);
                if sys.margin(piece, step.t + mid * step.h, &ym) < 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
                if (hi - lo) * step.h <= 4.0 * f64::EPSILON * step.t.abs().max(1.0) {
                    break;
                }
            }
            return Some(hi);
        }
        s_lo = s;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Damped oscillator `x'' + 2ζx' + x = 0`.
    struct Damped {
        zeta: f64,
    }
    impl OdeSystem<2> for Damped {
        fn rhs(&self, _t: f64, y: &[f64; 2], _p: Piece) -> [f64; 2] {
            [y[1], -2.0 * self.zeta * y[1] - y[0]]
        }
    }
    fn damped_exact(zeta: f64, t: f64) -> [f64; 2] {
        // x(0) = 1, x'(0) = 0.
        let wd = (1.0 - zeta * zeta).sqrt();
        let e = (-zeta * t).exp();
        let x = e * ((wd * t).cos() + zeta / wd * (wd * t).sin());
        let v = -e * (wd * t).sin() / wd;
        [x, v]
    }

    /// Forced oscillator `x'' + 2ζx' + x = F cos(ωt)`.
    struct Forced {
        zeta: f64,
        f: f64,
        w: f64,
    }
    impl OdeSystem<2> for Forced {
        fn rhs(&self, t: f64, y: &[f64; 2], _p: Piece) -> [f64; 2] {
            [
                y[1],
                self.f * (self.w * t).cos() - 2.0 * self.zeta * y[1] - y[0],
            ]
        }
    }

    #[test]
    fn damped_oscillator_matches_closed_form() {
        let sys = Damped { zeta: 0.05 };
        let tol = Tolerances::uniform(1e-10);
        let mut max_dense = 0.0f64;
        let (y, stats) = integrate(&sys, 0.0, [1.0, 0.0], 50.0, &tol, |st| {
            for i in 1..4 {
                let s = i as f64 / 4.0;
                let yi = st.interpolate(s);
                let ex = damped_exact(0.05, st.t + s * st.h);
                max_dense = max_dense.max((yi[0] - ex[0]).abs());
            }
        })
        .unwrap();
        let ex = damped_exact(0.05, 50.0);
        // Global error of a stable problem: a few hundred local tolerances at most.
        assert!((y[0] - ex[0]).abs() < 1e-8, "{:?} vs {:?}", y, ex);
        assert!((y[1] - ex[1]).abs() < 1e-8);
        // Dense output is 4th order: its error is somewhat above the step error.
        assert!(max_dense < 1e-7, "dense error {max_dense}");
        assert!(stats.accepted > 10 && stats.rejected < stats.accepted);
    }

    #[test]
    fn forced_oscillator_reaches_analytic_steady_state() {
        let (zeta, f, w) = (0.05, 0.3, 0.7);
        let sys = Forced { zeta, f, w };
        let tol = Tolerances::uniform(1e-11);
        let t_end = 600.0; // transient decays as e^{-ζt} = e^{-30}
        let (y, _) = integrate(&sys, 0.0, [0.0, 0.0], t_end, &tol, |_| {}).unwrap();
        let den = ((1.0 - w * w).powi(2) + (2.0 * zeta * w).powi(2)).sqrt();
        let amp = f / den;
        let phi = (2.0 * zeta * w).atan2(1.0 - w * w);
        let x = amp * (w * t_end - phi).cos();
        let v = -amp * w * (w * t_end - phi).sin();
        assert!((y[0] - x).abs() < 1e-8, "{} vs {}", y[0], x);
        assert!((y[1] - v).abs() < 1e-8);
    }

    #[test]
    fn fixed_step_convergence_is_fifth_order() {
        let sys = Damped { zeta: 0.1 };
        let ex = damped_exact(0.1, 10.0);
        let err = |n: usize| {
            let y = integrate_fixed(&sys, 0.0, [1.0, 0.0], 10.0, n);
            (y[0] - ex[0]).abs().max((y[1] - ex[1]).abs())
        };
        let e1 = err(20);
        let e2 = err(40);
        let e3 = err(80);
        let p1 = (e1 / e2).log2();
        let p2 = (e2 / e3).log2();
        // Asymptotic order 5; allow ±0.4 for the pre-asymptotic range.
        assert!(
            (p1 - 5.0).abs() < 0.4 && (p2 - 5.0).abs() < 0.4,
            "orders {p1} {p2}"
        );
    }

    #[test]
    fn dense_output_is_fourth_order() {
        let sys = Damped { zeta: 0.1 };
        let err = |h: f64| {
            let y0 = [1.0, 0.0];
            let k1 = sys.rhs(0.0, &y0, Piece::default());
            let st = dopri_step(&sys, 0.0, &y0, &k1, h, Piece::default());
            let ex = damped_exact(0.1, 0.37 * h);
            (st.interpolate(0.37)[0] - ex[0]).abs()
        };
        // Local error of a 4th-order interpolant is O(h^5) (asymptotic below h ≈ 0.1).
        let p = (err(0.1) / err(0.05)).log2();
        assert!(p > 4.5 && p < 6.0, "local order {p}");
    }

    #[test]
    fn adaptive_error_scales_with_tolerance() {
        let sys = Damped { zeta: 0.05 };
        let ex = damped_exact(0.05, 30.0);
        let e = |tol: f64| {
            let (y, _) = integrate(
                &sys,
                0.0,
                [1.0, 0.0],
                30.0,
                &Tolerances::uniform(tol),
                |_| {},
            )
            .unwrap();
            (y[0] - ex[0]).abs()
        };
        let (a, b) = (e(1e-6), e(1e-9));
        assert!(b < a / 50.0, "{a} {b}");
    }

    /// `x' = 1` with a breakpoint at 1 where the slope becomes 3: the stage
    /// evaluations must never mix the pieces.
    struct Kink;
    impl OdeSystem<1> for Kink {
        fn rhs(&self, _t: f64, _y: &[f64; 1], p: Piece) -> [f64; 1] {
            [if p.time == 0 { 1.0 } else { 3.0 }]
        }
        fn select_piece(&self, t_mid: f64, _y: &[f64; 1]) -> Piece {
            Piece {
                state: 0,
                time: u32::from(t_mid >= 1.0),
            }
        }
        fn next_breakpoint(&self, t: f64) -> f64 {
            if t < 1.0 {
                1.0
            } else {
                f64::INFINITY
            }
        }
    }

    #[test]
    fn steps_end_on_breakpoints() {
        let mut ends = Vec::new();
        let (y, _) = integrate(&Kink, 0.0, [0.0], 2.0, &Tolerances::uniform(1e-12), |st| {
            ends.push(st.t + st.h)
        })
        .unwrap();
        assert!(ends.contains(&1.0), "{ends:?}");
        // Exact up to rounding: 1 + 3.
        assert!((y[0] - 4.0).abs() < 1e-12, "{}", y[0]);
    }

    /// Bouncing on a soft wall: `x'' = -x + 1` for x < 1 (piece 0), `x'' = -101 (x-1) - x + 1` beyond.
    struct Wall;
    impl OdeSystem<2> for Wall {
        fn rhs(&self, _t: f64, y: &[f64; 2], p: Piece) -> [f64; 2] {
            let wall = if p.state == 1 {
                100.0 * (y[0] - 1.0)
            } else {
                0.0
            };
            [y[1], -y[0] - wall]
        }
        fn select_piece(&self, _t: f64, y: &[f64; 2]) -> Piece {
            let inside = y[0] > 1.0 || ((y[0] - 1.0).abs() < 1e-10 && y[1] > 0.0);
            Piece {
                state: u32::from(inside),
                time: 0,
            }
        }
        fn margin(&self, p: Piece, _t: f64, y: &[f64; 2]) -> f64 {
            if p.state == 1 {
                y[0] - 1.0
            } else {
                1.0 - y[0]
            }
        }
    }

    #[test]
    fn switching_is_located_and_energy_is_conserved() {
        // Energy E = v²/2 + x²/2 + 50 (x-1)_+² is conserved by the exact flow.
        let energy = |y: &[f64; 2]| {
            let pen = (y[0] - 1.0).max(0.0);
            0.5 * y[1] * y[1] + 0.5 * y[0] * y[0] + 50.0 * pen * pen
        };
        let y0 = [0.0, 2.0];
        let e0 = energy(&y0);
        let mut max_dev = 0.0f64;
        let (_, stats) = integrate(&Wall, 0.0, y0, 40.0, &Tolerances::uniform(1e-10), |st| {
            max_dev = max_dev.max((energy(&st.y1) - e0).abs());
        })
        .unwrap();
        assert!(stats.switches >= 10, "{stats:?}");
        assert!(max_dev < 1e-7 * e0, "energy drift {max_dev}");
    }

    #[test]
    fn bad_tolerances_are_errors() {
        let sys = Damped { zeta: 0.1 };
        assert!(integrate(
            &sys,
            0.0,
            [1.0, 0.0],
            1.0,
            &Tolerances::uniform(-1.0),
            |_| {}
        )
        .is_err());
        assert!(integrate(&sys, 1.0, [1.0, 0.0], 0.0, &Tolerances::default(), |_| {}).is_err());
    }
}
