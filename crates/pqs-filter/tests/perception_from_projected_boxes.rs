//! Perception on boxes projected by the camera model: the observed occlusion relation must be
//! the one the geometry says, for each kind the views produce.

use std::collections::BTreeMap;

use nalgebra::{Isometry2, Point2, Vector2};
use pqs_filter::perception::Perceiver;
use pqs_filter::{Detection, PixelBox};
use roc_core::camera::{Intrinsics, ModalBox, modal_boxes};
use roc_core::neighbourhood::occlusion_is_band;
use roc_core::{Map, Occlusion, RocName, THREE_BOXES_TOML, View, observe};

fn detections(map: &Map, boxes: &[ModalBox]) -> Vec<Detection> {
    boxes
        .iter()
        .map(|b| Detection {
            landmark: map.landmarks()[b.landmark].id.clone(),
            bbox: PixelBox {
                u_min: b.u_min,
                v_min: b.v_min,
                u_max: b.u_max,
                v_max: b.v_max,
            },
            center_optical: Some(b.center_optical),
            score: 0.9,
        })
        .collect()
}

#[test]
fn occlusion_relations_from_projected_boxes_match_the_geometry() {
    let map = Map::from_toml(THREE_BOXES_TOML).expect("embedded");
    let k = Intrinsics::from_camera(&map.camera);
    let mut per_kind: BTreeMap<&'static str, (u32, u32)> = BTreeMap::new();
    let mut rng = roc_core::synthetic::SplitMix64::new(3);
    for _ in 0..6000 {
        let p = Point2::new(rng.uniform(-3.9, 7.9), rng.uniform(-3.9, 7.9));
        let View::Relations(truth) = observe(&map, p) else {
            continue;
        };
        let pair = (rng.next_u64() % 3) as usize;
        let (i, j) = map.pairs()[pair];
        // Look at the middle of the pair so both are in view.
        let (ci, cj) = (
            map.landmarks()[i].footprint.centroid(),
            map.landmarks()[j].footprint.centroid(),
        );
        let mid = nalgebra::center(&ci, &cj) - p;
        let pose = Isometry2::new(Vector2::new(p.x, p.y), mid.y.atan2(mid.x));
        let boxes = modal_boxes(&map, &pose, &[]);
        let want = truth[pair].occlusion;
        if occlusion_is_band(want) || want.name().is_total() {
            continue;
        }
        let mut perceiver = Perceiver::new(&map, k);
        let obs = perceiver.perceive(&detections(&map, &boxes));
        let Some(Some(seen)) = obs.pairs.get(pair) else {
            continue;
        };
        let entry = per_kind.entry(want.name().as_str()).or_default();
        entry.1 += 1;
        if seen.occlusion == Some(want) {
            entry.0 += 1;
        } else if std::env::var_os("PQS_DEBUG").is_some() {
            eprintln!(
                "want {want:?} got {:?} at {p:?} pair {pair}",
                seen.occlusion
            );
        }
    }
    for (kind, (right, all)) in &per_kind {
        eprintln!("{kind}: {right}/{all}");
    }
    for kind in [RocName::NonOccludesDc, RocName::PartiallyOccludesPo] {
        let (right, all) = per_kind.get(kind.as_str()).copied().unwrap_or_default();
        assert!(all >= 20, "{kind:?}: only {all} cases");
        assert!(
            right as f64 >= 0.9 * all as f64,
            "{kind:?}: {right} of {all} right"
        );
    }
    let occluding: (u32, u32) = per_kind
        .iter()
        .filter(|(k, _)| k.starts_with("Partially"))
        .fold((0, 0), |a, (_, (r, n))| (a.0 + r, a.1 + n));
    assert!(
        occluding.0 as f64 >= 0.85 * occluding.1 as f64,
        "partial occlusions {occluding:?}"
    );
}

