//! `reynolds`: declarative parameter studies of SPH turbulence. This file only parses the command
//! line and maps outcomes to exit codes (0 success, 1 a task failed, 2 bad input).

use clap::Parser;
use std::process::ExitCode;

mod calibration;
mod cli;
mod commands;
mod cpu;
mod estimate;
mod executor;
mod graph;
mod interrupt;
mod mcap_log;
mod particle_file;
mod plots;
mod progress;
mod results;
mod study;
mod tasks;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match commands::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
