//! factrs against tiny-solver on the factor graph `pqs map learn` solves (crates/pqs-learn/src/slam.rs):
//! SE(2) keyframe poses from odometry, landmark centres (R²) seen from them at depth, a prior on
//! the first pose, Cauchy losses on the sightings. The problem is synthetic and seeded: a robot
//! laps a 28 m × 18 m warehouse of 24 landmarks at 0.3 m/s with a keyframe every 0.3 m, odometry
//! 3 % long with noise, sightings within 6 m with σ = 0.05 + 0.01·depth² m, 2 % of them wrong
//! by 1–3 m. Both solvers start from dead reckoning and the median of each landmark's views, run
//! Levenberg–Marquardt with a sparse Cholesky, and are scored against the truth. Results of
//! 2026-12-17 (2-core Xeon VM, release): docs/solver-choice.md.
//!
//! Usage: `cargo run --release -- [MINUTES...]` (default 1 5 10); prints one row per solver and
//! log length: the median wall time of 5 solves, the 5 times, landmark and pose RMS errors.

use std::collections::HashMap;
use std::time::Instant;

use factrs::core::{
    BetweenResidual, Graph, LevenMarquardt, PriorResidual, SE2, Values, VectorVar2,
};
use factrs::linalg::{Const, ForwardProp, Numeric, VectorX};
use factrs::residuals::Residual2;
use factrs::robust::Cauchy;
use factrs::traits::Optimizer as _;
use factrs::{assign_symbols, fac};
use nalgebra as na;
use tiny_solver::Optimizer as _;

assign_symbols!(X: SE2; L: VectorVar2);

const ROBUST_SCALE: f64 = 2.0;
const MAX_ITERATIONS: usize = 100;

/// splitmix64 and Box–Muller: seeded noise without a dependency.
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn gauss(&mut self, sigma: f64) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        sigma * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

#[derive(Clone, Copy, Debug)]
struct Pose {
    x: f64,
    y: f64,
    yaw: f64,
}

