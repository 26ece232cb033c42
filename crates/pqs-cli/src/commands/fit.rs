//! `pqs fit LOG`: learn the relation confusion, landmark visibility and region transitions
//! from a log with ground truth, and save them as JSON next to the map.

use std::io::Cursor;
use std::path::PathBuf;
use std::sync::Arc;

use super::simulate::simulate_into_sink;
use anyhow::{Context, Result};
use pqs_engine::modes_of;
use pqs_engine::{Localizer, LocalizerOptions};
use pqs_filter::{FitOptions, Mode};
use pqs_log::LIBRARY;
use pqs_log::LogWriter;
use pqs_log::replay::{Replay, ReplayOptions};
use pqs_sim::sink::{LocalizerSink, LogSink, Tee};
use roc_core::DeriveOptions;

use pqs_log::files::write_atomically;
use pqs_sim::{SimOptions, SimSummary};
use roc_core::QualitativeMap;

use super::replay::{report_problems, topic_choice};
use crate::cli::FitArgs;
use crate::stdout::outln;
use pqs_log::files::load_map;
use pqs_log::files::open_log;
use pqs_log::progress::byte_progress;
use pqs_log::replay::drive;

/// Seed offset of the training log `trained_simulation` fits models on.
const TRAINING_SEED_OFFSET: u64 = 1_000_003;

/// A simulation localised as it was made, with every mode and models fitted on a training
/// simulation of another seed (models are never fitted on the run they score).
pub struct TrainedRun {
    /// The run's log, when asked for.
    pub log: Option<Vec<u8>>,
    /// The simulation's summary.
    pub summary: SimSummary,
    /// The localiser with every frame seen.
    pub localizer: Localizer,
}

/// Simulates a training run (another seed) into a localiser that fits models, then the run to
/// score into one running every mode with them; the scored run's log too when `keep_log`.
pub fn trained_simulation(
    qmap: &Arc<QualitativeMap>,
    options: &SimOptions,
    keep_log: bool,
) -> Result<TrainedRun> {
    let training = SimOptions {
        seed: options.seed.wrapping_add(TRAINING_SEED_OFFSET),
        ..options.clone()
    };
    let fitting = Localizer::new(
        Arc::clone(qmap),
        LocalizerOptions {
            modes: vec![Mode::Paper],
            fit: true,
            ..LocalizerOptions::default()
        },
    )?;
    let mut sink = LocalizerSink::new(fitting);
    simulate_into_sink(qmap, &training, &mut sink)?;
    let models = sink
        .into_localizer()
        .fitted_models(FitOptions::default())
        .context("fitting models on the training run")?;
    let scoring = LocalizerSink::new(Localizer::new(
        Arc::clone(qmap),
        LocalizerOptions {
            modes: modes_of(None, true),
            models: Some(models),
            ..LocalizerOptions::default()
        },
    )?);
    if keep_log {
        let writer = LogWriter::new(Cursor::new(Vec::new()), LIBRARY)?;
        let mut tee = Tee(LogSink::new(writer, qmap, options)?, scoring);
        let summary = simulate_into_sink(qmap, options, &mut tee)?;
        let Tee(log, scoring) = tee;
        Ok(TrainedRun {
            log: Some(log.finish()?.into_inner()),
            summary,
            localizer: scoring.into_localizer(),
        })
    } else {
        let mut sink = scoring;
        let summary = simulate_into_sink(qmap, options, &mut sink)?;
        Ok(TrainedRun {
            log: None,
            summary,
            localizer: sink.into_localizer(),
        })
    }
}

/// Runs `pqs fit`.
pub fn run(args: FitArgs) -> Result<()> {
    let map = args.map.as_deref().map(load_map).transpose()?;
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
            modes: vec![Mode::Paper],
            fit: true,
            ..LocalizerOptions::default()
        },
    })?;
    let progress = byte_progress(size);
    progress.set_message("fit");
    let fault = drive(
        file,
        &mut replay,
        |b| progress.set_position(b),
        |_, _, _| anyhow::Ok(()),
    )?;
    progress.finish_and_clear();
    if let Some(e) = fault {
        return Err(super::replay::fault_error(
            e,
            &args.log,
            args.map.as_deref(),
        ));
    }
    let models = replay
        .fitted_models(FitOptions::default())
        .context("the log stores no map: pass --map")?;
    if models.frames == 0 && replay.has_ground_truth() {
        let map = args
            .map
            .as_ref()
            .map_or_else(|| "the log's map".to_owned(), |m| m.display().to_string());
        anyhow::bail!(
            "{}: no frame's true position lies in a mapped region of {map}: nothing to fit (is it the map the log was recorded on?)",
            args.log.display(),
        );
    }
    if models.frames == 0 {
        anyhow::bail!(
            "{}: no frame has a ground-truth region (topic {}): nothing to fit",
            args.log.display(),
            args.topics.ground_truth_topic
        );
    }
    report_problems(&replay, "frames labelled by");
    let output = args.output.clone().unwrap_or_else(|| {
        let base: PathBuf = args.map.clone().unwrap_or_else(|| args.log.clone());
        base.with_extension("models.json")
    });
    let json = serde_json::to_string(&models).context("JSON")?;
    write_atomically(&output, json.as_bytes())?;
    outln!(
        "wrote {}: models of {} regions from {} labelled frames",
        output.display(),
        models.regions.len(),
        models.frames
    )?;
    Ok(())
}
