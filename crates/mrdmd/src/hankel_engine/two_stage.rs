//! Two-stage tridiagonalisation of a symmetric matrix: dense → band →
//! tridiagonal, with the back-transformation of eigenvectors.
//!
//! The one-stage Householder tridiagonalisation spends half of its `4n³/3`
//! flops in symmetric matrix–vector products that stream the whole trailing
//! matrix once per column: at the paper-scale level-0 Gram (`n = 8200`,
//! 538 MB) it is memory-bound (≈ 9 GFLOP/s on the project machine, ≈ 90 s).
//! Splitting it in two stages (Bischof, Lang and Sun's successive band
//! reduction; the scheme of LAPACK's `dsytrd_2stage`) moves those flops into
//! matrix–matrix products:
//!
//! - **Stage 1** (`Q₁ᵀ A Q₁ = B`, `B` of bandwidth `b`): for each panel of `b`
//!   columns, the Householder QR of the block below the band, `P = Q R` with
//!   `Q = I − V S Vᵀ` (`S = T⁻¹` of faer's block factor), and the two-sided
//!   update of the trailing matrix
//!   `A₂₂ ← Qᵀ A₂₂ Q = A₂₂ − W Vᵀ − V Wᵀ`, `X = A₂₂ V S`,
//!   `W = X − ½ V (Sᵀ Vᵀ X)`: `4n³/3` flops, all in GEMMs on the lower
//!   triangle.
//! - **Stage 2** (`Q₂ᵀ B Q₂ = T`): bulge chasing on the band, one column at a
//!   time, with Householder reflectors of length `≤ b` (the kernels of
//!   Haidar, Ltaief and Dongarra's `sb2st`: reflector from the first column
//!   of the bulge, left application to the rest of the bulge, two-sided
//!   application to the diagonal block, right application to the block
//!   below, which creates the next bulge). `≈ 6 b n²` flops in a
//!   `(2b + 1) × n` band array that stays in cache.
//! - **Eigenvectors**: `A = Q₁ Q₂ T Q₂ᵀ Q₁ᵀ`, so an eigenvector `z` of `T`
//!   becomes `Q₁ (Q₂ z)`: the stage-2 reflectors in reverse order
//!   (`2n²r` flops for `r` vectors, parallel over column blocks), then the
//!   stage-1 panels in reverse order (`2n²r` flops in GEMMs).
//!
//! Both stages are backward stable (products of Householder reflectors): the
//! eigenvalues of `T` are those of `A` to `O(ε‖A‖)`, like the one-stage
//! reduction's.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::linalg::qr::no_pivoting::factor::{qr_in_place, qr_in_place_scratch};
use faer::prelude::{Reborrow, ReborrowMut};
use faer::{Accum, Mat, MatMut, MatRef, Par};

use super::kernels::dot;
use multiversion::multiversion;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One stage-1 panel: the reflectors of the QR of `A[row0.., col..col+b]`.
struct Panel {
    row0: usize,
    /// `S = T⁻¹` (`nr × nr`, upper triangular), `Q = I − V S Vᵀ`.
    s: Mat<f64>,
    /// The explicit `V` (`(n − row0) × nr`, unit lower trapezoidal): kept so
    /// that the input matrix can be freed after the reduction.
    v: Mat<f64>,
}

/// One stage-2 reflector `H = I − τ v vᵀ` on rows `row..row+len`,
/// `v = [1, tails[arena][at..at+len−1]]`.
struct Reflector {
    row: usize,
    len: usize,
    tau: f64,
    arena: usize,
    at: usize,
}

/// The result of [`tridiagonalise`]: `T` (diagonal and sub-diagonal) and the
/// factored `Q₁ Q₂`.
pub(crate) struct TwoStage {
    /// Diagonal of `T`.
    pub diag: Vec<f64>,
    /// Sub-diagonal of `T` (`n − 1` entries).
    pub off: Vec<f64>,
    panels: Vec<Panel>,
    /// Per sweep (in order): its reflectors.
    sweeps: Vec<Vec<Reflector>>,
    /// The reflectors' tails, one arena per stage-2 thread.
    tails: Vec<Vec<f64>>,
}

/// Reduces the symmetric matrix in the leading `n × n` block of `owned`
/// (lower triangle read) to tridiagonal form with bandwidth `b ≥ 1`. The
/// matrix is consumed and freed once stage 1 has produced the band: the
/// result holds everything [`TwoStage::apply_q`] needs.
pub(crate) fn tridiagonalise(mut owned: Mat<f64>, n: usize, b: usize, par: Par) -> TwoStage {
    assert!(n <= owned.nrows() && n <= owned.ncols() && b >= 1);
    let mut a = owned.as_mut().submatrix_mut(0, 0, n, n);
    let t0 = std::time::Instant::now();
    let panels = stage1(a.rb_mut(), b, par);
    if super::trace_on() {
        eprintln!(
            "mrdmd trace: n {n}: stage 1 (dense to band {b}) {:.2} s",
            t0.elapsed().as_secs_f64()
        );
    }
    // band (lower, width b) into a (2b+1) × n skewed array: A(i, c) at
    // c·2b + i, i.e. column c's slot holds rows c..=c+2b (room for the bulge)
    let ld = 2 * b + 1;
    let mut ab = vec![0.0f64; n * ld];
    for c in 0..n {
        for i in c..(c + b + 1).min(n) {
            ab[c * (ld - 1) + i] = a[(i, c)];
        }
    }
    drop(owned);
    let t0 = std::time::Instant::now();
    // concurrent sweeps on OS threads from the top level only: inside a rayon
    // worker the caller already keeps the cores busy
    let threads = if n >= STAGE2_PARALLEL_MIN && rayon::current_thread_index().is_none() {
        par.degree().max(1)
    } else {
        1
    };
    let (sweeps, tails) = stage2(&mut ab, n, b, threads, has_avx2_fma());
    if super::trace_on() {
        eprintln!(
            "mrdmd trace: n {n}: stage 2 (band to tridiagonal) {:.2} s",
            t0.elapsed().as_secs_f64()
        );
    }
    let diag = (0..n).map(|i| ab[i * (ld - 1) + i]).collect();
    let off = (0..n.saturating_sub(1))
        .map(|i| ab[i * (ld - 1) + i + 1])
        .collect();
    TwoStage {
        diag,
        off,
        panels,
        sweeps,
        tails,
    }
}

/// `S = T⁻¹` for faer's block Householder factor `T` (upper triangular);
/// an infinite diagonal entry (faer's marker of an identity reflector) gives
/// a zero row and column, the limit of the inverse.
fn inverse_factor(t: MatRef<'_, f64>) -> Mat<f64> {
    let k = t.nrows();
    let mut s = Mat::<f64>::zeros(k, k);
    for j in 0..k {
        if !t[(j, j)].is_finite() || t[(j, j)] == 0.0 {
            continue;
        }
        s[(j, j)] = 1.0 / t[(j, j)];
        for i in (0..j).rev() {
            if !t[(i, i)].is_finite() || t[(i, i)] == 0.0 {
                continue;
            }
            let mut acc = 0.0;
            for l in i + 1..=j {
                let til = t[(i, l)];
                if til.is_finite() {
                    acc += til * s[(l, j)];
                }
            }
            s[(i, j)] = -acc / t[(i, i)];
        }
    }
    s
}

/// The explicit `V` (`m × nr`, unit lower trapezoidal) of a panel whose
/// essentials are stored below the diagonal of `p`.
fn explicit_v(p: MatRef<'_, f64>, nr: usize) -> Mat<f64> {
    // a column copy, then the unit upper triangle
    let mut v = p.subcols(0, nr).to_owned();
    for j in 0..nr {
        for i in 0..j.min(v.nrows()) {
            v[(i, j)] = 0.0;
        }
        if j < v.nrows() {
            v[(j, j)] = 1.0;
        }
    }
    v
}

