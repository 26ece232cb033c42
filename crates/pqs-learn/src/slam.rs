//! Landmark SLAM on the floor plane: keyframe poses (SE(2)) and landmark centres (R²) from
//! odometry and depth detections, solved as one factor graph with robust losses.

use std::collections::BTreeMap;

use factrs::core::{
    BetweenResidual, Graph, LevenMarquardt, PriorResidual, SE2, Values, VectorVar2,
};
use factrs::linalg::{Const, ForwardProp, Numeric, VectorX};
use factrs::optimizers::LevenParams;
use factrs::residuals::Residual2;
use factrs::robust::Cauchy;
use factrs::traits::Optimizer;
use factrs::{assign_symbols, fac};

use crate::error::LearnError;
use crate::footprint_fit::{self, View};
use crate::input::{Pose2, Recording, Sensor, Sighting, wrap};
use crate::occlusion::{Hidden, hidden_parts};

assign_symbols!(X: SE2; L: VectorVar2);

/// Parameters of the learner; `Default` suits a Kinect-like RGB-D camera on a slow robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearnOptions {
    /// A new keyframe after this much travel since the last, m.
    pub keyframe_distance: f64,
    /// … or this much turn, rad.
    pub keyframe_turn: f64,
    /// A landmark seen from fewer keyframes than this is left out (too few views to place).
    pub min_keyframes: usize,
    /// σ of the odometry's distance, relative (per metre travelled).
    pub odometry_distance_sigma: f64,
    /// σ of the odometry's heading drift, rad per √m travelled.
    pub odometry_turn_sigma: f64,
    /// σ of one detection's centre: this (m) plus `depth_sigma_quadratic` · depth²; a
    /// keyframe's mean of n detections counts with σ/√n, as if their errors were independent
    /// (these defaults are several times a Kinect's 0.0028 m⁻¹ · depth², which leaves room for
    /// the errors a keyframe's detections share).
    pub center_sigma: f64,
    /// Depth noise growing with the square of the depth (Kinect v1: about 0.003 m⁻¹).
    pub depth_sigma_quadratic: f64,
    /// Detections deeper than this are not used, m (depth noise grows as its square).
    pub max_depth: f64,
    /// Scale of the Cauchy loss on detections, in σ of a keyframe's mean (people and wrong
    /// detections).
    pub robust_scale: f64,
    /// A landmark whose placed views disagree by more than this at the median moved (a person
    /// the detector named): left out, m.
    pub max_static_spread: f64,
    /// Iterations of Levenberg–Marquardt at most.
    pub max_iterations: usize,
    /// A landmark seen from all round that no box fits is written as its visual hull (a convex
    /// polygon); `false` writes boxes only.
    pub polygons: bool,
}

impl Default for LearnOptions {
    fn default() -> Self {
        LearnOptions {
            keyframe_distance: 0.3,
            keyframe_turn: 0.2,
            min_keyframes: 5,
            odometry_distance_sigma: 0.05,
            odometry_turn_sigma: 0.03,
            center_sigma: 0.05,
            depth_sigma_quadratic: 0.01,
            max_depth: 8.0,
            robust_scale: 2.0,
            max_static_spread: 0.5,
            max_iterations: 60,
            polygons: true,
        }
    }
}

/// One landmark of the learned map, in the map frame (the odometry frame).
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedLandmark {
    /// The detector's class id.
    pub id: String,
    /// Footprint centre, m.
    pub center: [f64; 2],
    /// Footprint size (along `yaw`, across), m.
    pub size: [f64; 2],
    /// Footprint yaw, rad, in [−π/2, π/2).
    pub yaw: f64,
    /// The footprint as a convex polygon (map frame, m, counter-clockwise) when no box fits
    /// it (its visual hull); `size` and `yaw` are then the best box, for reference.
    pub polygon: Option<Vec<[f64; 2]>>,
    /// Height, m.
    pub height: f64,
    /// Median colour of its boxes, when the log has colour images.
    pub color: Option<[u8; 3]>,
    /// Keyframes that saw it.
    pub keyframes: usize,
    /// Detections of it used.
    pub sightings: usize,
    /// Detections showing both edges of its box, clear of the image border and of nearer
    /// landmarks: only these measure its width, and views from one side of few of them leave
    /// its footprint's extent to the prior (see [`FEW_WHOLE_VIEWS`]).
    pub whole_views: usize,
    /// The arc of directions (rad) from which those detections saw it.
    pub whole_arc: f64,
    /// Its footprint fits another way too: refined from another start, a box 5 cm or more
    /// away at some corner explains its views about as well, so its yaw or extent may be off.
    pub fits_two_ways: bool,
}

