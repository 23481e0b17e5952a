//! Time of the paper's 40201-sample simulation (release): steady load healthy
//! and cracked, and the 13 m/s wind case split into the wind/turbine chain
//! and the gear integration.
use criterion::{criterion_group, criterion_main, Criterion};
use gearsim::{preset, simulate_gear};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("paper_40201");
    g.sample_size(20);
    for name in [
        "steady-healthy",
        "steady-cracked",
        "wind13-cracked",
        "wind5-cracked",
    ] {
        let scn = preset(name).unwrap();
        let (cfg, _) = scn.build().unwrap();
        g.bench_function(format!("{name}/gear"), |b| {
            b.iter(|| black_box(simulate_gear(black_box(&cfg)).unwrap()))
        });
        g.bench_function(format!("{name}/total"), |b| {
            b.iter(|| black_box(scn.run().unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
