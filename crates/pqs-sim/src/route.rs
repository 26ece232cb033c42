//! A closed route through free space that visits every mapped region it can reach, and a
//! driver that follows it the way the paper's robot drove: at walking pace, veering off
//! course at random, keeping its course (§7).
//!
//! Planning: free space is a grid of `CELL` m cells whose centres keep `clearance` from every
//! footprint and wall. Each reachable mapped region gets a waypoint (its free cell nearest its
//! label point, the point deepest inside it); the waypoints are ordered into a tour
//! (nearest neighbour, then 2-opt, on straight-line distance), each leg is an A* path on the
//! grid, shortened by line-of-sight shortcuts, and the tour is turned counter-clockwise so
//! that, on the whole, it turns left (the paper's robot turned left only).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use nalgebra::Point2;
use roc_core::{Map, QualitativeMap};

use crate::motion::{DriveOptions, Pose2, distance_to_footprint, landmarks_center};
use crate::rng::SimRng;

/// Side of a planning cell, m.
const CELL: f64 = 0.1;

/// A planned closed route.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// The closed polyline, m (the last point joins the first).
    pub path: Vec<Point2<f64>>,
    /// Indices into `path` of the waypoints (one per planned region), ascending: the driver
    /// passes through each.
    pub stops: Vec<usize>,
    /// Mapped regions the route has a waypoint in.
    pub planned_regions: usize,
    /// Mapped regions without a free cell reachable with the clearance.
    pub unreachable_regions: usize,
}

impl Route {
    /// Length of one lap, m.
    pub fn length(&self) -> f64 {
        let n = self.path.len();
        (0..n)
            .map(|k| (self.path[(k + 1) % n] - self.path[k]).norm())
            .sum()
    }
}

struct FreeGrid {
    origin: Point2<f64>,
    nx: usize,
    ny: usize,
    /// Distance to the nearest obstacle, m, or a negative value where blocked.
    clearance: Vec<f64>,
}

impl FreeGrid {
    fn new(map: &Map, clearance: f64) -> FreeGrid {
        let b = map.bounds;
        let nx = (b.width() / CELL).floor().max(1.0) as usize;
        let ny = (b.height() / CELL).floor().max(1.0) as usize;
        let origin = b.min;
        let mut out = vec![-1.0; nx * ny];
        for j in 0..ny {
            for i in 0..nx {
                let p = Point2::new(
                    origin.x + (i as f64 + 0.5) * CELL,
                    origin.y + (j as f64 + 0.5) * CELL,
                );
                let wall = (p.x - b.min.x)
                    .min(b.max.x - p.x)
                    .min(p.y - b.min.y)
                    .min(b.max.y - p.y);
                let d = map
                    .landmarks()
                    .iter()
                    .map(|l| distance_to_footprint(&l.footprint, p))
                    .fold(wall, f64::min);
                if d >= clearance {
                    out[j * nx + i] = d;
                }
            }
        }
        FreeGrid {
            origin,
            nx,
            ny,
            clearance: out,
        }
    }

    fn center(&self, c: usize) -> Point2<f64> {
        Point2::new(
            self.origin.x + ((c % self.nx) as f64 + 0.5) * CELL,
            self.origin.y + ((c / self.nx) as f64 + 0.5) * CELL,
        )
    }

