//! The perceptual procedure PP (Algorithm 2): score every region's rule against a frame.

use roc_core::Predicate;

use crate::observation::Observation;

/// True when the frame's observation satisfies the predicate.
pub fn satisfies(observation: &Observation, predicate: &Predicate) -> bool {
    let Some(Some(seen)) = observation.pairs.get(predicate.pair()) else {
        return false;
    };
    match *predicate {
        Predicate::Occlusion { relation, .. } => seen.occlusion == Some(relation),
        Predicate::Side { side, .. } => seen.side == Some(side),
        Predicate::Depth { depth, .. } => seen.depth == Some(depth),
    }
}

/// Φ: the share of a rule's predicates that the observation satisfies, in `[0, 1]`
/// (the paper's example: 3 of 4 predicates gives 0.75). An empty rule scores 0.
pub fn phi(rule: &[Predicate], observation: &Observation) -> f64 {
    if rule.is_empty() {
        return 0.0;
    }
    rule.iter().filter(|p| satisfies(observation, p)).count() as f64 / rule.len() as f64
}

/// PP's evidence for a frame: the regions of highest Φ.
#[derive(Debug, Clone, PartialEq)]
pub struct Evidence {
    /// Every region attaining the maximum Φ, in index order (the tie set).
    pub regions: Vec<usize>,
    /// The maximum Φ.
    pub phi: f64,
}

impl Evidence {
    /// PP's single answer. Tie rule: the lowest-numbered region of the tie set (deterministic;
    /// the filter itself uses the whole tie set as its evidence).
    pub fn answer(&self) -> Option<usize> {
        self.regions.first().copied()
    }
}

/// Runs PP over the rules of the mapped regions (`rules[i]` is region i's rule).
///
/// No evidence (`None`) when no pair is observed, or when no predicate of any rule holds.
pub fn perceptual_procedure<'a>(
    rules: impl IntoIterator<Item = &'a [Predicate]>,
    observation: &Observation,
) -> Option<Evidence> {
    if !observation.has_pairs() {
        return None;
    }
    let mut best = Evidence {
        regions: Vec::new(),
        phi: 0.0,
    };
    for (i, rule) in rules.into_iter().enumerate() {
        let v = phi(rule, observation);
        if v > best.phi + 1e-12 {
            best = Evidence {
                regions: vec![i],
                phi: v,
            };
        } else if (v - best.phi).abs() <= 1e-12 && v > 0.0 {
            best.regions.push(i);
        }
    }
    (!best.regions.is_empty()).then_some(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::PairObservation;
    use roc_core::{Depth, Member, Occlusion, PairRelation, Rcc8, Side, rule_of};

    fn seen(o: Occlusion, s: Option<Side>, d: Option<Depth>) -> Option<PairObservation> {
        Some(PairObservation {
            occlusion: Some(o),
            side: s,
            depth: d,
        })
    }

    #[test]
    fn papers_example_three_of_four_predicates_is_three_quarters() {
        // The paper's rule (2): TotallyOccludesNTPPI(b,g) ∧ NonOccludesDC(g,r) ∧ Left(g,r) ∧
        // Closer(g,r): four predicates (the hidden g's position is not part of the rule).
        let total = Occlusion::Occludes {
            front: Member::First,
            rcc: Rcc8::Ntppi,
        };
        let signature = [
            PairRelation {
                occlusion: total,
                side: Side::Left,
                depth: Depth::Closer,
            },
            PairRelation {
                occlusion: Occlusion::Disconnected,
                side: Side::Left,
                depth: Depth::Closer,
            },
        ];
        let rule = rule_of(&signature);
        assert_eq!(rule.len(), 4);
        // Three of them hold: the second pair is seen Right instead of Left.
        let obs = Observation {
            pairs: vec![
                seen(total, None, None),
                seen(
                    Occlusion::Disconnected,
                    Some(Side::Right),
                    Some(Depth::Closer),
                ),
            ],
            landmarks_seen: 2,
            seen_mask: 0,
        };
        assert!((phi(&rule, &obs) - 0.75).abs() < 1e-12);
    }

    #[test]
    fn no_pair_no_evidence_and_ties_are_kept() {
        let r1 = rule_of(&[PairRelation {
            occlusion: Occlusion::Disconnected,
            side: Side::Left,
            depth: Depth::Closer,
        }]);
        let r2 = rule_of(&[PairRelation {
            occlusion: Occlusion::Disconnected,
            side: Side::Right,
            depth: Depth::Closer,
        }]);
        let rules: Vec<&[Predicate]> = vec![&r1, &r2];
        let empty = Observation {
            pairs: vec![None],
            landmarks_seen: 1,
            seen_mask: 0,
        };
        assert_eq!(perceptual_procedure(rules.clone(), &empty), None);
        let occ_only = Observation {
            pairs: vec![seen(Occlusion::Disconnected, None, None)],
            landmarks_seen: 2,
            seen_mask: 0,
        };
        let e = perceptual_procedure(rules, &occ_only).expect("evidence");
        assert_eq!(e.regions, vec![0, 1]);
        assert_eq!(e.answer(), Some(0));
        assert!((e.phi - 1.0 / 3.0).abs() < 1e-12);
    }
}
