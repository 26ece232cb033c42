//! Phases 1 and 2 of the derivation: connected components of equal signature, the robot-disc
//! test, and (observable relations) slivers absorbed into their neighbours.

use std::collections::HashMap;

use nalgebra::Point2;

use crate::raster::{Grid, components, squared_distance_transform};

/// The components regions are made of, before they are ordered: labels per cell
/// (`u32::MAX` inside footprints), and per component its statistics, largest inscribed disc,
/// core signature and every signature it holds.
pub(super) struct Components {
    /// Per cell, its component; `u32::MAX` inside a footprint.
    pub(super) comp: Vec<u32>,
    /// How many components.
    pub(super) count: usize,
    /// Cell counts and centroids.
    pub(super) stats: ComponentStats,
    /// Per component: the inscribed disc's radius (m) and centre cell.
    pub(super) inscribed: Vec<(f64, usize)>,
    /// Per component: the signature of its largest part that holds the robot.
    pub(super) core_sig: Vec<u32>,
    /// Per component: every signature among its cells, sorted.
    pub(super) variants: Vec<Vec<u32>>,
}

impl Components {
    /// Per component, whether the robot's disc fits in it (it becomes a mapped region).
    pub(super) fn holds_robot(&self, robot_radius: f64) -> Vec<bool> {
        self.inscribed
            .iter()
            .map(|(r, _)| *r >= robot_radius)
            .collect()
    }
}

/// Phases 1–2: the connected components of equal signature among free cells (labels above
/// `inside_min` are footprints), each with its inscribed disc; with `absorb` (observable
/// relations) slivers that cannot hold the robot join their neighbours.
pub(super) fn region_components(
    grid: &Grid,
    cells: &[u32],
    inside_min: u32,
    robot_radius: f64,
    absorb: bool,
) -> Components {
    let (comp, count) = components(grid, cells, |c| c > inside_min);
    let stats = ComponentStats::of(grid, &comp, count, cells);
    let inscribed = inscribed_discs(grid, &comp, count, cells);
    if !absorb {
        return Components {
            variants: stats.sig_of.iter().map(|&s| vec![s]).collect(),
            core_sig: stats.sig_of.clone(),
            comp,
            count,
            stats,
            inscribed,
        };
    }
    let merged = absorb_slivers(grid, &comp, &stats, &inscribed, cells, robot_radius);
    let stats = ComponentStats::of(grid, &merged.comp, merged.count, cells);
    let inscribed = inscribed_discs(grid, &merged.comp, merged.count, cells);
    Components {
        comp: merged.comp,
        count: merged.count,
        stats,
        inscribed,
        core_sig: merged.core_sig,
        variants: merged.variants,
    }
}

/// Per component: cell count, sum of cell centres, and the signature of one of its cells.
pub(super) struct ComponentStats {
    /// Cells per component.
    pub(super) n_cells: Vec<usize>,
    sum: Vec<(f64, f64)>,
    sig_of: Vec<u32>,
}

impl ComponentStats {
    fn of(grid: &Grid, comp: &[u32], count: usize, cells: &[u32]) -> Self {
        let mut st = ComponentStats {
            n_cells: vec![0; count],
            sum: vec![(0.0, 0.0); count],
            sig_of: vec![0; count],
        };
        for j in 0..grid.ny {
            for i in 0..grid.nx {
                let c = grid.index(i, j);
                let k = comp[c];
                if k == u32::MAX {
                    continue;
                }
                let p = grid.center(i, j);
                st.n_cells[k as usize] += 1;
                st.sum[k as usize].0 += p.x;
                st.sum[k as usize].1 += p.y;
                st.sig_of[k as usize] = cells[c];
            }
        }
        st
    }

    /// The mean of component `k`'s cell centres, m.
    pub(super) fn centroid(&self, k: usize) -> Point2<f64> {
        let n = self.n_cells[k] as f64;
        Point2::new(self.sum[k].0 / n, self.sum[k].1 / n)
    }
}

