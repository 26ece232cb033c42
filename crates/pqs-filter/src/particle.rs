//! A metric tracker on the qualitative map: particles (position and heading) moved by odometry
//! and weighted by how well each frame's relations fit the signature of the region a particle
//! is in (with observable relations: the sampled signature of its own cell), by which
//! landmarks its camera should detect (in range, in view, not hidden behind a nearer
//! footprint), and by where each detected landmark is: its bearing in the image and its depth
//! ([`MetricCues`]). Its answer is still a region: by default the one of least expected
//! graded loss ([`RegionAnswer`]).
//!
//! Why: regions that differ only in a relation between landmarks the camera rarely has in
//! view together look the same frame after frame; a region-level Markov chain cannot tell how
//! far the robot has gone since it entered one, a particle can. Costs O(particles) a frame.

use nalgebra::Point2;
use roc_core::synthetic::SplitMix64;
use roc_core::{PairRelation, QualitativeMap};

use crate::learned::LearnedModels;
use crate::models::ConfusionModel;
#[cfg(doc)]
use crate::observation::LandmarkView;
use crate::observation::Observation;
use crate::visibility::VisibilityGrid;

/// Parameters of the particle tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleOptions {
    /// Number of particles.
    pub count: usize,
    /// Seed of the tracker's own random numbers (replays are reproducible).
    pub seed: u64,
    /// Relative σ of the odometry distance.
    pub distance_noise: f64,
    /// σ of the heading change per frame, rad, plus `turn_noise_relative` of the turn.
    pub turn_noise: f64,
    /// Relative σ of the odometry turn.
    pub turn_noise_relative: f64,
    /// σ of a sideways slip per frame, m.
    pub position_noise: f64,
    /// Share of particles redrawn uniformly after every update (kidnapped robot).
    pub recovery: f64,
    /// P(detected | landmark in the field of view).
    pub p_seen_in_view: f64,
    /// P(detected | landmark out of the field of view).
    pub p_seen_out_of_view: f64,
    /// Distance travelled per frame without odometry, m.
    pub nominal_step: f64,
    /// Exponent on each frame's likelihood: frames at 30 Hz are far from independent, and
    /// counting each in full makes the particles collapse on a wrong hypothesis.
    pub evidence_weight: f64,
    /// Which cues of each detection weigh the particles besides the relations.
    pub cues: MetricCues,
    /// σ of a landmark's bearing when the detector gives its centre, rad, plus the angle its
    /// radius subtends (an estimated centre sits on what is seen of it); from the middle of
    /// the box it is this plus half the box's angular width (an occluded box is off-centre).
    pub bearing_sigma: f64,
    /// σ of a landmark's distance: this (m) plus `range_sigma_relative` of the distance plus
    /// the landmark's radius.
    pub range_sigma: f64,
    /// Relative part of the distance σ (depth noise grows with distance).
    pub range_sigma_relative: f64,
    /// Exponent on the bearing and depth terms in place of `evidence_weight`: a detection's
    /// bearing and depth noise is far less correlated from frame to frame than which
    /// relations hold.
    pub cue_weight: f64,
    /// How the weight of the particles becomes one region.
    pub answer: RegionAnswer,
}

/// How the tracker turns the weight its particles put on each mapped region into one answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RegionAnswer {
    /// The region holding the most weight: the Bayes answer when only the exact region
    /// counts.
    MostProbable,
    /// The region of least expected graded loss (0 for the true region, 1 for a neighbour of
    /// it, 2 beyond): the most `2·P(r) + Σ P(s)` over r's neighbours s. When the particles
    /// split over two places that look alike, the region holding the most weight is whichever
    /// place the map happens to cut into fewer regions; this answer takes a region bordering
    /// both when there is one. Where the weight is spread over a region and its neighbours it
    /// may answer a neighbour bordering more of it: a little exact accuracy for fewer answers
    /// beyond a neighbour.
    #[default]
    Graded,
}

/// The cues of a detection the particle tracker checks against a particle's pose, beyond the
/// pair relations and which landmarks are in view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MetricCues {
    /// Relations and in-view flags only (the qualitative evidence).
    Relations,
    /// Also where in the image each landmark appears (its bearing): no depth needed.
    Bearings,
    /// Also each landmark's distance when the detector gives depth.
    #[default]
    RangeBearing,
}

impl Default for ParticleOptions {
    fn default() -> Self {
        ParticleOptions {
            count: 2000,
            seed: 0x5eed,
            distance_noise: 0.08,
            turn_noise: 0.004,
            turn_noise_relative: 0.08,
            position_noise: 0.003,
            recovery: 0.003,
            p_seen_in_view: 0.85,
            p_seen_out_of_view: 0.03,
            nominal_step: 0.01,
            evidence_weight: 0.03,
            cues: MetricCues::default(),
            bearing_sigma: 0.035,
            range_sigma: 0.1,
            range_sigma_relative: 0.05,
            cue_weight: 0.3,
            answer: RegionAnswer::default(),
        }
    }
}

