//! A validated map: landmarks with footprints, the robot, the camera, tolerances and bounds.

use nalgebra::{Point2, Vector2};
use parry2d_f64::math::Pose;

use crate::error::MapError;
use crate::footprint::Footprint;
use crate::spec::{CameraSpec, LandmarkSpec, MapSpec, RelationModel};

/// Tolerances of the qualitative relations (radians and metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Angles within this many radians are equal (RCC8 endpoints, Left/Right).
    pub angular: f64,
    /// Distances within this many metres are equal (Closer/Further).
    pub depth: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            angular: 1.0_f64.to_radians(),
            depth: 0.05,
        }
    }
}

/// An axis-aligned rectangle of the world frame, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// South-west corner.
    pub min: Point2<f64>,
    /// North-east corner.
    pub max: Point2<f64>,
}

impl Bounds {
    /// True when `p` is inside or on the edge.
    pub fn contains(&self, p: Point2<f64>) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }
    /// Width (x extent), m.
    pub fn width(&self) -> f64 {
        self.max.x - self.min.x
    }
    /// Height (y extent), m.
    pub fn height(&self) -> f64 {
        self.max.y - self.min.y
    }
    /// Area, m².
    pub fn area(&self) -> f64 {
        self.width() * self.height()
    }
}

/// The camera as the map file gives it (angles in radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Horizontal field of view, radians.
    pub hfov: f64,
    /// Vertical field of view, radians.
    pub vfov: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Yaw of the optical axis from the robot's heading, radians counter-clockwise.
    pub yaw: f64,
    /// Height of the optical centre above the floor, m.
    pub mount_height: f64,
    /// Sensor range, m: landmarks whose footprint centroid is farther are not seen.
    pub max_range: f64,
}

impl Default for Camera {
    fn default() -> Self {
        Camera::from_spec(&CameraSpec::default())
    }
}

impl Camera {
    fn from_spec(s: &CameraSpec) -> Self {
        Camera {
            hfov: s.hfov_deg.to_radians(),
            vfov: s.vfov_deg.to_radians(),
            width: s.width,
            height: s.height,
            yaw: s.yaw_deg.to_radians(),
            mount_height: s.mount_height,
            max_range: s.max_range,
        }
    }
}

/// One landmark: an id, an optional name and colour, a convex footprint and a height.
#[derive(Debug, Clone)]
pub struct Landmark {
    /// Short id used in relation text.
    pub id: String,
    /// Human-readable name.
    pub name: Option<String>,
    /// Colour as RGB bytes.
    pub color: Option<[u8; 3]>,
    /// Footprint on the floor.
    pub footprint: Footprint,
    /// Height, m.
    pub height: f64,
}

/// A validated map. Landmark order is map order: pairs `(x, y)` have `x` before `y`.
#[derive(Debug, Clone)]
pub struct Map {
    /// Map name.
    pub name: String,
    /// Robot radius, m.
    pub robot_radius: f64,
    /// Camera.
    pub camera: Camera,
    /// Relation tolerances.
    pub tolerances: Tolerances,
    /// Area covered.
    pub bounds: Bounds,
    /// Which signature regions are derived from (`perception.relations`; a flag may override).
    pub relations: RelationModel,
    landmarks: Vec<Landmark>,
    pairs: Vec<(usize, usize)>,
    source: String,
}

impl Map {
    /// Parses and validates a map text (the TOML schema of [`crate::spec`]).
    pub fn from_toml(text: &str) -> Result<Map, MapError> {
        let spec: MapSpec = toml::from_str(text).map_err(|e| parse_error(text, &e))?;
        Map::validate(&spec, text)
    }

    /// Validates a map given as values (the types of the TOML schema, [`crate::spec`]), as
    /// [`Map::from_toml`] validates text; its [`Map::source`] is `spec` written as TOML.
    pub fn from_spec(spec: &MapSpec) -> Result<Map, MapError> {
        let text = toml::to_string(spec).map_err(|e| MapError::invalid("map", e.to_string()))?;
        Map::validate(spec, &text)
    }

