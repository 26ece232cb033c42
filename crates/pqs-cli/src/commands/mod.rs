//! One module per subcommand, each with `run(args)`.

pub mod demo;
pub mod map;

use anyhow::Result;

use crate::cli::{Cli, Command};

/// Dispatches a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Map(cmd) => map::run(cmd),
        Command::Demo(args) => demo::run(args),
    }
}
