//! A [`LogWriter`] on a thread of its own: the caller encodes messages and hands them over in
//! batches; MCAP framing, zstd compression and the file writes run beside it. An annotated
//! replay spends most of its time compressing its output, so on two cores the filter and the
//! compression overlap instead of taking turns.

use std::collections::HashMap;
use std::io::{Seek, Write};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use serde::Serialize;

use crate::error::LogError;
use crate::reader::{ChannelInfo, LogRecord};
use crate::writer::{LogWriter, channel_id};

/// A batch is handed over once it holds this many bytes of messages…
const BATCH_BYTES: usize = 1 << 20;
/// …or this many records.
const BATCH_RECORDS: usize = 4096;
/// Batches in flight: what bounds the memory when the writer falls behind (about 3 MiB).
const BATCHES_IN_FLIGHT: usize = 2;

/// A record for the writer thread; message bodies lie in [`Batch::bytes`] in record order.
enum Op {
    /// A channel of PQS's own, `pkg/msg/Type` with its full schema text.
    Channel {
        id: u16,
        topic: String,
        type_name: String,
    },
    /// A channel copied from an input log.
    CopiedChannel { id: u16, info: Arc<ChannelInfo> },
    /// A message of `len` bytes.
    Message {
        channel: u16,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        len: usize,
    },
    /// An attachment of `len` bytes.
    Attachment {
        name: String,
        media_type: String,
        log_time: u64,
        len: usize,
    },
    /// A metadata record.
    Metadata(mcap::records::Metadata),
}

#[derive(Default)]
struct Batch {
    ops: Vec<Op>,
    bytes: Vec<u8>,
}

/// Writes a ROS 2 MCAP log as [`LogWriter`] does, on a thread of its own.
///
/// Channel ids are this writer's own; messages keep the order they were given in. The first
/// failure of the writer thread is returned by the next call (or by [`Self::finish`]).
pub struct BackgroundWriter<W: Write + Seek + Send + 'static> {
    batch: Batch,
    sender: Option<SyncSender<Batch>>,
    thread: Option<JoinHandle<Result<W, LogError>>>,
    /// (topic, type, id) of PQS's own channels: a handful, searched without allocating a key.
    channels: Vec<(String, String, u16)>,
    /// Input channel id → this writer's id.
    copied: HashMap<u16, u16>,
    /// Per channel id, the last sequence number given (own channels only).
    sequences: Vec<u32>,
}

