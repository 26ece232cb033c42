//! The camera's mounting read from a log's `/tf_static`, for `pqs map learn`: a robot's
//! recording names it there (`base_link → … → camera_optical_frame`), so the learner need not
//! be told it.

use std::collections::HashMap;

use pqs_ros::msgs::{TfMessage, Transform};

/// Frames a chain may climb before it is taken for a cycle.
const MAX_HOPS: usize = 32;

/// A log's fixed transforms, by child frame (a later one of a child replaces an earlier).
#[derive(Debug, Clone, Default)]
pub struct StaticFrames {
    parents: HashMap<String, (String, Transform)>,
}

impl StaticFrames {
    /// Takes in one `/tf_static` message.
    pub fn add(&mut self, m: TfMessage) {
        for t in m.transforms {
            self.parents
                .insert(t.child_frame_id, (t.header.frame_id, t.transform));
        }
    }

    /// `base_from_frame`, composed up the chain of parents from `frame`; `None` when the chain
    /// does not reach `base`.
    pub fn base_from(&self, base: &str, frame: &str) -> Option<Transform> {
        let mut base_from = Transform::default();
        let mut at = frame;
        for _ in 0..MAX_HOPS {
            if at == base {
                return Some(base_from);
            }
            let (parent, parent_from_at) = self.parents.get(at)?;
            base_from = parent_from_at.then(&base_from);
            at = parent;
        }
        None
    }
}

/// The mounting the learner models: a camera at the robot's centre, turned about the vertical.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mounting {
    /// The optical axis's direction on the floor from the robot's heading, rad
    /// counter-clockwise.
    pub yaw: f64,
    /// The optical centre's height above the base frame's origin, m.
    pub height: f64,
}

/// The mounting of an optical frame (z along the optical axis) given as `base_from_optical`.
pub fn mounting(base_from_optical: &Transform) -> Mounting {
    let [x, y, _] = base_from_optical.rotation.rotate([0.0, 0.0, 1.0]);
    Mounting {
        yaw: y.atan2(x),
        height: base_from_optical.translation.z,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pqs_ros::msgs::{Header, Point, Quaternion, TransformStamped};

    fn link(parent: &str, child: &str, z: f64, rotation: Quaternion) -> TransformStamped {
        TransformStamped {
            header: Header {
                frame_id: parent.into(),
                ..Header::default()
            },
            child_frame_id: child.into(),
            transform: Transform {
                translation: Point { x: 0.1, y: 0.0, z },
                rotation,
            },
        }
    }

    /// A RealSense-style chain, `base_link → camera_link → camera_color_optical_frame`, the
    /// camera turned 90° left: the mounting is the chain's, whatever its length.
    #[test]
    fn a_chain_of_frames_gives_the_camera_mounting() {
        let optical_axes = Quaternion {
            x: -0.5,
            y: 0.5,
            z: -0.5,
            w: 0.5,
        };
        let mut frames = StaticFrames::default();
        frames.add(TfMessage {
            transforms: vec![
                link(
                    "base_link",
                    "camera_link",
                    0.4,
                    Quaternion::from_yaw(std::f64::consts::FRAC_PI_2),
                ),
                link(
                    "camera_link",
                    "camera_color_optical_frame",
                    0.05,
                    optical_axes,
                ),
            ],
        });
        let t = frames
            .base_from("base_link", "camera_color_optical_frame")
            .expect("a chain");
        let m = mounting(&t);
        assert!((m.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12, "{m:?}");
        assert!((m.height - 0.45).abs() < 1e-12, "{m:?}");
        assert!(
            frames
                .base_from("base_footprint", "camera_color_optical_frame")
                .is_none()
        );
        assert!(frames.base_from("base_link", "elsewhere").is_none());
    }
}
