//! The gear model at a prescribed varying speed (`gearsim::speed`): the
//! chain-rule transmission-error force, the crack window in gear angle, the
//! angle column, and the constant profile reproducing the paper's model;
//! for the sinusoidal drift and the seeded turbulent speed.
use gearsim::{
    simulate_gear, simulate_gear_with_speed, Crack, GearModel, GearParams, GearSimConfig,
    SpeedProfile,
};

fn drift() -> SpeedProfile {
    SpeedProfile::Drift {
        amplitude: 0.2,
        period: 1.5 * GearParams::default().revolution_period(),
    }
}

/// `turbulent:0.2:5:0.5` over 3000 model time units (about 15 revolutions).
fn turbulent() -> SpeedProfile {
    SpeedProfile::parse(
        "turbulent:0.2:5:0.5",
        3000.0,
        GearParams::default().revolution_period(),
    )
    .unwrap()
}

#[test]
fn te_force_is_the_second_derivative_of_the_phase_driven_error() {
    for sp in [drift(), turbulent()] {
        te_force_check(sp);
    }
}

fn te_force_check(sp: SpeedProfile) {
    // at x = 1, v = 0 the acceleration is F_m + F_te(t) (no contact force)
    let p = GearParams::default();
    let m = GearModel::new(p.clone(), None, None)
        .unwrap()
        .with_speed(sp.clone())
        .unwrap();
    let e = |t: f64| -> f64 {
        let phi = p.mesh_frequency * sp.phase(t);
        (0..3)
            .map(|j| p.te_harmonics[j] * ((j + 1) as f64 * phi).cos())
            .sum()
    };
    let h = 1e-3;
    for k in 0..50 {
        let t = 7.3 * k as f64;
        let fte = m.acceleration_at(t, 1.0, 0.0) - p.mean_force;
        let minus_edd = -(e(t + h) - 2.0 * e(t) + e(t - h)) / (h * h);
        assert!(
            (fte - minus_edd).abs() < 1e-7,
            "t = {t}: {fte} vs {minus_edd}"
        );
    }
}

#[test]
fn crack_follows_the_gear_angle() {
    for sp in [drift(), turbulent()] {
        crack_check(sp);
    }
}

fn crack_check(sp: SpeedProfile) {
    let p = GearParams::default();
    let rev = p.revolution_period();
    let m = GearModel::new(p, Some(Crack::new(0.13).unwrap()), None)
        .unwrap()
        .with_speed(sp.clone())
        .unwrap();
    let mut hits = 0;
    for k in 0..60_000 {
        let t = k as f64 * 0.01;
        let a = 360.0 * sp.phase(t) / rev;
        let inside = (67.0..72.0).contains(&(a - 360.0 * (a / 360.0).floor()));
        assert_eq!(m.crack_active(t), inside, "t = {t}, angle {a}");
        hits += usize::from(inside);
    }
    assert!(hits > 0);
}

#[test]
fn constant_profile_is_the_paper_model_and_angle_follows_the_phase() {
    let cfg = GearSimConfig {
        crack: Some(Crack::new(0.13).unwrap()),
        samples: 3000,
        ..GearSimConfig::default()
    };
    let a = simulate_gear(&cfg).unwrap();
    let b = simulate_gear_with_speed(&cfg, SpeedProfile::Constant).unwrap();
    assert_eq!(a, b);
    for sp in [drift(), turbulent()] {
        let c = simulate_gear_with_speed(&cfg, sp.clone()).unwrap();
        let rev = cfg.params.revolution_period();
        for (t, ang) in c.t.iter().zip(&c.angle_deg) {
            assert!((ang - 360.0 * sp.phase(*t) / rev).abs() < 1e-9);
        }
        assert!(c.angle_deg.windows(2).all(|w| w[1] > w[0]));
        assert_ne!(a.acc, c.acc);
        assert!(c.acc.iter().all(|v| v.is_finite()));
    }
}
