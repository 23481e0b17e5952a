//! The mrDMD residual `r_0` of a short signal with both engines.
//!
//! A slow tone plus a short burst at sample 300: the mrDMD (paper §3.2–3.3,
//! delay 400, `L = 4`, optimal hard threshold) removes the slow modes, so the
//! residual keeps the burst. The dense reference engine ([`DenseEngine`],
//! an SVD of the Hankel matrix per bin) and the structure-exploiting
//! [`HankelEngine`] must give the same `r_0` (relative difference below
//! `10⁻⁶`, the tolerance of docs/verification.md), and the residual's largest
//! value must lie within 10 samples of the burst.
//!
//! Run with `cargo run --release --example mrdmd_residual -p mrdmd`.

use mrdmd::{DenseEngine, HankelEngine, MrdmdOptions, Request, TimeDelayMrdmd};

fn main() -> mrdmd::Result<()> {
    let y: Vec<f64> = (0..1000)
        .map(|k| {
            let t = k as f64;
            let burst = if (300..306).contains(&k) { 0.5 } else { 0.0 };
            (0.01 * t).sin() + 0.3 * (0.004 * t).cos() + burst
        })
        .collect();
    let (delay, options) = (
        400,
        MrdmdOptions {
            max_level: 4,
            ..Default::default()
        },
    );
    let request = Request::default(); // r_0 only
    let dense = DenseEngine.decompose(&y, delay, &options, &request)?;
    let hankel = HankelEngine::default().decompose(&y, delay, &options, &request)?;
    let (rd, rh) = (dense.residual(0).unwrap(), hankel.residual(0).unwrap());
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let diff: Vec<f64> = rd.iter().zip(rh).map(|(a, b)| a - b).collect();
    let rel = norm(&diff) / norm(rd);
    let peak = rd
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .map(|(i, _)| i)
        .unwrap();
    println!(
        "r_0: {} samples, |r_0| = {:.4} (signal {:.4}), largest at sample {peak}",
        rd.len(),
        norm(rd),
        norm(&y[..rd.len()])
    );
    println!("relative difference dense vs hankel engine: {rel:.2e}");
    assert_eq!(rd.len(), delay + 1);
    assert!(rel < 1e-6, "the engines disagree: {rel:e}");
    assert!(
        (290..316).contains(&peak),
        "the residual peaks at {peak}, not within 10 samples of the burst (300..306)"
    );
    Ok(())
}