/// A landmark seen whole in fewer detections than this, or from an arc of directions narrower
/// than [`NARROW_WHOLE_ARC`], has a footprint its views barely constrain. On simulated 60-s
/// logs (`three_boxes` and `room_6`, seeds 1–12), 15 of the 106 landmarks learned were below
/// one of the two, 2 of the 5 with size errors of 9 % or more among them; on 300-s logs none
/// of 108.
pub const FEW_WHOLE_VIEWS: usize = 20;
/// See [`FEW_WHOLE_VIEWS`], rad (20°).
pub const NARROW_WHOLE_ARC: f64 = 20.0 * std::f64::consts::PI / 180.0;

impl LearnedLandmark {
    /// True when its views leave its footprint's extent open (see [`FEW_WHOLE_VIEWS`]).
    pub fn extent_uncertain(&self) -> bool {
        self.whole_views < FEW_WHOLE_VIEWS || self.whole_arc < NARROW_WHOLE_ARC
    }
}

/// A frame this close in time (ns) is a neighbour whose detections may name an occluder the
/// detector missed (see [`crate::occlusion::hidden_parts`]): about three frames at 30 Hz.
const NEIGHBOUR_FRAME_NS: u64 = 100_000_000;

/// Why a landmark seen in the log is not in the learned map.
#[derive(Debug, Clone, PartialEq)]
pub enum LeftOut {
    /// Seen from too few keyframes to place.
    TooFewViews {
        /// Its class id.
        id: String,
        /// Keyframes that saw it.
        keyframes: usize,
    },
    /// Its views disagree: it moved (a person), or the detector confuses it.
    Moving {
        /// Its class id.
        id: String,
        /// Median distance of its views from its estimated centre, m.
        spread: f64,
    },
}

/// What the learner found.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedMap {
    /// The landmarks placed, by id.
    pub landmarks: Vec<LearnedLandmark>,
    /// The keyframe poses estimated, in time order (map frame).
    pub trajectory: Vec<Pose2>,
    /// The same keyframes as the odometry had them.
    pub odometry: Vec<Pose2>,
    /// Landmarks seen but left out, and why.
    pub left_out: Vec<LeftOut>,
    /// Detections used (with depth, in range).
    pub sightings_used: usize,
    /// Levenberg–Marquardt's final error relative to its initial one.
    pub error_ratio: f64,
}

/// A detection's centre in the keyframe's frame, averaged over the frames of one keyframe.
#[derive(Debug, Clone, Copy, Default)]
struct Accumulated {
    sum: [f64; 2],
    count: usize,
}

/// Everything the footprint and height fits need about one detection.
#[derive(Debug, Clone)]
struct RawView {
    keyframe: usize,
    /// `keyframe_from_robot` at the detection.
    delta: Pose2,
    bbox: [f64; 4],
    center_optical: [f64; 3],
    color: Option<[u8; 3]>,
    hidden: Hidden,
}

/// The landmark measurement factor: a landmark centre seen from a pose, in the pose's frame.
#[derive(Clone, Debug)]
struct SeenFrom {
    x: f64,
    y: f64,
}

#[factrs::mark]
impl Residual2 for SeenFrom {
    type Differ = ForwardProp<<Self as Residual2>::DimIn>;
    type V1 = SE2;
    type V2 = VectorVar2;
    type DimIn = Const<5>;
    type DimOut = Const<2>;

    fn residual2<T: Numeric>(&self, pose: SE2<T>, landmark: VectorVar2<T>) -> VectorX<T> {
        let (s, c) = (pose.theta().sin(), pose.theta().cos());
        let (dx, dy) = (landmark.0[0] - pose.x(), landmark.0[1] - pose.y());
        let local_x = c * dx + s * dy;
        let local_y = -s * dx + c * dy;
        VectorX::from_vec(vec![local_x - T::from(self.x), local_y - T::from(self.y)])
    }
}

/// The point of an optical-frame centre on the floor, in the robot's frame.
fn robot_point(sensor: &Sensor, [x, _, z]: [f64; 3]) -> [f64; 2] {
    // Optical (x right, y down, z forward) to the camera's floor frame (x forward, y left),
    // then the camera's yaw on the robot.
    Pose2 {
        x: 0.0,
        y: 0.0,
        yaw: sensor.yaw,
    }
    .apply([z, -x])
}

/// Levenberg–Marquardt's defaults with at most `max` iterations.
pub(crate) fn iterations(max: usize) -> LevenParams {
    let mut params = LevenParams::default();
    params.base.max_iterations = max;
    params
}

fn to_se2(p: &Pose2) -> SE2 {
    SE2::new(p.yaw, p.x, p.y)
}

