//! The qualitative map: regions of equal signature, their rules, geometry and adjacency.

use nalgebra::Point2;

use crate::map::Map;
use crate::raster::Grid;
use std::collections::HashMap;

use crate::observable::{SOMETHING_IN_RANGE, encode_observable};
use crate::relation::{PairRelation, Predicate};
use crate::rule::{PairRule, predicates_of};
use crate::spec::RelationModel;
use crate::viewpoint::{View, observe};

/// Options of region derivation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeriveOptions {
    /// Side of a sampling cell, m. Areas, centroids and boundaries are exact to about this
    /// length (see the crate docs for the error bounds).
    pub resolution: f64,
    /// Overrides the map's relation model (`perception.relations`) when set.
    pub relations: Option<RelationModel>,
    /// Threads sampling the grid; 0 = one per core.
    pub threads: usize,
}

impl Default for DeriveOptions {
    fn default() -> Self {
        DeriveOptions {
            resolution: 0.05,
            relations: None,
            threads: 0,
        }
    }
}

/// A mapped region's neighbour and the boundary they share.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Index into [`QualitativeMap::regions`].
    pub region: usize,
    /// Length of the shared boundary, m. For neighbours met through negligible regions, the
    /// length of the boundary after those regions are shared out to their nearest mapped one.
    pub shared_length: f64,
    /// True when the two regions touch directly, false when only through negligible regions.
    pub direct: bool,
}

/// One region: a maximal connected set of viewpoints with one signature.
#[derive(Debug, Clone)]
pub struct Region {
    /// `R1..RN` for mapped regions, `N1..NM` for negligible ones.
    pub id: String,
    /// True when the region can hold the robot's disc.
    pub mapped: bool,
    /// One relation per pair of [`Map::pairs`]. With observable relations: the region's
    /// own relation for the pairs of its rule, the relation at its label point for the
    /// others (not co-observable there).
    pub signature: Vec<PairRelation>,
    /// What PP checks: the pairs co-observable in the region (every pair with full
    /// relations), each with its allowed relations.
    pub rule: Vec<PairRule>,
    /// Area, m².
    pub area: f64,
    /// Area centroid (may lie outside a non-convex region), m.
    pub centroid: Point2<f64>,
    /// The point farthest from the region's boundary: a safe place for its label, m.
    pub label_point: Point2<f64>,
    /// Radius of the largest disc inside the region (to within a cell), m.
    pub inscribed_radius: f64,
    /// Boundary loops (outer counter-clockwise, holes clockwise), simplified to the resolution.
    pub loops: Vec<Vec<Point2<f64>>>,
    /// Neighbours, by index. For mapped regions: mapped neighbours, direct or through
    /// negligible regions. For negligible ones: every region they touch.
    pub neighbours: Vec<Neighbour>,
    /// Other mapped regions with the same rule (the same predicates): perceptual aliasing, as
    /// PP tells regions apart only by their rules.
    pub aliases: Vec<usize>,
}

impl Region {
    /// The outer boundary (the loop of largest area), counter-clockwise.
    pub fn outline(&self) -> &[Point2<f64>] {
        crate::raster::outer_loop(&self.loops)
    }

    /// The boundaries of its holes (footprints or other regions inside it), clockwise: the
    /// region is the outline less these.
    pub fn holes(&self) -> impl Iterator<Item = &[Point2<f64>]> {
        let outer = self.outline().as_ptr();
        self.loops
            .iter()
            .filter(move |l| l.as_ptr() != outer)
            .map(Vec::as_slice)
    }

    /// The rule's predicates (see [`predicates_of`]): what PP checks. With full relations
    /// this is [`crate::rule_of`] of the signature.
    pub fn predicates(&self) -> Vec<Predicate> {
        predicates_of(&self.rule)
    }

