//! Region derivation by sampling: signatures on a grid, connected components, the robot-disc
//! test by distance transform, adjacency and boundary tracing. See the crate docs for the
//! error bounds.

use std::collections::HashMap;

use nalgebra::Point2;

use crate::footprint::AngularImage;
use crate::map::Map;
use crate::observable::{decode_observable, encode_observable, footprint_boxes};
use crate::qmap::{DeriveOptions, INSIDE, NO_REGION, Neighbour, QualitativeMap, Region};
use crate::raster::{
    Grid, components, simplify_loop, squared_distance_transform, trace_boundaries,
};
use crate::relation::PairRelation;
use crate::rule::{PairRule, rule_of_signature};
use crate::spec::RelationModel;
use crate::viewpoint::{View, observe};
use crate::viewpoint::{images_from, relate};

/// Why a map's regions could not be derived.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeriveError {
    /// The resolution is not a positive number, or gives an unreasonably large grid.
    #[error(
        "resolution {resolution} m gives {cells} cells over the bounds; use a coarser resolution (at most {max} cells)"
    )]
    Resolution {
        /// The resolution asked for, m.
        resolution: f64,
        /// The number of cells it implies.
        cells: f64,
        /// The largest grid accepted.
        max: usize,
    },
    /// Observable relations, and no pair of landmarks is co-observable anywhere in the bounds.
    #[error(
        "camera.max_range: no pair of landmarks is ever co-observable (within {max_range} m and one {hfov_deg:.0}° field of view); raise camera.max_range or use relations = \"full\""
    )]
    NothingCoObservable {
        /// The camera's range, m.
        max_range: f64,
        /// The horizontal field of view, degrees.
        hfov_deg: f64,
    },
}

const MAX_CELLS: usize = 64_000_000;

impl QualitativeMap {
    /// Derives the regions of `map` with default options.
    pub fn derive(map: Map) -> Result<QualitativeMap, DeriveError> {
        Self::derive_with(map, DeriveOptions::default())
    }

    /// Derives the regions of `map` at the given resolution.
    pub fn derive_with(
        mut map: Map,
        options: DeriveOptions,
    ) -> Result<QualitativeMap, DeriveError> {
        if let Some(r) = options.relations {
            map.set_relations(r);
        }
        let grid = make_grid(&map, options)?;
        let signatures = sample_signatures(&map, &grid, block_size(&map, &grid), options.threads);
        build(map, options, grid, signatures)
    }
}

fn make_grid(map: &Map, options: DeriveOptions) -> Result<Grid, DeriveError> {
    let b = map.bounds;
    let h = options.resolution;
    let cells = (b.width() / h).ceil() * (b.height() / h).ceil();
    let fits = cells.is_finite() && cells <= MAX_CELLS as f64;
    if !(h.is_finite() && h > 0.0 && fits) {
        return Err(DeriveError::Resolution {
            resolution: h,
            cells,
            max: MAX_CELLS,
        });
    }
    let nx = ((b.width() / h).round() as usize).max(1);
    let ny = ((b.height() / h).round() as usize).max(1);
    Ok(Grid {
        origin: b.min,
        hx: b.width() / nx as f64,
        hy: b.height() / ny as f64,
        nx,
        ny,
    })
}

/// Per cell: a signature id, or `INSIDE - k` inside landmark `k`; plus the signature table
/// (full: one relation code per pair; observable: [`encode_observable`]'s bytes).
pub(crate) struct Sampled {
    pub(crate) cells: Vec<u32>,
    pub(crate) table: Vec<Vec<u8>>,
}

