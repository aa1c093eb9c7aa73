//! One module per subcommand, its `Args` beside it; each returns a [`CliError`] that knows its
//! exit code. `session` holds what the study commands share. The command layer is where the
//! library talks to the terminal.

#![allow(clippy::print_stdout, clippy::print_stderr)]

pub mod bench;
pub mod cache;
pub mod estimate_re;
pub mod exec_task;
pub mod executor_args;
pub mod plan;
pub mod report;
pub mod run;
pub mod session;
pub mod spectrum;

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