    /// The rule's predicates as text, pairs in map order; alternatives as `(A ∨ B)`.
    pub fn rule(&self, map: &Map) -> Vec<String> {
        let predicates = self.predicates();
        let mut out: Vec<String> = Vec::with_capacity(predicates.len());
        let mut group: Vec<String> = Vec::new();
        let flush = |group: &mut Vec<String>, out: &mut Vec<String>| match group.len() {
            0 => {}
            1 => out.push(group.remove(0)),
            _ => {
                out.push(format!("({})", group.join(" \u{2228} ")));
                group.clear();
            }
        };
        for (k, p) in predicates.iter().enumerate() {
            let (i, j) = map.pairs()[p.pair()];
            group.push(p.text(&map.landmarks()[i].id, &map.landmarks()[j].id));
            let same_slot = predicates
                .get(k + 1)
                .is_some_and(|q| q.pair() == p.pair() && same_kind(p, q));
            if !same_slot {
                flush(&mut group, &mut out);
            }
        }
        out
    }

    /// The rule as the paper writes it: `located(R1) ← A ∧ B ∧ …`.
    pub fn rule_text(&self, map: &Map) -> String {
        format!(
            "located({}) \u{2190} {}",
            self.id,
            self.rule(map).join(" \u{2227} ")
        )
    }
}

fn same_kind(a: &Predicate, b: &Predicate) -> bool {
    std::mem::discriminant(a) == std::mem::discriminant(b)
}

/// A signature as relation text, pairs in map order.
pub fn signature_text(map: &Map, signature: &[PairRelation]) -> Vec<String> {
    map.pairs()
        .iter()
        .zip(signature)
        .flat_map(|(&(i, j), rel)| rel.predicates(&map.landmarks()[i].id, &map.landmarks()[j].id))
        .collect()
}

/// Where a point is on the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// In this mapped region (index into [`QualitativeMap::regions`]).
    Mapped(usize),
    /// In a negligible region: the index when the sampling resolved it, `None` for a sliver
    /// thinner than a cell.
    Negligible(Option<usize>),
    /// Inside this landmark's footprint.
    Inside(usize),
    /// Outside the map's bounds.
    Outside,
}

/// A map with its derived regions. Mapped regions come first, `R1..RN` at indices `0..N`,
/// then negligible ones.
#[derive(Debug, Clone)]
pub struct QualitativeMap {
    pub(crate) map: Map,
    pub(crate) options: DeriveOptions,
    pub(crate) grid: Grid,
    /// Region index of each cell; `INSIDE - k` for cells in landmark `k`.
    pub(crate) cells: Vec<u32>,
    /// The nearest mapped region of each cell ([`NO_REGION`] in footprints).
    pub(crate) home: Vec<u32>,
    pub(crate) regions: Vec<Region>,
    pub(crate) mapped: usize,
    /// Observable relations: the encoded signatures sampled, and their ids.
    pub(crate) table: Vec<Vec<u8>>,
    pub(crate) table_index: HashMap<Vec<u8>, u32>,
    /// Observable relations: per region, the ids of the signatures it holds.
    pub(crate) variants: Vec<Vec<u32>>,
    /// Observable relations: per cell, the id of its sampled signature (row-major; inside
    /// landmark `k`, `u32::MAX - k`).
    pub(crate) cell_signatures: Vec<u32>,
    /// The footprints' bounding boxes (observable point location).
    pub(crate) boxes: Vec<(Point2<f64>, Point2<f64>)>,
}

/// How much of the free space the mapped regions cover.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coverage {
    /// Free area inside the bounds (outside every footprint), m².
    pub free_area: f64,
    /// Of it, inside mapped regions, m².
    pub mapped_area: f64,
    /// Free area where no landmark is within `camera.max_range` (observable relations;
    /// 0 with full relations), m².
    pub out_of_range_area: f64,
}

impl Coverage {
    /// Share of the free area that is mapped, in `[0, 1]`.
    pub fn mapped_share(&self) -> f64 {
        if self.free_area > 0.0 {
            self.mapped_area / self.free_area
        } else {
            0.0
        }
    }
}

