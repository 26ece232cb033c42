//! The transforms between a simulated log's frames, as `/tf` and `/tf_static` carry them, so
//! viewers (Foxglove, RViz) place the detections' optical frame, the odometry and the map
//! together: `map → odom → base_link → camera_optical_frame`.

use pqs_ros::msgs::{Header, Point, Quaternion, TfMessage, Time, Transform, TransformStamped};
use pqs_ros::topics::{BASE_FRAME, MAP_FRAME, ODOM_FRAME, OPTICAL_FRAME};
use roc_core::map::Camera;

use crate::motion::Pose2;

/// `base_link_from_camera_optical`: the optical axes (z forward, x right, y down) of REP 103's
/// camera convention in the body frame (x forward, y left, z up).
const BASE_FROM_OPTICAL_AXES: Quaternion = Quaternion {
    x: -0.5,
    y: 0.5,
    z: -0.5,
    w: 0.5,
};

fn stamped(time_ns: u64, parent: &str, child: &str, transform: Transform) -> TransformStamped {
    TransformStamped {
        header: Header {
            stamp: Time::from_nanos(time_ns),
            frame_id: parent.to_owned(),
        },
        child_frame_id: child.to_owned(),
        transform,
    }
}

fn planar(p: Pose2) -> Transform {
    Transform {
        translation: Point {
            x: p.x,
            y: p.y,
            z: 0.0,
        },
        rotation: Quaternion::from_yaw(p.yaw),
    }
}

/// `/tf_static`: the camera's mounting, `base_link_from_camera_optical_frame` (at the robot's
/// centre, `camera.mount_height` up, turned `camera.yaw` from the heading).
pub fn camera_mount(time_ns: u64, camera: &Camera) -> TfMessage {
    let mount = Transform {
        translation: Point {
            x: 0.0,
            y: 0.0,
            z: camera.mount_height,
        },
        rotation: Quaternion::from_yaw(camera.yaw).then(&BASE_FROM_OPTICAL_AXES),
    };
    TfMessage {
        transforms: vec![stamped(time_ns, BASE_FRAME, OPTICAL_FRAME, mount)],
    }
}