/// Stage 1: dense to band (bandwidth `b`), lower triangle only.
fn stage1(mut a: MatMut<'_, f64>, b: usize, par: Par) -> Vec<Panel> {
    let n = a.nrows();
    let mut panels = Vec::new();
    // the previous panel's (V, W) when its trailing update is deferred
    let mut pending: Option<(Mat<f64>, Mat<f64>)> = None;
    let mut k = 0usize;
    while k + b + 1 < n {
        let row0 = k + b;
        let m = n - row0;
        let nr = b.min(m);
        // the panel QR and the `m × b` products: on one thread below
        // SMALL_PANEL_ROWS rows (medium benchmark: 2050-row stage 1 0.56 →
        // 0.53 s, run 1.36 → 1.30 s; at 8200 rows two threads gain 0.3 s)
        let small = if m < SMALL_PANEL_ROWS { Par::Seq } else { par };
        let mut hh = Mat::<f64>::zeros(nr, nr);
        {
            let mut buf = MemBuffer::new(qr_in_place_scratch::<f64>(
                m,
                b,
                nr,
                small,
                Default::default(),
            ));
            qr_in_place(
                a.rb_mut().submatrix_mut(row0, k, m, b),
                hh.as_mut(),
                small,
                MemStack::new(&mut buf),
                Default::default(),
            );
        }
        let s = inverse_factor(hh.as_ref());
        let v = explicit_v(a.rb().submatrix(row0, k, m, b), nr);
        let mut a22 = a.rb_mut().submatrix_mut(row0, row0, m, m);
        // Y = A₂₂ V from the lower triangle: tril(A₂₂) V + stril(A₂₂)ᵀ V
        let mut y = sym_lower_times(a22.rb(), v.as_ref(), par);
        let prev = pending.as_ref().map(|(vp, wp)| {
            let off = vp.nrows() - m;
            (vp.subrows(off, m), wp.subrows(off, m))
        });
        let w = panel_w(y.as_mut(), v.as_ref(), s.as_ref(), prev, par);
        panels.push(Panel {
            row0,
            s,
            v: v.clone(),
        });
        k += b;
        match pending.take() {
            // two panels' updates at once: a rank-4b update (fatter GEMMs)
            Some((vp, wp)) => {
                let off = vp.nrows() - m;
                let (vp, wp) = (vp.subrows(off, m), wp.subrows(off, m));
                sym_rank2k_lower(a22.rb_mut(), &[vp, v.as_ref()], &[wp, w.as_ref()], par);
            }
            None if k + b + 1 < n => {
                // defer: only the next panel's columns are brought up to date
                let bn = b.min(m);
                let mut cols = a22.rb_mut().subcols_mut(0, bn);
                let wt = w.subrows(0, bn).transpose().to_owned();
                let vt = v.subrows(0, bn).transpose().to_owned();
                matmul(
                    cols.rb_mut(),
                    Accum::Add,
                    v.as_ref(),
                    wt.as_ref(),
                    -1.0,
                    par,
                );
                matmul(
                    cols.rb_mut(),
                    Accum::Add,
                    w.as_ref(),
                    vt.as_ref(),
                    -1.0,
                    par,
                );
                pending = Some((v, w));
            }
            None => sym_rank2k_lower(a22.rb_mut(), &[v.as_ref()], &[w.as_ref()], par),
        }
    }
    // a deferred update is always taken by the next panel
    debug_assert!(pending.is_none());
    panels
}

/// Rows from which [`panel_w`] runs on two threads.
const PANEL_W_SPLIT_ROWS: usize = 512;

/// A stage-1 panel's `W` from `Y = A₂₂ V` (overwritten): when the previous
/// panel's update is still pending (`prev = (Vₚ, Wₚ)` on these rows),
/// `Y −= Vₚ (Wₚᵀ V) + Wₚ (Vₚᵀ V)` first; then `X = Y S` and
/// `W = X − ½ V (Sᵀ Vᵀ X)`. The rows are cut in two halves that run on two
/// threads (the `b × b` reductions `WₚᵀV`, `VₚᵀV`, `VᵀX` summed over the
/// halves); on one thread these products were ≈ 0.06 s of the 0.5 s
/// stage 1 at `n = 2050`.
fn panel_w(
    y: MatMut<'_, f64>,
    v: MatRef<'_, f64>,
    s: MatRef<'_, f64>,
    prev: Option<(MatRef<'_, f64>, MatRef<'_, f64>)>,
    par: Par,
) -> Mat<f64> {
    let (m, k) = (y.nrows(), v.ncols());
    // rows 0..h and h..m; on one thread the second half is empty
    let parallel = par.degree() > 1 && m >= PANEL_W_SPLIT_ROWS;
    let h = if parallel { m / 2 } else { m };
    let coupling = prev.map(|(vp, wp)| {
        let t = |p: MatRef<'_, f64>, r: usize, len: usize| {
            product(p.subrows(r, len).transpose(), v.subrows(r, len), Par::Seq)
        };
        let ((wtv0, vtv0), (wtv1, vtv1)) = join_if(
            parallel,
            || (t(wp, 0, h), t(vp, 0, h)),
            || (t(wp, h, m - h), t(vp, h, m - h)),
        );
        (vp, wp, wtv0 + wtv1, vtv0 + vtv1)
    });
    // X = (Y − …) S by halves, with each half's Vᵀ X
    let mut x = Mat::<f64>::zeros(m, k);
    let (y0, y1) = y.split_at_row_mut(h);
    let (x0, x1) = x.as_mut().split_at_row_mut(h);
    let half = |r: usize, mut yh: MatMut<'_, f64>, mut xh: MatMut<'_, f64>| -> Mat<f64> {
        let len = yh.nrows();
        if let Some((vp, wp, wtv, vtv)) = &coupling {
            for (p, c) in [(vp, wtv), (wp, vtv)] {
                matmul(
                    yh.rb_mut(),
                    Accum::Add,
                    p.subrows(r, len),
                    c.as_ref(),
                    -1.0,
                    Par::Seq,
                );
            }
        }
        matmul(xh.rb_mut(), Accum::Replace, yh.rb(), s, 1.0, Par::Seq);
        product(v.subrows(r, len).transpose(), xh.rb(), Par::Seq)
    };
    let (vtx0, vtx1) = join_if(parallel, || half(0, y0, x0), || half(h, y1, x1));
    let mm = product(s.transpose(), (vtx0 + vtx1).as_ref(), Par::Seq);
    // W = X − ½ V M by halves
    let (x0, x1) = x.as_mut().split_at_row_mut(h);
    let half = |r: usize, xh: MatMut<'_, f64>| {
        let len = xh.nrows();
        matmul(
            xh,
            Accum::Add,
            v.subrows(r, len),
            mm.as_ref(),
            -0.5,
            Par::Seq,
        );
    };
    join_if(parallel, || half(0, x0), || half(h, x1));
    x
}

/// `(a(), b())`, on two threads when `parallel`.
fn join_if<A: Send, B: Send>(
    parallel: bool,
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    if parallel {
        rayon::join(a, b)
    } else {
        (a(), b())
    }
}

/// Stage-1 panels applied together in the back-transformation (one pass
/// over the vectors per group; any group size is valid, 2 measured best).
const APPLY_Q1_GROUP: usize = 2;

/// Trailing-matrix rows below which a stage-1 panel's QR and small products
/// run on one thread (thread synchronisation costs more than it gains).
const SMALL_PANEL_ROWS: usize = 4096;

/// `A B` with the given parallelism.
fn product(a: MatRef<'_, f64>, b: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut c = Mat::<f64>::zeros(a.nrows(), b.ncols());
    matmul(c.as_mut(), Accum::Replace, a, b, 1.0, par);
    c
}

/// Columns per block of the lower triangle in [`sym_lower_times`] and
/// [`sym_rank2k_lower`] (64/128/256 measured within 1 % at `n = 2050`).
const BLOCK_COLS: usize = 128;

/// Rows per tile below the diagonal block in [`sym_lower_times`] (a tile is
/// used twice while it sits in L2).
const SYMM_TILE_ROWS: usize = 256;

/// Rows per tile below the diagonal block in [`sym_rank2k_lower`].
const RANK2K_TILE_ROWS: usize = 512;

/// One tile of the stored lower triangle: rows `r0..r0+h` of the block
/// columns `j0..j0+w` (`r0 == j0`: the diagonal block, `h == w`).
#[derive(Clone, Copy)]
struct Tile {
    r0: usize,
    h: usize,
    j0: usize,
    w: usize,
}

/// The lower triangle of an `m × m` matrix cut into [`BLOCK_COLS`]-column
/// blocks, each a diagonal tile and tiles of at most `rows` rows below it,
/// in column-major order.
fn lower_tiles(m: usize, rows: usize) -> Vec<Tile> {
    let mut tiles = Vec::new();
    let mut j0 = 0;
    while j0 < m {
        let w = BLOCK_COLS.min(m - j0);
        tiles.push(Tile {
            r0: j0,
            h: w,
            j0,
            w,
        });
        let below = m - j0 - w;
        // equal heights, none above `rows`
        let pieces = below.div_ceil(rows);
        for p in 0..pieces {
            let (a, b) = (p * below / pieces, (p + 1) * below / pieces);
            tiles.push(Tile {
                r0: j0 + w + a,
                h: b - a,
                j0,
                w,
            });
        }
        j0 += w;
    }
    tiles
}

