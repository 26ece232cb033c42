//! Perception: one frame's detections → the observed pair relations (the paper's "qualitatively
//! classify the spatial relations", §6.1).
//!
//! Each detection's box is the *visible* part of a landmark. Its columns give an angular
//! interval; its depth (when given) the distance. A landmark whose visible width is narrower
//! than the map says it must look at that distance is *truncated*: something nearer hides part
//! of it. For a pair whose visible intervals touch or overlap, the nearer one is the occluder
//! and the farther one's full (amodal) image is rebuilt from its visible part, extended towards
//! the occluder to the width the map predicts; the RCC8 relation of the two images names the
//! ROC relation. A landmark seen partially occluded that vanishes behind its occluder is
//! reported totally occluded until a transition is observed (it reappears, or the occluder
//! leaves the view).

use roc_core::camera::Intrinsics;
use roc_core::relation::rcc8_of_intervals;
use roc_core::{Depth, Map, Member, Occlusion, Rcc8, Side};

use crate::detection::Detection;
use crate::observation::{LandmarkView, Observation, PairObservation};

/// Counts of detections skipped, by reason (never a panic, never a NaN belief).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PerceptionWarnings {
    /// Id not in the map.
    pub unknown_landmark: u64,
    /// NaN, infinite or negative-size box.
    pub invalid_box: u64,
    /// Box entirely outside the image.
    pub outside_image: u64,
    /// Second detection of a landmark in one frame (the higher score is kept).
    pub duplicate: u64,
}

impl PerceptionWarnings {
    /// All skipped detections.
    pub fn total(&self) -> u64 {
        self.unknown_landmark + self.invalid_box + self.outside_image + self.duplicate
    }
}

/// A landmark as seen in the frame.
#[derive(Debug, Clone, Copy)]
struct Seen {
    /// Visible angular interval (radians, counter-clockwise positive from the optical axis).
    lo: f64,
    hi: f64,
    /// Bearing of the landmark centre.
    bearing: f64,
    /// Planar distance to the centre, m.
    distance: Option<f64>,
    /// True when `bearing` comes from a centre estimate rather than the box.
    centred: bool,
    /// Touches the left or right image border (cut by the field of view).
    cut_left: bool,
    cut_right: bool,
}

/// Turns detections into relations; keeps the little memory total occlusion needs.
#[derive(Debug, Clone)]
pub struct Perceiver {
    ids: Vec<String>,
    /// Landmark indices in the order of their ids (unique in a map), for a binary search.
    by_id: Vec<usize>,
    pairs: Vec<(usize, usize)>,
    /// Per landmark, the indices of the pairs it is in.
    pairs_of: Vec<Vec<usize>>,
    /// Scratch: the pairs a frame looks at, and per pair whether it is listed already.
    touched: Vec<usize>,
    listed: Vec<bool>,
    /// Per landmark: (narrowest, widest) horizontal extent of its footprint, m.
    widths: Vec<(f64, f64)>,
    intrinsics: Intrinsics,
    tau: f64,
    delta: f64,
    /// Last frame's view of each landmark.
    last_seen: Vec<Option<Seen>>,
    /// Scratch, kept between frames: this frame's view of each landmark and the score of the
    /// detection it comes from.
    seen: Vec<Option<Seen>>,
    scores: Vec<f64>,
    /// Per pair: the occluder of a pair seen partially occluded last frame.
    last_occluder: Vec<Option<Member>>,
    /// Per pair: a total occlusion inferred and not yet cleared.
    total: Vec<Option<Member>>,
    warnings: PerceptionWarnings,
}

impl Perceiver {
    /// A perceiver for `map` seen through `intrinsics`.
    pub fn new(map: &Map, intrinsics: Intrinsics) -> Perceiver {
        let n = map.landmarks().len();
        let mut pairs_of = vec![Vec::new(); n];
        for (k, &(x, y)) in map.pairs().iter().enumerate() {
            pairs_of[x].push(k);
            pairs_of[y].push(k);
        }
        let ids: Vec<String> = map.landmarks().iter().map(|l| l.id.clone()).collect();
        let mut by_id: Vec<usize> = (0..n).collect();
        by_id.sort_by(|&a, &b| ids[a].cmp(&ids[b]));
        Perceiver {
            ids,
            by_id,
            pairs: map.pairs().to_vec(),
            pairs_of,
            touched: Vec::new(),
            listed: vec![false; map.pairs().len()],
            widths: map
                .landmarks()
                .iter()
                .map(|l| caliper_widths(l.footprint.vertices()))
                .collect(),
            intrinsics,
            tau: map.tolerances.angular,
            delta: map.tolerances.depth,
            last_seen: vec![None; n],
            seen: vec![None; n],
            scores: vec![0.0; n],
            last_occluder: vec![None; map.pairs().len()],
            total: vec![None; map.pairs().len()],
            warnings: PerceptionWarnings::default(),
        }
    }

