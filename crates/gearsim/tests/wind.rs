//! Turbulence spectrum and σ, turbine operating curve, the wind → F_var chain.
use gearsim::turbine::{run_turbine, steady_state};
use gearsim::turbulence::{generate_wind, Kaimal, TurbulenceClass, TurbulenceConfig};
use gearsim::{preset, Load, Scenario, WindLoad};
use realfft::RealFftPlanner;

#[test]
fn turbulence_sigma_matches_iec_within_sampling_error() {
    // Long records (2^16 samples at 0.1 s = 6554 s) so that the discrete
    // spectrum holds > 96 % of σ² (the rest lies below 1/6554 Hz and above 5 Hz).
    let n = 1 << 16;
    let dt = 0.1;
    for (v, class) in [
        (5.0, TurbulenceClass::A),
        (13.0, TurbulenceClass::B),
        (20.0, TurbulenceClass::C),
    ] {
        let k = Kaimal::new(v, class).unwrap();
        let df = 1.0 / (n as f64 * dt);
        // Expected sample variance and its standard error for Gaussian coefficients:
        // E = Σ S_k Δf, Var = Σ (S_k Δf)² (each mode contributes (a²+b²)/2).
        let (mut e, mut var) = (0.0, 0.0);
        for j in 1..=n / 2 {
            let s = k.density(j as f64 * df) * df;
            e += s;
            var += s * s;
        }
        let se = var.sqrt();
        assert!(
            e / k.sigma().powi(2) > 0.95,
            "captured {}",
            e / k.sigma().powi(2)
        );
        for seed in 0..4 {
            let u = generate_wind(&TurbulenceConfig {
                spectrum: k,
                dt,
                samples: n,
                seed,
            })
            .unwrap();
            let mean = u.iter().sum::<f64>() / n as f64;
            let s2 = u.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
            eprintln!(
                "V={v} class {class:?} seed {seed}: std {:.4} vs IEC σ {:.4} (expected {:.4} ± {:.4})",
                s2.sqrt(),
                k.sigma(),
                e.sqrt(),
                se / (2.0 * e.sqrt())
            );
            // 4 standard errors of the sample variance.
            assert!((s2 - e).abs() < 4.0 * se, "variance {s2} vs {e} ± {se}");
            // And hence the IEC σ itself within the captured fraction and sampling error.
            assert!((s2.sqrt() / k.sigma() - 1.0).abs() < 0.03 + 4.0 * se / e);
        }
    }
}

#[test]
fn turbulence_spectrum_matches_kaimal() {
    let n = 1 << 16;
    let dt = 0.05;
    let k = Kaimal::new(13.0, TurbulenceClass::A).unwrap();
    let df = 1.0 / (n as f64 * dt);
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(n);
    // Periodogram averaged over 4 seeds and log-spaced bands.
    let nbins = n / 2;
    let mut p = vec![0.0; nbins + 1];
    let seeds: u64 = 4;
    for seed in 0..seeds {
        let mut u = generate_wind(&TurbulenceConfig {
            spectrum: k,
            dt,
            samples: n,
            seed,
        })
        .unwrap();
        let mean = u.iter().sum::<f64>() / n as f64;
        u.iter_mut().for_each(|x| *x -= mean);
        let mut spec = fft.make_output_vec();
        fft.process(&mut u, &mut spec).unwrap();
        for j in 1..=nbins {
            // One-sided PSD estimate: 2 |X_j|² dt / n (Nyquist not doubled).
            let f = if j == nbins { 1.0 } else { 2.0 };
            p[j] += f * spec[j].norm_sqr() * dt / n as f64 / seeds as f64;
        }
    }
    let mut lo = 1usize;
    let mut checked = 0;
    while lo < nbins {
        let hi = ((lo as f64 * 1.25).ceil() as usize).max(lo + 1).min(nbins);
        let m = (hi - lo) * seeds as usize;
        let est: f64 = p[lo..hi].iter().sum::<f64>() / (hi - lo) as f64;
        let model: f64 = (lo..hi).map(|j| k.density(j as f64 * df)).sum::<f64>() / (hi - lo) as f64;
        if m >= 64 {
            // Each periodogram bin is S·χ²₂/2 (relative sd 1): 5 standard errors.
            let tol = 5.0 / (m as f64).sqrt();
            assert!(
                (est / model - 1.0).abs() < tol,
                "band {lo}..{hi}: {est} vs {model}"
            );
            checked += 1;
        }
        lo = hi;
    }
    assert!(checked > 20, "only {checked} bands");
}

