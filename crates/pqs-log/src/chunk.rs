//! A chunk's records decompressed in one call, its CRC checked in one pass, then sliced in
//! place.
//!
//! The `mcap` crate's linear reader decompresses a chunk as the records are asked for, two
//! calls per record (its opcode and length, then its body), each checked into the CRC apart:
//! on a 10,000-frame log of `warehouse_24` that was 7-11 ms of reading where one call per chunk
//! takes 4-5 ms (2026-12-25). Compressions without a fast path here (lz4, unknown names) go
//! through that reader all the same, one chunk at a time, and so does a chunk the file ends
//! in, whose whole records before the cut are still read.

use mcap::McapError;
use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

/// An MCAP record's opcode (1 byte) and length (8 bytes).
const FRAMING: usize = 1 + 8;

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

    /// Decompresses the chunk record `body` (what follows its opcode and length) and checks
    /// its CRC (when the writer set one) before any record is read; an uncompressed size over
    /// `limit` bytes is refused before anything is allocated.
    pub(crate) fn load(&mut self, body: &[u8], limit: usize) -> Result<(), McapError> {
        self.records.clear();
        self.next = 0;
        let Record::Chunk { header, data } = mcap::parse_record(op::CHUNK, body)? else {
            unreachable!("a chunk record parses as a chunk");
        };
        let size = usize::try_from(header.uncompressed_size)
            .ok()
            .filter(|&s| s <= limit)
            .ok_or(McapError::ChunkTooLarge(header.uncompressed_size))?;
        match header.compression.as_str() {
            "" => self.records.extend_from_slice(&data),
            "zstd" => {
                let decoder = match &mut self.zstd {
                    Some(d) => d,
                    None => self
                        .zstd
                        .insert(zstd::bulk::Decompressor::new().map_err(decode_error)?),
                };
                self.records.reserve_exact(size);
                // Into the buffer's capacity, at least `size`: any other length is refused
                // below.
                decoder
                    .decompress_to_buffer(&data, &mut self.records)
                    .map_err(decode_error)?;
            }
            _ => {
                let mut framed = Vec::with_capacity(FRAMING + body.len());
                framed.push(op::CHUNK);
                framed.extend_from_slice(&(body.len() as u64).to_le_bytes());
                framed.extend_from_slice(body);
                let result = stream_records(&framed, &mut self.records, limit);
                if result.is_err() {
                    self.records.clear();
                }
                return result;
            }
        }
        if self.records.len() != size {
            let wrote = self.records.len();
            self.records.clear();
            return Err(McapError::DecompressionError(format!(
                "the chunk decompressed to {wrote} bytes, its header says {size}"
            )));
        }
        if header.uncompressed_crc != 0 {
            let calculated = crc32fast::hash(&self.records);
            if calculated != header.uncompressed_crc {
                self.records.clear();
                return Err(McapError::BadChunkCrc {
                    saved: header.uncompressed_crc,
                    calculated,
                });
            }
        }
        Ok(())
    }

    /// The whole records of `cut`, a chunk record (opcode, length, body) the file ends in:
    /// what the streaming reader decompresses before the bytes run out. Unchecked, as the CRC
    /// covers the whole chunk. False when `cut` is not a chunk or yields no record.
    pub(crate) fn salvage(&mut self, cut: &[u8], limit: usize) -> bool {
        self.records.clear();
        self.next = 0;
        if cut.first() != Some(&op::CHUNK) {
            return false;
        }
        // The reader stops at the cut with an error: what it read before is what is wanted.
        let _ = stream_records(cut, &mut self.records, limit);
        !self.records.is_empty()
    }
}

fn decode_error(e: std::io::Error) -> McapError {
    McapError::DecompressionError(e.to_string())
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
    fn a_chunk_with_a_bad_crc_yields_none_of_its_records() {
        let mut bytes = log(Some(mcap::Compression::Zstd));
        let (start, _) = chunk_starts(&bytes)[2];
        let before_chunk = messages(&bytes[..start as usize]).0.len();
        // opcode, length, start time, end time, uncompressed size, then the CRC.
        bytes[start as usize + 9 + 24] ^= 0xff;
        let (read, fault) = messages(&bytes);
        assert_eq!(read.len(), before_chunk);
        let Some(LogError::Corrupt { source, .. }) = fault else {
            panic!("{fault:?}");
        };
        assert!(source.to_string().contains("CRC"), "{source}");
    }

    #[test]
    fn a_chunk_smaller_than_its_header_says_is_corrupt() {
        let mut bytes = log(Some(mcap::Compression::Zstd));
        let (start, _) = chunk_starts(&bytes)[1];
        let size_at = start as usize + 9 + 16;
        let size = u64::from_le_bytes(bytes[size_at..size_at + 8].try_into().expect("8 bytes"));
        bytes[size_at..size_at + 8].copy_from_slice(&(size + 1).to_le_bytes());
        let (_, fault) = messages(&bytes);
        let Some(LogError::Corrupt { source, .. }) = fault else {
            panic!("{fault:?}");
        };
        assert!(source.to_string().contains("decompressed to"), "{source}");
    }
}
