//! What the `pqs` commands and the Python bindings share beyond the replay and the simulator
//! themselves: streaming a log through a [`Replay`], choosing modes, loading models, the
//! simulator's options from its flags, progress bars, and error messages as the CLI prints
//! them.

use std::fs::File;
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use pqs_filter::evaluation::Report;
use pqs_filter::{LearnedModels, Mode};
use roc_core::QualitativeMap;

use crate::LogError;
use crate::log::{LogReader, LogRecord, LogWriter};
use crate::replay::{Frame, Replay};
use crate::sim::motion::Trajectory;
use crate::sim::sink::SimSink;
use crate::sim::{RouteKind, SimOptions, SimSummary, simulate, simulate_into};

/// An error as one line: the chain of causes, outermost first (what `pqs` prints after
/// `error: `).
pub fn error_text(e: &anyhow::Error) -> String {
    let msg: Vec<String> = e.chain().map(|c| c.to_string()).collect();
    msg.join(": ")
}

/// The modes to run for a chosen one: paper mode first, then `chosen`; `None` chooses every
/// mode (the learned one only when there are models).
pub fn modes_of(chosen: Option<Mode>, have_models: bool) -> Vec<Mode> {
    match chosen {
        None => Mode::ALL
            .into_iter()
            .filter(|m| have_models || *m != Mode::Learned)
            .collect(),
        Some(Mode::Paper) => vec![Mode::Paper],
        Some(mode) => vec![Mode::Paper, mode],
    }
}

/// A progress bar over `total` bytes on stderr; drawn only on a terminal.
pub fn byte_progress(total: u64) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {msg} [{bar:30}] {bytes}/{total_bytes} {bytes_per_sec} eta {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar
}

/// Streams `source` through `replay`, calling `sink` with every record and the frame it gave.
/// A fault in the log ends the stream and is returned as `Ok(Some(error))`; a fault of the sink
/// is an `Err`.
pub fn drive<R: Read>(
    source: R,
    replay: &mut Replay,
    progress: &ProgressBar,
    mut sink: impl FnMut(&Replay, &LogRecord<'_>, Option<&Frame>) -> Result<()>,
) -> Result<Option<LogError>> {
    let mut reader = LogReader::new(source);
    let mut last_tick = 0u64;
    // The first fault of the log (ends the walk, reported) or of the sink (an error).
    let mut log_fault: Option<LogError> = None;
    let mut sink_fault: Option<anyhow::Error> = None;
    let walked = reader.visit(|record, bytes_read| {
        let frame = match replay.feed(&record) {
            Ok(f) => f,
            Err(e) => {
                log_fault = Some(e);
                return false;
            }
        };
        if let Err(e) = sink(replay, &record, frame.as_ref()) {
            sink_fault = Some(e);
            return false;
        }
        if replay.frames() >= last_tick + 1024 {
            last_tick = replay.frames();
            progress.set_position(bytes_read);
        }
        true
    });
    progress.set_position(reader.bytes_read());
    if let Some(e) = sink_fault {
        return Err(e);
    }
    if let Some(e) = log_fault.or(walked.err()) {
        return Ok(Some(e));
    }
    Ok(replay.finish().err())
}

/// Opens a log for streaming; its size is for the progress bar (0 if unknown).
pub fn open_log(path: &Path) -> Result<(File, u64)> {
    let file = File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let metadata = file.metadata().ok();
    if metadata.as_ref().is_some_and(|m| m.is_dir()) {
        bail!(
            "cannot open {}: it is a directory, not a log",
            path.display()
        );
    }
    let size = metadata.map(|m| m.len()).unwrap_or(0);
    Ok((file, size))
}

/// Reads models saved by `pqs fit`.
pub fn load_models(path: &Path) -> Result<LearnedModels> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read models {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not a models file", path.display()))
}

/// The report JSON of `pqs replay --report`: the tables, the log's name and the problems.
pub fn report_json(replay: &Replay, report: &Report, log: &str) -> serde_json::Value {
    let mut json = report.to_json();
    json["log"] = serde_json::json!(log);
    json["problems"] = problems_json(replay);
    json["source"] = serde_json::json!(replay.source().map(crate::replay::Source::name));
    json
}

/// The problems as JSON for the report.
pub fn problems_json(replay: &Replay) -> serde_json::Value {
    let p = replay.problems();
    serde_json::json!({
        "wrong_encoding": p.wrong_encoding,
        "bad_schema": p.bad_schema,
        "undecodable": p.undecodable,
        "bad_images": p.bad_images,
        "perception": {
            "unknown_landmark": p.perception.unknown_landmark,
            "invalid_box": p.perception.invalid_box,
            "outside_image": p.perception.outside_image,
            "duplicate": p.perception.duplicate,
        },
        "examples": p.examples,
    })
}

/// The library string written into logs.
pub const LIBRARY: &str = concat!("pqs ", env!("CARGO_PKG_VERSION"));

/// A progress bar over the share of frames simulated; drawn only on a terminal.
pub fn frame_progress() -> ProgressBar {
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

/// The simulator's settings as `pqs simulate` and `pqs.simulate` take them (flags, before
/// validation: [`sim_options`] checks them and names the flag at fault).
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct SimFlags {
    /// Random seed: the same seed writes the same bytes.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of runs, each starting somewhere new on the loop.
    #[arg(long, default_value_t = 1)]
    pub runs: u32,
    /// Driving time per run, seconds (at 30 Hz, 334 s is about 10,000 frames).
    #[arg(long, default_value_t = 60.0)]
    pub duration: f64,
    /// Follow this trajectory (CSV lines `t,x,y,yaw_deg`) instead of driving loops.
    #[arg(long, conflicts_with_all = ["runs", "duration"])]
    pub trajectory: Option<PathBuf>,
    /// People entering the scene per minute (they occlude landmarks).
    #[arg(long, default_value_t = 2.0)]
    pub people_per_minute: f64,
    /// Range of loop radii about the landmarks' centre, m (one drawn per loop).
    #[arg(long, value_name = "MIN,MAX", value_parser = parse_pair)]
    pub loop_radius: Option<[f64; 2]>,
    /// Standard deviation of the random veering off course, degrees.
    #[arg(long)]
    pub veer_deg: Option<f64>,
    /// Chance the detector misses a fully visible landmark.
    #[arg(long)]
    pub miss_rate: Option<f64>,
    /// Landmarks showing less than this share of their width are not detected.
    #[arg(long)]
    pub min_visible: Option<f64>,
    /// The route: `tour` (default), a closed route through free space visiting every mapped
    /// region it can reach, or `loops` about the landmarks (the paper's).
    #[arg(long, default_value = "tour", value_name = "tour|loops")]
    pub route: RouteKind,
}

impl Default for SimFlags {
    fn default() -> Self {
        SimFlags {
            seed: 1,
            runs: 1,
            duration: 60.0,
            trajectory: None,
            people_per_minute: 2.0,
            loop_radius: None,
            veer_deg: None,
            miss_rate: None,
            min_visible: None,
            route: RouteKind::default(),
        }
    }
}

/// Two finite numbers `X,Y` (a point, or a range `MIN,MAX`), as flags take them.
pub fn parse_pair(s: &str) -> std::result::Result<[f64; 2], String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y, got \"{s}\""))?;
    let num = |t: &str| {
        t.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("\"{t}\" is not a finite number"))
    };
    Ok([num(x)?, num(y)?])
}

