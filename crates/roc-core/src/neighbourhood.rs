//! The ROC conceptual neighbourhood: which relations a continuously moving viewpoint can pass
//! between directly.
//!
//! The images are 1-D intervals whose endpoints move continuously with the viewpoint; a
//! generic path changes one endpoint comparison at a time, which gives the interval form of
//! the RCC8 diagram: DC–EC–PO, PO–TPP–NTPP, PO–TPPI–NTPPI, TPP–EQ–TPPI. The occluder can only
//! change while the images do not overlap (for disjoint convex bodies the viewpoints where x
//! occludes y and those where y occludes x are separated by viewpoints seeing them apart), so
//! EC meets PO of either occluder and the overlapping relations connect only for one occluder.

use crate::relation::{Depth, Member, Occlusion, PairRelation, Rcc8, Side};

/// True when a viewpoint can pass directly between the two RCC8 relations of 1-D images.
pub fn rcc8_adjacent(a: Rcc8, b: Rcc8) -> bool {
    use Rcc8::*;
    matches!(
        (a, b),
        (Dc, Ec)
            | (Ec, Dc)
            | (Ec, Po)
            | (Po, Ec)
            | (Po, Tpp)
            | (Tpp, Po)
            | (Po, Tppi)
            | (Tppi, Po)
            | (Tpp, Ntpp)
            | (Ntpp, Tpp)
            | (Tppi, Ntppi)
            | (Ntppi, Tppi)
            | (Tpp, Eq)
            | (Eq, Tpp)
            | (Tppi, Eq)
            | (Eq, Tppi)
    )
}

/// True when the two occlusion relations are neighbours in the ROC diagram (not equal).
pub fn occlusion_adjacent(a: Occlusion, b: Occlusion) -> bool {
    use Occlusion::*;
    match (a, b) {
        (Disconnected, Touching) | (Touching, Disconnected) => true,
        (Touching, Occludes { rcc, .. }) | (Occludes { rcc, .. }, Touching) => rcc == Rcc8::Po,
        (Occludes { front: f1, rcc: r1 }, Occludes { front: f2, rcc: r2 }) => {
            f1 == f2 && rcc8_adjacent(r1, r2)
        }
        _ => false,
    }
}

/// True when the two Left/Right relations are neighbours (Left–NonLeftRight–Right).
pub fn side_adjacent(a: Side, b: Side) -> bool {
    a != b && (a == Side::NonLeftRight || b == Side::NonLeftRight)
}

/// True when the two Closer/Further relations are neighbours.
pub fn depth_adjacent(a: Depth, b: Depth) -> bool {
    a != b && (a == Depth::NonCloserFurther || b == Depth::NonCloserFurther)
}

/// True for relations that hold only in thin bands (zero area when the tolerances are 0):
/// EC, TPP, TPPI and EQ images, NonLeftRight, NonCloserFurther.
pub fn occlusion_is_band(o: Occlusion) -> bool {
    match o {
        Occlusion::Touching => true,
        Occlusion::Occludes { rcc, .. } => matches!(rcc, Rcc8::Tpp | Rcc8::Tppi | Rcc8::Eq),
        Occlusion::Disconnected => false,
    }
}

/// The number of diagram steps between two occlusion relations (0 when equal).
pub fn occlusion_distance(a: Occlusion, b: Occlusion) -> u32 {
    // Breadth-first search over the 14 relations, done once: filters ask for all 196 pairs
    // each time one is built.
    static TABLE: std::sync::OnceLock<[[u8; 14]; 14]> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let nodes: Vec<Occlusion> = Occlusion::all().collect();
        let mut table = [[u8::MAX; 14]; 14];
        for &from in &nodes {
            let dist = &mut table[from.code() as usize];
            dist[from.code() as usize] = 0;
            let mut queue = std::collections::VecDeque::from([from]);
            while let Some(n) = queue.pop_front() {
                let d = dist[n.code() as usize];
                for &m in &nodes {
                    if occlusion_adjacent(n, m) && dist[m.code() as usize] == u8::MAX {
                        dist[m.code() as usize] = d + 1;
                        queue.push_back(m);
                    }
                }
            }
        }
        table
    });
    match table[a.code() as usize][b.code() as usize] {
        u8::MAX => u32::MAX,
        d => u32::from(d),
    }
}

/// The number of steps between two Left/Right (or Closer/Further) relations: 0, 1 or 2.
fn three_step(a_mid: bool, b_mid: bool, equal: bool) -> u32 {
    if equal {
        0
    } else if a_mid || b_mid {
        1
    } else {
        2
    }
}

/// Steps between two pair relations: the sum over occlusion, side and depth.
pub fn pair_distance(a: PairRelation, b: PairRelation) -> u32 {
    occlusion_distance(a.occlusion, b.occlusion)
        + three_step(
            a.side == Side::NonLeftRight,
            b.side == Side::NonLeftRight,
            a.side == b.side,
        )
        + three_step(
            a.depth == Depth::NonCloserFurther,
            b.depth == Depth::NonCloserFurther,
            a.depth == b.depth,
        )
}

/// True when `b` can be reached from `a` in the diagram through band relations only
/// ([`occlusion_is_band`]): what a sampled path shows when it steps over a band thinner than
/// its step. (Side and depth changes always pass only through their bands.)
pub fn occlusion_reachable_through_bands(a: Occlusion, b: Occlusion) -> bool {
    if a == b {
        return true;
    }
    let mut seen = [false; 14];
    seen[a.code() as usize] = true;
    let mut stack = vec![a];
    while let Some(n) = stack.pop() {
        for m in Occlusion::all() {
            if !occlusion_adjacent(n, m) || seen[m.code() as usize] {
                continue;
            }
            if m == b {
                return true;
            }
            seen[m.code() as usize] = true;
            if occlusion_is_band(m) {
                stack.push(m);
            }
        }
    }
    false
}

/// The occluder as a landmark of the pair, if any.
pub fn front_of(o: Occlusion) -> Option<Member> {
    match o {
        Occlusion::Occludes { front, .. } => Some(front),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagram_is_symmetric_and_connected() {
        let all: Vec<Occlusion> = Occlusion::all().collect();
        for &a in &all {
            assert!(!occlusion_adjacent(a, a));
            for &b in &all {
                assert_eq!(occlusion_adjacent(a, b), occlusion_adjacent(b, a));
                assert!(occlusion_distance(a, b) < 14, "{a:?} {b:?} unreachable");
            }
        }
    }

    #[test]
    fn changing_occluder_passes_through_touching() {
        let po = |front| Occlusion::Occludes {
            front,
            rcc: Rcc8::Po,
        };
        assert_eq!(occlusion_distance(po(Member::First), po(Member::Second)), 2);
        assert_eq!(
            occlusion_distance(Occlusion::Disconnected, po(Member::First)),
            2
        );
        let ntppi = Occlusion::Occludes {
            front: Member::First,
            rcc: Rcc8::Ntppi,
        };
        let ntpp = Occlusion::Occludes {
            front: Member::First,
            rcc: Rcc8::Ntpp,
        };
        // NTPPI -> TPPI -> EQ -> TPP -> NTPP, or through PO: 4 steps either way.
        assert_eq!(occlusion_distance(ntppi, ntpp), 4);
    }
}