impl<W: Write + Seek + Send + 'static> BackgroundWriter<W> {
    /// A log on `w` written by `library` (e.g. `pqs 0.1.0`); starts the writer thread.
    pub fn new(w: W, library: &str) -> Result<Self, LogError> {
        let writer = LogWriter::single_threaded(w, library)?;
        let (sender, receiver) = sync_channel(BATCHES_IN_FLIGHT);
        let thread = std::thread::Builder::new()
            .name("pqs-log-writer".into())
            .spawn(move || write_batches(writer, &receiver))
            .map_err(|e| LogError::Write(mcap::McapError::Io(e)))?;
        Ok(BackgroundWriter {
            batch: Batch::default(),
            sender: Some(sender),
            thread: Some(thread),
            channels: Vec::new(),
            copied: HashMap::new(),
            sequences: Vec::new(),
        })
    }

    fn new_id(&mut self) -> u16 {
        let id = u16::try_from(self.sequences.len()).unwrap_or(u16::MAX);
        self.sequences.push(0);
        id
    }

    /// The channel for `topic` of ROS type `type_name` (`pkg/msg/Type`), added on first use.
    pub fn channel(&mut self, topic: &str, type_name: &str) -> u16 {
        if let Some(id) = channel_id(&self.channels, topic, type_name) {
            return id;
        }
        let id = self.new_id();
        self.channels
            .push((topic.to_owned(), type_name.to_owned(), id));
        self.batch.ops.push(Op::Channel {
            id,
            topic: topic.to_owned(),
            type_name: type_name.to_owned(),
        });
        id
    }

    /// Encodes `message` as CDR and writes it on `channel` (from [`Self::channel`]) at `time_ns`
    /// (log and publish time).
    pub fn write<T: Serialize>(
        &mut self,
        channel: u16,
        time_ns: u64,
        message: &T,
    ) -> Result<(), LogError> {
        let Some(s) = self.sequences.get_mut(usize::from(channel)) else {
            // As the plain writer answers a channel it never gave out.
            return Err(LogError::Write(mcap::McapError::UnknownChannel(0, channel)));
        };
        *s = s.wrapping_add(1);
        let sequence = *s;
        let len = pqs_ros::encode_into(&mut self.batch.bytes, message);
        self.batch.ops.push(Op::Message {
            channel,
            sequence,
            log_time: time_ns,
            publish_time: time_ns,
            len,
        });
        self.flush_if_full()
    }

    /// Copies a record of an input log unchanged, as [`LogWriter::copy_record`] does.
    pub fn copy_record(&mut self, record: &LogRecord<'_>) -> Result<(), LogError> {
        match record {
            LogRecord::Message {
                channel,
                sequence,
                log_time,
                publish_time,
                data,
            } => {
                let id = match self.copied.get(&channel.id) {
                    Some(&id) => id,
                    None => {
                        let id = self.new_id();
                        self.copied.insert(channel.id, id);
                        self.batch.ops.push(Op::CopiedChannel {
                            id,
                            info: Arc::clone(channel),
                        });
                        id
                    }
                };
                self.batch.bytes.extend_from_slice(data);
                self.batch.ops.push(Op::Message {
                    channel: id,
                    sequence: *sequence,
                    log_time: *log_time,
                    publish_time: *publish_time,
                    len: data.len(),
                });
            }
            LogRecord::Attachment {
                name,
                media_type,
                log_time,
                data,
                ..
            } => {
                self.batch.bytes.extend_from_slice(data);
                self.batch.ops.push(Op::Attachment {
                    name: name.clone(),
                    media_type: media_type.clone(),
                    log_time: *log_time,
                    len: data.len(),
                });
            }
            LogRecord::Metadata(m) => self.batch.ops.push(Op::Metadata(m.clone())),
            LogRecord::Channel(_) => {}
        }
        self.flush_if_full()
    }

    fn flush_if_full(&mut self) -> Result<(), LogError> {
        if self.batch.bytes.len() >= BATCH_BYTES || self.batch.ops.len() >= BATCH_RECORDS {
            self.flush()?;
        }
        Ok(())
    }

    /// Hands the batch over; if the writer thread has stopped, returns its error.
    fn flush(&mut self) -> Result<(), LogError> {
        if self.batch.ops.is_empty() {
            return Ok(());
        }
        let batch = std::mem::take(&mut self.batch);
        let sent = self.sender.as_ref().is_some_and(|s| s.send(batch).is_ok());
        if sent { Ok(()) } else { self.join().map(drop) }
    }

    /// Waits for the writer thread; its error, or the writer back.
    fn join(&mut self) -> Result<W, LogError> {
        self.sender = None;
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(panic)) => std::panic::resume_unwind(panic),
            None => Err(LogError::Write(mcap::McapError::Io(std::io::Error::other(
                "the log writer thread has already stopped",
            )))),
        }
    }

    /// Writes what is left, the summary and the end of the file; returns the underlying writer.
    pub fn finish(mut self) -> Result<W, LogError> {
        self.flush()?;
        self.join()
    }
}

