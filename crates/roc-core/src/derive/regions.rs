//! Phases 3 to 7 of the derivation: the regions' order and ids, the cells relabelled by
//! region, neighbours, boundaries, signatures and rules, aliases, and each cell's home region.

use std::collections::HashMap;

use nalgebra::Point2;

use crate::map::Map;
use crate::observable::decode_observable;
use crate::qmap::{INSIDE, NO_REGION, Neighbour, Region};
use crate::raster::{Grid, simplify_loop, trace_boundaries};
use crate::relation::PairRelation;
use crate::rule::{PairRule, rule_of_signature};
use crate::spec::RelationModel;
use crate::viewpoint::{View, observe};

use super::components::{ComponentStats, Components};

/// The mean of the landmarks' footprint centroids: the pole the regions are ordered about.
pub(super) fn landmarks_centre(map: &Map) -> Point2<f64> {
    let lm = map.landmarks();
    let s = lm.iter().fold(nalgebra::Vector2::zeros(), |a, l| {
        a + l.footprint.centroid().coords
    });
    Point2::from(s / lm.len() as f64)
}

/// Phase 3: the components in region order: mapped ones first, each group by the polar angle
/// of its centroid about `centre` (counter-clockwise from east, in [0, 2π)), then by distance
/// from it, then by component index (so the order is total and repeatable).
pub(super) fn region_order(
    stats: &ComponentStats,
    mapped: &[bool],
    centre: Point2<f64>,
) -> Vec<usize> {
    let key = |k: usize| {
        let d = stats.centroid(k) - centre;
        let a = d.y.atan2(d.x).rem_euclid(std::f64::consts::TAU);
        (!mapped[k], a, d.norm())
    };
    let mut order: Vec<usize> = (0..mapped.len()).collect();
    order.sort_by(|&a, &b| {
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0)
            .then(ka.1.total_cmp(&kb.1))
            .then(ka.2.total_cmp(&kb.2))
            .then(a.cmp(&b))
    });
    order
}

/// Phase 3: every cell labelled by its region's index in `order`; cells of no component
/// (inside footprints) keep their sampled label.
pub(super) fn relabel_cells(comp: &[u32], order: &[usize], sampled: &[u32]) -> Vec<u32> {
    let mut rank = vec![0u32; order.len()];
    for (r, &k) in order.iter().enumerate() {
        rank[k] = r as u32;
    }
    comp.iter()
        .zip(sampled)
        .map(|(&k, &s)| if k == u32::MAX { s } else { rank[k as usize] })
        .collect()
}

/// Phase 5: the regions in `order`, with ids (`R1…` mapped, `N1…` negligible), outlines traced
/// on the relabelled `cells`, signatures and rules (observable relations: from the core and
/// variants; full: the core's signature), and the `neighbours` of phase 4.
#[allow(clippy::too_many_arguments)]
pub(super) fn assemble_regions(
    map: &Map,
    grid: &Grid,
    parts: &Components,
    order: &[usize],
    cells: &[u32],
    mapped: usize,
    mut neighbours: Vec<Vec<Neighbour>>,
    table: &[Vec<u8>],
) -> Vec<Region> {
    let observable = map.relations == RelationModel::Observable;
    let inside_min = INSIDE - map.landmarks().len() as u32;
    let region_cells: Vec<u32> = cells
        .iter()
        .map(|&l| if l <= inside_min { l } else { u32::MAX })
        .collect();
    let loops = trace_boundaries(grid, &region_cells, parts.count);
    let h = grid.hx.max(grid.hy);
    order
        .iter()
        .zip(loops)
        .enumerate()
        .map(|(r, (&k, lps))| {
            let (radius, cell) = parts.inscribed[k];
            let label_point = grid.center(cell % grid.nx, cell / grid.nx);
            let loops = lps
                .into_iter()
                .map(|lp| {
                    let pts: Vec<Point2<f64>> =
                        lp.iter().map(|&(i, j)| grid.corner(i, j)).collect();
                    simplify_loop(&pts, 0.5 * h)
                })
                .collect();
            let (signature, rule) = if observable {
                observable_rule(
                    map,
                    table,
                    parts.core_sig[k],
                    &parts.variants[k],
                    label_point,
                )
            } else {
                let s = full_signature(&table[parts.core_sig[k] as usize]);
                let rule = rule_of_signature(&s);
                (s, rule)
            };
            Region {
                id: if r < mapped {
                    format!("R{}", r + 1)
                } else {
                    format!("N{}", r + 1 - mapped)
                },
                mapped: r < mapped,
                signature,
                rule,
                area: parts.stats.n_cells[k] as f64 * grid.hx * grid.hy,
                centroid: parts.stats.centroid(k),
                label_point,
                inscribed_radius: radius,
                loops,
                neighbours: std::mem::take(&mut neighbours[r]),
                aliases: Vec::new(),
            }
        })
        .collect()
}

