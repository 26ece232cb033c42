//! The qualitative map and the belief as `visualization_msgs/MarkerArray`, in frame `map`, so
//! RViz and Foxglove draw them next to the camera image and the robot's path: `/pqs/map` (once),
//! `/pqs/belief/markers` (when the belief changes visibly) and `/pqs/ground_truth/path`.
//!
//! Every coordinate comes from the derived map; non-finite ones are never written (a region
//! without a finite label point is drawn without its label, and counted).

use nalgebra::Point2;
use roc_core::{QualitativeMap, Region};

use crate::msgs::{ColorRgba, Header, Marker, MarkerArray, Point, Pose, Time, Vector3};
use crate::topics::MAP_FRAME;

/// Namespaces of the markers, one per kind of shape (viewers list and toggle them by name).
pub mod ns {
    /// Landmark footprints as prisms of their height.
    pub const LANDMARKS: &str = "landmarks";
    /// Landmark ids above them.
    pub const LANDMARK_LABELS: &str = "landmark_labels";
    /// Mapped regions' boundaries (one marker per loop).
    pub const REGION_OUTLINES: &str = "region_outlines";
    /// Mapped regions' ids at their label points.
    pub const REGION_LABELS: &str = "region_labels";
    /// Mapped regions filled, opacity rising with belief.
    pub const BELIEF: &str = "belief";
    /// The answer's outline.
    pub const ANSWER: &str = "answer";
    /// The true path, one line per segment.
    pub const PATH: &str = "ground_truth_path";
}

/// Height of region outlines and fills above the floor, m (above the floor grid, below boxes).
const FLOOR_Z: f64 = 0.01;
/// Width of region outlines, m.
const OUTLINE_WIDTH: f64 = 0.03;
/// Width of the answer's outline, m.
const ANSWER_WIDTH: f64 = 0.08;
/// Height of region labels' letters, m.
const LABEL_HEIGHT: f64 = 0.3;
/// Opacity steps of a region's fill: a region is redrawn only when its step changes.
pub const BELIEF_LEVELS: u8 = 10;
/// Opacity of a region holding all the belief.
const FULL_OPACITY: f32 = 0.8;
/// A region's step changes only once its belief is this far (in steps) past the midpoint to
/// the next step, so a belief hovering at a step's edge does not redraw the region each frame.
pub const BELIEF_HYSTERESIS: f64 = 0.25;
/// Region fills are redrawn at most this often (log time, s); a new answer's outline is not
/// held back.
pub const BELIEF_MIN_INTERVAL_S: f64 = 0.1;
/// A full redraw of the fills this often (log time, s), so a viewer that seeks or joins late
/// shows the whole belief within this long.
pub const BELIEF_KEYFRAME_S: f64 = 5.0;
/// The true path is sent in segments of this length of time, s.
pub const PATH_SEGMENT_S: f64 = 1.0;
/// Path points closer than this to the last one kept are dropped, m.
const PATH_STEP_M: f64 = 0.05;

const OUTLINE_COLOR: ColorRgba = ColorRgba {
    r: 0.25,
    g: 0.25,
    b: 0.25,
    a: 1.0,
};
const LABEL_COLOR: ColorRgba = ColorRgba {
    r: 0.1,
    g: 0.1,
    b: 0.1,
    a: 1.0,
};
const ANSWER_COLOR: ColorRgba = ColorRgba {
    r: 0.85,
    g: 0.1,
    b: 0.1,
    a: 1.0,
};
const PATH_COLOR: ColorRgba = ColorRgba {
    r: 0.1,
    g: 0.6,
    b: 0.1,
    a: 1.0,
};
/// Fill colour of the belief (opacity set per region).
const BELIEF_RGB: [f32; 3] = [0.12, 0.47, 0.85];
/// Landmarks without a colour in the map.
const LANDMARK_GREY: [u8; 3] = [140, 140, 140];