    fn cell_of(&self, p: Point2<f64>) -> Option<usize> {
        let i = ((p.x - self.origin.x) / CELL).floor();
        let j = ((p.y - self.origin.y) / CELL).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny)
            .then(|| j as usize * self.nx + i as usize)
    }

    fn free(&self, c: usize) -> bool {
        self.clearance[c] >= 0.0
    }

    fn neighbours(&self, c: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (i, j) = ((c % self.nx) as isize, (c / self.nx) as isize);
        (-1isize..=1)
            .flat_map(move |dj| (-1isize..=1).map(move |di| (di, dj)))
            .filter(|&(di, dj)| di != 0 || dj != 0)
            .filter_map(move |(di, dj)| {
                let (a, b) = (i + di, j + dj);
                if a < 0 || b < 0 || a as usize >= self.nx || b as usize >= self.ny {
                    return None;
                }
                let n = b as usize * self.nx + a as usize;
                // No corner cutting past a blocked cell.
                let side_a = j as usize * self.nx + a as usize;
                let side_b = b as usize * self.nx + i as usize;
                let ok = self.free(n) && self.free(side_a) && self.free(side_b);
                ok.then_some((
                    n,
                    if di != 0 && dj != 0 {
                        CELL * 2f64.sqrt()
                    } else {
                        CELL
                    },
                ))
            })
    }

    /// Labels of 8-connected free components.
    fn components(&self) -> Vec<u32> {
        let mut label = vec![u32::MAX; self.clearance.len()];
        let mut next = 0u32;
        for start in 0..label.len() {
            if !self.free(start) || label[start] != u32::MAX {
                continue;
            }
            label[start] = next;
            let mut stack = vec![start];
            while let Some(c) = stack.pop() {
                for (n, _) in self.neighbours(c) {
                    if label[n] == u32::MAX {
                        label[n] = next;
                        stack.push(n);
                    }
                }
            }
            next += 1;
        }
        label
    }

    /// True when the straight segment `a`–`b` stays in free cells.
    fn clear_segment(&self, a: Point2<f64>, b: Point2<f64>) -> bool {
        let steps = ((b - a).norm() / (0.5 * CELL)).ceil().max(1.0) as usize;
        (0..=steps).all(|k| {
            let p = a + (b - a) * (k as f64 / steps as f64);
            self.cell_of(p).is_some_and(|c| self.free(c))
        })
    }

    /// A* from `from` to `to` (free cells), 8-connected; the cell sequence.
    fn path(&self, from: usize, to: usize) -> Option<Vec<usize>> {
        #[derive(PartialEq)]
        struct Item(f64, usize);
        impl Eq for Item {}
        impl PartialOrd for Item {
            fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
                Some(self.cmp(o))
            }
        }
        impl Ord for Item {
            fn cmp(&self, o: &Self) -> Ordering {
                o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
            }
        }
        let goal = self.center(to);
        let h = |c: usize| (self.center(c) - goal).norm();
        let mut cost = vec![f64::INFINITY; self.clearance.len()];
        let mut came = vec![usize::MAX; self.clearance.len()];
        let mut open = BinaryHeap::new();
        cost[from] = 0.0;
        open.push(Item(h(from), from));
        while let Some(Item(_, c)) = open.pop() {
            if c == to {
                let mut out = vec![to];
                let mut k = to;
                while k != from {
                    k = came[k];
                    out.push(k);
                }
                out.reverse();
                return Some(out);
            }
            for (n, w) in self.neighbours(c) {
                // Prefer cells away from obstacles: a small cost near them.
                let near = (0.6 - self.clearance[n]).max(0.0);
                let g = cost[c] + w * (1.0 + near);
                if g < cost[n] {
                    cost[n] = g;
                    came[n] = c;
                    open.push(Item(g + h(n), n));
                }
            }
        }
        None
    }
}

/// Plans a closed route through the mapped regions of `qmap` keeping `clearance` m from
/// footprints and walls. `None` when no mapped region has a free cell.
pub fn plan_route(qmap: &QualitativeMap, clearance: f64) -> Option<Route> {
    let map = qmap.map();
    let grid = FreeGrid::new(map, clearance);
    let mapped = qmap.mapped_regions().len();
    // The region of every free planning cell.
    let mut best: Vec<Option<(f64, f64, usize)>> = vec![None; mapped];
    for c in 0..grid.clearance.len() {
        if !grid.free(c) {
            continue;
        }
        let p = grid.center(c);
        let Some(r) = region_at(qmap, p) else {
            continue;
        };
        let label = qmap.mapped_regions()[r].label_point;
        // Nearest the label point, the point farthest inside the region: a robot passing
        // near the waypoint is then surely in the region.
        let key = (0.0, -(p - label).norm(), c);
        if best[r].is_none_or(|b| (key.0, key.1) > (b.0, b.1)) {
            best[r] = Some(key);
        }
    }
    // Keep the free component holding most waypoints.
    let comp = grid.components();
    let mut counts = std::collections::HashMap::<u32, usize>::new();
    for b in best.iter().flatten() {
        *counts.entry(comp[b.2]).or_default() += 1;
    }
    let main = counts
        .iter()
        .max_by_key(|(k, n)| (**n, std::cmp::Reverse(**k)))
        .map(|(k, _)| *k)?;
    let waypoints: Vec<usize> = best
        .iter()
        .flatten()
        .filter(|b| comp[b.2] == main)
        .map(|b| b.2)
        .collect();
    let planned = waypoints.len();
    let order = tour(&grid, &waypoints, landmarks_center(map));
    // Legs are shortened one by one, so every waypoint stays on the route.
    let mut path: Vec<Point2<f64>> = Vec::new();
    let mut stops: Vec<usize> = Vec::with_capacity(order.len());
    for k in 0..order.len() {
        let (a, b) = (order[k], order[(k + 1) % order.len()]);
        stops.push(path.len());
        if a == b {
            path.push(grid.center(a));
            continue;
        }
        let leg: Vec<Point2<f64>> = grid.path(a, b)?.iter().map(|&c| grid.center(c)).collect();
        let short = shortcut(&grid, &leg);
        path.extend_from_slice(&short[..short.len() - 1]);
    }
    if signed_area(&path) < 0.0 {
        path.reverse();
        let n = path.len();
        stops = stops.iter().map(|&k| n - 1 - k).collect();
        stops.sort_unstable();
    }
    Some(Route {
        path,
        stops,
        planned_regions: planned,
        unreachable_regions: mapped - planned,
    })
}

