//! Raster helpers for region derivation: the sampling grid, connected components, the
//! Euclidean distance transform and boundary tracing.

use nalgebra::Point2;

/// A regular grid of cells over a rectangle; cell `(i, j)` is column `i`, row `j`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// South-west corner of cell (0, 0), m.
    pub origin: Point2<f64>,
    /// Cell width, m.
    pub hx: f64,
    /// Cell height, m.
    pub hy: f64,
    /// Number of columns.
    pub nx: usize,
    /// Number of rows.
    pub ny: usize,
}

impl Grid {
    /// Linear index of cell `(i, j)`.
    #[inline]
    pub fn index(&self, i: usize, j: usize) -> usize {
        j * self.nx + i
    }
    /// The 4-connected neighbours of cell `c` (a linear index) inside the grid: west, east,
    /// south, north, in that order.
    #[inline]
    pub fn neighbours4(&self, c: usize) -> impl Iterator<Item = usize> + use<> {
        let (i, j, nx) = (c % self.nx, c / self.nx, self.nx);
        [
            (i > 0).then(|| c - 1),
            (i + 1 < nx).then(|| c + 1),
            (j > 0).then(|| c - nx),
            (j + 1 < self.ny).then(|| c + nx),
        ]
        .into_iter()
        .flatten()
    }
    /// Centre of cell `(i, j)`, m.
    #[inline]
    pub fn center(&self, i: usize, j: usize) -> Point2<f64> {
        Point2::new(
            self.origin.x + (i as f64 + 0.5) * self.hx,
            self.origin.y + (j as f64 + 0.5) * self.hy,
        )
    }
    /// The cell containing `p`, if it is inside the grid.
    #[inline]
    pub fn cell_of(&self, p: Point2<f64>) -> Option<(usize, usize)> {
        let fi = (p.x - self.origin.x) / self.hx;
        let fj = (p.y - self.origin.y) / self.hy;
        if !(fi >= 0.0 && fj >= 0.0) {
            return None;
        }
        let (i, j) = (
            (fi as usize).min(self.nx - 1),
            (fj as usize).min(self.ny - 1),
        );
        (fi <= self.nx as f64 && fj <= self.ny as f64).then_some((i, j))
    }
    /// Grid corner `(i, j)` (0..=nx, 0..=ny) as a point, m.
    pub fn corner(&self, i: usize, j: usize) -> Point2<f64> {
        Point2::new(
            self.origin.x + i as f64 * self.hx,
            self.origin.y + j as f64 * self.hy,
        )
    }
}

/// Labels 4-connected components of equal `values`, skipping cells whose value is `skip`.
/// Returns the component of each cell (`u32::MAX` for skipped ones) and the count.
pub fn components(grid: &Grid, values: &[u32], skip: impl Fn(u32) -> bool) -> (Vec<u32>, usize) {
    let mut comp = vec![u32::MAX; values.len()];
    let mut next = 0u32;
    let mut stack = Vec::new();
    for start in 0..values.len() {
        if comp[start] != u32::MAX || skip(values[start]) {
            continue;
        }
        let v = values[start];
        comp[start] = next;
        stack.push(start);
        while let Some(c) = stack.pop() {
            for n in grid.neighbours4(c) {
                if comp[n] == u32::MAX && values[n] == v {
                    comp[n] = next;
                    stack.push(n);
                }
            }
        }
        next += 1;
    }
    (comp, next as usize)
}

/// Squared Euclidean distance, in cells, from each cell to the nearest cell where `feature`
/// is true (Felzenszwalb & Huttenlocher's linear-time transform). `f64::INFINITY` if none.
pub fn squared_distance_transform(grid: &Grid, feature: &[bool]) -> Vec<f64> {
    let (nx, ny) = (grid.nx, grid.ny);
    let mut d: Vec<f64> = feature
        .iter()
        .map(|&f| if f { 0.0 } else { f64::INFINITY })
        .collect();
    let n = nx.max(ny);
    let (mut f, mut out, mut v, mut z) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0usize; n],
        vec![0.0; n + 1],
    );
    for i in 0..nx {
        for j in 0..ny {
            f[j] = d[j * nx + i];
        }
        dt_1d(&f[..ny], &mut out[..ny], &mut v, &mut z);
        for j in 0..ny {
            d[j * nx + i] = out[j];
        }
    }
    for j in 0..ny {
        f[..nx].copy_from_slice(&d[j * nx..(j + 1) * nx]);
        dt_1d(&f[..nx], &mut out[..nx], &mut v, &mut z);
        d[j * nx..(j + 1) * nx].copy_from_slice(&out[..nx]);
    }
    d
}

