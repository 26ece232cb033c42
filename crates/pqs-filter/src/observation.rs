//! What one frame says about the pairs of landmarks: the observed relations.

use roc_core::{Depth, Occlusion, PairRelation, Predicate, SLOTS_PER_PAIR, Side};

/// The relations observed for one ordered pair `(x, y)` of map order; each part is `None`
/// when the frame cannot tell it (no depth, an occluded bearing).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PairObservation {
    /// The occlusion relation.
    pub occlusion: Option<Occlusion>,
    /// Left/Right.
    pub side: Option<Side>,
    /// Closer/Further.
    pub depth: Option<Depth>,
}

impl PairObservation {
    /// How many of a rule's three predicates for this pair the observation satisfies.
    pub fn satisfied(&self, rule: &PairRelation) -> u32 {
        u32::from(self.occlusion == Some(rule.occlusion))
            + u32::from(self.side == Some(rule.side))
            + u32::from(self.depth == Some(rule.depth))
    }
}

/// Where one detected landmark appears in the frame: the metric cues a particle can check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandmarkView {
    /// The landmark's index in map order.
    pub landmark: usize,
    /// Bearing of its centre, rad, counter-clockwise from the optical axis (left positive):
    /// from the detector's centre estimate when it gives one, else the middle of the visible
    /// columns.
    pub bearing: f64,
    /// Half the angular width of its visible part, rad: how far the middle of the box may
    /// sit from the centre when the bearing comes from the box.
    pub half_width: f64,
    /// Planar distance from the camera to its centre, m; `None` without depth.
    pub distance: Option<f64>,
}

/// One frame's observation: per pair of [`roc_core::Map::pairs`], what was seen.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Observation {
    /// Per map pair; `None` when the pair was not observed (a landmark missing).
    pub pairs: Vec<Option<PairObservation>>,
    /// Landmarks detected in the frame (valid, distinct).
    pub landmarks_seen: usize,
    /// Which landmarks were detected: bit `i` for landmark `i` of map order (the first 64).
    pub seen_mask: u64,
    /// Where each detected landmark appears, in map order (empty when the caller has only
    /// relations).
    pub views: Vec<LandmarkView>,
}

impl Observation {
    /// The observation in the flat relation arrays of [`Predicate::slot_code`]
    /// ([`SLOTS_PER_PAIR`] slots per pair), -2 in every slot the frame cannot tell.
    pub fn slot_codes(&self) -> Vec<i16> {
        let mut codes = vec![-2i16; SLOTS_PER_PAIR * self.pairs.len()];
        for (pair, seen) in self.pairs.iter().enumerate() {
            let Some(seen) = seen else { continue };
            let predicates = [
                seen.occlusion
                    .map(|relation| Predicate::Occlusion { pair, relation }),
                seen.side.map(|side| Predicate::Side { pair, side }),
                seen.depth.map(|depth| Predicate::Depth { pair, depth }),
            ];
            for p in predicates.into_iter().flatten() {
                let (slot, code) = p.slot_code();
                codes[slot] = code;
            }
        }
        codes
    }

    /// True when at least one pair was observed.
    pub fn has_pairs(&self) -> bool {
        self.pairs.iter().any(Option::is_some)
    }

    /// An observation of every pair exactly as `signature` says (tests, simulation);
    /// `seen_mask` is left 0.
    pub fn from_signature(signature: &[PairRelation], landmarks_seen: usize) -> Observation {
        Observation {
            pairs: signature
                .iter()
                .map(|r| {
                    Some(PairObservation {
                        occlusion: Some(r.occlusion),
                        side: Some(r.side),
                        depth: Some(r.depth),
                    })
                })
                .collect(),
            landmarks_seen,
            // Which landmarks the pairs involve is the map's to say: callers set it if needed.
            seen_mask: 0,
            views: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use roc_core::{PairRelation, rule_of};

    use super::Observation;

    /// Python compares `perceive`'s array with `rule_codes`' rows slot by slot: a frame that
    /// shows a region's relations must code them as the region's rule does.
    #[test]
    fn slot_codes_match_the_rule_codes_and_mark_unseen_pairs() {
        let mut checked = 0;
        for code in 0..126u8 {
            let Some(r) = PairRelation::from_code(code) else {
                continue;
            };
            let mut o = Observation::from_signature(&[r, r], 2);
            o.pairs[1] = None;
            let codes = o.slot_codes();
            assert_eq!(codes.len(), 6);
            assert_eq!(codes[3..], [-2, -2, -2]);
            for p in rule_of(&[r]) {
                let (slot, c) = p.slot_code();
                assert_eq!(codes[slot], c, "{r:?}");
            }
            checked += 1;
        }
        assert!(checked > 40, "{checked} relations");
    }
}