/// The checks of `pqs simulate` made before its map is loaded.
pub fn check_sim_rates(flags: &SimFlags) -> Result<()> {
    if !(flags.duration.is_finite() && flags.duration >= 0.0) {
        bail!("--duration must be a non-negative number of seconds");
    }
    if !(flags.people_per_minute.is_finite() && flags.people_per_minute >= 0.0) {
        bail!("--people-per-minute must be non-negative");
    }
    Ok(())
}

/// The simulator's options from its flags, checked (messages name the flags); reads the
/// trajectory file.
pub fn sim_options(flags: &SimFlags) -> Result<SimOptions> {
    check_sim_rates(flags)?;
    let trajectory = match &flags.trajectory {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            Some(Trajectory::parse(&text).with_context(|| path.display().to_string())?)
        }
        None => None,
    };
    let mut options = SimOptions {
        seed: flags.seed,
        runs: flags.runs,
        duration: flags.duration,
        trajectory,
        route: flags.route,
        ..SimOptions::default()
    };
    options.people.per_minute = flags.people_per_minute;
    if let Some([lo, hi]) = flags.loop_radius {
        if !(lo > 0.0 && hi >= lo) {
            bail!("--loop-radius MIN,MAX needs 0 < MIN <= MAX");
        }
        options.drive.radius = (lo, hi);
    }
    for (value, name) in [
        (flags.miss_rate, "--miss-rate"),
        (flags.min_visible, "--min-visible"),
    ] {
        if value.is_some_and(|v| !(0.0..=1.0).contains(&v)) {
            bail!("{name} must be in [0, 1]");
        }
    }
    if let Some(v) = flags.miss_rate {
        options.noise.miss_rate = v;
    }
    if let Some(v) = flags.min_visible {
        options.noise.min_visible_fraction = v;
    }
    if let Some(v) = flags.veer_deg {
        if !(v.is_finite() && v >= 0.0) {
            bail!("--veer-deg must be non-negative");
        }
        options.drive.veer_sigma = v.to_radians();
    }
    Ok(options)
}