fn dt_1d(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    // Lower envelope of the parabolas rooted at the finite samples only.
    let mut k: isize = -1;
    for q in 0..f.len() {
        if !f[q].is_finite() {
            continue;
        }
        loop {
            if k < 0 {
                k = 0;
                v[0] = q;
                z[0] = f64::NEG_INFINITY;
                z[1] = f64::INFINITY;
                break;
            }
            let p = v[k as usize];
            let s =
                ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            if s <= z[k as usize] {
                k -= 1;
                continue;
            }
            k += 1;
            v[k as usize] = q;
            z[k as usize] = s;
            z[k as usize + 1] = f64::INFINITY;
            break;
        }
    }
    if k < 0 {
        out.fill(f64::INFINITY);
        return;
    }
    let mut k = 0usize;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let dq = q as f64 - p as f64;
        *o = dq * dq + f[p];
    }
}

/// Traces the boundary of every component as closed loops of grid corners, the component on
/// the left (outer boundaries counter-clockwise, holes clockwise). At a corner shared with a
/// diagonal cell of the same component the trace turns left, keeping loops 4-connected.
/// Runs in time linear in the grid.
pub fn trace_boundaries(grid: &Grid, comp: &[u32], count: usize) -> Vec<Vec<Vec<(usize, usize)>>> {
    let (nx, ny) = (grid.nx as isize, grid.ny as isize);
    let at = |i: isize, j: isize| -> u32 {
        if i >= 0 && j >= 0 && i < nx && j < ny {
            comp[(j * nx + i) as usize]
        } else {
            u32::MAX
        }
    };
    // Directions E, N, W, S; the cells to the left and right of the edge leaving corner
    // (i, j) in each direction.
    const STEP: [(isize, isize); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];
    const LEFT: [(isize, isize); 4] = [(0, 0), (-1, 0), (-1, -1), (0, -1)];
    const RIGHT: [(isize, isize); 4] = [(0, -1), (0, 0), (-1, 0), (-1, -1)];
    let is_edge = |i: isize, j: isize, d: usize, c: u32| {
        at(i + LEFT[d].0, j + LEFT[d].1) == c && at(i + RIGHT[d].0, j + RIGHT[d].1) != c
    };
    let corners_x = nx + 1;
    let mut used = vec![0u8; ((nx + 1) * (ny + 1)) as usize];
    let mut loops: Vec<Vec<Vec<(usize, usize)>>> = vec![Vec::new(); count];
    for j in 0..ny {
        for i in 0..nx {
            let c = at(i, j);
            if c == u32::MAX {
                continue;
            }
            // The cell's four sides as edges leaving one of its corners, interior on the left.
            for (ci, cj, d) in [
                (i, j, 0usize),
                (i + 1, j, 1),
                (i + 1, j + 1, 2),
                (i, j + 1, 3),
            ] {
                let bit = 1u8 << d;
                if used[(cj * corners_x + ci) as usize] & bit != 0 || !is_edge(ci, cj, d, c) {
                    continue;
                }
                let mut lp = Vec::new();
                let (mut pi, mut pj, mut pd) = (ci, cj, d);
                loop {
                    used[(pj * corners_x + pi) as usize] |= 1 << pd;
                    lp.push((pi as usize, pj as usize));
                    pi += STEP[pd].0;
                    pj += STEP[pd].1;
                    if (pi, pj) == (ci, cj) {
                        break;
                    }
                    let next = [(pd + 1) % 4, pd, (pd + 3) % 4].into_iter().find(|&nd| {
                        used[(pj * corners_x + pi) as usize] & (1 << nd) == 0
                            && is_edge(pi, pj, nd, c)
                    });
                    match next {
                        Some(nd) => pd = nd,
                        None => break,
                    }
                }
                loops[c as usize].push(remove_collinear(lp));
            }
        }
    }
    loops
}

