//! The learner's errors: what the recording lacks to place a map.

/// Why no map could be learned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LearnError {
    /// No detection carries a centre estimate with depth.
    #[error(
        "no detection has depth (a centre estimate in the camera frame): the learner places landmarks from depth"
    )]
    NoDepth,
    /// No odometry at any detection.
    #[error(
        "no odometry: the learner needs the robot's odometry (nav_msgs/msg/Odometry) to chain its views"
    )]
    NoOdometry,
    /// Fewer than two landmarks could be placed.
    #[error("{placed} landmark(s) could be placed ({seen} seen): a map needs at least two")]
    TooFewLandmarks {
        /// Landmarks seen at all.
        seen: usize,
        /// Landmarks seen often enough to place.
        placed: usize,
    },
    /// The map compared with shares fewer than two landmark ids with the learned one.
    #[error(
        "the true map shares {shared} landmark id(s) with the learned map ({learned}): aligning them needs at least two"
    )]
    TooFewShared {
        /// Ids both maps have.
        shared: usize,
        /// The learned map's ids, comma-separated.
        learned: String,
    },
    /// The factor-graph solver failed.
    #[error("the solver failed: {0}")]
    Solver(String),
    /// The learned landmarks do not make a valid map.
    #[error("the learned map is not valid: {0}")]
    InvalidMap(String),
}
