//! Perception, PP and the estimators of one or more modes: the wiring every front end shares
//! (the log replay and the live node through [`crate::Localizer`], Python's `Filter` directly).

use std::sync::Arc;

use pqs_filter::perception::{Perceiver, PerceptionWarnings};
use pqs_filter::pp::{Evidence, RuleSet, view_rules};
use pqs_filter::{Detection, LearnedModels, Mode, Observation};
use roc_core::QualitativeMap;
use roc_core::camera::Intrinsics;

use crate::{EngineError, Tracker};

/// Perception, PP's rules and one estimator per mode, over one map.
#[derive(Debug, Clone)]
pub struct Estimators {
    qmap: Arc<QualitativeMap>,
    perceiver: Perceiver,
    /// The rules PP scores (shared by every mode), compiled.
    rules: RuleSet,
    /// PP over view rules (`pp-view`), when the models say which pairs each region sees.
    view_rules: Option<RuleSet>,
    trackers: Vec<Tracker>,
}

/// What one observation gave: PP's evidence and each estimator's most probable region.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// PP's tie set over the map's rules (`None`: no rule fits).
    pub evidence: Option<Evidence>,
    /// PP's tie set over the view rules; `None` when there are no view rules.
    pub view_evidence: Option<Option<Evidence>>,
    /// Each estimator's most probable region after the step, in mode order.
    pub outputs: Vec<usize>,
}

impl Estimators {
    /// The estimators `trackers` on `qmap`, with the camera of the map and PP over the map's
    /// rules (no view rules).
    pub fn new(qmap: Arc<QualitativeMap>, trackers: Vec<Tracker>) -> Estimators {
        let perceiver = Perceiver::new(qmap.map(), Intrinsics::from_camera(&qmap.map().camera));
        let rules = RuleSet::from_map(&qmap);
        Estimators {
            qmap,
            perceiver,
            rules,
            view_rules: None,
            trackers,
        }
    }

    /// One estimator per mode, each with its mode's options for the map's relations; `models`
    /// go to the modes that use them (the learned mode needs them) and, when they list the
    /// pairs each region's camera saw, give PP over view rules too.
    pub fn for_modes(
        qmap: Arc<QualitativeMap>,
        modes: &[Mode],
        models: Option<&LearnedModels>,
    ) -> Result<Estimators, EngineError> {
        let trackers = modes
            .iter()
            .map(|&m| Tracker::for_mode(&qmap, m, m.options_for(qmap.relations()), models))
            .collect::<Result<Vec<_>, _>>()?;
        // View rules from models that fit the map; none when they are the map's rules
        // (observable rules often hold only what is seen).
        let view_rules = models
            .filter(|m| !m.view_pairs.is_empty() && m.check(&qmap).is_ok())
            .and_then(|m| {
                let predicates: Vec<Vec<roc_core::Predicate>> = qmap
                    .mapped_regions()
                    .iter()
                    .map(|r| r.predicates())
                    .collect();
                let view = view_rules(&predicates, &m.view_pairs);
                (view != predicates).then(|| RuleSet::new(view.iter().map(Vec::as_slice)))
            });
        let mut estimators = Estimators::new(qmap, trackers);
        estimators.view_rules = view_rules;
        Ok(estimators)
    }

    /// The map.
    pub fn qmap(&self) -> &Arc<QualitativeMap> {
        &self.qmap
    }

    /// The estimators, in mode order.
    pub fn trackers(&self) -> &[Tracker] {
        &self.trackers
    }

    /// Whether PP also runs over view rules (`pp-view`).
    pub fn has_view_rules(&self) -> bool {
        self.view_rules.is_some()
    }

    /// The camera's intrinsics from now on (a camera info message).
    pub fn set_intrinsics(&mut self, k: Intrinsics) {
        self.perceiver.set_intrinsics(k);
    }

    /// The observation one frame's detections give; advances perception's memory of totally
    /// occluded landmarks.
    pub fn perceive(&mut self, detections: &[Detection]) -> Observation {
        self.perceiver.perceive(detections)
    }

    /// Detections skipped by perception so far (unknown id, bad box, …).
    pub fn warnings(&self) -> PerceptionWarnings {
        self.perceiver.warnings()
    }

    /// PP's evidence for `observation` (over the map's rules).
    pub fn evidence(&self, observation: &Observation) -> Option<Evidence> {
        self.rules.evidence(observation)
    }

    /// Every estimator's prediction with the odometry `(distance m, turn rad)` since the last
    /// frame (`None`: a nominal step).
    pub fn predict(&mut self, motion: Option<(f64, f64)>) {
        for t in &mut self.trackers {
            t.predict(motion);
        }
    }

    /// One frame: when `predict`, each estimator's prediction with `motion`, then the update
    /// with `observation` and PP's evidence for it (one PP run serves every estimator: they
    /// share the map's rules).
    pub fn step(
        &mut self,
        predict: bool,
        motion: Option<(f64, f64)>,
        observation: &Observation,
    ) -> Step {
        let evidence = self.rules.evidence(observation);
        let view_evidence = self.view_rules.as_ref().map(|r| r.evidence(observation));
        let outputs = self
            .trackers
            .iter_mut()
            .map(|t| t.step(predict, motion, observation, &evidence))
            .collect();
        Step {
            evidence,
            view_evidence,
            outputs,
        }
    }

    /// Back to the prior: every estimator restarts, perception forgets its memory.
    pub fn reset(&mut self) {
        for t in &mut self.trackers {
            t.reset();
        }
        self.perceiver.clear_memory();
    }
}