    /// The text the map was parsed from (to store it beside logs and outputs).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Sets the relation model, and states it in [`Map::source`] (as
    /// `perception.relations`) when that differs from what the text says, so a map attached
    /// to a log derives the same regions again.
    pub fn set_relations(&mut self, relations: RelationModel) {
        if relations == self.relations {
            return;
        }
        self.relations = relations;
        if let Ok(mut table) = self.source.parse::<toml::Table>() {
            let perception = table
                .entry("perception")
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let Some(p) = perception.as_table_mut() {
                p.insert("relations".into(), relations.as_str().into());
            }
            if let Ok(text) = toml::to_string(&table) {
                self.source = text;
            }
        }
    }

    /// Landmarks in map order.
    pub fn landmarks(&self) -> &[Landmark] {
        &self.landmarks
    }

    /// Index of the landmark with this id.
    pub fn landmark_index(&self, id: &str) -> Option<usize> {
        self.landmarks.iter().position(|l| l.id == id)
    }

    /// All ordered pairs `(x, y)`, `x < y` in map order, in lexicographic order.
    pub fn pairs(&self) -> &[(usize, usize)] {
        &self.pairs
    }

    /// The index of the landmark whose footprint contains `p`.
    pub fn landmark_at(&self, p: Point2<f64>) -> Option<usize> {
        self.landmarks.iter().position(|l| l.footprint.contains(p))
    }

    fn validate(spec: &MapSpec, text: &str) -> Result<Map, MapError> {
        let positive = |key: &str, v: f64| -> Result<f64, MapError> {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(MapError::invalid(
                    key,
                    format!("must be a positive number, got {v}"),
                ))
            }
        };
        let non_negative = |key: &str, v: f64| -> Result<f64, MapError> {
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(MapError::invalid(
                    key,
                    format!("must be a finite number >= 0, got {v}"),
                ))
            }
        };
        let robot_radius = positive("robot.radius", spec.robot.radius)?;
        let c = &spec.camera;
        for (key, v) in [
            ("camera.hfov_deg", c.hfov_deg),
            ("camera.vfov_deg", c.vfov_deg),
        ] {
            if !(v.is_finite() && v > 0.0 && v < 180.0) {
                return Err(MapError::invalid(
                    key,
                    format!("must be between 0 and 180 degrees, got {v}"),
                ));
            }
        }
        if c.width == 0 || c.height == 0 {
            return Err(MapError::invalid(
                "camera.width",
                "image width and height must be positive",
            ));
        }
        if !c.yaw_deg.is_finite() {
            return Err(MapError::invalid(
                "camera.yaw_deg",
                format!("must be a finite number, got {}", c.yaw_deg),
            ));
        }
        non_negative("camera.mount_height", c.mount_height)?;
        positive("camera.max_range", c.max_range)?;
        let tolerances = Tolerances {
            angular: non_negative(
                "perception.angular_tolerance_deg",
                spec.perception.angular_tolerance_deg,
            )?
            .to_radians(),
            depth: non_negative(
                "perception.depth_tolerance_m",
                spec.perception.depth_tolerance_m,
            )?,
        };
        if spec.landmark.len() < 2 {
            return Err(MapError::invalid(
                "landmark",
                format!(
                    "a map needs at least 2 landmarks, found {}",
                    spec.landmark.len()
                ),
            ));
        }
        let mut landmarks: Vec<Landmark> = Vec::with_capacity(spec.landmark.len());
        for (i, spanned) in spec.landmark.iter().enumerate() {
            let (line, column) = line_column(text, spanned.span().start);
            let at = |e: MapError| match e {
                MapError::Invalid { key, problem, .. } => MapError::Invalid {
                    key,
                    problem,
                    line: Some(line),
                    column: Some(column),
                },
                other => other,
            };
            let lm = landmark_from_spec(i, spanned.get_ref()).map_err(at)?;
            if let Some(j) = landmarks.iter().position(|o| o.id == lm.id) {
                return Err(at(MapError::invalid(
                    format!("landmark[{i}].id"),
                    format!("duplicate id \"{}\" (also landmark[{j}])", lm.id),
                )));
            }
            for (j, other) in landmarks.iter().enumerate() {
                let d = parry2d_f64::query::distance(
                    &Pose::identity(),
                    lm.footprint.shape(),
                    &Pose::identity(),
                    other.footprint.shape(),
                )
                .map(|d| d.distance)
                .unwrap_or(0.0);
                if d <= 1e-9 {
                    let how = if overlaps(&lm.footprint, &other.footprint) {
                        "overlaps"
                    } else {
                        "touches"
                    };
                    return Err(at(MapError::invalid(
                        format!("landmark[{i}]"),
                        format!(
                            "footprint of \"{}\" {how} the footprint of \"{}\" (landmark[{j}]); footprints must be apart",
                            lm.id, other.id
                        ),
                    )));
                }
            }
            landmarks.push(lm);
        }
        let bounds = match &spec.bounds {
            Some(b) => {
                if !(within_reach(&b.min) && within_reach(&b.max))
                    || b.min[0] >= b.max[0]
                    || b.min[1] >= b.max[1]
                {
                    return Err(MapError::invalid(
                        "bounds",
                        format!(
                            "min {:?} must be below max {:?} in x and y, all finite and within ±{MAX_COORDINATE_M:e} m",
                            b.min, b.max
                        ),
                    ));
                }
                let bounds = Bounds {
                    min: Point2::new(b.min[0], b.min[1]),
                    max: Point2::new(b.max[0], b.max[1]),
                };
                for (i, l) in landmarks.iter().enumerate() {
                    if l.footprint.vertices().iter().any(|v| !bounds.contains(*v)) {
                        return Err(MapError::invalid(
                            "bounds",
                            format!("landmark[{i}] (\"{}\") is not inside the bounds", l.id),
                        ));
                    }
                }
                bounds
            }
            None => default_bounds(&landmarks),
        };
        let n = landmarks.len();
        let pairs = (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .collect();
        Ok(Map {
            name: spec.name.clone(),
            robot_radius,
            camera: Camera::from_spec(c),
            tolerances,
            bounds,
            relations: spec.perception.relations,
            landmarks,
            pairs,
            source: text.to_owned(),
        })
    }
}

