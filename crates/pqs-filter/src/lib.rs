//! # pqs-filter: perception, PP and the PQS filter
//!
//! The probabilistic half of Santos et al. (JETAI 2016), §6, over a [`roc_core::QualitativeMap`].
//! No I/O. This crate is being built (issue: the filter); for now it exposes the map type it
//! will consume.

pub use roc_core::QualitativeMap;
