//! The learned map as a map file in the usual schema.

use roc_core::spec::{
    BoundsSpec, CameraSpec, LandmarkSpec, MapSpec, PerceptionSpec, RelationModel, RobotSpec,
};

use crate::error::LearnError;
use crate::input::{Recording, Sensor};
use crate::slam::LearnedMap;

/// What the map file states beyond the landmarks (the rest comes from the log).
#[derive(Debug, Clone, PartialEq)]
pub struct MapFileOptions {
    /// The map's name.
    pub name: String,
    /// The robot's radius, m.
    pub robot_radius: f64,
    /// The sensor's range (`camera.max_range`), m.
    pub max_range: f64,
    /// Which relations regions are derived from.
    pub relations: RelationModel,
    /// Free space kept around the landmarks and the trajectory inside the bounds, m.
    pub bounds_margin: f64,
}

impl Default for MapFileOptions {
    fn default() -> Self {
        MapFileOptions {
            name: "learned".into(),
            robot_radius: RobotSpec::default().radius,
            max_range: CameraSpec::default().max_range,
            relations: RelationModel::default(),
            bounds_margin: 0.5,
        }
    }
}

/// `x` to the multiple of `step` (0.1, 0.01, 0.001) nearest, as the shortest decimal.
fn round_to(x: f64, step: f64) -> f64 {
    let per_unit = (1.0 / step).round();
    let r = (x * per_unit).round() / per_unit;
    // No "-0" in the file.
    if r == 0.0 { 0.0 } else { r }
}

/// The camera section from the sensor: fields of view from the intrinsics.
fn camera_spec(sensor: &Sensor, max_range: f64) -> CameraSpec {
    let k = sensor.intrinsics;
    let fov = |size: u32, f: f64| 2.0 * (0.5 * f64::from(size) / f).atan().to_degrees();
    CameraSpec {
        hfov_deg: round_to(fov(k.width, k.fx), 0.01),
        vfov_deg: round_to(fov(k.height, k.fy), 0.01),
        width: k.width,
        height: k.height,
        yaw_deg: round_to(sensor.yaw.to_degrees(), 0.01),
        mount_height: round_to(sensor.mount_height, 0.001),
        max_range,
    }
}

/// The map file's content: landmarks by id, bounds around them and the trajectory.
pub fn to_map_spec(learned: &LearnedMap, sensor: &Sensor, options: &MapFileOptions) -> MapSpec {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut grow = |p: [f64; 2], r: f64| {
        for a in 0..2 {
            lo[a] = lo[a].min(p[a] - r);
            hi[a] = hi[a].max(p[a] + r);
        }
    };
    for l in &learned.landmarks {
        match &l.polygon {
            Some(vertices) => vertices.iter().for_each(|&v| grow(v, 0.0)),
            None => grow(l.center, 0.5 * l.size[0].hypot(l.size[1])),
        }
    }
    for p in &learned.trajectory {
        grow([p.x, p.y], options.robot_radius);
    }
    let m = options.bounds_margin;
    let landmark = learned
        .landmarks
        .iter()
        .map(|l| {
            let box_ = l.polygon.is_none();
            toml::Spanned::new(
                0..0,
                LandmarkSpec {
                    id: l.id.clone(),
                    name: None,
                    color: l.color.map(|[r, g, b]| format!("#{r:02x}{g:02x}{b:02x}")),
                    center: box_.then(|| l.center.map(|v| round_to(v, 0.001))),
                    size: box_.then(|| l.size.map(|v| round_to(v, 0.001))),
                    yaw_deg: box_.then(|| round_to(l.yaw.to_degrees(), 0.1)),
                    height: round_to(l.height, 0.001),
                    polygon: l
                        .polygon
                        .as_ref()
                        .map(|p| p.iter().map(|v| v.map(|x| round_to(x, 0.001))).collect()),
                },
            )
        })
        .collect();
    MapSpec {
        name: options.name.clone(),
        robot: RobotSpec {
            radius: options.robot_radius,
        },
        camera: camera_spec(sensor, options.max_range),
        perception: PerceptionSpec {
            relations: options.relations,
            ..PerceptionSpec::default()
        },
        bounds: Some(BoundsSpec {
            min: [round_to(lo[0] - m, 0.01), round_to(lo[1] - m, 0.01)],
            max: [round_to(hi[0] + m, 0.01), round_to(hi[1] + m, 0.01)],
        }),
        landmark,
    }
}

/// The map file's text: a header saying where it comes from and in which frame, then the
/// schema's TOML. Checked by parsing it back as a map.
pub fn to_toml(
    learned: &LearnedMap,
    recording: &Recording,
    source: &str,
    options: &MapFileOptions,
) -> Result<String, LearnError> {
    let spec = to_map_spec(learned, &recording.sensor, options);
    let body = toml::to_string(&spec).map_err(|e| LearnError::InvalidMap(e.to_string()))?;
    let mut text = format!(
        "# Learned by `pqs map learn` from {source}: {} landmarks from {} detections over {} keyframes.\n\
         # Frame: the odometry frame `{}` as it was at the log's first message (x, y in m; yaw\n\
         # counter-clockwise from x); the robot started at ({:.3}, {:.3}), heading {:.1} deg.\n",
        learned.landmarks.len(),
        learned.sightings_used,
        learned.trajectory.len(),
        recording.odom_frame,
        learned.odometry.first().map_or(0.0, |p| p.x),
        learned.odometry.first().map_or(0.0, |p| p.y),
        learned.odometry.first().map_or(0.0, |p| p.yaw.to_degrees()),
    );
    text.push_str(&body);
    roc_core::Map::from_toml(&text).map_err(|e| LearnError::InvalidMap(e.to_string()))?;
    Ok(text)
}
