//! The qualitative relations between an ordered pair of landmarks seen from a viewpoint.
//!
//! Names follow DESIGN.md: 8 ROC names (which with argument order cover the 14 relations of the
//! convex subset), `Left`/`Right`/`NonLeftRight` and `Closer`/`Further`/`NonCloserFurther`.

use std::fmt;

/// RCC8 between two 1-D angular images.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Rcc8 {
    /// Disconnected: a gap wider than the angular tolerance.
    Dc,
    /// Externally connected: the gap or overlap is within the tolerance.
    Ec,
    /// Partial overlap.
    Po,
    /// First a tangential proper part of the second (one endpoint shared).
    Tpp,
    /// First strictly inside the second.
    Ntpp,
    /// Second a tangential proper part of the first.
    Tppi,
    /// Second strictly inside the first.
    Ntppi,
    /// Both endpoints shared.
    Eq,
}

/// The ROC name of an occlusion relation between convex bodies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RocName {
    /// Images disconnected.
    NonOccludesDc,
    /// Images touch.
    NonOccludesEc,
    /// The occluder's image partially overlaps the occluded one's.
    PartiallyOccludesPo,
    /// The occluder's image is a tangential proper part of the occluded one's.
    PartiallyOccludesTpp,
    /// The occluder's image is strictly inside the occluded one's.
    PartiallyOccludesNtpp,
    /// The occluded image is a tangential proper part of the occluder's.
    TotallyOccludesTppi,
    /// The images are equal.
    TotallyOccludesEq,
    /// The occluded image is strictly inside the occluder's.
    TotallyOccludesNtppi,
}

impl RocName {
    /// All names, in declaration order.
    pub const ALL: [RocName; 8] = [
        RocName::NonOccludesDc,
        RocName::NonOccludesEc,
        RocName::PartiallyOccludesPo,
        RocName::PartiallyOccludesTpp,
        RocName::PartiallyOccludesNtpp,
        RocName::TotallyOccludesTppi,
        RocName::TotallyOccludesEq,
        RocName::TotallyOccludesNtppi,
    ];

    /// The name as written in rules, e.g. `PartiallyOccludesPO`.
    pub fn as_str(self) -> &'static str {
        match self {
            RocName::NonOccludesDc => "NonOccludesDC",
            RocName::NonOccludesEc => "NonOccludesEC",
            RocName::PartiallyOccludesPo => "PartiallyOccludesPO",
            RocName::PartiallyOccludesTpp => "PartiallyOccludesTPP",
            RocName::PartiallyOccludesNtpp => "PartiallyOccludesNTPP",
            RocName::TotallyOccludesTppi => "TotallyOccludesTPPI",
            RocName::TotallyOccludesEq => "TotallyOccludesEQ",
            RocName::TotallyOccludesNtppi => "TotallyOccludesNTPPI",
        }
    }

    /// True for the `TotallyOccludes*` names: the occluded body is not visible at all.
    pub fn is_total(self) -> bool {
        matches!(
            self,
            RocName::TotallyOccludesTppi
                | RocName::TotallyOccludesEq
                | RocName::TotallyOccludesNtppi
        )
    }
}

/// Which member of an ordered pair `(x, y)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Member {
    /// `x`, the first landmark of the pair in map order.
    First,
    /// `y`, the second.
    Second,
}

/// The occlusion relation of an ordered pair `(x, y)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Occlusion {
    /// `NonOccludesDC(x,y)`.
    Disconnected,
    /// `NonOccludesEC(x,y)`.
    Touching,
    /// The images overlap; `front` is nearer along rays through the overlap, and `rcc` is
    /// RCC8(image(front), image(back)), one of PO, TPP, NTPP, TPPI, EQ, NTPPI.
    Occludes {
        /// The occluder.
        front: Member,
        /// RCC8 of the occluder's image to the occluded one's.
        rcc: Rcc8,
    },
}

