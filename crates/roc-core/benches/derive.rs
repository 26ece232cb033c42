//! Region derivation, default options: `derive/random-boxes/<n>` (full relations, seeded
//! random boxes), `derive/observable-<density>/<n>` (observable relations, 8 m range, one
//! sampling thread, random maps at 6.5 and 30 m² per landmark) and the shipped maps.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use roc_core::synthetic::{random_boxes_map, random_map_at_density};
use roc_core::{DeriveOptions, Map, QualitativeMap, RelationModel, THREE_BOXES_TOML};

fn one_thread(relations: RelationModel) -> DeriveOptions {
    DeriveOptions {
        relations: Some(relations),
        threads: 1,
        ..DeriveOptions::default()
    }
}

fn derive(c: &mut Criterion) {
    let mut group = c.benchmark_group("derive");
    group.sample_size(10);
    let three = Map::from_toml(THREE_BOXES_TOML).expect("embedded map");
    group.bench_function(BenchmarkId::new("three-boxes", 3), |b| {
        b.iter(|| QualitativeMap::derive(three.clone()).expect("derive"))
    });
    group.bench_function(BenchmarkId::new("three-boxes-observable", 3), |b| {
        b.iter(|| {
            QualitativeMap::derive_with(three.clone(), one_thread(RelationModel::Observable))
                .expect("derive")
        })
    });
    for n in [3usize, 5, 10, 20] {
        let map = random_boxes_map(n, 7);
        assert_eq!(map.landmarks().len(), n);
        group.bench_function(BenchmarkId::new("random-boxes", n), |b| {
            b.iter(|| QualitativeMap::derive(map.clone()).expect("derive"))
        });
    }
    for (density, sizes) in [
        (6.5, &[3usize, 5, 10, 20, 50][..]),
        (30.0, &[10, 20, 50][..]),
    ] {
        for &n in sizes {
            let map = random_map_at_density(n, density, 1);
            let id = format!("observable-{density}m2");
            group.bench_function(BenchmarkId::new(id, n), |b| {
                b.iter(|| {
                    QualitativeMap::derive_with(map.clone(), one_thread(RelationModel::Observable))
                        .expect("derive")
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, derive);
criterion_main!(benches);
