//! # pqs-learn: a qualitative map learned from what the robot recorded
//!
//! The paper ends: "the whole qualitative map could be learned from the observations of the
//! robot around the environment". This crate does it for convex landmarks: from the robot's
//! odometry and its detections (a class id, a pixel box and the centre estimate with depth),
//! a factor graph over keyframe poses and landmark centres is solved with
//! [`factrs`] (Levenberg–Marquardt, robust Cauchy losses on the detections); each landmark's
//! footprint (extent and yaw) is then fitted to its angular width seen from many bearings (a
//! convex polygon, its visual hull, where no box fits a landmark seen from all round), and its
//! height to the top edge of its boxes. The result is a map file in the usual schema
//! ([`roc_core::spec::MapSpec`]), in the odometry frame of the first message.
//!
//! No I/O: the caller reads the log into [`Recording`]s ([`Frame`]s and a [`Sensor`]).

mod compare;
mod error;
mod footprint_fit;
mod input;
mod occlusion;
mod slam;
mod spec;
#[cfg(test)]
mod synthetic_tests;
mod visual_hull;

pub use compare::{Comparison, LandmarkComparison, alignment, compare};
pub use error::LearnError;
pub use input::{Frame, Pose2, Recording, Sensor, Sighting};
pub use slam::{
    FEW_WHOLE_VIEWS, LearnOptions, LearnedLandmark, LearnedMap, LeftOut, NARROW_WHOLE_ARC, learn,
};
pub use spec::{MapFileOptions, to_map_spec, to_toml};