impl Occlusion {
    /// The ROC name.
    pub fn name(self) -> RocName {
        match self {
            Occlusion::Disconnected => RocName::NonOccludesDc,
            Occlusion::Touching => RocName::NonOccludesEc,
            Occlusion::Occludes { rcc, .. } => match rcc {
                Rcc8::Po => RocName::PartiallyOccludesPo,
                Rcc8::Tpp => RocName::PartiallyOccludesTpp,
                Rcc8::Ntpp => RocName::PartiallyOccludesNtpp,
                Rcc8::Tppi => RocName::TotallyOccludesTppi,
                Rcc8::Eq => RocName::TotallyOccludesEq,
                Rcc8::Ntppi => RocName::TotallyOccludesNtppi,
                // Not produced for overlapping images; named as what they are.
                Rcc8::Dc => RocName::NonOccludesDc,
                Rcc8::Ec => RocName::NonOccludesEc,
            },
        }
    }

    /// All 14 relations of the convex subset.
    pub fn all() -> impl Iterator<Item = Occlusion> {
        let overlapping = [
            Rcc8::Po,
            Rcc8::Tpp,
            Rcc8::Ntpp,
            Rcc8::Tppi,
            Rcc8::Eq,
            Rcc8::Ntppi,
        ];
        [Occlusion::Disconnected, Occlusion::Touching]
            .into_iter()
            .chain(
                [Member::First, Member::Second]
                    .into_iter()
                    .flat_map(move |front| {
                        overlapping
                            .into_iter()
                            .map(move |rcc| Occlusion::Occludes { front, rcc })
                    }),
            )
    }

    /// A dense code in `0..14`, stable across versions (used in signatures).
    pub fn code(self) -> u8 {
        match self {
            Occlusion::Disconnected => 0,
            Occlusion::Touching => 1,
            Occlusion::Occludes { front, rcc } => {
                let r = match rcc {
                    Rcc8::Po => 0,
                    Rcc8::Tpp => 1,
                    Rcc8::Ntpp => 2,
                    Rcc8::Tppi => 3,
                    Rcc8::Eq => 4,
                    Rcc8::Ntppi => 5,
                    Rcc8::Dc | Rcc8::Ec => 0,
                };
                2 + r + if front == Member::Second { 6 } else { 0 }
            }
        }
    }

    /// Inverse of [`Occlusion::code`].
    pub fn from_code(code: u8) -> Option<Occlusion> {
        Occlusion::all().find(|o| o.code() == code)
    }
}

/// Relative bearing of the centroids: is `x` left of `y`?
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    /// `Left(x,y)`: x counter-clockwise of y by more than the tolerance.
    Left,
    /// `Right(x,y)`.
    Right,
    /// `NonLeftRight(x,y)`: bearings within the tolerance, or opposite within it.
    NonLeftRight,
}

/// Relative distance of the centroids: is `x` closer than `y`?
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Depth {
    /// `Closer(x,y)`: x nearer by more than the depth tolerance.
    Closer,
    /// `Further(x,y)`.
    Further,
    /// `NonCloserFurther(x,y)`.
    NonCloserFurther,
}

impl Side {
    /// The relation's name.
    pub fn as_str(self) -> &'static str {
        match self {
            Side::Left => "Left",
            Side::Right => "Right",
            Side::NonLeftRight => "NonLeftRight",
        }
    }
    fn code(self) -> u8 {
        self as u8
    }
}

impl Depth {
    /// The relation's name.
    pub fn as_str(self) -> &'static str {
        match self {
            Depth::Closer => "Closer",
            Depth::Further => "Further",
            Depth::NonCloserFurther => "NonCloserFurther",
        }
    }
    fn code(self) -> u8 {
        self as u8
    }
}

/// Everything a viewpoint says about one ordered pair `(x, y)` of landmarks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PairRelation {
    /// The occlusion relation.
    pub occlusion: Occlusion,
    /// Left/Right of x relative to y.
    pub side: Side,
    /// Closer/Further of x relative to y.
    pub depth: Depth,
}

impl PairRelation {
    /// A dense code in `0..126`, stable across versions: one byte of a signature.
    pub fn code(self) -> u8 {
        self.occlusion.code() * 9 + self.side.code() * 3 + self.depth.code()
    }