fn remove_collinear(lp: Vec<(usize, usize)>) -> Vec<(usize, usize)> {
    let n = lp.len();
    if n < 4 {
        return lp;
    }
    (0..n)
        .filter(|&k| {
            let (a, b, c) = (lp[(k + n - 1) % n], lp[k], lp[(k + 1) % n]);
            let cross = (b.0 as isize - a.0 as isize) * (c.1 as isize - b.1 as isize)
                - (b.1 as isize - a.1 as isize) * (c.0 as isize - b.0 as isize);
            cross != 0
        })
        .map(|k| lp[k])
        .collect()
}

/// Douglas–Peucker simplification of a closed loop, tolerance `eps` (m).
pub fn simplify_loop(points: &[Point2<f64>], eps: f64) -> Vec<Point2<f64>> {
    simplify_loop_keeping_area(points, eps, f64::INFINITY)
}

/// As [`simplify_loop`], and a run of vertices is replaced by its chord only if the area between
/// them is at most `max_area` (m²), so the loop's area drifts by at most that much per chord
/// (Douglas–Peucker alone bounds the distance, not the area, of a staircase it straightens).
pub fn simplify_loop_keeping_area(
    points: &[Point2<f64>],
    eps: f64,
    max_area: f64,
) -> Vec<Point2<f64>> {
    let n = points.len();
    if n <= 4 {
        return points.to_vec();
    }
    // Split the loop at the vertex farthest from the first one, simplify both halves.
    let far = (1..n).max_by(|&a, &b| {
        let da = (points[a] - points[0]).norm_squared();
        let db = (points[b] - points[0]).norm_squared();
        da.total_cmp(&db)
    });
    let far = far.unwrap_or(n / 2);
    let mut keep = vec![false; n + 1];
    keep[0] = true;
    keep[far] = true;
    keep[n] = true;
    let closed: Vec<Point2<f64>> = points
        .iter()
        .copied()
        .chain(std::iter::once(points[0]))
        .collect();
    let bounds = Bounds { eps, max_area };
    dp(&closed, 0, far, bounds, &mut keep);
    dp(&closed, far, n, bounds, &mut keep);
    (0..n).filter(|&k| keep[k]).map(|k| points[k]).collect()
}

/// What a chord may differ from the run of vertices it replaces by.
#[derive(Clone, Copy)]
struct Bounds {
    /// Distance of any vertex from the chord, m.
    eps: f64,
    /// Area between the run and the chord, m² (infinite: not checked).
    max_area: f64,
}

/// Area between the run `p[a..=b]` and its chord, m².
fn chain_area(p: &[Point2<f64>], a: usize, b: usize) -> f64 {
    let o = p[a];
    let twice: f64 = (a..b).map(|k| (p[k] - o).perp(&(p[k + 1] - o))).sum();
    0.5 * twice.abs()
}

fn dp(p: &[Point2<f64>], a: usize, b: usize, bounds: Bounds, keep: &mut [bool]) {
    if b <= a + 1 {
        return;
    }
    let (pa, pb) = (p[a], p[b]);
    let ab = pb - pa;
    let len = ab.norm();
    let mut worst = (0.0, a);
    for (k, q) in p.iter().enumerate().take(b).skip(a + 1) {
        let ap = q - pa;
        let d = if len < 1e-15 {
            ap.norm()
        } else {
            (ab.x * ap.y - ab.y * ap.x).abs() / len
        };
        if d > worst.0 {
            worst = (d, k);
        }
    }
    let too_much_area =
        bounds.max_area.is_finite() && worst.1 > a && chain_area(p, a, b) > bounds.max_area;
    if worst.0 > bounds.eps || too_much_area {
        keep[worst.1] = true;
        dp(p, a, worst.1, bounds, keep);
        dp(p, worst.1, b, bounds, keep);
    }
}

/// The outer loop of a region's boundary loops: the one of largest signed area (empty if none).
pub fn outer_loop(loops: &[Vec<Point2<f64>>]) -> &[Point2<f64>] {
    loops
        .iter()
        .max_by(|a, b| signed_area(a).total_cmp(&signed_area(b)))
        .map_or(&[], |v| v.as_slice())
}

