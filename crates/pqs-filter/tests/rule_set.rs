//! The compiled rule set gives PP's evidence exactly as the plain procedure does.

use pqs_filter::pp::{RuleSet, perceptual_procedure};
use pqs_filter::{Observation, PairObservation};
use proptest::prelude::*;
use roc_core::{Depth, Occlusion, Predicate, QualitativeMap, Side, synthetic::random_boxes_map};

const SIDES: [Side; 3] = [Side::Left, Side::Right, Side::NonLeftRight];
const DEPTHS: [Depth; 3] = [Depth::Closer, Depth::Further, Depth::NonCloserFurther];

fn predicate(pairs: usize) -> impl Strategy<Value = Predicate> {
    (0..pairs, 0u8..3, 0u8..14).prop_map(|(pair, kind, v)| match kind {
        0 => Predicate::Occlusion {
            pair,
            relation: Occlusion::from_code(v).unwrap_or(Occlusion::Disconnected),
        },
        1 => Predicate::Side {
            pair,
            side: SIDES[v as usize % 3],
        },
        _ => Predicate::Depth {
            pair,
            depth: DEPTHS[v as usize % 3],
        },
    })
}

fn observation(pairs: usize) -> impl Strategy<Value = Observation> {
    prop::collection::vec(
        prop::option::of((
            prop::option::of(0u8..14),
            prop::option::of(0usize..3),
            prop::option::of(0usize..3),
        )),
        pairs,
    )
    .prop_map(|pairs| Observation {
        pairs: pairs
            .into_iter()
            .map(|p| {
                p.map(|(o, s, d)| PairObservation {
                    occlusion: o.and_then(Occlusion::from_code),
                    side: s.map(|s| SIDES[s]),
                    depth: d.map(|d| DEPTHS[d]),
                })
            })
            .collect(),
        landmarks_seen: 3,
        seen_mask: 0,
        views: Vec::new(),
    })
}

proptest! {
    #[test]
    fn compiled_rules_give_the_same_evidence(
        // Up to 10 pairs (5 landmarks): masks of several words; rules with repeated
        // predicates and empty rules included; over 64 rules, several words of hit rules.
        rules in prop::collection::vec(prop::collection::vec(predicate(10), 0..12), 0..150),
        obs in observation(10),
    ) {
        let set = RuleSet::new(rules.iter().map(Vec::as_slice));
        prop_assert_eq!(set.evidence(&obs), perceptual_procedure(rules.iter().map(Vec::as_slice), &obs));
    }
}

#[test]
fn compiled_rules_of_a_derived_map_agree_on_every_signature() {
    let q = QualitativeMap::derive(random_boxes_map(4, 3)).expect("derive");
    let rules: Vec<Vec<Predicate>> = q.mapped_regions().iter().map(|r| r.predicates()).collect();
    let set = RuleSet::new(rules.iter().map(Vec::as_slice));
    for r in q.mapped_regions() {
        for seen in 1..=4 {
            let obs = Observation::from_signature(&r.signature, seen);
            assert_eq!(
                set.evidence(&obs),
                perceptual_procedure(rules.iter().map(Vec::as_slice), &obs)
            );
        }
    }
}

#[test]
fn an_observable_rule_is_satisfied_by_any_of_its_alternatives() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../maps/room_6.toml");
    let map =
        roc_core::Map::from_toml(&std::fs::read_to_string(path).expect("room_6")).expect("valid");
    let q = QualitativeMap::derive(map).expect("derive");
    let (r, alt) = q
        .mapped_regions()
        .iter()
        .enumerate()
        .find_map(|(i, r)| {
            r.rule
                .iter()
                .find(|p| p.relations.len() > 1)
                .map(|p| (i, p))
        })
        .expect("a region with alternatives");
    let region = &q.mapped_regions()[r];
    let rules: Vec<Vec<Predicate>> = q.mapped_regions().iter().map(|r| r.predicates()).collect();
    let set = RuleSet::new(rules.iter().map(Vec::as_slice));
    let mut scores = Vec::new();
    for rel in &alt.relations {
        // Every pair of the rule as the region says, this pair as one alternative.
        let mut obs = Observation {
            pairs: vec![None; q.map().pairs().len()],
            landmarks_seen: 2,
            seen_mask: 0,
            views: Vec::new(),
        };
        for p in &region.rule {
            let seen = if p.pair == alt.pair {
                *rel
            } else {
                p.relations[0]
            };
            obs.pairs[p.pair] = Some(PairObservation {
                occlusion: Some(seen.occlusion),
                side: Some(seen.side),
                depth: Some(seen.depth),
            });
        }
        let phi = pqs_filter::pp::phi(&rules[r], &obs);
        scores.push(phi);
        let e = set.evidence(&obs).expect("evidence");
        assert_eq!(e.phi, phi);
    }
    // The core relation satisfies every predicate; an alternative satisfies the pair's
    // predicates that it shares a slot with, so at least the occlusion one.
    assert_eq!(scores[0], 1.0);
    assert!(scores.iter().all(|&s| s > 0.0));
}
