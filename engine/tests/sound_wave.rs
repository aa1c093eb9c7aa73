//! A linear isothermal sound wave must travel at cs (docs/physics.md 9.3): SPH's dispersion
//! error is O((kh)^2) and kh = 0.12 at 64 particles per wavelength.
//!
//! Measured finding: on a simple cubic lattice the cubic spline at eta = 1.2 carries the wave 2.3%
//! fast at 32 and at 64 particles per wavelength alike, so that error is a lattice (E0) effect, not
//! dispersion; the quintic at eta = 1.0, whose lattice sums are near-exact, meets 0.5%. The simple
//! cubic lattice is also an unstable equilibrium for these kernels (round-off grows at ~0.5 cs/h),
//! so the speed is measured over the first period, before that noise reaches the wave's amplitude.

mod common;

use reynolds_engine::{initial, EngineConfig, KernelKind, Lattice, PeriodicBox, Simulation};
use std::f64::consts::TAU;

/// Phase speed of a travelling wave of amplitude 1e-4 in a 1 x 1/8 x 1/8 box with 64 particles
/// per wavelength, from the rotation rate of the wave's complex Fourier amplitude over one period.
fn phase_speed(kernel: KernelKind, alpha: f64) -> f64 {
    let mut config = EngineConfig {
        kernel,
        eta: kernel.default_eta(),
        ..EngineConfig::default()
    };
    config.viscosity.alpha = alpha;
    let domain = PeriodicBox {
        size: [1.0, 0.125, 0.125],
    };
    let mut p = initial::uniform_box(&domain, Lattice::Cubic, 64, 1.0, config.eta);
    let (amp, k) = (1e-4, TAU);
    for a in 0..p.len() {
        let x0 = p.x[a];
        // Displacement xi = (A/k) cos(k x0) gives delta rho / rho = A sin(k x0); v = cs delta rho / rho.
        p.x[a] = x0 + amp / k * (k * x0).cos();
        p.vx[a] = amp * (k * x0).sin();
    }
    p.alpha.fill(alpha);
    let mut sim = Simulation::new(config, domain, p).unwrap();
    let phase = |sim: &Simulation| {
        let p = &sim.particles;
        let (mut re, mut im) = (0.0, 0.0);
        for a in 0..p.len() {
            let (s, c) = (k * p.x[a]).sin_cos();
            re += p.m[a] * p.vx[a] * c;
            im -= p.m[a] * p.vx[a] * s;
        }
        im.atan2(re)
    };
    let (mut ts, mut phis) = (vec![0.0], vec![phase(&sim)]);
    while sim.time < 1.0 {
        sim.step().unwrap();
        let mut phi = phase(&sim);
        let last = *phis.last().unwrap();
        while phi > last + 0.5 * TAU {
            phi -= TAU;
        }
        while phi < last - 0.5 * TAU {
            phi += TAU;
        }
        ts.push(sim.time);
        phis.push(phi);
    }
    // v ~ sin(k(x - c t)) has amplitude phase -k c t: fit the slope by least squares.
    -common::slope(&ts, &phis) / k
}

#[test]
fn sound_wave_travels_at_cs_with_the_quintic_kernel() {
    let c = phase_speed(KernelKind::Quintic, 0.0);
    assert!((c - 1.0).abs() < 5e-3, "phase speed {c}");
}

#[test]
fn sound_wave_speed_with_the_cubic_kernel_and_constant_alpha() {
    // The lattice effect described above, 2.3% here; 3% keeps the test able to catch a
    // regression (a wrong pressure term shifts c by tens of percent), and the viscous damping
    // (Gamma ~ 0.07 << omega = 6.3) moves the frequency only by (Gamma/omega)^2 / 2 ~ 6e-5.
    let inviscid = phase_speed(KernelKind::Cubic, 0.0);
    let viscous = phase_speed(KernelKind::Cubic, 1.0);
    assert!((inviscid - 1.0).abs() < 0.03, "phase speed {inviscid}");
    assert!(
        (viscous - inviscid).abs() < 2e-3,
        "viscosity shifted c: {viscous} vs {inviscid}"
    );
}