/// P(a pair is observed | the map says it is not co-observable there): range and field of
/// view are sampled on a grid and the robot's pose is uncertain, so not zero.
const UNEXPECTED_PAIR: f64 = 0.3;

/// A bearing or distance more than this many σ off costs no more than at this many σ: a
/// wrong detection must not wipe out the particles at the true pose.
const CUE_CUTOFF_SIGMAS: f64 = 3.0;

/// How close to `camera.max_range` a landmark's distance may be and say nothing about
/// whether it is detected, m.
const RANGE_MARGIN: f64 = 0.3;

/// Beyond a landmark's half-width, how close to the image border its centre may be and still
/// count as "maybe in view", rad (2°).
const EDGE_MARGIN: f64 = 0.035;

/// `(cos(half_fov − w), cos(half_fov + w))` for a border band of `w` rad (at most about
/// 1.04), from the half field of view's sine and cosine and `w`'s Taylor terms: no `sin`,
/// `cos` per particle. Both fall as `w` grows over that span.
#[inline(always)]
fn border_cosines(w: f64, sin_h: f64, cos_h: f64) -> (f64, f64) {
    let w2 = w * w;
    let (sw, cw) = (
        w - w2 * w * (1.0 / 6.0),
        1.0 - 0.5 * w2 + w2 * w2 * (1.0 / 24.0),
    );
    (cos_h * cw + sin_h * sw, cos_h * cw - sin_h * sw)
}

/// What the tracker reads of a grid cell of the map ([`ParticleFilter`]'s `cells`).
#[derive(Debug, Clone, Copy)]
struct Cell {
    region: u32,
    signature: u32,
    home: u32,
}

#[derive(Debug, Clone, Copy)]
struct Particle {
    x: f64,
    y: f64,
    /// Heading as a unit vector (cos, sin): turning it by a small angle needs no trigonometry.
    hc: f64,
    hs: f64,
    weight: f64,
}

impl Particle {
    fn set_heading(&mut self, heading: f64) {
        (self.hs, self.hc) = heading.sin_cos();
    }

    fn heading(&self) -> f64 {
        self.hs.atan2(self.hc)
    }
}

/// (sin t, cos t) for a small turn `t` by Taylor series (exact to 1e-9 for |t| < 0.05 rad, a
/// frame's turn), falling back to the library for larger ones.
#[inline]
fn small_sin_cos(t: f64) -> (f64, f64) {
    if t.abs() < 0.05 {
        let t2 = t * t;
        (
            t * (1.0 - t2 / 6.0 * (1.0 - t2 / 20.0)),
            1.0 - 0.5 * t2 * (1.0 - t2 / 12.0),
        )
    } else {
        t.sin_cos()
    }
}

/// The particle tracker.
#[derive(Debug, Clone)]
pub struct ParticleFilter {
    options: ParticleOptions,
    rng: SplitMix64,
    /// Standard normal draws made once: motion noise indexes them with 12 random bits
    /// (a sin, cos, log and sqrt per draw would cost more than the rest of a particle's step).
    normals: Vec<f64>,
    grid: roc_core::raster::Grid,
    /// Per grid cell: its region index (`u32::MAX` inside a footprint); with observable
    /// relations, its sampled signature id (else `u32::MAX`); and the nearest mapped region
    /// (by grid steps), what a particle there votes for. Side by side, because a particle's
    /// weight and vote need all three and a map's grid is far larger than the cache.
    cells: Vec<Cell>,
    /// ln P(detected or not | in view or not), indexed `2·in_view + seen`.
    ln_seen: [f64; 4],
    mapped: usize,
    signatures: Vec<Vec<PairRelation>>,
    landmarks: Vec<Point2<f64>>,
    /// Per landmark, the radius of its footprint about its centroid, m.
    radii: Vec<f64>,
    /// Half the horizontal field of view, rad; the camera's yaw on the robot, rad.
    half_fov: f64,
    half_fov_sin: f64,
    half_fov_cos: f64,
    /// Whether a landmark behind the camera's plane is out of view whatever its width: the
    /// widest border band still ends short of 90° (true for fields of view up to about 60°).
    behind_is_out_of_view: bool,
    camera_yaw: f64,
    /// The sensor's range (`camera.max_range`), m.
    max_range: f64,
    camera_sin: f64,
    camera_cos: f64,
    bounds: (Point2<f64>, Point2<f64>),
    confusion: ConfusionModel,
    particles: Vec<Particle>,
    /// Per region, this frame's log-likelihood (NaN until needed).
    region_ll: Vec<f64>,
    /// Observable relations: per signature id (`cells`), its co-observable pairs and
    /// relations. Particles are weighed by the relations at their own cell, not their
    /// region's: a region holds many cells' worth of distinctions.
    signature_pairs: Vec<Vec<(usize, PairRelation)>>,
    /// This frame's log-likelihood per signature id (NaN until needed), and the ids computed
    /// this frame (so clearing costs what the frame touched, not every signature).
    signature_ll: Vec<f64>,
    signature_ll_set: Vec<u32>,
    /// This frame's observed pairs, ascending: most of a large map's pairs are not observed,
    /// and every signature's evidence would otherwise scan them all.
    observed_pairs: Vec<u32>,
    mass: Vec<f64>,
    /// Per mapped region, its mapped neighbours (what [`RegionAnswer::Graded`] adds up).
    neighbours: Vec<Vec<usize>>,
    best: usize,
    /// This frame's metric cues, prepared once for every particle.
    cues: Vec<PreparedView>,
    /// Which landmarks are in range and not hidden behind others, per coarse cell.
    visibility: VisibilityGrid,
    /// This frame's ln P(detections) if every one of the first 64 landmarks were out of view.
    absent_ll: f64,
    /// The floor of one cue's term this frame (scaled as the cues are).
    cue_cap: f64,
    /// Reset and not yet seeded from a detection.
    fresh: bool,
}

