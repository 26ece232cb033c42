//! Which parts of a detection's box a nearer detection of the same frame may hide. An edge
//! that is really the occluder's edge, or a bottom row behind it, says nothing about the
//! landmark's footprint, and a robust loss only softens the bias such views bring (they all
//! err the same way: the landmark looks narrower and farther).

use crate::input::Sighting;

/// The parts of a box a nearer detection may hide.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Hidden {
    /// The left edge.
    pub left: bool,
    /// The right edge.
    pub right: bool,
    /// The columns (px, left and right) of the nearer boxes that may hide the bottom row,
    /// disjoint and in order; past [`MAX_COVERS`] occluders the last spans the rest (hiding
    /// more, never less). Without [`SLACK_PX`]: the row beside an occluder is where the
    /// footprint's hidden nearest point comes closest, and a wider cover would predict it
    /// farther than it is seen (a bias, where the slack's noise averages out).
    pub bottom_covers: [Option<[f64; 2]>; MAX_COVERS],
}

/// Column spans kept per box in [`Hidden::bottom_covers`].
pub(crate) const MAX_COVERS: usize = 3;

impl Hidden {
    /// Whether a nearer box may hide the bottom row (where the footprint meets the floor
    /// nearest the camera) somewhere.
    pub(crate) fn bottom(&self) -> bool {
        self.bottom_covers[0].is_some()
    }

    /// The column spans (px) of `[u0, u1]` where the bottom row is seen: outside every
    /// cover.
    pub(crate) fn bottom_visible(&self, u0: f64, u1: f64) -> Vec<[f64; 2]> {
        let mut out = Vec::with_capacity(MAX_COVERS + 1);
        let mut from = u0;
        for &[c0, c1] in self.bottom_covers.iter().flatten() {
            if c0 > from {
                out.push([from, c0.min(u1)]);
            }
            from = from.max(c1);
            if from >= u1 {
                break;
            }
        }
        if from < u1 {
            out.push([from, u1]);
        }
        out.retain(|[a, b]| b > a);
        out
    }
}

/// `spans` merged where they overlap, in order, at most [`MAX_COVERS`] (the last one
/// stretched over the rest).
fn merged_covers(mut spans: Vec<[f64; 2]>) -> [Option<[f64; 2]>; MAX_COVERS] {
    spans.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let mut merged: Vec<[f64; 2]> = Vec::with_capacity(spans.len());
    for s in spans {
        match merged.last_mut() {
            Some(last) if s[0] <= last[1] => last[1] = last[1].max(s[1]),
            _ => merged.push(s),
        }
    }
    if merged.len() > MAX_COVERS {
        let end = merged
            .iter()
            .map(|s| s[1])
            .fold(f64::NEG_INFINITY, f64::max);
        merged.truncate(MAX_COVERS);
        merged[MAX_COVERS - 1][1] = end;
    }
    std::array::from_fn(|i| merged.get(i).copied())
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
    let mut spans = Vec::new();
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
        if p0 < u1 + SLACK_PX && p1 > u0 - SLACK_PX && top < bottom + SLACK_PX {
            spans.push([p0, p1]);
        }
    }
    hidden.bottom_covers = merged_covers(spans);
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
                bottom_covers: [Some([150.0, 240.0]), None, None],
            }
        );
        // The bottom row stays in view right of the occluder.
        assert_eq!(far.bottom_visible(200.0, 300.0), vec![[240.0, 300.0]]);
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
                bottom_covers: [Some([290.0, 350.0]), None, None],
            }
        );
    }

    #[test]
    fn covers_merge_where_they_overlap_and_the_rest_joins_the_last() {
        let covers = merged_covers(vec![[50.0, 60.0], [10.0, 20.0], [15.0, 30.0], [70.0, 80.0]]);
        assert_eq!(
            covers,
            [Some([10.0, 30.0]), Some([50.0, 60.0]), Some([70.0, 80.0])]
        );
        let many: Vec<[f64; 2]> = (0..6)
            .map(|i| [i as f64 * 10.0, i as f64 * 10.0 + 2.0])
            .collect();
        assert_eq!(
            merged_covers(many),
            [Some([0.0, 2.0]), Some([10.0, 12.0]), Some([20.0, 52.0])]
        );
        let hidden = Hidden {
            bottom_covers: covers,
            ..Hidden::default()
        };
        assert_eq!(
            hidden.bottom_visible(0.0, 100.0),
            vec![[0.0, 10.0], [30.0, 50.0], [60.0, 70.0], [80.0, 100.0]]
        );
        assert_eq!(hidden.bottom_visible(12.0, 28.0), Vec::<[f64; 2]>::new());
        assert_eq!(hidden.bottom_visible(25.0, 55.0), vec![[30.0, 50.0]]);
    }
}
