//! A chunk's records decompressed in one call, its CRC checked in one pass, then sliced in
//! place.
//!
//! The `mcap` crate's linear reader decompresses a chunk as the records are asked for, two
//! calls per record (its opcode and length, then its body), each checked into the CRC apart:
//! on a 10,000-frame log of `warehouse_24` that was 7-11 ms of reading where one call per chunk
//! takes 4-5 ms (2026-12-25). Chunks without a fast path here (lz4, unknown names, padding
//! after the frames, damage, implausible sizes) go through that reader all the same, one chunk
//! at a time, so a damaged chunk's records before the fault are read as before; so does a
//! chunk the file ends in, whose whole records before the cut are still read.

use mcap::McapError;
use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

/// An MCAP record's opcode (1 byte) and length (8 bytes).
const FRAMING: usize = 1 + 8;

/// The largest uncompressed size the one-call path reserves per compressed byte; a chunk
/// declaring more is streamed (the logs PQS writes compress about 5:1).
const MAX_RATIO: usize = 256;

/// The records of the chunk read last, framed as in the file (opcode, length, body), and
/// where the next one starts.
#[derive(Default)]
pub(crate) struct ChunkRecords {
    records: Vec<u8>,
    next: usize,
    zstd: Option<zstd::bulk::Decompressor<'static>>,
}

impl ChunkRecords {
    /// The next record of the chunk, `None` past its last; a record running past the chunk's
    /// end or longer than `limit` is an error, and the chunk's other records are dropped.
    pub(crate) fn next_record(&mut self, limit: usize) -> Result<Option<(u8, &[u8])>, McapError> {
        let rest = &self.records[self.next..];
        if rest.is_empty() {
            return Ok(None);
        }
        let Some((framing, after)) = rest.split_first_chunk::<FRAMING>() else {
            self.next = self.records.len();
            return Err(McapError::UnexpectedEoc);
        };
        let opcode = framing[0];
        let len = u64::from_le_bytes(framing[1..].try_into().expect("8 bytes"));
        let Some(body_len) = usize::try_from(len).ok().filter(|&l| l <= limit) else {
            self.next = self.records.len();
            return Err(McapError::RecordTooLarge { opcode, len });
        };
        let Some(body) = after.get(..body_len) else {
            self.next = self.records.len();
            return Err(McapError::UnexpectedEoc);
        };
        self.next += FRAMING + body_len;
        Ok(Some((opcode, body)))
    }

    /// The records of the chunk record `body` (what follows its opcode and length): in one
    /// call, its CRC checked before any record is read, when the chunk is whole and zstd or
    /// uncompressed; otherwise (other compressions, padding after the frames, damage) as
    /// `mcap`'s streaming reader reads it, so a damaged chunk's records before the fault are
    /// still read, then its error returned.
    pub(crate) fn load(&mut self, body: &[u8], limit: usize) -> Result<(), McapError> {
        self.clear();
        if self.load_whole(body, limit).is_some() {
            return Ok(());
        }
        self.clear();
        let mut framed = Vec::with_capacity(FRAMING + body.len());
        framed.push(op::CHUNK);
        framed.extend_from_slice(&(body.len() as u64).to_le_bytes());
        framed.extend_from_slice(body);
        stream_records(&framed, &mut self.records, limit)
    }

    /// No records left (after a fault that ends the reading).
    pub(crate) fn clear(&mut self) {
        self.records.clear();
        self.next = 0;
    }

    /// The fast path of [`ChunkRecords::load`]; `None` when it does not apply or the chunk
    /// does not check out, for the streaming reader to read it and name the fault.
    fn load_whole(&mut self, body: &[u8], limit: usize) -> Option<()> {
        // start and end time, uncompressed size and CRC, then the compression name's length:
        // checked against the record before parsing, which would reserve it.
        let name_len = u32::from_le_bytes(body.get(28..32)?.try_into().ok()?) as usize;
        if 32 + name_len + 8 > body.len() {
            return None;
        }
        let Ok(Record::Chunk { header, data }) = mcap::parse_record(op::CHUNK, body) else {
            return None;
        };
        // Reserved whole before decompressing: only what the compressed bytes could hold.
        let size = usize::try_from(header.uncompressed_size).ok()?;
        if size > limit || size / MAX_RATIO > data.len() {
            return None;
        }
        match header.compression.as_str() {
            "" => self.records.extend_from_slice(&data),
            "zstd" => {
                let decoder = match &mut self.zstd {
                    Some(d) => d,
                    None => self.zstd.insert(zstd::bulk::Decompressor::new().ok()?),
                };
                self.records.reserve_exact(size);
                // Into the buffer's capacity, at least `size`: any other length is refused
                // below.
                decoder
                    .decompress_to_buffer(&data, &mut self.records)
                    .ok()?;
            }
            _ => return None,
        }
        let crc_fits = header.uncompressed_crc == 0
            || crc32fast::hash(&self.records) == header.uncompressed_crc;
        (self.records.len() == size && crc_fits).then_some(())
    }
    /// The whole records of `cut`, a chunk record (opcode, length, body) the file ends in:
    /// what the streaming reader decompresses before the bytes run out. Unchecked, as the CRC
    /// covers the whole chunk. False when `cut` is not a chunk or yields no record.
    pub(crate) fn salvage(&mut self, cut: &[u8], limit: usize) -> bool {
        self.clear();
        if cut.first() != Some(&op::CHUNK) {
            return false;
        }
        // The reader stops at the cut with an error: what it read before is what is wanted.
        let _ = stream_records(cut, &mut self.records, limit);
        !self.records.is_empty()
    }
}

