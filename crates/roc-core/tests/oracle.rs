//! Property tests holding the geometry to an oracle that shares no code with it: each
//! object's angular interval and the front object come from rays cast with parry, the RCC8
//! classification is written out again here, and bearings use `f64::atan2`.

use std::f64::consts::PI;

use nalgebra::Point2;
use parry2d_f64::math::Vector;
use parry2d_f64::query::{Ray, RayCast};
use proptest::prelude::*;
use roc_core::synthetic::random_boxes_map;
use roc_core::{Depth, Map, Member, Occlusion, Rcc8, Side, View, observe};

fn hits(map: &Map, k: usize, p: Point2<f64>, angle: f64) -> Option<f64> {
    let ray = Ray::new(Vector::new(p.x, p.y), Vector::new(angle.cos(), angle.sin()));
    map.landmarks()[k]
        .footprint
        .shape()
        .cast_local_ray(&ray, 1e6, true)
}

/// The interval of directions whose rays hit landmark `k`, found by bisecting outwards from a
/// hitting ray to 1e-10 rad; returned as (start, end) with end > start, unwrapped.
fn ray_interval(map: &Map, k: usize, p: Point2<f64>) -> (f64, f64) {
    let c = map.landmarks()[k].footprint.centroid();
    let mid = (c.y - p.y).atan2(c.x - p.x);
    assert!(hits(map, k, p, mid).is_some());
    let edge = |sign: f64| {
        // Find a missing direction first, then bisect between hit and miss.
        let (mut inside, mut outside) = (0.0, PI / 2.0);
        while hits(map, k, p, mid + sign * outside).is_some() {
            outside += (PI - outside) / 2.0;
        }
        for _ in 0..60 {
            let m = 0.5 * (inside + outside);
            if hits(map, k, p, mid + sign * m).is_some() {
                inside = m;
            } else {
                outside = m;
            }
        }
        mid + sign * inside
    };
    (edge(-1.0), edge(1.0))
}

#[derive(Debug, PartialEq)]
enum Oracle {
    Known(Occlusion),
    /// Within the ray precision of a threshold: either answer is right.
    Ambiguous,
}

fn oracle_occlusion(map: &Map, i: usize, j: usize, p: Point2<f64>, tau: f64) -> Oracle {
    let (a0, a1) = ray_interval(map, i, p);
    let (mut b0, mut b1) = ray_interval(map, j, p);
    // Bring b next to a around the circle (both spans are below pi).
    let amid = 0.5 * (a0 + a1);
    while 0.5 * (b0 + b1) - amid > PI {
        b0 -= 2.0 * PI;
        b1 -= 2.0 * PI;
    }
    while 0.5 * (b0 + b1) - amid < -PI {
        b0 += 2.0 * PI;
        b1 += 2.0 * PI;
    }
    let eps = 1e-7;
    let near = |v: f64| (v.abs() - tau).abs() < eps;
    let separation = a0.max(b0) - a1.min(b1);
    if near(separation) || near(a0 - b0) || near(a1 - b1) {
        return Oracle::Ambiguous;
    }
    if separation > tau {
        return Oracle::Known(Occlusion::Disconnected);
    }
    if separation >= -tau {
        return Oracle::Known(Occlusion::Touching);
    }
    // Which object a ray through the middle of the overlap meets first.
    let m = 0.5 * (a0.max(b0) + a1.min(b1));
    let (ti, tj) = (hits(map, i, p, m), hits(map, j, p, m));
    let (Some(ti), Some(tj)) = (ti, tj) else {
        return Oracle::Ambiguous;
    };
    let front = if ti < tj {
        Member::First
    } else {
        Member::Second
    };
    // RCC8 of front image to back image, endpoints within tau equal.
    let ((f0, f1), (k0, k1)) = if front == Member::First {
        ((a0, a1), (b0, b1))
    } else {
        ((b0, b1), (a0, a1))
    };
    let same_start = (f0 - k0).abs() <= tau;
    let same_end = (f1 - k1).abs() <= tau;
    let front_inside = f0 >= k0 - tau && f1 <= k1 + tau;
    let back_inside = k0 >= f0 - tau && k1 <= f1 + tau;
    let rcc = if same_start && same_end {
        Rcc8::Eq
    } else if front_inside {
        if same_start || same_end {
            Rcc8::Tpp
        } else {
            Rcc8::Ntpp
        }
    } else if back_inside {
        if same_start || same_end {
            Rcc8::Tppi
        } else {
            Rcc8::Ntppi
        }
    } else {
        Rcc8::Po
    };
    Oracle::Known(Occlusion::Occludes { front, rcc })
}

