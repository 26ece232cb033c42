//! ROS 2 messages to PQS's own types: detections for perception.

use pqs_filter::{Detection, PixelBox};

use crate::msgs::{self, Detection2DArray};
use crate::schema;

/// Whether a channel's schema names the wanted type (`pkg/msg/T` or `pkg/T`).
pub fn same_type(schema_name: &str, wanted: &str) -> bool {
    schema::short_name(schema_name) == schema::short_name(wanted)
}

/// A detection's pose, when usable: zero or non-finite means "no depth".
fn center_of(p: &msgs::Point) -> Option<[f64; 3]> {
    let finite = p.x.is_finite() && p.y.is_finite() && p.z.is_finite();
    (finite && p.z > 0.0).then_some([p.x, p.y, p.z])
}

/// The detections of a vision_msgs 4.x message (its best hypothesis each), into `out`; the
/// message's class ids move into them.
pub fn to_detections(m: Detection2DArray, out: &mut Vec<Detection>) {
    out.clear();
    for d in m.detections {
        let Some(mut best) = d.results.into_iter().next() else {
            continue;
        };
        let landmark = std::mem::take(&mut best.hypothesis.class_id);
        out.push(detection(&d.bbox, &best, landmark));
    }
}

/// [`to_detections`] of a message the caller keeps (each class id is copied).
pub fn to_detections_of(m: &Detection2DArray, out: &mut Vec<Detection>) {
    out.clear();
    for d in &m.detections {
        if let Some(best) = d.results.first() {
            out.push(detection(&d.bbox, best, best.hypothesis.class_id.clone()));
        }
    }
}

/// One 4.x detection of `landmark`, its box and its best hypothesis.
fn detection(
    bbox: &msgs::BoundingBox2D,
    best: &msgs::ObjectHypothesisWithPose,
    landmark: String,
) -> Detection {
    detection_of(
        bbox,
        &best.pose.pose.position,
        best.hypothesis.score,
        landmark,
    )
}

/// One 4.x detection of `landmark` from its box, its best hypothesis's centre estimate (camera
/// optical frame, m) and score.
pub(crate) fn detection_of(
    bbox: &msgs::BoundingBox2D,
    centre: &msgs::Point,
    score: f64,
    landmark: String,
) -> Detection {
    Detection {
        landmark,
        bbox: PixelBox::from_center_size(
            bbox.center.position.x,
            bbox.center.position.y,
            bbox.size_x,
            bbox.size_y,
        ),
        center_optical: center_of(centre),
        score,
    }
}

/// `d`'s box, centre estimate and score from a 4.x detection's box and best hypothesis, its
/// landmark kept.
pub(crate) fn set_measurement(
    d: &mut Detection,
    bbox: &msgs::BoundingBox2D,
    centre: &msgs::Point,
    score: f64,
) {
    *d = detection_of(bbox, centre, score, std::mem::take(&mut d.landmark));
}

/// The detections of a vision_msgs 3.x message (its best hypothesis each), into `out`.
pub fn to_detections_v3(m: msgs::v3::Detection2DArray, out: &mut Vec<Detection>) {
    out.clear();
    for d in m.detections {
        let Some(best) = d.results.into_iter().next() else {
            continue;
        };
        out.push(Detection {
            landmark: best.id,
            bbox: PixelBox::from_center_size(
                d.bbox.center.x,
                d.bbox.center.y,
                d.bbox.size_x,
                d.bbox.size_y,
            ),
            center_optical: center_of(&best.pose.pose.position),
            score: best.score,
        });
    }
}