/// The records of `framed` (file records without the magic, here one chunk) through `mcap`'s
/// streaming reader, appended framed to `out`, chunk CRCs checked, until `framed` is used up.
fn stream_records(framed: &[u8], out: &mut Vec<u8>, limit: usize) -> Result<(), McapError> {
    let options = LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_validate_chunk_crcs(true)
        .with_record_length_limit(limit);
    let mut reader = LinearReader::new_with_options(options);
    let mut rest = framed;
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(n) => {
                // Every byte given and more asked for: the chunk is done, or cut short.
                if rest.is_empty() {
                    return Ok(());
                }
                let k = n.min(rest.len());
                reader.insert(n)[..k].copy_from_slice(&rest[..k]);
                reader.notify_read(k);
                rest = &rest[k..];
            }
            LinearReadEvent::Record { opcode, data } => {
                out.push(opcode);
                out.extend_from_slice(&(data.len() as u64).to_le_bytes());
                out.extend_from_slice(data);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;
    use std::io::Cursor;

    use mcap::records::MessageHeader;

    use crate::error::LogError;
    use crate::reader::{LogReader, LogRecord};

    /// `count` messages of up to `longest` bytes on one channel, in chunks of `chunk_size`.
    fn log_of(
        compression: Option<mcap::Compression>,
        count: u32,
        longest: u32,
        chunk_size: u64,
    ) -> Vec<u8> {
        let mut w = mcap::WriteOptions::new()
            .compression(compression)
            .chunk_size(Some(chunk_size))
            .create(Cursor::new(Vec::new()))
            .expect("writer");
        let schema = w
            .add_schema("test/msg/Bytes", "ros2msg", b"uint8[] data")
            .expect("schema");
        let channel = w
            .add_channel(schema, "/bytes", "cdr", &BTreeMap::new())
            .expect("channel");
        for i in 0..count {
            let header = MessageHeader {
                channel_id: channel,
                sequence: i,
                log_time: u64::from(i),
                publish_time: u64::from(i),
            };
            let data: Vec<u8> = (0..i % longest).map(|k| (k ^ i) as u8).collect();
            w.write_to_known_channel(&header, &data).expect("message");
        }
        w.finish().expect("finish");
        w.into_inner().into_inner()
    }

    /// 400 short messages in chunks of about 2 KiB.
    fn log(compression: Option<mcap::Compression>) -> Vec<u8> {
        log_of(compression, 400, 97, 2048)
    }

    /// The messages a reader yields (sequence, body), then its fault if any.
    fn messages(bytes: &[u8]) -> (Vec<(u32, Vec<u8>)>, Option<LogError>) {
        let mut out = Vec::new();
        let mut reader = LogReader::new(bytes);
        let walked = reader.visit(|record, _| {
            if let LogRecord::Message { sequence, data, .. } = record {
                out.push((sequence, data.to_vec()));
            }
            true
        });
        // The copying reader yields the same.
        let mut copied = Vec::new();
        let mut reader = LogReader::new(bytes);
        while let Some(Ok(record)) = reader.next_record() {
            if let LogRecord::Message { sequence, data, .. } = record {
                copied.push((sequence, data.to_vec()));
            }
        }
        assert_eq!(out, copied);
        (out, walked.err())
    }

    fn chunk_starts(bytes: &[u8]) -> Vec<(u64, u64)> {
        let summary = mcap::Summary::read(bytes)
            .expect("summary")
            .expect("indexed");
        let chunks = summary.chunk_indexes.iter();
        chunks
            .map(|c| (c.chunk_start_offset, c.chunk_length))
            .collect()
    }

    #[test]
    fn zstd_lz4_and_uncompressed_chunks_read_the_same_messages() {
        let (plain, fault) = messages(&log(None));
        assert!(fault.is_none(), "{fault:?}");
        assert_eq!(plain.len(), 400);
        assert!(plain.iter().enumerate().all(|(i, (s, _))| *s == i as u32));
        for compression in [mcap::Compression::Zstd, mcap::Compression::Lz4] {
            let bytes = log(Some(compression));
            assert!(
                chunk_starts(&bytes).len() > 5,
                "{compression:?}: several chunks"
            );
            let (read, fault) = messages(&bytes);
            assert!(fault.is_none(), "{compression:?}: {fault:?}");
            assert_eq!(read, plain, "{compression:?}");
        }
    }

    #[test]
    fn a_log_cut_inside_a_chunk_yields_that_chunks_whole_records_then_truncated() {
        for compression in [
            None,
            Some(mcap::Compression::Zstd),
            Some(mcap::Compression::Lz4),
        ] {
            // Chunks of several compressed blocks (zstd's hold up to 128 KiB, lz4's 64 KiB):
            // the blocks before the cut decompress.
            let bytes = log_of(compression, 3000, 300, 300 * 1024);
            let (whole, _) = messages(&bytes);
            let (start, length) = chunk_starts(&bytes)[1];
            let before_chunk = messages(&bytes[..start as usize]).0.len();
            let cut = (start + length * 3 / 4) as usize;
            let (read, fault) = messages(&bytes[..cut]);
            assert!(
                matches!(fault, Some(LogError::Truncated { offset }) if offset == cut as u64),
                "{compression:?}: {fault:?}"
            );
            assert!(
                read.len() > before_chunk,
                "{compression:?}: nothing salvaged"
            );
            assert_eq!(read[..], whole[..read.len()], "{compression:?}");
        }
    }

    #[test]
    fn a_damaged_chunk_yields_its_records_before_the_fault_then_corrupt() {
        let good = log(Some(mcap::Compression::Zstd));
        let (whole, _) = messages(&good);
        let (start, _) = chunk_starts(&good)[2];
        let before_chunk = messages(&good[..start as usize]).0.len();
        // A bad CRC (opcode, length, start and end time, uncompressed size, then the CRC):
        // as mcap's streaming reader, every record of the chunk, then the fault.
        let mut bad_crc = good.clone();
        bad_crc[start as usize + 9 + 24] ^= 0xff;
        let (read, fault) = messages(&bad_crc);
        assert!(read.len() > before_chunk);
        assert_eq!(read[..], whole[..read.len()]);
        let Some(LogError::Corrupt { source, .. }) = fault else {
            panic!("{fault:?}");
        };
        assert!(source.to_string().contains("CRC"), "{source}");
        // A size larger than the frames hold: the records, then the fault.
        let mut too_large = good.clone();
        let at = start as usize + 9 + 16;
        let size = u64::from_le_bytes(too_large[at..at + 8].try_into().expect("8 bytes"));
        too_large[at..at + 8].copy_from_slice(&(size + 1).to_le_bytes());
        let (read, fault) = messages(&too_large);
        assert!(read.len() > before_chunk);
        assert!(matches!(fault, Some(LogError::Corrupt { .. })), "{fault:?}");
        // A compression name longer than the record: refused before anything is reserved.
        let mut long_name = good;
        let at = start as usize + 9 + 28;
        long_name[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        let (read, fault) = messages(&long_name);
        assert_eq!(read.len(), before_chunk);
        assert!(matches!(fault, Some(LogError::Corrupt { .. })), "{fault:?}");
    }

    #[test]
    fn after_a_fault_the_reader_yields_nothing_more() {
        let mut bytes = log(Some(mcap::Compression::Zstd));
        let (start, _) = chunk_starts(&bytes)[2];
        bytes[start as usize + 9 + 24] ^= 0xff;
        let mut reader = LogReader::new(&bytes[..]);
        let mut first = 0;
        assert!(
            reader
                .visit(|_, _| {
                    first += 1;
                    true
                })
                .is_err()
        );
        let mut more = 0;
        assert!(
            reader
                .visit(|_, _| {
                    more += 1;
                    true
                })
                .is_ok()
        );
        assert!(first > 0);
        assert_eq!(more, 0);
        let mut reader = LogReader::new(&bytes[..]);
        while let Some(Ok(_)) = reader.next_record() {}
        assert!(reader.next_record().is_none());
    }
}
