//! Co-observability: which pairs a sensor of limited range and field of view can see at once.
//!
//! DESIGN.md, "Observable regions": a pair `(x, y)` is *co-observable* from `p` when both
//! landmarks are within the camera's range and the union of their images fits in one
//! horizontal field of view. A landmark is *in range* when its footprint centroid is within
//! `camera.max_range` (the detection's depth is the centre estimate, so that is what a range
//! limit cuts). Co-observability depends on the position only, not the heading: it says the
//! pair *can* be seen together from `p`, by turning.

use nalgebra::Point2;

use crate::angle::wrap;
use crate::footprint::AngularImage;
use crate::map::{Camera, Map};
use crate::relation::PairRelation;
use crate::viewpoint::relate;

/// True when a landmark with image `image` is within the camera's range.
#[inline]
pub fn in_range(camera: &Camera, image: &AngularImage) -> bool {
    image.centroid_distance <= camera.max_range
}

/// The angular span of the union of two images, radians (≥ each image's width; > π when
/// the two are far apart round the viewpoint).
#[inline]
pub fn union_span(x: &AngularImage, y: &AngularImage) -> f64 {
    let d = wrap(y.bearing - x.bearing);
    let lo = x.lo.min(d + y.lo);
    let hi = x.hi.max(d + y.hi);
    hi - lo
}

/// True when the pair with images `x` and `y` is co-observable: both in range, and the union
/// of the images no wider than the horizontal field of view.
#[inline]
pub fn co_observable(camera: &Camera, x: &AngularImage, y: &AngularImage) -> bool {
    in_range(camera, x) && in_range(camera, y) && union_span(x, y) <= camera.hfov
}

/// What a viewpoint can observe of a map.
#[derive(Debug, Clone, PartialEq)]
pub enum ObservableView {
    /// The viewpoint is inside (or on) this landmark's footprint.
    Inside(usize),
    /// Per pair of [`Map::pairs`]: its relations where co-observable, `None` where not;
    /// `in_range` lists the landmarks within range, in map order.
    Relations {
        /// One entry per pair.
        pairs: Vec<Option<PairRelation>>,
        /// Landmarks within range.
        in_range: Vec<usize>,
    },
}

/// The observable signature of `p`: each pair's relations where co-observable.
pub fn observe_observable(map: &Map, p: Point2<f64>) -> ObservableView {
    let lm = map.landmarks();
    let mut images = Vec::with_capacity(lm.len());
    for (k, l) in lm.iter().enumerate() {
        match l.footprint.image_from(p) {
            Some(img) => images.push(img),
            None => return ObservableView::Inside(k),
        }
    }
    let in_range_list: Vec<usize> = (0..lm.len())
        .filter(|&k| in_range(&map.camera, &images[k]))
        .collect();
    let pairs = map
        .pairs()
        .iter()
        .map(|&(a, b)| {
            co_observable(&map.camera, &images[a], &images[b]).then(|| {
                relate(
                    p,
                    (&lm[a].footprint, &images[a]),
                    (&lm[b].footprint, &images[b]),
                    map.tolerances,
                )
            })
        })
        .collect();
    ObservableView::Relations {
        pairs,
        in_range: in_range_list,
    }
}

/// Index of pair `(a, b)`, `a < b`, in [`Map::pairs`] of a map of `n` landmarks.
#[inline]
pub fn pair_index(n: usize, a: usize, b: usize) -> usize {
    a * n - a * (a + 1) / 2 + (b - a - 1)
}

/// The first byte of an encoded observable signature: something is in range, or nothing.
pub(crate) const SOMETHING_IN_RANGE: u8 = 1;

/// Encodes the observable signature of `p` into `out`: a flag byte (is any landmark in
/// range), then per co-observable pair in map order its index (3 bytes, little-endian) and
/// relation code. `Err(k)` when `p` is inside landmark `k`. `boxes` are the footprints'
/// bounding boxes, `images` scratch space.
pub(crate) fn encode_observable(
    map: &Map,
    boxes: &[(Point2<f64>, Point2<f64>)],
    p: Point2<f64>,
    near: &mut Vec<(usize, AngularImage)>,
    out: &mut Vec<u8>,
) -> Result<(), usize> {
    let lm = map.landmarks();
    let r2 = map.camera.max_range * map.camera.max_range;
    near.clear();
    out.clear();
    for (k, l) in lm.iter().enumerate() {
        let (lo, hi) = boxes[k];
        let in_box = p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y;
        if in_box && l.footprint.contains(p) {
            return Err(k);
        }
        let c = l.footprint.centroid();
        if (c - p).norm_squared() <= r2 {
            match l.footprint.image_from(p) {
                Some(img) if in_range(&map.camera, &img) => near.push((k, img)),
                Some(_) => {}
                None => return Err(k),
            }
        }
    }
    out.push(if near.is_empty() {
        0
    } else {
        SOMETHING_IN_RANGE
    });
    let n = lm.len();
    for (ia, (a, xa)) in near.iter().enumerate() {
        for (b, xb) in &near[ia + 1..] {
            if union_span(xa, xb) > map.camera.hfov {
                continue;
            }
            let code = relate(
                p,
                (&lm[*a].footprint, xa),
                (&lm[*b].footprint, xb),
                map.tolerances,
            )
            .code();
            let k = pair_index(n, *a, *b) as u32;
            out.extend_from_slice(&[k as u8, (k >> 8) as u8, (k >> 16) as u8, code]);
        }
    }
    Ok(())
}

/// Decodes [`encode_observable`]'s bytes: `(pair, relation)` in map order.
pub(crate) fn decode_observable(bytes: &[u8]) -> impl Iterator<Item = (usize, PairRelation)> + '_ {
    bytes.get(1..).unwrap_or(&[]).chunks_exact(4).map(|c| {
        let pair = c[0] as usize | (c[1] as usize) << 8 | (c[2] as usize) << 16;
        let rel = PairRelation::from_code(c[3]).expect("codes come from PairRelation::code");
        (pair, rel)
    })
}

/// The bounding boxes of the landmarks' footprints.
pub(crate) fn footprint_boxes(map: &Map) -> Vec<(Point2<f64>, Point2<f64>)> {
    map.landmarks()
        .iter()
        .map(|l| {
            let v = l.footprint.vertices();
            let lo = v
                .iter()
                .fold(Point2::new(f64::INFINITY, f64::INFINITY), |a, p| a.inf(p));
            let hi = v
                .iter()
                .fold(Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY), |a, p| {
                    a.sup(p)
                });
            (lo, hi)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_index_matches_map_order() {
        let n = 7;
        let mut k = 0;
        for a in 0..n {
            for b in a + 1..n {
                assert_eq!(pair_index(n, a, b), k);
                k += 1;
            }
        }
    }
}
