//! The error type of the log library.

use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong reading, writing or replaying a log.
#[derive(Debug, Error)]
pub enum LogError {
    /// The source could not be read.
    #[error("read failed at byte {offset}")]
    Read {
        /// Bytes read before the failure.
        offset: u64,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file ends in the middle of a record.
    #[error("the MCAP file is truncated: it ends at byte {offset} in the middle of a record")]
    Truncated {
        /// Bytes read.
        offset: u64,
    },
    /// The file is not an MCAP file at all (empty, or another kind of file).
    #[error("not an MCAP file: {reason}")]
    NotMcap {
        /// Why: empty, or which bytes it starts with.
        reason: String,
    },
    /// A record that does not parse, a bad CRC, a bad magic at the end.
    #[error("the MCAP file is corrupt near byte {offset}: {message}")]
    Corrupt {
        /// Bytes read when the fault was found.
        offset: u64,
        /// What was wrong.
        message: String,
    },
    /// The MCAP writer failed.
    #[error("writing the MCAP file failed")]
    Write(#[source] mcap::McapError),
    /// A simulated image for a log started without image channels (a simulator bug).
    #[error("simulated images, but the log was started without image channels")]
    NoImageChannels,
    /// A file that cannot be opened, read or written.
    #[error("cannot {action} {}", path.display())]
    File {
        /// What was being done: `open`, `read map`, `read models`, `write`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A directory where a log was expected.
    #[error("cannot open {}: it is a directory, not a log", path.display())]
    Directory {
        /// The directory.
        path: PathBuf,
    },
    /// An output path that names no file.
    #[error("{} is not a file name", path.display())]
    NotAFileName {
        /// The path.
        path: PathBuf,
    },
    /// A map file that does not load.
    #[error("{}", path.display())]
    MapFile {
        /// The file.
        path: PathBuf,
        /// Why.
        source: roc_core::MapError,
    },
    /// A map file whose regions cannot be derived.
    #[error("{}: cannot derive regions", path.display())]
    DeriveFile {
        /// The file.
        path: PathBuf,
        /// Why.
        source: roc_core::DeriveError,
    },
    /// A file that is not models saved by `pqs fit`.
    #[error("{}: not a models file", path.display())]
    ModelsFile {
        /// The file.
        path: PathBuf,
        /// Why it does not parse.
        source: serde_json::Error,
    },
    /// No channel of the wanted type.
    #[error("{what}")]
    MissingTopic {
        /// The whole message, listing the topics present.
        what: String,
    },
    /// The log stores no map before its first detection and none was given.
    #[error(
        "the log stores no map before its first detection (no pqs_map.toml attachment): pass --map MAP"
    )]
    NoMap,
    /// The map stored in the log does not load.
    #[error("the map stored in the log does not load")]
    Map(#[from] roc_core::MapError),
    /// The map's regions could not be derived (a resolution too fine, nothing co-observable).
    #[error("deriving the map's regions failed")]
    Derive(#[source] roc_core::DeriveError),
    /// The localiser could not be set up (models that do not fit the map, or none for a mode
    /// that needs them).
    #[error(transparent)]
    Engine(#[from] pqs_engine::EngineError),
    /// The log does not hold what learning a map needs.
    #[cfg(feature = "learn")]
    #[error(transparent)]
    Learn(#[from] pqs_learn::LearnError),
}

/// An error and its causes as one line, outermost first, joined by `: ` (what `pqs` prints
/// after `error: `, and what Python's exceptions say).
pub fn error_line(e: &(dyn std::error::Error + 'static)) -> String {
    let mut line = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        line.push_str(": ");
        line.push_str(&c.to_string());
        cause = c.source();
    }
    line
}

impl LogError {
    /// Whether this is damage to a log of the right kind (a truncated or corrupt file, a
    /// failed read, a message that does not decode): the frames read before it are good and
    /// worth reporting. A file that is no MCAP, a missing topic, map or models, or a log that
    /// cannot teach a map is not damage: nothing was read that could be reported.
    pub fn is_damage(&self) -> bool {
        match self {
            LogError::NotMcap { .. }
            | LogError::MissingTopic { .. }
            | LogError::NoMap
            | LogError::Map(_)
            | LogError::Derive(_)
            | LogError::Engine(_)
            | LogError::File { .. }
            | LogError::Directory { .. }
            | LogError::NotAFileName { .. }
            | LogError::MapFile { .. }
            | LogError::DeriveFile { .. }
            | LogError::ModelsFile { .. } => false,
            #[cfg(feature = "learn")]
            LogError::Learn(_) => false,
            LogError::Read { .. }
            | LogError::Truncated { .. }
            | LogError::Corrupt { .. }
            | LogError::Write(_)
            | LogError::NoImageChannels => true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::LogError;

    /// The CLI tabulated the frames before a fault and Python raised them with the error: a
    /// file that is no MCAP was damage to one and not to the other.
    #[test]
    fn not_mcap_is_no_damage_but_truncation_is() {
        let not_mcap = LogError::NotMcap {
            reason: "empty".into(),
        };
        assert!(!not_mcap.is_damage());
        assert!(!LogError::NoMap.is_damage());
        assert!(LogError::Truncated { offset: 10 }.is_damage());
    }
}