/// One [`LandmarkView`] ready for many particles.
#[derive(Debug, Clone, Copy)]
struct PreparedView {
    landmark: usize,
    /// cos and sin of the bearing.
    cos_b: f64,
    sin_b: f64,
    /// 1/σ² of the bearing, rad⁻².
    bearing_precision: f64,
    /// Observed distance and 1/(2σ²), or `None`.
    distance: Option<(f64, f64)>,
}

impl ParticleFilter {
    /// A tracker over `qmap`, particles spread uniformly over free space with any heading;
    /// `models` (optional) give the relation confusion.
    pub fn new(
        qmap: &QualitativeMap,
        options: ParticleOptions,
        confusion: ConfusionModel,
        models: Option<&LearnedModels>,
    ) -> ParticleFilter {
        let map = qmap.map();
        let signatures = qmap.cell_signatures().unwrap_or(&[]);
        let home = qmap.nearest_mapped_cells();
        let cells: Vec<Cell> = qmap
            .cell_regions()
            .enumerate()
            .map(|(k, c)| Cell {
                region: c.map_or(u32::MAX, |r| r as u32),
                signature: signatures.get(k).copied().unwrap_or(u32::MAX),
                home: home.get(k).copied().unwrap_or(u32::MAX),
            })
            .collect();
        let mut f = ParticleFilter {
            options,
            rng: SplitMix64::new(options.seed),
            normals: normal_table(options.seed),
            grid: *qmap.grid(),
            cells,
            ln_seen: [
                (1.0 - options.p_seen_out_of_view).ln(),
                options.p_seen_out_of_view.ln(),
                (1.0 - options.p_seen_in_view).ln(),
                options.p_seen_in_view.ln(),
            ],
            mapped: qmap.mapped_regions().len(),
            signatures: qmap.regions().iter().map(|r| r.signature.clone()).collect(),
            landmarks: map
                .landmarks()
                .iter()
                .map(|l| l.footprint.centroid())
                .collect(),
            radii: map
                .landmarks()
                .iter()
                .map(|l| {
                    let c = l.footprint.centroid();
                    l.footprint
                        .vertices()
                        .iter()
                        .map(|v| (v - c).norm())
                        .fold(0.0, f64::max)
                })
                .collect(),
            half_fov: 0.5 * map.camera.hfov,
            half_fov_sin: (0.5 * map.camera.hfov).sin(),
            half_fov_cos: (0.5 * map.camera.hfov).cos(),
            // The band is widest, and its outer cosine least, at w = 1 + EDGE_MARGIN.
            behind_is_out_of_view: border_cosines(
                1.0 + EDGE_MARGIN,
                (0.5 * map.camera.hfov).sin(),
                (0.5 * map.camera.hfov).cos(),
            )
            .1 > 1e-9,
            camera_yaw: map.camera.yaw,
            max_range: map.camera.max_range,
            camera_sin: map.camera.yaw.sin(),
            camera_cos: map.camera.yaw.cos(),
            bounds: (map.bounds.min, map.bounds.max),
            confusion: models.map_or(confusion, |m| m.confusion.clone()),
            particles: Vec::with_capacity(options.count.max(1)),
            region_ll: vec![f64::NAN; qmap.regions().len()],
            signature_pairs: (0..qmap.signature_count() as u32)
                .map(|id| qmap.signature_pairs(id).collect())
                .collect(),
            signature_ll: vec![f64::NAN; qmap.signature_count()],
            signature_ll_set: Vec::new(),
            observed_pairs: Vec::new(),
            mass: vec![0.0; qmap.mapped_regions().len()],
            neighbours: crate::RegionGraph::from_map(qmap).adjacency(),
            best: 0,
            cues: Vec::new(),
            visibility: VisibilityGrid::new(map, RANGE_MARGIN),
            absent_ll: 0.0,
            cue_cap: 0.0,
            fresh: true,
        };
        f.reset();
        f
    }

    /// Spreads the particles uniformly again.
    pub fn reset(&mut self) {
        let n = self.options.count.max(1);
        self.particles.clear();
        for _ in 0..n {
            let p = self.random_particle(1.0 / n as f64);
            self.particles.push(p);
        }
        self.fresh = true;
        self.tally();
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.rng.uniform(lo, hi)
    }