fn sample_signatures(map: &Map, grid: &Grid, block: usize, threads: usize) -> Sampled {
    let block_rows = grid.ny.div_ceil(block);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = if threads == 0 { cores } else { threads }
        .min(block_rows)
        .max(1);
    let per = block_rows.div_ceil(threads);
    let parts: Vec<(Vec<u32>, Vec<Vec<u8>>)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let rows = (t * per * block).min(grid.ny)..((t + 1) * per * block).min(grid.ny);
                s.spawn(move || sample_rows(map, grid, rows, block))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    // Merge the per-thread signature tables into one.
    let mut index: HashMap<Vec<u8>, u32> = HashMap::new();
    let mut table: Vec<Vec<u8>> = Vec::new();
    let mut cells = Vec::with_capacity(grid.nx * grid.ny);
    let inside_min = INSIDE - map.landmarks().len() as u32;
    for (part_cells, part_table) in parts {
        let remap: Vec<u32> = part_table
            .into_iter()
            .map(|sig| {
                *index.entry(sig.clone()).or_insert_with(|| {
                    table.push(sig);
                    (table.len() - 1) as u32
                })
            })
            .collect();
        cells.extend(
            part_cells
                .into_iter()
                .map(|c| if c > inside_min { c } else { remap[c as usize] }),
        );
    }
    Sampled { cells, table }
}

/// The side of the blocks whose interior may be filled from their perimeter, in cells.
///
/// A feature missed that way lies strictly inside a block, so it is narrower than
/// `(block - 2)` cells; keeping that below the robot's diameter means only negligible
/// features can be missed.
fn block_size(map: &Map, grid: &Grid) -> usize {
    let h = grid.hx.max(grid.hy);
    ((2.0 * map.robot_radius / h).floor() as usize + 1).clamp(1, 8)
}

/// Writes the signature of `p` (as the map's relation model says) into `sig`;
/// `Err(k)` inside landmark `k`.
struct Signer<'m> {
    map: &'m Map,
    boxes: Vec<(Point2<f64>, Point2<f64>)>,
    images: Vec<AngularImage>,
    near: Vec<(usize, AngularImage)>,
}

impl<'m> Signer<'m> {
    fn new(map: &'m Map) -> Self {
        Signer {
            map,
            boxes: footprint_boxes(map),
            images: Vec::with_capacity(map.landmarks().len()),
            near: Vec::new(),
        }
    }

    fn sign(&mut self, p: Point2<f64>, sig: &mut Vec<u8>) -> Result<(), usize> {
        let map = self.map;
        match map.relations {
            RelationModel::Observable => {
                encode_observable(map, &self.boxes, p, &mut self.near, sig)
            }
            RelationModel::Full => {
                images_from(map, p, &mut self.images)?;
                let lm = map.landmarks();
                sig.clear();
                sig.extend(map.pairs().iter().map(|&(a, b)| {
                    relate(
                        p,
                        (&lm[a].footprint, &self.images[a]),
                        (&lm[b].footprint, &self.images[b]),
                        map.tolerances,
                    )
                    .code()
                }));
                Ok(())
            }
        }
    }
}

/// Signature ids of the cells of `rows` (which start at a block boundary), block by block:
/// a block whose perimeter cells share one signature and which is clear of every footprint
/// takes that signature inside without sampling it.
fn sample_rows(
    map: &Map,
    grid: &Grid,
    rows: std::ops::Range<usize>,
    block: usize,
) -> (Vec<u32>, Vec<Vec<u8>>) {
    const UNSET: u32 = u32::MAX - 1 - u16::MAX as u32;
    let lm = map.landmarks();
    let mut signer = Signer::new(map);
    let boxes = signer.boxes.clone();
    let mut index: HashMap<Vec<u8>, u32> = HashMap::new();
    let mut table: Vec<Vec<u8>> = Vec::new();
    let mut sig = Vec::with_capacity(map.pairs().len());
    let mut last: Option<(Vec<u8>, u32)> = None;
    let mut sample = |i: usize, j: usize| -> u32 {
        if let Err(k) = signer.sign(grid.center(i, j), &mut sig) {
            return INSIDE - k as u32;
        }
        // Neighbouring cells mostly share a signature: try the last one before hashing.
        match &last {
            Some((prev, id)) if *prev == sig => *id,
            _ => {
                let id = *index.entry(sig.clone()).or_insert_with(|| {
                    table.push(sig.clone());
                    (table.len() - 1) as u32
                });
                last = Some((sig.clone(), id));
                id
            }
        }
    };
    let nx = grid.nx;
    let mut cells = vec![UNSET; rows.len() * nx];
    let j_base = rows.start;
    for bj in (rows.start..rows.end).step_by(block) {
        let j_end = (bj + block).min(rows.end);
        for bi in (0..nx).step_by(block) {
            let i_end = (bi + block).min(nx);
            let mut at = |i: usize, j: usize, cells: &mut Vec<u32>| -> u32 {
                let c = (j - j_base) * nx + i;
                if cells[c] == UNSET {
                    cells[c] = sample(i, j);
                }
                cells[c]
            };
            // Perimeter first.
            let mut uniform: Option<u32> = None;
            let mut same = true;
            let perimeter = (bi..i_end)
                .flat_map(|i| [(i, bj), (i, j_end - 1)])
                .chain((bj..j_end).flat_map(|j| [(bi, j), (i_end - 1, j)]));
            for (i, j) in perimeter {
                let v = at(i, j, &mut cells);
                same &= uniform.is_none_or(|u| u == v);
                uniform = Some(v);
            }
            let lo = grid.corner(bi, bj);
            let hi = grid.corner(i_end, j_end);
            let clear = boxes
                .iter()
                .all(|(a, b)| a.x > hi.x || b.x < lo.x || a.y > hi.y || b.y < lo.y);
            let fill = match uniform {
                Some(u) if same && clear && u <= INSIDE - lm.len() as u32 => Some(u),
                _ => None,
            };
            for j in bj + 1..j_end.saturating_sub(1) {
                for i in bi + 1..i_end.saturating_sub(1) {
                    match fill {
                        Some(u) => cells[(j - j_base) * nx + i] = u,
                        None => {
                            at(i, j, &mut cells);
                        }
                    }
                }
            }
        }
    }
    (cells, table)
}

