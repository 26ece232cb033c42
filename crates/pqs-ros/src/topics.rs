//! The topics and ROS types PQS writes, and which types it looks for when reading.

/// `vision_msgs/msg/Detection2DArray`.
pub const DETECTIONS_TYPE: &str = "vision_msgs/msg/Detection2DArray";
/// `sensor_msgs/msg/CameraInfo`.
pub const CAMERA_INFO_TYPE: &str = "sensor_msgs/msg/CameraInfo";
/// `nav_msgs/msg/Odometry`.
pub const ODOMETRY_TYPE: &str = "nav_msgs/msg/Odometry";
/// `std_msgs/msg/String`.
pub const STRING_TYPE: &str = "std_msgs/msg/String";
/// `geometry_msgs/msg/PoseStamped`.
pub const POSE_STAMPED_TYPE: &str = "geometry_msgs/msg/PoseStamped";
/// `geometry_msgs/msg/PoseWithCovarianceStamped`.
pub const POSE_COV_TYPE: &str = "geometry_msgs/msg/PoseWithCovarianceStamped";
/// `std_msgs/msg/Float64MultiArray`.
pub const FLOAT_ARRAY_TYPE: &str = "std_msgs/msg/Float64MultiArray";
/// `std_msgs/msg/Float64`.
pub const FLOAT64_TYPE: &str = "std_msgs/msg/Float64";
/// `tf2_msgs/msg/TFMessage`.
pub const TF_TYPE: &str = "tf2_msgs/msg/TFMessage";
/// `visualization_msgs/msg/MarkerArray`.
pub const MARKER_ARRAY_TYPE: &str = "visualization_msgs/msg/MarkerArray";

/// Simulated detections.
pub const DETECTIONS: &str = "/camera/detections";
/// Camera intrinsics.
pub const CAMERA_INFO: &str = "/camera/camera_info";
/// Wheel odometry.
pub const ODOMETRY: &str = "/odom";
/// The true region id (simulated logs).
pub const GROUND_TRUTH_REGION: &str = "/pqs/ground_truth/region";
/// The true pose, `map_from_base_link` (simulated logs).
pub const GROUND_TRUTH_POSE: &str = "/pqs/ground_truth/pose";
/// PQS's region (annotated logs).
pub const REGION: &str = "/pqs/region";
/// PQS's belief over R1..RN (annotated logs).
pub const BELIEF: &str = "/pqs/belief";
/// PQS's region as a pose with covariance (annotated logs).
pub const POSE: &str = "/pqs/pose";
/// The qualitative map as markers (annotated logs, once; `pqs live`, latched).
pub const MAP_MARKERS: &str = "/pqs/map";
/// The belief as markers: regions filled by belief, the answer outlined.
pub const BELIEF_MARKERS: &str = "/pqs/belief/markers";
/// The chosen mode's exact accuracy so far in the run, over frames with a known truth (annotated
/// logs of logs with ground truth), in `[0, 1]`.
pub const ACCURACY: &str = "/pqs/accuracy";
/// The true path as line markers (simulated and annotated logs).
pub const GROUND_TRUTH_PATH: &str = "/pqs/ground_truth/path";

/// The moving frames (simulated logs: `map_from_odom` from the true pose, `odom_from_base_link`
/// from the odometry, at the odometry's rate).
pub const TF: &str = "/tf";
/// The fixed frames, latched (simulated logs: `base_link_from_camera_optical_frame`, the
/// camera's mounting).
pub const TF_STATIC: &str = "/tf_static";

/// Frame of the map.
pub const MAP_FRAME: &str = "map";
/// Frame of odometry.
pub const ODOM_FRAME: &str = "odom";
/// The robot body.
pub const BASE_FRAME: &str = "base_link";
/// The camera's optical frame (z forward, x right, y down).
pub const OPTICAL_FRAME: &str = "camera_optical_frame";
