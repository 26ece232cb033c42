//! Models fitted from labelled frames: counts become smoothed distributions, they are checked
//! against the map, and a filter using them keeps a proper belief.

use pqs_filter::{Filter, FitOptions, Mode, ModelFitter, Observation};
use roc_core::{Map, QualitativeMap, THREE_BOXES_TOML};

fn qmap() -> QualitativeMap {
    QualitativeMap::derive(Map::from_toml(THREE_BOXES_TOML).expect("map")).expect("regions")
}

#[test]
fn fitted_transitions_follow_the_labelled_sequence() {
    let q = qmap();
    let n = q.mapped_regions().len();
    let mut fitter = ModelFitter::new(&q);
    // 0 → 0 … → 1: a robot that stays 50 frames in region 0, then moves to 1 (its neighbour).
    let to = q.mapped_regions()[0].neighbours[0].region;
    let obs = |r: usize| Observation {
        seen_mask: 0b111,
        views: Vec::new(),
        ..Observation::from_signature(&q.mapped_regions()[r].signature, 3)
    };
    for k in 0..100 {
        let r = if k < 50 { 0 } else { to };
        fitter.record(Some(r), true, &obs(r), k == 0);
    }
    let models = fitter.fit(FitOptions::default());
    models.check(&q).expect("fits its own map");
    assert_eq!(models.frames, 100);
    let row = &models.transitions[0];
    let p = |j: usize| row.iter().find(|(k, _)| *k == j).map_or(0.0, |(_, p)| *p);
    let total: f64 = row.iter().map(|(_, p)| p).sum();
    assert!((total - 1.0).abs() < 1e-9);
    // 49 stays and 1 move against a prior of weight 20.
    assert!(p(0) > 0.9 && p(to) > 0.01, "stay {} move {}", p(0), p(to));
    // Unvisited rows keep the map's prior.
    assert!(
        (models.transitions[n - 1]
            .iter()
            .map(|(_, p)| p)
            .sum::<f64>()
            - 1.0)
            .abs()
            < 1e-9
    );
    // Every landmark seen in every frame: the full set is the likeliest for region 0.
    let full = (1u64 << 3) - 1;
    assert!(models.visibility_log_likelihood(0, full) > models.visibility_log_likelihood(0, 0));
    // Relations seen as they are: the diagonal dominates.
    let c = &models.confusion;
    let code = q.mapped_regions()[0].signature[0].occlusion.code() as usize;
    assert!(c.occlusion[code][code] > c.occlusion[code][(code + 1) % 14]);
}

#[test]
fn models_of_another_map_are_refused() {
    let q = qmap();
    let mut models = ModelFitter::new(&q).fit(FitOptions::default());
    models.regions.pop();
    assert!(Filter::with_models(&q, Mode::Learned.options(), &models).is_err());
    let mut models = ModelFitter::new(&q).fit(FitOptions::default());
    models.format = "other".into();
    assert!(models.check(&q).is_err());
    let mut models = ModelFitter::new(&q).fit(FitOptions::default());
    models.transitions[0][0].1 = f64::NAN;
    assert!(models.check(&q).is_err());
}

#[test]
fn learned_filter_keeps_a_distribution_and_follows_the_evidence() {
    let q = qmap();
    let mut fitter = ModelFitter::new(&q);
    let regions = q.mapped_regions();
    for (k, r) in (0..regions.len()).cycle().take(2000).enumerate() {
        let o = Observation::from_signature(&regions[r].signature, 3);
        fitter.record(Some(r), true, &o, k == 0);
    }
    let models = fitter.fit(FitOptions::default());
    let mut f = Filter::with_models(&q, Mode::Learned.options(), &models).expect("models fit");
    let target = 4;
    for _ in 0..20 {
        f.predict(None);
        f.update(&Observation::from_signature(&regions[target].signature, 3));
        let total: f64 = f.belief().iter().sum();
        assert!((total - 1.0).abs() < 1e-9 && f.belief().iter().all(|b| b.is_finite()));
    }
    // The region itself or an alias with the same signature.
    assert_eq!(regions[f.best()].signature, regions[target].signature);
}

/// Regression: a map of more than `MAX_VISIBILITY_LANDMARKS` landmarks has no visibility
/// model; its fitter made one empty row per region and the fitted models failed their own
/// check ("visibility rows"), so `pqs experiment maps/warehouse_24.toml` stopped.
#[test]
fn models_fitted_on_a_map_of_many_landmarks_pass_their_own_check() {
    let map = roc_core::synthetic::random_map_at_density(12, 30.0, 2);
    let q = QualitativeMap::derive_with(
        map,
        roc_core::DeriveOptions {
            relations: Some(roc_core::RelationModel::Observable),
            ..Default::default()
        },
    )
    .expect("derive");
    let models = ModelFitter::new(&q).fit(FitOptions::default());
    models.check(&q).expect("consistent");
}

#[test]
fn view_pairs_hold_the_pairs_a_region_shows_often_enough() {
    let q = qmap();
    let mut fitter = ModelFitter::new(&q);
    let full = Observation::from_signature(&q.mapped_regions()[0].signature, 3);
    // 100 frames in region 0: pair 0 always in view, pair 1 in 10, pair 2 in 2 (below 5 %).
    for k in 0..100 {
        let mut o = full.clone();
        o.pairs[1] = o.pairs[1].filter(|_| k < 10);
        o.pairs[2] = o.pairs[2].filter(|_| k < 2);
        fitter.record(Some(0), true, &o, k == 0);
    }
    let models = fitter.fit(FitOptions::default());
    models.check(&q).expect("fits its own map");
    assert_eq!(models.view_pairs[0], [0, 1]);
    // A region the log never visited keeps its whole rule.
    assert_eq!(models.view_pairs[1], [0, 1, 2]);
}