    fn normal(&mut self) -> f64 {
        self.normals[(self.rng.next_u64() >> (64 - NORMAL_TABLE_BITS)) as usize]
    }

    fn random_particle(&mut self, weight: f64) -> Particle {
        let (lo, hi) = self.bounds;
        // Free space: redraw (a bounded number of times) when inside a footprint.
        let mut p = Particle {
            x: 0.0,
            y: 0.0,
            hc: 1.0,
            hs: 0.0,
            weight,
        };
        for _ in 0..32 {
            p.x = self.uniform(lo.x, hi.x);
            p.y = self.uniform(lo.y, hi.y);
            if self.region_at(p.x, p.y).is_some() {
                break;
            }
        }
        let heading = self.uniform(-std::f64::consts::PI, std::f64::consts::PI);
        p.set_heading(heading);
        p
    }

    fn region_at(&self, x: f64, y: f64) -> Option<usize> {
        let (i, j) = self.grid.cell_of(Point2::new(x, y))?;
        let label = self.cells.get(self.grid.index(i, j))?.region;
        (label != u32::MAX).then_some(label as usize)
    }

    /// Moves every particle by the odometry since the last frame: `distance` (m) along its
    /// heading and `turn` (rad); `None` means no odometry (a nominal step, no turn).
    pub fn predict(&mut self, motion: Option<(f64, f64)>) {
        let o = self.options;
        let (ds, dtheta, extra) = match motion {
            Some((d, t)) if d.is_finite() && t.is_finite() => (d, t, 1.0),
            // Without odometry the heading may drift anywhere: spread it more.
            _ => (o.nominal_step, 0.0, 5.0),
        };
        for k in 0..self.particles.len() {
            let n1 = self.normal();
            let n2 = self.normal();
            let n3 = self.normal();
            let p = &mut self.particles[k];
            let d = ds * (1.0 + o.distance_noise * n1);
            let t = dtheta + extra * (o.turn_noise + o.turn_noise_relative * dtheta.abs()) * n2;
            // Move along the mean heading of the step, then turn.
            let (hs, hc) = small_sin_cos(0.5 * t);
            let (c, s) = (p.hc * hc - p.hs * hs, p.hs * hc + p.hc * hs);
            p.x += d * c - o.position_noise * n3 * s;
            p.y += d * s + o.position_noise * n3 * c;
            let (c2, s2) = (c * hc - s * hs, s * hc + c * hs);
            // Renormalise: rounding would otherwise let the vector drift off the unit circle.
            let norm = (c2 * c2 + s2 * s2).sqrt();
            (p.hc, p.hs) = (c2 / norm, s2 / norm);
        }
    }

    /// Weighs the particles by the frame, resamples when the weights degenerate, redraws a
    /// few uniformly, and returns the answer ([`ParticleFilter::best`]).
    pub fn update(&mut self, observation: &Observation) -> usize {
        self.prepare(observation);
        self.seed_from_first_detection();
        let o = self.options;
        let mut lls = Vec::with_capacity(self.particles.len());
        let mut max = f64::NEG_INFINITY;
        // The grid is far larger than the cache and the particles sit anywhere on it: each
        // particle's cell is read while the one before is weighed, so the miss overlaps work.
        let mut next = self.particles.first().and_then(|p| self.cell_at(p.x, p.y));
        for k in 0..self.particles.len() {
            let p = self.particles[k];
            let cell = next;
            next = self
                .particles
                .get(k + 1)
                .and_then(|q| self.cell_at(q.x, q.y));
            let ll = self.weigh_in(cell, p.x, p.y, p.hc, p.hs, observation) * o.evidence_weight;
            max = max.max(ll);
            lls.push(ll);
        }
        if max.is_finite() {
            let mut total = 0.0;
            for (p, ll) in self.particles.iter_mut().zip(&lls) {
                p.weight *= (ll - max).exp();
                total += p.weight;
            }
            if total.is_finite() && total > 1e-300 {
                self.particles.iter_mut().for_each(|p| p.weight /= total);
            } else {
                let w = 1.0 / self.particles.len() as f64;
                self.particles.iter_mut().for_each(|p| p.weight = w);
            }
        } else {
            // Every particle is inside a footprint or off the map: start again.
            self.reset();
        }
        self.resample_if_needed();
        self.redraw_some(observation);
        self.tally();
        self.best
    }

    /// ln P(frame | the robot at `(x, y)` with `heading`), before tempering by
    /// `evidence_weight` (the bearing and depth terms carry `cue_weight / evidence_weight`):
    /// the soft evidence of the relations there, which landmarks its camera should detect,
    /// and where the detected ones are. −∞ inside a footprint or off the map.
    pub fn log_likelihood_at(
        &mut self,
        x: f64,
        y: f64,
        heading: f64,
        observation: &Observation,
    ) -> f64 {
        self.prepare(observation);
        let (hs, hc) = heading.sin_cos();
        self.weigh(x, y, hc, hs, observation)
    }

