//! Global diagnostics of the particle state, summed in a fixed order (see [`crate::reduce`]).

use crate::config::Eos;
use crate::integrator::Simulation;
use crate::reduce;

/// Conserved and monitored quantities of the current state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diagnostics {
    /// Simulated time.
    pub time: f64,
    /// Sum of m v^2 / 2.
    pub kinetic_energy: f64,
    /// Isothermal: sum m cs^2 ln rho (the potential of P = cs^2 rho); adiabatic: sum m u.
    pub internal_energy: f64,
    /// Total momentum.
    pub momentum: [f64; 3],
    /// Sum m |v|, the scale momentum errors are measured against.
    pub momentum_scale: f64,
    /// Mass-weighted rms Mach number sqrt(<v^2> / cs^2).
    pub mach_rms: f64,
    /// Mean smoothing length.
    pub h_mean: f64,
    /// Mean and largest alpha.
    pub alpha_mean: f64,
    /// Largest alpha.
    pub alpha_max: f64,
    /// Work done by the driving since t = 0 (0 without driving).
    pub driving_work: f64,
}

impl Diagnostics {
    /// Kinetic plus internal energy.
    pub fn total_energy(&self) -> f64 {
        self.kinetic_energy + self.internal_energy
    }
}

impl Simulation {
    /// Diagnostics of the current state.
    pub fn diagnostics(&self) -> Diagnostics {
        let p = &self.particles;
        let n = p.len();
        let eos = self.config.eos;
        let alpha0 = self.config.viscosity.alpha;
        let [ke, ie, px, py, pz, pm, mass, mcs2, hsum, asum] = reduce::sum(n, |a| {
            let m = p.m[a];
            let v2 = p.vx[a] * p.vx[a] + p.vy[a] * p.vy[a] + p.vz[a] * p.vz[a];
            let (ie, cs) = match eos {
                Eos::Isothermal { cs } => (m * cs * cs * p.rho[a].ln(), cs),
                Eos::Adiabatic { .. } => (m * p.u[a], eos.sound_speed(p.u[a])),
            };
            [
                0.5 * m * v2,
                ie,
                m * p.vx[a],
                m * p.vy[a],
                m * p.vz[a],
                m * v2.sqrt(),
                m,
                m * v2 / (cs * cs).max(f64::MIN_POSITIVE),
                p.h[a],
                p.alpha_of(a, alpha0),
            ]
        });
        let alpha_max = (0..n).map(|a| p.alpha_of(a, alpha0)).fold(0.0, f64::max);
        let nf = n.max(1) as f64;
        Diagnostics {
            time: self.time,
            kinetic_energy: ke,
            internal_energy: ie,
            momentum: [px, py, pz],
            momentum_scale: pm,
            mach_rms: (mcs2 / mass.max(f64::MIN_POSITIVE)).sqrt(),
            h_mean: hsum / nf,
            alpha_mean: asum / nf,
            alpha_max,
            driving_work: self.driving_work,
        }
    }
}
