//! Simulate a short cracked and a short healthy signal and run the detection
//! pipeline and the damage index through the library API.
//!
//! The simulator's steady-load scenarios (`steady-cracked`, `steady-healthy`)
//! are cut to 6000 samples (0 … 161° of the damaged gear, one crack hit at
//! 67°); the mrDMD residual pipeline (paper Algorithm 2: delay 4800,
//! `L = 7`, the `hankel` engine) gives `|H(r_0)|`, and the damage index
//! (docs/detection.md) must be larger for the cracked gear and locate the
//! crack within 10° of 67°.
//!
//! Run with `cargo run --release --example detect_crack -p gearscope`.

use gearscope::detection::mrdmd_index::{mrdmd_indicator, IndexOptions};
use gearscope::detection::GearContext;
use gearscope::pipeline::{self, DetectOptions};

/// The damage index and located angle of the first 6000 samples of a preset.
fn index_of(preset: &str) -> anyhow::Result<(f64, Option<f64>)> {
    let mut scenario = gearsim::preset(preset)?;
    scenario.samples = 6000;
    let out = scenario.run()?;
    let options = DetectOptions {
        delay: Some(4800),
        max_level: 7,
        dt: gearsim::model::OUTPUT_STEP,
        ..Default::default()
    };
    let engine = gearscope::engines::by_name("hankel").expect("the hankel engine is registered");
    let det = pipeline::detect(&out.signal.acc, &options, engine.as_ref())?;
    let angle = out.signal.angle_deg[..det.residual.len()].to_vec();
    let ctx = GearContext::simulator(1, Some(angle));
    let analysis = mrdmd_indicator(&det.amplitude, &ctx, &IndexOptions::default())?;
    let ind = analysis.indicator;
    println!(
        "{preset}: r_0 of {} samples, damage index {:.1}, {} events, located at {}",
        det.residual.len(),
        ind.damage_index,
        ind.events.len(),
        ind.location_deg
            .map_or("nowhere".to_string(), |a| format!("{a:.1}°"))
    );
    Ok((ind.damage_index, ind.location_deg))
}

fn main() -> anyhow::Result<()> {
    let (cracked, location) = index_of("steady-cracked")?;
    let (healthy, _) = index_of("steady-healthy")?;
    println!("cracked / healthy damage index: {:.2}", cracked / healthy);
    assert!(
        cracked > healthy,
        "the cracked index {cracked} must exceed the healthy {healthy}"
    );
    let loc = location.expect("the cracked gear's fault is located");
    assert!(
        (loc - 67.0).abs() <= 10.0,
        "located at {loc}°, the crack is at 67°"
    );
    Ok(())
}