    /// Clears the per-frame caches and prepares the frame's metric cues.
    fn prepare(&mut self, observation: &Observation) {
        self.region_ll.fill(f64::NAN);
        for id in self.signature_ll_set.drain(..) {
            self.signature_ll[id as usize] = f64::NAN;
        }
        self.observed_pairs.clear();
        self.observed_pairs.extend(
            (0..observation.pairs.len() as u32)
                .filter(|&k| observation.pairs[k as usize].is_some()),
        );
        self.absent_ll = (0..self.landmarks.len().min(64))
            .map(|i| self.ln_seen[usize::from(observation.seen_mask & (1 << i) != 0)])
            .sum();
        let o = self.options;
        let (bearings, ranges) = match o.cues {
            MetricCues::Relations => (false, false),
            MetricCues::Bearings => (true, false),
            MetricCues::RangeBearing => (true, true),
        };
        self.cues.clear();
        if !bearings {
            return;
        }
        // Every term is tempered by `evidence_weight` at the end; the cues by `cue_weight`.
        let scale = if o.evidence_weight > 0.0 {
            o.cue_weight / o.evidence_weight
        } else {
            1.0
        };
        self.cue_cap = -0.5 * CUE_CUTOFF_SIGMAS * CUE_CUTOFF_SIGMAS * scale;
        for v in &observation.views {
            if v.landmark >= self.landmarks.len() || !v.bearing.is_finite() {
                continue;
            }
            let distance = v.distance.filter(|d| d.is_finite() && *d > 0.0);
            // A centre estimated from what the camera sees of a landmark (its near faces, the
            // unoccluded part) may sit up to about its radius from the footprint centroid the
            // particle predicts (segmented RGB-D frames: see pqs-cli's images test).
            let offset = self.radii[v.landmark];
            let sigma = match distance {
                Some(d) => o.bearing_sigma + (offset / d).min(0.5),
                None => o.bearing_sigma + v.half_width.max(0.0),
            };
            let (sin_b, cos_b) = v.bearing.sin_cos();
            self.cues.push(PreparedView {
                landmark: v.landmark,
                cos_b,
                sin_b,
                bearing_precision: scale / (sigma * sigma),
                distance: distance.filter(|_| ranges).map(|d| {
                    let s = o.range_sigma + o.range_sigma_relative * d + offset;
                    (d, 0.5 * scale / (s * s))
                }),
            });
        }
    }

    /// This frame's soft evidence for region `r`, computed once per frame.
    fn region_log_likelihood(&mut self, r: usize, observation: &Observation) -> f64 {
        let cached = self.region_ll[r];
        if !cached.is_nan() {
            return cached;
        }
        let ll = self
            .confusion
            .log_likelihood(&self.signatures[r], observation);
        self.region_ll[r] = ll;
        ll
    }

    /// This frame's evidence at a cell of sampled signature `id`: each observed pair against
    /// its relation there, or, where the map says the pair is not co-observable, the chance
    /// of seeing it anyway ([`UNEXPECTED_PAIR`]).
    fn signature_log_likelihood(&mut self, id: u32, observation: &Observation) -> f64 {
        if let Some(&ll) = self.signature_ll.get(id as usize)
            && !ll.is_nan()
        {
            return ll;
        }
        let pairs = self
            .signature_pairs
            .get(id as usize)
            .map_or(&[][..], |v| v.as_slice());
        let mut ll = 0.0;
        for &k in &self.observed_pairs {
            let k = k as usize;
            let Some(Some(o)) = observation.pairs.get(k) else {
                continue;
            };
            ll += match pairs.binary_search_by_key(&k, |(p, _)| *p) {
                Ok(at) => self.confusion.pair_log_likelihood(&pairs[at].1, o),
                Err(_) => UNEXPECTED_PAIR.ln(),
            };
        }
        if let Some(slot) = self.signature_ll.get_mut(id as usize) {
            *slot = ll;
            self.signature_ll_set.push(id);
        }
        ll
    }

    /// The grid cell at `(x, y)`, `None` off the grid: one lookup serves the region, the
    /// cell's signature and its vote.
    #[inline]
    fn cell_at(&self, x: f64, y: f64) -> Option<Cell> {
        let (i, j) = self.grid.cell_of(Point2::new(x, y))?;
        self.cells.get(self.grid.index(i, j)).copied()
    }

    fn weigh(&mut self, x: f64, y: f64, hc: f64, hs: f64, observation: &Observation) -> f64 {
        let cell = self.cell_at(x, y);
        self.weigh_in(cell, x, y, hc, hs, observation)
    }

