//! Sensor models: a detector reporting the modal boxes of the landmarks with Kinect-like noise,
//! and wheel odometry that drifts.

use roc_core::Map;
use roc_core::camera::ModalBox;

use crate::motion::Pose2;
use crate::rng::SimRng;
use pqs_ros::msgs::{
    BoundingBox2D, Detection2D, Header, ObjectHypothesis, ObjectHypothesisWithPose, Point, Point2D,
    Pose, PoseWithCovariance, VisionPose2D,
};

/// Noise of the simulated detector and odometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorNoise {
    /// σ of each box edge, px.
    pub pixel_sigma: f64,
    /// Depth σ = `depth_k` · z², m (Kinect v1: about 0.0028 m⁻¹, Khoshelham & Elberink 2012).
    pub depth_k: f64,
    /// Beyond this depth the detector reports no centre (zero pose), m.
    pub max_depth: f64,
    /// Chance of missing a fully visible landmark.
    pub miss_rate: f64,
    /// Extra chance of a miss per unit of hidden fraction.
    pub miss_per_hidden: f64,
    /// Landmarks showing less than this share of their columns are not detected.
    pub min_visible_fraction: f64,
    /// Boxes narrower than this are not detected, px.
    pub min_width_px: f64,
    /// Relative σ of odometry distance.
    pub odometry_distance_sigma: f64,
    /// σ of odometry heading drift per metre travelled, rad/m.
    pub odometry_yaw_sigma: f64,
}

impl Default for SensorNoise {
    fn default() -> Self {
        SensorNoise {
            pixel_sigma: 1.5,
            depth_k: 0.0028,
            max_depth: 8.0,
            miss_rate: 0.2,
            miss_per_hidden: 0.3,
            min_visible_fraction: 0.08,
            min_width_px: 4.0,
            odometry_distance_sigma: 0.03,
            odometry_yaw_sigma: 0.02,
        }
    }
}

/// One frame's detections from the modal boxes, as `vision_msgs` 4.x detections.
pub fn detections(
    map: &Map,
    boxes: &[ModalBox],
    noise: &SensorNoise,
    header: &Header,
    rng: &mut SimRng,
) -> Vec<Detection2D> {
    let (w, h) = (map.camera.width as f64, map.camera.height as f64);
    let mut out = Vec::with_capacity(boxes.len());
    for b in boxes {
        // The sensor's range (`camera.max_range`) cuts at the centroid, as co-observability does.
        let [cx, _, cz] = b.center_optical;
        if cx.hypot(cz) > map.camera.max_range {
            continue;
        }
        let hidden = 1.0 - b.visible_fraction;
        if b.visible_fraction < noise.min_visible_fraction
            || rng.chance(noise.miss_rate + noise.miss_per_hidden * hidden)
        {
            continue;
        }
        let mut edge = |v: f64, hi: f64| (v + noise.pixel_sigma * rng.normal()).clamp(0.0, hi);
        let (u0, u1) = (edge(b.u_min, w), edge(b.u_max, w));
        let (v0, v1) = (edge(b.v_min, h), edge(b.v_max, h));
        let (u0, u1) = (u0.min(u1), u0.max(u1));
        let (v0, v1) = (v0.min(v1), v0.max(v1));
        if u1 - u0 < noise.min_width_px || v1 - v0 < 1.0 {
            continue;
        }
        let [x, y, z] = b.center_optical;
        let position = if z > 0.0 && z <= noise.max_depth {
            // Depth noise along the ray: the whole centre scales with the depth error.
            let dz = noise.depth_k * z * z * rng.normal();
            let s = (z + dz) / z;
            Point {
                x: x * s,
                y: y * s,
                z: z * s,
            }
        } else {
            Point::default()
        };
        let score = (0.75 + 0.2 * b.visible_fraction + 0.03 * rng.normal()).clamp(0.05, 1.0);
        out.push(detection_2d(
            header,
            &map.landmarks()[b.landmark].id,
            score,
            position,
            [u0, v0, u1, v1],
        ));
    }
    out
}

/// One detection message: landmark `class_id` with `score`, its centre `position` in the
/// optical frame (m; zero when unknown) and its pixel box `[u0, v0, u1, v1]`.
pub(super) fn detection_2d(
    header: &Header,
    class_id: &str,
    score: f64,
    position: Point,
    [u0, v0, u1, v1]: [f64; 4],
) -> Detection2D {
    Detection2D {
        header: header.clone(),
        results: vec![ObjectHypothesisWithPose {
            hypothesis: ObjectHypothesis {
                class_id: class_id.to_owned(),
                score,
            },
            pose: PoseWithCovariance {
                pose: Pose {
                    position,
                    ..Pose::default()
                },
                ..PoseWithCovariance::default()
            },
        }],
        bbox: BoundingBox2D {
            center: VisionPose2D {
                position: Point2D {
                    x: 0.5 * (u0 + u1),
                    y: 0.5 * (v0 + v1),
                },
                theta: 0.0,
            },
            size_x: u1 - u0,
            size_y: v1 - v0,
        },
        id: String::new(),
    }
}

/// Wheel odometry: integrates the true motion with distance and heading errors.
#[derive(Debug, Clone)]
pub struct Odometer {
    /// `odom_from_base_link`.
    pub pose: Pose2,
    last_true: Option<Pose2>,
}

impl Default for Odometer {
    fn default() -> Self {
        Odometer {
            pose: Pose2 {
                x: 0.0,
                y: 0.0,
                yaw: 0.0,
            },
            last_true: None,
        }
    }
}

impl Odometer {
    /// Integrates the motion from the last true pose to `truth`; returns (distance, turn) as
    /// measured.
    pub fn step(&mut self, truth: Pose2, noise: &SensorNoise, rng: &mut SimRng) -> (f64, f64) {
        let Some(last) = self.last_true.replace(truth) else {
            return (0.0, 0.0);
        };
        let (dx, dy) = (truth.x - last.x, truth.y - last.y);
        let ds = (dx * dx + dy * dy).sqrt();
        let dtheta = roc_core::angle::wrap(truth.yaw - last.yaw);
        let ds_measured = ds * (1.0 + noise.odometry_distance_sigma * rng.normal());
        let dtheta_measured = dtheta + noise.odometry_yaw_sigma * ds.sqrt() * rng.normal();
        let mid = self.pose.yaw + 0.5 * dtheta_measured;
        self.pose.x += ds_measured * mid.cos();
        self.pose.y += ds_measured * mid.sin();
        self.pose.yaw = roc_core::angle::wrap(self.pose.yaw + dtheta_measured);
        (ds_measured, dtheta_measured)
    }
}
