//! The PQS Bayes filter (Algorithm 1) and its better modes.

use roc_core::{PairRelation, Predicate, QualitativeMap, RelationModel, rule_of};

use crate::dense::{Fused, Kernels, padded_stride};
use crate::graph::RegionGraph;
use crate::learned::{LearnedModels, ModelError};
use crate::models::{ConfusionModel, ImageModel, TransitionModel};
use crate::observation::Observation;
use crate::pp::{Evidence, RuleSet};

/// How a frame's observation becomes a likelihood over regions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EvidenceModel {
    /// The paper: PP's argmax (tie set) through the Gaussian image model P(E|S).
    Argmax,
    /// The likelihood of every region from all observed relations (relation confusion).
    Soft,
}

/// How far the robot moved between frames, for the transition model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionModel {
    /// A steady nominal speed (the paper's assumption).
    Nominal,
    /// The odometry distance since the last frame when given, else nominal.
    Odometry,
}

/// Parameters of the filter; `Default` is paper mode on observable regions ([`Mode::options_for`]
/// gives it for either relation model).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterOptions {
    /// Evidence model.
    pub evidence: EvidenceModel,
    /// Motion model.
    pub motion: MotionModel,
    /// σ of the image model, in hops between regions ([`image_sigma`] gives paper mode's).
    pub sigma: f64,
    /// Share of leaving mass passed on to second neighbours.
    pub second_ring: f64,
    /// Nominal distance travelled per frame, m (0.3 m/s at 30 Hz = 0.01 m).
    pub nominal_step: f64,
    /// Mass mixed back uniformly after every update (kidnapped-robot recovery); 0 = off.
    pub recovery: f64,
    /// Probability that soft evidence sees a relation as it is.
    pub p_correct: f64,
    /// Per ROC-neighbourhood step, how much likelier a confusion is than one step further.
    pub confusion_decay: f64,
}

impl Default for FilterOptions {
    fn default() -> Self {
        FilterOptions {
            evidence: EvidenceModel::Argmax,
            motion: MotionModel::Nominal,
            sigma: image_sigma(RelationModel::Observable),
            second_ring: 0.1,
            nominal_step: 0.01,
            recovery: 0.0,
            p_correct: 0.85,
            confusion_decay: 0.25,
        }
    }
}

/// A filter parameter out of its range: which, its value, and the range it must lie in.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{name} must be {expected}, got {value}")]
pub struct InvalidOption {
    /// The parameter's field name (`sigma`, `recovery`, …).
    pub name: &'static str,
    /// The value given.
    pub value: f64,
    /// Its range, in words.
    pub expected: &'static str,
}

impl FilterOptions {
    /// Checks every numeric parameter against its range: out of it the filter computes
    /// nonsense silently (a recovery above 1 makes beliefs negative, σ = 0 divides by zero).
    pub fn check(&self) -> Result<(), InvalidOption> {
        let positive = "a finite number above 0";
        let share = "a number from 0 to 1";
        let checks: [(&'static str, f64, bool, &'static str); 6] = [
            (
                "sigma",
                self.sigma,
                self.sigma.is_finite() && self.sigma > 0.0,
                positive,
            ),
            (
                "second_ring",
                self.second_ring,
                (0.0..=1.0).contains(&self.second_ring),
                share,
            ),
            (
                "nominal_step",
                self.nominal_step,
                self.nominal_step.is_finite() && self.nominal_step >= 0.0,
                "a finite number of metres, 0 or more",
            ),
            (
                "recovery",
                self.recovery,
                (0.0..=1.0).contains(&self.recovery),
                share,
            ),
            (
                "p_correct",
                self.p_correct,
                self.p_correct > 0.0 && self.p_correct <= 1.0,
                "above 0 and at most 1",
            ),
            (
                "confusion_decay",
                self.confusion_decay,
                self.confusion_decay.is_finite() && self.confusion_decay > 0.0,
                positive,
            ),
        ];
        match checks.into_iter().find(|c| !c.2) {
            Some((name, value, _, expected)) => Err(InvalidOption {
                name,
                value,
                expected,
            }),
            None => Ok(()),
        }
    }
}