fn marker(ns: &str, id: usize, kind: i32, time_ns: u64) -> Marker {
    Marker {
        header: Header {
            stamp: Time::from_nanos(time_ns),
            frame_id: MAP_FRAME.into(),
        },
        ns: ns.into(),
        id: i32::try_from(id).unwrap_or(i32::MAX),
        kind,
        action: Marker::ADD,
        scale: Vector3 {
            x: 1.0,
            y: 1.0,
            z: 1.0,
        },
        ..Marker::default()
    }
}

fn point(p: Point2<f64>, z: f64) -> Point {
    Point { x: p.x, y: p.y, z }
}

fn finite(p: Point2<f64>) -> bool {
    p.x.is_finite() && p.y.is_finite()
}

/// A loop worth a line: two points or more, all finite.
fn drawable(lp: &[Point2<f64>]) -> bool {
    lp.len() >= 2 && lp.iter().all(|&p| finite(p))
}

fn rgb(c: [u8; 3], a: f32) -> ColorRgba {
    ColorRgba {
        r: f32::from(c[0]) / 255.0,
        g: f32::from(c[1]) / 255.0,
        b: f32::from(c[2]) / 255.0,
        a,
    }
}

/// `/pqs/map`: what [`map_markers`] drew.
#[derive(Debug, Clone)]
pub struct MapMarkers {
    /// The markers.
    pub array: MarkerArray,
    /// Mapped regions drawn without a label (no finite label point).
    pub unlabelled: usize,
}

/// The map as markers: each landmark a prism of its footprint and height in its colour, with
/// its id above it; each mapped region's boundary loops and its id at its label point.
pub fn map_markers(qmap: &QualitativeMap, time_ns: u64) -> MapMarkers {
    let map = qmap.map();
    let mut markers = Vec::new();
    for (i, l) in map.landmarks().iter().enumerate() {
        let v = l.footprint.vertices();
        if !v.iter().all(|&p| finite(p)) || !l.height.is_finite() {
            continue;
        }
        let mut m = marker(ns::LANDMARKS, i, Marker::TRIANGLE_LIST, time_ns);
        m.color = rgb(l.color.unwrap_or(LANDMARK_GREY), 0.9);
        m.points = prism(v, l.height);
        markers.push(m);
        let mut label = marker(ns::LANDMARK_LABELS, i, Marker::TEXT_VIEW_FACING, time_ns);
        label.pose = Pose {
            position: point(l.footprint.centroid(), l.height + 0.25),
            ..Pose::default()
        };
        label.scale.z = LABEL_HEIGHT;
        label.color = LABEL_COLOR;
        label.text = l.id.clone();
        markers.push(label);
    }
    let mut unlabelled = 0;
    let mut outline_id = 0;
    for (i, r) in qmap.mapped_regions().iter().enumerate() {
        for lp in drawn_loops(r, cell_size(qmap)) {
            let mut m = marker(ns::REGION_OUTLINES, outline_id, Marker::LINE_STRIP, time_ns);
            outline_id += 1;
            m.scale.x = OUTLINE_WIDTH;
            m.color = OUTLINE_COLOR;
            m.points = closed_loop(&lp, FLOOR_Z + 0.005);
            markers.push(m);
        }
        if !finite(r.label_point) {
            unlabelled += 1;
            continue;
        }
        let mut label = marker(ns::REGION_LABELS, i, Marker::TEXT_VIEW_FACING, time_ns);
        label.pose = Pose {
            position: point(r.label_point, FLOOR_Z + 0.05),
            ..Pose::default()
        };
        label.scale.z = LABEL_HEIGHT;
        label.color = LABEL_COLOR;
        label.text = r.id.clone();
        markers.push(label);
    }
    MapMarkers {
        array: MarkerArray { markers },
        unlabelled,
    }
}

/// The triangles of a convex footprint's prism of height `height`: top and side faces.
fn prism(vertices: &[Point2<f64>], height: f64) -> Vec<Point> {
    let n = vertices.len();
    let mut out = Vec::with_capacity(3 * (n - 2) + 6 * n);
    for k in 1..n.saturating_sub(1) {
        out.extend([
            point(vertices[0], height),
            point(vertices[k], height),
            point(vertices[k + 1], height),
        ]);
    }
    for k in 0..n {
        let (a, b) = (vertices[k], vertices[(k + 1) % n]);
        out.extend([
            point(a, 0.0),
            point(b, 0.0),
            point(b, height),
            point(a, 0.0),
            point(b, height),
            point(a, height),
        ]);
    }
    out
}

