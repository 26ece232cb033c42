//! Survey of observable regions over maps and ranges: regions, mapped share, median area,
//! derivation time (one sampling thread).
//! `cargo run --release -p roc-core --example observable_survey -- [RANGES]`.

use std::time::Instant;

use roc_core::synthetic::random_map_at_density;
use roc_core::{DeriveOptions, Map, QualitativeMap, RelationModel};

fn main() {
    let ranges: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let ranges = if ranges.is_empty() {
        vec![4.0, 5.0, 6.0, 7.0, 8.0, 10.0]
    } else {
        ranges
    };
    let mut maps: Vec<(String, Map)> = ["three_boxes", "two_boxes", "room_6", "warehouse_24"]
        .iter()
        .map(|n| {
            let text = std::fs::read_to_string(format!("maps/{n}.toml")).expect("map");
            (n.to_string(), Map::from_toml(&text).expect("valid"))
        })
        .collect();
    for n in [3usize, 5, 10, 20, 50] {
        maps.push((
            format!("random-{n}@6.5m2"),
            random_map_at_density(n, 6.5, 1),
        ));
    }
    maps.push(("random-50@30m2".into(), random_map_at_density(50, 30.0, 1)));
    println!(
        "{:<18} {:>6} {:>5} {:>7} {:>7} {:>7} {:>9} {:>8} {:>8}",
        "map", "range", "n", "regions", "mapped", "per-lm", "mapped%", "med(m2)", "ms"
    );
    for (name, map) in &maps {
        let mut full = map.clone();
        full.relations = RelationModel::Full;
        if map.landmarks().len() <= 10 {
            report(name, "full", full);
        }
        for &r in &ranges {
            let mut m = map.clone();
            m.relations = RelationModel::Observable;
            m.camera.max_range = r;
            report(name, &format!("{r}"), m);
        }
    }
}

fn report(name: &str, range: &str, map: Map) {
    let n = map.landmarks().len();
    let t = Instant::now();
    let one_thread = DeriveOptions {
        threads: 1,
        ..DeriveOptions::default()
    };
    let q = match QualitativeMap::derive_with(map, one_thread) {
        Ok(q) => q,
        Err(e) => {
            println!("{name:<18} {range:>6} {n:>5} error: {e}");
            return;
        }
    };
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let mapped = q.mapped_regions().len();
    let mut areas: Vec<f64> = q.mapped_regions().iter().map(|r| r.area).collect();
    areas.sort_by(f64::total_cmp);
    let med = areas.get(areas.len() / 2).copied().unwrap_or(0.0);
    let c = q.coverage();
    println!(
        "{name:<18} {range:>6} {n:>5} {:>7} {mapped:>7} {:>7.1} {:>9.1} {med:>8.2} {ms:>8.0}",
        q.regions().len(),
        mapped as f64 / n as f64,
        100.0 * c.mapped_share(),
    );
}
