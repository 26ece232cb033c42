//! Landmark footprints: convex polygons on the floor plane, backed by parry's `ConvexPolygon`.

use nalgebra::{Isometry2, Point2, Vector2};
use parry2d_f64::shape::ConvexPolygon;

use crate::angle::fast_atan2;

/// Why a vertex list is not a usable footprint.
#[derive(Debug, Clone, PartialEq)]
pub enum FootprintProblem {
    /// Fewer than three distinct, non-collinear vertices.
    Degenerate,
    /// A coordinate is NaN or infinite.
    NotFinite,
    /// The vertex at this index lies strictly inside the convex hull of the others.
    NotConvex(usize),
}

impl std::fmt::Display for FootprintProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FootprintProblem::Degenerate => {
                write!(f, "needs at least 3 vertices that are not collinear")
            }
            FootprintProblem::NotFinite => write!(f, "coordinates must be finite numbers"),
            FootprintProblem::NotConvex(i) => {
                write!(
                    f,
                    "polygon is not convex: vertex {i} lies inside the hull of the others"
                )
            }
        }
    }
}

/// A convex footprint, vertices counter-clockwise in the world frame (m).
#[derive(Debug, Clone)]
pub struct Footprint {
    vertices: Vec<Point2<f64>>,
    /// Per edge `(ex, ey, ex·ay − ey·ax)`: `p` is inside when `ex·py − ey·px ≥ c` for all.
    half_planes: Vec<[f64; 3]>,
    centroid: Point2<f64>,
    area: f64,
    shape: ConvexPolygon,
}

impl Footprint {
    /// An oriented box: `size` = (width along `yaw`, depth), m; `yaw` in radians.
    pub fn from_box(
        center: Point2<f64>,
        size: Vector2<f64>,
        yaw: f64,
    ) -> Result<Self, FootprintProblem> {
        let world_from_box = Isometry2::new(center.coords, yaw);
        let (hx, hy) = (size.x / 2.0, size.y / 2.0);
        let corners = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
            .map(|(x, y)| world_from_box * Point2::new(x, y));
        Self::from_convex_points(&corners)
    }

    /// A convex polygon from its vertices in any order; rejects non-convex lists.
    pub fn from_convex_points(points: &[Point2<f64>]) -> Result<Self, FootprintProblem> {
        if points.iter().any(|p| !p.x.is_finite() || !p.y.is_finite()) {
            return Err(FootprintProblem::NotFinite);
        }
        // parry panics on a cloud without three non-collinear points (e.g. repeated points).
        if !spans_a_triangle(points) {
            return Err(FootprintProblem::Degenerate);
        }
        let glam_points: Vec<glam::DVec2> =
            points.iter().map(|p| glam::DVec2::new(p.x, p.y)).collect();
        let shape =
            ConvexPolygon::from_convex_hull(&glam_points).ok_or(FootprintProblem::Degenerate)?;
        let vertices: Vec<Point2<f64>> = shape
            .points()
            .iter()
            .map(|v| Point2::new(v.x, v.y))
            .collect();
        if vertices.len() < 3 {
            return Err(FootprintProblem::Degenerate);
        }
        let area = signed_area(&vertices);
        if area.abs() < 1e-12 {
            return Err(FootprintProblem::Degenerate);
        }
        // Every input point must be on the hull boundary (a hull vertex or on a hull edge).
        let scale = vertices.iter().map(|v| v.coords.norm()).fold(1.0, f64::max);
        for (i, p) in points.iter().enumerate() {
            let inside_depth = vertices
                .iter()
                .zip(vertices.iter().cycle().skip(1))
                .map(|(a, b)| {
                    let e = b - a;
                    (e.x * (p.y - a.y) - e.y * (p.x - a.x)) / e.norm()
                })
                .fold(f64::INFINITY, f64::min);
            if inside_depth > 1e-9 * scale {
                return Err(FootprintProblem::NotConvex(i));
            }
        }
        let centroid = polygon_centroid(&vertices, area);
        let n = vertices.len();
        let half_planes = (0..n)
            .map(|i| {
                let (a, b) = (vertices[i], vertices[(i + 1) % n]);
                let (ex, ey) = (b.x - a.x, b.y - a.y);
                [ex, ey, ex * a.y - ey * a.x]
            })
            .collect();
        Ok(Footprint {
            vertices,
            half_planes,
            centroid,
            area: area.abs(),
            shape,
        })
    }

