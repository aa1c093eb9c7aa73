//! A point's initial conditions: a lattice or a glass in the periodic unit cube, at rest, with a
//! seeded random velocity field, a shear or sound wave or a Sod tube, every EOS starting at the sound speed
//! [`sound_speed`] says.

use reynolds_engine::glass::{glass, GlassParams};
use reynolds_engine::{initial, EngineError, Eos, KernelKind, Particles, PeriodicBox};
use serde::{Deserialize, Serialize};

use crate::{shear_wave, sod_tube, sound_wave};

/// Initial particle arrangement: the engine's lattices, or a glass (no lattice planes: the
/// cubic kernel's simple cubic lattice is unstable to the plane sliding a shear wave seeds,
/// docs/physics.md 1). The lattices serialise as the engine's [`initial::Lattice`] does, so
/// their keys are those from before the glass.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Lattice {
    /// Simple cubic, nx^3 particles (default; the paper's set-up).
    #[default]
    Cubic,
    /// Face-centred cubic, the nearest 4 nc^3 to nx^3.
    ClosePacked,
    /// nx^3 particles, one in each cell of an nx^3 grid, relaxed under SPH pressure forces with
    /// the run's kernel and eta (`reynolds_engine::glass`), the point's seed placing them.
    Glass,
}

/// The glass relaxation a glass's key names: 2, relaxed to force balance (the engine's quiet
/// default). The first glasses stopped at their density floor and named none; their entries
/// are no longer asked for.
pub const GLASS_RELAXATION: u32 = 2;

/// Parameters of initial conditions (all of them enter the key).
#[derive(Debug, Clone, Serialize)]
pub struct InitialParams {
    /// Particles per side.
    pub nx: usize,
    /// Lattice.
    pub lattice: Lattice,
    /// Seed of the velocity field and of the glass.
    pub seed: u64,
    /// rms Mach number of the random velocity field (0 with a shear wave).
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
    /// Glass only: the kernel it is relaxed with. Absent for a lattice, as before the glass, so
    /// lattices' keys are unchanged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kernel: Option<KernelKind>,
    /// Glass only: how it was relaxed, [`GLASS_RELAXATION`]. Absent for a lattice.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relaxation: Option<u32>,
    /// The amplitude A of a shear wave v_y = A cs sin(2 pi x / L) instead of the random field
    /// ([`shear_wave`]). Absent for the random field, so its keys are unchanged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shear_wave: Option<f64>,
    /// The amplitude A of a sound wave delta rho / rho = A sin(2 pi x / L) instead of the random
    /// field ([`sound_wave`]). Absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sound_wave: Option<f64>,
    /// The density ratio of a Sod tube at rest instead of the random field ([`sod_tube`]).
    /// Absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sod_tube: Option<f64>,
}

/// The sound speed the initial conditions start at: the isothermal one, else 1 (an adiabatic
/// gas gets u with gamma (gamma - 1) u = 1). Mach numbers of a study are in its units.
pub fn sound_speed(eos: &Eos) -> f64 {
    match *eos {
        Eos::Isothermal { cs } => cs,
        Eos::Adiabatic { .. } => 1.0,
    }
}

/// The particles of `p` (a glass's relaxation can fail as any run can).
pub fn particles(p: &InitialParams) -> Result<Particles, EngineError> {
    let domain = PeriodicBox::cube(p.side);
    let mut parts = match (p.lattice, p.kernel) {
        (Lattice::Cubic, _) => {
            initial::uniform_box(&domain, initial::Lattice::Cubic, p.nx, 1.0, p.eta)
        }
        (Lattice::ClosePacked, _) => {
            initial::uniform_box(&domain, initial::Lattice::ClosePacked, p.nx, 1.0, p.eta)
        }
        (Lattice::Glass, kernel) => {
            let params = GlassParams {
                kernel: kernel.unwrap_or_default(),
                eta: p.eta,
                seed: p.seed,
                ..GlassParams::default()
            };
            let mut g = glass(&domain, [p.nx; 3], 1.0, &params)?.particles;
            // The relaxation damps the velocities without zeroing them: start exactly at rest.
            for v in [&mut g.vx, &mut g.vy, &mut g.vz] {
                v.fill(0.0);
            }
            g
        }
    };
    if let Eos::Adiabatic { gamma } = p.eos {
        // cs = 1: gamma (gamma - 1) u = 1.
        parts.u.fill(1.0 / (gamma * (gamma - 1.0)));
    }
    let cs = sound_speed(&p.eos);
    if let Some(a) = p.shear_wave {
        shear_wave::set(&mut parts, a * cs, p.side);
    } else if let Some(a) = p.sound_wave {
        sound_wave::set(&mut parts, a, cs, p.side);
    } else if let Some(r) = p.sod_tube {
        sod_tube::set(&mut parts, r, p.side);
    } else if p.mach > 0.0 {
        // Else at rest (velocities exactly +0) or a random field of that rms Mach number.
        initial::random_velocity(&mut parts, &domain, p.mach, cs, p.seed, p.kmax as i32);
    }
    Ok(parts)
}
