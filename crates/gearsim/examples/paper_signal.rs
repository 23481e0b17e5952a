//! Simulates the paper's steady-load signal (40201 samples) and prints a summary.
use gearsim::{simulate_gear, Crack, GearSimConfig};
use std::time::Instant;

fn main() -> Result<(), gearsim::GearsimError> {
    for crack in [None, Some(Crack::new(0.13)?)] {
        let cfg = GearSimConfig {
            crack,
            ..GearSimConfig::default()
        };
        let t0 = Instant::now();
        let sig = simulate_gear(&cfg)?;
        let el = t0.elapsed();
        let (amin, amax) = sig
            .acc
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let (xmin, xmax) = sig
            .x
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        println!(
            "crack {:?}: {} samples in {:.2} ms; acc in [{amin:.4}, {amax:.4}], x in [{xmin:.4}, {xmax:.4}]; {:?}",
            crack.map(|c| c.severity),
            sig.acc.len(),
            el.as_secs_f64() * 1e3,
            sig.stats
        );
    }
    Ok(())
}