/// Splits `tiles` into at most `parts` contiguous runs of nearly equal area
/// (a diagonal tile counts half).
fn balanced_runs(tiles: &[Tile], parts: usize) -> Vec<&[Tile]> {
    let area = |t: &Tile| {
        if t.r0 == t.j0 {
            (t.w * (t.w + 1) / 2) as f64
        } else {
            (t.h * t.w) as f64
        }
    };
    let total: f64 = tiles.iter().map(area).sum();
    let mut runs = Vec::with_capacity(parts);
    let (mut start, mut acc) = (0usize, 0.0f64);
    for (i, t) in tiles.iter().enumerate() {
        acc += area(t);
        let target = total * (runs.len() + 1) as f64 / parts as f64;
        if acc >= target && runs.len() + 1 < parts {
            runs.push(&tiles[start..=i]);
            start = i + 1;
        }
    }
    if start < tiles.len() {
        runs.push(&tiles[start..]);
    }
    runs
}

/// Runs of tiles in [`sym_lower_times`], each summed into its own
/// accumulator (four per thread on two threads; the same on one, so that
/// the rounding does not depend on the threads).
const SYMM_RUNS: usize = 8;

/// `A V` for the symmetric `A` whose lower triangle is stored, reading each
/// stored entry once: the lower triangle in tiles (a [`BLOCK_COLS`]-column
/// diagonal block by one GEMM on its symmetrised copy, then
/// [`SYMM_TILE_ROWS`]-row tiles below it, each tile `C` used twice while it
/// sits in L2: `Y_R += C V_J`, `Y_J += Cᵀ V_R`). The tiles are cut into
/// [`SYMM_RUNS`] contiguous runs of equal area, each run into a private
/// accumulator, summed at the end in run order (block columns as work items were
/// unbalanced: at `m = 1000`, 8 columns of heights 1000 … 104 gave 26
/// GFLOP/s on two threads against 18 on one).
fn sym_lower_times(a: MatRef<'_, f64>, v: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let (m, k) = (a.nrows(), v.ncols());
    let tile = |mut y: Mat<f64>, t: &Tile| -> Mat<f64> {
        let vj = v.subrows(t.j0, t.w);
        if t.r0 == t.j0 {
            // the diagonal block made whole (one GEMM runs faster than the
            // two triangular products of the same flops)
            let d = a.submatrix(t.j0, t.j0, t.w, t.w);
            let mut full = d.to_owned();
            for j in 1..t.w {
                for i in 0..j {
                    full[(i, j)] = d[(j, i)];
                }
            }
            matmul(
                y.as_mut().subrows_mut(t.j0, t.w),
                Accum::Add,
                full.as_ref(),
                vj,
                1.0,
                Par::Seq,
            );
        } else {
            let c = a.submatrix(t.r0, t.j0, t.h, t.w);
            matmul(
                y.as_mut().subrows_mut(t.r0, t.h),
                Accum::Add,
                c,
                vj,
                1.0,
                Par::Seq,
            );
            matmul(
                y.as_mut().subrows_mut(t.j0, t.w),
                Accum::Add,
                c.transpose(),
                v.subrows(t.r0, t.h),
                1.0,
                Par::Seq,
            );
        }
        y
    };
    let tiles = lower_tiles(m, SYMM_TILE_ROWS);
    // one accumulator per run, summed in run order: the rounding is fixed
    // by the runs alone, whichever thread computes which run and whenever
    // (rayon's `fold` makes one accumulator per split, and its splits
    // follow the work stealing: the same Gram gave eigenvalues 10⁻¹⁵ apart
    // beside a busy core and beside an idle one)
    let runs = balanced_runs(&tiles, SYMM_RUNS);
    let mut parts: Vec<Mat<f64>> = if par.degree() <= 1 {
        runs.iter()
            .map(|run| run.iter().fold(Mat::zeros(m, k), tile))
            .collect()
    } else {
        runs.into_par_iter()
            .map(|run| run.iter().fold(Mat::zeros(m, k), tile))
            .collect()
    };
    let mut y = if parts.is_empty() {
        Mat::zeros(m, k)
    } else {
        parts.remove(0)
    };
    for p in &parts {
        y += p;
    }
    y
}

/// `A ← A − V Wᵀ − W Vᵀ` (`V`, `W` given as column blocks, `V = [V₁ V₂ …]`)
/// on the lower triangle of `A`, as one product
/// `[V W] [W V]ᵀ` per tile of the lower triangle (a triangular one on the
/// diagonal block, plain GEMMs on the [`RANK2K_TILE_ROWS`]-row tiles below),
/// each stored entry read and written once; tiles in parallel (rayon; they
/// are disjoint, and equal-sized tiles balance the threads).
fn sym_rank2k_lower(a: MatMut<'_, f64>, v: &[MatRef<'_, f64>], w: &[MatRef<'_, f64>], par: Par) {
    let m = a.nrows();
    // [V₁ … W₁ …] and [W₁ … V₁ …], column blocks copied once (element-wise
    // `from_fn` copies, twice, cost 0.05 s of the 0.49 s stage 1 at n = 2050)
    let cat = |first: &[MatRef<'_, f64>], second: &[MatRef<'_, f64>]| {
        let k: usize = first.iter().chain(second).map(|p| p.ncols()).sum();
        let mut out = Mat::<f64>::zeros(m, k);
        let mut c = 0;
        for p in first.iter().chain(second) {
            out.as_mut().subcols_mut(c, p.ncols()).copy_from(p);
            c += p.ncols();
        }
        out
    };
    let (vw, wv) = (cat(v, w), cat(w, v));
    // the tiles as disjoint views, in the order of `lower_tiles`
    let tiles = lower_tiles(m, RANK2K_TILE_ROWS);
    let mut views: Vec<(Tile, MatMut<'_, f64>)> = Vec::with_capacity(tiles.len());
    let mut rest = a;
    let mut it = tiles.iter().peekable();
    while let Some(&first) = it.next() {
        let (left, right) = rest.split_at_col_mut(first.w);
        rest = right;
        // rows above the diagonal block are not touched
        let (_, col) = left.split_at_row_mut(first.j0);
        let (diag, mut below) = col.split_at_row_mut(first.w);
        views.push((first, diag));
        while let Some(&&t) = it.peek() {
            if t.j0 != first.j0 {
                break;
            }
            it.next();
            let (piece, tail) = below.split_at_row_mut(t.h);
            views.push((t, piece));
            below = tail;
        }
    }
    let update = |(t, mut c): (Tile, MatMut<'_, f64>)| {
        let wv_j = wv.subrows(t.j0, t.w).transpose();
        if t.r0 == t.j0 {
            triangular::matmul(
                c.rb_mut(),
                BlockStructure::TriangularLower,
                Accum::Add,
                vw.subrows(t.j0, t.w),
                BlockStructure::Rectangular,
                wv_j,
                BlockStructure::Rectangular,
                -1.0,
                Par::Seq,
            );
        } else {
            matmul(c, Accum::Add, vw.subrows(t.r0, t.h), wv_j, -1.0, Par::Seq);
        }
    };
    if par.degree() <= 1 {
        views.into_iter().for_each(update);
    } else {
        views.into_par_iter().for_each(update);
    }
}

/// `x ↦ β e₀` by `H = I − τ v vᵀ`, `v₀ = 1` (LAPACK `dlarfg`): returns `τ`
/// (0 when `x` is already a multiple of `e₀`), `x[0] = β`, `x[1..]` = tail
/// of `v`.
#[inline(always)]
fn householder(x: &mut [f64]) -> f64 {
    let alpha = x[0];
    let xnorm = dot(&x[1..], &x[1..]).sqrt();
    if xnorm == 0.0 {
        return 0.0;
    }
    let beta = -alpha.signum() * alpha.hypot(xnorm);
    let beta = if alpha == 0.0 { -beta.abs() } else { beta };
    let tau = (beta - alpha) / beta;
    let scale = 1.0 / (alpha - beta);
    for v in x[1..].iter_mut() {
        *v *= scale;
    }
    x[0] = beta;
    tau
}

/// The skewed band array shared by the stage-2 sweeps: `A(i, c)` at
/// `c·2b + i`. Each access goes through a slice of one column's slot, and
/// the sweeps' schedule (see [`stage2`]) keeps concurrent sweeps on disjoint
/// columns, so no two threads ever hold overlapping slices.
struct Band {
    ptr: *mut f64,
    len: usize,
    st: usize,
}

// SAFETY: `Band` is only a pointer to the caller's array; concurrent sweeps
// touch disjoint column slots (the lag rule of `stage2`).
unsafe impl Sync for Band {}
unsafe impl Send for Band {}

impl Band {
    /// Rows `i..i+len` of column `c` (all within the column's slot).
    #[allow(clippy::mut_from_ref)]
    #[inline(always)]
    fn col(&self, i: usize, c: usize, len: usize) -> &mut [f64] {
        let at = c * self.st + i;
        assert!(i >= c && i + len <= c + self.st + 1 && at + len <= self.len);
        // SAFETY: in bounds (asserted); exclusive by the sweep schedule.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(at), len) }
    }

    /// A pointer to the `B` memory cells `c·2b + i ..` for `c − B < i ≤ c`:
    /// rows `c..i+B` of column `c`, preceded by `c − i` cells of column
    /// `c − 1`'s slot (its rows `i + 2b .. c + 2b`), which
    /// [`full_step_avx2`] reads but masks out and never writes. Those cells
    /// are ≥ `b + 2` rows below column `c − 1`'s diagonal, in no window of
    /// another sweep that runs concurrently (`stage2`'s lag), so the reads
    /// race with nothing. A raw pointer (no reference is formed), valid for
    /// reads and writes of those `B` cells.
    #[inline(always)]
    fn window<const B: usize>(&self, i: usize, c: usize) -> *mut f64 {
        assert!(i <= c && c < i + B && c * self.st + i + B <= self.len);
        // SAFETY: in bounds (asserted)
        unsafe { self.ptr.add(c * self.st + i) }
    }
}

/// Sweeps run concurrently only if the earlier one has finished this many
/// more steps: sweep `j` step `k` touches columns
/// `[j + 1 + (k − 1)b, j + (k + 1)b]`, disjoint from sweep `j − 1`'s steps
/// `k' ≥ k + 3`.
const SWEEP_LAG: usize = 3;

/// Bands at least this long chase sweeps on several threads.
const STAGE2_PARALLEL_MIN: usize = 700;

/// Stage 2: band (width `b`, skewed storage of [`tridiagonalise`]) to
/// tridiagonal by bulge chasing. Returns the reflectors in the order of the
/// sequential algorithm (sweep by sweep) and their tails (one arena per
/// thread, so that no tail is copied). With `threads > 1` every sweep is
/// cut into `threads` runs of consecutive steps, run `t` on thread `t`:
/// thread 0 chases the bulges through the top of the band, thread 1 takes
/// each over where thread 0 leaves it, and so on, so that each thread keeps
/// to one stretch of the band (in its cache) and a bulge crosses between
/// cores once per sweep. Each step waits until the previous sweep is
/// [`SWEEP_LAG`] steps ahead and its own run's first step until the
/// previous run of the same sweep is done; the arithmetic, and so the
/// result, is that of the sequential order. (Whole sweeps dealt out in turn
/// (PLASMA's `sb2st` schedule) moved every step's window between the cores:
/// two threads gained 1.25× at `n = 2050`.)
fn stage2(
    ab: &mut [f64],
    n: usize,
    b: usize,
    threads: usize,
    avx2: bool,
) -> (Vec<Vec<Reflector>>, Vec<Vec<f64>>) {
    if b < 2 || n < 3 {
        return (Vec::new(), Vec::new());
    }
    let band = Band {
        ptr: ab.as_mut_ptr(),
        len: ab.len(),
        st: 2 * b,
    };
    let nsweeps = n - 2;
    let threads = threads.clamp(1, nsweeps);
    let progress: Vec<AtomicUsize> = (0..nsweeps).map(|_| AtomicUsize::new(0)).collect();
    // (sweep, run, its reflectors), and the thread's tails
    type Piece = (usize, usize, Vec<Reflector>);
    let run = |t: usize| -> (Vec<Piece>, Vec<f64>) {
        let mut out = Vec::new();
        let mut arena = Vec::new();
        let mut scratch = vec![0.0f64; 3 * b];
        for j in 0..nsweeps {
            // sweep j has ⌈(n − j − 1)/b⌉ steps
            let steps = (n - j - 1).div_ceil(b);
            let (lo, hi) = (steps * t / threads, steps * (t + 1) / threads);
            if lo == hi {
                continue;
            }
            let prev = (j > 0).then(|| &progress[j - 1]);
            let r = sweep(
                &band,
                n,
                b,
                j,
                (lo, hi),
                prev,
                &progress[j],
                &mut scratch,
                avx2,
                (t, &mut arena),
            );
            out.push((j, t, r));
        }
        (out, arena)
    };
    let per_thread: Vec<(Vec<Piece>, Vec<f64>)> = if threads == 1 {
        vec![run(0)]
    } else {
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..threads).map(|t| scope.spawn(move || run(t))).collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("a stage-2 sweep thread panicked"))
                .collect()
        })
    };
    let (mut pieces, mut arenas) = (Vec::new(), Vec::with_capacity(threads));
    for (p, a) in per_thread {
        pieces.extend(p);
        arenas.push(a);
    }
    pieces.sort_by_key(|&(j, t, _)| (j, t));
    let mut sweeps: Vec<Vec<Reflector>> = Vec::with_capacity(nsweeps);
    let mut last = usize::MAX;
    for (j, _, refl) in pieces {
        if j == last {
            sweeps.last_mut().expect("pushed below").extend(refl);
        } else {
            sweeps.push(refl);
            last = j;
        }
    }
    (sweeps, arenas)
}

