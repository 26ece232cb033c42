//! The region graph the filter runs on: areas, perimeters and neighbours with shared
//! boundary lengths. Built from a qualitative map, or synthetic for benchmarks.

use roc_core::QualitativeMap;

/// States of the filter (mapped regions) and their adjacency.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionGraph {
    /// Region area, m².
    pub areas: Vec<f64>,
    /// Per region: `(neighbour, shared boundary length in m)`, neighbours distinct and ≠ self.
    pub neighbours: Vec<Vec<(usize, f64)>>,
}

impl RegionGraph {
    /// The mapped regions of a qualitative map (neighbours through negligible regions included).
    pub fn from_map(qmap: &QualitativeMap) -> RegionGraph {
        let mapped = qmap.mapped_regions();
        RegionGraph {
            areas: mapped.iter().map(|r| r.area).collect(),
            neighbours: mapped
                .iter()
                .map(|r| {
                    r.neighbours
                        .iter()
                        .filter(|n| n.region < mapped.len())
                        .map(|n| (n.region, n.shared_length))
                        .collect()
                })
                .collect(),
        }
    }

    /// A synthetic `side × side` lattice of square regions of `cell` metres with 4-neighbours
    /// and, every `diagonal_every` cells, one diagonal link (so degrees vary): the benchmark graph.
    pub fn lattice(side: usize, cell: f64, diagonal_every: usize) -> RegionGraph {
        let n = side * side;
        let mut neighbours = vec![Vec::new(); n];
        let mut link = |a: usize, b: usize, len: f64| {
            neighbours[a].push((b, len));
            neighbours[b].push((a, len));
        };
        for j in 0..side {
            for i in 0..side {
                let k = j * side + i;
                if i + 1 < side {
                    link(k, k + 1, cell);
                }
                if j + 1 < side {
                    link(k, k + side, cell);
                }
                if diagonal_every > 0
                    && k.is_multiple_of(diagonal_every)
                    && i + 1 < side
                    && j + 1 < side
                {
                    link(k, k + side + 1, 0.1 * cell);
                }
            }
        }
        RegionGraph {
            areas: vec![cell * cell; n],
            neighbours,
        }
    }

    /// Number of regions.
    pub fn len(&self) -> usize {
        self.areas.len()
    }

    /// True when there are no regions.
    pub fn is_empty(&self) -> bool {
        self.areas.is_empty()
    }

    /// Per region, the indices of its neighbours, without the boundary lengths.
    pub fn adjacency(&self) -> Vec<Vec<usize>> {
        self.neighbours
            .iter()
            .map(|n| n.iter().map(|&(r, _)| r).collect())
            .collect()
    }

    /// Total boundary a region shares with its neighbours, m.
    pub fn perimeter(&self, i: usize) -> f64 {
        self.neighbours[i].iter().map(|(_, l)| l).sum()
    }

    /// Breadth-first hop distances from `start`, up to `max_hops` (inclusive): `(region, hops)`.
    pub fn ball(&self, start: usize, max_hops: u32) -> Vec<(usize, u32)> {
        let mut seen = std::collections::HashMap::from([(start, 0u32)]);
        let mut out = vec![(start, 0)];
        let mut frontier = vec![start];
        for d in 1..=max_hops {
            let mut next = Vec::new();
            for &r in &frontier {
                for &(m, _) in &self.neighbours[r] {
                    if let std::collections::hash_map::Entry::Vacant(e) = seen.entry(m) {
                        e.insert(d);
                        out.push((m, d));
                        next.push(m);
                    }
                }
            }
            frontier = next;
        }
        out
    }
}

/// Regions A (1 m²) – B (4 m²) – C (1 m²) in a chain, boundaries of 1 m: the hand-computed
/// test fixture.
#[cfg(test)]
pub(crate) fn chain() -> RegionGraph {
    RegionGraph {
        areas: vec![1.0, 4.0, 1.0],
        neighbours: vec![vec![(1, 1.0)], vec![(0, 1.0), (2, 1.0)], vec![(1, 1.0)]],
    }
}
