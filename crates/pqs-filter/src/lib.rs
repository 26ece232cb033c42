//! # pqs-filter: perception, PP and the PQS filter
//!
//! The probabilistic half of Santos et al. (JETAI 2016), §6, over a [`roc_core::QualitativeMap`]:
//! [`pp`] scores every region's rule (Algorithm 2), [`Filter`] is the Bayes filter of
//! Algorithm 1 with the paper's models and better ones ([`Mode`]), and [`evaluation`] computes
//! the paper's tables. No I/O: it takes detections and a map and returns beliefs and tables.

mod dense;
pub mod detection;
pub mod evaluation;
pub mod filter;
pub mod graph;
pub mod learned;
pub mod models;
pub mod observation;
pub mod particle;
pub mod perception;
pub mod pp;
mod visibility;

pub use detection::{Detection, PixelBox};
pub use filter::{
    EvidenceModel, Filter, FilterOptions, InvalidOption, Mode, MotionModel, StepResult,
    UnknownName, image_sigma,
};
pub use graph::RegionGraph;
pub use learned::{FitOptions, LearnedModels, ModelError, ModelFitter};
pub use observation::{LandmarkView, Observation, PairObservation};
pub use particle::{MetricCues, ParticleFilter, ParticleOptions, RegionAnswer};
pub use roc_core::QualitativeMap;
