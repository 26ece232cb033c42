//! Message definitions in `ros2msg` form, written as rosbag2 writes them, and the layout check
//! that decides how to decode a channel from its schema text.
//!
//! rosbag2 stores a type's own `.msg` text, then every dependency once, depth first, each after
//! a blank line, a line of 80 `=` and `MSG: pkg/Type` (`rosbag2_storage_mcap`'s message
//! definition cache; dependencies of one type in sorted order).

use std::collections::{BTreeMap, BTreeSet};

use thiserror::Error;

/// The `.msg` text of each type PQS writes or reads, keyed `pkg/Type`.
const DEFINITIONS: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
    (
        "std_msgs/Header",
        "# Standard metadata for higher-level stamped data types.\n\
         builtin_interfaces/Time stamp\n\
         string frame_id\n",
    ),
    ("std_msgs/String", "string data\n"),
    ("std_msgs/Float64", "float64 data\n"),
    (
        "std_msgs/MultiArrayDimension",
        "string label\nuint32 size\nuint32 stride\n",
    ),
    (
        "std_msgs/MultiArrayLayout",
        "MultiArrayDimension[] dim\nuint32 data_offset\n",
    ),
    (
        "std_msgs/Float64MultiArray",
        "MultiArrayLayout  layout\nfloat64[]         data\n",
    ),
    ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
    (
        "geometry_msgs/Quaternion",
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    ),
    (
        "geometry_msgs/Pose",
        "Point position\nQuaternion orientation\n",
    ),
    (
        "geometry_msgs/Pose2D",
        "float64 x\nfloat64 y\nfloat64 theta\n",
    ),
    (
        "geometry_msgs/PoseWithCovariance",
        "Pose pose\nfloat64[36] covariance\n",
    ),
    (
        "geometry_msgs/PoseWithCovarianceStamped",
        "std_msgs/Header header\nPoseWithCovariance pose\n",
    ),
    (
        "geometry_msgs/PoseStamped",
        "std_msgs/Header header\nPose pose\n",
    ),
    ("geometry_msgs/Twist", "Vector3  linear\nVector3  angular\n"),
    (
        "geometry_msgs/Transform",
        "Vector3 translation\nQuaternion rotation\n",
    ),
    (
        "geometry_msgs/TransformStamped",
        "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
    ),
    (
        "tf2_msgs/TFMessage",
        "geometry_msgs/TransformStamped[] transforms\n",
    ),
    (
        "geometry_msgs/TwistWithCovariance",
        "Twist twist\nfloat64[36] covariance\n",
    ),
    (
        "nav_msgs/Odometry",
        "std_msgs/Header header\n\
         string child_frame_id\n\
         geometry_msgs/PoseWithCovariance pose\n\
         geometry_msgs/TwistWithCovariance twist\n",
    ),
    (
        "sensor_msgs/RegionOfInterest",
        "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
    ),
    (
        "sensor_msgs/CameraInfo",
        "std_msgs/Header header\n\
         uint32 height\n\
         uint32 width\n\
         string distortion_model\n\
         float64[] d\n\
         float64[9]  k\n\
         float64[9]  r\n\
         float64[12] p\n\
         uint32 binning_x\n\
         uint32 binning_y\n\
         RegionOfInterest roi\n",
    ),
    (
        "sensor_msgs/Image",
        "std_msgs/Header header\n\
         uint32 height\n\
         uint32 width\n\
         string encoding\n\
         uint8 is_bigendian\n\
         uint32 step\n\
         uint8[] data\n",
    ),
    ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec\n"),
    (
        "std_msgs/ColorRGBA",
        "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
    ),
    (
        "sensor_msgs/CompressedImage",
        "std_msgs/Header header\nstring format\nuint8[] data\n",
    ),
    ("visualization_msgs/UVCoordinate", "float32 u\nfloat32 v\n"),
    (
        "visualization_msgs/MeshFile",
        "string filename\nuint8[] data\n",
    ),
    (
        "visualization_msgs/Marker",
        "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\n\
         int32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\n\
         int32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\n\
         \n\
         int32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n\
         \n\
         std_msgs/Header header\n\
         string ns\n\
         int32 id\n\
         int32 type\n\
         int32 action\n\
         geometry_msgs/Pose pose\n\
         geometry_msgs/Vector3 scale\n\
         std_msgs/ColorRGBA color\n\
         builtin_interfaces/Duration lifetime\n\
         bool frame_locked\n\
         geometry_msgs/Point[] points\n\
         std_msgs/ColorRGBA[] colors\n\
         string texture_resource\n\
         sensor_msgs/CompressedImage texture\n\
         UVCoordinate[] uv_coordinates\n\
         string text\n\
         string mesh_resource\n\
         MeshFile mesh_file\n\
         bool mesh_use_embedded_materials\n",
    ),
    ("visualization_msgs/MarkerArray", "Marker[] markers\n"),
    ("vision_msgs/Point2D", "float64 x\nfloat64 y\n"),
    (
        "vision_msgs/Pose2D",
        "vision_msgs/Point2D position\nfloat64 theta\n",
    ),
    (
        "vision_msgs/BoundingBox2D",
        "vision_msgs/Pose2D center\nfloat64 size_x\nfloat64 size_y\n",
    ),
    (
        "vision_msgs/ObjectHypothesis",
        "string class_id\nfloat64 score\n",
    ),
    (
        "vision_msgs/ObjectHypothesisWithPose",
        "ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose\n",
    ),
    (
        "vision_msgs/Detection2D",
        "std_msgs/Header header\nObjectHypothesisWithPose[] results\nBoundingBox2D bbox\nstring id\n",
    ),
    (
        "vision_msgs/Detection2DArray",
        "std_msgs/Header header\nDetection2D[] detections\n",
    ),
];