/// The mapped region a point lies in.
fn region_at(qmap: &QualitativeMap, p: Point2<f64>) -> Option<usize> {
    match qmap.locate(p) {
        roc_core::Location::Mapped(r) => Some(r),
        _ => None,
    }
}

/// Waypoint order: nearest neighbour from the one nearest `start`, then 2-opt.
fn tour(grid: &FreeGrid, waypoints: &[usize], start: Point2<f64>) -> Vec<usize> {
    let pts: Vec<Point2<f64>> = waypoints.iter().map(|&c| grid.center(c)).collect();
    let n = pts.len();
    if n <= 2 {
        return waypoints.to_vec();
    }
    let d = |a: usize, b: usize| (pts[a] - pts[b]).norm();
    let first = (0..n)
        .min_by(|&a, &b| (pts[a] - start).norm().total_cmp(&(pts[b] - start).norm()))
        .unwrap_or(0);
    let mut used = vec![false; n];
    let mut order = vec![first];
    used[first] = true;
    for _ in 1..n {
        let last = order[order.len() - 1];
        let next = (0..n)
            .filter(|&k| !used[k])
            .min_by(|&a, &b| d(last, a).total_cmp(&d(last, b)))
            .unwrap_or(last);
        used[next] = true;
        order.push(next);
    }
    // 2-opt, bounded passes.
    for _ in 0..20 {
        let mut improved = false;
        for i in 0..n - 1 {
            for j in i + 2..n {
                let (a, b) = (order[i], order[i + 1]);
                let (c, e) = (order[j], order[(j + 1) % n]);
                if a == e {
                    continue;
                }
                if d(a, c) + d(b, e) < d(a, b) + d(c, e) - 1e-9 {
                    order[i + 1..=j].reverse();
                    improved = true;
                }
            }
        }
        if !improved {
            break;
        }
    }
    order.into_iter().map(|k| waypoints[k]).collect()
}

/// Shortens a cell path with straight shortcuts that stay in free space; keeps both ends.
fn shortcut(grid: &FreeGrid, points: &[Point2<f64>]) -> Vec<Point2<f64>> {
    const WINDOW: usize = 80;
    let mut out = Vec::new();
    let mut i = 0;
    while i < points.len() {
        out.push(points[i]);
        let mut j = i + 1;
        let end = (i + WINDOW).min(points.len() - 1);
        for k in (i + 2..=end).rev() {
            if grid.clear_segment(points[i], points[k]) {
                j = k;
                break;
            }
        }
        i = j;
    }
    out
}

fn signed_area(path: &[Point2<f64>]) -> f64 {
    let n = path.len();
    (0..n)
        .map(|k| {
            let (a, b) = (path[k], path[(k + 1) % n]);
            a.x * b.y - b.x * a.y
        })
        .sum::<f64>()
        / 2.0
}

