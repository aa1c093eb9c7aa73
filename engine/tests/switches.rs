//! Viscosity switches (docs/physics.md 4): Morris & Monaghan decays alpha to its floor where the
//! flow does not compress and raises it in shocks; the Balsara limiter switches viscosity off in
//! shear.

mod common;

use reynolds_engine::{initial, EngineConfig, Lattice, PeriodicBox, Simulation, Switch};

fn morris_monaghan() -> EngineConfig {
    let mut c = EngineConfig::default();
    c.viscosity.switch = Switch::MorrisMonaghan;
    c.viscosity.alpha_min = 0.05;
    c
}

#[test]
fn morris_monaghan_decays_alpha_to_its_floor_at_rest() {
    let config = morris_monaghan();
    let domain = PeriodicBox::cube(1.0);
    let p = initial::uniform_box(&domain, Lattice::Cubic, 8, 1.0, config.eta);
    let mut sim = Simulation::new(config, domain, p).unwrap();
    let h = sim.particles.h[0];
    let rate = 0.1 / h; // 1 / tau = sigma cs / h
    let mut expected = 1.0;
    while sim.time < 2.0 / rate {
        let dt = sim.dt;
        sim.step().unwrap();
        expected = (expected + dt * 0.05 * rate) / (1.0 + dt * rate);
        // At rest div v is zero up to the lattice's round-off forces (~1e-16), so every
        // particle follows the implicit recursion to round-off.
        for &a in &sim.particles.alpha {
            assert!((a - expected).abs() < 1e-12, "alpha {a} vs {expected}");
        }
    }
    // And the recursion follows the exponential: implicit Euler with dt/tau = 0.036 is off
    // by about t dt / (2 tau^2) relative in the decaying part, 3.6% after two e-folds.
    let continuous = 0.05 + 0.95 * (-sim.time * rate).exp();
    assert!((expected - 0.05) / (continuous - 0.05) - 1.0 < 0.05);
    assert!((expected - 0.05) / (continuous - 0.05) - 1.0 > 0.0);
}

#[test]
fn morris_monaghan_switches_on_at_the_shock_only() {
    let mut config = morris_monaghan();
    config.viscosity.alpha = 0.05;
    let (rho_l, rho_r) = (1.0, 0.5);
    let mut sim = common::shock_tube(64, rho_l, rho_r, config);
    while sim.time < 0.2 {
        sim.step().unwrap();
    }
    let (_, _, s) = common::star_state(rho_l, rho_r, 1.0);
    let shock = 1.0 + s * sim.time;
    let p = &sim.particles;
    let (mut at_shock, mut far) = (0.0f64, 0.0f64);
    for a in 0..p.len() {
        let x = p.x[a];
        if (x - shock).abs() < 3.0 * p.h[a] {
            at_shock = at_shock.max(p.alpha[a]);
        }
        // Undisturbed gas ahead of the shock and behind the rarefaction head.
        if (x - 1.5).abs() < 0.05 || (x - 0.5).abs() < 0.05 {
            far = far.max(p.alpha[a]);
        }
    }
    // The source max(-div v, 0) ~ (v_m/3h) at the shock drives alpha to tens of percent within a
    // few steps. Untouched gas keeps the floor but for the round-off noise of the (unstable)
    // lattice, |div v| ~ 1e-6 by t = 0.2, which lifts alpha by ~10 h |div v| / cs: 1e-4 bounds it.
    assert!(at_shock > 0.3, "alpha at the shock {at_shock}");
    assert!(far < 0.05 + 1e-4, "alpha in undisturbed gas {far}");
}

#[test]
fn switch_runs_are_thread_count_independent_and_resume_bitwise() {
    let mut cd = morris_monaghan();
    cd.viscosity.switch = Switch::CullenDehnen;
    cd.viscosity.alpha_min = 0.0;
    cd.viscosity.alpha = 0.0;
    for config in [morris_monaghan(), cd] {
        let run = |threads: usize, steps: usize| -> Vec<u8> {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut sim = common::random_box(10, 0.5, config, 13);
                for _ in 0..steps {
                    sim.step().unwrap();
                }
                sim.checkpoint()
            })
        };
        let full = run(2, 40);
        assert!(
            run(1, 40) == full,
            "{:?}: threads differ",
            config.viscosity.switch
        );
        let mut sim = common::random_box(10, 0.5, config, 13);
        for _ in 0..20 {
            sim.step().unwrap();
        }
        let mut resumed = Simulation::resume(config, &sim.checkpoint()).unwrap();
        for _ in 0..20 {
            resumed.step().unwrap();
        }
        assert!(
            resumed.checkpoint() == full,
            "{:?}: resume differs",
            config.viscosity.switch
        );
    }
}

/// Kinetic energy lost by a shear wave v_y = A sin(2 pi x) over t = 1 with constant alpha 1.
/// The quintic kernel: with the cubic at eta 1.2 the simple cubic lattice is unstable to exactly
/// the plane sliding a shear wave seeds (its energy has a saddle there), and the wave gains
/// energy from the lattice instead of losing it to viscosity.
fn shear_energy_loss(balsara: bool) -> f64 {
    let mut config = EngineConfig {
        kernel: reynolds_engine::KernelKind::Quintic,
        eta: 1.0,
        ..EngineConfig::default()
    };
    config.viscosity.balsara = balsara;
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, Lattice::Cubic, 16, 1.0, config.eta);
    for a in 0..p.len() {
        p.vy[a] = 0.01 * (std::f64::consts::TAU * p.x[a]).sin();
    }
    let mut sim = Simulation::new(config, domain, p).unwrap();
    let e0 = sim.diagnostics().kinetic_energy;
    while sim.time < 1.0 {
        sim.step().unwrap();
    }
    1.0 - sim.diagnostics().kinetic_energy / e0
}

#[test]
fn balsara_limiter_switches_viscosity_off_in_shear() {
    let plain = shear_energy_loss(false);
    let limited = shear_energy_loss(true);
    // Without the limiter the wave loses 1 - exp(-2 nu k^2 t) of its energy with nu ~ 0.07-0.09
    // alpha cs h for the quintic (measured 36%). The limiter removes most of it (measured: a
    // quarter is left): where the curl passes through zero, at the crests of v_y, it cannot tell
    // shear from the lattice's compressive noise, so it cannot remove all of it.
    assert!(plain > 0.2, "unlimited loss {plain}");
    assert!(limited < 0.35 * plain, "limited loss {limited} vs {plain}");
}
