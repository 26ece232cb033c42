//! One mode's estimator: a Bayes filter over regions, or particles on the map.

use pqs_filter::models::ConfusionModel;
use pqs_filter::pp::Evidence;
use pqs_filter::{
    Filter, FilterOptions, LearnedModels, Mode, Observation, ParticleFilter, ParticleOptions,
};
use roc_core::QualitativeMap;

use crate::EngineError;

/// One mode's estimator: a Bayes filter over regions, or particles on the map.
#[derive(Debug, Clone)]
pub enum Tracker {
    /// A Bayes filter over the mapped regions.
    Regions(Box<Filter>),
    /// The metric particle tracker.
    Particles(Box<ParticleFilter>),
}

impl Tracker {
    /// The estimator of mode `mode` on `qmap` with filter options `options` (the mode's own
    /// in a replay); `models` are used by the modes that use them, and the learned mode needs
    /// them.
    pub fn for_mode(
        qmap: &QualitativeMap,
        mode: Mode,
        options: FilterOptions,
        models: Option<&LearnedModels>,
    ) -> Result<Tracker, EngineError> {
        if mode.is_metric() {
            let confusion =
                ConfusionModel::from_neighbourhood(options.p_correct, options.confusion_decay);
            let models = models.filter(|_| mode.uses_models());
            if let Some(models) = models {
                models.check(qmap)?;
            }
            return Ok(Tracker::Particles(Box::new(ParticleFilter::new(
                qmap,
                ParticleOptions::default(),
                confusion,
                models,
            ))));
        }
        let filter = match (models, mode.uses_models()) {
            (Some(models), true) => Filter::with_models(qmap, options, models)?,
            (None, true) if mode == Mode::Learned => {
                return Err(EngineError::NoModels { mode: mode.name() });
            }
            _ => Filter::new(qmap, options),
        };
        Ok(Tracker::Regions(Box::new(filter)))
    }

    /// Back to the prior.
    pub fn reset(&mut self) {
        match self {
            Tracker::Regions(f) => f.reset(),
            Tracker::Particles(p) => p.reset(),
        }
    }

    /// The belief over the mapped regions.
    pub fn belief(&self) -> &[f64] {
        match self {
            Tracker::Regions(f) => f.belief(),
            Tracker::Particles(p) => p.belief(),
        }
    }

    /// The most probable region.
    pub fn best(&self) -> usize {
        match self {
            Tracker::Regions(f) => f.best(),
            Tracker::Particles(p) => p.best(),
        }
    }

    /// Prediction with the odometry `(distance, turn)` since the last frame.
    pub fn predict(&mut self, motion: Option<(f64, f64)>) {
        match self {
            Tracker::Regions(f) => f.predict(motion.map(|(d, _)| d)),
            Tracker::Particles(p) => p.predict(motion),
        }
    }

    /// The measurement update with a frame's observation and PP's evidence for it; the most
    /// probable region after it.
    pub fn update(&mut self, observation: &Observation, evidence: &Option<Evidence>) -> usize {
        match self {
            Tracker::Regions(f) => f.update_with_evidence(observation, evidence.as_ref()).best,
            Tracker::Particles(p) => p.update(observation),
        }
    }

    /// Prediction with the odometry `(distance, turn)` since the last frame, then the update.
    pub fn step(
        &mut self,
        predict: bool,
        motion: Option<(f64, f64)>,
        observation: &Observation,
        evidence: &Option<Evidence>,
    ) -> usize {
        match self {
            // One fused pass on small maps (the same result as the two calls, up to rounding).
            Tracker::Regions(f) if predict => {
                f.step(motion.map(|(d, _)| d), observation, evidence.as_ref())
                    .best
            }
            _ => {
                if predict {
                    self.predict(motion);
                }
                self.update(observation, evidence)
            }
        }
    }
}