    /// Vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Point2<f64>] {
        &self.vertices
    }

    /// Area centroid, m.
    pub fn centroid(&self) -> Point2<f64> {
        self.centroid
    }

    /// Area, m².
    pub fn area(&self) -> f64 {
        self.area
    }

    /// The parry shape, for queries this type does not wrap.
    pub fn shape(&self) -> &ConvexPolygon {
        &self.shape
    }

    /// True when `p` is inside or on the boundary.
    #[inline]
    pub fn contains(&self, p: Point2<f64>) -> bool {
        self.half_planes
            .iter()
            .all(|[ex, ey, c]| ex * p.y - ey * p.x >= *c)
    }

    /// Edges as (start, end) pairs, counter-clockwise.
    pub fn edges(&self) -> impl Iterator<Item = (Point2<f64>, Point2<f64>)> + '_ {
        let n = self.vertices.len();
        (0..n).map(move |i| (self.vertices[i], self.vertices[(i + 1) % n]))
    }

    /// Distance along the ray `origin + t·dir` (`dir` unit) to the footprint, by clipping the
    /// ray against each edge's half-plane; `None` if the ray misses. 0 when `origin` is inside.
    pub fn ray_distance(&self, origin: Point2<f64>, dir: Vector2<f64>) -> Option<f64> {
        let (mut t_enter, mut t_exit) = (0.0_f64, f64::INFINITY);
        for (a, b) in self.edges() {
            let e = b - a;
            // Inside is where cross(e, p - a) >= 0.
            let num = e.x * (origin.y - a.y) - e.y * (origin.x - a.x);
            let den = e.x * dir.y - e.y * dir.x;
            if den.abs() < 1e-15 {
                if num < 0.0 {
                    return None;
                }
                continue;
            }
            let t = -num / den;
            if den > 0.0 {
                t_enter = t_enter.max(t);
            } else {
                t_exit = t_exit.min(t);
            }
            if t_enter > t_exit {
                return None;
            }
        }
        Some(t_enter)
    }

    /// The angular image seen from `p`: bearing of the centroid and the offsets of the two
    /// extreme vertices from it (radians, `lo < 0 < hi`). `None` when `p` is inside.
    #[inline]
    pub fn image_from(&self, p: Point2<f64>) -> Option<AngularImage> {
        if self.contains(p) {
            return None;
        }
        // From outside a convex polygon the image spans less than pi, so "more
        // counter-clockwise" is a cross-product sign: find both extreme vertices without
        // angles, then take only their two angles.
        let rel = |v: &Point2<f64>| (v.x - p.x, v.y - p.y);
        let cross = |a: (f64, f64), b: (f64, f64)| a.0 * b.1 - a.1 * b.0;
        let first = rel(&self.vertices[0]);
        let (mut ccw, mut cw) = (first, first);
        for v in &self.vertices[1..] {
            let d = rel(v);
            if cross(ccw, d) > 0.0 {
                ccw = d;
            }
            if cross(cw, d) < 0.0 {
                cw = d;
            }
        }
        let (cx, cy) = (self.centroid.x - p.x, self.centroid.y - p.y);
        let offset = |d: (f64, f64)| fast_atan2(cx * d.1 - cy * d.0, cx * d.0 + cy * d.1);
        let (lo, hi) = (offset(cw).min(0.0), offset(ccw).max(0.0));
        Some(AngularImage {
            bearing: fast_atan2(cy, cx),
            lo,
            hi,
            centroid_distance: (cx * cx + cy * cy).sqrt(),
        })
    }
}

/// The angular image of a footprint from a viewpoint (radians, world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngularImage {
    /// Bearing of the footprint's centroid, `(-π, π]`.
    pub bearing: f64,
    /// Offset of the clockwise-most extreme direction from `bearing` (≤ 0).
    pub lo: f64,
    /// Offset of the counter-clockwise-most extreme direction from `bearing` (≥ 0).
    pub hi: f64,
    /// Distance from the viewpoint to the centroid, m.
    pub centroid_distance: f64,
}

