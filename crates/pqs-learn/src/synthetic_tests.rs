//! The learner on recordings made by code (a unit-test module: one test binary per crate links
//! faster in CI): the paper's three boxes seen from a drifting robot
//! circling them (what the camera model of `roc-core` says it would detect).

use crate::{
    Frame, LearnError, LearnOptions, LeftOut, MapFileOptions, Pose2, Recording, Sensor, Sighting,
    compare, learn, to_toml,
};
use nalgebra::{Isometry2, Vector2};
use roc_core::camera::{Intrinsics, modal_boxes, world_from_camera};
use roc_core::{Map, THREE_BOXES_TOML};

/// Laps at 30 Hz around the boxes, 3.5 m from their middle, the camera (facing left) towards
/// them; odometry overestimates distance by 3 % and drifts 0.01 rad per metre.
fn recording(map: &Map, laps: f64, with_depth: bool) -> Recording {
    recording_at(map, laps, with_depth, 3.5)
}

/// [`recording`] on a circle of `radius` m.
fn recording_at(map: &Map, laps: f64, with_depth: bool, radius: f64) -> Recording {
    let (cx, cy) = (1.5, 1.2);
    let frames_per_lap = 900;
    let n = (laps * frames_per_lap as f64) as usize;
    let mut odom = Pose2::default();
    let mut last_true: Option<Pose2> = None;
    let mut frames = Vec::new();
    for i in 0..n {
        let a = std::f64::consts::TAU * i as f64 / frames_per_lap as f64;
        let truth = Pose2 {
            x: cx + radius * a.cos(),
            y: cy + radius * a.sin(),
            yaw: a + std::f64::consts::FRAC_PI_2,
        };
        if let Some(last) = last_true {
            let d = last.between(&truth);
            let dist = d.x.hypot(d.y);
            odom = odom.compose(&Pose2 {
                x: d.x * 1.03,
                y: d.y * 1.03,
                yaw: d.yaw + 0.01 * dist,
            });
        }
        last_true = Some(truth);
        let camera = world_from_camera(
            &Isometry2::new(Vector2::new(truth.x, truth.y), truth.yaw),
            &map.camera,
        );
        let sightings = modal_boxes(map, &camera, &[])
            .into_iter()
            .filter(|b| b.visible_fraction > 0.3)
            .map(|b| Sighting {
                landmark: map.landmarks()[b.landmark].id.clone(),
                bbox: [b.u_min, b.v_min, b.u_max, b.v_max],
                center_optical: with_depth.then_some(b.center_optical),
                color: None,
            })
            .collect::<Vec<_>>();
        if !sightings.is_empty() {
            frames.push(Frame {
                stamp_ns: i as u64 * 33_333_333,
                odom,
                sightings,
            });
        }
    }
    Recording {
        frames,
        sensor: Sensor {
            intrinsics: Intrinsics::from_camera(&map.camera),
            yaw: map.camera.yaw,
            mount_height: map.camera.mount_height,
        },
        odom_frame: "odom".into(),
    }
}

fn three_boxes() -> Map {
    Map::from_toml(THREE_BOXES_TOML).expect("shipped map")
}

#[test]
fn the_solver_undoes_odometry_drift_and_the_fits_find_sizes_and_heights() {
    let map = three_boxes();
    let rec = recording(&map, 2.0, true);
    let learned = learn(&rec, &LearnOptions::default()).expect("learns");
    assert_eq!(learned.landmarks.len(), 3, "{:?}", learned.left_out);
    // Odometry alone has drifted far by the end of two laps; the joint estimate has not.
    let text = to_toml(&learned, &rec, "synthetic", &MapFileOptions::default()).expect("toml");
    let learned_map = Map::from_toml(&text).expect("the file loads");
    let c = compare(&learned_map, &map, 2000, 7).expect("compare");
    assert!(c.center_rms < 0.05, "centre RMS {}", c.center_rms);
    assert!(c.size_error_max < 0.1, "{:?}", c.landmarks);
    assert!(
        c.landmarks.iter().all(|l| l.height_error < 0.05),
        "{:?}",
        c.landmarks
    );
    assert!(c.signature_agreement > 0.9, "{}", c.signature_agreement);
    assert!(c.missing.is_empty() && c.extra.is_empty());
    let end_true = learned.trajectory.last().expect("keyframes");
    let end_odom = learned.odometry.last().expect("keyframes");
    assert!(
        (end_true.x - end_odom.x).hypot(end_true.y - end_odom.y) > 0.3,
        "the test's odometry should drift"
    );
    assert!(text.contains("Frame: the odometry frame `odom`"), "{text}");
}