/// True when the footprints interpenetrate (rather than only touch).
fn overlaps(a: &Footprint, b: &Footprint) -> bool {
    match parry2d_f64::query::contact(
        &Pose::identity(),
        a.shape(),
        &Pose::identity(),
        b.shape(),
        0.0,
    ) {
        Ok(Some(c)) => c.dist < -1e-9,
        _ => true,
    }
}

/// The margin around the landmarks when a map gives no bounds: the larger of 2 m and half
/// the larger side of the landmarks' bounding box.
fn default_bounds(landmarks: &[Landmark]) -> Bounds {
    let (mut min, mut max) = (
        Point2::new(f64::INFINITY, f64::INFINITY),
        Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for v in landmarks.iter().flat_map(|l| l.footprint.vertices()) {
        min = min.inf(v);
        max = max.sup(v);
    }
    let margin = (0.5 * (max.x - min.x).max(max.y - min.y)).max(2.0);
    Bounds {
        min: min - Vector2::repeat(margin),
        max: max + Vector2::repeat(margin),
    }
}

fn landmark_from_spec(i: usize, s: &LandmarkSpec) -> Result<Landmark, MapError> {
    let key = |k: &str| format!("landmark[{i}].{k}");
    if s.id.is_empty()
        || !s
            .id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(MapError::invalid(
            key("id"),
            format!(
                "\"{}\" is not a valid id: use letters, digits, '_' or '-'",
                s.id
            ),
        ));
    }
    if !(s.height.is_finite() && s.height > 0.0) {
        return Err(MapError::invalid(
            key("height"),
            format!("must be a positive number, got {}", s.height),
        ));
    }
    let color = match &s.color {
        None => None,
        Some(text) => Some(parse_color(text).ok_or_else(|| {
            MapError::invalid(
                key("color"),
                format!("\"{text}\" is not a colour of the form \"#rrggbb\""),
            )
        })?),
    };
    let footprint = match (&s.polygon, s.center, s.size) {
        (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
            return Err(MapError::invalid(
                key("polygon"),
                "give either polygon, or center and size, not both",
            ));
        }
        (Some(_), None, None) if s.yaw_deg.is_some() => {
            return Err(MapError::invalid(
                key("yaw_deg"),
                "yaw_deg goes with center and size, not with polygon",
            ));
        }
        (Some(poly), None, None) => {
            if !poly.iter().all(within_reach) {
                return Err(MapError::invalid(
                    key("polygon"),
                    format!("vertices must be finite and within ±{MAX_COORDINATE_M:e} m"),
                ));
            }
            let pts: Vec<Point2<f64>> = poly.iter().map(|[x, y]| Point2::new(*x, *y)).collect();
            Footprint::from_convex_points(&pts)
                .map_err(|p| MapError::invalid(key("polygon"), p.to_string()))?
        }
        (None, Some(center), Some(size)) => {
            if !within_reach(&center) {
                return Err(MapError::invalid(
                    key("center"),
                    format!("must be finite and within ±{MAX_COORDINATE_M:e} m, got {center:?}"),
                ));
            }
            if !(size
                .iter()
                .all(|v| v.is_finite() && *v > 0.0 && *v <= MAX_COORDINATE_M))
            {
                return Err(MapError::invalid(
                    key("size"),
                    format!(
                        "width and depth must be positive and at most {MAX_COORDINATE_M:e} m, got {size:?}"
                    ),
                ));
            }
            let yaw = s.yaw_deg.unwrap_or(0.0);
            if !yaw.is_finite() {
                return Err(MapError::invalid(
                    key("yaw_deg"),
                    format!("must be finite, got {yaw}"),
                ));
            }
            Footprint::from_box(
                Point2::new(center[0], center[1]),
                Vector2::new(size[0], size[1]),
                yaw.to_radians(),
            )
            .map_err(|p| MapError::invalid(key("size"), p.to_string()))?
        }
        (None, None, _) => {
            return Err(MapError::invalid(
                key("center"),
                "missing: give center and size, or polygon",
            ));
        }
        (None, Some(_), None) => {
            return Err(MapError::invalid(
                key("size"),
                "missing: a box needs center and size",
            ));
        }
    };
    Ok(Landmark {
        id: s.id.clone(),
        name: s.name.clone(),
        color,
        footprint,
        height: s.height,
    })
}

