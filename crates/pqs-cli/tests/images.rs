//! Issue 5, item 4: the image path on a simulated log with RGB-D images.
//! - Against the simulator's true visible boxes (`/pqs/ground_truth/visible_boxes`), the
//!   segmented boxes of landmarks at least half visible have IoU ≥ 0.9 in ≥ 95 % of frames.
//! - End-to-end accuracy from images is within 5 points of the detection path on the same log.
//!   The log's simulated detector misses no landmark at random (`miss_rate` 0): with the
//!   default 20 % misses the detection path is handicapped and the image path wins by more.
//!
//! The figures are printed (`cargo test -p pqs-cli --test images -- --nocapture`).

use std::io::Cursor;
use std::sync::Arc;

use pqs_cli::log::{LogReader, LogRecord, LogWriter};
use pqs_cli::replay::{Replay, ReplayOptions, Source, TopicChoice};
use pqs_cli::ros::msgs::{Detection2DArray, Image};
use pqs_cli::ros::{decode, decode_borrowed};
use pqs_cli::sim::render::{COLOR_TOPIC, DEPTH_TOPIC, ImageOptions, TRUE_BOXES_TOPIC};
use pqs_cli::sim::{SimOptions, simulate};
use pqs_vision::{ColorImage, DepthImage, SegmentOptions, Segmenter};
use roc_core::camera::Intrinsics;
use roc_core::{Map, QualitativeMap, THREE_BOXES_TOML};

/// 60 s at 10 Hz: 600 frames, each with an RGB-D pair (about one loop of the landmarks).
fn simulated() -> (Arc<QualitativeMap>, Vec<u8>) {
    let qmap =
        QualitativeMap::derive(Map::from_toml(THREE_BOXES_TOML).expect("map")).expect("qmap");
    let writer = LogWriter::new(Cursor::new(Vec::new()), "test").expect("writer");
    let mut options = SimOptions {
        duration: 60.0,
        detection_hz: 10.0,
        images: Some(ImageOptions {
            rate_hz: 10.0,
            ..ImageOptions::default()
        }),
        ..SimOptions::default()
    };
    options.noise.miss_rate = 0.0;
    options.noise.miss_per_hidden = 0.0;
    let (out, summary) = simulate(&qmap, &options, writer, |_| {}).expect("simulate");
    assert_eq!(summary.frames, 600);
    assert_eq!(summary.images, 600);
    (Arc::new(qmap), out.into_inner())
}

fn iou(a: [f64; 4], b: [f64; 4]) -> f64 {
    let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = w * h;
    let area = |r: [f64; 4]| (r[2] - r[0]) * (r[3] - r[1]);
    inter / (area(a) + area(b) - inter)
}

