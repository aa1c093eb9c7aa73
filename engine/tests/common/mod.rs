//! Set-ups shared by the engine's physics tests.
#![allow(dead_code)]

use reynolds_engine::{initial, EngineConfig, Lattice, PeriodicBox, Simulation};

/// A unit cube at nx^3 with a random smooth velocity field of rms Mach `mach`.
pub fn random_box(nx: usize, mach: f64, config: EngineConfig, seed: u64) -> Simulation {
    let domain = PeriodicBox::cube(1.0);
    let mut p = initial::uniform_box(&domain, Lattice::Cubic, nx, 1.0, config.eta);
    initial::random_velocity(&mut p, &domain, mach, 1.0, seed, 2);
    p.alpha.fill(config.viscosity.alpha);
    Simulation::new(config, domain, p).expect("set-up must be valid")
}

/// No artificial viscosity at all (alpha = beta = 0): the pure, energy-conserving SPH equations.
pub fn inviscid() -> EngineConfig {
    let mut c = EngineConfig::default();
    c.viscosity.alpha = 0.0;
    c.viscosity.beta = 0.0;
    c
}
