//! Lean decoders for a replay's two busiest topics: the fields PQS reads, every other field
//! read and checked as the full decoders check it (lengths, UTF-8) but not kept.
//!
//! The full mirrors in [`msgs`](crate::msgs) hold a 36-value covariance per hypothesis (two
//! per odometry message) and a string per frame id; building, moving and dropping them was a
//! tenth of a paper-mode replay of `warehouse_24`. What these decoders accept and reject is
//! what [`decode`](crate::decode) of the full message accepts and rejects (tested on the same
//! bytes).

use serde::Deserialize;
use serde::de::{self, DeserializeSeed, Deserializer, SeqAccess, Visitor};

use pqs_filter::{Detection, PixelBox};

use crate::convert::set_measurement;
use crate::msgs::{BoundingBox2D, Point, Pose, Time};
use crate::{CdrError, decode_borrowed, decode_seed};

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

/// `vision_msgs/msg/ObjectHypothesis` (4.x) after a detection's first, read and dropped.
#[derive(Deserialize)]
struct SkippedHypothesis {
    #[serde(rename = "class_id")]
    _class_id: SkippedString,
    #[serde(rename = "score")]
    _score: f64,
}

/// `vision_msgs/msg/ObjectHypothesisWithPose` (4.x) after a detection's first, read and
/// dropped.
#[derive(Deserialize)]
struct SkippedHypothesisWithPose {
    #[serde(rename = "hypothesis")]
    _hypothesis: SkippedHypothesis,
    #[serde(rename = "pose")]
    _pose: PoseWithCovariance,
}

/// A string read into `self.0`, reusing its allocation.
struct StringInto<'a>(&'a mut String);

impl<'de> DeserializeSeed<'de> for StringInto<'_> {
    type Value = ();

    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<(), D::Error> {
        deserializer.deserialize_str(self)
    }
}

impl Visitor<'_> for StringInto<'_> {
    type Value = ();

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a string")
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<(), E> {
        s.clone_into(self.0);
        Ok(())
    }
}

/// The message parts a [`StructInto`] visitor reads, in order.
trait Fields {
    /// What the struct gives.
    type Value;
    /// The struct's ROS type, for messages.
    const NAME: &'static str;
    /// Its fields' names.
    const FIELDS: &'static [&'static str];
    /// Reads the fields in order.
    fn read<'de, A: SeqAccess<'de>>(self, seq: &mut A) -> Result<Self::Value, A::Error>;
}

/// A struct read field by field through its [`Fields`].
struct StructInto<F>(F);

impl<'de, F: Fields> DeserializeSeed<'de> for StructInto<F> {
    type Value = F::Value;

    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<F::Value, D::Error> {
        deserializer.deserialize_struct(F::NAME, F::FIELDS, self)
    }
}

impl<'de, F: Fields> Visitor<'de> for StructInto<F> {
    type Value = F::Value;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(F::NAME)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<F::Value, A::Error> {
        self.0.read(&mut seq)
    }
}

/// The next field, an error naming it when the struct ends first.
fn field<'de, A: SeqAccess<'de>, T: Deserialize<'de>>(
    seq: &mut A,
    name: &'static str,
) -> Result<T, A::Error> {
    seq.next_element()?
        .ok_or_else(|| de::Error::missing_field(name))
}

/// The next field through `seed`, an error naming it when the struct ends first.
fn field_seed<'de, A: SeqAccess<'de>, S: DeserializeSeed<'de>>(
    seq: &mut A,
    seed: S,
    name: &'static str,
) -> Result<S::Value, A::Error> {
    seq.next_element_seed(seed)?
        .ok_or_else(|| de::Error::missing_field(name))
}

/// `vision_msgs/msg/ObjectHypothesis` (4.x): the class id into a string, the score returned.
struct HypothesisInto<'a>(&'a mut String);

impl Fields for HypothesisInto<'_> {
    type Value = f64;
    const NAME: &'static str = "ObjectHypothesis";
    const FIELDS: &'static [&'static str] = &["class_id", "score"];

    fn read<'de, A: SeqAccess<'de>>(self, seq: &mut A) -> Result<f64, A::Error> {
        field_seed(seq, StringInto(self.0), "class_id")?;
        field(seq, "score")
    }
}

/// `vision_msgs/msg/ObjectHypothesisWithPose` (4.x): the class id into a string, the score
/// and the centre returned, the covariance dropped.
struct HypothesisWithPoseInto<'a>(&'a mut String);

impl Fields for HypothesisWithPoseInto<'_> {
    type Value = (f64, Point);
    const NAME: &'static str = "ObjectHypothesisWithPose";
    const FIELDS: &'static [&'static str] = &["hypothesis", "pose"];

    fn read<'de, A: SeqAccess<'de>>(self, seq: &mut A) -> Result<(f64, Point), A::Error> {
        let score = field_seed(seq, StructInto(HypothesisInto(self.0)), "hypothesis")?;
        let pose: PoseWithCovariance = field(seq, "pose")?;
        Ok((score, pose.pose.position))
    }
}

/// A detection's hypotheses: the first one's class id into a string, its score and centre
/// returned, the others read and dropped.
struct ResultsInto<'a>(&'a mut String);

impl<'de> DeserializeSeed<'de> for ResultsInto<'_> {
    type Value = Option<(f64, Point)>;

    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for ResultsInto<'_> {
    type Value = Option<(f64, Point)>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a sequence of ObjectHypothesisWithPose")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let first = seq.next_element_seed(StructInto(HypothesisWithPoseInto(self.0)))?;
        while seq.next_element::<SkippedHypothesisWithPose>()?.is_some() {}
        Ok(first)
    }
}