/// `/tf`: `map_from_odom` (the true pose composed with the inverse of the odometry's, so the
/// robot stands where it truly is in the map) and `odom_from_base_link` (the odometry).
pub fn moving_frames(time_ns: u64, truth: Pose2, odometry: Pose2) -> TfMessage {
    let map_from_odom = truth.isometry() * odometry.isometry().inverse();
    let map_from_odom = Pose2 {
        x: map_from_odom.translation.x,
        y: map_from_odom.translation.y,
        yaw: map_from_odom.rotation.angle(),
    };
    TfMessage {
        transforms: vec![
            stamped(time_ns, MAP_FRAME, ODOM_FRAME, planar(map_from_odom)),
            stamped(time_ns, ODOM_FRAME, BASE_FRAME, planar(odometry)),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    /// What a viewer does with a simulated log: every noise-free detection's centre, carried
    /// from the optical frame through `/tf_static` and `/tf` to the map, lands on its box's
    /// centre (footprint centroid, half its height up), in every frame `/tf` is stamped with.
    #[test]
    fn detections_land_on_their_boxes_through_tf() {
        use std::collections::HashMap;

        use pqs_log::{LogReader, LogRecord, LogWriter};
        use pqs_ros::decode;
        use pqs_ros::msgs::Detection2DArray;
        use pqs_ros::topics::{DETECTIONS, TF, TF_STATIC};
        use roc_core::{Map, QualitativeMap, THREE_BOXES_TOML};

        let qmap = QualitativeMap::derive(Map::from_toml(THREE_BOXES_TOML).expect("map"))
            .expect("regions");
        let mut options = crate::SimOptions {
            seed: 3,
            duration: 20.0,
            runs: 2,
            ..crate::SimOptions::default()
        };
        options.noise.pixel_sigma = 0.0;
        options.noise.depth_k = 0.0;
        options.people.per_minute = 0.0;
        let writer = LogWriter::new(std::io::Cursor::new(Vec::new()), "test").expect("writer");
        let (out, _) = crate::simulate(&qmap, &options, writer, |_| {}).expect("simulate");
        let bytes = out.into_inner();

        let mut mount = Vec::new();
        let mut moving: HashMap<u64, Vec<TransformStamped>> = HashMap::new();
        let mut detections = Vec::new();
        let mut latched = false;
        let mut reader = LogReader::new(bytes.as_slice());
        while let Some(record) = reader.next_record() {
            let LogRecord::Message { channel, data, .. } = record.expect("record") else {
                continue;
            };
            match channel.topic.as_str() {
                TF_STATIC => {
                    mount.extend(decode::<TfMessage>(data).expect("tf").transforms);
                    latched = channel.metadata["offered_qos_profiles"].contains("durability: 1");
                }
                TF => {
                    for t in decode::<TfMessage>(data).expect("tf").transforms {
                        moving.entry(t.header.stamp.to_nanos()).or_default().push(t);
                    }
                }
                DETECTIONS => detections.push(decode::<Detection2DArray>(data).expect("dets")),
                _ => {}
            }
        }
        assert!(latched, "/tf_static is transient local");
        assert_eq!(mount.len(), 1, "one mounting");
        assert_eq!(
            (
                mount[0].header.frame_id.as_str(),
                mount[0].child_frame_id.as_str()
            ),
            (BASE_FRAME, OPTICAL_FRAME)
        );
        let landmarks = qmap.map().landmarks();
        let mut checked = 0;
        for d in &detections {
            let Some(tf) = moving.get(&d.header.stamp.to_nanos()) else {
                continue;
            };
            let [map_from_odom, odom_from_base] = [&tf[0], &tf[1]];
            assert_eq!(map_from_odom.child_frame_id, ODOM_FRAME);
            assert_eq!(odom_from_base.child_frame_id, BASE_FRAME);
            assert_eq!(d.header.frame_id, OPTICAL_FRAME);
            for det in &d.detections {
                let p = det.results[0].pose.pose.position;
                if p.z <= 0.0 {
                    continue; // beyond the depth range: no centre
                }
                let map_from_optical = map_from_odom
                    .transform
                    .then(&odom_from_base.transform)
                    .then(&mount[0].transform);
                let in_map = map_from_optical.apply([p.x, p.y, p.z]);
                let id = &det.results[0].hypothesis.class_id;
                let l = landmarks.iter().find(|l| &l.id == id).expect("landmark");
                let c = l.footprint.centroid();
                let expected = [c.x, c.y, 0.5 * l.height];
                assert!(
                    in_map
                        .iter()
                        .zip(&expected)
                        .all(|(a, b)| (a - b).abs() < 1e-6),
                    "{id}: {in_map:?} against {expected:?}"
                );
                checked += 1;
            }
        }
        assert!(checked > 100, "{checked} detections checked");
    }

    #[test]
    fn the_optical_axes_point_where_the_camera_looks() {
        let camera = Camera {
            yaw: std::f64::consts::FRAC_PI_2,
            ..Camera::default()
        };
        let m = camera_mount(0, &camera);
        let q = m.transforms[0].transform.rotation;
        // Turned 90° left: forward (optical z) is the body's +y, right (x) its +x, down -z.
        assert!(close(q.rotate([0.0, 0.0, 1.0]), [0.0, 1.0, 0.0]));
        assert!(close(q.rotate([1.0, 0.0, 0.0]), [1.0, 0.0, 0.0]));
        assert!(close(q.rotate([0.0, 1.0, 0.0]), [0.0, 0.0, -1.0]));
        assert_eq!(m.transforms[0].transform.translation.z, camera.mount_height);
    }

    #[test]
    fn map_from_odom_then_odometry_is_the_true_pose() {
        let truth = Pose2 {
            x: 3.0,
            y: -1.0,
            yaw: 2.5,
        };
        let odometry = Pose2 {
            x: 0.4,
            y: 0.7,
            yaw: -0.3,
        };
        let tf = moving_frames(0, truth, odometry);
        let pose = |t: &Transform| Pose2 {
            x: t.translation.x,
            y: t.translation.y,
            yaw: t.rotation.yaw(),
        };
        let composed = pose(&tf.transforms[0].transform).isometry()
            * pose(&tf.transforms[1].transform).isometry();
        assert!((composed.translation.vector - truth.isometry().translation.vector).norm() < 1e-12);
        assert!((composed.rotation.angle() - truth.yaw).abs() < 1e-12);
    }
}
