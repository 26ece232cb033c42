//! Segmentation of one 640×480 RGB-D pair of the three-box scene (issue 5: ≥ 300 frames/s on
//! one core, ten times the Kinect's 30 Hz).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pqs_vision::synthetic::{THREE_BOXES_COLOURS, three_boxes_640x480};
use pqs_vision::{SegmentOptions, Segmenter, Target};
use roc_core::camera::Intrinsics;

fn bench(c: &mut Criterion) {
    let frame = three_boxes_640x480();
    let targets = ["r", "g", "b"]
        .iter()
        .zip(THREE_BOXES_COLOURS)
        .map(|(id, rgb)| Target {
            landmark: (*id).into(),
            rgb,
            depth_offset_m: 0.2,
        })
        .collect();
    let k = Intrinsics::from_camera(&roc_core::Camera::default());
    let mut seg = Segmenter::new(targets, k, SegmentOptions::default());
    let mut out = Vec::new();
    let mut group = c.benchmark_group("segment");
    group.throughput(Throughput::Elements(1));
    group.bench_function("three-boxes/640x480", |b| {
        b.iter(|| {
            let color = frame.color().expect("valid frame");
            let depth = frame.depth().expect("valid frame");
            seg.detections(&color, Some(&depth), &mut out)
                .expect("segments");
            black_box(out.len())
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