/// Cell label of cells inside landmark 0; landmark `k` is `INSIDE - k`.
pub(crate) const INSIDE: u32 = u32::MAX;

/// "No region" in per-cell tables.
pub const NO_REGION: u32 = u32::MAX;

impl QualitativeMap {
    /// The map the regions were derived from.
    pub fn map(&self) -> &Map {
        &self.map
    }
    /// The options used.
    pub fn options(&self) -> DeriveOptions {
        self.options
    }
    /// The sampling grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }
    /// All regions: mapped (`R1..RN`) then negligible (`N1..`).
    pub fn regions(&self) -> &[Region] {
        &self.regions
    }
    /// The mapped regions, `R1..RN`: the states of the filter.
    pub fn mapped_regions(&self) -> &[Region] {
        &self.regions[..self.mapped]
    }
    /// The index of the region with this id.
    pub fn region_index(&self, id: &str) -> Option<usize> {
        self.regions.iter().position(|r| r.id == id)
    }

    /// Observable relations: the id of each cell's sampled observable signature, row-major
    /// over [`QualitativeMap::grid`] (ids ≥ [`QualitativeMap::signature_count`] inside
    /// footprints); `None` with full relations. Finer than the regions: a region holds many.
    pub fn cell_signatures(&self) -> Option<&[u32]> {
        (self.map.relations == RelationModel::Observable).then_some(&self.cell_signatures[..])
    }

    /// Number of distinct observable signatures sampled (0 with full relations).
    pub fn signature_count(&self) -> usize {
        self.table.len()
    }