#[test]
fn a_landmark_seen_from_too_few_keyframes_is_left_out_by_name() {
    let map = three_boxes();
    let mut rec = recording(&map, 1.0, true);
    // "g" only in the first 40 frames.
    for f in rec.frames.iter_mut().skip(40) {
        f.sightings.retain(|s| s.landmark != "g");
    }
    let learned = learn(&rec, &LearnOptions::default()).expect("learns the other two");
    let ids: Vec<&str> = learned.landmarks.iter().map(|l| l.id.as_str()).collect();
    assert!(!ids.contains(&"g"), "{ids:?}");
    assert!(
        learned
            .left_out
            .iter()
            .any(|l| matches!(l, LeftOut::TooFewViews { id, .. } if id == "g")),
        "{:?}",
        learned.left_out
    );
}

#[test]
fn a_detector_that_wanders_is_not_a_landmark() {
    let map = three_boxes();
    let mut rec = recording(&map, 1.0, true);
    // A "person" detected at a different place every frame.
    for (k, f) in rec.frames.iter_mut().enumerate() {
        let t = k as f64 * 0.05;
        f.sightings.push(Sighting {
            landmark: "person".into(),
            bbox: [300.0, 100.0, 340.0, 400.0],
            center_optical: Some([1.5 * t.sin(), 0.0, 2.0 + 1.5 * (0.7 * t).cos()]),
            color: None,
        });
    }
    let learned = learn(&rec, &LearnOptions::default()).expect("learns");
    assert_eq!(learned.landmarks.len(), 3);
    assert!(
        learned
            .left_out
            .iter()
            .any(|l| matches!(l, LeftOut::Moving { id, .. } if id == "person")),
        "{:?}",
        learned.left_out
    );
}

#[test]
fn what_a_recording_lacks_is_said() {
    let map = three_boxes();
    assert_eq!(
        learn(&recording(&map, 0.5, false), &LearnOptions::default()),
        Err(LearnError::NoDepth)
    );
    let mut rec = recording(&map, 1.0, true);
    for f in &mut rec.frames {
        f.sightings.retain(|s| s.landmark == "r");
    }
    assert_eq!(
        learn(&rec, &LearnOptions::default()),
        Err(LearnError::TooFewLandmarks { seen: 1, placed: 1 })
    );
}

/// The three-box scene with two landmarks no box fits: a hexagonal column where the red box
/// was, a triangular wedge where the green one was; the blue box stays.
fn column_wedge_and_box() -> Map {
    let hexagon: Vec<String> = (0..6)
        .map(|k| {
            let a = std::f64::consts::TAU * f64::from(k) / 6.0 + 0.3;
            format!("[{:.4}, {:.4}]", 0.35 * a.cos(), 0.35 * a.sin())
        })
        .collect();
    let toml = THREE_BOXES_TOML
        .replace(
            "center = [0.0, 0.0]\nsize = [0.6, 0.4]\nyaw_deg = 0.0",
            &format!("polygon = [{}]", hexagon.join(", ")),
        )
        .replace(
            "center = [3.2, 0.6]\nsize = [0.4, 0.4]\nyaw_deg = 15.0",
            "polygon = [[2.9, 0.3], [3.6, 0.5], [3.1, 1.0]]",
        );
    Map::from_toml(&toml).expect("polygon map")
}

