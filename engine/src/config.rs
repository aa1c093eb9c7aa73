//! Engine configuration with documented defaults, validation and a normal form (the settings the
//! engine ignores pinned, for keys). The pipeline maps study YAML onto these types; the engine
//! only sees concrete values.

use crate::driving::{DrivingConfig, DrivingKind};
use crate::error::{parse_name, EngineError, Result, UnknownName};
use crate::kernel::KernelKind;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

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

/// How the per-particle artificial-viscosity parameter alpha evolves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Switch {
    /// alpha stays at `Viscosity::alpha` (default).
    #[default]
    Constant,
    /// Morris & Monaghan (1997): d alpha/dt = max(-div v, 0) - (alpha - alpha_min)/tau,
    /// tau = h / (decay cs), integrated implicitly and capped at alpha_max (Phantom's form).
    MorrisMonaghan,
    /// Cullen & Dehnen (2010) in Phantom's form: alpha_loc = 10 h^2 xi max(-D(div v)/Dt, 0) / cs^2
    /// from matrix-corrected gradients, jump up to alpha_loc, decay towards it over tau.
    CullenDehnen,
}

impl Switch {
    /// Every switch, in declaration order.
    pub const ALL: [Self; 3] = [
        Switch::Constant,
        Switch::MorrisMonaghan,
        Switch::CullenDehnen,
    ];

    /// Name as written in configuration and output (serde's spelling; also `Display` and
    /// `FromStr`).
    pub fn name(self) -> &'static str {
        match self {
            Switch::Constant => "constant",
            Switch::MorrisMonaghan => "morris-monaghan",
            Switch::CullenDehnen => "cullen-dehnen",
        }
    }
}

impl fmt::Display for Switch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

impl FromStr for Switch {
    type Err = UnknownName;

    /// The switch of that [`name`](Switch::name), exactly.
    fn from_str(s: &str) -> Result<Self, UnknownName> {
        parse_name(s, "switch", &Switch::ALL, Switch::name)
    }
}

/// Artificial viscosity in the signal-velocity form (Monaghan 1997; Phantom's `force.F90`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Viscosity {
    /// How alpha evolves.
    pub switch: Switch,
    /// Alpha of every particle at start; the constant alpha of the `constant` switch.
    pub alpha: f64,
    /// Floor of a switch (Price 2012: 0.05 with Morris & Monaghan).
    pub alpha_min: f64,
    /// Ceiling of a switch.
    pub alpha_max: f64,
    /// sigma of the decay time tau = h / (sigma cs) (Phantom `avdecayconst` 0.1).
    pub decay: f64,
    /// Multiply alpha by the Balsara (1995) factor |div v| / (|div v| + |curl v| + 1e-4 cs/h),
    /// which suppresses viscosity in shear flows (the GADGET default).
    pub balsara: bool,
    /// Beta of v_sig = alpha cs - beta v_ab.r_ab (Phantom: 2, not multiplied by alpha).
    pub beta: f64,
    /// Use v_sig = alpha (cs - beta v_ab.r_ab) instead (the "beta = 2 alpha" form of Monaghan 1997).
    pub beta_scales_with_alpha: bool,
    /// Explicit Navier-Stokes shear viscosity, kinematic nu (0 = off).
    pub nu: f64,
    /// Explicit bulk viscosity, kinematic zeta (0 = off).
    pub bulk: f64,
}

impl Viscosity {
    /// Whether the explicit Navier-Stokes term runs.
    pub fn physical(&self) -> bool {
        self.nu > 0.0 || self.bulk > 0.0
    }
}