fn viewpoint_strategy() -> impl Strategy<Value = (usize, u64, f64, f64)> {
    (2usize..=4, 0u64..50, 0.0f64..1.0, 0.0f64..1.0)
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
    fn relations_match_the_ray_cast_oracle((n, seed, u, v) in viewpoint_strategy()) {
        let map = random_boxes_map(n, seed);
        let b = map.bounds;
        let p = Point2::new(b.min.x + u * b.width(), b.min.y + v * b.height());
        let View::Relations(rels) = observe(&map, p) else {
            prop_assert!(map.landmark_at(p).is_some());
            return Ok(());
        };
        let tau = map.tolerances.angular;
        for (&(i, j), rel) in map.pairs().iter().zip(&rels) {
            if let Oracle::Known(want) = oracle_occlusion(&map, i, j, p, tau) {
                prop_assert_eq!(rel.occlusion, want, "pair ({}, {}) from {:?}", i, j, p);
            }
            let (ci, cj) = (map.landmarks()[i].footprint.centroid(), map.landmarks()[j].footprint.centroid());
            let (bi, bj) = ((ci.y - p.y).atan2(ci.x - p.x), (cj.y - p.y).atan2(cj.x - p.x));
            let mut s = bi - bj;
            while s > PI { s -= 2.0 * PI; }
            while s <= -PI { s += 2.0 * PI; }
            if (s.abs() - tau).abs() > 1e-7 && (s.abs() - (PI - tau)).abs() > 1e-7 {
                let want = if s > tau && s < PI - tau { Side::Left } else if s < -tau && s > -(PI - tau) { Side::Right } else { Side::NonLeftRight };
                prop_assert_eq!(rel.side, want);
            }
            let (di, dj) = ((ci - p).norm(), (cj - p).norm());
            let delta = map.tolerances.depth;
            if ((di - dj).abs() - delta).abs() > 1e-9 {
                let want = if di < dj - delta { Depth::Closer } else if di > dj + delta { Depth::Further } else { Depth::NonCloserFurther };
                prop_assert_eq!(rel.depth, want);
            }
        }
    }

    /// Along a path with 1 mm steps (kept 0.1 m from the footprints, where every band is wider
    /// than a step), each pair relation changes only to a neighbour in the ROC diagram, as
    /// long as both images are wider than the tolerance bands (3τ).
    #[test]
    fn relations_change_only_to_diagram_neighbours((n, seed, u, v) in viewpoint_strategy(), angle in 0.0f64..(2.0 * PI)) {
        use roc_core::neighbourhood::{depth_adjacent, occlusion_adjacent, side_adjacent};
        let map = random_boxes_map(n, seed);
        let b = map.bounds;
        let start = Point2::new(b.min.x + u * b.width(), b.min.y + v * b.height());
        let dir = nalgebra::Vector2::new(angle.cos(), angle.sin());
        let clear = |p: Point2<f64>| map.landmarks().iter().all(|l| {
            l.footprint.edges().all(|(a, c)| {
                let e = c - a;
                let t = ((p - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
                (a + e * t - p).norm() > 0.1
            }) && !l.footprint.contains(p)
        });
        let relations_at = |p: Point2<f64>| match observe(&map, p) {
            View::Relations(r) => Some(r),
            View::Inside(_) => None,
        };
        let mut prev: Option<(Point2<f64>, Vec<roc_core::PairRelation>)> = None;
        for k in 0..3000 {
            let p = start + dir * (k as f64 * 0.001);
            if !clear(p) { prev = None; continue; }
            let Some(rels) = relations_at(p) else { prev = None; continue };
            if let Some((q, prev_rels)) = &prev {
                for pair in 0..rels.len() {
                    // Two comparisons may cross their thresholds within one step (images of
                    // equal width moving together): bisect until each change is one step.
                    let mut stack = vec![(*q, prev_rels[pair], p, rels[pair])];
                    while let Some((a, ra, c, rc)) = stack.pop() {
                        let ok = (ra.occlusion == rc.occlusion || occlusion_adjacent(ra.occlusion, rc.occlusion))
                            && (ra.side == rc.side || side_adjacent(ra.side, rc.side))
                            && (ra.depth == rc.depth || depth_adjacent(ra.depth, rc.depth));
                        if ok { continue; }
                        // An image narrower than the tolerance bands lets two bands meet, so a
                        // relation may skip one (regression: EC → TPPI from 14 m away, seed 28).
                        let (i, j) = map.pairs()[pair];
                        let narrow = [i, j].iter().any(|&l| {
                            map.landmarks()[l].footprint.image_from(a).is_none_or(|im| im.hi - im.lo < 3.0 * map.tolerances.angular)
                        });
                        if narrow { break; }
                        prop_assert!((c - a).norm() > 1e-10, "{:?} -> {:?} at {:?}", ra, rc, a);
                        let m = nalgebra::center(&a, &c);
                        let Some(rm) = relations_at(m) else { break };
                        stack.push((a, ra, m, rm[pair]));
                        stack.push((m, rm[pair], c, rc));
                    }
                }
            }
            prev = Some((p, rels));
        }
    }
}

/// The oracle must actually decide: over a fixed sweep, most pairs are compared, including
/// occluding ones of several kinds.
#[test]
fn oracle_decides_most_cases_and_covers_occlusion_kinds() {
    let map = Map::from_toml(roc_core::THREE_BOXES_TOML).expect("embedded");
    let tau = map.tolerances.angular;
    let (mut known, mut total) = (0, 0);
    let mut kinds = std::collections::BTreeSet::new();
    for a in 0..180 {
        for r in [4.0, 5.5] {
            let t = a as f64 * PI / 90.0;
            let p = Point2::new(1.5 + r * t.cos(), 1.2 + r * t.sin());
            let View::Relations(rels) = observe(&map, p) else {
                continue;
            };
            for (&(i, j), rel) in map.pairs().iter().zip(&rels) {
                total += 1;
                if let Oracle::Known(want) = oracle_occlusion(&map, i, j, p, tau) {
                    known += 1;
                    assert_eq!(rel.occlusion, want, "from {p:?}");
                    kinds.insert(want.name());
                }
            }
        }
    }
    assert!(known * 100 >= total * 95, "{known} of {total} decided");
    assert!(kinds.len() >= 3, "{kinds:?}");
}
