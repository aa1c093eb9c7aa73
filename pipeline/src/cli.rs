//! The command line (docs/design.md CLI): the commands, each with its `Args` beside it in
//! `commands/`, and the dispatch from a parsed line to its command.

use clap::{Parser, Subcommand};

use crate::commands::{
    bench, cache, estimate_re, exec_task, plan, report, run, spectrum, CliError,
};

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
    Bench(bench::BenchArgs),
    /// Estimate the Reynolds number of an SPH run (Price 2012 Eq. 3): prints `Re = <number>`.
    EstimateRe(estimate_re::EstimateReArgs),
    /// Power spectrum of particle data (CSV, .npy or .npz) as CSV `k,E,modes`.
    Spectrum(spectrum::SpectrumArgs),
    /// Inspect and tidy the result cache: `ls`, `verify`, `explain KEY`, `gc STUDY...`.
    Cache(cache::CacheArgs),
    /// Run a study: every task not yet cached, then `results/<study>/`.
    Run(run::RunArgs),
    /// Print a study's task graph: counts per kind, cached versus to run, estimated cost.
    Plan(plan::PlanArgs),
    /// How far a study is: counts per kind, cached versus to run (plan without the estimate).
    Status(plan::PlanArgs),
    /// Rebuild `results/<study>/` from the cache only; runs nothing.
    Report(report::ReportArgs),
    /// What a Slurm job runs: compute one task of a run into the cache.
    #[command(hide = true)]
    ExecTask(exec_task::ExecTaskArgs),
}

/// Run a parsed command line.
pub fn dispatch(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Bench(args) => bench::run(&args),
        Command::EstimateRe(args) => estimate_re::run(&args),
        Command::Spectrum(args) => spectrum::run(&args),
        Command::Cache(args) => cache::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Plan(args) => plan::run(&args),
        Command::Status(mut args) => {
            args.no_estimate = true;
            plan::run(&args)
        }
        Command::Report(args) => report::run(&args),
        Command::ExecTask(args) => exec_task::run(&args),
    }
}