/// vision_msgs 3.x (Foxy/Galactic), only read.
const DEFINITIONS_V3: &[(&str, &str)] = &[
    (
        "vision_msgs/BoundingBox2D",
        "geometry_msgs/Pose2D center\nfloat64 size_x\nfloat64 size_y\n",
    ),
    (
        "vision_msgs/ObjectHypothesisWithPose",
        "string id\nfloat64 score\ngeometry_msgs/PoseWithCovariance pose\n",
    ),
];

/// A line of 80 `=`, rosbag2's separator between definitions.
const SEPARATOR: &str =
    "================================================================================";

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// A schema text that is not usable.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum SchemaError {
    /// A field line that is not `type name`.
    #[error("schema line {line}: cannot parse {text:?}")]
    BadLine {
        /// 1-based line.
        line: usize,
        /// The line.
        text: String,
    },
    /// A field of a type the text does not define.
    #[error("schema uses {0}, which it does not define")]
    MissingType(String),
    /// Types that include themselves.
    #[error("schema type {0} contains itself")]
    Recursive(String),
}

fn definition(name: &str, v3: bool) -> Option<&'static str> {
    let own = |table: &'static [(&str, &str)]| {
        table
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, text)| *text)
    };
    if v3 {
        own(DEFINITIONS_V3).or_else(|| own(DEFINITIONS))
    } else {
        own(DEFINITIONS)
    }
}

/// `pkg/msg/Type` or `pkg/Type` → `pkg/Type`.
pub fn short_name(name: &str) -> String {
    name.replacen("/msg/", "/", 1)
}

/// The base type of a field type (`Detection2D[]`, `float64[36]`, `string<=10` → without the
/// bounds), qualified with `package` when it is a message of the same package.
fn resolve(field_type: &str, package: &str) -> Option<String> {
    let base = field_type
        .split(['[', '<'])
        .next()
        .unwrap_or(field_type)
        .trim();
    if PRIMITIVES.contains(&base) {
        return None;
    }
    Some(if base.contains('/') {
        short_name(base)
    } else if base == "Header" {
        "std_msgs/Header".to_owned()
    } else {
        format!("{package}/{base}")
    })
}

/// Fields of a `.msg` text: `(type, name)`, constants and comments skipped.
fn fields(text: &str) -> Result<Vec<(String, String)>, SchemaError> {
    let mut out = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.split_whitespace();
        let (Some(ty), Some(name)) = (parts.next(), parts.next()) else {
            return Err(SchemaError::BadLine {
                line: k + 1,
                text: raw.to_owned(),
            });
        };
        // `TYPE NAME=VALUE` or `TYPE NAME = VALUE` is a constant: not on the wire.
        if name.contains('=') || parts.next().is_some_and(|p| p.starts_with('=')) {
            continue;
        }
        out.push((ty.to_owned(), name.to_owned()));
    }
    Ok(out)
}

fn dependencies(name: &str, text: &str) -> BTreeSet<String> {
    let package = name.split('/').next().unwrap_or("");
    fields(text)
        .unwrap_or_default()
        .iter()
        .filter_map(|(ty, _)| resolve(ty, package))
        .collect()
}

fn full_text_of(root: &str, v3: bool) -> String {
    let mut seen = BTreeSet::new();
    let mut out = String::new();
    fn append(name: &str, v3: bool, seen: &mut BTreeSet<String>, out: &mut String) {
        let text = definition(name, v3).unwrap_or("");
        out.push_str(text);
        for dep in dependencies(name, text) {
            if seen.insert(dep.clone()) {
                out.push('\n');
                out.push_str(SEPARATOR);
                out.push_str("\nMSG: ");
                out.push_str(&dep);
                out.push('\n');
                append(&dep, v3, seen, out);
            }
        }
    }
    append(&short_name(root), v3, &mut seen, &mut out);
    out
}

/// The schema text rosbag2 would store for `name` (`pkg/msg/Type`).
pub fn full_text(name: &str) -> String {
    full_text_of(name, false)
}

/// The vision_msgs 3.x schema text of `name`, for tests of the older layout.
pub fn full_text_v3(name: &str) -> String {
    full_text_of(name, true)
}

