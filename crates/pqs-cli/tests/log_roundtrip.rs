//! The log library end to end, in memory: simulate → read back → replay, and the vision_msgs
//! 3.x layout decoding to the same frames as 4.x; `pqs map learn`'s log side ([`learn`]).

use std::io::Cursor;

use pqs_engine::LocalizerOptions;
use pqs_log::replay::{Replay, ReplayOptions};
use pqs_log::{LogReader, LogRecord, LogWriter, MAP_ATTACHMENT, MAP_MEDIA_TYPE};
use pqs_ros::msgs::{self, Detection2DArray, StringMsg};
use pqs_ros::topics::*;
use pqs_ros::{decode, schema};
use pqs_sim::{SimOptions, simulate};
use roc_core::{Map, QualitativeMap, THREE_BOXES_TOML};

fn simulated(seconds: f64) -> Vec<u8> {
    let qmap =
        QualitativeMap::derive(Map::from_toml(THREE_BOXES_TOML).expect("map")).expect("qmap");
    let writer = LogWriter::new(Cursor::new(Vec::new()), "test").expect("writer");
    let options = SimOptions {
        duration: seconds,
        ..SimOptions::default()
    };
    let (out, summary) = simulate(&qmap, &options, writer, |_| {}).expect("simulate");
    assert_eq!(summary.frames, (seconds * 30.0).round() as u64);
    out.into_inner()
}

fn replay_frames(bytes: &[u8]) -> Vec<(Option<usize>, Vec<usize>, u8)> {
    let mut replay = Replay::new(ReplayOptions::default()).expect("replay");
    let mut reader = LogReader::new(bytes);
    let mut frames = Vec::new();
    while let Some(record) = reader.next_record() {
        let record = record.expect("record");
        if let Some(f) = replay.feed(&record).expect("feed") {
            frames.push((f.pp, f.outputs, f.objects));
        }
    }
    replay.finish().expect("detections found");
    frames
}

#[test]
fn simulated_log_has_map_and_every_topic() {
    let bytes = simulated(3.0);
    let mut reader = LogReader::new(bytes.as_slice());
    let mut topics = std::collections::BTreeMap::<String, u64>::new();
    let mut map_text = None;
    while let Some(record) = reader.next_record() {
        match record.expect("record") {
            LogRecord::Message { channel, data, .. } => {
                *topics.entry(channel.topic.clone()).or_default() += 1;
                if channel.topic == GROUND_TRUTH_REGION {
                    let region: StringMsg = decode(data).expect("region");
                    assert!(region.data.starts_with('R') || region.data.starts_with('N'));
                }
                if channel.topic == DETECTIONS {
                    assert_eq!(
                        schema::detection_layout(&String::from_utf8_lossy(&channel.schema_data)),
                        Ok(Some(schema::DetectionLayout::V4))
                    );
                }
            }
            LogRecord::Attachment { name, data, .. } if name == MAP_ATTACHMENT => {
                map_text = Some(String::from_utf8(data.to_vec()).expect("utf-8"));
            }
            _ => {}
        }
    }
    assert_eq!(map_text.as_deref(), Some(THREE_BOXES_TOML));
    assert_eq!(topics[DETECTIONS], 90);
    assert_eq!(topics[GROUND_TRUTH_REGION], 90);
    assert_eq!(topics[GROUND_TRUTH_POSE], 90);
    assert_eq!(topics[ODOMETRY], 30);
    assert_eq!(topics[CAMERA_INFO], 3);
    // The frames the messages name, tied together as viewers need them.
    assert_eq!(topics[TF], 30);
    assert_eq!(topics[TF_STATIC], 1);
}