/// Per component, the largest inscribed disc: its radius (to within a cell) and centre cell.
/// The distance runs to the nearest cell of another label or the grid edge.
fn inscribed_discs(grid: &Grid, comp: &[u32], count: usize, cells: &[u32]) -> Vec<(f64, usize)> {
    let ncell = grid.nx * grid.ny;
    let label_of = |c: usize| {
        if comp[c] == u32::MAX {
            cells[c]
        } else {
            comp[c]
        }
    };
    let mut boundary = vec![false; ncell];
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let c = grid.index(i, j);
            let l = label_of(c);
            let edge = i == 0 || j == 0 || i + 1 == grid.nx || j + 1 == grid.ny;
            boundary[c] = edge
                || label_of(c - 1) != l
                || label_of(c + 1) != l
                || label_of(c - grid.nx) != l
                || label_of(c + grid.nx) != l;
        }
    }
    let edt = squared_distance_transform(grid, &boundary);
    let h = grid.hx.max(grid.hy);
    let mut inscribed = vec![(0.0f64, 0usize); count];
    for c in 0..ncell {
        let k = comp[c];
        if k != u32::MAX {
            let r = (edt[c].sqrt() + 0.5) * h;
            if r > inscribed[k as usize].0 {
                inscribed[k as usize] = (r, c);
            }
        }
    }
    inscribed
}

/// Cell windows `(i0, j0, i1, j1)` (inclusive) of the given labels' cells, grown by one
/// cell: every cell of a label's boundary lies inside its window.
fn bounding_windows(
    grid: &Grid,
    labels: &[u32],
    wanted: &[usize],
) -> Vec<(usize, (usize, usize, usize, usize))> {
    let mut slot: HashMap<u32, usize> = HashMap::with_capacity(wanted.len());
    let mut boxes: Vec<(usize, (usize, usize, usize, usize))> = Vec::with_capacity(wanted.len());
    for (s, &k) in wanted.iter().enumerate() {
        slot.insert(k as u32, s);
        boxes.push((k, (usize::MAX, usize::MAX, 0, 0)));
    }
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            if let Some(&s) = slot.get(&labels[grid.index(i, j)]) {
                let b = &mut boxes[s].1;
                *b = (b.0.min(i), b.1.min(j), b.2.max(i), b.3.max(j));
            }
        }
    }
    for (_, b) in &mut boxes {
        *b = (
            b.0.saturating_sub(1),
            b.1.saturating_sub(1),
            (b.2 + 1).min(grid.nx - 1),
            (b.3 + 1).min(grid.ny - 1),
        );
    }
    boxes
}

/// The inscribed radius of label `k` (as [`inscribed_discs`] measures it), computed on the
/// window holding its cells only: the distance transform runs over the window's cells, the
/// features being the boundary cells there. Exact, since a cell of `k` is nearer to a boundary
/// cell of `k` than to any cell outside the window.
fn inscribed_radius_in(
    grid: &Grid,
    labels: &[u32],
    cells: &[u32],
    k: u32,
    (i0, j0, i1, j1): (usize, usize, usize, usize),
) -> f64 {
    let (wx, wy) = (i1 - i0 + 1, j1 - j0 + 1);
    let label_of = |c: usize| {
        if labels[c] == u32::MAX {
            cells[c]
        } else {
            labels[c]
        }
    };
    let mut feature = vec![false; wx * wy];
    for j in j0..=j1 {
        for i in i0..=i1 {
            let c = grid.index(i, j);
            let l = label_of(c);
            let edge = i == 0 || j == 0 || i + 1 == grid.nx || j + 1 == grid.ny;
            feature[(j - j0) * wx + (i - i0)] = edge
                || label_of(c - 1) != l
                || label_of(c + 1) != l
                || label_of(c - grid.nx) != l
                || label_of(c + grid.nx) != l;
        }
    }
    let window = Grid {
        nx: wx,
        ny: wy,
        ..*grid
    };
    let edt = squared_distance_transform(&window, &feature);
    let h = grid.hx.max(grid.hy);
    let mut best = 0.0f64;
    for j in j0..=j1 {
        for i in i0..=i1 {
            if labels[grid.index(i, j)] == k {
                best = best.max((edt[(j - j0) * wx + (i - i0)].sqrt() + 0.5) * h);
            }
        }
    }
    best
}

