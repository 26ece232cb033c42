//! Streaming MCAP reading: one record at a time, memory bounded by the largest chunk (read
//! whole, then decompressed whole).

use std::collections::HashMap;
use std::io::Read;
use std::sync::Arc;

use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::chunk::ChunkRecords;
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
    raw: RawRecords<R>,
    books: Books,
    /// [`LogReader::next_record`]'s copy of the current record, and its opcode.
    record: Vec<u8>,
    opcode: u8,
}

/// The file's records in order, those of chunks included, as opcodes and bodies.
struct RawRecords<R> {
    source: R,
    /// The file's framing, magic to magic, and its CRCs; chunks are handed over whole.
    reader: LinearReader,
    chunk: ChunkRecords,
    /// The bytes of the file record being read, while it may be a chunk: if the file ends in
    /// it, the whole records before the cut are still read.
    current: Vec<u8>,
    /// Whether the record being read is kept in `current`.
    keep_current: bool,
    /// The fault to report once the records salvaged from a cut chunk are read.
    fault_after_chunk: Option<LogError>,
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

impl<R: Read> LogReader<R> {
    /// A reader over `source` (a file, ideally behind no extra buffer: reads are record-sized).
    pub fn new(source: R) -> Self {
        let options = LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(RECORD_LIMIT);
        LogReader {
            raw: RawRecords {
                source,
                reader: LinearReader::new_with_options(options),
                chunk: ChunkRecords::default(),
                current: Vec::new(),
                keep_current: false,
                fault_after_chunk: None,
                bytes_read: 0,
                first_bytes: Vec::new(),
                started: false,
                done: false,
            },
            books: Books::default(),
            record: Vec::new(),
            opcode: 0,
        }
    }

    /// Bytes read from the source so far (the offset errors are reported at).
    pub fn bytes_read(&self) -> u64 {
        self.raw.bytes_read
    }

    /// The channels seen so far.
    pub fn channels(&self) -> impl Iterator<Item = &Arc<ChannelInfo>> {
        self.books.channels.values()
    }

    /// Calls `f` with every record in file order, with the bytes read so far, straight from
    /// the reader's buffer (no copy); `f` returns `false` to stop. A fault in the file ends
    /// the walk with its error.
    pub fn visit(&mut self, mut f: impl FnMut(LogRecord<'_>, u64) -> bool) -> Result<(), LogError> {
        let books = &mut self.books;
        self.raw.walk(
            |opcode, data, at| match books.interpret(opcode, data, at)? {
                Some(record) => Ok(f(record, at)),
                None => Ok(true),
            },
        )
    }

    /// The next record, `None` at the end of the file; after an error it yields nothing more.
    /// Copies each record out of the reader's buffer (so the caller may hold it while reading
    /// on); [`LogReader::visit`] does not.
    pub fn next_record(&mut self) -> Option<Result<LogRecord<'_>, LogError>> {
        let (books, record, kept) = (&mut self.books, &mut self.record, &mut self.opcode);
        let mut found = false;
        let walked = self.raw.walk(|opcode, data, at| {
            let known_channel = || {
                data.len() >= 2
                    && books
                        .channels
                        .contains_key(&u16::from_le_bytes([data[0], data[1]]))
            };
            // Schemas and repeated channels are only booked: read on.
            if opcode == op::SCHEMA || (opcode == op::CHANNEL && known_channel()) {
                books.interpret(opcode, data, at)?;
                return Ok(true);
            }
            if matches!(
                opcode,
                op::MESSAGE | op::CHANNEL | op::ATTACHMENT | op::METADATA
            ) {
                record.clear();
                record.extend_from_slice(data);
                *kept = opcode;
                found = true;
                return Ok(false);
            }
            Ok(true)
        });
        if let Err(e) = walked {
            return Some(Err(e));
        }
        if !found {
            return None;
        }
        match self
            .books
            .interpret(self.opcode, &self.record, self.raw.bytes_read)
        {
            Ok(Some(record)) => Some(Ok(record)),
            Ok(None) => None,
            Err(e) => Some(Err(self.raw.end_with(e))),
        }
    }
}

impl<R: Read> RawRecords<R> {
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
                let got = &buf[..read];
                if self.first_bytes.len() < 8 {
                    let take = read.min(8 - self.first_bytes.len());
                    self.first_bytes.extend_from_slice(&got[..take]);
                }
                // The reader asks for no byte past the record it reads, so `current` holds
                // that record from its opcode on; only a chunk is worth keeping.
                if self.keep_current {
                    self.current.extend_from_slice(got);
                    if self.current.first().is_some_and(|&o| o != op::CHUNK) {
                        self.keep_current = false;
                        self.current.clear();
                    }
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

    /// Ends the reading for good with `fault`: nothing more is yielded.
    fn end_with(&mut self, fault: LogError) -> LogError {
        self.done = true;
        self.chunk.clear();
        self.fault_after_chunk = None;
        fault
    }

    /// Calls `f` with each record's opcode and body, chunks' records in their place, and the
    /// bytes read so far, until `f` returns `Ok(false)` (the walk can go on later), the file
    /// ends, or a fault (in the file or from `f`) ends the walk for good.
    fn walk(
        &mut self,
        mut f: impl FnMut(u8, &[u8], u64) -> Result<bool, LogError>,
    ) -> Result<(), LogError> {
        loop {
            if self.done {
                return Ok(());
            }
            // The records of the chunk read last come first.
            loop {
                match self.chunk.next_record(RECORD_LIMIT) {
                    Ok(Some((opcode, data))) => match f(opcode, data, self.bytes_read) {
                        Ok(true) => {}
                        Ok(false) => return Ok(()),
                        Err(e) => return Err(self.end_with(e)),
                    },
                    Ok(None) => break,
                    Err(e) => {
                        let fault = corrupt(e, self.bytes_read);
                        return Err(self.end_with(fault));
                    }
                }
            }
            if let Some(e) = self.fault_after_chunk.take() {
                return Err(self.end_with(e));
            }
            match self.reader.next_event() {
                None => {
                    self.done = true;
                    return Ok(());
                }
                Some(Err(e)) => {
                    let fault = self.fault(e);
                    if matches!(fault, LogError::Truncated { .. })
                        && self.chunk.salvage(&self.current, RECORD_LIMIT)
                    {
                        self.fault_after_chunk = Some(fault);
                        continue;
                    }
                    return Err(self.end_with(fault));
                }
                Some(Ok(LinearReadEvent::ReadRequest(n))) => {
                    if let Err(e) = self.fill(n) {
                        return Err(self.end_with(e));
                    }
                }
                Some(Ok(LinearReadEvent::Record { data, opcode })) => {
                    self.started = true;
                    self.current.clear();
                    self.keep_current = true;
                    if opcode == op::CHUNK {
                        // A damaged chunk's records before the fault are read first (reported
                        // at the chunk's end, where the reader stands).
                        if let Err(e) = self.chunk.load(data, RECORD_LIMIT) {
                            self.fault_after_chunk = Some(corrupt(e, self.bytes_read));
                        }
                        continue;
                    }
                    match f(opcode, data, self.bytes_read) {
                        Ok(true) => {}
                        Ok(false) => return Ok(()),
                        Err(e) => return Err(self.end_with(e)),
                    }
                }
            }
        }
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
