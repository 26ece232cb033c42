//! The error type of the engine.

use thiserror::Error;

/// What can go wrong setting up or running the engine.
#[derive(Debug, Error)]
pub enum EngineError {
    /// Learned models that do not fit the map.
    #[error(transparent)]
    Models(#[from] pqs_filter::ModelError),
    /// A mode that needs learned models, and none were given.
    #[error("the {mode} mode needs models: fit them with `pqs fit` and pass --models")]
    NoModels {
        /// The mode's name.
        mode: &'static str,
    },
    /// A map none of whose regions holds the robot: there is nothing to localise on.
    #[error(
        "the map has no mapped region (all {regions} of its regions are too thin for the robot{hint})"
    )]
    NoMappedRegion {
        /// Regions derived, every one negligible.
        regions: usize,
        /// Advice when the relations are the cause.
        hint: &'static str,
    },
}
