//! Command-line interface (docs/design.md CLI).

use clap::{Args, Parser, Subcommand};

/// Declarative parameter studies of SPH turbulence with an embedded engine.
#[derive(Debug, Parser)]
#[command(name = "reynolds", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Measure the engine's speed on a periodic box with a random subsonic velocity field.
    Bench(BenchArgs),
    /// Estimate the Reynolds number of an SPH run (Price 2012 Eq. 3): prints `Re = <number>`.
    EstimateRe(crate::commands::estimate_re::EstimateReArgs),
    /// Power spectrum of particle data (CSV, .npy or .npz) as CSV `k,E,modes`.
    Spectrum(crate::commands::spectrum::SpectrumArgs),
    /// Inspect and tidy the result cache: `ls`, `verify`, `explain KEY`, `gc STUDY...`.
    Cache(crate::commands::cache::CacheArgs),
    /// Run a study: every task not yet cached, then results/<study>/.
    Run(crate::commands::run::RunArgs),
    /// Print a study's task graph: counts per kind, cached versus to run, estimated cost.
    Plan(crate::commands::run::PlanArgs),
    /// How far a study is: counts per kind, cached versus to run (plan without the estimate).
    Status(crate::commands::run::PlanArgs),
    /// Rebuild results/<study>/ from the cache only; runs nothing.
    Report(crate::commands::run::ReportArgs),
}

/// Arguments of `reynolds bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Particles per side (nx^3 particles on a cubic lattice).
    #[arg(long, default_value_t = 32)]
    pub nx: usize,
    /// Measured steps (after the warm-up).
    #[arg(long, default_value_t = 10)]
    pub steps: usize,
    /// Rayon threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Unmeasured steps first, so lists and caches are warm.
    #[arg(long, default_value_t = 2)]
    pub warmup: usize,
    /// Smoothing kernel.
    #[arg(long, default_value = "cubic", value_parser = parse_kernel)]
    pub kernel: reynolds_engine::KernelKind,
    /// Constant artificial-viscosity alpha.
    #[arg(long, default_value_t = 1.0)]
    pub alpha: f64,
    /// rms Mach number of the random velocity field.
    #[arg(long, default_value_t = 0.3)]
    pub mach: f64,
    /// Viscosity switch, to measure its cost: constant, morris-monaghan or cullen-dehnen.
    #[arg(long, default_value = "constant", value_parser = parse_switch)]
    pub switch: reynolds_engine::Switch,
    /// Floor of the switch (with `--switch`).
    #[arg(long, default_value_t = 0.05)]
    pub alpha_min: f64,
    /// Turn on the Ornstein-Uhlenbeck driving (the paper's parameters).
    #[arg(long)]
    pub driving: bool,
    /// Explicit Navier-Stokes shear viscosity nu (0 = off).
    #[arg(long, default_value_t = 0.0)]
    pub nu: f64,
}

pub(crate) fn parse_switch(s: &str) -> Result<reynolds_engine::Switch, String> {
    use reynolds_engine::Switch::*;
    [Constant, MorrisMonaghan, CullenDehnen]
        .into_iter()
        .find(|w| w.name() == s)
        .ok_or_else(|| {
            format!("unknown switch '{s}' (expected constant, morris-monaghan or cullen-dehnen)")
        })
}

pub(crate) fn parse_kernel(s: &str) -> Result<reynolds_engine::KernelKind, String> {
    use reynolds_engine::KernelKind::*;
    match s {
        "cubic" => Ok(Cubic),
        "quintic" => Ok(Quintic),
        "wendland-c4" => Ok(WendlandC4),
        _ => Err(format!(
            "unknown kernel '{s}' (expected cubic, quintic or wendland-c4)"
        )),
    }
}
