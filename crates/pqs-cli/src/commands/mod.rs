//! One module per subcommand, each with `run(args)`.

pub mod demo;
pub mod experiment;
pub mod experiment_seeds;
pub mod fit;
#[cfg(feature = "learn")]
pub mod learn_svg;
#[cfg(feature = "live")]
pub mod live;
pub mod map;
#[cfg(feature = "learn")]
pub mod map_learn;
#[cfg(feature = "live")]
pub mod play;
pub mod replay;
pub mod simulate;

use anyhow::Result;

use crate::cli::{Cli, Command};

/// Dispatches a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Map(cmd) => map::run(cmd),
        Command::Simulate(args) => simulate::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Fit(args) => fit::run(args),
        Command::Experiment(args) => experiment::run(args),
        Command::Demo(args) => demo::run(args),
        #[cfg(feature = "live")]
        Command::Live(args) => live::run(args),
        #[cfg(feature = "live")]
        Command::Play(args) => play::run(args),
    }
}
