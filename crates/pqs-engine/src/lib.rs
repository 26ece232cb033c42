//! # pqs-engine: the localisation engine
//!
//! Typed inputs (detections, odometry, camera info, images, ground truth) in; per-frame
//! results and the paper's evaluation out. [`Localizer`] is what every front end drives: the
//! MCAP replay, the live ROS 2 node, the simulator's demo and Python. [`Estimators`] is its
//! wiring of perception, PP and the filters, which Python's `Filter` uses directly. No I/O, no
//! ROS types.

mod error;
mod estimators;
mod localizer;
mod odometry;
mod tracker;

pub use error::EngineError;
pub use estimators::{Estimators, Step};
pub use localizer::{
    Frame, Localizer, LocalizerOptions, PP_VIEW, RUN_GAP_S, check_mapped, is_negligible_id,
    modes_of,
};
pub use odometry::Odometer;
pub use tracker::Tracker;
