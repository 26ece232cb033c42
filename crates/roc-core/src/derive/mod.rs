//! Region derivation by sampling: signatures on a grid (`sampling`), connected components
//! and the robot-disc test by distance transform (`components`), then the regions: order,
//! adjacency, boundary tracing, rules (`regions`). See the crate docs for the error bounds.

use std::collections::HashMap;

use crate::map::Map;
use crate::observable::footprint_boxes;
use crate::qmap::{DeriveOptions, INSIDE, QualitativeMap};
use crate::raster::Grid;
use crate::spec::RelationModel;

mod components;
mod regions;
mod sampling;

use components::region_components;
use regions::{
    assemble_regions, landmarks_centre, nearest_mapped_cells, neighbours_of, region_order,
    relabel_cells, set_aliases,
};
use sampling::{Sampled, block_size, sample_signatures};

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
    /// Cells wider than the robot's radius: a region of a cell or two would count as holding
    /// the robot, and slivers as mapped regions.
    #[error(
        "resolution {resolution} m is coarser than the robot's radius (robot.radius = {radius} m): regions too thin for the robot could not be told from the rest; use at most {radius} m"
    )]
    CoarserThanRobot {
        /// The resolution asked for, m.
        resolution: f64,
        /// The robot's radius, m.
        radius: f64,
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
    // Regression: at 0.5 m (twice the radius) every single cell held "the robot", and the
    // three-box map under full relations had 179 mapped regions instead of 25.
    if h > map.robot_radius {
        return Err(DeriveError::CoarserThanRobot {
            resolution: h,
            radius: map.robot_radius,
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

/// Phases 1–8 on the sampled signatures; each phase is a function of its own, tested in its
/// module.
fn build(
    map: Map,
    options: DeriveOptions,
    grid: Grid,
    sampled: Sampled,
) -> Result<QualitativeMap, DeriveError> {
    let n_lm = map.landmarks().len();
    let inside_min = INSIDE - n_lm as u32;
    let observable = map.relations == RelationModel::Observable;
    if observable && sampled.table.iter().all(|s| s.len() <= 1) {
        return Err(DeriveError::NothingCoObservable {
            max_range: map.camera.max_range,
            hfov_deg: map.camera.hfov.to_degrees(),
        });
    }
    // 1–2. Components of equal signature; slivers absorbed (observable relations).
    let parts = region_components(
        &grid,
        &sampled.cells,
        inside_min,
        map.robot_radius,
        observable,
    );
    // 3. Mapped regions first, counter-clockwise about the landmarks' centre.
    let mapped_comp = parts.holds_robot(map.robot_radius);
    let order = region_order(&parts.stats, &mapped_comp, landmarks_centre(&map));
    let mapped = mapped_comp.iter().filter(|&&m| m).count();
    let cells = relabel_cells(&parts.comp, &order, &sampled.cells);
    // 4. Neighbours, through negligible cells too.
    let neighbours = neighbours_of(&grid, &cells, parts.count, mapped, inside_min);
    // 5. Boundaries, signatures and rules.
    let mut regions = assemble_regions(
        &map,
        &grid,
        &parts,
        &order,
        &cells,
        mapped,
        neighbours,
        &sampled.table,
    );
    // 6. Mapped regions no rule (or signature) tells apart.
    set_aliases(&mut regions, mapped);
    // 7. Every cell's nearest mapped region.
    let home = nearest_mapped_cells(&grid, &cells, mapped, n_lm);
    // 8. The tables observable relations keep for perception.
    let (table, cell_signatures, table_index, variants) = if observable {
        let index = sampled
            .table
            .iter()
            .enumerate()
            .map(|(i, s)| (s.clone(), i as u32))
            .collect();
        let variants = order.iter().map(|&k| parts.variants[k].clone()).collect();
        (sampled.table, sampled.cells, index, variants)
    } else {
        (Vec::new(), Vec::new(), HashMap::new(), Vec::new())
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
        table,
        cell_signatures,
        table_index,
        variants,
    })
}
