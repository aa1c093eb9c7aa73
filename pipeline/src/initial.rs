//! A point's initial conditions: a lattice in the periodic unit cube, at rest or with a seeded
//! random velocity field, every EOS starting at the sound speed [`sound_speed`] says.

use reynolds_engine::{initial, Eos, Lattice, Particles, PeriodicBox};
use serde::Serialize;

/// Parameters of initial conditions (all of them enter the key).
#[derive(Debug, Clone, Serialize)]
pub struct InitialParams {
    /// Particles per side.
    pub nx: usize,
    /// Lattice.
    pub lattice: Lattice,
    /// Velocity-field seed.
    pub seed: u64,
    /// rms Mach number of the velocity field.
    pub mach: f64,
    /// Equation of state (sets the sound speed and the internal energy).
    pub eos: Eos,
    /// Initial h = eta (m / rho)^(1/3).
    pub eta: f64,
    /// Largest mode of the velocity field (units of 2 pi / L).
    pub kmax: u32,
    /// Side of the periodic cube.
    #[serde(rename = "box")]
    pub side: f64,
}

/// The sound speed the initial conditions start at: the isothermal one, else 1 (an adiabatic
/// gas gets u with gamma (gamma - 1) u = 1). Mach numbers of a study are in its units.
pub fn sound_speed(eos: &Eos) -> f64 {
    match *eos {
        Eos::Isothermal { cs } => cs,
        Eos::Adiabatic { .. } => 1.0,
    }
}

/// The particles of `p`.
pub fn particles(p: &InitialParams) -> Particles {
    let domain = PeriodicBox::cube(p.side);
    let mut parts = initial::uniform_box(&domain, p.lattice, p.nx, 1.0, p.eta);
    if let Eos::Adiabatic { gamma } = p.eos {
        // cs = 1: gamma (gamma - 1) u = 1.
        parts.u.fill(1.0 / (gamma * (gamma - 1.0)));
    }
    let cs = sound_speed(&p.eos);
    // At rest (velocities exactly +0) or a random field of that rms Mach number.
    if p.mach > 0.0 {
        initial::random_velocity(&mut parts, &domain, p.mach, cs, p.seed, p.kmax as i32);
    }
    parts
}