    /// The co-observable pairs of sampled observable signature `id` with their relations, in
    /// pair order; empty for an unknown id.
    pub fn signature_pairs(&self, id: u32) -> impl Iterator<Item = (usize, PairRelation)> + '_ {
        crate::observable::decode_observable(
            self.table
                .get(id as usize)
                .map_or(&[][..], |v| v.as_slice()),
        )
    }

    /// Which relations the regions were derived from.
    pub fn relations(&self) -> RelationModel {
        self.map.relations
    }

    /// The free area, and how much of it the mapped regions cover.
    pub fn coverage(&self) -> Coverage {
        let cell = self.grid.hx * self.grid.hy;
        let inside_min = INSIDE - self.map.landmarks().len() as u32;
        let mut free = 0usize;
        let mut mapped = 0usize;
        for &c in &self.cells {
            if c <= inside_min {
                free += 1;
                mapped += usize::from((c as usize) < self.mapped);
            }
        }
        let out_of_range = if self.map.relations == RelationModel::Observable {
            let mut n = 0usize;
            for (k, region) in self.regions.iter().enumerate() {
                if region.rule.is_empty() {
                    let nothing = self.variants[k]
                        .iter()
                        .all(|&v| self.table[v as usize].first() != Some(&SOMETHING_IN_RANGE));
                    if nothing {
                        n += (region.area / cell).round() as usize;
                    }
                }
            }
            n
        } else {
            0
        };
        Coverage {
            free_area: free as f64 * cell,
            mapped_area: mapped as f64 * cell,
            out_of_range_area: out_of_range as f64 * cell,
        }
    }

    /// Locates `p`: the region whose signature `p` has, among the cells around `p`.
    ///
    /// With full relations the answer always agrees with [`observe`]: a mapped or resolved
    /// negligible region is returned only if its signature equals the relations seen from
    /// `p`. With observable relations, the region among the cells around `p` that holds
    /// `p`'s observable signature, else the region of `p`'s cell (every free point is in a
    /// region there; a sliver thinner than a cell was absorbed by its cell's region).
    pub fn locate(&self, p: Point2<f64>) -> Location {
        if !self.map.bounds.contains(p) {
            return Location::Outside;
        }
        if self.map.relations == RelationModel::Observable {
            return self.locate_observable(p);
        }
        let relations = match observe(&self.map, p) {
            View::Inside(k) => return Location::Inside(k),
            View::Relations(r) => r,
        };
        let Some((ci, cj)) = self.grid.cell_of(p) else {
            return Location::Outside;
        };
        // A point near a boundary may sit in a cell sampled on the other side: look around.
        let best = self.nearest_cell_around(p, (ci, cj), |label| {
            (self.regions[label].signature == relations).then_some(0.0)
        });
        match best {
            Some((_, r)) if r < self.mapped => Location::Mapped(r),
            Some((_, r)) => Location::Negligible(Some(r)),
            None => Location::Negligible(None),
        }
    }

    /// Among the free cells within two of `(ci, cj)`, the region of the one nearest `p` plus
    /// `penalty(region)`; cells whose penalty is `None` are skipped.
    fn nearest_cell_around(
        &self,
        p: Point2<f64>,
        (ci, cj): (usize, usize),
        penalty: impl Fn(usize) -> Option<f64>,
    ) -> Option<(f64, usize)> {
        let inside_min = INSIDE - self.map.landmarks().len() as u32;
        let mut best: Option<(f64, usize)> = None;
        let reach = 2isize;
        for dj in -reach..=reach {
            for di in -reach..=reach {
                let (i, j) = (ci as isize + di, cj as isize + dj);
                if i < 0 || j < 0 || i as usize >= self.grid.nx || j as usize >= self.grid.ny {
                    continue;
                }
                let (i, j) = (i as usize, j as usize);
                let label = self.cells[self.grid.index(i, j)];
                if label > inside_min {
                    continue;
                }
                let Some(extra) = penalty(label as usize) else {
                    continue;
                };
                let d = (self.grid.center(i, j) - p).norm_squared() + extra;
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, label as usize));
                }
            }
        }
        best
    }

    fn locate_observable(&self, p: Point2<f64>) -> Location {
        let mut near = Vec::new();
        let mut sig = Vec::new();
        if let Err(k) = encode_observable(&self.map, &self.boxes, p, &mut near, &mut sig) {
            return Location::Inside(k);
        }
        let Some((ci, cj)) = self.grid.cell_of(p) else {
            return Location::Outside;
        };
        let id = self.table_index.get(&sig).copied();
        // Prefer cells whose region holds p's signature; else the nearest cell's region.
        let best = self.nearest_cell_around(p, (ci, cj), |label| {
            let holds = id.is_some_and(|id| self.variants[label].contains(&id));
            Some(if holds { 0.0 } else { 1e12 })
        });
        match best {
            Some((_, r)) if r < self.mapped => Location::Mapped(r),
            Some((_, r)) => Location::Negligible(Some(r)),
            None => match self.nearest_mapped(p) {
                Some(r) => Location::Mapped(r),
                None => Location::Negligible(None),
            },
        }
    }

    /// The mapped region nearest to `p` (by grid steps from the cell of `p`, tabled at
    /// derivation): where a robot whose centre lies in a negligible sliver mostly is. `None`
    /// inside a footprint or outside the bounds.
    pub fn nearest_mapped(&self, p: Point2<f64>) -> Option<usize> {
        let (i, j) = self.grid.cell_of(p)?;
        let h = *self.home.get(self.grid.index(i, j))?;
        (h != NO_REGION).then_some(h as usize)
    }

    /// [`QualitativeMap::nearest_mapped`] of every cell, row-major ([`NO_REGION`] in
    /// footprints).
    pub fn nearest_mapped_cells(&self) -> &[u32] {
        &self.home
    }

    /// The region id of each cell, or `None` inside footprints (row-major, for rendering).
    pub fn cell_regions(&self) -> impl Iterator<Item = Option<usize>> + '_ {
        let inside_min = INSIDE - self.map.landmarks().len() as u32;
        self.cells
            .iter()
            .map(move |&c| (c <= inside_min).then_some(c as usize))
    }
}
