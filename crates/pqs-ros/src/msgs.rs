//! Serde mirrors of the ROS 2 (Humble/Jazzy) messages PQS reads and writes.
//!
//! Field order is the `.msg` order: CDR has no field names, only order and alignment.

use serde::{Deserialize, Serialize};
use serde_big_array::BigArray;

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    /// Seconds since the epoch.
    pub sec: i32,
    /// Nanoseconds within the second, `< 1e9`.
    pub nanosec: u32,
}

impl Time {
    /// The time of `nanos` nanoseconds since the epoch (saturating at `i32::MAX` seconds).
    pub fn from_nanos(nanos: u64) -> Time {
        Time {
            sec: i32::try_from(nanos / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: (nanos % 1_000_000_000) as u32,
        }
    }

    /// Nanoseconds since the epoch; negative seconds count as 0.
    pub fn to_nanos(self) -> u64 {
        u64::try_from(self.sec).unwrap_or(0) * 1_000_000_000 + u64::from(self.nanosec)
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Header {
    /// Acquisition time.
    pub stamp: Time,
    /// Coordinate frame of the data.
    pub frame_id: String,
}

/// `std_msgs/msg/String`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}

/// `std_msgs/msg/Float64`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Float64Msg {
    /// The value.
    pub data: f64,
}

/// `sensor_msgs/msg/Image` over borrowed pixel bytes (decoded in place, written without a
/// copy).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Image<'a> {
    /// Acquisition time and the optical frame.
    pub header: Header,
    /// Rows, pixels.
    pub height: u32,
    /// Columns, pixels.
    pub width: u32,
    /// Pixel encoding (`rgb8`, `16UC1`, `32FC1`, …).
    pub encoding: String,
    /// 1 when multi-byte pixels are big-endian.
    pub is_bigendian: u8,
    /// Row length, bytes.
    pub step: u32,
    /// `step × height` bytes (a CDR `uint8[]`: length, then the bytes).
    #[serde(borrow, serialize_with = "serialize_bytes")]
    pub data: &'a [u8],
}

/// The ROS type of [`Image`].
pub const IMAGE_TYPE: &str = "sensor_msgs/msg/Image";

fn serialize_bytes<S: serde::Serializer>(data: &&[u8], s: S) -> Result<S::Ok, S::Error> {
    s.serialize_bytes(data)
}

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Name of the dimension.
    pub label: String,
    /// Number of elements along it.
    pub size: u32,
    /// Stride of the dimension.
    pub stride: u32,
}

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// The dimensions, outermost first.
    pub dim: Vec<MultiArrayDimension>,
    /// Padding elements at the front of `data`.
    pub data_offset: u32,
}

/// `std_msgs/msg/Float64MultiArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// Layout of `data`.
    pub layout: MultiArrayLayout,
    /// The values.
    pub data: Vec<f64>,
}

/// `geometry_msgs/msg/Point` (m).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// z, m.
    pub z: f64,
}

/// `geometry_msgs/msg/Vector3`.
pub type Vector3 = Point;

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion::from_yaw(0.0)
    }
}

impl Quaternion {
    /// A rotation of `yaw` radians about +z.
    pub fn from_yaw(yaw: f64) -> Quaternion {
        let (s, c) = (0.5 * yaw).sin_cos();
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }

    /// The rotation `self` then `other` in `other`'s frame (the Hamilton product
    /// `self · other`): `parent_from_child` composed with `child_from_grandchild`.
    pub fn then(&self, other: &Quaternion) -> Quaternion {
        let (a, b) = (self, other);
        Quaternion {
            w: a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
            x: a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            y: a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            z: a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
        }
    }

    /// `v` rotated by this (unit) quaternion: `q·v·q*`.
    pub fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let p = Quaternion {
            x: v[0],
            y: v[1],
            z: v[2],
            w: 0.0,
        };
        let conjugate = Quaternion {
            x: -self.x,
            y: -self.y,
            z: -self.z,
            w: self.w,
        };
        let r = self.then(&p).then(&conjugate);
        [r.x, r.y, r.z]
    }

    /// The yaw (rotation about +z), radians in (−π, π].
    pub fn yaw(&self) -> f64 {
        (2.0 * (self.w * self.z + self.x * self.y))
            .atan2(1.0 - 2.0 * (self.y * self.y + self.z * self.z))
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position, m.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/Pose2D` (vision_msgs 3.x box centres).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GeometryPose2D {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// Rotation, radians.
    pub theta: f64,
}

/// A row-major 6×6 covariance (`float64[36]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Covariance(#[serde(with = "BigArray")] pub [f64; 36]);

impl Default for Covariance {
    fn default() -> Self {
        Covariance([0.0; 36])
    }
}

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Covariance of (x, y, z, roll, pitch, yaw).
    pub covariance: Covariance,
}

/// `geometry_msgs/msg/PoseWithCovarianceStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseWithCovarianceStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The pose.
    pub pose: PoseWithCovariance,
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

/// `geometry_msgs/msg/Transform`: `parent_from_child`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Transform {
    /// The child frame's origin in the parent frame, m.
    pub translation: Vector3,
    /// The child frame's orientation in the parent frame.
    pub rotation: Quaternion,
}

