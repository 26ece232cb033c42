//! Region derivation by sampling: signatures on a grid, connected components, the robot-disc
//! test by distance transform, adjacency and boundary tracing. See the crate docs for the
//! error bounds.

use std::collections::HashMap;

use nalgebra::Point2;

use crate::map::Map;
use crate::qmap::{DeriveOptions, INSIDE, NO_REGION, Neighbour, QualitativeMap, Region};
use crate::raster::{
    Grid, components, simplify_loop, squared_distance_transform, trace_boundaries,
};
use crate::relation::PairRelation;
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
}

const MAX_CELLS: usize = 64_000_000;

impl QualitativeMap {
    /// Derives the regions of `map` with default options.
    pub fn derive(map: Map) -> Result<QualitativeMap, DeriveError> {
        Self::derive_with(map, DeriveOptions::default())
    }

    /// Derives the regions of `map` at the given resolution.
    pub fn derive_with(map: Map, options: DeriveOptions) -> Result<QualitativeMap, DeriveError> {
        let grid = make_grid(&map, options)?;
        let signatures = sample_signatures(&map, &grid, block_size(&map, &grid));
        Ok(build(map, options, grid, signatures))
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

/// Per cell: a signature id, or `INSIDE - k` inside landmark `k`; plus the signature table.
struct Sampled {
    cells: Vec<u32>,
    table: Vec<Vec<u8>>,
}

fn sample_signatures(map: &Map, grid: &Grid, block: usize) -> Sampled {
    let block_rows = grid.ny.div_ceil(block);
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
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
    let boxes: Vec<(Point2<f64>, Point2<f64>)> = lm
        .iter()
        .map(|l| {
            let v = l.footprint.vertices();
            let lo = v
                .iter()
                .fold(Point2::new(f64::INFINITY, f64::INFINITY), |a, p| a.inf(p));
            let hi = v
                .iter()
                .fold(Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY), |a, p| {
                    a.sup(p)
                });
            (lo, hi)
        })
        .collect();
    let mut index: HashMap<Vec<u8>, u32> = HashMap::new();
    let mut table: Vec<Vec<u8>> = Vec::new();
    let mut images = Vec::with_capacity(lm.len());
    let mut sig = vec![0u8; map.pairs().len()];
    let mut last: Option<(Vec<u8>, u32)> = None;
    let mut sample = |i: usize, j: usize| -> u32 {
        let p = grid.center(i, j);
        if let Err(k) = images_from(map, p, &mut images) {
            return INSIDE - k as u32;
        }
        for (s, &(a, b)) in sig.iter_mut().zip(map.pairs()) {
            *s = relate(
                p,
                (&lm[a].footprint, &images[a]),
                (&lm[b].footprint, &images[b]),
                map.tolerances,
            )
            .code();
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

fn build(map: Map, options: DeriveOptions, grid: Grid, sampled: Sampled) -> QualitativeMap {
    let n_lm = map.landmarks().len() as u32;
    let inside_min = INSIDE - n_lm;
    let is_inside = |c: u32| c > inside_min;
    let (comp, count) = components(&grid, &sampled.cells, is_inside);
    let ncell = grid.nx * grid.ny;

    // Per component: cells, sums, signature.
    let mut n_cells = vec![0usize; count];
    let mut sum = vec![(0.0f64, 0.0f64); count];
    let mut sig_of = vec![0u32; count];
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let c = grid.index(i, j);
            let k = comp[c];
            if k == u32::MAX {
                continue;
            }
            let p = grid.center(i, j);
            n_cells[k as usize] += 1;
            sum[k as usize].0 += p.x;
            sum[k as usize].1 += p.y;
            sig_of[k as usize] = sampled.cells[c];
        }
    }

    // Largest inscribed disc: distance to the nearest cell of another label or the grid edge.
    let label_of = |c: usize| {
        if comp[c] == u32::MAX {
            sampled.cells[c]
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
    let edt = squared_distance_transform(&grid, &boundary);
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
    let centroid =
        |k: usize| Point2::new(sum[k].0 / n_cells[k] as f64, sum[k].1 / n_cells[k] as f64);
    let mut order: Vec<usize> = (0..count).collect();
    let key = |k: usize| {
        let d = centroid(k) - centre;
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

    // Direct adjacency, and adjacency once negligible cells are shared out to the nearest
    // mapped region (so regions meeting through slivers are neighbours too).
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

    // Boundaries, in region order.
    let region_cells: Vec<u32> = cells
        .iter()
        .map(|&l| if is_region(l) { l } else { u32::MAX })
        .collect();
    let loops = trace_boundaries(&grid, &region_cells, count);

    let signatures: Vec<Vec<PairRelation>> = sampled
        .table
        .iter()
        .map(|s| {
            s.iter()
                .map(|&b| PairRelation::from_code(b).expect("codes come from PairRelation::code"))
                .collect()
        })
        .collect();
    let mut regions: Vec<Region> = order
        .iter()
        .zip(loops)
        .enumerate()
        .map(|(r, (&k, lps))| {
            let (radius, cell) = inscribed[k];
            let loops = lps
                .into_iter()
                .map(|lp| {
                    let pts: Vec<Point2<f64>> =
                        lp.iter().map(|&(i, j)| grid.corner(i, j)).collect();
                    simplify_loop(&pts, 0.75 * h)
                })
                .collect();
            Region {
                id: if r < mapped {
                    format!("R{}", r + 1)
                } else {
                    format!("N{}", r + 1 - mapped)
                },
                mapped: r < mapped,
                signature: signatures[sig_of[k] as usize].clone(),
                area: n_cells[k] as f64 * grid.hx * grid.hy,
                centroid: centroid(k),
                label_point: grid.center(cell % grid.nx, cell / grid.nx),
                inscribed_radius: radius,
                loops,
                neighbours: std::mem::take(&mut neighbours[r]),
                aliases: Vec::new(),
            }
        })
        .collect();
    let mut by_sig: HashMap<&[PairRelation], Vec<usize>> = HashMap::new();
    for (r, region) in regions[..mapped].iter().enumerate() {
        by_sig
            .entry(region.signature.as_slice())
            .or_default()
            .push(r);
    }
    let alias_lists: Vec<Vec<usize>> = (0..mapped)
        .map(|r| {
            by_sig[regions[r].signature.as_slice()]
                .iter()
                .copied()
                .filter(|&o| o != r)
                .collect()
        })
        .collect();
    for (r, a) in alias_lists.into_iter().enumerate() {
        regions[r].aliases = a;
    }
    let home = nearest_mapped_cells(&grid, &cells, mapped, map.landmarks().len());
    QualitativeMap {
        map,
        options,
        grid,
        cells,
        home,
        regions,
        mapped,
    }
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
