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
    #[error("the MCAP file is corrupt near byte {offset}")]
    Corrupt {
        /// Bytes read when the fault was found.
        offset: u64,
        /// What was wrong.
        source: Corruption,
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
    #[error("{wanted}; it contains {}", topic_list(present))]
    MissingTopic {
        /// What the replay looked for.
        wanted: WantedTopic,
        /// The topics the log has, each with its schema name (empty: none), sorted.
        present: Vec<(String, String)>,
    },
    /// A topic the user named is of another message type than its flag reads.
    #[error("topic {topic} is {found}, not the {wanted} its flag asks for")]
    NamedTopicType {
        /// The topic named.
        topic: String,
        /// Its schema name (or why its schema could not be read).
        found: String,
        /// The message type the flag reads.
        wanted: &'static str,
    },
    /// A log that does not hold what learning a map from it needs.
    #[cfg(feature = "learn")]
    #[error("{0}")]
    LearnInput(MissingLearnInput),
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

/// What is wrong with a corrupt MCAP file ([`LogError::Corrupt`]).
#[derive(Debug, Error)]
pub enum Corruption {
    /// A message record shorter than its fixed header.
    #[error("message record shorter than its header")]
    ShortMessage,
    /// A message on a channel no earlier record defined.
    #[error("message on unknown channel {channel}")]
    UnknownChannel {
        /// The channel id.
        channel: u16,
    },
    /// A channel whose schema id no earlier record defined.
    #[error("channel {channel} ({topic}) names unknown schema {schema}")]
    UnknownSchema {
        /// The channel id.
        channel: u16,
        /// The channel's topic.
        topic: String,
        /// The schema id it names.
        schema: u16,
    },
    /// A fault the MCAP reader found (a record that does not parse, a bad CRC, a bad magic).
    #[error(transparent)]
    Mcap(#[from] mcap::McapError),
}

/// The topic a replay looked for and did not find ([`LogError::MissingTopic`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum WantedTopic {
    /// A colour image topic to segment (`--from-images`).
    ImagesToSegment,
    /// The topic the user named.
    Named(String),
    /// Any detection topic, or else a colour image topic.
    Detections,
}

impl std::fmt::Display for WantedTopic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use pqs_ros::{msgs::IMAGE_TYPE, topics::DETECTIONS_TYPE};
        match self {
            WantedTopic::ImagesToSegment => {
                write!(f, "the log has no colour {IMAGE_TYPE} topic to segment")
            }
            WantedTopic::Named(topic) => write!(f, "the log has no topic {topic}"),
            WantedTopic::Detections => write!(
                f,
                "the log has no {DETECTIONS_TYPE} topic (nor colour {IMAGE_TYPE} topic)"
            ),
        }
    }
}

/// `topic (schema), …`, or `no topics`.
fn topic_list(present: &[(String, String)]) -> String {
    if present.is_empty() {
        return "no topics".to_owned();
    }
    present
        .iter()
        .map(|(t, ty)| format!("{t} ({})", if ty.is_empty() { "no schema" } else { ty }))
        .collect::<Vec<_>>()
        .join(", ")
}

/// What a log lacks for learning a map from it ([`LogError::LearnInput`]).
#[cfg(feature = "learn")]
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum MissingLearnInput {
    /// No channel of detections.
    #[error(
        "no detections: the log has no {} topic (pass --detections-topic)",
        pqs_ros::topics::DETECTIONS_TYPE
    )]
    DetectionsTopic,
    /// A detection channel without messages.
    #[error("no detections: the detection topic has no messages")]
    DetectionMessages,
    /// No channel of odometry.
    #[error(
        "no odometry: the log has no {} topic, and the learner chains its views by odometry (pass --odometry-topic)",
        pqs_ros::topics::ODOMETRY_TYPE
    )]
    OdometryTopic,
    /// An odometry channel none of whose messages decode.
    #[error(
        "no usable odometry: none of the {messages} messages on {topic} decodes as {}",
        pqs_ros::topics::ODOMETRY_TYPE
    )]
    UsableOdometry {
        /// The odometry topic.
        topic: String,
        /// Its messages, none decodable.
        messages: u64,
    },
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
            | LogError::NamedTopicType { .. }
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
            LogError::Learn(_) | LogError::LearnInput(_) => false,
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
    use super::{Corruption, LogError, WantedTopic, error_line};

    /// The message a user saw before the variant held structure instead of text.
    #[test]
    fn missing_topic_names_the_wanted_topic_and_lists_those_present() {
        let e = LogError::MissingTopic {
            wanted: WantedTopic::Named("/det".into()),
            present: vec![
                ("/a".into(), "std_msgs/msg/String".into()),
                ("/b".into(), String::new()),
            ],
        };
        assert_eq!(
            e.to_string(),
            "the log has no topic /det; it contains /a (std_msgs/msg/String), /b (no schema)"
        );
        let none = LogError::MissingTopic {
            wanted: WantedTopic::Detections,
            present: Vec::new(),
        };
        assert!(none.to_string().ends_with("; it contains no topics"));
    }

    /// A corrupt record kept only the text of the MCAP reader's error, dropping its source.
    #[test]
    fn corrupt_record_keeps_the_mcap_error_as_its_source() {
        let e = LogError::Corrupt {
            offset: 7,
            source: Corruption::Mcap(mcap::McapError::BadFooter),
        };
        assert!(matches!(
            std::error::Error::source(&e).and_then(|s| s.downcast_ref::<Corruption>()),
            Some(Corruption::Mcap(mcap::McapError::BadFooter))
        ));
        assert_eq!(
            error_line(&e),
            "the MCAP file is corrupt near byte 7: Footer record couldn't be found at the end of the file, before the magic bytes"
        );
    }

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