/// Follows a [`Route`] round and round: pure pursuit at the drive's speed, turn rate
/// limited, the course veering at random (an Ornstein–Uhlenbeck offset) and kept.
#[derive(Debug, Clone)]
pub struct RouteDriver {
    options: DriveOptions,
    path: Vec<Point2<f64>>,
    /// Arc length at each path point, m; `cum[n]` closes the loop.
    cum: Vec<f64>,
    /// Progress along the path, m.
    s: f64,
    pose: Pose2,
    veer: f64,
    /// Arc length of each waypoint, m, ascending; the index of the next one to reach.
    stop_s: Vec<f64>,
    next_stop: usize,
    /// Seconds since a landmark was last in the camera's view (negative: a look-around
    /// failed, and the driver waits that much longer before the next).
    blind_for: f64,
    /// A look-around under way: how far it has turned, rad, and how long a landmark has been
    /// in view during it, s.
    look: Option<(f64, f64)>,
    /// Distance driven since the last look-around ended, m.
    since_look: f64,
}

/// After this long with no landmark in view the driver stops and turns left on the spot to
/// look for one, s: a tour through free space would otherwise drive for tens of seconds with
/// the camera facing a wall, where nothing can localise the robot.
const LOOK_AFTER_S: f64 = 3.0;

/// A look-around ends once a landmark has been in view this long, s (it sweeps past the
/// camera at the turn rate), or after a full turn.
const LOOK_HOLD_S: f64 = 1.5;

/// How far the robot drives after a look-around before it may look again, m: where the route
/// runs along a wall for long, looking at every stop would leave no time for the tour.
const LOOK_SPACING_M: f64 = 2.0;

/// Start points drawn at most, looking for one with a landmark in view.
const START_DRAWS: usize = 50;

/// After a full turn that found nothing, how long to drive before looking again, s.
const LOOK_COOLDOWN_S: f64 = 15.0;

/// How close the driver must come to a waypoint before heading for the next, m.
const STOP_REACH: f64 = 0.04;

/// How far ahead of its progress the driver aims, m.
const LOOKAHEAD: f64 = 0.4;

impl RouteDriver {
    /// A driver starting at a random point of the route, facing along it, where a landmark
    /// is in the camera's view (the first of 50 draws that has one, else the
    /// last): as the loops start with the camera on the landmarks. A run that starts facing a
    /// wall spends its first seconds turning to find one (7 s on some seeds of the three-box
    /// tour), and every frame of them is a frame no localiser can answer.
    pub fn new(route: &Route, map: &Map, options: DriveOptions, rng: &mut SimRng) -> RouteDriver {
        let path = route.path.clone();
        let mut cum = vec![0.0];
        for k in 0..path.len() {
            let next = path[(k + 1) % path.len()];
            cum.push(cum[k] + (next - path[k]).norm());
        }
        let total = cum[path.len()].max(1e-9);
        let s = rng.uniform(0.0, total);
        let stop_s: Vec<f64> = route.stops.iter().map(|&k| cum[k]).collect();
        let next_stop = stop_s.iter().position(|&w| w > s).unwrap_or(0);
        let mut d = RouteDriver {
            options,
            path,
            cum,
            s,
            pose: Pose2 {
                x: 0.0,
                y: 0.0,
                yaw: 0.0,
            },
            veer: 0.0,
            stop_s,
            next_stop,
            // A robot that wakes up with nothing in view looks around first.
            blind_for: LOOK_AFTER_S,
            look: None,
            since_look: LOOK_SPACING_M,
        };
        d.place(s);
        for _ in 1..START_DRAWS {
            if landmark_in_view(map, d.pose) {
                break;
            }
            d.place(rng.uniform(0.0, total));
        }
        d
    }

    /// Puts the robot at arc length `s` of the route, facing along it.
    fn place(&mut self, s: f64) {
        let p = self.at(s);
        let q = self.at(s + 0.2);
        self.s = s;
        self.pose = Pose2 {
            x: p.x,
            y: p.y,
            yaw: (q.y - p.y).atan2(q.x - p.x),
        };
        self.next_stop = self.stop_s.iter().position(|&w| w > s).unwrap_or(0);
    }

    fn total(&self) -> f64 {
        self.cum[self.path.len()]
    }

    /// The route point at arc length `s` (wrapped), m.
    fn at(&self, s: f64) -> Point2<f64> {
        let n = self.path.len();
        if n == 1 {
            return self.path[0];
        }
        let s = s.rem_euclid(self.total().max(1e-9));
        let k = self.cum.partition_point(|&c| c <= s).clamp(1, n) - 1;
        let len = (self.cum[k + 1] - self.cum[k]).max(1e-12);
        let t = (s - self.cum[k]) / len;
        self.path[k] + (self.path[(k + 1) % n] - self.path[k]) * t
    }

