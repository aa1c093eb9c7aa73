//! Glass initial conditions: particles without lattice planes or preferred directions, with a
//! density as uniform as SPH resolves.
//!
//! Lattices are equilibria of SPH, but not every flow treats them well: a 1D rarefaction stretches
//! a cubic lattice along one axis until its planes sit further apart than the kernel reaches, and
//! the SPH density of such planes floors well above the true one (the Sod tube's plateau at
//! rho_R = 0.125 reads 0.49 for 0.346). A glass has no planes. It is made the usual way: one
//! particle placed uniformly at random in each cell of a grid (a jittered grid: no long-wavelength
//! density noise, uniform marginals along every axis), then relaxed under isothermal SPH pressure
//! forces, the velocities damped after every step so the particles creep down the pressure
//! gradients until the forces balance.
//!
//! Flat density is not the end of it: the density's rms reaches its floor (the glass's own SPH
//! noise, ~3.5e-3 for the cubic kernel) within ~150 steps, while the forces keep unbalancing
//! the particles. A glass stopped there and released at rest gains random speeds of rms Mach
//! 0.01-0.02 within t = 0.25 (the noise that swamped the viscosity calibration's shear wave).
//! So by default the relaxation goes on, lightly damped (5% a step: heavier damping creeps
//! slower), until a step leaves the particles an rms speed below `quiet` (1e-3 c_s): released,
//! such a glass stays near rms Mach 1e-3 (measured at 16^3: 1.0e-3 at t = 0.25, 1.5e-3 at 1).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::{EngineConfig, Eos, Switch};
use crate::domain::PeriodicBox;
use crate::error::Result;
use crate::initial::particles_at;
use crate::integrator::Simulation;
use crate::kernel::KernelKind;
use crate::particles::Particles;

/// How a glass is made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlassParams {
    /// Kernel of the relaxation (that of the run the glass is for).
    pub kernel: KernelKind,
    /// h = eta (m / rho)^(1/3) of the relaxation.
    pub eta: f64,
    /// Seed of the jittered grid.
    pub seed: u64,
    /// Relaxation steps at most.
    pub max_steps: usize,
    /// Fraction of the velocity removed after every step.
    pub damping: f64,
    /// Stop once the rms relative deviation of the SPH density from its mean is below this.
    pub tolerance: f64,
    /// `Some(v)`: relax until a step leaves the particles an rms speed below v (in units of
    /// the sound speed 1): near force balance, a quiet glass. `None`: stop as soon as the
    /// density's rms no longer falls by 2% over 25 steps (its floor, the glass's own SPH noise:
    /// about 3.3e-3 for the cubic kernel at eta 1.2), cheaper and noisier.
    pub quiet: Option<f64>,
}

impl Default for GlassParams {
    fn default() -> Self {
        let kernel = KernelKind::default();
        Self {
            kernel,
            eta: kernel.default_eta(),
            seed: 1,
            max_steps: 2000,
            damping: 0.05,
            tolerance: 1e-3,
            quiet: Some(1e-3),
        }
    }
}

/// A relaxed glass and how flat its density came out.
#[derive(Clone, Debug)]
pub struct Glass {
    /// Equal-mass particles at rest, wrapped into the box, with h and rho of the last density
    /// evaluation.
    pub particles: Particles,
    /// Relaxation steps taken.
    pub steps: usize,
    /// rms of rho / mean(rho) - 1 at the end.
    pub density_rms: f64,
}

/// One point uniformly at random in each of the `counts` cells of `domain`, in cell order.
pub fn jittered_grid(domain: &PeriodicBox, counts: [usize; 3], seed: u64) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = [0, 1, 2].map(|i| domain.size[i] / counts[i] as f64);
    let mut pts = Vec::with_capacity(counts.iter().product());
    for k in 0..counts[2] {
        for j in 0..counts[1] {
            for i in 0..counts[0] {
                let u: [f64; 3] = rng.gen();
                pts.push([
                    (i as f64 + u[0]) * d[0],
                    (j as f64 + u[1]) * d[1],
                    (k as f64 + u[2]) * d[2],
                ]);
            }
        }
    }
    pts
}

/// rms of rho / mean(rho) - 1.
fn density_rms(p: &Particles) -> f64 {
    let n = p.len() as f64;
    let mean = p.rho.iter().sum::<f64>() / n;
    (p.rho.iter().map(|r| (r / mean - 1.0).powi(2)).sum::<f64>() / n).sqrt()
}

/// rms speed of the particles (a fixed-order serial sum: the glass is deterministic on any
/// thread count).
fn speed_rms(p: &Particles) -> f64 {
    let v2: f64 = (0..p.len())
        .map(|a| p.vx[a] * p.vx[a] + p.vy[a] * p.vy[a] + p.vz[a] * p.vz[a])
        .sum();
    (v2 / p.len() as f64).sqrt()
}

