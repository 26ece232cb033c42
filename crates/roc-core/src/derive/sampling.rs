//! Phase 0 of the derivation: the signature of every grid cell, sampled in blocks on threads
//! (a block whose perimeter agrees is filled from it; see [`block_size`]).

use std::collections::HashMap;

use nalgebra::Point2;

use crate::footprint::AngularImage;
use crate::map::Map;
use crate::observable::{encode_observable, footprint_boxes};
use crate::qmap::INSIDE;
use crate::raster::Grid;
use crate::spec::RelationModel;
use crate::viewpoint::{images_from, relate};

/// Per cell: a signature id, or `INSIDE - k` inside landmark `k`; plus the signature table
/// (full: one relation code per pair; observable: [`encode_observable`]'s bytes).
pub(crate) struct Sampled {
    pub(crate) cells: Vec<u32>,
    pub(crate) table: Vec<Vec<u8>>,
}

pub(super) fn sample_signatures(map: &Map, grid: &Grid, block: usize, threads: usize) -> Sampled {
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
pub(super) fn block_size(map: &Map, grid: &Grid) -> usize {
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