/// A name that is no mode's (or evidence or motion model's): the error says which names are.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {kind} {name:?}: use {expected}")]
pub struct UnknownName {
    /// What was named: "mode", "evidence", "motion".
    pub kind: &'static str,
    /// The name given.
    pub name: String,
    /// The names there are, comma-separated.
    pub expected: String,
}

impl std::str::FromStr for Mode {
    type Err = UnknownName;

    /// A mode from its [`Mode::name`] or one of its [`Mode::aliases`] (case-sensitive).
    fn from_str(s: &str) -> Result<Mode, UnknownName> {
        Mode::ALL
            .into_iter()
            .find(|m| m.name() == s || m.aliases().contains(&s))
            .ok_or_else(|| UnknownName {
                kind: "mode",
                name: s.to_owned(),
                expected: Mode::names_text(),
            })
    }
}

impl std::str::FromStr for EvidenceModel {
    type Err = UnknownName;

    /// `argmax` (the paper's) or `soft`.
    fn from_str(s: &str) -> Result<EvidenceModel, UnknownName> {
        match s {
            "argmax" => Ok(EvidenceModel::Argmax),
            "soft" => Ok(EvidenceModel::Soft),
            _ => Err(UnknownName {
                kind: "evidence",
                name: s.to_owned(),
                expected: "argmax or soft".to_owned(),
            }),
        }
    }
}

impl std::str::FromStr for MotionModel {
    type Err = UnknownName;

