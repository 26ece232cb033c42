//! `pqs simulate MAP -o log.mcap`: record a log of the paper's robot on a map.

use std::io::{Seek, Write};

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use pqs_cli::log::LogWriter;
use pqs_cli::sim::motion::Trajectory;
use pqs_cli::sim::{SimOptions, SimSummary, simulate};
use roc_core::QualitativeMap;

use super::output::AtomicFile;
use crate::cli::SimulateArgs;
use crate::map_load::load_qualitative_map;

/// The library string written into logs.
pub const LIBRARY: &str = concat!("pqs ", env!("CARGO_PKG_VERSION"));

/// A progress bar over the share of frames simulated; drawn only on a terminal.
fn frame_progress() -> ProgressBar {
    let bar = ProgressBar::new(1000);
    bar.set_style(
        ProgressStyle::with_template("{spinner} simulate [{bar:30}] {percent}% eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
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

/// The summary line of a simulation.
pub fn summary_text(s: &SimSummary) -> String {
    let pct = |c: u64| 100.0 * c as f64 / s.frames.max(1) as f64;
    format!(
        "{} frames, landmarks per frame 0/1/2/3+: {:.1}/{:.1}/{:.1}/{:.1} %, {} messages",
        s.frames,
        pct(s.objects[0]),
        pct(s.objects[1]),
        pct(s.objects[2]),
        pct(s.objects[3]),
        s.messages
    )
}

/// Runs `pqs simulate`.
pub fn run(args: SimulateArgs) -> Result<()> {
    if !(args.duration.is_finite() && args.duration >= 0.0) {
        bail!("--duration must be a non-negative number of seconds");
    }
    if !(args.people_per_minute.is_finite() && args.people_per_minute >= 0.0) {
        bail!("--people-per-minute must be non-negative");
    }
    let qmap = load_qualitative_map(&args.map, args.resolution)?;
    let trajectory = match &args.trajectory {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            Some(Trajectory::parse(&text).with_context(|| path.display().to_string())?)
        }
        None => None,
    };
    let mut options = SimOptions {
        seed: args.seed,
        runs: args.runs,
        duration: args.duration,
        trajectory,
        ..SimOptions::default()
    };
    options.people.per_minute = args.people_per_minute;
    if let Some([lo, hi]) = args.loop_radius {
        if !(lo > 0.0 && hi >= lo) {
            bail!("--loop-radius MIN,MAX needs 0 < MIN <= MAX");
        }
        options.drive.radius = (lo, hi);
    }
    for (value, name) in [
        (args.miss_rate, "--miss-rate"),
        (args.min_visible, "--min-visible"),
    ] {
        if value.is_some_and(|v| !(0.0..=1.0).contains(&v)) {
            bail!("{name} must be in [0, 1]");
        }
    }
    if let Some(v) = args.miss_rate {
        options.noise.miss_rate = v;
    }
    if let Some(v) = args.min_visible {
        options.noise.min_visible_fraction = v;
    }
    if let Some(v) = args.veer_deg {
        if !(v.is_finite() && v >= 0.0) {
            bail!("--veer-deg must be non-negative");
        }
        options.drive.veer_sigma = v.to_radians();
    }
    let mut out = AtomicFile::create(&args.output)?;
    let (_, summary) = simulate_to(&qmap, &options, out.file())?;
    out.commit()?;
    let size = std::fs::metadata(&args.output)
        .map(|m| m.len())
        .unwrap_or(0);
    println!(
        "wrote {}: {}, {:.1} MB",
        args.output.display(),
        summary_text(&summary),
        size as f64 / 1e6
    );
    Ok(())
}