    /// [`ParticleFilter::weigh`] with the grid cell already looked up ([`ParticleFilter::cell_at`]).
    fn weigh_in(
        &mut self,
        cell: Option<Cell>,
        x: f64,
        y: f64,
        hc: f64,
        hs: f64,
        observation: &Observation,
    ) -> f64 {
        let (r, cell_signature) = match cell {
            Some(c) if c.region != u32::MAX => (c.region as usize, c.signature),
            _ => return f64::NEG_INFINITY,
        };
        let mut ll = if cell_signature != u32::MAX {
            self.signature_log_likelihood(cell_signature, observation)
        } else {
            self.region_log_likelihood(r, observation)
        };
        let (ax, ay) = (
            hc * self.camera_cos - hs * self.camera_sin,
            hs * self.camera_cos + hc * self.camera_sin,
        );
        // Landmarks out of range or hidden from here count as out of view: start from "all
        // out of view" and correct for the few that could be detected (not O(landmarks)).
        let n = self.landmarks.len();
        let all = if n >= 64 { u64::MAX } else { (1u64 << n) - 1 };
        let ((clear, partly), within) = self.visibility.cell(x, y).map_or(((all, 0), 0), |cell| {
            (self.visibility.masks(cell), self.visibility.within(cell))
        });
        ll += self.absent_ll;
        let mut bits = (clear | partly) & all;
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let seen = observation.seen_mask & (1 << i) != 0;
            let (partly, within) = (partly & (1 << i) != 0, within & (1 << i) != 0);
            ll -= self.ln_seen[usize::from(seen)];
            ll += self.view_term(i, x, y, (ax, ay), seen, partly, within);
        }
        for i in 64..n {
            ll += self.view_term(i, x, y, (ax, ay), false, false, false);
        }
        // Bearing by von Mises, (cos e − 1)/σ² ≈ −e²/2σ² for small errors e: a dot product
        // against the observed direction, no arc tangent. Both terms are capped (robust).
        let cap = self.cue_cap;
        for v in &self.cues {
            let c = self.landmarks[v.landmark];
            let (dx, dy) = (c.x - x, c.y - y);
            let dist = (dx * dx + dy * dy).sqrt().max(1e-3);
            let (ux, uy) = (ax * v.cos_b - ay * v.sin_b, ax * v.sin_b + ay * v.cos_b);
            let cos_e = (ux * dx + uy * dy) / dist;
            ll += ((cos_e - 1.0) * v.bearing_precision).max(cap);
            if let Some((d, half_precision)) = v.distance {
                let e = d - dist;
                ll += (-e * e * half_precision).max(cap);
            }
        }
        ll
    }

    /// ln P(landmark `i` detected or not) from `(x, y)` with camera axis `axis` (unit), for
    /// a landmark in range and not hidden (`partly`: partly hidden, so detection says nothing
    /// when it is in view; `within`: surely in range and short of the range's margin).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn view_term(
        &self,
        i: usize,
        x: f64,
        y: f64,
        (ax, ay): (f64, f64),
        seen: bool,
        partly: bool,
        within: bool,
    ) -> f64 {
        let c = self.landmarks[i];
        let (dx, dy) = (c.x - x, c.y - y);
        let dot = ax * dx + ay * dy;
        // Behind the camera's plane is out of view whatever the landmark's width, when even
        // the widest border band (`behind_is_out_of_view`) ends short of 90°: the tests below
        // would say the same, without the square root (surely in range) or the division.
        let behind = dot <= 0.0 && self.behind_is_out_of_view;
        if behind && within {
            return self.ln_seen[usize::from(seen)];
        }
        let dist = (dx * dx + dy * dy).sqrt().max(1e-3);
        // Beyond the sensor's range a landmark is not detected; near the limit, where the
        // particle's distance is uncertain, it says nothing.
        if (dist - self.max_range).abs() < RANGE_MARGIN {
            return 0.0;
        }
        if dist > self.max_range {
            return self.ln_seen[usize::from(seen)];
        }
        // In view or not by cosines against the camera axis: no arc tangent. A landmark
        // straddling the image border may or may not be detected: within its angular
        // half-width (plus a margin) of the border, it says nothing.
        // Multiplications by reciprocals, not divisions: this runs for every particle and
        // landmark in range, and the thresholds move by an ulp at most.
        if behind {
            return self.ln_seen[usize::from(seen)];
        }
        let inv_dist = 1.0 / dist;
        let cos_rel = dot * inv_dist;
        let (sin_h, cos_h) = (self.half_fov_sin, self.half_fov_cos);
        let w = (self.radii[i] * inv_dist).min(1.0) + EDGE_MARGIN;
        let (inner, outer) = border_cosines(w, sin_h, cos_h);
        if cos_rel > inner {
            if partly {
                0.0
            } else {
                self.ln_seen[2 + usize::from(seen)]
            }
        } else if cos_rel < outer {
            self.ln_seen[usize::from(seen)]
        } else {
            0.0
        }
    }

    /// The particles as `(x, y, heading, weight)` (diagnostics, pictures).
    pub fn particles(&self) -> impl Iterator<Item = (f64, f64, f64, f64)> + '_ {
        self.particles
            .iter()
            .map(|p| (p.x, p.y, p.heading(), p.weight))
    }

    fn resample_if_needed(&mut self) {
        let n = self.particles.len();
        let ess = 1.0
            / self
                .particles
                .iter()
                .map(|p| p.weight * p.weight)
                .sum::<f64>();
        if !(ess.is_finite()) || ess >= 0.5 * n as f64 {
            return;
        }
        // Systematic resampling.
        let step = 1.0 / n as f64;
        let mut u = self.uniform(0.0, step);
        let mut out = Vec::with_capacity(n);
        let mut acc = 0.0;
        for p in &self.particles {
            acc += p.weight;
            while u < acc && out.len() < n {
                out.push(Particle { weight: step, ..*p });
                u += step;
            }
        }
        while out.len() < n {
            let last = out.last().copied().unwrap_or(self.particles[0]);
            out.push(last);
        }
        self.particles = out;
    }

    /// Sensor resetting (Lenser & Veloso 2000): a few particles are redrawn where this frame
    /// makes the robot likely — in a region whose signature fits, facing a detected landmark.
    fn redraw_some(&mut self, observation: &Observation) {
        let n = self.particles.len();
        let k = (self.options.recovery * n as f64).round() as usize;
        let max_ll = self
            .region_ll
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        for _ in 0..k {
            let i = (self.rng.next_u64() % n as u64) as usize;
            let w = self.particles[i].weight;
            let p = self.particle_from(observation, max_ll, w);
            self.particles[i] = p;
        }
    }

    fn particle_from(&mut self, observation: &Observation, max_ll: f64, weight: f64) -> Particle {
        if let Some(p) = self.particle_from_range_bearing(weight) {
            return p;
        }
        let mut p = self.random_particle(weight);
        if max_ll.is_finite() {
            for _ in 0..64 {
                let q = self.random_particle(weight);
                let Some(r) = self.region_at(q.x, q.y) else {
                    continue;
                };
                let ll = self.region_log_likelihood(r, observation);
                p = q;
                if self.uniform(0.0, 1.0) < (ll - max_ll).exp() {
                    break;
                }
            }
        }
        let seen: Vec<usize> = (0..self.landmarks.len().min(64))
            .filter(|&i| observation.seen_mask & (1 << i) != 0)
            .collect();
        if !seen.is_empty() {
            let pick = seen[(self.rng.next_u64() % seen.len() as u64) as usize];
            let c = self.landmarks[pick];
            let rel = self.uniform(-self.half_fov, self.half_fov);
            p.set_heading((c.y - p.y).atan2(c.x - p.x) - self.camera_yaw - rel);
        }
        p
    }

    /// After a reset, the first frame with a ranged detection places most particles where it
    /// could have been seen from (a ring about the landmark): a uniform spread over a large
    /// map would take many frames to find the robot. A fifth stay uniform in case the
    /// detection is wrong.
    fn seed_from_first_detection(&mut self) {
        if !self.fresh || !self.cues.iter().any(|v| v.distance.is_some()) {
            return;
        }
        self.fresh = false;
        let n = self.particles.len();
        let w = 1.0 / n as f64;
        for k in 0..n - n / 5 {
            if let Some(p) = self.particle_from_range_bearing(w) {
                self.particles[k] = p;
            }
        }
    }

    /// A particle where one detected landmark would be at its observed distance and bearing
    /// (a random one of those with depth, from a random side), or `None` when no view has a
    /// distance or no try lands in free space.
    fn particle_from_range_bearing(&mut self, weight: f64) -> Option<Particle> {
        let ranged = self.cues.iter().filter(|v| v.distance.is_some()).count();
        if ranged == 0 {
            return None;
        }
        let pick = (self.rng.next_u64() % ranged as u64) as usize;
        let v = *self
            .cues
            .iter()
            .filter(|v| v.distance.is_some())
            .nth(pick)?;
        let (landmark, bearing) = (v.landmark, v.sin_b.atan2(v.cos_b));
        let d = v.distance.map_or(0.0, |(d, _)| d);
        let c = self.landmarks[landmark];
        for _ in 0..16 {
            let phi = self.uniform(-std::f64::consts::PI, std::f64::consts::PI);
            let r = d * (1.0 + self.options.range_sigma_relative * self.normal())
                + self.options.range_sigma * self.normal();
            let (x, y) = (c.x - r * phi.cos(), c.y - r * phi.sin());
            if self.region_at(x, y).is_some() {
                let mut p = Particle {
                    x,
                    y,
                    hc: 1.0,
                    hs: 0.0,
                    weight,
                };
                p.set_heading(
                    phi - self.camera_yaw - bearing + self.options.bearing_sigma * self.normal(),
                );
                return Some(p);
            }
        }
        None
    }

    fn tally(&mut self) {
        self.mass.fill(0.0);
        let mut total = 0.0;
        for p in &self.particles {
            if let Some((i, j)) = self.grid.cell_of(Point2::new(p.x, p.y))
                && let Some(r) = self.cells.get(self.grid.index(i, j)).map(|c| c.home)
                && (r as usize) < self.mapped
            {
                self.mass[r as usize] += p.weight;
                total += p.weight;
            }
        }
        if total > 0.0 {
            self.mass.iter_mut().for_each(|m| *m /= total);
            self.best = answer(&self.mass, &self.neighbours, self.options.answer);
        }
    }

    /// The weight of each mapped region (sums to 1; a particle in a negligible sliver counts
    /// for the nearest mapped region).
    pub fn belief(&self) -> &[f64] {
        &self.mass
    }

    /// The answer: the mapped region chosen by [`ParticleOptions::answer`] from
    /// [`ParticleFilter::belief`] (the last one when none holds any weight).
    pub fn best(&self) -> usize {
        self.best
    }
}

