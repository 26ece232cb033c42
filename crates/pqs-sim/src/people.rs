//! People walking through the scene: vertical cylinders that hide landmarks for a while.

use nalgebra::{Point2, Vector2};
use roc_core::camera::Occluder;

use crate::rng::SimRng;

/// Parameters of the walkers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeopleOptions {
    /// Mean number of people entering the scene per minute.
    pub per_minute: f64,
    /// Walking speed range, m/s.
    pub speed: (f64, f64),
    /// Body radius, m.
    pub radius: f64,
    /// Height, m.
    pub height: f64,
}

impl Default for PeopleOptions {
    fn default() -> Self {
        PeopleOptions {
            per_minute: 2.0,
            speed: (0.8, 1.4),
            radius: 0.22,
            height: 1.7,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Walker {
    position: Point2<f64>,
    velocity: Vector2<f64>,
}

/// The people in the scene now.
#[derive(Debug, Clone)]
pub struct People {
    options: PeopleOptions,
    center: Point2<f64>,
    /// Walkers enter on this circle about the landmarks and leave beyond it.
    reach: f64,
    walkers: Vec<Walker>,
}

impl People {
    /// Nobody yet; walkers cross a disc of radius `reach` about `center`.
    pub fn new(options: PeopleOptions, center: Point2<f64>, reach: f64) -> People {
        People {
            options,
            center,
            reach,
            walkers: Vec::new(),
        }
    }

    /// Moves everyone by `dt` seconds, lets new people in, drops those who left.
    pub fn step(&mut self, dt: f64, rng: &mut SimRng) {
        for w in &mut self.walkers {
            w.position += w.velocity * dt;
        }
        let (center, reach) = (self.center, self.reach);
        self.walkers
            .retain(|w| (w.position - center).norm() <= reach + 0.5);
        if rng.chance(self.options.per_minute / 60.0 * dt) {
            let a = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI);
            let start = center + reach * Vector2::new(a.cos(), a.sin());
            let through = center
                + Vector2::new(
                    rng.uniform(-0.5 * reach, 0.5 * reach),
                    rng.uniform(-0.5 * reach, 0.5 * reach),
                );
            let dir = (through - start).normalize();
            let speed = rng.uniform(self.options.speed.0, self.options.speed.1);
            self.walkers.push(Walker {
                position: start,
                velocity: dir * speed,
            });
        }
    }

    /// The walkers as occluders, leaving out any closer than `clearance` to `robot`.
    pub fn occluders(&self, robot: Point2<f64>, clearance: f64) -> Vec<Occluder> {
        self.walkers
            .iter()
            .filter(|w| (w.position - robot).norm() > clearance + self.options.radius)
            .map(|w| Occluder {
                center: w.position,
                radius: self.options.radius,
                height: self.options.height,
            })
            .collect()
    }
}
