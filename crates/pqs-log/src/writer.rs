//! MCAP writing with ROS 2 conventions: profile `ros2`, `ros2msg` schemas, CDR messages, zstd
//! chunks and a full summary (index) so Foxglove, `ros2 bag` and `mcap-ros2-support` read it.

use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};

use mcap::records::MessageHeader;
use serde::Serialize;

use crate::error::LogError;
use crate::reader::{ChannelInfo, LogRecord};
use pqs_ros::{encode, schema};

/// Chunk size before compression, bytes (rosbag2's MCAP default is 768 KiB too).
pub const CHUNK_SIZE: u64 = 768 * 1024;

/// A reliable, transient-local publisher's QoS as rosbag2 records it (the integer form of its
/// `rosbag2-talker.mcap` test log: durability 1 = transient local, limits unbounded).
const TRANSIENT_LOCAL_QOS: &str = "- history: 3
  depth: 0
  reliability: 1
  durability: 1
  deadline:
    sec: 2147483647
    nsec: 4294967295
  lifespan:
    sec: 2147483647
    nsec: 4294967295
  liveliness: 1
  liveliness_lease_duration:
    sec: 2147483647
    nsec: 4294967295
  avoid_ros_namespace_conventions: false
";

/// Writes a ROS 2 MCAP log.
pub struct LogWriter<W: Write + Seek> {
    writer: mcap::Writer<W>,
    /// (topic, type, channel id): a handful, searched without allocating a key.
    channels: Vec<(String, String, u16)>,
    /// Per channel, the next sequence number.
    sequences: HashMap<u16, u32>,
    /// Input channel id → output channel id, for copied logs.
    copied: HashMap<u16, u16>,
}

/// The id of channel `topic` of type `type_name` among `(topic, type, id)` entries: a handful,
/// searched without allocating a key.
pub(crate) fn channel_id(
    channels: &[(String, String, u16)],
    topic: &str,
    type_name: &str,
) -> Option<u16> {
    channels
        .iter()
        .find(|(t, ty, _)| t == topic && ty == type_name)
        .map(|&(_, _, id)| id)
}

fn write_error(e: mcap::McapError) -> LogError {
    LogError::Write(e)
}

impl<W: Write + Seek> LogWriter<W> {
    /// A log on `w`, zstd-compressed chunks, written by `library` (e.g. `pqs 0.1.0`).
    pub fn new(w: W, library: &str) -> Result<Self, LogError> {
        Self::with_options(w, library, mcap::WriteOptions::new())
    }

    /// As [`Self::new`], compressing on the calling thread only (for a writer that has a thread
    /// of its own: zstd's workers would only add locking to every small write).
    pub fn single_threaded(w: W, library: &str) -> Result<Self, LogError> {
        Self::with_options(w, library, mcap::WriteOptions::new().compression_threads(0))
    }

    fn with_options(w: W, library: &str, options: mcap::WriteOptions) -> Result<Self, LogError> {
        let writer = options
            .profile("ros2")
            .library(library)
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(1)
            .chunk_size(Some(CHUNK_SIZE))
            .create(w)
            .map_err(write_error)?;
        Ok(LogWriter {
            writer,
            channels: Vec::new(),
            sequences: HashMap::new(),
            copied: HashMap::new(),
        })
    }

    /// The channel for `topic` of ROS type `type_name` (`pkg/msg/Type`), added on first use.
    pub fn channel(&mut self, topic: &str, type_name: &str) -> Result<u16, LogError> {
        // Looked up before the schema text is composed: callers ask once per message.
        if let Some(id) = self.existing(topic, type_name) {
            return Ok(id);
        }
        let text = schema::full_text(type_name);
        self.channel_with_schema(topic, type_name, &text)
    }

    fn existing(&self, topic: &str, type_name: &str) -> Option<u16> {
        channel_id(&self.channels, topic, type_name)
    }

    /// The channel for `topic` with an explicit schema text (another layout of the type).
    pub fn channel_with_schema(
        &mut self,
        topic: &str,
        type_name: &str,
        text: &str,
    ) -> Result<u16, LogError> {
        self.add_channel(topic, type_name, text, &BTreeMap::new())
    }

    /// As [`Self::channel`], for a latched topic (`/tf_static`): the channel says its
    /// publisher offered transient-local durability, in rosbag2's `offered_qos_profiles`, so
    /// `ros2 bag play` republishes it to late subscribers.
    pub fn latched_channel(&mut self, topic: &str, type_name: &str) -> Result<u16, LogError> {
        let qos = BTreeMap::from([(
            "offered_qos_profiles".to_owned(),
            TRANSIENT_LOCAL_QOS.to_owned(),
        )]);
        self.add_channel(topic, type_name, &schema::full_text(type_name), &qos)
    }

