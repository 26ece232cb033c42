//! A region's rule: per pair, the relations allowed there (one for the paper's signature,
//! several where absorbed slivers add alternatives).

use crate::relation::{PairRelation, Predicate};

/// The allowed relations of one pair of [`crate::Map::pairs`] in a region's rule.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct PairRule {
    /// Pair index.
    pub pair: usize,
    /// Allowed relations, distinct and sorted; the first is the region's own (its core's).
    pub relations: Vec<PairRelation>,
}

/// The predicates of a rule, pair by pair: the occlusion relation, then Left/Right and
/// Closer/Further unless every allowed relation is a total occlusion (the hidden body's
/// position cannot be seen; the paper's rule (2)). Several predicates about the same pair and
/// kind are alternatives: PP counts them as one predicate, satisfied when any is observed.
pub fn predicates_of(rule: &[PairRule]) -> Vec<Predicate> {
    let mut out = Vec::with_capacity(3 * rule.len());
    for r in rule {
        let pair = r.pair;
        let push = |p: Predicate, out: &mut Vec<Predicate>| {
            if !out.contains(&p) {
                out.push(p);
            }
        };
        for rel in &r.relations {
            push(
                Predicate::Occlusion {
                    pair,
                    relation: rel.occlusion,
                },
                &mut out,
            );
        }
        let visible = r
            .relations
            .iter()
            .filter(|rel| !rel.occlusion.name().is_total());
        for rel in visible.clone() {
            push(
                Predicate::Side {
                    pair,
                    side: rel.side,
                },
                &mut out,
            );
        }
        for rel in visible {
            push(
                Predicate::Depth {
                    pair,
                    depth: rel.depth,
                },
                &mut out,
            );
        }
    }
    out
}

/// The rule of a full signature: every pair with its one relation.
pub fn rule_of_signature(signature: &[PairRelation]) -> Vec<PairRule> {
    signature
        .iter()
        .enumerate()
        .map(|(pair, &r)| PairRule {
            pair,
            relations: vec![r],
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::relation::{Depth, Occlusion, Side, rule_of};

    #[test]
    fn one_relation_per_pair_gives_the_paper_rule() {
        let sig = [
            PairRelation {
                occlusion: Occlusion::Disconnected,
                side: Side::Left,
                depth: Depth::Closer,
            },
            PairRelation {
                occlusion: Occlusion::Occludes {
                    front: crate::relation::Member::First,
                    rcc: crate::relation::Rcc8::Ntppi,
                },
                side: Side::NonLeftRight,
                depth: Depth::Closer,
            },
        ];
        assert_eq!(predicates_of(&rule_of_signature(&sig)), rule_of(&sig));
    }

    #[test]
    fn alternatives_share_one_predicate_slot_per_kind() {
        let a = PairRelation {
            occlusion: Occlusion::Disconnected,
            side: Side::Left,
            depth: Depth::Closer,
        };
        let b = PairRelation {
            occlusion: Occlusion::Touching,
            side: Side::Left,
            depth: Depth::Further,
        };
        let p = predicates_of(&[PairRule {
            pair: 0,
            relations: vec![a, b],
        }]);
        // Two occlusion alternatives, one side, two depth alternatives.
        assert_eq!(p.len(), 5);
    }
}
