//! Relations seen from a viewpoint: the planar, amodal image model of DESIGN.md.

use std::f64::consts::PI;

use nalgebra::{Point2, Vector2};

use crate::angle::wrap;
use crate::footprint::{AngularImage, Footprint};
use crate::map::{Map, Tolerances};
use crate::relation::{Depth, Member, Occlusion, PairRelation, Rcc8, Side, rcc8_of_intervals};

/// What a viewpoint sees of a map.
#[derive(Debug, Clone, PartialEq)]
pub enum View {
    /// The viewpoint is inside (or on) this landmark's footprint: no relations are defined.
    Inside(usize),
    /// One relation per pair of [`Map::pairs`], in that order.
    Relations(Vec<PairRelation>),
}

/// Observes every pair of the map from `p` (world frame, m). Points outside the bounds are
/// answered too: the relations are defined wherever `p` is outside every footprint.
pub fn observe(map: &Map, p: Point2<f64>) -> View {
    let mut images = Vec::with_capacity(map.landmarks().len());
    match images_from(map, p, &mut images) {
        Err(inside) => View::Inside(inside),
        Ok(()) => View::Relations(
            map.pairs()
                .iter()
                .map(|&(i, j)| {
                    let (fx, fy) = (&map.landmarks()[i].footprint, &map.landmarks()[j].footprint);
                    relate(p, (fx, &images[i]), (fy, &images[j]), map.tolerances)
                })
                .collect(),
        ),
    }
}

/// Fills `out` with each landmark's image from `p`; `Err(index)` of a footprint containing `p`.
pub fn images_from(map: &Map, p: Point2<f64>, out: &mut Vec<AngularImage>) -> Result<(), usize> {
    out.clear();
    for (i, l) in map.landmarks().iter().enumerate() {
        match l.footprint.image_from(p) {
            Some(img) => out.push(img),
            None => return Err(i),
        }
    }
    Ok(())
}

/// Per landmark, the share of its angular image from `p` that no nearer footprint (by
/// centroid distance) covers, in `[0, 1]`, written to `out` (0 for a footprint containing
/// `p`, 1 for every footprint of a one-landmark map). Heading-free: the field of view is the
/// caller's.
pub fn visible_fractions(map: &Map, p: Point2<f64>, out: &mut Vec<f64>) {
    out.clear();
    let images: Vec<Option<AngularImage>> = map
        .landmarks()
        .iter()
        .map(|l| l.footprint.image_from(p))
        .collect();
    let mut covered: Vec<(f64, f64)> = Vec::new();
    for x in &images {
        let Some(x) = x else {
            out.push(0.0);
            continue;
        };
        covered.clear();
        for y in images.iter().flatten() {
            if y.centroid_distance >= x.centroid_distance {
                continue;
            }
            let at = wrap(y.bearing - x.bearing);
            let (lo, hi) = ((at + y.lo).max(x.lo), (at + y.hi).min(x.hi));
            if lo < hi {
                covered.push((lo, hi));
            }
        }
        covered.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut hidden, mut reach) = (0.0, f64::NEG_INFINITY);
        for &(lo, hi) in &covered {
            let lo = lo.max(reach);
            if hi > lo {
                hidden += hi - lo;
                reach = hi;
            }
        }
        let width = x.width();
        out.push(if width > 0.0 {
            (1.0 - hidden / width).clamp(0.0, 1.0)
        } else {
            1.0
        });
    }
}

/// The relation of the ordered pair `(x, y)` seen from `p`, given each one's image from `p`.
#[inline]
pub fn relate(
    p: Point2<f64>,
    (fx, x): (&Footprint, &AngularImage),
    (fy, y): (&Footprint, &AngularImage),
    tol: Tolerances,
) -> PairRelation {
    PairRelation {
        occlusion: occlusion(p, (fx, x), (fy, y), tol.angular),
        side: side(x, y, tol.angular),
        depth: depth(x, y, tol.depth),
    }
}

/// The occlusion relation of `(x, y)` from `p`, angular tolerance `tau` (radians).
#[inline]
pub fn occlusion(
    p: Point2<f64>,
    (fx, x): (&Footprint, &AngularImage),
    (fy, y): (&Footprint, &AngularImage),
    tau: f64,
) -> Occlusion {
    // Express both images as intervals relative to x's centroid bearing; of the two ways
    // round the circle, use the one where they are closest.
    let d = wrap(y.bearing - x.bearing);
    let (a0, a1) = (x.lo, x.hi);
    let gap_at = |shift: f64| (a0.max(d + shift + y.lo)) - (a1.min(d + shift + y.hi));
    let other = if d > 0.0 { -2.0 * PI } else { 2.0 * PI };
    let shift = if gap_at(other) < gap_at(0.0) {
        other
    } else {
        0.0
    };
    let (b0, b1) = (d + shift + y.lo, d + shift + y.hi);
    let rcc = rcc8_of_intervals(a0, a1, b0, b1, tau);
    match rcc {
        Rcc8::Dc => Occlusion::Disconnected,
        Rcc8::Ec => Occlusion::Touching,
        _ => {
            let mid = x.bearing + 0.5 * (a0.max(b0) + a1.min(b1));
            let dir = Vector2::new(mid.cos(), mid.sin());
            let front = match (fx.ray_distance(p, dir), fy.ray_distance(p, dir)) {
                (Some(tx), Some(ty)) if tx != ty => {
                    if tx < ty {
                        Member::First
                    } else {
                        Member::Second
                    }
                }
                // Only reachable through rounding at a tangent: fall back on centroid depth.
                _ => {
                    if x.centroid_distance <= y.centroid_distance {
                        Member::First
                    } else {
                        Member::Second
                    }
                }
            };
            let rcc = if front == Member::First {
                rcc
            } else {
                inverse(rcc)
            };
            Occlusion::Occludes { front, rcc }
        }
    }
}

