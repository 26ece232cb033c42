//! The JSON shapes of `pqs map …` (a stable contract for scripts).

use roc_core::{
    Location, Map, QualitativeMap, RelationModel, View, lines_of_sight, observe,
    qmap::signature_text,
};
use serde_json::{Value, json};

fn xy(p: nalgebra::Point2<f64>) -> Value {
    json!([round6(p.x), round6(p.y)])
}

/// Rounds to micrometres so JSON output is stable and readable.
fn round6(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

/// A region's signature as text: every pair (full relations), or the pairs of its rule with
/// the region's own relation (observable relations; the others are not co-observable).
fn region_signature(qmap: &QualitativeMap, r: &roc_core::Region) -> Vec<String> {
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

/// `pqs map info --json`; negligible regions only when asked (a map can have thousands).
pub fn info(qmap: &QualitativeMap, include_negligible: bool) -> Value {
    let map = qmap.map();
    let lm = map.landmarks();
    let landmarks: Vec<Value> = lm
        .iter()
        .map(|l| {
            json!({
                "id": l.id,
                "name": l.name,
                "color": l.color.map(|[r, g, b]| format!("#{r:02x}{g:02x}{b:02x}")),
                "centroid": xy(l.footprint.centroid()),
                "polygon": l.footprint.vertices().iter().map(|v| xy(*v)).collect::<Vec<_>>(),
                "area": round6(l.footprint.area()),
                "height": l.height,
            })
        })
        .collect();
    let lines: Vec<Value> = lines_of_sight(map)
        .iter()
        .map(|los| {
            json!({
                "pair": [lm[los.pair.0].id, lm[los.pair.1].id],
                "kind": los.kind.as_str(),
                "tangent_points": [xy(los.tangent_points[0]), xy(los.tangent_points[1])],
            })
        })
        .collect();
    let regions = qmap.regions();
    let coverage = qmap.coverage();
    let listed = if include_negligible {
        regions
    } else {
        qmap.mapped_regions()
    };
    let regions_json: Vec<Value> = listed
        .iter()
        .map(|r| {
            json!({
                "id": r.id,
                "mapped": r.mapped,
                "area": round6(r.area),
                "centroid": xy(r.centroid),
                "label_point": xy(r.label_point),
                "inscribed_radius": round6(r.inscribed_radius),
                "rule": r.rule(map),
                "signature": region_signature(qmap, r),
                "neighbours": r.neighbours.iter().map(|n| regions[n.region].id.clone()).collect::<Vec<_>>(),
                "shared_boundary": r.neighbours.iter().map(|n| json!({
                    "region": regions[n.region].id, "length": round6(n.shared_length), "direct": n.direct,
                })).collect::<Vec<_>>(),
                "aliases": r.aliases.iter().map(|&a| regions[a].id.clone()).collect::<Vec<_>>(),
                "outline": r.outline().iter().map(|p| xy(*p)).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "name": map.name,
        "bounds": {"min": xy(map.bounds.min), "max": xy(map.bounds.max)},
        "resolution": qmap.options().resolution,
        "landmarks": landmarks,
        "lines_of_sight": lines,
        "relations": qmap.relations().as_str(),
        "max_range": map.camera.max_range,
        "coverage": {
            "free_area": round6(coverage.free_area),
            "mapped_area": round6(coverage.mapped_area),
            "mapped_share": round6(coverage.mapped_share()),
            "out_of_range_area": round6(coverage.out_of_range_area),
        },
        "mapped_regions": qmap.mapped_regions().len(),
        "negligible_regions": regions.len() - qmap.mapped_regions().len(),
        "regions": regions_json,
    })
}

/// One point of `pqs map observe --json`.
pub fn observation(map: &Map, at: [f64; 2]) -> Value {
    let p = nalgebra::Point2::new(at[0], at[1]);
    match observe(map, p) {
        View::Inside(k) => json!({"at": at, "inside": map.landmarks()[k].id}),
        View::Relations(rels) => {
            let lm = map.landmarks();
            let pairs: Vec<Value> = map
                .pairs()
                .iter()
                .zip(&rels)
                .map(|(&(i, j), rel)| json!({"pair": [lm[i].id, lm[j].id], "relations": rel.predicates(&lm[i].id, &lm[j].id)}))
                .collect();
            json!({"at": at, "pairs": pairs})
        }
    }
}

/// One point of `pqs map locate --json`.
pub fn location(qmap: &QualitativeMap, at: [f64; 2]) -> Value {
    let p = nalgebra::Point2::new(at[0], at[1]);
    let map = qmap.map();
    match qmap.locate(p) {
        Location::Mapped(r) => json!({"at": at, "region": qmap.regions()[r].id}),
        Location::Negligible(r) => json!({
            "at": at, "region": null, "reason": "negligible",
            "negligible_region": r.map(|r| qmap.regions()[r].id.clone()),
        }),
        Location::Inside(k) => {
            json!({"at": at, "region": null, "reason": "inside", "landmark": map.landmarks()[k].id})
        }
        Location::Outside => json!({"at": at, "region": null, "reason": "outside"}),
    }
}

/// The rule text of a signature, for text output.
pub fn rule_line(map: &Map, signature: &[roc_core::PairRelation]) -> String {
    signature_text(map, signature).join(" \u{2227} ")
}
