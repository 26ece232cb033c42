//! Models learned from labelled logs (a simulated log with ground truth): how relations are
//! misperceived, which landmarks a region lets the camera see, and how the robot moves between
//! regions. [`ModelFitter`] counts frames; [`LearnedModels`] is what a filter uses (and what
//! `pqs fit` saves as JSON next to the map).
//!
//! Every learned distribution is smoothed towards the map-derived one, so a region or relation
//! the training log never visited keeps the model-free value rather than zero.

use roc_core::{PairRelation, QualitativeMap};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::graph::RegionGraph;
use crate::models::{ConfusionModel, TransitionModel};
use crate::observation::Observation;

/// Format tag of [`LearnedModels`] files.
pub const MODELS_FORMAT: &str = "pqs-models/1";

/// Landmark sets are modelled jointly up to this many landmarks (2^n sets per region).
pub const MAX_VISIBILITY_LANDMARKS: usize = 10;

/// Landmark sets a visibility row covers: `2^n`, or 0 (no model) beyond
/// [`MAX_VISIBILITY_LANDMARKS`].
fn visibility_sets(landmarks: usize) -> usize {
    if landmarks <= MAX_VISIBILITY_LANDMARKS {
        1usize << landmarks
    } else {
        0
    }
}

/// Models that do not fit the map they are used with.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ModelError {
    /// Another format.
    #[error("models file has format {0:?}, expected {MODELS_FORMAT:?}")]
    Format(String),
    /// Fitted on another map (region ids differ).
    #[error("models were fitted on map {map:?} with {regions} regions; this map's regions differ")]
    OtherMap {
        /// The map the models name.
        map: String,
        /// Their region count.
        regions: usize,
    },
    /// Rows of the wrong size or with values that are not probabilities.
    #[error("models file is inconsistent: {0}")]
    Inconsistent(String),
}

/// Smoothing weights: how many frames' worth of the model-free prior each row starts with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Prior weight of a transition row, frames.
    pub transition_prior: f64,
    /// Prior weight of a confusion row, observations.
    pub confusion_prior: f64,
    /// Prior weight of a region's landmark-set distribution, frames (spread uniformly).
    pub visibility_prior: f64,
    /// Model-free confusion the learned one is smoothed towards.
    pub p_correct: f64,
    /// Its neighbourhood decay.
    pub confusion_decay: f64,
    /// Nominal step of the model-free transitions, m.
    pub nominal_step: f64,
    /// A pair enters a region's view rule ([`LearnedModels::view_pairs`]) when the training
    /// log saw it in at least this share of the frames in the region.
    pub view_share: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            transition_prior: 20.0,
            confusion_prior: 20.0,
            visibility_prior: 4.0,
            p_correct: 0.85,
            confusion_decay: 0.25,
            nominal_step: 0.01,
            view_share: VIEW_SHARE,
        }
    }
}

/// Default [`FitOptions::view_share`]. Measured on the paper's experiment (`--relations full
/// --route loops`, seeds 1–10): `pp-view`'s accuracy with 2 / 3+ landmarks in view is
/// 27.7 / 74.3 % at 0.05, 30.0 / 62.6 % at 0.1 (PP: 24.0 / 85.3 %); at 0.2 and above,
/// regions seen with one pair win too many frames that show three. 0.05 is the closest to
/// the paper's PP over all buckets.
pub const VIEW_SHARE: f64 = 0.05;

/// Learned models for the mapped regions of one map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnedModels {
    /// [`MODELS_FORMAT`].
    pub format: String,
    /// Name of the map fitted on.
    pub map: String,
    /// Ids of its mapped regions, `R1..RN`, checked against the map a filter runs on.
    pub regions: Vec<String>,
    /// Frames counted.
    pub frames: u64,
    /// Per region, `(next region, probability)` per frame; rows sum to 1.
    pub transitions: Vec<Vec<(usize, f64)>>,
    /// Per region, ln P(set of landmarks detected | region), indexed by the set's bit mask;
    /// empty when the map has more than [`MAX_VISIBILITY_LANDMARKS`] landmarks.
    pub visibility: Vec<Vec<f64>>,
    /// ln P(observed relation | true relation).
    pub confusion: ConfusionModel,
    /// Per region, the pairs (indices into a signature) its camera saw in the training log
    /// (in at least [`FitOptions::view_share`] of its frames; every pair for a region the log
    /// never visited): the pairs of its view rule ([`crate::pp::view_rules`]). Empty in
    /// files written before view rules.
    #[serde(default)]
    pub view_pairs: Vec<Vec<usize>>,
}

