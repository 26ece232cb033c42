//! # pqs-log: ROS 2 MCAP logs
//!
//! A streaming reader ([`LogReader`], memory bounded by the largest chunk), a ROS 2 writer
//! ([`LogWriter`], or [`BackgroundWriter`] on a thread of its own), the annotated log of a replay
//! ([`annotate`]), the replay of a log through the localisation engine ([`replay`]) and, with
//! feature `learn`, a log read as a recording to learn a map from ([`learn`]). One error type,
//! [`LogError`].

pub mod annotate;
pub mod background;
mod chunk;
pub mod error;
pub mod files;
#[cfg(feature = "learn")]
pub mod learn;
pub mod mounting;
pub mod progress;
pub mod reader;
pub mod replay;
pub mod writer;

pub use background::BackgroundWriter;
pub use error::LogError;
pub use reader::{ChannelInfo, LogReader, LogRecord};
pub use writer::LogWriter;

/// The library string written into logs.
pub const LIBRARY: &str = concat!("pqs ", env!("CARGO_PKG_VERSION"));

/// Name of the attachment holding the map a log was simulated on.
pub const MAP_ATTACHMENT: &str = "pqs_map.toml";

/// Name of the metadata record holding a simulation's settings (seed, runs, duration, the map's
/// name and the relations and resolution of the regions its true region ids name).
pub const SIMULATION_METADATA: &str = "pqs_simulation";

/// Media type of the map attachment.
pub const MAP_MEDIA_TYPE: &str = "application/toml";