/// Steps `lo..hi` of sweep `j` (all of them: column `j` reduced to
/// tridiagonal form and the bulge chased to the end of the band). `prev` is
/// the previous sweep's count of finished steps (`usize::MAX` when done),
/// `mine` this sweep's: step `lo` waits until it reaches `lo`.
///
/// Steps with a full-length reflector (`b` = 32 or 64) go to
/// [`full_step_avx2`] when `avx2` (the CPU has AVX2 and FMA), all others to
/// the general code below, which is compiled twice, for baseline x86-64
/// (SSE2) and for AVX2, and uses no fused multiply–add. The result depends
/// only on `avx2`, not on the thread count.
#[allow(clippy::too_many_arguments)]
#[multiversion(targets("x86_64+avx2+fma"))]
fn sweep(
    band: &Band,
    n: usize,
    b: usize,
    j: usize,
    (lo, hi): (usize, usize),
    prev: Option<&AtomicUsize>,
    mine: &AtomicUsize,
    scratch: &mut [f64],
    avx2: bool,
    (arena, tails): (usize, &mut Vec<f64>),
) -> Vec<Reflector> {
    let (v, rest) = scratch.split_at_mut(b);
    let (p, q) = rest.split_at_mut(b);
    let mut reflectors = Vec::new();
    let wait = |counter: &AtomicUsize, target: usize| {
        let mut spins = 0u32;
        while counter.load(Ordering::Acquire) < target {
            spins += 1;
            if spins < 64 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
    };
    // step k reduces column `cc` (j for k = 0, r0 − b after) into rows
    // r0 = j + 1 + k·b …
    let mut r0 = j + 1 + lo * b;
    let mut cc = if lo == 0 { j } else { r0 - b };
    let mut k = lo;
    if lo > 0 {
        wait(mine, lo);
    }
    loop {
        if let Some(prev) = prev {
            wait(prev, k + SWEEP_LAG);
        }
        let r1 = (r0 + b - 1).min(n - 1);
        let len = r1 - r0 + 1;
        if len >= 2 {
            // reflector from A(r0..=r1, cc)
            let col = band.col(r0, cc, len);
            let tau = householder(col);
            if tau != 0.0 {
                v[0] = 1.0;
                v[1..len].copy_from_slice(&col[1..len]);
                for e in col[1..].iter_mut() {
                    *e = 0.0;
                }
                let v = &v[..len];
                let below = (r1 + b).min(n - 1).saturating_sub(r1);
                let full = len == b && (below == 0 || below == b);
                if full && b == 32 && avx2 {
                    // SAFETY: AVX2 and FMA detected
                    unsafe { full_step_avx2::<32>(band, cc, r0, v, tau, below > 0) };
                } else if full && b == 64 && avx2 {
                    // SAFETY: as above
                    unsafe { full_step_avx2::<64>(band, cc, r0, v, tau, below > 0) };
                } else {
                    // left: A(r0..=r1, cc+1..r0) ← H · (…)
                    for c in cc + 1..r0 {
                        let colc = band.col(r0, c, len);
                        let f = tau * dot(colc, v);
                        for (a, vi) in colc.iter_mut().zip(v) {
                            *a -= f * vi;
                        }
                    }
                    // two-sided on the diagonal block C = A(r0..=r1, r0..=r1):
                    // p = τCv, w = p − ½τ(pᵀv)v, C ← C − v wᵀ − w vᵀ
                    let p = &mut p[..len];
                    p.iter_mut().for_each(|x| *x = 0.0);
                    for u in 0..len {
                        let colu = band.col(r0 + u, r0 + u, len - u);
                        // colu[t − u] = C(t, u), t ≥ u: the column's share of
                        // p[u..] (an axpy) and p[u] += C(u+1.., u)ᵀ v[u+1..]
                        // (a dot with independent partial sums): both vectorise
                        let vu = v[u];
                        for (pt, cu) in p[u..].iter_mut().zip(colu.iter()) {
                            *pt += cu * vu;
                        }
                        p[u] += dot(&colu[1..], &v[u + 1..]);
                    }
                    let mut pv = 0.0;
                    for t in 0..len {
                        p[t] *= tau;
                        pv += p[t] * v[t];
                    }
                    let alpha = -0.5 * tau * pv;
                    for t in 0..len {
                        p[t] += alpha * v[t];
                    }
                    for u in 0..len {
                        let (vu, wu) = (v[u], p[u]);
                        let colu = band.col(r0 + u, r0 + u, len - u);
                        for ((c, vt), pt) in colu.iter_mut().zip(&v[u..]).zip(&p[u..]) {
                            *c -= vt * wu + pt * vu;
                        }
                    }
                    // right: E = A(s0..=s1, r0..=r1) ← E · H
                    if r1 + 1 < n {
                        let s0 = r1 + 1;
                        let s1 = (r1 + b).min(n - 1);
                        let h = s1 - s0 + 1;
                        let q = &mut q[..h];
                        q.iter_mut().for_each(|x| *x = 0.0);
                        for u in 0..len {
                            let colu = band.col(s0, r0 + u, h);
                            let vu = v[u];
                            for (qi, e) in q.iter_mut().zip(colu.iter()) {
                                *qi += e * vu;
                            }
                        }
                        for u in 0..len {
                            let f = tau * v[u];
                            let colu = band.col(s0, r0 + u, h);
                            for (e, qi) in colu.iter_mut().zip(q.iter()) {
                                *e -= qi * f;
                            }
                        }
                    }
                }
                reflectors.push(Reflector {
                    row: r0,
                    len,
                    tau,
                    arena,
                    at: tails.len(),
                });
                tails.extend_from_slice(&v[1..]);
            }
        }
        k += 1;
        if r1 + 1 >= n {
            mine.store(usize::MAX, Ordering::Release);
            break;
        }
        mine.store(k, Ordering::Release);
        if k == hi {
            break;
        }
        cc = r0;
        r0 = r1 + 1;
    }
    reflectors
}

/// One bulge-chasing step of [`sweep`] for a reflector of the full length
/// `B` (the band width, 32 or 64) with a full `B`-row block below it
/// (`right`) or none, in AVX2 registers: the same three applications as
/// the general code, arranged so that nothing waits on memory. The dot
/// products of the left application are all formed before any column is
/// updated; `p = C v` for the diagonal block reads each stored column as
/// the whole `B`-cell window from row `r0` with the cells above the
/// diagonal masked out ([`Band::window`]), so that `p` and `q = E v` are
/// accumulated in registers. (The general code's running sums through
/// memory, each iteration's vector loads straddling the previous one's
/// stores, and its one-at-a-time dot products made a step ≈ 2.5 µs at
/// `b = 32` on the project machine.) Fused multiply–adds.
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn full_step_avx2<const B: usize>(
    band: &Band,
    cc: usize,
    r0: usize,
    v: &[f64],
    tau: f64,
    right: bool,
) {
    use std::arch::x86_64::*;
    const { assert!(B.is_multiple_of(8)) };
    let nv = B / 4;
    assert!(v.len() == B && r0 > cc && r0 - cc <= B);
    let vp = v.as_ptr();
    let load = |p: *const f64| _mm256_loadu_pd(p);
    let hsum = |x: __m256d| {
        let lo = _mm256_castpd256_pd128(x);
        let hi = _mm256_extractf128_pd::<1>(x);
        let s = _mm_add_pd(lo, hi);
        _mm_cvtsd_f64(_mm_add_sd(s, _mm_unpackhi_pd(s, s)))
    };
    // SAFETY (all pointer arithmetic below): every column pointer comes from
    // `Band::col` / `Band::window`, which assert that `B` cells are in
    // bounds; offsets stay below `B`.
    // left: A(r0.., c) ← H A(r0.., c) for the columns between cc and r0
    let left = r0 - cc - 1;
    let mut f = [0.0f64; B];
    for (i, fi) in f.iter_mut().enumerate().take(left) {
        let col = band.col(r0, cc + 1 + i, B).as_ptr();
        let (mut a0, mut a1) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        for k in (0..nv).step_by(2) {
            a0 = _mm256_fmadd_pd(load(col.add(4 * k)), load(vp.add(4 * k)), a0);
            a1 = _mm256_fmadd_pd(load(col.add(4 * k + 4)), load(vp.add(4 * k + 4)), a1);
        }
        *fi = tau * hsum(_mm256_add_pd(a0, a1));
    }
    for (i, &fi) in f.iter().enumerate().take(left) {
        let col = band.col(r0, cc + 1 + i, B).as_mut_ptr();
        let g = _mm256_set1_pd(fi);
        for k in 0..nv {
            let c = col.add(4 * k);
            _mm256_storeu_pd(c, _mm256_fnmadd_pd(g, load(vp.add(4 * k)), load(c)));
        }
    }
    // diagonal block C (lower triangle stored): p = C v = L v + L̃ᵀ v (L
    // with the diagonal, L̃ without), both from column u's window
    let lane = _mm256_set_pd(3.0, 2.0, 1.0, 0.0);
    let mut p = [_mm256_setzero_pd(); 16];
    let mut part = [_mm256_setzero_pd(); B];
    for u in 0..B {
        let w = band.window::<B>(r0, r0 + u) as *const f64;
        let vu = _mm256_set1_pd(v[u]);
        let uf = _mm256_set1_pd(u as f64);
        let mut acc = _mm256_setzero_pd();
        for k in u / 4..nv {
            let t = _mm256_add_pd(lane, _mm256_set1_pd((4 * k) as f64));
            let x = load(w.add(4 * k));
            let lower = _mm256_and_pd(x, _mm256_cmp_pd::<_CMP_GE_OQ>(t, uf));
            let strict = _mm256_and_pd(x, _mm256_cmp_pd::<_CMP_GT_OQ>(t, uf));
            p[k] = _mm256_fmadd_pd(lower, vu, p[k]);
            acc = _mm256_fmadd_pd(strict, load(vp.add(4 * k)), acc);
        }
        part[u] = acc;
    }
    let mut pw = [0.0f64; B];
    for k in 0..nv {
        _mm256_storeu_pd(pw.as_mut_ptr().add(4 * k), p[k]);
    }
    let mut pv = 0.0;
    for t in 0..B {
        pw[t] = (pw[t] + hsum(part[t])) * tau;
        pv += pw[t] * v[t];
    }
    let alpha = -0.5 * tau * pv;
    for t in 0..B {
        pw[t] += alpha * v[t];
    }
    // C ← C − v wᵀ − w vᵀ (w = pw) on the stored lower triangle: whole
    // window chunks, the diagonal one stored under a mask
    let wp = pw.as_ptr();
    for u in 0..B {
        let w = band.window::<B>(r0, r0 + u);
        let (vu, wu) = (_mm256_set1_pd(v[u]), _mm256_set1_pd(pw[u]));
        let k0 = u / 4;
        for k in k0..nv {
            let c = w.add(4 * k);
            let x = _mm256_fnmadd_pd(load(vp.add(4 * k)), wu, load(c));
            let x = _mm256_fnmadd_pd(load(wp.add(4 * k)), vu, x);
            if k == k0 {
                let t = _mm256_add_pd(lane, _mm256_set1_pd((4 * k) as f64));
                let keep = _mm256_cmp_pd::<_CMP_GE_OQ>(t, _mm256_set1_pd(u as f64));
                _mm256_maskstore_pd(c, _mm256_castpd_si256(keep), x);
            } else {
                _mm256_storeu_pd(c, x);
            }
        }
    }
    if !right {
        return;
    }
    // right: E = A(r0+B.., r0..r0+B) ← E H: q = E v, E −= q (τv)ᵀ
    let s0 = r0 + B;
    let mut q = [_mm256_setzero_pd(); 16];
    for u in 0..B {
        let col = band.col(s0, r0 + u, B).as_ptr();
        let vu = _mm256_set1_pd(v[u]);
        for k in 0..nv {
            q[k] = _mm256_fmadd_pd(load(col.add(4 * k)), vu, q[k]);
        }
    }
    for u in 0..B {
        let col = band.col(s0, r0 + u, B).as_mut_ptr();
        let g = _mm256_set1_pd(tau * v[u]);
        for k in 0..nv {
            let c = col.add(4 * k);
            _mm256_storeu_pd(c, _mm256_fnmadd_pd(q[k], g, load(c)));
        }
    }
}

/// Stand-in off x86-64, where [`has_avx2_fma`] is false.
#[cfg(not(target_arch = "x86_64"))]
unsafe fn full_step_avx2<const B: usize>(_: &Band, _: usize, _: usize, _: &[f64], _: f64, _: bool) {
    unreachable!("AVX2 kernel called off x86-64")
}

/// Whether [`full_step_avx2`] can run on this CPU.
fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// One stage-2 reflector in a batch of [`reflect_batch`]: first row, length,
/// `τ`, and the tail of `v` (`v = [1, tail]`).
type BatchedReflector<'a> = (usize, usize, f64, &'a [f64]);

