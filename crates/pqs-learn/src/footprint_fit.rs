//! A landmark's footprint (extent and yaw) from its angular width seen from many bearings,
//! and its height from the top edge of its boxes.

use factrs::core::{Graph, LevenMarquardt, PriorResidual, Values, VectorVar3};
use factrs::linalg::{Const, ForwardProp, Numeric, VectorX};
use factrs::residuals::Residual1;
use factrs::robust::Cauchy;
use factrs::traits::Optimizer;
use factrs::{assign_symbols, fac};

use crate::input::{Pose2, Sensor};
use crate::occlusion::Hidden;
use crate::visual_hull::{self, HullOptions};

assign_symbols!(S: VectorVar3);

/// One detection placed in the map frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct View {
    /// `world_from_camera` on the floor (x along the optical axis).
    pub camera: Pose2,
    /// Pixel box: left, top, right, bottom, px.
    pub bbox: [f64; 4],
    /// The centre estimate in the optical frame, m.
    pub center_optical: [f64; 3],
    /// Parts of the box a nearer detection may hide.
    pub hidden: Hidden,
}

impl View {
    /// The bearings (rad, positive left) of the box's left and right edges, each `None` when
    /// the image border or a nearer detection may cut it.
    pub(crate) fn edges(&self, sensor: &Sensor) -> (Option<f64>, Option<f64>) {
        let (left, right) = edge_bearings(self.bbox, sensor);
        (
            left.filter(|_| !self.hidden.left),
            right.filter(|_| !self.hidden.right),
        )
    }

    /// The direction (rad, map frame) of the ray from the camera to `center` (m, map frame).
    fn direction_to(&self, center: [f64; 2]) -> f64 {
        let local = self.camera.inverse().apply(center);
        self.camera.yaw + local[1].atan2(local[0])
    }
}

/// A fitted footprint and height.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Fit {
    pub size: [f64; 2],
    pub yaw: f64,
    /// The visual hull (map frame, m, counter-clockwise) when the box does not fit it.
    pub polygon: Option<Vec<[f64; 2]>>,
    pub height: f64,
    /// Views showing both edges of the box (see [`View::edges`]).
    pub whole_views: usize,
    /// The arc of directions those views span, rad.
    pub whole_arc: f64,
    /// Another start of the search (refined, when partly hidden views refine it) reaches a
    /// box with an error within [`AMBIGUOUS_ERROR`] of the fitted one's and a corner
    /// [`ANOTHER_BOX_M`] or more from it.
    pub fits_two_ways: bool,
}

/// Boxes whose corners are all this close (m) are the same fit.
const ANOTHER_BOX_M: f64 = 0.05;
/// Another box explains the views about as well when its error (factrs': the sum of the
/// robust losses, half the squared whitened residual where a residual is an inlier) is within
/// this of the fitted one's: a likelihood ratio under about e³ ≈ 20 where the residuals are
/// inliers (less where outliers weigh). On the 24 60-s logs of seeds 1–12 the gaps between the
/// refined fits were 0.2–4.5 for seven landmarks seen from arcs of 9–73° (the two largest size
/// errors, 15 %, among them) and 9.6 or more for the rest.
const AMBIGUOUS_ERROR: f64 = 3.0;

/// The smallest arc holding every direction of `angles` (rad): 2π less the largest gap
/// between neighbours; 0 for fewer than two.
fn arc_spanned(mut angles: Vec<f64>) -> f64 {
    if angles.len() < 2 {
        return 0.0;
    }
    let tau = std::f64::consts::TAU;
    for a in &mut angles {
        *a = a.rem_euclid(tau);
    }
    angles.sort_by(f64::total_cmp);
    let wrap = angles[0] + tau - angles[angles.len() - 1];
    let gap = angles.windows(2).map(|w| w[1] - w[0]).fold(wrap, f64::max);
    tau - gap
}

