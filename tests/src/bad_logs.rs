//! Damaged and foreign MCAP logs, made from a good simulated log by code, for the bad-input
//! corpus (`tests/bad/cases.toml`). Two tools: byte surgery on the record framing (truncations,
//! wrong magic, CRCs, compression names, absurd lengths), and a rewrite through the `mcap`
//! crate (schemas, encodings, message bodies), which writes a valid file with bad contents.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Cursor;

/// MCAP opcodes used here.
const OP_FOOTER: u8 = 0x02;
const OP_CHUNK: u8 = 0x06;
const OP_DATA_END: u8 = 0x0F;
const OP_ATTACHMENT: u8 = 0x09;
const MAGIC_LEN: usize = 8;

/// One record of the file: its opcode and where it lies, byte offsets into the file.
#[derive(Debug, Clone, Copy)]
pub struct RecordSpan {
    /// Opcode.
    pub op: u8,
    /// Offset of the opcode byte.
    pub start: usize,
    /// Offset of the body (after opcode and length).
    pub body: usize,
    /// Offset just past the body.
    pub end: usize,
}

/// The records of a well-formed file, header to footer.
pub fn records(bytes: &[u8]) -> Vec<RecordSpan> {
    let mut out = Vec::new();
    let mut pos = MAGIC_LEN;
    while pos + 9 <= bytes.len().saturating_sub(MAGIC_LEN) {
        let op = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().expect("8 bytes"));
        let body = pos + 9;
        let end = body + len as usize;
        out.push(RecordSpan {
            op,
            start: pos,
            body,
            end,
        });
        if op == OP_FOOTER {
            break;
        }
        pos = end;
    }
    out
}

fn nth(bytes: &[u8], op: u8, n: usize) -> RecordSpan {
    records(bytes)
        .into_iter()
        .filter(|r| r.op == op)
        .nth(n)
        .unwrap_or_else(|| panic!("the log has no record {op:#04x} number {n}"))
}

fn last(bytes: &[u8], op: u8) -> RecordSpan {
    records(bytes)
        .into_iter()
        .rfind(|r| r.op == op)
        .unwrap_or_else(|| panic!("the log has no record {op:#04x}"))
}

fn chunk_compression_at(chunk: RecordSpan) -> usize {
    // start u64, end u64, uncompressed size u64, uncompressed crc u32, then the string.
    chunk.body + 28 + 4
}

/// Makes the damaged log `kind` from the good log `good` (a multi-chunk simulated log with the
/// map attached). Unknown kinds panic: the corpus names only kinds made here.
pub fn damage(good: &[u8], kind: &str) -> Vec<u8> {
    let mut b = good.to_vec();
    match kind {
        "empty" => Vec::new(),
        "magic-only" => b[..MAGIC_LEN].to_vec(),
        "wrong-magic" => {
            b[1] = b'N';
            b
        }
        "truncated-in-header" => {
            let header = records(good)[0];
            b[..header.body + 3].to_vec()
        }
        "truncated-in-first-chunk" => {
            let c = nth(good, OP_CHUNK, 0);
            b[..(c.body + c.end) / 2].to_vec()
        }
        "truncated-in-third-chunk" => {
            let c = nth(good, OP_CHUNK, 2);
            b[..(c.body + c.end) / 2].to_vec()
        }
        "truncated-between-chunks" => {
            // After a chunk and its message indexes: every frame of the chunk is whole.
            let c = nth(good, OP_CHUNK, 2);
            b[..c.start].to_vec()
        }
        "truncated-before-data-end" => b[..last(good, OP_DATA_END).start].to_vec(),
        "truncated-in-summary" => {
            let end = last(good, OP_DATA_END).end;
            let footer = last(good, OP_FOOTER);
            b[..(end + footer.start) / 2].to_vec()
        }
        "truncated-in-footer" => b[..b.len() - MAGIC_LEN - 5].to_vec(),
        "missing-end-magic" => b[..b.len() - MAGIC_LEN].to_vec(),
        "bad-chunk-crc" => {
            let c = nth(good, OP_CHUNK, 1);
            b[c.body + 24] ^= 0xff;
            b
        }
        "bad-data-section-crc" => {
            let d = last(good, OP_DATA_END);
            b[d.body] ^= 0xff;
            b
        }
        "bad-compression-name" => {
            let c = nth(good, OP_CHUNK, 1);
            let at = chunk_compression_at(c);
            assert_eq!(&b[at..at + 4], b"zstd", "chunks are zstd");
            b[at..at + 4].copy_from_slice(b"zsdt");
            b
        }
        "corrupt-compressed-bytes" => {
            let c = nth(good, OP_CHUNK, 1);
            let mid = (c.body + c.end) / 2;
            for x in &mut b[mid..mid + 64] {
                *x ^= 0x5a;
            }
            b
        }
        "huge-record-length" => {
            let c = nth(good, OP_CHUNK, 1);
            b[c.start + 1..c.start + 9].copy_from_slice(&(u64::MAX / 3).to_le_bytes());
            b
        }
        "huge-uncompressed-size" => {
            let c = nth(good, OP_CHUNK, 1);
            b[c.body + 16..c.body + 24].copy_from_slice(&(1u64 << 50).to_le_bytes());
            b
        }
        "bad-attachment-crc" => {
            let a = nth(good, OP_ATTACHMENT, 0);
            b[a.end - 1] ^= 0xff;
            b
        }
        _ => panic!("no damage called {kind}"),
    }
}