fn closed_loop(lp: &[Point2<f64>], z: f64) -> Vec<Point> {
    lp.iter().chain(lp.first()).map(|&p| point(p, z)).collect()
}

/// A region's loops as the markers draw them, `cell` (m) the map's cell size: the traced cell
/// staircase straightened to within one cell, each chord keeping the area under it to a
/// quarter of a cell: 27–44 % fewer vertices on the shipped maps (three boxes 3,860 to 2,167,
/// `warehouse_24` 16,546 to 11,807), the fills' area still within 0.01 % of the regions'.
pub fn drawn_loops(region: &Region, cell: f64) -> Vec<Vec<Point2<f64>>> {
    region
        .loops
        .iter()
        .filter(|l| drawable(l))
        .map(|l| roc_core::raster::simplify_loop_keeping_area(l, cell, 0.25 * cell * cell))
        .collect()
}

/// The map's cell size, m (what [`drawn_loops`] smooths by).
fn cell_size(qmap: &QualitativeMap) -> f64 {
    let g = qmap.grid();
    g.hx.max(g.hy)
}

/// The area inside `loops` as triangles (the outer loop, the one of largest area, less its
/// holes), by ear clipping. The triangles' area equals the loops' signed area up to rounding.
pub fn region_triangles(loops: &[Vec<Point2<f64>>]) -> Vec<[Point2<f64>; 3]> {
    let outer = roc_core::raster::outer_loop(loops);
    if outer.len() < 3 || !drawable(outer) {
        return Vec::new();
    }
    // Earcut takes one outer ring and its holes (clockwise loops, inside the outer one).
    let mut vertices: Vec<[f64; 2]> = outer.iter().map(|p| [p.x, p.y]).collect();
    let mut holes: Vec<u32> = Vec::new();
    for l in loops {
        if !std::ptr::eq(l.as_slice(), outer)
            && drawable(l)
            && roc_core::raster::signed_area(l) < 0.0
        {
            holes.push(vertices.len() as u32);
            vertices.extend(l.iter().map(|p| [p.x, p.y]));
        }
    }
    let mut indices: Vec<u32> = Vec::new();
    earcut::Earcut::new().earcut(vertices.iter().copied(), &holes, &mut indices);
    indices
        .chunks_exact(3)
        .map(|t| {
            let p = |k: u32| {
                let [x, y] = vertices[k as usize];
                Point2::new(x, y)
            };
            [p(t[0]), p(t[1]), p(t[2])]
        })
        .collect()
}

/// `/pqs/belief/markers`: the mapped regions filled with opacity rising with their belief (the
/// square root, so a uniform belief over many regions still shows), the answer outlined.
///
/// The rule that keeps the log small: a frame yields a message only when the answer changed
/// or, at most every [`BELIEF_MIN_INTERVAL_S`], a region's opacity step ([`BELIEF_LEVELS`]
/// steps, with [`BELIEF_HYSTERESIS`]) changed, and the message holds only what changed (a
/// region whose step falls to 0 is deleted). Every [`BELIEF_KEYFRAME_S`] of log time the whole
/// belief is sent again. At most one message per frame, so at most the camera's rate.
#[derive(Debug, Clone)]
pub struct BeliefMarkers {
    /// Per mapped region, its fill's triangle vertices.
    fills: Vec<Vec<Point>>,
    /// Per mapped region, its boundary loops (the answer's outline).
    outlines: Vec<Vec<Vec<Point>>>,
    /// The opacity step last sent per region.
    levels: Vec<u8>,
    answer: Option<usize>,
    /// Loops of the answer's outline last drawn (marker ids `0..answer_loops`).
    answer_loops: usize,
    last_keyframe_ns: Option<u64>,
    /// When fills were last redrawn.
    last_fills_ns: Option<u64>,
}

