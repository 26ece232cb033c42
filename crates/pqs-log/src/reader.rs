//! Streaming MCAP reading: one record at a time, memory bounded by the largest chunk.

use std::collections::HashMap;
use std::io::Read;
use std::sync::Arc;

use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::error::{Corruption, LogError};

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

/// Schemas and channels seen so far: what turns raw records into [`LogRecord`]s.
#[derive(Default)]
struct Books {
    schemas: HashMap<u16, (String, String, Arc<[u8]>)>,
    channels: HashMap<u16, Arc<ChannelInfo>>,
}

impl Books {
    /// The record `data` of `opcode` as the caller sees it; `None` for records only booked
    /// (schemas, repeated channels) or not of interest (indexes, statistics, chunks' framing).
    fn interpret<'a>(
        &mut self,
        opcode: u8,
        data: &'a [u8],
        offset: u64,
    ) -> Result<Option<LogRecord<'a>>, LogError> {
        let bad = |source: Corruption| LogError::Corrupt { offset, source };
        match opcode {
            op::MESSAGE => {
                if data.len() < MESSAGE_HEADER_LEN {
                    return Err(bad(Corruption::ShortMessage));
                }
                // The fixed header by hand: the generic parser costs more than the rest of a
                // frame.
                let u64_at = |i: usize| {
                    let mut b = [0u8; 8];
                    b.copy_from_slice(&data[i..i + 8]);
                    u64::from_le_bytes(b)
                };
                let channel_id = u16::from_le_bytes([data[0], data[1]]);
                let Some(channel) = self.channels.get(&channel_id) else {
                    return Err(bad(Corruption::UnknownChannel {
                        channel: channel_id,
                    }));
                };
                Ok(Some(LogRecord::Message {
                    channel: channel.clone(),
                    sequence: u32::from_le_bytes([data[2], data[3], data[4], data[5]]),
                    log_time: u64_at(6),
                    publish_time: u64_at(14),
                    data: &data[MESSAGE_HEADER_LEN..],
                }))
            }
            op::SCHEMA => {
                if let Record::Schema { header, data } =
                    mcap::parse_record(opcode, data).map_err(|e| bad(e.into()))?
                {
                    self.schemas.insert(
                        header.id,
                        (header.name, header.encoding, Arc::from(data.as_ref())),
                    );
                }
                Ok(None)
            }
            op::CHANNEL => {
                let Record::Channel(c) =
                    mcap::parse_record(opcode, data).map_err(|e| bad(e.into()))?
                else {
                    return Ok(None);
                };
                if self.channels.contains_key(&c.id) {
                    return Ok(None);
                }
                let (schema_name, schema_encoding, schema_data) = match self
                    .schemas
                    .get(&c.schema_id)
                {
                    Some((n, e, d)) => (n.clone(), e.clone(), d.clone()),
                    None if c.schema_id == 0 => (String::new(), String::new(), Arc::from(&[][..])),
                    None => {
                        return Err(bad(Corruption::UnknownSchema {
                            channel: c.id,
                            topic: c.topic,
                            schema: c.schema_id,
                        }));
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
                Ok(Some(LogRecord::Channel(info)))
            }
            op::ATTACHMENT => {
                let Record::Attachment {
                    header, data: body, ..
                } = mcap::parse_record(opcode, data).map_err(|e| bad(e.into()))?
                else {
                    return Ok(None);
                };
                // log time, create time, name, media type, data length, data, CRC.
                let start = 16 + 4 + header.name.len() + 4 + header.media_type.len() + 8;
                let end = start + body.len();
                Ok(Some(LogRecord::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data: data.get(start..end).unwrap_or(&[]),
                }))
            }
            op::METADATA => match mcap::parse_record(opcode, data).map_err(|e| bad(e.into()))? {
                Record::Metadata(m) => Ok(Some(LogRecord::Metadata(m))),
                _ => Ok(None),
            },
            _ => Ok(None),
        }
    }
}

/// Reads an MCAP stream record by record.
pub struct LogReader<R> {
    source: R,
    reader: LinearReader,
    books: Books,
    /// [`LogReader::next_record`]'s copy of the current record, and its opcode.
    record: Vec<u8>,
    opcode: u8,
    bytes_read: u64,
    /// The file's first bytes (up to 8), shown when they are not the MCAP magic.
    first_bytes: Vec<u8>,
    /// A record has been read: the start magic was right.
    started: bool,
    done: bool,
}

/// Records longer than this are refused (a corrupt length field must not allocate gigabytes).
const RECORD_LIMIT: usize = 1 << 30;

/// channel id, sequence, log time, publish time.
const MESSAGE_HEADER_LEN: usize = 2 + 4 + 8 + 8;

/// What the reader must do next.
enum Next {
    /// A record is in the reader's buffer.
    Record,
    /// The end of the file.
    End,
}

impl<R: Read> LogReader<R> {
    /// A reader over `source` (a file, ideally behind no extra buffer: reads are chunk-sized).
    pub fn new(source: R) -> Self {
        let options = LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(RECORD_LIMIT);
        LogReader {
            source,
            reader: LinearReader::new_with_options(options),
            books: Books::default(),
            record: Vec::new(),
            opcode: 0,
            bytes_read: 0,
            first_bytes: Vec::new(),
            started: false,
            done: false,
        }
    }

