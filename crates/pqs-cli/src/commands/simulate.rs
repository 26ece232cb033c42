//! `pqs simulate MAP -o log.mcap`: record a log of the paper's robot on a map.

use std::io::{Seek, Write};

use anyhow::Result;
use pqs_log::files::{AtomicFile, load_qualitative_map};
use pqs_log::progress::frame_progress;
use pqs_log::{LIBRARY, LogWriter};
use pqs_sim::flags::{check_route, check_sim_rates, sim_options};
use pqs_sim::render::ImageOptions;
use pqs_sim::sink::SimSink;
use pqs_sim::{SimOptions, SimSummary, simulate, simulate_into};
use roc_core::QualitativeMap;

use crate::cli::SimulateArgs;
use crate::stdout::outln;

/// Runs `pqs simulate`.
pub fn run(args: SimulateArgs) -> Result<()> {
    check_sim_rates(&args.sim)?;
    let qmap = load_qualitative_map(&args.map, args.derive())?;
    let mut options = sim_options(&args.sim)?;
    check_route(&qmap, &options)?;
    if qmap.mapped_regions().is_empty() {
        // The log is still one of detections, to replay on another map; but nothing of it can
        // be scored here.
        eprintln!(
            "warning: {}: no mapped region under {} relations (all {} regions are too thin for \
             the robot)",
            args.map.display(),
            qmap.relations(),
            qmap.regions().len(),
        );
    }
    if args.no_depth {
        options.noise.max_depth = 0.0;
    }
    if args.images {
        if !(args.image_rate.is_finite() && args.image_rate > 0.0) {
            anyhow::bail!("--image-rate must be a positive number of Hz");
        }
        // Images come with every k-th detection frame: 45 Hz was quietly 30, 7 Hz 7.5.
        let every = (options.detection_hz / args.image_rate).round().max(1.0);
        let rate = options.detection_hz / every;
        if (rate - args.image_rate).abs() > 1e-9 * rate {
            eprintln!(
                "warning: --image-rate {} Hz: images come with one detection frame in {every}, so at {rate} Hz",
                args.image_rate
            );
        }
        options.images = Some(ImageOptions {
            rate_hz: args.image_rate,
            // Without depth the camera is a colour one: an all-zero depth topic would be
            // segmented as an RGB-D camera that sees nothing.
            depth: !args.no_depth,
            ..ImageOptions::default()
        });
    }
    let mut out = AtomicFile::create(&args.output)?;
    let (_, summary) = simulate_to(&qmap, &options, out.file())?;
    out.commit()?;
    // The simulator drives the loops when it cannot plan a tour (no mapped region to visit).
    if options.route == pqs_sim::RouteKind::Tour
        && options.trajectory.is_none()
        && summary.route_length.is_none()
    {
        eprintln!(
            "warning: {}: no tour to plan through its mapped regions: the robot drives the loops instead of the tour",
            args.map.display()
        );
    }
    if summary.frames_off_map > 0 {
        eprintln!(
            "warning: the robot was inside a landmark or outside the bounds in {} of {} frames: they cannot be scored",
            summary.frames_off_map, summary.frames
        );
    }
    let size = std::fs::metadata(&args.output)
        .map(|m| m.len())
        .unwrap_or(0);
    outln!(
        "wrote {}: {}, {:.1} MB",
        args.output.display(),
        summary_text(&summary),
        size as f64 / 1e6
    )?;
    Ok(())
}

/// Simulates onto `w`, with a progress bar.
pub fn simulate_to<W: Write + Seek>(
    qmap: &QualitativeMap,
    options: &SimOptions,
    w: W,
) -> Result<(W, SimSummary)> {
    let bar = frame_progress();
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
