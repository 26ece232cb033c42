//! Properties of derived regions: point location agrees with observation, areas add up to the
//! bounds, and neighbouring regions differ only by steps of the ROC neighbourhood.

use nalgebra::Point2;
use proptest::prelude::*;
use roc_core::neighbourhood::occlusion_reachable_through_bands;
use roc_core::synthetic::random_boxes_map;
use roc_core::{DeriveOptions, Location, Map, QualitativeMap, THREE_BOXES_TOML, View, observe};

/// The paper's full signature: these are properties of its regions (the observable ones have
/// their own tests in `observable.rs`).
fn derive(map: Map) -> QualitativeMap {
    let options = DeriveOptions {
        relations: Some(roc_core::RelationModel::Full),
        ..DeriveOptions::default()
    };
    QualitativeMap::derive_with(map, options).expect("derive")
}

fn maps() -> Vec<QualitativeMap> {
    let mut all = vec![derive(Map::from_toml(THREE_BOXES_TOML).expect("embedded"))];
    all.extend((0..3).map(|seed| derive(random_boxes_map(3 + seed as usize, seed))));
    all
}

#[test]
fn areas_of_regions_and_footprints_equal_the_bounds() {
    for q in maps() {
        let map = q.map();
        let regions: f64 = q.regions().iter().map(|r| r.area).sum();
        let inside_cells =
            q.cell_regions().filter(Option::is_none).count() as f64 * q.grid().hx * q.grid().hy;
        // Exact by construction: every cell is in one region or one footprint.
        assert!((regions + inside_cells - map.bounds.area()).abs() < 1e-6 * map.bounds.area());
        // Against the true footprint areas: within the documented error, perimeter × h.
        let footprints: f64 = map.landmarks().iter().map(|l| l.footprint.area()).sum();
        let perimeter: f64 = map
            .landmarks()
            .iter()
            .flat_map(|l| l.footprint.edges().map(|(a, b)| (b - a).norm()))
            .sum();
        let error = (regions + footprints - map.bounds.area()).abs();
        assert!(
            error <= perimeter * q.options().resolution,
            "{}: area error {error} m²",
            map.name
        );
    }
}

/// Mapped regions and the regions they touch. (Between two negligible slivers next to a
/// footprint, where lines of sight converge, sampling can step over a relation that holds
/// only in a sliver thinner than a cell; the 1 mm path test in `oracle.rs` holds the
/// relations themselves to the diagram everywhere.)
#[test]
fn directly_neighbouring_regions_differ_only_by_roc_neighbourhood_steps() {
    for q in maps() {
        for r in q.mapped_regions() {
            for n in r.neighbours.iter().filter(|n| n.direct) {
                let other = &q.regions()[n.region];
                for (k, (a, b)) in r.signature.iter().zip(&other.signature).enumerate() {
                    assert!(
                        occlusion_reachable_through_bands(a.occlusion, b.occlusion),
                        "{}: {} and {} differ at pair {k} by {:?} -> {:?}",
                        q.map().name,
                        r.id,
                        other.id,
                        a.occlusion,
                        b.occlusion
                    );
                }
            }
        }
    }
}

#[test]
fn mapped_regions_hold_the_robot_and_label_points_locate_home() {
    for q in maps() {
        assert!(!q.mapped_regions().is_empty());
        for (k, r) in q.mapped_regions().iter().enumerate() {
            assert!(r.inscribed_radius >= q.map().robot_radius);
            assert_eq!(q.locate(r.label_point), Location::Mapped(k), "{}", r.id);
            assert!(
                r.neighbours
                    .iter()
                    .all(|n| n.shared_length > 0.0 && n.region < q.mapped_regions().len())
            );
            assert!(r.outline().len() >= 3);
        }
        for r in &q.regions()[q.mapped_regions().len()..] {
            assert!(r.inscribed_radius < q.map().robot_radius);
        }
    }
}

#[test]
fn three_box_map_has_the_papers_kind_of_regions() {
    let q = derive(Map::from_toml(THREE_BOXES_TOML).expect("embedded"));
    let rules: Vec<String> = q
        .mapped_regions()
        .iter()
        .flat_map(|r| r.rule(q.map()))
        .collect();
    // Regions of the paper's kinds exist: all-DC, partial and total occlusion.
    assert!(rules.iter().any(|s| s.starts_with("PartiallyOccludesPO")));
    assert!(rules.iter().any(|s| s.starts_with("TotallyOccludes")));
    assert!(
        q.mapped_regions().len() >= 20,
        "{} mapped regions",
        q.mapped_regions().len()
    );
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
    #![proptest_config(ProptestConfig { cases: cases(2000), ..ProptestConfig::default() })]
    #[test]
    fn locate_and_observe_agree(u in 0.0f64..1.0, v in 0.0f64..1.0) {
        thread_local! {
            static Q: QualitativeMap = derive(Map::from_toml(THREE_BOXES_TOML).expect("embedded"));
        }
        Q.with(|q| {
            let b = q.map().bounds;
            let p = Point2::new(b.min.x + u * b.width(), b.min.y + v * b.height());
            match (q.locate(p), observe(q.map(), p)) {
                (Location::Mapped(r) | Location::Negligible(Some(r)), View::Relations(rels)) => {
                    prop_assert_eq!(&q.regions()[r].signature, &rels);
                }
                (Location::Negligible(None), View::Relations(_)) => {}
                (Location::Inside(k), View::Inside(k2)) => prop_assert_eq!(k, k2),
                (loc, view) => prop_assert!(false, "locate {:?} but observe {:?}", loc, view),
            }
            Ok(())
        })?;
    }
}
