//! The particle tracker: a proper distribution whatever it is fed, reproducible for a seed,
//! and it finds and follows a robot driving a loop with exact relations and odometry.

use nalgebra::Point2;
use pqs_filter::models::ConfusionModel;
use pqs_filter::{Observation, ParticleFilter, ParticleOptions, RegionAnswer, RegionGraph};
use roc_core::{Location, Map, QualitativeMap, THREE_BOXES_TOML, View, observe};

fn qmap() -> QualitativeMap {
    QualitativeMap::derive(Map::from_toml(THREE_BOXES_TOML).expect("map")).expect("regions")
}

fn tracker(q: &QualitativeMap, seed: u64) -> ParticleFilter {
    let options = ParticleOptions {
        seed,
        ..ParticleOptions::default()
    };
    ParticleFilter::new(
        q,
        options,
        ConfusionModel::from_neighbourhood(0.85, 0.25),
        None,
    )
}

/// What the camera of a robot at `p` facing `heading` sees, exactly.
fn frame(q: &QualitativeMap, p: Point2<f64>, heading: f64) -> Observation {
    let map = q.map();
    let View::Relations(signature) = observe(map, p) else {
        panic!("inside a footprint at {p:?}");
    };
    let axis = heading + map.camera.yaw;
    let mut mask = 0u64;
    for (i, l) in map.landmarks().iter().enumerate() {
        let c = l.footprint.centroid();
        let rel = roc_core::angle::wrap((c.y - p.y).atan2(c.x - p.x) - axis);
        if rel.abs() < 0.5 * map.camera.hfov {
            mask |= 1 << i;
        }
    }
    let mut o = Observation::from_signature(&signature, mask.count_ones() as usize);
    // Only pairs with both landmarks in view are observed.
    for (k, &(a, b)) in map.pairs().iter().enumerate() {
        if mask & (1 << a) == 0 || mask & (1 << b) == 0 {
            o.pairs[k] = None;
        }
    }
    o.seen_mask = mask;
    o
}

#[test]
fn belief_stays_a_distribution_under_any_input() {
    let q = qmap();
    let mut f = tracker(&q, 1);
    let empty = Observation {
        pairs: vec![None; q.map().pairs().len()],
        ..Observation::default()
    };
    let motions = [
        None,
        Some((f64::NAN, 0.0)),
        Some((1e308, 1e308)),
        Some((-5.0, f64::INFINITY)),
        Some((0.01, 0.0)),
    ];
    for (k, m) in motions.iter().cycle().take(50).enumerate() {
        f.predict(*m);
        let best = if k % 2 == 0 {
            f.update(&empty)
        } else {
            f.update(&Observation::default())
        };
        let total: f64 = f.belief().iter().sum();
        assert!(best < q.mapped_regions().len());
        assert!(f.belief().iter().all(|b| b.is_finite() && *b >= 0.0));
        assert!(
            (total - 1.0).abs() < 1e-9,
            "the belief sums to {total}, not 1"
        );
    }
}

#[test]
fn same_seed_same_answers() {
    let q = qmap();
    let (mut a, mut b) = (tracker(&q, 9), tracker(&q, 9));
    let o = frame(&q, Point2::new(5.0, 1.0), std::f64::consts::FRAC_PI_2);
    for _ in 0..20 {
        a.predict(Some((0.01, 0.0)));
        b.predict(Some((0.01, 0.0)));
        assert_eq!(a.update(&o), b.update(&o));
        assert_eq!(a.belief(), b.belief());
    }
}