    /// Turns on the spot while a look-around is under way (true), starting one after
    /// [`LOOK_AFTER_S`] without a landmark in view.
    fn look_around(&mut self, map: &Map, dt: f64) -> bool {
        let in_view = landmark_in_view(map, self.pose);
        match self.look {
            None => {
                self.blind_for = if in_view { 0.0 } else { self.blind_for + dt };
                if self.blind_for < LOOK_AFTER_S || self.since_look < LOOK_SPACING_M {
                    return false;
                }
                self.look = Some((0.0, 0.0));
            }
            Some((turned, seen)) => {
                let seen = if in_view { seen + dt } else { seen };
                if seen >= LOOK_HOLD_S {
                    self.look = None;
                    self.blind_for = 0.0;
                    self.since_look = 0.0;
                    return false;
                }
                if turned >= std::f64::consts::TAU {
                    self.look = None;
                    self.blind_for = -LOOK_COOLDOWN_S;
                    self.since_look = 0.0;
                    return false;
                }
                self.look = Some((turned, seen));
            }
        }
        let turn = self.options.max_turn_rate * dt;
        self.pose.yaw = roc_core::angle::wrap(self.pose.yaw + turn);
        if let Some((turned, _)) = self.look.as_mut() {
            *turned += turn;
        }
        true
    }

    /// The current pose.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// Advances by `dt` seconds.
    pub fn step(&mut self, map: &Map, dt: f64, rng: &mut SimRng) -> Pose2 {
        let o = self.options;
        self.veer = o.veer_step(self.veer, dt, rng);
        if self.look_around(map, dt) {
            return self.pose;
        }
        let here = self.pose.point();
        let total = self.total().max(1e-9);
        // The next waypoint, as arc length at or after the progress; reached ones pass on.
        let mut stop = f64::INFINITY;
        for _ in 0..self.stop_s.len() {
            let mut w = self.stop_s[self.next_stop];
            if w < self.s {
                w += total;
            }
            if (self.at(w) - here).norm() < STOP_REACH {
                self.next_stop = (self.next_stop + 1) % self.stop_s.len();
                continue;
            }
            stop = w;
            break;
        }
        // Progress: the nearest route point within the next couple of metres, not past the
        // next waypoint until it is reached.
        let mut best = (f64::INFINITY, self.s);
        for k in 0..=40 {
            let s = (self.s + 0.05 * k as f64).min(stop);
            let d = (self.at(s) - here).norm();
            if d < best.0 {
                best = (d, s);
            }
        }
        let target = self.at((best.1 + LOOKAHEAD).min(stop));
        self.s = best.1.rem_euclid(total);
        let desired = (target.y - here.y).atan2(target.x - here.x) + self.veer;
        let error = roc_core::angle::wrap(desired - self.pose.yaw);
        let turn = (2.0 * error).clamp(-o.max_turn_rate, o.max_turn_rate);
        let speed = if error.abs() > 1.0 {
            0.0
        } else {
            o.speed * error.cos().max(0.0)
        };
        let yaw = roc_core::angle::wrap(self.pose.yaw + turn * dt);
        let next = Point2::new(
            self.pose.x + speed * dt * yaw.cos(),
            self.pose.y + speed * dt * yaw.sin(),
        );
        let margin = map.robot_radius;
        let blocked = map
            .landmarks()
            .iter()
            .any(|l| distance_to_footprint(&l.footprint, next) < margin)
            || !map.bounds.contains(next);
        self.pose.yaw = yaw;
        if !blocked {
            self.since_look += (next - here).norm();
            self.pose.x = next.x;
            self.pose.y = next.y;
        }
        self.pose
    }
}

/// True when some landmark's centroid is within the camera's range and field of view from
/// `pose` (occlusion aside: the driver looks, it does not see).
fn landmark_in_view(map: &Map, pose: Pose2) -> bool {
    let axis = pose.yaw + map.camera.yaw;
    map.landmarks().iter().any(|l| {
        let c = l.footprint.centroid();
        let (dx, dy) = (c.x - pose.x, c.y - pose.y);
        dx.hypot(dy) <= map.camera.max_range
            && roc_core::angle::wrap(dy.atan2(dx) - axis).abs() < 0.5 * map.camera.hfov
    })
}