    /// Replaces the intrinsics (a CameraInfo arrived).
    pub fn set_intrinsics(&mut self, intrinsics: Intrinsics) {
        self.intrinsics = intrinsics;
    }

    /// Detections skipped so far.
    pub fn warnings(&self) -> PerceptionWarnings {
        self.warnings
    }

    /// Forgets the total-occlusion memory (after a reset or a gap in the log).
    pub fn clear_memory(&mut self) {
        self.last_seen.iter_mut().for_each(|s| *s = None);
        self.last_occluder.iter_mut().for_each(|s| *s = None);
        self.total.iter_mut().for_each(|s| *s = None);
    }

    /// One frame.
    pub fn perceive(&mut self, detections: &[Detection]) -> Observation {
        self.visible(detections);
        let seen = std::mem::take(&mut self.seen);
        let mut pairs = vec![None; self.pairs.len()];
        // A pair's memory is set only in a frame that sees one of its landmarks, so the pairs
        // of landmarks seen now or last frame are the only ones with anything to do.
        let mut touched = std::mem::take(&mut self.touched);
        touched.clear();
        let recent = seen.iter().zip(&self.last_seen).enumerate();
        for (l, _) in recent.filter(|(_, (now, last))| now.is_some() || last.is_some()) {
            for &k in &self.pairs_of[l] {
                if !std::mem::replace(&mut self.listed[k], true) {
                    touched.push(k);
                }
            }
        }
        for &k in &touched {
            self.listed[k] = false;
            let (x, y) = self.pairs[k];
            match (seen[x], seen[y]) {
                (Some(a), Some(b)) => {
                    let obs = self.relate(x, &a, y, &b);
                    self.last_occluder[k] = match obs.occlusion {
                        Some(Occlusion::Occludes { front, .. }) => Some(front),
                        _ => None,
                    };
                    self.total[k] = None;
                    pairs[k] = Some(obs);
                }
                (Some(a), None) | (None, Some(a)) => {
                    let (visible, hidden) = if seen[x].is_some() {
                        (Member::First, y)
                    } else {
                        (Member::Second, x)
                    };
                    // Vanished behind the occluder it was partly hidden by, where it was.
                    let vanished_behind = self.last_occluder[k] == Some(visible)
                        && self.last_seen[hidden].is_some_and(|h| {
                            h.lo >= a.lo - 3.0 * self.tau && h.hi <= a.hi + 3.0 * self.tau
                        });
                    if vanished_behind || self.total[k] == Some(visible) {
                        self.total[k] = Some(visible);
                        let depth = match visible {
                            Member::First => Depth::Closer,
                            Member::Second => Depth::Further,
                        };
                        pairs[k] = Some(PairObservation {
                            occlusion: Some(Occlusion::Occludes {
                                front: visible,
                                rcc: Rcc8::Ntppi,
                            }),
                            side: None,
                            depth: Some(depth),
                        });
                    }
                    self.last_occluder[k] = None;
                }
                (None, None) => {
                    self.total[k] = None;
                    self.last_occluder[k] = None;
                }
            }
        }
        self.touched = touched;
        let landmarks_seen = seen.iter().filter(|s| s.is_some()).count();
        let seen_mask = seen
            .iter()
            .take(64)
            .enumerate()
            .filter(|(_, s)| s.is_some())
            .fold(0u64, |m, (i, _)| m | 1 << i);
        let views = seen
            .iter()
            .enumerate()
            .filter_map(|(i, s)| {
                s.map(|s| LandmarkView {
                    landmark: i,
                    bearing: s.bearing,
                    half_width: 0.5 * (s.hi - s.lo),
                    distance: s.distance,
                })
            })
            .collect();
        // This frame's view is the next one's memory; the old memory, the next scratch.
        self.seen = std::mem::replace(&mut self.last_seen, seen);
        Observation {
            pairs,
            landmarks_seen,
            seen_mask,
            views,
        }
    }

