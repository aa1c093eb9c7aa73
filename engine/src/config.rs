//! Engine configuration with documented defaults and validation. The pipeline maps study YAML onto
//! these types; the engine only sees concrete values.

use crate::error::{EngineError, Result};
use crate::kernel::KernelKind;
use serde::{Deserialize, Serialize};

/// Equation of state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Eos {
    /// P = cs^2 rho; no energy equation, viscous heating is discarded.
    Isothermal {
        /// Sound speed.
        cs: f64,
    },
    /// P = (gamma - 1) rho u with the internal energy evolved (viscous heating included).
    Adiabatic {
        /// Adiabatic index.
        gamma: f64,
    },
}

impl Default for Eos {
    fn default() -> Self {
        Eos::Isothermal { cs: 1.0 }
    }
}

/// Artificial viscosity in the signal-velocity form (Monaghan 1997; Phantom's `force.F90`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Viscosity {
    /// Constant alpha given to every particle at start (the switches of issue 6 evolve it).
    pub alpha: f64,
    /// Beta of v_sig = alpha cs - beta v_ab.r_ab (Phantom: 2, not multiplied by alpha).
    pub beta: f64,
    /// Use v_sig = alpha (cs - beta v_ab.r_ab) instead (the "beta = 2 alpha" form of Monaghan 1997).
    pub beta_scales_with_alpha: bool,
}

impl Default for Viscosity {
    fn default() -> Self {
        Viscosity {
            alpha: 1.0,
            beta: 2.0,
            beta_scales_with_alpha: false,
        }
    }
}

/// Timestep control.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Timestep {
    /// Courant factor C in dt = C h / v_sig.
    pub courant: f64,
    /// Force factor in dt = C_f sqrt(h / |a|).
    pub force: f64,
    /// A timestep below this fraction of the initial one stops the run.
    pub collapse_fraction: f64,
}

impl Default for Timestep {
    fn default() -> Self {
        Timestep {
            courant: 0.3,
            force: 0.25,
            collapse_fraction: 1e-6,
        }
    }
}

/// Smoothing-length iteration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DensitySolver {
    /// Relative tolerance on h (Phantom `tolh`).
    pub tolerance: f64,
    /// Newton-Raphson iterations before the bisection fallback (Phantom `maxdensits`).
    pub max_iterations: u32,
}

impl Default for DensitySolver {
    fn default() -> Self {
        DensitySolver {
            tolerance: 1e-4,
            max_iterations: 100,
        }
    }
}

/// Everything the engine needs to advance particles.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EngineConfig {
    /// Smoothing kernel.
    pub kernel: KernelKind,
    /// h = eta (m / rho)^(1/3).
    pub eta: f64,
    /// Equation of state.
    pub eos: Eos,
    /// Artificial viscosity.
    pub viscosity: Viscosity,
    /// Timestep control.
    pub timestep: Timestep,
    /// Smoothing-length iteration.
    pub density: DensitySolver,
}

impl Default for EngineConfig {
    fn default() -> Self {
        EngineConfig {
            kernel: KernelKind::Cubic,
            eta: 1.2,
            eos: Eos::default(),
            viscosity: Viscosity::default(),
            timestep: Timestep::default(),
            density: DensitySolver::default(),
        }
    }
}

fn invalid(field: &'static str, value: f64, reason: &'static str) -> EngineError {
    EngineError::Config {
        field,
        value: value.to_string(),
        reason,
    }
}

impl EngineConfig {
    /// Check every value once, at the boundary.
    pub fn validate(&self) -> Result<()> {
        let finite_pos = |x: f64| x.is_finite() && x > 0.0;
        if !(self.eta > 0.8 && self.eta <= 2.5) {
            return Err(invalid("eta", self.eta, "must lie in (0.8, 2.5]"));
        }
        match self.eos {
            Eos::Isothermal { cs } if !finite_pos(cs) => {
                return Err(invalid("eos.cs", cs, "must be positive and finite"))
            }
            Eos::Adiabatic { gamma } if !(gamma > 1.0 && gamma.is_finite()) => {
                return Err(invalid("eos.gamma", gamma, "must be greater than 1"))
            }
            _ => {}
        }
        let v = &self.viscosity;
        if !(v.alpha >= 0.0 && v.alpha.is_finite()) {
            return Err(invalid(
                "viscosity.alpha",
                v.alpha,
                "must be >= 0 and finite",
            ));
        }
        if !(v.beta >= 0.0 && v.beta.is_finite()) {
            return Err(invalid("viscosity.beta", v.beta, "must be >= 0 and finite"));
        }
        let t = &self.timestep;
        if !(t.courant > 0.0 && t.courant < 1.0) {
            return Err(invalid("timestep.courant", t.courant, "must lie in (0, 1)"));
        }
        if !(t.force > 0.0 && t.force < 1.0) {
            return Err(invalid("timestep.force", t.force, "must lie in (0, 1)"));
        }
        if !(t.collapse_fraction > 0.0 && t.collapse_fraction < 1.0) {
            return Err(invalid(
                "timestep.collapse_fraction",
                t.collapse_fraction,
                "must lie in (0, 1)",
            ));
        }
        let d = &self.density;
        if !(d.tolerance > 0.0 && d.tolerance < 0.1) {
            return Err(invalid(
                "density.tolerance",
                d.tolerance,
                "must lie in (0, 0.1)",
            ));
        }
        if d.max_iterations == 0 {
            return Err(invalid("density.max_iterations", 0.0, "must be at least 1"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_impossible_values_are_named() {
        EngineConfig::default().validate().unwrap();
        let c = EngineConfig {
            eta: 3.0,
            ..EngineConfig::default()
        };
        assert!(matches!(
            c.validate(),
            Err(EngineError::Config { field: "eta", .. })
        ));
        let mut c = EngineConfig::default();
        c.timestep.courant = 1.5;
        assert!(matches!(
            c.validate(),
            Err(EngineError::Config {
                field: "timestep.courant",
                ..
            })
        ));
        let c = EngineConfig {
            eos: Eos::Isothermal { cs: f64::NAN },
            ..EngineConfig::default()
        };
        assert!(c.validate().is_err());
    }
}
