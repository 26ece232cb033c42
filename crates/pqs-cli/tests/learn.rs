//! `pqs map learn`'s log side: it never reads the map attached to a log, and replays on a
//! learned map score against the true pose mapped into its frame.

use std::io::Cursor;
use std::sync::Arc;

use pqs_cli::learn_log::{LearnLogOptions, learn_from_log};
use pqs_cli::log::{LogReader, LogRecord, LogWriter};
use pqs_cli::replay::{Replay, ReplayOptions};
use pqs_cli::sim::{SimOptions, simulate};
use pqs_filter::Mode;
use pqs_learn::{LearnOptions, MapFileOptions};
use roc_core::camera::Intrinsics;
use roc_core::{Map, QualitativeMap, THREE_BOXES_TOML};

fn simulated(seconds: f64) -> (Arc<QualitativeMap>, Vec<u8>) {
    let qmap = Arc::new(
        QualitativeMap::derive(Map::from_toml(THREE_BOXES_TOML).expect("map")).expect("qmap"),
    );
    let writer = LogWriter::new(Cursor::new(Vec::new()), "test").expect("writer");
    let options = SimOptions {
        duration: seconds,
        seed: 1,
        ..SimOptions::default()
    };
    let (out, _) = simulate(&qmap, &options, writer, |_| {}).expect("simulate");
    (qmap, out.into_inner())
}

/// The same log without its attachments (the map `pqs simulate` stores).
fn without_attachments(bytes: &[u8]) -> Vec<u8> {
    let mut writer = LogWriter::new(Cursor::new(Vec::new()), "test").expect("writer");
    let mut attachments = 0;
    LogReader::new(bytes)
        .visit(|record, _| {
            match record {
                LogRecord::Message {
                    channel,
                    sequence,
                    log_time,
                    publish_time,
                    data,
                } => writer
                    .copy(&channel, sequence, log_time, publish_time, data)
                    .expect("copy"),
                LogRecord::Attachment { .. } => attachments += 1,
                _ => {}
            }
            true
        })
        .expect("read");
    assert_eq!(attachments, 1, "the simulated log stores its map");
    writer.finish().expect("finish").into_inner()
}

fn learn(bytes: &[u8]) -> String {
    let map = Map::from_toml(THREE_BOXES_TOML).expect("map");
    let options = LearnLogOptions {
        detections_topic: None,
        odometry_topic: None,
        camera_info_topic: None,
        camera_yaw: map.camera.yaw,
        mount_height: map.camera.mount_height,
        fallback_intrinsics: Intrinsics::from_camera(&map.camera),
    };
    learn_from_log(
        bytes,
        "sim.mcap",
        &options,
        &LearnOptions::default(),
        &MapFileOptions::default(),
        |_| {},
    )
    .expect("learns")
    .toml
}

#[test]
fn learning_never_reads_the_map_attached_to_the_log() {
    let (_, bytes) = simulated(60.0);
    let stripped = without_attachments(&bytes);
    assert_ne!(bytes, stripped);
    let text = learn(&bytes);
    assert_eq!(text, learn(&stripped));
    assert!(
        Map::from_toml(&text).expect("loads").landmarks().len() == 3,
        "{text}"
    );
}

fn best_report(bytes: &[u8], qmap: Arc<QualitativeMap>, truth_frame: Option<[f64; 3]>) -> String {
    let mut replay = Replay::new(ReplayOptions {
        qmap: Some(qmap),
        modes: vec![Mode::Paper, Mode::Best],
        truth_frame,
        ..ReplayOptions::default()
    })
    .expect("replay");
    LogReader::new(bytes)
        .visit(|record, _| {
            replay.feed(&record).expect("feed");
            true
        })
        .expect("read");
    replay.report().expect("report").to_json().to_string()
}

#[test]
fn scoring_by_the_true_pose_in_the_maps_own_frame_is_scoring_by_region_id() {
    let (qmap, bytes) = simulated(20.0);
    assert_eq!(
        best_report(&bytes, qmap.clone(), None),
        best_report(&bytes, qmap, Some([0.0, 0.0, 0.0]))
    );
}