    /// Valid detections as angular intervals, one per landmark, into `self.seen`.
    fn visible(&mut self, detections: &[Detection]) {
        let k = self.intrinsics;
        let (w, h) = (k.width as f64, k.height as f64);
        self.seen.iter_mut().for_each(|s| *s = None);
        for d in detections {
            let found = self
                .by_id
                .binary_search_by(|&i| self.ids[i].as_str().cmp(&d.landmark));
            let Ok(i) = found.map(|at| self.by_id[at]) else {
                self.warnings.unknown_landmark += 1;
                continue;
            };
            let b = d.bbox;
            let finite = [b.u_min, b.u_max, b.v_min, b.v_max]
                .iter()
                .all(|v| v.is_finite());
            if !finite || b.u_max < b.u_min || b.v_max < b.v_min {
                self.warnings.invalid_box += 1;
                continue;
            }
            if b.u_max <= 0.0 || b.u_min >= w || b.v_max <= 0.0 || b.v_min >= h {
                self.warnings.outside_image += 1;
                continue;
            }
            let (u0, u1) = (b.u_min.max(0.0), b.u_max.min(w));
            let (lo, hi) = (k.column_angle(u1), k.column_angle(u0));
            let centre = d
                .center_optical
                .filter(|c| c.iter().all(|v| v.is_finite()) && c[2] > 0.0);
            let (bearing, distance) = match centre {
                Some([x, _, z]) => ((-x).atan2(z), Some((x * x + z * z).sqrt())),
                None => (0.5 * (lo + hi), None),
            };
            let seen = Seen {
                lo,
                hi,
                bearing,
                distance,
                centred: centre.is_some(),
                cut_left: u0 <= 1.0,
                cut_right: u1 >= w - 1.0,
            };
            let score = if d.score.is_finite() { d.score } else { 0.0 };
            if self.seen[i].is_some() {
                self.warnings.duplicate += 1;
                if score <= self.scores[i] {
                    continue;
                }
            }
            self.seen[i] = Some(seen);
            self.scores[i] = score;
        }
    }

    /// The relations of the pair (x, y), both visible.
    fn relate(&self, x: usize, a: &Seen, y: usize, b: &Seen) -> PairObservation {
        let tau = self.tau;
        let s = a.bearing - b.bearing;
        let side = if s > tau {
            Side::Left
        } else if s < -tau {
            Side::Right
        } else {
            Side::NonLeftRight
        };
        let depth = match (a.distance, b.distance) {
            (Some(da), Some(db)) => Some(if da < db - self.delta {
                Depth::Closer
            } else if da > db + self.delta {
                Depth::Further
            } else {
                Depth::NonCloserFurther
            }),
            _ => None,
        };
        let gap = a.lo.max(b.lo) - a.hi.min(b.hi);
        let occlusion = if gap > tau {
            Some(Occlusion::Disconnected)
        } else {
            self.touching_or_overlapping(x, a, y, b, gap)
        };
        PairObservation {
            occlusion,
            side: Some(side),
            depth,
        }
    }

    fn touching_or_overlapping(
        &self,
        x: usize,
        a: &Seen,
        y: usize,
        b: &Seen,
        gap: f64,
    ) -> Option<Occlusion> {
        let tau = self.tau;
        // Which side of each faces the other (true: the other is to the left, i.e. counter-clockwise).
        let x_faces_left = 0.5 * (b.lo + b.hi) > 0.5 * (a.lo + a.hi);
        let truncated_x = self.truncated(x, a, x_faces_left);
        let truncated_y = self.truncated(y, b, !x_faces_left);
        // The occluder: the nearer one; without depth, the one that is not truncated.
        let front = match (a.distance, b.distance) {
            (Some(da), Some(db)) if (da - db).abs() > self.delta => {
                if da < db {
                    Member::First
                } else {
                    Member::Second
                }
            }
            _ => match (truncated_x, truncated_y) {
                (false, true) => Member::First,
                (true, false) => Member::Second,
                _ if gap >= -tau => return Some(Occlusion::Touching),
                // Overlapping images with no depth cue: the wider one is in front.
                _ => {
                    if a.hi - a.lo >= b.hi - b.lo {
                        Member::First
                    } else {
                        Member::Second
                    }
                }
            },
        };
        let (f, bi, back, back_truncated, occluder_to_the_left) = match front {
            Member::First => (a, y, b, truncated_y, !x_faces_left),
            Member::Second => (b, x, a, truncated_x, x_faces_left),
        };
        // Touching images at different depths are almost always a small partial occlusion
        // (EC holds only in a thin band): call them touching only when the back one is
        // visibly whole on the occluder's side.
        if gap >= -tau && self.whole(bi, back, occluder_to_the_left) {
            return Some(Occlusion::Touching);
        }
        // Rebuild the hidden part of the back one on the occluder's side.
        let (mut lo, mut hi) = (back.lo, back.hi);
        let inside = f.lo >= lo - tau && f.hi <= hi + tau;
        if back_truncated
            && !inside
            && let Some((narrow, wide)) = self.expected_width(bi, back)
        {
            let half = 0.25 * (narrow + wide);
            if occluder_to_the_left {
                hi = hi.max(if back.centred {
                    back.bearing + half
                } else {
                    lo + 2.0 * half
                });
            } else {
                lo = lo.min(if back.centred {
                    back.bearing - half
                } else {
                    hi - 2.0 * half
                });
            }
        }
        let rcc = match rcc8_of_intervals(f.lo, f.hi, lo, hi, tau) {
            Rcc8::Dc | Rcc8::Ec => Rcc8::Po,
            r => r,
        };
        Some(Occlusion::Occludes { front, rcc })
    }

