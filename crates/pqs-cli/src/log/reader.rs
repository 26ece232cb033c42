//! Streaming MCAP reading: one record at a time, memory bounded by the largest chunk.

use std::collections::HashMap;
use std::io::Read;
use std::sync::Arc;

use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::error::LogError;

/// A channel of the log with its schema.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// Channel id in the file.
    pub id: u16,
    /// Topic name.
    pub topic: String,
    /// Message encoding (`cdr` for ROS 2).
    pub message_encoding: String,
    /// Channel metadata (rosbag2 stores QoS profiles here).
    pub metadata: std::collections::BTreeMap<String, String>,
    /// Schema id (0: none).
    pub schema_id: u16,
    /// Schema name (`pkg/msg/Type`), empty without a schema.
    pub schema_name: String,
    /// Schema encoding (`ros2msg` for ROS 2).
    pub schema_encoding: String,
    /// Schema text.
    pub schema_data: Arc<[u8]>,
}

/// What the reader yields.
#[derive(Debug)]
pub enum LogRecord<'a> {
    /// A channel seen for the first time (its schema already known).
    Channel(Arc<ChannelInfo>),
    /// A message.
    Message {
        /// Its channel.
        channel: Arc<ChannelInfo>,
        /// Sequence number.
        sequence: u32,
        /// Log time, ns.
        log_time: u64,
        /// Publish time, ns.
        publish_time: u64,
        /// The serialised message.
        data: &'a [u8],
    },
    /// An attachment.
    Attachment {
        /// Log time, ns.
        log_time: u64,
        /// Creation time, ns.
        create_time: u64,
        /// File name.
        name: String,
        /// Media type.
        media_type: String,
        /// Content.
        data: &'a [u8],
    },
    /// A metadata record.
    Metadata(mcap::records::Metadata),
}

/// Reads an MCAP stream record by record.
pub struct LogReader<R> {
    source: R,
    reader: LinearReader,
    schemas: HashMap<u16, (String, String, Arc<[u8]>)>,
    channels: HashMap<u16, Arc<ChannelInfo>>,
    pending_channel: Option<Arc<ChannelInfo>>,
    record: Vec<u8>,
    last_opcode: u8,
    bytes_read: u64,
    done: bool,
}

/// Records longer than this are refused (a corrupt length field must not allocate gigabytes).
const RECORD_LIMIT: usize = 1 << 30;

/// channel id, sequence, log time, publish time.
const MESSAGE_HEADER_LEN: usize = 2 + 4 + 8 + 8;

impl<R: Read> LogReader<R> {
    /// A reader over `source` (a file, ideally behind no extra buffer: reads are chunk-sized).
    pub fn new(source: R) -> Self {
        let options = LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(RECORD_LIMIT);
        LogReader {
            source,
            reader: LinearReader::new_with_options(options),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            pending_channel: None,
            record: Vec::new(),
            last_opcode: 0,
            bytes_read: 0,
            done: false,
        }
    }

    /// Bytes read from the source so far (the offset errors are reported at).
    pub fn bytes_read(&self) -> u64 {
        self.bytes_read
    }

    /// The channels seen so far.
    pub fn channels(&self) -> impl Iterator<Item = &Arc<ChannelInfo>> {
        self.channels.values()
    }