    /// The three predicates as text, `x` and `y` being the pair's ids in map order.
    pub fn predicates(self, x: &str, y: &str) -> [String; 3] {
        [
            occlusion_text(self.occlusion, x, y),
            format!("{}({x},{y})", self.side.as_str()),
            format!("{}({x},{y})", self.depth.as_str()),
        ]
    }
}

/// The occlusion relation as text: occluder first, `NonOccludes*` as `(x,y)`.
pub fn occlusion_text(occlusion: Occlusion, x: &str, y: &str) -> String {
    let name = occlusion.name().as_str();
    match occlusion {
        Occlusion::Occludes {
            front: Member::Second,
            ..
        } => format!("{name}({y},{x})"),
        _ => format!("{name}({x},{y})"),
    }
}

impl fmt::Display for Rcc8 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self {
            Rcc8::Dc => "DC",
            Rcc8::Ec => "EC",
            Rcc8::Po => "PO",
            Rcc8::Tpp => "TPP",
            Rcc8::Ntpp => "NTPP",
            Rcc8::Tppi => "TPPI",
            Rcc8::Ntppi => "NTPPI",
            Rcc8::Eq => "EQ",
        };
        f.write_str(s)
    }
}

/// RCC8 between two 1-D intervals `[a0, a1]` and `[b0, b1]` with endpoints within `tol` equal.
///
/// Assumes each interval is wider than `2·tol` (true for every landmark within a map's
/// bounds at the tolerances maps use); narrower ones come out DC or EC.
#[inline]
pub fn rcc8_of_intervals(a0: f64, a1: f64, b0: f64, b1: f64, tol: f64) -> Rcc8 {
    let gap = a0.max(b0) - a1.min(b1);
    if gap > tol {
        return Rcc8::Dc;
    }
    if gap >= -tol {
        return Rcc8::Ec;
    }
    let lo = cmp_tol(a0, b0, tol);
    let hi = cmp_tol(a1, b1, tol);
    use std::cmp::Ordering::*;
    match (lo, hi) {
        (Equal, Equal) => Rcc8::Eq,
        (Greater, Less) => Rcc8::Ntpp,
        (Equal, Less) | (Greater, Equal) => Rcc8::Tpp,
        (Less, Greater) => Rcc8::Ntppi,
        (Equal, Greater) | (Less, Equal) => Rcc8::Tppi,
        (Less, Less) | (Greater, Greater) => Rcc8::Po,
    }
}

#[inline]
fn cmp_tol(u: f64, v: f64, tol: f64) -> std::cmp::Ordering {
    if u < v - tol {
        std::cmp::Ordering::Less
    } else if u > v + tol {
        std::cmp::Ordering::Greater
    } else {
        std::cmp::Ordering::Equal
    }
}

impl PairRelation {
    /// Inverse of [`PairRelation::code`].
    pub fn from_code(code: u8) -> Option<PairRelation> {
        let occlusion = Occlusion::from_code(code / 9)?;
        let side = [Side::Left, Side::Right, Side::NonLeftRight][((code % 9) / 3) as usize];
        let depth = [Depth::Closer, Depth::Further, Depth::NonCloserFurther][(code % 3) as usize];
        Some(PairRelation {
            occlusion,
            side,
            depth,
        })
    }
}

/// One predicate of a region's rule, about pair `pair` of [`crate::Map::pairs`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Predicate {
    /// The pair's occlusion relation.
    Occlusion {
        /// Pair index.
        pair: usize,
        /// The relation.
        relation: Occlusion,
    },
    /// The pair's Left/Right relation.
    Side {
        /// Pair index.
        pair: usize,
        /// The relation.
        side: Side,
    },
    /// The pair's Closer/Further relation.
    Depth {
        /// Pair index.
        pair: usize,
        /// The relation.
        depth: Depth,
    },
}

/// Slots per pair in the flat relation arrays of [`Predicate::slot_code`]: occlusion, side,
/// depth.
pub const SLOTS_PER_PAIR: usize = 3;

impl Predicate {
    /// The pair the predicate is about.
    pub fn pair(&self) -> usize {
        match *self {
            Predicate::Occlusion { pair, .. }
            | Predicate::Side { pair, .. }
            | Predicate::Depth { pair, .. } => pair,
        }
    }