impl LearnedModels {
    /// Checks the models against `qmap`'s mapped regions.
    pub fn check(&self, qmap: &QualitativeMap) -> Result<(), ModelError> {
        if self.format != MODELS_FORMAT {
            return Err(ModelError::Format(self.format.clone()));
        }
        let ids: Vec<&str> = qmap
            .mapped_regions()
            .iter()
            .map(|r| r.id.as_str())
            .collect();
        let same = ids.len() == self.regions.len()
            && ids.iter().zip(&self.regions).all(|(a, b)| *a == b.as_str());
        if !same {
            return Err(ModelError::OtherMap {
                map: self.map.clone(),
                regions: self.regions.len(),
            });
        }
        let n = ids.len();
        if self.transitions.len() != n {
            return Err(ModelError::Inconsistent(
                "one transition row per region".into(),
            ));
        }
        for (i, row) in self.transitions.iter().enumerate() {
            let total: f64 = row.iter().map(|(_, p)| p).sum();
            if row
                .iter()
                .any(|&(j, p)| j >= n || !(p.is_finite() && p >= 0.0))
                || (total - 1.0).abs() > 1e-6
            {
                return Err(ModelError::Inconsistent(format!(
                    "transition row {i} is not a distribution"
                )));
            }
        }
        let sets = visibility_sets(qmap.map().landmarks().len());
        if !self.visibility.is_empty()
            && (self.visibility.len() != n
                || self
                    .visibility
                    .iter()
                    .any(|r| r.len() != sets || r.iter().any(|v| v.is_nan())))
        {
            return Err(ModelError::Inconsistent("visibility rows".into()));
        }
        let pairs = qmap
            .mapped_regions()
            .first()
            .map_or(0, |r| r.signature.len());
        if !self.view_pairs.is_empty()
            && (self.view_pairs.len() != n || self.view_pairs.iter().flatten().any(|&k| k >= pairs))
        {
            return Err(ModelError::Inconsistent("view pairs".into()));
        }
        if self.confusion.occlusion.len() != 14 {
            return Err(ModelError::Inconsistent(
                "confusion has 14 occlusion rows".into(),
            ));
        }
        Ok(())
    }

    /// ln P(the landmarks in `mask` were detected | region), 0 without a visibility model.
    pub fn visibility_log_likelihood(&self, region: usize, mask: u64) -> f64 {
        self.visibility
            .get(region)
            .and_then(|row| row.get(mask as usize))
            .copied()
            .unwrap_or(0.0)
    }
}

/// Counts what a labelled log shows, frame by frame.
#[derive(Debug, Clone)]
pub struct ModelFitter {
    map_name: String,
    regions: Vec<String>,
    signatures: Vec<Vec<PairRelation>>,
    graph: RegionGraph,
    landmarks: usize,
    frames: u64,
    transitions: Vec<std::collections::BTreeMap<usize, f64>>,
    visibility: Vec<Vec<f64>>,
    occlusion: Vec<[f64; 14]>,
    side: [[f64; 3]; 3],
    depth: [[f64; 3]; 3],
    last: Option<usize>,
    /// Per region, frames the robot was in it (exactly).
    exact_frames: Vec<u32>,
    /// Per region and pair, frames in it that observed the pair.
    pair_seen: Vec<Vec<u32>>,
}

fn side_index(s: roc_core::Side) -> usize {
    match s {
        roc_core::Side::Left => 0,
        roc_core::Side::Right => 1,
        roc_core::Side::NonLeftRight => 2,
    }
}

fn depth_index(d: roc_core::Depth) -> usize {
    match d {
        roc_core::Depth::Closer => 0,
        roc_core::Depth::Further => 1,
        roc_core::Depth::NonCloserFurther => 2,
    }
}

impl ModelFitter {
    /// A fitter for `qmap`'s mapped regions.
    pub fn new(qmap: &QualitativeMap) -> ModelFitter {
        let mapped = qmap.mapped_regions();
        let n = mapped.len();
        let landmarks = qmap.map().landmarks().len();
        let sets = visibility_sets(landmarks);
        ModelFitter {
            map_name: qmap.map().name.clone(),
            regions: mapped.iter().map(|r| r.id.clone()).collect(),
            signatures: mapped.iter().map(|r| r.signature.clone()).collect(),
            graph: RegionGraph::from_map(qmap),
            landmarks,
            frames: 0,
            transitions: vec![Default::default(); n],
            // No visibility model beyond MAX_VISIBILITY_LANDMARKS: no rows at all, as
            // `LearnedModels::check` expects (empty rows made fitted models of larger maps
            // fail their own check).
            visibility: if sets == 0 {
                Vec::new()
            } else {
                vec![vec![0.0; sets]; n]
            },
            occlusion: [[0.0; 14]; 14].to_vec(),
            side: [[0.0; 3]; 3],
            depth: [[0.0; 3]; 3],
            last: None,
            exact_frames: vec![0; n],
            pair_seen: mapped.iter().map(|r| vec![0; r.signature.len()]).collect(),
        }
    }