/// Views used per landmark at most (evenly spread over the log): enough bearings, bounded cost.
const MAX_VIEWS: usize = 200;
/// A box edge this close to the image border may be cut by it, px: about four σ of a
/// detector's edge noise (a Kinect-like 1.5 px), as a cut edge jitters off the border too.
const BORDER_PX: f64 = 6.0;
/// σ of a box edge's bearing against the other edge of the same box, rad: pixel noise
/// (about 1.5 px of a 640-px Kinect image) and the pose's position error.
const EDGE_SIGMA: f64 = 0.004;
/// σ of the camera's heading at a view after the joint solve, rad. It turns both edges of a box
/// together, so it weighs on where the box sits in the image, not on how wide it looks.
const HEADING_SIGMA: f64 = 0.01;
/// σ of a box's bottom row, px.
const BOTTOM_SIGMA_PX: f64 = 1.5;
/// σ of the camera's position at a view after the joint solve, m (it moves the bottom row).
const POSITION_SIGMA: f64 = 0.02;
/// The bottom row is used from this depth on, m: nearer, it is cut by the image or changes
/// too fast with the pose's error.
const BOTTOM_MIN_DEPTH: f64 = 1.0;
/// Smallest and largest side a fit may return, m.
const MIN_SIDE: f64 = 0.05;
pub(crate) const MAX_SIDE: f64 = 10.0;
/// The hull is written instead of the box when it is not box-like (it fills less than this
/// share of its smallest enclosing rectangle) and the box explains the tangents worse (its
/// robust cost over the hull's is above [`BOX_COST_RATIO`]). Measured on simulated 60 and
/// 300 s logs of `three_boxes` and `room_6` (seeds 1–12), two 300-s logs of `warehouse_24` and
/// the logs of `scripts/learn_polygons.sh`: the 113 boxes seen from all round 0.71–0.99 and
/// 0.40–1.00; the 14 hexagons, triangles, octagons and pentagons 0.55–0.82 and 1.08–1.63. The
/// share alone would write three of those boxes (`room_6`, 300 s) as polygons, and an earlier
/// build's boxes reached a ratio of 1.04.
const BOX_RECTANGULARITY: f64 = 0.825;
/// See [`BOX_RECTANGULARITY`].
const BOX_COST_RATIO: f64 = 1.045;

/// The corners of the box `(width, depth, yaw)` about a landmark centre at `center` in the
/// camera's floor frame (x forward, y left, m), the camera heading `camera_yaw` (rad, map
/// frame), in that frame.
fn corners_seen<T: Numeric>(v: &VectorVar3<T>, center: [f64; 2], camera_yaw: f64) -> [[T; 2]; 4] {
    let (w, d, yaw) = (v.0[0], v.0[1], v.0[2]);
    // Box axes in the camera frame.
    let rel = yaw - T::from(camera_yaw);
    let (s, c) = (rel.sin(), rel.cos());
    let half = T::from(0.5);
    let (cx, cy) = (T::from(center[0]), T::from(center[1]));
    [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)].map(|(sx, sy)| {
        let (a, b) = (half * w * T::from(sx), half * d * T::from(sy));
        [cx + c * a - s * b, cy + s * a + c * b]
    })
}

/// The bearings of a box's left and right edges seen from a camera, rad (positive left).
#[derive(Clone, Debug)]
struct EdgeBearings {
    /// The landmark centre in the camera's floor frame (x forward, y left), m.
    center: [f64; 2],
    /// The camera's heading in the map frame, rad.
    camera_yaw: f64,
    /// Observed left and right bearings, rad, and whether each edge is usable (not cut by the
    /// image border).
    left: Option<f64>,
    right: Option<f64>,
}

#[factrs::mark]
impl Residual1 for EdgeBearings {
    type Differ = ForwardProp<<Self as Residual1>::DimIn>;
    type V1 = VectorVar3;
    type DimIn = Const<3>;
    type DimOut = Const<2>;

