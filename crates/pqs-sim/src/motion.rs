//! How the simulated robot moves: loops around the landmarks with left turns only, veering
//! off course at random (the paper's §7), or a trajectory read from a file.

use nalgebra::{Isometry2, Point2, Vector2};
use roc_core::Map;

use crate::rng::SimRng;

/// A pose on the floor: position (m) and heading (rad, counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose2 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub yaw: f64,
}

impl Pose2 {
    /// `world_from_robot`.
    pub fn isometry(&self) -> Isometry2<f64> {
        Isometry2::new(Vector2::new(self.x, self.y), self.yaw)
    }

    /// The position.
    pub fn point(&self) -> Point2<f64> {
        Point2::new(self.x, self.y)
    }
}

/// Parameters of the loop driver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveOptions {
    /// Forward speed, m/s.
    pub speed: f64,
    /// Loop radius about the landmarks' centre is drawn per loop in this range, m. The
    /// default keeps the paper's route ("veered off-course at random – whilst keeping the
    /// same route", §7): loops of 2.5–3.0 m came within 0.2 m of the red box, where the
    /// driver stopped, turned on the spot and circled with the camera facing out (up to 9 s
    /// without a landmark), and a radius drawn anew per loop over half a metre moved a
    /// seed's share of one-landmark frames by ten points. At 2.75–2.85 m the share of frames
    /// with 0/1/2/3+ landmarks is within 5 points of the paper's 3/41/45/11 % on each of
    /// seeds 1–20 and 2016 (it was on 5 of seeds 1–10).
    pub radius: (f64, f64),
    /// Standard deviation of the random course offset, rad.
    pub veer_sigma: f64,
    /// Correlation time of the course offset, s.
    pub veer_time: f64,
    /// Fastest left turn, rad/s.
    pub max_turn_rate: f64,
}

impl Default for DriveOptions {
    fn default() -> Self {
        DriveOptions {
            speed: 0.3,
            radius: (2.75, 2.85),
            veer_sigma: 0.12,
            veer_time: 1.5,
            max_turn_rate: 0.6,
        }
    }
}

impl DriveOptions {
    /// The random course offset `veer` (rad) after `dt` more seconds: an Ornstein–Uhlenbeck
    /// process of σ `veer_sigma` and correlation time `veer_time`.
    pub fn veer_step(&self, veer: f64, dt: f64, rng: &mut SimRng) -> f64 {
        let a = (-dt / self.veer_time).exp();
        a * veer + self.veer_sigma * (1.0 - a * a).sqrt() * rng.normal()
    }
}

/// The loop driver's state.
#[derive(Debug, Clone)]
pub struct LoopDriver {
    options: DriveOptions,
    center: Point2<f64>,
    pose: Pose2,
    target_radius: f64,
    veer: f64,
    /// Polar angle about the centre when the current loop began (a new radius each turn).
    loop_start: f64,
    swept: f64,
    last_angle: f64,
}

