//! What `pqs map info`, `pqs map observe` and `pqs map locate` report (and Python's `Map`), as
//! `Serialize` types: the JSON contract for scripts. Fields are in alphabetical order, the
//! order of the JSON objects; lengths and areas are rounded to micrometres so output is
//! stable and readable.

use nalgebra::Point2;
use serde::Serialize;

use crate::observable::{ObservableView, observe_observable};
use crate::qmap::signature_text;
use crate::{Location, Map, QualitativeMap, Region, RelationModel, View, lines_of_sight, observe};

/// Rounds to micrometres.
fn round6(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

/// A point as `[x, y]`, m, rounded.
fn xy(p: Point2<f64>) -> [f64; 2] {
    [round6(p.x), round6(p.y)]
}

/// A map and its regions (`pqs map info --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapInfo {
    /// The map's bounds.
    pub bounds: BoundsInfo,
    /// How much of the free space the mapped regions cover.
    pub coverage: CoverageInfo,
    /// The landmarks, in map order.
    pub landmarks: Vec<LandmarkInfo>,
    /// The lines of sight between the landmarks' tangent points.
    pub lines_of_sight: Vec<LineOfSightInfo>,
    /// Number of mapped regions.
    pub mapped_regions: usize,
    /// The camera's range, m.
    pub max_range: f64,
    /// The map's name.
    pub name: String,
    /// Number of negligible regions.
    pub negligible_regions: usize,
    /// The mapped regions, and the negligible ones when asked for.
    pub regions: Vec<RegionInfo>,
    /// `observable` or `full`.
    pub relations: &'static str,
    /// The sampling resolution of the regions, m.
    pub resolution: f64,
}

/// The corners of the map's bounds, m.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundsInfo {
    /// Upper corner `[x, y]`.
    pub max: [f64; 2],
    /// Lower corner `[x, y]`.
    pub min: [f64; 2],
}

/// Areas of the free space, m², and the share mapped.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoverageInfo {
    /// Free space within the bounds.
    pub free_area: f64,
    /// Free space in mapped regions.
    pub mapped_area: f64,
    /// `mapped_area / free_area`.
    pub mapped_share: f64,
    /// Free space from which no pair of landmarks is in range.
    pub out_of_range_area: f64,
}

/// One landmark.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LandmarkInfo {
    /// Footprint area, m².
    pub area: f64,
    /// Footprint centroid `[x, y]`, m.
    pub centroid: [f64; 2],
    /// Colour as `#rrggbb`, when it has one.
    pub color: Option<String>,
    /// Height, m.
    pub height: f64,
    /// Id (what detections name).
    pub id: String,
    /// Name, when it has one.
    pub name: Option<String>,
    /// Footprint vertices, counter-clockwise, m.
    pub polygon: Vec<[f64; 2]>,
}

/// A line of sight between two landmarks.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LineOfSightInfo {
    /// `outer` or `inner`.
    pub kind: &'static str,
    /// The two landmarks' ids.
    pub pair: [String; 2],
    /// Its tangent points, m.
    pub tangent_points: [[f64; 2]; 2],
}

/// One region.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegionInfo {
    /// Ids of the regions merged into it (same signature, apart).
    pub aliases: Vec<String>,
    /// Area, m².
    pub area: f64,
    /// Centroid `[x, y]`, m.
    pub centroid: [f64; 2],
    /// `R…` or `N…`.
    pub id: String,
    /// Radius of the largest disc inside it, m.
    pub inscribed_radius: f64,
    /// A point inside it for its label, m.
    pub label_point: [f64; 2],
    /// Whether it can hold the robot.
    pub mapped: bool,
    /// Ids of its neighbours.
    pub neighbours: Vec<String>,
    /// Its outer boundary, counter-clockwise, m.
    pub outline: Vec<[f64; 2]>,
    /// The boundaries of its holes (footprints, regions inside it), clockwise, m: its area is
    /// the outline's less theirs.
    pub holes: Vec<Vec<[f64; 2]>>,
    /// Its rule's predicates as text.
    pub rule: Vec<String>,
    /// The boundary shared with each neighbour.
    pub shared_boundary: Vec<SharedBoundary>,
    /// Its signature as text ([`region_signature`]).
    pub signature: Vec<String>,
}

