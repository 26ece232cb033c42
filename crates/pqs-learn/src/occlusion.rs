//! Which parts of a detection's box a nearer detection of the same frame may hide. An edge
//! that is really the occluder's edge, or a bottom row behind it, says nothing about the
//! landmark's footprint, and a robust loss only softens the bias such views bring (they all
//! err the same way: the landmark looks narrower and farther).

use crate::input::Sighting;

/// The parts of a box a nearer detection may hide.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Hidden {
    /// The left edge.
    pub left: bool,
    /// The right edge.
    pub right: bool,
    /// The bottom row (where the footprint meets the floor nearest the camera).
    pub bottom: bool,
}

/// Slack around an occluder's box, px: edge noise of both boxes, and the motion of the image
/// between neighbouring frames.
const SLACK_PX: f64 = 6.0;

/// The parts of `me`'s box that a detection of another landmark among `others` may hide: one
/// nearer (by the centre estimates' depth; one without depth may be nearer) whose columns
/// reach an edge, or whose columns overlap and whose top is above the bottom row. `others`
/// should hold the detections of the frame and of its neighbours: a detector that misses the
/// occluder in one frame (it is often partly hidden itself) rarely misses it in three.
pub(crate) fn hidden_parts<'a>(
    me: &Sighting,
    others: impl IntoIterator<Item = &'a Sighting>,
) -> Hidden {
    let depth = |s: &Sighting| s.center_optical.map(|c| c[2]);
    let [u0, _, u1, bottom] = me.bbox;
    let mut hidden = Hidden::default();
    for other in others {
        let nearer = match (depth(other), depth(me)) {
            (Some(a), Some(b)) => a < b,
            _ => true,
        };
        if other.landmark == me.landmark || !nearer {
            continue;
        }
        let [p0, top, p1, _] = other.bbox;
        let covers = |u: f64| p0 - SLACK_PX <= u && u <= p1 + SLACK_PX;
        hidden.left |= covers(u0);
        hidden.right |= covers(u1);
        hidden.bottom |= p0 < u1 + SLACK_PX && p1 > u0 - SLACK_PX && top < bottom + SLACK_PX;
    }
    hidden
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sighting(id: &str, bbox: [f64; 4], depth: Option<f64>) -> Sighting {
        Sighting {
            landmark: id.into(),
            bbox,
            center_optical: depth.map(|z| [0.0, 0.0, z]),
            color: None,
        }
    }

    #[test]
    fn a_nearer_box_across_the_left_edge_hides_that_edge_and_the_bottom() {
        let frame = [
            sighting("far", [200.0, 150.0, 300.0, 320.0], Some(4.0)),
            sighting("near", [150.0, 100.0, 240.0, 400.0], Some(2.0)),
        ];
        let far = hidden_parts(&frame[0], &frame);
        assert_eq!(
            far,
            Hidden {
                left: true,
                right: false,
                bottom: true
            }
        );
        // The nearer one is hidden by nothing.
        assert_eq!(hidden_parts(&frame[1], &frame), Hidden::default());
    }

    #[test]
    fn a_box_elsewhere_in_the_image_hides_nothing_and_depth_unknown_counts_as_nearer() {
        let frame = [
            sighting("x", [200.0, 150.0, 300.0, 320.0], Some(4.0)),
            sighting("y", [400.0, 100.0, 500.0, 400.0], None),
            sighting("z", [290.0, 100.0, 350.0, 400.0], None),
            // The same landmark in a neighbouring frame hides nothing of itself.
            sighting("x", [150.0, 100.0, 250.0, 400.0], Some(3.0)),
        ];
        assert_eq!(
            hidden_parts(&frame[0], &frame),
            Hidden {
                left: false,
                right: true,
                bottom: true
            }
        );
    }
}
