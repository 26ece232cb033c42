//! Which landmarks a camera could detect from a point whatever its heading: within range and
//! not mostly hidden behind nearer footprints. Heading-free, so it is tabulated once per map
//! on a coarse grid; the particle tracker adds the field of view.
//!
//! Why: a landmark in the field of view but hidden behind another is not detected, and a
//! tracker that expects it anyway drifts towards poses from which nothing would be hidden
//! (in aisles, most landmarks hide behind their neighbours).

use nalgebra::Point2;
use roc_core::Map;
use roc_core::viewpoint::visible_fractions;

/// Grid step, m: visibility changes over a footprint's width, not over a region's cell.
const STEP: f64 = 0.25;

/// A landmark showing at least this share of its image is expected to be detected.
pub(crate) const CLEAR_FRACTION: f64 = 0.5;

/// Below this share it is not expected to be detected at all (the detector needs a few
/// pixels); in between, whether it is says nothing.
pub(crate) const HIDDEN_FRACTION: f64 = 0.1;

/// Per coarse cell, bit masks of the first 64 landmarks in the clear and partly hidden, and
/// of those surely in range from anywhere in the cell.
#[derive(Debug, Clone)]
pub(crate) struct VisibilityGrid {
    origin: Point2<f64>,
    nx: usize,
    ny: usize,
    /// Per cell `[clear, partly, within]`, side by side: a particle reads all three.
    cells: Vec<[u64; 3]>,
}

impl VisibilityGrid {
    /// Tabulates `map` over its bounds at cell centres; landmarks farther than
    /// `camera.max_range + range_pad` from every point of a cell count as hidden there, and
    /// those nearer than `camera.max_range − range_pad` (less a micrometre for rounding) to
    /// every point of it are surely in range.
    pub(crate) fn new(map: &Map, range_pad: f64) -> VisibilityGrid {
        let half_diagonal = STEP * std::f64::consts::FRAC_1_SQRT_2;
        let reach = map.camera.max_range + range_pad + half_diagonal;
        let sure = map.camera.max_range - range_pad - half_diagonal - 1e-6;
        let (lo, hi) = (map.bounds.min, map.bounds.max);
        let nx = (((hi.x - lo.x) / STEP).ceil() as usize).max(1);
        let ny = (((hi.y - lo.y) / STEP).ceil() as usize).max(1);
        let centroids: Vec<Point2<f64>> = map
            .landmarks()
            .iter()
            .map(|l| l.footprint.centroid())
            .collect();
        let mut cells = vec![[0u64; 3]; nx * ny];
        let mut fractions = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let p = Point2::new(
                    lo.x + (i as f64 + 0.5) * STEP,
                    lo.y + (j as f64 + 0.5) * STEP,
                );
                visible_fractions(map, p, &mut fractions);
                let (mut c, mut q, mut w) = (0u64, 0u64, 0u64);
                for (k, &f) in fractions.iter().enumerate().take(64) {
                    let d = (centroids[k] - p).norm();
                    if d > reach {
                        continue;
                    }
                    if d < sure {
                        w |= 1 << k;
                    }
                    if f >= CLEAR_FRACTION {
                        c |= 1 << k;
                    } else if f >= HIDDEN_FRACTION {
                        q |= 1 << k;
                    }
                }
                cells[j * nx + i] = [c, q, w];
            }
        }
        VisibilityGrid {
            origin: lo,
            nx,
            ny,
            cells,
        }
    }

    /// The coarse cell of `(x, y)`, `None` off the grid.
    #[inline]
    pub(crate) fn cell(&self, x: f64, y: f64) -> Option<usize> {
        let (u, v) = ((x - self.origin.x) / STEP, (y - self.origin.y) / STEP);
        if u < 0.0 || v < 0.0 {
            return None;
        }
        let (i, j) = (u as usize, v as usize);
        (i < self.nx && j < self.ny).then(|| j * self.nx + i)
    }

    /// Bit masks of the first 64 landmarks in the clear and partly hidden from `cell`.
    #[inline]
    pub(crate) fn masks(&self, cell: usize) -> (u64, u64) {
        let [clear, partly, _] = self.cells[cell];
        (clear, partly)
    }

    /// Bit mask of the first 64 landmarks whose centroid is nearer than the range less the
    /// pad to every point of `cell` (hidden or not).
    #[inline]
    pub(crate) fn within(&self, cell: usize) -> u64 {
        self.cells[cell][2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_behind_another_is_hidden_and_beside_it_clear() {
        let map = Map::from_toml(
            r#"
name = "t"
[bounds]
min = [-4.0, -4.0]
max = [4.0, 6.0]
[[landmark]]
id = "big"
center = [0.0, 0.0]
size = [2.0, 0.4]
height = 1.0
[[landmark]]
id = "small"
center = [0.0, 2.0]
size = [0.4, 0.4]
height = 1.0
"#,
        )
        .expect("map");
        let g = VisibilityGrid::new(&map, 0.0);
        // (clear, partly hidden) masks: bit 0 the big box, bit 1 the small one.
        let behind = g.cell(0.1, -2.9).expect("on the grid");
        assert_eq!(g.masks(behind), (0b01, 0b00));
        let beside = g.cell(3.6, 1.1).expect("on the grid");
        assert_eq!(g.masks(beside).0 & 0b10, 0b10);
        assert_eq!(g.cell(-5.0, 0.0), None);
    }
}
