//! `pqs`: localise a robot on a qualitative map of occlusions.
//!
//! Exit codes: 0 success; 1 a failure with a message on stderr (unreadable or malformed input,
//! an output that cannot be written); 2 a usage error (clap).

mod cli;
mod commands;
mod map_json;
mod map_load;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the chain of causes, outermost first.
            let msg: Vec<String> = e.chain().map(|c| c.to_string()).collect();
            eprintln!("error: {}", msg.join(": "));
            ExitCode::from(1)
        }
    }
}
