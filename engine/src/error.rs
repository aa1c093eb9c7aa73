//! Typed errors. A run that goes wrong stops with one of these, naming the step, the particle (by
//! its stable id) and the quantity, never with a silent garbage result.

use thiserror::Error;

/// Everything that can stop the engine.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EngineError {
    /// A particle quantity became NaN or infinite.
    #[error("step {step}: particle {particle} has non-finite {quantity} = {value}")]
    NonFinite {
        /// Step at which it was found.
        step: u64,
        /// Particle id.
        particle: u32,
        /// Which quantity.
        quantity: &'static str,
        /// The offending value.
        value: f64,
    },
    /// The smoothing-length iteration failed (Newton-Raphson and the bisection fallback).
    #[error(
        "step {step}: smoothing length of particle {particle} did not converge after {iterations} \
         iterations (h = {h:e}, density residual {residual:e})"
    )]
    SmoothingLength {
        /// Step.
        step: u64,
        /// Particle id.
        particle: u32,
        /// Newton-Raphson plus bisection iterations tried.
        iterations: u32,
        /// Last smoothing length tried.
        h: f64,
        /// Relative density residual (rho_sum - rho(h)) / rho(h) at that h.
        residual: f64,
    },
    /// The timestep fell below the collapse threshold.
    #[error(
        "step {step}: timestep collapsed to {dt:e} (below {fraction:e} of the initial {dt_initial:e}), \
         limited by the {quantity} condition of particle {particle}"
    )]
    TimestepCollapse {
        /// Step.
        step: u64,
        /// Particle id that limits the timestep.
        particle: u32,
        /// "courant" or "force".
        quantity: &'static str,
        /// New timestep.
        dt: f64,
        /// Initial timestep.
        dt_initial: f64,
        /// Threshold fraction.
        fraction: f64,
    },
    /// A smoothing length grew so large that the kernel support reaches half the box, where the
    /// minimum-image convention no longer holds.
    #[error(
        "step {step}: kernel support of particle {particle} ({support:e}) exceeds half the smallest \
         box side ({half_box:e}); use more particles or a smaller eta"
    )]
    SupportTooLarge {
        /// Step.
        step: u64,
        /// Particle id.
        particle: u32,
        /// Support radius R h.
        support: f64,
        /// Half the smallest box side.
        half_box: f64,
    },
    /// The configuration asks for something impossible.
    #[error("invalid configuration: {field} = {value}: {reason}")]
    Config {
        /// Dotted field path.
        field: &'static str,
        /// The value given, as text.
        value: String,
        /// What is allowed.
        reason: &'static str,
    },
    /// A checkpoint could not be decoded.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
}

/// Result alias of the engine.
pub type Result<T, E = EngineError> = std::result::Result<T, E>;