#[test]
fn a_landmark_no_box_fits_is_learned_as_its_polygon_and_boxes_stay_boxes() {
    let map = column_wedge_and_box();
    assert!(map.landmarks()[0].footprint.vertices().len() == 6);
    // 5 m out, every landmark stays in the image all round: seen from every side.
    let rec = recording_at(&map, 2.0, true, 5.0);
    let learned = learn(&rec, &LearnOptions::default()).expect("learns");
    let by_id = |id: &str| learned.landmarks.iter().find(|l| l.id == id).expect(id);
    let (column, wedge, blue) = (by_id("r"), by_id("g"), by_id("b"));
    assert!(column.polygon.is_some() && wedge.polygon.is_some());
    assert_eq!(blue.polygon, None, "a box is written as a box");
    let text = to_toml(&learned, &rec, "synthetic", &MapFileOptions::default()).expect("toml");
    assert!(text.contains("polygon = "), "{text}");
    let learned_map = Map::from_toml(&text).expect("the file loads");
    // Overlap with the truth, the learned map brought into its frame (`truth_from_learned`).
    let (rotation, [tx, ty]) = crate::alignment(&learned_map, &map).expect("aligned");
    let (s, c) = rotation.sin_cos();
    for id in ["r", "g", "b"] {
        let vertices = |m: &Map, aligned: bool| -> Vec<[f64; 2]> {
            let l = &m.landmarks()[m.landmark_index(id).expect(id)];
            l.footprint
                .vertices()
                .iter()
                .map(|p| {
                    if aligned {
                        [c * p.x - s * p.y + tx, s * p.x + c * p.y + ty]
                    } else {
                        [p.x, p.y]
                    }
                })
                .collect()
        };
        let overlap =
            crate::visual_hull::iou(&vertices(&map, false), &vertices(&learned_map, true));
        assert!(overlap > 0.8, "{id}: IoU {overlap:.3}");
    }
    let c = compare(&learned_map, &map, 2000, 7).expect("compare");
    assert!(c.center_rms < 0.05, "centre RMS {}", c.center_rms);
    assert!(c.size_error_max < 0.1, "{:?}", c.landmarks);
}

#[test]
fn a_box_seen_from_one_side_gets_its_depth_from_its_bottom_row() {
    // A sixth of a lap: each box is seen from an arc of some 40-60 degrees, where the edges
    // alone leave the extent along the rays nearly free.
    let c = learned_over_a_sixth_of_a_lap(&three_boxes());
    assert!(c.size_error_max < 0.05, "{:?}", c.landmarks);
}

/// The map learned from a sixth of a lap of [`recording`], compared with `map`.
fn learned_over_a_sixth_of_a_lap(map: &Map) -> crate::Comparison {
    let rec = recording(map, 0.17, true);
    let learned = learn(&rec, &LearnOptions::default()).expect("learns");
    let text = to_toml(&learned, &rec, "sixth", &MapFileOptions::default()).expect("toml");
    compare(&Map::from_toml(&text).expect("loads"), map, 500, 3).expect("compare")
}

#[test]
fn a_landmark_seen_whole_from_one_direction_only_is_flagged_and_one_seen_all_round_is_not() {
    let map = three_boxes();
    let all_round = learn(&recording(&map, 1.0, true), &LearnOptions::default()).expect("learns");
    assert!(
        all_round.landmarks.iter().all(|l| !l.extent_uncertain()),
        "{:?}",
        all_round.landmarks
    );
    // A glimpse: 11 degrees of a lap, with keyframes close enough to place the boxes.
    let options = LearnOptions {
        keyframe_distance: 0.08,
        ..LearnOptions::default()
    };
    let glimpse = learn(&recording(&map, 0.03, true), &options).expect("learns");
    assert!(!glimpse.landmarks.is_empty());
    assert!(
        glimpse.landmarks.iter().all(|l| l.extent_uncertain()),
        "{:?}",
        glimpse.landmarks
    );
}

/// A sofa (0.6 m deep, 1.6 m wide) with a low table in front of it, both facing the middle of
/// the robot's arc.
fn sofa_behind_a_table() -> Map {
    let head = &THREE_BOXES_TOML[..THREE_BOXES_TOML.find("[[landmark]]").expect("landmarks")];
    let toml = format!(
        "{head}[[landmark]]\nid = \"sofa\"\ncenter = [1.5, 1.2]\nsize = [0.6, 1.6]\nyaw_deg = 30.0\n\
         height = 0.8\n\n[[landmark]]\nid = \"table\"\ncenter = [2.626, 1.85]\n\
         size = [0.5, 1.0]\nyaw_deg = 30.0\nheight = 0.4\n"
    );
    Map::from_toml(&toml).expect("sofa map")
}

#[test]
fn a_landmark_seen_behind_a_nearer_one_gets_its_depth_from_the_bottom_row_beside_it() {
    // A sixth of a lap centred on the way the sofa faces: the table hides the middle of the
    // sofa's bottom row and often its edges, so the columns beside the table measure its
    // depth (without them: 6.5 % here, and 65 % on a 60-s log of `room_6`, seed 6).
    let c = learned_over_a_sixth_of_a_lap(&sofa_behind_a_table());
    assert!(c.size_error_max < 0.05, "{:?}", c.landmarks);
}
