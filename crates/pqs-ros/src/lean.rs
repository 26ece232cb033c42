//! Lean decoders for a replay's two busiest topics: the fields PQS reads, every other field
//! read and checked as the full decoders check it (lengths, UTF-8) but not kept.
//!
//! The full mirrors in [`msgs`](crate::msgs) hold a 36-value covariance per hypothesis (two
//! per odometry message) and a string per frame id; building, moving and dropping them was a
//! tenth of a paper-mode replay of `warehouse_24`. What these decoders accept and reject is
//! what [`decode`](crate::decode) of the full message accepts and rejects (tested on the same
//! bytes).

use serde::Deserialize;
use serde::de::{self, Deserializer, SeqAccess, Visitor};

use pqs_filter::Detection;

use crate::convert::detection_of;
use crate::msgs::{BoundingBox2D, Pose, Time};
use crate::{CdrError, decode_borrowed};

/// A string read (its length, bytes and UTF-8 checked) and dropped.
struct SkippedString;

impl<'de> Deserialize<'de> for SkippedString {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Any;
        impl Visitor<'_> for Any {
            type Value = SkippedString;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a string")
            }
            fn visit_str<E: de::Error>(self, _: &str) -> Result<SkippedString, E> {
                Ok(SkippedString)
            }
        }
        deserializer.deserialize_str(Any)
    }
}

/// `N` float64s of a fixed array (a covariance) read and dropped.
struct SkippedFloats<const N: usize>;

impl<'de, const N: usize> Deserialize<'de> for SkippedFloats<N> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Floats<const N: usize>;
        impl<'de, const N: usize> Visitor<'de> for Floats<N> {
            type Value = SkippedFloats<N>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "{N} float64s")
            }
            fn visit_seq<A: SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<SkippedFloats<N>, A::Error> {
                for i in 0..N {
                    seq.next_element::<f64>()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                Ok(SkippedFloats)
            }
        }
        deserializer.deserialize_tuple(N, Floats::<N>)
    }
}

/// `std_msgs/msg/Header`, its frame id skipped.
#[derive(Deserialize)]
struct Header {
    #[serde(rename = "stamp")]
    _stamp: Time,
    #[serde(rename = "frame_id")]
    _frame_id: SkippedString,
}

/// `geometry_msgs/msg/PoseWithCovariance`, its covariance skipped.
#[derive(Deserialize)]
struct PoseWithCovariance {
    pose: Pose,
    #[serde(rename = "covariance")]
    _covariance: SkippedFloats<36>,
}

/// `vision_msgs/msg/ObjectHypothesis` (4.x).
#[derive(Deserialize)]
struct ObjectHypothesis {
    class_id: String,
    score: f64,
}

/// `vision_msgs/msg/ObjectHypothesisWithPose` (4.x).
#[derive(Deserialize)]
struct ObjectHypothesisWithPose {
    hypothesis: ObjectHypothesis,
    pose: PoseWithCovariance,
}

/// `vision_msgs/msg/Detection2D` (4.x), its header and tracking id skipped.
#[derive(Deserialize)]
struct Detection2D {
    #[serde(rename = "header")]
    _header: Header,
    results: Vec<ObjectHypothesisWithPose>,
    bbox: BoundingBox2D,
    #[serde(rename = "id")]
    _id: SkippedString,
}

/// `vision_msgs/msg/Detection2DArray` (4.x).
#[derive(Deserialize)]
struct Detection2DArray {
    #[serde(rename = "header")]
    _header: Header,
    detections: Vec<Detection2D>,
}

/// `geometry_msgs/msg/TwistWithCovariance`, read and dropped.
#[derive(Deserialize)]
struct TwistWithCovariance {
    #[serde(rename = "twist")]
    _twist: SkippedFloats<6>,
    #[serde(rename = "covariance")]
    _covariance: SkippedFloats<36>,
}

/// `nav_msgs/msg/Odometry`, all but its pose skipped.
#[derive(Deserialize)]
struct Odometry {
    #[serde(rename = "header")]
    _header: Header,
    #[serde(rename = "child_frame_id")]
    _child_frame_id: SkippedString,
    pose: PoseWithCovariance,
    #[serde(rename = "twist")]
    _twist: TwistWithCovariance,
}