    /// The predicate in flat relation arrays of [`SLOTS_PER_PAIR`] slots per pair: `(slot,
    /// code)`. Slot `3·pair` holds the occlusion relation ([`Occlusion::code`], `0..14`),
    /// `3·pair + 1` the side (Left 0, Right 1, NonLeftRight 2), `3·pair + 2` the depth
    /// (Closer 0, Further 1, NonCloserFurther 2).
    pub fn slot_code(&self) -> (usize, i16) {
        match *self {
            Predicate::Occlusion { pair, relation } => (3 * pair, i16::from(relation.code())),
            Predicate::Side { pair, side } => (3 * pair + 1, side as i16),
            Predicate::Depth { pair, depth } => (3 * pair + 2, depth as i16),
        }
    }

    /// The predicate as text, `x` and `y` being the pair's ids in map order.
    pub fn text(&self, x: &str, y: &str) -> String {
        match *self {
            Predicate::Occlusion { relation, .. } => occlusion_text(relation, x, y),
            Predicate::Side { side, .. } => format!("{}({x},{y})", side.as_str()),
            Predicate::Depth { depth, .. } => format!("{}({x},{y})", depth.as_str()),
        }
    }
}

/// The rule of a signature, as the paper writes rules: every pair's occlusion relation, and
/// its Left/Right and Closer/Further unless the pair is totally occluded (the hidden body's
/// position cannot be seen; the paper's rule (2) states only `TotallyOccludesNTPPI(b,g)`).
pub fn rule_of(signature: &[PairRelation]) -> Vec<Predicate> {
    let mut out = Vec::with_capacity(3 * signature.len());
    for (pair, r) in signature.iter().enumerate() {
        out.push(Predicate::Occlusion {
            pair,
            relation: r.occlusion,
        });
        if !r.occlusion.name().is_total() {
            out.push(Predicate::Side { pair, side: r.side });
            out.push(Predicate::Depth {
                pair,
                depth: r.depth,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_dense_and_invertible() {
        let all: Vec<Occlusion> = Occlusion::all().collect();
        assert_eq!(all.len(), 14);
        for (i, o) in all.iter().enumerate() {
            assert_eq!(o.code() as usize, i);
            assert_eq!(Occlusion::from_code(o.code()), Some(*o));
        }
    }

    #[test]
    fn text_puts_occluder_first() {
        let o = Occlusion::Occludes {
            front: Member::Second,
            rcc: Rcc8::Po,
        };
        assert_eq!(occlusion_text(o, "r", "g"), "PartiallyOccludesPO(g,r)");
        assert_eq!(
            occlusion_text(Occlusion::Disconnected, "r", "g"),
            "NonOccludesDC(r,g)"
        );
        let rel = PairRelation {
            occlusion: o,
            side: Side::Left,
            depth: Depth::Closer,
        };
        assert_eq!(
            rel.predicates("r", "g"),
            ["PartiallyOccludesPO(g,r)", "Left(r,g)", "Closer(r,g)"]
        );
    }

    #[test]
    fn interval_relations_follow_rcc8() {
        let t = 0.01;
        assert_eq!(rcc8_of_intervals(0.0, 1.0, 1.5, 2.0, t), Rcc8::Dc);
        assert_eq!(rcc8_of_intervals(0.0, 1.0, 1.005, 2.0, t), Rcc8::Ec);
        assert_eq!(rcc8_of_intervals(0.0, 1.0, 0.5, 2.0, t), Rcc8::Po);
        assert_eq!(rcc8_of_intervals(0.2, 0.8, 0.0, 1.0, t), Rcc8::Ntpp);
        assert_eq!(rcc8_of_intervals(0.0, 0.8, 0.0, 1.0, t), Rcc8::Tpp);
        assert_eq!(rcc8_of_intervals(0.0, 1.0, 0.2, 0.8, t), Rcc8::Ntppi);
        assert_eq!(rcc8_of_intervals(0.0, 1.0, 0.0, 0.8, t), Rcc8::Tppi);
        assert_eq!(rcc8_of_intervals(0.0, 1.0, 0.005, 0.995, t), Rcc8::Eq);
    }
}