#[test]
fn total_occlusion_flag_is_set_and_cleared() {
    let map = Map::from_toml(THREE_BOXES_TOML).expect("embedded");
    let k = Intrinsics::from_camera(&map.camera);
    let mut perceiver = Perceiver::new(&map, k);
    let det = |id: &str, u0: f64, u1: f64, z: f64| Detection {
        landmark: id.to_owned(),
        bbox: PixelBox {
            u_min: u0,
            v_min: 200.0,
            u_max: u1,
            v_max: 300.0,
        },
        center_optical: Some([(0.5 * (u0 + u1) - k.cx) / k.fx * z, 0.0, z]),
        score: 1.0,
    };
    // r (near, 2 m) hides the right part of g (far, 5 m): g is truncated.
    let first = perceiver.perceive(&[det("r", 300.0, 400.0, 2.0), det("g", 280.0, 300.0, 5.0)]);
    let pair = 0; // (r, g)
    let occ = first.pairs[pair].and_then(|p| p.occlusion).expect("seen");
    assert!(
        matches!(
            occ,
            Occlusion::Occludes {
                front: roc_core::Member::First,
                ..
            }
        ),
        "{occ:?}"
    );
    // g vanishes behind r: totally occluded.
    for _ in 0..3 {
        let obs = perceiver.perceive(&[det("r", 290.0, 390.0, 2.0)]);
        let occ = obs.pairs[pair].and_then(|p| p.occlusion).expect("flagged");
        assert_eq!(occ.name(), RocName::TotallyOccludesNtppi);
        assert_eq!(obs.landmarks_seen, 1);
    }
    // g comes back: the flag clears and the pair is seen again.
    let back = perceiver.perceive(&[det("r", 300.0, 400.0, 2.0), det("g", 400.0, 430.0, 5.0)]);
    assert!(
        back.pairs[pair]
            .and_then(|p| p.occlusion)
            .is_some_and(|o| !o.name().is_total())
    );
    // r leaves the view: nothing about the pair.
    let gone = perceiver.perceive(&[]);
    assert!(gone.pairs[pair].is_none());
}

#[test]
fn bad_detections_are_counted_and_skipped() {
    let map = Map::from_toml(THREE_BOXES_TOML).expect("embedded");
    let k = Intrinsics::from_camera(&map.camera);
    let mut perceiver = Perceiver::new(&map, k);
    let good = Detection {
        landmark: "r".into(),
        bbox: PixelBox {
            u_min: 10.0,
            v_min: 10.0,
            u_max: 50.0,
            v_max: 60.0,
        },
        center_optical: None,
        score: 0.5,
    };
    let bad = [
        Detection {
            landmark: "zz".into(),
            ..good.clone()
        },
        Detection {
            bbox: PixelBox {
                u_min: f64::NAN,
                ..good.bbox
            },
            ..good.clone()
        },
        Detection {
            bbox: PixelBox {
                u_min: 50.0,
                u_max: 10.0,
                ..good.bbox
            },
            ..good.clone()
        },
        Detection {
            bbox: PixelBox {
                u_min: 700.0,
                u_max: 800.0,
                ..good.bbox
            },
            ..good.clone()
        },
        Detection {
            score: 0.9,
            ..good.clone()
        },
    ];
    let mut all = vec![good];
    all.extend(bad);
    let obs = perceiver.perceive(&all);
    let w = perceiver.warnings();
    assert_eq!(
        (
            w.unknown_landmark,
            w.invalid_box,
            w.outside_image,
            w.duplicate
        ),
        (1, 2, 1, 1)
    );
    assert_eq!(obs.landmarks_seen, 1);
}

/// A small box in front of a wide one, and a tall thin box behind a wide low one: the
/// containment relations, seen whole or over the top.
#[test]
fn containment_relations_from_projected_boxes() {
    let text = r#"
name = "containment"
[[landmark]]
id = "wide"
center = [0.0, 2.0]
size = [2.4, 0.4]
height = 0.6
[[landmark]]
id = "small"
center = [0.0, 0.0]
size = [0.4, 0.4]
height = 0.3
[[landmark]]
id = "tall"
center = [0.0, 4.5]
size = [0.3, 0.3]
height = 1.8
"#;
    let map = Map::from_toml(text).expect("map");
    let k = Intrinsics::from_camera(&map.camera);
    let look = |x: f64, y: f64, yaw: f64| {
        let pose = Isometry2::new(Vector2::new(x, y), yaw);
        let p = Point2::new(x, y);
        let View::Relations(truth) = observe(&map, p) else {
            panic!("outside")
        };
        let mut perceiver = Perceiver::new(&map, k);
        (
            truth,
            perceiver.perceive(&detections(&map, &modal_boxes(&map, &pose, &[]))),
        )
    };
    let north = std::f64::consts::FRAC_PI_2;
    // From the south: small (near) inside wide's image, and tall hidden in planar terms but
    // seen over wide's top.
    for (x, y) in [(0.0, -3.0), (0.2, -2.5), (-0.3, -3.5)] {
        let (truth, seen) = look(x, y, north);
        // Pair (wide, small) = 0: small occludes wide, its image strictly inside.
        assert_eq!(truth[0].occlusion.name(), RocName::PartiallyOccludesNtpp);
        assert_eq!(
            seen.pairs[0].and_then(|p| p.occlusion),
            Some(truth[0].occlusion),
            "from ({x}, {y})"
        );
        // Pair (wide, tall) = 1: wide totally occludes tall in the plan.
        assert_eq!(truth[1].occlusion.name(), RocName::TotallyOccludesNtppi);
        assert_eq!(
            seen.pairs[1].and_then(|p| p.occlusion),
            Some(truth[1].occlusion),
            "from ({x}, {y})"
        );
    }
}