#[test]
fn vision_msgs_3_layout_gives_the_same_frames() {
    let v4 = simulated(4.0);
    // Rewrite the log with the detections in the 3.x layout.
    let mut writer = writer_with_map();
    let v3_text = schema::full_text_v3(DETECTIONS_TYPE);
    let mut reader = LogReader::new(v4.as_slice());
    while let Some(record) = reader.next_record() {
        let LogRecord::Message {
            channel,
            sequence,
            log_time,
            publish_time,
            data,
        } = record.expect("record")
        else {
            continue;
        };
        if channel.topic == DETECTIONS {
            let m: Detection2DArray = decode(data).expect("v4");
            let old = msgs::v3::Detection2DArray {
                header: m.header,
                detections: m
                    .detections
                    .into_iter()
                    .map(|d| msgs::v3::Detection2D {
                        header: d.header,
                        results: d
                            .results
                            .into_iter()
                            .map(|r| msgs::v3::ObjectHypothesisWithPose {
                                id: r.hypothesis.class_id,
                                score: r.hypothesis.score,
                                pose: r.pose,
                            })
                            .collect(),
                        bbox: msgs::v3::BoundingBox2D {
                            center: msgs::GeometryPose2D {
                                x: d.bbox.center.position.x,
                                y: d.bbox.center.position.y,
                                theta: d.bbox.center.theta,
                            },
                            size_x: d.bbox.size_x,
                            size_y: d.bbox.size_y,
                        },
                        id: d.id,
                    })
                    .collect(),
            };
            let ch = writer
                .channel_with_schema(DETECTIONS, DETECTIONS_TYPE, &v3_text)
                .expect("channel");
            writer.write(ch, log_time, &old).expect("write");
        } else {
            writer
                .copy(&channel, sequence, log_time, publish_time, data)
                .expect("copy");
        }
    }
    let v3 = writer.finish().expect("finish").into_inner();
    let a = replay_frames(&v4);
    assert_eq!(a.len(), 120);
    assert_eq!(a, replay_frames(&v3));
}

/// An in-memory log with the three-box map attached.
fn writer_with_map() -> LogWriter<Cursor<Vec<u8>>> {
    let mut writer = LogWriter::new(Cursor::new(Vec::new()), "test").expect("writer");
    writer
        .attach(
            MAP_ATTACHMENT,
            MAP_MEDIA_TYPE,
            0,
            THREE_BOXES_TOML.as_bytes(),
        )
        .expect("attach");
    writer
}

/// Replays the log, asserting it gives no frame, and returns what was skipped.
fn problems_of_frameless(writer: LogWriter<Cursor<Vec<u8>>>) -> pqs_log::replay::Problems {
    let bytes = writer.finish().expect("finish").into_inner();
    let mut replay = Replay::new(ReplayOptions::default()).expect("replay");
    let mut reader = LogReader::new(bytes.as_slice());
    while let Some(record) = reader.next_record() {
        let frame = replay.feed(&record.expect("record")).expect("feed");
        assert!(frame.is_none());
    }
    replay.problems()
}

#[test]
fn unknown_detection_layout_is_counted_not_decoded() {
    let mut writer = writer_with_map();
    let odd = schema::full_text(DETECTIONS_TYPE).replace("float64 score", "float32 score");
    let ch = writer
        .channel_with_schema(DETECTIONS, DETECTIONS_TYPE, &odd)
        .expect("channel");
    for t in 0..5u64 {
        writer
            .write(ch, t, &Detection2DArray::default())
            .expect("write");
    }
    let p = problems_of_frameless(writer);
    assert_eq!(p.bad_schema, 5);
    assert!(p.examples[0].contains("layout"), "{:?}", p.examples);
}

#[test]
fn wrong_message_encoding_is_counted_not_decoded() {
    let mut writer = writer_with_map();
    let channel = pqs_log::ChannelInfo {
        id: 7,
        topic: DETECTIONS.into(),
        message_encoding: "json".into(),
        metadata: Default::default(),
        schema_id: 1,
        schema_name: DETECTIONS_TYPE.into(),
        schema_encoding: "ros2msg".into(),
        schema_data: schema::full_text(DETECTIONS_TYPE).into_bytes().into(),
    };
    for t in 0..4u64 {
        writer
            .copy(&channel, t as u32, t, t, b"{\"detections\": []}")
            .expect("copy");
    }
    let p = problems_of_frameless(writer);
    assert_eq!(p.wrong_encoding, 4);
    assert!(p.examples[0].contains("json"), "{:?}", p.examples);
}

