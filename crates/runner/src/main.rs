//! `wmr`: batch experiments on fault-tolerant trajectory tracking of a differential-drive
//! robot. A thin layer over the `wmr-runner` library: it parses arguments, calls the
//! library, prints, and maps outcomes to exit codes.
//!
//! Exit codes: 0 success; 1 the output was written but some runs failed; 2 bad input or
//! an I/O error (nothing half-written is left behind); 130 interrupted (finished runs
//! are kept).

mod analysis;
mod answers;
mod cli;
mod commands;
mod explore_command;
mod merge_command;
mod progress;
mod sweep_command;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match commands::dispatch(args) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("wmr: {err:#}");
            ExitCode::from(2)
        }
    }
}
