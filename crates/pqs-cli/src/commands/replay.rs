//! `pqs replay LOG`: PQS over a recorded log; tables on stdout, files on request.

use std::io::{BufWriter, Write};

use anyhow::{Context, Result, bail};
use pqs_engine::LocalizerOptions;
use pqs_engine::modes_of;
use pqs_filter::Mode;
use pqs_filter::evaluation::Report;
use pqs_filter::perception::PerceptionWarnings;
use pqs_log::BackgroundWriter;
use pqs_log::LogError;
use pqs_log::annotate::Annotator;
use pqs_log::files::{load_models, open_log};
use pqs_log::progress::byte_progress;
use pqs_log::replay::{Frame, Replay, ReplayOptions, Source, TopicChoice};
use pqs_log::replay::{drive, report_json};
use roc_core::{DeriveOptions, QualitativeMap};

use crate::cli::{ReplayArgs, TopicArgs};
use crate::stdout::outln;
use pqs_log::files::load_map;
use pqs_log::files::{AtomicFile, write_atomically};
use pqs_report::{ReportSvg, ReportText};

/// A log that broke part-way: the frames before the fault were reported. `main` maps this to
/// exit code 3.
#[derive(Debug)]
pub struct DamagedLog(pub LogError);

impl std::fmt::Display for DamagedLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}

// The fault's causes are the log error's own, so the message is the same as without the wrapper.
impl std::error::Error for DamagedLog {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        std::error::Error::source(&self.0)
    }
}

/// Topic flags as the library's choice.
pub fn topic_choice(t: &TopicArgs) -> TopicChoice {
    TopicChoice {
        detections: t.detections_topic.clone(),
        odometry: t.odometry_topic.clone(),
        camera_info: t.camera_info_topic.clone(),
        // Named only when not the default: a log without ground truth (a robot's) is fine,
        // a ground-truth topic the user named and the log lacks is not.
        ground_truth: (t.ground_truth_topic != pqs_ros::topics::GROUND_TRUTH_REGION)
            .then(|| t.ground_truth_topic.clone()),
        color_image: t.image_topic.clone(),
        depth_image: t.depth_topic.clone(),
        from_images: t.from_images,
        no_odometry: t.no_odom,
        no_camera_info: t.no_camera_info,
    }
}

/// Prints Tables 2 and 3, the intervals of Table 3 and the overall figures (and Table 1 of `confusion_of` if given).
pub fn print_tables(report: &Report, confusion_of: Option<&str>) -> Result<()> {
    if let Some(name) = confusion_of
        && let Some(t1) = report.table1_text(name)
    {
        outln!("{t1}")?;
    }
    outln!("{}", report.table2_text())?;
    outln!("{}", report.table3_text())?;
    outln!("{}", report.intervals_text())?;
    outln!("{}", report.overall_text())?;
    Ok(())
}

/// The CSV header for `modes`.
/// The CSV's header: `pp-view` (PP over the models' view rules) only with `--models`, empty
/// where the view rules are the map's own.
fn csv_header(modes: &[Mode], pp_view: bool) -> String {
    let mut h = "frame,time_s,run,truth_published,truth,objects,landmarks,pp".to_owned();
    if pp_view {
        h.push_str(",pp-view");
    }
    for m in modes {
        h.push(',');
        h.push_str(m.name());
    }
    h
}

fn csv_row(qmap: &QualitativeMap, frame: &Frame, pp_view: bool) -> String {
    let id = |r: Option<usize>| {
        r.and_then(|i| qmap.regions().get(i))
            .map_or(String::new(), |r| r.id.clone())
    };
    let mut row = format!(
        "{},{:.6},{},{},{},{},{},{}",
        frame.index,
        frame.time_ns as f64 * 1e-9,
        frame.run,
        frame.truth_id,
        id(frame.truth),
        frame.objects,
        frame.landmarks(qmap.map()).collect::<Vec<_>>().join(" "),
        id(frame.pp)
    );
    if pp_view {
        row.push(',');
        row.push_str(&id(frame.pp_view));
    }
    for &o in &frame.outputs {
        row.push(',');
        row.push_str(&id(Some(o)));
    }
    row
}