impl BeliefMarkers {
    /// Triangulates the mapped regions of `qmap` once.
    pub fn new(qmap: &QualitativeMap) -> BeliefMarkers {
        let regions = qmap.mapped_regions();
        let loops: Vec<Vec<Vec<Point2<f64>>>> = regions
            .iter()
            .map(|r| drawn_loops(r, cell_size(qmap)))
            .collect();
        BeliefMarkers {
            fills: loops
                .iter()
                .map(|l| {
                    region_triangles(l)
                        .iter()
                        .flat_map(|t| t.map(|p| point(p, FLOOR_Z)))
                        .collect()
                })
                .collect(),
            outlines: loops
                .iter()
                .map(|l| l.iter().map(|l| closed_loop(l, FLOOR_Z + 0.02)).collect())
                .collect(),
            levels: vec![0; regions.len()],
            answer: None,
            answer_loops: 0,
            last_keyframe_ns: None,
            last_fills_ns: None,
        }
    }

    /// The opacity step of a belief `b` in `[0, 1]`.
    pub fn level(b: f64) -> u8 {
        Self::steps(b).round() as u8
    }

    /// A belief `b` on the continuous scale of opacity steps, `0..=BELIEF_LEVELS`.
    fn steps(b: f64) -> f64 {
        let b = if b.is_finite() {
            b.clamp(0.0, 1.0)
        } else {
            0.0
        };
        b.sqrt() * f64::from(BELIEF_LEVELS)
    }

    /// The markers for a frame with `belief` over the mapped regions and `answer` (a mapped
    /// region index), or `None` when nothing changed visibly.
    pub fn update(&mut self, belief: &[f64], answer: usize, time_ns: u64) -> Option<MarkerArray> {
        let since = |t: Option<u64>| t.map(|t| time_ns.saturating_sub(t) as f64 * 1e-9);
        let keyframe = since(self.last_keyframe_ns).is_none_or(|s| s >= BELIEF_KEYFRAME_S);
        let answer_changed = self.answer != Some(answer);
        let fills_due =
            keyframe || since(self.last_fills_ns).is_none_or(|s| s >= BELIEF_MIN_INTERVAL_S);
        if !fills_due && !answer_changed {
            return None;
        }
        let mut markers = Vec::new();
        if keyframe {
            // Without a namespace: RViz and Foxglove both clear the whole topic (what they do
            // with a namespaced DELETEALL differs), then everything is drawn again.
            self.last_keyframe_ns = Some(time_ns);
            self.answer_loops = 0;
            let mut clear = marker("", 0, Marker::TRIANGLE_LIST, time_ns);
            clear.action = Marker::DELETEALL;
            markers.push(clear);
        }
        let mut fills_sent = false;
        for (i, fill) in self.fills.iter().enumerate().filter(|_| fills_due) {
            let steps = Self::steps(belief.get(i).copied().unwrap_or(0.0));
            if !keyframe && (steps - f64::from(self.levels[i])).abs() <= 0.5 + BELIEF_HYSTERESIS {
                continue;
            }
            let level = steps.round() as u8;
            self.levels[i] = level;
            fills_sent = true;
            if level == 0 || fill.is_empty() {
                if !keyframe {
                    let mut gone = marker(ns::BELIEF, i, Marker::TRIANGLE_LIST, time_ns);
                    gone.action = Marker::DELETE;
                    markers.push(gone);
                }
                continue;
            }
            let mut m = marker(ns::BELIEF, i, Marker::TRIANGLE_LIST, time_ns);
            let a = FULL_OPACITY * f32::from(level) / f32::from(BELIEF_LEVELS);
            m.color = ColorRgba {
                r: BELIEF_RGB[0],
                g: BELIEF_RGB[1],
                b: BELIEF_RGB[2],
                a,
            };
            m.points = fill.clone();
            markers.push(m);
        }
        if keyframe || answer_changed {
            self.answer = Some(answer);
            let loops = self.outlines.get(answer).map_or(&[][..], Vec::as_slice);
            for (k, lp) in loops.iter().enumerate() {
                let mut m = marker(ns::ANSWER, k, Marker::LINE_STRIP, time_ns);
                m.scale.x = ANSWER_WIDTH;
                m.color = ANSWER_COLOR;
                m.points = lp.clone();
                markers.push(m);
            }
            // The old answer's extra loops (holes) go; the others were just replaced.
            for k in loops.len()..self.answer_loops {
                let mut gone = marker(ns::ANSWER, k, Marker::LINE_STRIP, time_ns);
                gone.action = Marker::DELETE;
                markers.push(gone);
            }
            self.answer_loops = loops.len();
        }
        if fills_sent {
            self.last_fills_ns = Some(time_ns);
        }
        if markers.is_empty() {
            return None;
        }
        Some(MarkerArray { markers })
    }
}