impl Default for Viscosity {
    fn default() -> Self {
        Viscosity {
            switch: Switch::Constant,
            alpha: 1.0,
            alpha_min: 0.05,
            alpha_max: 1.0,
            decay: 0.1,
            balsara: false,
            beta: 2.0,
            beta_scales_with_alpha: false,
            nu: 0.0,
            bulk: 0.0,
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
    /// Turbulence driving (off by default).
    pub driving: DrivingConfig,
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
            driving: DrivingConfig::default(),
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
    /// This configuration with every setting the engine provably ignores pinned to one value, so
    /// two configurations that differ only there, and so run identically, compare (and serialise,
    /// hence hash) equal. Idempotent. Pinned, and why:
    ///
    /// - Under [`Switch::Constant`]: `viscosity.alpha_min` and `alpha_max` to `alpha`, and
    ///   `viscosity.decay` to [`Viscosity::default`]'s. Only the Morris & Monaghan and Cullen &
    ///   Dehnen updates read them, and neither runs under the constant switch.
    /// - Under [`DrivingKind::Off`]: every driving field but `kind` to [`DrivingConfig::default`]'s.
    ///   Without driving no [`crate::driving::Driving`] is built, and only it reads them.
    ///
    /// Everything else is read under every setting: `balsara`, `beta` and
    /// `beta_scales_with_alpha` shape the force inputs under every switch, `alpha` is every
    /// particle's starting alpha, `nu` and `bulk` enter the force and the timestep whenever one is
    /// positive, each EOS has only the field of its own kind, and the timestep and density
    /// settings are read every step.
    ///
    /// Validity can differ: [`validate`](Self::validate) checks `alpha_max >= alpha_min` and
    /// `decay > 0` under every switch, so an invalid configuration can normalise to a valid one.
    /// Validate the original where that matters.
    pub fn normalised(&self) -> EngineConfig {
        let mut c = *self;
        let v = &mut c.viscosity;
        if v.switch == Switch::Constant {
            v.alpha_min = v.alpha;
            v.alpha_max = v.alpha;
            v.decay = Viscosity::default().decay;
        }
        if c.driving.kind == DrivingKind::Off {
            c.driving = DrivingConfig {
                kind: DrivingKind::Off,
                ..DrivingConfig::default()
            };
        }
        c
    }

    /// Check every value once, at the boundary: the EOS here, then each section.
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
        self.viscosity.validate()?;
        self.timestep.validate()?;
        self.driving_validate()?;
        self.density.validate()
    }

    /// The driving's settings, where it is on.
    fn driving_validate(&self) -> Result<()> {
        let f = &self.driving;
        if f.kind != DrivingKind::Off {
            if !(f.energy >= 0.0 && f.energy.is_finite()) {
                return Err(invalid(
                    "driving.energy",
                    f.energy,
                    "must be >= 0 and finite",
                ));
            }
            if !(f.decay > 0.0 && f.decay.is_finite()) {
                return Err(invalid(
                    "driving.decay",
                    f.decay,
                    "must be positive and finite",
                ));
            }
            if !(f.update > 0.0 && f.update.is_finite()) {
                return Err(invalid(
                    "driving.update",
                    f.update,
                    "must be positive and finite",
                ));
            }
            if !(f.kmin > 0.0 && f.kmax >= f.kmin && f.kmax.is_finite()) {
                return Err(invalid(
                    "driving.kmax",
                    f.kmax,
                    "need 0 < kmin <= kmax (radians per unit length)",
                ));
            }
            if !(0.0..=1.0).contains(&f.solenoidal_weight) {
                return Err(invalid(
                    "driving.solenoidal_weight",
                    f.solenoidal_weight,
                    "must lie in [0, 1]",
                ));
            }
            if !(f.amplitude >= 0.0 && f.amplitude.is_finite()) {
                return Err(invalid(
                    "driving.amplitude",
                    f.amplitude,
                    "must be >= 0 and finite",
                ));
            }
        }
        Ok(())
    }
}

impl Viscosity {
    /// Whether anything reads curl v: the Balsara limiter or the Cullen & Dehnen switch. Else
    /// the density solve does not sum it and the particles hold no arrays for it.
    pub fn needs_curl(&self) -> bool {
        self.balsara || self.switch == Switch::CullenDehnen
    }

