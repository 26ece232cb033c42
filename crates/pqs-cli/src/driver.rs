//! Simulating with a progress bar, and the summary line of a simulation.

use std::io::{Seek, Write};

use anyhow::Result;
use indicatif::ProgressBar;
use roc_core::QualitativeMap;

use pqs_log::progress::frame_progress;
use pqs_log::{LIBRARY, LogWriter};
use pqs_sim::sink::SimSink;
use pqs_sim::{SimOptions, SimSummary, simulate, simulate_into};

/// Simulates onto `w`, with a progress bar.
pub fn simulate_to<W: Write + Seek>(
    qmap: &QualitativeMap,
    options: &SimOptions,
    w: W,
) -> Result<(W, SimSummary)> {
    simulate_with(qmap, options, w, frame_progress())
}

/// Simulates onto `w`, showing progress on `bar` (a hidden bar shows none).
pub fn simulate_with<W: Write + Seek>(
    qmap: &QualitativeMap,
    options: &SimOptions,
    w: W,
    bar: ProgressBar,
) -> Result<(W, SimSummary)> {
    let writer = LogWriter::new(w, LIBRARY)?;
    let result = simulate(qmap, options, writer, |share| {
        bar.set_position((share * 1000.0) as u64)
    })?;
    bar.finish_and_clear();
    Ok(result)
}

/// Simulates into `sink` (a log, a localiser or both), with a progress bar.
pub fn simulate_into_sink(
    qmap: &QualitativeMap,
    options: &SimOptions,
    sink: &mut impl SimSink,
) -> Result<SimSummary> {
    let bar = frame_progress();
    let summary = simulate_into(qmap, options, sink, |share| {
        bar.set_position((share * 1000.0) as u64)
    })?;
    bar.finish_and_clear();
    Ok(summary)
}

/// The summary line of a simulation.
pub fn summary_text(s: &SimSummary) -> String {
    let pct = |c: u64| 100.0 * c as f64 / s.frames.max(1) as f64;
    format!(
        "{} frames, landmarks per frame 0/1/2/3+: {:.1}/{:.1}/{:.1}/{:.1} %, {} messages, visited {} of {} mapped regions{}",
        s.frames,
        pct(s.objects[0]),
        pct(s.objects[1]),
        pct(s.objects[2]),
        pct(s.objects[3]),
        s.messages,
        s.regions_visited,
        s.regions_mapped,
        match (s.route_length, s.regions_unreachable) {
            (Some(len), Some(0)) => format!(" (tour lap {len:.0} m)"),
            (Some(len), Some(n)) => format!(" (tour lap {len:.0} m; {n} too tight for it)"),
            _ => String::new(),
        }
    )
}
