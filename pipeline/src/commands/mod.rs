//! One module per subcommand; each returns a [`CliError`] that knows its exit code.

use crate::cli::{Cli, Command};

mod bench;
pub(crate) mod cache;
pub(crate) mod estimate_re;
pub(crate) mod run;
pub(crate) mod spectrum;

/// An error at the command line's edge, with the exit code of the CLI contract.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The user asked for something invalid (exit 2).
    #[error("{0}")]
    Input(String),
    /// The engine stopped a run (exit 1).
    #[error(transparent)]
    Engine(#[from] reynolds_engine::EngineError),
    /// The cache refused or failed (exit 2 for a bad key, else 1).
    #[error(transparent)]
    Cache(#[from] reynolds_cache::Error),
    /// A check found a problem (exit 1), e.g. `cache verify` found corrupt entries.
    #[error("{0}")]
    Failed(String),
    /// Ctrl-C stopped a run (exit 130, the shell's 128 + SIGINT).
    #[error("{0}")]
    Interrupted(String),
}

impl CliError {
    /// Exit code: 2 for bad input, 1 for a failed run.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Engine(reynolds_engine::EngineError::Config { .. }) => 2,
            CliError::Engine(_) => 1,
            CliError::Cache(
                reynolds_cache::Error::InvalidKey(_)
                | reynolds_cache::Error::NotFound(_)
                | reynolds_cache::Error::Ambiguous { .. },
            ) => 2,
            CliError::Cache(_) | CliError::Failed(_) => 1,
            CliError::Interrupted(_) => crate::interrupt::EXIT_CODE,
        }
    }
}

/// Dispatch a parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Bench(args) => bench::run(&args),
        Command::EstimateRe(args) => estimate_re::run(&args),
        Command::Spectrum(args) => spectrum::run(&args),
        Command::Cache(args) => cache::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Plan(args) => run::plan(&args),
        Command::Status(mut args) => {
            args.no_estimate = true;
            run::plan(&args)
        }
        Command::Report(args) => run::report(&args),
    }
}
