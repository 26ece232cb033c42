//! # pqs-cli: the `pqs` command
//!
//! The commands live in the binary (`cli.rs`, `commands/`); this library holds what they share
//! with the Python bindings: streaming a log through a replay, the simulator's flags, loading
//! maps and models, atomic output files, map JSON and the learned map's picture.

pub mod driver;
#[cfg(feature = "learn")]
pub mod learn_svg;