/// Components after slivers are absorbed: new labels, and per new component its core (the
/// signature of its largest original component that could hold the robot) and every
/// signature it now holds.
struct Absorbed {
    comp: Vec<u32>,
    count: usize,
    core_sig: Vec<u32>,
    variants: Vec<Vec<u32>>,
}

/// Absorbs every component that cannot hold the robot disc into the neighbour it shares
/// the longest boundary with (DESIGN.md, "Observable regions"), in rounds: in each, every
/// sliver whose chosen neighbour has not changed this round joins it, smallest first; then
/// the disc test runs again on the merged components, since slivers merged together may now
/// hold the robot (testing only "was one part mapped" would let slivers snowball into one
/// region covering the map). Ends when no sliver has a neighbour left.
fn absorb_slivers(
    grid: &Grid,
    comp: &[u32],
    stats: &ComponentStats,
    first: &[(f64, usize)],
    cells: &[u32],
    robot_radius: f64,
) -> Absorbed {
    use std::cmp::Reverse;
    const MAX_ROUNDS: usize = 200;
    let count = stats.n_cells.len();
    let mut adjacency: Vec<HashMap<u32, f64>> = vec![HashMap::new(); count];
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let c = grid.index(i, j);
            let a = comp[c];
            if a == u32::MAX {
                continue;
            }
            for (n, len) in [
                (i + 1 < grid.nx).then(|| (c + 1, grid.hy)),
                (j + 1 < grid.ny).then(|| (c + grid.nx, grid.hx)),
            ]
            .into_iter()
            .flatten()
            {
                let b = comp[n];
                if b != u32::MAX && b != a {
                    *adjacency[a as usize].entry(b).or_default() += len;
                    *adjacency[b as usize].entry(a).or_default() += len;
                }
            }
        }
    }
    let mut parent: Vec<u32> = (0..count as u32).collect();
    let mut area: Vec<usize> = stats.n_cells.clone();
    // The original component whose signature names the merged one: the largest that held
    // the robot on its own, else the largest.
    let mut core: Vec<u32> = (0..count as u32).collect();
    let alone: Vec<bool> = first.iter().map(|(r, _)| *r >= robot_radius).collect();
    let core_key = |k: u32| (alone[k as usize], stats.n_cells[k as usize], Reverse(k));
    let mut holds = alone.clone();
    let mut labels: Vec<u32> = comp.to_vec();
    // A union with fewer cells than the robot's disc cannot hold it: no need to wait for the
    // disc test before merging more into it (this keeps the rounds few).
    let disc_cells = std::f64::consts::PI * robot_radius * robot_radius / (grid.hx * grid.hy);
    let mut rounds = 0;
    for round in 0..MAX_ROUNDS {
        rounds = round + 1;
        let mut slivers: Vec<u32> = (0..count as u32)
            .filter(|&k| parent[k as usize] == k && !holds[k as usize])
            .filter(|&k| !adjacency[k as usize].is_empty())
            .collect();
        if slivers.is_empty() {
            break;
        }
        slivers.sort_by_key(|&k| (area[k as usize], k));
        let last_round = round + 1 == MAX_ROUNDS;
        let mut changed = vec![false; count];
        for k in slivers {
            let ku = k as usize;
            if changed[ku] || parent[ku] != k {
                continue;
            }
            // Longest shared boundary; ties to the larger, then the lower-numbered neighbour.
            let Some(t) = adjacency[ku]
                .iter()
                .max_by(|(ta, la), (tb, lb)| {
                    la.total_cmp(lb)
                        .then(area[**ta as usize].cmp(&area[**tb as usize]))
                        .then(tb.cmp(ta))
                })
                .map(|(&t, _)| t)
            else {
                continue;
            };
            let tu = t as usize;
            // A sliver whose neighbour changed this round waits for the disc test, unless the
            // two together are too small to hold the disc anyway.
            let could_hold = (area[ku] + area[tu]) as f64 >= disc_cells;
            if changed[tu] && !holds[tu] && could_hold && !last_round {
                continue;
            }
            parent[ku] = t;
            area[tu] += area[ku];
            if core_key(core[ku]) > core_key(core[tu]) {
                core[tu] = core[ku];
            }
            let moved = std::mem::take(&mut adjacency[ku]);
            adjacency[tu].remove(&k);
            for (n, len) in moved {
                if n == t {
                    continue;
                }
                let nu = n as usize;
                adjacency[nu].remove(&k);
                *adjacency[nu].entry(t).or_default() += len;
                *adjacency[tu].entry(n).or_default() += len;
            }
            changed[tu] = true;
        }
        // The disc test on the merged components (holding is kept: merging only grows).
        for l in labels.iter_mut() {
            if *l != u32::MAX {
                let mut k = *l;
                while parent[k as usize] != k {
                    k = parent[k as usize];
                }
                *l = k;
            }
        }
        let candidates: Vec<usize> = (0..count)
            .filter(|&k| {
                parent[k] == k as u32 && changed[k] && !holds[k] && area[k] as f64 >= disc_cells
            })
            .collect();
        if !candidates.is_empty() {
            for (k, window) in bounding_windows(grid, &labels, &candidates) {
                holds[k] =
                    inscribed_radius_in(grid, &labels, cells, k as u32, window) >= robot_radius;
            }
        }
    }
    debug_assert!(rounds <= MAX_ROUNDS);
    let find = |mut k: u32| {
        while parent[k as usize] != k {
            k = parent[k as usize];
        }
        k
    };
    let mut new_index = vec![u32::MAX; count];
    let mut count_new = 0usize;
    let mut core_sig = Vec::new();
    for k in 0..count as u32 {
        if find(k) == k {
            new_index[k as usize] = count_new as u32;
            core_sig.push(stats.sig_of[core[k as usize] as usize]);
            count_new += 1;
        }
    }
    let mut variants: Vec<Vec<u32>> = vec![Vec::new(); count_new];
    let root_of: Vec<u32> = (0..count as u32)
        .map(|k| new_index[find(k) as usize])
        .collect();
    for k in 0..count {
        variants[root_of[k] as usize].push(stats.sig_of[k]);
    }
    for v in &mut variants {
        v.sort_unstable();
        v.dedup();
    }
    let comp = comp
        .iter()
        .map(|&k| {
            if k == u32::MAX {
                k
            } else {
                root_of[k as usize]
            }
        })
        .collect();
    Absorbed {
        comp,
        count: count_new,
        core_sig,
        variants,
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Point2;

    use super::region_components;
    use crate::qmap::INSIDE;
    use crate::raster::Grid;

    /// A 2 m square of 0.1 m cells: signature 1, with a one-cell column of signature 2 at
    /// x = 0.9–1.0 m.
    fn striped() -> (Grid, Vec<u32>) {
        let g = Grid {
            origin: Point2::origin(),
            hx: 0.1,
            hy: 0.1,
            nx: 20,
            ny: 20,
        };
        let cells = (0..400).map(|c| if c % 20 == 9 { 2 } else { 1 }).collect();
        (g, cells)
    }

    #[test]
    fn components_split_at_every_change_of_signature() {
        let (g, cells) = striped();
        let parts = region_components(&g, &cells, INSIDE - 1, 0.2, false);
        assert_eq!(parts.count, 3);
        let mut cores = parts.core_sig.clone();
        cores.sort_unstable();
        assert_eq!(cores, [1, 1, 2]);
        // The column is 0.1 m wide: no disc of 0.2 m fits; the parts either side do.
        let column = parts.comp[9] as usize;
        let holds = parts.holds_robot(0.2);
        assert!(!holds[column], "{:?}", parts.inscribed);
        assert_eq!(
            holds.iter().filter(|&&h| h).count(),
            2,
            "{:?}",
            parts.inscribed
        );
        assert_eq!(parts.stats.n_cells.iter().sum::<usize>(), 400);
    }

    #[test]
    fn a_sliver_joins_a_neighbour_and_keeps_its_signature_as_a_variant() {
        let (g, cells) = striped();
        let parts = region_components(&g, &cells, INSIDE - 1, 0.2, true);
        // The column joins one side; the two sides stay apart (they only meet through it).
        assert_eq!(parts.count, 2);
        let column = parts.comp[9] as usize;
        assert_eq!(parts.core_sig[column], 1);
        assert_eq!(parts.variants[column], [1, 2]);
        assert!(parts.holds_robot(0.2).iter().all(|&h| h));
    }
}