/// `map_from_truth` for `--truth-map`: the inverse of the alignment of the true map's landmark
/// centres onto the replayed map's.
#[cfg(feature = "learn")]
fn truth_frame(
    truth_map: Option<&std::path::Path>,
    map: Option<&roc_core::Map>,
) -> Result<Option<[f64; 3]>> {
    let (path, map) = match (truth_map, map) {
        (Some(path), Some(map)) => (path, map),
        (Some(_), None) => bail!("--truth-map needs --map (the map replayed on)"),
        (None, _) => return Ok(None),
    };
    let truth = load_map(path)?;
    let (theta, [x, y]) = pqs_learn::alignment(map, &truth)
        .with_context(|| format!("aligning {} with --truth-map", path.display()))?;
    let inverse = nalgebra::Isometry2::new(nalgebra::Vector2::new(x, y), theta).inverse();
    Ok(Some([
        inverse.rotation.angle(),
        inverse.translation.x,
        inverse.translation.y,
    ]))
}

#[cfg(not(feature = "learn"))]
fn truth_frame(
    truth_map: Option<&std::path::Path>,
    _: Option<&roc_core::Map>,
) -> Result<Option<[f64; 3]>> {
    match truth_map {
        Some(_) => bail!("--truth-map needs a pqs built with the learn feature"),
        None => Ok(None),
    }
}

/// Runs `pqs replay`.
pub fn run(args: ReplayArgs) -> Result<()> {
    let models = args.models.as_deref().map(load_models).transpose()?;
    let pp_view = models.is_some();
    let modes = modes_of(args.filter.mode(), models.is_some());
    let map = args.map.as_deref().map(load_map).transpose()?;
    let truth_frame = truth_frame(args.truth_map.as_deref(), map.as_ref())?;
    let (file, size) = open_log(&args.log)?;
    let mut replay = Replay::new(ReplayOptions {
        map,
        qmap: None,
        topics: topic_choice(&args.topics),
        derive: DeriveOptions {
            resolution: args.resolution,
            relations: args.relations,
            ..DeriveOptions::default()
        },
        localizer: LocalizerOptions {
            modes: modes.clone(),
            models,
            fit: false,
            truth_frame,
        },
    })
    .with_context(|| args.log.display().to_string())?;

    let mut csv_file = args.csv.as_deref().map(AtomicFile::create).transpose()?;
    let mut csv = csv_file.as_mut().map(|f| BufWriter::new(f.file()));
    if let Some(w) = csv.as_mut() {
        writeln!(w, "{}", csv_header(&modes, pp_view)).context("writing CSV")?;
    }
    let mut mcap_file = args.output.as_deref().map(AtomicFile::create).transpose()?;
    let mut annotated = match mcap_file.as_mut() {
        Some(f) => {
            // The writer thread owns a handle of the file; the temporary is committed by `f`.
            let file = f.file().try_clone().context("opening the output log")?;
            Some(BackgroundWriter::new(
                file,
                concat!("pqs ", env!("CARGO_PKG_VERSION")),
            )?)
        }
        None => None,
    };

    let mut annotation = Annotator::new();
    let progress = byte_progress(size);
    progress.set_message("replay");
    let fault = drive(
        file,
        &mut replay,
        |b| progress.set_position(b),
        |replay, record, frame| {
            if let Some(out) = annotated.as_mut() {
                annotation.record(out, replay, record, frame)?;
            }
            if let (Some(w), Some(frame), Some(qmap)) = (csv.as_mut(), frame, replay.qmap()) {
                writeln!(w, "{}", csv_row(qmap, frame, pp_view)).context("writing CSV")?;
            }
            anyhow::Ok(())
        },
    )?;
    progress.finish_and_clear();

    // A log that could not be read as asked (a named topic missing, no map, …) has no
    // result: no tables, and the outputs' temporaries are dropped, not committed. Its one
    // line says why; the skipped messages' warnings would only repeat it.
    let fault = match fault {
        Some(e) if !e.is_damage() => {
            drop(annotated);
            return Err(fault_error(e, &args.log, args.map.as_deref()));
        }
        damage => damage,
    };
    report_problems(&replay, "accuracy scored against");

    if fault.is_none()
        && let Some(why) = replay.nothing_usable()
    {
        // Tables of nothing, exit 0, would pass for a result.
        drop(annotated);
        bail!("{}: {why}", args.log.display());
    }
    if replay.nothing_scored() {
        eprintln!(
            "warning: no frame could be scored: the log's true positions lie in no mapped region of this map"
        );
    }
    let chosen = modes.last().map_or("pqs", |m| m.name());
    let nothing_read = replay.frames() == 0 && fault.is_some();
    if let Some(report) = replay.report().filter(|_| !nothing_read) {
        outln!("{}", source_text(&replay))?;
        print_tables(&report, args.confusion.then_some(chosen))?;
        if let Some(path) = &args.report {
            let mut json = report_json(&replay, &report, &args.log.display().to_string());
            // A report of a damaged log covers only the frames before the fault, and says so
            // without the exit code.
            json["fault"] = fault.as_ref().map_or(serde_json::Value::Null, |e| {
                serde_json::json!(e.to_string())
            });
            let text = serde_json::to_string_pretty(&json).context("JSON")?;
            write_atomically(path, text.as_bytes())?;
        }
        if let Some(path) = &args.svg {
            let svg = report
                .confusion_svg(chosen)
                .context("no confusion matrix for the chosen mode")?;
            write_atomically(path, svg.as_bytes())?;
        }
    }
    if let Some(w) = csv.as_mut() {
        w.flush().context("writing CSV")?;
    }
    drop(csv);
    if let Some(f) = csv_file {
        f.commit()?;
    }
    if let Some(mut out) = annotated.take() {
        annotation.finish(&mut out)?;
        out.finish()?;
    }
    drop(annotated);
    if let Some(f) = mcap_file {
        f.commit()?;
    }
    match fault {
        None => Ok(()),
        Some(e) => {
            if replay.frames() == 0 {
                eprintln!("{}: read no frame before the fault", args.log.display());
            } else {
                eprintln!(
                    "{}: read {} frames before the fault (tables above cover them)",
                    args.log.display(),
                    replay.frames()
                );
            }
            Err(anyhow::Error::new(DamagedLog(e)).context(args.log.display().to_string()))
        }
    }
}