/// Left/Right of `x` relative to `y` from their centroid bearings.
///
/// `NonLeftRight` holds within `tau` of equal bearings, and also within `tau` of opposite
/// bearings (one ahead, one behind), where neither is to the left of the other; this keeps
/// the relation continuous all round the viewpoint.
#[inline]
pub fn side(x: &AngularImage, y: &AngularImage, tau: f64) -> Side {
    let s = wrap(x.bearing - y.bearing);
    if s > tau && s < PI - tau {
        Side::Left
    } else if s < -tau && s > -(PI - tau) {
        Side::Right
    } else {
        Side::NonLeftRight
    }
}

/// Closer/Further of `x` relative to `y` from centroid distances, tolerance `delta` (m).
#[inline]
pub fn depth(x: &AngularImage, y: &AngularImage, delta: f64) -> Depth {
    if x.centroid_distance < y.centroid_distance - delta {
        Depth::Closer
    } else if x.centroid_distance > y.centroid_distance + delta {
        Depth::Further
    } else {
        Depth::NonCloserFurther
    }
}

/// RCC8 with the arguments swapped.
pub fn inverse(r: Rcc8) -> Rcc8 {
    match r {
        Rcc8::Tpp => Rcc8::Tppi,
        Rcc8::Tppi => Rcc8::Tpp,
        Rcc8::Ntpp => Rcc8::Ntppi,
        Rcc8::Ntppi => Rcc8::Ntpp,
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::relation::RocName;

    fn map(text: &str) -> Map {
        Map::from_toml(text).expect("test map")
    }

    const SMALL_BEHIND_BIG: &str = r#"
name = "t"
[perception]
angular_tolerance_deg = 1.0
[[landmark]]
id = "big"
center = [0.0, 0.0]
size = [2.0, 0.4]
height = 1.0
[[landmark]]
id = "small"
center = [0.0, 2.0]
size = [0.4, 0.4]
height = 1.0
"#;

    #[test]
    fn small_box_hidden_behind_big_box_is_totally_occluded() {
        let m = map(SMALL_BEHIND_BIG);
        let View::Relations(r) = observe(&m, Point2::new(0.0, -2.0)) else {
            panic!("outside")
        };
        assert_eq!(
            r[0].occlusion,
            Occlusion::Occludes {
                front: Member::First,
                rcc: Rcc8::Ntppi
            }
        );
        assert_eq!(r[0].occlusion.name(), RocName::TotallyOccludesNtppi);
        assert_eq!(r[0].depth, Depth::Closer);
        assert_eq!(r[0].side, Side::NonLeftRight);
    }

    #[test]
    fn visible_fractions_hide_the_small_box_behind_the_big_one_only() {
        let m = map(SMALL_BEHIND_BIG);
        let mut f = Vec::new();
        // Behind the big box: the small one's whole image is covered.
        visible_fractions(&m, Point2::new(0.0, -2.0), &mut f);
        assert_eq!(f, vec![1.0, 0.0]);
        // From the side both are in the clear.
        visible_fractions(&m, Point2::new(5.0, 1.0), &mut f);
        assert!(f.iter().all(|&v| v == 1.0), "{f:?}");
        // Beyond the small box the big one shows on both sides of it: partly hidden.
        visible_fractions(&m, Point2::new(0.0, 5.0), &mut f);
        assert!(f[0] > 0.5 && f[0] < 1.0 && f[1] == 1.0, "{f:?}");
        // Inside a footprint nothing is visible of it.
        visible_fractions(&m, Point2::new(0.0, 0.0), &mut f);
        assert_eq!(f[0], 0.0);
    }

    #[test]
    fn from_the_other_side_the_small_box_partially_occludes() {
        let m = map(SMALL_BEHIND_BIG);
        let View::Relations(r) = observe(&m, Point2::new(0.0, 5.0)) else {
            panic!("outside")
        };
        assert_eq!(
            r[0].occlusion,
            Occlusion::Occludes {
                front: Member::Second,
                rcc: Rcc8::Ntpp
            }
        );
        assert_eq!(r[0].occlusion.name(), RocName::PartiallyOccludesNtpp);
        assert_eq!(
            r[0].predicates("big", "small")[0],
            "PartiallyOccludesNTPP(small,big)"
        );
    }

    #[test]
    fn side_view_is_disconnected_and_left_right() {
        let m = map(SMALL_BEHIND_BIG);
        let View::Relations(r) = observe(&m, Point2::new(6.0, 1.0)) else {
            panic!("outside")
        };
        assert_eq!(r[0].occlusion, Occlusion::Disconnected);
        // From the east looking west, big (south) is to the left of small (north).
        assert_eq!(r[0].side, Side::Left);
        assert_eq!(observe(&m, Point2::new(0.0, 0.0)), View::Inside(0));
    }
}
