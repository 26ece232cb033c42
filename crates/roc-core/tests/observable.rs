//! Observable regions: co-observability held to an oracle that shares no code with it
//! (vertex bearings with `f64::atan2`, the span of all vertices of both footprints), and the
//! derived map's invariants: no slivers, areas summing to the free area, rules with
//! alternatives, and `full` unchanged.

use std::f64::consts::PI;
use std::sync::LazyLock;

use nalgebra::Point2;
use proptest::prelude::*;
use roc_core::synthetic::random_map_at_density;
use roc_core::{
    DeriveOptions, Location, Map, ObservableView, QualitativeMap, RelationModel, observe_observable,
};

fn observable(mut map: Map) -> Map {
    map.relations = RelationModel::Observable;
    map
}

fn shipped(name: &str) -> Map {
    let path = format!("{}/../../maps/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Map::from_toml(&std::fs::read_to_string(path).expect("shipped map")).expect("valid")
}

static ROOM: LazyLock<QualitativeMap> =
    LazyLock::new(|| QualitativeMap::derive(shipped("room_6")).expect("derive"));
static RANDOM_10: LazyLock<QualitativeMap> = LazyLock::new(|| {
    QualitativeMap::derive(observable(random_map_at_density(10, 6.5, 3))).expect("derive")
});

/// Oracle: the smallest arc holding every vertex direction of both footprints, seen from
/// `p`, and both centroids within range. `None` within 1e-9 of either threshold.
fn oracle_co_observable(map: &Map, a: usize, b: usize, p: Point2<f64>) -> Option<bool> {
    let lm = map.landmarks();
    let range = map.camera.max_range;
    let mut margin = f64::INFINITY;
    let mut in_range = true;
    for k in [a, b] {
        let d = (lm[k].footprint.centroid() - p).norm();
        margin = margin.min((d - range).abs());
        in_range &= d <= range;
    }
    let mut angles: Vec<f64> = [a, b]
        .iter()
        .flat_map(|&k| lm[k].footprint.vertices().iter())
        .map(|v| (v.y - p.y).atan2(v.x - p.x))
        .collect();
    angles.sort_by(f64::total_cmp);
    // The smallest covering arc is the circle less the largest gap between directions.
    let mut gap: f64 = angles[0] + 2.0 * PI - angles[angles.len() - 1];
    for w in angles.windows(2) {
        gap = gap.max(w[1] - w[0]);
    }
    let span = 2.0 * PI - gap;
    margin = margin.min((span - map.camera.hfov).abs());
    (margin > 1e-9).then_some(in_range && span <= map.camera.hfov)
}

/// Cases of a property test: `fast` by default (what CI runs), ten times as many with
/// `PQS_DEEP_TESTS=1` (the deep run).
fn cases(fast: u32) -> u32 {
    // Set to anything but empty or `0`: `PQS_DEEP_TESTS=0` is a fast run, as a user reads it.
    if std::env::var("PQS_DEEP_TESTS").is_ok_and(|v| !v.is_empty() && v != "0") {
        fast * 10
    } else {
        fast
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(400), ..ProptestConfig::default() })]
    #[test]
    fn co_observability_agrees_with_the_oracle(u in 0.0f64..1.0, v in 0.0f64..1.0, range in 2.0f64..12.0) {
        let mut map = observable(random_map_at_density(6, 6.5, 11));
        map.camera.max_range = range;
        let b = map.bounds;
        let p = Point2::new(b.min.x + u * b.width(), b.min.y + v * b.height());
        if let ObservableView::Relations { pairs, in_range } = observe_observable(&map, p) {
            for (k, &(a, c)) in map.pairs().iter().enumerate() {
                if let Some(want) = oracle_co_observable(&map, a, c, p) {
                    prop_assert_eq!(pairs[k].is_some(), want, "pair {:?} at {:?}", (a, c), p);
                }
            }
            for &k in &in_range {
                prop_assert!((map.landmarks()[k].footprint.centroid() - p).norm() <= range);
            }
        }
    }

    #[test]
    fn every_free_point_is_in_a_mapped_region(u in 0.0f64..1.0, v in 0.0f64..1.0) {
        for q in [&*ROOM, &*RANDOM_10] {
            let b = q.map().bounds;
            let p = Point2::new(b.min.x + u * b.width(), b.min.y + v * b.height());
            match q.locate(p) {
                Location::Mapped(_) | Location::Inside(_) => {}
                other => prop_assert!(false, "{:?} at {:?}", other, p),
            }
        }
    }
}

#[test]
fn no_slivers_and_areas_sum_to_the_free_area() {
    for q in [&*ROOM, &*RANDOM_10] {
        assert_eq!(
            q.regions().len(),
            q.mapped_regions().len(),
            "no negligible region left"
        );
        let c = q.coverage();
        let sum: f64 = q.mapped_regions().iter().map(|r| r.area).sum();
        assert!(
            (sum - c.free_area).abs() < 1e-6 * c.free_area,
            "{sum} vs {}",
            c.free_area
        );
        assert!((c.mapped_share() - 1.0).abs() < 1e-12);
        for r in q.mapped_regions() {
            assert!(
                r.inscribed_radius >= q.map().robot_radius,
                "{} is a sliver",
                r.id
            );
        }
    }
}

