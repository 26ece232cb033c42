//! The perceptual procedure PP (Algorithm 2): score every region's rule against a frame.

use roc_core::{Depth, Predicate, QualitativeMap, Side};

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
/// (the paper's example: 3 of 4 predicates gives 0.75). Predicates about the same pair and
/// kind (occlusion, side or depth) are alternatives of one predicate, satisfied when any of
/// them is observed (observable regions' absorbed slivers add them); an exact repeat counts
/// once. An empty rule scores 0.
pub fn phi(rule: &[Predicate], observation: &Observation) -> f64 {
    let mut slots: Vec<(usize, u8, bool)> = Vec::with_capacity(rule.len());
    for p in rule {
        let key = (p.pair(), kind(p));
        let ok = satisfies(observation, p);
        match slots.iter_mut().find(|s| (s.0, s.1) == key) {
            Some(slot) => slot.2 |= ok,
            None => slots.push((key.0, key.1, ok)),
        }
    }
    if slots.is_empty() {
        return 0.0;
    }
    slots.iter().filter(|s| s.2).count() as f64 / slots.len() as f64
}

/// Which of a pair's three relations a predicate is about.
fn kind(p: &Predicate) -> u8 {
    match p {
        Predicate::Occlusion { .. } => 0,
        Predicate::Side { .. } => 1,
        Predicate::Depth { .. } => 2,
    }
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

/// Rules restricted to what the camera sees: rule i keeps its predicates about the pairs in
/// `view_pairs[i]` (a rule without a list is kept whole). The paper's PP scored hand-written
/// rules that held what its robot saw from each region — "a robot located in region R12 will
/// see objects b and g as NonOccludesDC; …" (§5) — so a region seen with one pair in view
/// scores Φ = 1 when that pair matches, where its full rule over three pairs scores 1/3.
pub fn view_rules(rules: &[Vec<Predicate>], view_pairs: &[Vec<usize>]) -> Vec<Vec<Predicate>> {
    rules
        .iter()
        .enumerate()
        .map(|(i, rule)| match view_pairs.get(i) {
            Some(pairs) => rule
                .iter()
                .filter(|p| pairs.contains(&p.pair()))
                .copied()
                .collect(),
            None => rule.clone(),
        })
        .collect()
}

/// Atoms of one pair in a [`RuleSet`] mask: 14 occlusion relations, 3 sides, 3 depths.
const ATOMS_PER_PAIR: usize = 20;

/// The bit of a predicate in a [`RuleSet`] mask.
fn atom(predicate: &Predicate) -> usize {
    let (pair, offset) = match *predicate {
        Predicate::Occlusion { pair, relation } => (pair, relation.code() as usize),
        Predicate::Side { pair, side } => (pair, 14 + side_index(side)),
        Predicate::Depth { pair, depth } => (pair, 17 + depth_index(depth)),
    };
    pair * ATOMS_PER_PAIR + offset
}

fn side_index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
        Side::NonLeftRight => 2,
    }
}

fn depth_index(depth: Depth) -> usize {
    match depth {
        Depth::Closer => 0,
        Depth::Further => 1,
        Depth::NonCloserFurther => 2,
    }
}

/// The rules of a map's regions compiled for PP: for every (pair, relation) atom, the rules
/// that name it. A frame sets at most one atom per pair and kind, so a rule's hits are the
/// predicates it satisfies (alternatives of one predicate count once) and Φ is hits over the
/// rule's length. Only the rules of the frame's few atoms are touched, so a frame costs what it
/// observes, not the size of the map. Gives exactly what [`perceptual_procedure`] gives over
/// the same rules.
#[derive(Debug, Clone, Default)]
pub struct RuleSet {
    /// Pairs the atoms cover.
    pairs: usize,
    /// `atom_start[a]..atom_start[a + 1]` indexes `postings` for atom `a`.
    atom_start: Vec<u32>,
    /// The rules naming each atom, ascending, each rule once per atom.
    postings: Vec<u32>,
    /// Predicates per rule, alternatives counted once (Φ's denominator).
    lengths: Vec<u32>,
}