    /// Frames counted so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Counts one frame. `truth`: the scored true region; `exact`: the robot is really in it
    /// (not in a negligible region next to it), so its signature is what the frame should
    /// show; `new_run`: the frame does not follow the previous one.
    pub fn record(
        &mut self,
        truth: Option<usize>,
        exact: bool,
        observation: &Observation,
        new_run: bool,
    ) {
        let n = self.regions.len();
        let Some(t) = truth.filter(|&t| t < n) else {
            self.last = None;
            return;
        };
        self.frames += 1;
        if let (Some(prev), false) = (self.last, new_run) {
            *self.transitions[prev].entry(t).or_default() += 1.0;
        }
        self.last = Some(t);
        if let Some(v) = self
            .visibility
            .get_mut(t)
            .and_then(|row| row.get_mut(observation.seen_mask as usize))
        {
            *v += 1.0;
        }
        if !exact {
            return;
        }
        self.exact_frames[t] += 1;
        for (count, seen) in self.pair_seen[t].iter_mut().zip(&observation.pairs) {
            *count += u32::from(seen.is_some());
        }
        for (truth_rel, seen) in self.signatures[t].iter().zip(&observation.pairs) {
            let Some(seen) = seen else { continue };
            if let Some(o) = seen.occlusion {
                self.occlusion[truth_rel.occlusion.code() as usize][o.code() as usize] += 1.0;
            }
            if truth_rel.occlusion.name().is_total() {
                continue;
            }
            if let Some(s) = seen.side {
                self.side[side_index(truth_rel.side)][side_index(s)] += 1.0;
            }
            if let Some(d) = seen.depth {
                self.depth[depth_index(truth_rel.depth)][depth_index(d)] += 1.0;
            }
        }
    }

    /// The smoothed models.
    pub fn fit(&self, options: FitOptions) -> LearnedModels {
        let n = self.regions.len();
        let prior_t = TransitionModel::new(&self.graph, 0.1).dense(options.nominal_step);
        let transitions = (0..n)
            .map(|i| {
                let counts = &self.transitions[i];
                let total: f64 = counts.values().sum();
                let w = options.transition_prior;
                let mut row: Vec<(usize, f64)> = (0..n)
                    .filter_map(|j| {
                        let c = counts.get(&j).copied().unwrap_or(0.0);
                        let p = (c + w * prior_t[i][j]) / (total + w);
                        (p > 0.0).then_some((j, p))
                    })
                    .collect();
                let sum: f64 = row.iter().map(|(_, p)| p).sum();
                row.iter_mut().for_each(|(_, p)| *p /= sum);
                row
            })
            .collect();
        let visibility = self
            .visibility
            .iter()
            .map(|row| {
                let total: f64 = row.iter().sum();
                let sets = row.len().max(1) as f64;
                let w = options.visibility_prior;
                row.iter()
                    .map(|c| ((c + w / sets) / (total + w)).ln())
                    .collect()
            })
            .collect();
        let prior = ConfusionModel::from_neighbourhood(options.p_correct, options.confusion_decay);
        let smooth = |counts: &[f64], prior_ln: &[f64]| -> Vec<f64> {
            let total: f64 = counts.iter().sum();
            let w = options.confusion_prior;
            counts
                .iter()
                .zip(prior_ln)
                .map(|(c, p)| ((c + w * p.exp()) / (total + w)).max(1e-300).ln())
                .collect()
        };
        let occlusion = (0..14)
            .map(|t| {
                let row = smooth(&self.occlusion[t], &prior.occlusion[t]);
                let mut out = [0.0; 14];
                out.copy_from_slice(&row);
                out
            })
            .collect();
        let three = |counts: &[[f64; 3]; 3], prior: &[[f64; 3]; 3]| {
            let mut out = [[0.0; 3]; 3];
            for t in 0..3 {
                out[t].copy_from_slice(&smooth(&counts[t], &prior[t]));
            }
            out
        };
        let view_pairs = self
            .pair_seen
            .iter()
            .zip(&self.exact_frames)
            .map(|(seen, &frames)| {
                (0..seen.len())
                    .filter(|&k| {
                        frames == 0 || f64::from(seen[k]) >= options.view_share * f64::from(frames)
                    })
                    .collect()
            })
            .collect();
        LearnedModels {
            view_pairs,
            format: MODELS_FORMAT.to_owned(),
            map: self.map_name.clone(),
            regions: self.regions.clone(),
            frames: self.frames,
            transitions,
            visibility,
            confusion: ConfusionModel {
                occlusion,
                side: three(&self.side, &prior.side),
                depth: three(&self.depth, &prior.depth),
            },
        }
    }

    /// Number of landmarks of the map.
    pub fn landmarks(&self) -> usize {
        self.landmarks
    }
}