impl<W: Write + Seek + Send + 'static> Drop for BackgroundWriter<W> {
    fn drop(&mut self) {
        // Unfinished (an error upstream): stop the thread; the output is discarded by its owner.
        self.sender = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn set(ids: &mut Vec<u16>, id: u16, to: u16) {
    let k = usize::from(id);
    if ids.len() <= k {
        ids.resize(k + 1, 0);
    }
    ids[k] = to;
}

/// The writer thread: applies batches in order until the sender hangs up, then finishes.
fn write_batches<W: Write + Seek>(
    mut writer: LogWriter<W>,
    receiver: &Receiver<Batch>,
) -> Result<W, LogError> {
    // Batch channel id → the writer's channel id.
    let mut ids: Vec<u16> = Vec::new();
    for batch in receiver {
        let mut at = 0;
        let mut take = |len: usize| {
            let range = at..at + len;
            at += len;
            &batch.bytes[range]
        };
        for op in batch.ops {
            match op {
                Op::Channel {
                    id,
                    topic,
                    type_name,
                } => {
                    let to = writer.channel(&topic, &type_name)?;
                    set(&mut ids, id, to);
                }
                Op::CopiedChannel { id, info } => {
                    let to = writer.copied_channel(&info)?;
                    set(&mut ids, id, to);
                }
                Op::Message {
                    channel,
                    sequence,
                    log_time,
                    publish_time,
                    len,
                } => {
                    let data = take(len);
                    writer.raw(
                        ids[usize::from(channel)],
                        sequence,
                        log_time,
                        publish_time,
                        data,
                    )?;
                }
                Op::Attachment {
                    name,
                    media_type,
                    log_time,
                    len,
                } => writer.attach(&name, &media_type, log_time, take(len))?,
                Op::Metadata(m) => writer.metadata(&m.name, m.metadata)?,
            }
        }
    }
    writer.finish()
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;
    use std::io::Cursor;

    use pqs_ros::msgs::StringMsg;

    use super::*;
    use crate::reader::LogReader;

    /// (topic, sequence, log time, bytes) of every message; attachment and metadata names.
    type Content = (Vec<(String, u32, u64, Vec<u8>)>, Vec<String>, Vec<String>);

    fn content(bytes: &[u8]) -> Content {
        let mut reader = LogReader::new(bytes);
        let (mut messages, mut attachments, mut metadata) = (Vec::new(), Vec::new(), Vec::new());
        while let Some(record) = reader.next_record() {
            match record.expect("record") {
                LogRecord::Message {
                    channel,
                    sequence,
                    log_time,
                    data,
                    ..
                } => messages.push((channel.topic.clone(), sequence, log_time, data.to_vec())),
                LogRecord::Attachment { name, .. } => attachments.push(name),
                LogRecord::Metadata(m) => metadata.push(m.name),
                LogRecord::Channel(_) => {}
            }
        }
        (messages, attachments, metadata)
    }

    fn text(s: &str) -> StringMsg {
        StringMsg { data: s.to_owned() }
    }

    fn input_log() -> Vec<u8> {
        let mut w = LogWriter::new(Cursor::new(Vec::new()), "test").expect("writer");
        w.attach("map.toml", "application/toml", 1, b"name = 'x'")
            .expect("attach");
        w.metadata("settings", BTreeMap::from([("seed".into(), "1".into())]))
            .expect("metadata");
        for t in 0..3000u64 {
            let ch = w.channel("/in", "std_msgs/msg/String").expect("channel");
            w.write(ch, t, &text(&format!("in {t}"))).expect("write");
        }
        w.finish().expect("finish").into_inner()
    }

    /// Copies `input` and adds one own message per input message, through either writer.
    fn annotate(input: &[u8], background: bool) -> Vec<u8> {
        let mut reader = LogReader::new(input);
        let mut plain =
            (!background).then(|| LogWriter::new(Cursor::new(Vec::new()), "test").expect("writer"));
        let mut threaded = background
            .then(|| BackgroundWriter::new(Cursor::new(Vec::new()), "test").expect("writer"));
        while let Some(record) = reader.next_record() {
            let record = record.expect("record");
            let time = match &record {
                LogRecord::Message { log_time, .. } => Some(*log_time),
                _ => None,
            };
            if let Some(w) = plain.as_mut() {
                w.copy_record(&record).expect("copy");
                if let Some(t) = time {
                    let ch = w.channel("/out", "std_msgs/msg/String").expect("channel");
                    w.write(ch, t, &text(&format!("out {t}"))).expect("write");
                }
            }
            if let Some(w) = threaded.as_mut() {
                w.copy_record(&record).expect("copy");
                if let Some(t) = time {
                    let ch = w.channel("/out", "std_msgs/msg/String");
                    w.write(ch, t, &text(&format!("out {t}"))).expect("write");
                }
            }
        }
        match (plain, threaded) {
            (Some(w), _) => w.finish().expect("finish").into_inner(),
            (_, Some(w)) => w.finish().expect("finish").into_inner(),
            _ => unreachable!(),
        }
    }

    #[test]
    fn background_writer_writes_what_the_plain_writer_writes() {
        let input = input_log();
        let plain = content(&annotate(&input, false));
        // More records than one batch holds: the order must survive the hand-overs.
        assert_eq!(plain.0.len(), 6000);
        assert_eq!(plain.1, ["map.toml"]);
        assert_eq!(plain.2, ["settings"]);
        assert_eq!(content(&annotate(&input, true)), plain);
    }

    #[test]
    fn a_channel_never_given_out_is_an_error_not_a_panic() {
        let mut w = BackgroundWriter::new(Cursor::new(Vec::new()), "test").expect("writer");
        let e = w.write(3, 0, &text("x")).expect_err("no channel 3");
        assert!(
            matches!(e, LogError::Write(mcap::McapError::UnknownChannel(_, 3))),
            "{e:?}"
        );
        assert!(w.finish().is_ok());
    }

    /// A file that takes `left` bytes, then fails.
    struct FullDisk {
        inner: Cursor<Vec<u8>>,
        left: usize,
    }

    impl Write for FullDisk {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if buf.len() > self.left {
                return Err(std::io::Error::other("disk full"));
            }
            self.left -= buf.len();
            self.inner.write(buf)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Seek for FullDisk {
        fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
            self.inner.seek(pos)
        }
    }

    #[test]
    fn a_failing_file_is_an_error_of_the_caller_not_a_hang() {
        let disk = FullDisk {
            inner: Cursor::new(Vec::new()),
            left: 64 * 1024,
        };
        let mut w = BackgroundWriter::new(disk, "test").expect("writer");
        let ch = w.channel("/out", "std_msgs/msg/String");
        let long = text(&"x".repeat(1000));
        let mut failed = None;
        for t in 0..20_000u64 {
            if let Err(e) = w.write(ch, t, &long) {
                failed = Some(e);
                break;
            }
        }
        let e = match failed {
            Some(e) => e,
            None => w.finish().err().expect("the disk filled up"),
        };
        assert!(matches!(e, LogError::Write(_)), "{e:?}");
    }
}