impl LoopDriver {
    /// A driver starting at a random point of a loop about `map`'s landmarks where the robot
    /// fits (clear of footprints and walls; redrawn up to [`START_TRIES`] times, the point
    /// deepest in free space of those drawn if none fits).
    pub fn new(map: &Map, options: DriveOptions, rng: &mut SimRng) -> LoopDriver {
        let center = landmarks_center(map);
        let target_radius = rng.uniform(options.radius.0, options.radius.1);
        let at = |angle: f64| Pose2 {
            x: center.x + target_radius * angle.cos(),
            y: center.y + target_radius * angle.sin(),
            yaw: angle + std::f64::consts::FRAC_PI_2,
        };
        // Regression: on `room_6` the loop passes through the sofa and a cabinet, and a start
        // inside one turned on the spot for the whole run (every way ahead blocked).
        let mut best = (f64::NEG_INFINITY, 0.0);
        for _ in 0..START_TRIES {
            let angle = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI);
            let room = clearance(map, at(angle).point());
            if room > best.0 {
                best = (room, angle);
            }
            if room > map.robot_radius + CLEAR_MARGIN {
                break;
            }
        }
        let angle = best.1;
        let pose = at(angle);
        LoopDriver {
            options,
            center,
            pose,
            target_radius,
            veer: 0.0,
            loop_start: angle,
            swept: 0.0,
            last_angle: angle,
        }
    }

    /// The centre the loops go round.
    pub fn center(&self) -> Point2<f64> {
        self.center
    }

    /// The current pose.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// Advances by `dt` seconds, keeping clear of footprints and inside the bounds.
    pub fn step(&mut self, map: &Map, dt: f64, rng: &mut SimRng) -> Pose2 {
        let o = self.options;
        self.veer = o.veer_step(self.veer, dt, rng);
        let d = self.pose.point() - self.center;
        let r = d.norm().max(1e-9);
        let angle = d.y.atan2(d.x);
        self.swept += roc_core::angle::wrap(angle - self.last_angle);
        self.last_angle = angle;
        if self.swept > std::f64::consts::TAU {
            self.swept = 0.0;
            self.loop_start = angle;
            self.target_radius = rng.uniform(o.radius.0, o.radius.1);
        }
        let tangent = angle + std::f64::consts::FRAC_PI_2;
        let correction = (0.8 * (r - self.target_radius)).clamp(-0.8, 0.8);
        let desired = tangent + correction + self.veer;
        let error = roc_core::angle::wrap(desired - self.pose.yaw);
        // Left turns only, as the paper's robot drove its loops; but a robot pushed well inside
        // its loop (round a landmark in the way) may turn right to regain it: turning left it
        // circled a small patch there for the rest of the run.
        let min_turn = if r < self.target_radius - REGAIN_MARGIN {
            -o.max_turn_rate
        } else {
            0.0
        };
        let mut turn = (1.5 * error).clamp(min_turn, o.max_turn_rate);
        let mut speed = o.speed;
        if !self.clear_ahead(map, 0.4) {
            // Blocked: turn left on the spot until the way is clear.
            turn = o.max_turn_rate;
            speed = 0.0;
        }
        self.pose.yaw = roc_core::angle::wrap(self.pose.yaw + turn * dt);
        self.pose.x += speed * dt * self.pose.yaw.cos();
        self.pose.y += speed * dt * self.pose.yaw.sin();
        self.pose
    }

    fn clear_ahead(&self, map: &Map, lookahead: f64) -> bool {
        let margin = map.robot_radius + CLEAR_MARGIN;
        (1..=4).all(|k| {
            let s = lookahead * k as f64 / 4.0;
            let p = Point2::new(
                self.pose.x + s * self.pose.yaw.cos(),
                self.pose.y + s * self.pose.yaw.sin(),
            );
            clearance(map, p) > margin
        })
    }
}

/// True when a loop of `radius` m about `map`'s landmarks passes somewhere the robot fits
/// (checked every degree).
pub fn loops_fit(map: &Map, radius: f64) -> bool {
    let center = landmarks_center(map);
    (0..360).any(|k| {
        let a = (k as f64).to_radians();
        let p = center + radius * Vector2::new(a.cos(), a.sin());
        clearance(map, p) > map.robot_radius + CLEAR_MARGIN
    })
}

/// How far inside its loop the loop driver may be before it turns right to regain it, m.
const REGAIN_MARGIN: f64 = 0.5;

/// Draws of the loop driver's start before it settles for the clearest point drawn.
pub const START_TRIES: usize = 64;

/// What the loop driver keeps between the robot's disc and a footprint or wall, m.
const CLEAR_MARGIN: f64 = 0.05;

/// Distance from `p` to the nearest footprint or wall (the bounds), m: 0 inside a footprint,
/// negative outside the bounds, −∞ for a point that is not finite.
fn clearance(map: &Map, p: Point2<f64>) -> f64 {
    if !(p.x.is_finite() && p.y.is_finite()) {
        return f64::NEG_INFINITY;
    }
    let b = map.bounds;
    let walls = (p.x - b.min.x)
        .min(b.max.x - p.x)
        .min(p.y - b.min.y)
        .min(b.max.y - p.y);
    map.landmarks()
        .iter()
        .map(|l| distance_to_footprint(&l.footprint, p))
        .fold(walls, f64::min)
}

/// A trajectory given as timed poses, interpolated linearly.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// (time s, pose), times strictly increasing.
    pub points: Vec<(f64, Pose2)>,
}