    /// Predicted minus observed edge bearings of the box `(width, depth, yaw)` about the
    /// landmark's centre, in σ: with both edges, their difference and their sum; with one, that
    /// edge; an edge not seen (see [`View::edges`]) contributes 0.
    fn residual1<T: Numeric>(&self, v: VectorVar3<T>) -> VectorX<T> {
        let mut hi = T::from(-10.0);
        let mut lo = T::from(10.0);
        for [x, y] in corners_seen(&v, self.center, self.camera_yaw) {
            let angle = y.atan2(x);
            hi = hi.max(angle);
            lo = lo.min(angle);
        }
        // Whitened: a heading error turns both edges together, pixel noise moves each alone,
        // so the width (their difference) is far better known than their mean.
        match (self.left, self.right) {
            (Some(l), Some(r)) => {
                let (el, er) = (hi - T::from(l), lo - T::from(r));
                let sum_sigma = (EDGE_SIGMA.powi(2) + 2.0 * HEADING_SIGMA.powi(2)).sqrt();
                VectorX::from_vec(vec![
                    (el - er) * T::from(1.0 / (std::f64::consts::SQRT_2 * EDGE_SIGMA)),
                    (el + er) * T::from(1.0 / (std::f64::consts::SQRT_2 * sum_sigma)),
                ])
            }
            (l, r) => {
                let one = EDGE_SIGMA.hypot(HEADING_SIGMA);
                let e = match (l, r) {
                    (Some(l), _) => hi - T::from(l),
                    (_, Some(r)) => lo - T::from(r),
                    _ => T::from(0.0),
                };
                VectorX::from_vec(vec![e * T::from(1.0 / one), T::from(0.0)])
            }
        }
    }
}

/// A box's bottom row: on the floor, it is where the footprint comes nearest the camera
/// along the optical axis, so with the centre known it measures the box's extent towards the
/// camera, which the edges of views from one side leave open.
#[derive(Clone, Debug)]
struct BottomRow {
    /// The landmark centre in the camera's floor frame (x forward, y left), m.
    center: [f64; 2],
    /// The camera's heading in the map frame, rad.
    camera_yaw: f64,
    /// Observed bottom row, px (rows grow down).
    row: f64,
    /// `fy · mount height`, px·m: the row is `cy + this / depth`.
    fy_mount: f64,
    /// Principal point row, px.
    cy: f64,
    /// σ of the row, px.
    sigma: f64,
    /// The bearing spans `[right, left]` (rad, positive left) where the bottom row is seen,
    /// when the image border or a nearer box cuts it; `None` when the whole box is seen.
    visible: Option<Vec<[f64; 2]>>,
}

/// The smallest forward distance (x) of the box `corners` (as [`corners_seen`] gives them)
/// within the bearing spans, or `None` when no part of it lies in any: the floor row
/// nearest the camera that those columns show.
fn nearest_in_spans<T: Numeric>(corners: &[[T; 2]; 4], spans: &[[f64; 2]]) -> Option<T> {
    // In order round the box (clipping a convex polygon needs no orientation).
    let polygon = [corners[0], corners[1], corners[3], corners[2]];
    let mut nearest: Option<T> = None;
    for &[right, left] in spans {
        // Keep what is left of the ray at `right` and right of the ray at `left`.
        let (sr, cr) = right.sin_cos();
        let (sl, cl) = left.sin_cos();
        let clipped = visual_hull::clip_where(&polygon, |p: &[T; 2]| {
            p[1] * T::from(cr) - p[0] * T::from(sr)
        });
        let clipped = visual_hull::clip_where(&clipped, |p: &[T; 2]| {
            p[0] * T::from(sl) - p[1] * T::from(cl)
        });
        for p in clipped {
            nearest = Some(nearest.map_or(p[0], |n| n.min(p[0])));
        }
    }
    nearest
}

#[factrs::mark]
impl Residual1 for BottomRow {
    type Differ = ForwardProp<<Self as Residual1>::DimIn>;
    type V1 = VectorVar3;
    type DimIn = Const<3>;
    type DimOut = Const<1>;