/// The wire layout of a schema text: each field's name and type, nested types expanded, so two
/// texts with the same layout decode the same way whatever their comments and spacing.
pub fn layout(root: &str, text: &str) -> Result<String, SchemaError> {
    let mut sections: BTreeMap<String, &str> = BTreeMap::new();
    let root = short_name(root);
    let mut current = root.clone();
    let mut start = 0;
    let mut lines = text.split_inclusive('\n').peekable();
    let mut offset = 0;
    while let Some(line) = lines.next() {
        let trimmed = line.trim_end();
        if trimmed.len() >= 3 && trimmed.chars().all(|c| c == '=') {
            sections.insert(current.clone(), &text[start..offset]);
            offset += line.len();
            let header = lines.next().unwrap_or("");
            offset += header.len();
            current = short_name(header.trim().trim_start_matches("MSG:").trim());
            start = offset;
            continue;
        }
        offset += line.len();
    }
    sections.insert(current, &text[start..]);
    let mut out = String::new();
    expand(&root, &sections, &mut Vec::new(), &mut out)?;
    Ok(out)
}

fn expand(
    name: &str,
    sections: &BTreeMap<String, &str>,
    stack: &mut Vec<String>,
    out: &mut String,
) -> Result<(), SchemaError> {
    if stack.iter().any(|s| s == name) {
        return Err(SchemaError::Recursive(name.to_owned()));
    }
    let text = sections
        .get(name)
        .ok_or_else(|| SchemaError::MissingType(name.to_owned()))?;
    let package = name.split('/').next().unwrap_or("");
    stack.push(name.to_owned());
    out.push('{');
    for (ty, field) in fields(text)? {
        out.push_str(&field);
        out.push(':');
        let suffix = ty.find(['[']).map(|i| &ty[i..]).unwrap_or("");
        match resolve(&ty, package) {
            None => out.push_str(&ty),
            Some(inner) => {
                expand(&inner, sections, stack, out)?;
                out.push_str(suffix);
            }
        }
        out.push(';');
    }
    out.push('}');
    stack.pop();
    Ok(())
}

/// How a detection channel's messages are laid out, chosen from its schema text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DetectionLayout {
    /// vision_msgs 4.x (Humble, Jazzy): `hypothesis.class_id`, `vision_msgs/Pose2D` centre.
    V4,
    /// vision_msgs 3.x (Foxy, Galactic): `id`, `geometry_msgs/Pose2D` centre.
    V3,
}

/// The layout of a `vision_msgs/msg/Detection2DArray` schema text; `None` when it is neither
/// known layout.
pub fn detection_layout(text: &str) -> Result<Option<DetectionLayout>, SchemaError> {
    let name = "vision_msgs/Detection2DArray";
    let found = layout(name, text)?;
    if found == layout(name, &full_text(name))? {
        Ok(Some(DetectionLayout::V4))
    } else if found == layout(name, &full_text_v3(name))? {
        Ok(Some(DetectionLayout::V3))
    } else {
        Ok(None)
    }
}

/// Whether `text` lays `name` out as PQS's own definition does.
pub fn matches_known(name: &str, text: &str) -> Result<bool, SchemaError> {
    Ok(layout(name, text)? == layout(name, &full_text(name))?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_dependencies_follow_rosbag2_form() {
        let text = full_text("geometry_msgs/msg/PoseStamped");
        let sep = "=".repeat(80);
        assert_eq!(
            text,
            format!(
                "std_msgs/Header header\nPose pose\n\n{sep}\nMSG: geometry_msgs/Pose\n\
                 Point position\nQuaternion orientation\n\n{sep}\nMSG: geometry_msgs/Point\n\
                 float64 x\nfloat64 y\nfloat64 z\n\n{sep}\nMSG: geometry_msgs/Quaternion\n\
                 float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n\n{sep}\n\
                 MSG: std_msgs/Header\n# Standard metadata for higher-level stamped data types.\n\
                 builtin_interfaces/Time stamp\nstring frame_id\n\n{sep}\n\
                 MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
            )
        );
    }

    #[test]
    fn every_definition_expands() {
        for (name, _) in DEFINITIONS {
            layout(name, &full_text(name)).expect(name);
        }
    }

    #[test]
    fn detection_layouts_are_told_apart() {
        let v4 = full_text("vision_msgs/msg/Detection2DArray");
        let v3 = full_text_v3("vision_msgs/msg/Detection2DArray");
        assert_eq!(detection_layout(&v4), Ok(Some(DetectionLayout::V4)));
        assert_eq!(detection_layout(&v3), Ok(Some(DetectionLayout::V3)));
        let other = v4.replace("float64 score", "float32 score");
        assert_eq!(detection_layout(&other), Ok(None));
        let commented = v4.replace("string class_id", "string class_id  # the landmark");
        assert_eq!(detection_layout(&commented), Ok(Some(DetectionLayout::V4)));
    }

    #[test]
    fn missing_dependency_is_an_error() {
        assert_eq!(
            layout("std_msgs/Header", "builtin_interfaces/Time stamp\n"),
            Err(SchemaError::MissingType("builtin_interfaces/Time".into()))
        );
    }
}