/// Signed area of a closed polygon, m² (positive when counter-clockwise).
pub fn signed_area(points: &[Point2<f64>]) -> f64 {
    let n = points.len();
    (0..n)
        .map(|k| points[k].x * points[(k + 1) % n].y - points[(k + 1) % n].x * points[k].y)
        .sum::<f64>()
        / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cell staircase under the digital line `y = slope·x` (columns of `h`), closed along
    /// the axes: what tracing a region bounded by a slanted line of sight gives.
    fn staircase(columns: usize, slope: f64, h: f64) -> Vec<Point2<f64>> {
        let top = |i: usize| ((slope * i as f64).floor() + 1.0) * h;
        let mut lp = vec![Point2::new(0.0, 0.0), Point2::new(columns as f64 * h, 0.0)];
        for i in (0..columns).rev() {
            lp.push(Point2::new((i + 1) as f64 * h, top(i)));
            lp.push(Point2::new(i as f64 * h, top(i)));
        }
        lp
    }

    fn distance_to_loop(q: Point2<f64>, lp: &[Point2<f64>]) -> f64 {
        (0..lp.len())
            .map(|k| {
                let (a, b) = (lp[k], lp[(k + 1) % lp.len()]);
                let t = ((q - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
                (q - (a + (b - a) * t)).norm()
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn keeping_area_straightens_a_staircase_within_its_bounds() {
        let h = 0.05;
        for slope in [0.3, 0.45, 0.7] {
            let lp = staircase(60, slope, h);
            let plain = simplify_loop(&lp, 0.5 * h);
            let kept = simplify_loop_keeping_area(&lp, h, 0.25 * h * h);
            // A third fewer vertices at least (about 45 % fewer on the shipped maps).
            assert!(
                kept.len() * 3 < plain.len() * 2,
                "{slope}: {} vs {}",
                kept.len(),
                plain.len()
            );
            let drift = (signed_area(&kept) - signed_area(&lp)).abs();
            assert!(
                drift <= kept.len() as f64 * 0.25 * h * h,
                "{slope}: drift {drift}"
            );
            assert!(drift <= 0.01 * signed_area(&lp), "{slope}: drift {drift}");
            for &q in &lp {
                assert!(distance_to_loop(q, &kept) <= h + 1e-12, "{slope}: {q}");
            }
        }
        // Unbounded area is plain Douglas–Peucker.
        let lp = staircase(20, 0.3, h);
        assert_eq!(
            simplify_loop_keeping_area(&lp, 0.5 * h, f64::INFINITY),
            simplify_loop(&lp, 0.5 * h)
        );
    }

    fn grid(nx: usize, ny: usize) -> Grid {
        Grid {
            origin: Point2::new(0.0, 0.0),
            hx: 1.0,
            hy: 1.0,
            nx,
            ny,
        }
    }

    #[test]
    fn edt_matches_brute_force() {
        let g = grid(9, 7);
        let feature: Vec<bool> = (0..63).map(|k| k == 10 || k == 50 || k == 33).collect();
        let d = squared_distance_transform(&g, &feature);
        for (c, &dc) in d.iter().enumerate() {
            let (i, j) = ((c % 9) as f64, (c / 9) as f64);
            let brute = (0..63)
                .filter(|&k| feature[k])
                .map(|k| ((k % 9) as f64 - i).powi(2) + ((k / 9) as f64 - j).powi(2))
                .fold(f64::INFINITY, f64::min);
            assert_eq!(dc, brute, "cell {c}");
        }
    }

    #[test]
    fn ring_component_has_outer_loop_and_hole() {
        // 5x5 ring of value 1 around a centre cell of value 2.
        let g = grid(5, 5);
        let values: Vec<u32> = (0..25).map(|k| if k == 12 { 2 } else { 1 }).collect();
        let (comp, n) = components(&g, &values, |_| false);
        assert_eq!(n, 2);
        let loops = trace_boundaries(&g, &comp, n);
        let ring = &loops[comp[0] as usize];
        assert_eq!(ring.len(), 2);
        let areas: Vec<f64> = ring
            .iter()
            .map(|lp| signed_area(&lp.iter().map(|&(i, j)| g.corner(i, j)).collect::<Vec<_>>()))
            .collect();
        assert!(areas.contains(&25.0) && areas.contains(&-1.0), "{areas:?}");
    }

    #[test]
    fn diagonal_cells_are_separate_components_with_separate_loops() {
        let g = grid(2, 2);
        let values = vec![1, 0, 0, 1];
        let (comp, n) = components(&g, &values, |_| false);
        assert_eq!(n, 4);
        let loops = trace_boundaries(&g, &comp, n);
        assert!(loops.iter().all(|l| l.len() == 1 && l[0].len() == 4));
    }
}
