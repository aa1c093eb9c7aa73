//! Typed errors. A run that goes wrong stops with one of these, naming the step, the particle (by
//! its stable id) and the quantity, never with a silent garbage result. A name that parses to none
//! of a kernel's or switch's names is an [`UnknownName`], which lists the names there are.

use std::fmt;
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
        /// "courant", "force" or "viscous".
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

/// A name that is none of the known ones: the error of parsing a [`crate::KernelKind`] or a
/// [`crate::Switch`], which names what was given and lists what is accepted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownName {
    what: &'static str,
    given: String,
    expected: Vec<&'static str>,
}

impl fmt::Display for UnknownName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "unknown {} '{}' (expected ", self.what, self.given)?;
        for (i, name) in self.expected.iter().enumerate() {
            let sep = if i == 0 {
                ""
            } else if i + 1 == self.expected.len() {
                " or "
            } else {
                ", "
            };
            write!(f, "{sep}{name}")?;
        }
        f.write_str(")")
    }
}

impl std::error::Error for UnknownName {}

/// The one of `all` whose `name` is `given` (exactly, as serde spells it), else an
/// [`UnknownName`] for a `what`.
pub(crate) fn parse_name<T: Copy>(
    given: &str,
    what: &'static str,
    all: &[T],
    name: impl Fn(T) -> &'static str,
) -> Result<T, UnknownName> {
    all.iter()
        .copied()
        .find(|&t| name(t) == given)
        .ok_or_else(|| UnknownName {
            what,
            given: given.to_owned(),
            expected: all.iter().map(|&t| name(t)).collect(),
        })
}