/// Exact and neighbour accuracy of a tracker answering by `answer` (seed 3) over the last two
/// thirds of a counter-clockwise loop of radius 3 m about the landmarks' centre, camera
/// inward, with exact relations and odometry.
fn follow_a_loop(q: &QualitativeMap, answer: RegionAnswer) -> (f64, f64) {
    let options = ParticleOptions {
        seed: 3,
        answer,
        ..ParticleOptions::default()
    };
    let mut f = ParticleFilter::new(
        q,
        options,
        ConfusionModel::from_neighbourhood(0.85, 0.25),
        None,
    );
    let adjacency = RegionGraph::from_map(q).adjacency();
    let centre = Point2::new(1.53, 1.23);
    let (r, step) = (3.0, 0.01);
    let (mut right, mut right_n, mut scored) = (0, 0, 0);
    let frames = 3000;
    for k in 0..frames {
        let a = k as f64 * step / r;
        let p = centre + r * nalgebra::Vector2::new(a.cos(), a.sin());
        let heading = a + std::f64::consts::FRAC_PI_2;
        if k > 0 {
            f.predict(Some((step, step / r)));
        }
        let best = f.update(&frame(q, p, heading));
        if k >= frames / 3 {
            let truth = match q.locate(p) {
                Location::Mapped(t) => Some(t),
                _ => q.nearest_mapped(p),
            };
            if let Some(t) = truth {
                scored += 1;
                right += usize::from(t == best);
                right_n += usize::from(t == best || adjacency[t].contains(&best));
            }
        }
    }
    (right as f64 / scored as f64, right_n as f64 / scored as f64)
}

#[test]
fn finds_and_follows_a_robot_on_a_loop() {
    let q = qmap();
    let (exact, _) = follow_a_loop(&q, RegionAnswer::MostProbable);
    assert!(exact > 0.85, "most probable: exact accuracy {exact}");
    // The graded answer gives up a little exact accuracy on this relations-only loop
    // (0.860 to 0.839 on seed 3; from -2.1 to +0.3 points on seeds 3-6) for a neighbour on
    // every frame.
    let (exact, neighbour) = follow_a_loop(&q, RegionAnswer::Graded);
    assert!(exact > 0.8, "graded: exact accuracy {exact}");
    assert!(neighbour > 0.99, "graded: neighbour accuracy {neighbour}");
}

/// With observable relations a particle is weighed by its own cell's relations: within one
/// region, of two neighbouring cells whose relations differ, the one whose relations the
/// frame shows weighs more.
#[test]
fn observable_particles_are_weighed_by_the_relations_of_their_own_cell() {
    use pqs_filter::PairObservation;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../maps/room_6.toml");
    let map = Map::from_toml(&std::fs::read_to_string(path).expect("room_6")).expect("map");
    let q = QualitativeMap::derive(map).expect("regions");
    let sigs = q.cell_signatures().expect("observable");
    let regions: Vec<Option<usize>> = q.cell_regions().collect();
    let g = *q.grid();
    let mut f = tracker(&q, 3);
    let mut checked = 0;
    for j in 1..g.ny - 1 {
        for i in 1..g.nx - 2 {
            let (a, b) = (g.index(i, j), g.index(i + 1, j));
            let (Some(ra), Some(rb)) = (regions[a], regions[b]) else {
                continue;
            };
            if ra != rb || sigs[a] == sigs[b] || sigs[a] as usize >= q.signature_count() {
                continue;
            }
            let pairs_a: Vec<_> = q.signature_pairs(sigs[a]).collect();
            let pairs_b: Vec<_> = q.signature_pairs(sigs[b]).collect();
            // The frame shows a's relations; b must disagree on the occlusion of one of them
            // or not see that pair (side and depth do not count behind a total occlusion).
            let differs = pairs_a.iter().any(|(k, ra)| {
                pairs_b
                    .iter()
                    .find(|(kb, _)| kb == k)
                    .is_none_or(|(_, rb)| rb.occlusion != ra.occlusion)
            });
            if !differs {
                continue;
            }
            let mut obs = Observation {
                pairs: vec![None; q.map().pairs().len()],
                landmarks_seen: 2,
                seen_mask: 0,
                views: Vec::new(),
            };
            for (k, rel) in &pairs_a {
                obs.pairs[*k] = Some(PairObservation {
                    occlusion: Some(rel.occlusion),
                    side: Some(rel.side),
                    depth: Some(rel.depth),
                });
            }
            let (pa, pb) = (g.center(i, j), g.center(i + 1, j));
            // The same heading and cells 5 cm apart: which landmarks are in view is the same
            // for both, so the relations decide.
            let la = f.log_likelihood_at(pa.x, pa.y, 0.3, &obs);
            let lb = f.log_likelihood_at(pb.x, pb.y, 0.3, &obs);
            assert!(la > lb, "cells {a} and {b} of region {ra}: {la} <= {lb}");
            checked += 1;
            if checked >= 50 {
                return;
            }
        }
    }
    assert!(checked > 0, "no pair of cells to compare");
}