/// The largest coordinate or size a map may give, m: beyond it `f64` cannot resolve the
/// millimetres the geometry needs (and no robot drives a thousand kilometres in one room).
pub const MAX_COORDINATE_M: f64 = 1.0e6;

fn within_reach(p: &[f64; 2]) -> bool {
    p.iter()
        .all(|v| v.is_finite() && v.abs() <= MAX_COORDINATE_M)
}

fn parse_color(text: &str) -> Option<[u8; 3]> {
    let hex = text.strip_prefix('#')?;
    if hex.len() != 6 || !hex.chars().all(|c| c.is_ascii_hexdigit()) {
        return None;
    }
    let byte = |k: usize| u8::from_str_radix(&hex[k..k + 2], 16).ok();
    Some([byte(0)?, byte(2)?, byte(4)?])
}

fn parse_error(text: &str, e: &toml::de::Error) -> MapError {
    let (line, column) = match e.span() {
        Some(span) => {
            let (l, c) = line_column(text, span.start);
            (Some(l), Some(c))
        }
        None => (None, None),
    };
    let message = e.message().split_whitespace().collect::<Vec<_>>().join(" ");
    MapError::Parse {
        message,
        line,
        column,
    }
}

/// 1-based line and column (in characters) of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..text.floor_char_boundary(offset)];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |s| s.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    /// A map built from values is the map its TOML gives, and its source parses back to it.
    #[test]
    fn a_map_from_values_is_the_map_of_its_text() {
        let spec: MapSpec = toml::from_str(crate::THREE_BOXES_TOML).expect("spec");
        let from_values = Map::from_spec(&spec).expect("valid");
        let from_text = Map::from_toml(crate::THREE_BOXES_TOML).expect("valid");
        let again = Map::from_toml(from_values.source()).expect("its source parses");
        for m in [&from_values, &again] {
            assert_eq!(m.pairs(), from_text.pairs());
            assert_eq!(m.name, from_text.name);
            assert_eq!(m.bounds, from_text.bounds);
            let ids = |m: &Map| {
                m.landmarks()
                    .iter()
                    .map(|l| l.id.clone())
                    .collect::<Vec<_>>()
            };
            assert_eq!(ids(m), ids(&from_text));
            for (a, b) in m.landmarks().iter().zip(from_text.landmarks()) {
                assert_eq!(a.footprint.vertices(), b.footprint.vertices());
            }
        }
        let mut bad = spec;
        bad.robot.radius = -1.0;
        assert!(Map::from_spec(&bad).is_err());
    }

    use super::*;

    const TWO: &str = r#"