impl AngularImage {
    /// Angular width, radians.
    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }
}

fn signed_area(v: &[Point2<f64>]) -> f64 {
    let n = v.len();
    (0..n)
        .map(|i| v[i].x * v[(i + 1) % n].y - v[(i + 1) % n].x * v[i].y)
        .sum::<f64>()
        / 2.0
}

fn polygon_centroid(v: &[Point2<f64>], signed_area: f64) -> Point2<f64> {
    let n = v.len();
    let (mut cx, mut cy) = (0.0, 0.0);
    for i in 0..n {
        let (a, b) = (v[i], v[(i + 1) % n]);
        let w = a.x * b.y - b.x * a.y;
        cx += (a.x + b.x) * w;
        cy += (a.y + b.y) * w;
    }
    Point2::new(cx / (6.0 * signed_area), cy / (6.0 * signed_area))
}

/// True when three of `points` are not collinear (relative to the cloud's extent).
fn spans_a_triangle(points: &[Point2<f64>]) -> bool {
    let Some(&p0) = points.first() else {
        return false;
    };
    let Some(p1) = points
        .iter()
        .copied()
        .max_by(|a, b| (a - p0).norm_squared().total_cmp(&(b - p0).norm_squared()))
    else {
        return false;
    };
    let e = p1 - p0;
    let extent = e.norm();
    if extent == 0.0 {
        return false;
    }
    let widest = points
        .iter()
        .map(|p| (e.x * (p.y - p0.y) - e.y * (p.x - p0.x)).abs())
        .fold(0.0, f64::max);
    widest > 1e-12 * extent * extent
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> Footprint {
        Footprint::from_box(Point2::new(1.0, 2.0), Vector2::new(2.0, 1.0), 0.0).expect("box")
    }

    #[test]
    fn box_has_expected_area_centroid_and_ccw_order() {
        let f = unit_box();
        assert!((f.area() - 2.0).abs() < 1e-12);
        assert!((f.centroid() - Point2::new(1.0, 2.0)).norm() < 1e-12);
        assert!(signed_area(f.vertices()) > 0.0);
        assert!(f.contains(Point2::new(1.9, 2.4)));
        assert!(!f.contains(Point2::new(2.1, 2.0)));
    }

    #[test]
    fn non_convex_polygon_is_rejected() {
        let pts = [[0.0, 0.0], [2.0, 0.0], [1.0, 0.5], [2.0, 2.0], [0.0, 2.0]]
            .map(|[x, y]| Point2::new(x, y));
        assert_eq!(
            Footprint::from_convex_points(&pts).err(),
            Some(FootprintProblem::NotConvex(2))
        );
    }

    #[test]
    fn vertex_order_does_not_matter() {
        let pts = [[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 2.0]].map(|[x, y]| Point2::new(x, y));
        let f = Footprint::from_convex_points(&pts).expect("convex");
        assert!((f.area() - 4.0).abs() < 1e-12);
    }

    #[test]
    fn ray_distance_hits_near_face() {
        let f = unit_box();
        let d = f
            .ray_distance(Point2::new(-3.0, 2.0), Vector2::new(1.0, 0.0))
            .expect("hit");
        assert!((d - 3.0).abs() < 1e-12);
        assert!(
            f.ray_distance(Point2::new(-3.0, 2.0), Vector2::new(-1.0, 0.0))
                .is_none()
        );
        assert!(
            f.ray_distance(Point2::new(-3.0, 5.0), Vector2::new(1.0, 0.0))
                .is_none()
        );
    }

    #[test]
    fn image_spans_the_box() {
        let f = unit_box();
        let img = f.image_from(Point2::new(1.0, -1.0)).expect("outside");
        assert!((img.bearing - std::f64::consts::FRAC_PI_2).abs() < 1e-7);
        // Near face at distance 2.5, half width 1: atan(1/2.5).
        assert!((img.hi - (1.0f64 / 2.5).atan()).abs() < 1e-7);
        assert!((img.lo + (1.0f64 / 2.5).atan()).abs() < 1e-7);
        assert!(f.image_from(Point2::new(1.0, 2.0)).is_none());
    }
}