    /// Predicted minus observed bottom row of the box `(width, depth, yaw)`, in σ.
    fn residual1<T: Numeric>(&self, v: VectorVar3<T>) -> VectorX<T> {
        let corners = corners_seen(&v, self.center, self.camera_yaw);
        let nearest = || {
            corners
                .iter()
                .fold(T::from(f64::INFINITY), |near, &[x, _]| near.min(x))
        };
        // A box that leaves the columns where its bottom was seen is wrong, not free of the
        // row: it is held to its nearest corner then.
        let near = match &self.visible {
            None => nearest(),
            Some(spans) => nearest_in_spans(&corners, spans).unwrap_or_else(nearest),
        };
        let near = near.max(T::from(0.1));
        let row = T::from(self.cy) + T::from(self.fy_mount) / near;
        VectorX::from_vec(vec![(row - T::from(self.row)) / T::from(self.sigma)])
    }
}

/// The bearings (rad, positive left) of a pixel box's left and right edges, each `None` when
/// the image border may cut it.
pub(crate) fn edge_bearings(bbox: [f64; 4], sensor: &Sensor) -> (Option<f64>, Option<f64>) {
    let k = sensor.intrinsics;
    let [u0, _, u1, _] = bbox;
    (
        (u0 > BORDER_PX).then(|| k.column_angle(u0)),
        (u1 < f64::from(k.width) - BORDER_PX).then(|| k.column_angle(u1)),
    )
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// The prior's noise on (width, depth, yaw): σ 0.2 m, 0.2 m, 10 rad.
fn prior_noise() -> factrs::noise::GaussianNoise<3> {
    factrs::noise::GaussianNoise::<3>::from_diag_sigmas(0.2, 0.2, 10.0)
}

/// The box whose support (half-width across each view's ray) best fits the observed
/// half-widths `(ray direction, distance, half-width)`: for a yaw ψ on a 2° grid, half-sides
/// (a, b) by least squares on h = a·|sin(ψ − φ)| + b·|cos(ψ − φ)|, reweighted by a Cauchy loss
/// (occluded views look narrower) and pulled weakly towards a square (a direction no view
/// constrains stays as wide as the other). Returns (width, depth, yaw).
fn support_fit(views: &[(f64, f64, f64)]) -> Option<[f64; 3]> {
    if views.len() < 3 {
        return None;
    }
    const SCALE: f64 = 0.03;
    let mut best: Option<(f64, [f64; 3])> = None;
    for step in 0..45 {
        let psi = f64::from(step) * 2f64.to_radians();
        let rows: Vec<(f64, f64, f64)> = views
            .iter()
            .map(|&(phi, _, h)| ((psi - phi).sin().abs(), (psi - phi).cos().abs(), h))
            .collect();
        let mut weights = vec![1.0; rows.len()];
        let (mut a, mut b) = (0.25, 0.25);
        for _ in 0..4 {
            let total: f64 = weights.iter().sum();
            let lambda = 0.002 * total;
            let (mut saa, mut sab, mut sbb, mut sah, mut sbh) = (lambda, -lambda, lambda, 0.0, 0.0);
            for ((x, y, h), w) in rows.iter().zip(&weights) {
                saa += w * x * x;
                sab += w * x * y;
                sbb += w * y * y;
                sah += w * x * h;
                sbh += w * y * h;
            }
            let det = saa * sbb - sab * sab;
            if det.abs() < 1e-12 {
                break;
            }
            a = ((sbb * sah - sab * sbh) / det).clamp(0.5 * MIN_SIDE, 0.5 * MAX_SIDE);
            b = ((saa * sbh - sab * sah) / det).clamp(0.5 * MIN_SIDE, 0.5 * MAX_SIDE);
            for ((x, y, h), w) in rows.iter().zip(weights.iter_mut()) {
                let r = (a * x + b * y - h) / SCALE;
                *w = 1.0 / (1.0 + r * r);
            }
        }
        let cost: f64 = rows
            .iter()
            .map(|(x, y, h)| {
                let r = (a * x + b * y - h) / SCALE;
                (1.0 + r * r).ln()
            })
            .sum();
        if best.is_none_or(|(c, _)| cost < c) {
            best = Some((cost, [2.0 * a, 2.0 * b, psi]));
        }
    }
    best.map(|(_, x)| x)
}

/// Fits the footprint about the fixed `center` (m, map frame) to `views` (a box, or with
/// `polygons` the visual hull where no box fits), then the height.
pub(crate) fn fit(center: [f64; 2], views: &[View], sensor: &Sensor, polygons: bool) -> Fit {
    let step = views.len().div_ceil(MAX_VIEWS).max(1);
    let chosen: Vec<&View> = views.iter().step_by(step).collect();
    let mut residuals = Vec::with_capacity(chosen.len());
    let mut half_widths = Vec::with_capacity(chosen.len());
    let mut bottoms = Vec::with_capacity(chosen.len());
    for v in &chosen {
        let local = v.camera.inverse().apply(center);
        if local[0] <= 0.1 {
            continue;
        }
        let (left, right) = v.edges(sensor);
        if let (Some(l), Some(r)) = (left, right) {
            let dist = local[0].hypot(local[1]);
            half_widths.push((v.direction_to(center), dist, dist * (0.5 * (l - r)).sin()));
        }
        if left.is_none() && right.is_none() {
            continue;
        }
        let k = sensor.intrinsics;
        // Where a nearer box or the image border cuts the landmark, its bottom row is still
        // its nearest floor point within the columns that show it: a landmark seen behind
        // another (a sofa behind a table) keeps this measure of its depth.
        let whole = left.is_some() && right.is_some() && !v.hidden.bottom();
        let visible = (!whole).then(|| {
            v.hidden
                .bottom_visible(v.bbox[0], v.bbox[2])
                .iter()
                .map(|&[c0, c1]| [k.column_angle(c1), k.column_angle(c0)])
                .collect::<Vec<[f64; 2]>>()
        });
        let visible = visible.filter(|s| !s.is_empty());
        if (whole || visible.is_some())
            && local[0] >= BOTTOM_MIN_DEPTH
            && v.bbox[3] < f64::from(k.height) - BORDER_PX
        {
            let fy_mount = k.fy * sensor.mount_height;
            bottoms.push(BottomRow {
                center: local,
                camera_yaw: v.camera.yaw,
                row: v.bbox[3],
                fy_mount,
                cy: k.cy,
                sigma: BOTTOM_SIGMA_PX.hypot(fy_mount / local[0].powi(2) * POSITION_SIGMA),
                visible,
            });
        }
        residuals.push(EdgeBearings {
            center: local,
            camera_yaw: v.camera.yaw,
            left,
            right,
        });
    }
    let side0 = median(half_widths.iter().map(|h| h.2).collect())
        .map_or(0.5, |h| (2.0 * h).clamp(0.2, 3.0));
    let start = support_fit(&half_widths).unwrap_or([side0, side0, 0.0]);
    // Levenberg–Marquardt on the exact edge bearings and bottom rows from `x0`, with or
    // without the bottom rows of views the image border or a nearer box cuts: (error,
    // solution).
    let solve = |x0: [f64; 3], with_partial: bool| -> Option<(f64, [f64; 3])> {
        let mut graph = Graph::new();
        for r in &residuals {
            graph.add_factor(fac![r.clone(), S(0), 1.0 as std, Cauchy::new(2.0)]);
        }
        // Occluded bottoms look too high (too far): the robust loss lets them go.
        for b in bottoms
            .iter()
            .filter(|b| with_partial || b.visible.is_none())
        {
            graph.add_factor(fac![b.clone(), S(0), 1.0 as std, Cauchy::new(2.0)]);
        }
        // A prior on the sides from the support fit keeps the system positive definite when
        // the views leave a direction unconstrained (all from one side), and the sides from
        // collapsing: σ 0.2 m on the sides; none to speak of on the yaw (10 rad). The same
        // prior from every start, so that their errors compare.
        graph.add_factor(fac![
            PriorResidual::new(VectorVar3::new(start[0], start[1], start[2])),
            S(0),
            crate::footprint_fit::prior_noise()
        ]);
        let mut values = Values::new();
        values.insert(S(0), VectorVar3::new(x0[0], x0[1], x0[2]));
        let mut opt = LevenMarquardt::new(crate::slam::iterations(40), graph);
        let solved = match opt.optimize(values) {
            Ok(v) => v,
            Err(factrs::optimizers::OptError::MaxIterations(v)) => v,
            Err(_) => return None,
        };
        let error = opt.error(&solved);
        let s = solved.get(S(0))?;
        let x = [s.0[0], s.0[1], s.0[2]];
        x.iter().all(|v| v.is_finite()).then_some((error, x))
    };
    // From four yaws a quarter of a right angle apart (the support fit cannot tell a box from
    // its mirror image about the ray), keeping the lowest error (the first of equals).
    let turns = if residuals.is_empty() { 0 } else { 4 };
    let searched: Vec<(f64, [f64; 3])> = (0..turns)
        .filter_map(|turn| {
            let yaw0 = start[2] + f64::from(turn) * std::f64::consts::FRAC_PI_8;
            solve([start[0], start[1], yaw0], false)
        })
        .collect();
    let mut best = searched.iter().copied().min_by(|a, b| a.0.total_cmp(&b.0));
    // The bottom rows of partly hidden views refine the search's fits, and the lowest refined
    // error wins. In the search itself they do worse: the nearest point within a few columns
    // jumps from corner to corner as the box turns. On 60-s logs of `three_boxes` (seed 4) and
    // `room_6` (seed 3) the largest size error was 24 % and 27 % that way, 13 % and 4 % as a
    // refinement of the best start alone. Refining every start too (measured once the centres
    // came from keyframes weighed by their detections) keeps those and mends a sofa of
    // `room_6` (60 s, seed 10) that the best start alone fitted 32° off: 65.7 % signature
    // agreement → 83.2 % on that log, the other 23 logs of seeds 1–12 within 0.4 point.
    let candidates: Vec<(f64, [f64; 3])> = if bottoms.iter().any(|b| b.visible.is_some()) {
        searched
            .iter()
            .filter_map(|&(_, x)| solve(x, true))
            .collect()
    } else {
        searched.clone()
    };
    // Errors of one objective only: with every refinement failed, the search's fit, unflagged.
    let mut fits_two_ways = false;
    if let Some(&won) = candidates.iter().min_by(|a, b| a.0.total_cmp(&b.0)) {
        let corners = box_corners(center, [won.1[0], won.1[1]], won.1[2]);
        fits_two_ways = candidates.iter().any(|&(e, y)| {
            e < won.0 + AMBIGUOUS_ERROR
                && farthest_corner(&corners, &box_corners(center, [y[0], y[1]], y[2]))
                    >= ANOTHER_BOX_M
        });
        best = Some(won);
    }
    let [w, d, yaw] = best.map_or(start, |(_, x)| x);
    let (mut w, mut d) = (
        w.abs().clamp(MIN_SIDE, MAX_SIDE),
        d.abs().clamp(MIN_SIDE, MAX_SIDE),
    );
    // One yaw per box: [−π/2, π/2) (a box turned by π is the same box).
    let mut yaw = yaw.rem_euclid(std::f64::consts::PI);
    if yaw >= std::f64::consts::FRAC_PI_2 {
        yaw -= std::f64::consts::PI;
    }
    if !yaw.is_finite() {
        (w, d, yaw) = (side0, side0, 0.0);
    }
    let corners = box_corners(center, [w, d], yaw);
    let polygon = if polygons {
        polygon_where_no_box_fits(center, yaw, &corners, views, sensor)
    } else {
        None
    };
    let height = fit_height(polygon.as_deref().unwrap_or(&corners), &chosen, sensor);
    let whole: Vec<f64> = views
        .iter()
        .filter(|v| matches!(v.edges(sensor), (Some(_), Some(_))))
        .map(|v| v.direction_to(center))
        .collect();
    Fit {
        whole_views: whole.len(),
        whole_arc: arc_spanned(whole),
        fits_two_ways,
        size: [w, d],
        yaw,
        polygon,
        height,
    }
}

/// The visual hull of a landmark's `views` about `center` (m, map frame) when the box fit
/// (`corners`, its yaw `yaw`) is not its shape; see [`BOX_RECTANGULARITY`].
fn polygon_where_no_box_fits(
    center: [f64; 2],
    yaw: f64,
    corners: &[[f64; 2]],
    views: &[View],
    sensor: &Sensor,
) -> Option<Vec<[f64; 2]>> {
    let tangents = visual_hull::tangents(center, views, sensor);
    let options = HullOptions::default();
    let hull = visual_hull::visual_hull(center, yaw, &tangents, &options)?;
    let cost = |p: &[[f64; 2]]| visual_hull::cost(p, &tangents, options.loss_scale_m);
    // On exact views both costs are near 0 and their ratio is noise: the hull's gets a floor
    // of 5 mm per tangent.
    let floor = tangents.len() as f64 * (1.0 + (0.005 / options.loss_scale_m).powi(2)).ln();
    (visual_hull::rectangularity(&hull) < BOX_RECTANGULARITY
        && cost(corners) > BOX_COST_RATIO * (cost(&hull) + floor))
        .then_some(hull)
}

/// The largest distance (m) from a corner of `a` to the nearest corner of `b`, both ways: 0
/// for the same box, whichever way round its sides are named.
fn farthest_corner(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let one_way = |a: &[[f64; 2]], b: &[[f64; 2]]| {
        a.iter()
            .map(|p| {
                b.iter()
                    .map(|q| (p[0] - q[0]).hypot(p[1] - q[1]))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
    };
    one_way(a, b).max(one_way(b, a))
}

/// The corners of a box (map frame, m), counter-clockwise.
fn box_corners(center: [f64; 2], size: [f64; 2], yaw: f64) -> Vec<[f64; 2]> {
    let footprint = Pose2 {
        x: center[0],
        y: center[1],
        yaw,
    };
    [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
        .iter()
        .map(|(sx, sy)| footprint.apply([0.5 * size[0] * sx, 0.5 * size[1] * sy]))
        .collect()
}

/// The height from the top edge of each box: the ray through it meets the landmark's top at
/// the footprint's nearest vertex (of `corners`, map frame) when the landmark rises above the
/// camera, its farthest when it is seen from above. Median over views whose top is inside the
/// image; the centre estimate's height (half the box) when none is.
fn fit_height(corners: &[[f64; 2]], views: &[&View], sensor: &Sensor) -> f64 {
    let k = sensor.intrinsics;
    let mut from_top = Vec::new();
    let mut from_center = Vec::new();
    for v in views {
        from_center.push(2.0 * (sensor.mount_height - v.center_optical[1]));
        let v_min = v.bbox[1];
        if v_min <= BORDER_PX {
            continue;
        }
        let to_camera = v.camera.inverse();
        let depths: Vec<f64> = corners
            .iter()
            .map(|c| to_camera.apply(*c)[0])
            .filter(|z| *z > 0.1)
            .collect();
        if depths.len() < corners.len() {
            continue;
        }
        let t = (k.cy - v_min) / k.fy;
        let z = if t > 0.0 {
            depths.iter().copied().fold(f64::INFINITY, f64::min)
        } else {
            depths.iter().copied().fold(0.0, f64::max)
        };
        from_top.push(sensor.mount_height + t * z);
    }
    median(from_top)
        .or(median(from_center))
        .unwrap_or(0.5)
        .clamp(0.05, 10.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Views of a box's support from `directions` rays at 3 m; `narrow` of them (occluded)
    /// show 40 % of the width.
    fn views(size: [f64; 2], yaw: f64, directions: usize, narrow: usize) -> Vec<(f64, f64, f64)> {
        (0..directions)
            .map(|k| {
                let phi = std::f64::consts::TAU * k as f64 / directions as f64;
                let h = 0.5 * size[0] * (yaw - phi).sin().abs()
                    + 0.5 * size[1] * (yaw - phi).cos().abs();
                let seen = if k < narrow { 0.4 * h } else { h };
                (phi, 3.0, seen)
            })
            .collect()
    }

    #[test]
    fn support_fit_finds_a_box_seen_from_all_round_despite_occluded_views() {
        let [w, d, yaw] = support_fit(&views([1.0, 0.4], 0.5, 72, 10)).expect("fits");
        // The same box either way round.
        let (w, d, yaw) = if w >= d {
            (w, d, yaw)
        } else {
            (d, w, yaw + std::f64::consts::FRAC_PI_2)
        };
        assert!((w - 1.0).abs() < 0.03 && (d - 0.4).abs() < 0.03, "{w} {d}");
        let turned = (yaw - 0.5).rem_euclid(std::f64::consts::PI);
        assert!(turned.min(std::f64::consts::PI - turned) < 0.04, "{yaw}");
    }

    #[test]
    fn a_box_named_the_other_way_round_is_the_same_fit_and_a_turned_one_is_not() {
        let c = [2.0, -1.0];
        let a = box_corners(c, [1.6, 0.6], 0.3);
        let same = box_corners(c, [0.6, 1.6], 0.3 + std::f64::consts::FRAC_PI_2);
        let flipped = box_corners(c, [1.6, 0.6], 0.3 + std::f64::consts::PI);
        assert!(farthest_corner(&a, &same) < 1e-9);
        assert!(farthest_corner(&a, &flipped) < 1e-9);
        let turned = box_corners(c, [1.6, 0.6], 0.3 + 32f64.to_radians());
        assert!(farthest_corner(&a, &turned) > ANOTHER_BOX_M);
        assert!(farthest_corner(&a, &box_corners(c, [1.6, 0.62], 0.3)) < ANOTHER_BOX_M);
    }

    #[test]
    fn support_fit_needs_three_views() {
        assert_eq!(support_fit(&views([1.0, 0.4], 0.5, 2, 0)), None);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

        /// The clipped nearest point against points sampled over the box: none of those in
        /// the spans is nearer, and one of those within a grid step of the spans is as near.
        #[test]
        fn the_nearest_point_in_the_spans_is_that_of_the_box_points_they_show(
            x in 2.5f64..6.0,
            y in -2.0f64..2.0,
            w in 0.1f64..2.0,
            d in 0.1f64..2.0,
            yaw in -3.2f64..3.2,
            a in -0.5f64..0.5,
            width in 0.02f64..0.5,
        ) {
            let corners = corners_seen(&VectorVar3::new(w, d, yaw), [x, y], 0.0);
            let exact = nearest_in_spans(&corners, &[[a, a + width]]);
            let (s, c) = yaw.sin_cos();
            let steps = 200;
            let step = w.hypot(d) / steps as f64;
            // Every point of the box is over 1 m away: a grid step subtends under `step` rad.
            let margin = 1.5 * step;
            let (mut inside, mut near_inside): (Option<f64>, Option<f64>) = (None, None);
            for i in 0..=steps {
                for j in 0..=steps {
                    let (u, v) = (i as f64 / steps as f64 - 0.5, j as f64 / steps as f64 - 0.5);
                    let (px, py) = (x + c * u * w - s * v * d, y + s * u * w + c * v * d);
                    let bearing = py.atan2(px);
                    if bearing >= a && bearing <= a + width {
                        inside = Some(inside.map_or(px, |n| n.min(px)));
                    }
                    if bearing >= a - margin && bearing <= a + width + margin {
                        near_inside = Some(near_inside.map_or(px, |n| n.min(px)));
                    }
                }
            }
            if let (Some(e), Some(p)) = (exact, inside) {
                proptest::prop_assert!(e <= p + 1e-9, "{e} {p}");
            }
            match (exact, near_inside) {
                (Some(e), Some(p)) => proptest::prop_assert!(p <= e + step + 1e-9, "{e} {p}"),
                (Some(e), None) => proptest::prop_assert!(false, "{e} and no sample"),
                (None, _) => proptest::prop_assert!(inside.is_none(), "{inside:?}"),
            }
        }
    }
}