    /// `nominal` (the paper's) or `odometry`.
    fn from_str(s: &str) -> Result<MotionModel, UnknownName> {
        match s {
            "nominal" => Ok(MotionModel::Nominal),
            "odometry" => Ok(MotionModel::Odometry),
            _ => Err(UnknownName {
                kind: "motion",
                name: s.to_owned(),
                expected: "nominal or odometry".to_owned(),
            }),
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Mode {
    /// Every name and alias, comma-separated, for messages ("pqs, paper, soft, …").
    pub fn names_text() -> String {
        Mode::ALL
            .into_iter()
            .flat_map(|m| std::iter::once(m.name()).chain(m.aliases().iter().copied()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Paper mode's σ of the image model (hops) on a map of `relations`.
///
/// The paper: "we assumed a discretised Gaussian model. This is a N × N matrix that shows
/// high probability values on the main diagonal and a fast decrease in value the further the
/// matrix entry is from the main diagonal" (§6.2). How fast is not said. Measured over ten
/// seeds (`pqs simulate --seed 1..10 --runs 3 --duration 105.4`, `pqs replay --filter pqs`;
/// the table is in the README): on the paper's map (`full`), PP with three or more landmarks
/// in view is right 85 % of the time and a wide model throws that away — PQS falls 25 points
/// below PP there at σ = 1 hop and 3 at 0.5, while at σ = 0.25 (neighbours get e^−8 of the
/// diagonal) it beats PP in every landmark bucket on every seed. On observable regions PP's
/// argmax is rarely the true region (7–25 % of the frames with three or more landmarks on
/// the three-box map) but usually near it: σ = 0.25 falls 10 points below PP with three
/// landmarks on the tour, 1.5 falls 3–6 points below on the loops, and 0.75 keeps PQS within
/// a point of PP or above it in every bucket, and above it with 0 and 1 landmark, on seeds
/// 1–20 of both routes (σ = 1 fails one seed of 11–20).
pub fn image_sigma(relations: RelationModel) -> f64 {
    match relations {
        RelationModel::Full => 0.25,
        RelationModel::Observable => 0.75,
    }
}

/// The named modes compared in reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Algorithm 1 as published.
    Paper,
    /// Soft evidence.
    Soft,
    /// Paper mode with odometry-aware transitions.
    Odometry,
    /// Paper mode with kidnapped-robot recovery.
    Recovery,
    /// Soft evidence with models learned from a labelled log (needs models).
    Learned,
    /// Particles moved by odometry on the map, weighted by the soft evidence and by which
    /// landmarks are in view ([`crate::particle::ParticleFilter`]).
    Metric,
    /// The metric tracker with the relation confusion learned from a labelled log when models
    /// are given: the most accurate mode.
    Best,
}

impl Mode {
    /// All modes, paper first.
    pub const ALL: [Mode; 7] = [
        Mode::Paper,
        Mode::Soft,
        Mode::Odometry,
        Mode::Recovery,
        Mode::Learned,
        Mode::Metric,
        Mode::Best,
    ];

    /// The mode's name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Paper => "pqs",
            Mode::Soft => "soft",
            Mode::Odometry => "odometry",
            Mode::Recovery => "recovery",
            Mode::Learned => "learned",
            Mode::Metric => "metric",
            Mode::Best => "best",
        }
    }

    /// Other names a mode answers to on the command line and in Python: `paper` for `pqs`.
    pub fn aliases(self) -> &'static [&'static str] {
        match self {
            Mode::Paper => &["paper"],
            _ => &[],
        }
    }

    /// Whether the mode is the particle tracker rather than a filter over regions.
    pub fn is_metric(self) -> bool {
        matches!(self, Mode::Metric | Mode::Best)
    }

    /// Whether the mode uses learned models when they are given.
    pub fn uses_models(self) -> bool {
        matches!(self, Mode::Learned | Mode::Best)
    }

    /// The options of the mode on a map of the default (observable) relations; see
    /// [`Mode::options_for`].
    pub fn options(self) -> FilterOptions {
        self.options_for(RelationModel::Observable)
    }

    /// The options of the mode on a map of `relations` (the image model's width depends on
    /// them: [`image_sigma`]).
    pub fn options_for(self, relations: RelationModel) -> FilterOptions {
        let paper = FilterOptions {
            sigma: image_sigma(relations),
            ..FilterOptions::default()
        };
        match self {
            Mode::Paper => paper,
            Mode::Soft => FilterOptions {
                evidence: EvidenceModel::Soft,
                ..paper
            },
            Mode::Odometry => FilterOptions {
                motion: MotionModel::Odometry,
                ..paper
            },
            Mode::Recovery => FilterOptions {
                recovery: 1e-3,
                ..paper
            },
            Mode::Learned | Mode::Metric => FilterOptions {
                evidence: EvidenceModel::Soft,
                ..paper
            },
            Mode::Best => FilterOptions {
                evidence: EvidenceModel::Soft,
                ..paper
            },
        }
    }
}

/// A Bayes filter over the mapped regions of a qualitative map.
#[derive(Debug, Clone)]
pub struct Filter {
    options: FilterOptions,
    signatures: Vec<Vec<PairRelation>>,
    rules: Vec<Vec<Predicate>>,
    /// The same rules compiled for PP.
    rule_set: RuleSet,
    image: ImageModel,
    transitions: TransitionModel,
    confusion: ConfusionModel,
    belief: Vec<f64>,
    scratch: Vec<f64>,
    likelihood: Vec<f64>,
    /// [`TransitionModel::step_factors`] for the step length `leave_for` (recomputed when it
    /// changes).
    leave: Vec<f64>,
    /// Scratch of [`TransitionModel::predict_with`].
    masses: Vec<f64>,
    leave_for: f64,
    /// Small maps: the transition matrix for `leave_for`, dense, row i = from region i,
    /// rows `dense_stride` long (zero-padded for the SIMD kernel).
    dense_transitions: Vec<f64>,
    dense_stride: usize,
    kernels: Kernels,
    /// Learned per-frame transitions (replace the map-derived ones when present).
    learned_transitions: Option<Vec<Vec<(usize, f64)>>>,
    /// Learned ln P(landmark set | region) (joins soft evidence when present).
    visibility: Option<Vec<Vec<f64>>>,
}

/// Maps up to this many regions predict with a dense matrix (contiguous, vectorised rows).
const DENSE_PREDICT_MAX: usize = 256;

/// What one update did.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResult {
    /// PP's evidence (argmax tie set), if any.
    pub evidence: Option<Evidence>,
    /// The most probable region after the update.
    pub best: usize,
    /// True when the likelihood was unusable (all zero or not finite) and the prediction kept.
    pub likelihood_ignored: bool,
}

impl Filter {
    /// A filter over the mapped regions of `qmap`.
    pub fn new(qmap: &QualitativeMap, options: FilterOptions) -> Filter {
        let signatures: Vec<Vec<PairRelation>> = qmap
            .mapped_regions()
            .iter()
            .map(|r| r.signature.clone())
            .collect();
        Filter::with_graph(&RegionGraph::from_map(qmap), signatures, options)
    }

    /// A filter over any region graph; `signatures[i]` is region i's signature (may be empty
    /// for synthetic graphs, which then take likelihoods through [`Filter::update_likelihood`]).
    pub fn with_graph(
        graph: &RegionGraph,
        signatures: Vec<Vec<PairRelation>>,
        options: FilterOptions,
    ) -> Filter {
        let n = graph.len().max(1);
        let rules: Vec<Vec<Predicate>> = signatures.iter().map(|s| rule_of(s)).collect();
        Filter {
            image: ImageModel::new(graph, options.sigma),
            transitions: TransitionModel::new(graph, options.second_ring),
            confusion: ConfusionModel::from_neighbourhood(
                options.p_correct,
                options.confusion_decay,
            ),
            options,
            signatures,
            rule_set: RuleSet::new(rules.iter().map(Vec::as_slice)),
            rules,
            belief: vec![1.0 / n as f64; graph.len()],
            scratch: vec![0.0; padded_stride(graph.len())],
            likelihood: vec![0.0; graph.len()],
            leave: Vec::new(),
            masses: Vec::new(),
            leave_for: f64::NAN,
            dense_transitions: Vec::new(),
            dense_stride: padded_stride(graph.len()),
            kernels: Kernels::default(),
            learned_transitions: None,
            visibility: None,
        }
    }

    /// A filter over `qmap` using models learned from a labelled log: their relation
    /// confusion (soft evidence), landmark visibility (soft evidence) and region transitions.
    pub fn with_models(
        qmap: &QualitativeMap,
        options: FilterOptions,
        models: &LearnedModels,
    ) -> Result<Filter, ModelError> {
        models.check(qmap)?;
        let mut f = Filter::new(qmap, options);
        f.confusion = models.confusion.clone();
        f.learned_transitions = Some(models.transitions.clone());
        f.visibility = (!models.visibility.is_empty()).then(|| models.visibility.clone());
        Ok(f)
    }

    /// The options in force.
    pub fn options(&self) -> FilterOptions {
        self.options
    }

    /// The belief over regions (sums to 1).
    pub fn belief(&self) -> &[f64] {
        &self.belief
    }

    /// The most probable region (lowest index on ties).
    pub fn best(&self) -> usize {
        self.kernels.argmax(&self.belief)
    }

    /// Back to the uniform belief.
    pub fn reset(&mut self) {
        let n = self.belief.len().max(1) as f64;
        self.belief.fill(1.0 / n);
    }

    /// The rules compiled for PP ([`RuleSet::evidence`]).
    pub fn rule_set(&self) -> &RuleSet {
        &self.rule_set
    }

    /// The rules PP scores (`rules()[i]` for region i).
    pub fn rules(&self) -> &[Vec<Predicate>] {
        &self.rules
    }

    /// Prediction (Algorithm 1, line 6): `distance` is the odometry distance since the last
    /// step (m) if known; used only in [`MotionModel::Odometry`].
    pub fn predict(&mut self, distance: Option<f64>) {
        if let Some(rows) = &self.learned_transitions {
            let n = self.belief.len();
            let out = &mut self.scratch[..n];
            out.fill(0.0);
            for (row, &b) in rows.iter().zip(&self.belief) {
                for &(j, p) in row {
                    out[j] += b * p;
                }
            }
            self.normalise_scratch_into_belief();
            return;
        }
        self.prepare_transitions(distance);
        let n = self.belief.len();
        if self.dense_transitions.is_empty() {
            let out = &mut self.scratch[..n];
            self.transitions
                .predict_with(&self.belief, &self.leave, &mut self.masses, out);
            self.normalise_scratch_into_belief();
        } else if !self.kernels.predict(
            &self.dense_transitions,
            self.dense_stride,
            &mut self.belief,
            &mut self.scratch,
        ) {
            self.reset();
        }
    }

    /// The leave probabilities (and on small maps the dense matrix) for this step's length.
    fn prepare_transitions(&mut self, distance: Option<f64>) {
        let step = match (self.options.motion, distance) {
            (MotionModel::Odometry, Some(d)) if d.is_finite() && d >= 0.0 => d,
            _ => self.options.nominal_step,
        };
        if step == self.leave_for {
            return;
        }
        let n = self.belief.len();
        self.transitions.step_factors(step, &mut self.leave);
        self.leave_for = step;
        self.dense_transitions.clear();
        // A matrix pays off only when the step length repeats (nominal motion); with
        // odometry it changes every frame, and the sparse step is O(N·degree) anyway.
        if n <= DENSE_PREDICT_MAX && self.options.motion == MotionModel::Nominal {
            let stride = self.dense_stride;
            self.dense_transitions.resize(n * stride, 0.0);
            for (i, row) in self.dense_transitions.chunks_exact_mut(stride).enumerate() {
                self.transitions.row(i, &self.leave, &mut row[..n]);
            }
        }
    }

    /// One whole step: [`Filter::predict`] then [`Filter::update_with_evidence`], fused (the
    /// prediction never normalised on its own) when PP names one region and the image model
    /// is a table: the same result up to rounding.
    pub fn step(
        &mut self,
        distance: Option<f64>,
        observation: &Observation,
        evidence: Option<&Evidence>,
    ) -> StepResult {
        if self.options.evidence == EvidenceModel::Argmax
            && let Some(e) = evidence
            && let Some(applied) = self.fused_step(distance, &e.regions)
        {
            return StepResult {
                evidence: None,
                best: self.best(),
                likelihood_ignored: !applied,
            };
        }
        self.predict(distance);
        self.update_with_evidence(observation, evidence)
    }

    /// One whole step with PP's evidence (a tie set): [`Filter::predict`] then
    /// [`Filter::update_evidence`], fused as [`Filter::step`] is. False when the evidence was
    /// unusable.
    pub fn step_evidence(&mut self, distance: Option<f64>, evidence: &[usize]) -> bool {
        if let Some(applied) = self.fused_step(distance, evidence) {
            return applied;
        }
        self.predict(distance);
        self.update_evidence(evidence)
    }

    /// The fused step when it applies (one evidence region, a dense image model, the map's
    /// own transitions): whether the evidence was used. `None`: take the two-pass path.
    fn fused_step(&mut self, distance: Option<f64>, evidence: &[usize]) -> Option<bool> {
        let [e] = evidence else { return None };
        if self.learned_transitions.is_some() {
            return None;
        }
        self.prepare_transitions(distance);
        let likelihood = self.image.dense_likelihood(*e)?;
        let fused = if self.dense_transitions.is_empty() {
            // The sparse prediction into scratch, then the update from it: the belief is
            // written once, never normalised in between.
            let n = self.belief.len();
            let predicted = &mut self.scratch[..n];
            self.transitions
                .predict_with(&self.belief, &self.leave, &mut self.masses, predicted);
            self.kernels.step_predicted(
                predicted,
                &mut self.belief,
                likelihood,
                self.options.recovery,
            )
        } else {
            self.kernels.step(
                &self.dense_transitions,
                self.dense_stride,
                &mut self.belief,
                &mut self.scratch,
                likelihood,
                self.options.recovery,
            )
        };
        match fused {
            Fused::Applied => Some(true),
            Fused::Rejected => Some(false),
            Fused::PredictionFailed => {
                self.reset();
                Some(self.apply_evidence_and_mix(evidence))
            }
        }
    }

    /// Measurement update (Algorithm 1, lines 3–5) with one frame's observation. No observed
    /// pair: no evidence, the belief stays the prediction.
    pub fn update(&mut self, observation: &Observation) -> StepResult {
        let evidence = self.rule_set.evidence(observation);
        let mut step = self.update_with_evidence(observation, evidence.as_ref());
        step.evidence = evidence;
        step
    }

    /// [`Filter::update`] with PP's evidence already computed for `observation` (by
    /// [`perceptual_procedure`](crate::pp::perceptual_procedure) over [`Filter::rules`]), so several filters over one map share
    /// one PP run.
    /// The returned [`StepResult::evidence`] is `None`: the caller holds it.
    pub fn update_with_evidence(
        &mut self,
        observation: &Observation,
        evidence: Option<&Evidence>,
    ) -> StepResult {
        let mut ignored = false;
        match self.options.evidence {
            EvidenceModel::Argmax => match evidence {
                Some(e) => ignored = !self.apply_evidence_and_mix(&e.regions),
                None => self.mix_recovery(),
            },
            EvidenceModel::Soft => {
                // Which landmarks were seen says something even when no pair was.
                let informative = observation.has_pairs() || self.visibility.is_some();
                if informative && self.signatures.len() == self.belief.len() {
                    let mut l = std::mem::take(&mut self.likelihood);
                    let lls: Vec<f64> = self
                        .signatures
                        .iter()
                        .enumerate()
                        .map(|(i, s)| {
                            let seen = self.visibility.as_ref().map_or(0.0, |v| {
                                v[i].get(observation.seen_mask as usize)
                                    .copied()
                                    .unwrap_or(0.0)
                            });
                            self.confusion.log_likelihood(s, observation) + seen
                        })
                        .collect();
                    let max = lls.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    for (o, ll) in l.iter_mut().zip(&lls) {
                        *o = (ll - max).exp();
                    }
                    ignored = !self.apply(&l);
                    self.likelihood = l;
                }
                self.mix_recovery();
            }
        }
        StepResult {
            evidence: None,
            best: self.best(),
            likelihood_ignored: ignored,
        }
    }

    /// Measurement update with PP's evidence (a tie set of regions) through the image model:
    /// Algorithm 1, line 4. Returns false when the evidence was unusable.
    pub fn update_evidence(&mut self, evidence: &[usize]) -> bool {
        self.apply_evidence_and_mix(evidence)
    }

    /// The image-model update, then the recovery mix, in one kernel.
    fn apply_evidence_and_mix(&mut self, evidence: &[usize]) -> bool {
        let recovery = self.options.recovery;
        if let [e] = evidence
            && let Some(l) = self.image.dense_likelihood(*e)
        {
            return self
                .kernels
                .update(&mut self.belief, &mut self.scratch, l, recovery);
        }
        self.image.likelihood(evidence, &mut self.likelihood);
        self.kernels.update(
            &mut self.belief,
            &mut self.scratch,
            &self.likelihood,
            recovery,
        )
    }

    /// The transition model (benchmarks, exports).
    pub fn transitions(&self) -> &TransitionModel {
        &self.transitions
    }

    /// The likelihood the image model gives evidence `evidence` (benchmarks, exports).
    pub fn evidence_likelihood(&self, evidence: &[usize]) -> Vec<f64> {
        let mut l = vec![0.0; self.belief.len()];
        self.image.likelihood(evidence, &mut l);
        l
    }

    /// Measurement update with a likelihood given directly (one value per region). Values
    /// that are negative or not finite count as 0; an all-zero likelihood is ignored.
    pub fn update_likelihood(&mut self, likelihood: &[f64]) -> bool {
        let applied = self.apply(likelihood);
        self.mix_recovery();
        applied
    }

    fn apply(&mut self, likelihood: &[f64]) -> bool {
        let clean = |l: f64| if l.is_finite() && l > 0.0 { l } else { 0.0 };
        // Scale by the largest value first so neither products nor sums overflow.
        let max = likelihood.iter().copied().map(clean).fold(0.0, f64::max);
        if max <= 0.0 || likelihood.len() != self.belief.len() {
            return false;
        }
        let scale = 1.0 / max;
        let mut total = 0.0;
        for (s, (&b, &l)) in self
            .scratch
            .iter_mut()
            .zip(self.belief.iter().zip(likelihood))
        {
            *s = b * (clean(l) * scale);
            total += *s;
        }
        // A posterior that underflows says the evidence contradicts everything we believe:
        // keep the prediction rather than divide by (almost) nothing.
        if !(total.is_finite() && total > 1e-250) {
            return false;
        }
        let inv = 1.0 / total;
        for (b, s) in self.belief.iter_mut().zip(&self.scratch) {
            *b = s * inv;
        }
        true
    }

    fn mix_recovery(&mut self) {
        crate::dense::mix(&mut self.belief, self.options.recovery);
    }

    /// The prediction left in `scratch` normalised into the belief (no copy first), or the
    /// uniform belief when it sums to nothing.
    fn normalise_scratch_into_belief(&mut self) {
        let predicted = &self.scratch[..self.belief.len()];
        let total = self.kernels.sum(predicted);
        if total.is_finite() && total > 0.0 {
            let inv = 1.0 / total;
            for (b, &p) in self.belief.iter_mut().zip(predicted) {
                *b = p * inv;
            }
        } else {
            self.reset();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::chain;

    #[test]
    fn hand_computed_step_on_three_regions() {
        let opts = FilterOptions {
            second_ring: 0.0,
            nominal_step: 0.5,
            ..FilterOptions::default()
        };
        let mut f = Filter::with_graph(&chain(), vec![Vec::new(); 3], opts);
        assert_eq!(f.belief(), &[1.0 / 3.0; 3]);
        // Update with likelihood (0.5, 0.25, 0.25): posterior ∝ (0.5, 0.25, 0.25).
        assert!(f.update_likelihood(&[0.5, 0.25, 0.25]));
        assert!((f.belief()[0] - 0.5).abs() < 1e-12 && (f.belief()[1] - 0.25).abs() < 1e-12);
        // Predict 0.5 m: A keeps e^(−0.5/π) of its mass, passes the rest to B; B passes
        // (1 − e^(−0.25/π))/2 to each side; C passes to B.
        f.predict(None);
        let (la, lb) = (
            1.0 - (-0.5 / std::f64::consts::PI).exp(),
            1.0 - (-0.25 / std::f64::consts::PI).exp(),
        );
        let want = [
            0.5 * (1.0 - la) + 0.25 * lb / 2.0,
            0.25 * (1.0 - lb) + 0.5 * la + 0.25 * la,
            0.25 * (1.0 - la) + 0.25 * lb / 2.0,
        ];
        for (b, w) in f.belief().iter().zip(want) {
            assert!((b - w).abs() < 1e-12, "{:?} vs {want:?}", f.belief());
        }
        assert_eq!(f.best(), 0);
    }

    #[test]
    fn all_zero_likelihood_is_ignored() {
        let mut f = Filter::with_graph(&chain(), vec![Vec::new(); 3], FilterOptions::default());
        assert!(!f.update_likelihood(&[0.0, f64::NAN, -1.0]));
        assert_eq!(f.belief(), &[1.0 / 3.0; 3]);
    }
}