name = "t"
[[landmark]]
id = "a"
center = [0.0, 0.0]
size = [1.0, 1.0]
height = 0.5
[[landmark]]
id = "b"
center = [3.0, 0.0]
size = [1.0, 1.0]
height = 0.5
"#;

    #[test]
    fn defaults_fill_missing_sections() {
        let m = Map::from_toml(TWO).expect("valid");
        assert_eq!(m.robot_radius, 0.25);
        assert_eq!(m.camera.width, 640);
        assert!((m.tolerances.angular - 1.0_f64.to_radians()).abs() < 1e-15);
        assert_eq!(m.pairs(), &[(0, 1)]);
        assert!((m.bounds.min.x + 2.5).abs() < 1e-12 && (m.bounds.max.x - 5.5).abs() < 1e-12);
    }

    #[test]
    fn unknown_key_names_key_line_and_column() {
        let text = TWO.replace(
            "height = 0.5\n[[landmark]]\nid = \"b\"",
            "hieght = 0.5\n[[landmark]]\nid = \"b\"",
        );
        let e = Map::from_toml(&text).expect_err("misspelled");
        let msg = e.to_string();
        assert!(msg.contains("hieght"), "{msg}");
        assert!(msg.starts_with("line 7, column 1"), "{msg}");
    }

    #[test]
    fn overlapping_and_touching_are_rejected() {
        let overlap = TWO.replace("[3.0, 0.0]", "[0.5, 0.0]");
        assert!(
            Map::from_toml(&overlap)
                .expect_err("overlap")
                .to_string()
                .contains("overlaps")
        );
        let touch = TWO.replace("[3.0, 0.0]", "[1.0, 0.0]");
        assert!(
            Map::from_toml(&touch)
                .expect_err("touch")
                .to_string()
                .contains("touches")
        );
    }

    #[test]
    fn bad_values_name_their_key() {
        let cases = [
            (TWO.replace("id = \"b\"", "id = \"a\""), "duplicate id"),
            (
                TWO.replace(
                    "size = [1.0, 1.0]\nheight = 0.5\n[[landmark]]",
                    "size = [0.0, 1.0]\nheight = 0.5\n[[landmark]]",
                ),
                "landmark[0].size",
            ),
            (
                TWO.replace("[3.0, 0.0]", "[nan, 0.0]"),
                "landmark[1].center",
            ),
            (
                TWO.split("[[landmark]]\nid = \"b\"")
                    .next()
                    .unwrap_or_default()
                    .to_owned(),
                "at least 2 landmarks",
            ),
        ];
        for (text, want) in cases {
            let msg = Map::from_toml(&text).expect_err(want).to_string();
            assert!(msg.contains(want), "{msg} should mention {want}");
        }
    }
}