    fn validate(&self) -> Result<()> {
        let v = self;
        if !(v.alpha >= 0.0 && v.alpha.is_finite()) {
            return Err(invalid(
                "viscosity.alpha",
                v.alpha,
                "must be >= 0 and finite",
            ));
        }
        if !(v.alpha_min >= 0.0 && v.alpha_min.is_finite()) {
            return Err(invalid(
                "viscosity.alpha_min",
                v.alpha_min,
                "must be >= 0 and finite",
            ));
        }
        if !(v.alpha_max >= v.alpha_min && v.alpha_max.is_finite()) {
            return Err(invalid(
                "viscosity.alpha_max",
                v.alpha_max,
                "must be finite and at least viscosity.alpha_min",
            ));
        }
        if v.switch != Switch::Constant && !(v.alpha_min..=v.alpha_max).contains(&v.alpha) {
            return Err(invalid(
                "viscosity.alpha",
                v.alpha,
                "the starting alpha of a switch must lie in [alpha_min, alpha_max]",
            ));
        }
        if !(v.nu >= 0.0 && v.nu.is_finite()) {
            return Err(invalid("viscosity.nu", v.nu, "must be >= 0 and finite"));
        }
        if !(v.bulk >= 0.0 && v.bulk.is_finite()) {
            return Err(invalid("viscosity.bulk", v.bulk, "must be >= 0 and finite"));
        }
        if !(v.decay > 0.0 && v.decay.is_finite()) {
            return Err(invalid(
                "viscosity.decay",
                v.decay,
                "must be positive and finite",
            ));
        }
        if !(v.beta >= 0.0 && v.beta.is_finite()) {
            return Err(invalid("viscosity.beta", v.beta, "must be >= 0 and finite"));
        }
        Ok(())
    }
}

impl Timestep {
    fn validate(&self) -> Result<()> {
        let t = self;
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
        Ok(())
    }
}

impl DensitySolver {
    fn validate(&self) -> Result<()> {
        let d = self;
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
    fn parse_display_and_serde_spell_every_switch_alike() {
        for sw in Switch::ALL {
            assert_eq!(sw.name().parse::<Switch>(), Ok(sw));
            assert_eq!(sw.to_string(), sw.name());
            let quoted = format!("\"{}\"", sw.name());
            assert_eq!(serde_json::to_string(&sw).unwrap(), quoted);
            assert_eq!(serde_json::from_str::<Switch>(&quoted).unwrap(), sw);
        }
        assert_eq!(
            "morris_monaghan".parse::<Switch>().unwrap_err().to_string(),
            "unknown switch 'morris_monaghan' (expected constant, morris-monaghan or cullen-dehnen)"
        );
    }

    #[test]
    fn normalised_pins_only_what_the_engine_ignores() {
        let mut c = EngineConfig::default();
        c.viscosity.alpha = 0.7;
        c.viscosity.alpha_min = 0.2;
        c.viscosity.alpha_max = 3.0;
        c.viscosity.decay = 0.4;
        c.viscosity.balsara = true;
        c.driving.energy = 5.0;
        c.driving.seed = 99;
        let n = c.normalised();
        let v = n.viscosity;
        assert_eq!(
            (v.alpha, v.alpha_min, v.alpha_max, v.decay),
            (0.7, 0.7, 0.7, 0.1)
        );
        // Read under every switch, so kept.
        assert!(v.balsara);
        assert_eq!(
            n.driving,
            DrivingConfig {
                kind: DrivingKind::Off,
                ..DrivingConfig::default()
            }
        );
        let mut other = c;
        other.viscosity.alpha_min = 0.0;
        other.viscosity.decay = 2.0;
        other.driving.kmax = 1e3;
        other.driving.schedule = crate::DrivingSchedule::OncePerStep;
        assert_ne!(other, c);
        assert_eq!(other.normalised(), n);
        assert_eq!(n.normalised(), n);
        // The serialised form (what a cache key hashes) agrees too.
        assert_eq!(
            serde_json::to_string(&other.normalised()).unwrap(),
            serde_json::to_string(&n).unwrap()
        );

        // Under a switch, and with driving on, every field is read: nothing changes.
        for switch in [Switch::MorrisMonaghan, Switch::CullenDehnen] {
            let mut s = c;
            s.viscosity.switch = switch;
            s.driving.kind = DrivingKind::OrnsteinUhlenbeck;
            assert_eq!(s.normalised(), s);
        }
        let mut other_alpha = c;
        other_alpha.viscosity.alpha = 0.8;
        assert_ne!(other_alpha.normalised(), n);
    }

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
        c.viscosity.alpha_min = 0.5;
        c.viscosity.alpha_max = 0.2;
        assert!(matches!(
            c.validate(),
            Err(EngineError::Config {
                field: "viscosity.alpha_max",
                ..
            })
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
