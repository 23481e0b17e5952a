//! The gear model against closed forms and its structural properties.
use gearsim::{simulate_gear, Backlash, Crack, GearParams, GearSimConfig, Tolerances};
use std::f64::consts::PI;

/// Output step that puts exactly 840 samples in a mesh period (4π), so that
/// periodicity can be checked sample against sample.
const DT_840: f64 = 4.0 * PI / 840.0;

fn max_abs(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
fn linear_contact_steady_state_matches_analytic_te_response() {
    // Always in contact and constant stiffness: x'' + 2z x' + (x - 1) = F_m + Σ F_j (jΩ)² cos(jΩt).
    let params = GearParams {
        backlash: Backlash::AlwaysContact,
        stiffness_harmonics: [0.0; 3],
        ..GearParams::default()
    };
    let cfg = GearSimConfig {
        params: params.clone(),
        samples: 4001,
        tolerances: Tolerances::uniform(1e-11),
        ..GearSimConfig::default()
    };
    let sig = simulate_gear(&cfg).unwrap();
    let z = params.damping;
    let mut max_err_x = 0.0f64;
    let mut max_err_a = 0.0f64;
    for i in 0..sig.t.len() {
        let t = sig.t[i];
        let mut x = 1.0 + params.mean_force;
        let mut a = 0.0;
        for j in 0..3 {
            let w = (j + 1) as f64 * params.mesh_frequency;
            let f = params.te_harmonics[j] * w * w;
            let den = ((1.0 - w * w).powi(2) + (2.0 * z * w).powi(2)).sqrt();
            let phi = (2.0 * z * w).atan2(1.0 - w * w);
            x += f / den * (w * t - phi).cos();
            a -= w * w * f / den * (w * t - phi).cos();
        }
        max_err_x = max_err_x.max((sig.x[i] - x).abs());
        max_err_a = max_err_a.max((sig.acc[i] - a).abs());
    }
    // Transient left after the 402-unit warm-up: e^{-0.05·402}·0.1 ≈ 2e-10;
    // integrator global error at tol 1e-11: below 1e-9.
    assert!(max_err_x < 2e-9, "x error {max_err_x:e}");
    assert!(max_err_a < 2e-9, "acc error {max_err_a:e}");
}

#[test]
fn steady_healthy_signal_is_mesh_periodic() {
    let cfg = GearSimConfig {
        dt: DT_840,
        samples: 840 * 6 + 1,
        tolerances: Tolerances::uniform(1e-10),
        ..GearSimConfig::default()
    };
    let sig = simulate_gear(&cfg).unwrap();
    let amp = max_abs(sig.acc.iter().copied());
    let dev = max_abs((0..sig.acc.len() - 840).map(|i| sig.acc[i + 840] - sig.acc[i]));
    eprintln!("mesh periodicity: max |acc(t+T)-acc(t)| = {dev:e}, amplitude {amp}");
    // The backlash is engaged (contact is lost part of each mesh period).
    assert!(sig.x.iter().any(|&x| x < 1.0));
    assert!(dev < 1e-7 * amp.max(1.0), "deviation {dev:e}");
}

#[test]
fn crack_difference_is_confined_to_windows_and_ring_down() {
    let rev_samples = 840 * 16; // one revolution on the DT_840 grid
    let base = GearSimConfig {
        dt: DT_840,
        samples: 3 * rev_samples + 1,
        tolerances: Tolerances::uniform(1e-10),
        ..GearSimConfig::default()
    };
    let healthy = simulate_gear(&base).unwrap();
    let cracked = simulate_gear(&GearSimConfig {
        crack: Some(Crack::new(0.13).unwrap()),
        ..base.clone()
    })
    .unwrap();
    let d: Vec<f64> = cracked
        .acc
        .iter()
        .zip(&healthy.acc)
        .map(|(c, h)| c - h)
        .collect();
    let z = base.params.damping;
    for r in 0..3 {
        let lo = r * rev_samples;
        let hi = lo + rev_samples;
        let angle = |i: usize| cracked.angle_deg[i] - 360.0 * r as f64;
        let (i_max, d_max) = (lo..hi).fold((lo, 0.0f64), |(bi, bm), i| {
            if d[i].abs() > bm {
                (i, d[i].abs())
            } else {
                (bi, bm)
            }
        });
        eprintln!(
            "revolution {r}: max |diff| {d_max:e} at {:.2} deg",
            angle(i_max)
        );
        // The largest difference sits in the window or the first cycles after it.
        assert!(
            angle(i_max) >= 67.0 && angle(i_max) < 95.0,
            "peak at {}",
            angle(i_max)
        );
        // Before the window only the ring-down of the previous hit remains
        // (293° ≈ 164 units earlier): e^{-z·164} ≈ 3e-4 of the hit.
        let before = max_abs((lo..hi).filter(|&i| angle(i) < 67.0).map(|i| d[i]));
        // After the window the difference decays at the damping rate: 100 units
        // after the window end it is below 3 e^{-100 z} of the peak (the factor 3
        // allows for the periodic stiffness modulating the free response).
        let t_off = (r as f64 + 72.0 / 360.0) * base.params.revolution_period();
        let late = max_abs(
            (lo..hi)
                .filter(|&i| cracked.t[i] > t_off + 100.0)
                .map(|i| d[i]),
        );
        eprintln!("  before window {before:e}, 100 units after {late:e}");
        assert!(
            before < 3.0 * (-z * 150.0f64).exp() * d_max,
            "before {before:e}"
        );
        assert!(late < 3.0 * (-z * 100.0f64).exp() * d_max, "late {late:e}");
    }
    // The difference is periodic with the revolution (stationary damage signature).
    let per = max_abs((0..2 * rev_samples).map(|i| d[i + rev_samples] - d[i]));
    let dmax = max_abs(d.iter().copied());
    eprintln!("revolution periodicity of the difference: {per:e} (peak {dmax:e})");
    assert!(per < 1e-6 * dmax.max(1e-3));
}

#[test]
fn halving_the_tolerances_changes_little() {
    let run = |tol: f64| {
        simulate_gear(&GearSimConfig {
            crack: Some(Crack::new(0.13).unwrap()),
            tolerances: Tolerances::uniform(tol),
            ..GearSimConfig::default()
        })
        .unwrap()
    };
    let a = run(1e-9);
    let b = run(5e-10);
    let dev = max_abs(a.acc.iter().zip(&b.acc).map(|(x, y)| x - y));
    let amp = max_abs(a.acc.iter().copied());
    eprintln!("halving tol 1e-9: max |Δacc| = {dev:e} (amplitude {amp})");
    // Stated bound: 1e-7 absolute, i.e. below 1e-6 of the signal amplitude (0.19).
    assert!(dev < 1e-7, "{dev:e}");
}

#[test]
fn same_config_same_output_bit_for_bit() {
    let cfg = GearSimConfig {
        crack: Some(Crack::new(0.16).unwrap()),
        samples: 5000,
        ..GearSimConfig::default()
    };
    let a = simulate_gear(&cfg).unwrap();
    let b = simulate_gear(&cfg).unwrap();
    assert!(a
        .acc
        .iter()
        .zip(&b.acc)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn output_grid_and_columns() {
    let sig = simulate_gear(&GearSimConfig::default()).unwrap();
    assert_eq!(sig.t.len(), 40201);
    assert_eq!(sig.t[0], 0.0);
    // 40200 · 0.015 = 603 (not 600): 40201 samples span 2.999 revolutions.
    assert!((sig.t[40200] - 603.0).abs() < 1e-9);
    assert_eq!(sig.angle_deg[0], 0.0);
    // ≈ 3 revolutions (1079.7°).
    assert!((sig.angle_deg[40200] - 1079.66).abs() < 0.01);
    // Acceleration equals the equation of motion at the sampled state.
    let m = gearsim::GearModel::new(GearParams::default(), None, None).unwrap();
    for i in [0, 1234, 40200] {
        let a = m.acceleration_at(sig.t[i], sig.x[i], sig.v[i]);
        assert!((a - sig.acc[i]).abs() < 1e-12);
    }
}

#[test]
fn bad_configs_are_errors() {
    let e = simulate_gear(&GearSimConfig {
        samples: 1,
        ..GearSimConfig::default()
    });
    assert!(e.is_err());
    let e = simulate_gear(&GearSimConfig {
        tolerances: Tolerances::uniform(0.0),
        ..GearSimConfig::default()
    })
    .unwrap_err();
    assert!(e.to_string().contains("tolerance"));
}