/// The relations of a full signature's codes.
fn full_signature(codes: &[u8]) -> Vec<PairRelation> {
    codes
        .iter()
        .map(|&b| PairRelation::from_code(b).expect("codes come from PairRelation::code"))
        .collect()
}

/// An observable region's signature and rule. The rule lists the pairs co-observable in the
/// region's core, each with the relations it has anywhere in the region (absorbed slivers
/// add alternatives). The signature holds, per pair, the core's relation where co-observable
/// and the relation at the label point elsewhere (what a pair seen against the map's
/// expectation most likely shows; soft evidence uses it).
fn observable_rule(
    map: &Map,
    table: &[Vec<u8>],
    core: u32,
    variants: &[u32],
    label_point: Point2<f64>,
) -> (Vec<PairRelation>, Vec<PairRule>) {
    let mut signature = match observe(map, label_point) {
        View::Relations(r) => r,
        View::Inside(_) => unreachable!("label points lie in free cells"),
    };
    let mut rule: Vec<PairRule> = decode_observable(&table[core as usize])
        .map(|(pair, rel)| {
            signature[pair] = rel;
            PairRule {
                pair,
                relations: vec![rel],
            }
        })
        .collect();
    for &v in variants {
        if v == core {
            continue;
        }
        for (pair, rel) in decode_observable(&table[v as usize]) {
            if let Ok(at) = rule.binary_search_by_key(&pair, |r| r.pair) {
                let rels = &mut rule[at].relations;
                if !rels.contains(&rel) {
                    rels.push(rel);
                }
            }
        }
    }
    for r in &mut rule {
        r.relations[1..].sort_unstable();
    }
    (signature, rule)
}

/// Other mapped regions with the same rule, as PP reads it: the same predicates whatever their
/// order, so also regions whose relations differ only where PP cannot see (a hidden body's
/// side).
pub(super) fn set_aliases(regions: &mut [Region], mapped: usize) {
    let key = |r: &Region| -> Vec<(usize, i16)> {
        let mut k: Vec<(usize, i16)> = r.predicates().iter().map(|p| p.slot_code()).collect();
        k.sort_unstable();
        k
    };
    let keys: Vec<Vec<(usize, i16)>> = regions[..mapped].iter().map(key).collect();
    let mut by_key: HashMap<&[(usize, i16)], Vec<usize>> = HashMap::new();
    for (r, k) in keys.iter().enumerate() {
        by_key.entry(k.as_slice()).or_default().push(r);
    }
    for (r, k) in keys.iter().enumerate() {
        regions[r].aliases = by_key[k.as_slice()]
            .iter()
            .copied()
            .filter(|&o| o != r)
            .collect();
    }
}