/// What to change in one channel when rewriting a log.
#[derive(Debug, Clone, Default)]
pub struct ChannelEdit {
    /// New schema text.
    pub schema_text: Option<String>,
    /// New schema encoding.
    pub schema_encoding: Option<String>,
    /// New message encoding.
    pub message_encoding: Option<String>,
    /// Keep only this many bytes of each message.
    pub cut_messages_to: Option<usize>,
}

/// Rewrites `good` through the mcap crate, editing the channels whose schema is named
/// `type_name`; attachments are dropped when `keep_map` is false, replaced when `map_text` is
/// given.
pub fn rewrite(
    good: &[u8],
    type_name: &str,
    edit: &ChannelEdit,
    keep_map: bool,
    map_text: Option<&str>,
) -> Vec<u8> {
    let mut out = mcap::WriteOptions::new()
        .profile("ros2")
        .library("pqs-tests")
        .create(Cursor::new(Vec::new()))
        .expect("writer");
    // The map first, as `pqs simulate` writes it: replay needs it before the first frame.
    if keep_map {
        let summary = mcap::Summary::read(good)
            .expect("summary")
            .expect("a summary");
        for index in &summary.attachment_indexes {
            let a = mcap::read::attachment(good, index).expect("attachment");
            let data = match map_text {
                Some(t) => Cow::Owned(t.as_bytes().to_vec()),
                None => a.data.clone(),
            };
            out.attach(&mcap::Attachment {
                log_time: a.log_time,
                create_time: a.create_time,
                name: a.name.clone(),
                media_type: a.media_type.clone(),
                data,
            })
            .expect("attach");
        }
    }
    let mut channels: BTreeMap<u16, u16> = BTreeMap::new();
    for message in mcap::MessageStream::new(good).expect("good log") {
        let message = message.expect("good message");
        let c = &message.channel;
        let id = match channels.get(&c.id) {
            Some(id) => *id,
            None => {
                let schema = c.schema.as_ref().expect("schema");
                let hit = schema.name == type_name;
                let text = match (&edit.schema_text, hit) {
                    (Some(t), true) => Cow::Owned(t.clone().into_bytes()),
                    _ => schema.data.clone(),
                };
                let schema_encoding = match (&edit.schema_encoding, hit) {
                    (Some(e), true) => e.clone(),
                    _ => schema.encoding.clone(),
                };
                let message_encoding = match (&edit.message_encoding, hit) {
                    (Some(e), true) => e.clone(),
                    _ => c.message_encoding.clone(),
                };
                let sid = out
                    .add_schema(&schema.name, &schema_encoding, &text)
                    .expect("schema");
                let id = out
                    .add_channel(sid, &c.topic, &message_encoding, &c.metadata)
                    .expect("channel");
                channels.insert(c.id, id);
                id
            }
        };
        let hit = c.schema.as_ref().is_some_and(|s| s.name == type_name);
        let data: &[u8] = match (edit.cut_messages_to, hit) {
            (Some(n), true) => &message.data[..n.min(message.data.len())],
            _ => &message.data,
        };
        out.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: id,
                sequence: message.sequence,
                log_time: message.log_time,
                publish_time: message.publish_time,
            },
            data,
        )
        .expect("write");
    }
    out.finish().expect("finish");
    out.into_inner().into_inner()
}

/// A log of another kind: `std_msgs/msg/String` on `/chatter` only, like a talker demo.
pub fn chatter_only() -> Vec<u8> {
    let mut out = mcap::WriteOptions::new()
        .profile("ros2")
        .create(Cursor::new(Vec::new()))
        .expect("writer");
    let sid = out
        .add_schema("std_msgs/msg/String", "ros2msg", b"string data\n")
        .expect("schema");
    let id = out
        .add_channel(sid, "/chatter", "cdr", &BTreeMap::new())
        .expect("channel");
    for i in 0..10u32 {
        let text = format!("hello {i}\0");
        let mut data = vec![0, 1, 0, 0];
        data.extend_from_slice(&(text.len() as u32).to_le_bytes());
        data.extend_from_slice(text.as_bytes());
        out.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: id,
                sequence: i,
                log_time: u64::from(i) * 1_000_000,
                publish_time: u64::from(i) * 1_000_000,
            },
            &data,
        )
        .expect("write");
    }
    out.finish().expect("finish");
    out.into_inner().into_inner()
}