#[test]
fn rules_list_only_co_observable_pairs_with_their_own_relation_first() {
    let q = &*ROOM;
    let map = q.map();
    let mut with_alternatives = 0;
    for r in q.mapped_regions() {
        let ObservableView::Relations { pairs, .. } = observe_observable(map, r.label_point) else {
            panic!("label point inside a footprint");
        };
        for p in &r.rule {
            assert_eq!(r.signature[p.pair], p.relations[0]);
            with_alternatives += usize::from(p.relations.len() > 1);
        }
        // The label point lies in the region's core more often than not; where it does, its
        // co-observable pairs are the rule's.
        let seen: Vec<usize> = (0..pairs.len()).filter(|&k| pairs[k].is_some()).collect();
        let rule: Vec<usize> = r.rule.iter().map(|p| p.pair).collect();
        if seen == rule {
            for p in &r.rule {
                assert!(p.relations.contains(&pairs[p.pair].expect("seen")));
            }
        }
    }
    assert!(with_alternatives > 0, "absorbed slivers add alternatives");
}

#[test]
fn resolution_holds_up_on_the_shipped_maps() {
    // At least 15 regions on the three-box map and 3 per landmark on the room.
    let mut three = Map::from_toml(roc_core::THREE_BOXES_TOML).expect("embedded");
    three.relations = RelationModel::Observable;
    let q3 = QualitativeMap::derive(three).expect("derive");
    assert!(
        q3.mapped_regions().len() >= 15,
        "{}",
        q3.mapped_regions().len()
    );
    assert!(
        ROOM.mapped_regions().len() >= 18,
        "{}",
        ROOM.mapped_regions().len()
    );
}

#[test]
fn full_relations_keep_the_papers_three_box_regions() {
    let full = QualitativeMap::derive_with(
        Map::from_toml(roc_core::THREE_BOXES_TOML).expect("embedded"),
        DeriveOptions {
            relations: Some(RelationModel::Full),
            ..DeriveOptions::default()
        },
    )
    .expect("derive");
    assert_eq!(full.relations(), RelationModel::Full);
    assert_eq!(full.mapped_regions().len(), 25);
    assert!(full.mapped_regions().iter().all(|r| r.rule.len() == 3));
}

#[test]
fn an_override_is_written_into_the_map_text() {
    let q = QualitativeMap::derive_with(
        Map::from_toml(roc_core::THREE_BOXES_TOML).expect("embedded"),
        DeriveOptions {
            relations: Some(RelationModel::Observable),
            ..DeriveOptions::default()
        },
    )
    .expect("derive");
    let again = Map::from_toml(q.map().source()).expect("the rewritten text parses");
    assert_eq!(again.relations, RelationModel::Observable);
}

/// Across a boundary of two observable regions, every pair co-observable on both sides
/// changes its occlusion relation by steps of the ROC neighbourhood (through the tolerance
/// bands), between some allowed relation on each side: absorbed slivers carry the relations
/// of the bands they were.
#[test]
fn neighbouring_observable_regions_differ_by_roc_neighbourhood_steps() {
    use roc_core::neighbourhood::occlusion_reachable_through_bands;
    for q in [&*ROOM, &*RANDOM_10] {
        let regions = q.mapped_regions();
        for r in regions {
            for n in r.neighbours.iter().filter(|n| n.direct) {
                let other = &regions[n.region];
                for a in &r.rule {
                    let Some(b) = other.rule.iter().find(|b| b.pair == a.pair) else {
                        continue;
                    };
                    let close = a.relations.iter().any(|x| {
                        b.relations
                            .iter()
                            .any(|y| occlusion_reachable_through_bands(x.occlusion, y.occlusion))
                    });
                    assert!(
                        close,
                        "{}: {} and {} at pair {}: {:?} vs {:?}",
                        q.map().name,
                        r.id,
                        other.id,
                        a.pair,
                        a.relations,
                        b.relations
                    );
                }
            }
        }
    }
}

/// Regression: `map info --json` gave each region's outer loop only, 13 % above the area of a
/// warehouse region holding footprints; its holes are now given too.
#[test]
fn outline_less_holes_is_the_area() {
    let shoelace = |p: &[Point2<f64>]| {
        let n = p.len();
        (0..n)
            .map(|k| p[k].x * p[(k + 1) % n].y - p[(k + 1) % n].x * p[k].y)
            .sum::<f64>()
            / 2.0
    };
    let mut with_holes = 0;
    for q in [&*ROOM, &*RANDOM_10] {
        for r in q.regions() {
            let holes: Vec<&[Point2<f64>]> = r.holes().collect();
            with_holes += usize::from(!holes.is_empty());
            let area = shoelace(r.outline()) - holes.iter().map(|h| shoelace(h).abs()).sum::<f64>();
            assert!(
                (area - r.area).abs() <= 0.01 * r.area,
                "{}: {area} vs {}",
                r.id,
                r.area
            );
        }
    }
    assert!(with_holes > 0, "some region holds a footprint");
}

/// Regression: regions with the same rule but different relation codes (a hidden body's side,
/// or the same alternatives in another order) were not listed as aliases of each other.
#[test]
fn aliases_are_exactly_the_regions_with_the_same_predicates() {
    let two_boxes = QualitativeMap::derive(shipped("two_boxes")).expect("derive");
    for q in [&two_boxes, &*ROOM, &*RANDOM_10] {
        let key = |r: &roc_core::Region| {
            let mut k: Vec<_> = r.predicates().iter().map(|p| p.slot_code()).collect();
            k.sort_unstable();
            k
        };
        let mapped = q.mapped_regions();
        for (i, a) in mapped.iter().enumerate() {
            for (j, b) in mapped.iter().enumerate().filter(|&(j, _)| j != i) {
                assert_eq!(
                    a.aliases.contains(&j),
                    key(a) == key(b),
                    "{} / {}",
                    a.id,
                    b.id
                );
            }
        }
    }
    let id = |s: &str| {
        two_boxes
            .mapped_regions()
            .iter()
            .position(|r| r.id == s)
            .expect("id")
    };
    assert!(
        two_boxes.mapped_regions()[id("R7")]
            .aliases
            .contains(&id("R10"))
    );
}