/// The frame of [`frame`] plus where each landmark in view is: its bearing from the optical
/// axis and its distance, exactly.
fn ranged_frame(q: &QualitativeMap, p: Point2<f64>, heading: f64) -> Observation {
    let map = q.map();
    let mut o = frame(q, p, heading);
    let axis = heading + map.camera.yaw;
    o.views = map
        .landmarks()
        .iter()
        .enumerate()
        .filter(|(i, _)| o.seen_mask & (1 << i) != 0)
        .map(|(i, l)| {
            let c = l.footprint.centroid();
            pqs_filter::LandmarkView {
                landmark: i,
                bearing: roc_core::angle::wrap((c.y - p.y).atan2(c.x - p.x) - axis),
                half_width: 0.1,
                distance: Some((c - p).norm()),
            }
        })
        .collect();
    o
}

fn two_in_view(q: &QualitativeMap) -> (Point2<f64>, f64) {
    for i in 0..12 {
        for j in 0..12 {
            let p = Point2::new(-3.5 + i as f64, -3.5 + j as f64);
            if !matches!(q.locate(p), Location::Mapped(_)) {
                continue;
            }
            for k in 0..16 {
                let heading = k as f64 * std::f64::consts::TAU / 16.0;
                if frame(q, p, heading).seen_mask.count_ones() >= 2 {
                    return (p, heading);
                }
            }
        }
    }
    panic!("no pose sees two landmarks")
}

#[test]
fn ranged_detections_find_a_standing_robot_within_a_second() {
    let q = qmap();
    let mut f = tracker(&q, 9);
    // The first pose on a coarse search from which two landmarks are in view.
    let (p, heading) = two_in_view(&q);
    let o = ranged_frame(&q, p, heading);
    for k in 0..30 {
        if k > 0 {
            f.predict(Some((0.0, 0.0)));
        }
        f.update(&o);
    }
    let (mut x, mut y, mut w) = (0.0, 0.0, 0.0);
    for (px, py, _, pw) in f.particles() {
        (x, y, w) = (x + px * pw, y + py * pw, w + pw);
    }
    let error = (Point2::new(x / w, y / w) - p).norm();
    assert!(error < 0.2, "mean particle {error:.2} m from the robot");
    let Location::Mapped(truth) = q.locate(p) else {
        panic!("{p:?} is not in a mapped region")
    };
    assert_eq!(f.best(), truth);
}

#[test]
fn without_metric_cues_a_single_frame_leaves_the_robot_unplaced() {
    // The same frame with relations only: the check above is the cues' doing.
    let q = qmap();
    let options = ParticleOptions {
        seed: 9,
        cues: pqs_filter::MetricCues::Relations,
        ..ParticleOptions::default()
    };
    let mut f = ParticleFilter::new(
        &q,
        options,
        ConfusionModel::from_neighbourhood(0.85, 0.25),
        None,
    );
    let (p, heading) = two_in_view(&q);
    let o = ranged_frame(&q, p, heading);
    f.update(&o);
    let (mut x, mut y, mut w) = (0.0, 0.0, 0.0);
    for (px, py, _, pw) in f.particles() {
        (x, y, w) = (x + px * pw, y + py * pw, w + pw);
    }
    assert!((Point2::new(x / w, y / w) - p).norm() > 0.5);
}
