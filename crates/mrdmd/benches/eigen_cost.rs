//! Cost of faer's symmetric eigensolver at the sizes of the paper-scale
//! mrDMD level-0 Gram matrix (n_snapshots − 1 = 8200) and below: full
//! eigen-decomposition, eigenvalues only, and the Householder
//! one-stage tridiagonalisation alone (what the Hankel engine used first),
//! against the engine's own solver (`mrdmd::hankel_engine::symmetric_top_eigen`:
//! two-stage reduction, every eigenvalue, the top `r` eigenvectors).
//!
//! Run: `cargo bench -p mrdmd --bench eigen_cost -- 2000 4000 8200`
//! (`SKIP_FULL=1` skips faer's full eigen-decomposition, `TOP_R=536` sets
//! the number of eigenvectors of the engine's solver; `ONLY_OURS=1` times
//! only the engine's solver, three times per size).

use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::tridiag;
use faer::{Mat, Side};

fn gram(n: usize) -> Mat<f64> {
    // a Gram-like SPD matrix: B^T B with B pseudo-random n × n
    let mut state = 0x1234_5678_9abc_def0u64;
    let mut rnd = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let b = Mat::from_fn(n, n, |_, _| rnd());
    b.transpose() * &b
}

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![2000, 4000]
    } else {
        sizes
    };
    let par = faer::get_global_parallelism();
    println!("parallelism {par:?}");
    for n in sizes {
        let g = gram(n);
        let r: usize = std::env::var("TOP_R")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(n / 16)
            .min(n);
        if std::env::var("ONLY_OURS").is_ok() {
            for _ in 0..3 {
                let t = Instant::now();
                let _ = mrdmd::hankel_engine::symmetric_top_eigen(g.clone(), r).unwrap();
                println!("n={n} r={r}: {:.2} s", t.elapsed().as_secs_f64());
            }
            continue;
        }
        let t = Instant::now();
        let vals = g.self_adjoint_eigenvalues(Side::Lower).unwrap();
        let t_vals = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let mut a = g.clone();
        let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n, n);
        let mut h = Mat::<f64>::zeros(bs, n - 1);
        let mut buf = MemBuffer::new(tridiag::tridiag_in_place_scratch::<f64>(
            n,
            par,
            Default::default(),
        ));
        tridiag::tridiag_in_place(
            a.as_mut(),
            h.as_mut(),
            par,
            MemStack::new(&mut buf),
            Default::default(),
        );
        let t_tri = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let full = if n <= 8200 && std::env::var("SKIP_FULL").is_err() {
            let e = g.self_adjoint_eigen(Side::Lower).unwrap();
            Some(e.S().column_vector()[n - 1])
        } else {
            None
        };
        let t_full = t.elapsed().as_secs_f64();
        let a = g.clone();
        let t = Instant::now();
        let (ours, _) = mrdmd::hankel_engine::symmetric_top_eigen(a, r).unwrap();
        let t_ours = t.elapsed().as_secs_f64();
        let dmax = ours
            .iter()
            .zip(vals.iter().rev())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f64, f64::max);
        println!(
            "n={n}: faer eigenvalues only {t_vals:.2} s, faer one-stage tridiagonalisation {t_tri:.2} s, faer full eigen {t_full:.2} s (max {:.3e} {:?}); engine two-stage: every eigenvalue + top {r} vectors {t_ours:.2} s (max |Δλ| vs faer {dmax:.2e})",
            vals[n - 1],
            full,
        );
    }
}