/// `pqs map learn`'s log side: it never reads the map attached to a log, and replays on a
/// learned map score against the true pose mapped into its frame.
#[cfg(feature = "learn")]
mod learn {
    use std::io::Cursor;
    use std::sync::Arc;

    use pqs_filter::Mode;
    use pqs_learn::{LearnOptions, MapFileOptions};
    use pqs_log::learn::{LearnLogOptions, learn_from_log};
    use pqs_log::replay::{Replay, ReplayOptions};
    use pqs_log::{LogReader, LogRecord, LogWriter};
    use pqs_sim::{SimOptions, simulate};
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
                    LogRecord::Message { .. } => writer.copy_record(&record).expect("copy"),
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
            // From the log's `/tf_static`: the map's mounting.
            camera_yaw: None,
            mount_height: None,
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

    fn best_report(
        bytes: &[u8],
        qmap: Arc<QualitativeMap>,
        truth_frame: Option<[f64; 3]>,
    ) -> String {
        let mut replay = Replay::new(ReplayOptions {
            qmap: Some(qmap),
            localizer: pqs_engine::LocalizerOptions {
                modes: vec![Mode::Paper, Mode::Best],
                truth_frame,
                ..Default::default()
            },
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
}

/// `pqs demo` and `pqs experiment` localise a simulation as it is made instead of replaying
/// its log: they must get what a replay of the recorded log gets, frame for frame.
#[test]
fn localising_while_simulating_gives_the_replay_of_the_log() {
    use pqs_engine::Localizer;
    use pqs_filter::Mode;
    use pqs_sim::simulate_into;
    use pqs_sim::sink::{LocalizerSink, LogSink, Tee};
    use std::sync::Arc;

    let qmap = Arc::new(
        QualitativeMap::derive(Map::from_toml(THREE_BOXES_TOML).expect("map")).expect("qmap"),
    );
    let modes = vec![Mode::Paper, Mode::Odometry, Mode::Metric];
    let localizer = Localizer::new(
        Arc::clone(&qmap),
        LocalizerOptions {
            modes: modes.clone(),
            ..LocalizerOptions::default()
        },
    )
    .expect("localizer");
    let options = SimOptions {
        seed: 9,
        duration: 15.0,
        runs: 2,
        ..SimOptions::default()
    };
    let writer = LogWriter::new(Cursor::new(Vec::new()), "test").expect("writer");
    let log = LogSink::new(writer, &qmap, &options).expect("log");
    let mut tee = Tee(log, LocalizerSink::new(localizer));
    simulate_into(&qmap, &options, &mut tee, |_| {}).expect("simulate");
    let Tee(log, direct) = tee;
    let direct = direct.into_localizer();
    let bytes = log.finish().expect("log").into_inner();

    let mut replay = Replay::new(ReplayOptions {
        qmap: Some(Arc::clone(&qmap)),
        localizer: LocalizerOptions {
            modes,
            ..LocalizerOptions::default()
        },
        ..ReplayOptions::default()
    })
    .expect("replay");
    let mut reader = LogReader::new(&bytes[..]);
    while let Some(record) = reader.next_record() {
        replay.feed(&record.expect("record")).expect("feed");
    }
    assert_eq!(replay.frames(), 2 * 15 * 30);
    assert_eq!(direct.frames(), replay.frames());
    let replayed = replay.report().expect("report").to_json();
    assert_eq!(direct.report().to_json(), replayed);
    for k in 0..3 {
        assert_eq!(direct.belief(k), replay.belief(k), "belief of mode {k}");
    }
}