    /// True when the visible part is clearly smaller than the landmark looks at its distance
    /// on the side facing the other landmark (`towards_left`: the counter-clockwise side), and
    /// not merely cut by the image border there. With a centre estimate, the half-extent on
    /// that side is compared with the footprint's smallest half-width, a lower bound in every
    /// direction; without one, the whole width with the narrowest width.
    fn truncated(&self, i: usize, s: &Seen, towards_left: bool) -> bool {
        if (towards_left && s.cut_left) || (!towards_left && s.cut_right) {
            return false;
        }
        let Some((narrow, _)) = self.expected_width(i, s) else {
            return false;
        };
        let (seen, expected) = facing_extent(s, towards_left, narrow);
        seen < expected - self.tau
    }

    /// True when the visible part reaches as far as the landmark can extend on that side.
    fn whole(&self, i: usize, s: &Seen, towards_left: bool) -> bool {
        let Some((_, wide)) = self.expected_width(i, s) else {
            return true;
        };
        let (seen, expected) = facing_extent(s, towards_left, wide);
        seen >= expected - self.tau
    }

    /// The narrowest and widest angular width of landmark i at its measured distance.
    fn expected_width(&self, i: usize, s: &Seen) -> Option<(f64, f64)> {
        let d = s.distance?;
        let (wn, ww) = self.widths[i];
        let ang = |w: f64| 2.0 * (0.5 * w / d.max(0.5 * w + 1e-3)).atan();
        Some((ang(wn), ang(ww)))
    }
}

/// The visible extent to compare on the side facing the other landmark, and what a landmark
/// of angular width `width` would show there: the half-extent from the centre bearing when a
/// centre estimate exists, else the whole visible width.
fn facing_extent(s: &Seen, towards_left: bool, width: f64) -> (f64, f64) {
    if s.centred {
        (
            if towards_left {
                s.hi - s.bearing
            } else {
                s.bearing - s.lo
            },
            0.5 * width,
        )
    } else {
        (s.hi - s.lo, width)
    }
}

/// The narrowest and widest extent of a convex polygon over all directions (caliper widths).
fn caliper_widths(vertices: &[nalgebra::Point2<f64>]) -> (f64, f64) {
    let n = vertices.len();
    let mut narrow = f64::INFINITY;
    let mut wide: f64 = 0.0;
    for k in 0..n {
        let e = vertices[(k + 1) % n] - vertices[k];
        let len = e.norm();
        if len == 0.0 {
            continue;
        }
        // Width across this edge's normal, and along the edge's direction.
        let normal = nalgebra::Vector2::new(-e.y, e.x) / len;
        let along = e / len;
        let span = |dir: nalgebra::Vector2<f64>| {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for v in vertices {
                let t = v.coords.dot(&dir);
                lo = lo.min(t);
                hi = hi.max(t);
            }
            hi - lo
        };
        narrow = narrow.min(span(normal));
        wide = wide.max(span(along));
    }
    for a in vertices {
        for b in vertices {
            wide = wide.max((a - b).norm());
        }
    }
    (narrow, wide)
}
