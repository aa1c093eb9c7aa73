//! The `reynolds` binary: parse the command line, run the command, map its outcome to the exit
//! code (0 success, 1 a task failed, 2 bad input, 130 interrupted).

#![allow(clippy::print_stderr)] // the one error line

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = reynolds::cli::Cli::parse();
    match reynolds::cli::dispatch(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
