//! What PQS publishes for a frame — `/pqs/region`, `/pqs/belief`, `/pqs/pose` — built once for
//! the annotated logs of `pqs replay -o` and the topics of `pqs live`.

use roc_core::QualitativeMap;

use crate::msgs::{
    Covariance, Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout, Point, Pose,
    PoseWithCovariance, PoseWithCovarianceStamped, StringMsg, Time,
};
use crate::topics::MAP_FRAME;

/// The region message: the id (`R3`) of mapped region `best`, empty if out of range.
pub fn region_message(qmap: &QualitativeMap, best: usize) -> StringMsg {
    StringMsg {
        data: qmap
            .regions()
            .get(best)
            .map_or(String::new(), |r| r.id.clone()),
    }
}

/// The label of the belief's one dimension: the mapped regions' ids in entry order,
/// comma-separated (`R1,R2,…,RN`), so each entry is labelled with its region.
pub fn belief_label(qmap: &QualitativeMap) -> String {
    let ids: Vec<&str> = qmap
        .mapped_regions()
        .iter()
        .map(|r| r.id.as_str())
        .collect();
    ids.join(",")
}

/// The belief over R1..RN as a `Float64MultiArray`; `label` is [`belief_label`] of the map.
pub fn belief_message(label: &str, belief: &[f64]) -> Float64MultiArray {
    let n = u32::try_from(belief.len()).unwrap_or(u32::MAX);
    Float64MultiArray {
        layout: MultiArrayLayout {
            dim: vec![MultiArrayDimension {
                label: label.to_owned(),
                size: n,
                stride: n,
            }],
            data_offset: 0,
        },
        data: belief.to_vec(),
    }
}

/// The belief as a pose: the mixture of region centroids, with its spread (regions as discs of
/// their area), so a metric localiser such as AMCL can be seeded from it. With the belief on one
/// region this is that region's centroid, its covariance from the region's extent.
pub fn belief_pose(
    qmap: &QualitativeMap,
    belief: &[f64],
    time_ns: u64,
) -> PoseWithCovarianceStamped {
    let regions = qmap.mapped_regions();
    let (mut mx, mut my) = (0.0, 0.0);
    for (b, r) in belief.iter().zip(regions) {
        mx += b * r.centroid.x;
        my += b * r.centroid.y;
    }
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for (b, r) in belief.iter().zip(regions) {
        // A disc of area A has variance A / (4π) along each axis.
        let own = r.area / (4.0 * std::f64::consts::PI);
        let (dx, dy) = (r.centroid.x - mx, r.centroid.y - my);
        sxx += b * (own + dx * dx);
        syy += b * (own + dy * dy);
        sxy += b * dx * dy;
    }
    let mut covariance = Covariance::default();
    covariance.0[0] = sxx;
    covariance.0[1] = sxy;
    covariance.0[6] = sxy;
    covariance.0[7] = syy;
    // Heading unknown: a qualitative region says nothing about it.
    covariance.0[35] = std::f64::consts::PI * std::f64::consts::PI;
    PoseWithCovarianceStamped {
        header: Header {
            stamp: Time::from_nanos(time_ns),
            frame_id: MAP_FRAME.into(),
        },
        pose: PoseWithCovariance {
            pose: Pose {
                position: Point {
                    x: mx,
                    y: my,
                    z: 0.0,
                },
                ..Pose::default()
            },
            covariance,
        },
    }
}