fn segmented_boxes_match_the_truth(qmap: &QualitativeMap, bytes: &[u8]) {
    let map = qmap.map();
    let mut seg = Segmenter::for_map(
        map,
        Intrinsics::from_camera(&map.camera),
        SegmentOptions::default(),
    );
    let mut reader = LogReader::new(bytes);
    let (mut color, mut depth): (Vec<u8>, Vec<u8>) = (Vec::new(), Vec::new());
    let mut size = (0, 0);
    let (mut frames, mut good_frames, mut pairs, mut good_pairs) = (0u32, 0u32, 0u32, 0u32);
    let mut worst = 1.0f64;
    while let Some(record) = reader.next_record() {
        let LogRecord::Message { channel, data, .. } = record.expect("record") else {
            continue;
        };
        if channel.topic == COLOR_TOPIC || channel.topic == DEPTH_TOPIC {
            let m: Image<'_> = decode_borrowed(data).expect("image");
            size = (m.width, m.height);
            let buf = if channel.topic == COLOR_TOPIC {
                &mut color
            } else {
                &mut depth
            };
            buf.clear();
            buf.extend_from_slice(m.data);
            continue;
        }
        if channel.topic != TRUE_BOXES_TOPIC {
            continue;
        }
        let truth: Detection2DArray = decode(data).expect("true boxes");
        let c = ColorImage::from_ros(&color, size.0, size.1, 3 * size.0, "rgb8").expect("colour");
        let d =
            DepthImage::from_ros(&depth, size.0, size.1, 2 * size.0, "16UC1", 0).expect("depth");
        let segments = seg.segment(&c, Some(&d)).expect("segments").to_vec();
        let mut all_good = true;
        let mut any = false;
        for t in &truth.detections {
            let r = &t.results[0];
            if r.hypothesis.score < 0.5 {
                continue;
            }
            any = true;
            let b = &t.bbox;
            let want = [
                b.center.position.x - 0.5 * b.size_x,
                b.center.position.y - 0.5 * b.size_y,
                b.center.position.x + 0.5 * b.size_x,
                b.center.position.y + 0.5 * b.size_y,
            ];
            let got = segments
                .iter()
                .find(|s| seg.targets()[s.target].landmark == r.hypothesis.class_id)
                .map_or(0.0, |s| {
                    iou(
                        want,
                        [s.bbox.u_min, s.bbox.v_min, s.bbox.u_max, s.bbox.v_max],
                    )
                });
            worst = worst.min(got);
            if got < 0.9 && pairs - good_pairs < 4 {
                println!(
                    "  low IoU {got:.3}: {} visible {:.2}, true {want:?}, segmented {:?}",
                    r.hypothesis.class_id,
                    r.hypothesis.score,
                    segments
                        .iter()
                        .find(|s| seg.targets()[s.target].landmark == r.hypothesis.class_id)
                        .map(|s| s.bbox)
                );
            }
            pairs += 1;
            if got >= 0.9 {
                good_pairs += 1;
            } else {
                all_good = false;
            }
        }
        if any {
            frames += 1;
            good_frames += u32::from(all_good);
        }
    }
    let share = f64::from(good_frames) / f64::from(frames.max(1));
    println!(
        "IoU ≥ 0.9 for every landmark at least half visible: {good_frames}/{frames} frames ({:.1} %); \
         {good_pairs}/{pairs} boxes ({:.1} %); worst IoU {worst:.3}",
        100.0 * share,
        100.0 * f64::from(good_pairs) / f64::from(pairs.max(1))
    );
    assert!(
        frames >= 300,
        "{frames} frames with a half-visible landmark"
    );
    assert!(share >= 0.95, "{:.1} %", 100.0 * share);
}

fn accuracies(qmap: &Arc<QualitativeMap>, bytes: &[u8], from_images: bool) -> Vec<(String, f64)> {
    let mut replay = Replay::new(ReplayOptions {
        qmap: Some(qmap.clone()),
        topics: TopicChoice {
            from_images,
            ..TopicChoice::default()
        },
        ..ReplayOptions::default()
    })
    .expect("replay");
    let mut reader = LogReader::new(bytes);
    let mut frames = 0;
    while let Some(record) = reader.next_record() {
        let record = record.expect("record");
        frames += u32::from(replay.feed(&record).expect("feed").is_some());
    }
    replay.finish().expect("frames");
    assert_eq!(frames, 600);
    let want = if from_images {
        Source::Images
    } else {
        Source::Detections
    };
    assert_eq!(replay.source(), Some(want));
    assert_eq!(replay.problems().messages(), 0, "{:?}", replay.problems());
    let report = replay.report().expect("report");
    report
        .methods
        .iter()
        .map(|m| (m.name.clone(), 100.0 * m.overall.accuracy().unwrap_or(0.0)))
        .collect()
}

#[test]
fn images_segment_like_the_truth_and_localise_like_detections() {
    let (qmap, bytes) = simulated();
    segmented_boxes_match_the_truth(&qmap, &bytes);
    let detections = accuracies(&qmap, &bytes, false);
    let images = accuracies(&qmap, &bytes, true);
    for ((name, d), (_, i)) in detections.iter().zip(&images) {
        println!(
            "{name}: detections {d:.1} %, images {i:.1} % ({:+.1} points)",
            i - d
        );
    }
    // PP, paper-mode PQS and the published mode (the last) are within 5 points.
    for k in 0..detections.len() {
        let (name, d) = &detections[k];
        let i = images[k].1;
        assert!(
            (i - d).abs() <= 5.0,
            "{name}: detections {d:.1} %, images {i:.1} %"
        );
    }
}