impl Pose {
    fn apply(&self, [px, py]: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        [self.x + c * px - s * py, self.y + s * px + c * py]
    }
    fn local(&self, [wx, wy]: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        let (dx, dy) = (wx - self.x, wy - self.y);
        [c * dx + s * dy, -s * dx + c * dy]
    }
    fn between(&self, to: &Pose) -> Pose {
        let [x, y] = self.local([to.x, to.y]);
        Pose {
            x,
            y,
            yaw: wrap(to.yaw - self.yaw),
        }
    }
    fn compose(&self, d: &Pose) -> Pose {
        let [x, y] = self.apply([d.x, d.y]);
        Pose {
            x,
            y,
            yaw: wrap(self.yaw + d.yaw),
        }
    }
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// A sighting: keyframe `k` sees landmark `j` at `at` in its own frame.
struct Sighting {
    k: usize,
    j: usize,
    at: [f64; 2],
    sigma: f64,
}

struct Problem {
    truth: Vec<Pose>,
    landmarks: Vec<[f64; 2]>,
    /// Odometry between consecutive keyframes, with its σ (rotation, translation).
    odometry: Vec<(Pose, f64, f64)>,
    sightings: Vec<Sighting>,
    dead_reckoning: Vec<Pose>,
    landmark_start: Vec<[f64; 2]>,
}

fn problem(minutes: f64, seed: u64) -> Problem {
    let mut noise = Noise(seed);
    let landmarks: Vec<[f64; 2]> = (0..24)
        .map(|i| {
            [
                2.0 + 4.0 * (i % 6) as f64 + 1.5,
                2.0 + 4.5 * (i / 6) as f64 + 1.0,
            ]
        })
        .collect();
    // A 28 m × 18 m rectangle, lapped anticlockwise, one keyframe every 0.3 m.
    let keyframes = (minutes * 60.0 * 0.3 / 0.3).round() as usize;
    let corners: [[f64; 2]; 4] = [[0.5, 0.5], [28.5, 0.5], [28.5, 18.5], [0.5, 18.5]];
    let perimeter = 2.0 * (28.0 + 18.0);
    let truth: Vec<Pose> = (0..keyframes)
        .map(|k| {
            let s = (k as f64 * 0.3) % perimeter;
            let (mut left, mut i) = (s, 0);
            loop {
                let (a, b) = (corners[i], corners[(i + 1) % 4]);
                let len = (b[0] - a[0]).hypot(b[1] - a[1]);
                if left <= len {
                    let t = left / len;
                    return Pose {
                        x: a[0] + t * (b[0] - a[0]),
                        y: a[1] + t * (b[1] - a[1]),
                        yaw: (b[1] - a[1]).atan2(b[0] - a[0]),
                    };
                }
                left -= len;
                i = (i + 1) % 4;
            }
        })
        .collect();
    let mut odometry = Vec::new();
    let mut dead_reckoning = vec![truth[0]];
    for k in 1..keyframes {
        let d = truth[k - 1].between(&truth[k]);
        let dist = d.x.hypot(d.y);
        let measured = Pose {
            x: 1.03 * d.x + noise.gauss(0.02 * dist),
            y: 1.03 * d.y + noise.gauss(0.02 * dist),
            yaw: d.yaw + 0.01 * dist + noise.gauss(0.01 * dist.sqrt()),
        };
        let rot = 0.005 + 0.03 * dist.sqrt() + 0.02 * measured.yaw.abs();
        let trans = 0.005 + 0.05 * dist;
        odometry.push((measured, rot, trans));
        let last = *dead_reckoning.last().expect("first pose");
        dead_reckoning.push(last.compose(&measured));
    }
    let mut sightings = Vec::new();
    for (k, pose) in truth.iter().enumerate() {
        for (j, l) in landmarks.iter().enumerate() {
            let [lx, ly] = pose.local(*l);
            let depth = lx.hypot(ly);
            // The camera looks 60° to the left, into the lap, with a 57° field of view.
            if !(0.3..=6.0).contains(&depth) || wrap(ly.atan2(lx) - 1.05).abs() > 0.5 {
                continue;
            }
            let sigma = 0.05 + 0.01 * depth * depth;
            let mut at = [lx + noise.gauss(sigma), ly + noise.gauss(sigma)];
            if noise.uniform() < 0.02 {
                let (r, a) = (
                    1.0 + 2.0 * noise.uniform(),
                    std::f64::consts::TAU * noise.uniform(),
                );
                at = [at[0] + r * a.cos(), at[1] + r * a.sin()];
            }
            sightings.push(Sighting { k, j, at, sigma });
        }
    }
    // As the learner does, a landmark seen from fewer than 5 keyframes is left out.
    let seen: Vec<usize> = (0..landmarks.len())
        .filter(|&j| sightings.iter().filter(|s| s.j == j).count() >= 5)
        .collect();
    let landmarks: Vec<[f64; 2]> = seen.iter().map(|&j| landmarks[j]).collect();
    let sightings: Vec<Sighting> = sightings
        .into_iter()
        .filter_map(|s| {
            seen.iter()
                .position(|&j| j == s.j)
                .map(|j| Sighting { j, ..s })
        })
        .collect();
    let landmark_start = (0..landmarks.len())
        .map(|j| {
            let (mut xs, mut ys): (Vec<f64>, Vec<f64>) = sightings
                .iter()
                .filter(|s| s.j == j)
                .map(|s| {
                    let w = dead_reckoning[s.k].apply(s.at);
                    (w[0], w[1])
                })
                .unzip();
            [median(&mut xs), median(&mut ys)]
        })
        .collect();
    Problem {
        truth,
        landmarks,
        odometry,
        sightings,
        dead_reckoning,
        landmark_start,
    }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The solution: poses and landmark centres.
struct Solution {
    poses: Vec<Pose>,
    landmarks: Vec<[f64; 2]>,
}

// ---- factrs, as crates/pqs-learn/src/slam.rs builds its graph ----

#[derive(Clone, Debug)]
struct SeenFrom {
    x: f64,
    y: f64,
}

#[factrs::mark]
impl Residual2 for SeenFrom {
    type Differ = ForwardProp<<Self as Residual2>::DimIn>;
    type V1 = SE2;
    type V2 = VectorVar2;
    type DimIn = Const<5>;
    type DimOut = Const<2>;

    fn residual2<T: Numeric>(&self, pose: SE2<T>, landmark: VectorVar2<T>) -> VectorX<T> {
        let (s, c) = (pose.theta().sin(), pose.theta().cos());
        let (dx, dy) = (landmark.0[0] - pose.x(), landmark.0[1] - pose.y());
        VectorX::from_vec(vec![
            c * dx + s * dy - T::from(self.x),
            -s * dx + c * dy - T::from(self.y),
        ])
    }
}

fn solve_factrs(p: &Problem) -> Solution {
    let se2 = |q: &Pose| SE2::new(q.yaw, q.x, q.y);
    let mut values = Values::new();
    let mut graph = Graph::new();
    for (k, q) in p.dead_reckoning.iter().enumerate() {
        values.insert(X(k as u32), se2(q));
    }
    graph.add_factor(fac![
        PriorResidual::new(se2(&p.truth[0])),
        X(0),
        (1e-4, 1e-4) as std
    ]);
    for (k, (d, rot, trans)) in p.odometry.iter().enumerate() {
        graph.add_factor(fac![
            BetweenResidual::new(se2(d)),
            (X(k as u32), X(k as u32 + 1)),
            (*rot, *trans) as std
        ]);
    }
    for (j, l) in p.landmark_start.iter().enumerate() {
        values.insert(L(j as u32), VectorVar2::new(l[0], l[1]));
    }
    for s in &p.sightings {
        graph.add_factor(fac![
            SeenFrom {
                x: s.at[0],
                y: s.at[1]
            },
            (X(s.k as u32), L(s.j as u32)),
            s.sigma as std,
            Cauchy::new(ROBUST_SCALE)
        ]);
    }
    let mut params = factrs::optimizers::LevenParams::default();
    params.base.max_iterations = MAX_ITERATIONS;
    let mut optimizer = LevenMarquardt::new(params, graph);
    let solved = match optimizer.optimize(values) {
        Ok(v) => v,
        Err(factrs::optimizers::OptError::MaxIterations(v)) => v,
        Err(e) => panic!("factrs: {e:?}"),
    };
    Solution {
        poses: (0..p.truth.len())
            .map(|k| {
                let q = solved.get(X(k as u32)).expect("pose");
                Pose {
                    x: q.x(),
                    y: q.y(),
                    yaw: q.theta(),
                }
            })
            .collect(),
        landmarks: (0..p.landmarks.len())
            .map(|j| {
                let l = solved.get(L(j as u32)).expect("landmark");
                [l.0[0], l.0[1]]
            })
            .collect(),
    }
}

// ---- tiny-solver: the same graph; it has no noise models, so each factor whitens itself ----

/// Pose parameters are `[yaw, x, y]`, as tiny-solver's own `BetweenFactorSE2` takes them.
struct PriorSE2 {
    at: [f64; 3],
    sigma: f64,
}

impl<T: na::RealField> tiny_solver::factors::Factor<T> for PriorSE2 {
    fn residual_func(&self, params: &[na::DVector<T>]) -> na::DVector<T> {
        let w = T::from_f64(1.0 / self.sigma).expect("f64");
        na::DVector::from_fn(3, |i, _| {
            (params[0][i].clone() - T::from_f64(self.at[i]).expect("f64")) * w.clone()
        })
    }
}

struct BetweenSE2 {
    d: Pose,
    rot: f64,
    trans: f64,
}

impl<T: na::RealField> tiny_solver::factors::Factor<T> for BetweenSE2 {
    fn residual_func(&self, params: &[na::DVector<T>]) -> na::DVector<T> {
        let f = |v: f64| T::from_f64(v).expect("f64");
        let iso = |p: &na::DVector<T>| {
            na::Isometry2::new(na::Vector2::new(p[1].clone(), p[2].clone()), p[0].clone())
        };
        let measured =
            na::Isometry2::new(na::Vector2::new(f(self.d.x), f(self.d.y)), f(self.d.yaw));
        let error = iso(&params[1]).inverse() * iso(&params[0]) * measured;
        na::dvector![
            error.translation.x.clone() * f(1.0 / self.trans),
            error.translation.y.clone() * f(1.0 / self.trans),
            error.rotation.angle() * f(1.0 / self.rot)
        ]
    }
}

struct SeenFromTiny {
    at: [f64; 2],
    sigma: f64,
}

impl<T: na::RealField> tiny_solver::factors::Factor<T> for SeenFromTiny {
    fn residual_func(&self, params: &[na::DVector<T>]) -> na::DVector<T> {
        let f = |v: f64| T::from_f64(v).expect("f64");
        let (pose, l) = (&params[0], &params[1]);
        let (s, c) = (pose[0].clone().sin(), pose[0].clone().cos());
        let dx = l[0].clone() - pose[1].clone();
        let dy = l[1].clone() - pose[2].clone();
        let w = f(1.0 / self.sigma);
        na::dvector![
            (c.clone() * dx.clone() + s.clone() * dy.clone() - f(self.at[0])) * w.clone(),
            (-s * dx + c * dy - f(self.at[1])) * w
        ]
    }
}

fn solve_tiny(p: &Problem) -> Solution {
    let mut problem = tiny_solver::Problem::new();
    let mut initial: HashMap<String, na::DVector<f64>> = HashMap::new();
    for (k, q) in p.dead_reckoning.iter().enumerate() {
        initial.insert(format!("x{k}"), na::dvector![q.yaw, q.x, q.y]);
    }
    let t0 = p.truth[0];
    problem.add_residual_block(
        3,
        &["x0"],
        Box::new(PriorSE2 {
            at: [t0.yaw, t0.x, t0.y],
            sigma: 1e-4,
        }),
        None,
    );
    for (k, (d, rot, trans)) in p.odometry.iter().enumerate() {
        let (a, b) = (format!("x{k}"), format!("x{}", k + 1));
        problem.add_residual_block(
            3,
            &[a.as_str(), b.as_str()],
            Box::new(BetweenSE2 {
                d: *d,
                rot: *rot,
                trans: *trans,
            }),
            None,
        );
    }
    for (j, l) in p.landmark_start.iter().enumerate() {
        initial.insert(format!("l{j}"), na::dvector![l[0], l[1]]);
    }
    for s in &p.sightings {
        let (x, l) = (format!("x{}", s.k), format!("l{}", s.j));
        problem.add_residual_block(
            2,
            &[x.as_str(), l.as_str()],
            Box::new(SeenFromTiny {
                at: s.at,
                sigma: s.sigma,
            }),
            Some(Box::new(tiny_solver::loss_functions::CauchyLoss::new(
                ROBUST_SCALE,
            ))),
        );
    }
    let options = tiny_solver::OptimizerOptions {
        max_iteration: MAX_ITERATIONS,
        ..Default::default()
    };
    let optimizer = tiny_solver::LevenbergMarquardtOptimizer::default();
    let solved = optimizer
        .optimize(&problem, &initial, Some(options))
        .expect("tiny-solver");
    Solution {
        poses: (0..p.truth.len())
            .map(|k| {
                let v = &solved[&format!("x{k}")];
                Pose {
                    x: v[1],
                    y: v[2],
                    yaw: v[0],
                }
            })
            .collect(),
        landmarks: (0..p.landmarks.len())
            .map(|j| {
                let v = &solved[&format!("l{j}")];
                [v[0], v[1]]
            })
            .collect(),
    }
}

fn rms(errors: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = errors.fold((0.0, 0usize), |(s, n), e| (s + e * e, n + 1));
    (sum / n.max(1) as f64).sqrt()
}

fn score(p: &Problem, s: &Solution) -> (f64, f64) {
    let landmark = rms(p
        .landmarks
        .iter()
        .zip(&s.landmarks)
        .map(|(t, e)| (t[0] - e[0]).hypot(t[1] - e[1])));
    let pose = rms(p
        .truth
        .iter()
        .zip(&s.poses)
        .map(|(t, e)| (t.x - e.x).hypot(t.y - e.y)));
    (landmark, pose)
}

fn main() {
    let minutes: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("minutes"))
        .collect();
    let minutes = if minutes.is_empty() {
        vec![1.0, 5.0, 10.0]
    } else {
        minutes
    };
    println!(
        "| log | keyframes | sightings | solver | median solve (s) | runs (s) | landmark RMS (m) | pose RMS (m) |"
    );
    println!("|---|---:|---:|---|---:|---|---:|---:|");
    for m in minutes {
        let p = problem(m, 16);
        let (start_l, start_p) = score(
            &p,
            &Solution {
                poses: p.dead_reckoning.clone(),
                landmarks: p.landmark_start.clone(),
            },
        );
        println!(
            "| {m} min | {} | {} ({} landmarks) | start (dead reckoning) | | | {start_l:.3} | {start_p:.3} |",
            p.truth.len(),
            p.sightings.len(),
            p.landmarks.len()
        );
        type Solver = fn(&Problem) -> Solution;
        for (name, solve) in [
            ("factrs 0.3", solve_factrs as Solver),
            ("tiny-solver 0.18", solve_tiny as Solver),
        ] {
            let mut times = Vec::new();
            let mut last = None;
            for _ in 0..5 {
                let started = Instant::now();
                let s = solve(&p);
                times.push(started.elapsed().as_secs_f64());
                last = Some(s);
            }
            let runs: Vec<String> = times.iter().map(|t| format!("{t:.3}")).collect();
            let (l, q) = score(&p, &last.expect("five runs"));
            println!(
                "| {m} min | {} | {} | {name} | {:.3} | {} | {l:.3} | {q:.3} |",
                p.truth.len(),
                p.sightings.len(),
                median(&mut times.clone()),
                runs.join(" ")
            );
        }
    }
}
