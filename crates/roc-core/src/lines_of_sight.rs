//! Lines of sight: the four bitangents of each pair of footprints.

use nalgebra::Point2;

use crate::footprint::Footprint;
use crate::map::Map;

/// Outer bitangents keep both footprints on one side; inner ones separate them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LineKind {
    /// Both footprints on the same side.
    Outer,
    /// The footprints on opposite sides: crossing it changes DC to occlusion.
    Inner,
}

impl LineKind {
    /// `"outer"` or `"inner"`.
    pub fn as_str(self) -> &'static str {
        match self {
            LineKind::Outer => "outer",
            LineKind::Inner => "inner",
        }
    }
}

/// One bitangent of the pair `(x, y)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineOfSight {
    /// Indices of the pair in map order.
    pub pair: (usize, usize),
    /// Outer or inner.
    pub kind: LineKind,
    /// Tangent point on x, then on y. Where an edge lies on the line, the point farthest
    /// from the other footprint: the line's occlusion boundary starts beyond it.
    pub tangent_points: [Point2<f64>; 2],
}

/// The 4 lines of sight of every pair, pairs in map order, outer before inner.
pub fn lines_of_sight(map: &Map) -> Vec<LineOfSight> {
    let lm = map.landmarks();
    map.pairs()
        .iter()
        .flat_map(|&(i, j)| {
            bitangents(&lm[i].footprint, &lm[j].footprint)
                .into_iter()
                .map(move |(kind, tangent_points)| LineOfSight {
                    pair: (i, j),
                    kind,
                    tangent_points,
                })
        })
        .collect()
}

/// The bitangents of two disjoint convex footprints: `(kind, [point on a, point on b])`.
pub fn bitangents(a: &Footprint, b: &Footprint) -> Vec<(LineKind, [Point2<f64>; 2])> {
    let scale = a
        .vertices()
        .iter()
        .chain(b.vertices())
        .map(|v| v.coords.norm())
        .fold(1.0, f64::max);
    let eps = 1e-9 * scale;
    let mut found: Vec<(LineKind, i32, [Point2<f64>; 2], f64)> = Vec::new();
    for &u in a.vertices() {
        for &v in b.vertices() {
            let dir = v - u;
            let len = dir.norm();
            if len < eps {
                continue;
            }
            let side = |p: Point2<f64>| (dir.x * (p.y - u.y) - dir.y * (p.x - u.x)) / len;
            let side_of = |f: &Footprint| {
                let (mut lo, mut hi) = (0.0_f64, 0.0_f64);
                for &p in f.vertices() {
                    let s = side(p);
                    lo = lo.min(s);
                    hi = hi.max(s);
                }
                if hi <= eps {
                    Some(-1)
                } else if lo >= -eps {
                    Some(1)
                } else {
                    None
                }
            };
            let (Some(sa), Some(sb)) = (side_of(a), side_of(b)) else {
                continue;
            };
            let kind = if sa == sb {
                LineKind::Outer
            } else {
                LineKind::Inner
            };
            // With the line directed from a to b, (kind, side of a) names each of the 4
            // bitangents once. An edge lying on the line yields it through several vertex
            // pairs: keep the tangent points farthest apart (farthest from the other body).
            match found.iter_mut().find(|(k, s, _, _)| *k == kind && *s == sa) {
                Some(entry) if len > entry.3 => *entry = (kind, sa, [u, v], len),
                Some(_) => {}
                None => found.push((kind, sa, [u, v], len)),
            }
        }
    }
    let mut out: Vec<(LineKind, [Point2<f64>; 2])> =
        found.into_iter().map(|(k, _, p, _)| (k, p)).collect();
    out.sort_by_key(|(k, _)| *k == LineKind::Inner);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn two_boxes_have_two_outer_and_two_inner_bitangents() {
        let a = Footprint::from_box(Point2::new(0.0, 0.0), Vector2::new(1.0, 1.0), 0.0).expect("a");
        let b = Footprint::from_box(Point2::new(4.0, 0.0), Vector2::new(1.0, 1.0), 0.0).expect("b");
        let lines = bitangents(&a, &b);
        assert_eq!(lines.len(), 4, "{lines:?}");
        assert_eq!(
            lines.iter().filter(|(k, _)| *k == LineKind::Outer).count(),
            2
        );
        // Equal aligned boxes: outer tangents are the edges y = ±0.5; tangent points are the
        // outermost corners.
        for (kind, pts) in &lines {
            if *kind == LineKind::Outer {
                assert!(
                    (pts[0].y.abs() - 0.5).abs() < 1e-12 && (pts[0].x + 0.5).abs() < 1e-12,
                    "{pts:?}"
                );
                assert!((pts[1].x - 4.5).abs() < 1e-12);
            } else {
                assert!(
                    (pts[0].x - 0.5).abs() < 1e-12 && (pts[1].x - 3.5).abs() < 1e-12,
                    "{pts:?}"
                );
            }
        }
    }

    #[test]
    fn rotated_boxes_of_different_sizes_have_four() {
        let a = Footprint::from_box(Point2::new(0.0, 0.0), Vector2::new(1.2, 0.4), 0.3).expect("a");
        let b = Footprint::from_box(Point2::new(2.0, 3.0), Vector2::new(0.5, 0.5), 1.0).expect("b");
        let lines = bitangents(&a, &b);
        assert_eq!(lines.len(), 4);
        assert_eq!(
            lines.iter().filter(|(k, _)| *k == LineKind::Inner).count(),
            2
        );
    }
}