/// `/pqs/ground_truth/path`: the true path as line segments of [`PATH_SEGMENT_S`] each, every
/// segment a new marker (a viewer keeps them all), joined end to start.
#[derive(Debug, Clone, Default)]
pub struct PathMarkers {
    points: Vec<Point2<f64>>,
    started_ns: Option<u64>,
    segments: usize,
}

impl PathMarkers {
    /// An empty path.
    pub fn new() -> PathMarkers {
        PathMarkers::default()
    }

    /// Adds the true position at `time_ns`; returns the segment that just ended, if any.
    /// Non-finite positions are skipped.
    pub fn push(&mut self, time_ns: u64, p: Point2<f64>) -> Option<MarkerArray> {
        if !finite(p) {
            return None;
        }
        let started = *self.started_ns.get_or_insert(time_ns);
        if self
            .points
            .last()
            .is_none_or(|q| (p - q).norm() >= PATH_STEP_M)
        {
            self.points.push(p);
        }
        (time_ns.saturating_sub(started) as f64 * 1e-9 >= PATH_SEGMENT_S)
            .then(|| self.flush(time_ns))
            .flatten()
    }

    /// Ends a run: its last segment, if any; the next run's path starts afresh (not joined).
    pub fn end_run(&mut self, time_ns: u64) -> Option<MarkerArray> {
        let last = self.flush(time_ns);
        self.points.clear();
        self.started_ns = None;
        last
    }