#[test]
fn turbine_mean_torque_matches_nrel_operating_curve() {
    // Reference: NREL 5-MW generator power 403.9 kW at 5 m/s and 5000 kW at
    // 13 m/s (NREL turbine-models, NREL_5MW_126_RWT.csv; Jonkman et al. 2009),
    // generator efficiency 94.4 %: HSS torque 5.61 kN m and 43.09 kN m.
    let reference = [(5.0, 5611.0, 403.9e3), (13.0, 43_093.55, 5000.0e3)];
    for (v, t_ref, p_ref) in reference {
        let op = steady_state(v).unwrap();
        eprintln!(
            "{v} m/s: T_hss {:.1} N m (ref {t_ref}), rotor {:.3} rpm, pitch {:.2} deg, P_el {:.1} kW (ref {:.1})",
            op.hss_torque,
            op.rotor_rpm(),
            op.pitch.to_degrees(),
            op.electrical_power() / 1e3,
            p_ref / 1e3
        );
        assert!((op.hss_torque / t_ref - 1.0).abs() < 0.05);
        assert!((op.electrical_power() / p_ref - 1.0).abs() < 0.05);
        // The dynamic model at constant wind settles on the same mean torque.
        let r = run_turbine(&vec![v; 4000], 0.05, v).unwrap();
        let tail = &r.hss_torque[2000..];
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        assert!((mean / t_ref - 1.0).abs() < 0.05, "{mean}");
    }
    // Under turbulence the 10-min mean torque stays near the curve (reported, loose check:
    // the torque is convex in the wind speed, so turbulence raises the mean below rated).
    for v in [5.0, 13.0] {
        let (_, tq) = WindLoad::new(v).torque(40201).unwrap();
        let mean = tq.values.iter().sum::<f64>() / tq.values.len() as f64;
        let sd = (tq.values.iter().map(|t| (t - mean).powi(2)).sum::<f64>()
            / tq.values.len() as f64)
            .sqrt();
        eprintln!(
            "{v} m/s turbulent (class A, seed 0, 603 s): mean T_hss {mean:.0} N m, std {sd:.0} N m"
        );
        let op = steady_state(v).unwrap();
        assert!((mean / op.hss_torque - 1.0).abs() < 0.5);
    }
}

#[test]
fn wind_scenarios_are_deterministic_and_scaled() {
    let s = Scenario {
        samples: 6001,
        ..preset("wind13-cracked").unwrap()
    };
    let a = s.run().unwrap();
    let b = s.run().unwrap();
    assert!(a
        .signal
        .acc
        .iter()
        .zip(&b.signal.acc)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    let f = a.force.as_ref().unwrap();
    let t = a.torque.as_ref().unwrap();
    let mean = t.values[..6001].iter().sum::<f64>() / 6001.0;
    // F_var = (T − mean T)/(N r₁)/(K̄_m b_g) = (T − mean)/19 000.
    for i in [0, 100, 6000] {
        assert!((f.values[i] - (t.values[i] - mean) / 19_000.0).abs() < 1e-12);
    }
    // A different seed gives a different signal.
    let mut s2 = s.clone();
    if let Load::Wind(w) = &mut s2.load {
        w.seed = 1;
    }
    let c = s2.run().unwrap();
    assert!(a.signal.acc.iter().zip(&c.signal.acc).any(|(x, y)| x != y));
}

#[test]
fn any_mean_speed_in_the_operating_range_works() {
    for v in [3.5, 8.0, 11.4, 17.0, 24.0] {
        let (wind, tq) = WindLoad::new(v).torque(2000).unwrap();
        assert_eq!(tq.values.len(), 2000);
        assert_eq!(wind.len(), 2000);
        assert!(tq.values.iter().all(|t| t.is_finite()));
    }
    let e = WindLoad::new(40.0).torque(100).unwrap_err().to_string();
    assert!(e.contains("outside the operating range"), "{e}");
}
