//! What the learner reads: per frame the odometry pose and the detections, and the camera.

/// A pose on the floor: position (m) and heading (rad, counter-clockwise from x).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub yaw: f64,
}

impl Pose2 {
    /// `self ∘ other`: `other` (in this pose's frame) in the outer frame.
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.yaw.sin_cos();
        Pose2 {
            x: self.x + c * other.x - s * other.y,
            y: self.y + s * other.x + c * other.y,
            yaw: wrap(self.yaw + other.yaw),
        }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Pose2 {
        let (s, c) = self.yaw.sin_cos();
        Pose2 {
            x: -(c * self.x + s * self.y),
            y: -(-s * self.x + c * self.y),
            yaw: wrap(-self.yaw),
        }
    }

    /// `self⁻¹ ∘ other`: `other` seen from this pose.
    pub fn between(&self, other: &Pose2) -> Pose2 {
        self.inverse().compose(other)
    }

    /// A point of this pose's frame in the outer frame.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        [self.x + c * p[0] - s * p[1], self.y + s * p[0] + c * p[1]]
    }
}

/// An angle in (−π, π].
pub(crate) fn wrap(a: f64) -> f64 {
    roc_core::angle::wrap(a)
}

/// One detection as the learner uses it.
#[derive(Debug, Clone, PartialEq)]
pub struct Sighting {
    /// The detector's class id (the landmark's id in the learned map).
    pub landmark: String,
    /// Pixel box of the visible part: left, top, right, bottom edges, px.
    pub bbox: [f64; 4],
    /// Centre estimate in the optical frame (x right, y down, z forward), m, when it has depth.
    pub center_optical: Option<[f64; 3]>,
    /// Mean colour inside the box, when the log has colour images.
    pub color: Option<[u8; 3]>,
}

/// One detection message: when, the odometry pose then, and what was detected.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Time, ns.
    pub stamp_ns: u64,
    /// `odom_from_base_link` at the frame (interpolated from the odometry).
    pub odom: Pose2,
    /// The detections.
    pub sightings: Vec<Sighting>,
}

/// The camera: intrinsics (from the log's camera info) and its mounting on the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensor {
    /// Pinhole intrinsics, px.
    pub intrinsics: roc_core::camera::Intrinsics,
    /// The camera's yaw on the robot, rad (the paper's Kinect faces left: π/2).
    pub yaw: f64,
    /// Height of the optical centre above the floor, m.
    pub mount_height: f64,
}

/// A whole recording: the frames with detections, in time order, and the camera.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Frames in time order.
    pub frames: Vec<Frame>,
    /// The camera.
    pub sensor: Sensor,
    /// The odometry's frame id (`odom`), stated in the learned file.
    pub odom_frame: String,
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn pose() -> impl Strategy<Value = Pose2> {
        (-20.0..20.0f64, -20.0..20.0f64, -3.1..3.1f64).prop_map(|(x, y, yaw)| Pose2 { x, y, yaw })
    }

    proptest! {
        #[test]
        fn between_undoes_compose(a in pose(), d in pose()) {
            let b = a.compose(&d);
            let back = a.between(&b);
            prop_assert!((back.x - d.x).abs() < 1e-9 && (back.y - d.y).abs() < 1e-9);
            prop_assert!(wrap(back.yaw - d.yaw).abs() < 1e-9);
        }

        #[test]
        fn apply_matches_compose(a in pose(), p in (-5.0..5.0f64, -5.0..5.0f64)) {
            let q = a.apply([p.0, p.1]);
            let c = a.compose(&Pose2 { x: p.0, y: p.1, yaw: 0.0 });
            prop_assert!((q[0] - c.x).abs() < 1e-9 && (q[1] - c.y).abs() < 1e-9);
        }
    }
}