    /// The segment in progress, if it has two points or more (call at the end of a log).
    pub fn flush(&mut self, time_ns: u64) -> Option<MarkerArray> {
        self.started_ns = Some(time_ns);
        if self.points.len() < 2 {
            return None;
        }
        let last = *self.points.last()?;
        let mut m = marker(ns::PATH, self.segments, Marker::LINE_STRIP, time_ns);
        self.segments += 1;
        m.scale.x = 0.04;
        m.color = PATH_COLOR;
        m.points = self
            .points
            .iter()
            .map(|&p| point(p, FLOOR_Z + 0.03))
            .collect();
        self.points.clear();
        self.points.push(last);
        Some(MarkerArray { markers: vec![m] })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use roc_core::{Map, THREE_BOXES_TOML};

    fn three_boxes() -> QualitativeMap {
        QualitativeMap::derive(Map::from_toml(THREE_BOXES_TOML).expect("map")).expect("derive")
    }

    fn triangle_area(t: &[Point2<f64>; 3]) -> f64 {
        0.5 * ((t[1] - t[0]).perp(&(t[2] - t[0]))).abs()
    }

    #[test]
    fn region_fills_cover_each_mapped_region_within_one_percent() {
        for toml in [
            THREE_BOXES_TOML,
            include_str!("../../../maps/room_6.toml"),
            include_str!("../../../maps/warehouse_24.toml"),
        ] {
            let qmap = QualitativeMap::derive(Map::from_toml(toml).expect("map")).expect("derive");
            for r in qmap.mapped_regions() {
                let loops = drawn_loops(r, cell_size(&qmap));
                let area: f64 = region_triangles(&loops).iter().map(triangle_area).sum();
                assert!(
                    (area - r.area).abs() <= 0.01 * r.area,
                    "{} {}: fill {area:.4} m², region {:.4} m²",
                    qmap.map().name,
                    r.id,
                    r.area
                );
            }
        }
    }

    #[test]
    fn map_markers_carry_no_nan_and_label_every_region() {
        let qmap = three_boxes();
        let m = map_markers(&qmap, 5);
        assert_eq!(m.unlabelled, 0);
        let labels = m
            .array
            .markers
            .iter()
            .filter(|m| m.ns == ns::REGION_LABELS)
            .count();
        assert_eq!(labels, qmap.mapped_regions().len());
        for mk in &m.array.markers {
            let p = &mk.pose.position;
            assert!(p.x.is_finite() && p.y.is_finite() && p.z.is_finite());
            assert!(mk.points.iter().all(|p| p.x.is_finite() && p.y.is_finite()));
            assert!(mk.kind != Marker::TRIANGLE_LIST || mk.points.len() % 3 == 0);
        }
    }

    #[test]
    fn belief_markers_send_only_visible_changes_and_a_keyframe() {
        let qmap = three_boxes();
        let n = qmap.mapped_regions().len();
        let mut b = BeliefMarkers::new(&qmap);
        let uniform = vec![1.0 / n as f64; n];
        let first = b
            .update(&uniform, 0, 0)
            .expect("the first frame is a keyframe");
        assert_eq!(first.markers[0].action, Marker::DELETEALL);
        assert_eq!(first.markers[0].ns, "", "a keyframe clears the whole topic");
        assert!(
            first.markers[1..]
                .iter()
                .all(|m| m.action != Marker::DELETEALL),
            "one clear, then only additions"
        );
        assert!(
            b.update(&uniform, 0, 33_000_000).is_none(),
            "nothing changed"
        );
        let mut peaked = vec![0.0; n];
        peaked[3] = 1.0;
        let answer = b.update(&peaked, 3, 66_000_000).expect("a new answer");
        assert!(
            answer.markers.iter().all(|m| m.ns == ns::ANSWER),
            "within {BELIEF_MIN_INTERVAL_S} s of the last fills, only the answer's outline"
        );
        let change = b.update(&peaked, 3, 133_000_000).expect("changed");
        let fills: Vec<&Marker> = change
            .markers
            .iter()
            .filter(|m| m.ns == ns::BELIEF)
            .collect();
        // Every region changed step: region 3 up, the others deleted.
        assert_eq!(fills.len(), n);
        assert_eq!(
            fills.iter().filter(|m| m.action == Marker::DELETE).count(),
            n - 1
        );
        assert!(change.markers.iter().all(|m| m.ns == ns::BELIEF));
        let mut hovering = peaked.clone();
        // Region 3 at 9.49 steps (√0.9·10): past the midpoint to step 9, not by the hysteresis.
        hovering[3] = 0.9;
        assert!(
            b.update(&hovering, 3, 266_000_000).is_none(),
            "a belief hovering at a step's edge redraws nothing"
        );
        hovering[3] = 0.8;
        let down = b.update(&hovering, 3, 300_000_000).expect("a step down");
        assert_eq!(down.markers.len(), 1);
        let again = b.update(&peaked, 3, (BELIEF_KEYFRAME_S * 1e9) as u64 + 66_000_000);
        assert_eq!(
            again.expect("keyframe").markers[0].action,
            Marker::DELETEALL
        );
    }

    #[test]
    fn path_segments_join_and_skip_non_finite_points() {
        let mut path = PathMarkers::new();
        let mut segments = Vec::new();
        for k in 0..70u64 {
            let p = Point2::new(0.1 * k as f64, 0.0);
            segments.extend(path.push(k * 33_333_333, p));
            assert!(
                path.push(k * 33_333_333 + 1, Point2::new(f64::NAN, 0.0))
                    .is_none()
            );
        }
        segments.extend(path.flush(70 * 33_333_333));
        assert_eq!(segments.len(), 3);
        let end_of_first = *segments[0].markers[0].points.last().expect("points");
        assert_eq!(segments[1].markers[0].points[0], end_of_first);
    }
}