    fn add_channel(
        &mut self,
        topic: &str,
        type_name: &str,
        text: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<u16, LogError> {
        if let Some(id) = self.existing(topic, type_name) {
            return Ok(id);
        }
        let schema_id = self
            .writer
            .add_schema(type_name, "ros2msg", text.as_bytes())
            .map_err(write_error)?;
        let id = self
            .writer
            .add_channel(schema_id, topic, "cdr", metadata)
            .map_err(write_error)?;
        self.channels
            .push((topic.to_owned(), type_name.to_owned(), id));
        Ok(id)
    }

    /// Writes `message` on `channel` at `time_ns` (log and publish time).
    pub fn write<T: Serialize>(
        &mut self,
        channel: u16,
        time_ns: u64,
        message: &T,
    ) -> Result<(), LogError> {
        let data = encode(message);
        let sequence = self.next_sequence(channel);
        self.raw(channel, sequence, time_ns, time_ns, &data)
    }

    fn next_sequence(&mut self, channel: u16) -> u32 {
        let s = self.sequences.entry(channel).or_insert(0);
        *s = s.wrapping_add(1);
        *s
    }

    /// Writes an already encoded message on `channel_id` with the given sequence number.
    pub(crate) fn raw(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), LogError> {
        self.writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id,
                    sequence,
                    log_time,
                    publish_time,
                },
                data,
            )
            .map_err(write_error)
    }

    /// Copies a message of an input log unchanged (its channel and schema copied on first use).
    pub fn copy(
        &mut self,
        channel: &ChannelInfo,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), LogError> {
        let id = self.copied_channel(channel)?;
        self.raw(id, sequence, log_time, publish_time, data)
    }

    /// The output channel copying input channel `channel` (and its schema), added on first use.
    pub(crate) fn copied_channel(&mut self, channel: &ChannelInfo) -> Result<u16, LogError> {
        Ok(match self.copied.get(&channel.id) {
            Some(&id) => id,
            None => {
                let schema_id = if channel.schema_id == 0 {
                    0
                } else {
                    self.writer
                        .add_schema(
                            &channel.schema_name,
                            &channel.schema_encoding,
                            &channel.schema_data,
                        )
                        .map_err(write_error)?
                };
                let id = self
                    .writer
                    .add_channel(
                        schema_id,
                        &channel.topic,
                        &channel.message_encoding,
                        &channel.metadata,
                    )
                    .map_err(write_error)?;
                self.copied.insert(channel.id, id);
                id
            }
        })
    }

    /// Copies a record of an input log unchanged: a message (as [`Self::copy`]), an attachment
    /// (its log time also its creation time) or a metadata record. A
    /// [`LogRecord::Channel`] writes nothing: a channel is copied with its first message.
    pub fn copy_record(&mut self, record: &LogRecord<'_>) -> Result<(), LogError> {
        match record {
            LogRecord::Message {
                channel,
                sequence,
                log_time,
                publish_time,
                data,
            } => self.copy(channel, *sequence, *log_time, *publish_time, data),
            LogRecord::Attachment {
                name,
                media_type,
                log_time,
                data,
                ..
            } => self.attach(name, media_type, *log_time, data),
            LogRecord::Metadata(m) => self.metadata(&m.name, m.metadata.clone()),
            LogRecord::Channel(_) => Ok(()),
        }
    }

    /// Adds an attachment (e.g. the map the log was simulated on).
    pub fn attach(
        &mut self,
        name: &str,
        media_type: &str,
        time_ns: u64,
        data: &[u8],
    ) -> Result<(), LogError> {
        self.writer
            .attach(&mcap::Attachment {
                log_time: time_ns,
                create_time: time_ns,
                name: name.to_owned(),
                media_type: media_type.to_owned(),
                data: std::borrow::Cow::Borrowed(data),
            })
            .map_err(write_error)
    }

    /// Adds a metadata record.
    pub fn metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), LogError> {
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: name.to_owned(),
                metadata: entries,
            })
            .map_err(write_error)
    }

    /// Writes the summary and the end of the file; returns the underlying writer.
    pub fn finish(mut self) -> Result<W, LogError> {
        self.writer.finish().map_err(write_error)?;
        Ok(self.writer.into_inner())
    }
}