/// Neighbours of every region: direct adjacency, and adjacency once negligible cells are
/// shared out to the nearest mapped region (so regions meeting through slivers are
/// neighbours too). Lengths in m.
pub(super) fn neighbours_of(
    grid: &Grid,
    cells: &[u32],
    count: usize,
    mapped: usize,
    inside_min: u32,
) -> Vec<Vec<Neighbour>> {
    let ncell = cells.len();
    let is_region = |l: u32| l <= inside_min;
    let mut expanded: Vec<u32> = cells
        .iter()
        .map(|&l| {
            if is_region(l) && (l as usize) < mapped {
                l
            } else {
                u32::MAX
            }
        })
        .collect();
    let mut frontier: Vec<usize> = (0..ncell).filter(|&c| expanded[c] != u32::MAX).collect();
    while !frontier.is_empty() {
        let mut next = Vec::new();
        for &c in &frontier {
            for n in grid.neighbours4(c) {
                if expanded[n] == u32::MAX && is_region(cells[n]) {
                    expanded[n] = expanded[c];
                    next.push(n);
                }
            }
        }
        frontier = next;
    }
    let mut direct: HashMap<(u32, u32), f64> = HashMap::new();
    let mut through: HashMap<(u32, u32), f64> = HashMap::new();
    let add = |m: &mut HashMap<(u32, u32), f64>, a: u32, b: u32, len: f64| {
        if a != b {
            *m.entry((a.min(b), a.max(b))).or_default() += len;
        }
    };
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let c = grid.index(i, j);
            for (n, len) in [
                (i + 1 < grid.nx).then(|| (c + 1, grid.hy)),
                (j + 1 < grid.ny).then(|| (c + grid.nx, grid.hx)),
            ]
            .into_iter()
            .flatten()
            {
                if is_region(cells[c]) && is_region(cells[n]) {
                    add(&mut direct, cells[c], cells[n], len);
                }
                if expanded[c] != u32::MAX && expanded[n] != u32::MAX {
                    add(&mut through, expanded[c], expanded[n], len);
                }
            }
        }
    }
    let mut neighbours: Vec<Vec<Neighbour>> = vec![Vec::new(); count];
    for (&(a, b), &len) in &through {
        let d = direct.contains_key(&(a, b));
        neighbours[a as usize].push(Neighbour {
            region: b as usize,
            shared_length: len,
            direct: d,
        });
        neighbours[b as usize].push(Neighbour {
            region: a as usize,
            shared_length: len,
            direct: d,
        });
    }
    for (&(a, b), &len) in &direct {
        for (x, y) in [(a, b), (b, a)] {
            if x as usize >= mapped {
                neighbours[x as usize].push(Neighbour {
                    region: y as usize,
                    shared_length: len,
                    direct: true,
                });
            }
        }
    }
    for list in &mut neighbours {
        list.sort_by_key(|n| n.region);
    }
    neighbours
}

/// For every cell, the mapped region a breadth-first search from all mapped cells reaches
/// first (8-connected grid steps); [`NO_REGION`] inside footprints or where none is reachable.
pub(super) fn nearest_mapped_cells(
    grid: &Grid,
    cells: &[u32],
    mapped: usize,
    landmarks: usize,
) -> Vec<u32> {
    let mut home = vec![NO_REGION; cells.len()];
    let mut queue = std::collections::VecDeque::new();
    for (k, &c) in cells.iter().enumerate() {
        if (c as usize) < mapped {
            home[k] = c;
            queue.push_back(k);
        }
    }
    let inside_min = INSIDE - landmarks as u32;
    while let Some(k) = queue.pop_front() {
        let (i, j) = ((k % grid.nx) as isize, (k / grid.nx) as isize);
        for dj in -1..=1 {
            for di in -1..=1 {
                let (a, b) = (i + di, j + dj);
                if a < 0 || b < 0 || a as usize >= grid.nx || b as usize >= grid.ny {
                    continue;
                }
                let n = grid.index(a as usize, b as usize);
                if home[n] == NO_REGION && cells[n] <= inside_min {
                    home[n] = home[k];
                    queue.push_back(n);
                }
            }
        }
    }
    home
}

#[cfg(test)]
mod tests {
    use nalgebra::Point2;

