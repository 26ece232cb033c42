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
}

impl Default for CameraSpec {
    fn default() -> Self {
        CameraSpec {
            hfov_deg: 57.0,
            vfov_deg: 43.0,
            width: 640,
            height: 480,
            yaw_deg: 90.0,
            mount_height: 0.45,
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
}

impl Default for PerceptionSpec {
    fn default() -> Self {
        PerceptionSpec {
            angular_tolerance_deg: 1.0,
            depth_tolerance_m: 0.05,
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
