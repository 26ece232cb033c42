//! The planned tour: it keeps clear of footprints and walls and visits every mapped region.

use std::io::Cursor;

use pqs_log::LogWriter;
use pqs_sim::motion::distance_to_footprint;
use pqs_sim::route::plan_route;
use pqs_sim::{ROUTE_MARGIN_M, RouteKind, SimOptions, simulate};
use roc_core::{Map, QualitativeMap, THREE_BOXES_TOML};

fn shipped(name: &str) -> QualitativeMap {
    let path = format!("{}/../../maps/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let map = Map::from_toml(&std::fs::read_to_string(path).expect("map")).expect("valid");
    QualitativeMap::derive(map).expect("derive")
}

#[test]
fn the_tour_of_the_three_box_map_visits_every_mapped_region() {
    let qmap = QualitativeMap::derive(Map::from_toml(THREE_BOXES_TOML).expect("map")).expect("q");
    let options = SimOptions {
        seed: 5,
        // The 70-m lap with its look-arounds takes about 500 s.
        duration: 600.0,
        route: RouteKind::Tour,
        ..SimOptions::default()
    };
    let writer = LogWriter::new(Cursor::new(Vec::new()), "test").expect("writer");
    let (_, summary) = simulate(&qmap, &options, writer, |_| {}).expect("simulate");
    assert_eq!(summary.regions_unreachable, Some(0));
    assert_eq!(
        summary.regions_visited,
        qmap.mapped_regions().len(),
        "{summary:?}"
    );
}

#[test]
fn the_tour_of_the_observable_room_visits_every_region_it_planned() {
    let qmap = shipped("room_6");
    let options = SimOptions {
        seed: 5,
        duration: 900.0,
        route: RouteKind::Tour,
        ..SimOptions::default()
    };
    let writer = LogWriter::new(Cursor::new(Vec::new()), "test").expect("writer");
    let (_, summary) = simulate(&qmap, &options, writer, |_| {}).expect("simulate");
    let unreachable = summary.regions_unreachable.expect("a planned route");
    assert_eq!(
        summary.regions_visited + unreachable,
        qmap.mapped_regions().len(),
        "{summary:?}"
    );
}

#[test]
fn tours_keep_their_clearance_and_plan_nearly_every_region_of_the_shipped_maps() {
    for name in ["two_boxes", "room_6", "warehouse_24"] {
        let qmap = shipped(name);
        let map = qmap.map();
        let route = plan_route(&qmap, map.robot_radius + ROUTE_MARGIN_M).expect("a route");
        let mapped = qmap.mapped_regions().len();
        assert_eq!(route.planned_regions + route.unreachable_regions, mapped);
        // Regions with no free cell at the clearance (too tight to drive into): at most 1 in 25.
        assert!(
            route.unreachable_regions * 25 <= mapped,
            "{name}: {route:?}"
        );
        let n = route.path.len();
        for k in 0..n {
            let (a, b) = (route.path[k], route.path[(k + 1) % n]);
            for t in 0..=10 {
                let p = a + (b - a) * (t as f64 / 10.0);
                for l in map.landmarks() {
                    // Cell centres keep the clearance; a segment between them loses at most
                    // half a cell diagonal.
                    assert!(
                        distance_to_footprint(&l.footprint, p) >= map.robot_radius,
                        "{name}: the route passes {p:?} too close to {}",
                        l.id
                    );
                }
            }
        }
    }
}