/// The boundary a region shares with one neighbour.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SharedBoundary {
    /// Whether they touch directly (not only through a negligible region).
    pub direct: bool,
    /// Length, m.
    pub length: f64,
    /// The neighbour's id.
    pub region: String,
}

/// A region's signature as text: every pair (full relations), or the pairs of its rule with
/// the region's own relation (observable relations; the others are not co-observable).
pub fn region_signature(qmap: &QualitativeMap, r: &Region) -> Vec<String> {
    let map = qmap.map();
    match qmap.relations() {
        RelationModel::Full => signature_text(map, &r.signature),
        RelationModel::Observable => r
            .rule
            .iter()
            .flat_map(|p| {
                let (i, j) = map.pairs()[p.pair];
                let (x, y) = (&map.landmarks()[i].id, &map.landmarks()[j].id);
                r.signature[p.pair].predicates(x, y)
            })
            .collect(),
    }
}

impl MapInfo {
    /// The map and its mapped regions; negligible regions too when `include_negligible` (a
    /// map can have thousands).
    pub fn new(qmap: &QualitativeMap, include_negligible: bool) -> MapInfo {
        let map = qmap.map();
        let lm = map.landmarks();
        let regions = qmap.regions();
        let id = |k: usize| regions[k].id.clone();
        let listed = if include_negligible {
            regions
        } else {
            qmap.mapped_regions()
        };
        let coverage = qmap.coverage();
        MapInfo {
            bounds: BoundsInfo {
                max: xy(map.bounds.max),
                min: xy(map.bounds.min),
            },
            coverage: CoverageInfo {
                free_area: round6(coverage.free_area),
                mapped_area: round6(coverage.mapped_area),
                mapped_share: round6(coverage.mapped_share()),
                out_of_range_area: round6(coverage.out_of_range_area),
            },
            landmarks: lm
                .iter()
                .map(|l| LandmarkInfo {
                    area: round6(l.footprint.area()),
                    centroid: xy(l.footprint.centroid()),
                    color: l.color.map(|[r, g, b]| format!("#{r:02x}{g:02x}{b:02x}")),
                    height: l.height,
                    id: l.id.clone(),
                    name: l.name.clone(),
                    polygon: l.footprint.vertices().iter().map(|v| xy(*v)).collect(),
                })
                .collect(),
            lines_of_sight: lines_of_sight(map)
                .iter()
                .map(|los| LineOfSightInfo {
                    kind: los.kind.as_str(),
                    pair: [lm[los.pair.0].id.clone(), lm[los.pair.1].id.clone()],
                    tangent_points: [xy(los.tangent_points[0]), xy(los.tangent_points[1])],
                })
                .collect(),
            mapped_regions: qmap.mapped_regions().len(),
            max_range: map.camera.max_range,
            name: map.name.clone(),
            negligible_regions: regions.len() - qmap.mapped_regions().len(),
            regions: listed
                .iter()
                .map(|r| RegionInfo {
                    aliases: r.aliases.iter().map(|&a| id(a)).collect(),
                    area: round6(r.area),
                    centroid: xy(r.centroid),
                    id: r.id.clone(),
                    inscribed_radius: round6(r.inscribed_radius),
                    label_point: xy(r.label_point),
                    mapped: r.mapped,
                    neighbours: r.neighbours.iter().map(|n| id(n.region)).collect(),
                    outline: r.outline().iter().map(|p| xy(*p)).collect(),
                    holes: r
                        .holes()
                        .map(|h| h.iter().map(|p| xy(*p)).collect())
                        .collect(),
                    rule: r.rule(map),
                    shared_boundary: r
                        .neighbours
                        .iter()
                        .map(|n| SharedBoundary {
                            direct: n.direct,
                            length: round6(n.shared_length),
                            region: id(n.region),
                        })
                        .collect(),
                    signature: region_signature(qmap, r),
                })
                .collect(),
            relations: qmap.relations().as_str(),
            resolution: qmap.options().resolution,
        }
    }
}

