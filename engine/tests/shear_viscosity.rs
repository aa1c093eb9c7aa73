//! The measured viscosity of SPH (docs/physics.md 9.2): a shear wave v_y = A sin(2 pi x),
//! A = 0.01, decays as exp(-nu k^2 t); fitting that decay measures nu. With explicit
//! Navier-Stokes viscosity the fit must return the value set; with constant alpha it measures the
//! artificial viscosity's nu_eff / (alpha cs h), which must scale linearly with alpha and with h.
//!
//! The quintic kernel (eta 1.0): with the cubic spline at eta 1.2 the simple cubic lattice is
//! unstable to exactly the plane sliding a shear wave seeds (the lattice energy has a saddle
//! there; see switches.rs), and the wave gains energy instead of decaying.

mod common;

use reynolds_engine::{initial, EngineConfig, KernelKind, Lattice, PeriodicBox, Simulation};
use std::f64::consts::TAU;

/// Fitted decay rate of the shear mode's amplitude over t in [0, t_end], and the mean h.
fn decay_rate(nx: usize, alpha: f64, beta: f64, nu: f64, t_end: f64) -> (f64, f64) {
    let mut config = EngineConfig {
        kernel: KernelKind::Quintic,
        eta: 1.0,
        ..EngineConfig::default()
    };
    config.viscosity.alpha = alpha;
    config.viscosity.beta = beta;
    config.viscosity.nu = nu;
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, Lattice::Cubic, nx, 1.0, config.eta);
    for a in 0..p.len() {
        p.vy[a] = 0.01 * (TAU * p.x[a]).sin();
    }
    let mut sim = Simulation::new(config, domain, p).unwrap();
    let amplitude = |s: &Simulation| {
        let p = &s.particles;
        let (mut num, mut den) = (0.0, 0.0);
        for a in 0..p.len() {
            let w = (TAU * p.x[a]).sin();
            num += p.m[a] * p.vy[a] * w;
            den += p.m[a] * w * w;
        }
        num / den
    };
    let (mut ts, mut ls) = (vec![0.0], vec![amplitude(&sim).ln()]);
    while sim.time < t_end {
        sim.step().unwrap();
        ts.push(sim.time);
        ls.push(amplitude(&sim).ln());
    }
    (-common::slope(&ts, &ls), sim.diagnostics().h_mean)
}

#[test]
fn explicit_viscosity_is_measured_within_5_percent() {
    let nu = 2e-3;
    let (baseline, _) = decay_rate(16, 0.0, 0.0, 0.0, 2.0);
    let (rate, _) = decay_rate(16, 0.0, 0.0, nu, 2.0);
    let fitted = (rate - baseline) / (TAU * TAU);
    // Measured 2.06e-3 (+3%) on this 16^3 lattice; 5% is the bound.
    assert!(
        (fitted / nu - 1.0).abs() < 0.05,
        "fitted nu {fitted} vs {nu}"
    );
}

#[test]
fn artificial_viscosity_scales_with_alpha_and_h() {
    let k2 = TAU * TAU;
    let (base16, _) = decay_rate(16, 0.0, 0.0, 0.0, 1.5);
    let (base24, _) = decay_rate(24, 0.0, 0.0, 0.0, 1.5);
    let mut coeff = Vec::new();
    for alpha in [0.25, 0.5, 1.0] {
        let (rate, h) = decay_rate(16, alpha, 2.0, 0.0, 1.5);
        coeff.push((alpha, h, (rate - base16) / k2));
    }
    let (rate24, h24) = decay_rate(24, 1.0, 2.0, 0.0, 1.5);
    let nu24 = (rate24 - base24) / k2;
    // Slopes of log nu against log alpha and log h: 1 for a viscosity alpha cs h (1 +- 0.15).
    let slope_alpha = (coeff[2].2 / coeff[0].2).ln() / 4f64.ln();
    let slope_h = (coeff[2].2 / nu24).ln() / (coeff[2].1 / h24).ln();
    let c: Vec<f64> = coeff.iter().map(|&(a, h, nu)| nu / (a * h)).collect();
    let msg = format!(
        "nu/(alpha cs h) = {c:?} at nx 16, {} at nx 24; slopes {slope_alpha}, {slope_h}",
        nu24 / h24
    );
    assert!((slope_alpha - 1.0).abs() < 0.15, "{msg}");
    assert!((slope_h - 1.0).abs() < 0.15, "{msg}");
    // docs/physics.md 3.3 predicts 1/2 (approaching pairs only) x 0.1 x av_factor 1.466 (quintic)
    // = 0.073 for this form; 25% is the derivation's own stated uncertainty. Measured (2-core
    // box, this set-up): 0.0754, 0.0747, 0.0744 for alpha 0.25, 0.5, 1 at nx 16 and 0.0750 at
    // nx 24, slopes 0.99 and 0.98: the approaching-only factor 1/2 holds to 2%.
    assert!((c[2] / 0.0733 - 1.0).abs() < 0.25, "{msg}");
}
