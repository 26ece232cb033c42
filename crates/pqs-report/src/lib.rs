//! # pqs-report: PQS's results laid out for people
//!
//! The compute crates give data (`pqs_filter::evaluation::Report`, `roc_core::QualitativeMap`);
//! this crate lays it out: the paper's Tables 1–3 and a summary as aligned text
//! ([`ReportText`]), the tables as CSV ([`ReportCsv`]), a confusion matrix as an SVG heat map
//! ([`ReportSvg`]), a report over seeds as text ([`SeedsText`]) and the map with its regions
//! as SVG ([`map_svg`]). Bring a trait into scope to call its methods on a report.

mod csv;
mod heatmap;
pub mod map_svg;
mod seeds;
mod tables;

pub use csv::ReportCsv;
pub use heatmap::ReportSvg;
pub use seeds::SeedsText;
pub use tables::ReportText;
