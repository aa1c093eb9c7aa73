//! Equations of state: pressure and sound speed of a particle.

use crate::config::Eos;

impl Eos {
    /// Pressure and sound speed at density `rho` and specific internal energy `u`.
    #[inline]
    pub fn pressure_and_cs(&self, rho: f64, u: f64) -> (f64, f64) {
        match *self {
            Eos::Isothermal { cs } => (cs * cs * rho, cs),
            Eos::Adiabatic { gamma } => {
                let p = (gamma - 1.0) * rho * u;
                (p, (gamma * p / rho).max(0.0).sqrt())
            }
        }
    }

    /// True when the internal energy is evolved.
    pub fn evolves_energy(&self) -> bool {
        matches!(self, Eos::Adiabatic { .. })
    }

    /// Sound speed of the isothermal EOS, or of an adiabatic gas with internal energy `u`.
    pub fn sound_speed(&self, u: f64) -> f64 {
        match *self {
            Eos::Isothermal { cs } => cs,
            Eos::Adiabatic { gamma } => (gamma * (gamma - 1.0) * u).max(0.0).sqrt(),
        }
    }
}