/// A trajectory file that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("trajectory line {line}: {message}")]
pub struct TrajectoryError {
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl Trajectory {
    /// Parses CSV lines `t,x,y,yaw_deg` (seconds, metres, degrees); `#` comments and a header
    /// line starting with a letter are skipped.
    pub fn parse(text: &str) -> Result<Trajectory, TrajectoryError> {
        let mut points: Vec<(f64, Pose2)> = Vec::new();
        for (k, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() || line.starts_with(|c: char| c.is_ascii_alphabetic()) {
                continue;
            }
            let err = |message: String| TrajectoryError {
                line: k + 1,
                message,
            };
            let values: Vec<f64> = line
                .split(',')
                .map(|v| v.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| err(format!("{e} in {line:?}")))?;
            let [t, x, y, yaw_deg] = values[..] else {
                return Err(err(format!(
                    "expected 4 values t,x,y,yaw_deg, found {}",
                    values.len()
                )));
            };
            if !values.iter().all(|v| v.is_finite()) {
                return Err(err("values must be finite".into()));
            }
            if points.last().is_some_and(|(last, _)| t <= *last) {
                return Err(err(format!("time {t} does not increase")));
            }
            points.push((
                t,
                Pose2 {
                    x,
                    y,
                    yaw: yaw_deg.to_radians(),
                },
            ));
        }
        if points.len() < 2 {
            return Err(TrajectoryError {
                line: text.lines().count(),
                message: "a trajectory needs at least 2 poses".into(),
            });
        }
        Ok(Trajectory { points })
    }

    /// Length in time, s.
    pub fn duration(&self) -> f64 {
        match (self.points.first(), self.points.last()) {
            (Some(a), Some(b)) => b.0 - a.0,
            _ => 0.0,
        }
    }

    /// The pose `t` seconds after the first one (clamped to the ends).
    pub fn at(&self, t: f64) -> Pose2 {
        let t0 = self.points[0].0;
        let t = t0 + t;
        let k = self.points.partition_point(|(ti, _)| *ti <= t);
        if k == 0 {
            return self.points[0].1;
        }
        if k >= self.points.len() {
            return self.points[self.points.len() - 1].1;
        }
        let (ta, a) = self.points[k - 1];
        let (tb, b) = self.points[k];
        let s = (t - ta) / (tb - ta);
        Pose2 {
            x: a.x + s * (b.x - a.x),
            y: a.y + s * (b.y - a.y),
            yaw: a.yaw + s * roc_core::angle::wrap(b.yaw - a.yaw),
        }
    }
}

/// Distance from `p` to a footprint, m (0 inside).
pub fn distance_to_footprint(footprint: &roc_core::Footprint, p: Point2<f64>) -> f64 {
    if footprint.contains(p) {
        return 0.0;
    }
    footprint
        .edges()
        .map(|(a, b)| {
            let ab = b - a;
            let t = ((p - a).dot(&ab) / ab.norm_squared().max(1e-300)).clamp(0.0, 1.0);
            (a + t * ab - p).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The mean of the landmarks' centroids, m.
pub fn landmarks_center(map: &Map) -> Point2<f64> {
    let n = map.landmarks().len().max(1) as f64;
    let sum = map
        .landmarks()
        .iter()
        .fold(Vector2::zeros(), |s, l| s + l.footprint.centroid().coords);
    Point2::from(sum / n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loops_on_room_6_start_clear_of_the_sofa_and_move() {
        let map = Map::from_toml(include_str!("../../../maps/room_6.toml")).expect("room_6");
        let options = DriveOptions::default();
        for seed in 0..200 {
            let mut rng = SimRng::new(seed);
            let mut driver = LoopDriver::new(&map, options, &mut rng);
            let start = driver.pose().point();
            assert!(
                clearance(&map, start) > map.robot_radius + CLEAR_MARGIN,
                "seed {seed}: start {start:?}"
            );
            for _ in 0..300 {
                driver.step(&map, 1.0 / 30.0, &mut rng);
            }
            let moved = (driver.pose().point() - start).norm();
            assert!(moved > 1.0, "seed {seed}: moved {moved} m in 10 s");
        }
    }

    #[test]
    fn loops_pushed_inside_by_a_landmark_regain_their_course() {
        // Regression: turning only left, a robot pushed inside its loop on this map circled a
        // small patch for the whole run. Over 20 seeds the median sweep about the centre in a
        // minute was 37° (9–286°); regaining the loop, it is about 190° (59–291°).
        let map = roc_core::synthetic::random_map_at_density(5, 6.5, 7);
        let center = landmarks_center(&map);
        let angle = |p: Point2<f64>| (p.y - center.y).atan2(p.x - center.x);
        let mut sweeps: Vec<f64> = (0..20)
            .map(|seed| {
                let mut rng = SimRng::new(seed);
                let mut driver = LoopDriver::new(&map, DriveOptions::default(), &mut rng);
                let (mut last, mut swept) = (angle(driver.pose().point()), 0.0);
                for _ in 0..1800 {
                    let a = angle(driver.step(&map, 1.0 / 30.0, &mut rng).point());
                    swept += roc_core::angle::wrap(a - last);
                    last = a;
                }
                swept.to_degrees()
            })
            .collect();
        sweeps.sort_by(f64::total_cmp);
        assert!(sweeps[10] > 120.0, "sweeps in a minute (°): {sweeps:.0?}");
    }
}
