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
    // The worst case on the robot's loop: driving past a box that fills the frame.
    let close = pqs_vision::synthetic::paint(
        640,
        480,
        &[pqs_vision::synthetic::PaintedBox {
            rgb: THREE_BOXES_COLOURS[0],
            x0: 0,
            y0: 0,
            x1: 640,
            y1: 480,
            depth_m: 0.9,
        }],
    );
    group.bench_function("close-box/640x480", |b| {
        b.iter(|| {
            let color = close.color().expect("valid frame");
            let depth = close.depth().expect("valid frame");
            seg.detections(&color, Some(&depth), &mut out)
                .expect("segments");
            black_box(out.len())
        })
    });
    group.finish();

    // Why the hand-written morphology and labelling: the same work on the three full-frame
    // masks, by imageproc (distance transforms, a u32 label image) and by this crate.
    let (w, h) = (frame.width as usize, frame.height as usize);
    let masks: Vec<Vec<u8>> = THREE_BOXES_COLOURS
        .iter()
        .map(|rgb| {
            let shaded = rgb.map(|v| (f64::from(v) * 0.55) as u8);
            frame
                .rgb
                .chunks_exact(3)
                .map(|p| u8::from(p == rgb || p == shaded))
                .collect()
        })
        .collect();
    let mut group = c.benchmark_group("clean");
    group.throughput(Throughput::Elements(1));
    group.bench_function("imageproc/3x640x480", |b| {
        b.iter(|| {
            let mut n = 0;
            for m in &masks {
                let img = image::GrayImage::from_raw(
                    w as u32,
                    h as u32,
                    m.iter().map(|v| v * 255).collect(),
                )
                .expect("size");
                let opened =
                    imageproc::morphology::open(&img, imageproc::distance_transform::Norm::LInf, 1);
                let closed = imageproc::morphology::close(
                    &opened,
                    imageproc::distance_transform::Norm::LInf,
                    2,
                );
                let labels = imageproc::region_labelling::connected_components(
                    &closed,
                    imageproc::region_labelling::Connectivity::Eight,
                    image::Luma([0u8]),
                );
                n += labels.as_raw().iter().max().copied().unwrap_or(0);
            }
            black_box(n)
        })
    });
    let mut scratch = Vec::new();
    let mut work = vec![0u8; w * h];
    let mut labeller = pqs_vision::components::Labeller::default();
    group.bench_function("pqs-vision/3x640x480", |b| {
        b.iter(|| {
            let mut n = 0;
            for m in &masks {
                work.copy_from_slice(m);
                pqs_vision::morphology::open(&mut work, w, 1, &mut scratch);
                pqs_vision::morphology::close(&mut work, w, 2, &mut scratch);
                labeller.label(&work, w);
                n += labeller.components.len();
            }
            black_box(n)
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
