//! MCAP logs: streaming reader, ROS 2 writer, the topics PQS uses.

pub mod reader;
pub mod topics;
pub mod writer;

pub use reader::{ChannelInfo, LogReader, LogRecord};
pub use writer::LogWriter;

/// Name of the attachment holding the map a log was simulated on.
pub const MAP_ATTACHMENT: &str = "pqs_map.toml";

/// Media type of the map attachment.
pub const MAP_MEDIA_TYPE: &str = "application/toml";
