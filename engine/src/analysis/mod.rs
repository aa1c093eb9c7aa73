//! Analysis of particle snapshots (docs/physics.md 8): SPH-to-grid kernel interpolation, 3D FFT
//! power spectra, time averages and fits, and Reynolds numbers two ways.
//!
//! Everything here takes plain slices, so it works on the engine's [`Particles`](crate::Particles)
//! and on data from other codes alike; nothing here does IO. Parallel loops use fixed work splits
//! combined in a fixed order, so every result has the same bits whatever the thread count.
//!
//! Typical use: [`interpolate`] the velocity onto a [`GridSpec`], then [`velocity_spectrum`] (or
//! [`rho13_spectrum`]) with an [`Fft3`] built once per grid size, then [`TimeAverage`] over
//! snapshots and [`fit_power_law`] on the mean.

mod fft;
mod grid;
mod reynolds;
mod spectrum;
mod statistics;

pub use fft::Fft3;
pub use grid::{
    interpolate, interpolate_with, particle_density, GridFields, GridSpec, SphParticles,
};
pub use reynolds::{
    enstrophy_from_particles, enstrophy_from_spectrum, epsilon_from_budget, eta_from_neighbours,
    kolmogorov_wavenumber, measured_reynolds, re_estimate, re_estimate_lattice, re_price2012_eq4,
    MeasuredReynolds,
};
pub use spectrum::{
    helmholtz_spectra, power_spectrum, rho13_spectrum, rho13_weighted, velocity_spectrum,
    HelmholtzSpectra, Spectrum,
};
pub use statistics::{
    compensated, dissipation_peak_wavenumber, fit_power_law, AveragedSpectrum, PowerLawFit,
    TimeAverage,
};

/// Why an analysis could not be done: the input, not the code, is at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// Two arrays that must have the same length do not.
    #[error("{what} has {got} values, expected {expected}")]
    Length {
        /// Which array.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length required.
        expected: usize,
    },
    /// A value is NaN, infinite or out of its physical range.
    #[error("{what}[{index}] = {value} is invalid: {why}")]
    Value {
        /// Which array.
        what: &'static str,
        /// Position in it.
        index: usize,
        /// The offending value.
        value: f64,
        /// What it must be instead.
        why: &'static str,
    },
    /// A parameter (grid size, k range, ...) is unusable.
    #[error("{0}")]
    Parameter(String),
}

/// Result of an analysis step.
pub type Result<T> = std::result::Result<T, AnalysisError>;

/// Fixed number of items per parallel work unit where the work is a flat loop, so that partial
/// sums are combined in the same order whatever the thread count.
pub(crate) const BLOCK: usize = 4096;

/// Check that `v` has `expected` finite values.
pub(crate) fn check_finite(what: &'static str, v: &[f64], expected: usize) -> Result<()> {
    if v.len() != expected {
        return Err(AnalysisError::Length {
            what,
            got: v.len(),
            expected,
        });
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(AnalysisError::Value {
            what,
            index,
            value: v[index],
            why: "must be finite",
        }),
        None => Ok(()),
    }
}

/// Check that `v` has `expected` finite, strictly positive values.
pub(crate) fn check_positive(what: &'static str, v: &[f64], expected: usize) -> Result<()> {
    check_finite(what, v, expected)?;
    match v.iter().position(|&x| x <= 0.0) {
        Some(index) => Err(AnalysisError::Value {
            what,
            index,
            value: v[index],
            why: "must be positive",
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests;