/// `zt ← H_m ⋯ H_1 zt` for a batch of reflectors `H = I − τ v vᵀ` (applied
/// first to last) on rows of `W` entries stored `S ≥ W` apart, in chunks of
/// [`PAIR_LANES`] columns: the whole batch is applied to one chunk before
/// the next, so the chunk's window of rows (`b + batch` rows) stays in L1
/// across the batch. Per reflector and chunk, `a = τ vᵀ rows` with the
/// accumulators in registers, then `rows −= v a`; reflectors of consecutive
/// sweeps two at a time in one pass over their rows (paper benchmark, 536
/// vectors at `n = 8200`: 2.99 → 2.53 s; medium 0.09 → 0.07 s). The AVX2
/// clone fuses multiplies and adds.
#[multiversion(targets("x86_64+avx2+fma"))]
fn reflect_batch<const W: usize, const S: usize>(zt: &mut [f64], batch: &[BatchedReflector<'_>]) {
    let fused = multiversion::target::target_cfg_f!(target_feature = "fma");
    // consecutive reflectors of the batch come from consecutive sweeps, the
    // second's window one row above the first's: such pairs are applied in
    // one pass (`H_b H_a R = R − v_a a − v_b b` with `a = τ_a v_aᵀR`,
    // `b = τ_b (v_bᵀR − (v_bᵀv_a) a)`), both vectors padded to the union
    let mut ops: Vec<BatchOp> = Vec::with_capacity(batch.len());
    let mut pads: Vec<f64> = Vec::new();
    let mut i = 0;
    while i < batch.len() {
        let (ra, la, ta, tail_a) = batch[i];
        match batch.get(i + 1) {
            Some(&(rb, lb, tb, tail_b)) if rb + 1 == ra => {
                let len = (la + 1).max(lb);
                let at = pads.len();
                pads.resize(at + 2 * len, 0.0);
                let (va, vb) = pads[at..].split_at_mut(len);
                va[1] = 1.0;
                va[2..1 + la].copy_from_slice(tail_a);
                vb[0] = 1.0;
                vb[1..lb].copy_from_slice(tail_b);
                let cab = va.iter().zip(vb.iter()).map(|(x, y)| x * y).sum();
                ops.push(BatchOp::Pair {
                    row: rb,
                    len,
                    at,
                    taus: (ta, tb),
                    cab,
                });
                i += 2;
            }
            _ => {
                ops.push(BatchOp::Single(i));
                i += 1;
            }
        }
    }
    for c in (0..W).step_by(PAIR_LANES) {
        for op in &ops {
            match *op {
                BatchOp::Single(i) => {
                    let (row, len, tau, tail) = batch[i];
                    reflect_chunk::<S>(&mut zt[row * S..(row + len) * S], tail, tau, c, fused);
                }
                BatchOp::Pair {
                    row,
                    len,
                    at,
                    taus,
                    cab,
                } => reflect_pair_chunk::<S>(
                    &mut zt[row * S..(row + len) * S],
                    (&pads[at..at + len], &pads[at + len..at + 2 * len]),
                    taus,
                    cab,
                    c,
                    fused,
                ),
            }
        }
    }
}

/// One step of [`reflect_batch`]: a reflector alone (its index in the
/// batch), or a pair applied in one pass (first row of the union of their
/// windows, its length, where the padded `v_a`, `v_b` start in the pad
/// buffer, `(τ_a, τ_b)`, `v_bᵀ v_a`).
enum BatchOp {
    Single(usize),
    Pair {
        row: usize,
        len: usize,
        at: usize,
        taus: (f64, f64),
        cab: f64,
    },
}

/// Columns `c .. c + PAIR_LANES` of [`reflect_batch`] for one reflector.
#[inline(always)]
fn reflect_chunk<const S: usize>(rows: &mut [f64], tail: &[f64], tau: f64, c: usize, fused: bool) {
    const L: usize = PAIR_LANES;
    let madd = |a: f64, b: f64, c: f64| if fused { a.mul_add(b, c) } else { a * b + c };
    let (head, rest) = rows.split_at_mut(S);
    let (rest, _) = rest.as_chunks_mut::<S>();
    let mut acc: [f64; L] = head[c..c + L]
        .try_into()
        .expect("W is a multiple of the lane count");
    for (row, &vt) in rest.iter().zip(tail) {
        let seg = &row[c..c + L];
        for l in 0..L {
            acc[l] = madd(vt, seg[l], acc[l]);
        }
    }
    for l in 0..L {
        acc[l] *= tau;
        head[c + l] -= acc[l];
    }
    for (row, &vt) in rest.iter_mut().zip(tail) {
        let seg = &mut row[c..c + L];
        for l in 0..L {
            seg[l] = madd(-vt, acc[l], seg[l]);
        }
    }
}

/// Columns `c .. c + PAIR_LANES` of [`reflect_batch`] for a pair of
/// reflectors `a` then `b` (padded vectors over the rows of `rows`).
#[inline(always)]
fn reflect_pair_chunk<const S: usize>(
    rows: &mut [f64],
    (va, vb): (&[f64], &[f64]),
    (ta, tb): (f64, f64),
    cab: f64,
    c: usize,
    fused: bool,
) {
    const L: usize = PAIR_LANES;
    let madd = |a: f64, b: f64, c: f64| if fused { a.mul_add(b, c) } else { a * b + c };
    let (rows, _) = rows.as_chunks_mut::<S>();
    let mut sa = [0.0f64; L];
    let mut sb = [0.0f64; L];
    for ((row, &a), &b) in rows.iter().zip(va).zip(vb) {
        let seg = &row[c..c + L];
        for l in 0..L {
            sa[l] = madd(a, seg[l], sa[l]);
            sb[l] = madd(b, seg[l], sb[l]);
        }
    }
    for l in 0..L {
        sa[l] *= ta;
        sb[l] = tb * (sb[l] - cab * sa[l]);
    }
    for ((row, &a), &b) in rows.iter_mut().zip(va).zip(vb) {
        let seg = &mut row[c..c + L];
        for l in 0..L {
            seg[l] = madd(-a, sa[l], madd(-b, sb[l], seg[l]));
        }
    }
}

/// Columns per register-resident chunk of [`reflect_batch`]: two
/// reflectors' accumulators of 16 lanes each are eight AVX2 registers.
const PAIR_LANES: usize = 16;

/// Column blocks `(start, end, width)` of the stage-2 back-transformation:
/// 128 columns each, the remainder in one block of 32 or 64.
fn q2_blocks(r: usize) -> Vec<(usize, usize, usize)> {
    let mut blocks = Vec::new();
    let mut c0 = 0;
    while c0 < r {
        let width = match r - c0 {
            left if left > 64 => 128,
            left if left > 32 => 64,
            _ => 32,
        };
        blocks.push((c0, (c0 + width).min(r), width));
        c0 += width;
    }
    blocks
}

/// One column block after [`TwoStage::q2_block`].
struct Q2Block {
    c0: usize,
    c1: usize,
    stride: usize,
    zt: Vec<f64>,
}

impl Q2Block {
    /// Writes the block back into its columns of `z`.
    fn write(&self, mut z: MatMut<'_, f64>) {
        for c in 0..self.c1 - self.c0 {
            for i in 0..z.nrows() {
                z[(i, self.c0 + c)] = self.zt[i * self.stride + c];
            }
        }
    }
}

/// Sweeps whose reflectors are applied together in the back-transformation.
const APPLY_GROUP: usize = 32;

impl TwoStage {
    /// `zt ← Q₂ zt` for one block of rows of `W` entries.
    ///
    /// The reflectors are applied in an order that keeps a window of
    /// `b + APPLY_GROUP` rows hot: sweeps in groups of [`APPLY_GROUP`], and
    /// within a group step by step down the matrix. This is a reordering of
    /// commuting factors of `Q₂ = ∏_j ∏_k H_{j,k}` (sweep `j`, chase step `k`,
    /// rows `[j+1+kb, j+(k+1)b]`): `H_{j,k}` overlaps only `H_{j+i,k}`
    /// (`0 < i < b`) and `H_{j+i,k−1}`, `H_{j+i,k−2}`, … of later sweeps, and
    /// the group order (groups ascending; within a group steps descending,
    /// sweeps ascending within a step) keeps every overlapping pair in its
    /// original order. Applied to `zt`, the order is reversed.
    fn apply_q2_block<const W: usize, const S: usize>(&self, zt: &mut [f64]) {
        let nsweeps = self.sweeps.len();
        let mut g_end = nsweeps;
        while g_end > 0 {
            let g0 = g_end.saturating_sub(APPLY_GROUP);
            let mut cursor: Vec<usize> = vec![0; g_end - g0];
            let mut batch: Vec<BatchedReflector<'_>> = Vec::with_capacity(APPLY_GROUP);
            loop {
                // the smallest pending step in the group
                let mut k_min = usize::MAX;
                for (jj, j) in (g0..g_end).enumerate() {
                    let refl = &self.sweeps[j];
                    if let Some(h) = refl.get(cursor[jj]) {
                        k_min = k_min.min(h.row - j - 1);
                    }
                }
                if k_min == usize::MAX {
                    break;
                }
                // all reflectors of that step (row offsets within the step are
                // multiples of b, so "row − j − 1" orders steps), latest sweep first
                batch.clear();
                for (jj, j) in (g0..g_end).enumerate().rev() {
                    let refl = &self.sweeps[j];
                    if let Some(h) = refl.get(cursor[jj]) {
                        if h.row - j - 1 == k_min {
                            let tail = &self.tails[h.arena][h.at..h.at + h.len - 1];
                            batch.push((h.row, h.len, h.tau, tail));
                            cursor[jj] += 1;
                        }
                    }
                }
                reflect_batch::<W, S>(zt, &batch);
            }
            g_end = g0;
        }
    }

    /// `z ← Q₁ z` (the stage-1 panels in reverse order, GEMMs).
    fn apply_q1(&self, mut z: MatMut<'_, f64>, par: Par) {
        let n = z.nrows();
        let group = APPLY_Q1_GROUP;
        // reverse order of groups of panels p..p+g: their product
        // H_p ⋯ H_{p+g−1} = I − V T Vᵀ in compact form (LAPACK `dlarft`'s
        // recurrence on blocks: appending a panel (V_q, S_q) to (V, T) gives
        // T ← [T, −T (VᵀV_q) S_q; 0, S_q]), then
        // z[row0..] ← (I − V T Vᵀ) z[row0..]: one pass over z per group
        let mut end = self.panels.len();
        while end > 0 {
            let start = end.saturating_sub(group);
            let first = &self.panels[start];
            let row0 = first.row0;
            let m = n - row0;
            let merged = (end - start > 1).then(|| {
                let widths: usize = self.panels[start..end].iter().map(|p| p.v.ncols()).sum();
                let mut v = Mat::<f64>::zeros(m, widths);
                let mut t = Mat::<f64>::zeros(widths, widths);
                let mut k = 0;
                for panel in &self.panels[start..end] {
                    let (off, w) = (panel.row0 - row0, panel.v.ncols());
                    v.as_mut()
                        .submatrix_mut(off, k, m - off, w)
                        .copy_from(panel.v.as_ref());
                    if k > 0 {
                        // −T (VᵀV_q) S_q for the columns of this panel
                        let vtvq = product(
                            v.as_ref().subcols(0, k).transpose(),
                            v.as_ref().subcols(k, w),
                            par,
                        );
                        let tv = product(t.as_ref().submatrix(0, 0, k, k), vtvq.as_ref(), Par::Seq);
                        matmul(
                            t.as_mut().submatrix_mut(0, k, k, w),
                            Accum::Replace,
                            tv.as_ref(),
                            panel.s.as_ref(),
                            -1.0,
                            Par::Seq,
                        );
                    }
                    t.as_mut()
                        .submatrix_mut(k, k, w, w)
                        .copy_from(panel.s.as_ref());
                    k += w;
                }
                (v, t)
            });
            let (v, t) = match &merged {
                Some((v, t)) => (v.as_ref(), t.as_ref()),
                None => (first.v.as_ref(), first.s.as_ref()),
            };
            let mut zs = z.rb_mut().subrows_mut(row0, m);
            let vtz = product(v.transpose(), zs.rb(), par);
            let tvtz = product(t, vtz.as_ref(), par);
            matmul(zs.rb_mut(), Accum::Add, v, tvtz.as_ref(), -1.0, par);
            end = start;
        }
    }

    /// `Q₂` applied to the columns `blk` of `z` (a row-major copy, so that a
    /// reflector touches one contiguous piece).
    fn q2_block(&self, z: MatRef<'_, f64>, blk: (usize, usize, usize)) -> Q2Block {
        let (c0, c1, width) = blk;
        let n = z.nrows();
        // rows of exactly `width` entries (zero padding), so the kernel's
        // loops have a compile-time trip count, stored `width + 8` apart: a
        // power-of-two row stride maps a reflector's rows onto a quarter of
        // the L1 sets (conflict misses)
        let stride = width + 8;
        let mut zt = vec![0.0f64; n * stride];
        for c in 0..c1 - c0 {
            for i in 0..n {
                zt[i * stride + c] = z[(i, c0 + c)];
            }
        }
        match width {
            128 => self.apply_q2_block::<128, 136>(&mut zt),
            64 => self.apply_q2_block::<64, 72>(&mut zt),
            _ => self.apply_q2_block::<32, 40>(&mut zt),
        }
        Q2Block { c0, c1, stride, zt }
    }

    /// `z ← Q₁ Q₂ z` (`z`: eigenvectors of `T` as columns → those of `A`).
    /// Negligible entries are set to zero first and between the stages
    /// ([`flush_negligible`]).
    pub(crate) fn apply_q(&self, mut z: MatMut<'_, f64>, par: Par) {
        let n = z.nrows();
        let r = z.ncols();
        if r == 0 || n == 0 {
            return;
        }
        let t0 = std::time::Instant::now();
        flush_negligible(z.rb_mut());
        // stage 2, reverse order, parallel over blocks of columns (row-major
        // copy of each block so that a reflector touches one contiguous piece)
        let blocks = q2_blocks(r);
        let zr = z.rb();
        let done: Vec<Q2Block> = blocks
            .par_iter()
            .map(|&blk| self.q2_block(zr, blk))
            .collect();
        for blk in done {
            blk.write(z.rb_mut());
        }
        if super::trace_on() {
            eprintln!(
                "mrdmd trace: n {n}: stage-2 reflectors on {r} vectors {:.2} s",
                t0.elapsed().as_secs_f64()
            );
        }
        flush_negligible(z.rb_mut());
        self.apply_q1(z, par);
    }
}

/// Magnitude below which an entry of a unit vector is set to zero before a
/// back-transformation ([`flush_negligible`]).
const NEGLIGIBLE: f64 = 1e-280;

/// Sets the entries of `z` (unit columns) below [`NEGLIGIBLE`] to zero.
/// Eigenvectors of a tridiagonal matrix are often localised, their entries
/// decaying exponentially away from the support into subnormal numbers
/// (medium benchmark: 59 000 of the 279 000 entries of one column block),
/// and arithmetic on subnormals is slow on many x86 cores (on an Intel
/// Xeon VM the stage-2 back-transformation of the medium benchmark took
/// 3.5 s with them and 0.06 s without; `r_0` bit-identical). An entry of
/// `10⁻²⁸⁰` changes no product by more than that; LAPACK's MRRR likewise
/// truncates a vector's support where its entries are negligible.
fn flush_negligible(mut z: MatMut<'_, f64>) {
    for j in 0..z.ncols() {
        for x in z.rb_mut().col_mut(j).iter_mut() {
            if x.abs() < NEGLIGIBLE {
                *x = 0.0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Side;

    fn sym(n: usize, seed: u64) -> Mat<f64> {
        let mut state = seed | 1;
        let mut rnd = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let b = Mat::from_fn(n, n, |_, _| rnd());
        &b + b.transpose()
    }

    /// Stage 1 of `a` (bandwidth `b`) in stage 2's skewed band storage.
    fn stage1_band(a: &Mat<f64>, b: usize) -> Vec<f64> {
        let n = a.nrows();
        let mut w = a.clone();
        let _ = stage1(w.as_mut(), b, Par::Seq);
        let ld = 2 * b + 1;
        let mut ab = vec![0.0f64; n * ld];
        for c in 0..n {
            for i in c..(c + b + 1).min(n) {
                ab[c * (ld - 1) + i] = w[(i, c)];
            }
        }
        ab
    }

    /// The explicit `Q₁Q₂` (apply to the identity) and `T`.
    fn explicit(a: &Mat<f64>, b: usize) -> (Mat<f64>, Mat<f64>) {
        let n = a.nrows();
        let ts = tridiagonalise(a.clone(), n, b, Par::Seq);
        let mut q = Mat::<f64>::identity(n, n);
        ts.apply_q(q.as_mut(), Par::Seq);
        (q, dense_t(&ts))
    }

    /// `T` as a dense matrix.
    fn dense_t(ts: &TwoStage) -> Mat<f64> {
        super::super::kernels::dense_tridiagonal(&ts.diag, &ts.off)
    }

    fn max_abs(m: &Mat<f64>) -> f64 {
        let mut x = 0.0f64;
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                x = x.max(m[(i, j)].abs());
            }
        }
        x
    }

    /// Vectors whose entries decay into subnormal numbers (as localised
    /// eigenvectors of `T` do) are back-transformed as the explicit
    /// `Q₁Q₂` transforms them: the flushed entries (`< 10⁻²⁸⁰`) change
    /// nothing measurable, and no subnormal entry is left in the input.
    #[test]
    fn negligible_entries_are_flushed_without_changing_the_result() {
        let (n, b) = (300, 16);
        let a = sym(n, 5);
        let ts = tridiagonalise(a.clone(), n, b, Par::Seq);
        let mut q = Mat::<f64>::identity(n, n);
        ts.apply_q(q.as_mut(), Par::Seq);
        // column c: 1 at row 2c mod n, then a factor 2^-9 per row
        let z = Mat::from_fn(n, 40, |i, c| {
            let k = (i as i64 - (2 * c % n) as i64).unsigned_abs() as i32;
            (-9.0 * k as f64).exp2()
        });
        assert!(z.col(0).iter().any(|x| x.is_subnormal()));
        let mut flushed = z.clone();
        flush_negligible(flushed.as_mut());
        assert!(flushed.col(0).iter().all(|x| !x.is_subnormal()));
        assert!(flushed.col(0).iter().all(|&x| x == 0.0 || x >= NEGLIGIBLE));
        let want = &q * &z;
        let mut got = z.clone();
        ts.apply_q(got.as_mut(), Par::Seq);
        let err = max_abs(&(&got - &want));
        assert!(err < 1e-13, "{err:e}");
    }

    #[test]
    fn factorisation_is_orthogonal_and_exact() {
        // sizes around the panel and band edges, bandwidths 1 .. > n
        for &(n, b) in &[
            (1, 4),
            (2, 4),
            (3, 1),
            (3, 2),
            (5, 2),
            (9, 4),
            (10, 4),
            (11, 4),
            (40, 3),
            (64, 8),
            (97, 16),
            (130, 32),
            (20, 40),
            (300, 64),
        ] {
            let a = sym(n, 11 + 7 * n as u64 + b as u64);
            let (q, t) = explicit(&a, b);
            let eye = Mat::<f64>::identity(n, n);
            let orth = max_abs(&(q.transpose() * &q - &eye));
            let recon = max_abs(&(&q * &t * q.transpose() - &a)) / max_abs(&a).max(1e-300);
            let tol = 1e-13 * (n as f64).max(1.0) * 10.0;
            assert!(orth < tol, "n {n} b {b}: QᵀQ − I = {orth:e}");
            assert!(recon < tol, "n {n} b {b}: QTQᵀ − A = {recon:e}");
        }
    }

    /// The blocked symmetric product reads the lower triangle only and
    /// equals the dense product, at sizes around its block edges.
    #[test]
    fn symmetric_product_from_the_lower_triangle() {
        for &(m, k) in &[
            (1usize, 3usize),
            (127, 5),
            (128, 32),
            (129, 7),
            (300, 64),
            (700, 33),
        ] {
            let a = sym(m, 11 + m as u64);
            let v = sym(m.max(k), 5 + k as u64)
                .subcols(0, k)
                .subrows(0, m)
                .to_owned();
            // garbage above the diagonal must not be read
            let mut stored = a.clone();
            for j in 0..m {
                for i in 0..j {
                    stored[(i, j)] = f64::NAN;
                }
            }
            let want = &a * &v;
            for par in [Par::Seq, Par::rayon(2)] {
                let got = sym_lower_times(stored.as_ref(), v.as_ref(), par);
                let err = (&got - &want).norm_max();
                assert!(
                    err <= 1e-12 * want.norm_max().max(1.0),
                    "m {m} k {k}: {err:e}"
                );
            }
        }
    }

    /// `A V` gives the same bits on one thread, on two, and on two of
    /// which one is busy with other work: its rounding is fixed by the
    /// runs of tiles alone (until 2026-12-22 rayon's `fold` made one
    /// accumulator per split, and the splits followed the work stealing, so
    /// a fit beside a busy core could differ from the same fit on idle
    /// ones in the last bits).
    #[test]
    fn symmetric_product_has_the_same_bits_however_the_threads_run() {
        let (m, k) = (1300, 64);
        let a = sym(m, 41);
        let v = sym(m, 43).subcols(0, k).to_owned();
        let seq = sym_lower_times(a.as_ref(), v.as_ref(), Par::Seq);
        let par = sym_lower_times(a.as_ref(), v.as_ref(), Par::rayon(2));
        assert!(seq == par, "one thread against two");
        let done = std::sync::atomic::AtomicBool::new(false);
        let (_, busy) = rayon::join(
            || {
                // the other core busy until the product is done
                let mut x = 1.0f64;
                while !done.load(std::sync::atomic::Ordering::Relaxed) {
                    x = (x * 1.000001).sin() + 1.0;
                }
                x
            },
            || {
                let y = sym_lower_times(a.as_ref(), v.as_ref(), Par::rayon(2));
                done.store(true, std::sync::atomic::Ordering::Relaxed);
                y
            },
        );
        assert!(seq == busy, "beside a busy thread");
    }

    #[test]
    fn eigenvalues_match_faer() {
        for &(n, b) in &[(150, 16), (301, 32), (257, 64)] {
            let a = sym(n, 3 + n as u64);
            let want = a.self_adjoint_eigenvalues(Side::Lower).unwrap();
            let ts = tridiagonalise(a.clone(), n, b, Par::rayon(2));
            let t = dense_t(&ts);
            let got = t.self_adjoint_eigenvalues(Side::Lower).unwrap();
            let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g - w).abs() < 1e-13 * scale * n as f64,
                    "n {n}: {g} vs {w}"
                );
            }
        }
    }

    #[test]
    fn concurrent_sweeps_give_the_sequential_result_bit_for_bit() {
        for &(n, b) in &[(300, 8), (257, 16), (100, 40), (400, 32), (300, 64)] {
            let ab = stage1_band(&sym(n, 5 + n as u64), b);
            let mut ab1 = ab.clone();
            let (s1, a1) = stage2(&mut ab1, n, b, 1, has_avx2_fma());
            for threads in [2, 3, 4] {
                let mut abt = ab.clone();
                let (st, at) = stage2(&mut abt, n, b, threads, has_avx2_fma());
                assert!(ab1 == abt, "n {n} b {b} threads {threads}: band differs");
                assert_eq!(s1.len(), st.len());
                for (r1, rt) in s1.iter().zip(&st) {
                    assert!(r1.len() == rt.len());
                    for (x, y) in r1.iter().zip(rt) {
                        let tail = |h: &Reflector, a: &[Vec<f64>]| {
                            a[h.arena][h.at..h.at + h.len - 1].to_vec()
                        };
                        assert!(x.row == y.row && x.len == y.len && x.tau == y.tau);
                        assert!(tail(x, &a1) == tail(y, &at));
                    }
                }
            }
        }
    }

    /// The AVX2 step kernel and the general code reduce the same band to
    /// the same tridiagonal matrix up to rounding (b = 32 and 64, the widths
    /// the kernel serves, with band ends where the general code takes over).
    #[test]
    fn vector_step_kernel_matches_the_general_code() {
        if !has_avx2_fma() {
            return;
        }
        for &(n, b) in &[(200usize, 32usize), (301, 32), (257, 64), (400, 64)] {
            let a = sym(n, 17 + n as u64);
            let mut ab = stage1_band(&a, b);
            let ld = 2 * b + 1;
            let mut general = ab.clone();
            let (sg, _) = stage2(&mut general, n, b, 1, false);
            let (sv, _) = stage2(&mut ab, n, b, 2, true);
            assert_eq!(sg.len(), sv.len());
            // the tridiagonal entries are not forward stable, its eigenvalues
            // are: both sets within a few ε‖A‖ n of each other
            let eig = |band: &[f64]| {
                let d: Vec<f64> = (0..n).map(|c| band[c * (ld - 1) + c]).collect();
                let e: Vec<f64> = (0..n - 1).map(|c| band[c * (ld - 1) + c + 1]).collect();
                let mut l = super::super::kernels::pwk_eigenvalues(&d, &e).expect("converges");
                l.sort_by(f64::total_cmp);
                l
            };
            let scale = a.norm_max() * n as f64;
            let worst = eig(&general)
                .iter()
                .zip(eig(&ab))
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(worst <= 1e-13 * scale, "n {n} b {b}: {worst:e}");
        }
    }

    #[test]
    fn zero_and_already_banded_matrices() {
        // exact zeros below the band: identity reflectors everywhere
        let n = 50;
        let z = Mat::<f64>::zeros(n, n);
        let (q, t) = explicit(&z, 8);
        assert!(max_abs(&t) == 0.0);
        assert!(max_abs(&(q.transpose() * &q - Mat::<f64>::identity(n, n))) < 1e-14);
        let tri = Mat::from_fn(n, n, |i, j| {
            if i.abs_diff(j) <= 1 {
                1.0 + i as f64
            } else {
                0.0
            }
        });
        let tri = &tri + tri.transpose();
        let (q, t) = explicit(&tri, 8);
        assert!(max_abs(&(&q * &t * q.transpose() - &tri)) < 1e-12);
    }
}
