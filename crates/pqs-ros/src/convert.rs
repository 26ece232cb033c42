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

/// The detections of a vision_msgs 4.x message (its best hypothesis each), into `out`.
pub fn to_detections(m: Detection2DArray, out: &mut Vec<Detection>) {
    out.clear();
    for d in m.detections {
        let Some(best) = d.results.into_iter().next() else {
            continue;
        };
        out.push(Detection {
            landmark: best.hypothesis.class_id,
            bbox: PixelBox::from_center_size(
                d.bbox.center.position.x,
                d.bbox.center.position.y,
                d.bbox.size_x,
                d.bbox.size_y,
            ),
            center_optical: center_of(&best.pose.pose.position),
            score: best.hypothesis.score,
        });
    }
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
