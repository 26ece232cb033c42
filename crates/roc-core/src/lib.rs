//! # roc-core: the Region Occlusion Calculus over box footprints
//!
//! Geometry and the calculus of Santos et al., *Probabilistic self-localisation on a
//! qualitative map based on occlusions* (JETAI 2016), §3–5: landmark footprints
//! ([`Footprint`]), the lines of sight of each pair ([`lines_of_sight()`]), the relations a
//! viewpoint sees ([`observe`]: 8 ROC names over the 14 relations of the convex subset,
//! Left/Right/NonLeftRight, Closer/Further/NonCloserFurther), the ROC conceptual
//! neighbourhood ([`neighbourhood`]) and the qualitative map derived automatically from the
//! footprints ([`QualitativeMap`]): the paper drew its 28 regions by hand.
//!
//! No I/O beyond parsing a map text ([`Map::from_toml`]).
//!
//! ## How regions are derived, and the error
//!
//! Relations at a point are computed exactly (analytically, from the footprint vertices).
//! Regions are derived by *sampling* them at the centres of a square grid of side
//! `h` = [`DeriveOptions::resolution`] (default 0.05 m) over the map's bounds, then taking
//! 4-connected components of equal signature. Consequently:
//!
//! - **Boundaries** are placed to within one cell (≤ `h·√2` from the true curve); a region's
//!   outline is the traced cell boundary, simplified with a tolerance of `0.75·h`.
//! - **Area** of a region is its cell count × `h²`: the error is at most its perimeter × `h`
//!   (typically far less, since errors on either side of a boundary cancel). Region areas
//!   plus cells inside footprints sum to the bounds' area exactly; footprint cell areas
//!   differ from the true footprint area by at most the footprint perimeter × `h`.
//! - **Centroid**: the mean of cell centres, within about `h` of the true area centroid.
//! - **Mapped or negligible**: the inscribed radius is measured by an exact Euclidean
//!   distance transform on the grid, to within `h`; a region is mapped when it is ≥ the
//!   robot radius.
//! - **Slivers** thinner than a cell (the tolerance bands of EC, TPP, TPPI, EQ, NonLeftRight
//!   and NonCloserFurther near the landmarks, which are `2·τ·d` wide at distance `d`) are
//!   sampled into fragments or missed; they are all negligible, and [`QualitativeMap::locate`]
//!   answers [`Location::Negligible`] for points in them, never a wrong region: it checks the
//!   exact signature of the point against the regions of the cells around it.
//! - **Blocks**: the grid is sampled in blocks of up to 8×8 cells; a block clear of every
//!   footprint whose perimeter cells all share one signature takes it inside without sampling.
//!   A feature missed that way lies strictly inside the block, narrower than
//!   `(block − 2)·h`, which the block size keeps below the robot's diameter: only negligible
//!   features can be missed, never a mapped region.
//! - **Neighbours**: two mapped regions are neighbours when their cells touch once every
//!   negligible cell is given to its nearest mapped region (so regions that meet only through
//!   slivers are neighbours too); the shared length is counted in cell edges.
//!
//! Derivation costs O(cells × pairs); see the `derive` benchmark.
//!
//! ## Observable regions
//!
//! With [`RelationModel::Observable`] (`perception.relations = "observable"`) a pair's
//! relations enter a point's signature only where the pair is co-observable
//! ([`observable::co_observable`]: both centroids within `camera.max_range`, the union of the
//! images within one `camera.hfov_deg`); a flag says whether any landmark is in range, so
//! "nothing in range" is a region of its own. Only landmarks within range are imaged at a
//! cell, so a cell costs O(n + k²) for k landmarks in range. Components that cannot hold
//! the robot disc are absorbed, in rounds, into the neighbour they share the longest
//! boundary with, and the disc test runs again on what they merged into; their relations
//! become alternatives of the absorbing region's rule ([`PairRule`]). Every free cell ends in
//! a mapped region. The default range, 8 m, is the smallest at which every shipped map keeps
//! at least three mapped regions per landmark (the survey example
//! `observable_survey` prints the table behind that choice).
//!
//! ## Frames and units
//! World frame x east, y north; metres and radians in the API, degrees only in map files.

pub mod angle;
pub mod camera;
pub mod derive;
pub mod error;
pub mod footprint;
pub mod info;
pub mod lines_of_sight;
pub mod map;
pub mod neighbourhood;
pub mod observable;
pub mod qmap;
pub mod raster;
pub mod relation;
pub mod rule;
pub mod spec;
pub mod synthetic;
pub mod viewpoint;

pub use derive::DeriveError;
pub use error::MapError;
pub use footprint::{AngularImage, Footprint};
pub use lines_of_sight::{LineKind, LineOfSight, lines_of_sight};
pub use map::{Bounds, Camera, Landmark, Map, Tolerances};
pub use observable::{ObservableView, co_observable, observe_observable};
pub use qmap::{Coverage, DeriveOptions, Location, Neighbour, QualitativeMap, Region};
pub use relation::{
    Depth, Member, Occlusion, PairRelation, Predicate, Rcc8, RocName, SLOTS_PER_PAIR, Side, rule_of,
};
pub use rule::{PairRule, predicates_of};
pub use spec::RelationModel;
pub use viewpoint::{View, observe, visible_fractions};

/// The paper's experiment map (three boxes), compiled into the crate.
pub const THREE_BOXES_TOML: &str = include_str!("../../../maps/three_boxes.toml");
