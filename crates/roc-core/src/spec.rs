//! The map file's schema, exactly as written in TOML (degrees, metres, unknown keys rejected).
//!
//! [`crate::Map::from_toml`] turns a [`MapSpec`] into a validated [`crate::Map`]; this module only
//! mirrors the text.

use serde::{Deserialize, Serialize};
use toml::Spanned;

/// The whole map file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MapSpec {
    /// Human-readable map name.
    pub name: String,
    /// The robot the map is for.
    #[serde(default)]
    pub robot: RobotSpec,
    /// The camera the robot carries.
    #[serde(default)]
    pub camera: CameraSpec,
    /// Tolerances of the qualitative relations.
    #[serde(default)]
    pub perception: PerceptionSpec,
    /// The area the map covers; default: the landmarks' bounding box plus a margin.
    #[serde(default)]
    pub bounds: Option<BoundsSpec>,
    /// The landmarks, in map order (pairs are taken in this order).
    #[serde(default)]
    pub landmark: Vec<Spanned<LandmarkSpec>>,
}

/// `[robot]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotSpec {
    /// Robot radius, m; regions that cannot hold this disc are negligible.
    pub radius: f64,
}

impl Default for RobotSpec {
    fn default() -> Self {
        RobotSpec { radius: 0.25 }
    }
}

/// `[camera]`: a pinhole camera at a fixed height, mounted at a yaw offset from the heading.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSpec {
    /// Horizontal field of view, degrees.
    pub hfov_deg: f64,
    /// Vertical field of view, degrees.
    pub vfov_deg: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Mounting yaw from the robot's heading, degrees counter-clockwise (90 = facing left).
    pub yaw_deg: f64,
    /// Height of the optical centre above the floor, m.
    pub mount_height: f64,
    /// Range of the sensor, m: a landmark whose footprint centroid is farther is not seen
    /// (the simulator drops it), and with observable relations its pairs are "unobserved".
    pub max_range: f64,
}

/// Default `camera.max_range`, m (chosen by measuring the shipped maps: see the crate docs).
pub const DEFAULT_MAX_RANGE_M: f64 = 8.0;

impl Default for CameraSpec {
    fn default() -> Self {
        CameraSpec {
            hfov_deg: 57.0,
            vfov_deg: 43.0,
            width: 640,
            height: 480,
            yaw_deg: 90.0,
            mount_height: 0.45,
            max_range: DEFAULT_MAX_RANGE_M,
        }
    }
}

/// `[perception]`: how far apart two quantities must be to count as different.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionSpec {
    /// Angles within this many degrees count as equal (RCC8 endpoints, Left/Right).
    pub angular_tolerance_deg: f64,
    /// Distances within this many metres count as equal (Closer/Further).
    pub depth_tolerance_m: f64,
    /// Which signature regions are derived from: `full` (default, the paper's) or
    /// `observable`.
    pub relations: RelationModel,
}

/// Which relations make a point's signature, and so the regions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RelationModel {
    /// A pair's relations only where it is co-observable (both landmarks within
    /// `camera.max_range`, both images within one horizontal field of view), else
    /// "unobserved"; regions too thin for the robot are absorbed into a neighbour. The
    /// default.
    #[default]
    Observable,
    /// The paper's signature: every pair everywhere; thin regions stay negligible (the
    /// paper's experiment).
    Full,
}

impl RelationModel {
    /// The name used in map files and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            RelationModel::Observable => "observable",
            RelationModel::Full => "full",
        }
    }
}

impl std::str::FromStr for RelationModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "observable" => Ok(RelationModel::Observable),
            "full" => Ok(RelationModel::Full),
            other => Err(format!(
                "unknown relations \"{other}\" (expected observable or full)"
            )),
        }
    }
}

impl std::fmt::Display for RelationModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Default for PerceptionSpec {
    fn default() -> Self {
        PerceptionSpec {
            angular_tolerance_deg: 1.0,
            depth_tolerance_m: 0.05,
            relations: RelationModel::default(),
        }
    }
}

/// `[bounds]`: an axis-aligned rectangle in the world frame, m.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsSpec {
    /// South-west corner `[x, y]`.
    pub min: [f64; 2],
    /// North-east corner `[x, y]`.
    pub max: [f64; 2],
}

/// One `[[landmark]]`: an oriented box (`center`, `size`, `yaw_deg`) or a convex `polygon`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LandmarkSpec {
    /// Short id used in relations, e.g. `r`.
    pub id: String,
    /// Human-readable name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Colour as `#rrggbb`; used by rendering and image segmentation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub color: Option<String>,
    /// Box centre `[x, y]`, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<[f64; 2]>,
    /// Box width (along its yaw) and depth, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 2]>,
    /// Box yaw, degrees counter-clockwise from +x.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw_deg: Option<f64>,
    /// Height, m.
    pub height: f64,
    /// Convex footprint `[[x, y], ...]` in any vertex order, instead of a box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polygon: Option<Vec<[f64; 2]>>,
}
