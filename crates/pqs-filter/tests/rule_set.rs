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
    })
}

proptest! {
    #[test]
    fn compiled_rules_give_the_same_evidence(
        // Up to 10 pairs (5 landmarks): masks of several words; rules with repeated
        // predicates and empty rules included.
        rules in prop::collection::vec(prop::collection::vec(predicate(10), 0..12), 0..40),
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