/// What a point sees (`pqs map observe --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PointView {
    /// The point is inside a footprint.
    Inside {
        /// The point `[x, y]`, m.
        at: [f64; 2],
        /// The landmark's id.
        inside: String,
    },
    /// The relations of every pair.
    Relations {
        /// The point `[x, y]`, m.
        at: [f64; 2],
        /// Per pair, its relations as predicates.
        pairs: Vec<PairView>,
    },
}

/// The relations of one pair seen from a point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairView {
    /// The two landmarks' ids.
    pub pair: [String; 2],
    /// Occlusion, side and depth as predicates (`PartiallyOccludesPO(a,b)`, `Left(a,b)`, …).
    pub relations: [String; 3],
    /// Whether the map's relation model reads the pair from here: always with full
    /// relations; with observable ones only where both are within range and one field of
    /// view (elsewhere `relations` is geometry no camera there sees).
    pub observed: bool,
}

impl PointView {
    /// What `at` (`[x, y]`, m) sees on `map`.
    pub fn at(map: &Map, at: [f64; 2]) -> PointView {
        let lm = map.landmarks();
        let p = Point2::new(at[0], at[1]);
        match observe(map, p) {
            View::Inside(k) => PointView::Inside {
                at,
                inside: lm[k].id.clone(),
            },
            View::Relations(rels) => {
                let observed: Vec<bool> = match (map.relations, observe_observable(map, p)) {
                    (RelationModel::Observable, ObservableView::Relations { pairs, .. }) => {
                        pairs.iter().map(Option::is_some).collect()
                    }
                    _ => vec![true; rels.len()],
                };
                PointView::Relations {
                    at,
                    pairs: map
                        .pairs()
                        .iter()
                        .zip(&rels)
                        .zip(observed)
                        .map(|((&(i, j), rel), observed)| PairView {
                            pair: [lm[i].id.clone(), lm[j].id.clone()],
                            relations: rel.predicates(&lm[i].id, &lm[j].id),
                            observed,
                        })
                        .collect(),
                }
            }
        }
    }
}

/// Which region a point is in (`pqs map locate --json`); `region` is null outside the mapped
/// regions, and `reason` says why.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PointLocation {
    /// In a mapped region.
    Mapped {
        /// The point `[x, y]`, m.
        at: [f64; 2],
        /// The region's id.
        region: String,
    },
    /// In a negligible region.
    Negligible {
        /// The point `[x, y]`, m.
        at: [f64; 2],
        /// The negligible region's id (none for a sliver thinner than a cell).
        negligible_region: Option<String>,
        /// `negligible`.
        reason: &'static str,
        /// Always null.
        region: Option<String>,
    },
    /// Inside a landmark's footprint.
    Inside {
        /// The point `[x, y]`, m.
        at: [f64; 2],
        /// The landmark's id.
        landmark: String,
        /// `inside`.
        reason: &'static str,
        /// Always null.
        region: Option<String>,
    },
    /// Outside the bounds.
    Outside {
        /// The point `[x, y]`, m.
        at: [f64; 2],
        /// `outside`.
        reason: &'static str,
        /// Always null.
        region: Option<String>,
    },
}

impl PointLocation {
    /// Where `at` (`[x, y]`, m) is on `qmap`.
    pub fn at(qmap: &QualitativeMap, at: [f64; 2]) -> PointLocation {
        let regions = qmap.regions();
        match qmap.locate(Point2::new(at[0], at[1])) {
            Location::Mapped(r) => PointLocation::Mapped {
                at,
                region: regions[r].id.clone(),
            },
            Location::Negligible(r) => PointLocation::Negligible {
                at,
                negligible_region: r.map(|r| regions[r].id.clone()),
                reason: "negligible",
                region: None,
            },
            Location::Inside(k) => PointLocation::Inside {
                at,
                landmark: qmap.map().landmarks()[k].id.clone(),
                reason: "inside",
                region: None,
            },
            Location::Outside => PointLocation::Outside {
                at,
                reason: "outside",
                region: None,
            },
        }
    }
}
