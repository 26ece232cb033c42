//! Replay throughput: a 10,000-frame simulated detection log replayed in memory, one thread.
//!
//! - `replay/three-boxes/10000`: decode every record, perceive, PP and the paper-mode filter,
//!   i.e. everything `pqs replay --filter pqs` does per frame; the map's derivation is done once
//!   outside the timed loop.
//! - `replay/warehouse-24/10000`: the same on the shipped warehouse map (396 observable
//!   regions), where PP and the prediction dominate.
//! - `replay-best/three-boxes/10000` and `replay-best/warehouse-24/10000`: the same with the
//!   particle tracker of the best mode added (what `pqs replay` runs by default); on the
//!   warehouse, more landmarks are in range of each particle, and the tracker is most of what
//!   the live node's latency there is made of.
//! - `replay-annotated/three-boxes/10000`: paper mode writing the annotated log of `pqs replay
//!   --filter pqs -o` (every input record copied, the per-frame topics, the map and belief
//!   markers, the true path) into memory through its writer thread, finished (summary written).
//! - `decode/three-boxes/10000`: MCAP and CDR decoding alone.
//!
//! The log is also written to `target/bench-replay-10000.mcap` for `scripts/bench_replay.sh`,
//! which times Python's mcap-ros2-support on the same file.

use std::hint::black_box;
use std::io::Cursor;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use pqs_engine::LocalizerOptions;
use pqs_filter::Mode;
use pqs_log::annotate::Annotator;
use pqs_log::replay::{Replay, ReplayOptions};
use pqs_log::{BackgroundWriter, LogReader, LogRecord, LogWriter};
use pqs_ros::decode;
use pqs_ros::msgs::Detection2DArray;
use pqs_sim::{SimOptions, simulate};
use roc_core::{Map, QualitativeMap, THREE_BOXES_TOML};

const FRAMES: u64 = 10_000;

/// The shipped warehouse map.
const WAREHOUSE_TOML: &str = include_str!("../../../maps/warehouse_24.toml");

fn log_bytes(qmap: &QualitativeMap) -> Vec<u8> {
    let options = SimOptions {
        seed: 42,
        duration: FRAMES as f64 / 30.0,
        ..SimOptions::default()
    };
    let writer = LogWriter::new(Cursor::new(Vec::new()), "bench").expect("writer");
    let (out, summary) = simulate(qmap, &options, writer, |_| {}).expect("simulate");
    assert_eq!(summary.frames, FRAMES);
    out.into_inner()
}

fn bench_replay(c: &mut Criterion) {
    let derive = |toml: &str| {
        let map = Map::from_toml(toml).expect("shipped map");
        std::sync::Arc::new(QualitativeMap::derive(map).expect("regions"))
    };
    let qmap = derive(THREE_BOXES_TOML);
    let bytes = log_bytes(&qmap);
    let target = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target");
    let _ = std::fs::write(target.join("bench-replay-10000.mcap"), &bytes);
    let warehouse = derive(WAREHOUSE_TOML);
    let warehouse_bytes = log_bytes(&warehouse);

    for (group_name, case, qmap, bytes, modes, samples) in [
        (
            "replay",
            "three-boxes",
            &qmap,
            &bytes,
            vec![Mode::Paper],
            20,
        ),
        (
            "replay",
            "warehouse-24",
            &warehouse,
            &warehouse_bytes,
            vec![Mode::Paper],
            10,
        ),
        (
            "replay-best",
            "three-boxes",
            &qmap,
            &bytes,
            vec![Mode::Paper, Mode::Best],
            10,
        ),
        (
            "replay-best",
            "warehouse-24",
            &warehouse,
            &warehouse_bytes,
            vec![Mode::Paper, Mode::Best],
            10,
        ),
    ] {
        let mut group = c.benchmark_group(group_name);
        group.throughput(Throughput::Elements(FRAMES));
        group.sample_size(samples);
        group.bench_function(format!("{case}/{FRAMES}"), |b| {
            b.iter_batched(
                || {
                    Replay::new(ReplayOptions {
                        qmap: Some(qmap.clone()),
                        localizer: LocalizerOptions {
                            modes: modes.clone(),
                            ..LocalizerOptions::default()
                        },
                        ..ReplayOptions::default()
                    })
                    .expect("replay")
                },
                |mut replay| {
                    // As `pqs replay` reads: records visited in the reader's buffer, no copy.
                    let mut reader = LogReader::new(bytes.as_slice());
                    reader
                        .visit(|record, _| {
                            black_box(replay.feed(&record).expect("feed"));
                            true
                        })
                        .expect("whole log");
                    assert_eq!(replay.frames(), FRAMES);
                    replay
                },
                BatchSize::LargeInput,
            )
        });
        group.finish();
    }

    let mut group = c.benchmark_group("replay-annotated");
    group.throughput(Throughput::Elements(FRAMES));
    group.sample_size(10);
    group.bench_function(format!("three-boxes/{FRAMES}"), |b| {
        b.iter_batched(
            || {
                let replay = Replay::new(ReplayOptions {
                    qmap: Some(qmap.clone()),
                    localizer: LocalizerOptions {
                        modes: vec![Mode::Paper],
                        ..LocalizerOptions::default()
                    },
                    ..ReplayOptions::default()
                })
                .expect("replay");
                let out = Cursor::new(Vec::with_capacity(8 * bytes.len()));
                let writer = BackgroundWriter::new(out, "bench").expect("writer");
                (replay, writer)
            },
            |(mut replay, mut writer)| {
                let mut annotator = Annotator::new();
                let mut reader = LogReader::new(bytes.as_slice());
                reader
                    .visit(|record, _| {
                        let frame = replay.feed(&record).expect("feed");
                        annotator
                            .record(&mut writer, &replay, &record, frame.as_ref())
                            .expect("annotate");
                        true
                    })
                    .expect("whole log");
                annotator.finish(&mut writer).expect("path");
                let out = writer.finish().expect("finish").into_inner();
                assert_eq!(replay.frames(), FRAMES);
                black_box(out.len())
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();

    let mut group = c.benchmark_group("decode");
    group.throughput(Throughput::Elements(FRAMES));
    group.sample_size(20);
    group.bench_function("three-boxes/10000", |b| {
        b.iter(|| {
            let mut reader = LogReader::new(bytes.as_slice());
            let mut n = 0u64;
            reader
                .visit(|record, _| {
                    if let LogRecord::Message { channel, data, .. } = record
                        && channel.topic == "/camera/detections"
                    {
                        let m: Detection2DArray = decode(data).expect("decode");
                        n += black_box(m.detections.len()) as u64 + 1;
                    }
                    true
                })
                .expect("whole log");
            n
        })
    });
    group.finish();
}

criterion_group!(benches, bench_replay);
criterion_main!(benches);