impl Transform {
    /// `parent_from_child` composed with `child_from_grandchild` (`other`): the grandchild
    /// in the parent frame.
    pub fn then(&self, other: &Transform) -> Transform {
        let t = other.translation;
        let [x, y, z] = self.rotation.rotate([t.x, t.y, t.z]);
        Transform {
            translation: Point {
                x: x + self.translation.x,
                y: y + self.translation.y,
                z: z + self.translation.z,
            },
            rotation: self.rotation.then(&other.rotation),
        }
    }

    /// `v` (in the child frame) in the parent frame.
    pub fn apply(&self, v: [f64; 3]) -> [f64; 3] {
        let [x, y, z] = self.rotation.rotate(v);
        let t = self.translation;
        [x + t.x, y + t.y, z + t.z]
    }
}

/// `geometry_msgs/msg/TransformStamped`: `header.frame_id` (the parent) from `child_frame_id`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// `parent_from_child`.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage`: what `/tf` and `/tf_static` carry.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

/// `geometry_msgs/msg/Twist`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The twist.
    pub twist: Twist,
    /// Its covariance.
    pub covariance: Covariance,
}

/// `nav_msgs/msg/Odometry`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    /// Stamp and the pose's frame (`odom`).
    pub header: Header,
    /// The twist's frame (`base_link`).
    pub child_frame_id: String,
    /// `odom_from_base_link`.
    pub pose: PoseWithCovariance,
    /// Velocity in `child_frame_id`.
    pub twist: TwistWithCovariance,
}

/// `sensor_msgs/msg/RegionOfInterest`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct RegionOfInterest {
    /// Left column.
    pub x_offset: u32,
    /// Top row.
    pub y_offset: u32,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Whether to rectify.
    pub do_rectify: bool,
}

/// `sensor_msgs/msg/CameraInfo`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CameraInfo {
    /// Stamp and the optical frame.
    pub header: Header,
    /// Image rows.
    pub height: u32,
    /// Image columns.
    pub width: u32,
    /// `plumb_bob`, …
    pub distortion_model: String,
    /// Distortion coefficients.
    pub d: Vec<f64>,
    /// Intrinsic matrix, row-major 3×3.
    pub k: [f64; 9],
    /// Rectification, row-major 3×3.
    pub r: [f64; 9],
    /// Projection, row-major 3×4.
    pub p: [f64; 12],
    /// Horizontal binning.
    pub binning_x: u32,
    /// Vertical binning.
    pub binning_y: u32,
    /// Region of interest.
    pub roi: RegionOfInterest,
}

impl CameraInfo {
    /// The pinhole intrinsics (`k`), when usable: finite, positive focal lengths and a size.
    pub fn intrinsics(&self) -> Option<roc_core::camera::Intrinsics> {
        let k = roc_core::camera::Intrinsics {
            fx: self.k[0],
            fy: self.k[4],
            cx: self.k[2],
            cy: self.k[5],
            width: self.width,
            height: self.height,
        };
        let valid = k.fx.is_finite()
            && k.fx > 0.0
            && k.fy.is_finite()
            && k.fy > 0.0
            && k.cx.is_finite()
            && k.cy.is_finite()
            && k.width > 0
            && k.height > 0;
        valid.then_some(k)
    }
}

/// `vision_msgs/msg/Point2D` (4.x).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point2D {
    /// Column, px.
    pub x: f64,
    /// Row, px.
    pub y: f64,
}

/// `vision_msgs/msg/Pose2D` (4.x).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VisionPose2D {
    /// Centre, px.
    pub position: Point2D,
    /// Rotation, radians.
    pub theta: f64,
}

/// `vision_msgs/msg/BoundingBox2D` (4.x).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BoundingBox2D {
    /// Centre, px.
    pub center: VisionPose2D,
    /// Width, px.
    pub size_x: f64,
    /// Height, px.
    pub size_y: f64,
}

/// `vision_msgs/msg/ObjectHypothesis` (4.x).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ObjectHypothesis {
    /// Class id (PQS: the landmark id).
    pub class_id: String,
    /// Confidence in `[0, 1]`.
    pub score: f64,
}

/// `vision_msgs/msg/ObjectHypothesisWithPose` (4.x).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ObjectHypothesisWithPose {
    /// Class and score.
    pub hypothesis: ObjectHypothesis,
    /// Centre estimate in the camera optical frame.
    pub pose: PoseWithCovariance,
}

/// `vision_msgs/msg/Detection2D` (4.x).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Detection2D {
    /// Stamp and frame.
    pub header: Header,
    /// Class hypotheses, best first.
    pub results: Vec<ObjectHypothesisWithPose>,
    /// The (modal) box, px.
    pub bbox: BoundingBox2D,
    /// Tracking id, may be empty.
    pub id: String,
}