/// Per component: cell count, sum of cell centres, and the signature of one of its cells.
struct ComponentStats {
    n_cells: Vec<usize>,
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

    fn centroid(&self, k: usize) -> Point2<f64> {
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

fn build(
    map: Map,
    options: DeriveOptions,
    grid: Grid,
    sampled: Sampled,
) -> Result<QualitativeMap, DeriveError> {
    let n_lm = map.landmarks().len() as u32;
    let inside_min = INSIDE - n_lm;
    let is_inside = |c: u32| c > inside_min;
    let observable = map.relations == RelationModel::Observable;
    if observable && sampled.table.iter().all(|s| s.len() <= 1) {
        return Err(DeriveError::NothingCoObservable {
            max_range: map.camera.max_range,
            hfov_deg: map.camera.hfov.to_degrees(),
        });
    }
    let (mut comp, mut count) = components(&grid, &sampled.cells, is_inside);
    let ncell = grid.nx * grid.ny;
    let mut stats = ComponentStats::of(&grid, &comp, count, &sampled.cells);
    let mut inscribed = inscribed_discs(&grid, &comp, count, &sampled.cells);
    let mut variants: Vec<Vec<u32>> = stats.sig_of.iter().map(|&s| vec![s]).collect();
    let mut core_sig = stats.sig_of.clone();
    if observable {
        let merged = absorb_slivers(
            &grid,
            &comp,
            &stats,
            &inscribed,
            &sampled.cells,
            map.robot_radius,
        );
        comp = merged.comp;
        count = merged.count;
        stats = ComponentStats::of(&grid, &comp, count, &sampled.cells);
        inscribed = inscribed_discs(&grid, &comp, count, &sampled.cells);
        variants = merged.variants;
        core_sig = merged.core_sig;
    }
    let mapped_comp: Vec<bool> = inscribed
        .iter()
        .map(|(r, _)| *r >= map.robot_radius)
        .collect();

    // Order: mapped first, each group by polar angle of the centroid about the landmarks'
    // centre (counter-clockwise from east), then by distance from it.
    let centre = {
        let lm = map.landmarks();
        let s = lm.iter().fold(nalgebra::Vector2::zeros(), |a, l| {
            a + l.footprint.centroid().coords
        });
        Point2::from(s / lm.len() as f64)
    };
    let mut order: Vec<usize> = (0..count).collect();
    let key = |k: usize| {
        let d = stats.centroid(k) - centre;
        let a = d.y.atan2(d.x).rem_euclid(std::f64::consts::TAU);
        (!mapped_comp[k], a, d.norm())
    };
    order.sort_by(|&a, &b| {
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0)
            .then(ka.1.total_cmp(&kb.1))
            .then(ka.2.total_cmp(&kb.2))
            .then(a.cmp(&b))
    });
    let mut rank = vec![0u32; count];
    for (r, &k) in order.iter().enumerate() {
        rank[k] = r as u32;
    }
    let mapped = mapped_comp.iter().filter(|&&m| m).count();

    // Relabel cells by region index.
    let cells: Vec<u32> = (0..ncell)
        .map(|c| {
            if comp[c] == u32::MAX {
                sampled.cells[c]
            } else {
                rank[comp[c] as usize]
            }
        })
        .collect();
    let mut neighbours = neighbours_of(&grid, &cells, count, mapped, inside_min);

    // Boundaries, in region order.
    let is_region = |l: u32| l <= inside_min;
    let region_cells: Vec<u32> = cells
        .iter()
        .map(|&l| if is_region(l) { l } else { u32::MAX })
        .collect();
    let loops = trace_boundaries(&grid, &region_cells, count);
    let h = grid.hx.max(grid.hy);

    let mut regions: Vec<Region> = order
        .iter()
        .zip(loops)
        .enumerate()
        .map(|(r, (&k, lps))| {
            let (radius, cell) = inscribed[k];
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
                observable_rule(&map, &sampled.table, core_sig[k], &variants[k], label_point)
            } else {
                let s = full_signature(&sampled.table[core_sig[k] as usize]);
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
                area: stats.n_cells[k] as f64 * grid.hx * grid.hy,
                centroid: stats.centroid(k),
                label_point,
                inscribed_radius: radius,
                loops,
                neighbours: std::mem::take(&mut neighbours[r]),
                aliases: Vec::new(),
            }
        })
        .collect();
    set_aliases(&mut regions, mapped, observable);
    let region_variants: Vec<Vec<u32>> = order.iter().map(|&k| variants[k].clone()).collect();
    let home = nearest_mapped_cells(&grid, &cells, mapped, map.landmarks().len());
    let table_index = if observable {
        sampled
            .table
            .iter()
            .enumerate()
            .map(|(i, s)| (s.clone(), i as u32))
            .collect()
    } else {
        HashMap::new()
    };
    Ok(QualitativeMap {
        boxes: footprint_boxes(&map),
        map,
        options,
        grid,
        cells,
        home,
        regions,
        mapped,
        table: if observable {
            sampled.table
        } else {
            Vec::new()
        },
        cell_signatures: if observable {
            sampled.cells
        } else {
            Vec::new()
        },
        table_index,
        variants: if observable {
            region_variants
        } else {
            Vec::new()
        },
    })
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

/// Other mapped regions with the same signature (full) or rule (observable).
fn set_aliases(regions: &mut [Region], mapped: usize, observable: bool) {
    let key = |r: &Region| -> Vec<u8> {
        if observable {
            r.rule
                .iter()
                .flat_map(|p| {
                    let k = p.pair as u32;
                    [k as u8, (k >> 8) as u8, (k >> 16) as u8]
                        .into_iter()
                        .chain(p.relations.iter().map(|rel| rel.code()))
                        .chain([u8::MAX])
                })
                .collect()
        } else {
            r.signature.iter().map(|s| s.code()).collect()
        }
    };
    let keys: Vec<Vec<u8>> = regions[..mapped].iter().map(key).collect();
    let mut by_key: HashMap<&[u8], Vec<usize>> = HashMap::new();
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
fn neighbours_of(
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
            let (i, j) = (c % grid.nx, c / grid.nx);
            let mut spread = |n: usize| {
                if expanded[n] == u32::MAX && is_region(cells[n]) {
                    expanded[n] = expanded[c];
                    next.push(n);
                }
            };
            if i > 0 {
                spread(c - 1);
            }
            if i + 1 < grid.nx {
                spread(c + 1);
            }
            if j > 0 {
                spread(c - grid.nx);
            }
            if j + 1 < grid.ny {
                spread(c + grid.nx);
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
fn nearest_mapped_cells(grid: &Grid, cells: &[u32], mapped: usize, landmarks: usize) -> Vec<u32> {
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