    /// The next record, `None` at the end of the file. After an error it yields nothing more.
    pub fn next_record(&mut self) -> Option<Result<LogRecord<'_>, LogError>> {
        if let Some(channel) = self.pending_channel.take() {
            return Some(Ok(LogRecord::Channel(channel)));
        }
        loop {
            if self.done {
                return None;
            }
            // Copy the record out of the reader's buffer: the reader must be free to read on
            // while the caller holds the record.
            let opcode = match self.reader.next_event() {
                None => {
                    self.done = true;
                    return None;
                }
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(corrupt(&e, self.bytes_read)));
                }
                Some(Ok(LinearReadEvent::ReadRequest(n))) => {
                    let buf = self.reader.insert(n);
                    match read_some(&mut self.source, buf) {
                        Ok(read) => {
                            self.bytes_read += read as u64;
                            self.reader.notify_read(read);
                        }
                        Err(e) => {
                            self.done = true;
                            return Some(Err(LogError::Read {
                                offset: self.bytes_read,
                                source: e,
                            }));
                        }
                    }
                    continue;
                }
                Some(Ok(LinearReadEvent::Record { data, opcode })) => {
                    self.record.clear();
                    self.record.extend_from_slice(data);
                    opcode
                }
            };
            match self.handle(opcode) {
                Ok(true) => break,
                Ok(false) => {
                    if let Some(channel) = self.pending_channel.take() {
                        return Some(Ok(LogRecord::Channel(channel)));
                    }
                }
                Err(e) => {
                    self.done = true;
                    return Some(Err(e));
                }
            }
        }
        Some(self.yield_record())
    }

    /// Books schemas and channels; true when the record in `self.record` is for the caller.
    fn handle(&mut self, opcode: u8) -> Result<bool, LogError> {
        let offset = self.bytes_read;
        let bad = |message: String| LogError::Corrupt { offset, message };
        match opcode {
            mcap::records::op::SCHEMA => {
                let Record::Schema { header, data } =
                    mcap::parse_record(opcode, &self.record).map_err(|e| bad(e.to_string()))?
                else {
                    return Ok(false);
                };
                self.schemas.insert(
                    header.id,
                    (header.name, header.encoding, Arc::from(data.as_ref())),
                );
                Ok(false)
            }
            mcap::records::op::CHANNEL => {
                let Record::Channel(c) =
                    mcap::parse_record(opcode, &self.record).map_err(|e| bad(e.to_string()))?
                else {
                    return Ok(false);
                };
                if self.channels.contains_key(&c.id) {
                    return Ok(false);
                }
                let (schema_name, schema_encoding, schema_data) = match self
                    .schemas
                    .get(&c.schema_id)
                {
                    Some((n, e, d)) => (n.clone(), e.clone(), d.clone()),
                    None if c.schema_id == 0 => (String::new(), String::new(), Arc::from(&[][..])),
                    None => {
                        return Err(bad(format!(
                            "channel {} ({}) names unknown schema {}",
                            c.id, c.topic, c.schema_id
                        )));
                    }
                };
                let info = Arc::new(ChannelInfo {
                    id: c.id,
                    topic: c.topic,
                    message_encoding: c.message_encoding,
                    metadata: c.metadata,
                    schema_id: c.schema_id,
                    schema_name,
                    schema_encoding,
                    schema_data,
                });
                self.channels.insert(info.id, info.clone());
                self.pending_channel = Some(info);
                Ok(false)
            }
            mcap::records::op::MESSAGE => {
                if self.record.len() < MESSAGE_HEADER_LEN {
                    return Err(bad("message record shorter than its header".into()));
                }
                let channel = u16::from_le_bytes([self.record[0], self.record[1]]);
                if !self.channels.contains_key(&channel) {
                    return Err(bad(format!("message on unknown channel {channel}")));
                }
                self.last_opcode = opcode;
                Ok(true)
            }
            mcap::records::op::ATTACHMENT | mcap::records::op::METADATA => {
                mcap::parse_record(opcode, &self.record).map_err(|e| bad(e.to_string()))?;
                self.last_opcode = opcode;
                Ok(true)
            }
            _ => Ok(false),
        }
    }

    fn yield_record(&self) -> Result<LogRecord<'_>, LogError> {
        let offset = self.bytes_read;
        if self.last_opcode == mcap::records::op::MESSAGE {
            // The fixed header by hand: the generic parser costs more than the rest of a frame.
            let r = &self.record;
            let u64_at = |i: usize| {
                let mut b = [0u8; 8];
                b.copy_from_slice(&r[i..i + 8]);
                u64::from_le_bytes(b)
            };
            let channel_id = u16::from_le_bytes([r[0], r[1]]);
            return Ok(LogRecord::Message {
                // `handle` checked the length and the channel.
                channel: self.channels[&channel_id].clone(),
                sequence: u32::from_le_bytes([r[2], r[3], r[4], r[5]]),
                log_time: u64_at(6),
                publish_time: u64_at(14),
                data: &r[MESSAGE_HEADER_LEN..],
            });
        }
        let record =
            mcap::parse_record(self.last_opcode, &self.record).map_err(|e| LogError::Corrupt {
                offset,
                message: e.to_string(),
            })?;
        Ok(match record {
            Record::Attachment { header, data, .. } => {
                // log time, create time, name, media type, data length, data, CRC.
                let start = 16 + 4 + header.name.len() + 4 + header.media_type.len() + 8;
                let end = start + data.len();
                LogRecord::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data: self.record.get(start..end).unwrap_or(&[]),
                }
            }
            Record::Metadata(m) => LogRecord::Metadata(m),
            _ => {
                return Err(LogError::Corrupt {
                    offset,
                    message: "unexpected record".into(),
                });
            }
        })
    }
}

fn corrupt(e: &mcap::McapError, offset: u64) -> LogError {
    match e {
        mcap::McapError::UnexpectedEof => LogError::Truncated { offset },
        other => LogError::Corrupt {
            offset,
            message: other.to_string(),
        },
    }
}

/// One read, retried on `Interrupted`.
fn read_some<R: Read>(source: &mut R, buf: &mut [u8]) -> std::io::Result<usize> {
    loop {
        match source.read(buf) {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            other => return other,
        }
    }
}
