//! The particle tracker: a proper distribution whatever it is fed, reproducible for a seed,
//! and it finds and follows a robot driving a loop with exact relations and odometry.

use nalgebra::Point2;
use pqs_filter::models::ConfusionModel;
use pqs_filter::{Observation, ParticleFilter, ParticleOptions};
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
        assert!(total == 0.0 || (total - 1.0).abs() < 1e-9, "total {total}");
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

#[test]
fn finds_and_follows_a_robot_on_a_loop() {
    let q = qmap();
    let mut f = tracker(&q, 3);
    // A counter-clockwise loop of radius 3 m about the landmarks' centre, camera inward.
    let centre = Point2::new(1.53, 1.23);
    let (r, step) = (3.0, 0.01);
    let (mut right, mut scored) = (0, 0);
    let frames = 3000;
    for k in 0..frames {
        let a = k as f64 * step / r;
        let p = centre + r * nalgebra::Vector2::new(a.cos(), a.sin());
        let heading = a + std::f64::consts::FRAC_PI_2;
        if k > 0 {
            f.predict(Some((step, step / r)));
        }
        let best = f.update(&frame(&q, p, heading));
        if k >= frames / 3 {
            let truth = match q.locate(p) {
                Location::Mapped(t) => Some(t),
                _ => q.nearest_mapped(p),
            };
            if let Some(t) = truth {
                scored += 1;
                right += usize::from(t == best);
            }
        }
    }
    let accuracy = right as f64 / scored as f64;
    assert!(accuracy > 0.85, "accuracy {accuracy} over {scored} frames");
}
