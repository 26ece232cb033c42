//! # pqs-live: PQS on ROS 2
//!
//! A node that localises from detection topics
//! ([`node`]) and a player that publishes a log's messages over DDS ([`play`]).
//!
//! DDS is RustDDS through `ros2-client`: pure Rust, no ROS 2 installation, and it speaks RTPS
//! with real ROS 2 nodes (Fast DDS, Cyclone DDS, Connext). Topic `/x` is the DDS topic `rt/x`
//! of type `pkg::msg::dds_::Type_`, as every ROS 2 middleware names them; the messages are the
//! serde mirrors of [`pqs_ros::msgs`], serialised as CDR.
//!
//! The frames are made by the same [`pqs_engine::Localizer`] that replays logs: each received
//! message is handed to it stamped with the message's header time, so a log played into the
//! node gives, frame for frame, what `pqs replay` computes.

pub mod node;
pub mod play;

/// How a service maps requests and replies onto DDS (the reset service's `--service-mapping`).
pub use ros2_client::ServiceMapping;

use std::net::Ipv4Addr;
use std::time::Duration;

use ros2_client::qos::{Durability, History, Liveliness, Reliability, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, QosProfile};
use rustdds::DomainParticipantBuilder;
use thiserror::Error;

use pqs_log::LogError;

/// What can stop the node or the player.
#[derive(Debug, Error)]
pub enum LiveError {
    /// The DDS participant, a topic, reader or writer could not be created.
    #[error("DDS: {0}")]
    Dds(String),
    /// A topic, node or namespace name that ROS 2 does not accept.
    #[error("invalid ROS 2 name {name:?}: {why}")]
    Name {
        /// The name as given.
        name: String,
        /// Why it is refused.
        why: String,
    },
    /// The map or the filter could not be set up, or a log could not be read.
    #[error(transparent)]
    Log(#[from] LogError),
    /// A peer did not answer in time (the player waits for the node).
    #[error("timed out: {0}")]
    Timeout(String),
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

impl LiveError {
    /// A DDS error from anything printable.
    pub fn dds(e: impl std::fmt::Debug) -> LiveError {
        LiveError::Dds(format!("{e:?}"))
    }
}

/// Where DDS may talk: the network settings shared by the node and the player.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Network {
    /// The DDS domain (`ROS_DOMAIN_ID`), 0–232.
    pub domain_id: u16,
    /// Multicast, advertised locators and discovery on 127.0.0.1 only.
    pub loopback_only: bool,
}

/// A ROS 2 context (one DDS participant) on `network`.
pub fn context(network: Network) -> Result<Context, LiveError> {
    if network.domain_id > 232 {
        return Err(LiveError::Dds(format!(
            "domain id {} is out of range (0–232)",
            network.domain_id
        )));
    }
    let mut builder = DomainParticipantBuilder::new(network.domain_id);
    if network.loopback_only {
        builder = builder
            .with_only_networks([Ipv4Addr::LOCALHOST])
            .same_host_loopback(true);
    }
    let participant = builder.build().map_err(LiveError::dds)?;
    Context::from_domain_participant(participant).map_err(LiveError::dds)
}

/// `pkg/msg/Type` as ros2-client's type name (DDS: `pkg::msg::dds_::Type_`).
pub fn message_type(full: &str) -> MessageTypeName {
    let mut parts = full.split('/');
    let package = parts.next().unwrap_or_default();
    let name = parts.next_back().unwrap_or_default();
    MessageTypeName::new(package, name)
}

/// A topic name as given on the command line (absolute `/x`, or relative to the namespace).
pub fn topic_name(name: &str) -> Result<Name, LiveError> {
    Name::parse(name).map_err(|e| LiveError::Name {
        name: name.to_owned(),
        why: format!("{e:?}"),
    })
}

/// Sensor topics as ROS 2 reads them (`rmw_qos_profile_sensor_data`): best effort, volatile,
/// keep the last 5. A best-effort reader matches both best-effort and reliable publishers.
pub fn sensor_qos(depth: usize) -> QosProfile {
    QosProfile {
        reliability: Reliability::BestEffort,
        durability: Durability::Volatile,
        history: History::KeepLast {
            depth: depth.max(1),
        },
        deadline: None,
        lifespan: None,
        liveliness: Liveliness::Automatic,
        liveliness_lease: None,
    }
}

/// Reliable, volatile, keep the last `depth` (ROS 2's default QoS has depth 10): state topics,
/// commands, and inputs when nothing may be lost.
pub fn reliable_qos(depth: usize) -> QosProfile {
    QosProfile {
        reliability: Reliability::Reliable {
            when_full: WhenFull::Wait(Duration::from_millis(100)),
        },
        ..sensor_qos(depth)
    }
}

/// A latched state topic: reliable, transient local, keep the last 1, so a late joiner gets
/// the last value.
pub fn latched_qos() -> QosProfile {
    QosProfile {
        durability: Durability::TransientLocal,
        ..reliable_qos(1)
    }
}

/// Nanoseconds since the Unix epoch now (0 if the clock is before it).
pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// The DDS topic of `topic` (ROS name) of ROS type `type_name`.
fn ros_topic(
    node: &mut ros2_client::Node,
    topic: &str,
    type_name: &str,
    qos: &QosProfile,
) -> Result<rustdds::Topic, LiveError> {
    node.create_topic(&topic_name(topic)?, message_type(type_name), qos)
        .map_err(LiveError::dds)
}

/// A subscription to `topic` (ROS name) of ROS type `type_name`.
pub(crate) fn subscribe<M: serde::de::DeserializeOwned + 'static>(
    node: &mut ros2_client::Node,
    topic: &str,
    type_name: &str,
    qos: QosProfile,
) -> Result<ros2_client::Subscription<M>, LiveError> {
    let t = ros_topic(node, topic, type_name, &qos)?;
    node.create_subscription::<M>(&t, Some(qos))
        .map_err(LiveError::dds)
}

/// A publisher on `topic` (ROS name) of ROS type `type_name`.
pub(crate) fn advertise<M: serde::Serialize>(
    node: &mut ros2_client::Node,
    topic: &str,
    type_name: &str,
    qos: QosProfile,
) -> Result<ros2_client::Publisher<M>, LiveError> {
    let t = ros_topic(node, topic, type_name, &qos)?;
    node.create_publisher::<M>(&t, Some(qos))
        .map_err(LiveError::dds)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_and_topic_names() {
        assert_eq!(
            message_type("vision_msgs/msg/Detection2DArray").dds_msg_type(),
            "vision_msgs::msg::dds_::Detection2DArray_"
        );
        assert!(topic_name("/pqs/region").is_ok());
        assert!(topic_name("detections").is_ok());
        assert!(topic_name("/bad//name").is_err());
    }
}
