//! `derive/random-boxes/<n>`: region derivation for n seeded random boxes, default options.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use roc_core::synthetic::random_boxes_map;
use roc_core::{Map, QualitativeMap, THREE_BOXES_TOML};

fn derive(c: &mut Criterion) {
    let mut group = c.benchmark_group("derive");
    group.sample_size(10);
    let three = Map::from_toml(THREE_BOXES_TOML).expect("embedded map");
    group.bench_function(BenchmarkId::new("three-boxes", 3), |b| {
        b.iter(|| QualitativeMap::derive(three.clone()).expect("derive"))
    });
    for n in [3usize, 5, 10, 20] {
        let map = random_boxes_map(n, 7);
        assert_eq!(map.landmarks().len(), n);
        group.bench_function(BenchmarkId::new("random-boxes", n), |b| {
            b.iter(|| QualitativeMap::derive(map.clone()).expect("derive"))
        });
    }
    group.finish();
}

criterion_group!(benches, derive);
criterion_main!(benches);