fn from_se2(p: &SE2) -> Pose2 {
    Pose2 {
        x: p.x(),
        y: p.y(),
        yaw: wrap(p.theta()),
    }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// Learns the landmarks of `recording`: keyframes where the robot moved or turned enough, one
/// averaged measurement per keyframe and landmark, the joint solve, then per landmark its
/// footprint and height. Landmarks seen from too few keyframes, or whose views disagree, are
/// left out and listed.
pub fn learn(recording: &Recording, options: &LearnOptions) -> Result<LearnedMap, LearnError> {
    let sensor = &recording.sensor;
    let has_depth = recording
        .frames
        .iter()
        .flat_map(|f| &f.sightings)
        .any(|s| s.center_optical.is_some());
    if !has_depth {
        return Err(LearnError::NoDepth);
    }
    if recording.frames.is_empty() {
        return Err(LearnError::NoOdometry);
    }

    // Keyframes and the measurements attached to them.
    let mut keyframes: Vec<Pose2> = Vec::new();
    let mut measured: BTreeMap<(String, usize), Accumulated> = BTreeMap::new();
    let mut views: BTreeMap<String, Vec<RawView>> = BTreeMap::new();
    let mut seen: BTreeMap<String, ()> = BTreeMap::new();
    let mut used = 0usize;
    for (f, frame) in recording.frames.iter().enumerate() {
        let usable: Vec<&Sighting> = frame
            .sightings
            .iter()
            .filter(|s| {
                seen.insert(s.landmark.clone(), ());
                s.center_optical
                    .is_some_and(|c| c[2] > 0.0 && c[2] <= options.max_depth)
            })
            .collect();
        if usable.is_empty() {
            continue;
        }
        let new_keyframe = keyframes.last().is_none_or(|k| {
            let d = k.between(&frame.odom);
            d.x.hypot(d.y) >= options.keyframe_distance || d.yaw.abs() >= options.keyframe_turn
        });
        if new_keyframe {
            keyframes.push(frame.odom);
        }
        let k = keyframes.len() - 1;
        let delta = keyframes[k].between(&frame.odom);
        for s in usable {
            let Some(c) = s.center_optical else { continue };
            let p = delta.apply(robot_point(sensor, c));
            let a = measured.entry((s.landmark.clone(), k)).or_default();
            a.sum[0] += p[0];
            a.sum[1] += p[1];
            a.count += 1;
            views.entry(s.landmark.clone()).or_default().push(RawView {
                keyframe: k,
                delta,
                bbox: s.bbox,
                center_optical: c,
                color: s.color,
                hidden: hidden_parts(
                    s,
                    recording.frames[f.saturating_sub(1)..(f + 2).min(recording.frames.len())]
                        .iter()
                        .filter(|n| n.stamp_ns.abs_diff(frame.stamp_ns) <= NEIGHBOUR_FRAME_NS)
                        .flat_map(|n| &n.sightings),
                ),
            });
            used += 1;
        }
    }

    // Which landmarks have enough keyframes.
    let mut per_landmark: BTreeMap<String, Vec<(usize, [f64; 2], usize)>> = BTreeMap::new();
    for ((id, k), a) in &measured {
        let n = a.count as f64;
        per_landmark.entry(id.clone()).or_default().push((
            *k,
            [a.sum[0] / n, a.sum[1] / n],
            a.count,
        ));
    }
    let mut left_out = Vec::new();
    for id in seen.keys() {
        let kf = per_landmark.get(id).map_or(0, Vec::len);
        if kf < options.min_keyframes {
            left_out.push(LeftOut::TooFewViews {
                id: id.clone(),
                keyframes: kf,
            });
        }
    }
    per_landmark.retain(|_, m| m.len() >= options.min_keyframes);
    if per_landmark.len() < 2 {
        return Err(LearnError::TooFewLandmarks {
            seen: seen.len(),
            placed: per_landmark.len(),
        });
    }
    let ids: Vec<String> = per_landmark.keys().cloned().collect();

    // The factor graph.
    let mut values = Values::new();
    let mut graph = Graph::new();
    for (k, p) in keyframes.iter().enumerate() {
        values.insert(X(k as u32), to_se2(p));
    }
    graph.add_factor(fac![
        PriorResidual::new(to_se2(&keyframes[0])),
        X(0),
        (1e-4, 1e-4) as std
    ]);
    for k in 1..keyframes.len() {
        let d = keyframes[k - 1].between(&keyframes[k]);
        let dist = d.x.hypot(d.y);
        let rot = 0.005 + options.odometry_turn_sigma * dist.sqrt() + 0.02 * d.yaw.abs();
        let trans = 0.005 + options.odometry_distance_sigma * dist;
        graph.add_factor(fac![
            BetweenResidual::new(to_se2(&d)),
            (X(k as u32 - 1), X(k as u32)),
            (rot, trans) as std
        ]);
    }
    for (j, id) in ids.iter().enumerate() {
        let obs = &per_landmark[id];
        // Start from the median of where odometry puts its views.
        let mut xs: Vec<f64> = Vec::with_capacity(obs.len());
        let mut ys: Vec<f64> = Vec::with_capacity(obs.len());
        for (k, m, _) in obs {
            let w = keyframes[*k].apply(*m);
            xs.push(w[0]);
            ys.push(w[1]);
        }
        values.insert(
            L(j as u32),
            VectorVar2::new(median(&mut xs), median(&mut ys)),
        );
        for (k, m, count) in obs {
            let depth = m[0].hypot(m[1]);
            // The mean of `count` detections: σ/√count. Weighing every keyframe alike let a
            // keyframe of 2 detections pull as hard as one of 30; on 60-s logs of `room_6`
            // (seeds 1–12) that left centres 8.7 mm off (RMS, mean over seeds), 4.8 mm now.
            let sigma = (options.center_sigma + options.depth_sigma_quadratic * depth * depth)
                / (*count as f64).sqrt();
            graph.add_factor(fac![
                SeenFrom { x: m[0], y: m[1] },
                (X(*k as u32), L(j as u32)),
                sigma as std,
                Cauchy::new(options.robust_scale)
            ]);
        }
    }
    let mut optimizer = LevenMarquardt::new(iterations(options.max_iterations), graph);
    let start_error = optimizer.error(&values);
    let solved = match optimizer.optimize(values) {
        Ok(v) => v,
        Err(factrs::optimizers::OptError::MaxIterations(v)) => v,
        Err(e) => return Err(LearnError::Solver(format!("{e:?}"))),
    };
    let end_error = optimizer.error(&solved);
    let trajectory: Vec<Pose2> = (0..keyframes.len())
        .map(|k| {
            solved
                .get(X(k as u32))
                .map(from_se2)
                .unwrap_or(keyframes[k])
        })
        .collect();

    // Landmarks: static check, footprint, height, colour.
    let mut landmarks = Vec::new();
    for (j, id) in ids.iter().enumerate() {
        let Some(l) = solved.get(L(j as u32)) else {
            continue;
        };
        let center = [l.0[0], l.0[1]];
        let obs = &per_landmark[id];
        let mut spread: Vec<f64> = obs
            .iter()
            .map(|(k, m, _)| {
                let w = trajectory[*k].apply(*m);
                (w[0] - center[0]).hypot(w[1] - center[1])
            })
            .collect();
        let spread = median(&mut spread);
        if spread > options.max_static_spread {
            left_out.push(LeftOut::Moving {
                id: id.clone(),
                spread,
            });
            continue;
        }
        let raw = &views[id];
        let fit_views: Vec<View> = raw
            .iter()
            .map(|v| {
                let robot = trajectory[v.keyframe].compose(&v.delta);
                View {
                    camera: robot.compose(&Pose2 {
                        x: 0.0,
                        y: 0.0,
                        yaw: sensor.yaw,
                    }),
                    bbox: v.bbox,
                    center_optical: v.center_optical,
                    hidden: v.hidden,
                }
            })
            .collect();
        let fit = footprint_fit::fit(center, &fit_views, sensor, options.polygons);
        let mut colors: [Vec<f64>; 3] = Default::default();
        for c in raw.iter().filter_map(|v| v.color) {
            for (ch, &x) in colors.iter_mut().zip(&c) {
                ch.push(f64::from(x));
            }
        }
        let color = (!colors[0].is_empty())
            .then(|| colors.map(|mut ch| median(&mut ch).round().clamp(0.0, 255.0) as u8));
        landmarks.push(LearnedLandmark {
            id: id.clone(),
            center,
            size: fit.size,
            yaw: fit.yaw,
            polygon: fit.polygon,
            height: fit.height,
            color,
            keyframes: obs.len(),
            sightings: raw.len(),
            whole_views: fit.whole_views,
            whole_arc: fit.whole_arc,
            fits_two_ways: fit.fits_two_ways,
        });
    }
    if landmarks.len() < 2 {
        return Err(LearnError::TooFewLandmarks {
            seen: seen.len(),
            placed: landmarks.len(),
        });
    }
    Ok(LearnedMap {
        landmarks,
        trajectory,
        odometry: keyframes,
        left_out,
        sightings_used: used,
        error_ratio: if start_error > 0.0 {
            end_error / start_error
        } else {
            0.0
        },
    })
}