/// The region [`RegionAnswer`] `rule` picks from the weight `mass` of each region, whose
/// neighbours are `neighbours` (the lowest index on ties).
fn answer(mass: &[f64], neighbours: &[Vec<usize>], rule: RegionAnswer) -> usize {
    let score = |i: usize| match rule {
        RegionAnswer::MostProbable => mass[i],
        RegionAnswer::Graded => 2.0 * mass[i] + neighbours[i].iter().map(|&k| mass[k]).sum::<f64>(),
    };
    let (mut best, mut best_score) = (0, f64::NEG_INFINITY);
    for i in 0..mass.len() {
        let s = score(i);
        if s > best_score {
            (best, best_score) = (i, s);
        }
    }
    best
}

const NORMAL_TABLE_BITS: u32 = 12;

/// 2^12 standard normal draws (Box–Muller) from `seed`.
fn normal_table(seed: u64) -> Vec<f64> {
    let mut rng = SplitMix64::new(seed ^ 0x6e6f_726d_616c_7321);
    let n = 1usize << NORMAL_TABLE_BITS;
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let u1 = rng.uniform(f64::MIN_POSITIVE, 1.0);
        let u2 = rng.uniform(0.0, 1.0);
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        out.push(r * c);
        out.push(r * s);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use roc_core::Map;

    fn room() -> QualitativeMap {
        let map = Map::from_toml(include_str!("../../../maps/room_6.toml")).expect("map");
        QualitativeMap::derive(map).expect("regions")
    }

    /// A path of five regions 0–1–2–3–4.
    fn path() -> Vec<Vec<usize>> {
        vec![vec![1], vec![0, 2], vec![1, 3], vec![2, 4], vec![3]]
    }

    #[test]
    fn a_split_over_two_look_alikes_answers_the_region_between_them() {
        let n = path();
        // Two places alike either side of region 2, which holds little and borders both:
        // the most probable is one side (half the time wrong, and then not a neighbour).
        let mass = [0.0, 0.45, 0.1, 0.45, 0.0];
        assert_eq!(answer(&mass, &n, RegionAnswer::MostProbable), 1);
        assert_eq!(answer(&mass, &n, RegionAnswer::Graded), 2);
    }

    #[test]
    fn a_graded_answer_keeps_a_clear_favourite() {
        let n = path();
        for mass in [
            [0.0, 0.0, 1.0, 0.0, 0.0],
            [0.1, 0.6, 0.2, 0.1, 0.0],
            [0.4, 0.1, 0.05, 0.25, 0.2],
        ] {
            assert_eq!(
                answer(&mass, &n, RegionAnswer::Graded),
                answer(&mass, &n, RegionAnswer::MostProbable),
                "{mass:?}"
            );
        }
    }

    #[test]
    fn skipping_landmarks_behind_the_camera_changes_no_likelihood() {
        let q = room();
        let options = ParticleOptions::default();
        let mut fast = ParticleFilter::new(
            &q,
            options,
            ConfusionModel::from_neighbourhood(0.85, 0.25),
            None,
        );
        assert!(
            fast.behind_is_out_of_view,
            "a 57° camera sees nothing behind its plane"
        );
        let mut full = fast.clone();
        full.behind_is_out_of_view = false;
        let b = q.map().bounds;
        let mut rng = SplitMix64::new(7);
        let mut compared = 0;
        for k in 0..4000u64 {
            // Every detection pattern over the six landmarks, so that "detected" and "not"
            // both meet "behind" and "in view".
            let observation = Observation {
                pairs: vec![None; q.map().pairs().len()],
                landmarks_seen: (k % 64).count_ones() as usize,
                seen_mask: k % 64,
                views: Vec::new(),
            };
            let (x, y) = (rng.uniform(b.min.x, b.max.x), rng.uniform(b.min.y, b.max.y));
            let heading = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI);
            let a = fast.log_likelihood_at(x, y, heading, &observation);
            let r = full.log_likelihood_at(x, y, heading, &observation);
            assert_eq!(a.to_bits(), r.to_bits(), "at ({x}, {y}) heading {heading}");
            compared += usize::from(a.is_finite());
        }
        assert!(compared > 3000, "only {compared} poses in free space");
    }

    #[test]
    fn a_wide_camera_takes_no_shortcut_behind_its_plane() {
        let mut map = Map::from_toml(include_str!("../../../maps/room_6.toml")).expect("map");
        map.camera.hfov = 120f64.to_radians();
        let q = QualitativeMap::derive(map).expect("regions");
        let f = ParticleFilter::new(
            &q,
            ParticleOptions::default(),
            ConfusionModel::from_neighbourhood(0.85, 0.25),
            None,
        );
        assert!(!f.behind_is_out_of_view);
    }
}