/// A vision_msgs 4.x `Detection2DArray` straight into `out` (its best hypothesis each), as
/// [`decode`](crate::decode) then [`to_detections`](crate::convert::to_detections) give it.
pub fn decode_detections(data: &[u8], out: &mut Vec<Detection>) -> Result<(), CdrError> {
    let m: Detection2DArray = decode_borrowed(data)?;
    out.clear();
    for d in m.detections {
        if let Some(best) = d.results.into_iter().next() {
            let position = best.pose.pose.position;
            let (class_id, score) = (best.hypothesis.class_id, best.hypothesis.score);
            out.push(detection_of(&d.bbox, &position, score, class_id));
        }
    }
    Ok(())
}

/// The pose of a `nav_msgs/Odometry` (`odom_from_base_link`), the rest of it checked and
/// dropped.
pub fn decode_odometry_pose(data: &[u8]) -> Result<Pose, CdrError> {
    decode_borrowed::<Odometry>(data).map(|m| m.pose.pose)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::convert::to_detections;
    use crate::msgs;
    use crate::{decode, encode};

    fn detections_message() -> msgs::Detection2DArray {
        let hypothesis = |id: &str, score: f64, z: f64| msgs::ObjectHypothesisWithPose {
            hypothesis: msgs::ObjectHypothesis {
                class_id: id.into(),
                score,
            },
            pose: msgs::PoseWithCovariance {
                pose: msgs::Pose {
                    position: msgs::Point { x: 0.3, y: -0.1, z },
                    ..msgs::Pose::default()
                },
                covariance: msgs::Covariance([0.25; 36]),
            },
        };
        let detection = |results, cx: f64| msgs::Detection2D {
            header: msgs::Header {
                frame_id: "camera_optical".into(),
                ..msgs::Header::default()
            },
            results,
            bbox: msgs::BoundingBox2D {
                center: msgs::VisionPose2D {
                    position: msgs::Point2D { x: cx, y: 240.0 },
                    theta: 0.0,
                },
                size_x: 40.0,
                size_y: 80.0,
            },
            id: "track-7".into(),
        };
        msgs::Detection2DArray {
            header: msgs::Header {
                frame_id: "camera_optical".into(),
                ..msgs::Header::default()
            },
            detections: vec![
                detection(
                    vec![hypothesis("red", 0.9, 2.0), hypothesis("blue", 0.1, 2.0)],
                    100.0,
                ),
                detection(Vec::new(), 200.0),
                detection(vec![hypothesis("green", 0.7, -1.0)], 300.0),
            ],
        }
    }

    #[test]
    fn lean_detections_are_the_full_decoders() {
        let bytes = encode(&detections_message());
        // A skipped string that is not UTF-8 (the array's frame id) is refused by both.
        let mut bad_utf8 = bytes.clone();
        let at = bytes
            .windows(14)
            .position(|w| w == b"camera_optical")
            .expect("the frame id");
        bad_utf8[at] = 0xff;
        assert!(decode::<msgs::Detection2DArray>(&bad_utf8).is_err());
        assert!(decode_detections(&bad_utf8, &mut Vec::new()).is_err());
        let mut lean = Vec::new();
        decode_detections(&bytes, &mut lean).expect("lean");
        let mut full = Vec::new();
        to_detections(decode(&bytes).expect("full"), &mut full);
        assert_eq!(lean, full);
        assert_eq!(lean.len(), 2);
        // Every truncation the full decoder rejects, the lean one rejects too.
        for cut in 0..bytes.len() {
            let short = &bytes[..cut];
            let full = decode::<msgs::Detection2DArray>(short).is_ok();
            assert_eq!(
                decode_detections(short, &mut lean).is_ok(),
                full,
                "cut at {cut}"
            );
        }
    }

    #[test]
    fn lean_odometry_is_the_full_decoders_pose() {
        let m = msgs::Odometry {
            header: msgs::Header {
                frame_id: "odom".into(),
                ..msgs::Header::default()
            },
            child_frame_id: "base_link".into(),
            pose: msgs::PoseWithCovariance {
                pose: msgs::Pose {
                    position: msgs::Point {
                        x: 1.5,
                        y: -2.0,
                        z: 0.0,
                    },
                    orientation: msgs::Quaternion::from_yaw(0.7),
                },
                covariance: msgs::Covariance([0.5; 36]),
            },
            twist: msgs::TwistWithCovariance::default(),
        };
        let bytes = encode(&m);
        assert_eq!(decode_odometry_pose(&bytes), Ok(m.pose.pose));
        for cut in 0..bytes.len() {
            let short = &bytes[..cut];
            let full = decode::<msgs::Odometry>(short).is_ok();
            assert_eq!(decode_odometry_pose(short).is_ok(), full, "cut at {cut}");
        }
    }
}