    use super::super::components::region_components;
    use super::{nearest_mapped_cells, neighbours_of, region_order, relabel_cells};
    use crate::qmap::{INSIDE, NO_REGION};
    use crate::raster::Grid;

    /// A grid of `nx` × `ny` unit cells with its south-west corner at `(x0, y0)`.
    fn grid(nx: usize, ny: usize, x0: f64, y0: f64) -> Grid {
        Grid {
            origin: Point2::new(x0, y0),
            hx: 1.0,
            hy: 1.0,
            nx,
            ny,
        }
    }

    #[test]
    fn region_order_puts_mapped_first_then_turns_counter_clockwise_from_east() {
        // One-cell components around the origin: 2 at 18° (east-north-east), 0 at 108°,
        // 3 at 198°, 1 at 288°. Component 0 cannot hold the robot.
        let g = grid(4, 4, -2.0, -2.0);
        let mut sig = vec![0u32; 16];
        for (k, (i, j)) in [(1, 3), (2, 0), (3, 2), (0, 1)].into_iter().enumerate() {
            sig[g.index(i, j)] = 1 + k as u32;
        }
        // Every other cell is a footprint, so each labelled cell is a component of its own.
        for s in &mut sig {
            if *s == 0 {
                *s = INSIDE;
            }
        }
        let parts = region_components(&g, &sig, INSIDE - 1, 0.0, false);
        assert_eq!(parts.count, 4);
        let comp_of = |i, j| parts.comp[g.index(i, j)] as usize;
        let (north, south, east, west) =
            (comp_of(1, 3), comp_of(2, 0), comp_of(3, 2), comp_of(0, 1));
        let mut mapped = vec![true; 4];
        mapped[north] = false;
        let order = region_order(&parts.stats, &mapped, Point2::origin());
        assert_eq!(order, [east, west, south, north]);
    }

    #[test]
    fn relabelled_cells_carry_region_indices_and_footprints_keep_their_label() {
        let comp = [0, 1, u32::MAX, 1];
        let sampled = [7, 8, INSIDE, 9];
        assert_eq!(relabel_cells(&comp, &[1, 0], &sampled), [1, 0, INSIDE, 0]);
    }

    #[test]
    fn regions_meeting_through_a_sliver_are_neighbours_but_not_direct() {
        // Regions 0 and 1 are mapped; 2 is a negligible sliver between them.
        let g = grid(3, 1, 0.0, 0.0);
        let n = neighbours_of(&g, &[0, 2, 1], 3, 2, INSIDE - 1);
        assert_eq!(n[0].len(), 1);
        assert_eq!((n[0][0].region, n[0][0].direct), (1, false));
        assert_eq!((n[1][0].region, n[1][0].direct), (0, false));
        // The sliver lists what it touches directly.
        let sliver: Vec<(usize, bool)> = n[2].iter().map(|x| (x.region, x.direct)).collect();
        assert_eq!(sliver, [(0, true), (1, true)]);
        // Side by side, they touch directly along one cell side (1 m).
        let n = neighbours_of(&g, &[0, 1, 1], 2, 2, INSIDE - 1);
        assert_eq!((n[0][0].region, n[0][0].direct), (1, true));
        assert!((n[0][0].shared_length - 1.0).abs() < 1e-12);
    }

    #[test]
    fn home_regions_spread_through_free_cells_only() {
        // Row: mapped 0, footprint, negligible 1; row above: negligible, negligible, footprint.
        let g = grid(3, 2, 0.0, 0.0);
        let cells = [0, INSIDE, 1, 1, 1, INSIDE];
        let home = nearest_mapped_cells(&g, &cells, 1, 1);
        assert_eq!(home, [0, NO_REGION, 0, 0, 0, NO_REGION]);
        // Walled off by footprints, a negligible cell has no home.
        let cells = [0, INSIDE, 1];
        let home = nearest_mapped_cells(&grid(3, 1, 0.0, 0.0), &cells, 1, 1);
        assert_eq!(home, [0, NO_REGION, NO_REGION]);
    }
}
