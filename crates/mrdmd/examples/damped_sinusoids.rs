//! DMD of a sum of two damped sinusoids recovers their eigenvalues.
//!
//! `y(t) = e^{−0.02 t} cos(0.3 t) + 0.5 e^{−0.05 t} cos(0.7 t)`, sampled at
//! `Δt = 0.1`, embedded with delay 20 (21 rows, [`mrdmd::hankel`]); a DMD of
//! rank 4 (paper §3.1, Algorithm 1) must give `ω = ln λ / Δt` equal to
//! `−0.02 ± 0.3i` and `−0.05 ± 0.7i` (rad per unit time). The signal lies
//! exactly in a four-dimensional space, so the recovery is exact to rounding.
//!
//! Run with `cargo run --release --example damped_sinusoids -p mrdmd`.

use mrdmd::{c64, Dmd, DmdOptions, Rank};

fn main() -> mrdmd::Result<()> {
    let dt = 0.1;
    let y: Vec<f64> = (0..400)
        .map(|k| {
            let t = k as f64 * dt;
            (-0.02 * t).exp() * (0.3 * t).cos() + 0.5 * (-0.05 * t).exp() * (0.7 * t).cos()
        })
        .collect();
    let snapshots = mrdmd::hankel(&y, 20)?;
    let dmd = Dmd::fit(
        snapshots.as_ref(),
        &DmdOptions {
            rank: Rank::Fixed(4),
            ..Default::default()
        },
    )?;
    let mut omega: Vec<c64> = dmd
        .eigenvalues()
        .iter()
        .map(|&l| mrdmd::dmd::eig_ln(l) / dt)
        .collect();
    omega.sort_by(|a, b| a.im.total_cmp(&b.im));
    let expected = [
        c64::new(-0.05, -0.7),
        c64::new(-0.02, -0.3),
        c64::new(-0.02, 0.3),
        c64::new(-0.05, 0.7),
    ];
    let mut worst = 0.0f64;
    for (w, e) in omega.iter().zip(&expected) {
        println!(
            "omega = {:+.6} {:+.6}i (expected {:+.2} {:+.2}i)",
            w.re, w.im, e.re, e.im
        );
        worst = worst.max((w - e).norm());
    }
    println!("largest eigenvalue error |omega - expected| = {worst:.2e}");
    assert_eq!(omega.len(), 4, "rank 4 gives four eigenvalues");
    assert!(
        worst < 1e-8,
        "the DMD must recover the eigenvalues: error {worst:e}"
    );
    Ok(())
}