    /// Bytes read from the source so far (the offset errors are reported at).
    pub fn bytes_read(&self) -> u64 {
        self.bytes_read
    }

    /// The channels seen so far.
    pub fn channels(&self) -> impl Iterator<Item = &Arc<ChannelInfo>> {
        self.books.channels.values()
    }

    /// The error of a reader fault: a bad magic before the first 8 bytes were taken means the
    /// file is of another kind, not a damaged log.
    fn fault(&self, e: mcap::McapError) -> LogError {
        if matches!(e, mcap::McapError::BadMagic) && !self.started {
            let shown: String = self
                .first_bytes
                .iter()
                .take(8)
                .map(|b| format!("{b:02x}"))
                .collect::<Vec<_>>()
                .join(" ");
            return LogError::NotMcap {
                reason: format!(
                    "it starts with bytes {shown}, not the MCAP magic 89 4d 43 41 50 30 0d 0a"
                ),
            };
        }
        corrupt(e, self.bytes_read)
    }

    fn fill(&mut self, n: usize) -> Result<(), LogError> {
        let buf = self.reader.insert(n);
        match read_some(&mut self.source, buf) {
            Ok(read) => {
                if self.first_bytes.len() < 8 {
                    let take = read.min(8 - self.first_bytes.len());
                    self.first_bytes.extend_from_slice(&buf[..take]);
                }
                self.bytes_read += read as u64;
                self.reader.notify_read(read);
                Ok(())
            }
            Err(e) => Err(LogError::Read {
                offset: self.bytes_read,
                source: e,
            }),
        }
    }

    /// Calls `f` with every record in file order, with the bytes read so far, straight from
    /// the reader's buffer (no copy); `f` returns `false` to stop. A fault in the file ends
    /// the walk with its error.
    pub fn visit(&mut self, mut f: impl FnMut(LogRecord<'_>, u64) -> bool) -> Result<(), LogError> {
        loop {
            if self.done {
                return Ok(());
            }
            match self.reader.next_event() {
                None => {
                    self.done = true;
                    return Ok(());
                }
                Some(Err(e)) => {
                    self.done = true;
                    return Err(self.fault(e));
                }
                Some(Ok(LinearReadEvent::ReadRequest(n))) => {
                    if let Err(e) = self.fill(n) {
                        self.done = true;
                        return Err(e);
                    }
                }
                Some(Ok(LinearReadEvent::Record { data, opcode })) => {
                    self.started = true;
                    match self.books.interpret(opcode, data, self.bytes_read) {
                        Ok(Some(record)) => {
                            if !f(record, self.bytes_read) {
                                return Ok(());
                            }
                        }
                        Ok(None) => {}
                        Err(e) => {
                            self.done = true;
                            return Err(e);
                        }
                    }
                }
            }
        }
    }

    /// Reads until the next record of interest is copied into `self.record`.
    fn advance(&mut self) -> Result<Next, LogError> {
        loop {
            if self.done {
                return Ok(Next::End);
            }
            let event = match self.reader.next_event() {
                None => {
                    self.done = true;
                    return Ok(Next::End);
                }
                Some(Err(e)) => {
                    self.done = true;
                    return Err(self.fault(e));
                }
                Some(Ok(event)) => event,
            };
            match event {
                LinearReadEvent::ReadRequest(n) => self.fill(n)?,
                LinearReadEvent::Record { data, opcode } => {
                    self.started = true;
                    if matches!(
                        opcode,
                        op::MESSAGE | op::SCHEMA | op::CHANNEL | op::ATTACHMENT | op::METADATA
                    ) {
                        self.record.clear();
                        self.record.extend_from_slice(data);
                        self.opcode = opcode;
                        return Ok(Next::Record);
                    }
                }
            }
        }
    }

    /// The next record, `None` at the end of the file; after an error it yields nothing more.
    /// Copies each record out of the reader's buffer (so the caller may hold it while reading
    /// on); [`LogReader::visit`] does not.
    pub fn next_record(&mut self) -> Option<Result<LogRecord<'_>, LogError>> {
        loop {
            match self.advance() {
                Err(e) => {
                    self.done = true;
                    return Some(Err(e));
                }
                Ok(Next::End) => return None,
                Ok(Next::Record) => {
                    // Schemas and repeated channels are only booked: read on.
                    if self.opcode == op::SCHEMA
                        || (self.opcode == op::CHANNEL && self.books_channel_known())
                    {
                        if let Err(e) =
                            self.books
                                .interpret(self.opcode, &self.record, self.bytes_read)
                        {
                            self.done = true;
                            return Some(Err(e));
                        }
                        continue;
                    }
                    break;
                }
            }
        }
        let result = self
            .books
            .interpret(self.opcode, &self.record, self.bytes_read);
        match result {
            Ok(Some(record)) => Some(Ok(record)),
            Ok(None) => None,
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }

    fn books_channel_known(&self) -> bool {
        self.record.len() >= 2
            && self
                .books
                .channels
                .contains_key(&u16::from_le_bytes([self.record[0], self.record[1]]))
    }
}

fn corrupt(e: mcap::McapError, offset: u64) -> LogError {
    match e {
        mcap::McapError::UnexpectedEof if offset == 0 => LogError::NotMcap {
            reason: "the file is empty".to_owned(),
        },
        mcap::McapError::UnexpectedEof => LogError::Truncated { offset },
        other => LogError::Corrupt {
            offset,
            source: other.into(),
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
