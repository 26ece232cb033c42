//! `pqs`: localise a robot on a qualitative map of occlusions.
//!
//! Exit codes: 0 success; 1 a failure with a message on stderr (unreadable or malformed input,
//! an output that cannot be written, a log without detections); 2 a usage error (clap); 3 a
//! damaged log (truncated or corrupt): the frames before the fault were reported, then the
//! error with its byte offset. Standard output closed by its reader ends the program with 0.

mod cli;
mod commands;
mod stdout;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of our output went away (`pqs map info | head`): nothing failed.
        Err(e) if e.downcast_ref::<stdout::Closed>().is_some() => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the chain of causes, outermost first.
            eprintln!("error: {}", pqs_log::error::error_line(e.as_ref()));
            if e.downcast_ref::<commands::replay::DamagedLog>().is_some() {
                ExitCode::from(3)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