/// `vision_msgs/msg/Detection2D` (4.x): its first hypothesis's class id into a string, that
/// hypothesis's score and centre and the box returned (`None` without hypotheses), the
/// header and tracking id dropped.
struct DetectionInto<'a>(&'a mut String);

impl Fields for DetectionInto<'_> {
    type Value = Option<(f64, Point, BoundingBox2D)>;
    const NAME: &'static str = "Detection2D";
    const FIELDS: &'static [&'static str] = &["header", "results", "bbox", "id"];

    fn read<'de, A: SeqAccess<'de>>(self, seq: &mut A) -> Result<Self::Value, A::Error> {
        field::<A, Header>(seq, "header")?;
        let best = field_seed(seq, ResultsInto(self.0), "results")?;
        let bbox: BoundingBox2D = field(seq, "bbox")?;
        field::<A, SkippedString>(seq, "id")?;
        Ok(best.map(|(score, centre)| (score, centre, bbox)))
    }
}

/// A `Detection2DArray`'s detections, each with a hypothesis written into the next slot of
/// `out` (its string reused); returns how many were.
struct DetectionsInto<'a>(&'a mut Vec<Detection>);

impl<'de> DeserializeSeed<'de> for DetectionsInto<'_> {
    type Value = usize;

    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<usize, D::Error> {
        deserializer.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for DetectionsInto<'_> {
    type Value = usize;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a sequence of Detection2D")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<usize, A::Error> {
        let out = self.0;
        let mut filled = 0;
        loop {
            if filled == out.len() {
                out.push(Detection {
                    landmark: String::new(),
                    bbox: PixelBox::from_center_size(0.0, 0.0, 0.0, 0.0),
                    center_optical: None,
                    score: 0.0,
                });
            }
            let slot = &mut out[filled];
            let Some(parts) =
                seq.next_element_seed(StructInto(DetectionInto(&mut slot.landmark)))?
            else {
                return Ok(filled);
            };
            // Without a hypothesis the detection names no landmark: its slot is reused.
            if let Some((score, centre, bbox)) = parts {
                set_measurement(slot, &bbox, &centre, score);
                filled += 1;
            }
        }
    }
}

/// `vision_msgs/msg/Detection2DArray` (4.x): its detections into `out`, the header dropped.
struct ArrayInto<'a>(&'a mut Vec<Detection>);

impl Fields for ArrayInto<'_> {
    type Value = usize;
    const NAME: &'static str = "Detection2DArray";
    const FIELDS: &'static [&'static str] = &["header", "detections"];

    fn read<'de, A: SeqAccess<'de>>(self, seq: &mut A) -> Result<usize, A::Error> {
        field::<A, Header>(seq, "header")?;
        field_seed(seq, DetectionsInto(self.0), "detections")
    }
}

/// `geometry_msgs/msg/PoseStamped`, its frame id skipped.
#[derive(Deserialize)]
struct PoseStamped {
    #[serde(rename = "header")]
    _header: Header,
    pose: Pose,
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
/// [`decode`](crate::decode) then [`to_detections`](crate::convert::to_detections) give it;
/// the strings of `out`'s detections are reused. On an error `out` is left empty.
pub fn decode_detections(data: &[u8], out: &mut Vec<Detection>) -> Result<(), CdrError> {
    match decode_seed(data, StructInto(ArrayInto(out))) {
        Ok(filled) => {
            out.truncate(filled);
            Ok(())
        }
        Err(e) => {
            out.clear();
            Err(e)
        }
    }
}

/// The text of a `std_msgs/msg/String` into `out` (its allocation reused), as
/// [`decode`](crate::decode) of a [`msgs::StringMsg`](crate::msgs::StringMsg) reads it.
pub fn decode_string_into(data: &[u8], out: &mut String) -> Result<(), CdrError> {
    decode_seed(data, StringInto(out))
}

/// The pose of a `geometry_msgs/msg/PoseStamped`, its header checked and dropped.
pub fn decode_pose_stamped(data: &[u8]) -> Result<Pose, CdrError> {
    decode_borrowed::<PoseStamped>(data).map(|m| m.pose)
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
        // Into a vector that held more detections, with longer ids: all overwritten.
        let stale = |id: &str| pqs_filter::Detection {
            landmark: id.into(),
            bbox: pqs_filter::PixelBox::from_center_size(1.0, 2.0, 3.0, 4.0),
            center_optical: Some([1.0, 1.0, 1.0]),
            score: 0.5,
        };
        let mut lean = vec![
            stale("a-much-longer-id"),
            stale("x"),
            stale("y"),
            stale("z"),
        ];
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
    fn lean_string_and_stamped_pose_are_the_full_decoders() {
        let text = encode(&msgs::StringMsg { data: "N17".into() });
        let mut into = "a longer id than the next".to_owned();
        decode_string_into(&text, &mut into).expect("string");
        assert_eq!(into, "N17");
        let stamped = msgs::PoseStamped {
            header: msgs::Header {
                frame_id: "map".into(),
                ..msgs::Header::default()
            },
            pose: msgs::Pose {
                position: msgs::Point {
                    x: 3.25,
                    y: -1.5,
                    z: 0.0,
                },
                orientation: msgs::Quaternion::from_yaw(-0.4),
            },
        };
        let pose = encode(&stamped);
        assert_eq!(decode_pose_stamped(&pose), Ok(stamped.pose));
        for cut in 0..text.len() {
            let short = &text[..cut];
            let full = decode::<msgs::StringMsg>(short).is_ok();
            assert_eq!(
                decode_string_into(short, &mut into).is_ok(),
                full,
                "cut at {cut}"
            );
        }
        for cut in 0..pose.len() {
            let short = &pose[..cut];
            let full = decode::<msgs::PoseStamped>(short).is_ok();
            assert_eq!(decode_pose_stamped(short).is_ok(), full, "cut at {cut}");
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