/// A fault of the replay that is not damage, named after the file at fault: the map given
/// with `--map` when it has no mapped region, else the log.
pub fn fault_error(
    e: pqs_log::LogError,
    log: &std::path::Path,
    map: Option<&std::path::Path>,
) -> anyhow::Error {
    let at = match (&e, map) {
        (pqs_log::LogError::Engine(pqs_engine::EngineError::NoMappedRegion { .. }), Some(map)) => {
            map
        }
        _ => log,
    };
    anyhow::Error::new(e).context(at.display().to_string())
}

/// Which path made the frames, in words: `source: detections` or `source: images (…)`.
pub fn source_text(replay: &Replay) -> String {
    match replay.source() {
        Some(Source::Images) => {
            let (color, depth) = replay.image_topics();
            format!(
                "source: images (segmented {} + {})",
                color.unwrap_or("?"),
                depth.unwrap_or("no depth")
            )
        }
        Some(Source::Detections) => "source: detections".to_owned(),
        None => "source: none (no frames)".to_owned(),
    }
}

/// Counts of skipped messages on stderr, one line each; `truth_use` says what the true pose
/// located on the map is for (`accuracy scored against`, `frames labelled by`).
pub fn report_problems(replay: &Replay, truth_use: &str) {
    let p = replay.problems();
    if p.messages() > 0 {
        let mut images = String::new();
        if p.bad_images > 0 {
            images.push_str(&format!(", {} bad images", p.bad_images));
        }
        if p.unpaired_images > 0 {
            images.push_str(&format!(
                ", {} images with no partner within {} ms of their stamp",
                p.unpaired_images,
                pqs_log::replay::IMAGE_PAIRING_NS / 1_000_000
            ));
        }
        eprintln!(
            "warning: skipped {} messages ({} wrong encoding, {} bad schema, {} undecodable{images})",
            p.messages(),
            p.wrong_encoding,
            p.bad_schema,
            p.undecodable
        );
    }
    report_perception_warnings(p.perception);
    for w in &p.colour_problems {
        eprintln!("warning: {w}");
    }
    for e in &p.examples {
        eprintln!("  {e}");
    }
    if let Some(why) = &p.truth_from_pose {
        eprintln!("note: {truth_use} the true pose located on this map: {why}");
    }
    for t in &p.ignored_channels {
        eprintln!(
            "warning: ignored {t}: another topic of its type was chosen first (see --help for topic flags)"
        );
    }
}

/// Prints a warning line for the detections perception skipped, if any.
pub fn report_perception_warnings(w: PerceptionWarnings) {
    if w.total() > 0 {
        eprintln!(
            "warning: skipped {} detections ({} unknown landmark, {} invalid box, {} outside image, {} duplicate)",
            w.total(),
            w.unknown_landmark,
            w.invalid_box,
            w.outside_image,
            w.duplicate
        );
    }
}