/// A glass of `counts` particles (one per cell of that grid) filling `domain` at density `rho0`.
/// Deterministic for given arguments, on any thread count.
pub fn glass(
    domain: &PeriodicBox,
    counts: [usize; 3],
    rho0: f64,
    params: &GlassParams,
) -> Result<Glass> {
    let points = jittered_grid(domain, counts, params.seed);
    let p = particles_at(&points, domain, rho0, params.eta);
    let mut config = EngineConfig {
        kernel: params.kernel,
        eta: params.eta,
        eos: Eos::Isothermal { cs: 1.0 },
        ..EngineConfig::default()
    };
    config.viscosity.switch = Switch::Constant;
    let mut sim = Simulation::new(config, *domain, p)?;
    let mut steps = 0;
    let mut rms = density_rms(&sim.particles);
    let mut history = vec![rms];
    while steps < params.max_steps && rms >= params.tolerance {
        let floored = steps >= 25 && rms > 0.98 * history[steps - 25];
        if params.quiet.is_none() && floored {
            break;
        }
        sim.step()?;
        steps += 1;
        if params.quiet.is_some_and(|v| speed_rms(&sim.particles) < v) {
            break;
        }
        // Velocities damped every step: the particles creep down the pressure gradients without
        // ringing as sound waves. Halving them relaxes a 12^3 box to its density floor in ~150
        // steps (zeroing them: ~300); towards force balance 5% goes faster than 50%, which
        // overdamps the slow modes.
        let q = &mut sim.particles;
        for v in [&mut q.vx, &mut q.vy, &mut q.vz] {
            v.iter_mut().for_each(|x| *x *= 1.0 - params.damping);
        }
        rms = density_rms(&sim.particles);
        history.push(rms);
    }
    Ok(Glass {
        particles: sim.particles,
        steps,
        density_rms: rms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Relaxation flattens the density of a jittered grid and leaves no lattice planes: the
    /// particles' x coordinates spread evenly over the grid's cells.
    #[test]
    fn a_relaxed_glass_has_flat_density_and_no_planes() {
        let domain = PeriodicBox::cube(1.0);
        let n = 12;
        let params = GlassParams::default();
        let start = particles_at(&jittered_grid(&domain, [n; 3], 1), &domain, 1.0, params.eta);
        let start = Simulation::new(EngineConfig::default(), domain, start).unwrap();
        let before = density_rms(&start.particles);
        let g = glass(&domain, [n; 3], 1.0, &params).unwrap();
        // Measured 0.137 -> 3.4e-3 (the glass's own SPH noise for the cubic kernel at eta 1.2);
        // 5e-3 catches a relaxation that stalls early.
        assert!(before > 0.1, "jittered grid rms {before}");
        assert!(g.density_rms < 5e-3, "glass rms {}", g.density_rms);
        assert!(
            g.steps < GlassParams::default().max_steps,
            "{} steps",
            g.steps
        );
        // Quiet: released at rest, its particles stay slow. Measured rms Mach 8.4e-4 by t = 0.25
        // after 1062 steps, against 1.55e-2 for the glass stopped at its density floor (the
        // test below); 3e-3 is three times the speed the relaxation stops at.
        let released = release(g.particles.clone(), 0.25);
        assert!(
            released < 3e-3,
            "released glass reaches rms Mach {released}"
        );
        // Fraction of particles in each tenth of a grid cell along x: a lattice puts them all in
        // one bin, a glass about 1/10 in each.
        let mut bins = [0usize; 10];
        for &x in &g.particles.x {
            let f = (x * n as f64).fract();
            bins[((f * 10.0) as usize).min(9)] += 1;
        }
        let expect = g.particles.len() as f64 / 10.0;
        // Poisson noise of ~173 per bin is 8%; 30% is 4 sigma, while a lattice-like remnant
        // (relaxing with the velocities zeroed instead of halved left bins from 99 to 228) fails.
        for b in bins {
            assert!((b as f64 / expect - 1.0).abs() < 0.3, "{bins:?}");
        }
    }

    /// The rms Mach number `p`, released at rest with constant alpha = 1, reaches by `t`.
    fn release(mut p: Particles, t: f64) -> f64 {
        for v in [&mut p.vx, &mut p.vy, &mut p.vz] {
            v.fill(0.0);
        }
        let mut sim = Simulation::new(EngineConfig::default(), PeriodicBox::cube(1.0), p).unwrap();
        while sim.time < t {
            sim.step().unwrap();
        }
        sim.diagnostics().mach_rms
    }

    /// Stopped at its density floor (`quiet: None`) a glass is cheaper and much noisier: the
    /// default's extra relaxation is what makes it quiet.
    #[test]
    fn the_density_floor_glass_is_noisy() {
        let domain = PeriodicBox::cube(1.0);
        let floor = GlassParams {
            damping: 0.5,
            quiet: None,
            ..GlassParams::default()
        };
        let g = glass(&domain, [12; 3], 1.0, &floor).unwrap();
        assert!(g.steps < 300, "{} steps", g.steps);
        // Measured 1.55e-2 after 140 steps; the quiet glass stays below 3e-3.
        let released = release(g.particles, 0.25);
        assert!(
            released > 5e-3,
            "released floor glass reaches rms Mach {released}"
        );
    }
}
