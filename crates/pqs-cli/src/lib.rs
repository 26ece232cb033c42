//! # pqs-cli: the I/O half of PQS
//!
//! ROS 2 messages and CDR ([`ros`]), MCAP logs ([`log`]), the simulator that records logs like
//! the paper's robot did ([`sim`]) and replay of a log through perception, PP and the filters
//! ([`replay`]). The `pqs` binary is a thin layer over this library.

pub mod driver;
pub mod error;
#[cfg(feature = "learn")]
pub mod learn_log;
#[cfg(feature = "learn")]
pub mod learn_svg;
#[cfg(feature = "live")]
pub mod live;
pub mod log;
pub mod map_json;
pub mod map_load;
pub mod markers;
pub mod output;
pub mod published;
pub mod replay;
pub mod ros;
pub mod sim;

pub use error::LogError;