/// `vision_msgs/msg/Detection2DArray` (4.x).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Detection2DArray {
    /// Stamp and the camera's optical frame.
    pub header: Header,
    /// The detections.
    pub detections: Vec<Detection2D>,
}

/// vision_msgs 3.x layouts (Foxy/Galactic), read only.
pub mod v3 {
    use super::{GeometryPose2D, Header, PoseWithCovariance};
    use serde::{Deserialize, Serialize};

    /// `vision_msgs/msg/ObjectHypothesisWithPose` (3.x).
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct ObjectHypothesisWithPose {
        /// Class id.
        pub id: String,
        /// Confidence.
        pub score: f64,
        /// Centre estimate.
        pub pose: PoseWithCovariance,
    }

    /// `vision_msgs/msg/BoundingBox2D` (3.x).
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    pub struct BoundingBox2D {
        /// Centre, px.
        pub center: GeometryPose2D,
        /// Width, px.
        pub size_x: f64,
        /// Height, px.
        pub size_y: f64,
    }

    /// `vision_msgs/msg/Detection2D` (3.x).
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct Detection2D {
        /// Stamp and frame.
        pub header: Header,
        /// Hypotheses.
        pub results: Vec<ObjectHypothesisWithPose>,
        /// The box.
        pub bbox: BoundingBox2D,
        /// Tracking id.
        pub id: String,
    }

    /// `vision_msgs/msg/Detection2DArray` (3.x).
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    pub struct Detection2DArray {
        /// Stamp and frame.
        pub header: Header,
        /// The detections.
        pub detections: Vec<Detection2D>,
    }
}

/// `builtin_interfaces/msg/Duration`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds within the second, `< 1e9`.
    pub nanosec: u32,
}

/// `std_msgs/msg/ColorRGBA`, each channel in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ColorRgba {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Opacity (0 transparent, 1 opaque).
    pub a: f32,
}

/// `sensor_msgs/msg/CompressedImage` (PQS writes it empty: a marker carries one whatever its
/// type).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Acquisition time and frame.
    pub header: Header,
    /// `jpeg`, `png`, ….
    pub format: String,
    /// The compressed bytes.
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/UVCoordinate` (Humble and Jazzy: `float32`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct UvCoordinate {
    /// Horizontal texture coordinate in `[0, 1]`.
    pub u: f32,
    /// Vertical texture coordinate in `[0, 1]`.
    pub v: f32,
}

/// `visualization_msgs/msg/MeshFile` (written empty).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MeshFile {
    /// File name (its extension picks the parser).
    pub filename: String,
    /// The file's bytes.
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/Marker`: one shape RViz and Foxglove draw, named by `(ns, id)`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Marker {
    /// Time and frame of `pose` and `points`.
    pub header: Header,
    /// Namespace; with `id` the marker's name (a later marker of the same name replaces it).
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// Shape: one of the `Marker::*` type constants.
    #[serde(rename = "type")]
    pub kind: i32,
    /// [`Marker::ADD`] (add or replace), [`Marker::DELETE`] or [`Marker::DELETEALL`].
    pub action: i32,
    /// Where the shape sits in `header.frame_id`.
    pub pose: Pose,
    /// Size, m (cubes: the box; lines: x is the width; text: z is the height of a letter).
    pub scale: Vector3,
    /// Colour of the whole shape.
    pub color: ColorRgba,
    /// How long the marker lasts; zero is forever.
    pub lifetime: Duration,
    /// Re-transformed into its frame every frame.
    pub frame_locked: bool,
    /// Vertices of lines, points and triangle lists, in the marker's frame (after `pose`).
    pub points: Vec<Point>,
    /// Per-vertex colours (empty: `color` for all).
    pub colors: Vec<ColorRgba>,
    /// Texture URI (unused).
    pub texture_resource: String,
    /// Embedded texture (unused).
    pub texture: CompressedImage,
    /// Texture coordinates (unused).
    pub uv_coordinates: Vec<UvCoordinate>,
    /// The text of a text marker.
    pub text: String,
    /// Mesh URI (unused).
    pub mesh_resource: String,
    /// Embedded mesh (unused).
    pub mesh_file: MeshFile,
    /// Use the mesh's own materials (unused).
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// A box of `scale` centred at `pose`.
    pub const CUBE: i32 = 1;
    /// A polyline through `points`, `scale.x` wide.
    pub const LINE_STRIP: i32 = 4;
    /// Text facing the viewer at `pose`, letters `scale.z` high.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// Filled triangles, three `points` each.
    pub const TRIANGLE_LIST: i32 = 11;
    /// Add the marker, or replace the one of the same `(ns, id)`.
    pub const ADD: i32 = 0;
    /// Delete the marker of this `(ns, id)`.
    pub const DELETE: i32 = 2;
    /// Delete every marker (of `ns` when it is set).
    pub const DELETEALL: i32 = 3;
}

/// `visualization_msgs/msg/MarkerArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers, applied in order.
    pub markers: Vec<Marker>,
}