impl RuleSet {
    /// Compiles `rules` (`rules[i]` is region i's rule).
    pub fn new<'a>(rules: impl IntoIterator<Item = &'a [Predicate]>) -> RuleSet {
        let rules: Vec<&[Predicate]> = rules.into_iter().collect();
        let pairs = rules
            .iter()
            .flat_map(|r| r.iter().map(Predicate::pair))
            .max()
            .map_or(0, |p| p + 1);
        let mut entries: Vec<(u32, u32)> = Vec::new();
        let mut lengths = Vec::with_capacity(rules.len());
        let mut slots: Vec<(usize, u8)> = Vec::new();
        for (i, rule) in rules.iter().enumerate() {
            slots.clear();
            for p in rule.iter() {
                entries.push((atom(p) as u32, i as u32));
                slots.push((p.pair(), kind(p)));
            }
            // Sorted, not searched: observable rules run to thousands of predicates.
            slots.sort_unstable();
            slots.dedup();
            lengths.push(slots.len() as u32);
        }
        entries.sort_unstable();
        entries.dedup();
        let mut atom_start = vec![0u32; pairs * ATOMS_PER_PAIR + 1];
        for &(a, _) in &entries {
            atom_start[a as usize + 1] += 1;
        }
        for a in 1..atom_start.len() {
            atom_start[a] += atom_start[a - 1];
        }
        RuleSet {
            pairs,
            atom_start,
            postings: entries.into_iter().map(|(_, r)| r).collect(),
            lengths,
        }
    }

    /// The rules of `qmap`'s mapped regions, in region order.
    pub fn from_map(qmap: &QualitativeMap) -> RuleSet {
        let rules: Vec<Vec<Predicate>> = qmap
            .mapped_regions()
            .iter()
            .map(|r| r.predicates())
            .collect();
        RuleSet::new(rules.iter().map(Vec::as_slice))
    }

    /// Number of rules.
    pub fn len(&self) -> usize {
        self.lengths.len()
    }

    /// True when there are no rules.
    pub fn is_empty(&self) -> bool {
        self.lengths.is_empty()
    }

    /// PP's evidence for a frame, as [`perceptual_procedure`] over the compiled rules.
    pub fn evidence(&self, observation: &Observation) -> Option<Evidence> {
        if !observation.has_pairs() {
            return None;
        }
        // Counts on the stack for maps of up to 1,024 regions (no allocation per frame).
        let n = self.lengths.len();
        let mut on_stack = [0u32; 1024];
        let mut on_heap = Vec::new();
        let counts: &mut [u32] = if n <= on_stack.len() {
            &mut on_stack[..n]
        } else {
            on_heap.resize(n, 0);
            &mut on_heap
        };
        for (pair, o) in observation.pairs.iter().enumerate().take(self.pairs) {
            let Some(o) = o else { continue };
            let base = pair * ATOMS_PER_PAIR;
            let offsets = [
                o.occlusion.map(|r| r.code() as usize),
                o.side.map(|s| 14 + side_index(s)),
                o.depth.map(|d| 17 + depth_index(d)),
            ];
            for offset in offsets.into_iter().flatten() {
                let a = base + offset;
                let (s, e) = (self.atom_start[a] as usize, self.atom_start[a + 1] as usize);
                for &rule in &self.postings[s..e] {
                    counts[rule as usize] += 1;
                }
            }
        }
        let mut best = Evidence {
            regions: Vec::new(),
            phi: 0.0,
        };
        // Only rules with hits, in region order (a rule without hits scores 0, which never
        // enters the tie set): on a large map most rules have none, and a branch per rule
        // cost more than this mask of 64 at a time.
        for (w, chunk) in counts.chunks(64).enumerate() {
            let mut bits = chunk
                .iter()
                .enumerate()
                .fold(0u64, |m, (k, &c)| m | (u64::from(c != 0) << k));
            while bits != 0 {
                let i = 64 * w + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let v = f64::from(counts[i]) / f64::from(self.lengths[i]);
                if v > best.phi + 1e-12 {
                    best.regions.clear();
                    best.regions.push(i);
                    best.phi = v;
                } else if (v - best.phi).abs() <= 1e-12 {
                    best.regions.push(i);
                }
            }
        }
        (!best.regions.is_empty()).then_some(best)
    }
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
            views: Vec::new(),
        };
        assert!((phi(&rule, &obs) - 0.75).abs() < 1e-12);
    }

    /// Three regions by hand: R1 and R2 differ only in a pair the camera never sees from R2,
    /// R3 in the other pair. PP's full rules tie R1 and R2 on a frame showing R2's one pair;
    /// the view rules give R2 alone Φ = 1.
    #[test]
    fn view_rules_score_what_each_region_sees() {
        let rel = |side| PairRelation {
            occlusion: Occlusion::Disconnected,
            side,
            depth: Depth::Closer,
        };
        let rules = vec![
            rule_of(&[rel(Side::Left), rel(Side::Left)]),
            rule_of(&[rel(Side::Left), rel(Side::Right)]),
            rule_of(&[rel(Side::Right), rel(Side::Right)]),
        ];
        // From R2 the camera sees only pair 0.
        let view = view_rules(&rules, &[vec![0, 1], vec![0], vec![0, 1]]);
        assert_eq!(view[0].len(), 6);
        assert_eq!(view[1].len(), 3);
        assert!(view[1].iter().all(|p| p.pair() == 0));
        let frame = Observation {
            pairs: vec![
                seen(
                    Occlusion::Disconnected,
                    Some(Side::Left),
                    Some(Depth::Closer),
                ),
                None,
            ],
            landmarks_seen: 2,
            seen_mask: 0b11,
            views: Vec::new(),
        };
        let full = perceptual_procedure(rules.iter().map(Vec::as_slice), &frame).expect("some");
        assert_eq!((full.regions.clone(), full.phi), (vec![0, 1], 0.5));
        let v = RuleSet::new(view.iter().map(Vec::as_slice))
            .evidence(&frame)
            .expect("some");
        assert_eq!((v.regions, v.phi), (vec![1], 1.0));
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
            views: Vec::new(),
        };
        assert_eq!(perceptual_procedure(rules.clone(), &empty), None);
        let occ_only = Observation {
            pairs: vec![seen(Occlusion::Disconnected, None, None)],
            landmarks_seen: 2,
            seen_mask: 0,
            views: Vec::new(),
        };
        let e = perceptual_procedure(rules, &occ_only).expect("evidence");
        assert_eq!(e.regions, vec![0, 1]);
        assert_eq!(e.answer(), Some(0));
        assert!((e.phi - 1.0 / 3.0).abs() < 1e-12);
    }
}
