//! `filter/step/<graph>/<regions>`: one PQS step (predict + update with PP's evidence) on the
//! three-box map and on a 10,000-region lattice; `filter/frame/three-boxes/<n>` adds PP;
//! `filter/{predict,frame-paper}/warehouse-24/<n>` are the same on the shipped warehouse map.
//!
//! Also writes the same matrices to `target/pqs-bench/filter_step.json` for
//! `benches/filter_step_numpy.py`, which times dense and sparse NumPy versions of the step
//! (`scripts/bench_filter.sh` runs both and prints the ratios).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use pqs_filter::{Filter, Mode, Observation, RegionGraph};
use roc_core::{Map, QualitativeMap, THREE_BOXES_TOML};

fn export(
    name: &str,
    f: &Filter,
    evidence: &[usize],
    out: &mut serde_json::Map<String, serde_json::Value>,
) {
    let step = f.options().nominal_step;
    let t = f.transitions().triplets(step);
    out.insert(
        name.to_owned(),
        serde_json::json!({
            "n": f.belief().len(),
            "rows": t.iter().map(|e| e.0).collect::<Vec<_>>(),
            "cols": t.iter().map(|e| e.1).collect::<Vec<_>>(),
            "vals": t.iter().map(|e| e.2).collect::<Vec<_>>(),
            "likelihood": f.evidence_likelihood(evidence),
        }),
    );
}

fn filter_step(c: &mut Criterion) {
    let mut exported = serde_json::Map::new();
    let qmap = QualitativeMap::derive(Map::from_toml(THREE_BOXES_TOML).expect("embedded"))
        .expect("derive");
    let n = qmap.mapped_regions().len();
    let mut group = c.benchmark_group("filter");
    let mut f = Filter::new(&qmap, Mode::Paper.options());
    let evidence = [n / 2];
    export("three-boxes", &f, &evidence, &mut exported);
    group.bench_function(BenchmarkId::new("step/three-boxes", n), |b| {
        b.iter(|| black_box(f.step_evidence(None, black_box(&evidence))))
    });
    // The same step as two calls (two passes over the belief).
    group.bench_function(
        BenchmarkId::new("predict-then-update/three-boxes", n),
        |b| {
            b.iter(|| {
                f.predict(None);
                black_box(f.update_evidence(black_box(&evidence)));
            })
        },
    );
    // The step's two halves, to see where its time goes.
    group.bench_function(BenchmarkId::new("predict/three-boxes", n), |b| {
        b.iter(|| f.predict(None))
    });
    group.bench_function(BenchmarkId::new("update/three-boxes", n), |b| {
        b.iter(|| black_box(f.update_evidence(black_box(&evidence))))
    });
    let obs = Observation::from_signature(&qmap.mapped_regions()[n / 2].signature, 3);
    for mode in [Mode::Paper, Mode::Soft, Mode::Odometry] {
        let mut f = Filter::new(&qmap, mode.options());
        group.bench_function(
            BenchmarkId::new(format!("frame-{}/three-boxes", mode.name()), n),
            |b| {
                b.iter(|| {
                    let evidence = f.rule_set().evidence(black_box(&obs));
                    black_box(f.step(Some(0.01), &obs, evidence.as_ref()))
                })
            },
        );
    }
    let warehouse = QualitativeMap::derive(
        Map::from_toml(include_str!("../../../maps/warehouse_24.toml")).expect("shipped map"),
    )
    .expect("derive");
    let n = warehouse.mapped_regions().len();
    let mut f = Filter::new(&warehouse, Mode::Paper.options());
    group.bench_function(BenchmarkId::new("predict/warehouse-24", n), |b| {
        b.iter(|| f.predict(None))
    });
    let obs = Observation::from_signature(&warehouse.mapped_regions()[n / 2].signature, 3);
    group.bench_function(BenchmarkId::new("frame-paper/warehouse-24", n), |b| {
        b.iter(|| {
            let evidence = f.rule_set().evidence(black_box(&obs));
            black_box(f.step(Some(0.01), &obs, evidence.as_ref()))
        })
    });
    let lattice = RegionGraph::lattice(100, 1.0, 7);
    let mut f = Filter::with_graph(&lattice, Vec::new(), Mode::Paper.options());
    let evidence = [5050];
    export("lattice", &f, &evidence, &mut exported);
    group.bench_function(BenchmarkId::new("step/lattice", lattice.len()), |b| {
        b.iter(|| black_box(f.step_evidence(None, black_box(&evidence))))
    });
    group.finish();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/pqs-bench");
    if std::fs::create_dir_all(&dir).is_ok() {
        let _ = std::fs::write(
            dir.join("filter_step.json"),
            serde_json::Value::Object(exported).to_string(),
        );
    }
}

criterion_group!(benches, filter_step);
criterion_main!(benches);
